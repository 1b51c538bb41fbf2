// DepthRegistration: depth of camera a into camera b's image. operator() back-projects with the
// cached rays (update_rays), transforms and projects each row (steps 1-3), keeps the nearest
// depth per target pixel (steps 4-5), then close_cracks fills one-pixel cracks between agreeing
// neighbours.
#include "traversable/depth_registration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <sstream>

#include <opencv2/core/hal/intrin.hpp>

#include "mat_util.hpp"
#include "parallel.hpp"
#include "traversable/errors.hpp"

namespace trav {

namespace {

std::string field(const char* name, double value) {
  std::ostringstream os;
  os << "DepthRegistration::Params::" << name << " = " << value << ": ";
  return os.str();
}

void check_intrinsics(const CameraIntrinsics& K, const char* which) {
  if (K.width <= 0 || K.height <= 0 || !(K.fx > 0.0) || !(K.fy > 0.0)) {
    std::ostringstream os;
    os << "DepthRegistration: intrinsics " << which << " (" << K.width << "x" << K.height << ", fx "
       << K.fx << ", fy " << K.fy << ") must have a positive size and focal lengths";
    throw InputError(os.str());
  }
}

}  // namespace

std::vector<std::string> DepthRegistration::Params::validate() const {
  std::vector<std::string> p;
  if (!(min_depth_m > 0.f)) p.push_back(field("min_depth_m", min_depth_m) + "must be > 0");
  if (!(max_depth_m > min_depth_m))
    p.push_back(field("max_depth_m", max_depth_m) + "must be > min_depth_m");
  if (!(crack_depth_tol > 0.f && crack_depth_tol < 1.f))
    p.push_back(field("crack_depth_tol", crack_depth_tol) + "must be in (0, 1)");
  if (num_threads < 1 || num_threads > 2)
    p.push_back(field("num_threads", num_threads) + "must be 1 or 2");
  return p;
}

DepthRegistration::DepthRegistration(Params params) : params_(params) {
  throw_if_problems("DepthRegistration", params_.validate());
}

struct DepthRegistration::Workspace::Scratch {
  cv::Mat rays;          // CV_32FC2 (x/z, y/z) per pixel of A
  cv::Vec4d rays_key{};  // fx, fy, cx, cy the rays were built for
  cv::Size rays_size;
  std::vector<float> row_u[2], row_v[2], row_z[2];  // one row of projections per task
  cv::Mat zbuf;   // CV_32FC1 z-buffer of task 0 (then of both) before crack closing
  cv::Mat zbuf1;  // CV_32FC1 z-buffer of task 1 (the lower half of A's rows)
  int dropped[2] = {0, 0};
  int filled[2] = {0, 0};
};

DepthRegistration::Workspace::Workspace() = default;
DepthRegistration::Workspace::~Workspace() = default;
DepthRegistration::Workspace::Workspace(Workspace&&) noexcept = default;
DepthRegistration::Workspace& DepthRegistration::Workspace::operator=(Workspace&&) noexcept =
    default;

namespace {

using Scratch = DepthRegistration::Workspace::Scratch;

// Back-projection rays ((u - cx) / fx, (v - cy) / fy) of camera a: they depend only on K_a, so they
// are built once per intrinsics and reused every frame.
void update_rays(const CameraIntrinsics& K, Scratch& ws) {
  const int wa = K.width, ha = K.height;
  const cv::Vec4d key(K.fx, K.fy, K.cx, K.cy);
  if (ws.rays.empty() || ws.rays_key != key || ws.rays_size != cv::Size(wa, ha)) {
    ws.rays.create(ha, wa, CV_32FC2);
    for (int v = 0; v < ha; ++v) {
      auto* r = ws.rays.ptr<cv::Vec2f>(v);
      const float ry = static_cast<float>((v - K.cy) / K.fy);
      for (int u = 0; u < wa; ++u) r[u] = cv::Vec2f(static_cast<float>((u - K.cx) / K.fx), ry);
    }
    ws.rays_key = key;
    ws.rays_size = cv::Size(wa, ha);
  }
}

// Crack closing of the z-buffer `zbuf` into `depth` (a copy of it): a pixel between two agreeing
// neighbours nearer than what it holds takes their mean; `filled` marks those pixels (255).
// Returns their number.
int close_cracks(const cv::Mat& zbuf, float tol, int v0, int v1, cv::Mat& depth, cv::Mat& filled) {
  const int wb = zbuf.cols, hb = zbuf.rows;
  int n_found = 0;
  // A neighbour pair closes the pixel when both exist, agree, and are nearer than what the pixel
  // holds (empty, or a background point seen through the crack).
  auto closes = [tol](float a, float b, float c) {
    if (a <= 0.f || b <= 0.f) return false;
    const float lo = std::min(a, b), hi = std::max(a, b);
    if (hi - lo > tol * lo) return false;
    return c == 0.f || c > hi * (1.f + tol);
  };
  for (int v = std::max(1, v0); v < std::min(v1, hb - 1); ++v) {
    const float* up = zbuf.ptr<float>(v - 1);
    const float* mid = zbuf.ptr<float>(v);
    const float* dn = zbuf.ptr<float>(v + 1);
    float* o = depth.ptr<float>(v);
    std::uint8_t* f = filled.ptr<std::uint8_t>(v);
    int u = 1;
#if CV_SIMD128
    // Four pixels a step, without branches: the same comparisons and arithmetic as the scalar
    // loop below (fast path included), so the same pixels and values. By hand because noisy
    // stereo depth sends most pixels past the fast path, and there the scalar loop's branches
    // cost ~1.9 ms a frame on school_road's passive stereo (0.23 ms on noise-free depth).
    {
      using cv::v_float32x4;
      const v_float32x4 zero = cv::v_setzero_f32(), half = cv::v_setall_f32(0.5f);
      const v_float32x4 vtol = cv::v_setall_f32(tol), one_tol = cv::v_setall_f32(1.f + tol);
      const v_float32x4 inf = cv::v_setall_f32(std::numeric_limits<float>::infinity());
      float best_l[4], found_l[4];
      for (; u + 4 < wb; u += 4) {
        const v_float32x4 c = cv::v_load(mid + u);
        const v_float32x4 lim = c / one_tol;
        const v_float32x4 l = cv::v_load(mid + u - 1), r = cv::v_load(mid + u + 1);
        const v_float32x4 n = cv::v_load(up + u), s_ = cv::v_load(dn + u);
        const v_float32x4 nw = cv::v_load(up + u - 1), se = cv::v_load(dn + u + 1);
        const v_float32x4 ne = cv::v_load(up + u + 1), sw = cv::v_load(dn + u - 1);
        const v_float32x4 skip = (c > zero) & (l >= lim) & (n >= lim) & (nw >= lim) & (ne >= lim);
        const v_float32x4 c_open = c == zero;
        v_float32x4 best = inf;
        auto pair = [&](const v_float32x4& a, const v_float32x4& b) {
          const v_float32x4 lo = cv::v_min(a, b), hi = cv::v_max(a, b);
          const v_float32x4 ok =
              (a > zero) & (b > zero) & ((hi - lo) <= vtol * lo) & (c_open | (c > hi * one_tol));
          best = cv::v_select(ok, cv::v_min(best, half * (a + b)), best);
        };
        pair(l, r);
        pair(n, s_);
        pair(nw, se);
        pair(ne, sw);
        const v_float32x4 found = (best < inf) & ~skip;
        if (!cv::v_check_any(found)) continue;
        cv::v_store(best_l, best);
        cv::v_store(found_l, cv::v_select(found, cv::v_setall_f32(1.f), zero));
        for (int i = 0; i < 4; ++i) {
          if (found_l[i] == 0.f) continue;
          o[u + i] = best_l[i];
          f[u + i] = 255;
          ++n_found;
        }
      }
    }
#endif
    for (; u + 1 < wb; ++u) {
      const float c = mid[u];
      // Fast path for the common case, a measured pixel no farther than its neighbours: every
      // pair needs c > (1 + tol) * (its farther member), so one near-enough neighbour per pair
      // rules the pixel out.
      if (c > 0.f) {
        const float lim = c / (1.f + tol);
        if (mid[u - 1] >= lim && up[u] >= lim && up[u - 1] >= lim && up[u + 1] >= lim) continue;
      }
      // Of the pairs that close the pixel (left/right, up/down, and the diagonals for where a
      // row crack crosses a column crack) the nearest wins, as in the z-buffer: a pair of
      // background points leaked through two cracks must not beat the foreground.
      const float pairs[4][2] = {
          {mid[u - 1], mid[u + 1]}, {up[u], dn[u]}, {up[u - 1], dn[u + 1]}, {up[u + 1], dn[u - 1]}};
      float best = 0.f;
      for (const auto& pr : pairs) {
        if (!closes(pr[0], pr[1], c)) continue;
        const float m = 0.5f * (pr[0] + pr[1]);
        if (best == 0.f || m < best) best = m;
      }
      if (best == 0.f) continue;
      o[u] = best;
      f[u] = 255;
      ++n_found;
    }
  }
  return n_found;
}

}  // namespace

void DepthRegistration::operator()(const Input& in, Workspace& wsp, Result& out) const {
  check_intrinsics(in.K_a, "K_a");
  check_intrinsics(in.K_b, "K_b");
  if (in.depth.type() != CV_32FC1 || in.depth.cols != in.K_a.width ||
      in.depth.rows != in.K_a.height) {
    std::ostringstream os;
    os << "DepthRegistration: depth must be CV_32FC1 " << in.K_a.width << "x" << in.K_a.height
       << " (K_a), got type " << in.depth.type() << " " << in.depth.cols << "x" << in.depth.rows;
    throw InputError(os.str());
  }
  const int wa = in.K_a.width, ha = in.K_a.height;
  const int wb = in.K_b.width, hb = in.K_b.height;

  if (!wsp.scratch_) wsp.scratch_ = std::make_unique<Workspace::Scratch>();
  Scratch& ws = *wsp.scratch_;
  update_rays(in.K_a, ws);
  for (int t = 0; t < 2; ++t) {
    ws.row_u[t].resize(static_cast<std::size_t>(wa));
    ws.row_v[t].resize(static_cast<std::size_t>(wa));
    ws.row_z[t].resize(static_cast<std::size_t>(wa));
  }

  const Eigen::Matrix4f T = in.T_b_a.cast<float>();
  const float r00 = T(0, 0), r01 = T(0, 1), r02 = T(0, 2), t0 = T(0, 3);
  const float r10 = T(1, 0), r11 = T(1, 1), r12 = T(1, 2), t1 = T(1, 3);
  const float r20 = T(2, 0), r21 = T(2, 1), r22 = T(2, 2), t2 = T(2, 3);
  const float fx = static_cast<float>(in.K_b.fx), fy = static_cast<float>(in.K_b.fy);
  const float cx = static_cast<float>(in.K_b.cx), cy = static_cast<float>(in.K_b.cy);
  const float zmin = params_.min_depth_m, zmax = params_.max_depth_m;
  const float umax = static_cast<float>(wb) - 0.5f, vmax = static_cast<float>(hb) - 0.5f;

  // Two tasks (Params::num_threads): each projects every other row of A (even, odd: the two get
  // the same share of valid depth, which halves of the image would not -- a sky has none) into
  // its own z-buffer, then the nearest of the two is kept per pixel. Nearest-wins does not depend
  // on the order in which points arrive, so the result is the same for 1 and 2 threads and as with
  // one z-buffer. On one thread both halves go into the one z-buffer and nothing is merged.
  cv::Mat& zbuf = params_.close_cracks ? ws.zbuf : out.depth;
  zbuf.create(hb, wb, CV_32FC1);
  detail::zero(zbuf);
  const bool split = params_.num_threads >= 2;
  if (split) ws.zbuf1.create(hb, wb, CV_32FC1);
  const int half_b = hb / 2;
  auto project = [&](int task) {
    cv::Mat& zb = task == 1 && split ? ws.zbuf1 : zbuf;
    if (task == 1 && split) detail::zero(zb);
    int dropped = 0;
    float* pu = ws.row_u[task].data();
    float* pv = ws.row_v[task].data();
    float* pz = ws.row_z[task].data();
    for (int v = task; v < ha; v += 2) {
      const float* d = in.depth.ptr<float>(v);
      const float* ray = ws.rays.ptr<float>(v);
      // Steps 1-3 without branches; invalid points get z = 0. By hand with universal intrinsics,
      // 4 points per step: GCC does not vectorise this loop ("control flow in loop", measured with
      // -fopt-info-vec), and it was the largest serial part of the dual-mode frame (~39M
      // instructions). Same operations in the same order as the scalar tail, so the same values.
      int u = 0;
#if CV_SIMD128
      {
        using cv::v_float32x4;
        const v_float32x4 vzmin = cv::v_setall_f32(zmin), vzmax = cv::v_setall_f32(zmax);
        const v_float32x4 zero = cv::v_setzero_f32(), one = cv::v_setall_f32(1.f),
                          minus1 = cv::v_setall_f32(-1.f);
        const v_float32x4 a00 = cv::v_setall_f32(r00), a01 = cv::v_setall_f32(r01),
                          a02 = cv::v_setall_f32(r02), b0 = cv::v_setall_f32(t0);
        const v_float32x4 a10 = cv::v_setall_f32(r10), a11 = cv::v_setall_f32(r11),
                          a12 = cv::v_setall_f32(r12), b1 = cv::v_setall_f32(t1);
        const v_float32x4 a20 = cv::v_setall_f32(r20), a21 = cv::v_setall_f32(r21),
                          a22 = cv::v_setall_f32(r22), b2 = cv::v_setall_f32(t2);
        const v_float32x4 vfx = cv::v_setall_f32(fx), vfy = cv::v_setall_f32(fy),
                          vcx = cv::v_setall_f32(cx), vcy = cv::v_setall_f32(cy);
        for (; u + 4 <= wa; u += 4) {
          const v_float32x4 z = cv::v_load(d + u);
          v_float32x4 rx, ry;
          cv::v_load_deinterleave(ray + 2 * u, rx, ry);
          const v_float32x4 ok = (z >= vzmin) & (z <= vzmax);
          const v_float32x4 zz = cv::v_select(ok, z, zero);
          const v_float32x4 x = rx * zz, y = ry * zz;
          const v_float32x4 qx = a00 * x + a01 * y + a02 * zz + b0;
          const v_float32x4 qy = a10 * x + a11 * y + a12 * zz + b1;
          const v_float32x4 qz = a20 * x + a21 * y + a22 * zz + b2;
          const v_float32x4 in_range = ok & (qz >= vzmin) & (qz <= vzmax);
          const v_float32x4 inv =
              cv::v_select(in_range, one, zero) / cv::v_select(in_range, qz, one);
          cv::v_store(pu + u, vfx * qx * inv + vcx);
          cv::v_store(pv + u, vfy * qy * inv + vcy);
          cv::v_store(pz + u, cv::v_select(in_range, qz, cv::v_select(ok, minus1, zero)));
        }
      }
#endif
      for (; u < wa; ++u) {
        const float z = d[u];
        const bool ok = (z >= zmin) & (z <= zmax);  // false for NaN
        const float zz = ok ? z : 0.f;
        const float x = ray[2 * u] * zz, y = ray[2 * u + 1] * zz;
        const float qx = r00 * x + r01 * y + r02 * zz + t0;
        const float qy = r10 * x + r11 * y + r12 * zz + t1;
        const float qz = r20 * x + r21 * y + r22 * zz + t2;
        const bool in_range = ok & (qz >= zmin) & (qz <= zmax);
        // The division is unconditional (of 1 or 0 by a safe divisor): a conditional division
        // kept GCC from vectorising the loop ("control flow in loop"). Same values as before.
        const float inv = (in_range ? 1.f : 0.f) / (in_range ? qz : 1.f);
        pu[u] = fx * qx * inv + cx;
        pv[u] = fy * qy * inv + cy;
        pz[u] = in_range ? qz : (ok ? -1.f : 0.f);
      }
      // Steps 4-5: round and keep the nearest depth per target pixel (a scatter: scalar).
      for (u = 0; u < wa; ++u) {
        const float z = pz[u];
        if (z == 0.f) continue;
        if (z < 0.f || !(pu[u] >= -0.5f && pu[u] < umax && pv[u] >= -0.5f && pv[u] < vmax)) {
          ++dropped;
          continue;
        }
        const int ub = static_cast<int>(pu[u] + 0.5f), vb = static_cast<int>(pv[u] + 0.5f);
        float& cell = zb.ptr<float>(vb)[ub];
        if (cell == 0.f || z < cell) cell = z;
      }
    }
    ws.dropped[task] = dropped;
  };
  detail::two_tasks(params_.num_threads, project);

  // The two z-buffers merged into zbuf (and its copy, out.depth, that crack closing writes), half
  // of B's rows per task; crack closing reads the rows next to its band, so it starts after.
  out.filled.create(hb, wb, CV_8UC1);
  if (params_.close_cracks) out.depth.create(hb, wb, CV_32FC1);
  auto merge = [&](int task) {
    const int v0 = task == 0 ? 0 : half_b, v1 = task == 0 ? half_b : hb;
    for (int v = v0; v < v1; ++v) {
      float* a = zbuf.ptr<float>(v);
      if (split) {
        const float* b = ws.zbuf1.ptr<float>(v);
        for (int u = 0; u < wb; ++u)
          if (b[u] != 0.f && (a[u] == 0.f || b[u] < a[u])) a[u] = b[u];
      }
      if (params_.close_cracks) std::copy(a, a + wb, out.depth.ptr<float>(v));
      std::fill_n(out.filled.ptr<std::uint8_t>(v), wb, std::uint8_t{0});
    }
  };
  detail::two_tasks(params_.num_threads, merge);
  out.filled_px = 0;
  out.dropped_px = ws.dropped[0] + ws.dropped[1];
  if (params_.close_cracks) {
    auto close = [&](int task) {
      const int v0 = task == 0 ? 0 : half_b, v1 = task == 0 ? half_b : hb;
      ws.filled[task] = close_cracks(zbuf, params_.crack_depth_tol, v0, v1, out.depth, out.filled);
    };
    detail::two_tasks(params_.num_threads, close);
    out.filled_px = ws.filled[0] + ws.filled[1];
  }
  out.valid_px = cv::countNonZero(out.depth);
}

}  // namespace trav
