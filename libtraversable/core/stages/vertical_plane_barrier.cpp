// VerticalPlaneBarrier (header: what and why). operator() is the recipe, one function per step:
//  1. collect_vertical_cells: floor-plan grid of the off-ground points, the cells spanning height;
//  2. find_walls: sequential line RANSAC over them (sample_line, refit_line, longest_run,
//     take_wall: a long, thin run is a wall);
//  3. depth_reach: how far this frame's depth reaches;
//  4-5. WallView::place: each wall's extents (ends cut by the range are extended, unless probes or
//     points see through them) and its image polygon; keep_pixels_without_depth: the barrier.
#include "traversable/vertical_plane_barrier.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <opencv2/core/hal/intrin.hpp>
#include <sstream>
#include <string>

#include "mat_util.hpp"
#include "problems.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr detail::Check check{"VerticalPlaneBarrier::Params::"};
constexpr int GC = VerticalPlaneBarrier::kGridCells;
constexpr float kCell = VerticalPlaneBarrier::kCellM;
constexpr float kGridX0 = -0.5f * GC * kCell;  // -12.8 m
constexpr float kGridY0 = -3.2f;
constexpr int kReachBins = VerticalPlaneBarrier::kReachBins;
constexpr float kReachInvBin = 20.f;  // 0.05 m bins
// The depth reach of a frame: the depth that this many sampled pixels reach or exceed (the farthest
// few measurements are noise or a stray reflection; ~0.1 % of the 19 200 samples at 640x480).
constexpr int kReachSamples = 16;

}  // namespace

std::vector<std::string> VerticalPlaneBarrier::Params::validate() const {
  const Params& p = *this;
  std::vector<std::string> pr;
  check(pr, p.max_planes >= 0 && p.max_planes <= VerticalPlaneBarrier::kMaxPlanes, "max_planes",
        p.max_planes, "in [0, 8]");
  check(pr, p.min_height_m > 0.f && p.min_height_m <= 1.f, "min_height_m", p.min_height_m,
        "in (0, 1]");
  check(pr, p.min_vertical_extent_m > 0.f && p.min_vertical_extent_m <= 2.f,
        "min_vertical_extent_m", p.min_vertical_extent_m, "in (0, 2]");
  check(pr, p.max_height_m > p.min_height_m + p.min_vertical_extent_m && p.max_height_m <= 5.f,
        "max_height_m", p.max_height_m, "> min_height_m + min_vertical_extent_m and <= 5");
  check(pr, p.sample_step >= 1 && p.sample_step <= 8, "sample_step", p.sample_step, "in [1, 8]");
  check(pr, p.min_cell_points >= 1 && p.min_cell_points <= 1000, "min_cell_points",
        p.min_cell_points, "in [1, 1000]");
  check(pr, p.line_tolerance_m > 0.f && p.line_tolerance_m <= 0.5f, "line_tolerance_m",
        p.line_tolerance_m, "in (0, 0.5]");
  check(pr, p.min_length_m > 0.f && p.min_length_m <= 10.f, "min_length_m", p.min_length_m,
        "in (0, 10]");
  check(pr, p.max_gap_m >= kCell && p.max_gap_m <= 5.f, "max_gap_m", p.max_gap_m,
        "in [0.1 (one grid cell), 5]");
  check(pr, p.max_thickness_m > p.line_tolerance_m && p.max_thickness_m <= 2.f, "max_thickness_m",
        p.max_thickness_m, "in (line_tolerance_m, 2]");
  check(pr, p.max_beside_fraction >= 0.f && p.max_beside_fraction <= 10.f, "max_beside_fraction",
        p.max_beside_fraction, "in [0, 10]");
  check(pr, p.ransac_iterations >= 1 && p.ransac_iterations <= 10000, "ransac_iterations",
        p.ransac_iterations, "in [1, 10000]");
  check(pr, p.end_margin_m >= 0.f && p.end_margin_m <= 1.f, "end_margin_m", p.end_margin_m,
        "in [0, 1]");
  check(pr, p.probe_distance_m > 0.f && p.probe_distance_m <= 2.f, "probe_distance_m",
        p.probe_distance_m, "in (0, 2]");
  check(pr, p.max_range_m > 0.f && p.max_range_m <= 100.f, "max_range_m", p.max_range_m,
        "in (0, 100]");
  check(pr, p.range_margin >= 0.f && p.range_margin < 1.f, "range_margin", p.range_margin,
        "in [0, 1)");
  check(pr, p.max_seen_through >= 0.f && p.max_seen_through <= 1.f, "max_seen_through",
        p.max_seen_through, "in [0, 1]");
  check(pr, p.min_recession >= 0.f && p.min_recession <= 1.f, "min_recession", p.min_recession,
        "in [0, 1]");
  return pr;
}

namespace {

// The message is built only on failure: the per-frame check must not allocate.
constexpr detail::Require require{"VerticalPlaneBarrier"};

using detail::size_str;

void check_input(const VerticalPlaneBarrier::Input& in) {
  require(!in.cloud.empty() && in.cloud.type() == CV_32FC3,
          [&] { return "cloud must be a non-empty CV_32FC3 world cloud"; });
  require(in.depth.type() == CV_32FC1 && in.depth.size() == in.cloud.size(), [&] {
    return "depth must be CV_32FC1 of the cloud size " + size_str(in.cloud) + ", got " +
           size_str(in.depth);
  });
  require(in.K.width == in.cloud.cols && in.K.height == in.cloud.rows && in.K.fx > 0 && in.K.fy > 0,
          [&] {
            return "intrinsics " + std::to_string(in.K.width) + "x" + std::to_string(in.K.height) +
                   " (fx, fy > 0) must match the cloud size " + size_str(in.cloud);
          });
  require(!in.all_cloud ||
              (in.all_cloud->type() == CV_32FC3 && in.all_cloud->size() == in.cloud.size()),
          [&] {
            return "all_cloud must be CV_32FC3 of the cloud size " + size_str(in.cloud) + ", got " +
                   size_str(*in.all_cloud);
          });
  require(
      std::isfinite(in.camera_height_m) && in.plane.n.allFinite() && std::isfinite(in.plane.d) &&
          std::fabs(in.plane.n.z()) > 0.5f,
      [&] { return "camera height and plane must be finite, the plane within 60 deg of level"; });
}

// Deterministic generator of the line RANSAC (xorshift32; a fixed seed per frame: the same input
// gives the same walls).
struct Rng {
  std::uint32_t s = 0x9e3779b9u;
  int below(int n) {
    s ^= s << 13;
    s ^= s >> 17;
    s ^= s << 5;
    return static_cast<int>(s % static_cast<std::uint32_t>(n));
  }
};

bool valid_depth(float z) { return z > 0.f && std::isfinite(z); }

// Rows of the convex polygon (u[i], v[i]), pixel centres at integer coordinates, every `step`-th
// row: f(row, first column, last column) for each non-empty span inside the image.
template <typename F>
void for_each_span(const float* u, const float* v, int n, int rows, int cols, int step, F&& f) {
  float vmin = v[0], vmax = v[0];
  for (int i = 1; i < n; ++i) {
    vmin = std::min(vmin, v[i]);
    vmax = std::max(vmax, v[i]);
  }
  const int row0 = std::max(0, static_cast<int>(std::ceil(vmin)));
  const int row1 = std::min(rows - 1, static_cast<int>(std::floor(vmax)));
  for (int r = row0; r <= row1; r += step) {
    const float y = static_cast<float>(r);
    float xl = std::numeric_limits<float>::max(), xr = -std::numeric_limits<float>::max();
    for (int i = 0; i < n; ++i) {
      const int j = (i + 1) % n;
      const float ya = v[i], yb = v[j];
      if (!((ya <= y && y < yb) || (yb <= y && y < ya))) continue;  // half-open: each vertex once
      const float x = u[i] + (y - ya) * (u[j] - u[i]) / (yb - ya);
      xl = std::min(xl, x);
      xr = std::max(xr, x);
    }
    if (!(xl <= xr)) continue;
    const int a = std::max(0, static_cast<int>(std::ceil(xl)));
    const int b = std::min(cols - 1, static_cast<int>(std::floor(xr)));
    if (a <= b) f(r, a, b);
  }
}

// Scanline fill (255) of a convex polygon; grows the bounding box [r0, r1] x [c0, c1] of the pixels
// filled. Hand-written: cv::fillConvexPoly copies the vertices into a std::vector per call (OpenCV
// 4.6), a per-frame allocation.
void fill_convex(const float* u, const float* v, int n, cv::Mat& mask, int& r0, int& r1, int& c0,
                 int& c1) {
  for_each_span(u, v, n, mask.rows, mask.cols, 1, [&](int r, int a, int b) {
    std::memset(mask.ptr<std::uint8_t>(r) + a, 255, static_cast<std::size_t>(b - a + 1));
    r0 = std::min(r0, r);
    r1 = std::max(r1, r);
    c0 = std::min(c0, a);
    c1 = std::max(c1, b);
  });
}

}  // namespace

// Every per-frame buffer of the stage, sized on the first frame and reused after (nothing is
// allocated in steady state). Declared only in the header: its layout is not ABI.
struct VerticalPlaneBarrier::Workspace::Scratch {
  struct Cell {
    float sx = 0, sy = 0, h_min = 0, h_max = 0;
    int n = 0;
  };
  std::vector<Cell> grid;                ///< kGridCells^2, cleared through `touched`
  std::vector<std::int32_t> touched;     ///< cells written this frame
  std::vector<Eigen::Vector2f> pts;      ///< mean points of the vertical cells
  std::vector<Eigen::Vector2f> heights;  ///< (min, max) height of the vertical cells
  std::vector<std::uint8_t> used;        ///< vertical cell taken by a wall already
  std::vector<std::int32_t>
      free_cells;  ///< vertical cells not taken yet (the RANSAC samples these)
  std::vector<std::pair<float, int>> order;  ///< (s, cell) of a line's inliers, sorted
  cv::Mat poly;  ///< CV_8UC1: the walls' image polygons (all-zero between frames)
  std::array<int, kReachBins> depth_hist{};
};
VerticalPlaneBarrier::VerticalPlaneBarrier(Params params) : params_(params) {
  throw_if_problems("VerticalPlaneBarrier", params_.validate());
}

VerticalPlaneBarrier::Workspace::Workspace() = default;
VerticalPlaneBarrier::Workspace::~Workspace() = default;
VerticalPlaneBarrier::Workspace::Workspace(Workspace&&) noexcept = default;
VerticalPlaneBarrier::Workspace& VerticalPlaneBarrier::Workspace::operator=(Workspace&&) noexcept =
    default;

namespace {

using Scratch = VerticalPlaneBarrier::Workspace::Scratch;
using Wall = VerticalPlaneBarrier::Wall;
using Params = VerticalPlaneBarrier::Params;

// --- 1. Floor-plan grid of the off-ground points: per 0.1 m cell the mean (x, y) and the height
// range. Only the cells written are cleared afterwards (the grid is 1.3 MB; a frame touches a few
// thousand cells). Vertical cells: min_cell_points points over at least min_vertical_extent_m of
// height; their mean points and height ranges go to ws.pts / ws.heights.
void collect_vertical_cells(const Params& P, const VerticalPlaneBarrier::Input& in, Scratch& ws) {
  const int W = in.cloud.cols, H = in.cloud.rows;
  const Eigen::Vector3f n = in.plane.n;
  const float d = in.plane.d;
  if (ws.grid.size() != static_cast<std::size_t>(GC * GC))
    ws.grid.assign(static_cast<std::size_t>(GC * GC), Scratch::Cell{});
  if (ws.touched.capacity() < static_cast<std::size_t>(GC * GC))
    ws.touched.reserve(static_cast<std::size_t>(GC * GC));
  ws.touched.clear();
  const float h_lo = P.min_height_m, h_hi = P.max_height_m;
  const float inv_cell = 1.f / kCell;
  auto add_point = [&](const float* p) {
    const float h = n.x() * p[0] + n.y() * p[1] + n.z() * p[2] + d;
    if (!(h >= h_lo && h <= h_hi)) return;  // also NaN (no point)
    const float gx = (p[0] - kGridX0) * inv_cell, gy = (p[1] - kGridY0) * inv_cell;
    if (!(gx >= 0.f && gy >= 0.f && gx < static_cast<float>(GC) && gy < static_cast<float>(GC)))
      return;
    const int idx = static_cast<int>(gy) * GC + static_cast<int>(gx);
    Scratch::Cell& cell = ws.grid[static_cast<std::size_t>(idx)];
    if (cell.n == 0) {
      ws.touched.push_back(idx);
      cell.h_min = cell.h_max = h;
    } else {
      cell.h_min = std::min(cell.h_min, h);
      cell.h_max = std::max(cell.h_max, h);
    }
    cell.sx += p[0];
    cell.sy += p[1];
    ++cell.n;
  };
  const int step = P.sample_step;
  for (int v = 0; v < H; v += step) {
    const float* c = in.cloud.ptr<float>(v);
    int u = 0;
#if CV_SIMD128
    if (step == 2) {
      // Most samples are floor or have no point: 8 pixels at a time, a block with no even-column
      // point in the height band is skipped with one test (the band widened by 1 mm so that the
      // scalar test decides every point in it).
      using namespace cv;
      const v_float32x4 vnx = v_setall_f32(n.x()), vny = v_setall_f32(n.y()),
                        vnz = v_setall_f32(n.z());
      const v_float32x4 vd = v_setall_f32(d), lo = v_setall_f32(h_lo - 1e-3f),
                        hi = v_setall_f32(h_hi + 1e-3f);
      const v_uint32x4 even(0xffffffffu, 0u, 0xffffffffu, 0u);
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
        for (int k = 0; k < 8; k += 2) add_point(c + 3 * (u + k));
      }
    }
#endif
    for (; u < W; u += step) add_point(c + 3 * u);
  }
  ws.pts.clear();
  ws.heights.clear();
  if (ws.pts.capacity() < ws.touched.size()) {
    ws.pts.reserve(static_cast<std::size_t>(GC * GC));
    ws.heights.reserve(static_cast<std::size_t>(GC * GC));
  }
  for (const std::int32_t idx : ws.touched) {
    Scratch::Cell& cell = ws.grid[static_cast<std::size_t>(idx)];
    if (cell.n >= P.min_cell_points && cell.h_max - cell.h_min >= P.min_vertical_extent_m) {
      ws.pts.emplace_back(cell.sx / static_cast<float>(cell.n),
                          cell.sy / static_cast<float>(cell.n));
      ws.heights.emplace_back(cell.h_min, cell.h_max);
    }
    cell = Scratch::Cell{};
  }
}

// A line n.q = c of the floor plan (n unit), its inliers' centroid and direction along it.
struct Line {
  Eigen::Vector2f n{1.f, 0.f};
  float c = 0.f;
  Eigen::Vector2f centroid = Eigen::Vector2f::Zero();
  Eigen::Vector2f dir{0.f, -1.f};
};

// Is free vertical cell i within the line tolerance of `line`?
inline bool is_inlier(const Scratch& ws, const Line& line, int i, float tol) {
  return !(ws.used[static_cast<std::size_t>(i)] ||
           std::fabs(line.n.dot(ws.pts[static_cast<std::size_t>(i)]) - line.c) > tol);
}

// RANSAC over the free vertical cells: the two-cell hypothesis with the most inliers; false when it
// has fewer than 3.
bool sample_line(const Params& P, Scratch& ws, Rng& rng, Line& line) {
  const int nv = static_cast<int>(ws.pts.size());
  const int free_n = static_cast<int>(ws.free_cells.size());
  const float tol = P.line_tolerance_m;
  const float min_sep2 = 4.f * kCell * kCell;  // hypothesis cells at least 0.2 m apart
  int best = 0;
  Eigen::Vector2f best_n(1, 0);
  float best_c = 0;
  for (int it = 0; it < P.ransac_iterations; ++it) {
    const int a = ws.free_cells[static_cast<std::size_t>(rng.below(free_n))];
    const int b = ws.free_cells[static_cast<std::size_t>(rng.below(free_n))];
    if (a == b) continue;
    const Eigen::Vector2f pa = ws.pts[static_cast<std::size_t>(a)],
                          pb = ws.pts[static_cast<std::size_t>(b)];
    const Eigen::Vector2f dab = pb - pa;
    if (dab.squaredNorm() < min_sep2) continue;
    const Eigen::Vector2f nn = Eigen::Vector2f(-dab.y(), dab.x()).normalized();
    const float cc = nn.dot(pa);
    int count = 0;
    for (int i = 0; i < nv; ++i) {
      count += ws.used[static_cast<std::size_t>(i)] == 0 &&
               std::fabs(nn.dot(ws.pts[static_cast<std::size_t>(i)]) - cc) <= tol;
    }
    if (count > best) {
      best = count;
      best_n = nn;
      best_c = cc;
    }
  }
  line.n = best_n;
  line.c = best_c;
  return best >= 3;
}

// Least-squares refit (principal axis of the inliers), twice; the direction along the line.
void refit_line(const Params& P, const Scratch& ws, Line& line) {
  const int nv = static_cast<int>(ws.pts.size());
  const float tol = P.line_tolerance_m;
  for (int pass = 0; pass < 2; ++pass) {
    Eigen::Vector2f m = Eigen::Vector2f::Zero();
    int k = 0;
    for (int i = 0; i < nv; ++i) {
      if (!is_inlier(ws, line, i, tol)) continue;
      m += ws.pts[static_cast<std::size_t>(i)];
      ++k;
    }
    if (k < 3) break;
    m /= static_cast<float>(k);
    float sxx = 0, sxy = 0, syy = 0;
    for (int i = 0; i < nv; ++i) {
      if (!is_inlier(ws, line, i, tol)) continue;
      const Eigen::Vector2f e = ws.pts[static_cast<std::size_t>(i)] - m;
      sxx += e.x() * e.x();
      sxy += e.x() * e.y();
      syy += e.y() * e.y();
    }
    // Direction of the larger eigenvalue of [[sxx, sxy], [sxy, syy]].
    const float theta = 0.5f * std::atan2(2.f * sxy, sxx - syy);
    const Eigen::Vector2f dir(std::cos(theta), std::sin(theta));
    line.n = Eigen::Vector2f(-dir.y(), dir.x());
    line.c = line.n.dot(m);
    line.centroid = m;
  }
  line.dir = Eigen::Vector2f(line.n.y(), -line.n.x());
}

// Inliers ordered along the line (ws.order); [best0, best1]: the longest run without a gap
// > max_gap_m. False when the line has no inliers.
bool longest_run(const Params& P, Scratch& ws, const Line& line, int& best0, int& best1) {
  const int nv = static_cast<int>(ws.pts.size());
  ws.order.clear();
  for (int i = 0; i < nv; ++i) {
    if (!is_inlier(ws, line, i, P.line_tolerance_m)) continue;
    ws.order.emplace_back(line.dir.dot(ws.pts[static_cast<std::size_t>(i)] - line.centroid), i);
  }
  std::sort(ws.order.begin(), ws.order.end());
  int run0 = 0;
  best0 = best1 = 0;
  for (int k = 1; k <= static_cast<int>(ws.order.size()); ++k) {
    const bool split = k == static_cast<int>(ws.order.size()) ||
                       ws.order[static_cast<std::size_t>(k)].first -
                               ws.order[static_cast<std::size_t>(k - 1)].first >
                           P.max_gap_m;
    if (!split) continue;
    const float len = ws.order[static_cast<std::size_t>(k - 1)].first -
                      ws.order[static_cast<std::size_t>(run0)].first;
    const float best_len = ws.order[static_cast<std::size_t>(best1)].first -
                           ws.order[static_cast<std::size_t>(best0)].first;
    if (len > best_len) {
      best0 = run0;
      best1 = k - 1;
    }
    run0 = k;
  }
  return !ws.order.empty();
}

// The run [best0, best1] of `line` as a wall, its cells taken either way (a failed line must not be
// found again); false when it is too short or not thin.
bool take_wall(const Params& P, Scratch& ws, const Line& line, int best0, int best1, Wall& w) {
  const int nv = static_cast<int>(ws.pts.size());
  const float tol = P.line_tolerance_m;
  const float s0 = ws.order[static_cast<std::size_t>(best0)].first,
              s1 = ws.order[static_cast<std::size_t>(best1)].first;
  w = Wall{};
  w.h_min = 1e9f;
  w.h_max = -1e9f;
  for (int k = best0; k <= best1; ++k) {
    const int i = ws.order[static_cast<std::size_t>(k)].second;
    ws.used[static_cast<std::size_t>(i)] = 1;
    w.h_min = std::min(w.h_min, ws.heights[static_cast<std::size_t>(i)].x());
    w.h_max = std::max(w.h_max, ws.heights[static_cast<std::size_t>(i)].y());
  }
  // Cells are 0.1 m: a run of k cells covers ~k * 0.1 m of wall.
  const int run_cells = best1 - best0 + 1;
  if (s1 - s0 + kCell < P.min_length_m || run_cells < 3) return false;
  // A wall is thin: beside the segment (within max_thickness_m of the line, outside the inlier
  // band) there is little other vertical structure. A line through a cluster (a chair's back,
  // seat and legs; a table's panel and legs) has many cells beside it.
  int beside = 0;
  for (int i = 0; i < nv; ++i) {
    const Eigen::Vector2f& q = ws.pts[static_cast<std::size_t>(i)];
    const float off = std::fabs(line.n.dot(q) - line.c), s = line.dir.dot(q - line.centroid);
    beside += off > tol && off <= P.max_thickness_m && s >= s0 && s <= s1;
  }
  if (static_cast<float>(beside) > P.max_beside_fraction * static_cast<float>(run_cells))
    return false;
  w.normal = line.n;
  w.dir = line.dir;
  w.origin = line.centroid;
  w.s_min = s0 - 0.5f * kCell;
  w.s_max = s1 + 0.5f * kCell;
  w.cells = run_cells;
  return true;
}

// --- 2. Walls: sequential RANSAC for lines over the vertical cells (each cell one vote, so the
// near, densely sampled part of a wall does not outvote its far part), least-squares refit on the
// inliers, then the longest run of inliers without a gap > max_gap_m is the segment.
// Hand-written: cv::HoughLinesP and PCL's SACSegmentation allocate per call, and there are only
// a few hundred cells.
void find_walls(const Params& P, Scratch& ws, VerticalPlaneBarrier::Result& out) {
  const int nv = static_cast<int>(ws.pts.size());
  if (ws.used.capacity() < static_cast<std::size_t>(GC * GC)) {
    ws.used.reserve(static_cast<std::size_t>(GC * GC));
    ws.free_cells.reserve(static_cast<std::size_t>(GC * GC));
  }
  ws.used.assign(static_cast<std::size_t>(nv), 0);
  if (ws.order.capacity() < static_cast<std::size_t>(nv))
    ws.order.reserve(static_cast<std::size_t>(GC * GC));
  Rng rng;
  for (int attempt = 0; attempt < P.max_planes && out.num_walls < P.max_planes; ++attempt) {
    ws.free_cells.clear();
    for (int i = 0; i < nv; ++i) {
      if (!ws.used[static_cast<std::size_t>(i)]) ws.free_cells.push_back(i);
    }
    if (ws.free_cells.size() < 3) break;
    Line line;
    if (!sample_line(P, ws, rng, line)) break;
    refit_line(P, ws, line);
    int best0 = 0, best1 = 0;
    if (!longest_run(P, ws, line, best0, best1)) break;
    Wall w;
    if (take_wall(P, ws, line, best0, best1, w))
      out.walls[static_cast<std::size_t>(out.num_walls++)] = w;
  }
}

// --- 3. The frame's depth reach: the depth that kReachSamples of the samples (every 4th pixel in
// u and v, 0.05 m bins) reach or exceed; 0 without depth.
float depth_reach(const cv::Mat& depth, std::array<int, kReachBins>& hist) {
  hist.fill(0);
  for (int v = 0; v < depth.rows; v += 4) {
    const float* zr = depth.ptr<float>(v);
    for (int u = 0; u < depth.cols; u += 4) {
      const float z = zr[u];
      if (valid_depth(z))
        ++hist[static_cast<std::size_t>(
            std::min(kReachBins - 1, static_cast<int>(z * kReachInvBin)))];
    }
  }
  for (int b = kReachBins - 1, acc = 0; b >= 0; --b) {
    acc += hist[static_cast<std::size_t>(b)];
    if (acc >= kReachSamples) return static_cast<float>(b) / kReachInvBin;
  }
  return 0.f;
}

// --- 4-5. Extents and the barrier polygon of each wall, in the camera's view.
class WallView {
 public:
  WallView(const Params& P, const VerticalPlaneBarrier::Input& in, float reach)
      : P_(P),
        in_(in),
        n_(in.plane.n),
        d_(in.plane.d),
        Rt_(in.R_world_camera.transpose()),
        cam_(0.f, 0.f, in.camera_height_m),
        fx_(static_cast<float>(in.K.fx)),
        fy_(static_cast<float>(in.K.fy)),
        cx_(static_cast<float>(in.K.cx)),
        cy_(static_cast<float>(in.K.cy)),
        W_(in.cloud.cols),
        H_(in.cloud.rows),
        reach_(reach) {}

  // 4. The wall's extents (extended ends, barrier span and heights); 5. its barrier quad clipped
  // to the space in front of the camera, dropped when points are seen through it, else filled into
  // `poly` (growing the bounding box [r0, r1] x [c0, c1]).
  void place(Wall& w, cv::Mat& poly, int& r0, int& r1, int& c0, int& c1) const;

 private:
  // World point at (x, y) and plane height hh; its camera coordinates.
  Eigen::Vector3f world_at(const Eigen::Vector2f& xy, float hh) const {
    return Eigen::Vector3f(xy.x(), xy.y(), (hh - d_ - n_.x() * xy.x() - n_.y() * xy.y()) / n_.z());
  }
  Eigen::Vector3f camera_point(const Eigen::Vector2f& xy, float hh) const {
    return Rt_ * (world_at(xy, hh) - cam_);
  }
  bool continuation_seen_through(const Wall& w, float sign) const;
  bool range_limited(const Wall& w, float sign) const;
  float extend_to_range(const Wall& w, float sign) const;
  bool seen_through(const Wall& w, const float* pu, const float* pv, int nc) const;

  const Params& P_;
  const VerticalPlaneBarrier::Input& in_;
  const Eigen::Vector3f n_;
  const float d_;
  const Eigen::Matrix3f Rt_;
  const Eigen::Vector3f cam_;
  const float fx_, fy_, cx_, cy_;
  const int W_, H_;
  const float reach_;
};

// Is the continuation of wall w beyond its end (sign +1: s_max, -1: s_min) contradicted? A probe
// is contradicted when most measured pixels around its image point lie clearly *behind* it (the
// view passes where the wall would be). Probes outside the image or behind the camera, and pixels
// without depth or nearer than the probe (occluders), do not contradict.
bool WallView::continuation_seen_through(const Wall& w, float sign) const {
  const float s_end = sign > 0 ? w.s_max : w.s_min;
  int contradicted = 0;
  for (int k = 1; k <= 2; ++k) {
    const Eigen::Vector2f xy =
        w.origin + w.dir * (s_end + sign * P_.probe_distance_m * 0.5f * static_cast<float>(k));
    for (int j = 1; j <= 3; ++j) {
      const float hh = w.h_min + (w.h_max - w.h_min) * 0.25f * static_cast<float>(j);
      const Eigen::Vector3f pc = camera_point(xy, hh);
      if (pc.z() < 0.1f) continue;
      const float u = fx_ * pc.x() / pc.z() + cx_, v = fy_ * pc.y() / pc.z() + cy_;
      if (!(u >= 2.f && v >= 2.f && u < static_cast<float>(W_ - 2) &&
            v < static_cast<float>(H_ - 2)))
        continue;
      const int iu = static_cast<int>(u), iv = static_cast<int>(v);
      int behind = 0, measured = 0;
      for (int dv = -2; dv <= 2; dv += 2) {
        for (int du = -2; du <= 2; du += 2) {
          const float z = in_.depth.ptr<float>(iv + dv)[iu + du];
          if (!valid_depth(z)) continue;
          ++measured;
          behind += z > pc.z() * 1.05f + 0.05f;
        }
      }
      contradicted += measured >= 3 && 2 * behind > measured;
    }
  }
  return contradicted >= 2;
}

// Was the segment's end cut by the sensor's range rather than by the wall's own end? Its camera
// depth (the farther of its bottom and top corners) is within range_margin of the frame's depth
// reach, and probe_distance_m farther along the wall is beyond the reach, the wall running away
// from the camera (depth grows by >= min_recession per metre along it): the continuation could
// not have been measured. Otherwise it would have been, and nothing measured there means the
// wall ends: the back of a chair at 3.7 m (4 m reach) whose sides show the room beyond the range;
// a box front at the range limit, which faces the camera and so lies at one depth (measured
// on sim:office and sim:dropoff: without these two tests they barred 4-35 k px of floor a frame).
bool WallView::range_limited(const Wall& w, float sign) const {
  const float s_end = sign > 0 ? w.s_max : w.s_min;
  const Eigen::Vector2f e = w.origin + w.dir * s_end;
  const Eigen::Vector2f beyond = w.origin + w.dir * (s_end + sign * P_.probe_distance_m);
  const float z_end = std::max(camera_point(e, w.h_min).z(), camera_point(e, w.h_max).z());
  const float z_beyond =
      std::max(camera_point(beyond, w.h_min).z(), camera_point(beyond, w.h_max).z());
  return reach_ > 0.f && z_end >= reach_ * (1.f - P_.range_margin) && z_beyond >= reach_ &&
         z_beyond - z_end >= P_.min_recession * P_.probe_distance_m;
}

// Along-line parameter beyond s_end (direction sign) where the horizontal range from the camera
// (x, y) = (0, 0) reaches max_range_m; s_end itself when it is already beyond.
float WallView::extend_to_range(const Wall& w, float sign) const {
  const float s_end = sign > 0 ? w.s_max : w.s_min;
  // |origin + s dir|^2 = R^2: s^2 + 2 s (o.dir) + |o|^2 - R^2 = 0
  const float b = w.origin.dot(w.dir), c = w.origin.squaredNorm() - P_.max_range_m * P_.max_range_m;
  const float disc = b * b - c;
  if (disc <= 0.f) return s_end;
  const float root = sign > 0 ? -b + std::sqrt(disc) : -b - std::sqrt(disc);
  return sign > 0 ? std::max(s_end, root) : std::min(s_end, root);
}

// The whole extension must be consistent with a wall there, not only the probes at its end:
// measured points seen through it (behind the plane, beside the observed segment) mean the
// wall is not there (passive stereo's scattered errors on grass made a 1.3 m "wall" whose
// extension swept the verge; sim:school_road, stereo mode, where the stereo depth beyond the
// trusted range shows the verge behind it). Every 2nd row and column of the image polygon.
bool WallView::seen_through(const Wall& w, const float* pu, const float* pv, int nc) const {
  const float side_cam = -w.normal.dot(w.origin);  // n.(camera xy = 0) - c
  const cv::Mat& seen_cloud = in_.all_cloud ? *in_.all_cloud : in_.cloud;
  int measured = 0, behind = 0;
  for_each_span(pu, pv, nc, H_, W_, 2, [&](int r, int ua, int ub) {
    const float* cr = seen_cloud.ptr<float>(r);
    for (int uu = ua; uu <= ub; uu += 2) {
      const float* p = cr + 3 * uu;
      if (!(p[0] == p[0])) continue;
      ++measured;
      const Eigen::Vector2f q(p[0], p[1]);
      const float side = w.normal.dot(q - w.origin), s_q = w.dir.dot(q - w.origin);
      const bool beyond = (w.extended_max && s_q > w.s_max) || (w.extended_min && s_q < w.s_min);
      // Clearly behind: by more than the tolerance and 8 % of the point's range (far stereo
      // puts the wall's own points on both sides of its plane).
      const float margin = std::max(P_.line_tolerance_m, 0.08f * q.norm());
      behind += beyond && side * side_cam < 0.f && std::fabs(side) > margin;
    }
  });
  return behind >= 8 &&
         static_cast<float>(behind) > P_.max_seen_through * static_cast<float>(measured);
}

void WallView::place(Wall& w, cv::Mat& poly, int& r0, int& r1, int& c0, int& c1) const {
  constexpr float kNear = 0.1f;
  w.extended_max = range_limited(w, 1.f) && !continuation_seen_through(w, 1.f);
  w.extended_min = range_limited(w, -1.f) && !continuation_seen_through(w, -1.f);
  // A wall whose ends were both measured is left to the grower (its no-depth pixels are dropouts
  // or dark parts within the range, which the occlusion shadow and the edges handle); barring it
  // with a margin would also bar floor seen past its sides and under it.
  if (!w.extended_max && !w.extended_min) {
    w.bar_min = w.bar_max = 0.f;
    return;
  }
  w.bar_max = w.extended_max ? extend_to_range(w, 1.f) : w.s_max;
  w.bar_min = w.extended_min ? extend_to_range(w, -1.f) : w.s_min;
  // Standing on the floor (its lowest points are at the lowest height collected): from the
  // ground.
  w.bar_h_min = w.h_min <= P_.min_height_m + 0.1f ? 0.f : std::max(0.f, w.h_min - P_.end_margin_m);
  w.bar_h_max = w.h_max + P_.end_margin_m;
  const Eigen::Vector2f a = w.origin + w.dir * w.bar_min, b = w.origin + w.dir * w.bar_max;
  const Eigen::Vector3f quad[4] = {camera_point(a, w.bar_h_min), camera_point(b, w.bar_h_min),
                                   camera_point(b, w.bar_h_max), camera_point(a, w.bar_h_max)};
  // Sutherland-Hodgman against z >= kNear: at most 5 vertices.
  Eigen::Vector3f clipped[8];
  int nc = 0;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3f& p = quad[i];
    const Eigen::Vector3f& q = quad[(i + 1) % 4];
    const bool pin = p.z() >= kNear, qin = q.z() >= kNear;
    if (pin) clipped[nc++] = p;
    if (pin != qin) clipped[nc++] = p + (q - p) * ((kNear - p.z()) / (q.z() - p.z()));
  }
  if (nc < 3) return;
  float pu[8], pv[8];
  constexpr float kLim = 1e5f;  // vertices just in front of the camera project very far out
  for (int i = 0; i < nc; ++i) {
    pu[i] = std::clamp(fx_ * clipped[i].x() / clipped[i].z() + cx_, -kLim, kLim);
    pv[i] = std::clamp(fy_ * clipped[i].y() / clipped[i].z() + cy_, -kLim, kLim);
  }
  if (seen_through(w, pu, pv, nc)) {
    w.extended_min = w.extended_max = false;
    w.bar_min = w.bar_max = 0.f;
    return;
  }
  fill_convex(pu, pv, nc, poly, r0, r1, c0, c1);
}

// Of the polygons' pixels (bounding box [r0, r1] x [c0, c1]), those without depth become the
// barrier; the polygon rows are cleared again. Returns the barrier's pixel count.
int keep_pixels_without_depth(const cv::Mat& depth, cv::Mat& poly, int r0, int r1, int c0, int c1,
                              cv::Mat& barrier) {
  int count = 0;
  for (int v = r0; v <= r1; ++v) {
    std::uint8_t* pr = poly.ptr<std::uint8_t>(v);
    const float* dr = depth.ptr<float>(v);
    std::uint8_t* br = barrier.ptr<std::uint8_t>(v);
    unsigned row_count = 0;
    int u = c0;
#if CV_SIMD128
    {
      // 16 pixels at a time; blocks outside every polygon (most of the box) are one test.
      using namespace cv;
      const v_float32x4 zero = v_setzero_f32(),
                        fmax = v_setall_f32(std::numeric_limits<float>::max());
      const v_uint8x16 none8 = v_setzero_u8();
      for (; u + 16 <= c1 + 1; u += 16) {
        const v_uint8x16 pv = v_load(pr + u);
        if (!v_check_any(pv > none8)) continue;  // the output row is zero there already
        v_uint32x4 ok[4];
        for (int k = 0; k < 4; ++k) {
          const v_float32x4 z = v_load(dr + u + 4 * k);
          ok[k] = v_reinterpret_as_u32((z > zero) & (z <= fmax));  // measured depth (NaN fails)
        }
        const v_uint8x16 measured = v_pack(v_pack(ok[0], ok[1]), v_pack(ok[2], ok[3]));
        const v_uint8x16 bar = (pv > none8) & ~measured;
        v_store(br + u, bar);
        row_count +=
            static_cast<unsigned>(__builtin_popcount(static_cast<unsigned>(v_signmask(bar))));
      }
    }
#endif
    // Scalar tail: no depth = not in (0, FLT_MAX], NaN included.
    for (; u <= c1; ++u) {
      const float z = dr[u];
      const unsigned none =
          static_cast<unsigned>(!(z > 0.f && z <= std::numeric_limits<float>::max()));
      const unsigned bar = static_cast<unsigned>(pr[u] != 0) & none;
      br[u] = static_cast<std::uint8_t>(0u - bar);
      row_count += bar;
    }
    if (c1 >= c0) std::memset(pr + c0, 0, static_cast<std::size_t>(c1 - c0 + 1));
    count += static_cast<int>(row_count);
  }
  return count;
}

}  // namespace

void VerticalPlaneBarrier::operator()(const Input& in, Workspace& ws, Result& out) const {
  check_input(in);
  const Params& P = params_;
  const int W = in.cloud.cols, H = in.cloud.rows;
  out.barrier.create(H, W, CV_8UC1);
  detail::zero(out.barrier);
  out.num_walls = 0;
  out.barrier_px = 0;
  out.vertical_cells = 0;
  out.depth_reach_m = 0.f;
  if (P.max_planes == 0) return;
  if (!ws.scratch_) ws.scratch_ = std::make_unique<Workspace::Scratch>();
  Workspace::Scratch& s = *ws.scratch_;
  // 1. Vertical cells of the floor-plan grid.
  collect_vertical_cells(P, in, s);
  out.vertical_cells = static_cast<int>(s.pts.size());
  if (out.vertical_cells < 3) return;
  // 2. Walls: lines through them.
  find_walls(P, s, out);
  if (out.num_walls == 0) return;
  // 3. How far the depth reaches.
  out.depth_reach_m = depth_reach(in.depth, s.depth_hist);
  // 4-5. Each wall's extents and image polygon; the polygons' pixels without depth are the barrier.
  // s.poly is kept all-zero between frames (the rows filled are cleared after use).
  const std::uint8_t* poly_data = s.poly.data;
  s.poly.create(H, W, CV_8UC1);
  if (s.poly.data != poly_data) detail::zero(s.poly);
  int row_min = H, row_max = -1, col_min = W, col_max = -1;  // bounding box of the polygons
  const WallView view(P, in, out.depth_reach_m);
  for (int k = 0; k < out.num_walls; ++k)
    view.place(out.walls[static_cast<std::size_t>(k)], s.poly, row_min, row_max, col_min, col_max);
  out.barrier_px =
      keep_pixels_without_depth(in.depth, s.poly, row_min, row_max, col_min, col_max, out.barrier);
}

}  // namespace trav
