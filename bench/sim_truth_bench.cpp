// The simulator's ground-truth virtual scan (sim/sim_truth.hpp) beside the colour + depth render of
// the same frame in the same binary: the scan's cost as a fraction of the render is the figure that
// compares on a loaded machine. 640x480, the scene's own walk (a different pose every iteration,
// cycling over 90 frames). Counters: bins with a body / head / drop-off within d2 per frame.
#include <string>

#include "bench_util.hpp"
#include "sim/sim_render.hpp"
#include "sim/sim_scene.hpp"
#include "sim/sim_truth.hpp"
#include "traversable/simulator.hpp"

namespace {

constexpr int kFrames = 90;

void BM_TruthScan(benchmark::State& state, const std::string& scene) {
  trav::SimOptions o;
  o.frames = kFrames;
  trav::SimSource src(scene, o);
  trav::sim::Scene s;
  trav::sim::build_scene(scene, s);
  trav::sim::TruthScanner truth(s, src.calibration().color, o.scan_bin_deg, o.d2_truth_m);
  trav::VirtualScan scan;
  truth.compute(src.pose_at(src.stamp_of(0)), scan);  // warm-up: hazard geometry built, bins sized
  std::size_t i = 0;
  double body = 0, head = 0, drop = 0, n = 0;
  for (auto _ : state) {
    truth.compute(src.pose_at(src.stamp_of(i)), scan);
    benchmark::DoNotOptimize(scan.body.data());
    for (int k = 0; k < scan.bins(); ++k) {
      body += scan.body[k] != trav::VirtualScan::kNone;
      head += scan.head[k] != trav::VirtualScan::kNone;
      drop += scan.dropoff[k] != trav::VirtualScan::kNone;
    }
    n += 1;
    i = (i + 1) % kFrames;
  }
  state.counters["body_bins"] = body / n;
  state.counters["head_bins"] = head / n;
  state.counters["dropoff_bins"] = drop / n;
}

void BM_RenderColorDepth(benchmark::State& state, const std::string& scene) {
  trav::SimOptions o;
  o.frames = kFrames;
  o.render_stereo = false;
  trav::SimSource src(scene, o);
  trav::sim::Scene s;
  trav::sim::build_scene(scene, s);
  trav::sim::Renderer r(s, src.calibration().color, o);
  cv::Mat color, depth, gt_depth, gt_mask;
  r.render_color(src.pose_at(src.stamp_of(0)), 0, color, depth, gt_depth, gt_mask);
  std::size_t i = 0;
  for (auto _ : state) {
    r.render_color(src.pose_at(src.stamp_of(i)), i, color, depth, gt_depth, gt_mask);
    benchmark::DoNotOptimize(color.data);
    i = (i + 1) % kFrames;
  }
}

}  // namespace

BENCHMARK_CAPTURE(BM_TruthScan, hazard_room, std::string("hazard_room"))
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_RenderColorDepth, hazard_room, std::string("hazard_room"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_TruthScan, hazard_street, std::string("hazard_street"))
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_RenderColorDepth, hazard_street, std::string("hazard_street"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_TruthScan, hazard_stairs, std::string("hazard_stairs"))
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_RenderColorDepth, hazard_stairs, std::string("hazard_stairs"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_TruthScan, school_road, std::string("school_road"))
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_TruthScan, office, std::string("office"))->Unit(benchmark::kMicrosecond);

TRAV_BENCHMARK_MAIN();
