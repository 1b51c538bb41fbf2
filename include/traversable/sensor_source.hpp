#pragma once
/// \file sensor_source.hpp
/// Live sensor streams before synchronisation: one camera stream (colour, depth or a stereo pair)
/// or one IMU, each grabbed on its own (typically by its own capture thread in trav::Driver) and
/// pushed into trav::SensorSync, which assembles FrameSets.
///
/// Non-virtual interface (STYLE.md): the public grab() checks what every backend must guarantee
/// (strictly increasing timestamps, image type and size) and then calls the protected do_grab().
/// Once a backend has reported Gone, grab() keeps answering Gone without touching the backend
/// again.
///
/// Timestamps: steady-clock nanoseconds (std::chrono::steady_clock) at capture. A device that has
/// its own clock is mapped onto the steady clock with DeviceClockMapper (below): the offset
/// steady - device is estimated as the minimum of (arrival time - device time) over a sliding
/// window, because transport latency only ever adds to the arrival time, so the smallest difference
/// is the one with the least latency and the best estimate of the true offset.

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "traversable/export.hpp"
#include "traversable/types.hpp"

namespace trav {

/// What one grab() produced.
enum class SourceStatus : std::uint8_t {
  Ok,      ///< data was delivered
  NotYet,  ///< nothing arrived within the timeout; try again
  Gone,    ///< the device is lost or the stream ended; final, every later grab() says Gone too
  Error,   ///< this grab failed or broke the contract (last_error() says why); later grabs may work
};
TRAV_EXPORT const char* to_string(SourceStatus status);

/// The kind of image a camera stream carries.
enum class StreamKind : std::uint8_t {
  Color,   ///< CV_8UC3 BGR
  Depth,   ///< CV_32FC1 metres, 0 = no measurement (backends convert uint16 with the depth scale)
  Stereo,  ///< a rectified pair: `image` left, `right` right, both CV_8UC1, same size
};
TRAV_EXPORT const char* to_string(StreamKind kind);

/// One frame of one camera stream.
struct StreamFrame {
  Timestamp stamp = 0;         ///< ns, steady clock at capture (device clock already mapped)
  std::string stamp_str;       ///< the stamp as the device or recording gave it; may be empty
  cv::Mat image;               ///< see StreamKind for the type
  cv::Mat right;               ///< Stereo only: right image; empty otherwise
  std::uint64_t sequence = 0;  ///< device frame counter when known (0 = unknown)
};

/// One camera device stream (colour, depth or stereo pair).
class TRAV_EXPORT ImageStreamSource {
 public:
  virtual ~ImageStreamSource() = default;
  ImageStreamSource(const ImageStreamSource&) = delete;
  ImageStreamSource& operator=(const ImageStreamSource&) = delete;

  /// Waits at most `timeout` for the next frame and writes it into `out` (buffers reused where the
  /// backend can; do not keep `out`'s image headers past the next grab). Returns Error with
  /// last_error() set when the backend's frame has the wrong type or size or a stamp that does not
  /// increase; the frame is then not delivered.
  SourceStatus grab(StreamFrame& out, std::chrono::nanoseconds timeout);

  virtual StreamKind kind() const = 0;
  /// Size every frame has; an empty size means "any" (checked only for type then).
  virtual cv::Size frame_size() const = 0;
  /// "openni2:URI/depth", "mem:color", ...
  virtual std::string describe() const = 0;
  /// Why the last grab() returned Error or Gone.
  const std::string& last_error() const { return last_error_; }
  /// Frames refused by the contract check so far.
  std::uint64_t rejected() const { return rejected_; }

 protected:
  ImageStreamSource() = default;
  virtual SourceStatus do_grab(StreamFrame& out, std::chrono::nanoseconds timeout) = 0;
  /// Backends set the reason before returning Error or Gone.
  void set_error(std::string message) { last_error_ = std::move(message); }

 private:
  bool gone_ = false;
  bool have_last_ = false;
  Timestamp last_stamp_ = 0;
  std::uint64_t rejected_ = 0;
  std::string last_error_;
};

/// One inertial measurement unit.
class TRAV_EXPORT ImuSource {
 public:
  virtual ~ImuSource() = default;
  ImuSource(const ImuSource&) = delete;
  ImuSource& operator=(const ImuSource&) = delete;

  /// Clears `out` and fills it with the samples that arrived within `timeout` (capacity reused).
  /// Samples that break the contract (stamp not after the previous delivered one, non-finite
  /// values) are removed and counted in rejected(); if every sample was removed the answer is
  /// Error. Ok means `out` holds at least one sample.
  SourceStatus grab(std::vector<ImuSample>& out, std::chrono::nanoseconds timeout);

  /// "lpms:/dev/ttyUSB0", "mpu6050:/dev/i2c-1", ...
  virtual std::string describe() const = 0;
  /// True when samples carry gyro readings.
  virtual bool has_gyro() const = 0;
  const std::string& last_error() const { return last_error_; }
  std::uint64_t rejected() const { return rejected_; }

 protected:
  ImuSource() = default;
  /// Appends the new samples to `out` (which grab() cleared).
  virtual SourceStatus do_grab(std::vector<ImuSample>& out, std::chrono::nanoseconds timeout) = 0;
  void set_error(std::string message) { last_error_ = std::move(message); }

 private:
  bool gone_ = false;
  bool have_last_ = false;
  Timestamp last_stamp_ = 0;
  std::uint64_t rejected_ = 0;
  std::string last_error_;
};

/// Maps a device clock onto the steady clock (see the file comment): offset = min over the last
/// `window` samples of (arrival - device). The mapped stamps never go backwards: when a new,
/// smaller offset appears the output is held at the previous stamp + 1 ns until it catches up. A
/// device clock that jumps backwards by more than `reset_after` (device reboot, counter wrap)
/// restarts the estimate.
class TRAV_EXPORT DeviceClockMapper {
 public:
  struct Params {
    std::size_t window = 256;                 ///< samples in the min-filter, [1, 4096]
    Timestamp reset_after = kNanosPerSecond;  ///< ns, device-clock backward jump that restarts, > 0
    /// Every problem ("DeviceClockMapper::Params::<field> = <value>: must be ..."); empty when
    /// valid. The constructor throws ConfigError listing them.
    std::vector<std::string> validate() const;
  };
  DeviceClockMapper();
  explicit DeviceClockMapper(Params params);
  /// `device` in device ns, `arrival` steady-clock ns when the sample was read. Returns steady ns.
  Timestamp map(Timestamp device, Timestamp arrival);
  /// Current offset estimate (steady - device), ns; 0 before the first sample.
  Timestamp offset() const { return offset_; }
  std::uint64_t resets() const { return resets_; }

 private:
  Params params_;
  std::vector<Timestamp> diffs_;  // ring of arrival - device, fixed capacity
  std::size_t next_ = 0, count_ = 0;
  bool have_last_ = false;
  Timestamp last_device_ = 0, last_out_ = 0, offset_ = 0;
  std::uint64_t resets_ = 0;
};

/// steady_clock now, ns.
inline Timestamp steady_now() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// Plays frames held in memory (tests, the simulator, replaying a decoded recording). After the
/// last frame it answers Gone, or NotYet forever when `stall_at_end` (a device that stops
/// delivering without disconnecting). With `realtime` it paces frames by their stamps relative to
/// the first one, sleeping at most `timeout` per grab.
class TRAV_EXPORT MemoryImageStream final : public ImageStreamSource {
 public:
  struct Params {
    bool stall_at_end = false;
    bool realtime = false;
    /// Every problem; two flags have none, so always empty (kept so every Params answers alike).
    std::vector<std::string> validate() const;
  };
  MemoryImageStream(StreamKind kind, cv::Size size, std::vector<StreamFrame> frames);
  MemoryImageStream(StreamKind kind, cv::Size size, std::vector<StreamFrame> frames, Params params);
  StreamKind kind() const override { return kind_; }
  cv::Size frame_size() const override { return size_; }
  std::string describe() const override;

 protected:
  SourceStatus do_grab(StreamFrame& out, std::chrono::nanoseconds timeout) override;

 private:
  StreamKind kind_;
  cv::Size size_;
  std::vector<StreamFrame> frames_;
  Params params_;
  std::size_t next_ = 0;
  Timestamp wall_start_ = 0;
};

/// Plays IMU samples held in memory, `batch` samples per grab (same end and pacing rules as
/// MemoryImageStream).
class TRAV_EXPORT MemoryImuSource final : public ImuSource {
 public:
  struct Params {
    std::size_t batch = 4;  ///< samples per grab, [1, 1 << 20]
    bool stall_at_end = false;
    bool realtime = false;
    /// Every problem ("MemoryImuSource::Params::batch = 0: must be in [1, 1048576]"); empty when
    /// valid. The constructor throws ConfigError listing them.
    std::vector<std::string> validate() const;
  };
  explicit MemoryImuSource(std::vector<ImuSample> samples);
  MemoryImuSource(std::vector<ImuSample> samples, Params params);
  std::string describe() const override { return "mem:imu"; }
  bool has_gyro() const override;

 protected:
  SourceStatus do_grab(std::vector<ImuSample>& out, std::chrono::nanoseconds timeout) override;

 private:
  std::vector<ImuSample> samples_;
  Params params_;
  std::size_t next_ = 0;
  Timestamp wall_start_ = 0;
};

}  // namespace trav
