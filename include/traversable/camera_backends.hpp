#pragma once
/// \file camera_backends.hpp
/// One entry point for every camera of trav::hw, by URI (docs/hardware.md):
///
///   openni2[:DEVICE_URI][?width=640&height=480&fps=30&color=1&depth=1&registration=1]
///   uvc-stereo:/dev/videoN[?width=1280&height=480&fps=30]   (width = the whole side-by-side frame)
///   sbs:PATH[?fps=0]        side-by-side frames replayed from an image folder or a video file
///   realsense[:SERIAL][?width=640&height=480&fps=30&color=1&depth=1&ir=0&imu=auto&align=1]
///
/// open_camera() returns the streams of one device, ready to be moved into a SensorSet for
/// SensorSync (a device such as OpenNI2 gives two streams, a RealSense up to four). Backends that
/// were not compiled in (OpenNI2 without libopenni2-dev, RealSense without librealsense2) answer
/// with an InputError saying so; camera_schemes() lists what this build has.
///
/// Also here: the pure conversion used by the depth backends, and the side-by-side replay source
/// (the twin of the UVC camera that runs without hardware).

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "traversable/calibration.hpp"
#include "traversable/frame_set_source.hpp"
#include "traversable/hw_export.hpp"
#include "traversable/log.hpp"
#include "traversable/sensor_source.hpp"
#include "traversable/sensor_sync.hpp"

namespace trav::hw {

/// A camera URI taken apart: "scheme[:target][?key=value&...]".
struct CameraUri {
  std::string scheme;  ///< "openni2", "uvc-stereo", "sbs", "realsense"
  std::string target;  ///< device path, device URI, serial or file path; may be empty
  std::map<std::string, std::string> options;  ///< key=value pairs after '?'
};

/// Splits `uri`. Throws ConfigError naming the URI when an option is not key=value or the scheme
/// is empty. The scheme is not checked against the known ones here (see is_camera_uri()).
TRAV_HW_EXPORT CameraUri parse_camera_uri(const std::string& uri);

/// True when `uri`'s scheme is one of the camera schemes above (compiled in or not), i.e. when
/// open_camera() is the function that should handle it.
TRAV_HW_EXPORT bool is_camera_uri(const std::string& uri);

/// The schemes this build can open ("uvc-stereo", "sbs", and "openni2"/"realsense" when built).
TRAV_HW_EXPORT std::vector<std::string> camera_schemes();

/// The streams of one opened camera. Null members are streams the device does not have or that
/// were not requested. Rates are the nominal ones the device was configured for (0 = no stream),
/// for SensorSync::StreamParams::rate_hz.
struct CameraStreams {
  std::string uri;  ///< the URI that was opened
  std::unique_ptr<ImageStreamSource> color, depth, stereo;
  std::unique_ptr<ImuSource> imu;  ///< a camera's own IMU (RealSense D435i/D455), else null
  double color_hz = 0.0, depth_hz = 0.0, stereo_hz = 0.0, imu_hz = 0.0;  ///< Hz
  /// Depth is already in the colour camera's geometry (OpenNI2 hardware registration, RealSense
  /// align); when false and both exist, DepthRegistration must register depth to colour.
  bool depth_registered = false;

  /// Moves every non-null stream into the same slot of `set`. Throws ConfigError when a slot of
  /// `set` is already taken (two devices claiming the same role).
  void move_into(SensorSet& set);
  /// Sets rate_hz of the streams present here in `params` (the others are left alone).
  void apply_rates(SensorSync::Params& params) const;
};

/// Opens the camera named by `uri` (see the file comment). Throws ConfigError for a malformed URI
/// or an unknown option (listing the known ones) and InputError when the device is missing, busy,
/// does not offer the requested mode, or its backend is not compiled in. `log` (may be null) gets
/// one Info line describing what was opened (and Warn when hardware registration is unavailable).
TRAV_HW_EXPORT CameraStreams open_camera(const std::string& uri, LogSink* log = nullptr);

/// A live FrameSetSource over one camera (and an optional separate IMU, e.g. from
/// imu_backends.hpp): open_camera(uri) + SyncedSource, what `trav-run --source CAMERA_URI [--imu
/// IMU_URI]` needs. `sync` gives the policy (tolerance, stall timeout, overflow, capacities; start
/// from SensorSync::Params::structure(), stereo_only() or dual()); its rates are replaced by what
/// the device offers: streams the camera does not have are switched off, the camera's rates set.
/// The IMU is the camera's own when it has one and `imu` is null; with neither, the IMU stream is
/// off (frames then carry no IMU window). `calib` describes the cameras (colour size is checked per
/// frame). Throws what open_camera and SyncedSource throw, and ConfigError when both the camera
/// and `imu` supply an IMU, or an IMU is present but sync.imu.rate_hz is 0 and the camera gave
/// none.
TRAV_HW_EXPORT std::unique_ptr<FrameSetSource> open_camera_source(
    const std::string& uri, const Calibration& calib, SensorSync::Params sync,
    std::unique_ptr<ImuSource> imu = nullptr, LogSink* log = nullptr);

/// Raw depth in device units (CV_16UC1, any stride) to metres (CV_32FC1): out = raw *
/// metres_per_unit, 0 ("no measurement") stays 0. OpenNI2's DEPTH_1_MM is 0.001, a RealSense
/// reports its own depth scale (0.001 on D400, 0.0001 on D405). Throws InputError for another type
/// or an empty image, ConfigError for a scale that is not in (0, 1].
TRAV_HW_EXPORT void depth_to_metres(const cv::Mat& raw, double metres_per_unit, cv::Mat& out);

/// A device timestamp in (fractional) milliseconds, as librealsense2 gives it, to ns, rounded to
/// the nearest ns.
TRAV_HW_EXPORT Timestamp device_ms_to_ns(double ms);

/// Side-by-side stereo frames (left half = left eye) replayed from an image folder (every .png,
/// .jpg, .jpeg, .pgm, .ppm, .bmp, .tif, .tiff file, in name order) or a video file (any container
/// OpenCV's VideoCapture reads), split into a grey left/right pair exactly as the UVC camera does
/// (trav::hw::split_side_by_side). Frames are stamped on the steady clock when grabbed, like the
/// live camera; with `fps` > 0 they are paced at that rate (sleeping at most the grab's timeout,
/// NotYet until the next frame is due). After the last frame: Gone.
class TRAV_HW_EXPORT SideBySideReplaySource final : public ImageStreamSource {
 public:
  struct Params {
    std::string path;  ///< an image folder or a video file, must exist
    double fps = 0.0;  ///< pacing, frames per second, [0, 240]; 0 = as fast as grabbed
    std::vector<std::string> validate() const;
  };
  /// Reads the first frame to learn the size. Throws ConfigError (Params) or InputError (path
  /// missing, folder without images, unreadable video, or a first frame of odd width).
  explicit SideBySideReplaySource(Params params);
  ~SideBySideReplaySource() override;
  StreamKind kind() const override { return StreamKind::Stereo; }
  cv::Size frame_size() const override;
  std::string describe() const override;
  /// Frames in the folder; for a video the container's frame count (0 when it does not say).
  std::size_t frames() const;

 protected:
  SourceStatus do_grab(StreamFrame& out, std::chrono::nanoseconds timeout) override;

 private:
  struct Impl;  // the file list or OpenCV video reader, and the replay state (camera_backends.cpp)
  std::unique_ptr<Impl> impl_;
};

}  // namespace trav::hw
