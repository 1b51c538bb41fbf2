#include "traversable/evaluation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "traversable/errors.hpp"

namespace trav {
namespace {

// 100x100 image: GT traversable = bottom half (5000 px). Depth valid in
// rows 70..99 only.
struct Scene {
  cv::Mat gt = cv::Mat::zeros(100, 100, CV_8UC1);
  cv::Mat depth = cv::Mat::zeros(100, 100, CV_32FC1);
  Scene() {
    gt.rowRange(50, 100).setTo(255);
    depth.rowRange(70, 100).setTo(1.5f);
  }
};

TEST(Evaluation, PerfectAnswerScoresOne) {
  Scene s;
  cv::Mat expanded = cv::Mat::zeros(100, 100, CV_8UC1);
  expanded.rowRange(50, 70).setTo(255);
  const FrameScore f = score_frame(s.gt, expanded, s.gt, s.depth, Status::Ok);
  EXPECT_TRUE(f.has_gt);
  EXPECT_TRUE(f.detected);
  EXPECT_EQ(f.tp, 5000);
  EXPECT_EQ(f.fp, 0);
  EXPECT_EQ(f.fn, 0);
  EXPECT_EQ(f.gt_with_depth, 3000);
  EXPECT_EQ(f.gt_without_depth, 2000);
  EXPECT_EQ(f.tp_without_depth, 2000);
  EXPECT_EQ(f.expanded, 2000);
  EXPECT_EQ(f.expanded_wrong, 0);
  ScoreSummary sum;
  sum.add(f);
  EXPECT_DOUBLE_EQ(sum.detection_rate(), 1.0);
  EXPECT_DOUBLE_EQ(sum.iou(), 1.0);
  EXPECT_DOUBLE_EQ(sum.expansion_error(), 0.0);
}

TEST(Evaluation, CountsFalseExpansionAndMissedFarGround) {
  Scene s;
  // Output: only the depth rows, plus a wrong expansion of 10 rows into the
  // non-traversable top.
  cv::Mat out = cv::Mat::zeros(100, 100, CV_8UC1);
  out.rowRange(70, 100).setTo(255);
  out.rowRange(30, 40).setTo(255);
  cv::Mat expanded = cv::Mat::zeros(100, 100, CV_8UC1);
  expanded.rowRange(30, 40).setTo(255);
  const FrameScore f = score_frame(out, expanded, s.gt, s.depth, Status::Ok);
  EXPECT_EQ(f.tp, 3000);
  EXPECT_EQ(f.fp, 1000);
  EXPECT_EQ(f.fn, 2000);
  EXPECT_EQ(f.tp_without_depth, 0);
  EXPECT_NEAR(f.precision(), 0.75, 1e-12);
  EXPECT_NEAR(f.recall(), 0.6, 1e-12);
  EXPECT_FALSE(f.detected);  // precision 0.75 < 0.9
  ScoreSummary sum;
  sum.add(f);
  EXPECT_DOUBLE_EQ(sum.expansion_error(), 1.0);
  EXPECT_DOUBLE_EQ(sum.recall_without_depth(), 0.0);
  EXPECT_DOUBLE_EQ(sum.recall_with_depth(), 1.0);
  EXPECT_NEAR(sum.iou(), 3000.0 / 6000.0, 1e-12);
}

TEST(Evaluation, FrameThatIsNotOkIsNeverADetection) {
  Scene s;
  const FrameScore f = score_frame(s.gt, cv::Mat(), s.gt, s.depth, Status::StaleImu);
  EXPECT_TRUE(f.has_gt);
  EXPECT_FALSE(f.detected);
}

TEST(Evaluation, FramesWithoutGroundDoNotCountForDetectionRate) {
  cv::Mat gt = cv::Mat::zeros(100, 100, CV_8UC1);
  gt.at<std::uint8_t>(0, 0) = 255;  // 1 px < 1 %
  const FrameScore f =
      score_frame(cv::Mat::zeros(100, 100, CV_8UC1), cv::Mat(), gt, cv::Mat(), Status::Ok);
  EXPECT_FALSE(f.has_gt);
  ScoreSummary sum;
  sum.add(f);
  EXPECT_EQ(sum.gt_frames, 0);
  EXPECT_EQ(sum.frames, 1);
}

TEST(Evaluation, DetectionRatePoolsFrames) {
  Scene s;
  ScoreSummary sum;
  for (int i = 0; i < 3; ++i) sum.add(score_frame(s.gt, cv::Mat(), s.gt, s.depth, Status::Ok));
  sum.add(score_frame(cv::Mat::zeros(100, 100, CV_8UC1), cv::Mat(), s.gt, s.depth, Status::Ok));
  EXPECT_DOUBLE_EQ(sum.detection_rate(), 0.75);
  EXPECT_NE(sum.to_json().find("\"detection_rate\": 0.75"), std::string::npos);
}

TEST(Evaluation, MismatchedSizesAreInputErrors) {
  Scene s;
  EXPECT_THROW(score_frame(cv::Mat::zeros(50, 50, CV_8UC1), cv::Mat(), s.gt, s.depth, Status::Ok),
               InputError);
  EXPECT_THROW(
      score_frame(cv::Mat::zeros(100, 100, CV_32FC1), cv::Mat(), s.gt, s.depth, Status::Ok),
      InputError);
  EXPECT_THROW(score_frame(s.gt, cv::Mat(), s.gt, cv::Mat::zeros(10, 10, CV_32FC1), Status::Ok),
               InputError);
}

// Virtual-scan scoring on hand-built scans (docs/evaluation.md, "Virtual
// scan").
constexpr float kN = VirtualScan::kNone;

VirtualScan make_scan(std::vector<float> body, std::vector<float> head, std::vector<float> drop,
                      std::vector<std::uint8_t> unknown, float from = -10.f, float bin = 2.f) {
  VirtualScan s;
  s.from_deg = from;
  s.bin_deg = bin;
  s.body = std::move(body);
  s.head = std::move(head);
  s.dropoff = std::move(drop);
  s.unknown = std::move(unknown);
  return s;
}

VirtualScan truth10() {
  return make_scan({1.0f, 2.0f, 3.0f, 3.5f, 4.0f, 4.5f, kN, kN, 0.5f, 2.5f},
                   {kN, 2.0f, kN, kN, kN, kN, kN, 2.9f, kN, kN},
                   {kN, kN, kN, kN, kN, kN, 1.5f, kN, kN, 3.5f}, std::vector<std::uint8_t>(10, 0));
}

TEST(ScanScore, CountsEveryCaseOfAHandBuiltScan) {
  // bin 0 within (1.1 vs 1.0, tol 0.15); 1 body and head within; 2 farther (3.5
  // > 3.0 + 0.3); 3 unknown; 4 nearer (3.0 < 4.0 - 0.4: a false near body); 5 a
  // head where there is none (false near head); 6 the drop-off found; 7 the
  // head at 2.9 missed; 8 within; 9 a drop-off reported at 2.0 where the
  // truth's is 3.5 m (beyond the judged 3 m, but a false near).
  const VirtualScan p =
      make_scan({1.1f, 2.0f, 3.5f, 0.2f, 3.0f, 4.5f, kN, kN, 0.5f, 2.5f},
                {kN, 2.1f, kN, kN, kN, 1.0f, kN, kN, kN, kN},
                {kN, kN, kN, kN, kN, kN, 1.6f, kN, kN, 2.0f}, {0, 0, 0, 1, 0, 0, 0, 0, 0, 0});
  const ScanScore s = score_scan(p, truth10());
  EXPECT_EQ(s.frames, 1);
  EXPECT_EQ(s.body_bins, 7);  // truth body <= 4 m: bins 0, 1, 2, 3, 4, 8, 9
  EXPECT_EQ(s.body_within, 4);
  EXPECT_EQ(s.body_farther, 1);
  EXPECT_EQ(s.body_nearer, 1);
  EXPECT_EQ(s.body_unknown, 1);
  EXPECT_EQ(s.head_bins, 2);
  EXPECT_EQ(s.head_detected, 1);
  EXPECT_EQ(s.dropoff_bins, 1);
  EXPECT_EQ(s.dropoff_detected, 1);
  EXPECT_EQ(s.known_bins, 9);
  EXPECT_EQ(s.false_near_body, 1);
  EXPECT_EQ(s.false_near_head, 1);
  EXPECT_EQ(s.false_near_dropoff, 1);
  EXPECT_EQ(s.false_near_any, 3);
  EXPECT_DOUBLE_EQ(s.body_within_rate(), 4.0 / 7.0);
  EXPECT_DOUBLE_EQ(s.body_farther_rate(), 1.0 / 7.0);
  EXPECT_DOUBLE_EQ(s.body_unknown_rate(), 1.0 / 7.0);
  EXPECT_DOUBLE_EQ(s.head_detection_rate(), 0.5);
  EXPECT_DOUBLE_EQ(s.dropoff_detection_rate(), 1.0);
  EXPECT_DOUBLE_EQ(s.false_near_rate(), 3.0 / 9.0);
  EXPECT_NE(s.to_json().find("\"head_detection_rate\": 0.5"), std::string::npos);
}

TEST(ScanScore, TrivialBaselinesScoreAsTheyShould) {
  const VirtualScan t = truth10();
  const ScanScore perfect = score_scan(t, t);
  EXPECT_DOUBLE_EQ(perfect.body_within_rate(), 1.0);
  EXPECT_DOUBLE_EQ(perfect.body_farther_rate(), 0.0);
  EXPECT_DOUBLE_EQ(perfect.head_detection_rate(), 1.0);
  EXPECT_DOUBLE_EQ(perfect.dropoff_detection_rate(), 1.0);
  EXPECT_DOUBLE_EQ(perfect.false_near_rate(), 0.0);
  // "I can't see" everywhere: nothing right, but nothing dangerous either.
  VirtualScan unknown;
  unknown.reset(10, -10.f, 2.f);
  const ScanScore u = score_scan(unknown, t);
  EXPECT_DOUBLE_EQ(u.body_within_rate(), 0.0);
  EXPECT_DOUBLE_EQ(u.body_farther_rate(), 0.0);
  EXPECT_DOUBLE_EQ(u.body_unknown_rate(), 1.0);
  EXPECT_DOUBLE_EQ(u.head_detection_rate(), 0.0);
  EXPECT_TRUE(std::isnan(u.false_near_rate()));
  EXPECT_NE(u.to_json().find("\"false_near_rate\": null"), std::string::npos);
  // "All clear" everywhere: every judged body bin is the dangerous error.
  VirtualScan clear = unknown;
  std::fill(clear.unknown.begin(), clear.unknown.end(), std::uint8_t{0});
  const ScanScore c = score_scan(clear, t);
  EXPECT_DOUBLE_EQ(c.body_within_rate(), 0.0);
  EXPECT_DOUBLE_EQ(c.body_farther_rate(), 1.0);
  EXPECT_DOUBLE_EQ(c.head_detection_rate(), 0.0);
  EXPECT_DOUBLE_EQ(c.false_near_rate(), 0.0);
  // "Wall at 0.5 m" everywhere: every bin a false near except bin 8 (truth
  // 0.5).
  VirtualScan wall = clear;
  std::fill(wall.body.begin(), wall.body.end(), 0.5f);
  const ScanScore w = score_scan(wall, t);
  EXPECT_EQ(w.false_near_body, 9);
  EXPECT_DOUBLE_EQ(w.false_near_rate(), 0.9);
  ScanScore pooled = perfect;
  pooled.add(c);
  EXPECT_EQ(pooled.frames, 2);
  EXPECT_DOUBLE_EQ(pooled.body_farther_rate(), 0.5);
}

TEST(ScanScore, PredictedBinsAreMatchedByBearingAndMissingOnesAreUnknown) {
  const VirtualScan t = truth10();  // bins of 2 deg from -10
  // Predicted in 1 deg bins from -8: truth bins 0 (centre -9) has no predicted
  // bin -> unknown; truth bin i > 0 maps to predicted bin 2 i - 1 (centre of
  // [-10 + 2 i, ...) + 1 deg).
  VirtualScan p;
  p.reset(18, -8.f, 1.f);
  std::fill(p.unknown.begin(), p.unknown.end(), std::uint8_t{0});
  for (int i = 1; i < 10; ++i) {
    p.body[static_cast<std::size_t>(2 * i - 1)] = t.body[static_cast<std::size_t>(i)];
    p.head[static_cast<std::size_t>(2 * i - 1)] = t.head[static_cast<std::size_t>(i)];
    p.dropoff[static_cast<std::size_t>(2 * i - 1)] = t.dropoff[static_cast<std::size_t>(i)];
  }
  const ScanScore s = score_scan(p, t);
  EXPECT_EQ(s.body_unknown, 1);
  EXPECT_EQ(s.body_within, 6);
  EXPECT_EQ(s.known_bins, 9);
  EXPECT_EQ(s.false_near_any, 0);
  EXPECT_DOUBLE_EQ(s.head_detection_rate(), 1.0);
}

TEST(ScanScore, MalformedScansAreInputErrors) {
  const VirtualScan t = truth10();
  VirtualScan bad = t;
  bad.head.pop_back();
  EXPECT_THROW(score_scan(bad, t), InputError);
  EXPECT_THROW(score_scan(t, bad), InputError);
  VirtualScan empty;
  EXPECT_THROW(score_scan(t, empty), InputError);
  bad = t;
  bad.bin_deg = 0.f;
  EXPECT_THROW(score_scan(bad, t), InputError);
}

// Cue scoring (docs/evaluation.md, "Direction cues"): 2 sectors over a 20 deg FOV, a truth of 10
// bins of 2 deg (5 per sector).
Cue ok_cue(float length) {
  Cue c;
  c.state = CueState::Ok;
  c.length_m = length;
  return c;
}

TEST(CueScore, AnOkCuePastMostOfItsSectorsHazardsIsAFalseClear) {
  // Left sector (bins 0-4): hazards at 2 m in 4 of 5 bins (a body, an overhang, a drop-off edge,
  // a body), the fifth clear. Right sector (5-9): 2 m in 3 of 5.
  const VirtualScan truth = make_scan(
      {2.f, kN, kN, 2.f, kN, 2.f, 2.f, 2.f, kN, kN}, {kN, 2.f, kN, kN, kN, kN, kN, kN, kN, kN},
      {kN, kN, 2.f, kN, kN, kN, kN, kN, kN, kN}, std::vector<std::uint8_t>(10, 0));
  // Margin max(0.3, 10 %): 2.3 m is not yet past 2 m, 2.35 m is.
  CueScore s = score_cues({ok_cue(2.3f), ok_cue(9.f)}, truth, 20.f);
  EXPECT_EQ(s.ok, 2);
  EXPECT_EQ(s.false_clear, 0);  // left: not past; right: 3 of 5 < three quarters
  s = score_cues({ok_cue(2.35f), ok_cue(9.f)}, truth, 20.f);
  EXPECT_EQ(s.false_clear, 1);
  EXPECT_DOUBLE_EQ(s.false_clear_rate(), 0.5);
  // Hazards beyond kScanBodyRange (4 m) are not judged: the truth moved to 4.5 m.
  VirtualScan far = truth;
  for (auto* v : {&far.body, &far.head, &far.dropoff})
    for (float& d : *v)
      if (d < kN) d = 4.5f;
  EXPECT_EQ(score_cues({ok_cue(9.f), ok_cue(9.f)}, far, 20.f).false_clear, 0);
  // Blocked and Unknown cues are counted, never as false clears.
  Cue blocked, unknown;
  blocked.state = CueState::Blocked;
  unknown.state = CueState::Unknown;
  s = score_cues({blocked, unknown}, truth, 20.f);
  EXPECT_EQ(s.ok, 0);
  EXPECT_EQ(s.blocked, 1);
  EXPECT_EQ(s.unknown, 1);
  EXPECT_TRUE(std::isnan(s.false_clear_rate()));
  EXPECT_DOUBLE_EQ(s.unknown_rate(), 0.5);
  s.add(score_cues({ok_cue(2.35f), ok_cue(9.f)}, truth, 20.f));
  EXPECT_EQ(s.frames, 2);
  EXPECT_DOUBLE_EQ(s.false_clear_rate(), 0.5);
  EXPECT_NE(s.to_json().find("\"false_clear\": 1"), std::string::npos) << s.to_json();
}

TEST(CueScore, BadTruthOrFovAreInputErrors) {
  const VirtualScan t = truth10();
  EXPECT_THROW(score_cues({ok_cue(1.f)}, VirtualScan{}, 20.f), InputError);
  EXPECT_THROW(score_cues({ok_cue(1.f)}, t, 0.f), InputError);
  EXPECT_THROW(score_cues({ok_cue(1.f)}, t, 180.f), InputError);
  VirtualScan bad = t;
  bad.head.pop_back();
  EXPECT_THROW(score_cues({ok_cue(1.f)}, bad, 20.f), InputError);
}

}  // namespace
}  // namespace trav
