#include "common/live_app.hpp"

#include "common/run_output.hpp"

#include <pthread.h>
#include <sched.h>
#include <cmath>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/errors.hpp"
#include "traversable/live_run.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/sim_live.hpp"
#ifdef TRAV_HAVE_AUDIO
#include "traversable/audio_renderer.hpp"
#endif
#include "traversable/source_registry.hpp"
#ifdef TRAV_HAVE_HW
#include "traversable/hw_sources.hpp"
#endif

namespace trav::app {

namespace {

std::atomic<bool> g_interrupted{false};  // set by SIGINT/SIGTERM; a signal handler needs a global
extern "C" void on_signal(int) { g_interrupted.store(true); }

#ifdef TRAV_HAVE_AUDIO
// The audio parameters set by the runner, rendered in real time on a thread of the app: to the
// default device when there is one, and/or to a WAV file.
class LiveAudio {
 public:
  // The instrument profile follows the sonifier's sector count (Params::for_sectors: 1..7).
  LiveAudio(const std::string& wav_path, int rt_priority, int sectors)
      : renderer_(make_renderer(sectors)), rt_priority_(rt_priority) {
    try {
      DeviceSink::Params p;
      p.sample_rate_hz = renderer_.sample_rate_hz();
      device_ = std::make_unique<DeviceSink>(p);
      std::printf("audio: %s\n", device_->device_name().c_str());
    } catch (const InputError& e) {
      std::printf("audio: no playback device (%s); %s\n", e.what(),
                  wav_path.empty() ? "running silent" : ("writing " + wav_path + " only").c_str());
    }
    if (!wav_path.empty())
      wav_ = std::make_unique<WavFileSink>(wav_path, renderer_.sample_rate_hz());
    buffer_.resize(2 * kChunk);
  }
  ~LiveAudio() { stop(); }

  static AudioRenderer make_renderer(int sectors) {
    try {
      return AudioRenderer(AudioRenderer::Params::for_sectors(sectors));
    } catch (const ConfigError& e) {
      throw ConfigError("sonify.sectors = " + std::to_string(sectors) + ": " + e.what());
    }
  }

  void update(const std::vector<Cue>& cues, bool no_data) {
    std::lock_guard<std::mutex> lock(mutex_);
    renderer_.update(cues, no_data);
  }
  /// The hazard channel: after update(), every frame (an empty list silences it).
  void update_hazards(const std::vector<Obstacle>& obstacles) {
    std::lock_guard<std::mutex> lock(mutex_);
    renderer_.update_hazards(obstacles);
  }

  void start() {
    if (!device_ && !wav_) return;
    running_.store(true);
    thread_ = std::thread([this] { loop(); });
  }
  void stop() {
    running_.store(false);
    if (thread_.joinable()) thread_.join();
    if (wav_) wav_->close();
  }

  static constexpr std::size_t kChunk = 1024;

  // What came of the SCHED_FIFO request (after start(); empty when not asked).
  std::string realtime_status() {
    std::lock_guard<std::mutex> lock(mutex_);
    return rt_status_;
  }

 private:
  void loop() {
    if (rt_priority_ > 0) {
      sched_param sp{};
      sp.sched_priority = rt_priority_;
      const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
      std::lock_guard<std::mutex> lock(mutex_);
      rt_status_ = err == 0 ? "SCHED_FIFO priority " + std::to_string(rt_priority_)
                            : std::string("not granted: ") + std::strerror(err) +
                                  " (needs CAP_SYS_NICE or an rtprio limit)";
    }
    const auto t0 = std::chrono::steady_clock::now();
    std::int64_t rendered = 0;
    while (running_.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::int64_t due = static_cast<std::int64_t>(elapsed * renderer_.sample_rate_hz()) - rendered;
      while (due > 0) {
        std::size_t n = std::min<std::size_t>(kChunk, static_cast<std::size_t>(due));
        if (device_) n = std::min(n, device_->writable_frames());
        if (n == 0) break;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          renderer_.render(buffer_.data(), n);
        }
        if (device_) device_->write(buffer_.data(), n);
        if (wav_) wav_->write(buffer_.data(), n);
        rendered += static_cast<std::int64_t>(n);
        due -= static_cast<std::int64_t>(n);
      }
    }
  }

  AudioRenderer renderer_;
  std::mutex mutex_;
  std::unique_ptr<DeviceSink> device_;
  std::unique_ptr<WavFileSink> wav_;
  std::vector<float> buffer_;
  std::atomic<bool> running_{false};
  std::thread thread_;
  int rt_priority_ = 0;
  std::string rt_status_;
};
#endif

// One processed frame into the run's outputs; the first failure is kept and stops the writing.
void add_output(RunOutputs& outputs, std::string& error, const FrameSet& f,
                const Pipeline::FrameResult& r) {
  if (!error.empty()) return;
  try {
    outputs.add(f, r, 0.0);
  } catch (const std::exception& e) {
    error = e.what();
  }
}

}  // namespace

const SourceRegistry& sources() {
  // Built once, on first use (not a static initialiser of a static library: the linker would drop
  // it); core's schemes plus trav::hw's when this build has it.
  static const SourceRegistry registry = [] {
#ifdef TRAV_HAVE_HW
    return hw::all_sources();
#else
    return SourceRegistry::core();
#endif
  }();
  return registry;
}

bool is_live_source(const std::string& uri) {
  return sources().kind(uri) == SourceRegistry::Kind::Live;
}

int run_live(const LiveOptions& o, LogSink* log) {
  try {
    // 0. The runner's options first: a bad value is reported before anything slow starts.
    LiveRunner::Params runner_params;
    runner_params.log = log;
    runner_params.record_dir = o.record_dir;
    runner_params.record.queue_capacity = static_cast<std::size_t>(std::max(o.record_queue, 0));
    runner_params.record.writer.png_compression = o.record_png;
    runner_params.reopen_first_delay = std::chrono::milliseconds(o.reopen_first_ms);
    runner_params.reopen_max_delay = std::chrono::milliseconds(o.reopen_max_ms);
    runner_params.reopen_max_attempts = o.reopen_attempts;
    runner_params.driver.realtime_priority = o.rt_priority;
    throw_if_problems("trav-run", runner_params.validate());

    // 1. Sensors, from the registry: the sync parameters, calibration and hints come with them.
    if (!is_live_source(o.source)) {
      throw ConfigError("--imu '" + o.imu + "' needs a live --source (" +
                        sources().usage(SourceRegistry::Kind::Live) + "), not '" + o.source + "'");
    }
    SourceRegistry::Context ctx;
    ctx.calib = o.calib;
    ctx.log = log;
    ctx.progress = [](const std::string& what) {
      std::printf("%s\n", what.c_str());
      std::fflush(stdout);
    };
    SourceRegistry::LiveSensors live = sources().open_live(o.source, ctx);
    SensorSync::Params sync = live.sync;
    const Calibration& calib = live.calibration;
    const bool outdoor = o.preset == "outdoor" || (o.preset == "auto" && live.hints.outdoor());
    std::unique_ptr<ImuSource> imu;
    if (!o.imu.empty()) {
      SourceRegistry::Imu i = sources().open_imu(o.imu, ctx);  // replaces the source's own IMU
      imu = std::move(i.source);
      sync.imu.rate_hz = i.rate_hz;
    }

    // 2. Pipeline.
    Pipeline::Params params = !o.config.empty() ? load_pipeline_params(o.config)
                              : outdoor         ? Pipeline::Params::outdoor()
                                                : Pipeline::Params::indoor();
    Pipeline pipeline(calib, params, log);
    // The outputs every run writes (run_output.hpp), fed from the pipeline thread. A write failure
    // (disk full) stops the writing, not the run (the wearer keeps the audio); it is reported at
    // the end and makes the exit code 2.
    RunOutputs outputs(o.out_dir, o.overlay, calib.color, params);
    std::string output_error;

    // 3. Audio.
#ifdef TRAV_HAVE_AUDIO
    LiveAudio audio(o.wav_path, o.rt_priority, params.sonify.sectors);
    LiveRunner::AudioHook hook = [&audio](const std::vector<Cue>& cues, bool no_data) {
      audio.update(cues, no_data);
    };
    // The runner calls this after the audio hook, on the pipeline thread, with the frame's result:
    // the overhangs and drop-offs of that frame (none when it is not Ok) drive the hazard channel.
    LiveRunner::ResultHook result_hook = [&](const FrameSet& f, const Pipeline::FrameResult& r) {
      audio.update_hazards(r.obstacles);
      add_output(outputs, output_error, f, r);
    };
#else
    std::printf("audio: this build has no trav::audio; running silent\n");
    LiveRunner::AudioHook hook = [](const std::vector<Cue>&, bool) {};
    LiveRunner::ResultHook result_hook = [&](const FrameSet& f, const Pipeline::FrameResult& r) {
      add_output(outputs, output_error, f, r);
    };
#endif
    LiveRunner::EventHook events = [&o](const DriverEvent& e) {
      if (o.verbose || e.kind == DriverEvent::Kind::NoData ||
          e.kind == DriverEvent::Kind::DataResumed || e.kind == DriverEvent::Kind::SourceGone ||
          e.kind == DriverEvent::Kind::Reopened || e.kind == DriverEvent::Kind::ReopenFailed) {
        std::fprintf(stderr, "[event] %s %s: %s\n", to_string(e.kind), to_string(e.stream),
                     e.message.c_str());
      }
    };
    // The simulated sensors start now (plus a little), after the slow set-up above (sound font,
    // pipeline), so that their first frames are not born late.
    SensorSet sensors = live.open(steady_now() + 50'000'000);
    if (imu) sensors.imu = std::move(imu);
    // Reopening: the first call hands over the set opened above, later calls open the devices
    // again (they throw while the device is away; LiveRunner retries with its backoff).
    auto first = std::make_shared<SensorSet>(std::move(sensors));
    LiveRunner::SensorFactory factory = [&, first]() -> SensorSet {
      if (first->color || first->depth || first->stereo || first->imu) return std::move(*first);
      SensorSet set = live.reopen();
      if (!o.imu.empty()) set.imu = sources().open_imu(o.imu, ctx).source;
      return set;
    };
    std::unique_ptr<LiveRunner> runner_ptr =
        o.reopen ? std::make_unique<LiveRunner>(runner_params, pipeline, sync, factory, hook,
                                                result_hook, events)
                 : std::make_unique<LiveRunner>(runner_params, pipeline, sync, factory(), hook,
                                                result_hook, events);
    LiveRunner& runner = *runner_ptr;
    if (!o.record_dir.empty()) {
      std::printf("recording to %s (writer thread, queue of %d frames, PNG level %d)\n",
                  o.record_dir.c_str(), o.record_queue, o.record_png);
    }

    // 4. Run.
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    if (o.seconds > 0) {
      std::printf("running live for %.1f s (Ctrl-C stops)\n", o.seconds);
    } else {
      std::printf("running live until Ctrl-C or every source is gone\n");
    }
    std::fflush(stdout);
#ifdef TRAV_HAVE_AUDIO
    audio.start();
#endif
    const auto t_run = std::chrono::steady_clock::now();
    runner.run(std::chrono::nanoseconds(o.seconds > 0 ? from_seconds(o.seconds) : 0),
               &g_interrupted);
    const double wall_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_run).count();
#ifdef TRAV_HAVE_AUDIO
    audio.stop();
#endif
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);

    const LiveRunner::Report r = runner.report();
    std::printf("trav-run: %s live\n", o.source.c_str());
    std::printf("frames processed: %llu (ok %llu)\n", static_cast<unsigned long long>(r.processed),
                static_cast<unsigned long long>(r.ok_frames));
    std::printf("latency capture -> audio parameters: median %.1f ms, p95 %.1f ms, max %.1f ms\n",
                r.median_ms(), r.p95_ms(), r.max_ms());
    std::printf("drops: queue %llu, sync rings %llu, unmatched frames %llu, late samples %llu\n",
                static_cast<unsigned long long>(r.queue_dropped),
                static_cast<unsigned long long>(r.ring_dropped),
                static_cast<unsigned long long>(r.unmatched),
                static_cast<unsigned long long>(r.late));
    std::printf("no-data switches: %zu on, %zu off (the first on is the start)\n",
                r.no_data_on.size(), r.no_data_off.size());
    if (o.rt_priority > 0) {
      std::printf("real-time priority: pipeline thread %s\n", r.realtime.c_str());
#ifdef TRAV_HAVE_AUDIO
      const std::string a = audio.realtime_status();
      std::printf("real-time priority: audio thread %s\n",
                  a.empty() ? "not started (no audio output)" : a.c_str());
#endif
    }
    if (!r.reopened_at.empty() || r.reopen_failures > 0) {
      std::printf("reopened: %zu time(s), %llu failed attempt(s)\n", r.reopened_at.size(),
                  static_cast<unsigned long long>(r.reopen_failures));
    }
    if (r.recording) {
      const LiveRecorder::Stats& rs = r.recorder;
      std::printf(
          "recording: %s: %llu frames written of %llu completed, %llu dropped%s; writer "
          "%.1f ms CPU / %.1f ms wall per frame\n",
          o.record_dir.c_str(), static_cast<unsigned long long>(rs.written),
          static_cast<unsigned long long>(r.completed), static_cast<unsigned long long>(rs.dropped),
          rs.dropped > 0 ? " (the writer could not keep up: listed in dropped.txt)" : "",
          rs.written > 0 ? 1e3 * rs.write_cpu_s / static_cast<double>(rs.written) : 0.0,
          rs.written > 0 ? 1e3 * rs.write_wall_s / static_cast<double>(rs.written) : 0.0);
      if (!rs.error.empty())
        std::fprintf(stderr, "trav-run: recording failed: %s\n", rs.error.c_str());
    }
    if (!o.wav_path.empty()) std::printf("audio file: %s\n", o.wav_path.c_str());
    if (!o.out_dir.empty()) {
      if (output_error.empty()) outputs.write_summary(o.source, wall_s);
      std::printf("%s", outputs.truth_text().c_str());
      std::printf("results: %s (masks/, frames.jsonl, summary.json%s)\n",
                  std::filesystem::absolute(o.out_dir).string().c_str(),
                  o.overlay ? ", overlay/" : "");
    }
    if (!output_error.empty()) {
      std::fprintf(stderr, "trav-run: error: %s (the per-frame outputs stopped there)\n",
                   output_error.c_str());
      return 2;
    }
    if (r.processed == 0) {
      std::fprintf(stderr, "trav-run: error: %s delivered no frames\n", o.source.c_str());
      return 1;
    }
    return 0;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "trav-run: error: %s\n", e.what());
    return 2;
  } catch (const InputError& e) {
    std::fprintf(stderr, "trav-run: error: %s\n", e.what());
    return 2;
  }
}

}  // namespace trav::app
