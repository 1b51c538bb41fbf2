// DoorDetector on the real RGB-D frames of ../shared/data (issue 13 §3): every door and door-like
// thing in them was found by eye and labelled by hand below (image columns of the jambs; labelled
// in the frames before the detector was run on them). The frames have no IMU log: gravity comes
// from a hand-picked floor region (tests/real_frame.hpp). A still wearer: each frame is given to
// the pipeline as four consecutive frames, so a door can be confirmed
// (DoorDetector::confirm_frames).
//
// None of the 9 doors in this data is one the recall target covers (within 5 m, the opening
// fully in view): the NYU doors stand behind an armchair at 3.4-4.5 m, the SUN3D corridor's doors
// are beyond 5 m or cut by the image's top edge. They are labelled `partial`: found or not, both
// pass (docs/stages/doors.md has what was found and why). Asserted is precision: no door reported
// where none is, and none on a door-like thing (cabinets, a chest of drawers, a mirror, a
// fireplace).
//
// Set TRAV_TEST_DUMP_DIR to write an overlay per frame (labels, detected doors) for a person to
// look at.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "real_frame.hpp"
#include "traversable/pipeline.hpp"

namespace trav {
namespace {

enum class Depth { Mm, MmBitRotated, Tum5000 };

struct Label {
  int u0, u1;        // image columns of the jambs (left, right)
  const char* what;  // door, or the distractor's name
};

struct DoorFrame {
  std::string name;
  std::string color_path, depth_path;
  Depth depth_format;
  CameraIntrinsics K;
  std::vector<cv::Rect> fit_floor;
  std::vector<Label> partial;  // doors partly out of view, occluded or far: may or may not be found
  std::vector<Label> distractors;  // door-like things that are not doors
};

cv::Mat read_depth_m(const DoorFrame& df) {
  const cv::Mat raw = cv::imread(test::data_path(df.depth_path), cv::IMREAD_ANYDEPTH);
  if (raw.empty() || raw.type() != CV_16UC1) return {};
  cv::Mat mm = raw.clone();
  if (df.depth_format == Depth::MmBitRotated) {
    // SUN3D stores millimetres rotated left by 3 bits.
    for (int v = 0; v < mm.rows; ++v) {
      auto* row = mm.ptr<std::uint16_t>(v);
      for (int u = 0; u < mm.cols; ++u) {
        row[u] = static_cast<std::uint16_t>((row[u] >> 3) | (row[u] << 13));
      }
    }
  }
  cv::Mat depth;
  mm.convertTo(depth, CV_32FC1, df.depth_format == Depth::Tum5000 ? 1.0 / 5000.0 : 1e-3);
  return depth;
}

float bearing_of_column(const CameraIntrinsics& K, double u) {
  return static_cast<float>(std::atan2(u - K.cx, K.fx) * 180.0 / M_PI);
}

std::vector<Door> run_frames(const DoorFrame& df, cv::Mat* color_out) {
  const cv::Mat color = cv::imread(test::data_path(df.color_path), cv::IMREAD_COLOR);
  const cv::Mat depth = read_depth_m(df);
  EXPECT_FALSE(color.empty()) << df.color_path;
  EXPECT_FALSE(depth.empty()) << df.depth_path;
  if (color.empty() || depth.empty()) return {};
  Eigen::Vector3f up;
  float height = 0.f;
  EXPECT_TRUE(test::fit_floor(depth, df.K, df.fit_floor, up, height));
  Calibration calib;
  calib.color = df.K;
  calib.camera_height = std::round(height * 10.f) / 10.f;
  Pipeline::Params p = Pipeline::Params::indoor();
  p.detect_doors = true;
  Pipeline pipeline(calib, p);
  std::vector<Door> doors;
  for (int i = 0; i < 4; ++i) {
    FrameSet f;
    f.stamp = 10 * kNanosPerSecond + i * kNanosPerSecond / 30;  // 30 fps
    f.stamp_str = std::to_string(f.stamp);
    f.color = color;
    f.depth = depth;
    test::add_still_imu(f, up);
    const Pipeline::FrameResult& r = pipeline.process(f);
    EXPECT_EQ(r.status, Status::Ok) << df.name << ": " << r.reason;
    doors = r.doors;
  }
  if (color_out != nullptr) *color_out = color;
  std::printf("%s: camera height %.2f m, %zu doors\n", df.name.c_str(), height, doors.size());
  for (const auto* labels : {&df.partial, &df.distractors}) {
    for (const Label& l : *labels) {
      std::vector<float> z;
      for (int v = 120; v < 300; ++v) {
        for (int u = l.u0; u <= l.u1; ++u) {
          if (depth.at<float>(v, u) > 0.f) z.push_back(depth.at<float>(v, u));
        }
      }
      std::sort(z.begin(), z.end());
      std::printf(
          "  label %-45s columns %3d-%3d bearing %6.1f..%6.1f deg, depth p10/p50 %.2f/%.2f m\n",
          l.what, l.u0, l.u1, bearing_of_column(df.K, l.u0), bearing_of_column(df.K, l.u1),
          z.empty() ? 0.f : z[z.size() / 10], z.empty() ? 0.f : z[z.size() / 2]);
    }
  }
  for (const Door& d : doors) {
    std::printf("  door bearing %.1f deg, %.2f m, width %.2f m, height %.2f m, %s\n", d.bearing_deg,
                d.distance_m, d.width_m, d.height_m, to_string(d.state));
  }
  return doors;
}

bool bearing_in(const Door& d, const CameraIntrinsics& K, const Label& l, float margin_deg) {
  return d.bearing_deg >= bearing_of_column(K, l.u0) - margin_deg &&
         d.bearing_deg <= bearing_of_column(K, l.u1) + margin_deg;
}

void check_frame(const DoorFrame& df) {
  SCOPED_TRACE(df.name);
  cv::Mat color;
  const std::vector<Door> doors = run_frames(df, &color);
  // 3 deg: the bearing of a column is the camera's; the door's is taken in the world's horizontal
  // plane at the opening's half height, which a pitched camera sees off its centre row.
  constexpr float kMarginDeg = 3.f;
  for (const Door& d : doors) {
    bool labelled = false;
    for (const Label& l : df.partial) labelled = labelled || bearing_in(d, df.K, l, kMarginDeg);
    EXPECT_TRUE(labelled) << "a door at " << d.bearing_deg << " deg, " << d.distance_m
                          << " m where none is";
    for (const Label& l : df.distractors) {
      EXPECT_FALSE(bearing_in(d, df.K, l, -1.f))
          << "the " << l.what << " at columns " << l.u0 << "-" << l.u1 << " called a door";
    }
  }
  if (const char* dir = std::getenv("TRAV_TEST_DUMP_DIR")) {
    cv::Mat vis = color.clone();
    for (const Label& l : df.partial)
      cv::rectangle(vis, {l.u0, 0}, {l.u1, 12}, {0, 200, 255}, cv::FILLED);
    for (const Label& l : df.distractors)
      cv::rectangle(vis, {l.u0, 0}, {l.u1, 12}, {0, 0, 255}, cv::FILLED);
    for (const Door& d : doors) {
      const int u = static_cast<int>(df.K.cx + df.K.fx * std::tan(d.bearing_deg * M_PI / 180.0));
      cv::line(vis, {u, 14}, {u, vis.rows - 1}, {255, 0, 255}, 2);
    }
    cv::imwrite(std::string(dir) + "/doors_" + df.name + ".png", vis);
  }
}

const CameraIntrinsics kNyuHome{640, 480, 518.0, 519.0, 325.5, 253.5, {}};

// SUN3D corridor (Kinect-class; Open3D's sample, PrimeSense default intrinsics): doors in the left
// wall, tall filing cabinets and cubicle panels on the right, kitchen cabinets at the far end.
TEST(DoorDetectorReal, SunCorridor) {
  check_frame({"sun_corridor",
               "rgbd_open3d_samples/sun/SUN_color.jpg",
               "rgbd_open3d_samples/sun/SUN_depth.png",
               Depth::MmBitRotated,
               {640, 480, 525.0, 525.0, 319.5, 239.5, {}},
               {cv::Rect(200, 390, 130, 80)},
               {{180, 208, "left-wall door, dark wooden frame, 5.3 m"},
                {0, 110, "nearest left-wall door (top out of view)"},
                {226, 242, "far left-wall door"},
                {316, 328, "door at the far end, right"}},
               {{372, 500, "filing cabinets"}, {246, 310, "kitchen cabinets"}}});
}

// NYU home (Kinect v1, registered depth), the same room from five places: a white door and the dark
// front door side by side at the back (3.4-4.5 m, their feet behind a wing armchair), a kitchen
// doorway, a china cabinet, chests of drawers, a sideboard, a mirror, a fireplace, framed pictures.
TEST(DoorDetectorReal, NyuHomeDiningRoom) {
  check_frame({"nyu_home_1",
               "rgbd_slambook_nyu_home/color/1.png",
               "rgbd_slambook_nyu_home/depth/1.pgm",
               Depth::Mm,
               kNyuHome,
               {cv::Rect(30, 380, 170, 80)},
               {{140, 195, "white door"}, {197, 226, "dark front door"}},
               {{462, 562, "china cabinet"}, {15, 100, "chest of drawers"}, {97, 133, "picture"}}});
}

TEST(DoorDetectorReal, NyuHomeHall) {
  check_frame({"nyu_home_2",
               "rgbd_slambook_nyu_home/color/2.png",
               "rgbd_slambook_nyu_home/depth/2.pgm",
               Depth::Mm,
               kNyuHome,
               {cv::Rect(310, 300, 130, 90)},
               {{0, 190, "kitchen doorway, nearest (top out of view)"},
                {393, 450, "white door"},
                {450, 472, "dark front door"}},
               {{196, 300, "sideboard"}, {282, 345, "chest of drawers"}}});
}

TEST(DoorDetectorReal, NyuHomeArmchair) {
  check_frame({"nyu_home_3",
               "rgbd_slambook_nyu_home/color/3.png",
               "rgbd_slambook_nyu_home/depth/3.pgm",
               Depth::Mm,
               kNyuHome,
               {cv::Rect(260, 330, 180, 100)},
               {{343, 400, "white door, foot behind the armchair"}, {403, 428, "dark front door"}},
               {{132, 198, "mirror"}, {220, 296, "chest of drawers"}}});
}

TEST(DoorDetectorReal, NyuHomeFireplace) {
  check_frame({"nyu_home_5",
               "rgbd_slambook_nyu_home/color/5.png",
               "rgbd_slambook_nyu_home/depth/5.pgm",
               Depth::Mm,
               kNyuHome,
               {cv::Rect(240, 390, 90, 70), cv::Rect(360, 400, 200, 60)},
               {{308, 372, "white door, foot behind the armchair"}, {377, 410, "dark front door"}},
               {{60, 140, "fireplace"}, {172, 265, "chest of drawers"}}});
}

// No door in view: TUM office desk and the TUM hall desk.
TEST(DoorDetectorReal, TumFramesHaveNoDoor) {
  check_frame({"tum_office",
               "rgbd_open3d_samples/tum/TUM_color.png",
               "rgbd_open3d_samples/tum/TUM_depth.png",
               Depth::Tum5000,
               {640, 480, 535.4, 539.2, 320.1, 247.6, {}},
               {cv::Rect(250, 400, 120, 70), cv::Rect(560, 380, 70, 80)},
               {{585, 630, "doorway at the top right (top out of view)"}},
               {}});
  check_frame({"tum_desk",
               "rgbd_slambook_tum_desk/1.png",
               "rgbd_slambook_tum_desk/1_depth.png",
               Depth::Tum5000,
               {640, 480, 520.9, 521.0, 325.1, 249.7, {}},
               {cv::Rect(500, 110, 120, 80)},
               {},
               {}});
}

}  // namespace
}  // namespace trav
