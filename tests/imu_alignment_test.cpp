// align_imu_to_camera against a known rig: a board fixed on a wall, world up known in its frame,
// the rig held in poses tilted about different axes, the accelerometer read at rest through a
// known IMU-to-camera rotation with noise. Angles are compared, not matrix entries.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <string>
#include <vector>

#include "traversable/errors.hpp"
#include "traversable/rig_calibration.hpp"

namespace tc = trav::calibration;
using ::testing::HasSubstr;

namespace {

constexpr double kG = 9.80665;

cv::Matx33d rot(double rx_deg, double ry_deg, double rz_deg) {
  const double d = CV_PI / 180.0;
  cv::Matx33d R;
  cv::Rodrigues(cv::Vec3d(rx_deg * d, ry_deg * d, rz_deg * d), R);
  return R;
}

cv::Matx33d rot_about(cv::Vec3d axis, double deg) {
  cv::Matx33d R;
  cv::Rodrigues(axis / cv::norm(axis) * (deg * CV_PI / 180.0), R);
  return R;
}

double angle_deg(const cv::Matx33d& A, const cv::Matx33d& B) {
  cv::Vec3d w;
  cv::Rodrigues(A * B.t(), w);
  return cv::norm(w) * 180.0 / CV_PI;
}

// The IMU turned 90 deg about the optical axis and a few degrees off (a hand-mounted board).
const cv::Matx33d kRci = rot(2.0, -3.0, 91.0);
// Board on a wall: its y axis points down the wall, so up is about -y, with a small lean.
const cv::Vec3d kUp = cv::normalize(cv::Vec3d(0.05, -0.99, 0.08));

struct Capture {
  tc::MonoCalibrator::Result camera;
  std::vector<tc::GravityReading> readings;
};

// Views with board -> camera rotations `poses`; readings through kRci with `noise_mps2` per axis.
Capture capture(const std::vector<cv::Matx33d>& poses, double noise_mps2, int seed = 1) {
  Capture c;
  c.camera.camera = "left";
  cv::RNG rng(static_cast<std::uint64_t>(seed));
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const std::string name = "v" + std::to_string(i);
    cv::Vec3d rv;
    cv::Rodrigues(poses[i], rv);
    c.camera.used_views.push_back(name);
    c.camera.rvecs.push_back(rv);
    c.camera.tvecs.emplace_back(0, 0, 1.5);
    const cv::Vec3d up_camera = poses[i] * kUp;
    cv::Vec3d a = kRci.t() * up_camera * kG;
    for (int k = 0; k < 3; ++k) a[k] += rng.gaussian(noise_mps2);
    c.readings.push_back({name, a});
  }
  return c;
}

// The board facing the camera (board z away from the camera) with the rig pitched, rolled and
// turned by up to `tilt` degrees.
std::vector<cv::Matx33d> varied_poses(int n, double tilt, int seed) {
  cv::RNG rng(static_cast<std::uint64_t>(seed));
  std::vector<cv::Matx33d> poses;
  for (int i = 0; i < n; ++i)
    poses.push_back(
        rot(rng.uniform(-tilt, tilt), rng.uniform(-tilt, tilt), rng.uniform(-tilt, tilt)));
  return poses;
}

std::string error_of(const Capture& c) {
  try {
    tc::align_imu_to_camera(c.camera, c.readings);
  } catch (const trav::InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error";
  return {};
}

}  // namespace

// 0.02 m/s^2 per axis is ~0.17 deg of direction noise per reading (a consumer MEMS accelerometer
// averaged over a second at rest). The IMU's turn about up is seen only through the tilts (at most
// 30 deg here), which scales its error by about 1 / sin(30 deg): 0.5 deg bounds the rotation and
// the direction over three seeds of poses and noise (0.27-0.29 deg measured), none tuned.
TEST(ImuAlignment, RecoversTheRotationFromEightTiltedPoses) {
  for (int seed : {1, 2, 3}) {
    const Capture c = capture(varied_poses(8, 30.0, seed), 0.02, seed);
    const tc::ImuAlignment a = tc::align_imu_to_camera(c.camera, c.readings);
    EXPECT_LT(angle_deg(a.R_camera_imu, kRci), 0.5) << seed;
    EXPECT_LT(std::acos(std::clamp(a.up_in_board.dot(kUp), -1.0, 1.0)) * 180 / CV_PI, 0.5) << seed;
    EXPECT_LT(a.residual_rms_deg, 0.3) << seed;
    EXPECT_GT(a.spread_deg, 15.0) << seed;
    EXPECT_EQ(a.views.size(), 8u);
  }
}

TEST(ImuAlignment, ExactReadingsGiveTheExactRotation) {
  const Capture c = capture(varied_poses(4, 25.0, 9), 0.0);
  const tc::ImuAlignment a = tc::align_imu_to_camera(c.camera, c.readings);
  EXPECT_LT(angle_deg(a.R_camera_imu, kRci), 1e-6);
  EXPECT_LT(a.residual_max_deg, 1e-6);
}

TEST(ImuAlignment, TurningOnlyAboutTheVerticalIsNotObservable) {
  // Heading changes about world up leave up fixed in the camera: nothing to align.
  std::vector<cv::Matx33d> poses;
  const cv::Matx33d R0 = rot(10, -5, 3);
  for (double h : {-40.0, -15.0, 0.0, 20.0, 45.0}) poses.push_back(R0 * rot_about(kUp, h));
  EXPECT_THAT(error_of(capture(poses, 0.0)),
              HasSubstr("not observable: the views' up directions span only"));
}

TEST(ImuAlignment, TiltingAboutOneAxisOnlyLeavesASecondSolution) {
  // Every pose a rotation about one board axis (not up): the readings fix only the angle between
  // up and that axis, so a whole cone of solutions fits.
  std::vector<cv::Matx33d> poses;
  const cv::Vec3d axis(1.0, 0.2, 0.1);
  for (double t : {-30.0, -10.0, 5.0, 20.0, 35.0}) poses.push_back(rot_about(axis, t));
  EXPECT_THAT(error_of(capture(poses, 0.0)), HasSubstr("not observable: a second rotation"));
}

TEST(ImuAlignment, TooFewViewsMovedBoardAndReadingsNotAtRest) {
  const std::vector<cv::Matx33d> poses = varied_poses(6, 30.0, 4);
  Capture two = capture({poses[0], poses[1]}, 0.0);
  EXPECT_THAT(error_of(two), HasSubstr("2 views have both a board pose and a reading, at least 3"));
  Capture moved = capture(poses, 0.0);
  moved.readings[3].accel = rot(0, 0, 6) * moved.readings[3].accel;  // the board slipped 6 deg
  EXPECT_THAT(error_of(moved), HasSubstr("the board or the rig moved"));
  Capture small = capture(poses, 0.0);
  small.readings[3].accel = rot(0, 0, 1.5) * small.readings[3].accel;  // within the noise budget
  const tc::ImuAlignment a = tc::align_imu_to_camera(small.camera, small.readings);
  EXPECT_GT(a.residual_max_deg, 0.5);
  EXPECT_LT(a.residual_rms_deg, 1.0);
  Capture shaken = capture(poses, 0.0);
  shaken.readings[2].accel *= 1.4;
  EXPECT_THAT(error_of(shaken), HasSubstr("view v2: |a| = "));
  Capture nan = capture(poses, 0.0);
  nan.readings[1].accel[0] = std::nan("");
  EXPECT_THAT(error_of(nan), HasSubstr("view v1: reading is not finite"));
  Capture twice = capture(poses, 0.0);
  twice.readings.push_back(twice.readings[0]);
  EXPECT_THAT(error_of(twice), HasSubstr("view v0 has two readings"));
  // Readings for views the solve did not keep are skipped, not an error.
  Capture extra = capture(poses, 0.0);
  extra.readings.push_back({"rejected_view", cv::Vec3d(0, 0, kG)});
  EXPECT_EQ(tc::align_imu_to_camera(extra.camera, extra.readings).views.size(), 6u);
}
