// Unit tests of the StereoMatcher implementations on synthetic rectified pairs with known
// disparity: a fronto-parallel plane, a slanted plane, a box occluding the background; plus bad
// input, bad parameters, the factory, determinism, buffer reuse and zero steady-state allocations
// (malloc and friends are interposed in this executable: tests/malloc_counter.hpp).
#include "traversable/stereo_matcher.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "middlebury_io.hpp"
#include "params_range.hpp"
#include "traversable/errors.hpp"
// Last: it defines malloc and friends.
#include "malloc_counter.hpp"

namespace trav {
namespace {

struct Accuracy {
  int evaluated = 0;  // pixels with ground truth in the evaluated region
  int valid = 0;      // ... of which the matcher gave a disparity
  int within = 0;     // ... of which |d - gt| < 0.5 px
  double density() const { return evaluated > 0 ? double(valid) / evaluated : 0.0; }
  double good() const { return valid > 0 ? double(within) / valid : 0.0; }
};

// Evaluates pixels whose right-image partner is inside the image with a margin (the left border
// strip of width max disparity has no partner) and that are not occluded.
Accuracy evaluate(const cv::Mat& disp, const test::SyntheticPair& p, int margin) {
  Accuracy a;
  for (int v = margin; v < disp.rows - margin; ++v)
    for (int u = margin; u < disp.cols - margin; ++u) {
      const float g = p.gt.at<float>(v, u);
      if (u - g < margin || p.occluded.at<std::uint8_t>(v, u) != 0) continue;
      ++a.evaluated;
      const float d = disp.at<float>(v, u);
      if (d < 0.f) continue;
      ++a.valid;
      a.within += std::abs(d - g) < 0.5f;
    }
  return a;
}

LargeScaleMatcher::Params small_params(int num_disparities) {
  LargeScaleMatcher::Params p = LargeScaleMatcher::Params::passive();
  p.num_disparities = num_disparities;
  return p;
}

TEST(LargeScaleMatcher, ConstantDisparityIsRecovered) {
  const auto pair = test::render_synthetic_pair(cv::Size(320, 240), 0.0, 0.0, 12.0, 1);
  LargeScaleMatcher m(small_params(32));
  StereoMatcher::Workspace ws;
  cv::Mat disp;
  m.compute(pair.left, pair.right, ws, disp);
  ASSERT_EQ(disp.type(), CV_32FC1);
  ASSERT_EQ(disp.size(), pair.left.size());
  const Accuracy a = evaluate(disp, pair, 8);
  EXPECT_GT(a.evaluated, 50000);
  EXPECT_GE(a.density(), 0.95);
  EXPECT_GE(a.good(), 0.95) << "valid " << a.valid << " within 0.5 px " << a.within;
}

TEST(LargeScaleMatcher, SlantedPlaneIsRecovered) {
  // d = 0.05 u + 0.03 v + 6: 6 .. 29 px over the image, a floor-like slant in both directions.
  const auto pair = test::render_synthetic_pair(cv::Size(320, 240), 0.05, 0.03, 6.0, 2);
  LargeScaleMatcher m(small_params(48));
  StereoMatcher::Workspace ws;
  cv::Mat disp;
  m.compute(pair.left, pair.right, ws, disp);
  const Accuracy a = evaluate(disp, pair, 8);
  EXPECT_GT(a.evaluated, 50000);
  EXPECT_GE(a.density(), 0.90);
  EXPECT_GE(a.good(), 0.95) << "valid " << a.valid << " within 0.5 px " << a.within;
}

TEST(LargeScaleMatcher, OccludedBackgroundIsInvalidAndBoxIsFound) {
  // Box at 40 px in front of a background at 10 px: the 30 px strip of background left of the box
  // is hidden in the right image, so the left-right check must leave it without disparity.
  const cv::Rect box(140, 60, 100, 120);
  const auto pair = test::render_synthetic_pair(cv::Size(320, 240), 0.0, 0.0, 10.0, 3, box, 40.0);
  LargeScaleMatcher m(small_params(64));
  StereoMatcher::Workspace ws;
  cv::Mat disp;
  m.compute(pair.left, pair.right, ws, disp);
  int occluded = 0, occluded_valid = 0;
  for (int v = box.y + 4; v < box.y + box.height - 4; ++v)
    for (int u = 0; u < disp.cols; ++u)
      if (pair.occluded.at<std::uint8_t>(v, u) != 0) {
        ++occluded;
        // A valid value there would have to be the background (10) or the box (40): neither is
        // seen.
        occluded_valid += disp.at<float>(v, u) >= 0.f;
      }
  ASSERT_GT(occluded, 2500);  // 30 px x ~112 rows
  EXPECT_LE(occluded_valid, occluded / 10)
      << occluded_valid << " of " << occluded << " occluded pixels valid";
  const Accuracy a = evaluate(disp, pair, 8);
  EXPECT_GE(a.density(), 0.90);
  EXPECT_GE(a.good(), 0.95);
  // The box interior carries the box disparity.
  int box_good = 0, box_px = 0;
  for (int v = box.y + 5; v < box.y + box.height - 5; ++v)
    for (int u = box.x + 5; u < box.x + box.width - 5; ++u) {
      ++box_px;
      box_good += std::abs(disp.at<float>(v, u) - 40.f) < 0.5f;
    }
  EXPECT_GE(box_good, box_px * 95 / 100);
}

TEST(LargeScaleMatcher, LeftRightCheckIsWhatRejectsTheOcclusion) {
  // Same scene with the check loosened to 64 px: the occluded strip then gets (wrong) values, which
  // shows that the check above is what removes them, not the speckle filter.
  const cv::Rect box(140, 60, 100, 120);
  const auto pair = test::render_synthetic_pair(cv::Size(320, 240), 0.0, 0.0, 10.0, 3, box, 40.0);
  LargeScaleMatcher::Params p = small_params(64);
  p.lr_threshold = 64;
  p.speckle_size = 0;
  LargeScaleMatcher m(p);
  StereoMatcher::Workspace ws;
  cv::Mat disp;
  m.compute(pair.left, pair.right, ws, disp);
  int occluded = 0, occluded_valid = 0;
  for (int v = box.y + 4; v < box.y + box.height - 4; ++v)
    for (int u = 0; u < disp.cols; ++u)
      if (pair.occluded.at<std::uint8_t>(v, u) != 0) {
        ++occluded;
        occluded_valid += disp.at<float>(v, u) >= 0.f;
      }
  EXPECT_GE(occluded_valid, occluded / 2);
}

TEST(StereoMatcher, MinimumDisparityShiftsTheSearchRange) {
  // True disparity 20 px; searching [16, 47] must find it and never report below 16.
  const auto pair = test::render_synthetic_pair(cv::Size(320, 240), 0.0, 0.0, 20.0, 9);
  LargeScaleMatcher::Params lp = small_params(32);
  lp.min_disparity = 16;
  SgbmMatcher::Params sp;
  sp.min_disparity = 16;
  sp.num_disparities = 32;
  const LargeScaleMatcher ours(lp);
  const SgbmMatcher sgbm(sp);
  for (const StereoMatcher* m :
       {static_cast<const StereoMatcher*>(&ours), static_cast<const StereoMatcher*>(&sgbm)}) {
    EXPECT_EQ(m->min_disparity(), 16);
    EXPECT_EQ(m->max_disparity(), 47);
    StereoMatcher::Workspace ws;
    cv::Mat disp;
    m->compute(pair.left, pair.right, ws, disp);
    const Accuracy a = evaluate(disp, pair, 8);
    EXPECT_GE(a.density(), 0.90) << m->name();
    EXPECT_GE(a.good(), 0.95) << m->name();
    double lo = 0;
    cv::minMaxLoc(disp, &lo, nullptr, nullptr, nullptr, disp >= 0.f);
    EXPECT_GE(lo, 15.5) << m->name();
  }
}

TEST(LargeScaleMatcher, UniformImageGivesNoDisparity) {
  const cv::Mat flat(240, 320, CV_8UC1, cv::Scalar(128));
  LargeScaleMatcher m(small_params(64));
  StereoMatcher::Workspace ws;
  cv::Mat disp;
  m.compute(flat, flat, ws, disp);
  EXPECT_EQ(cv::countNonZero(disp >= 0.f), 0);
  // Texture only in a small patch: no disparity far from it.
  cv::Mat left = flat.clone(), right = flat.clone();
  const auto pair = test::render_synthetic_pair(cv::Size(320, 240), 0.0, 0.0, 8.0, 4);
  pair.left(cv::Rect(150, 100, 30, 30)).copyTo(left(cv::Rect(150, 100, 30, 30)));
  pair.right(cv::Rect(142, 100, 30, 30)).copyTo(right(cv::Rect(142, 100, 30, 30)));
  m.compute(left, right, ws, disp);
  EXPECT_LT(cv::countNonZero(disp >= 0.f), 30 * 30 * 2);
  EXPECT_EQ(cv::countNonZero(disp(cv::Rect(0, 0, 100, 240)) >= 0.f), 0);
}

TEST(LargeScaleMatcher, InvalidIsMinusOneAndValidIsInRange) {
  const auto pair = test::render_synthetic_pair(cv::Size(320, 240), 0.02, 0.0, 5.0, 5,
                                                cv::Rect(100, 50, 80, 80), 30.0);
  LargeScaleMatcher m(small_params(48));
  StereoMatcher::Workspace ws;
  cv::Mat disp;
  m.compute(pair.left, pair.right, ws, disp);
  int invalid = 0;
  for (int v = 0; v < disp.rows; ++v)
    for (int u = 0; u < disp.cols; ++u) {
      const float d = disp.at<float>(v, u);
      if (d < 0.f) {
        EXPECT_EQ(d, kInvalidDisparity);
        ++invalid;
      } else {
        EXPECT_LE(d, float(m.max_disparity()) + 0.5f);
      }
    }
  EXPECT_GT(invalid, 0);  // at least the left border strip
  EXPECT_EQ(m.min_disparity(), 0);
  EXPECT_EQ(m.max_disparity(), 47);
  EXPECT_EQ(m.name(), "elas");
}

TEST(LargeScaleMatcher, DeterministicAcrossThreadCountsAndReusesBuffers) {
  const auto pair = test::render_synthetic_pair(cv::Size(320, 240), 0.03, 0.01, 7.0, 6,
                                                cv::Rect(60, 40, 90, 70), 35.0);
  LargeScaleMatcher::Params p1 = small_params(48), p2 = small_params(48);
  p1.num_threads = 1;
  p2.num_threads = 2;
  LargeScaleMatcher one(p1), two(p2);
  StereoMatcher::Workspace ws;
  cv::Mat d1, d2;
  one.compute(pair.left, pair.right, ws, d1);
  two.compute(pair.left, pair.right, ws,
              d2);  // the workspace moves to another matcher: re-initialised
  EXPECT_EQ(cv::norm(d1, d2, cv::NORM_INF), 0.0);
  const uchar* data = d2.data;
  const StereoMatcher::Workspace::Scratch* scratch = ws.scratch.get();
  two.compute(pair.left, pair.right, ws, d2);
  EXPECT_EQ(d2.data, data) << "the output buffer must be reused";
  EXPECT_EQ(ws.scratch.get(), scratch) << "the workspace must be reused";
  EXPECT_EQ(cv::norm(d1, d2, cv::NORM_INF), 0.0);
}

// The dense step has an AVX2 path (8 pixels per group, chosen at run time) and a portable 128-bit
// path (4 pixels); both must give the same disparities to the last bit, also for sizes that are
// not multiples of the group or cell width, a minimum disparity > 0, more than 64 disparities (two
// mask words) and the cheaper right map of active_ir().
TEST(LargeScaleMatcher, Avx2AndPortablePathsAreBitIdentical) {
#if defined(__x86_64__) && defined(__GNUC__)
  if (!__builtin_cpu_supports("avx2")) GTEST_SKIP() << "CPU without AVX2: only one path runs";
#else
  GTEST_SKIP() << "not x86-64: only the portable path exists";
#endif
  struct Case {
    cv::Size size;
    int min_d, num_d;
    bool active;
  };
  const Case cases[] = {{{640, 480}, 0, 64, false},
                        {{640, 480}, 0, 64, true},
                        // min_disparity 5: groups without any window made the portable path
                        // compute INT_MIN - 5 (signed overflow, found by the sanitize preset).
                        {{333, 251}, 5, 40, false},
                        {{403, 197}, 0, 96, false},
                        {{403, 197}, 0, 96, true}};
  for (const Case& c : cases) {
    const auto pair = test::render_synthetic_pair(
        c.size, 0.03, 0.02, c.min_d + 8.0, 11,
        cv::Rect(c.size.width / 3, c.size.height / 3, c.size.width / 4, c.size.height / 4),
        c.min_d + c.num_d - 8.0);
    LargeScaleMatcher::Params p =
        c.active ? LargeScaleMatcher::Params::active_ir() : LargeScaleMatcher::Params::passive();
    p.min_disparity = c.min_d;
    p.num_disparities = c.num_d;
    LargeScaleMatcher::Params q = p;
    q.allow_avx2 = false;
    LargeScaleMatcher with(p), without(q);
    StereoMatcher::Workspace w1, w2;
    cv::Mat d1, d2;
    with.compute(pair.left, pair.right, w1, d1);
    without.compute(pair.left, pair.right, w2, d2);
    const std::string what = std::to_string(c.size.width) + "x" + std::to_string(c.size.height) +
                             " d " + std::to_string(c.min_d) + "+" + std::to_string(c.num_d) +
                             (c.active ? " active_ir" : " passive");
    EXPECT_GT(cv::countNonZero(d1 >= 0.f), c.size.area() / 2) << what;
    EXPECT_EQ(cv::norm(d1, d2, cv::NORM_INF), 0.0) << what;
  }
}

// The speckle filter is our own (band-parallel union-find over row runs); it must remove exactly
// the regions cv::filterSpeckles removes (4-connected, neighbours within speckle_diff, at most
// speckle_size pixels), with any number of row bands. Real pair: the Middlebury motorcycle crop,
// which leaves thousands of speckle pixels.
TEST(LargeScaleMatcher, SpeckleFilterRemovesWhatCvFilterSpecklesRemoves) {
  const std::string root = std::string(TRAV_DATA_DIR) + "/stereo_middlebury/motorcycle_2014/";
  const cv::Mat l = test::grey(cv::imread(root + "motorcycle_left.png", cv::IMREAD_COLOR));
  const cv::Mat r = test::grey(cv::imread(root + "motorcycle_right.png", cv::IMREAD_COLOR));
  ASSERT_GE(l.cols, 690) << "motorcycle pair missing in " << root;
  const cv::Rect crop(50, 10, 640, 480);
  const cv::Mat left = l(crop).clone(), right = r(crop).clone();
  for (int threads : {1, 2, 3}) {
    LargeScaleMatcher::Params p = LargeScaleMatcher::Params::passive();
    p.num_threads = threads;
    p.gap_width = 0;  // nothing after the speckle filter
    p.adaptive_mean = false;
    LargeScaleMatcher::Params raw_p = p;
    raw_p.speckle_size = 0;
    LargeScaleMatcher ours(p), raw(raw_p);
    StereoMatcher::Workspace w1, w2;
    cv::Mat filtered, unfiltered;
    ours.compute(left, right, w1, filtered);
    raw.compute(left, right, w2, unfiltered);
    // The reference: cv::filterSpeckles on the same 1/16 px copy, invalid = -16.
    cv::Mat d16(unfiltered.size(), CV_16S);
    for (int v = 0; v < d16.rows; ++v)
      for (int u = 0; u < d16.cols; ++u) {
        const float d = unfiltered.at<float>(v, u);
        d16.at<short>(v, u) = d < 0.f ? short(-16) : static_cast<short>(d * 16.f + 0.5f);
      }
    cv::filterSpeckles(d16, -16, p.speckle_size, p.speckle_diff * 16.0);
    int removed = 0, mismatched = 0;
    for (int v = 0; v < d16.rows; ++v)
      for (int u = 0; u < d16.cols; ++u) {
        const float before = unfiltered.at<float>(v, u), after = filtered.at<float>(v, u);
        const bool kept_ref = d16.at<short>(v, u) != -16;
        removed += before >= 0.f && !kept_ref;
        mismatched += kept_ref ? after != before : after >= 0.f;
      }
    EXPECT_GT(removed, 2000) << threads << " threads: the pair must have speckles to remove";
    EXPECT_EQ(mismatched, 0) << threads << " threads, " << removed << " removed by OpenCV";
  }
}

// Steady state: after one warm-up frame of a size, compute() allocates nothing, with one thread and
// with two (the descriptor Sobel, the triangulation and the thread split are all workspace-backed).
TEST(LargeScaleMatcher, SteadyStateFramesAllocateNothing) {
  const auto a = test::render_synthetic_pair(cv::Size(640, 480), 0.02, 0.03, 10.0, 7,
                                             cv::Rect(200, 150, 200, 160), 50.0);
  const auto b = test::render_synthetic_pair(cv::Size(640, 480), 0.0, 0.02, 20.0, 11,
                                             cv::Rect(100, 100, 150, 120), 40.0);
  for (const LargeScaleMatcher::Params& preset :
       {LargeScaleMatcher::Params::passive(), LargeScaleMatcher::Params::active_ir()}) {
    for (const int threads : {1, 2}) {
      LargeScaleMatcher::Params p = preset;
      p.num_threads = threads;
      const LargeScaleMatcher m(p);
      StereoMatcher::Workspace ws;
      cv::Mat disp;
      m.compute(a.left, a.right, ws, disp);  // warm-up: buffers are created here
      m.compute(b.left, b.right, ws, disp);  // a second scene may need larger vectors once
      m.compute(a.left, a.right, ws, disp);
      test::g_allocations = 0;
      test::g_counting = true;
      for (int i = 0; i < 6; ++i) {
        const auto& pair = i % 2 == 0 ? a : b;
        m.compute(pair.left, pair.right, ws, disp);
      }
      test::g_counting = false;
      EXPECT_EQ(test::g_allocations.load(), 0)
          << "threads " << threads << ", gap_width " << p.gap_width;
      EXPECT_GT(cv::countNonZero(disp >= 0.f), 640 * 480 / 2);
    }
  }
}

TEST(StereoMatcher, BadInputThrowsInputError) {
  const auto pair = test::render_synthetic_pair(cv::Size(160, 120), 0.0, 0.0, 5.0, 7);
  for (const StereoKind kind : {StereoKind::Elas, StereoKind::Sgbm}) {
    StereoParams sp;
    sp.num_disparities = 32;
    const auto m = make_stereo_matcher(kind, sp);
    StereoMatcher::Workspace ws;
    cv::Mat disp, colour, wide, u16;
    cv::cvtColor(pair.left, colour, cv::COLOR_GRAY2BGR);
    pair.left.convertTo(u16, CV_16U);
    cv::resize(pair.right, wide, cv::Size(170, 120));
    EXPECT_THROW(m->compute(cv::Mat(), pair.right, ws, disp), InputError) << to_string(kind);
    EXPECT_THROW(m->compute(pair.left, cv::Mat(), ws, disp), InputError) << to_string(kind);
    EXPECT_THROW(m->compute(pair.left, wide, ws, disp), InputError) << to_string(kind);
    EXPECT_THROW(m->compute(colour, colour, ws, disp), InputError) << to_string(kind);
    EXPECT_THROW(m->compute(u16, u16, ws, disp), InputError) << to_string(kind);
    // 32 disparities on a 30 px wide pair: the range does not fit.
    EXPECT_THROW(m->compute(pair.left.colRange(0, 30), pair.right.colRange(0, 30), ws, disp),
                 InputError)
        << to_string(kind);
    try {
      m->compute(pair.left, wide, ws, disp);
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("size"), std::string::npos) << e.what();
    }
    EXPECT_NO_THROW(m->compute(pair.left, pair.right, ws, disp)) << to_string(kind);
  }
}

TEST(StereoMatcher, BadParamsThrowConfigErrorNamingEveryField) {
  LargeScaleMatcher::Params p;
  p.num_disparities = 1;
  p.support_ratio = 1.5f;
  p.sigma = 0.f;
  try {
    LargeScaleMatcher m(p);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("LargeScaleMatcher::Params::num_disparities = 1"), std::string::npos)
        << what;
    EXPECT_NE(what.find("support_ratio = 1.5"), std::string::npos) << what;
    EXPECT_NE(what.find("sigma = 0"), std::string::npos) << what;
  }
  SgbmMatcher::Params s;
  s.num_disparities = 40;
  s.block_size = 4;
  try {
    SgbmMatcher m(s);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(
        what.find(
            "SgbmMatcher::Params::num_disparities = 40: must be in [16, 1024] and divisible by 16"),
        std::string::npos)
        << what;
    EXPECT_NE(what.find("block_size = 4"), std::string::npos) << what;
  }
}

TEST(StereoMatcher, FactoryBuildsBothKindsAndRejectsBadParams) {
  StereoParams sp;
  EXPECT_EQ(make_stereo_matcher(StereoKind::Elas, sp)->name(), "elas");
  EXPECT_EQ(make_stereo_matcher(StereoKind::Sgbm, sp)->name(), "sgbm");
  EXPECT_EQ(make_stereo_matcher(StereoKind::Sgbm, sp)->max_disparity(), 63);
  sp.preset = ElasPreset::Passive;
  EXPECT_EQ(make_stereo_matcher(StereoKind::Elas, sp)->max_disparity(), 63);
  StereoParams bad_range;
  bad_range.num_disparities = 50;
  EXPECT_THROW(make_stereo_matcher(StereoKind::Sgbm, bad_range), ConfigError);
  EXPECT_NO_THROW(make_stereo_matcher(StereoKind::Elas, bad_range));
}

TEST(StereoMatcher, SettingsRoundTripThroughTheirTextForms) {
  for (const StereoKind k : {StereoKind::Elas, StereoKind::Sgbm}) {
    StereoKind back = k == StereoKind::Elas ? StereoKind::Sgbm : StereoKind::Elas;
    EXPECT_TRUE(from_string(to_string(k), back));
    EXPECT_EQ(back, k);
  }
  for (const ElasPreset p : {ElasPreset::ActiveIr, ElasPreset::Passive}) {
    ElasPreset back = p == ElasPreset::ActiveIr ? ElasPreset::Passive : ElasPreset::ActiveIr;
    EXPECT_TRUE(from_string(to_string(p), back));
    EXPECT_EQ(back, p);
  }
  for (const auto m :
       {SgbmMatcher::Mode::Sgbm, SgbmMatcher::Mode::HH, SgbmMatcher::Mode::ThreeWay}) {
    SgbmMatcher::Mode back =
        m == SgbmMatcher::Mode::HH ? SgbmMatcher::Mode::Sgbm : SgbmMatcher::Mode::HH;
    EXPECT_TRUE(from_string(to_string(m), back));
    EXPECT_EQ(back, m);
  }
  StereoKind k = StereoKind::Sgbm;
  EXPECT_FALSE(from_string("bm", k));
  EXPECT_EQ(k, StereoKind::Sgbm);  // unchanged
  ElasPreset p = ElasPreset::Passive;
  EXPECT_FALSE(from_string("indoor", p));
  SgbmMatcher::Mode m = SgbmMatcher::Mode::HH;
  EXPECT_FALSE(from_string("5way", m));
  EXPECT_EQ(m, SgbmMatcher::Mode::HH);
}

TEST(SgbmMatcher, ConvertsFixedPointToPixelsForEveryMode) {
  const auto pair = test::render_synthetic_pair(cv::Size(320, 240), 0.0, 0.0, 12.0, 8);
  for (SgbmMatcher::Mode mode :
       {SgbmMatcher::Mode::Sgbm, SgbmMatcher::Mode::HH, SgbmMatcher::Mode::ThreeWay}) {
    SgbmMatcher::Params p;
    p.num_disparities = 32;
    p.mode = mode;
    SgbmMatcher m(p);
    StereoMatcher::Workspace ws;
    cv::Mat disp;
    m.compute(pair.left, pair.right, ws, disp);
    ASSERT_EQ(disp.type(), CV_32FC1);
    const Accuracy a = evaluate(disp, pair, 8);
    EXPECT_GE(a.density(), 0.90) << int(mode);
    EXPECT_GE(a.good(), 0.95) << int(mode);
    // No match -> exactly kInvalidDisparity; the left strip without partner pixels has none.
    EXPECT_EQ(disp.at<float>(120, 5), kInvalidDisparity);
  }
}

// Every numeric field's documented range (stereo_matcher.hpp, docs/formats.md). Issue 14:
// stereo.min_disparity = 2147483647 was accepted and overflowed min + num in the matchers.
TEST(StereoMatcher, EveryParameterHasBothBounds) {
  using test::above;
  using test::expect_range;
  {
    using P = StereoParams;
    const P b;
    for (const StereoKind kind : {StereoKind::Elas, StereoKind::Sgbm}) {
      SCOPED_TRACE(to_string(kind));
      const auto v = [kind](const P& p) { return p.validate(kind); };
      expect_range(b, &P::min_disparity, "min_disparity", 0, -1, 1024, 1025, "in [0, 1024]", v);
      expect_range(b, &P::num_threads, "num_threads", 1, 0, 8, 9, "in [1, 8]", v);
      expect_range(b, &P::block_size, "block_size", 1, -1, 11, 13, "odd and in [1, 11]", v);
    }
    expect_range(b, &P::num_disparities, "num_disparities", 2, 1, 1024, 1025, "in [2, 1024]",
                 [](const P& p) { return p.validate(StereoKind::Elas); });
    expect_range(b, &P::num_disparities, "num_disparities", 16, 0, 1024, 1040,
                 "in [16, 1024] and divisible by 16 (sgbm)",
                 [](const P& p) { return p.validate(StereoKind::Sgbm); });
  }
  {
    using P = LargeScaleMatcher::Params;
    const P b;
    expect_range(b, &P::min_disparity, "min_disparity", 0, -1, 1024, 1025, "in [0, 1024]");
    expect_range(b, &P::num_disparities, "num_disparities", 2, 1, 1024, 1025, "in [2, 1024]");
    expect_range(b, &P::num_threads, "num_threads", 1, 0, 8, 9, "in [1, 8]");
    expect_range(b, &P::support_step, "support_step", 2, 1, 32, 33, "in [2, 32]");
    expect_range(b, &P::support_ratio, "support_ratio", 1e-3f, 0.f, test::below(1.f), 1.f,
                 "in (0, 1)");
    expect_range(b, &P::support_texture, "support_texture", 0, -1, 2048, 2049, "in [0, 2048]");
    expect_range(b, &P::lr_threshold, "lr_threshold", 0, -1, 64, 65, "in [0, 64]");
    expect_range(b, &P::incon_window, "incon_window", 1, 0, 64, 65, "in [1, 64]");
    expect_range(b, &P::incon_threshold, "incon_threshold", 0, -1, 64, 65, "in [0, 64]");
    expect_range(b, &P::incon_min_support, "incon_min_support", 0, -1, 1000, 1001, "in [0, 1000]");
    expect_range(b, &P::grid_size, "grid_size", 4, 3, 256, 257, "in [4, 256]");
    expect_range(b, &P::grid_radius, "grid_radius", 0, -1, 16, 17, "in [0, 16]");
    expect_range(b, &P::beta, "beta", 1e-4f, 0.f, 100.f, above(100.f), "in (0, 100]");
    expect_range(b, &P::gamma, "gamma", 0.f, -1e-3f, 1000.f, above(1000.f), "in [0, 1000]");
    expect_range(b, &P::sigma, "sigma", 1e-3f, 0.f, 64.f, above(64.f), "in (0, 64]");
    expect_range(b, &P::prior_radius, "prior_radius", 0, -1, 16, 17, "in [0, 16]");
    expect_range(b, &P::match_texture, "match_texture", 0, -1, 2048, 2049, "in [0, 2048]");
    expect_range(b, &P::speckle_size, "speckle_size", 0, -1, 1000000, 1000001, "in [0, 1000000]");
    expect_range(b, &P::speckle_diff, "speckle_diff", 0.f, -1e-3f, 64.f, above(64.f), "in [0, 64]");
    expect_range(b, &P::gap_width, "gap_width", 0, -1, 1024, 1025, "in [0, 1024]");
    expect_range(b, &P::gap_disc, "gap_disc", 0.f, -1e-3f, 1024.f, above(1024.f), "in [0, 1024]");
    expect_range(b, &P::mean_diff, "mean_diff", 1e-3f, 0.f, 64.f, above(64.f), "in (0, 64]");
    EXPECT_TRUE(P::active_ir().validate().empty());
    EXPECT_TRUE(P::passive().validate().empty());
  }
  {
    using P = SgbmMatcher::Params;
    P b;
    expect_range(b, &P::min_disparity, "min_disparity", 0, -1, 1024, 1025, "in [0, 1024]");
    expect_range(b, &P::num_disparities, "num_disparities", 16, 0, 1024, 1040,
                 "in [16, 1024] and divisible by 16");
    expect_range(b, &P::block_size, "block_size", 1, -1, 11, 13, "odd and in [1, 11]");
    expect_range(b, &P::p1, "p1", 0, -1, 16384, 16385, "in [0, 16384]");
    P q = b;
    q.p1 = 1;
    expect_range(q, &P::p2, "p2", 0, -1, 16384, 16385, "in [0, 16384]");
    expect_range(b, &P::disp12_max_diff, "disp12_max_diff", -1, -2, 1024, 1025,
                 "in [-1, 1024] (-1 = off)");
    expect_range(b, &P::pre_filter_cap, "pre_filter_cap", 1, 0, 63, 64, "in [1, 63]");
    expect_range(b, &P::uniqueness_ratio, "uniqueness_ratio", 0, -1, 100, 101, "in [0, 100]");
    expect_range(b, &P::speckle_window_size, "speckle_window_size", 0, -1, 1000000, 1000001,
                 "in [0, 1000000]");
    expect_range(b, &P::speckle_range, "speckle_range", 0, -1, 64, 65, "in [0, 64]");
  }
}

}  // namespace
}  // namespace trav
