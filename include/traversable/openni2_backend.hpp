#pragma once
/// \file openni2_backend.hpp
/// OpenNI2 depth + colour streams (Structure Sensor PS1080, Asus Xtion, Kinect v1) as
/// ImageStreamSources. Built only where the OpenNI2 development package was found
/// (TRAV_HW_HAVE_OPENNI2, set by target trav::hw); the header is empty otherwise. OpenNI2's types
/// never appear here.
///
/// Per stream: the device's frame timestamps (microseconds, device clock) are mapped onto the
/// steady clock with DeviceClockMapper; depth (1 mm units) is converted to CV_32FC1 metres, colour
/// (RGB888) to BGR. Mirroring is switched off, depth-to-colour registration is switched on when the
/// device supports it (then `registered` is true), and depth/colour frame sync is requested.
/// A read error after start means the device is gone (Gone); a timeout is NotYet.
///
/// OpenNI::initialize() is process-wide by nature; it is called on first use and never shut down
/// by this library (a second initialize() is harmless, an early shutdown would kill other users).

#ifdef TRAV_HW_HAVE_OPENNI2

#include <memory>
#include <string>
#include <vector>

#include "traversable/hw_export.hpp"
#include "traversable/sensor_source.hpp"

namespace trav::hw {

/// URIs of the connected OpenNI2 devices (empty when none). Throws InputError if OpenNI2 cannot be
/// initialised.
TRAV_HW_EXPORT std::vector<std::string> openni2_device_uris();

struct OpenNI2Params {
  std::string uri;           ///< device URI from openni2_device_uris(); empty = the first device
  int width = 640;           ///< px, a mode the device offers (checked at open)
  int height = 480;          ///< px
  int fps = 30;              ///< frames per second, a mode the device offers
  bool color = true;         ///< open the colour stream
  bool depth = true;         ///< open the depth stream
  bool registration = true;  ///< ask for hardware depth-to-colour registration when supported
  std::vector<std::string> validate() const;
};

struct OpenNI2Streams {
  std::string uri;                           ///< the device actually opened
  bool registered = false;                   ///< depth is hardware-registered to colour
  std::unique_ptr<ImageStreamSource> depth;  ///< null when not requested
  std::unique_ptr<ImageStreamSource> color;  ///< null when not requested
};

/// Opens the device and starts the streams. Throws ConfigError (Params) or InputError: "openni2:
/// no device connected" when none is, the URI and OpenNI2's message when it cannot be opened, and
/// the offered modes when the requested one is missing.
TRAV_HW_EXPORT OpenNI2Streams open_openni2(const OpenNI2Params& params);

}  // namespace trav::hw

#endif  // TRAV_HW_HAVE_OPENNI2
