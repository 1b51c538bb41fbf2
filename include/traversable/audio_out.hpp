#pragma once
/// \file audio_out.hpp
/// trav::audio's implementations of trav::CueSink (cue_sink.hpp), the audio end of trav::RunLoop:
///  - OfflineAudio: an AudioRenderer whose timeline follows the frame stamps (RunLoop calls
///    advance() with each frame's stamp step), written to a stereo WAV file -- deterministic, the
///    same file for the same frames;
///  - LiveAudio: an AudioRenderer rendered in real time on its own thread (optionally SCHED_FIFO)
///    to the default playback device when there is one and/or to a WAV file.
/// The instrument profile follows the sonifier's sector count (AudioRenderer::Params::for_sectors:
/// 1..7); any other count is refused at construction with the reason.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "traversable/audio_export.hpp"
#include "traversable/audio_renderer.hpp"
#include "traversable/cue_sink.hpp"

namespace trav {

class TRAV_AUDIO_EXPORT OfflineAudio final : public CueSink {
 public:
  /// Throws ConfigError ("sonify.sectors = N: ...") for a sector count without a profile,
  /// InputError when the WAV file cannot be created.
  OfflineAudio(const std::string& wav_path, int sectors);
  ~OfflineAudio() override;
  void stop() override;
  void update(const std::vector<Cue>& cues, bool no_data) override;
  void update_hazards(const std::vector<Obstacle>& obstacles) override;
  void announce_door(const Door& door) override;
  /// Renders round(seconds * rate) frames and writes them (the buffer is reused).
  void advance(double seconds) override;
  int sample_rate_hz() const { return renderer_.sample_rate_hz(); }
  /// Door announcements started so far (announce_door() calls the renderer did not refuse).
  int doors_announced() const { return doors_announced_; }

 private:
  AudioRenderer renderer_;
  WavFileSink wav_;
  std::vector<float> buffer_;
  int doors_announced_ = 0;
};

class TRAV_AUDIO_EXPORT LiveAudio final : public CueSink {
 public:
  /// Opens the default playback device (none: device_status() says why and the run goes on with
  /// the WAV file only, or silent) and, with a path, the WAV file. `rt_priority` in [1, 99] asks
  /// SCHED_FIFO for the render thread (0: normal scheduling). Throws as OfflineAudio.
  LiveAudio(const std::string& wav_path, int rt_priority, int sectors);
  ~LiveAudio() override;
  /// Starts the render thread (nothing to render to: no thread).
  void start() override;
  /// Joins the render thread and closes the WAV file.
  void stop() override;
  void update(const std::vector<Cue>& cues, bool no_data) override;
  void update_hazards(const std::vector<Obstacle>& obstacles) override;
  void announce_door(const Door& door) override;
  /// The opened device's name, or why there is none (e.g. "no playback device (...)").
  const std::string& device_status() const { return device_status_; }
  bool has_device() const { return device_ != nullptr; }
  /// What came of the SCHED_FIFO request (after start(); empty when not asked or not started).
  std::string realtime_status();
  static constexpr std::size_t kChunk = 1024;  ///< frames rendered per step at most
  /// Frames rendered ahead of the wall clock when playing to a device (20 ms at 48 kHz: two of
  /// DeviceSink's 480-frame buffers), so the device does not run dry between the 10 ms steps.
  static constexpr std::int64_t kLeadFrames = 960;
  /// Frames dropped from the device's queue at no-data changes so far (0 without a device).
  std::int64_t discarded_frames() const { return discarded_.load(); }

 private:
  void loop();

  AudioRenderer renderer_;
  std::mutex mutex_;  // guards renderer_ between the run's threads and the render thread
  // Wakes the render thread when the no-data state changes (or on stop), so an alarm is rendered
  // on the event, not at the next 10 ms step.
  std::condition_variable wake_;
  bool no_data_ = false;
  bool changed_ = false;
  std::unique_ptr<DeviceSink> device_;
  std::unique_ptr<WavFileSink> wav_;
  std::string device_status_;
  std::vector<float> buffer_;
  std::atomic<bool> running_{false};
  std::atomic<std::int64_t> discarded_{0};
  std::thread thread_;
  int rt_priority_ = 0;
  std::string rt_status_;
};

}  // namespace trav
