// Board-plane refinement of chessboard corners (Datta, Kim & Kanade 2009, "Accurate camera
// calibration using iterative refinement of control points"). In the image a corner's
// neighbourhood is seen through the perspective of the board's tilt and the lens's distortion, so
// its edges are neither straight nor at right angles, and an image-space corner refiner
// (cornerSubPix, SB's edge model) is biased by both. With a first calibration the neighbourhood can
// be resampled as the board itself looks from the front (a fronto-parallel, undistorted patch:
// straight edges at right angles), the corner refined there, and the result mapped back through
// the same model. Steps per view:
//   1. the patch scale: px per square of the patch from the corners' spacing in the image, so the
//      patch neither throws detail away nor invents much (clamped to [16, 40]);
//   2. one cv::projectPoints call for every patch sample of every corner (board plane -> image);
//   3. per corner: cv::remap (cubic) of the image into the patch, cv::cornerSubPix at its centre
//      with a window inside one square, the refined board-plane point projected back to the image;
//      a corner whose patch leaves the image, or whose refined position lies more than max_move_px
//      from the model's prediction, keeps its position.
// Hand-written around OpenCV's pieces because OpenCV has no model-based corner refinement.
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "calib_text.hpp"
#include "traversable/errors.hpp"
#include "traversable/rig_calibration.hpp"

namespace trav::calibration {

namespace {

using detail::kv;

// Step 1: px per square of the patch, even, from the median distance of neighbouring corners.
int patch_scale(const std::vector<cv::Point2f>& c, cv::Size n) {
  std::vector<float> d;
  d.reserve(c.size() * 2);
  for (int r = 0; r < n.height; ++r) {
    for (int k = 0; k < n.width; ++k) {
      const std::size_t i = static_cast<std::size_t>(r * n.width + k);
      if (k + 1 < n.width) d.push_back(static_cast<float>(cv::norm(c[i + 1] - c[i])));
      if (r + 1 < n.height)
        d.push_back(static_cast<float>(cv::norm(c[i + static_cast<std::size_t>(n.width)] - c[i])));
    }
  }
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  const int s = 2 * static_cast<int>(std::lround(0.5 * d[d.size() / 2]));
  return std::clamp(s, 16, 40);
}

}  // namespace

std::vector<std::string> BoardPlaneRefiner::Params::validate() const {
  std::vector<std::string> p = board.validate();
  for (std::string& s : p) s = "BoardPlaneRefiner::Params::board: " + s;
  if (!(max_move_px > 0.0 && max_move_px <= 5.0))
    p.push_back(kv("BoardPlaneRefiner::Params::max_move_px", max_move_px) + ": must be in (0, 5]");
  if (!(window_fraction > 0.1 && window_fraction <= 0.45)) {
    p.push_back(kv("BoardPlaneRefiner::Params::window_fraction", window_fraction) +
                ": must be in (0.1, 0.45] of a square");
  }
  return p;
}

BoardPlaneRefiner::BoardPlaneRefiner(Params params) : params_(std::move(params)) {
  throw_if_problems("BoardPlaneRefiner", params_.validate());
}

int BoardPlaneRefiner::operator()(const cv::Mat& image, const CameraIntrinsics& K,
                                  const cv::Vec3d& rvec, const cv::Vec3d& tvec,
                                  std::vector<cv::Point2f>& corners) const {
  if (image.empty() || (image.type() != CV_8UC1 && image.type() != CV_8UC3)) {
    throw InputError("BoardPlaneRefiner: the image must be CV_8UC1 or CV_8UC3 (BGR)");
  }
  const std::vector<cv::Point3f> board = params_.board.object_points();
  if (corners.size() != board.size()) {
    throw InputError("BoardPlaneRefiner: " + std::to_string(corners.size()) + " corners for a " +
                     std::to_string(params_.board.inner_corners.width) + "x" +
                     std::to_string(params_.board.inner_corners.height) + " board");
  }
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = image;
  }
  cv::Mat grey_f;
  grey.convertTo(grey_f, CV_32F);  // cubic interpolation into 8 bits would quantise the patch

  // Step 2: every patch sample of every corner, projected at once.
  const int s = patch_scale(corners, params_.board.inner_corners);
  const int side = s + 1, centre = s / 2;
  const double sq = params_.board.square_m;
  std::vector<cv::Point3f> samples;
  samples.reserve(board.size() * static_cast<std::size_t>(side * side));
  for (const cv::Point3f& b : board) {
    for (int y = 0; y < side; ++y) {
      for (int x = 0; x < side; ++x) {
        samples.emplace_back(static_cast<float>(b.x + (x - centre) * sq / s),
                             static_cast<float>(b.y + (y - centre) * sq / s), 0.f);
      }
    }
  }
  const cv::Mat Km(K.K());
  const cv::Mat D =
      (cv::Mat_<double>(1, 5) << K.dist[0], K.dist[1], K.dist[2], K.dist[3], K.dist[4]);
  std::vector<cv::Point2f> proj;
  cv::projectPoints(samples, rvec, tvec, Km, D, proj);

  // Step 3: per corner, resample, refine, map back.
  // cornerSubPix needs the patch to hold its window plus a 2 px border: with a window of 0.45 of a
  // square on the smallest patch (16 px) it would throw.
  const int half =
      std::min((side - 5) / 2, std::max(2, static_cast<int>(params_.window_fraction * s)));
  cv::Mat mapx(side, side, CV_32FC1), mapy(side, side, CV_32FC1), patch;
  std::vector<cv::Point2f> at(1), back;
  std::vector<cv::Point3f> refined(1);
  const cv::TermCriteria stop(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 1e-4);
  int moved = 0;
  for (std::size_t k = 0; k < board.size(); ++k) {
    const cv::Point2f* p = &proj[k * static_cast<std::size_t>(side * side)];
    bool inside = true;
    for (int y = 0; y < side && inside; ++y) {
      float* mx = mapx.ptr<float>(y);
      float* my = mapy.ptr<float>(y);
      for (int x = 0; x < side; ++x) {
        const cv::Point2f q = p[y * side + x];
        if (!(q.x >= 1.f && q.y >= 1.f && q.x <= grey.cols - 2.f && q.y <= grey.rows - 2.f)) {
          inside = false;
          break;
        }
        mx[x] = q.x;
        my[x] = q.y;
      }
    }
    if (!inside) continue;
    cv::remap(grey_f, patch, mapx, mapy, cv::INTER_CUBIC, cv::BORDER_REPLICATE);
    at[0] = cv::Point2f(static_cast<float>(centre), static_cast<float>(centre));
    cv::cornerSubPix(patch, at, cv::Size(half, half), cv::Size(-1, -1), stop);
    if (!(std::abs(at[0].x - centre) < 0.5f * s && std::abs(at[0].y - centre) < 0.5f * s)) continue;
    refined[0] = cv::Point3f(static_cast<float>(board[k].x + (at[0].x - centre) * sq / s),
                             static_cast<float>(board[k].y + (at[0].y - centre) * sq / s), 0.f);
    cv::projectPoints(refined, rvec, tvec, Km, D, back);
    // Against the model's prediction (the patch centre), not the detection: a corner the detector
    // put a pixel or two off (it happens on strongly tilted or distorted views) is corrected.
    if (cv::norm(back[0] - p[centre * side + centre]) <= params_.max_move_px) {
      corners[k] = back[0];
      ++moved;
    }
  }
  return moved;
}

}  // namespace trav::calibration
