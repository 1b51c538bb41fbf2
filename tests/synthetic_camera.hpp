#pragma once
// The synthetic camera the ray-cast unit tests share: a 640x480 colour camera with the Kinect-like
// focal length 525 px and the principal point at the image centre, pitched down about its x axis.

#include <Eigen/Core>
#include <cmath>

#include "traversable/calibration.hpp"

namespace trav::test {

inline CameraIntrinsics vga_intrinsics() {
  CameraIntrinsics K;
  K.width = 640;
  K.height = 480;
  K.fx = K.fy = 525.0;
  K.cx = 319.5;
  K.cy = 239.5;
  return K;
}

// R_world_camera for a camera pitched down by pitch_deg. Columns: camera x (right), y (down),
// z (forward) in the world frame (x right, y forward, z up).
inline Eigen::Matrix3f pitched_camera(float pitch_deg) {
  const float p = pitch_deg * static_cast<float>(M_PI) / 180.f;
  Eigen::Matrix3f R;
  R.col(0) = Eigen::Vector3f(1, 0, 0);
  R.col(1) = Eigen::Vector3f(0, -std::sin(p), -std::cos(p));
  R.col(2) = Eigen::Vector3f(0, std::cos(p), -std::sin(p));
  return R;
}

// Pitched down by pitch_deg and rolled about the optical axis by roll_deg (right side down
// positive: the camera's x axis gains a downward component), R = R_pitch * Rz(roll).
inline Eigen::Matrix3f rolled_camera(float pitch_deg, float roll_deg) {
  const float r = roll_deg * static_cast<float>(M_PI) / 180.f;
  Eigen::Matrix3f Rz;
  Rz << std::cos(r), -std::sin(r), 0, std::sin(r), std::cos(r), 0, 0, 0, 1;
  return pitched_camera(pitch_deg) * Rz;
}

}  // namespace trav::test
