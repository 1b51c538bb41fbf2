// The ground stage of stereo and dual mode (Pipeline::Params::ground_method): GroundRansac on the
// world cloud, VDisparityGround on the disparity, or both cross-checked, measured against each
// other on the simulator's stereo scenes (passive pair outdoors, active IR pair indoors), and the
// cross-check's disagreement reported as a status.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sanitizer_build.hpp"
#include "traversable/evaluation.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/simulator.hpp"

namespace trav {
namespace {

struct SceneCase {
  const char* scene;
  bool outdoor;  ///< passive pair, outdoor preset
  const char* mode;
};

// The frames of a scene rendered once (the three methods see the same frames).
struct Frames {
  Calibration calib;
  std::vector<FrameSet> frames;
  std::vector<SimPose> poses;  ///< the true pose of each frame
};

Frames render(const SceneCase& c, int n, std::uint64_t seed) {
  SimOptions o;
  o.frames = n;
  o.seed = seed;
  o.render_stereo = true;
  o.passive_stereo = c.outdoor;
  SimSource src(c.scene, o);
  Frames out;
  out.calib = src.calibration();
  FrameSet f;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    FrameSet copy = f;
    copy.color = f.color.clone();
    copy.depth = f.depth.clone();
    copy.ir_left = f.ir_left.clone();
    copy.ir_right = f.ir_right.clone();
    copy.gt_mask = f.gt_mask.clone();
    copy.gt_depth = f.gt_depth.clone();
    out.frames.push_back(std::move(copy));
    out.poses.push_back(src.pose_at(f.stamp));
  }
  return out;
}

Pipeline::Params params_for(const SceneCase& c, GroundMethod method) {
  Pipeline::Params p = c.outdoor ? Pipeline::Params::outdoor() : Pipeline::Params::indoor();
  p.set_mode(c.mode, c.outdoor);
  p.ground_method = method;
  return p;
}

struct MethodRun {
  ScoreSummary s;
  long ok = 0, compared = 0, agreed = 0;
  double max_angle = 0, max_height = 0;
  // The plane against the truth in the camera frame (independent of the attitude's error): the
  // angle between the planes' up vectors and the camera height error, summed over Ok frames.
  double truth_angle = 0, truth_height = 0;
  double mean_truth_angle() const { return ok > 0 ? truth_angle / double(ok) : 0.0; }
  double mean_truth_height() const { return ok > 0 ? truth_height / double(ok) : 0.0; }
};

MethodRun run(const Frames& f, const Pipeline::Params& p) {
  Pipeline pipeline(f.calib, p);
  MethodRun m;
  for (std::size_t i = 0; i < f.frames.size(); ++i) {
    const FrameSet& frame = f.frames[i];
    const Pipeline::FrameResult& r = pipeline.process(frame);
    if (r.status == Status::Ok) {
      const Eigen::Vector3d up_true =
          f.poses[i].R_world_camera.transpose() * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d up_est =
          r.attitude.R_world_camera.cast<double>().transpose() * r.plane.n.cast<double>();
      m.truth_angle +=
          std::acos(std::clamp(up_true.dot(up_est.normalized()), -1.0, 1.0)) * 180.0 / M_PI;
      const double h = r.plane.height_of(Eigen::Vector3f(0.f, 0.f, float(f.calib.camera_height)));
      m.truth_height += std::abs(h - f.poses[i].position.z());
    }
    m.s.add(score_frame(r.traversable, r.expanded, frame.gt_mask, frame.depth, r.status));
    m.ok += r.status == Status::Ok;
    if (r.ground_check.compared) {
      ++m.compared;
      m.agreed += r.ground_check.agree;
      m.max_angle = std::max(m.max_angle, double(r.ground_check.angle_deg));
      m.max_height = std::max(m.max_height, std::abs(double(r.ground_check.height_diff_m)));
    }
  }
  return m;
}

const SceneCase kCases[] = {
    {"school_road", true, "stereo"},   {"playground", true, "stereo"},
    {"hazard_street", true, "stereo"}, {"office", false, "stereo"},
    {"corridor", false, "stereo"},     {"hazard_room", false, "stereo"},
    {"office", false, "dual"},         {"hazard_room", false, "dual"},
};

// The figures docs/stages/vdisparity_ground.md ("In the pipeline") quotes: per scene, mode and
// method, frames with ground, detection rate, pixel precision, far recall (ground without depth).
TEST(PipelineGround, EachMethodOnTheStereoScenes) {
  constexpr int kFrames = test::frames_for_build(15, 4);
  const GroundMethod methods[] = {GroundMethod::Ransac, GroundMethod::VDisparity,
                                  GroundMethod::CrossCheck};
  for (const SceneCase& c : kCases) {
    const Frames f = render(c, kFrames, 7);
    MethodRun runs[3];
    for (int k = 0; k < 3; ++k) {
      runs[k] = run(f, params_for(c, methods[k]));
      const MethodRun& m = runs[k];
      char line[400];
      std::snprintf(line, sizeof line,
                    "ground %-13s %-6s %-11s ok %2ld/%d DR %.3f precision %.3f recall %.3f far "
                    "recall %.3f EE %.3f",
                    c.scene, c.mode, to_string(methods[k]), m.ok, kFrames, m.s.detection_rate(),
                    m.s.precision(), m.s.recall(), m.s.recall_without_depth(),
                    m.s.expansion_error());
      std::cout << line << " plane vs truth " << m.mean_truth_angle() << " deg "
                << m.mean_truth_height() << " m";
      if (m.compared > 0)
        std::cout << " agreed " << m.agreed << "/" << m.compared << " max angle " << m.max_angle
                  << " deg, max height " << m.max_height << " m";
      std::cout << "\n";
    }
    SCOPED_TRACE(std::string(c.scene) + " " + c.mode);
    const MethodRun &rs = runs[0], &vd = runs[1], &cc = runs[2];
    // Both find the ground in every frame; the planes agree within the cross-check's documented
    // tolerance (3 deg, 0.10 m) in every frame, so the cross-check judges every frame too.
    EXPECT_EQ(rs.ok, kFrames);
    EXPECT_EQ(vd.ok, kFrames);
    EXPECT_EQ(cc.compared, kFrames);
    EXPECT_EQ(cc.agreed, kFrames);
    // The measured difference the default rests on: RANSAC's plane is within 0.15 deg and 1 cm of
    // the truth on average, the v-disparity plane 0.5-0.7 deg and 1-2 cm
    // (docs/stages/vdisparity_ground.md).
    EXPECT_LT(rs.mean_truth_angle(), 0.2);
    EXPECT_LT(rs.mean_truth_height(), 0.01);
    EXPECT_LT(vd.mean_truth_angle(), 1.0);
    EXPECT_LT(vd.mean_truth_height(), 0.03);
    // ... and the pixel figures within 0.01 of each other over the whole sequence (a sanitizer
    // build's 4 frames are too few for a figure: school_road's recall is 0.03 apart on them).
    if (!test::kSanitizerBuild) {
      EXPECT_NEAR(vd.s.precision(), rs.s.precision(), 0.01);
      EXPECT_NEAR(vd.s.recall(), rs.s.recall(), 0.02);
    }
  }
}

// Issue 11 sec. 2's acceptance table (docs/stages/depth_enhancer.md, "Stereo and dual mode on the
// simulator"): DR, precision and far recall per scene in structure, stereo and dual mode, on the
// same frames. Slow (11 scenes x 15 frames x 3 modes, ~2 min in Release), so not in the gating
// suite: run it with --gtest_also_run_disabled_tests --gtest_filter='*AcceptanceTable*', and
// TRAV_SEED=N for another seed. Every frame of every scene must find its ground.
TEST(PipelineGround, DISABLED_AcceptanceTable) {
  constexpr int kFrames = 15;
  const char* env = std::getenv("TRAV_SEED");
  const std::uint64_t seed = env ? std::strtoull(env, nullptr, 10) : 7;
  for (const char* scene :
       {"school_road", "playground", "hazard_street", "open_field", "verge_street", "office",
        "corridor", "hazard_room", "dropoff", "steps", "hazard_stairs"}) {
    const bool outdoor = sim_scene_info(scene)->outdoor;
    const Frames f = render({scene, outdoor, "stereo"}, kFrames, seed);
    for (const char* mode : {"structure", "stereo", "dual"}) {
      const MethodRun m = run(f, params_for({scene, outdoor, mode}, GroundMethod::Ransac));
      std::printf("acceptance seed %llu %-13s %-9s DR %.3f precision %.4f far recall %.3f\n",
                  static_cast<unsigned long long>(seed), scene, mode, m.s.detection_rate(),
                  m.s.precision(), m.s.recall_without_depth());
      EXPECT_EQ(m.ok, kFrames) << scene << " " << mode;
    }
  }
}

// Issue 11 sec. 2 on the two scenes that were hardest for stereo mode, held at the figures they
// reach so that a regression fails (seed 11, not the seed 7 the stages were tuned on; 15 frames;
// docs/stages/depth_enhancer.md, "Stereo and dual mode on the simulator"). verge_street meets the
// targets in every mode (DR >= 0.97, stereo precision >= 0.97, dual within 0.01 of structure, far
// recall >= 0.7), asserted as such; on hazard_room far recall meets it in stereo and dual mode
// (since far stereo ends the occlusion shadows, Pipeline::Params::stereo_shadow_clear_*) and so
// does stereo precision (since the head-clearance memory, Pipeline::Params::head_memory_frames),
// asserted too. The other bounds are the present figures less a margin (0.005 in precision, 0.02
// in far recall).
TEST(PipelineGround, StereoAndDualOnTheVergeAndTheClutteredRoom) {
  if (test::kSanitizerBuild) GTEST_SKIP() << "figures need the whole sequence (release)";
  struct Bound {
    const char* scene;
    const char* mode;
    double dr, precision, far_recall;
  };
  // Measured (seed 11): verge_street structure 1.00 / 0.975 / 0.970, stereo 1.00 / 0.985 / 0.977
  // (0.87 / 0.956 / 0.979 before the off-plane stereo test), dual 1.00 / 0.975 / 0.982;
  // hazard_room structure 1.00 / 0.965 / 0.748, stereo 1.00 / 0.9791 / 0.739 (0.9646 / 0.741
  // before the head-clearance memory, 0.9611 / 0.630 before far stereo ended the shadows, 0.953 /
  // 0.642 before the off-plane stereo test), dual 1.00 / 0.9793 / 0.763 (0.9709 / 0.764 before
  // the memory, 0.9680 / 0.698 before far stereo) (DR / precision / far recall).
  const Bound bounds[] = {
      {"verge_street", "structure", 0.99, 0.970, 0.95},
      {"verge_street", "stereo", 0.99, 0.979, 0.955},
      {"verge_street", "dual", 0.99, 0.970, 0.96},
      {"hazard_room", "structure", 0.99, 0.960, 0.73},
      {"hazard_room", "stereo", 0.99, 0.974, 0.72},
      {"hazard_room", "dual", 0.99, 0.974, 0.74},
  };
  double structure_precision = 0.0;
  for (const char* scene : {"verge_street", "hazard_room"}) {
    const bool outdoor = sim_scene_info(scene)->outdoor;
    const Frames f = render({scene, outdoor, "stereo"}, 15, 11);
    for (const Bound& b : bounds) {
      if (std::string(b.scene) != scene) continue;
      const MethodRun m = run(f, params_for({scene, outdoor, b.mode}, GroundMethod::Ransac));
      SCOPED_TRACE(std::string(scene) + " " + b.mode + " " + m.s.to_json());
      std::printf("seed 11 %-13s %-9s DR %.3f precision %.4f far recall %.3f\n", scene, b.mode,
                  m.s.detection_rate(), m.s.precision(), m.s.recall_without_depth());
      EXPECT_EQ(m.ok, 15);
      EXPECT_GE(m.s.detection_rate(), b.dr);
      EXPECT_GE(m.s.precision(), b.precision);
      EXPECT_GE(m.s.recall_without_depth(), b.far_recall);
      if (std::string(scene) == "hazard_room" && std::string(b.mode) != "structure") {
        EXPECT_GE(m.s.recall_without_depth(), 0.7);  // the far-recall target, met
        if (std::string(b.mode) == "stereo") {
          EXPECT_GE(m.s.precision(), 0.97);  // the stereo precision target, met
        }
      }
      if (std::string(scene) == "verge_street") {  // the targets, met
        EXPECT_GE(m.s.detection_rate(), 0.97);
        if (std::string(b.mode) == "stereo") {
          EXPECT_GE(m.s.precision(), 0.97);
        }
        EXPECT_GE(m.s.recall_without_depth(), 0.7);
      }
      if (std::string(b.mode) == "structure") structure_precision = m.s.precision();
      // Dual mode's precision within 0.01 of structure mode's on the same frames (met).
      if (std::string(b.mode) == "dual") {
        EXPECT_GE(m.s.precision(), structure_precision - 0.01);
      }
    }
  }
}

// Far stereo in the grower (Pipeline::Params::stereo_shadow_clear_*, stereo_far_head_clearance;
// docs/stages/grower_and_sonifier.md, "Far stereo ends the occlusion shadow"), on hazard_room
// (seed 11, 15 frames), each rule against its control. Measured: stereo mode precision / far
// recall 0.9611 / 0.630 with neither, 0.9594 / 0.757 with the shadow rule alone, 0.9646 / 0.741
// with both; dual mode 0.9680 / 0.698, 0.9690 / 0.777, 0.9709 / 0.764. The shadow rule is what
// reaches the far floor beyond the carton, the bag and the table; alone it also reaches floor under
// overhangs seen only in far stereo (the table's far half, the upper cabinet), which the far head
// clearance takes away again, with the seeds under them, so that together precision is above
// where it was.
TEST(PipelineGround, FarStereoEndsShadowsAndBarsTheFloorUnderFarOverhangs) {
  if (test::kSanitizerBuild) GTEST_SKIP() << "figures need the whole sequence (release)";
  const Frames f = render({"hazard_room", false, "stereo"}, 15, 11);
  for (const char* mode : {"stereo", "dual"}) {
    SCOPED_TRACE(mode);
    // The far stereo rules alone: the head-clearance memory, which builds on the far head
    // clearance, is measured by HeadMemoryBarsTheFloorUnderATableTopOutOfView.
    Pipeline::Params p = params_for({"hazard_room", false, mode}, GroundMethod::Ransac);
    p.head_memory_frames = 0;
    Pipeline::Params neither = p, shadow_only = p;
    neither.stereo_shadow_clear_sigmas = 0.f;
    shadow_only.stereo_far_head_clearance = false;
    const MethodRun both_on = run(f, p), off = run(f, neither), alone = run(f, shadow_only);
    std::printf(
        "far stereo %s: neither %.4f / %.3f, shadow rule alone %.4f / %.3f, both %.4f / "
        "%.3f (precision / far recall)\n",
        mode, off.s.precision(), off.s.recall_without_depth(), alone.s.precision(),
        alone.s.recall_without_depth(), both_on.s.precision(), both_on.s.recall_without_depth());
    EXPECT_EQ(both_on.ok, 15);
    EXPECT_GE(both_on.s.detection_rate(), 0.99);
    // The shadow rule: far recall up by > 0.05 (measured +0.111 stereo, +0.066 dual).
    EXPECT_GT(both_on.s.recall_without_depth(), off.s.recall_without_depth() + 0.05);
    EXPECT_GT(alone.s.recall_without_depth(), off.s.recall_without_depth() + 0.05);
    // The far head clearance: precision up by > 0.001 against the shadow rule alone (measured
    // +0.0052 stereo, +0.0019 dual), and above where it was without either (+0.0035, +0.0029).
    EXPECT_GT(both_on.s.precision(), alone.s.precision() + 0.001);
    EXPECT_GT(both_on.s.precision(), off.s.precision() + 0.001);
  }
}

// The head-clearance memory (Pipeline::Params::head_memory_frames; docs/stages/
// grower_and_sonifier.md, "Head-clearance memory") on hazard_room (seed 11, 15 frames), against
// the same pipeline without it. The table (top 0.74 m, 2.0-2.9 m ahead, 0.5-1.5 m right) passes
// out of the image's right side as the walker nears it, and part of its top is seen only in stereo
// the noise test takes away: RANSAC then seeded the floor under it in every frame. Remembered, the
// cells bar that floor: stereo precision 0.9646 -> 0.9791, dual 0.9709 -> 0.9793, far recall
// 0.741 -> 0.739 and 0.764 -> 0.763; of the pixels it takes away, about three in four are false
// ground.
TEST(PipelineGround, HeadMemoryBarsTheFloorUnderATableTopOutOfView) {
  if (test::kSanitizerBuild) GTEST_SKIP() << "figures need the whole sequence (release)";
  const Frames f = render({"hazard_room", false, "stereo"}, 15, 11);
  for (const char* mode : {"stereo", "dual"}) {
    SCOPED_TRACE(mode);
    const Pipeline::Params p = params_for({"hazard_room", false, mode}, GroundMethod::Ransac);
    ASSERT_GT(p.head_memory_frames, 0);  // on by default
    Pipeline::Params off = p;
    off.head_memory_frames = 0;
    Pipeline with(f.calib, p), without(f.calib, off);
    ScoreSummary s_with, s_without;
    long taken_false = 0, taken_true = 0, recalled_frames = 0;
    for (const FrameSet& frame : f.frames) {
      const Pipeline::FrameResult& a = without.process(frame);
      ASSERT_EQ(a.status, Status::Ok);
      EXPECT_EQ(a.head_memory_cells, 0);
      s_without.add(score_frame(a.traversable, a.expanded, frame.gt_mask, frame.depth, a.status));
      const cv::Mat trav_without = a.traversable.clone();
      const Pipeline::FrameResult& b = with.process(frame);
      ASSERT_EQ(b.status, Status::Ok);
      s_with.add(score_frame(b.traversable, b.expanded, frame.gt_mask, frame.depth, b.status));
      recalled_frames += b.head_memory_cells > 0;
      for (int v = 0; v < frame.gt_mask.rows; ++v)
        for (int u = 0; u < frame.gt_mask.cols; ++u) {
          if (trav_without.at<std::uint8_t>(v, u) == 0 || b.traversable.at<std::uint8_t>(v, u))
            continue;
          (frame.gt_mask.at<std::uint8_t>(v, u) ? taken_true : taken_false) += 1;
        }
    }
    std::printf(
        "head memory %s: precision %.4f -> %.4f, far recall %.3f -> %.3f, DR %.3f -> %.3f; taken "
        "away %ld false, %ld true ground pixels; recalled in %ld of 15 frames\n",
        mode, s_without.precision(), s_with.precision(), s_without.recall_without_depth(),
        s_with.recall_without_depth(), s_without.detection_rate(), s_with.detection_rate(),
        taken_false, taken_true, recalled_frames);
    // A cell is recalled once found overhung in two frames (head_memory_min_seen): from the third
    // frame on, every frame recalls cells.
    EXPECT_EQ(recalled_frames, 13);
    EXPECT_EQ(s_with.detection_rate(), s_without.detection_rate());
    // Precision up by > 0.01 in stereo mode (measured +0.0145) to the target, > 0.005 in
    // dual mode (measured +0.0084); far recall within 0.005 (measured -0.002, -0.001).
    const double gain = std::string(mode) == "stereo" ? 0.01 : 0.005;
    EXPECT_GT(s_with.precision(), s_without.precision() + gain);
    EXPECT_GE(s_with.precision(), 0.97);
    EXPECT_GT(s_with.recall_without_depth(), s_without.recall_without_depth() - 0.005);
    // What it takes away is mostly false ground (measured 0.76 and 0.72 of it: 22.7 k false, 7.3 k
    // true pixels in stereo mode, 14.3 k and 5.5 k in dual mode).
    EXPECT_GT(double(taken_false), 2.0 / 3.0 * double(taken_false + taken_true));
  }
}

// Where the false positives of a mode come from (issue 11 sec. 2; docs/stages/depth_enhancer.md,
// "Where stereo mode's false ground was"): every traversable pixel the truth says is not, by the
// true height of what it sees (from gt_depth and the true pose; scene z = 0 is the user's level),
// its horizontal distance, and how the grower took it: a seed (RANSAC inlier), grown with measured
// depth (the depth the ground stages saw), grown where only untrusted stereo depth was, where depth
// was filled, or where there was none (colour only). TRAV_SCENES (comma list; default verge_street
// and hazard_room), TRAV_MODE (stereo), TRAV_SEED (7), TRAV_FRAMES (15); TRAV_DUMP_DIR writes an
// overlay per frame (green TP, blue FN; FP: magenta seed, red grown with depth, yellow grown on
// untrusted stereo, orange filled, white colour only). It also prints the true height of a sample
// of the true positives (0 when the back-projection is right). A diagnostic: asserts nothing.
TEST(PipelineGround, DISABLED_FalsePositiveBreakdown) {
  auto env = [](const char* k, const char* d) {
    const char* v = std::getenv(k);
    return std::string(v != nullptr ? v : d);
  };
  const std::uint64_t seed = std::strtoull(env("TRAV_SEED", "7").c_str(), nullptr, 10);
  const int n = std::atoi(env("TRAV_FRAMES", "15").c_str());
  const std::string mode = env("TRAV_MODE", "stereo"), dump = env("TRAV_DUMP_DIR", "");
  std::stringstream scenes(env("TRAV_SCENES", "verge_street,hazard_room"));
  const char* kHow[] = {"seed", "grown+measured", "grown+stereo", "grown+filled", "grown+none"};
  const char* kHeight[] = {"< -0.05",    "-0.05..-0.02", "level", "0.02..0.08",
                           "0.08..0.15", "0.15..0.5",    "> 0.5", "sky"};
  const double kRange[] = {2.0, 3.5, 6.0, 10.0, 1e9};
  const char* kRangeName[] = {"0-2", "2-3.5", "3.5-6", "6-10", ">10"};
  for (std::string scene; std::getline(scenes, scene, ',');) {
    const bool outdoor = sim_scene_info(scene)->outdoor;
    const Frames f = render({scene.c_str(), outdoor, "stereo"}, n, seed);
    Pipeline pipeline(f.calib,
                      params_for({scene.c_str(), outdoor, mode.c_str()}, GroundMethod::Ransac));
    const CameraIntrinsics& K = f.calib.color;
    long count[5][8][5] = {};
    std::map<std::pair<int, int>, long> where;       // FP per 0.5 m cell of the scene (x, y)
    std::map<std::pair<int, int>, long> far_missed;  // missed ground without sensor depth, per cell
    long tp = 0, fp = 0;
    std::vector<double> tp_height;  // true heights of a subsample of the true positives (check)
    // Mean height above the estimated plane of the true ground's stereo pixels, by their depth:
    // the bias of the stereo heights (off-plane stereo, Params::stereo_offplane_bias_px).
    double ground_h[5] = {}, ground_n[5] = {};
    ScoreSummary sum;
    for (std::size_t i = 0; i < f.frames.size(); ++i) {
      const FrameSet& fr = f.frames[i];
      const Pipeline::FrameResult& r = pipeline.process(fr);
      sum.add(score_frame(r.traversable, r.expanded, fr.gt_mask, fr.depth, r.status));
      if (r.status != Status::Ok) {
        std::printf("frame %zu: %s\n", i, r.reason.c_str());
        continue;
      }
      cv::Mat overlay;
      if (!dump.empty()) overlay = fr.color.clone();
      long frame_fp = 0;
      for (int v = 0; v < fr.gt_mask.rows; ++v)
        for (int u = 0; u < fr.gt_mask.cols; ++u) {
          const bool t = r.traversable.at<std::uint8_t>(v, u) != 0;
          const bool g = fr.gt_mask.at<std::uint8_t>(v, u) != 0;
          cv::Vec3b* px = overlay.empty() ? nullptr : &overlay.at<cv::Vec3b>(v, u);
          auto tint = [&](cv::Vec3b c, float a) {
            if (px != nullptr)
              for (int k = 0; k < 3; ++k)
                (*px)[k] = cv::saturate_cast<std::uint8_t>((1 - a) * (*px)[k] + a * c[k]);
          };
          if (t && g) {
            ++tp;
            tint({0, 255, 0}, 0.35f);
          }
          if (!t && g) {
            const bool barred =
                r.offplane_barrier != nullptr && r.offplane_barrier->at<std::uint8_t>(v, u) != 0;
            tint(barred ? cv::Vec3b{128, 0, 64} : cv::Vec3b{255, 0, 0}, barred ? 0.6f : 0.35f);
          }
          if (!t && g && !(fr.depth.at<float>(v, u) > 0.f) && fr.gt_depth.at<float>(v, u) > 0.f) {
            const double zz = fr.gt_depth.at<float>(v, u);
            const Eigen::Vector3d x =
                f.poses[i].R_world_camera *
                    Eigen::Vector3d((u - K.cx) / K.fx * zz, (v - K.cy) / K.fy * zz, zz) +
                f.poses[i].position;
            ++far_missed[{static_cast<int>(std::floor(x.x() / 0.5)),
                          static_cast<int>(std::floor(x.y() / 0.5))}];
          }
          if (t && g && fr.gt_depth.at<float>(v, u) > 0.f && (u % 16) == 0 && (v % 16) == 0) {
            const double zz = fr.gt_depth.at<float>(v, u);
            const Eigen::Vector3d x =
                f.poses[i].R_world_camera *
                    Eigen::Vector3d((u - K.cx) / K.fx * zz, (v - K.cy) / K.fy * zz, zz) +
                f.poses[i].position;
            tp_height.push_back(x.z());
          }
          if (g && r.depth_source != nullptr && r.depth_source->at<std::uint8_t>(v, u) == 2) {
            const cv::Vec3f q = r.cloud->at<cv::Vec3f>(v, u);
            const double zs = r.depth->at<float>(v, u);
            if (std::isfinite(q[0]) && zs > 0.0) {
              int b = 0;
              while (zs > kRange[b]) ++b;
              ground_h[b] += r.plane.height_of(Eigen::Vector3f(q[0], q[1], q[2]));
              ground_n[b] += 1.0;
            }
          }
          if (!t || g) continue;
          ++fp;
          ++frame_fp;
          int how = 0;
          if (r.prelim_mask.at<std::uint8_t>(v, u) == 0) {
            const std::uint8_t src =
                r.depth_source != nullptr ? r.depth_source->at<std::uint8_t>(v, u) : 1;
            const bool measured =
                r.measured_depth != nullptr ? r.measured_depth->at<float>(v, u) > 0.f : src != 0;
            how = measured ? 1 : src == 2 ? 2 : src == 3 ? 3 : 4;
          }
          const cv::Vec3b kColour[] = {
              {255, 0, 255}, {0, 0, 255}, {0, 255, 255}, {0, 140, 255}, {255, 255, 255}};
          tint(kColour[how], 0.8f);
          const double z = fr.gt_depth.at<float>(v, u);
          int hb = 7, rb = 4;
          if (z > 0.0) {
            const Eigen::Vector3d cam((u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z);
            const Eigen::Vector3d x = f.poses[i].R_world_camera * cam + f.poses[i].position;
            const double hz = x.z();
            ++where[{static_cast<int>(std::floor(x.x() / 0.5)),
                     static_cast<int>(std::floor(x.y() / 0.5))}];
            hb = hz < -0.05   ? 0
                 : hz < -0.02 ? 1
                 : hz <= 0.02 ? 2
                 : hz < 0.08  ? 3
                 : hz < 0.15  ? 4
                 : hz < 0.5   ? 5
                              : 6;
            const double range =
                std::hypot(x.x() - f.poses[i].position.x(), x.y() - f.poses[i].position.y());
            rb = 0;
            while (range > kRange[rb]) ++rb;
          }
          ++count[how][hb][rb];
        }
      std::printf("%s %s seed %llu frame %2zu: FP %6ld\n", scene.c_str(), mode.c_str(),
                  static_cast<unsigned long long>(seed), i, frame_fp);
      if (!overlay.empty()) {
        std::filesystem::create_directories(dump);
        char name[64];
        std::snprintf(name, sizeof name, "/%s_%s_s%llu_%02zu.png", scene.c_str(), mode.c_str(),
                      static_cast<unsigned long long>(seed), i);
        cv::imwrite(dump + name, overlay);
      }
    }
    std::printf("%s %s seed %llu: DR %.3f precision %.4f far recall %.3f (TP %ld FP %ld)\n",
                scene.c_str(), mode.c_str(), static_cast<unsigned long long>(seed),
                sum.detection_rate(), sum.precision(), sum.recall_without_depth(), tp, fp);
    std::printf("  true ground's stereo heights above the plane, mean by stereo depth:");
    for (int b = 0; b < 5; ++b)
      std::printf(" %s m %.3f (%.0f px)", kRangeName[b],
                  ground_n[b] > 0 ? ground_h[b] / ground_n[b] : 0.0, ground_n[b]);
    std::printf("\n");
    std::sort(tp_height.begin(), tp_height.end());
    if (!tp_height.empty())
      std::printf("  true height of true positives: 1%% %.3f, median %.3f, 99%% %.3f m\n",
                  tp_height[tp_height.size() / 100], tp_height[tp_height.size() / 2],
                  tp_height[tp_height.size() * 99 / 100]);
    std::printf("  %-15s %-13s %8s %8s %8s %8s %8s %6s\n", "how", "true height", kRangeName[0],
                kRangeName[1], kRangeName[2], kRangeName[3], kRangeName[4], "% FP");
    for (int h = 0; h < 5; ++h)
      for (int b = 0; b < 8; ++b) {
        long row = 0;
        for (int k = 0; k < 5; ++k) row += count[h][b][k];
        if (row == 0) continue;
        std::printf("  %-15s %-13s %8ld %8ld %8ld %8ld %8ld %6.1f\n", kHow[h], kHeight[b],
                    count[h][b][0], count[h][b][1], count[h][b][2], count[h][b][3], count[h][b][4],
                    100.0 * double(row) / double(std::max(fp, 1L)));
      }
    std::vector<std::pair<long, std::pair<int, int>>> cells;
    for (const auto& [cell, k] : where) cells.push_back({k, cell});
    std::sort(cells.rbegin(), cells.rend());
    std::printf("  FP by scene cell (x, y in 0.5 m):");
    for (std::size_t k = 0; k < std::min<std::size_t>(cells.size(), 14); ++k)
      std::printf(" [%.1f,%.1f) %ld", 0.5 * cells[k].second.first, 0.5 * cells[k].second.second,
                  cells[k].first);
    std::printf("\n");
    cells.clear();
    for (const auto& [cell, k] : far_missed) cells.push_back({k, cell});
    std::sort(cells.rbegin(), cells.rend());
    std::printf("  missed ground without sensor depth by scene cell:");
    for (std::size_t k = 0; k < std::min<std::size_t>(cells.size(), 14); ++k)
      std::printf(" [%.1f,%.1f) %ld", 0.5 * cells[k].second.first, 0.5 * cells[k].second.second,
                  cells[k].first);
    std::printf("\n");
  }
}

// What stops the growth of the ground without sensor depth (issue 11 sec. 2, hazard_room's far
// recall): the scene in a mode (TRAV_SCENES, TRAV_MODE, TRAV_SEED as above) with one barrier or
// threshold of the grower taken away at a time, and what that does to far recall and precision.
// A diagnostic: asserts nothing.
TEST(PipelineGround, DISABLED_FarRecallAblation) {
  auto env = [](const char* k, const char* d) {
    const char* v = std::getenv(k);
    return std::string(v != nullptr ? v : d);
  };
  const std::uint64_t seed = std::strtoull(env("TRAV_SEED", "7").c_str(), nullptr, 10);
  const std::string mode = env("TRAV_MODE", "dual");
  std::stringstream scenes(env("TRAV_SCENES", "hazard_room"));
  for (std::string scene; std::getline(scenes, scene, ',');) {
    const bool outdoor = sim_scene_info(scene)->outdoor;
    const Frames f = render({scene.c_str(), outdoor, "stereo"}, 15, seed);
    const Pipeline::Params base =
        params_for({scene.c_str(), outdoor, mode.c_str()}, GroundMethod::Ransac);
    struct Variant {
      const char* name;
      std::function<void(Pipeline::Params&)> change;
    };
    const Variant variants[] = {
        {"as is", [](Pipeline::Params&) {}},
        {"no shadow clear", [](Pipeline::Params& p) { p.stereo_shadow_clear_sigmas = 0.f; }},
        {"no far head clearance", [](Pipeline::Params& p) { p.stereo_far_head_clearance = false; }},
        {"2 sigma", [](Pipeline::Params& p) { p.stereo_shadow_clear_sigmas = 2.f; }},
        {"clear 1.5 sigma", [](Pipeline::Params& p) { p.stereo_shadow_clear_sigmas = 1.5f; }},
        {"clear 1.5 sigma cap 0.08",
         [](Pipeline::Params& p) {
           p.stereo_shadow_clear_sigmas = 1.5f;
           p.stereo_shadow_clear_max_m = 0.08f;
         }},
        {"clear 2 sigma cap 0.08",
         [](Pipeline::Params& p) { p.stereo_shadow_clear_max_m = 0.08f; }},
        {"clear 1 sigma cap 0.04",
         [](Pipeline::Params& p) {
           p.stereo_shadow_clear_sigmas = 1.f;
           p.stereo_shadow_clear_max_m = 0.04f;
         }},
        {"clear 1 sigma", [](Pipeline::Params& p) { p.stereo_shadow_clear_sigmas = 1.f; }},
        {"no walls", [](Pipeline::Params& p) { p.walls.max_planes = 0; }},
        {"no obstacle barrier", [](Pipeline::Params& p) { p.obstacles.write_barrier = false; }},
        {"no offplane", [](Pipeline::Params& p) { p.stereo_offplane_cell_px = 0; }},
        {"no shadow", [](Pipeline::Params& p) { p.grow.shadow_run_px = 0; }},
        {"no soft edge", [](Pipeline::Params& p) { p.grow.soft_edge_value = 0.f; }},
        {"no barrier margin",
         [](Pipeline::Params& p) { p.grow.colour_only_barrier_margin = false; }},
        {"no head clearance", [](Pipeline::Params& p) { p.grow.head_clearance_m = 0.f; }},
        {"strict = loose colour",
         [](Pipeline::Params& p) {
           p.grow.hue_strict_deg = p.grow.hue_loose_deg;
           p.grow.grey_strict = p.grow.grey_loose;
         }},
        {"canny x2",
         [](Pipeline::Params& p) {
           p.grow.canny_low *= 2;
           p.grow.canny_high *= 2;
         }},
        {"no noise test", [](Pipeline::Params& p) { p.stereo_noise_gain = 0.f; }},
        {"no stereo for grower", [](Pipeline::Params& p) { p.stereo_disparity_sigma_px = 10.f; }},
        {"height tol x2", [](Pipeline::Params& p) { p.grow.ground_height_tol_m *= 2; }},
        {"steps x2",
         [](Pipeline::Params& p) {
           p.grow.max_height_step_m *= 2;
           p.grow.max_depth_step_ratio *= 2;
         }},
    };
    for (const Variant& var : variants) {
      Pipeline::Params p = base;
      var.change(p);
      const MethodRun m = run(f, p);
      std::printf(
          "%s %s seed %llu %-22s DR %.3f precision %.4f far recall %.3f (far TP %ld of %ld)\n",
          scene.c_str(), mode.c_str(), static_cast<unsigned long long>(seed), var.name,
          m.s.detection_rate(), m.s.precision(), m.s.recall_without_depth(), m.s.tp_without_depth,
          m.s.gt_without_depth);
    }
  }
}

// A stereo calibration whose baseline is 15 % too long (a bad rig calibration): in dual mode the
// sensor depth keeps RANSAC's plane right while the v-disparity height is 15 % too high. The
// cross-check refuses every frame with a status and both figures, never choosing one silently; with
// the true baseline it judges them all.
TEST(PipelineGround, CrossCheckDisagreementIsAStatusNeverASilentChoice) {
  const SceneCase c{"office", false, "dual"};
  Frames f = render(c, 4, 3);
  const Pipeline::Params p = params_for(c, GroundMethod::CrossCheck);
  {
    const MethodRun good = run(f, p);
    EXPECT_EQ(good.ok, 4);
    EXPECT_EQ(good.agreed, 4);
  }
  f.calib.stereo.baseline *= 1.15;
  Pipeline pipeline(f.calib, p);
  for (const FrameSet& frame : f.frames) {
    const Pipeline::FrameResult& r = pipeline.process(frame);
    EXPECT_EQ(r.status, Status::NoGround);
    EXPECT_EQ(r.ground_check.method, GroundMethod::CrossCheck);
    EXPECT_TRUE(r.ground_check.compared);
    EXPECT_FALSE(r.ground_check.agree);
    EXPECT_GT(r.ground_check.height_diff_m, 0.15f);  // 15 % of ~1.55 m
    EXPECT_NE(r.reason.find("v-disparity and RANSAC disagree"), std::string::npos) << r.reason;
    EXPECT_EQ(cv::countNonZero(r.traversable), 0);
    for (const Cue& cue : r.cues) EXPECT_EQ(cue.state, CueState::Unknown);
  }
  // The same bad rig with the v-disparity ground alone is taken at its word (its height is the
  // stage's): the cross-check is what catches a bad calibration.
  Pipeline alone(f.calib, params_for(c, GroundMethod::VDisparity));
  const Pipeline::FrameResult& r = alone.process(f.frames[0]);
  EXPECT_EQ(r.status, Status::Ok) << r.reason;
  EXPECT_GT(r.ground_check.vdisparity_height_m, 1.7f);
}

// Structure mode has no disparity: whatever ground.method says, RANSAC runs, and the frame says so.
TEST(PipelineGround, StructureModeAlwaysUsesRansacAndSaysSo) {
  SimOptions o;
  o.frames = 2;
  o.render_stereo = false;
  SimSource src("office", o);
  Pipeline::Params p = Pipeline::Params::indoor();
  p.ground_method = GroundMethod::VDisparity;
  Pipeline pipeline(src.calibration(), p);
  FrameSet f;
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok);
  const Pipeline::FrameResult& r = pipeline.process(f);
  EXPECT_EQ(r.status, Status::Ok) << r.reason;
  EXPECT_EQ(r.ground_check.method, GroundMethod::Ransac);
  EXPECT_FALSE(r.ground_check.vdisparity_ran);
}

// Issue 11 sec. 6 through the pipeline with the v-disparity ground: a pair of different sizes, one
// eye black or saturated: a status with the reason, nothing traversable, every cue unknown.
TEST(PipelineGround, BadPairsGiveAStatusWithTheVDisparityGround) {
  const SceneCase c{"school_road", true, "stereo"};
  const Frames f = render(c, 1, 7);
  for (const GroundMethod m : {GroundMethod::VDisparity, GroundMethod::CrossCheck}) {
    Pipeline pipeline(f.calib, params_for(c, m));
    struct Bad {
      const char* what;
      FrameSet frame;
    };
    std::vector<Bad> bad;
    FrameSet small = f.frames[0];
    cv::resize(f.frames[0].ir_right, small.ir_right, cv::Size(320, 240));
    bad.push_back({"sizes differ", small});
    for (const int value : {0, 255}) {
      FrameSet eye = f.frames[0];
      eye.ir_left = cv::Mat(f.frames[0].ir_left.size(), CV_8UC1, cv::Scalar(value));
      bad.push_back({value == 0 ? "black" : "saturated", eye});
    }
    for (const Bad& b : bad) {
      SCOPED_TRACE(std::string(to_string(m)) + " " + b.what);
      const Pipeline::FrameResult& r = pipeline.process(b.frame);
      EXPECT_NE(r.status, Status::Ok);
      EXPECT_NE(r.reason.find(b.what), std::string::npos) << r.reason;
      EXPECT_FALSE(r.ground_check.vdisparity_ran);  // never a ground from that disparity
      EXPECT_EQ(cv::countNonZero(r.traversable), 0);
      for (const Cue& cue : r.cues) EXPECT_EQ(cue.state, CueState::Unknown);
    }
    // The good frame after them is judged again.
    EXPECT_EQ(pipeline.process(f.frames[0]).status, Status::Ok);
  }
}

}  // namespace
}  // namespace trav
