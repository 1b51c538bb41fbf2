// VDisparityGround: the steps are those of the header, one function each in fit():
// compensate_roll -> accumulate_histogram -> find_row_peaks -> choose_line + refine_line ->
// geometry and write_mask. Why the choices:
//  - disparities are split linearly between their two neighbouring bins (weights in 1/16 px), so a
//    row's peak has sub-pixel accuracy without a finer histogram (a noise-free plane would
//    otherwise quantise every row to whole pixels);
//  - RANSAC runs on one peak per row (<= ~900 points), not on every histogram cell: the ground
//    dominates the rows below the horizon, walls and boxes show up as vertical segments (constant
//    disparity) whose slope the plausibility test rejects before counting;
//  - without an IMU roll the line is fitted as if level and the tolerances are then widened by the
//    smear a roll of max_uncompensated_roll_deg would cause across the half-width of the image.
#include "traversable/vdisparity_ground.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include <Eigen/Cholesky>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "mat_util.hpp"
#include "parallel.hpp"
#include "problems.hpp"
#include "rng.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = 180.0 / kPi;
constexpr int kSub = 16;  // sub-bin weight units per pixel

using detail::str;

struct Line {
  double a = 0.0, b = 0.0;
};

// Pitch (rad) and height of a line, through the header's formulas.
bool geometry(const Line& l, const VDisparityGround::Camera& cam, double& pitch, double& height) {
  const double s = l.b + l.a * cam.cy;  // fx B sin(theta) / h
  const double c = l.a * cam.fy;        // fx B cos(theta) / h
  const double r = std::hypot(s, c);
  if (!(l.a > 0.0) || !(r > 0.0)) return false;
  pitch = std::atan2(s, c);
  height = cam.fx * cam.baseline_m / r;
  return std::isfinite(pitch) && std::isfinite(height);
}

bool plausible(const Line& l, const VDisparityGround::Camera& cam,
               const VDisparityGround::Params& p, float imu_pitch_deg) {
  double pitch = 0.0, height = 0.0;
  if (!geometry(l, cam, pitch, height)) return false;
  const double deg = pitch * kDeg;
  if (std::isfinite(imu_pitch_deg) && std::abs(deg - imu_pitch_deg) > p.max_pitch_error_deg)
    return false;
  return deg >= p.min_pitch_deg && deg <= p.max_pitch_deg && height >= p.min_height_m &&
         height <= p.max_height_m;
}

// Disparity tolerance around the line at disparity d for a camera h above the ground: a height
// tolerance where disparity resolves it, a noise floor where it does not (header).
struct Tolerance {
  double px = 0.0, height_m = 0.0, h = 1.0, widen = 0.0;
  double at(double d) const { return std::max(px, d * height_m / h) + widen; }
};

// The inlier score of a line over the row peaks; the tolerance's slope is hoisted out of the loop
// (this runs once per RANSAC hypothesis).
double score_line(const std::vector<float>& v, const std::vector<float>& d,
                  const std::vector<float>& w, double a, double b, const Tolerance& tol) {
  const float fa = static_cast<float>(a), fb = static_cast<float>(b);
  const float px = static_cast<float>(tol.px), slope = static_cast<float>(tol.height_m / tol.h);
  const float widen = static_cast<float>(tol.widen);
  float score = 0.f;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const float r = std::abs(d[i] - (fa * v[i] + fb));
    score += r <= std::max(px, d[i] * slope) + widen ? w[i] : 0.f;
  }
  return score;
}

// Weighted least squares d = a v + b over the peaks flagged in `inl`.
bool refit(const std::vector<float>& v, const std::vector<float>& d, const std::vector<float>& w,
           const std::vector<int>& inl, Line& out) {
  double sw = 0, sv = 0, sd = 0, svv = 0, svd = 0;
  for (int i : inl) {
    sw += w[i];
    sv += w[i] * v[i];
    sd += w[i] * d[i];
    svv += w[i] * v[i] * v[i];
    svd += w[i] * v[i] * d[i];
  }
  const double det = sw * svv - sv * sv;
  if (!(sw > 0.0) || !(std::abs(det) > 1e-9 * sw * sw)) return false;
  out.a = (sw * svd - sv * sd) / det;
  out.b = (sd - out.a * sv) / sw;
  return true;
}

double collect_inliers(const std::vector<float>& v, const std::vector<float>& d,
                       const std::vector<float>& w, const Line& l, const Tolerance& tol,
                       std::vector<int>* inl) {
  if (inl) inl->clear();
  double score = 0.0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double r = std::abs(d[i] - (l.a * v[i] + l.b));
    if (r <= tol.at(d[i])) {
      score += w[i];
      if (inl) inl->push_back(static_cast<int>(i));
    }
  }
  return score;
}

}  // namespace

std::vector<std::string> VDisparityGround::Params::validate() const {
  std::vector<std::string> problems;
  const std::string p = "VDisparityGround::Params::";
  auto need = [&](bool ok, const std::string& field, double value, const std::string& rule) {
    if (!ok) problems.push_back(p + field + " = " + str(value) + ": must be " + rule);
  };
  need(max_disparity >= 8 && max_disparity <= 512, "max_disparity", max_disparity, "in [8, 512]");
  need(max_uncompensated_roll_deg >= 0.f && max_uncompensated_roll_deg <= 45.f,
       "max_uncompensated_roll_deg", max_uncompensated_roll_deg, "in [0, 45]");
  need(max_roll_deg >= 0.f && max_roll_deg <= 60.f, "max_roll_deg", max_roll_deg, "in [0, 60]");
  need(min_row_support >= 1 && min_row_support <= 100000, "min_row_support", min_row_support,
       "in [1, 100000]");
  need(min_row_fraction > 0.f && min_row_fraction <= 1.f, "min_row_fraction", min_row_fraction,
       "in (0, 1]");
  need(inlier_tol_px > 0.f && inlier_tol_px <= 20.f, "inlier_tol_px", inlier_tol_px, "in (0, 20]");
  need(inlier_height_tol_m > 0.f && inlier_height_tol_m <= 1.f, "inlier_height_tol_m",
       inlier_height_tol_m, "in (0, 1]");
  need(mask_tol_px > 0.f && mask_tol_px <= 20.f, "mask_tol_px", mask_tol_px, "in (0, 20]");
  need(mask_height_tol_m > 0.f && mask_height_tol_m <= 1.f, "mask_height_tol_m", mask_height_tol_m,
       "in (0, 1]");
  need(max_pitch_error_deg > 0.f && max_pitch_error_deg <= 45.f, "max_pitch_error_deg",
       max_pitch_error_deg, "in (0, 45]");
  need(ransac_iterations >= 1 && ransac_iterations <= 100000, "ransac_iterations",
       ransac_iterations, "in [1, 100000]");
  need(min_inlier_rows >= 2 && min_inlier_rows <= 10000, "min_inlier_rows", min_inlier_rows,
       "in [2, 10000]");
  need(min_pitch_deg >= -30.f && min_pitch_deg < max_pitch_deg, "min_pitch_deg", min_pitch_deg,
       ">= -30 and < max_pitch_deg");
  need(max_pitch_deg <= 89.f, "max_pitch_deg", max_pitch_deg, "<= 89");
  need(min_height_m > 0.f && min_height_m < max_height_m, "min_height_m", min_height_m,
       "> 0 and < max_height_m");
  need(max_height_m <= 10.f, "max_height_m", max_height_m, "<= 10");
  need(min_slope_change_deg > 0.f && min_slope_change_deg <= 45.f, "min_slope_change_deg",
       min_slope_change_deg, "in (0, 45]");
  need(max_slope_change_deg >= min_slope_change_deg && max_slope_change_deg <= 45.f,
       "max_slope_change_deg", max_slope_change_deg, "in [min_slope_change_deg, 45]");
  need(num_threads >= 1 && num_threads <= 2, "num_threads", num_threads, "1 or 2");
  return problems;
}

VDisparityGround::VDisparityGround(Params params) : params_(params) {
  throw_if_problems("VDisparityGround", params_.validate());
}

int VDisparityGround::row_offset(int image_width, int image_height) const {
  const double r = params_.max_roll_deg / kDeg;
  return static_cast<int>(std::ceil(0.5 * image_width * std::sin(r) +
                                    0.5 * image_height * (1.0 - std::cos(r)))) +
         2;
}

struct VDisparityGround::Workspace::Buffers {
  cv::Mat nan_disparity, rotated, rotation;  ///< Rotate mode
  cv::Mat histogram;                         ///< CV_32SC1 (rows x max_disparity) + per-thread parts
  std::vector<float> peak_row, peak_d, peak_w;
  std::vector<int> inliers;
  std::vector<float> seg_row, seg_d, seg_w;  ///< piecewise: the peaks the main line left out
  std::vector<int> seg_inliers;
  std::vector<int> part[2];  ///< piecewise: the row peaks of each segment
  cv::Mat hough_image;
  std::vector<cv::Vec3f> hough_lines;
};

VDisparityGround::Workspace::Workspace() : buffers(std::make_unique<Buffers>()) {}
VDisparityGround::Workspace::~Workspace() = default;
VDisparityGround::Workspace::Workspace(Workspace&&) noexcept = default;
VDisparityGround::Workspace& VDisparityGround::Workspace::operator=(Workspace&&) noexcept = default;
const cv::Mat& VDisparityGround::Workspace::rotated() const { return buffers->rotated; }
const cv::Mat& VDisparityGround::Workspace::hough_image() const { return buffers->hough_image; }

namespace {
template <typename E, std::size_t N>
const char* enum_name(E v, const std::array<const char*, N>& names) {
  const auto i = static_cast<std::size_t>(v);
  return i < N ? names[i] : "?";
}
template <typename E, std::size_t N>
bool enum_value(const std::string& text, E& out, const std::array<const char*, N>& names) {
  for (std::size_t i = 0; i < N; ++i) {
    if (text == names[i]) {
      out = static_cast<E>(i);
      return true;
    }
  }
  return false;
}
constexpr std::array<const char*, 2> kRollNames{"exact", "rotate"};
constexpr std::array<const char*, 2> kFitNames{"ransac", "hough"};
constexpr std::array<const char*, 3> kNoRollNames{"estimate", "widen", "refuse"};
}  // namespace

const char* to_string(VDisparityGround::RollCompensation v) { return enum_name(v, kRollNames); }
const char* to_string(VDisparityGround::LineFit v) { return enum_name(v, kFitNames); }
const char* to_string(VDisparityGround::NoRollPolicy v) { return enum_name(v, kNoRollNames); }
bool from_string(const std::string& text, VDisparityGround::RollCompensation& out) {
  return enum_value(text, out, kRollNames);
}
bool from_string(const std::string& text, VDisparityGround::LineFit& out) {
  return enum_value(text, out, kFitNames);
}
bool from_string(const std::string& text, VDisparityGround::NoRollPolicy& out) {
  return enum_value(text, out, kNoRollNames);
}

void VDisparityGround::operator()(const Input& in, Workspace& ws, Result& out) const {
  const Params& p = params_;
  const cv::Mat& disp = in.disparity;
  const Camera& cam = in.camera;
  if (!disp.empty() && disp.type() != CV_32FC1)
    throw InputError("VDisparityGround: disparity must be CV_32FC1, got type " + str(disp.type()));
  if (!(cam.fx > 0.0 && cam.fy > 0.0 && cam.baseline_m > 0.0) || !std::isfinite(cam.cx) ||
      !std::isfinite(cam.cy))
    throw InputError(
        "VDisparityGround: camera needs fx, fy, baseline > 0 and a finite principal point");

  out.roll_compensated = std::isfinite(in.roll_deg);
  out.roll_estimated = false;
  if (out.roll_compensated) {
    fit(in, std::clamp(in.roll_deg, -p.max_roll_deg, p.max_roll_deg), false, ws, out);
    return;
  }
  switch (p.no_roll) {
    case NoRollPolicy::Refuse:
      fit(in, 0.f, false, ws, out);  // for the mask buffer and the counts; then refused
      if (!disp.empty()) detail::zero(out.ground_mask);
      out.ground_px = 0;
      out.status = Status::NoImu;
      out.reason = "no IMU roll: v-disparity without roll compensation refused";
      return;
    case NoRollPolicy::Widen:
      fit(in, 0.f, true, ws, out);
      return;
    case NoRollPolicy::Estimate:
      break;
  }
  // Estimate: fit as if level with the strict tolerances, then the plane d = alpha u + beta v + c
  // through the ground pixels found; with the roll phi, d = a (fy/fx) sin(phi) u + a cos(phi) v +
  // ..., so tan(phi) = alpha fx / (beta fy). Refit at that roll (clamped to
  // max_uncompensated_roll_deg).
  fit(in, 0.f, false, ws, out);
  if (out.status != Status::Ok) return;
  double s[6] = {0, 0, 0, 0, 0, 0}, t[3] = {0, 0, 0};  // normal equations of [u v 1] x = d
  for (int v = 0; v < disp.rows; v += 2) {
    const float* row = disp.ptr<float>(v);
    const std::uint8_t* m = out.ground_mask.ptr<std::uint8_t>(v);
    for (int u = 0; u < disp.cols; u += 2) {
      if (m[u] == 0) continue;
      const double d = row[u];
      s[0] += double(u) * u;
      s[1] += double(u) * v;
      s[2] += u;
      s[3] += double(v) * v;
      s[4] += v;
      s[5] += 1.0;
      t[0] += u * d;
      t[1] += v * d;
      t[2] += d;
    }
  }
  Eigen::Matrix3d A;
  A << s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5];
  const Eigen::Vector3d x = A.ldlt().solve(Eigen::Vector3d(t[0], t[1], t[2]));
  if (!x.allFinite() || !(x[1] > 0.0)) return;  // keep the level fit
  const float phi = static_cast<float>(std::atan2(x[0] * cam.fx, x[1] * cam.fy) * kDeg);
  fit(in, std::clamp(phi, -p.max_uncompensated_roll_deg, p.max_uncompensated_roll_deg), false, ws,
      out);
  out.roll_compensated = false;
  out.roll_estimated = true;
  if (out.status == Status::Ok) out.reason = "no IMU: roll estimated from the ground's disparity";
}

namespace {

using Params = VDisparityGround::Params;
using Camera = VDisparityGround::Camera;
using Workspace = VDisparityGround::Workspace::Buffers;

// 1. Rotate mode: resample the image first (the paper's way), then accumulate it as if level.
// Returns the image to accumulate; remap_rows is false when it is already rotated.
const cv::Mat& compensate_roll(const Params& p, const cv::Mat& disp, const Camera& cam, float roll,
                               double sr, double cr, Workspace& ws, bool& remap_rows) {
  remap_rows = true;
  if (p.roll_compensation != VDisparityGround::RollCompensation::Rotate || roll == 0.f) return disp;
  const int W = disp.cols, H = disp.rows;
  ws.nan_disparity.create(disp.size(), CV_32FC1);
  for (int v = 0; v < H; ++v) {
    const float* s = disp.ptr<float>(v);
    float* d = ws.nan_disparity.ptr<float>(v);
    for (int u = 0; u < W; ++u) d[u] = s[u] > 0.f ? s[u] : std::numeric_limits<float>::quiet_NaN();
  }
  // dst(u', v') = src(u, v) with v' - cy = sin(roll) (u - cx) + cos(roll) (v - cy): a rotation by
  // -roll in OpenCV's angle convention (counter-clockwise as displayed, y down).
  ws.rotation.create(2, 3, CV_64FC1);
  cv::Mat& M = ws.rotation;
  M.at<double>(0, 0) = cr;
  M.at<double>(0, 1) = -sr;
  M.at<double>(0, 2) = cam.cx - cr * cam.cx + sr * cam.cy;
  M.at<double>(1, 0) = sr;
  M.at<double>(1, 1) = cr;
  M.at<double>(1, 2) = cam.cy - sr * cam.cx - cr * cam.cy;
  cv::warpAffine(ws.nan_disparity, ws.rotated, ws.rotation, disp.size(), cv::INTER_CUBIC,
                 cv::BORDER_CONSTANT, cv::Scalar(std::numeric_limits<double>::quiet_NaN()));
  remap_rows = false;
  return ws.rotated;
}

// 2. Histogram (per-thread parts, summed in a fixed order) of `src`, each pixel's row remapped by
// v' = cy + ky (v - cy) - kx (cx - u) + offset. Returns the valid pixels counted.
// Hand-written rather than cv::calcHist: the row of each pixel is remapped by the roll, which no
// OpenCV histogram call can do without a remapped image (that is the Rotate mode).
int accumulate_histogram(const Params& p, const cv::Mat& src, const Camera& cam, int offset,
                         double kx, double ky, Workspace& ws) {
  const int W = src.cols, H = src.rows;
  const int rows = H + 2 * offset;
  const int D = p.max_disparity;
  const int parts = p.num_threads;
  ws.histogram.create(rows * parts, D, CV_32SC1);
  detail::zero(ws.histogram);
  std::array<int, 2> valid_part{0, 0};
  const float qmax = static_cast<float>((D - 1) * kSub);
  auto accumulate = [&](int part, int v0, int v1) {
    std::int32_t* hist = ws.histogram.ptr<std::int32_t>(part * rows);
    int valid = 0;
    for (int v = v0; v < v1; ++v) {
      const float* row = src.ptr<float>(v);
      // v' + offset in 16.16 fixed point for u = 0 (+0.5 to round by truncation); += kx per column.
      const double v0r = cam.cy + ky * (v - cam.cy) - kx * cam.cx + offset + 0.5;
      std::int64_t r_fp = static_cast<std::int64_t>(std::floor(v0r * 65536.0));
      const std::int64_t step_fp = static_cast<std::int64_t>(std::llround(kx * 65536.0));
      for (int u = 0; u < W; ++u, r_fp += step_fp) {
        // One conversion gives bin and sub-bin: q = d in 1/16 px; NaN and d <= 0 fail the test.
        const float qd = row[u] * static_cast<float>(kSub);
        if (!(qd > 0.f && qd < qmax)) continue;
        const std::int64_t r = r_fp >> 16;
        if (static_cast<std::uint64_t>(r) >= static_cast<std::uint64_t>(rows)) continue;
        const int q = static_cast<int>(qd + 0.5f);
        std::int32_t* cell = hist + r * D + (q >> 4);
        cell[0] += kSub - (q & (kSub - 1));
        cell[1] += q & (kSub - 1);
        ++valid;
      }
    }
    valid_part[part] = valid;
  };
  if (parts == 1) {
    accumulate(0, 0, H);
  } else {
    detail::two_tasks(2, [&](int part) { accumulate(part, part * H / 2, (part + 1) * H / 2); });
    std::int32_t* a = ws.histogram.ptr<std::int32_t>(0);
    const std::int32_t* b = ws.histogram.ptr<std::int32_t>(rows);
    for (std::size_t i = 0, n = static_cast<std::size_t>(rows) * D; i < n; ++i) a[i] += b[i];
  }
  return valid_part[0] + valid_part[1];
}

// 3. Row peaks: per histogram row the dominant disparity (sub-bin centroid of the best bin and its
// larger neighbour) when it has enough support; into ws.peak_row / peak_d / peak_w.
void find_row_peaks(const Params& p, int rows, int offset, Workspace& ws) {
  const int D = p.max_disparity;
  ws.peak_row.clear();
  ws.peak_d.clear();
  ws.peak_w.clear();
  for (int r = 0; r < rows; ++r) {
    const std::int32_t* h = ws.histogram.ptr<std::int32_t>(0) + static_cast<std::size_t>(r) * D;
    long total = 0;
    int best = 1;
    for (int b = 1; b < D; ++b) {  // bin 0 (d < 1 px): the far field, no ground slope there
      total += h[b];
      if (h[b] > h[best]) best = b;
    }
    // Each disparity is split between the two bins around it, so a row of one disparity fills the
    // best bin and one neighbour: the centroid of that pair is exact, and what lies on the other
    // side (the foot of a wall or a box, whose pixels in the row are nearer) does not pull it.
    const int left = best > 1 ? h[best - 1] : -1, right = best + 1 < D ? h[best + 1] : -1;
    const int lo = right >= left ? best : best - 1, hi = right >= left ? best + 1 : best;
    long support = 0;
    double moment = 0.0;
    for (int b = lo; b <= hi; ++b) {
      support += h[b];
      moment += static_cast<double>(b) * h[b];
    }
    if (support < static_cast<long>(p.min_row_support) * kSub ||
        static_cast<double>(support) < p.min_row_fraction * static_cast<double>(total))
      continue;
    ws.peak_row.push_back(static_cast<float>(r - offset));
    ws.peak_d.push_back(static_cast<float>(moment / support));
    ws.peak_w.push_back(static_cast<float>(support) / kSub);
  }
}

double line_height(const Line& l, const Camera& cam) {
  double pitch = 0.0, height = 1.0;
  geometry(l, cam, pitch, height);
  return height;
}

// 4a. The ground line through the row peaks: RANSAC (best inlier score of plausible two-row
// hypotheses) or the first plausible Hough line of the thresholded histogram. Returns its score,
// <= 0 when there is none.
double choose_line(const Params& p, const Camera& cam, float imu_pitch, int rows, int offset,
                   Workspace& ws, Tolerance& tol, Line& best) {
  const int n = static_cast<int>(ws.peak_row.size());
  const int D = p.max_disparity;
  double best_score = -1.0;
  if (p.fit == VDisparityGround::LineFit::Ransac) {
    detail::SplitMix64 rng{p.seed};
    for (int it = 0; it < p.ransac_iterations; ++it) {
      const int i = static_cast<int>(rng.below(static_cast<std::uint32_t>(n)));
      const int j = static_cast<int>(rng.below(static_cast<std::uint32_t>(n)));
      const double dv = ws.peak_row[j] - ws.peak_row[i];
      if (std::abs(dv) < 10.0) continue;
      Line l;
      l.a = (ws.peak_d[j] - ws.peak_d[i]) / dv;
      l.b = ws.peak_d[i] - l.a * ws.peak_row[i];
      if (!plausible(l, cam, p, imu_pitch)) continue;
      tol.h = line_height(l, cam);
      const double score = score_line(ws.peak_row, ws.peak_d, ws.peak_w, l.a, l.b, tol);
      if (score > best_score) {
        best_score = score;
        best = l;
      }
    }
    return best_score;
  }
  // The thresholded histogram as an image: columns = disparity, rows = histogram rows.
  ws.hough_image.create(rows, D, CV_8UC1);
  for (int r = 0; r < rows; ++r) {
    const std::int32_t* h = ws.histogram.ptr<std::int32_t>(0) + static_cast<std::size_t>(r) * D;
    std::uint8_t* o = ws.hough_image.ptr<std::uint8_t>(r);
    for (int b = 0; b < D; ++b) o[b] = h[b] >= p.min_row_support * kSub ? 255 : 0;
  }
  cv::HoughLines(ws.hough_image, ws.hough_lines, 1.0, kPi / 720.0, p.min_inlier_rows);
  for (const cv::Vec3f& hl : ws.hough_lines) {  // sorted by votes, most first
    const double rho = hl[0], t = hl[1];
    if (std::abs(std::cos(t)) < 1e-6) continue;
    // x cos t + y sin t = rho with x = disparity, y = histogram row = v' + offset.
    Line l;
    l.a = -std::tan(t);
    l.b = rho / std::cos(t) - offset * std::tan(t);
    if (!plausible(l, cam, p, imu_pitch)) continue;
    best = l;
    tol.h = line_height(l, cam);
    best_score = collect_inliers(ws.peak_row, ws.peak_d, ws.peak_w, l, tol, nullptr);
    break;
  }
  return best_score;
}

// 4b. Least-squares refits on the inlier rows; without roll the tolerance widens by the smear a
// roll of max_uncompensated_roll_deg causes across the half-width. Leaves the final inliers in
// ws.inliers.
void refine_line(const Params& p, const Camera& cam, float imu_pitch, int W, bool widen,
                 Workspace& ws, Tolerance& tol, Line& best) {
  for (int k = 0; k < 3; ++k) {
    tol.h = line_height(best, cam);
    collect_inliers(ws.peak_row, ws.peak_d, ws.peak_w, best, tol, &ws.inliers);
    Line l;
    if (static_cast<int>(ws.inliers.size()) < 2 ||
        !refit(ws.peak_row, ws.peak_d, ws.peak_w, ws.inliers, l))
      break;
    if (!plausible(l, cam, p, imu_pitch)) break;
    best = l;
    if (widen) tol.widen = best.a * 0.5 * W * std::tan(p.max_uncompensated_roll_deg / kDeg);
  }
  tol.h = line_height(best, cam);
  collect_inliers(ws.peak_row, ws.peak_d, ws.peak_w, best, tol, &ws.inliers);
}

// 5. The ground mask (in the original, unrotated image: rows are always remapped exactly here) of
// the pixels within mask_tol of the line. Returns the ground pixels.
int write_mask(const Params& p, const cv::Mat& disp, const Camera& cam, const Line& best,
               const Tolerance& mask_tol, double sr, double cr, cv::Mat& mask) {
  const int W = disp.cols, H = disp.rows;
  const double mx = sr * cam.fy / cam.fx, my = cr;
  std::array<int, 2> ground_part{0, 0};
  // Branch-free per row (the compiler vectorises it): expected disparity e = a v' + b with v'
  // linear in u, tolerance max(px, e * tau / h) + widen.
  const float fa = static_cast<float>(best.a), fb = static_cast<float>(best.b);
  const float tpx = static_cast<float>(mask_tol.px),
              tslope = static_cast<float>(mask_tol.height_m / mask_tol.h);
  const float twiden = static_cast<float>(mask_tol.widen);
  auto mask_rows = [&](int part, int v0, int v1) {
    for (int v = v0; v < v1; ++v) {
      const float* row = disp.ptr<float>(v);
      std::uint8_t* m = mask.ptr<std::uint8_t>(v);
      const float e0 = fa * static_cast<float>(cam.cy + my * (v - cam.cy) - mx * cam.cx) + fb;
      const float de = fa * static_cast<float>(mx);
      int u = 0;
#if CV_SIMD128
      // 16 pixels a step with OpenCV's universal intrinsics (GCC does not vectorise the mixed
      // float-compare / byte-store loop below on its own).
      const cv::v_float32x4 vzero = cv::v_setzero_f32(), vtpx = cv::v_setall_f32(tpx),
                            vslope = cv::v_setall_f32(tslope), vwiden = cv::v_setall_f32(twiden),
                            vde4 = cv::v_setall_f32(4.f * de);
      const float lane[4] = {0.f, 1.f, 2.f, 3.f};
      for (; u + 16 <= W; u += 16) {
        cv::v_float32x4 e = cv::v_setall_f32(e0 + de * static_cast<float>(u)) +
                            cv::v_load(lane) * cv::v_setall_f32(de);
        cv::v_uint32x4 g[4];
        for (int k = 0; k < 4; ++k) {
          const cv::v_float32x4 d = cv::v_load(row + u + 4 * k);
          const cv::v_float32x4 tol_u = cv::v_max(vtpx, e * vslope) + vwiden;
          const cv::v_float32x4 ok = (d > vzero) & (e > vzero) & (cv::v_abs(d - e) <= tol_u);
          g[k] = cv::v_reinterpret_as_u32(ok);
          e = e + vde4;
        }
        cv::v_store(m + u, cv::v_pack(cv::v_pack(g[0], g[1]), cv::v_pack(g[2], g[3])));
      }
#endif
      for (; u < W; ++u) {
        const float d = row[u];
        const float e = e0 + de * static_cast<float>(u);
        const float tol_u = std::max(tpx, e * tslope) + twiden;
        m[u] = d > 0.f && e > 0.f && std::abs(d - e) <= tol_u ? 255 : 0;
      }
    }
    const int count = cv::countNonZero(mask.rowRange(v0, v1));
    ground_part[part] = count;
  };
  if (p.num_threads == 1) {
    mask_rows(0, 0, H);
  } else {
    detail::two_tasks(2, [&](int part) { mask_rows(part, part * H / 2, (part + 1) * H / 2); });
  }
  return ground_part[0] + ground_part[1];
}

// 4c. Piecewise: a second line through the peaks the main line left out on one side (beyond its
// farthest inlier row, or below its nearest), kept when the two lines meet between the segments
// (a continuous ground, not a kerb or a step) and the slope change is in [min, max]. `near` and
// `far` are the segments below and above the break row.
struct Segments {
  Line near, far;
  double break_row = 0.0, slope_change_deg = 0.0;
  int near_inliers = 0, far_inliers = 0;
};
bool second_segment(const Params& p, const Camera& cam, float imu_pitch, int W, int rows,
                    int offset, bool widen, Workspace& ws, const Tolerance& tol0, const Line& first,
                    Segments& out) {
  const int n = static_cast<int>(ws.peak_row.size());
  if (ws.inliers.empty()) return false;
  float vmin = ws.peak_row[static_cast<std::size_t>(ws.inliers.front())], vmax = vmin;
  for (const int i : ws.inliers) {
    vmin = std::min(vmin, ws.peak_row[static_cast<std::size_t>(i)]);
    vmax = std::max(vmax, ws.peak_row[static_cast<std::size_t>(i)]);
  }
  const int min_rows = std::max(8, p.min_inlier_rows / 2);
  constexpr double kGapRows = 15.0;  // the segments may leave this many rows between them
  Params p2 = p;
  p2.fit = VDisparityGround::LineFit::Ransac;  // a Hough line of the histogram is the main line
  bool found = false;
  double best_score = 0.0;
  for (const bool beyond : {true, false}) {
    ws.seg_row.clear();
    ws.seg_d.clear();
    ws.seg_w.clear();
    std::size_t k = 0;  // ws.inliers is ascending
    for (int i = 0; i < n; ++i) {
      if (k < ws.inliers.size() && ws.inliers[k] == i) {
        ++k;
        continue;
      }
      const float v = ws.peak_row[static_cast<std::size_t>(i)];
      if (beyond ? v >= vmin : v <= vmax) continue;
      ws.seg_row.push_back(v);
      ws.seg_d.push_back(ws.peak_d[static_cast<std::size_t>(i)]);
      ws.seg_w.push_back(ws.peak_w[static_cast<std::size_t>(i)]);
    }
    if (static_cast<int>(ws.seg_row.size()) < min_rows) continue;
    // The RANSAC and refit steps work on ws.peak_* and ws.inliers: lend them the segment's peaks.
    std::swap(ws.peak_row, ws.seg_row);
    std::swap(ws.peak_d, ws.seg_d);
    std::swap(ws.peak_w, ws.seg_w);
    std::swap(ws.inliers, ws.seg_inliers);
    Tolerance tol = tol0;
    Line l;
    const float no_pitch = std::numeric_limits<float>::quiet_NaN();
    int count = 0;
    if (choose_line(p2, cam, no_pitch, rows, offset, ws, tol, l) > 0.0) {
      refine_line(p2, cam, no_pitch, W, widen, ws, tol, l);
      count = static_cast<int>(ws.inliers.size());
    }
    std::swap(ws.peak_row, ws.seg_row);
    std::swap(ws.peak_d, ws.seg_d);
    std::swap(ws.peak_w, ws.seg_w);
    std::swap(ws.inliers, ws.seg_inliers);
    if (count < min_rows || std::abs(l.a - first.a) < 1e-9) continue;
    // The main line took the rows next to the break that are within its tolerance: share every
    // row peak between the two lines by the smaller residual (in tolerances) and refit both, a few
    // times, so that the break settles where the lines meet.
    Line lines[2] = {first, l};  // [0] main, [1] second
    for (int it = 0; it < 4; ++it) {
      Tolerance t[2] = {tol0, tol0};
      t[0].h = line_height(lines[0], cam);
      t[1].h = line_height(lines[1], cam);
      ws.part[0].clear();
      ws.part[1].clear();
      for (int i = 0; i < n; ++i) {
        const double v = ws.peak_row[static_cast<std::size_t>(i)];
        const double d = ws.peak_d[static_cast<std::size_t>(i)];
        const double r0 = std::abs(d - (lines[0].a * v + lines[0].b)) / t[0].at(d);
        const double r1 = std::abs(d - (lines[1].a * v + lines[1].b)) / t[1].at(d);
        if (r0 <= 1.0 || r1 <= 1.0) ws.part[r1 < r0 ? 1 : 0].push_back(i);
      }
      Line refitted[2];
      if (!refit(ws.peak_row, ws.peak_d, ws.peak_w, ws.part[0], refitted[0]) ||
          !refit(ws.peak_row, ws.peak_d, ws.peak_w, ws.part[1], refitted[1]))
        break;
      lines[0] = refitted[0];
      lines[1] = refitted[1];
    }
    if (static_cast<int>(ws.part[0].size()) < min_rows ||
        static_cast<int>(ws.part[1].size()) < min_rows || std::abs(lines[0].a - lines[1].a) < 1e-9)
      continue;
    auto row_range = [&](const std::vector<int>& idx, float& lo, float& hi) {
      lo = hi = ws.peak_row[static_cast<std::size_t>(idx.front())];
      for (const int i : idx) {
        lo = std::min(lo, ws.peak_row[static_cast<std::size_t>(i)]);
        hi = std::max(hi, ws.peak_row[static_cast<std::size_t>(i)]);
      }
    };
    const int ni = beyond ? 0 : 1, fi = 1 - ni;  // near = below the break (larger rows)
    const Line& near = lines[ni];
    const Line& far = lines[fi];
    if (!plausible(near, cam, p, imu_pitch)) continue;
    double pn = 0.0, pf = 0.0, hh = 0.0;
    if (!geometry(near, cam, pn, hh) || !geometry(far, cam, pf, hh)) continue;
    const double change = (pf - pn) * kDeg;
    if (std::abs(change) < p.min_slope_change_deg || std::abs(change) > p.max_slope_change_deg)
      continue;
    // Continuity: the lines meet between the far segment's nearest row and the near one's
    // farthest (a kerb or a step leaves two parallel lines, or lines that meet elsewhere).
    float near_lo = 0.f, near_hi = 0.f, far_lo = 0.f, far_hi = 0.f;
    row_range(ws.part[ni], near_lo, near_hi);
    row_range(ws.part[fi], far_lo, far_hi);
    const double vb = (far.b - near.b) / (near.a - far.a);
    if (!(vb >= far_hi - kGapRows && vb <= near_lo + kGapRows)) continue;
    if (!(near.a * vb + near.b > 0.0)) continue;
    const double score =
        static_cast<double>(ws.part[0].size()) + static_cast<double>(ws.part[1].size());
    if (found && score <= best_score) continue;
    found = true;
    best_score = score;
    out.near = near;
    out.far = far;
    out.break_row = vb;
    out.slope_change_deg = change;
    out.far_inliers = static_cast<int>(ws.part[fi].size());
    out.near_inliers = static_cast<int>(ws.part[ni].size());
  }
  return found;
}

// 5'. The mask of two segments: each pixel against the segment of its compensated row (scalar:
// only piecewise frames with a kept second segment take this path).
int write_mask_two(const cv::Mat& disp, const Camera& cam, const Segments& seg,
                   const Tolerance& near_tol, const Tolerance& far_tol, double sr, double cr,
                   cv::Mat& mask) {
  const double mx = sr * cam.fy / cam.fx, my = cr;
  int count = 0;
  for (int v = 0; v < disp.rows; ++v) {
    const float* row = disp.ptr<float>(v);
    std::uint8_t* m = mask.ptr<std::uint8_t>(v);
    const double v0 = cam.cy + my * (v - cam.cy) - mx * cam.cx;
    for (int u = 0; u < disp.cols; ++u) {
      const double vr = v0 + mx * u;
      const bool near = vr >= seg.break_row;
      const Line& l = near ? seg.near : seg.far;
      const double e = l.a * vr + l.b;
      const float d = row[u];
      const bool in = d > 0.f && e > 0.0 && std::abs(d - e) <= (near ? near_tol : far_tol).at(e);
      m[u] = in ? 255 : 0;
      count += in ? 1 : 0;
    }
  }
  return count;
}

}  // namespace

void VDisparityGround::fit(const Input& in, float roll, bool widen, Workspace& workspace,
                           Result& out) const {
  Workspace::Buffers& ws = *workspace.buffers;
  const Params& p = params_;
  const cv::Mat& disp = in.disparity;
  const Camera& cam = in.camera;
  out.status = Status::NotReady;
  out.reason = "";
  out.rows_with_peak = out.inlier_rows = out.valid_px = out.ground_px = 0;
  out.slope = out.intercept = out.pitch_deg = out.camera_height_m = out.horizon_row = 0.f;
  out.normal_camera = Eigen::Vector3f::UnitY();
  out.segments = 1;
  out.break_row = std::numeric_limits<float>::quiet_NaN();
  out.far_slope = out.far_intercept = out.slope_change_deg = 0.f;
  if (disp.empty()) {
    out.ground_mask.release();
    out.status = Status::InsufficientDepth;
    out.reason = "empty disparity";
    return;
  }
  out.ground_mask.create(disp.size(), CV_8UC1);
  detail::zero(out.ground_mask);
  out.roll_deg = roll;
  const double sr = std::sin(roll / kDeg), cr = std::cos(roll / kDeg);
  const int W = disp.cols, H = disp.rows;
  const int offset = row_offset(W, H);
  const int rows = H + 2 * offset;

  // 1-2. Roll compensation and the histogram.
  bool remap_rows = true;
  const cv::Mat& src = compensate_roll(p, disp, cam, roll, sr, cr, ws, remap_rows);
  const double kx = remap_rows ? sr * cam.fy / cam.fx : 0.0;
  const double ky = remap_rows ? cr : 1.0;
  out.valid_px = accumulate_histogram(p, src, cam, offset, kx, ky, ws);
  if (out.valid_px < std::max(1000, W * H / 100)) {
    out.status = Status::InsufficientDepth;
    out.reason = "too few valid disparities";
    return;
  }
  // 3. Row peaks.
  find_row_peaks(p, rows, offset, ws);
  out.rows_with_peak = static_cast<int>(ws.peak_row.size());
  if (out.rows_with_peak < p.min_inlier_rows) {
    out.status = Status::NoGround;
    out.reason = "too few histogram rows with a dominant disparity";
    return;
  }
  // 4. Line.
  Tolerance tol{p.inlier_tol_px, p.inlier_height_tol_m, 0.5 * (p.min_height_m + p.max_height_m),
                0.0};
  Line best;
  if (choose_line(p, cam, in.pitch_deg, rows, offset, ws, tol, best) <= 0.0) {
    out.status = Status::NoGround;
    out.reason = "no plausible ground line in the v-disparity histogram";
    return;
  }
  refine_line(p, cam, in.pitch_deg, W, widen, ws, tol, best);
  out.inlier_rows = static_cast<int>(ws.inliers.size());
  if (out.inlier_rows < p.min_inlier_rows) {
    out.status = Status::NoGround;
    out.reason = "too few histogram rows on the ground line";
    return;
  }
  Segments seg;
  if (p.piecewise &&
      second_segment(p, cam, in.pitch_deg, W, rows, offset, widen, ws, tol, best, seg)) {
    best = seg.near;
    out.segments = 2;
    out.break_row = static_cast<float>(seg.break_row);
    out.far_slope = static_cast<float>(seg.far.a);
    out.far_intercept = static_cast<float>(seg.far.b);
    out.slope_change_deg = static_cast<float>(seg.slope_change_deg);
    out.inlier_rows = seg.near_inliers + seg.far_inliers;
  }
  // 5. Geometry and mask.
  double pitch = 0.0, height = 0.0;
  geometry(best, cam, pitch, height);
  out.slope = static_cast<float>(best.a);
  out.intercept = static_cast<float>(best.b);
  out.pitch_deg = static_cast<float>(pitch * kDeg);
  out.camera_height_m = static_cast<float>(height);
  out.horizon_row = static_cast<float>(-best.b / best.a);
  out.normal_camera = Eigen::Vector3f(static_cast<float>(sr * std::cos(pitch)),
                                      static_cast<float>(cr * std::cos(pitch)),
                                      static_cast<float>(std::sin(pitch)));
  const Tolerance mask_tol{p.mask_tol_px, p.mask_height_tol_m, height, tol.widen};
  if (out.segments == 2) {
    double far_pitch = 0.0, far_height = 0.0;
    geometry(seg.far, cam, far_pitch, far_height);
    const Tolerance far_tol{p.mask_tol_px, p.mask_height_tol_m, far_height, tol.widen};
    out.ground_px = write_mask_two(disp, cam, seg, mask_tol, far_tol, sr, cr, out.ground_mask);
  } else {
    out.ground_px = write_mask(p, disp, cam, best, mask_tol, sr, cr, out.ground_mask);
  }
  out.status = Status::Ok;
}

GroundAgreement compare_grounds(const VDisparityGround::Result& vd, const Plane& ransac_world,
                                const Eigen::Matrix3f& R_world_camera, float camera_height_m,
                                float max_angle_deg, float max_height_m) {
  GroundAgreement g;
  if (vd.status != Status::Ok || !R_world_camera.allFinite()) return g;
  const Eigen::Vector3f up_vd = -(R_world_camera * vd.normal_camera).normalized();
  const Eigen::Vector3f up_rs = ransac_world.n.normalized();
  g.angle_deg = static_cast<float>(std::acos(std::clamp(up_vd.dot(up_rs), -1.f, 1.f)) * kDeg);
  const float h_rs = ransac_world.height_of(Eigen::Vector3f(0.f, 0.f, camera_height_m));
  g.height_diff_m = vd.camera_height_m - h_rs;
  g.agree = g.angle_deg <= max_angle_deg && std::abs(g.height_diff_m) <= max_height_m;
  return g;
}

}  // namespace trav
