// ObstacleDetector beside PCL's EuclideanClusterExtraction of the above-ground cloud, in the same
// binary, on the same 640x480 world clouds (simulator frames after a real pipeline run: cloud,
// ground plane, attitude and encodable limits of that frame), 2 threads at most.
//  - ours: the whole stage (polar histogram of every 2nd pixel, scan, objects, tracking, barrier);
//  - PCL: the points between 0.15 m and h + 0.3 m above the plane at the same sampling (every 2nd
//    pixel), a KdTree and EuclideanClusterExtraction at 0.1 m tolerance (our cell size), at least
//    20 points a cluster: it only segments (no scan, no overhang or drop-off test).
//  - ours with planes: the stage given PlaneSegmenter's surfaces of the frame (use_planes: walls,
//    table tops and treads folded into the scan and the objects), the segmenter run once before
//    the loop (the folding alone), and BM_PlanesAndObstacles, both stages per frame.
//  - ours on passive stereo depth (the same cloud marked stereo, Input::stereo_passive: the unseen
//    head band rule), beside the same with the rule off.
// Counters: obstacles (ours) / clusters (PCL), plane_objects, faults/frame.
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "bench_util.hpp"
#include "traversable/depth_disparity_fusion.hpp"
#include "traversable/encodable_space.hpp"
#include "traversable/obstacle_detector.hpp"
#include "traversable/pcl_interop.hpp"  // PCL builds only (the peer): left out without trav::pcl
#include "traversable/pipeline.hpp"
#include "traversable/plane_segmenter.hpp"
#include "traversable/simulator.hpp"

namespace {

struct Input {
  trav::Calibration calib;
  cv::Mat cloud;
  trav::Plane plane;
  Eigen::Matrix3f R = Eigen::Matrix3f::Identity();
  trav::EncodableLimits limits;
  float h = 1.5f;
};

Input input_of(const std::string& scene, bool outdoor) {
  trav::SimOptions o;
  o.frames = 8;
  o.render_stereo = false;
  trav::SimSource src(scene, o);
  Input in;
  in.calib = src.calibration();
  trav::Pipeline pipeline(
      in.calib, outdoor ? trav::Pipeline::Params::outdoor() : trav::Pipeline::Params::indoor());
  trav::FrameSet f;
  while (src.grab(f) == trav::FrameSetSource::Grab::Ok) {
    const auto& r = pipeline.process(f);
    if (r.status != trav::Status::Ok) continue;
    in.cloud = r.cloud->clone();
    in.plane = r.plane;
    in.R = r.attitude.R_world_camera;
    in.limits = r.encodable;
  }
  in.h = static_cast<float>(in.calib.camera_height);
  return in;
}

// The timed loop of the detector benchmarks: 3 warm-up frames, then one frame per iteration.
void time_detector(benchmark::State& state, const trav::ObstacleDetector& det,
                   const trav::ObstacleDetector::Input& di) {
  trav::ObstacleDetector::Workspace ws;
  trav::ObstacleDetector::State st;
  trav::ObstacleDetector::Result res;
  for (int i = 0; i < 3; ++i) det(di, ws, st, res);
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    det(di, ws, st, res);
    benchmark::DoNotOptimize(res.scan.body.data());
  }
  pf.report(state);
  state.counters["obstacles"] = static_cast<double>(res.obstacles.size());
}

void BM_ObstacleDetector(benchmark::State& state, const std::string& scene, bool outdoor) {
  const Input in = input_of(scene, outdoor);
  if (in.cloud.empty()) {
    state.SkipWithError("no Ok frame");
    return;
  }
  const trav::ObstacleDetector det(trav::ObstacleDetector::Params{});
  trav::ObstacleDetector::Input di{in.cloud, nullptr, &in.plane, in.limits, in.calib.color, in.R};
  di.camera_height_m = in.h;
  time_detector(state, det, di);
}

// The stage on passive stereo depth (Input::kind Stereo, stereo_passive: the head band check of
// every sample's ray, Params::head_unseen_max_fraction): the same cloud, every point marked stereo.
void BM_ObstacleDetectorPassiveStereo(benchmark::State& state, const std::string& scene,
                                      bool outdoor, bool head_band) {
  const Input in = input_of(scene, outdoor);
  if (in.cloud.empty()) {
    state.SkipWithError("no Ok frame");
    return;
  }
  cv::Mat source(in.cloud.size(), CV_8UC1);
  for (int v = 0; v < in.cloud.rows; ++v)
    for (int u = 0; u < in.cloud.cols; ++u)
      source.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(
          std::isfinite(in.cloud.at<cv::Vec3f>(v, u)[0]) ? trav::DepthSource::Stereo
                                                         : trav::DepthSource::None);
  trav::ObstacleDetector::Params p;
  if (!head_band) p.head_unseen_max_fraction = 1.f;  // the rule off: its cost beside it
  const trav::ObstacleDetector det(p);
  trav::ObstacleDetector::Input di{in.cloud, &source, &in.plane, in.limits, in.calib.color, in.R};
  di.camera_height_m = in.h;
  di.kind = trav::HazardSource::Stereo;
  di.stereo_fB = 525.f * 0.05f;
  di.stereo_passive = true;
  time_detector(state, det, di);
}

// The stage with the frame's planar surfaces; with segment_each_frame, PlaneSegmenter runs in the
// loop too (the cost the pipeline pays with use_planes and doors off).
void run_with_planes(benchmark::State& state, const std::string& scene, bool outdoor,
                     bool segment_each_frame) {
  const Input in = input_of(scene, outdoor);
  if (in.cloud.empty()) {
    state.SkipWithError("no Ok frame");
    return;
  }
  trav::ObstacleDetector::Params p;
  p.use_planes = true;
  const trav::ObstacleDetector det(p);
  const trav::PlaneSegmenter seg(trav::PlaneSegmenter::Params{});
  trav::PlaneSegmenter::Workspace sws;
  trav::PlaneSegmenter::Result planes;
  trav::ObstacleDetector::Workspace ws;
  trav::ObstacleDetector::State st;
  trav::ObstacleDetector::Result res;
  trav::ObstacleDetector::Input di{in.cloud, nullptr, &in.plane, in.limits, in.calib.color, in.R};
  di.camera_height_m = in.h;
  di.planes = &planes;
  di.planes_step = seg.params().sample_step;
  const trav::PlaneSegmenter::Input si{in.cloud, nullptr, &in.plane, in.h};
  for (int i = 0; i < 3; ++i) {
    seg(si, sws, planes);
    det(di, ws, st, res);
  }
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    if (segment_each_frame) seg(si, sws, planes);
    det(di, ws, st, res);
    benchmark::DoNotOptimize(res.scan.body.data());
  }
  pf.report(state);
  state.counters["obstacles"] = static_cast<double>(res.obstacles.size());
  state.counters["plane_objects"] = static_cast<double>(res.plane_objects);
}

void BM_ObstacleDetectorWithPlanes(benchmark::State& state, const std::string& scene,
                                   bool outdoor) {
  run_with_planes(state, scene, outdoor, false);
}

void BM_PlanesAndObstacles(benchmark::State& state, const std::string& scene, bool outdoor) {
  run_with_planes(state, scene, outdoor, true);
}

void BM_PclEuclideanClusters(benchmark::State& state, const std::string& scene, bool outdoor) {
  const Input in = input_of(scene, outdoor);
  if (in.cloud.empty()) {
    state.SkipWithError("no Ok frame");
    return;
  }
  pcl::PointCloud<pcl::PointXYZ>::Ptr above(new pcl::PointCloud<pcl::PointXYZ>);
  above->reserve(static_cast<std::size_t>(in.cloud.total() / 4));
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  std::vector<pcl::PointIndices> clusters;
  const float top = in.plane.height_of(Eigen::Vector3f(0, 0, in.h)) + 0.3f;
  std::size_t n_clusters = 0;
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    above->clear();
    for (int v = 0; v < in.cloud.rows; v += 2) {
      const cv::Vec3f* row = in.cloud.ptr<cv::Vec3f>(v);
      for (int u = 0; u < in.cloud.cols; u += 2) {
        const cv::Vec3f& p = row[u];
        if (!std::isfinite(p[0])) continue;
        const float hgt = in.plane.height_of(Eigen::Vector3f(p[0], p[1], p[2]));
        if (hgt >= 0.15f && hgt <= top) above->push_back(pcl::PointXYZ(p[0], p[1], p[2]));
      }
    }
    clusters.clear();
    tree->setInputCloud(above);
    pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
    ec.setClusterTolerance(0.1);
    ec.setMinClusterSize(20);
    ec.setSearchMethod(tree);
    ec.setInputCloud(above);
    ec.extract(clusters);
    n_clusters = clusters.size();
    benchmark::DoNotOptimize(clusters.data());
  }
  pf.report(state);
  state.counters["clusters"] = static_cast<double>(n_clusters);
  state.counters["points"] = static_cast<double>(above->size());
}

BENCHMARK_CAPTURE(BM_ObstacleDetector, office, std::string("office"), false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PclEuclideanClusters, office, std::string("office"), false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_ObstacleDetectorWithPlanes, office, std::string("office"), false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PlanesAndObstacles, office, std::string("office"), false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_ObstacleDetector, steps, std::string("steps"), false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PclEuclideanClusters, steps, std::string("steps"), false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_ObstacleDetectorWithPlanes, steps, std::string("steps"), false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PlanesAndObstacles, steps, std::string("steps"), false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_ObstacleDetector, school_road, std::string("school_road"), true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_ObstacleDetectorPassiveStereo, school_road, std::string("school_road"), true,
                  true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_ObstacleDetectorPassiveStereo, school_road_band_off,
                  std::string("school_road"), true, false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PclEuclideanClusters, school_road, std::string("school_road"), true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_ObstacleDetectorWithPlanes, school_road, std::string("school_road"), true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_PlanesAndObstacles, school_road, std::string("school_road"), true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

TRAV_BENCHMARK_MAIN();
