#pragma once
/// \file sensor_sync.hpp
/// SensorSync: loose synchronisation of colour, depth, stereo and IMU streams into FrameSets, after
/// the Sound of Vision acquisition design (docs/live.md has the full policy):
///  - every sample carries a steady-clock stamp taken at capture;
///  - the slowest enabled image stream (by nominal rate; ties: stereo, colour, depth) is the time
///    reference; each of its frames (stamp t, nominal period P) produces one answer;
///  - another image stream S (period P_S) contributes, per reference frame, k = round(P / P_S)
///    frames: slot j (j = 0..k-1) takes the frame nearest to t - j P_S within +-tolerance * P_S
///    (dual mode: the two 30 fps depth frames of a 15 fps stereo period); slot 0 goes into the
///    FrameSet, the earlier slots into DepthPeriod;
///  - the IMU contributes the samples with stamp in (max(previous reference, t - imu_window), t];
///  - a decision for t is taken only once it cannot change: for every slot the stream's newest
///    sample is at least as far past the slot centre as the best candidate is from it (so a frame
///    at or after the centre settles it at once; one just before it waits for the next frame;
///    with close_on_reach = false every slot waits for a frame past centre + tolerance), the
///    IMU has a sample at or after t + imu_reorder_periods IMU periods, or the stream is gone or
///    (live) has stalled longer than `stall_timeout` in data time. Each stream's samples arrive in
///    stamp order from its source, so the decision depends on the data only, not on thread timing:
///    that is what makes threaded and sequential runs identical.
///
/// Memory: one fixed-capacity ring per stream, allocated at construction; image buffers are copied
/// into ring-owned buffers on push and *exchanged* with the caller's FrameSet on pop, so the steady
/// state allocates nothing. Thread-safe: push() from any thread, pop() from any thread.

#include <array>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "traversable/bounded_queue.hpp"
#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/frame_set_source.hpp"
#include "traversable/sensor_source.hpp"
#include "traversable/types.hpp"

namespace trav {

enum class StreamId : std::uint8_t { Color = 0, Depth = 1, Stereo = 2, Imu = 3 };
constexpr std::size_t kStreamCount = 4;
TRAV_EXPORT const char* to_string(StreamId id);

/// Per-stream health, as reported by SensorSync::health().
struct StreamHealth {
  bool enabled = false;
  bool gone = false;              ///< mark_gone() was called
  bool stalled = false;           ///< no sample for longer than stall_timeout in data time
  std::uint64_t received = 0;     ///< samples accepted into the ring
  std::uint64_t missed = 0;       ///< device drops estimated from stamp gaps (gap / period - 1)
  std::uint64_t overflow = 0;     ///< samples discarded by the ring overflow policy
  std::uint64_t late = 0;         ///< samples that arrived after their window was decided
  std::uint64_t duplicates = 0;   ///< samples with a stamp already held
  std::uint64_t clock_steps = 0;  ///< stamp jumps larger than clock_step (either direction)
  std::uint64_t flushed = 0;      ///< pending samples discarded by a backward clock step
  std::uint64_t unmatched = 0;    ///< reference frames answered Never because of this stream
  double rate_hz = 0.0;           ///< measured rate from stamp intervals (exponential average)
  double worst_jitter = 0.0;      ///< max |interval - period| / period over intervals < 1.5 periods
  Timestamp last_stamp = 0;       ///< newest sample stamp, ns (0 = none yet)
  Timestamp last_arrival = 0;     ///< caller clock at the newest push, ns (0 = none yet)
  /// `now` - last_arrival, ns, on the caller's clock; -1 before the first sample.
  Timestamp last_sample_age(Timestamp now) const {
    return last_arrival == 0 ? -1 : now - last_arrival;
  }
};

/// Earlier depth frames of the reference period (dual mode), see the file comment.
struct DepthPeriod {
  static constexpr std::size_t kMax = 4;
  std::size_t count = 0;
  std::array<cv::Mat, kMax> depth;      ///< CV_32FC1 metres, slots 1..count
  std::array<Timestamp, kMax> stamp{};  ///< ns
};

class TRAV_EXPORT SensorSync {
 public:
  /// One stream's configuration.
  struct StreamParams {
    double rate_hz = 0.0;      ///< nominal rate, Hz; 0 = stream not used; else (0, 2000]
    bool required = true;      ///< a reference frame without this stream is answered Never
    std::size_t capacity = 8;  ///< ring size, samples, [2, 65536]
  };
  struct Params {
    StreamParams color{0.0, true, 8};
    StreamParams depth{0.0, true, 8};
    StreamParams stereo{0.0, true, 8};
    /// The IMU is optional by default: a frame without IMU samples goes out with an empty window
    /// and the pipeline reports NoImu (unknown), which is better than no answer at all.
    StreamParams imu{0.0, false, 1024};
    /// Fraction of a stream's period a matched frame may be away from its expected stamp, and the
    /// jitter tolerated before an interval counts as a gap, (0, 0.5].
    double tolerance = 0.25;
    /// ns of data time (newest stamp of any stream minus a stream's newest stamp) after which a
    /// stream counts as stalled and windows waiting for it are closed; 0 = never (lossless
    /// playback, where only mark_gone() closes windows), else >= 1 ms.
    Timestamp stall_timeout = 200'000'000;
    /// Longest IMU window, in reference periods, [1, 100]. Bounds the window after a gap or a step.
    double imu_window_periods = 2.0;
    /// IMU periods to wait past a reference stamp before closing its IMU window, [0, 10]: IMU
    /// transports batch and may reorder neighbouring samples; 1 period tolerates a sample arriving
    /// one place late, at a latency cost of one IMU period (2.5-10 ms at 400-100 Hz).
    double imu_reorder_periods = 1.0;
    /// ns; a stamp jump larger than this (forwards or backwards) is a clock step. Backwards, the
    /// stream's pending samples are flushed and its ordering restarts. > 0.
    Timestamp clock_step = kNanosPerSecond;
    /// What a full ring does. Block makes push() answer Rejected; the caller waits with
    /// wait_for_space() and retries (the driver does this in lossless mode).
    OverflowPolicy overflow = OverflowPolicy::DropOldest;
    /// Close an image stream's slot as soon as no later frame can be nearer to its centre (the
    /// stream's newest stamp is at least as far past the centre as the best candidate is from it;
    /// in particular as soon as a frame stamped at or after t has arrived): samples of one stream
    /// arrive in stamp order. Saves up to one period of that stream in latency and gives the same
    /// answers; false waits for a frame past centre + tolerance (the conservative rule).
    bool close_on_reach = true;

    /// Structure mode: colour 30 fps + depth 30 fps + IMU 100 Hz.
    static Params structure();
    /// Stereo mode: stereo pair 15 fps + IMU 200 Hz.
    static Params stereo_only();
    /// Dual mode: stereo 15 fps (reference) + depth 30 fps (two per stereo frame) + IMU 200 Hz.
    static Params dual();
    /// Every violated rule, one string each.
    std::vector<std::string> validate() const;
  };

  enum class PushResult : std::uint8_t {
    Accepted,       ///< stored
    DroppedOldest,  ///< stored, the oldest held sample was discarded (DropOldest, ring full)
    Rejected,       ///< not stored: ring full under DropNewest or Block
    Duplicate,      ///< not stored: same stamp as a held sample
    Late,           ///< not stored: its window was already decided
    Disabled,       ///< not stored: the stream is not configured
  };

  enum class Answer : std::uint8_t {
    Ready,   ///< `out` holds the FrameSet of the oldest pending reference frame
    NotYet,  ///< waiting for data
    Never,   ///< the oldest reference frame can never be completed (a required stream has no frame
             ///< for it, or is gone), or the reference stream is gone and nothing is pending;
             ///< out.stamp/stamp_str name the frame (when there is one) and out.error says why
  };

  /// Throws ConfigError listing every violated rule.
  explicit SensorSync(Params params);
  ~SensorSync();
  SensorSync(const SensorSync&) = delete;
  SensorSync& operator=(const SensorSync&) = delete;

  /// Copies `frame` into the stream's ring. `arrival` is the caller's clock at push (steady ns) for
  /// health; it does not influence matching.
  /// `dropped_stamp` (optional): on DroppedOldest, the stamp of the frame pushed out of the ring.
  PushResult push(StreamId id, const StreamFrame& frame, Timestamp arrival = 0,
                  Timestamp* dropped_stamp = nullptr);
  PushResult push(const ImuSample& sample, Timestamp arrival = 0);
  /// The stream ended or its device is lost: windows waiting for it close now.
  void mark_gone(StreamId id);

  /// Answers for the oldest pending reference frame (see Answer). Ready exchanges image buffers
  /// with `out` (do not keep out's previous image headers) and fills `period` when given.
  Answer pop(FrameSet& out, DepthPeriod* period = nullptr);

  /// Waits until the stream's ring has space (or `timeout`); true when it has.
  bool wait_for_space(StreamId id, std::chrono::nanoseconds timeout);

  StreamHealth health(StreamId id) const;
  /// The reference stream chosen from the Params.
  StreamId reference() const { return reference_; }
  const Params& params() const { return params_; }
  /// Samples currently held by a stream's ring (never exceeds its capacity).
  std::size_t held(StreamId id) const;
  /// Reference frames answered so far (Ready + Never).
  std::uint64_t decided() const;
  /// True when the reference stream is gone and every frame it delivered has been answered: no
  /// further answer will be Ready.
  bool finished() const;

 private:
  struct StreamRing;  // one stream's ring buffer and state (not "Stream": OpenCV forward-declares
                      // cv::cuda::Stream, and clang-tidy's forward-declaration check pairs them)
  struct Decision;    // one reference frame's matches (sensor_sync.cpp)
  void note_sample(StreamRing& s, Timestamp t, Timestamp arrival);
  Answer decide_locked(FrameSet& out, DepthPeriod* period);
  void mark_stalls_locked(Timestamp t);
  bool match_locked(Decision& d);
  std::string missing_locked(Decision& d);
  void fill_locked(const Decision& d, FrameSet& out, DepthPeriod* period);
  void purge_locked(StreamRing& s, Timestamp before);

  Params params_;
  StreamId reference_ = StreamId::Color;
  mutable std::mutex mutex_;
  std::condition_variable space_;
  std::array<std::unique_ptr<StreamRing>, kStreamCount> streams_;
  bool have_prev_ref_ = false;
  Timestamp prev_ref_ = 0;
  Timestamp first_stamp_ = 0;  // origin of stall measurement: first stamp, moved by forward steps
  bool have_first_ = false;
  std::uint64_t decided_ = 0;
};

/// The physical sources of one rig, each optional (null = not present).
struct SensorSet {
  std::unique_ptr<ImageStreamSource> color, depth, stereo;
  std::unique_ptr<ImuSource> imu;
};

/// Adapts a SensorSet + SensorSync into the FrameSetSource the pipeline consumes, pulling data in
/// one thread: each grab() reads from the stream that lags furthest behind in time (the smallest
/// newest stamp; streams not read yet first) until the sync answers. Ready -> Ok; Never for a frame
/// -> FrameError (out.error says why, the pipeline reports unknown); reference stream gone -> End.
class TRAV_EXPORT SyncedSource final : public FrameSetSource {
 public:
  /// `calib` describes the cameras (colour size is checked by FrameSetSource::grab()). `poll`
  /// is the per-read timeout handed to live sources.
  SyncedSource(SensorSet sensors, SensorSync::Params sync, Calibration calib,
               std::chrono::nanoseconds poll = std::chrono::milliseconds(20));
  ~SyncedSource() override;
  const Calibration& calibration() const override { return calib_; }
  std::string describe() const override;
  const SensorSync& sync() const { return *sync_; }
  /// Earlier depth frames of the last Ready frame's period (dual mode).
  const DepthPeriod& depth_period() const { return period_; }

 protected:
  Grab do_grab(FrameSet& out) override;

 private:
  class Pump;
  std::unique_ptr<Pump> pump_;
  std::unique_ptr<SensorSync> sync_;
  Calibration calib_;
  DepthPeriod period_;
};

}  // namespace trav
