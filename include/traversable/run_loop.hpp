#pragma once
/// \file run_loop.hpp
/// One run loop for offline and live runs (docs/architecture.md, "The run loop"): frames from a
/// source through a RunPipeline (a fixed Pipeline, or the ScenarioSelector's choice per frame), and
/// for every processed frame, in ONE place each:
///  - the run outputs (RunOutputs: frames.jsonl with "scenario" when a selector runs, masks,
///    overlays, the depth dump, params.yaml, summary.json, statistics, scores);
///  - the recording of the input (a rec: folder): offline every frame read, synchronously through
///    a RecordingWriter; live every frame set the sync completes, through LiveRunner's LiveRecorder
///    (the same RecordingWriter on a writer thread, before the driver queue);
///  - the audio (a CueSink: trav::audio's OfflineAudio on the frame timeline, LiveAudio on the wall
///    clock, or a firmware's own): the cues, the hazards, and the doors the DoorAnnouncer
///    (params.yaml `announce`) picks -- on request (Hooks::door_request) or when the path leads
///    into one.
/// run() takes a playback FrameSetSource and loops on the caller's thread; run_live() takes the
/// live sensor set and runs a LiveRunner (its capture threads, sync, one-slot queue, pipeline
/// thread, watchdog and reopening) until the time is up, the interrupt flag is set, or every
/// source is gone.
#include <atomic>
#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "traversable/cue_sink.hpp"
#include "traversable/door_announcer.hpp"
#include "traversable/export.hpp"
#include "traversable/frame_set_source.hpp"
#include "traversable/live_run.hpp"
#include "traversable/log.hpp"
#include "traversable/run_outputs.hpp"
#include "traversable/run_pipeline.hpp"
#include "traversable/sensor_source.hpp"
#include "traversable/sensor_sync.hpp"

namespace trav {

/// What a caller of RunLoop::run() / run_live() may want to hear about while it runs.
struct RunLoopHooks {
  /// Playback: after every processed frame, with the frames done and the total when known.
  std::function<void(std::size_t done, std::optional<std::size_t> total)> progress;
  /// Live: every driver event (any driver thread).
  LiveRunner::EventHook on_event;
  /// Live: the run stops when this becomes true (a signal handler's flag); may be null.
  const std::atomic<bool>* interrupt = nullptr;
  /// A request to announce the nearest door (DoorAnnouncer, mode on_request or both): set it true
  /// from any thread or a signal handler; the loop takes it (sets it false) at the next processed
  /// frame, which answers it. May be null.
  std::atomic<bool>* door_request = nullptr;
};

class TRAV_EXPORT RunLoop {
 public:
  struct Params {
    RunOutputs::Params outputs;  ///< the output folder (empty: only counted) and its options
    /// Also record the input as a rec: folder; empty = no recording.
    std::string record_dir;
    // ---- playback (run())
    std::size_t max_frames = 0;  ///< process at most this many frames; 0 = until the source ends
    /// Pace frames by their stamps: frame k no earlier than its stamp's offset from the first.
    bool realtime = false;
    // ---- live (run_live())
    /// The runner's policies (record_dir is taken from above, not from here).
    LiveRunner::Params live;
    double seconds = 0.0;  ///< run this long, s, [0, 1e7]; 0 = until interrupted or all gone
    bool reopen = true;    ///< reopen a camera that went Gone (the SensorFactory is called again)
    /// Every problem, "RunLoop::Params::field = value: must be ..." (and LiveRunner's).
    std::vector<std::string> validate() const;
  };

  using Hooks = RunLoopHooks;

  struct Result {
    std::size_t frames = 0;  ///< frames processed (and given to the outputs)
    double wall_s = 0.0;     ///< wall time of the loop
    /// Door announcements handed to the audio sink (every one the DoorAnnouncer made).
    int doors_announced = 0;
    /// Live only: the runner's report (latency, drops, no-data switches, reopen, recording).
    std::optional<LiveRunner::Report> live;
    /// Live only: the first failure writing the per-frame outputs (disk full): the writing
    /// stopped there, the run (and the audio) went on. Offline the InputError is thrown instead.
    std::string output_error;
  };

  /// `pipeline` and `audio` (may be null: silent) must outlive the loop. Creates the output folder
  /// and DIR/params.yaml now. Throws ConfigError (Params) and InputError (the folder).
  RunLoop(Params params, RunPipeline& pipeline, CueSink* audio = nullptr, LogSink* log = nullptr);
  ~RunLoop();
  RunLoop(const RunLoop&) = delete;
  RunLoop& operator=(const RunLoop&) = delete;

  /// Playback from where the source stands (seek it first: FrameSetSource::seek / seek_stamp):
  /// grabs, records, processes, writes and sounds every frame until it ends or max_frames. A frame
  /// the source could not read is processed as a BadFrame (the audio says no data) and is not
  /// recorded. Writes the summary (as `source.describe()`) at the end. Throws InputError when an
  /// output or the recording cannot be written.
  Result run(FrameSetSource& source, const Hooks& hooks = {});

  /// Live: `open` gives the sensors (called once now; with Params::reopen again after a camera
  /// stream went Gone, throwing while the device is away). `name` is the summary's source. Blocks
  /// until the run ends; the audio sink is started before and stopped after.
  Result run_live(const std::string& name, const SensorSync::Params& sync,
                  const LiveRunner::SensorFactory& open, const Hooks& hooks = {});

  /// The outputs (statistics, truth_text(), the folder) -- complete after run()/run_live().
  const RunOutputs& outputs() const { return *outputs_; }

 private:
  // One processed frame into the outputs (scenario first) -- the same call offline and live.
  void output(const FrameSet& frame, const Pipeline::FrameResult& r, double sync_ms);
  void finish(const std::string& source, double wall_s);
  // The frame's door announcement, if any, to the audio sink; returns whether one was made.
  bool announce(const FrameSet& frame, const Pipeline::FrameResult& r,
                std::atomic<bool>* door_request);

  Params params_;
  RunPipeline& pipeline_;
  CueSink* audio_;
  LogSink* log_;
  std::unique_ptr<RunOutputs> outputs_;
  DoorAnnouncer announcer_;
  DoorAnnouncer::State announce_state_;
  std::string scenario_json_;  // reused: the selector's decision as JSON, per frame
};

}  // namespace trav
