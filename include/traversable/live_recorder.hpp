#pragma once
/// \file live_recorder.hpp
/// Recording while live (`trav-run --source <live> --record DIR`, docs/live_run.md). Writing one
/// 640x480 colour + depth frame costs ~24 ms of CPU (PNG level 1, docs/formats.md), most of a 30
/// fps period, so it cannot run on the pipeline thread. LiveRecorder owns one writer thread behind
/// a bounded queue of preallocated FrameSets:
///
///   driver (the thread that completed a FrameSet) --offer(): copy into a free slot--> queue
///        --> writer thread: RecordingWriter::write (images first, list lines after)
///
/// offer() never waits for the writer: when every slot is full the frame is *dropped*, counted,
/// logged (LogSink, Warn, first drop and every 30th after) and listed in DIR/dropped.txt, so a
/// recording never loses frames silently. Frames captured but not recorded for another reason are
/// listed there too: `unmatched` (the sync could not complete them, note_unmatched()) and
/// `frame_error` (offered with an error). The recording format and its crash tolerance are
/// RecordingWriter's (docs/formats.md); dropped.txt is an extra file a reader may ignore.
///
/// The thread is started by start() and joined by finish() (or the destructor): the owner
/// (LiveRunner) decides when. Not a stage: no stage starts a thread.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/log.hpp"
#include "traversable/recording.hpp"
#include "traversable/types.hpp"

namespace trav {

class TRAV_EXPORT LiveRecorder {
 public:
  struct Params {
    /// FrameSets waiting for the writer, [1, 256]. Each holds its images (~2.1 MB at 640x480
    /// colour + depth), allocated once. 16 (~0.5 s at 30 fps) rides out a slow fsync or a burst of
    /// load; a disk or CPU that is slower on average drops frames whatever the depth.
    std::size_t queue_capacity = 16;
    /// RecordingWriter options; live default PNG level 0 (stored), see default_writer().
    RecordingWriter::Options writer = default_writer();
    /// RecordingWriter's defaults with png_compression = 0: ~2 ms of CPU per 640x480 colour +
    /// depth frame instead of 26-32 ms at level 1 (measured live, docs/live_run.md), i.e. ~0.06
    /// instead of ~0.9 of a core at 30 fps, next to the pipeline on 2 cores; the price is ~2.7x the
    /// bytes (1.47 MB per frame, ~44 MB/s). Level 1 for storage slower than that.
    static RecordingWriter::Options default_writer();
    /// Every violated rule, "LiveRecorder::Params::field = value: must be ..."; empty when valid.
    std::vector<std::string> validate() const;
  };

  /// Creates the recording (RecordingWriter: folder, calib.yaml) and DIR/dropped.txt, and
  /// allocates the queue. Throws ConfigError (Params) or InputError (folder, as RecordingWriter).
  LiveRecorder(const std::string& dir, const Calibration& calib, Params params,
               LogSink* log = nullptr);
  ~LiveRecorder();  ///< finish(), swallowing errors
  LiveRecorder(const LiveRecorder&) = delete;
  LiveRecorder& operator=(const LiveRecorder&) = delete;

  /// Starts the writer thread. Callable once.
  void start();
  /// Any thread, never concurrently with itself (the Driver calls it under its drain lock): copies
  /// `frame` into a free slot (no allocation once the slots have their buffers) or, when none is
  /// free, drops it (counted, listed in dropped.txt). Never waits for the disk. A frame with
  /// `error` set is not recorded (counted as rejected). After finish(), frames are dropped.
  void offer(const FrameSet& frame);
  /// Any thread: a frame captured live that never reached offer() because the sync could not
  /// complete it (Driver's Unmatched event). Listed in dropped.txt as `<stamp> unmatched` and
  /// counted in Stats::unmatched; never waits for the disk.
  void note_unmatched(Timestamp stamp);
  /// Any thread: a frame captured live that never reached the sync's decision (Driver's Lost
  /// event): pushed out of a full sync ring (`late` false, listed as `sync_ring_full`) or refused
  /// as late (`late` true, listed as `late`). Counted in Stats::lost; never waits for the disk.
  void note_lost(Timestamp stamp, bool late);
  /// Writes what is queued, joins the thread, lists every dropped frame in dropped.txt, closes
  /// the recording. Idempotent. Errors of the writer (disk full ...) are not thrown: they stop the
  /// recording, are logged, and are in stats().error.
  void finish();

  struct Stats {
    std::uint64_t offered = 0;  ///< frames given to offer()
    std::uint64_t written = 0;  ///< frames in the recording
    std::uint64_t dropped =
        0;  ///< frames not recorded because the queue was full (or after an error)
    std::uint64_t rejected =
        0;  ///< frames with an error (nothing to record), listed as frame_error
    std::uint64_t unmatched = 0;  ///< note_unmatched() calls, listed as unmatched
    std::uint64_t lost = 0;       ///< note_lost() calls, listed as sync_ring_full or late
    std::size_t max_queued = 0;   ///< most frames waiting at once
    double write_cpu_s = 0.0;     ///< writer thread CPU time spent in RecordingWriter::write, s
    double write_wall_s =
        0.0;  ///< wall time of those writes, s (much larger: waiting for a core or the disk)
    std::string error;  ///< the writer's error that stopped the recording; empty if none
  };
  Stats stats() const;
  const std::string& dir() const;
  std::size_t queue_capacity() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trav
