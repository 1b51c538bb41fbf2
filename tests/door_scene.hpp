#pragma once
// Door and distractor scenes for the DoorDetector tests: a wall with an opening (open, ajar or
// closed door; a window, a niche, a corridor corner, a gap beside a pillar, a wide passage, a
// free-standing cabinet, a built-in wardrobe, a poster, a lift's doors), a room behind it, seen
// by the ray-cast camera of rect_scene.hpp pitched down 5 deg (a walker looking ahead), in depth
// and colour, with per-view ground truth.
//
// A closed door is built as it is hung: a leaf 1 cm behind the wall's face, `gap_m` (5-10 mm)
// narrower than the opening on both sides and at the top, a dark frame rebate 4 cm behind the
// face seen through those gaps, and a lever handle 5 cm proud of the leaf on the latch side; the
// leaf's colour differs from the wall's by a palette (wood, grey-blue, dark green, or the wall's
// own shade 15 % darker, where the gaps carry most of the edge). Depth alone does not tell it
// from the wall.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "rect_scene.hpp"
#include "traversable/door_detector.hpp"

namespace trav::test {

constexpr float kDoorPitchDeg = 5.f;

enum class Opening {
  Open,
  Ajar,
  Closed,
  Window,
  Niche,
  Corner,
  PillarGap,
  Passage,
  Cabinet,   ///< a free-standing two-leaf cabinet 0.5 m deep in front of a plain wall
  Wardrobe,  ///< built in, flush: two leaves floor to ceiling, no lintel
  Poster,    ///< printed on the wall, no depth step
  Lift,      ///< centre-opening steel doors in a steel frame, flush, a call panel beside
};
inline const char* name_of(Opening k) {
  static const char* const n[] = {"open",   "ajar",    "closed",  "window",   "niche",  "corner",
                                  "pillar", "passage", "cabinet", "wardrobe", "poster", "lift"};
  return n[static_cast<int>(k)];
}

/// What varies besides the geometry of door_view.
struct DoorLook {
  int palette = 0;             ///< wall colour (palette % 3) and leaf colour ((palette / 3) % 4)
  float gap_m = 0.008f;        ///< a closed door's (or a wardrobe's, a lift's) gaps
  float niche_depth_m = 0.3f;  ///< a niche's depth
  bool handle_right = true;    ///< the latch side of a closed door
};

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
                          float width_m, float height_m = 2.05f, float ajar_deg = 50.f,
                          const DoorLook& look = {}) {
  constexpr float kRad = 3.14159265f / 180.f;
  const float b = bearing_deg * kRad, y = yaw_deg * kRad;
  const Eigen::Vector3f C(dist_m * std::sin(b), dist_m * std::cos(b), 0.f);
  const Eigen::Vector3f u(std::cos(y), std::sin(y), 0.f);
  const Eigen::Vector3f n(std::sin(y), -std::cos(y), 0.f);  // towards the camera
  const Eigen::Vector3f z(0, 0, 1);
  const float top = 2.6f, L = 4.f, hw = 0.5f * width_m;
  const cv::Vec3b walls[] = {{215, 215, 210}, {170, 200, 215}, {200, 212, 190}};
  const cv::Vec3b wc = walls[look.palette % 3];
  const cv::Vec3b leaves[] = {
      {60, 100, 140},
      {140, 110, 90},
      {70, 95, 60},
      {static_cast<std::uint8_t>(wc[0] * 0.85f), static_cast<std::uint8_t>(wc[1] * 0.85f),
       static_cast<std::uint8_t>(wc[2] * 0.85f)}};
  const cv::Vec3b lc = leaves[(look.palette / 3) % 4];
  const cv::Vec3b dark{45, 45, 50}, metal{150, 150, 155}, steel{175, 175, 180};
  cv::Vec3b colour = wc;  // of the next segments
  const auto seg = [&](float a0, float a1, float z0, float z1, float off = 0.f) {
    return Rect{C + a0 * u + z0 * z + off * n, (a1 - a0) * u, (z1 - z0) * z, colour};
  };
  DoorView v;
  v.rects.push_back(floor_rect(-12.f, 12.f, -1.f, 14.f));
  v.rects.back().colour = cv::Vec3b(120, 125, 130);
  // The room behind: a wall parallel 3 m behind.
  colour = cv::Vec3b(160, 160, 160);
  v.rects.push_back(seg(-L - 3.f, L + 3.f, 0.f, top, -3.f));
  colour = wc;
  switch (kind) {
    case Opening::Corner:  // the wall ends at the opening's left edge
      v.rects.push_back(seg(-L, -hw, 0.f, top));
      return v;
    case Opening::PillarGap:  // a gap without lintel, a pillar 0.4 m wide beside it
      v.rects.push_back(seg(-L, -hw, 0.f, top));
      v.rects.push_back(seg(hw + 0.4f + 1.0f, L, 0.f, top));
      colour = lc;
      v.rects.push_back(seg(hw, hw + 0.4f, 0.f, top));
      return v;
    case Opening::Poster: {  // a plain wall with a print on it, 1 mm proud
      v.rects.push_back(seg(-L, L, 0.f, top));
      colour = lc;
      v.rects.push_back(seg(-hw, hw, 0.9f, 0.9f + std::min(1.0f, 0.9f * width_m), 0.001f));
      colour = cv::Vec3b(230, 230, 230);  // its white margin
      v.rects.push_back(
          seg(-hw - 0.03f, hw + 0.03f, 0.87f, 0.93f + std::min(1.0f, 0.9f * width_m), 0.0005f));
      return v;
    }
    case Opening::Wardrobe: {  // two leaves up to the ceiling, flush, in the wall's opening
      v.rects.push_back(seg(-L, -hw, 0.f, top));
      v.rects.push_back(seg(hw, L, 0.f, top));
      const float g = look.gap_m;
      colour = dark;
      v.rects.push_back(seg(-hw, hw, 0.f, top, -0.04f));
      colour = lc;
      v.rects.push_back(seg(-hw + g, -0.5f * g, 0.02f, top, -0.01f));
      v.rects.push_back(seg(0.5f * g, hw - g, 0.02f, top, -0.01f));
      colour = metal;
      v.rects.push_back(seg(-0.06f, -0.04f, 0.95f, 1.35f, 0.03f));
      v.rects.push_back(seg(0.04f, 0.06f, 0.95f, 1.35f, 0.03f));
      return v;
    }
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
    case Opening::Closed: {
      const float g = look.gap_m;
      colour = dark;
      v.rects.push_back(seg(-hw, hw, 0.f, height_m, -0.04f));  // the frame's rebate
      colour = lc;
      v.rects.push_back(seg(-hw + g, hw - g, 0.f, height_m - g, -0.01f));
      colour = metal;  // lever handle at 1.0 m, 5 cm proud of the leaf
      const float s = look.handle_right ? 1.f : -1.f;
      const float h0 = s * (hw - g - 0.16f), h1 = s * (hw - g - 0.04f);
      v.rects.push_back(seg(std::min(h0, h1), std::max(h0, h1), 1.0f, 1.025f, 0.04f));
      t.state = DoorState::Closed;
      v.doors.push_back(t);
      break;
    }
    case Opening::Lift: {  // steel frame 5 cm, two steel leaves 1 cm back, centre gap 1 cm
      colour = steel;
      v.rects.push_back(seg(-hw - 0.05f, -hw, 0.f, height_m + 0.05f, 0.001f));
      v.rects.push_back(seg(hw, hw + 0.05f, 0.f, height_m + 0.05f, 0.001f));
      v.rects.push_back(seg(-hw, hw, height_m, height_m + 0.05f, 0.001f));
      colour = dark;
      v.rects.push_back(seg(-hw, hw, 0.f, height_m, -0.04f));
      colour = metal;
      v.rects.push_back(seg(-hw, -0.005f, 0.f, height_m, -0.01f));
      v.rects.push_back(seg(0.005f, hw, 0.f, height_m, -0.01f));
      colour = steel;  // the call panel
      v.rects.push_back(seg(hw + 0.2f, hw + 0.28f, 0.95f, 1.1f, 0.005f));
      break;
    }
    case Opening::Window:  // wall below the sill at 0.9 m
      v.rects.push_back(seg(-hw, hw, 0.f, 0.9f));
      break;
    case Opening::Niche: {  // niche_depth_m deep, closed at the back, sides and top
      const float dn = look.niche_depth_m;
      const cv::Vec3b inner(static_cast<std::uint8_t>(wc[0] * 0.9f),
                            static_cast<std::uint8_t>(wc[1] * 0.9f),
                            static_cast<std::uint8_t>(wc[2] * 0.9f));
      colour = inner;
      v.rects.push_back(seg(-hw, hw, 0.f, height_m, -dn));
      v.rects.push_back(Rect{C - hw * u, -dn * n, height_m * z, inner});
      v.rects.push_back(Rect{C + hw * u, -dn * n, height_m * z, inner});
      v.rects.push_back(Rect{C - hw * u + height_m * z, -dn * n, width_m * u, inner});
      break;
    }
    case Opening::Cabinet: {  // the opening filled flush, a cabinet 0.5 m deep in front of it
      v.rects.push_back(seg(-hw, hw, 0.f, height_m));
      colour = dark;  // the gap between its two leaves, 1 mm proud of the front
      v.rects.push_back(seg(-0.004f, 0.004f, 0.f, 2.0f, 0.501f));
      colour = lc;
      v.rects.push_back(seg(-hw, hw, 0.f, 2.0f, 0.5f));
      v.rects.push_back(Rect{C - hw * u, 0.5f * n, 2.0f * z, lc});
      v.rects.push_back(Rect{C + hw * u, 0.5f * n, 2.0f * z, lc});
      break;
    }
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
