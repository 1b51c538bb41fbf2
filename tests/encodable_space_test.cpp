// EncodableSpace: Sound of Vision Table III, and the exact geometry checked against an independent
// brute-force ray cast through every pixel.
#include "traversable/encodable_space.hpp"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "synthetic_camera.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr float kNone = VirtualScan::kNone;

// Camera -> world for a downward pitch `tilt_deg` and a roll `roll_deg` about the optical axis
// (right side down positive).
Eigen::Matrix3f attitude(double tilt_deg, double roll_deg) {
  return test::rolled_camera(static_cast<float>(tilt_deg), static_cast<float>(roll_deg));
}

CameraIntrinsics sim_camera() {
  CameraIntrinsics K;
  K.width = 640;
  K.height = 480;
  K.fx = K.fy = 575.0;
  K.cx = 319.5;
  K.cy = 239.5;
  return K;
}

// Independent check: every pixel's ray (sub-sampled 4x per pixel side at the image border, where
// the extreme rays are) against the ground plane and against the head band, keeping those whose
// bearing is within `tol_deg` of `bearing_deg` and whose depth is in range.
struct Brute {
  double d1 = std::numeric_limits<double>::infinity();
  double head = std::numeric_limits<double>::infinity();
};
Brute brute_force(const CameraIntrinsics& K, const std::array<double, 2>& range,
                  const Eigen::Matrix3f& Rf, double h, double bearing_deg, double tol_deg) {
  const Eigen::Matrix3d R = Rf.cast<double>();
  Brute b;
  for (double v = -0.5; v <= K.height - 0.5; v += 0.25) {
    for (double u = -0.5; u <= K.width - 0.5; u += 0.25) {
      const Eigen::Vector3d c((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);  // depth-1 ray
      const Eigen::Vector3d d = R * c;
      const double bearing = std::atan2(d.x(), d.y()) * 180.0 / kPi;
      if (std::abs(bearing - bearing_deg) > tol_deg) continue;
      const double horiz = std::hypot(d.x(), d.y());
      // Ground: camera at height h, the ray reaches z = -h (relative) at s = h / -d.z (s = depth).
      if (d.z() < 0.0) {
        const double s = h / -d.z();
        if (s >= range[0] && s <= range[1]) b.d1 = std::min(b.d1, s * horiz);
      }
      // Head band: relative heights in [-0.3, 0.3]; the nearest point of the ray inside the band.
      for (double delta = -0.3; delta <= 0.3001; delta += 0.01) {
        if (std::abs(d.z()) < 1e-12) continue;
        const double s = delta / d.z();
        if (s <= 0.0 || s < range[0] || s > range[1]) continue;
        b.head = std::min(b.head, s * horiz);
      }
      if (std::abs(d.z()) < 1e-3 && range[0] * horiz < b.head) b.head = range[0] * horiz;
    }
  }
  return b;
}

TEST(EncodableSpace, ReproducesSoundOfVisionTableIII) {
  const EncodableSpace space;
  // Structure Sensor: VFOV 45 deg, 0.4-5 m; camera at 1.70 m, tilted 22.5 deg down.
  const EncodableLimits ss = space.from_vfov(45.0, {0.4, 5.0}, 1.7, 22.5);
  ASSERT_TRUE(ss.known);
  EXPECT_NEAR(ss.d1_m, 1.70, 0.005);  // 1.7 / tan(22.5 + 22.5)
  EXPECT_NEAR(ss.head_min_m, 0.40, 1e-4);
  EXPECT_NEAR(ss.d2_m, 5.0, 1e-4);
  EXPECT_NEAR(ss.tilt_deg, 22.5, 1e-3);
  // Stereo camera: VFOV 72 deg, 0.4-10 m.
  const EncodableLimits st = space.from_vfov(72.0, {0.4, 10.0}, 1.7, 22.5);
  ASSERT_TRUE(st.known);
  EXPECT_NEAR(st.d1_m, 1.04, 0.005);  // 1.7 / tan(58.5 deg) = 1.0417
  EXPECT_NEAR(st.head_min_m, 0.40, 1e-4);
  EXPECT_NEAR(st.d2_m, 10.0, 1e-4);
  // Both follow from one tilt: the rule recommends 22.5 deg for that rig.
  EXPECT_DOUBLE_EQ(EncodableSpace::recommended_tilt_deg({45.0, 72.0}), 22.5);
}

TEST(EncodableSpace, MatchesABruteForceRayCastWithRollAndTilt) {
  const EncodableSpace space;
  const CameraIntrinsics K = sim_camera();
  const std::array<double, 2> range{0.4, 4.0};
  for (const auto& [tilt, roll] :
       {std::pair{20.0, 0.0}, std::pair{30.0, 10.0}, std::pair{15.0, -8.0}}) {
    const Eigen::Matrix3f R = attitude(tilt, roll);
    for (double bearing : {-20.0, 0.0, 15.0}) {
      SCOPED_TRACE(testing::Message()
                   << "tilt " << tilt << " roll " << roll << " bearing " << bearing);
      const EncodableLimits e = space(K, range, R, 1.5f, static_cast<float>(bearing));
      const Brute b = brute_force(K, range, R, 1.5, bearing, 0.15);
      ASSERT_TRUE(e.known);
      ASSERT_TRUE(std::isfinite(b.d1));
      // The brute force keeps rays within 0.15 deg of the bearing: its nearest ground can be ~1 %
      // nearer or farther than the exact half-plane's; plus the 1/4-px sampling.
      EXPECT_NEAR(e.d1_m, b.d1, 0.005 + 0.003 * b.d1);  // measured: within 2 mm
      EXPECT_NEAR(space.ground_near_m(K, range, R, 1.5f, static_cast<float>(bearing)), e.d1_m,
                  1e-6);
      EXPECT_NEAR(e.head_min_m, std::max(range[0], b.head), 0.02 + 0.01 * b.head);
    }
  }
}

TEST(EncodableSpace, RollMovesTheNearGroundAtTheSides) {
  // Right side down: the image's lower edge sees nearer ground on the right than on the left.
  const EncodableSpace space;
  const CameraIntrinsics K = sim_camera();
  const Eigen::Matrix3f R = attitude(20.0, 10.0);
  const float left = space.ground_near_m(K, {0.4, 4.0}, R, 1.5f, -20.f);
  const float right = space.ground_near_m(K, {0.4, 4.0}, R, 1.5f, 20.f);
  EXPECT_LT(right, left - 0.2f);
  EXPECT_NEAR(EncodableSpace::roll_deg(R), 10.0, 1e-3);  // the rotation about the optical axis
  EXPECT_NEAR(EncodableSpace::tilt_deg(R), 20.0, 1e-3);
}

TEST(EncodableSpace, SteepTiltLimitsTheFarEndByTheFieldOfView) {
  // Looking 70 deg down with a 45 deg VFOV: the upper edge is 47.5 deg below the horizontal, so the
  // farthest body point in view is the band's lowest (0.15 m) at (1.7 - 0.15) / tan(47.5 deg).
  const EncodableLimits e = EncodableSpace().from_vfov(45.0, {0.4, 5.0}, 1.7, 70.0);
  ASSERT_TRUE(e.known);
  EXPECT_NEAR(e.d2_m, 1.55 / std::tan(47.5 * kPi / 180.0), 0.01);
  EXPECT_EQ(e.head_min_m, kNone);  // head level (within 0.3 m of the camera) is never in view
}

TEST(EncodableSpace, LookingUpSeesNoGround) {
  const EncodableLimits e = EncodableSpace().from_vfov(45.0, {0.4, 5.0}, 1.7, -30.0);
  ASSERT_TRUE(e.known);
  EXPECT_EQ(e.d1_m, kNone);
  EXPECT_NEAR(e.head_min_m, 0.4, 0.02);
}

TEST(EncodableSpace, UnknownTiltGivesUnknownLimits) {
  const EncodableSpace space;
  const CameraIntrinsics K = sim_camera();
  Eigen::Matrix3f nan = Eigen::Matrix3f::Identity();
  nan(1, 1) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(space(K, {0.4, 4.0}, nan, 1.5f).known);
  EXPECT_FALSE(space(K, {0.4, 4.0}, Eigen::Matrix3f::Zero(), 1.5f).known);  // not a rotation
  EXPECT_FALSE(space(K, {0.4, 4.0}, attitude(20, 0), 0.f).known);
  EXPECT_EQ(space.ground_near_m(K, {0.4, 4.0}, nan, 1.5f, 0.f), kNone);
  EXPECT_TRUE(std::isnan(EncodableSpace::tilt_deg(nan)));
}

TEST(EncodableSpace, BearingOutsideTheFieldOfViewSeesNothing) {
  const EncodableLimits e = EncodableSpace()(sim_camera(), {0.4, 4.0}, attitude(20, 0), 1.5f, 60.f);
  ASSERT_TRUE(e.known);
  EXPECT_EQ(e.d1_m, kNone);
  EXPECT_EQ(e.d2_m, kNone);
  EXPECT_EQ(e.head_min_m, kNone);
}

TEST(EncodableSpace, RejectsBadParamsAndArguments) {
  EncodableSpace::Params p;
  p.head_band_m = -1.f;
  p.body_min_height_m = 0.f;
  try {
    EncodableSpace s(p);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("head_band_m = -1"), std::string::npos) << m;
    EXPECT_NE(m.find("body_min_height_m = 0"), std::string::npos) << m;
  }
  EXPECT_THROW(EncodableSpace::recommended_tilt_deg({}), ConfigError);
  EXPECT_THROW(EncodableSpace::recommended_tilt_deg({45.0, 0.0}), ConfigError);
  EXPECT_THROW(EncodableSpace().from_vfov(200.0, {0.4, 5.0}, 1.7, 22.5), ConfigError);
  EXPECT_NEAR(EncodableSpace::camera_height_for_user(1.80), 1.685, 1e-3);
  EXPECT_THROW(EncodableSpace::camera_height_for_user(3.0), ConfigError);
}

}  // namespace
}  // namespace trav
