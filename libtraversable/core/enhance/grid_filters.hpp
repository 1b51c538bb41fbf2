// Small-image filters of the GuidedDensifier's subsampled grid, allocation-free after the first
// call of a size.
//
// Hand-written rather than cv::resize(INTER_AREA), cv::boxFilter, cv::erode and cv::dilate: OpenCV
// 4.6 builds a FilterEngine and its row buffers on every call of those (41 heap allocations per
// frame in stereo and dual mode, traced in tests/allocation_test.cpp), and the per-frame path must
// allocate nothing. Each gives OpenCV's result for the cases the densifier uses: the same values
// for the area mean at its factor 4, the minimum and the maximum, the box mean within float
// rounding (tests/grid_filters_test.cpp). On the 160x120 grid of a 640x480 frame plain separable
// loops cost no more than OpenCV's (bench/depth_enhancer_bench).
#pragma once

#include <opencv2/core.hpp>

namespace trav::detail {

/// cv::resize(src, dst, src.size() / s, 0, 0, INTER_AREA) for src of exactly (dst.cols * s) x
/// (dst.rows * s) pixels: each output pixel the mean of its s x s block (float: each block row's
/// taps weighted 1/s, then the rows, OpenCV's values at s = 4). src CV_8UC(n) (rounded to nearest)
/// or CV_32FC(n); `dst` is created as src.size() / s of the same type; `acc_row` is scratch.
void area_mean(const cv::Mat& src, int s, cv::Mat& acc_row, cv::Mat& dst);

/// cv::boxFilter(src, dst, -1, {2r+1, 2r+1}, {-1, -1}, true, BORDER_REFLECT) for CV_32FC(n):
/// running sums in double. `rows` (CV_64FC(n) of src's size) and `acc_row` are scratch. With
/// num_threads 2 each pass runs as two tasks (bands of rows, then halves of the columns' sums):
/// the same values as 1.
void box_mean_reflect(const cv::Mat& src, int r, cv::Mat& rows, cv::Mat& acc_row, cv::Mat& dst,
                      int num_threads = 1);

/// cv::erode / cv::dilate of CV_32FC1 with a (2r+1) x (2r+1) square of ones, BORDER_REPLICATE,
/// in place; `tmp` is scratch.
void min_filter_replicate(cv::Mat& img, int r, cv::Mat& tmp);
void max_filter_replicate(cv::Mat& img, int r, cv::Mat& tmp);

/// cv::dilate of CV_8UC1 with a (2r+1) x (2r+1) square, BORDER_CONSTANT 0, into `dst`; `tmp` is
/// scratch.
void max_filter_zero(const cv::Mat& src, int r, cv::Mat& tmp, cv::Mat& dst);

}  // namespace trav::detail
