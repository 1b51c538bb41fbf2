// DepthOdometry at 640x480 on two consecutive simulator frames of a pipeline run (world clouds,
// attitude and heading change of frames 7 and 8 of sim:hazard_room, structure mode), beside the
// peer cv::rgbd::ICPOdometry (opencv_contrib: six degrees of freedom, point-to-plane, on the same
// camera-frame depth) in the same binary. Each iteration aligns the later frame to the earlier one
// from a zero seed (no constant-velocity help: the steady state converges in fewer steps).
// Counters: pairs, horizontal error against the true step (m), faults/frame.
#include <opencv2/rgbd.hpp>
#include <string>

#include "bench_util.hpp"
#include "traversable/depth_odometry.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/simulator.hpp"

namespace {

struct Inputs {
  trav::Calibration calib;
  cv::Mat cloud[2], depth[2];
  Eigen::Matrix3f R[2];
  float yaw = 0.f;
  float h = 0.f;
  Eigen::Vector3f true_step = Eigen::Vector3f::Zero();
};

Inputs inputs() {
  trav::SimOptions o;
  o.frames = 8;
  o.seed = 7;
  o.render_stereo = false;
  trav::SimSource src("hazard_room", o);
  Inputs in;
  in.calib = src.calibration();
  trav::Pipeline pipeline(in.calib, trav::Pipeline::Params::indoor());
  trav::FrameSet f;
  trav::SimPose pose[2];
  int i = 0;
  while (src.grab(f) == trav::FrameSetSource::Grab::Ok) {
    const auto& r = pipeline.process(f);
    const int k = i++ % 2;
    in.cloud[k] = r.cloud->clone();
    in.depth[k] = f.depth.clone();
    in.R[k] = r.attitude.R_world_camera;
    in.yaw = r.heading_change_deg;
    pose[k] = src.pose_at(f.stamp);
  }
  // Frame 8 (index 7) is in slot 1, frame 7 in slot 0.
  const Eigen::Vector3d axis = pose[1].R_world_camera.col(2);
  Eigen::Vector3d fwd(axis.x(), axis.y(), 0.0);
  fwd.normalize();
  const Eigen::Vector3d d = pose[1].position - pose[0].position;
  in.true_step =
      Eigen::Vector3d(d.dot(fwd.cross(Eigen::Vector3d::UnitZ())), d.dot(fwd), d.z()).cast<float>();
  in.h = static_cast<float>(in.calib.camera_height);
  return in;
}

void BM_DepthOdometry(benchmark::State& state) {
  const Inputs in = inputs();
  trav::DepthOdometry::Params params;
  params.iterations = static_cast<int>(state.range(0));
  const trav::DepthOdometry odo(params);
  trav::DepthOdometry::State st;
  trav::DepthOdometry::Result out;
  const trav::CameraIntrinsics& K = in.calib.color;
  const trav::DepthOdometry::Input a{in.cloud[0], nullptr, K, in.R[0], in.h, 0.f};
  const trav::DepthOdometry::Input b{in.cloud[1], nullptr, K, in.R[1], in.h, in.yaw};
  odo(a, st, out);  // warm-up: buffers sized
  odo(b, st, out);
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    state.PauseTiming();
    odo(a, st, out);  // the earlier frame becomes the previous one
    st.last_t.setZero();
    state.ResumeTiming();
    odo(b, st, out);
    benchmark::DoNotOptimize(out.translation_m);
  }
  pf.report(state);
  state.counters["pairs"] = out.pairs;
  state.counters["known"] = out.known;
  state.counters["error_m"] = (out.translation_m - in.true_step).head<2>().norm();
}
// Arg: Gauss-Newton iterations at most (4, the default; 1 shows the cost of sampling the grid).
BENCHMARK(BM_DepthOdometry)->Arg(4)->Arg(1)->Unit(benchmark::kMillisecond);

// The peer: OpenCV contrib's ICP odometry (camera-frame depth, its default 4 pyramid levels).
void BM_CvRgbdIcpOdometry(benchmark::State& state) {
  const Inputs in = inputs();
  const trav::CameraIntrinsics& K = in.calib.color;
  const cv::Mat cam =
      (cv::Mat_<float>(3, 3) << static_cast<float>(K.fx), 0.f, static_cast<float>(K.cx), 0.f,
       static_cast<float>(K.fy), static_cast<float>(K.cy), 0.f, 0.f, 1.f);
  cv::Ptr<cv::rgbd::ICPOdometry> icp = cv::rgbd::ICPOdometry::create(cam, 0.4f, 5.f);
  cv::Mat Rt;
  bool ok = false;
  for (auto _ : state) {
    ok = icp->compute(cv::Mat(), in.depth[0], cv::Mat(), cv::Mat(), in.depth[1], cv::Mat(), Rt);
    benchmark::DoNotOptimize(Rt.data);
  }
  state.counters["ok"] = ok;
}
BENCHMARK(BM_CvRgbdIcpOdometry)->Unit(benchmark::kMillisecond);

}  // namespace
TRAV_BENCHMARK_MAIN();
