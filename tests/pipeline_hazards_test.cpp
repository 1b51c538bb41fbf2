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
#include <iomanip>
#include <iostream>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "hazard_setup.hpp"
#include "sanitizer_build.hpp"
#include "traversable/evaluation.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/plane_segmenter.hpp"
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
  test::HazardSetup h = test::hazard_setup(mode, frames, seed, outdoor);
  SimSource src(scene, h.sim);
  Pipeline::Params& p = h.params;
  // Switch rules off for the before/after figures of docs/stages/obstacles.md: e edge hysteresis,
  // s lateral spill, m blind-zone memory, c cut faces, b drop-offs behind the first body, u the
  // unseen head band, o the moved memory, d the edge doubt on matched depth.
  if (const char* off = std::getenv("TRAV_SCAN_OFF")) {
    const std::string which(off);
    if (which.find('u') != std::string::npos) p.obstacles.head_unseen_max_fraction = 1.f;
    if (which.find('e') != std::string::npos) p.obstacles.edge_min_points = 0;
    if (which.find('s') != std::string::npos) p.obstacles.edge_spill_samples = 0.f;
    if (which.find('m') != std::string::npos) p.obstacles.blind_memory_frames = 0;
    if (which.find('c') != std::string::npos) p.obstacles.cut_face_min_m = 0.f;
    if (which.find('b') != std::string::npos) p.obstacles.dropoff_beyond_body = false;
    if (which.find('o') != std::string::npos) p.obstacles.moved_memory_frames = 0;
    if (which.find('d') != std::string::npos) p.obstacles.edge_doubt_samples = 0.f;
  }
  if (const char* v = std::getenv("TRAV_SCAN_DOUBT")) p.obstacles.edge_doubt_samples = std::stof(v);
  // The per-bin memory of bodies receding below the view (off by default: see the docs).
  if (const char* v = std::getenv("TRAV_SCAN_RECEDE"))
    p.obstacles.recede_clearance_m = std::stof(v);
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
// trav-run's built-in default input (sim:office, structure mode, 90 frames, seed 7). Without the
// lateral spill (TRAV_SCAN_OFF=s) its dangerous error was 0.030 (39 of 1288 bins: 20 objects'
// edges entering a bin by less than a sample, 19 low objects beyond the sensor's range).
TEST(PipelineHazards, OfficeStructure) {
  expect_figures(run_scene("office", "structure", 90, false), true, false, false);
}
TEST(PipelineHazards, StairsStructure) {
  const ScanScore s = run_scene("hazard_stairs", "structure", 30, false);
  expect_figures(s, true, false, true);
}
TEST(PipelineHazards, RoomStereo) {
  const ScanScore s = run_scene("hazard_room", "stereo", 12, false);
  expect_figures(s, true, false, false);  // the sign is not within 3 m in the first 12 frames
}
// Dual mode over the same 30 frames as structure mode (release: ~10 s; the fair comparison, the
// drop-off bins of frames 13-30 are the nearer ones). Skipped under sanitizers, which judge memory,
// not figures, at ~10x the cost.
TEST(PipelineHazards, StairsDual) {
  if (test::kSanitizerBuild)
    GTEST_SKIP() << "30 rendered stereo frames under " << test::kSanitizerName
                 << "; the figures are a release build's";
  const ScanScore s = run_scene("hazard_stairs", "dual", 30, false);
  expect_figures(s, true, false, true);
}
// Issue 10's drop-off figure on the stairs (regression, gating): 0.575 before the fixes of
// docs/stages/obstacles.md ("Drop-offs"), 0.860 with them (seed 7). The waste bin that leaves
// through the right edge of the view no longer holds the outer bins unknown for 45 frames
// (frames 12-30), the floor hatch's near edge below the view is judged and comes nearer from where
// it was last seen (frames 22-30), and the hatch's corners and sides are in their bins
// (below-ground points where their rays cross the floor's level, edge hysteresis); 0.893 with the
// fall looked for behind the waste bin as well (dropoff_beyond_body). 30 frames: the edge goes
// below the view only after frame 22.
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

// Dual mode in the cluttered room with PlaneSegmenter's surfaces in the obstacles (set_mode's
// default there; regression, gating): the dangerous "farther" error 0.050 without them, 0.006 with
// them (seed 7; 0.044 -> 0.006 and 0.047 -> 0.003 on seeds 3 and 11), false near 0 -> 0.008.
TEST(PipelineHazards, RoomDualWithPlanes) {
  const ScanScore s = run_scene("hazard_room", "dual", 12, false);
  SCOPED_TRACE(s.to_json());
  ASSERT_GT(s.body_bins, 200);
  EXPECT_LE(s.body_farther_rate(), 0.02);
  EXPECT_GE(s.body_within_rate(), 0.68);  // 0.657 without the planes
  EXPECT_LE(s.false_near_rate(), 0.05);
}

// The street in stereo and dual mode with the passive pair an outdoor rig has (the projected dots
// are lost in sunlight; run_scene renders and matches it as trav-run does). Passive stereo returns
// no depth on the branch across the pavement at head height (3.0-3.4 m, 8 cm of dark bark against
// the far house: 78-92 of ~85 samples per bin without depth, seed 7) while the ground below it is
// seen, so the ground vouched for the bins and they reported the bollards or the houses behind:
// farther 0.512 / 0.500 / 0.480 (seeds 7 / 11 / 3). With the head band rule
// (head_unseen_max_fraction) those bins are unknown: farther 0.000 / 0.023 / 0.000, body within
// 0.348 / 0.316 / 0.352 -> 0.258 / 0.219 / 0.258 (what the rule costs: bins judged before whose
// head band is as unseen), false near 41 -> 24 bins (rate 0.110 -> 0.156 of fewer known bins).
// Regression, gating (seed 7).
TEST(PipelineHazards, StreetStereoDangerousError) {
  const ScanScore s = run_scene("hazard_street", "stereo", 12, true);
  SCOPED_TRACE(s.to_json());
  ASSERT_GT(s.body_bins, 200);
  ASSERT_GT(s.known_bins, 100);
  EXPECT_LE(s.body_farther_rate(), 0.02);
  EXPECT_GE(s.body_within_rate(), 0.22);
  EXPECT_LE(s.false_near_rate(), 0.20);
}
// The room in stereo mode (regression, gating): objects' edges read what lies behind them (the
// carton's, the bag's and the table's: farther 0.044 / 0.037 / 0.037, seeds 7 / 11 / 3) until the
// edge doubt left those bins unknown (0 / 0 / 0; body within 0.626 / 0.639 / 0.632). Seeds 7 and 3:
// the rule was set on 7.
TEST(PipelineHazards, RoomStereoDangerousError) {
  for (const std::uint64_t seed : {7u, 3u}) {
    const ScanScore s = run_scene("hazard_room", "stereo", 12, false, seed);
    SCOPED_TRACE(s.to_json());
    ASSERT_GT(s.body_bins, 250);
    EXPECT_LE(s.body_farther_rate(), 0.02);
    EXPECT_GE(s.body_within_rate(), 0.58);
    EXPECT_LE(s.false_near_rate(), 0.05);
  }
}
// Dual mode on the street with the passive pair (regression, gating): the depth sensor sees the
// branch; body within 0.922 / 0.930 / 0.914, farther 0.012 (seeds 7 / 11 / 3), false near 0.082 /
// 0.087 / 0.090 (seed 7: 29 body bins, stereo points where the sensor returned nothing, 0.7-0.9 of
// the true depth on the right (tree, car) and 0.13-0.3 of it beside the lamp and sign posts),
// head 0.737 / 0.789 / 0.711 (0.553 / 0.632 / 0.526 when the search for the overhang stopped at
// the bodies in front of it: the awning's valance behind the sign post).
TEST(PipelineHazards, StreetDualPassive) {
  const ScanScore s = run_scene("hazard_street", "dual", 12, true);
  SCOPED_TRACE(s.to_json());
  ASSERT_GT(s.body_bins, 200);
  EXPECT_GE(s.body_within_rate(), 0.90);
  EXPECT_LE(s.body_farther_rate(), 0.02);
  EXPECT_LE(s.false_near_rate(), 0.10);
  EXPECT_GE(s.head_detection_rate(), 0.70);
}
// Issue 10's full figures on the street in stereo and dual mode (target-not-met: see the two tests
// above for what is reached).
TEST(PipelineHazards, StreetStereo) {
  expect_figures(run_scene("hazard_street", "stereo", 12, true), true, true, false);
}
TEST(PipelineHazards, StreetDual) {
  expect_figures(run_scene("hazard_street", "dual", 12, true), true, true, false);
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

// The planar surfaces (ObstacleDetector::Params::use_planes) against the histogram alone, on the
// same rendered frames: two pipelines, one with the planes folded in. Step classification: each
// StepUp / StepDown surface is matched to the scene's known horizontal levels (hazard_stairs: the
// treads at -0.17 k, the stage at -0.45 m, the hatch's bottom at -0.9 m; steps: the treads at
// +0.16 k) by its centroid's world height (within 0.06 m), and is right when its role has the
// level's sign.
struct PlanePair {
  ScanScore off, on;
  int step_right = 0, step_wrong = 0, step_unmatched = 0;
  long objects_off = 0, objects_on = 0;  // measured obstacles (age 0), summed over the frames
  std::set<int> ids_off, ids_on;         // distinct ids of the measured obstacles
};

PlanePair run_plane_pair(const std::string& scene, const std::string& mode, int frames,
                         bool outdoor, std::uint64_t seed) {
  SimOptions o;
  o.frames = frames;
  o.seed = seed;
  o.render_stereo = mode != "structure";
  SimSource src(scene, o);
  Pipeline::Params p = outdoor ? Pipeline::Params::outdoor() : Pipeline::Params::indoor();
  p.set_mode(mode);
  p.obstacles.use_planes = false;
  Pipeline off(src.calibration(), p);
  p.obstacles.use_planes = true;
  if (const char* rms = std::getenv("TRAV_PLANE_RMS")) p.obstacles.plane_max_rms_m = std::stof(rms);
  Pipeline on(src.calibration(), p);
  std::vector<float> levels;
  if (scene == "hazard_stairs") {
    for (int k = 1; k <= 8; ++k) levels.push_back(-0.17f * static_cast<float>(k));
    levels.push_back(-0.45f);
    levels.push_back(-0.9f);
  } else if (scene == "steps") {
    for (int k = 1; k <= 8; ++k) levels.push_back(0.16f * static_cast<float>(k));
  }
  PlaneSegmenter seg(p.planes);
  PlaneSegmenter::Workspace seg_ws;
  PlaneSegmenter::Result planes;
  PlanePair out;
  FrameSet f;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const Pipeline::FrameResult& r0 = off.process(f);
    out.off.add(score_scan(r0.scan, f.gt_scan));
    for (const Obstacle& ob : r0.obstacles) {
      if (ob.age_frames > 0) continue;
      ++out.objects_off;
      out.ids_off.insert(ob.id);
    }
    const Pipeline::FrameResult& r = on.process(f);
    out.on.add(score_scan(r.scan, f.gt_scan));
    for (const Obstacle& ob : r.obstacles) {
      if (ob.age_frames > 0) continue;
      ++out.objects_on;
      out.ids_on.insert(ob.id);
    }
    if (levels.empty() || r.status != Status::Ok || !r.cloud) continue;
    seg({*r.cloud, r.depth_source, &r.plane, static_cast<float>(src.calibration().camera_height)},
        seg_ws, planes);
    for (const PlanarSurface& ps : planes.planes) {
      if (ps.role != PlaneRole::StepUp && ps.role != PlaneRole::StepDown) continue;
      float best = 1e9f, level = 0.f;
      for (float l : levels)
        if (std::fabs(ps.centroid.z() - l) < best) best = std::fabs(ps.centroid.z() - l), level = l;
      if (best > 0.06f) {
        ++out.step_unmatched;
        continue;
      }
      const bool right = (level < 0.f) == (ps.role == PlaneRole::StepDown);
      ++(right ? out.step_right : out.step_wrong);
    }
  }
  return out;
}

void print_rates(const ScanScore& s) {
  std::cout << std::fixed << std::setprecision(3) << s.body_within_rate() << " | "
            << s.body_farther_rate() << " | " << s.false_near_rate() << " | "
            << s.dropoff_detection_rate() << " (" << s.dropoff_bins << ") | "
            << s.head_detection_rate() << " (" << s.head_bins << ")";
}

// The figures of docs/stages/obstacles.md, "Planar surfaces" (not run by default: ~4 min on the
// shared machine). TRAV_PLANE_SEEDS (default "7,3,11"), TRAV_PLANE_SCENES (default the four),
// TRAV_PLANE_MODES (default "structure,dual"; 30 frames in structure mode, 12 in the others),
// TRAV_PLANE_RMS (obstacles.plane_max_rms_m of the pipeline with planes).
TEST(PipelineHazards, DISABLED_PlaneFigures) {
  auto env = [](const char* k, const char* d) {
    const char* v = std::getenv(k);
    return std::string(v ? v : d);
  };
  auto split = [](const std::string& t) {
    std::vector<std::string> out;
    std::size_t a = 0;
    while (a <= t.size()) {
      const std::size_t b = std::min(t.find(',', a), t.size());
      if (b > a) out.push_back(t.substr(a, b - a));
      a = b + 1;
    }
    return out;
  };
  std::cout << "| scene | mode | seed | frames | planes | body within | farther | false near | "
               "drop-off (bins) | head (bins) | objects | ids |\n"
               "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const std::string& scene :
       split(env("TRAV_PLANE_SCENES", "hazard_room,hazard_street,hazard_stairs,office"))) {
    for (const std::string& mode : split(env("TRAV_PLANE_MODES", "structure,dual"))) {
      for (const std::string& seed : split(env("TRAV_PLANE_SEEDS", "7,3,11"))) {
        const int frames = mode == "structure" ? 30 : 12;
        const PlanePair pp =
            run_plane_pair(scene, mode, frames, scene == "hazard_street", std::stoull(seed));
        for (int on = 0; on < 2; ++on) {
          std::cout << "| " << scene << " | " << mode << " | " << seed << " | " << frames << " | "
                    << (on ? "on" : "off") << " | ";
          print_rates(on ? pp.on : pp.off);
          std::cout << " | " << (on ? pp.objects_on : pp.objects_off) << " | "
                    << (on ? pp.ids_on : pp.ids_off).size() << " |\n";
        }
        if (pp.step_right + pp.step_wrong + pp.step_unmatched > 0)
          std::cout << "steps " << scene << " " << mode << " seed " << seed << ": right "
                    << pp.step_right << " wrong " << pp.step_wrong << " unmatched "
                    << pp.step_unmatched << "\n";
        std::cout << std::flush;
      }
    }
  }
  const PlanePair st = run_plane_pair("steps", "structure", 30, false, 7);
  std::cout << "steps steps structure seed 7: right " << st.step_right << " wrong " << st.step_wrong
            << " unmatched " << st.step_unmatched << "\n";
}

TEST(PipelineHazards, DangerousErrorEveryScene) {
  expect_safe(run_scene("hazard_room", "structure", 15, false));
  expect_safe(run_scene("hazard_street", "structure", 15, true));
  expect_safe(run_scene("hazard_stairs", "structure", 15, false));
}

}  // namespace
}  // namespace trav
