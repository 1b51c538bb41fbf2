// trav-run: runs the traversable-area pipeline on a source and writes what it decided.
//   trav-run [--source sim:NAME | tum:DIR | rec:DIR] [--out DIR] [--config params.yaml]
//            [--frames N] [--overlay] [--record DIR] [--calib FILE|PRESET]
// With no arguments it runs the built-in simulator scene and prints where the results went.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include <CLI/CLI.hpp>

#include "common/live_app.hpp"
#include "common/stderr_log.hpp"
#include "traversable/errors.hpp"
#include "traversable/frame_set_source.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/run_loop.hpp"
#include "traversable/run_outputs.hpp"
#include "traversable/run_pipeline.hpp"
#ifdef TRAV_HAVE_AUDIO
#include "traversable/audio_out.hpp"
#endif

namespace {

void progress(std::size_t done, std::optional<std::size_t> total) {
  if (!total || *total == 0) {
    std::fprintf(stderr, "\rframes: %zu", done);
  } else {
    const int width = 40;
    const int filled = static_cast<int>(width * done / *total);
    std::fprintf(stderr, "\r[%.*s%.*s] %zu/%zu", filled, "########################################",
                 width - filled, "........................................", done, *total);
  }
  std::fflush(stderr);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "trav-run: find where the wearer can walk, expand it beyond the depth range, and say it as "
      "five cues"};
  std::string source = "sim:office";
  std::string out_dir = "trav-out";
  std::string config;
  std::string calib;
  std::string preset = "auto";
  std::string record_dir;
  std::string mode = "structure";
  std::string matcher;
  std::string wav_path;
  bool realtime = false;
  long start_index = -1;
  double start_stamp = -1.0;
  long max_frames = -1;
  bool overlay = false;
  bool dump_depth = false;
  bool quiet = false;
  bool verbose = false;
  app.add_option("--source,-s", source,
                 "sim:NAME | tum:DIR | rec:DIR | sim-live:NAME | live camera URI")
      ->capture_default_str();
  app.add_option(
         "--out,-o", out_dir,
         "output folder (masks/, frames.jsonl, summary.json); live sources: only when given")
      ->capture_default_str();
  app.add_option("--config,-c", config, "params.yaml with stage parameters");
  app.add_option(
      "--calib", calib,
      "calib.yaml or a preset name (tum-fr1, tum-fr2, tum-fr3, sim) overriding the source's");
  app.add_option("--preset", preset, "parameter preset when no --config: auto, indoor, outdoor")
      ->check(CLI::IsMember({"auto", "indoor", "outdoor"}))
      ->capture_default_str();
  app.add_option("--mode,-m", mode,
                 "structure | structure+densify | stereo | dual (DepthEnhancer in front) | auto "
                 "(from the data, "
                 "Table II)")
      ->check(CLI::IsMember({"structure", "structure+densify", "stereo", "dual", "auto"}))
      ->capture_default_str();
  app.add_option("--matcher", matcher,
                 "stereo matcher: elas (ours, after Geiger 2010) | sgbm (OpenCV)")
      ->check(CLI::IsMember({"elas", "sgbm"}));
  app.add_option("--frames,-n", max_frames, "process at most N frames")->check(CLI::PositiveNumber);
  app.add_flag("--overlay", overlay, "also write overlay images (DIR/overlay/<stamp>.png)");
  app.add_flag(
      "--dump-depth", dump_depth,
      "also write the depth used (DIR/depth/<stamp>.png, uint16 mm) and its source per pixel "
      "(DIR/depth_source/<stamp>.png: 0 none, 1 sensor, 2 stereo, 3 filled)");
  app.add_option("--record", record_dir, "also record the input as a rec: folder");
#ifdef TRAV_HAVE_AUDIO
  app.add_option("--wav", wav_path,
                 "render the five spatial cues to a stereo WAV file (offline, deterministic)");
#endif
  std::string imu;
  double seconds = 0.0;
  app.add_option("--imu", imu,
                 "live IMU (runs live): lpms:/dev/ttyUSB0 | mpu6050:/dev/i2c-1 | text:/dev/ttyX");
  app.add_option("--seconds", seconds,
                 "live sources (sim-live:NAME, cameras): run this long, 0 = until Ctrl-C");
  int record_queue = 16, record_png = 0, reopen_first_ms = 100, reopen_max_ms = 1000,
      reopen_attempts = 0;
  bool no_reopen = false;
  int rt_priority = 0;
  app.add_option("--rt-priority", rt_priority,
                 "live: SCHED_FIFO priority 1..99 for the pipeline and audio threads (0 = normal; "
                 "refused without "
                 "CAP_SYS_NICE / rtprio limit, said and ignored)")
      ->capture_default_str();
  app.add_option("--record-queue", record_queue,
                 "live --record: frames queued for the writer thread before it drops")
      ->capture_default_str();
  app.add_option("--record-png", record_png,
                 "live --record: PNG level 0..9 (1: ~2.7x fewer bytes for ~1.7x the CPU per frame)")
      ->capture_default_str();
  app.add_option("--reopen-first-ms", reopen_first_ms,
                 "live: first delay before reopening a camera that went, ms")
      ->capture_default_str();
  app.add_option("--reopen-max-ms", reopen_max_ms,
                 "live: the reopen backoff doubles up to this, ms")
      ->capture_default_str();
  app.add_option("--reopen-attempts", reopen_attempts,
                 "live: failed reopen attempts in a row that end the run, 0 = no limit")
      ->capture_default_str();
  app.add_flag("--no-reopen", no_reopen, "live: do not reopen a camera that went (Gone)");
  app.add_flag("--realtime", realtime,
               "playback: pace frames by their timestamps (default: as fast as possible)");
  app.add_option("--start-index", start_index, "playback: begin at this frame index")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--start-stamp", start_stamp,
                 "playback: begin at the first frame at or after this stamp (seconds)")
      ->excludes("--start-index");
  app.add_flag("--quiet,-q", quiet, "no progress bar");
  app.add_flag("--verbose,-v", verbose, "log per-frame problems");
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {  // --help
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // CLI11's own codes (104-109) are not trav-run's: a bad flag value is a configuration error.
    app.exit(e);
    return 2;
  }
  // Options CLI11 cannot bound: checked before anything is opened or written (docs/errors.md).
  {
    std::string bad;
    if (app.count("--start-stamp") > 0 &&
        !(std::isfinite(start_stamp) && start_stamp >= 0.0 && start_stamp <= 9e9)) {
      bad =
          "--start-stamp " + CLI::detail::to_string(start_stamp) + ": must be seconds in [0, 9e9]";
    } else if (!(std::isfinite(seconds) && seconds >= 0.0 && seconds <= 1e7)) {
      bad = "--seconds " + CLI::detail::to_string(seconds) +
            ": must be in [0, 1e7] s (0 = until Ctrl-C)";
    } else if (out_dir.empty()) {
      bad = "--out: must name a folder (an empty name would write into the current one)";
    } else {
      bad = trav::overwrite_problem(out_dir, {config, calib}, wav_path, record_dir);
    }
    if (!bad.empty()) {
      std::fprintf(stderr, "trav-run: error: %s\n", bad.c_str());
      return 2;
    }
  }

  trav::app::StderrLog log(verbose ? trav::LogLevel::Info : trav::LogLevel::Warn);
  if (trav::app::is_live_source(source) || !imu.empty()) {  // live sensors: docs/live_run.md
    trav::app::LiveOptions lo;
    lo.source = source;
    lo.imu = imu;
    lo.calib = calib;
    lo.config = config;
    lo.preset = preset;
    lo.mode = mode;
    lo.mode_given = app.count("--mode") > 0;
    lo.matcher = matcher;
    lo.wav_path = wav_path;
    if (app.count("--out") > 0)
      lo.out_dir = out_dir;  // live writes per-frame outputs only when asked
    lo.overlay = overlay;
    lo.seconds = seconds;
    lo.verbose = verbose;
    lo.record_dir = record_dir;
    lo.record_queue = record_queue;
    lo.record_png = record_png;
    lo.reopen = !no_reopen;
    lo.reopen_first_ms = reopen_first_ms;
    lo.reopen_max_ms = reopen_max_ms;
    lo.reopen_attempts = reopen_attempts;
    lo.rt_priority = rt_priority;
    return trav::app::run_live(lo, &log);
  }
  try {
    const bool auto_mode = mode == "auto";
    const bool stereo_mode = mode == "stereo" || mode == "dual" || auto_mode;
    const bool outdoor =
        preset == "outdoor" || (preset == "auto" && trav::app::sources().hints(source).outdoor());
    std::string uri = source;
    if (stereo_mode && uri.rfind("sim:", 0) == 0 && uri.find("stereo=") == std::string::npos &&
        uri.find('+') == std::string::npos) {
      // The simulator renders its stereo pair only on request; outdoor scenes get a passive pair.
      uri += uri.find('?') == std::string::npos ? "?" : "&";
      uri += outdoor ? "stereo=1&passive=1" : "stereo=1";
    }
    if (stereo_mode && uri.find('+') != std::string::npos &&
        uri.find("stereo=") == std::string::npos) {
      uri += uri.find('?') == std::string::npos ? "?stereo=1"
                                                : "&stereo=1";  // sim:a+b: passive outdoors itself
    }
    trav::SourceRegistry::Context ctx;
    ctx.calib = calib;
    ctx.log = &log;
    std::unique_ptr<trav::FrameSetSource> src = trav::app::sources().open_playback(uri, ctx);
    trav::RunPipeline::Params pp;
    if (!config.empty()) {
      pp.base = trav::load_pipeline_params(config);
    } else {
      pp.base = outdoor ? trav::Pipeline::Params::outdoor() : trav::Pipeline::Params::indoor();
    }
    // params.yaml decides the mode unless the command line names one.
    if (!auto_mode && (config.empty() || app.count("--mode") > 0)) {
      pp.base.set_mode(mode, outdoor && uri.find("passive=1") != std::string::npos);
    }
    if (!matcher.empty()) trav::from_string(matcher, pp.base.matcher);  // CLI checked the name
    // --preset auto (without a params.yaml) and --mode auto: the ScenarioSelector decides from the
    // data and the calibration's rig.environment / stereo.kind; an explicit flag wins.
    pp.auto_preset = preset == "auto" && config.empty();
    pp.auto_mode = auto_mode;
    pp.matcher = matcher;
    pp.hints = trav::ScenarioSelector::Hints::from_calibration(src->calibration());
    if (preset != "auto") {
      pp.hints.env = preset == "outdoor" ? trav::SceneEnv::Outdoor : trav::SceneEnv::Indoor;
      pp.hints.env_source = "--preset";
    }
    if (!auto_mode) pp.hints.mode = mode;  // --preset auto alone: the environment only
    trav::RunPipeline pipeline(src->calibration(), pp, &log);

    trav::RunLoop::Params lp;
    lp.outputs.dir = out_dir;
    lp.outputs.overlay = overlay;
    lp.outputs.dump_depth = dump_depth;
    lp.record_dir = record_dir;
    if (max_frames > 0) lp.max_frames = static_cast<std::size_t>(max_frames);
    lp.realtime = realtime;
    std::unique_ptr<trav::CueSink> audio;
#ifdef TRAV_HAVE_AUDIO
    if (!wav_path.empty()) {
      try {
        audio = std::make_unique<trav::OfflineAudio>(wav_path, pp.base.sonify.sectors);
      } catch (const trav::ConfigError& e) {
        throw trav::ConfigError(std::string("--wav with ") + e.what());
      }
    }
#endif
    if (start_index >= 0 && !src->seek(static_cast<std::size_t>(start_index))) {
      throw trav::ConfigError("--start-index " + std::to_string(start_index) + ": " +
                              src->describe() +
                              " cannot seek there (not seekable or out of range)");
    }
    if (start_stamp >= 0.0 && !src->seek_stamp(trav::from_seconds(start_stamp))) {
      throw trav::ConfigError("--start-stamp " + std::to_string(start_stamp) + ": " +
                              src->describe() +
                              " has no frame at or after it, or cannot seek by stamp");
    }
    trav::RunLoop loop(lp, pipeline, audio.get(), &log);
    trav::RunLoop::Hooks hooks;
    if (!quiet && isatty(STDERR_FILENO)) hooks.progress = progress;
    const trav::RunLoop::Result res = loop.run(*src, hooks);
    if (hooks.progress) std::fprintf(stderr, "\n");

    const trav::RunStats& stats = loop.outputs().stats();
    std::cout << "trav-run: " << src->describe() << "\n"
              << stats.to_text(res.wall_s) << loop.outputs().truth_text();
    std::cout << "results: " << std::filesystem::absolute(out_dir).string()
              << " (masks/, frames.jsonl, summary.json" << (overlay ? ", overlay/" : "") << ")\n";
    if (!wav_path.empty())
      std::cout << "audio: " << std::filesystem::absolute(wav_path).string() << "\n";
    if (!record_dir.empty())
      std::cout << "recording: " << std::filesystem::absolute(record_dir).string() << "\n";
    if (stats.frames() == 0) {
      std::cerr << "trav-run: error: " << src->describe() << " delivered no frames\n";
      return 1;
    }
    return 0;
  } catch (const trav::ConfigError& e) {
    std::cerr << "trav-run: error: " << e.what() << "\n";
    return 2;
  } catch (const trav::InputError& e) {
    std::cerr << "trav-run: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "trav-run: internal error: " << e.what() << "\n";
    return 1;
  }
}
