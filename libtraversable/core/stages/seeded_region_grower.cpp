#include "traversable/seeded_region_grower.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr const char* kCtx = "SeededRegionGrower::Params::";

template <typename T>
void check(std::vector<std::string>& problems, bool ok, const char* field, T value, const char* rule) {
  if (ok) return;
  std::ostringstream os;
  os << kCtx << field << " = " << value << ": must be " << rule;
  problems.push_back(os.str());
}

std::vector<std::string> validate(const SeededRegionGrower::Params& p) {
  std::vector<std::string> pr;
  // NaN fails every comparison below, so a NaN parameter is always reported.
  check(pr, p.hue_loose_deg > 0.f && p.hue_loose_deg <= 90.f, "hue_loose_deg", p.hue_loose_deg, "in (0, 90]");
  check(pr, p.hue_strict_deg > 0.f && p.hue_strict_deg <= p.hue_loose_deg, "hue_strict_deg", p.hue_strict_deg,
        "in (0, hue_loose_deg]");
  check(pr, p.saturation_gate >= 0.f && p.saturation_gate <= 1.f, "saturation_gate", p.saturation_gate, "in [0, 1]");
  check(pr, p.value_min >= 0.f && p.value_min <= 1.f, "value_min", p.value_min, "in [0, 1]");
  check(pr, p.grey_loose > 0.f && p.grey_loose <= 1.f, "grey_loose", p.grey_loose, "in (0, 1]");
  check(pr, p.grey_strict > 0.f && p.grey_strict <= p.grey_loose, "grey_strict", p.grey_strict, "in (0, grey_loose]");
  check(pr, p.canny_low >= 0.0, "canny_low", p.canny_low, ">= 0");
  check(pr, p.canny_high >= p.canny_low, "canny_high", p.canny_high, ">= canny_low");
  check(pr, p.ground_height_tol_m > 0.f, "ground_height_tol_m", p.ground_height_tol_m, "> 0");
  check(pr, p.max_height_step_m > 0.f, "max_height_step_m", p.max_height_step_m, "> 0");
  check(pr, p.max_depth_step_ratio > 0.f, "max_depth_step_ratio", p.max_depth_step_ratio, "> 0");
  check(pr, p.max_range_m > 0.f, "max_range_m", p.max_range_m, "> 0");
  check(pr, p.blur_ksize >= 1 && p.blur_ksize % 2 == 1 && p.blur_ksize <= 31, "blur_ksize", p.blur_ksize,
        "odd and in [1, 31]");
  check(pr, p.num_threads >= 1 && p.num_threads <= 2, "num_threads", p.num_threads, "in [1, 2]");
  check(pr, p.seed_model_min_fraction >= 0.f && p.seed_model_min_fraction <= 0.1f, "seed_model_min_fraction",
        p.seed_model_min_fraction, "in [0, 0.1]");
  check(pr, p.shadow_run_px >= 0 && p.shadow_run_px <= 64, "shadow_run_px", p.shadow_run_px, "in [0, 64]");
  check(pr, p.soft_edge_value >= 0.f && p.soft_edge_value <= 1.f, "soft_edge_value", p.soft_edge_value, "in [0, 1]");
  check(pr, p.soft_edge_span_px >= 2 && p.soft_edge_span_px <= 16 && p.soft_edge_span_px % 2 == 0, "soft_edge_span_px",
        p.soft_edge_span_px, "even and in [2, 16]");
  check(pr, p.overhang_min_height_m > p.ground_height_tol_m && p.overhang_min_height_m < 2.9f, "overhang_min_height_m",
        p.overhang_min_height_m, "> ground_height_tol_m and < 2.9");
  check(pr, p.head_clearance_m == 0.f || (p.head_clearance_m >= p.overhang_min_height_m + 0.1f && p.head_clearance_m <= 3.f),
        "head_clearance_m", p.head_clearance_m, "0 (off) or in [overhang_min_height_m + 0.1, 3]");
  check(pr, p.overhang_min_points >= 1 && p.overhang_min_points <= 1000, "overhang_min_points", p.overhang_min_points,
        "in [1, 1000]");
  check(pr, p.no_depth_min_range_m >= 0.f && p.no_depth_min_range_m < p.max_range_m, "no_depth_min_range_m",
        p.no_depth_min_range_m, ">= 0 and < max_range_m");
  return pr;
}

// The message is built only on failure: the per-frame check must not allocate.
template <typename Message>
void require(bool ok, Message&& what) {
  if (!ok) throw InputError("SeededRegionGrower: " + std::string(what()));
}

std::string size_str(const cv::Mat& m) { return std::to_string(m.cols) + "x" + std::to_string(m.rows); }

void check_input(const SeededRegionGrower::Input& in) {
  require(!in.color.empty() && in.color.type() == CV_8UC3,
          [&] { return "colour image must be a non-empty CV_8UC3 BGR image"; });
  const cv::Size sz = in.color.size();
  require(in.prelim_mask.type() == CV_8UC1 && in.prelim_mask.size() == sz, [&] {
    return "preliminary mask must be CV_8UC1 of the colour size " + size_str(in.color) + ", got " +
           size_str(in.prelim_mask);
  });
  require(in.cloud.type() == CV_32FC3 && in.cloud.size() == sz, [&] {
    return "cloud must be CV_32FC3 of the colour size " + size_str(in.color) + ", got " + size_str(in.cloud);
  });
  require(in.depth.type() == CV_32FC1 && in.depth.size() == sz, [&] {
    return "depth must be CV_32FC1 of the colour size " + size_str(in.color) + ", got " + size_str(in.depth);
  });
  require(in.K.width == sz.width && in.K.height == sz.height && in.K.fx > 0 && in.K.fy > 0, [&] {
    return "intrinsics " + std::to_string(in.K.width) + "x" + std::to_string(in.K.height) +
           " (fx, fy > 0) must match the colour size " + size_str(in.color);
  });
  require(std::isfinite(in.camera_height_m) && in.plane.n.allFinite() && std::isfinite(in.plane.d),
          [&] { return "camera height and plane must be finite"; });
  require(in.color.isContinuous() && in.prelim_mask.isContinuous() && in.cloud.isContinuous() &&
              in.depth.isContinuous(),
          [&] { return "images must be continuous (no ROI views)"; });
}

// Circular dilation of the occupied hue bins by `r` bins, expanded to a 256-entry LUT on the
// OpenCV HSV_FULL hue scale (0..255 = 0..360 deg).
void build_hue_lut(const std::array<int, SeededRegionGrower::kHueBins>& hist, int min_count, int r,
                   std::array<std::uint8_t, 256>& lut) {
  constexpr int n = SeededRegionGrower::kHueBins;
  std::array<std::uint8_t, n> ok{};
  for (int b = 0; b < n; ++b) {
    if (hist[b] < min_count) continue;
    for (int k = -r; k <= r; ++k) ok[((b + k) % n + n) % n] = 1;
  }
  for (int h = 0; h < 256; ++h) lut[h] = ok[h * n / 256];
}

// Chebyshev dilation of the occupied (value, chroma) bins by `r` bins: two separable max passes.
// Hand-written because the tables are 64x64 bytes; cv::dilate would allocate a kernel per call.
void build_grey_lut(const std::array<int, SeededRegionGrower::kGreyBins * SeededRegionGrower::kGreyBins>& hist,
                    int min_count, int r, std::array<std::uint8_t, 4096>& tmp, std::array<std::uint8_t, 4096>& lut) {
  constexpr int n = SeededRegionGrower::kGreyBins;
  for (int v = 0; v < n; ++v) {
    for (int c = 0; c < n; ++c) {
      std::uint8_t m = 0;
      for (int k = std::max(0, c - r); k <= std::min(n - 1, c + r) && !m; ++k) m = hist[v * n + k] >= min_count;
      tmp[v * n + c] = m;
    }
  }
  for (int v = 0; v < n; ++v) {
    for (int c = 0; c < n; ++c) {
      std::uint8_t m = 0;
      for (int k = std::max(0, v - r); k <= std::min(n - 1, v + r) && !m; ++k) m = tmp[k * n + c];
      lut[v * n + c] = m;
    }
  }
}

constexpr std::uint8_t kBarrier = 1;   // never grown into
constexpr std::uint8_t kHasDepth = 2;  // has a world point (within the ground tolerance)
constexpr std::uint8_t kVisited = 4;   // in the region (seed or grown)
constexpr std::uint8_t kOverhung = 8;  // ground under overhead structure: barrier, and never a seed

// Chroma (max - min of RGB) on 0..255 from HSV: C = S * V / 255.
inline int chroma(const std::uint8_t* hsv) { return (hsv[1] * hsv[2] + 127) / 255; }

}  // namespace

SeededRegionGrower::SeededRegionGrower(Params params) : params_(params) {
  throw_if_problems("SeededRegionGrower", validate(params_));
}

SeededRegionGrower::Params SeededRegionGrower::indoor() {
  Params p;
  return p;
}

SeededRegionGrower::Params SeededRegionGrower::outdoor() {
  Params p;
  // Soft edges and the barrier margin stop colour-only growth at faint boundaries; on real asphalt
  // (KITTI um_000000) they cut the far ego-lane recall from 0.93 to 0.68 / 0.79, while the outdoor
  // simulator scenes meet their precision without them (docs/stages/grower_and_sonifier.md).
  p.soft_edge_value = 0.f;
  p.colour_only_barrier_margin = false;
  p.ground_height_tol_m = 0.08f;  // rougher ground, noisier long-range depth
  p.max_height_step_m = 0.05f;
  p.max_range_m = 40.f;
  return p;
}

void SeededRegionGrower::operator()(const Input& in, Workspace& ws, Result& out) const {
  check_input(in);
  const Params& P = params_;
  const int W = in.color.cols;
  const int H = in.color.rows;
  const int N = W * H;

  // --- Per-frame images: blur, HSV, grey, Canny (OpenCV). HSV_FULL puts hue on 0..255 for 360 deg,
  // twice the resolution of the 0..180 scale.
  if (P.blur_ksize > 1) {
    cv::GaussianBlur(in.color, ws.blurred, cv::Size(P.blur_ksize, P.blur_ksize), 0.0);
  } else {
    in.color.copyTo(ws.blurred);
  }

  // --- Per-pixel labels, one pass: height above the plane (NaN where no point) and the barrier bit
  // (Canny edges join it in the seed pass below):
  //  - world point farther than ground_height_tol_m from the plane (obstacle or drop-off: never
  //    traversable, whatever its colour);
  //  - no world point and the pixel's ray does not meet the plane ahead within
  //    [no_depth_min_range_m, max_range_m]. Camera centre c = (0, 0, h); ray
  //    r(u, v) = R ((u - cx)/fx, (v - cy)/fy, 1) is linear in u along a row; it meets the plane ahead
  //    only if n.r < 0 (below the plane's horizon) and the camera is above the plane (n.c + d > 0).
  ws.height_above.create(H, W, CV_32FC1);
  ws.label.create(H, W, CV_8UC1);
  const Eigen::Vector3f n = in.plane.n;
  const float d = in.plane.d;
  const Eigen::Matrix3f& R = in.R_world_camera;
  const float cam_above = n.z() * in.camera_height_m + d;
  const float ifx = static_cast<float>(1.0 / in.K.fx), ify = static_cast<float>(1.0 / in.K.fy);
  const float cx = static_cast<float>(in.K.cx), cy = static_cast<float>(in.K.cy);
  const float max_range2 = P.max_range_m * P.max_range_m;
  const float min_range2 = P.no_depth_min_range_m * P.no_depth_min_range_m;
  const float tol = P.ground_height_tol_m;
  const Eigen::Vector3f du = R.col(0) * ifx;  // ray increment per pixel along a row
  const bool camera_above = cam_above > 0.f;  // else no ray meets the plane ahead
  const float cam2 = cam_above * cam_above;
  // Column state for the occlusion shadow: [0, W) shadow flag, [W, 2W) obstacle run, [2W, 3W) ground
  // run. Rows are labelled bottom-up so each column is scanned from near to far.
  if (ws.column_state.size() < static_cast<std::size_t>(3 * W)) ws.column_state.resize(static_cast<std::size_t>(3 * W));
  std::fill(ws.column_state.begin(), ws.column_state.begin() + 3 * W, std::uint8_t{0});
  std::uint8_t* shadow = ws.column_state.data();
  std::uint8_t* obst_run = shadow + W;
  std::uint8_t* ground_run = shadow + 2 * W;
  const int shadow_run = P.shadow_run_px;
  // Soft edges for colour-only pixels: the value (HSV V) changes by more than soft_edge_value
  // across a baseline of 2 * soft pixels, horizontally or vertically. The blur spreads a
  // real boundary (the far edge of a drop-off, the foot of a floor-coloured bin beyond the depth
  // range) over several pixels, so neither Canny (gradient per pixel below its low threshold) nor
  // the neighbour-to-neighbour colour test stops growth there; shading gradients on a floor change
  // far less over 2 * soft pixels. Pixels with depth never use it (height decides there).
  const int soft = P.soft_edge_value > 0.f ? P.soft_edge_span_px / 2 : 0;
  const int soft_thr = static_cast<int>(std::lround(P.soft_edge_value * 255.f));
  const std::uint8_t* hsv_data = nullptr;  // set once HSV exists (label_task runs after cvtColor)
  auto soft_edge = [&](int u, int v) {
    // Signed differences averaged over 5 pixels along the edge direction: a boundary keeps its
    // full step, texture and sensor noise average down.
    const int reach = soft + 2;
    int dh = 0, dv = 0;
    if (u >= reach && u + reach < W && v >= reach && v + reach < H) {
      const std::uint8_t* c0 = hsv_data + 3 * (v * W + u) + 2;
      const int sx = 3 * soft, sy = 3 * soft * W;
      for (int k = -2; k <= 2; ++k) {
        const std::uint8_t* row = c0 + 3 * k * W;
        dh += static_cast<int>(row[sx]) - static_cast<int>(row[-sx]);
        const std::uint8_t* col = c0 + 3 * k;
        dv += static_cast<int>(col[sy]) - static_cast<int>(col[-sy]);
      }
    } else {
      // Within `reach` of the image border: the same sums with coordinates clamped into the image,
      // so that a boundary reaching the border still stops growth there.
      auto val = [&](int x, int y) {
        x = std::clamp(x, 0, W - 1);
        y = std::clamp(y, 0, H - 1);
        return static_cast<int>(hsv_data[3 * (y * W + x) + 2]);
      };
      for (int k = -2; k <= 2; ++k) {
        dh += val(u + soft, v + k) - val(u - soft, v + k);
        dv += val(u + k, v + soft) - val(u + k, v - soft);
      }
    }
    return std::max(std::abs(dh), std::abs(dv)) > 5 * soft_thr;
  };
  // --- Head clearance (DESIGN.md: head-level hazards). One pass over a 1-in-4 subsample of the
  // cloud counts, per 0.1 m ground cell, points between overhang_min_height_m and head_clearance_m
  // (high) and points between the ground tolerance and overhang_min_height_m (low). A cell with
  // enough high points and few low ones has something overhead with free space under it: a table
  // top, a shelf. Walls and boxes reach down to the floor and fill `low` too, so the floor in front
  // of them (where depth noise smears their points) is not affected.
  const bool clearance = P.head_clearance_m > 0.f;
  constexpr int GC = kOverhangCells;
  constexpr float inv_cell = 1.f / kOverhangCellM;
  constexpr float gx0 = -0.5f * GC * kOverhangCellM;
  auto cell_of = [&](float x, float y) -> int {
    const float fx = (x - gx0) * inv_cell, fy = y * inv_cell;
    if (!(fx >= 0.f && fy >= 0.f && fx < static_cast<float>(GC) && fy < static_cast<float>(GC))) return -1;
    return static_cast<int>(fy) * GC + static_cast<int>(fx);
  };
  if (clearance) {
    if (ws.overhang_high.size() != static_cast<std::size_t>(GC * GC)) {
      ws.overhang_high.assign(static_cast<std::size_t>(GC * GC), 0);
      ws.overhang_low.assign(static_cast<std::size_t>(GC * GC), 0);
    } else {
      std::fill(ws.overhang_high.begin(), ws.overhang_high.end(), std::uint16_t{0});
      std::fill(ws.overhang_low.begin(), ws.overhang_low.end(), std::uint16_t{0});
    }
    const float h_over = P.overhang_min_height_m, h_head = P.head_clearance_m;
    for (int v = 0; v < H; v += 2) {
      const float* c = in.cloud.ptr<float>(v);
      for (int u = 0; u < W; u += 2) {
        const float* pt = c + 3 * u;
        const float hu = n.x() * pt[0] + n.y() * pt[1] + n.z() * pt[2] + d;
        if (!(hu > tol && hu < h_head)) continue;  // also skips NaN
        const int cell = cell_of(pt[0], pt[1]);
        if (cell < 0) continue;
        std::uint16_t& k = hu >= h_over ? ws.overhang_high[static_cast<std::size_t>(cell)]
                                        : ws.overhang_low[static_cast<std::size_t>(cell)];
        if (k < 65535) ++k;
      }
    }
  }
  const std::uint16_t* oh_high = clearance ? ws.overhang_high.data() : nullptr;
  const std::uint16_t* oh_low = clearance ? ws.overhang_low.data() : nullptr;
  const int oh_min = P.overhang_min_points;
  auto overhung = [&](float x, float y) {
    const int cell = cell_of(x, y);
    if (cell < 0) return false;
    const int hi = oh_high[cell];
    return hi >= oh_min && 8 * static_cast<int>(oh_low[cell]) <= hi;
  };
  auto label_task = [&] {
    hsv_data = ws.hsv.ptr<std::uint8_t>();
    for (int v = H - 1; v >= 0; --v) {
      const float* c = in.cloud.ptr<float>(v);
      float* h = ws.height_above.ptr<float>(v);
      std::uint8_t* lab = ws.label.ptr<std::uint8_t>(v);
      const Eigen::Vector3f r0 = R * Eigen::Vector3f(-cx * ifx, (v - cy) * ify, 1.f);
      const float nr0 = n.dot(r0), dnr = n.dot(du);
      for (int u = 0; u < W; ++u) {
        const float hu = n.x() * c[3 * u] + n.y() * c[3 * u + 1] + n.z() * c[3 * u + 2] + d;
        h[u] = hu;
        bool barrier;
        std::uint8_t depth_bit = 0, over_bit = 0;
        if (hu == hu) {
          barrier = std::fabs(hu) > tol;
          depth_bit = kHasDepth;
          if (!barrier && clearance && overhung(c[3 * u], c[3 * u + 1])) {
            barrier = true;
            over_bit = kOverhung;
          }
          if (shadow_run > 0) {
            std::uint8_t& own = barrier ? obst_run[u] : ground_run[u];
            std::uint8_t& other = barrier ? ground_run[u] : obst_run[u];
            other = 0;
            if (own < 255) ++own;
            if (own >= shadow_run) shadow[u] = barrier ? 1 : 0;
          }
        } else if (shadow[u]) {
          barrier = true;  // seen only past an obstacle in this column: no colour-only growth
        } else {
          // Ground point t (rx, ry) with t = cam_above / -n.r; its squared horizontal range
          // t^2 (rx^2 + ry^2) is compared multiplied through by (n.r)^2: no division per pixel.
          const float fu = static_cast<float>(u);
          const float nr = nr0 + fu * dnr;
          const float rx = r0.x() + fu * du.x(), ry = r0.y() + fu * du.y();
          const float lhs = cam2 * (rx * rx + ry * ry), nr2 = nr * nr;
          barrier = !(camera_above && nr < -1e-6f && lhs <= max_range2 * nr2 && lhs >= min_range2 * nr2);
          if (!barrier && soft > 0) barrier = soft_edge(u, v);
          if (!barrier && clearance) {
            const float t = cam_above / -nr;  // ray parameter of the ground point
            if (overhung(t * rx, t * ry)) {
              barrier = true;
              over_bit = kOverhung;
            }
          }
        }
        lab[u] = static_cast<std::uint8_t>((barrier ? kBarrier : 0) | depth_bit | over_bit);
      }
    }
  };
  auto hsv_task = [&] {
    cv::cvtColor(ws.blurred, ws.hsv, cv::COLOR_BGR2HSV_FULL);
    label_task();
  };
  auto edge_task = [&] {
    cv::cvtColor(ws.blurred, ws.gray, cv::COLOR_BGR2GRAY);
    cv::Canny(ws.gray, ws.edges, P.canny_low, P.canny_high, 3, false);
  };
  if (P.num_threads >= 2) {
    // Two independent tasks (Canny is the longest stage); OpenCV runs nested parallel regions
    // serially inside each. Edges join the labels afterwards, in the seed pass.
    cv::parallel_for_(cv::Range(0, 2), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        if (i == 0) {
          hsv_task();
        } else {
          edge_task();
        }
      }
    }, 2);
  } else {
    hsv_task();
    edge_task();
  }

  out.traversable.create(H, W, CV_8UC1);
  out.expanded.create(H, W, CV_8UC1);
  std::uint8_t* trav = out.traversable.ptr<std::uint8_t>();
  std::uint8_t* label = ws.label.ptr<std::uint8_t>();
  const std::uint8_t* prelim = in.prelim_mask.ptr<std::uint8_t>();
  const std::uint8_t* edges = ws.edges.ptr<std::uint8_t>();
  const std::uint8_t* hsv = ws.hsv.ptr<std::uint8_t>();
  const float* hab = ws.height_above.ptr<float>();
  const float* depth = in.depth.ptr<float>();

  const int sat_gate = static_cast<int>(std::ceil(P.saturation_gate * 255.f));
  const int val_min = static_cast<int>(std::ceil(P.value_min * 255.f));
  auto hue_defined = [&](const std::uint8_t* px) { return px[1] >= sat_gate && px[2] >= val_min; };

  // --- Seed colour model. Each candidate is compared twice: with the pixel it grows from (local
  // continuity, stops at soft boundaries Canny misses) and with the colour distribution of the seeds
  // (bounded drift: a slow gradient cannot walk the region off the floor's colours, which a
  // neighbour-only test allows; a histogram rather than one mean keeps patterned or two-tone floors).
  // Yang 2016 compares with the seed; the histogram is that seed comparison made multi-modal.
  ws.hue_hist.fill(0);
  ws.grey_hist.fill(0);
  int n_model = 0, n_hue = 0;
  // One pass: edge pixels become barriers; seeds enter the queue in raster order (deterministic) and
  // the seed colour histograms.
  if (ws.queue.size() < static_cast<std::size_t>(N)) ws.queue.resize(static_cast<std::size_t>(N));
  std::int32_t* queue = ws.queue.data();
  int head = 0, tail = 0;
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const int i = v * W + u;
      if (edges[i]) label[i] |= kBarrier;
      if (!prelim[i] || (label[i] & kOverhung)) continue;
      label[i] |= kVisited;
      // A seed whose 4-neighbours are all seeds could grow nothing: not queued.
      const bool interior = u > 0 && u + 1 < W && v > 0 && v + 1 < H && prelim[i - 1] && prelim[i + 1] &&
                            prelim[i - W] && prelim[i + W];
      if (!interior) queue[tail++] = (v << 16) | u;
      if (edges[i]) continue;  // edge pixels carry blended colours: not in the model
      const std::uint8_t* px = hsv + 3 * i;
      if (hue_defined(px)) {
        ++ws.hue_hist[px[0] * kHueBins / 256];
        ++n_hue;
      }
      ++ws.grey_hist[(px[2] >> 2) * kGreyBins + (chroma(px) >> 2)];
      ++n_model;
    }
  }
  const int min_grey = std::max(1, static_cast<int>(std::ceil(P.seed_model_min_fraction * n_model)));
  const int min_hue = std::max(1, static_cast<int>(std::ceil(P.seed_model_min_fraction * n_hue)));
  // Thresholds on the 0..255 scales; model tables dilate by the threshold in bins (rounded up, so the
  // model never rejects what the exact distance would accept).
  const int hue_loose = static_cast<int>(std::lround(P.hue_loose_deg * 256.f / 360.f));
  const int hue_strict = static_cast<int>(std::lround(P.hue_strict_deg * 256.f / 360.f));
  const int grey_loose = static_cast<int>(std::lround(P.grey_loose * 255.f));
  const int grey_strict = static_cast<int>(std::lround(P.grey_strict * 255.f));
  build_hue_lut(ws.hue_hist, min_hue, (hue_loose + 1) / 2, ws.hue_ok_loose);
  build_hue_lut(ws.hue_hist, min_hue, (hue_strict + 1) / 2, ws.hue_ok_strict);
  build_grey_lut(ws.grey_hist, min_grey, (grey_loose + 3) / 4, ws.grey_tmp, ws.grey_ok_loose);
  build_grey_lut(ws.grey_hist, min_grey, (grey_strict + 3) / 4, ws.grey_tmp, ws.grey_ok_strict);
  if (n_hue == 0) {
    ws.hue_ok_loose.fill(0);
    ws.hue_ok_strict.fill(0);
  }

  // Colour of the pixel a candidate grows from, computed once per queue pop.
  struct Parent {
    int hue, value, chroma;
    bool hue_defined;
  };
  // Colour test of candidate q against its parent and the seed model; `loose` where depth confirms
  // ground, strict where only colour is known.
  auto colour_ok = [&](const Parent& a, int q, bool loose) {
    const std::uint8_t* b = hsv + 3 * q;
    if (a.hue_defined && hue_defined(b)) {
      int dh = std::abs(a.hue - static_cast<int>(b[0]));
      dh = std::min(dh, 256 - dh);
      if (dh > (loose ? hue_loose : hue_strict)) return false;
      return (loose ? ws.hue_ok_loose : ws.hue_ok_strict)[b[0]] != 0;
    }
    // Hue undefined on either side (grey floors, asphalt, dark pixels): value and chroma, Chebyshev.
    const int cb = chroma(b);
    const int dg = std::max(std::abs(a.value - static_cast<int>(b[2])), std::abs(a.chroma - cb));
    if (dg > (loose ? grey_loose : grey_strict)) return false;
    return (loose ? ws.grey_ok_loose : ws.grey_ok_strict)[(b[2] >> 2) * kGreyBins + (cb >> 2)] != 0;
  };

  // --- Breadth-first growth. Hand-written: cv::floodFill has one global tolerance and no per-pixel
  // choice between loose/strict thresholds, nor barriers from height, depth steps or an edge map.
  // The queue holds packed (v << 16 | u); every pixel enters at most once, so N slots suffice.
  // Its seeds were queued above.
  const float step = P.max_height_step_m;
  const float ratio = P.max_depth_step_ratio;
  const bool gap_close = P.colour_only_barrier_margin;
  auto try_grow = [&](int p, std::uint8_t lp, const Parent& pc, int q, int uq, int vq) {
    const std::uint8_t lq = label[q];
    if (lq & (kBarrier | kVisited)) return;
    const bool loose = (lq & kHasDepth) != 0;
    if (loose && (lp & kHasDepth)) {
      if (std::fabs(hab[q] - hab[p]) > step) return;
      const float zp = depth[p], zq = depth[q];
      if (zp > 0.f && zq > 0.f && std::fabs(zq - zp) > ratio * std::min(zp, zq)) return;
    }
    if (!colour_ok(pc, q, loose)) return;
    if (!loose && gap_close) {
      // Colour-only growth keeps one pixel away from any barrier: closes the one- and two-pixel
      // gaps Canny leaves where an obstacle's silhouette meets floor of the same shade.
      const bool near_barrier = (uq > 0 && (label[q - 1] & kBarrier)) || (uq + 1 < W && (label[q + 1] & kBarrier)) ||
                                (vq > 0 && (label[q - W] & kBarrier)) || (vq + 1 < H && (label[q + W] & kBarrier));
      if (near_barrier) return;
    }
    label[q] = static_cast<std::uint8_t>(lq | kVisited);
    queue[tail++] = (vq << 16) | uq;
  };
  while (head < tail) {
    const std::int32_t e = queue[head++];
    const int u = e & 0xffff, v = e >> 16;
    const int p = v * W + u;
    const std::uint8_t lp = label[p];
    const std::uint8_t* a = hsv + 3 * p;
    const Parent pc{a[0], a[2], chroma(a), hue_defined(a)};
    if (u > 0) try_grow(p, lp, pc, p - 1, u - 1, v);
    if (u + 1 < W) try_grow(p, lp, pc, p + 1, u + 1, v);
    if (v > 0) try_grow(p, lp, pc, p - W, u, v - 1);
    if (v + 1 < H) try_grow(p, lp, pc, p + W, u, v + 1);
  }

  // --- Expanded part and counts.
  std::uint8_t* exp = out.expanded.ptr<std::uint8_t>();
  int trav_px = 0, exp_px = 0, exp_nd = 0;
  for (int i = 0; i < N; ++i) {
    const bool t = (label[i] & kVisited) != 0;
    const bool x = t && !prelim[i];
    trav[i] = t ? 255 : 0;
    exp[i] = x ? 255 : 0;
    trav_px += t;
    exp_px += x;
    exp_nd += x && !(label[i] & kHasDepth);
  }
  out.trav_px = trav_px;
  out.expanded_px = exp_px;
  out.expanded_no_depth_px = exp_nd;
}

}  // namespace trav
