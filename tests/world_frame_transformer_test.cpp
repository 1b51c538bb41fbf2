// WorldFrameTransformer: analytic floor rendered at known tilt and height comes back at height 0,
// invalid depth gives no point, distortion is undone, two threads equal one, bad input throws.
#include "traversable/world_frame_transformer.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <tuple>

#include "params_range.hpp"
#include "traversable/attitude_estimator.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

CameraIntrinsics vga() {
  CameraIntrinsics K;
  K.width = 640;
  K.height = 480;
  K.fx = 525.0;
  K.fy = 525.0;
  K.cx = 319.5;
  K.cy = 239.5;
  return K;
}

// Depth (camera z) of the floor z_w = 0 seen from height h with attitude R; 0 where the ray misses.
cv::Mat render_floor(const CameraIntrinsics& K, const Eigen::Matrix3f& R, float h) {
  cv::Mat depth(K.height, K.width, CV_32FC1, cv::Scalar(0));
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d ray((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      const double dz = (R.cast<double>() * ray).z();
      if (dz < -1e-6) depth.at<float>(v, u) = static_cast<float>(-h / dz);
    }
  return depth;
}

TEST(WorldFrameTransformer, LevelCameraPrincipalRayGoesForward) {
  const CameraIntrinsics K = vga();
  cv::Mat depth(K.height, K.width, CV_32FC1, cv::Scalar(2.0f));
  const Eigen::Matrix3f R = AttitudeEstimator::level_rotation();
  const WorldFrameTransformer wft({});
  WorldFrameTransformer::Result out;
  wft({depth, K, R, 1.5f}, out);
  ASSERT_EQ(out.cloud.type(), CV_32FC3);
  ASSERT_EQ(out.height.type(), CV_32FC1);
  EXPECT_EQ(out.valid_px, K.width * K.height);
  // Pixel (319.5, 239.5) is between pixels; (320, 240) is half a pixel right and below.
  const cv::Vec3f p = out.cloud.at<cv::Vec3f>(240, 320);
  EXPECT_NEAR(p[0], 2.0f * 0.5f / 525.f, 1e-6f);
  EXPECT_NEAR(p[1], 2.0f, 1e-6f);
  EXPECT_NEAR(p[2], 1.5f - 2.0f * 0.5f / 525.f, 1e-6f);
  // Top-left pixel: left (x < 0) and above the camera (z > 1.5).
  const cv::Vec3f q = out.cloud.at<cv::Vec3f>(0, 0);
  EXPECT_NEAR(q[0], 2.0f * -319.5f / 525.f, 1e-5f);
  EXPECT_NEAR(q[2], 1.5f + 2.0f * 239.5f / 525.f, 1e-5f);
  EXPECT_FLOAT_EQ(out.height.at<float>(0, 0), q[2]);
}

TEST(WorldFrameTransformer, TiltedFloorComesBackAtHeightZero) {
  const CameraIntrinsics K = vga();
  for (auto [pitch, roll, h] :
       {std::tuple{30.f, 0.f, 1.5f}, std::tuple{45.f, 8.f, 1.2f}, std::tuple{15.f, -5.f, 1.7f}}) {
    const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(pitch, roll);
    const cv::Mat depth = render_floor(K, R, h);
    WorldFrameTransformer::Params P;
    P.max_depth_m = 100.f;
    const WorldFrameTransformer wft(P);
    WorldFrameTransformer::Result out;
    wft({depth, K, R, h}, out);
    int expected = 0;
    double max_err = 0.0;
    for (int v = 0; v < K.height; ++v)
      for (int u = 0; u < K.width; ++u) {
        const float d = depth.at<float>(v, u);
        const float z = out.height.at<float>(v, u);
        if (d >= P.min_depth_m && d <= P.max_depth_m) {
          ++expected;
          ASSERT_TRUE(std::isfinite(z));
          max_err = std::max(max_err, std::abs(static_cast<double>(z)) / d);
          // Forward distance is positive for every floor point in view.
          EXPECT_GT(out.cloud.at<cv::Vec3f>(v, u)[1], 0.f);
        } else {
          EXPECT_TRUE(std::isnan(z));
        }
      }
    EXPECT_EQ(out.valid_px, expected);
    EXPECT_GT(expected, K.width * K.height / 3);
    EXPECT_LT(max_err, 1e-5) << "relative height error at pitch " << pitch;
  }
}

TEST(WorldFrameTransformer, InvalidDepthGivesNoPoint) {
  const CameraIntrinsics K = vga();
  cv::Mat depth(K.height, K.width, CV_32FC1, cv::Scalar(3.0f));
  const float bad[] = {0.f,
                       -1.f,
                       std::numeric_limits<float>::quiet_NaN(),
                       std::numeric_limits<float>::infinity(),
                       -std::numeric_limits<float>::infinity(),
                       0.1f /* < min_depth 0.2 */,
                       12.f /* > max_depth 10 */};
  for (int i = 0; i < 7; ++i) depth.at<float>(10, 10 + i) = bad[i];
  const WorldFrameTransformer wft({});
  WorldFrameTransformer::Result out;
  wft({depth, K, AttitudeEstimator::from_pitch_roll(20.f, 0.f), 1.5f}, out);
  EXPECT_EQ(out.valid_px, K.width * K.height - 7);
  for (int i = 0; i < 7; ++i) {
    const cv::Vec3f p = out.cloud.at<cv::Vec3f>(10, 10 + i);
    EXPECT_TRUE(std::isnan(p[0]) && std::isnan(p[1]) && std::isnan(p[2])) << "value " << bad[i];
    EXPECT_TRUE(std::isnan(out.height.at<float>(10, 10 + i)));
  }
  EXPECT_TRUE(std::isfinite(out.height.at<float>(10, 17)));
}

TEST(WorldFrameTransformer, TwoThreadsEqualOneAndBuffersAreReused) {
  const CameraIntrinsics K = vga();
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(35.f, 3.f);
  const cv::Mat depth = render_floor(K, R, 1.5f);
  WorldFrameTransformer::Params P1, P2;
  P2.num_threads = 2;
  WorldFrameTransformer::Result a, b;
  const WorldFrameTransformer one(P1), two(P2);
  one({depth, K, R, 1.5f}, a);
  two({depth, K, R, 1.5f}, b);
  EXPECT_EQ(a.valid_px, b.valid_px);
  // NaN != NaN, so compare bit patterns.
  EXPECT_EQ(std::memcmp(a.cloud.data, b.cloud.data, a.cloud.total() * a.cloud.elemSize()), 0);
  const uchar* before = b.cloud.data;
  two({depth, K, R, 1.5f}, b);
  EXPECT_EQ(b.cloud.data, before);
}

TEST(WorldFrameTransformer, DistortedIntrinsicsUndoTheDistortion) {
  CameraIntrinsics K = vga();
  K.dist = {0.12, -0.25, 0.001, -0.0015, 0.05};
  cv::Mat depth(K.height, K.width, CV_32FC1, cv::Scalar(2.5f));
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(25.f, -4.f);
  const float h = 1.4f;
  const WorldFrameTransformer wft({});
  WorldFrameTransformer::Result out;
  wft({depth, K, R, h}, out);
  ASSERT_FALSE(out.rays.empty());
  // Back to the camera frame and re-project with OpenCV's forward distortion model.
  std::vector<cv::Point3f> pts;
  std::vector<cv::Point2f> px;
  for (int v = 0; v < K.height; v += 37)
    for (int u = 0; u < K.width; u += 41) {
      const cv::Vec3f w = out.cloud.at<cv::Vec3f>(v, u);
      const Eigen::Vector3f pc =
          R.transpose() * (Eigen::Vector3f(w[0], w[1], w[2]) - Eigen::Vector3f(0, 0, h));
      EXPECT_NEAR(pc.z(), 2.5f, 1e-4f);
      pts.emplace_back(pc.x(), pc.y(), pc.z());
      px.emplace_back(static_cast<float>(u), static_cast<float>(v));
    }
  std::vector<cv::Point2f> proj;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cv::Mat(K.K()),
                    cv::Mat(1, 5, CV_64F, K.dist.data()), proj);
  double worst = 0;
  for (std::size_t i = 0; i < px.size(); ++i)
    worst = std::max(worst, static_cast<double>(cv::norm(proj[i] - px[i])));
  EXPECT_LT(worst, 0.05) << "px";
  // The ray table is kept for the next frame with the same intrinsics.
  const uchar* rays = out.rays.data;
  wft({depth, K, R, h}, out);
  EXPECT_EQ(out.rays.data, rays);
}

TEST(WorldFrameTransformer, WrongInputThrowsInputError) {
  const CameraIntrinsics K = vga();
  const Eigen::Matrix3f R = AttitudeEstimator::level_rotation();
  const WorldFrameTransformer wft({});
  WorldFrameTransformer::Result out;
  cv::Mat u16(K.height, K.width, CV_16UC1, cv::Scalar(1000));
  EXPECT_THROW(wft({u16, K, R, 1.5f}, out), InputError);
  cv::Mat small(240, 320, CV_32FC1, cv::Scalar(1.f));
  try {
    wft({small, K, R, 1.5f}, out);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("depth is 320x240 but the intrinsics are 640x480"));
  }
  cv::Mat empty;
  EXPECT_THROW(wft({empty, K, R, 1.5f}, out), InputError);
  cv::Mat ok(K.height, K.width, CV_32FC1, cv::Scalar(1.f));
  Eigen::Matrix3f notrot = 2.f * R;
  EXPECT_THROW(wft({ok, K, notrot, 1.5f}, out), InputError);
  EXPECT_THROW(wft({ok, K, R, std::numeric_limits<float>::quiet_NaN()}, out), InputError);
}

TEST(WorldFrameTransformer, ParamsValidationNamesEveryViolation) {
  WorldFrameTransformer::Params P;
  P.min_depth_m = -0.5f;
  P.max_depth_m = -1.f;
  P.num_threads = 3;
  try {
    const WorldFrameTransformer wft(P);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_THAT(m, ::testing::HasSubstr(
                       "WorldFrameTransformer::Params::min_depth_m = -0.5: must be in [0, 10]"));
    EXPECT_THAT(m, ::testing::HasSubstr("WorldFrameTransformer::Params::max_depth_m = -1: must be "
                                        "in (min_depth_m (-0.5), 100]"));
    EXPECT_THAT(
        m, ::testing::HasSubstr("WorldFrameTransformer::Params::num_threads = 3: must be 1 or 2"));
  }
}

// Every numeric field's documented range (world_frame_transformer.hpp, docs/formats.md).
TEST(WorldFrameTransformer, EveryParameterHasBothBounds) {
  using P = WorldFrameTransformer::Params;
  using test::above;
  using test::expect_range;
  P b;
  b.max_depth_m = 50.f;
  expect_range(b, &P::min_depth_m, "min_depth_m", 0.f, -1e-3f, 10.f, above(10.f), "in [0, 10]");
  P m = b;
  m.min_depth_m = 0.2f;
  expect_range(m, &P::max_depth_m, "max_depth_m", above(0.2f), 0.2f, 100.f, above(100.f),
               "in (min_depth_m (0.2), 100]");
  expect_range(b, &P::num_threads, "num_threads", 1, 0, 2, 3, "1 or 2");
}

}  // namespace
}  // namespace trav
