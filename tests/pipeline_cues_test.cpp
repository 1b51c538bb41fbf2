// The direction cues against the simulator's ground-truth scans (score_cues, docs/evaluation.md):
// an Ok cue says its sector's ground is clear to length_m, so a cue is a **false clear** when most
// of its sector holds a hazard (a body, an overhang or a drop-off edge of FrameSet::gt_scan) well
// nearer than that. The scan's
// unknown bins make their sectors Unknown (DirectionSonifier::Params::max_unknown_scan_fraction):
// on the scenes where the scan cannot judge (passive stereo under the street's branch, the room's
// bodies remembered below the view) the floor alone would read "clear".
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "hazard_setup.hpp"
#include "sanitizer_build.hpp"
#include "traversable/direction_sonifier.hpp"
#include "traversable/evaluation.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/simulator.hpp"

namespace trav {
namespace {

CueScore run(const std::string& scene, const std::string& mode, int frames, std::uint64_t seed,
             bool scan_rules) {
  const bool outdoor = scene == "hazard_street";
  test::HazardSetup h = test::hazard_setup(mode, frames, seed, outdoor);
  SimSource src(scene, h.sim);
  Pipeline::Params& p = h.params;
  if (!scan_rules) {
    p.sonify.max_unknown_scan_fraction = 1.f;
    p.sonify.scan_caps_length = false;
  }
  Pipeline pipeline(src.calibration(), p);
  const auto hfov = static_cast<float>(src.calibration().color.hfov_deg());
  CueScore fig;
  FrameSet f;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const Pipeline::FrameResult& r = pipeline.process(f);
    if (f.gt_scan.bins() > 0) fig.add(score_cues(r.cues, f.gt_scan, hfov));
  }
  std::printf(
      "cues %-13s %-9s seed %2llu scan rules %-3s: ok %ld blocked %ld unknown %ld, false "
      "clear %ld (%.3f of ok)\n",
      scene.c_str(), mode.c_str(), static_cast<unsigned long long>(seed), scan_rules ? "on" : "off",
      fig.ok, fig.blocked, fig.unknown, fig.false_clear, fig.false_clear_rate());
  return fig;
}

// The measured answer, pinned (figures of docs/stages/grower_and_sonifier.md, "What the scan
// says"): without the scan's rules the street's cues run under the branch and the awning (0.37 of
// the Ok cues in structure mode, 0.43 with the passive pair) and the room's past the bodies
// remembered below the view (0.18, seed 3, untuned); with them none does, and the passive pair's
// unseen head band makes about half the street's cues Unknown rather than clear. trav-run's
// default input (sim:office, 90 frames) keeps every cue judged.
TEST(PipelineCues, ScanEndsPathsAtOverhangsAndSaysUnknownWhereItCannotJudge) {
  if (test::kSanitizerBuild) GTEST_SKIP() << "figures need the whole sequence (release)";
  const CueScore street_off = run("hazard_street", "structure", 30, 7, false);
  const CueScore street = run("hazard_street", "structure", 30, 7, true);
  EXPECT_GE(street_off.false_clear_rate(), 0.3);
  EXPECT_LE(street.false_clear_rate(), 0.02);
  EXPECT_EQ(street.unknown, 0);

  const CueScore passive_off = run("hazard_street", "stereo", 12, 7, false);
  const CueScore passive = run("hazard_street", "stereo", 12, 7, true);
  EXPECT_GE(passive_off.false_clear_rate(), 0.3);
  EXPECT_LE(passive.false_clear_rate(), 0.02);
  EXPECT_GE(passive.unknown_rate(), 0.3);
  EXPECT_LE(passive.unknown_rate(), 0.6);  // the rest of the street is still judged

  const CueScore room_off = run("hazard_room", "structure", 30, 3, false);
  const CueScore room = run("hazard_room", "structure", 30, 3, true);
  EXPECT_GE(room_off.false_clear_rate(), 0.1);
  EXPECT_LE(room.false_clear_rate(), 0.02);

  const CueScore office = run("office", "structure", 90, 7, true);
  EXPECT_LE(office.false_clear_rate(), 0.01);
  EXPECT_EQ(office.unknown, 0);
  EXPECT_GE(office.ok, 440);  // of 450 cue-frames
}

// The figures of docs/stages/grower_and_sonifier.md ("What the scan says, measured"): every scene
// and mode, the scan's rules off and on (the defaults). TRAV_CUE_SEED picks the seed.
TEST(PipelineCues, DISABLED_FalseClearTable) {
  const char* seed_env = std::getenv("TRAV_CUE_SEED");
  const std::uint64_t seed = seed_env ? std::strtoull(seed_env, nullptr, 10) : 7;
  struct Row {
    const char* scene;
    const char* mode;
    int frames;
  };
  for (const Row& row : {Row{"office", "structure", 90}, Row{"hazard_room", "structure", 30},
                         Row{"hazard_room", "stereo", 12}, Row{"hazard_room", "dual", 12},
                         Row{"hazard_street", "structure", 30}, Row{"hazard_street", "stereo", 12},
                         Row{"hazard_street", "dual", 12}, Row{"hazard_stairs", "structure", 30},
                         Row{"hazard_signs", "structure", 30}}) {
    for (const bool rules : {false, true}) run(row.scene, row.mode, row.frames, seed, rules);
  }
}

}  // namespace
}  // namespace trav
