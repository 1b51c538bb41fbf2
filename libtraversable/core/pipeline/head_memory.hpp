#pragma once
// The Pipeline's head-clearance memory (Pipeline::Params::head_memory_frames,
// docs/stages/grower_and_sonifier.md "Head-clearance memory"): the ground cells found overhung
// (a table top, a shelf), kept over frames in a frame dead-reckoned from the IMU's heading change
// and the depth odometry's step (an assumed walking pace where it is not known), with the height of
// their lowest overhead point.
//
// Cells are those of the grower's head-clearance grid (SeededRegionGrower::kOverhangCells^2 cells
// of kOverhangCellM in the frame's world: x right from -kOverhangCells / 2 cells, y forward from
// the wearer). The memory itself is a toroidal grid of the same size and cell in the dead-reckoned
// frame: a cell of the frame's grid is remembered in the slots of four of its points and recalled
// from the slot of its centre (one cell's resolution). Fixed size, allocated by configure();
// nothing per frame.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "traversable/seeded_region_grower.hpp"

namespace trav::detail {

class HeadMemory {
 public:
  static constexpr int kCells = SeededRegionGrower::kOverhangCells;
  static constexpr float kCellM = SeededRegionGrower::kOverhangCellM;
  static constexpr float kX0 = -0.5f * kCells * kCellM;  ///< m: x of the frame grid's first column
  /// The frame cells the Pipeline looks at: +-kSpanX cells across, kSpanY ahead (+-4 m, 8 m: the
  /// ground RANSAC seeds and the grower decides by height lies well within it).
  static constexpr int kSpanX = 40, kSpanY = 80;

  /// frames: how long a cell is kept after it was last found overhung (0: off); min_seen: the
  /// frames of the memory in which it must have been found overhung to be recalled.
  void configure(int frames, int min_seen);
  bool enabled() const { return frames_ > 0; }
  /// The next begin() starts an empty memory at the origin (a frame without ground).
  void reset() { reset_ = true; }
  /// A new frame: the wearer turned right by yaw_change_rad and walked step_m along the new
  /// heading since the last one.
  void begin(double yaw_change_rad, double step_m) { begin(yaw_change_rad, 0.0, step_m); }
  /// A new frame: the wearer turned right by yaw_change_rad and stepped right_m to the right and
  /// forward_m forward of the new heading (a known motion: DepthOdometry's translation).
  void begin(double yaw_change_rad, double right_m, double forward_m);
  /// Cell (x, y) of this frame's grid: remembered (found overhung in at least min_seen frames of
  /// the last `frames`, not counting this one) and its lowest overhead height, m.
  bool recall(int x, int y, float& height_m) const;
  /// Cell (x, y) of this frame's grid was found overhung in this frame, its lowest overhead
  /// point height_cm above the ground (255: none seen, or higher).
  void remember(int x, int y, std::uint8_t height_cm);

 private:
  std::size_t slot(int x, int y, float ox, float oy) const;
  int frames_ = 0, min_seen_ = 1;
  std::vector<std::int32_t> frame_;  ///< per slot: the frame count when last found overhung
  std::vector<std::uint8_t> cm_;     ///< per slot: lowest overhead height, cm
  std::vector<std::uint8_t> seen_;   ///< per slot: frames of the memory it was found overhung in
  double x_ = 0.0, y_ = 0.0, heading_ = 0.0;  ///< m, m, rad (right of the dead-reckoned y axis)
  float cos_ = 1.f, sin_ = 0.f;
  std::int32_t now_ = 0, start_ = 0;  ///< frame count; slots written up to start_ are void
  bool reset_ = true;
};

}  // namespace trav::detail
