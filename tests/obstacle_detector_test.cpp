// ObstacleDetector on analytic scenes: a camera 1.5 m above a floor, pitched
// down 25 deg, with boxes, overhangs and drop-offs ray-cast exactly (optionally
// with sensor or stereo noise and dropouts). Known geometry in, known distances
// out.
#include "traversable/obstacle_detector.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "params_range.hpp"
#include "synthetic_camera.hpp"
#include "traversable/depth_disparity_fusion.hpp"
#include "traversable/errors.hpp"
#include "traversable/plane_segmenter.hpp"
#include "traversable/world_frame_transformer.hpp"

namespace trav {
namespace {

constexpr float kH = 1.5f;
constexpr float kPitch = 25.f;

struct Box {
  Eigen::Vector3f lo, hi;  // world, m
};

struct Scene {
  std::vector<Box> boxes;
  float drop_y = 1e9f;  // floor is at drop_z for y > drop_y
  float drop_z = 0.f;
  float hole_y0 = 1e9f,
        hole_y1 = 1e9f;          // no floor (no return) for y in [hole_y0, hole_y1)
  float floor_max_range = 1e9f;  // no floor beyond this horizontal range
};

// Ray parameter (camera depth: the ray's camera z is 1) of the nearest hit, 0
// for none.
float cast(const Scene& s, const Eigen::Vector3f& c, const Eigen::Vector3f& d) {
  float best = std::numeric_limits<float>::infinity();
  auto floor_hit = [&](float z, float y_min, float y_max) {
    if (d.z() >= 0.f) return;
    const float t = (z - c.z()) / d.z();
    const Eigen::Vector3f p = c + t * d;
    if (p.y() < y_min || p.y() >= y_max) return;
    if (p.y() >= s.hole_y0 && p.y() < s.hole_y1) return;
    if (std::hypot(p.x(), p.y()) > s.floor_max_range) return;
    best = std::min(best, t);
  };
  floor_hit(0.f, -1e9f, s.drop_y);
  floor_hit(s.drop_z, s.drop_y, 1e9f);
  for (const Box& b : s.boxes) {
    float t0 = 0.f, t1 = std::numeric_limits<float>::infinity();
    bool hit = true;
    for (int a = 0; a < 3 && hit; ++a) {
      if (std::fabs(d[a]) < 1e-9f) {
        hit = c[a] >= b.lo[a] && c[a] <= b.hi[a];
        continue;
      }
      float ta = (b.lo[a] - c[a]) / d[a], tb = (b.hi[a] - c[a]) / d[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      hit = t0 <= t1;
    }
    if (hit && t0 > 0.f) best = std::min(best, t0);
  }
  return std::isfinite(best) ? best : 0.f;
}

struct Noise {
  float a = 0.f, b = 0.f;                        // sensor sigma = a + b z^2
  float stereo_fB = 0.f, stereo_sigma_px = 0.f;  // stereo sigma = z^2 sigma / fB
  float dropout = 0.f;                           // fraction of pixels without depth
  unsigned seed = 1;
};

struct Frame {
  CameraIntrinsics K = test::vga_intrinsics();
  Eigen::Matrix3f R = test::pitched_camera(kPitch);
  cv::Mat depth, cloud, source;
};

Frame render(const Scene& s, const Noise& n = {}, float max_depth = 5.f) {
  Frame f;
  f.depth.create(f.K.height, f.K.width, CV_32FC1);
  std::mt19937 rng(n.seed);
  std::normal_distribution<float> g(0.f, 1.f);
  std::uniform_real_distribution<float> uni(0.f, 1.f);
  const Eigen::Vector3f c(0, 0, kH);
  for (int v = 0; v < f.K.height; ++v) {
    for (int u = 0; u < f.K.width; ++u) {
      const Eigen::Vector3f ray((u - f.K.cx) / f.K.fx, (v - f.K.cy) / f.K.fy, 1.0);
      float z = cast(s, c, f.R * ray);
      if (z > max_depth || z < 0.4f) z = 0.f;
      if (z > 0.f) {
        const float sigma =
            n.stereo_fB > 0.f ? z * z * n.stereo_sigma_px / n.stereo_fB : n.a + n.b * z * z;
        z += sigma * g(rng);
        if (n.dropout > 0.f && uni(rng) < n.dropout) z = 0.f;
      }
      f.depth.at<float>(v, u) = z;
    }
  }
  WorldFrameTransformer::Params tp;
  tp.max_depth_m = 10.f;
  WorldFrameTransformer wft(tp);
  WorldFrameTransformer::Result w;
  wft({f.depth, f.K, f.R, kH}, w);
  f.cloud = w.cloud.clone();
  return f;
}

EncodableLimits limits(float d2 = 5.f) {
  EncodableLimits L;
  L.known = true;
  // Bottom ray 25 + 24.6 deg below the horizon at 1.5 m: d1 = 1.5 / tan(49.6
  // deg) = 1.28 m.
  L.d1_m = 1.28f;
  L.d2_m = d2;
  L.head_min_m = 0.4f;
  L.tilt_deg = kPitch;
  L.camera_height_m = kH;
  return L;
}

struct Detect {
  ObstacleDetector det;
  ObstacleDetector::Workspace ws;
  ObstacleDetector::State st;
  ObstacleDetector::Result res;
  Plane plane;                                    // z = 0
  float sensor_max_m = 0.f;                       // Input::sensor_max_range_m (fused depth)
  bool passive = false;                           // Input::stereo_passive
  const DepthOdometry::Result* motion = nullptr;  // Input::motion
  explicit Detect(ObstacleDetector::Params p = {}) : det(p) {}
  const ObstacleDetector::Result& operator()(const Frame& f, const EncodableLimits& L = limits(),
                                             const Plane* pl = nullptr,
                                             const cv::Mat* src = nullptr, float yaw = 0.f,
                                             HazardSource kind = HazardSource::Depth,
                                             float fB = 0.f) {
    ObstacleDetector::Input in{f.cloud, src, pl ? pl : &plane, L, f.K, f.R};
    in.camera_height_m = kH;
    in.yaw_change_deg = yaw;
    in.kind = kind;
    in.stereo_fB = fB;
    in.sensor_max_range_m = sensor_max_m;
    in.stereo_passive = passive;
    in.motion = motion;
    det(in, ws, st, res);
    return res;
  }
};

// Bins whose whole span lies within [lo, hi] degrees.
std::vector<int> bins_within(const VirtualScan& s, float lo, float hi) {
  std::vector<int> out;
  for (int i = 0; i < s.bins(); ++i)
    if (s.from_deg + i * s.bin_deg >= lo && s.from_deg + (i + 1) * s.bin_deg <= hi)
      out.push_back(i);
  return out;
}

TEST(ObstacleDetector, FlatFloorIsKnownAndClear) {
  Detect run;
  const auto& r = run(render({}));
  ASSERT_EQ(r.status, Status::Ok);
  ASSERT_EQ(r.scan.bins(),
            32);  // 2 deg bins over the 62.7 deg HFOV of fx 525 at 640 px (ceil)
  for (int i = 0; i < r.scan.bins(); ++i) {
    EXPECT_EQ(r.scan.unknown[i], 0) << i;
    EXPECT_EQ(r.scan.body[i], VirtualScan::kNone) << i;
    EXPECT_EQ(r.scan.head[i], VirtualScan::kNone) << i;
    EXPECT_EQ(r.scan.dropoff[i], VirtualScan::kNone) << i;
  }
  EXPECT_TRUE(r.obstacles.empty());
  EXPECT_EQ(r.barrier_px, 0);
}

TEST(ObstacleDetector, DepthReachingShortOfD2LeavesClearBinsUnknown) {
  // The sensor returns nothing beyond 3.5 m although the limits say 5 m: "nothing within 5 m"
  // is not known, so bins without an obstacle are unknown; a box at 2 m is still reported.
  Scene s;
  s.boxes.push_back({{-0.3f, 2.0f, 0.f}, {0.3f, 2.5f, 0.8f}});
  Detect run;
  const auto& r = run(render(s, {}, 3.5f));
  for (int i : bins_within(r.scan, -6.f, 6.f)) {
    EXPECT_EQ(r.scan.unknown[i], 0) << i;
    EXPECT_NEAR(r.scan.body[i], 2.0f, 0.06f) << i;
  }
  for (int i : bins_within(r.scan, 15.f, 40.f)) EXPECT_EQ(r.scan.unknown[i], 1) << i;
}

TEST(ObstacleDetector, BoxAheadIsABodyObstacleAtItsDistance) {
  Scene s;
  s.boxes.push_back({{-0.3f, 2.0f, 0.f}, {0.3f, 2.5f, 0.8f}});
  Detect run;
  const auto& r = run(render(s));
  ASSERT_EQ(r.status, Status::Ok);
  // Bins entirely inside the box's face (+-8.5 deg at 2 m): its distance
  // (nearest point 2.0 m in the centre, 2.0 / cos(bearing) at the bin edges,
  // measured on the 0.1 m cells' nearest point).
  const auto inside = bins_within(r.scan, -8.f, 8.f);
  ASSERT_GE(inside.size(), 6u);
  for (int i : inside) {
    EXPECT_EQ(r.scan.unknown[i], 0);
    EXPECT_NEAR(r.scan.body[i], 2.0f, 0.06f) << "bin " << i;
    EXPECT_EQ(r.scan.head[i], VirtualScan::kNone) << "a box standing on the floor is no overhang";
    EXPECT_EQ(r.scan.dropoff[i], VirtualScan::kNone);
  }
  // Far off to the side: clear.
  for (int i : bins_within(r.scan, 15.f, 40.f)) EXPECT_EQ(r.scan.body[i], VirtualScan::kNone) << i;
  ASSERT_EQ(r.obstacles.size(), 1u);
  const Obstacle& o = r.obstacles[0];
  EXPECT_EQ(o.kind, HazardKind::Body);
  EXPECT_NEAR(o.distance_m, 2.0f, 0.05f);
  EXPECT_NEAR(o.bearing_deg, 0.f, 2.f);
  EXPECT_NEAR(o.width_m, 0.6f, 0.2f);
  EXPECT_NEAR(o.bottom_m, 0.15f,
              0.03f);  // the lowest surface that counts as body
  EXPECT_NEAR(o.top_m, 0.8f, 0.03f);
  EXPECT_GE(o.id, 1);
  EXPECT_EQ(o.age_frames, 0);
  EXPECT_EQ(o.source, HazardSource::Depth);
  EXPECT_GT(r.barrier_px, 0) << "a standing obstacle bars the grower";
  // The barrier covers the floor at the box's foot (pixels of floor points in
  // the box's cells).
  EXPECT_GT(r.barrier_px, 2000);
}

TEST(ObstacleDetector, OverhangAtHeadHeightIsHead) {
  Scene s;
  // A shelf 0.6 m deep from 1.2 to 1.3 m above the floor (camera 1.5 m: head
  // band from 1.0 m).
  s.boxes.push_back({{-0.4f, 2.0f, 1.2f}, {0.4f, 2.6f, 1.3f}});
  Detect run;
  const auto& r = run(render(s));
  const auto inside = bins_within(r.scan, -10.f, 10.f);
  ASSERT_GE(inside.size(), 6u);
  for (int i : inside) {
    EXPECT_NEAR(r.scan.head[i], 2.0f, 0.1f) << "bin " << i;
    EXPECT_NEAR(r.scan.body[i], 2.0f, 0.1f)
        << "bin " << i << ": an overhang is also a body surface";
  }
  ASSERT_FALSE(r.obstacles.empty());
  EXPECT_EQ(r.obstacles[0].kind, HazardKind::Head);
  EXPECT_NEAR(r.obstacles[0].bottom_m, 1.2f, 0.05f);
  EXPECT_EQ(r.barrier_px, 0)
      << "the floor under an overhang is the grower's head-clearance business";
}

// A thin pole in front of a bollard and a hanging sign behind both: the pole is the bin's nearest
// body, and the sign is still the bin's nearest overhang (the truth's: a 6 cm pole hides a sliver
// of a 2 deg wedge, not the sign across it). Before, the search for a head stopped at the first
// standing body more than two cells behind the nearest one (here the bollard; hazard_street: the
// awning's valance behind the sign post, 7 of the 17 head bins dual mode missed, seed 7).
TEST(ObstacleDetector, OverhangBehindAPoleAndABollardIsStillTheBinsHead) {
  Scene s;
  s.boxes.push_back({{-0.03f, 1.5f, 0.f}, {0.03f, 1.56f, 1.8f}});  // pole
  s.boxes.push_back({{-0.3f, 2.0f, 0.f}, {0.3f, 2.1f, 0.9f}});     // bollard
  s.boxes.push_back({{-0.5f, 2.5f, 1.1f}, {0.5f, 2.53f, 1.4f}});   // sign
  Detect run;
  const auto& r = run(render(s));
  const int b = r.scan.bin_of(0.f);
  ASSERT_GE(b, 0);
  EXPECT_EQ(r.scan.unknown[b], 0);
  EXPECT_NEAR(r.scan.body[b], 1.5f, 0.1f) << "the pole";
  EXPECT_NEAR(r.scan.head[b], 2.5f, 0.1f) << "the sign behind the pole and the bollard";
  // The bins beside the pole: the bollard is their body, the sign their head.
  const auto beside = bins_within(r.scan, 2.f, 8.f);
  ASSERT_GE(beside.size(), 2u);
  for (int i : beside) {
    EXPECT_NEAR(r.scan.body[i], 2.0f, 0.1f) << "bin " << i;
    EXPECT_NEAR(r.scan.head[i], 2.5f, 0.1f) << "bin " << i;
  }
}

// Lateral spill (Params::edge_spill_samples): a box 2 m ahead whose right edge passes the edge of
// its bin by 2 mm, a quarter of the 7.6 mm between samples there (2 px at fx 525), leaves no point
// in the next bin, whose floor is seen: without the rule that bin reads clear although the box is
// in its wedge (the truth's rule), the dangerous error; with it, the box's distance. A box ending
// 5 mm before the edge (0.66 of a sample step) does not spill, and inside the box the bins keep
// their own distance.
TEST(ObstacleDetector, ObjectEdgeEnteringTheNextBinByLessThanASampleIsReportedThere) {
  Detect probe;
  const VirtualScan& s0 = probe(render({})).scan;
  const int bin = s0.bin_of(0.9f);  // the bin right of the box
  ASSERT_GE(bin, 1);
  const float edge_deg = s0.from_deg + static_cast<float>(bin) * s0.bin_deg;
  const float x_edge = 2.0f * std::tan(edge_deg * 3.14159265f / 180.f);
  auto run = [&](float past_m, float spill, float z0 = 0.f, float z1 = 0.8f) {
    Scene s;
    s.boxes.push_back({{x_edge + past_m - 0.4f, 2.0f, z0}, {x_edge + past_m, 2.5f, z1}});
    ObstacleDetector::Params p;
    p.edge_spill_samples = spill;
    Detect det(p);
    return det(render(s)).scan;
  };
  const VirtualScan off = run(0.002f, 0.f), on = run(0.002f, 1.f);
  EXPECT_EQ(off.unknown[bin], 0);
  EXPECT_EQ(off.body[bin], VirtualScan::kNone) << "no point of the box in the bin (the control)";
  EXPECT_EQ(on.unknown[bin], 0);
  EXPECT_NEAR(on.body[bin], 2.0f, 0.05f);
  for (int i = bin - 4; i < bin; ++i) {
    EXPECT_NEAR(off.body[i], 2.0f, 0.06f) << "bin " << i;
    EXPECT_EQ(on.body[i], off.body[i]) << "inside the box, bin " << i;
  }
  const VirtualScan short_of = run(-0.005f, 1.f);
  EXPECT_EQ(short_of.unknown[bin], 0);
  EXPECT_EQ(short_of.body[bin], VirtualScan::kNone) << "a box ending before the edge stays out";
  EXPECT_NEAR(short_of.body[bin - 1], 2.0f, 0.06f);
  // An overhang (a shelf at 1.2-1.4 m, free below) is a body of its bins too, and its end spills
  // as a body; the overhang itself is not spilled. This one ends 2 mm before the edge, its last
  // samples within a step of it: the rule cannot tell it from one that enters the next bin, and
  // reports it there (the cost of the rule, a false near, the price of the farther it removes).
  const VirtualScan shelf_off = run(-0.002f, 0.f, 1.2f, 1.4f);
  const VirtualScan shelf_on = run(-0.002f, 1.f, 1.2f, 1.4f);
  EXPECT_NEAR(shelf_off.head[bin - 1], 2.0f, 0.06f) << "the shelf is an overhang";
  EXPECT_EQ(shelf_off.body[bin], VirtualScan::kNone);
  EXPECT_EQ(shelf_off.unknown[bin], 0);
  EXPECT_NEAR(shelf_on.body[bin], 2.0f, 0.06f);
  EXPECT_EQ(shelf_on.head[bin], VirtualScan::kNone);
}

// Edge doubt (Params::edge_doubt_samples), stereo depth: the same box, its right edge 2 mm past
// its bin's edge. On stereo depth its few points beside an object are as often mismatches as its
// edge, so the spill does not apply (a near report made of them would be a false near): the next
// bin reads clear without the rule (the dangerous error, hazard_room stereo: 0.04), and is unknown
// with it. A box ending 1.5 sample steps before the edge leaves the bin judged (the rule reaches
// one step), and inside the box the bins keep their distance.
TEST(ObstacleDetector, StereoObjectEdgeAtItsBinsEdgeLeavesTheNextBinUnknown) {
  Detect probe;
  const VirtualScan& s0 = probe(render({})).scan;
  const int bin = s0.bin_of(0.9f);
  ASSERT_GE(bin, 1);
  const float edge_deg = s0.from_deg + static_cast<float>(bin) * s0.bin_deg;
  const float x_edge = 2.0f * std::tan(edge_deg * 3.14159265f / 180.f);
  const float fB = 525.f * 0.05f;
  auto run = [&](float past_m, float doubt, HazardSource kind) {
    Scene s;
    s.boxes.push_back({{x_edge + past_m - 0.4f, 2.0f, 0.f}, {x_edge + past_m, 2.5f, 0.8f}});
    const Frame f = render(s);
    cv::Mat src(f.depth.size(), CV_8UC1, cv::Scalar(static_cast<int>(DepthSource::Stereo)));
    ObstacleDetector::Params p;
    p.edge_doubt_samples = doubt;
    Detect det(p);
    return det(f, limits(), nullptr, &src, 0.f, kind, fB).scan;
  };
  const VirtualScan off = run(0.002f, 0.f, HazardSource::Stereo);
  const VirtualScan on = run(0.002f, 1.f, HazardSource::Stereo);
  EXPECT_EQ(off.unknown[bin], 0);
  EXPECT_EQ(off.body[bin], VirtualScan::kNone) << "the control: no point of the box in the bin";
  EXPECT_EQ(on.unknown[bin], 1) << "its edge may reach into the bin: not clear";
  for (int i = bin - 4; i < bin; ++i) {
    EXPECT_EQ(on.unknown[i], 0) << "inside the box, bin " << i;
    EXPECT_NEAR(on.body[i], 2.0f, 0.06f) << "inside the box, bin " << i;
  }
  // 1.5 steps short of the edge (a step is 7.6 mm at 2 m, 2 px at fx 525): outside the doubt.
  const VirtualScan short_of = run(-0.0114f, 1.f, HazardSource::Stereo);
  EXPECT_EQ(short_of.unknown[bin], 0);
  EXPECT_EQ(short_of.body[bin], VirtualScan::kNone);
  // Sensor depth places the edge: there the spill reports it, and the doubt does not apply.
  const VirtualScan depth = run(0.002f, 1.f, HazardSource::Depth);
  EXPECT_EQ(depth.unknown[bin], 0);
  EXPECT_NEAR(depth.body[bin], 2.0f, 0.05f);
}

// ...but a surface that goes on across a bin's edge is no object's end: a wall along the walk
// 0.8 m to the right, seen obliquely in stereo noise (0.5 px, f B = 525 x 0.05 m), lies in each
// bin nearer at its outer edge than at its inner one, and the bin's distance (the near quantile of
// its points) lies farther than its neighbour's nearest point at the shared edge. Every bin of it
// stays judged, at the wall's distance give or take the noise (sim:corridor, stereo: body within
// 1.000 -> 0.884 when the rule did not look at the bin's own points at that edge; here, 1-3 of the
// wall's bins of these four noise seeds went unknown).
TEST(ObstacleDetector, StereoWallAlongTheWalkIsNoObjectsEdge) {
  Noise n;
  n.stereo_fB = 525.f * 0.05f;
  n.stereo_sigma_px = 0.5f;
  for (unsigned seed : {4u, 5u, 6u, 7u}) {
    SCOPED_TRACE(seed);
    n.seed = seed;
    Scene s;
    constexpr float X = 0.8f;
    s.boxes.push_back({{X, 1.0f, 0.f}, {X + 0.05f, 6.5f, 1.5f}});
    const Frame f = render(s, n, 8.f);
    cv::Mat src(f.depth.size(), CV_8UC1, cv::Scalar(static_cast<int>(DepthSource::Stereo)));
    Detect run;
    const auto& r = run(f, limits(8.f), nullptr, &src, 0.f, HazardSource::Stereo, n.stereo_fB);
    int wall_bins = 0;
    for (int i = 0; i < r.scan.bins(); ++i) {
      const float a = r.scan.centre_deg(i) * static_cast<float>(M_PI) / 180.f;
      const float outer = a + 0.5f * r.scan.bin_deg * static_cast<float>(M_PI) / 180.f;
      const float range = X / std::sin(outer);  // the wall's nearest point in the bin
      if (!(a > 0.f) || range > 4.f || range * std::cos(outer) < 1.6f) continue;  // in view, 4 m
      ++wall_bins;
      EXPECT_EQ(r.scan.unknown[i], 0) << "bin " << i << " at " << r.scan.centre_deg(i) << " deg";
      // Within the scan's tolerance and two stereo sigmas (the near quantile of the noise).
      const float sigma = range * range * n.stereo_sigma_px / n.stereo_fB;
      EXPECT_NEAR(r.scan.body[i], range, std::max(0.15f, 0.1f * range) + 2.f * sigma)
          << "bin " << i;
    }
    EXPECT_GE(wall_bins, 4);
  }
}

TEST(ObstacleDetector, TallBoxTopAndWallPosterAreNoOverhang) {
  Scene s;
  s.boxes.push_back({{-0.4f, 2.0f, 0.f}, {0.4f, 2.8f, 1.2f}});   // a counter seen from above
  s.boxes.push_back({{1.5f, 1.0f, 0.f}, {1.6f, 6.f, 2.5f}});     // a wall on the right
  s.boxes.push_back({{1.45f, 2.5f, 1.1f}, {1.5f, 3.2f, 1.6f}});  // a poster on it
  Detect run;
  const auto& r = run(render(s));
  for (int i = 0; i < r.scan.bins(); ++i) EXPECT_EQ(r.scan.head[i], VirtualScan::kNone) << i;
  for (int i : bins_within(r.scan, -10.f, 10.f)) EXPECT_NEAR(r.scan.body[i], 2.0f, 0.07f) << i;
}

TEST(ObstacleDetector, StepDownIsADropoffAtItsEdge) {
  Scene s;
  s.drop_y = 3.0f;
  s.drop_z = -0.3f;
  Detect run;
  const auto& r = run(render(s));
  const auto centre = bins_within(r.scan, -20.f, 20.f);
  for (int i : centre) {
    const float edge = 3.0f / std::cos(r.scan.centre_deg(i) * static_cast<float>(M_PI) / 180.f);
    EXPECT_NEAR(r.scan.dropoff[i], edge, std::max(0.15f, 0.1f * edge)) << "bin " << i;
    EXPECT_EQ(r.scan.body[i], VirtualScan::kNone) << i;
    EXPECT_EQ(r.scan.unknown[i], 0) << i;
  }
  int drops = 0;
  for (const Obstacle& o : r.obstacles) {
    if (o.kind != HazardKind::Dropoff) continue;
    ++drops;
    EXPECT_NEAR(o.distance_m, 3.0f, 0.15f);
    EXPECT_NEAR(o.bottom_m, -0.3f, 0.05f);
  }
  EXPECT_EQ(drops, 1);
  EXPECT_GT(r.barrier_px, 0) << "the ground beyond a drop-off edge bars the grower";
}

// A step down 2.8 m ahead behind a box 0.4 m tall at 1.4-1.6 m (a waste bin in front of a stage's
// edge): the rays over the box reach the floor from 2.2 m on, so the ground resumes behind the box
// before the fall, and the edge is in the box's bins too (hazard_stairs: the bins of the waste bin
// missed the stage's edge behind it). A step down right behind the box (its edge hidden by it) is
// not reported there: the edge could be anywhere behind the box.
TEST(ObstacleDetector, DropoffBehindABodyIsFoundWhereTheGroundResumesBeforeIt) {
  for (const bool beyond : {true, false}) {
    SCOPED_TRACE(beyond);
    ObstacleDetector::Params p;
    p.dropoff_beyond_body = beyond;
    Scene s;
    s.boxes.push_back({{-0.2f, 1.4f, 0.f}, {0.2f, 1.6f, 0.4f}});
    s.drop_y = 2.8f;
    s.drop_z = -0.3f;
    Detect run(p);
    const auto& r = run(render(s));
    const auto box_bins = bins_within(r.scan, -6.f, 6.f);
    ASSERT_GE(box_bins.size(), 4u);
    for (int i : box_bins) {
      EXPECT_NEAR(r.scan.body[i], 1.4f, 0.1f) << "bin " << i;
      EXPECT_EQ(r.scan.unknown[i], 0) << "bin " << i;
      const float edge = 2.8f / std::cos(r.scan.centre_deg(i) * static_cast<float>(M_PI) / 180.f);
      if (beyond)
        EXPECT_NEAR(r.scan.dropoff[i], edge, 0.15f) << "bin " << i;
      else
        EXPECT_EQ(r.scan.dropoff[i], VirtualScan::kNone) << "bin " << i << " (the control)";
    }
  }
  // The fall right behind the box: no ground of the wearer's level is seen between them.
  Scene s;
  s.boxes.push_back({{-0.2f, 1.4f, 0.f}, {0.2f, 1.6f, 0.4f}});
  s.drop_y = 1.6f;
  s.drop_z = -0.3f;
  Detect run;
  const auto& r = run(render(s));
  for (int i : bins_within(r.scan, -4.f, 4.f))
    EXPECT_EQ(r.scan.dropoff[i], VirtualScan::kNone)
        << "bin " << i << ": an edge hidden by the box";
}

TEST(ObstacleDetector, KerbDownOf12cmIsFoundAndA6cmStepIsNot) {
  for (float fall : {0.12f, 0.06f}) {
    Scene s;
    s.drop_y = 2.5f;
    s.drop_z = -fall;
    Detect run;
    const auto& r = run(render(s, {0.002f, 0.0014f, 0, 0, 0.f, 5}));
    int found = 0;
    const auto centre = bins_within(r.scan, -10.f, 10.f);
    for (int i : centre) found += r.scan.dropoff[i] < 3.0f;
    if (fall > 0.1f) {
      EXPECT_EQ(found, static_cast<int>(centre.size())) << "kerb " << fall;
    } else {
      EXPECT_EQ(found, 0) << "a " << fall << " m step is no drop-off (> 0.10 m)";
    }
  }
}

TEST(ObstacleDetector, GroundEndingEarlyInsideTheRangeIsADropoff) {
  Scene s;
  s.hole_y0 = 2.5f;  // nothing returns from 2.5 to 4.5 m ahead (a pit deeper
                     // than the range)
  s.hole_y1 = 4.5f;
  Detect run;
  const auto& r = run(render(s));
  for (int i : bins_within(r.scan, -15.f, 15.f)) {
    const float edge = 2.5f / std::cos(r.scan.centre_deg(i) * static_cast<float>(M_PI) / 180.f);
    EXPECT_NEAR(r.scan.dropoff[i], edge, 0.15f) << "bin " << i;
  }
}

TEST(ObstacleDetector, NoisyFloorWithDropoutsMakesNoPhantoms) {
  for (unsigned seed : {1u, 2u, 3u}) {
    Noise n;
    n.a = 0.002f;
    n.b = 0.0030f;  // twice the Kinect figure
    n.dropout = 0.05f;
    n.seed = seed;
    Detect run;
    const auto& r = run(render({}, n));
    for (int i = 0; i < r.scan.bins(); ++i) {
      EXPECT_EQ(r.scan.body[i], VirtualScan::kNone) << "seed " << seed << " bin " << i;
      EXPECT_EQ(r.scan.dropoff[i], VirtualScan::kNone) << "seed " << seed << " bin " << i;
      EXPECT_EQ(r.scan.unknown[i], 0) << "seed " << seed << " bin " << i;
    }
    EXPECT_TRUE(r.obstacles.empty()) << "seed " << seed;
  }
}

TEST(ObstacleDetector, StereoNoiseGrowingWithZSquaredMakesNoPhantoms) {
  // f B = 525 px * 0.05 m; 0.25 px: sigma_z 0.19 m at 5 m, height sigma ~6 cm
  // there.
  Noise n;
  n.stereo_fB = 525.f * 0.05f;
  n.stereo_sigma_px = 0.25f;
  for (unsigned seed : {4u, 5u}) {
    n.seed = seed;
    const Frame f = render({}, n, 8.f);
    cv::Mat src(f.depth.size(), CV_8UC1, cv::Scalar(static_cast<int>(DepthSource::Stereo)));
    Detect run;
    const auto& r = run(f, limits(8.f), nullptr, &src, 0.f, HazardSource::Stereo, n.stereo_fB);
    for (int i = 0; i < r.scan.bins(); ++i) {
      EXPECT_EQ(r.scan.body[i], VirtualScan::kNone) << "seed " << seed << " bin " << i;
      EXPECT_EQ(r.scan.dropoff[i], VirtualScan::kNone) << "seed " << seed << " bin " << i;
    }
    // ...and the widened thresholds still see a real obstacle in the same
    // noise: a box at 4 m (stereo sigma_z 0.15 m there), within the issue's
    // max(0.15 m, 10 %).
    Scene s;
    s.boxes.push_back({{-0.4f, 4.0f, 0.f}, {0.4f, 4.4f, 1.0f}});
    const Frame fb = render(s, n, 8.f);
    Detect with_box;
    const auto& rb =
        with_box(fb, limits(8.f), nullptr, &src, 0.f, HazardSource::Stereo, n.stereo_fB);
    const auto inside = bins_within(rb.scan, -5.f, 5.f);
    ASSERT_GE(inside.size(), 4u);
    for (int i : inside)
      EXPECT_NEAR(rb.scan.body[i], 4.0f, 0.4f) << "seed " << seed << " bin " << i;
    ASSERT_FALSE(rb.obstacles.empty());
    EXPECT_EQ(rb.obstacles[0].source, HazardSource::Stereo);
  }
}

// Passive stereo depth: a bar at head height (1.2-1.35 m, camera 1.5 m) 3 m ahead in front of a
// wall at 6 m, the bar and the wall above 1 m without stereo depth (a thin, weakly textured object
// against a textureless background: hazard_street's branch at 3.3 m, passive pair). The ground up
// to the wall and the wall's lower part are measured, so without the head band rule the bins are
// judged and report the wall at 6 m -- twice as far as the bar (the dangerous error). With it they
// are unknown. Controls: the same frame as sensor depth and as an active pair's (whose dots texture
// everything in range: no return is nothing there), and the bar and wall measured by stereo (the
// rule does not fire where the head band is seen).
TEST(ObstacleDetector, PassiveStereoHeadBandWithoutDepthLeavesTheBinUnknown) {
  Scene s;
  s.boxes.push_back({{-6.f, 6.f, 0.f}, {6.f, 6.2f, 3.f}});
  s.boxes.push_back({{-0.5f, 3.f, 1.2f}, {0.5f, 3.1f, 1.35f}});
  const Frame seen = render(s, {}, 8.f);
  Frame blank = seen;
  blank.cloud = seen.cloud.clone();
  cv::Mat src(seen.depth.size(), CV_8UC1, cv::Scalar(static_cast<int>(DepthSource::Stereo)));
  cv::Mat src_blank = src.clone();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  int blanked = 0;
  for (int v = 0; v < blank.cloud.rows; ++v)
    for (int u = 0; u < blank.cloud.cols; ++u) {
      cv::Vec3f& p = blank.cloud.at<cv::Vec3f>(v, u);
      if (!std::isfinite(p[0]) || !((p[1] < 3.2f && p[2] > 1.1f) || (p[1] > 5.9f && p[2] > 1.f)))
        continue;
      p = cv::Vec3f(nan, nan, nan);
      src_blank.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(DepthSource::None);
      ++blanked;
    }
  ASSERT_GT(blanked, 1000);
  const float fB = 525.f * 0.05f;
  const auto inside_of = [](const VirtualScan& sc) { return bins_within(sc, -8.f, 8.f); };

  Detect with;
  with.passive = true;
  const auto& r = with(blank, limits(8.f), nullptr, &src_blank, 0.f, HazardSource::Stereo, fB);
  ASSERT_EQ(r.status, Status::Ok);
  const auto inside = inside_of(r.scan);
  ASSERT_GE(inside.size(), 6u);
  for (int i : inside) EXPECT_EQ(r.scan.unknown[i], 1) << "bin " << i;

  ObstacleDetector::Params off;
  off.head_unseen_max_fraction = 1.f;
  Detect without(off);
  without.passive = true;
  const auto& r0 = without(blank, limits(8.f), nullptr, &src_blank, 0.f, HazardSource::Stereo, fB);
  for (int i : inside) {
    EXPECT_EQ(r0.scan.unknown[i], 0) << "bin " << i << ": the control judges the bin";
    EXPECT_NEAR(r0.scan.body[i], 6.f, 0.2f) << "bin " << i << ": ...and reports the wall";
  }

  Detect sensor;
  const auto& rs = sensor(blank, limits(8.f), nullptr, nullptr);
  for (int i : inside) EXPECT_EQ(rs.scan.unknown[i], 0) << "bin " << i << ": sensor depth";
  Detect active;
  const auto& ra = active(blank, limits(8.f), nullptr, &src_blank, 0.f, HazardSource::Stereo, fB);
  for (int i : inside) EXPECT_EQ(ra.scan.unknown[i], 0) << "bin " << i << ": an active pair";

  Detect measured;
  measured.passive = true;
  const auto& rm = measured(seen, limits(8.f), nullptr, &src, 0.f, HazardSource::Stereo, fB);
  for (int i : inside) {
    EXPECT_EQ(rm.scan.unknown[i], 0) << "bin " << i << ": the bar seen by stereo";
    EXPECT_NEAR(rm.scan.body[i], 3.f, 0.15f) << "bin " << i;
  }
}

TEST(ObstacleDetector, FilledDepthIsNeverAnObstacleByItself) {
  Scene s;
  s.boxes.push_back({{-0.3f, 2.0f, 0.f}, {0.3f, 2.5f, 0.8f}});
  const Frame f = render(s);
  // Mark every pixel of the box as filled (e.g. the densifier invented it).
  cv::Mat src(f.depth.size(), CV_8UC1, cv::Scalar(static_cast<int>(DepthSource::Sensor)));
  for (int v = 0; v < f.cloud.rows; ++v)
    for (int u = 0; u < f.cloud.cols; ++u)
      if (f.cloud.at<cv::Vec3f>(v, u)[2] > 0.1f)
        src.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(DepthSource::Filled);
  Detect run;
  const auto& r = run(f, limits(), nullptr, &src);
  for (const Obstacle& o : r.obstacles) EXPECT_NE(o.kind, HazardKind::Body);
  for (int i = 0; i < r.scan.bins(); ++i) EXPECT_EQ(r.scan.body[i], VirtualScan::kNone) << i;
  // Behind the filled box the floor is not measured: those bins are unknown,
  // not clear.
  int unknown_centre = 0;
  for (int i : bins_within(r.scan, -6.f, 6.f)) unknown_centre += r.scan.unknown[i];
  EXPECT_GT(unknown_centre, 0);
}

TEST(ObstacleDetector, ZeroAndNaNDepthAreNoMeasurement) {
  Scene s;
  s.boxes.push_back({{-0.3f, 2.0f, 0.f}, {0.3f, 2.5f, 0.8f}});
  Frame f = render(s);
  // Wipe the left half of the image (NaN cloud = zero or NaN depth): unknown
  // there, never clear.
  for (int v = 0; v < f.cloud.rows; ++v)
    for (int u = 0; u < f.cloud.cols / 2 - 60; ++u)
      f.cloud.at<cv::Vec3f>(v, u) = cv::Vec3f(NAN, NAN, NAN);
  Detect run;
  const auto& r = run(f);
  for (int i : bins_within(r.scan, -40.f, -12.f)) {
    EXPECT_EQ(r.scan.unknown[i], 1) << i;
    EXPECT_EQ(r.scan.body[i], VirtualScan::kNone) << i;
    EXPECT_EQ(r.scan.dropoff[i], VirtualScan::kNone)
        << "missing depth beside the wearer is no drop-off" << i;
  }
  for (int i : bins_within(r.scan, -6.f, 6.f)) EXPECT_NEAR(r.scan.body[i], 2.0f, 0.06f);
}

TEST(ObstacleDetector, LostGroundPlaneMakesEveryBinUnknown) {
  Scene s;
  s.boxes.push_back({{-0.3f, 2.0f, 0.f}, {0.3f, 2.5f, 0.8f}});
  const Frame f = render(s);
  ObstacleDetector det({});
  ObstacleDetector::Workspace ws;
  ObstacleDetector::State st;
  ObstacleDetector::Result r;
  const EncodableLimits L = limits();
  ObstacleDetector::Input in{f.cloud, nullptr, nullptr, L, f.K, f.R};
  det(in, ws, st, r);
  EXPECT_EQ(r.status, Status::NoGround);
  ASSERT_EQ(r.scan.bins(), 32);
  for (int i = 0; i < r.scan.bins(); ++i) EXPECT_EQ(r.scan.unknown[i], 1) << i;
  EXPECT_TRUE(r.obstacles.empty());
  // A frame whose status is already not Ok (e.g. RANSAC said SteepGround)
  // likewise.
  Plane pl;
  in.plane = &pl;
  in.status = Status::SteepGround;
  det(in, ws, st, r);
  EXPECT_EQ(r.status, Status::SteepGround);
  for (int i = 0; i < r.scan.bins(); ++i) EXPECT_EQ(r.scan.unknown[i], 1) << i;
  // ...even without a cloud at all (the pipeline failed before making one: no throw, all unknown).
  const cv::Mat none;
  in.status = Status::StaleImu;
  ObstacleDetector::Input empty{none, nullptr, nullptr, L, f.K, f.R};
  empty.status = Status::StaleImu;
  ASSERT_NO_THROW(det(empty, ws, st, r));
  EXPECT_EQ(r.status, Status::StaleImu);
  ASSERT_EQ(r.scan.bins(), 32);
  for (int i = 0; i < r.scan.bins(); ++i) EXPECT_EQ(r.scan.unknown[i], 1) << i;
}

TEST(ObstacleDetector, StaleImuUnknownTiltMakesEveryBinUnknown) {
  Scene s;
  s.boxes.push_back({{-0.3f, 2.0f, 0.f}, {0.3f, 2.5f, 0.8f}});
  EncodableLimits L = limits();
  L.known = false;  // EncodableSpace without a tilt
  Detect run;
  const auto& r = run(render(s), L);
  EXPECT_EQ(r.status, Status::StaleImu);
  for (int i = 0; i < r.scan.bins(); ++i) EXPECT_EQ(r.scan.unknown[i], 1) << i;
  EXPECT_TRUE(r.obstacles.empty());
}

TEST(ObstacleDetector, NoDepthAtAllIsInsufficientAndUnknown) {
  Frame f = render({});
  f.cloud.setTo(cv::Scalar(NAN, NAN, NAN));
  Detect run;
  const auto& r = run(f);
  EXPECT_EQ(r.status, Status::InsufficientDepth);
  for (int i = 0; i < r.scan.bins(); ++i) {
    EXPECT_EQ(r.scan.unknown[i], 1) << i;
    EXPECT_EQ(r.scan.dropoff[i], VirtualScan::kNone) << i;
  }
  EXPECT_TRUE(r.obstacles.empty());
}

TEST(ObstacleDetector, WrongCloudTypeIsAnInputError) {
  Frame f = render({});
  cv::Mat bad(f.K.height, f.K.width, CV_32FC1, cv::Scalar(1));
  ObstacleDetector det({});
  ObstacleDetector::Workspace ws;
  ObstacleDetector::State st;
  ObstacleDetector::Result r;
  const EncodableLimits L = limits();
  Plane pl;
  EXPECT_THROW(det({bad, nullptr, &pl, L, f.K, f.R}, ws, st, r), InputError);
  cv::Mat small_src(10, 10, CV_8UC1);
  EXPECT_THROW(det({f.cloud, &small_src, &pl, L, f.K, f.R}, ws, st, r), InputError);
}

TEST(ObstacleDetector, ParamsAreValidatedWithFieldNames) {
  ObstacleDetector::Params p;
  p.bin_deg = 0.f;
  p.min_coverage = 2.f;
  try {
    ObstacleDetector det(p);
    FAIL() << "invalid params accepted";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("ObstacleDetector::Params::bin_deg = 0: must be in (0, 10]"),
              std::string::npos)
        << m;
    EXPECT_NE(m.find("min_coverage = 2"), std::string::npos) << m;
  }
}

TEST(ObstacleDetector, TracksKeepIdsAndMemoriseWhatGoesNearerThanTheMinimumRange) {
  ObstacleDetector::Params p;
  p.memory_frames = 10;
  Detect run(p);
  int id = 0;
  // A post (0.2 m wide, 1.8 m tall) 15 deg to the right, approached from 2.5 m
  // to 0.5 m.
  for (int i = 0; i <= 10; ++i) {
    const float d = 2.5f - 0.2f * static_cast<float>(i);
    const float x = d * std::tan(15.f * static_cast<float>(M_PI) / 180.f);
    Scene s;
    s.boxes.push_back({{x - 0.1f, d, 0.f}, {x + 0.1f, d + 0.2f, 1.8f}});
    const auto& r = run(render(s));
    ASSERT_EQ(r.obstacles.size(), 1u) << "frame " << i;
    if (i == 0) id = r.obstacles[0].id;
    EXPECT_EQ(r.obstacles[0].id, id) << "frame " << i;
    EXPECT_EQ(r.obstacles[0].age_frames, 0);
    EXPECT_NEAR(r.obstacles[0].distance_m, std::hypot(d, x) - 0.0f, 0.3f) << "frame " << i;
  }
  // It goes into the blind zone (nothing measured any more); the wearer turns 3
  // deg right a frame.
  for (int i = 1; i <= 10; ++i) {
    const auto& r = run(render({}), limits(), nullptr, nullptr, 3.f);
    ASSERT_EQ(r.obstacles.size(), 1u) << "memorised frame " << i;
    const Obstacle& o = r.obstacles[0];
    EXPECT_EQ(o.id, id);
    EXPECT_EQ(o.age_frames, i);
    EXPECT_LE(o.distance_m, 0.4f);
    EXPECT_NEAR(o.bearing_deg, 15.f - 3.f * static_cast<float>(i), 2.5f)
        << "bearing follows the IMU yaw";
    const int b = r.scan.bin_of(o.bearing_deg);
    if (b >= 0) {
      EXPECT_LE(r.scan.body[b], 0.4f) << "the memorised obstacle is in the scan";
    }
  }
  const auto& gone = run(render({}));
  EXPECT_TRUE(gone.obstacles.empty()) << "kept for memory_frames only";
}

// A carton 0.25 m tall approached from 2.6 m: nearer than d1 (1 - 0.25 / h) ~ 1.07 m straight ahead
// it is below the lower edge of the view. Once nothing of it is measured, its bins and those
// outwards to the edge of the view on its side must be unknown (it is somewhere nearer, unseen),
// never clear. With the memory off the same frames read clear (the control). (While it is still
// partly seen, its bins already below the view are not covered: docs/stages/obstacles.md.)
TEST(ObstacleDetector, LowBoxGoingBelowTheViewKeepsItsBinsUnknown) {
  for (const int memory : {45, 0}) {
    SCOPED_TRACE(memory);
    ObstacleDetector::Params p;
    p.blind_memory_frames = memory;
    p.memory_frames = 0;  // the minimum-range memory is not what is tested
    Detect run(p);
    const float x0 = 0.25f, x1 = 0.55f;  // ~6-12 deg right at 2.6 m
    int vanished = 0, clear = 0, unknown = 0, seen_frames = 0;
    for (int i = 0; i <= 22; ++i) {
      const float d = 2.6f - 0.1f * static_cast<float>(i);
      Scene s;
      s.boxes.push_back({{x0, d, 0.f}, {x1, d + 0.3f, 0.25f}});
      const auto& r = run(render(s));
      const int b0 = r.scan.bin_of(std::atan2(x0, d) * 180.f / static_cast<float>(M_PI));
      ASSERT_GE(b0, 0);
      bool seen = false;  // measured this frame (memorised obstacles have age_frames > 0)
      for (const Obstacle& o : r.obstacles) seen |= o.age_frames == 0;
      seen_frames += seen;
      if (seen) continue;
      ++vanished;
      for (int b = b0 + 1; b < r.scan.bins(); ++b) {  // its bins and outwards to the right edge
        unknown += r.scan.unknown[b] != 0;
        clear += r.scan.unknown[b] == 0;
      }
    }
    ASSERT_GE(seen_frames, 5) << "the box is seen while far";
    ASSERT_GT(vanished, 2) << "the box must go below the view in this walk";
    if (memory > 0) {
      EXPECT_EQ(clear, 0) << "a bin read clear after the box went below the view";
      EXPECT_GT(unknown, 0);
    } else {
      EXPECT_GT(clear, 0) << "without the memory its bins read clear (the control)";
    }
  }
}

// The same walk with the motion known (DepthOdometry's result: 0.1 m forward a frame): once the box
// has gone below the view, the bins its front face crosses report it where the walk carried it,
// judged, within the scan's tolerance of its true distance and never farther; without the motion
// they stay unknown (the test above). A frame without a known motion forgets the memory.
TEST(ObstacleDetector, LowBoxBelowTheViewIsReportedWhereTheKnownMotionMovedIt) {
  ObstacleDetector::Params p;
  p.memory_frames = 0;
  Detect run(p);
  DepthOdometry::Result step;
  step.known = true;
  step.status = Status::Ok;
  step.translation_m = Eigen::Vector3f(0.f, 0.1f, 0.f);
  const float x0 = 0.25f, x1 = 0.55f;
  int vanished = 0, candidates = 0, judged = 0, within = 0, farther = 0, unknown_after_loss = 0;
  for (int i = 0; i <= 22; ++i) {
    const float d = 2.6f - 0.1f * static_cast<float>(i);
    Scene s;
    s.boxes.push_back({{x0, d, 0.f}, {x1, d + 0.3f, 0.25f}});
    run.motion = i > 0 ? &step : nullptr;
    const auto& r = run(render(s));
    bool seen = false;
    for (const Obstacle& o : r.obstacles) seen |= o.age_frames == 0;
    if (seen) continue;
    ++vanished;
    // Bins whose centre ray meets the box's front face (y = d, x in [x0, x1]).
    for (int b = 0; b < r.scan.bins(); ++b) {
      const float x = d * std::tan(r.scan.centre_deg(b) * static_cast<float>(M_PI) / 180.f);
      if (x < x0 + 0.02f || x > x1 - 0.02f) continue;
      const float truth = std::hypot(x, d);
      const float tol = std::max(0.15f, 0.1f * truth);
      ++candidates;
      if (r.scan.unknown[b]) continue;
      ++judged;
      within += std::fabs(r.scan.body[b] - truth) <= tol;
      farther += r.scan.body[b] > truth + tol;
    }
  }
  ASSERT_GT(vanished, 2) << "the box must go below the view in this walk";
  std::printf("box below the view: %d frames, %d of %d bins judged, %d within\n", vanished, judged,
              candidates, within);
  EXPECT_GE(judged, candidates * 3 / 4) << "its bins are judged from the memory";
  EXPECT_EQ(within, judged);
  EXPECT_EQ(farther, 0);
  // The motion lost: the memory is forgotten and the blind memory's unknown holds again.
  run.motion = nullptr;
  Scene s;
  s.boxes.push_back({{x0, 0.55f, 0.f}, {x1, 0.85f, 0.25f}});
  const auto& r = run(render(s));
  for (int b = 0; b < r.scan.bins(); ++b) {
    const float x = 0.55f * std::tan(r.scan.centre_deg(b) * static_cast<float>(M_PI) / 180.f);
    if (x >= x0 + 0.02f && x <= x1 - 0.02f) unknown_after_loss += r.scan.unknown[b] != 0;
  }
  EXPECT_GT(unknown_after_loss, 0);
  EXPECT_TRUE(run.st.remembered.empty());
}

// A body cut by the lower edge of the view (issue 10 section 4): at 1.5 m and 25 deg pitch the
// view's lower edge meets the ground at d1 = 1.28 m and passes 1.5 (1 - r / 1.28) m above it at
// range r. A box 0.7 m tall whose front is 1.0 m ahead is seen from 0.33 m up: its face rises
// vertically 0.37 m from its lowest point seen, so nothing of it is nearer below the view unless it
// leans; the bin is reported at the face less the lean margin (0.03 x (0.35 - 0.15) / 0.2 m). A
// chair facing the wearer, its seat (0.42-0.46 m) 0.45-0.85 m ahead and its back rising behind
// it, is seen only from the back (the seat is below the view): walked into from 1.6 m, the seat
// is seen first, cut by the view, as a horizontal surface; once it has sunk the back is a vertical
// cut face no farther than the seat was, and must not be reported (the seat reaches 0.4 m nearer).
TEST(ObstacleDetector, CutBodyWithAVerticalFaceIsReportedAndAChairSeatIsNot) {
  const std::vector<int> ahead_bins = [] {
    ObstacleDetector::Params p;
    Detect run(p);
    return bins_within(run(render(Scene{})).scan, -8.f, 8.f);
  }();
  ASSERT_GE(ahead_bins.size(), 6u);
  for (const float face : {0.2f, 0.f}) {
    SCOPED_TRACE(face);
    ObstacleDetector::Params p;
    p.cut_face_min_m = face;
    Detect run(p);
    Scene s;
    s.boxes.push_back({{-0.3f, 1.0f, 0.f}, {0.3f, 1.3f, 0.7f}});
    const auto& r = run(render(s));
    for (int b : ahead_bins) {
      if (face > 0.f) {
        EXPECT_EQ(r.scan.unknown[b], 0) << "bin " << b;
        EXPECT_NEAR(r.scan.body[b], 0.98f, 0.04f) << "bin " << b;  // its face at 1.0-1.02 m
        EXPECT_LE(r.scan.body[b], 1.02f) << "bin " << b;           // never farther
      } else {
        EXPECT_EQ(r.scan.unknown[b], 1) << "bin " << b << ": off, every cut body is unknown";
      }
    }
  }
  // The chair, walked into in 0.05 m steps (as at 1.5 m/s, 30 fps) from 1.6 m to 0.2 m; the
  // control without the guard (cut_recede_frames 0) reports the back.
  for (const int guard : {45, 0}) {
    SCOPED_TRACE(guard);
    ObstacleDetector::Params p;
    p.memory_frames = 0;
    p.blind_memory_frames = 0;  // the track memory is not what is tested
    p.cut_recede_frames = guard;
    Detect run(p);
    int reported_farther = 0, back_only_frames = 0;
    for (int i = 0; i <= 28; ++i) {
      const float y = 1.6f - 0.05f * static_cast<float>(i);  // the seat's front
      Scene s;
      s.boxes.push_back({{-0.3f, y, 0.42f}, {0.3f, y + 0.4f, 0.46f}});         // seat
      s.boxes.push_back({{-0.3f, y + 0.4f, 0.42f}, {0.3f, y + 0.43f, 1.0f}});  // back
      const auto& r = run(render(s));
      // The seat's far end lies below the view nearer than 1.28 (1 - 0.46 / 1.5) = 0.887 m.
      back_only_frames += y + 0.4f < 0.88f;
      for (int b : ahead_bins)
        reported_farther += r.scan.unknown[b] == 0 && r.scan.body[b] > y + 0.15f;
    }
    ASSERT_GE(back_only_frames, 4) << "the seat must sink below the view in this walk";
    if (guard > 0)
      EXPECT_EQ(reported_farther, 0) << "a bin was reported beyond the chair's seat";
    else
      EXPECT_GT(reported_farther, 0) << "without the guard the back is reported (the control)";
  }
}

// A low box beside the path leaves the view through its side (walking straight on, its bearing
// grows past the scan's edge): it is beside the wearer, in no bin, so the memory of bodies below
// the view holds its bins unknown only for the frames the walk takes to carry it out of the scan's
// bearings (d sin(E - inner) / sin E at walk_frames_per_m), not blind_memory_frames (hazard_stairs:
// a waste bin that left through the right edge held the two outer bins unknown for 45 frames while
// the stage's edge behind them was in view). The same box ahead keeps its bins unknown throughout.
TEST(ObstacleDetector, BoxLeavingThroughTheSideOfTheViewIsNotHeldBelowIt) {
  for (const float x0 : {0.60f, -0.15f}) {
    SCOPED_TRACE(x0);
    ObstacleDetector::Params p;
    p.memory_frames = 0;       // the minimum-range memory is not what is tested
    p.walk_frames_per_m = 10;  // the walk below: 0.1 m a frame
    Detect run(p);
    const float x1 = x0 + 0.3f;
    int vanished = 0, held = 0, first_vanished = -1;
    for (int i = 0; i <= 30; ++i) {
      const float d = 2.0f - 0.1f * static_cast<float>(i);
      Scene s;
      s.boxes.push_back({{x0, d, 0.f}, {x1, d + 0.3f, 0.6f}});
      const auto& r = run(render(s));
      bool seen = false;
      for (const Obstacle& o : r.obstacles) seen |= o.age_frames == 0;
      if (seen || i < 3) continue;
      if (first_vanished < 0) first_vanished = i;
      ++vanished;
      held += r.scan.unknown[static_cast<std::size_t>(r.scan.bins() - (x0 > 0.f ? 1 : 16))] != 0;
    }
    ASSERT_GT(vanished, 5) << "the box must vanish in this walk";
    if (x0 > 0.f) {
      // At ~1.0 m it is last seen at 29-31 deg: its inner edge leaves the 32.6 deg scan edge
      // within ~0.1 m of walk, 1-2 frames; the outermost bin is judged again after that.
      EXPECT_LE(held, 3) << "bins held unknown for a box that left through the side";
      EXPECT_GE(held, 1) << "...but not released at once (it may still be in the edge bin)";
    } else {
      EXPECT_EQ(held, vanished) << "a box ahead below the view keeps its bins unknown";
    }
  }
}

// A step down approached until its edge is below the view (nearer than d1 = 1.28 m): the bins see
// only the lower floor. They are judged (a drop-off at most d1 away), not unknown, and the edge
// comes nearer at the assumed pace from where it was last seen (walk_frames_per_m: here the walk's
// own 0.1 m a frame), never farther than d1; the truth is within max(0.15 m, 10 %) of what is said.
TEST(ObstacleDetector, DropoffEdgeBelowTheViewIsJudgedAndComesNearer) {
  for (const int memory : {20, 0}) {
    SCOPED_TRACE(memory);
    ObstacleDetector::Params p;
    p.walk_frames_per_m = 10;
    p.memory_frames = memory;
    Detect run(p);
    int below = 0, off = 0;
    for (int i = 0; i <= 12; ++i) {
      const float edge = 1.9f - 0.1f * static_cast<float>(i);
      Scene s;
      s.drop_y = edge;
      s.drop_z = -0.3f;
      const auto& r = run(render(s));
      if (edge > 1.15f) continue;  // seen (or at the lower edge of the view)
      ++below;
      for (int b : bins_within(r.scan, -8.f, 8.f)) {
        SCOPED_TRACE("edge " + std::to_string(edge) + " bin " + std::to_string(b));
        const auto ub = static_cast<std::size_t>(b);
        const float truth =
            edge / std::cos(r.scan.centre_deg(b) * static_cast<float>(M_PI) / 180.f);
        EXPECT_EQ(r.scan.unknown[ub], 0);
        EXPECT_LE(r.scan.dropoff[ub], limits().d1_m + 1e-3f);
        const bool within = std::fabs(r.scan.dropoff[ub] - truth) <= std::max(0.15f, 0.1f * truth);
        if (memory > 0) {
          EXPECT_TRUE(within) << r.scan.dropoff[ub] << " for " << truth;
        }
        off += !within;
      }
    }
    EXPECT_EQ(below, 5);
    if (memory == 0) {
      EXPECT_GT(off, 10) << "control: without the memory the edge stays at d1";
    }
  }
}

// The same step down, walked at 0.1 m a frame (3 m/s at 30 fps: faster than the 1 m/s pace
// assumed, walk_frames_per_m 30). With the known motion (Input::motion, the depth odometry's step)
// the edge below the view comes nearer by the steps walked towards each bin's bearing, within
// max(0.15 m, 10 %) of the truth in every bin and frame; at the pace alone (the control) it lags
// behind the walker and is reported farther than it is (the dangerous error) in most of them.
TEST(ObstacleDetector, DropoffEdgeBelowTheViewComesNearerByTheKnownMotion) {
  for (const bool known : {true, false}) {
    SCOPED_TRACE(known ? "known motion" : "the pace alone");
    ObstacleDetector::Params p;
    p.walk_frames_per_m = 30;
    Detect run(p);
    DepthOdometry::Result step;
    step.status = Status::Ok;
    step.known = true;
    step.translation_m = Eigen::Vector3f(0.f, 0.1f, 0.f);
    int below = 0, within = 0, farther = 0;
    for (int i = 0; i <= 12; ++i) {
      const float edge = 1.9f - 0.1f * static_cast<float>(i);
      Scene s;
      s.drop_y = edge;
      s.drop_z = -0.3f;
      run.motion = known && i > 0 ? &step : nullptr;
      const auto& r = run(render(s));
      if (edge > 1.15f) continue;
      ++below;
      for (int b : bins_within(r.scan, -8.f, 8.f)) {
        const auto ub = static_cast<std::size_t>(b);
        const float truth =
            edge / std::cos(r.scan.centre_deg(b) * static_cast<float>(M_PI) / 180.f);
        EXPECT_EQ(r.scan.unknown[ub], 0);
        const float tol = std::max(0.15f, 0.1f * truth);
        within += std::fabs(r.scan.dropoff[ub] - truth) <= tol;
        farther += r.scan.dropoff[ub] > truth + tol;
        if (known) {
          EXPECT_NEAR(r.scan.dropoff[ub], truth, tol) << "edge " << edge << " bin " << b;
        }
      }
    }
    EXPECT_EQ(below, 5);
    if (!known) {
      EXPECT_GT(farther, within) << "control: at the pace the edge lags behind the walker";
    }
  }
}

// Fused depth (dual mode): stereo fills the sensor's holes. Where the sensor returned nothing at
// all around a stereo point nearer than its range, a surface there would have returned sensor
// depth: the point is contradicted and not counted (hazard_stairs dual: the matcher put the far
// steps of the stairwell 1-2 m too near, "bodies" 0.5-0.8 m above the floor, false near 0.14).
// The same stereo surface with sensor depth around it (a hole the stereo fills) is an obstacle,
// and without the sensor's range given nothing is judged against it (the control).
TEST(ObstacleDetector, FusedStereoWhereTheSensorSawNothingInRangeIsNoObstacle) {
  Scene s;
  s.boxes.push_back({{-0.4f, 2.5f, 0.f}, {0.4f, 2.8f, 0.8f}});  // 2.5-3.4 m camera depth
  const Frame f = render(s);
  // Sensor depth everywhere but (a) the box's rows and above (the sensor saw nothing there, like
  // the stairwell) or (b) the box alone, with sensor depth around it (a hole fill).
  auto source_map = [&](bool whole_rows) {
    cv::Mat src(f.K.height, f.K.width, CV_8UC1, cv::Scalar(1));
    for (int v = 0; v < f.K.height; ++v) {
      for (int u = 0; u < f.K.width; ++u) {
        const cv::Vec3f p = f.cloud.at<cv::Vec3f>(v, u);
        const bool on_box = std::isfinite(p[0]) && p[2] > 0.05f && std::fabs(p[0]) <= 0.45f;
        if (on_box) src.at<std::uint8_t>(v, u) = 2;
      }
    }
    if (whole_rows) {
      int v_box = 0;  // lowest row of the box
      for (int v = 0; v < f.K.height; ++v)
        for (int u = 0; u < f.K.width; ++u) v_box = src.at<std::uint8_t>(v, u) == 2 ? v : v_box;
      src.rowRange(0, v_box + 1).setTo(2);
    }
    return src;
  };
  constexpr float kFB = 525.f * 0.07f;
  auto body_ahead = [&](const cv::Mat& src, float sensor_max) {
    Detect run;
    run.sensor_max_m = sensor_max;
    const auto& r = run(f, limits(), nullptr, &src, 0.f, HazardSource::Fused, kFB);
    int n = 0;
    for (int b : bins_within(r.scan, -6.f, 6.f))
      n += r.scan.body[static_cast<std::size_t>(b)] < 3.f;
    return n;
  };
  const cv::Mat unseen = source_map(true), hole = source_map(false);
  EXPECT_EQ(body_ahead(unseen, 4.f), 0) << "stereo within the sensor's range where it saw nothing";
  EXPECT_GE(body_ahead(hole, 4.f), 5) << "stereo filling a hole of the sensor's on the box";
  EXPECT_GE(body_ahead(unseen, 0.f), 5) << "control: no sensor range, nothing to check against";
  // Beyond the sensor's range its silence says nothing: the box is unvouched, 1/4 of its support,
  // and with hundreds of points a cell it stays an obstacle.
  EXPECT_GE(body_ahead(unseen, 2.5f), 5) << "a stereo surface beyond the sensor's range";
}

TEST(ObstacleDetector, ObjectVanishingFarAwayIsNotMemorised) {
  Detect run;
  Scene s;
  s.boxes.push_back({{-0.3f, 3.0f, 0.f}, {0.3f, 3.3f, 1.0f}});
  ASSERT_EQ(run(render(s)).obstacles.size(), 1u);
  EXPECT_TRUE(run(render({})).obstacles.empty())
      << "a person walking away at 3 m is gone, not kept";
}

// The bounds added for issue 14 (the others are in ParamsValidation above), at their boundaries.
TEST(ObstacleDetector, EveryParameterHasBothBounds) {
  using P = ObstacleDetector::Params;
  using test::above;
  using test::expect_range;
  P b;
  expect_range(b, &P::depth_noise_a_m, "depth_noise_a_m", 0.f, -1e-4f, 1.f, above(1.f),
               "in [0, 1]");
  expect_range(b, &P::depth_noise_b_per_m, "depth_noise_b_per_m", 0.f, -1e-4f, 1.f, above(1.f),
               "in [0, 1]");
  expect_range(b, &P::min_expected, "min_expected", 1, 0, 10000, 10001, "in [1, 10000]");
  expect_range(b, &P::track_gate_m, "track_gate_m", 1e-3f, 0.f, 5.f, above(5.f), "in (0, 5]");
  expect_range(b, &P::memory_seen_far_m, "memory_seen_far_m", 0.f, -1e-3f, 40.f, above(40.f),
               "in [0, 40]");
  expect_range(b, &P::memory_margin_m, "memory_margin_m", 0.f, -1e-3f, 5.f, above(5.f),
               "in [0, 5]");
  expect_range(b, &P::barrier_max_bottom_m, "barrier_max_bottom_m", 0.f, -1e-3f, 3.f, above(3.f),
               "in [0, 3]");
  expect_range(b, &P::memory_frames, "memory_frames", 0, -1, 300, 301, "in [0, 300]");
  expect_range(b, &P::sample_step, "sample_step", 1, 0, 4, 5, "in [1, 4]");
  expect_range(b, &P::blind_memory_frames, "blind_memory_frames", 0, -1, 300, 301, "in [0, 300]");
  expect_range(b, &P::blind_memory_min_seen, "blind_memory_min_seen", 1, 0, 100, 101,
               "in [1, 100]");
  expect_range(b, &P::edge_min_points, "edge_min_points", 0, -1, 6, 7, "in [0, min_points]");
  expect_range(b, &P::edge_spill_samples, "edge_spill_samples", 0.f, -1e-3f, 4.f, above(4.f),
               "in [0, 4]");
  expect_range(b, &P::edge_doubt_samples, "edge_doubt_samples", 0.f, -1e-3f, 16.f, above(16.f),
               "in [0, 16]");
  expect_range(b, &P::walk_frames_per_m, "walk_frames_per_m", 1.f, 0.5f, 300.f, above(300.f),
               "in [1, 300]");
  expect_range(b, &P::fused_sensor_block_px, "fused_sensor_block_px", 4, 3, 64, 65, "in [4, 64]");
  expect_range(b, &P::fused_min_sensor_fraction, "fused_min_sensor_fraction", 0.f, -1e-3f, 0.5f,
               1.f, "in [0, 1)");
  expect_range(b, &P::fused_weak_support_factor, "fused_weak_support_factor", 1.f, 0.5f, 100.f,
               above(100.f), "in [1, 100]");
  expect_range(b, &P::plane_max_rms_m, "plane_max_rms_m", 1e-4f, 0.f, 0.2f, above(0.2f),
               "in (0, 0.2]");
  expect_range(b, &P::cut_face_min_m, "cut_face_min_m", 0.f, -1e-3f, 1.f, above(1.f), "in [0, 1]");
  expect_range(b, &P::cut_face_lean_m, "cut_face_lean_m", 0.f, -1e-3f, 0.2f, above(0.2f),
               "in [0, 0.2]");
  expect_range(b, &P::cut_face_max_margin_m, "cut_face_max_margin_m", 0.f, -1e-3f, 1.f, above(1.f),
               "in [0, 1]");
  expect_range(b, &P::cut_recede_frames, "cut_recede_frames", 0, -1, 300, 301, "in [0, 300]");
  expect_range(b, &P::recede_clearance_m, "recede_clearance_m", 0.f, -1e-3f, 1.f, above(1.f),
               "in [0, 1]");
  expect_range(b, &P::head_unseen_max_fraction, "head_unseen_max_fraction", 1e-4f, 0.f, 1.f,
               above(1.f), "in (0, 1]");
  expect_range(b, &P::moved_memory_frames, "moved_memory_frames", 0, -1, 300, 301, "in [0, 300]");
  expect_range(b, &P::moved_drift_m, "moved_drift_m", 0.f, -1e-4f, 0.1f, above(0.1f),
               "in [0, 0.1]");
}

// --- Planar surfaces (PlaneSegmenter) folded into the objects and the scan (issue 13 section 1).

// Runs PlaneSegmenter on the frame, then the detector with the planes and, as the control, a second
// detector without them on the same frame.
struct PlaneDetect {
  PlaneSegmenter seg{PlaneSegmenter::Params{}};
  PlaneSegmenter::Workspace seg_ws;
  PlaneSegmenter::Result planes;
  Detect with, without;
  static ObstacleDetector::Params on() {
    ObstacleDetector::Params p;
    p.use_planes = true;
    return p;
  }
  PlaneDetect() : with(on()) {}
  const ObstacleDetector::Result& operator()(const Frame& f, const Plane* pl = nullptr,
                                             const Plane* seg_plane = nullptr) {
    static const Plane z0{};
    seg({f.cloud, nullptr, seg_plane ? seg_plane : &z0, kH}, seg_ws, planes);
    const EncodableLimits L = limits();
    ObstacleDetector::Input in{f.cloud, nullptr, pl, L, f.K, f.R};
    in.camera_height_m = kH;
    in.planes = &planes;
    in.planes_step = seg.params().sample_step;
    with.det(in, with.ws, with.st, with.res);
    in.planes = nullptr;
    without.det(in, without.ws, without.st, without.res);
    // Planes only lower distances and never make a bin known.
    for (int i = 0; i < with.res.scan.bins(); ++i) {
      EXPECT_GE(with.res.scan.unknown[i], without.res.scan.unknown[i]) << "bin " << i;
      EXPECT_LE(with.res.scan.body[i], without.res.scan.body[i]) << "bin " << i;
      EXPECT_LE(with.res.scan.dropoff[i], without.res.scan.dropoff[i]) << "bin " << i;
    }
    return with.res;
  }
  const ObstacleDetector::Result& run(const Frame& f) {
    static const Plane z0{};
    return (*this)(f, &z0);
  }
  int planes_of(PlaneRole role) const {
    int n = 0;
    for (const PlanarSurface& s : planes.planes) n += s.role == role;
    return n;
  }
};

const Noise kSensorNoise{0.002f, 0.0014f, 0.f, 0.f, 0.f, 3};

float deg_to_rad(float d) { return d * static_cast<float>(M_PI) / 180.f; }

TEST(ObstacleDetectorPlanes, WallAheadIsOneBodyObstacleWithTheWallsExtent) {
  // A wall 3 m ahead, 3 m wide (bearings +-26.6 deg, inside the +-31.3 deg HFOV), 2.5 m tall: the
  // view sees it from the floor up to 1.48 m (upper ray 0.4 deg below the horizon).
  Scene s;
  s.boxes.push_back({{-1.5f, 3.0f, 0.f}, {1.5f, 3.1f, 2.5f}});
  PlaneDetect run;
  const auto& r = run.run(render(s, kSensorNoise));
  ASSERT_EQ(r.status, Status::Ok);
  ASSERT_GE(run.planes_of(PlaneRole::Front) + run.planes_of(PlaneRole::Wall), 1);
  EXPECT_GE(r.plane_objects, 1);
  // One object: the wall's surface and the histogram's cells of it are the same thing.
  ASSERT_EQ(r.obstacles.size(), 1u);
  const Obstacle& o = r.obstacles[0];
  EXPECT_EQ(o.kind, HazardKind::Body);
  // The object's nearest point: the histogram's nearest single point of its cells (depth sigma
  // 0.015 m at 3 m, the nearest of thousands lies ~3.5 sigma in front), the surface's samples on
  // their fitted plane.
  EXPECT_NEAR(o.distance_m, 3.0f, 0.07f);
  const float edge_deg = std::atan2(1.5f, 3.0f) * 180.f / static_cast<float>(M_PI);  // 26.57
  // Bearings: the histogram object's span is whole 2 deg bins, the surface's its samples' bearings
  // (every 4th pixel: 0.44 deg); the union is within one bin of the wall's edges.
  EXPECT_NEAR(o.from_deg, -edge_deg, 2.f);
  EXPECT_NEAR(o.to_deg, edge_deg, 2.f);
  EXPECT_NEAR(o.width_m, 3.0f, 0.25f);
  EXPECT_LE(o.bottom_m, 0.16f);  // it stands on the floor (the histogram's band starts at 0.15)
  EXPECT_NEAR(o.top_m, 1.48f, 0.08f);  // the top seen
  // Each bin inside the wall: its nearest point, 3 / cos of the bin's edge nearer the axis.
  for (int i : bins_within(r.scan, -24.f, 24.f)) {
    const float lo = r.scan.from_deg + i * r.scan.bin_deg;
    const float near_deg = std::min(std::fabs(lo), std::fabs(lo + r.scan.bin_deg));
    const float truth =
        lo < 0.f && lo + r.scan.bin_deg > 0.f ? 3.f : 3.f / std::cos(deg_to_rad(near_deg));
    EXPECT_EQ(r.scan.unknown[i], 0) << i;
    EXPECT_NEAR(r.scan.body[i], truth, 0.06f) << "bin " << i;
  }
  // Tracked: the same id on the next frame.
  const int id = o.id;
  const auto& r2 = run.run(render(s, kSensorNoise));
  ASSERT_EQ(r2.obstacles.size(), 1u);
  EXPECT_EQ(r2.obstacles[0].id, id);
}

TEST(ObstacleDetectorPlanes, AWallCutByADoorwayIsOneObjectAndTheOpeningStaysClear) {
  // A wall 3 m ahead with a 1 m doorway in the middle (bearings +-9.5 deg), a far wall at 4.8 m
  // seen through it. The histogram sees the two wall pieces as two objects; the segmenter merges
  // coplanar regions across the image, so with the planes the wall is one object (its extent
  // spanning the doorway) and the far wall another. The scan still has the opening.
  Scene s;
  s.boxes.push_back({{-2.f, 3.0f, 0.f}, {-0.5f, 3.1f, 2.5f}});
  s.boxes.push_back({{0.5f, 3.0f, 0.f}, {2.f, 3.1f, 2.5f}});
  s.boxes.push_back({{-3.f, 4.8f, 0.f}, {3.f, 4.9f, 2.5f}});
  PlaneDetect run;
  const auto& r = run.run(render(s, kSensorNoise));
  auto at_wall = [](const std::vector<Obstacle>& obs) {
    std::vector<Obstacle> out;
    for (const Obstacle& o : obs)
      if (o.kind == HazardKind::Body && std::fabs(o.distance_m - 3.f) < 0.15f) out.push_back(o);
    return out;
  };
  ASSERT_EQ(at_wall(run.without.res.obstacles).size(), 2u) << "control: two pieces without planes";
  const std::vector<Obstacle> wall = at_wall(r.obstacles);
  ASSERT_EQ(wall.size(), 1u);
  EXPECT_LT(wall[0].from_deg, -25.f);  // the view's edge (-31.3 deg) cuts the wall (-33.7 deg)
  EXPECT_GT(wall[0].to_deg, 25.f);
  for (int i : bins_within(r.scan, -7.f, 7.f)) {
    EXPECT_NEAR(r.scan.body[i], 4.8f, 0.1f) << "bin " << i << ": the doorway shows the far wall";
    EXPECT_EQ(r.scan.unknown[i], 0) << i;
  }
}

TEST(ObstacleDetectorPlanes, TableTopAtTableHeightIsABodyAndAFreeCounterInTheHeadBandIsHead) {
  {
    // A table top at 0.75 m (no legs: the surface alone), 2 m ahead: below the head band
    // (h - 0.5 = 1.0 m), so a body by the contract, at its front edge.
    Scene s;
    s.boxes.push_back({{-0.5f, 2.0f, 0.72f}, {0.5f, 2.8f, 0.75f}});
    PlaneDetect run;
    const auto& r = run.run(render(s, kSensorNoise));
    ASSERT_EQ(run.planes_of(PlaneRole::TableTop), 1);
    EXPECT_GE(r.plane_objects, 1);
    ASSERT_EQ(r.obstacles.size(), 1u) << "the table top once, not once per stage";
    EXPECT_EQ(r.obstacles[0].kind, HazardKind::Body);
    EXPECT_NEAR(r.obstacles[0].distance_m, 2.0f, 0.06f);
    EXPECT_NEAR(r.obstacles[0].top_m, 0.75f, 0.04f);
    for (int i = 0; i < r.scan.bins(); ++i) EXPECT_EQ(r.scan.head[i], VirtualScan::kNone) << i;
    for (int i : bins_within(r.scan, -10.f, 10.f)) EXPECT_NEAR(r.scan.body[i], 2.0f, 0.08f) << i;
  }
  {
    // A counter top at 1.15 m, 0.6 m deep, nothing below it: the cane passes under it (underside
    // free down to 0.5 m, >= 0.15 m deep): head.
    Scene s;
    s.boxes.push_back({{-0.4f, 2.0f, 1.12f}, {0.4f, 2.6f, 1.15f}});
    PlaneDetect run;
    const auto& r = run.run(render(s, kSensorNoise));
    ASSERT_FALSE(r.obstacles.empty());
    EXPECT_EQ(r.obstacles.size(), 1u);
    EXPECT_EQ(r.obstacles[0].kind, HazardKind::Head);
    for (int i : bins_within(r.scan, -8.f, 8.f)) EXPECT_NEAR(r.scan.head[i], 2.0f, 0.1f) << i;
  }
  {
    // The same top on a cabinet (a counter): something stands below it, no overhang.
    Scene s;
    s.boxes.push_back({{-0.4f, 2.0f, 0.f}, {0.4f, 2.6f, 1.15f}});
    PlaneDetect run;
    const auto& r = run.run(render(s, kSensorNoise));
    for (int i = 0; i < r.scan.bins(); ++i) EXPECT_EQ(r.scan.head[i], VirtualScan::kNone) << i;
    for (const Obstacle& o : r.obstacles) EXPECT_EQ(o.kind, HazardKind::Body);
  }
}

TEST(ObstacleDetectorPlanes, StepDownIsADropoffAtTheEdgeAndAStepUpIsABody) {
  {
    // A step down of 0.17 m (a stair riser) 2 m ahead: the lower floor is a StepDown surface and
    // the drop-off is at the edge (+-0.1 m), not where the lower floor is first seen.
    Scene s;
    s.drop_y = 2.0f;
    s.drop_z = -0.17f;
    PlaneDetect run;
    const auto& r = run.run(render(s, kSensorNoise));
    ASSERT_GE(run.planes_of(PlaneRole::StepDown), 1);
    const auto centre = bins_within(r.scan, -20.f, 20.f);
    ASSERT_GE(centre.size(), 16u);
    for (int i : centre) {
      const float edge = 2.0f / std::cos(deg_to_rad(r.scan.centre_deg(i)));
      EXPECT_EQ(r.scan.unknown[i], 0) << i;
      EXPECT_NEAR(r.scan.dropoff[i], edge, 0.1f) << "bin " << i;
      EXPECT_EQ(r.scan.body[i], VirtualScan::kNone) << i;
    }
    int drops = 0;
    for (const Obstacle& o : r.obstacles) {
      EXPECT_EQ(o.kind, HazardKind::Dropoff);
      drops += o.kind == HazardKind::Dropoff;
      EXPECT_NEAR(o.distance_m, 2.0f, 0.1f);
      EXPECT_NEAR(o.bottom_m, -0.17f, 0.05f);
    }
    EXPECT_EQ(drops, 1);
  }
  {
    // A step up of 0.17 m 2 m ahead (a platform): a body at its front edge, no drop-off.
    Scene s;
    s.boxes.push_back({{-4.f, 2.0f, 0.f}, {4.f, 8.f, 0.17f}});
    PlaneDetect run;
    const auto& r = run.run(render(s, kSensorNoise));
    ASSERT_EQ(run.planes_of(PlaneRole::StepUp), 1);
    EXPECT_EQ(run.planes_of(PlaneRole::StepDown), 0);
    for (int i : bins_within(r.scan, -20.f, 20.f)) {
      const float edge = 2.0f / std::cos(deg_to_rad(r.scan.centre_deg(i)));
      EXPECT_NEAR(r.scan.body[i], edge, 0.1f) << "bin " << i;
      EXPECT_EQ(r.scan.dropoff[i], VirtualScan::kNone) << i;
    }
    ASSERT_FALSE(r.obstacles.empty());
    for (const Obstacle& o : r.obstacles) EXPECT_EQ(o.kind, HazardKind::Body);
    EXPECT_NEAR(r.obstacles[0].distance_m, 2.0f, 0.1f);
  }
}

TEST(ObstacleDetectorPlanes, PosterOnAWallIsNoOverhang) {
  Scene s;
  s.boxes.push_back({{1.5f, 1.0f, 0.f}, {1.6f, 6.f, 2.5f}});     // a wall on the right
  s.boxes.push_back({{1.45f, 2.5f, 1.1f}, {1.5f, 3.2f, 1.6f}});  // a poster on it, 5 cm proud
  s.boxes.push_back({{-3.f, 3.5f, 0.f}, {3.f, 3.6f, 2.5f}});     // and a wall ahead
  PlaneDetect run;
  const auto& r = run.run(render(s, kSensorNoise));
  EXPECT_GE(r.plane_objects, 1);
  for (int i = 0; i < r.scan.bins(); ++i) EXPECT_EQ(r.scan.head[i], VirtualScan::kNone) << i;
  for (const Obstacle& o : r.obstacles) EXPECT_NE(o.kind, HazardKind::Head);
}

TEST(ObstacleDetectorPlanes, NoDepthOrALostGroundPlaneIsNeverFree) {
  Scene s;
  s.boxes.push_back({{-1.5f, 3.0f, 0.f}, {1.5f, 3.1f, 2.5f}});
  Frame f = render(s, kSensorNoise);
  {
    // The left half of the image without depth (NaN points and zero depth): its bins stay unknown
    // with the wall's surface on the right (PlaneDetect checks every bin against the control).
    Frame half = f;
    half.cloud = f.cloud.clone();
    half.cloud(cv::Rect(0, 0, 320, 480)).setTo(cv::Scalar::all(std::nan("")));
    PlaneDetect run;
    const auto& r = run.run(half);
    ASSERT_EQ(r.status, Status::Ok);
    for (int i : bins_within(r.scan, -31.f, -3.f)) EXPECT_EQ(r.scan.unknown[i], 1) << i;
  }
  {
    // No depth at all: the segmenter finds nothing, every bin is unknown.
    Frame none = f;
    none.cloud = cv::Mat(f.cloud.size(), CV_32FC3, cv::Scalar::all(std::nan("")));
    PlaneDetect run;
    const auto& r = run.run(none);
    EXPECT_EQ(run.planes.status, Status::InsufficientDepth);
    EXPECT_EQ(r.status, Status::InsufficientDepth);
    for (int i = 0; i < r.scan.bins(); ++i) EXPECT_EQ(r.scan.unknown[i], 1) << i;
    EXPECT_TRUE(r.obstacles.empty());
  }
  {
    // The ground plane lost (planes segmented against z = 0 all the same): all unknown, nothing.
    PlaneDetect run;
    const auto& r = run(f, nullptr);
    ASSERT_FALSE(run.planes.planes.empty());
    EXPECT_EQ(r.status, Status::NoGround);
    for (int i = 0; i < r.scan.bins(); ++i) EXPECT_EQ(r.scan.unknown[i], 1) << i;
    EXPECT_TRUE(r.obstacles.empty());
  }
}

TEST(ObstacleDetectorPlanes, APlaneLabelGridOfTheWrongSizeIsAnInputError) {
  Scene s;
  s.boxes.push_back({{-1.5f, 3.0f, 0.f}, {1.5f, 3.1f, 2.5f}});
  const Frame f = render(s);
  PlaneDetect run;
  run.run(f);
  const Plane z0{};
  const EncodableLimits L = limits();
  ObstacleDetector::Input in{f.cloud, nullptr, &z0, L, f.K, f.R};
  in.planes = &run.planes;
  in.planes_step = 8;  // the grid is of step 4
  try {
    run.with.det(in, run.with.ws, run.with.st, run.with.res);
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("plane label grid"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace trav
