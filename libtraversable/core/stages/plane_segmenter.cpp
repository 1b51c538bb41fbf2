#include "traversable/plane_segmenter.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "mat_util.hpp"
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

constexpr const char* kCtx = "PlaneSegmenter::Params::";
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kDeg = 57.29577951308232f;
constexpr float kRad = 1.f / kDeg;

template <typename T>
void check(std::vector<std::string>& problems, bool ok, const char* field, T value,
           const char* rule) {
  if (ok) return;
  std::ostringstream os;
  os << kCtx << field << " = " << value << ": must be " << rule;
  problems.push_back(os.str());
}

std::string size_str(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows);
}

bool finite(const Eigen::Vector3f& p) { return std::isfinite(p.x()); }

// Least-squares plane of a region's moments (relative to the camera centre): the normal is the
// eigenvector of the smallest eigenvalue of the scatter matrix, turned towards the camera (the
// origin of the moments). Returns the mean squared residual.
double fit(PlaneSegmenter::Region& r) {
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

int find(std::vector<PlaneSegmenter::Region>& rs, int i) {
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

}  // namespace

std::vector<std::string> PlaneSegmenter::Params::validate() const {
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

void PlaneSegmenter::operator()(const Input& in, Workspace& ws, Result& out) const {
  const Params& P = params_;
  if (in.cloud.empty() || in.cloud.type() != CV_32FC3)
    throw InputError("PlaneSegmenter: cloud must be a non-empty CV_32FC3 world cloud, got type " +
                     std::to_string(in.cloud.type()) + " size " + size_str(in.cloud));
  if (in.source && (in.source->type() != CV_8UC1 || in.source->size() != in.cloud.size()))
    throw InputError("PlaneSegmenter: source map must be CV_8UC1 of the cloud's size " +
                     size_str(in.cloud) + ", got type " + std::to_string(in.source->type()) +
                     " size " + size_str(*in.source));

  const int s = P.sample_step;
  const int gw = (in.cloud.cols + s - 1) / s, gh = (in.cloud.rows + s - 1) / s;
  const std::size_t n = static_cast<std::size_t>(gw) * static_cast<std::size_t>(gh);
  const Eigen::Vector3f cam(0.f, 0.f, in.camera_height_m);
  const Eigen::Vector3f nan3(kNaN, kNaN, kNaN);
  ws.pts.resize(n);
  ws.normals.resize(n);
  ws.range.resize(n);
  ws.region.assign(n, -1);
  if (ws.queue.capacity() < n) ws.queue.reserve(n);
  out.labels.create(gh, gw, CV_8UC1);
  detail::zero(out.labels);
  if (out.planes.capacity() < static_cast<std::size_t>(kMaxPlanes)) out.planes.reserve(kMaxPlanes);
  out.planes.clear();

  // 1. Samples: the mean of each step x step block's measured points (i.i.d. depth noise shrinks
  // by the square root of the count, which the normals need at range), or its first pixel's point
  // alone where the block spans a depth jump (a mean there would be a flying point).
  int valid = 0;
  for (int r = 0; r < gh; ++r) {
    const int v0 = r * s, v1 = std::min(in.cloud.rows, v0 + s);
    for (int c = 0; c < gw; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * gw + c;
      const int u0 = c * s, u1 = std::min(in.cloud.cols, u0 + s);
      Eigen::Vector3f sum = Eigen::Vector3f::Zero(), first = nan3;
      float spread = 0.f;
      int cnt = 0;
      for (int v = v0; v < v1; ++v) {
        const auto* row = in.cloud.ptr<cv::Vec3f>(v);
        const std::uint8_t* src = in.source ? in.source->ptr<std::uint8_t>(v) : nullptr;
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
      ws.pts[i] = nan3;
      ws.range[i] = kNaN;
      if (cnt == 0) continue;
      const float r0 = (first - cam).norm();
      const float jump = P.max_jump_rel * r0;
      const Eigen::Vector3f p = spread <= jump * jump ? Eigen::Vector3f(sum / cnt) : first;
      const float rng = (p - cam).norm();
      if (!(rng <= P.max_range_m)) continue;
      ws.pts[i] = p;
      ws.range[i] = rng;
      ++valid;
    }
  }
  out.valid_samples = valid;

  // 2. Normals: the cross product of the 3x3 neighbourhood's horizontal and vertical Sobel
  // differences (six samples each side rather than two), none across a depth jump.
  const std::size_t gws = static_cast<std::size_t>(gw);
  for (int r = 0; r < gh; ++r) {
    for (int c = 0; c < gw; ++c) {
      const std::size_t i = static_cast<std::size_t>(r) * gw + c;
      ws.normals[i] = nan3;
      if (r == 0 || c == 0 || r == gh - 1 || c == gw - 1 || !finite(ws.pts[i])) continue;
      const Eigen::Vector3f& p = ws.pts[i];
      const float jump = P.max_jump_rel * ws.range[i];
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
      if (nn.dot(cam - p) < 0.f) nn = -nn;
      ws.normals[i] = nn;
    }
  }

  // 3. Region growing from smooth seeds (a seed whose four neighbours' normals agree with its own:
  // a seed on a crease would start the region with a plane that fits neither side).
  const float cos_grow = std::cos(P.grow_angle_deg * kRad);
  ws.regions.clear();
  const int offs[4] = {-1, 1, -gw, gw};
  for (int r = 1; r < gh - 1; ++r) {
    for (int c = 1; c < gw - 1; ++c) {
      const std::size_t seed = static_cast<std::size_t>(r) * gw + c;
      if (ws.region[seed] >= 0 || !finite(ws.normals[seed])) continue;
      const Eigen::Vector3f& ns = ws.normals[seed];
      bool smooth = true;
      for (int k = 0; k < 4 && smooth; ++k) {
        const Eigen::Vector3f& nk = ws.normals[seed + static_cast<std::size_t>(offs[k])];
        smooth = finite(nk) && nk.dot(ns) > cos_grow;
      }
      if (!smooth) continue;
      const int id = static_cast<int>(ws.regions.size());
      if (ws.regions.capacity() == ws.regions.size()) {
        // Grows only while the workspace warms up: n / 4 regions is more than any frame makes
        // (every region owns at least one sample and its four neighbours).
        ws.regions.reserve(std::max<std::size_t>(ws.regions.capacity() * 2, n / 4 + 1));
      }
      ws.regions.emplace_back();
      Region& reg = ws.regions.back();
      reg.origin = cam.cast<double>();
      reg.n = ns;
      reg.c = ws.pts[seed];
      reg.refit_at = 8;
      reg.parent = id;
      ws.queue.clear();
      ws.queue.push_back(static_cast<std::int32_t>(seed));
      ws.region[seed] = id;
      for (std::size_t qi = 0; qi < ws.queue.size(); ++qi) {
        const int i = ws.queue[qi];
        const Eigen::Vector3d d = (ws.pts[static_cast<std::size_t>(i)] - cam).cast<double>();
        reg.s1 += d;
        reg.s2 += d * d.transpose();
        ++reg.count;
        if (reg.count >= reg.refit_at) {
          fit(reg);
          reg.refit_at *= 2;
        }
        const int ri = i / gw, ci = i - ri * gw;
        for (int k = 0; k < 4; ++k) {
          if ((k == 0 && ci == 0) || (k == 1 && ci == gw - 1) || (k == 2 && ri == 0) ||
              (k == 3 && ri == gh - 1))
            continue;
          const std::size_t j = static_cast<std::size_t>(i + offs[k]);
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
  }

  // 4. Merge the large regions that lie in one plane.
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

  // 5. Surfaces: the merged roots, largest first.
  std::array<std::int32_t, kMaxPlanes> order{};
  int n_out = 0;
  for (const std::int32_t k : ws.big) {
    Region& R = ws.regions[static_cast<std::size_t>(k)];
    R.out = -1;
    if (find(ws.regions, k) != k) continue;
    // Insertion into the top-kMaxPlanes list by size (ties: the earlier region first).
    int pos = n_out;
    while (pos > 0 && ws.regions[static_cast<std::size_t>(order[pos - 1])].count < R.count) --pos;
    if (pos >= kMaxPlanes) continue;
    const int last = std::min(n_out, kMaxPlanes - 1);
    for (int m = last; m > pos; --m) order[m] = order[m - 1];
    order[pos] = k;
    n_out = std::min(n_out + 1, kMaxPlanes);
  }
  const Eigen::Vector3f up = in.ground ? in.ground->n.normalized() : Eigen::Vector3f::UnitZ();
  const auto height = [&](const Eigen::Vector3f& p) {
    return in.ground ? in.ground->height_of(p) : p.z();
  };
  std::array<Extent, kMaxPlanes> ext{};
  std::array<Eigen::Vector3f, kMaxPlanes> across{};
  std::array<double, kMaxPlanes> sq{};
  const float sin_vert = std::sin(P.vertical_tol_deg * kRad);
  const float cos_horiz = std::cos(P.horizontal_tol_deg * kRad);
  for (int o = 0; o < n_out; ++o) {
    Region& R = ws.regions[static_cast<std::size_t>(order[o])];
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
    across[static_cast<std::size_t>(o)] = R.n.cross(ps.axis).normalized();
    out.planes.push_back(ps);
  }

  // 6. Label grid: the grown samples, then samples that lie on a neighbour's surface (within the
  // growing tolerance of its plane) although their own normal was missing or noisy -- the edges
  // of a surface (no normal across its border) and holes of noise. Two passes, forward and back.
  std::uint8_t* lab = out.labels.ptr<std::uint8_t>(0);  // continuous: created above
  for (std::size_t i = 0; i < n; ++i) {
    const int reg = ws.region[i];
    if (reg < 0 || ws.regions[static_cast<std::size_t>(reg)].count < P.min_samples) continue;
    const int o = ws.regions[static_cast<std::size_t>(find(ws.regions, reg))].out;
    if (o >= 0) lab[i] = static_cast<std::uint8_t>(o + 1);
  }
  const auto absorb = [&](std::size_t i) {
    if (lab[i] || !finite(ws.pts[i])) return;
    const int r = static_cast<int>(i) / gw, c = static_cast<int>(i) - r * gw;
    const float rj = ws.range[i];
    const float tol = P.dist_a_m + P.dist_b_per_m * rj * rj;
    for (int k = 0; k < 4; ++k) {
      if ((k == 0 && c == 0) || (k == 1 && c == gw - 1) || (k == 2 && r == 0) ||
          (k == 3 && r == gh - 1))
        continue;
      const std::uint8_t L =
          lab[i + static_cast<std::size_t>(static_cast<std::ptrdiff_t>(offs[k]))];
      if (!L) continue;
      const PlanarSurface& ps = out.planes[static_cast<std::size_t>(L - 1)];
      if (std::abs(ps.n.dot(ws.pts[i]) + ps.d) > tol) continue;
      lab[i] = L;
      return;
    }
  };
  for (std::size_t i = 0; i < n; ++i) absorb(i);
  for (std::size_t i = n; i-- > 0;) absorb(i);

  // 7. Extents, heights and residuals.
  std::array<int, kMaxPlanes> count{};
  for (std::size_t i = 0; i < n; ++i) {
    const int L = lab[i];
    if (!L) continue;
    const std::size_t o = static_cast<std::size_t>(L - 1);
    const Eigen::Vector3f& p = ws.pts[i];
    const PlanarSurface& ps = out.planes[o];
    Extent& e = ext[o];
    const float h = height(p);
    e.h_min = std::min(e.h_min, h);
    e.h_max = std::max(e.h_max, h);
    e.h_sum += h;
    const float a = ps.axis.dot(p), b = across[o].dot(p);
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
  for (int o = 0; o < n_out; ++o) {
    PlanarSurface& ps = out.planes[static_cast<std::size_t>(o)];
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
    switch (ps.orientation) {
      case PlaneOrientation::Horizontal:
        ps.role = std::abs(ps.height_m) <= P.floor_tol_m ? PlaneRole::Floor
                  : ps.height_m < 0.f                    ? PlaneRole::StepDown
                  : ps.height_m <= P.step_max_m          ? PlaneRole::StepUp
                  : ps.height_m <= P.table_max_m         ? PlaneRole::TableTop
                                                         : PlaneRole::HighShelf;
        break;
      case PlaneOrientation::Vertical:
        ps.role = (ps.bottom_m <= P.stand_tol_m && ps.top_m >= P.wall_min_top_m &&
                   ps.length_m >= P.wall_min_length_m)
                      ? PlaneRole::Wall
                      : PlaneRole::Front;
        break;
      case PlaneOrientation::Other:
        ps.role = PlaneRole::Slope;
        break;
    }
  }
  out.status = valid >= P.min_samples ? Status::Ok : Status::InsufficientDepth;
}

}  // namespace trav
