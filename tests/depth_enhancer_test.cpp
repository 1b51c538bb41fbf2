// DepthEnhancer on a rendered stereo scene with known depth: floor, a box and a back wall with a
// random texture fixed to the surfaces, seen by a rectified pair (f 525 px, B 7 cm) and by a colour
// camera. Sensor depth is the true depth with a structured-light-like loss (range limit, blobs,
// dropout). Checked: density sensor < re-matched < guided-filled, accuracy of every stage against
// the true depth, both matchers, the registration path, raw-calibration rectification, statuses.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include <Eigen/LU>
#include <opencv2/imgcodecs.hpp>

#include "params_range.hpp"
#include "traversable/depth_enhancer.hpp"
#include "traversable/errors.hpp"
#include "traversable/simulator.hpp"

namespace trav {
namespace {

constexpr int W = 640, H = 480;
constexpr double kF = 525.0, kB = 0.07;

CameraIntrinsics make_K() {
  CameraIntrinsics K;
  K.width = W;
  K.height = H;
  K.fx = K.fy = kF;
  K.cx = 319.5;
  K.cy = 239.5;
  return K;
}

std::uint32_t hash3(std::int64_t x, std::int64_t y, std::int64_t z) {
  std::uint64_t h = static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ULL ^
                    static_cast<std::uint64_t>(y) * 0xC2B2AE3D27D4EB4FULL ^
                    static_cast<std::uint64_t>(z) * 0x165667B19E3779F9ULL;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ULL;
  h ^= h >> 32;
  return static_cast<std::uint32_t>(h);
}

// Blocky two-scale texture fixed in the scene (3 cm and 9 cm cells), value in [0, 1].
double texture(const cv::Vec3d& p, int surface) {
  auto cell = [&](double s) {
    return (hash3(static_cast<std::int64_t>(std::floor(p[0] / s)) + surface * 7919,
                  static_cast<std::int64_t>(std::floor(p[1] / s)),
                  static_cast<std::int64_t>(std::floor(p[2] / s))) &
            0xFFFF) /
           65535.0;
  };
  return 0.6 * cell(0.03) + 0.4 * cell(0.09);
}

// Scene (left camera frame, y down): floor y = 1.2, wall z = 6, box [-0.4,0.4]x[0.5,1.2]x[2.2,2.6].
// Returns depth along the camera axis and the surface id (0 floor, 1 wall, 2 box).
double cast(const cv::Vec3d& o, const cv::Vec3d& d, int& surface, cv::Vec3d& hit) {
  double best = std::numeric_limits<double>::infinity();
  surface = -1;
  if (d[1] > 1e-9) {
    const double t = (1.2 - o[1]) / d[1];
    if (t > 0 && t < best) {
      best = t;
      surface = 0;
    }
  }
  if (d[2] > 1e-9) {
    const double t = (6.0 - o[2]) / d[2];
    if (t > 0 && t < best) {
      best = t;
      surface = 1;
    }
  }
  const cv::Vec3d lo(-0.4, 0.5, 2.2), hi(0.4, 1.2, 2.6);
  double t0 = 0, t1 = best;
  bool ok = true;
  for (int k = 0; k < 3 && ok; ++k) {
    if (std::abs(d[k]) < 1e-12) {
      ok = o[k] >= lo[k] && o[k] <= hi[k];
      continue;
    }
    double a = (lo[k] - o[k]) / d[k], b = (hi[k] - o[k]) / d[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    ok = t0 <= t1;
  }
  if (ok && t0 > 0 && t0 < best) {
    best = t0;
    surface = 2;
  }
  hit = o + best * d;
  return best;
}

// Renders grey image, true depth in a camera at `centre` (axes parallel to the left camera).
void render(const CameraIntrinsics& K, const cv::Vec3d& centre, cv::Mat& grey, cv::Mat& depth) {
  grey.create(K.height, K.width, CV_8UC1);
  depth.create(K.height, K.width, CV_32FC1);
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const cv::Vec3d d((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      int s;
      cv::Vec3d hit;
      const double t = cast(centre, d, s, hit);
      depth.at<float>(v, u) = static_cast<float>(t);  // d has unit z: t is the depth
      const double shade = s == 0 ? 0.85 : (s == 1 ? 0.65 : 1.0);
      grey.at<std::uint8_t>(v, u) =
          cv::saturate_cast<std::uint8_t>(30 + 200 * shade * texture(hit, s));
    }
}

// Structured-light-like loss: no depth beyond 4 m, 40 blobs of radius 4-14 px, 10 % dropout.
cv::Mat sensor_from(const cv::Mat& truth, std::uint32_t seed) {
  cv::Mat d = truth.clone();
  d.setTo(0.f, truth > 4.0f);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> xu(0, W - 1), yu(0, H - 1), ru(4, 14);
  for (int i = 0; i < 40; ++i)
    cv::circle(d, {xu(rng), yu(rng)}, ru(rng), cv::Scalar(0.f), cv::FILLED);
  std::bernoulli_distribution drop(0.10);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u)
      if (drop(rng)) d.at<float>(v, u) = 0.f;
  return d;
}

struct Scene {
  Calibration calib;
  FrameSet frame;
  cv::Mat truth;  // true depth in the colour camera
};

// colour camera = left rectified camera unless `offset` moves it (then depth must be registered).
Scene make_scene(const cv::Vec3d& color_offset = {0, 0, 0}) {
  Scene s;
  const CameraIntrinsics K = make_K();
  s.calib.color = K;
  s.calib.stereo.present = true;
  s.calib.stereo.baseline = kB;
  s.calib.stereo.rectified = K;
  s.calib.stereo.T_color_left = Eigen::Matrix4d::Identity();
  for (int i = 0; i < 3; ++i) s.calib.stereo.T_color_left(i, 3) = -color_offset[i];
  cv::Mat dl, dr, grey_c;
  render(K, {0, 0, 0}, s.frame.ir_left, dl);
  render(K, {kB, 0, 0}, s.frame.ir_right, dr);
  render(K, color_offset, grey_c, s.truth);
  cv::cvtColor(grey_c, s.frame.color, cv::COLOR_GRAY2BGR);
  s.frame.depth = sensor_from(s.truth, 17);
  s.frame.gt_depth = s.truth;
  return s;
}

struct Errors {
  double median = 0, p95 = 0;
  int n = 0;
};
// Relative depth error |z - t| / t over pixels selected by `mask` (and z > 0).
Errors rel_errors(const cv::Mat& z, const cv::Mat& t, const cv::Mat& mask) {
  std::vector<double> e;
  for (int v = 0; v < z.rows; ++v)
    for (int u = 0; u < z.cols; ++u)
      if (mask.at<std::uint8_t>(v, u) && z.at<float>(v, u) > 0.f)
        e.push_back(std::abs(z.at<float>(v, u) - t.at<float>(v, u)) / t.at<float>(v, u));
  Errors r;
  r.n = static_cast<int>(e.size());
  if (e.empty()) return r;
  std::sort(e.begin(), e.end());
  r.median = e[e.size() / 2];
  r.p95 = e[e.size() * 95 / 100];
  return r;
}

// Median disparity error, px, of depth z against truth t (fB/z vs fB/t) where mask and z > 0:
// the natural unit of stereo error (a 1/16 px SGBM step is 2 % of depth at the 6 m wall).
double median_disp_error(const cv::Mat& z, const cv::Mat& t, const cv::Mat& mask) {
  std::vector<double> e;
  for (int v = 0; v < z.rows; ++v)
    for (int u = 0; u < z.cols; ++u)
      if (mask.at<std::uint8_t>(v, u) && z.at<float>(v, u) > 0.f)
        e.push_back(std::abs(kF * kB / z.at<float>(v, u) - kF * kB / t.at<float>(v, u)));
  if (e.empty()) return std::numeric_limits<double>::infinity();
  std::nth_element(e.begin(), e.begin() + static_cast<long>(e.size() / 2), e.end());
  return e[e.size() / 2];
}

// A matcher that returns the true disparity of the left image: isolates what the enhancer does
// after matching (depth conversion, registration, fusion) from matching errors.
class TrueDisparity final : public StereoMatcher {
 public:
  explicit TrueDisparity(cv::Mat disparity) : disparity_(std::move(disparity)) {}
  void compute(const cv::Mat& left, const cv::Mat& right, Workspace&, cv::Mat& out) const override {
    check_input(left, right);
    disparity_.copyTo(out);
  }
  int min_disparity() const override { return 0; }
  int max_disparity() const override { return 63; }
  std::string name() const override { return "truth"; }

 private:
  cv::Mat disparity_;
};

// The matchers by their params.yaml names (the test tables print them).
StereoKind kind(const std::string& name) {
  StereoKind k = StereoKind::Elas;
  EXPECT_TRUE(from_string(name, k)) << name;
  return k;
}

StereoParams stereo_params() {
  StereoParams p;
  p.num_disparities = 64;
  return p;
}

class DepthEnhancerMatchers : public ::testing::TestWithParam<const char*> {};

TEST_P(DepthEnhancerMatchers, DensityGrowsSensorRematchedGuidedAndStaysAccurate) {
  const Scene s = make_scene();
  DepthEnhancer::Workspace ws;
  DepthEnhancer::Result sensor, stereo, dual;
  DepthEnhancer(DepthEnhancer::Params::sensor_only(), s.calib, kind(GetParam()), stereo_params())(
      s.frame, ws, sensor);
  DepthEnhancer(DepthEnhancer::Params::stereo_only(), s.calib, kind(GetParam()), stereo_params())(
      s.frame, ws, stereo);
  DepthEnhancer(DepthEnhancer::Params::dual(), s.calib, kind(GetParam()), stereo_params())(
      s.frame, ws, dual);
  ASSERT_EQ(sensor.status, Status::Ok) << sensor.message;
  ASSERT_EQ(stereo.status, Status::Ok) << stereo.message;
  ASSERT_EQ(dual.status, Status::Ok) << dual.message;
  EXPECT_TRUE(dual.used_sensor && dual.used_stereo);
  EXPECT_TRUE(dual.message.empty()) << dual.message;

  // Yang 2016 Table 2: sensor depth < + re-matching < + guided filter (100 % in range).
  const DepthEnhancer::Density& d = dual.density;
  EXPECT_NEAR(d.sensor, static_cast<float>(cv::countNonZero(s.frame.depth)) / (W * H), 1e-6);
  EXPECT_LT(d.sensor, 0.75f);
  EXPECT_GT(d.fused, d.sensor + 0.1f);
  EXPECT_GT(d.final, d.fused);
  // The left 63 columns have no disparity (outside the search range) and the wall there is beyond
  // the sensor's 4 m: that strip is outside the measurable range and must stay (mostly) empty.
  EXPECT_GT(d.final, 0.92f);
  EXPECT_GT(d.in_range, 0.99f);
  EXPECT_GT(stereo.density.stereo_left, 0.6f);

  // Every source code has the meaning it claims.
  const cv::Mat all(H, W, CV_8UC1, cv::Scalar(255));
  const Errors e_sensor = rel_errors(dual.depth, s.truth, dual.source == 1);
  const double e_stereo = median_disp_error(dual.depth, s.truth, dual.source == 2);
  const int n_stereo = cv::countNonZero(dual.source == 2);
  const Errors e_filled = rel_errors(dual.depth, s.truth, dual.source == 3);
  const double e_stereo_only = median_disp_error(stereo.depth, s.truth, stereo.source == 2);
  EXPECT_EQ(e_sensor.median, 0.0);  // sensor depth passes through unchanged
  EXPECT_EQ(e_sensor.n, cv::countNonZero(s.frame.depth));
  EXPECT_GT(n_stereo, W * H / 10);
  EXPECT_LT(e_stereo, 0.25) << GetParam();
  EXPECT_LT(e_stereo_only, 0.25) << GetParam();
  EXPECT_GT(e_filled.n, 0);
  EXPECT_LT(e_filled.median, 0.03) << GetParam();
  EXPECT_LT(e_filled.p95, 0.15) << GetParam();
  // Sensor mode alone densifies the sensor depth: the same sensor pixels, filled holes near them.
  EXPECT_EQ(cv::countNonZero(sensor.source == 1), cv::countNonZero(s.frame.depth));
  EXPECT_EQ(cv::countNonZero(sensor.source == 2), 0);
  EXPECT_GT(sensor.density.final, sensor.density.sensor);
  // Dropout holes (truth inside the sensor's 4 m) are filled accurately. Holes whose truth is
  // beyond the range (the 6 m wall above the 2.2 m box) look like dropouts next to the box: colour
  // cannot tell them apart here, so up to max_fill_radius_px of box depth is invented there; count
  // it.
  const cv::Mat in_range = (sensor.source == 3) & (s.truth < 4.0f);
  const cv::Mat beyond = (sensor.source == 3) & (s.truth >= 4.0f);
  const Errors e_sensor_filled = rel_errors(sensor.depth, s.truth, in_range);
  EXPECT_LT(e_sensor_filled.median, 0.01);
  EXPECT_LT(e_sensor_filled.p95, 0.10);  // the tail: holes on the box/floor silhouette
  const int n_beyond = cv::countNonZero(beyond);
  // The box top edge is ~190 px long: a band of at most max_fill_radius_px + subsample above it.
  EXPECT_LT(n_beyond, 200 * (GuidedDensifier::Params{}.max_fill_radius_px + 4));
  RecordProperty("sensor_only_filled_beyond_range_px", std::to_string(n_beyond));
  RecordProperty("density_sensor", std::to_string(d.sensor));
  RecordProperty("density_rematched", std::to_string(d.fused));
  RecordProperty("density_guided", std::to_string(d.final));
  RecordProperty("filled_median_rel_error", std::to_string(e_filled.median));
}

INSTANTIATE_TEST_SUITE_P(Matchers, DepthEnhancerMatchers, ::testing::Values("sgbm", "elas"));

TEST(DepthEnhancer, RegistersStereoDepthIntoAnOffsetColourCamera) {
  // Colour camera 4 cm left of and 2 cm above the left IR camera (RealSense-like layout).
  const Scene s = make_scene({-0.04, -0.02, 0.0});
  DepthEnhancer::Params p = DepthEnhancer::Params::stereo_only();
  p.densify = false;
  const SgbmMatcher sgbm{SgbmMatcher::Params{}};
  const DepthEnhancer enh(p, s.calib, &sgbm);
  DepthEnhancer::Workspace ws;
  DepthEnhancer::Result out;
  enh(s.frame, ws, out);
  ASSERT_EQ(out.status, Status::Ok) << out.message;
  EXPECT_GT(cv::countNonZero(out.source), W * H / 2);
  EXPECT_LT(median_disp_error(out.depth, s.truth, out.source > 0), 0.25);

  // With the true disparity the registered depth must be the colour camera's true depth
  // everywhere except next to silhouettes (rounding picks either side there).
  cv::Mat dl, gray_l, disp(H, W, CV_32FC1);
  render(make_K(), {0, 0, 0}, gray_l, dl);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u)
      disp.at<float>(v, u) = static_cast<float>(kF * kB) / dl.at<float>(v, u);
  const TrueDisparity truth_matcher(disp);
  DepthEnhancer::Result exact, unregistered;
  DepthEnhancer(p, s.calib, &truth_matcher)(s.frame, ws, exact);
  Calibration wrong = s.calib;
  wrong.stereo.T_color_left = Eigen::Matrix4d::Identity();
  DepthEnhancer(p, wrong, &truth_matcher)(s.frame, ws, unregistered);
  auto gross = [&](const cv::Mat& z) {
    int n = 0, bad = 0;
    for (int v = 0; v < H; ++v)
      for (int u = 0; u < W; ++u) {
        const float zz = z.at<float>(v, u), t = s.truth.at<float>(v, u);
        if (zz <= 0.f) continue;
        ++n;
        bad += std::abs(zz - t) > 0.01f * t;
      }
    return static_cast<double>(bad) / std::max(n, 1);
  };
  EXPECT_GT(cv::countNonZero(exact.depth), W * H * 9 / 10);
  EXPECT_LT(gross(exact.depth), 0.01);         // registered: < 1 % of pixels off by > 1 %
  EXPECT_GT(gross(unregistered.depth), 0.10);  // the 2 cm height offset alone moves the floor
}

TEST(DepthEnhancer, RectifiesARawPairWithTheCalibration) {
  // Raw calibration of an already-rectified pair (no distortion, no rotation): stereoRectify must
  // reproduce the same intrinsics and baseline and the remapped images must match the input.
  Scene s = make_scene();
  StereoCalibration& st = s.calib.stereo;
  st.has_raw = true;
  st.left_raw = st.right_raw = make_K();
  st.R_right_left = Eigen::Matrix3d::Identity();
  st.t_right_left = Eigen::Vector3d(-kB, 0, 0);
  const StereoRectifier rect(st);
  EXPECT_TRUE(rect.remaps());
  EXPECT_NEAR(rect.baseline(), kB, 1e-9);
  EXPECT_NEAR(rect.rectified().fx, kF, 1e-6);
  cv::Mat l, r;
  rect(s.frame.ir_left, s.frame.ir_right, l, r);
  cv::Mat diff;
  cv::absdiff(l, s.frame.ir_left, diff);
  EXPECT_LE(cv::norm(diff, cv::NORM_INF), 1.0);
  // And the whole enhancer runs through the remap path with the same result quality.
  const DepthEnhancer enh(DepthEnhancer::Params::stereo_only(), s.calib, StereoKind::Sgbm,
                          stereo_params());
  DepthEnhancer::Workspace ws;
  DepthEnhancer::Result out;
  enh(s.frame, ws, out);
  ASSERT_EQ(out.status, Status::Ok) << out.message;
  EXPECT_LT(median_disp_error(out.depth, s.truth, out.source == 2), 0.25);
}

TEST(DepthEnhancer, BadInputGivesStatusesAndConfigErrors) {
  const Scene s = make_scene();
  DepthEnhancer::Workspace ws;
  DepthEnhancer::Result out;
  const DepthEnhancer stereo(DepthEnhancer::Params::stereo_only(), s.calib, StereoKind::Sgbm,
                             stereo_params());
  // Mismatched pair sizes.
  FrameSet f = s.frame;
  f.ir_right = s.frame.ir_right(cv::Rect(0, 0, W - 8, H)).clone();
  stereo(f, ws, out);
  EXPECT_EQ(out.status, Status::BadFrame);
  EXPECT_NE(out.message.find("sizes differ"), std::string::npos) << out.message;
  EXPECT_EQ(cv::countNonZero(out.depth), 0);
  // A pair of the wrong size for the calibration (unrectified / other camera).
  f.ir_left = cv::Mat(240, 320, CV_8UC1, cv::Scalar(10));
  f.ir_right = f.ir_left.clone();
  stereo(f, ws, out);
  EXPECT_EQ(out.status, Status::BadFrame);
  // Missing pair in stereo mode.
  f.ir_left.release();
  f.ir_right.release();
  stereo(f, ws, out);
  EXPECT_EQ(out.status, Status::BadFrame);
  // A uniform pair: nothing to match, nothing to fill.
  f = s.frame;
  f.ir_left = cv::Mat(H, W, CV_8UC1, cv::Scalar(128));
  f.ir_right = f.ir_left.clone();
  stereo(f, ws, out);
  EXPECT_EQ(out.status, Status::InsufficientDepth);
  EXPECT_EQ(cv::countNonZero(out.depth), 0);
  // One eye black (covered lens) or saturated (sun in the lens): not matched, with the reason, and
  // never a depth made from it.
  for (const auto& [value, word] : {std::pair{0, "black"}, std::pair{255, "saturated"}}) {
    for (int eye = 0; eye < 2; ++eye) {
      f = s.frame;
      (eye == 0 ? f.ir_left : f.ir_right) = cv::Mat(H, W, CV_8UC1, cv::Scalar(value));
      stereo(f, ws, out);
      EXPECT_EQ(out.status, Status::BadFrame) << word << " eye " << eye;
      EXPECT_NE(out.message.find(word), std::string::npos) << out.message;
      EXPECT_NE(out.message.find(eye == 0 ? "left" : "right"), std::string::npos) << out.message;
      EXPECT_EQ(cv::countNonZero(out.depth), 0);
    }
  }
  // A dim but textured eye (an IR image in a dark room) is still matched.
  f = s.frame;
  f.ir_left = s.frame.ir_left / 8 + 5;
  f.ir_right = s.frame.ir_right / 8 + 5;
  stereo(f, ws, out);
  EXPECT_NE(out.status, Status::BadFrame) << out.message;
  // Dual mode degrades to the stream that is there, and says so.
  const DepthEnhancer dual(DepthEnhancer::Params::dual(), s.calib, StereoKind::Sgbm,
                           stereo_params());
  f = s.frame;
  f.ir_right = cv::Mat(H, W, CV_8UC1, cv::Scalar(255));
  dual(f, ws, out);
  EXPECT_EQ(out.status, Status::Ok);
  EXPECT_FALSE(out.used_stereo);
  EXPECT_NE(out.message.find("saturated"), std::string::npos) << out.message;
  f = s.frame;
  f.depth.release();
  dual(f, ws, out);
  EXPECT_EQ(out.status, Status::Ok);
  EXPECT_FALSE(out.used_sensor);
  EXPECT_NE(out.message.find("no depth image"), std::string::npos) << out.message;
  f.ir_left.release();
  dual(f, ws, out);
  EXPECT_EQ(out.status, Status::BadFrame);
  // Sensor mode without depth, and with a wrongly sized colour image.
  const DepthEnhancer sensor(DepthEnhancer::Params::sensor_only(), s.calib, nullptr);
  f = s.frame;
  f.depth.release();
  sensor(f, ws, out);
  EXPECT_EQ(out.status, Status::BadFrame);
  f = s.frame;
  f.color = cv::Mat(100, 100, CV_8UC3);
  sensor(f, ws, out);
  EXPECT_EQ(out.status, Status::BadFrame);

  // Construction: stereo requested without a stereo calibration or without a matcher.
  Calibration no_stereo = s.calib;
  no_stereo.stereo = StereoCalibration{};
  EXPECT_THROW(DepthEnhancer(DepthEnhancer::Params::stereo_only(), no_stereo, StereoKind::Sgbm),
               ConfigError);
  EXPECT_THROW(DepthEnhancer(DepthEnhancer::Params::dual(), no_stereo, StereoKind::Elas),
               ConfigError);
  EXPECT_THROW(DepthEnhancer(DepthEnhancer::Params::dual(), s.calib, nullptr), ConfigError);
  EXPECT_NO_THROW(DepthEnhancer(DepthEnhancer::Params::sensor_only(), no_stereo, nullptr));
  // A raw calibration that cannot be rectified: cameras turned away from each other, or a vertical
  // pair. A ConfigError at construction, never garbage disparity per frame.
  Calibration apart = s.calib;
  apart.stereo.has_raw = true;
  apart.stereo.left_raw = apart.stereo.right_raw = make_K();
  apart.stereo.R_right_left =
      Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  apart.stereo.t_right_left = Eigen::Vector3d(-kB, 0, 0);
  try {
    DepthEnhancer e(DepthEnhancer::Params::stereo_only(), apart, StereoKind::Sgbm, stereo_params());
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("valid in both views"), std::string::npos) << e.what();
  }
  Calibration vertical = apart;
  vertical.stereo.R_right_left = Eigen::Matrix3d::Identity();
  vertical.stereo.t_right_left = Eigen::Vector3d(0, -kB, 0);
  try {
    DepthEnhancer e(DepthEnhancer::Params::stereo_only(), vertical, StereoKind::Sgbm,
                    stereo_params());
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("vertical"), std::string::npos) << e.what();
  }
  // Disparity range wider than the rectified image.
  Calibration narrow = s.calib;
  narrow.stereo.rectified.width = 48;
  try {
    DepthEnhancer e(DepthEnhancer::Params::stereo_only(), narrow, StereoKind::Sgbm,
                    stereo_params());
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("does not fit the rectified width 48"), std::string::npos)
        << e.what();
  }
  // Bad params are all reported.
  DepthEnhancer::Params p;
  p.min_depth_m = 0.f;
  p.min_density = 2.f;
  try {
    DepthEnhancer e(p, s.calib, nullptr);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("DepthEnhancer::Params::min_depth_m = 0: must be in (0, 10]"),
              std::string::npos)
        << m;
    EXPECT_NE(m.find("min_density = 2"), std::string::npos) << m;
  }
  EXPECT_EQ(depth_enhancer_mode("dual"), DepthEnhancer::Mode::Dual);
  EXPECT_THROW(depth_enhancer_mode("mono"), ConfigError);
}

// ---------------------------------------------------------------------------------------------
// Yang 2016 Table 2 on the simulator: density of sensor depth, + re-matching, + guided filter,
// and the error of every kind of depth against the true depth. Printed as Markdown table rows
// (docs/performance_enhancer.md quotes them).

struct SimRow {
  double sensor = 0, rematched = 0, guided = 0, err_sensor = 0, err_stereo = 0, err_filled = 0;
};

SimRow run_sim(const std::string& scene, const char* matcher, std::size_t index) {
  SimOptions o;
  o.frames = static_cast<int>(index) + 1;
  // Outdoor scenes carry a passive pair (sunlight drowns the projected dots), indoor an active one.
  o.passive_stereo = scene == "school_road" || scene == "playground" || scene == "open_field";
  SimSource src(scene, o);
  src.seek(index);
  FrameSet f;
  EXPECT_EQ(src.grab(f), FrameSetSource::Grab::Ok) << scene;
  DepthEnhancer::Params p = DepthEnhancer::Params::dual();
  if (src.outdoor()) p.sensor_max_range_m = 6.0f;
  const DepthEnhancer enh(p, src.calibration(), kind(matcher), stereo_params());
  DepthEnhancer::Workspace ws;
  DepthEnhancer::Result out;
  enh(f, ws, out);
  EXPECT_EQ(out.status, Status::Ok) << scene << ": " << out.message;
  SimRow r;
  r.sensor = out.density.sensor;
  r.rematched = out.density.fused;
  r.guided = out.density.final;
  const cv::Mat has_gt = f.gt_depth > 0.f;
  r.err_sensor = rel_errors(out.depth, f.gt_depth, (out.source == 1) & has_gt).median;
  r.err_stereo = rel_errors(out.depth, f.gt_depth, (out.source == 2) & has_gt).median;
  r.err_filled = rel_errors(out.depth, f.gt_depth, (out.source == 3) & has_gt).median;
  std::printf("| sim:%s #%zu | %s | %.1f %% | %.1f %% | %.1f %% | %.2f %% | %.2f %% | %.2f %% |\n",
              scene.c_str(), index, matcher, 100 * r.sensor, 100 * r.rematched, 100 * r.guided,
              100 * r.err_sensor, 100 * r.err_stereo, 100 * r.err_filled);
  return r;
}

TEST(DepthEnhancerSim, DensityTableOnTheSimulatorScenes) {
  std::printf(
      "| input | matcher | sensor depth | + re-matching | + guided filter | median rel. error: "
      "sensor | stereo | filled |\n");
  for (const char* matcher : {"elas", "sgbm"})
    for (const char* scene :
         {"office", "corridor", "steps", "dropoff", "school_road", "playground", "open_field"}) {
      const SimRow r = run_sim(scene, matcher, 15);
      const std::string sc = scene;
      EXPECT_LT(r.sensor + 0.1, r.rematched) << scene;
      EXPECT_LT(r.rematched, r.guided) << scene;
      EXPECT_LT(r.err_sensor, 0.01) << scene;  // sensor depth passes through untouched
      // Bounds from the measured numbers with margin (docs/performance_enhancer.md). Indoors the
      // stereo range ends at the walls; the corridor's far end and the outdoor scenes put stereo
      // depth at 10-20 m where 0.3 px of disparity error is 10-20 % of depth.
      if (sc == "office" || sc == "steps" || sc == "dropoff") {
        EXPECT_LT(r.err_stereo, 0.03) << scene << " " << matcher;
        EXPECT_LT(r.err_filled, 0.06) << scene << " " << matcher;
      } else if (sc == "corridor") {
        EXPECT_LT(r.err_stereo, 0.03) << scene << " " << matcher;
        EXPECT_LT(r.err_filled, 0.13) << scene << " " << matcher;
      } else {
        EXPECT_LT(r.err_stereo, 0.30) << scene << " " << matcher;
        EXPECT_LT(r.err_filled, 0.45) << scene << " " << matcher;
      }
    }
}

// ---------------------------------------------------------------------------------------------
// Real stereo frames (no sensor depth, no colour: the left rectified image is the guide).

struct RealRow {
  double stereo_left = 0, guided = 0, in_range = 0;
};

RealRow run_real(const std::string& name, const cv::Mat& left, const cv::Mat& right,
                 StereoCalibration st, const char* matcher, float max_depth_m) {
  Calibration c;
  const StereoRectifier rect(st);
  c.color = rect.rectified();
  st.T_color_left = Eigen::Matrix4d::Identity();
  c.stereo = st;
  DepthEnhancer::Params p = DepthEnhancer::Params::stereo_only();
  p.max_depth_m = max_depth_m;
  const DepthEnhancer enh(p, c, kind(matcher), stereo_params());
  FrameSet f;
  f.ir_left = left;
  f.ir_right = right;
  DepthEnhancer::Workspace ws;
  DepthEnhancer::Result out;
  enh(f, ws, out);
  EXPECT_EQ(out.status, Status::Ok) << name << ": " << out.message;
  EXPECT_TRUE(out.message.empty()) << out.message;  // the rectified grey image guided the fill
  RealRow r;
  r.stereo_left = out.density.stereo_left;
  r.guided = out.density.final;
  r.in_range = out.density.in_range;
  std::printf("| %s | %s | - | %.1f %% | %.1f %% (%.1f %% of the reachable) |\n", name.c_str(),
              matcher, 100 * out.density.fused, 100 * r.guided, 100 * r.in_range);
  return r;
}

StereoCalibration rectified_pair(int w, int h, double f, double cx, double cy, double baseline) {
  StereoCalibration st;
  st.present = true;
  st.baseline = baseline;
  st.rectified.width = w;
  st.rectified.height = h;
  st.rectified.fx = st.rectified.fy = f;
  st.rectified.cx = cx;
  st.rectified.cy = cy;
  return st;
}

// EuRoC cam0/cam1 (raw, radial-tangential): extrinsics from the two T_BS of the sensor.yaml files.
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
  return st;
}

cv::Mat read_grey(const std::string& path) {
  cv::Mat m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (m.empty()) ADD_FAILURE() << "cannot read " << path;
  return m;
}

TEST(DepthEnhancerReal, DensityOnRealStereoFrames) {
  const std::string data = TRAV_DATA_DIR;
  const std::string euroc = data + "/stereo_imu_euroc_v1_01/mav0/";
  const cv::Mat el = read_grey(euroc + "cam0/data/1403715273262142976.png");
  const cv::Mat er = read_grey(euroc + "cam1/data/1403715273262142976.png");
  const cv::Mat kl = read_grey(data + "/stereo_kitti_odometry_pair/left.png");
  const cv::Mat kr = read_grey(data + "/stereo_kitti_odometry_pair/right.png");
  const cv::Mat pl = read_grey(data + "/stereo_pcl_car_pair/stereo_left.png");
  const cv::Mat pr = read_grey(data + "/stereo_pcl_car_pair/stereo_right.png");
  ASSERT_FALSE(el.empty() || er.empty() || kl.empty() || kr.empty() || pl.empty() || pr.empty());
  const StereoCalibration euroc_st = euroc_calibration();
  EXPECT_NEAR(euroc_st.baseline, 0.110, 0.002);  // README: about 0.110 m
  const StereoCalibration kitti_st = rectified_pair(1241, 376, 718.856, 607.1928, 185.2157, 0.537);
  // The PCL pair has no calibration: an assumed f B (700 px * 0.12 m) only scales depth; the depth
  // range is opened wide so that density is that of the disparity.
  const StereoCalibration pcl_st = rectified_pair(640, 480, 700.0, 319.5, 239.5, 0.12);
  std::printf("| input | matcher | sensor depth | + re-matching | + guided filter |\n");
  for (const char* matcher : {"elas", "sgbm"}) {
    const RealRow e =
        run_real("EuRoC V1_01 cam0/cam1 (raw, rectified here)", el, er, euroc_st, matcher, 20.f);
    const RealRow k = run_real("KITTI odometry 00 pair", kl, kr, kitti_st, matcher, 80.f);
    const RealRow c = run_real("PCL car pair", pl, pr, pcl_st, matcher, 1000.f);
    for (const RealRow* r : {&e, &k, &c}) {
      EXPECT_GT(r->stereo_left, 0.3) << matcher;
      EXPECT_GT(r->guided, r->stereo_left + 0.04) << matcher;
      // Holes inside the reach that the filter's confidence rejects (large textureless areas).
      EXPECT_GT(r->in_range, 0.8) << matcher;
    }
  }
}

// The fields params.yaml's `enhance` section sets, at their documented bounds (docs/formats.md).
TEST(DepthEnhancer, EveryParameterHasBothBounds) {
  using P = DepthEnhancer::Params;
  using test::above;
  using test::expect_range;
  P b;
  b.max_depth_m = 50.f;
  expect_range(b, &P::min_depth_m, "min_depth_m", 1e-3f, 0.f, 10.f, above(10.f), "in (0, 10]");
  P m = b;
  m.min_depth_m = 0.2f;
  expect_range(m, &P::max_depth_m, "max_depth_m", above(0.2f), 0.2f, 1000.f, above(1000.f),
               "in (min_depth_m, 1000]");
  expect_range(b, &P::sensor_max_range_m, "sensor_max_range_m", 0.f, -1e-3f, 100.f, above(100.f),
               "in [0, 100]");
  expect_range(b, &P::min_density, "min_density", 0.f, -1e-3f, 1.f, above(1.f), "in [0, 1]");
  expect_range(b, &P::max_clipped_fraction, "max_clipped_fraction", 1e-3f, 0.f, 1.f, above(1.f),
               "in (0, 1]");
}

}  // namespace
}  // namespace trav
