#pragma once
/// \file recording.hpp
/// Recordings (`rec:DIR`): a TUM-compatible folder written by RecordingWriter (trav-run --record)
/// and played back frame by frame by RecordingSource. Exact layout in docs/formats.md:
///
///     DIR/calib.yaml                      mandatory
///     DIR/rgb.txt       rgb/<stamp>.png   colour, 8-bit (the reference stream when present)
///     DIR/depth.txt     depth/<stamp>.png uint16, metres / calib depth.scale, 0 = none
///     DIR/ir_left.txt   ir_left/<stamp>.png, ir_right.txt ir_right/<stamp>.png   8-bit, optional
///     DIR/imu.txt       "timestamp ax ay az [gx gy gz]"  m/s^2, rad/s, IMU frame
///     DIR/gt/<stamp>.png                  ground-truth mask (255 traversable), optional
///
/// Crash safety: per frame the writer first writes the image files, then appends the list lines
/// (imu, depth, ir, and the reference list last); every N frames it makes them durable (see
/// Options::sync_every_frames). The reader ignores a final line without '\n'. A recording cut off
/// at any moment is readable up to its last complete frame.

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/frame_set_source.hpp"
#include "traversable/types.hpp"

namespace trav {

struct RecordingOptions {
  /// s, largest |reference stamp - depth/IR stamp| for a pair to be associated; > 0. The reader
  /// also never associates further than 0.49 of the median reference period, so that a frame
  /// recorded without depth does not borrow its neighbour's.
  double max_association_dt_s = 0.05;
  /// s, IMU window of the first frame: samples in (stamp - imu_window_s, stamp]; > 0.
  double imu_window_s = 0.1;

  /// Every violated rule ("RecordingOptions::imu_window_s = 0: must be > 0"). Empty = valid.
  TRAV_EXPORT std::vector<std::string> validate() const;
};

/// Plays a recording back. The reference stream is colour (rgb.txt) when it has frames, else the
/// left stereo image (ir_left.txt). Per frame: the nearest depth and IR frames within the
/// association tolerance, IMU samples in (previous reference stamp, stamp] (gyro when imu.txt has
/// it), and gt/<stamp>.png when it exists. Stamps strings are kept exactly as written. Fatal at
/// construction: missing folder or calib.yaml (unless overridden), malformed list lines
/// (file:line), stamps not increasing -> InputError/ConfigError. Per frame: missing/corrupt image,
/// wrong size or type -> Grab::FrameError.
class TRAV_EXPORT RecordingSource : public FrameSetSource {
 public:
  /// `calib_override`: preset name or calib.yaml path replacing DIR/calib.yaml; may be empty.
  explicit RecordingSource(const std::string& dir, const std::string& calib_override = "",
                           LogSink* log = nullptr, RecordingOptions options = {});
  ~RecordingSource() override;

  const Calibration& calibration() const override;
  std::string describe() const override;  ///< "rec:<dir>"
  std::optional<std::size_t> size() const override;
  bool seek(std::size_t index) override;
  bool seek_stamp(Timestamp stamp) override;
  bool has_ground_truth() const override;

 protected:
  Grab do_grab(FrameSet& out) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writes FrameSets as a recording. Not thread-safe; one writer per folder.
class TRAV_EXPORT RecordingWriter {
 public:
  struct Options {
    /// Durability point every N frames; 0 = never (the OS writes back on its own). Every frame's
    /// lines are handed to the OS with write() right after its images, so a *process* crash never
    /// loses a complete frame. Against power loss, at every Nth frame the images written so far are
    /// flushed (syncfs) before that frame's list lines, and the lists are fsynced after them: every
    /// frame up to the last sync point is complete on disk; later ones may come back as per-frame
    /// errors. 30 (~1 s at 30 fps) amortises the ~8 ms per flush of this class of disk
    /// (docs/formats.md); 1 = strict, at ~+30 ms per frame measured here.
    int sync_every_frames = 30;
    /// zlib level for PNGs, 0..9, with the RLE strategy. Level 1: ~23 ms CPU and ~0.57 MB per
    /// colour + depth frame measured here; level 0 (stored, by our own encoder): ~3 ms and 1.5 MB.
    int png_compression = 1;
    /// Allow writing into a folder that already holds a recording (its lists are replaced).
    bool overwrite = false;

    /// Every violated rule. Empty = valid.
    TRAV_EXPORT std::vector<std::string> validate() const;
  };

  /// Creates `dir` (and parents) and writes calib.yaml. The depth saved in a recording is
  /// registered to colour (FrameSet contract), so calib.yaml is written with
  /// depth.registered_to_color = 1. Throws ConfigError for bad options or calibration, InputError
  /// when the folder cannot be created or already holds a recording (rgb.txt or ir_left.txt
  /// present) and !overwrite.
  RecordingWriter(const std::string& dir, const Calibration& calib, Options options);
  RecordingWriter(const std::string& dir, const Calibration& calib);
  ~RecordingWriter();  ///< calls close(), swallowing errors
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  /// Appends one frame. Throws InputError (naming the file) when an image or list cannot be
  /// written, when an image has the wrong type (colour CV_8UC3, depth CV_32FC1, IR and gt CV_8UC1),
  /// when the stamp does not increase, or after close(). IMU samples already written (stamp <= the
  /// last one) are skipped, so overlapping windows are fine. Depth is quantised to uint16 with
  /// calib depth.scale: NaN, inf, <= 0 -> 0 (none); beyond 65535 units -> clamped to 65535 (counted
  /// in clamped_depth_pixels()).
  void write(const FrameSet& frame);
  /// Flushes, fsyncs and closes the list files. Idempotent.
  void close();

  std::size_t frames_written() const;
  /// Depth pixels beyond the uint16 range (65535 * scale metres) that were clamped, over all
  /// frames.
  std::size_t clamped_depth_pixels() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace trav
