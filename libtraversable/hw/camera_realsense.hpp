#pragma once
// Private to trav::hw: the librealsense2 backend behind open_camera("realsense..."). Its source,
// camera_realsense.cpp, is compiled only when find_package(realsense2) succeeded
// (TRAV_HW_HAVE_REALSENSE2); no librealsense2 type appears here.

#include <string>

#include "traversable/camera_backends.hpp"
#include "traversable/log.hpp"

namespace trav::hw {

struct RealSenseParams {
  std::string serial;  ///< device serial number; empty = the first device found
  int width = 640;     ///< px of the depth, colour and IR streams, a mode the device offers
  int height = 480;    ///< px
  int fps = 30;        ///< frames per second of the video streams
  bool color = true;   ///< colour stream (BGR8)
  bool depth = true;   ///< depth stream (Z16 -> metres with the device's depth scale)
  bool ir = false;  ///< left/right infrared pair (Y8) as the Stereo stream; rectified by the device
  bool align = true;  ///< align depth to colour (rs2::align) when both are on
  enum class Imu { Off, IfPresent, Required } imu = Imu::IfPresent;  ///< accel + gyro of D435i/D455
};

/// Opens and starts the device. Throws InputError: "realsense: no device found (N devices
/// enumerated)", an unknown serial (listing the connected ones), a mode the device refuses
/// (librealsense2's message and the requested mode), a required IMU that is absent.
CameraStreams open_realsense(const RealSenseParams& params, LogSink* log);

}  // namespace trav::hw
