// VDisparityGround on analytic disparity maps of a known ground (pitch, height, roll), the two roll
// compensations and the two line fits against each other, the roll sign, no-IMU behaviour, walls,
// bad input, the cross-check with GroundRansac, and real stereo (KITTI odometry, camera ~1.65 m).
#include "traversable/vdisparity_ground.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <opencv2/imgcodecs.hpp>

#include "synthetic_camera.hpp"
#include "traversable/depth_enhancer.hpp"
#include "traversable/encodable_space.hpp"
#include "traversable/errors.hpp"
#include "traversable/ground_ransac.hpp"
#include "traversable/stereo_matcher.hpp"
#include "traversable/world_frame_transformer.hpp"

namespace trav {
namespace {

constexpr double kB = 0.07;  // the simulator's baseline
using Method = VDisparityGround::RollCompensation;
using Fit = VDisparityGround::LineFit;

CameraIntrinsics camera() {
  CameraIntrinsics K = test::vga_intrinsics();
  K.fx = K.fy = 575.0;
  return K;
}

VDisparityGround::Camera vd_camera(const CameraIntrinsics& K, double baseline = kB) {
  return {K.fx, K.fy, K.cx, K.cy, baseline};
}

// Disparity of a level ground `h` below a camera with attitude R, optionally a wall (a vertical
// plane `wall_y` m ahead, facing the camera) standing on it. `wall_px` marks wall pixels more than
// 0.15 m above the ground. Depth also fills `depth` (for the RANSAC cross-check).
struct Scene {
  cv::Mat disparity, depth, wall_px, ground_px;
};
Scene render(const CameraIntrinsics& K, const Eigen::Matrix3f& R, double h, double noise_px,
             double wall_y = -1.0, unsigned seed = 7) {
  Scene s;
  s.disparity.create(K.height, K.width, CV_32FC1);
  s.depth.create(K.height, K.width, CV_32FC1);
  s.wall_px = cv::Mat::zeros(K.height, K.width, CV_8UC1);
  s.ground_px = cv::Mat::zeros(K.height, K.width, CV_8UC1);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise_px);
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d c((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      const Eigen::Vector3d d = R.cast<double>() * c;  // world direction per unit depth
      double z = -1.0;
      bool wall = false;
      if (d.z() < 0.0) z = h / -d.z();
      if (wall_y > 0.0 && d.y() > 0.0) {
        const double zw = wall_y / d.y();
        if (z < 0.0 || zw < z) {
          z = zw;
          wall = h + zw * d.z() > 0.15;  // height of the hit above the ground
        }
      }
      float disp = -1.f;
      if (z > 0.0) {
        disp = static_cast<float>(K.fx * kB / z + (noise_px > 0 ? n(rng) : 0.0));
        if (wall)
          s.wall_px.at<std::uint8_t>(v, u) = 255;
        else if (!(wall_y > 0.0 && d.y() > 0.0 && wall_y / d.y() <= z + 1e-9))
          s.ground_px.at<std::uint8_t>(v, u) = 255;
      }
      s.disparity.at<float>(v, u) = disp > 0.3f ? disp : -1.f;
      s.depth.at<float>(v, u) = z > 0.0 ? static_cast<float>(z) : 0.f;
    }
  }
  return s;
}

constexpr float kNoImu = std::numeric_limits<float>::quiet_NaN();

VDisparityGround::Result run(const Scene& s, const CameraIntrinsics& K, float roll_deg,
                             VDisparityGround::Params p = {}, float pitch_deg = kNoImu) {
  const VDisparityGround vd(p);
  VDisparityGround::Workspace ws;
  VDisparityGround::Result out;
  vd({s.disparity, vd_camera(K), roll_deg, pitch_deg}, ws, out);
  return out;
}

// Fraction of `truth` pixels that the mask holds.
double covered(const cv::Mat& mask, const cv::Mat& truth) {
  const int t = cv::countNonZero(truth);
  cv::Mat both;
  cv::bitwise_and(mask, truth, both);
  return t > 0 ? static_cast<double>(cv::countNonZero(both)) / t : 0.0;
}

// Ground-row spread: RMS, over the ground pixels of a noise-free disparity image, of the distance
// (rows) between a pixel's compensated row and the row the TRUE ground line d = a v' + b gives for
// its disparity. Exact: the row remapped by the header's formula; Rotate: the pixel's row in the
// rotated image (the workspace keeps it). 0 = every ground pixel lands on the line.
double ground_row_spread(const cv::Mat& disparity, const cv::Mat& ground, const CameraIntrinsics& K,
                         double pitch_deg, double h, double roll_deg, bool rotated) {
  const double t = pitch_deg * M_PI / 180.0, r = roll_deg * M_PI / 180.0;
  const double a = K.fx * kB * std::cos(t) / (h * K.fy);
  const double b = K.fx * kB * std::sin(t) / h - a * K.cy;
  double s2 = 0;
  long n = 0;
  for (int v = 0; v < disparity.rows; ++v) {
    for (int u = 0; u < disparity.cols; ++u) {
      const float d = disparity.at<float>(v, u);
      if (!(d > 1.f) || (!rotated && ground.at<std::uint8_t>(v, u) == 0)) continue;
      const double vr =
          rotated
              ? v
              : K.cy + K.fy * (std::sin(r) * (u - K.cx) / K.fx + std::cos(r) * (v - K.cy) / K.fy);
      const double dr = vr - (d - b) / a;
      if (rotated && std::abs(dr) > 20.0) continue;  // not ground (the rotated image has no mask)
      s2 += dr * dr;
      ++n;
    }
  }
  return n > 0 ? std::sqrt(s2 / n) : 1e9;
}

TEST(VDisparityGround, RecoversPitchAndHeightOfALevelGround) {
  const CameraIntrinsics K = camera();
  for (const auto& [pitch, h] :
       {std::pair{20.0, 1.5}, std::pair{10.0, 1.2}, std::pair{35.0, 1.75}}) {
    const Scene s = render(K, test::pitched_camera(static_cast<float>(pitch)), h, 0.15);
    for (Fit fit : {Fit::Ransac, Fit::Hough}) {
      SCOPED_TRACE(testing::Message()
                   << "pitch " << pitch << " h " << h << " fit " << static_cast<int>(fit));
      VDisparityGround::Params p;
      p.fit = fit;
      const VDisparityGround::Result r = run(s, K, 0.f, p);
      ASSERT_EQ(r.status, Status::Ok) << r.reason;
      EXPECT_TRUE(r.roll_compensated);
      EXPECT_NEAR(r.pitch_deg, pitch, 0.3);
      EXPECT_NEAR(r.camera_height_m, h, 0.02 * h);
      EXPECT_GT(covered(r.ground_mask, s.ground_px), 0.95);
      EXPECT_NEAR(r.horizon_row, K.cy - K.fy * std::tan(pitch * M_PI / 180.0), 3.0);
    }
  }
}

// A ground that is level up to `y0` m ahead and then rises at `slope_deg` (falls when negative),
// or, with `step_m`, steps up by that much there (a kerb: the same slope, not a slope change).
// `ground_px` marks both parts; `far_px` the part beyond y0. Returns the break row (the image row
// of the ground point y0 ahead on the optical axis' vertical plane).
struct RampScene {
  cv::Mat disparity, ground_px, far_px;
  double break_row = 0.0;
};
RampScene render_ramp(const CameraIntrinsics& K, const Eigen::Matrix3f& R, double h, double y0,
                      double slope_deg, double step_m, double noise_px) {
  RampScene s;
  s.disparity.create(K.height, K.width, CV_32FC1);
  s.ground_px = cv::Mat::zeros(K.height, K.width, CV_8UC1);
  s.far_px = cv::Mat::zeros(K.height, K.width, CV_8UC1);
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, noise_px);
  const double ta = std::tan(slope_deg * M_PI / 180.0);
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d d =
          R.cast<double>() * Eigen::Vector3d((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      double z = -1.0;
      bool far = false;
      if (d.z() < 0.0 && (h / -d.z()) * d.y() < y0) {
        z = h / -d.z();
      } else {
        // beyond y0: the plane z = step + (y - y0) tan(a) seen from (0, 0, h)
        const double den = d.y() * ta - d.z();
        const double t = den > 1e-9 ? (h - step_m + y0 * ta) / den : -1.0;
        if (t > 0.0 && t * d.y() >= y0) {
          z = t;
          far = true;
        }
      }
      float disp = -1.f;
      if (z > 0.0 && z < 60.0) {
        disp = static_cast<float>(K.fx * kB / z + n(rng));
        s.ground_px.at<std::uint8_t>(v, u) = 255;
        if (far) s.far_px.at<std::uint8_t>(v, u) = 255;
      }
      s.disparity.at<float>(v, u) = disp > 0.3f ? disp : -1.f;
    }
  }
  const Eigen::Vector3d pc =
      R.cast<double>().transpose() * (Eigen::Vector3d(0.0, y0, 0.0) - Eigen::Vector3d(0, 0, h));
  s.break_row = K.cy + K.fy * pc.y() / pc.z();
  return s;
}

// Issue 11: "the ground fitted as a line (or piecewise line for a changing slope)". The ground
// changes slope at a known row: the piecewise fit finds the break within 3 rows, the slope change
// within 0.5 deg, keeps the near segment's pitch and height, and its mask holds the ground on both
// sides; with one line the far part is lost. A level ground and a kerb (a step, no slope change)
// stay one segment, the line unchanged.
TEST(VDisparityGround, PiecewiseLineFollowsAGroundThatChangesSlopeAtAKnownRow) {
  const CameraIntrinsics K = camera();
  const double pitch = 20.0, h = 1.5;
  const Eigen::Matrix3f R = test::pitched_camera(static_cast<float>(pitch));
  VDisparityGround::Params piecewise;
  piecewise.piecewise = true;
  for (const double slope : {8.0, -6.0}) {
    SCOPED_TRACE(testing::Message() << "slope " << slope);
    const RampScene s = render_ramp(K, R, h, 4.0, slope, 0.0, 0.1);
    const VDisparityGround vd(piecewise);
    VDisparityGround::Workspace ws;
    VDisparityGround::Result r;
    vd({s.disparity, vd_camera(K), 0.f, static_cast<float>(pitch)}, ws, r);
    ASSERT_EQ(r.status, Status::Ok) << r.reason;
    ASSERT_EQ(r.segments, 2);
    EXPECT_NEAR(r.break_row, s.break_row, 3.0);
    EXPECT_NEAR(r.slope_change_deg, slope, 0.5);
    EXPECT_NEAR(r.pitch_deg, pitch, 0.3);
    EXPECT_NEAR(r.camera_height_m, h, 0.02 * h);
    EXPECT_GT(covered(r.ground_mask, s.ground_px), 0.95);
    EXPECT_GT(covered(r.ground_mask, s.far_px), 0.90);
    std::printf("slope %+.0f deg at row %.1f: break row %.1f, change %.2f deg, far part %.3f\n",
                slope, s.break_row, r.break_row, r.slope_change_deg,
                covered(r.ground_mask, s.far_px));
    // One line: the near part only (the far part is off it by more than the tolerance).
    const VDisparityGround::Result one = run({s.disparity, {}, {}, {}}, K, 0.f, {}, pitch);
    ASSERT_EQ(one.status, Status::Ok) << one.reason;
    EXPECT_EQ(one.segments, 1);
    EXPECT_LT(covered(one.ground_mask, s.far_px), 0.6);
  }
  // A level ground and a 0.15 m kerb 4 m ahead: one segment.
  for (const double step : {0.0, 0.15}) {
    SCOPED_TRACE(testing::Message() << "step " << step);
    const RampScene s = render_ramp(K, R, h, 4.0, 0.0, step, 0.1);
    const VDisparityGround vd(piecewise);
    VDisparityGround::Workspace ws;
    VDisparityGround::Result r;
    vd({s.disparity, vd_camera(K), 0.f, static_cast<float>(pitch)}, ws, r);
    ASSERT_EQ(r.status, Status::Ok) << r.reason;
    EXPECT_EQ(r.segments, 1);
    // ... the same line as without the piecewise fit (on the kerb that line is pulled by the
    // raised part's rows: pitch 20.8 deg; the kerb is the grower's and the obstacles' to judge).
    const VDisparityGround::Result one = run({s.disparity, {}, {}, {}}, K, 0.f, {}, pitch);
    EXPECT_EQ(r.slope, one.slope);
    EXPECT_EQ(r.intercept, one.intercept);
    if (step == 0.0) {
      EXPECT_NEAR(r.pitch_deg, pitch, 0.3);
    }
  }
}

TEST(VDisparityGround, BothRollCompensationsRecoverTheGroundUpTo30Degrees) {
  const CameraIntrinsics K = camera();
  std::printf(
      "| roll deg | exact: row spread px | rotate (cubic): row spread px | exact pitch err | "
      "rotate pitch err |\n");
  for (float roll : {0.f, 10.f, 20.f, 30.f}) {
    const Eigen::Matrix3f R = test::rolled_camera(20.f, roll);
    const Scene clean = render(K, R, 1.5, 0.0);
    const Scene s = render(K, R, 1.5, 0.1);
    const float measured_roll = EncodableSpace::roll_deg(R);  // what the pipeline passes
    EXPECT_NEAR(measured_roll, roll, 1e-3);
    double spread[2] = {0, 0}, perr[2] = {0, 0};
    int k = 0;
    for (Method m : {Method::Exact, Method::Rotate}) {
      SCOPED_TRACE(testing::Message() << "roll " << roll << " method " << static_cast<int>(m));
      VDisparityGround::Params p;
      p.roll_compensation = m;
      const VDisparityGround vd(p);
      VDisparityGround::Workspace ws;
      VDisparityGround::Result r;
      vd({s.disparity, vd_camera(K), measured_roll, 20.f}, ws, r);
      ASSERT_EQ(r.status, Status::Ok) << r.reason;
      EXPECT_NEAR(r.pitch_deg, 20.0, 0.5);  // the un-rolled pitch of R_pitch * Rz(roll)
      EXPECT_NEAR(r.camera_height_m, 1.5, 0.04);
      EXPECT_GT(covered(r.ground_mask, s.ground_px), 0.93);
      perr[k] = std::abs(r.pitch_deg - 20.0);
      // The spread of the method itself, on the noise-free image.
      VDisparityGround::Result rc;
      vd({clean.disparity, vd_camera(K), measured_roll, 20.f}, ws, rc);
      spread[k] =
          m == Method::Exact || roll == 0.f
              ? ground_row_spread(clean.disparity, clean.ground_px, K, 20.0, 1.5, roll, false)
              : ground_row_spread(ws.rotated(), clean.ground_px, K, 20.0, 1.5, roll, true);
      ++k;
    }
    std::printf("| %4.0f | %.3f | %.3f | %.3f | %.3f |\n", roll, spread[0], spread[1], perr[0],
                perr[1]);
    EXPECT_LT(spread[0], 0.01);              // exact: every ground pixel on its row
    EXPECT_LE(spread[0], spread[1] + 1e-9);  // resampling never does better
  }
}

TEST(VDisparityGround, RollSignIsPinned) {
  // Right side down by 15 deg: compensating with +15 collapses the ground onto one line; -15
  // doubles the roll instead and smears it over many rows.
  const CameraIntrinsics K = camera();
  const Eigen::Matrix3f R = test::rolled_camera(20.f, 15.f);
  EXPECT_GT(EncodableSpace::roll_deg(R),
            14.f);  // the attitude's roll is positive for right side down
  const Scene s = render(K, R, 1.5, 0.1);
  const VDisparityGround::Result right = run(s, K, 15.f, {}, 20.f);
  const VDisparityGround::Result wrong = run(s, K, -15.f, {}, 20.f);
  ASSERT_EQ(right.status, Status::Ok);
  EXPECT_GT(covered(right.ground_mask, s.ground_px), 0.95);
  if (wrong.status == Status::Ok) {
    EXPECT_LT(covered(wrong.ground_mask, s.ground_px), 0.5);
  }
}

TEST(VDisparityGround, WithoutImuItEstimatesOrWidensAndSaysSoOrRefuses) {
  const CameraIntrinsics K = camera();
  const Scene s = render(K, test::rolled_camera(20.f, 5.f), 1.5, 0.1);
  // Roll taken as a known 0: the 5 deg roll leaves the sides of the ground out.
  const VDisparityGround::Result level = run(s, K, 0.f);
  ASSERT_EQ(level.status, Status::Ok);
  EXPECT_LT(covered(level.ground_mask, s.ground_px), 0.8);

  const VDisparityGround::Result estimated = run(s, K, kNoImu);
  ASSERT_EQ(estimated.status, Status::Ok) << estimated.reason;
  EXPECT_FALSE(estimated.roll_compensated);
  EXPECT_TRUE(estimated.roll_estimated);
  EXPECT_NEAR(estimated.roll_deg, 5.0, 0.3);
  EXPECT_NEAR(estimated.camera_height_m, 1.5, 0.03);
  EXPECT_GT(covered(estimated.ground_mask, s.ground_px), 0.95);

  VDisparityGround::Params widen;
  widen.no_roll = VDisparityGround::NoRollPolicy::Widen;
  const VDisparityGround::Result widened = run(s, K, kNoImu, widen);
  ASSERT_EQ(widened.status, Status::Ok) << widened.reason;
  EXPECT_FALSE(widened.roll_compensated);
  EXPECT_FALSE(widened.roll_estimated);
  EXPECT_GT(covered(widened.ground_mask, s.ground_px),
            covered(level.ground_mask, s.ground_px) + 0.1);

  VDisparityGround::Params refuse;
  refuse.no_roll = VDisparityGround::NoRollPolicy::Refuse;
  const VDisparityGround::Result refused = run(s, K, kNoImu, refuse);
  EXPECT_EQ(refused.status, Status::NoImu);
  EXPECT_EQ(cv::countNonZero(refused.ground_mask), 0);
}

TEST(VDisparityGround, AWallIsNotGround) {
  const CameraIntrinsics K = camera();
  const Scene s = render(K, test::pitched_camera(15.f), 1.5, 0.15, /*wall_y=*/4.0);
  ASSERT_GT(cv::countNonZero(s.wall_px), 20000);
  const VDisparityGround::Result r = run(s, K, 0.f, {}, 15.f);
  ASSERT_EQ(r.status, Status::Ok) << r.reason;
  EXPECT_NEAR(r.pitch_deg, 15.0, 0.5);
  EXPECT_NEAR(r.camera_height_m, 1.5, 0.05);
  EXPECT_LT(covered(r.ground_mask, s.wall_px), 0.02);
  EXPECT_GT(covered(r.ground_mask, s.ground_px), 0.9);
}

TEST(VDisparityGround, NoGroundAndBadInputAreReported) {
  const CameraIntrinsics K = camera();
  // A camera pitched 30 deg up sees only a wall 2 m ahead. In v-disparity that wall is exactly a
  // ground seen from a camera pitched 60 deg down at 2 m: only the IMU's pitch tells them apart.
  const Scene wall = render(K, test::pitched_camera(-30.f), 1.5, 0.1, 2.0);
  ASSERT_EQ(cv::countNonZero(wall.ground_px), 0);
  const VDisparityGround::Result r = run(wall, K, 0.f, {}, -30.f);
  EXPECT_EQ(r.status, Status::NoGround) << r.reason;
  EXPECT_EQ(cv::countNonZero(r.ground_mask), 0);

  const cv::Mat none(K.height, K.width, CV_32FC1, cv::Scalar(-1.f));
  Scene empty;
  empty.disparity = none;
  EXPECT_EQ(run(empty, K, 0.f).status, Status::InsufficientDepth);
  Scene nan;
  nan.disparity =
      cv::Mat(K.height, K.width, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  EXPECT_EQ(run(nan, K, 0.f).status, Status::InsufficientDepth);

  const VDisparityGround vd({});
  VDisparityGround::Workspace ws;
  VDisparityGround::Result out;
  const cv::Mat u8(K.height, K.width, CV_8UC1, cv::Scalar(10));
  EXPECT_THROW(vd({u8, vd_camera(K), 0.f}, ws, out), InputError);
  EXPECT_THROW(vd({none, vd_camera(K, 0.0), 0.f}, ws, out), InputError);

  VDisparityGround::Params bad;
  bad.max_disparity = 2;
  bad.min_height_m = 5.f;
  try {
    VDisparityGround v(bad);
    FAIL();
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("max_disparity = 2"), std::string::npos) << m;
    EXPECT_NE(m.find("min_height_m = 5"), std::string::npos) << m;
  }
}

TEST(VDisparityGround, TwoThreadsGiveTheSameResult) {
  const CameraIntrinsics K = camera();
  const Scene s = render(K, test::rolled_camera(25.f, 7.f), 1.6, 0.2, 5.0);
  VDisparityGround::Params p1, p2;
  p2.num_threads = 2;
  const VDisparityGround::Result a = run(s, K, 7.f, p1, 25.f);
  const VDisparityGround::Result b = run(s, K, 7.f, p2, 25.f);
  ASSERT_EQ(a.status, Status::Ok);
  EXPECT_EQ(a.slope, b.slope);
  EXPECT_EQ(a.intercept, b.intercept);
  EXPECT_EQ(cv::norm(a.ground_mask, b.ground_mask, cv::NORM_L1), 0.0);
}

TEST(VDisparityGround, AgreesWithGroundRansacOnTheSameFrame) {
  const CameraIntrinsics K = camera();
  const Eigen::Matrix3f R = test::rolled_camera(22.f, 5.f);
  const Scene s = render(K, R, 1.5, 0.1, 6.0);
  const VDisparityGround::Result vd =
      run(s, K, EncodableSpace::roll_deg(R), {}, EncodableSpace::tilt_deg(R));
  ASSERT_EQ(vd.status, Status::Ok);

  WorldFrameTransformer transform({});
  WorldFrameTransformer::Result world;
  transform({s.depth, K, R, 1.5f}, world);
  GroundRansac ransac(GroundRansac::indoor());
  GroundRansac::Workspace rws;
  GroundRansac::Result ground;
  ransac({world.cloud, nullptr}, rws, ground);
  ASSERT_EQ(ground.status, Status::Ok);
  const GroundAgreement g = compare_grounds(vd, ground.plane, R, 1.5f);
  EXPECT_TRUE(g.agree);
  EXPECT_LT(g.angle_deg, 0.5f);
  EXPECT_LT(std::abs(g.height_diff_m), 0.03f);
  // An attitude 8 deg off (a bad IMU) makes them disagree: a status, never a silent choice.
  const GroundAgreement off =
      compare_grounds(vd, ground.plane, test::rolled_camera(30.f, 5.f), 1.5f);
  EXPECT_FALSE(off.agree);
  EXPECT_GT(off.angle_deg, 7.f);
}

TEST(VDisparityGroundReal, KittiStreetHasTheRigsHeightAndALevelPitch) {
  // KITTI odometry 00: the camera is about 1.65 m above the road, nearly level (README).
  const std::string data = TRAV_DATA_DIR;
  const cv::Mat left =
      cv::imread(data + "/stereo_kitti_odometry_pair/left.png", cv::IMREAD_GRAYSCALE);
  const cv::Mat right =
      cv::imread(data + "/stereo_kitti_odometry_pair/right.png", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(left.empty() || right.empty());
  for (const StereoKind kind : {StereoKind::Elas, StereoKind::Sgbm}) {
    SCOPED_TRACE(to_string(kind));
    StereoParams sp;
    sp.num_disparities = 96;
    sp.preset = ElasPreset::Passive;
    const auto matcher = make_stereo_matcher(kind, sp);
    StereoMatcher::Workspace mws;
    cv::Mat disparity;
    matcher->compute(left, right, mws, disparity);
    VDisparityGround::Params p;
    p.max_disparity = 96;
    p.max_pitch_deg = 30.f;
    const VDisparityGround vd(p);
    VDisparityGround::Workspace ws;
    VDisparityGround::Result r;
    // No IMU with this pair: the stage estimates the roll from the data (the road is cambered and
    // the car rolled by about a degree: with the roll taken as a known 0, the left half of the road
    // falls outside the tolerance).
    vd({disparity, {718.856, 718.856, 607.1928, 185.2157, 0.537}, kNoImu, kNoImu}, ws, r);
    EXPECT_FALSE(r.roll_compensated);
    EXPECT_TRUE(r.roll_estimated);
    std::printf("KITTI %s: estimated roll %.2f deg\n", to_string(kind), r.roll_deg);
    ASSERT_EQ(r.status, Status::Ok) << r.reason;
    std::printf("KITTI %s: pitch %.2f deg, height %.3f m, inlier rows %d, ground px %d\n",
                to_string(kind), r.pitch_deg, r.camera_height_m, r.inlier_rows, r.ground_px);
    EXPECT_NEAR(r.camera_height_m, 1.65, 0.15);
    EXPECT_NEAR(r.pitch_deg, 0.0, 3.0);
    // The road fills most of the lower half: most of the bottom quarter's valid pixels are ground.
    const cv::Rect bottom(0, left.rows * 3 / 4, left.cols, left.rows / 4);
    const cv::Mat valid = disparity(bottom) > 0.f;
    EXPECT_GT(
        static_cast<double>(cv::countNonZero(r.ground_mask(bottom))) / cv::countNonZero(valid),
        0.6);
  }
}

// Pairs without calibration (libelas urban, PCL car pair): an assumed camera (f = 700 px, B = 0.5
// m) scales height and pitch, not which pixels lie on the line, so only the masks are judged,
// against rectangles labelled by hand on the left images (road, facades, cars, cyclists, the car's
// bonnet).
struct Region {
  cv::Rect rect;
  double min_fraction, max_fraction;  // of the region's valid-disparity pixels marked ground
  const char* what;
};

TEST(VDisparityGroundReal, UncalibratedStreetPairsFindTheRoadAndNotTheObstacles) {
  const std::string data = TRAV_DATA_DIR;
  struct Case {
    std::string left, right;
    int disparities;
    std::vector<Region> regions;
  };
  const std::vector<Case> cases = {
      {"/stereo_libelas_urban/urban1_left.png",
       "/stereo_libelas_urban/urban1_right.png",
       128,
       {{{350, 300, 450, 85}, 0.8, 1.0, "tram-track road"},
        {{1000, 0, 340, 200}, 0.0, 0.01, "facade"},
        {{225, 150, 230, 35}, 0.0, 0.1, "parked cars (bodies above the wheels)"}}},
      {"/stereo_libelas_urban/urban4_left.png",
       "/stereo_libelas_urban/urban4_right.png",
       128,
       {{{500, 300, 500, 85}, 0.8, 1.0, "road"},
        {{200, 140, 100, 120}, 0.0, 0.05, "cyclist"},
        {{290, 150, 180, 110}, 0.0, 0.1, "parked car"}}},
      {"/stereo_pcl_car_pair/stereo_left.png",
       "/stereo_pcl_car_pair/stereo_right.png",
       64,
       {{{0, 230, 640, 90}, 0.3, 1.0, "paved area"},
        {{200, 380, 360, 99}, 0.0, 0.05, "bonnet"},
        {{150, 0, 350, 150}, 0.0, 0.01, "tree and sky"}}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.left);
    const cv::Mat left = cv::imread(data + c.left, cv::IMREAD_GRAYSCALE);
    const cv::Mat right = cv::imread(data + c.right, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(left.empty() || right.empty());
    StereoParams sp;
    sp.num_disparities = c.disparities;
    sp.preset = ElasPreset::Passive;
    const auto matcher = make_stereo_matcher(StereoKind::Elas, sp);
    StereoMatcher::Workspace mws;
    cv::Mat disparity;
    matcher->compute(left, right, mws, disparity);
    VDisparityGround::Params p;
    p.max_disparity = c.disparities;
    p.min_height_m = 0.1f;  // the assumed f B scales the height
    p.max_height_m = 10.f;
    const VDisparityGround vd(p);
    VDisparityGround::Workspace ws;
    VDisparityGround::Result r;
    vd({disparity, {700.0, 700.0, left.cols / 2.0, left.rows / 2.0, 0.5}, kNoImu, kNoImu}, ws, r);
    ASSERT_EQ(r.status, Status::Ok) << r.reason;
    for (const Region& g : c.regions) {
      const cv::Mat valid = disparity(g.rect) > 0.f;
      const int n = cv::countNonZero(valid);
      ASSERT_GT(n, 100) << g.what;
      const double f = static_cast<double>(cv::countNonZero(r.ground_mask(g.rect))) / n;
      EXPECT_GE(f, g.min_fraction) << g.what;
      EXPECT_LE(f, g.max_fraction) << g.what;
    }
  }
}

}  // namespace
}  // namespace trav

// Last include of this file (it replaces malloc; see the header).
#include "malloc_counter.hpp"

namespace trav {
namespace {

// The default (Exact) path. Rotate does not qualify: cv::warpAffine allocates its block buffers on
// every call (about 300 allocations a frame at 640x480 in OpenCV 4.6); it is kept as the paper's
// method, measured against Exact (docs/stages/vdisparity_ground.md).
// EuRoC V1_01 (MAV standing on the floor of the Vicon room; raw cam0/cam1, radial-tangential,
// rectified here; 200 Hz IMU): the roll and pitch of the rectified left camera come from the
// accelerometer at rest (gravity in the IMU = body frame, through T_B_c0 and the rectification).
// The floor fills about 60 % of the view (data README). Extrinsics from the two sensor.yaml (as in
// depth_enhancer_test).
StereoCalibration euroc_calibration() {
  StereoCalibration st;
  st.present = true;
  st.has_raw = true;
  auto cam = [](double fu, double fv, double cu, double cv, std::array<double, 5> d) {
    CameraIntrinsics K;
    K.width = 752;
    K.height = 480;
    K.fx = fu;
    K.fy = fv;
    K.cx = cu;
    K.cy = cv;
    K.dist = d;
    return K;
  };
  st.left_raw = cam(458.654, 457.296, 367.215, 248.375,
                    {-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05, 0});
  st.right_raw = cam(457.587, 456.134, 379.999, 255.238,
                     {-0.28368365, 0.07451284, -0.00010473, -3.55590700e-05, 0});
  Eigen::Matrix4d T_B_c0, T_B_c1;
  T_B_c0 << 0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975, 0.999557249008,
      0.0149672133247, 0.025715529948, -0.064676986768, -0.0257744366974, 0.00375618835797,
      0.999660727178, 0.00981073058949, 0, 0, 0, 1;
  T_B_c1 << 0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556, 0.999598781151,
      0.0130119051815, 0.0251588363115, 0.0453689425024, -0.0253898008918, 0.0179005838253,
      0.999517347078, 0.00786212447038, 0, 0, 0, 1;
  const Eigen::Matrix4d T_c1_c0 = T_B_c1.inverse() * T_B_c0;
  st.R_right_left = T_c1_c0.topLeftCorner<3, 3>();
  st.t_right_left = T_c1_c0.topRightCorner<3, 1>();
  st.baseline = st.t_right_left.norm();
  st.T_color_left = T_B_c0;  // kept here for the IMU: body (= IMU) <- cam0
  return st;
}

TEST(VDisparityGroundReal, EurocFloorHasAPlausibleHeightAndTheImusPitch) {
  const std::string dir = std::string(TRAV_DATA_DIR) + "/stereo_imu_euroc_v1_01/mav0/";
  StereoCalibration st = euroc_calibration();
  const Eigen::Matrix3d R_B_c0 = st.T_color_left.topLeftCorner<3, 3>();
  st.T_color_left = Eigen::Matrix4d::Identity();
  const StereoRectifier rect(st);
  Eigen::Matrix3d R1;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R1(i, j) = rect.R_rect_raw()(i, j);
  // Gravity: the mean accelerometer reading over the 5 s (the MAV stands still).
  std::ifstream imu(dir + "imu0/data.csv");
  ASSERT_TRUE(imu.good());
  std::string line;
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();
  int n = 0;
  while (std::getline(imu, line)) {
    if (line.empty() || line[0] == '#') continue;
    double v[7];
    if (std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf,%lf", &v[0], &v[1], &v[2], &v[3], &v[4],
                    &v[5], &v[6]) != 7)
      continue;
    acc += Eigen::Vector3d(v[4], v[5], v[6]);
    ++n;
  }
  ASSERT_GT(n, 500);
  const Eigen::Vector3d up_rect = (R1 * R_B_c0.transpose() * (acc / n)).normalized();
  // Any R_world_camera whose last row is the camera-frame up vector has this tilt and roll.
  Eigen::Matrix3f R;
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX().cross(up_rect).cross(up_rect).normalized();
  R.row(2) = up_rect.cast<float>().transpose();
  R.row(0) = (-x).cast<float>().transpose();
  R.row(1) = up_rect.cross(-x).cast<float>().transpose();
  const float roll = EncodableSpace::roll_deg(R), pitch = EncodableSpace::tilt_deg(R);
  const CameraIntrinsics& K = rect.rectified();
  const VDisparityGround::Camera cam{K.fx, K.fy, K.cx, K.cy, rect.baseline()};
  StereoParams sp;
  sp.num_disparities = 64;
  const auto matcher = make_stereo_matcher(StereoKind::Elas, sp);
  VDisparityGround::Params p;
  p.min_height_m = 0.05f;  // a MAV on its legs, not a wearer
  const VDisparityGround vd(p);
  std::vector<double> heights, pitches;
  std::ifstream list(dir + "cam0/data.csv");
  while (std::getline(list, line)) {
    if (line.empty() || line[0] == '#') continue;
    const std::string name = line.substr(line.find(',') + 1);
    const cv::Mat l = cv::imread(dir + "cam0/data/" + name, cv::IMREAD_GRAYSCALE);
    const cv::Mat r = cv::imread(dir + "cam1/data/" + name, cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(l.empty() || r.empty()) << name;
    cv::Mat lr, rr, disp;
    rect(l, r, lr, rr);
    StereoMatcher::Workspace mws;
    matcher->compute(lr, rr, mws, disp);
    VDisparityGround::Workspace ws;
    VDisparityGround::Result res;
    vd({disp, cam, roll, pitch}, ws, res);
    ASSERT_EQ(res.status, Status::Ok) << name << ": " << res.reason;
    EXPECT_TRUE(res.roll_compensated);
    std::printf(
        "EuRoC %s: IMU roll %.2f pitch %.2f deg; v-disparity pitch %.2f deg, height %.3f m, "
        "ground %.0f %%\n",
        name.c_str(), roll, pitch, res.pitch_deg, res.camera_height_m,
        100.0 * res.ground_px / static_cast<double>(disp.total()));
    heights.push_back(res.camera_height_m);
    pitches.push_back(res.pitch_deg);
    EXPECT_NEAR(res.pitch_deg, pitch, 2.0);  // the floor's pitch is the IMU's
    EXPECT_GT(res.ground_px, 0.3 * static_cast<double>(disp.total()));
  }
  ASSERT_EQ(heights.size(), 6u);
  const auto [lo, hi] = std::minmax_element(heights.begin(), heights.end());
  EXPECT_LT(*hi - *lo, 0.02);  // the MAV does not move
  // Measured 0.945-0.949 m, pitch 0.5-0.7 deg more than the IMU's 21.8. The data README says the
  // MAV rests on the floor, but the floor at the bottom row is seen at 45 px of disparity (h 0.95
  // m); at 0.15 m it would be at ~280 px, far outside the 64 searched, and no consistent floor line
  // could be found: the MAV stands on something about 0.8 m high. Plausible: 0.6-1.5 m.
  EXPECT_GT(*lo, 0.6);
  EXPECT_LT(*hi, 1.5);
}

TEST(VDisparityGround, SteadyStateAllocatesNothing) {
  const CameraIntrinsics K = camera();
  const Scene s = render(K, test::rolled_camera(20.f, 6.f), 1.5, 0.15, 5.0);
  for (Method m : {Method::Exact}) {
    for (int threads : {1, 2}) {
      VDisparityGround::Params p;
      p.roll_compensation = m;
      p.num_threads = threads;
      const VDisparityGround vd(p);
      VDisparityGround::Workspace ws;
      VDisparityGround::Result r;
      // Warm-up: long enough (~15-30 ms) for OpenCV's pool to have started its worker, whose first
      // job allocates its thread-local state (a fresh test process with 3 frames of 0.7 ms counted
      // those 3 allocations under a loaded CI run).
      for (int i = 0; i < 30; ++i) vd({s.disparity, vd_camera(K), 6.f, 20.f}, ws, r);
      ASSERT_EQ(r.status, Status::Ok);
      test::CountAllocations count;
      for (int i = 0; i < 5; ++i) vd({s.disparity, vd_camera(K), 6.f, 20.f}, ws, r);
      EXPECT_EQ(count.count(), 0) << "method " << static_cast<int>(m) << " threads " << threads;
    }
  }
}

}  // namespace
}  // namespace trav
