// VerticalPlaneBarrier: known geometry in, known answer out. A floor with walls beside it is
// ray-cast analytically (camera 1.5 m above the floor, pitched down 25 deg, depth only to 4 m
// camera-z), so the near part of each wall has depth and its far part has colour only: the case the
// stage exists for.
#include "traversable/vertical_plane_barrier.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <limits>
#include <vector>

#include "params_range.hpp"
#include "synthetic_camera.hpp"
#include "traversable/errors.hpp"
#include "traversable/seeded_region_grower.hpp"

namespace trav {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
enum Surface : std::uint8_t { kNone = 0, kFloor, kWall, kBox };

// Vertical wall x = x, for y in [y0, y1], z in [0, top].
struct SideWall {
  float x, y0, y1, top;
};
// Axis-aligned box on the floor.
struct Box {
  float x0, x1, y0, y1, top;
};
struct Scene {
  std::vector<SideWall> walls;
  std::vector<Box> boxes;
  float depth_max = 4.f;  // camera-z beyond this: no depth
  float floor_end_y = 30.f;
  std::uint8_t grey = 150;  // one colour for everything: only geometry tells them apart
};
struct Rendered {
  cv::Mat color, depth, cloud, prelim, surface;
  CameraIntrinsics K;
  Eigen::Matrix3f R;
  Plane plane;
  float h = 1.5f;
};

// A corridor 3 m wide: both walls (3 m high) run from behind the camera to 20 m, their near part
// inside the depth range.
Scene corridor_3m() {
  Scene sc;
  sc.walls.push_back({-1.5f, -1.f, 20.f, 3.f});
  sc.walls.push_back({1.5f, -1.f, 20.f, 3.f});
  return sc;
}

Rendered render(const Scene& sc) {
  Rendered out;
  out.K = test::vga_intrinsics();
  out.R = test::pitched_camera(25.f);
  out.color.create(480, 640, CV_8UC3);
  out.depth.create(480, 640, CV_32FC1);
  out.cloud.create(480, 640, CV_32FC3);
  out.prelim.create(480, 640, CV_8UC1);
  out.surface.create(480, 640, CV_8UC1);
  const Eigen::Vector3f c(0, 0, out.h);
  cv::RNG rng(7);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      // camera-frame ray with z = 1: the hit parameter t is the camera depth
      const Eigen::Vector3f r =
          out.R * Eigen::Vector3f(static_cast<float>((u - out.K.cx) / out.K.fx),
                                  static_cast<float>((v - out.K.cy) / out.K.fy), 1.f);
      float best = 1e9f;
      Surface id = kNone;
      if (r.z() < 0) {
        const float t = -c.z() / r.z();
        if (c.y() + t * r.y() < sc.floor_end_y) {
          best = t;
          id = kFloor;
        }
      }
      for (const SideWall& w : sc.walls) {
        if (std::fabs(r.x()) < 1e-9f) continue;
        const float t = (w.x - c.x()) / r.x();
        const Eigen::Vector3f q = c + t * r;
        if (t > 0 && t < best && q.y() >= w.y0 && q.y() <= w.y1 && q.z() >= 0 && q.z() <= w.top) {
          best = t;
          id = kWall;
        }
      }
      for (const Box& b : sc.boxes) {
        float t0 = 0.f, t1 = 1e9f;
        const float lo[3] = {b.x0, b.y0, 0.f}, hi[3] = {b.x1, b.y1, b.top};
        bool hit = true;
        for (int k = 0; k < 3 && hit; ++k) {
          if (std::fabs(r[k]) < 1e-9f) {
            hit = c[k] >= lo[k] && c[k] <= hi[k];
            continue;
          }
          float ta = (lo[k] - c[k]) / r[k], tb = (hi[k] - c[k]) / r[k];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
          hit = t0 <= t1;
        }
        if (hit && t0 > 0 && t0 < best) {
          best = t0;
          id = kBox;
        }
      }
      const Eigen::Vector3f q = c + best * r;
      const bool valid = id != kNone && best <= sc.depth_max;
      const std::uint8_t g = static_cast<std::uint8_t>(
          std::clamp(sc.grey + static_cast<int>(rng.gaussian(3.0)), 0, 255));
      out.color.at<cv::Vec3b>(v, u) = cv::Vec3b(g, g, g);
      out.surface.at<std::uint8_t>(v, u) = id;
      // depth noise as a structured-light sensor's at this range (sigma ~ 1.5 mm * z^2)
      const float z = valid ? best * (1.f + static_cast<float>(rng.gaussian(0.0015 * best))) : 0.f;
      out.depth.at<float>(v, u) = z;
      const Eigen::Vector3f qn = c + (valid ? z : 0.f) * r;
      out.cloud.at<cv::Vec3f>(v, u) =
          valid ? cv::Vec3f(qn.x(), qn.y(), qn.z()) : cv::Vec3f(kNaN, kNaN, kNaN);
      out.prelim.at<std::uint8_t>(v, u) = valid && std::fabs(q.z()) < 0.03f ? 255 : 0;
    }
  }
  return out;
}

struct BarRun {
  VerticalPlaneBarrier::Workspace ws;
  VerticalPlaneBarrier::Result res;
};

void bar(const Rendered& r, BarRun& run, VerticalPlaneBarrier::Params p = {}) {
  VerticalPlaneBarrier stage(p);
  stage({r.cloud, r.depth, r.plane, r.K, r.R, r.h}, run.ws, run.res);
}

struct Count {
  long total = 0, hit = 0;
  double frac() const {
    return total > 0 ? static_cast<double>(hit) / static_cast<double>(total) : 0.0;
  }
};
// Pixels of `id` without depth, and how many of them are set in `mask`.
Count no_depth(const Rendered& r, const cv::Mat& mask, Surface id) {
  Count c;
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      if (r.surface.at<std::uint8_t>(v, u) != id || r.depth.at<float>(v, u) > 0.f) continue;
      ++c.total;
      c.hit += mask.at<std::uint8_t>(v, u) != 0;
    }
  }
  return c;
}

// A corridor 3 m wide: both walls run from behind the camera to 20 m, their near part inside the
// depth range. The ray-plane test must bar (nearly) all of their no-depth pixels and no floor
// pixel.
TEST(VerticalPlaneBarrier, WallsBeyondTheDepthRangeAreBarredFloorIsNot) {
  const Scene sc = corridor_3m();
  const Rendered r = render(sc);
  BarRun run;
  bar(r, run);
  ASSERT_EQ(run.res.num_walls, 2);
  for (int k = 0; k < 2; ++k) {
    const VerticalPlaneBarrier::Wall& w = run.res.walls[static_cast<std::size_t>(k)];
    EXPECT_NEAR(std::fabs(w.normal.x()), 1.f, 0.01f);
    EXPECT_NEAR(std::fabs(w.normal.dot(w.origin)), 1.5f, 0.03f)
        << "wall " << k << " at the wrong x";
    // dir's sign is the fit's: the far end is the one with the larger y.
    const bool far_is_max = (w.origin + w.dir * w.s_max).y() > (w.origin + w.dir * w.s_min).y();
    EXPECT_TRUE(far_is_max ? w.extended_max : w.extended_min)
        << "the far end is cut by the depth range";
    EXPECT_FALSE(far_is_max ? w.extended_min : w.extended_max)
        << "the near end leaves the image, not the range";
  }
  EXPECT_NEAR(run.res.depth_reach_m, 4.f, 0.1f);
  const Count wall = no_depth(r, run.res.barrier, kWall);
  const Count floor = no_depth(r, run.res.barrier, kFloor);
  std::cout << "walls beyond range: " << wall.hit << " of " << wall.total
            << " barred; floor without depth " << floor.hit << " of " << floor.total << "\n";
  ASSERT_GT(wall.total, 20000) << "the far walls must be in view";
  ASSERT_GT(floor.total, 20000);
  // Below the top of the barrier (highest measured point + 0.1 m) every far wall pixel's ray meets
  // the fitted plane first; the few left are above it, near the image's top corners.
  EXPECT_GE(wall.frac(), 0.97);
  // The fitted line is within a centimetre or two of the wall: about one pixel of floor per row
  // along the far creases (measured 173 of 42 k, 0.4 %).
  EXPECT_LE(floor.frac(), 0.005);
  // Pixels with depth are never in the mask: height decides there.
  long with_depth_barred = 0;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u)
      with_depth_barred += r.depth.at<float>(v, u) > 0.f && run.res.barrier.at<std::uint8_t>(v, u);
  EXPECT_EQ(with_depth_barred, 0);
}

// A wall that ends inside the depth range (at y = 2.5 m): the floor beyond its end is seen with or
// without depth, and nothing may be barred; a box front at the range limit faces the camera, so its
// sideways continuation would have been measured: not extended either.
TEST(VerticalPlaneBarrier, WallsEndingWithinRangeAndFacesAtTheLimitAreNotExtended) {
  Scene sc;
  sc.walls.push_back({1.2f, -1.f, 2.5f, 2.f});
  sc.boxes.push_back({-1.0f, 0.2f, 3.6f, 3.9f, 0.6f});
  const Rendered r = render(sc);
  BarRun run;
  bar(r, run);
  ASSERT_GE(run.res.num_walls, 1) << "the short wall is a plane";
  for (int k = 0; k < run.res.num_walls; ++k) {
    EXPECT_FALSE(run.res.walls[static_cast<std::size_t>(k)].extended_max) << k;
    EXPECT_FALSE(run.res.walls[static_cast<std::size_t>(k)].extended_min) << k;
  }
  const Count floor = no_depth(r, run.res.barrier, kFloor);
  ASSERT_GT(floor.total, 50000);
  EXPECT_EQ(floor.hit, 0);
  EXPECT_EQ(run.res.barrier_px, 0);
}

// The grower with the barrier: wall and floor of one colour, no crease edge. Without the barrier
// colour-only growth climbs the far walls; with it, it keeps to the floor.
TEST(VerticalPlaneBarrier, GrowerDoesNotClimbFloorColouredWallsBeyondRange) {
  const Scene sc = corridor_3m();
  const Rendered r = render(sc);
  BarRun run;
  bar(r, run);
  const SeededRegionGrower grower(SeededRegionGrower::indoor());
  SeededRegionGrower::Workspace gws;
  SeededRegionGrower::Result without, with;
  SeededRegionGrower::Input in{r.color, r.prelim, r.cloud, r.depth, r.plane, r.K, r.R, r.h};
  grower(in, gws, without);
  in.barrier = &run.res.barrier;
  grower(in, gws, with);
  const Count wall0 = no_depth(r, without.traversable, kWall),
              wall1 = no_depth(r, with.traversable, kWall);
  const Count floor0 = no_depth(r, without.traversable, kFloor),
              floor1 = no_depth(r, with.traversable, kFloor);
  std::cout << "far wall grown: " << wall0.frac() << " without the barrier, " << wall1.frac()
            << " with; far floor grown " << floor0.frac() << " / " << floor1.frac() << "\n";
  ASSERT_GT(wall0.frac(), 0.5) << "the control: without the barrier the walls are grown";
  EXPECT_LE(wall1.frac(), 0.01);
  EXPECT_GE(floor1.frac(), 0.95 * floor0.frac()) << "the far floor stays grown";
}

TEST(VerticalPlaneBarrier, DisabledAndDeterministic) {
  const Scene sc = corridor_3m();
  const Rendered r = render(sc);
  BarRun a, b, off;
  bar(r, a);
  bar(r, b);
  EXPECT_EQ(cv::countNonZero(a.res.barrier != b.res.barrier), 0);
  bar(r, b);  // reused workspace: same mask
  EXPECT_EQ(cv::countNonZero(a.res.barrier != b.res.barrier), 0);
  VerticalPlaneBarrier::Params p;
  p.max_planes = 0;
  bar(r, off, p);
  EXPECT_EQ(off.res.num_walls, 0);
  EXPECT_EQ(cv::countNonZero(off.res.barrier), 0);
  EXPECT_EQ(off.res.barrier.size(), r.depth.size());
}

TEST(VerticalPlaneBarrier, BadParamsAreListedAtConstruction) {
  VerticalPlaneBarrier::Params p;
  p.max_planes = 9;
  p.min_height_m = -1.f;
  p.line_tolerance_m = std::numeric_limits<float>::quiet_NaN();
  try {
    VerticalPlaneBarrier stage(p);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_THAT(msg, ::testing::HasSubstr(
                         "VerticalPlaneBarrier::Params::max_planes = 9: must be in [0, 8]"));
    EXPECT_THAT(msg, ::testing::HasSubstr("min_height_m = -1"));
    EXPECT_THAT(msg, ::testing::HasSubstr("line_tolerance_m = nan"));
  }
}

TEST(VerticalPlaneBarrier, BadInputIsAnInputErrorNamingIt) {
  Scene sc;
  const Rendered r = render(sc);
  BarRun run;
  const VerticalPlaneBarrier stage({});
  const cv::Mat small_depth(240, 320, CV_32FC1, cv::Scalar(0));
  try {
    stage({r.cloud, small_depth, r.plane, r.K, r.R, r.h}, run.ws, run.res);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr(
                              "depth must be CV_32FC1 of the cloud size 640x480, got 320x240"));
  }
  const cv::Mat grey(480, 640, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(stage({grey, r.depth, r.plane, r.K, r.R, r.h}, run.ws, run.res), InputError);
  Plane vertical;
  vertical.n = Eigen::Vector3f::UnitX();
  EXPECT_THROW(stage({r.cloud, r.depth, vertical, r.K, r.R, r.h}, run.ws, run.res), InputError);
  // The grower names a barrier of the wrong size.
  const SeededRegionGrower grower(SeededRegionGrower::indoor());
  SeededRegionGrower::Workspace gws;
  SeededRegionGrower::Result out;
  SeededRegionGrower::Input in{r.color, r.prelim, r.cloud, r.depth, r.plane, r.K, r.R, r.h};
  const cv::Mat small(240, 320, CV_8UC1, cv::Scalar(0));
  in.barrier = &small;
  try {
    grower(in, gws, out);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(),
                ::testing::HasSubstr(
                    "barrier mask must be CV_8UC1 of the colour size 640x480, got 320x240"));
  }
}

// Every numeric field's documented range (vertical_plane_barrier.hpp, docs/formats.md).
TEST(VerticalPlaneBarrier, EveryParameterHasBothBounds) {
  using P = VerticalPlaneBarrier::Params;
  using test::above;
  using test::expect_range;
  P b;
  b.max_height_m = 5.f;  // above min_height_m + min_vertical_extent_m for every value tried
  b.min_vertical_extent_m = 0.25f;
  expect_range(b, &P::max_planes, "max_planes", 0, -1, 8, 9, "in [0, 8]");
  P h = b;
  h.min_vertical_extent_m = 0.1f;
  expect_range(h, &P::min_height_m, "min_height_m", 1e-3f, 0.f, 1.f, above(1.f), "in (0, 1]");
  P e = b;
  e.min_height_m = 0.1f;
  expect_range(e, &P::min_vertical_extent_m, "min_vertical_extent_m", 1e-3f, 0.f, 2.f, above(2.f),
               "in (0, 2]");
  expect_range(b, &P::max_height_m, "max_height_m", above(b.min_height_m + b.min_vertical_extent_m),
               b.min_height_m + b.min_vertical_extent_m, 5.f, above(5.f),
               "> min_height_m + min_vertical_extent_m and <= 5");
  expect_range(b, &P::sample_step, "sample_step", 1, 0, 8, 9, "in [1, 8]");
  expect_range(b, &P::min_cell_points, "min_cell_points", 1, 0, 1000, 1001, "in [1, 1000]");
  P t = b;
  t.max_thickness_m = 2.f;
  expect_range(t, &P::line_tolerance_m, "line_tolerance_m", 1e-3f, 0.f, 0.5f, above(0.5f),
               "in (0, 0.5]");
  expect_range(b, &P::min_length_m, "min_length_m", 1e-3f, 0.f, 10.f, above(10.f), "in (0, 10]");
  expect_range(b, &P::max_gap_m, "max_gap_m", VerticalPlaneBarrier::kCellM,
               test::below(VerticalPlaneBarrier::kCellM), 5.f, above(5.f),
               "in [0.1 (one grid cell), 5]");
  expect_range(b, &P::max_thickness_m, "max_thickness_m", above(b.line_tolerance_m),
               b.line_tolerance_m, 2.f, above(2.f), "in (line_tolerance_m, 2]");
  expect_range(b, &P::max_beside_fraction, "max_beside_fraction", 0.f, -1e-3f, 10.f, above(10.f),
               "in [0, 10]");
  expect_range(b, &P::ransac_iterations, "ransac_iterations", 1, 0, 10000, 10001, "in [1, 10000]");
  expect_range(b, &P::end_margin_m, "end_margin_m", 0.f, -1e-3f, 1.f, above(1.f), "in [0, 1]");
  expect_range(b, &P::probe_distance_m, "probe_distance_m", 1e-3f, 0.f, 2.f, above(2.f),
               "in (0, 2]");
  expect_range(b, &P::max_range_m, "max_range_m", 1e-3f, 0.f, 100.f, above(100.f), "in (0, 100]");
  expect_range(b, &P::range_margin, "range_margin", 0.f, -1e-3f, test::below(1.f), 1.f,
               "in [0, 1)");
  expect_range(b, &P::max_seen_through, "max_seen_through", 0.f, -1e-3f, 1.f, above(1.f),
               "in [0, 1]");
  expect_range(b, &P::min_recession, "min_recession", 0.f, -1e-3f, 1.f, above(1.f), "in [0, 1]");
}

}  // namespace
}  // namespace trav
