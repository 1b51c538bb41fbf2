#pragma once
// trav-run's live mode (docs/live_run.md): the options of a live run handed to
// trav::RunLoop::run_live() (live sensors -> LiveRunner -> RunPipeline -> outputs, and spatial
// audio through trav::LiveAudio on the default device, a WAV file written in real time, or
// silence), and its report printed. Also the registry every app opens its sources through.
#include <string>

#include "traversable/log.hpp"
#include "traversable/source_registry.hpp"

namespace trav::app {

struct LiveOptions {
  /// sim-live:NAME[?unplug=S&replug=S&...&stereo=1] (docs/formats.md "Source URIs") or a camera
  /// URI of trav::hw (openni2[:URI], uvc-stereo:/dev/videoN, realsense, ...).
  std::string source;
  /// lpms:PATH | mpu6050:PATH | text:PATH; empty = the source's own IMU (sim-live, RealSense).
  std::string imu;
  std::string calib;   ///< calib.yaml or preset; required for hardware cameras
  std::string config;  ///< params.yaml, else the indoor/outdoor preset
  std::string preset = "auto";
  /// structure | structure+densify | stereo | dual | auto (--mode). Stereo, dual and auto need a
  /// source with a stereo camera (sim-live renders its pair on request, as sim: offline).
  std::string mode = "structure";
  bool mode_given = false;  ///< --mode was on the command line (else params.yaml or the default)
  std::string matcher;      ///< elas | sgbm; empty = the preset's
  std::string wav_path;     ///< also write the audio, in real time, to this WAV file
  /// --out given: the per-frame outputs of every run (RunOutputs: frames.jsonl, masks/, overlay/,
  /// params.yaml, summary.json), written on the pipeline thread; empty = none (live default).
  std::string out_dir;
  bool overlay = false;
  double seconds = 0.0;  ///< run length; 0 = until Ctrl-C or every source is gone
  bool verbose = false;  ///< print every driver event
  /// Also record every frame set the sync completes to this folder (rec:DIR), on a writer thread.
  std::string record_dir;
  int record_queue = 16;  ///< frames the recorder may hold before it drops (LiveRecorder::Params)
  int record_png = 0;  ///< PNG level of the recording, 0..9 (1: ~2.7x fewer bytes, ~1.7x the CPU)
  /// Reopening a camera that reported Gone: first delay and backoff cap, ms; attempts (0 = no
  /// limit).
  int reopen_first_ms = 100;
  int reopen_max_ms = 1000;
  int reopen_attempts = 0;
  bool reopen = true;
  /// SCHED_FIFO priority for the pipeline and audio threads, [1, 99]; 0 = normal scheduling.
  /// Refused without CAP_SYS_NICE / RLIMIT_RTPRIO: said in one line, the run goes on.
  int rt_priority = 0;  ///< false: a Gone camera is not reopened (the run ends when all are gone)
};

/// Every source this build can open: SourceRegistry::core(), plus trav::hw's cameras and IMUs when
/// built with it.
const SourceRegistry& sources();

/// True for the URIs run_live() handles: the registry's live schemes ("sim-live:...", cameras).
bool is_live_source(const std::string& uri);

/// Runs live (RunLoop::run_live) and prints latency (median / p95 / max), drops and no-data
/// switches. Exit code: 0 when at least one frame was processed, 1 when none was, 2 for
/// configuration or input errors.
int run_live(const LiveOptions& options, LogSink* log);

}  // namespace trav::app
