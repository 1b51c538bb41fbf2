// Issue 10's scan figures of the whole pipeline (EncodableSpace + ObstacleDetector) on the
// simulator's hazard scenes, against their ground-truth scans (FrameSet::gt_scan, score_scan), per
// scene and mode. Targets (docs/evaluation.md, "Virtual scan"): body bins within 4 m >= 90 % within
// max(0.15 m, 10 %) and <= 2 % farther (the dangerous error); head and drop-off bins within 3 m
// detected >= 85 %; false near <= 5 %. Tests whose figure is not reached are listed in
// tests/CMakeLists.txt as target-not-met (they keep their assertions and print their figures).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <string>
#include <utility>

#include "traversable/evaluation.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/simulator.hpp"

namespace trav {
namespace {

// One line per truth bin that is not scored "within" or correct (the per-bin dumps the docs cite).
void dump_bins(int frame, const VirtualScan& p, const VirtualScan& t) {
  for (int i = 0; i < t.bins(); ++i) {
    const int j = p.bin_of(t.centre_deg(i));
    if (j < 0) continue;
    const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j);
    const bool bad_body =
        t.body[ui] <= 4.f &&
        (p.unknown[uj] || std::fabs(p.body[uj] - t.body[ui]) > std::max(0.15f, 0.1f * t.body[ui]));
    const bool bad_drop = t.dropoff[ui] <= 3.f;
    if (!bad_body && !bad_drop && !std::getenv("TRAV_SCAN_ALL")) continue;
    std::cout << "bin f" << frame << " b" << i << " deg " << t.centre_deg(i) << " unk "
              << int(p.unknown[uj]) << " body " << p.body[uj] << " / " << t.body[ui] << " head "
              << p.head[uj] << " / " << t.head[ui] << " drop " << p.dropoff[uj] << " / "
              << t.dropoff[ui] << "\n";
  }
}

ScanScore run_scene(const std::string& scene, const std::string& mode, int frames, bool outdoor,
                    std::uint64_t seed = 7, bool dump = false) {
  SimOptions o;
  o.frames = frames;
  o.seed = seed;
  o.render_stereo = mode != "structure";
  SimSource src(scene, o);
  Pipeline::Params p = outdoor ? Pipeline::Params::outdoor() : Pipeline::Params::indoor();
  p.set_mode(mode);
  if (const char* off = std::getenv("TRAV_SCAN_OFF")) {  // switch the blind-zone rules off
    const std::string which(off);
    if (which.find('e') != std::string::npos) p.obstacles.edge_min_points = 0;
    if (which.find('m') != std::string::npos) p.obstacles.blind_memory_frames = 0;
  }
  Pipeline pipeline(src.calibration(), p);
  ScanScore total;
  FrameSet f;
  long ok = 0;
  int frame = 0;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const Pipeline::FrameResult& r = pipeline.process(f);
    ok += r.status == Status::Ok;
    ++frame;
    if (f.gt_scan.bins() == 0) continue;
    total.add(score_scan(r.scan, f.gt_scan));
    if (dump) dump_bins(frame, r.scan, f.gt_scan);
  }
  std::cout << "scan " << scene << " " << mode << " seed " << seed << " ok " << ok << "/" << frames
            << " " << total.to_json() << "\n";  // the figures the notes quote
  return total;
}

void expect_figures(const ScanScore& s, bool body, bool head, bool dropoff) {
  SCOPED_TRACE(s.to_json());
  EXPECT_GT(s.frames, 0);
  if (body) {
    ASSERT_GT(s.body_bins, 0);
    EXPECT_GE(s.body_within_rate(), 0.90);
    EXPECT_LE(s.body_farther_rate(), 0.02);
  }
  if (head) {
    ASSERT_GT(s.head_bins, 0);
    EXPECT_GE(s.head_detection_rate(), 0.85);
  }
  if (dropoff) {
    ASSERT_GT(s.dropoff_bins, 0);
    EXPECT_GE(s.dropoff_detection_rate(), 0.85);
  }
  EXPECT_LE(s.false_near_rate(), 0.05);
}

// The dangerous error alone (a body reported farther than it is, or not at all, in a bin judged
// known): every scene and mode must keep it at the target, whatever else is missed.
void expect_safe(const ScanScore& s) {
  SCOPED_TRACE(s.to_json());
  ASSERT_GT(s.body_bins, 0);
  EXPECT_LE(s.body_farther_rate(), 0.02);
}

TEST(PipelineHazards, RoomStructure) {
  const ScanScore s = run_scene("hazard_room", "structure", 30, false);
  expect_figures(s, true, true, false);
}
TEST(PipelineHazards, StreetStructure) {
  // The kerb is 5.5 m ahead: in these 30 frames it is not within the 3 m of the drop-off figure.
  const ScanScore s = run_scene("hazard_street", "structure", 30, true);
  expect_figures(s, true, true, false);
}
TEST(PipelineHazards, StairsStructure) {
  const ScanScore s = run_scene("hazard_stairs", "structure", 30, false);
  expect_figures(s, true, false, true);
}
TEST(PipelineHazards, RoomStereo) {
  const ScanScore s = run_scene("hazard_room", "stereo", 12, false);
  expect_figures(s, true, false, false);  // the sign is not within 3 m in the first 12 frames
}
TEST(PipelineHazards, StairsDual) {
  const ScanScore s = run_scene("hazard_stairs", "dual", 12, false);
  expect_figures(s, true, false, true);
}
// Issue 10's drop-off figure on the stairs (regression, gating): 0.575 before the fixes of
// docs/stages/obstacles.md ("Drop-offs"), 0.860 with them (seed 7). The waste bin that leaves
// through the right edge of the view no longer holds the outer bins unknown for 45 frames
// (frames 12-30), the floor hatch's near edge below the view is judged and comes nearer from where
// it was last seen (frames 22-30), and the hatch's corners and sides are in their bins
// (below-ground points where their rays cross the floor's level, edge hysteresis). 30 frames: the
// edge goes below the view only after frame 22.
TEST(PipelineHazards, StairsDropoffsStructure) {
  const ScanScore s = run_scene("hazard_stairs", "structure", 30, false);
  SCOPED_TRACE(s.to_json());
  ASSERT_GT(s.dropoff_bins, 400);
  EXPECT_GE(s.dropoff_detection_rate(), 0.85);
  EXPECT_LE(s.body_farther_rate(), 0.02);
  EXPECT_LE(s.false_near_rate(), 0.01);  // 0.005: the edge at d1 when the head pitches down
}
// Dual mode on the stairs (regression, gating): stereo put the far steps of the stairwell 1-2 m too
// near, as "bodies" above the floor where the depth sensor returned nothing within its 4 m range:
// false near 0.150 -> 0.006 (6 frames, seed 7), drop-off 0.553 -> 0.682 (the bins left are the
// waste bin's, cut by the view with the stage's edge behind it, and the hatch's corner bins).
TEST(PipelineHazards, StairsDualFalseNear) {
  const ScanScore s = run_scene("hazard_stairs", "dual", 6, false);
  SCOPED_TRACE(s.to_json());
  ASSERT_GT(s.known_bins, 100);
  EXPECT_LE(s.false_near_rate(), 0.05);
  EXPECT_GE(s.dropoff_detection_rate(), 0.65);
  EXPECT_LE(s.body_farther_rate(), 0.02);
}

// False "near" (a hazard reported where there is none, nearer than the truth) in structure mode.
TEST(PipelineHazards, FalseNearStructure) {
  for (const auto& [scene, outdoor] : {std::pair<const char*, bool>{"hazard_room", false},
                                       {"hazard_street", true},
                                       {"hazard_stairs", false}}) {
    const ScanScore s = run_scene(scene, "structure", 15, outdoor);
    SCOPED_TRACE(std::string(scene) + " " + s.to_json());
    ASSERT_GT(s.known_bins, 100);
    EXPECT_LE(s.false_near_rate(), 0.05);
  }
}

// Per-bin dump of one run (not run by default): TRAV_SCAN_SCENE, TRAV_SCAN_MODE, TRAV_SCAN_SEED,
// TRAV_SCAN_FRAMES; run with --gtest_also_run_disabled_tests.
TEST(PipelineHazards, DISABLED_DumpBins) {
  auto env = [](const char* k, const char* d) {
    const char* v = std::getenv(k);
    return std::string(v ? v : d);
  };
  const std::string scene = env("TRAV_SCAN_SCENE", "hazard_room");
  run_scene(scene, env("TRAV_SCAN_MODE", "structure"), std::stoi(env("TRAV_SCAN_FRAMES", "30")),
            scene == "hazard_street", std::stoull(env("TRAV_SCAN_SEED", "7")), true);
}

TEST(PipelineHazards, DangerousErrorEveryScene) {
  expect_safe(run_scene("hazard_room", "structure", 15, false));
  expect_safe(run_scene("hazard_street", "structure", 15, true));
  expect_safe(run_scene("hazard_stairs", "structure", 15, false));
}

}  // namespace
}  // namespace trav
