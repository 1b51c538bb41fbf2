#pragma once
/// \file attitude_estimator.hpp
/// Gravity direction from the IMU samples of a frame's period -> R_world_camera.
///
/// The accelerometer measures specific force: at rest +g along world up. Its mean over the frame's
/// samples (rotated into the camera frame by R_camera_imu) gives world up in the camera frame, u_c.
/// When gyro samples are present a complementary filter propagates the attitude with the gyro and
/// corrects it towards the accelerometer with time constant `complementary_tau_s`, which removes
/// the head-sway accelerations of walking. Yaw is not observable and not needed: world y is the
/// horizontal projection of the optical axis (docs/architecture.md).

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "traversable/export.hpp"
#include "traversable/types.hpp"

namespace trav {

class TRAV_EXPORT AttitudeEstimator {
 public:
  struct Params {
    /// IMU frame -> camera frame rotation (calibration imu.R_camera_imu).
    Eigen::Matrix3f R_camera_imu = Eigen::Matrix3f::Identity();
    /// s, > 0: newest sample older than this (relative to the frame stamp) -> Status::StaleImu.
    double max_imu_age_s = 0.1;
    /// s, >= 0: a newest sample later than the frame stamp by more than this -> Status::StaleImu
    /// (the IMU and camera clocks disagree, so the match cannot be trusted).
    double future_tolerance_s = 0.01;
    /// m/s^2, > 0: |mean accel| must lie within g +- this, else the sample window is not usable
    /// (free fall, impact) and the gyro-propagated attitude is kept (or BadImu without one).
    float accel_norm_tolerance = 3.0f;
    /// Fuse the gyro when samples carry it.
    bool use_gyro = true;
    /// s, > 0: complementary filter time constant (larger = trust the gyro longer).
    float complementary_tau_s = 0.5f;
    /// s, > 0: gyro-only propagation longer than this without a usable accelerometer -> BadImu.
    double max_gyro_only_s = 1.0;
    /// s, >= 0: time constant of the online gyro-bias estimate (the integral term of a Mahony
    /// filter); 0 disables it. MEMS gyros start with biases of several deg/s (EuRoC's ADIS16448:
    /// 4.6 deg/s), which without it would tilt the fused up vector by about bias * tau.
    float gyro_bias_tau_s = 1.0f;
    /// Every violated rule, one message each ("AttitudeEstimator::Params::<field> = <value>: must
    /// be <rule>"); empty when valid. The constructor throws ConfigError listing them all.
    std::vector<std::string> validate() const;
  };

  /// Filter state, owned by the caller (one per stream); reset() restarts it.
  struct State {
    bool initialised = false;
    Eigen::Quaternionf q_world_camera = Eigen::Quaternionf::Identity();
    Timestamp last_sample = 0;
    Timestamp last_accel_fix = 0;
    /// rad/s, camera frame: estimated gyro bias (only its part perpendicular to gravity is
    /// observable).
    Eigen::Vector3f gyro_bias = Eigen::Vector3f::Zero();
    void reset() { *this = State{}; }
  };

  struct Result {
    Status status = Status::NotReady;
    Eigen::Matrix3f R_world_camera = Eigen::Matrix3f::Identity();
    float pitch_deg = 0.f;  ///< optical axis below horizontal is positive (looking down)
    float roll_deg =
        0.f;  ///< camera x axis rotation about the optical axis, right side down positive
    Timestamp newest_sample = 0;
    int samples_used = 0;
  };

  explicit AttitudeEstimator(Params params);
  const Params& params() const { return params_; }

  /// `samples`: the IMU samples of the period ending at `frame_stamp` (sorted by stamp).
  void operator()(const std::vector<ImuSample>& samples, Timestamp frame_stamp, State& state,
                  Result& out) const;

  /// The level-head rotation (camera looking horizontally): camera z -> world y, camera y -> -world
  /// z.
  static Eigen::Matrix3f level_rotation();
  /// R_world_camera from a unit up vector expressed in the camera frame.
  static Eigen::Matrix3f from_up_in_camera(const Eigen::Vector3f& up_camera);
  /// R_world_camera for a camera pitched down by `pitch_deg` and rolled by `roll_deg` (test
  /// helper).
  static Eigen::Matrix3f from_pitch_roll(float pitch_deg, float roll_deg);

 private:
  Params params_;
};

}  // namespace trav
