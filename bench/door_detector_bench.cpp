// DoorDetector (the door model on PlaneSegmenter's walls) beside the colour line detector alone
// (cv::ximgproc::FastLineDetector, the peer for "lines + model"), in the same binary,
// 640x480, 2 threads at most.
//  - door model: DoorDetector on a ray-cast wall with an ajar door 3.5 m ahead
//  (tests/door_scene.hpp),
//    given the planes of that cloud;
//  - planes + doors: PlaneSegmenter and DoorDetector on that cloud, what the pipeline runs;
//  - FastLineDetector: on the grey image of a sim:corridor frame (doors, skirting, tiles: many
//  lines),
//    default parameters (length >= 10 px, Canny 50/50).
// Counters: doors / lines found, faults/frame.
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/fast_line_detector.hpp>
#include <vector>

#include "../tests/door_scene.hpp"
#include "bench_util.hpp"
#include "traversable/door_detector.hpp"
#include "traversable/plane_segmenter.hpp"
#include "traversable/simulator.hpp"

namespace {

const cv::Mat& door_cloud() {
  static const cv::Mat c = trav::test::render_rects(
      trav::test::door_view(trav::test::Opening::Ajar, 3.5f, 0.f, -20.f, 0.9f).rects, 1, 1.f,
      nullptr, trav::test::kDoorPitchDeg);
  return c;
}

void BM_DoorModel(benchmark::State& state) {
  trav::PlaneSegmenter seg({});
  trav::PlaneSegmenter::Workspace sws;
  trav::PlaneSegmenter::Result planes;
  const trav::Plane ground;
  const float h = trav::test::kSceneCameraHeight;
  seg({door_cloud(), nullptr, &ground, h}, sws, planes);
  trav::DoorDetector det({});
  trav::DoorDetector::Workspace ws;
  trav::DoorDetector::State st;
  trav::DoorDetector::Result res;
  const trav::DoorDetector::Input in{door_cloud(), planes, 4, &ground, h};
  for (int i = 0; i < 3; ++i) det(in, ws, st, res);
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    det(in, ws, st, res);
    benchmark::DoNotOptimize(res.doors.data());
  }
  pf.report(state);
  state.counters["doors"] = static_cast<double>(res.doors.size());
}

void BM_PlanesAndDoors(benchmark::State& state) {
  trav::PlaneSegmenter seg({});
  trav::PlaneSegmenter::Workspace sws;
  trav::PlaneSegmenter::Result planes;
  const trav::Plane ground;
  const float h = trav::test::kSceneCameraHeight;
  trav::DoorDetector det({});
  trav::DoorDetector::Workspace ws;
  trav::DoorDetector::State st;
  trav::DoorDetector::Result res;
  const auto run = [&] {
    seg({door_cloud(), nullptr, &ground, h}, sws, planes);
    det({door_cloud(), planes, 4, &ground, h}, ws, st, res);
  };
  for (int i = 0; i < 3; ++i) run();
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    run();
    benchmark::DoNotOptimize(res.doors.data());
  }
  pf.report(state);
  state.counters["doors"] = static_cast<double>(res.doors.size());
}

void BM_FastLineDetector(benchmark::State& state) {
  trav::SimOptions o;
  o.frames = 1;
  o.render_stereo = false;
  trav::SimSource src("corridor", o);
  trav::FrameSet f;
  src.grab(f);
  cv::Mat grey;
  cv::cvtColor(f.color, grey, cv::COLOR_BGR2GRAY);
  const cv::Ptr<cv::ximgproc::FastLineDetector> fld = cv::ximgproc::createFastLineDetector();
  std::vector<cv::Vec4f> lines;
  fld->detect(grey, lines);
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    fld->detect(grey, lines);
    benchmark::DoNotOptimize(lines.data());
  }
  pf.report(state);
  state.counters["lines"] = static_cast<double>(lines.size());
}

BENCHMARK(BM_DoorModel)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_PlanesAndDoors)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_FastLineDetector)->Unit(benchmark::kMillisecond)->MinTime(1.0);

}  // namespace

TRAV_BENCHMARK_MAIN();
