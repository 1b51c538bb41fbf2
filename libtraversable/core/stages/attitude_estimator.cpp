#include "traversable/attitude_estimator.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "problems.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr float kRadToDeg = 180.f / static_cast<float>(M_PI);

bool finite(const Eigen::Vector3f& v) { return v.allFinite(); }

// Up in the camera frame is the third row of R_world_camera (world z expressed in camera axes).
Eigen::Vector3f up_of(const Eigen::Matrix3f& R_world_camera) {
  return R_world_camera.row(2).transpose();
}

// Rotation that turns unit vector `from` towards unit vector `to` by `fraction` of the angle
// between them (a slerp step on the sphere; used for the complementary-filter correction).
Eigen::Matrix3f partial_alignment(const Eigen::Vector3f& from, const Eigen::Vector3f& to,
                                  float fraction) {
  const Eigen::Vector3f axis = from.cross(to);
  const float s = axis.norm();
  const float c = from.dot(to);
  if (s < 1e-9f) return Eigen::Matrix3f::Identity();
  const float angle = std::atan2(s, c) * fraction;
  return Eigen::AngleAxisf(angle, axis / s).toRotationMatrix();
}

}  // namespace

std::vector<std::string> AttitudeEstimator::Params::validate() const {
  constexpr detail::Check check{"AttitudeEstimator::Params::"};
  std::vector<std::string> pr;
  const Eigen::Matrix3f& R = R_camera_imu;
  if (!R.allFinite() ||
      (R.transpose() * R - Eigen::Matrix3f::Identity()).cwiseAbs().maxCoeff() > 1e-3f ||
      R.determinant() < 0.f) {
    pr.push_back(
        "AttitudeEstimator::Params::R_camera_imu: must be a rotation matrix (orthonormal, det = "
        "+1)");
  }
  check(pr, max_imu_age_s > 0.0 && max_imu_age_s <= 10.0, "max_imu_age_s", max_imu_age_s,
        "in (0, 10]");
  check(pr, future_tolerance_s >= 0.0 && future_tolerance_s <= 1.0, "future_tolerance_s",
        future_tolerance_s, "in [0, 1]");
  check(pr, accel_norm_tolerance > 0.f && accel_norm_tolerance < kGravity, "accel_norm_tolerance",
        accel_norm_tolerance, ("in (0, " + detail::str(kGravity) + ")").c_str());
  check(pr, complementary_tau_s > 0.f && complementary_tau_s <= 100.f, "complementary_tau_s",
        complementary_tau_s, "in (0, 100]");
  check(pr, max_gyro_only_s > 0.0 && max_gyro_only_s <= 60.0, "max_gyro_only_s", max_gyro_only_s,
        "in (0, 60]");
  check(pr, gyro_bias_tau_s >= 0.f && gyro_bias_tau_s <= 1000.f, "gyro_bias_tau_s", gyro_bias_tau_s,
        "in [0, 1000] (0 = no bias estimate)");
  return pr;
}

AttitudeEstimator::AttitudeEstimator(Params params) : params_(std::move(params)) {
  throw_if_problems("AttitudeEstimator", params_.validate());
}

Eigen::Matrix3f AttitudeEstimator::level_rotation() {
  // Columns are the camera axes in world coordinates: x -> x, y (down) -> -z, z (optical) -> y.
  Eigen::Matrix3f R;
  // clang-format off
  R << 1.f,  0.f, 0.f,
       0.f,  0.f, 1.f,
       0.f, -1.f, 0.f;
  // clang-format on
  return R;
}

Eigen::Matrix3f AttitudeEstimator::from_up_in_camera(const Eigen::Vector3f& up_camera) {
  const Eigen::Vector3f z = up_camera.normalized();
  // World y = horizontal projection of the optical axis. When the camera looks straight up or
  // down it is undefined; then the image's top edge direction (-camera y) is used instead, which is
  // the limit of the projection as the pitch approaches -90 deg from below.
  Eigen::Vector3f y = Eigen::Vector3f::UnitZ() - z.z() * z;
  if (y.norm() < 1e-4f) {
    const Eigen::Vector3f top = -Eigen::Vector3f::UnitY();
    y = top - top.dot(z) * z;
    if (z.z() > 0.f) y = -y;  // looking straight up: forward is the image bottom
  }
  y.normalize();
  const Eigen::Vector3f x = y.cross(z);
  Eigen::Matrix3f R;
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = z.transpose();
  return R;
}

Eigen::Matrix3f AttitudeEstimator::from_pitch_roll(float pitch_deg, float roll_deg) {
  // Roll about the optical axis in the camera frame, then the level mapping, then pitch about world
  // x (negative angle tips the optical axis y towards -z, i.e. looking down).
  const float p = pitch_deg / kRadToDeg;
  const float r = roll_deg / kRadToDeg;
  const Eigen::Matrix3f roll = Eigen::AngleAxisf(r, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3f pitch = Eigen::AngleAxisf(-p, Eigen::Vector3f::UnitX()).toRotationMatrix();
  return pitch * level_rotation() * roll;
}

void AttitudeEstimator::operator()(const std::vector<ImuSample>& samples, Timestamp frame_stamp,
                                   State& state, Result& out) const {
  const Params& P = params_;
  out.samples_used = 0;
  out.newest_sample = 0;
  // A rejected frame still reports the last known attitude (for display), never a made-up one; the
  // status says it must not be used.
  auto fail = [&](Status s) {
    out.status = s;
    out.R_world_camera =
        state.initialised ? state.q_world_camera.toRotationMatrix() : level_rotation();
    const Eigen::Vector3f u = up_of(out.R_world_camera);
    out.pitch_deg = std::asin(std::clamp(-u.z(), -1.f, 1.f)) * kRadToDeg;
    out.roll_deg = std::atan2(-u.x(), -u.y()) * kRadToDeg;
  };

  if (samples.empty()) return fail(Status::NoImu);

  Timestamp newest = samples.front().stamp;
  for (const ImuSample& s : samples) newest = std::max(newest, s.stamp);
  out.newest_sample = newest;
  const Timestamp max_age = from_seconds(P.max_imu_age_s);
  const Timestamp future_tol = from_seconds(P.future_tolerance_s);
  // Samples from the future mean the IMU and camera clocks disagree: we cannot trust the match.
  if (newest > frame_stamp + future_tol || frame_stamp - newest > max_age) {
    return fail(Status::StaleImu);
  }

  const Eigen::Matrix3f& Rci = P.R_camera_imu;
  auto accel_usable = [&](const Eigen::Vector3f& a) {
    return finite(a) && std::abs(a.norm() - kGravity) <= P.accel_norm_tolerance;
  };

  // A rate no MEMS gyro reports (full scales end at 2000 deg/s = 35 rad/s) is a bad sample, not a
  // rotation: one such spike in a recording used to turn R into NaN and end the run.
  constexpr float kMaxGyroRadS = 70.f;
  auto gyro_usable = [&](const ImuSample& s) {
    return s.has_gyro && finite(s.gyro) && s.gyro.cwiseAbs().maxCoeff() <= kMaxGyroRadS;
  };

  // Mean specific force of the window in the camera frame: the accelerometer-only gravity estimate.
  Eigen::Vector3f mean = Eigen::Vector3f::Zero();
  int n_accel = 0;
  bool any_gyro = false;
  for (const ImuSample& s : samples) {
    if (finite(s.accel)) {
      mean += s.accel;
      ++n_accel;
    }
    any_gyro = any_gyro || gyro_usable(s);
  }
  const bool mean_ok = n_accel > 0 && accel_usable(mean / static_cast<float>(n_accel));
  if (n_accel > 0) mean = Rci * (mean / static_cast<float>(n_accel));

  auto finish = [&](const Eigen::Matrix3f& R_propagated, int used) {
    // Re-level: yaw is unobservable and world y is by definition the optical axis' horizontal
    // projection, so only the up vector of the filter state is kept.
    const Eigen::Matrix3f R = from_up_in_camera(up_of(R_propagated));
    state.q_world_camera = Eigen::Quaternionf(R).normalized();
    state.initialised = true;
    state.last_sample = std::max(state.last_sample, newest);
    out.status = Status::Ok;
    out.R_world_camera = R;
    out.samples_used = used;
    const Eigen::Vector3f u = up_of(R);
    out.pitch_deg = std::asin(std::clamp(-u.z(), -1.f, 1.f)) * kRadToDeg;
    out.roll_deg = std::atan2(-u.x(), -u.y()) * kRadToDeg;
  };

  const bool fuse =
      P.use_gyro && any_gyro && state.initialised && newest - state.last_sample <= max_age;
  if (!fuse) {
    // Accelerometer only (no gyro, first frame, or the filter lost track across a gap).
    if (!mean_ok) return fail(Status::BadImu);
    state.last_accel_fix = newest;
    finish(from_up_in_camera(mean), n_accel);
    return;
  }

  // Complementary filter, per sample: propagate with the bias-corrected gyro (body rates, camera
  // frame), then pull the up vector towards the sample's accelerometer direction by
  // alpha = dt / (tau + dt), the discrete first-order low-pass with time constant tau. Walking sway
  // accelerations at the step frequency (~2 Hz) are attenuated by about 1 / (2 pi f tau), while the
  // gyro tracks the head's rotation without lag. The integral term (Mahony, Hamel, Pflimlin 2008)
  // learns the gyro bias from the residual e = u_pred x u_meas: a bias b turns the predicted up
  // vector by -b dt per step, so the correction axis points along +b (its part perpendicular to up)
  // and b_hat += e dt / (tau tau_b). The loop s^2 + s/tau + 1/(tau tau_b) has damping
  // 0.5 sqrt(tau_b / tau): the default tau_b = 1 s with tau = 0.5 s gives 0.71 (poles -1 +- i/s),
  // which removes EuRoC's 4.6 deg/s bias in about 2.5 s (critical damping, tau_b = 2 s, took 4 s).
  Eigen::Matrix3f R = state.q_world_camera.toRotationMatrix();
  Timestamp prev = state.last_sample;
  int used = 0;
  for (const ImuSample& s : samples) {
    if (s.stamp <= prev) continue;  // already consumed in an earlier window
    const float dt = static_cast<float>(to_seconds(s.stamp - prev));
    prev = s.stamp;
    if (gyro_usable(s)) {
      const Eigen::Vector3f w = Rci * s.gyro - state.gyro_bias;
      const float angle = w.norm() * dt;
      if (angle > 0.f) R = R * Eigen::AngleAxisf(angle, w.normalized()).toRotationMatrix();
    }
    if (accel_usable(s.accel)) {
      const Eigen::Vector3f meas = (Rci * s.accel).normalized();
      const float alpha = dt / (P.complementary_tau_s + dt);
      // Rotating the up vector u by C in the camera frame is R * C^T.
      const Eigen::Vector3f u = up_of(R);
      const Eigen::Matrix3f C = partial_alignment(u, meas, alpha);
      R = R * C.transpose();
      if (P.gyro_bias_tau_s > 0.f && s.has_gyro) {
        state.gyro_bias += u.cross(meas) * (dt / (P.complementary_tau_s * P.gyro_bias_tau_s));
        // No MEMS gyro has a bias near 20 deg/s; a larger estimate means the residual was motion,
        // not bias (e.g. a long run of impacts), and is not allowed to grow further.
        const float kMaxBias = 0.35f;  // rad/s
        const float nb = state.gyro_bias.norm();
        if (nb > kMaxBias) state.gyro_bias *= kMaxBias / nb;
      }
      state.last_accel_fix = s.stamp;
    }
    ++used;
  }
  if (!R.allFinite()) {
    // Belt and braces after the sample checks above: a state that is not a rotation is dropped
    // (the filter restarts from the accelerometer) and this frame's attitude is unknown.
    state.reset();
    return fail(Status::BadImu);
  }
  if (used == 0) {
    // Nothing new in this window (duplicate delivery); keep the state but count the window's
    // samples.
    finish(R, 0);
    return;
  }
  if (to_seconds(newest - state.last_accel_fix) > P.max_gyro_only_s) {
    state.q_world_camera = Eigen::Quaternionf(R).normalized();
    state.last_sample = std::max(state.last_sample, newest);
    return fail(Status::BadImu);
  }
  finish(R, used);
}

}  // namespace trav
