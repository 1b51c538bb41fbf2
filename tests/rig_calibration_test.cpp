// trav::calibration on real views (OpenCV's stereo sample set in shared/data) and on bad input.
// Accuracy against a known truth is measured on rendered views in rig_calibration_synthetic_test.
#include "traversable/rig_calibration.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "traversable/errors.hpp"

namespace tc = trav::calibration;

namespace {

std::string data(const std::string& rel) { return std::string(TRAV_DATA_DIR) + "/" + rel; }

const char* const kViews[] = {"01", "02", "03", "04", "05", "06", "07",
                              "08", "09", "11", "12", "13", "14"};

tc::Board opencv_board() {
  tc::Board b;
  b.inner_corners = {9, 6};
  b.square_m = 0.025;
  return b;
}

cv::Mat read_view(const std::string& cam, const std::string& v) {
  const std::string p = data("calib_opencv_chessboard/" + cam + v + ".jpg");
  cv::Mat m = cv::imread(p, cv::IMREAD_GRAYSCALE);
  if (m.empty()) ADD_FAILURE() << "cannot read " << p;
  return m;
}

// Detected once for every test of this file.
const std::map<std::string, std::vector<tc::ViewDetection>>& real_views() {
  static const auto views = [] {
    std::map<std::string, std::vector<tc::ViewDetection>> v;
    tc::CornerDetector::Params p;
    p.board = opencv_board();
    const tc::CornerDetector detect(p);
    for (const char* cam : {"left", "right"}) {
      for (const char* name : kViews) v[cam].push_back(detect(read_view(cam, name), name));
    }
    return v;
  }();
  return views;
}

tc::MonoCalibrator::Params mono_params(int flags) {
  tc::MonoCalibrator::Params p;
  p.board = opencv_board();
  p.flags = flags;
  return p;
}

}  // namespace

TEST(RigCalibrationReal, DetectsEveryBoardOfTheOpenCvSet) {
  for (const auto& [cam, views] : real_views()) {
    ASSERT_EQ(views.size(), 13u);
    for (const tc::ViewDetection& v : views) {
      EXPECT_TRUE(v.found) << cam << " " << v.view << ": " << v.reason;
      EXPECT_EQ(v.corners.size(), 54u);
      EXPECT_GT(v.edge_width_px, 0.5) << cam << " " << v.view;
      EXPECT_LT(v.edge_width_px, 6.0) << cam << " " << v.view;
      EXPECT_GT(v.params.size, 0.1);
    }
  }
}

// OpenCV's own result for the left camera (left_intrinsics.yml, flags CALIB_FIX_ASPECT_RATIO):
// fx = fy = 535.9, cx 342.3, cy 235.6, RMS 0.393 px with view 2 the worst at 1.18 px.
//  - On the corners of OpenCV's calibration sample (classic detector, 11x11 cornerSubPix to
//    eps 1e-4) the first solve must match a calibrateCamera run with the same flags and the
//    published result, and view 2 must be rejected by the documented rule and the camera
//    re-solved.
//  - Our detectors localise view 2 correctly: its 1.18 px come from corner 8, which that
//    cornerSubPix run drags 7.6 px onto the neighbouring square at the image edge. So on our
//    corners (SB, and our classic fallback) view 2 is no outlier, and the intrinsics still agree.
TEST(RigCalibrationReal, OnOpenCvSampleCornersMatchesOpenCvAndRejectsView2) {
  std::vector<std::vector<cv::Point2f>> img;
  std::vector<tc::ViewDetection> views;
  for (const char* name : kViews) {
    const cv::Mat m = read_view("left", name);
    std::vector<cv::Point2f> c;
    ASSERT_TRUE(cv::findChessboardCorners(
        m, {9, 6}, c, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE));
    cv::cornerSubPix(m, c, {11, 11}, {-1, -1},
                     {cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.0001});
    img.push_back(c);
    tc::ViewDetection d;
    d.view = name;
    d.image_size = m.size();
    d.found = true;
    d.corners = c;
    views.push_back(d);
  }
  const std::vector<std::vector<cv::Point3f>> obj(img.size(), opencv_board().object_points());
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F), D;
  std::vector<cv::Mat> rv, tv;
  const double peer_rms =
      cv::calibrateCamera(obj, img, {640, 480}, K, D, rv, tv, cv::CALIB_FIX_ASPECT_RATIO);

  const tc::MonoCalibrator::Result r =
      tc::MonoCalibrator{mono_params(cv::CALIB_FIX_ASPECT_RATIO)}("left", views);
  // First solve, every view.
  EXPECT_NEAR(r.initial_rms_px, peer_rms, 0.05);
  EXPECT_NEAR(r.initial_rms_px, 0.3926, 0.05);
  EXPECT_GT(r.per_view_px.at("02"), 0.9);
  // View 2 rejected, with its reason; the others kept.
  ASSERT_EQ(r.rejected.size(), 1u);
  EXPECT_EQ(r.rejected[0].view, "02");
  EXPECT_EQ(r.rejected[0].camera, "left");
  EXPECT_NE(r.rejected[0].reason.find("median"), std::string::npos) << r.rejected[0].reason;
  EXPECT_EQ(r.used_views.size(), 12u);
  for (const auto& [v, e] : r.per_view_px) {
    if (v != "02") {
      EXPECT_LT(e, 0.5) << v;
    }
  }
  EXPECT_LT(r.rms_px, 0.7 * r.initial_rms_px);
  std::printf(
      "OpenCV sample corners: first solve RMS %.3f px (calibrateCamera %.3f px, OpenCV's file "
      "0.393 px), "
      "view 02 %.2f px rejected, re-solved RMS %.3f px over 12 views, fx %.2f cx %.2f cy %.2f\n",
      r.initial_rms_px, peer_rms, r.per_view_px.at("02"), r.rms_px, r.intrinsics.fx,
      r.intrinsics.cx, r.intrinsics.cy);
  EXPECT_NEAR(K.at<double>(0, 0), 535.916, 0.01 * 535.916);  // the peer reproduces OpenCV's file
  EXPECT_NEAR(r.intrinsics.fx, 535.916, 0.01 * 535.916);
  EXPECT_NEAR(r.intrinsics.cx, 342.283, 0.01 * 342.283);
  EXPECT_NEAR(r.intrinsics.cy, 235.571, 0.01 * 235.571);
  EXPECT_DOUBLE_EQ(r.intrinsics.fx, r.intrinsics.fy);  // fixed aspect ratio
  EXPECT_GT(r.max_tilt_deg, 20.0);

  // Our classic fallback on the same images: view 2 is localised, nothing is rejected.
  tc::CornerDetector::Params dp;
  dp.board = opencv_board();
  dp.use_sb = false;
  const tc::CornerDetector classic(dp);
  std::vector<tc::ViewDetection> ours;
  for (const char* name : kViews) {
    ours.push_back(classic(read_view("left", name), name));
    ASSERT_EQ(ours.back().method, "classic");
  }
  const tc::MonoCalibrator::Result o =
      tc::MonoCalibrator{mono_params(cv::CALIB_FIX_ASPECT_RATIO)}("left", ours);
  EXPECT_TRUE(o.rejected.empty());
  EXPECT_LT(o.per_view_px.at("02"), 0.45);
  EXPECT_NEAR(o.intrinsics.fx, 535.916, 0.01 * 535.916);
  EXPECT_NEAR(o.intrinsics.cx, 342.283, 0.01 * 342.283);
  EXPECT_NEAR(o.intrinsics.cy, 235.571, 0.01 * 235.571);
  std::printf("our classic corners: RMS %.3f px, view 02 %.3f px, fx %.2f cx %.2f cy %.2f\n",
              o.rms_px, o.per_view_px.at("02"), o.intrinsics.fx, o.intrinsics.cx, o.intrinsics.cy);
}

TEST(RigCalibrationReal, LeftCameraOnSbCornersAgreesWithOpenCvAndKeepsView2) {
  const tc::MonoCalibrator::Result r =
      tc::MonoCalibrator{mono_params(cv::CALIB_FIX_ASPECT_RATIO)}("left", real_views().at("left"));
  for (const tc::ViewDetection& v : real_views().at("left")) EXPECT_EQ(v.method, "sb") << v.view;
  std::printf(
      "SB corners: RMS %.3f px over %zu views, view 02 %.3f px, fx %.2f (sd %.2f) cx %.2f (sd "
      "%.2f) "
      "cy %.2f (sd %.2f)\n",
      r.rms_px, r.used_views.size(), r.per_view_px.at("02"), r.intrinsics.fx, r.focal_centre_std[0],
      r.intrinsics.cx, r.focal_centre_std[2], r.intrinsics.cy, r.focal_centre_std[3]);
  EXPECT_TRUE(r.rejected.empty());
  EXPECT_LT(r.per_view_px.at("02"), 0.45);
  EXPECT_LT(r.rms_px, 0.3);
  EXPECT_NEAR(r.intrinsics.fx, 535.916, 0.01 * 535.916);
  EXPECT_NEAR(r.intrinsics.cx, 342.283, 0.01 * 342.283);
  // cy moves by ~2.5 px with the better corners; OpenCV's value must lie within 3 standard
  // deviations of ours.
  EXPECT_NEAR(r.intrinsics.cy, 235.571, 3.0 * r.focal_centre_std[3]);
}

TEST(RigCalibrationReal, StereoPairGivesRmsBaselineAndARectificationTheLoaderAccepts) {
  tc::RigParams p;
  p.mono = mono_params(0);
  const tc::RigResult rig = tc::calibrate_rig(real_views(), p);
  const tc::PairResult& lr = rig.left_right;
  std::printf(
      "OpenCV set: left RMS %.3f px, right RMS %.3f px, stereo RMS %.3f px over %zu views, "
      "epipolar %.3f px, baseline %.2f mm, t = (%.2f, %.2f, %.2f) mm\n",
      rig.cameras.at("left").rms_px, rig.cameras.at("right").rms_px, lr.rms_px, lr.views.size(),
      lr.epipolar_px, lr.baseline_m() * 1000, lr.t[0] * 1000, lr.t[1] * 1000, lr.t[2] * 1000);
  EXPECT_GE(lr.views.size(), 11u);
  EXPECT_LT(lr.rms_px, 0.5);
  EXPECT_LT(lr.epipolar_px, 0.5);
  // The right camera sits to the right: the left camera's origin is at negative x in it.
  EXPECT_LT(lr.t[0], 0.0);
  EXPECT_GT(std::abs(lr.t[0]), 0.95 * lr.baseline_m());
  EXPECT_GT(lr.baseline_m(), 0.05);
  EXPECT_LT(lr.baseline_m(), 0.15);
  // Rectified pair: what calib.yaml holds, and what the loader accepts.
  EXPECT_TRUE(trav::validate(rig.calib).empty());
  EXPECT_NEAR(rig.calib.stereo.baseline, lr.baseline_m(), 0.002);
  EXPECT_FALSE(rig.calib.color.has_distortion());
  EXPECT_TRUE(rig.calib.stereo.T_color_left.isApprox(Eigen::Matrix4d::Identity(), 1e-12));
  EXPECT_TRUE(rig.calib.depth.registered_to_color);  // no IR camera
  const std::string path = ::testing::TempDir() + "rig_calib_real.yaml";
  trav::save_calibration(rig.calib, path);
  EXPECT_EQ(trav::load_calibration(path), rig.calib);
  EXPECT_TRUE(rig.rejected.empty());
}

// With the images, calibrate_rig refines the corners on the board plane (BoardPlaneRefiner):
// measured on this set left RMS 0.265 -> 0.200 px, right 0.281 -> 0.199 px, stereo RMS 0.214 px,
// epipolar 0.113 px (3 rounds). The intrinsics stay within OpenCV's own result's 1 %.
TEST(RigCalibrationReal, BoardPlaneRefinementLowersTheErrorOnRealViews) {
  tc::RigImages images;
  for (const char* cam : {"left", "right"}) {
    for (const char* name : kViews) images[cam][name] = read_view(cam, name);
  }
  tc::RigParams p;
  p.mono = mono_params(0);
  const tc::RigResult plain = tc::calibrate_rig(real_views(), p);
  const tc::RigResult rig = tc::calibrate_rig(real_views(), p, &images);
  for (const char* cam : {"left", "right"}) {
    const std::vector<double>& rms = rig.refinement_rms_px.at(cam);
    ASSERT_EQ(rms.size(), 4u) << cam;
    EXPECT_DOUBLE_EQ(rms.front(), plain.cameras.at(cam).rms_px) << cam;
    EXPECT_LT(rig.cameras.at(cam).rms_px, 0.85 * rms.front()) << cam;
    // Measured 0.158 (left) and 0.155 px (right) with the edge fit, 0.198 and 0.199 px with
    // cornerSubPix on the board plane alone; no fit rejected.
    EXPECT_LT(rig.cameras.at(cam).rms_px, 0.18) << cam;
    const tc::BoardPlaneRefiner::Stats& st = rig.refinement_stats.at(cam);
    std::printf(
        "%s: RMS %.3f px as detected, %.3f px after the board-plane refinement; last round: %d "
        "corners moved, %d by the edge fit, %d fits rejected\n",
        cam, rms.front(), rig.cameras.at(cam).rms_px, st.moved, st.fitted, st.fit_rejected);
    EXPECT_LE(st.fit_rejected, st.moved / 100) << cam;
  }
  std::printf("stereo RMS %.3f -> %.3f px, epipolar %.3f -> %.3f px\n", plain.left_right.rms_px,
              rig.left_right.rms_px, plain.left_right.epipolar_px, rig.left_right.epipolar_px);
  const trav::CameraIntrinsics& L = rig.cameras.at("left").intrinsics;
  EXPECT_NEAR(L.fx, 535.916, 0.01 * 535.916);
  EXPECT_NEAR(L.cx, 342.283, 0.01 * 342.283);
  EXPECT_LT(rig.left_right.rms_px, 0.85 * plain.left_right.rms_px);
  EXPECT_LT(rig.left_right.epipolar_px, plain.left_right.epipolar_px);
  EXPECT_NEAR(rig.left_right.baseline_m(), plain.left_right.baseline_m(), 0.002);
  // Without an image for one found view, that camera is left as detected, with a warning.
  tc::RigImages partial = images;
  partial["right"].erase("05");
  const tc::RigResult half = tc::calibrate_rig(real_views(), p, &partial);
  EXPECT_EQ(half.refinement_rms_px.count("right"), 0u);
  EXPECT_EQ(half.refinement_rms_px.count("left"), 1u);
  bool warned = false;
  for (const std::string& w : half.warnings) warned |= w.find("right view 05: no image") == 0;
  EXPECT_TRUE(warned);
}

// detect_folder_views (trav-calibrate's folder input) on OpenCV's folder, which holds both
// cameras' views: "left01.jpg" and "right01.jpg" are told apart by their prefix and paired by the
// rest of the name; a right folder lacking views gets a warning naming them.
TEST(RigCalibrationFolders, PairsViewsByNameAndSaysWhichOneCameraLacks) {
  tc::CornerDetector::Params p;
  p.board = opencv_board();
  const tc::CornerDetector detect(p);
  const std::string d = data("calib_opencv_chessboard");
  const tc::FolderViews all = tc::detect_folder_views({{"left", d}, {"right", d}}, detect);
  ASSERT_EQ(all.views.at("left").size(), 13u);
  ASSERT_EQ(all.views.at("right").size(), 13u);
  EXPECT_EQ(all.views.at("left").front().view, "01");
  EXPECT_EQ(all.views.at("right").back().view, "14");
  EXPECT_EQ(all.images.at("right").count("02"), 1u);
  EXPECT_TRUE(all.warnings.empty());
  for (const tc::ViewDetection& v : all.views.at("left")) EXPECT_TRUE(v.found) << v.view;
  // A right folder with four views removed.
  const std::string few = ::testing::TempDir() + "trav_folder_views_" + std::to_string(::getpid());
  std::filesystem::create_directories(few);
  for (const char* v : {"01", "03", "04", "05", "06", "07", "08", "09", "11"}) {
    std::filesystem::copy_file(d + "/right" + v + ".jpg", few + "/right" + v + ".jpg",
                               std::filesystem::copy_options::overwrite_existing);
  }
  const tc::FolderViews some = tc::detect_folder_views({{"left", d}, {"right", few}}, detect);
  ASSERT_EQ(some.warnings.size(), 1u);
  EXPECT_EQ(some.warnings[0].rfind("right: no image for view(s) 02, 12, 13, 14", 0), 0u)
      << some.warnings[0];
  // Not a folder, no images, a corrupt image: InputError naming it.
  const auto error_of = [&](const std::map<std::string, std::string>& dirs) {
    try {
      tc::detect_folder_views(dirs, detect);
    } catch (const trav::InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of({{"left", d}, {"right", "/nonexistent"}}).find("/nonexistent: not a folder"),
            std::string::npos);
  const std::string empty = few + "_empty";
  std::filesystem::create_directories(empty);
  EXPECT_NE(error_of({{"left", empty}}).find("no images"), std::string::npos);
  { std::ofstream(few + "/right12.jpg") << "not a jpeg"; }
  EXPECT_NE(error_of({{"left", d}, {"right", few}}).find("right12.jpg: cannot read the image"),
            std::string::npos);
  std::filesystem::remove_all(few);
  std::filesystem::remove_all(empty);
}

// ---------------------------------------------------------------------------------------------
// Bad input: a clear error naming the camera and the reason.

namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const trav::InputError& e) {
    return e.what();
  } catch (const trav::ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(RigCalibrationBadInput, NoBoardAnywhereIsAnErrorNamingTheBoard) {
  tc::CornerDetector::Params p;
  p.board = opencv_board();
  p.board.inner_corners = {7, 5};  // not the board in these images
  const tc::CornerDetector detect(p);
  std::vector<tc::ViewDetection> v;
  for (const char* name : {"01", "03", "04"}) v.push_back(detect(read_view("left", name), name));
  for (const auto& d : v) {
    EXPECT_FALSE(d.found);
    EXPECT_NE(d.reason.find("7x5"), std::string::npos) << d.reason;
  }
  tc::MonoCalibrator::Params mp = mono_params(0);
  mp.board = p.board;
  const std::string e = error_of([&] { tc::MonoCalibrator{mp}("left", v); });
  EXPECT_NE(e.find("no 7x5 chessboard found in any of 3 views"), std::string::npos) << e;
  EXPECT_NE(e.find("--board"), std::string::npos) << e;
}

TEST(RigCalibrationBadInput, TooFewViewsAndMismatchedSizes) {
  std::vector<tc::ViewDetection> few(real_views().at("left").begin(),
                                     real_views().at("left").begin() + 4);
  std::string e = error_of([&] { tc::MonoCalibrator{mono_params(0)}("left", few); });
  EXPECT_NE(e.find("found in 4 of 4 views, at least 6"), std::string::npos) << e;

  std::vector<tc::ViewDetection> mixed = real_views().at("left");
  mixed[3].image_size = {320, 240};
  e = error_of([&] { tc::MonoCalibrator{mono_params(0)}("left", mixed); });
  EXPECT_NE(e.find("view 04 is 320x240"), std::string::npos) << e;

  // Left and right of different sizes cannot be one stereo pair.
  auto views = real_views();
  for (tc::ViewDetection& v : views["right"]) v.image_size = {800, 600};
  tc::RigParams rp;
  rp.mono = mono_params(0);
  e = error_of([&] { tc::calibrate_rig(views, rp); });
  EXPECT_NE(e.find("left images are 640x480, right images 800x600"), std::string::npos) << e;
}

TEST(RigCalibrationBadInput, ViewsMissingInOneCameraLeaveTooFewPairs) {
  auto views = real_views();
  views["right"].resize(4);  // the right folder lost most of its views
  tc::RigParams rp;
  rp.mono = mono_params(0);
  rp.mono.min_views = 4;
  const std::string e = error_of([&] { tc::calibrate_rig(views, rp); });
  EXPECT_NE(e.find("pair left-right"), std::string::npos) << e;
  EXPECT_NE(e.find("at least 5"), std::string::npos) << e;
}

TEST(RigCalibrationBadInput, ParamsAndBoardTextAreValidated) {
  EXPECT_EQ(tc::Board::parse_size("9x6"), cv::Size(9, 6));
  EXPECT_EQ(tc::Board::parse_size("11X8"), cv::Size(11, 8));
  for (const char* bad : {"9", "9x", "x6", "9x6x2", "2x6", "nine x six", "9x6mm"}) {
    EXPECT_THROW(tc::Board::parse_size(bad), trav::ConfigError) << bad;
  }
  tc::MonoCalibrator::Params p = mono_params(cv::CALIB_RATIONAL_MODEL);
  p.board.square_m = -1;
  p.min_views = 1;
  const std::string e = error_of([&] { tc::MonoCalibrator m(p); });
  EXPECT_NE(e.find("square_m = -1"), std::string::npos) << e;
  EXPECT_NE(e.find("min_views = 1"), std::string::npos) << e;
  EXPECT_NE(e.find("rational"), std::string::npos) << e;
  tc::CornerDetector::Params dp;
  dp.board = opencv_board();
  const tc::CornerDetector detect(dp);
  EXPECT_THROW(detect(cv::Mat()), trav::InputError);
  EXPECT_THROW(detect(cv::Mat(10, 10, CV_32F, 0.f)), trav::InputError);
}

TEST(RigCalibrationCoverage, KeepsOnlyViewsThatDifferAndFillsTheBarsLikeRos) {
  tc::Coverage cov;
  EXPECT_TRUE(cov.offer({0.5, 0.5, 0.3, 0.1}));
  EXPECT_FALSE(cov.offer({0.55, 0.5, 0.35, 0.1}));  // L1 distance 0.1 <= 0.2
  EXPECT_TRUE(cov.offer({0.0, 0.0, 0.3, 0.1}));
  EXPECT_TRUE(cov.offer({1.0, 1.0, 0.4, 0.5}));
  const auto p = cov.progress();
  EXPECT_NEAR(p[0], 1.0, 1e-12);  // x spread 1.0 over range 0.7, capped
  EXPECT_NEAR(p[1], 1.0, 1e-12);
  EXPECT_NEAR(p[2], 1.0, 1e-12);  // size from 0 to 0.4 over range 0.4
  EXPECT_NEAR(p[3], 1.0, 1e-12);  // skew from 0 to 0.5 over range 0.5
  EXPECT_TRUE(cov.good_enough());
  tc::Coverage small;
  small.add({0.5, 0.5, 0.2, 0.1});
  const auto q = small.progress();
  EXPECT_NEAR(q[0], 0.0, 1e-12);
  EXPECT_NEAR(q[2], 0.5, 1e-12);
  EXPECT_NEAR(q[3], 0.2, 1e-12);
  EXPECT_FALSE(small.good_enough());

  // A square board filling the centre quarter of the image, not skewed.
  std::vector<cv::Point2f> c;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) c.emplace_back(160.f + 80.f * k, 120.f + 80.f * r);
  const tc::ViewParams v = tc::view_params(c, {3, 3}, {640, 480});
  EXPECT_NEAR(v.size, std::sqrt(160.0 * 160.0 / (640.0 * 480.0)), 1e-6);
  EXPECT_NEAR(v.skew, 0.0, 1e-6);
  EXPECT_NEAR(v.x, (240.0 - 80.0) / (640.0 - 160.0), 1e-6);
  EXPECT_NEAR(v.y, (200.0 - 80.0) / (480.0 - 160.0), 1e-6);
}
