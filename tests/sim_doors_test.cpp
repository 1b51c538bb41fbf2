// Doors in the simulator, end to end (issue 13): sim:doors (a closed, an open and an ajar door in
// the wall ahead) and sim:door_lookalikes (a built-in wardrobe, a niche, a free-standing cabinet),
// walked up to from 4.0 to 2.2 m. The pipeline with the doors stage on must report every door in
// view with its state, width, distance and bearing, and never a door on a look-alike.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "sanitizer_build.hpp"
#include "traversable/cue_sink.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/run_loop.hpp"
#include "traversable/run_pipeline.hpp"
#include "traversable/simulator.hpp"

namespace trav {
namespace {

struct Walk {
  struct PerDoor {
    std::string kind;
    int in_view = 0, found = 0, state_right = 0;
    std::vector<float> width_err, dist_err, bearing_err;
  };
  std::vector<PerDoor> doors;
  int ok_frames = 0, false_doors = 0, on_lookalike = 0;
  int low_light = 0;  // Ok frames the doors stage ran depth-only (colour too dark or too noisy)
};

// A reported door is that truth's when its bearing is within 5 deg and its distance within 0.4 m.
bool matches(const Door& d, const SimDoorTruth& t) {
  return std::abs(d.bearing_deg - t.bearing_deg) < 5.f &&
         std::abs(d.distance_m - t.distance_m) < 0.4f;
}

Walk walk(const std::string& scene, std::uint64_t seed, int frames, bool verbose = false,
          double light = 1.0, bool gate = true) {
  SimOptions o;
  o.light = light;
  o.frames = frames;
  o.seed = seed;
  o.render_stereo = false;
  SimSource src(scene, o);
  Pipeline::Params p = Pipeline::Params::indoor();
  p.detect_doors = true;
  if (!gate) {
    p.doors.min_color_luma = 0.f;
    p.doors.max_color_noise = 255.f;
  }
  Pipeline pipeline(src.calibration(), p);
  Walk w;
  const char* dump = std::getenv("TRAV_TEST_DUMP_DIR");
  FrameSet f;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const auto& r = pipeline.process(f);
    const std::vector<SimDoorTruth> truth = src.door_truth(f.stamp);
    if (w.doors.empty())
      for (const auto& t : truth) {
        Walk::PerDoor d;
        d.kind = t.kind;
        w.doors.push_back(d);
      }
    if (dump && f.index % 10 == 0)
      cv::imwrite(std::string(dump) + "/" + scene + "_" + std::to_string(f.index) + ".png",
                  f.color);
    if (r.status != Status::Ok) {
      if (verbose) std::printf("%s %zu: %s\n", scene.c_str(), f.index, to_string(r.status));
      continue;
    }
    ++w.ok_frames;
    w.low_light += r.doors_low_light;
    if (verbose) {
      std::printf("%s %zu:", scene.c_str(), f.index);
      for (const auto& t : truth)
        std::printf(" [%s %.2fm %.1fdeg%s]", t.kind.c_str(), t.distance_m, t.bearing_deg,
                    t.in_view ? " in" : "");
      std::printf(" |");
      for (const Door& d : r.doors)
        std::printf(" (%s %.2fm %.1fdeg w%.2f h%.2f)", to_string(d.state), d.distance_m,
                    d.bearing_deg, d.width_m, d.height_m);
      std::printf("\n");
    }
    for (std::size_t k = 0; k < truth.size(); ++k) {
      const SimDoorTruth& t = truth[k];
      const bool scored = t.is_door && t.in_view && t.distance_m <= 5.f;
      if (scored) ++w.doors[k].in_view;
      for (const Door& d : r.doors) {
        if (!matches(d, t)) continue;
        if (!t.is_door) {
          ++w.on_lookalike;
          continue;
        }
        if (!scored) continue;
        ++w.doors[k].found;
        w.doors[k].state_right += d.state == t.state;
        w.doors[k].width_err.push_back(std::abs(d.width_m - t.width_m));
        w.doors[k].dist_err.push_back(std::abs(d.distance_m - t.distance_m));
        w.doors[k].bearing_err.push_back(std::abs(d.bearing_deg - t.bearing_deg));
      }
    }
    for (const Door& d : r.doors) {
      bool real = false;
      for (const auto& t : truth) real = real || (t.is_door && matches(d, t));
      w.false_doors += !real;
    }
  }
  return w;
}

std::vector<float> sorted(std::vector<float> v) {
  std::sort(v.begin(), v.end());
  return v;
}
float median(const std::vector<float>& v) { return v.empty() ? -1.f : sorted(v)[v.size() / 2]; }
float max_of(const std::vector<float>& v) {
  return v.empty() ? -1.f : *std::max_element(v.begin(), v.end());
}

TEST(SimDoors, TruthFollowsTheScene) {
  SimOptions o;
  o.frames = 60;
  o.render_stereo = false;
  SimSource src("doors", o);
  const std::vector<SimDoorTruth> t0 = src.door_truth(src.stamp_of(0));
  ASSERT_EQ(t0.size(), 3u);
  // Start (0.05, 1.0), the wall at y = 5.0; sway 1 cm, head yaw within 1.5 deg.
  EXPECT_EQ(t0[0].kind, "closed");
  EXPECT_EQ(t0[0].state, DoorState::Closed);
  EXPECT_FLOAT_EQ(t0[0].width_m, 0.8f);
  EXPECT_NEAR(t0[0].distance_m, std::hypot(1.30, 4.0), 0.02);
  EXPECT_NEAR(t0[0].bearing_deg, -std::atan2(1.30, 4.0) * 57.29578, 2.0);
  EXPECT_EQ(t0[1].state, DoorState::Open);
  EXPECT_NEAR(t0[1].distance_m, 4.0, 0.02);
  EXPECT_NEAR(t0[1].bearing_deg, 0.0, 2.0);
  EXPECT_EQ(t0[2].state, DoorState::Ajar);
  for (const auto& t : t0) {
    EXPECT_TRUE(t.is_door);
    EXPECT_TRUE(t.in_view) << t.kind;
  }
  // 1.5 s later the wearer is 2.5 m from the wall: the open door is nearer, the closed door on the
  // left has left the image.
  const std::vector<SimDoorTruth> t45 = src.door_truth(src.stamp_of(45));
  EXPECT_NEAR(t45[1].distance_m, 2.5, 0.03);
  EXPECT_FALSE(t45[0].in_view);
  SimSource look("door_lookalikes", o);
  for (const auto& t : look.door_truth(look.stamp_of(0))) {
    EXPECT_FALSE(t.is_door) << t.kind;
    EXPECT_EQ(t.state, DoorState::Unknown);
  }
  SimSource corridor("corridor", o);
  EXPECT_TRUE(corridor.door_truth(corridor.stamp_of(0)).empty());
}

// The walk from 4.0 to 2.2 m, one pass (54 frames), on three seeds. Each door is found only where
// the physics allows (docs/simulator.md, "Door scenes"): the wall needs depth (the sensor's 4 m),
// an open door's view through needs the corridor behind within that range (from 2.95 m), the ajar
// leaf from 3.1 m; closed doors come from colour as soon as the wall has depth.
//
// A sanitizer build walks seed 1 alone (the same code on every frame, at ~5x the cost: CI's time
// budget, tests/sanitizer_build.hpp) and holds it to a third of the three seeds' counts.
TEST(SimDoors, PipelineReportsEveryDoorAndNoLookalike) {
  const int n_seeds = test::frames_for_build(3, 1);
  std::vector<Walk::PerDoor> all(3);
  int false_doors = 0, on_lookalike = 0, look_ok = 0;
  for (int s = 1; s <= n_seeds; ++s) {
    const auto seed = static_cast<std::uint64_t>(s);
    const Walk w = walk("doors", seed, 54);
    const Walk l = walk("door_lookalikes", seed, 54);
    EXPECT_EQ(w.ok_frames, 54) << "seed " << seed;
    false_doors += w.false_doors + l.false_doors;
    on_lookalike += w.on_lookalike + l.on_lookalike;
    look_ok += l.ok_frames;
    for (std::size_t k = 0; k < 3; ++k) {
      const Walk::PerDoor& d = w.doors[k];
      all[k].kind = d.kind;
      all[k].in_view += d.in_view;
      all[k].found += d.found;
      all[k].state_right += d.state_right;
      for (float e : d.width_err) all[k].width_err.push_back(e);
      for (float e : d.dist_err) all[k].dist_err.push_back(e);
      for (float e : d.bearing_err) all[k].bearing_err.push_back(e);
    }
  }
  std::printf(
      "%d seed(s) x 54 frames: false doors %d (lookalike frames judged %d), on a look-alike %d\n",
      n_seeds, false_doors, look_ok, on_lookalike);
  for (const auto& d : all)
    std::printf(
        "  %-6s found %2d / %2d frames in view within 5 m, state right %d, width error median "
        "%.3f max %.3f m, distance max %.3f m, bearing max %.2f deg\n",
        d.kind.c_str(), d.found, d.in_view, d.state_right, median(d.width_err), max_of(d.width_err),
        max_of(d.dist_err), max_of(d.bearing_err));
  EXPECT_EQ(false_doors, 0);
  EXPECT_EQ(on_lookalike, 0);
  EXPECT_GE(look_ok,
            40 * n_seeds);  // the look-alikes were judged (no_ground only on the last metre)
  const int min_found[] = {12, 6, 2};  // closed, open, ajar per seed
  for (std::size_t k = 0; k < 3; ++k) {
    const Walk::PerDoor& d = all[k];
    EXPECT_GE(d.found, min_found[k] * n_seeds) << d.kind;
    EXPECT_EQ(d.state_right, d.found) << d.kind;
    EXPECT_LE(max_of(d.width_err), 0.08f) << d.kind;
    EXPECT_LE(max_of(d.dist_err), 0.15f) << d.kind;
    EXPECT_LE(max_of(d.bearing_err), 2.f) << d.kind;
  }
}

// Low light on the walk (SimOptions::light: the camera's noise 1.5 / sqrt(light) levels): at 0.10
// (noise ~4.7) the colour model still finds the closed door on every frame it did in full light;
// at 0.05 (~6.7, over max_color_noise; without the rule colour found it on 4 of those 15 frames,
// at 0.03 on none) the detector runs depth-only by itself on every frame whose walls it examines,
// says so, reports no closed door, and still finds the open and the ajar door from depth.
TEST(SimDoors, LowLightWalkRunsDepthOnlyBySelf) {
  const Walk lit = walk("doors", 1, 54);
  const Walk dusk = walk("doors", 1, 54, false, 0.10);
  const Walk dark = walk("doors", 1, 54, false, 0.05);
  std::printf(
      "light 1 / 0.10 / 0.05: depth-only frames %d / %d / %d; closed found %d / %d / %d, "
      "open %d / %d / %d, ajar %d / %d / %d\n",
      lit.low_light, dusk.low_light, dark.low_light, lit.doors[0].found, dusk.doors[0].found,
      dark.doors[0].found, lit.doors[1].found, dusk.doors[1].found, dark.doors[1].found,
      lit.doors[2].found, dusk.doors[2].found, dark.doors[2].found);
  EXPECT_EQ(lit.low_light, 0);
  EXPECT_EQ(dusk.low_light, 0);
  EXPECT_EQ(dusk.doors[0].found, lit.doors[0].found);
  EXPECT_GE(dark.low_light, 45);  // of 54: a frame without a wall plane examines none in colour
  EXPECT_EQ(dark.doors[0].found, 0);
  EXPECT_EQ(dark.false_doors, 0);
  EXPECT_EQ(dark.doors[1].found, lit.doors[1].found);
  EXPECT_EQ(dark.doors[2].found, lit.doors[2].found);
}

// The sink RunLoop gives the announcements to: every door it was handed, with the frame.
class DoorSink final : public CueSink {
 public:
  void update(const std::vector<Cue>&, bool) override {}
  void update_hazards(const std::vector<Obstacle>&) override {}
  void announce_door(const Door& door) override { doors.push_back(door); }
  std::vector<Door> doors;
};

struct LoopRun {
  std::vector<Door> announced;
  std::vector<std::size_t> at;  // frames processed when each announcement was made
  int result_count = 0;
};

LoopRun run_loop(DoorAnnouncer::Mode mode, int request_after = -1, int frames = 54) {
  SimOptions o;
  o.frames = frames;
  o.render_stereo = false;
  SimSource src("doors", o);
  RunPipeline::Params pp;
  pp.base = Pipeline::Params::indoor();
  pp.base.detect_doors = true;
  pp.base.announce.mode = mode;
  RunPipeline pipeline(src.calibration(), pp);
  DoorSink sink;
  RunLoop::Params lp;
  lp.max_frames = static_cast<std::size_t>(frames);
  RunLoop loop(lp, pipeline, &sink);
  std::atomic<bool> request{false};
  LoopRun out;
  RunLoop::Hooks hooks;
  hooks.door_request = &request;
  hooks.progress = [&](std::size_t done, std::optional<std::size_t>) {
    while (out.at.size() < sink.doors.size()) out.at.push_back(done);
    if (static_cast<int>(done) == request_after) request.store(true);
  };
  out.result_count = loop.run(src, hooks).doors_announced;
  out.announced = sink.doors;
  return out;
}

// The walk into the open door (straight ahead) with announce.mode path: announced once, when it is
// within the path distance (3 m), and never again on the walk; the closed and the ajar doors, off
// the path (18-25 deg), are not.
TEST(SimDoors, RunLoopAnnouncesTheDoorThePathLeadsIntoOnce) {
  const LoopRun r = run_loop(DoorAnnouncer::Mode::Path);
  for (std::size_t k = 0; k < r.announced.size(); ++k)
    std::printf("path: announced id %d %s at %.2f m %.1f deg after frame %zu\n", r.announced[k].id,
                to_string(r.announced[k].state), r.announced[k].distance_m,
                r.announced[k].bearing_deg, r.at[k]);
  ASSERT_EQ(r.announced.size(), 1u);
  EXPECT_EQ(r.result_count, 1);
  const Door& d = r.announced[0];
  EXPECT_GE(d.id, 1);
  EXPECT_EQ(d.state, DoorState::Open);
  EXPECT_LE(d.distance_m, 3.f);
  EXPECT_NEAR(d.width_m, 1.0f, 0.08f);
  EXPECT_LT(std::abs(d.bearing_deg), 3.f);
}

// On request only: nothing without a request; a request when the closed door is tracked announces
// it, once; the open door the walk then leads into is not announced (no request).
TEST(SimDoors, RunLoopAnnouncesOnRequestOnly) {
  const LoopRun none = run_loop(DoorAnnouncer::Mode::OnRequest);
  EXPECT_TRUE(none.announced.empty());
  const LoopRun asked = run_loop(DoorAnnouncer::Mode::OnRequest, 14);
  for (std::size_t k = 0; k < asked.announced.size(); ++k)
    std::printf("request: announced id %d %s at %.2f m %.1f deg after frame %zu\n",
                asked.announced[k].id, to_string(asked.announced[k].state),
                asked.announced[k].distance_m, asked.announced[k].bearing_deg, asked.at[k]);
  ASSERT_EQ(asked.announced.size(), 1u);
  EXPECT_EQ(asked.announced[0].state, DoorState::Closed);
  EXPECT_LT(asked.announced[0].bearing_deg, -15.f);
  EXPECT_EQ(asked.at[0], 15u);  // answered by the next processed frame
}

}  // namespace
}  // namespace trav
