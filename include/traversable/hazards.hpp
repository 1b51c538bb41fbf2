#pragma once
/// \file hazards.hpp
/// Value types for what stands in the way of the walker (DESIGN.md, "Contracts for what comes after
/// the ground"): the encodable space of a frame, the virtual scan and the obstacle list. They are
/// the shared vocabulary of EncodableSpace, ObstacleDetector, the simulator's ground truth, the
/// audio hazard channel and trav-run's frames.jsonl keys `encodable`, `scan` and `obstacles`.
///
/// Conventions (DESIGN.md):
///  - Bearing: degrees in the world's horizontal plane, 0 = the horizontal projection of the
///  optical
///    axis, **positive = right** (world +x), i.e. bearing = atan2(x, y) of a world point.
///  - Distance: horizontal metres from the point on the ground below the camera.
///  - Heights: metres above the ground plane of that frame; `h` = the camera's height above it.

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "traversable/export.hpp"

namespace trav {

/// Where the depth of an obstacle came from ("source" in frames.jsonl).
enum class HazardSource : std::uint8_t {
  Depth,   ///< sensor (structured-light / ToF) depth
  Stereo,  ///< depth from stereo matching
  Fused,   ///< both (dual mode)
};
TRAV_EXPORT const char* to_string(HazardSource s);  ///< "depth" | "stereo" | "fused"

/// What an obstacle is to a walker ("kind" in frames.jsonl).
enum class HazardKind : std::uint8_t {
  Body,     ///< a surface between 0.15 m and h + 0.3 m that the body would hit
  Head,     ///< an overhang: between h - 0.5 m and h + 0.3 m, free space below it down to 0.5 m
            ///< above the ground, at least 0.15 m deep (the cane passes under it)
  Dropoff,  ///< the edge where the ground the wearer stands on falls away by more than 0.10 m
};
TRAV_EXPORT const char* to_string(HazardKind k);  ///< "body" | "head" | "dropoff"

/// The encodable space of one frame (Sound of Vision, Table III): what the sensor can see of the
/// ground and at head level, from its FOV, depth range, the camera height and the measured tilt.
/// frames.jsonl: `"encodable": {"d1_m", "d2_m", "head_min_m"}` (null values when !known).
struct EncodableLimits {
  bool known = false;  ///< false when the tilt is unknown (no/stale IMU): nothing is encodable
  float d1_m = 0.f;    ///< m, nearest ground point in view (straight ahead)
  float d2_m = 0.f;    ///< m, far limit (the depth range's far end)
  float head_min_m =
      0.f;  ///< m, nearest distance at which an object at camera height +-0.3 m is seen
  float tilt_deg =
      0.f;  ///< deg, downward pitch of the optical axis below the horizontal (measured)
  float roll_deg = 0.f;  ///< deg, roll about the optical axis (measured; right side down positive)
  float camera_height_m = 0.f;  ///< m, camera height above the ground used for the limits
};

/// A virtual scan (like a planar laser scan): per bearing bin the nearest body obstacle, overhang
/// and drop-off edge, and whether the bin can be judged at all. Nothing outside the encodable space
/// is ever reported as free. frames.jsonl: `"scan": {"from_deg", "bin_deg", "body", "head",
/// "dropoff", "unknown"}` with null for kNone.
///
/// Bins cover the colour camera's nominal horizontal FOV: bin i spans bearings
/// [from_deg + i * bin_deg, from_deg + (i + 1) * bin_deg).
struct VirtualScan {
  /// "Nothing of this kind within d2" (null in JSON). Only meaningful where !unknown[i].
  static constexpr float kNone = std::numeric_limits<float>::infinity();

  float from_deg = 0.f;        ///< deg, left edge of bin 0 (-HFOV/2 for a centred principal point)
  float bin_deg = 0.f;         ///< deg, > 0, width of every bin
  std::vector<float> body;     ///< m, nearest body surface per bin, kNone if none within d2
  std::vector<float> head;     ///< m, nearest overhang per bin, kNone if none
  std::vector<float> dropoff;  ///< m, nearest drop-off edge per bin, kNone if none
  std::vector<std::uint8_t> unknown;  ///< 1 = the bin cannot be judged (no data, outside the
                                      ///< encodable space before d2, stale input)

  int bins() const { return static_cast<int>(body.size()); }
  /// Resizes to `n` bins (capacity reused), every bin unknown with kNone distances.
  void reset(int n, float from, float width) {
    from_deg = from;
    bin_deg = width;
    body.assign(static_cast<std::size_t>(n), kNone);
    head.assign(static_cast<std::size_t>(n), kNone);
    dropoff.assign(static_cast<std::size_t>(n), kNone);
    unknown.assign(static_cast<std::size_t>(n), 1);
  }
  /// Bin of a bearing, or -1 outside the scan.
  int bin_of(float bearing_deg) const {
    if (!(bin_deg > 0.f)) return -1;
    const float f = (bearing_deg - from_deg) / bin_deg;
    if (!(f >= 0.f) || f >= static_cast<float>(bins())) return -1;
    return static_cast<int>(f);
  }
  /// Bearing of bin i's centre, degrees.
  float centre_deg(int i) const { return from_deg + (static_cast<float>(i) + 0.5f) * bin_deg; }
};

/// One obstacle ("obstacles" in frames.jsonl).
struct Obstacle {
  int id = 0;  ///< stable while the obstacle is tracked; >= 1
  HazardKind kind = HazardKind::Body;
  float bearing_deg = 0.f;  ///< deg, centre
  float from_deg = 0.f;     ///< deg, left edge (from_deg <= bearing_deg <= to_deg)
  float to_deg = 0.f;       ///< deg, right edge
  float distance_m = 0.f;   ///< m, horizontal distance of the nearest point
  float width_m = 0.f;      ///< m, lateral extent
  float bottom_m = 0.f;     ///< m above the ground (drop-off: negative, the depth of the fall)
  float top_m = 0.f;        ///< m above the ground
  HazardSource source = HazardSource::Depth;
  /// Frames since the obstacle was last measured (0 = measured this frame). A tracked obstacle that
  /// went nearer than the sensor's minimum range is kept ("memorised", Sound of Vision) for a
  /// short, documented time with age > 0.
  int age_frames = 0;
};

/// The colour camera's nominal horizontal bearing limits from its intrinsics, degrees: the left
/// edge of pixel 0 and the right edge of pixel width-1 (from_deg < 0 < to_deg for a principal point
/// inside the image).
struct BearingRange {
  float from_deg = 0.f;
  float to_deg = 0.f;
};
inline BearingRange nominal_bearings(double fx, double cx, int width) {
  constexpr double kDeg = 180.0 / 3.14159265358979323846;
  return {static_cast<float>(-std::atan2(cx + 0.5, fx) * kDeg),
          static_cast<float>(std::atan2(width - 0.5 - cx, fx) * kDeg)};
}

}  // namespace trav
