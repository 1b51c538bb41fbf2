// PlaneSegmenter (plane_segmenter.hpp has the method). operator() runs these steps, in order,
// over the workspace's private Scratch (one function each below):
//   sample_blocks     -- a world point per step x step block (mean, or the first at a jump);
//   estimate_normals  -- Sobel cross product over each sample's 3x3 neighbourhood;
//   grow_regions      -- region growing from smooth seeds (grow_region grows one);
//   merge_coplanar    -- union-find over the large regions that lie in one plane;
//   make_surfaces     -- the merged roots, largest first: plane, orientation, in-plane axis;
//   label_grid        -- the label grid, then samples absorbed by a neighbour's surface;
//   measure_extents   -- extents, heights, residuals and the role of each surface.
#include "traversable/plane_segmenter.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <string>

#include "mat_util.hpp"
#include "problems.hpp"
#include "traversable/depth_disparity_fusion.hpp"
#include "traversable/errors.hpp"

namespace trav {

const char* to_string(PlaneOrientation o) {
  switch (o) {
    case PlaneOrientation::Vertical:
      return "vertical";
    case PlaneOrientation::Horizontal:
      return "horizontal";
    case PlaneOrientation::Other:
      return "other";
  }
  return "other";
}

const char* to_string(PlaneRole r) {
  switch (r) {
    case PlaneRole::Floor:
      return "floor";
    case PlaneRole::StepUp:
      return "step_up";
    case PlaneRole::StepDown:
      return "step_down";
    case PlaneRole::TableTop:
      return "table_top";
    case PlaneRole::HighShelf:
      return "high_shelf";
    case PlaneRole::Wall:
      return "wall";
    case PlaneRole::Front:
      return "front";
    case PlaneRole::Slope:
      return "slope";
  }
  return "slope";
}

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kDeg = 57.29577951308232f;
constexpr float kRad = 1.f / kDeg;
constexpr int kMaxPlanes = PlaneSegmenter::kMaxPlanes;

bool finite(const Eigen::Vector3f& p) { return std::isfinite(p.x()); }

}  // namespace

struct PlaneSegmenter::Workspace::Scratch {
  struct Region {
    // Moments of the region's points, relative to `origin` (numerically safe in float).
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();
    Eigen::Vector3d s1 = Eigen::Vector3d::Zero();
    Eigen::Matrix3d s2 = Eigen::Matrix3d::Zero();
    int count = 0;
    int refit_at = 0;
    Eigen::Vector3f n = Eigen::Vector3f::UnitZ();
    Eigen::Vector3f c = Eigen::Vector3f::Zero();
    int parent = 0;  // union-find when merging
    int out = -1;    // index in Result::planes, -1 none
  };
  std::vector<Eigen::Vector3f> pts;      // per sample: world point (NaN none)
  std::vector<Eigen::Vector3f> normals;  // per sample: unit normal (NaN none)
  std::vector<float> range;              // per sample: distance from the camera
  std::vector<std::int32_t> region;      // per sample: region, -1 none
  std::vector<std::int32_t> queue;
  std::vector<Region> regions;
  std::vector<std::int32_t> big;  // regions with >= min_samples
};

PlaneSegmenter::Workspace::Workspace() = default;
PlaneSegmenter::Workspace::~Workspace() = default;
PlaneSegmenter::Workspace::Workspace(Workspace&&) noexcept = default;
PlaneSegmenter::Workspace& PlaneSegmenter::Workspace::operator=(Workspace&&) noexcept = default;

namespace {

using Scratch = PlaneSegmenter::Workspace::Scratch;
using Region = Scratch::Region;

// Least-squares plane of a region's moments (relative to the camera centre): the normal is the
// eigenvector of the smallest eigenvalue of the scatter matrix, turned towards the camera (the
// origin of the moments). Returns the mean squared residual.
double fit(Region& r) {
  const double inv = 1.0 / r.count;
  const Eigen::Vector3d m = r.s1 * inv;
  const Eigen::Matrix3d cov = r.s2 * inv - m * m.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  Eigen::Vector3d n = es.eigenvectors().col(0);
  if (n.dot(-m) < 0) n = -n;
  r.n = n.cast<float>();
  r.c = (m + r.origin).cast<float>();
  return std::max(0.0, es.eigenvalues()(0));
}

int find(std::vector<Region>& rs, int i) {
  while (rs[static_cast<std::size_t>(i)].parent != i) {
    auto& r = rs[static_cast<std::size_t>(i)];
    r.parent = rs[static_cast<std::size_t>(r.parent)].parent;
    i = r.parent;
  }
  return i;
}

// Per-surface extent accumulators (stack, kMaxPlanes of them).
struct Extent {
  float h_min = kInf, h_max = -kInf, a_min = kInf, a_max = -kInf, b_min = kInf, b_max = -kInf;
  float dist = kInf, from = kInf, to = -kInf;
  double h_sum = 0;
};

// One frame's geometry and the state the steps hand on to each other.
struct Frame {
  const PlaneSegmenter::Params& P;
  const PlaneSegmenter::Input& in;
  Scratch& ws;
  PlaneSegmenter::Result& out;
  int s = 1, gw = 0, gh = 0;
  std::size_t n = 0;
  Eigen::Vector3f cam = Eigen::Vector3f::Zero();
  std::array<int, 4> offs{};  // left, right, up, down on the grid
  // make_surfaces -> label_grid / measure_extents.
  std::array<std::int32_t, kMaxPlanes> order{};
  int n_out = 0;
  std::array<Eigen::Vector3f, kMaxPlanes> across{};

  // Whether grid sample (r, c)'s neighbour k (offs order) lies outside the grid.
  bool off_grid(int k, int r, int c) const {
    return (k == 0 && c == 0) || (k == 1 && c == gw - 1) || (k == 2 && r == 0) ||
           (k == 3 && r == gh - 1);
  }
};

// 1. Samples: the mean of each step x step block's measured points (i.i.d. depth noise shrinks
// by the square root of the count, which the normals need at range), or its first pixel's point
// alone where the block spans a depth jump (a mean there would be a flying point). Returns the
// number of samples with a point in range.
int sample_blocks(Frame& f) {
  const PlaneSegmenter::Params& P = f.P;
  const cv::Mat& cloud = f.in.cloud;
  const cv::Mat* source = f.in.source;
  const Eigen::Vector3f nan3(kNaN, kNaN, kNaN);
  const int s = f.s;
  int valid = 0;
  for (int r = 0; r < f.gh; ++r) {
    const int v0 = r * s, v1 = std::min(cloud.rows, v0 + s);
    for (int c = 0; c < f.gw; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * f.gw + c;
      const int u0 = c * s, u1 = std::min(cloud.cols, u0 + s);
      Eigen::Vector3f sum = Eigen::Vector3f::Zero(), first = nan3;
      float spread = 0.f;
      int cnt = 0;
      for (int v = v0; v < v1; ++v) {
        const auto* row = cloud.ptr<cv::Vec3f>(v);
        const std::uint8_t* src = source ? source->ptr<std::uint8_t>(v) : nullptr;
        for (int u = u0; u < u1; ++u) {
          if (src && src[u] != static_cast<std::uint8_t>(DepthSource::Sensor) &&
              src[u] != static_cast<std::uint8_t>(DepthSource::Stereo))
            continue;
          const Eigen::Vector3f p(row[u][0], row[u][1], row[u][2]);
          if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) continue;
          if (cnt == 0) first = p;
          spread = std::max(spread, (p - first).squaredNorm());
          sum += p;
          ++cnt;
        }
      }
      f.ws.pts[i] = nan3;
      f.ws.range[i] = kNaN;
      if (cnt == 0) continue;
      const float r0 = (first - f.cam).norm();
      const float jump = P.max_jump_rel * r0;
      const Eigen::Vector3f p = spread <= jump * jump ? Eigen::Vector3f(sum / cnt) : first;
      const float rng = (p - f.cam).norm();
      if (!(rng <= P.max_range_m)) continue;
      f.ws.pts[i] = p;
      f.ws.range[i] = rng;
      ++valid;
    }
  }
  return valid;
}

// 2. Normals: the cross product of the 3x3 neighbourhood's horizontal and vertical Sobel
// differences (six samples each side rather than two), none across a depth jump.
void estimate_normals(Frame& f) {
  Scratch& ws = f.ws;
  const int gw = f.gw, gh = f.gh;
  const std::size_t gws = static_cast<std::size_t>(gw);
  const Eigen::Vector3f nan3(kNaN, kNaN, kNaN);
  for (int r = 0; r < gh; ++r) {
    for (int c = 0; c < gw; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * gw + c;
      ws.normals[i] = nan3;
      if (r == 0 || c == 0 || r == gh - 1 || c == gw - 1 || !finite(ws.pts[i])) continue;
      const Eigen::Vector3f& p = ws.pts[i];
      const float jump = f.P.max_jump_rel * ws.range[i];
      const float j2 = 4.f * jump * jump;  // the corners are two samples away (diagonal)
      bool ok = true;
      for (int dr = -1; dr <= 1 && ok; ++dr)
        for (int dc = -1; dc <= 1 && ok; ++dc) {
          const Eigen::Vector3f& q = ws.pts[i + static_cast<std::size_t>(dr * gw + dc)];
          ok = finite(q) && (q - p).squaredNorm() <= ((dr && dc) ? j2 : 0.25f * j2);
        }
      if (!ok) continue;
      const Eigen::Vector3f gx = (ws.pts[i + 1 - gws] + 2.f * ws.pts[i + 1] + ws.pts[i + 1 + gws]) -
                                 (ws.pts[i - 1 - gws] + 2.f * ws.pts[i - 1] + ws.pts[i - 1 + gws]);
      const Eigen::Vector3f gy =
          (ws.pts[i + gws - 1] + 2.f * ws.pts[i + gws] + ws.pts[i + gws + 1]) -
          (ws.pts[i - gws - 1] + 2.f * ws.pts[i - gws] + ws.pts[i - gws + 1]);
      Eigen::Vector3f nn = gx.cross(gy);
      const float len = nn.norm();
      if (!(len > 0.f)) continue;
      nn /= len;
      if (nn.dot(f.cam - p) < 0.f) nn = -nn;
      ws.normals[i] = nn;
    }
  }
}

// Grows region `id` from `seed` breadth-first: a 4-neighbour joins when its normal is within
// grow_angle_deg of the region's plane and its point within the depth-dependent tolerance of it;
// the plane is refitted each time the region doubles, and once at the end.
void grow_region(Frame& f, std::size_t seed, int id, float cos_grow) {
  const PlaneSegmenter::Params& P = f.P;
  Scratch& ws = f.ws;
  const int gw = f.gw;
  Region& reg = ws.regions.back();
  reg.origin = f.cam.cast<double>();
  reg.n = ws.normals[seed];
  reg.c = ws.pts[seed];
  reg.refit_at = 8;
  reg.parent = id;
  ws.queue.clear();
  ws.queue.push_back(static_cast<std::int32_t>(seed));
  ws.region[seed] = id;
  for (std::size_t qi = 0; qi < ws.queue.size(); ++qi) {
    const int i = ws.queue[qi];
    const Eigen::Vector3d d = (ws.pts[static_cast<std::size_t>(i)] - f.cam).cast<double>();
    reg.s1 += d;
    reg.s2 += d * d.transpose();
    ++reg.count;
    if (reg.count >= reg.refit_at) {
      fit(reg);
      reg.refit_at *= 2;
    }
    const int ri = i / gw, ci = i - ri * gw;
    for (int k = 0; k < 4; ++k) {
      if (f.off_grid(k, ri, ci)) continue;
      const std::size_t j = static_cast<std::size_t>(i + f.offs[k]);
      if (ws.region[j] >= 0 || !finite(ws.normals[j])) continue;
      if (ws.normals[j].dot(reg.n) <= cos_grow) continue;
      const float rj = ws.range[j];
      const float tol = P.dist_a_m + P.dist_b_per_m * rj * rj;
      if (std::abs(reg.n.dot(ws.pts[j] - reg.c)) > tol) continue;
      ws.region[j] = id;
      ws.queue.push_back(static_cast<std::int32_t>(j));
    }
  }
  fit(reg);
}

// 3. Region growing from smooth seeds (a seed whose four neighbours' normals agree with its own:
// a seed on a crease would start the region with a plane that fits neither side).
void grow_regions(Frame& f) {
  Scratch& ws = f.ws;
  const int gw = f.gw, gh = f.gh;
  const float cos_grow = std::cos(f.P.grow_angle_deg * kRad);
  ws.regions.clear();
  for (int r = 1; r < gh - 1; ++r) {
    for (int c = 1; c < gw - 1; ++c) {
      const std::size_t seed = static_cast<std::size_t>(r) * gw + c;
      if (ws.region[seed] >= 0 || !finite(ws.normals[seed])) continue;
      const Eigen::Vector3f& ns = ws.normals[seed];
      bool smooth = true;
      for (int k = 0; k < 4 && smooth; ++k) {
        const Eigen::Vector3f& nk = ws.normals[seed + static_cast<std::size_t>(f.offs[k])];
        smooth = finite(nk) && nk.dot(ns) > cos_grow;
      }
      if (!smooth) continue;
      const int id = static_cast<int>(ws.regions.size());
      if (ws.regions.capacity() == ws.regions.size()) {
        // Grows only while the workspace warms up: n / 4 regions is more than any frame makes
        // (every region owns at least one sample and its four neighbours).
        ws.regions.reserve(std::max<std::size_t>(ws.regions.capacity() * 2, f.n / 4 + 1));
      }
      ws.regions.emplace_back();
      grow_region(f, seed, id, cos_grow);
    }
  }
}

// 4. Merge the large regions that lie in one plane.
void merge_coplanar(Frame& f) {
  const PlaneSegmenter::Params& P = f.P;
  Scratch& ws = f.ws;
  ws.big.clear();
  if (ws.big.capacity() < ws.regions.size()) ws.big.reserve(ws.regions.capacity());
  for (std::size_t k = 0; k < ws.regions.size(); ++k)
    if (ws.regions[k].count >= P.min_samples) ws.big.push_back(static_cast<std::int32_t>(k));
  const float cos_merge = std::cos(P.merge_angle_deg * kRad);
  for (std::size_t a = 0; a < ws.big.size(); ++a) {
    for (std::size_t b = a + 1; b < ws.big.size(); ++b) {
      const Region& A = ws.regions[static_cast<std::size_t>(ws.big[a])];
      const Region& B = ws.regions[static_cast<std::size_t>(ws.big[b])];
      if (A.n.dot(B.n) < cos_merge) continue;
      if (std::abs(A.n.dot(B.c - A.c)) > P.merge_dist_m ||
          std::abs(B.n.dot(A.c - B.c)) > P.merge_dist_m)
        continue;
      const int ra = find(ws.regions, ws.big[a]), rb = find(ws.regions, ws.big[b]);
      if (ra != rb)
        ws.regions[static_cast<std::size_t>(std::max(ra, rb))].parent = std::min(ra, rb);
    }
  }
  for (const std::int32_t k : ws.big) {
    const int root = find(ws.regions, k);
    if (root == k) continue;
    Region& R = ws.regions[static_cast<std::size_t>(root)];
    const Region& K = ws.regions[static_cast<std::size_t>(k)];
    R.s1 += K.s1;
    R.s2 += K.s2;
    R.count += K.count;
  }
}

// The up direction the orientation and heights are measured against.
Eigen::Vector3f up_of(const Frame& f) {
  return f.in.ground ? f.in.ground->n.normalized() : Eigen::Vector3f::UnitZ();
}

// 5. Surfaces: the merged roots, largest first (at most kMaxPlanes), each with its least-squares
// plane, orientation and horizontal in-plane axis.
void make_surfaces(Frame& f) {
  const PlaneSegmenter::Params& P = f.P;
  Scratch& ws = f.ws;
  f.n_out = 0;
  for (const std::int32_t k : ws.big) {
    Region& R = ws.regions[static_cast<std::size_t>(k)];
    R.out = -1;
    if (find(ws.regions, k) != k) continue;
    // Insertion into the top-kMaxPlanes list by size (ties: the earlier region first).
    int pos = f.n_out;
    while (pos > 0 && ws.regions[static_cast<std::size_t>(f.order[pos - 1])].count < R.count) --pos;
    if (pos >= kMaxPlanes) continue;
    const int last = std::min(f.n_out, kMaxPlanes - 1);
    for (int m = last; m > pos; --m) f.order[m] = f.order[m - 1];
    f.order[pos] = k;
    f.n_out = std::min(f.n_out + 1, kMaxPlanes);
  }
  const Eigen::Vector3f up = up_of(f);
  const float sin_vert = std::sin(P.vertical_tol_deg * kRad);
  const float cos_horiz = std::cos(P.horizontal_tol_deg * kRad);
  for (int o = 0; o < f.n_out; ++o) {
    Region& R = ws.regions[static_cast<std::size_t>(f.order[o])];
    const double inv = 1.0 / R.count;
    const Eigen::Vector3d m = R.s1 * inv;
    const Eigen::Matrix3d cov = R.s2 * inv - m * m.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
    fit(R);
    R.out = o;
    PlanarSurface ps;
    ps.n = R.n;
    ps.centroid = R.c;
    ps.d = -R.n.dot(R.c);
    ps.samples = R.count;
    const float nu = std::abs(R.n.dot(up));
    ps.tilt_deg = std::acos(std::min(1.f, nu)) * kDeg;
    ps.orientation = nu <= sin_vert    ? PlaneOrientation::Vertical
                     : nu >= cos_horiz ? PlaneOrientation::Horizontal
                                       : PlaneOrientation::Other;
    Eigen::Vector3f axis = up.cross(R.n);
    if (ps.orientation == PlaneOrientation::Horizontal || axis.norm() < 1e-3f) {
      // The longest in-plane direction of the scatter, made horizontal.
      axis = es.eigenvectors().col(2).cast<float>();
      axis -= axis.dot(up) * up;
      if (axis.norm() < 1e-3f) axis = up.unitOrthogonal();
    }
    ps.axis = axis.normalized();
    f.across[static_cast<std::size_t>(o)] = R.n.cross(ps.axis).normalized();
    f.out.planes.push_back(ps);
  }
}

// 6. Label grid: the grown samples, then samples that lie on a neighbour's surface (within the
// growing tolerance of its plane) although their own normal was missing or noisy -- the edges
// of a surface (no normal across its border) and holes of noise. Two passes, forward and back.
void label_grid(Frame& f) {
  const PlaneSegmenter::Params& P = f.P;
  Scratch& ws = f.ws;
  const std::size_t n = f.n;
  std::uint8_t* lab = f.out.labels.ptr<std::uint8_t>(0);  // continuous: created by operator()
  for (std::size_t i = 0; i < n; ++i) {
    const int reg = ws.region[i];
    if (reg < 0 || ws.regions[static_cast<std::size_t>(reg)].count < P.min_samples) continue;
    const int o = ws.regions[static_cast<std::size_t>(find(ws.regions, reg))].out;
    if (o >= 0) lab[i] = static_cast<std::uint8_t>(o + 1);
  }
  const auto absorb = [&](std::size_t i) {
    if (lab[i] || !finite(ws.pts[i])) return;
    const int r = static_cast<int>(i) / f.gw, c = static_cast<int>(i) - r * f.gw;
    const float rj = ws.range[i];
    const float tol = P.dist_a_m + P.dist_b_per_m * rj * rj;
    for (int k = 0; k < 4; ++k) {
      if (f.off_grid(k, r, c)) continue;
      const std::uint8_t L =
          lab[i + static_cast<std::size_t>(static_cast<std::ptrdiff_t>(f.offs[k]))];
      if (!L) continue;
      const PlanarSurface& ps = f.out.planes[static_cast<std::size_t>(L - 1)];
      if (std::abs(ps.n.dot(ws.pts[i]) + ps.d) > tol) continue;
      lab[i] = L;
      return;
    }
  };
  for (std::size_t i = 0; i < n; ++i) absorb(i);
  for (std::size_t i = n; i-- > 0;) absorb(i);
}

// The role of a measured surface from its orientation, height and extent.
PlaneRole role_of(const PlaneSegmenter::Params& P, const PlanarSurface& ps) {
  switch (ps.orientation) {
    case PlaneOrientation::Horizontal:
      return std::abs(ps.height_m) <= P.floor_tol_m ? PlaneRole::Floor
             : ps.height_m < 0.f                    ? PlaneRole::StepDown
             : ps.height_m <= P.step_max_m          ? PlaneRole::StepUp
             : ps.height_m <= P.table_max_m         ? PlaneRole::TableTop
                                                    : PlaneRole::HighShelf;
    case PlaneOrientation::Vertical:
      return (ps.bottom_m <= P.stand_tol_m && ps.top_m >= P.wall_min_top_m &&
              ps.length_m >= P.wall_min_length_m)
                 ? PlaneRole::Wall
                 : PlaneRole::Front;
    case PlaneOrientation::Other:
      break;
  }
  return PlaneRole::Slope;
}

// 7. Extents, heights and residuals of the labelled samples, then each surface's role.
void measure_extents(Frame& f) {
  const Scratch& ws = f.ws;
  const std::uint8_t* lab = f.out.labels.ptr<std::uint8_t>(0);
  const auto height = [&](const Eigen::Vector3f& p) {
    return f.in.ground ? f.in.ground->height_of(p) : p.z();
  };
  std::array<Extent, kMaxPlanes> ext{};
  std::array<double, kMaxPlanes> sq{};
  std::array<int, kMaxPlanes> count{};
  for (std::size_t i = 0; i < f.n; ++i) {
    const int L = lab[i];
    if (!L) continue;
    const std::size_t o = static_cast<std::size_t>(L - 1);
    const Eigen::Vector3f& p = ws.pts[i];
    const PlanarSurface& ps = f.out.planes[o];
    Extent& e = ext[o];
    const float h = height(p);
    e.h_min = std::min(e.h_min, h);
    e.h_max = std::max(e.h_max, h);
    e.h_sum += h;
    const float a = ps.axis.dot(p), b = f.across[o].dot(p);
    e.a_min = std::min(e.a_min, a);
    e.a_max = std::max(e.a_max, a);
    e.b_min = std::min(e.b_min, b);
    e.b_max = std::max(e.b_max, b);
    e.dist = std::min(e.dist, std::hypot(p.x(), p.y()));
    const float bearing = std::atan2(p.x(), p.y()) * kDeg;
    e.from = std::min(e.from, bearing);
    e.to = std::max(e.to, bearing);
    const double res = ps.n.dot(p) + ps.d;
    sq[o] += res * res;
    ++count[o];
  }
  for (int o = 0; o < f.n_out; ++o) {
    PlanarSurface& ps = f.out.planes[static_cast<std::size_t>(o)];
    const Extent& e = ext[static_cast<std::size_t>(o)];
    ps.samples = count[static_cast<std::size_t>(o)];
    ps.rms_m = static_cast<float>(std::sqrt(sq[static_cast<std::size_t>(o)] / ps.samples));
    ps.height_m = static_cast<float>(e.h_sum / ps.samples);
    ps.bottom_m = e.h_min;
    ps.top_m = e.h_max;
    ps.axis_min_m = e.a_min;
    ps.axis_max_m = e.a_max;
    ps.length_m = e.a_max - e.a_min;
    ps.width_m = e.b_max - e.b_min;
    ps.distance_m = e.dist;
    ps.from_deg = e.from;
    ps.to_deg = e.to;
    ps.role = role_of(f.P, ps);
  }
}

}  // namespace

std::vector<std::string> PlaneSegmenter::Params::validate() const {
  constexpr detail::Check check{"PlaneSegmenter::Params::"};
  std::vector<std::string> pr;
  const Params& p = *this;
  check(pr, p.sample_step >= 1 && p.sample_step <= 8, "sample_step", p.sample_step, "in [1, 8]");
  check(pr, p.max_range_m > 0.f && p.max_range_m <= 40.f, "max_range_m", p.max_range_m,
        "in (0, 40]");
  check(pr, p.max_jump_rel > 0.f && p.max_jump_rel <= 1.f, "max_jump_rel", p.max_jump_rel,
        "in (0, 1]");
  check(pr, p.grow_angle_deg > 0.f && p.grow_angle_deg <= 45.f, "grow_angle_deg", p.grow_angle_deg,
        "in (0, 45]");
  check(pr, p.dist_a_m > 0.f && p.dist_a_m <= 1.f, "dist_a_m", p.dist_a_m, "in (0, 1]");
  check(pr, p.dist_b_per_m >= 0.f && p.dist_b_per_m <= 1.f, "dist_b_per_m", p.dist_b_per_m,
        "in [0, 1]");
  check(pr, p.min_samples >= 3, "min_samples", p.min_samples, ">= 3");
  check(pr, p.merge_angle_deg >= 0.f && p.merge_angle_deg <= 45.f, "merge_angle_deg",
        p.merge_angle_deg, "in [0, 45]");
  check(pr, p.merge_dist_m >= 0.f && p.merge_dist_m <= 1.f, "merge_dist_m", p.merge_dist_m,
        "in [0, 1]");
  check(pr, p.vertical_tol_deg >= 0.f && p.vertical_tol_deg <= 45.f, "vertical_tol_deg",
        p.vertical_tol_deg, "in [0, 45]");
  check(pr, p.horizontal_tol_deg >= 0.f && p.horizontal_tol_deg <= 45.f, "horizontal_tol_deg",
        p.horizontal_tol_deg, "in [0, 45]");
  check(pr, p.floor_tol_m > 0.f && p.floor_tol_m < 0.5f, "floor_tol_m", p.floor_tol_m,
        "in (0, 0.5)");
  check(pr, p.step_max_m > p.floor_tol_m, "step_max_m", p.step_max_m, "> floor_tol_m");
  check(pr, p.table_max_m > p.step_max_m, "table_max_m", p.table_max_m, "> step_max_m");
  check(pr, p.stand_tol_m >= 0.f, "stand_tol_m", p.stand_tol_m, ">= 0");
  check(pr, p.wall_min_top_m > 0.f, "wall_min_top_m", p.wall_min_top_m, "> 0");
  check(pr, p.wall_min_length_m >= 0.f, "wall_min_length_m", p.wall_min_length_m, ">= 0");
  // NaN fails every comparison above, so it is reported by the rule of its field.
  return pr;
}

PlaneSegmenter::PlaneSegmenter(Params params) : params_(params) {
  throw_if_problems("PlaneSegmenter", params_.validate());
}

void PlaneSegmenter::operator()(const Input& in, Workspace& wsp, Result& out) const {
  const Params& P = params_;
  const detail::Require require{"PlaneSegmenter"};
  require(!in.cloud.empty() && in.cloud.type() == CV_32FC3, [&] {
    return "cloud must be a non-empty CV_32FC3 world cloud, got type " +
           std::to_string(in.cloud.type()) + " size " + detail::size_str(in.cloud);
  });
  require(!in.source || (in.source->type() == CV_8UC1 && in.source->size() == in.cloud.size()),
          [&] {
            return "source map must be CV_8UC1 of the cloud's size " + detail::size_str(in.cloud) +
                   ", got type " + std::to_string(in.source->type()) + " size " +
                   detail::size_str(*in.source);
          });
  if (!wsp.scratch_) wsp.scratch_ = std::make_unique<Workspace::Scratch>();
  Scratch& ws = *wsp.scratch_;

  Frame f{P, in, ws, out};
  f.s = P.sample_step;
  f.gw = (in.cloud.cols + f.s - 1) / f.s;
  f.gh = (in.cloud.rows + f.s - 1) / f.s;
  f.n = static_cast<std::size_t>(f.gw) * static_cast<std::size_t>(f.gh);
  f.cam = Eigen::Vector3f(0.f, 0.f, in.camera_height_m);
  f.offs = {-1, 1, -f.gw, f.gw};
  ws.pts.resize(f.n);
  ws.normals.resize(f.n);
  ws.range.resize(f.n);
  ws.region.assign(f.n, -1);
  if (ws.queue.capacity() < f.n) ws.queue.reserve(f.n);
  out.labels.create(f.gh, f.gw, CV_8UC1);
  detail::zero(out.labels);
  if (out.planes.capacity() < static_cast<std::size_t>(kMaxPlanes)) out.planes.reserve(kMaxPlanes);
  out.planes.clear();

  const int valid = sample_blocks(f);
  out.valid_samples = valid;
  estimate_normals(f);
  grow_regions(f);
  merge_coplanar(f);
  make_surfaces(f);
  label_grid(f);
  measure_extents(f);
  out.status = valid >= P.min_samples ? Status::Ok : Status::InsufficientDepth;
}

}  // namespace trav
