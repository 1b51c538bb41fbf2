#pragma once
// Door and distractor scenes for the DoorDetector tests: a wall with an opening (open, ajar or
// closed door; a window, a niche, a corridor corner, a gap beside a pillar, a wide passage, a
// cabinet), a room behind it, seen by the ray-cast camera of rect_scene.hpp pitched down 5 deg
// (a walker looking ahead), with per-view ground truth.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "rect_scene.hpp"
#include "traversable/door_detector.hpp"

namespace trav::test {

constexpr float kDoorPitchDeg = 5.f;

enum class Opening { Open, Ajar, Closed, Window, Niche, Corner, PillarGap, Passage, Cabinet };

struct DoorTruth {
  Eigen::Vector3f centre;  ///< floor point at the middle of the opening, on the wall plane
  Eigen::Vector3f u;       ///< along the wall (unit)
  float width_m, height_m;
  DoorState state;
  float bearing_deg() const { return std::atan2(centre.x(), centre.y()) * 57.2957795f; }
  float distance_m() const { return std::hypot(centre.x(), centre.y()); }
};

struct DoorView {
  std::vector<Rect> rects;
  std::vector<DoorTruth> doors;  ///< the real doors (open, ajar, closed); distractors have none
};

/// A wall whose opening's floor centre is at bearing `bearing_deg`, `dist_m` away, the wall turned
/// by `yaw_deg` (0: facing the camera), the opening `width_m` wide and `height_m` high.
inline DoorView door_view(Opening kind, float dist_m, float bearing_deg, float yaw_deg,
                          float width_m, float height_m = 2.05f, float ajar_deg = 50.f) {
  constexpr float kRad = 3.14159265f / 180.f;
  const float b = bearing_deg * kRad, y = yaw_deg * kRad;
  const Eigen::Vector3f C(dist_m * std::sin(b), dist_m * std::cos(b), 0.f);
  const Eigen::Vector3f u(std::cos(y), std::sin(y), 0.f);
  const Eigen::Vector3f n(std::sin(y), -std::cos(y), 0.f);  // towards the camera
  const Eigen::Vector3f z(0, 0, 1);
  const float top = 2.6f, L = 4.f, hw = 0.5f * width_m;
  const auto seg = [&](float a0, float a1, float z0, float z1, float off = 0.f) {
    return Rect{C + a0 * u + z0 * z + off * n, (a1 - a0) * u, (z1 - z0) * z};
  };
  DoorView v;
  v.rects.push_back(floor_rect(-12.f, 12.f, -1.f, 14.f));
  // The room behind: a wall parallel 3 m behind.
  v.rects.push_back(seg(-L - 3.f, L + 3.f, 0.f, top, -3.f));
  switch (kind) {
    case Opening::Corner:  // the wall ends at the opening's left edge
      v.rects.push_back(seg(-L, -hw, 0.f, top));
      return v;
    case Opening::PillarGap:  // a gap without lintel, a pillar 0.4 m wide beside it
      v.rects.push_back(seg(-L, -hw, 0.f, top));
      v.rects.push_back(seg(hw, hw + 0.4f, 0.f, top));
      v.rects.push_back(seg(hw + 1.4f, L, 0.f, top));
      return v;
    default:
      break;
  }
  v.rects.push_back(seg(-L, -hw, 0.f, top));
  v.rects.push_back(seg(hw, L, 0.f, top));
  v.rects.push_back(seg(-hw, hw, height_m, top));
  DoorTruth t{C, u, width_m, height_m, DoorState::Open};
  switch (kind) {
    case Opening::Open:
    case Opening::Passage:
      if (kind == Opening::Open) v.doors.push_back(t);
      break;
    case Opening::Ajar: {
      const float a = ajar_deg * kRad;
      const Eigen::Vector3f dir = std::cos(a) * u - std::sin(a) * n;  // swung away from the camera
      v.rects.push_back(Rect{C - hw * u, width_m * dir, height_m * z});
      t.state = DoorState::Ajar;
      v.doors.push_back(t);
      break;
    }
    case Opening::Closed:
      v.rects.push_back(seg(-hw, hw, 0.f, height_m, -0.02f));
      t.state = DoorState::Closed;
      v.doors.push_back(t);
      break;
    case Opening::Window:  // wall below the sill at 0.9 m
      v.rects.push_back(seg(-hw, hw, 0.f, 0.9f));
      break;
    case Opening::Niche:  // 0.3 m deep, closed at the back, sides and top
      v.rects.push_back(seg(-hw, hw, 0.f, height_m, -0.3f));
      v.rects.push_back(Rect{C - hw * u, -0.3f * n, height_m * z});
      v.rects.push_back(Rect{C + hw * u, -0.3f * n, height_m * z});
      break;
    case Opening::Cabinet:  // the opening filled flush, a cabinet 0.5 m deep in front of the wall
      v.rects.push_back(seg(-hw, hw, 0.f, height_m));
      v.rects.push_back(seg(-hw, hw, 0.f, 2.0f, 0.5f));
      v.rects.push_back(Rect{C - hw * u, 0.5f * n, 2.0f * z});
      v.rects.push_back(Rect{C + hw * u, 0.5f * n, 2.0f * z});
      break;
    default:
      break;
  }
  return v;
}

/// True when the opening's four corners project inside the image (2 px margin).
inline bool fully_in_view(const DoorTruth& t) {
  const CameraIntrinsics K = vga_intrinsics();
  const Eigen::Matrix3f R = pitched_camera(kDoorPitchDeg);
  const Eigen::Vector3f c(0, 0, kSceneCameraHeight);
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector3f p = t.centre + ((k & 1) ? 0.5f : -0.5f) * t.width_m * t.u +
                              ((k & 2) ? t.height_m : 0.f) * Eigen::Vector3f::UnitZ();
    const Eigen::Vector3f q = R.transpose() * (p - c);
    if (q.z() <= 0.1f) return false;
    const double uu = K.fx * q.x() / q.z() + K.cx, vv = K.fy * q.y() / q.z() + K.cy;
    if (uu < 2 || uu > K.width - 3 || vv < 2 || vv > K.height - 3) return false;
  }
  return true;
}

}  // namespace trav::test
