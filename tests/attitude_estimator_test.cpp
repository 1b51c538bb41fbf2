// AttitudeEstimator: rotation helpers, accelerometer attitude at known pitch/roll, IMU statuses,
// complementary-filter fusion under simulated walking sway, Params validation.
#include "traversable/attitude_estimator.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "params_range.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr float kDeg = static_cast<float>(M_PI) / 180.f;

float angle_deg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) / kDeg;
}

Eigen::Vector3f up_of(const Eigen::Matrix3f& R_world_camera) {
  return R_world_camera.row(2).transpose();
}

// A non-trivial IMU mounting: IMU x = camera z, IMU y = -camera x, IMU z = -camera y, plus 7 deg.
Eigen::Matrix3f mounting() {
  Eigen::Matrix3f axes;
  // clang-format off
  axes << 0, 0, 1,
         -1, 0, 0,
          0, -1, 0;  // columns: IMU axes in camera coordinates
  // clang-format on
  return Eigen::AngleAxisf(7.f * kDeg, Eigen::Vector3f(1, 2, 3).normalized()).toRotationMatrix() *
         axes;
}

// Specific force an IMU at rest reads when the camera has attitude R_world_camera.
Eigen::Vector3f accel_at_rest(const Eigen::Matrix3f& R_world_camera,
                              const Eigen::Matrix3f& R_camera_imu) {
  return R_camera_imu.transpose() * (R_world_camera.transpose() * Eigen::Vector3f(0, 0, kGravity));
}

std::vector<ImuSample> window_at_rest(const Eigen::Matrix3f& R_wc, const Eigen::Matrix3f& R_ci,
                                      Timestamp frame, int n, float noise, std::mt19937& rng) {
  std::normal_distribution<float> N(0.f, noise);
  std::vector<ImuSample> s;
  for (int i = 0; i < n; ++i) {
    ImuSample x;
    x.stamp = frame - (n - 1 - i) * 5'000'000;  // 200 Hz, newest at the frame stamp
    x.accel = accel_at_rest(R_wc, R_ci) + Eigen::Vector3f(N(rng), N(rng), N(rng));
    s.push_back(x);
  }
  return s;
}

TEST(AttitudeEstimatorRotations, LevelMapsCameraAxesAsDesigned) {
  const Eigen::Matrix3f R = AttitudeEstimator::level_rotation();
  EXPECT_TRUE((R * Eigen::Vector3f::UnitZ()).isApprox(Eigen::Vector3f::UnitY()));
  EXPECT_TRUE((R * Eigen::Vector3f::UnitX()).isApprox(Eigen::Vector3f::UnitX()));
  EXPECT_TRUE((R * Eigen::Vector3f::UnitY()).isApprox(-Eigen::Vector3f::UnitZ()));
  EXPECT_NEAR(R.determinant(), 1.f, 1e-6f);
  EXPECT_TRUE(AttitudeEstimator::from_pitch_roll(0.f, 0.f).isApprox(R));
}

TEST(AttitudeEstimatorRotations, PitchDownTiltsOpticalAxisBelowHorizon) {
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(30.f, 0.f);
  const Eigen::Vector3f optical = R * Eigen::Vector3f::UnitZ();
  EXPECT_NEAR(optical.x(), 0.f, 1e-6f);
  EXPECT_NEAR(optical.y(), std::cos(30.f * kDeg), 1e-6f);
  EXPECT_NEAR(optical.z(), -std::sin(30.f * kDeg), 1e-6f);  // below the horizon
  // Roll right side down: the camera's x axis points below the horizon.
  const Eigen::Matrix3f Rr = AttitudeEstimator::from_pitch_roll(0.f, 10.f);
  EXPECT_NEAR((Rr * Eigen::Vector3f::UnitX()).z(), -std::sin(10.f * kDeg), 1e-6f);
}

TEST(AttitudeEstimatorRotations, FromUpInCameraInvertsFromPitchRoll) {
  for (float p : {-40.f, -5.f, 0.f, 12.f, 35.f, 70.f}) {
    for (float r : {-20.f, 0.f, 4.f, 25.f}) {
      const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(p, r);
      const Eigen::Matrix3f back = AttitudeEstimator::from_up_in_camera(up_of(R));
      EXPECT_LT((back - R).cwiseAbs().maxCoeff(), 1e-5f) << "pitch " << p << " roll " << r;
      // Zero yaw by construction: the optical axis has no world-x component.
      EXPECT_NEAR((back * Eigen::Vector3f::UnitZ()).x(), 0.f, 1e-6f);
    }
  }
}

TEST(AttitudeEstimatorRotations, StraightDownStillGivesARotation) {
  const Eigen::Matrix3f R = AttitudeEstimator::from_up_in_camera(Eigen::Vector3f(0, 0, -1));
  EXPECT_NEAR(R.determinant(), 1.f, 1e-5f);
  EXPECT_TRUE((R * Eigen::Vector3f::UnitZ()).isApprox(-Eigen::Vector3f::UnitZ(), 1e-5f));
  // The image top points forward.
  EXPECT_TRUE((R * -Eigen::Vector3f::UnitY()).isApprox(Eigen::Vector3f::UnitY(), 1e-5f));
}

TEST(AttitudeEstimator, AccelerometerGivesKnownPitchAndRollWithinHalfDegree) {
  AttitudeEstimator::Params P;
  P.R_camera_imu = mounting();
  const AttitudeEstimator est(P);
  std::mt19937 rng(3);
  for (float pitch : {0.f, 15.f, 32.f, 55.f, -10.f}) {
    for (float roll : {0.f, -8.f, 14.f}) {
      AttitudeEstimator::State st;
      AttitudeEstimator::Result res;
      const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(pitch, roll);
      const Timestamp t = 1'000'000'000;
      est(window_at_rest(R, P.R_camera_imu, t, 7, 0.05f, rng), t, st, res);
      ASSERT_EQ(res.status, Status::Ok);
      EXPECT_NEAR(res.pitch_deg, pitch, 0.5f);
      EXPECT_NEAR(res.roll_deg, roll, 0.5f);
      EXPECT_LT(angle_deg(up_of(res.R_world_camera), up_of(R)), 0.5f);
      EXPECT_LT((res.R_world_camera - R).cwiseAbs().maxCoeff(), 0.01f);
      EXPECT_EQ(res.samples_used, 7);
      EXPECT_EQ(res.newest_sample, t);
      EXPECT_TRUE(st.initialised);
    }
  }
}

TEST(AttitudeEstimator, NoSamplesIsNoImuNotIdentity) {
  const AttitudeEstimator est({});
  AttitudeEstimator::State st;
  AttitudeEstimator::Result res;
  res.status = Status::Ok;
  est({}, 1'000'000'000, st, res);
  EXPECT_EQ(res.status, Status::NoImu);
  EXPECT_FALSE(usable(res.status));
  EXPECT_EQ(res.samples_used, 0);
}

TEST(AttitudeEstimator, OldOrFutureSamplesAreStale) {
  const AttitudeEstimator est({});  // max_imu_age_s 0.1, future_tolerance_s 0.01
  std::mt19937 rng(1);
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(20.f, 0.f);
  const Timestamp frame = 5'000'000'000;
  AttitudeEstimator::State st;
  AttitudeEstimator::Result res;

  est(window_at_rest(R, Eigen::Matrix3f::Identity(), frame - 150'000'000, 5, 0.f, rng), frame, st,
      res);
  EXPECT_EQ(res.status, Status::StaleImu);
  EXPECT_EQ(res.newest_sample, frame - 150'000'000);

  est(window_at_rest(R, Eigen::Matrix3f::Identity(), frame + 50'000'000, 5, 0.f, rng), frame, st,
      res);
  EXPECT_EQ(res.status, Status::StaleImu);

  // Just inside both bounds is fine.
  est(window_at_rest(R, Eigen::Matrix3f::Identity(), frame - 90'000'000, 5, 0.f, rng), frame, st,
      res);
  EXPECT_EQ(res.status, Status::Ok);
  est(window_at_rest(R, Eigen::Matrix3f::Identity(), frame + 5'000'000, 5, 0.f, rng), frame + 0, st,
      res);
  EXPECT_EQ(res.status, Status::Ok);
}

// Issue 14: one gyro spike in a recording's imu.txt made R NaN, and WorldFrameTransformer then
// ended the whole run. A rate no gyro reports is a bad sample: the attitude stays a finite rotation
// at the accelerometer's answer and the frames after it are Ok.
TEST(AttitudeEstimator, AGyroSpikeIsARejectedSampleNeverANonFiniteAttitude) {
  AttitudeEstimator::Params P;
  const AttitudeEstimator est(P);
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(-20.f, 5.f);
  std::mt19937 rng(3);
  AttitudeEstimator::State st;
  AttitudeEstimator::Result res;
  Timestamp t = 1'000'000'000;
  for (int frame = 0; frame < 12; ++frame, t += 33'000'000) {
    std::vector<ImuSample> w = window_at_rest(R, P.R_camera_imu, t, 7, 0.f, rng);
    for (ImuSample& s : w) {
      s.has_gyro = true;
      s.gyro.setZero();
    }
    if (frame == 5) w[3].gyro = Eigen::Vector3f(3e38f, -3e38f, 1e30f);  // finite, absurd
    if (frame == 6) w[2].gyro = Eigen::Vector3f(500.f, 0.f, 0.f);       // 28 600 deg/s
    est(w, t, st, res);
    ASSERT_TRUE(res.R_world_camera.allFinite()) << "frame " << frame;
    EXPECT_EQ(res.status, Status::Ok) << "frame " << frame;
    EXPECT_LT(angle_deg(up_of(res.R_world_camera), up_of(R)), 0.5f) << "frame " << frame;
  }
}

TEST(AttitudeEstimator, FreeFallAndNaNAreBadImu) {
  const AttitudeEstimator est({});
  AttitudeEstimator::State st;
  AttitudeEstimator::Result res;
  std::vector<ImuSample> s(4);
  for (int i = 0; i < 4; ++i) {
    s[i].stamp = 100 + i;
    s[i].accel = Eigen::Vector3f(0.f, -2.f, 0.5f);  // |a| ~ 2 m/s^2: falling
  }
  est(s, 103, st, res);
  EXPECT_EQ(res.status, Status::BadImu);
  EXPECT_FALSE(st.initialised);

  for (auto& x : s) x.accel = Eigen::Vector3f(NAN, 0.f, 0.f);
  est(s, 103, st, res);
  EXPECT_EQ(res.status, Status::BadImu);

  // One NaN sample among good ones is skipped, the rest still give the attitude.
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(25.f, 5.f);
  for (auto& x : s) x.accel = accel_at_rest(R, Eigen::Matrix3f::Identity());
  s[1].accel.x() = NAN;
  est(s, 103, st, res);
  ASSERT_EQ(res.status, Status::Ok);
  EXPECT_NEAR(res.pitch_deg, 25.f, 1e-3f);
  EXPECT_NEAR(res.roll_deg, 5.f, 1e-3f);
}

// Walking: head pitch/roll oscillate at the step frequency and the head accelerates sideways,
// forwards and up and down. The accelerometer sees gravity plus those accelerations; the gyro sees
// the true body rates. Truth R(t) = from_pitch_roll(pitch(t), roll(t)).
struct Walk {
  static float pitch(double t) {
    return static_cast<float>(25.0 + 4.0 * std::sin(2 * M_PI * 1.8 * t));
  }
  static float roll(double t) {
    return static_cast<float>(3.0 * std::sin(2 * M_PI * 0.9 * t + 0.3));
  }
  static Eigen::Matrix3f R(double t) {
    return AttitudeEstimator::from_pitch_roll(pitch(t), roll(t));
  }
  static Eigen::Vector3f lin_accel_world(double t) {
    return Eigen::Vector3f(static_cast<float>(1.5 * std::sin(2 * M_PI * 0.9 * t)),
                           static_cast<float>(1.0 * std::sin(2 * M_PI * 1.8 * t + 0.5)),
                           static_cast<float>(2.0 * std::sin(2 * M_PI * 1.8 * t)));
  }
  static Eigen::Vector3f body_rate(double t) {
    const double h = 1e-4;
    const Eigen::Matrix3f dR = R(t - h).transpose() * R(t + h);
    const Eigen::AngleAxisf aa(dR);
    return aa.axis() * aa.angle() / static_cast<float>(2 * h);
  }
};

TEST(AttitudeEstimator, GyroFusionReducesErrorUnderWalkingSway) {
  AttitudeEstimator::Params P;
  P.R_camera_imu = mounting();
  AttitudeEstimator::Params P_acc = P;
  P_acc.use_gyro = false;
  const AttitudeEstimator fused(P), accel_only(P_acc);
  AttitudeEstimator::State st_f, st_a;
  AttitudeEstimator::Result r_f, r_a;
  std::mt19937 rng(11);
  std::normal_distribution<float> an(0.f, 0.05f), gn(0.f, 0.003f);
  const Eigen::Vector3f gyro_bias(0.004f, -0.003f, 0.002f);  // rad/s, a typical MEMS residual

  const Timestamp imu_dt = 5'000'000;     // 200 Hz
  const Timestamp frame_dt = 33'333'333;  // 30 fps
  Timestamp next_imu = imu_dt;
  double se_f = 0, se_a = 0, max_f = 0;
  int n = 0;
  for (Timestamp frame = frame_dt; frame < 12 * kNanosPerSecond; frame += frame_dt) {
    std::vector<ImuSample> win;
    for (; next_imu <= frame; next_imu += imu_dt) {
      const double t = to_seconds(next_imu);
      const Eigen::Matrix3f R = Walk::R(t);
      ImuSample s;
      s.stamp = next_imu;
      const Eigen::Vector3f f_world = Walk::lin_accel_world(t) + Eigen::Vector3f(0, 0, kGravity);
      s.accel = P.R_camera_imu.transpose() * (R.transpose() * f_world) +
                Eigen::Vector3f(an(rng), an(rng), an(rng));
      s.gyro = P.R_camera_imu.transpose() * Walk::body_rate(t) + gyro_bias +
               Eigen::Vector3f(gn(rng), gn(rng), gn(rng));
      s.has_gyro = true;
      win.push_back(s);
    }
    fused(win, frame, st_f, r_f);
    accel_only(win, frame, st_a, r_a);
    ASSERT_EQ(r_f.status, Status::Ok);
    ASSERT_EQ(r_a.status, Status::Ok);
    if (frame < 3 * kNanosPerSecond) continue;  // let the filter settle (6 tau)
    const Eigen::Vector3f truth = up_of(Walk::R(to_seconds(frame)));
    const double ef = angle_deg(up_of(r_f.R_world_camera), truth);
    const double ea = angle_deg(up_of(r_a.R_world_camera), truth);
    se_f += ef * ef;
    se_a += ea * ea;
    max_f = std::max(max_f, ef);
    ++n;
  }
  const double rms_f = std::sqrt(se_f / n), rms_a = std::sqrt(se_a / n);
  RecordProperty("rms_fused_deg", std::to_string(rms_f));
  RecordProperty("rms_accel_only_deg", std::to_string(rms_a));
  // Accelerometer-only error is dominated by the sway (~1.5 m/s^2 sideways -> several degrees).
  EXPECT_GT(rms_a, 2.0);
  // A first-order low-pass with tau = 0.5 s passes 1 / sqrt(1 + (2 pi 0.9 Hz tau)^2) = 0.33 of the
  // 0.9 Hz sideways sway; measured 7.7 deg -> 2.4 deg RMS (2.25 without the bias estimate).
  EXPECT_LT(rms_f, 0.36 * rms_a) << "fused " << rms_f << " deg, accel-only " << rms_a << " deg";
  EXPECT_LT(rms_f, 3.0);
  EXPECT_LT(max_f, 4.5);
}

// At rest with a large constant gyro bias (a MEMS turn-on bias of 4.6 deg/s, as EuRoC's IMU has):
// without the bias estimate the complementary filter settles tilted by about bias * tau.
double rest_error_with_bias(float bias_tau_s, Eigen::Vector3f* bias_out) {
  AttitudeEstimator::Params P;
  P.gyro_bias_tau_s = bias_tau_s;
  const AttitudeEstimator est(P);
  AttitudeEstimator::State st;
  AttitudeEstimator::Result res;
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(28.f, 3.f);
  const Eigen::Vector3f bias(0.02f, -0.075f, 0.01f);  // rad/s, camera frame
  std::mt19937 rng(4);
  std::normal_distribution<float> an(0.f, 0.1f), gn(0.f, 0.002f);
  Timestamp t = 0;
  double worst_late = 0;
  for (int frame = 0; frame < 300; ++frame) {  // 10 s at 30 fps
    std::vector<ImuSample> w;
    for (int i = 0; i < 7; ++i) {
      t += 4'761'905;  // 210 Hz
      ImuSample s;
      s.stamp = t;
      s.accel = accel_at_rest(R, Eigen::Matrix3f::Identity()) +
                Eigen::Vector3f(an(rng), an(rng), an(rng));
      s.gyro = bias + Eigen::Vector3f(gn(rng), gn(rng), gn(rng));
      s.has_gyro = true;
      w.push_back(s);
    }
    est(w, t, st, res);
    EXPECT_EQ(res.status, Status::Ok);
    if (frame >= 200)
      worst_late =
          std::max(worst_late, static_cast<double>(angle_deg(up_of(res.R_world_camera), up_of(R))));
  }
  if (bias_out) *bias_out = st.gyro_bias;
  return worst_late;
}

TEST(AttitudeEstimator, GyroBiasIsLearnedAtRest) {
  Eigen::Vector3f learned;
  const double with = rest_error_with_bias(1.0f, &learned);
  const double without = rest_error_with_bias(0.f, nullptr);
  // bias perpendicular to up ~0.075 rad/s * tau 0.5 s = 2.1 deg of steady tilt without the
  // estimate.
  EXPECT_GT(without, 1.5);
  EXPECT_LT(with, 0.3) << "without bias estimate: " << without;
  // The learned bias matches the true one in the observable directions (perpendicular to up).
  const Eigen::Vector3f up = up_of(AttitudeEstimator::from_pitch_roll(28.f, 3.f));
  const Eigen::Vector3f truth(0.02f, -0.075f, 0.01f);
  const Eigen::Vector3f err = (learned - truth) - (learned - truth).dot(up) * up;
  EXPECT_LT(err.norm(), 0.005f);
}

// Real IMU: EuRoC V1_01 (ADIS16448, 200 Hz), 5 s with the MAV standing still on the floor, cam0's
// extrinsics from its sensor.yaml. The reference is the 5 s mean of the accelerometer.
TEST(AttitudeEstimator, EurocAtRestIsStableWithTheRealGyroBias) {
  std::ifstream f(std::string(TRAV_DATA_DIR) + "/stereo_imu_euroc_v1_01/mav0/imu0/data.csv");
  ASSERT_TRUE(f.good());
  std::vector<ImuSample> all;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream is(line);
    ImuSample s;
    is >> s.stamp >> s.gyro.x() >> s.gyro.y() >> s.gyro.z() >> s.accel.x() >> s.accel.y() >>
        s.accel.z();
    s.has_gyro = true;
    all.push_back(s);
  }
  ASSERT_EQ(all.size(), 1001u);
  Eigen::Matrix3f R_body_cam;  // T_BS rotation of cam0 (camera -> body = IMU frame)
  // clang-format off
  R_body_cam << 0.0148655429818f, -0.999880929698f, 0.00414029679422f,
                0.999557249008f, 0.0149672133247f, 0.025715529948f,
                -0.0257744366974f, 0.00375618835797f, 0.999660727178f;
  // clang-format on
  Eigen::Vector3f mean = Eigen::Vector3f::Zero();
  for (const auto& s : all) mean += s.accel;
  const Eigen::Vector3f up_ref = (R_body_cam.transpose() * mean).normalized();

  auto run = [&](bool gyro, float bias_tau, double& rms, double& worst) {
    AttitudeEstimator::Params P;
    P.R_camera_imu = R_body_cam.transpose();
    P.use_gyro = gyro;
    P.gyro_bias_tau_s = bias_tau;
    const AttitudeEstimator est(P);
    AttitudeEstimator::State st;
    AttitudeEstimator::Result res;
    double se = 0;
    int n = 0;
    worst = 0;
    std::size_t i = 0;
    const Timestamp t0 = all.front().stamp;
    for (Timestamp frame = t0 + 50'000'000; frame <= all.back().stamp;
         frame += 50'000'000) {  // 20 Hz
      std::vector<ImuSample> w;
      for (; i < all.size() && all[i].stamp <= frame; ++i) w.push_back(all[i]);
      est(w, frame, st, res);
      EXPECT_EQ(res.status, Status::Ok);
      if (frame - t0 < 2'500'000'000) continue;  // settling
      const double e = angle_deg(up_of(res.R_world_camera), up_ref);
      se += e * e;
      worst = std::max(worst, e);
      ++n;
    }
    rms = std::sqrt(se / n);
  };
  double rms_fused, worst_fused, rms_acc, worst_acc, rms_nobias, worst_nobias;
  run(true, 1.0f, rms_fused, worst_fused);
  run(false, 1.0f, rms_acc, worst_acc);
  run(true, 0.f, rms_nobias, worst_nobias);
  RecordProperty("euroc_rms_fused_deg", std::to_string(rms_fused));
  RecordProperty("euroc_rms_accel_only_deg", std::to_string(rms_acc));
  RecordProperty("euroc_rms_no_bias_deg", std::to_string(rms_nobias));
  EXPECT_LT(worst_fused, 0.5) << "rms fused " << rms_fused << ", accel-only " << rms_acc
                              << ", no bias estimate " << rms_nobias;
  EXPECT_LT(rms_fused, rms_acc);
  // The real 4.6 deg/s bias matters: without the estimate the fused attitude tilts.
  EXPECT_GT(rms_nobias, 1.0);
}

TEST(AttitudeEstimator, GyroOnlyForTooLongIsBadImu) {
  AttitudeEstimator::Params P;
  P.max_gyro_only_s = 0.3;
  const AttitudeEstimator est(P);
  AttitudeEstimator::State st;
  AttitudeEstimator::Result res;
  const Eigen::Matrix3f R = AttitudeEstimator::from_pitch_roll(20.f, 0.f);
  Timestamp t = 0;
  auto window = [&](bool good_accel) {
    std::vector<ImuSample> w;
    for (int i = 0; i < 6; ++i) {
      t += 5'000'000;
      ImuSample s;
      s.stamp = t;
      s.accel = good_accel ? accel_at_rest(R, Eigen::Matrix3f::Identity())
                           : Eigen::Vector3f(0.f, 0.f, 0.5f);
      s.has_gyro = true;
      w.push_back(s);
    }
    return w;
  };
  auto run = [&](bool good_accel) {
    const std::vector<ImuSample> w = window(good_accel);
    est(w, t, st, res);
  };
  run(true);
  ASSERT_EQ(res.status, Status::Ok);
  // Free fall (bad accelerometer) but a working gyro: the propagated attitude is kept for a while.
  for (int f = 0; f < 8; ++f) {  // 8 * 30 ms = 0.24 s < 0.3 s
    run(false);
    ASSERT_EQ(res.status, Status::Ok) << "frame " << f;
    EXPECT_NEAR(res.pitch_deg, 20.f, 0.1f);
  }
  for (int f = 0; f < 4; ++f) run(false);
  EXPECT_EQ(res.status, Status::BadImu);
  // A good accelerometer again recovers.
  run(true);
  EXPECT_EQ(res.status, Status::Ok);
}

TEST(AttitudeEstimator, ParamsValidationNamesEveryViolation) {
  AttitudeEstimator::Params P;
  P.max_imu_age_s = -1.0;
  P.complementary_tau_s = 0.f;
  P.accel_norm_tolerance = 20.f;
  P.R_camera_imu(0, 0) = 2.f;
  try {
    const AttitudeEstimator est(P);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_THAT(m, ::testing::HasSubstr(
                       "AttitudeEstimator::Params::max_imu_age_s = -1: must be in (0, 10]"));
    EXPECT_THAT(m, ::testing::HasSubstr(
                       "AttitudeEstimator::Params::complementary_tau_s = 0: must be in (0, 100]"));
    EXPECT_THAT(m, ::testing::HasSubstr("AttitudeEstimator::Params::accel_norm_tolerance = 20"));
    EXPECT_THAT(m, ::testing::HasSubstr("R_camera_imu"));
  }
  EXPECT_NO_THROW(AttitudeEstimator(AttitudeEstimator::Params{}));
}

// Every numeric field's documented range (attitude_estimator.hpp, docs/formats.md).
TEST(AttitudeEstimator, EveryParameterHasBothBounds) {
  using P = AttitudeEstimator::Params;
  using test::above;
  using test::expect_range;
  P b;
  expect_range(b, &P::max_imu_age_s, "max_imu_age_s", 1e-6, 0.0, 10.0, above(10.0), "in (0, 10]");
  expect_range(b, &P::future_tolerance_s, "future_tolerance_s", 0.0, -1e-6, 1.0, above(1.0),
               "in [0, 1]");
  expect_range(b, &P::accel_norm_tolerance, "accel_norm_tolerance", 1e-3f, 0.f,
               test::below(kGravity), kGravity, "in (0, 9.80665)");
  expect_range(b, &P::complementary_tau_s, "complementary_tau_s", 1e-3f, 0.f, 100.f, above(100.f),
               "in (0, 100]");
  expect_range(b, &P::max_gyro_only_s, "max_gyro_only_s", 1e-3, 0.0, 60.0, above(60.0),
               "in (0, 60]");
  expect_range(b, &P::gyro_bias_tau_s, "gyro_bias_tau_s", 0.f, -1e-3f, 1000.f, above(1000.f),
               "in [0, 1000] (0 = no bias estimate)");
}

}  // namespace
}  // namespace trav
