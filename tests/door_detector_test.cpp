// DoorDetector: ray-cast walls with doors (open, ajar, closed) and distractors (window, niche,
// corridor corner, gap beside a pillar, wide passage, cabinet, wardrobe, poster, lift) seen in
// depth and colour by a camera 1.5 m high looking nearly level (tests/door_scene.hpp), with the
// depth sensor's and the colour camera's noise. Known doors in, the `doors` list out: bearing,
// distance, clear width, height, state.
#include "traversable/door_detector.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <string>
#include <vector>

#include "door_scene.hpp"
#include "sanitizer_build.hpp"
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
  cv::Mat color;
  // Low light: the colour image scaled by `dim` with Gaussian noise of `noise` levels added (a
  // camera at high gain), cv::RNG seeded by the frame's seed.
  float dim = 1.f, noise = 0.f;
  // Runs `frames` noisy frames of the view (seeds seed, seed + 1, ...; one ray cast) with the
  // colour image (or without: low light) and returns the last result.
  const DoorDetector::Result& run(const DoorView& v, unsigned seed, int frames = 2,
                                  bool with_color = true) {
    state.reset();
    const test::RectCast cast = test::cast_rects(v.rects, test::kDoorPitchDeg);
    for (int f = 0; f < frames; ++f) {
      const cv::Mat cloud =
          test::shade_cast(cast, v.rects, seed + static_cast<unsigned>(f), 1.f, nullptr, &color);
      if (dim != 1.f || noise > 0.f) {
        cv::Mat c, n(color.size(), CV_32FC3);
        color.convertTo(c, CV_32FC3, dim);
        cv::RNG rng(seed * 7919u + static_cast<unsigned>(f));
        rng.fill(n, cv::RNG::NORMAL, 0.0, noise);
        c += n;
        c.convertTo(color, CV_8UC3);  // saturating
      }
      step(cloud, with_color);
    }
    return doors;
  }
  void step(const cv::Mat& cloud, bool with_color = true) {
    seg({cloud, nullptr, &ground, test::kSceneCameraHeight}, sws, planes);
    DoorDetector::Input in{cloud, planes, seg.params().sample_step, &ground,
                           test::kSceneCameraHeight};
    if (with_color) in.color = &color;
    det(in, dws, state, doors);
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

// A closed door: a wood leaf 1 cm behind the wall's face, 8 mm gaps, a handle; in depth it is
// the wall, in colour its jambs, lintel gap and leaf.
TEST(DoorDetector, ClosedDoorFromColour) {
  Runner r;
  test::DoorLook look;
  const DoorView v = door_view(Opening::Closed, 3.f, -5.f, 15.f, 0.85f, 2.05f, 50.f, look);
  ASSERT_TRUE(test::fully_in_view(v.doors[0]));
  const auto& res = r.run(v, 11);
  ASSERT_EQ(res.doors.size(), 1u);
  const Door& d = res.doors[0];
  EXPECT_EQ(d.state, DoorState::Closed);
  EXPECT_NEAR(d.width_m, 0.85f, 0.05f);
  EXPECT_NEAR(d.height_m, 2.05f, 0.08f);
  EXPECT_NEAR(d.distance_m, v.doors[0].distance_m(), 0.1f);
  EXPECT_NEAR(d.bearing_deg, v.doors[0].bearing_deg(), 1.5f);
  // Without colour (low light) the same leaf is wall: no door, and no guess.
  EXPECT_TRUE(r.run(v, 11, 2, false).candidates.empty());
}

// A leaf in the wall's own shade, 15 % darker, with 6 mm gaps and the handle on the left.
TEST(DoorDetector, ClosedDoorInTheWallsShade) {
  Runner r;
  test::DoorLook look;
  look.palette = 3 * 3 + 1;  // beige wall, leaf 15 % darker
  look.gap_m = 0.006f;
  look.handle_right = false;
  const DoorView v = door_view(Opening::Closed, 3.2f, 6.f, -25.f, 1.0f, 2.1f, 50.f, look);
  ASSERT_TRUE(test::fully_in_view(v.doors[0]));
  const auto& res = r.run(v, 12);
  ASSERT_EQ(res.doors.size(), 1u);
  EXPECT_EQ(res.doors[0].state, DoorState::Closed);
  EXPECT_NEAR(res.doors[0].width_m, 1.0f, 0.05f);
  EXPECT_NEAR(res.doors[0].height_m, 2.1f, 0.08f);
}

TEST(DoorDetector, DistractorsAreNoDoors) {
  Runner r;
  for (const Opening k :
       {Opening::Window, Opening::Niche, Opening::Corner, Opening::PillarGap, Opening::Passage,
        Opening::Cabinet, Opening::Wardrobe, Opening::Poster, Opening::Lift}) {
    for (const float yaw : {0.f, 25.f}) {
      const float w = k == Opening::Passage ? 2.0f : k == Opening::Wardrobe ? 1.3f : 0.9f;
      const auto& res = r.run(door_view(k, 3.5f, 0.f, yaw, w), 3);
      EXPECT_TRUE(res.doors.empty()) << "distractor " << test::name_of(k) << " yaw " << yaw;
      EXPECT_TRUE(res.candidates.empty()) << "distractor " << test::name_of(k) << " yaw " << yaw;
    }
  }
}

// A niche only 0.1 m deep is within the through margin at 3.5 m (depth calls it wall) and has a
// door's lines in colour: the leaf's mean offset behind the wall tells it from a closed door.
TEST(DoorDetector, ShallowNicheIsNoClosedDoor) {
  Runner r;
  test::DoorLook look;
  look.niche_depth_m = 0.1f;
  const auto& res = r.run(door_view(Opening::Niche, 3.5f, 0.f, 10.f, 0.9f, 2.05f, 50.f, look), 5);
  EXPECT_TRUE(res.candidates.empty());
}

// Low light switches the colour path off by itself (docs/stages/doors.md, "Low light"): in the
// scenes' own light the walls' luma and noise are measured (the colour noise is sigma 2 levels)
// and the colour pass runs; a dim image (x 0.1: a tenth of the luma, under min_color_luma) or a
// noisy one (sigma 8 added: sqrt(2^2 + 8^2) = 8.2 levels, over max_color_noise) makes the
// detector run depth-only and say so: the closed door is not reported, not even as a candidate,
// while an open door is still found from depth.
TEST(DoorDetector, LowLightRunsDepthOnlyAndSaysSo) {
  const DoorView closed = door_view(Opening::Closed, 3.f, -5.f, 15.f, 0.85f);
  const DoorView open = door_view(Opening::Open, 3.5f, 0.f, 0.f, 0.9f);
  Runner r;
  const auto& lit = r.run(closed, 11);
  ASSERT_EQ(lit.doors.size(), 1u);
  EXPECT_TRUE(lit.color_used);
  EXPECT_FALSE(lit.low_light);
  EXPECT_GT(lit.wall_luma, 150.f);  // the (215, 215, 210) wall, shaded
  EXPECT_NEAR(lit.color_noise, 2.f, 0.4f);
  const float lit_luma = lit.wall_luma;
  struct Dark {
    const char* what;
    float dim, noise;
  };
  for (const Dark& d :
       {Dark{"dim", 0.1f, 0.f}, Dark{"noisy", 1.f, 8.f}, Dark{"dusk", 0.12f, 7.f}}) {
    SCOPED_TRACE(d.what);
    r.dim = d.dim;
    r.noise = d.noise;
    const auto& dark = r.run(closed, 11);
    EXPECT_TRUE(dark.low_light);
    EXPECT_FALSE(dark.color_used);
    EXPECT_TRUE(dark.doors.empty());
    EXPECT_TRUE(dark.candidates.empty());
    std::printf("%s: wall luma %.1f, noise %.1f levels\n", d.what, dark.wall_luma,
                dark.color_noise);
    EXPECT_NEAR(dark.wall_luma, d.dim * lit_luma, 1.5f);
    if (d.noise > 0.f) {
      EXPECT_NEAR(dark.color_noise, std::hypot(2.f * d.dim, d.noise), 0.8f);
    }
    const auto& o = r.run(open, 1);
    EXPECT_TRUE(o.low_light);
    ASSERT_EQ(o.doors.size(), 1u);
    EXPECT_EQ(o.doors[0].state, DoorState::Open);
    EXPECT_NEAR(o.doors[0].width_m, 0.9f, 0.08f);
  }
  // Without a colour image it is not low light: there is nothing to judge.
  r.dim = 1.f;
  r.noise = 0.f;
  const auto& none = r.run(open, 1, 2, false);
  EXPECT_FALSE(none.low_light);
  EXPECT_FALSE(none.color_used);
  EXPECT_EQ(none.doors.size(), 1u);
  DoorDetector::Params p;
  p.max_color_noise = 0.f;
  p.min_color_luma = 300.f;
  const auto problems = p.validate();
  ASSERT_EQ(problems.size(), 2u);
  EXPECT_NE(problems[0].find("min_color_luma"), std::string::npos);
  EXPECT_NE(problems[1].find("max_color_noise"), std::string::npos);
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

// Ids: a door keeps its id over consecutive frames; a second door (a new track) gets another; a
// track that ends and a reset never hand an id out again.
TEST(DoorDetector, TrackedDoorKeepsItsIdAndASecondDoorGetsAnother) {
  Runner r;
  const DoorView a = door_view(Opening::Open, 3.f, -12.f, 0.f, 0.9f);
  const DoorView b = door_view(Opening::Open, 3.f, 14.f, 0.f, 0.9f);
  const test::RectCast cast_a = test::cast_rects(a.rects, test::kDoorPitchDeg);
  const test::RectCast cast_b = test::cast_rects(b.rects, test::kDoorPitchDeg);
  const auto frame = [&](const test::RectCast& cast, const DoorView& v, unsigned seed) {
    r.step(test::shade_cast(cast, v.rects, seed, 1.f, nullptr, &r.color));
  };
  frame(cast_a, a, 20);
  ASSERT_EQ(r.doors.candidates.size(), 1u);
  EXPECT_EQ(r.doors.candidates[0].id, 0);  // not a track yet
  int id_a = 0;
  for (unsigned f = 1; f < 6; ++f) {
    frame(cast_a, a, 20 + f);
    ASSERT_EQ(r.doors.doors.size(), 1u) << "frame " << f;
    if (id_a == 0) id_a = r.doors.doors[0].id;
    EXPECT_GE(id_a, 1);
    EXPECT_EQ(r.doors.doors[0].id, id_a) << "frame " << f;
    EXPECT_NEAR(r.doors.doors[0].bearing_deg, -12.f, 2.f);
  }
  // The other door, 26 deg away (beyond the 6 deg gate): a new track with a new id, while the
  // first is held; once the first is dropped, the second keeps its id.
  int id_b = 0;
  for (unsigned f = 0; f < 8; ++f) {
    frame(cast_b, b, 40 + f);
    for (const Door& d : r.doors.doors) {
      if (std::abs(d.bearing_deg - 14.f) > 3.f) {
        EXPECT_EQ(d.id, id_a) << "held frame " << f;
        continue;
      }
      if (id_b == 0) id_b = d.id;
      EXPECT_EQ(d.id, id_b) << "frame " << f;
    }
  }
  EXPECT_GE(id_b, 1);
  EXPECT_NE(id_b, id_a);
  ASSERT_EQ(r.doors.doors.size(), 1u);  // the first door's hold is over
  EXPECT_EQ(r.doors.doors[0].id, id_b);
  // After a reset the same door is a new track: a new id, never an old one.
  r.state.reset();
  frame(cast_a, a, 70);
  frame(cast_a, a, 71);
  ASSERT_EQ(r.doors.doors.size(), 1u);
  EXPECT_GT(r.doors.doors[0].id, std::max(id_a, id_b));
}

TEST(DoorDetector, BadInputAndConfigAreNamed) {
  Runner r;
  const cv::Mat cloud(480, 640, CV_32FC3, cv::Scalar(0, 1, 0));
  PlaneSegmenter::Result wrong;
  wrong.labels.create(10, 10, CV_8UC1);
  EXPECT_THROW(r.det({cloud, wrong, 4, nullptr, 1.5f}, r.dws, r.state, r.doors), InputError);
  // A colour image that is not registered to the cloud (another size) or not 8-bit BGR.
  r.seg({cloud, nullptr, &r.ground, 1.5f}, r.sws, r.planes);
  const cv::Mat small(240, 320, CV_8UC3, cv::Scalar::all(0));
  const cv::Mat grey(480, 640, CV_8UC1, cv::Scalar::all(0));
  DoorDetector::Input in{cloud, r.planes, 4, nullptr, 1.5f};
  in.color = &small;
  try {
    r.det(in, r.dws, r.state, r.doors);
    ADD_FAILURE() << "a 320x240 colour image for a 640x480 cloud was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("colour image (320x240"), std::string::npos) << e.what();
  }
  in.color = &grey;
  EXPECT_THROW(r.det(in, r.dws, r.state, r.doors), InputError);
  DoorDetector::Params p;
  p.max_width_m = 0.5f;
  p.confirm_frames = 0;
  p.edge_threshold = 0;
  const auto problems = p.validate();
  ASSERT_EQ(problems.size(), 3u);
  EXPECT_NE(problems[2].find("edge_threshold = 0"), std::string::npos) << problems[2];
  EXPECT_NE(problems[0].find("DoorDetector::Params::max_width_m = 0.5"), std::string::npos);
  EXPECT_THROW(DoorDetector{p}, ConfigError);
}

// Steady state with the colour pass: a closed door (colour cells, jamb lines, a candidate every
// frame) and, in the same frames, depth's bins.
TEST(DoorDetector, SteadyStateAllocatesNothing) {
  Runner r;
  const DoorView v = door_view(Opening::Closed, 3.5f, 0.f, 10.f, 0.9f);
  const test::RectCast cast = test::cast_rects(v.rects, test::kDoorPitchDeg);
  cv::Mat ca, cb;
  const cv::Mat a = test::shade_cast(cast, v.rects, 7, 1.f, nullptr, &ca);
  const cv::Mat b = test::shade_cast(cast, v.rects, 8, 1.f, nullptr, &cb);
  const auto run = [&](int k) {
    r.color = k % 2 ? ca : cb;  // shares the buffer: no copy
    r.step(k % 2 ? a : b);
  };
  for (int k = 0; k < 3; ++k) run(k);
  test::CountAllocations count;
  for (int k = 0; k < 6; ++k) run(k);
  EXPECT_EQ(count.count(), 0);
  ASSERT_EQ(r.doors.doors.size(), 1u);
  EXPECT_EQ(r.doors.doors[0].state, DoorState::Closed);
}

// The issue's figures over many views: doors 0.6-1.3 m wide, open, ajar (30-70 deg) or closed
// (gaps 5-10 mm, four leaf colours), seen from 2-6 m at bearings within +-15 deg and walls
// turned by up to +-40 deg, and as many views of each distractor; 2 frames per view (a door is
// confirmed on its second). Precision >= 0.95 and recall >= 0.85 for doors within 5 m whose
// opening is fully in view, closed doors included, median width error <= 0.08 m. Figures per
// state and per distractor are printed (docs/stages/doors.md has them).
TEST(DoorDetectorSim, MeetsTheIssueTargets) {
  Runner r;
  constexpr int kKinds = 12;
  const Opening kinds[kKinds] = {Opening::Open,      Opening::Ajar,    Opening::Closed,
                                 Opening::Window,    Opening::Niche,   Opening::Corner,
                                 Opening::PillarGap, Opening::Passage, Opening::Cabinet,
                                 Opening::Wardrobe,  Opening::Poster,  Opening::Lift};
  // Per kind: views, scored doors, found (scored), state right, views with a false door.
  int views[kKinds] = {}, scored_n[kKinds] = {}, found[kKinds] = {}, state_ok[kKinds] = {},
      false_views[kKinds] = {};
  int tp = 0, fp = 0, fn = 0;
  std::vector<float> werr, werr_k[kKinds];
  // Three seeds of 64 views each (all three were looked at while writing the colour model; seeds
  // 31-33 and 41-43, which were not, give the same figures: docs/stages/doors.md); closed doors
  // twice as often as the other kinds. A sanitizer build runs the first seed only (~10x the cost;
  // it judges memory, the figures are the release build's), with the counts scaled.
  const int n_seeds = test::frames_for_build(3, 1);
  const std::uint64_t seeds[] = {2026, 7, 99};
  cv::RNG rng(seeds[0]);
  const int kViews = 64 * n_seeds;
  for (int view = 0; view < kViews; ++view) {
    if (view % 64 == 0) rng = cv::RNG(seeds[view / 64]);
    const int slot = view % 16;
    const int ki = slot >= 12 ? (slot == 15 ? 2 : slot - 12) : slot;
    const Opening k = kinds[ki];
    const float dist = static_cast<float>(rng.uniform(2.0, 6.0));
    const float bearing = static_cast<float>(rng.uniform(-15.0, 15.0));
    const float yaw = static_cast<float>(rng.uniform(-40.0, 40.0));
    float width = static_cast<float>(rng.uniform(0.6, 1.3));
    if (k == Opening::Passage) width = static_cast<float>(rng.uniform(1.6, 2.4));
    if (k == Opening::Wardrobe) width = static_cast<float>(rng.uniform(1.0, 1.6));
    if (k == Opening::Lift) width = static_cast<float>(rng.uniform(0.8, 1.1));
    const float height = static_cast<float>(rng.uniform(1.95, 2.2));
    const float ajar = static_cast<float>(rng.uniform(30.0, 70.0));
    test::DoorLook look;
    look.palette = rng.uniform(0, 12);
    look.gap_m = static_cast<float>(rng.uniform(0.005, 0.010));
    look.niche_depth_m = static_cast<float>(rng.uniform(0.1, 0.4));
    look.handle_right = rng.uniform(0, 2) == 1;
    const DoorView v = door_view(k, dist, bearing, yaw, width, height, ajar, look);
    const auto& res = r.run(v, 100u + 3u * static_cast<unsigned>(view));
    ++views[ki];
    std::vector<bool> used(res.doors.size(), false);
    const auto near = [](const Door& d, const test::DoorTruth& t) {
      return std::abs(d.bearing_deg - t.bearing_deg()) < 5.f &&
             std::abs(d.distance_m - t.distance_m()) < 0.4f;
    };
    for (const auto& t : v.doors) {
      const bool scored = t.distance_m() <= 5.f && test::fully_in_view(t);
      int hit = -1;
      for (std::size_t i = 0; i < res.doors.size(); ++i)
        if (!used[i] && near(res.doors[i], t)) hit = static_cast<int>(i);
      if (hit >= 0) used[static_cast<std::size_t>(hit)] = true;
      if (!scored) continue;
      ++scored_n[ki];
      if (hit < 0) {
        ++fn;
        continue;
      }
      ++tp;
      ++found[ki];
      const Door& d = res.doors[static_cast<std::size_t>(hit)];
      werr.push_back(std::abs(d.width_m - t.width_m));
      werr_k[ki].push_back(werr.back());
      state_ok[ki] += d.state == t.state;
    }
    bool false_door = false;
    for (std::size_t i = 0; i < res.doors.size(); ++i) {
      if (used[i]) continue;
      // A report of an unscored real door (beyond 5 m or cut by the image) is neither.
      bool real = false;
      for (const auto& t : v.doors) real |= near(res.doors[i], t);
      if (!real) {
        ++fp;
        false_door = true;
        std::cout << "  false door on " << test::name_of(k) << " (" << dist << " m, " << bearing
                  << " deg, wall " << yaw << " deg, " << width << " m, palette " << look.palette
                  << "): " << to_string(res.doors[i].state) << " at " << res.doors[i].bearing_deg
                  << " deg " << res.doors[i].distance_m << " m, " << res.doors[i].width_m
                  << " m wide\n";
      }
    }
    false_views[ki] += false_door;
  }
  std::sort(werr.begin(), werr.end());
  const float precision = tp + fp ? static_cast<float>(tp) / static_cast<float>(tp + fp) : 0.f;
  const float recall = tp + fn ? static_cast<float>(tp) / static_cast<float>(tp + fn) : 0.f;
  const float med = werr.empty() ? 1e9f : werr[werr.size() / 2];
  std::cout << "doors sim: tp " << tp << " fp " << fp << " fn " << fn << " precision " << precision
            << " recall " << recall << " median width error " << med << " m\n";
  for (int ki = 0; ki < kKinds; ++ki) {
    std::vector<float>& e = werr_k[ki];
    std::sort(e.begin(), e.end());
    std::cout << "  " << test::name_of(kinds[ki]) << ": views " << views[ki] << ", scored "
              << scored_n[ki] << ", found " << found[ki] << ", state right " << state_ok[ki]
              << ", views with a false door " << false_views[ki];
    if (!e.empty()) std::cout << ", median width error " << e[e.size() / 2] << " m";
    std::cout << "\n";
  }
  RecordProperty("precision", std::to_string(precision));
  RecordProperty("recall", std::to_string(recall));
  RecordProperty("median_width_error_m", std::to_string(med));
  EXPECT_GE(tp + fn, 13 * n_seeds);
  EXPECT_GE(scored_n[2], 5 * n_seeds) << "closed doors scored";
  EXPECT_GE(precision, 0.95f);
  EXPECT_GE(recall, 0.85f);
  EXPECT_LE(med, 0.08f);
  const float closed_recall =
      scored_n[2] ? static_cast<float>(found[2]) / static_cast<float>(scored_n[2]) : 0.f;
  EXPECT_GE(closed_recall, 0.85f);
  EXPECT_GE(state_ok[2], found[2] - 1) << "closed doors reported in another state";
}

}  // namespace
}  // namespace trav
