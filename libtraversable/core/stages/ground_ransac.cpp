// GroundRansac (ground_ransac.hpp has the method). operator() runs these steps over the
// workspace's private Scratch (one function each below):
//   usable_previous     -- the previous plane, when it is finite and near the rig-height prior;
//   collect_candidates  -- 1. height pre-filter on the grid subsample;
//   sample_hypotheses   -- 2. 3-point planes (the previous one first), steep ones rejected;
//   score_hypotheses    -- 3. MSAC scores on the subsample (two threads), the best kept;
//   refit               -- 4. least-squares refits on the full-resolution inliers;
// and 5., the preliminary ground mask (mask_rows, two threads).
#include "traversable/ground_ransac.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/core/utility.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "mat_util.hpp"
#include "parallel.hpp"
#include "problems.hpp"
#include "rng.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr float kDegToRad = static_cast<float>(M_PI) / 180.f;

using detail::SplitMix64;

// Sums for a least-squares plane, centred on a reference point to keep float row sums accurate.
struct Moments {
  double n = 0, x = 0, y = 0, z = 0, xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
  void add(const Moments& o) {
    n += o.n;
    x += o.x;
    y += o.y;
    z += o.z;
    xx += o.xx;
    xy += o.xy;
    xz += o.xz;
    yy += o.yy;
    yz += o.yz;
    zz += o.zz;
  }
};

// Total least squares plane through the moments: the normal is the eigenvector of the smallest
// eigenvalue of the scatter matrix (orthogonal regression; Eigen's closed-form 3x3 solver).
bool fit_plane(const Moments& m, const Eigen::Vector3f& ref, Plane& out) {
  if (m.n < 3) return false;
  const Eigen::Vector3d c(m.x / m.n, m.y / m.n, m.z / m.n);
  Eigen::Matrix3d S;
  S(0, 0) = m.xx / m.n - c.x() * c.x();
  S(0, 1) = S(1, 0) = m.xy / m.n - c.x() * c.y();
  S(0, 2) = S(2, 0) = m.xz / m.n - c.x() * c.z();
  S(1, 1) = m.yy / m.n - c.y() * c.y();
  S(1, 2) = S(2, 1) = m.yz / m.n - c.y() * c.z();
  S(2, 2) = m.zz / m.n - c.z() * c.z();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(S);
  const Eigen::Vector3d ev = es.eigenvalues();
  // Collinear inliers (a single image row of points) leave two eigenvalues near zero: no plane.
  if (!(ev(1) > 1e-9)) return false;
  Eigen::Vector3d n = es.eigenvectors().col(0);
  if (n.z() < 0) n = -n;
  const Eigen::Vector3d centroid = c + ref.cast<double>();
  out.n = n.cast<float>();
  out.d = static_cast<float>(-n.dot(centroid));
  return out.n.allFinite() && std::isfinite(out.d);
}

// The two full-resolution passes (inlier moments, mask) read interleaved xyz, which the compiler
// does not vectorise by itself, and a float sum may not be vectorised without -ffast-math. They are
// written with OpenCV's universal intrinsics (v_load_deinterleave, SSE2 on x86, NEON on ARM), with
// a scalar loop for the row tail and for builds without 128-bit SIMD. Sums are per lane, then
// flushed into doubles once per row, in a fixed order (deterministic).

// Inlier moments of rows [v0, v1) w.r.t. plane (n, d), coordinates relative to `ref`.
Moments accumulate_rows(const cv::Mat& cloud, int v0, int v1, const Plane& pl, float thr,
                        const Eigen::Vector3f& ref) {
  Moments m;
  const float a = pl.n.x(), b = pl.n.y(), c = pl.n.z(), d = pl.d;
  const float rx = ref.x(), ry = ref.y(), rz = ref.z();
  for (int v = v0; v < v1; ++v) {
    const float* p = cloud.ptr<float>(v);
    double s[10] = {};
    int u = 0;
#if CV_SIMD128
    {
      using cv::v_float32x4;
      const v_float32x4 va = cv::v_setall_f32(a), vb = cv::v_setall_f32(b),
                        vc = cv::v_setall_f32(c), vd = cv::v_setall_f32(d),
                        vt = cv::v_setall_f32(thr), one = cv::v_setall_f32(1.f),
                        zero = cv::v_setzero_f32(), vrx = cv::v_setall_f32(rx),
                        vry = cv::v_setall_f32(ry), vrz = cv::v_setall_f32(rz);
      v_float32x4 n4 = zero, sx = zero, sy = zero, sz = zero, sxx = zero, sxy = zero, sxz = zero,
                  syy = zero, syz = zero, szz = zero;
      for (; u + 4 <= cloud.cols; u += 4) {
        v_float32x4 x, y, z;
        cv::v_load_deinterleave(p + 3 * u, x, y, z);
        const v_float32x4 in = cv::v_abs(va * x + vb * y + vc * z + vd) < vt;  // all-zero for NaN
        const v_float32x4 X = cv::v_select(in, x - vrx, zero), Y = cv::v_select(in, y - vry, zero),
                          Z = cv::v_select(in, z - vrz, zero);
        n4 += cv::v_select(in, one, zero);
        sx += X;
        sy += Y;
        sz += Z;
        sxx += X * X;
        sxy += X * Y;
        sxz += X * Z;
        syy += Y * Y;
        syz += Y * Z;
        szz += Z * Z;
      }
      s[0] = cv::v_reduce_sum(n4);
      s[1] = cv::v_reduce_sum(sx);
      s[2] = cv::v_reduce_sum(sy);
      s[3] = cv::v_reduce_sum(sz);
      s[4] = cv::v_reduce_sum(sxx);
      s[5] = cv::v_reduce_sum(sxy);
      s[6] = cv::v_reduce_sum(sxz);
      s[7] = cv::v_reduce_sum(syy);
      s[8] = cv::v_reduce_sum(syz);
      s[9] = cv::v_reduce_sum(szz);
    }
#endif
    for (; u < cloud.cols; ++u) {
      const float x = p[3 * u], y = p[3 * u + 1], z = p[3 * u + 2];
      if (!(std::abs(a * x + b * y + c * z + d) < thr)) continue;
      const double X = x - rx, Y = y - ry, Z = z - rz;
      s[0] += 1;
      s[1] += X;
      s[2] += Y;
      s[3] += Z;
      s[4] += X * X;
      s[5] += X * Y;
      s[6] += X * Z;
      s[7] += Y * Y;
      s[8] += Y * Z;
      s[9] += Z * Z;
    }
    m.n += s[0];
    m.x += s[1];
    m.y += s[2];
    m.z += s[3];
    m.xx += s[4];
    m.xy += s[5];
    m.xz += s[6];
    m.yy += s[7];
    m.yz += s[8];
    m.zz += s[9];
  }
  return m;
}

int mask_rows(const cv::Mat& cloud, cv::Mat& mask, int v0, int v1, const Plane& pl, float thr) {
  const float a = pl.n.x(), b = pl.n.y(), c = pl.n.z(), d = pl.d;
  int count = 0;
  for (int v = v0; v < v1; ++v) {
    const float* p = cloud.ptr<float>(v);
    std::uint8_t* m = mask.ptr<std::uint8_t>(v);
    int u = 0;
#if CV_SIMD128
    {
      using cv::v_float32x4;
      const v_float32x4 va = cv::v_setall_f32(a), vb = cv::v_setall_f32(b),
                        vc = cv::v_setall_f32(c), vd = cv::v_setall_f32(d),
                        vt = cv::v_setall_f32(thr);
      cv::v_int32x4 cnt = cv::v_setzero_s32();
      auto in4 = [&](int k) {
        v_float32x4 x, y, z;
        cv::v_load_deinterleave(p + 3 * k, x, y, z);
        return cv::v_reinterpret_as_u32(cv::v_abs(va * x + vb * y + vc * z + vd) < vt);
      };
      for (; u + 16 <= cloud.cols; u += 16) {
        const cv::v_uint32x4 m0 = in4(u), m1 = in4(u + 4), m2 = in4(u + 8), m3 = in4(u + 12);
        // All-ones lanes saturate to 0xFFFF, then 0xFF: 255 = ground, 0 = not.
        cv::v_store(m + u, cv::v_pack(cv::v_pack(m0, m1), cv::v_pack(m2, m3)));
        cnt -= cv::v_reinterpret_as_s32(m0) + cv::v_reinterpret_as_s32(m1) +
               cv::v_reinterpret_as_s32(m2) + cv::v_reinterpret_as_s32(m3);  // -1 per inlier lane
      }
      count += cv::v_reduce_sum(cnt);
    }
#endif
    for (; u < cloud.cols; ++u) {
      const bool in = std::abs(a * p[3 * u] + b * p[3 * u + 1] + c * p[3 * u + 2] + d) < thr;
      m[u] = in ? 255 : 0;
      count += in ? 1 : 0;
    }
  }
  return count;
}

// Inliers of one hypothesis on the candidate arrays (structure of arrays, an integer reduction of a
// compare: the compiler vectorises it without any reordering licence).
int count_inliers(const float* x, const float* y, const float* z, int n, const Eigen::Vector4f& h,
                  float thr) {
  const float a = h[0], b = h[1], c = h[2], d = h[3];
  int count = 0;
  for (int i = 0; i < n; ++i) count += std::abs(a * x[i] + b * y[i] + c * z[i] + d) < thr ? 1 : 0;
  return count;
}

// MSAC score of one hypothesis (Torr & Zisserman 2000): sum over the candidates of
// max(0, thr^2 - r^2), r the height above the plane. Counting inliers gives every point within the
// band the same vote, so a plane rolled by a few degrees through a stepped street (a verge 0.12 m
// up on one side, the road 0.12 m down on the other) collects the middle strip of all three levels
// and outvotes the level pavement: on sim:verge_street (structure mode) it won every frame, rolled
// 2.2-2.8 deg, with 23.3 k inliers at 5 cm against the true plane's 21.9 k, while the true plane's
// residuals are near zero and the rolled one's spread over the band (MSAC, pixel grid: 21.2 k
// against 16.2 k). Float lanes (universal intrinsics, fixed order: deterministic) because the
// compiler does not vectorise a float reduction by itself.
float msac_score(const float* x, const float* y, const float* z, int n, const Eigen::Vector4f& h,
                 float thr) {
  const float a = h[0], b = h[1], c = h[2], d = h[3], t2 = thr * thr;
  float score = 0.f;
  int i = 0;
#if CV_SIMD128
  {
    using cv::v_float32x4;
    const v_float32x4 va = cv::v_setall_f32(a), vb = cv::v_setall_f32(b), vc = cv::v_setall_f32(c),
                      vd = cv::v_setall_f32(d), vt2 = cv::v_setall_f32(t2),
                      zero = cv::v_setzero_f32();
    v_float32x4 acc = zero;
    for (; i + 4 <= n; i += 4) {
      const v_float32x4 r =
          va * cv::v_load(x + i) + vb * cv::v_load(y + i) + vc * cv::v_load(z + i) + vd;
      acc += cv::v_max(zero, vt2 - r * r);
    }
    score = cv::v_reduce_sum(acc);
  }
#endif
  for (; i < n; ++i) {
    const float r = a * x[i] + b * y[i] + c * z[i] + d;
    score += std::max(0.f, t2 - r * r);
  }
  return score;
}

using detail::two_tasks;

}  // namespace

std::vector<std::string> GroundRansac::Params::validate() const {
  constexpr detail::Check check{"GroundRansac::Params::"};
  std::vector<std::string> pr;
  check(pr, inlier_threshold_m > 0.f && inlier_threshold_m <= 0.5f, "inlier_threshold_m",
        inlier_threshold_m, "in (0, 0.5]");
  check(pr, max_inclination_deg > 0.f && max_inclination_deg <= 45.f, "max_inclination_deg",
        max_inclination_deg, "in (0, 45]");
  if (!(candidate_band_m > 0.f && candidate_band_m <= 3.f)) {
    check(pr, false, "candidate_band_m", candidate_band_m, "in (0, 3]");
  } else {
    check(pr, candidate_band_m >= inlier_threshold_m, "candidate_band_m", candidate_band_m,
          (">= inlier_threshold_m (" + detail::str(inlier_threshold_m) + ")").c_str());
  }
  check(pr, sample_inclination_margin_deg >= 0.f && sample_inclination_margin_deg <= 45.f,
        "sample_inclination_margin_deg", sample_inclination_margin_deg, "in [0, 45]");
  // Upper bounds (issue 14): 20 000 000 iterations took 12 s a frame and 2^31 - 1 ended in
  // bad_alloc; 10 000 is 100x the default. A candidate or inlier count above 10^6 cannot be met
  // by any image the library accepts at the default subsample.
  check(pr, iterations >= 1 && iterations <= 10000, "iterations", iterations, "in [1, 10000]");
  check(pr, subsample_step >= 1 && subsample_step <= 64, "subsample_step", subsample_step,
        "in [1, 64]");
  check(pr, min_candidates >= 3 && min_candidates <= 1000000, "min_candidates", min_candidates,
        "in [3, 1000000]");
  check(pr, min_inlier_fraction > 0.f && min_inlier_fraction <= 1.f, "min_inlier_fraction",
        min_inlier_fraction, "in (0, 1]");
  check(pr, min_inliers >= 3 && min_inliers <= 1000000, "min_inliers", min_inliers,
        "in [3, 1000000]");
  check(pr, refit_iterations >= 0 && refit_iterations <= 5, "refit_iterations", refit_iterations,
        "in [0, 5]");
  check(pr, num_threads >= 1 && num_threads <= 2, "num_threads", num_threads, "1 or 2");
  return pr;
}

GroundRansac::GroundRansac(Params params) : params_(params) {
  throw_if_problems("GroundRansac", params_.validate());
}

GroundRansac::Params GroundRansac::indoor() {
  // The in-class defaults are the indoor values (docs/stages/geometry.md, "Presets").
  return Params{};
}

GroundRansac::Params GroundRansac::outdoor() {
  Params P;
  // Asphalt, paving and grass are rougher than indoor floors and seen farther away (depth noise
  // grows with z^2), kerb ramps and paths slope more: wider inlier band, a looser slope limit, a
  // wider height pre-filter for attitude error at range, and more hypotheses for the larger clutter
  // share.
  P.inlier_threshold_m = 0.05f;
  P.max_inclination_deg = 15.f;
  P.candidate_band_m = 0.5f;
  P.iterations = 150;
  return P;
}

struct GroundRansac::Workspace::Scratch {
  std::vector<Eigen::Vector3f> candidates;
  std::vector<int> inlier_idx;    // candidate indices of the best hypothesis' inliers
  std::vector<float> cx, cy, cz;  // the candidates again as structure of arrays (vectorised count)
  std::vector<Eigen::Vector4f> hypotheses;  // (n, d) of the accepted hypotheses
  std::vector<float> scores;                // MSAC score per accepted hypothesis
};

GroundRansac::Workspace::Workspace() = default;
GroundRansac::Workspace::~Workspace() = default;
GroundRansac::Workspace::Workspace(Workspace&&) noexcept = default;
GroundRansac::Workspace& GroundRansac::Workspace::operator=(Workspace&&) noexcept = default;

namespace {

using Scratch = GroundRansac::Workspace::Scratch;

// A non-finite or upside-down previous plane is treated as absent rather than as an input error:
// it comes from our own last frame, and the frame can still be judged without it. `prior` is the
// band reference: the previous plane, else world z = 0 (ground at the rig height).
const Plane* usable_previous(const GroundRansac::Params& P, const GroundRansac::Input& in,
                             Plane& prior) {
  const Plane* prev = nullptr;
  if (P.use_previous_plane && in.previous != nullptr && in.previous->n.allFinite() &&
      std::isfinite(in.previous->d) && in.previous->n.norm() > 0.5f)
    prev = in.previous;
  prior = Plane{};
  if (prev) {
    prior.n = prev->n.normalized();
    prior.d = prev->d / prev->n.norm();
    if (prior.n.z() < 0) {
      prior.n = -prior.n;
      prior.d = -prior.d;
    }
    // The rig-height prior bounds where the ground can be: a previous plane that crosses the
    // vertical below the camera farther than the band from z = 0 (a table top won last frame, say)
    // is not trusted, or the stage could lock onto it for good.
    if (!(prior.n.z() > 0.1f && std::abs(prior.d / prior.n.z()) <= P.candidate_band_m)) {
      prev = nullptr;
      prior = Plane{};
    }
  }
  return prev;
}

// 1. Height pre-filter on the grid subsample (Yang 2016, Sec. 3.2: ground candidates lie near the
//    expected ground height). Returns the number of subsampled points with a finite point.
int collect_candidates(const GroundRansac::Params& P, const cv::Mat& cloud, const Plane& prior,
                       Scratch& ws) {
  const int step = P.subsample_step;
  // Capacity for the largest possible grid and hypothesis count, so that a frame with more
  // candidates than the last never reallocates (reserve is a no-op once the capacity is there).
  const std::size_t grid = static_cast<std::size_t>((cloud.rows - step / 2 + step - 1) / step) *
                           static_cast<std::size_t>((cloud.cols - step / 2 + step - 1) / step);
  for (auto* vec : {&ws.cx, &ws.cy, &ws.cz}) {
    vec->clear();
    vec->reserve(grid);
  }
  ws.candidates.clear();
  ws.candidates.reserve(grid);
  ws.inlier_idx.clear();
  ws.inlier_idx.reserve(grid);
  ws.hypotheses.reserve(static_cast<std::size_t>(P.iterations) + 1);
  ws.scores.reserve(static_cast<std::size_t>(P.iterations) + 1);
  const float band = P.candidate_band_m;
  int valid = 0;
  for (int v = step / 2; v < cloud.rows; v += step) {
    const cv::Vec3f* row = cloud.ptr<cv::Vec3f>(v);
    for (int u = step / 2; u < cloud.cols; u += step) {
      const cv::Vec3f& q = row[u];
      if (!(std::isfinite(q[0]) && std::isfinite(q[1]) && std::isfinite(q[2]))) continue;
      ++valid;
      const Eigen::Vector3f p(q[0], q[1], q[2]);
      if (std::abs(prior.height_of(p)) >= band) continue;
      ws.candidates.push_back(p);
      ws.cx.push_back(p.x());
      ws.cy.push_back(p.y());
      ws.cz.push_back(p.z());
    }
  }
  return valid;
}

// 2. Hypotheses. Yang 2016: the sampled plane's normal angle to gravity is tested first, so steep
//    planes (walls, people, furniture sides) never pay for an inlier count. The previous plane,
//    when given and not too steep, is hypothesis 0; returns whether it is.
bool sample_hypotheses(const GroundRansac::Params& P, const Plane* prev, const Plane& prior,
                       Scratch& ws, GroundRansac::Result& out) {
  const float cos_max =
      std::cos(std::min(P.max_inclination_deg + P.sample_inclination_margin_deg, 89.f) * kDegToRad);
  ws.hypotheses.clear();
  if (prev && prior.n.z() >= cos_max)
    ws.hypotheses.emplace_back(prior.n.x(), prior.n.y(), prior.n.z(), prior.d);
  const bool have_prev_hypothesis = !ws.hypotheses.empty();
  SplitMix64 rng{P.seed};
  const std::uint32_t un = static_cast<std::uint32_t>(ws.candidates.size());
  for (int it = 0; it < P.iterations; ++it) {
    const std::uint32_t i0 = rng.below(un);
    std::uint32_t i1 = rng.below(un - 1);
    i1 += i1 >= i0 ? 1 : 0;
    std::uint32_t i2 = rng.below(un - 2);
    const std::uint32_t lo = std::min(i0, i1), hi = std::max(i0, i1);
    i2 += i2 >= lo ? 1 : 0;
    i2 += i2 >= hi ? 1 : 0;
    const Eigen::Vector3f& a = ws.candidates[i0];
    const Eigen::Vector3f e1 = ws.candidates[i1] - a, e2 = ws.candidates[i2] - a;
    Eigen::Vector3f nn = e1.cross(e2);
    const float len = nn.norm();
    // Degenerate (nearly collinear) samples: |e1 x e2| below 1e-3 of |e1||e2| (angle < 0.06 deg).
    if (!(len > 1e-3f * e1.norm() * e2.norm())) {
      ++out.hypotheses_rejected;
      continue;
    }
    nn /= len;
    if (nn.z() < 0) nn = -nn;
    if (nn.z() < cos_max) {  // inclination acos(n . up) above the limit
      ++out.hypotheses_rejected;
      continue;
    }
    ws.hypotheses.emplace_back(nn.x(), nn.y(), nn.z(), -nn.dot(a));
  }
  return have_prev_hypothesis;
}

// 3. MSAC scores on the subsample, hypotheses split in two halves (one per thread). Returns the
//    index of the best (the first of the highest score).
int score_hypotheses(const GroundRansac::Params& P, Scratch& ws) {
  const int nh = static_cast<int>(ws.hypotheses.size());
  const int n = static_cast<int>(ws.candidates.size());
  const float thr = P.inlier_threshold_m;
  ws.scores.assign(static_cast<std::size_t>(nh), 0.f);
  two_tasks(P.num_threads, [&](int part) {
    const int h0 = part == 0 ? 0 : nh / 2, h1 = part == 0 ? nh / 2 : nh;
    for (int h = h0; h < h1; ++h)
      ws.scores[static_cast<std::size_t>(h)] =
          msac_score(ws.cx.data(), ws.cy.data(), ws.cz.data(), n,
                     ws.hypotheses[static_cast<std::size_t>(h)], thr);
  });
  int best = 0;
  for (int h = 1; h < nh; ++h)
    if (ws.scores[static_cast<std::size_t>(h)] > ws.scores[static_cast<std::size_t>(best)])
      best = h;
  return best;
}

// 4. Least-squares refits on every full-resolution inlier of the previous fit. They start from a
//    fit to the subsample inliers (cheap, and already much better than a 3-point plane), so the
//    first full-resolution pass selects its inliers with a good plane.
Plane refit(const GroundRansac::Params& P, const cv::Mat& cloud, Scratch& ws, Plane plane) {
  const float thr = P.inlier_threshold_m;
  const int n = static_cast<int>(ws.candidates.size());
  Eigen::Vector3f ref = Eigen::Vector3f::Zero();
  ws.inlier_idx.clear();
  for (int i = 0; i < n; ++i)
    if (std::abs(plane.height_of(ws.candidates[static_cast<std::size_t>(i)])) < thr)
      ws.inlier_idx.push_back(i);
  if (!ws.inlier_idx.empty()) ref = ws.candidates[static_cast<std::size_t>(ws.inlier_idx.front())];
  if (P.refit_iterations > 0) {
    Moments m;
    for (int i : ws.inlier_idx) {
      const Eigen::Vector3f q = ws.candidates[static_cast<std::size_t>(i)] - ref;
      m.n += 1;
      m.x += q.x();
      m.y += q.y();
      m.z += q.z();
      m.xx += q.x() * q.x();
      m.xy += q.x() * q.y();
      m.xz += q.x() * q.z();
      m.yy += q.y() * q.y();
      m.yz += q.y() * q.z();
      m.zz += q.z() * q.z();
    }
    Plane fitted;
    if (fit_plane(m, ref, fitted)) plane = fitted;
  }
  const int half = cloud.rows / 2;
  for (int it = 0; it < P.refit_iterations; ++it) {
    std::array<Moments, 2> parts;
    two_tasks(P.num_threads, [&](int part) {
      parts[static_cast<std::size_t>(part)] =
          part == 0 ? accumulate_rows(cloud, 0, half, plane, thr, ref)
                    : accumulate_rows(cloud, half, cloud.rows, plane, thr, ref);
    });
    Moments m = parts[0];
    m.add(parts[1]);
    Plane fitted;
    if (!fit_plane(m, ref, fitted)) break;
    plane = fitted;
  }
  return plane;
}

}  // namespace

void GroundRansac::operator()(const Input& in, Workspace& wsp, Result& out) const {
  const Params& P = params_;
  const cv::Mat& cloud = in.cloud;
  if (cloud.empty() || cloud.type() != CV_32FC3)
    throw InputError("GroundRansac: cloud must be a non-empty CV_32FC3 world cloud (got type " +
                     cv::typeToString(cloud.type()) + ", " + detail::size_str(cloud) + ")");
  if (!wsp.scratch_) wsp.scratch_ = std::make_unique<Workspace::Scratch>();
  Scratch& ws = *wsp.scratch_;
  {
    const cv::Mat keep = out.ground_mask;  // keep the mask buffer, reset every other field
    out = Result{};
    out.ground_mask = keep;
  }
  out.ground_mask.create(cloud.rows, cloud.cols, CV_8UC1);
  detail::zero(out.ground_mask);
  out.status = Status::NotReady;

  Plane prior;
  const Plane* prev = usable_previous(P, in, prior);
  const int valid = collect_candidates(P, cloud, prior, ws);
  const int n = static_cast<int>(ws.candidates.size());
  out.valid_subsampled = valid;
  out.candidates = n;
  if (valid < P.min_candidates) {
    out.status = Status::InsufficientDepth;
    return;
  }
  if (n < P.min_candidates) {
    out.status = Status::NoGround;  // depth exists, but nothing at ground height
    return;
  }

  const bool have_prev_hypothesis = sample_hypotheses(P, prev, prior, ws, out);
  if (ws.hypotheses.empty()) {
    out.status = Status::NoGround;
    return;
  }

  const int best = score_hypotheses(P, ws);
  const Eigen::Vector4f& bh = ws.hypotheses[static_cast<std::size_t>(best)];
  out.inliers =
      count_inliers(ws.cx.data(), ws.cy.data(), ws.cz.data(), n, bh, P.inlier_threshold_m);
  out.inlier_ratio = static_cast<float>(out.inliers) / static_cast<float>(n);
  out.used_previous = have_prev_hypothesis && best == 0;
  Plane plane;
  plane.n = bh.head<3>();
  plane.d = bh[3];
  out.plane = plane;
  if (out.inliers < P.min_inliers ||
      static_cast<float>(out.inliers) < P.min_inlier_fraction * static_cast<float>(valid)) {
    out.status = Status::NoGround;
    return;
  }

  plane = refit(P, cloud, ws, plane);
  out.plane = plane;
  if (plane.inclination_deg() > P.max_inclination_deg) {
    out.status = Status::SteepGround;
    return;
  }

  // 5. Preliminary ground mask at full resolution.
  const float thr = P.inlier_threshold_m;
  const int half = cloud.rows / 2;
  std::array<int, 2> counts{0, 0};
  two_tasks(P.num_threads, [&](int part) {
    counts[static_cast<std::size_t>(part)] =
        part == 0 ? mask_rows(cloud, out.ground_mask, 0, half, plane, thr)
                  : mask_rows(cloud, out.ground_mask, half, cloud.rows, plane, thr);
  });
  out.prelim_px = counts[0] + counts[1];
  out.status = Status::Ok;
}

}  // namespace trav
