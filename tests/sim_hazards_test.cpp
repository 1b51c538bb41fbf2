// Tests of the simulator's ground-truth virtual scan (sim/sim_truth.hpp,
// docs/simulator.md "Ground-truth scan") on hand-built scenes with answers
// worked out by hand, and of the hazard scenes' truth over their sequences.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "sim/sim_builder.hpp"
#include "sim/sim_scene.hpp"
#include "sim/sim_truth.hpp"
#include "traversable/errors.hpp"
#include "traversable/evaluation.hpp"
#include "traversable/hazards.hpp"
#include "traversable/simulator.hpp"
// Last: it defines malloc and friends for the whole test executable.
#include "malloc_counter.hpp"

namespace trav {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr float kNone = VirtualScan::kNone;

CameraIntrinsics vga() {
  CameraIntrinsics k;
  k.width = 640;
  k.height = 480;
  k.fx = k.fy = 575.0;
  k.cx = 319.5;
  k.cy = 239.5;
  return k;
}

// Camera at (x, y, height) looking along +y rotated by `yaw_deg` (positive =
// towards -x, as the simulator's heading), pitched down by `pitch_deg`.
SimPose camera(double x, double y, double height, double pitch_deg = 20.0, double yaw_deg = 0.0) {
  const double p = pitch_deg * kDeg;
  Eigen::Matrix3d base;
  base.col(0) = Eigen::Vector3d(1.0, 0.0, 0.0);
  base.col(1) = Eigen::Vector3d(0.0, -std::sin(p), -std::cos(p));
  base.col(2) = Eigen::Vector3d(0.0, std::cos(p), -std::sin(p));
  SimPose pose;
  pose.R_world_camera =
      Eigen::AngleAxisd(yaw_deg * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix() * base;
  pose.position = {x, y, height};
  return pose;
}

// A scene with a large level-0 floor (and whatever `more` adds).
struct TestScene {
  sim::Scene scene;
  sim::Builder b{scene};
  int m = 0;
  TestScene() {
    scene.camera_height = 1.5;
    m = b.mat(sim::M(0.5f, 0.5f, 0.5f));
    b.ground(-30.0, 30.0, -30.0, 30.0, 0.0, m, 0);
  }
  VirtualScan scan(const SimPose& pose, double bin_deg = 2.0, double d2 = 10.0) {
    sim::TruthScanner t(scene, vga(), bin_deg, d2);
    VirtualScan s;
    t.compute(pose, s);
    return s;
  }
};

int bin_at(const VirtualScan& s, double bearing_deg) {
  return s.bin_of(static_cast<float>(bearing_deg));
}

// Nearest point, inside bin i, of the segment y = Y0, x in [x0, x1] (a face
// seen head-on).
double face_in_bin(const VirtualScan& s, int i, double Y0, double x0, double x1) {
  const double a0 = (s.from_deg + i * s.bin_deg) * kDeg,
               a1 = (s.from_deg + (i + 1) * s.bin_deg) * kDeg;
  const double lo = std::max(x0, Y0 * std::tan(a0)), hi = std::min(x1, Y0 * std::tan(a1));
  if (lo > hi) return kNone;
  const double x = std::clamp(0.0, lo, hi);
  return std::hypot(x, Y0);
}

TEST(SimTruth, BinsCoverTheNominalFovOfTheColourCamera) {
  TestScene t;
  const VirtualScan s = t.scan(camera(0, 0, 1.5));
  const BearingRange br = nominal_bearings(575.0, 319.5, 640);
  EXPECT_FLOAT_EQ(s.from_deg, br.from_deg);
  EXPECT_NEAR(s.from_deg, -29.09, 0.01);  // atan(320 / 575)
  EXPECT_FLOAT_EQ(s.bin_deg, 2.f);
  EXPECT_EQ(s.bins(), 30);  // ceil(58.18 / 2)
  EXPECT_GE(s.from_deg + s.bins() * s.bin_deg, br.to_deg);
  const VirtualScan s5 = t.scan(camera(0, 0, 1.5), 5.0);
  EXPECT_EQ(s5.bins(), 12);
}

TEST(SimTruth, LevelEmptyFloorHasNothingAnywhereAndIsKnown) {
  TestScene t;  // the floor's edges are 30 m away, beyond d2
  const VirtualScan s = t.scan(camera(0.3, -2.0, 1.5, 25.0, 10.0));
  ASSERT_EQ(s.bins(), 30);
  for (int i = 0; i < s.bins(); ++i) {
    EXPECT_EQ(s.body[i], kNone) << i;
    EXPECT_EQ(s.head[i], kNone) << i;
    EXPECT_EQ(s.dropoff[i], kNone) << i;
    EXPECT_EQ(s.unknown[i], 0) << i;
  }
}

TEST(SimTruth, BoxAheadGivesItsFaceDistanceAndObjectsToTheRightHavePositiveBearing) {
  TestScene t;
  t.b.box({-0.1, 3.0, 0.0}, {0.1, 3.3, 0.8},
          t.m);  // straight ahead, front face at 3 m
  t.b.box({2.0, 4.0, 0.0}, {2.5, 4.4, 1.0},
          t.m);  // to the right: bearings 24.2..32.0 deg
  const VirtualScan s = t.scan(camera(0, 0, 1.5));
  const int ahead = bin_at(s, 0.0);
  EXPECT_NEAR(s.body[ahead], 3.0, 0.01);
  // The right box: every bin its front face (y = 4, x in [2, 2.5]) falls in
  // gets the face's nearest point in that bin, worked out here from the bin
  // edges.
  int right_bins = 0;
  for (int i = 0; i < s.bins(); ++i) {
    const double want = face_in_bin(s, i, 4.0, 2.0, 2.5);
    if (want == kNone) continue;
    ++right_bins;
    EXPECT_GT(s.centre_deg(i), 20.f) << "an object at +x must be at a positive bearing";
    EXPECT_NEAR(s.body[i], want, 0.01) << "bin " << i;
  }
  EXPECT_GE(right_bins, 2);
  // Nothing on the left half.
  for (int i = 0; i < bin_at(s, -2.0); ++i) EXPECT_EQ(s.body[i], kNone) << i;
  // Turning the head right by 10 deg moves the box 10 deg to the left in the
  // scan.
  const VirtualScan r = t.scan(camera(0, 0, 1.5, 20.0, -10.0));
  // The bin holding local bearing -10 spans world bearings [-1.09, 0.91]: the
  // face's point (0, 3).
  EXPECT_NEAR(r.body[bin_at(r, -10.0)], 3.0, 0.01);
  EXPECT_EQ(r.body[bin_at(r, 0.0)], kNone);
}

TEST(SimTruth, BodyIgnoresWhatIsBelowTheAnkleOrAboveTheHead) {
  TestScene t;
  t.b.box({-0.3, 2.0, 0.0}, {0.3, 2.3, 0.14},
          t.m);  // 14 cm: below the 0.15 m of a body obstacle
  t.b.box({-0.3, 3.0, 1.85}, {0.3, 3.3, 2.2},
          t.m);  // bottom 0.35 m above a 1.5 m camera
  t.b.box({-0.3, 4.0, 1.75}, {0.3, 4.3, 2.2},
          t.m);  // bottom 0.25 m above: body (and head)
  const VirtualScan s = t.scan(camera(0, 0, 1.5));
  EXPECT_NEAR(s.body[bin_at(s, 0.0)], 4.0, 0.01);
  EXPECT_NEAR(s.head[bin_at(s, 0.0)], 4.0, 0.01);
}

TEST(SimTruth, ThinPoleIsNeverMissedWhereverItStands) {
  // Exact wedge intersection: a 5 cm pole anywhere in the FOV gives, in the bin
  // of its centre's bearing, its near surface |c| - r (the nearest point along
  // that bearing's ray or the bin edge).
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> bearing(-28.5, 28.5), range(0.6, 9.5);
  int checked = 0;
  for (int k = 0; k < 60; ++k) {
    TestScene t;
    const double a = bearing(rng) * kDeg, d = range(rng);
    const double x = d * std::sin(a), y = d * std::cos(a);
    t.b.cylinder(x, y, 0.025, 0.0, 1.2, t.m);
    const VirtualScan s = t.scan(camera(0, 0, 1.5));
    const int i = bin_at(s, a / kDeg);
    ASSERT_GE(i, 0);
    EXPECT_NEAR(s.body[i], d - 0.025, 1e-4) << "pole at " << a / kDeg << " deg, " << d << " m";
    // Exactly the bins its angular extent overlaps see it.
    const double half = std::asin(0.025 / d) / kDeg;
    const int first = bin_at(s, a / kDeg - half), last = bin_at(s, a / kDeg + half);
    for (int j = 0; j < s.bins(); ++j) EXPECT_EQ(s.body[j] != kNone, j >= first && j <= last) << j;
    ++checked;
  }
  // Straddling a bin edge exactly: both bins see it, at the distance along the
  // edge ray.
  TestScene t;
  const double edge =
      (nominal_bearings(575.0, 319.5, 640).from_deg + 15 * 2.0) * kDeg;  // bin 15's left edge
  t.b.cylinder(8.0 * std::sin(edge), 8.0 * std::cos(edge), 0.025, 0.0, 1.2, t.m);
  const VirtualScan s = t.scan(camera(0, 0, 1.5));
  EXPECT_NEAR(s.body[14], 8.0 - 0.025, 2e-3);
  EXPECT_NEAR(s.body[15], 8.0 - 0.025, 2e-3);
  EXPECT_EQ(checked, 60);
}

// A wall across the path at y = 4 with things on it.
struct WallScene : TestScene {
  WallScene() { b.wall(-3.0, 4.0, 3.0, 4.0, 0.0, 2.5, m); }
};

TEST(SimTruth, ShelfAtHeadHeightIsAnOverhangFromItsFront) {
  WallScene t;
  t.b.box({-0.5, 3.65, 1.30}, {0.5, 4.0, 1.33}, t.m, sim::Kind::Obstacle,
          false);  // 0.35 m deep
  const VirtualScan s = t.scan(camera(0, 0, 1.5));
  const int i = bin_at(s, 0.0);
  EXPECT_NEAR(s.head[i], 3.65, 0.01);
  EXPECT_NEAR(s.body[i], 3.65, 0.01);
  // Bins outside the shelf: the wall is a body, not a head.
  const int j = bin_at(s, -20.0);
  EXPECT_NEAR(s.body[j], face_in_bin(s, j, 4.0, -3.0, 3.0), 0.01);
  EXPECT_EQ(s.head[j], kNone);
}

TEST(SimTruth, PosterOrFrameOnAWallIsNoOverhang) {
  WallScene t;
  t.b.box({-0.5, 3.995, 1.2}, {0.5, 4.0, 1.8}, t.m,
          sim::Kind::Wall);  // poster, 5 mm
  t.b.box({0.8, 3.96, 0.0}, {0.88, 4.0, 2.1}, t.m,
          sim::Kind::Wall);  // door jamb
  t.b.box({0.8, 3.96, 2.03}, {1.8, 4.0, 2.1}, t.m,
          sim::Kind::Wall);  // lintel, above the head
  t.b.box({-2.0, 3.90, 1.2}, {-1.5, 4.0, 1.6}, t.m, sim::Kind::Obstacle,
          false);  // 10 cm: too shallow
  const VirtualScan s = t.scan(camera(0, 0, 1.5));
  for (int i = 0; i < s.bins(); ++i) EXPECT_EQ(s.head[i], kNone) << i;
  EXPECT_NEAR(s.body[bin_at(s, 0.0)], 3.995, 0.01);
}

TEST(SimTruth, OverhangNeedsFreeSpaceDownToHalfAMetre) {
  TestScene t;
  // A box on a thin stand: the stand is within 0.15 m of the box's centre, its
  // rim is not.
  t.b.box({-0.4, 3.0, 1.2}, {0.4, 3.8, 1.5}, t.m);
  t.b.cylinder(0.0, 3.4, 0.03, 0.0, 1.2, t.m);
  // A cabinet standing on the floor up to head height: no free space under it
  // (bearings 18..28).
  t.b.box({1.0, 3.0, 0.0}, {1.6, 3.4, 1.7}, t.m);
  // A box whose bottom is 0.4 m above the floor: the cane would hit it (body,
  // not head).
  t.b.box({-1.6, 3.0, 0.4}, {-1.0, 3.4, 1.6}, t.m);
  const VirtualScan s = t.scan(camera(0, 0, 1.5));
  EXPECT_NEAR(s.head[bin_at(s, 0.0)], 3.0, 0.01);
  for (int i = 0; i < s.bins(); ++i) {
    if (s.centre_deg(i) > 30.0 || std::abs(s.centre_deg(i)) < 10.0) continue;
    EXPECT_EQ(s.head[i], kNone) << i;
  }
  const int c = bin_at(s, std::atan2(1.3, 3.0) / kDeg);
  EXPECT_NEAR(s.body[c], face_in_bin(s, c, 3.0, 1.0, 1.6), 0.01);
  const int l = bin_at(s, -std::atan2(1.3, 3.0) / kDeg);
  EXPECT_NEAR(s.body[l], face_in_bin(s, l, 3.0, -1.6, -1.0), 0.01);
}

TEST(SimTruth, OpenCabinetDoorSticksOutAsAnOverhang) {
  // Upper cabinet on a wall at x = 1.2 (right), its door swung open towards the
  // walker: a thin vertical panel from the cabinet front (x = 0.85) to x = 0.45
  // at y = 3, z 1.3..2.0.
  TestScene t;
  t.b.wall(1.2, -5.0, 1.2, 10.0, 0.0, 2.5, t.m);
  t.b.box({0.85, 3.0, 1.3}, {1.2, 3.8, 2.0}, t.m, sim::Kind::Obstacle, false);
  t.b.box({0.45, 2.98, 1.3}, {0.85, 3.0, 2.0}, t.m, sim::Kind::Obstacle, false);
  const VirtualScan s = t.scan(camera(0, 0, 1.5));
  // The door's free edge at (0.45, 2.98): bearing 8.6 deg, 3.01 m.
  const int i = bin_at(s, std::atan2(0.45, 2.98) / kDeg + 0.01);
  EXPECT_NEAR(s.head[i], std::hypot(0.45, 2.98), 0.01);
}

TEST(SimTruth, KerbDownIsADropoffAndStepsUpOrShallowStepsAreNot) {
  sim::Scene scene;
  scene.camera_height = 1.5;
  sim::Builder b(scene);
  const int m = b.mat(sim::M(0.5f, 0.5f, 0.5f));
  b.ground(-1.0, 1.0, -5.0, 3.0, 0.0, m,
           0);                                  // the wearer's pavement ends at y = 3 ...
  b.ground(-1.0, 1.0, 3.0, 20.0, -0.14, m, 1);  // ... 14 cm above the road
  b.ground(1.0, 3.0, -5.0, 20.0, -0.08, m,
           2);  // on the right, 8 cm lower: not a drop-off
  b.ground_box({-3.0, -5.0, 0.0}, {-1.0, 20.0, 0.16}, m,
               3);  // on the left, a step up
  sim::TruthScanner tr(scene, vga(), 2.0, 10.0);
  VirtualScan s;
  tr.compute(camera(0, 0, 1.5), s);
  EXPECT_NEAR(s.dropoff[bin_at(s, 0.0)], 3.0, 0.01);
  // Bin edges at +-1 deg: the kerb's nearest point in each bin is on the line y
  // = 3.
  for (int i = 0; i < s.bins(); ++i) {
    const double want = face_in_bin(s, i, 3.0, -1.0, 1.0);
    if (want == kNone) {
      EXPECT_EQ(s.dropoff[i], kNone) << i;
    } else {
      EXPECT_NEAR(s.dropoff[i], want, 0.01) << i;
    }
  }
  // The step up on the left is a body (0.16 m >= 0.15), the right side's 8 cm
  // drop is nothing. Bin 0 meets the step's face x = -1 nearest along its left
  // edge ray.
  EXPECT_NEAR(s.body[0], 1.0 / std::sin(-s.from_deg * kDeg), 0.01);
  EXPECT_EQ(s.body[s.bins() - 1], kNone);
}

TEST(SimTruth, HoleEdgeIsADropoffAndWallsCloseEdges) {
  sim::Scene scene;
  scene.camera_height = 1.5;
  sim::Builder b(scene);
  const int m = b.mat(sim::M(0.5f, 0.5f, 0.5f));
  // A corridor floor (walls on both sides) with a 1 m x 1 m hole at y in [4,
  // 5].
  b.ground(-1.0, 1.0, -5.0, 4.0, 0.0, m, 0);
  b.ground(-1.0, 1.0, 5.0, 20.0, 0.0, m, 0);
  b.ground(-1.0, -0.5, 4.0, 5.0, 0.0, m, 0);
  b.ground(0.5, 1.0, 4.0, 5.0, 0.0, m, 0);
  b.ground(-0.5, 0.5, 4.0, 5.0, -0.6, m, 1);  // the bottom of the hole
  for (double x : {-0.5, 0.5}) b.wall(x, 4.0, x, 5.0, -0.6, 0.0, m);
  for (double y : {4.0, 5.0}) b.wall(-0.5, y, 0.5, y, -0.6, 0.0, m);
  b.wall(-1.0, -5.0, -1.0, 20.0, 0.0, 2.5, m);
  b.wall(1.0, -5.0, 1.0, 20.0, 0.0, 2.5, m);
  sim::TruthScanner tr(scene, vga(), 2.0, 10.0);
  VirtualScan s;
  tr.compute(camera(0, 0, 1.5), s);
  EXPECT_NEAR(s.dropoff[bin_at(s, 0.0)], 4.0, 0.01);
  // The corridor walls close the floor's long edges: beyond the hole's bearings
  // nothing drops.
  for (int i = 0; i < s.bins(); ++i) {
    const double lo = s.from_deg + i * s.bin_deg,
                 hi = lo + s.bin_deg;  // hole: bearings -7.13..7.13
    if (lo > 7.2 || hi < -7.2) {
      EXPECT_EQ(s.dropoff[i], kNone) << i;
    }
  }
  EXPECT_GE(tr.dropoff_segments(), 4u);  // the hole's four rims
}

TEST(SimTruth, StairsDownGiveTheTopEdgeAndHeightsFollowTheCamera) {
  sim::Scene scene;
  scene.camera_height = 1.5;
  ASSERT_TRUE(sim::build_scene("dropoff", scene));  // edge of the flight at y = 5
  sim::TruthScanner tr(scene, vga(), 2.0, 10.0);
  VirtualScan s;
  tr.compute(camera(0.2, 1.0, 1.5, 28.0), s);
  EXPECT_NEAR(s.dropoff[bin_at(s, 0.0)], 4.0, 0.01);
  EXPECT_DOUBLE_EQ(tr.ground_height(0.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(tr.ground_height(-2.0, 2.0),
                   0.0);  // the platform is level 1, not the wearer's
}

TEST(SimTruth, SimSourceFillsTheScanDeterministicallyAndOnlyWhenAsked) {
  SimOptions o;
  o.frames = 12;
  o.render_stereo = false;
  SimSource a("hazard_room", o), b("hazard_room", o);
  FrameSet fa, fb;
  for (int k = 0; k < 12; ++k) {
    ASSERT_EQ(a.grab(fa), FrameSetSource::Grab::Ok);
    ASSERT_EQ(b.grab(fb), FrameSetSource::Grab::Ok);
  }
  ASSERT_EQ(fa.gt_scan.bins(), 30);
  EXPECT_EQ(fa.gt_scan.body, fb.gt_scan.body);
  EXPECT_EQ(fa.gt_scan.head, fb.gt_scan.head);
  EXPECT_EQ(fa.gt_scan.dropoff, fb.gt_scan.dropoff);
  SimSource d("hazard_room", o);
  ASSERT_TRUE(d.seek(11));
  ASSERT_EQ(d.grab(fb), FrameSetSource::Grab::Ok);
  EXPECT_EQ(fa.gt_scan.body, fb.gt_scan.body);
  EXPECT_EQ(fa.gt_scan.head, fb.gt_scan.head);
  o.ground_truth_scan = false;
  SimSource c("hazard_room", o);
  ASSERT_EQ(c.grab(fa), FrameSetSource::Grab::Ok);
  EXPECT_EQ(fa.gt_scan.bins(), 0);
  o.ground_truth_scan = true;
  o.scan_bin_deg = 0.0;
  EXPECT_THROW(SimSource("hazard_room", o), ConfigError);
}

// The truth of a hazard scene's 90-frame walk, from the poses alone (no rendering).
std::vector<VirtualScan> walk_truth(const std::string& name) {
  SimOptions o;
  SimSource src(name, o);
  sim::Scene scene;
  EXPECT_TRUE(sim::build_scene(name, scene));
  sim::TruthScanner tr(scene, src.calibration().color, o.scan_bin_deg, o.d2_truth_m);
  std::vector<VirtualScan> out(static_cast<std::size_t>(o.frames));
  for (std::size_t i = 0; i < out.size(); ++i) tr.compute(src.pose_at(src.stamp_of(i)), out[i]);
  return out;
}

struct Range {
  float lo = kNone, hi = 0.f;
  long bins = 0;
};
Range range_of(const std::vector<VirtualScan>& walk, std::vector<float> VirtualScan::*kind) {
  Range r;
  for (const VirtualScan& s : walk) {
    for (float d : s.*kind) {
      if (d == kNone) continue;
      r.lo = std::min(r.lo, d);
      r.hi = std::max(r.hi, d);
      ++r.bins;
    }
  }
  return r;
}

TEST(SimTruth, HazardScenesShowTheirHazardsFromNearAndFar) {
  // Over the 90-frame walk each scene's hazards come from beyond 3.5 m to within about a metre.
  const auto room = walk_truth("hazard_room");
  const Range room_head = range_of(room, &VirtualScan::head);
  EXPECT_LT(room_head.lo, 0.8f);  // the hanging sign, walked up to
  EXPECT_GT(room_head.hi, 4.5f);  // the shelves and the cabinet door
  EXPECT_EQ(range_of(room, &VirtualScan::dropoff).bins, 0);
  EXPECT_LT(range_of(room, &VirtualScan::body).lo, 0.9f);  // the carton passed by

  const auto street = walk_truth("hazard_street");
  const Range street_head = range_of(street, &VirtualScan::head);
  EXPECT_LT(street_head.lo, 0.5f);  // the branch
  EXPECT_GT(street_head.hi, 3.0f);
  const Range street_drop = range_of(street, &VirtualScan::dropoff);
  EXPECT_LT(street_drop.lo, 2.6f);  // the crossing's kerb, 5.5 m from the start
  EXPECT_GT(street_drop.hi, 5.4f);

  const auto stairs = walk_truth("hazard_stairs");
  const Range stairs_drop = range_of(stairs, &VirtualScan::dropoff);
  EXPECT_LT(stairs_drop.lo, 1.0f);  // the hatch passed beside
  EXPECT_GT(stairs_drop.hi, 4.0f);  // the stairs from the start
  EXPECT_EQ(range_of(stairs, &VirtualScan::head).bins, 0);
  // The stairs' top edge straight ahead at the end of the walk: 4.2 m - the distance walked.
  SimSource src("hazard_stairs", SimOptions{});
  const double y = src.pose_at(src.stamp_of(89)).position.y();
  const VirtualScan& last = stairs.back();
  EXPECT_NEAR(last.dropoff[static_cast<std::size_t>(last.bin_of(0.f))], 4.2 - y, 0.02);
}

TEST(SimTruth, TrivialScansScoreAtTheExtremesOnEveryHazardScene) {
  // The scorer discriminates on real scenes: the truth itself is perfect, "all unknown" gets
  // nothing right and nothing dangerous, "all clear" is the dangerous error in every judged bin.
  for (const std::string name : {"hazard_room", "hazard_street", "hazard_stairs"}) {
    ScanScore perfect, unknown, clear;
    for (const VirtualScan& t : walk_truth(name)) {
      perfect.add(score_scan(t, t));
      VirtualScan u;
      u.reset(t.bins(), t.from_deg, t.bin_deg);
      unknown.add(score_scan(u, t));
      std::fill(u.unknown.begin(), u.unknown.end(), std::uint8_t{0});
      clear.add(score_scan(u, t));
    }
    EXPECT_GT(perfect.body_bins, name == "hazard_stairs" ? 50 : 1000) << name;
    EXPECT_DOUBLE_EQ(perfect.body_within_rate(), 1.0) << name;
    EXPECT_DOUBLE_EQ(perfect.false_near_rate(), 0.0) << name;
    EXPECT_DOUBLE_EQ(unknown.body_unknown_rate(), 1.0) << name;
    EXPECT_DOUBLE_EQ(unknown.body_farther_rate(), 0.0) << name;
    EXPECT_DOUBLE_EQ(clear.body_farther_rate(), 1.0) << name;
    EXPECT_DOUBLE_EQ(clear.false_near_rate(), 0.0) << name;
    if (name != "hazard_stairs") {
      EXPECT_GT(perfect.head_bins, 100) << name;
      EXPECT_DOUBLE_EQ(perfect.head_detection_rate(), 1.0) << name;
      EXPECT_DOUBLE_EQ(clear.head_detection_rate(), 0.0) << name;
    }
    if (name != "hazard_room") {
      EXPECT_GT(perfect.dropoff_bins, 100) << name;
      EXPECT_DOUBLE_EQ(unknown.dropoff_detection_rate(), 0.0) << name;
    }
    std::cout << name << " perfect " << perfect.to_json() << "\n"
              << name << " all-unknown " << unknown.to_json() << "\n"
              << name << " all-clear " << clear.to_json() << "\n";
  }
}

TEST(SimTruth, RenderedTrueDepthNeverShowsABodyNearerThanTheTruthAndMostlyShowsIt) {
  // Two independent computations of the same geometry: the renderer's per-pixel ray casts
  // (gt_depth) and the truth's wedge geometry. No visible point in the body slab may lie nearer
  // than its bin's truth, and where the nearest body is in view, the nearest visible point is it.
  for (const std::string name : {"hazard_room", "hazard_street", "hazard_stairs", "office"}) {
    SimOptions o;
    o.frames = 61;
    o.render_stereo = false;
    o.depth_noise = false;
    const CameraIntrinsics K = SimSource(name, o).calibration().color;
    sim::Scene scene;
    ASSERT_TRUE(sim::build_scene(name, scene));
    sim::TruthScanner tr(scene, K, o.scan_bin_deg, o.d2_truth_m);
    long judged = 0, matched = 0;
    for (std::size_t i : {0u, 30u, 60u}) {
      SimSource fresh(name, o);  // grab() wants increasing stamps: a new source per frame
      ASSERT_TRUE(fresh.seek(i));
      FrameSet f;
      ASSERT_EQ(fresh.grab(f), FrameSetSource::Grab::Ok) << f.error;
      const SimPose pose = fresh.pose_at(f.stamp);
      const VirtualScan& t = f.gt_scan;
      const double g = tr.ground_height(pose.position.x(), pose.position.y());
      const double h = pose.position.z() - g;
      Eigen::Vector2d fwd = pose.R_world_camera.col(2).head<2>().normalized();
      const Eigen::Vector2d right(fwd.y(), -fwd.x());
      std::vector<float> seen(static_cast<std::size_t>(t.bins()), kNone);
      for (int v = 0; v < K.height; ++v) {
        for (int u = 0; u < K.width; ++u) {
          const float z = f.gt_depth.at<float>(v, u);
          if (!(z > 0.f)) continue;
          const Eigen::Vector3d p =
              pose.position + z * (pose.R_world_camera *
                                   Eigen::Vector3d((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0));
          const double height = p.z() - g;
          if (height < 0.15 + 0.01 || height > h + 0.3 - 0.01) continue;
          const Eigen::Vector2d d = p.head<2>() - pose.position.head<2>();
          const double x = d.dot(right), y = d.dot(fwd);
          const int b = t.bin_of(static_cast<float>(std::atan2(x, y) / kDeg));
          if (b < 0) continue;
          const auto sb = static_cast<std::size_t>(b);
          seen[sb] = std::min(seen[sb], static_cast<float>(std::hypot(x, y)));
        }
      }
      for (int b = 0; b < t.bins(); ++b) {
        const auto sb = static_cast<std::size_t>(b);
        if (seen[sb] > o.d2_truth_m) continue;  // nothing visible within d2
        EXPECT_GE(seen[sb], t.body[sb] - 0.005f) << name << " frame " << i << " bin " << b;
        if (t.body[sb] > 4.f) continue;
        ++judged;
        matched += seen[sb] <= t.body[sb] + 0.03f;
      }
    }
    EXPECT_GT(judged, name == "hazard_stairs" ? 5 : 40) << name;  // the hall is nearly empty
    EXPECT_GT(static_cast<double>(matched), 0.6 * static_cast<double>(judged)) << name;
    std::cout << name << ": nearest visible body = truth (3 cm) in " << matched << " of " << judged
              << " bins\n";
  }
}

TEST(SimTruth, ComputingTheScanAllocatesNothingAfterTheFirstFrame) {
  for (const std::string name : {"hazard_room", "hazard_street", "hazard_stairs"}) {
    SimOptions o;
    SimSource src(name, o);
    sim::Scene scene;
    ASSERT_TRUE(sim::build_scene(name, scene));
    sim::TruthScanner tr(scene, src.calibration().color, o.scan_bin_deg, o.d2_truth_m);
    VirtualScan s;
    tr.compute(src.pose_at(src.stamp_of(0)), s);  // builds the hazard geometry, sizes the bins
    long allocations = 0;
    {
      test::CountAllocations count;
      for (std::size_t i = 1; i < 90; ++i) tr.compute(src.pose_at(src.stamp_of(i)), s);
      allocations = count.count();
    }
    EXPECT_EQ(allocations, 0) << name;
    EXPECT_GT(tr.head_samples() + tr.dropoff_segments(), 0u) << name;
  }
}

}  // namespace
}  // namespace trav
