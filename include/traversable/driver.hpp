#pragma once
/// \file driver.hpp
/// The driver owns the threads (the library's stages own none): one capture thread per source
/// pushing into a SensorSync, and a pipeline thread that takes FrameSets from a bounded queue and
/// calls the pipeline callback (the lead wires trav::Pipeline in). A watchdog watches the streams
/// on the driver's clock and reports *no data* when one stalls (DESIGN safety rule 2).
///
///   capture(colour) ─┐
///   capture(depth)  ─┼─► SensorSync ──► BoundedQueue<FrameSet> (policy) ──► pipeline thread ──►
///   callback capture(stereo) ─┤    (rings)         capacity queue_capacity             + stale
///   watchdog ──► events capture(imu)    ─┘
///
/// Threaded, a watchdog thread of its own wakes at each stream's stale deadline, so a busy
/// pipeline thread cannot delay *no data* (issue 14 §4).
///
/// Sequential mode runs the same steps in the caller's thread: spin_once() reads one sample from
/// the stream furthest behind in time, pushes it and hands every FrameSet that became ready
/// straight to the callback. With `lossless` (recordings: Block policies, no data-time stall
/// timeout) a threaded run delivers exactly the same FrameSets in the same order as a sequential
/// run.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "traversable/bounded_queue.hpp"
#include "traversable/export.hpp"
#include "traversable/sensor_sync.hpp"

namespace trav {

/// Something the wearer's output must reflect (the audio says *no data* / *unknown*).
struct DriverEvent {
  enum class Kind : std::uint8_t {
    NoData,        ///< the stream has delivered nothing for stale_after (or is gone)
    DataResumed,   ///< data flows again after NoData
    SourceGone,    ///< the source reported Gone (final)
    SourceError,   ///< a grab failed (message says why); the stream continues
    Unmatched,     ///< a reference frame could not be completed (SensorSync answered Never)
    ReopenFailed,  ///< LiveRunner: reopening the gone sensors failed (message says why); retried
    Reopened,      ///< LiveRunner: the sensors were reopened; a new driver runs
    /// A reference-stream frame that was captured but will never be in a FrameSet: pushed out of
    /// its full SensorSync ring (DropOldest) or refused as late, before the sync decided on it.
    /// `stamp` is its capture stamp (a live --record lists it in dropped.txt).
    Lost,
  };
  Kind kind = Kind::NoData;
  StreamId stream = StreamId::Color;  ///< for Unmatched: the reference stream
  Timestamp at = 0;                   ///< driver clock, ns
  std::string message;
  /// Unmatched, Lost: the reference frame's capture stamp, ns (0 = none, stream gone).
  Timestamp stamp = 0;
};
TRAV_EXPORT const char* to_string(DriverEvent::Kind kind);

class TRAV_EXPORT Driver {
 public:
  enum class Mode : std::uint8_t { Sequential, Threaded };
  struct Params {
    Mode mode = Mode::Threaded;
    /// Queue between the sync and the pipeline thread. Live default DropOldest: fresh beats
    /// complete. Ignored (forced to Block) when `lossless`.
    OverflowPolicy queue_policy = OverflowPolicy::DropOldest;
    std::size_t queue_capacity = 2;  ///< FrameSets, [1, 64]
    /// Recordings: every queue and ring blocks instead of dropping, and the sync's data-time stall
    /// timeout is off, so results do not depend on thread timing.
    bool lossless = false;
    /// A stream with no data for this long is reported NoData, ms, (0, 10000]. stale_after +
    /// poll_period must be <= 200 ms so that *no data* is heard within 200 ms.
    std::chrono::milliseconds stale_after{150};
    /// A camera stream (colour, depth, stereo) is also reported NoData after this many of its own
    /// frame periods without a frame, when that is sooner than stale_after: the period is the
    /// longer of the nominal one (SensorSync::Params rate_hz) and the measured mean interval
    /// between its frames (intervals up to stale_after count, so a camera slower than its nominal
    /// rate is learnt instead of flapping), and the bound is never below kMinStalePeriodBound.
    /// At 30 fps and 3 periods: 100 ms. 0 = stale_after only; [0, 100]. Not used when lossless
    /// (a recording's pace is the pipeline's, not the camera's).
    int stale_periods = 3;
    static constexpr std::chrono::milliseconds kMinStalePeriodBound{60};
    /// Grab timeout of the capture loops, ms, [1, 100]. The threaded watchdog has its own thread
    /// that wakes at each stream's deadline (and at once on a Gone or a resumed stream); with an
    /// injected clock, and in sequential mode, it checks every poll_period instead.
    std::chrono::milliseconds poll_period{20};
    /// Threaded: ask for SCHED_FIFO at this priority, [1, 99], for the pipeline thread and the
    /// watchdog thread; 0 = do not ask (default). Refused without CAP_SYS_NICE or an RLIMIT_RTPRIO
    /// >= it: the thread keeps the normal policy and realtime_status() says why (never fatal).
    int realtime_priority = 0;

    static Params live();      ///< threaded, DropOldest
    static Params playback();  ///< threaded, lossless
    std::vector<std::string> validate() const;
  };

  using FrameCallback = std::function<void(const FrameSet&)>;
  /// Also sees dual mode's earlier depth frames of the reference period (SensorSync slots 1..,
  /// `period.count` = 0 outside dual mode); they travel with the FrameSet through the queue.
  using PeriodFrameCallback = std::function<void(const FrameSet&, const DepthPeriod& period)>;
  using EventCallback = std::function<void(const DriverEvent&)>;
  /// Driver clock (ns); default steady_now. Tests inject a fake one.
  using Clock = std::function<Timestamp()>;

  /// Throws ConfigError (Params, SensorSync::Params, or the SensorSet not matching the sync's
  /// enabled streams). Callbacks run on the pipeline thread (Threaded) or the caller's
  /// (Sequential); the event callback runs on the watchdog thread for NoData/DataResumed
  /// (Threaded), on a capture thread for SourceGone/SourceError/Unmatched, never concurrently with
  /// itself.
  Driver(Params params, SensorSync::Params sync, SensorSet sensors, FrameCallback on_frame,
         EventCallback on_event = {}, Clock clock = {});
  /// As above, the callback also given the DepthPeriod (dual mode's second depth frame).
  Driver(Params params, SensorSync::Params sync, SensorSet sensors, PeriodFrameCallback on_frame,
         EventCallback on_event = {}, Clock clock = {});
  ~Driver();  ///< stops and joins
  Driver(const Driver&) = delete;
  Driver& operator=(const Driver&) = delete;

  /// Sequential mode only: one step (read one sample or batch, deliver what became ready, check
  /// staleness). Returns false once every source is gone and everything has been delivered.
  bool spin_once();
  /// Runs to the end (every source gone and delivered) or until stop(). Threaded: starts the
  /// threads and joins them; Sequential: loops spin_once(). An exception from the frame callback
  /// stops the run and is rethrown here (threaded: after every thread has been joined). Threaded,
  /// an exception from a source's grab() marks that stream gone (SourceGone event with the message)
  /// and the run goes on; sequential, it propagates from spin_once() to the caller.
  void spin();
  /// Thread-safe; makes spin() return soon.
  void stop();
  /// Optional, set before spin(): called with every FrameSet the sync completes (Ready), in order,
  /// *before* the queue (so frames the queue later drops reach it too), on the thread that
  /// completed it (a capture thread, or the caller's in sequential mode), never concurrently with
  /// itself. It must not block: the capture threads wait for it. LiveRunner hands the frames to a
  /// LiveRecorder this way (trav-run --record while live).
  void set_frame_tap(FrameCallback tap);

  struct Stats {
    std::uint64_t delivered = 0;      ///< FrameSets given to the callback
    std::uint64_t queue_dropped = 0;  ///< FrameSets discarded by the queue policy
    std::uint64_t unmatched = 0;      ///< reference frames answered Never
    std::uint64_t forced_drops = 0;   ///< samples dropped by a stuck sequential Block push
  };
  Stats stats() const;
  /// What came of Params::realtime_priority once the pipeline thread started: empty (not asked or
  /// not started yet), "SCHED_FIFO priority N", or "not granted: <reason>".
  std::string realtime_status() const;
  /// True while some stream is in NoData.
  bool no_data() const { return no_data_count_.load() > 0; }
  const SensorSync& sync() const { return *sync_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::unique_ptr<SensorSync> sync_;
  std::atomic<int> no_data_count_{0};
};

}  // namespace trav
