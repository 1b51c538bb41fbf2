// The virtual scan on real Kinect v1 frames (issue 10 §4: "the desk, chairs and people there are
// obstacles with depth -- check them by hand"): NYU Depth v2's home (../shared/data/
// rgbd_slambook_nyu_home, five views of a dining and living room). The furniture was labelled by
// eye in the colour images before the pipeline was run on them: a rectangle on each object's near
// face (a chair's back, the wing armchair, the sideboard, the sofa, the table's edge, a wall), and
// the floor sectors open to the back of the room. The truth in a scan bin is the frame's own depth
// inside the label's rectangle, in the world frame of a hand-picked floor patch's gravity
// (tests/real_frame.hpp): the nearest 5 % of the label's points whose bearing falls in the bin.
// The measured depth is the truth here; what is tested is everything after it (ground, histogram,
// objects, the scan).
//
// Asserted over the bins wholly inside a label (truth within 4.5 m): never a body reported farther
// than the truth by more than max(0.15 m, 10 %) (the dangerous error); over all frames, of the
// bins that are known, >= 85 % within that tolerance (or nearer where another labelled object is
// nearer in the bin), and at most 40 % of the labelled bins unknown (bodies cut by the lower edge
// of the view are honestly unknown); over the open sectors, no body nearer than the sector is open;
// no direction cue Ok past labelled furniture (score_cues on the labels as truth).
// Set TRAV_TEST_DUMP_DIR to write each frame with its labels and the scan drawn on it.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "real_frame.hpp"
#include "traversable/attitude_estimator.hpp"
#include "traversable/evaluation.hpp"
#include "traversable/pipeline.hpp"

namespace trav {
namespace {

struct Thing {
  cv::Rect rect;     // on the object's near face (body), or on the open floor (open sector)
  const char* what;  // for messages
};

struct Open {
  int u0, u1;       // image columns of a sector open to the back of the room
  float open_to_m;  // no body nearer than this in those columns (judged by eye, conservative)
  const char* what;
};

struct LabelledFrame {
  std::string name, color_path, depth_path;
  double depth_scale;  // metres per depth unit
  CameraIntrinsics K;
  std::vector<cv::Rect> fit_floor;
  std::vector<Thing> bodies;
  std::vector<Open> open;
};

const CameraIntrinsics kNyuHome{640, 480, 518.0, 519.0, 325.5, 253.5, {}};
const CameraIntrinsics kTumFr1{640, 480, 535.4, 539.2, 320.1, 247.6, {}};  // Open3D's sample
const CameraIntrinsics kTumFr2{640, 480, 520.9, 521.0, 325.1, 249.7, {}};  // slambook's desk

// The measured points in `r` as world-frame bearings (deg) and horizontal distances (m).
struct LabelPoints {
  std::vector<float> bearing, range;
  float from_deg = 0.f, to_deg = 0.f;  // 5-95 % of the bearings
  bool ok = false;
  // Truth in one bin: the nearest 5 % of the label's points within [b0, b1); < 0 if < 30 there.
  float nearest_in(float b0, float b1) const {
    std::vector<float> r;
    for (std::size_t i = 0; i < bearing.size(); ++i) {
      if (bearing[i] >= b0 && bearing[i] < b1) r.push_back(range[i]);
    }
    if (r.size() < 30) return -1.f;
    std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 20), r.end());
    return r[r.size() / 20];
  }
};

LabelPoints points_of(const cv::Mat& depth, const CameraIntrinsics& K, const Eigen::Matrix3f& R,
                      const cv::Rect& r) {
  LabelPoints lp;
  for (int v = r.y; v < r.y + r.height; ++v) {
    for (int u = r.x; u < r.x + r.width; ++u) {
      const float z = depth.at<float>(v, u);
      if (!(z > 0.f)) continue;
      const Eigen::Vector3f pc(static_cast<float>((u - K.cx) / K.fx) * z,
                               static_cast<float>((v - K.cy) / K.fy) * z, z);
      const Eigen::Vector3f pw = R * pc;  // x right, y forward, z up
      lp.bearing.push_back(std::atan2(pw.x(), pw.y()) * 180.f / static_cast<float>(M_PI));
      lp.range.push_back(std::hypot(pw.x(), pw.y()));
    }
  }
  if (lp.bearing.size() < 100) return lp;
  std::vector<float> b = lp.bearing;
  std::sort(b.begin(), b.end());
  lp.from_deg = b[b.size() / 20];
  lp.to_deg = b[b.size() * 19 / 20];
  lp.ok = true;
  return lp;
}

// Labels are judged out to 4.5 m: the Kinect's depth is used to 5 m along the axis (d2), and the
// issue's figures are for bodies within 4 m.
constexpr float kJudgedToM = 4.5f;

float tolerance(float d) { return std::max(0.15f, 0.1f * d); }

struct Tally {
  int bins = 0, within = 0, nearer_other = 0, unknown = 0, farther = 0, false_near = 0,
      open_bins = 0;
  // Ok cues, and those that are false clears (below), with the scan's cue rules and without
  int ok_cues = 0, false_clear = 0, ok_cues_off = 0, false_clear_off = 0;
};

// The labels' truth in scan bin [b0, b1): the nearest of the labels' nearest there, < 0 if none.
float labelled_nearest(const std::vector<LabelPoints>& labels, float b0, float b1) {
  float best = -1.f;
  for (const LabelPoints& lp : labels) {
    const float t = lp.nearest_in(b0, b1);
    if (t > 0.f && (best < 0.f || t < best)) best = t;
  }
  return best;
}

// The labels as a truth scan in the pipeline scan's bins (a body where a label holds points,
// nothing elsewhere), for score_cues: an Ok cue is a false clear where three quarters of its
// sector's bins hold a label nearer than its length (docs/evaluation.md, "Direction cues").
VirtualScan labelled_truth(const VirtualScan& scan, const std::vector<LabelPoints>& labels) {
  VirtualScan truth;
  truth.reset(scan.bins(), scan.from_deg, scan.bin_deg);
  std::fill(truth.unknown.begin(), truth.unknown.end(), std::uint8_t{0});
  for (int i = 0; i < scan.bins(); ++i) {
    const float c = scan.centre_deg(i);
    const float t = labelled_nearest(labels, c - 0.5f * scan.bin_deg, c + 0.5f * scan.bin_deg);
    if (t > 0.f) truth.body[static_cast<std::size_t>(i)] = t;
  }
  return truth;
}

void check_frame(const LabelledFrame& lf, Tally& total) {
  SCOPED_TRACE(lf.name);
  const cv::Mat color = cv::imread(test::data_path(lf.color_path), cv::IMREAD_COLOR);
  const cv::Mat raw = cv::imread(test::data_path(lf.depth_path), cv::IMREAD_ANYDEPTH);
  ASSERT_FALSE(color.empty()) << lf.color_path;
  ASSERT_EQ(raw.type(), CV_16UC1) << lf.depth_path;
  cv::Mat depth;
  raw.convertTo(depth, CV_32FC1, lf.depth_scale);
  Eigen::Vector3f up;
  float height = 0.f;
  ASSERT_TRUE(test::fit_floor(depth, lf.K, lf.fit_floor, up, height));
  const Eigen::Matrix3f R = AttitudeEstimator::from_up_in_camera(up);

  Calibration calib;
  calib.color = lf.K;
  calib.camera_height = std::round(height * 10.f) / 10.f;
  Pipeline pipeline(calib, Pipeline::Params::indoor());
  // The same without the scan's cue rules (DirectionSonifier::Params::scan_caps_length and
  // max_unknown_scan_fraction), for the cue figures' "off" column.
  Pipeline::Params off_params = Pipeline::Params::indoor();
  off_params.sonify.scan_caps_length = false;
  off_params.sonify.max_unknown_scan_fraction = 1.f;
  Pipeline pipeline_off(calib, off_params);
  Pipeline::FrameResult r;
  std::vector<Cue> cues_off;
  for (int i = 0; i < 4; ++i) {  // a still wearer: the same frame four times at 30 fps
    FrameSet f;
    f.stamp = 10 * kNanosPerSecond + i * kNanosPerSecond / 30;
    f.stamp_str = std::to_string(f.stamp);
    f.color = color;
    f.depth = depth;
    test::add_still_imu(f, up);
    r = pipeline.process(f);
    ASSERT_EQ(r.status, Status::Ok) << r.reason;
    cues_off = pipeline_off.process(f).cues;
  }
  const VirtualScan& scan = r.scan;
  ASSERT_GT(scan.bins(), 0);

  std::vector<LabelPoints> labels;
  for (const Thing& t : lf.bodies) {
    labels.push_back(points_of(depth, lf.K, R, t.rect));
    ASSERT_TRUE(labels.back().ok) << t.what << ": too few measured points in its rectangle";
  }
  std::printf("%s: camera %.2f m above the floor, %zu obstacles\n", lf.name.c_str(), height,
              r.obstacles.size());
  Tally t;
  for (std::size_t k = 0; k < labels.size(); ++k) {
    const LabelPoints& lp = labels[k];
    std::printf("  %-34s %6.1f..%6.1f deg, truth/scan:", lf.bodies[k].what, lp.from_deg, lp.to_deg);
    for (int i = 0; i < scan.bins(); ++i) {
      const float c = scan.centre_deg(i);
      const float b0 = c - 0.5f * scan.bin_deg, b1 = c + 0.5f * scan.bin_deg;
      if (b0 < lp.from_deg || b1 > lp.to_deg) continue;  // the bin wholly inside the label
      const float truth = lp.nearest_in(b0, b1);
      if (truth < 0.f || truth > kJudgedToM) continue;
      ++t.bins;
      const std::size_t ii = static_cast<std::size_t>(i);
      if (scan.unknown[ii]) {
        ++t.unknown;
        std::printf(" %.2f/?", truth);
        continue;
      }
      const float b = scan.body[ii];
      std::printf(" %.2f/%.2f", truth, b);
      if (b > truth + tolerance(truth)) {
        ++t.farther;
        ADD_FAILURE() << lf.bodies[k].what << ": bin " << i << " (" << c << " deg) reads body " << b
                      << " m, the label's nearest there is " << truth << " m";
      } else if (b >= truth - tolerance(truth)) {
        ++t.within;
      } else {
        // Nearer: right if another labelled object is nearer in this bin.
        bool other = false;
        for (std::size_t j = 0; j < labels.size(); ++j) {
          const float tj = j == k ? -1.f : labels[j].nearest_in(b0, b1);
          other = other || (tj > 0.f && tj < truth && b >= tj - tolerance(tj));
        }
        if (other) {
          ++t.nearer_other;
        } else {
          ++t.false_near;
          std::printf("(near)");
        }
      }
    }
    std::printf("\n");
  }
  for (const Open& o : lf.open) {
    const float b0 = std::atan2(o.u0 - lf.K.cx, lf.K.fx) * 180.f / static_cast<float>(M_PI);
    const float b1 = std::atan2(o.u1 - lf.K.cx, lf.K.fx) * 180.f / static_cast<float>(M_PI);
    std::printf("  open %-29s %6.1f..%6.1f deg, to %.1f m:", o.what, b0, b1, o.open_to_m);
    for (int i = 0; i < scan.bins(); ++i) {
      const float c = scan.centre_deg(i);
      if (c < b0 + 0.5f * scan.bin_deg || c > b1 - 0.5f * scan.bin_deg) continue;
      ++t.open_bins;
      const std::size_t ii = static_cast<std::size_t>(i);
      std::printf(scan.unknown[ii] ? " ?" : " %.2f", scan.body[ii]);
      if (!scan.unknown[ii]) {
        EXPECT_GE(scan.body[ii], o.open_to_m)
            << o.what << ": a body at " << scan.body[ii] << " m in bin " << i << " (" << c
            << " deg), open to " << o.open_to_m << " m";
      }
    }
    std::printf("\n");
  }
  EXPECT_EQ(t.farther, 0);
  const float hfov = static_cast<float>(lf.K.hfov_deg());
  const VirtualScan truth = labelled_truth(scan, labels);
  const CueScore on = score_cues(r.cues, truth, hfov), off = score_cues(cues_off, truth, hfov);
  t.ok_cues = static_cast<int>(on.ok);
  t.false_clear = static_cast<int>(on.false_clear);
  t.ok_cues_off = static_cast<int>(off.ok);
  t.false_clear_off = static_cast<int>(off.false_clear);
  std::printf(
      "  bins %d: within %d, nearer (another object) %d, unknown %d, farther %d, false "
      "near %d; cues (length m, U unknown, B blocked):",
      t.bins, t.within, t.nearer_other, t.unknown, t.farther, t.false_near);
  for (std::size_t k = 0; k < r.cues.size(); ++k) {
    const Cue& c = r.cues[k];
    if (c.state == CueState::Ok) {
      std::printf(" %.2f", c.length_m);
    } else {
      std::printf(" %s", c.state == CueState::Unknown ? "U" : "B");
    }
    std::printf(cues_off[k].state == CueState::Ok ? " (%.2f)" : " (-)", cues_off[k].length_m);
  }
  std::printf("; false clear %d of %d Ok (without the scan's rules %d of %d)\n", t.false_clear,
              t.ok_cues, t.false_clear_off, t.ok_cues_off);
  total.bins += t.bins;
  total.within += t.within;
  total.nearer_other += t.nearer_other;
  total.unknown += t.unknown;
  total.farther += t.farther;
  total.false_near += t.false_near;
  total.open_bins += t.open_bins;
  total.ok_cues += t.ok_cues;
  total.false_clear += t.false_clear;
  total.ok_cues_off += t.ok_cues_off;
  total.false_clear_off += t.false_clear_off;

  if (const char* dir = std::getenv("TRAV_TEST_DUMP_DIR")) {
    cv::Mat vis = color.clone();
    for (const Thing& th : lf.bodies) cv::rectangle(vis, th.rect, {0, 200, 255}, 2);
    for (const Open& o : lf.open)
      cv::rectangle(vis, {o.u0, 0}, {o.u1, 10}, {0, 255, 0}, cv::FILLED);
    for (int i = 0; i < scan.bins(); ++i) {
      const std::size_t ii = static_cast<std::size_t>(i);
      const int u =
          static_cast<int>(lf.K.cx + lf.K.fx * std::tan(scan.centre_deg(i) * M_PI / 180.0));
      if (u < 0 || u >= vis.cols) continue;
      const std::string txt = scan.unknown[ii]               ? "?"
                              : std::isfinite(scan.body[ii]) ? cv::format("%.1f", scan.body[ii])
                                                             : "-";
      cv::putText(vis, txt, {u - 8, 30 + 14 * (i % 2)}, cv::FONT_HERSHEY_PLAIN, 0.9, {255, 0, 255},
                  1);
    }
    cv::imwrite(std::string(dir) + "/scan_" + lf.name + ".png", vis);
  }
}

Tally run_frames(const std::vector<LabelledFrame>& frames) {
  Tally total;
  for (const LabelledFrame& lf : frames) check_frame(lf, total);
  std::printf(
      "all frames: %d labelled bins, within %d, nearer (another object) %d, unknown %d, "
      "farther %d, false near %d; %d open bins; cues: %d false clear of %d Ok (without the "
      "scan's rules %d of %d)\n",
      total.bins, total.within, total.nearer_other, total.unknown, total.farther, total.false_near,
      total.open_bins, total.false_clear, total.ok_cues, total.false_clear_off, total.ok_cues_off);
  return total;
}

TEST(ObstacleScanReal, NyuHomeFurnitureIsWhereTheDepthSaysAndNeverFarther) {
  const std::vector<LabelledFrame> frames = {
      {"nyu_home_1",
       "rgbd_slambook_nyu_home/color/1.png",
       "rgbd_slambook_nyu_home/depth/1.pgm",
       1e-3,
       kNyuHome,
       {cv::Rect(30, 380, 170, 80)},
       {{cv::Rect(360, 275, 130, 140), "chair back, nearest"},
        {cv::Rect(240, 245, 85, 150), "chair back, left of the table"},
        {cv::Rect(195, 215, 55, 150), "chair back, far left of the table"},
        {cv::Rect(505, 320, 120, 110), "table's near edge, right"},
        {cv::Rect(125, 155, 75, 120), "wing armchair"},
        {cv::Rect(12, 240, 45, 140), "cabinet, far left"}},
       {}},
      {"nyu_home_2",
       "rgbd_slambook_nyu_home/color/2.png",
       "rgbd_slambook_nyu_home/depth/2.pgm",
       1e-3,
       kNyuHome,
       {cv::Rect(310, 300, 130, 90)},
       {{cv::Rect(200, 215, 95, 170), "sideboard"},
        {cv::Rect(378, 145, 75, 140), "wing armchair"},
        {cv::Rect(455, 215, 95, 250), "chair, near right"},
        {cv::Rect(510, 170, 75, 55), "chair, far right"},
        {cv::Rect(60, 40, 120, 380), "door frame and wall, left"}},
       {{310, 360, 3.5f, "floor to the chest of drawers"}}},
      {"nyu_home_3",
       "rgbd_slambook_nyu_home/color/3.png",
       "rgbd_slambook_nyu_home/depth/3.pgm",
       1e-3,
       kNyuHome,
       {cv::Rect(260, 330, 180, 100)},
       {{cv::Rect(90, 220, 150, 245), "sideboard"},
        {cv::Rect(335, 140, 115, 170), "wing armchair"},
        {cv::Rect(460, 240, 120, 225), "chair, near right"},
        {cv::Rect(222, 152, 68, 78), "chest of drawers"}},
       {{250, 320, 3.0f, "floor to the chest of drawers"}}},
      {"nyu_home_4",
       "rgbd_slambook_nyu_home/color/4.png",
       "rgbd_slambook_nyu_home/depth/4.pgm",
       1e-3,
       kNyuHome,
       {cv::Rect(180, 380, 250, 80)},
       {{cv::Rect(280, 130, 155, 215), "wing armchair"},
        {cv::Rect(12, 235, 165, 230), "sideboard"},
        {cv::Rect(425, 165, 90, 100), "sofa"},
        {cv::Rect(510, 170, 110, 295), "chair, near right"}},
       {{185, 265, 2.8f, "floor to the chest of drawers"}}},
      {"nyu_home_5",
       "rgbd_slambook_nyu_home/color/5.png",
       "rgbd_slambook_nyu_home/depth/5.pgm",
       1e-3,
       kNyuHome,
       {cv::Rect(240, 390, 90, 70), cv::Rect(360, 400, 200, 60)},
       {{cv::Rect(310, 110, 175, 235), "wing armchair"},
        {cv::Rect(12, 235, 205, 230), "sideboard"},
        {cv::Rect(462, 135, 165, 120), "sofa"}},
       {{225, 295, 2.8f, "floor to the chest of drawers"}}},
  };
  const Tally total = run_frames(frames);
  EXPECT_EQ(total.farther, 0);
  ASSERT_GT(total.bins, 60);
  const int known = total.bins - total.unknown;
  EXPECT_GE(total.within + total.nearer_other, 0.85 * known);
  EXPECT_LE(total.unknown, 0.4 * total.bins);
  EXPECT_EQ(total.false_clear, 0);
}

// TUM (Kinect v1, other rooms, other intrinsics): the fr1 office's desk with a red office chair
// and a yellow stool in front of it; the fr2 hall's desk seen from behind it, close up.
TEST(ObstacleScanReal, TumDesksAndChairs) {
  const std::vector<LabelledFrame> frames = {
      {"tum_office",
       "rgbd_open3d_samples/tum/TUM_color.png",
       "rgbd_open3d_samples/tum/TUM_depth.png",
       1.0 / 5000.0,
       kTumFr1,
       {cv::Rect(250, 400, 120, 70), cv::Rect(560, 380, 70, 80)},
       {{cv::Rect(10, 270, 215, 140), "red office chair"},
        {cv::Rect(400, 235, 125, 90), "yellow stool"},
        {cv::Rect(40, 222, 580, 26), "desk's front edge"}},
       {}},
      {"tum_desk",
       "rgbd_slambook_tum_desk/1.png",
       "rgbd_slambook_tum_desk/1_depth.png",
       1.0 / 5000.0,
       kTumFr2,
       {cv::Rect(500, 110, 120, 80)},
       {{cv::Rect(10, 365, 620, 35), "desk's front edge"}},
       {}},
  };
  const Tally total = run_frames(frames);
  EXPECT_EQ(total.farther, 0);
  ASSERT_GT(total.bins, 15);
  const int known = total.bins - total.unknown;
  EXPECT_GE(total.within + total.nearer_other, 0.85 * known);
  EXPECT_LE(total.unknown, 0.4 * total.bins);
  EXPECT_EQ(total.false_clear, 0);
}

}  // namespace
}  // namespace trav
