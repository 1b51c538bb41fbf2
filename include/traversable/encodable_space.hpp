#pragma once
/// \file encodable_space.hpp
/// The encodable space (Sound of Vision, Sec. "Encodable space", Table III): how near and how far
/// the rig sees the ground and objects at head level, from the sensor's field of view and depth
/// range, the camera height and the tilt **measured each frame** (the attitude from the IMU). What
/// lies outside it is unknown, never free.
///
/// Geometry (docs/stages/encodable_space.md). In the vertical half-plane at bearing b
/// (world frame: z up, y the horizontal projection of the optical axis, bearing positive right) a
/// point at horizontal distance x and height δ relative to the camera is *seen* when
///  - its ray lies inside the image (pixel edges: u in [-0.5, width - 0.5], v in [-0.5, height -
///  0.5]),
///    i.e. its depression angle θ = atan2(-δ, x) is inside [θ_min(b), θ_max(b)], the interval in
///    which that half-plane's rays cross the image (an interval: a plane through the apex cuts the
///    convex view pyramid in a convex wedge); found by bisection on the exact projection, so roll
///    and any principal point are handled;
///  - its depth along the optical axis, z = x (f·a) + δ (u·a) (f the bearing's horizontal
///  direction,
///    u up, a the optical axis, all in the world), is inside the depth range [min, max].
/// Then, at bearing b:
///  - d1: the nearest seen ground point (δ = -h): the lower FOV edge's ground intersection
///    h / tan θ_max, pushed out to where the ground's depth reaches the range minimum;
///  - d2: the farthest horizontal distance at which some point of a body obstacle (0.15 m to h +
///  0.3 m
///    above the ground) is seen, capped at the range maximum (a horizontal distance beyond the
///    sensor's range is never claimed, even where a tilted axis would allow it). Level camera or
///    Table III's 22.5° tilt: d2 = range maximum (5 m Structure Sensor, 10 m stereo);
///  - head_min: the nearest horizontal distance at which some point of an object at camera height
///    ±0.3 m is seen, and never less than the range minimum (Table III: 0.4 m, "the sensors'
///    minimum depth"; the exact nearest point can be a few cm nearer, so this errs on the safe
///    side: nearer than head_min the rig may not see a head-level object).
/// Table III (camera 1.70 m, tilt 22.5°): d1 = 1.70 m (Structure Sensor, VFOV 45°) and 1.04 m
/// (stereo, VFOV 72°), head level from 0.4 m, d2 5 m / 10 m; tests/encodable_space_test.cpp.

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/hazards.hpp"

namespace trav {

class TRAV_EXPORT EncodableSpace {
 public:
  struct Params {
    /// m, (0, 1]: lowest part of an obstacle the body would hit (DESIGN.md: 0.15 m).
    float body_min_height_m = 0.15f;
    /// m, [0, 1]: the body band reaches this far above the camera (DESIGN.md: h + 0.3 m).
    float body_above_camera_m = 0.3f;
    /// m, (0, 1]: head level is the camera height ± this (Sound of Vision: ±0.3 m).
    float head_band_m = 0.3f;
    /// Every violation, "EncodableSpace::Params::field = value: must be ..."; empty when valid.
    std::vector<std::string> validate() const;
  };

  /// Default Params (DESIGN.md's bands).
  EncodableSpace();
  /// Throws ConfigError listing every invalid field.
  explicit EncodableSpace(Params params);

  /// The limits at bearing `bearing_deg` (0 = straight ahead) for a camera with intrinsics `K`
  /// (the distortion is ignored: the nominal pinhole FOV), depth range `range_m` = [min, max] along
  /// the optical axis, attitude `R_world_camera` (camera -> gravity-aligned world, z up) and camera
  /// height `camera_height_m` above the ground. `known` is false (every distance 0) when the
  /// attitude is not a finite rotation or the height is not positive, i.e. when the tilt is
  /// unknown. A distance that does not exist (no ground in view, head level never seen) is
  /// VirtualScan::kNone. A few µs (bench/encodable_space_bench.cpp); allocates nothing.
  EncodableLimits operator()(const CameraIntrinsics& K, const std::array<double, 2>& range_m,
                             const Eigen::Matrix3f& R_world_camera, float camera_height_m,
                             float bearing_deg = 0.f) const;

  /// Only d1 at `bearing_deg` (kNone when no ground is in view there): for per-bin use by the scan;
  /// about 1 µs a bearing.
  static float ground_near_m(const CameraIntrinsics& K, const std::array<double, 2>& range_m,
                             const Eigen::Matrix3f& R_world_camera, float camera_height_m,
                             float bearing_deg);

  /// The paper's model: a camera of vertical FOV `vfov_deg` (centred principal point, no roll),
  /// tilted `tilt_deg` down, at `camera_height_m`, straight ahead.
  EncodableLimits from_vfov(double vfov_deg, const std::array<double, 2>& range_m,
                            double camera_height_m, double tilt_deg) const;

  /// The tilt Sound of Vision's rule recommends for a rig whose sensors have vertical FOVs
  /// `vfovs_deg` (all on one headgear, so one tilt): the largest downward tilt (the nearest ground
  /// in view) at which an object at camera height stays in every sensor's view, tilt = min_i(VFOV_i
  /// / 2). With the Structure Sensor (45°) and the stereo camera (72°): 22.5°. Throws ConfigError
  /// for an empty list or a FOV outside (0, 180).
  static double recommended_tilt_deg(const std::vector<double>& vfovs_deg);

  /// Height of a head-worn camera for a wearer `user_height_m` tall: eye height, 0.936 × stature
  /// (Drillis & Contini 1966 body-segment proportions); the rig sits at about eye level. Throws
  /// ConfigError outside [0.5, 2.5] m.
  static double camera_height_for_user(double user_height_m);

  /// Measured tilt (downward pitch of the optical axis, deg) and roll (rotation about the optical
  /// axis, right side down positive, deg) of an attitude R = Yaw * Pitch(tilt) * Rz(roll); NaN when
  /// R is not finite.
  static float tilt_deg(const Eigen::Matrix3f& R_world_camera);
  static float roll_deg(const Eigen::Matrix3f& R_world_camera);

  const Params& params() const { return params_; }

 private:
  Params params_;
};

}  // namespace trav
