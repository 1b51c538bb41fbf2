#include "traversable/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <Eigen/Geometry>

#include "sim/sim_noise.hpp"
#include "sim/sim_render.hpp"
#include "sim/sim_scene.hpp"
#include "sim/sim_truth.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr Timestamp kStart = kNanosPerSecond;  // first frame at 1 s
constexpr double kDeg = M_PI / 180.0;
constexpr double kWalkSpeed = 1.0;        // m/s
constexpr double kStepHz = 1.8;           // steps per second (vertical bob frequency)
constexpr double kBob = 0.015;            // m, vertical head bob amplitude
constexpr double kSway = 0.01;            // m, lateral sway amplitude (at half the step frequency)
constexpr double kRollDeg = 3.0;          // head roll amplitude (half the step frequency)
constexpr double kPitchBobDeg = 2.0;      // head pitch amplitude (step frequency)
constexpr double kYawSwayDeg = 1.5;       // head yaw amplitude (half the step frequency)
constexpr double kSlowPitchPeriod = 7.0;  // s
// IMU noise (MEMS class, e.g. MPU-6050 at 200 Hz).
constexpr double kAccelNoise = 0.03;  // m/s^2 per sample, white
constexpr double kAccelBias = 0.03;   // m/s^2, per-axis constant bias, up to
constexpr double kGyroNoise = 0.003;  // rad/s per sample, white
constexpr double kGyroBias = 0.005;   // rad/s, per-axis constant bias, up to

Calibration sim_calibration() {
  Calibration c;
  CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = 575.0;
  k.fy = 575.0;
  k.cx = 319.5;
  k.cy = 239.5;
  c.color = k;
  c.depth.scale = 0.001;
  c.depth.registered_to_color = true;
  c.stereo.present = true;
  c.stereo.baseline = sim::kBaseline;
  c.stereo.rectified = k;
  c.stereo.T_color_left = Eigen::Matrix4d::Identity();
  c.stereo.T_color_left(0, 3) = sim::kLeftIrX;
  c.R_camera_imu = Eigen::Matrix3d::Identity();
  c.camera_height = 1.5;
  return c;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

std::vector<std::string> validate_options(const SimOptions& o) {
  std::vector<std::string> p;
  auto num = [](double x) {
    std::ostringstream os;
    os << x;
    return os.str();
  };
  if (o.frames < 1)
    p.push_back("SimOptions::frames = " + std::to_string(o.frames) + ": must be >= 1");
  if (!(o.fps > 0.0 && o.fps <= 1000.0))
    p.push_back("SimOptions::fps = " + num(o.fps) + ": must be in (0, 1000]");
  if (!(o.imu_rate_hz >= o.fps && o.imu_rate_hz <= 10000.0))
    p.push_back("SimOptions::imu_rate_hz = " + num(o.imu_rate_hz) + ": must be in [fps, 10000]");
  if (!(o.scan_bin_deg > 0.0 && o.scan_bin_deg <= 30.0))
    p.push_back("SimOptions::scan_bin_deg = " + num(o.scan_bin_deg) + ": must be in (0, 30]");
  if (!(o.d2_truth_m > 0.0 && o.d2_truth_m <= 100.0))
    p.push_back("SimOptions::d2_truth_m = " + num(o.d2_truth_m) + ": must be in (0, 100]");
  if (!(o.light > 0.0 && o.light <= 1.0))
    p.push_back("SimOptions::light = " + num(o.light) + ": must be in (0, 1]");
  if (!(o.sun_washout >= 0.0 && o.sun_washout <= 1.0))
    p.push_back("SimOptions::sun_washout = " + num(o.sun_washout) + ": must be in [0, 1]");
  if (o.num_threads < 1 || o.num_threads > 16)
    p.push_back("SimOptions::num_threads = " + std::to_string(o.num_threads) +
                ": must be in [1, 16]");
  const SimDepthModel& m = o.depth_model;
  const std::string dm = "SimOptions::depth_model.";
  if (!(m.min_range_m > 0.0 && m.max_range_m > m.min_range_m))
    p.push_back(dm + "min_range_m/max_range_m = " + num(m.min_range_m) + "/" + num(m.max_range_m) +
                ": must be 0 < min < max");
  if (!(m.outdoor_min_range_m > 0.0 && m.outdoor_max_range_m > m.outdoor_min_range_m))
    p.push_back(dm + "outdoor_min_range_m/outdoor_max_range_m = " + num(m.outdoor_min_range_m) +
                "/" + num(m.outdoor_max_range_m) + ": must be 0 < min < max");
  if (!(m.sigma_z_coeff >= 0.0))
    p.push_back(dm + "sigma_z_coeff = " + num(m.sigma_z_coeff) + ": must be >= 0");
  if (!(m.disparity_step_px > 0.0))
    p.push_back(dm + "disparity_step_px = " + num(m.disparity_step_px) + ": must be > 0");
  auto prob = [&](const char* name, double x, double hi) {
    if (!(x >= 0.0 && x <= hi))
      p.push_back(dm + name + " = " + num(x) + ": must be in [0, " + num(hi) + "]");
  };
  prob("random_dropout", m.random_dropout, 1.0);
  prob("blob_holes", m.blob_holes, 0.3);
  prob("range_dropout", m.range_dropout, 1.0);
  prob("outdoor_dropout", m.outdoor_dropout, 1.0);
  prob("edge_dropout", m.edge_dropout, 1.0);
  if (!(m.grazing_cos >= 0.0 && m.grazing_cos < 1.0))
    p.push_back(dm + "grazing_cos = " + num(m.grazing_cos) + ": must be in [0, 1)");
  return p;
}

}  // namespace

std::vector<std::string> sim_scene_names() { return sim::scene_names(); }

std::optional<SimSceneInfo> sim_scene_info(const std::string& name) {
  // The scene builders are the one place a scene's facts live; building one is a few hundred
  // primitives, no rendering.
  sim::Scene scene;
  if (!sim::build_scene(name, scene)) return std::nullopt;
  return SimSceneInfo{name, scene.outdoor};
}

struct SimSource::Impl {
  SimOptions opt;
  sim::Scene scene;
  Calibration calib;
  std::size_t next = 0;
  Eigen::Vector3d accel_bias, gyro_bias;
  std::unique_ptr<sim::Renderer> renderer;
  std::unique_ptr<sim::TruthScanner> truth;

  // Position with the walk unwrapped (the walk restarts at `start` every walk_length metres; the
  // restart is a jump in position only, so derivatives come from the unwrapped curve).
  Eigen::Vector3d position(double t, bool wrap) const {
    const double yaw = scene.yaw_deg * kDeg;
    const Eigen::Vector2d fwd(-std::sin(yaw), std::cos(yaw)), right(std::cos(yaw), std::sin(yaw));
    Eigen::Vector3d p(scene.start.x(), scene.start.y(), scene.camera_height);
    if (!opt.walking) return p;
    double s = kWalkSpeed * t;
    if (wrap) s = std::fmod(s, scene.walk_length);
    const double phase = 2.0 * M_PI * kStepHz * t;
    const Eigen::Vector2d xy = scene.start + fwd * s + right * (kSway * std::sin(0.5 * phase));
    p.x() = xy.x();
    p.y() = xy.y();
    p.z() = scene.camera_height + kBob * std::cos(phase);
    return p;
  }

  Eigen::Matrix3d rotation(double t) const {
    double yaw = scene.yaw_deg * kDeg, pitch = scene.pitch_deg * kDeg, roll = 0.0;
    if (opt.walking) {
      const double phase = 2.0 * M_PI * kStepHz * t;
      pitch += scene.pitch_var_deg * kDeg * std::sin(2.0 * M_PI * t / kSlowPitchPeriod + 0.7) +
               kPitchBobDeg * kDeg * std::sin(phase + 0.5);
      roll += kRollDeg * kDeg * std::sin(0.5 * phase + 1.0);
      yaw += kYawSwayDeg * kDeg * std::sin(0.5 * phase + 0.3);
    } else {
      // A person standing still still sways a little.
      pitch += 0.5 * kDeg * std::sin(2.0 * M_PI * 0.3 * t);
      roll += 0.5 * kDeg * std::sin(2.0 * M_PI * 0.23 * t + 0.4);
    }
    // Camera axes in the scene at zero yaw and roll, pitched down by `pitch`: x right, y down,
    // z forward-and-down.
    Eigen::Matrix3d base;
    base.col(0) = Eigen::Vector3d(1.0, 0.0, 0.0);
    base.col(1) = Eigen::Vector3d(0.0, -std::sin(pitch), -std::cos(pitch));
    base.col(2) = Eigen::Vector3d(0.0, std::cos(pitch), -std::sin(pitch));
    return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * base *
           Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  }

  static double seconds(Timestamp stamp) { return static_cast<double>(stamp - kStart) * 1e-9; }

  SimPose pose(Timestamp stamp) const {
    const double t = seconds(stamp);
    return SimPose{rotation(t), position(t, true)};
  }

  Timestamp stamp_of(std::size_t i) const {
    return kStart + static_cast<Timestamp>(std::llround(static_cast<double>(i) * 1e9 / opt.fps));
  }
  Timestamp imu_stamp(long long k) const {
    return kStart +
           static_cast<Timestamp>(std::llround(static_cast<double>(k) * 1e9 / opt.imu_rate_hz));
  }

  ImuSample imu_sample(long long k) const {
    ImuSample s;
    s.stamp = imu_stamp(k);
    const double t = seconds(s.stamp);
    const Eigen::Matrix3d R = rotation(t);
    // Specific force = R^T (a - g), g = (0, 0, -9.81): +9.81 along the camera's up at rest.
    const double h = 1e-3;
    const Eigen::Vector3d a =
        (position(t + h, false) - 2.0 * position(t, false) + position(t - h, false)) / (h * h);
    const Eigen::Vector3d f = R.transpose() * (a + Eigen::Vector3d(0.0, 0.0, kGravity));
    // Body rates: R(t - e)^T R(t + e) = exp([w] 2e).
    const double e = 1e-4;
    const Eigen::AngleAxisd da(rotation(t - e).transpose() * rotation(t + e));
    const Eigen::Vector3d w = da.axis() * (da.angle() / (2.0 * e));
    const std::uint64_t key = sim::stream_key(opt.seed, 0x1a2b3c4dULL, 77);
    const auto idx = static_cast<std::uint64_t>(k + (1LL << 40)) * 8u;
    Eigen::Vector3d na, ng;
    for (int i = 0; i < 3; ++i) {
      na[i] = kAccelNoise * sim::gaussian(key, idx + static_cast<std::uint64_t>(i));
      ng[i] = kGyroNoise * sim::gaussian(key, idx + 3u + static_cast<std::uint64_t>(i));
    }
    s.accel = (f + accel_bias + na).cast<float>();
    s.gyro = (w + gyro_bias + ng).cast<float>();
    s.has_gyro = true;
    return s;
  }
};

SimSource::SimSource(const std::string& scene, SimOptions options)
    : impl_(std::make_unique<Impl>()) {
  std::vector<std::string> problems = validate_options(options);
  if (!sim::build_scene(scene, impl_->scene)) {
    problems.insert(problems.begin(),
                    "unknown scene \"" + scene + "\"; valid scenes: " + join(sim::scene_names()));
  }
  throw_if_problems("sim:" + scene, problems);
  impl_->opt = options;
  impl_->calib = sim_calibration();
  // The depth range the calibration states is the one the sensor model renders (EncodableSpace,
  // ObstacleDetector: beyond it a missing return is the sensor's limit, not a drop-off).
  const SimDepthModel& dm = options.depth_model;
  impl_->calib.depth.range_m =
      impl_->scene.outdoor ? std::array<double, 2>{dm.outdoor_min_range_m, dm.outdoor_max_range_m}
                           : std::array<double, 2>{dm.min_range_m, dm.max_range_m};
  // The simulator knows where its scene is: recording metadata (rig.environment) that says so.
  impl_->calib.environment =
      impl_->scene.outdoor ? RigEnvironment::Outdoor : RigEnvironment::Indoor;
  const std::uint64_t key = sim::stream_key(options.seed, 0x5eedULL, 99);
  for (int i = 0; i < 3; ++i) {
    impl_->accel_bias[i] =
        kAccelBias * (2.0 * sim::uniform(key, static_cast<std::uint64_t>(i)) - 1.0);
    impl_->gyro_bias[i] =
        kGyroBias * (2.0 * sim::uniform(key, 3u + static_cast<std::uint64_t>(i)) - 1.0);
  }
  impl_->renderer = std::make_unique<sim::Renderer>(impl_->scene, impl_->calib.color, options);
  if (options.ground_truth_scan) {
    impl_->truth = std::make_unique<sim::TruthScanner>(impl_->scene, impl_->calib.color,
                                                       options.scan_bin_deg, options.d2_truth_m);
  }
}

SimSource::~SimSource() = default;

const Calibration& SimSource::calibration() const { return impl_->calib; }
std::string SimSource::describe() const { return "sim:" + impl_->scene.name; }
std::optional<std::size_t> SimSource::size() const {
  return static_cast<std::size_t>(impl_->opt.frames);
}
const SimOptions& SimSource::options() const { return impl_->opt; }
Timestamp SimSource::stamp_of(std::size_t index) const { return impl_->stamp_of(index); }
SimPose SimSource::pose_at(Timestamp stamp) const { return impl_->pose(stamp); }
double SimSource::true_camera_height() const { return impl_->scene.camera_height; }

std::vector<SimDoorTruth> SimSource::door_truth(Timestamp stamp) const {
  const SimPose pose = impl_->pose(stamp);
  const CameraIntrinsics& K = impl_->calib.color;
  // The scan's horizontal frame (sim_truth.cpp): origin below the camera, y forward, x right.
  const Eigen::Vector3d axis = pose.R_world_camera.col(2);
  const Eigen::Vector2d fwd = Eigen::Vector2d(axis.x(), axis.y()).normalized();
  const Eigen::Vector2d right(fwd.y(), -fwd.x());
  std::vector<SimDoorTruth> out;
  for (const sim::SceneDoor& d : impl_->scene.doors) {
    SimDoorTruth t;
    t.kind = d.kind;
    t.is_door = d.is_door;
    t.state = !d.is_door           ? DoorState::Unknown
              : d.kind == "open"   ? DoorState::Open
              : d.kind == "ajar"   ? DoorState::Ajar
              : d.kind == "closed" ? DoorState::Closed
                                   : DoorState::Unknown;
    t.width_m = static_cast<float>(d.width);
    t.height_m = static_cast<float>(d.height);
    const Eigen::Vector2d rel(d.centre.x() - pose.position.x(), d.centre.y() - pose.position.y());
    const double x = rel.dot(right), y = rel.dot(fwd);
    t.bearing_deg = static_cast<float>(std::atan2(x, y) / kDeg);
    t.distance_m = static_cast<float>(std::hypot(x, y));
    t.in_view = true;
    for (int k = 0; k < 4; ++k) {
      const Eigen::Vector3d p = d.centre + ((k & 1) ? 0.5 : -0.5) * d.width * d.u +
                                ((k & 2) ? d.height : 0.0) * Eigen::Vector3d::UnitZ();
      const Eigen::Vector3d q = pose.R_world_camera.transpose() * (p - pose.position);
      if (q.z() <= 0.1) {
        t.in_view = false;
        break;
      }
      const double u = K.fx * q.x() / q.z() + K.cx, v = K.fy * q.y() / q.z() + K.cy;
      if (u < 2.0 || u > K.width - 3.0 || v < 2.0 || v > K.height - 3.0) t.in_view = false;
    }
    out.push_back(t);
  }
  return out;
}
bool SimSource::outdoor() const { return impl_->scene.outdoor; }

bool SimSource::seek(std::size_t index) {
  if (index >= static_cast<std::size_t>(impl_->opt.frames)) return false;
  impl_->next = index;
  return true;
}

FrameSetSource::Grab SimSource::do_grab(FrameSet& out) {
  Impl& m = *impl_;
  if (m.next >= static_cast<std::size_t>(m.opt.frames)) return Grab::End;
  const std::size_t i = m.next++;
  out.index = i;
  out.stamp = m.stamp_of(i);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6f", to_seconds(out.stamp));
  out.stamp_str = buf;
  out.depth_stamp = out.stamp;
  const SimPose pose = m.pose(out.stamp);
  m.renderer->render_color(pose, i, out.color, out.depth, out.gt_depth, out.gt_mask);
  if (m.opt.render_stereo) {
    m.renderer->render_stereo(pose, i, out.ir_left, out.ir_right, out.gt_disparity);
    out.stereo_stamp = out.stamp;
  } else {
    out.ir_left.release();
    out.ir_right.release();
    out.gt_disparity.release();
    out.stereo_stamp = 0;
  }
  if (m.truth) {
    m.truth->compute(pose, out.gt_scan);
  } else {
    out.gt_scan.reset(0, 0.f, 0.f);
  }
  // IMU samples with stamp in (previous frame, this frame]; frame 0 gets one frame period.
  const Timestamp prev = i == 0 ? out.stamp - (m.stamp_of(1) - m.stamp_of(0)) : m.stamp_of(i - 1);
  out.imu.clear();
  long long k = static_cast<long long>(
                    std::floor(static_cast<double>(prev - kStart) * 1e-9 * m.opt.imu_rate_hz)) -
                1;
  while (m.imu_stamp(k) <= prev) ++k;
  for (; m.imu_stamp(k) <= out.stamp; ++k) out.imu.push_back(m.imu_sample(k));
  return Grab::Ok;
}

}  // namespace trav

namespace trav {

SimSequenceSource::SimSequenceSource(const std::vector<std::string>& scenes, SimOptions options) {
  if (scenes.empty()) throw ConfigError("sim sequence: needs at least one scene");
  for (const std::string& scene : scenes) {
    SimOptions o = options;
    // Outdoors the projected IR dots are lost in sunlight: the pair sees only the scene's texture.
    parts_.push_back(std::make_unique<SimSource>(scene, o));
    if (parts_.back()->outdoor() && o.render_stereo && !o.passive_stereo) {
      o.passive_stereo = true;
      parts_.back() = std::make_unique<SimSource>(scene, o);
    }
    name_ += (name_.empty() ? "sim:" : "+") + scene;
  }
  per_part_ = static_cast<std::size_t>(options.frames);
  calib_ = parts_.front()->calibration();
  bool mixed = false;
  for (const auto& p : parts_) mixed = mixed || p->outdoor() != parts_.front()->outdoor();
  // A sequence that walks out of a door is neither: its environment is left to be measured.
  if (mixed) calib_.environment = RigEnvironment::Unknown;
}

SimSequenceSource::~SimSequenceSource() = default;

const Calibration& SimSequenceSource::calibration() const { return calib_; }
std::string SimSequenceSource::describe() const { return name_; }
std::optional<std::size_t> SimSequenceSource::size() const { return per_part_ * parts_.size(); }
std::size_t SimSequenceSource::parts() const { return parts_.size(); }
std::size_t SimSequenceSource::part_start(std::size_t k) const { return k * per_part_; }
const SimSource& SimSequenceSource::part_of(std::size_t index) const {
  return *parts_[std::min(index / per_part_, parts_.size() - 1)];
}

bool SimSequenceSource::seek(std::size_t index) {
  if (index >= per_part_ * parts_.size()) return false;
  next_ = index;
  return true;
}

FrameSetSource::Grab SimSequenceSource::do_grab(FrameSet& out) {
  if (next_ >= per_part_ * parts_.size()) return Grab::End;
  const std::size_t g = next_++;
  SimSource& part = *parts_[g / per_part_];
  const std::size_t i = g % per_part_;
  if (!part.seek(i)) return Grab::End;
  const Grab r = part.grab(out);
  if (r != Grab::Ok) return r;
  // One clock for the whole sequence: frame g is at 1 s + g / fps, its IMU samples shifted with it.
  const Timestamp shift = part.stamp_of(g) - part.stamp_of(i);
  out.index = g;
  out.stamp += shift;
  out.depth_stamp += shift;
  if (out.stereo_stamp != 0) out.stereo_stamp += shift;
  for (ImuSample& s : out.imu) s.stamp += shift;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6f", to_seconds(out.stamp));
  out.stamp_str = buf;
  return Grab::Ok;
}

}  // namespace trav
