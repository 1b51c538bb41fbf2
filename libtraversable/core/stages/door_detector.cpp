// DoorDetector (door_detector.hpp has the method). operator() runs these steps over the
// workspace's private Scratch (one function each below), for every wall of the frame:
//   bin_wall       -- the samples seen on or through the wall, binned along its axis;
//   find_openings  -- runs of "through" bins with a jamb of wall on each side (measure_opening
//                     checks one run's width, sill, lintel and state and makes the candidate);
//   find_closed    -- with a colour image: jamb and lintel lines on the wall (the cells filled
//                     by color_pass, once per frame before the walls) around a leaf on the plane;
// then, once per frame:
//   track_doors    -- match the candidates to the tracks within the gates, age the rest;
//   report_doors   -- the confirmed tracks, with median width and height, nearest first.
#include "traversable/door_detector.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include "problems.hpp"
#include "traversable/errors.hpp"

namespace trav {

const char* to_string(DoorState s) {
  switch (s) {
    case DoorState::Open:
      return "open";
    case DoorState::Closed:
      return "closed";
    case DoorState::Ajar:
      return "ajar";
    case DoorState::Unknown:
      return "unknown";
  }
  return "unknown";
}

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kDeg = 57.29577951308232f;
constexpr float kBinM = 0.04f;
constexpr float kFineM = 0.02f;   // colour cells along the wall's axis
constexpr float kCellHM = 0.05f;  // colour cells' height
constexpr int kHCells = 56;       // 0..2.8 m
constexpr int kMaxFine = 1000;    // 20 m of wall
constexpr int kMaxJambs = 64;

enum class BinKind { Empty, Wall, Through };

template <std::size_t N>
float median_of(const std::array<float, N>& a, int n) {
  // Insertion sort of at most kHistory values (std::sort on this short array trips GCC 12's
  // -Warray-bounds with a false positive).
  std::array<float, N> b = a;
  for (int i = 1; i < n; ++i)
    for (int j = i; j > 0 && b[static_cast<std::size_t>(j - 1)] > b[static_cast<std::size_t>(j)];
         --j)
      std::swap(b[static_cast<std::size_t>(j - 1)], b[static_cast<std::size_t>(j)]);
  return n % 2
             ? b[static_cast<std::size_t>(n / 2)]
             : 0.5f * (b[static_cast<std::size_t>(n / 2 - 1)] + b[static_cast<std::size_t>(n / 2)]);
}

}  // namespace

std::vector<std::string> DoorDetector::Params::validate() const {
  constexpr detail::Check check{"DoorDetector::Params::"};
  std::vector<std::string> pr;
  const Params& p = *this;
  check(pr, p.min_width_m > 0.f, "min_width_m", p.min_width_m, "> 0");
  check(pr, p.max_width_m > p.min_width_m && p.max_width_m <= 5.f, "max_width_m", p.max_width_m,
        "in (min_width_m, 5]");
  check(pr, p.min_height_m > 0.f, "min_height_m", p.min_height_m, "> 0");
  check(pr, p.max_height_m > p.min_height_m && p.max_height_m <= 5.f, "max_height_m",
        p.max_height_m, "in (min_height_m, 5]");
  check(pr, p.max_sill_m >= 0.f && p.max_sill_m < p.min_height_m, "max_sill_m", p.max_sill_m,
        "in [0, min_height_m)");
  check(pr, p.band_low_m >= 0.f, "band_low_m", p.band_low_m, ">= 0");
  check(pr, p.band_high_m > p.band_low_m && p.band_high_m < p.min_height_m, "band_high_m",
        p.band_high_m, "in (band_low_m, min_height_m)");
  check(pr, p.through_margin_m > 0.f && p.through_margin_m <= 1.f, "through_margin_m",
        p.through_margin_m, "in (0, 1]");
  check(pr, p.depth_noise_a_m >= 0.f, "depth_noise_a_m", p.depth_noise_a_m, ">= 0");
  check(pr, p.depth_noise_b_per_m >= 0.f, "depth_noise_b_per_m", p.depth_noise_b_per_m, ">= 0");
  check(pr, p.min_jamb_m > 0.f && p.min_jamb_m <= 2.f, "min_jamb_m", p.min_jamb_m, "in (0, 2]");
  check(pr, p.min_open_depth_m > 0.f, "min_open_depth_m", p.min_open_depth_m, "> 0");
  check(pr, p.leaf_fraction > 0.f && p.leaf_fraction <= 1.f, "leaf_fraction", p.leaf_fraction,
        "in (0, 1]");
  check(pr, p.confirm_frames >= 1 && p.confirm_frames <= 10, "confirm_frames", p.confirm_frames,
        "in [1, 10]");
  check(pr, p.hold_frames >= 0 && p.hold_frames <= 30, "hold_frames", p.hold_frames, "in [0, 30]");
  check(pr, p.track_gate_deg > 0.f, "track_gate_deg", p.track_gate_deg, "> 0");
  check(pr, p.track_gate_m > 0.f, "track_gate_m", p.track_gate_m, "> 0");
  check(pr, p.color_row_step >= 1 && p.color_row_step <= 8, "color_row_step", p.color_row_step,
        "in [1, 8]");
  check(pr, p.edge_threshold >= 1 && p.edge_threshold <= 255, "edge_threshold", p.edge_threshold,
        "in [1, 255]");
  check(pr, p.jamb_line_fraction > 0.f && p.jamb_line_fraction <= 1.f, "jamb_line_fraction",
        p.jamb_line_fraction, "in (0, 1]");
  check(pr, p.closed_max_offset_m > 0.f && p.closed_max_offset_m <= 0.5f, "closed_max_offset_m",
        p.closed_max_offset_m, "in (0, 0.5]");
  check(pr, p.min_color_luma >= 0.f && p.min_color_luma <= 255.f, "min_color_luma",
        p.min_color_luma, "in [0, 255]");
  check(pr, p.max_color_noise > 0.f && p.max_color_noise <= 255.f, "max_color_noise",
        p.max_color_noise, "in (0, 255]");
  return pr;
}

DoorDetector::DoorDetector(Params params) : params_(params) {
  throw_if_problems("DoorDetector", params_.validate());
}

struct DoorDetector::Workspace::Scratch {
  struct Bin {
    std::int32_t wall = 0, through = 0, leaf = 0, deep = 0, low_through = 0;
    float wall_min_a = 0, wall_max_a = 0, thru_min_a = 0, thru_max_a = 0;
    float lintel = 0;  // m, lowest wall above band_high_m (the lintel's underside), inf none
  };
  std::vector<Bin> bins;
  std::vector<Door> found;
  // Colour: per examined wall, kHCells x kMaxFine cells (height-major: a row of pixels walks along
  // the axis) and kMaxFine columns.
  struct Cell {
    std::uint16_t n = 0, ev = 0, eh = 0;  // wall pixels, with an edge across / along the vertical
  };
  struct Column {
    std::int32_t n = 0;          // wall pixels in the height band
    float behind = 0.f;          // m, sum of their offsets behind the wall plane
    std::array<float, 3> bgr{};  // sum of their colours
  };
  struct ColorWall {
    std::size_t plane = 0;
    float a0 = 0.f, nc = 0.f;  // axis origin; the camera's distance in front of the plane
    int nf = 0;                // fine bins used
  };
  std::vector<Cell> cells;
  std::vector<Column> columns;
  std::array<std::int8_t, 256> slot_of{};  // label -> colour wall slot, -1 none
  std::array<ColorWall, DoorDetector::kMaxColorWalls> cw{};
  int n_cw = 0;
  std::array<float, kMaxJambs> jamb_a{};
  std::array<int, kMaxJambs> jamb_i{};
};

DoorDetector::Workspace::Workspace() = default;
DoorDetector::Workspace::~Workspace() = default;
DoorDetector::Workspace::Workspace(Workspace&&) noexcept = default;
DoorDetector::Workspace& DoorDetector::Workspace::operator=(Workspace&&) noexcept = default;

namespace {

using Scratch = DoorDetector::Workspace::Scratch;
using Bin = Scratch::Bin;
constexpr int kMaxBins = DoorDetector::kMaxBins;
constexpr int kMaxDoors = DoorDetector::kMaxDoors;
constexpr int kHistory = DoorDetector::kHistory;

// One frame's inputs and the wall being examined.
struct Frame {
  const DoorDetector::Params& P;
  const DoorDetector::Input& in;
  Scratch& ws;
  Eigen::Vector3f cam;
  int s = 1, gw = 0, gh = 0;
  float cos15 = 0, cos80 = 0;
  float height(const Eigen::Vector3f& p) const {
    return in.ground ? in.ground->height_of(p) : p.z();
  }
};

// Bins the samples of the frame along wall w's axis (nb bins of kBinM from axis_min_m): a sample
// on the wall (or in front of it but not an occluder) counts as wall in the height band, a
// sample behind it by more than the margin (or on a leaf turned from it) as seen through, at the
// point where its ray crosses the wall plane. Returns false when the camera is not in front.
bool bin_wall(Frame& f, std::size_t w, int nb) {
  const DoorDetector::Params& P = f.P;
  const PlanarSurface& W = f.in.planes.planes[w];
  const float a0 = W.axis_min_m;
  for (int b = 0; b < nb; ++b) {
    Bin& B = f.ws.bins[static_cast<std::size_t>(b)];
    B = Bin{};
    B.wall_min_a = B.thru_min_a = kInf;
    B.wall_max_a = B.thru_max_a = -kInf;
    B.lintel = kInf;
  }
  const Eigen::Vector3f& cam = f.cam;
  const float nc = W.n.dot(cam) + W.d;  // camera's distance in front of the wall (> 0)
  if (!(nc > 0.f)) return false;
  for (int r = 0; r < f.gh; ++r) {
    const auto* row = f.in.cloud.ptr<cv::Vec3f>(r * f.s);
    const std::uint8_t* lab = f.in.planes.labels.ptr<std::uint8_t>(r);
    for (int c = 0; c < f.gw; ++c) {
      const cv::Vec3f& v = row[c * f.s];
      const Eigen::Vector3f p(v[0], v[1], v[2]);
      if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) continue;
      const Eigen::Vector3f ray = p - cam;
      const float den = W.n.dot(ray);
      if (!(den < -1e-6f)) continue;  // parallel to the wall or looking away from it
      const float t = -nc / den;      // the wall plane at camera + t ray
      const float behind = -(W.n.dot(p) + W.d);
      const float rng = ray.norm();
      const float sigma = P.depth_noise_a_m + P.depth_noise_b_per_m * rng * rng;
      const bool on_wall = lab[c] == static_cast<std::uint8_t>(w + 1);
      // A sample of a vertical plane turned 15..80 deg from the wall: a leaf on its hinge. Near
      // the hinge it is within the margin of the wall plane but still inside the opening.
      bool leafy = false;
      if (lab[c] && !on_wall) {
        const PlanarSurface& L = f.in.planes.planes[static_cast<std::size_t>(lab[c] - 1)];
        const float ca = std::abs(L.n.dot(W.n));
        leafy = L.orientation == PlaneOrientation::Vertical && ca < f.cos15 && ca > f.cos80;
      }
      const bool through =
          !on_wall && (behind > P.through_margin_m + 3.f * sigma || (leafy && behind > 0.f));
      if (!on_wall && !through && behind < -(P.through_margin_m + 3.f * sigma))
        continue;  // in front of the wall: an occluder, says nothing about the wall
      const Eigen::Vector3f q = through ? Eigen::Vector3f(cam + t * ray) : p;
      const float a = W.axis.dot(q);
      const int b = static_cast<int>((a - a0) / kBinM);
      if (b < 0 || b >= nb) continue;
      Bin& B = f.ws.bins[static_cast<std::size_t>(b)];
      const float h = f.height(q);
      if (!through) {
        if (h > P.band_high_m) B.lintel = std::min(B.lintel, h);
        if (h < P.band_low_m || h > P.band_high_m) continue;
        ++B.wall;
        B.wall_min_a = std::min(B.wall_min_a, a);
        B.wall_max_a = std::max(B.wall_max_a, a);
        continue;
      }
      if (h <= P.max_sill_m) ++B.low_through;
      if (h < P.band_low_m || h > P.band_high_m) continue;
      ++B.through;
      B.thru_min_a = std::min(B.thru_min_a, a);
      B.thru_max_a = std::max(B.thru_max_a, a);
      if (behind >= P.min_open_depth_m) ++B.deep;
      if (leafy) ++B.leaf;
    }
  }
  return true;
}

BinKind kind_of(const Bin& B) {
  if (B.through >= 2 && B.through >= 2 * B.wall) return BinKind::Through;
  if (B.wall >= 2 && B.wall > B.through) return BinKind::Wall;
  return BinKind::Empty;
}

// The through run [i0, i1] between jamb bins jl and jr of wall W: a door when its width, sill,
// lintel and state fit the Params (appended to ws.found), nothing otherwise.
void measure_opening(Frame& f, const PlanarSurface& W, int i0, int i1, int jl, int jr) {
  const DoorDetector::Params& P = f.P;
  Scratch& ws = f.ws;
  const Bin &L = ws.bins[static_cast<std::size_t>(jl)], &R = ws.bins[static_cast<std::size_t>(jr)];
  float tmin = kInf, tmax = -kInf;
  std::int32_t thru = 0, leaf = 0, deep = 0, low = 0;
  int with_lintel = 0, n_run = 0;
  std::array<float, kMaxBins> lint{};
  for (int k = i0; k <= i1; ++k) {
    const Bin& B = ws.bins[static_cast<std::size_t>(k)];
    tmin = std::min(tmin, B.thru_min_a);
    tmax = std::max(tmax, B.thru_max_a);
    thru += B.through;
    leaf += B.leaf;
    deep += B.deep;
    low += B.low_through;
    ++n_run;
    if (std::isfinite(B.lintel)) lint[static_cast<std::size_t>(with_lintel++)] = B.lintel;
  }
  // Jambs midway between the last wall sample and the first sample seen through.
  const float left = 0.5f * (L.wall_max_a + tmin), right = 0.5f * (R.wall_min_a + tmax);
  const float width = right - left;
  if (width < P.min_width_m || width > P.max_width_m) return;
  if (low < 2) return;                  // does not reach down to the floor: window, niche
  if (2 * with_lintel < n_run) return;  // no wall above: corridor corner, pillar, passage
  std::sort(lint.begin(), lint.begin() + with_lintel);
  const float top = lint[static_cast<std::size_t>(with_lintel / 2)];
  if (top < P.min_height_m || top > P.max_height_m) return;
  DoorState st;
  if (static_cast<float>(leaf) >= P.leaf_fraction * static_cast<float>(thru))
    st = DoorState::Ajar;
  else if (2 * deep >= thru)
    st = DoorState::Open;
  else
    return;  // a shallow recess: a niche or an open cupboard
  const float ac = 0.5f * (left + right);
  const Eigen::Vector3f centre = W.centroid + (ac - W.axis.dot(W.centroid)) * W.axis;
  Door d;
  d.bearing_deg = std::atan2(centre.x(), centre.y()) * kDeg;
  d.distance_m = std::hypot(centre.x(), centre.y());
  d.width_m = width;
  d.height_m = top;
  d.state = st;
  ws.found.push_back(d);
}

// Scans wall W's nb bins for runs of through bins (up to two empty bins inside) with a jamb on
// each side: a run of wall bins (up to one empty bin inside) at least min_jamb_m wide.
void find_openings(Frame& f, const PlanarSurface& W, int nb) {
  const Scratch& ws = f.ws;
  const auto kind = [&](int b) { return kind_of(ws.bins[static_cast<std::size_t>(b)]); };
  const int jamb_bins = std::max(1, static_cast<int>(std::ceil(f.P.min_jamb_m / kBinM)));
  // A run of wall bins of at least jamb_bins, starting at `from` and going in direction `dir`;
  // returns the bin next to the opening, or -1.
  const auto jamb = [&](int from, int dir) {
    int b = from, walls = 0, first = -1, gaps = 0;
    while (b >= 0 && b < nb && walls < jamb_bins) {
      const BinKind k = kind(b);
      if (k == BinKind::Wall) {
        if (first < 0) first = b;
        ++walls;
      } else if (k == BinKind::Through || ++gaps > 1) {
        return -1;
      }
      b += dir;
    }
    return walls >= jamb_bins ? first : -1;
  };
  for (int b = 0; b < nb;) {
    if (kind(b) != BinKind::Through) {
      ++b;
      continue;
    }
    int e = b, gaps = 0;
    for (int k = b + 1; k < nb; ++k) {
      const BinKind bk = kind(k);
      if (bk == BinKind::Through) {
        e = k;
        gaps = 0;
      } else if (bk == BinKind::Wall || ++gaps > 2) {
        break;
      }
    }
    const int i0 = b, i1 = e;
    b = e + 1;
    const int jl = jamb(i0 - 1, -1), jr = jamb(i1 + 1, +1);
    if (jl < 0 || jr < 0) continue;  // no wall on one side: a corner or a gap, not a doorway
    if (ws.found.size() >= static_cast<std::size_t>(kMaxDoors)) return;
    measure_opening(f, W, i0, i1, jl, jr);
  }
}

// The colour pass: every wall pixel of every color_row_step-th row, placed on its wall where its
// viewing ray crosses the plane, counted into that wall's cells with its colour edges. Hand-written
// rather than cv::ximgproc::FastLineDetector's segments: the model needs lines *on a known plane*
// (vertical in the wall, at heights above the ground), which this gets by projecting every pixel
// on the plane -- broken, low-contrast and slanted lines add up in the same cell -- while FLD's
// image segments would each still be mapped to the wall and re-joined, and FLD allocates its
// edge map and segment lists on every call (it is the peer in bench/door_detector_bench).
void color_pass(Frame& f) {
  const DoorDetector::Params& P = f.P;
  Scratch& ws = f.ws;
  const cv::Mat& C = *f.in.color;
  const cv::Mat& cloud = f.in.cloud;
  const int rows = cloud.rows, cols = cloud.cols, T = P.edge_threshold;
  const int k_lintel = std::max(0, static_cast<int>(P.min_height_m / kCellHM) - 1);
  for (int v = 2; v < rows - 2; v += P.color_row_step) {
    const int r = v / f.s;
    if (r >= f.gh) break;
    const auto* prow = cloud.ptr<cv::Vec3f>(v);
    const std::uint8_t* lab = f.in.planes.labels.ptr<std::uint8_t>(r);
    const cv::Vec3b* c0 = C.ptr<cv::Vec3b>(v);
    const cv::Vec3b* cm[5] = {C.ptr<cv::Vec3b>(v - 2), C.ptr<cv::Vec3b>(v - 1), c0,
                              C.ptr<cv::Vec3b>(v + 1), C.ptr<cv::Vec3b>(v + 2)};
    // Block by block of the label grid: the wall (or none) is looked up once per block, and where
    // the block's first pixel and the next block's are both on the wall, the pixels between are
    // placed by interpolating the two (over 4 px the plane's projective map is linear to well
    // under a millimetre); elsewhere pixel by pixel.
    for (int c = 0; c < f.gw; ++c) {
      const int sl = ws.slot_of[lab[c]];
      if (sl < 0) continue;
      const Scratch::ColorWall& cw = ws.cw[static_cast<std::size_t>(sl)];
      const PlanarSurface& W = f.in.planes.planes[cw.plane];
      const std::size_t base = static_cast<std::size_t>(sl) * kMaxFine;
      // Pixel u on the wall: its axis position (from a0), height and offset behind the plane.
      const auto place = [&](int u, float& a, float& h, float& behind) {
        const cv::Vec3f& pv = prow[u];
        const Eigen::Vector3f p(pv[0], pv[1], pv[2]);
        if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) return false;
        const Eigen::Vector3f ray = p - f.cam;
        const float den = W.n.dot(ray);
        if (!(den < -1e-6f)) return false;
        behind = -(W.n.dot(p) + W.d);
        const float sigma = P.depth_noise_a_m + P.depth_noise_b_per_m * ray.squaredNorm();
        if (std::abs(behind) > P.through_margin_m + 3.f * sigma) return false;
        const Eigen::Vector3f q = f.cam + (-cw.nc / den) * ray;
        a = W.axis.dot(q) - cw.a0;
        h = f.height(q);
        return true;
      };
      const int u0 = std::max(1, c * f.s), u1 = std::min(cols - 2, (c + 1) * f.s);
      float a0 = 0, h0 = 0, b0 = 0, a1 = 0, h1 = 0, b1 = 0;
      const bool lerp = u1 > u0 && place(u0, a0, h0, b0) && place(u1, a1, h1, b1);
      const float du = lerp ? 1.f / static_cast<float>(u1 - u0) : 0.f;
      for (int u = u0; u < std::min(cols - 1, (c + 1) * f.s); ++u) {
        float a, h, behind;
        if (lerp) {
          const float t = static_cast<float>(u - u0) * du;
          a = a0 + t * (a1 - a0);
          h = h0 + t * (h1 - h0);
          behind = b0 + t * (b1 - b0);
        } else if (!place(u, a, h, behind)) {
          continue;
        }
        const int i = static_cast<int>(a * (1.f / kFineM));
        const int k = static_cast<int>(h * (1.f / kCellHM));
        if (a < 0.f || i >= cw.nf || h < 0.f || k >= kHCells) continue;
        Scratch::Cell& cell = ws.cells[base * kHCells + static_cast<std::size_t>(k) * kMaxFine +
                                       static_cast<std::size_t>(i)];
        ++cell.n;
        int gx = 0, gy = 0;
        for (int ch = 0; ch < 3; ++ch) gx = std::max(gx, std::abs(c0[u + 1][ch] - c0[u - 1][ch]));
        if (k >= k_lintel)  // lines along the wall's horizontal only count at lintel heights
          for (int ch = 0; ch < 3; ++ch)
            for (int j = 0; j < 4; ++j)
              gy = std::max(gy, std::abs(cm[j + 1][u][ch] - cm[j][u][ch]));
        cell.ev = static_cast<std::uint16_t>(cell.ev + (gx > T));
        cell.eh = static_cast<std::uint16_t>(cell.eh + (gy > T));
        if (h >= P.band_low_m && h <= P.band_high_m) {
          Scratch::Column& col = ws.columns[base + static_cast<std::size_t>(i)];
          ++col.n;
          col.behind += behind;
          for (int ch = 0; ch < 3; ++ch) col.bgr[static_cast<std::size_t>(ch)] += c0[u][ch];
        }
      }
    }
  }
}

// Closed doors on colour wall slot `sl` (the depth bins of the same wall are in ws.bins): pairs of
// neighbouring jamb lines around a leaf on the wall plane, under a lintel line, with wall above and
// beside (door_detector.hpp has the model).
void find_closed(Frame& f, int sl) {
  const DoorDetector::Params& P = f.P;
  Scratch& ws = f.ws;
  const Scratch::ColorWall& cw = ws.cw[static_cast<std::size_t>(sl)];
  const PlanarSurface& W = f.in.planes.planes[cw.plane];
  const int nf = cw.nf;
  const std::size_t base = static_cast<std::size_t>(sl) * kMaxFine;
  const auto cell = [&](int i, int k) -> const Scratch::Cell& {
    return ws.cells[base * kHCells + static_cast<std::size_t>(k) * kMaxFine +
                    static_cast<std::size_t>(i)];
  };
  constexpr int kb0 = 2, kb1 = 37, kbot = 9;  // jamb band 0.1..1.85 m, its bottom to 0.45 m
  // Jamb lines: bins whose 3-bin column has an edge in most seen cells of the band.
  int nj = 0, run_best = -1;
  float run_v = 0.f;
  const auto close_run = [&] {
    if (run_best >= 0 && nj < kMaxJambs) {
      ws.jamb_i[static_cast<std::size_t>(nj)] = run_best;
      ws.jamb_a[static_cast<std::size_t>(nj)] = (static_cast<float>(run_best) + 0.5f) * kFineM;
      ++nj;
    }
    run_best = -1;
    run_v = 0.f;
  };
  int last_ok = -100;
  for (int i = 1; i + 1 < nf; ++i) {
    int seen = 0, edge = 0, bseen = 0, bedge = 0;
    for (int k = kb0; k < kb1; ++k) {
      int n = 0, e = 0;
      for (int d = -1; d <= 1; ++d) {
        n += cell(i + d, k).n;
        e += cell(i + d, k).ev;
      }
      seen += n > 0;
      edge += e > 0;
      if (k < kbot) {
        bseen += n > 0;
        bedge += e > 0;
      }
    }
    const float v = seen > 0 ? static_cast<float>(edge) / static_cast<float>(seen) : 0.f;
    const bool ok = 10 * seen >= 6 * (kb1 - kb0) && v >= P.jamb_line_fraction && bseen >= 3 &&
                    2 * bedge >= bseen;
    if (!ok) continue;
    if (i - last_ok > 3) close_run();  // a new line (the side gap's two edges are one line)
    last_ok = i;
    if (v > run_v) {
      run_v = v;
      run_best = i;
    }
  }
  close_run();
  const int kl0 = std::max(0, static_cast<int>(P.min_height_m / kCellHM) - 1);
  const int kl1 = std::min(kHCells - 3, static_cast<int>(P.max_height_m / kCellHM));
  for (int j = 0; j + 1 < nj; ++j) {
    const int il = ws.jamb_i[static_cast<std::size_t>(j)];
    const int ir = ws.jamb_i[static_cast<std::size_t>(j + 1)];
    const float width =
        ws.jamb_a[static_cast<std::size_t>(j + 1)] - ws.jamb_a[static_cast<std::size_t>(j)];
    if (width < P.min_width_m || width > P.max_width_m) continue;
    const int i0 = il + 3, i1 = ir - 3, ni = i1 - i0 + 1;
    if (ni < 3) continue;
    // The leaf: seen over most of the band, on the plane (mean offset), no depth through it.
    int seen = 0;
    std::int64_t npx = 0;
    double off = 0.0;
    for (int i = i0; i <= i1; ++i) {
      for (int k = kb0; k < kb1; ++k) seen += cell(i, k).n > 0;
      npx += ws.columns[base + static_cast<std::size_t>(i)].n;
      off += static_cast<double>(ws.columns[base + static_cast<std::size_t>(i)].behind);
    }
    if (10 * seen < 7 * ni * (kb1 - kb0) || npx == 0) continue;
    if (std::abs(off / static_cast<double>(npx)) > static_cast<double>(P.closed_max_offset_m))
      continue;  // a niche, or something standing in front
    std::int32_t thru = 0, wall = 0;
    const int b0 = std::max(0, static_cast<int>(static_cast<float>(il) * kFineM / kBinM));
    const int b1 =
        std::min(kMaxBins - 1, static_cast<int>(static_cast<float>(ir) * kFineM / kBinM));
    for (int b = b0; b <= b1; ++b) {
      thru += ws.bins[static_cast<std::size_t>(b)].through;
      wall += ws.bins[static_cast<std::size_t>(b)].wall;
    }
    if (4 * thru > thru + wall) continue;  // depth sees through: an opening, not a leaf
    // The lintel line: the lowest run of heights with an edge across half of the leaf, in two
    // cells (a line on a cell boundary spreads over both); its height the edges' centroid.
    int kt0 = -1, kt1 = -1;
    for (int k = kl0; k <= kl1; ++k) {
      int s = 0, e = 0;
      for (int i = i0; i <= i1; ++i) {
        s += cell(i, k).n > 0 || cell(i, k + 1).n > 0;
        e += cell(i, k).eh > 0 || cell(i, k + 1).eh > 0;
      }
      const bool line = 2 * s >= ni && 2 * e >= ni;
      if (line && kt0 < 0) kt0 = k;
      if (line) kt1 = k;
      if (!line && kt0 >= 0) break;
    }
    if (kt0 < 0) continue;
    ++kt1;  // the run's cells are kt0..kt1
    float wsum = 0.f, hsum = 0.f;
    for (int k = kt0; k <= kt1; ++k) {
      int e = 0;
      for (int i = i0; i <= i1; ++i) e += cell(i, k).eh > 0;
      wsum += static_cast<float>(e);
      hsum += static_cast<float>(e) * (static_cast<float>(k) + 0.5f) * kCellHM;
    }
    const float top = wsum > 0.f ? hsum / wsum : static_cast<float>(kt0) * kCellHM;
    if (top < P.min_height_m - kCellHM || top > P.max_height_m) continue;
    // Wall above the lintel (a wardrobe up to the ceiling has none) and beside both jambs (a
    // corridor corner, a cabinet's front edge have none).
    int above = 0;
    for (int i = i0; i <= i1; ++i)
      above += (kt1 + 2 < kHCells && cell(i, kt1 + 2).n > 0) ||
               (kt1 + 3 < kHCells && cell(i, kt1 + 3).n > 0);
    if (2 * above < ni) continue;
    const auto beside = [&](int from, int to) {
      int s = 0, n = 0;
      for (int i = std::max(0, from); i <= std::min(nf - 1, to); ++i)
        for (int k = kb0; k < kb1; ++k) {
          ++n;
          s += cell(i, k).n > 0;
        }
      return n > 0 && 2 * s >= (to - from + 1) * (kb1 - kb0);
    };
    const int jb = std::max(2, static_cast<int>(std::ceil(P.min_jamb_m / kFineM)));
    if (!beside(il - 2 - jb, il - 3) || !beside(ir + 3, ir + 2 + jb)) continue;
    // ... and the same wall on both sides: beyond the middle line of two leaves (a lift's doors,
    // a wardrobe's) is the other leaf.
    const auto mean_colour = [&](int from, int to) {
      std::array<float, 3> m{};
      std::int32_t n = 0;
      for (int i = std::max(0, from); i <= std::min(nf - 1, to); ++i) {
        const Scratch::Column& c = ws.columns[base + static_cast<std::size_t>(i)];
        n += c.n;
        for (std::size_t ch = 0; ch < 3; ++ch) m[ch] += c.bgr[ch];
      }
      for (float& x : m) x /= static_cast<float>(std::max(1, n));
      return m;
    };
    const std::array<float, 3> cl = mean_colour(il - 2 - jb, il - 3),
                               cr = mean_colour(ir + 3, ir + 2 + jb);
    float dc = 0.f;
    for (std::size_t ch = 0; ch < 3; ++ch) dc = std::max(dc, std::abs(cl[ch] - cr[ch]));
    if (dc > P.max_wall_colour_step) continue;
    // Each jamb is an edge between wall and leaf: the colour steps across it (it does not across
    // the middle line of two like leaves).
    const auto step_across = [&](int line) {
      const std::array<float, 3> a = mean_colour(line - 6, line - 2),
                                 b = mean_colour(line + 2, line + 6);
      float m = 0.f;
      for (std::size_t ch = 0; ch < 3; ++ch) m = std::max(m, std::abs(a[ch] - b[ch]));
      return m;
    };
    if (step_across(il) < P.min_leaf_colour_step || step_across(ir) < P.min_leaf_colour_step)
      continue;
    if (ws.found.size() >= static_cast<std::size_t>(kMaxDoors)) return;
    const float ac = cw.a0 + 0.5f * (ws.jamb_a[static_cast<std::size_t>(j)] +
                                     ws.jamb_a[static_cast<std::size_t>(j + 1)]);
    const Eigen::Vector3f centre = W.centroid + (ac - W.axis.dot(W.centroid)) * W.axis;
    Door d;
    d.distance_m = std::hypot(centre.x(), centre.y());
    if (d.distance_m > P.closed_max_range_m) continue;
    d.bearing_deg = std::atan2(centre.x(), centre.y()) * kDeg;
    d.width_m = width;
    d.height_m = top;
    d.state = DoorState::Closed;
    ws.found.push_back(d);
  }
}

// Tracking: match each detection to the nearest track within the gates; a track not matched
// ages, and goes after hold_frames misses (or at once when it was never confirmed).
void track_doors(const DoorDetector::Params& P, const std::vector<Door>& found,
                 DoorDetector::State& state) {
  using Track = DoorDetector::Track;
  for (Track& t : state.tracks) t.matched = false;
  for (const Door& d : found) {
    Track* best = nullptr;
    float best_cost = kInf;
    for (Track& t : state.tracks) {
      if (t.matched) continue;
      const float db = std::abs(t.last.bearing_deg - d.bearing_deg);
      const float dd = std::abs(t.last.distance_m - d.distance_m);
      if (db > P.track_gate_deg || dd > P.track_gate_m) continue;
      const float cost = db / P.track_gate_deg + dd / P.track_gate_m;
      if (cost < best_cost) {
        best_cost = cost;
        best = &t;
      }
    }
    if (!best) {
      if (state.tracks.size() >= static_cast<std::size_t>(kMaxDoors)) continue;
      state.tracks.emplace_back();
      best = &state.tracks.back();
      // Wraps only after 2^31 tracks (years at 30 fps); ids stay >= 1.
      best->id = state.next_id;
      state.next_id = state.next_id == std::numeric_limits<int>::max() ? 1 : state.next_id + 1;
    }
    Track& t = *best;
    t.matched = true;
    t.last = d;
    t.widths[static_cast<std::size_t>(t.n_hist % kHistory)] = d.width_m;
    t.heights[static_cast<std::size_t>(t.n_hist % kHistory)] = d.height_m;
    ++t.n_hist;
    ++t.hits;
    t.misses = 0;
  }
  for (Track& t : state.tracks)
    if (!t.matched) {
      ++t.misses;
      if (t.hits < P.confirm_frames) t.hits = 0;  // confirmation needs consecutive frames
    }
  state.tracks.erase(
      std::remove_if(
          state.tracks.begin(), state.tracks.end(),
          [&](const Track& t) { return t.misses > P.hold_frames || (t.hits == 0 && !t.matched); }),
      state.tracks.end());
}

// The confirmed tracks, with the median of their last widths and heights, nearest first.
void report_doors(const DoorDetector::Params& P, const DoorDetector::State& state,
                  std::vector<Door>& doors) {
  doors.clear();
  for (const DoorDetector::Track& t : state.tracks) {
    if (t.hits < P.confirm_frames) continue;
    Door d = t.last;
    d.id = t.id;
    const int n = std::min(t.n_hist, kHistory);
    d.width_m = median_of(t.widths, n);
    d.height_m = median_of(t.heights, n);
    doors.push_back(d);
  }
  std::sort(doors.begin(), doors.end(),
            [](const Door& a, const Door& b) { return a.distance_m < b.distance_m; });
}

// Light on the colour walls: the mean luma (BT.601) of the pixels at their labelled grid samples
// and the noise of one channel (green), sigma from the median |G(u+1) - G(u)| of those pixels (a
// difference of two independent Gaussian samples has median |d| = 0.6745 sqrt(2) sigma = 0.954
// sigma; the walls' own texture is far below the noise at which this matters). Interpolated
// within the integer histogram bin, so sigma ~1 is not rounded to 0 or 2. No allocation.
void color_light(const Frame& f, float& luma, float& noise) {
  const cv::Mat& img = *f.in.color;
  std::array<int, 256> hist{};
  double sum = 0.0;
  int n = 0;
  for (int gv = 0; gv < f.gh; ++gv) {
    const std::uint8_t* lab = f.in.planes.labels.ptr<std::uint8_t>(gv);
    const int v = gv * f.s;
    if (v >= img.rows) break;
    const cv::Vec3b* row = img.ptr<cv::Vec3b>(v);
    for (int gu = 0; gu < f.gw; ++gu) {
      if (f.ws.slot_of[lab[gu]] < 0) continue;
      const int u = gu * f.s;
      if (u + 1 >= img.cols) break;
      const cv::Vec3b& c = row[u];
      sum += (29 * c[0] + 150 * c[1] + 77 * c[2]) / 256.0;
      ++hist[static_cast<std::size_t>(std::abs(int(row[u + 1][1]) - int(c[1])))];
      ++n;
    }
  }
  luma = n > 0 ? static_cast<float>(sum / n) : 0.f;
  noise = 0.f;
  if (n == 0) return;
  const float half = 0.5f * static_cast<float>(n);
  int cum = 0;
  for (int k = 0; k < 256; ++k) {
    const int c = hist[static_cast<std::size_t>(k)];
    if (static_cast<float>(cum + c) >= half && c > 0) {
      const float lo = k == 0 ? 0.f : k - 0.5f, width = k == 0 ? 0.5f : 1.f;
      noise = (lo + width * (half - static_cast<float>(cum)) / static_cast<float>(c)) / 0.954f;
      return;
    }
    cum += c;
  }
}

}  // namespace

void DoorDetector::operator()(const Input& in, Workspace& wsp, State& state, Result& out) const {
  const Params& P = params_;
  const int s = in.sample_step;
  if (in.cloud.empty() || in.cloud.type() != CV_32FC3)
    throw InputError("DoorDetector: cloud must be a non-empty CV_32FC3 world cloud");
  if (s < 1 || in.planes.labels.type() != CV_8UC1 ||
      in.planes.labels.cols != (in.cloud.cols + s - 1) / s ||
      in.planes.labels.rows != (in.cloud.rows + s - 1) / s)
    throw InputError("DoorDetector: the plane labels (" + std::to_string(in.planes.labels.cols) +
                     "x" + std::to_string(in.planes.labels.rows) +
                     ") are not the sample grid of the cloud at sample_step " + std::to_string(s));
  const bool colour = in.color != nullptr && !in.color->empty();
  if (colour && (in.color->type() != CV_8UC3 || in.color->size() != in.cloud.size()))
    throw InputError("DoorDetector: the colour image (" + std::to_string(in.color->cols) + "x" +
                     std::to_string(in.color->rows) + ", type " + std::to_string(in.color->type()) +
                     ") must be CV_8UC3 and registered to the cloud (" +
                     std::to_string(in.cloud.cols) + "x" + std::to_string(in.cloud.rows) + ")");
  if (!wsp.scratch_) wsp.scratch_ = std::make_unique<Workspace::Scratch>();
  Scratch& ws = *wsp.scratch_;
  if (ws.bins.size() < static_cast<std::size_t>(kMaxBins))
    ws.bins.resize(static_cast<std::size_t>(kMaxBins));
  if (ws.found.capacity() < static_cast<std::size_t>(kMaxDoors)) ws.found.reserve(kMaxDoors);
  if (out.doors.capacity() < static_cast<std::size_t>(kMaxDoors)) out.doors.reserve(kMaxDoors);
  if (out.candidates.capacity() < static_cast<std::size_t>(kMaxDoors))
    out.candidates.reserve(kMaxDoors);
  if (state.tracks.capacity() < static_cast<std::size_t>(kMaxDoors))
    state.tracks.reserve(kMaxDoors);
  if (colour && ws.cells.empty()) {
    ws.cells.resize(static_cast<std::size_t>(kMaxColorWalls) * kMaxFine * kHCells);
    ws.columns.resize(static_cast<std::size_t>(kMaxColorWalls) * kMaxFine);
  }
  ws.found.clear();
  out.status = in.planes.status;
  out.color_used = out.low_light = false;
  out.wall_luma = out.color_noise = 0.f;

  Frame f{P, in, ws, Eigen::Vector3f(0.f, 0.f, in.camera_height_m)};
  f.s = s;
  f.cos15 = std::cos(15.f / kDeg);
  f.cos80 = std::cos(80.f / kDeg);
  f.gw = in.planes.labels.cols;
  f.gh = in.planes.labels.rows;
  // The walls examined in colour (largest first), their cells cleared, and the colour pass.
  ws.slot_of.fill(-1);
  ws.n_cw = 0;
  if (colour && out.status == Status::Ok) {
    for (std::size_t w = 0; w < in.planes.planes.size() && w < 255 && ws.n_cw < kMaxColorWalls;
         ++w) {
      const PlanarSurface& W = in.planes.planes[w];
      const float nc = W.n.dot(f.cam) + W.d;
      if (W.role != PlaneRole::Wall || !(nc > 0.f)) continue;
      Scratch::ColorWall& cw = ws.cw[static_cast<std::size_t>(ws.n_cw)];
      cw.plane = w;
      cw.a0 = W.axis_min_m;
      cw.nc = nc;
      cw.nf = std::min(kMaxFine, static_cast<int>((W.axis_max_m - W.axis_min_m) / kFineM) + 1);
      const std::size_t base = static_cast<std::size_t>(ws.n_cw) * kMaxFine;
      for (int k = 0; k < kHCells; ++k)
        std::fill_n(ws.cells.begin() + static_cast<std::ptrdiff_t>(
                                           base * kHCells + static_cast<std::size_t>(k) * kMaxFine),
                    static_cast<std::size_t>(cw.nf), Scratch::Cell{});
      std::fill_n(ws.columns.begin() + static_cast<std::ptrdiff_t>(base),
                  static_cast<std::size_t>(cw.nf), Scratch::Column{});
      ws.slot_of[w + 1] = static_cast<std::int8_t>(ws.n_cw++);
    }
    if (ws.n_cw > 0) {
      color_light(f, out.wall_luma, out.color_noise);
      out.low_light = out.wall_luma < P.min_color_luma || out.color_noise > P.max_color_noise;
      if (out.low_light) {  // depth-only: no wall is examined in colour
        ws.slot_of.fill(-1);
        ws.n_cw = 0;
      } else {
        color_pass(f);
        out.color_used = true;
      }
    }
  }
  for (std::size_t w = 0; out.status == Status::Ok && w < in.planes.planes.size(); ++w) {
    const PlanarSurface& W = in.planes.planes[w];
    if (W.role != PlaneRole::Wall) continue;
    const int nb = std::min(kMaxBins, static_cast<int>((W.axis_max_m - W.axis_min_m) / kBinM) + 1);
    if (nb < 3) continue;
    if (!bin_wall(f, w, nb)) continue;
    find_openings(f, W, nb);
    if (w + 1 < ws.slot_of.size() && ws.slot_of[w + 1] >= 0) find_closed(f, ws.slot_of[w + 1]);
  }
  out.candidates.clear();
  for (const Door& d : ws.found) out.candidates.push_back(d);
  track_doors(P, ws.found, state);
  report_doors(P, state, out.doors);
}

}  // namespace trav
