// GroundRansac on analytically rendered scenes with known geometry: a floor at known tilt and
// height, a box on it, a wall filling half the view, outliers and noise, a ramp beyond the slope
// limit, empty depth; determinism, thread independence, the previous plane, Params validation.
#include "traversable/ground_ransac.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "params_range.hpp"
#include "traversable/attitude_estimator.hpp"
#include "traversable/errors.hpp"
#include "traversable/world_frame_transformer.hpp"
// Last: it defines malloc and friends (see the header).
#include "malloc_counter.hpp"

namespace trav {
namespace {

constexpr float kDeg = static_cast<float>(M_PI) / 180.f;

CameraIntrinsics vga() {
  CameraIntrinsics K;
  K.width = 640;
  K.height = 480;
  K.fx = K.fy = 525.0;
  K.cx = 319.5;
  K.cy = 239.5;
  return K;
}

// Surfaces in the true world frame (z up, camera at (0, 0, cam_h)).
struct PlaneSurface {
  Eigen::Vector3d n;  // unit
  double d;
  Eigen::Vector3d lo, hi;  // the surface exists only inside this box
  int id;
};
struct BoxSurface {
  Eigen::Vector3d lo, hi;
  int id;
};

enum : int { kNone = 0, kFloor = 1, kBox = 2, kWall = 3, kRamp = 4 };

struct Scene {
  double cam_h = 1.5;
  std::vector<PlaneSurface> planes;
  std::vector<BoxSurface> boxes;
  double noise_a = 0.0;   // m: constant depth noise sigma
  double noise_b = 0.0;   // 1/m: structured-light sigma = b * z^2 (Khoshelham & Elberink 2012)
  double outliers = 0.0;  // fraction of pixels with a uniformly random depth in [0.5, 8] m
  unsigned seed = 1;

  static Eigen::Vector3d big() { return Eigen::Vector3d::Constant(1e9); }
  void add_floor() { planes.push_back({Eigen::Vector3d::UnitZ(), 0.0, -big(), big(), kFloor}); }
};

struct Rendered {
  cv::Mat depth;        // CV_32FC1, camera z
  cv::Mat label;        // CV_8UC1 surface id
  cv::Mat true_height;  // CV_32FC1 true world height of the hit (before noise)
};

Rendered render(const Scene& s, const CameraIntrinsics& K, const Eigen::Matrix3f& R_true) {
  Rendered r;
  r.depth = cv::Mat(K.height, K.width, CV_32FC1, cv::Scalar(0));
  r.label = cv::Mat(K.height, K.width, CV_8UC1, cv::Scalar(0));
  r.true_height =
      cv::Mat(K.height, K.width, CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  const Eigen::Matrix3d R = R_true.cast<double>();
  const Eigen::Vector3d o(0, 0, s.cam_h);
  std::mt19937 rng(s.seed);
  std::normal_distribution<double> N(0, 1);
  std::uniform_real_distribution<double> U(0, 1);
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d dir = R * Eigen::Vector3d((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      double best = 1e30;
      int id = kNone;
      for (const auto& p : s.planes) {
        const double den = p.n.dot(dir);
        if (std::abs(den) < 1e-12) continue;
        const double t = -(p.n.dot(o) + p.d) / den;
        if (t <= 0 || t >= best) continue;
        const Eigen::Vector3d x = o + t * dir;
        if ((x.array() < p.lo.array()).any() || (x.array() > p.hi.array()).any()) continue;
        best = t;
        id = p.id;
      }
      for (const auto& b : s.boxes) {
        double t0 = 0, t1 = 1e30;
        bool hit = true;
        for (int k = 0; k < 3 && hit; ++k) {
          if (std::abs(dir[k]) < 1e-12) {
            hit = o[k] >= b.lo[k] && o[k] <= b.hi[k];
            continue;
          }
          double a = (b.lo[k] - o[k]) / dir[k], c = (b.hi[k] - o[k]) / dir[k];
          if (a > c) std::swap(a, c);
          t0 = std::max(t0, a);
          t1 = std::min(t1, c);
          hit = t0 <= t1;
        }
        if (hit && t0 > 0 && t0 < best) {
          best = t0;
          id = b.id;
        }
      }
      if (id == kNone || best > 9.5) continue;
      r.label.at<uchar>(v, u) = static_cast<uchar>(id);
      r.true_height.at<float>(v, u) = static_cast<float>((o + best * dir).z());
      double z = best;  // dir has unit camera z, so t is the depth
      z += N(rng) * (s.noise_a + s.noise_b * z * z);
      if (s.outliers > 0 && U(rng) < s.outliers) z = 0.5 + 7.5 * U(rng);
      r.depth.at<float>(v, u) = static_cast<float>(z);
    }
  return r;
}

cv::Mat world_cloud(const cv::Mat& depth, const CameraIntrinsics& K, const Eigen::Matrix3f& R_est,
                    float nominal_h) {
  const WorldFrameTransformer wft({});
  WorldFrameTransformer::Result out;
  wft({depth, K, R_est, nominal_h}, out);
  return out.cloud.clone();
}

// True floor z_true = 0 expressed in the frame the transformer built from (R_est, nominal_h):
// p_est = R_est R_true^T (p_true - (0,0,h)) + (0,0,h_nom). Returns the plane in that frame.
Plane floor_in_estimated_frame(const Eigen::Matrix3f& R_true, const Eigen::Matrix3f& R_est,
                               float h_true, float h_nom) {
  const Eigen::Matrix3f M = R_est * R_true.transpose();
  Plane pl;
  pl.n = M * Eigen::Vector3f::UnitZ();
  // A true floor point (0,0,0) maps to M (0,0,-h_true) + (0,0,h_nom).
  const Eigen::Vector3f q = M * Eigen::Vector3f(0, 0, -h_true) + Eigen::Vector3f(0, 0, h_nom);
  pl.d = -pl.n.dot(q);
  return pl;
}

float angle_deg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) / kDeg;
}

GroundRansac::Result run(const GroundRansac::Params& P, const cv::Mat& cloud,
                         const Plane* prev = nullptr) {
  const GroundRansac r(P);
  GroundRansac::Workspace ws;
  GroundRansac::Result out;
  r({cloud, prev}, ws, out);
  return out;
}

// Issue 11: a street of three levels side by side -- a raised verge 0.12 m above the pavement on
// the left, the road 0.12 m below it on the right (sim:verge_street) -- has a plane rolled by ~2.7
// deg that cuts the middle strip of all three and holds more points within the 5 cm band than the
// level pavement does. Counting inliers chose it in every frame of sim:verge_street (structure
// mode precision 0.73: verge and road grown); MSAC, whose vote falls with the residual, keeps the
// pavement's plane.
TEST(GroundRansac, SteppedStreetKeepsTheLevelPavementNotARolledPlane) {
  const CameraIntrinsics K = vga();
  Scene s;
  s.cam_h = 1.6;
  const double inf = 1e9;
  s.planes.push_back({Eigen::Vector3d::UnitZ(), -0.12, {-3.7, -inf, -inf}, {-1.2, inf, inf}, kBox});
  s.planes.push_back({Eigen::Vector3d::UnitZ(), 0.0, {-1.2, -inf, -inf}, {1.3, inf, inf}, kFloor});
  s.planes.push_back({Eigen::Vector3d::UnitZ(), 0.12, {1.3, -inf, -inf}, {8.5, inf, inf}, kRamp});
  s.noise_b = 0.0015;
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(15.f, 0.f);
  const Rendered sc = render(s, K, R);
  const cv::Mat cloud = world_cloud(sc.depth, K, R, 1.6f);
  const GroundRansac::Params P = GroundRansac::outdoor();
  // The trap: some rolled plane through (0, 0, 0) has more points within the band than z = 0.
  auto inliers = [&](const Plane& pl) {
    int n = 0;
    for (int v = 0; v < cloud.rows; v += 4)
      for (int u = 0; u < cloud.cols; u += 4) {
        const cv::Vec3f q = cloud.at<cv::Vec3f>(v, u);
        n += std::abs(pl.height_of({q[0], q[1], q[2]})) < P.inlier_threshold_m;
      }
    return n;
  };
  Plane level;
  level.n = Eigen::Vector3f::UnitZ();
  level.d = 0.f;
  int rolled_best = 0;
  for (float roll = 1.5f; roll <= 3.5f; roll += 0.25f) {
    Plane pl;
    pl.n = Eigen::Vector3f(std::sin(roll * kDeg), 0.f, std::cos(roll * kDeg));
    pl.d = 0.f;
    rolled_best = std::max(rolled_best, inliers(pl));
  }
  EXPECT_GT(rolled_best, inliers(level));
  const GroundRansac::Result out = run(P, cloud);
  ASSERT_EQ(out.status, Status::Ok);
  EXPECT_LT(out.plane.inclination_deg(), 0.3f);
  EXPECT_NEAR(out.plane.d / out.plane.n.z(), 0.f, 0.01f);
  // The verge and the road are outside the preliminary mask; the pavement is in it.
  int verge = 0, verge_in = 0, road = 0, road_in = 0, pave = 0, pave_in = 0;
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const int id = sc.label.at<uchar>(v, u);
      const bool in = out.ground_mask.at<uchar>(v, u) != 0;
      (id == kBox ? verge : id == kRamp ? road : pave) += id != kNone;
      (id == kBox ? verge_in : id == kRamp ? road_in : pave_in) += id != kNone && in;
    }
  ASSERT_GT(verge, 5000);
  ASSERT_GT(road, 5000);
  EXPECT_LT(double(verge_in) / verge, 0.01);
  EXPECT_LT(double(road_in) / road, 0.01);
  EXPECT_GT(double(pave_in) / pave, 0.95);
}

TEST(GroundRansac, FloorAtKnownTiltAndHeight) {
  const CameraIntrinsics K = vga();
  for (auto [pitch, roll, h_true] : {std::tuple{30.f, 3.f, 1.42f}, std::tuple{50.f, -6.f, 1.62f},
                                     std::tuple{18.f, 0.f, 1.50f}}) {
    Scene s;
    s.cam_h = h_true;
    s.add_floor();
    s.noise_a = 0.002;
    s.noise_b = 0.0014;
    const Eigen::Matrix3f R_true = AttitudeEstimator::from_pitch_roll(pitch, roll);
    // The attitude estimate is 2 deg off in pitch and 1 deg in roll; the nominal height is 1.5 m.
    const Eigen::Matrix3f R_est = AttitudeEstimator::from_pitch_roll(pitch + 2.f, roll - 1.f);
    const Rendered sc = render(s, K, R_true);
    const cv::Mat cloud = world_cloud(sc.depth, K, R_est, 1.5f);
    const GroundRansac::Result out = run(GroundRansac::indoor(), cloud);
    ASSERT_EQ(out.status, Status::Ok) << to_string(out.status) << " pitch " << pitch;
    const Plane truth = floor_in_estimated_frame(R_true, R_est, h_true, 1.5f);
    // The attitude error really tilts the floor in the estimated frame (about 2 deg).
    EXPECT_GT(truth.inclination_deg(), 1.5f);
    EXPECT_LT(truth.inclination_deg(), 2.5f);
    EXPECT_LT(angle_deg(out.plane.n, truth.n), 0.3f) << "pitch " << pitch;
    EXPECT_NEAR(out.plane.d, truth.d, 0.01f) << "pitch " << pitch;
    EXPECT_NEAR(out.plane.n.norm(), 1.f, 1e-5f);
    EXPECT_GT(out.plane.n.z(), 0.f);
    // Nearly every floor pixel is in the mask (the noise at 9 m exceeds 3 cm: sigma = 0.11 m).
    int floor_px = 0, floor_in = 0, near_px = 0, near_in = 0;
    for (int v = 0; v < K.height; ++v)
      for (int u = 0; u < K.width; ++u) {
        if (sc.label.at<uchar>(v, u) != kFloor) continue;
        const bool in = out.ground_mask.at<uchar>(v, u) == 255;
        ++floor_px;
        floor_in += in;
        if (sc.depth.at<float>(v, u) < 3.f) {
          ++near_px;
          near_in += in;
        }
      }
    ASSERT_GT(near_px, 1000);
    EXPECT_GT(static_cast<double>(near_in) / near_px, 0.97) << "pitch " << pitch;
    EXPECT_GT(static_cast<double>(floor_in) / floor_px, 0.5);
    EXPECT_EQ(out.prelim_px, cv::countNonZero(out.ground_mask));
    EXPECT_GT(out.inlier_ratio, 0.3f);
  }
}

TEST(GroundRansac, BoxOnTheFloorIsNotGround) {
  const CameraIntrinsics K = vga();
  Scene s;
  s.add_floor();
  s.boxes.push_back({Eigen::Vector3d(-0.4, 2.2, 0.0), Eigen::Vector3d(0.5, 2.8, 0.45), kBox});
  s.noise_a = 0.002;
  s.noise_b = 0.0014;
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(35.f, 0.f);
  const Rendered sc = render(s, K, R);
  const cv::Mat cloud = world_cloud(sc.depth, K, R, 1.5f);
  const GroundRansac::Params P = GroundRansac::indoor();
  const GroundRansac::Result out = run(P, cloud);
  ASSERT_EQ(out.status, Status::Ok);
  EXPECT_LT(out.plane.inclination_deg(), 0.3f);
  EXPECT_NEAR(out.plane.d, 0.f, 0.01f);
  int box_px = 0, box_high = 0, box_high_in = 0, floor_near = 0, floor_near_in = 0;
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const uchar id = sc.label.at<uchar>(v, u);
      const bool in = out.ground_mask.at<uchar>(v, u) == 255;
      if (id == kBox) {
        ++box_px;
        // Box pixels more than twice the inlier threshold above the floor must never be ground.
        if (sc.true_height.at<float>(v, u) > 2.f * P.inlier_threshold_m) {
          ++box_high;
          box_high_in += in;
        }
      } else if (id == kFloor && sc.depth.at<float>(v, u) < 4.f) {
        ++floor_near;
        floor_near_in += in;
      }
    }
  ASSERT_GT(box_px, 5000);  // the box really is in view
  EXPECT_EQ(box_high_in, 0) << "of " << box_high;
  EXPECT_GT(static_cast<double>(floor_near_in) / floor_near, 0.97);
}

TEST(GroundRansac, WallFillingHalfTheViewIsRejectedByInclination) {
  const CameraIntrinsics K = vga();
  Scene s;
  s.add_floor();
  // A wall 0.4 m to the right running forward: fills the right half of a camera looking along it.
  s.planes.push_back({Eigen::Vector3d::UnitX(), -0.4, Eigen::Vector3d(-1e9, -1e9, -1e9),
                      Eigen::Vector3d(1e9, 1e9, 1e9), kWall});
  s.noise_a = 0.002;
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(12.f, 0.f);
  const Rendered sc = render(s, K, R);
  const cv::Mat cloud = world_cloud(sc.depth, K, R, 1.5f);
  GroundRansac::Params P = GroundRansac::indoor();
  P.candidate_band_m =
      3.0f;  // let the whole wall through the pre-filter: only inclination rejects it
  const int wall_px = cv::countNonZero(sc.label == kWall),
            floor_px = cv::countNonZero(sc.label == kFloor);
  ASSERT_GT(wall_px, floor_px)
      << "the wall must be the larger surface for this test to mean anything";
  ASSERT_GT(floor_px, 20000);
  const GroundRansac::Result out = run(P, cloud);
  ASSERT_EQ(out.status, Status::Ok);
  EXPECT_LT(out.plane.inclination_deg(), 0.3f);
  EXPECT_NEAR(out.plane.d, 0.f, 0.01f);
  EXPECT_GT(out.hypotheses_rejected, P.iterations / 4);
  EXPECT_EQ(cv::countNonZero(out.ground_mask & (sc.label == kWall) & (sc.true_height > 0.1f)), 0);
}

TEST(GroundRansac, OutliersAndNoise) {
  const CameraIntrinsics K = vga();
  Scene s;
  s.cam_h = 1.55;
  s.add_floor();
  s.boxes.push_back({Eigen::Vector3d(0.6, 1.8, 0.0), Eigen::Vector3d(1.2, 2.4, 0.9), kBox});
  s.noise_a = 0.004;
  s.noise_b = 0.0025;
  s.outliers = 0.3;  // 30 % of the pixels carry a random depth
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(40.f, 2.f);
  const Rendered sc = render(s, K, R);
  const cv::Mat cloud = world_cloud(sc.depth, K, R, 1.5f);
  const GroundRansac::Result out = run(GroundRansac::indoor(), cloud);
  ASSERT_EQ(out.status, Status::Ok);
  EXPECT_LT(out.plane.inclination_deg(), 0.5f);
  EXPECT_NEAR(out.plane.d, 0.05f, 0.015f);  // floor 5 cm below the nominal 1.5 m rig height
}

TEST(GroundRansac, RampBeyondTheSlopeLimitIsSteepGround) {
  const CameraIntrinsics K = vga();
  for (float slope : {14.f, 18.f}) {
    Scene s;
    // A ramp rising forward, passing through height 0 at y = 3 m.
    const Eigen::Vector3d n(0, -std::sin(slope * kDeg), std::cos(slope * kDeg));
    s.planes.push_back({n, -n.dot(Eigen::Vector3d(0, 3, 0)), -Scene::big(), Scene::big(), kRamp});
    s.noise_a = 0.002;
    const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(30.f, 0.f);
    const Rendered sc = render(s, K, R);
    const cv::Mat cloud = world_cloud(sc.depth, K, R, 1.5f);
    const GroundRansac::Result out = run(GroundRansac::indoor(), cloud);  // limit 10 deg
    ASSERT_EQ(out.status, Status::SteepGround) << to_string(out.status) << " slope " << slope;
    EXPECT_NEAR(out.plane.inclination_deg(), slope, 0.5f);
    EXPECT_EQ(cv::countNonZero(out.ground_mask), 0);
    EXPECT_EQ(out.prelim_px, 0);
    // Beyond the sampling limit (10 + 10 deg) noisy samples may still pass and the refit reports
    // SteepGround, or nothing passes and it is NoGround: never usable.
    if (slope == 18.f) {
      Scene steep = s;
      const Eigen::Vector3d n2(0, -std::sin(25.f * kDeg), std::cos(25.f * kDeg));
      steep.planes[0] = {n2, -n2.dot(Eigen::Vector3d(0, 3, 0)), -Scene::big(), Scene::big(), kRamp};
      const cv::Mat c2 = world_cloud(render(steep, K, R).depth, K, R, 1.5f);
      const GroundRansac::Result o2 = run(GroundRansac::indoor(), c2);
      EXPECT_FALSE(usable(o2.status)) << to_string(o2.status);
      EXPECT_EQ(o2.prelim_px, 0);
    }
    // The outdoor preset (15 deg) accepts the 14 deg ramp.
    if (slope < 15.f) {
      const GroundRansac::Result o = run(GroundRansac::outdoor(), cloud);
      EXPECT_EQ(o.status, Status::Ok);
      EXPECT_NEAR(o.plane.inclination_deg(), slope, 0.5f);
    }
  }
}

TEST(GroundRansac, EmptyOrAllNaNIsInsufficientDepth) {
  const GroundRansac::Params P = GroundRansac::indoor();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat cloud(480, 640, CV_32FC3, cv::Scalar(nan, nan, nan));
  GroundRansac::Result out = run(P, cloud);
  EXPECT_EQ(out.status, Status::InsufficientDepth);
  EXPECT_EQ(out.candidates, 0);
  EXPECT_EQ(cv::countNonZero(out.ground_mask), 0);
  // Zero depth through the transformer gives the same.
  const CameraIntrinsics K = vga();
  const cv::Mat zeros(480, 640, CV_32FC1, cv::Scalar(0));
  out = run(P, world_cloud(zeros, K, AttitudeEstimator::level_rotation(), 1.5f));
  EXPECT_EQ(out.status, Status::InsufficientDepth);
  // Only a few valid pixels.
  cv::Mat sparse = cloud.clone();
  for (int i = 0; i < 50; ++i)
    sparse.at<cv::Vec3f>(2 + 4 * (i % 10), 2 + 4 * (i / 10)) = cv::Vec3f(0, 2, 0);
  EXPECT_EQ(run(P, sparse).status, Status::InsufficientDepth);
}

TEST(GroundRansac, FacingAWallIsNoGround) {
  const CameraIntrinsics K = vga();
  Scene s;  // only a wall 2 m ahead, no floor in view (level camera sees it between 0.2 and 2.9 m)
  s.planes.push_back({-Eigen::Vector3d::UnitY(), 2.0, Eigen::Vector3d(-1e9, -1e9, 0.5),
                      Eigen::Vector3d(1e9, 1e9, 1e9), kWall});
  const Eigen::Matrix3f R = AttitudeEstimator::level_rotation();
  const Rendered sc = render(s, K, R);
  const GroundRansac::Result out = run(GroundRansac::indoor(), world_cloud(sc.depth, K, R, 1.5f));
  EXPECT_EQ(out.status, Status::NoGround);
  EXPECT_EQ(cv::countNonZero(out.ground_mask), 0);
}

TEST(GroundRansac, WrongCloudTypeThrows) {
  const GroundRansac r(GroundRansac::indoor());
  GroundRansac::Workspace ws;
  GroundRansac::Result out;
  cv::Mat depth(480, 640, CV_32FC1, cv::Scalar(1));
  EXPECT_THROW(r({depth, nullptr}, ws, out), InputError);
  cv::Mat empty;
  EXPECT_THROW(r({empty, nullptr}, ws, out), InputError);
}

TEST(GroundRansac, DeterministicForASeedAndThreadCount) {
  const CameraIntrinsics K = vga();
  Scene s;
  s.add_floor();
  s.boxes.push_back({Eigen::Vector3d(-0.5, 2.0, 0.0), Eigen::Vector3d(0.3, 2.6, 0.5), kBox});
  s.noise_a = 0.003;
  s.noise_b = 0.002;
  s.outliers = 0.1;
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(33.f, 1.f);
  const cv::Mat cloud = world_cloud(render(s, K, R).depth, K, R, 1.5f);
  GroundRansac::Params P = GroundRansac::indoor();
  P.refit_iterations = 0;  // compare raw hypotheses: seeds must matter there
  const GroundRansac::Result a = run(P, cloud), b = run(P, cloud);
  ASSERT_EQ(a.status, Status::Ok);
  EXPECT_EQ(std::memcmp(&a.plane.n, &b.plane.n, sizeof(a.plane.n)), 0);
  EXPECT_EQ(a.plane.d, b.plane.d);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(cv::countNonZero(a.ground_mask != b.ground_mask), 0);
  GroundRansac::Params P2 = P;
  P2.seed = 12345;
  const GroundRansac::Result c = run(P2, cloud);
  EXPECT_FALSE(c.plane.n == a.plane.n && c.plane.d == a.plane.d) << "the seed has no effect";
  // With the refits both seeds converge to the same floor.
  GroundRansac::Params Pr = GroundRansac::indoor(), Pr2 = Pr;
  Pr2.seed = 12345;
  const GroundRansac::Result ar = run(Pr, cloud), cr = run(Pr2, cloud);
  EXPECT_LT(angle_deg(ar.plane.n, cr.plane.n), 0.05f);
  EXPECT_NEAR(ar.plane.d, cr.plane.d, 0.002f);
  // Two threads give bit-identical results.
  GroundRansac::Params Pt = Pr;
  Pt.num_threads = 2;
  const GroundRansac::Result t = run(Pt, cloud);
  EXPECT_EQ(std::memcmp(&t.plane.n, &ar.plane.n, sizeof(t.plane.n)), 0);
  EXPECT_EQ(t.plane.d, ar.plane.d);
  EXPECT_EQ(cv::countNonZero(t.ground_mask != ar.ground_mask), 0);
}

TEST(GroundRansac, PreviousPlaneHelpsWithFewIterations) {
  const CameraIntrinsics K = vga();
  Scene s;
  s.cam_h = 1.46;
  s.add_floor();
  s.noise_a = 0.003;
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(30.f, 0.f);
  cv::Mat cloud = world_cloud(render(s, K, R).depth, K, R, 1.5f);
  // Clutter: 70 % of the points get a random height inside the candidate band, so a random
  // 3-point sample lies on the floor with probability ~0.3^3 = 3 %.
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> U(0.f, 1.f), Hh(-0.3f, 0.3f);
  for (int v = 0; v < cloud.rows; ++v)
    for (int u = 0; u < cloud.cols; ++u)
      if (U(rng) < 0.7f) cloud.at<cv::Vec3f>(v, u)[2] = Hh(rng);
  GroundRansac::Params P = GroundRansac::indoor();
  P.iterations = 2;
  P.min_inlier_fraction = 0.2f;
  Plane prev;  // last frame's plane: 0.3 deg and 1 cm off
  prev.n = Eigen::Vector3f(0.f, std::sin(0.3f * kDeg), std::cos(0.3f * kDeg));
  prev.d = -0.04f + 0.01f;  // the camera is 4 cm below the nominal height: floor at z = +0.04
  int ok_without = 0, ok_with = 0, used_prev = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    P.seed = seed;
    const GroundRansac::Result a = run(P, cloud);
    const GroundRansac::Result b = run(P, cloud, &prev);
    ok_without += a.status == Status::Ok && a.plane.inclination_deg() < 0.5f &&
                  std::abs(a.plane.d + 0.04f) < 0.01f;
    ok_with += b.status == Status::Ok && b.plane.inclination_deg() < 0.5f &&
               std::abs(b.plane.d + 0.04f) < 0.01f;
    used_prev += b.used_previous;
  }
  EXPECT_EQ(ok_with, 20) << "without: " << ok_without << " used previous: " << used_prev;
  EXPECT_LT(ok_without, 10);
  EXPECT_GT(used_prev, 10);
  // A previous plane far from the rig-height prior (a 0.75 m table top) is not trusted.
  Plane table;
  table.d = -0.75f;
  P.iterations = 100;
  P.min_inlier_fraction = 0.05f;
  const GroundRansac::Result t = run(P, cloud, &table);
  EXPECT_EQ(t.status, Status::Ok);
  EXPECT_FALSE(t.used_previous);
  EXPECT_NEAR(t.plane.d, -0.04f, 0.01f);
  // use_previous_plane = false ignores it.
  P.use_previous_plane = false;
  P.seed = 1;
  const GroundRansac::Result c = run(P, cloud, &prev);
  EXPECT_FALSE(c.used_previous);
}

TEST(GroundRansac, SteadyStateReusesBuffers) {
  const CameraIntrinsics K = vga();
  Scene s;
  s.add_floor();
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(30.f, 0.f);
  const cv::Mat cloud = world_cloud(render(s, K, R).depth, K, R, 1.5f);
  // One thread: a second thread's start allocates, and is not what this test is about.
  GroundRansac::Params P = GroundRansac::indoor();
  P.num_threads = 1;
  const GroundRansac r(P);
  GroundRansac::Workspace ws;
  GroundRansac::Result out;
  // First a frame with the right half missing, then the full one: more candidates and hypotheses
  // than before must still fit the buffers sized on the first frame (the workspace's buffers are
  // private: that they are reused shows as no allocation at all).
  cv::Mat half = cloud.clone();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  half(cv::Rect(320, 0, 320, 480)).setTo(cv::Scalar(nan, nan, nan));
  r({half, nullptr}, ws, out);
  ASSERT_EQ(out.status, Status::Ok);
  const int first_candidates = out.candidates;
  const uchar* mask = out.ground_mask.data;
  const Plane previous = out.plane;
  {
    test::CountAllocations count;
    r({cloud, &previous}, ws, out);
    EXPECT_EQ(count.count(), 0);
  }
  EXPECT_GT(out.candidates, first_candidates);
  EXPECT_EQ(out.ground_mask.data, mask);
  EXPECT_EQ(out.status, Status::Ok);
}

TEST(GroundRansac, ParamsValidationNamesEveryViolation) {
  GroundRansac::Params P;
  P.inlier_threshold_m = -0.02f;
  P.max_inclination_deg = 60.f;
  P.iterations = 0;
  P.subsample_step = 0;
  P.min_candidates = 2;
  P.min_inlier_fraction = 1.5f;
  P.min_inliers = 1;
  P.refit_iterations = 9;
  P.num_threads = 0;
  try {
    const GroundRansac r(P);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_THAT(m, ::testing::HasSubstr(
                       "GroundRansac::Params::inlier_threshold_m = -0.02: must be in (0, 0.5]"));
    EXPECT_THAT(m, ::testing::HasSubstr(
                       "GroundRansac::Params::max_inclination_deg = 60: must be in (0, 45]"));
    EXPECT_THAT(
        m, ::testing::HasSubstr("GroundRansac::Params::iterations = 0: must be in [1, 10000]"));
    EXPECT_THAT(
        m, ::testing::HasSubstr("GroundRansac::Params::subsample_step = 0: must be in [1, 64]"));
    EXPECT_THAT(m, ::testing::HasSubstr(
                       "GroundRansac::Params::min_candidates = 2: must be in [3, 1000000]"));
    EXPECT_THAT(m, ::testing::HasSubstr(
                       "GroundRansac::Params::min_inlier_fraction = 1.5: must be in (0, 1]"));
    EXPECT_THAT(
        m, ::testing::HasSubstr("GroundRansac::Params::min_inliers = 1: must be in [3, 1000000]"));
    EXPECT_THAT(
        m, ::testing::HasSubstr("GroundRansac::Params::refit_iterations = 9: must be in [0, 5]"));
    EXPECT_THAT(m, ::testing::HasSubstr("GroundRansac::Params::num_threads = 0: must be 1 or 2"));
  }
  GroundRansac::Params Q;
  Q.candidate_band_m = 0.01f;
  EXPECT_THROW(GroundRansac{Q}, ConfigError);
  EXPECT_NO_THROW(GroundRansac{GroundRansac::indoor()});
  EXPECT_NO_THROW(GroundRansac{GroundRansac::outdoor()});
}

// Every numeric field's documented range (ground_ransac.hpp, docs/formats.md), at its boundaries.
TEST(GroundRansac, EveryParameterHasBothBounds) {
  using P = GroundRansac::Params;
  using test::above;
  using test::expect_range;
  P b;
  b.inlier_threshold_m = 1e-4f;  // so that candidate_band_m's lower boundary is not below it
  expect_range(b, &P::inlier_threshold_m, "inlier_threshold_m", 1e-4f, 0.f, 0.5f, above(0.5f),
               "in (0, 0.5]");
  expect_range(b, &P::max_inclination_deg, "max_inclination_deg", 1e-3f, 0.f, 45.f, above(45.f),
               "in (0, 45]");
  expect_range(b, &P::sample_inclination_margin_deg, "sample_inclination_margin_deg", 0.f, -1e-3f,
               45.f, above(45.f), "in [0, 45]");
  expect_range(b, &P::candidate_band_m, "candidate_band_m", 1e-4f, 0.f, 3.f, above(3.f),
               "in (0, 3]");
  expect_range(b, &P::iterations, "iterations", 1, 0, 10000, 10001, "in [1, 10000]");
  expect_range(b, &P::subsample_step, "subsample_step", 1, 0, 64, 65, "in [1, 64]");
  expect_range(b, &P::min_candidates, "min_candidates", 3, 2, 1000000, 1000001, "in [3, 1000000]");
  expect_range(b, &P::min_inlier_fraction, "min_inlier_fraction", 1e-6f, 0.f, 1.f, above(1.f),
               "in (0, 1]");
  expect_range(b, &P::min_inliers, "min_inliers", 3, 2, 1000000, 1000001, "in [3, 1000000]");
  expect_range(b, &P::refit_iterations, "refit_iterations", 0, -1, 5, 6, "in [0, 5]");
  expect_range(b, &P::num_threads, "num_threads", 1, 0, 2, 3, "1 or 2");
  EXPECT_TRUE(GroundRansac::indoor().validate().empty());
  EXPECT_TRUE(GroundRansac::outdoor().validate().empty());
}

}  // namespace
}  // namespace trav
