// DepthEnhancer and its stages at 640x480 on a simulator frame (sim:office, frame 15, active IR
// pair, structured-light depth), each beside its peer in the same binary:
//  - densification: ours (subsampled colour guided filter as normalised convolution) vs
//    cv::ximgproc::guidedFilter with the colour guide at full resolution, same normalised form;
//  - registration of stereo depth (left IR -> colour);
//  - the whole enhancer (rectify + match + z = fB/d + register + fuse + densify) with our matcher
//    ("elas") and with SGBM 3-way, in dual and stereo modes.
// Every benchmark reports faults/frame (0 in steady state = no per-frame allocation). CPU time is
// that of the whole process (all OpenCV pool threads), the steadier figure on a shared machine.
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc.hpp>

#include "bench_util.hpp"
#include "traversable/depth_enhancer.hpp"
#include "traversable/simulator.hpp"

namespace {

using namespace trav;

struct Input {
  Calibration calib;
  FrameSet frame;
  cv::Mat fused_depth, fused_source;  // what the densifier sees in dual mode
};

const Input& input() {
  static const Input in = [] {
    Input i;
    SimOptions o;
    o.frames = 16;
    SimSource src("office", o);
    src.seek(15);
    src.grab(i.frame);
    i.calib = src.calibration();
    // The densifier's real input: sensor depth fused with registered SGBM depth, before filling.
    DepthEnhancer::Params p = DepthEnhancer::Params::dual();
    p.densify = false;
    const DepthEnhancer enh(p, i.calib, StereoKind::Sgbm);
    DepthEnhancer::Workspace ws;
    DepthEnhancer::Result r;
    enh(i.frame, ws, r);
    i.fused_depth = r.depth.clone();
    i.fused_source = r.source.clone();
    return i;
  }();
  return in;
}

void BM_Densify_Ours(benchmark::State& state) {
  const Input& in = input();
  GuidedDensifier::Params params;
  params.num_threads = static_cast<int>(state.range(0));
  const GuidedDensifier densify{params};
  GuidedDensifier::Workspace ws;
  GuidedDensifier::Result out;
  densify({in.fused_depth, in.frame.color, in.fused_source}, ws, out);  // warm-up
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    densify({in.fused_depth, in.frame.color, in.fused_source}, ws, out);
    benchmark::DoNotOptimize(out.filled_px);
  }
  pf.report(state);
  state.counters["filled_px"] = static_cast<double>(out.filled_px);
}
// Argument: GuidedDensifier::Params::num_threads.
BENCHMARK(BM_Densify_Ours)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

// Peer: the same normalised convolution, GF(V/D) / GF(V), with ximgproc's full-resolution colour
// guided filter (radius 16, eps 1e-3 on [0,1] colour = 65 on 8-bit), both inputs in one 2-channel
// call. Buffers are reused between frames.
void BM_Densify_XimgprocGuidedFilter(benchmark::State& state) {
  const Input& in = input();
  cv::Mat dv(in.fused_depth.size(), CV_32FC2), out, depth(in.fused_depth.size(), CV_32FC1);
  auto run = [&] {
    for (int v = 0; v < dv.rows; ++v) {
      const float* d = in.fused_depth.ptr<float>(v);
      cv::Vec2f* o = dv.ptr<cv::Vec2f>(v);
      for (int u = 0; u < dv.cols; ++u)
        o[u] = d[u] > 0.f ? cv::Vec2f(1.f / d[u], 1.f) : cv::Vec2f(0.f, 0.f);
    }
    cv::ximgproc::guidedFilter(in.frame.color, dv, out, 16, 1e-3 * 255.0 * 255.0);
    for (int v = 0; v < dv.rows; ++v) {
      const cv::Vec2f* q = out.ptr<cv::Vec2f>(v);
      const float* d = in.fused_depth.ptr<float>(v);
      float* z = depth.ptr<float>(v);
      for (int u = 0; u < dv.cols; ++u)
        z[u] = d[u] > 0.f ? d[u] : (q[u][1] > 0.1f && q[u][0] > 0.f ? q[u][1] / q[u][0] : 0.f);
    }
  };
  run();
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    run();
    benchmark::DoNotOptimize(depth.data);
  }
  pf.report(state);
}
BENCHMARK(BM_Densify_XimgprocGuidedFilter)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0)
    ->MeasureProcessCPUTime();

void BM_Registration_LeftToColour(benchmark::State& state) {
  const Input& in = input();
  // Stereo-like depth in the left IR camera: the simulator's true disparity converted to depth.
  const double fb = in.calib.stereo.rectified.fx * in.calib.stereo.baseline;
  cv::Mat depth(in.frame.gt_disparity.size(), CV_32FC1, cv::Scalar(0.f));
  for (int v = 0; v < depth.rows; ++v)
    for (int u = 0; u < depth.cols; ++u) {
      const float d = in.frame.gt_disparity.at<float>(v, u);
      if (d > 0.f) depth.at<float>(v, u) = static_cast<float>(fb / d);
    }
  DepthRegistration::Params params;
  params.num_threads = static_cast<int>(state.range(0));
  const DepthRegistration reg{params};
  DepthRegistration::Workspace ws;
  DepthRegistration::Result out;
  const DepthRegistration::Input ri{depth, in.calib.stereo.rectified, in.calib.color,
                                    in.calib.stereo.T_color_left};
  reg(ri, ws, out);
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    reg(ri, ws, out);
    benchmark::DoNotOptimize(out.valid_px);
  }
  pf.report(state);
  state.counters["filled_px"] = static_cast<double>(out.filled_px);
}
// Argument: DepthRegistration::Params::num_threads.
BENCHMARK(BM_Registration_LeftToColour)
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

// Whole enhancer. Arg 0: matcher (0 = elas, 1 = sgbm 3-way); arg 1: mode (0 = dual, 1 = stereo).
void BM_DepthEnhancer(benchmark::State& state) {
  const Input& in = input();
  const StereoKind kind = state.range(0) == 0 ? StereoKind::Elas : StereoKind::Sgbm;
  DepthEnhancer::Params p =
      state.range(1) == 0 ? DepthEnhancer::Params::dual() : DepthEnhancer::Params::stereo_only();
  p.num_threads = static_cast<int>(state.range(2));  // registration and densifier; matcher: 2
  const DepthEnhancer enh(p, in.calib, kind);
  DepthEnhancer::Workspace ws;
  DepthEnhancer::Result out;
  enh(in.frame, ws, out);
  enh(in.frame, ws, out);
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    enh(in.frame, ws, out);
    benchmark::DoNotOptimize(out.depth.data);
  }
  pf.report(state);
  state.counters["fps"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.SetLabel(std::string(to_string(kind)) + (state.range(1) == 0 ? " dual" : " stereo") +
                 (state.range(2) == 1 ? ", own steps on 1 thread" : "") + ", density " +
                 std::to_string(static_cast<int>(100.f * out.density.final + 0.5f)) + " %" +
                 (out.status == Status::Ok
                      ? ""
                      : std::string(", ") + to_string(out.status) + ": " + out.message));
}
// Arguments: matcher (0 elas, 1 sgbm), mode (0 dual, 1 stereo), DepthEnhancer::Params::num_threads
// (the presets' 2, and 1 as the peer that shows what the second thread saves).
BENCHMARK(BM_DepthEnhancer)
    ->Args({0, 0, 2})
    ->Args({1, 0, 2})
    ->Args({0, 1, 2})
    ->Args({1, 1, 2})
    ->Args({0, 0, 1})
    ->Args({0, 1, 1})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

// Sensor-only mode: the structure-mode cost of the enhancer (densification of sensor depth).
void BM_DepthEnhancer_SensorOnly(benchmark::State& state) {
  const Input& in = input();
  const DepthEnhancer enh(DepthEnhancer::Params::sensor_only(), in.calib, nullptr);
  DepthEnhancer::Workspace ws;
  DepthEnhancer::Result out;
  enh(in.frame, ws, out);
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    enh(in.frame, ws, out);
    benchmark::DoNotOptimize(out.depth.data);
  }
  pf.report(state);
}
BENCHMARK(BM_DepthEnhancer_SensorOnly)
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0)
    ->MeasureProcessCPUTime();

}  // namespace

TRAV_BENCHMARK_MAIN();
