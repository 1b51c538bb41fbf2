// GuidedDensifier: the fast guided filter (He & Sun 2015, Alg. 2) on inverse depth as a normalised
// convolution. operator() runs the steps: copy_measured (the measured pixels and (V/D, V)),
// subsample, window_stats, box means, window_coefficients (He 2013 Eq. 19-20), box means of the
// coefficients (Eq. 21), reach_and_bounds, fill_holes (joint-bilateral upsampling of the
// coefficients into the holes within reach).
#include "traversable/guided_densifier.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "enhance/grid_filters.hpp"
#include "parallel.hpp"
#include "traversable/errors.hpp"

namespace trav {

namespace {

std::string field(const char* name, double value) {
  std::ostringstream os;
  os << "GuidedDensifier::Params::" << name << " = " << value << ": ";
  return os.str();
}

// Channels of the product image whose box means the guided filter needs (He 2013, Eq. 19-21):
// mean I (3), mean p_num, mean p_den, mean I I^T (6, upper triangle), mean I p_num (3), mean I
// p_den (3).
constexpr int kStats = 17;
// Coefficients per window: a_num (3), b_num, a_den (3), b_den.
constexpr int kCoef = 8;

}  // namespace

std::vector<std::string> GuidedDensifier::Params::validate() const {
  std::vector<std::string> p;
  if (radius_px < 2 || radius_px > 128)
    p.push_back(field("radius_px", radius_px) + "must be in [2, 128]");
  if (subsample < 1 || subsample > 8)
    p.push_back(field("subsample", subsample) + "must be in [1, 8]");
  else if (radius_px / subsample < 1)
    p.push_back(field("radius_px", radius_px) + "must be >= subsample (" +
                std::to_string(subsample) + ")");
  if (!(eps > 0.f)) p.push_back(field("eps", eps) + "must be > 0");
  if (!(min_confidence > 0.f && min_confidence <= 1.f))
    p.push_back(field("min_confidence", min_confidence) + "must be in (0, 1]");
  if (!(edge_sigma >= 0.f)) p.push_back(field("edge_sigma", edge_sigma) + "must be >= 0");
  if (!(range_limit_m >= 0.f)) p.push_back(field("range_limit_m", range_limit_m) + "must be >= 0");
  if (!(range_guard_m >= 0.f)) p.push_back(field("range_guard_m", range_guard_m) + "must be >= 0");
  if (num_threads < 1 || num_threads > 2)
    p.push_back(field("num_threads", num_threads) + "must be 1 or 2");
  if (max_fill_radius_px < 0)
    p.push_back(field("max_fill_radius_px", max_fill_radius_px) + "must be >= 0");
  if (!(min_depth_m > 0.f)) p.push_back(field("min_depth_m", min_depth_m) + "must be > 0");
  if (!(max_depth_m > min_depth_m))
    p.push_back(field("max_depth_m", max_depth_m) + "must be > min_depth_m");
  return p;
}

GuidedDensifier::GuidedDensifier(Params params) : params_(params) {
  throw_if_problems("GuidedDensifier", params_.validate());
}

struct GuidedDensifier::Workspace::Scratch {
  cv::Mat guide3;            // CV_8UC3 copy of a grey guide
  cv::Mat dv_full;           // CV_32FC2 (D*V, V) at full resolution
  cv::Mat guide_lo;          // CV_8UC3 subsampled guide
  cv::Mat dv_lo;             // CV_32FC2 subsampled (D*V, V)
  cv::Mat stats;             // CV_32FC(16) products before box filtering
  cv::Mat stats_mean;        // box-filtered products
  cv::Mat coef;              // CV_32FC(8) (a_num rgb, b_num, a_den rgb, b_den)
  cv::Mat coef_mean;         // box-filtered coefficients
  cv::Mat reach;             // CV_8UC1 subsampled: a measurement within the fill radius
  cv::Mat any_lo;            // CV_8UC1 subsampled: cell holds a measurement
  cv::Mat zmin_lo, zmax_lo;  // CV_32FC1 subsampled bounds of measured depth in the support
  // Scratch of the grid filters (enhance/grid_filters.hpp), one per type so none is recreated.
  cv::Mat guide_acc[2], dv_acc[2], stats_rows, coef_rows, stats_acc, coef_acc, tmp_f32, tmp_u8;
  int count[2] = {0, 0};      // per task: measured pixels, then filled pixels
  int reachable[2] = {0, 0};  // per task: holes within reach
  std::vector<int> x0;        // per full-res column: left subsampled column of the bilinear tap
  std::vector<float> wx;      // per full-res column: weight of the right tap
};

GuidedDensifier::Workspace::Workspace() = default;
GuidedDensifier::Workspace::~Workspace() = default;
GuidedDensifier::Workspace::Workspace(Workspace&&) noexcept = default;
GuidedDensifier::Workspace& GuidedDensifier::Workspace::operator=(Workspace&&) noexcept = default;

namespace {

using Params = GuidedDensifier::Params;
using Scratch = GuidedDensifier::Workspace::Scratch;
constexpr float k255 = 1.f / 255.f;

// 1. Full resolution: (V/D, V), the output's measured pixels and their source codes. The filter
// averages inverse depth: on a plane 1/z is affine in (u, v), so a (weighted) mean of it is
// exact to first order at the window's centroid, while a mean of z itself is biased on a floor
// whose depth grows quadratically towards the horizon (measured: 3.1 % -> see docs).
// Returns the measured pixels.
// Rows [v0, v1); the caller has created dv_full, out.depth and out.source.
int copy_measured(const Params& P, const GuidedDensifier::Input& in, int v0, int v1, Scratch& ws,
                  GuidedDensifier::Result& out) {
  const int W = in.depth.cols;
  const float zmin = P.min_depth_m, zmax = P.max_depth_m;
  const auto kSensor = static_cast<std::uint8_t>(DepthSource::Sensor);
  int n_valid = 0;
  for (int v = v0; v < v1; ++v) {
    const float* d = in.depth.ptr<float>(v);
    const std::uint8_t* src = in.source.empty() ? nullptr : in.source.ptr<std::uint8_t>(v);
    float* dv = ws.dv_full.ptr<float>(v);
    float* od = out.depth.ptr<float>(v);
    std::uint8_t* os = out.source.ptr<std::uint8_t>(v);
    for (int u = 0; u < W; ++u) {
      const bool ok = d[u] >= zmin && d[u] <= zmax;  // false for NaN
      dv[2 * u] = ok ? 1.f / d[u] : 0.f;
      dv[2 * u + 1] = ok ? 1.f : 0.f;
      od[u] = ok ? d[u] : 0.f;
      os[u] = ok ? (src && src[u] ? src[u] : kSensor) : 0;
      n_valid += ok;
    }
  }
  return n_valid;
}

// 2. The products of the subsampled guide I and inputs p whose box means the filter needs.
void window_stats(int wl, int hl, Scratch& ws) {
  ws.stats.create(hl, wl, CV_32FC(kStats));
  for (int y = 0; y < hl; ++y) {
    const std::uint8_t* g = ws.guide_lo.ptr<std::uint8_t>(y);
    const float* p = ws.dv_lo.ptr<float>(y);
    float* st = ws.stats.ptr<float>(y);
    for (int x = 0; x < wl; ++x, st += kStats) {
      const float b = g[3 * x] * k255, gr = g[3 * x + 1] * k255, r = g[3 * x + 2] * k255;
      const float pn = p[2 * x], pd = p[2 * x + 1];
      st[0] = r;
      st[1] = gr;
      st[2] = b;
      st[3] = pn;
      st[4] = pd;
      st[5] = r * r;
      st[6] = r * gr;
      st[7] = r * b;
      st[8] = gr * gr;
      st[9] = gr * b;
      st[10] = b * b;
      st[11] = r * pn;
      st[12] = gr * pn;
      st[13] = b * pn;
      st[14] = r * pd;
      st[15] = gr * pd;
      st[16] = b * pd;
    }
  }
}

// 3. Per-window linear coefficients, He 2013 Eq. 19-20 with a colour guide:
// a = (Sigma + eps U)^-1 cov(I, p), b = mean(p) - a . mean(I).
// Rows [y0, y1); the caller has created ws.coef.
void window_coefficients(const Params& P, int wl, int y0, int y1, Scratch& ws) {
  const float eps = P.eps;
  for (int y = y0; y < y1; ++y) {
    const float* m = ws.stats_mean.ptr<float>(y);
    float* c = ws.coef.ptr<float>(y);
    for (int x = 0; x < wl; ++x, m += kStats, c += kCoef) {
      const float mr = m[0], mg = m[1], mb = m[2], mpn = m[3], mpd = m[4];
      const float srr = m[5] - mr * mr + eps, srg = m[6] - mr * mg, srb = m[7] - mr * mb;
      const float sgg = m[8] - mg * mg + eps, sgb = m[9] - mg * mb, sbb = m[10] - mb * mb + eps;
      // Symmetric 3x3 inverse by cofactors (positive definite thanks to eps).
      const float i00 = sgg * sbb - sgb * sgb, i01 = srb * sgb - srg * sbb,
                  i02 = srg * sgb - srb * sgg;
      const float i11 = srr * sbb - srb * srb, i12 = srg * srb - srr * sgb,
                  i22 = srr * sgg - srg * srg;
      const float inv_det = 1.f / (srr * i00 + srg * i01 + srb * i02);
      const float cn0 = m[11] - mr * mpn, cn1 = m[12] - mg * mpn, cn2 = m[13] - mb * mpn;
      const float cd0 = m[14] - mr * mpd, cd1 = m[15] - mg * mpd, cd2 = m[16] - mb * mpd;
      const float an0 = (i00 * cn0 + i01 * cn1 + i02 * cn2) * inv_det;
      const float an1 = (i01 * cn0 + i11 * cn1 + i12 * cn2) * inv_det;
      const float an2 = (i02 * cn0 + i12 * cn1 + i22 * cn2) * inv_det;
      const float ad0 = (i00 * cd0 + i01 * cd1 + i02 * cd2) * inv_det;
      const float ad1 = (i01 * cd0 + i11 * cd1 + i12 * cd2) * inv_det;
      const float ad2 = (i02 * cd0 + i12 * cd1 + i22 * cd2) * inv_det;
      c[0] = an0;
      c[1] = an1;
      c[2] = an2;
      c[3] = mpn - (an0 * mr + an1 * mg + an2 * mb);
      c[4] = ad0;
      c[5] = ad1;
      c[6] = ad2;
      c[7] = mpd - (ad0 * mr + ad1 * mg + ad2 * mb);
    }
  }
}

// 4. Reach of the measurements on the subsampled grid: a cell within ceil(R / s) cells of a cell
// with at least one measurement; and the depth bounds within the filter's support.
void reach_and_bounds(const Params& P, int wl, int hl, int rl, Scratch& ws) {
  const int s = P.subsample;
  ws.any_lo.create(hl, wl, CV_8UC1);
  for (int y = 0; y < hl; ++y) {
    const float* p = ws.dv_lo.ptr<float>(y);
    std::uint8_t* a = ws.any_lo.ptr<std::uint8_t>(y);
    for (int x = 0; x < wl; ++x) a[x] = p[2 * x + 1] > 0.f ? 255 : 0;
  }
  // Bounds of the measured depth within the filter's support (two box passes: 2 rl cells): a
  // filled value is clamped into them, because the linear model can overshoot where texture inside
  // one surface correlates with its holes; the ratio of the normalised convolution itself is a
  // weighted mean and stays inside.
  ws.zmin_lo.create(hl, wl, CV_32FC1);
  ws.zmax_lo.create(hl, wl, CV_32FC1);
  for (int y = 0; y < hl; ++y) {
    const float* p = ws.dv_lo.ptr<float>(y);
    float* lo = ws.zmin_lo.ptr<float>(y);
    float* hi = ws.zmax_lo.ptr<float>(y);
    for (int x = 0; x < wl; ++x) {
      const bool any = p[2 * x + 1] > 0.f;
      const float z = any ? p[2 * x + 1] / p[2 * x] : 0.f;  // mean inverse depth -> depth
      lo[x] = any ? z : std::numeric_limits<float>::max();
      hi[x] = z;
    }
  }
  detail::min_filter_replicate(ws.zmin_lo, 2 * rl, ws.tmp_f32);
  detail::max_filter_replicate(ws.zmax_lo, 2 * rl, ws.tmp_f32);

  const int kr = (P.max_fill_radius_px + s - 1) / s;
  detail::max_filter_zero(ws.any_lo, kr, ws.tmp_u8, ws.reach);
}

// 5. Holes filled (He & Sun 2015, Alg. 2: f_upsample): bilinear taps of the coefficient maps,
// full-res columns, weighted by colour (joint-bilateral), within reach and the depth bounds.
// Returns the filled pixels; `reachable` the holes within reach.
// The bilinear taps' left column and right weight per full-res column (fill_holes reads them).
void tap_columns(int W, int wl, Scratch& ws) {
  const float sx = static_cast<float>(wl) / static_cast<float>(W);
  ws.x0.resize(static_cast<std::size_t>(W));
  ws.wx.resize(static_cast<std::size_t>(W));
  for (int u = 0; u < W; ++u) {
    const float xf =
        std::clamp((static_cast<float>(u) + 0.5f) * sx - 0.5f, 0.f, static_cast<float>(wl - 1));
    const int x0 = std::min(static_cast<int>(xf), std::max(0, wl - 2));
    ws.x0[static_cast<std::size_t>(u)] = x0;
    ws.wx[static_cast<std::size_t>(u)] = wl > 1 ? xf - static_cast<float>(x0) : 0.f;
  }
}

// Rows v0, v0 + step, ... of the output (tap_columns has run).
int fill_holes(const Params& P, const cv::Mat& guide_full, int wl, int hl, int v0, int step,
               const Scratch& ws, GuidedDensifier::Result& out, int& reachable_out) {
  const int W = out.depth.cols, H = out.depth.rows;
  const float zmin = P.min_depth_m, zmax = P.max_depth_m;
  const cv::Mat* guide = &guide_full;
  const auto kFilled = static_cast<std::uint8_t>(DepthSource::Filled);
  const float sy = static_cast<float>(hl) / static_cast<float>(H);
  const float min_conf = P.min_confidence;
  const float far_guard =
      P.range_limit_m > 0.f ? P.range_limit_m - P.range_guard_m : std::numeric_limits<float>::max();
  const float inv_sigma2 = P.edge_sigma > 0.f ? 1.f / (P.edge_sigma * P.edge_sigma) : 0.f;
  const int x1_off = wl > 1 ? kCoef : 0;
  int filled = 0, reachable = 0;
  for (int v = v0; v < H; v += step) {
    const float yf =
        std::clamp((static_cast<float>(v) + 0.5f) * sy - 0.5f, 0.f, static_cast<float>(hl - 1));
    const int y0 = std::min(static_cast<int>(yf), std::max(0, hl - 2));
    const int y1 = std::min(y0 + 1, hl - 1);
    const float wy = yf - static_cast<float>(y0);
    const float* c0 = ws.coef_mean.ptr<float>(y0);
    const float* c1 = ws.coef_mean.ptr<float>(y1);
    const int yn = std::min(static_cast<int>(yf + 0.5f), hl - 1);
    const std::uint8_t* reach = ws.reach.ptr<std::uint8_t>(yn);
    const float* zlo = ws.zmin_lo.ptr<float>(yn);
    const float* zhi = ws.zmax_lo.ptr<float>(yn);
    const std::uint8_t* g = guide->ptr<std::uint8_t>(v);
    const std::uint8_t* gl0 = ws.guide_lo.ptr<std::uint8_t>(y0);
    const std::uint8_t* gl1 = ws.guide_lo.ptr<std::uint8_t>(y1);
    float* od = out.depth.ptr<float>(v);
    std::uint8_t* os = out.source.ptr<std::uint8_t>(v);
    for (int u = 0; u < W; ++u) {
      if (os[u] != 0) continue;
      const int x0 = ws.x0[static_cast<std::size_t>(u)];
      const float wxu = ws.wx[static_cast<std::size_t>(u)];
      const int xn = std::min(static_cast<int>(static_cast<float>(x0) + wxu + 0.5f), wl - 1);
      if (!reach[xn] || zhi[xn] >= far_guard) continue;
      ++reachable;
      const float b = g[3 * u] * k255, gr = g[3 * u + 1] * k255, r = g[3 * u + 2] * k255;
      // Joint-bilateral upsampling of the coefficients (Kopf et al. 2007): each bilinear tap is
      // down-weighted by the colour distance between this pixel and the tap's subsampled guide, so
      // a pixel next to a colour edge takes the linear model of its own side. Plain bilinear taps
      // (He & Sun 2015) mix both sides' models within one cell of the edge.
      const int x1 = x0 + (x1_off != 0 ? 1 : 0);
      const std::uint8_t* t[4] = {gl0 + 3 * x0, gl0 + 3 * x1, gl1 + 3 * x0, gl1 + 3 * x1};
      float w[4] = {(1.f - wxu) * (1.f - wy), wxu * (1.f - wy), (1.f - wxu) * wy, wxu * wy};
      float wsum = 0.f;
      for (int i = 0; i < 4; ++i) {
        const float db = t[i][0] * k255 - b, dg = t[i][1] * k255 - gr, dr = t[i][2] * k255 - r;
        w[i] *= 1.f / (1.f + (db * db + dg * dg + dr * dr) * inv_sigma2) + 1e-6f;
        wsum += w[i];
      }
      const float* a00 = c0 + x0 * kCoef;
      const float* a10 = c1 + x0 * kCoef;
      float k[kCoef];
      for (int i = 0; i < kCoef; ++i)
        k[i] = (w[0] * a00[i] + w[1] * a00[x1_off + i] + w[2] * a10[i] + w[3] * a10[x1_off + i]) /
               wsum;
      const float num = k[0] * r + k[1] * gr + k[2] * b + k[3];
      const float den = k[4] * r + k[5] * gr + k[6] * b + k[7];
      if (!(den >= min_conf)) continue;
      if (!(num > 0.f)) continue;
      const float z = std::clamp(den / num, zlo[xn], std::max(zlo[xn], zhi[xn]));
      if (!(z >= zmin && z <= zmax)) continue;
      od[u] = z;
      os[u] = kFilled;
      ++filled;
    }
  }
  reachable_out = reachable;
  return filled;
}

}  // namespace

void GuidedDensifier::operator()(const Input& in, Workspace& wsp, Result& out) const {
  if (in.depth.type() != CV_32FC1 || in.depth.empty())
    throw InputError("GuidedDensifier: depth must be a non-empty CV_32FC1 image");
  if ((in.guide.type() != CV_8UC3 && in.guide.type() != CV_8UC1) ||
      in.guide.size() != in.depth.size()) {
    std::ostringstream os;
    os << "GuidedDensifier: guide must be CV_8UC3 or CV_8UC1 of the depth size " << in.depth.cols
       << "x" << in.depth.rows << ", got type " << in.guide.type() << " " << in.guide.cols << "x"
       << in.guide.rows;
    throw InputError(os.str());
  }
  if (!in.source.empty() && (in.source.type() != CV_8UC1 || in.source.size() != in.depth.size()))
    throw InputError("GuidedDensifier: source map must be empty or CV_8UC1 of the depth size");

  if (!wsp.scratch_) wsp.scratch_ = std::make_unique<Workspace::Scratch>();
  Scratch& ws = *wsp.scratch_;
  const int W = in.depth.cols, H = in.depth.rows;
  const int s = params_.subsample;
  const int wl = std::max(1, (W + s / 2) / s), hl = std::max(1, (H + s / 2) / s);
  const cv::Mat* guide = &in.guide;
  if (in.guide.type() == CV_8UC1) {
    cv::cvtColor(in.guide, ws.guide3, cv::COLOR_GRAY2BGR);
    guide = &ws.guide3;
  }

  // Every step runs as two tasks (Params::num_threads; one after the other on one thread): the
  // full-resolution ones on two sets of rows, the subsampled grid's as two independent chains.
  // Each task writes only its own rows or buffers, so the output is the same for 1 and 2 threads.
  // A frame whose size is a multiple of 2 s (640x480) is banded and takes the allocation-free
  // area mean; other sizes (KITTI's 1241x376) are copied in one task and resampled by OpenCV's
  // general area resampling, which allocates.
  const bool grid = W == wl * s && H == hl * s && hl >= 2;
  const int band_lo = grid ? (hl / 2) : 0;  // subsampled rows of the first band
  const int band = grid ? band_lo * s : H;  // full-resolution rows of the first band
  ws.dv_full.create(H, W, CV_32FC2);
  out.depth.create(H, W, CV_32FC1);
  out.source.create(H, W, CV_8UC1);
  if (grid) {
    ws.guide_lo.create(hl, wl, guide->type());
    ws.dv_lo.create(hl, wl, CV_32FC2);
  }
  // 1 + subsampling (He & Sun 2015, Alg. 2: f_subsample). The area mean gives cell means:
  // mean(V/D) and mean(V), so their ratio is the mean measured inverse depth of the cell.
  detail::two_tasks(params_.num_threads, [&](int t) {
    const int v0 = t == 0 ? 0 : band, v1 = t == 0 ? band : H;
    ws.count[t] = copy_measured(params_, in, v0, v1, ws, out);
    if (!grid || v1 <= v0) return;
    const cv::Range rows(v0, v1), lo(v0 / s, v1 / s);
    cv::Mat guide_lo = ws.guide_lo.rowRange(lo), dv_lo = ws.dv_lo.rowRange(lo);
    detail::area_mean((*guide)(rows, cv::Range::all()), s, ws.guide_acc[t], guide_lo);
    detail::area_mean(ws.dv_full.rowRange(rows), s, ws.dv_acc[t], dv_lo);
  });
  const int n_valid = ws.count[0] + ws.count[1];
  out.input_valid_px = n_valid;
  out.filled_px = 0;
  out.reachable_holes_px = 0;
  if (params_.max_fill_radius_px == 0 || n_valid == 0) {
    out.valid_px = n_valid;
    out.density_in_range = n_valid > 0 ? 1.f : 0.f;
    return;
  }
  if (!grid) {
    cv::resize(*guide, ws.guide_lo, cv::Size(wl, hl), 0, 0, cv::INTER_AREA);
    cv::resize(ws.dv_full, ws.dv_lo, cv::Size(wl, hl), 0, 0, cv::INTER_AREA);
  }

  // 2-4 on the subsampled grid: the products (2) beside the reach and bounds (4), then the box
  // means and the coefficients (3) each split in two.
  const int rl = std::max(1, params_.radius_px / s);
  const int threads = params_.num_threads;
  detail::two_tasks(threads, [&](int t) {
    if (t == 1) {
      reach_and_bounds(params_, wl, hl, rl, ws);
      tap_columns(W, wl, ws);
      return;
    }
    window_stats(wl, hl, ws);
  });
  detail::box_mean_reflect(ws.stats, rl, ws.stats_rows, ws.stats_acc, ws.stats_mean, threads);
  ws.coef.create(hl, wl, CV_32FC(kCoef));
  detail::two_tasks(threads, [&](int t) {
    window_coefficients(params_, wl, t == 0 ? 0 : hl / 2, t == 0 ? hl / 2 : hl, ws);
  });
  // He 2013 Eq. 21: average the coefficients of all windows covering a pixel.
  detail::box_mean_reflect(ws.coef, rl, ws.coef_rows, ws.coef_acc, ws.coef_mean, threads);

  // 5 on every other row (even, odd): the holes are not spread evenly over the image (a sky's
  // are out of reach), but they are over alternate rows.
  detail::two_tasks(params_.num_threads, [&](int t) {
    ws.count[t] = fill_holes(params_, *guide, wl, hl, t, 2, ws, out, ws.reachable[t]);
  });
  const int filled = ws.count[0] + ws.count[1];
  const int reachable = ws.reachable[0] + ws.reachable[1];
  out.filled_px = filled;
  out.reachable_holes_px = reachable;
  out.valid_px = n_valid + filled;
  out.density_in_range =
      static_cast<float>(out.valid_px) / static_cast<float>(std::max(1, n_valid + reachable));
}

}  // namespace trav
