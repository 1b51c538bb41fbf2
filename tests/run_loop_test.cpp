// trav::RunLoop used directly, as a firmware build would (no app code): playback and live through
// the same loop write the same frames.jsonl keys (with "scenario"), the same recording files, sound
// through a CueSink, and the live ScenarioSelector switches once, at the door, on a sim-live: walk
// from the office into a sunlit street.
#include "traversable/run_loop.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "sanitizer_build.hpp"
#include "traversable/errors.hpp"
#include "traversable/frame_set_source.hpp"
#include "traversable/run_outputs.hpp"
#include "traversable/run_pipeline.hpp"
#include "traversable/source_registry.hpp"

namespace fs = std::filesystem;
using trav::RunLoop;
using trav::RunPipeline;

namespace {

// A folder of its own per test (parallel ctest runs must not clash), removed at the end.
class TempDir {
 public:
  explicit TempDir(const std::string& name)
      : path_(fs::temp_directory_path() /
              ("trav_run_loop_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  fs::path operator/(const std::string& s) const { return path_ / s; }

 private:
  fs::path path_;
};

std::vector<nlohmann::ordered_json> read_records(const fs::path& jsonl) {
  std::vector<nlohmann::ordered_json> out;
  std::ifstream in(jsonl);
  std::string line;
  while (std::getline(in, line)) out.push_back(nlohmann::ordered_json::parse(line));
  return out;
}

std::vector<std::string> keys_of(const nlohmann::ordered_json& j) {
  std::vector<std::string> k;
  for (auto it = j.begin(); it != j.end(); ++it) k.push_back(it.key());
  return k;
}

// A CueSink that counts what the loop gave it.
class CountingSink final : public trav::CueSink {
 public:
  void start() override { ++starts; }
  void stop() override { ++stops; }
  void update(const std::vector<trav::Cue>& cues, bool no_data) override {
    ++updates;
    last_cues = cues.size();
    if (no_data) ++no_data_updates;
  }
  void update_hazards(const std::vector<trav::Obstacle>&) override { ++hazard_updates; }
  void advance(double seconds) override { advanced_s += seconds; }
  int starts = 0, stops = 0, updates = 0, no_data_updates = 0, hazard_updates = 0;
  std::size_t last_cues = 0;
  double advanced_s = 0.0;
};

// The pipeline trav-run uses for --preset auto: indoor base, the selector choosing the
// environment, the mode fixed to structure.
RunPipeline::Params auto_preset(const trav::Calibration& calib) {
  RunPipeline::Params p;
  p.base = trav::Pipeline::Params::indoor();
  p.auto_preset = true;
  p.hints = trav::ScenarioSelector::Hints::from_calibration(calib);
  p.hints.mode = "structure";
  return p;
}

// Sensors of a live URI, opened once and handed to the runner (no reopen).
struct Live {
  trav::SourceRegistry::LiveSensors sensors;
  trav::Timestamp start = 0;
  trav::LiveRunner::SensorFactory factory() {
    return [this]() {
      start = trav::steady_now() + 50'000'000;
      return sensors.open(start);
    };
  }
};

RunLoop::Params live_params(double seconds) {
  RunLoop::Params p;
  p.seconds = seconds;
  p.reopen = false;
  return p;
}

// The walk out of the door while live: sim-live:office+school_road in sunlight, `loop` frames and
// `options` (more URI options), run through RunLoop with --preset auto (and --mode auto when
// `auto_mode`) for `seconds` into dir/out.
struct DoorWalk {
  std::vector<nlohmann::ordered_json> records;  // frames.jsonl
  double start_s = 0;                           // the sources' time zero
  int switches = 0;                             // RunOutputs::scenario_switches()
  bool hints_unknown = false;                   // the registry claimed no environment
};
DoorWalk walk_out_of_the_door(const TempDir& dir, int loop_frames, const std::string& options,
                              double seconds, bool auto_mode = false) {
  const trav::SourceRegistry reg = trav::SourceRegistry::core();
  Live live{reg.open_live("sim-live:office+school_road?sun=1&loop=" + std::to_string(loop_frames) +
                          options)};
  DoorWalk w;
  w.hints_unknown = live.sensors.hints.environment == trav::ScenarioHints::Environment::Unknown;
  RunPipeline::Params pp = auto_preset(live.sensors.calibration);
  pp.auto_mode = auto_mode;
  if (auto_mode) pp.hints.mode.clear();  // not fixed: the selector's (as trav-run --mode auto)
  RunPipeline pipe(live.sensors.calibration, pp);
  RunLoop::Params lp = live_params(seconds);
  lp.outputs.dir = (dir / "out").string();
  RunLoop loop(lp, pipe);
  const RunLoop::Result res =
      loop.run_live("sim-live:office+school_road", live.sensors.sync, live.factory());
  EXPECT_TRUE(res.output_error.empty()) << res.output_error;
  w.records = read_records(dir / "out" / "frames.jsonl");
  w.start_s = trav::to_seconds(live.start);
  w.switches = loop.outputs().scenario_switches();
  return w;
}

}  // namespace

// Playback: every frame processed, written and sounded once; the audio timeline follows the
// stamps (the simulator's 30 fps: 1/30 s per frame).
TEST(RunLoop, PlaybackWritesSoundsAndCountsEveryFrame) {
  TempDir dir("playback");
  const trav::SourceRegistry reg = trav::SourceRegistry::core();
  std::unique_ptr<trav::FrameSetSource> src = reg.open_playback("sim:office?frames=6");
  RunPipeline::Params pp;
  pp.base = trav::Pipeline::Params::indoor();
  RunPipeline pipeline(src->calibration(), pp);
  CountingSink sink;
  RunLoop::Params lp;
  lp.outputs.dir = (dir / "out").string();
  lp.max_frames = 5;
  std::vector<std::size_t> progress;
  RunLoop::Hooks hooks;
  hooks.progress = [&](std::size_t done, std::optional<std::size_t> total) {
    progress.push_back(done);
    EXPECT_EQ(total, std::optional<std::size_t>(5));
  };
  RunLoop loop(lp, pipeline, &sink);
  const RunLoop::Result res = loop.run(*src, hooks);
  EXPECT_EQ(res.frames, 5u);
  EXPECT_FALSE(res.live.has_value());
  EXPECT_EQ(progress, (std::vector<std::size_t>{1, 2, 3, 4, 5}));
  EXPECT_EQ(sink.starts, 1);
  EXPECT_EQ(sink.stops, 1);
  EXPECT_EQ(sink.updates, 5);
  EXPECT_EQ(sink.hazard_updates, 5);
  EXPECT_EQ(sink.no_data_updates, 0);
  EXPECT_EQ(sink.last_cues, 5u);
  EXPECT_NEAR(sink.advanced_s, 5.0 / 30.0, 1e-6);
  const auto recs = read_records(dir / "out" / "frames.jsonl");
  ASSERT_EQ(recs.size(), 5u);
  EXPECT_EQ(recs[0].count("scenario"), 0u);  // a fixed pipeline: no selector, no key
  for (const auto& r : recs)
    EXPECT_TRUE(fs::exists(dir / "out" / "masks" / (r["stamp"].get<std::string>() + ".png")));
  EXPECT_TRUE(fs::exists(dir / "out" / "params.yaml"));
  const nlohmann::json summary = nlohmann::json::parse(std::ifstream(dir / "out" / "summary.json"));
  EXPECT_EQ(summary["run"]["frames"], 5);
  EXPECT_EQ(summary["source"], "sim:office");
  EXPECT_EQ(loop.outputs().stats().ok_frames(), 5);
  EXPECT_THAT(loop.outputs().truth_text(), ::testing::HasSubstr("ground truth: detection rate"));
}

TEST(RunLoop, BadParamsAreNamed) {
  const trav::SourceRegistry reg = trav::SourceRegistry::core();
  std::unique_ptr<trav::FrameSetSource> src = reg.open_playback("sim:office?frames=2");
  RunPipeline::Params pp;
  RunPipeline pipeline(src->calibration(), pp);
  RunLoop::Params bad;
  bad.seconds = -1;
  bad.live.reopen_max_attempts = -2;
  try {
    RunLoop loop(bad, pipeline);
    FAIL() << "bad Params accepted";
  } catch (const trav::ConfigError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("RunLoop::Params::seconds = -1"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr("reopen_max_attempts = -2"));
  }
  // --preset auto without a fixed mode is refused (the selector would choose it silently).
  RunPipeline::Params no_mode;
  no_mode.auto_preset = true;
  EXPECT_THROW(RunPipeline(src->calibration(), no_mode), trav::ConfigError);
  const RunLoop::Params defaults;
  RunLoop loop(defaults, pipeline);
  EXPECT_THROW(loop.run_live("x", trav::SensorSync::Params{}, {}), trav::ConfigError);
}

// The same loop offline (sim:office) and live (sim-live:office, LiveRunner's threads) writes the
// same frames.jsonl keys in the same order, "scenario" included (the ScenarioSelector runs in
// both), and the same summary keys.
TEST(RunLoop, OfflineAndLiveWriteTheSameRecordKeysWithScenario) {
  TempDir dir("keys");
  const trav::SourceRegistry reg = trav::SourceRegistry::core();
  std::unique_ptr<trav::FrameSetSource> src = reg.open_playback("sim:office?frames=3");
  RunPipeline off_pipe(src->calibration(), auto_preset(src->calibration()));
  RunLoop::Params op;
  op.outputs.dir = (dir / "off").string();
  RunLoop off(op, off_pipe);
  off.run(*src);

  Live live{reg.open_live("sim-live:office?loop=3")};
  RunPipeline live_pipe(live.sensors.calibration, auto_preset(live.sensors.calibration));
  RunLoop::Params lp = live_params(1.5);
  lp.outputs.dir = (dir / "live").string();
  RunLoop on(lp, live_pipe);
  const RunLoop::Result res = on.run_live("sim-live:office", live.sensors.sync, live.factory());
  ASSERT_TRUE(res.live.has_value());
  EXPECT_TRUE(res.output_error.empty()) << res.output_error;
  // 1.5 s at 30 fps: ~40 frames in release; a sanitizer build at ~80 ms of CPU a frame processed 9
  // at load 5 (the keys need only one ok frame, checked below).
  EXPECT_GE(res.frames, trav::test::kSanitizerBuild ? 3u : 10u);

  const auto off_recs = read_records(dir / "off" / "frames.jsonl");
  const auto live_recs = read_records(dir / "live" / "frames.jsonl");
  ASSERT_EQ(off_recs.size(), 3u);
  ASSERT_EQ(live_recs.size(), res.frames);
  const auto first_ok = [](const std::vector<nlohmann::ordered_json>& v) {
    for (const auto& r : v)
      if (r["status"] == "ok") return r;
    return nlohmann::ordered_json();
  };
  const nlohmann::ordered_json a = first_ok(off_recs), b = first_ok(live_recs);
  ASSERT_FALSE(a.is_null());
  ASSERT_FALSE(b.is_null());
  EXPECT_EQ(keys_of(a), keys_of(b));
  EXPECT_EQ(keys_of(a).back(), "scenario");
  EXPECT_EQ(keys_of(a["scenario"]), (std::vector<std::string>{"env", "light", "mode", "why"}));
  EXPECT_EQ(b["scenario"]["env"], "indoor");
  EXPECT_EQ(b["scenario"]["mode"], "structure");
  for (const auto& r : live_recs) EXPECT_EQ(r.count("scenario"), 1u);
  const auto summary = [&](const char* sub) {
    return nlohmann::ordered_json::parse(std::ifstream(dir / sub / "summary.json"));
  };
  // The same keys but the scores: the live twin carries no truth (SimLiveRig).
  nlohmann::ordered_json off_summary = summary("off");
  EXPECT_EQ(off_summary.count("evaluation"), 1u);
  off_summary.erase("evaluation");
  off_summary.erase("scan_evaluation");
  off_summary.erase("cue_evaluation");
  EXPECT_EQ(keys_of(off_summary), keys_of(summary("live")));
  EXPECT_EQ(keys_of(summary("off")["run"]), keys_of(summary("live")["run"]));
  EXPECT_EQ(summary("live")["scenario"]["switches"], 0);
}

// A recording made by the loop offline (RecordingWriter on the loop's thread) and live (the
// LiveRecorder behind LiveRunner) has the same files: the same top-level files (dropped.txt
// included: both list what was read but not recorded), the same per-frame folders with one PNG per
// frame and stream, and both play back as rec:. gt/ is there only when the frames carry truth (the
// offline simulator does, the live twin does not), so it is left out of the comparison.
TEST(RunLoop, OfflineAndLiveRecordingsHaveTheSameFiles) {
  TempDir dir("record");
  const trav::SourceRegistry reg = trav::SourceRegistry::core();
  std::unique_ptr<trav::FrameSetSource> src = reg.open_playback("sim:office?frames=4");
  RunPipeline::Params pp;
  RunPipeline off_pipe(src->calibration(), pp);
  RunLoop::Params op;
  op.record_dir = (dir / "rec_off").string();
  RunLoop off(op, off_pipe);
  off.run(*src);

  Live live{reg.open_live("sim-live:office?loop=4")};
  RunPipeline live_pipe(live.sensors.calibration, pp);
  RunLoop::Params lp = live_params(1.0);
  lp.record_dir = (dir / "rec_live").string();
  // A queue that holds the whole second (30 frame sets): this test compares the recordings'
  // layout, not the writer's speed (live_recorder_test, LiveSoak), and with the default 16 a
  // writer starved at load 10 dropped 2 frames (dropped.txt then appears in the live recording).
  lp.live.record.queue_capacity = 64;
  RunLoop on(lp, live_pipe);
  const RunLoop::Result res = on.run_live("sim-live:office", live.sensors.sync, live.factory());
  ASSERT_TRUE(res.live->recording);
  EXPECT_EQ(res.live->recorder.dropped, 0u);
  EXPECT_GE(res.live->recorder.written, 10u);

  // Layout: top-level names, and per folder the extensions of its files with how many there are
  // per written frame (1 each: one image per frame and stream).
  const auto layout = [](const fs::path& root, std::size_t& frames) {
    std::map<std::string, std::set<std::string>> l;
    frames = 0;
    for (const auto& e : fs::directory_iterator(root)) {
      const std::string name = e.path().filename().string();
      if (!e.is_directory()) {
        l["."].insert(name);
        continue;
      }
      if (name == "gt") continue;
      std::size_t n = 0;
      for (const auto& f : fs::directory_iterator(e.path())) {
        l[name].insert(f.path().extension().string());
        ++n;
      }
      frames = std::max(frames, n);
    }
    return l;
  };
  std::size_t n_off = 0, n_live = 0;
  const auto l_off = layout(dir / "rec_off", n_off);
  const auto l_live = layout(dir / "rec_live", n_live);
  EXPECT_EQ(l_off, l_live);
  EXPECT_EQ(n_off, 4u);
  EXPECT_EQ(n_live, res.live->recorder.written);
  EXPECT_EQ(l_off.at("rgb"), std::set<std::string>{".png"});
  EXPECT_EQ(l_off.at("depth"), std::set<std::string>{".png"});
  EXPECT_EQ(l_off.at("."), (std::set<std::string>{"calib.yaml", "depth.txt", "dropped.txt",
                                                  "imu.txt", "rgb.txt"}));
  for (const char* sub : {"rec_off", "rec_live"}) {
    std::unique_ptr<trav::FrameSetSource> rec = reg.open_playback("rec:" + (dir / sub).string());
    trav::FrameSet f;
    ASSERT_EQ(rec->grab(f), trav::FrameSetSource::Grab::Ok) << sub;
    EXPECT_FALSE(f.color.empty());
    EXPECT_FALSE(f.depth.empty());
  }
}

// Issue 11 §3 live: walking out of a door while live (sim-live:office+school_road, the street in
// sunlight that drowns the structured light). The ScenarioSelector runs on LiveRunner's pipeline
// thread: exactly one switch, indoor -> outdoor, within 1 s after the door (the smoothing lag is
// 0.84 s for a step to 0.8 evidence) and never before it; the default hysteresis holds any other
// change for 3 s (ScenarioSelector::Params::min_switch_interval_s).
TEST(RunLoop, LiveScenarioSwitchesOnceAtTheDoor) {
  TempDir dir("door");
  constexpr int kLoop = 150;  // 5 s at 30 fps: office 0-2.5 s, street 2.5-5 s
  // 4.5 s: ends before the loop wraps back to the office.
  const DoorWalk walk = walk_out_of_the_door(dir, kLoop, "", 4.5);
  EXPECT_TRUE(walk.hints_unknown);
  const auto& recs = walk.records;
  ASSERT_GE(recs.size(), 60u);
  const double period_s = 1.0 / 30.0;
  const double start_s = walk.start_s;
  int switches = 0, switched_at = -1;
  std::string prev;
  for (const auto& r : recs) {
    const double t = std::stod(r["stamp"].get<std::string>()) - start_s;
    const int clip = static_cast<int>(std::lround(t / period_s));
    ASSERT_LT(clip, kLoop) << "the run reached the loop's end";
    const std::string env = r["scenario"]["env"];
    if (!prev.empty() && env != prev) {
      ++switches;
      switched_at = clip;
    }
    if (clip < kLoop / 2) {
      EXPECT_EQ(env, "indoor") << "frame " << clip << ": " << r["scenario"];
    }
    prev = env;
  }
  EXPECT_EQ(switches, 1);
  EXPECT_EQ(prev, "outdoor");
  EXPECT_GE(switched_at, kLoop / 2);
  EXPECT_LE(switched_at, kLoop / 2 + 30);
  std::printf("door at frame %d, live switch at frame %d (%zu frames processed)\n", kLoop / 2,
              switched_at, recs.size());
  EXPECT_EQ(walk.switches, 1);
  const nlohmann::json summary = nlohmann::json::parse(std::ifstream(dir / "out" / "summary.json"));
  EXPECT_EQ(summary["scenario"]["switches"], 1);
  EXPECT_EQ(summary["scenario"]["env"], "outdoor");
}

// --mode auto while live (issue 11 §3): the rig with its stereo camera (sim-live ?stereo=1) walks
// out of the door into sunlight. Table II: indoors both depth sources work (dual), outdoors the
// projected light drowns (passive stereo). Every frame's mode is one the rig can run; the mode
// switches once, after the door, and the depth of the outdoor frames comes from the pair.
TEST(RunLoop, LiveAutoModeGoesFromDualToStereoAtTheDoor) {
  TempDir dir("automode");
  // 5 s at 30 fps: office 0-2.5 s, street 2.5-5 s (2 s under the sanitizers: the loop with its
  // stereo pairs is rendered before the run, ~4x slower there).
  constexpr int kLoop = trav::test::frames_for_build(150, 60);
  const DoorWalk walk = walk_out_of_the_door(dir, kLoop, "&stereo=1", kLoop * 0.03, true);
  const auto& recs = walk.records;
  // Dual and stereo frames cost ~35 ms of CPU each in release (docs/performance.md), ~10x that
  // under the sanitizers: the driver drops what the pipeline cannot take, so a sanitizer build
  // sees a handful of frames and checks only what every frame must satisfy.
  ASSERT_GE(recs.size(), trav::test::kSanitizerBuild ? 3u : 30u);
  const double period_s = 1.0 / 30.0;
  int switches = 0, switched_at = -1, stereo_ok = 0, indoor_dual = 0;
  std::string prev;
  for (const auto& r : recs) {
    const double t = std::stod(r["stamp"].get<std::string>()) - walk.start_s;
    const int clip = static_cast<int>(std::lround(t / period_s));
    ASSERT_LT(clip, kLoop) << "the run reached the loop's end";
    const std::string mode = r["scenario"]["mode"];
    EXPECT_TRUE(mode == "dual" || mode == "stereo") << "frame " << clip << ": " << r["scenario"];
    if (!prev.empty() && mode != prev) {
      ++switches;
      switched_at = clip;
    }
    prev = mode;
    if (clip < kLoop / 2) {
      EXPECT_EQ(mode, "dual") << "frame " << clip << ": " << r["scenario"];
      indoor_dual += mode == "dual";
    }
    if (mode == "stereo" && r["status"] == "ok") {
      ++stereo_ok;
      // The depth the stages used is the pair's (frames.jsonl "density": pixels per source).
      ASSERT_TRUE(r.contains("density")) << "frame " << clip;
      EXPECT_GT(r["density"]["stereo"].get<double>(), 0.3) << "frame " << clip;
    }
  }
  std::printf(
      "live --mode auto: %zu frames, %d indoors in dual, switch at frame %d (door at %d), "
      "%d ok in stereo\n",
      recs.size(), indoor_dual, switched_at, kLoop / 2, stereo_ok);
  EXPECT_LE(switches, 1);
  if (trav::test::kSanitizerBuild) return;
  EXPECT_EQ(switches, 1);
  EXPECT_EQ(prev, "stereo");
  EXPECT_GE(switched_at, kLoop / 2);
  EXPECT_LE(switched_at, kLoop / 2 + 30);
  EXPECT_GE(indoor_dual, 10);
  EXPECT_GE(stereo_ok, 5);
}

// Issue 11 §6: the structured-light projector fails in the middle of a live run, across the
// scenario switch of the walk out of the door (sim-live:office+school_road, projector off
// 1.0-2.0 s, door at 1.5 s): every frame whose depth came without the projector has a status that
// says so and every cue Unknown -- never a ground from the missing depth, never the last Ok
// answer -- the selector switches at most once and never before the failure, and the run goes on
// to its end.
TEST(RunLoop, LiveProjectorFailureAcrossTheDoorIsUnknownNeverGround) {
  TempDir dir("projector");
  constexpr int kLoop = 90;  // 3 s at 30 fps: office 0-1.5 s, street 1.5-3 s
  constexpr double kOff = 1.0, kOn = 2.0;
  // 2.9 s: ends before the loop wraps back to the office.
  const DoorWalk walk = walk_out_of_the_door(dir, kLoop, "&projector_off=1&projector_on=2", 2.9);
  const auto& recs = walk.records;
  ASSERT_GE(recs.size(), 40u);
  const double start_s = walk.start_s;
  int blind = 0, ok_before = 0, switches = 0;
  double switched_s = -1, last_s = 0;
  std::map<std::string, int> blind_status;
  std::string prev;
  for (const auto& r : recs) {
    // The frame's capture time in the loop: its depth came without the projector in [kOff, kOn).
    const double t = std::stod(r["stamp"].get<std::string>()) - start_s;
    last_s = t;
    const std::string status = r["status"];
    const std::string env = r["scenario"]["env"];
    if (!prev.empty() && env != prev) {
      ++switches;
      switched_s = t;
    }
    prev = env;
    if (t < kOff - 0.05 && status == "ok") ++ok_before;
    if (t < kOff + 0.01 || t >= kOn - 0.01) continue;
    ++blind;
    ++blind_status[status];
    EXPECT_NE(status, "ok") << "frame at " << t << " s";
    EXPECT_TRUE(r.contains("reason")) << "frame at " << t << " s: " << status;
    for (const auto& c : r["cues"]) EXPECT_EQ(c["state"], "unknown") << "frame at " << t << " s";
  }
  std::printf("projector off %.1f-%.1f s: %d frames, statuses:", kOff, kOn, blind);
  for (const auto& [k, n] : blind_status) std::printf(" %s %d", k.c_str(), n);
  std::printf("; %d ok frames before; %d switch(es), at %.2f s; last frame %.2f s\n", ok_before,
              switches, switched_s, last_s);
  EXPECT_GE(blind, 10);     // the failure was seen (30 fps for 1 s, less what a busy core drops)
  EXPECT_GE(ok_before, 5);  // and the ground was found before it
  EXPECT_LE(switches, 1);
  if (switches == 1) {
    EXPECT_GE(switched_s, kOff);
  }
  EXPECT_GT(last_s, kOn + 0.5);  // the run went on past the failure
  EXPECT_LT(last_s, kLoop / 30.0);
}
