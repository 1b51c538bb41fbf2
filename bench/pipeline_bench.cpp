// End-to-end pipeline at 640x480 on simulator frames (pre-rendered, so the simulator's own cost is
// not measured), 2 threads at most: structure mode, and stereo mode with each ground method
// (GroundRansac, VDisparityGround, both cross-checked) beside each other. Reports frames/s and
// faults/frame.
#include <vector>

#include "bench_util.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/run_pipeline.hpp"
#include "traversable/simulator.hpp"

namespace {

std::vector<trav::FrameSet> frames_of(const std::string& scene, int n) {
  trav::SimOptions o;
  o.frames = n;
  o.render_stereo = false;
  trav::SimSource src(scene, o);
  std::vector<trav::FrameSet> out;
  trav::FrameSet f;
  while (src.grab(f) == trav::FrameSetSource::Grab::Ok) {
    trav::FrameSet c = f;
    c.color = f.color.clone();
    c.depth = f.depth.clone();
    out.push_back(std::move(c));
  }
  return out;
}

void BM_PipelineStructureMode(benchmark::State& state, const std::string& scene, bool outdoor,
                              int grow_threads, bool walls = true, bool odometry = true) {
  const std::vector<trav::FrameSet> frames = frames_of(scene, 16);
  trav::SimSource src(scene);
  trav::Pipeline::Params params =
      outdoor ? trav::Pipeline::Params::outdoor() : trav::Pipeline::Params::indoor();
  params.grow.num_threads = grow_threads;
  if (!walls)
    params.walls.max_planes = 0;       // VerticalPlaneBarrier off: its cost, paired in this binary
  params.odometry.enabled = odometry;  // DepthOdometry (and so the moved memory) off: its cost
  trav::Pipeline pipeline(src.calibration(), params);
  for (const auto& f : frames) pipeline.process(f);  // warm-up: buffers sized, filters converged
  std::size_t i = 0;
  long ok = 0;
  double obstacles_ms = 0.0;
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    const auto& r = pipeline.process(frames[i]);
    ok += r.status == trav::Status::Ok;
    obstacles_ms += r.ms.obstacles;
    benchmark::DoNotOptimize(r.trav_px);
    i = (i + 1) % frames.size();
  }
  pf.report(state);
  state.counters["fps"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["ok_fraction"] = static_cast<double>(ok) / static_cast<double>(state.iterations());
  // The obstacle stage's own wall time (EncodableSpace, DepthOdometry, ObstacleDetector).
  state.counters["obstacles_ms"] = obstacles_ms / static_cast<double>(state.iterations());
}

// The run loop's pipeline with --preset auto (RunPipeline -> ScenarioPipeline): the
// ScenarioSelector in front of the same structure-mode pipeline, beside the fixed one above on the
// same frames, so the difference is what selecting per frame (offline and live) costs.
void BM_RunPipelineAutoPreset(benchmark::State& state, const std::string& scene) {
  const std::vector<trav::FrameSet> frames = frames_of(scene, 16);
  trav::SimSource src(scene);
  trav::RunPipeline::Params p;
  p.base = trav::Pipeline::Params::indoor();
  p.auto_preset = true;
  p.hints = trav::ScenarioSelector::Hints::from_calibration(src.calibration());
  p.hints.mode = "structure";
  trav::RunPipeline pipeline(src.calibration(), p);
  for (const auto& f : frames) pipeline.process(f);  // warm-up
  std::size_t i = 0;
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    const auto& r = pipeline.process(frames[i]);
    benchmark::DoNotOptimize(r.trav_px);
    i = (i + 1) % frames.size();
  }
  pf.report(state);
  state.counters["fps"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK_CAPTURE(BM_RunPipelineAutoPreset, office, std::string("office"))
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The presets (grower on one thread), then the grower on two
// (SeededRegionGrower::Params::num_threads).
BENCHMARK_CAPTURE(BM_PipelineStructureMode, office, std::string("office"), false, 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStructureMode, corridor, std::string("corridor"), false, 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStructureMode, school_road, std::string("school_road"), true, 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStructureMode, steps, std::string("steps"), false, 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStructureMode, office_walls_off, std::string("office"), false, 1,
                  false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStructureMode, steps_walls_off, std::string("steps"), false, 1, false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
// DepthOdometry's cost, paired: the office (it runs, and finds nothing to fix the walk on) and
// hazard_room (known every frame but the 16-frame loop's jump back: the moved memory in use).
BENCHMARK_CAPTURE(BM_PipelineStructureMode, office_odometry_off, std::string("office"), false, 1,
                  true, false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStructureMode, hazard_room, std::string("hazard_room"), false, 1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStructureMode, hazard_room_odometry_off, std::string("hazard_room"),
                  false, 1, true, false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStructureMode, office_grow2, std::string("office"), false, 2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStructureMode, school_road_grow2, std::string("school_road"), true, 2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Stereo mode: the stereo pair only (matcher on 2 threads), the ground method as argument 0 =
// ransac, 1 = vdisparity, 2 = cross-check.
// offplane = false: Params::stereo_offplane_cell_px 0, the peer that shows the off-plane stereo
// test's cost (docs/performance.md); far_stereo = false: Params::stereo_shadow_clear_sigmas 0, the
// peer that shows the cost of far stereo in the grower (shadow marks and far head clearance).
// serial = true: every stage but the matcher on one thread (Params::num_threads, the enhancer's,
// the grower's and RANSAC's 1), the peer that shows what set_mode's second thread gives.
// head_memory = false: Params::head_memory_frames 0, the peer that shows the head-clearance
// memory's cost. dual = true: dual mode (the depth sensor and the pair, fused), where the head
// memory steps with the depth odometry, run before the two tasks.
void BM_PipelineStereoMode(benchmark::State& state, const std::string& scene, bool outdoor,
                           bool offplane = true, bool serial = false, bool far_stereo = true,
                           bool head_memory = true, bool dual = false) {
  trav::SimOptions o;
  o.frames = 16;
  o.render_stereo = true;
  o.passive_stereo = outdoor;
  trav::SimSource src(scene, o);
  std::vector<trav::FrameSet> frames;
  trav::FrameSet f;
  while (src.grab(f) == trav::FrameSetSource::Grab::Ok) {
    trav::FrameSet c = f;
    c.color = f.color.clone();
    c.depth = f.depth.clone();
    c.ir_left = f.ir_left.clone();
    c.ir_right = f.ir_right.clone();
    frames.push_back(std::move(c));
  }
  trav::Pipeline::Params params =
      outdoor ? trav::Pipeline::Params::outdoor() : trav::Pipeline::Params::indoor();
  params.set_mode(dual ? "dual" : "stereo", outdoor);
  params.ground_method = static_cast<trav::GroundMethod>(state.range(0));
  if (!offplane) params.stereo_offplane_cell_px = 0;
  if (!far_stereo) params.stereo_shadow_clear_sigmas = 0.f;
  if (!head_memory) params.head_memory_frames = 0;
  if (serial)
    params.num_threads = params.enhancer.num_threads = params.grow.num_threads =
        params.ransac.num_threads = 1;
  trav::Pipeline pipeline(src.calibration(), params);
  for (const auto& fr : frames) pipeline.process(fr);  // warm-up
  std::size_t i = 0;
  long ok = 0;
  trav::Pipeline::StageTimes sum;
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    const auto& r = pipeline.process(frames[i]);
    ok += r.status == trav::Status::Ok;
    sum.enhance += r.ms.enhance;
    sum.transform += r.ms.transform;
    sum.ransac += r.ms.ransac;
    sum.walls += r.ms.walls;
    sum.grow += r.ms.grow;
    sum.obstacles += r.ms.obstacles;
    benchmark::DoNotOptimize(r.trav_px);
    i = (i + 1) % frames.size();
  }
  pf.report(state);
  const double n = static_cast<double>(state.iterations());
  state.counters["fps"] = benchmark::Counter(n, benchmark::Counter::kIsRate);
  state.counters["ok_fraction"] = static_cast<double>(ok) / n;
  // Per-stage wall time (Pipeline::StageTimes), so the end-to-end figure can be split.
  state.counters["enhance_ms"] = sum.enhance / n;
  state.counters["transform_ms"] = sum.transform / n;
  state.counters["ground_ms"] = sum.ransac / n;
  state.counters["walls_ms"] = sum.walls / n;
  state.counters["grow_ms"] = sum.grow / n;
  state.counters["obstacles_ms"] = sum.obstacles / n;
}
BENCHMARK_CAPTURE(BM_PipelineStereoMode, school_road, std::string("school_road"), true)
    ->DenseRange(0, 2)
    ->ArgName("method")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStereoMode, school_road_without_offplane, std::string("school_road"),
                  true, false)
    ->Arg(0)
    ->ArgName("method")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStereoMode, school_road_serial, std::string("school_road"), true, true,
                  true)
    ->Arg(0)
    ->ArgName("method")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStereoMode, office, std::string("office"), false)
    ->DenseRange(0, 2)
    ->ArgName("method")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
// The cluttered room, where the far head clearance finds overhung cells (the table, the cabinet).
BENCHMARK_CAPTURE(BM_PipelineStereoMode, hazard_room, std::string("hazard_room"), false)
    ->Arg(0)
    ->ArgName("method")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStereoMode, hazard_room_without_far_stereo, std::string("hazard_room"),
                  false, true, false, false)
    ->Arg(0)
    ->ArgName("method")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStereoMode, hazard_room_without_head_memory,
                  std::string("hazard_room"), false, true, false, true, false)
    ->Arg(0)
    ->ArgName("method")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStereoMode, hazard_room_dual, std::string("hazard_room"), false, true,
                  false, true, true, true)
    ->Arg(0)
    ->ArgName("method")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PipelineStereoMode, hazard_room_dual_without_head_memory,
                  std::string("hazard_room"), false, true, false, true, false, true)
    ->Arg(0)
    ->ArgName("method")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

TRAV_BENCHMARK_MAIN();
