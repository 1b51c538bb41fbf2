// SensorSync push + pop cost per reference frame at 640x480, beside the floor of copying the same
// images once (the sync copies each image once on push and exchanges buffers on pop).
#include <benchmark/benchmark.h>

#include <future>
#include <thread>

#include "bench_util.hpp"
#include "traversable/driver.hpp"
#include "traversable/sensor_sync.hpp"

namespace {

using trav::StreamFrame;
using trav::StreamId;
using trav::Timestamp;

StreamFrame frame(int type, Timestamp t) {
  StreamFrame f;
  f.stamp = t;
  f.image.create(480, 640, type);
  cv::randu(f.image, cv::Scalar::all(0), cv::Scalar::all(200));
  return f;
}

// Structure mode: colour + depth at 30 fps, IMU at 100 Hz (3-4 samples per frame).
void BM_SensorSyncStructure(benchmark::State& state) {
  trav::SensorSync sync(trav::SensorSync::Params::structure());
  StreamFrame color = frame(CV_8UC3, 0), depth = frame(CV_32FC1, 0);
  trav::FrameSet out;
  Timestamp t = 1'000'000'000;
  Timestamp imu_t = t;
  trav::ImuSample s;
  s.accel = Eigen::Vector3f(0.f, 0.f, trav::kGravity);
  std::size_t ready = 0;
  auto one_frame = [&] {
    color.stamp = t;
    depth.stamp = t + 1'000'000;
    sync.push(StreamId::Color, color);
    sync.push(StreamId::Depth, depth);
    while (imu_t <= t + 33'333'333) {
      s.stamp = imu_t;
      sync.push(s);
      imu_t += 10'000'000;
    }
    while (sync.pop(out) == trav::SensorSync::Answer::Ready) ++ready;
    t += 33'333'333;
  };
  for (int i = 0; i < 20; ++i) one_frame();  // warm-up: every ring slot and `out` own buffers
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    one_frame();
    benchmark::DoNotOptimize(out.color.data);
  }
  pf.report(state);
  state.counters["ready/frame"] =
      static_cast<double>(ready) / static_cast<double>(state.iterations() + 20);
}
BENCHMARK(BM_SensorSyncStructure)->Unit(benchmark::kMicrosecond);

// Dual mode: stereo pair at 15 fps (reference) + depth at 30 fps (two per stereo frame) + IMU 200
// Hz.
void BM_SensorSyncDual(benchmark::State& state) {
  trav::SensorSync sync(trav::SensorSync::Params::dual());
  StreamFrame stereo = frame(CV_8UC1, 0), depth = frame(CV_32FC1, 0);
  stereo.right = stereo.image.clone();
  trav::FrameSet out;
  trav::DepthPeriod period;
  Timestamp t = 1'000'000'000;
  Timestamp imu_t = t;
  trav::ImuSample s;
  s.accel = Eigen::Vector3f(0.f, 0.f, trav::kGravity);
  auto one_frame = [&] {
    stereo.stamp = t;
    sync.push(StreamId::Stereo, stereo);
    for (Timestamp d : {t, t + 33'333'333}) {
      depth.stamp = d + 1'000'000;
      sync.push(StreamId::Depth, depth);
    }
    while (imu_t <= t + 66'666'666) {
      s.stamp = imu_t;
      sync.push(s);
      imu_t += 5'000'000;
    }
    while (sync.pop(out, &period) == trav::SensorSync::Answer::Ready) {
    }
    t += 66'666'666;
  };
  for (int i = 0; i < 20; ++i) one_frame();
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    one_frame();
    benchmark::DoNotOptimize(out.ir_left.data);
  }
  pf.report(state);
}
BENCHMARK(BM_SensorSyncDual)->Unit(benchmark::kMicrosecond);

// The floor: copying one colour and one depth image into preallocated buffers.
void BM_CopyFloorColorDepth(benchmark::State& state) {
  const StreamFrame color = frame(CV_8UC3, 0), depth = frame(CV_32FC1, 0);
  cv::Mat c2(480, 640, CV_8UC3), d2(480, 640, CV_32FC1);
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    color.image.copyTo(c2);
    depth.image.copyTo(d2);
    benchmark::DoNotOptimize(c2.data);
    benchmark::DoNotOptimize(d2.data);
  }
  pf.report(state);
}
BENCHMARK(BM_CopyFloorColorDepth)->Unit(benchmark::kMicrosecond);

// Threaded driver, live defaults: a real-time 30 fps camera stops delivering (no disconnect); the
// time from the last frame reaching the pipeline callback to the NoData event. The bound is
// 3 frame periods (Driver::Params::stale_periods: 100 ms at 30 fps) + the watchdog thread's
// wake-up.
void BM_DriverNoDataLatency(benchmark::State& state) {
  for (auto _ : state) {
    std::vector<StreamFrame> frames;
    for (int i = 0; i < 6; ++i) {
      StreamFrame f;
      f.stamp = 1'000'000'000 + Timestamp{i} * 33'333'333;
      f.image = cv::Mat(48, 64, CV_8UC3, cv::Scalar::all(i));
      frames.push_back(f);
    }
    trav::MemoryImageStream::Params ip;
    ip.realtime = true;
    ip.stall_at_end = true;
    trav::SensorSet sensors;
    sensors.color = std::make_unique<trav::MemoryImageStream>(trav::StreamKind::Color,
                                                              cv::Size(64, 48), frames, ip);
    trav::SensorSync::Params sp;
    sp.color.rate_hz = 30.0;
    std::atomic<Timestamp> last_frame{0};
    std::promise<Timestamp> no_data;
    std::atomic<bool> done{false};
    trav::Driver d(
        trav::Driver::Params::live(), sp, std::move(sensors),
        [&](const trav::FrameSet&) { last_frame = trav::steady_now(); },
        [&](const trav::DriverEvent& e) {
          if (e.kind == trav::DriverEvent::Kind::NoData && !done.exchange(true))
            no_data.set_value(trav::steady_now());
        });
    std::thread runner([&] { d.spin(); });
    const Timestamp at = no_data.get_future().get();
    d.stop();
    runner.join();
    state.SetIterationTime(static_cast<double>(at - last_frame.load()) * 1e-9);
  }
}
BENCHMARK(BM_DriverNoDataLatency)->UseManualTime()->Iterations(5)->Unit(benchmark::kMillisecond);

}  // namespace

TRAV_BENCHMARK_MAIN();
