#include "sim/sim_render.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/core/utility.hpp>

#include "sim/sim_noise.hpp"

namespace trav::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kMinT = 1e-4;         // m, ignore hits closer than this to the origin
constexpr int kLutSize = 1024;         // display LUT entries over sqrt(radiance) in [0, 1]
constexpr float kColorNoiseDn = 1.5f;  // colour sensor noise, DN (8-bit), per channel
constexpr float kIrNoiseDn = 2.0f;     // IR sensor noise, DN
// IR auto-exposure: a surface of IR albedo 0.5 lit by the ambient alone maps to this grey level
// (DN).
constexpr float kIrTargetIndoor = 45.f, kIrTargetOutdoor = 130.f;
constexpr float kProjectorPower =
    4.0f;                         // dot irradiance at 1 m, normal incidence (indoor ambient: 0.15)
constexpr double kDotCell = 3.0;  // px of the projector image per dot cell
constexpr double kDotProbability = 0.35;  // share of cells with a dot
constexpr double kDotSigma = 0.7;         // px, Gaussian radius of a dot
constexpr int kHoleCell = 12;             // px, one possible blob hole per cell
constexpr double kEdgeJump = 0.04;        // relative depth jump counted as a discontinuity
constexpr double kShadowEps = 0.05;       // px, tolerance of the shadow test on smooth surfaces
constexpr double kAoRadius =
    0.35;  // m, reach of the contact shadow at the base of a wall or obstacle
constexpr double kAoStrength = 0.55;  // occlusion right at the base
constexpr double kPi = 3.14159265358979323846;
constexpr double kOverheadReach =
    3.0;  // m: overhead slabs up to this far above a floor point shade it

// Random streams of one frame.
enum Stream : std::uint64_t { kColorNoise = 1, kDepthDrop, kDepthNoise, kHoles, kIrLeft, kIrRight };

// Where a surface point lies in its texture: the two world axes closest to the surface's plane.
inline void surface_coords(const Eigen::Vector3d& p, const Eigen::Vector3d& n, double& s,
                           double& t) {
  const double ax = std::abs(n.x()), ay = std::abs(n.y()), az = std::abs(n.z());
  if (az >= ax && az >= ay) {
    s = p.x();
    t = p.y();
  } else if (ax >= ay) {
    s = p.y();
    t = p.z();
  } else {
    s = p.x();
    t = p.z();
  }
}

// Weight of a texture octave of wavelength `scale` seen with a pixel footprint `footprint` (both
// m): octaves shorter than ~2 px fade out, as a lens integrates them over the pixel.
inline float lod(float scale, double footprint) {
  return std::clamp(static_cast<float>((scale / footprint - 1.0) * 0.5), 0.f, 1.f);
}

// Side of a square with the area of a pixel's footprint at range r (m) and incidence cosine c:
// (r / f) x (r / (f c)). The octaves fade with the long axis r / (f c) (isotropic, which erases
// texture at grazing incidence in both directions although only one is undersampled); the grain
// fades with this, so that the horizontal texture a camera resolves on the ground ahead (and which
// a stereo matcher, searching along rows, needs) survives to the range a real pavement shows it.
inline double grain_footprint_of(double r, double fx, double c) {
  return r / (fx * std::sqrt(std::max(c, 0.04)));
}

inline std::uint8_t clamp_u8(float x) {
  return static_cast<std::uint8_t>(std::clamp(x + 0.5f, 0.f, 255.f));
}

}  // namespace

Renderer::Renderer(const Scene& scene, const CameraIntrinsics& intrinsics,
                   const SimOptions& options)
    : scene_(scene), K_(intrinsics), opt_(options), threads_(std::max(1, options.num_threads)) {
  rows_.resize(static_cast<std::size_t>(threads_));
  const auto w = static_cast<std::size_t>(K_.width);
  for (Row& r : rows_) {
    r.list.reserve(scene_.prims.size());
    r.hit[0].resize(w);
    r.hit[1].resize(w);
    r.hidden_a.resize(w);
    r.hidden_b.resize(w);
    r.drop.resize(w);
    r.mask.resize(w);
  }
  // Display response: sRGB-like gamma 1/2.2. Indexed by sqrt(radiance) so dark values keep
  // resolution (a linear index would jump 0 -> 8 DN at the first entry).
  display_lut_.resize(kLutSize + 1);
  for (int i = 0; i <= kLutSize; ++i) {
    const double s = static_cast<double>(i) / kLutSize;
    display_lut_[static_cast<std::size_t>(i)] =
        static_cast<float>(255.0 * std::pow(s * s, 1.0 / 2.2));
  }
  for (View& v : views_) v.rects.resize(scene_.prims.size());
  // Outdoors the sunlit ambient is ~1.2x ir_ambient (0.4 + cos of a typical sun elevation).
  const float ambient = scene_.ir_ambient * (scene_.outdoor ? 1.2f : 1.f);
  ir_gain_ = (scene_.outdoor ? kIrTargetOutdoor : kIrTargetIndoor) / (0.5f * ambient);
  if (scene_.outdoor && scene_.sun > 0.f && opt_.sun_shadows) build_shadow_grid();
  build_ao_grid();
}

bool Renderer::light_visible(const Eigen::Vector3d& p, const Eigen::Vector3d& light) const {
  // The segment from p to the light, cut at each overhead box's bottom face (boxes here are
  // axis-aligned, and the light is above them): blocked when it passes through that face.
  for (int i : overhead_) {
    const Primitive& q = scene_.prims[static_cast<std::size_t>(i)];
    const double z = q.box_lo.z();
    if (z <= p.z() + 1e-3 || z >= light.z()) continue;
    const double t = (z - p.z()) / (light.z() - p.z());
    const double x = p.x() + t * (light.x() - p.x()), y = p.y() + t * (light.y() - p.y());
    if (x >= q.box_lo.x() && x <= q.box_hi.x() && y >= q.box_lo.y() && y <= q.box_hi.y())
      return false;
  }
  return true;
}

void Renderer::build_ao_grid() {
  overhead_.clear();
  for (std::size_t i = 0; i < scene_.prims.size(); ++i) {
    const Primitive& p = scene_.prims[i];
    if (p.kind != Kind::Ground && p.shape == Shape::Box && p.box_lo.z() > 0.1)
      overhead_.push_back(static_cast<int>(i));
  }
  std::vector<int> casters;
  double bx0 = kInf, by0 = kInf, bx1 = -kInf, by1 = -kInf;
  for (std::size_t i = 0; i < scene_.prims.size(); ++i) {
    const Primitive& p = scene_.prims[i];
    const bool vertical_rect =
        p.shape == Shape::Rect && std::abs(p.n.z()) < 0.1 && std::abs(p.vh.z()) > 0.99;
    if (p.kind == Kind::Ground || p.shape == Shape::Sphere ||
        (p.shape == Shape::Rect && !vertical_rect))
      continue;
    casters.push_back(static_cast<int>(i));
    bx0 = std::min(bx0, p.box_lo.x() - kAoRadius);
    by0 = std::min(by0, p.box_lo.y() - kAoRadius);
    bx1 = std::max(bx1, p.box_hi.x() + kAoRadius);
    by1 = std::max(by1, p.box_hi.y() + kAoRadius);
  }
  if (casters.empty()) return;
  AoGrid& g = ao_;
  g.cell = std::max(0.25, std::max(bx1 - bx0, by1 - by0) / 512.0);
  g.x0 = bx0;
  g.y0 = by0;
  g.nx = static_cast<int>(std::ceil((bx1 - bx0) / g.cell)) + 1;
  g.ny = static_cast<int>(std::ceil((by1 - by0) / g.cell)) + 1;
  std::vector<std::vector<int>> cells(static_cast<std::size_t>(g.nx) *
                                      static_cast<std::size_t>(g.ny));
  for (int c : casters) {
    const Primitive& p = scene_.prims[static_cast<std::size_t>(c)];
    const int i0 = static_cast<int>((p.box_lo.x() - kAoRadius - g.x0) / g.cell);
    const int i1 = static_cast<int>((p.box_hi.x() + kAoRadius - g.x0) / g.cell);
    const int j0 = static_cast<int>((p.box_lo.y() - kAoRadius - g.y0) / g.cell);
    const int j1 = static_cast<int>((p.box_hi.y() + kAoRadius - g.y0) / g.cell);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) cells[static_cast<std::size_t>(j) * g.nx + i].push_back(c);
  }
  g.start.assign(cells.size() + 1, 0);
  for (std::size_t c = 0; c < cells.size(); ++c)
    g.start[c + 1] = g.start[c] + static_cast<int>(cells[c].size());
  g.items.reserve(static_cast<std::size_t>(g.start.back()));
  for (const std::vector<int>& c : cells) g.items.insert(g.items.end(), c.begin(), c.end());
}

namespace {
// Form factor from a differential upward-facing area to a parallel rectangle [0, a] x [0, b] at
// height c whose corner is straight above it.
double corner_form_factor(double a, double b, double c) {
  if (a <= 0.0 || b <= 0.0) return 0.0;
  const double A = a / c, B = b / c;
  const double sa = std::sqrt(1.0 + A * A), sb = std::sqrt(1.0 + B * B);
  return (A / sa * std::atan(B / sa) + B / sb * std::atan(A / sb)) / (2.0 * kPi);
}
// Signed extent split: the rectangle [lo, hi] seen from x is [x, hi] minus [x, lo] (either may be
// empty); the form factor of [lo, hi] is the sum over the sign combinations.
double rect_form_factor(double x, double y, double lo_x, double hi_x, double lo_y, double hi_y,
                        double c) {
  double f = 0.0;
  const double ex[2] = {hi_x - x, lo_x - x}, ey[2] = {hi_y - y, lo_y - y};
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) {
      const double sx = (i == 0 ? 1.0 : -1.0), sy = (j == 0 ? 1.0 : -1.0);
      const double a = std::abs(ex[i]), b = std::abs(ey[j]);
      const double sgn_a = ex[i] >= 0.0 ? 1.0 : -1.0, sgn_b = ey[j] >= 0.0 ? 1.0 : -1.0;
      f += sx * sy * sgn_a * sgn_b * corner_form_factor(a, b, c);
    }
  }
  return std::max(0.0, f);
}
}  // namespace

double Renderer::overhead_form_factor(const Eigen::Vector3d& p, const Primitive& q) const {
  return rect_form_factor(p.x(), p.y(), q.box_lo.x(), q.box_hi.x(), q.box_lo.y(), q.box_hi.y(),
                          q.box_lo.z() - p.z());
}

float Renderer::ambient_occlusion(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const {
  // A cheap stand-in for ambient occlusion (no hemisphere sampling): the sky/ceiling seen from a
  // point shrinks near a surface rising beside it, so darken with the horizontal distance d to the
  // caster's footprint as strength * (1 - d / radius)^2. Only casters that rise above the point
  // and start below it count (a flush curb or a table top overhead does not).
  const AoGrid& g = ao_;
  if (g.nx == 0 || n.z() < 0.9) return 1.f;
  const int i = static_cast<int>(std::floor((p.x() - g.x0) / g.cell));
  const int j = static_cast<int>(std::floor((p.y() - g.y0) / g.cell));
  if (i < 0 || j < 0 || i >= g.nx || j >= g.ny) return 1.f;
  const std::size_t c = static_cast<std::size_t>(j) * g.nx + i;
  double occ = 0.0, overhead = 0.0;
  for (int k = g.start[c]; k < g.start[c + 1]; ++k) {
    const Primitive& q =
        scene_.prims[static_cast<std::size_t>(g.items[static_cast<std::size_t>(k)])];
    if (q.shape == Shape::Box && q.box_lo.z() > p.z() + 0.05 &&
        q.box_lo.z() < p.z() + kOverheadReach) {
      // An overhead slab (a table top, a shelf) hides part of the ceiling / sky from the floor
      // under it: the share of a uniform hemisphere's irradiance it blocks is its form factor seen
      // from the point (a parallel rectangle: the standard closed form, summed over the four corner
      // rectangles split at the foot point, signed when the point is outside).
      overhead += overhead_form_factor(p, q);
      continue;
    }
    if (q.box_hi.z() < p.z() + 0.05 || q.box_lo.z() > p.z() + 0.05) continue;
    double d = 0.0;
    // Thin casters (legs, poles) hide little of the sky: their reach shrinks with their size.
    double reach = kAoRadius;
    if (q.shape == Shape::Box) {
      reach = std::min(kAoRadius, 3.0 * 0.5 * std::min(q.hi.x() - q.lo.x(), q.hi.y() - q.lo.y()));
      const double dx = std::max({q.lo.x() - p.x(), 0.0, p.x() - q.hi.x()});
      const double dy = std::max({q.lo.y() - p.y(), 0.0, p.y() - q.hi.y()});
      d = std::sqrt(dx * dx + dy * dy);
    } else if (q.shape == Shape::Cylinder) {
      d = std::max(0.0, std::hypot(p.x() - q.lo.x(), p.y() - q.lo.y()) - q.r);
      reach = std::min(kAoRadius, 3.0 * q.r);
    } else {
      // Vertical rectangle: distance to its base segment.
      const Eigen::Vector2d a = q.p0.head<2>(), b = (q.p0 + q.eu).head<2>(), x = p.head<2>();
      const Eigen::Vector2d ab = b - a;
      const double s = std::clamp((x - a).dot(ab) / std::max(ab.squaredNorm(), 1e-12), 0.0, 1.0);
      d = (x - (a + s * ab)).norm();
    }
    if (d < reach) {
      const double f = 1.0 - d / reach;
      occ += kAoStrength * f * f;
    }
  }
  return static_cast<float>(std::max(0.35, 1.0 - occ) * (1.0 - std::min(overhead, 0.8)));
}

void Renderer::build_shadow_grid() {
  const Eigen::Vector3d& s = scene_.sun_dir;
  struct Entry {
    int prim;
    double x0, y0, x1, y1;
  };
  std::vector<Entry> entries;
  double bx0 = kInf, by0 = kInf, bx1 = -kInf, by1 = -kInf;
  for (std::size_t i = 0; i < scene_.prims.size(); ++i) {
    const Primitive& p = scene_.prims[i];
    if (p.kind == Kind::Ground) continue;
    Entry e{static_cast<int>(i), kInf, kInf, -kInf, -kInf};
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner((c & 1) ? p.box_hi.x() : p.box_lo.x(),
                                   (c & 2) ? p.box_hi.y() : p.box_lo.y(),
                                   (c & 4) ? p.box_hi.z() : p.box_lo.z());
      const Eigen::Vector3d q = corner - s * (corner.z() / s.z());
      e.x0 = std::min(e.x0, q.x());
      e.y0 = std::min(e.y0, q.y());
      e.x1 = std::max(e.x1, q.x());
      e.y1 = std::max(e.y1, q.y());
    }
    entries.push_back(e);
    bx0 = std::min(bx0, e.x0);
    by0 = std::min(by0, e.y0);
    bx1 = std::max(bx1, e.x1);
    by1 = std::max(by1, e.y1);
  }
  shadow_.all.assign(scene_.prims.size(), ScreenRect{0, 0, 0, 0});
  if (entries.empty()) return;
  ShadowGrid& g = shadow_;
  g.cell = std::max(0.5, std::max(bx1 - bx0, by1 - by0) / 512.0);
  g.x0 = bx0;
  g.y0 = by0;
  g.nx = static_cast<int>(std::ceil((bx1 - bx0) / g.cell)) + 1;
  g.ny = static_cast<int>(std::ceil((by1 - by0) / g.cell)) + 1;
  std::vector<std::vector<int>> cells(static_cast<std::size_t>(g.nx) *
                                      static_cast<std::size_t>(g.ny));
  for (const Entry& e : entries) {
    const int i0 = static_cast<int>((e.x0 - g.x0) / g.cell),
              i1 = static_cast<int>((e.x1 - g.x0) / g.cell);
    const int j0 = static_cast<int>((e.y0 - g.y0) / g.cell),
              j1 = static_cast<int>((e.y1 - g.y0) / g.cell);
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i)
        cells[static_cast<std::size_t>(j) * g.nx + i].push_back(e.prim);
  }
  g.start.assign(cells.size() + 1, 0);
  for (std::size_t c = 0; c < cells.size(); ++c)
    g.start[c + 1] = g.start[c] + static_cast<int>(cells[c].size());
  g.items.reserve(static_cast<std::size_t>(g.start.back()));
  for (const std::vector<int>& c : cells) g.items.insert(g.items.end(), c.begin(), c.end());
}

float Renderer::sun_visibility(const Eigen::Vector3d& p) const {
  const ShadowGrid& g = shadow_;
  if (g.nx == 0) return 1.f;
  const Eigen::Vector3d& s = scene_.sun_dir;
  const Eigen::Vector3d q = p - s * (p.z() / s.z());
  const int i = static_cast<int>(std::floor((q.x() - g.x0) / g.cell));
  const int j = static_cast<int>(std::floor((q.y() - g.y0) / g.cell));
  if (i < 0 || j < 0 || i >= g.nx || j >= g.ny) return 1.f;
  const std::size_t c = static_cast<std::size_t>(j) * g.nx + i;
  const int n = g.start[c + 1] - g.start[c];
  if (n == 0) return 1.f;
  const Eigen::Vector3d o = p + s * 1e-3;  // off the surface itself
  Eigen::Vector3d inv;
  for (int a = 0; a < 3; ++a) inv[a] = 1.0 / (std::abs(s[a]) > 1e-15 ? s[a] : 1e-15);
  Hit h;
  return intersect(o, s, inv, g.items.data() + g.start[c], n, 0, g.all, h) ? 0.f : 1.f;
}

float Renderer::to_display(float linear) const {
  const float s = std::sqrt(std::clamp(linear, 0.f, 1.f)) * kLutSize;
  const int i = std::min(static_cast<int>(s), kLutSize - 1);
  const float f = s - static_cast<float>(i);
  return display_lut_[static_cast<std::size_t>(i)] * (1.f - f) +
         display_lut_[static_cast<std::size_t>(i + 1)] * f;
}

template <class Body>
void Renderer::for_rows(const Body& body) {
  // Rows are interleaved between the stripes (row v goes to stripe v % threads): the top of an
  // image (walls, sky) is much cheaper than the bottom (ground, obstacles), so halves would be
  // unbalanced.
  const int n = threads_;
  const int h = K_.height;
  auto run = [&](const cv::Range& range) {
    for (int s = range.start; s < range.end; ++s) {
      for (int v = s; v < h; v += n) body(v, rows_[static_cast<std::size_t>(s)]);
    }
  };
  if (n == 1) {
    run(cv::Range(0, 1));
  } else {
    cv::parallel_for_(cv::Range(0, n), run, n);
  }
}

void Renderer::cull(View& view) const {
  // Conservative screen rectangle of every primitive's bounding box: a primitive can only be hit by
  // the rays of pixels inside it. Boxes reaching behind the camera cover the whole image.
  const Eigen::Matrix3d Rt = view.R.transpose();
  const int w = K_.width, h = K_.height;
  for (std::size_t i = 0; i < scene_.prims.size(); ++i) {
    const Primitive& p = scene_.prims[i];
    ScreenRect r;
    double umin = kInf, umax = -kInf, vmin = kInf, vmax = -kInf;
    int behind = 0, front = 0;
    for (int c = 0; c < 8; ++c) {
      const Eigen::Vector3d corner((c & 1) ? p.box_hi.x() : p.box_lo.x(),
                                   (c & 2) ? p.box_hi.y() : p.box_lo.y(),
                                   (c & 4) ? p.box_hi.z() : p.box_lo.z());
      const Eigen::Vector3d x = Rt * (corner - view.o);
      if (x.z() < 0.02) {
        ++behind;
        continue;
      }
      ++front;
      const double u = K_.fx * x.x() / x.z() + K_.cx, v = K_.fy * x.y() / x.z() + K_.cy;
      umin = std::min(umin, u);
      umax = std::max(umax, u);
      vmin = std::min(vmin, v);
      vmax = std::max(vmax, v);
    }
    if (front == 0) {
      r = ScreenRect{};  // entirely behind the camera
    } else if (behind > 0) {
      r = ScreenRect{0, w - 1, 0, h - 1};
    } else {
      r.u0 = std::max(0, static_cast<int>(std::floor(umin)) - 2);
      r.u1 = std::min(w - 1, static_cast<int>(std::ceil(umax)) + 2);
      r.v0 = std::max(0, static_cast<int>(std::floor(vmin)) - 2);
      r.v1 = std::min(h - 1, static_cast<int>(std::ceil(vmax)) + 2);
      if (r.u0 > r.u1 || r.v0 > r.v1) r = ScreenRect{};
    }
    view.rects[i] = r;
  }
}

bool Renderer::intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d,
                         const Eigen::Vector3d& inv, const int* list, int n, int u,
                         const std::vector<ScreenRect>& rects, Hit& hit) const {
  double best = kInf;
  int best_prim = -1, best_face = 0;
  for (int k = 0; k < n; ++k) {
    const int i = list[k];
    const ScreenRect& sr = rects[static_cast<std::size_t>(i)];
    if (u < sr.u0 || u > sr.u1) continue;
    const Primitive& p = scene_.prims[static_cast<std::size_t>(i)];
    switch (p.shape) {
      case Shape::Rect: {
        const double den = p.n.dot(d);
        if (std::abs(den) < 1e-12) break;
        const double t = (p.c - p.n.dot(o)) / den;
        if (t <= kMinT || t >= best) break;
        const Eigen::Vector3d q = o + t * d - p.p0;
        const double a = q.dot(p.uh), b = q.dot(p.vh);
        if (a < 0.0 || a > p.ulen || b < 0.0 || b > p.vlen) break;
        best = t;
        best_prim = i;
        best_face = 0;
        break;
      }
      case Shape::Box: {
        // Slab test (Kay & Kajiya 1986).
        double tn = -kInf, tf = kInf;
        int axis = 0, side = 0;
        for (int a = 0; a < 3; ++a) {
          double t0 = (p.lo[a] - o[a]) * inv[a], t1 = (p.hi[a] - o[a]) * inv[a];
          int s = 0;  // entering through the lo face
          if (t0 > t1) {
            std::swap(t0, t1);
            s = 1;
          }
          if (t0 > tn) {
            tn = t0;
            axis = a;
            side = s;
          }
          tf = std::min(tf, t1);
        }
        if (tn <= tf && tn > kMinT && tn < best) {
          best = tn;
          best_prim = i;
          best_face = 2 * axis + side;
        }
        break;
      }
      case Shape::Cylinder: {
        const double ox = o.x() - p.lo.x(), oy = o.y() - p.lo.y();
        const double a = d.x() * d.x() + d.y() * d.y();
        const double b = ox * d.x() + oy * d.y();
        const double c = ox * ox + oy * oy - p.r * p.r;
        if (a > 1e-14) {
          const double disc = b * b - a * c;
          if (disc >= 0.0) {
            const double t = (-b - std::sqrt(disc)) / a;
            if (t > kMinT && t < best) {
              const double z = o.z() + t * d.z();
              if (z >= p.lo.z() && z <= p.hi.z()) {
                best = t;
                best_prim = i;
                best_face = 0;
              }
            }
          }
        }
        if (std::abs(d.z()) > 1e-12) {
          for (int cap = 1; cap <= 2; ++cap) {
            const double zc = cap == 1 ? p.hi.z() : p.lo.z();
            const double t = (zc - o.z()) / d.z();
            if (t <= kMinT || t >= best) continue;
            const double x = ox + t * d.x(), y = oy + t * d.y();
            if (x * x + y * y <= p.r * p.r) {
              best = t;
              best_prim = i;
              best_face = cap;
            }
          }
        }
        break;
      }
      case Shape::Sphere: {
        const Eigen::Vector3d oc = o - p.lo;
        const double a = d.squaredNorm(), b = oc.dot(d), c = oc.squaredNorm() - p.r * p.r;
        const double disc = b * b - a * c;
        if (disc < 0.0) break;
        const double t = (-b - std::sqrt(disc)) / a;
        if (t > kMinT && t < best) {
          best = t;
          best_prim = i;
          best_face = 0;
        }
        break;
      }
    }
  }
  if (best_prim < 0) return false;
  hit.t = best;
  hit.prim = best_prim;
  hit.face = best_face;
  return true;
}

Eigen::Vector3d Renderer::normal(const Hit& hit, const Eigen::Vector3d& p) const {
  const Primitive& q = scene_.prims[static_cast<std::size_t>(hit.prim)];
  switch (q.shape) {
    case Shape::Rect:
      return q.n;
    case Shape::Box: {
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      n[hit.face / 2] = (hit.face % 2 == 0) ? -1.0 : 1.0;
      return n;
    }
    case Shape::Cylinder:
      if (hit.face == 1) return Eigen::Vector3d::UnitZ();
      if (hit.face == 2) return -Eigen::Vector3d::UnitZ();
      return Eigen::Vector3d(p.x() - q.lo.x(), p.y() - q.lo.y(), 0.0) / q.r;
    case Shape::Sphere:
      return (p - q.lo) / q.r;
  }
  return Eigen::Vector3d::UnitZ();
}

Eigen::Vector3f Renderer::albedo(const Material& m, const Eigen::Vector3d& p,
                                 const Eigen::Vector3d& n, double footprint,
                                 double grain_footprint) const {
  double s = 0.0, t = 0.0;
  surface_coords(p, n, s, t);
  float lum = 1.f;
  for (int k = 0; k < 3; ++k) {
    if (m.amp[k] <= 0.f) continue;
    const float w = lod(m.scale[k], footprint);
    if (w <= 0.f) continue;
    lum +=
        m.amp[k] * w *
        value_noise(s / m.scale[k], t / m.scale[k], m.seed + 101u * static_cast<std::uint32_t>(k));
  }
  float scale = m.grain_scale;
  for (int k = 0; k < m.grain_octaves; ++k, scale *= 0.5f) {
    const float w = lod(scale, grain_footprint);
    if (w <= 0.f) break;  // every finer octave is faded out too
    lum += m.grain_amp * w *
           value_noise(s / scale, t / scale, m.seed + 977u + 131u * static_cast<std::uint32_t>(k));
  }
  Eigen::Vector3f col = m.albedo * lum;
  if (m.chroma_amp > 0.f) {
    const float w = lod(m.chroma_scale, footprint) * m.chroma_amp;
    if (w > 0.f) {
      const float cr = w * value_noise(s / m.chroma_scale, t / m.chroma_scale, m.seed + 7u);
      const float cb = w * value_noise(s / m.chroma_scale + 17.3, t / m.chroma_scale, m.seed + 13u);
      col.x() *= 1.f + cr;
      col.y() *= 1.f - 0.5f * (cr + cb);
      col.z() *= 1.f + cb;
    }
  }
  if (m.tile_u > 0.f) {
    const double fu = s / m.tile_u, fv = t / m.tile_v;
    const double iu = std::floor(fu), iv = std::floor(fv);
    const std::uint32_t h =
        hash2(static_cast<std::int32_t>(iu), static_cast<std::int32_t>(iv), m.seed ^ 0xa5a5a5u);
    col *= 1.f + m.tile_jitter * (static_cast<float>(h) * (2.f / 4294967296.f) - 1.f);
    const double du = std::min(fu - iu, 1.0 - (fu - iu)) * m.tile_u;
    const double dv = std::min(fv - iv, 1.0 - (fv - iv)) * m.tile_v;
    const bool joint = std::min(du, dv) < 0.5 * m.grout_w;
    // Far away the joints are thinner than a pixel: blend towards their area share instead of
    // sampling them (which would alias into moire).
    const float blend = std::clamp(static_cast<float>(footprint / (2.0 * m.grout_w)), 0.f, 1.f);
    const float share = std::min(1.f, m.grout_w * (1.f / m.tile_u + 1.f / m.tile_v));
    const Eigen::Vector3f sampled = joint ? m.grout : col;
    const Eigen::Vector3f average = col * (1.f - share) + m.grout * share;
    col = sampled * (1.f - blend) + average * blend;
  }
  return col;
}

float Renderer::ir_texture(const Material& m, const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                           double footprint) const {
  // The coarse luminance octaves only: in the IR image the projected dots dominate the fine
  // texture.
  double s = 0.0, t = 0.0;
  surface_coords(p, n, s, t);
  float lum = 1.f;
  for (int k = 0; k < 2; ++k) {
    if (m.amp[k] <= 0.f) continue;
    const float w = lod(m.scale[k], footprint);
    if (w > 0.f)
      lum += m.amp[k] * w *
             value_noise(s / m.scale[k], t / m.scale[k],
                         m.seed + 101u * static_cast<std::uint32_t>(k));
  }
  return lum;
}

Eigen::Vector3f Renderer::irradiance(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const {
  const float ao = ambient_occlusion(p, n);
  Eigen::Vector3f e = (scene_.ambient * ao) * scene_.ambient_color;
  if (scene_.outdoor) {
    const double c = n.dot(scene_.sun_dir);
    if (c > 0.0) e += scene_.light_color * (scene_.sun * static_cast<float>(c) * sun_visibility(p));
  }
  const double f2 = static_cast<double>(scene_.light_falloff) * scene_.light_falloff;
  float lights = 0.f;
  for (const PointLight& l : scene_.lights) {
    const Eigen::Vector3d to = l.pos - p;
    const double d2 = to.squaredNorm();
    const double c = n.dot(to) / std::sqrt(d2);
    if (c > 0.0 && light_visible(p, l.pos))
      lights += static_cast<float>(l.intensity * c / (1.0 + d2 / f2));
  }
  // The ceiling lights are wide sources: partly hidden by the same walls.
  return e + scene_.light_color * (lights * (0.5f + 0.5f * ao));
}

Eigen::Vector3f Renderer::sky(const Eigen::Vector3d& d) const {
  if (!scene_.outdoor) return {0.02f, 0.02f, 0.02f};
  const float e = static_cast<float>(std::clamp(d.z() / d.norm(), 0.0, 1.0));
  const float w = std::sqrt(e);
  return scene_.sky_horizon * (1.f - w) + scene_.sky_zenith * w;
}

bool Renderer::traversable(const Hit& hit, const Eigen::Vector3d& p,
                           const Eigen::Vector3d& cam) const {
  const Primitive& q = scene_.prims[static_cast<std::size_t>(hit.prim)];
  const bool ground =
      q.kind == Kind::Ground || (q.top_is_ground && q.shape == Shape::Box && hit.face == 5);
  if (!ground || q.level != 0) return false;
  const double dx = p.x() - cam.x(), dy = p.y() - cam.y();
  if (dx * dx + dy * dy > kGtHorizon * kGtHorizon) return false;
  for (int fi : scene_.footprints) {
    const Primitive& f = scene_.prims[static_cast<std::size_t>(fi)];
    if (f.box_hi.z() <= p.z() + 0.005 || f.box_lo.z() >= p.z() + kHeadClearance) continue;
    if (f.shape == Shape::Box) {
      if (p.x() >= f.lo.x() && p.x() <= f.hi.x() && p.y() >= f.lo.y() && p.y() <= f.hi.y())
        return false;
    } else {
      const double ex = p.x() - f.lo.x(), ey = p.y() - f.lo.y();
      if (ex * ex + ey * ey <= f.r * f.r) return false;
    }
  }
  return true;
}

float Renderer::dot_pattern(double xp, double yp) const {
  // Pseudo-random dots fixed in the projector image: cells of kDotCell px, a dot in a share of the
  // cells at a hashed position. The four cells nearest to the point are checked so dots near a
  // cell border are not cut.
  const double gx = xp / kDotCell, gy = yp / kDotCell;
  const double fx = std::floor(gx), fy = std::floor(gy);
  const auto ci = static_cast<std::int32_t>(fx), cj = static_cast<std::int32_t>(fy);
  const std::int32_t ni = (gx - fx < 0.5) ? ci - 1 : ci + 1;
  const std::int32_t nj = (gy - fy < 0.5) ? cj - 1 : cj + 1;
  const auto seed = static_cast<std::uint32_t>(mix64(opt_.seed ^ 0xd07d07ULL));
  const std::int32_t is[2] = {ci, ni}, js[2] = {cj, nj};
  double best = 1e9;
  for (std::int32_t i : is) {
    for (std::int32_t j : js) {
      const std::uint32_t h = hash2(i, j, seed);
      if ((h & 1023u) >= static_cast<std::uint32_t>(kDotProbability * 1024)) continue;
      const double ox = 0.2 + 0.6 * static_cast<double>((h >> 10) & 1023u) / 1023.0;
      const double oy = 0.2 + 0.6 * static_cast<double>((h >> 20) & 1023u) / 1023.0;
      const double dx = (gx - (i + ox)) * kDotCell, dy = (gy - (j + oy)) * kDotCell;
      best = std::min(best, dx * dx + dy * dy);
    }
  }
  if (best > 9.0 * kDotSigma * kDotSigma) return 0.f;
  return static_cast<float>(std::exp(-best / (2.0 * kDotSigma * kDotSigma)));
}

void Renderer::cast_row(const View& view, int v, Row& row, std::vector<Hit>& hits) const {
  row.list.clear();
  for (std::size_t i = 0; i < view.rects.size(); ++i) {
    const ScreenRect& r = view.rects[i];
    if (v >= r.v0 && v <= r.v1 && r.u0 <= r.u1) row.list.push_back(static_cast<int>(i));
  }
  // Ray of pixel (u, v): R * ((u - cx) / fx, (v - cy) / fy, 1); its parameter is the depth z.
  const Eigen::Vector3d d0 = view.R * Eigen::Vector3d(-K_.cx / K_.fx, (v - K_.cy) / K_.fy, 1.0);
  const Eigen::Vector3d du = view.R.col(0) / K_.fx;
  const int n = static_cast<int>(row.list.size());
  for (int u = 0; u < K_.width; ++u) {
    const Eigen::Vector3d d = d0 + u * du;
    Eigen::Vector3d inv;
    for (int a = 0; a < 3; ++a) inv[a] = 1.0 / (std::abs(d[a]) > 1e-15 ? d[a] : 1e-15);
    Hit& h = hits[static_cast<std::size_t>(u)];
    if (!intersect(view.o, d, inv, row.list.data(), n, u, view.rects, h)) {
      h.t = 0.0;
      h.prim = -1;
    }
  }
}

// Visibility from a second centre displaced by `b` metres along the camera's x axis (same
// orientation, so its epipolar lines are the image rows). A point at column u and depth z is hidden
// from it iff some pixel of the same row between u and the far side has q' = fx*b/z' - u' beyond
// q(u): the segment from the second centre to the point projects onto the row, and an occluder
// must sit on it. One scan per row instead of a shadow ray per pixel.
static void shadow_scan(const std::vector<Hit>& hits, double fx_b,
                        std::vector<std::uint8_t>& hidden) {
  const int w = static_cast<int>(hits.size());
  if (fx_b > 0.0) {
    double run = -kInf;
    for (int u = w - 1; u >= 0; --u) {
      const double t = hits[static_cast<std::size_t>(u)].t;
      const double q = (t > 0.0 ? fx_b / t : 0.0) - u;
      hidden[static_cast<std::size_t>(u)] = run > q + kShadowEps ? 1 : 0;
      run = std::max(run, q);
    }
  } else {
    double run = kInf;
    for (int u = 0; u < w; ++u) {
      const double t = hits[static_cast<std::size_t>(u)].t;
      const double q = (t > 0.0 ? fx_b / t : 0.0) - u;
      hidden[static_cast<std::size_t>(u)] = run < q - kShadowEps ? 1 : 0;
      run = std::min(run, q);
    }
  }
}

void Renderer::color_row(const View& view, int v, std::size_t frame, Row& row, cv::Mat& color,
                         cv::Mat& depth, cv::Mat& gt_depth, cv::Mat& gt_mask) const {
  std::vector<Hit>& hits = row.hit[0];
  cast_row(view, v, row, hits);
  const int w = K_.width;
  auto* c_row = color.ptr<cv::Vec3b>(v);
  auto* d_row = depth.ptr<float>(v);
  auto* g_row = gt_depth.ptr<float>(v);
  auto* m_row = gt_mask.ptr<std::uint8_t>(v);
  const std::uint64_t k_color = stream_key(opt_.seed, frame, kColorNoise);
  const Eigen::Vector3d d0 = view.R * Eigen::Vector3d(-K_.cx / K_.fx, (v - K_.cy) / K_.fy, 1.0);
  const Eigen::Vector3d du = view.R.col(0) / K_.fx;
  const double r2max = K_.cx * K_.cx + K_.cy * K_.cy;
  // SimOptions::light: a dimmer scene at the camera's highest gain (noise amplified with it).
  const auto light = static_cast<float>(opt_.light);
  const float color_noise = kColorNoiseDn / std::sqrt(light);
  const double dyv = v - K_.cy;

  for (int u = 0; u < w; ++u) {
    const Hit& h = hits[static_cast<std::size_t>(u)];
    const Eigen::Vector3d d = d0 + u * du;
    Eigen::Vector3f radiance;
    row.drop[static_cast<std::size_t>(u)] = 0.f;
    if (h.prim < 0) {
      radiance = sky(d);
      g_row[u] = 0.f;
      m_row[u] = 0;
    } else {
      const Primitive& p = scene_.prims[static_cast<std::size_t>(h.prim)];
      const Material& m = scene_.materials[static_cast<std::size_t>(p.material)];
      const Eigen::Vector3d x = view.o + h.t * d;
      Eigen::Vector3d n = normal(h, x);
      const double len = d.norm();
      double cos_inc = n.dot(d) / len;
      if (cos_inc > 0.0) n = -n;  // two-sided rectangles: face the viewer
      cos_inc = std::abs(cos_inc);
      const double footprint = h.t * len / (K_.fx * std::max(cos_inc, 0.2));
      radiance = albedo(m, x, n, footprint, grain_footprint_of(h.t * len, K_.fx, cos_inc))
                     .cwiseProduct(irradiance(x, n));
      g_row[u] = static_cast<float>(h.t);
      m_row[u] = traversable(h, x, view.o) ? 255 : 0;
      // Material part of the structured-light dropout: grazing incidence, dark (in IR) and shiny
      // surfaces return too little of the pattern.
      const SimDepthModel& dm = opt_.depth_model;
      float drop = m.specular;
      if (cos_inc < dm.grazing_cos)
        drop += static_cast<float>((dm.grazing_cos - cos_inc) / dm.grazing_cos);
      if (m.ir_albedo < 0.2f) drop += (0.2f - m.ir_albedo) * 4.f;
      // SimOptions::sun_washout: sunlight drowns the projected pattern on sunlit surfaces.
      if (scene_.outdoor && opt_.sun_washout > 0.0 && scene_.sun > 0.f) {
        const double c_sun = n.dot(scene_.sun_dir);
        if (c_sun > 0.0)
          drop +=
              static_cast<float>(opt_.sun_washout * std::min(1.0, 1.5 * c_sun) * sun_visibility(x));
      }
      row.drop[static_cast<std::size_t>(u)] = drop;
    }
    // Exposure with vignetting (cos^4-like fall-off approximated by 1 - 0.2 r^2).
    const double dxu = u - K_.cx;
    const float gain =
        scene_.exposure * light * static_cast<float>(1.0 - 0.2 * (dxu * dxu + dyv * dyv) / r2max);
    const std::uint64_t hn = mix64(k_color + static_cast<std::uint64_t>(v * w + u));
    const float n0 = fast_gaussian(hn), n1 = fast_gaussian(mix64(hn + 1)),
                n2 = fast_gaussian(mix64(hn + 2));
    c_row[u] = cv::Vec3b(clamp_u8(to_display(radiance.z() * gain) + color_noise * n2),
                         clamp_u8(to_display(radiance.y() * gain) + color_noise * n1),
                         clamp_u8(to_display(radiance.x() * gain) + color_noise * n0));
  }

  // Depth: structured light, measured in the left IR camera with the pattern of the projector and
  // registered to colour. A pixel needs both to see its point.
  const SimDepthModel& dm = opt_.depth_model;
  const double zmin = scene_.outdoor ? dm.outdoor_min_range_m : dm.min_range_m;
  const double zmax = scene_.outdoor ? dm.outdoor_max_range_m : dm.max_range_m;
  if (!opt_.depth_noise) {
    for (int u = 0; u < w; ++u) {
      const double z = hits[static_cast<std::size_t>(u)].t;
      d_row[u] = (z >= zmin && z <= zmax) ? static_cast<float>(z) : 0.f;
    }
    return;
  }
  shadow_scan(hits, K_.fx * kProjectorX, row.hidden_a);
  shadow_scan(hits, K_.fx * kLeftIrX, row.hidden_b);
  const std::uint64_t k_drop = stream_key(opt_.seed, frame, kDepthDrop);
  const std::uint64_t k_noise = stream_key(opt_.seed, frame, kDepthNoise);
  const std::uint64_t k_holes = stream_key(opt_.seed, frame, kHoles);
  const double fb = K_.fx * kBaseline;
  // Blob holes: each kHoleCell^2 cell holds a disc of radius 2..6 px with probability p_cell;
  // E[area] = pi * E[r^2] = pi * 52/3 px^2.
  const double p_cell = std::min(1.0, dm.blob_holes * kHoleCell * kHoleCell / (M_PI * 52.0 / 3.0));
  const int cell_v = v / kHoleCell;
  for (int u = 0; u < w; ++u) {
    const auto su = static_cast<std::size_t>(u);
    const double z = hits[su].t;
    d_row[u] = 0.f;
    if (!(z >= zmin && z <= zmax)) continue;
    if (row.hidden_a[su] || row.hidden_b[su]) continue;
    const int cu = u / kHoleCell;
    const std::uint64_t cell =
        static_cast<std::uint64_t>(cell_v) * 4096u + static_cast<std::uint64_t>(cu);
    if (uniform(k_holes, 4 * cell) < p_cell) {
      const double r = 2.0 + 4.0 * uniform(k_holes, 4 * cell + 1);
      const double hx = cu * kHoleCell + r + (kHoleCell - 2.0 * r) * uniform(k_holes, 4 * cell + 2);
      const double hy =
          cell_v * kHoleCell + r + (kHoleCell - 2.0 * r) * uniform(k_holes, 4 * cell + 3);
      if ((u - hx) * (u - hx) + (v - hy) * (v - hy) < r * r) continue;
    }
    double p = dm.random_dropout + row.drop[su];
    const double rel = (z - zmin) / (zmax - zmin);
    p += dm.range_dropout * rel * rel;
    if (scene_.outdoor) p += dm.outdoor_dropout;
    const double zl = u > 0 ? hits[su - 1].t : z, zr = u + 1 < w ? hits[su + 1].t : z;
    if (std::abs(zl - z) > kEdgeJump * z || std::abs(zr - z) > kEdgeJump * z) p += dm.edge_dropout;
    const auto idx = static_cast<std::uint64_t>(v * w + u);
    if (uniform(k_drop, idx) < p) continue;
    // Noise in depth (sigma_z = k z^2), then the sensor's disparity quantisation, then mm storage.
    const double zn = z + dm.sigma_z_coeff * z * z * gaussian(k_noise, idx);
    if (zn <= 0.0) continue;
    const double disp = std::round(fb / zn / dm.disparity_step_px) * dm.disparity_step_px;
    if (disp <= 0.0) continue;
    const double measured = std::round(fb / disp * 1000.0) * 0.001;
    // The sensor reports only what it measures inside its range.
    if (measured >= zmin && measured <= zmax) d_row[u] = static_cast<float>(measured);
  }
}

void Renderer::stereo_row(const View& left, const View& right, const View& projector, int v,
                          std::size_t frame, Row& row, cv::Mat& ir_left, cv::Mat& ir_right,
                          cv::Mat& gt_disparity) const {
  const auto light = static_cast<float>(opt_.light);
  const int w = K_.width;
  cast_row(left, v, row, row.hit[0]);
  cast_row(right, v, row, row.hit[1]);
  auto* disp_row = gt_disparity.ptr<float>(v);
  for (int u = 0; u < w; ++u) {
    const double t = row.hit[0][static_cast<std::size_t>(u)].t;
    disp_row[u] = t > 0.0 ? static_cast<float>(K_.fx * kBaseline / t) : 0.f;
  }
  const bool active = !opt_.passive_stereo;
  if (active) {
    shadow_scan(row.hit[0], K_.fx * (kProjectorX - kLeftIrX), row.hidden_a);
    shadow_scan(row.hit[1], K_.fx * (kProjectorX - (kLeftIrX + kBaseline)), row.hidden_b);
  }
  const Eigen::Matrix3d Rt = projector.R.transpose();
  for (int c = 0; c < 2; ++c) {
    const View& view = c == 0 ? left : right;
    const std::vector<Hit>& hits = row.hit[c];
    const std::vector<std::uint8_t>& hidden = c == 0 ? row.hidden_a : row.hidden_b;
    auto* out = (c == 0 ? ir_left : ir_right).ptr<std::uint8_t>(v);
    const std::uint64_t key = stream_key(opt_.seed, frame, c == 0 ? kIrLeft : kIrRight);
    const Eigen::Vector3d d0 = view.R * Eigen::Vector3d(-K_.cx / K_.fx, (v - K_.cy) / K_.fy, 1.0);
    const Eigen::Vector3d du = view.R.col(0) / K_.fx;
    for (int u = 0; u < w; ++u) {
      const auto su = static_cast<std::size_t>(u);
      const Hit& h = hits[su];
      const Eigen::Vector3d d = d0 + u * du;
      float value = 0.f;
      if (h.prim < 0) {
        if (active) {
          value = scene_.outdoor ? 0.6f * kIrTargetOutdoor : 2.f;
        } else {
          const Eigen::Vector3f s = sky(d) * (scene_.exposure * light);
          value =
              0.299f * to_display(s.x()) + 0.587f * to_display(s.y()) + 0.114f * to_display(s.z());
        }
      } else {
        const Primitive& p = scene_.prims[static_cast<std::size_t>(h.prim)];
        const Material& m = scene_.materials[static_cast<std::size_t>(p.material)];
        const Eigen::Vector3d x = view.o + h.t * d;
        Eigen::Vector3d n = normal(h, x);
        const double len = d.norm();
        const double cos_view = n.dot(d) / len;
        if (cos_view > 0.0) n = -n;
        const double footprint = h.t * len / (K_.fx * std::max(std::abs(cos_view), 0.2));
        if (active) {
          // Near-infrared: ambient (sunlight outdoors) on the surface's texture plus the projected
          // dots, falling off with the square of the projector distance.
          const float texture = ir_texture(m, x, n, footprint);
          float e = scene_.ir_ambient * light;
          if (scene_.outdoor) {
            const double c_sun = n.dot(scene_.sun_dir);
            e *= 0.4f + (c_sun > 0.0 ? static_cast<float>(c_sun) * sun_visibility(x) : 0.f);
          }
          if (!hidden[su]) {
            const Eigen::Vector3d to = x - projector.o;
            const double dist2 = std::max(to.squaredNorm(), 0.09);
            const double cos_p = std::abs(n.dot(to)) / std::sqrt(dist2);
            const Eigen::Vector3d xp = Rt * to;
            if (xp.z() > 1e-6) {
              const float dot =
                  dot_pattern(K_.fx * xp.x() / xp.z() + K_.cx, K_.fy * xp.y() / xp.z() + K_.cy);
              e += kProjectorPower * static_cast<float>(cos_p / dist2) * dot;
            }
          }
          value = ir_gain_ * m.ir_albedo * texture * e;
        } else {
          const Eigen::Vector3f s =
              albedo(m, x, n, footprint, grain_footprint_of(h.t * len, K_.fx, std::abs(cos_view)))
                  .cwiseProduct(irradiance(x, n)) *
              (scene_.exposure * light);
          value =
              0.299f * to_display(s.x()) + 0.587f * to_display(s.y()) + 0.114f * to_display(s.z());
        }
      }
      out[u] = clamp_u8(
          value + kIrNoiseDn * fast_gaussian(mix64(key + static_cast<std::uint64_t>(v * w + u))));
    }
  }
}

void Renderer::render_color(const SimPose& pose, std::size_t frame, cv::Mat& color, cv::Mat& depth,
                            cv::Mat& gt_depth, cv::Mat& gt_mask) {
  color.create(K_.height, K_.width, CV_8UC3);
  depth.create(K_.height, K_.width, CV_32FC1);
  gt_depth.create(K_.height, K_.width, CV_32FC1);
  gt_mask.create(K_.height, K_.width, CV_8UC1);
  View& view = views_[0];
  view.o = pose.position;
  view.R = pose.R_world_camera;
  cull(view);
  for_rows(
      [&](int v, Row& row) { color_row(view, v, frame, row, color, depth, gt_depth, gt_mask); });
}

void Renderer::render_stereo(const SimPose& pose, std::size_t frame, cv::Mat& left, cv::Mat& right,
                             cv::Mat& gt_disparity) {
  left.create(K_.height, K_.width, CV_8UC1);
  right.create(K_.height, K_.width, CV_8UC1);
  gt_disparity.create(K_.height, K_.width, CV_32FC1);
  const double offsets[3] = {kLeftIrX, kLeftIrX + kBaseline, kProjectorX};
  for (int i = 0; i < 3; ++i) {
    View& view = views_[i + 1];
    view.R = pose.R_world_camera;
    view.o = pose.position + pose.R_world_camera.col(0) * offsets[i];
    if (i < 2) cull(view);
  }
  for_rows([&](int v, Row& row) {
    stereo_row(views_[1], views_[2], views_[3], v, frame, row, left, right, gt_disparity);
  });
}

}  // namespace trav::sim
