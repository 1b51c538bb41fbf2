// The simulator options and pipeline parameters of a hazard-scene run, as trav-run chooses them:
// stereo rendered in stereo and dual mode; outdoors the projected IR dots are lost in sunlight, so
// the pair is passive and matched with the passive preset (SimSequenceSource does the same).
#pragma once

#include <cstdint>
#include <string>

#include "traversable/pipeline.hpp"
#include "traversable/simulator.hpp"

namespace trav::test {

struct HazardSetup {
  SimOptions sim;
  Pipeline::Params params;
};

inline HazardSetup hazard_setup(const std::string& mode, int frames, std::uint64_t seed,
                                bool outdoor) {
  HazardSetup h;
  h.sim.frames = frames;
  h.sim.seed = seed;
  h.sim.render_stereo = mode != "structure";
  h.sim.passive_stereo = outdoor && h.sim.render_stereo;
  h.params = outdoor ? Pipeline::Params::outdoor() : Pipeline::Params::indoor();
  h.params.set_mode(mode, h.sim.passive_stereo);
  return h;
}

}  // namespace trav::test
