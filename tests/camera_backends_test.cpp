// Camera backends without cameras: URI parsing and dispatch, the depth conversion on known
// buffers, device-clock mapping on synthetic camera clocks (latency jitter, drift, a reboot), the
// side-by-side split on real EuRoC and Middlebury pairs (image folder, video file, and the UVC
// class's own VideoCapture path), and the "no device" answers of every backend.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "traversable/camera_backends.hpp"
#include "traversable/errors.hpp"
#include "traversable/uvc_stereo.hpp"

namespace trav::hw {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

const std::string kEuroc = std::string(TRAV_DATA_DIR) + "/stereo_imu_euroc_v1_01/mav0";

std::string fresh_dir(const std::string& name) {
  const fs::path d = fs::path(::testing::TempDir()) / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

// The six EuRoC V1_01 stereo frames (752x480 grey), left from cam0 and right from cam1.
struct EurocPairs {
  std::vector<std::string> stamps;
  std::vector<cv::Mat> left, right;
  EurocPairs() {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(kEuroc + "/cam0/data")) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const fs::path& p : files) {
      stamps.push_back(p.stem().string());
      left.push_back(cv::imread(p.string(), cv::IMREAD_GRAYSCALE));
      right.push_back(
          cv::imread(kEuroc + "/cam1/data/" + p.filename().string(), cv::IMREAD_GRAYSCALE));
    }
  }
};

std::string grab_error(const std::string& uri) {
  try {
    open_camera(uri);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "no exception";
}

// ---------------------------------------------------------------- URIs

TEST(CameraUri, SplitsSchemeTargetAndOptions) {
  CameraUri u = parse_camera_uri("uvc-stereo:/dev/video2?width=1280&height=480&fps=30");
  EXPECT_EQ(u.scheme, "uvc-stereo");
  EXPECT_EQ(u.target, "/dev/video2");
  ASSERT_EQ(u.options.size(), 3u);
  EXPECT_EQ(u.options["width"], "1280");
  EXPECT_EQ(u.options["fps"], "30");
  u = parse_camera_uri("openni2");
  EXPECT_EQ(u.scheme, "openni2");
  EXPECT_TRUE(u.target.empty());
  EXPECT_TRUE(u.options.empty());
  // OpenNI2 device URIs carry '/', '@' and ':' of their own.
  u = parse_camera_uri("openni2:1d27/0601@1/5?registration=0");
  EXPECT_EQ(u.target, "1d27/0601@1/5");
  EXPECT_EQ(u.options["registration"], "0");
  u = parse_camera_uri("realsense?ir=1");
  EXPECT_EQ(u.scheme, "realsense");
  EXPECT_TRUE(u.target.empty());
  EXPECT_EQ(u.options["ir"], "1");
  EXPECT_THROW(parse_camera_uri("uvc-stereo:/dev/video0?width"), ConfigError);
  EXPECT_THROW(parse_camera_uri(":/dev/video0"), ConfigError);

  EXPECT_TRUE(is_camera_uri("openni2"));
  EXPECT_TRUE(is_camera_uri("openni2:1d27/0601@1/5"));
  EXPECT_TRUE(is_camera_uri("realsense?ir=1"));
  EXPECT_TRUE(is_camera_uri("sbs:/tmp/x"));
  EXPECT_FALSE(is_camera_uri("sim:office"));
  EXPECT_FALSE(is_camera_uri("rec:/tmp/x"));
  const std::vector<std::string> built = camera_schemes();
  EXPECT_NE(std::find(built.begin(), built.end(), "uvc-stereo"), built.end());
  EXPECT_NE(std::find(built.begin(), built.end(), "sbs"), built.end());
#ifdef TRAV_HW_HAVE_OPENNI2
  EXPECT_NE(std::find(built.begin(), built.end(), "openni2"), built.end());
#endif
#ifndef TRAV_HW_HAVE_REALSENSE2
  EXPECT_EQ(std::find(built.begin(), built.end(), "realsense"), built.end());
#endif
}

TEST(CameraUri, BadOptionsAreConfigErrorsListingEveryProblem) {
  const std::string m = grab_error("uvc-stereo:/dev/video0?width=641&frobnicate=1&fps=x");
  EXPECT_NE(m.find("unknown option 'frobnicate' (known: width, height, fps)"), std::string::npos)
      << m;
  EXPECT_NE(m.find("width = 641: the side-by-side frame width must be even"), std::string::npos)
      << m;
  EXPECT_NE(m.find("option fps=x is not an integer"), std::string::npos) << m;
  EXPECT_THROW(open_camera("uvc-stereo:/dev/video0?width=641"), ConfigError);
  EXPECT_THROW(open_camera("kinect2:abc"), ConfigError);
  EXPECT_NE(grab_error("kinect2:abc").find("unknown scheme 'kinect2'"), std::string::npos);
  EXPECT_THROW(open_camera("sbs:/tmp?fps=500"), ConfigError);
#ifdef TRAV_HW_HAVE_OPENNI2
  EXPECT_NE(grab_error("openni2?registration=maybe").find("registration=maybe must be 0/1"),
            std::string::npos);
#endif
}

// ---------------------------------------------------------------- "no device"

TEST(CameraBackends, MissingDevicesAreClearInputErrors) {
  try {
    open_camera("uvc-stereo:/dev/video99");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("uvc-stereo: cannot open /dev/video99"), std::string::npos)
        << e.what();
  }
#ifdef TRAV_HW_HAVE_OPENNI2
  // OpenNI2 is built here and no device is attached: both the first-device and the by-URI forms
  // must fail with the "no device" message (or, where the runtime cannot start, say that).
  for (const std::string uri : {"openni2", "openni2:1d27/0601@1/5"}) {
    try {
      open_camera(uri);
      FAIL() << "expected InputError for " << uri;
    } catch (const InputError& e) {
      const std::string m = e.what();
      EXPECT_TRUE(m.find("openni2: no device connected") != std::string::npos ||
                  m.find("openni2: initialisation failed") != std::string::npos)
          << m;
    }
  }
#else
  EXPECT_NE(grab_error("openni2").find("no OpenNI2 backend"), std::string::npos);
#endif
  try {
    open_camera("realsense");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string m = e.what();
#ifdef TRAV_HW_HAVE_REALSENSE2
    EXPECT_NE(m.find("realsense: no device found (0 devices enumerated"), std::string::npos) << m;
#else
    EXPECT_NE(m.find("realsense: this build of trav::hw has no RealSense backend"),
              std::string::npos)
        << m;
#endif
  }
  EXPECT_NE(grab_error("sbs:/nonexistent/trav/replay").find("no such folder or file"),
            std::string::npos);
  const std::string empty = fresh_dir("sbs_empty");
  EXPECT_NE(grab_error("sbs:" + empty).find("holds no image files"), std::string::npos);
  const std::string odd = fresh_dir("sbs_odd");
  cv::imwrite(odd + "/0.png", cv::Mat(10, 15, CV_8UC1, cv::Scalar(3)));
  EXPECT_NE(grab_error("sbs:" + odd)
                .find("is 15x10 of OpenCV type 0; a side-by-side frame needs an even width"),
            std::string::npos);
}

// ---------------------------------------------------------------- conversions

TEST(DepthToMetres, KnownRawValuesBecomeMetresAndZeroStaysZero) {
  // OpenNI2 DEPTH_1_MM: 0 (no measurement), 1 mm, 1 m, 4.095 m, the uint16 maximum.
  const std::uint16_t raw[5] = {0, 1, 1000, 4095, 65535};
  cv::Mat out;
  depth_to_metres(cv::Mat(1, 5, CV_16UC1, const_cast<std::uint16_t*>(raw)), 0.001, out);
  ASSERT_EQ(out.type(), CV_32FC1);
  EXPECT_EQ(out.at<float>(0), 0.f);
  EXPECT_FLOAT_EQ(out.at<float>(1), 0.001f);
  EXPECT_FLOAT_EQ(out.at<float>(2), 1.f);
  EXPECT_FLOAT_EQ(out.at<float>(3), 4.095f);
  EXPECT_FLOAT_EQ(out.at<float>(4), 65.535f);
  // A RealSense D405 (0.1 mm units) and a padded device buffer: rows of 4 pixels in 6-pixel
  // strides.
  std::uint16_t padded[2 * 6] = {0, 10000, 2500, 7, 999, 999, 12345, 0, 1, 65535, 999, 999};
  const cv::Mat view(2, 4, CV_16UC1, padded, 6 * sizeof(std::uint16_t));
  depth_to_metres(view, 0.0001, out);
  ASSERT_EQ(out.size(), cv::Size(4, 2));
  EXPECT_EQ(out.at<float>(0, 0), 0.f);
  EXPECT_FLOAT_EQ(out.at<float>(0, 1), 1.f);
  EXPECT_FLOAT_EQ(out.at<float>(0, 2), 0.25f);
  EXPECT_FLOAT_EQ(out.at<float>(0, 3), 0.0007f);
  EXPECT_FLOAT_EQ(out.at<float>(1, 0), 1.2345f);
  EXPECT_EQ(out.at<float>(1, 1), 0.f);
  EXPECT_FLOAT_EQ(out.at<float>(1, 3), 6.5535f);
  EXPECT_THROW(depth_to_metres(cv::Mat(2, 2, CV_32FC1), 0.001, out), InputError);
  EXPECT_THROW(depth_to_metres(cv::Mat(), 0.001, out), InputError);
  EXPECT_THROW(depth_to_metres(view, 0.0, out), ConfigError);
  EXPECT_THROW(depth_to_metres(view, 2.0, out), ConfigError);
}

TEST(DeviceMs, FractionalMillisecondsRoundToNanoseconds) {
  EXPECT_EQ(device_ms_to_ns(1.5), 1'500'000);
  EXPECT_EQ(device_ms_to_ns(33.333333), 33'333'333);
  EXPECT_EQ(device_ms_to_ns(0.0000004), 0);
  EXPECT_EQ(device_ms_to_ns(0.0000006), 1);
  // librealsense2 GLOBAL_TIME: epoch milliseconds; a double holds them to within 256 ns.
  EXPECT_NEAR(static_cast<double>(device_ms_to_ns(1403715273262.142976)), 1.403715273262142976e18,
              512.0);
}

// ---------------------------------------------------------------- device clocks

// A 30 fps camera with its own microsecond clock (OpenNI2 frame timestamps): frames are captured
// at t_k (steady ns), stamped d_k by the device (rate error `ppm`, truncated to microseconds) and
// arrive after a transport latency of 2 ms plus up to 6 ms of USB/driver jitter. A reboot at
// frame `reset_at` restarts the device clock at 0. Returns mapped - true capture time per frame.
struct ClockRun {
  std::vector<Timestamp> error, mapped, arrival;
  std::uint64_t resets = 0;
};
constexpr Timestamp kLatencyMin = 2'000'000, kLatencyJitter = 6'000'000, kPeriod = 33'333'333;

ClockRun run_camera_clock(double ppm, int frames, int reset_at, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<Timestamp> jitter(0, kLatencyJitter);
  DeviceClockMapper mapper;
  ClockRun r;
  const Timestamp t0 = 5'000'000'000, device0 = 123'456'789'000;
  Timestamp reset_t = 0;
  for (int k = 0; k < frames; ++k) {
    const Timestamp t = t0 + k * kPeriod;
    if (k == reset_at) reset_t = t;
    const bool after_reset = reset_at >= 0 && k >= reset_at;
    const double since = static_cast<double>(after_reset ? t - reset_t : t - t0);
    const double device_ns =
        (after_reset ? 0.0 : static_cast<double>(device0)) + since * (1.0 + ppm * 1e-6);
    const Timestamp device_us = static_cast<Timestamp>(device_ns / 1000.0);
    const Timestamp arrival = t + kLatencyMin + jitter(rng);
    const Timestamp m = mapper.map(device_us * 1000, arrival);
    r.error.push_back(m - t);
    r.mapped.push_back(m);
    r.arrival.push_back(arrival);
  }
  r.resets = mapper.resets();
  return r;
}

double interval_stddev(const std::vector<Timestamp>& v, std::size_t from, std::size_t to) {
  double s = 0, s2 = 0;
  const double n = static_cast<double>(to - from - 1);
  for (std::size_t i = from + 1; i < to; ++i) {
    const double d = static_cast<double>(v[i] - v[i - 1]);
    s += d;
    s2 += d * d;
  }
  return std::sqrt(std::max(0.0, s2 / n - (s / n) * (s / n)));
}

Timestamp max_abs_bias_error(const ClockRun& r, std::size_t from, std::size_t to) {
  Timestamp worst = 0;
  for (std::size_t i = from; i < to; ++i)
    worst = std::max(worst, std::abs(r.error[i] - kLatencyMin));
  return worst;
}

TEST(CameraClockMapping, JitteryArrivalsGiveSmoothStampsAtTheMinimumLatency) {
  const ClockRun r = run_camera_clock(0.0, 900, -1, 7);
  // Once the 256-frame window is full its minimum latency is within 0.3 ms of the true 2 ms
  // (P(no sample in the lowest 0.3 ms of 6 ms among 256) = 0.95^256 ~ 2e-6); what is left is the
  // constant transport latency, which no host-side method can see, and the microsecond truncation.
  EXPECT_LT(max_abs_bias_error(r, 256, 900), 300'000);
  for (std::size_t i = 1; i < r.mapped.size(); ++i) ASSERT_GT(r.mapped[i], r.mapped[i - 1]) << i;
  // Arrival intervals jitter by ~2.4 ms (std of the difference of two 6 ms uniforms); mapped
  // intervals only by the offset estimate's rare steps.
  const double arrival_sd = interval_stddev(r.arrival, 256, 900),
               mapped_sd = interval_stddev(r.mapped, 256, 900);
  EXPECT_GT(arrival_sd, 2.0e6);
  EXPECT_LT(mapped_sd, 0.05e6);
  EXPECT_EQ(r.resets, 0u);
  RecordProperty("bias_error_max_ns", static_cast<int>(max_abs_bias_error(r, 256, 900)));
  RecordProperty("arrival_interval_sd_ns", static_cast<int>(arrival_sd));
  RecordProperty("mapped_interval_sd_ns", static_cast<int>(mapped_sd));
}

TEST(CameraClockMapping, ClockDriftOf100ppmStaysWithinTheWindowSpan) {
  // A slow device clock makes (arrival - device) grow, so the window's minimum is its oldest frame:
  // the stamp lags by at most drift x window span = 1e-4 x 256 / 30 s = 0.85 ms (+ 0.3 ms as
  // above). A fast one makes it shrink; the newest frames win and the error stays near the minimum
  // latency.
  for (const double ppm : {-100.0, 100.0}) {
    const ClockRun r = run_camera_clock(ppm, 1800, -1, 11);
    EXPECT_LT(max_abs_bias_error(r, 256, 1800), 1'150'000) << ppm << " ppm";
    RecordProperty(ppm < 0 ? "slow_bias_error_max_ns" : "fast_bias_error_max_ns",
                   static_cast<int>(max_abs_bias_error(r, 256, 1800)));
    for (std::size_t i = 1; i < r.mapped.size(); ++i)
      ASSERT_GT(r.mapped[i], r.mapped[i - 1]) << ppm << " ppm, " << i;
  }
  // Without the window (a min over all time) the lag would grow with the run: 1e-4 x 60 s = 6 ms.
  const ClockRun slow = run_camera_clock(-100.0, 1800, -1, 11);
  EXPECT_LT(slow.error[1799], kLatencyMin + 300'000);
  EXPECT_GT(slow.error[1799], kLatencyMin - 1'150'000);
}

TEST(CameraClockMapping, ADeviceRebootRestartsTheEstimateAndStampsKeepIncreasing) {
  const ClockRun r = run_camera_clock(0.0, 900, 450, 3);
  EXPECT_EQ(r.resets, 1u);
  for (std::size_t i = 1; i < r.mapped.size(); ++i) ASSERT_GT(r.mapped[i], r.mapped[i - 1]) << i;
  // Right after the reboot the estimate starts from one frame's latency (at most 8 ms) ...
  Timestamp worst_after = 0;
  for (std::size_t i = 450; i < 460; ++i) worst_after = std::max(worst_after, r.error[i]);
  EXPECT_LE(worst_after, kLatencyMin + kLatencyJitter + 1000);
  EXPECT_GE(r.error[450], kLatencyMin - 1000);
  // ... and is as good as before once the window has refilled.
  EXPECT_LT(max_abs_bias_error(r, 450 + 256, 900), 300'000);
  RecordProperty("worst_error_10_frames_after_reboot_ns", static_cast<int>(worst_after));
  RecordProperty("bias_error_max_after_refill_ns",
                 static_cast<int>(max_abs_bias_error(r, 450 + 256, 900)));
}

// ---------------------------------------------------------------- side-by-side on real images

TEST(SideBySideReplay, EurocFolderSplitsIntoTheOriginalLeftAndRightExactly) {
  const EurocPairs e;
  ASSERT_EQ(e.left.size(), 6u);
  const std::string dir = fresh_dir("sbs_euroc");
  for (std::size_t i = 0; i < e.left.size(); ++i) {
    cv::Mat sbs;
    cv::hconcat(e.left[i], e.right[i], sbs);
    ASSERT_TRUE(cv::imwrite(dir + "/" + e.stamps[i] + ".png", sbs));
  }
  struct Lines : LogSink {
    std::vector<std::string> lines;
    void log(LogLevel, std::string_view, std::string_view m) override { lines.emplace_back(m); }
  } log;
  CameraStreams cam = open_camera("sbs:" + dir, &log);
  ASSERT_TRUE(cam.stereo);
  EXPECT_FALSE(cam.color || cam.depth || cam.imu);
  EXPECT_EQ(cam.stereo_hz, 15.0);
  EXPECT_EQ(cam.stereo->frame_size(), cv::Size(752, 480));
  EXPECT_EQ(cam.stereo->describe(), "sbs:" + dir);
  ASSERT_EQ(log.lines.size(), 1u);
  EXPECT_NE(log.lines[0].find("as 752x480 stereo pairs"), std::string::npos) << log.lines[0];
  StreamFrame f;
  Timestamp last = 0;
  for (std::size_t i = 0; i < e.left.size(); ++i) {
    const Timestamp before = steady_now();
    ASSERT_EQ(cam.stereo->grab(f, 10ms), SourceStatus::Ok) << cam.stereo->last_error();
    EXPECT_EQ(cv::norm(f.image, e.left[i], cv::NORM_INF), 0.0) << "frame " << i;
    EXPECT_EQ(cv::norm(f.right, e.right[i], cv::NORM_INF), 0.0) << "frame " << i;
    EXPECT_EQ(f.sequence, i + 1);
    EXPECT_GE(f.stamp, before);  // stamped at capture on the steady clock
    EXPECT_GT(f.stamp, last);
    last = f.stamp;
  }
  EXPECT_EQ(cam.stereo->grab(f, 10ms), SourceStatus::Gone);
  EXPECT_NE(cam.stereo->last_error().find("end of the replay after 6 frames"), std::string::npos);
}

// Issue 14: wrong image types in the side-by-side replay. A 16-bit frame (a depth PNG) and a PNG
// whose header claims 100000x100000 px (OpenCV throws) are that frame's Error; the replay goes on.
TEST(SideBySideReplay, WrongTypesAndHugeHeadersAreFrameErrorsNotFatal) {
  const std::string dir = fresh_dir("sbs_types");
  const cv::Mat good(10, 16, CV_8UC1, cv::Scalar(7));
  ASSERT_TRUE(cv::imwrite(dir + "/0.png", good));
  ASSERT_TRUE(cv::imwrite(dir + "/1.png", cv::Mat(10, 16, CV_16UC1, cv::Scalar(1000))));
  {
    std::ofstream out(dir + "/2.png", std::ios::binary);
    const unsigned char hdr[] = {0x89, 'P', 'N',  'G',  '\r', '\n', 0x1a, '\n', 0,    0,
                                 0,    13,  'I',  'H',  'D',  'R',  0,    1,    0x86, 0xa0,
                                 0,    1,   0x86, 0xa0, 8,    0,    0,    0,    0};
    out.write(reinterpret_cast<const char*>(hdr), sizeof hdr);
    out << std::string(64, 'x');
  }
  ASSERT_TRUE(cv::imwrite(dir + "/3.png", good));
  CameraStreams cam = open_camera("sbs:" + dir + "?fps=0");
  ASSERT_TRUE(cam.stereo);
  StreamFrame f;
  ASSERT_EQ(cam.stereo->grab(f, 10ms), SourceStatus::Ok) << cam.stereo->last_error();
  EXPECT_EQ(cam.stereo->grab(f, 10ms), SourceStatus::Error);
  EXPECT_NE(cam.stereo->last_error().find("frame 2"), std::string::npos)
      << cam.stereo->last_error();
  EXPECT_EQ(cam.stereo->grab(f, 10ms), SourceStatus::Error);
  EXPECT_NE(cam.stereo->last_error().find("frame 3 cannot be read"), std::string::npos)
      << cam.stereo->last_error();
  ASSERT_EQ(cam.stereo->grab(f, 10ms), SourceStatus::Ok) << cam.stereo->last_error();
  EXPECT_EQ(cv::norm(f.image, good(cv::Rect(0, 0, 8, 10)), cv::NORM_INF), 0.0);
  EXPECT_EQ(cam.stereo->grab(f, 10ms), SourceStatus::Gone);
}

TEST(SideBySideReplay, MiddleburyColourPairIsConvertedToGreyPerEye) {
  const std::string teddy = std::string(TRAV_DATA_DIR) + "/stereo_middlebury/teddy/";
  const cv::Mat l = cv::imread(teddy + "im2.png"), r = cv::imread(teddy + "im6.png");
  ASSERT_FALSE(l.empty());
  const std::string dir = fresh_dir("sbs_teddy");
  cv::Mat sbs;
  cv::hconcat(l, r, sbs);
  cv::imwrite(dir + "/teddy.png", sbs);
  SideBySideReplaySource src({dir, 0.0});
  EXPECT_EQ(src.frames(), 1u);
  StreamFrame f;
  ASSERT_EQ(src.grab(f, 10ms), SourceStatus::Ok) << src.last_error();
  cv::Mat gl, gr;
  cv::cvtColor(l, gl, cv::COLOR_BGR2GRAY);
  cv::cvtColor(r, gr, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(f.image.type(), CV_8UC1);
  EXPECT_EQ(cv::norm(f.image, gl, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(f.right, gr, cv::NORM_INF), 0.0);
  // The two eyes really are different images (teddy's disparities reach 60 px).
  EXPECT_GT(cv::norm(gl, gr, cv::NORM_L1) / static_cast<double>(gl.total()), 10.0);
}

TEST(SideBySideReplay, MotionJpegVideoOfEurocPairsReplaysWithinCompressionError) {
  const EurocPairs e;
  const std::string path = fresh_dir("sbs_video") + "/euroc_sbs.avi";
  {
    // OpenCV's own MJPEG writer: always built in, no codec library needed.
    cv::VideoWriter w(path, cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 15.0,
                      cv::Size(2 * 752, 480), true);
    ASSERT_TRUE(w.isOpened());
    for (std::size_t i = 0; i < e.left.size(); ++i) {
      cv::Mat sbs, bgr;
      cv::hconcat(e.left[i], e.right[i], sbs);
      cv::cvtColor(sbs, bgr, cv::COLOR_GRAY2BGR);
      w.write(bgr);
    }
  }
  CameraStreams cam = open_camera("sbs:" + path);
  ASSERT_TRUE(cam.stereo);
  EXPECT_EQ(cam.stereo->frame_size(), cv::Size(752, 480));
  StreamFrame f;
  for (std::size_t i = 0; i < e.left.size(); ++i) {
    ASSERT_EQ(cam.stereo->grab(f, 10ms), SourceStatus::Ok) << cam.stereo->last_error();
    const double n = static_cast<double>(f.image.total());
    const double left_err = cv::norm(f.image, e.left[i], cv::NORM_L1) / n;
    const double right_err = cv::norm(f.right, e.right[i], cv::NORM_L1) / n;
    const double swapped = cv::norm(f.image, e.right[i], cv::NORM_L1) / n;
    // JPEG at OpenCV's default quality 95 keeps the mean error near 1 grey level; a swapped or
    // shifted split would cost the parallax between the eyes, several times more.
    EXPECT_LT(left_err, 2.0) << "frame " << i;
    EXPECT_LT(right_err, 2.0) << "frame " << i;
    EXPECT_GT(swapped, 3.0 * left_err) << "frame " << i;
    if (i == 0) {
      RecordProperty("left_mean_abs_error_milli_levels", static_cast<int>(1000 * left_err));
      RecordProperty("right_mean_abs_error_milli_levels", static_cast<int>(1000 * right_err));
      RecordProperty("swapped_mean_abs_error_milli_levels", static_cast<int>(1000 * swapped));
    }
  }
  EXPECT_EQ(cam.stereo->grab(f, 10ms), SourceStatus::Gone);
}

TEST(SideBySideReplay, BrokenAndMisSizedFilesAreErrorsAndTheReplayGoesOn) {
  const EurocPairs e;
  const std::string dir = fresh_dir("sbs_faults");
  cv::Mat sbs;
  cv::hconcat(e.left[0], e.right[0], sbs);
  cv::imwrite(dir + "/a.png", sbs);
  {
    std::ofstream broken(dir + "/b.png", std::ios::binary);
    broken << "not a png, a truncated transfer";
  }
  cv::Mat small;
  cv::resize(sbs, small, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  cv::imwrite(dir + "/c.png", small);  // a camera that changed mode mid-run
  cv::imwrite(dir + "/d.png", sbs);
  SideBySideReplaySource src({dir, 0.0});
  EXPECT_EQ(src.frames(), 4u);
  StreamFrame f;
  EXPECT_EQ(src.grab(f, 10ms), SourceStatus::Ok);
  EXPECT_EQ(src.grab(f, 10ms), SourceStatus::Error);
  EXPECT_NE(src.last_error().find("frame 2 cannot be read"), std::string::npos) << src.last_error();
  EXPECT_EQ(src.grab(f, 10ms), SourceStatus::Error);  // refused by the stream contract (size)
  EXPECT_NE(src.last_error().find("376x240"), std::string::npos) << src.last_error();
  ASSERT_EQ(src.grab(f, 10ms), SourceStatus::Ok) << src.last_error();
  EXPECT_EQ(cv::norm(f.right, e.right[0], cv::NORM_INF), 0.0);
  EXPECT_EQ(src.grab(f, 10ms), SourceStatus::Gone);
  EXPECT_EQ(src.rejected(), 1u);
}

TEST(SideBySideReplay, PacedReplayAnswersNotYetUntilTheNextFrameIsDue) {
  const EurocPairs e;
  const std::string dir = fresh_dir("sbs_paced");
  for (int i = 0; i < 2; ++i) {
    cv::Mat sbs;
    cv::hconcat(e.left[i], e.right[i], sbs);
    cv::imwrite(dir + "/" + std::to_string(i) + ".png", sbs);
  }
  // At 0.5 fps the second frame is due 2 s after the first; a 1 ms grab cannot reach it.
  SideBySideReplaySource src({dir, 0.5});
  StreamFrame f;
  ASSERT_EQ(src.grab(f, 1ms), SourceStatus::Ok);
  EXPECT_EQ(src.grab(f, 1ms), SourceStatus::NotYet);
  EXPECT_EQ(src.grab(f, 1ms), SourceStatus::NotYet);
  EXPECT_EQ(f.sequence, 1u);
}

// The UVC class itself, fed real frames through the same VideoCapture path the V4L2 device uses
// (CAP_IMAGES instead of CAP_V4L2): the bytes it splits are the camera's.
TEST(UvcStereoOnRealFrames, EurocPairsThroughVideoCaptureSplitExactly) {
  const EurocPairs e;
  const std::string dir = fresh_dir("uvc_euroc");
  for (std::size_t i = 0; i < e.left.size(); ++i) {
    cv::Mat sbs;
    cv::hconcat(e.left[i], e.right[i], sbs);
    char name[32];
    std::snprintf(name, sizeof name, "/f_%02zu.png", i);
    cv::imwrite(dir + name, sbs);
  }
  UvcStereoSource::Params p;
  p.device = dir + "/f_%02d.png";
  p.api = cv::CAP_IMAGES;
  p.width = 752;
  p.height = 480;
  UvcStereoSource cam(p);
  StreamFrame f;
  for (std::size_t i = 0; i < e.left.size(); ++i) {
    ASSERT_EQ(cam.grab(f, 10ms), SourceStatus::Ok) << cam.last_error();
    EXPECT_EQ(cv::norm(f.image, e.left[i], cv::NORM_INF), 0.0) << i;
    EXPECT_EQ(cv::norm(f.right, e.right[i], cv::NORM_INF), 0.0) << i;
  }
  EXPECT_EQ(cam.grab(f, 10ms), SourceStatus::Gone);
  // A camera that does not deliver the requested side-by-side size is refused at open.
  p.width = 640;
  try {
    UvcStereoSource wrong(p);
    FAIL() << "expected InputError";
  } catch (const InputError& ex) {
    EXPECT_NE(std::string(ex.what()).find("delivers 1504x480, expected a side-by-side 1280x480"),
              std::string::npos)
        << ex.what();
  }
}

// ---------------------------------------------------------------- into a SensorSet

TEST(CameraStreamsSet, MovesIntoFreeSlotsAndRefusesTakenOnes) {
  const EurocPairs e;
  const std::string dir = fresh_dir("sbs_set");
  cv::Mat sbs;
  cv::hconcat(e.left[0], e.right[0], sbs);
  cv::imwrite(dir + "/0.png", sbs);
  CameraStreams cam = open_camera("sbs:" + dir + "?fps=12.5");
  EXPECT_EQ(cam.stereo_hz, 12.5);
  SensorSync::Params sp = SensorSync::Params::stereo_only();
  sp.stereo.rate_hz = 0.0;
  cam.apply_rates(sp);
  EXPECT_EQ(sp.stereo.rate_hz, 12.5);
  EXPECT_EQ(sp.imu.rate_hz,
            SensorSync::Params::stereo_only().imu.rate_hz);  // no IMU here: untouched
  SensorSet set;
  cam.move_into(set);
  ASSERT_TRUE(set.stereo);
  EXPECT_FALSE(cam.stereo);
  CameraStreams second = open_camera("sbs:" + dir);
  try {
    second.move_into(set);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& ex) {
    EXPECT_NE(std::string(ex.what()).find("already has a stereo stream"), std::string::npos)
        << ex.what();
  }
  EXPECT_TRUE(second.stereo);  // nothing was moved
}

TEST(CameraSource, ReplayedEurocPairsBecomeFrameSetsThroughSensorSync) {
  const EurocPairs e;
  const std::string dir = fresh_dir("sbs_source");
  for (std::size_t i = 0; i < e.left.size(); ++i) {
    cv::Mat sbs;
    cv::hconcat(e.left[i], e.right[i], sbs);
    cv::imwrite(dir + "/" + e.stamps[i] + ".png", sbs);
  }
  // Structure-mode policy asked for, but the camera only has a stereo pair: colour and depth are
  // switched off, the stereo stream takes the replay's rate, no IMU was given.
  std::unique_ptr<FrameSetSource> src =
      open_camera_source("sbs:" + dir + "?fps=20", Calibration{}, SensorSync::Params::structure());
  EXPECT_EQ(src->describe(), "sync:sbs:" + dir);
  FrameSet fs;
  std::size_t n = 0;
  Timestamp last = 0;
  for (int i = 0; i < 200 && n <= e.left.size(); ++i) {
    const FrameSetSource::Grab g = src->grab(fs);
    if (g == FrameSetSource::Grab::End) break;
    ASSERT_EQ(g, FrameSetSource::Grab::Ok) << fs.error;
    ASSERT_LT(n, e.left.size());
    EXPECT_EQ(cv::norm(fs.ir_left, e.left[n], cv::NORM_INF), 0.0) << n;
    EXPECT_EQ(cv::norm(fs.ir_right, e.right[n], cv::NORM_INF), 0.0) << n;
    EXPECT_TRUE(fs.color.empty());
    EXPECT_TRUE(fs.imu.empty());
    EXPECT_GT(fs.stamp, last);
    last = fs.stamp;
    ++n;
  }
  EXPECT_EQ(n, e.left.size());
  EXPECT_EQ(src->grab(fs), FrameSetSource::Grab::End);

  // An external IMU needs a rate in the policy.
  SensorSync::Params no_rate = SensorSync::Params::stereo_only();
  no_rate.imu.rate_hz = 0.0;
  try {
    open_camera_source("sbs:" + dir, Calibration{}, no_rate,
                       std::make_unique<MemoryImuSource>(std::vector<ImuSample>{}));
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& ex) {
    EXPECT_NE(std::string(ex.what()).find("imu.rate_hz is 0"), std::string::npos) << ex.what();
  }
}

}  // namespace
}  // namespace trav::hw
