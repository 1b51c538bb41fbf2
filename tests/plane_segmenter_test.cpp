// PlaneSegmenter: known geometry in, known answer out. Scenes of rectangles (floor, walls, a table
// top, a step, a ramp) are ray-cast analytically from a camera 1.5 m above the floor pitched down
// 20 deg (640x480, f = 525), with the sensor's depth noise (sigma = 0.002 m + 0.0014 z^2, seeded;
// tests/rect_scene.hpp).
// Each planted surface must be found once, with its normal within 2 deg and its offset within 0.03
// m, labelled with the right orientation and role.
#include "traversable/plane_segmenter.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <limits>
#include <vector>

#include "rect_scene.hpp"
#include "traversable/depth_disparity_fusion.hpp"
#include "traversable/errors.hpp"

// Last: it defines malloc and friends (see the header).
#include "malloc_counter.hpp"

namespace trav {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kH = test::kSceneCameraHeight;
using test::floor_rect;
using test::front_wall;
using test::Rect;
using test::side_wall;

cv::Mat render(const std::vector<Rect>& scene, unsigned seed) {
  return test::render_rects(scene, seed);
}

float angle_deg(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return std::acos(std::min(1.f, std::abs(a.normalized().dot(b.normalized())))) * 57.2957795f;
}

// The surfaces of `res` matching the planted plane (normal within 10 deg, offset within 0.15 m).
std::vector<const PlanarSurface*> matching(const PlaneSegmenter::Result& res, const Rect& q) {
  std::vector<const PlanarSurface*> m;
  const Eigen::Vector3f n = q.normal();
  for (const PlanarSurface& ps : res.planes) {
    if (angle_deg(ps.n, n) > 10.f) continue;
    if (std::abs(n.dot(ps.centroid - q.o)) > 0.15f) continue;
    m.push_back(&ps);
  }
  return m;
}

struct Expect {
  Rect rect;
  PlaneOrientation orientation;
  PlaneRole role;
};

// Every planted surface is found exactly once, accurately; returns the worst normal error (deg)
// and offset error (m) for the record.
void expect_scene(const std::vector<Rect>& scene, const std::vector<Expect>& expect, unsigned seed,
                  float* worst_deg = nullptr, float* worst_m = nullptr) {
  const cv::Mat cloud = render(scene, seed);
  PlaneSegmenter seg({});
  PlaneSegmenter::Workspace ws;
  PlaneSegmenter::Result res;
  Plane ground;
  seg({cloud, nullptr, &ground, kH}, ws, res);
  ASSERT_EQ(res.status, Status::Ok);
  float wd = 0.f, wm = 0.f;
  for (std::size_t k = 0; k < expect.size(); ++k) {
    const Expect& e = expect[k];
    const auto m = matching(res, e.rect);
    ASSERT_EQ(m.size(), 1u) << "surface " << k << " seed " << seed;
    const PlanarSurface& ps = *m[0];
    const float deg = angle_deg(ps.n, e.rect.normal());
    const float off = std::abs(e.rect.normal().dot(ps.centroid - e.rect.o));
    EXPECT_LT(deg, 2.f) << "surface " << k << " seed " << seed;
    EXPECT_LT(off, 0.03f) << "surface " << k << " seed " << seed;
    EXPECT_EQ(ps.orientation, e.orientation) << "surface " << k;
    EXPECT_EQ(ps.role, e.role) << "surface " << k << ": " << to_string(ps.role);
    wd = std::max(wd, deg);
    wm = std::max(wm, off);
  }
  if (worst_deg) *worst_deg = wd;
  if (worst_m) *worst_m = wm;
}

TEST(PlaneSegmenter, RoomWallsAndFloor) {
  const Rect floor = floor_rect(-1.5f, 1.8f, 0.f, 4.f);
  const Rect ahead = front_wall(4.f, -1.5f, 1.8f, 0.f, 2.6f);
  const Rect left = side_wall(-1.5f, 0.f, 4.f, 0.f, 2.6f);
  for (unsigned seed : {1u, 2u, 3u}) {
    float deg = 0.f, m = 0.f;
    expect_scene({floor, ahead, left},
                 {{floor, PlaneOrientation::Horizontal, PlaneRole::Floor},
                  {ahead, PlaneOrientation::Vertical, PlaneRole::Wall},
                  {left, PlaneOrientation::Vertical, PlaneRole::Wall}},
                 seed, &deg, &m);
    RecordProperty("worst_normal_deg_seed" + std::to_string(seed), std::to_string(deg));
    RecordProperty("worst_offset_m_seed" + std::to_string(seed), std::to_string(m));
  }
}

TEST(PlaneSegmenter, TableTopHeightAndExtent) {
  const Rect floor = floor_rect(-2.f, 2.f, 0.f, 5.f);
  const Rect table = floor_rect(-0.4f, 0.6f, 1.8f, 2.6f, 0.74f);
  const Rect wall = front_wall(5.f, -2.f, 2.f, 0.f, 2.5f);
  const cv::Mat cloud = render({floor, table, wall}, 11);
  PlaneSegmenter seg({});
  PlaneSegmenter::Workspace ws;
  PlaneSegmenter::Result res;
  seg({cloud, nullptr, nullptr, kH}, ws, res);
  const auto m = matching(res, table);
  ASSERT_EQ(m.size(), 1u);
  const PlanarSurface& t = *m[0];
  EXPECT_EQ(t.orientation, PlaneOrientation::Horizontal);
  EXPECT_EQ(t.role, PlaneRole::TableTop);
  EXPECT_NEAR(t.height_m, 0.74f, 0.02f);
  // Extent: the larger side (1.0 m along x) and the depth (0.8 m), less a sample at each edge
  // (normals need all four neighbours: up to 2 samples = 8 px ~ 0.03 m at 2 m).
  EXPECT_NEAR(t.length_m, 1.0f, 0.08f);
  EXPECT_NEAR(t.width_m, 0.8f, 0.08f);
  EXPECT_NEAR(t.distance_m, 1.8f, 0.08f);
  // Bearings of the corners: atan2(-0.4, 1.8) .. atan2(0.6, 1.8).
  EXPECT_NEAR(t.from_deg, -12.5f, 1.5f);
  EXPECT_NEAR(t.to_deg, 18.4f, 1.5f);
}

TEST(PlaneSegmenter, StepUpTreadAndRiserAndStepDown) {
  // Floor to y = 2, a step 0.17 m up (riser at y = 2, tread to 2.4), and beyond a sunken floor
  // 0.17 m below the first (seen past a gap in the step on the right).
  const Rect floor = floor_rect(-1.5f, 1.5f, 0.f, 2.f);
  const Rect riser = front_wall(2.f, -1.5f, 0.2f, 0.f, 0.17f);
  const Rect tread = floor_rect(-1.5f, 0.2f, 2.f, 2.4f, 0.17f);
  const Rect floor_right = floor_rect(0.2f, 1.5f, 2.f, 2.4f);
  const Rect sunken = floor_rect(-1.5f, 1.5f, 2.4f, 5.f, -0.17f);
  for (unsigned seed : {4u, 5u}) {
    expect_scene({floor, riser, tread, floor_right, sunken},
                 {{tread, PlaneOrientation::Horizontal, PlaneRole::StepUp},
                  {riser, PlaneOrientation::Vertical, PlaneRole::Front},
                  {sunken, PlaneOrientation::Horizontal, PlaneRole::StepDown}},
                 seed);
  }
}

TEST(PlaneSegmenter, RampIsOther) {
  // A ramp rising 0.5 m over 2 m (14 deg) from y = 1.5.
  const Rect floor = floor_rect(-1.5f, 1.5f, 0.f, 1.5f);
  const Rect ramp{{-1.5f, 1.5f, 0.f}, {3.f, 0, 0}, {0, 2.f, 0.5f}};
  expect_scene({floor, ramp}, {{ramp, PlaneOrientation::Other, PlaneRole::Slope}}, 6);
}

TEST(PlaneSegmenter, WallCutByADoorwayIsOneSurface) {
  // A wall 3 m ahead with a doorway 0.9 m wide and 2.0 m high; a back wall 2 m behind it is seen
  // through the doorway. The two wall parts beside the doorway and the lintel are one surface.
  const Rect floor = floor_rect(-2.f, 2.f, 0.f, 5.f);
  const Rect wl = front_wall(3.f, -2.f, -0.45f, 0.f, 2.6f);
  const Rect wr = front_wall(3.f, 0.45f, 2.f, 0.f, 2.6f);
  const Rect lintel = front_wall(3.f, -0.45f, 0.45f, 2.0f, 2.6f);
  const Rect back = front_wall(5.f, -2.f, 2.f, 0.f, 2.6f);
  const cv::Mat cloud = render({floor, wl, wr, lintel, back}, 7);
  PlaneSegmenter seg({});
  PlaneSegmenter::Workspace ws;
  PlaneSegmenter::Result res;
  seg({cloud, nullptr, nullptr, kH}, ws, res);
  const auto m = matching(res, wl);
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0]->role, PlaneRole::Wall);
  EXPECT_NEAR(m[0]->axis_max_m - m[0]->axis_min_m, 4.f, 0.5f);  // as much of 4 m as is in view
  EXPECT_GT(m[0]->length_m, 3.f);
  ASSERT_EQ(matching(res, back).size(), 1u);
}

TEST(PlaneSegmenter, FilledDepthAndNoDepthMakeNoSurface) {
  const Rect floor = floor_rect(-1.5f, 1.5f, 0.f, 4.f);
  const Rect ahead = front_wall(4.f, -1.5f, 1.5f, 0.f, 2.6f);
  const cv::Mat cloud = render({floor, ahead}, 8);
  cv::Mat source(480, 640, CV_8UC1, cv::Scalar(static_cast<int>(DepthSource::Filled)));
  PlaneSegmenter seg({});
  PlaneSegmenter::Workspace ws;
  PlaneSegmenter::Result res;
  seg({cloud, &source, nullptr, kH}, ws, res);
  EXPECT_EQ(res.status, Status::InsufficientDepth);
  EXPECT_TRUE(res.planes.empty());
  const cv::Mat none(480, 640, CV_32FC3, cv::Scalar(kNaN, kNaN, kNaN));
  seg({none, nullptr, nullptr, kH}, ws, res);
  EXPECT_EQ(res.status, Status::InsufficientDepth);
  EXPECT_TRUE(res.planes.empty());
  EXPECT_EQ(cv::countNonZero(res.labels), 0);
}

TEST(PlaneSegmenter, LabelsMatchSurfaces) {
  const Rect floor = floor_rect(-1.5f, 1.5f, 0.f, 4.f);
  const Rect ahead = front_wall(4.f, -1.5f, 1.5f, 0.f, 2.6f);
  const cv::Mat cloud = render({floor, ahead}, 9);
  PlaneSegmenter seg({});
  PlaneSegmenter::Workspace ws;
  PlaneSegmenter::Result res;
  seg({cloud, nullptr, nullptr, kH}, ws, res);
  ASSERT_GE(res.planes.size(), 2u);
  EXPECT_EQ(res.labels.cols, 160);
  EXPECT_EQ(res.labels.rows, 120);
  for (std::size_t k = 0; k < res.planes.size(); ++k)
    EXPECT_EQ(cv::countNonZero(res.labels == static_cast<int>(k + 1)), res.planes[k].samples);
  // The bottom row of the image sees the floor; the top row the wall.
  const int floor_label = res.labels.at<std::uint8_t>(110, 80);
  const int wall_label = res.labels.at<std::uint8_t>(5, 80);
  ASSERT_GT(floor_label, 0);
  ASSERT_GT(wall_label, 0);
  EXPECT_EQ(res.planes[static_cast<std::size_t>(floor_label - 1)].role, PlaneRole::Floor);
  EXPECT_EQ(res.planes[static_cast<std::size_t>(wall_label - 1)].role, PlaneRole::Wall);
}

TEST(PlaneSegmenter, BadInputAndConfigAreNamed) {
  PlaneSegmenter seg({});
  PlaneSegmenter::Workspace ws;
  PlaneSegmenter::Result res;
  const cv::Mat wrong(480, 640, CV_32FC1, cv::Scalar(1));
  EXPECT_THROW(seg({wrong, nullptr, nullptr, kH}, ws, res), InputError);
  const cv::Mat cloud(480, 640, CV_32FC3, cv::Scalar(0, 1, 0));
  const cv::Mat small_src(10, 10, CV_8UC1, cv::Scalar(1));
  EXPECT_THROW(seg({cloud, &small_src, nullptr, kH}, ws, res), InputError);
  PlaneSegmenter::Params p;
  p.sample_step = 0;
  p.grow_angle_deg = std::numeric_limits<float>::quiet_NaN();
  p.table_max_m = 0.1f;
  const auto problems = p.validate();
  ASSERT_EQ(problems.size(), 3u);
  EXPECT_NE(problems[0].find("PlaneSegmenter::Params::sample_step = 0"), std::string::npos);
  EXPECT_THROW(PlaneSegmenter{p}, ConfigError);
}

TEST(PlaneSegmenter, SteadyStateAllocatesNothing) {
  const Rect floor = floor_rect(-1.5f, 1.8f, 0.f, 4.f);
  const Rect ahead = front_wall(4.f, -1.5f, 1.8f, 0.f, 2.6f);
  const Rect table = floor_rect(-0.4f, 0.6f, 1.8f, 2.6f, 0.74f);
  const cv::Mat a = render({floor, ahead, table}, 10), b = render({floor, ahead}, 12);
  PlaneSegmenter seg({});
  PlaneSegmenter::Workspace ws;
  PlaneSegmenter::Result res;
  Plane ground;
  for (int k = 0; k < 3; ++k) seg({k % 2 ? a : b, nullptr, &ground, kH}, ws, res);
  test::CountAllocations count;
  for (int k = 0; k < 6; ++k) seg({k % 2 ? a : b, nullptr, &ground, kH}, ws, res);
  EXPECT_EQ(count.count(), 0);
  EXPECT_GE(res.planes.size(), 2u);
}

}  // namespace
}  // namespace trav
