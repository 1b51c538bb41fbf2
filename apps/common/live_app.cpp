// trav-run's live mode: options to trav::RunLoop::run_live(), and its report printed.
#include "common/live_app.hpp"

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "traversable/calibration.hpp"
#include "traversable/errors.hpp"
#include "traversable/live_run.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/run_loop.hpp"
#include "traversable/run_pipeline.hpp"
#ifdef TRAV_HAVE_AUDIO
#include "traversable/audio_out.hpp"
#endif
#include "traversable/source_registry.hpp"
#ifdef TRAV_HAVE_HW
#include "traversable/hw_sources.hpp"
#endif

namespace trav::app {

namespace {

// The mode a params.yaml's parameters run in (trav-run's --mode names).
const char* mode_of(const Pipeline::Params& p) {
  if (!p.use_enhancer) return "structure";
  switch (p.enhancer.mode) {
    case DepthEnhancer::Mode::Sensor:
      return "structure+densify";
    case DepthEnhancer::Mode::Stereo:
      return "stereo";
    case DepthEnhancer::Mode::Dual:
      return "dual";
  }
  return "structure";
}

// The mode this live run can honour: `mode` when the source has the streams it needs, else a
// ConfigError naming what is missing (never a quiet fall-back to another mode). `chosen`: the
// mode came from --mode or a params.yaml; if not, a source with a stereo pair and no depth sensor
// (a stereo camera alone) runs stereo.
std::string live_mode(std::string mode, bool chosen, const std::string& source,
                      const SensorSync::Params& sync) {
  const bool pair = sync.stereo.rate_hz > 0.0;
  const bool depth = sync.depth.rate_hz > 0.0;
  if (!chosen && pair && !depth) mode = "stereo";
  const bool sim = source.rfind("sim-live:", 0) == 0;
  if ((mode == "stereo" || mode == "dual") && !pair) {
    throw ConfigError(
        "mode " + mode + ": the live source '" + source + "' gives no stereo pair" +
        (sim ? " (sim-live: add ?stereo=1)" : " (a camera with one: uvc-stereo:, realsense)"));
  }
  if ((mode == "dual" || mode == "structure" || mode == "structure+densify") && !depth) {
    throw ConfigError("mode " + mode + ": the live source '" + source +
                      "' gives no depth (a stereo camera alone: --mode stereo)");
  }
  return mode;
}

std::atomic<bool> g_interrupted{false};  // set by SIGINT/SIGTERM; a signal handler needs a global
extern "C" void on_signal(int) { g_interrupted.store(true); }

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
    const bool wants_pair = o.mode == "stereo" || o.mode == "dual" || o.mode == "auto";
    std::string source = o.source;
    if (wants_pair && source.rfind("sim-live:", 0) == 0 &&
        source.find("stereo=") == std::string::npos) {
      // The simulator renders its stereo pair only on request (as sim: offline).
      source += source.find('?') == std::string::npos ? "?stereo=1" : "&stereo=1";
    }
    SourceRegistry::LiveSensors live = sources().open_live(source, ctx);
    SensorSync::Params sync = live.sync;
    const Calibration& calib = live.calibration;
    const bool outdoor = o.preset == "outdoor" || (o.preset == "auto" && live.hints.outdoor());
    std::unique_ptr<ImuSource> imu;
    if (!o.imu.empty()) {
      SourceRegistry::Imu i = sources().open_imu(o.imu, ctx);  // replaces the source's own IMU
      imu = std::move(i.source);
      sync.imu.rate_hz = i.rate_hz;
    }

    // 2. Pipeline: --preset auto (without a params.yaml) lets the ScenarioSelector choose the
    // environment per frame, with its hysteresis, as offline.
    RunPipeline::Params pp;
    pp.base = !o.config.empty() ? load_pipeline_params(o.config)
              : outdoor         ? Pipeline::Params::outdoor()
                                : Pipeline::Params::indoor();
    // The mode as offline: params.yaml decides unless --mode names one; --mode auto lets the
    // ScenarioSelector choose it (Table II) from the data, again while the run goes on.
    const bool from_flag = o.config.empty() || o.mode_given;
    const std::string mode = live_mode(from_flag ? o.mode : std::string(mode_of(pp.base)),
                                       o.mode_given || !o.config.empty(), source, sync);
    const bool auto_mode = mode == "auto";
    if (!auto_mode && from_flag) {
      const bool passive = calib.stereo.kind == StereoCalibration::Kind::Passive ||
                           source.find("passive=1") != std::string::npos ||
                           (outdoor && source.rfind("sim-live:", 0) == 0);
      pp.base.set_mode(mode, passive);
    }
    if (!o.matcher.empty()) from_string(o.matcher, pp.base.matcher);  // CLI checked the name
    pp.auto_preset = o.preset == "auto" && o.config.empty();
    pp.auto_mode = auto_mode;
    pp.matcher = o.matcher;
    pp.hints = ScenarioSelector::Hints::from_calibration(calib);
    if (o.preset != "auto") {
      pp.hints.env = o.preset == "outdoor" ? SceneEnv::Outdoor : SceneEnv::Indoor;
      pp.hints.env_source = "--preset";
    }
    if (!auto_mode) pp.hints.mode = mode;
    RunPipeline pipeline(calib, pp, log);

    // 3. Audio.
    std::unique_ptr<CueSink> audio;
#ifdef TRAV_HAVE_AUDIO
    auto live_audio =
        std::make_unique<LiveAudio>(o.wav_path, o.rt_priority, pp.base.sonify.sectors);
    std::printf("audio: %s%s\n", live_audio->device_status().c_str(),
                live_audio->has_device() ? ""
                : o.wav_path.empty()     ? "; running silent"
                                         : ("; writing " + o.wav_path + " only").c_str());
    LiveAudio* live_audio_ptr = live_audio.get();
    audio = std::move(live_audio);
#else
    std::printf("audio: this build has no trav::audio; running silent\n");
#endif
    RunLoop::Params lp;
    lp.outputs.dir = o.out_dir;
    lp.outputs.overlay = o.overlay;
    lp.record_dir = o.record_dir;
    lp.live = runner_params;
    lp.seconds = o.seconds;
    lp.reopen = o.reopen;
    // The outputs every run writes (RunOutputs), fed from the pipeline thread. A write failure
    // (disk full) stops the writing, not the run; it is reported at the end (exit code 2).
    RunLoop loop(lp, pipeline, audio.get(), log);
    RunLoop::Hooks hooks;
    hooks.on_event = [&o](const DriverEvent& e) {
      if (o.verbose || e.kind == DriverEvent::Kind::NoData ||
          e.kind == DriverEvent::Kind::DataResumed || e.kind == DriverEvent::Kind::SourceGone ||
          e.kind == DriverEvent::Kind::Reopened || e.kind == DriverEvent::Kind::ReopenFailed) {
        std::fprintf(stderr, "[event] %s %s: %s\n", to_string(e.kind), to_string(e.stream),
                     e.message.c_str());
      }
    };
    hooks.interrupt = &g_interrupted;
    // Reopening: the first call hands over the set opened now (plus a little: the simulated
    // sensors start after the slow set-up above, so that their first frames are not born late);
    // later calls open the devices again (they throw while the device is away; LiveRunner retries
    // with its backoff).
    SensorSet sensors = live.open(steady_now() + 50'000'000);
    if (imu) sensors.imu = std::move(imu);
    auto first = std::make_shared<SensorSet>(std::move(sensors));
    LiveRunner::SensorFactory factory = [&, first]() -> SensorSet {
      if (first->color || first->depth || first->stereo || first->imu) return std::move(*first);
      SensorSet set = live.reopen();
      if (!o.imu.empty()) set.imu = sources().open_imu(o.imu, ctx).source;
      return set;
    };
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
    const RunLoop::Result res = loop.run_live(o.source, sync, factory, hooks);
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);

    const LiveRunner::Report& r = *res.live;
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
      const std::string a = live_audio_ptr->realtime_status();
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
    if (const ScenarioSelector::Result* sc = pipeline.scenario()) {
      std::printf("scenario: %d switch(es); last: %s\n", loop.outputs().scenario_switches(),
                  sc->why.c_str());
    }
    if (!o.out_dir.empty()) {
      std::printf("%s", loop.outputs().truth_text().c_str());
      std::printf("results: %s (masks/, frames.jsonl, summary.json%s)\n",
                  std::filesystem::absolute(o.out_dir).string().c_str(),
                  o.overlay ? ", overlay/" : "");
    }
    if (!res.output_error.empty()) {
      std::fprintf(stderr, "trav-run: error: %s (the per-frame outputs stopped there)\n",
                   res.output_error.c_str());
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
