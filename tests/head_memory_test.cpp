// The Pipeline's head-clearance memory (libtraversable/core/pipeline/head_memory.hpp; Pipeline::
// Params::head_memory_frames, docs/stages/grower_and_sonifier.md "Head-clearance memory"): known
// motions in, the remembered cells where geometry puts them out.
#include "pipeline/head_memory.hpp"

#include <cmath>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

namespace trav::detail {
namespace {

constexpr int kC = HeadMemory::kCells;
constexpr float kCell = HeadMemory::kCellM;

// The frame-grid cell holding the ground point (x right, y forward), m.
int cx(double x) { return static_cast<int>(std::floor((x - HeadMemory::kX0) / kCell)); }
int cy(double y) { return static_cast<int>(std::floor(y / kCell)); }

bool recalled(const HeadMemory& m, double x, double y, float* h = nullptr) {
  float height = 0.f;
  const bool r = m.recall(cx(x), cy(y), height);
  if (h != nullptr) *h = height;
  return r;
}

TEST(HeadMemory, WalkingStraightOnBringsATableTopNearer) {
  // A table top's cell 1.45 m right, 2.55 m ahead, seen 0.74 m up in two frames; the wearer then
  // walks 15 frames at 30 frames per metre (0.5 m) without seeing it.
  HeadMemory m;
  m.configure(30, 2);
  m.begin(0.0, 1.0 / 30);
  m.remember(cx(1.45), cy(2.55), 74);
  EXPECT_FALSE(recalled(m, 1.45, 2.55));  // this frame's own: never recalled in the same frame
  m.begin(0.0, 0.0);
  EXPECT_FALSE(recalled(m, 1.45, 2.55));  // found in one frame only (min_seen 2)
  m.remember(cx(1.45), cy(2.55), 76);     // the lowest point is kept: 0.74 m
  for (int k = 0; k < 15; ++k) m.begin(0.0, 1.0 / 30);
  float h = 0.f;
  EXPECT_TRUE(recalled(m, 1.45, 2.05, &h));  // 0.5 m nearer
  EXPECT_FLOAT_EQ(h, 0.74f);
  EXPECT_FALSE(recalled(m, 1.45, 2.55));  // no longer where it was
  EXPECT_FALSE(recalled(m, 1.45, 1.85));
  EXPECT_FALSE(recalled(m, 1.25, 2.05));
}

// A known motion (the depth odometry's step, right and forward of the new heading): a table top's
// cell 0.55 m right, 2.05 m ahead; the wearer steps 0.3 m right and 0.2 m forward, then turns 90
// deg right on the spot: the cell is 0.25 m right, 1.85 m ahead after the step, and after the turn
// 1.85 m to the left (x -1.85), 0.25 m ahead.
TEST(HeadMemory, AKnownSidewaysStepMovesItTheOtherWay) {
  HeadMemory m;
  m.configure(30, 1);
  m.begin(0.0, 0.0, 0.0);
  m.remember(cx(0.55), cy(2.05), 90);
  m.begin(0.0, 0.3, 0.2);
  EXPECT_TRUE(recalled(m, 0.25, 1.85));
  EXPECT_FALSE(recalled(m, 0.55, 2.05));
  EXPECT_FALSE(recalled(m, 0.55, 1.85)) << "a forward step alone would leave it here";
  m.begin(M_PI / 2, 0.0, 0.0);
  EXPECT_TRUE(recalled(m, -1.85, 0.25));
  // ...and a step along the new heading (forward, now the old right) of 0.1 m, with 0.1 m left.
  m.begin(0.0, -0.1, 0.1);
  EXPECT_TRUE(recalled(m, -1.75, 0.15));
  EXPECT_FALSE(recalled(m, -1.85, 0.25));
}

// The centres of the frame cells recalled (over the span the Pipeline looks at).
std::vector<std::pair<double, double>> recalled_cells(const HeadMemory& m) {
  std::vector<std::pair<double, double>> out;
  float h = 0.f;
  for (int y = 0; y < HeadMemory::kSpanY; ++y)
    for (int x = kC / 2 - HeadMemory::kSpanX; x < kC / 2 + HeadMemory::kSpanX; ++x)
      if (m.recall(x, y, h))
        out.emplace_back(HeadMemory::kX0 + kCell * (x + 0.5), kCell * (y + 0.5));
  return out;
}

TEST(HeadMemory, TurningRightMovesItLeft) {
  // A table top's 0.3 m square of cells centred 2.05 m straight ahead (x 0.05); the wearer turns
  // 30 deg right on the spot (the IMU's yaw): its centre is now 30 deg left of the heading, at
  // (0.05 cos 30 - 2.05 sin 30, 0.05 sin 30 + 2.05 cos 30) = (-0.982, 1.800). Recalled: the cells
  // whose centres lie in the rotated square, give or take a cell (0.1 m) at its edges, and every
  // cell whose centre is inside it by more than that.
  HeadMemory m;
  m.configure(30, 1);
  m.begin(0.0, 0.0);
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy) m.remember(cx(0.05) + dx, cy(2.05) + dy, 80);
  EXPECT_EQ(recalled_cells(m).size(), 0u);  // this frame's own: never recalled in the same frame
  m.begin(0.0, 0.0);
  EXPECT_EQ(recalled_cells(m).size(), 9u);
  m.begin(30.0 * M_PI / 180.0, 0.0);
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  const double ex = 0.05 * c - 2.05 * s, ey = 0.05 * s + 2.05 * c;
  EXPECT_NEAR(ex, -0.982, 0.001);
  EXPECT_NEAR(ey, 1.800, 0.001);
  // A point's coordinates along the square's rotated axes, from its centre.
  auto along = [&](double x, double y) {
    return std::pair<double, double>{(x - ex) * c - (y - ey) * s, (x - ex) * s + (y - ey) * c};
  };
  const auto cells = recalled_cells(m);
  EXPECT_GE(cells.size(), 7u);
  EXPECT_LE(cells.size(), 14u);
  for (const auto& [x, y] : cells) {
    const auto [a, b] = along(x, y);
    EXPECT_LE(std::max(std::abs(a), std::abs(b)), 0.15 + 0.1) << x << " " << y;
  }
  for (int y = 0; y < HeadMemory::kSpanY; ++y)
    for (int x = kC / 2 - HeadMemory::kSpanX; x < kC / 2 + HeadMemory::kSpanX; ++x) {
      const auto [a, b] = along(HeadMemory::kX0 + kCell * (x + 0.5), kCell * (y + 0.5));
      float h = 0.f;
      if (std::max(std::abs(a), std::abs(b)) < 0.15 - 0.05) {
        EXPECT_TRUE(m.recall(x, y, h)) << x << " " << y;
      }
    }
  EXPECT_FALSE(recalled(m, 0.05, 2.05));
  // ... and turning back left finds the nine cells straight ahead again.
  m.begin(-30.0 * M_PI / 180.0, 0.0);
  const auto back = recalled_cells(m);
  EXPECT_EQ(back.size(), 9u);
  for (const auto& [x, y] : back) {
    EXPECT_LE(std::abs(x - 0.05), 0.1 + 1e-4);
    EXPECT_LE(std::abs(y - 2.05), 0.1 + 1e-4);
  }
}

TEST(HeadMemory, KeptForItsFramesAndEndedByAFrameWithoutGround) {
  HeadMemory m;
  m.configure(5, 1);
  m.begin(0.0, 0.0);
  m.remember(cx(0.5), cy(2.0), 74);
  for (int k = 0; k < 5; ++k) {
    m.begin(0.0, 0.0);
    EXPECT_TRUE(recalled(m, 0.5, 2.0)) << "frame " << k + 1 << " after";
  }
  m.begin(0.0, 0.0);
  EXPECT_FALSE(recalled(m, 0.5, 2.0));  // 6 frames after: gone
  // Remembered again, then a frame without ground (reset): the next frame starts empty.
  m.remember(cx(0.5), cy(2.0), 74);
  m.reset();
  m.begin(0.0, 0.0);
  EXPECT_FALSE(recalled(m, 0.5, 2.0));
  // Off: nothing is kept.
  HeadMemory off;
  off.configure(0, 1);
  off.begin(0.0, 0.0);
  off.remember(cx(0.5), cy(2.0), 74);
  off.begin(0.0, 0.0);
  EXPECT_FALSE(recalled(off, 0.5, 2.0));
}

TEST(HeadMemory, TheGridWrapsOnALongWalk) {
  // 40 m walked (the toroidal grid is 25.6 m): a cell remembered then is found 1 m nearer after
  // 30 more frames, and nothing remembered 30 m ago comes back.
  HeadMemory m;
  m.configure(60, 1);
  m.begin(0.0, 0.0);
  m.remember(cx(-0.35), cy(1.55), 90);
  for (int k = 0; k < 1200; ++k) m.begin(0.0, 1.0 / 30);
  EXPECT_FALSE(recalled(m, -0.35, 1.55));
  m.remember(cx(-0.35), cy(2.55), 90);
  for (int k = 0; k < 30; ++k) m.begin(0.0, 1.0 / 30);
  EXPECT_TRUE(recalled(m, -0.35, 1.55));
  EXPECT_FALSE(recalled(m, -0.35, 2.55));
}

}  // namespace
}  // namespace trav::detail
