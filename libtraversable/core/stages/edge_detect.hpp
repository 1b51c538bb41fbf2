#pragma once
// Private image preparation of the SeededRegionGrower: Gaussian blur (+ grey) and Canny edges,
// written by hand to be allocation-free and row-band parallel, and bit-identical to the OpenCV 4.6
// calls they replace (tests/edge_detect_test.cpp compares them on real and simulated frames).
//
// Why not OpenCV: per call, cv::GaussianBlur builds a filter engine and cv::Canny its map, stacks
// and Sobel buffers (~190 heap allocations per frame together, tests/allocation_test.cpp), and
// neither can be split over our own row bands to share one parallel region with the rest of the
// stage. Measured on the TUM office frame (docs/performance.md): both together are faster than the
// OpenCV calls on one thread, see the stage doc.
//
// Every function works on a band of rows [r0, r1) so that the caller can run two bands as the two
// tasks of one cv::parallel_for_; bands read rows outside themselves (filter support) but write
// only their own rows.
#include <cstdint>
#include <utility>

#include <opencv2/core.hpp>

namespace trav::detail {

/// True for the kernel sizes blur_bgr_rows reproduces exactly (OpenCV's fixed sigma = 0 kernels).
inline bool blur_is_exact(int ksize) {
  return ksize == 1 || ksize == 3 || ksize == 5 || ksize == 7;
}

/// Rows [r0, r1) of cv::GaussianBlur(src, dst, {k, k}, 0) (BORDER_REFLECT_101) and of
/// cv::cvtColor(dst, gray, COLOR_BGR2GRAY), for ksize in {1, 3, 5, 7}. src is CV_8UC3; dst
/// (CV_8UC3) and gray (CV_8UC1) must already have src's size. `scratch` is this band's row buffer
/// (resized on first use, then reused). OpenCV's 8-bit Gaussian is bit-exact fixed point: with the
/// sigma = 0 kernels (binomial [1 2 1]/4, [1 4 6 4 1]/16, [2 7 14 18 14 7 2]/64) every product is
/// exact and the one rounding is (sum + half) >> shift, so integer sums reproduce it exactly.
void blur_bgr_rows(const cv::Mat& src, int ksize, int r0, int r1, cv::Mat& scratch, cv::Mat& dst,
                   cv::Mat& gray);

/// Rows [r0, r1) of cv::cvtColor(bgr, gray, COLOR_BGR2GRAY) (gray sized by the caller).
void grey_rows(const cv::Mat& bgr, int r0, int r1, cv::Mat& gray);

/// Canny's map: 1 px border, (rows + 2) x (cols + 2) CV_8UC1, values 0 = weak candidate, 1 = not an
/// edge, 2 = edge. Sizes `map` and writes its border (call once per frame before the bands).
void canny_prepare_map(cv::Size image, cv::Mat& map);

/// Rows [r0, r1) of cv::Canny(gray, ..., low, high, 3, false): 3x3 Sobel (BORDER_REPLICATE), L1
/// magnitude |dx| + |dy|, non-maximum suppression along the gradient direction quantised to 4
/// (tan 22.5 deg in 15-bit fixed point, as OpenCV), weak (> low) / strong (> high) classification
/// into `map`. The offsets (in `map`) of the strong pixels are written from `strong` on; returns
/// their count (at most (r1 - r0) * cols). `scratch` is this band's row buffer.
int canny_nms_rows(const cv::Mat& gray, int low, int high, int r0, int r1, cv::Mat& scratch,
                   cv::Mat& map, std::int32_t* strong);

/// Hysteresis: every weak pixel 8-connected to a strong one becomes strong. `stack` holds the
/// `n` strong offsets on entry and has room for the map's (rows - 2) * (cols - 2) pixels (each
/// enters at most once).
void canny_hysteresis(cv::Mat& map, std::int32_t* stack, int n);

/// Hysteresis restricted to one band of rows [r0, r1) (the rows of its canny_nms_rows call), so
/// that bands can run it in parallel: from the `n` strong offsets in `stack`, every weak pixel of
/// the band 8-connected to a strong one *within the band* becomes strong. Pixels of the rows just
/// outside the band (another band's; the map border is never weak) are not read: their offsets are
/// written to `cross` (room for 6 * cols) and their count returned. `stack` has room for the band's
/// pixels. After all bands (and their canny_edges_rows), canny_hysteresis_cross completes the
/// result.
int canny_hysteresis_band(cv::Mat& map, int r0, int r1, std::int32_t* stack, int n,
                          std::int32_t* cross);

/// Completes banded hysteresis: each of the `n_cross` offsets still weak becomes strong, and so
/// does every weak pixel 8-connected to one, anywhere in the map; each is also set (255) in
/// `edges`. The result equals canny_hysteresis on all strong pixels (the strong set is the weak
/// pixels connected to a strong one, whatever the order of the visits). `stack` has room for the
/// map's pixels.
void canny_hysteresis_cross(cv::Mat& map, const std::int32_t* cross, int n_cross,
                            std::int32_t* stack, cv::Mat& edges);

/// Rows [r0, r1) of the final edge image (255 = edge) from the map.
void canny_edges_rows(const cv::Mat& map, int r0, int r1, cv::Mat& edges);

/// Thresholds as cv::Canny applies them to the L1 magnitude (it floors them, swaps if low > high).
inline void canny_thresholds(double low, double high, int& low_i, int& high_i) {
  if (low > high) std::swap(low, high);
  low_i = cvFloor(low);
  high_i = cvFloor(high);
}

}  // namespace trav::detail
