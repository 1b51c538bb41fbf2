// SeededRegionGrower at 640x480 beside its peers, in one binary, on a real frame (TUM office, the
// open3d sample: grey floor between chairs, far floor without depth):
//  - ours: blur + HSV + Canny + seed model + growth with height/depth/edge barriers (1 and 2
//  threads);
//  - the image preparation alone, ours and OpenCV's (blur, HSV, grey, Canny);
//  - cv::floodFill on HSV with the Canny edges as its mask (the same blur/HSV/Canny work, one seed,
//    one global tolerance, no geometry);
//  - pcl::RegionGrowingRGB at 160x120 (every 4th pixel of the organised cloud; its own k-d tree).
// Geometry: plane fitted by least squares to a floor patch, refitted on its 3 cm inliers; the
// preliminary mask is those inliers (what GroundRansac returns). Counters: faults/frame.
// CPU time is the whole process's (all threads): on a shared, loaded machine it is the figure that
// compares; wall time there mostly measures the other tenants.
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/region_growing_rgb.h>
#include <Eigen/Dense>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_util.hpp"
#include "stages/edge_detect.hpp"
#include "traversable/seeded_region_grower.hpp"

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

struct Scene {
  cv::Mat color, depth, cloud, prelim, cam_points;
  trav::CameraIntrinsics K;
  Eigen::Matrix3f R;
  float height = 0.f;
  trav::Plane plane;
  cv::Point seed;
};

const Scene& scene() {
  static const Scene s = [] {
    Scene sc;
    const std::string dir = std::string(TRAV_DATA_DIR) + "/rgbd_open3d_samples/tum/";
    sc.color = cv::imread(dir + "TUM_color.png", cv::IMREAD_COLOR);
    cv::imread(dir + "TUM_depth.png", cv::IMREAD_UNCHANGED)
        .convertTo(sc.depth, CV_32FC1, 1.0 / 5000);
    sc.K.width = 640;
    sc.K.height = 480;
    sc.K.fx = 535.4;
    sc.K.fy = 539.2;
    sc.K.cx = 320.1;
    sc.K.cy = 247.6;
    sc.cam_points.create(480, 640, CV_32FC3);
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 640; ++u) {
        const float z = sc.depth.at<float>(v, u);
        sc.cam_points.at<cv::Vec3f>(v, u) =
            z > 0 ? cv::Vec3f(static_cast<float>((u - sc.K.cx) / sc.K.fx * z),
                              static_cast<float>((v - sc.K.cy) / sc.K.fy * z), z)
                  : cv::Vec3f(kNaN, kNaN, kNaN);
      }
    Eigen::Vector3d n(0, -1, 0);
    double d = 0;
    const cv::Rect patch(250, 420, 120, 50);
    for (int it = 0; it < 3; ++it) {
      Eigen::Vector3d m = Eigen::Vector3d::Zero();
      Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
      std::vector<Eigen::Vector3d> pts;
      for (int v = 0; v < 480; ++v)
        for (int u = 0; u < 640; ++u) {
          const cv::Vec3f p = sc.cam_points.at<cv::Vec3f>(v, u);
          if (!(p[2] > 0)) continue;
          const Eigen::Vector3d q(p[0], p[1], p[2]);
          if (it == 0 ? patch.contains({u, v}) : std::fabs(n.dot(q) + d) < 0.03) pts.push_back(q);
        }
      for (const auto& q : pts) m += q;
      m /= static_cast<double>(pts.size());
      for (const auto& q : pts) C += (q - m) * (q - m).transpose();
      n = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C).eigenvectors().col(0);
      if (n.y() > 0) n = -n;
      d = -n.dot(m);
    }
    const Eigen::Vector3f z = n.cast<float>();
    const Eigen::Vector3f y = (Eigen::Vector3f::UnitZ() - z * z.z()).normalized();
    sc.R.row(0) = y.cross(z);
    sc.R.row(1) = y;
    sc.R.row(2) = z;
    sc.height = static_cast<float>(d);
    sc.cloud.create(480, 640, CV_32FC3);
    sc.prelim.create(480, 640, CV_8UC1);
    for (int v = 0; v < 480; ++v)
      for (int u = 0; u < 640; ++u) {
        const cv::Vec3f p = sc.cam_points.at<cv::Vec3f>(v, u);
        if (!(p[2] > 0)) {
          sc.cloud.at<cv::Vec3f>(v, u) = p;
          sc.prelim.at<std::uint8_t>(v, u) = 0;
          continue;
        }
        const Eigen::Vector3f w =
            sc.R * Eigen::Vector3f(p[0], p[1], p[2]) + Eigen::Vector3f(0, 0, sc.height);
        sc.cloud.at<cv::Vec3f>(v, u) = cv::Vec3f(w.x(), w.y(), w.z());
        sc.prelim.at<std::uint8_t>(v, u) = std::fabs(w.z()) < 0.03f ? 255 : 0;
      }
    sc.seed = cv::Point(310, 445);
    return sc;
  }();
  return s;
}

void BM_SeededRegionGrower(benchmark::State& state) {
  const Scene& s = scene();
  auto p = trav::SeededRegionGrower::indoor();
  p.num_threads = static_cast<int>(state.range(0));
  const trav::SeededRegionGrower grower(p);
  trav::SeededRegionGrower::Workspace ws;
  trav::SeededRegionGrower::Result res;
  const trav::SeededRegionGrower::Input in{s.color, s.prelim, s.cloud, s.depth,
                                           s.plane, s.K,      s.R,     s.height};
  grower(in, ws, res);  // warm-up: buffers sized
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    grower(in, ws, res);
    benchmark::DoNotOptimize(res.trav_px);
  }
  pf.report(state);
  state.counters["trav_px"] = res.trav_px;
  state.counters["expanded_no_depth_px"] = res.expanded_no_depth_px;
}
BENCHMARK(BM_SeededRegionGrower)
    ->Arg(1)
    ->Arg(2)
    ->MeasureProcessCPUTime()
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);

// Peer: the same image work followed by cv::floodFill from one floor seed, hue/sat/value tolerance
// (6 deg, 40, 40 on 0..255 scales), the Canny edges as the fill barrier (floodFill's mask).
void BM_FloodFillHsvCanny(benchmark::State& state) {
  const Scene& s = scene();
  cv::Mat blurred, hsv, grey, edges, mask(482, 642, CV_8UC1);
  auto run = [&] {
    cv::GaussianBlur(s.color, blurred, cv::Size(5, 5), 0.0);
    cv::cvtColor(blurred, hsv, cv::COLOR_BGR2HSV_FULL);
    cv::cvtColor(blurred, grey, cv::COLOR_BGR2GRAY);
    cv::Canny(grey, edges, 40, 110);
    mask.setTo(0);
    edges.copyTo(mask(cv::Rect(1, 1, 640, 480)));
    return cv::floodFill(hsv, mask, s.seed, cv::Scalar(), nullptr, cv::Scalar(4, 40, 40),
                         cv::Scalar(4, 40, 40), 4 | cv::FLOODFILL_MASK_ONLY | (128 << 8));
  };
  run();  // warm-up: buffers sized
  int filled = 0;
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    filled = run();
    benchmark::DoNotOptimize(filled);
  }
  pf.report(state);
  state.counters["filled_px"] = filled;
}
BENCHMARK(BM_FloodFillHsvCanny)
    ->MeasureProcessCPUTime()
    ->Unit(benchmark::kMillisecond)
    ->MinTime(1.0);

// The grower's image preparation alone, one thread: our blur + grey (edge_detect.hpp), OpenCV's
// HSV, our Canny; beside the OpenCV calls it replaced (bit-identical output,
// tests/edge_detect_test). OpenCV's Canny and cvtColor may use the 2-thread pool internally: CPU
// time is the process's. Times one image preparation (`run` fills `edges`) after a warm-up that
// sizes its buffers.
template <typename Run>
void time_image_prep(benchmark::State& state, Run& run, const cv::Mat& edges) {
  run();  // warm-up: buffers sized
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    run();
    benchmark::DoNotOptimize(edges.data);
  }
  pf.report(state);
  state.counters["edge_px"] = cv::countNonZero(edges);
}

void BM_ImagePrepOurs(benchmark::State& state) {
  const Scene& s = scene();
  cv::Mat blurred(480, 640, CV_8UC3), grey(480, 640, CV_8UC1), hsv(480, 640, CV_8UC3),
      edges(480, 640, CV_8UC1);
  cv::Mat blur_rows, sobel_rows, map;
  std::vector<std::int32_t> stack(640 * 480);
  int low = 0, high = 0;
  trav::detail::canny_thresholds(40, 110, low, high);
  auto run = [&] {
    trav::detail::blur_bgr_rows(s.color, 5, 0, 480, blur_rows, blurred, grey);
    cv::cvtColor(blurred, hsv, cv::COLOR_BGR2HSV_FULL);
    trav::detail::canny_prepare_map(grey.size(), map);
    const int n =
        trav::detail::canny_nms_rows(grey, low, high, 0, 480, sobel_rows, map, stack.data());
    trav::detail::canny_hysteresis(map, stack.data(), n);
    trav::detail::canny_edges_rows(map, 0, 480, edges);
  };
  time_image_prep(state, run, edges);
}
BENCHMARK(BM_ImagePrepOurs)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond)->MinTime(1.0);

void BM_ImagePrepOpenCv(benchmark::State& state) {
  const Scene& s = scene();
  cv::Mat blurred, grey, hsv, edges;
  auto run = [&] {
    cv::GaussianBlur(s.color, blurred, cv::Size(5, 5), 0.0);
    cv::cvtColor(blurred, hsv, cv::COLOR_BGR2HSV_FULL);
    cv::cvtColor(blurred, grey, cv::COLOR_BGR2GRAY);
    cv::Canny(grey, edges, 40, 110, 3, false);
  };
  time_image_prep(state, run, edges);
}
BENCHMARK(BM_ImagePrepOpenCv)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond)->MinTime(1.0);

// Peer: PCL RegionGrowingRGB on the 160x120 subsample (colour + distance criteria, no normals).
void BM_PclRegionGrowingRgb160x120(benchmark::State& state) {
  const Scene& s = scene();
  pcl::PointCloud<pcl::PointXYZRGB>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZRGB>);
  for (int v = 0; v < 480; v += 4)
    for (int u = 0; u < 640; u += 4) {
      const cv::Vec3f p = s.cloud.at<cv::Vec3f>(v, u);
      if (!(p[2] == p[2])) continue;  // PCL's k-d tree needs finite points
      pcl::PointXYZRGB q;
      q.x = p[0];
      q.y = p[1];
      q.z = p[2];
      const cv::Vec3b c = s.color.at<cv::Vec3b>(v, u);
      q.b = c[0];
      q.g = c[1];
      q.r = c[2];
      cloud->push_back(q);
    }
  pcl::search::Search<pcl::PointXYZRGB>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZRGB>);
  std::size_t clusters = 0;
  trav::bench::PageFaultCounter pf;
  for (auto _ : state) {
    pcl::RegionGrowingRGB<pcl::PointXYZRGB> reg;
    reg.setInputCloud(cloud);
    reg.setSearchMethod(tree);
    reg.setDistanceThreshold(0.05f);
    reg.setPointColorThreshold(6.f);
    reg.setRegionColorThreshold(5.f);
    reg.setMinClusterSize(50);
    std::vector<pcl::PointIndices> out;
    reg.extract(out);
    clusters = out.size();
    benchmark::DoNotOptimize(clusters);
  }
  pf.report(state);
  state.counters["points"] = static_cast<double>(cloud->size());
  state.counters["clusters"] = static_cast<double>(clusters);
}
BENCHMARK(BM_PclRegionGrowingRgb160x120)
    ->MeasureProcessCPUTime()
    ->Unit(benchmark::kMillisecond)
    ->MinTime(2.0);

}  // namespace

TRAV_BENCHMARK_MAIN();
