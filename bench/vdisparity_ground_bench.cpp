// VDisparityGround at 640x480, 64 disparities, on the simulator's true disparity of a street frame
// (with its walking head's roll), beside the peer in the same binary: cv::HoughLines on the same
// thresholded v-disparity histogram (what a Hough-based v-disparity spends on the line alone).
// Arguments: {variant, threads}; variant 0 = Exact roll remap + RANSAC (default), 1 = Rotate (cubic
// warpAffine, the paper's) + RANSAC, 2 = Exact + Hough, 3 = Exact + RANSAC + the piecewise search.
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "bench_util.hpp"
#include "traversable/encodable_space.hpp"
#include "traversable/simulator.hpp"
#include "traversable/vdisparity_ground.hpp"

namespace {

struct Frame {
  cv::Mat disparity;
  trav::VDisparityGround::Camera camera;
  float roll = 0.f, pitch = 0.f;
};

const Frame& frame() {
  static const Frame f = [] {
    trav::SimOptions o;
    o.frames = 20;
    o.passive_stereo = true;
    trav::SimSource sim("school_road", o);
    trav::FrameSet fs;
    for (int i = 0; i <= 12; ++i) sim.grab(fs);
    Frame out;
    fs.gt_disparity.copyTo(out.disparity);
    const trav::StereoCalibration& st = sim.calibration().stereo;
    out.camera = {st.rectified.fx, st.rectified.fy, st.rectified.cx, st.rectified.cy, st.baseline};
    const Eigen::Matrix3f R = sim.pose_at(fs.stamp).R_world_camera.cast<float>();
    out.roll = trav::EncodableSpace::roll_deg(R);
    out.pitch = trav::EncodableSpace::tilt_deg(R);
    return out;
  }();
  return f;
}

trav::VDisparityGround::Params params_for(int variant, int threads) {
  trav::VDisparityGround::Params p;
  p.num_threads = threads;
  if (variant == 1) p.roll_compensation = trav::VDisparityGround::RollCompensation::Rotate;
  if (variant == 2) p.fit = trav::VDisparityGround::LineFit::Hough;
  if (variant == 3) p.piecewise = true;
  return p;
}

void BM_VDisparityGround(benchmark::State& state) {
  const Frame& f = frame();
  const trav::VDisparityGround vd(
      params_for(static_cast<int>(state.range(0)), static_cast<int>(state.range(1))));
  trav::VDisparityGround::Workspace ws;
  trav::VDisparityGround::Result r;
  vd({f.disparity, f.camera, f.roll, f.pitch}, ws, r);  // warm-up
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    vd({f.disparity, f.camera, f.roll, f.pitch}, ws, r);
    benchmark::DoNotOptimize(r.slope);
  }
  pf.report(state);
  state.counters["ok"] = r.status == trav::Status::Ok ? 1 : 0;
  state.counters["pitch_deg"] = r.pitch_deg;
  state.counters["height_m"] = r.camera_height_m;
}
BENCHMARK(BM_VDisparityGround)
    ->ArgsProduct({{0, 1, 2, 3}, {1, 2}})
    ->ArgNames({"variant", "threads"})
    ->Unit(benchmark::kMillisecond);

// Peer: the Hough transform alone, on the thresholded histogram the stage builds.
void BM_HoughLinesOnHistogram(benchmark::State& state) {
  const Frame& f = frame();
  const trav::VDisparityGround vd(params_for(2, 1));
  trav::VDisparityGround::Workspace ws;
  trav::VDisparityGround::Result r;
  vd({f.disparity, f.camera, f.roll, f.pitch}, ws, r);
  std::vector<cv::Vec3f> lines;
  for (auto _ : state) {
    cv::HoughLines(ws.hough_image(), lines, 1.0, CV_PI / 720.0, vd.params().min_inlier_rows);
    benchmark::DoNotOptimize(lines.data());
  }
  state.counters["lines"] = static_cast<double>(lines.size());
}
BENCHMARK(BM_HoughLinesOnHistogram)->Unit(benchmark::kMillisecond);

}  // namespace

TRAV_BENCHMARK_MAIN();
