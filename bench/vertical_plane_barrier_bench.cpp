// VerticalPlaneBarrier at 640x480 on simulator frames, beside the stage it serves (the grower) on
// the same frame in the same binary: its cost as a fraction of the grower's is the figure that
// compares on a loaded machine. Inputs are those of a real pipeline run (cloud, depth, plane,
// attitude after 8 frames). sim:steps: two side walls run on beyond the depth range, so both are
// fitted, extended and drawn every frame; sim:office: vertical structure (walls, chair, cabinet)
// but no extended end, the cheap path. Counters: walls, barrier px, faults/frame.
#include <string>

#include "bench_util.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/simulator.hpp"
#include "traversable/vertical_plane_barrier.hpp"

namespace {

struct Inputs {
  trav::FrameSet frame;
  trav::Calibration calib;
  cv::Mat cloud, prelim;
  trav::Plane plane;
  Eigen::Matrix3f R;
  float h = 0.f;
};

Inputs inputs(const std::string& scene) {
  trav::SimOptions o;
  o.frames = 8;
  o.seed = 7;
  o.render_stereo = false;
  trav::SimSource src(scene, o);
  Inputs in;
  in.calib = src.calibration();
  trav::Pipeline pipeline(in.calib, trav::Pipeline::Params::indoor());
  trav::FrameSet f;
  while (src.grab(f) == trav::FrameSetSource::Grab::Ok) {
    const auto& r = pipeline.process(f);
    in.frame = f;
    in.frame.color = f.color.clone();
    in.frame.depth = f.depth.clone();
    in.cloud = r.cloud->clone();
    in.prelim = r.prelim_mask.clone();
    in.plane = r.plane;
    in.R = r.attitude.R_world_camera;
  }
  in.h = static_cast<float>(in.calib.camera_height);
  return in;
}

void BM_VerticalPlaneBarrier(benchmark::State& state, const std::string& scene) {
  const Inputs in = inputs(scene);
  const trav::VerticalPlaneBarrier stage(trav::Pipeline::Params::indoor().walls);
  trav::VerticalPlaneBarrier::Workspace ws;
  trav::VerticalPlaneBarrier::Result res;
  const trav::VerticalPlaneBarrier::Input vin{in.cloud,       in.frame.depth, in.plane,
                                              in.calib.color, in.R,           in.h};
  stage(vin, ws, res);  // warm-up: buffers sized
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    stage(vin, ws, res);
    benchmark::DoNotOptimize(res.barrier_px);
  }
  pf.report(state);
  state.counters["walls"] = res.num_walls;
  state.counters["barrier_px"] = res.barrier_px;
}

// The peer: the grower on the same frame, with the barrier (as the pipeline runs it).
void BM_GrowerSameFrame(benchmark::State& state, const std::string& scene) {
  const Inputs in = inputs(scene);
  const trav::Pipeline::Params p = trav::Pipeline::Params::indoor();
  const trav::VerticalPlaneBarrier stage(p.walls);
  trav::VerticalPlaneBarrier::Workspace ws;
  trav::VerticalPlaneBarrier::Result res;
  stage({in.cloud, in.frame.depth, in.plane, in.calib.color, in.R, in.h}, ws, res);
  const trav::SeededRegionGrower grower(p.grow);
  trav::SeededRegionGrower::Workspace gws;
  trav::SeededRegionGrower::Result grown;
  trav::SeededRegionGrower::Input gin{in.frame.color, in.prelim,      in.cloud, in.frame.depth,
                                      in.plane,       in.calib.color, in.R,     in.h};
  gin.barrier = &res.barrier;
  grower(gin, gws, grown);
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    grower(gin, gws, grown);
    benchmark::DoNotOptimize(grown.trav_px);
  }
  pf.report(state);
}

BENCHMARK_CAPTURE(BM_VerticalPlaneBarrier, steps, std::string("steps"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_VerticalPlaneBarrier, office, std::string("office"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_GrowerSameFrame, steps, std::string("steps"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_GrowerSameFrame, office, std::string("office"))->Unit(benchmark::kMillisecond);

}  // namespace

TRAV_BENCHMARK_MAIN();
