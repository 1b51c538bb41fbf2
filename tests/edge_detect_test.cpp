// The grower's hand-written blur + grey + Canny (libtraversable/core/stages/edge_detect.hpp)
// against the OpenCV 4.6 calls they replace, on real frames of every indoor/outdoor set in
// ../shared/data, simulator frames, and random-noise images (the densest edges, every gradient
// direction). They must be bit-identical: the grower's masks then cannot change by the replacement.
#include "stages/edge_detect.hpp"

#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "traversable/simulator.hpp"

namespace trav {
namespace {

std::vector<std::pair<std::string, cv::Mat>> real_frames() {
  const std::string d = std::string(TRAV_DATA_DIR) + "/";
  const char* files[] = {"rgbd_open3d_samples/tum/TUM_color.png",
                         "rgbd_open3d_samples/sun/SUN_color.jpg",
                         "rgbd_open3d_samples/icl_nuim_synthetic/color/00000.jpg",
                         "rgbd_slambook_nyu_home/color/1.png",
                         "rgbd_slambook_nyu_home/color/4.png",
                         "rgbd_slambook_tum_desk/1.png",
                         "pcd_pcl_test/grabber_sequence/tiff/frame_20121214T142256.332395_rgb.tiff",
                         "road_kitti_lane_gt/training/image_2/um_000000.png"};
  std::vector<std::pair<std::string, cv::Mat>> out;
  for (const char* f : files) {
    cv::Mat m = cv::imread(d + f, cv::IMREAD_COLOR);
    EXPECT_FALSE(m.empty()) << "cannot read " << d + f;
    if (!m.empty()) out.emplace_back(f, m);
  }
  return out;
}

std::vector<std::pair<std::string, cv::Mat>> sim_frames() {
  std::vector<std::pair<std::string, cv::Mat>> out;
  for (const char* scene : {"office", "corridor", "school_road", "dropoff"}) {
    SimOptions o;
    o.frames = 2;
    o.render_stereo = false;
    SimSource src(scene, o);
    FrameSet f;
    while (src.grab(f) == FrameSetSource::Grab::Ok)
      out.emplace_back(std::string("sim:") + scene, f.color.clone());
  }
  return out;
}

std::vector<std::pair<std::string, cv::Mat>> noise_frames() {
  std::vector<std::pair<std::string, cv::Mat>> out;
  cv::RNG rng(7);
  for (const cv::Size sz :
       {cv::Size(640, 480), cv::Size(33, 31), cv::Size(17, 9), cv::Size(5, 4)}) {
    cv::Mat m(sz, CV_8UC3);
    rng.fill(m, cv::RNG::UNIFORM, 0, 256);
    out.emplace_back("noise " + std::to_string(sz.width) + "x" + std::to_string(sz.height), m);
  }
  return out;
}

std::vector<std::pair<std::string, cv::Mat>> all_frames() {
  auto a = real_frames();
  for (auto& f : sim_frames()) a.push_back(f);
  for (auto& f : noise_frames()) a.push_back(f);
  return a;
}

// Our blur + grey, in `bands` row bands (as the grower's two tasks run them).
void our_blur(const cv::Mat& src, int k, int bands, cv::Mat& blurred, cv::Mat& gray) {
  blurred.create(src.size(), CV_8UC3);
  gray.create(src.size(), CV_8UC1);
  cv::Mat scratch;
  for (int b = 0; b < bands; ++b)
    detail::blur_bgr_rows(src, k, src.rows * b / bands, src.rows * (b + 1) / bands, scratch,
                          blurred, gray);
}

// banded_hysteresis: each band runs its own hysteresis and edge rows (as the grower's tasks do),
// then canny_hysteresis_cross completes what crosses between bands; else one hysteresis over the
// map.
void our_canny(const cv::Mat& gray, double lo, double hi, int bands, cv::Mat& edges,
               bool banded_hysteresis = false) {
  int low = 0, high = 0;
  detail::canny_thresholds(lo, hi, low, high);
  cv::Mat map, scratch;
  detail::canny_prepare_map(gray.size(), map);
  std::vector<std::int32_t> stack(gray.total());
  edges.create(gray.size(), CV_8UC1);
  if (banded_hysteresis) {
    std::vector<std::vector<std::int32_t>> cross(bands, std::vector<std::int32_t>(6 * gray.cols));
    std::vector<int> n_cross(bands, 0);
    for (int b = 0; b < bands; ++b) {
      const int r0 = gray.rows * b / bands, r1 = gray.rows * (b + 1) / bands;
      std::int32_t* st = stack.data() + r0 * gray.cols;
      const int n = detail::canny_nms_rows(gray, low, high, r0, r1, scratch, map, st);
      n_cross[b] = detail::canny_hysteresis_band(map, r0, r1, st, n, cross[b].data());
      detail::canny_edges_rows(map, r0, r1, edges);
    }
    for (int b = 0; b < bands; ++b)
      detail::canny_hysteresis_cross(map, cross[b].data(), n_cross[b], stack.data(), edges);
    return;
  }
  int n = 0;
  for (int b = 0; b < bands; ++b)
    n += detail::canny_nms_rows(gray, low, high, gray.rows * b / bands, gray.rows * (b + 1) / bands,
                                scratch, map, stack.data() + n);
  detail::canny_hysteresis(map, stack.data(), n);
  detail::canny_edges_rows(map, 0, gray.rows, edges);
}

TEST(EdgeDetect, BlurAndGreyAreBitIdenticalToOpenCv) {
  for (const auto& [name, img] : all_frames()) {
    for (const int k : {1, 3, 5, 7}) {
      for (const int bands : {1, 2}) {
        cv::Mat ref, ref_gray, ours, gray;
        cv::GaussianBlur(img, ref, cv::Size(k, k), 0.0);
        cv::cvtColor(ref, ref_gray, cv::COLOR_BGR2GRAY);
        our_blur(img, k, bands, ours, gray);
        EXPECT_EQ(cv::norm(ours, ref, cv::NORM_INF), 0.0)
            << name << " ksize " << k << " bands " << bands;
        EXPECT_EQ(cv::countNonZero(gray != ref_gray), 0)
            << name << " ksize " << k << " bands " << bands;
      }
    }
  }
}

TEST(EdgeDetect, GreyIsBitIdenticalToOpenCvForEveryColour) {
  // All 2^24 BGR colours, 1/16 of them per image (B's high bits fixed): the grey weights are the
  // one piece not pinned down by the real frames alone.
  cv::Mat img(256, 256 * 16, CV_8UC3), ref, blurred, ours;
  long differ = 0;
  for (int b_hi = 0; b_hi < 16; ++b_hi) {
    for (int g = 0; g < 256; ++g)
      for (int k = 0; k < 256 * 16; ++k)
        img.at<cv::Vec3b>(g, k) = cv::Vec3b(static_cast<uchar>(b_hi * 16 + k / 256),
                                            static_cast<uchar>(g), static_cast<uchar>(k % 256));
    cv::cvtColor(img, ref, cv::COLOR_BGR2GRAY);
    our_blur(img, 1, 1, blurred, ours);  // ksize 1: a copy, then grey
    differ += cv::countNonZero(ours != ref);
  }
  EXPECT_EQ(differ, 0);
}

TEST(EdgeDetect, CannyIsBitIdenticalToOpenCvL1Aperture3) {
  long edge_px = 0, total_px = 0;
  for (const auto& [name, img] : all_frames()) {
    cv::Mat blurred, gray;
    cv::GaussianBlur(img, blurred, cv::Size(5, 5), 0.0);
    cv::cvtColor(blurred, gray, cv::COLOR_BGR2GRAY);
    // The grower's defaults, the swept ones of the stage doc, and swapped thresholds.
    const double th[][2] = {{40, 110}, {20, 60}, {60, 150}, {110, 40}, {40.7, 110.2}};
    for (const auto& t : th) {
      cv::Mat ref;
      cv::Canny(gray, ref, t[0], t[1], 3, false);
      for (const int bands : {1, 2, 3}) {
        cv::Mat ours, ours_banded;
        our_canny(gray, t[0], t[1], bands, ours);
        EXPECT_EQ(cv::countNonZero(ours != ref), 0)
            << name << " thresholds " << t[0] << "/" << t[1] << " bands " << bands;
        our_canny(gray, t[0], t[1], bands, ours_banded, true);
        EXPECT_EQ(cv::countNonZero(ours_banded != ref), 0)
            << name << " thresholds " << t[0] << "/" << t[1] << " bands " << bands
            << ", hysteresis per band";
        if (bands == 1 && t[0] == 40 && t[1] == 110) {
          edge_px += cv::countNonZero(ref);
          total_px += static_cast<long>(ref.total());
        }
      }
    }
  }
  // Not vacuous: the frames do have edges (real frames a few %, noise far more).
  EXPECT_GT(edge_px, total_px / 50);
}

}  // namespace
}  // namespace trav
