#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "calib_text.hpp"
#include "traversable/errors.hpp"
#include "traversable/rig_calibration.hpp"

namespace trav::calibration {

namespace {

using detail::kv;

double angle_at(const cv::Point2d& a, const cv::Point2d& b, const cv::Point2d& c) {
  const cv::Point2d ab = a - b, cb = c - b;
  const double n = std::hypot(ab.x, ab.y) * std::hypot(cb.x, cb.y);
  if (!(n > 0.0)) return CV_PI / 2.0;
  return std::acos(std::clamp(ab.dot(cb) / n, -1.0, 1.0));
}

// Mean grey level in a small window around p (bilinear, clipped to the image).
double grey_at(const cv::Mat& grey, cv::Point2f p) {
  cv::Mat patch;
  cv::getRectSubPix(grey, cv::Size(3, 3), p, patch, CV_32F);
  return cv::mean(patch)[0];
}

// Makes corner 0 the one next to a dark square. The two detectors (and two cameras) may report
// a board rotated by 180 degrees; with cols + rows odd the first and the last square differ in
// colour, which fixes the order. Returns false when the board is symmetric (cannot be fixed).
bool canonicalise(const cv::Mat& grey, cv::Size n, std::vector<cv::Point2f>& c) {
  const int cols = n.width;
  const auto centre = [&](int i0) {
    return (c[i0] + c[i0 + 1] + c[i0 + cols] + c[i0 + cols + 1]) * 0.25f;
  };
  const int last = static_cast<int>(c.size()) - cols - 2;  // top-left corner of the last square
  const double first_grey = grey_at(grey, centre(0));
  const double last_grey = grey_at(grey, centre(last));
  if (first_grey > last_grey) std::reverse(c.begin(), c.end());
  return (n.width + n.height) % 2 == 1;
}

// cornerSubPix on SB's corners. On rendered boards with known corners (rig_calibration_synthetic
// test) SB alone is off by 0.06-0.17 px per corner with a per-view bias, the gradient refinement
// by 0.05-0.08 px. The window is kept inside one square (40 % of the shortest neighbour distance)
// so that it cannot jump to the next corner, which is what moves OpenCV's own sample's corner 8
// of left02.jpg by 7.6 px; a corner that still moves by more than 0.5 px keeps SB's position.
void refine(const cv::Mat& grey, cv::Size n, int max_half, std::vector<cv::Point2f>& c) {
  float shortest = 1e9f;
  for (int r = 0; r < n.height; ++r) {
    for (int k = 0; k < n.width; ++k) {
      const std::size_t i = static_cast<std::size_t>(r * n.width + k);
      if (k + 1 < n.width)
        shortest = std::min(shortest, static_cast<float>(cv::norm(c[i + 1] - c[i])));
      if (r + 1 < n.height)
        shortest =
            std::min(shortest,
                     static_cast<float>(cv::norm(c[i + static_cast<std::size_t>(n.width)] - c[i])));
    }
  }
  const int half = std::clamp(static_cast<int>(0.4f * shortest), 2, max_half);
  std::vector<cv::Point2f> r = c;
  cv::cornerSubPix(grey, r, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (cv::norm(r[i] - c[i]) <= 0.5) c[i] = r[i];
  }
}

}  // namespace

std::vector<std::string> Board::validate() const {
  std::vector<std::string> p;
  if (inner_corners.width < 3 || inner_corners.height < 3) {
    p.push_back(kv("Board::inner_corners", std::to_string(inner_corners.width) + "x" +
                                               std::to_string(inner_corners.height)) +
                ": needs at least 3x3 inner corners");
  }
  if (!(square_m > 0.0 && square_m <= 1.0)) {
    p.push_back(kv("Board::square_m", square_m) + ": must be in (0, 1] m");
  }
  return p;
}

std::vector<cv::Point3f> Board::object_points() const {
  std::vector<cv::Point3f> pts;
  pts.reserve(static_cast<std::size_t>(inner_corners.area()));
  for (int r = 0; r < inner_corners.height; ++r) {
    for (int c = 0; c < inner_corners.width; ++c) {
      pts.emplace_back(static_cast<float>(c * square_m), static_cast<float>(r * square_m), 0.f);
    }
  }
  return pts;
}

cv::Size Board::parse_size(const std::string& text) {
  const auto x = text.find_first_of("xX");
  int cols = 0, rows = 0;
  bool ok = x != std::string::npos && x > 0 && x + 1 < text.size();
  if (ok) {
    try {
      std::size_t used = 0;
      cols = std::stoi(text.substr(0, x), &used);
      ok = used == x;
      rows = std::stoi(text.substr(x + 1), &used);
      ok = ok && used == text.size() - x - 1;
    } catch (const std::exception&) {
      ok = false;
    }
  }
  if (!ok || cols < 3 || rows < 3) {
    throw ConfigError("board \"" + text +
                      "\": expected COLSxROWS of inner corners, each >= 3 (e.g. 9x6)");
  }
  return {cols, rows};
}

ViewParams view_params(const std::vector<cv::Point2f>& corners, cv::Size n, cv::Size image) {
  ViewParams p;
  if (corners.size() != static_cast<std::size_t>(n.area()) || image.area() <= 0) return p;
  const cv::Point2d ul = corners[0], ur = corners[static_cast<std::size_t>(n.width - 1)],
                    dr = corners.back(),
                    dl = corners[corners.size() - static_cast<std::size_t>(n.width)];
  // Quadrilateral area from its diagonals: |d1 x d2| / 2.
  const cv::Point2d d1 = dr - ul, d2 = dl - ur;
  const double area = std::abs(d1.x * d2.y - d1.y * d2.x) / 2.0;
  const double border = std::sqrt(area);
  double mx = 0.0, my = 0.0;
  for (const cv::Point2f& c : corners) {
    mx += c.x;
    my += c.y;
  }
  mx /= static_cast<double>(corners.size());
  my /= static_cast<double>(corners.size());
  const double W = image.width, H = image.height;
  p.x = W > border ? std::clamp((mx - border / 2.0) / (W - border), 0.0, 1.0) : 0.5;
  p.y = H > border ? std::clamp((my - border / 2.0) / (H - border), 0.0, 1.0) : 0.5;
  p.size = std::sqrt(area / (W * H));
  p.skew = std::min(1.0, 2.0 * std::abs(CV_PI / 2.0 - angle_at(ul, ur, dr)));
  return p;
}

std::vector<std::string> CornerDetector::Params::validate() const {
  std::vector<std::string> p = board.validate();
  for (std::string& s : p) s = "CornerDetector::Params::board: " + s;
  if (!use_sb && !classic_fallback) {
    p.push_back("CornerDetector::Params: use_sb and classic_fallback are both false: no detector");
  }
  if (subpix_half_window_px < 2 || subpix_half_window_px > 15) {
    p.push_back(kv("CornerDetector::Params::subpix_half_window_px", subpix_half_window_px) +
                ": must be in [2, 15]");
  }
  if (!(max_edge_width_px > 1.0)) {
    p.push_back(kv("CornerDetector::Params::max_edge_width_px", max_edge_width_px) +
                ": must be > 1");
  }
  return p;
}

CornerDetector::CornerDetector(Params params) : params_(std::move(params)) {
  throw_if_problems("CornerDetector", params_.validate());
}

ViewDetection CornerDetector::operator()(const cv::Mat& image, const std::string& view) const {
  const std::string name = view.empty() ? std::string("image") : "view " + view;
  if (image.empty()) throw InputError(name + ": empty image");
  if (image.type() != CV_8UC1 && image.type() != CV_8UC3) {
    throw InputError(name + ": image type " + std::to_string(image.type()) +
                     " (expected 8-bit grey or BGR)");
  }
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = image;
  }
  ViewDetection d;
  d.view = view;
  d.image_size = grey.size();
  const cv::Size n = params_.board.inner_corners;
  std::vector<cv::Point2f> corners;
  if (params_.use_sb) {
    // SB localises corners from a fitted edge model (Duda & Frese 2018): sub-pixel by itself.
    // CALIB_CB_EXHAUSTIVE is left out: on OpenCV's views it found fewer boards and cost 20 % more.
    const int flags =
        cv::CALIB_CB_NORMALIZE_IMAGE | (params_.sb_accuracy ? cv::CALIB_CB_ACCURACY : 0);
    if (cv::findChessboardCornersSB(grey, n, corners, flags) &&
        corners.size() == static_cast<std::size_t>(n.area())) {
      d.method = "sb";
      if (params_.sb_subpix) refine(grey, n, params_.subpix_half_window_px, corners);
    }
  }
  if (d.method.empty() && params_.classic_fallback) {
    corners.clear();
    // Adaptive threshold without CALIB_CB_NORMALIZE_IMAGE: together they cost 4-5 s of CPU on a
    // 640x480 view with part of a board in it before failing (rendered views; FAST_CHECK does not
    // stop it, the partial board passes the check), adaptive alone ~0.2 s; both find every board
    // of OpenCV's sample set.
    const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_FAST_CHECK;
    if (cv::findChessboardCorners(grey, n, corners, flags) &&
        corners.size() == static_cast<std::size_t>(n.area())) {
      const int w = params_.subpix_half_window_px;
      cv::cornerSubPix(
          grey, corners, cv::Size(w, w), cv::Size(-1, -1),
          cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 40, 0.001));
      d.method = "classic";
    }
  }
  if (d.method.empty()) {
    std::ostringstream os;
    os << "no " << n.width << "x" << n.height << " chessboard found (whole board in view? --board "
       << "counts inner corners)";
    d.reason = os.str();
    return d;
  }
  if (!canonicalise(grey, n, corners)) {
    d.reason = "board with cols + rows even: its orientation is ambiguous";
  }
  d.found = true;
  d.corners = std::move(corners);
  const cv::Scalar sharp = cv::estimateChessboardSharpness(grey, n, d.corners);
  d.edge_width_px = sharp[0];
  d.blurred = !(d.edge_width_px <= params_.max_edge_width_px);
  if (d.blurred) {
    std::ostringstream os;
    os << "blurred: edge width " << d.edge_width_px << " px > " << params_.max_edge_width_px
       << " px";
    d.reason = os.str();
  }
  d.params = view_params(d.corners, n, d.image_size);
  return d;
}

std::vector<std::string> Coverage::Params::validate() const {
  std::vector<std::string> p;
  if (!(min_distance >= 0.0))
    p.push_back(kv("Coverage::Params::min_distance", min_distance) + ": must be >= 0");
  if (enough_views < 1)
    p.push_back(kv("Coverage::Params::enough_views", enough_views) + ": must be >= 1");
  return p;
}

Coverage::Coverage(Params params) : params_(params) {
  throw_if_problems("Coverage", params_.validate());
}

bool Coverage::offer(const ViewParams& p) {
  for (const ViewParams& k : kept_) {
    const double d = std::abs(p.x - k.x) + std::abs(p.y - k.y) + std::abs(p.size - k.size) +
                     std::abs(p.skew - k.skew);
    if (d <= params_.min_distance) return false;
  }
  kept_.push_back(p);
  return true;
}

std::array<double, 4> Coverage::progress() const {
  std::array<double, 4> out{};
  if (kept_.empty()) return out;
  std::array<double, 4> lo{1e9, 1e9, 0.0, 0.0}, hi{-1e9, -1e9, -1e9, -1e9};
  for (const ViewParams& k : kept_) {
    const std::array<double, 4> v{k.x, k.y, k.size, k.skew};
    for (int i = 0; i < 4; ++i) {
      if (i < 2) lo[i] = std::min(lo[i], v[i]);
      hi[i] = std::max(hi[i], v[i]);
    }
  }
  // Small boards and low skew earn nothing: size and skew are measured from 0.
  const std::array<double, 4> range{0.7, 0.7, 0.4, 0.5};
  for (int i = 0; i < 4; ++i) out[i] = std::clamp((hi[i] - lo[i]) / range[i], 0.0, 1.0);
  return out;
}

bool Coverage::good_enough() const {
  if (static_cast<int>(kept_.size()) >= params_.enough_views) return true;
  for (double p : progress()) {
    if (p < 1.0) return false;
  }
  return !kept_.empty();
}

}  // namespace trav::calibration
