// LiveRecorder on its own: frames offered faster than the disk can take them are dropped, counted
// and listed in dropped.txt, offer() never waits for the writer, and what was written reads back
// as a normal recording (rec:DIR) with exactly the frames that were not dropped.
#include "traversable/live_recorder.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <unistd.h>

#include "sanitizer_build.hpp"
#include "traversable/errors.hpp"
#include "traversable/recording.hpp"
#include "traversable/simulator.hpp"

namespace {

namespace fs = std::filesystem;
using trav::Timestamp;

fs::path fresh_dir(const std::string& name) {
  // Per process too (two builds' suites may run at once on one machine).
  const fs::path d =
      fs::temp_directory_path() / ("trav_live_recorder_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

// Lines of a list file that are not comments.
std::vector<std::string> data_lines(const fs::path& file) {
  std::vector<std::string> out;
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] != '#') out.push_back(line);
  }
  return out;
}

// Stamps in ns from the first column ("<s>.<9 digits>"), exactly.
Timestamp parse_stamp(const std::string& s) {
  const std::size_t dot = s.find('.');
  const long long sec = std::stoll(s.substr(0, dot));
  std::string frac = dot == std::string::npos ? "" : s.substr(dot + 1, s.find(' ') - dot - 1);
  frac.resize(9, '0');
  return static_cast<Timestamp>(sec) * trav::kNanosPerSecond + std::stoll(frac);
}

class LiveRecorderTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    trav::SimOptions o;
    o.frames = 3;
    trav::SimSource sim("office", o);
    calib_ = sim.calibration();
    trav::FrameSet f;
    ASSERT_EQ(sim.grab(f), trav::FrameSetSource::Grab::Ok);
    color_ = f.color.clone();
    depth_ = f.depth.clone();
  }

  // Frame i of a 30 fps stream starting at 1000 s, with 6 IMU samples.
  static trav::FrameSet frame(int i) {
    trav::FrameSet f;
    f.index = static_cast<std::size_t>(i);
    f.stamp = 1000 * trav::kNanosPerSecond + static_cast<Timestamp>(i) * 33'333'333;
    f.color = color_;
    f.depth = depth_;
    for (int k = 5; k >= 0; --k) {
      trav::ImuSample s;
      s.stamp = f.stamp - k * 5'000'000;
      s.accel = Eigen::Vector3f(0.0f, -9.81f, 0.1f * static_cast<float>(i));
      f.imu.push_back(s);
    }
    return f;
  }

  static trav::Calibration calib_;
  static cv::Mat color_, depth_;
};

trav::Calibration LiveRecorderTest::calib_;
cv::Mat LiveRecorderTest::color_, LiveRecorderTest::depth_;

TEST_F(LiveRecorderTest, KeepsUpWhenFramesComeAtTheirRateAndReadsBack) {
  const fs::path dir = fresh_dir("paced");
  trav::LiveRecorder::Params p;
  trav::LiveRecorder rec(dir.string(), calib_, p);
  rec.start();
  const int n = 20;
  for (int i = 0; i < n; ++i) {
    rec.offer(frame(i));
    // Wait until the writer took it (at most 2 s): a writer that keeps up never drops.
    const auto t0 = std::chrono::steady_clock::now();
    while (rec.stats().written < static_cast<std::uint64_t>(i + 1) &&
           std::chrono::steady_clock::now() - t0 < std::chrono::seconds(2)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }
  rec.finish();
  const trav::LiveRecorder::Stats s = rec.stats();
  EXPECT_EQ(s.offered, 20u);
  EXPECT_EQ(s.written, 20u);
  EXPECT_EQ(s.dropped, 0u);
  EXPECT_TRUE(s.error.empty()) << s.error;
  EXPECT_TRUE(data_lines(dir / "dropped.txt").empty());
  trav::RecordingSource src(dir.string());
  ASSERT_EQ(src.size().value_or(0), 20u);
  trav::FrameSet back;
  for (int i = 0; i < n; ++i) {
    ASSERT_EQ(src.grab(back), trav::FrameSetSource::Grab::Ok) << i;
    EXPECT_EQ(back.stamp, frame(i).stamp);
    EXPECT_EQ(cv::norm(back.color, color_, cv::NORM_INF), 0.0) << "colour is lossless";
  }
  fs::remove_all(dir);
}

TEST_F(LiveRecorderTest, DiskThatCannotKeepUpDropsFramesExplicitlyAndNeverBlocksTheCaller) {
  const fs::path dir = fresh_dir("flood");
  trav::LiveRecorder::Params p;
  p.queue_capacity = 4;
  p.writer.sync_every_frames = 1;  // the slowest writer: a flush per frame,
  p.writer.png_compression = 1;    // and zlib (the level-0 default writes in ~1.5 ms a frame)
  trav::LiveRecorder rec(dir.string(), calib_, p);
  rec.start();
  // 60 frames offered back to back: each write costs >= 20 ms of CPU (PNG) plus a flush, each
  // offer a ~1 ms copy, so most cannot fit in a 4-frame queue.
  const int n = 60;
  std::vector<trav::FrameSet> frames;
  for (int i = 0; i < n; ++i) frames.push_back(frame(i));
  double worst_ms = 0.0;
  const auto t0 = std::chrono::steady_clock::now();
  for (const trav::FrameSet& f : frames) {
    const auto a = std::chrono::steady_clock::now();
    rec.offer(f);
    worst_ms = std::max(
        worst_ms,
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
  }
  const double offer_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  rec.finish();
  const double total_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const trav::LiveRecorder::Stats s = rec.stats();
  std::printf(
      "[flood] offered %llu, written %llu, dropped %llu, max queued %zu; offering took "
      "%.1f ms (worst offer %.2f ms), writing until finish %.1f ms\n",
      static_cast<unsigned long long>(s.offered), static_cast<unsigned long long>(s.written),
      static_cast<unsigned long long>(s.dropped), s.max_queued, offer_ms, worst_ms, total_ms);
  EXPECT_EQ(s.offered, 60u);
  EXPECT_EQ(s.written + s.dropped, 60u) << "every frame is either recorded or counted as dropped";
  EXPECT_GE(s.dropped, 30u);
  EXPECT_GE(s.written, 4u) << "at least the queue's worth is recorded";
  EXPECT_LE(s.max_queued, 4u);
  // Offering all 60 took a fraction of the time the writer needed for the frames it kept: the
  // caller never waited for the disk (a blocking offer would take >= written x 20 ms). A ratio of
  // CPU costs, so release builds only: under ThreadSanitizer the offer's 1.5 MB copy is an
  // instrumented memcpy (shadow memory updated per byte) while the writer's PNG encoding runs in
  // uninstrumented zlib, and offering measured 2651 ms against 3872 ms of writing (no report, no
  // blocking: the worst single offer waited for a core on a loaded machine, not for the writer).
  if (!trav::test::kSanitizerBuild) {
    EXPECT_LT(offer_ms, 0.5 * total_ms);
  }
  // dropped.txt lists exactly the stamps that are missing from the recording.
  const std::vector<std::string> dropped = data_lines(dir / "dropped.txt");
  ASSERT_EQ(dropped.size(), s.dropped);
  std::set<Timestamp> dropped_stamps;
  for (const std::string& l : dropped) {
    EXPECT_NE(l.find("queue_full"), std::string::npos) << l;
    dropped_stamps.insert(parse_stamp(l));
  }
  std::set<Timestamp> recorded;
  for (const std::string& l : data_lines(dir / "rgb.txt")) recorded.insert(parse_stamp(l));
  EXPECT_EQ(recorded.size(), s.written);
  for (const trav::FrameSet& f : frames) {
    EXPECT_NE(dropped_stamps.count(f.stamp) == 1, recorded.count(f.stamp) == 1)
        << "frame " << f.index << " must be in exactly one of rgb.txt and dropped.txt";
  }
  // The summary line says it in words too.
  std::ifstream in(dir / "dropped.txt");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("# end: " + std::to_string(s.written) + " frames recorded, " +
                      std::to_string(s.dropped) + " dropped, of 60 offered"),
            std::string::npos)
      << text;
  trav::RecordingSource src(dir.string());
  EXPECT_EQ(src.size().value_or(0), s.written);
  fs::remove_all(dir);
}

// Issue 14: a live --record under load lost frame sets the sync could not complete and said so only
// as a count on stdout. The runner passes each one's stamp on (Driver's Unmatched event).
TEST_F(LiveRecorderTest, FramesTheSyncCouldNotCompleteAreListedInDroppedTxt) {
  const fs::path dir = fresh_dir("unmatched");
  {
    trav::LiveRecorder rec(dir.string(), calib_, {});
    rec.start();
    rec.offer(frame(0));
    rec.note_unmatched(frame(1).stamp);
    rec.offer(frame(2));
    rec.note_lost(frame(4).stamp, false);  // pushed out of a full sync ring
    rec.note_lost(frame(5).stamp, true);   // refused by the sync as late
    rec.finish();
    rec.note_unmatched(frame(3).stamp);  // after finish: counted, not listed (the file is closed)
    EXPECT_EQ(rec.stats().written, 2u);
    EXPECT_EQ(rec.stats().unmatched, 2u);
    EXPECT_EQ(rec.stats().lost, 2u);
  }
  const std::vector<std::string> listed = data_lines(dir / "dropped.txt");
  ASSERT_EQ(listed.size(), 3u);
  EXPECT_EQ(listed[0], "1000.033333333 unmatched");
  EXPECT_EQ(listed[1], "1000.133333332 sync_ring_full");
  EXPECT_EQ(listed[2], "1000.166666665 late");
  std::ifstream in(dir / "dropped.txt");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("# end: 2 frames recorded, 0 dropped, of 2 offered; also listed: 1 unmatched "
                      "by the sync, 0 with a frame error, 2 lost before the sync decided"),
            std::string::npos)
      << text;
}

TEST_F(LiveRecorderTest, FramesWithAnErrorAreNotRecordedAndBadParamsAreRefused) {
  const fs::path dir = fresh_dir("errors");
  {
    trav::LiveRecorder rec(dir.string(), calib_, {});
    rec.start();
    trav::FrameSet bad = frame(0);
    bad.error = "sensor glitch";
    rec.offer(bad);
    rec.offer(frame(1));
    rec.finish();
    rec.finish();  // idempotent
    EXPECT_EQ(rec.stats().rejected, 1u);
    EXPECT_EQ(rec.stats().written, 1u);
    rec.offer(frame(2));  // after finish: dropped, counted
    EXPECT_EQ(rec.stats().dropped, 1u);
  }
  // Issue 14: the frame with an error is listed in dropped.txt with its reason, like any frame
  // captured and not recorded.
  const std::vector<std::string> listed = data_lines(dir / "dropped.txt");
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_EQ(listed[0], "1000.000000000 frame_error");
  trav::LiveRecorder::Params p;
  p.queue_capacity = 0;
  p.writer.png_compression = 12;
  const auto problems = p.validate();
  ASSERT_EQ(problems.size(), 2u);
  EXPECT_NE(problems[0].find("LiveRecorder::Params::queue_capacity = 0"), std::string::npos);
  EXPECT_THROW(trav::LiveRecorder(fresh_dir("bad").string(), calib_, p), trav::ConfigError);
  // A folder that already holds a recording is refused (RecordingWriter's rule).
  EXPECT_THROW(trav::LiveRecorder(dir.string(), calib_, {}), trav::InputError);
  fs::remove_all(dir);
}

}  // namespace
