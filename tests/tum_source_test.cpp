// TumSource on a TUM folder built from the real TUM frames in the data folder, with synthetic
// stamps and accelerometer log (the real frames come without them, see the data README).

#include "traversable/tum_source.hpp"

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "traversable/errors.hpp"

namespace trav {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

const std::string kData = TRAV_DATA_DIR;

// Real TUM frames: two fr2 desk frames and the Open3D TUM office frame.
struct RealFrame {
  std::string color, depth;
};
const RealFrame kFrames[] = {
    {kData + "/rgbd_slambook_tum_desk/1.png", kData + "/rgbd_slambook_tum_desk/1_depth.png"},
    {kData + "/rgbd_slambook_tum_desk/2.png", kData + "/rgbd_slambook_tum_desk/2_depth.png"},
    {kData + "/rgbd_open3d_samples/tum/TUM_color.png",
     kData + "/rgbd_open3d_samples/tum/TUM_depth.png"},
};

// Colour stamps 1/30 s apart; depth offsets +5 ms, +12 ms, +30 ms (the last one beyond TUM's 20 ms,
// and 21.3 ms after the second depth frame).
const char* const kColorStamps[] = {"1311868164.363181", "1311868164.396514", "1311868164.429847"};
const char* const kDepthStamps[] = {"1311868164.368181", "1311868164.408514", "1311868164.459847"};
const Timestamp kColorNs[] = {1311868164363181000, 1311868164396514000, 1311868164429847000};

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

class TumFolder : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("trav_tum_test_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "rgb");
    fs::create_directories(dir_ / "depth");
    std::string rgb = "# color images\n# file: 'synthetic'\n# timestamp filename\n";
    std::string depth = "# depth maps\n# file: 'synthetic'\n# timestamp filename\n";
    for (int i = 0; i < 3; ++i) {
      fs::copy_file(kFrames[i].color, dir_ / "rgb" / (std::string(kColorStamps[i]) + ".png"));
      fs::copy_file(kFrames[i].depth, dir_ / "depth" / (std::string(kDepthStamps[i]) + ".png"));
      rgb += std::string(kColorStamps[i]) + " rgb/" + kColorStamps[i] + ".png\n";
      depth += std::string(kDepthStamps[i]) + " depth/" + kDepthStamps[i] + ".png\n";
    }
    write_text(dir_ / "rgb.txt", rgb);
    write_text(dir_ / "depth.txt", depth);
    // Accelerometer every 10 ms from 1311868164.200 to .450 s: (k * 0.01, 9.81, -k) for k = 0..25.
    std::string acc = "# accelerometer data\n# file: 'synthetic'\n# timestamp ax ay az\n";
    for (int k = 0; k <= 25; ++k) {
      char line[128];
      std::snprintf(line, sizeof line, "1311868164.%03d000 %.4f 9.8100 %d\n", 200 + 10 * k,
                    k * 0.01, -k);
      acc += line;
    }
    write_text(dir_ / "accelerometer.txt", acc);
    write_text(dir_ / "calib.yaml",
               "%YAML:1.0\n"
               "color: { width: 640, height: 480, fx: 520.9, fy: 521.0, cx: 325.1, cy: 249.7 }\n"
               "depth: { scale: 0.0002, registered_to_color: 1 }\n"
               "rig: { camera_height: 1.2 }\n");
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string error_of(const std::string& override_calib = "", TumOptions o = {}) {
    try {
      TumSource src(dir_.string(), override_calib, o);
    } catch (const std::exception& e) {
      return e.what();
    }
    ADD_FAILURE() << "opened without error";
    return {};
  }

  fs::path dir_;
};

TEST_F(TumFolder, ReadsFramesInOrderWithExactStampsDepthAndImu) {
  TumSource src(dir_.string());
  ASSERT_EQ(src.size(), std::optional<std::size_t>(3));
  EXPECT_EQ(src.describe(), "tum:" + dir_.string());
  EXPECT_DOUBLE_EQ(src.calibration().color.fx, 520.9);
  EXPECT_DOUBLE_EQ(src.calibration().camera_height, 1.2);
  EXPECT_FALSE(src.has_ground_truth());
  EXPECT_EQ(src.associated_depth_count(), 2u);

  FrameSet f;
  // Frame 0: depth at +5 ms, IMU (t0 - 0.1 s, t0] = stamps .270 ... .360 (10 samples).
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok) << f.error;
  EXPECT_EQ(f.index, 0u);
  EXPECT_EQ(f.stamp_str, kColorStamps[0]);
  EXPECT_EQ(f.stamp, kColorNs[0]);
  EXPECT_EQ(f.depth_stamp, 1311868164368181000);
  const cv::Mat color = cv::imread(kFrames[0].color, cv::IMREAD_COLOR);
  ASSERT_EQ(f.color.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(f.color, color, cv::NORM_INF), 0.0);
  const cv::Mat raw = cv::imread(kFrames[0].depth, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_16UC1);
  ASSERT_EQ(f.depth.type(), CV_32FC1);
  // Metres = value / 5000; 0 stays 0.
  cv::Mat expected;
  raw.convertTo(expected, CV_32F, 1.0 / 5000.0);
  EXPECT_LT(cv::norm(f.depth, expected, cv::NORM_INF), 1e-6);
  EXPECT_EQ(cv::countNonZero(f.depth), cv::countNonZero(raw));
  // A pixel by hand: value 5000 * d.
  const cv::Point p(320, 400);
  EXPECT_FLOAT_EQ(f.depth.at<float>(p), raw.at<std::uint16_t>(p) * 0.0002f);
  ASSERT_EQ(f.imu.size(), 10u);
  EXPECT_EQ(f.imu.front().stamp, 1311868164270000000);
  EXPECT_EQ(f.imu.back().stamp, 1311868164360000000);
  EXPECT_FLOAT_EQ(f.imu.front().accel.x(), 0.07f);
  EXPECT_FLOAT_EQ(f.imu.front().accel.y(), 9.81f);
  EXPECT_FLOAT_EQ(f.imu.front().accel.z(), -7.f);
  EXPECT_FALSE(f.imu.front().has_gyro);
  EXPECT_TRUE(f.gt_mask.empty());

  // Frame 1: depth at +12 ms (inside 20 ms); IMU (t0, t1] = .370 ... .390 (3 samples).
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok) << f.error;
  EXPECT_EQ(f.stamp_str, kColorStamps[1]);
  EXPECT_EQ(f.depth_stamp, 1311868164408514000);
  EXPECT_FALSE(f.depth.empty());
  ASSERT_EQ(f.imu.size(), 3u);
  EXPECT_EQ(f.imu.front().stamp, 1311868164370000000);

  // Frame 2: depth 30 ms away: no depth (the pipeline says InsufficientDepth), the frame still
  // comes.
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok) << f.error;
  EXPECT_EQ(f.stamp, kColorNs[2]);
  EXPECT_TRUE(f.depth.empty());
  EXPECT_EQ(f.depth_stamp, 0);
  EXPECT_EQ(f.imu.size(), 3u);  // .400, .410, .420 in (.396514, .429847]
  EXPECT_EQ(src.grab(f), FrameSetSource::Grab::End);
}

TEST_F(TumFolder, AssociationTolerance) {
  TumOptions tight;
  tight.max_association_dt_s = 0.01;
  TumSource a(dir_.string(), "", tight);
  EXPECT_EQ(a.associated_depth_count(), 1u);
  TumOptions loose;
  loose.max_association_dt_s = 0.031;
  TumSource b(dir_.string(), "", loose);
  EXPECT_EQ(b.associated_depth_count(), 3u);
  FrameSet f;
  ASSERT_EQ(a.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_FALSE(f.depth.empty());
  ASSERT_EQ(a.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_TRUE(f.depth.empty());  // 12 ms > 10 ms
}

TEST_F(TumFolder, NearestDepthWinsWhenTwoAreInTolerance) {
  // A second depth frame 2 ms after colour frame 1 is nearer than the one at +12 ms.
  fs::copy_file(kFrames[2].depth, dir_ / "depth" / "1311868164.398514.png");
  write_text(dir_ / "depth.txt",
             "1311868164.368181 depth/1311868164.368181.png\n"
             "1311868164.398514 depth/1311868164.398514.png\n"
             "1311868164.408514 depth/1311868164.408514.png\n");
  TumSource src(dir_.string());
  FrameSet f;
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok);
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(f.depth_stamp, 1311868164398514000);
}

TEST_F(TumFolder, SeekForwardAndBack) {
  TumSource src(dir_.string());
  FrameSet f;
  ASSERT_TRUE(src.seek(2));
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(f.index, 2u);
  // The IMU window of a sought frame is still its own period.
  EXPECT_EQ(f.imu.size(), 3u);
  ASSERT_TRUE(src.seek(0));
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok) << f.error;
  EXPECT_EQ(f.stamp_str, kColorStamps[0]);
  EXPECT_FALSE(src.seek(3));
  // By stamp: the first frame at or after it.
  ASSERT_TRUE(src.seek_stamp(kColorNs[1] - 1));
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(f.index, 1u);
  ASSERT_TRUE(src.seek_stamp(kColorNs[2]));
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(f.index, 2u);
  EXPECT_FALSE(src.seek_stamp(kColorNs[2] + 1));
  EXPECT_EQ(src.grab(f), FrameSetSource::Grab::End);
}

TEST_F(TumFolder, CalibrationOverrideAndMissingCalibration) {
  TumSource preset(dir_.string(), "tum-fr1");
  EXPECT_NEAR(preset.calibration().color.fx, 517.3, 0.01);
  write_text(dir_ / "other.yaml",
             "color: { width: 640, height: 480, fx: 600, fy: 600, cx: 320, cy: 240 }\n"
             "depth: { scale: 0.0002, registered_to_color: 1 }\n");
  TumSource file(dir_.string(), (dir_ / "other.yaml").string());
  EXPECT_DOUBLE_EQ(file.calibration().color.fx, 600.0);

  fs::remove(dir_ / "calib.yaml");
  const std::string msg = error_of();
  EXPECT_EQ(msg, "TUM folder " + dir_.string() +
                     " has no calib.yaml; pass --calib tum-fr1|tum-fr2|tum-fr3 or a calib.yaml");
  EXPECT_THROW(TumSource(dir_.string()), ConfigError);
  EXPECT_EQ(error_of("tum-fr9"),
            "calibration 'tum-fr9': neither a preset (tum-fr1, tum-fr2, tum-fr3, sim) nor an "
            "existing file");
}

TEST_F(TumFolder, BadCalibrationIsAConfigErrorNamingTheFile) {
  write_text(dir_ / "calib.yaml",
             "color: { width: 640, height: 480, fx: 520.9, fy: 521.0, cx: 325.1, cy: 249.7 }\n"
             "depth: { scale: 0.0002, registered_to_color: 1 }\n"
             "rig: { camera_height: tall }\n");
  EXPECT_THROW(TumSource(dir_.string()), ConfigError);
  EXPECT_THAT(error_of(),
              HasSubstr((dir_ / "calib.yaml").string() +
                        ": rig.camera_height: expected a number, got a string (\"tall\")"));
}

TEST_F(TumFolder, MissingFolderAndLists) {
  EXPECT_THROW(TumSource("/nonexistent/tum/seq"), InputError);
  try {
    TumSource("/nonexistent/tum/seq");
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "TUM folder /nonexistent/tum/seq does not exist");
  }
  fs::remove(dir_ / "depth.txt");
  EXPECT_EQ(error_of(),
            (dir_ / "depth.txt").string() + ": cannot open (No such file or directory)");
  fs::remove(dir_ / "rgb.txt");
  EXPECT_EQ(error_of(), (dir_ / "rgb.txt").string() + ": cannot open (No such file or directory)");
  fs::create_directory(dir_ / "rgb.txt");
  EXPECT_EQ(error_of(), (dir_ / "rgb.txt").string() + ": cannot open (not a regular file)");
}

TEST_F(TumFolder, MalformedLinesNameFileAndLine) {
  const std::string rgb = read_text(dir_ / "rgb.txt");
  write_text(dir_ / "rgb.txt", rgb + "1311868164.463181 rgb/x.png extra\n");
  EXPECT_EQ(error_of(),
            (dir_ / "rgb.txt").string() + ":7: expected 'timestamp filename', got 3 fields");
  write_text(dir_ / "rgb.txt", rgb + "1311868164,463181 rgb/x.png\n");
  EXPECT_THAT(error_of(),
              HasSubstr("rgb.txt:7: timestamp '1311868164,463181' is not decimal seconds"));
  // Issue 14: 10 digits above 9e9 s overflowed seconds * 1e9 (UB; in release the next valid stamp
  // was then reported as going backwards).
  write_text(dir_ / "rgb.txt", rgb + "9999999999.5 rgb/x.png\n");
  EXPECT_THAT(
      error_of(),
      HasSubstr("rgb.txt:7: timestamp '9999999999.5' is not decimal seconds in [0, 9000000000]"));
  write_text(dir_ / "rgb.txt", rgb);
  const std::string acc = read_text(dir_ / "accelerometer.txt");
  write_text(dir_ / "accelerometer.txt", acc + "9223372036.9 0 9.8 0\n");
  EXPECT_THAT(
      error_of(),
      HasSubstr("accelerometer.txt:30: timestamp '9223372036.9' is not decimal seconds in"));
  write_text(dir_ / "accelerometer.txt", acc);
  write_text(dir_ / "rgb.txt", rgb);
  write_text(dir_ / "accelerometer.txt",
             "1311868164.300000 0.1 9.8 0.2\n1311868164.310000 0.1 x 0.2\n");
  EXPECT_EQ(error_of(),
            (dir_ / "accelerometer.txt").string() + ":2: ay 'x' is not a finite number");
  write_text(dir_ / "accelerometer.txt", "1311868164.300000 0.1 9.8\n");
  EXPECT_EQ(error_of(), (dir_ / "accelerometer.txt").string() +
                            ":1: expected 'timestamp ax ay az', got 3 fields");
}

TEST_F(TumFolder, TimestampsGoingBackwardsAreFatal) {
  write_text(dir_ / "depth.txt",
             "1311868164.368181 depth/1311868164.368181.png\n"
             "1311868164.408514 depth/1311868164.408514.png\n"
             "1311868164.359847 depth/1311868164.459847.png\n");
  EXPECT_THROW(TumSource(dir_.string()), InputError);
  EXPECT_EQ(
      error_of(),
      (dir_ / "depth.txt").string() +
          ":3: timestamp 1311868164.359847 goes backwards (previous 1311868164.408514 at line 2)");
  write_text(dir_ / "accelerometer.txt",
             "1311868164.300000 0.1 9.8 0.2\n1311868164.290000 0.1 9.8 0.2\n");
  write_text(dir_ / "depth.txt", "1311868164.368181 depth/1311868164.368181.png\n");
  EXPECT_EQ(
      error_of(),
      (dir_ / "accelerometer.txt").string() +
          ":2: timestamp 1311868164.290000 goes backwards (previous 1311868164.300000 at line 1)");
}

TEST_F(TumFolder, CommentsBlankLinesAndCrlfAreAccepted) {
  write_text(dir_ / "rgb.txt", "# color images\r\n\r\n" + std::string(kColorStamps[0]) + " rgb/" +
                                   kColorStamps[0] + ".png\r\n   # indented comment\n" +
                                   kColorStamps[1] + "\trgb/" + kColorStamps[1] +
                                   ".png");  // no final newline: still a line in a TUM list
  TumSource src(dir_.string());
  EXPECT_EQ(src.size(), std::optional<std::size_t>(2));
  FrameSet f;
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok) << f.error;
  EXPECT_EQ(f.stamp_str, kColorStamps[0]);
}

TEST_F(TumFolder, BadFramesAreFrameErrorsAndTheRunGoesOn) {
  // Frame 0: colour file missing. Frame 1: depth is 320x240. Frame 2: colour file corrupt.
  fs::remove(dir_ / "rgb" / (std::string(kColorStamps[0]) + ".png"));
  cv::Mat small;
  cv::resize(cv::imread(kFrames[1].depth, cv::IMREAD_UNCHANGED), small, cv::Size(320, 240), 0, 0,
             cv::INTER_NEAREST);
  cv::imwrite((dir_ / "depth" / (std::string(kDepthStamps[1]) + ".png")).string(), small);
  write_text(dir_ / "rgb" / (std::string(kColorStamps[2]) + ".png"), "\x89PNG\r\n\x1a\n truncated");

  TumSource src(dir_.string());
  FrameSet f;
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_EQ(f.stamp_str, kColorStamps[0]);
  EXPECT_EQ(f.stamp, kColorNs[0]);
  EXPECT_EQ(f.error, (dir_ / "rgb" / kColorStamps[0]).string() +
                         ".png: cannot read colour image (file missing)");
  EXPECT_TRUE(f.color.empty());

  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_EQ(f.stamp_str, kColorStamps[1]);
  EXPECT_EQ(f.error, (dir_ / "depth" / kDepthStamps[1]).string() +
                         ".png: depth image is 320x240, calibration says 640x480");
  EXPECT_TRUE(f.depth.empty());

  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_EQ(f.error, (dir_ / "rgb" / kColorStamps[2]).string() +
                         ".png: cannot read colour image (corrupt or not an image)");
  EXPECT_EQ(src.grab(f), FrameSetSource::Grab::End);
}

TEST_F(TumFolder, EightBitDepthAndWrongColourSizeAreFrameErrors) {
  cv::Mat depth8;
  cv::imread(kFrames[0].depth, cv::IMREAD_UNCHANGED).convertTo(depth8, CV_8U, 1.0 / 256);
  cv::imwrite((dir_ / "depth" / (std::string(kDepthStamps[0]) + ".png")).string(), depth8);
  cv::Mat small;
  cv::resize(cv::imread(kFrames[1].color), small, cv::Size(320, 240));
  cv::imwrite((dir_ / "rgb" / (std::string(kColorStamps[1]) + ".png")).string(), small);
  TumSource src(dir_.string());
  FrameSet f;
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(
      f.error,
      HasSubstr(".png: depth image must be 16-bit single-channel, got 8-bit with 1 channel(s)"));
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(f.error, HasSubstr(".png: colour image is 320x240, calibration says 640x480"));
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok) << f.error;
}

// A PNG signature and IHDR claiming `w` x `h` 8-bit RGB, followed by garbage: never decoded.
std::string png_header_only(std::uint32_t w, std::uint32_t h) {
  std::string s("\x89PNG\r\n\x1a\n\0\0\0\x0dIHDR", 16);
  for (std::uint32_t v : {w, h}) {
    for (int sh = 24; sh >= 0; sh -= 8) s += static_cast<char>((v >> sh) & 0xff);
  }
  s += std::string("\x08\x02\0\0\0", 5);
  return s + std::string(64, 'x');
}

// Issue 14: every wrong image type in a TUM folder is that frame's error, read from the PNG header
// before decoding (a 16-bit depth PNG listed as colour used to be converted to BGR and processed).
TEST_F(TumFolder, WrongImageTypesAreFrameErrorsFromThePngHeader) {
  // Frame 0: the colour file is a depth PNG. Frame 1: the depth file is a colour PNG.
  // Frame 2: the colour file is an 8-bit grey PNG.
  fs::copy_file(kFrames[0].depth, dir_ / "rgb" / (std::string(kColorStamps[0]) + ".png"),
                fs::copy_options::overwrite_existing);
  fs::copy_file(kFrames[1].color, dir_ / "depth" / (std::string(kDepthStamps[1]) + ".png"),
                fs::copy_options::overwrite_existing);
  cv::Mat grey;
  cv::cvtColor(cv::imread(kFrames[2].color), grey, cv::COLOR_BGR2GRAY);
  cv::imwrite((dir_ / "rgb" / (std::string(kColorStamps[2]) + ".png")).string(), grey);
  TumSource src(dir_.string());
  FrameSet f;
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(
      f.error,
      HasSubstr(
          ".png: colour image must be 8-bit colour (3 channels), got 16-bit with 1 channel(s)"));
  EXPECT_TRUE(f.color.empty());
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(
      f.error,
      HasSubstr(".png: depth image must be 16-bit single-channel, got 8-bit with 3 channel(s)"));
  EXPECT_TRUE(f.depth.empty());
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(
      f.error,
      HasSubstr(
          ".png: colour image must be 8-bit colour (3 channels), got 8-bit with 1 channel(s)"));
  EXPECT_EQ(src.grab(f), FrameSetSource::Grab::End);
}

TEST_F(TumFolder, HugePngHeadersAreRefusedBeforeDecoding) {
  write_text(dir_ / "rgb" / (std::string(kColorStamps[0]) + ".png"),
             png_header_only(100000, 100000));
  write_text(dir_ / "rgb" / (std::string(kColorStamps[1]) + ".png"), png_header_only(20000, 20000));
  write_text(dir_ / "rgb" / (std::string(kColorStamps[2]) + ".png"), png_header_only(0, 480));
  TumSource src(dir_.string());
  FrameSet f;
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(f.error, HasSubstr(".png: colour image is 100000x100000 by its PNG header, larger "
                                 "than 4096 px a side (not decoded)"));
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(f.error, HasSubstr(".png: colour image is 20000x20000 by its PNG header"));
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(f.error, HasSubstr(".png: cannot read colour image (corrupt or not an image)"));
  EXPECT_EQ(src.grab(f), FrameSetSource::Grab::End);
}

TEST_F(TumFolder, GroundTruthMasksAndTrajectory) {
  fs::create_directories(dir_ / "gt");
  cv::Mat mask(480, 640, CV_8UC1, cv::Scalar(0));
  mask.rowRange(300, 480).setTo(255);
  cv::imwrite((dir_ / "gt" / (std::string(kColorStamps[1]) + ".png")).string(), mask);
  write_text(dir_ / "groundtruth.txt",
             "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n"
             "1311868164.3500 -0.1 1.2 0.9 0 0 0.7071068 0.7071068\n"
             "1311868164.3600 -0.1 1.2 0.91 0 0 0 1\n");
  TumSource src(dir_.string());
  EXPECT_TRUE(src.has_ground_truth());
  ASSERT_EQ(src.groundtruth().size(), 2u);
  EXPECT_EQ(src.groundtruth()[0].stamp, 1311868164350000000);
  EXPECT_DOUBLE_EQ(src.groundtruth()[1].t.z(), 0.91);
  EXPECT_NEAR(src.groundtruth()[0].q.z(), std::sqrt(0.5), 1e-6);
  FrameSet f;
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_TRUE(f.gt_mask.empty());
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok);
  ASSERT_EQ(f.gt_mask.type(), CV_8UC1);
  EXPECT_EQ(cv::countNonZero(f.gt_mask), 180 * 640);
}

TEST_F(TumFolder, BadOptionsAreAConfigError) {
  TumOptions o;
  o.max_association_dt_s = -1;
  o.imu_window_s = 0;
  EXPECT_THAT(error_of("", o),
              HasSubstr("TumSource: TumOptions::max_association_dt_s = -1: must be in [0, 10] s; "
                        "TumOptions::imu_window_s = 0: must be in (0, 10] s"));
}

TEST_F(TumFolder, NoAccelerometerMeansNoImu) {
  fs::remove(dir_ / "accelerometer.txt");
  TumSource src(dir_.string());
  FrameSet f;
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_TRUE(f.imu.empty());
}

}  // namespace
}  // namespace trav
