// SeededRegionGrower: known geometry in, known answer out.
// Synthetic scenes are ray-cast analytically below (camera 1.5 m above a floor z = 0, pitched
// down), with a depth range limit so that the far floor has colour but no depth: exactly the
// expansion the stage exists for. Real frames from ../shared/data check the presets on grey
// concrete, carpet and asphalt.
#include "traversable/seeded_region_grower.hpp"

#include <cmath>
#include <fstream>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <Eigen/Dense>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "params_range.hpp"
#include "synthetic_camera.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// ---------------------------------------------------------------- synthetic scene ray caster
enum Surface : std::uint8_t { kNone = 0, kFloor, kLower, kWall, kBox, kBox2, kTable };

struct Box {
  float x0, x1, y0, y1, top;
  cv::Vec3b bgr;
  Surface id;
  float bottom = 0.f;  // > 0: a slab floating above the floor (a table top)
};

struct Scene {
  int width = 640, height = 480;
  float camera_height = 1.5f;
  float pitch_deg = 25.f;  // optical axis below the horizontal
  float depth_max = 4.f;   // camera-z beyond this: no depth
  cv::Vec3b floor_bgr{60, 160, 60};
  float floor_end_y = 1e9f;  // floor z = 0 for y < floor_end_y; beyond: lower level z = -drop
  float drop = 0.f;
  cv::Vec3b lower_bgr{60, 160, 60};  // colour of the lower level
  float wall_y = 1e9f;               // vertical wall at y = wall_y
  cv::Vec3b wall_bgr{185, 180, 175};
  cv::Vec3b sky_bgr{60, 160, 60};
  std::vector<Box> boxes;
  double noise_sigma = 4.0;
  // floor value ramp: V scale factor = 1 + ramp_per_m * max(0, y - ramp_start_y)
  float ramp_start_y = 1e9f, ramp_per_m = 0.f;
};

struct Rendered {
  cv::Mat color, depth, cloud, prelim, surface, floor_range, floor_y;
  CameraIntrinsics K;
  Eigen::Matrix3f R;
  Plane plane;
  float camera_height = 1.5f;
};

Rendered render(const Scene& sc) {
  Rendered out;
  out.K.width = sc.width;
  out.K.height = sc.height;
  out.K.fx = out.K.fy = 525.0;
  out.K.cx = 319.5;
  out.K.cy = 239.5;
  out.R = test::pitched_camera(sc.pitch_deg);
  out.camera_height = sc.camera_height;
  out.color.create(sc.height, sc.width, CV_8UC3);
  out.depth.create(sc.height, sc.width, CV_32FC1);
  out.cloud.create(sc.height, sc.width, CV_32FC3);
  out.prelim.create(sc.height, sc.width, CV_8UC1);
  out.surface.create(sc.height, sc.width, CV_8UC1);
  out.floor_range.create(sc.height, sc.width, CV_32FC1);
  out.floor_y.create(sc.height, sc.width, CV_32FC1);
  const Eigen::Vector3f c(0, 0, sc.camera_height);
  for (int v = 0; v < sc.height; ++v) {
    for (int u = 0; u < sc.width; ++u) {
      // camera-frame ray with z = 1, so the hit parameter t is the camera depth
      const Eigen::Vector3f r =
          out.R * Eigen::Vector3f(static_cast<float>((u - out.K.cx) / out.K.fx),
                                  static_cast<float>((v - out.K.cy) / out.K.fy), 1.f);
      float best = 1e9f;
      Surface id = kNone;
      cv::Vec3b col = sc.sky_bgr;
      if (r.z() < 0) {
        const float t = -c.z() / r.z();
        const float y = c.y() + t * r.y();
        if (y < sc.floor_end_y && t < best) {
          best = t;
          id = kFloor;
          col = sc.floor_bgr;
          if (y > sc.ramp_start_y) {
            const float k = 1.f + sc.ramp_per_m * (y - sc.ramp_start_y);
            for (int ch = 0; ch < 3; ++ch) col[ch] = cv::saturate_cast<std::uint8_t>(col[ch] * k);
          }
        }
        const float t2 = -(c.z() + sc.drop) / r.z();
        const float y2 = c.y() + t2 * r.y();
        if (sc.drop > 0 && y2 >= sc.floor_end_y && t2 < best) {
          best = t2;
          id = kLower;
          col = sc.lower_bgr;
        }
      }
      if (sc.wall_y < 1e8f && r.y() > 0) {
        const float t = (sc.wall_y - c.y()) / r.y();
        if (t > 0 && t < best) {
          best = t;
          id = kWall;
          col = sc.wall_bgr;
        }
      }
      for (const Box& b : sc.boxes) {
        // slab test against the axis-aligned box [x0,x1] x [y0,y1] x [0,top]
        float t0 = 0.f, t1 = 1e9f;
        const float lo[3] = {b.x0, b.y0, b.bottom}, hi[3] = {b.x1, b.y1, b.top};
        bool hit = true;
        for (int k = 0; k < 3 && hit; ++k) {
          if (std::fabs(r[k]) < 1e-9f) {
            if (c[k] < lo[k] || c[k] > hi[k]) hit = false;
            continue;
          }
          float ta = (lo[k] - c[k]) / r[k], tb = (hi[k] - c[k]) / r[k];
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta);
          t1 = std::min(t1, tb);
          if (t0 > t1) hit = false;
        }
        if (hit && t0 > 0 && t0 < best) {
          best = t0;
          id = b.id;
          col = b.bgr;
        }
      }
      out.color.at<cv::Vec3b>(v, u) = col;
      out.surface.at<std::uint8_t>(v, u) = id;
      const Eigen::Vector3f p = c + best * r;
      const bool valid = id != kNone && best <= sc.depth_max;
      out.depth.at<float>(v, u) = valid ? best : 0.f;
      out.cloud.at<cv::Vec3f>(v, u) =
          valid ? cv::Vec3f(p.x(), p.y(), p.z()) : cv::Vec3f(kNaN, kNaN, kNaN);
      // what GroundRansac would return: depth pixels within 3 cm of the plane
      out.prelim.at<std::uint8_t>(v, u) = valid && std::fabs(p.z()) < 0.03f ? 255 : 0;
      // horizontal range of the ray-plane intersection (NaN above the horizon)
      float fr = kNaN, fy = kNaN;
      if (r.z() < 0) {
        const float t = -c.z() / r.z();
        fr = std::hypot(t * r.x(), t * r.y());
        fy = t * r.y();
      }
      out.floor_range.at<float>(v, u) = fr;
      out.floor_y.at<float>(v, u) = fy;
    }
  }
  if (sc.noise_sigma > 0) {
    cv::Mat noise(out.color.size(), CV_16SC3);
    cv::RNG rng(12345);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, sc.noise_sigma);
    cv::Mat c16;
    out.color.convertTo(c16, CV_16SC3);
    c16 += noise;
    c16.convertTo(out.color, CV_8UC3);
  }
  return out;
}

struct Grown {
  SeededRegionGrower::Result res;
  SeededRegionGrower::Workspace ws;
};

Grown grow(const Rendered& r, const SeededRegionGrower::Params& p) {
  Grown run;
  SeededRegionGrower g(p);
  g({r.color, r.prelim, r.cloud, r.depth, r.plane, r.K, r.R, r.camera_height}, run.ws, run.res);
  return run;
}

// Pixels of `surface` == id (optionally restricted to depth / no-depth) and how many of them are
// grown.
struct Count {
  int total = 0, grown = 0;
  double frac() const { return total > 0 ? static_cast<double>(grown) / total : 0.0; }
};
enum class DepthSel { Any, With, Without };
Count count(const Rendered& r, const cv::Mat& mask, Surface id, DepthSel sel = DepthSel::Any) {
  Count c;
  for (int v = 0; v < mask.rows; ++v) {
    for (int u = 0; u < mask.cols; ++u) {
      if (r.surface.at<std::uint8_t>(v, u) != id) continue;
      const bool d = r.depth.at<float>(v, u) > 0;
      if ((sel == DepthSel::With && !d) || (sel == DepthSel::Without && d)) continue;
      ++c.total;
      c.grown += mask.at<std::uint8_t>(v, u) != 0;
    }
  }
  return c;
}

// ---------------------------------------------------------------- synthetic tests

// Floor pixels whose floor point lies inside [x0, x1] x [y0, y1] (the footprint of a slab above).
Count count_floor_in(const Rendered& r, const cv::Mat& mask, float x0, float x1, float y0,
                     float y1) {
  Count c;
  for (int v = 0; v < mask.rows; ++v) {
    for (int u = 0; u < mask.cols; ++u) {
      if (r.surface.at<std::uint8_t>(v, u) != kFloor) continue;
      const cv::Vec3f p = r.cloud.at<cv::Vec3f>(v, u);
      float x = p[0], y = p[1];
      if (!(p[0] == p[0])) {  // no depth: the floor point from the ray (floor_y is the y of the
                              // ray-plane point)
        y = r.floor_y.at<float>(v, u);
        const float range = r.floor_range.at<float>(v, u);
        x = std::copysign(std::sqrt(std::max(0.f, range * range - y * y)),
                          static_cast<float>(u - r.K.cx));
      }
      if (x < x0 || x > x1 || y < y0 || y > y1) continue;
      ++c.total;
      c.grown += mask.at<std::uint8_t>(v, u) != 0;
    }
  }
  return c;
}

// Head clearance: a table top 0.72-0.75 m above the floor, 1.2 m wide, 2.2-3.0 m ahead, well inside
// the depth range. The floor seen under it (between the camera and its far edge, below the top's
// front edge in the image) has depth and lies on the plane, so height alone calls it ground; a
// walker's head would hit the top. With clearance on, none of it may be traversable; the floor in
// front of the table and beside it stays traversable; with clearance off (the control) the floor
// under it is grown, so the rule is what removes it.
TEST(SeededRegionGrower, FloorUnderATableTopIsNotTraversable) {
  Scene sc;
  sc.pitch_deg = 30.f;
  sc.depth_max = 6.f;
  sc.wall_y = 6.f;
  sc.boxes.push_back({-0.6f, 0.6f, 2.2f, 3.0f, 0.75f, {40, 90, 150}, kTable, 0.72f});
  const Rendered r = render(sc);
  const Grown on = grow(r, SeededRegionGrower::indoor());
  const Count under = count_floor_in(r, on.res.traversable, -0.55f, 0.55f, 2.25f, 2.95f);
  ASSERT_GT(under.total, 2000)
      << "the floor under the table must be visible for the test to mean anything";
  EXPECT_LE(under.frac(), 0.02) << under.grown << " of " << under.total;
  // In front of the table and beside it (0.2 m clear of its footprint, to leave the 0.1 m grid
  // cells and the edge blur out of it).
  const Count front = count_floor_in(r, on.res.traversable, -1.5f, 1.5f, 1.0f, 2.0f);
  const Count side = count_floor_in(r, on.res.traversable, 0.8f, 2.0f, 2.2f, 3.0f);
  EXPECT_GT(front.frac(), 0.97);
  EXPECT_GT(side.frac(), 0.95);
  auto off = SeededRegionGrower::indoor();
  off.head_clearance_m = 0.f;
  const Grown control = grow(r, off);
  EXPECT_GT(count_floor_in(r, control.res.traversable, -0.55f, 0.55f, 2.25f, 2.95f).frac(), 0.9);
}

// A wall and a box standing on the floor reach down to it: the floor in front of them (where depth
// noise would smear their points) is not taken for "under something".
TEST(SeededRegionGrower, ClearanceKeepsTheFloorInFrontOfWallsAndBoxes) {
  Scene sc;
  sc.pitch_deg = 30.f;
  sc.depth_max = 6.f;
  sc.wall_y = 3.6f;
  sc.boxes.push_back({0.5f, 1.1f, 2.0f, 2.6f, 1.2f, {40, 90, 150}, kBox});
  const Rendered r = render(sc);
  const Grown g = grow(r, SeededRegionGrower::indoor());
  EXPECT_GT(count_floor_in(r, g.res.traversable, -1.5f, 1.5f, 3.1f, 3.5f).frac(), 0.9)
      << "floor before the wall";
  EXPECT_GT(count_floor_in(r, g.res.traversable, -0.6f, 0.3f, 1.8f, 2.6f).frac(), 0.9)
      << "floor beside the box";
}

TEST(SeededRegionGrower, ColouredFloorExpandsPastDepthRangeAndStopsAtTheWall) {
  Scene sc;
  sc.wall_y = 9.f;
  const Rendered r = render(sc);
  const Grown run = grow(r, SeededRegionGrower::indoor());
  const Count far_floor = count(r, run.res.traversable, kFloor, DepthSel::Without);
  const Count wall = count(r, run.res.traversable, kWall);
  ASSERT_GT(far_floor.total, 20000);  // the scene really has floor without depth
  EXPECT_GT(far_floor.frac(), 0.97);
  EXPECT_EQ(wall.grown, 0);
  EXPECT_EQ(run.res.expanded_no_depth_px, far_floor.grown);
  EXPECT_EQ(run.res.trav_px, cv::countNonZero(run.res.traversable));
  EXPECT_EQ(run.res.expanded_px, cv::countNonZero(run.res.expanded));
  // traversable = preliminary + expanded, disjointly
  EXPECT_EQ(run.res.trav_px, cv::countNonZero(r.prelim) + run.res.expanded_px);
}

TEST(SeededRegionGrower, SameHueObstacleIsFencedByItsEdge) {
  Scene sc;
  // A darker box of the floor's hue beyond the depth range (no depth on it).
  sc.boxes.push_back({-0.6f, 0.6f, 6.f, 7.f, 0.8f, cv::Vec3b(36, 96, 36), kBox});
  sc.wall_y = 12.f;
  const Rendered r = render(sc);
  ASSERT_GT(count(r, r.prelim, kFloor).total, 0);
  const Grown run = grow(r, SeededRegionGrower::indoor());
  const Count box = count(r, run.res.traversable, kBox);
  ASSERT_GT(box.total, 3000);
  EXPECT_LT(box.frac(), 0.02);
  EXPECT_GT(count(r, run.res.traversable, kFloor, DepthSel::Without).frac(), 0.9);
  // Without edges (Canny and soft edges) the same hue would let the growth in: the edge is what
  // fences it.
  auto p = SeededRegionGrower::indoor();
  p.canny_low = p.canny_high = 4096.0;  // above any gradient: no Canny edges
  p.soft_edge_value = 0.f;
  p.colour_only_barrier_margin = false;
  const Grown no_edges = grow(r, p);
  EXPECT_GT(count(r, no_edges.res.traversable, kBox).frac(), 0.5);
}

TEST(SeededRegionGrower, SameColourBoxWithDepthIsNeverGrown) {
  Scene sc;
  sc.boxes.push_back(
      {-0.5f, 0.5f, 2.2f, 2.8f, 0.4f, sc.floor_bgr, kBox});  // identical colour: no edge
  const Rendered r = render(sc);
  const Grown run = grow(r, SeededRegionGrower::indoor());
  // Box pixels higher than the ground tolerance: never traversable, whatever the colour.
  int high = 0, high_grown = 0;
  for (int v = 0; v < r.cloud.rows; ++v) {
    for (int u = 0; u < r.cloud.cols; ++u) {
      if (r.surface.at<std::uint8_t>(v, u) != kBox) continue;
      if (r.cloud.at<cv::Vec3f>(v, u)[2] > SeededRegionGrower::indoor().ground_height_tol_m) {
        ++high;
        high_grown += run.res.traversable.at<std::uint8_t>(v, u) != 0;
      }
    }
  }
  ASSERT_GT(high, 5000);
  EXPECT_EQ(high_grown, 0);
  // and the box really is invisible to colour: Canny finds (almost) nothing on its top face
  const Count box = count(r, run.ws.edges(), kBox);
  EXPECT_LT(box.frac(), 0.01);
}

TEST(SeededRegionGrower, DropOffToALowerLevelIsNotGrown) {
  Scene sc;
  sc.floor_end_y = 3.f;
  sc.drop = 0.6f;
  sc.depth_max = 5.f;
  const Rendered r = render(sc);
  ASSERT_GT(count(r, r.prelim, kLower, DepthSel::Any).total + count(r, r.surface, kLower).total, 0);
  const Grown run = grow(r, SeededRegionGrower::indoor());
  const Count lower = count(r, run.res.traversable, kLower);
  ASSERT_GT(lower.total, 20000);
  ASSERT_GT(count(r, r.surface, kLower, DepthSel::With).grown,
            1000);  // lower level has depth near the edge
  EXPECT_EQ(lower.grown, 0);
  EXPECT_GT(count(r, run.res.traversable, kFloor).frac(), 0.97);
}

// A drop-off beyond the depth range, on a grey floor (hue undefined): the lower level is 18 grey
// levels darker (lit less), a step the 5x5 blur spreads to ~5 levels per pixel, under both Canny's
// low threshold and the neighbour-to-neighbour test. The soft edge (value step over 4 px) is what
// stops colour-only growth at the edge: the control without it grows most of the lower level.
TEST(SeededRegionGrower, FarDropOffEdgeBeyondDepthRangeStopsColourOnlyGrowth) {
  Scene sc;
  sc.floor_bgr = {150, 150, 150};
  sc.lower_bgr = {132, 132, 132};
  sc.sky_bgr = {150, 150, 150};
  sc.floor_end_y = 6.f;
  sc.drop = 0.5f;
  sc.depth_max = 4.f;
  sc.noise_sigma = 2.0;
  const Rendered r = render(sc);
  const Grown run = grow(r, SeededRegionGrower::indoor());
  const Count lower = count(r, run.res.traversable, kLower);
  ASSERT_GT(lower.total, 20000);
  ASSERT_EQ(count(r, r.surface, kLower, DepthSel::With).total, 0)
      << "the edge must be beyond the depth range";
  EXPECT_LT(lower.frac(), 0.01);
  // the upper floor without depth up to the edge is still reached
  EXPECT_GT(count(r, run.res.traversable, kFloor, DepthSel::Without).frac(), 0.9);
  auto off = SeededRegionGrower::indoor();
  off.soft_edge_value = 0.f;
  off.colour_only_barrier_margin = false;
  EXPECT_GT(count(r, grow(r, off).res.traversable, kLower).frac(), 0.5);
}

TEST(SeededRegionGrower, PlatformTopBeyondDepthRangeIsInTheOcclusionShadow) {
  // A 0.3 m platform of the floor's colour straddling the depth limit: its front and near top have
  // depth (off the plane: barriers); its far top has none and touches, in the image, the floor
  // beside and behind it, also without depth. Only the column scan (depth obstacle below, nearer)
  // stops it.
  Scene sc;
  sc.boxes.push_back({-1.f, 1.f, 3.2f, 6.f, 0.3f, sc.floor_bgr, kBox});
  sc.wall_y = 12.f;
  const Rendered r = render(sc);
  const Count top_nd = count(r, r.surface, kBox, DepthSel::Without);
  ASSERT_GT(top_nd.total, 3000);
  ASSERT_GT(count(r, r.surface, kBox, DepthSel::With).total, 3000);
  const Grown run = grow(r, SeededRegionGrower::indoor());
  EXPECT_EQ(count(r, run.res.traversable, kBox, DepthSel::Without).grown, 0);
  EXPECT_GT(count(r, run.res.traversable, kFloor, DepthSel::Without).frac(),
            0.6);  // floor beside/behind
  auto off = SeededRegionGrower::indoor();
  off.shadow_run_px = 0;
  const Grown no_shadow = grow(r, off);
  EXPECT_GT(count(r, no_shadow.res.traversable, kBox, DepthSel::Without).frac(), 0.5);
}

// Input::shadow_clear: the same platform, and depth the grower is not given (far stereo, as the
// pipeline marks it) saying where the floor behind the platform lies on the plane (255) and where
// the platform's far top is off it (1). Those floor pixels end the platform's shadow in their
// columns, so the floor behind it grows by colour; the platform top, marked off the plane, stays in
// the shadow and is never grown. The control without the mask leaves the floor behind it barred.
TEST(SeededRegionGrower, FarGroundMarksEndTheOcclusionShadowOnlyWhereTheyLie) {
  Scene sc;
  sc.boxes.push_back({-1.f, 1.f, 3.2f, 6.f, 0.3f, sc.floor_bgr, kBox});
  sc.wall_y = 12.f;
  const Rendered r = render(sc);
  cv::Mat clear(r.depth.size(), CV_8UC1, cv::Scalar(0));
  for (int v = 0; v < clear.rows; ++v)
    for (int u = 0; u < clear.cols; ++u) {
      if (r.depth.at<float>(v, u) > 0.f) continue;
      const std::uint8_t id = r.surface.at<std::uint8_t>(v, u);
      clear.at<std::uint8_t>(v, u) = id == kFloor ? 255 : id == kBox ? 1 : 0;
    }
  const auto p = SeededRegionGrower::indoor();
  const Grown without = grow(r, p);
  Grown with;
  SeededRegionGrower g(p);
  SeededRegionGrower::Input in{r.color, r.prelim, r.cloud, r.depth,
                               r.plane, r.K,      r.R,     r.camera_height};
  in.shadow_clear = &clear;
  g(in, with.ws, with.res);
  const Count behind_without = count_floor_in(r, without.res.traversable, -0.9f, 0.9f, 6.5f, 11.f);
  const Count behind_with = count_floor_in(r, with.res.traversable, -0.9f, 0.9f, 6.5f, 11.f);
  ASSERT_GT(behind_with.total, 2000);
  EXPECT_LT(behind_without.frac(), 0.05);  // the shadow bars it
  EXPECT_GT(behind_with.frac(), 0.8);      // marked ground ends the shadow (measured 0.87)
  EXPECT_EQ(count(r, with.res.traversable, kBox, DepthSel::Without).grown, 0);
  // Of the platform's pixels with depth only the foot of its front face (within the ground
  // tolerance of the floor, ground by the height test) may be grown, as without the mask.
  int high_grown = 0;
  for (int v = 0; v < r.cloud.rows; ++v)
    for (int u = 0; u < r.cloud.cols; ++u)
      high_grown += r.surface.at<std::uint8_t>(v, u) == kBox &&
                    r.cloud.at<cv::Vec3f>(v, u)[2] > p.ground_height_tol_m &&
                    with.res.traversable.at<std::uint8_t>(v, u) != 0;
  EXPECT_EQ(high_grown, 0);
  // Marks on pixels with depth change nothing: there the depth decides (same mask, bit for bit).
  cv::Mat with_depth_marked = clear.clone();
  with_depth_marked.setTo(255, r.depth > 0.f);
  in.shadow_clear = &with_depth_marked;
  Grown everywhere;
  g(in, everywhere.ws, everywhere.res);
  EXPECT_EQ(cv::countNonZero(everywhere.res.traversable != with.res.traversable), 0);
  // A mask of the wrong size is an input error naming it.
  cv::Mat small(10, 10, CV_8UC1, cv::Scalar(0));
  in.shadow_clear = &small;
  try {
    g(in, everywhere.ws, everywhere.res);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("shadow_clear"), std::string::npos) << e.what();
  }
}

TEST(SeededRegionGrower, GreyLowSaturationFloorGrowsWhereHueOnlyFails) {
  Scene sc;
  sc.floor_bgr = cv::Vec3b(118, 120, 123);  // concrete grey: saturation ~ 4 %
  sc.wall_bgr = cv::Vec3b(70, 70, 72);
  sc.wall_y = 10.f;
  sc.noise_sigma = 3.0;
  const Rendered r = render(sc);
  const Grown gated = grow(r, SeededRegionGrower::indoor());
  const Count far_gated = count(r, gated.res.traversable, kFloor, DepthSel::Without);
  EXPECT_GT(far_gated.frac(), 0.9);
  EXPECT_EQ(count(r, gated.res.traversable, kWall).grown, 0);
  // The hue-only variant (every pixel treated as if its hue were meaningful) stalls on grey.
  auto hue_only = SeededRegionGrower::indoor();
  hue_only.saturation_gate = 0.f;
  hue_only.value_min = 0.f;
  const Grown h = grow(r, hue_only);
  const Count far_hue = count(r, h.res.traversable, kFloor, DepthSel::Without);
  EXPECT_LT(far_hue.frac(), 0.3) << "hue-only grew " << far_hue.grown << " of " << far_hue.total;
}

TEST(SeededRegionGrower, SlowGradientCannotDriftOutsideTheSeedColours) {
  // The far floor brightens slowly (1.2 % per metre of range beyond 4.5 m, well under one grey
  // level per pixel row) so every neighbour-to-neighbour step passes; the comparison with the seed
  // colour model stops the growth once value leaves the seeds' range by more than grey_strict.
  Scene sc;
  sc.floor_bgr = cv::Vec3b(118, 120, 123);
  sc.noise_sigma = 1.0;
  sc.ramp_start_y = 4.5f;
  sc.ramp_per_m = 0.012f;
  const Rendered r = render(sc);
  const auto p = SeededRegionGrower::indoor();
  const Grown run = grow(r, p);
  // Expected boundary: V = 123 * (1 + 0.012 (y - 4.5)) exceeds the seeds' V (~123, +1 bin of 4) by
  // more than grey_strict * 255 (~13): y > 4.5 + (13 + 4) / (123 * 0.012) ~ 16 m.
  const float slack = (p.grey_strict * 255.f + 4.f) / (123.f * sc.ramp_per_m);
  int beyond = 0, beyond_grown = 0, within = 0, within_grown = 0;
  for (int v = 0; v < r.color.rows; ++v) {
    for (int u = 0; u < r.color.cols; ++u) {
      if (r.surface.at<std::uint8_t>(v, u) != kFloor || r.depth.at<float>(v, u) > 0) continue;
      const float y = r.floor_y.at<float>(v, u);
      const bool g = run.res.traversable.at<std::uint8_t>(v, u) != 0;
      if (y > sc.ramp_start_y + slack + 3.f && y < p.max_range_m) {
        ++beyond;
        beyond_grown += g;
      } else if (y < sc.ramp_start_y + 0.5f * slack) {
        ++within;
        within_grown += g;
      }
    }
  }
  ASSERT_GT(beyond, 200);
  ASSERT_GT(within, 10000);
  EXPECT_EQ(beyond_grown, 0);
  EXPECT_GT(static_cast<double>(within_grown) / within, 0.9);
}

TEST(SeededRegionGrower, NoGrowthAboveTheHorizonOrBeyondMaxRange) {
  Scene sc;
  sc.pitch_deg = 10.f;  // horizon inside the image
  sc.noise_sigma = 2.0;
  const Rendered r =
      render(sc);  // floor and "sky" share one colour: only geometry can separate them
  auto p = SeededRegionGrower::indoor();
  p.max_range_m = 12.f;
  const Grown run = grow(r, p);
  int above = 0, above_grown = 0, far_grown = 0, near_nd = 0, near_nd_grown = 0;
  for (int v = 0; v < r.color.rows; ++v) {
    for (int u = 0; u < r.color.cols; ++u) {
      const bool g = run.res.traversable.at<std::uint8_t>(v, u) != 0;
      const float fr = r.floor_range.at<float>(v, u);
      if (r.surface.at<std::uint8_t>(v, u) == kNone) {
        ++above;
        above_grown += g;
      } else if (fr > p.max_range_m) {
        far_grown += g;
      } else if (r.depth.at<float>(v, u) == 0.f && fr < p.max_range_m - 1.f) {
        ++near_nd;
        near_nd_grown += g;
      }
    }
  }
  ASSERT_GT(above, 20000);
  EXPECT_EQ(above_grown, 0);
  EXPECT_EQ(far_grown, 0);
  EXPECT_GT(static_cast<double>(near_nd_grown) / near_nd, 0.95);
}

TEST(SeededRegionGrower, DeterministicAndAllocationFreeInSteadyState) {
  Scene sc;
  sc.boxes.push_back({-0.5f, 0.5f, 2.2f, 2.8f, 0.4f, cv::Vec3b(40, 40, 200), kBox});
  sc.wall_y = 8.f;
  const Rendered r = render(sc);
  const SeededRegionGrower::Input in{r.color, r.prelim, r.cloud, r.depth,
                                     r.plane, r.K,      r.R,     r.camera_height};
  SeededRegionGrower g1(SeededRegionGrower::indoor());
  auto p2 = SeededRegionGrower::indoor();
  p2.num_threads = 2;
  SeededRegionGrower g2(p2);
  SeededRegionGrower::Workspace ws;
  SeededRegionGrower::Result a, b, c;
  g1(in, ws, a);
  const uchar* trav_data = a.traversable.data;
  const uchar* edges_data = ws.edges().data;
  ASSERT_NE(edges_data, nullptr);
  g1(in, ws, a);  // same buffers reused (allocation_test.cpp counts that nothing is allocated)
  EXPECT_EQ(a.traversable.data, trav_data);
  EXPECT_EQ(ws.edges().data, edges_data);
  SeededRegionGrower::Workspace ws2;
  g1(in, ws2, b);
  g2(in, ws, c);
  EXPECT_EQ(cv::countNonZero(a.traversable != b.traversable), 0);
  EXPECT_EQ(cv::countNonZero(a.traversable != c.traversable), 0);
  EXPECT_EQ(a.trav_px, b.trav_px);
  EXPECT_EQ(a.expanded_no_depth_px, c.expanded_no_depth_px);
  EXPECT_GT(a.expanded_px, 0);
}

TEST(SeededRegionGrower, ParamsValidationNamesEveryViolation) {
  auto p = SeededRegionGrower::indoor();
  p.hue_loose_deg = -1.f;
  p.grey_strict = 0.5f;  // > grey_loose
  p.blur_ksize = 4;
  p.num_threads = 3;
  p.canny_high = 10.0;  // < canny_low
  p.max_range_m = 0.f;
  try {
    SeededRegionGrower g(p);
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_THAT(m, ::testing::HasSubstr(
                       "SeededRegionGrower::Params::hue_loose_deg = -1: must be in (0, 90]"));
    EXPECT_THAT(m,
                ::testing::HasSubstr(
                    "SeededRegionGrower::Params::grey_strict = 0.5: must be in (0, grey_loose]"));
    EXPECT_THAT(m, ::testing::HasSubstr("SeededRegionGrower::Params::blur_ksize = 4: must be odd"));
    EXPECT_THAT(m, ::testing::HasSubstr("SeededRegionGrower::Params::num_threads = 3"));
    EXPECT_THAT(m,
                ::testing::HasSubstr(
                    "SeededRegionGrower::Params::canny_high = 10: must be in [canny_low, 4096]"));
    EXPECT_THAT(m, ::testing::HasSubstr(
                       "SeededRegionGrower::Params::max_range_m = 0: must be in (0, 100]"));
    // hue_strict (6) > hue_loose (-1) is a consequence, also reported
    EXPECT_THAT(m, ::testing::HasSubstr("hue_strict_deg = 6"));
  }
  EXPECT_NO_THROW(SeededRegionGrower{SeededRegionGrower::indoor()});
  EXPECT_NO_THROW(SeededRegionGrower{SeededRegionGrower::outdoor()});
  auto nan = SeededRegionGrower::indoor();
  nan.ground_height_tol_m = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(SeededRegionGrower{nan}, ConfigError);
}

TEST(SeededRegionGrower, SizeOrTypeMismatchIsAnInputError) {
  Scene sc;
  sc.width = 64;
  sc.height = 48;
  Rendered r = render(sc);
  r.K.fx = r.K.fy = 52.5;
  r.K.cx = 31.5;
  r.K.cy = 23.5;
  SeededRegionGrower g(SeededRegionGrower::indoor());
  SeededRegionGrower::Workspace ws;
  SeededRegionGrower::Result res;
  EXPECT_NO_THROW(
      g({r.color, r.prelim, r.cloud, r.depth, r.plane, r.K, r.R, r.camera_height}, ws, res));
  const cv::Mat small_cloud(24, 32, CV_32FC3, cv::Scalar::all(0));
  try {
    g({r.color, r.prelim, small_cloud, r.depth, r.plane, r.K, r.R, r.camera_height}, ws, res);
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(),
                ::testing::HasSubstr("cloud must be CV_32FC3 of the colour size 64x48, got 32x24"));
  }
  cv::Mat depth16;
  r.depth.convertTo(depth16, CV_16UC1);
  EXPECT_THROW(
      g({r.color, r.prelim, r.cloud, depth16, r.plane, r.K, r.R, r.camera_height}, ws, res),
      InputError);
  const cv::Mat grey_color(48, 64, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(
      g({grey_color, r.prelim, r.cloud, r.depth, r.plane, r.K, r.R, r.camera_height}, ws, res),
      InputError);
  const cv::Mat big_mask(96, 128, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(
      g({r.color, big_mask, r.cloud, r.depth, r.plane, r.K, r.R, r.camera_height}, ws, res),
      InputError);
  CameraIntrinsics K2 = r.K;
  K2.width = 640;
  EXPECT_THROW(g({r.color, r.prelim, r.cloud, r.depth, r.plane, K2, r.R, r.camera_height}, ws, res),
               InputError);
}

// ---------------------------------------------------------------- real frames
// Geometry for a real RGB-D frame without IMU: back-project the depth with the frame's intrinsics,
// fit a plane by least squares (PCA) to floor rectangles picked by eye in the image, refit twice on
// every point within 3 cm of it, and build the world frame from that plane (z = its normal, y = the
// optical axis projected onto it, camera at height d). The preliminary mask is every pixel within
// 3 cm of the plane, which is what GroundRansac returns for a correct plane.
struct RealFrame {
  std::string name;
  cv::Mat color, depth;
  CameraIntrinsics K;
  std::vector<cv::Rect> fit, floor, not_floor;
  /// floor under a desk top (head clearance): visible, on the plane, and not traversable
  std::vector<cv::Rect> under_desk;
};
struct RealGeometry {
  cv::Mat cloud, prelim;
  Eigen::Matrix3f R;
  float height = 0.f;
  Plane plane;  // z = 0 in the world frame built from the fit
};

CameraIntrinsics intrinsics(int w, int h, double fx, double fy, double cx, double cy) {
  CameraIntrinsics K;
  K.width = w;
  K.height = h;
  K.fx = fx;
  K.fy = fy;
  K.cx = cx;
  K.cy = cy;
  return K;
}

Eigen::Matrix3f world_from_up(const Eigen::Vector3f& up_in_camera) {
  const Eigen::Vector3f z = up_in_camera.normalized();
  const Eigen::Vector3f y = (Eigen::Vector3f::UnitZ() - z * z.z()).normalized();
  const Eigen::Vector3f x = y.cross(z);
  Eigen::Matrix3f R;  // world <- camera: rows are the world axes in camera coordinates
  R.row(0) = x;
  R.row(1) = y;
  R.row(2) = z;
  return R;
}

RealGeometry geometry_from_depth(const RealFrame& f) {
  const int H = f.depth.rows, W = f.depth.cols;
  std::vector<Eigen::Vector3d> pts;
  Eigen::Vector3d n(0, -1, 0);
  double d = 0;
  auto fit = [&](auto select) {
    pts.clear();
    for (int v = 0; v < H; ++v) {
      for (int u = 0; u < W; ++u) {
        const float z = f.depth.at<float>(v, u);
        if (!(z > 0)) continue;
        const Eigen::Vector3d p((u - f.K.cx) / f.K.fx * z, (v - f.K.cy) / f.K.fy * z, z);
        if (select(u, v, p)) pts.push_back(p);
      }
    }
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    for (const auto& p : pts) m += p;
    m /= static_cast<double>(pts.size());
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (const auto& p : pts) C += (p - m) * (p - m).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
    n = es.eigenvectors().col(0);
    if (n.y() > 0) n = -n;  // up = towards camera -y
    d = -n.dot(m);
  };
  fit([&](int u, int v, const Eigen::Vector3d&) {
    for (const auto& r : f.fit)
      if (r.contains({u, v})) return true;
    return false;
  });
  for (int it = 0; it < 2; ++it)
    fit([&](int, int, const Eigen::Vector3d& p) { return std::fabs(n.dot(p) + d) < 0.03; });
  EXPECT_GT(pts.size(), 5000u) << f.name;
  RealGeometry g;
  g.height = static_cast<float>(d);
  g.R = world_from_up(n.cast<float>());
  g.cloud.create(H, W, CV_32FC3);
  g.prelim.create(H, W, CV_8UC1);
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      const float z = f.depth.at<float>(v, u);
      if (!(z > 0)) {
        g.cloud.at<cv::Vec3f>(v, u) = cv::Vec3f(kNaN, kNaN, kNaN);
        g.prelim.at<std::uint8_t>(v, u) = 0;
        continue;
      }
      const Eigen::Vector3f w =
          g.R * Eigen::Vector3f(static_cast<float>((u - f.K.cx) / f.K.fx * z),
                                static_cast<float>((v - f.K.cy) / f.K.fy * z), z) +
          Eigen::Vector3f(0, 0, g.height);
      g.cloud.at<cv::Vec3f>(v, u) = cv::Vec3f(w.x(), w.y(), w.z());
      g.prelim.at<std::uint8_t>(v, u) = std::fabs(w.z()) < 0.03f ? 255 : 0;
    }
  }
  return g;
}

double fraction_set(const cv::Mat& mask, const std::vector<cv::Rect>& rects) {
  long n = 0, k = 0;
  for (const auto& r : rects) {
    n += r.area();
    k += cv::countNonZero(mask(r));
  }
  return n > 0 ? static_cast<double>(k) / static_cast<double>(n) : 0.0;
}

RealFrame load_rgbd(const std::string& name, const std::string& color, const std::string& depth,
                    double scale, const CameraIntrinsics& K) {
  RealFrame f;
  f.name = name;
  f.color = cv::imread(std::string(TRAV_DATA_DIR) + "/" + color, cv::IMREAD_COLOR);
  const cv::Mat raw = cv::imread(std::string(TRAV_DATA_DIR) + "/" + depth, cv::IMREAD_UNCHANGED);
  EXPECT_FALSE(f.color.empty()) << color;
  EXPECT_EQ(raw.type(), CV_16UC1) << depth;
  raw.convertTo(f.depth, CV_32FC1, scale);
  f.K = K;
  return f;
}

struct RealOutcome {
  double floor = 0, not_floor = 0, under_desk = 0;
  int expanded_no_depth = 0, high_grown = 0;
};

RealOutcome grow_real(const RealFrame& f, const SeededRegionGrower::Params& p) {
  const RealGeometry g = geometry_from_depth(f);
  SeededRegionGrower grower(p);
  SeededRegionGrower::Workspace ws;
  SeededRegionGrower::Result res;
  grower({f.color, g.prelim, g.cloud, f.depth, g.plane, f.K, g.R, g.height}, ws, res);
  RealOutcome o;
  o.floor = fraction_set(res.traversable, f.floor);
  o.not_floor = fraction_set(res.traversable, f.not_floor);
  o.under_desk = fraction_set(res.traversable, f.under_desk);
  o.expanded_no_depth = res.expanded_no_depth_px;
  for (int v = 0; v < f.depth.rows; ++v) {
    for (int u = 0; u < f.depth.cols; ++u) {
      const float z = g.cloud.at<cv::Vec3f>(v, u)[2];
      o.high_grown +=
          res.traversable.at<std::uint8_t>(v, u) && std::fabs(z) > p.ground_height_tol_m;
    }
  }
  std::cout << f.name << ": floor recall " << o.floor << ", not-floor grown " << o.not_floor
            << ", expanded without depth " << o.expanded_no_depth << " px\n";
  return o;
}

// Rectangles (x, y, w, h) picked by eye: `floor` is visible floor (with or without depth),
// `not_floor` is furniture, walls and panels.
TEST(SeededRegionGrowerRealFrames, TumDeskGreyConcreteHall) {
  RealFrame f =
      load_rgbd("tum_desk/1", "rgbd_slambook_tum_desk/1.png", "rgbd_slambook_tum_desk/1_depth.png",
                1.0 / 5000, intrinsics(640, 480, 520.9, 521.0, 325.1, 249.7));
  f.fit = {{420, 40, 200, 100}, {200, 452, 300, 25}};
  f.floor = {{420, 40, 200, 100}, {250, 30, 150, 50}};
  // The floor strip at the bottom lies under the desk top: measured from this frame's depth, the
  // top is 0.85 m above the floor at 0.79-1.16 m ahead (column 240) and the strip's floor
  // at 1.25-1.47 m, behind the top's front edge; head clearance (2 m) rules it out.
  f.under_desk = {{200, 452, 300, 25}};
  f.not_floor = {{0, 0, 55, 50}, {200, 0, 400, 20}, {20, 300, 600, 100}};
  const RealOutcome o = grow_real(f, SeededRegionGrower::indoor());
  // measured 0.49. Before soft edges, the barrier margin and head clearance: 0.62 over these two
  // rectangles plus the strip under the desk (0.89 of it grown then).
  EXPECT_GT(o.floor, 0.42);
  EXPECT_LT(o.under_desk, 0.02);  // measured 0
  EXPECT_LT(o.not_floor, 0.005);  // measured 0.0002
  // The far hall floor without depth: measured 15 k px (25 k px before soft edges and the barrier
  // margin, which stop colour-only growth at faint steps; docs/stages/grower_and_sonifier.md).
  EXPECT_GT(o.expanded_no_depth, 12000);
  EXPECT_EQ(o.high_grown, 0);
  // hue-only on this grey floor reaches much less of it
  auto hue_only = SeededRegionGrower::indoor();
  hue_only.saturation_gate = 0.f;
  hue_only.value_min = 0.f;
  EXPECT_LT(grow_real(f, hue_only).floor, 0.5);  // measured 0.39
}

TEST(SeededRegionGrowerRealFrames, TumOfficeFloorBetweenChairs) {
  RealFrame f = load_rgbd("tum_office", "rgbd_open3d_samples/tum/TUM_color.png",
                          "rgbd_open3d_samples/tum/TUM_depth.png", 1.0 / 5000,
                          intrinsics(640, 480, 535.4, 539.2, 320.1, 247.6));
  f.fit = {{250, 420, 120, 50}};
  f.floor = {{250, 420, 120, 50}, {560, 300, 70, 100}, {0, 300, 20, 100}};
  f.not_floor = {{90, 110, 220, 90}, {330, 20, 240, 130}, {0, 0, 40, 60}};
  const RealOutcome o = grow_real(f, SeededRegionGrower::indoor());
  EXPECT_GT(o.floor, 0.7);  // measured 0.76 (0.80 before soft edges, barrier margin, clearance)
  EXPECT_LT(o.not_floor, 0.005);  // measured 0 (0.0024 without the occlusion shadow)
  EXPECT_GT(o.expanded_no_depth,
            12000);  // measured 15 k px (28 k px before soft edges and the barrier margin)
  EXPECT_EQ(o.high_grown, 0);
}

TEST(SeededRegionGrowerRealFrames, NyuHomeCarpet) {
  RealFrame f = load_rgbd("nyu_home/1", "rgbd_slambook_nyu_home/color/1.png",
                          "rgbd_slambook_nyu_home/depth/1.pgm", 1.0 / 1000,
                          intrinsics(640, 480, 518.0, 519.0, 325.5, 253.5));
  f.fit = {{40, 330, 150, 120}};
  f.floor = {{100, 330, 80, 110}, {60, 420, 200, 40}};
  // curtains, and table + chairs. (The dark dresser at the left border, x < 40, which has no depth
  // and the carpet's hue with no edge between them, IS grown: see
  // docs/stages/grower_and_sonifier.md.)
  f.not_floor = {{300, 20, 140, 140}, {400, 300, 200, 150}};
  const RealOutcome o = grow_real(f, SeededRegionGrower::indoor());
  EXPECT_GT(o.floor, 0.93);      // measured 0.956 (1.0 without head clearance: see the stage doc)
  EXPECT_LT(o.not_floor, 0.03);  // measured 0.004
  EXPECT_GT(o.expanded_no_depth,
            4000);  // measured 5.4 k px (9.6 k px before soft edges and the barrier margin)
  EXPECT_EQ(o.high_grown, 0);
}

// KITTI road: monocular colour + the ground-truth road plane (Tr_cam_to_road). Seeds are the
// ego-lane GT pixels nearer than 10 m, given their ray-plane point as if a depth sensor had
// measured them; nothing else has depth. Recall is measured on the ego-lane pixels from 10 m to the
// outdoor max_range_m (25 m): beyond it the grower claims nothing by design (a 0.14 m curb spans <
// 3 px there; docs/stages/grower_and_sonifier.md), and the ego-lane pixels there must stay ungrown.
TEST(SeededRegionGrowerRealFrames, KittiAsphaltEgoLaneRecall) {
  const float max_range = SeededRegionGrower::outdoor().max_range_m;
  const std::string dir = std::string(TRAV_DATA_DIR) + "/road_kitti_lane_gt/training/";
  const cv::Mat color = cv::imread(dir + "image_2/um_000000.png", cv::IMREAD_COLOR);
  const cv::Mat gt = cv::imread(dir + "gt_image_2/um_lane_000000.png", cv::IMREAD_COLOR);
  ASSERT_FALSE(color.empty());
  ASSERT_EQ(gt.size(), color.size());
  std::ifstream calib(dir + "calib/um_000000.txt");
  ASSERT_TRUE(calib.good());
  Eigen::Matrix<float, 3, 4> T = Eigen::Matrix<float, 3, 4>::Zero();
  for (std::string line; std::getline(calib, line);) {
    if (line.rfind("Tr_cam_to_road:", 0) != 0) continue;
    std::istringstream is(line.substr(15));
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) is >> T(r, c);
  }
  // The road frame's y axis points down (camera at y = -1.597 m): up in camera coordinates is
  // -row 1.
  const Eigen::Vector3f up = -T.block<1, 3>(1, 0).transpose();
  const float h = -T(1, 3);
  ASSERT_NEAR(h, 1.6f, 0.05f);
  const Eigen::Matrix3f R = world_from_up(up);
  const CameraIntrinsics K =
      intrinsics(color.cols, color.rows, 721.5377, 721.5377, 609.5593, 172.854);
  cv::Mat cloud(color.size(), CV_32FC3, cv::Scalar::all(kNaN)),
      depth(color.size(), CV_32FC1, cv::Scalar(0));
  cv::Mat prelim(color.size(), CV_8UC1, cv::Scalar(0)),
      ego_far(color.size(), CV_8UC1, cv::Scalar(0));
  cv::Mat ego_beyond(color.size(), CV_8UC1, cv::Scalar(0));
  for (int v = 0; v < color.rows; ++v) {
    for (int u = 0; u < color.cols; ++u) {
      const cv::Vec3b g = gt.at<cv::Vec3b>(v, u);
      const bool ego = g[2] > 200 && g[0] > 200;  // magenta
      const Eigen::Vector3f r = R * Eigen::Vector3f(static_cast<float>((u - K.cx) / K.fx),
                                                    static_cast<float>((v - K.cy) / K.fy), 1.f);
      if (!ego || r.z() >= 0) continue;
      const float t = h / -r.z();
      const float range = std::hypot(t * r.x(), t * r.y());
      if (range < 10.f) {
        prelim.at<std::uint8_t>(v, u) = 255;
        cloud.at<cv::Vec3f>(v, u) = cv::Vec3f(t * r.x(), t * r.y(), 0.f);
        depth.at<float>(v, u) = t;
      } else if (range <= max_range) {
        ego_far.at<std::uint8_t>(v, u) = 255;
      } else {
        ego_beyond.at<std::uint8_t>(v, u) = 255;
      }
    }
  }
  ASSERT_GT(cv::countNonZero(prelim), 10000);
  ASSERT_GT(cv::countNonZero(ego_far), 10000);
  ASSERT_GT(cv::countNonZero(ego_beyond), 500);  // the lane really runs on past max_range_m
  const Plane plane;
  int beyond_grown = -1;
  auto recall = [&](const SeededRegionGrower::Params& p, double* not_road) {
    SeededRegionGrower g(p);
    SeededRegionGrower::Workspace ws;
    SeededRegionGrower::Result res;
    g({color, prelim, cloud, depth, plane, K, R, h}, ws, res);
    // grass strip left of the tram tracks, brick wall, wall behind the cyclist
    *not_road = fraction_set(res.traversable,
                             {{0, 215, 330, 25}, {640, 185, 100, 30}, {1100, 240, 140, 30}});
    beyond_grown = cv::countNonZero(res.traversable & ego_beyond);
    return static_cast<double>(cv::countNonZero(res.traversable & ego_far)) /
           cv::countNonZero(ego_far);
  };
  double not_road = 1;
  const double r_out = recall(SeededRegionGrower::outdoor(), &not_road);
  std::cout << "kitti um_000000: far ego-lane recall " << r_out << ", not-road grown " << not_road
            << ", beyond max range grown " << beyond_grown << " of " << cv::countNonZero(ego_beyond)
            << "\n";
  EXPECT_GT(r_out,
            0.85);  // measured 0.986 (0.93 over the whole lane beyond 10 m when max_range_m was 40)
  EXPECT_LT(not_road, 0.005);   // measured 0
  EXPECT_LE(beyond_grown, 40);  // measured 0
  auto hue_only = SeededRegionGrower::outdoor();
  hue_only.saturation_gate = 0.f;
  hue_only.value_min = 0.f;
  const double r_hue = recall(hue_only, &not_road);
  std::cout << "kitti um_000000 hue-only: far ego-lane recall " << r_hue << "\n";
  EXPECT_LT(r_hue, 0.7);  // measured 0.58
}

// Every numeric field's documented range (seeded_region_grower.hpp, docs/formats.md).
TEST(SeededRegionGrower, EveryParameterHasBothBounds) {
  using P = SeededRegionGrower::Params;
  using test::above;
  using test::expect_range;
  P b;
  expect_range(b, &P::hue_loose_deg, "hue_loose_deg", b.hue_strict_deg, 0.f, 90.f, above(90.f),
               "in (0, 90]");
  expect_range(b, &P::hue_strict_deg, "hue_strict_deg", 1e-3f, 0.f, b.hue_loose_deg,
               above(b.hue_loose_deg), "in (0, hue_loose_deg]");
  expect_range(b, &P::saturation_gate, "saturation_gate", 0.f, -1e-3f, 1.f, above(1.f),
               "in [0, 1]");
  expect_range(b, &P::value_min, "value_min", 0.f, -1e-3f, 1.f, above(1.f), "in [0, 1]");
  expect_range(b, &P::grey_loose, "grey_loose", b.grey_strict, 0.f, 1.f, above(1.f), "in (0, 1]");
  expect_range(b, &P::grey_strict, "grey_strict", 1e-3f, 0.f, b.grey_loose, above(b.grey_loose),
               "in (0, grey_loose]");
  P c = b;
  c.canny_high = 4096.0;
  expect_range(c, &P::canny_low, "canny_low", 0.0, -1e-3, 4096.0, above(4096.0), "in [0, 4096]");
  expect_range(b, &P::canny_high, "canny_high", b.canny_low, test::below(b.canny_low), 4096.0,
               above(4096.0), "in [canny_low, 4096]");
  P h = b;
  h.overhang_min_height_m = 1.5f;  // above every ground_height_tol_m tried
  h.head_clearance_m = 0.f;
  expect_range(h, &P::ground_height_tol_m, "ground_height_tol_m", 1e-4f, 0.f, 1.f, above(1.f),
               "in (0, 1]");
  expect_range(b, &P::max_height_step_m, "max_height_step_m", 1e-4f, 0.f, 1.f, above(1.f),
               "in (0, 1]");
  expect_range(b, &P::max_depth_step_ratio, "max_depth_step_ratio", 1e-4f, 0.f, 1.f, above(1.f),
               "in (0, 1]");
  expect_range(b, &P::max_range_m, "max_range_m", 1e-3f, 0.f, 100.f, above(100.f), "in (0, 100]");
  expect_range(b, &P::blur_ksize, "blur_ksize", 1, -1, 31, 33, "odd and in [1, 31]");
  expect_range(b, &P::num_threads, "num_threads", 1, 0, 2, 3, "in [1, 2]");
  expect_range(b, &P::seed_model_min_fraction, "seed_model_min_fraction", 0.f, -1e-6f, 0.1f,
               above(0.1f), "in [0, 0.1]");
  expect_range(b, &P::shadow_run_px, "shadow_run_px", 0, -1, 64, 65, "in [0, 64]");
  expect_range(b, &P::soft_edge_value, "soft_edge_value", 0.f, -1e-3f, 1.f, above(1.f),
               "in [0, 1]");
  expect_range(b, &P::soft_edge_span_px, "soft_edge_span_px", 2, 0, 16, 18, "even and in [2, 16]");
  expect_range(b, &P::overhang_min_points, "overhang_min_points", 1, 0, 1000, 1001, "in [1, 1000]");
  EXPECT_TRUE(SeededRegionGrower::indoor().validate().empty());
  EXPECT_TRUE(SeededRegionGrower::outdoor().validate().empty());
}

}  // namespace
}  // namespace trav
