// DepthOdometry: known motion of a known room in, that motion out; a floor alone, a jump and bad
// input say "unknown" with the reason; on the simulator's walks the estimate follows the true pose.
#include "traversable/depth_odometry.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "hazard_setup.hpp"
#include "params_range.hpp"
#include "sanitizer_build.hpp"
#include "synthetic_camera.hpp"
#include "traversable/errors.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/simulator.hpp"
#include "traversable/world_frame_transformer.hpp"

namespace trav {
namespace {

constexpr float kPi = 3.14159265358979323846f;

// Ray-casts a box room (floor z = 0, walls x = +-wx, y = wy, optional box on the floor) from a
// camera at `pos` (world of the start), heading `heading_deg` (turned right), into the world
// cloud of that camera's own frame (origin on the floor below it).
struct Room {
  float wx = 2.f, wy = 6.f;
  bool walls = true;
  bool box = true;  // 0.5 x 0.5 x 0.6 m at (0.6, 3)
};

cv::Mat render(const Room& room, const CameraIntrinsics& K, const Eigen::Matrix3f& R, float h,
               const Eigen::Vector3f& pos, float heading_deg) {
  const float a = heading_deg * kPi / 180.f;
  // Frame axes in the start world: forward (sin a, cos a), right (cos a, -sin a).
  const Eigen::Vector3f right(std::cos(a), -std::sin(a), 0.f), fwd(std::sin(a), std::cos(a), 0.f);
  cv::Mat cloud(K.height, K.width, CV_32FC3, cv::Scalar::all(std::nanf("")));
  const Eigen::Vector3f c(pos.x(), pos.y(), h);
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3f rc((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.f);
      const Eigen::Vector3f rl = R * rc;  // in the frame's axes
      const Eigen::Vector3f d = rl.x() * right + rl.y() * fwd + rl.z() * Eigen::Vector3f::UnitZ();
      float best = 1e9f;
      auto plane = [&](int axis, float at, float lo0, float hi0, float lo1, float hi1) {
        if (std::fabs(d[axis]) < 1e-6f) return;
        const float s = (at - c[axis]) / d[axis];
        if (!(s > 0.f) || s >= best) return;
        const Eigen::Vector3f p = c + s * d;
        const int a0 = (axis + 1) % 3, a1 = (axis + 2) % 3;
        if (p[a0] < lo0 || p[a0] > hi0 || p[a1] < lo1 || p[a1] > hi1) return;
        best = s;
      };
      plane(2, 0.f, -room.wx, room.wx, -1.f, room.wy);  // floor: a0 = x, a1 = y
      if (room.walls) {
        plane(0, -room.wx, -1.f, room.wy, 0.f, 3.f);  // a0 = y, a1 = z
        plane(0, room.wx, -1.f, room.wy, 0.f, 3.f);
        plane(1, room.wy, 0.f, 3.f, -room.wx, room.wx);  // a0 = z, a1 = x
      }
      if (room.box) {
        plane(1, 2.75f, 0.f, 0.6f, 0.35f, 0.85f);    // front face
        plane(0, 0.35f, 2.75f, 3.25f, 0.f, 0.6f);    // left face
        plane(2, 0.6f, 0.35f, 0.85f, 2.75f, 3.25f);  // top
      }
      if (best > 1e8f || best * rc.norm() > 20.f) continue;
      const Eigen::Vector3f p = c + best * d - Eigen::Vector3f(pos.x(), pos.y(), 0.f);
      // Into the frame's own axes.
      cloud.at<cv::Vec3f>(v, u) = cv::Vec3f(p.dot(right), p.dot(fwd), p.z());
    }
  }
  return cloud;
}

DepthOdometry::Result two_frames(const Room& room, const Eigen::Vector3f& p0, float a0,
                                 const Eigen::Vector3f& p1, float a1, float imu_yaw) {
  const CameraIntrinsics K = test::vga_intrinsics();
  const Eigen::Matrix3f R = test::pitched_camera(20.f);
  const DepthOdometry odo({});
  DepthOdometry::State st;
  DepthOdometry::Result out;
  const cv::Mat c0 = render(room, K, R, 1.5f, p0, a0);
  odo({c0, nullptr, K, R, 1.5f, 0.f, Status::Ok}, st, out);
  EXPECT_FALSE(out.known);
  EXPECT_STREQ(out.why, "no previous frame");
  const cv::Mat c1 = render(room, K, R, 1.5f, p1, a1);
  odo({c1, nullptr, K, R, 1.5f, imu_yaw, Status::Ok}, st, out);
  return out;
}

// A walker 3 cm forward and 1 cm right, turning 1 deg right, in a box room: the translation in
// the second frame's axes to 2 mm and the turn to 0.05 deg (noise-free geometry: the error left
// is the projective pairing's, a fraction of a sample spacing).
TEST(DepthOdometry, RecoversAKnownStepInARoom) {
  const Room room;
  const Eigen::Vector3f p0(0.f, 0.f, 0.f), p1(0.01f, 0.03f, 0.f);
  const float a1 = 1.f;
  const DepthOdometry::Result out = two_frames(room, p0, 0.f, p1, a1, a1);
  ASSERT_TRUE(out.known) << out.why;
  // The displacement in the second frame's axes.
  const float a = a1 * kPi / 180.f;
  const Eigen::Vector3f right(std::cos(a), -std::sin(a), 0.f), fwd(std::sin(a), std::cos(a), 0.f);
  const Eigen::Vector3f d = p1 - p0;
  EXPECT_NEAR(out.translation_m.x(), d.dot(right), 0.002f);
  EXPECT_NEAR(out.translation_m.y(), d.dot(fwd), 0.002f);
  EXPECT_NEAR(out.translation_m.z(), 0.f, 0.002f);
  EXPECT_LT(out.rms_m, 0.005f);
  EXPECT_GT(out.pairs, 1000);
}

// Floor only: the horizontal translation is not fixed by anything in view, and the stage says so
// instead of reporting the seed.
TEST(DepthOdometry, FloorAloneIsUnknown) {
  Room room;
  room.walls = false;
  room.box = false;
  room.wx = 30.f;
  room.wy = 30.f;
  const DepthOdometry::Result out =
      two_frames(room, {0.f, 0.f, 0.f}, 0.f, {0.f, 0.03f, 0.f}, 0.f, 0.f);
  EXPECT_FALSE(out.known);
  EXPECT_STREQ(out.why, "the horizontal motion is not fixed by what is in view");
  EXPECT_GT(out.horizontal_sigma_m, 0.004f);
}

// A jump of 1 m between frames (a sequence that starts over) is no step of a walker.
TEST(DepthOdometry, AJumpIsUnknown) {
  const Room room;
  const DepthOdometry::Result out =
      two_frames(room, {0.f, 0.f, 0.f}, 0.f, {0.f, 1.0f, 0.f}, 0.f, 0.f);
  EXPECT_FALSE(out.known);
}

TEST(DepthOdometry, BadInputNamesTheThingAndAFrameNotUsableBreaksTheChain) {
  const CameraIntrinsics K = test::vga_intrinsics();
  const Eigen::Matrix3f R = test::pitched_camera(20.f);
  const DepthOdometry odo({});
  DepthOdometry::State st;
  DepthOdometry::Result out;
  const cv::Mat small(240, 320, CV_32FC3, cv::Scalar::all(0));
  try {
    odo({small, nullptr, K, R, 1.5f, 0.f, Status::Ok}, st, out);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("DepthOdometry: cloud is 320x240"), std::string::npos)
        << e.what();
  }
  const cv::Mat c0 = render(Room{}, K, R, 1.5f, {0.f, 0.f, 0.f}, 0.f);
  const cv::Mat src(240, 320, CV_8UC1, cv::Scalar(1));
  EXPECT_THROW(odo({c0, &src, K, R, 1.5f, 0.f, Status::Ok}, st, out), InputError);
  odo({c0, nullptr, K, R, 1.5f, 0.f, Status::Ok}, st, out);
  odo({c0, nullptr, K, R, 1.5f, 0.f, Status::Ok}, st, out);
  ASSERT_TRUE(out.known) << out.why;
  EXPECT_LT(out.translation_m.norm(), 1e-3f);
  // A frame that could not be judged (no cloud is read): unknown, and the next has no previous.
  odo({cv::Mat(), nullptr, K, R, 1.5f, 0.f, Status::NoGround}, st, out);
  EXPECT_FALSE(out.known);
  odo({c0, nullptr, K, R, 1.5f, 0.f, Status::Ok}, st, out);
  EXPECT_STREQ(out.why, "no previous frame");
  // No gyro: the turn is not known, and neither is the step.
  odo({c0, nullptr, K, R, 1.5f, 0.f, Status::Ok, false}, st, out);
  EXPECT_FALSE(out.known);
  EXPECT_STREQ(out.why, "no heading change (no gyro)");
  odo({c0, nullptr, K, R, 1.5f, 0.f, Status::Ok}, st, out);
  EXPECT_STREQ(out.why, "no previous frame");
  // NaN everywhere: too few pairs, never a motion.
  const cv::Mat nan(K.height, K.width, CV_32FC3, cv::Scalar::all(std::nanf("")));
  odo({nan, nullptr, K, R, 1.5f, 0.f, Status::Ok}, st, out);
  EXPECT_FALSE(out.known);
  EXPECT_STREQ(out.why, "too few pairs");
  DepthOdometry::Params bad;
  bad.sample_step = 3;
  EXPECT_THROW(DepthOdometry{bad}, ConfigError);  // names the field (EveryParameterHasBothBounds)
}

TEST(DepthOdometry, EveryParameterHasBothBounds) {
  using P = DepthOdometry::Params;
  using test::above;
  using test::expect_range;
  const P b;
  expect_range(b, &P::sample_step, "sample_step", 2, 0, 16, 18, "even, in [2, 16]");
  expect_range(b, &P::iterations, "iterations", 1, 0, 50, 51, "in [1, 50]");
  expect_range(b, &P::max_range_m, "max_range_m", above(0.5f), 0.5f, 20.f, above(20.f),
               "in (0.5, 20]");
  expect_range(b, &P::huber_m, "huber_m", 1e-4f, 0.f, 0.2f, above(0.2f), "in (0, 0.2]");
  expect_range(b, &P::pair_gate_m, "pair_gate_m", 1e-4f, 0.f, 1.f, above(1.f), "in (0, 1]");
  expect_range(b, &P::max_step_m, "max_step_m", 1e-4f, 0.f, 2.f, above(2.f), "in (0, 2]");
  expect_range(b, &P::min_pairs, "min_pairs", 10, 9, 100000, 100001, "in [10, 100000]");
  expect_range(b, &P::max_horizontal_sigma_m, "max_horizontal_sigma_m", 1e-5f, 0.f, 0.1f,
               above(0.1f), "in (0, 0.1]");
  expect_range(b, &P::max_rms_m, "max_rms_m", 1e-4f, 0.f, 0.2f, above(0.2f), "in (0, 0.2]");
}

// The simulator's walks. Truth: the camera's true displacement between the two frames' stamps, in
// the later frame's world axes (x right, y the optical axis' horizontal projection, z up).
// The world frame's axes at a true pose, as rows in the scene: x right, y the optical axis'
// horizontal projection, z up (WorldFrameTransformer's frame, origin below the camera).
Eigen::Matrix3d world_axes(const SimPose& pose) {
  const Eigen::Vector3d axis = pose.R_world_camera.col(2);
  Eigen::Vector3d fwd(axis.x(), axis.y(), 0.0);
  fwd.normalize();
  Eigen::Matrix3d B;
  B.row(0) = fwd.cross(Eigen::Vector3d::UnitZ()).transpose();
  B.row(1) = fwd.transpose();
  B.row(2) = Eigen::Vector3d::UnitZ().transpose();
  return B;
}

Eigen::Vector3f true_step(const SimPose& prev, const SimPose& pose) {
  return (world_axes(pose) * (pose.position - prev.position)).cast<float>();
}

struct WalkFigures {
  int frames = 0, known = 0;
  std::vector<float> err_m;                 // per known frame: horizontal |t - t_true|
  std::vector<Eigen::Vector2f> est, truth;  // per known frame
  float median_m = NAN, max_m = 0.f;
  float window_err_m = 0.f;  // worst |sum est - sum truth| over 15 consecutive known frames
  void finish() {
    for (std::size_t i = 0; i + 15 <= est.size(); ++i) {
      Eigen::Vector2f a = Eigen::Vector2f::Zero(), b = Eigen::Vector2f::Zero();
      for (std::size_t j = i; j < i + 15; ++j) {
        a += est[j];
        b += truth[j];
      }
      window_err_m = std::max(window_err_m, (a - b).norm());
    }
    std::sort(err_m.begin(), err_m.end());
    if (!err_m.empty()) {
      median_m = err_m[err_m.size() / 2];
      max_m = err_m.back();
    }
  }
  void add(const Eigen::Vector3f& est_t, const Eigen::Vector3f& true_t) {
    ++known;
    err_m.push_back((est_t - true_t).head<2>().norm());
    est.push_back(est_t.head<2>());
    truth.push_back(true_t.head<2>());
  }
  void print(const char* what) const {
    std::printf(
        "odometry %-32s known %2d of %2d, horizontal error median %.4f max %.4f m, "
        "15-frame window %.4f m\n",
        what, known, frames, median_m, max_m, window_err_m);
  }
};

int walk_frames(int release) { return test::kSanitizerBuild ? release / 3 : release; }

// Through the Pipeline: its attitude, its heading change, its registered sensor depth.
WalkFigures pipeline_walk(const std::string& scene, const std::string& mode, int frames) {
  const bool outdoor = sim_scene_info(scene)->outdoor;
  test::HazardSetup h = test::hazard_setup(mode, frames, 7, outdoor);
  SimSource src(scene, h.sim);
  Pipeline pipeline(src.calibration(), h.params);
  WalkFigures w;
  FrameSet f;
  SimPose prev;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const Pipeline::FrameResult& r = pipeline.process(f);
    const SimPose pose = src.pose_at(f.stamp);
    if (w.frames > 0 && r.odometry.known) w.add(r.odometry.translation_m, true_step(prev, pose));
    prev = pose;
    ++w.frames;
  }
  w.finish();
  w.print((scene + " " + mode).c_str());
  return w;
}

// The method alone: the simulator's noise-free depth and the true attitude and heading change.
WalkFigures exact_walk(const std::string& scene, int frames) {
  SimOptions o;
  o.frames = frames;
  o.render_stereo = false;
  SimSource src(scene, o);
  const CameraIntrinsics K = src.calibration().color;
  const DepthOdometry odo({});
  DepthOdometry::State st;
  DepthOdometry::Result out;
  const WorldFrameTransformer wft({});
  WorldFrameTransformer::Result world;
  WalkFigures w;
  FrameSet f;
  SimPose prev;
  double prev_heading = 0.0;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const SimPose pose = src.pose_at(f.stamp);
    const Eigen::Vector3d axis = pose.R_world_camera.col(2);
    const Eigen::Matrix3f R = (world_axes(pose) * pose.R_world_camera).cast<float>();
    const double heading = std::atan2(axis.x(), axis.y()) * 180.0 / M_PI;
    const auto h = static_cast<float>(pose.position.z());
    wft({f.gt_depth, K, R, h}, world);
    odo({world.cloud, nullptr, K, R, h, static_cast<float>(heading - prev_heading), Status::Ok}, st,
        out);
    if (w.frames > 0 && out.known) w.add(out.translation_m, true_step(prev, pose));
    prev = pose;
    prev_heading = heading;
    ++w.frames;
  }
  w.finish();
  w.print((scene + " noise-free depth").c_str());
  return w;
}

// Noise-free depth, true attitude: the step to a millimetre in every scene, the office's too.
TEST(DepthOdometry, NoiseFreeDepthAndTheTrueAttitudeGiveTheStepToAMillimetre) {
  for (const char* scene : {"office", "hazard_room", "hazard_stairs"}) {
    SCOPED_TRACE(scene);
    const WalkFigures w = exact_walk(scene, walk_frames(20));
    EXPECT_GE(w.known, w.frames - 2);
    EXPECT_LT(w.median_m, 0.001f);
    EXPECT_LT(w.max_m, 0.003f);
  }
}

// The structure sensor's depth (noise, dropouts, quantised disparity) through the Pipeline. The
// figures the moved memory's drift allowance rests on (ObstacleDetector::Params::moved_drift_m):
// measured seed 7, 60 frames: hazard_room median 1.8 mm, max 5.4 mm, 15 frames 2.3 cm;
// hazard_street 3.6 mm / 12.7 mm / 5.0 cm. In the office nothing within the sensor's 4 m faces
// along the walk but the quantisation's terraces, and the stage says it cannot tell.
TEST(DepthOdometry, FollowsTheSimulatorsWalksOnTheSensorsDepthOrSaysItCannot) {
  const int n = walk_frames(60);
  const WalkFigures room = pipeline_walk("hazard_room", "structure", n);
  EXPECT_GE(room.known, room.frames * 9 / 10);
  EXPECT_LT(room.median_m, 0.003f);
  EXPECT_LT(room.max_m, 0.01f);
  if (!test::kSanitizerBuild) {
    EXPECT_LT(room.window_err_m, 0.04f);
  }
  const WalkFigures street = pipeline_walk("hazard_street", "structure", n);
  EXPECT_GE(street.known, street.frames * 9 / 10);
  EXPECT_LT(street.median_m, 0.005f);
  EXPECT_LT(street.max_m, 0.02f);
  if (!test::kSanitizerBuild) {
    EXPECT_LT(street.window_err_m, 0.07f);
  }
  const WalkFigures office = pipeline_walk("office", "structure", n);
  EXPECT_LE(office.known, office.frames / 10);
  if (office.known > 0) {
    EXPECT_LT(office.max_m, 0.01f);
  }
}

// Stereo depth is not aligned (its errors of centimetres): stereo mode has no odometry, and the
// detector keeps its blind memory's unknown.
TEST(DepthOdometry, StereoModeHasNone) {
  const WalkFigures w = pipeline_walk("hazard_room", "stereo", 4);
  EXPECT_EQ(w.known, 0);
}

}  // namespace
}  // namespace trav
