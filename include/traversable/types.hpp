#pragma once
/// \file types.hpp
/// Core value types shared by every stage.
///
/// Conventions (docs/architecture.md):
///  - Camera frame: OpenCV (x right, y down, z forward), metres. Pixel (u, v), origin top-left.
///  - World frame: gravity-aligned, origin on the ground directly below the camera (at the nominal
///    rig camera height), z up, y forward (horizontal projection of the optical axis), x right.
///  - Depth images inside the library: CV_32FC1 metres, **0 = no measurement**. Every stage also
///    treats NaN, +-inf and negative values as no measurement, so bad float input never counts.
///  - World clouds: CV_32FC3 (x, y, z) metres, NaN in all three channels where there is no point.
///  - Time: trav::Timestamp, int64 nanoseconds.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "traversable/export.hpp"
#include "traversable/hazards.hpp"

namespace trav {

/// Nanoseconds. Live sources use std::chrono::steady_clock; recordings keep the source's clock.
using Timestamp = std::int64_t;
constexpr Timestamp kNanosPerSecond = 1'000'000'000;
inline double to_seconds(Timestamp t) { return static_cast<double>(t) * 1e-9; }
inline Timestamp from_seconds(double s) {
  return static_cast<Timestamp>(s * 1e9 + (s >= 0 ? 0.5 : -0.5));
}

/// Standard gravity, m/s^2.
constexpr float kGravity = 9.80665f;

/// One inertial sample.
struct ImuSample {
  Timestamp stamp = 0;  ///< ns, same clock as the image streams
  Eigen::Vector3f accel =
      Eigen::Vector3f::Zero();  ///< m/s^2, IMU frame, specific force (+g up at rest)
  Eigen::Vector3f gyro = Eigen::Vector3f::Zero();  ///< rad/s, IMU frame; valid only if has_gyro
  bool has_gyro = false;
};

/// Per-frame outcome of a stage or of the whole pipeline. Anything but Ok means the frame's
/// traversable answer is *unknown* (never "clear").
enum class Status : std::uint8_t {
  Ok = 0,
  NoGround,           ///< no convincing ground plane in view
  InsufficientDepth,  ///< too few valid depth pixels to judge
  NoImu,              ///< no IMU samples for the frame
  StaleImu,           ///< newest IMU sample older than its bound
  BadImu,             ///< IMU data unusable (free fall, saturation, NaN)
  BadFrame,           ///< the frame could not be read or has the wrong size/type
  SteepGround,        ///< the best plane is too inclined to walk on
  NotReady,           ///< a stage has not seen enough input yet (warm-up)
};
TRAV_EXPORT const char* to_string(Status status);
/// True when a frame with this status can be used to report traversable area.
inline bool usable(Status status) { return status == Status::Ok; }

/// A plane n . x + d = 0 in the world frame, n a unit vector pointing up (n.z() > 0).
/// Signed height of a point above the plane: n . x + d.
struct Plane {
  Eigen::Vector3f n = Eigen::Vector3f::UnitZ();
  float d = 0.f;
  float height_of(const Eigen::Vector3f& p) const { return n.dot(p) + d; }
  /// Angle between n and world up, degrees.
  TRAV_EXPORT float inclination_deg() const;
};

/// Everything the pipeline needs for one instant: a reference (colour) frame, the streams matched
/// to it, and the IMU samples of the period that ended at the reference stamp. Images are
/// shared-buffer cv::Mat headers; a source may reuse its buffers between grabs.
struct FrameSet {
  std::size_t index = 0;  ///< 0-based position in the source
  Timestamp stamp = 0;    ///< reference (colour) timestamp, ns
  std::string
      stamp_str;  ///< the reference stamp exactly as the source gave it ("1305031102.175304")
  cv::Mat color;  ///< CV_8UC3 BGR, calibration().color size; may be empty in stereo-only mode
  cv::Mat depth;  ///< CV_32FC1 metres registered to colour, 0 = none; may be empty
  Timestamp depth_stamp = 0;   ///< ns, of the depth frame matched to the reference
  cv::Mat ir_left, ir_right;   ///< CV_8UC1 stereo pair (IR or passive), may be empty
  Timestamp stereo_stamp = 0;  ///< ns
  std::vector<ImuSample> imu;  ///< samples with stamp in (previous reference, stamp]; may be empty
  cv::Mat gt_mask;             ///< CV_8UC1 ground truth, 255 traversable, 0 not; empty when unknown
  cv::Mat gt_depth;  ///< CV_32FC1 true depth registered to colour (simulator only), may be empty
  cv::Mat gt_disparity;  ///< CV_32FC1 true disparity of ir_left, px, 0 = none (simulator only)
  /// True virtual scan from the noise-free geometry (simulator only); bins() == 0 when unknown.
  VirtualScan gt_scan;
  std::string error;  ///< non-empty when the frame could not be read (then images may be empty)
};

}  // namespace trav
