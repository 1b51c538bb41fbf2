// Tests of the simulator (sim:NAME source): determinism, geometry against analytic answers, the
// depth noise model, ground truth, IMU physics and the stereo pair.
#include <algorithm>
#include <cmath>
#include <iostream>
#include <numeric>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "traversable/calibration.hpp"
#include "traversable/errors.hpp"
#include "traversable/simulator.hpp"

namespace trav {
namespace {

using ::testing::HasSubstr;

constexpr double kFx = 575.0, kCx = 319.5, kCy = 239.5, kB = 0.07, kLeftX = -0.025;

SimOptions still(bool stereo = false) {
  SimOptions o;
  o.frames = 4;
  o.walking = false;
  o.render_stereo = stereo;
  return o;
}

FrameSet grab_index(SimSource& s, std::size_t index) {
  FrameSet f;
  EXPECT_TRUE(s.seek(index));
  EXPECT_EQ(s.grab(f), FrameSetSource::Grab::Ok) << f.error;
  return f;
}

bool same_bytes(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return a.empty() && b.empty();
  if (a.size() != b.size() || a.type() != b.type()) return false;
  return cv::norm(a, b, cv::NORM_INF) == 0.0;
}

// Scene ray of pixel (u, v) (not normalised: unit z in the camera, so its parameter is the depth).
Eigen::Vector3d ray(const SimPose& p, double u, double v) {
  return p.R_world_camera * Eigen::Vector3d((u - kCx) / kFx, (v - kCy) / kFx, 1.0);
}

// Scene point seen at pixel (u, v) with depth z.
Eigen::Vector3d point(const SimPose& p, int u, int v, double z) {
  return p.position + z * ray(p, u, v);
}

// Pixel of a scene point (u, v) and its depth.
Eigen::Vector3d project(const SimPose& p, const Eigen::Vector3d& x) {
  const Eigen::Vector3d c = p.R_world_camera.transpose() * (x - p.position);
  return {kFx * c.x() / c.z() + kCx, kFx * c.y() / c.z() + kCy, c.z()};
}

void expect_same_frame(const FrameSet& a, const FrameSet& b) {
  EXPECT_EQ(a.index, b.index);
  EXPECT_EQ(a.stamp, b.stamp);
  EXPECT_EQ(a.stamp_str, b.stamp_str);
  EXPECT_TRUE(same_bytes(a.color, b.color));
  EXPECT_TRUE(same_bytes(a.depth, b.depth));
  EXPECT_TRUE(same_bytes(a.gt_depth, b.gt_depth));
  EXPECT_TRUE(same_bytes(a.gt_mask, b.gt_mask));
  EXPECT_TRUE(same_bytes(a.ir_left, b.ir_left));
  EXPECT_TRUE(same_bytes(a.ir_right, b.ir_right));
  EXPECT_TRUE(same_bytes(a.gt_disparity, b.gt_disparity));
  ASSERT_EQ(a.imu.size(), b.imu.size());
  for (std::size_t i = 0; i < a.imu.size(); ++i) {
    EXPECT_EQ(a.imu[i].stamp, b.imu[i].stamp);
    EXPECT_EQ(a.imu[i].accel, b.imu[i].accel);
    EXPECT_EQ(a.imu[i].gyro, b.imu[i].gyro);
  }
}

TEST(Simulator, SameSeedGivesIdenticalBytesDifferentSeedDifferentNoise) {
  SimOptions o;
  o.frames = 3;
  SimSource a("office", o), b("office", o);
  o.seed = 2;
  SimSource c("office", o);
  FrameSet fa, fb, fc;
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(a.grab(fa), FrameSetSource::Grab::Ok);
    ASSERT_EQ(b.grab(fb), FrameSetSource::Grab::Ok);
    expect_same_frame(fa, fb);
  }
  ASSERT_TRUE(c.seek(1));
  ASSERT_EQ(c.grab(fc), FrameSetSource::Grab::Ok);
  // The scene and the motion do not depend on the seed; the noise does.
  EXPECT_TRUE(same_bytes(fa.gt_depth, fc.gt_depth));
  EXPECT_TRUE(same_bytes(fa.gt_mask, fc.gt_mask));
  EXPECT_FALSE(same_bytes(fa.depth, fc.depth));
  EXPECT_FALSE(same_bytes(fa.color, fc.color));
  EXPECT_FALSE(same_bytes(fa.ir_left, fc.ir_left));
  EXPECT_NE(fa.imu.front().accel, fc.imu.front().accel);
}

TEST(Simulator, ThreadCountDoesNotChangeTheFrame) {
  SimOptions o;
  o.frames = 2;
  o.num_threads = 1;
  SimSource one("dropoff", o);
  o.num_threads = 2;
  SimSource two("dropoff", o);
  expect_same_frame(grab_index(one, 1), grab_index(two, 1));
}

TEST(Simulator, SeekGivesTheSameFrameAsReadingSequentially) {
  SimOptions o;
  o.frames = 5;
  SimSource seq("corridor", o), jump("corridor", o);
  FrameSet f;
  for (int i = 0; i <= 3; ++i) ASSERT_EQ(seq.grab(f), FrameSetSource::Grab::Ok);
  expect_same_frame(f, grab_index(jump, 3));
  EXPECT_FALSE(jump.seek(5));
}

TEST(Simulator, EverySceneRendersWithTheCalibratedSizesAndTypes) {
  const std::vector<std::string> names = sim_scene_names();
  for (const char* required : {"office", "corridor", "school_road", "playground", "dropoff"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), required), names.end()) << required;
  }
  for (const std::string& name : names) {
    SCOPED_TRACE(name);
    SimOptions o;
    o.frames = 2;
    SimSource s(name, o);
    EXPECT_EQ(s.describe(), "sim:" + name);
    EXPECT_TRUE(s.has_ground_truth());
    const FrameSet f = grab_index(s, 1);
    const Calibration& c = s.calibration();
    const cv::Size size(c.color.width, c.color.height);
    EXPECT_EQ(f.color.type(), CV_8UC3);
    EXPECT_EQ(f.depth.type(), CV_32FC1);
    EXPECT_EQ(f.gt_depth.type(), CV_32FC1);
    EXPECT_EQ(f.gt_mask.type(), CV_8UC1);
    EXPECT_EQ(f.ir_left.type(), CV_8UC1);
    EXPECT_EQ(f.ir_right.type(), CV_8UC1);
    EXPECT_EQ(f.gt_disparity.type(), CV_32FC1);
    for (const cv::Mat* m :
         {&f.color, &f.depth, &f.gt_depth, &f.gt_mask, &f.ir_left, &f.ir_right, &f.gt_disparity}) {
      EXPECT_EQ(m->size(), size);
    }
    EXPECT_EQ(f.depth_stamp, f.stamp);
    EXPECT_EQ(f.stereo_stamp, f.stamp);
    // Some ground is traversable, some depth is measured, and (the method's premise) there is
    // traversable ground without depth.
    const double n = static_cast<double>(size.area());
    const cv::Mat no_depth = f.depth == 0;
    EXPECT_GT(cv::countNonZero(f.gt_mask) / n, 0.2);
    EXPECT_GT(cv::countNonZero(f.depth) / n, 0.2);
    EXPECT_GT(cv::countNonZero(f.gt_mask & no_depth), 2000);
    // Not a flat image: texture and shading.
    cv::Scalar mean, stddev;
    cv::meanStdDev(f.color, mean, stddev);
    EXPECT_GT(stddev[1], 8.0);
  }
}

TEST(Simulator, OutdoorScenesHaveSkyAndALongerSparserDepthRange) {
  for (const char* name : {"school_road", "playground", "open_field"}) {
    SCOPED_TRACE(name);
    SimSource s(name, still());
    EXPECT_TRUE(s.outdoor());
    const FrameSet f = grab_index(s, 0);
    EXPECT_GT(cv::countNonZero(f.gt_depth.row(0) == 0), 100) << "sky in the top row";
    double zmax = 0.0;
    cv::minMaxLoc(f.depth, nullptr, &zmax);
    EXPECT_GT(zmax, 4.5);
    EXPECT_LE(zmax, 6.0 + 1e-3);
  }
  SimSource indoor("office", still());
  EXPECT_FALSE(indoor.outdoor());
  double zmax = 0.0;
  cv::minMaxLoc(grab_index(indoor, 0).depth, nullptr, &zmax);
  EXPECT_LE(zmax, 4.0 + 1e-3);
}

TEST(Simulator, StampsFollowTheFrameRateWithTumStyleStrings) {
  SimOptions o = still();
  o.fps = 30.0;
  SimSource s("office", o);
  FrameSet f;
  ASSERT_EQ(s.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(f.stamp, 1'000'000'000);
  EXPECT_EQ(f.stamp_str, "1.000000");
  ASSERT_EQ(s.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(f.stamp, 1'033'333'333);
  EXPECT_EQ(f.stamp_str, "1.033333");
  EXPECT_EQ(f.index, 1u);
  ASSERT_EQ(s.size(), std::optional<std::size_t>(4));
  ASSERT_EQ(s.grab(f), FrameSetSource::Grab::Ok);
  ASSERT_EQ(s.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(s.grab(f), FrameSetSource::Grab::End);
}

TEST(Simulator, CalibrationIsThePresetSim) {
  SimSource s("office", still());
  const Calibration& c = s.calibration();
  const Calibration p = calibration_preset("sim");
  EXPECT_EQ(c.color.width, 640);
  EXPECT_EQ(c.color.height, 480);
  EXPECT_DOUBLE_EQ(c.color.fx, 575.0);
  EXPECT_DOUBLE_EQ(c.color.fy, 575.0);
  EXPECT_DOUBLE_EQ(c.color.cx, 319.5);
  EXPECT_DOUBLE_EQ(c.color.cy, 239.5);
  EXPECT_FALSE(c.color.has_distortion());
  EXPECT_DOUBLE_EQ(c.depth.scale, 0.001);
  EXPECT_TRUE(c.depth.registered_to_color);
  EXPECT_TRUE(c.stereo.present);
  EXPECT_DOUBLE_EQ(c.stereo.baseline, 0.07);
  EXPECT_DOUBLE_EQ(c.stereo.T_color_left(0, 3), -0.025);
  EXPECT_DOUBLE_EQ(c.camera_height, 1.5);
  EXPECT_TRUE(c.R_camera_imu.isIdentity());
  // The preset written for the other tools must describe the same camera.
  EXPECT_EQ(p.color.width, c.color.width);
  EXPECT_EQ(p.color.height, c.color.height);
  EXPECT_DOUBLE_EQ(p.color.fx, c.color.fx);
  EXPECT_DOUBLE_EQ(p.color.fy, c.color.fy);
  EXPECT_DOUBLE_EQ(p.color.cx, c.color.cx);
  EXPECT_DOUBLE_EQ(p.color.cy, c.color.cy);
  EXPECT_DOUBLE_EQ(p.depth.scale, c.depth.scale);
  EXPECT_DOUBLE_EQ(p.stereo.baseline, c.stereo.baseline);
  EXPECT_TRUE(p.stereo.T_color_left.isApprox(c.stereo.T_color_left));
  EXPECT_DOUBLE_EQ(p.camera_height, c.camera_height);
}

TEST(Simulator, UnknownSceneAndBadOptionsAreConfigErrorsNamingWhatIsValid) {
  try {
    SimSource s("moon");
    FAIL() << "no exception";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_THAT(m, HasSubstr("moon"));
    for (const std::string& n : sim_scene_names()) EXPECT_THAT(m, HasSubstr(n));
  }
  SimOptions o;
  o.frames = 0;
  o.fps = -1.0;
  o.depth_model.sigma_z_coeff = -1.0;
  try {
    SimSource s("office", o);
    FAIL() << "no exception";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_THAT(m, HasSubstr("frames = 0"));
    EXPECT_THAT(m, HasSubstr("fps = -1"));
    EXPECT_THAT(m, HasSubstr("sigma_z_coeff = -1"));
  }
}

TEST(Simulator, GroundTruthDepthMatchesTheAnalyticFloor) {
  SimSource s("office", still());
  const FrameSet f = grab_index(s, 0);
  const SimPose p = s.pose_at(f.stamp);
  EXPECT_NEAR(p.position.z(), s.true_camera_height(), 1e-12);
  EXPECT_NEAR(s.true_camera_height(), 1.55, 1e-12);
  // On a plane 1/z is affine in the pixel coordinates, so the harmonic mean of the four pixels
  // around the principal point is the depth of the optical axis itself: h / sin(pitch).
  const double pitch = std::asin(-p.R_world_camera.col(2).z());
  EXPECT_GT(pitch * 180.0 / M_PI, 10.0);
  EXPECT_LT(pitch * 180.0 / M_PI, 35.0);
  double inv = 0.0;
  for (int v : {239, 240})
    for (int u : {319, 320}) {
      ASSERT_EQ(f.gt_mask.at<std::uint8_t>(v, u), 255);
      inv += 0.25 / f.gt_depth.at<float>(v, u);
    }
  EXPECT_NEAR(1.0 / inv, p.position.z() / std::sin(pitch), 2e-4);
  // Every traversable pixel is on the floor plane z = 0 (ray-plane intersection).
  int checked = 0;
  for (int v = 0; v < f.gt_mask.rows; v += 7) {
    for (int u = 0; u < f.gt_mask.cols; u += 7) {
      if (f.gt_mask.at<std::uint8_t>(v, u) == 0) continue;
      const double expected = -p.position.z() / ray(p, u, v).z();
      EXPECT_NEAR(f.gt_depth.at<float>(v, u), expected, 2e-6 * expected * expected + 1e-5)
          << u << "," << v;
      ++checked;
    }
  }
  EXPECT_GT(checked, 2000);
}

TEST(Simulator, GroundTruthMaskMarksFloorButNotObstaclesOrOtherLevels) {
  SimSource s("office", still());
  const FrameSet f = grab_index(s, 0);
  const SimPose p = s.pose_at(f.stamp);
  auto at = [&](const Eigen::Vector3d& x, double& depth) {
    const Eigen::Vector3d px = project(p, x);
    const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
    EXPECT_TRUE(u >= 0 && u < 640 && v >= 0 && v < 480) << x.transpose();
    depth = px.z();
    return std::make_pair(f.gt_mask.at<std::uint8_t>(v, u), f.gt_depth.at<float>(v, u));
  };
  double z = 0.0;
  // Floor in front of the wearer.
  auto [floor_mask, floor_depth] = at({0.1, 2.5, 0.0}, z);
  EXPECT_EQ(floor_mask, 255);
  EXPECT_NEAR(floor_depth, z, 0.01 * z);
  // Front face of the cardboard box (x -1..-0.5, y 4.6, z 0..0.45).
  auto [box_mask, box_depth] = at({-0.75, 4.6, 0.25}, z);
  EXPECT_EQ(box_mask, 0);
  EXPECT_NEAR(box_depth, z, 0.01 * z);
  // Top of the ottoman covered in the floor's own carpet: same colour, still an obstacle.
  auto [ottoman_mask, ottoman_depth] = at({0.6, 5.85, 0.42}, z);
  EXPECT_EQ(ottoman_mask, 0);
  EXPECT_NEAR(ottoman_depth, z, 0.01 * z);
  // Floor under the left desk's top (between its legs): not traversable.
  auto [desk_floor_mask, desk_floor_depth] = at({-1.8, 5.8, 0.0}, z);
  EXPECT_EQ(desk_floor_mask, 0);
  EXPECT_NEAR(desk_floor_depth, z, 0.01 * z);
}

TEST(Simulator, ObstaclesCastContactShadowsOnTheFloor) {
  SimSource s("office", still());
  const FrameSet f = grab_index(s, 0);
  const SimPose p = s.pose_at(f.stamp);
  cv::Mat grey;
  cv::cvtColor(f.color, grey, cv::COLOR_BGR2GRAY);
  auto brightness = [&](const Eigen::Vector3d& x) {
    const Eigen::Vector3d px = project(p, x);
    const cv::Rect r(static_cast<int>(px.x()) - 2, static_cast<int>(px.y()) - 1, 5, 3);
    EXPECT_EQ(cv::countNonZero(f.gt_mask(r)), r.area()) << "floor at " << x.transpose();
    return cv::mean(grey(r))[0];
  };
  // In front of the cardboard box's front face (y = 4.6): at its base and 0.6 m away.
  const double at_base = brightness({-0.75, 4.52, 0.0}), away = brightness({-0.75, 4.0, 0.0});
  EXPECT_LT(at_base, 0.93 * away);
}

// Indoor point lights are hidden by a table top from the floor under it (hard shadows), and the top
// hides part of the ambient light (its form factor): the floor under a desk is darker than open
// floor at the same distance, as in any real office. Before, only contact shadows at obstacle bases
// were rendered and the floor under the desks was lit like open floor.
TEST(Simulator, TableTopsShadeTheFloorUnderThem) {
  SimSource s("office", still());
  const FrameSet f = grab_index(s, 0);
  const SimPose p = s.pose_at(f.stamp);
  cv::Mat grey;
  cv::cvtColor(f.color, grey, cv::COLOR_BGR2GRAY);
  auto brightness = [&](const Eigen::Vector3d& x, bool traversable) {
    const Eigen::Vector3d px = project(p, x);
    const cv::Rect r(static_cast<int>(px.x()) - 2, static_cast<int>(px.y()) - 1, 5, 3);
    EXPECT_EQ(cv::countNonZero(f.gt_mask(r)), traversable ? r.area() : 0)
        << "floor at " << x.transpose();
    return cv::mean(grey(r))[0];
  };
  // Left desk: top x -2.9..-1.4, y 5.5..7.0 at 0.74 m. Open floor beside it at the same range.
  const double under = brightness({-2.3, 6.3, 0.0}, false),
               open = brightness({-0.3, 6.6, 0.0}, true);
  EXPECT_LT(under, 0.8 * open) << under << " vs " << open;
}

// Scene points of a frame's pixels, for level checks.
struct Level {
  int traversable = 0, total = 0;
};

Level level_stats(const FrameSet& f, const SimPose& p, double z_lo, double z_hi) {
  Level l;
  for (int v = 0; v < f.gt_mask.rows; v += 2) {
    for (int u = 0; u < f.gt_mask.cols; u += 2) {
      const float z = f.gt_depth.at<float>(v, u);
      if (z <= 0.f) continue;
      const Eigen::Vector3d x = point(p, u, v, z);
      if (x.z() < z_lo || x.z() > z_hi) continue;
      ++l.total;
      if (f.gt_mask.at<std::uint8_t>(v, u)) ++l.traversable;
    }
  }
  return l;
}

TEST(Simulator, DropOffSceneLowerLevelAndStepAreNotTraversable) {
  SimSource s("dropoff", still());
  const FrameSet f = grab_index(s, 0);
  const SimPose p = s.pose_at(f.stamp);
  const Level lower = level_stats(f, p, -10.0, -0.05);
  EXPECT_GT(lower.total, 500) << "the level below the drop-off must be in view";
  EXPECT_EQ(lower.traversable, 0);
  const Level step = level_stats(f, p, 0.155, 0.165);  // top of the 0.16 m platform
  EXPECT_GT(step.total, 500);
  EXPECT_EQ(step.traversable, 0);
  const Level floor = level_stats(f, p, -0.001, 0.001);
  EXPECT_GT(floor.traversable, 0.9 * floor.total);
}

TEST(Simulator, TraversablePixelsLieOnTheUsersGroundWithinTheHorizon) {
  for (const std::string& name : sim_scene_names()) {
    SCOPED_TRACE(name);
    SimSource s(name, still());
    const FrameSet f = grab_index(s, 0);
    const SimPose p = s.pose_at(f.stamp);
    int n = 0;
    for (int v = 0; v < f.gt_mask.rows; v += 3) {
      for (int u = 0; u < f.gt_mask.cols; u += 3) {
        if (f.gt_mask.at<std::uint8_t>(v, u) == 0) continue;
        const Eigen::Vector3d x = point(p, u, v, f.gt_depth.at<float>(v, u));
        ASSERT_NEAR(x.z(), 0.0, 0.005) << u << "," << v;
        ASSERT_LE((x - p.position).head<2>().norm(), 25.0 + 1e-6);
        ++n;
      }
    }
    EXPECT_GT(n, 1000);
  }
}

TEST(Simulator, DepthNoiseFollowsTheStructuredLightModel) {
  SimOptions o = still();
  SimSource s("office", o);
  const SimDepthModel& m = o.depth_model;
  // Residuals on the traversable floor in two depth bands, each normalised by the model's
  // prediction at its own depth: Gaussian sigma = k z^2, then the disparity step q (a depth step of
  // z^2 q / (f B), uniform error) and mm storage.
  struct Band {
    double lo, hi;
    double sum = 0.0, sum2 = 0.0, sum_norm2 = 0.0, sum_pred2 = 0.0;
    int measured = 0, total = 0;
  };
  std::vector<Band> bands = {{1.7, 2.1}, {2.9, 3.3}};
  for (std::size_t k = 0; k < 3; ++k) {
    const FrameSet f = grab_index(s, k);
    for (int v = 0; v < 480; ++v) {
      for (int u = 0; u < 640; ++u) {
        if (f.gt_mask.at<std::uint8_t>(v, u) == 0) continue;
        const double z = f.gt_depth.at<float>(v, u), d = f.depth.at<float>(v, u);
        for (Band& b : bands) {
          if (z < b.lo || z >= b.hi) continue;
          ++b.total;
          if (d <= 0.0) continue;
          const double sigma = m.sigma_z_coeff * z * z;
          const double step = z * z * m.disparity_step_px / (kFx * kB);
          const double predicted = std::sqrt(sigma * sigma + step * step / 12.0 + 1e-6 / 12.0);
          b.sum += d - z;
          b.sum2 += (d - z) * (d - z);
          b.sum_pred2 += predicted * predicted;
          b.sum_norm2 += (d - z) * (d - z) / (predicted * predicted);
          ++b.measured;
        }
      }
    }
  }
  std::vector<double> dropouts;
  for (const Band& b : bands) {
    ASSERT_GT(b.measured, 2000);
    const double n = b.measured;
    const double zc = 0.5 * (b.lo + b.hi);
    EXPECT_NEAR(std::sqrt(b.sum_norm2 / n), 1.0, 0.08) << "band " << b.lo;
    EXPECT_LT(std::abs(b.sum / n), 1e-3) << "band " << b.lo << ": unbiased";
    // Observed dropout in the band: at least the model's range term plus the random holes.
    const double rel = (zc - m.min_range_m) / (m.max_range_m - m.min_range_m);
    const double dropout = 1.0 - n / b.total;
    EXPECT_GT(dropout, m.random_dropout + m.range_dropout * rel * rel * 0.8) << "band " << b.lo;
    dropouts.push_back(dropout);
  }
  EXPECT_GT(dropouts[1], dropouts[0] + 0.05) << "dropout grows with range";
  // The absolute noise grows with z^2: the far band's residuals are ~2.5x the near band's.
  const double rms0 = std::sqrt(bands[0].sum2 / bands[0].measured),
               rms1 = std::sqrt(bands[1].sum2 / bands[1].measured);
  const double pred0 = std::sqrt(bands[0].sum_pred2 / bands[0].measured);
  const double pred1 = std::sqrt(bands[1].sum_pred2 / bands[1].measured);
  EXPECT_GT(pred1 / pred0, 2.0);
  EXPECT_NEAR(rms1 / rms0, pred1 / pred0, 0.15 * pred1 / pred0);
}

TEST(Simulator, DepthIsOnlyMeasuredInsideTheRangeAndPerfectWhenNoiseIsOff) {
  SimOptions o = still();
  o.depth_noise = false;
  SimSource s("corridor", o);
  const FrameSet f = grab_index(s, 0);
  int far_ground = 0;
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const float z = f.gt_depth.at<float>(v, u), d = f.depth.at<float>(v, u);
      if (z >= 0.4f && z <= 4.0f) {
        ASSERT_EQ(d, z);
      } else {
        ASSERT_EQ(d, 0.f);
        if (f.gt_mask.at<std::uint8_t>(v, u)) ++far_ground;
      }
    }
  }
  EXPECT_GT(far_ground, 5000) << "corridor floor visible beyond the depth range";
}

TEST(Simulator, DepthDropsAtDarkSurfacesAndDiscontinuities) {
  SimSource s("office", still());
  const FrameSet f = grab_index(s, 0);
  const SimPose p = s.pose_at(f.stamp);
  // The black chair seat (cylinder at (1.0, 3.7), r 0.25, top 0.46): IR albedo 0.06.
  const Eigen::Vector3d c = project(p, {1.0, 3.7, 0.46});
  cv::Rect r(static_cast<int>(c.x()) - 10, static_cast<int>(c.y()) - 3, 20, 6);
  r &= cv::Rect(0, 0, 640, 480);
  ASSERT_GT(r.area(), 50);
  const double chair_valid = cv::countNonZero(f.depth(r)) / static_cast<double>(r.area());
  EXPECT_LT(chair_valid, 0.2);
  // Pixels next to a depth jump of > 10 % lose depth more often than others at the same range.
  int edge = 0, edge_valid = 0, other = 0, other_valid = 0;
  for (int v = 0; v < 480; ++v) {
    for (int u = 1; u < 639; ++u) {
      const float z = f.gt_depth.at<float>(v, u);
      if (z < 2.0f || z > 3.9f) continue;
      const float zl = f.gt_depth.at<float>(v, u - 1), zr = f.gt_depth.at<float>(v, u + 1);
      const bool valid = f.depth.at<float>(v, u) > 0.f;
      if (std::abs(zl - z) > 0.1f * z || std::abs(zr - z) > 0.1f * z) {
        ++edge;
        edge_valid += valid ? 1 : 0;
      } else {
        ++other;
        other_valid += valid ? 1 : 0;
      }
    }
  }
  ASSERT_GT(edge, 50);
  ASSERT_GT(other, 10000);
  EXPECT_LT(static_cast<double>(edge_valid) / edge,
            static_cast<double>(other_valid) / other - 0.25);
}

TEST(Simulator, ImuSamplesAreOrderedInTheFramePeriodAndFollowThePhysics) {
  SimOptions o;
  o.frames = 12;
  o.fps = 5.0;  // 40 IMU samples per frame: a long stretch of walking for few renders
  o.render_stereo = false;
  SimSource s("school_road", o);
  FrameSet f;
  Timestamp prev_frame = s.stamp_of(0) - (s.stamp_of(1) - s.stamp_of(0));
  Timestamp prev_sample = 0;
  Eigen::Vector3d mean_residual = Eigen::Vector3d::Zero();
  double max_linear = 0.0;
  int n = 0;
  while (s.grab(f) == FrameSetSource::Grab::Ok) {
    ASSERT_FALSE(f.imu.empty());
    EXPECT_NEAR(static_cast<double>(f.imu.size()), 200.0 / 5.0, 1.0);
    for (const ImuSample& m : f.imu) {
      EXPECT_GT(m.stamp, prev_frame);
      EXPECT_LE(m.stamp, f.stamp);
      if (prev_sample != 0) {
        EXPECT_GT(m.stamp, prev_sample);
        EXPECT_NEAR(static_cast<double>(m.stamp - prev_sample), 5e6, 1.0);
      }
      prev_sample = m.stamp;
      EXPECT_TRUE(m.has_gyro);
      // Specific force = R^T (a + g up), with a from the true trajectory.
      const double h = 1e-3;
      const Timestamp dh = 1'000'000;
      const SimPose p = s.pose_at(m.stamp), pm = s.pose_at(m.stamp - dh),
                    pp = s.pose_at(m.stamp + dh);
      const Eigen::Vector3d a = (pp.position - 2.0 * p.position + pm.position) / (h * h);
      const Eigen::Vector3d g_cam = p.R_world_camera.transpose() * Eigen::Vector3d(0, 0, kGravity);
      const Eigen::Vector3d expected = p.R_world_camera.transpose() * a + g_cam;
      EXPECT_LT((m.accel.cast<double>() - expected).norm(), 0.25);
      mean_residual += m.accel.cast<double>() - g_cam;
      max_linear = std::max(max_linear, a.norm());
      // Body rates from the true attitude.
      const Eigen::AngleAxisd da(pm.R_world_camera.transpose() * pp.R_world_camera);
      const Eigen::Vector3d w = da.axis() * da.angle() / (2.0 * h);
      EXPECT_LT((m.gyro.cast<double>() - w).norm(), 0.03);
      ++n;
    }
    prev_frame = f.stamp;
  }
  ASSERT_GT(n, 400);
  // The head bobs (linear acceleration up to ~2 m/s^2) but on average the accelerometer reads
  // gravity in the camera frame.
  EXPECT_GT(max_linear, 1.0);
  EXPECT_LT(max_linear, 3.0);
  EXPECT_LT((mean_residual / n).norm(), 0.3);
}

TEST(Simulator, StandingStillTheAccelerometerReadsGravityAndTheHeadDoesNotMove) {
  SimSource s("office", still());
  const FrameSet f = grab_index(s, 2);
  ASSERT_GE(f.imu.size(), 6u);
  for (const ImuSample& m : f.imu) {
    const SimPose p = s.pose_at(m.stamp);
    const Eigen::Vector3d g_cam = p.R_world_camera.transpose() * Eigen::Vector3d(0, 0, kGravity);
    EXPECT_LT((m.accel.cast<double>() - g_cam).norm(), 0.2);
    EXPECT_NEAR(m.accel.norm(), kGravity, 0.2);
  }
  EXPECT_TRUE(s.pose_at(s.stamp_of(0)).position.isApprox(s.pose_at(s.stamp_of(3)).position));
}

TEST(Simulator, WalkingMovesForwardAtAboutOneMetrePerSecond) {
  SimOptions o;
  o.render_stereo = false;
  SimSource s("corridor", o);
  const SimPose a = s.pose_at(s.stamp_of(0)), b = s.pose_at(s.stamp_of(60));
  EXPECT_NEAR((b.position - a.position).head<2>().norm(), 2.0, 0.1);
  // The pitch stays within the wearable's range and the head rolls with the gait.
  double min_pitch = 90.0, max_pitch = 0.0, max_roll = 0.0;
  for (int i = 0; i < 90; ++i) {
    const Eigen::Matrix3d R = s.pose_at(s.stamp_of(static_cast<std::size_t>(i))).R_world_camera;
    const double pitch = std::asin(-R.col(2).z()) * 180.0 / M_PI;
    min_pitch = std::min(min_pitch, pitch);
    max_pitch = std::max(max_pitch, pitch);
    max_roll = std::max(max_roll, std::abs(std::asin(R.col(0).z()) * 180.0 / M_PI));
  }
  EXPECT_GE(min_pitch, 10.0);
  EXPECT_LE(max_pitch, 35.0);
  EXPECT_GT(max_pitch - min_pitch, 2.0);
  EXPECT_GT(max_roll, 1.5);
  EXPECT_LT(max_roll, 3.5);
}

TEST(Simulator, SunShadowsOnlyDarkenAndLeaveGeometryAndTruthAlone) {
  SimOptions o = still(true);
  o.passive_stereo = true;
  SimSource plain("school_road", o);
  o.sun_shadows = true;
  SimSource shadowed("school_road", o);
  const FrameSet a = grab_index(plain, 0), b = grab_index(shadowed, 0);
  EXPECT_TRUE(same_bytes(a.gt_mask, b.gt_mask));
  EXPECT_TRUE(same_bytes(a.gt_depth, b.gt_depth));
  EXPECT_TRUE(same_bytes(a.depth, b.depth));
  // Same seed, same sensor noise: a shadow can only remove sunlight.
  cv::Mat brighter, darker;
  cv::Mat ga, gb;
  cv::cvtColor(a.color, ga, cv::COLOR_BGR2GRAY);
  cv::cvtColor(b.color, gb, cv::COLOR_BGR2GRAY);
  cv::compare(gb, ga, brighter, cv::CMP_GT);
  const cv::Mat much_darker = (ga - gb) > 20;
  EXPECT_EQ(cv::countNonZero(brighter), 0);
  EXPECT_GT(cv::countNonZero(much_darker & b.gt_mask), 500) << "shadows fall on the sidewalk";
  cv::compare(b.ir_left, a.ir_left, brighter, cv::CMP_GT);
  EXPECT_EQ(cv::countNonZero(brighter), 0);
}

// Left-camera depth of pixel (u, v) on the floor plane z = 0, analytically.
double left_floor_depth(const SimPose& p, int u, int v) {
  const Eigen::Vector3d o = p.position + p.R_world_camera.col(0) * kLeftX;
  return -o.z() / ray(p, u, v).z();
}

TEST(Simulator, TrueDisparityIsFxBaselineOverTheLeftCameraDepth) {
  SimSource s("office", still(true));
  const FrameSet f = grab_index(s, 0);
  const SimPose p = s.pose_at(f.stamp);
  // The bottom rows see only floor.
  for (int v = 440; v < 480; v += 5) {
    for (int u = 0; u < 640; u += 9) {
      const double z = left_floor_depth(p, u, v);
      EXPECT_NEAR(f.gt_disparity.at<float>(v, u), kFx * kB / z, 1e-3) << u << "," << v;
    }
  }
  // A point seen in colour at depth z sits fx * 0.025 / z px to the right in the left image
  // (pure x translation, same depth).
  const Eigen::Vector3d x = point(p, 300, 300, f.gt_depth.at<float>(300, 300));
  const Eigen::Vector3d o_left = p.position + p.R_world_camera.col(0) * kLeftX;
  const Eigen::Vector3d c = p.R_world_camera.transpose() * (x - o_left);
  const double ul = kFx * c.x() / c.z() + kCx;
  const int iu = static_cast<int>(std::lround(ul));
  EXPECT_NEAR(f.gt_disparity.at<float>(300, iu), kFx * kB / c.z(), 0.05);
}

// Mean absolute difference between the left image and the right image warped by a disparity.
double warp_error(const FrameSet& f, float disparity_scale) {
  cv::Mat map_x(f.ir_left.size(), CV_32FC1), map_y(f.ir_left.size(), CV_32FC1);
  for (int v = 0; v < map_x.rows; ++v)
    for (int u = 0; u < map_x.cols; ++u) {
      map_x.at<float>(v, u) =
          static_cast<float>(u) - disparity_scale * f.gt_disparity.at<float>(v, u);
      map_y.at<float>(v, u) = static_cast<float>(v);
    }
  cv::Mat warped;
  cv::remap(f.ir_right, warped, map_x, map_y, cv::INTER_LINEAR);
  cv::Mat diff;
  cv::absdiff(f.ir_left, warped, diff);
  // Only where the disparity is defined and the sample stays inside the image.
  const cv::Mat valid = (f.gt_disparity > 0) & (map_x >= 0) & (map_x <= map_x.cols - 1);
  return cv::mean(diff, valid)[0];
}

TEST(Simulator, StereoPairsAreRectifiedWithTheTrueDisparity) {
  for (bool passive : {false, true}) {
    SCOPED_TRACE(passive ? "passive" : "active");
    SimOptions o = still(true);
    o.passive_stereo = passive;
    SimSource s(passive ? "school_road" : "office", o);
    const FrameSet f = grab_index(s, 0);
    const double right = warp_error(f, 1.f), wrong = warp_error(f, 0.f);
    EXPECT_LT(right, 6.0);
    EXPECT_GT(wrong, 1.5 * right);
    cv::Scalar mean, sd;
    cv::meanStdDev(f.ir_left, mean, sd);
    EXPECT_GT(sd[0], 5.0);
  }
}

TEST(Simulator, ActivePairShowsProjectedDotsThatFadeWithRange) {
  SimSource s("corridor", still(true));
  const FrameSet f = grab_index(s, 0);
  // Dots make the near floor's IR image much more contrasted (high-pass energy) than the far floor.
  cv::Mat lap;
  cv::Laplacian(f.ir_left, lap, CV_32F);
  cv::Mat near_mask = (f.gt_disparity > kFx * kB / 2.0);
  cv::Mat far_mask = (f.gt_disparity < kFx * kB / 6.0) & (f.gt_disparity > 0);
  cv::Mat abs_lap = cv::abs(lap);
  const double near_energy = cv::mean(abs_lap, near_mask)[0];
  const double far_energy = cv::mean(abs_lap, far_mask)[0];
  EXPECT_GT(near_energy, 2.0 * far_energy);
}

// Outdoor pavements carry centimetre-scale grain, as real ones do: the band-pass texture of the
// passive left image (Gaussian sigma 1 px minus a 9x9 box of it, RMS over the ground seen at
// 3.5-9 mm per pixel, i.e. about 2-5 m) reaches the level measured on the real road images in
// ../shared/data (5.0-5.7 DN KITTI odometry 00, 5.7-6.7 DN libelas urban1/4, 10.4 DN PCL car pair).
// Without the grain the sidewalk of school_road had 1.7-2.4 DN, about its own sensor noise, and
// passive stereo on it was wrong by > 1 px at 41 % of pixels (docs/simulator.md, "Materials").
TEST(Simulator, OutdoorPavementHasTheGrainOfRealRoads) {
  for (const std::string scene : {"school_road", "playground", "open_field"}) {
    SimOptions o;
    o.frames = 2;
    o.render_stereo = true;
    o.passive_stereo = true;
    SimSource src(scene, o);
    const double fx = src.calibration().color.fx;
    double sum2 = 0.0;
    long n = 0;
    FrameSet f;
    while (src.grab(f) == FrameSetSource::Grab::Ok) {
      cv::Mat grey, g1, bp;
      f.ir_left.convertTo(grey, CV_32F);
      cv::GaussianBlur(grey, g1, cv::Size(0, 0), 1.0);
      cv::blur(g1, bp, cv::Size(9, 9));
      bp = g1 - bp;
      // Ground seen at 3.5-9 mm per pixel, eroded so that no window straddles another surface (the
      // mask is the colour camera's, 2.5 cm beside the left one).
      cv::Mat ground(f.gt_mask.size(), CV_8UC1, cv::Scalar(0));
      for (int v = 0; v < ground.rows; ++v)
        for (int u = 0; u < ground.cols; ++u) {
          const double mm = f.gt_depth.at<float>(v, u) * 1000.0 / fx;
          ground.at<std::uint8_t>(v, u) =
              f.gt_mask.at<std::uint8_t>(v, u) && mm >= 3.5 && mm < 9.0 ? 255 : 0;
        }
      cv::erode(ground, ground, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(15, 15)));
      for (int v = 0; v < ground.rows; ++v)
        for (int u = 0; u < ground.cols; ++u)
          if (ground.at<std::uint8_t>(v, u)) {
            sum2 += static_cast<double>(bp.at<float>(v, u)) * bp.at<float>(v, u);
            ++n;
          }
    }
    ASSERT_GT(n, 50000) << scene;
    const double rms = std::sqrt(sum2 / static_cast<double>(n));
    std::cout << scene << ": band-pass texture of the ground at 3.5-9 mm/px " << rms << " DN\n";
    // 4 DN: below every real road measured, twice the sidewalk without grain.
    EXPECT_GE(rms, 4.0) << scene;
    EXPECT_LE(rms, 12.0) << scene << ": rougher than any real road measured";
  }
}

}  // namespace
}  // namespace trav
