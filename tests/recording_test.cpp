// Recordings: write -> read round trip, crash tolerance, depth quantisation, bad input.

#include "traversable/recording.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "io/sequence.hpp"
#include "traversable/errors.hpp"
#include "traversable/tum_source.hpp"

namespace trav {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

const std::string kData = TRAV_DATA_DIR;

// Per test and per process (two builds' suites may run at once on one machine).
fs::path fresh_dir(const std::string& tag) {
  const fs::path p =
      fs::temp_directory_path() / ("trav_rec_test_" + tag + "_" +
                                   ::testing::UnitTest::GetInstance()->current_test_info()->name() +
                                   "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
}

// Synthetic frames at 30 Hz built on the real TUM desk frame: colour shifted per frame, depth in
// metres from the real depth with NaN, +inf, negative and out-of-range pixels added, an IR pair, a
// gt mask, and 200 Hz IMU with gyro whose windows overlap by one sample (the writer must not repeat
// it).
class Frames {
 public:
  explicit Frames(int n, bool with_stereo = true) {
    const cv::Mat color = cv::imread(kData + "/rgbd_slambook_tum_desk/1.png", cv::IMREAD_COLOR);
    const cv::Mat raw =
        cv::imread(kData + "/rgbd_slambook_tum_desk/1_depth.png", cv::IMREAD_UNCHANGED);
    EXPECT_FALSE(color.empty());
    EXPECT_FALSE(raw.empty());
    std::mt19937 rng(7);
    std::normal_distribution<float> noise(0.f, 0.3f);
    const Timestamp t0 = 1311868164363181000;
    // 200 Hz IMU grid from t0 - 90 ms.
    for (Timestamp t = t0 - 90000000; t <= t0 + n * 33333333; t += 5000000) {
      ImuSample s;
      s.stamp = t;
      s.accel = Eigen::Vector3f(noise(rng), -9.81f + noise(rng), noise(rng));
      s.gyro = Eigen::Vector3f(noise(rng), noise(rng), 1.f / 3.f);
      s.has_gyro = true;
      grid_.push_back(s);
    }
    for (int i = 0; i < n; ++i) {
      FrameSet f;
      f.index = static_cast<std::size_t>(i);
      f.stamp = t0 + i * 33333333;
      char buf[64];
      std::snprintf(buf, sizeof buf, "%lld.%06lld", static_cast<long long>(f.stamp / 1000000000),
                    static_cast<long long>((f.stamp % 1000000000) / 1000));
      f.stamp_str = buf;  // microsecond string of an exact microsecond stamp, as TUM has
      f.stamp = (f.stamp / 1000) * 1000;
      const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 3 * i, 0, 1, 0);
      cv::warpAffine(color, f.color, shift, color.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
      raw.convertTo(f.depth, CV_32F, 1.0 / 5000.0);
      f.depth.at<float>(10, 10) = std::numeric_limits<float>::quiet_NaN();
      f.depth.at<float>(10, 11) = std::numeric_limits<float>::infinity();
      f.depth.at<float>(10, 12) = -1.f;
      f.depth.at<float>(10, 13) = 70.f;  // beyond 65.535 m at 1 mm per unit: clamped
      f.depth.at<float>(10, 14) = 0.0123456f;
      f.depth_stamp = f.stamp + 4000000;
      if (with_stereo) {
        cv::cvtColor(f.color, f.ir_left, cv::COLOR_BGR2GRAY);
        cv::Mat r;
        const cv::Mat disparity_shift = (cv::Mat_<double>(2, 3) << 1, 0, -12, 0, 1, 0);
        cv::warpAffine(f.ir_left, r, disparity_shift, f.ir_left.size());
        f.ir_right = r;
        f.stereo_stamp = f.stamp + 1000000;
      }
      f.gt_mask = cv::Mat(480, 640, CV_8UC1, cv::Scalar(0));
      f.gt_mask.rowRange(300 + i, 480).setTo(255);
      // Windows overlap the previous frame's by 10 ms: the writer must not repeat those samples.
      const Timestamp from = i == 0 ? t0 - 100000000 : frames_.back().stamp - 10000000;
      for (const ImuSample& m : grid_) {
        if (m.stamp > from && m.stamp <= f.stamp) f.imu.push_back(m);
      }
      frames_.push_back(f);
    }
  }
  const std::vector<FrameSet>& all() const { return frames_; }
  // IMU samples a reader must deliver for frame i: (stamp_{i-1}, stamp_i], or 0.1 s for frame 0.
  std::vector<ImuSample> expected_imu(std::size_t i) const {
    const Timestamp from = i == 0 ? frames_[0].stamp - 100000000 : frames_[i - 1].stamp;
    std::vector<ImuSample> out;
    for (const ImuSample& m : grid_) {
      if (m.stamp > from && m.stamp <= frames_[i].stamp) out.push_back(m);
    }
    return out;
  }

 private:
  std::vector<ImuSample> grid_;
  std::vector<FrameSet> frames_;
};

void expect_same_frame(const FrameSet& got, const FrameSet& want, const std::vector<ImuSample>& imu,
                       double scale) {
  EXPECT_EQ(got.stamp, want.stamp);
  EXPECT_EQ(got.stamp_str, want.stamp_str);
  ASSERT_EQ(got.color.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(got.color, want.color, cv::NORM_INF), 0.0);
  ASSERT_EQ(got.depth.type(), CV_32FC1);
  EXPECT_EQ(got.depth_stamp, want.depth_stamp);
  // Valid depth within half a quantisation step; NaN, inf and negative come back as 0 (none).
  cv::Mat valid = (want.depth > 0) & (want.depth < 65.0);
  cv::Mat diff;
  cv::absdiff(got.depth, want.depth, diff);
  double worst = 0;
  cv::minMaxLoc(diff, nullptr, &worst, nullptr, nullptr, valid);
  EXPECT_LE(worst, scale / 2 + 1e-6);
  EXPECT_EQ(got.depth.at<float>(10, 10), 0.f);
  EXPECT_EQ(got.depth.at<float>(10, 11), 0.f);
  EXPECT_EQ(got.depth.at<float>(10, 12), 0.f);
  EXPECT_FLOAT_EQ(got.depth.at<float>(10, 13), 65.535f);
  EXPECT_FLOAT_EQ(got.depth.at<float>(10, 14), 0.012f);
  EXPECT_EQ(cv::countNonZero(got.depth == 0),
            cv::countNonZero(~valid) - 1);  // -1: the clamped pixel
  if (!want.ir_left.empty()) {
    EXPECT_EQ(got.stereo_stamp, want.stereo_stamp);
    ASSERT_EQ(got.ir_left.type(), CV_8UC1);
    EXPECT_EQ(cv::norm(got.ir_left, want.ir_left, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(got.ir_right, want.ir_right, cv::NORM_INF), 0.0);
  }
  ASSERT_EQ(got.gt_mask.type(), CV_8UC1);
  EXPECT_EQ(cv::norm(got.gt_mask, want.gt_mask, cv::NORM_INF), 0.0);
  ASSERT_EQ(got.imu.size(), imu.size());
  for (std::size_t k = 0; k < imu.size(); ++k) {
    EXPECT_EQ(got.imu[k].stamp, imu[k].stamp);
    EXPECT_EQ(got.imu[k].accel, imu[k].accel);  // bit-identical floats
    EXPECT_EQ(got.imu[k].gyro, imu[k].gyro);
    EXPECT_TRUE(got.imu[k].has_gyro);
  }
}

TEST(Recording, RoundTripGivesIdenticalFrames) {
  const fs::path dir = fresh_dir("rt");
  const Frames frames(5);
  const Calibration calib = calibration_preset("sim");
  {
    RecordingWriter w(dir.string(), calib);
    for (const FrameSet& f : frames.all()) w.write(f);
    w.close();
    EXPECT_EQ(w.frames_written(), 5u);
    EXPECT_EQ(w.clamped_depth_pixels(), 5u);
  }
  EXPECT_TRUE(fs::exists(dir / "calib.yaml"));
  EXPECT_TRUE(load_calibration((dir / "calib.yaml").string()) == calib);
  // TUM-compatible list lines, the stamp string kept.
  EXPECT_THAT(read_text(dir / "rgb.txt"),
              HasSubstr("\n1311868164.363181 rgb/1311868164.363181.png\n"));
  EXPECT_THAT(read_text(dir / "depth.txt"),
              HasSubstr("\n1311868164.367181000 depth/1311868164.367181000.png\n"));
  const cv::Mat d16 =
      cv::imread((dir / "depth" / "1311868164.367181000.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(d16.type(), CV_16UC1);
  EXPECT_EQ(d16.at<std::uint16_t>(10, 13), 65535);

  RecordingSource src(dir.string());
  EXPECT_EQ(src.describe(), "rec:" + dir.string());
  ASSERT_EQ(src.size(), std::optional<std::size_t>(5));
  EXPECT_TRUE(src.has_ground_truth());
  EXPECT_TRUE(src.calibration() == calib);
  FrameSet got;
  for (std::size_t i = 0; i < 5; ++i) {
    ASSERT_EQ(src.grab(got), FrameSetSource::Grab::Ok) << got.error;
    EXPECT_EQ(got.index, i);
    expect_same_frame(got, frames.all()[i], frames.expected_imu(i), calib.depth.scale);
  }
  EXPECT_EQ(src.grab(got), FrameSetSource::Grab::End);
  // Seek back: the same frame again.
  ASSERT_TRUE(src.seek(3));
  ASSERT_EQ(src.grab(got), FrameSetSource::Grab::Ok) << got.error;
  expect_same_frame(got, frames.all()[3], frames.expected_imu(3), calib.depth.scale);
  ASSERT_TRUE(src.seek_stamp(frames.all()[1].stamp));
  ASSERT_EQ(src.grab(got), FrameSetSource::Grab::Ok) << got.error;
  EXPECT_EQ(got.index, 1u);
  fs::remove_all(dir);
}

TEST(Recording, InterruptedRecordingIsReadableUpToTheLastCompleteFrame) {
  const fs::path dir = fresh_dir("crash");
  const Frames frames(5);
  const Calibration calib = calibration_preset("sim");
  RecordingWriter::Options o;
  o.sync_every_frames = 2;  // exercise the durability points too
  {
    RecordingWriter w(dir.string(), calib, o);
    for (const FrameSet& f : frames.all()) w.write(f);
  }
  // The crash: the last rgb.txt and imu.txt lines cut mid-line, the last colour image never
  // written.
  for (const char* list : {"rgb.txt", "imu.txt"}) {
    const std::string text = read_text(dir / list);
    ASSERT_GT(text.size(), 20u);
    fs::resize_file(dir / list, text.size() - 12);
  }
  fs::remove(dir / "rgb" / (frames.all()[4].stamp_str + ".png"));

  RecordingSource src(dir.string());
  ASSERT_EQ(src.size(), std::optional<std::size_t>(4));
  FrameSet got;
  for (std::size_t i = 0; i < 4; ++i) {
    ASSERT_EQ(src.grab(got), FrameSetSource::Grab::Ok) << got.error;
    expect_same_frame(got, frames.all()[i], frames.expected_imu(i), calib.depth.scale);
  }
  EXPECT_EQ(src.grab(got), FrameSetSource::Grab::End);
  fs::remove_all(dir);
}

TEST(Recording, NoFsyncOptionWritesTheSameRecording) {
  const fs::path dir = fresh_dir("nosync");
  const Frames frames(3);
  RecordingWriter::Options o;
  o.sync_every_frames = 0;
  o.png_compression = 0;
  {
    RecordingWriter w(dir.string(), calibration_preset("sim"), o);
    for (const FrameSet& f : frames.all()) w.write(f);
  }
  RecordingSource src(dir.string());
  FrameSet got;
  for (std::size_t i = 0; i < 3; ++i) {
    ASSERT_EQ(src.grab(got), FrameSetSource::Grab::Ok) << got.error;
    expect_same_frame(got, frames.all()[i], frames.expected_imu(i), 0.001);
  }
  fs::remove_all(dir);
}

TEST(Recording, FrameWithoutDepthDoesNotBorrowItsNeighbours) {
  const fs::path dir = fresh_dir("nodepth");
  Frames frames(3, /*with_stereo=*/false);
  std::vector<FrameSet> all = frames.all();
  all[1].depth.release();
  {
    RecordingWriter w(dir.string(), calibration_preset("sim"));
    for (const FrameSet& f : all) w.write(f);
  }
  RecordingSource src(dir.string());
  FrameSet got;
  ASSERT_EQ(src.grab(got), FrameSetSource::Grab::Ok);
  EXPECT_FALSE(got.depth.empty());
  EXPECT_TRUE(got.ir_left.empty());
  ASSERT_EQ(src.grab(got), FrameSetSource::Grab::Ok);
  EXPECT_TRUE(got.depth.empty());  // neighbours' depth is 29 and 37 ms away
  ASSERT_EQ(src.grab(got), FrameSetSource::Grab::Ok);
  EXPECT_FALSE(got.depth.empty());
  fs::remove_all(dir);
}

TEST(Recording, StereoOnlyRecordingUsesTheLeftImageAsReference) {
  const fs::path dir = fresh_dir("stereo");
  const Frames frames(3);
  {
    RecordingWriter w(dir.string(), calibration_preset("sim"));
    for (FrameSet f : frames.all()) {
      f.color.release();
      f.depth.release();
      f.gt_mask.release();
      f.stereo_stamp = f.stamp;
      w.write(f);
    }
  }
  RecordingSource src(dir.string());
  ASSERT_EQ(src.size(), std::optional<std::size_t>(3));
  FrameSet got;
  ASSERT_EQ(src.grab(got), FrameSetSource::Grab::Ok) << got.error;
  EXPECT_EQ(got.stamp_str, frames.all()[0].stamp_str);
  EXPECT_TRUE(got.color.empty());
  EXPECT_EQ(cv::norm(got.ir_left, frames.all()[0].ir_left, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(got.ir_right, frames.all()[0].ir_right, cv::NORM_INF), 0.0);
  EXPECT_EQ(got.imu.size(), frames.expected_imu(0).size());
  fs::remove_all(dir);
}

TEST(Recording, TumSequenceRecordedAndPlayedBackIsUnchanged) {
  // tum: -> RecordingWriter -> rec: gives the TUM frames with their stamp strings.
  const fs::path tum = fresh_dir("tum_in");
  fs::create_directories(tum / "rgb");
  fs::create_directories(tum / "depth");
  const char* const stamps[] = {"1305031102.175304", "1305031102.211214"};
  std::string rgb, depth;
  for (int i = 0; i < 2; ++i) {
    const std::string n = std::to_string(i + 1);
    fs::copy_file(kData + "/rgbd_slambook_tum_desk/" + n + ".png",
                  tum / "rgb" / (std::string(stamps[i]) + ".png"));
    fs::copy_file(kData + "/rgbd_slambook_tum_desk/" + n + "_depth.png",
                  tum / "depth" / (std::string(stamps[i]) + ".png"));
    rgb += std::string(stamps[i]) + " rgb/" + stamps[i] + ".png\n";
    depth += std::string(stamps[i]) + " depth/" + stamps[i] + ".png\n";
  }
  write_text(tum / "rgb.txt", rgb);
  write_text(tum / "depth.txt", depth);
  write_text(
      tum / "accelerometer.txt",
      "1305031102.160000 -0.0838 7.2442 -6.6575\n1305031102.200000 -0.0841 7.2301 -6.6602\n");

  const fs::path rec = fresh_dir("tum_rec");
  TumSource in(tum.string(), "tum-fr2");
  {
    RecordingWriter w(rec.string(), in.calibration());
    FrameSet f;
    while (in.grab(f) == FrameSetSource::Grab::Ok) w.write(f);
  }
  // TUM depth (uint16 at 1/5000 m) survives exactly: same scale in the recording.
  EXPECT_DOUBLE_EQ(load_calibration((rec / "calib.yaml").string()).depth.scale, 0.0002);
  TumSource again(tum.string(), "tum-fr2");
  RecordingSource out(rec.string());
  FrameSet a, b;
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(again.grab(a), FrameSetSource::Grab::Ok) << a.error;
    ASSERT_EQ(out.grab(b), FrameSetSource::Grab::Ok) << b.error;
    EXPECT_EQ(b.stamp_str, stamps[i]);
    EXPECT_EQ(b.stamp, a.stamp);
    EXPECT_EQ(cv::norm(a.color, b.color, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0.0);
    ASSERT_EQ(a.imu.size(), b.imu.size());
    for (std::size_t k = 0; k < a.imu.size(); ++k) {
      EXPECT_EQ(a.imu[k].stamp, b.imu[k].stamp);
      EXPECT_EQ(a.imu[k].accel, b.imu[k].accel);
      EXPECT_FALSE(b.imu[k].has_gyro);
    }
  }
  EXPECT_EQ(a.imu.size(), 1u);
  fs::remove_all(tum);
  fs::remove_all(rec);
}

// Issue 14: a wrong image type in a recording (a file replaced by hand, a writer bug) is that
// frame's error, judged from the PNG header before decoding; the frames around it still play.
TEST(Recording, WrongImageTypesAreFrameErrors) {
  const fs::path dir = fresh_dir("types");
  const Frames frames(4);
  {
    RecordingWriter w(dir.string(), calibration_preset("sim"));
    for (const FrameSet& f : frames.all()) w.write(f);
  }
  const auto file_of = [&](const char* list, std::size_t i) {
    std::istringstream in(read_text(dir / list));
    std::string line, stamp, file;
    std::size_t k = 0;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#') continue;
      if (k++ == i) {
        std::istringstream(line) >> stamp >> file;
        return dir / file;
      }
    }
    ADD_FAILURE() << list << " has no line " << i;
    return dir;
  };
  // Frame 0: colour is a depth PNG; frame 1: depth is 8-bit; frame 2: left IR has 3 channels.
  fs::copy_file(file_of("depth.txt", 0), file_of("rgb.txt", 0),
                fs::copy_options::overwrite_existing);
  cv::imwrite(file_of("depth.txt", 1).string(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(3)));
  cv::imwrite(file_of("ir_left.txt", 2).string(), frames.all()[2].color);
  RecordingSource src(dir.string());
  FrameSet got;
  ASSERT_EQ(src.grab(got), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(
      got.error,
      HasSubstr(
          ".png: colour image must be 8-bit colour (3 channels), got 16-bit with 1 channel(s)"));
  ASSERT_EQ(src.grab(got), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(
      got.error,
      HasSubstr(".png: depth image must be 16-bit single-channel, got 8-bit with 1 channel(s)"));
  ASSERT_EQ(src.grab(got), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(
      got.error,
      HasSubstr(
          ".png: left stereo image must be 8-bit single-channel, got 8-bit with 3 channel(s)"));
  ASSERT_EQ(src.grab(got), FrameSetSource::Grab::Ok) << got.error;
  EXPECT_EQ(src.grab(got), FrameSetSource::Grab::End);
  fs::remove_all(dir);
}

TEST(Recording, WriterRejectsBadFramesWithoutWritingThem) {
  const fs::path dir = fresh_dir("bad");
  const Frames frames(2, false);
  RecordingWriter w(dir.string(), calibration_preset("sim"));
  FrameSet f = frames.all()[0];
  f.depth.convertTo(f.depth, CV_16U);
  try {
    w.write(f);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(),
                HasSubstr("frame 1311868164.363181: depth image has OpenCV type 2, expected 5"));
  }
  EXPECT_FALSE(fs::exists(dir / "rgb"));
  w.write(frames.all()[1]);
  try {
    w.write(frames.all()[0]);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("does not follow the previous frame's"));
  }
  FrameSet no_color = frames.all()[1];
  no_color.stamp += 1000;
  no_color.stamp_str.clear();
  no_color.color.release();
  EXPECT_THROW(w.write(no_color), InputError);
  w.close();
  EXPECT_THROW(w.write(frames.all()[1]), InputError);
  EXPECT_EQ(w.frames_written(), 1u);
  // The folder now holds a recording: a second writer refuses it unless told to overwrite.
  try {
    RecordingWriter again(dir.string(), calibration_preset("sim"));
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "recording folder " + dir.string() +
                  " already holds a recording (rgb.txt); choose another folder or allow overwrite");
  }
  RecordingWriter::Options o;
  o.overwrite = true;
  { RecordingWriter again(dir.string(), calibration_preset("sim"), o); }
  EXPECT_EQ(RecordingSource(dir.string()).size(), std::optional<std::size_t>(0));
  fs::remove_all(dir);
}

TEST(Recording, WriterRejectsBadOptionsAndCalibration) {
  RecordingWriter::Options o;
  o.png_compression = 12;
  o.sync_every_frames = -1;
  const std::string unused = fresh_dir("unused").string();
  try {
    RecordingWriter w(unused, calibration_preset("sim"), o);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(),
                HasSubstr("RecordingWriter::Options::sync_every_frames = -1: must be >= 0; "
                          "RecordingWriter::Options::png_compression = 12: must be in [0, 9]"));
  }
  Calibration c = calibration_preset("sim");
  c.camera_height = -1;
  EXPECT_THROW(RecordingWriter(unused, c), ConfigError);
  EXPECT_FALSE(fs::exists(unused));
  EXPECT_THROW(RecordingWriter("/proc/trav_rec_cannot_exist", calibration_preset("sim")),
               InputError);
}

TEST(Recording, ReaderFatalErrorsNameTheFolderAndReason) {
  const auto error_of = [](const std::string& dir) {
    try {
      RecordingSource src(dir);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error_of("/nonexistent/rec"), "recording folder /nonexistent/rec does not exist");
  const fs::path dir = fresh_dir("fatal");
  fs::create_directories(dir);
  EXPECT_EQ(error_of(dir.string()),
            "recording folder " + dir.string() +
                " has no calib.yaml (every recording has one; --calib replaces it)");
  EXPECT_THROW(RecordingSource(dir.string()), ConfigError);
  save_calibration(calibration_preset("sim"), (dir / "calib.yaml").string());
  EXPECT_EQ(error_of(dir.string()),
            "recording folder " + dir.string() + " has neither rgb.txt nor ir_left.txt");
  // A malformed complete line is fatal (only an unterminated last line is forgiven).
  write_text(dir / "rgb.txt", "1.0 rgb/1.png\n2.0\n3.0 rgb/3.png\n");
  EXPECT_EQ(error_of(dir.string()),
            (dir / "rgb.txt").string() + ":2: expected 'timestamp filename', got 1 fields");
  write_text(dir / "rgb.txt", "1.0 rgb/1.png\n");
  write_text(dir / "imu.txt", "0.99 0 -9.8 0 0.1 0.2\n");
  EXPECT_EQ(
      error_of(dir.string()),
      (dir / "imu.txt").string() + ":1: expected 'timestamp ax ay az [gx gy gz]', got 6 fields");
  write_text(dir / "imu.txt", "0.99 0 -9.8 0 0.1 0.2 0.3\n0.98 0 -9.8 0\n");
  EXPECT_THAT(error_of(dir.string()),
              HasSubstr("imu.txt:2: timestamp 0.98 goes backwards (previous 0.99 at line 1)"));
  // A listed frame whose image is gone is a per-frame error.
  write_text(dir / "imu.txt", "0.99 0 -9.8 0 0.1 0.2 0.3\n");
  RecordingSource src(dir.string());
  FrameSet f;
  ASSERT_EQ(src.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_EQ(f.stamp_str, "1.0");
  EXPECT_EQ(f.error, (dir / "rgb/1.png").string() + ": cannot read colour image (file missing)");
  ASSERT_EQ(f.imu.size(), 1u);
  fs::remove_all(dir);
}

// The library's one stamp formatter (io/sequence.hpp): the recording's "<s>.<9 digits>" (the
// inverse of parse_stamp), the live sync's TUM-style 6 digits (truncated), and negative stamps with
// their sign (the three copies it replaced printed -0.5 s as "0.500000000" or "0.-500000000").
TEST(StampFormat, NineDigitsInvertParseStampSixTruncateAndNegativesKeepTheirSign) {
  for (const Timestamp t : {Timestamp{0}, Timestamp{1}, Timestamp{999999999}, Timestamp{1000000000},
                            Timestamp{1305031102175304000}, Timestamp{8999999999999999999}}) {
    const std::string text = io::format_stamp(t);
    Timestamp back = -1;
    ASSERT_TRUE(io::parse_stamp(text, back)) << text;
    EXPECT_EQ(back, t) << text;
  }
  EXPECT_EQ(io::format_stamp(1305031102175304999), "1305031102.175304999");
  EXPECT_EQ(io::format_stamp(1305031102175304999, 6), "1305031102.175304");
  EXPECT_EQ(io::format_stamp(1000000000, 6), "1.000000");
  EXPECT_EQ(io::format_stamp(-500000000), "-0.500000000");
  EXPECT_EQ(io::format_stamp(-1500000000, 6), "-1.500000");
  EXPECT_EQ(io::format_stamp(std::numeric_limits<Timestamp>::min()), "-9223372036.854775808");
  char small[8];
  EXPECT_EQ(io::format_stamp(1305031102175304999, small, sizeof small),
            7u);  // truncated, terminated
  EXPECT_STREQ(small, "1305031");
}

}  // namespace
}  // namespace trav
