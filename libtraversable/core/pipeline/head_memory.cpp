#include "pipeline/head_memory.hpp"

#include <algorithm>
#include <cmath>

namespace trav::detail {

void HeadMemory::configure(int frames, int min_seen) {
  frames_ = frames;
  min_seen_ = min_seen;
  const auto n = static_cast<std::size_t>(frames > 0 ? kCells * kCells : 0);
  frame_.assign(n, 0);
  cm_.assign(n, 255);
  seen_.assign(n, 0);
  reset_ = true;
}

void HeadMemory::begin(double yaw_change_rad, double right_m, double forward_m) {
  if (!enabled()) return;
  if (reset_) {
    start_ = now_;
    x_ = y_ = heading_ = 0.0;
    reset_ = false;
  }
  ++now_;
  heading_ += yaw_change_rad;
  const double c = std::cos(heading_), sn = std::sin(heading_);
  x_ += right_m * c + forward_m * sn;
  y_ += -right_m * sn + forward_m * c;
  cos_ = static_cast<float>(c);
  sin_ = static_cast<float>(sn);
}

// A point of frame cell (x, y) (offsets from its centre in cells; x right, y forward of the
// present heading) in the dead-reckoned frame, and its slot of the toroidal grid (kCells a power of
// two: the mask wraps negative indices too).
std::size_t HeadMemory::slot(int x, int y, float ox, float oy) const {
  static_assert((kCells & (kCells - 1)) == 0, "the toroidal grid wraps by a mask");
  const float xc = kX0 + kCellM * (static_cast<float>(x) + 0.5f + ox);
  const float yc = kCellM * (static_cast<float>(y) + 0.5f + oy);
  const float X = static_cast<float>(x_) + xc * cos_ + yc * sin_;
  const float Y = static_cast<float>(y_) - xc * sin_ + yc * cos_;
  const int ix = static_cast<int>(std::floor(X / kCellM)) & (kCells - 1);
  const int iy = static_cast<int>(std::floor(Y / kCellM)) & (kCells - 1);
  return static_cast<std::size_t>(iy * kCells + ix);
}

bool HeadMemory::recall(int x, int y, float& height_m) const {
  if (!enabled()) return false;
  const std::size_t m = slot(x, y, 0.f, 0.f);
  const std::int32_t oldest = std::max(start_ + 1, now_ - frames_);
  if (frame_[m] < oldest || frame_[m] >= now_ || seen_[m] < min_seen_) return false;
  height_m = 0.01f * static_cast<float>(cm_[m]);
  return true;
}

// Four points of the cell, kInset cells from its centre on each axis: their lattice (gaps of 0.03
// and 0.07 m) leaves no slot of a remembered region empty however it is rotated (a cell's centre
// alone would leave one slot in a few at 30 deg), and widens the region by little.
void HeadMemory::remember(int x, int y, std::uint8_t height_cm) {
  if (!enabled()) return;
  constexpr float kInset = 0.15f;
  const std::int32_t oldest = std::max(start_ + 1, now_ - frames_);
  for (const float ox : {-kInset, kInset})
    for (const float oy : {-kInset, kInset}) {
      const std::size_t m = slot(x, y, ox, oy);
      if (frame_[m] == now_) {  // another point of this frame on the same slot
        cm_[m] = std::min(cm_[m], height_cm);
        continue;
      }
      const bool live = frame_[m] >= oldest;
      seen_[m] = live ? static_cast<std::uint8_t>(std::min(255, seen_[m] + 1)) : std::uint8_t{1};
      cm_[m] = live ? std::min(cm_[m], height_cm) : height_cm;
      frame_[m] = now_;
    }
}

}  // namespace trav::detail
