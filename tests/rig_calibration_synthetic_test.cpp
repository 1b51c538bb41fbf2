// trav::calibration against a known truth: chessboard views rendered here (analytic ray casting
// through the true lens model into a 3x supersampled grid, averaged down, then blur and noise) for
// a left/right/IR rig with known intrinsics, distortion and extrinsics. Projections are compared,
// not coefficients (k1..k3 trade off against each other).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "traversable/errors.hpp"
#include "traversable/rig_calibration.hpp"

namespace tc = trav::calibration;

namespace {

// Supersampling per axis: with 2 the area average leaves the corners 0.15-0.2 px from the truth
// (aliasing of the edges), with 4 about 0.08 px after the board-plane refinement (8: 0.06).
constexpr int kSuper = 4;
const cv::Size kImage(640, 480);

struct TrueCamera {
  std::string role;
  cv::Matx33d K;
  cv::Vec<double, 5> D;
  cv::Matx33d R_cam_left;  // p_cam = R p_left + t
  cv::Vec3d t_cam_left;
  cv::Mat rays;  // CV_32FC2: undistorted normalised (x, y) of every supersampled pixel centre
};

cv::Matx33d rot(double rx_deg, double ry_deg, double rz_deg) {
  const double d = CV_PI / 180.0;
  cv::Matx33d R;
  cv::Rodrigues(cv::Vec3d(rx_deg * d, ry_deg * d, rz_deg * d), R);
  return R;
}

void build_rays(TrueCamera& c) {
  std::vector<cv::Point2f> px;
  px.reserve(static_cast<std::size_t>(kImage.area() * kSuper * kSuper));
  // Supersampled pixel (i, j) has its centre at ((i + 0.5) / s - 0.5, ...) in image pixels, the
  // OpenCV convention (integer coordinates at pixel centres), so INTER_AREA's s x s block average
  // lands exactly on the image pixel centre.
  for (int j = 0; j < kImage.height * kSuper; ++j) {
    for (int i = 0; i < kImage.width * kSuper; ++i) {
      px.emplace_back(static_cast<float>((i + 0.5) / kSuper - 0.5),
                      static_cast<float>((j + 0.5) / kSuper - 0.5));
    }
  }
  std::vector<cv::Point2f> und;
  cv::undistortPoints(px, und, c.K, c.D, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 40, 1e-10));
  c.rays = cv::Mat(kImage.height * kSuper, kImage.width * kSuper, CV_32FC2);
  std::memcpy(c.rays.data, und.data(), und.size() * sizeof(cv::Point2f));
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

// Renders the board seen by camera c, the board at `pose` in the left camera's frame. Only the
// board's bounding box (from its projected outline, with a margin) is ray-cast; the rest is the
// background. Rows are split over OpenCV's worker threads.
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

cv::Mat render(const TrueCamera& c, const Pose& pose, cv::RNG& rng) {
  const cv::Matx33d R = c.R_cam_left * pose.R;
  const cv::Vec3d t = c.R_cam_left * pose.t + c.t_cam_left;
  const cv::Vec3d n(R(0, 2), R(1, 2), R(2, 2));
  const double nt = n.dot(t);
  const double sq = board().square_m;
  const int cols = board().inner_corners.width, rows = board().inner_corners.height;
  const cv::Rect2d outline = outline_box(c, pose);
  cv::Rect box;
  {
    const cv::Rect all(0, 0, kImage.width * kSuper, kImage.height * kSuper);
    box = cv::Rect(cv::Point(static_cast<int>((outline.x - 3) * kSuper),
                             static_cast<int>((outline.y - 3) * kSuper)),
                   cv::Point(static_cast<int>((outline.br().x + 4) * kSuper),
                             static_cast<int>((outline.br().y + 4) * kSuper))) &
          all;
  }
  cv::Mat hi(c.rays.size(), CV_8UC1, cv::Scalar(110));  // background
  const cv::Matx33f Rt = cv::Matx33f(R.t());
  const cv::Vec3f tf(t), nf(n);
  const float ntf = static_cast<float>(nt), sqf = static_cast<float>(sq);
  cv::parallel_for_(cv::Range(box.y, box.y + box.height), [&](const cv::Range& range) {
    for (int j = range.start; j < range.end; ++j) {
      const cv::Vec2f* ray = c.rays.ptr<cv::Vec2f>(j);
      uchar* out = hi.ptr<uchar>(j);
      for (int i = box.x; i < box.x + box.width; ++i) {
        const cv::Vec3f d(ray[i][0], ray[i][1], 1.f);
        const float nd = nf.dot(d);
        if (std::abs(nd) < 1e-9f) continue;
        const float s = ntf / nd;
        if (s <= 0.f) continue;
        const cv::Vec3f q = Rt * (s * d - tf);
        const float bx = q[0] / sqf, by = q[1] / sqf;
        if (bx < -2.f || bx > cols + 1.f || by < -2.f || by > rows + 1.f) continue;
        const int ix = static_cast<int>(std::floor(bx)), iy = static_cast<int>(std::floor(by));
        const bool black =
            ix >= -1 && ix <= cols - 1 && iy >= -1 && iy <= rows - 1 && ((ix + iy) & 1) == 0;
        out[i] = black ? 20 : 235;
      }
    }
  });
  cv::Mat lo, f;
  cv::resize(hi, lo, kImage, 0, 0, cv::INTER_AREA);
  lo.convertTo(f, CV_32F);
  if (pose.blurred) cv::GaussianBlur(f, f, cv::Size(0, 0), 1.5);
  cv::Mat noise(f.size(), CV_32F);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 2.0);
  f += noise;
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

// 36 views: 16 pushed into the image corners (two per corner of the left image, one per corner of
// the right and of the IR image), 16 over the FOV at 0.8-2.2 m tilted up to ~40 deg (3 of them
// blurred), and 4 with the board partly outside the left image.
const Rig& rig() {
  static const Rig r = [] {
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
    g.cams = {L, Rr, I};
    const auto r0 = std::chrono::steady_clock::now();
    for (TrueCamera& c : g.cams) build_rays(c);
    g.rays_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - r0).count();

    cv::RNG rng(20261223);
    const double bw = (board().inner_corners.width - 1) * board().square_m;
    const double bh = (board().inner_corners.height - 1) * board().square_m;
    const cv::Matx33d Kinv = L.K.inv();
    for (int k = 0; k < 16; ++k) {
      // Views 0-7 for the left camera's corners, 8-11 the right's, 12-15 the IR camera's.
      const TrueCamera& c = g.cams[k < 8 ? 0 : (k < 12 ? 1 : 2)];
      const int corner = k % 4;
      const double z = rng.uniform(0.9, 1.8);
      const cv::Matx33d R =
          rot(rng.uniform(-30.0, 30.0), rng.uniform(-30.0, 30.0), rng.uniform(-15.0, 15.0));
      g.poses.push_back(place_in_corner(c, R, z, corner % 2 ? 1 : -1, corner / 2 ? 1 : -1, 4.0));
    }
    for (int k = 16; k < 36; ++k) {
      const bool partial = k >= 32;
      const double z = rng.uniform(0.8, 2.2);
      // Board centre at a pixel spread over the image (beyond its edge for the partial views).
      const int m = k - 16;
      const double u = partial ? (k % 2 ? -20.0 : 660.0) : 80.0 + 480.0 * ((m * 7) % 16) / 15.0;
      const double v = partial ? 100.0 + 90.0 * (k - 32) : 70.0 + 340.0 * ((m * 11) % 16) / 15.0;
      const cv::Vec3d centre = z * (Kinv * cv::Vec3d(u, v, 1.0));
      const cv::Matx33d R =
          rot(rng.uniform(-40.0, 40.0), rng.uniform(-40.0, 40.0), rng.uniform(-20.0, 20.0));
      Pose p;
      p.R = R;
      p.t = centre - R * cv::Vec3d(bw / 2, bh / 2, 0);
      p.blurred = !partial && m % 6 == 1;
      g.poses.push_back(p);
      if (partial) g.partial.push_back(view_name(k));
    }
    tc::CornerDetector::Params dp;
    dp.board = board();
    const tc::CornerDetector detect(dp);
    cv::RNG noise(7);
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
  return r;
}

// The IMU on the rig (p_left = R p_imu), and world up in the board frame (the board hung on a wall,
// its y axis pointing down it, leaning back a little).
const cv::Matx33d kLeftImu = rot(2.0, -3.0, 91.0);
const cv::Vec3d kUpInBoard = cv::normalize(cv::Vec3d(0.05, -0.99, 0.08));

const tc::RigResult& solved() {
  static const tc::RigResult r = [] {
    tc::RigParams p;
    p.mono.board = board();
    // An accelerometer reading at rest per view, 0.02 m/s^2 of noise per axis.
    cv::RNG noise(11);
    for (std::size_t k = 0; k < rig().poses.size(); ++k) {
      cv::Vec3d a = kLeftImu.t() * (rig().poses[k].R * kUpInBoard) * 9.80665;
      for (int i = 0; i < 3; ++i) a[i] += noise.gaussian(0.02);
      p.gravity.push_back({view_name(static_cast<int>(k)), a});
    }
    return tc::calibrate_rig(rig().views, p, &rig().images);
  }();
  return r;
}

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

// Partly visible boards are not found, blurred ones are measured as such.
static void check_detections() {
  const Rig& g = rig();
  std::printf("%zu views x 3 cameras: lens maps %.1f s, rendering %.1f s, detection %.1f s\n",
              g.poses.size(), g.rays_s, g.render_s, g.detect_s);
  int found = 0, blurred_flags = 0;
  for (const tc::ViewDetection& v : g.views.at("left")) {
    const bool partial = std::find(g.partial.begin(), g.partial.end(), v.view) != g.partial.end();
    if (partial) {
      EXPECT_FALSE(v.found) << v.view;
    }
    found += v.found ? 1 : 0;
    const bool blurred = g.poses[static_cast<std::size_t>(std::stoi(v.view))].blurred;
    if (v.found) {
      // A Gaussian of sigma 1.5 px widens the 10-90 % edge to ~3.8 px, a sharp edge stays ~1.5-2.5.
      if (blurred) {
        EXPECT_GT(v.edge_width_px, 3.0) << v.view;
      } else {
        EXPECT_LT(v.edge_width_px, 3.0) << v.view;
      }
    }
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
const std::vector<Accuracy>& accuracy() {
  static const std::vector<Accuracy> acc = [] {
    const Rig& g = rig();
    const tc::RigResult& r = solved();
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
          "%s: %zu views, RMS %.3f px, fx %.2f (true %.2f) cx %.2f (%.2f) cy %.2f (%.2f); points "
          "over the "
          "left FOV at 1-5 m (%d): mean %.3f px, max %.3f px; own FOV: mean %.3f px, max %.3f px; "
          "|t - t_true| %.3f mm, rotation %.4f deg; sd fx %.2f cx %.2f cy %.2f px, worst %.1f sd\n",
          c.role.c_str(), a.views, a.rms, m.intrinsics.fx, c.K(0, 0), m.intrinsics.cx, c.K(0, 2),
          m.intrinsics.cy, c.K(1, 2), n, a.mean, a.max, a.own_mean, a.own_max, a.t_err_mm,
          a.rot_err_deg, m.focal_centre_std[1], m.focal_centre_std[2], m.focal_centre_std[3],
          a.sigmas);
      out.push_back(a);
    }
    return out;
  }();
  return acc;
}

}  // namespace

// The gate: what the solve must reach on these renders (36 views, corners 0.05-0.12 px from the
// truth). The intrinsics must agree with the truth within 4 of the standard deviations the solve
// reports (an unbiased solve; a biased renderer, corner order or model would fail it), the pair
// extrinsics within 5 mm / 0.3 deg, the baseline within 1 mm.
// One test case for the rendering and the solve (ctest runs every case in its own process, and
// rendering + detection is the expensive part).
TEST(RigCalibrationSynthetic, DetectsSolvesAndWritesTheRigCloseToTheTruth) {
  check_detections();
  check_calib_yaml();
  const tc::RigResult& r = solved();
  for (const Accuracy& a : accuracy()) {
    EXPECT_GE(a.views, 18u) << a.role;
    EXPECT_LT(a.rms, 0.2) << a.role;
    EXPECT_LT(a.sigmas, 4.0) << a.role;
    EXPECT_LT(a.own_max, 6.0) << a.role;
    EXPECT_LT(a.t_err_mm, 5.0) << a.role;
    EXPECT_LT(a.rot_err_deg, 0.3) << a.role;
  }
  const TrueCamera& R = rig().cams[1];
  EXPECT_NEAR(r.left_right.baseline_m(), cv::norm(R.t_cam_left), 0.001);
  // The board-plane refinement lowers the reprojection error by a third to a half (measured
  // left 0.152 -> 0.081, right 0.126 -> 0.083, ir 0.139 -> 0.075 px).
  for (const auto& [role, rms] : r.refinement_rms_px) {
    std::printf("%s: RMS before the board-plane refinement %.3f px, after %zu rounds %.3f px\n",
                role.c_str(), rms.front(), rms.size() - 1, rms.back());
    EXPECT_LT(rms.back(), 0.8 * rms.front()) << role;
  }
  EXPECT_EQ(r.refinement_rms_px.size(), 3u);
  std::printf("stereo RMS %.3f px, epipolar %.3f px, baseline %.2f mm (true %.2f mm)\n",
              r.left_right.rms_px, r.left_right.epipolar_px, 1000 * r.left_right.baseline_m(),
              1000 * cv::norm(R.t_cam_left));
  EXPECT_LT(r.left_right.epipolar_px, 0.2);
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

// Issue 12's targets: projections within 0.1 px mean / 0.3 px max, baseline within 1 mm,
// rotations within 0.1 deg, for left, right and IR (right -> IR included).
TEST(RigCalibrationSynthetic, MeetsTheIssueTargets) {
  const tc::RigResult& r = solved();
  for (const Accuracy& a : accuracy()) {
    EXPECT_LT(a.mean, 0.1) << a.role;
    EXPECT_LT(a.max, 0.3) << a.role;
    EXPECT_LT(a.own_mean, 0.1) << a.role;
    EXPECT_LT(a.own_max, 0.3) << a.role;
    EXPECT_LT(a.rot_err_deg, 0.1) << a.role;
  }
  const TrueCamera& R = rig().cams[1];
  const TrueCamera& I = rig().cams[2];
  EXPECT_NEAR(r.left_right.baseline_m(), cv::norm(R.t_cam_left), 0.001);
  EXPECT_LT(cv::norm(r.left_right.t - R.t_cam_left), 0.001);
  EXPECT_LT(cv::norm(r.left_ir->t - I.t_cam_left), 0.001);
  // right -> ir from the truth: p_ir = R_il R_rl^T (p_r - t_rl) + t_il.
  const cv::Matx33d R_ir = I.R_cam_left * R.R_cam_left.t();
  const cv::Vec3d t_ir = I.t_cam_left - R_ir * R.t_cam_left;
  EXPECT_LT(cv::norm(r.right_ir->t - t_ir), 0.001);
  EXPECT_LT(angle_deg(r.right_ir->R, R_ir), 0.1);
}

// BoardPlaneRefiner with the true model: the corners land on the truth, a corner the detector put
// 1.5 px off included. Six left views (tilted 25-40 deg, one blurred, one pushed into an image
// corner where the distortion is strongest).
TEST(BoardPlaneRefiner, WithTheTrueModelPutsCornersOnTheTruth) {
  TrueCamera L{"left",
               {520.0, 0, 322.3, 0, 519.2, 241.7, 0, 0, 1},
               {-0.28, 0.09, 0.0008, -0.0005, -0.012},
               cv::Matx33d::eye(),
               {0, 0, 0},
               {}};
  build_rays(L);
  trav::CameraIntrinsics K;
  K.width = kImage.width;
  K.height = kImage.height;
  K.fx = L.K(0, 0);
  K.fy = L.K(1, 1);
  K.cx = L.K(0, 2);
  K.cy = L.K(1, 2);
  for (int i = 0; i < 5; ++i) K.dist[static_cast<std::size_t>(i)] = L.D[i];
  tc::CornerDetector::Params dp;
  dp.board = board();
  const tc::CornerDetector detect(dp);
  tc::BoardPlaneRefiner::Params rp;
  rp.board = board();
  const tc::BoardPlaneRefiner refine(rp);
  const double bw = (board().inner_corners.width - 1) * board().square_m;
  const double bh = (board().inner_corners.height - 1) * board().square_m;
  cv::RNG noise(5);
  double before2 = 0.0, after2 = 0.0;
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
    tc::ViewDetection d = detect(img, view_name(k));
    ASSERT_TRUE(d.found) << k;
    cv::Vec3d rv;
    cv::Rodrigues(p.R, rv);
    std::vector<cv::Point2f> truth;
    cv::projectPoints(board().object_points(), rv, p.t, L.K, L.D, truth);
    // Three corners put 1.5 px off, as the detectors occasionally do on tilted views.
    for (std::size_t i : {0u, 20u, 53u}) d.corners[i] += cv::Point2f(1.2f, -0.9f);
    std::vector<cv::Point2f> c = d.corners;
    EXPECT_EQ(refine(img, K, rv, p.t, c), static_cast<int>(c.size())) << k;
    for (std::size_t i = 0; i < c.size(); ++i) {
      before2 += std::pow(cv::norm(d.corners[i] - truth[i]), 2);
      after2 += std::pow(cv::norm(c[i] - truth[i]), 2);
      // Worst measured 0.23 px, on the boards tilted 30-40 deg (squares foreshortened to ~60 %).
      EXPECT_LT(cv::norm(c[i] - truth[i]), 0.3) << "view " << k << " corner " << i;
    }
    n += static_cast<int>(c.size());
  }
  const double before = std::sqrt(before2 / n), after = std::sqrt(after2 / n);
  std::printf("corners vs truth: detected %.3f px RMS, refined with the true model %.3f px\n",
              before, after);
  // Measured 0.074 px from 0.43 (the remainder: the 4x supersampled render's aliasing and noise).
  EXPECT_LT(after, 0.09);
  EXPECT_LT(after, 0.5 * before);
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
