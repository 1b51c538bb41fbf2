// Speed of chessboard calibration on OpenCV's real stereo views (9x6, 640x480, shared/data):
//  - corner detection per image: ours (findChessboardCornersSB + classic fallback, canonical order,
//    sharpness) beside the peers findChessboardCornersSB alone and OpenCV's calibration-sample path
//    (findChessboardCorners + 11x11 cornerSubPix);
//  - a view with part of the board in it (nothing found: the cost of a miss);
//  - BoardPlaneRefiner per view, with its edge-model fit beside cornerSubPix on the patch alone;
//  - a 40-view stereo calibration end to end (80 detections, 2 mono solves with rejection and
//    three rounds of board-plane refinement, the stereo solve, rectification), the 13 real pairs
//    repeated as 40 views.
// Data folder: TRAV_DATA_DIR from the environment, else ../shared/data beside the source tree.
#include <algorithm>
#include <cstdlib>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_util.hpp"
#include "traversable/rig_calibration.hpp"

namespace {

namespace tc = trav::calibration;

const char* const kViews[] = {"01", "02", "03", "04", "05", "06", "07",
                              "08", "09", "11", "12", "13", "14"};

std::string data_dir() {
  const char* env = std::getenv("TRAV_DATA_DIR");
  return env != nullptr ? env : TRAV_DATA_DIR;
}

const std::map<std::string, std::vector<cv::Mat>>& images() {
  static const auto m = [] {
    std::map<std::string, std::vector<cv::Mat>> out;
    for (const char* cam : {"left", "right"}) {
      for (const char* v : kViews) {
        const std::string p = data_dir() + "/calib_opencv_chessboard/" + cam + v + ".jpg";
        cv::Mat img = cv::imread(p, cv::IMREAD_GRAYSCALE);
        if (img.empty()) throw std::runtime_error("cannot read " + p + " (set TRAV_DATA_DIR)");
        out[cam].push_back(img);
      }
    }
    return out;
  }();
  return m;
}

tc::Board board() {
  tc::Board b;
  b.inner_corners = {9, 6};
  b.square_m = 0.025;
  return b;
}

void BM_CornerDetect_Ours(benchmark::State& state) {
  tc::CornerDetector::Params p;
  p.board = board();
  const tc::CornerDetector detect(p);
  const auto& imgs = images().at("left");
  std::size_t i = 0;
  for (auto _ : state) {
    tc::ViewDetection d = detect(imgs[i++ % imgs.size()], "v");
    benchmark::DoNotOptimize(d.corners.data());
  }
}
BENCHMARK(BM_CornerDetect_Ours)->Unit(benchmark::kMillisecond);

// A view with part of the board in it (each real view with the right 45 % painted grey): no
// board is found, after SB and the classic fallback have both tried. The classic detector with
// adaptive threshold *and* image normalisation spent 4-5 s of CPU on such views.
void BM_CornerDetect_Ours_PartBoard(benchmark::State& state) {
  tc::CornerDetector::Params p;
  p.board = board();
  const tc::CornerDetector detect(p);
  std::vector<cv::Mat> cut;
  for (const cv::Mat& m : images().at("left")) {
    cv::Mat c = m.clone();
    c(cv::Rect(c.cols * 55 / 100, 0, c.cols - c.cols * 55 / 100, c.rows)).setTo(128);
    cut.push_back(c);
  }
  std::size_t i = 0;
  for (auto _ : state) {
    tc::ViewDetection d = detect(cut[i++ % cut.size()], "v");
    if (d.found) state.SkipWithError("a board was found in a view with part of one");
    benchmark::DoNotOptimize(d.corners.data());
  }
}
BENCHMARK(BM_CornerDetect_Ours_PartBoard)->Unit(benchmark::kMillisecond);

void BM_CornerDetect_PeerSB(benchmark::State& state) {
  const auto& imgs = images().at("left");
  std::size_t i = 0;
  std::vector<cv::Point2f> c;
  for (auto _ : state) {
    const bool ok = cv::findChessboardCornersSB(imgs[i++ % imgs.size()], {9, 6}, c);
    benchmark::DoNotOptimize(ok);
  }
}
BENCHMARK(BM_CornerDetect_PeerSB)->Unit(benchmark::kMillisecond);

void BM_CornerDetect_PeerClassicSubPix(benchmark::State& state) {
  const auto& imgs = images().at("left");
  std::size_t i = 0;
  std::vector<cv::Point2f> c;
  for (auto _ : state) {
    const cv::Mat& m = imgs[i++ % imgs.size()];
    if (cv::findChessboardCorners(m, {9, 6}, c,
                                  cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
      cv::cornerSubPix(m, c, {11, 11}, {-1, -1},
                       {cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.0001});
    }
    benchmark::DoNotOptimize(c.data());
  }
}
BENCHMARK(BM_CornerDetect_PeerClassicSubPix)->Unit(benchmark::kMillisecond);

// BoardPlaneRefiner on one real left view (54 corners) with the left camera's solve and the
// view's pose: with the edge-model fit (the default) beside cornerSubPix on the patch alone.
void board_plane_refine(benchmark::State& state, bool edge_fit) {
  static const auto solve = [] {
    tc::CornerDetector::Params dp;
    dp.board = board();
    const tc::CornerDetector detect(dp);
    std::vector<tc::ViewDetection> views;
    for (std::size_t k = 0; k < images().at("left").size(); ++k)
      views.push_back(detect(images().at("left")[k], kViews[k]));
    tc::MonoCalibrator::Params mp;
    mp.board = board();
    return std::make_pair(views, tc::MonoCalibrator(mp)("left", views));
  }();
  const auto& [views, r] = solve;
  tc::BoardPlaneRefiner::Params rp;
  rp.board = board();
  rp.edge_fit = edge_fit;
  const tc::BoardPlaneRefiner refine(rp);
  std::size_t i = 0;
  for (auto _ : state) {
    const std::size_t v = i++ % r.used_views.size();
    const auto d = std::find_if(views.begin(), views.end(), [&](const tc::ViewDetection& x) {
      return x.view == r.used_views[v];
    });
    const std::size_t k = static_cast<std::size_t>(d - views.begin());
    std::vector<cv::Point2f> c = d->corners;
    benchmark::DoNotOptimize(
        refine(images().at("left")[k], r.intrinsics, r.rvecs[v], r.tvecs[v], c));
  }
}
void BM_BoardPlaneRefine_EdgeFit(benchmark::State& state) { board_plane_refine(state, true); }
BENCHMARK(BM_BoardPlaneRefine_EdgeFit)->Unit(benchmark::kMillisecond);
void BM_BoardPlaneRefine_PeerSubPixOnly(benchmark::State& state) {
  board_plane_refine(state, false);
}
BENCHMARK(BM_BoardPlaneRefine_PeerSubPixOnly)->Unit(benchmark::kMillisecond);

void BM_StereoCalibration40Views(benchmark::State& state) {
  tc::CornerDetector::Params dp;
  dp.board = board();
  const tc::CornerDetector detect(dp);
  tc::RigParams rp;
  rp.mono.board = board();
  for (auto _ : state) {
    std::map<std::string, std::vector<tc::ViewDetection>> views;
    tc::RigImages by_name;  // what trav-calibrate passes: the board-plane refinement runs
    for (const auto& [cam, imgs] : images()) {
      for (int k = 0; k < 40; ++k) {
        const cv::Mat& img = imgs[static_cast<std::size_t>(k) % imgs.size()];
        views[cam].push_back(detect(img, std::to_string(k)));
        by_name[cam][std::to_string(k)] = img;
      }
    }
    const tc::RigResult r = tc::calibrate_rig(views, rp, &by_name);
    benchmark::DoNotOptimize(r.left_right.rms_px);
  }
}
BENCHMARK(BM_StereoCalibration40Views)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace

TRAV_BENCHMARK_MAIN()
