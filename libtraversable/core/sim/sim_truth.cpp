#include "sim/sim_truth.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace trav::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr double kPi = 3.14159265358979323846;
constexpr int kMaxVerts = 16;

// A primitive's horizontal cross-section over a height interval: a convex polygon (possibly
// degenerate: a segment for a vertical rectangle) or a disc. World x/y.
struct Foot {
  bool disc = false;
  int n = 0;
  std::array<Eigen::Vector2d, kMaxVerts> v;
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  double r = 0.0;
};

// Cuts a planar polygon (3-D vertices) to z >= lo (sign = +1) or z <= hi (sign = -1).
int clip_z(const std::array<Eigen::Vector3d, kMaxVerts>& in, int n, double z, double sign,
           std::array<Eigen::Vector3d, kMaxVerts>& out) {
  int m = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& a = in[static_cast<std::size_t>(i)];
    const Eigen::Vector3d& b = in[static_cast<std::size_t>((i + 1) % n)];
    const double fa = sign * (a.z() - z), fb = sign * (b.z() - z);
    if (fa >= 0.0 && m < kMaxVerts) out[static_cast<std::size_t>(m++)] = a;
    if ((fa >= 0.0) != (fb >= 0.0) && m < kMaxVerts) {
      const double t = fa / (fa - fb);
      out[static_cast<std::size_t>(m++)] = a + t * (b - a);
    }
  }
  return m;
}

// Cross-section of primitive `p` over lo <= z <= hi; false when it does not reach the interval.
bool footprint(const Primitive& p, double lo, double hi, Foot& f) {
  if (p.box_hi.z() < lo || p.box_lo.z() > hi) return false;
  f.disc = false;
  f.n = 0;
  switch (p.shape) {
    case Shape::Box:
      f.n = 4;
      f.v[0] = {p.lo.x(), p.lo.y()};
      f.v[1] = {p.hi.x(), p.lo.y()};
      f.v[2] = {p.hi.x(), p.hi.y()};
      f.v[3] = {p.lo.x(), p.hi.y()};
      return true;
    case Shape::Cylinder:
      f.disc = true;
      f.c = {p.lo.x(), p.lo.y()};
      f.r = p.r;
      return true;
    case Shape::Sphere: {
      const double dz = p.lo.z() < lo ? lo - p.lo.z() : (p.lo.z() > hi ? p.lo.z() - hi : 0.0);
      if (dz >= p.r) return false;
      f.disc = true;
      f.c = {p.lo.x(), p.lo.y()};
      f.r = std::sqrt(p.r * p.r - dz * dz);
      return true;
    }
    case Shape::Rect: {
      std::array<Eigen::Vector3d, kMaxVerts> a, b;
      a[0] = p.p0;
      a[1] = p.p0 + p.eu;
      a[2] = p.p0 + p.eu + p.ev;
      a[3] = p.p0 + p.ev;
      int n = clip_z(a, 4, lo, 1.0, b);
      n = clip_z(b, n, hi, -1.0, a);
      if (n == 0) return false;
      f.n = n;
      for (int i = 0; i < n; ++i)
        f.v[static_cast<std::size_t>(i)] = a[static_cast<std::size_t>(i)].head<2>();
      return true;
    }
  }
  return false;
}

double point_segment(const Eigen::Vector2d& p, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double l2 = ab.squaredNorm();
  const double s = l2 > 0.0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (p - (a + s * ab)).norm();
}

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// Horizontal distance from p to a footprint (0 inside).
double distance_to(const Foot& f, const Eigen::Vector2d& p) {
  if (f.disc) return std::max(0.0, (p - f.c).norm() - f.r);
  if (f.n == 1) return (p - f.v[0]).norm();
  double d = kInf;
  int pos = 0, neg = 0;
  for (int i = 0; i < f.n; ++i) {
    const Eigen::Vector2d& a = f.v[static_cast<std::size_t>(i)];
    const Eigen::Vector2d& b = f.v[static_cast<std::size_t>((i + 1) % f.n)];
    d = std::min(d, point_segment(p, a, b));
    const double c = cross2(b - a, p - a);
    pos += c > 1e-12;
    neg += c < -1e-12;
  }
  if (f.n >= 3 && (pos == 0 || neg == 0) && pos + neg == f.n) return 0.0;  // strictly inside
  return d;
}

bool inside(const Foot& f, const Eigen::Vector2d& p) {
  if (f.disc) return (p - f.c).norm() <= f.r;
  return f.n >= 3 && distance_to(f, p) == 0.0;
}

double polygon_area(const Foot& f) {
  if (f.disc) return kPi * f.r * f.r;
  double a = 0.0;
  for (int i = 0; i < f.n; ++i)
    a += cross2(f.v[static_cast<std::size_t>(i)], f.v[static_cast<std::size_t>((i + 1) % f.n)]);
  return 0.5 * std::abs(a);
}

// Horizontal distance from p to the bounding box [lo, hi].
double box_distance(const Eigen::Vector2d& p, const Eigen::Vector2d& lo,
                    const Eigen::Vector2d& hi) {
  const double dx = std::max({lo.x() - p.x(), 0.0, p.x() - hi.x()});
  const double dy = std::max({lo.y() - p.y(), 0.0, p.y() - hi.y()});
  return std::hypot(dx, dy);
}

// The scan's horizontal frame: origin below the camera, y forward, x right.
struct Local {
  Eigen::Vector2d o, fwd, right;
  Eigen::Vector2d operator()(const Eigen::Vector2d& w) const {
    const Eigen::Vector2d d = w - o;
    return {d.dot(right), d.dot(fwd)};
  }
};

// Nearest distance from the origin of a convex polygon (local coordinates, possibly degenerate)
// inside the wedge between bearings with (sin, cos) (s0, c0) and (s1, c1), s0/c0 the left edge.
// Half-planes: bearing >= a0 <=> X cos a0 - Y sin a0 >= 0; bearing <= a1 <=> Y sin a1 - X cos a1 >=
// 0.
double polygon_in_wedge(const std::array<Eigen::Vector2d, kMaxVerts>& in, int n, double s0,
                        double c0, double s1, double c1) {
  std::array<Eigen::Vector2d, kMaxVerts> a, b;
  auto clip = [](const std::array<Eigen::Vector2d, kMaxVerts>& src, int m, double kx, double ky,
                 std::array<Eigen::Vector2d, kMaxVerts>& dst) {
    int k = 0;
    for (int i = 0; i < m; ++i) {
      const Eigen::Vector2d& p = src[static_cast<std::size_t>(i)];
      const Eigen::Vector2d& q = src[static_cast<std::size_t>((i + 1) % m)];
      const double fp = kx * p.x() + ky * p.y(), fq = kx * q.x() + ky * q.y();
      if (fp >= 0.0 && k < kMaxVerts) dst[static_cast<std::size_t>(k++)] = p;
      if ((fp >= 0.0) != (fq >= 0.0) && k < kMaxVerts) {
        const double t = fp / (fp - fq);
        dst[static_cast<std::size_t>(k++)] = p + t * (q - p);
      }
      if (m == 1) break;
    }
    return k;
  };
  int m = clip(in, n, c0, -s0, a);
  if (m == 0) return kInf;
  m = clip(a, m, -c1, s1, b);
  if (m == 0) return kInf;
  if (m == 1) return b[0].norm();
  double d = kInf;
  const Eigen::Vector2d origin = Eigen::Vector2d::Zero();
  for (int i = 0; i < m; ++i)
    d = std::min(d, point_segment(origin, b[static_cast<std::size_t>(i)],
                                  b[static_cast<std::size_t>((i + 1) % m)]));
  return d;
}

// Nearest distance of a disc (local centre c, radius r) inside the same wedge. The nearest point of
// the disc is along its centre's bearing; when that bearing is outside the wedge, the nearest point
// of disc and wedge lies on one of the wedge's two boundary rays.
double disc_in_wedge(const Eigen::Vector2d& c, double r, double s0, double c0, double s1,
                     double c1) {
  const double dc = c.norm();
  if (dc <= r) return 0.0;
  if (c.x() * c0 - c.y() * s0 >= 0.0 && c.y() * s1 - c.x() * c1 >= 0.0) return dc - r;
  double best = kInf;
  const double ss[2] = {s0, s1}, cc[2] = {c0, c1};
  for (int k = 0; k < 2; ++k) {
    const double uc = ss[k] * c.x() + cc[k] * c.y();
    const double disc = uc * uc - dc * dc + r * r;
    if (uc > 0.0 && disc >= 0.0) best = std::min(best, uc - std::sqrt(disc));
  }
  return best;
}

bool is_level0_face(const Primitive& p, double& z, Foot& f) {
  if (p.level != 0) return false;
  if (p.shape == Shape::Rect && p.kind == Kind::Ground && std::abs(p.n.z()) > 0.999) {
    z = p.p0.z();
    f.disc = false;
    f.n = 4;
    f.v[0] = p.p0.head<2>();
    f.v[1] = (p.p0 + p.eu).head<2>();
    f.v[2] = (p.p0 + p.eu + p.ev).head<2>();
    f.v[3] = (p.p0 + p.ev).head<2>();
    return true;
  }
  if (p.shape == Shape::Box && p.top_is_ground) {
    z = p.hi.z();
    footprint(p, -kInf, kInf, f);
    return true;
  }
  return false;
}

// Top of the highest surface at (x, y) that is not above `zmax` (a foot stepping there lands on
// it); -inf where there is none. Vertical rectangles are walls, handled by the caller. `near`: the
// primitives that can be there.
double surface_below(const Scene& s, const std::vector<int>& near, const Eigen::Vector2d& p,
                     double zmax) {
  double best = -kInf;
  Foot f;
  for (const int j : near) {
    const Primitive& q = s.prims[static_cast<std::size_t>(j)];
    if (q.box_lo.z() > zmax) continue;
    double top = -kInf;
    if (q.shape == Shape::Rect) {
      if (std::abs(q.n.z()) < 0.999) continue;
      top = q.p0.z();
    } else {
      top = q.box_hi.z();
    }
    if (top > zmax || top <= best) continue;
    if (!footprint(q, -kInf, kInf, f) || !inside(f, p)) continue;
    best = top;
  }
  return best;
}

}  // namespace

TruthScanner::TruthScanner(const Scene& scene, const CameraIntrinsics& intrinsics, double bin_deg,
                           double d2_m)
    : scene_(scene), d2_(d2_m) {
  const BearingRange br = nominal_bearings(intrinsics.fx, intrinsics.cx, intrinsics.width);
  from_deg_ = br.from_deg;
  bin_deg_ = static_cast<float>(bin_deg);
  n_ = std::max(1, static_cast<int>(std::ceil((br.to_deg - br.from_deg) / bin_deg - 1e-6)));
  edge_sin_.resize(static_cast<std::size_t>(n_) + 1);
  edge_cos_.resize(static_cast<std::size_t>(n_) + 1);
  for (int k = 0; k <= n_; ++k) {
    const double a = (static_cast<double>(from_deg_) + k * static_cast<double>(bin_deg_)) * kDeg;
    edge_sin_[static_cast<std::size_t>(k)] = std::sin(a);
    edge_cos_[static_cast<std::size_t>(k)] = std::cos(a);
  }
}

double TruthScanner::ground_height(double x, double y) const {
  double best = -kInf;
  Foot f;
  double z = 0.0;
  for (const Primitive& p : scene_.prims) {
    if (!is_level0_face(p, z, f) || z <= best) continue;
    if (inside(f, {x, y})) best = z;
  }
  return std::isfinite(best) ? best : 0.0;
}

void TruthScanner::build_hazards(double g) {
  head_.clear();
  groups_.clear();
  drops_.clear();
  const double H = scene_.camera_height;
  // Head: primitives that start at least kCaneClear above the ground and reach the head slab of the
  // scene's camera height (+-0.1 m for the bob; the per-frame test uses the exact slab).
  const double slab_lo = g + H - kHeadBelow - 0.1, slab_hi = g + H + kAboveHead + 0.1;
  Foot c, s;
  std::vector<Foot> supports;
  for (std::size_t i = 0; i < scene_.prims.size(); ++i) {
    const Primitive& p = scene_.prims[i];
    if (p.kind == Kind::Ground) continue;
    const double bottom = p.box_lo.z();
    if (bottom < g + kCaneClear - 1e-9 || p.box_lo.z() > slab_hi || p.box_hi.z() < slab_lo)
      continue;
    if (!footprint(p, slab_lo, slab_hi, c)) continue;
    Eigen::Vector2d lo(kInf, kInf), hi(-kInf, -kInf);
    if (c.disc) {
      lo = c.c.array() - c.r;
      hi = c.c.array() + c.r;
    } else {
      for (int k = 0; k < c.n; ++k) {
        lo = lo.cwiseMin(c.v[static_cast<std::size_t>(k)]);
        hi = hi.cwiseMax(c.v[static_cast<std::size_t>(k)]);
      }
    }
    // What stands below it between the cane's reach and its bottom.
    supports.clear();
    for (std::size_t j = 0; j < scene_.prims.size(); ++j) {
      if (j == i) continue;
      const Primitive& q = scene_.prims[j];
      if (q.box_hi.z() < g + kCaneClear || q.box_lo.z() >= bottom) continue;
      if (q.box_lo.x() > hi.x() + kHeadDepth || q.box_hi.x() < lo.x() - kHeadDepth ||
          q.box_lo.y() > hi.y() + kHeadDepth || q.box_hi.y() < lo.y() - kHeadDepth)
        continue;
      if (footprint(q, g + kCaneClear, bottom, s)) supports.push_back(s);
    }
    auto allowed = [&](const Eigen::Vector2d& x) {
      for (const Foot& f : supports)
        if (distance_to(f, x) < kHeadDepth - 1e-9) return false;
      return true;
    };
    HeadGroup grp;
    grp.begin = head_.size();
    grp.lo = lo;
    grp.hi = hi;
    const auto zlo = static_cast<float>(p.box_lo.z()), zhi = static_cast<float>(p.box_hi.z());
    auto add = [&](const Eigen::Vector2d& x) {
      if (allowed(x)) head_.push_back({x, zlo, zhi});
    };
    // The nearest point of a region inside a wedge whose apex is outside it lies on its boundary
    // (moving a point towards the apex keeps it in the wedge), so the boundary of the footprint
    // sampled at kHeadStep gives the nearest overhang within that; where something stands below,
    // the region's boundary also runs inside the footprint, and a kHeadGrid grid covers it.
    if (c.disc) {
      const int m = std::max(8, static_cast<int>(std::ceil(2.0 * kPi * c.r / kHeadStep)));
      for (int k = 0; k < m; ++k) {
        const double a = 2.0 * kPi * k / m;
        add(c.c + c.r * Eigen::Vector2d(std::cos(a), std::sin(a)));
      }
    } else {
      for (int k = 0; k < c.n; ++k) {
        const Eigen::Vector2d a = c.v[static_cast<std::size_t>(k)],
                              b = c.v[static_cast<std::size_t>((k + 1) % c.n)];
        const double len = (b - a).norm();
        const int m = std::max(1, static_cast<int>(std::ceil(len / kHeadStep)));
        for (int t = 0; t < m; ++t) add(a + (b - a) * (static_cast<double>(t) / m));
        if (c.n == 2) {
          add(b);
          break;
        }
      }
    }
    if (!supports.empty() && polygon_area(c) > 1e-6) {
      for (double y = lo.y() + 0.5 * kHeadGrid; y < hi.y(); y += kHeadGrid)
        for (double x = lo.x() + 0.5 * kHeadGrid; x < hi.x(); x += kHeadGrid)
          if (inside(c, {x, y})) add({x, y});
    }
    grp.end = head_.size();
    if (grp.end > grp.begin) groups_.push_back(grp);
  }

  // Drop-offs: edges of the level-0 ground.
  Foot face, fq;
  std::vector<int> near;
  double z = 0.0;
  for (std::size_t i = 0; i < scene_.prims.size(); ++i) {
    const Primitive& p = scene_.prims[i];
    if (!is_level0_face(p, z, face) || std::abs(z - g) > 0.05) continue;
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();
    for (int k = 0; k < face.n; ++k) centre += face.v[static_cast<std::size_t>(k)] / face.n;
    for (int k = 0; k < face.n; ++k) {
      const Eigen::Vector2d a = face.v[static_cast<std::size_t>(k)],
                            b = face.v[static_cast<std::size_t>((k + 1) % face.n)];
      const double len = (b - a).norm();
      if (len < 1e-9) continue;
      const Eigen::Vector2d t = (b - a) / len;
      Eigen::Vector2d out(t.y(), -t.x());
      if (out.dot(0.5 * (a + b) - centre) < 0.0) out = -out;
      const int m = std::max(1, static_cast<int>(std::ceil(len / kEdgeStep)));
      const double step = len / m;
      // Only primitives whose footprint comes within a few cm of the edge can close or catch it.
      const Eigen::Vector2d elo = a.cwiseMin(b).array() - 2.0 * kEdgeProbe;
      const Eigen::Vector2d ehi = a.cwiseMax(b).array() + 2.0 * kEdgeProbe;
      near.clear();
      for (std::size_t j = 0; j < scene_.prims.size(); ++j) {
        const Primitive& w = scene_.prims[j];
        if (w.box_lo.x() > ehi.x() || w.box_hi.x() < elo.x() || w.box_lo.y() > ehi.y() ||
            w.box_hi.y() < elo.y())
          continue;
        near.push_back(static_cast<int>(j));
      }
      int run = -1;
      for (int s2 = 0; s2 <= m; ++s2) {
        bool drop = false;
        if (s2 < m) {
          const Eigen::Vector2d q = a + t * ((s2 + 0.5) * step);
          bool blocked = false;
          for (std::size_t n = 0; n < near.size() && !blocked; ++n) {
            const auto j = static_cast<std::size_t>(near[n]);
            if (j == i) continue;
            const Primitive& w = scene_.prims[j];
            if (w.kind == Kind::Ground || w.box_hi.z() <= g + 0.02 || w.box_lo.z() >= g + kDropMin)
              continue;
            if (box_distance(q, w.box_lo.head<2>(), w.box_hi.head<2>()) > kEdgeProbe) continue;
            if (footprint(w, g, g + kDropMin, fq) && distance_to(fq, q) <= kEdgeProbe)
              blocked = true;
          }
          if (!blocked) {
            const double top = surface_below(scene_, near, q + kEdgeProbe * out, g + kDropMin);
            drop = g - top > kDropMin;
          }
        }
        if (drop && run < 0) run = s2;
        if (!drop && run >= 0) {
          drops_.push_back({a + t * (run * step), a + t * (s2 * step)});
          run = -1;
        }
      }
    }
  }
  cached_g_ = g;
  built_ = true;
}

void TruthScanner::compute(const SimPose& pose, VirtualScan& out) {
  const Eigen::Vector3d& cam = pose.position;
  const double g = ground_height(cam.x(), cam.y());
  if (!built_ || std::abs(g - cached_g_) > 1e-3) build_hazards(g);
  const double h = cam.z() - g;

  Local L;
  L.o = cam.head<2>();
  Eigen::Vector2d f = pose.R_world_camera.col(2).head<2>();
  if (f.norm() < 1e-6)
    f = -pose.R_world_camera.col(1).head<2>();  // looking straight down: camera up
  L.fwd = f.normalized();
  L.right = {L.fwd.y(), -L.fwd.x()};

  out.reset(n_, from_deg_, bin_deg_);
  std::fill(out.unknown.begin(), out.unknown.end(), std::uint8_t{0});
  const auto n = static_cast<std::size_t>(n_);
  auto update = [](float& slot, double d) {
    if (d < static_cast<double>(slot)) slot = static_cast<float>(d);
  };

  // Body.
  Foot fp;
  std::array<Eigen::Vector2d, kMaxVerts> loc;
  for (const Primitive& p : scene_.prims) {
    if (box_distance(L.o, p.box_lo.head<2>(), p.box_hi.head<2>()) > d2_) continue;
    if (!footprint(p, g + kBodyBottom, g + h + kAboveHead, fp)) continue;
    if (fp.disc) {
      const Eigen::Vector2d c = L(fp.c);
      for (std::size_t k = 0; k < n; ++k)
        update(out.body[k], disc_in_wedge(c, fp.r, edge_sin_[k], edge_cos_[k], edge_sin_[k + 1],
                                          edge_cos_[k + 1]));
    } else {
      for (int k = 0; k < fp.n; ++k)
        loc[static_cast<std::size_t>(k)] = L(fp.v[static_cast<std::size_t>(k)]);
      for (std::size_t k = 0; k < n; ++k)
        update(out.body[k], polygon_in_wedge(loc, fp.n, edge_sin_[k], edge_cos_[k],
                                             edge_sin_[k + 1], edge_cos_[k + 1]));
    }
  }

  // Head.
  const double head_lo = g + h - kHeadBelow, head_hi = g + h + kAboveHead;
  for (const HeadGroup& grp : groups_) {
    if (box_distance(L.o, grp.lo, grp.hi) > d2_) continue;
    for (std::size_t k = grp.begin; k < grp.end; ++k) {
      const HeadSample& hs = head_[k];
      if (hs.zhi < head_lo || hs.zlo > head_hi) continue;
      const Eigen::Vector2d q = L(hs.xy);
      const double d = q.norm();
      if (d > d2_) continue;
      const int b = out.bin_of(static_cast<float>(std::atan2(q.x(), q.y()) / kDeg));
      if (b >= 0) update(out.head[static_cast<std::size_t>(b)], d);
    }
  }

  // Drop-off edges.
  for (const Segment& sg : drops_) {
    if (box_distance(L.o, sg.a.cwiseMin(sg.b), sg.a.cwiseMax(sg.b)) > d2_) continue;
    loc[0] = L(sg.a);
    loc[1] = L(sg.b);
    for (std::size_t k = 0; k < n; ++k)
      update(out.dropoff[k], polygon_in_wedge(loc, 2, edge_sin_[k], edge_cos_[k], edge_sin_[k + 1],
                                              edge_cos_[k + 1]));
  }

  for (std::size_t k = 0; k < n; ++k) {
    if (out.body[k] > d2_) out.body[k] = VirtualScan::kNone;
    if (out.head[k] > d2_) out.head[k] = VirtualScan::kNone;
    if (out.dropoff[k] > d2_) out.dropoff[k] = VirtualScan::kNone;
  }
}

}  // namespace trav::sim
