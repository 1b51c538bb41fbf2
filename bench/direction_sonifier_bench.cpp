// DirectionSonifier at 640x480: a 1.6 m x 8 m corridor ray-cast analytically (camera 1.5 m high,
// pitched 20 deg down, f = 525 px), depth up to 5 m, the rest through the ray-plane geometry.
// Reported per sample_step (default 3), with faults/frame; at the default step also with the
// frame's virtual scan (2 deg bins, an overhang across the centre sector, a quarter of the bins
// unknown), as the pipeline passes it.
#include <cmath>
#include <limits>
#include <vector>

#include "bench_util.hpp"
#include "traversable/direction_sonifier.hpp"
#include "traversable/hazards.hpp"

namespace {

struct Frame {
  cv::Mat mask, cloud;
  trav::CameraIntrinsics K;
  Eigen::Matrix3f R;
  trav::Plane plane;
};

const Frame& corridor() {
  static const Frame f = [] {
    Frame fr;
    fr.K.width = 640;
    fr.K.height = 480;
    fr.K.fx = fr.K.fy = 525.0;
    fr.K.cx = 319.5;
    fr.K.cy = 239.5;
    const float p = 20.f * static_cast<float>(M_PI) / 180.f;
    fr.R.col(0) = Eigen::Vector3f(1, 0, 0);
    fr.R.col(1) = Eigen::Vector3f(0, -std::sin(p), -std::cos(p));
    fr.R.col(2) = Eigen::Vector3f(0, std::cos(p), -std::sin(p));
    fr.mask.create(480, 640, CV_8UC1);
    fr.cloud.create(480, 640, CV_32FC3);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const Eigen::Vector3f o(0, 0, 1.5f);
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 640; ++u) {
        const Eigen::Vector3f r =
            fr.R * Eigen::Vector3f(static_cast<float>((u - 319.5) / 525.0),
                                   static_cast<float>((v - 239.5) / 525.0), 1.f);
        float best = 1e9f;
        bool floor = false;
        if (r.z() < 0) {
          best = -o.z() / r.z();
          floor = true;
        }
        auto wall = [&](float t) {
          const Eigen::Vector3f q = o + t * r;
          if (t > 0 && t < best && q.z() >= 0 && q.z() <= 3) {
            best = t;
            floor = false;
          }
        };
        if (r.x() < 0) wall(-0.8f / r.x());
        if (r.x() > 0) wall(0.8f / r.x());
        if (r.y() > 0) wall(8.f / r.y());
        const Eigen::Vector3f q = o + best * r;
        fr.mask.at<std::uint8_t>(v, u) = floor ? 255 : 0;
        fr.cloud.at<cv::Vec3f>(v, u) =
            best <= 5.f ? cv::Vec3f(q.x(), q.y(), q.z()) : cv::Vec3f(nan, nan, nan);
      }
    return fr;
  }();
  return f;
}

void BM_DirectionSonifier(benchmark::State& state) {
  const Frame& f = corridor();
  trav::DirectionSonifier::Params p;
  p.sample_step = static_cast<int>(state.range(0));
  const trav::DirectionSonifier sonifier(p);
  trav::DirectionSonifier::Workspace ws;
  trav::DirectionSonifier::State st;
  std::vector<trav::Cue> cues;
  trav::VirtualScan scan;
  const float hfov = static_cast<float>(f.K.hfov_deg());
  scan.reset(static_cast<int>(std::ceil(hfov / 2.f)), -0.5f * hfov, 2.f);
  for (int i = 0; i < scan.bins(); ++i) {
    const auto ui = static_cast<std::size_t>(i);
    scan.unknown[ui] = i % 4 == 0 ? 1 : 0;
    if (std::fabs(scan.centre_deg(i)) < 6.f) scan.head[ui] = 2.3f;
  }
  const trav::DirectionSonifier::Input in{
      f.mask, f.cloud, f.plane,          f.K,
      f.R,    1.5f,    trav::Status::Ok, state.range(1) != 0 ? &scan : nullptr};
  sonifier(in, ws, st, cues);  // warm-up: buffers sized
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    sonifier(in, ws, st, cues);
    benchmark::DoNotOptimize(cues.data());
  }
  pf.report(state);
  state.counters["centre_length_m"] = cues[2].length_m;
  state.counters["centre_width_m"] = cues[2].width_m;
}
BENCHMARK(BM_DirectionSonifier)
    ->ArgNames({"step", "scan"})
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({3, 0})
    ->Args({3, 1})
    ->Args({4, 0})
    ->MeasureProcessCPUTime()
    ->Unit(benchmark::kMicrosecond)
    ->MinTime(0.5);

}  // namespace

TRAV_BENCHMARK_MAIN();
