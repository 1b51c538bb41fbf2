// libFuzzer: params.yaml through load_pipeline_params (the same guard as calib.yaml, the field
// table), save/load round trip, then the Pipeline built from it (every stage's Params::validate()).

#include <cstdint>

#include "fuzz_util.hpp"
#include "traversable/calibration.hpp"
#include "traversable/errors.hpp"
#include "traversable/pipeline.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = trav::fuzz::write_scratch("params.yaml", data, size);
  try {
    const trav::Pipeline::Params p = trav::load_pipeline_params(path);
    // What load accepted, save must write and load must read back.
    const std::string again = trav::fuzz::scratch_dir() + "/params_again.yaml";
    trav::save_pipeline_params(p, again);
    trav::load_pipeline_params(again);
    // Every stage validates its Params on construction: an accepted file must not get further.
    static const trav::Calibration calib = trav::calibration_preset("sim");
    trav::Pipeline pipeline(calib, p);
  } catch (const trav::ConfigError&) {
  } catch (const trav::InputError&) {
  }
  return 0;
}
