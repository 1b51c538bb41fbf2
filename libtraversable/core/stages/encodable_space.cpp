#include "traversable/encodable_space.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/LU>

#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = 180.0 / kPi;
constexpr float kNone = VirtualScan::kNone;

std::string str(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// The view of one vertical half-plane (a bearing): the depression-angle interval [theta_min,
// theta_max] (radians, positive below the horizontal) of its rays that cross the image, and the two
// dot products that turn (x, delta) into depth along the optical axis.
struct HalfPlane {
  bool any = false;  // some ray of the half-plane crosses the image
  double theta_min = 0.0, theta_max = 0.0;
  double tan_min = 0.0, tan_max = 0.0;
  double fa = 0.0;  // forward direction . optical axis
  double ua = 0.0;  // up . optical axis
};

class View {
 public:
  View(const CameraIntrinsics& K, const Eigen::Matrix3d& R, double bearing_rad)
      : K_(K), Rt_(R.transpose()), f_(std::sin(bearing_rad), std::cos(bearing_rad), 0.0) {}

  // Ray of depression theta in the half-plane, inside the image (pixel-edge convention)?
  bool inside(double theta) const {
    const Eigen::Vector3d d = std::cos(theta) * f_ - std::sin(theta) * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d c = Rt_ * d;
    if (!(c.z() > 1e-9)) return false;
    const double u = K_.fx * c.x() / c.z() + K_.cx;
    const double v = K_.fy * c.y() / c.z() + K_.cy;
    return u >= -0.5 && u <= K_.width - 0.5 && v >= -0.5 && v <= K_.height - 0.5;
  }

  HalfPlane solve(const Eigen::Matrix3d& R) const {
    HalfPlane h;
    const Eigen::Vector3d a = R.col(2);
    h.fa = f_.dot(a);
    h.ua = a.z();
    // A starting ray inside the image: the optical axis' own depression first (the image centre for
    // bearing 0), else a coarse scan. The inside set is an interval, so bisection finds its ends.
    constexpr double kLimit = 89.99 / kDeg;
    double start = std::asin(std::clamp(-a.z(), -1.0, 1.0));
    if (!inside(start)) {
      bool found = false;
      for (double t = -kLimit; t <= kLimit; t += 0.25 / kDeg) {
        if (inside(t)) {
          start = t;
          found = true;
          break;
        }
      }
      if (!found) return h;
    }
    h.any = true;
    h.theta_max = edge(start, kLimit);
    h.theta_min = edge(start, -kLimit);
    h.tan_max = std::tan(h.theta_max);
    h.tan_min = std::tan(h.theta_min);
    return h;
  }

 private:
  // The last inside angle between `in` (inside) and `out` (the limit), by bisection to ~2e-7 rad
  // (0.02 mm at 100 m; each step costs a sin and a cos).
  double edge(double in, double out) const {
    if (inside(out)) return out;
    for (int i = 0; i < 23; ++i) {
      const double mid = 0.5 * (in + out);
      (inside(mid) ? in : out) = mid;
    }
    return in;
  }

  const CameraIntrinsics& K_;
  Eigen::Matrix3d Rt_;
  Eigen::Vector3d f_;
};

// The horizontal distances x > 0 at which a point `delta` metres above the camera (negative below)
// is seen at this bearing: [lo, hi], empty when lo > hi.
struct Interval {
  double lo = 0.0, hi = std::numeric_limits<double>::infinity();
  bool empty() const { return !(lo <= hi); }
};

Interval visible(const HalfPlane& h, double delta, const std::array<double, 2>& range) {
  Interval iv;
  iv.lo = 1e-6;
  if (!h.any) return {1.0, 0.0};
  // Field of view: depression theta = atan2(-delta, x) inside [theta_min, theta_max].
  if (delta < 0.0) {  // below the camera: theta falls from 90 deg (x -> 0) to 0 (x -> inf)
    if (h.theta_max <= 0.0) return {1.0, 0.0};
    iv.lo = std::max(iv.lo, -delta / h.tan_max);
    if (h.theta_min > 0.0) iv.hi = std::min(iv.hi, -delta / h.tan_min);
  } else if (delta > 0.0) {  // above: theta rises from -90 deg to 0
    if (h.theta_min >= 0.0) return {1.0, 0.0};
    iv.lo = std::max(iv.lo, delta / -h.tan_min);
    if (h.theta_max < 0.0) iv.hi = std::min(iv.hi, delta / -h.tan_max);
  } else if (!(h.theta_min <= 0.0 && h.theta_max >= 0.0)) {
    return {1.0, 0.0};
  }
  // Depth along the optical axis z = x fa + delta ua inside the range.
  if (h.fa > 1e-9) {
    iv.lo = std::max(iv.lo, (range[0] - delta * h.ua) / h.fa);
    iv.hi = std::min(iv.hi, (range[1] - delta * h.ua) / h.fa);
  } else {
    const double z = delta * h.ua;  // the same depth at every x (looking straight down or sideways)
    if (!(z >= range[0] && z <= range[1])) return {1.0, 0.0};
  }
  return iv;
}

bool usable_attitude(const Eigen::Matrix3f& R, float h) {
  if (!R.allFinite() || !(h > 0.f) || !std::isfinite(h)) return false;
  return (R.transpose() * R - Eigen::Matrix3f::Identity()).cwiseAbs().maxCoeff() < 1e-3f &&
         R.determinant() > 0.f;
}

float to_float(double v) { return std::isfinite(v) ? static_cast<float>(v) : kNone; }

}  // namespace

std::vector<std::string> EncodableSpace::Params::validate() const {
  std::vector<std::string> problems;
  const std::string p = "EncodableSpace::Params::";
  if (!(body_min_height_m > 0.f && body_min_height_m <= 1.f))
    problems.push_back(p + "body_min_height_m = " + str(body_min_height_m) +
                       ": must be in (0, 1] m");
  if (!(body_above_camera_m >= 0.f && body_above_camera_m <= 1.f))
    problems.push_back(p + "body_above_camera_m = " + str(body_above_camera_m) +
                       ": must be in [0, 1] m");
  if (!(head_band_m > 0.f && head_band_m <= 1.f))
    problems.push_back(p + "head_band_m = " + str(head_band_m) + ": must be in (0, 1] m");
  return problems;
}

EncodableSpace::EncodableSpace() : EncodableSpace(Params{}) {}

EncodableSpace::EncodableSpace(Params params) : params_(params) {
  throw_if_problems("EncodableSpace", params_.validate());
}

float EncodableSpace::tilt_deg(const Eigen::Matrix3f& R) {
  if (!R.allFinite()) return std::numeric_limits<float>::quiet_NaN();
  return static_cast<float>(std::asin(std::clamp(-static_cast<double>(R(2, 2)), -1.0, 1.0)) * kDeg);
}

float EncodableSpace::roll_deg(const Eigen::Matrix3f& R) {
  if (!R.allFinite()) return std::numeric_limits<float>::quiet_NaN();
  // R = Yaw * Pitch(tilt) * Rz(roll) (yaw about world up, the pitch about the camera's x, the roll
  // about the optical axis): the camera's x and y axes then have world-up components
  // -sin(roll) cos(tilt) and -cos(roll) cos(tilt).
  return static_cast<float>(
      std::atan2(-static_cast<double>(R(2, 0)), -static_cast<double>(R(2, 1))) * kDeg);
}

float EncodableSpace::ground_near_m(const CameraIntrinsics& K, const std::array<double, 2>& range_m,
                                    const Eigen::Matrix3f& R_world_camera, float camera_height_m,
                                    float bearing_deg) {
  if (!usable_attitude(R_world_camera, camera_height_m)) return kNone;
  const Eigen::Matrix3d R = R_world_camera.cast<double>();
  const HalfPlane hp = View(K, R, bearing_deg / kDeg).solve(R);
  const Interval g = visible(hp, -static_cast<double>(camera_height_m), range_m);
  return g.empty() ? kNone : to_float(g.lo);
}

EncodableLimits EncodableSpace::operator()(const CameraIntrinsics& K,
                                           const std::array<double, 2>& range_m,
                                           const Eigen::Matrix3f& R_world_camera,
                                           float camera_height_m, float bearing_deg) const {
  EncodableLimits out;
  if (!usable_attitude(R_world_camera, camera_height_m)) return out;
  out.known = true;
  out.tilt_deg = tilt_deg(R_world_camera);
  out.roll_deg = roll_deg(R_world_camera);
  out.camera_height_m = camera_height_m;

  const Eigen::Matrix3d R = R_world_camera.cast<double>();
  const HalfPlane hp = View(K, R, bearing_deg / kDeg).solve(R);
  const double h = camera_height_m;

  const Interval ground = visible(hp, -h, range_m);
  out.d1_m = ground.empty() ? kNone : to_float(ground.lo);

  // d2: the farthest point of the body band [body_min, h + above] seen, sampled every centimetre
  // (the band's visible intervals change smoothly with height; 1 cm is far below what matters).
  double far = 0.0;
  const double lo_delta = params_.body_min_height_m - h;
  const double hi_delta = params_.body_above_camera_m;
  const int n_body = std::max(2, static_cast<int>(std::ceil((hi_delta - lo_delta) / 0.01)) + 1);
  for (int i = 0; i < n_body; ++i) {
    const double delta = lo_delta + (hi_delta - lo_delta) * i / (n_body - 1);
    const Interval iv = visible(hp, delta, range_m);
    if (!iv.empty()) far = std::max(far, iv.hi);
  }
  out.d2_m = far > 0.0 ? to_float(std::min(far, range_m[1])) : kNone;

  // head_min: the nearest point of the head band seen, never nearer than the range minimum.
  double near = std::numeric_limits<double>::infinity();
  const double band = params_.head_band_m;
  const int n_head = std::max(2, static_cast<int>(std::ceil(2.0 * band / 0.01)) + 1);
  for (int i = 0; i < n_head; ++i) {
    const double delta = -band + 2.0 * band * i / (n_head - 1);
    const Interval iv = visible(hp, delta, range_m);
    if (!iv.empty()) near = std::min(near, iv.lo);
  }
  out.head_min_m = std::isfinite(near) ? to_float(std::max(near, range_m[0])) : kNone;
  return out;
}

EncodableLimits EncodableSpace::from_vfov(double vfov_deg, const std::array<double, 2>& range_m,
                                          double camera_height_m, double tilt_deg_down) const {
  if (!(vfov_deg > 0.0 && vfov_deg < 180.0))
    throw ConfigError("EncodableSpace::from_vfov: vfov_deg = " + str(vfov_deg) +
                      ": must be in (0, 180)");
  CameraIntrinsics K;
  K.width = 640;
  K.height = 480;
  K.fy = 240.0 / std::tan(0.5 * vfov_deg / kDeg);  // the pixel edges at +-240 px span the VFOV
  K.fx = K.fy;
  K.cx = 319.5;
  K.cy = 239.5;
  const double t = tilt_deg_down / kDeg;
  Eigen::Matrix3f R;
  // Columns: camera x, y (down), z (optical axis) in the world (z up, y forward).
  R.col(0) = Eigen::Vector3f(1.f, 0.f, 0.f);
  R.col(1) = Eigen::Vector3d(0.0, -std::sin(t), -std::cos(t)).cast<float>();
  R.col(2) = Eigen::Vector3d(0.0, std::cos(t), -std::sin(t)).cast<float>();
  return (*this)(K, range_m, R, static_cast<float>(camera_height_m), 0.f);
}

double EncodableSpace::recommended_tilt_deg(const std::vector<double>& vfovs_deg) {
  if (vfovs_deg.empty())
    throw ConfigError("EncodableSpace::recommended_tilt_deg: no sensor field of view given");
  double tilt = 90.0;
  for (double v : vfovs_deg) {
    if (!(v > 0.0 && v < 180.0))
      throw ConfigError("EncodableSpace::recommended_tilt_deg: vfov_deg = " + str(v) +
                        ": must be in (0, 180)");
    tilt = std::min(tilt, 0.5 * v);
  }
  return tilt;
}

double EncodableSpace::camera_height_for_user(double user_height_m) {
  if (!(user_height_m >= 0.5 && user_height_m <= 2.5))
    throw ConfigError("EncodableSpace::camera_height_for_user: user_height_m = " +
                      str(user_height_m) + ": must be in [0.5, 2.5] m");
  return 0.936 * user_height_m;
}

}  // namespace trav
