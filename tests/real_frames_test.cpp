// Regression tests on real RGB-D frames from ../shared/data (see its README for provenance).
// These frames come without an IMU log, so each test builds the accelerometer samples a head-worn
// IMU would have reported from a floor region picked by hand in the image (named below; looked at
// in overlays; tests/real_frame.hpp). The pipeline must find the floor, keep the picked floor
// regions traversable and the picked obstacles not.
//
// Set TRAV_TEST_DUMP_DIR to write an overlay per frame for a person to look at.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "real_frame.hpp"
#include "traversable/pipeline.hpp"

namespace trav {
namespace {

struct RealFrame {
  std::string name;
  std::string color_path, depth_path;
  double depth_scale;  // metres per unit
  CameraIntrinsics K;
  std::vector<cv::Rect> fit_floor;  // floor regions used to derive gravity (the fake IMU)
  std::vector<std::pair<cv::Rect, double>>
      floor;                              // each must be at least this fraction traversable
  std::vector<cv::Rect> obstacles;        // must be <= 2 % traversable
  std::vector<cv::Rect> under_desk = {};  // floor under a desk top: must be <= 8 % traversable
};

using test::fit_floor;

std::string data(const std::string& rel) { return test::data_path(rel); }

double fraction_in(const cv::Mat& mask, const cv::Rect& r) {
  return static_cast<double>(cv::countNonZero(mask(r))) / static_cast<double>(r.area());
}

void run_real_frame(const RealFrame& rf) {
  SCOPED_TRACE(rf.name);
  const cv::Mat color = cv::imread(data(rf.color_path), cv::IMREAD_COLOR);
  const cv::Mat raw = cv::imread(data(rf.depth_path), cv::IMREAD_ANYDEPTH);
  ASSERT_FALSE(color.empty()) << rf.color_path;
  ASSERT_EQ(raw.type(), CV_16UC1) << rf.depth_path;
  cv::Mat depth;
  raw.convertTo(depth, CV_32FC1, rf.depth_scale);

  Eigen::Vector3f up;
  float height = 0.f;
  ASSERT_TRUE(fit_floor(depth, rf.K, rf.fit_floor, up, height));
  ASSERT_GT(height, 0.5f);
  ASSERT_LT(height, 2.5f);

  Calibration calib;
  calib.color = rf.K;
  calib.depth.scale = rf.depth_scale;
  // The wearer's configured height is a prior, not the truth: round it to 10 cm as a person would.
  calib.camera_height = std::round(height * 10.f) / 10.f;

  FrameSet f;
  f.stamp = 10 * kNanosPerSecond;
  f.stamp_str = "10.000000";
  f.color = color;
  f.depth = depth;
  test::add_still_imu(f, up);

  Pipeline pipeline(calib, Pipeline::Params::indoor());
  const Pipeline::FrameResult& r = pipeline.process(f);
  ASSERT_EQ(r.status, Status::Ok) << r.reason;
  SCOPED_TRACE("prelim " + std::to_string(r.prelim_px) + " traversable " +
               std::to_string(r.trav_px));
  // The plane found from the whole cloud agrees with the hand-fitted floor.
  const Eigen::Vector3f up_world = r.attitude.R_world_camera * up;
  const float angle =
      std::acos(std::clamp(r.plane.n.dot(up_world.normalized()), -1.f, 1.f)) * 180.f / float(M_PI);
  // A hand-picked patch of ~1 m at 2-4 m range has Kinect v1 noise of 1.5-4 cm, so its normal is
  // only good to a few degrees: 5 degrees is the tolerance that noise defends.
  EXPECT_LT(angle, 5.0f) << "plane normal vs fitted floor normal, degrees; plane inclination "
                         << r.plane.inclination_deg() << " d " << r.plane.d << " fitted height "
                         << height;
  // Height of the camera above the found plane (camera at world (0, 0, camera_height)).
  const float cam_h =
      r.plane.height_of(Eigen::Vector3f(0.f, 0.f, static_cast<float>(calib.camera_height)));
  EXPECT_NEAR(cam_h, height, 0.08f);
  for (const auto& [fl, min_fraction] : rf.floor) {
    EXPECT_GE(fraction_in(r.traversable, fl), min_fraction) << "floor region " << fl;
  }
  for (const cv::Rect& ob : rf.obstacles) {
    EXPECT_LE(fraction_in(r.traversable, ob), 0.02) << "obstacle region " << ob;
  }
  for (const cv::Rect& ud : rf.under_desk) {
    // measured 0.038 (office) and 0.040 (desk): the rest lies in 0.1 m clearance cells at the top's
    // edges that hold too few points of it; without head clearance 0.9 of it was traversable
    EXPECT_LE(fraction_in(r.traversable, ud), 0.08) << "floor under a desk top " << ud;
  }
  if (const char* dir = std::getenv("TRAV_TEST_DUMP_DIR")) {
    cv::Mat vis = color.clone();
    vis.setTo(cv::Scalar(60, 200, 60), r.prelim_mask);
    vis.setTo(cv::Scalar(230, 200, 40), r.expanded);
    for (const auto& fl : rf.floor) cv::rectangle(vis, fl.first, cv::Scalar(255, 255, 255), 2);
    for (const cv::Rect& ob : rf.obstacles) cv::rectangle(vis, ob, cv::Scalar(0, 0, 255), 2);
    for (const cv::Rect& fr : rf.fit_floor) cv::rectangle(vis, fr, cv::Scalar(255, 0, 255), 1);
    cv::imwrite(std::string(dir) + "/" + rf.name + ".png", vis);
  }
}

// TUM office (Kinect v1, grey floor in the lower third, two chairs, a desk). fr3 intrinsics.
TEST(RealFrames, TumOfficeGreyFloorBetweenChairs) {
  run_real_frame({"tum_office",
                  "rgbd_open3d_samples/tum/TUM_color.png",
                  "rgbd_open3d_samples/tum/TUM_depth.png",
                  1.0 / 5000.0,
                  {640, 480, 535.4, 539.2, 320.1, 247.6, {}},
                  {cv::Rect(250, 400, 120, 70), cv::Rect(560, 380, 70, 80)},
                  {{cv::Rect(260, 405, 100, 60), 0.9}, {cv::Rect(570, 400, 60, 60), 0.9}},
                  {cv::Rect(410, 240, 100, 50), cv::Rect(60, 215, 220, 25),
                   cv::Rect(100, 40, 180, 150), cv::Rect(330, 30, 130, 90)},
                  // Between the chairs, under the desk: measured from this frame's depth (column
                  // 280), the desk top is 0.70 m above the floor from 1.86 to 2.29 m ahead, and
                  // this floor lies 2.17-2.55 m ahead, up to the partition's foot. (It was once
                  // expected traversable; head clearance is what a walker needs.)
                  {cv::Rect(250, 300, 60, 40)}});
}

// TUM fr2 desk in a hall: grey concrete floor behind and beside a desk whose top is a horizontal
// plane at table height (it must not be taken for ground).
TEST(RealFrames, TumDeskConcreteFloorNotTheTable) {
  run_real_frame({"tum_desk",
                  "rgbd_slambook_tum_desk/1.png",
                  "rgbd_slambook_tum_desk/1_depth.png",
                  1.0 / 5000.0,
                  {640, 480, 520.9, 521.0, 325.1, 249.7, {}},
                  {cv::Rect(500, 110, 120, 80)},
                  {{cv::Rect(500, 120, 100, 60), 0.9}, {cv::Rect(440, 50, 140, 60), 0.6}},
                  {cv::Rect(30, 300, 560, 70), cv::Rect(240, 100, 140, 120)},
                  // The floor strip below the desk's near edge is under the desk top (0.85 m above
                  // the floor at 0.79-1.16 m ahead; the strip's floor is 1.25-1.47 m ahead),
                  // measured from this frame's depth.
                  {cv::Rect(100, 432, 280, 28)}});
}

}  // namespace
}  // namespace trav
