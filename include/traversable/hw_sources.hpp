#pragma once
/// \file hw_sources.hpp
/// trav::hw's schemes for the SourceRegistry (source_registry.hpp), added by an explicit call:
///
///   live (cameras, camera_backends.hpp): openni2[:URI][?...], uvc-stereo:/dev/videoN[?...],
///                                         sbs:PATH[?fps=F], realsense[:SERIAL][?...]
///   imu (imu_backends.hpp):              lpms:PATH, mpu6050:PATH (I2C address 0x68), text:PATH
///
/// A camera has no calibration of its own here: SourceRegistry::Context::calib (a calib.yaml or a
/// preset) is required. Its depth must be registered to colour by the device (live mode has no
/// software registration). Its hints say Environment::Unknown.

#include "traversable/hw_export.hpp"
#include "traversable/source_registry.hpp"

namespace trav::hw {

/// Adds the schemes above to `registry`. Throws ConfigError when one of them is registered already
/// (e.g. a second call).
TRAV_HW_EXPORT void register_sources(SourceRegistry& registry);

/// SourceRegistry::core() with register_sources(): every scheme this build can name.
TRAV_HW_EXPORT SourceRegistry all_sources();

}  // namespace trav::hw
