#pragma once
/// \file calibration.hpp
/// Camera, depth, stereo, IMU and rig calibration, and its `calib.yaml` form (docs/formats.md).
/// `calib.yaml` is OpenCV FileStorage YAML (`%YAML:1.0`); unknown keys are an error and every
/// missing or invalid key is reported at once in one trav::ConfigError.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "traversable/export.hpp"

namespace trav {

/// Largest image side calib.yaml accepts (px), checked before any image buffer is sized from it:
/// 4096 covers every depth, stereo and colour camera the library is used with (<= 1920 today) while
/// keeping one 16-bit frame under 32 MB. Images read from files are held to the same bound.
constexpr int kMaxImageSide = 4096;

/// Pinhole intrinsics with optional OpenCV radial-tangential distortion.
struct CameraIntrinsics {
  int width = 0;                 ///< px, in [1, kMaxImageSide]
  int height = 0;                ///< px, in [1, kMaxImageSide]
  double fx = 0.0;               ///< px, > 0
  double fy = 0.0;               ///< px, > 0
  double cx = 0.0;               ///< px, principal point, inside the image
  double cy = 0.0;               ///< px
  std::array<double, 5> dist{};  ///< k1, k2, p1, p2, k3 (OpenCV order); all zero = none

  bool has_distortion() const {
    for (double k : dist)
      if (k != 0.0) return true;
    return false;
  }
  cv::Matx33d K() const { return {fx, 0, cx, 0, fy, cy, 0, 0, 1}; }
  TRAV_EXPORT double hfov_deg() const;  ///< horizontal field of view, degrees
  TRAV_EXPORT double vfov_deg() const;  ///< vertical field of view, degrees
};

/// How depth images are encoded and where they live.
struct DepthCalibration {
  double scale = 0.001;             ///< metres per uint16 unit (TUM: 0.0002), > 0
  bool registered_to_color = true;  ///< depth pixels already correspond to colour pixels
  CameraIntrinsics intrinsics;      ///< depth camera intrinsics, used when !registered_to_color
  Eigen::Matrix4d T_color_depth =
      Eigen::Matrix4d::Identity();  ///< depth frame -> colour frame, metres
  /// m, `depth.range_m: [min, max]` (optional): depth along the optical axis the sensor measures,
  /// 0 < min < max <= 100. Default [0.4, 5.0]: the Structure Sensor of Sound of Vision (Table III:
  /// head-level objects from its 0.4 m minimum, far limit 5 m). Presets: tum-* [0.5, 4.5] (Kinect
  /// v1), sim [0.4, 4.0] (the simulator's indoor model). Used by EncodableSpace.
  std::array<double, 2> range_m{0.4, 5.0};
};

/// A stereo pair (IR or passive). `present` is false when calib.yaml has no `stereo` section.
struct StereoCalibration {
  bool present = false;
  double baseline = 0.0;       ///< metres, > 0
  CameraIntrinsics rectified;  ///< intrinsics of the rectified left image (= right)
  /// Extrinsics of the rectified left camera in the colour camera frame (left -> colour), metres.
  Eigen::Matrix4d T_color_left = Eigen::Matrix4d::Identity();
  /// Optional raw (unrectified) calibration; when `has_raw` the pair is rectified with
  /// cv::stereoRectify and remap tables built once.
  bool has_raw = false;
  CameraIntrinsics left_raw, right_raw;
  Eigen::Matrix3d R_right_left = Eigen::Matrix3d::Identity();  ///< rotation left -> right
  Eigen::Vector3d t_right_left = Eigen::Vector3d::Zero();  ///< translation left -> right, metres
  /// m, `stereo.range_m: [min, max]` (optional): depth range in which stereo depth is used and
  /// encodable, 0 < min < max <= 100. Default [0.4, 10.0]: Sound of Vision's stereo camera (Table
  /// III).
  std::array<double, 2> range_m{0.4, 10.0};
  /// `stereo.kind: active|passive` (optional): whether the pair sees a projected IR pattern
  /// (active) or only the scene's own texture (passive). Unknown when absent; ScenarioSelector then
  /// picks the matcher preset from the environment (outdoors the projector is drowned by sunlight).
  enum class Kind : std::uint8_t { Unknown, Active, Passive };
  Kind kind = Kind::Unknown;
};

/// Where the rig is used, when calib.yaml or a recording states it (`rig.environment`).
enum class RigEnvironment : std::uint8_t { Unknown, Indoor, Outdoor };

struct Calibration {
  CameraIntrinsics color;    ///< required
  DepthCalibration depth;    ///< required (`depth: { scale, registered_to_color }`)
  StereoCalibration stereo;  ///< optional
  Eigen::Matrix3d R_camera_imu = Eigen::Matrix3d::Identity();  ///< IMU frame -> colour camera frame
  double camera_height = 1.5;  ///< rig.camera_height: metres above ground when worn, in (0, 3]
  /// `rig.environment: indoor|outdoor` (optional): stated by the recording or the user; it fixes
  /// ScenarioSelector's indoor/outdoor decision (an explicit command-line preset still wins).
  RigEnvironment environment = RigEnvironment::Unknown;
};

/// Exact, field-by-field equality (used by the save/load round-trip test). Stereo fields are
/// compared only when `stereo.present`, the raw stereo calibration only when `stereo.has_raw`.
TRAV_EXPORT bool operator==(const CameraIntrinsics& a, const CameraIntrinsics& b);
TRAV_EXPORT bool operator==(const Calibration& a, const Calibration& b);
inline bool operator!=(const Calibration& a, const Calibration& b) { return !(a == b); }

/// Every violated rule, one string each ("color.fx = -1: must be > 0"). Empty = valid.
TRAV_EXPORT std::vector<std::string> validate(const Calibration& calib);
/// Reads and validates `path`. Throws ConfigError naming the file and listing every problem
/// (missing file, malformed YAML, unknown key, missing key, wrong type, out-of-range value).
TRAV_EXPORT Calibration load_calibration(const std::string& path);
/// Same as load_calibration but from YAML text; `context` names the source in messages.
TRAV_EXPORT Calibration parse_calibration(const std::string& yaml_text, const std::string& context);
/// Writes `calib` as calib.yaml; load_calibration(save_calibration(c)) == c. Throws InputError if
/// the file cannot be written.
TRAV_EXPORT void save_calibration(const Calibration& calib, const std::string& path);

/// Named presets: "tum-fr1", "tum-fr2", "tum-fr3" (published TUM RGB-D intrinsics, depth scale
/// 1/5000), "sim" (the simulator's camera). Throws ConfigError listing the known names.
TRAV_EXPORT Calibration calibration_preset(const std::string& name);
TRAV_EXPORT std::vector<std::string> calibration_preset_names();

}  // namespace trav
