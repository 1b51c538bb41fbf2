// trav::hw's schemes in the SourceRegistry (hw_sources.hpp): added only by the explicit call,
// once; a camera (the side-by-side replay twin of the UVC camera, on images written here) opened
// as a live source with the sync rates of the device and the --calib calibration, reopened after
// Gone; the IMU schemes with their rates; and every refusal naming the URI and the reason.
#include "traversable/hw_sources.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "traversable/errors.hpp"

namespace trav {
namespace {

using ::testing::HasSubstr;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& tag) {
  const fs::path p =
      fs::temp_directory_path() / ("trav_hw_sources_test_" + tag + "_" +
                                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

template <class F>
std::string config_error(F f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(HwSources, RegisteredOnlyByTheExplicitCallAndOnlyOnce) {
  SourceRegistry r = SourceRegistry::core();
  for (const char* uri : {"openni2", "uvc-stereo:/dev/video0", "sbs:/tmp", "realsense",
                          "lpms:/dev/ttyUSB0", "mpu6050:/dev/i2c-1", "text:/dev/ttyACM0"}) {
    EXPECT_FALSE(r.kind(uri).has_value()) << uri << " is there before hw::register_sources()";
  }
  hw::register_sources(r);
  EXPECT_EQ(r.schemes(SourceRegistry::Kind::Live),
            (std::vector<std::string>{"openni2", "realsense", "sbs", "sim-live", "uvc-stereo"}));
  EXPECT_EQ(r.schemes(SourceRegistry::Kind::Imu),
            (std::vector<std::string>{"lpms", "mpu6050", "text"}));
  EXPECT_EQ(r.schemes(SourceRegistry::Kind::Playback),
            (std::vector<std::string>{"rec", "sim", "tum"}));
  EXPECT_EQ(r.kind("realsense?ir=1"), SourceRegistry::Kind::Live);
  EXPECT_EQ(r.kind("text:/dev/ttyACM0"), SourceRegistry::Kind::Imu);
  // Cameras cannot tell where they are.
  EXPECT_EQ(r.hints("uvc-stereo:/dev/video0").environment, ScenarioHints::Environment::Unknown);
  EXPECT_THAT(config_error([&] { hw::register_sources(r); }), HasSubstr("registered already"));
  // all_sources() is the same as core() + register_sources().
  const SourceRegistry all = hw::all_sources();
  EXPECT_EQ(all.schemes(SourceRegistry::Kind::Live), r.schemes(SourceRegistry::Kind::Live));
  EXPECT_EQ(all.schemes(SourceRegistry::Kind::Imu), r.schemes(SourceRegistry::Kind::Imu));
}

TEST(HwSources, ACameraOpensLiveWithTheDeviceRatesAndTheGivenCalibration) {
  const fs::path dir = fresh_dir("sbs");
  for (int i = 0; i < 3; ++i) {
    cv::Mat sbs(48, 128, CV_8UC1, cv::Scalar(0));
    sbs.colRange(0, 64).setTo(cv::Scalar(40 + i));
    sbs.colRange(64, 128).setTo(cv::Scalar(200 - i));
    ASSERT_TRUE(cv::imwrite((dir / (std::to_string(i) + ".png")).string(), sbs));
  }
  const SourceRegistry r = hw::all_sources();
  const std::string uri = "sbs:" + dir.string() + "?fps=20";
  EXPECT_THAT(config_error([&] { r.open_live(uri); }), HasSubstr("a live camera needs --calib"));
  SourceRegistry::Context ctx;
  ctx.calib = "sim";
  SourceRegistry::LiveSensors live = r.open_live(uri, ctx);
  EXPECT_DOUBLE_EQ(live.sync.stereo.rate_hz, 20.0);
  EXPECT_DOUBLE_EQ(live.sync.color.rate_hz, 0.0);  // streams the device has not are off
  EXPECT_DOUBLE_EQ(live.sync.depth.rate_hz, 0.0);
  EXPECT_DOUBLE_EQ(live.sync.imu.rate_hz, 0.0);
  EXPECT_DOUBLE_EQ(live.calibration.color.fx, calibration_preset("sim").color.fx);
  EXPECT_EQ(live.hints.environment, ScenarioHints::Environment::Unknown);
  SensorSet set = live.open(0);
  ASSERT_TRUE(set.stereo);
  EXPECT_FALSE(set.color || set.depth || set.imu);
  EXPECT_EQ(set.stereo->frame_size(), cv::Size(64, 48));
  StreamFrame f;
  ASSERT_EQ(set.stereo->grab(f, 200ms), SourceStatus::Ok) << set.stereo->last_error();
  EXPECT_EQ(f.image.at<std::uint8_t>(10, 10), 40);
  EXPECT_EQ(f.right.at<std::uint8_t>(10, 10), 200);
  // Reopening opens the device again: the replay starts over.
  SensorSet again = live.reopen();
  ASSERT_TRUE(again.stereo);
  ASSERT_EQ(again.stereo->grab(f, 200ms), SourceStatus::Ok);
  EXPECT_EQ(f.image.at<std::uint8_t>(10, 10), 40);
  fs::remove_all(dir);
}

TEST(HwSources, CameraAndImuRefusalsNameTheUriAndTheReason) {
  const SourceRegistry r = hw::all_sources();
  SourceRegistry::Context ctx;
  ctx.calib = "sim";
  EXPECT_THAT(config_error([&] { r.open_live("uvc-stereo:/dev/video0?width=641", ctx); }),
              HasSubstr("width"));
  EXPECT_THAT(config_error([&] { r.open_live("sbs:/tmp?fps=1&fps=2", ctx); }),
              HasSubstr("option 'fps' given twice"));
  EXPECT_THAT(config_error([&] { r.open_imu("lpms:"); }),
              HasSubstr("nothing after 'lpms:' (lpms:PATH)"));
  EXPECT_THAT(config_error([&] { r.open_imu("text:/dev/x?baud=9600"); }),
              HasSubstr("unknown option 'baud'"));
  EXPECT_THAT(config_error([&] { r.open_imu("sbs:/tmp"); }),
              HasSubstr("'sbs:' is a live source, not an IMU"));
  EXPECT_THROW(r.open_imu("text:/nonexistent/trav/imu"), InputError);
  EXPECT_THROW(r.open_live("sbs:/nonexistent/trav/replay", ctx), InputError);
}

TEST(HwSources, TextImuOpensWithItsNominalRate) {
  const fs::path dir = fresh_dir("imu");
  const fs::path file = dir / "imu.txt";
  std::ofstream(file) << "";
  const SourceRegistry::Imu imu = hw::all_sources().open_imu("text:" + file.string());
  ASSERT_TRUE(imu.source);
  EXPECT_DOUBLE_EQ(imu.rate_hz, 100.0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace trav
