// One typed conformance suite for every ImuSource and ImageStreamSource implementation we have,
// run on the data each can get here: memory playback, a log file, pseudo-terminals and a fake
// register map. Every source must deliver strictly increasing stamps and correctly sized frames,
// say Gone after its end, and keep saying Gone (without crashing) after that.
#include <pty.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>

#include "traversable/camera_backends.hpp"
#include "traversable/errors.hpp"
#include "traversable/imu_backends.hpp"
#include "traversable/openni2_backend.hpp"
#include "traversable/sensor_source.hpp"
#include "traversable/sensor_sync.hpp"
#include "traversable/uvc_stereo.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>  // cv::CAP_IMAGES

namespace trav {
namespace {

using namespace std::chrono_literals;
constexpr std::size_t kSamples = 20;

std::vector<ImuSample> synthetic_imu() {
  std::vector<ImuSample> v;
  for (std::size_t k = 0; k < kSamples; ++k) {
    ImuSample s;
    s.stamp = 1'000'000'000 + static_cast<Timestamp>(k) * 5'000'000;
    s.accel = Eigen::Vector3f(0.f, 0.f, kGravity);
    s.gyro = Eigen::Vector3f(0.f, 0.01f, 0.f);
    s.has_gyro = true;
    v.push_back(s);
  }
  return v;
}

// ---- IMU cases: each builds its source over its own kind of fake and may react after a grab.
struct MemoryImuCase {
  std::unique_ptr<ImuSource> src = std::make_unique<MemoryImuSource>(synthetic_imu());
  void after_grab(std::size_t) {}
};

struct TextLogCase {
  std::string path = ::testing::TempDir() + "conformance_imu.txt";
  std::unique_ptr<ImuSource> src;
  TextLogCase() {
    {
      std::ofstream f(path);
      for (const ImuSample& s : synthetic_imu()) {
        f << s.stamp / kNanosPerSecond << "."
          << std::string(9 - std::to_string(s.stamp % kNanosPerSecond).size(), '0')
          << s.stamp % kNanosPerSecond << " 0 0 9.80665 0 0.01 0\n";
      }
    }
    hw::TextImuSource::Params p;
    p.map_to_steady = false;
    src = std::make_unique<hw::TextImuSource>(path, p);
  }
  void after_grab(std::size_t) {}
};

struct LpmsPtyCase {
  int master = -1, slave = -1;
  std::unique_ptr<ImuSource> src;
  LpmsPtyCase() {
    char name[128] = {};
    if (::openpty(&master, &slave, name, nullptr, nullptr) != 0)
      throw std::runtime_error("openpty");
    src = std::make_unique<hw::LpmsSource>(name, hw::LpmsSource::Params{});
    ::close(slave);
    std::vector<std::uint8_t> bytes;
    for (std::uint32_t k = 0; k < kSamples; ++k) {
      std::vector<std::uint8_t> d(4 + 40, 0);
      std::memcpy(d.data(), &k, 4);
      const float one = 1.f;
      std::memcpy(d.data() + 4 + 12 + 8, &one, 4);  // accel z = 1 g
      std::memcpy(d.data() + 4 + 24, &one, 4);      // quaternion w = 1
      const auto f = hw::LpBusParser::encode(1, 9, d);
      bytes.insert(bytes.end(), f.begin(), f.end());
    }
    if (::write(master, bytes.data(), bytes.size()) != static_cast<ssize_t>(bytes.size())) {
      throw std::runtime_error("pty write");
    }
  }
  // The device is unplugged once everything it sent has been read.
  void after_grab(std::size_t delivered) {
    if (delivered >= kSamples && master >= 0) {
      ::close(master);
      master = -1;
    }
  }
  ~LpmsPtyCase() {
    if (master >= 0) ::close(master);
  }
};

class FakeMpuBus final : public hw::RegisterBus {
 public:
  std::array<std::uint8_t, 128> regs{};
  std::deque<std::uint8_t> fifo;
  bool failing = false;
  FakeMpuBus() { regs[hw::mpu6050::kWhoAmI] = hw::mpu6050::kWhoAmIValue; }
  bool read(std::uint8_t reg, std::uint8_t* out, std::size_t n) override {
    if (failing) return false;
    if (reg == hw::mpu6050::kFifoCountH) {
      out[0] = static_cast<std::uint8_t>(fifo.size() >> 8);
      out[1] = static_cast<std::uint8_t>(fifo.size() & 0xFF);
      return true;
    }
    if (reg == hw::mpu6050::kFifoRW) {
      for (std::size_t i = 0; i < n; ++i) {
        out[i] = fifo.front();
        fifo.pop_front();
      }
      return true;
    }
    for (std::size_t i = 0; i < n; ++i) out[i] = regs[reg + i];
    return true;
  }
  bool write(std::uint8_t reg, std::uint8_t v) override {
    if (failing) return false;
    regs[reg] = v;
    if (reg == hw::mpu6050::kUserCtrl && (v & hw::mpu6050::kUserCtrlFifoReset)) fifo.clear();
    return true;
  }
  std::string describe() const override { return "fake-mpu"; }
};

struct Mpu6050FakeCase {
  FakeMpuBus* bus = nullptr;
  std::unique_ptr<ImuSource> src;
  Mpu6050FakeCase() {
    auto b = std::make_unique<FakeMpuBus>();
    bus = b.get();
    src = std::make_unique<hw::Mpu6050Source>(std::move(b), hw::Mpu6050Source::Params{});
    for (std::size_t k = 0; k < kSamples; ++k) {
      for (std::uint8_t byte : {0, 0, 0, 0, 0x20, 0, 0, 0, 0, 0, 0, 0}) bus->fifo.push_back(byte);
    }
  }
  // The chip stops answering once its FIFO has been read: an unplugged I2C cable.
  void after_grab(std::size_t delivered) {
    if (delivered >= kSamples) bus->failing = true;
  }
};

template <typename Case>
class ImuSourceConformance : public ::testing::Test {
 protected:
  Case c;
};
using ImuCases = ::testing::Types<MemoryImuCase, TextLogCase, LpmsPtyCase, Mpu6050FakeCase>;
TYPED_TEST_SUITE(ImuSourceConformance, ImuCases);

TYPED_TEST(ImuSourceConformance, DeliversEverySampleInStampOrderThenGoneForever) {
  ImuSource& src = *this->c.src;
  std::vector<ImuSample> batch, all;
  SourceStatus st = SourceStatus::NotYet;
  for (int tries = 0; tries < 200 && st != SourceStatus::Gone; ++tries) {
    st = src.grab(batch, 10ms);
    if (st == SourceStatus::Ok) {
      EXPECT_FALSE(batch.empty());
    } else if (st == SourceStatus::NotYet) {
      EXPECT_TRUE(batch.empty());
    }
    all.insert(all.end(), batch.begin(), batch.end());
    this->c.after_grab(all.size());
  }
  EXPECT_EQ(st, SourceStatus::Gone) << src.describe() << ": " << src.last_error();
  EXPECT_FALSE(src.last_error().empty());
  ASSERT_EQ(all.size(), kSamples) << src.describe();
  for (std::size_t k = 0; k < all.size(); ++k) {
    EXPECT_TRUE(all[k].accel.allFinite());
    EXPECT_NEAR(all[k].accel.norm(), kGravity, 1e-3f) << src.describe() << " sample " << k;
    if (k > 0) {
      EXPECT_GT(all[k].stamp, all[k - 1].stamp) << src.describe() << " sample " << k;
    }
  }
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(src.grab(batch, 1ms), SourceStatus::Gone);
    EXPECT_TRUE(batch.empty());
  }
  EXPECT_EQ(src.rejected(), 0u);
  EXPECT_FALSE(src.describe().empty());
}

// ---- Image stream cases.
std::vector<StreamFrame> synthetic_frames(StreamKind kind, cv::Size size, int n) {
  std::vector<StreamFrame> v;
  for (int i = 0; i < n; ++i) {
    StreamFrame f;
    f.stamp = 2'000'000'000 + Timestamp{i} * 33'333'333;
    switch (kind) {
      case StreamKind::Color:
        f.image = cv::Mat(size, CV_8UC3, cv::Scalar::all(i));
        break;
      case StreamKind::Depth:
        f.image = cv::Mat(size, CV_32FC1, cv::Scalar(1.0 + i));
        break;
      case StreamKind::Stereo:
        f.image = cv::Mat(size, CV_8UC1, cv::Scalar(i));
        f.right = cv::Mat(size, CV_8UC1, cv::Scalar(i + 1));
        break;
    }
    v.push_back(f);
  }
  return v;
}

template <StreamKind K>
struct MemoryImageCase {
  static constexpr StreamKind kKind = K;
  cv::Size size{32, 24};
  std::unique_ptr<ImageStreamSource> src = std::make_unique<MemoryImageStream>(
      K, cv::Size(32, 24), synthetic_frames(K, cv::Size(32, 24), 12));
  static constexpr std::size_t kFrames = 12;
};

// A side-by-side stereo camera replayed from image files through OpenCV's CAP_IMAGES backend: the
// same VideoCapture path the V4L2 device uses, minus the device.
struct UvcImagesCase {
  static constexpr StreamKind kKind = StreamKind::Stereo;
  static constexpr std::size_t kFrames = 6;
  std::unique_ptr<ImageStreamSource> src;
  UvcImagesCase() {
    const std::string dir = ::testing::TempDir();
    for (std::size_t i = 0; i < kFrames; ++i) {
      cv::Mat sbs(24, 64, CV_8UC3, cv::Scalar::all(0));
      sbs(cv::Rect(0, 0, 32, 24)).setTo(cv::Scalar::all(10 + static_cast<int>(i)));
      sbs(cv::Rect(32, 0, 32, 24)).setTo(cv::Scalar::all(100 + static_cast<int>(i)));
      char name[64];
      std::snprintf(name, sizeof name, "uvc_sbs_%03zu.png", i);
      cv::imwrite(dir + name, sbs);
    }
    hw::UvcStereoSource::Params p;
    p.device = dir + "uvc_sbs_%03d.png";
    p.api = cv::CAP_IMAGES;
    p.width = 32;
    p.height = 24;
    src = std::make_unique<hw::UvcStereoSource>(p);
  }
};

// The side-by-side replay twin of the UVC camera (camera_backends.hpp), opened by URI the way
// trav-run opens a camera, over the six real EuRoC V1_01 stereo frames put side by side.
struct SbsReplayCase {
  static constexpr StreamKind kKind = StreamKind::Stereo;
  static constexpr std::size_t kFrames = 6;
  std::unique_ptr<ImageStreamSource> src;
  SbsReplayCase() {
    const std::string euroc = std::string(TRAV_DATA_DIR) + "/stereo_imu_euroc_v1_01/mav0/";
    const std::string dir = ::testing::TempDir() + "conformance_sbs_euroc";
    std::filesystem::create_directories(dir);
    std::size_t n = 0;
    for (const auto& e : std::filesystem::directory_iterator(euroc + "cam0/data")) {
      cv::Mat sbs;
      cv::hconcat(
          cv::imread(e.path().string(), cv::IMREAD_GRAYSCALE),
          cv::imread(euroc + "cam1/data/" + e.path().filename().string(), cv::IMREAD_GRAYSCALE),
          sbs);
      cv::imwrite(dir + "/" + e.path().filename().string(), sbs);
      ++n;
    }
    if (n != kFrames) throw std::runtime_error("expected 6 EuRoC frames in " + euroc);
    src = std::move(hw::open_camera("sbs:" + dir).stereo);
  }
};

template <typename Case>
class ImageSourceConformance : public ::testing::Test {
 protected:
  Case c;
};
using ImageCases =
    ::testing::Types<MemoryImageCase<StreamKind::Color>, MemoryImageCase<StreamKind::Depth>,
                     MemoryImageCase<StreamKind::Stereo>, UvcImagesCase, SbsReplayCase>;
TYPED_TEST_SUITE(ImageSourceConformance, ImageCases);

TYPED_TEST(ImageSourceConformance, DeliversSizedFramesInStampOrderThenGoneForever) {
  ImageStreamSource& src = *this->c.src;
  EXPECT_EQ(src.kind(), TypeParam::kKind);
  StreamFrame f;
  std::vector<Timestamp> stamps;
  SourceStatus st = SourceStatus::NotYet;
  for (int tries = 0; tries < 200 && st != SourceStatus::Gone; ++tries) {
    st = src.grab(f, 10ms);
    if (st != SourceStatus::Ok) continue;
    stamps.push_back(f.stamp);
    EXPECT_EQ(f.image.size(), src.frame_size());
    if (src.kind() == StreamKind::Stereo) {
      EXPECT_EQ(f.right.size(), f.image.size());
    }
  }
  EXPECT_EQ(st, SourceStatus::Gone);
  ASSERT_EQ(stamps.size(), TypeParam::kFrames);
  for (std::size_t i = 1; i < stamps.size(); ++i) EXPECT_GT(stamps[i], stamps[i - 1]);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(src.grab(f, 1ms), SourceStatus::Gone);
}

// ---- The non-virtual interface itself: a misbehaving backend is caught, not passed on.
class BrokenCamera final : public ImageStreamSource {
 public:
  StreamKind kind() const override { return StreamKind::Depth; }
  cv::Size frame_size() const override { return {8, 6}; }
  std::string describe() const override { return "broken:depth"; }

 protected:
  SourceStatus do_grab(StreamFrame& out, std::chrono::nanoseconds) override {
    ++n_;
    out.stamp = n_ == 3 ? 5 : 10 * n_;  // frame 3 goes back in time
    out.image = cv::Mat(6, n_ == 2 ? 9 : 8, n_ == 4 ? CV_16UC1 : CV_32FC1,
                        cv::Scalar(1));  // 2: wrong size, 4: type
    return SourceStatus::Ok;
  }

 private:
  int n_ = 0;
};

TEST(ImageStreamSourceContract, WrongSizeTypeOrBackwardStampIsAnErrorNamingTheReason) {
  BrokenCamera cam;
  StreamFrame f;
  EXPECT_EQ(cam.grab(f, 1ms), SourceStatus::Ok);
  EXPECT_EQ(cam.grab(f, 1ms), SourceStatus::Error);
  EXPECT_NE(cam.last_error().find("depth image is 9x6, stream says 8x6"), std::string::npos)
      << cam.last_error();
  EXPECT_EQ(cam.grab(f, 1ms), SourceStatus::Error);
  EXPECT_NE(cam.last_error().find("does not follow the previous one"), std::string::npos)
      << cam.last_error();
  EXPECT_EQ(cam.grab(f, 1ms), SourceStatus::Error);
  EXPECT_NE(cam.last_error().find("OpenCV type"), std::string::npos) << cam.last_error();
  EXPECT_EQ(cam.grab(f, 1ms), SourceStatus::Ok);
  EXPECT_EQ(cam.rejected(), 3u);
}

class BackwardImu final : public ImuSource {
 public:
  std::string describe() const override { return "backward:imu"; }
  bool has_gyro() const override { return false; }

 protected:
  SourceStatus do_grab(std::vector<ImuSample>& out, std::chrono::nanoseconds) override {
    for (Timestamp t : {10, 20, 15, 30}) {
      ImuSample s;
      s.stamp = t;
      out.push_back(s);
    }
    ImuSample bad;
    bad.stamp = 40;
    bad.accel.x() = std::numeric_limits<float>::quiet_NaN();
    out.push_back(bad);
    return SourceStatus::Ok;
  }
};

TEST(ImuSourceContract, OutOfOrderAndNonFiniteSamplesAreRemoved) {
  BackwardImu imu;
  std::vector<ImuSample> out;
  ASSERT_EQ(imu.grab(out, 1ms), SourceStatus::Ok);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[0].stamp, 10);
  EXPECT_EQ(out[1].stamp, 20);
  EXPECT_EQ(out[2].stamp, 30);
  EXPECT_EQ(imu.rejected(), 2u);
  // The second batch repeats stamps already delivered: nothing survives, so it is an Error.
  EXPECT_EQ(imu.grab(out, 1ms), SourceStatus::Error);
  EXPECT_TRUE(out.empty());
}

// ---- SyncedSource, the FrameSetSource the pipeline consumes, over the same fakes.
TEST(SyncedSourceConformance, FramesMatchTheCalibrationAndEndStaysEnd) {
  SensorSet s;
  s.color = std::make_unique<MemoryImageStream>(StreamKind::Color, cv::Size(32, 24),
                                                synthetic_frames(StreamKind::Color, {32, 24}, 12));
  s.depth = std::make_unique<MemoryImageStream>(StreamKind::Depth, cv::Size(32, 24),
                                                synthetic_frames(StreamKind::Depth, {32, 24}, 12));
  s.imu = std::make_unique<MemoryImuSource>(synthetic_imu());
  Calibration calib;
  calib.color.width = 32;
  calib.color.height = 24;
  SensorSync::Params sp = SensorSync::Params::structure();
  sp.imu.rate_hz = 200.0;
  SyncedSource src(std::move(s), sp, calib);
  EXPECT_EQ(src.describe(), "sync:mem:color+mem:depth+mem:imu");
  FrameSet fs;
  std::size_t ok = 0;
  Timestamp last = 0;
  for (int i = 0; i < 100; ++i) {
    const FrameSetSource::Grab g = src.grab(fs);
    if (g == FrameSetSource::Grab::End) break;
    ASSERT_EQ(g, FrameSetSource::Grab::Ok) << fs.error;
    EXPECT_EQ(fs.color.size(), cv::Size(32, 24));
    EXPECT_EQ(fs.depth.size(), cv::Size(32, 24));
    EXPECT_EQ(fs.depth_stamp, fs.stamp);
    EXPECT_GT(fs.stamp, last);
    last = fs.stamp;
    ++ok;
  }
  EXPECT_EQ(ok, 12u);
  EXPECT_EQ(src.grab(fs), FrameSetSource::Grab::End);
  EXPECT_EQ(src.grab(fs), FrameSetSource::Grab::End);
}

TEST(UvcStereo, SplitsSideBySideFramesIntoGreyLeftAndRight) {
  cv::Mat sbs(4, 8, CV_8UC3, cv::Scalar(0, 0, 0));
  sbs(cv::Rect(0, 0, 4, 4)).setTo(cv::Scalar(0, 0, 255));  // pure red left (BGR)
  sbs(cv::Rect(4, 0, 4, 4)).setTo(cv::Scalar(255, 0, 0));  // pure blue right
  cv::Mat l, r;
  hw::split_side_by_side(sbs, l, r);
  ASSERT_EQ(l.size(), cv::Size(4, 4));
  ASSERT_EQ(l.type(), CV_8UC1);
  EXPECT_EQ(l.at<uchar>(0, 0), 76);  // 0.299 * 255
  EXPECT_EQ(r.at<uchar>(3, 3), 29);  // 0.114 * 255
  EXPECT_THROW(hw::split_side_by_side(cv::Mat(4, 7, CV_8UC3), l, r), InputError);
  hw::UvcStereoSource::Params p;
  p.device = "/dev/video99";
  try {
    hw::UvcStereoSource cam(p);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("uvc-stereo: cannot open /dev/video99"), std::string::npos)
        << e.what();
  }
}

TEST(UvcStereo, ReplayedFramesCarryTheirOwnLeftAndRightContent) {
  UvcImagesCase c;
  StreamFrame f;
  for (int i = 0; i < 6; ++i) {
    ASSERT_EQ(c.src->grab(f, 10ms), SourceStatus::Ok) << c.src->last_error();
    EXPECT_EQ(f.image.at<uchar>(5, 5), 10 + i);
    EXPECT_EQ(f.right.at<uchar>(5, 5), 100 + i);
  }
  EXPECT_EQ(c.src->grab(f, 10ms), SourceStatus::Gone);
}

#ifdef TRAV_HW_HAVE_OPENNI2
// No OpenNI2 device is attached here: opening must fail with a clear message, never hang or crash.
TEST(OpenNI2Backend, WithoutADeviceOpeningSaysSoClearly) {
  try {
    const std::vector<std::string> uris = hw::openni2_device_uris();
    ASSERT_TRUE(uris.empty()) << "this test assumes no device is connected; found " << uris.front();
    hw::open_openni2(hw::OpenNI2Params{});
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string m = e.what();
    // Either OpenNI2 starts and finds nothing, or it cannot start at all; both must say so.
    const bool no_device = m.find("openni2: no device connected") != std::string::npos;
    const bool no_init = m.find("openni2: initialisation failed") != std::string::npos;
    EXPECT_TRUE(no_device || no_init) << m;
  }
  hw::OpenNI2Params bad;
  bad.fps = 0;
  bad.color = bad.depth = false;
  try {
    hw::open_openni2(bad);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("OpenNI2Params::fps = 0: must be in (0, 120]"), std::string::npos) << m;
    EXPECT_NE(m.find("neither color nor depth requested"), std::string::npos) << m;
  }
}
#endif

// The Params of the clock mapper and the in-memory sources: validate() names each bad field, and
// the constructor throws ConfigError with the same message.
TEST(SourceParams, ValidateNamesEveryBadField) {
  EXPECT_TRUE(DeviceClockMapper::Params{}.validate().empty());
  DeviceClockMapper::Params c;
  c.window = 0;
  c.reset_after = -5;
  const std::vector<std::string> cp = c.validate();
  ASSERT_EQ(cp.size(), 2u);
  EXPECT_EQ(cp[0], "DeviceClockMapper::Params::window = 0: must be in [1, 4096]");
  EXPECT_EQ(cp[1], "DeviceClockMapper::Params::reset_after = -5: must be > 0");
  c = {};
  c.window = 4097;
  ASSERT_EQ(c.validate().size(), 1u);
  EXPECT_EQ(c.validate()[0], "DeviceClockMapper::Params::window = 4097: must be in [1, 4096]");
  c.window = 4096;
  c.reset_after = 1;
  EXPECT_TRUE(c.validate().empty());
  c.reset_after = 0;
  EXPECT_THROW(DeviceClockMapper{c}, ConfigError);

  MemoryImuSource::Params m;
  EXPECT_TRUE(m.validate().empty());
  m.batch = 0;
  ASSERT_EQ(m.validate().size(), 1u);
  EXPECT_EQ(m.validate()[0], "MemoryImuSource::Params::batch = 0: must be in [1, 1048576]");
  m.batch = static_cast<std::size_t>(-1);  // a negative count through size_t
  ASSERT_EQ(m.validate().size(), 1u);
  EXPECT_NE(m.validate()[0].find("MemoryImuSource::Params::batch = 18446744073709551615"),
            std::string::npos);
  m.batch = 1 << 20;
  EXPECT_TRUE(m.validate().empty());
  m.batch = 0;
  try {
    MemoryImuSource src({}, m);
    FAIL() << "batch = 0 accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("MemoryImuSource::Params::batch = 0"), std::string::npos);
  }

  // Two flags: every combination is valid.
  for (bool stall : {false, true}) {
    for (bool realtime : {false, true}) {
      MemoryImageStream::Params ip;
      ip.stall_at_end = stall;
      ip.realtime = realtime;
      EXPECT_TRUE(ip.validate().empty());
    }
  }
}

}  // namespace
}  // namespace trav
