// DepthDisparityFusion: precedence (measured sensor > measured stereo > filled), codes, range and
// bad input.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "traversable/depth_disparity_fusion.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr std::uint8_t code(DepthSource s) { return static_cast<std::uint8_t>(s); }

TEST(DepthDisparityFusion, SourceCodesAreTheDocumentedValues) {
  EXPECT_EQ(code(DepthSource::None), 0);
  EXPECT_EQ(code(DepthSource::Sensor), 1);
  EXPECT_EQ(code(DepthSource::Stereo), 2);
  EXPECT_EQ(code(DepthSource::Filled), 3);
}

TEST(DepthDisparityFusion, ValidSensorDepthOverridesStereo) {
  // 4 columns x 3 rows covering every combination.
  // row 0: sensor valid everywhere, stereo valid in cols 0,1 -> sensor wins everywhere.
  // row 1: sensor invalid (0, NaN, too near, too far), stereo valid -> stereo.
  // row 2: nothing measured; filled sensor at col 0, filled stereo at col 1, filled sensor over
  //        measured stereo at col 2, nothing at col 3.
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat sensor = (cv::Mat_<float>(3, 4) << 1.0f, 1.1f, 1.2f, 1.3f,  //
                    0.f, nan, 0.05f, 99.f,                            //
                    2.0f, 0.f, 2.5f, 0.f);
  cv::Mat stereo = (cv::Mat_<float>(3, 4) << 1.5f, 1.6f, 0.f, nan,  //
                    3.0f, 3.1f, 3.2f, 3.3f,                         //
                    0.f, 4.0f, 4.5f, -1.f);
  cv::Mat sensor_filled = (cv::Mat_<std::uint8_t>(3, 4) << 0, 0, 0, 0, 0, 0, 0, 0, 255, 0, 255, 0);
  cv::Mat stereo_filled = (cv::Mat_<std::uint8_t>(3, 4) << 0, 0, 0, 0, 0, 0, 0, 0, 0, 255, 0, 0);
  // One thread, and two (Params::num_threads: row 0 in one band, rows 1-2 in the other).
  for (const int threads : {1, 2}) {
    SCOPED_TRACE(threads);
    DepthDisparityFusion::Params params;
    params.num_threads = threads;
    const DepthDisparityFusion fuse{params};
    DepthDisparityFusion::Result out;
    fuse({sensor, stereo, sensor_filled, stereo_filled}, out);

    const float want_d[3][4] = {
        {1.0f, 1.1f, 1.2f, 1.3f}, {3.0f, 3.1f, 3.2f, 3.3f}, {2.0f, 4.0f, 4.5f, 0.f}};
    const std::uint8_t want_s[3][4] = {{1, 1, 1, 1}, {2, 2, 2, 2}, {3, 3, 2, 0}};
    for (int v = 0; v < 3; ++v)
      for (int u = 0; u < 4; ++u) {
        EXPECT_FLOAT_EQ(out.depth.at<float>(v, u), want_d[v][u]) << v << "," << u;
        EXPECT_EQ(out.source.at<std::uint8_t>(v, u), want_s[v][u]) << v << "," << u;
      }
    EXPECT_EQ(out.sensor_px, 4);
    EXPECT_EQ(out.stereo_px, 5);
    EXPECT_EQ(out.filled_px, 2);
    EXPECT_EQ(out.valid_px, 11);
  }
}

TEST(DepthDisparityFusion, OneInputAlone) {
  cv::Mat a(2, 2, CV_32FC1, cv::Scalar(2.f));
  a.at<float>(1, 1) = 0.f;
  const DepthDisparityFusion fuse{DepthDisparityFusion::Params{}};
  DepthDisparityFusion::Result out;
  const cv::Mat none;
  fuse({a, none, none, none}, out);
  EXPECT_EQ(out.sensor_px, 3);
  EXPECT_EQ(out.source.at<std::uint8_t>(1, 1), 0);
  fuse({none, a, none, none}, out);
  EXPECT_EQ(out.stereo_px, 3);
  EXPECT_EQ(out.sensor_px, 0);
  EXPECT_EQ(out.source.at<std::uint8_t>(0, 0), 2);
}

TEST(DepthDisparityFusion, RejectsBadParamsAndInput) {
  DepthDisparityFusion::Params p;
  p.max_depth_m = 0.05f;
  EXPECT_THROW(DepthDisparityFusion{p}, ConfigError);
  p = DepthDisparityFusion::Params{};
  p.num_threads = 3;
  EXPECT_EQ(p.validate(), std::vector<std::string>{
                              "DepthDisparityFusion::Params::num_threads = 3: must be 1 or 2"});
  const DepthDisparityFusion fuse{DepthDisparityFusion::Params{}};
  DepthDisparityFusion::Result out;
  const cv::Mat none;
  EXPECT_THROW(fuse({none, none, none, none}, out), InputError);
  cv::Mat a(2, 2, CV_32FC1, cv::Scalar(1.f)), b(3, 2, CV_32FC1, cv::Scalar(1.f));
  EXPECT_THROW(fuse({a, b, none, none}, out), InputError);
  cv::Mat m(2, 2, CV_32FC1, cv::Scalar(1.f));
  EXPECT_THROW(fuse({a, a, m, none}, out), InputError);  // mask of the wrong type
}

}  // namespace
}  // namespace trav
