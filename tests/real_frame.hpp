// Real RGB-D frames from ../shared/data without an IMU log (tests/real_frames_test.cpp,
// tests/door_detector_real_test.cpp): the accelerometer samples a head-worn IMU would have reported
// are built from a least-squares plane fitted to a floor region picked by hand in the image, with
// 0.05 m/s^2 of deterministic noise. The stage under test gets only colour, depth, intrinsics and
// those samples.
#pragma once

#include <Eigen/Dense>
#include <cmath>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/types.hpp"

namespace trav::test {

inline std::string data_path(const std::string& rel) {
  return std::string(TRAV_DATA_DIR) + "/" + rel;
}

// Plane through the valid depth pixels of `rois`: returns the unit normal pointing towards the
// camera (= world up in the camera frame) and the camera's height above the plane.
inline bool fit_floor(const cv::Mat& depth, const CameraIntrinsics& K,
                      const std::vector<cv::Rect>& rois, Eigen::Vector3f& up, float& height) {
  std::vector<Eigen::Vector3f> pts;
  for (const cv::Rect& roi : rois) {
    for (int v = roi.y; v < roi.y + roi.height; ++v) {
      for (int u = roi.x; u < roi.x + roi.width; ++u) {
        const float z = depth.at<float>(v, u);
        if (z > 0.f) {
          pts.emplace_back(static_cast<float>((u - K.cx) / K.fx) * z,
                           static_cast<float>((v - K.cy) / K.fy) * z, z);
        }
      }
    }
  }
  if (pts.size() < 200) return false;
  Eigen::Vector3f c = Eigen::Vector3f::Zero();
  for (const auto& p : pts) c += p;
  c /= static_cast<float>(pts.size());
  Eigen::Matrix3f cov = Eigen::Matrix3f::Zero();
  for (const auto& p : pts) cov += (p - c) * (p - c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> es(cov);
  Eigen::Vector3f n = es.eigenvectors().col(0);
  if (n.dot(-c) < 0.f) n = -n;  // towards the camera
  up = n;
  height = n.dot(-c);
  return true;
}

// The 200 Hz accelerometer samples of the last 30 ms before `f.stamp` for a camera whose world up
// is `up` (camera axes), with 0.05 m/s^2 of noise from a fixed seed.
inline void add_still_imu(FrameSet& f, const Eigen::Vector3f& up) {
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.f, 0.05f);
  f.imu.clear();
  for (int i = 0; i < 7; ++i) {
    ImuSample s;
    s.stamp = f.stamp - (30 - 5 * i) * 1'000'000;
    s.accel = up * kGravity + Eigen::Vector3f(noise(rng), noise(rng), noise(rng));
    f.imu.push_back(s);
  }
}

}  // namespace trav::test
