// DoorAnnouncer: which door the audio interface announces, frame by frame at 30 fps -- once when
// the path leads into it (again after repeat_s), the nearest within d2 on request, never beyond
// d2, never from a frame not judged, never in mode off; its params.yaml section `announce` is
// range-checked with the key named. The sound itself: tests/audio_doors_test.cpp.
#include "traversable/door_announcer.hpp"

#include <gtest/gtest.h>

#include <unistd.h>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "params_range.hpp"
#include "traversable/errors.hpp"
#include "traversable/pipeline.hpp"

// Last: it defines malloc and friends (see the header).
#include "malloc_counter.hpp"

namespace trav {
namespace {

constexpr Timestamp kFrame = kNanosPerSecond / 30;

Door door(int id, float bearing_deg, float distance_m, DoorState state = DoorState::Open) {
  Door d;
  d.id = id;
  d.bearing_deg = bearing_deg;
  d.distance_m = distance_m;
  d.width_m = 0.9f;
  d.height_m = 2.05f;
  d.state = state;
  return d;
}

// Five cues across +-30 deg, the one at `best_deg` with the longest path (gain 1), the others 0.3.
std::vector<Cue> cues(float best_deg = 0.f) {
  std::vector<Cue> c(5);
  for (int i = 0; i < 5; ++i) {
    Cue& q = c[static_cast<std::size_t>(i)];
    q.azimuth_deg = -30.f + 15.f * static_cast<float>(i);
    q.state = CueState::Ok;
    q.gain = q.azimuth_deg == best_deg ? 1.f : 0.3f;
    q.pitch_hz = 440.f;
  }
  return c;
}

EncodableLimits space(float d2_m = 5.f) {
  EncodableLimits e;
  e.known = true;
  e.d1_m = 1.0f;
  e.d2_m = d2_m;
  e.head_min_m = 0.4f;
  return e;
}

// Runs `frames` frames of the same scene from stamp `t0` (30 fps); returns the frame indices that
// announced, and the doors announced in `announced`.
struct Walk {
  DoorAnnouncer announcer;
  DoorAnnouncer::State state;
  std::vector<Door> announced;
  std::vector<int> at;
  Timestamp t = 0;
  int frame = 0;
  explicit Walk(DoorAnnouncer::Params p) : announcer(p) {}
  void run(int frames, const std::vector<Door>& doors, const EncodableLimits& e,
           const std::vector<Cue>& c, Status status = Status::Ok, bool request_first = false) {
    for (int k = 0; k < frames; ++k, ++frame, t += kFrame) {
      DoorAnnouncer::Input in;
      in.stamp = t;
      in.status = status;
      in.doors = &doors;
      in.encodable = &e;
      in.cues = &c;
      in.requested = request_first && k == 0;
      const DoorAnnouncer::Result r = announcer(in, state);
      if (r.announce()) {
        announced.push_back(r.door);
        at.push_back(frame);
      }
    }
  }
};

DoorAnnouncer::Params mode(DoorAnnouncer::Mode m, float repeat_s = 30.f) {
  DoorAnnouncer::Params p;
  p.mode = m;
  p.repeat_s = repeat_s;
  return p;
}

TEST(DoorAnnouncer, PathLeadsIntoADoorAnnouncedOnceThenAfterTheRepeatInterval) {
  const std::vector<Door> ahead = {door(7, 5.f, 2.5f)};
  // 20 s of frames with the door ahead: once (repeat_s 30).
  Walk once(mode(DoorAnnouncer::Mode::Path));
  once.run(600, ahead, space(), cues());
  ASSERT_EQ(once.at.size(), 1u);
  EXPECT_EQ(once.at[0], 0);
  EXPECT_EQ(once.announced[0].id, 7);
  // repeat_s 4: every 4 s, at the first frame at or after it (120 frames of 33 333 333 ns fall 40
  // ns short of 4 s, so every 121 frames).
  Walk again(mode(DoorAnnouncer::Mode::Path, 4.f));
  again.run(600, ahead, space(), cues());
  EXPECT_EQ(again.at, (std::vector<int>{0, 121, 242, 363, 484}));
  // repeat_s 0: once per id, however long the door stays ahead.
  Walk never(mode(DoorAnnouncer::Mode::Path, 0.f));
  never.run(1200, ahead, space(), cues());
  EXPECT_EQ(never.at.size(), 1u);
  // A new id (the detector lost the door and found it again): announced again at once (after
  // min_interval_s).
  never.run(1, {door(8, 5.f, 2.5f)}, space(), cues());
  EXPECT_EQ(never.at.size(), 2u);
}

TEST(DoorAnnouncer, PathIsWithinTheDistanceAndTheSectorOfTheFacingOrBestDirection) {
  const DoorAnnouncer::Params p = mode(DoorAnnouncer::Mode::Path);
  const auto count = [&](const std::vector<Door>& d, float best_deg = 0.f, float d2 = 5.f) {
    Walk w(p);
    w.run(60, d, space(d2), cues(best_deg));
    return w.at.size();
  };
  // Distance: within path_distance_m (3 m), not beyond.
  EXPECT_EQ(count({door(1, 0.f, p.path_distance_m - 0.05f)}), 1u);
  EXPECT_EQ(count({door(1, 0.f, p.path_distance_m + 0.05f)}), 0u);
  // Bearing: within path_sector_deg (15) of straight ahead ...
  EXPECT_EQ(count({door(1, p.path_sector_deg - 0.5f, 2.f)}), 1u);
  EXPECT_EQ(count({door(1, -(p.path_sector_deg - 0.5f), 2.f)}), 1u);
  EXPECT_EQ(count({door(1, p.path_sector_deg + 0.5f, 2.f)}), 0u);
  EXPECT_EQ(count({door(1, 28.f, 2.f)}), 0u);
  // ... or of the best traversable direction (the cue at +30 deg has the longest path).
  EXPECT_EQ(count({door(1, 28.f, 2.f)}, 30.f), 1u);
  EXPECT_EQ(count({door(1, -28.f, 2.f)}, 30.f), 0u);
  // An untracked detection (id 0) cannot be announced once per id: not on the path.
  EXPECT_EQ(count({door(0, 0.f, 2.f)}), 0u);
  // Never beyond d2, even within path_distance_m.
  EXPECT_EQ(count({door(1, 0.f, 2.6f)}, 0.f, 2.5f), 0u);
  // Two doors ahead: the nearer first, the other after min_interval_s.
  Walk two(p);
  two.run(90, {door(1, -5.f, 2.8f), door(2, 8.f, 1.9f)}, space(), cues());
  ASSERT_EQ(two.at.size(), 2u);
  EXPECT_EQ(two.announced[0].id, 2);
  EXPECT_EQ(two.announced[1].id, 1);
  EXPECT_EQ(two.at[1], 46);  // the first frame >= 1.5 s later (45 frames are 15 ns short)
}

TEST(DoorAnnouncer, RequestAnnouncesTheNearestDoorWithinD2) {
  // Neither door is on the path (both off to the side, one beyond path_distance_m).
  const std::vector<Door> doors = {door(3, -40.f, 4.5f), door(4, 35.f, 3.8f, DoorState::Closed),
                                   door(5, 0.f, 6.f)};
  Walk path_only(mode(DoorAnnouncer::Mode::Path));
  path_only.run(30, doors, space(), cues(), Status::Ok, true);
  EXPECT_TRUE(path_only.at.empty());  // a request is not answered in mode path
  for (const DoorAnnouncer::Mode m : {DoorAnnouncer::Mode::OnRequest, DoorAnnouncer::Mode::Both}) {
    Walk w(mode(m));
    w.run(30, doors, space(), cues());
    EXPECT_TRUE(w.at.empty()) << to_string(m);  // no request, no door on the path
    w.run(30, doors, space(), cues(), Status::Ok, true);
    ASSERT_EQ(w.at.size(), 1u) << to_string(m);
    EXPECT_EQ(w.at[0], 30);           // answered by the frame that took the request
    EXPECT_EQ(w.announced[0].id, 4);  // the nearest within d2 (5 m; door 5 is at 6 m)
    EXPECT_EQ(w.announced[0].state, DoorState::Closed);
  }
  // Every door beyond d2: the request is answered by nothing, and not kept for later.
  Walk far(mode(DoorAnnouncer::Mode::OnRequest));
  far.run(10, doors, space(3.5f), cues(), Status::Ok, true);
  far.run(10, doors, space(), cues());
  EXPECT_TRUE(far.at.empty());
  // A request right after a path announcement waits for min_interval_s, then is answered.
  Walk wait(mode(DoorAnnouncer::Mode::Both));
  wait.run(10, {door(1, 0.f, 2.f)}, space(), cues());
  wait.run(60, {door(1, 0.f, 2.f), door(2, 40.f, 1.5f)}, space(), cues(), Status::Ok, true);
  ASSERT_EQ(wait.at.size(), 2u);
  EXPECT_EQ(wait.announced[1].id, 2);
  EXPECT_EQ(wait.at[1], 46);
}

TEST(DoorAnnouncer, NothingFromFramesNotJudgedOrInModeOff) {
  const std::vector<Door> ahead = {door(1, 0.f, 2.f)};
  Walk off(mode(DoorAnnouncer::Mode::Off));
  off.run(60, ahead, space(), cues(), Status::Ok, true);
  EXPECT_TRUE(off.at.empty());
  // No data / a frame not judged: nothing, and a request made then is dropped, not answered
  // later from a door the wearer can no longer be told about.
  Walk stale(mode(DoorAnnouncer::Mode::OnRequest));
  stale.run(5, ahead, space(), cues(), Status::BadFrame, true);
  stale.run(60, ahead, space(), cues());
  EXPECT_TRUE(stale.at.empty());
  Walk unknown_tilt(mode(DoorAnnouncer::Mode::Both));
  EncodableLimits e = space();
  e.known = false;
  unknown_tilt.run(60, ahead, e, cues(), Status::Ok, true);
  EXPECT_TRUE(unknown_tilt.at.empty());
  // Once the frames are judged again the door on the path is announced.
  unknown_tilt.run(1, ahead, space(), cues());
  EXPECT_EQ(unknown_tilt.at.size(), 1u);
}

TEST(DoorAnnouncer, NoAllocationPerFrameAndDeterministic) {
  Walk w(mode(DoorAnnouncer::Mode::Both, 2.f));
  std::vector<Door> doors;
  for (int i = 0; i < DoorDetector::kMaxDoors; ++i)
    doors.push_back(door(i + 1, -30.f + 4.f * static_cast<float>(i), 1.f + 0.2f * float(i)));
  const EncodableLimits e = space();
  const std::vector<Cue> c = cues(15.f);
  w.run(10, doors, e, c);
  {
    test::CountAllocations count;
    DoorAnnouncer::Input in;
    in.doors = &doors;
    in.encodable = &e;
    in.cues = &c;
    in.status = Status::Ok;
    for (int k = 0; k < 3000; ++k) {
      in.stamp = w.t + k * kFrame;
      in.requested = k % 40 == 0;
      // Ids change over time so the memory fills and wraps.
      for (std::size_t i = 0; i < doors.size(); ++i) doors[i].id = 1 + static_cast<int>(i) + k / 90;
      (void)w.announcer(in, w.state);
    }
    EXPECT_EQ(count.count(), 0);
  }
  Walk a(mode(DoorAnnouncer::Mode::Both, 3.f)), b(mode(DoorAnnouncer::Mode::Both, 3.f));
  for (Walk* x : {&a, &b}) x->run(300, doors, e, c, Status::Ok, true);
  EXPECT_EQ(a.at, b.at);
  EXPECT_THROW(a.announcer(DoorAnnouncer::Input{}, a.state), InputError);
}

TEST(DoorAnnouncer, ParamsRangesAreValidatedWithTheirKeys) {
  using test::expect_range;
  const auto v = [](const DoorAnnouncer::Params& p) { return p.validate(); };
  const DoorAnnouncer::Params base;
  expect_range(base, &DoorAnnouncer::Params::path_distance_m, "path_distance_m", 0.5f, 0.49f, 10.f,
               10.01f, "in [0.5, 10]", v);
  expect_range(base, &DoorAnnouncer::Params::path_sector_deg, "path_sector_deg", 2.f, 1.99f, 45.f,
               45.01f, "in [2, 45]", v);
  expect_range(base, &DoorAnnouncer::Params::repeat_s, "repeat_s", 0.f, -0.01f, 600.f, 600.01f,
               "in [0, 600] (0 = once per door)", v);
  expect_range(base, &DoorAnnouncer::Params::min_interval_s, "min_interval_s", 0.5f, 0.49f, 10.f,
               10.01f, "in [0.5, 10]", v);
  DoorAnnouncer::Params bad;
  bad.path_distance_m = 0.f;
  EXPECT_THROW(DoorAnnouncer{bad}, ConfigError);

  // params.yaml: section `announce`, every problem named by its key; the mode by name.
  const std::string path =
      ::testing::TempDir() + "door_announcer_params_" + std::to_string(::getpid()) + ".yaml";
  {
    std::ofstream f(path);
    f << "%YAML:1.0\nannounce:\n  mode: sometimes\n  path_distance_m: 20\n  repeat_s: -1\n";
  }
  try {
    (void)load_pipeline_params(path);
    ADD_FAILURE() << "accepted";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("announce.mode = \"sometimes\""), std::string::npos) << what;
    EXPECT_NE(what.find("off, on_request, path or both"), std::string::npos) << what;
    EXPECT_NE(what.find("announce.path_distance_m = 20: must be in [0.5, 10]"), std::string::npos)
        << what;
    EXPECT_NE(what.find("announce.repeat_s = -1: must be in [0, 600]"), std::string::npos) << what;
  }
  {
    std::ofstream f(path);
    f << "%YAML:1.0\nannounce:\n  mode: on_request\n  path_sector_deg: 20\n";
  }
  Pipeline::Params p = load_pipeline_params(path);
  EXPECT_EQ(p.announce.mode, DoorAnnouncer::Mode::OnRequest);
  EXPECT_FLOAT_EQ(p.announce.path_sector_deg, 20.f);
  // Saved and read back.
  p.announce.mode = DoorAnnouncer::Mode::Path;
  p.announce.repeat_s = 12.f;
  save_pipeline_params(p, path);
  const Pipeline::Params q = load_pipeline_params(path);
  EXPECT_EQ(q.announce.mode, DoorAnnouncer::Mode::Path);
  EXPECT_FLOAT_EQ(q.announce.repeat_s, 12.f);
  std::remove(path.c_str());
}

}  // namespace
}  // namespace trav
