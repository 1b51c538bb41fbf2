// OfflineAudio and LiveAudio (audio_out.hpp): the CueSinks of trav::RunLoop.
#include "traversable/audio_out.hpp"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstring>

#include "traversable/errors.hpp"

namespace trav {
namespace {

AudioRenderer make_renderer(int sectors) {
  try {
    return AudioRenderer(AudioRenderer::Params::for_sectors(sectors));
  } catch (const ConfigError& e) {
    throw ConfigError("sonify.sectors = " + std::to_string(sectors) + ": " + e.what());
  }
}

}  // namespace

OfflineAudio::OfflineAudio(const std::string& wav_path, int sectors)
    : renderer_(make_renderer(sectors)), wav_(wav_path, renderer_.sample_rate_hz()) {}

OfflineAudio::~OfflineAudio() = default;

void OfflineAudio::stop() { wav_.close(); }

void OfflineAudio::update(const std::vector<Cue>& cues, bool no_data) {
  renderer_.update(cues, no_data);
}

void OfflineAudio::update_hazards(const std::vector<Obstacle>& obstacles) {
  renderer_.update_hazards(obstacles);
}

void OfflineAudio::announce_door(const Door& door) {
  if (renderer_.announce_door(door)) ++doors_announced_;
}

void OfflineAudio::advance(double seconds) {
  const auto n = static_cast<std::size_t>(seconds * renderer_.sample_rate_hz() + 0.5);
  buffer_.resize(2 * n);
  renderer_.render(buffer_.data(), n);
  wav_.write(buffer_.data(), n);
}

LiveAudio::LiveAudio(const std::string& wav_path, int rt_priority, int sectors)
    : renderer_(make_renderer(sectors)), rt_priority_(rt_priority) {
  try {
    DeviceSink::Params p;
    p.sample_rate_hz = renderer_.sample_rate_hz();
    device_ = std::make_unique<DeviceSink>(p);
    device_status_ = device_->device_name();
  } catch (const InputError& e) {
    device_status_ = std::string("no playback device (") + e.what() + ")";
  }
  if (!wav_path.empty()) wav_ = std::make_unique<WavFileSink>(wav_path, renderer_.sample_rate_hz());
  buffer_.resize(2 * kChunk);
}

LiveAudio::~LiveAudio() { stop(); }

void LiveAudio::update(const std::vector<Cue>& cues, bool no_data) {
  bool wake = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    renderer_.update(cues, no_data);
    if (no_data != no_data_) {
      no_data_ = no_data;
      changed_ = true;
      wake = true;
    }
  }
  if (wake) wake_.notify_one();
}

void LiveAudio::update_hazards(const std::vector<Obstacle>& obstacles) {
  std::lock_guard<std::mutex> lock(mutex_);
  renderer_.update_hazards(obstacles);
}

void LiveAudio::announce_door(const Door& door) {
  std::lock_guard<std::mutex> lock(mutex_);
  renderer_.announce_door(door);
}

void LiveAudio::start() {
  if ((!device_ && !wav_) || running_.load()) return;
  running_.store(true);
  thread_ = std::thread([this] { loop(); });
}

void LiveAudio::stop() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    running_.store(false);
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
  if (wav_) wav_->close();
}

std::string LiveAudio::realtime_status() {
  std::lock_guard<std::mutex> lock(mutex_);
  return rt_status_;
}

void LiveAudio::loop() {
  if (rt_priority_ > 0) {
    sched_param sp{};
    sp.sched_priority = rt_priority_;
    const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    std::lock_guard<std::mutex> lock(mutex_);
    rt_status_ = err == 0 ? "SCHED_FIFO priority " + std::to_string(rt_priority_)
                          : std::string("not granted: ") + std::strerror(err) +
                                " (needs CAP_SYS_NICE or an rtprio limit)";
  }
  // Rendered on the wall clock: every 10 ms, what is due since the start (at most kChunk frames a
  // step, and never more than the device can take without dropping), kept kLeadFrames ahead of
  // the clock when there is a device so that it does not run dry between steps.
  // A change of the no-data state wakes the thread at once and is heard at once (issue 14: no data
  // must be heard within 200 ms of the event): the device's queue -- up to 40 ms of cues rendered
  // from data the run no longer has, and all of it after the render thread was starved -- is
  // dropped, the backlog of frames not rendered while starved is forgotten, and the new state is
  // rendered into the empty queue. The WAV file keeps every rendered frame.
  const std::int64_t lead = device_ ? kLeadFrames : 0;
  const auto t0 = std::chrono::steady_clock::now();
  std::int64_t rendered = 0;
  while (running_.load()) {
    bool changed = false;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait_for(lock, std::chrono::milliseconds(10),
                     [this] { return changed_ || !running_.load(); });
      changed = changed_;
      changed_ = false;
    }
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto now = static_cast<std::int64_t>(elapsed * renderer_.sample_rate_hz());
    if (changed && device_) {
      discarded_.fetch_add(device_->discard_queued());
      rendered = std::max(rendered, now);
    }
    std::int64_t due = now + lead - rendered;
    while (due > 0) {
      std::size_t n = std::min<std::size_t>(kChunk, static_cast<std::size_t>(due));
      if (device_) n = std::min(n, device_->writable_frames());
      if (n == 0) break;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        renderer_.render(buffer_.data(), n);
      }
      if (device_) device_->write(buffer_.data(), n);
      if (wav_) wav_->write(buffer_.data(), n);
      rendered += static_cast<std::int64_t>(n);
      due -= static_cast<std::int64_t>(n);
    }
  }
}

}  // namespace trav
