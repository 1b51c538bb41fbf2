// tum: and rec: folders whose depth is in its own camera (depth.registered_to_color = 0, what a
// calibrated Structure-Sensor rig records): the sources register it to colour with the z-buffered
// DepthRegistration. Known geometry: a wall at 3 m and a box face at 1.2 m seen by a 320x240 depth
// camera 25 mm to the right of a 640x480 colour camera.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include <unistd.h>

#include "traversable/recording.hpp"
#include "traversable/tum_source.hpp"

namespace trav {
namespace {

namespace fs = std::filesystem;

constexpr double kFd = 290.0, kCxd = 159.5, kCyd = 119.5;  // depth camera
constexpr double kFc = 525.0, kCxc = 319.5, kCyc = 239.5;  // colour camera
constexpr double kTx = 0.025;                              // depth origin in colour, m

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

class UnregisteredDepth : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    // Per parameter and per process (two builds' suites may run at once on one machine).
    dir_ =
        fs::temp_directory_path() / ("trav_unreg_" + GetParam() + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "rgb");
    fs::create_directories(dir_ / "depth");
    cv::imwrite((dir_ / "rgb" / "1.000000.png").string(),
                cv::Mat(480, 640, CV_8UC3, cv::Scalar(90, 120, 140)));
    cv::Mat d(240, 320, CV_16UC1, cv::Scalar(3000));  // mm, scale 0.001
    d(cv::Rect(100, 80, 60, 60)).setTo(1200);
    d(cv::Rect(0, 0, 320, 4)).setTo(0);  // no measurement
    cv::imwrite((dir_ / "depth" / "1.000000.png").string(), d);
    write_text(dir_ / "rgb.txt", "1.000000 rgb/1.000000.png\n");
    write_text(dir_ / "depth.txt", "1.000000 depth/1.000000.png\n");
    write_text(
        dir_ / "calib.yaml",
        "%YAML:1.0\n"
        "color: { width: 640, height: 480, fx: 525, fy: 525, cx: 319.5, cy: 239.5 }\n"
        "depth: { scale: 0.001, registered_to_color: 0, width: 320, height: 240, fx: 290, fy: "
        "290,\n"
        "         cx: 159.5, cy: 119.5, T_color_depth: [1,0,0,0.025, 0,1,0,0, 0,0,1,0, 0,0,0,1] }\n"
        "rig: { camera_height: 1.5 }\n");
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::unique_ptr<FrameSetSource> open() {
    if (GetParam() == "tum") return std::make_unique<TumSource>(dir_.string());
    return std::make_unique<RecordingSource>(dir_.string());
  }

  // Colour pixel of depth pixel (u, v) at depth z.
  static cv::Point2d to_color(double u, double v, double z) {
    const double X = z * (u - kCxd) / kFd + kTx, Y = z * (v - kCyd) / kFd;
    return {kFc * X / z + kCxc, kFc * Y / z + kCyc};
  }

  fs::path dir_;
};

TEST_P(UnregisteredDepth, IsRegisteredToColourWithTheNearerSurfaceWinning) {
  auto src = open();
  EXPECT_FALSE(src->calibration().depth.registered_to_color);
  FrameSet f;
  ASSERT_EQ(src->grab(f), FrameSetSource::Grab::Ok) << f.error;
  ASSERT_EQ(f.depth.size(), cv::Size(640, 480));
  ASSERT_EQ(f.depth.type(), CV_32FC1);
  // Box centre and a wall point land where the geometry says, with their depths.
  const cv::Point2d box = to_color(129.5, 109.5, 1.2);
  const cv::Point2d wall = to_color(250.0, 200.0, 3.0);
  EXPECT_NEAR(f.depth.at<float>(cvRound(box.y), cvRound(box.x)), 1.2f, 1e-4);
  EXPECT_NEAR(f.depth.at<float>(cvRound(wall.y), cvRound(wall.x)), 3.0f, 1e-4);
  // The box moves 525 * 0.025 / 1.2 = 10.9 px in colour, the wall behind it 4.4 px: where both
  // land, the z-buffer keeps the box. Every pixel inside the box's footprint is the box.
  const cv::Point2d tl = to_color(100, 80, 1.2), br = to_color(159, 139, 1.2);
  int box_px = 0, other = 0;
  for (int v = cvCeil(tl.y) + 1; v < cvFloor(br.y); ++v) {
    for (int u = cvCeil(tl.x) + 1; u < cvFloor(br.x); ++u) {
      const float z = f.depth.at<float>(v, u);
      (std::abs(z - 1.2f) < 1e-3f ? box_px : other) += 1;
    }
  }
  EXPECT_GT(box_px, 10000);
  EXPECT_EQ(other, 0);
  // Colour pixels the depth camera does not see stay 0 (no measurement), never a made-up depth.
  EXPECT_EQ(f.depth.at<float>(0, 320), 0.f);
}

TEST_P(UnregisteredDepth, DepthImageOfTheWrongSizeIsAFrameErrorNamingIt) {
  cv::imwrite((dir_ / "depth" / "1.000000.png").string(),
              cv::Mat(480, 640, CV_16UC1, cv::Scalar(1000)));
  auto src = open();
  FrameSet f;
  ASSERT_EQ(src->grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_NE(f.error.find("depth image"), std::string::npos) << f.error;
  EXPECT_NE(f.error.find("320x240"), std::string::npos) << f.error;
}

INSTANTIATE_TEST_SUITE_P(Sources, UnregisteredDepth, ::testing::Values("tum", "rec"));

}  // namespace
}  // namespace trav
