// Driver: sequential vs threaded determinism on a recording, live drop-oldest behaviour, stale
// detection on an injected clock, and the bounded queue's overflow policies.
#include "traversable/driver.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <condition_variable>
#include <future>
#include <mutex>
#include <random>
#include <thread>

#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr Timestamp kMs = 1'000'000;
constexpr Timestamp kT0 = 500 * kNanosPerSecond;

// A synthetic recording: colour and depth at 30 fps with jitter and a few dropped depth frames,
// IMU at 200 Hz. Image content is a seeded pseudo-random pattern so hashes see every byte.
struct Recording {
  std::vector<StreamFrame> color, depth;
  std::vector<ImuSample> imu;
};

Recording make_recording(int frames) {
  Recording r;
  std::mt19937 rng(42);
  // Colour +-3 ms, depth 2 ms later +-3 ms: at most 8 ms apart, inside +-25 % of 33.3 ms.
  std::uniform_int_distribution<int> jitter(-3, 3);
  for (int i = 0; i < frames; ++i) {
    const Timestamp t = kT0 + Timestamp{i} * 33'333'333;
    StreamFrame c;
    c.stamp = t + jitter(rng) * kMs;
    c.image.create(48, 64, CV_8UC3);
    cv::randu(c.image, cv::Scalar::all(0), cv::Scalar::all(255));
    r.color.push_back(c);
    if (i % 17 == 5) continue;  // dropped depth frame
    StreamFrame d;
    d.stamp = t + 2 * kMs + jitter(rng) * kMs;
    d.image.create(48, 64, CV_32FC1);
    cv::randu(d.image, cv::Scalar(0.5), cv::Scalar(4.0));
    r.depth.push_back(d);
  }
  for (Timestamp k = 0; k < Timestamp{frames} * 33'333'333 / 5'000'000; ++k) {
    ImuSample s;
    s.stamp = kT0 + k * 5 * kMs;
    s.accel = Eigen::Vector3f(0.01f * static_cast<float>(k % 7), -kGravity, 0.2f);
    s.gyro = Eigen::Vector3f(0.f, 0.001f * static_cast<float>(k % 5), 0.f);
    s.has_gyro = true;
    r.imu.push_back(s);
  }
  return r;
}

SensorSet sensors_from(const Recording& r, MemoryImageStream::Params ip = {},
                       MemoryImuSource::Params mp = {}) {
  SensorSet s;
  s.color = std::make_unique<MemoryImageStream>(StreamKind::Color, cv::Size(64, 48), r.color, ip);
  s.depth = std::make_unique<MemoryImageStream>(StreamKind::Depth, cv::Size(64, 48), r.depth, ip);
  s.imu = std::make_unique<MemoryImuSource>(r.imu, mp);
  return s;
}

// FNV-1a over everything the pipeline would see.
std::uint64_t hash_frame_set(const FrameSet& fs) {
  std::uint64_t h = 1469598103934665603ull;
  auto mix = [&](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  };
  mix(&fs.stamp, sizeof fs.stamp);
  mix(&fs.depth_stamp, sizeof fs.depth_stamp);
  mix(&fs.index, sizeof fs.index);
  for (const cv::Mat* m : {&fs.color, &fs.depth}) {
    if (m->empty()) continue;
    const cv::Mat c = m->isContinuous() ? *m : m->clone();
    mix(c.data, c.total() * c.elemSize());
  }
  for (const ImuSample& s : fs.imu) {
    mix(&s.stamp, sizeof s.stamp);
    mix(s.accel.data(), 3 * sizeof(float));
    mix(s.gyro.data(), 3 * sizeof(float));
  }
  return h;
}

std::vector<std::uint64_t> run_driver(Driver::Mode mode, const Recording& rec,
                                      int callback_sleep_us, Driver::Stats* stats = nullptr) {
  Driver::Params p = Driver::Params::playback();
  p.mode = mode;
  std::vector<std::uint64_t> hashes;
  SensorSync::Params sp = SensorSync::Params::structure();
  sp.imu.rate_hz = 200.0;
  Driver d(p, sp, sensors_from(rec), [&](const FrameSet& fs) {
    hashes.push_back(hash_frame_set(fs));
    if (callback_sleep_us > 0)
      std::this_thread::sleep_for(std::chrono::microseconds(callback_sleep_us));
  });
  d.spin();
  if (stats != nullptr) *stats = d.stats();
  return hashes;
}

TEST(Driver, ThreadedRecordingRunIsBitIdenticalToSequential) {
  const Recording rec = make_recording(120);
  Driver::Stats seq_stats, thr_stats, slow_stats;
  const std::vector<std::uint64_t> seq = run_driver(Driver::Mode::Sequential, rec, 0, &seq_stats);
  const std::vector<std::uint64_t> thr = run_driver(Driver::Mode::Threaded, rec, 0, &thr_stats);
  // A slow pipeline makes the Block policies push back on the capture threads.
  const std::vector<std::uint64_t> slow =
      run_driver(Driver::Mode::Threaded, rec, 2000, &slow_stats);
  // 120 colour frames, 7 of them lost their depth frame (i % 17 == 5) and are answered Never.
  EXPECT_EQ(seq.size(), 113u);
  EXPECT_EQ(seq_stats.unmatched, 7u);
  EXPECT_EQ(seq, thr);
  EXPECT_EQ(seq, slow);
  EXPECT_EQ(thr_stats.unmatched, 7u);
  EXPECT_EQ(thr_stats.queue_dropped, 0u);
  EXPECT_EQ(slow_stats.queue_dropped, 0u);
  EXPECT_EQ(seq_stats.forced_drops, 0u);
}

TEST(Driver, SpinOnceStepsUntilTheRecordingEnds) {
  const Recording rec = make_recording(10);
  Driver::Params p = Driver::Params::playback();
  p.mode = Driver::Mode::Sequential;
  std::size_t frames = 0;
  SensorSync::Params sp = SensorSync::Params::structure();
  sp.imu.rate_hz = 200.0;
  Driver d(p, sp, sensors_from(rec), [&](const FrameSet&) { ++frames; });
  std::size_t steps = 0;
  while (d.spin_once()) ++steps;
  // 10 colour + 9 depth frames (frame 5 lost its depth) + 67 IMU samples in batches of 4 (17
  // grabs), then up to 3 Gone answers; the run ends as soon as the last colour frame is answered,
  // which may leave the last IMU batches (after the last frame) unread.
  EXPECT_GE(steps, 10u + 9u + 14u);
  EXPECT_LE(steps, 10u + 9u + 17u + 3u);
  EXPECT_EQ(frames, 9u);
  EXPECT_FALSE(d.spin_once());
}

TEST(Driver, LiveQueueDropsOldestAndDeliversTheNewestWhenThePipelineIsStarved) {
  const Recording rec = make_recording(90);
  Driver::Params p = Driver::Params::live();
  std::mutex m;
  std::condition_variable cv;
  int gone = 0;
  std::vector<Timestamp> delivered;
  SensorSync::Params sp = SensorSync::Params::structure();
  sp.imu.rate_hz = 200.0;
  sp.stall_timeout = 0;  // the sources run flat out; only their end closes windows
  Driver d(
      p, sp, sensors_from(rec),
      [&](const FrameSet& fs) {
        delivered.push_back(fs.stamp);
        // The first frame blocks the pipeline until every source has ended: a starved CPU.
        std::unique_lock<std::mutex> lock(m);
        cv.wait(lock, [&] { return gone == 3; });
      },
      [&](const DriverEvent& e) {
        if (e.kind == DriverEvent::Kind::SourceGone) {
          std::lock_guard<std::mutex> lock(m);
          ++gone;
          cv.notify_all();
        }
      });
  d.spin();
  const Driver::Stats s = d.stats();
  ASSERT_FALSE(delivered.empty());
  EXPECT_EQ(delivered.back(), rec.color.back().stamp)
      << "the newest frame is never the one dropped";
  EXPECT_GT(s.queue_dropped, 0u);
  // One frame in the callback, at most the queue's capacity waiting, plus the sets the last
  // capture thread decided after the release.
  EXPECT_LE(delivered.size(), 1u + p.queue_capacity + 2u);
}

// A camera whose frames appear on an injected clock: frame k at k * 33 ms, frames 10..19 never
// delivered (the device went quiet for 333 ms), then it resumes.
class ClockedCamera final : public ImageStreamSource {
 public:
  ClockedCamera(const std::atomic<Timestamp>& clock, int frames) : clock_(clock), frames_(frames) {}
  StreamKind kind() const override { return StreamKind::Color; }
  cv::Size frame_size() const override { return {4, 3}; }
  std::string describe() const override { return "clocked:color"; }

 protected:
  SourceStatus do_grab(StreamFrame& out, std::chrono::nanoseconds) override {
    if (next_ == 10) next_ = 20;
    if (next_ >= frames_) return SourceStatus::Gone;
    const Timestamp due = Timestamp{next_} * 33 * kMs;
    if (clock_.load() < due) return SourceStatus::NotYet;
    out.stamp = kT0 + due;
    out.image = cv::Mat(3, 4, CV_8UC3, cv::Scalar::all(next_));
    ++next_;
    return SourceStatus::Ok;
  }

 private:
  const std::atomic<Timestamp>& clock_;
  int frames_;
  int next_ = 0;
};

TEST(Driver, NoDataIsReportedWithinTheStaleBoundAndRecoveryToo) {
  std::atomic<Timestamp> clock{0};
  SensorSet s;
  s.color = std::make_unique<ClockedCamera>(clock, 40);
  SensorSync::Params sp;
  sp.color.rate_hz = 30.0;
  Driver::Params p;
  p.mode = Driver::Mode::Sequential;
  p.stale_after = std::chrono::milliseconds(150);
  p.poll_period = std::chrono::milliseconds(1);
  std::vector<DriverEvent> events;
  std::size_t frames = 0;
  Driver d(
      p, sp, std::move(s), [&](const FrameSet&) { ++frames; },
      [&](const DriverEvent& e) { events.push_back(e); }, [&] { return clock.load(); });
  bool no_data_seen_during_gap = false;
  while (d.spin_once()) {
    clock += kMs;  // 1 ms of driver time per step
    if (clock.load() > 500 * kMs && clock.load() < 600 * kMs)
      no_data_seen_during_gap |= d.no_data();
    ASSERT_LT(clock.load(), 5 * kNanosPerSecond);
  }
  ASSERT_GE(events.size(), 3u);
  // Frame 9 arrives at 297 ms; nothing until frame 20 at 660 ms. The bound is 3 periods of the
  // 30 fps stream (100 ms, Params::stale_periods), sooner than stale_after.
  EXPECT_EQ(events[0].kind, DriverEvent::Kind::NoData);
  EXPECT_EQ(events[0].stream, StreamId::Color);
  EXPECT_GT(events[0].at, 297 * kMs + 100 * kMs);
  EXPECT_LE(events[0].at, 297 * kMs + 100 * kMs + 2 * kMs);
  EXPECT_EQ(events[1].kind, DriverEvent::Kind::DataResumed);
  EXPECT_GE(events[1].at, 660 * kMs);
  EXPECT_LE(events[1].at, 662 * kMs);
  EXPECT_TRUE(no_data_seen_during_gap);
  EXPECT_EQ(events[2].kind, DriverEvent::Kind::SourceGone);
  EXPECT_EQ(frames, 30u);
}

// stale_periods = 0: the fixed stale_after bound alone (150 ms after frame 9's 297 ms).
TEST(Driver, NoDataBoundIsStaleAfterWithoutStalePeriods) {
  std::atomic<Timestamp> clock{0};
  SensorSet s;
  s.color = std::make_unique<ClockedCamera>(clock, 40);
  SensorSync::Params sp;
  sp.color.rate_hz = 30.0;
  Driver::Params p;
  p.mode = Driver::Mode::Sequential;
  p.stale_after = std::chrono::milliseconds(150);
  p.stale_periods = 0;
  p.poll_period = std::chrono::milliseconds(1);
  std::vector<DriverEvent> events;
  Driver d(
      p, sp, std::move(s), [&](const FrameSet&) {},
      [&](const DriverEvent& e) { events.push_back(e); }, [&] { return clock.load(); });
  while (d.spin_once()) {
    clock += kMs;
    ASSERT_LT(clock.load(), 5 * kNanosPerSecond);
  }
  ASSERT_GE(events.size(), 1u);
  EXPECT_EQ(events[0].kind, DriverEvent::Kind::NoData);
  EXPECT_GT(events[0].at, 297 * kMs + 150 * kMs);
  EXPECT_LE(events[0].at, 297 * kMs + 150 * kMs + 2 * kMs);
}

// A camera slower than its nominal rate (8 fps against 30): its period is learnt from the
// intervals (up to stale_after), so after a few frames it is not reported NoData between frames;
// a real gap still is, within 3 learnt periods (capped at stale_after).
class SlowClockedCamera final : public ImageStreamSource {
 public:
  explicit SlowClockedCamera(const std::atomic<Timestamp>& clock) : clock_(clock) {}
  StreamKind kind() const override { return StreamKind::Color; }
  cv::Size frame_size() const override { return {4, 3}; }
  std::string describe() const override { return "slow:color"; }

 protected:
  SourceStatus do_grab(StreamFrame& out, std::chrono::nanoseconds) override {
    if (next_ >= 60) return SourceStatus::Gone;
    if (next_ == 40) next_ = 45;  // frames 40..44 never come: a 0.75 s gap
    const Timestamp due = static_cast<Timestamp>(next_) * 125 * kMs;
    if (clock_.load() < due) return SourceStatus::NotYet;
    out.stamp = kT0 + due;
    out.image = cv::Mat(3, 4, CV_8UC3, cv::Scalar::all(next_));
    ++next_;
    return SourceStatus::Ok;
  }

 private:
  const std::atomic<Timestamp>& clock_;
  int next_ = 0;
};

TEST(Driver, ACameraSlowerThanItsNominalRateIsLearntNotFlapping) {
  std::atomic<Timestamp> clock{0};
  SensorSet s;
  s.color = std::make_unique<SlowClockedCamera>(clock);
  SensorSync::Params sp;
  sp.color.rate_hz = 30.0;
  Driver::Params p;
  p.mode = Driver::Mode::Sequential;
  p.poll_period = std::chrono::milliseconds(1);
  std::vector<DriverEvent> events;
  Driver d(
      p, sp, std::move(s), [&](const FrameSet&) {},
      [&](const DriverEvent& e) { events.push_back(e); }, [&] { return clock.load(); });
  while (d.spin_once()) {
    clock += kMs;
    ASSERT_LT(clock.load(), 10 * kNanosPerSecond);
  }
  // Frames 20..39 (2.5 s .. 4.875 s, every 125 ms): the learnt bound (3 x 125 ms, capped at
  // stale_after = 150 ms) is above the interval: no event. (The first intervals, against the
  // nominal 100 ms bound, may flap: that is what learning ends.)
  for (const DriverEvent& e : events) {
    if (e.kind == DriverEvent::Kind::NoData) {
      EXPECT_FALSE(e.at > 2500 * kMs && e.at < 4875 * kMs) << "flapping at " << e.at / kMs << " ms";
    }
  }
  // The gap after frame 39 (4.875 s, next at 5.625 s): NoData within stale_after (150 ms).
  const auto gap = std::find_if(events.begin(), events.end(), [](const DriverEvent& e) {
    return e.kind == DriverEvent::Kind::NoData && e.at > 4875 * kMs;
  });
  ASSERT_NE(gap, events.end());
  EXPECT_LE(gap->at, 4875 * kMs + 150 * kMs + 2 * kMs);
}

TEST(Driver, ThreadedWatchdogReportsAStalledCameraAndStopEndsSpin) {
  const Recording rec = make_recording(15);
  MemoryImageStream::Params ip;
  ip.realtime = true;
  ip.stall_at_end = true;  // the camera stops delivering without disconnecting
  MemoryImuSource::Params mp;
  mp.realtime = true;
  mp.stall_at_end = true;
  SensorSync::Params sp = SensorSync::Params::structure();
  sp.imu.rate_hz = 200.0;
  std::promise<DriverEvent> first_no_data;
  std::atomic<bool> fulfilled{false};
  std::atomic<std::size_t> frames{0};
  Driver d(
      Driver::Params::live(), sp, sensors_from(rec, ip, mp), [&](const FrameSet&) { ++frames; },
      [&](const DriverEvent& e) {
        if (e.kind == DriverEvent::Kind::NoData && !fulfilled.exchange(true))
          first_no_data.set_value(e);
      });
  std::thread runner([&] { d.spin(); });
  auto fut = first_no_data.get_future();
  const bool got = fut.wait_for(std::chrono::seconds(20)) == std::future_status::ready;
  // On a loaded machine an early scheduling hiccup may already have produced a NoData/DataResumed
  // pair; once every source has stalled for good the state must settle on no data.
  for (int i = 0; i < 500 && !d.no_data(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const bool no_data_at_stop = d.no_data();
  d.stop();
  runner.join();
  ASSERT_TRUE(got);
  const DriverEvent e = fut.get();
  EXPECT_NE(e.message.find("no "), std::string::npos) << e.message;
  EXPECT_TRUE(no_data_at_stop);
  EXPECT_GT(frames.load(), 0u);
}

// A depth camera that never delivers, then goes (after `gone_after` grabs).
class SilentDepth final : public ImageStreamSource {
 public:
  explicit SilentDepth(int gone_after) : gone_after_(gone_after) {}
  StreamKind kind() const override { return StreamKind::Depth; }
  cv::Size frame_size() const override { return {4, 3}; }
  std::string describe() const override { return "silent:depth"; }

 protected:
  SourceStatus do_grab(StreamFrame&, std::chrono::nanoseconds timeout) override {
    if (++n_ > gone_after_) return SourceStatus::Gone;
    std::this_thread::sleep_for(timeout);
    return SourceStatus::NotYet;
  }

 private:
  int gone_after_;
  int n_ = 0;
};

// Issue 14 §4 "nothing lost silently": 40 colour frames pushed at once into a 2-frame ring while
// depth never comes. Every one of them is accounted for: in a FrameSet the tap saw, Unmatched with
// its stamp, or Lost (pushed out of the ring) with its stamp, each stamp exactly once; what the
// rings still hold when the run ends is decided then.
TEST(Driver, EveryCapturedReferenceFrameIsTappedUnmatchedOrLost) {
  std::vector<StreamFrame> frames;
  for (int i = 0; i < 40; ++i) {
    StreamFrame f;
    f.stamp = kT0 + Timestamp{i} * 33'333'333;
    f.image = cv::Mat(3, 4, CV_8UC3, cv::Scalar::all(i));
    frames.push_back(f);
  }
  SensorSet s;
  s.color = std::make_unique<MemoryImageStream>(StreamKind::Color, cv::Size(4, 3), frames);
  s.depth = std::make_unique<SilentDepth>(10);
  SensorSync::Params sp;
  sp.color.rate_hz = 30.0;
  sp.color.capacity = 2;
  sp.depth.rate_hz = 30.0;
  std::mutex m;
  std::vector<Timestamp> seen;
  std::size_t lost = 0, unmatched = 0;
  Driver d(
      Driver::Params::live(), sp, std::move(s), [](const FrameSet&) {},
      [&](const DriverEvent& e) {
        std::lock_guard<std::mutex> lock(m);
        if (e.kind == DriverEvent::Kind::Lost) {
          ++lost;
          seen.push_back(e.stamp);
        } else if (e.kind == DriverEvent::Kind::Unmatched && e.stamp != 0) {
          ++unmatched;
          seen.push_back(e.stamp);
        }
      });
  std::size_t tapped = 0;
  d.set_frame_tap([&](const FrameSet& fs) {
    std::lock_guard<std::mutex> lock(m);
    ++tapped;
    seen.push_back(fs.stamp);
  });
  d.spin();
  std::sort(seen.begin(), seen.end());
  EXPECT_GT(lost, 0u) << "the 2-frame ring must have overflowed";
  EXPECT_EQ(std::adjacent_find(seen.begin(), seen.end()), seen.end()) << "a stamp twice";
  ASSERT_EQ(seen.size(), frames.size())
      << tapped << " tapped, " << unmatched << " unmatched, " << lost << " lost";
  for (std::size_t i = 0; i < frames.size(); ++i) EXPECT_EQ(seen[i], frames[i].stamp);
}

class ThrowingCamera final : public ImageStreamSource {
 public:
  StreamKind kind() const override { return StreamKind::Color; }
  cv::Size frame_size() const override { return {4, 3}; }
  std::string describe() const override { return "throwing:color"; }

 protected:
  SourceStatus do_grab(StreamFrame& out, std::chrono::nanoseconds) override {
    if (++n_ > 3) throw InputError("sensor returned garbage");
    out.stamp = kT0 + Timestamp{n_} * 33 * kMs;
    out.image = cv::Mat(3, 4, CV_8UC3, cv::Scalar::all(n_));
    return SourceStatus::Ok;
  }

 private:
  int n_ = 0;
};

TEST(Driver, ABackendThrowingInACaptureThreadIsReportedGoneNotFatal) {
  SensorSet s;
  s.color = std::make_unique<ThrowingCamera>();
  SensorSync::Params sp;
  sp.color.rate_hz = 30.0;
  std::vector<DriverEvent> events;
  std::size_t frames = 0;
  // Lossless so that all three good frames reach the callback whatever the thread timing.
  Driver d(
      Driver::Params::playback(), sp, std::move(s), [&](const FrameSet&) { ++frames; },
      [&](const DriverEvent& e) { events.push_back(e); });
  d.spin();
  EXPECT_EQ(frames, 3u);
  const auto gone = std::find_if(events.begin(), events.end(), [](const DriverEvent& e) {
    return e.kind == DriverEvent::Kind::SourceGone;
  });
  ASSERT_NE(gone, events.end());
  EXPECT_NE(gone->message.find("throwing:color: sensor returned garbage"), std::string::npos)
      << gone->message;
}

TEST(Driver, AThrowingPipelineCallbackStopsTheRunAndIsRethrown) {
  for (Driver::Mode mode : {Driver::Mode::Sequential, Driver::Mode::Threaded}) {
    const Recording rec = make_recording(30);
    Driver::Params p = Driver::Params::playback();
    p.mode = mode;
    SensorSync::Params sp = SensorSync::Params::structure();
    sp.imu.rate_hz = 200.0;
    std::size_t calls = 0;
    Driver d(p, sp, sensors_from(rec), [&](const FrameSet&) {
      if (++calls == 4) throw std::runtime_error("pipeline bug");
    });
    EXPECT_THROW(d.spin(), std::runtime_error);
    EXPECT_EQ(calls, 4u) << "nothing is delivered after the failure";
  }
}

// Dual mode: the callback sees the period's earlier 30 fps depth frame with its 15 fps stereo
// frame, threaded (through the queue) exactly as sequentially; the frame tap sees every completed
// FrameSet before the queue.
TEST(Driver, DualModeCallbackSeesTheSecondDepthFrameOfThePeriod) {
  const int pairs = 20;
  std::vector<StreamFrame> stereo, depth;
  std::vector<ImuSample> imu;
  for (int i = 0; i < pairs; ++i) {
    StreamFrame f;
    f.stamp = kT0 + Timestamp{i} * 66'666'667;
    f.image = cv::Mat(48, 64, CV_8UC1, cv::Scalar(i));
    f.right = cv::Mat(48, 64, CV_8UC1, cv::Scalar(100 + i));
    stereo.push_back(f);
  }
  for (int i = 0; i < 2 * pairs + 1; ++i) {
    StreamFrame d;
    d.stamp = kT0 + Timestamp{i} * 33'333'333 - 33'333'333 + 1 * kMs;
    d.image = cv::Mat(48, 64, CV_32FC1, cv::Scalar(1.0 + 0.01 * i));
    depth.push_back(d);
  }
  for (Timestamp k = 0; k < Timestamp{pairs} * 66'666'667 / 5'000'000 + 4; ++k) {
    ImuSample m;
    m.stamp = kT0 - 40 * kMs + k * 5 * kMs;
    m.accel = Eigen::Vector3f(0.f, -kGravity, 0.f);
    imu.push_back(m);
  }
  struct Seen {
    Timestamp stamp, depth_stamp;
    std::size_t count;
    Timestamp earlier;
    float earlier_value;
  };
  for (const Driver::Mode mode : {Driver::Mode::Sequential, Driver::Mode::Threaded}) {
    SensorSet s;
    s.stereo = std::make_unique<MemoryImageStream>(StreamKind::Stereo, cv::Size(64, 48), stereo);
    s.depth = std::make_unique<MemoryImageStream>(StreamKind::Depth, cv::Size(64, 48), depth);
    s.imu = std::make_unique<MemoryImuSource>(imu);
    Driver::Params p = Driver::Params::playback();
    p.mode = mode;
    std::vector<Seen> seen;
    std::size_t tapped = 0;
    Driver d(p, SensorSync::Params::dual(), std::move(s),
             Driver::PeriodFrameCallback([&](const FrameSet& fs, const DepthPeriod& period) {
               Seen x{fs.stamp, fs.depth_stamp, period.count, 0, 0.f};
               if (period.count >= 1) {
                 x.earlier = period.stamp[0];
                 x.earlier_value = period.depth[0].at<float>(0, 0);
               }
               seen.push_back(x);
             }));
    d.set_frame_tap([&](const FrameSet&) { ++tapped; });
    d.spin();
    SCOPED_TRACE(mode == Driver::Mode::Threaded ? "threaded" : "sequential");
    ASSERT_GE(seen.size(), static_cast<std::size_t>(pairs - 2));
    EXPECT_EQ(tapped, seen.size()) << "lossless: every completed FrameSet is delivered";
    for (const Seen& x : seen) {
      // Stereo pair i at t: depth frame 2i+1 at t + 1 ms in the FrameSet, frame 2i (one 30 fps
      // period earlier) in the DepthPeriod.
      ASSERT_EQ(x.count, 1u) << "frame at " << x.stamp;
      // (66'666'667 vs 2 x 33'333'333 ns: the stamps drift by 1 ns per pair.)
      EXPECT_NEAR(static_cast<double>(x.depth_stamp), static_cast<double>(x.stamp + kMs), 100.0);
      EXPECT_NEAR(static_cast<double>(x.earlier), static_cast<double>(x.stamp + kMs - 33'333'333),
                  100.0);
      const int i = static_cast<int>((x.stamp - kT0) / 66'666'667);
      EXPECT_FLOAT_EQ(x.earlier_value, static_cast<float>(1.0 + 0.01 * (2 * i)));
    }
  }
}

TEST(Driver, ParamsViolationsAreAllReported) {
  Driver::Params p;
  p.queue_capacity = 0;
  p.stale_after = std::chrono::milliseconds(190);
  p.poll_period = std::chrono::milliseconds(20);
  const auto problems = p.validate();
  ASSERT_EQ(problems.size(), 2u);
  EXPECT_EQ(problems[0], "Driver::Params::queue_capacity = 0: must be in [1, 64]");
  EXPECT_EQ(problems[1],
            "Driver::Params::stale_after + poll_period = 210 ms: must be <= 200 (no data must be "
            "reported within 200 ms)");
  SensorSet s;  // no colour source for an enabled colour stream
  EXPECT_THROW(Driver(Driver::Params{}, SensorSync::Params::structure(), std::move(s),
                      [](const FrameSet&) {}),
               ConfigError);
}

TEST(BoundedQueue, DropOldestKeepsTheNewestAndDropNewestTheOldest) {
  BoundedQueue<int> oldest(3, OverflowPolicy::DropOldest);
  BoundedQueue<int> newest(3, OverflowPolicy::DropNewest);
  for (int i = 0; i < 10; ++i) {
    int a = i, b = i;
    oldest.push(a);
    newest.push(b);
  }
  EXPECT_EQ(oldest.dropped(), 7u);
  EXPECT_EQ(newest.dropped(), 7u);
  std::vector<int> got_oldest, got_newest;
  int v = 0;
  while (oldest.pop(v, std::chrono::nanoseconds(0)) == BoundedQueue<int>::PopResult::Popped)
    got_oldest.push_back(v);
  while (newest.pop(v, std::chrono::nanoseconds(0)) == BoundedQueue<int>::PopResult::Popped)
    got_newest.push_back(v);
  EXPECT_EQ(got_oldest, (std::vector<int>{7, 8, 9}));
  EXPECT_EQ(got_newest, (std::vector<int>{0, 1, 2}));
}

TEST(BoundedQueue, BlockWaitsForTheConsumerAndCloseDrainsThenEnds) {
  BoundedQueue<int> q(2, OverflowPolicy::Block);
  std::thread producer([&] {
    for (int i = 0; i < 50; ++i) {
      int x = i;
      ASSERT_NE(q.push(x), BoundedQueue<int>::PushResult::Closed);
    }
    q.close();
  });
  std::vector<int> got;
  int v = 0;
  for (;;) {
    const auto r = q.pop(v, std::chrono::seconds(5));
    if (r != BoundedQueue<int>::PopResult::Popped) {
      EXPECT_EQ(r, BoundedQueue<int>::PopResult::Closed);
      break;
    }
    EXPECT_LE(q.size(), 2u);
    got.push_back(v);
  }
  producer.join();
  ASSERT_EQ(got.size(), 50u);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(got[static_cast<std::size_t>(i)], i);
  EXPECT_EQ(q.dropped(), 0u);
  int x = 1;
  EXPECT_EQ(q.push(x), BoundedQueue<int>::PushResult::Closed);
}

TEST(BoundedQueue, ExchangeRecyclesBuffersInsteadOfReallocating) {
  BoundedQueue<cv::Mat> q(2, OverflowPolicy::DropOldest);
  cv::Mat a(480, 640, CV_8UC3), b;
  const uchar* a_data = a.data;
  q.push(a);  // a now holds the slot's previous (empty) value
  EXPECT_TRUE(a.empty());
  ASSERT_EQ(q.pop(b, std::chrono::nanoseconds(0)), BoundedQueue<cv::Mat>::PopResult::Popped);
  EXPECT_EQ(b.data, a_data);  // same buffer, no copy
}

}  // namespace
}  // namespace trav
