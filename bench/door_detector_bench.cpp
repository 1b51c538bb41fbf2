// DoorDetector (the door model on PlaneSegmenter's walls, depth and colour) beside the colour line
// detector alone (cv::ximgproc::FastLineDetector, the peer for "lines + model"), in the
// same binary, 640x480, 1 thread (the stages have none of their own).
//  - door model: DoorDetector given the planes, on a ray-cast wall (tests/door_scene.hpp) 3.5 m
//    ahead turned 20 deg, with an ajar door (depth only, as before the colour path) or a closed
//    door with its colour image (the colour pass and the line model on top);
//  - planes + doors: PlaneSegmenter and DoorDetector on that cloud (and colour), what the
//    pipeline runs;
//  - FastLineDetector: on the grey image of the closed-door scene and of a sim:corridor frame
//    (doors, skirting, tiles: many lines), default parameters (length >= 10 px, Canny 50/50); the
//    grey conversion is not timed.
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

struct Scene {
  cv::Mat cloud, color;
};
// 0: ajar door, depth only; 1: closed door with colour.
const Scene& scene(int which) {
  static const Scene s[2] = {
      [] {
        Scene x;
        const auto v = trav::test::door_view(trav::test::Opening::Ajar, 3.5f, 0.f, -20.f, 0.9f);
        x.cloud = trav::test::render_rects(v.rects, 1, 1.f, nullptr, trav::test::kDoorPitchDeg);
        return x;
      }(),
      [] {
        Scene x;
        const auto v = trav::test::door_view(trav::test::Opening::Closed, 3.5f, 0.f, -20.f, 0.9f);
        x.cloud =
            trav::test::render_rects(v.rects, 1, 1.f, nullptr, trav::test::kDoorPitchDeg, &x.color);
        return x;
      }()};
  return s[which];
}
const cv::Mat& door_cloud(int which = 0) { return scene(which).cloud; }
const cv::Mat* door_color(int which) { return which ? &scene(which).color : nullptr; }

void BM_DoorModel(benchmark::State& state) {
  const int which = static_cast<int>(state.range(0));
  trav::PlaneSegmenter seg({});
  trav::PlaneSegmenter::Workspace sws;
  trav::PlaneSegmenter::Result planes;
  const trav::Plane ground;
  const float h = trav::test::kSceneCameraHeight;
  seg({door_cloud(which), nullptr, &ground, h}, sws, planes);
  trav::DoorDetector det({});
  trav::DoorDetector::Workspace ws;
  trav::DoorDetector::State st;
  trav::DoorDetector::Result res;
  trav::DoorDetector::Input in{door_cloud(which), planes, 4, &ground, h};
  in.color = door_color(which);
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
  const int which = static_cast<int>(state.range(0));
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
    seg({door_cloud(which), nullptr, &ground, h}, sws, planes);
    trav::DoorDetector::Input in{door_cloud(which), planes, 4, &ground, h};
    in.color = door_color(which);
    det(in, ws, st, res);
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
  cv::Mat grey;
  if (state.range(0) == 1) {
    cv::cvtColor(*door_color(1), grey, cv::COLOR_BGR2GRAY);
  } else {
    trav::SimOptions o;
    o.frames = 1;
    o.render_stereo = false;
    trav::SimSource src("corridor", o);
    trav::FrameSet f;
    src.grab(f);
    cv::cvtColor(f.color, grey, cv::COLOR_BGR2GRAY);
  }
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

// Arg 0: the ajar door, depth only; 1: the closed door with colour. FastLineDetector arg 0: the
// sim:corridor frame, 1: the closed-door scene.
BENCHMARK(BM_DoorModel)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_PlanesAndDoors)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_FastLineDetector)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->MinTime(1.0);

}  // namespace

TRAV_BENCHMARK_MAIN();
