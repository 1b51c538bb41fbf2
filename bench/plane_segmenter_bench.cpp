// PlaneSegmenter beside OpenCV contrib's cv::rgbd::RgbdPlane and PCL's
// OrganizedMultiPlaneSegmentation, in the same binary, on the same 640x480 ray-cast room (floor,
// two walls, a table top at 0.74 m, a step 0.17 m high with its riser; sensor noise
// 0.002 + 0.0014 z^2 m, tests/rect_scene.hpp), 2 threads at most.
//  - ours: the whole stage (block means, normals, growing, merging, labels, extents, roles);
//  - RgbdPlane: RGBD_PLANE_METHOD_DEFAULT on the camera-frame points (it computes its own normals),
//    block 40, min size 1600 px, 0.01 m threshold plus the same noise model as sensor error;
//  - PCL: IntegralImageNormalEstimation (AVERAGE_3D_GRADIENT, depth-change factor 0.02, smoothing
//    10) and OrganizedMultiPlaneSegmentation::segment (min 1600 inliers, 3 deg, 0.02 m), the
//    recommended organised pipeline.
// Counters: found (planted planes matched: normal within 10 deg, centre within 0.15 m of the
// plane, of 6), normal_deg / offset_m (mean error of the matched ones), planes (reported),
// faults/frame.
#include <pcl/features/integral_image_normal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/organized_multi_plane_segmentation.h>

#include <Eigen/Geometry>
#include <opencv2/rgbd.hpp>
#include <string>
#include <vector>

#include "../tests/rect_scene.hpp"
#include "bench_util.hpp"
#include "traversable/pcl_interop.hpp"  // PCL builds only (the peer): left out without trav::pcl
#include "traversable/plane_segmenter.hpp"

namespace {

using trav::test::Rect;

struct Scene {
  std::vector<Rect> rects;
  cv::Mat world, camera;
};

const Scene& scene() {
  static const Scene s = [] {
    Scene sc;
    using namespace trav::test;
    sc.rects = {
        floor_rect(-1.5f, 1.8f, 0.f, 4.f),           front_wall(4.f, -1.5f, 1.8f, 0.f, 2.6f),
        side_wall(-1.5f, 0.f, 4.f, 0.f, 2.6f),       floor_rect(0.3f, 1.3f, 2.f, 2.8f, 0.74f),
        floor_rect(-1.2f, -0.2f, 1.6f, 2.4f, 0.17f), front_wall(1.6f, -1.2f, -0.2f, 0.f, 0.17f)};
    sc.world = render_rects(sc.rects, 3, 1.f, &sc.camera);
    return sc;
  }();
  return s;
}

struct Found {
  Eigen::Vector3f n;
  float d;
};

// Matches planted planes to found ones (world frame) and sets the accuracy counters.
void score(benchmark::State& state, const std::vector<Found>& found) {
  int hits = 0;
  double deg = 0, off = 0;
  for (const Rect& r : scene().rects) {
    float best = 1e9f, best_off = 0.f;
    for (const Found& f : found) {
      const float a =
          std::acos(std::min(1.f, std::abs(f.n.normalized().dot(r.normal())))) * 57.29578f;
      const float o = std::abs(f.n.dot(r.centre()) + f.d);
      if (a < 10.f && o < 0.15f && a < best) {
        best = a;
        best_off = o;
      }
    }
    if (best < 1e9f) {
      ++hits;
      deg += best;
      off += best_off;
    }
  }
  state.counters["found"] = hits;
  state.counters["normal_deg"] = hits ? deg / hits : -1;
  state.counters["offset_m"] = hits ? off / hits : -1;
  state.counters["planes"] = static_cast<double>(found.size());
}

// Camera-frame plane n.x + d = 0 to the world frame of the scene.
Found to_world(const Eigen::Vector3f& nc, float dc) {
  const Eigen::Matrix3f R = trav::test::pitched_camera(trav::test::kScenePitchDeg);
  const Eigen::Vector3f c(0, 0, trav::test::kSceneCameraHeight);
  const float len = nc.norm();
  const Eigen::Vector3f nw = R * nc / len;
  return {nw, dc / len - nw.dot(c)};
}

void BM_PlaneSegmenter(benchmark::State& state) {
  const Scene& sc = scene();
  trav::PlaneSegmenter seg({});
  trav::PlaneSegmenter::Workspace ws;
  trav::PlaneSegmenter::Result res;
  const trav::Plane ground;
  const trav::PlaneSegmenter::Input in{sc.world, nullptr, &ground, trav::test::kSceneCameraHeight};
  seg(in, ws, res);
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    seg(in, ws, res);
    benchmark::DoNotOptimize(res.planes.data());
  }
  pf.report(state);
  std::vector<Found> found;
  for (const auto& p : res.planes) found.push_back({p.n, p.d});
  score(state, found);
}

void BM_RgbdPlane(benchmark::State& state) {
  const Scene& sc = scene();
  cv::rgbd::RgbdPlane plane(cv::rgbd::RgbdPlane::RGBD_PLANE_METHOD_DEFAULT, 40, 1600, 0.01, 0.002,
                            0.0, 0.0014);
  cv::Mat mask, coeffs;
  plane(sc.camera, mask, coeffs);
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    plane(sc.camera, mask, coeffs);
    benchmark::DoNotOptimize(coeffs.data);
  }
  pf.report(state);
  std::vector<Found> found;
  for (int k = 0; k < coeffs.rows; ++k) {
    const cv::Vec4f c = coeffs.at<cv::Vec4f>(k);
    found.push_back(to_world({c[0], c[1], c[2]}, c[3]));
  }
  score(state, found);
}

void BM_PclOrganizedMultiPlane(benchmark::State& state) {
  const Scene& sc = scene();
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>(640, 480));
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const cv::Vec3f& p = sc.camera.at<cv::Vec3f>(v, u);
      (*cloud)(static_cast<std::uint32_t>(u), static_cast<std::uint32_t>(v)) =
          pcl::PointXYZ(p[0], p[1], p[2]);
    }
  cloud->is_dense = false;
  pcl::IntegralImageNormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
  ne.setNormalEstimationMethod(ne.AVERAGE_3D_GRADIENT);
  ne.setMaxDepthChangeFactor(0.02f);
  ne.setNormalSmoothingSize(10.f);
  pcl::OrganizedMultiPlaneSegmentation<pcl::PointXYZ, pcl::Normal, pcl::Label> mps;
  mps.setMinInliers(1600);
  mps.setAngularThreshold(3.0 * M_PI / 180.0);
  mps.setDistanceThreshold(0.02);
  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  std::vector<pcl::ModelCoefficients> coeffs;
  std::vector<pcl::PointIndices> inliers;
  const auto run = [&] {
    ne.setInputCloud(cloud);
    ne.compute(*normals);
    mps.setInputNormals(normals);
    mps.setInputCloud(cloud);
    coeffs.clear();
    inliers.clear();
    mps.segment(coeffs, inliers);
  };
  run();
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    run();
    benchmark::DoNotOptimize(coeffs.data());
  }
  pf.report(state);
  std::vector<Found> found;
  for (const auto& c : coeffs)
    found.push_back(to_world({c.values[0], c.values[1], c.values[2]}, c.values[3]));
  score(state, found);
}

BENCHMARK(BM_PlaneSegmenter)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_RgbdPlane)->Unit(benchmark::kMillisecond)->MinTime(1.0);
BENCHMARK(BM_PclOrganizedMultiPlane)->Unit(benchmark::kMillisecond)->MinTime(1.0);

}  // namespace

TRAV_BENCHMARK_MAIN();
