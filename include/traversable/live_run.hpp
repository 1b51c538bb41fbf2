#pragma once
/// \file live_run.hpp
/// The live run path (docs/live_run.md): sensors -> trav::Driver (capture threads, SensorSync,
/// bounded queue, stale watchdog) -> trav::Pipeline on the driver's pipeline thread -> an audio
/// hook that sets the audio parameters. The simulator's live twin (trav::SimLiveRig, with its
/// injectable faults) is in sim_live.hpp.
///
/// The core library has no audio dependency: the audio is a callback `(cues, no_data)`; the app
/// (apps/common/live_app.cpp) connects it to trav::AudioRenderer.
///
/// Latency, as measured here: from a colour frame's capture stamp (steady clock) to the moment the
/// audio hook returned with that frame's cues (steady clock), per processed frame.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/direction_sonifier.hpp"
#include "traversable/driver.hpp"
#include "traversable/export.hpp"
#include "traversable/live_recorder.hpp"
#include "traversable/log.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/sensor_source.hpp"
#include "traversable/sensor_sync.hpp"
#include "traversable/types.hpp"

namespace trav {

class RunPipeline;

/// Driver + Pipeline + audio hook, with the wearer-facing policies:
///  - every processed frame's cues go to the audio hook at once (Pipeline statuses other than Ok
///    already make every cue Unknown, so an IMU stall is heard as *unknown*);
///  - a camera stream in NoData (Driver watchdog thread: no data for 3 frame periods, at most
///    stale_after) switches the audio to *no data* from the event callback, without waiting for a
///    frame (docs/live_run.md, "No data within 200 ms"); DataResumed switches it back
///    with every cue Unknown until the next frame is processed (never the last answer before the
///    gap);
///  - before the first frame the audio says *no data*.
/// The audio hook runs on the driver's pipeline thread (frames) or the thread of the event
/// (watchdog, capture), never concurrently with itself.
class TRAV_EXPORT LiveRunner {
 public:
  struct Params {
    /// Driver::Params::live() with a one-slot queue: the pipeline always gets the newest FrameSet
    /// and no frame waits behind another (docs/live_run.md measures 1 vs 2 slots).
    Driver::Params driver = live_driver();
    /// An IMU in NoData also switches the audio to *no data*. Off by default: the frames keep
    /// coming, the pipeline reports NoImu/StaleImu and every cue says Unknown (issue 4).
    bool imu_stall_is_no_data = false;
    /// Close a camera stream's sync window as soon as it delivered a frame at or after the
    /// reference stamp (SensorSync::Params::close_on_reach); saves up to one camera period of
    /// latency. On by default for live runs.
    bool close_on_reach = true;
    /// Processed frames whose latency is kept (preallocated), [1, 10'000'000].
    std::size_t max_samples = 1 << 16;
    /// Driver events, no-data switches and reopen instants kept in the Report (preallocated), each
    /// list [1, 1'000'000]; later ones are counted (Report::events_not_kept), not kept, so that a
    /// run of days does not grow (faults and unmatched frames keep coming).
    std::size_t max_events = 4096;
    /// Record every FrameSet the sync completes (before the driver queue, so also those the queue
    /// drops) to this folder while live, with a LiveRecorder on its own thread; empty = off.
    std::string record_dir;
    LiveRecorder::Params record{};
    /// Reopening the sensors after a camera stream reported Gone (only with the SensorFactory
    /// constructor): the first attempt `reopen_first_delay` after the Gone, then the delay doubles
    /// up to `reopen_max_delay`; `reopen_max_attempts` failed attempts in a row end the run (0 =
    /// keep trying until the run ends). The audio says *no data* meanwhile.
    std::chrono::milliseconds reopen_first_delay{100};  ///< [1, 60000]
    std::chrono::milliseconds reopen_max_delay{1000};   ///< [first delay, 60000]
    int reopen_max_attempts = 0;                        ///< >= 0
    /// Warnings of the recorder and of reopening; may be null.
    LogSink* log = nullptr;
    std::vector<std::string> validate() const;
    static Driver::Params live_driver();
  };

  /// `cues` has Pipeline::Params::sonify.sectors entries; with `no_data` true the cues are the
  /// last azimuths, all Unknown (an AudioRenderer ignores them then).
  using AudioHook = std::function<void(const std::vector<Cue>& cues, bool no_data)>;
  /// Optional: after the audio hook, on the pipeline thread, with the frame and its result.
  using ResultHook =
      std::function<void(const FrameSet& frame, const Pipeline::FrameResult& result)>;
  /// Optional: every driver event, after the runner reacted to it (any driver thread).
  using EventHook = std::function<void(const DriverEvent& event)>;

  /// Opens the sensors; called once at construction and again after a camera stream reported
  /// Gone (with the backoff of Params). Throws (InputError, ...) when the device is not there.
  using SensorFactory = std::function<SensorSet()>;

  /// `pipeline` must outlive the runner. Throws ConfigError (Params, Driver or SensorSync Params,
  /// or a SensorSet that does not match the sync's streams) and when `audio` is empty; InputError
  /// when the recording folder cannot be created. A Gone source is not reopened.
  LiveRunner(const Params& params, Pipeline& pipeline, SensorSync::Params sync, SensorSet sensors,
             AudioHook audio, ResultHook on_result = {}, EventHook on_event = {});
  /// As above, the sensors from `open` (called here first; its exceptions propagate), reopened
  /// after a camera stream reports Gone.
  LiveRunner(const Params& params, Pipeline& pipeline, SensorSync::Params sync, SensorFactory open,
             AudioHook audio, ResultHook on_result = {}, EventHook on_event = {});
  /// As the two above with a RunPipeline (run_pipeline.hpp): a fixed Pipeline or the
  /// ScenarioSelector's choice per frame (trav::RunLoop's live run). `pipeline` must outlive the
  /// runner.
  LiveRunner(const Params& params, RunPipeline& pipeline, SensorSync::Params sync,
             SensorSet sensors, AudioHook audio, ResultHook on_result = {},
             EventHook on_event = {});
  LiveRunner(const Params& params, RunPipeline& pipeline, SensorSync::Params sync,
             SensorFactory open, AudioHook audio, ResultHook on_result = {},
             EventHook on_event = {});
  ~LiveRunner();
  LiveRunner(const LiveRunner&) = delete;
  LiveRunner& operator=(const LiveRunner&) = delete;

  /// Runs until `duration` has passed on the steady clock (<= 0: no limit), stop(), `*interrupt`
  /// becomes true (checked every 10 ms; for a signal handler's flag), or every source is gone (and
  /// is not reopened, or reopen_max_attempts failed). With a recording, what is queued is written
  /// before it returns.
  /// Blocks; the Driver's threads (one per source + the pipeline thread) run meanwhile and are
  /// joined before it returns. Callable once. Rethrows an exception from the pipeline or a hook.
  void run(std::chrono::nanoseconds duration, const std::atomic<bool>* interrupt = nullptr);
  /// Thread-safe.
  void stop();

  struct Report {
    std::vector<double> latency_ms;       ///< per processed frame, in order: capture -> audio, ms
    std::vector<Timestamp> frame_stamps;  ///< capture stamp of each processed frame, ns
    /// Per processed frame, ms: capture -> the frame callback started (sync + queue + hand-over).
    std::vector<double> wait_ms;
    /// Per processed frame, ms: wall time of Pipeline::process + the audio hook.
    std::vector<double> process_ms;
    /// Per processed frame, ms: CPU time the pipeline thread spent in it (CLOCK_THREAD_CPUTIME_ID);
    /// process_ms much larger than this means the thread was waiting for a core (a loaded machine).
    std::vector<double> process_cpu_ms;
    std::uint64_t processed = 0;      ///< frames given to the pipeline
    std::uint64_t ok_frames = 0;      ///< of which Pipeline status Ok
    std::uint64_t queue_dropped = 0;  ///< FrameSets discarded by the driver queue (DropOldest)
    std::uint64_t ring_dropped = 0;   ///< samples discarded by SensorSync rings (all streams)
    std::uint64_t unmatched = 0;      ///< reference frames the sync could not complete
    std::uint64_t late = 0;           ///< samples refused by the sync as late (all streams)
    /// Largest number of FrameSets decided by the sync but not yet delivered or dropped, seen at a
    /// frame callback (the one being processed included): bounded by queue capacity + 2.
    std::uint64_t max_backlog = 0;
    std::vector<Timestamp> no_data_on;   ///< steady ns when the audio switched to no data
    std::vector<Timestamp> no_data_off;  ///< steady ns when it switched back
    std::vector<DriverEvent> events;     ///< driver events (and reopen attempts), in order
    /// Events (or no-data switches, reopen instants) beyond Params::max_events: counted only.
    std::uint64_t events_not_kept = 0;
    /// Reference frames captured but lost before the sync decided (Driver Lost events).
    std::uint64_t lost = 0;
    std::vector<Timestamp> reopened_at;  ///< steady ns of each successful reopen
    std::uint64_t reopen_failures = 0;   ///< failed reopen attempts
    /// FrameSets completed by the sync (every driver of the run), all handed to the recorder.
    std::uint64_t completed = 0;
    /// Driver::realtime_status() of the (last) driver: what came of driver.realtime_priority.
    std::string realtime;
    bool recording = false;          ///< Params::record_dir was set
    LiveRecorder::Stats recorder{};  ///< final after run()
    double median_ms() const;        ///< of latency_ms; NaN when empty
    double p95_ms() const;
    double max_ms() const;
  };
  /// A copy of the report so far (thread-safe; complete after run()).
  Report report() const;
  /// The current driver (a reopen replaces it; do not keep the reference across run()).
  const Driver& driver() const;

 private:
  // The frame processing of the runner: Pipeline::process or RunPipeline::process, with the
  // calibration and the cue count of every result.
  struct Processor {
    std::function<const Pipeline::FrameResult&(const FrameSet&)> process;
    const Calibration* calibration = nullptr;
    int sectors = 0;
  };
  static Processor processor_of(Pipeline& pipeline);
  static Processor processor_of(RunPipeline& pipeline);
  void init(const Params& params, Processor processor, SensorSync::Params sync, AudioHook audio,
            ResultHook on_result, EventHook on_event);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Quantile `q` in [0, 1] of `values` (nearest rank on a sorted copy); NaN when empty.
TRAV_EXPORT double quantile(std::vector<double> values, double q);

}  // namespace trav
