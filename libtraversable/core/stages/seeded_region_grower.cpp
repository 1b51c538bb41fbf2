// SeededRegionGrower (Yang 2016, Sec. 3.3; docs/stages/grower_and_sonifier.md). operator() is the
// recipe, each step a method of Frame (one call's constants over the workspace's private Scratch):
//  1. count_overhead / prepare_band / soft_edge_sums (two row bands): head-clearance point counts,
//     blur + grey + HSV into per-pixel colour words, the value plane's 5-tap sums;
//  2. flag_overhung_cells, soft_edge_sums_at_split;
//  3. edges_and_labels (two row bands for Canny, two column halves for the labels): Canny up to
//     hysteresis within the band; per-pixel labels (height above the plane, barrier, has-depth,
//     overhung bits; the occlusion shadow scanned bottom-up per column);
//  4. finish_edges: hysteresis across the band split, the external barrier;
//  5. seed_half (two column halves), merge_edges_at_split: edges merged into the labels (with the
//     barrier margin), seeds marked and queued, seed colour histograms;
//  6. build_seed_model: the histograms dilated into the loose / strict colour tables;
//  7. grow_half in rounds (two column halves) until nothing crosses the split: breadth-first
//     growth;
//  8. write_counts.
#include "traversable/seeded_region_grower.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <sstream>
#include <string>

#include <opencv2/core/hal/intrin.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "parallel.hpp"
#include "problems.hpp"
#include "stages/edge_detect.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr detail::Check check{"SeededRegionGrower::Params::"};

}  // namespace

std::vector<std::string> SeededRegionGrower::Params::validate() const {
  const Params& p = *this;
  std::vector<std::string> pr;
  // NaN fails every comparison below, so a NaN parameter is always reported.
  check(pr, p.hue_loose_deg > 0.f && p.hue_loose_deg <= 90.f, "hue_loose_deg", p.hue_loose_deg,
        "in (0, 90]");
  check(pr, p.hue_strict_deg > 0.f && p.hue_strict_deg <= p.hue_loose_deg, "hue_strict_deg",
        p.hue_strict_deg, "in (0, hue_loose_deg]");
  check(pr, p.saturation_gate >= 0.f && p.saturation_gate <= 1.f, "saturation_gate",
        p.saturation_gate, "in [0, 1]");
  check(pr, p.value_min >= 0.f && p.value_min <= 1.f, "value_min", p.value_min, "in [0, 1]");
  check(pr, p.grey_loose > 0.f && p.grey_loose <= 1.f, "grey_loose", p.grey_loose, "in (0, 1]");
  check(pr, p.grey_strict > 0.f && p.grey_strict <= p.grey_loose, "grey_strict", p.grey_strict,
        "in (0, grey_loose]");
  // Canny on 8-bit images with a 3x3 Sobel: the L1 gradient never exceeds 2040, so 4096 is "no
  // edges" (tests use it) and still bounded.
  check(pr, p.canny_low >= 0.0 && p.canny_low <= 4096.0, "canny_low", p.canny_low, "in [0, 4096]");
  check(pr, p.canny_high >= p.canny_low && p.canny_high <= 4096.0, "canny_high", p.canny_high,
        "in [canny_low, 4096]");
  check(pr, p.ground_height_tol_m > 0.f && p.ground_height_tol_m <= 1.f, "ground_height_tol_m",
        p.ground_height_tol_m, "in (0, 1]");
  check(pr, p.max_height_step_m > 0.f && p.max_height_step_m <= 1.f, "max_height_step_m",
        p.max_height_step_m, "in (0, 1]");
  check(pr, p.max_depth_step_ratio > 0.f && p.max_depth_step_ratio <= 1.f, "max_depth_step_ratio",
        p.max_depth_step_ratio, "in (0, 1]");
  check(pr, p.max_range_m > 0.f && p.max_range_m <= 100.f, "max_range_m", p.max_range_m,
        "in (0, 100]");
  check(pr, p.blur_ksize >= 1 && p.blur_ksize % 2 == 1 && p.blur_ksize <= 31, "blur_ksize",
        p.blur_ksize, "odd and in [1, 31]");
  check(pr, p.num_threads >= 1 && p.num_threads <= 2, "num_threads", p.num_threads, "in [1, 2]");
  check(pr, p.seed_model_min_fraction >= 0.f && p.seed_model_min_fraction <= 0.1f,
        "seed_model_min_fraction", p.seed_model_min_fraction, "in [0, 0.1]");
  check(pr, p.shadow_run_px >= 0 && p.shadow_run_px <= 64, "shadow_run_px", p.shadow_run_px,
        "in [0, 64]");
  check(pr, p.soft_edge_value >= 0.f && p.soft_edge_value <= 1.f, "soft_edge_value",
        p.soft_edge_value, "in [0, 1]");
  check(pr, p.soft_edge_span_px >= 2 && p.soft_edge_span_px <= 16 && p.soft_edge_span_px % 2 == 0,
        "soft_edge_span_px", p.soft_edge_span_px, "even and in [2, 16]");
  check(pr, p.overhang_min_height_m > p.ground_height_tol_m && p.overhang_min_height_m < 2.9f,
        "overhang_min_height_m", p.overhang_min_height_m, "> ground_height_tol_m and < 2.9");
  check(pr,
        p.head_clearance_m == 0.f ||
            (p.head_clearance_m >= p.overhang_min_height_m + 0.1f && p.head_clearance_m <= 3.f),
        "head_clearance_m", p.head_clearance_m, "0 (off) or in [overhang_min_height_m + 0.1, 3]");
  check(pr, p.overhang_min_points >= 1 && p.overhang_min_points <= 1000, "overhang_min_points",
        p.overhang_min_points, "in [1, 1000]");
  check(pr, p.no_depth_min_range_m >= 0.f && p.no_depth_min_range_m < p.max_range_m,
        "no_depth_min_range_m", p.no_depth_min_range_m, ">= 0 and < max_range_m");
  return pr;
}

namespace {

// The message is built only on failure: the per-frame check must not allocate.
constexpr detail::Require require{"SeededRegionGrower"};

using detail::size_str;

void check_input(const SeededRegionGrower::Input& in) {
  require(!in.color.empty() && in.color.type() == CV_8UC3,
          [&] { return "colour image must be a non-empty CV_8UC3 BGR image"; });
  const cv::Size sz = in.color.size();
  require(in.prelim_mask.type() == CV_8UC1 && in.prelim_mask.size() == sz, [&] {
    return "preliminary mask must be CV_8UC1 of the colour size " + size_str(in.color) + ", got " +
           size_str(in.prelim_mask);
  });
  require(in.cloud.type() == CV_32FC3 && in.cloud.size() == sz, [&] {
    return "cloud must be CV_32FC3 of the colour size " + size_str(in.color) + ", got " +
           size_str(in.cloud);
  });
  require(in.depth.type() == CV_32FC1 && in.depth.size() == sz, [&] {
    return "depth must be CV_32FC1 of the colour size " + size_str(in.color) + ", got " +
           size_str(in.depth);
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
  if (in.shadow_clear) {
    require(in.shadow_clear->type() == CV_8UC1 && in.shadow_clear->size() == sz, [&] {
      return "shadow_clear mask must be CV_8UC1 of the colour size " + size_str(in.color) +
             ", got " + size_str(*in.shadow_clear);
    });
  }
  if (in.barrier) {
    require(in.barrier->type() == CV_8UC1 && in.barrier->size() == sz, [&] {
      return "barrier mask must be CV_8UC1 of the colour size " + size_str(in.color) + ", got " +
             size_str(*in.barrier);
    });
  }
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

// Chebyshev dilation of the occupied (value, chroma) bins by `r` bins: two separable passes, each a
// sliding count of occupied bins over the window (linear in the table size, whatever r).
// Hand-written because the tables are 64x64 bytes; cv::dilate would allocate a kernel per call.
void build_grey_lut(
    const std::array<int, SeededRegionGrower::kGreyBins * SeededRegionGrower::kGreyBins>& hist,
    int min_count, int r, std::array<std::uint8_t, 4096>& tmp,
    std::array<std::uint8_t, 4096>& lut) {
  constexpr int n = SeededRegionGrower::kGreyBins;
  // Along c: occupied bins within [c - r, c + r] of row v.
  for (int v = 0; v < n; ++v) {
    const int* h = hist.data() + v * n;
    int count = 0;
    for (int k = 0; k < std::min(r, n); ++k) count += h[k] >= min_count;
    for (int c = 0; c < n; ++c) {
      if (c + r < n) count += h[c + r] >= min_count;
      if (c - r - 1 >= 0) count -= h[c - r - 1] >= min_count;
      tmp[v * n + c] = count > 0;
    }
  }
  // Along v, on the first pass's result.
  for (int c = 0; c < n; ++c) {
    int count = 0;
    for (int k = 0; k < std::min(r, n); ++k) count += tmp[k * n + c];
    for (int v = 0; v < n; ++v) {
      if (v + r < n) count += tmp[(v + r) * n + c];
      if (v - r - 1 >= 0) count -= tmp[(v - r - 1) * n + c];
      lut[v * n + c] = count > 0;
    }
  }
}

constexpr std::uint8_t kBarrier = 1;   // never grown into
constexpr std::uint8_t kHasDepth = 2;  // has a world point (within the ground tolerance)
constexpr std::uint8_t kVisited = 4;   // in the region (seed or grown)
constexpr std::uint8_t kOverhung = 8;  // ground under overhead structure: barrier, and never a seed
constexpr std::uint8_t kBlock =
    16;  // no depth and next to a barrier: never grown into (barrier margin)

using detail::two_tasks;  // core/parallel.hpp: the same split whatever the thread count

// Chroma (max - min of RGB) on 0..255 from HSV: C = S * V / 255.
inline int chroma(const std::uint8_t* hsv) { return (hsv[1] * hsv[2] + 127) / 255; }

}  // namespace

SeededRegionGrower::SeededRegionGrower(Params params) : params_(params) {
  throw_if_problems("SeededRegionGrower", params_.validate());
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
  // max_range_m stays at the default 25 m (it was 40 here): see the header; 40 m made 90 % of the
  // false positives on sim:open_field (plaza 25-40 m away).
  return p;
}

// Every per-frame buffer of the grower, sized on the first frame of a given size and reused after
// (nothing is allocated in steady state). Declared only in the header: its layout is not ABI.
struct SeededRegionGrower::Workspace::Scratch {
  /// hsv: 32 rows per task only (converted and consumed chunk by chunk); the others full size
  cv::Mat blurred, hsv, gray, edges, height_above;
  /// CV_32SC1 per pixel: hue, value, chroma and "hue defined" bytes (the growth's colour tests)
  cv::Mat colour_word;
  /// Soft edges: HSV value as its own plane (CV_8UC1) and its 5-tap vertical / horizontal sums
  /// (CV_16SC1, coordinates clamped at the border).
  cv::Mat value, value_colsum, value_rowsum;
  /// Scratch of the blur and Canny: per-task row buffers, Canny's 0/1/2 map (1 px border) and its
  /// hysteresis stacks (W*H offsets, one segment per row band, then 6 W per band for the offsets
  /// that cross to the other band)
  std::array<cv::Mat, 2> blur_rows, sobel_rows;
  cv::Mat edge_map;
  std::vector<std::int32_t> edge_stack;
  /// CV_8UC1 per-pixel label: barrier / has-depth / visited bits, computed once per frame so the
  /// growth loop rejects most candidates with one byte read
  cv::Mat label;
  /// per image column: shadow flag and run counters; row scratch (64-byte aligned rows inside)
  std::vector<std::uint8_t> column_state;
  /// Head-clearance grid over the ground ahead, kOverhangCells^2 cells of kOverhangCellM: counts of
  /// overhead points (high) and of low obstacle points (low) per cell, one half per task.
  std::vector<std::uint16_t> overhang_high, overhang_low;
  /// ...and the lowest overhead point's height per cell, cm (255: none or higher), one half per
  /// task (half 0 holds the minimum of both after the flag pass)
  std::vector<std::uint8_t> overhang_low_cm;
  std::vector<std::uint8_t> overhang_flag;  ///< per cell: 1 = overhung (+ one never-overhung cell)
  /// Growth queue: W*H entries, one segment per column half, then 2 H for the crossing lists
  std::vector<std::int32_t> queue;
  /// Seed colour histograms of the two column halves of the seed pass (half 0's then hold the sum).
  std::array<std::array<int, kHueBins>, 2> hue_hist{};
  std::array<std::array<int, kGreyBins * kGreyBins>, 2> grey_hist{};
  std::array<std::uint8_t, kGreyBins * kGreyBins> grey_tmp{};
  std::array<std::uint8_t, 256> hue_ok_loose{}, hue_ok_strict{};  ///< indexed by hue 0..255
  std::array<std::uint8_t, kGreyBins * kGreyBins> grey_ok_loose{}, grey_ok_strict{};
};

SeededRegionGrower::Workspace::Workspace() = default;
SeededRegionGrower::Workspace::~Workspace() = default;
SeededRegionGrower::Workspace::Workspace(Workspace&&) noexcept = default;
SeededRegionGrower::Workspace& SeededRegionGrower::Workspace::operator=(Workspace&&) noexcept =
    default;

cv::Mat SeededRegionGrower::Workspace::edges() const {
  return scratch_ ? scratch_->edges : cv::Mat();
}

const std::uint8_t* SeededRegionGrower::Workspace::overhung_cells() const {
  return scratch_ &&
                 scratch_->overhang_flag.size() == std::size_t{kOverhangCells * kOverhangCells + 1}
             ? scratch_->overhang_flag.data()
             : nullptr;
}

const std::uint8_t* SeededRegionGrower::Workspace::overhang_height_cm() const {
  return scratch_ && scratch_->overhang_low_cm.size() ==
                         std::size_t{2 * kOverhangCells * kOverhangCells}
             ? scratch_->overhang_low_cm.data()
             : nullptr;
}

namespace {

using Scratch = SeededRegionGrower::Workspace::Scratch;

constexpr std::uint8_t kCodeOverhung = 4;  // classification code flag: barrier by head clearance
constexpr int kChunk =
    32;  // rows blurred then converted to HSV: the blurred rows are still in cache
constexpr int GC = SeededRegionGrower::kOverhangCells;
constexpr float kInvCell = 1.f / SeededRegionGrower::kOverhangCellM;
constexpr float kGx0 = -0.5f * GC * SeededRegionGrower::kOverhangCellM;
constexpr int kHueBins = SeededRegionGrower::kHueBins;
constexpr int kGreyBins = SeededRegionGrower::kGreyBins;
static_assert(kHueBins == 128 && kGreyBins == 64, "bin arithmetic of the vector seed pass");

// Head-clearance cell of world (x, y), or -1 outside the grid.
inline int cell_of(float x, float y) {
  const float fx = (x - kGx0) * kInvCell, fy = y * kInvCell;
  if (!(fx >= 0.f && fy >= 0.f && fx < static_cast<float>(GC) && fy < static_cast<float>(GC)))
    return -1;
  return static_cast<int>(fy) * GC + static_cast<int>(fx);
}
// Cell of a ground point, or the grid's extra cell GC * GC (never overhung) outside the grid.
inline int cell_or_none(float x, float y) {
  const int cell = cell_of(x, y);
  return cell >= 0 ? cell : GC * GC;
}

// Colour of the pixel a candidate grows from, decoded once per queue pop.
struct Parent {
  int hue, value, chroma;
  bool hue_defined;
};
// Colour words: byte 0 hue, 1 value, 2 chroma, 3 hue defined (0/1); little-endian here too.
inline Parent decode(std::uint32_t word) {
  return Parent{static_cast<int>(word & 0xffu), static_cast<int>((word >> 8) & 0xffu),
                static_cast<int>((word >> 16) & 0xffu), (word >> 24) != 0};
}

// One call of the grower: the frame's constants and buffer layout (set up by the constructor, which
// also sizes the scratch) and the steps of operator(), each over Scratch. The steps taking a task
// index t run as two tasks (two_tasks); the others run alone between them. Members written by a
// task are per task ([t]); nothing else is written while two tasks run.
class Frame {
 public:
  Frame(const SeededRegionGrower::Params& P, const SeededRegionGrower::Input& in, Scratch& ws,
        SeededRegionGrower::Result& out);

  // 1. Head clearance: counts of overhead and low points per ground cell (band t's rows).
  void count_overhead(int t);
  // 1. Image preparation of band t: blur, grey, HSV, the colour words and the value plane.
  void prepare_band(int t);
  // 1. Soft-edge sums of band t (the vertical ones of rows whose 5 rows the band holds).
  void soft_edge_sums(int t);
  // 2. Overhung cells (the two tasks' counts summed) and the vertical sums at the band split.
  void flag_overhung_cells();
  void soft_edge_sums_at_split();
  // 3. Canny of band t (Sobel, non-maximum suppression, hysteresis within the band) and the
  //    per-pixel labels of column half t.
  void edges_and_labels(int t);
  // 4. Hysteresis across the band split; the external barrier joins the edges.
  void finish_edges();
  // 5. Seeds of column half t: edges merged into the labels, seeds marked and queued, seed colours.
  void seed_half(int t);
  void merge_edges_at_split();
  // 6. Seed colour model: histograms summed and dilated into the colour tables.
  void build_seed_model();
  // 7. One round of breadth-first growth of column half t; next_round() hands each half what the
  //    other sent across the split, false when nothing was.
  void grow_half(int t);
  bool next_round();
  // 8. Pixel counts of the result.
  void write_counts() const;

 private:
  void size_buffers();
  void col_sums(int v0, int v1);
  void row_sums(int v0, int v1);
  void label_columns(int u0, int u1);
  void classify_row(const float* c, float* h, int u0, int u1, const Eigen::Vector3f& r0, float nr0);
  void classify(const float* c, float* h, int u, float nr0, const Eigen::Vector3f& r0);
  void soft_edge_row(int v, int u0, int u1);
  bool soft_edge(int u, int v) const;
  void label_row(std::uint8_t* lab, const std::uint8_t* clear, int u0, int u1);
  void edge_merge_cols(int c0, int c1);

  const SeededRegionGrower::Params& P;
  const SeededRegionGrower::Input& in;
  Scratch& ws;
  SeededRegionGrower::Result& out;
  const int W, H, N;

  // Ground-plane geometry of the label pass.
  const Eigen::Vector3f n;
  const float d;
  const Eigen::Matrix3f& R;
  float cam_above, ifx, ify, cx, cy, max_range2, min_range2, tol, cam2, dnr;
  Eigen::Vector3f du;  // ray increment per pixel along a row
  bool camera_above;   // else no ray meets the plane ahead
  // Column state (occlusion shadow) and the row scratch of the label pass, 64-byte aligned rows.
  int cs_stride = 0, u_split = 0;
  std::uint8_t *shadow = nullptr, *obst_run = nullptr, *ground_run = nullptr;
  std::uint8_t *code = nullptr, *over_row = nullptr, *soft_row = nullptr;
  unsigned S = 256u;  // shadow run threshold; 256 (never reached) when disabled
  // Soft edges.
  int soft = 0, soft_thr = 0, soft_sum_thr = 0;
  const std::int16_t* colsum = nullptr;
  const std::int16_t* rowsum = nullptr;
  // Head clearance.
  bool clearance = false;
  bool any_overhung = false;
  int over_box[4] = {GC, 0, GC, 0};  // overhung cells' bounding box, [x0, x1) x [y0, y1)
  const std::uint8_t* oh_flag = nullptr;
  // Image preparation and Canny.
  bool exact_blur = true;
  int sat_gate = 0, val_min = 0, canny_lo = 0, canny_hi = 0;
  int band_end[3] = {0, 0, 0};
  int strong_n[2] = {0, 0}, edge_cross_n[2] = {0, 0};
  // Seeds, model and growth.
  bool gap_close = false;
  int part_split = 0, mc0 = 0, mc1 = 0;
  int col_end[3] = {0, 0, 0}, col_base[2] = {0, 0};
  int seeds_n[2] = {0, 0}, model_n[2] = {0, 0}, hue_n[2] = {0, 0}, seeds_all[2] = {0, 0};
  int hue_loose = 0, hue_strict = 0, grey_loose = 0, grey_strict = 0;
  std::int32_t* queue = nullptr;
  std::int32_t* cross = nullptr;  // half t's crossing list: cross + t * H
  int q_head[2] = {0, 0}, q_tail[2] = {0, 0}, cross_n[2] = {0, 0};
  int grown[2] = {0, 0}, grown_no_depth[2] = {0, 0};   // per half, over all rounds
  int inbox_begin[2] = {0, 0}, inbox_end[2] = {0, 0};  // half t's share of the other half's list
  // Buffers, as arrays.
  std::uint8_t *trav = nullptr, *exp = nullptr, *label = nullptr;
  const std::uint8_t *prelim = nullptr, *edges = nullptr, *cword = nullptr;
  const float *hab = nullptr, *depth = nullptr;
  const std::uint32_t* colour = nullptr;
};

// --- Per-frame constants. Labels: height above the plane (NaN where no point) and the barrier bit
// (Canny edges join it in the seed pass):
//  - world point farther than ground_height_tol_m from the plane (obstacle or drop-off: never
//    traversable, whatever its colour);
//  - no world point and the pixel's ray does not meet the plane ahead within
//    [no_depth_min_range_m, max_range_m]. Camera centre c = (0, 0, h); ray
//    r(u, v) = R ((u - cx)/fx, (v - cy)/fy, 1) is linear in u along a row; it meets the plane ahead
//    only if n.r < 0 (below the plane's horizon) and the camera is above the plane (n.c + d > 0).
Frame::Frame(const SeededRegionGrower::Params& P_, const SeededRegionGrower::Input& in_,
             Scratch& ws_, SeededRegionGrower::Result& out_)
    : P(P_),
      in(in_),
      ws(ws_),
      out(out_),
      W(in_.color.cols),
      H(in_.color.rows),
      N(in_.color.cols * in_.color.rows),
      n(in_.plane.n),
      d(in_.plane.d),
      R(in_.R_world_camera) {
  cam_above = n.z() * in.camera_height_m + d;
  ifx = static_cast<float>(1.0 / in.K.fx);
  ify = static_cast<float>(1.0 / in.K.fy);
  cx = static_cast<float>(in.K.cx);
  cy = static_cast<float>(in.K.cy);
  max_range2 = P.max_range_m * P.max_range_m;
  min_range2 = P.no_depth_min_range_m * P.no_depth_min_range_m;
  tol = P.ground_height_tol_m;
  du = R.col(0) * ifx;
  camera_above = cam_above > 0.f;
  cam2 = cam_above * cam_above;
  dnr = n.dot(du);
  // With two threads the label pass's tasks own the two column halves [0, u_split) and
  // [u_split, W) of the column-state arrays and write them once per image row: each array starts
  // on a 64-byte cache line and u_split is a multiple of 64 (for W >= 128), so that no line is
  // written by both cores (a shared line bounced between them six times per row).
  cs_stride = (W + 63) / 64 * 64;
  u_split = W >= 128 ? W / 2 / 64 * 64 : W / 2;
  if (P.shadow_run_px > 0) S = static_cast<unsigned>(P.shadow_run_px);
  // Soft edges for colour-only pixels: the value (HSV V) changes by more than soft_edge_value
  // across a baseline of 2 * soft pixels, horizontally or vertically. The blur spreads a real
  // boundary (the far edge of a drop-off, the foot of a floor-coloured bin beyond the depth range)
  // over several pixels, so neither Canny (gradient per pixel below its low threshold) nor the
  // neighbour-to-neighbour colour test stops growth there; shading gradients on a floor change far
  // less over 2 * soft pixels. Pixels with depth never use it (height decides there).
  soft = P.soft_edge_value > 0.f ? P.soft_edge_span_px / 2 : 0;
  soft_thr = static_cast<int>(std::lround(P.soft_edge_value * 255.f));
  soft_sum_thr = 5 * soft_thr;
  clearance = P.head_clearance_m > 0.f;
  exact_blur = detail::blur_is_exact(P.blur_ksize);
  sat_gate = static_cast<int>(std::ceil(P.saturation_gate * 255.f));
  val_min = static_cast<int>(std::ceil(P.value_min * 255.f));
  detail::canny_thresholds(P.canny_low, P.canny_high, canny_lo, canny_hi);
  band_end[1] = H / 2;
  band_end[2] = H;
  gap_close = P.colour_only_barrier_margin;
  // Column split of the edge merge, the seed pass and the growth: the label halves' split with 2
  // threads; with 1, no split (part 0 is the whole image, part 1 empty: no boundary columns, no
  // crossings; measured 2-3 % less thread CPU on the simulator frames than two halves in a row).
  // The masks are the same either way (the region is what is reachable from the seeds).
  part_split = P.num_threads >= 2 ? u_split : W;
  mc0 = part_split < W ? std::max(0, part_split - 1) : W;
  mc1 = part_split < W ? std::min(W, part_split + 1) : W;
  col_end[1] = part_split;
  col_end[2] = W;
  col_base[1] = H * part_split;
  // Thresholds on the 0..255 scales.
  hue_loose = static_cast<int>(std::lround(P.hue_loose_deg * 256.f / 360.f));
  hue_strict = static_cast<int>(std::lround(P.hue_strict_deg * 256.f / 360.f));
  grey_loose = static_cast<int>(std::lround(P.grey_loose * 255.f));
  grey_strict = static_cast<int>(std::lround(P.grey_strict * 255.f));
  size_buffers();
}

// Sizes every buffer (allocates only on the first frame of a size) and takes their addresses.
void Frame::size_buffers() {
  ws.height_above.create(H, W, CV_32FC1);
  ws.label.create(H, W, CV_8UC1);
  // Column state for the occlusion shadow: [0, W) shadow flag, [W, 2W) obstacle run, [2W, 3W)
  // ground run; [3W, 6W) per-pixel scratch of the row being labelled (codes, overhung flags, soft
  // edges). Rows are labelled bottom-up so each column is scanned from near to far.
  if (ws.column_state.size() < static_cast<std::size_t>(6 * cs_stride + 63))
    ws.column_state.resize(static_cast<std::size_t>(6 * cs_stride + 63));
  shadow = ws.column_state.data() +
           (64 - reinterpret_cast<std::uintptr_t>(ws.column_state.data()) % 64) % 64;
  std::fill(shadow, shadow + 3 * cs_stride, std::uint8_t{0});
  obst_run = shadow + cs_stride;
  ground_run = shadow + 2 * cs_stride;
  code = shadow + 3 * cs_stride;
  over_row = shadow + 4 * cs_stride;  // per pixel of the row: 1 = ground point overhung
  soft_row = shadow + 5 * cs_stride;  // per pixel of the row: 0xff = soft edge
  // Two count halves (one per task), summed in the flag pass; one extra flag cell, never overhung,
  // for ground points outside the grid.
  if (clearance && ws.overhang_high.size() != static_cast<std::size_t>(2 * GC * GC)) {
    ws.overhang_high.assign(static_cast<std::size_t>(2 * GC * GC), 0);
    ws.overhang_low.assign(static_cast<std::size_t>(2 * GC * GC), 0);
    ws.overhang_low_cm.assign(static_cast<std::size_t>(2 * GC * GC), 255);
  }
  if (clearance && ws.overhang_flag.size() != static_cast<std::size_t>(GC * GC + 1))
    ws.overhang_flag.assign(static_cast<std::size_t>(GC * GC + 1), 0);
  ws.blurred.create(H, W, CV_8UC3);
  ws.gray.create(H, W, CV_8UC1);
  ws.hsv.create(2 * kChunk, W, CV_8UC3);  // HSV rows live only for their chunk: kChunk per task
  ws.colour_word.create(H, W, CV_32SC1);
  // The output masks are cleared per band in the preparation tasks; the seed pass and the growth
  // then write 255 where a pixel joins (no separate output pass over the labels).
  // The passes index the masks as one array: a caller's ROI view is replaced by an own buffer.
  if (!out.traversable.isContinuous()) out.traversable.release();
  if (!out.expanded.isContinuous()) out.expanded.release();
  out.traversable.create(H, W, CV_8UC1);
  out.expanded.create(H, W, CV_8UC1);
  if (soft > 0) {
    // Each sum is a difference of two 5-tap box sums (along the edge) of the value plane, computed
    // once per frame for all pixels (vectorised; col_sums / row_sums), so a test is 4 reads. Same
    // result as summing the 20 values per pixel, borders included (coordinates clamped).
    ws.value.create(H, W, CV_8UC1);
    ws.value_colsum.create(H, W, CV_16SC1);
    ws.value_rowsum.create(H, W, CV_16SC1);
    colsum = ws.value_colsum.ptr<std::int16_t>();
    rowsum = ws.value_rowsum.ptr<std::int16_t>();
  }
  ws.edges.create(H, W, CV_8UC1);
  detail::canny_prepare_map(in.color.size(), ws.edge_map);
  // N offsets for the bands' strong pixels and hysteresis stacks (band t's from band_end[t] * W),
  // then 6 W per band for the offsets its hysteresis leaves to the other band.
  if (ws.edge_stack.size() < static_cast<std::size_t>(N + 12 * W))
    ws.edge_stack.resize(static_cast<std::size_t>(N + 12 * W));
  if (!exact_blur) {
    // Kernels of 9 px and more are computed from sigma in OpenCV; they are left to it (this path
    // allocates per call: not the presets').
    cv::GaussianBlur(in.color, ws.blurred, cv::Size(P.blur_ksize, P.blur_ksize), 0.0);
  }
  // N slots for the halves' queue segments (half t's from col_base[t], at most its pixel count)
  // and 2 H for the growth's crossing lists.
  if (ws.queue.size() < static_cast<std::size_t>(N + 2 * H))
    ws.queue.resize(static_cast<std::size_t>(N + 2 * H));
  queue = ws.queue.data();
  cross = queue + N;
  trav = out.traversable.ptr<std::uint8_t>();
  exp = out.expanded.ptr<std::uint8_t>();
  label = ws.label.ptr<std::uint8_t>();
  prelim = in.prelim_mask.ptr<std::uint8_t>();
  edges = ws.edges.ptr<std::uint8_t>();
  cword = ws.colour_word.ptr<std::uint8_t>();  // hue, value, chroma, hue defined
  hab = ws.height_above.ptr<float>();
  depth = in.depth.ptr<float>();
  colour = reinterpret_cast<const std::uint32_t*>(ws.colour_word.ptr<std::int32_t>());
}

// --- Head clearance (DESIGN.md: head-level hazards). One pass over a 1-in-4 subsample of the
// cloud counts, per 0.1 m ground cell, points between overhang_min_height_m and head_clearance_m
// (high) and points between the ground tolerance and overhang_min_height_m (low). A cell with
// enough high points and few low ones has something overhead with free space under it: a table
// top, a shelf. Walls and boxes reach down to the floor and fill `low` too, so the floor in front
// of them (where depth noise smears their points) is not affected.
// Two tasks (row bands of the subsample), each counting into its own half of the count arrays;
// the halves are summed in the flag pass (saturating, as one serial count would).
void Frame::count_overhead(int t) {
  if (!clearance) return;
  std::uint16_t* high = ws.overhang_high.data() + t * GC * GC;
  std::uint16_t* low = ws.overhang_low.data() + t * GC * GC;
  std::uint8_t* low_cm = ws.overhang_low_cm.data() + t * GC * GC;
  std::fill(high, high + GC * GC, std::uint16_t{0});
  std::fill(low, low + GC * GC, std::uint16_t{0});
  std::fill(low_cm, low_cm + GC * GC, std::uint8_t{255});
  const float h_over = P.overhang_min_height_m, h_head = P.head_clearance_m;
  auto count_point = [&](const float* pt) {
    const float hu = n.x() * pt[0] + n.y() * pt[1] + n.z() * pt[2] + d;
    if (!(hu > tol && hu < h_head)) return;  // also skips NaN
    const int cell = cell_of(pt[0], pt[1]);
    if (cell < 0) return;
    std::uint16_t& k = hu >= h_over ? high[cell] : low[cell];
    if (k < 65535) ++k;
    if (hu >= h_over)
      low_cm[cell] = std::min(low_cm[cell], static_cast<std::uint8_t>(std::min(255.f, hu * 100.f)));
  };
  const int v_end = t == 0 ? H / 2 : H;
  for (int v = t == 0 ? 0 : (H / 2 + 1) / 2 * 2; v < v_end; v += 2) {  // even rows of the band
    const float* c = in.cloud.ptr<float>(v);
    int u = 0;
#if CV_SIMD128
    {
      // Most points are floor (or none): a vector test of 8 pixels finds blocks without any
      // point in the height band, and only the others are counted point by point (the band is
      // widened by 1 mm here so that the exact scalar test decides every point in it).
      using namespace cv;
      const v_float32x4 vnx = v_setall_f32(n.x()), vny = v_setall_f32(n.y()),
                        vnz = v_setall_f32(n.z());
      const v_float32x4 vd = v_setall_f32(d), lo = v_setall_f32(tol - 1e-3f),
                        hi = v_setall_f32(h_head + 1e-3f);
      const v_uint32x4 even(0xffffffffu, 0u, 0xffffffffu,
                            0u);  // the 1-in-4 subsample: even columns
      for (; u + 8 <= W; u += 8) {
        v_float32x4 px, py, pz, qx, qy, qz;
        v_load_deinterleave(c + 3 * u, px, py, pz);
        v_load_deinterleave(c + 3 * u + 12, qx, qy, qz);
        const v_float32x4 hp = vnx * px + vny * py + vnz * pz + vd,
                          hq = vnx * qx + vny * qy + vnz * qz + vd;
        const v_uint32x4 band = (v_reinterpret_as_u32((hp > lo) & (hp < hi)) |
                                 v_reinterpret_as_u32((hq > lo) & (hq < hi))) &
                                even;
        if (!v_check_any(band)) continue;
        for (int k = 0; k < 8; k += 2) count_point(c + 3 * (u + k));
      }
    }
#endif
    for (; u < W; u += 2) count_point(c + 3 * u);
  }
}

// One byte per cell (overhung or not), and whether any cell is: most frames have nothing overhead,
// and then the per-pixel look-ups of the label pass are skipped altogether. The bounding box of the
// overhung cells lets ground points outside it skip the look-up.
void Frame::flag_overhung_cells() {
  if (!clearance) return;
  const int oh_min = P.overhang_min_points;
  std::uint16_t* hi = ws.overhang_high.data();
  std::uint16_t* lo = ws.overhang_low.data();
  const std::uint16_t* hi1 = hi + GC * GC;
  const std::uint16_t* lo1 = lo + GC * GC;
  std::uint8_t* low_cm = ws.overhang_low_cm.data();
  const std::uint8_t* low_cm1 = low_cm + GC * GC;
  std::uint8_t* flag = ws.overhang_flag.data();
  for (int y = 0; y < GC; ++y) {
    unsigned row_any = 0;
    for (int x = y * GC; x < (y + 1) * GC; ++x) {
      hi[x] = static_cast<std::uint16_t>(std::min(65535, hi[x] + hi1[x]));
      lo[x] = static_cast<std::uint16_t>(std::min(65535, lo[x] + lo1[x]));
      low_cm[x] = std::min(low_cm[x], low_cm1[x]);
      const unsigned f = (hi[x] >= oh_min) & (8 * static_cast<int>(lo[x]) <= hi[x]);
      flag[x] = static_cast<std::uint8_t>(f);
      row_any |= f;
    }
    if (!row_any) continue;
    any_overhung = true;
    over_box[2] = std::min(over_box[2], y);
    over_box[3] = y + 1;
    for (int x = 0; x < GC; ++x) {
      if (!flag[y * GC + x]) continue;
      over_box[0] = std::min(over_box[0], x);
      over_box[1] = std::max(over_box[1], x + 1);
    }
  }
  oh_flag = any_overhung ? ws.overhang_flag.data() : nullptr;
}

// --- Per-frame images: blur, grey, HSV, the colour words. HSV_FULL puts hue on 0..255 for
// 360 deg, twice the resolution of the 0..180 scale. Blur, grey and Canny are edge_detect.hpp's
// allocation-free, bit-identical versions of cv::GaussianBlur, cvtColor(GRAY) and
// cv::Canny(..., 3, false); HSV is OpenCV's cvtColor, called on chunks of rows of each band (no
// allocation into a sized output).
void Frame::prepare_band(int t) {
  const int r0 = band_end[t], r1 = band_end[t + 1];
  std::memset(out.traversable.ptr(r0), 0,
              static_cast<std::size_t>(r1 - r0) * static_cast<std::size_t>(W));
  std::memset(out.expanded.ptr(r0), 0,
              static_cast<std::size_t>(r1 - r0) * static_cast<std::size_t>(W));
  for (int r = r0; r < r1; r += kChunk) {
    const cv::Range rows(r, std::min(r + kChunk, r1));
    if (exact_blur) {
      detail::blur_bgr_rows(in.color, P.blur_ksize, rows.start, rows.end, ws.blur_rows[t],
                            ws.blurred, ws.gray);
    } else {
      detail::grey_rows(ws.blurred, rows.start, rows.end, ws.gray);
    }
    // The HSV rows are read only by the colour-word pass right below (the seed pass reads the
    // words): converted into this task's chunk buffer, not into a full image (0.9 MB less written
    // and read back per frame).
    cv::Mat hsv_rows = ws.hsv.rowRange(t * kChunk, t * kChunk + rows.size());
    cv::cvtColor(ws.blurred.rowRange(rows), hsv_rows, cv::COLOR_BGR2HSV_FULL);
    // Per pixel one 32-bit colour word for the growth (hue, value, chroma, hue defined: one read
    // per candidate instead of three bytes and a division) and, for soft edges, the value plane.
    for (int y = rows.start; y < rows.end; ++y) {
      const std::uint8_t* hp = hsv_rows.ptr<std::uint8_t>(y - rows.start);
      std::uint8_t* vp = soft > 0 ? ws.value.ptr<std::uint8_t>(y) : nullptr;
      std::uint8_t* cw = ws.colour_word.ptr<std::uint8_t>(y);
      int x = 0;
#if CV_SIMD128
      using namespace cv;
      const v_uint8x16 sat_min = v_setall_u8(static_cast<std::uint8_t>(sat_gate));
      const v_uint8x16 v_min = v_setall_u8(static_cast<std::uint8_t>(val_min)),
                       one = v_setall_u8(1);
      const v_uint16x8 c127 = v_setall_u16(127),
                       magic = v_setall_u16(0x8081);  // x / 255 = x * 0x8081 >> 23
      for (; x + 16 <= W; x += 16) {
        v_uint8x16 hh, ss, vv;
        v_load_deinterleave(hp + 3 * x, hh, ss, vv);
        if (vp) v_store(vp + x, vv);
        v_uint16x8 s0, s1, v0, v1;
        v_expand(ss, s0, s1);
        v_expand(vv, v0, v1);
        const v_uint8x16 cc = v_pack(v_shr<7>(v_mul_hi(s0 * v0 + c127, magic)),
                                     v_shr<7>(v_mul_hi(s1 * v1 + c127, magic)));
        const v_uint8x16 def = (ss >= sat_min) & (vv >= v_min) & one;
        v_store_interleave(cw + 4 * x, hh, vv, cc, def);
      }
#endif
      for (; x < W; ++x) {
        const std::uint8_t* px = hp + 3 * x;
        if (vp) vp[x] = px[2];
        cw[4 * x] = px[0];
        cw[4 * x + 1] = px[2];
        cw[4 * x + 2] = static_cast<std::uint8_t>(chroma(px));
        cw[4 * x + 3] = px[1] >= sat_gate && px[2] >= val_min ? 1 : 0;  // hue defined
      }
    }
  }
}

// Vertical 5-tap sums of the value plane (rows [v0, v1), all columns; rows v - 2 .. v + 2 are read,
// clamped into the image) and horizontal ones (row-local).
void Frame::col_sums(int v0, int v1) {
  const std::uint8_t* val = ws.value.ptr<std::uint8_t>();
  for (int v = v0; v < v1; ++v) {
    const std::uint8_t* r[5];
    for (int k = 0; k < 5; ++k) r[k] = val + std::clamp(v + k - 2, 0, H - 1) * W;
    std::int16_t* cs = ws.value_colsum.ptr<std::int16_t>(v);
    for (int u = 0; u < W; ++u) {
      cs[u] = static_cast<std::int16_t>(r[0][u] + r[1][u] + r[2][u] + r[3][u] + r[4][u]);
    }
  }
}

void Frame::row_sums(int v0, int v1) {
  const std::uint8_t* val = ws.value.ptr<std::uint8_t>();
  for (int v = v0; v < v1; ++v) {
    const std::uint8_t* row = val + v * W;
    std::int16_t* rs = ws.value_rowsum.ptr<std::int16_t>(v);
    const int a0 = std::min(2, W), a1 = std::max(a0, W - 2);
    for (int u = 0; u < a0; ++u) {
      int sum = 0;
      for (int k = -2; k <= 2; ++k) sum += row[std::clamp(u + k, 0, W - 1)];
      rs[u] = static_cast<std::int16_t>(sum);
    }
    for (int u = a0; u < a1; ++u) {
      rs[u] = static_cast<std::int16_t>(row[u - 2] + row[u - 1] + row[u] + row[u + 1] + row[u + 2]);
    }
    for (int u = a1; u < W; ++u) {
      int sum = 0;
      for (int k = -2; k <= 2; ++k) sum += row[std::clamp(u + k, 0, W - 1)];
      rs[u] = static_cast<std::int16_t>(sum);
    }
  }
}

// Band t's row sums and the vertical sums of the rows whose 5 rows lie in the band or are clamped
// at the image border; the 4 rows at the split follow after the tasks (soft_edge_sums_at_split).
// All sums are complete before any label pass reads them.
void Frame::soft_edge_sums(int t) {
  if (soft <= 0) return;
  const int split_sums0 = std::max(0, band_end[1] - 2), split_sums1 = std::min(H, band_end[1] + 2);
  row_sums(band_end[t], band_end[t + 1]);
  col_sums(t == 0 ? 0 : split_sums1, t == 0 ? split_sums0 : H);
}

void Frame::soft_edge_sums_at_split() {
  if (soft <= 0) return;
  col_sums(std::max(0, band_end[1] - 2), std::min(H, band_end[1] + 2));
}

// --- Labels. Per row three loops without branches, so that they run on vectors (one pixel-serial
// loop with branches cost more than Canny): the floating-point one (classify_row) classifies each
// pixel (code: 0 no depth and ray on the ground within range, 1 no depth otherwise, 2 depth on the
// plane, 3 depth off it) and, when some cell is overhung, looks up the cell of its ground point; a
// 16-bit one (soft_edge_row) tests soft edges; the byte one (label_row) applies those two rules,
// runs the per-column shadow state and writes the label. OpenCV's universal intrinsics, because the
// compiler does not vectorise the 3-channel cloud reads together with the byte output. Same
// decisions, with the same floating-point operations, as the pixel-by-pixel scalar tails.
void Frame::classify(const float* c, float* h, int u, float nr0, const Eigen::Vector3f& r0) {
  const float hu = n.x() * c[3 * u] + n.y() * c[3 * u + 1] + n.z() * c[3 * u + 2] + d;
  h[u] = hu;
  // Ground point t (rx, ry) with t = cam_above / -n.r; its squared horizontal range
  // t^2 (rx^2 + ry^2) is compared multiplied through by (n.r)^2: no division per pixel.
  const float fu = static_cast<float>(u);
  const float nr = nr0 + fu * dnr;
  const float rx = r0.x() + fu * du.x(), ry = r0.y() + fu * du.y();
  const float lhs = cam2 * (rx * rx + ry * ry), nr2 = nr * nr;
  const bool ray_ok =
      camera_above && nr < -1e-6f && lhs <= max_range2 * nr2 && lhs >= min_range2 * nr2;
  const bool valid = hu == hu;  // NOLINT(misc-redundant-expression): false for NaN, the test itself
  code[u] = static_cast<std::uint8_t>(valid ? (std::fabs(hu) > tol ? 3 : 2) : (ray_ok ? 0 : 1));
  if (any_overhung) {
    const float t = cam_above / -nr;  // ray parameter of the ground point (used where ray_ok)
    over_row[u] =
        oh_flag[valid ? cell_or_none(c[3 * u], c[3 * u + 1]) : cell_or_none(t * rx, t * ry)];
  }
}

void Frame::classify_row(const float* c, float* h, int u0, int u1, const Eigen::Vector3f& r0,
                         float nr0) {
  std::uint8_t* const code_row = code;
  std::uint8_t* const over_px = over_row;
  const bool with_over = any_overhung;
  int u = u0;
#if CV_SIMD128
  {
    using namespace cv;  // the universal intrinsics (cv::v_*)
    const v_float32x4 vnx = v_setall_f32(n.x()), vny = v_setall_f32(n.y()),
                      vnz = v_setall_f32(n.z());
    const v_float32x4 vd = v_setall_f32(d), vtol = v_setall_f32(tol), vnr0 = v_setall_f32(nr0);
    const v_float32x4 vdnr = v_setall_f32(dnr), vr0x = v_setall_f32(r0.x()),
                      vr0y = v_setall_f32(r0.y());
    const v_float32x4 vdux = v_setall_f32(du.x()), vduy = v_setall_f32(du.y()),
                      vcam2 = v_setall_f32(cam2);
    const v_float32x4 vmax2 = v_setall_f32(max_range2), vmin2 = v_setall_f32(min_range2);
    const v_float32x4 vhorizon = v_setall_f32(-1e-6f), vcam = v_setall_f32(cam_above);
    const v_float32x4 vgx0 = v_setall_f32(kGx0), vinv = v_setall_f32(kInvCell),
                      vzero = v_setzero_f32();
    // A ground point's cell is in the box exactly when fx in [x0, x1) and fy in [y0, y1) (fx, fy
    // as in cell_of, truncated there): outside it the cell is never overhung.
    const v_float32x4 bx0 = v_setall_f32(static_cast<float>(over_box[0])),
                      bx1 = v_setall_f32(static_cast<float>(over_box[1]));
    const v_float32x4 by0 = v_setall_f32(static_cast<float>(over_box[2])),
                      by1 = v_setall_f32(static_cast<float>(over_box[3]));
    const v_int32x4 iota(0, 1, 2, 3), zero = v_setzero_s32(), one = v_setall_s32(1),
                                      two = v_setall_s32(2), three = v_setall_s32(3),
                                      above = v_setall_s32(camera_above ? -1 : 0),
                                      none = v_setall_s32(GC * GC);
    for (; u + 8 <= u1; u += 8) {
      v_int32x4 codes[2];
      for (int k = 0; k < 2; ++k) {
        const int uk = u + 4 * k;
        v_float32x4 px, py, pz;
        v_load_deinterleave(c + 3 * uk, px, py, pz);
        const v_float32x4 hu = vnx * px + vny * py + vnz * pz + vd;
        v_store(h + uk, hu);
        const v_float32x4 fu = v_cvt_f32(v_setall_s32(uk) + iota);
        const v_float32x4 nr = vnr0 + fu * vdnr;
        const v_float32x4 rx = vr0x + fu * vdux, ry = vr0y + fu * vduy;
        const v_float32x4 lhs = vcam2 * (rx * rx + ry * ry), nr2 = nr * nr;
        const v_int32x4 ray_ok =
            v_reinterpret_as_s32((nr < vhorizon) & (lhs <= vmax2 * nr2) & (lhs >= vmin2 * nr2)) &
            above;
        const v_float32x4 valid_f =
            hu == hu;  // NOLINT(misc-redundant-expression): lane-wise NaN test
        const v_int32x4 valid = v_reinterpret_as_s32(valid_f);
        const v_int32x4 off = v_reinterpret_as_s32(v_abs(hu) > vtol);
        codes[k] = v_select(valid, v_select(off, three, two), v_select(ray_ok, zero, one));
        if (with_over) {
          // cell_of() on the ground point, 4 at a time; the flags are then read one by one.
          const v_float32x4 t = vcam / (vzero - nr);
          const v_float32x4 gx = v_select(valid_f, px, t * rx), gy = v_select(valid_f, py, t * ry);
          const v_float32x4 fx = (gx - vgx0) * vinv, fy = gy * vinv;
          // Only codes 0 (no depth, ray on the ground) and 2 (depth on the plane) read the flag
          // in the byte loop: pixels off the plane or without a ground ray need no look-up.
          const v_int32x4 used = (codes[k] == zero) | (codes[k] == two);
          const v_int32x4 inside =
              used & v_reinterpret_as_s32((fx >= bx0) & (fy >= by0) & (fx < bx1) & (fy < by1));
          if (!v_check_any(inside)) {
            std::memset(over_px + uk, 0, 4);
            continue;
          }
          static_assert(GC == 256, "cell index below is (row << 8) + column");
          const v_int32x4 cell = v_select(inside, (v_trunc(fy) << 8) + v_trunc(fx), none);
          int idx[4];
          v_store(idx, cell);
          for (int j = 0; j < 4; ++j) over_px[uk + j] = oh_flag[idx[j]];
        }
      }
      v_pack_u_store(code_row + u, v_pack(codes[0], codes[1]));
    }
  }
#endif
  for (; u < u1; ++u) classify(c, h, u, nr0, r0);
}

// Soft edge of pixel (u, v) of a row, scalar (image borders: coordinates clamped).
bool Frame::soft_edge(int u, int v) const {
  const int ur = std::min(u + soft, W - 1), ul = std::max(u - soft, 0);
  const int vd = std::min(v + soft, H - 1), vu = std::max(v - soft, 0);
  const int dh = colsum[v * W + ur] - colsum[v * W + ul];
  const int dv = rowsum[vd * W + u] - rowsum[vu * W + u];
  return std::max(std::abs(dh), std::abs(dv)) > soft_sum_thr;
}

// Soft-edge test of every pixel of row v in [u0, u1) (only pixels without depth outside the
// shadow use it); clamped coordinates near the left and right borders, scalar there.
void Frame::soft_edge_row(int v, int u0, int u1) {
  std::uint8_t* const soft_px = soft_row;
  const std::int16_t* cs = colsum + v * W;
  const std::int16_t* rs_down = rowsum + std::min(v + soft, H - 1) * W;
  const std::int16_t* rs_up = rowsum + std::max(v - soft, 0) * W;
  const int a0 = std::max(u0, soft), a1 = std::min(u1, W - soft);
  int u = u0;
  for (; u < std::min(a0, u1); ++u) soft_px[u] = soft_edge(u, v) ? 0xff : 0;
  u = std::max(a0, u0);
#if CV_SIMD128
  {
    using namespace cv;
    const v_uint16x8 thr = v_setall_u16(static_cast<std::uint16_t>(soft_sum_thr));
    auto test8 = [&](int x) {
      const v_int16x8 dh = v_load(cs + x + soft) - v_load(cs + x - soft);
      const v_int16x8 dv = v_load(rs_down + x) - v_load(rs_up + x);
      return v_max(v_abs(dh), v_abs(dv)) > thr;
    };
    for (; u + 16 <= a1; u += 16) v_store(soft_px + u, v_pack(test8(u), test8(u + 8)));
  }
#endif
  for (; u < u1; ++u) soft_px[u] = soft_edge(u, v) ? 0xff : 0;
}

// The byte loop of a row: head clearance and soft edges applied to the codes, the label written,
// the per-column shadow state advanced.
void Frame::label_row(std::uint8_t* lab, const std::uint8_t* clear, int u0, int u1) {
  // Local copies: through `this` the compiler would reload them after every byte store.
  const std::uint8_t* const code_row = code;
  const std::uint8_t* const over_px = over_row;
  const std::uint8_t* const soft_px = soft_row;
  std::uint8_t* const sh_col = shadow;
  std::uint8_t* const obst_col = obst_run;
  std::uint8_t* const ground_col = ground_run;
  const unsigned S_run = S;
  const bool with_over = any_overhung, with_soft = soft > 0;
  const bool refine = with_over || with_soft;
  int u = u0;
#if CV_SIMD128
  {
    using namespace cv;  // the universal intrinsics (cv::v_*)
    const v_uint8x16 zero = v_setzero_u8(), one = v_setall_u8(1), two = v_setall_u8(2),
                     three = v_setall_u8(3);
    const v_uint8x16 over_code = v_setall_u8(kCodeOverhung), over_bit = v_setall_u8(kOverhung);
    const v_uint8x16 on_over = v_setall_u8(3 | kCodeOverhung),
                     free_over = v_setall_u8(1 | kCodeOverhung);
    const v_uint8x16 s_run = v_setall_u8(static_cast<std::uint8_t>(std::min(S_run, 255u)));
    const v_uint8x16 track = v_setall_u8(S_run <= 255u ? 0xff : 0);  // shadow enabled
    for (; u + 16 <= u1; u += 16) {
      v_uint8x16 kc = v_load(code_row + u);
      const v_uint8x16 sh = v_load(sh_col + u) > zero;
      if (refine) {
        // Head clearance: a depth pixel on the plane under overhead structure counts as off
        // the plane (barrier; obstacle for the shadow state). A pixel without depth outside
        // the shadow whose ray meets the ground: a barrier at a soft edge, else if overhung.
        const v_uint8x16 ov = with_over ? v_load(over_px + u) > zero : zero;
        const v_uint8x16 se = with_soft ? v_load(soft_px + u) : zero;
        const v_uint8x16 free = (kc == zero) & ~sh;
        kc = v_select(ov & (kc == two), on_over, kc);
        kc = v_select(free & se, one, v_select(free & ov, free_over, kc));
      }
      const v_uint8x16 k = kc & three;
      const v_uint8x16 over = (kc & over_code) == over_code;
      const v_uint8x16 valid = k > one, off = k == three, on = k == two;
      const v_uint8x16 barrier = off | ((sh | (k == one)) & ~valid);
      v_store(lab + u, (barrier & one) | (valid & two) | (over & over_bit));
      // Input::shadow_clear: a pixel without (grower) depth whose far stereo lies on the plane
      // counts as ground for the runs, never as depth for its own label.
      const v_uint8x16 cm = clear != nullptr ? v_load(clear + u) : zero;
      const v_uint8x16 on_run = on | ((cm == v_setall_u8(255)) & ~valid);
      const v_uint8x16 seen = valid | (cm > zero);
      const v_uint8x16 o = v_load(obst_col + u), g = v_load(ground_col + u);
      const v_uint8x16 o2 = v_select(off, o + one, o & ~seen);  // + saturates at 255
      const v_uint8x16 g2 = v_select(on_run, g + one, g & ~seen);
      v_store(obst_col + u, o2);
      v_store(ground_col + u, g2);
      const v_uint8x16 set = off & (o2 >= s_run) & track, lift = on_run & (g2 >= s_run) & track;
      v_store(sh_col + u, (sh | set) & ~lift & one);
    }
  }
#endif
  for (; u < u1; ++u) {
    unsigned kc = code_row[u];
    const unsigned sh = sh_col[u];
    if (refine) {
      if (kc == 2 && with_over && over_px[u]) {
        kc = 3 | kCodeOverhung;
      } else if (kc == 0 && !sh) {
        if (with_soft && soft_px[u]) {
          kc = 1;
        } else if (with_over && over_px[u]) {
          kc = 1 | kCodeOverhung;
        }
      }
    }
    const unsigned k = kc & 3u;
    const unsigned valid = k >> 1, off = valid & k & 1u, on = valid & ~k & 1u;
    // Without depth: a barrier if seen only past an obstacle in this column (no colour-only
    // growth there) or if its ray misses the ground within range.
    const unsigned barrier = off | ((valid ^ 1u) & (sh | (k & 1u)));
    lab[u] = static_cast<std::uint8_t>((barrier ? kBarrier : 0) | (valid ? kHasDepth : 0) |
                                       ((kc & kCodeOverhung) ? kOverhung : 0));
    // Depth on the plane resets the obstacle run and extends the ground run, off it the other
    // way round; a run of S takes the column out of / into the shadow (runs saturate at 255).
    // Input::shadow_clear: far stereo on the plane counts as ground for the runs.
    const unsigned cm = clear != nullptr ? clear[u] : 0u;
    const unsigned on_run = on | ((cm == 255u) & (valid ^ 1u));
    const unsigned seen = valid | (cm != 0u);
    const unsigned o = obst_col[u], g = ground_col[u];
    const unsigned o2 = off ? o + (o != 255u) : (seen ? 0u : o);
    const unsigned g2 = on_run ? g + (g != 255u) : (seen ? 0u : g);
    obst_col[u] = static_cast<std::uint8_t>(o2);
    ground_col[u] = static_cast<std::uint8_t>(g2);
    sh_col[u] =
        static_cast<std::uint8_t>((sh | (off & (o2 >= S_run))) & ~(on_run & (g2 >= S_run)) & 1u);
  }
}

// Labels of columns [u0, u1), rows bottom-up (each column scanned from near to far).
void Frame::label_columns(int u0, int u1) {
  for (int v = H - 1; v >= 0; --v) {
    const Eigen::Vector3f r0 = R * Eigen::Vector3f(-cx * ifx, (v - cy) * ify, 1.f);
    classify_row(in.cloud.ptr<float>(v), ws.height_above.ptr<float>(v), u0, u1, r0, n.dot(r0));
    if (soft > 0) soft_edge_row(v, u0, u1);
    label_row(ws.label.ptr<std::uint8_t>(v),
              in.shadow_clear ? in.shadow_clear->ptr<std::uint8_t>(v) : nullptr, u0, u1);
  }
}

// Two bands of rows are the two tasks: Sobel + non-maximum suppression of the band's rows (it reads
// grey rows of the other band), then hysteresis within the band and the band's edge image (pixels
// it would reach in the other band are left for finish_edges), then this task's half of the label
// pass.
void Frame::edges_and_labels(int t) {
  std::int32_t* stack = ws.edge_stack.data() + band_end[t] * W;
  strong_n[t] = detail::canny_nms_rows(ws.gray, canny_lo, canny_hi, band_end[t], band_end[t + 1],
                                       ws.sobel_rows[t], ws.edge_map, stack);
  edge_cross_n[t] =
      detail::canny_hysteresis_band(ws.edge_map, band_end[t], band_end[t + 1], stack, strong_n[t],
                                    ws.edge_stack.data() + N + t * 6 * W);
  detail::canny_edges_rows(ws.edge_map, band_end[t], band_end[t + 1], ws.edges);
  label_columns(t == 0 ? 0 : u_split, t == 0 ? u_split : W);
}

// Hysteresis across the split: edges one band reached at its border continue in the other (same
// edges as one hysteresis over the whole map, edge_detect.hpp). External barrier (walls beyond the
// depth range, VerticalPlaneBarrier): it joins the finished edge image, so the edge merge makes it
// a barrier with the same margin; seeds under it stay traversable (the wall barrier holds only
// pixels without depth, which are never seeds).
void Frame::finish_edges() {
  for (int t = 0; t < 2; ++t)
    detail::canny_hysteresis_cross(ws.edge_map, ws.edge_stack.data() + N + t * 6 * W,
                                   edge_cross_n[t], ws.edge_stack.data(), ws.edges);
  if (in.barrier) cv::bitwise_or(ws.edges, *in.barrier, ws.edges);
}

// Canny edges join the barrier bit, and (margin rule) pixels without depth next to a barrier get
// the block bit, in one vectorised pass over columns [c0, c1) of every row. A neighbour's barrier
// bit is read as (label | edge) & kBarrier, which is the same before and after that neighbour was
// merged, so the result does not depend on the order of the pixels. The two seed tasks run it on
// their column halves except the two columns at the split, [mc0, mc1), which read a column of the
// other half: those are merged after the tasks (they only add kBarrier / kBlock bits, which the
// seed pass neither reads nor writes). No byte is written by one task while the other reads it.
void Frame::edge_merge_cols(int c0, int c1) {
  auto final_barrier = [&](int i) { return (label[i] | edges[i]) & kBarrier; };
  for (int v = 0; v < H; ++v) {
    std::uint8_t* lr = label + v * W;
    const std::uint8_t* er = edges + v * W;
    if (!gap_close) {
      for (int u = c0; u < c1; ++u) lr[u] = static_cast<std::uint8_t>(lr[u] | (er[u] & kBarrier));
      continue;
    }
    // Scalar where a neighbour is outside the image.
    auto one_px = [&](int u) {
      const int i = v * W + u;
      const unsigned near =
          (u > 0 ? final_barrier(i - 1) : 0u) | (u + 1 < W ? final_barrier(i + 1) : 0u) |
          (v > 0 ? final_barrier(i - W) : 0u) | (v + 1 < H ? final_barrier(i + W) : 0u);
      const unsigned l = label[i] | (edges[i] & kBarrier);
      label[i] = static_cast<std::uint8_t>(l | ((near && !(l & kHasDepth)) ? kBlock : 0u));
    };
    int u = c0;
    if (v > 0 && v + 1 < H) {
      if (u == 0 && u < c1) one_px(u++);
#if CV_SIMD128
      using namespace cv;
      const v_uint8x16 bar = v_setall_u8(kBarrier), dep = v_setall_u8(kHasDepth),
                       blk = v_setall_u8(kBlock);
      const v_uint8x16 zero = v_setzero_u8();
      for (; u + 16 <= c1 && u + 17 <= W; u += 16) {
        const std::uint8_t* l0 = lr + u;
        const v_uint8x16 self = v_load(l0) | (v_load(er + u) & bar);
        const v_uint8x16 left = v_load(l0 - 1) | v_load(er + u - 1);
        const v_uint8x16 right = v_load(l0 + 1) | v_load(er + u + 1);
        const v_uint8x16 up = v_load(l0 - W) | v_load(er + u - W);
        const v_uint8x16 down = v_load(l0 + W) | v_load(er + u + W);
        const v_uint8x16 near = ((left | right | up | down) & bar) > zero;
        v_store(lr + u, self | (near & ((self & dep) == zero) & blk));
      }
#endif
    }
    for (; u < c1; ++u) one_px(u);
  }
}

// --- Seeds and their colour model. Each candidate is compared twice: with the pixel it grows from
// (local continuity, stops at soft boundaries Canny misses) and with the colour distribution of the
// seeds (bounded drift: a slow gradient cannot walk the region off the floor's colours, which a
// neighbour-only test allows; a histogram rather than one mean keeps patterned or two-tone floors).
// Yang 2016 compares with the seed; the histogram is that seed comparison made multi-modal.
// One pass per column half [0, part_split), [part_split, W) (the two tasks; the floor usually spans
// both halves, while a row split leaves most of it in the lower band): seeds are marked, boundary
// seeds enter the half's queue segment in raster order, and the seed colours the half's histograms
// (then summed); each half grows from its own segment (grow_half).
void Frame::seed_half(int t) {
  int* hue_h = ws.hue_hist[t].data();
  int* grey_h = ws.grey_hist[t].data();
  std::fill(hue_h, hue_h + kHueBins, 0);
  std::fill(grey_h, grey_h + kGreyBins * kGreyBins, 0);
  std::int32_t* q = queue + col_base[t];
  int nq = 0, nm = 0, nh = 0, ns = 0;
  const int c0 = col_end[t], c1 = col_end[t + 1];
  // The half's edge merge (all but the columns at the split, see edge_merge_cols).
  if (gap_close) {
    edge_merge_cols(t == 0 ? 0 : mc1, t == 0 ? mc0 : W);
  } else {
    edge_merge_cols(c0, c1);  // pixel-local: the whole half
  }
  // From the pixel's colour word: hue, value, chroma, hue defined.
  auto model_px = [&](const std::uint8_t* cw) {
    if (cw[3]) {
      ++hue_h[cw[0] * kHueBins / 256];
      ++nh;
    }
    ++grey_h[(cw[1] >> 2) * kGreyBins + (cw[2] >> 2)];
    ++nm;
  };
  for (int v = 0; v < H; ++v) {
    const bool inner_row = v > 0 && v + 1 < H;
    auto seed_px = [&](int u) {
      const int i = v * W + u;
      if (!prelim[i] || (label[i] & kOverhung)) return;
      label[i] |= kVisited;
      trav[i] = 255;
      ++ns;
      // A seed whose 4-neighbours are all seeds could grow nothing: not queued.
      const bool interior = inner_row && u > 0 && u + 1 < W &&
                            (prelim[i - 1] & prelim[i + 1] & prelim[i - W] & prelim[i + W]) != 0;
      if (!interior) q[nq++] = (v << 16) | u;
      if (!edges[i])
        model_px(cword + 4 * i);  // edge pixels carry blended colours: not in the model
    };
    int u = c0;
#if CV_SIMD128
    if (inner_row && W >= 18) {
      // 16 pixels at a time inside the image: most blocks hold no seed at all (one test), the
      // others are marked and classified on vectors; queue entries and histogram counts are then
      // written lane by lane in raster order (the same as the scalar pass).
      using namespace cv;
      if (u == 0 && u < c1) seed_px(u++);
      const v_uint8x16 zero = v_setzero_u8(), over = v_setall_u8(kOverhung),
                       vis = v_setall_u8(kVisited);
      alignas(16) std::uint8_t hue[16];
      alignas(16) std::uint16_t grey_bin[16];
      for (; u + 16 <= c1 && u + 17 <= W; u += 16) {
        const int i = v * W + u;
        const v_uint8x16 p = v_load(prelim + i);
        if (!v_check_any(p > zero)) continue;
        const v_uint8x16 l = v_load(label + i);
        const v_uint8x16 seed = (p > zero) & ((l & over) == zero);
        const int seed_bits = v_signmask(seed);
        if (!seed_bits) continue;
        v_store(label + i, l | (seed & vis));
        v_store(trav + i, seed);
        ns += __builtin_popcount(static_cast<unsigned>(seed_bits));
        const v_uint8x16 inner = (v_load(prelim + i - 1) & v_load(prelim + i + 1) &
                                  v_load(prelim + i - W) & v_load(prelim + i + W)) > zero;
        for (int bits = v_signmask(seed & ~inner); bits; bits &= bits - 1)
          q[nq++] = (v << 16) | (u + __builtin_ctz(bits));
        const int model_bits = v_signmask(seed & (v_load(edges + i) == zero));
        if (!model_bits) continue;
        v_uint8x16 hh, vv, cc, def;
        v_load_deinterleave(cword + 4 * i, hh, vv, cc, def);  // the colour words
        const int hue_bits = v_signmask(def > zero) & model_bits;
        v_store(hue, hh);
        v_uint16x8 v0, v1, k0, k1;
        v_expand(vv, v0, v1);
        v_expand(cc, k0, k1);
        v_store(grey_bin,
                v_shl<6>(v_shr<2>(v0)) + v_shr<2>(k0));  // (value >> 2) * kGreyBins + (chroma >> 2)
        v_store(grey_bin + 8, v_shl<6>(v_shr<2>(v1)) + v_shr<2>(k1));
        for (int bits = model_bits; bits; bits &= bits - 1) ++grey_h[grey_bin[__builtin_ctz(bits)]];
        for (int bits = hue_bits; bits; bits &= bits - 1)
          ++hue_h[hue[__builtin_ctz(bits)] >> 1];  // * kHueBins / 256
        nm += __builtin_popcount(static_cast<unsigned>(model_bits));
        nh += __builtin_popcount(static_cast<unsigned>(hue_bits));
      }
    }
#endif
    for (; u < c1; ++u) seed_px(u);
  }
  seeds_n[t] = nq;
  seeds_all[t] = ns;
  model_n[t] = nm;
  hue_n[t] = nh;
}

void Frame::merge_edges_at_split() {
  if (gap_close) edge_merge_cols(mc0, mc1);
}

// The halves' histograms summed; model tables dilate by the colour thresholds in bins (rounded up,
// so the model never rejects what the exact distance would accept). The growth's queues start with
// the seeds.
void Frame::build_seed_model() {
  const int n_model = model_n[0] + model_n[1], n_hue = hue_n[0] + hue_n[1];
  auto& hue_hist = ws.hue_hist[0];
  auto& grey_hist = ws.grey_hist[0];
  for (int b = 0; b < kHueBins; ++b) hue_hist[b] += ws.hue_hist[1][b];
  for (int b = 0; b < kGreyBins * kGreyBins; ++b) grey_hist[b] += ws.grey_hist[1][b];
  const int min_grey =
      std::max(1, static_cast<int>(std::ceil(P.seed_model_min_fraction * n_model)));
  const int min_hue = std::max(1, static_cast<int>(std::ceil(P.seed_model_min_fraction * n_hue)));
  build_hue_lut(hue_hist, min_hue, (hue_loose + 1) / 2, ws.hue_ok_loose);
  build_hue_lut(hue_hist, min_hue, (hue_strict + 1) / 2, ws.hue_ok_strict);
  build_grey_lut(grey_hist, min_grey, (grey_loose + 3) / 4, ws.grey_tmp, ws.grey_ok_loose);
  build_grey_lut(grey_hist, min_grey, (grey_strict + 3) / 4, ws.grey_tmp, ws.grey_ok_strict);
  if (n_hue == 0) {
    ws.hue_ok_loose.fill(0);
    ws.hue_ok_strict.fill(0);
  }
  q_tail[0] = seeds_n[0];
  q_tail[1] = seeds_n[1];
}

// --- Breadth-first growth. Hand-written: cv::floodFill has one global tolerance and no per-pixel
// choice between loose/strict thresholds, nor barriers from height, depth steps or an edge map.
// Queue entries are packed (v << 16 | u); every pixel enters at most once.
// Whether a candidate joins depends only on it and the pixel it grows from (their labels other than
// the visited bit, heights, depths and colours, and the seed model, none of which changes during
// growth), never on the order of the visits: the region is the set of pixels reachable from the
// seeds through accepted steps. So the two seed halves grow as two tasks: half t grows only into
// its own columns, from its queue segment (its seeds, then what it grows); a candidate across the
// split is not tested there: its parent goes to the half's crossing list, and the other half tests
// it in the next round. Rounds repeat until one sends nothing across (a pixel of a column at the
// split crosses at most once: at most H entries per half). Same mask whatever the thread count.
void Frame::grow_half(int t) {
  // Everything the loop reads, as locals: through `this` every value would be reloaded after each
  // byte store to the labels.
  std::uint8_t* const lab = label;
  std::uint8_t* const trv = trav;
  std::uint8_t* const xp = exp;
  const std::uint32_t* const col = colour;
  const float* const hgt = hab;
  const float* const dep = depth;
  const int w = W, h = H, c0 = col_end[t], c1 = col_end[t + 1];
  std::int32_t* const qb = queue + col_base[t];
  std::int32_t* const out_list = cross + t * h;
  const std::int32_t* const in_list = cross + (1 - t) * h;
  const float step = P.max_height_step_m, ratio = P.max_depth_step_ratio;
  const int hue_l = hue_loose, hue_s = hue_strict, grey_l = grey_loose, grey_s = grey_strict;
  const std::uint8_t* const hue_ok_l = ws.hue_ok_loose.data();
  const std::uint8_t* const hue_ok_s = ws.hue_ok_strict.data();
  const std::uint8_t* const grey_ok_l = ws.grey_ok_loose.data();
  const std::uint8_t* const grey_ok_s = ws.grey_ok_strict.data();
  int head = q_head[t], tail = q_tail[t], n_out = cross_n[t], n_nd = grown_no_depth[t];
  const int tail0 = tail;
  // Colour test of candidate q against its parent and the seed model; `loose` where depth confirms
  // ground, strict where only colour is known.
  auto colour_ok = [&](const Parent& a, int q, bool loose) {
    const Parent b = decode(col[q]);
    if (a.hue_defined && b.hue_defined) {
      int dh = std::abs(a.hue - b.hue);
      dh = std::min(dh, 256 - dh);
      if (dh > (loose ? hue_l : hue_s)) return false;
      return (loose ? hue_ok_l : hue_ok_s)[b.hue] != 0;
    }
    // Hue undefined on either side (grey floors, asphalt, dark pixels): value and chroma,
    // Chebyshev.
    const int dg = std::max(std::abs(a.value - b.value), std::abs(a.chroma - b.chroma));
    if (dg > (loose ? grey_l : grey_s)) return false;
    return (loose ? grey_ok_l : grey_ok_s)[(b.value >> 2) * kGreyBins + (b.chroma >> 2)] != 0;
  };
  auto try_grow = [&](int p, std::uint8_t lp, const Parent& pc, int q, int uq, int vq) {
    const std::uint8_t lq = lab[q];
    // kBlock: colour-only growth keeps one pixel away from any barrier (the margin rule, bit set
    // in edge_merge_cols): closes the one- and two-pixel gaps Canny leaves where an obstacle's
    // silhouette meets floor of the same shade.
    if (lq & (kBarrier | kVisited | kBlock)) return;
    const bool loose = (lq & kHasDepth) != 0;
    if (loose && (lp & kHasDepth)) {
      if (std::fabs(hgt[q] - hgt[p]) > step) return;
      const float zp = dep[p], zq = dep[q];
      if (zp > 0.f && zq > 0.f && std::fabs(zq - zp) > ratio * std::min(zp, zq)) return;
    }
    if (!colour_ok(pc, q, loose)) return;
    lab[q] = static_cast<std::uint8_t>(lq | kVisited);
    // Grown pixels are never preliminary ground (those are seeds, or overhung and barriers).
    trv[q] = 255;
    xp[q] = 255;
    n_nd += !loose;
    qb[tail++] = (vq << 16) | uq;
  };
  // Candidates the other half sent in the last round: the parent is in the column next to this
  // half (visited, so the other half no longer writes its label).
  for (int k = inbox_begin[t]; k < inbox_end[t]; ++k) {
    const std::int32_t e = in_list[k];
    const int u = e & 0xffff, v = e >> 16;
    const int p = v * w + u, uq = t == 0 ? u - 1 : u + 1;
    try_grow(p, lab[p], decode(col[p]), v * w + uq, uq, v);
  }
  while (head < tail) {
    const std::int32_t e = qb[head++];
    const int u = e & 0xffff, v = e >> 16;
    const int p = v * w + u;
    const std::uint8_t lp = lab[p];
    const Parent pc = decode(col[p]);
    if (u > c0) {
      try_grow(p, lp, pc, p - 1, u - 1, v);
    } else if (u > 0) {
      out_list[n_out++] = e;  // half 1's first column: the candidate to the left is half 0's
    }
    if (u + 1 < c1) {
      try_grow(p, lp, pc, p + 1, u + 1, v);
    } else if (u + 1 < w) {
      out_list[n_out++] = e;  // half 0's last column: the candidate to the right is half 1's
    }
    if (v > 0) try_grow(p, lp, pc, p - w, u, v - 1);
    if (v + 1 < h) try_grow(p, lp, pc, p + w, u, v + 1);
  }
  q_head[t] = head;
  q_tail[t] = tail;
  cross_n[t] = n_out;
  grown[t] += tail - tail0;
  grown_no_depth[t] = n_nd;
}

// Next round: each half tests what the other sent in this one; false when neither sent anything.
bool Frame::next_round() {
  inbox_begin[0] = inbox_end[0];
  inbox_end[0] = cross_n[1];
  inbox_begin[1] = inbox_end[1];
  inbox_end[1] = cross_n[0];
  return inbox_begin[0] != inbox_end[0] || inbox_begin[1] != inbox_end[1];
}

// The masks were written by the seed pass and the growth; the counts are the tasks' sums.
void Frame::write_counts() const {
  out.trav_px = seeds_all[0] + seeds_all[1] + grown[0] + grown[1];
  out.expanded_px = grown[0] + grown[1];
  out.expanded_no_depth_px = grown_no_depth[0] + grown_no_depth[1];
}

}  // namespace

// The recipe (Yang 2016, Sec. 3.3, with this project's barriers): steps 1-8 of Frame. Two tasks
// where a step has two halves (row bands or column halves); the same masks with 1 or 2 threads.
void SeededRegionGrower::operator()(const Input& in, Workspace& ws, Result& out) const {
  check_input(in);
  if (!ws.scratch_) ws.scratch_ = std::make_unique<Workspace::Scratch>();
  Frame f(params_, in, *ws.scratch_, out);
  const int threads = params_.num_threads;
  // 1-2. Head-clearance counts, blur / grey / HSV / colour words and soft-edge sums per row band;
  //      then the overhung cells and the sums at the band split.
  two_tasks(threads, [&f](int t) {
    f.count_overhead(t);
    f.prepare_band(t);
    f.soft_edge_sums(t);
  });
  f.flag_overhung_cells();
  f.soft_edge_sums_at_split();
  // 3-4. Canny per row band with the per-pixel labels per column half; Canny across the split.
  two_tasks(threads, [&f](int t) { f.edges_and_labels(t); });
  f.finish_edges();
  // 5-6. Seeds and their colour model, per column half.
  two_tasks(threads, [&f](int t) { f.seed_half(t); });
  f.merge_edges_at_split();
  f.build_seed_model();
  // 7. Growth, in rounds until nothing crosses the column split.
  do {
    two_tasks(threads, [&f](int t) { f.grow_half(t); });
  } while (f.next_round());
  // 8. Counts.
  f.write_counts();
}

}  // namespace trav
