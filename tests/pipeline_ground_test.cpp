// The ground stage of stereo and dual mode (Pipeline::Params::ground_method): GroundRansac on the
// world cloud, VDisparityGround on the disparity, or both cross-checked, measured against each
// other on the simulator's stereo scenes (passive pair outdoors, active IR pair indoors), and the
// cross-check's disagreement reported as a status.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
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
