// Soak (issue 14 §5): the live run path on the simulator's live twins for minutes (CI) or an hour
// (by hand), with a seeded random schedule of faults (camera stall, unplug/replug with reopening,
// IMU loss, bursts of late frames) and a live recording. Asserted:
//  - no growth: resident memory (RSS) and per-frame pipeline CPU time of the last window against
//    the first window after the warm-up, and the latency median against a growing backlog;
//  - every camera fault heard as documented (docs/live_run.md): *no data* at the audio hook within
//    kNoDataHookBudgetMs of the fault, kept until the fault ends, back (all Unknown) after it;
//    every frame captured 0.1 s or more into an IMU loss has no Ok cue;
//  - the recording complete: every captured colour frame is in rgb.txt or listed in dropped.txt,
//    exactly once.
// Printed: a table per window (RSS, latency percentiles, CPU per frame, faults) for
// docs/live_run.md. Duration: TRAV_SOAK_SECONDS (default 120; 60 under sanitizers), window
// TRAV_SOAK_WINDOW_S (default 30; 60 for runs of 10 minutes or more), seed TRAV_SOAK_SEED (default
// 14).
//   TRAV_SOAK_SECONDS=3600 build/release/tests/live_soak_test
#include <gtest/gtest.h>
#include <malloc.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "sanitizer_build.hpp"
#include "traversable/errors.hpp"
#include "traversable/live_run.hpp"
#include "traversable/sim_live.hpp"

namespace {

using namespace std::chrono_literals;
using trav::SimLiveFault;
using trav::Timestamp;

// Unplug -> *no data* at the audio hook. trav-run's audio path (LiveAudio woken by the change,
// the device's queue dropped, AudioRenderer's latency, OpenAL's mixing period) is held to 61 ms
// and measured at 14-42 ms on a device (LiveAudioDeathTest in audio_renderer_test), so the 200 ms
// promise leaves 139 ms here.
constexpr double kNoDataHookBudgetMs = 135.0;

double env_or(const char* name, double fallback) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0') return fallback;
  return std::strtod(v, nullptr);
}

double rss_mb() {
  std::ifstream f("/proc/self/statm");
  long size = 0, resident = 0;
  f >> size >> resident;
  return static_cast<double>(resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) /
         (1024.0 * 1024.0);
}

Timestamp thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<Timestamp>(ts.tv_sec) * trav::kNanosPerSecond + ts.tv_nsec;
}

// "1234.567890123 ..." -> microseconds (the recording lists stamps with 6 or 9 decimals).
bool parse_us(const std::string& line, long long& us) {
  if (line.empty() || line[0] == '#') return false;
  const std::size_t dot = line.find('.');
  const std::size_t end = line.find_first_of(" \t");
  if (dot == std::string::npos || (end != std::string::npos && dot > end)) return false;
  const long long sec = std::stoll(line.substr(0, dot));
  std::string frac = line.substr(dot + 1, (end == std::string::npos ? line.size() : end) - dot - 1);
  frac = (frac + "000000").substr(0, 6);
  us = sec * 1000000 + std::stoll(frac);
  return true;
}

// Every colour stamp a source delivered (the frames "captured"), for the recording check.
struct Captured {
  std::mutex mutex;
  std::vector<Timestamp> stamps;  // resized up front (no growth), `n` used
  std::size_t n = 0;
  std::uint64_t overflow = 0;
  void add(Timestamp t) {
    std::lock_guard<std::mutex> lock(mutex);
    if (n < stamps.size()) {
      stamps[n++] = t;
    } else {
      ++overflow;
    }
  }
};

class CountingImage final : public trav::ImageStreamSource {
 public:
  CountingImage(std::unique_ptr<trav::ImageStreamSource> inner, Captured& captured)
      : inner_(std::move(inner)), captured_(captured) {}
  trav::StreamKind kind() const override { return inner_->kind(); }
  cv::Size frame_size() const override { return inner_->frame_size(); }
  std::string describe() const override { return inner_->describe(); }

 protected:
  trav::SourceStatus do_grab(trav::StreamFrame& out, std::chrono::nanoseconds timeout) override {
    const trav::SourceStatus s = inner_->grab(out, timeout);
    if (s == trav::SourceStatus::Ok) captured_.add(out.stamp);
    if (s == trav::SourceStatus::Error || s == trav::SourceStatus::Gone)
      set_error(inner_->last_error());
    return s;
  }

 private:
  std::unique_ptr<trav::ImageStreamSource> inner_;
  Captured& captured_;
};

struct Transition {
  Timestamp at = 0;
  bool on = false;           // switched to no data
  bool all_unknown = false;  // (off) the call's cues were all Unknown
};

// What the hooks see; every list is sized before the run.
struct Observed {
  std::mutex mutex;
  bool no_data = true;
  bool last_any_ok = false;
  std::vector<Transition> transitions;
  std::size_t n_transitions = 0;
  std::vector<Timestamp> ok_stamps;  // capture stamps of the frames heard with an Ok cue
  std::size_t n_ok = 0;
  // The current window's per-frame latency (capture -> after the audio hook) and pipeline CPU.
  std::vector<double> lat, cpu;
  std::size_t n_win = 0;
  std::uint64_t frames = 0;
  Timestamp last_cpu = 0;
  bool have_cpu = false;
  std::uint64_t imu_checked = 0, imu_violations = 0;
};

struct WindowRow {
  double t1_s = 0, rss_max = 0, rss_end = 0;
  std::size_t frames = 0;
  double p50 = 0, p95 = 0, p99 = 0, max = 0, cpu50 = 0;
  int faults = 0;
};

TEST(LiveSoak, RandomFaultsNoGrowthEveryFaultHeardRecordingComplete) {
  // 2 minutes; 1 minute in a sanitizer build, which judges memory errors and the recording over
  // the faults (the first window has one of each kind) and skips the growth and timing checks below
  // (the test runs alone: another minute there kept CI's other core idle).
  const double seconds = std::clamp(
      env_or("TRAV_SOAK_SECONDS", trav::test::kSanitizerBuild ? 60.0 : 120.0), 40.0, 86400.0);
  // Whole windows only: the run is cut into n equal windows of about the asked length.
  const double asked_window_s =
      std::clamp(env_or("TRAV_SOAK_WINDOW_S", seconds >= 600.0 ? 60.0 : 30.0), 10.0, seconds / 3.0);
  const auto n_windows =
      static_cast<std::size_t>(std::max(3.0, std::round(seconds / asked_window_s)));
  const double window_s = seconds / static_cast<double>(n_windows);
  const auto seed = static_cast<std::uint64_t>(env_or("TRAV_SOAK_SEED", 14.0));
  // glibc raises its mmap threshold (up to 32 MB) after the first large free, so image buffers
  // freed by a reopened driver or the recorder's PNG encoder then stay in the heap and RSS wanders
  // by +-10 MB between windows (measured). A fixed threshold hands every buffer >= 128 kB back to
  // the system on free: RSS then follows live memory, which is what a leak grows.
  if (env_or("TRAV_SOAK_DEFAULT_MALLOC", 0.0) == 0.0) mallopt(M_MMAP_THRESHOLD, 128 * 1024);

  trav::SimLiveRig::Params rp;
  rp.scene = "office";
  rp.loop_frames = 12;
  const trav::SimLiveRig rig(rp);
  const double fps = rig.params().sim.fps;

  // The first window (warm-up, not compared) has one fault of each kind, so that whatever is
  // allocated once per kind (a reopened driver's rings, a recorder drop list) is in the baseline;
  // random faults follow.
  trav::SimLiveFaults faults;
  faults.schedule = {{SimLiveFault::Kind::CameraStall, 2.0, 0.8, 0},
                     {SimLiveFault::Kind::CameraGone, 6.0, 1.2, 0},
                     {SimLiveFault::Kind::ImuStall, 11.0, 1.0, 0},
                     {SimLiveFault::Kind::Burst, 15.0, 0.0, 8}};
  const trav::SimLiveFaults random = trav::SimLiveFaults::random(seed, seconds - 3.0, window_s);
  faults.schedule.insert(faults.schedule.end(), random.schedule.begin(), random.schedule.end());

  const std::size_t max_frames = static_cast<std::size_t>((seconds + 5.0) * fps) + 100;
  Captured captured;
  captured.stamps.assign(max_frames, 0);
  Observed obs;
  obs.transitions.assign(20000, {});
  obs.ok_stamps.assign(max_frames, 0);
  const std::size_t win_cap = static_cast<std::size_t>(window_s * fps * 2) + 100;
  obs.lat.assign(win_cap, 0.0);
  obs.cpu.assign(win_cap, 0.0);

  // IMU-loss windows where no Ok cue may be heard: [at + 0.1 s, end).
  std::vector<std::pair<double, double>> imu_windows;
  for (const SimLiveFault& q : faults.schedule) {
    if (q.kind == SimLiveFault::Kind::ImuStall)
      imu_windows.emplace_back(q.at_s + 0.1, q.end_s(fps));
  }

  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("trav_soak_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);

  trav::Pipeline pipeline(rig.calibration(), trav::Pipeline::Params::indoor());
  const Timestamp start = trav::steady_now() + 200'000'000;
  bool first_open = true;
  trav::LiveRunner::SensorFactory open = [&]() -> trav::SensorSet {
    trav::SensorSet s = first_open ? rig.open(start, faults) : rig.reopen(start, faults);
    first_open = false;
    s.color = std::make_unique<CountingImage>(std::move(s.color), captured);
    return s;
  };
  trav::LiveRunner::AudioHook audio = [&obs](const std::vector<trav::Cue>& cues, bool no_data) {
    const Timestamp now = trav::steady_now();
    bool any_ok = false, all_unknown = true;
    for (const trav::Cue& c : cues) {
      any_ok = any_ok || c.state == trav::CueState::Ok;
      all_unknown = all_unknown && c.state == trav::CueState::Unknown;
    }
    std::lock_guard<std::mutex> lock(obs.mutex);
    obs.last_any_ok = !no_data && any_ok;
    if (no_data != obs.no_data && obs.n_transitions < obs.transitions.size()) {
      obs.transitions[obs.n_transitions++] = {now, no_data, all_unknown};
    }
    obs.no_data = no_data;
  };
  trav::LiveRunner::ResultHook result = [&](const trav::FrameSet& fs,
                                            const trav::Pipeline::FrameResult&) {
    const Timestamp now = trav::steady_now();
    const Timestamp cpu_now = thread_cpu_ns();
    const double t_s = trav::to_seconds(fs.stamp - start);
    bool in_imu_loss = false;
    for (const auto& [a, b] : imu_windows) in_imu_loss = in_imu_loss || (t_s >= a && t_s < b);
    std::lock_guard<std::mutex> lock(obs.mutex);
    ++obs.frames;
    if (obs.last_any_ok && obs.n_ok < obs.ok_stamps.size()) obs.ok_stamps[obs.n_ok++] = fs.stamp;
    if (in_imu_loss) {
      ++obs.imu_checked;
      if (obs.last_any_ok) ++obs.imu_violations;
    }
    if (obs.n_win < obs.lat.size()) {
      obs.lat[obs.n_win] = static_cast<double>(now - fs.stamp) * 1e-6;
      // The pipeline thread does nothing but frames: its CPU time between two frames' hooks is
      // the latter frame's (pipeline + audio hook).
      obs.cpu[obs.n_win] = obs.have_cpu ? static_cast<double>(cpu_now - obs.last_cpu) * 1e-6 : 0.0;
      ++obs.n_win;
    }
    obs.last_cpu = cpu_now;
    obs.have_cpu = true;
  };

  trav::LiveRunner::Params params;
  params.max_samples = 1;  // the runner's own latency lists stay small; the hooks measure
  params.record_dir = dir.string();
  trav::LiveRunner runner(params, pipeline, rig.sync_params(), open, audio, result);

  std::printf(
      "[soak] %.0f s, windows of %.0f s, seed %llu, %zu faults scheduled, recording to %s\n",
      seconds, window_s, static_cast<unsigned long long>(seed), faults.schedule.size(),
      dir.c_str());
  std::fflush(stdout);

  std::exception_ptr error;
  std::thread run_thread([&] {
    try {
      runner.run(std::chrono::nanoseconds(trav::from_seconds(seconds)) +
                 std::chrono::nanoseconds(start - trav::steady_now()));
    } catch (...) {
      error = std::current_exception();
    }
  });

  // Every second: RSS, and the written images are deleted (1.5 MB a frame at 30 fps would fill
  // the disk in an hour; rgb.txt, depth.txt and dropped.txt are kept and checked). At each window
  // end: the window's row.
  std::vector<WindowRow> rows;
  std::vector<double> lat, cpu;
  lat.reserve(win_cap);
  cpu.reserve(win_cap);
  WindowRow row;
  double next_window = std::min(window_s, seconds);
  std::size_t fault_cursor = 0;
  for (;;) {
    std::this_thread::sleep_for(1s);
    const double t = trav::to_seconds(trav::steady_now() - start);
    const double rss = rss_mb();
    row.rss_max = std::max(row.rss_max, rss);
    for (const char* sub : {"rgb", "depth"}) {
      std::error_code ec;
      for (const auto& e : std::filesystem::directory_iterator(dir / sub, ec)) {
        std::error_code ec2;
        std::filesystem::remove(e.path(), ec2);
      }
    }
    if (rows.size() < n_windows && t >= next_window - 0.5) {
      {
        std::lock_guard<std::mutex> lock(obs.mutex);
        lat.assign(obs.lat.begin(), obs.lat.begin() + static_cast<std::ptrdiff_t>(obs.n_win));
        cpu.assign(obs.cpu.begin(), obs.cpu.begin() + static_cast<std::ptrdiff_t>(obs.n_win));
        obs.n_win = 0;
      }
      row.t1_s = std::min(t, seconds);
      row.rss_end = rss;
      row.frames = lat.size();
      row.p50 = trav::quantile(lat, 0.5);
      row.p95 = trav::quantile(lat, 0.95);
      row.p99 = trav::quantile(lat, 0.99);
      row.max = trav::quantile(lat, 1.0);
      row.cpu50 = trav::quantile(cpu, 0.5);
      while (fault_cursor < faults.schedule.size() &&
             faults.schedule[fault_cursor].at_s < row.t1_s) {
        ++row.faults;
        ++fault_cursor;
      }
      rows.push_back(row);
      std::printf(
          "[soak] window to %6.0f s: RSS %.1f MB (max %.1f), %zu frames, latency p50 %.1f "
          "p95 %.1f p99 %.1f max %.1f ms, CPU/frame p50 %.2f ms, %d faults\n",
          row.t1_s, row.rss_end, row.rss_max, row.frames, row.p50, row.p95, row.p99, row.max,
          row.cpu50, row.faults);
      std::fflush(stdout);
      row = WindowRow{};
      next_window = std::min(next_window + window_s, seconds);
    }
    if (t >= seconds + 1.0) break;
  }
  run_thread.join();
  if (error) std::rethrow_exception(error);
  const trav::LiveRunner::Report r = runner.report();

  // Markdown table for docs/live_run.md.
  std::printf(
      "\n| window end (s) | RSS (MB) | frames | latency p50 | p95 | p99 | max (ms) | CPU/frame p50 "
      "(ms) | faults |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (const WindowRow& w : rows) {
    std::printf("| %.0f | %.1f | %zu | %.1f | %.1f | %.1f | %.0f | %.2f | %d |\n", w.t1_s,
                w.rss_end, w.frames, w.p50, w.p95, w.p99, w.max, w.cpu50, w.faults);
  }
  std::printf(
      "[soak] processed %llu (ok %llu), queue dropped %llu, unmatched %llu, lost %llu, "
      "reopened %zu (%llu failed attempts), recorder: %llu written, %llu dropped of %llu "
      "completed\n",
      static_cast<unsigned long long>(r.processed), static_cast<unsigned long long>(r.ok_frames),
      static_cast<unsigned long long>(r.queue_dropped),
      static_cast<unsigned long long>(r.unmatched), static_cast<unsigned long long>(r.lost),
      r.reopened_at.size(), static_cast<unsigned long long>(r.reopen_failures),
      static_cast<unsigned long long>(r.recorder.written),
      static_cast<unsigned long long>(r.recorder.dropped),
      static_cast<unsigned long long>(r.completed));

  // 1. The recording is complete: captured = written + listed, each exactly once.
  ASSERT_EQ(captured.overflow, 0u);
  std::multiset<long long> captured_us;
  for (std::size_t i = 0; i < captured.n; ++i) captured_us.insert(captured.stamps[i] / 1000);
  std::multiset<long long> accounted;
  long long us = 0;
  std::string line;
  std::size_t written = 0, listed = 0;
  {
    std::ifstream rgb(dir / "rgb.txt");
    while (std::getline(rgb, line)) {
      if (parse_us(line, us)) {
        accounted.insert(us);
        ++written;
      }
    }
    std::ifstream dropped(dir / "dropped.txt");
    while (std::getline(dropped, line)) {
      if (parse_us(line, us)) {
        accounted.insert(us);
        ++listed;
      }
    }
  }
  std::printf(
      "[soak] recording: %zu colour frames captured, %zu written, %zu listed in dropped.txt\n",
      captured.n, written, listed);
  EXPECT_EQ(written, r.recorder.written);
  std::vector<long long> missing, extra;
  std::set_difference(captured_us.begin(), captured_us.end(), accounted.begin(), accounted.end(),
                      std::back_inserter(missing));
  std::set_difference(accounted.begin(), accounted.end(), captured_us.begin(), captured_us.end(),
                      std::back_inserter(extra));
  EXPECT_TRUE(missing.empty())
      << missing.size() << " captured frames neither written nor listed, first at "
      << (missing.empty() ? 0.0 : static_cast<double>(missing[0]) * 1e-6 - trav::to_seconds(start));
  EXPECT_TRUE(extra.empty()) << extra.size() << " recorded/listed stamps never captured (or twice)";
  // How much is written depends on the writer's core (docs/live_run.md); that it writes at all:
  EXPECT_GT(written, captured.n / 20);
  std::filesystem::remove_all(dir);
  // The rest is real time (and resident memory, which ASan's quarantine grows by design).
  TRAV_SKIP_REAL_TIME_ASSERTIONS_UNDER_SANITIZERS();
  // 2. No growth. The first window is the warm-up; the second is the baseline.
  ASSERT_GE(rows.size(), 3u);
  const WindowRow& base = rows[1];
  const WindowRow& last = rows.back();
  // A leak of one frame set (1.5 MB) per fault shows as >= 6 MB over two windows of >= 4 faults
  // each; 4 MB leaves room for the allocator's noise (thread arenas of the reopened drivers).
  EXPECT_LE(last.rss_max, base.rss_max + 4.0) << "resident memory grows";
  // Per-frame pipeline CPU does not depend on the machine's load: 25 % + 1 ms is far below what
  // a growing structure walked per frame would add over the run.
  EXPECT_LE(last.cpu50, 1.25 * base.cpu50 + 1.0) << "per-frame CPU grows";
  // Latency depends on the load of this shared machine; a growing backlog adds a frame period
  // (33 ms) per queued frame and keeps growing, which this bound catches.
  EXPECT_LE(last.p50, 2.0 * base.p50 + 30.0) << "latency grows";
  for (const WindowRow& w : rows) EXPECT_GT(w.frames, static_cast<std::size_t>(window_s * fps / 4));

  // 3. Every fault heard as documented.
  std::vector<Transition> tr(
      obs.transitions.begin(),
      obs.transitions.begin() + static_cast<std::ptrdiff_t>(obs.n_transitions));
  std::vector<Timestamp> ok(obs.ok_stamps.begin(),
                            obs.ok_stamps.begin() + static_cast<std::ptrdiff_t>(obs.n_ok));
  std::vector<double> delays;
  int camera_faults = 0;
  for (const SimLiveFault& q : faults.schedule) {
    const Timestamp at = start + trav::from_seconds(q.at_s);
    const Timestamp end = start + trav::from_seconds(q.end_s(fps));
    if (end > start + trav::from_seconds(seconds - 2.5)) continue;  // not over well before the end
    SCOPED_TRACE(std::string(trav::to_string(q.kind)) + " at " + std::to_string(q.at_s) + " s");
    // Heard again after the fault: an Ok answer from a frame captured after it, within 2 s (a
    // reopen's backoff step is at most 1 s).
    const auto ok_after = std::lower_bound(ok.begin(), ok.end(), end);
    EXPECT_TRUE(ok_after != ok.end() && *ok_after < end + trav::from_seconds(2.0)) << "no recovery";
    if (q.kind != SimLiveFault::Kind::CameraStall && q.kind != SimLiveFault::Kind::CameraGone)
      continue;
    ++camera_faults;
    // The audio state at `at`: already *no data* (a loaded machine's late frames can start a
    // no-data spell just before the fault) counts as heard at once.
    const auto by_time = [](const Transition& x, Timestamp t) { return x.at < t; };
    const auto after_at = std::lower_bound(tr.begin(), tr.end(), at, by_time);
    const bool on_at = after_at == tr.begin() || std::prev(after_at)->on;
    const auto on =
        on_at ? after_at
              : std::find_if(after_at, tr.end(), [](const Transition& x) { return x.on; });
    ASSERT_TRUE(on_at || on != tr.end());
    const double delay_ms = on_at ? 0.0 : static_cast<double>(on->at - at) * 1e-6;
    delays.push_back(delay_ms);
    EXPECT_LE(delay_ms, kNoDataHookBudgetMs);
    // Still *no data* when the fault ends. (Frames captured before the fault but handed over late
    // on a loaded machine may end a spell inside it for a moment: back with every cue Unknown,
    // never the answer from before, and the next spell again within the watchdog's bound.)
    const auto before_end = std::lower_bound(tr.begin(), tr.end(), end, by_time);
    ASSERT_NE(before_end, tr.begin());
    EXPECT_TRUE(std::prev(before_end)->on) << "no data ended before the fault did";
    const auto off = std::find_if(before_end, tr.end(), [](const Transition& x) { return !x.on; });
    ASSERT_NE(off, tr.end());
    // A stalled stream resumes with every cue Unknown; a reopened camera's first call is the
    // answer to its first new frame.
    if (q.kind == SimLiveFault::Kind::CameraStall) {
      EXPECT_TRUE(off->all_unknown) << "back with the answer from before the gap";
    }
  }
  std::printf(
      "[soak] %d camera faults: unplug -> no data at the audio hook p50 %.1f, p95 %.1f, max "
      "%.1f ms; IMU loss: %llu frames checked, %llu with an Ok cue\n",
      camera_faults, trav::quantile(delays, 0.5), trav::quantile(delays, 0.95),
      trav::quantile(delays, 1.0), static_cast<unsigned long long>(obs.imu_checked),
      static_cast<unsigned long long>(obs.imu_violations));
  EXPECT_GE(camera_faults, 2);
  EXPECT_GT(obs.imu_checked, 0u);
  EXPECT_EQ(obs.imu_violations, 0u) << "an Ok cue during an IMU loss";
}

}  // namespace
