// trav::hw's schemes in the SourceRegistry: the cameras of camera_backends.hpp as live sources and
// the IMUs of imu_backends.hpp. See hw_sources.hpp.
#include "traversable/hw_sources.hpp"

#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>

#include "traversable/calibration.hpp"
#include "traversable/camera_backends.hpp"
#include "traversable/errors.hpp"
#include "traversable/imu_backends.hpp"

namespace trav::hw {
namespace {

Calibration calibration_from(const std::string& calib) {
  const std::vector<std::string> presets = calibration_preset_names();
  if (std::find(presets.begin(), presets.end(), calib) != presets.end())
    return calibration_preset(calib);
  return load_calibration(calib);
}

// The camera's streams as a SensorSet; `sync` (first open only) gets the device's rates.
SensorSet open_camera_set(const std::string& uri, LogSink* log, SensorSync::Params* sync) {
  CameraStreams cam = open_camera(uri, log);
  if (cam.color && cam.depth && !cam.depth_registered) {
    throw InputError("source '" + uri +
                     "': depth is not registered to colour by the device; live mode needs "
                     "hardware registration");
  }
  if (sync != nullptr) {
    sync->color.rate_hz = sync->depth.rate_hz = sync->stereo.rate_hz = sync->imu.rate_hz = 0.0;
    cam.apply_rates(*sync);
  }
  SensorSet set;
  cam.move_into(set);
  return set;
}

SourceRegistry::LiveSensors open_camera_live(const SourceUri& u,
                                             const SourceRegistry::Context& ctx) {
  if (ctx.calib.empty() && !ctx.calibrating) {
    throw ConfigError("source '" + u.uri + "': a live camera needs --calib (calib.yaml or preset)");
  }
  SourceRegistry::LiveSensors live;
  if (!ctx.calib.empty()) live.calibration = calibration_from(ctx.calib);
  // Opened now: its rates decide the sync. open() hands this set over; reopen() opens the device
  // again (throwing while it is away).
  auto first = std::make_shared<SensorSet>(open_camera_set(u.uri, ctx.log, &live.sync));
  live.open = [first](Timestamp) { return std::move(*first); };
  const std::string uri = u.uri;
  LogSink* log = ctx.log;
  live.reopen = [uri, log]() { return open_camera_set(uri, log, nullptr); };
  return live;
}

SourceRegistry::Imu open_imu(const SourceUri& u, const SourceRegistry::Context&) {
  if (u.target.empty()) {
    throw ConfigError("source '" + u.uri + "': nothing after '" + u.scheme + ":' (" + u.scheme +
                      ":PATH)");
  }
  UriOptions(u, {}).throw_if_problems();
  SourceRegistry::Imu imu;
  if (u.scheme == "lpms") {
    imu.rate_hz = 100.0;
    imu.source = std::make_unique<LpmsSource>(u.target, LpmsSource::Params{});
  } else if (u.scheme == "mpu6050") {
    Mpu6050Source::Params p;
    imu.rate_hz = p.sample_rate_hz;
    constexpr std::uint8_t kMpuAddress = 0x68;  // AD0 low, the breakout-board default
    imu.source =
        std::make_unique<Mpu6050Source>(std::make_unique<I2cDevBus>(u.target, kMpuAddress), p);
  } else {
    imu.rate_hz = 100.0;
    imu.source = std::make_unique<TextImuSource>(u.target, TextImuSource::Params{});
  }
  return imu;
}

}  // namespace

void register_sources(SourceRegistry& registry) {
  registry.add_live("openni2",
                    "openni2[:URI][?width=W&height=H&fps=F&color=0|1&depth=0|1&registration=0|1]",
                    open_camera_live);
  registry.add_live("uvc-stereo", "uvc-stereo:/dev/videoN[?width=W&height=H&fps=F]",
                    open_camera_live);
  registry.add_live("sbs", "sbs:PATH[?fps=F]", open_camera_live);
  registry.add_live("realsense",
                    "realsense[:SERIAL][?width=W&height=H&fps=F&color=0|1&depth=0|1&ir=0|1&imu="
                    "auto|0|1&align=0|1]",
                    open_camera_live);
  registry.add_imu("lpms", "lpms:PATH", open_imu);
  registry.add_imu("mpu6050", "mpu6050:PATH", open_imu);
  registry.add_imu("text", "text:PATH", open_imu);
}

SourceRegistry all_sources() {
  SourceRegistry r = SourceRegistry::core();
  register_sources(r);
  return r;
}

}  // namespace trav::hw
