// The ground stage of stereo and dual mode (Pipeline::Params::ground_method): GroundRansac on the
// world cloud, VDisparityGround on the disparity, or both cross-checked, measured against each
// other on the simulator's stereo scenes (passive pair outdoors, active IR pair indoors), and the
// cross-check's disagreement reported as a status.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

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
  constexpr int kFrames = 15;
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
    // ... and the pixel figures within 0.01 of each other.
    EXPECT_NEAR(vd.s.precision(), rs.s.precision(), 0.01);
    EXPECT_NEAR(vd.s.recall(), rs.s.recall(), 0.02);
  }
}

}  // namespace
}  // namespace trav
