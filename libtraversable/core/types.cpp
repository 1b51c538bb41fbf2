#include "traversable/types.hpp"

#include <algorithm>
#include <cmath>

#include "traversable/calibration.hpp"
#include "traversable/hazards.hpp"
#include "traversable/log.hpp"

namespace trav {

const char* to_string(Status status) {
  switch (status) {
    case Status::Ok:
      return "ok";
    case Status::NoGround:
      return "no_ground";
    case Status::InsufficientDepth:
      return "insufficient_depth";
    case Status::NoImu:
      return "no_imu";
    case Status::StaleImu:
      return "stale_imu";
    case Status::BadImu:
      return "bad_imu";
    case Status::BadFrame:
      return "bad_frame";
    case Status::SteepGround:
      return "steep_ground";
    case Status::NotReady:
      return "not_ready";
  }
  return "unknown";
}

const char* to_string(LogLevel level) {
  switch (level) {
    case LogLevel::Debug:
      return "debug";
    case LogLevel::Info:
      return "info";
    case LogLevel::Warn:
      return "warn";
    case LogLevel::Error:
      return "error";
  }
  return "?";
}

const char* to_string(HazardSource s) {
  switch (s) {
    case HazardSource::Depth:
      return "depth";
    case HazardSource::Stereo:
      return "stereo";
    case HazardSource::Fused:
      return "fused";
  }
  return "?";
}

const char* to_string(HazardKind k) {
  switch (k) {
    case HazardKind::Body:
      return "body";
    case HazardKind::Head:
      return "head";
    case HazardKind::Dropoff:
      return "dropoff";
  }
  return "?";
}

float Plane::inclination_deg() const {
  const float c = std::clamp(n.normalized().z(), -1.f, 1.f);
  return std::acos(c) * 180.f / static_cast<float>(M_PI);
}

double CameraIntrinsics::hfov_deg() const {
  if (fx <= 0) return 0.0;
  return (std::atan2(cx + 0.5, fx) + std::atan2(width - cx - 0.5, fx)) * 180.0 / M_PI;
}

double CameraIntrinsics::vfov_deg() const {
  if (fy <= 0) return 0.0;
  return (std::atan2(cy + 0.5, fy) + std::atan2(height - cy - 0.5, fy)) * 180.0 / M_PI;
}

}  // namespace trav
