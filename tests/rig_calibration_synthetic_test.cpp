// trav::calibration against a known truth: chessboard views rendered here (each pixel the exact
// area average of the board seen through the true lens model, then the lens's point spread, noise
// and 8-bit quantisation) for a left/right/IR rig with known intrinsics, distortion and extrinsics.
// Projections are compared, not coefficients (k1..k3 trade off against each other).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>
#include <vector>

#include "sanitizer_build.hpp"
#include "traversable/errors.hpp"
#include "traversable/rig_calibration.hpp"

namespace tc = trav::calibration;

namespace {

const cv::Size kImage(640, 480);
// The lens's point spread, a Gaussian of this sigma (px) on top of the pixel's own box: a sharp
// edge's 10-90 % width is then ~1.7 px; with 0.7 px a board tilted 50 deg already measures above
// CornerDetector's 3 px blur limit (its edge width is taken across the foreshortened squares).
constexpr double kPsfSigma = 0.6;

struct TrueCamera {
  std::string role;
  cv::Matx33d K;
  cv::Vec<double, 5> D;
  cv::Matx33d R_cam_left;  // p_cam = R p_left + t
  cv::Vec3d t_cam_left;
  // CV_64FC2, (height + 1) x (width + 1): undistorted normalised (x, y) of every pixel corner;
  // pixel (i, j) covers [i - 0.5, i + 0.5] x [j - 0.5, j + 0.5] (OpenCV's convention: integer
  // coordinates at pixel centres), so its corners are entries (i, j) .. (i + 1, j + 1).
  cv::Mat rays;
};

cv::Matx33d rot(double rx_deg, double ry_deg, double rz_deg) {
  const double d = CV_PI / 180.0;
  cv::Matx33d R;
  cv::Rodrigues(cv::Vec3d(rx_deg * d, ry_deg * d, rz_deg * d), R);
  return R;
}

void build_rays(TrueCamera& c) {
  std::vector<cv::Point2d> px;
  px.reserve(static_cast<std::size_t>((kImage.width + 1) * (kImage.height + 1)));
  for (int j = 0; j <= kImage.height; ++j)
    for (int i = 0; i <= kImage.width; ++i) px.emplace_back(i - 0.5, j - 0.5);
  std::vector<cv::Point2d> und;
  cv::undistortPoints(px, und, c.K, c.D, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 40, 1e-12));
  c.rays = cv::Mat(kImage.height + 1, kImage.width + 1, CV_64FC2);
  std::memcpy(c.rays.data, und.data(), und.size() * sizeof(cv::Point2d));
}

struct Pose {
  cv::Matx33d R;  // board -> left camera
  cv::Vec3d t;    // m, board origin (corner 0) in the left camera
  bool blurred = false;
};

const tc::Board& board() {
  static const tc::Board b = [] {
    tc::Board x;
    x.inner_corners = {9, 6};
    x.square_m = 0.06;
    return x;
  }();
  return b;
}

// Bounding box in camera c's image (pixels) of the board's outline with its white margin, projected
// through the true lens and sampled along the edges.
cv::Rect2d outline_box(const TrueCamera& c, const Pose& pose) {
  const cv::Matx33d R = c.R_cam_left * pose.R;
  const cv::Vec3d t = c.R_cam_left * pose.t + c.t_cam_left;
  const double sq = board().square_m;
  const int cols = board().inner_corners.width, rows = board().inner_corners.height;
  std::vector<cv::Point3d> outline;
  for (int k = 0; k <= 20; ++k) {
    const double a = k / 20.0;
    const double x0 = -2.0 * sq, x1 = (cols + 1.0) * sq, y0 = -2.0 * sq, y1 = (rows + 1.0) * sq;
    outline.emplace_back(x0 + a * (x1 - x0), y0, 0.0);
    outline.emplace_back(x0 + a * (x1 - x0), y1, 0.0);
    outline.emplace_back(x0, y0 + a * (y1 - y0), 0.0);
    outline.emplace_back(x1, y0 + a * (y1 - y0), 0.0);
  }
  cv::Vec3d rv;
  cv::Rodrigues(R, rv);
  std::vector<cv::Point2d> proj;
  cv::projectPoints(outline, rv, t, c.K, c.D, proj);
  double u0 = 1e9, v0 = 1e9, u1 = -1e9, v1 = -1e9;
  for (const cv::Point2d& p : proj) {
    u0 = std::min(u0, p.x);
    v0 = std::min(v0, p.y);
    u1 = std::max(u1, p.x);
    v1 = std::max(v1, p.y);
  }
  return {u0, v0, u1 - u0, v1 - v0};
}

// Grey level of cell (ix, iy) of the board plane (square units, corner 0 at the origin): the
// (cols + 1) x (rows + 1) squares, one square of white margin around them, background beyond.
double cell_grey(int ix, int iy) {
  const int cols = board().inner_corners.width, rows = board().inner_corners.height;
  if (ix < -2 || ix > cols || iy < -2 || iy > rows) return 110.0;
  const bool black =
      ix >= -1 && ix <= cols - 1 && iy >= -1 && iy <= rows - 1 && ((ix + iy) & 1) == 0;
  return black ? 20.0 : 235.0;
}

// Polygon (at most 4 + 4 vertices: a convex quadrilateral clipped by 4 half-planes) clipped to
// the half-plane where coordinate `axis` is >= v (sign +1) or <= v (sign -1): Sutherland-Hodgman.
int clip(const cv::Point2d* in, int n, int axis, double v, double sign, cv::Point2d* out) {
  int m = 0;
  for (int k = 0; k < n; ++k) {
    const cv::Point2d& a = in[k];
    const cv::Point2d& b = in[(k + 1) % n];
    const double da = sign * ((axis == 0 ? a.x : a.y) - v);
    const double db = sign * ((axis == 0 ? b.x : b.y) - v);
    if (da >= 0) out[m++] = a;
    if ((da >= 0) != (db >= 0)) out[m++] = a + (b - a) * (da / (da - db));
  }
  return m;
}

// Renders the board seen by camera c, the board at `pose` in the left camera's frame, the way a
// sensor integrates it: each pixel's value is the exact area average of the board's pattern over
// the pixel's square (no supersampling, so no aliasing), then the lens's point spread (a Gaussian
// of kPsfSigma px, of 1.5 px for a blurred view), noise and 8-bit quantisation.
// Per pixel: its four corners are cast through the true lens onto the board plane; lines stay
// lines under the plane's projective map, so the pixel's footprint is the quadrilateral of those
// four points (the lens's curvature within one pixel, < 0.0005 px at the image corners with k1
// -0.28, is neglected), and a projective map H sends the footprint back onto the unit pixel. A
// footprint inside one cell takes that cell's grey; one crossing cells is clipped to each cell and
// the pieces' areas measured after H (in the image, where the pixel integrates). Only the board's
// bounding box (its projected outline with a margin) is cast; rows are split over OpenCV's worker
// threads.
cv::Mat render(const TrueCamera& c, const Pose& pose, cv::RNG& rng, double psf_sigma = kPsfSigma,
               double noise_sigma = 2.0) {
  const cv::Matx33d R = c.R_cam_left * pose.R;
  const cv::Vec3d t = c.R_cam_left * pose.t + c.t_cam_left;
  const cv::Vec3d n(R(0, 2), R(1, 2), R(2, 2));
  const double nt = n.dot(t);
  const double sq = board().square_m;
  const cv::Rect2d outline = outline_box(c, pose);
  const cv::Rect box =
      cv::Rect(
          cv::Point(static_cast<int>(outline.x - 3), static_cast<int>(outline.y - 3)),
          cv::Point(static_cast<int>(outline.br().x + 4), static_cast<int>(outline.br().y + 4))) &
      cv::Rect(0, 0, kImage.width, kImage.height);
  cv::Mat f(kImage, CV_64FC1, cv::Scalar(110.0));  // background
  const cv::Matx33d Rt = R.t();
  // Board-plane point (square units) of pixel corner (i, j); false if the ray misses the plane.
  const auto on_board = [&](int i, int j, cv::Point2d& q) {
    const cv::Vec2d r = c.rays.at<cv::Vec2d>(j, i);
    const cv::Vec3d d(r[0], r[1], 1.0);
    const double nd = n.dot(d);
    if (std::abs(nd) < 1e-12 || nt / nd <= 0.0) return false;
    const cv::Vec3d b = Rt * ((nt / nd) * d - t);
    q = cv::Point2d(b[0] / sq, b[1] / sq);
    return true;
  };
  cv::parallel_for_(cv::Range(box.y, box.y + box.height), [&](const cv::Range& range) {
    for (int j = range.start; j < range.end; ++j) {
      double* out = f.ptr<double>(j);
      for (int i = box.x; i < box.x + box.width; ++i) {
        // Footprint corners in the pixel's order (0,0), (1,0), (1,1), (0,1).
        cv::Point2d q[4];
        if (!on_board(i, j, q[0]) || !on_board(i + 1, j, q[1]) || !on_board(i + 1, j + 1, q[2]) ||
            !on_board(i, j + 1, q[3]))
          continue;
        double x0 = q[0].x, x1 = q[0].x, y0 = q[0].y, y1 = q[0].y;
        for (const cv::Point2d& p : q) {
          x0 = std::min(x0, p.x);
          x1 = std::max(x1, p.x);
          y0 = std::min(y0, p.y);
          y1 = std::max(y1, p.y);
        }
        const int cx0 = static_cast<int>(std::floor(x0)), cx1 = static_cast<int>(std::floor(x1));
        const int cy0 = static_cast<int>(std::floor(y0)), cy1 = static_cast<int>(std::floor(y1));
        if (cx0 == cx1 && cy0 == cy1) {
          out[i] = cell_grey(cx0, cy0);
          continue;
        }
        // H: unit pixel (u, v) -> board, the square-to-quadrilateral map (Heckbert 1989).
        const double sx = q[0].x - q[1].x + q[2].x - q[3].x, sy = q[0].y - q[1].y + q[2].y - q[3].y;
        const double dx1 = q[1].x - q[2].x, dx2 = q[3].x - q[2].x;
        const double dy1 = q[1].y - q[2].y, dy2 = q[3].y - q[2].y;
        const double den = dx1 * dy2 - dx2 * dy1;
        if (!(std::abs(den) > 1e-15)) {  // a footprint collapsed to a line: the plane edge-on
          out[i] = cell_grey(cx0, cy0);
          continue;
        }
        const double g = (sx * dy2 - dx2 * sy) / den, h = (dx1 * sy - sx * dy1) / den;
        const cv::Matx33d H(q[1].x - q[0].x + g * q[1].x, q[3].x - q[0].x + h * q[3].x, q[0].x,
                            q[1].y - q[0].y + g * q[1].y, q[3].y - q[0].y + h * q[3].y, q[0].y, g,
                            h, 1.0);
        const cv::Matx33d Hinv = H.inv();
        // Only the board's cells are clipped (a pixel near the plane's horizon covers thousands
        // of cells); the rest of the unit pixel is background.
        const int cols = board().inner_corners.width, rows = board().inner_corners.height;
        double area = 0.0, grey = 0.0;
        for (int cy = std::max(cy0, -2); cy <= std::min(cy1, rows); ++cy) {
          for (int cx = std::max(cx0, -2); cx <= std::min(cx1, cols); ++cx) {
            cv::Point2d a[12], b[12];
            int m = clip(q, 4, 0, cx, 1.0, a);
            m = clip(a, m, 0, cx + 1, -1.0, b);
            m = clip(b, m, 1, cy, 1.0, a);
            m = clip(a, m, 1, cy + 1, -1.0, b);
            if (m < 3) continue;
            double s = 0.0;
            cv::Point2d prev;
            for (int k = 0; k <= m; ++k) {
              const cv::Point2d& p = b[k % m];
              const cv::Vec3d w = Hinv * cv::Vec3d(p.x, p.y, 1.0);
              const cv::Point2d uv(w[0] / w[2], w[1] / w[2]);
              if (k > 0) s += prev.x * uv.y - uv.x * prev.y;
              prev = uv;
            }
            area += 0.5 * std::abs(s);
            grey += 0.5 * std::abs(s) * cell_grey(cx, cy);
          }
        }
        out[i] = grey + std::max(0.0, 1.0 - area) * cell_grey(-3, -3);
      }
    }
  });
  const double sigma = pose.blurred ? 1.5 : psf_sigma;
  if (sigma > 0.0) cv::GaussianBlur(f, f, cv::Size(0, 0), sigma);
  if (noise_sigma > 0.0) {
    cv::Mat noise(f.size(), CV_64F);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, noise_sigma);
    f += noise;
  }
  cv::Mat lo;
  f.convertTo(lo, CV_8U);
  return lo;
}

struct Rig {
  std::vector<TrueCamera> cams;
  std::vector<Pose> poses;
  std::map<std::string, std::vector<tc::ViewDetection>> views;
  tc::RigImages images;              // by role and view name, for the board-plane refinement
  std::vector<std::string> partial;  // views where the board leaves the left image
  double detect_s = 0.0, render_s = 0.0, rays_s = 0.0;
};

std::string view_name(int k) {
  char b[16];
  std::snprintf(b, sizeof b, "%02d", k);
  return b;
}

// The board (rotation R in the left camera, its centre at depth z in camera c) pushed into one
// corner (sx, sy = -1 or +1) of camera c's image, its white margin `margin` px from both edges:
// the distortion model is only known where corners were seen, and the targets hold over the whole
// FOV, image corners included.
Pose place_in_corner(const TrueCamera& c, const cv::Matx33d& R, double z, int sx, int sy,
                     double margin) {
  const double bw = (board().inner_corners.width - 1) * board().square_m;
  const double bh = (board().inner_corners.height - 1) * board().square_m;
  const cv::Matx33d Kinv = c.K.inv();
  double u = sx < 0 ? 150.0 : kImage.width - 150.0, v = sy < 0 ? 120.0 : kImage.height - 120.0;
  Pose p;
  p.R = R;
  for (int it = 0; it < 12; ++it) {
    const cv::Vec3d centre_c = z * (Kinv * cv::Vec3d(u, v, 1.0));
    const cv::Vec3d centre = c.R_cam_left.t() * (centre_c - c.t_cam_left);
    p.t = centre - R * cv::Vec3d(bw / 2, bh / 2, 0);
    const cv::Rect2d b = outline_box(c, p);
    u += sx < 0 ? margin - b.x : (kImage.width - 1 - margin) - b.br().x;
    v += sy < 0 ? margin - b.y : (kImage.height - 1 - margin) - b.br().y;
  }
  return p;
}

// The board (rotation R in the left camera) with its centre at pixel (u, v) of camera c at depth
// z, then shifted so that its white margin lies `margin` px inside the image (margin < 0: left
// where it is).
Pose place_at(const TrueCamera& c, const cv::Matx33d& R, double z, double u, double v,
              double margin) {
  const double bw = (board().inner_corners.width - 1) * board().square_m;
  const double bh = (board().inner_corners.height - 1) * board().square_m;
  const cv::Matx33d Kinv = c.K.inv();
  Pose p;
  p.R = R;
  for (int it = 0; it < 12; ++it) {
    const cv::Vec3d centre = c.R_cam_left.t() * (z * (Kinv * cv::Vec3d(u, v, 1.0)) - c.t_cam_left);
    p.t = centre - R * cv::Vec3d(bw / 2, bh / 2, 0);
    if (margin < 0) break;
    const cv::Rect2d b = outline_box(c, p);
    const double W = kImage.width - 1 - margin, H = kImage.height - 1 - margin;
    u += b.x < margin ? margin - b.x : (b.br().x > W ? W - b.br().x : 0.0);
    v += b.y < margin ? margin - b.y : (b.br().y > H ? H - b.br().y : 0.0);
  }
  return p;
}

// The seeds' offset: TRAV_RIG_SEED=n renders and solves another draw of the same kind of views
// (poses, noise, IMU readings), for measuring the spread of the figures; 0 by default.
int seed() {
  static const int s = [] {
    const char* e = std::getenv("TRAV_RIG_SEED");
    return e != nullptr ? std::atoi(e) : 0;
  }();
  return s;
}

// 36 views a user can capture with a hand-held 9x6 board of 60 mm squares (docs/calibration.md,
// "Capture procedure"): 16 pushed into the image corners at 0.6-1.0 m (two per corner of the left
// image, one per corner of the right and of the IR image), 16 over the FOV at 0.5-1.2 m shifted
// to lie wholly inside the left image (3 of them blurred), and 4 with the board partly outside the
// left image. Every board is tilted 20-50 deg about a random axis in the image plane (the partial
// ones 0-50) and turned up to 20 deg in its plane. Closer views matter more than anything else:
// at 0.8-2.2 m and tilts to 40 deg the projection error over the FOV was ~8x the corner noise.
// With `colour`, the third camera is a separate colour camera (role "color") instead of the IR one.
const Rig& rig(int draw, bool colour = false) {
  static std::map<std::pair<int, bool>, Rig> cache;  // by draw: each is rendered once per process
  const auto hit = cache.find({draw, colour});
  if (hit != cache.end()) return hit->second;
  Rig r = [draw, colour] {
    Rig g;
    TrueCamera L{"left",
                 {520.0, 0, 322.3, 0, 519.2, 241.7, 0, 0, 1},
                 {-0.28, 0.09, 0.0008, -0.0005, -0.012},
                 cv::Matx33d::eye(),
                 {0, 0, 0},
                 {}};
    TrueCamera Rr{"right",
                  {525.5, 0, 317.8, 0, 524.9, 238.9, 0, 0, 1},
                  {-0.27, 0.08, -0.0004, 0.0006, -0.010},
                  rot(0.5, -0.8, 0.3),
                  {-0.1203, 0.0012, -0.0015},
                  {}};
    TrueCamera I{"ir",
                 {570.0, 0, 319.0, 0, 570.4, 243.2, 0, 0, 1},
                 {-0.06, 0.03, 0.0002, 0.0001, 0.0},
                 rot(1.0, 0.6, -0.7),
                 {-0.0405, -0.0195, 0.0021},
                 {}};
    // A colour camera of its own (a Structure-Sensor rig's RGB module): longer focal length,
    // milder distortion, 6 cm beside the left camera and turned a little.
    TrueCamera C{"color",
                 {610.0, 0, 318.5, 0, 609.1, 236.4, 0, 0, 1},
                 {0.08, -0.15, 0.0003, -0.0002, 0.05},
                 rot(-0.8, 0.4, 0.5),
                 {-0.0602, 0.0251, -0.0038},
                 {}};
    g.cams = {L, Rr, colour ? C : I};
    const auto r0 = std::chrono::steady_clock::now();
    for (TrueCamera& c : g.cams) build_rays(c);
    g.rays_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - r0).count();

    cv::RNG rng(20261223 + draw);
    // A tilt of `deg` about an axis in the image plane at `axis_deg` from x, then a turn of
    // `roll_deg` in the board's plane.
    const auto tilted = [](double deg, double axis_deg, double roll_deg) {
      const double d = CV_PI / 180.0;
      cv::Matx33d T, Z;
      cv::Rodrigues(deg * d * cv::Vec3d(std::cos(axis_deg * d), std::sin(axis_deg * d), 0.0), T);
      cv::Rodrigues(cv::Vec3d(0.0, 0.0, roll_deg * d), Z);
      return T * Z;
    };
    for (int k = 0; k < 16; ++k) {
      // Views 0-7 for the left camera's corners, 8-11 the right's, 12-15 the IR (or colour)
      // camera's.
      const TrueCamera& c = g.cams[k < 8 ? 0 : (k < 12 ? 1 : 2)];
      const int corner = k % 4;
      const double z = rng.uniform(0.6, 1.0);
      const cv::Matx33d R =
          tilted(rng.uniform(20.0, 50.0), rng.uniform(0.0, 360.0), rng.uniform(-20.0, 20.0));
      g.poses.push_back(place_in_corner(c, R, z, corner % 2 ? 1 : -1, corner / 2 ? 1 : -1, 4.0));
    }
    for (int k = 16; k < 36; ++k) {
      const bool partial = k >= 32;
      const double z = rng.uniform(0.5, 1.2);
      // Board centre at a pixel spread over the image (beyond its edge for the partial views);
      // the whole board is then shifted into the image (the partial views excepted).
      const int m = k - 16;
      const double u = partial ? (k % 2 ? -20.0 : 660.0) : 80.0 + 480.0 * ((m * 7) % 16) / 15.0;
      const double v = partial ? 100.0 + 90.0 * (k - 32) : 70.0 + 340.0 * ((m * 11) % 16) / 15.0;
      const cv::Matx33d R = tilted(rng.uniform(partial ? 0.0 : 20.0, 50.0), rng.uniform(0.0, 360.0),
                                   rng.uniform(-20.0, 20.0));
      Pose p = place_at(L, R, z, u, v, partial ? -1.0 : 4.0);
      p.blurred = !partial && m % 6 == 1;
      g.poses.push_back(p);
      if (partial) g.partial.push_back(view_name(k));
    }
    tc::CornerDetector::Params dp;
    dp.board = board();
    const tc::CornerDetector detect(dp);
    cv::RNG noise(7 + draw);
    // Rendered one after the other (the noise generator is sequential), detected on two threads.
    for (const TrueCamera& c : g.cams) {
      std::vector<cv::Mat> imgs;
      const auto t0 = std::chrono::steady_clock::now();
      for (const Pose& p : g.poses) imgs.push_back(render(c, p, noise));
      const auto t1 = std::chrono::steady_clock::now();
      std::vector<tc::ViewDetection>& out = g.views[c.role];
      for (std::size_t k = 0; k < imgs.size(); ++k)
        g.images[c.role][view_name(static_cast<int>(k))] = imgs[k];
      out.resize(imgs.size());
      cv::parallel_for_(cv::Range(0, static_cast<int>(imgs.size())), [&](const cv::Range& range) {
        for (int k = range.start; k < range.end; ++k)
          out[static_cast<std::size_t>(k)] =
              detect(imgs[static_cast<std::size_t>(k)], view_name(k));
      });
      const auto t2 = std::chrono::steady_clock::now();
      g.render_s += std::chrono::duration<double>(t1 - t0).count();
      g.detect_s += std::chrono::duration<double>(t2 - t1).count();
    }
    return g;
  }();
  return cache.emplace(std::make_pair(draw, colour), std::move(r)).first->second;
}
const Rig& rig() { return rig(seed()); }

// The IMU on the rig (p_left = R p_imu), and world up in the board frame (the board hung on a wall,
// its y axis pointing down it, leaning back a little).
const cv::Matx33d kLeftImu = rot(2.0, -3.0, 91.0);
const cv::Vec3d kUpInBoard = cv::normalize(cv::Vec3d(0.05, -0.99, 0.08));

const tc::RigResult& solved(int draw, bool colour = false) {
  static std::map<std::pair<int, bool>, tc::RigResult> cache;
  const auto hit = cache.find({draw, colour});
  if (hit != cache.end()) return hit->second;
  tc::RigResult r = [draw, colour] {
    tc::RigParams p;
    p.mono.board = board();
    // An accelerometer reading at rest per view, 0.02 m/s^2 of noise per axis.
    cv::RNG noise(11 + draw);
    const Rig& g = rig(draw, colour);
    for (std::size_t k = 0; k < g.poses.size(); ++k) {
      cv::Vec3d a = kLeftImu.t() * (g.poses[k].R * kUpInBoard) * 9.80665;
      for (int i = 0; i < 3; ++i) a[i] += noise.gaussian(0.02);
      p.gravity.push_back({view_name(static_cast<int>(k)), a});
    }
    return tc::calibrate_rig(g.views, p, &g.images);
  }();
  return cache.emplace(std::make_pair(draw, colour), std::move(r)).first->second;
}
const tc::RigResult& solved() { return solved(seed()); }

double angle_deg(const cv::Matx33d& A, const cv::Matx33d& B) {
  cv::Vec3d w;
  cv::Rodrigues(A * B.t(), w);
  return cv::norm(w) * 180.0 / CV_PI;
}

// Points over the left camera's whole FOV at 1..5 m, projected into camera c through the truth
// and through the solve (estimated intrinsics, distortion and left -> c extrinsics).
// With own_frame the points are spread over c's own FOV and the extrinsics are left out.
void projection_error(const TrueCamera& c, const trav::CameraIntrinsics& est, cv::Matx33d R_est,
                      cv::Vec3d t_est, bool own_frame, double& mean, double& max, int& n) {
  TrueCamera L = own_frame ? c : rig().cams[0];
  if (own_frame) {
    R_est = cv::Matx33d::eye();
    t_est = cv::Vec3d(0, 0, 0);
  }
  const cv::Matx33d R_true = own_frame ? cv::Matx33d::eye() : c.R_cam_left;
  const cv::Vec3d t_true = own_frame ? cv::Vec3d(0, 0, 0) : c.t_cam_left;
  std::vector<cv::Point2f> grid;
  for (int j = 0; j <= 16; ++j)
    for (int i = 0; i <= 20; ++i)
      grid.emplace_back(static_cast<float>(i * 639.0 / 20), static_cast<float>(j * 479.0 / 16));
  std::vector<cv::Point2f> und;
  cv::undistortPoints(grid, und, L.K, L.D, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 40, 1e-12));
  std::vector<cv::Point3d> pts;
  for (double z = 1.0; z <= 5.0; z += 1.0)
    for (const cv::Point2f& r : und) pts.emplace_back(z * r.x, z * r.y, z);
  std::vector<cv::Point2d> truth, guess;
  cv::Vec3d rv_true, rv_est;
  cv::Rodrigues(R_true, rv_true);
  cv::Rodrigues(R_est, rv_est);
  cv::projectPoints(pts, rv_true, t_true, c.K, c.D, truth);
  const cv::Mat D_est =
      (cv::Mat_<double>(1, 5) << est.dist[0], est.dist[1], est.dist[2], est.dist[3], est.dist[4]);
  cv::projectPoints(pts, rv_est, t_est, cv::Mat(est.K()), D_est, guess);
  mean = 0.0;
  max = 0.0;
  n = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const cv::Point2d& p = truth[i];
    if (p.x < 0 || p.y < 0 || p.x > 639 || p.y > 479) continue;  // outside c's image
    const double e = std::hypot(guess[i].x - p.x, guess[i].y - p.y);
    mean += e;
    max = std::max(max, e);
    ++n;
  }
  mean /= std::max(1, n);
}

}  // namespace

static void check_calib_yaml();

// Partly visible boards are not found, blurred ones are flagged as such (CornerDetector's 4 px edge
// width): a Gaussian of sigma 1.5 px measures 4.2 px; a sharp one (the 0.6 px point spread)
// 1.7-3.9 px, the widest on the boards tilted ~50 deg (the width is taken across foreshortened
// squares; measured over TRAV_RIG_SEED 0-4).
static void check_detections() {
  const Rig& g = rig();
  std::printf("%zu views x 3 cameras: lens maps %.1f s, rendering %.1f s, detection %.1f s\n",
              g.poses.size(), g.rays_s, g.render_s, g.detect_s);
  for (const TrueCamera& c : g.cams) {
    double sharp_max = 0.0, blurred_min = 1e9;
    for (const tc::ViewDetection& v : g.views.at(c.role)) {
      if (!v.found) continue;
      const bool blurred = g.poses[static_cast<std::size_t>(std::stoi(v.view))].blurred;
      EXPECT_EQ(v.blurred, blurred)
          << c.role << " view " << v.view << ": edge width " << v.edge_width_px << " px";
      (blurred ? blurred_min : sharp_max) =
          blurred ? std::min(blurred_min, v.edge_width_px) : std::max(sharp_max, v.edge_width_px);
    }
    std::printf(
        "%s: edge width of the sharp views up to %.2f px, of the blurred ones from %.2f px\n",
        c.role.c_str(), sharp_max, blurred_min);
  }
  int found = 0, blurred_flags = 0;
  for (const tc::ViewDetection& v : g.views.at("left")) {
    const bool partial = std::find(g.partial.begin(), g.partial.end(), v.view) != g.partial.end();
    if (partial) {
      EXPECT_FALSE(v.found) << v.view;
    }
    found += v.found ? 1 : 0;
    blurred_flags += v.blurred ? 1 : 0;
  }
  EXPECT_GE(found, 25);
  std::printf("left: %d of %zu views found, %d flagged blurred\n", found, g.views.at("left").size(),
              blurred_flags);
}

namespace {

struct Accuracy {
  std::string role;
  std::size_t views = 0;
  double rms = 0, mean = 0, max = 0, own_mean = 0, own_max = 0, t_err_mm = 0, rot_err_deg = 0;
  double sigmas = 0;  // largest |estimate - truth| / standard deviation of fx, fy, cx, cy
};

// Per camera: projections of points over the left FOV at 1-5 m through the solved intrinsics and
// left -> camera extrinsics, and over the camera's own FOV (intrinsics alone), against the truth.
const std::vector<Accuracy>& accuracy(int draw, bool colour = false) {
  static std::map<std::pair<int, bool>, std::vector<Accuracy>> cache;
  const auto hit = cache.find({draw, colour});
  if (hit != cache.end()) return hit->second;
  std::vector<Accuracy> acc = [draw, colour] {
    const Rig& g = rig(draw, colour);
    const tc::RigResult& r = solved(draw, colour);
    std::vector<Accuracy> out;
    for (const TrueCamera& c : g.cams) {
      const tc::MonoCalibrator::Result& m = r.cameras.at(c.role);
      cv::Matx33d R = cv::Matx33d::eye();
      cv::Vec3d t(0, 0, 0);
      if (c.role == "right") {
        R = r.left_right.R;
        t = r.left_right.t;
      } else if (c.role == "ir") {
        R = r.left_ir->R;
        t = r.left_ir->t;
      } else if (c.role == "color") {
        R = r.left_color->R;
        t = r.left_color->t;
      }
      Accuracy a;
      a.role = c.role;
      a.views = m.used_views.size();
      a.rms = m.rms_px;
      int n = 0, own_n = 0;
      projection_error(c, m.intrinsics, R, t, false, a.mean, a.max, n);
      projection_error(c, m.intrinsics, R, t, true, a.own_mean, a.own_max, own_n);
      a.t_err_mm = 1000 * cv::norm(t - c.t_cam_left);
      a.rot_err_deg = angle_deg(R, c.R_cam_left);
      const double est[4] = {m.intrinsics.fx, m.intrinsics.fy, m.intrinsics.cx, m.intrinsics.cy};
      const double tru[4] = {c.K(0, 0), c.K(1, 1), c.K(0, 2), c.K(1, 2)};
      for (int i = 0; i < 4; ++i) {
        a.sigmas = std::max(
            a.sigmas, std::abs(est[i] - tru[i]) / m.focal_centre_std[static_cast<std::size_t>(i)]);
      }
      std::printf(
          "[draw %d] %s: %zu views, RMS %.3f px, fx %.2f (true %.2f) cx %.2f (%.2f) cy %.2f "
          "(%.2f); points "
          "over the "
          "left FOV at 1-5 m (%d): mean %.3f px, max %.3f px; own FOV: mean %.3f px, max %.3f px; "
          "|t - t_true| %.3f mm, rotation %.4f deg; sd fx %.2f cx %.2f cy %.2f px, worst %.1f sd\n",
          draw, c.role.c_str(), a.views, a.rms, m.intrinsics.fx, c.K(0, 0), m.intrinsics.cx,
          c.K(0, 2), m.intrinsics.cy, c.K(1, 2), n, a.mean, a.max, a.own_mean, a.own_max,
          a.t_err_mm, a.rot_err_deg, m.focal_centre_std[1], m.focal_centre_std[2],
          m.focal_centre_std[3], a.sigmas);
      out.push_back(a);
    }
    return out;
  }();
  return cache.emplace(std::make_pair(draw, colour), std::move(acc)).first->second;
}
const std::vector<Accuracy>& accuracy() { return accuracy(seed()); }

}  // namespace

// right -> ir from the truth: p_ir = R_il R_rl^T (p_r - t_rl) + t_il.
static void true_right_ir(cv::Matx33d& R_ir, cv::Vec3d& t_ir) {
  const TrueCamera& R = rig().cams[1];
  const TrueCamera& I = rig().cams[2];
  R_ir = I.R_cam_left * R.R_cam_left.t();
  t_ir = I.t_cam_left - R_ir * R.t_cam_left;
}

// The gate: what the solve must reach on these renders (36 views at 0.5-1.2 m tilted 20-50 deg,
// corners ~0.01 px from the truth after the refinement). The bounds are about 1.5 x the worst of
// TRAV_RIG_SEED 0-9 (docs/calibration.md, "Accuracy against a known truth"): RMS 0.006-0.008 px,
// projections over the FOV mean up to 0.038 px, max up to 0.118 px, pair translations within
// 0.06 mm and rotations within 0.004 deg (well inside issue 12's 1 mm and 0.1 deg), the baseline
// within 0.01 mm (bound 0.03), epipolar 0.005-0.007 px. The intrinsics must agree with the truth
// within 4 of the standard deviations the solve reports (an unbiased solve; a biased renderer,
// corner order or model would fail it; measured up to 1.7). One test case for the rendering and the
// solve (ctest runs every case in its own process, and rendering + detection is the expensive
// part).
TEST(RigCalibrationSynthetic, DetectsSolvesAndWritesTheRigCloseToTheTruth) {
  check_detections();
  check_calib_yaml();
  const tc::RigResult& r = solved();
  for (const Accuracy& a : accuracy()) {
    EXPECT_GE(a.views, 18u) << a.role;
    EXPECT_LT(a.rms, 0.012) << a.role;
    EXPECT_LT(a.sigmas, 4.0) << a.role;
    EXPECT_LT(a.mean, 0.06) << a.role;
    EXPECT_LT(a.own_mean, 0.06) << a.role;
    EXPECT_LT(a.max, 0.18) << a.role;
    EXPECT_LT(a.own_max, 0.18) << a.role;
    EXPECT_LT(a.t_err_mm, 0.1) << a.role;
    EXPECT_LT(a.rot_err_deg, 0.01) << a.role;
  }
  cv::Matx33d R_ir;
  cv::Vec3d t_ir;
  true_right_ir(R_ir, t_ir);
  ASSERT_TRUE(r.right_ir.has_value());
  const double right_ir_mm = 1000 * cv::norm(r.right_ir->t - t_ir);
  const double right_ir_deg = angle_deg(r.right_ir->R, R_ir);
  std::printf("right -> ir: |t - t_true| %.3f mm, rotation %.4f deg\n", right_ir_mm, right_ir_deg);
  EXPECT_LT(right_ir_mm, 0.06);
  EXPECT_LT(right_ir_deg, 0.01);
  const TrueCamera& R = rig().cams[1];
  EXPECT_NEAR(r.left_right.baseline_m(), cv::norm(R.t_cam_left), 0.00003);
  // The board-plane refinement with its edge fit takes the reprojection error to a tenth (measured
  // over the seeds 0-9, after / before 0.06-0.16; 0.24-0.70 with cornerSubPix alone).
  for (const auto& [role, rms] : r.refinement_rms_px) {
    std::printf("%s: RMS before the board-plane refinement %.3f px, after %zu rounds %.3f px\n",
                role.c_str(), rms.front(), rms.size() - 1, rms.back());
    EXPECT_LT(rms.back(), 0.25 * rms.front()) << role;
    // Edge fits rejected in the last round (cornerSubPix's position kept): none measured.
    const tc::BoardPlaneRefiner::Stats& st = r.refinement_stats.at(role);
    std::printf("%s: last round %d corners moved, %d by the edge fit, %d fits rejected\n",
                role.c_str(), st.moved, st.fitted, st.fit_rejected);
    EXPECT_LE(st.fit_rejected, st.moved / 100) << role;
    EXPECT_GE(st.fitted, st.moved - st.moved / 100) << role;
  }
  EXPECT_EQ(r.refinement_rms_px.size(), 3u);
  std::printf("stereo RMS %.3f px, epipolar %.3f px, baseline %.2f mm (true %.2f mm)\n",
              r.left_right.rms_px, r.left_right.epipolar_px, 1000 * r.left_right.baseline_m(),
              1000 * cv::norm(R.t_cam_left));
  EXPECT_LT(r.left_right.epipolar_px, 0.011);
  // The IMU rotation from the readings, in the left camera and carried into colour (the rectified
  // left camera: colour <- raw left is T_color_depth's rotation times the true left -> ir one).
  ASSERT_TRUE(r.imu.has_value());
  EXPECT_LT(angle_deg(r.imu->R_camera_imu, kLeftImu), 0.5);
  const TrueCamera& I = rig().cams[2];
  cv::Matx33d R_color_ir;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R_color_ir(i, j) = r.calib.depth.T_color_depth(i, j);
  cv::Matx33d R_color_imu;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) R_color_imu(i, j) = r.calib.R_camera_imu(i, j);
  EXPECT_LT(angle_deg(R_color_imu, R_color_ir * I.R_cam_left * kLeftImu), 0.6);
  std::printf("IMU: %zu views, residual RMS %.3f deg, error %.3f deg (left), %.3f deg (colour)\n",
              r.imu->views.size(), r.imu->residual_rms_deg,
              angle_deg(r.imu->R_camera_imu, kLeftImu),
              angle_deg(R_color_imu, R_color_ir * I.R_cam_left * kLeftImu));
}

// Issue 12's projection targets: within 0.1 px mean / 0.3 px max of the truth over the FOV at
// 1-5 m, for left, right and IR (their translation and rotation targets are asserted by the gate
// above), on three draws of views (TRAV_RIG_SEED = n asserts draws n, n + 1, n + 2). Over draws
// 0-9 the means are at most 0.04 px and the maxima 0.12 px (docs/calibration.md).
TEST(RigCalibrationSynthetic, MeetsTheIssueTargets) {
  // Three full calibrations: ~70 s each in release at load 12, several times that under a
  // sanitizer, where the gate above runs the same code on the first draw.
  if (trav::test::kSanitizerBuild) GTEST_SKIP() << "three draws need a release build";
  for (int draw = seed(); draw < seed() + 3; ++draw) {
    for (const Accuracy& a : accuracy(draw)) {
      EXPECT_LT(a.mean, 0.1) << "draw " << draw << " " << a.role;
      EXPECT_LT(a.max, 0.3) << "draw " << draw << " " << a.role;
      EXPECT_LT(a.own_mean, 0.1) << "draw " << draw << " " << a.role;
      EXPECT_LT(a.own_max, 0.3) << "draw " << draw << " " << a.role;
    }
  }
}

// A colour camera of its own (`--color`): the same 36 kinds of views with the third camera a colour
// camera instead of the IR one. Issue 12's targets hold for it as for the others (projections over
// the FOV within 0.1 px mean / 0.3 px max, left -> colour within 1 mm and 0.1 deg), and calib.yaml
// takes its intrinsics for `color` and its pose for `stereo.T_color_left`.
TEST(RigCalibrationSynthetic, SeparateColourCameraMeetsTheTargets) {
  // A full render and solve: ~15 s in release, ~65 s under a sanitizer, where the gate above runs
  // the same code (calibrate_pair) for the IR camera.
  if (trav::test::kSanitizerBuild) GTEST_SKIP() << "a second full solve needs a release build";
  const int draw = seed();
  for (const Accuracy& a : accuracy(draw, true)) {
    EXPECT_LT(a.mean, 0.1) << a.role;
    EXPECT_LT(a.max, 0.3) << a.role;
    EXPECT_LT(a.own_mean, 0.1) << a.role;
    EXPECT_LT(a.own_max, 0.3) << a.role;
    if (a.role != "left") {
      EXPECT_LT(a.t_err_mm, 1.0) << a.role;
      EXPECT_LT(a.rot_err_deg, 0.1) << a.role;
    }
  }
  const tc::RigResult& r = solved(draw, true);
  ASSERT_TRUE(r.left_color.has_value());
  EXPECT_FALSE(r.left_ir.has_value());
  const trav::Calibration& c = r.calib;
  EXPECT_EQ(c.color, r.cameras.at("color").intrinsics);
  EXPECT_TRUE(c.depth.registered_to_color);  // no IR camera in this rig
  // T_color_left maps the rectified left camera into the colour camera; rectification only turns
  // the left camera, so its translation is the colour camera's offset from the left one.
  const double t_norm = c.stereo.T_color_left.block<3, 1>(0, 3).norm();
  const double t_true = cv::norm(rig(draw, true).cams[2].t_cam_left);
  EXPECT_NEAR(t_norm, t_true, 0.001);
  std::printf("colour: |t_color_left| %.4f m (true %.4f)\n", t_norm, t_true);
}

// The rig's left camera with its lens map, and its intrinsics as the library holds them.
static const TrueCamera& true_left() {
  static const TrueCamera L = [] {
    TrueCamera c{"left",
                 {520.0, 0, 322.3, 0, 519.2, 241.7, 0, 0, 1},
                 {-0.28, 0.09, 0.0008, -0.0005, -0.012},
                 cv::Matx33d::eye(),
                 {0, 0, 0},
                 {}};
    build_rays(c);
    return c;
  }();
  return L;
}

static trav::CameraIntrinsics intrinsics_of(const TrueCamera& c) {
  trav::CameraIntrinsics K;
  K.width = kImage.width;
  K.height = kImage.height;
  K.fx = c.K(0, 0);
  K.fy = c.K(1, 1);
  K.cx = c.K(0, 2);
  K.cy = c.K(1, 2);
  for (int i = 0; i < 5; ++i) K.dist[static_cast<std::size_t>(i)] = c.D[i];
  return K;
}

// The board's true corners in camera c's image for a board at `p` (in the left camera).
static std::vector<cv::Point2f> true_corners(const TrueCamera& c, const Pose& p) {
  cv::Vec3d rv;
  cv::Rodrigues(c.R_cam_left * p.R, rv);
  std::vector<cv::Point2f> truth;
  cv::projectPoints(board().object_points(), rv, c.R_cam_left * p.t + c.t_cam_left, c.K, c.D,
                    truth);
  return truth;
}

static double rms_to(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b,
                     double* worst = nullptr) {
  double e2 = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double e = cv::norm(a[i] - b[i]);
    e2 += e * e;
    if (worst != nullptr) *worst = std::max(*worst, e);
  }
  return std::sqrt(e2 / static_cast<double>(a.size()));
}

// BoardPlaneRefiner with the true model: the corners land on the truth, a corner the detector put
// 1.5 px off included. Six left views (tilted 25-40 deg, one blurred, one pushed into an image
// corner where the distortion is strongest), each rendered with the rig's grey noise (sigma 2)
// and without noise; the refiner with its edge-model fit against cornerSubPix on the resampled
// patch alone (edge_fit off), which it starts from.
TEST(BoardPlaneRefiner, WithTheTrueModelPutsCornersOnTheTruth) {
  const TrueCamera& L = true_left();
  const trav::CameraIntrinsics K = intrinsics_of(L);
  tc::CornerDetector::Params dp;
  dp.board = board();
  const tc::CornerDetector detect(dp);
  tc::BoardPlaneRefiner::Params rp;
  rp.board = board();
  const tc::BoardPlaneRefiner refine(rp);
  rp.edge_fit = false;
  const tc::BoardPlaneRefiner subpix(rp);
  const double bw = (board().inner_corners.width - 1) * board().square_m;
  const double bh = (board().inner_corners.height - 1) * board().square_m;
  cv::RNG noise(5);
  // Sums of squared errors: detected, detected with 3 put off, fit, cornerSubPix alone, fit and
  // cornerSubPix without noise; the blurred view's fit with noise.
  double detected2 = 0, before2 = 0, fit2 = 0, sub2 = 0, clean_fit2 = 0, clean_sub2 = 0;
  double blurred_fit = 0, worst = 0;
  int n = 0;
  for (int k = 0; k < 6; ++k) {
    Pose p;
    if (k == 5) {
      p = place_in_corner(L, rot(25.0, -20.0, 5.0), 1.1, 1, -1, 6.0);
    } else {
      p.R = rot(k % 2 ? 35.0 : -25.0, k < 2 ? 30.0 : -40.0, 8.0 * k);
      const double z = 1.0 + 0.15 * k;
      p.t = z * (L.K.inv() * cv::Vec3d(250.0 + 35.0 * k, 200.0 + 20.0 * k, 1.0)) -
            p.R * cv::Vec3d(bw / 2, bh / 2, 0);
      p.blurred = k == 3;
    }
    const cv::Mat img = render(L, p, noise);
    const cv::Mat clean = render(L, p, noise, kPsfSigma, 0.0);
    tc::ViewDetection d = detect(img, view_name(k));
    ASSERT_TRUE(d.found) << k;
    cv::Vec3d rv;
    cv::Rodrigues(p.R, rv);
    const std::vector<cv::Point2f> truth = true_corners(L, p);
    const double m = static_cast<double>(truth.size());
    detected2 += m * std::pow(rms_to(d.corners, truth), 2);
    // Three corners put 1.5 px off, as the detectors occasionally do on tilted views.
    for (std::size_t i : {0u, 20u, 53u}) d.corners[i] += cv::Point2f(1.2f, -0.9f);
    before2 += m * std::pow(rms_to(d.corners, truth), 2);
    std::vector<cv::Point2f> c = d.corners, s = d.corners, cc = d.corners, cs = d.corners;
    const tc::BoardPlaneRefiner::Stats st = refine.refine(img, K, rv, p.t, c);
    EXPECT_EQ(st.moved, static_cast<int>(c.size())) << k;
    EXPECT_EQ(st.fitted, st.moved) << k;
    EXPECT_EQ(st.fit_rejected, 0) << k;
    EXPECT_EQ(subpix(img, K, rv, p.t, s), static_cast<int>(s.size())) << k;
    refine(clean, K, rv, p.t, cc);
    subpix(clean, K, rv, p.t, cs);
    const double e = rms_to(c, truth, &worst);
    fit2 += m * e * e;
    if (p.blurred) blurred_fit = e;
    sub2 += m * std::pow(rms_to(s, truth), 2);
    clean_fit2 += m * std::pow(rms_to(cc, truth), 2);
    clean_sub2 += m * std::pow(rms_to(cs, truth), 2);
    n += static_cast<int>(m);
  }
  const auto r = [n](double e2) { return std::sqrt(e2 / n); };
  std::printf(
      "corners vs truth: detected %.4f px RMS (%.3f with 3 per view put 1.5 px off), refined with "
      "the true model: edge fit %.4f px (worst %.3f, blurred view %.4f), cornerSubPix alone %.4f "
      "px; without noise: edge fit %.4f px, cornerSubPix alone %.4f px\n",
      r(detected2), r(before2), r(fit2), worst, blurred_fit, r(sub2), r(clean_fit2), r(clean_sub2));
  // Measured: edge fit 0.0106 px (worst corner 0.046 px, the blurred view 0.018 px), cornerSubPix
  // on the cubic-resampled patch 0.042 px; without noise 0.0079 and 0.034 px. The renderer is
  // exact (SyntheticRenderer below), so what is left without noise is the model's: the erf
  // product is not the exact profile of a pixel-integrated, Gaussian-blurred X.
  EXPECT_LT(r(fit2), 0.016);
  EXPECT_LT(worst, 0.07);
  EXPECT_LT(blurred_fit, 0.027);
  EXPECT_LT(r(clean_fit2), 0.012);
  EXPECT_LT(r(fit2), 0.4 * r(sub2));
  EXPECT_LT(r(clean_fit2), 0.4 * r(clean_sub2));
  EXPECT_LT(r(sub2), 0.06);
}

// A corner whose resampled patch would leave the image (here the board is pushed past each image
// corner so that its outer corners lie a few px from the edges) cannot be refined with
// cornerSubPix on the patch; the edge fit starts from the detected position and uses the pixels
// of its window that are in the image. Regression: such corners kept the detector's position, up
// to 0.83 px off on the rig's views, which put the worst projection over the FOV at 0.34 px.
TEST(BoardPlaneRefiner, FitsCornersNearTheImageEdge) {
  const TrueCamera& L = true_left();
  const trav::CameraIntrinsics K = intrinsics_of(L);
  tc::BoardPlaneRefiner::Params rp;
  rp.board = board();
  const tc::BoardPlaneRefiner refine(rp);
  rp.edge_fit = false;
  const tc::BoardPlaneRefiner subpix(rp);
  cv::RNG noise(13);
  int near = 0, fitted = 0;
  double worst = 0.0;
  for (int corner = 0; corner < 4; ++corner) {
    const int sx = corner % 2 ? 1 : -1, sy = corner / 2 ? 1 : -1;
    const Pose p = place_in_corner(L, rot(20.0 * sy, -25.0 * sx, 4.0), 0.8, sx, sy, -62.0);
    const cv::Mat img = render(L, p, noise);
    const std::vector<cv::Point2f> truth = true_corners(L, p);
    cv::Vec3d rv;
    cv::Rodrigues(p.R, rv);
    // The detectors' error near the edge (0.4-0.8 px measured on the rig's views).
    std::vector<cv::Point2f> start = truth;
    for (cv::Point2f& q : start) q += cv::Point2f(0.45f, -0.4f);
    std::vector<cv::Point2f> c = start, s = start;
    const tc::BoardPlaneRefiner::Stats st = refine.refine(img, K, rv, p.t, c);
    subpix(img, K, rv, p.t, s);
    fitted += st.fitted;
    for (std::size_t i = 0; i < truth.size(); ++i) {
      const cv::Point2f q = truth[i];
      const double edge =
          std::min({q.x + 0.5, q.y + 0.5, kImage.width - 0.5 - q.x, kImage.height - 0.5 - q.y});
      if (edge < 3.0) continue;
      const double e = cv::norm(c[i] - q);
      EXPECT_LT(e, 0.08) << "corner " << corner << " board corner " << i << " " << edge
                         << " px from the edge";
      // Those cornerSubPix on the patch leaves where they started: their patch leaves the image.
      if (s[i] != start[i]) continue;
      ++near;
      worst = std::max(worst, e);
    }
  }
  std::printf(
      "corners whose patch leaves the image: %d, worst %.4f px from the truth (%d fitted in all)\n",
      near, worst, fitted);
  EXPECT_GE(near, 12);
}

// Where the image holds no X-junction (a corner painted over with a uniform grey disc: a
// reflection, a finger), the fit is rejected and counted, and the corner keeps cornerSubPix's
// position; the other corners of the view are fitted.
TEST(BoardPlaneRefiner, RejectsTheFitWhereThereIsNoJunction) {
  const TrueCamera& L = true_left();
  const trav::CameraIntrinsics K = intrinsics_of(L);
  tc::BoardPlaneRefiner::Params rp;
  rp.board = board();
  const tc::BoardPlaneRefiner refine(rp);
  Pose p;
  p.R = rot(25.0, -20.0, 6.0);
  p.t = cv::Vec3d(-0.24, -0.15, 1.0);
  cv::RNG noise(17);
  cv::Mat img = render(L, p, noise);
  const std::vector<cv::Point2f> truth = true_corners(L, p);
  const std::size_t hidden = 22;
  cv::circle(img, cv::Point(cvRound(truth[hidden].x), cvRound(truth[hidden].y)), 14,
             cv::Scalar(128), cv::FILLED);
  cv::Vec3d rv;
  cv::Rodrigues(p.R, rv);
  std::vector<cv::Point2f> c = truth;
  const tc::BoardPlaneRefiner::Stats st = refine.refine(img, K, rv, p.t, c);
  EXPECT_EQ(st.fit_rejected, 1);
  EXPECT_EQ(st.fitted, static_cast<int>(c.size()) - 1);
  // The hidden corner is not put farther than max_move_px from the model's prediction.
  EXPECT_LE(cv::norm(c[hidden] - truth[hidden]), rp.max_move_px + 1e-3);
  double worst = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i)
    if (i != hidden) worst = std::max(worst, cv::norm(c[i] - truth[i]));
  EXPECT_LT(worst, 0.06);
}

TEST(BoardPlaneRefiner, RefusesWhatItCannotRefine) {
  tc::BoardPlaneRefiner::Params rp;
  rp.board = board();
  const tc::BoardPlaneRefiner refine(rp);
  trav::CameraIntrinsics K;
  K.width = 640;
  K.height = 480;
  K.fx = K.fy = 500;
  K.cx = 320;
  K.cy = 240;
  std::vector<cv::Point2f> few(10);
  const cv::Mat grey(480, 640, CV_8UC1, cv::Scalar(128));
  EXPECT_THROW(refine(grey, K, {0, 0, 0}, {0, 0, 1}, few), trav::InputError);
  std::vector<cv::Point2f> all(board().object_points().size());
  EXPECT_THROW(refine(cv::Mat(480, 640, CV_16UC1), K, {0, 0, 0}, {0, 0, 1}, all), trav::InputError);
  // A board that projects outside the image: nothing moves.
  EXPECT_EQ(refine(grey, K, {0, 0, 0}, {5, 5, 1}, all), 0);
  rp.max_move_px = 0.0;
  EXPECT_THROW(tc::BoardPlaneRefiner{rp}, trav::ConfigError);
  rp.max_move_px = 1.0;
  rp.fit_window_fraction = 0.5;  // would reach the neighbouring corners' edges
  EXPECT_THROW(tc::BoardPlaneRefiner{rp}, trav::ConfigError);
  rp.fit_window_fraction = 0.4;
  rp.max_fit_move_px = -1.0;
  EXPECT_THROW(tc::BoardPlaneRefiner{rp}, trav::ConfigError);
}

// calib.yaml carries the IR camera as the depth camera and round-trips.
static void check_calib_yaml() {
  const tc::RigResult& r = solved();
  const trav::Calibration& c = r.calib;
  EXPECT_TRUE(trav::validate(c).empty());
  EXPECT_FALSE(c.depth.registered_to_color);
  EXPECT_EQ(c.depth.intrinsics, r.cameras.at("ir").intrinsics);
  EXPECT_DOUBLE_EQ(c.depth.scale, 0.001);
  // Colour = rectified left: a point of the IR camera maps into colour through T_color_depth;
  // check it against the truth chain ir -> left (truth) -> rectified left (the solve's R1).
  const TrueCamera& I = rig().cams[2];
  EXPECT_TRUE(c.stereo.T_color_left.isApprox(Eigen::Matrix4d::Identity(), 1e-12));
  EXPECT_EQ(c.color, c.stereo.rectified);
  // T_color_depth's rotation is R1 * R_left_ir; its translation's length is the IR-left distance.
  const Eigen::Vector3d t = c.depth.T_color_depth.topRightCorner<3, 1>();
  EXPECT_NEAR(t.norm(), cv::norm(I.t_cam_left), 0.001);
  const std::string path = ::testing::TempDir() + "rig_calib_synthetic.yaml";
  trav::save_calibration(c, path);
  EXPECT_EQ(trav::load_calibration(path), c);
}

TEST(RigCalibrationSynthetic, FrontoParallelPosesAreRefusedAsDegenerate) {
  TrueCamera L{"left",
               {520.0, 0, 322.3, 0, 519.2, 241.7, 0, 0, 1},
               {-0.28, 0.09, 0.0008, -0.0005, -0.012},
               cv::Matx33d::eye(),
               {0, 0, 0},
               {}};
  build_rays(L);
  tc::CornerDetector::Params dp;
  dp.board = board();
  const tc::CornerDetector detect(dp);
  cv::RNG noise(11);
  std::vector<tc::ViewDetection> views;
  for (int k = 0; k < 8; ++k) {
    Pose p;
    p.R = rot(0.0, 0.0, 3.0 * k);  // turned in the image plane only
    p.t = cv::Vec3d(-0.35 + 0.05 * (k % 4), -0.25 + 0.06 * (k / 4), 1.2 + 0.1 * k);
    views.push_back(detect(render(L, p, noise), view_name(k)));
    ASSERT_TRUE(views.back().found) << k;
  }
  tc::MonoCalibrator::Params mp;
  mp.board = board();
  try {
    tc::MonoCalibrator{mp}("left", views);
    FAIL() << "fronto-parallel views accepted";
  } catch (const trav::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("degenerate poses"), std::string::npos) << e.what();
  }
}

// The renderer's pixels are the exact area average of the board over the pixel square: a fronto-
// parallel board seen through a lens without distortion, no point spread and no noise, so each
// vertical edge's position follows from the sum of the pixels' coverage along a row. Measured
// within 0.002 px (8-bit quantisation of the one or two pixels the edge crosses); a supersampled
// render is off by up to 1 / (2 x supersampling) px (0.125 px at 4x4).
TEST(SyntheticRenderer, PixelsAreTheExactAreaAverageOfTheBoard) {
  TrueCamera L{"left",          {520.0, 0, 322.3, 0, 519.2, 241.7, 0, 0, 1},
               {0, 0, 0, 0, 0}, cv::Matx33d::eye(),
               {0, 0, 0},       {}};
  build_rays(L);
  cv::RNG rng(3);
  double worst = 0.0;
  int edges = 0;
  for (int k = 0; k < 5; ++k) {
    Pose p;
    p.R = cv::Matx33d::eye();
    p.t = cv::Vec3d(-0.24 + rng.uniform(-0.003, 0.003), -0.15 + rng.uniform(-0.003, 0.003), 1.0);
    const cv::Mat img = render(L, p, rng, 0.0, 0.0);
    // The middle of the first row of squares (board y from 0 to one square).
    const int j = static_cast<int>(std::lround(L.K(1, 2) + L.K(1, 1) * (p.t[1] + 0.03)));
    for (int ix = 0; ix < board().inner_corners.width; ix += 2) {
      // Square ix is black, ix - 1 white: the edge between them at x = ix squares.
      const double edge = L.K(0, 2) + L.K(0, 0) * (p.t[0] + board().square_m * ix);
      const int i0 = static_cast<int>(std::floor(edge)) - 4, i1 = i0 + 8;
      double black = 0.0;  // px of black between i0 - 0.5 and i1 + 0.5
      for (int i = i0; i <= i1; ++i) black += (235.0 - img.at<uchar>(j, i)) / (235.0 - 20.0);
      const double measured = i1 + 0.5 - black;
      worst = std::max(worst, std::abs(measured - edge));
      ++edges;
    }
  }
  std::printf("renderer: %d edges, worst |edge from coverage - truth| %.4f px\n", edges, worst);
  EXPECT_LT(worst, 0.004);
}

// Regression: the widest window the parameters allow (0.45 of a square) on the smallest patch (16
// px per square, a board whose squares are ~16 px in the image) made cv::cornerSubPix throw (its
// window must leave a 2 px border in the patch); it now refines.
TEST(BoardPlaneRefiner, TheWidestWindowFitsTheSmallestPatch) {
  TrueCamera L{"left",
               {520.0, 0, 322.3, 0, 519.2, 241.7, 0, 0, 1},
               {-0.28, 0.09, 0.0008, -0.0005, -0.012},
               cv::Matx33d::eye(),
               {0, 0, 0},
               {}};
  build_rays(L);
  Pose p;
  p.R = rot(20.0, -15.0, 5.0);
  p.t = cv::Vec3d(-0.25, -0.16, 2.1);  // squares ~15 px
  cv::RNG noise(9);
  const cv::Mat img = render(L, p, noise);
  trav::CameraIntrinsics K;
  K.width = kImage.width;
  K.height = kImage.height;
  K.fx = L.K(0, 0);
  K.fy = L.K(1, 1);
  K.cx = L.K(0, 2);
  K.cy = L.K(1, 2);
  for (int i = 0; i < 5; ++i) K.dist[static_cast<std::size_t>(i)] = L.D[i];
  tc::BoardPlaneRefiner::Params rp;
  rp.board = board();
  rp.window_fraction = 0.45;
  cv::Vec3d rv;
  cv::Rodrigues(p.R, rv);
  std::vector<cv::Point2f> truth;
  cv::projectPoints(board().object_points(), rv, p.t, L.K, L.D, truth);
  std::vector<cv::Point2f> c = truth;
  EXPECT_EQ(tc::BoardPlaneRefiner{rp}(img, K, rv, p.t, c), static_cast<int>(c.size()));
  double worst = 0.0;
  for (std::size_t i = 0; i < c.size(); ++i) worst = std::max(worst, cv::norm(c[i] - truth[i]));
  EXPECT_LT(worst, 0.2);
}
