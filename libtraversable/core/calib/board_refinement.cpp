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
//      a corner whose refined position lies more than max_move_px from the model's prediction
//      keeps its position, and so does one whose patch leaves the image (without the edge fit);
//   4. (Params::edge_fit) from cornerSubPix's position, or from the detected one where the patch
//      leaves the image, a least-squares fit of an X-junction model to the image's own pixels in
//      a window around the corner (EdgeModelFit below).
// Hand-written around OpenCV's pieces because OpenCV has no model-based corner refinement:
// cv::cornerSubPix is a gradient-orthogonality solver (the corner is the point every gradient in
// the window is orthogonal to the ray to), and here it runs on a patch cubic-interpolated from the
// image, whose interpolation smooths and shifts the edges by a few hundredths of a pixel; the fit
// models the pixels as they were recorded instead.
#include <Eigen/Dense>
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

// Step 4: the X-junction model fitted to the raw pixels around one corner.
//
// Geometry. The patch samples of step 2 give, for board offsets (u, v) from the corner's
// predicted position (patch px, board-aligned), their image positions. A cubic polynomial fitted
// to them maps image offsets (x, y) from the predicted image point to (u, v): the local image ->
// board map with the lens's distortion and the board's perspective (a quadratic would leave the
// perspective's third-order term, estimated at a few hundredths of a px at the window's rim on a
// board tilted 50 deg: as much as the corner error sought). The board's two edge lines through the
// corner (uc, vc), turned by small slopes t1, t2 (the first solve's model is not exact), are
//   g1 = (u - uc) - t1 (v - vc) = 0,   g2 = (v - vc) - t2 (u - uc) = 0,
// curved in the image as the map makes them; d_i = g_i / |grad g_i| is the signed distance of a
// pixel to each line in image px (the gradient taken at the window's centre).
//
// Intensity. A blurred straight step across each line: for a Gaussian point spread of sigma px an
// edge's profile is erf(d / (sqrt 2 sigma)), and the chessboard's X is their product (exact for a
// Gaussian blur of two orthogonal edges, point-symmetric about the corner otherwise, so the shape
// error does not move the corner):
//   I(x, y) = a + b erf(d1 k) erf(d2 k) + gx x / L + gy y / L,   k = 1 / (sqrt 2 sigma),
// with the levels a +- b, an illumination gradient (gx, gy) over the window (L its radius in px)
// and sigma fitted. Pixels: OpenCV's convention, pixel (i, j) covers [i - 0.5, i + 0.5] x
// [j - 0.5, j + 0.5] and its value is evaluated at its centre (i, j); the pixel's area average of
// the edge is the edge convolved with a unit box, symmetric about the same point, so it widens the
// fitted sigma (by ~1/12 px^2 of variance) and does not shift the edge.
//
// Solver: Levenberg-Marquardt (Marquardt's diagonal scaling) on the 9 parameters, analytic
// Jacobian, normal equations with Eigen; 200-1000 pixels per corner at 16-40 px per square.

// erf(x) and exp(-x^2) with one exp (Abramowitz & Stegun 7.1.26, |error| < 1.5e-7, i.e. < 4e-5
// grey levels on a chessboard's contrast): the fit's inner loop needs both, and std::erf computes
// its own exponential.
inline double erf_and_gauss(double x, double& g) {
  g = std::exp(-x * x);
  const double t = 1.0 / (1.0 + 0.3275911 * std::abs(x));
  const double y =
      1.0 - t *
                (0.254829592 +
                 t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429)))) *
                g;
  return x < 0.0 ? -y : y;
}

struct FitSample {
  float x, y;  // image offset from the window's origin, px
  float u, v;  // board offset from the corner's predicted position, patch px
  float g;     // grey level
};

struct EdgeFitResult {
  bool ok = false;
  double uc = 0.0, vc = 0.0;  // patch px from the predicted position
  double sigma = 0.0, contrast = 0.0, rms = 0.0;
  cv::Point2d image_shift;  // image px from the start
};

class EdgeModelFit {
 public:
  // p: the (side x side) projected patch samples of one corner, sample (x, y) at board offset
  // (x - centre, y - centre) patch px; (u0, v0) the start (patch px from the centre); w the
  // window's half side (patch px).
  // With `start` (image px), the fit starts there instead of at (u0, v0).
  EdgeFitResult operator()(const cv::Mat& grey_f, const cv::Point2f* p, int side, int centre,
                           double u0, double v0, double w, const cv::Point2f* start = nullptr) {
    EdgeFitResult out;
    const cv::Point2f o = p[centre * side + centre];
    const int reach =
        start != nullptr
            ? centre
            : std::min(centre,
                       static_cast<int>(std::ceil(w + std::max(std::abs(u0), std::abs(v0)))) + 1);
    // The map's scale: the window's radius in image px.
    double L = 0.0;
    for (int c : {0, side - 1}) {
      for (int r : {0, side - 1})
        L = std::max(L, static_cast<double>(cv::norm(p[r * side + c] - o)));
    }
    L = std::max(1.0, L * reach / std::max(1, centre));
    // Cubic image -> board map from the samples within reach (every second one on large patches).
    const int step = reach > 12 ? 2 : 1;
    Eigen::Matrix<double, 10, 10> A = Eigen::Matrix<double, 10, 10>::Zero();
    Eigen::Matrix<double, 10, 2> rhs = Eigen::Matrix<double, 10, 2>::Zero();
    int ns = 0;
    double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
    for (int y = centre - reach; y <= centre + reach; y += step) {
      for (int x = centre - reach; x <= centre + reach; x += step) {
        const cv::Point2f q = p[y * side + x];
        const Eigen::Matrix<double, 10, 1> b = basis((q.x - o.x) / L, (q.y - o.y) / L);
        A.selfadjointView<Eigen::Lower>().rankUpdate(b);
        rhs.col(0) += b * static_cast<double>(x - centre);
        rhs.col(1) += b * static_cast<double>(y - centre);
        ++ns;
        x0 = std::min(x0, static_cast<double>(q.x));
        x1 = std::max(x1, static_cast<double>(q.x));
        y0 = std::min(y0, static_cast<double>(q.y));
        y1 = std::max(y1, static_cast<double>(q.y));
      }
    }
    if (ns < 20) return out;
    const Eigen::LDLT<Eigen::Matrix<double, 10, 10>> ldlt(A);  // reads the lower triangle
    if (ldlt.info() != Eigen::Success) return out;
    const Eigen::Matrix<double, 10, 2> M = ldlt.solve(rhs);
    // Jacobian of the map at the origin (patch px per image px).
    J_ << M(1, 0) / L, M(2, 0) / L, M(1, 1) / L, M(2, 1) / L;
    n1_ = std::hypot(J_(0, 0), J_(0, 1));
    n2_ = std::hypot(J_(1, 0), J_(1, 1));
    if (!(n1_ > 1e-6 && n2_ > 1e-6) || std::abs(J_.determinant()) < 1e-9) return out;
    if (start != nullptr) {
      const Eigen::Matrix<double, 1, 2> uv =
          basis((start->x - o.x) / L, (start->y - o.y) / L).transpose() * M;
      u0 = uv(0);
      v0 = uv(1);
      if (!(std::abs(u0) < 0.5 * centre && std::abs(v0) < 0.5 * centre)) return out;
    }

    // The window's pixels: those whose board offset lies within w of the start.
    samples_.clear();
    const int i0 = std::max(0, static_cast<int>(std::floor(x0))),
              i1 = std::min(grey_f.cols - 1, static_cast<int>(std::ceil(x1)));
    const int j0 = std::max(0, static_cast<int>(std::floor(y0))),
              j1 = std::min(grey_f.rows - 1, static_cast<int>(std::ceil(y1)));
    for (int j = j0; j <= j1; ++j) {
      const float* row = grey_f.ptr<float>(j);
      for (int i = i0; i <= i1; ++i) {
        const double X = i - o.x, Y = j - o.y;
        const Eigen::Matrix<double, 1, 2> uv = basis(X / L, Y / L).transpose() * M;
        if (std::abs(uv(0) - u0) > w || std::abs(uv(1) - v0) > w) continue;
        samples_.push_back({static_cast<float>(X), static_cast<float>(Y), static_cast<float>(uv(0)),
                            static_cast<float>(uv(1)), row[i]});
      }
    }
    if (samples_.size() < 40) return out;
    L_ = L;

    // Start: cornerSubPix's position, straight edges, sigma 1 px, levels by linear least squares.
    Vec9 th = Vec9::Zero();
    th(0) = u0;
    th(1) = v0;
    th(4) = 1.0;
    {
      double s1 = 0, se = 0, see = 0, sg = 0, seg = 0;
      for (const FitSample& q : samples_) {
        const double k = 1.0 / (std::sqrt(2.0) * th(4));
        double g1, g2;
        const double e =
            erf_and_gauss((q.u - u0) / n1_ * k, g1) * erf_and_gauss((q.v - v0) / n2_ * k, g2);
        s1 += 1;
        se += e;
        see += e * e;
        sg += q.g;
        seg += e * q.g;
      }
      const double det = s1 * see - se * se;
      if (!(std::abs(det) > 1e-9)) return out;
      th(5) = (see * sg - se * seg) / det;
      th(6) = (s1 * seg - se * sg) / det;
    }
    // Each trial is evaluated with its normal equations: most steps are accepted.
    Mat9 H, H_trial = Mat9::Zero();
    Vec9 grad, grad_trial = Vec9::Zero();
    double cost = evaluate(th, &H, &grad);
    double lambda = 1e-3;
    bool converged = false;
    for (int it = 0; it < 20 && !converged; ++it) {
      Mat9 Hd = H;
      for (int d = 0; d < 9; ++d) Hd(d, d) += lambda * std::max(H(d, d), 1e-12);
      const Vec9 delta = Hd.ldlt().solve(grad);
      const Vec9 trial = th + delta;
      const double c = trial(4) > 0.1 ? evaluate(trial, &H_trial, &grad_trial) : HUGE_VAL;
      if (c < cost) {
        // 1e-3 patch px (about as much in the image): a tenth of the fit's noise.
        const bool small = std::abs(delta(0)) < 1e-3 && std::abs(delta(1)) < 1e-3;
        th = trial;
        cost = c;
        H = H_trial;
        grad = grad_trial;
        lambda = std::max(1e-7, lambda / 3.0);
        converged = small;
      } else {
        lambda *= 4.0;
        // No step lowers the cost: at the minimum within float precision.
        if (lambda > 1e6) converged = true;
      }
    }
    out.uc = th(0);
    out.vc = th(1);
    out.sigma = th(4);
    out.contrast = 2.0 * std::abs(th(6));
    out.rms = std::sqrt(cost / static_cast<double>(samples_.size()));
    const Eigen::Vector2d shift = J_.inverse() * Eigen::Vector2d(th(0) - u0, th(1) - v0);
    out.image_shift = cv::Point2d(shift(0), shift(1));
    out.ok = converged;
    return out;
  }

 private:
  using Vec9 = Eigen::Matrix<double, 9, 1>;
  using Mat9 = Eigen::Matrix<double, 9, 9>;

  static Eigen::Matrix<double, 10, 1> basis(double X, double Y) {
    Eigen::Matrix<double, 10, 1> b;
    b << 1.0, X, Y, X * X, X * Y, Y * Y, X * X * X, X * X * Y, X * Y * Y, Y * Y * Y;
    return b;
  }

  // Sum of squared residuals at th = (uc, vc, t1, t2, sigma, a, b, gx, gy); with H and grad, also
  // the Gauss-Newton normal equations J^T J and J^T r.
  double evaluate(const Vec9& th, Mat9* H, Vec9* grad) const {
    const double uc = th(0), vc = th(1), t1 = th(2), t2 = th(3), sigma = th(4);
    const double a = th(5), b = th(6), gx = th(7), gy = th(8);
    const double k = 1.0 / (std::sqrt(2.0) * sigma);
    const double c = 2.0 / std::sqrt(CV_PI) * k;
    double cost = 0.0;
    if (H != nullptr) {
      H->setZero();
      grad->setZero();
    }
    Vec9 jr;
    for (const FitSample& q : samples_) {
      const double du = q.u - uc, dv = q.v - vc;
      const double d1 = (du - t1 * dv) / n1_, d2 = (dv - t2 * du) / n2_;
      double G1, G2;
      const double E1 = erf_and_gauss(d1 * k, G1), E2 = erf_and_gauss(d2 * k, G2);
      const double X = q.x / L_, Y = q.y / L_;
      const double r = q.g - (a + b * E1 * E2 + gx * X + gy * Y);
      cost += r * r;
      if (H == nullptr) continue;
      const double f1 = c * G1, f2 = c * G2;            // dE1/dd1, dE2/dd2
      const double A1 = b * E2 * f1, A2 = b * E1 * f2;  // dI/dd1, dI/dd2
      jr << A1 * (-1.0 / n1_) + A2 * (t2 / n2_), A1 * (t1 / n1_) + A2 * (-1.0 / n2_),
          A1 * (-dv / n1_), A2 * (-du / n2_), -(A1 * d1 + A2 * d2) / sigma, 1.0, E1 * E2, X, Y;
      H->selfadjointView<Eigen::Lower>().rankUpdate(jr);
      *grad += jr * r;
    }
    return cost;  // H: its lower triangle, which is what LDLT reads
  }

  std::vector<FitSample> samples_;
  Eigen::Matrix2d J_;
  double n1_ = 1.0, n2_ = 1.0, L_ = 1.0;
};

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
  if (!(fit_window_fraction >= 0.2 && fit_window_fraction <= 0.45)) {
    p.push_back(kv("BoardPlaneRefiner::Params::fit_window_fraction", fit_window_fraction) +
                ": must be in [0.2, 0.45] of a square");
  }
  if (!(max_fit_move_px > 0.0 && max_fit_move_px <= 2.0)) {
    p.push_back(kv("BoardPlaneRefiner::Params::max_fit_move_px", max_fit_move_px) +
                ": must be in (0, 2]");
  }
  return p;
}

BoardPlaneRefiner::BoardPlaneRefiner(Params params) : params_(std::move(params)) {
  throw_if_problems("BoardPlaneRefiner", params_.validate());
}

BoardPlaneRefiner::Stats BoardPlaneRefiner::refine(const cv::Mat& image, const CameraIntrinsics& K,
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
  Stats stats;
  EdgeModelFit fit;
  const double fit_w = params_.fit_window_fraction * s;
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
    // A corner whose patch leaves the image (near the image's edge, where the distortion is
    // strongest and the detectors are least accurate) cannot be resampled, but the edge fit needs
    // no patch: it starts from the detected position and uses the window's pixels in the image.
    const cv::Point2f c0 = corners[k];
    const bool near_edge = !inside && params_.edge_fit && c0.x >= 2.f && c0.y >= 2.f &&
                           c0.x <= grey.cols - 3.f && c0.y <= grey.rows - 3.f;
    if (!inside && !near_edge) continue;
    double u = 0.0, v = 0.0;
    if (inside) {
      cv::remap(grey_f, patch, mapx, mapy, cv::INTER_CUBIC, cv::BORDER_REPLICATE);
      at[0] = cv::Point2f(static_cast<float>(centre), static_cast<float>(centre));
      cv::cornerSubPix(patch, at, cv::Size(half, half), cv::Size(-1, -1), stop);
      if (!(std::abs(at[0].x - centre) < 0.5f * s && std::abs(at[0].y - centre) < 0.5f * s))
        continue;
      u = at[0].x - centre;
      v = at[0].y - centre;
    }
    bool fitted = false;
    if (params_.edge_fit) {
      const EdgeFitResult f = fit(grey_f, p, side, centre, u, v, fit_w, inside ? nullptr : &c0);
      // Rejected: no convergence, a blur or contrast no chessboard edge has, a residual above a
      // tenth of the contrast (not an X-junction: a reflection, an occluder, a wrong model), or a
      // move from cornerSubPix's position beyond what its error can be (from a detected position
      // near the edge, the check against the model's prediction below bounds the move).
      fitted = f.ok && f.sigma > 0.2 && f.sigma < 6.0 && f.contrast > 16.0 &&
               f.rms < 0.1 * f.contrast &&
               (!inside || cv::norm(f.image_shift) <= params_.max_fit_move_px);
      if (fitted) {
        u = f.uc;
        v = f.vc;
      } else {
        ++stats.fit_rejected;
        if (!inside) continue;
      }
    }
    refined[0] = cv::Point3f(static_cast<float>(board[k].x + u * sq / s),
                             static_cast<float>(board[k].y + v * sq / s), 0.f);
    cv::projectPoints(refined, rvec, tvec, Km, D, back);
    // Against the model's prediction (the patch centre), not the detection: a corner the detector
    // put a pixel or two off (it happens on strongly tilted or distorted views) is corrected.
    if (cv::norm(back[0] - p[centre * side + centre]) <= params_.max_move_px) {
      corners[k] = back[0];
      ++stats.moved;
      if (fitted) ++stats.fitted;
    }
  }
  return stats;
}

}  // namespace trav::calibration
