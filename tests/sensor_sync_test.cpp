// SensorSync with synthetic streams at the paper's rates (Sound of Vision: stereo 15 fps, depth
// 30 fps, IMU 100-400 Hz), with jitter, drops, duplicates, reordering, clock steps and stalls.
#include "traversable/sensor_sync.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr Timestamp kMs = 1'000'000;
constexpr Timestamp kT0 = 1000 * kNanosPerSecond;  // a steady-clock-like origin

// Frames carry their own tag in every pixel so a test can tell which frame came out.
StreamFrame make_frame(StreamId id, Timestamp t, int tag) {
  StreamFrame f;
  f.stamp = t;
  switch (id) {
    case StreamId::Color:
      f.image = cv::Mat(3, 4, CV_8UC3, cv::Scalar::all(tag % 256));
      break;
    case StreamId::Depth:
      f.image = cv::Mat(3, 4, CV_32FC1, cv::Scalar(static_cast<double>(tag)));
      break;
    case StreamId::Stereo:
      f.image = cv::Mat(3, 4, CV_8UC1, cv::Scalar(tag % 256));
      f.right = cv::Mat(3, 4, CV_8UC1, cv::Scalar((tag + 1) % 256));
      break;
    case StreamId::Imu:
      break;
  }
  return f;
}

ImuSample make_imu(Timestamp t) {
  ImuSample s;
  s.stamp = t;
  s.accel = Eigen::Vector3f(0.f, 0.f, kGravity);
  return s;
}

// One sample of any stream, for feeding in a chosen order.
struct Item {
  StreamId id;
  Timestamp stamp;
  int tag;
};

struct Out {
  SensorSync::Answer answer;
  Timestamp stamp, depth_stamp, stereo_stamp;
  int color_tag = -1;
  float depth_value = -1.f;
  std::vector<Timestamp> imu;
  std::string error;
  std::size_t period_count = 0;
  std::array<Timestamp, DepthPeriod::kMax> period_stamp{};
};

void drain(SensorSync& sync, std::vector<Out>& outs, FrameSet& fs) {
  for (;;) {
    DepthPeriod period;
    const SensorSync::Answer a = sync.pop(fs, &period);
    if (a == SensorSync::Answer::NotYet) return;
    if (a == SensorSync::Answer::Never && sync.finished() && fs.stamp_str.empty()) return;
    Out o;
    o.answer = a;
    o.stamp = fs.stamp;
    o.error = fs.error;
    if (a == SensorSync::Answer::Ready) {
      o.depth_stamp = fs.depth_stamp;
      o.stereo_stamp = fs.stereo_stamp;
      if (!fs.color.empty()) o.color_tag = fs.color.at<cv::Vec3b>(0, 0)[0];
      if (!fs.depth.empty()) o.depth_value = fs.depth.at<float>(0, 0);
      for (const ImuSample& m : fs.imu) o.imu.push_back(m.stamp);
      o.period_count = period.count;
      o.period_stamp = period.stamp;
    }
    outs.push_back(o);
    if (sync.finished()) return;
  }
}

// Pushes `items` in the given order, popping after each push, then marks every stream gone.
std::vector<Out> run(SensorSync& sync, const std::vector<Item>& items, bool end = true) {
  std::vector<Out> outs;
  FrameSet fs;
  for (const Item& it : items) {
    if (it.id == StreamId::Imu) {
      sync.push(make_imu(it.stamp));
    } else {
      sync.push(it.id, make_frame(it.id, it.stamp, it.tag));
    }
    drain(sync, outs, fs);
  }
  if (end) {
    for (std::size_t i = 0; i < kStreamCount; ++i) sync.mark_gone(static_cast<StreamId>(i));
    drain(sync, outs, fs);
  }
  return outs;
}

void add_stream(std::vector<Item>& items, StreamId id, double hz, Timestamp offset, int n,
                const std::vector<Timestamp>& jitter = {}) {
  const Timestamp p = static_cast<Timestamp>(std::llround(1e9 / hz));
  for (int i = 0; i < n; ++i) {
    const Timestamp j = jitter.empty() ? 0 : jitter[static_cast<std::size_t>(i) % jitter.size()];
    items.push_back({id, kT0 + offset + i * p + j, i});
  }
}

void sort_by_stamp(std::vector<Item>& items) {
  std::stable_sort(items.begin(), items.end(),
                   [](const Item& a, const Item& b) { return a.stamp < b.stamp; });
}

std::size_t count(const std::vector<Out>& outs, SensorSync::Answer a) {
  return static_cast<std::size_t>(
      std::count_if(outs.begin(), outs.end(), [&](const Out& o) { return o.answer == a; }));
}

TEST(SensorSync, StructureModeMatchesEveryColourFrameWithItsDepthAndImuPeriod) {
  SensorSync sync(SensorSync::Params::structure());
  EXPECT_EQ(sync.reference(), StreamId::Color);
  std::vector<Item> items;
  add_stream(items, StreamId::Color, 30, 0, 60);
  add_stream(items, StreamId::Depth, 30, 3 * kMs, 60);  // depth 3 ms after colour
  add_stream(items, StreamId::Imu, 100, 1 * kMs, 200);
  sort_by_stamp(items);
  const std::vector<Out> outs = run(sync, items);
  ASSERT_EQ(outs.size(), 60u);
  const Timestamp p = 33'333'333;
  std::size_t imu_total = 0;
  for (std::size_t i = 0; i < outs.size(); ++i) {
    const Out& o = outs[i];
    ASSERT_EQ(o.answer, SensorSync::Answer::Ready) << i << ": " << o.error;
    EXPECT_EQ(o.stamp, kT0 + static_cast<Timestamp>(i) * p);
    EXPECT_EQ(o.depth_stamp, o.stamp + 3 * kMs);
    EXPECT_EQ(o.color_tag, static_cast<int>(i));
    EXPECT_FLOAT_EQ(o.depth_value, static_cast<float>(i));
    // The IMU window is (previous colour stamp, this stamp]: every sample in it, none outside.
    const Timestamp lo = i == 0 ? o.stamp - 2 * p : outs[i - 1].stamp;
    std::size_t expected = 0;
    for (int k = 0; k < 200; ++k) {
      const Timestamp s = kT0 + 1 * kMs + k * 10 * kMs;
      if (s > lo && s <= o.stamp) ++expected;
    }
    EXPECT_EQ(o.imu.size(), expected) << i;
    for (Timestamp s : o.imu) {
      EXPECT_GT(s, lo);
      EXPECT_LE(s, o.stamp);
    }
    if (i > 0) {
      EXPECT_GE(o.imu.size(), 3u);
      EXPECT_LE(o.imu.size(), 4u);
    }
    imu_total += o.imu.size();
  }
  // 100 Hz from +1 ms to the last frame (59 P = 1966.7 ms): samples 0..196; the first window
  // (t0 - 2P, t0] is empty because the IMU starts 1 ms after the first colour frame.
  EXPECT_EQ(imu_total, 197u);
  const StreamHealth h = sync.health(StreamId::Depth);
  EXPECT_NEAR(h.rate_hz, 30.0, 0.01);
  EXPECT_EQ(h.missed, 0u);
  EXPECT_EQ(h.received, 60u);
}

// How much data time passes between a colour frame's stamp and its answer, feeding every stream in
// stamp order: the wait is for the IMU to pass t + one IMU period (the reorder slack), unless the
// matching depth frame comes before the colour frame, when the next depth frame must show that
// nothing nearer is coming.
std::vector<Timestamp> decision_delays(Timestamp depth_offset, bool close_on_reach = true) {
  SensorSync::Params params = SensorSync::Params::structure();
  params.close_on_reach = close_on_reach;
  SensorSync sync(params);
  std::vector<Item> items;
  add_stream(items, StreamId::Color, 30, 0, 30);
  add_stream(items, StreamId::Depth, 30, depth_offset, 30);
  add_stream(items, StreamId::Imu, 100, 0, 100);
  sort_by_stamp(items);
  std::vector<Timestamp> delays;
  std::vector<Out> outs;
  FrameSet fs;
  for (const Item& it : items) {
    if (it.id == StreamId::Imu) {
      sync.push(make_imu(it.stamp));
    } else {
      sync.push(it.id, make_frame(it.id, it.stamp, it.tag));
    }
    const std::size_t before = outs.size();
    drain(sync, outs, fs);
    for (std::size_t i = before; i < outs.size(); ++i) delays.push_back(it.stamp - outs[i].stamp);
  }
  return delays;
}

TEST(SensorSync, AnswersComeOneImuPeriodAfterTheFrameNotAFramePeriod) {
  const std::vector<Timestamp> after = decision_delays(1 * kMs);  // depth 1 ms after colour
  ASSERT_EQ(after.size(), 30u);  // IMU runs to 990 ms, past the last frame (967 ms) + 10 ms
  for (Timestamp d : after) {
    EXPECT_GE(d, 10 * kMs);
    EXPECT_LE(d, 20 * kMs);  // the first IMU sample at or past t + 10 ms
  }
  const std::vector<Timestamp> before = decision_delays(-2 * kMs);  // depth 2 ms before colour
  ASSERT_GE(before.size(), 28u);
  for (Timestamp d : before)
    EXPECT_NEAR(static_cast<double>(d), 31.333e6, 0.01e6);  // next depth frame
  // The conservative rule waits for the next depth frame even when depth follows colour, and gives
  // the same answers.
  const std::vector<Timestamp> late = decision_delays(1 * kMs, false);
  ASSERT_GE(late.size(), 29u);
  for (Timestamp d : late) EXPECT_NEAR(static_cast<double>(d), 34.333e6, 0.01e6);
}

TEST(SensorSync, JitterWithinAQuarterPeriodIsToleratedBeyondItIsNever) {
  SensorSync::Params params = SensorSync::Params::structure();
  params.imu.rate_hz = 0.0;
  SensorSync sync(params);
  // Depth jitter cycles through +-20 % of a period (inside the tolerance) except frames 7 and 17,
  // which are 30 % late (outside it).
  std::vector<Timestamp> jitter(20, 0);
  for (std::size_t i = 0; i < jitter.size(); ++i)
    jitter[i] = (i % 2 == 0 ? 1 : -1) * 6'666'666;  // 20 %
  jitter[7] = 10'000'000;                           // 30 %
  jitter[17] = 10'000'000;
  std::vector<Item> items;
  add_stream(items, StreamId::Color, 30, 0, 20);
  add_stream(items, StreamId::Depth, 30, 0, 20, jitter);
  sort_by_stamp(items);
  const std::vector<Out> outs = run(sync, items);
  ASSERT_EQ(outs.size(), 20u);
  for (std::size_t i = 0; i < outs.size(); ++i) {
    if (i == 7 || i == 17) {
      EXPECT_EQ(outs[i].answer, SensorSync::Answer::Never) << i;
      EXPECT_NE(outs[i].error.find("no depth frame within"), std::string::npos) << outs[i].error;
    } else {
      ASSERT_EQ(outs[i].answer, SensorSync::Answer::Ready) << i << ": " << outs[i].error;
      EXPECT_FLOAT_EQ(outs[i].depth_value, static_cast<float>(i));
    }
  }
  const StreamHealth h = sync.health(StreamId::Depth);
  // Alternating +-20 % offsets make intervals of P +- 40 %, the worst jitter; the 30 % frames sit
  // after a +20 % one and before one, so they add intervals of only +-10 %.
  EXPECT_NEAR(h.worst_jitter, 0.4, 1e-3);
  EXPECT_EQ(h.unmatched, 2u);
}

TEST(SensorSync, DualModeTakesTheTwoDepthFramesOfTheStereoPeriod) {
  SensorSync sync(SensorSync::Params::dual());
  EXPECT_EQ(sync.reference(), StreamId::Stereo);
  std::vector<Item> items;
  add_stream(items, StreamId::Stereo, 15, 0, 30);
  add_stream(items, StreamId::Depth, 30, 2 * kMs, 60, {0, 4 * kMs, -3 * kMs});
  add_stream(items, StreamId::Imu, 200, 0, 400);
  sort_by_stamp(items);
  const std::vector<Out> outs = run(sync, items);
  ASSERT_EQ(outs.size(), 30u);
  const Timestamp pd = 33'333'333;
  for (std::size_t i = 0; i < outs.size(); ++i) {
    const Out& o = outs[i];
    ASSERT_EQ(o.answer, SensorSync::Answer::Ready) << i << ": " << o.error;
    EXPECT_EQ(o.stereo_stamp, o.stamp);
    // Slot 0: the depth frame nearest the stereo stamp (frame 2i); slot 1: the one a depth period
    // earlier (frame 2i - 1), absent for the very first stereo frame.
    EXPECT_FLOAT_EQ(o.depth_value, static_cast<float>(2 * i));
    EXPECT_LE(std::abs(o.depth_stamp - o.stamp), pd / 4);
    if (i == 0) {
      EXPECT_EQ(o.period_count, 0u);
    } else {
      ASSERT_EQ(o.period_count, 1u) << i;
      EXPECT_LE(std::abs(o.period_stamp[0] - (o.stamp - pd)), pd / 4);
    }
    if (i > 0) {
      EXPECT_EQ(o.imu.size(), 13u + (i % 3 == 0 ? 1u : 0u)) << i;  // 200 Hz x 66.7 ms
    }
  }
}

TEST(SensorSync, DroppedDepthFramesAreNeverWhenRequiredAndEmptyWhenOptional) {
  for (bool required : {true, false}) {
    SensorSync::Params params = SensorSync::Params::structure();
    params.imu.rate_hz = 0.0;
    params.depth.required = required;
    SensorSync sync(params);
    std::vector<Item> items;
    add_stream(items, StreamId::Color, 30, 0, 30);
    std::vector<Item> depth;
    add_stream(depth, StreamId::Depth, 30, 1 * kMs, 30);
    for (const Item& d : depth) {
      if (d.tag % 5 != 3) items.push_back(d);  // drop 6 of 30
    }
    sort_by_stamp(items);
    const std::vector<Out> outs = run(sync, items);
    ASSERT_EQ(outs.size(), 30u);
    for (std::size_t i = 0; i < outs.size(); ++i) {
      if (i % 5 == 3) {
        if (required) {
          EXPECT_EQ(outs[i].answer, SensorSync::Answer::Never) << i;
        } else {
          ASSERT_EQ(outs[i].answer, SensorSync::Answer::Ready) << i;
          EXPECT_EQ(outs[i].depth_value, -1.f) << "no depth image expected";
        }
      } else {
        ASSERT_EQ(outs[i].answer, SensorSync::Answer::Ready) << i;
        EXPECT_FLOAT_EQ(outs[i].depth_value, static_cast<float>(i));
      }
    }
    EXPECT_EQ(sync.health(StreamId::Depth).missed, 6u);
    EXPECT_EQ(count(outs, SensorSync::Answer::Never), required ? 6u : 0u);
  }
}

TEST(SensorSync, DuplicatesAreRefusedAndCounted) {
  SensorSync::Params params = SensorSync::Params::structure();
  SensorSync sync(params);
  EXPECT_EQ(sync.push(StreamId::Depth, make_frame(StreamId::Depth, kT0, 1)),
            SensorSync::PushResult::Accepted);
  EXPECT_EQ(sync.push(StreamId::Depth, make_frame(StreamId::Depth, kT0, 1)),
            SensorSync::PushResult::Duplicate);
  EXPECT_EQ(sync.push(make_imu(kT0)), SensorSync::PushResult::Accepted);
  EXPECT_EQ(sync.push(make_imu(kT0)), SensorSync::PushResult::Duplicate);
  EXPECT_EQ(sync.push(StreamId::Stereo, make_frame(StreamId::Stereo, kT0, 1)),
            SensorSync::PushResult::Disabled);
  EXPECT_EQ(sync.health(StreamId::Depth).duplicates, 1u);
  EXPECT_EQ(sync.health(StreamId::Imu).duplicates, 1u);
  EXPECT_EQ(sync.held(StreamId::Depth), 1u);
}

TEST(SensorSync, ReorderedSamplesGiveTheSameFrameSetsAsInOrderOnes) {
  std::vector<Item> items;
  add_stream(items, StreamId::Color, 30, 0, 40);
  add_stream(items, StreamId::Depth, 30, 2 * kMs, 40);
  add_stream(items, StreamId::Imu, 400, 0, 540);
  sort_by_stamp(items);
  std::vector<Item> shuffled = items;
  // Swap IMU samples pairwise (the 1st with the 2nd, the 3rd with the 4th, ...), each pair with
  // probability 1/2: every swapped sample arrives one place out of order.
  std::mt19937 rng(7);
  std::vector<std::size_t> imu_at;
  for (std::size_t i = 0; i < shuffled.size(); ++i) {
    if (shuffled[i].id == StreamId::Imu) imu_at.push_back(i);
  }
  for (std::size_t m = 0; m + 1 < imu_at.size(); m += 2) {
    if (rng() % 2 == 0) std::swap(shuffled[imu_at[m]], shuffled[imu_at[m + 1]]);
  }
  SensorSync a(SensorSync::Params::structure());
  SensorSync b(SensorSync::Params::structure());
  const std::vector<Out> in_order = run(a, items);
  const std::vector<Out> reordered = run(b, shuffled);
  ASSERT_EQ(in_order.size(), reordered.size());
  std::size_t differing_positions = 0;
  for (std::size_t i = 0; i < items.size(); ++i)
    differing_positions += items[i].stamp != shuffled[i].stamp;
  EXPECT_GT(differing_positions, 100u) << "the shuffle must actually reorder";
  for (std::size_t i = 0; i < in_order.size(); ++i) {
    EXPECT_EQ(in_order[i].answer, reordered[i].answer);
    EXPECT_EQ(in_order[i].imu, reordered[i].imu) << i;
    EXPECT_EQ(in_order[i].depth_stamp, reordered[i].depth_stamp);
  }
  EXPECT_EQ(b.health(StreamId::Imu).late, 0u);
  // Without the reorder slack the IMU window closes on the first sample at or past t, so a
  // neighbour swapped behind it arrives late: the slack is what makes reordering harmless.
  // (Colour + IMU only, so that no depth frame delays the decision past the swapped pair.)
  SensorSync::Params no_slack = SensorSync::Params::structure();
  no_slack.depth.rate_hz = 0.0;
  no_slack.imu_reorder_periods = 0.0;
  std::vector<Item> no_depth;
  for (const Item& it : shuffled) {
    if (it.id != StreamId::Depth) no_depth.push_back(it);
  }
  SensorSync c(no_slack);
  run(c, no_depth);
  EXPECT_GT(c.health(StreamId::Imu).late, 0u);
  SensorSync::Params with_slack = no_slack;
  with_slack.imu_reorder_periods = 1.0;
  SensorSync d(with_slack);
  run(d, no_depth);
  EXPECT_EQ(d.health(StreamId::Imu).late, 0u);
}

TEST(SensorSync, SamplesForAnAlreadyAnsweredPeriodAreLate) {
  SensorSync sync(SensorSync::Params::structure());
  std::vector<Item> items;
  add_stream(items, StreamId::Color, 30, 0, 3);
  add_stream(items, StreamId::Depth, 30, 0, 3);
  add_stream(items, StreamId::Imu, 100, 1 * kMs, 10);
  sort_by_stamp(items);
  const std::vector<Out> outs = run(sync, items, false);
  ASSERT_GE(outs.size(), 1u);
  EXPECT_EQ(sync.push(make_imu(kT0 - 5 * kMs)), SensorSync::PushResult::Late);
  EXPECT_EQ(sync.push(StreamId::Color, make_frame(StreamId::Color, kT0 - kMs, 9)),
            SensorSync::PushResult::Late);
  EXPECT_EQ(sync.health(StreamId::Imu).late, 1u);
  EXPECT_EQ(sync.health(StreamId::Color).late, 1u);
}

TEST(SensorSync, ClockStepBackwardsRestartsOrderingAndForwardBoundsTheImuWindow) {
  SensorSync sync(SensorSync::Params::structure());
  std::vector<Item> first, second, third;
  add_stream(first, StreamId::Color, 30, 0, 30);
  add_stream(first, StreamId::Depth, 30, 1 * kMs, 30);
  add_stream(first, StreamId::Imu, 100, 0, 100);
  // All clocks step back by 10 s (a restarted host clock), then forward by 5 s.
  add_stream(second, StreamId::Color, 30, -10 * kNanosPerSecond, 30);
  add_stream(second, StreamId::Depth, 30, -10 * kNanosPerSecond + kMs, 30);
  add_stream(second, StreamId::Imu, 100, -10 * kNanosPerSecond, 100);
  add_stream(third, StreamId::Color, 30, -5 * kNanosPerSecond, 30);
  add_stream(third, StreamId::Depth, 30, -5 * kNanosPerSecond + kMs, 30);
  add_stream(third, StreamId::Imu, 100, -5 * kNanosPerSecond, 100);
  sort_by_stamp(first);
  sort_by_stamp(second);
  sort_by_stamp(third);
  std::vector<Item> all = first;
  all.insert(all.end(), second.begin(), second.end());
  all.insert(all.end(), third.begin(), third.end());
  const std::vector<Out> outs = run(sync, all);
  // Colour frames still pending when the colour clock stepped back are discarded and counted.
  ASSERT_EQ(outs.size() + sync.health(StreamId::Color).flushed, 90u);
  EXPECT_LE(sync.health(StreamId::Color).flushed, 2u);
  // A step costs at most the frames decided while the streams disagree about the epoch.
  EXPECT_GE(count(outs, SensorSync::Answer::Ready), 86u);
  EXPECT_GE(sync.health(StreamId::Color).clock_steps, 2u);
  EXPECT_GE(sync.health(StreamId::Imu).clock_steps, 2u);
  // After the forward step the first window is capped at imu_window_periods (2 x 33 ms = 7 samples
  // at 100 Hz), not the 5 s gap.
  const Out& after_forward = outs[outs.size() - 30];
  ASSERT_EQ(after_forward.answer, SensorSync::Answer::Ready) << after_forward.error;
  EXPECT_LE(after_forward.imu.size(), 7u);
  for (const Out& o : outs) EXPECT_LE(o.imu.size(), 7u);
}

TEST(SensorSync, AStalledStreamKeepsMemoryBoundedAndClosesWindowsAsNever) {
  SensorSync::Params params = SensorSync::Params::structure();
  params.stall_timeout = 200 * kMs;
  SensorSync sync(params);
  std::vector<Item> items;
  add_stream(items, StreamId::Color, 30, 0, 90);
  std::vector<Item> depth;
  add_stream(depth, StreamId::Depth, 30, kMs, 90);
  depth.resize(10);  // depth stalls after 10 frames (~300 ms)
  items.insert(items.end(), depth.begin(), depth.end());
  add_stream(items, StreamId::Imu, 100, 0, 300);
  sort_by_stamp(items);
  std::vector<Out> outs;
  FrameSet fs;
  for (const Item& it : items) {
    if (it.id == StreamId::Imu) {
      sync.push(make_imu(it.stamp));
    } else {
      sync.push(it.id, make_frame(it.id, it.stamp, it.tag));
    }
    drain(sync, outs, fs);
    for (std::size_t i = 0; i < kStreamCount; ++i) {
      const auto id = static_cast<StreamId>(i);
      ASSERT_LE(sync.held(id), i == 3 ? params.imu.capacity : params.color.capacity);
    }
  }
  // Frames 0..9 matched; frame 10 onwards has no depth. They are answered Never once the stall is
  // longer than 200 ms of data time, i.e. colour is at most ~7 frames (+ IMU slack) behind.
  ASSERT_GE(outs.size(), 80u);
  for (std::size_t i = 0; i < 10; ++i) EXPECT_EQ(outs[i].answer, SensorSync::Answer::Ready) << i;
  for (std::size_t i = 10; i < outs.size(); ++i) {
    EXPECT_EQ(outs[i].answer, SensorSync::Answer::Never) << i;
    EXPECT_NE(outs[i].error.find("stalled"), std::string::npos) << outs[i].error;
  }
  EXPECT_TRUE(sync.health(StreamId::Depth).stalled);
  EXPECT_FALSE(sync.health(StreamId::Color).stalled);
}

TEST(SensorSync, ImuStallGivesFramesWithEmptyImuWindows) {
  SensorSync::Params params = SensorSync::Params::structure();
  SensorSync sync(params);
  std::vector<Item> items;
  add_stream(items, StreamId::Color, 30, 0, 60);
  add_stream(items, StreamId::Depth, 30, kMs, 60);
  add_stream(items, StreamId::Imu, 100, 0, 50);  // IMU stops after 0.5 s
  sort_by_stamp(items);
  const std::vector<Out> outs = run(sync, items, false);
  ASSERT_GE(outs.size(), 50u);
  for (const Out& o : outs) EXPECT_EQ(o.answer, SensorSync::Answer::Ready) << o.error;
  EXPECT_FALSE(outs.front().imu.empty());
  EXPECT_TRUE(outs.back().imu.empty());
  EXPECT_TRUE(sync.health(StreamId::Imu).stalled);
}

TEST(SensorSync, RingsNeverGrowUnderAStalledReference) {
  SensorSync::Params params = SensorSync::Params::structure();
  SensorSync sync(params);
  for (Timestamp i = 0; i < 10000; ++i)
    sync.push(make_imu(kT0 + i * 2'500'000));  // 400 Hz, no colour at all
  for (int i = 0; i < 100; ++i) {
    sync.push(StreamId::Depth, make_frame(StreamId::Depth, kT0 + Timestamp{i} * 33'333'333, i));
  }
  EXPECT_EQ(sync.held(StreamId::Imu), params.imu.capacity);
  EXPECT_EQ(sync.held(StreamId::Depth), params.depth.capacity);
  EXPECT_EQ(sync.health(StreamId::Imu).overflow, 10000u - params.imu.capacity);
  EXPECT_EQ(sync.health(StreamId::Depth).overflow, 100u - params.depth.capacity);
  FrameSet fs;
  EXPECT_EQ(sync.pop(fs), SensorSync::Answer::NotYet);
}

TEST(SensorSync, AnswersReadyNotYetAndNever) {
  SensorSync::Params params = SensorSync::Params::structure();
  params.imu.rate_hz = 0.0;
  SensorSync sync(params);
  FrameSet fs;
  EXPECT_EQ(sync.pop(fs), SensorSync::Answer::NotYet);
  sync.push(StreamId::Color, make_frame(StreamId::Color, kT0, 0));
  EXPECT_EQ(sync.pop(fs), SensorSync::Answer::NotYet) << "no depth yet";
  sync.push(StreamId::Depth, make_frame(StreamId::Depth, kT0 - 2 * kMs, 0));
  EXPECT_EQ(sync.pop(fs), SensorSync::Answer::NotYet) << "a closer depth frame may still come";
  sync.push(StreamId::Depth, make_frame(StreamId::Depth, kT0 + 1 * kMs, 1));
  // 1 ms after the centre beats 2 ms before it, and nothing later can be closer: decided at once,
  // without waiting for the next depth frame.
  ASSERT_EQ(sync.pop(fs), SensorSync::Answer::Ready);
  EXPECT_EQ(fs.stamp, kT0);
  EXPECT_EQ(fs.depth_stamp, kT0 + 1 * kMs);
  EXPECT_EQ(fs.depth.at<float>(0, 0), 1.f);
  EXPECT_EQ(fs.stamp_str, "1000.000000");
  EXPECT_EQ(sync.pop(fs), SensorSync::Answer::NotYet);
  // Depth gone: the next colour frame can never be completed beyond what depth already sent.
  sync.push(StreamId::Depth, make_frame(StreamId::Depth, kT0 + 34 * kMs, 2));
  sync.mark_gone(StreamId::Depth);
  sync.push(StreamId::Color, make_frame(StreamId::Color, kT0 + 33'333'333, 1));
  ASSERT_EQ(sync.pop(fs), SensorSync::Answer::Ready) << "depth frame 2 is held and matches";
  sync.push(StreamId::Color, make_frame(StreamId::Color, kT0 + 66'666'666, 2));
  ASSERT_EQ(sync.pop(fs), SensorSync::Answer::Never);
  EXPECT_EQ(fs.stamp, kT0 + 66'666'666);
  EXPECT_NE(fs.error.find("stream gone"), std::string::npos) << fs.error;
  EXPECT_FALSE(sync.finished());
  sync.mark_gone(StreamId::Color);
  EXPECT_TRUE(sync.finished());
  EXPECT_EQ(sync.pop(fs), SensorSync::Answer::Never);
  EXPECT_NE(fs.error.find("reference stream color is gone"), std::string::npos) << fs.error;
}

TEST(SensorSync, ParamsViolationsAreAllReportedAtOnce) {
  SensorSync::Params p;
  p.color.rate_hz = -3;
  p.tolerance = 0.7;
  p.imu.capacity = 1;
  try {
    SensorSync s(p);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("SensorSync::Params::color.rate_hz = -3: must be 0 or in (0, 2000]"),
              std::string::npos)
        << m;
    EXPECT_NE(m.find("SensorSync::Params::tolerance = 0.7: must be in (0, 0.5]"), std::string::npos)
        << m;
    EXPECT_NE(m.find("SensorSync::Params::imu.capacity = 1"), std::string::npos) << m;
  }
  try {
    SensorSync s{SensorSync::Params{}};
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("no image stream enabled"), std::string::npos) << e.what();
  }
}

TEST(SensorSync, HealthReportsRateJitterAndAge) {
  SensorSync::Params params = SensorSync::Params::structure();
  params.imu.rate_hz = 400.0;
  SensorSync sync(params);
  // IMU at 400 Hz with +-10 % jitter on alternate samples.
  for (Timestamp i = 0; i < 400; ++i) {
    const Timestamp j = (i % 2 == 0) ? 0 : 250'000;  // 10 % of 2.5 ms
    sync.push(make_imu(kT0 + i * 2'500'000 + j), kT0 + i * 2'500'000 + 5 * kMs);
  }
  const StreamHealth h = sync.health(StreamId::Imu);
  EXPECT_NEAR(h.rate_hz, 400.0, 400.0 * 0.05);
  EXPECT_NEAR(h.worst_jitter, 0.1, 1e-3);
  EXPECT_EQ(h.last_sample_age(kT0 + 399 * 2'500'000 + 25 * kMs), 20 * kMs);
  EXPECT_EQ(sync.health(StreamId::Depth).last_sample_age(kT0), -1);
}

}  // namespace
}  // namespace trav
