#pragma once
/// \file tum_source.hpp
/// Reads a TUM RGB-D sequence folder as distributed (docs/formats.md, "TUM RGB-D sequences"):
/// `rgb.txt`, `depth.txt`, optional `accelerometer.txt`, optional `groundtruth.txt`, optional
/// `gt/<stamp>.png` traversability masks, and the intrinsics from `calib.yaml` beside them or from
/// an override (a calib.yaml path or a preset name such as "tum-fr1").
///
/// Colour is the reference stream: every line of rgb.txt is one frame, in order. Each frame gets
///  - the depth frame with the nearest stamp when it is within TumOptions::max_association_dt_s
///    (else `depth` stays empty and the pipeline reports Status::InsufficientDepth);
///  - the accelerometer samples with stamps in (previous colour stamp, stamp] (the first frame:
///    (stamp - imu_window_s, stamp]), in the accelerometer's own frame; calib.yaml's
///    imu.R_camera_imu turns them into the camera frame (the tum-fr* presets carry the Kinect's);
///  - `gt/<stamp_str>.png` when that file exists.
/// Depth PNGs (uint16) become CV_32FC1 metres (value * depth.scale), 0 staying 0.
///
/// Errors. At construction (fatal): a missing folder, a missing or unreadable list file, a
/// malformed line ("rgb.txt:12: ..."), stamps not increasing within a list -> trav::InputError; no
/// calib.yaml and no override, or a bad calib.yaml -> trav::ConfigError. Per frame (the run goes
/// on): a missing or corrupt image, a wrong size or type -> Grab::FrameError with out.error and
/// out.stamp_str set.

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "traversable/export.hpp"
#include "traversable/frame_set_source.hpp"

namespace trav {

struct TumOptions {
  /// s, largest |colour stamp - depth stamp| for the pair to be associated; >= 0. 0.02 s is the
  /// default of TUM's own associate.py.
  double max_association_dt_s = 0.02;
  /// s, IMU window of the first frame, which has no previous colour stamp: samples in
  /// (stamp - imu_window_s, stamp]; > 0.
  double imu_window_s = 0.1;
  /// Read gt/<stamp>.png masks when the folder has a gt/ directory.
  bool read_ground_truth = true;

  /// Every violated rule ("TumOptions::max_association_dt_s = -1: must be >= 0"). Empty = valid.
  TRAV_EXPORT std::vector<std::string> validate() const;
};

/// One line of groundtruth.txt: pose of the colour camera's optical centre in the motion-capture
/// frame.
struct TumPose {
  Timestamp stamp = 0;                          ///< ns
  Eigen::Vector3d t = Eigen::Vector3d::Zero();  ///< m
  Eigen::Quaterniond q =
      Eigen::Quaterniond::Identity();  ///< unit quaternion (file order qx qy qz qw)
};

class TRAV_EXPORT TumSource : public FrameSetSource {
 public:
  /// `dir`: the sequence folder. `calib_override`: a preset name (calibration_preset_names()) or a
  /// calib.yaml path; empty = `dir`/calib.yaml, which must then exist. `log` may be null; it hears
  /// about skipped optional files.
  explicit TumSource(const std::string& dir, const std::string& calib_override = "",
                     TumOptions options = {}, LogSink* log = nullptr);
  ~TumSource() override;

  const Calibration& calibration() const override;
  std::string describe() const override;  ///< "tum:<dir>"
  std::optional<std::size_t> size() const override;
  bool seek(std::size_t index) override;
  bool seek_stamp(Timestamp stamp) override;
  bool has_ground_truth() const override;

  /// groundtruth.txt, empty when the folder has none.
  const std::vector<TumPose>& groundtruth() const;
  /// Number of colour frames that have an associated depth frame.
  std::size_t associated_depth_count() const;

 protected:
  Grab do_grab(FrameSet& out) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trav
