// DoorDetector: ray-cast walls with doors (open, ajar, closed) and distractors (window, niche,
// corridor corner, gap beside a pillar, wide passage, cabinet) seen by a camera 1.5 m high looking
// nearly level (tests/door_scene.hpp), with the depth sensor's noise. Known doors in, the `doors`
// list out: bearing, distance, clear width, height, state.
#include "traversable/door_detector.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "door_scene.hpp"
#include "traversable/errors.hpp"
#include "traversable/plane_segmenter.hpp"

// Last: it defines malloc and friends (see the header).
#include "malloc_counter.hpp"

namespace trav {
namespace {

using test::door_view;
using test::DoorView;
using test::Opening;

struct Runner {
  PlaneSegmenter seg{{}};
  DoorDetector det{{}};
  PlaneSegmenter::Workspace sws;
  PlaneSegmenter::Result planes;
  DoorDetector::Workspace dws;
  DoorDetector::State state;
  DoorDetector::Result doors;
  Plane ground;
  // Runs `frames` noisy frames of the view (seeds seed, seed + 1, ...) and returns the last result.
  const DoorDetector::Result& run(const DoorView& v, unsigned seed, int frames = 3) {
    state.reset();
    for (int f = 0; f < frames; ++f) {
      const cv::Mat cloud = test::render_rects(v.rects, seed + static_cast<unsigned>(f), 1.f,
                                               nullptr, test::kDoorPitchDeg);
      seg({cloud, nullptr, &ground, test::kSceneCameraHeight}, sws, planes);
      det({cloud, planes, seg.params().sample_step, &ground, test::kSceneCameraHeight}, dws, state,
          doors);
    }
    return doors;
  }
};

TEST(DoorDetector, OpenDoorAhead) {
  Runner r;
  const DoorView v = door_view(Opening::Open, 3.5f, 0.f, 0.f, 0.9f);
  ASSERT_TRUE(test::fully_in_view(v.doors[0]));
  const auto& res = r.run(v, 1);
  ASSERT_EQ(res.doors.size(), 1u);
  const Door& d = res.doors[0];
  EXPECT_EQ(d.state, DoorState::Open);
  EXPECT_NEAR(d.width_m, 0.9f, 0.08f);
  EXPECT_NEAR(d.height_m, 2.05f, 0.1f);
  EXPECT_NEAR(d.distance_m, 3.5f, 0.15f);
  EXPECT_NEAR(d.bearing_deg, 0.f, 2.f);
}

TEST(DoorDetector, AjarDoorOnATurnedWall) {
  Runner r;
  const DoorView v = door_view(Opening::Ajar, 3.5f, 8.f, -20.f, 1.0f);
  ASSERT_TRUE(test::fully_in_view(v.doors[0]));
  const auto& res = r.run(v, 2);
  ASSERT_EQ(res.doors.size(), 1u);
  const Door& d = res.doors[0];
  EXPECT_EQ(d.state, DoorState::Ajar);
  EXPECT_NEAR(d.width_m, 1.0f, 0.12f);
  EXPECT_NEAR(d.bearing_deg, 8.f, 3.f);
  EXPECT_NEAR(d.distance_m, 3.5f, 0.2f);
}

TEST(DoorDetector, DistractorsAreNoDoors) {
  Runner r;
  for (const Opening k : {Opening::Window, Opening::Niche, Opening::Corner, Opening::PillarGap,
                          Opening::Passage, Opening::Cabinet}) {
    for (const float yaw : {0.f, 25.f}) {
      const float w = k == Opening::Passage ? 2.0f : 0.9f;
      const auto& res = r.run(door_view(k, 3.5f, 0.f, yaw, w), 3);
      EXPECT_TRUE(res.doors.empty()) << "distractor " << static_cast<int>(k) << " yaw " << yaw;
      EXPECT_TRUE(res.candidates.empty()) << "distractor " << static_cast<int>(k) << " yaw " << yaw;
    }
  }
}

TEST(DoorDetector, ConfirmedOnlyAfterConsecutiveFramesAndHeld) {
  Runner r;
  const DoorView v = door_view(Opening::Open, 3.5f, 0.f, 0.f, 0.9f);
  EXPECT_TRUE(r.run(v, 4, 1).doors.empty());  // one frame: a candidate, not yet a door
  EXPECT_EQ(r.doors.candidates.size(), 1u);
  r.run(v, 4, 2);
  ASSERT_EQ(r.doors.doors.size(), 1u);
  // The door leaves the view (a plain wall): held for hold_frames, then dropped.
  const DoorView wall = door_view(Opening::Cabinet, 3.5f, 0.f, 0.f, 0.9f);
  for (int f = 0; f < r.det.params().hold_frames; ++f) {
    const cv::Mat cloud = test::render_rects(wall.rects, 50u + static_cast<unsigned>(f), 1.f,
                                             nullptr, test::kDoorPitchDeg);
    r.seg({cloud, nullptr, &r.ground, test::kSceneCameraHeight}, r.sws, r.planes);
    r.det({cloud, r.planes, 4, &r.ground, test::kSceneCameraHeight}, r.dws, r.state, r.doors);
    EXPECT_EQ(r.doors.doors.size(), 1u) << "held frame " << f;
  }
  const cv::Mat cloud = test::render_rects(wall.rects, 60u, 1.f, nullptr, test::kDoorPitchDeg);
  r.seg({cloud, nullptr, &r.ground, test::kSceneCameraHeight}, r.sws, r.planes);
  r.det({cloud, r.planes, 4, &r.ground, test::kSceneCameraHeight}, r.dws, r.state, r.doors);
  EXPECT_TRUE(r.doors.doors.empty());
}

TEST(DoorDetector, BadInputAndConfigAreNamed) {
  Runner r;
  const cv::Mat cloud(480, 640, CV_32FC3, cv::Scalar(0, 1, 0));
  PlaneSegmenter::Result wrong;
  wrong.labels.create(10, 10, CV_8UC1);
  EXPECT_THROW(r.det({cloud, wrong, 4, nullptr, 1.5f}, r.dws, r.state, r.doors), InputError);
  DoorDetector::Params p;
  p.max_width_m = 0.5f;
  p.confirm_frames = 0;
  const auto problems = p.validate();
  ASSERT_EQ(problems.size(), 2u);
  EXPECT_NE(problems[0].find("DoorDetector::Params::max_width_m = 0.5"), std::string::npos);
  EXPECT_THROW(DoorDetector{p}, ConfigError);
}

TEST(DoorDetector, SteadyStateAllocatesNothing) {
  Runner r;
  const DoorView v = door_view(Opening::Ajar, 3.5f, 0.f, 0.f, 0.9f);
  const cv::Mat a = test::render_rects(v.rects, 7, 1.f, nullptr, test::kDoorPitchDeg);
  const cv::Mat b = test::render_rects(v.rects, 8, 1.f, nullptr, test::kDoorPitchDeg);
  for (int k = 0; k < 3; ++k) {
    r.seg({k % 2 ? a : b, nullptr, &r.ground, 1.5f}, r.sws, r.planes);
    r.det({k % 2 ? a : b, r.planes, 4, &r.ground, 1.5f}, r.dws, r.state, r.doors);
  }
  test::CountAllocations count;
  for (int k = 0; k < 6; ++k) {
    r.seg({k % 2 ? a : b, nullptr, &r.ground, 1.5f}, r.sws, r.planes);
    r.det({k % 2 ? a : b, r.planes, 4, &r.ground, 1.5f}, r.dws, r.state, r.doors);
  }
  EXPECT_EQ(count.count(), 0);
  EXPECT_EQ(r.doors.doors.size(), 1u);
}

// The issue's figures over many views: doors 0.6-1.3 m wide, open or ajar, seen from 2-6 m at
// bearings within +-15 deg and walls turned by up to +-40 deg, plus every distractor; 3 frames per
// view. Precision >= 0.95 and recall >= 0.85 for doors within 5 m whose opening is fully in view,
// median width error <= 0.08 m. Closed doors are scored apart (depth cannot see a flush leaf).
TEST(DoorDetectorSim, MeetsTheIssueTargets) {
  Runner r;
  int tp = 0, fp = 0, fn = 0, closed_found = 0, closed_n = 0, state_ok = 0;
  std::vector<float> werr;
  const Opening kinds[] = {Opening::Open,      Opening::Ajar,    Opening::Open,   Opening::Ajar,
                           Opening::Closed,    Opening::Window,  Opening::Niche,  Opening::Corner,
                           Opening::PillarGap, Opening::Passage, Opening::Cabinet};
  // Three seeds of views (2026 was looked at while writing the stage; 7 and 99 were not).
  cv::RNG rng(2026);
  for (int view = 0; view < 165; ++view) {
    if (view == 55) rng = cv::RNG(7);
    if (view == 110) rng = cv::RNG(99);
    const Opening k = kinds[view % 11];
    const float dist = static_cast<float>(rng.uniform(2.0, 6.0));
    const float bearing = static_cast<float>(rng.uniform(-15.0, 15.0));
    const float yaw = static_cast<float>(rng.uniform(-40.0, 40.0));
    const float width = k == Opening::Passage ? static_cast<float>(rng.uniform(1.6, 2.4))
                                              : static_cast<float>(rng.uniform(0.6, 1.3));
    const float ajar = static_cast<float>(rng.uniform(30.0, 70.0));
    const DoorView v = door_view(k, dist, bearing, yaw, width, 2.05f, ajar);
    const auto& res = r.run(v, 100u + 3u * static_cast<unsigned>(view));
    std::vector<bool> used(res.doors.size(), false);
    for (const auto& t : v.doors) {
      const bool scored = t.distance_m() <= 5.f && test::fully_in_view(t);
      int hit = -1;
      for (std::size_t i = 0; i < res.doors.size(); ++i)
        if (!used[i] && std::abs(res.doors[i].bearing_deg - t.bearing_deg()) < 5.f &&
            std::abs(res.doors[i].distance_m - t.distance_m()) < 0.4f)
          hit = static_cast<int>(i);
      if (hit >= 0) used[static_cast<std::size_t>(hit)] = true;
      if (t.state == DoorState::Closed) {
        if (scored) {
          ++closed_n;
          closed_found += hit >= 0;
        }
        continue;
      }
      if (!scored) continue;
      if (hit < 0) {
        ++fn;
        continue;
      }
      ++tp;
      werr.push_back(std::abs(res.doors[static_cast<std::size_t>(hit)].width_m - t.width_m));
      state_ok += res.doors[static_cast<std::size_t>(hit)].state == t.state;
    }
    for (std::size_t i = 0; i < res.doors.size(); ++i) {
      if (used[i]) continue;
      // A report of an unscored real door (beyond 5 m or cut by the image) is neither.
      bool real = false;
      for (const auto& t : v.doors)
        real |= std::abs(res.doors[i].bearing_deg - t.bearing_deg()) < 5.f &&
                std::abs(res.doors[i].distance_m - t.distance_m()) < 0.4f;
      if (!real) ++fp;
    }
  }
  std::sort(werr.begin(), werr.end());
  const float precision = tp + fp ? static_cast<float>(tp) / static_cast<float>(tp + fp) : 0.f;
  const float recall = tp + fn ? static_cast<float>(tp) / static_cast<float>(tp + fn) : 0.f;
  const float med = werr.empty() ? 1e9f : werr[werr.size() / 2];
  std::cout << "doors sim: tp " << tp << " fp " << fp << " fn " << fn << " precision " << precision
            << " recall " << recall << " median width error " << med << " m, state correct "
            << state_ok << "/" << tp << ", closed found " << closed_found << "/" << closed_n
            << "\n";
  RecordProperty("precision", std::to_string(precision));
  RecordProperty("recall", std::to_string(recall));
  RecordProperty("median_width_error_m", std::to_string(med));
  EXPECT_GE(tp + fn, 20);
  EXPECT_GE(precision, 0.95f);
  EXPECT_GE(recall, 0.85f);
  EXPECT_LE(med, 0.08f);
}

}  // namespace
}  // namespace trav
