// enhance/grid_filters.hpp: each allocation-free filter of the GuidedDensifier's grid gives
// OpenCV's result on random images of the densifier's sizes and smaller ones (bit-identical for the
// area mean at the densifier's factor 4, the minimum and the maximum; within float rounding for the
// box mean and other factors), and reuses its buffers.

#include "enhance/grid_filters.hpp"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace {

using namespace trav::detail;

cv::Mat random_mat(int rows, int cols, int type, std::uint64_t seed, double lo, double hi) {
  cv::Mat m(rows, cols, type);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, lo, hi);
  return m;
}

double max_abs_diff(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat d;
  cv::absdiff(a.reshape(1), b.reshape(1), d);
  double mx = 0.0;
  cv::minMaxLoc(d, nullptr, &mx);
  return mx;
}

TEST(GridFilters, AreaMeanIsOpenCvsInterArea) {
  std::uint64_t seed = 1;
  for (const int s : {2, 3, 4, 8}) {
    for (const int type : {CV_8UC3, CV_8UC1, CV_32FC2, CV_32FC1}) {
      const cv::Mat src = CV_MAT_DEPTH(type) == CV_8U
                              ? random_mat(120 * s / 4 * 4, 160 * s / 4 * 4, type, seed++, 0, 256)
                              : random_mat(24 * s, 32 * s, type, seed++, 0.0, 3.0);
      cv::Mat ours, acc, theirs;
      area_mean(src, s, acc, ours);
      cv::resize(src, theirs, cv::Size(src.cols / s, src.rows / s), 0, 0, cv::INTER_AREA);
      ASSERT_EQ(ours.size(), theirs.size());
      // The densifier's factor (4) gives OpenCV's values exactly; other factors differ by float
      // rounding (OpenCV sums them in another order; at s = 2 it rounds 8-bit halves up).
      const double tol = s == 4 ? 0.0 : CV_MAT_DEPTH(type) == CV_8U ? 1.0 : 1e-6;
      EXPECT_LE(max_abs_diff(ours, theirs), tol) << "s " << s << " type " << type;
    }
  }
}

TEST(GridFilters, BoxMeanIsOpenCvsBoxFilterWithinFloatRounding) {
  std::uint64_t seed = 11;
  for (const int r : {1, 2, 4, 9}) {
    for (const int cn : {1, 8, 17}) {
      for (const cv::Size size : {cv::Size(160, 120), cv::Size(7, 5), cv::Size(3, 40)}) {
        const cv::Mat src = random_mat(size.height, size.width, CV_32FC(cn), seed++, -2.0, 5.0);
        cv::Mat ours, rows, acc, theirs;
        box_mean_reflect(src, r, rows, acc, ours);
        cv::boxFilter(src, theirs, -1, cv::Size(2 * r + 1, 2 * r + 1), cv::Point(-1, -1), true,
                      cv::BORDER_REFLECT);
        // Sums of up to 19 x 19 values in [-2, 5]: float rounding of the result ~5e-7.
        EXPECT_LT(max_abs_diff(ours, theirs), 2e-6)
            << "r " << r << " channels " << cn << " " << size.width << "x" << size.height;
        // Two tasks (bands of rows, halves of the columns' sums): the same values exactly.
        cv::Mat two;
        box_mean_reflect(src, r, rows, acc, two, 2);
        EXPECT_EQ(max_abs_diff(ours, two), 0.0)
            << "r " << r << " channels " << cn << " " << size.width << "x" << size.height;
      }
    }
  }
}

TEST(GridFilters, MinMaxAreOpenCvsErodeAndDilate) {
  std::uint64_t seed = 21;
  for (const int r : {1, 3, 8}) {
    for (const cv::Size size : {cv::Size(160, 120), cv::Size(5, 9), cv::Size(40, 2)}) {
      const cv::Mat src = random_mat(size.height, size.width, CV_32FC1, seed++, 0.0, 10.0);
      const cv::Mat k = cv::Mat::ones(2 * r + 1, 2 * r + 1, CV_8UC1);
      cv::Mat lo = src.clone(), hi = src.clone(), tmp, lo_cv, hi_cv;
      min_filter_replicate(lo, r, tmp);
      max_filter_replicate(hi, r, tmp);
      cv::erode(src, lo_cv, k, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
      cv::dilate(src, hi_cv, k, cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
      EXPECT_EQ(max_abs_diff(lo, lo_cv), 0.0)
          << "r " << r << " " << size.width << "x" << size.height;
      EXPECT_EQ(max_abs_diff(hi, hi_cv), 0.0)
          << "r " << r << " " << size.width << "x" << size.height;

      // The reach: sparse 255 cells on 0, zero outside the image.
      cv::Mat any = random_mat(size.height, size.width, CV_8UC1, seed++, 0, 256);
      cv::threshold(any, any, 240, 255, cv::THRESH_BINARY);
      cv::Mat reach, reach_cv, tmp8;
      max_filter_zero(any, r, tmp8, reach);
      cv::dilate(any, reach_cv, k, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
      EXPECT_EQ(max_abs_diff(reach, reach_cv), 0.0) << "r " << r;
    }
  }
}

TEST(GridFilters, ReuseTheirBuffers) {
  const cv::Mat src = random_mat(120, 160, CV_32FC(17), 5, 0.0, 1.0);
  cv::Mat out, rows, acc;
  box_mean_reflect(src, 4, rows, acc, out);
  const uchar *o = out.data, *r = rows.data, *a = acc.data;
  box_mean_reflect(src, 4, rows, acc, out);
  EXPECT_EQ(out.data, o);
  EXPECT_EQ(rows.data, r);
  EXPECT_EQ(acc.data, a);
}

}  // namespace
