// End-to-end behaviour of the structure-mode pipeline on simulator scenes (acceptance figures of
// issue 2) and on bad input.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "sanitizer_build.hpp"
#include "sim_frames.hpp"
#include "traversable/errors.hpp"
#include "traversable/evaluation.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/simulator.hpp"

namespace trav {
namespace {

struct SceneRun {
  ScoreSummary scores;
  long ok = 0, frames = 0;
};

SceneRun run_scene(const std::string& scene, int frames, const Pipeline::Params& params,
                   std::uint64_t seed = 7) {
  SimOptions o;
  o.frames = frames;
  o.seed = seed;
  o.render_stereo = false;
  SimSource src(scene, o);
  Pipeline pipeline(src.calibration(), params);
  SceneRun run;
  FrameSet f;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const Pipeline::FrameResult& r = pipeline.process(f);
    run.scores.add(score_frame(r.traversable, r.expanded, f.gt_mask, f.depth, r.status));
    run.ok += r.status == Status::Ok;
    ++run.frames;
  }
  return run;
}

void expect_acceptance(const std::string& scene, const Pipeline::Params& params) {
  const SceneRun run = run_scene(scene, 30, params);
  const ScoreSummary& s = run.scores;
  SCOPED_TRACE(scene + " " + s.to_json());
  std::cout << "acceptance " << scene << " " << s.to_json() << "\n";  // the figures the notes quote
  ASSERT_EQ(run.frames, 30);
  ASSERT_GT(s.gt_frames, 25) << "the scene must show ground in almost every frame";
  // Issue 2's acceptance figures.
  EXPECT_GE(s.detection_rate(), 0.95);
  EXPECT_LE(s.expansion_error(), 0.05);
  EXPECT_GE(s.precision(), 0.97);
  EXPECT_GE(s.recall_without_depth(), 0.6);
  // The expansion must actually exist: ground without depth is a real part of the scene.
  EXPECT_GT(s.gt_without_depth, s.tp / 10);
}

TEST(PipelineAcceptance, Office) { expect_acceptance("office", Pipeline::Params::indoor()); }
TEST(PipelineAcceptance, Corridor) { expect_acceptance("corridor", Pipeline::Params::indoor()); }
TEST(PipelineAcceptance, SchoolRoad) {
  expect_acceptance("school_road", Pipeline::Params::outdoor());
}
TEST(PipelineAcceptance, Playground) {
  expect_acceptance("playground", Pipeline::Params::outdoor());
}
TEST(PipelineAcceptance, Dropoff) { expect_acceptance("dropoff", Pipeline::Params::indoor()); }

// The stairs down and the lower floor beyond the drop-off edge (5 m ahead, beyond the depth range
// at first) are never traversable, in any frame. A surface point is "lower level" when its true
// depth (gt_depth) puts it more than 10 cm below the ground plane the pipeline found (checked
// against the scene's floor: camera height within 5 cm, level within 2 degrees).
TEST(PipelineAcceptance, DropoffLowerLevelIsNeverTraversable) {
  SimOptions o;
  o.frames = 30;
  o.render_stereo = false;
  SimSource src("dropoff", o);
  const Calibration& calib = src.calibration();
  Pipeline pipeline(calib, Pipeline::Params::indoor());
  FrameSet f;
  long lower = 0, lower_trav = 0, lower_no_depth = 0;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const Pipeline::FrameResult& r = pipeline.process(f);
    ASSERT_EQ(r.status, Status::Ok) << r.reason;
    EXPECT_LT(r.plane.inclination_deg(), 2.f);
    const float cam_h =
        r.plane.height_of(Eigen::Vector3f(0.f, 0.f, static_cast<float>(calib.camera_height)));
    EXPECT_NEAR(cam_h, calib.camera_height, 0.05);
    const Eigen::Matrix3f& R = r.attitude.R_world_camera;
    const CameraIntrinsics& K = calib.color;
    for (int v = 0; v < f.gt_depth.rows; ++v) {
      for (int u = 0; u < f.gt_depth.cols; ++u) {
        const float z = f.gt_depth.at<float>(v, u);
        if (!(z > 0.f)) continue;
        const Eigen::Vector3f X(static_cast<float>((u - K.cx) / K.fx) * z,
                                static_cast<float>((v - K.cy) / K.fy) * z, z);
        const Eigen::Vector3f p =
            R * X + Eigen::Vector3f(0.f, 0.f, static_cast<float>(calib.camera_height));
        if (r.plane.height_of(p) > -0.10f) continue;
        ++lower;
        lower_no_depth += !(f.depth.at<float>(v, u) > 0.f);
        lower_trav += r.traversable.at<std::uint8_t>(v, u) != 0;
      }
    }
  }
  ASSERT_GT(lower, 100000) << "the lower level must be in view";
  ASSERT_GT(lower_no_depth, lower / 2)
      << "and mostly beyond the depth range, where only colour speaks";
  // Zero tolerance would be one stray pixel from failing on noise; 1 in 10 000 is none in practice
  // (measured 0; before soft edges stopped colour-only growth at the far edge, 3-25 k lower-level
  // pixels per frame were called traversable).
  std::cout << "dropoff lower level: " << lower_trav << " of " << lower << " px traversable ("
            << lower_no_depth << " without sensor depth)\n";
  EXPECT_LE(static_cast<double>(lower_trav), 1e-4 * static_cast<double>(lower))
      << lower_trav << " of " << lower;
}

// The extra scenes steps and open_field, held to the same figures (issue 2: the pipeline is also
// scored on scenes it was not tuned on). open_field was at precision 0.961 / expansion error 0.077
// while the grower claimed ground to 40 m outdoors: 90 % of its false positives were the plaza
// 25-40 m away, which the GT horizon (25 m, docs/simulator.md) does not call traversable and which
// the image cannot vouch for (a 0.14 m curb spans < 3 px there). steps was at precision 0.964 /
// expansion error 0.131 / DR 0.93 while colour-only growth climbed the side walls beside the
// stairs, beyond the depth range and of the floor's own stone; VerticalPlaneBarrier bars them from
// their near, measured part (0.996 / 0.013 / 1.0; docs/stages/grower_and_sonifier.md).
TEST(PipelineAcceptance, OpenField) {
  expect_acceptance("open_field", Pipeline::Params::outdoor());
}
TEST(PipelineAcceptance, Steps) { expect_acceptance("steps", Pipeline::Params::indoor()); }

// Nothing farther than the grower's max_range_m (horizontal range of the TRUE surface point, from
// gt_depth and the true pose) is called traversable: the estimated plane and attitude may stretch
// the ray-plane range a little, hence 10 % slack. Before the 25 m limit (40 m outdoors) open_field
// had ~9 k px per frame at 25-39 m.
TEST(PipelineAcceptance, OpenFieldClaimsNothingBeyondMaxRange) {
  SimOptions o;
  o.frames = 10;
  o.seed = 7;
  o.render_stereo = false;
  SimSource src("open_field", o);
  const Pipeline::Params params = Pipeline::Params::outdoor();
  const double limit = 1.1 * params.grow.max_range_m;
  ASSERT_LE(params.grow.max_range_m, 25.f);
  Pipeline pipeline(src.calibration(), params);
  const CameraIntrinsics& K = src.calibration().color;
  FrameSet f;
  long beyond_ground = 0, beyond_trav = 0, trav = 0;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const Pipeline::FrameResult& r = pipeline.process(f);
    ASSERT_EQ(r.status, Status::Ok) << r.reason;
    const SimPose pose = src.pose_at(f.stamp);
    for (int v = 0; v < f.gt_depth.rows; ++v) {
      for (int u = 0; u < f.gt_depth.cols; ++u) {
        const float z = f.gt_depth.at<float>(v, u);
        if (!(z > 0.f)) continue;
        const Eigen::Vector3d X((u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z);
        const Eigen::Vector3d d = pose.R_world_camera * X;
        const bool t = r.traversable.at<std::uint8_t>(v, u) != 0;
        trav += t;
        if (std::hypot(d.x(), d.y()) <= limit || std::abs(pose.position.z() + d.z()) > 0.02)
          continue;
        ++beyond_ground;
        beyond_trav += t;
      }
    }
  }
  ASSERT_GT(beyond_ground, 10 * 5000) << "the plaza must run on beyond the limit";
  std::cout << "open_field beyond " << limit << " m: " << beyond_trav << " of " << beyond_ground
            << " ground px traversable (" << trav << " traversable in all)\n";
  EXPECT_LE(static_cast<double>(beyond_trav), 1e-3 * static_cast<double>(trav));
}

// Every frame of `src` through a pipeline built with `p`, scored against the source's GT masks.
ScoreSummary score_source(SimSource& src, const Pipeline::Params& p) {
  Pipeline pipeline(src.calibration(), p);
  ScoreSummary s;
  FrameSet f;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const Pipeline::FrameResult& r = pipeline.process(f);
    s.add(score_frame(r.traversable, r.expanded, f.gt_mask, f.depth, r.status));
  }
  return s;
}

// Dual mode: far stereo depth is noisy in height; the ground stages use it only up to the depth
// where its expected height error reaches half the tolerance (3.2 m here) and leave the rest to
// colour. Measured on 6 corridor frames: expansion error 0.03-0.04 with the rule, 0.21 using all
// stereo depth.
TEST(PipelineModes, DualModeLeavesFarStereoDepthToColour) {
  // The obstacle barrier is off here: it also stops growth on far stereo depth (this control's
  // expansion error is 0.06 with it), and the test isolates the depth rule.
  auto run = [](float sigma_px) {
    SimOptions o;
    o.frames = 6;
    SimSource src("corridor", o);
    Pipeline::Params p = Pipeline::Params::indoor();
    p.set_mode("dual");
    p.obstacles.write_barrier = false;
    p.stereo_disparity_sigma_px = sigma_px;
    return score_source(src, p);
  };
  const ScoreSummary with_rule = run(0.2f);
  SCOPED_TRACE(with_rule.to_json());
  // The control: all stereo depth, however far, used as a measurement.
  EXPECT_GT(run(0.f).expansion_error(), 0.12);
}

// Stereo mode outdoors (passive pair + IMU, no depth sensor): the ground is found in every frame
// with the structure-mode safety figures. Before session 3 the detection rate here was 0
// (school_road precision 0.921, playground recall 0.34): the simulator's pavements had no
// centimetre-scale texture, so passive matching was wrong by > 1 px at 41 % of pixels
// (simulator_test, OutdoorPavementHasTheGrainOfRealRoads), and passive stereo was trusted as far as
// active IR stereo (stereo_disparity_sigma_px 0.2 -> 5.4 m outdoors) although its ground disparity
// error is 0.28-0.34 px at 3-5 m. Measured (15 frames): school_road 0.993 precision / 0.013
// expansion error / DR 1, playground 0.990 / 0.024 / DR 1.
ScoreSummary run_stereo_outdoor(const std::string& scene, int frames, float sigma_px) {
  SimOptions o;
  o.frames = frames;
  o.seed = 7;
  o.render_stereo = true;
  o.passive_stereo = true;
  SimSource src(scene, o);
  Pipeline::Params p = Pipeline::Params::outdoor();
  p.set_mode("stereo", true);
  EXPECT_FLOAT_EQ(p.effective_stereo_disparity_sigma_px(), 0.3f)
      << "a passive pair gets the passive figure";
  p.stereo_disparity_sigma_px = sigma_px;
  // The control isolates the depth rule: the obstacle barrier alone lifts its precision to 0.98,
  // and the per-pixel noise test (next test) to 0.99.
  if (sigma_px != Pipeline::Params::kAutoSigma) {
    p.obstacles.write_barrier = false;
    p.stereo_noise_gain = 0.f;
    p.stereo_offplane_cell_px = 0;
  }
  return score_source(src, p);
}

TEST(PipelineModes, StereoModeFindsOutdoorGroundOnThePassivePair) {
  for (const std::string scene : {"school_road", "playground"}) {
    const ScoreSummary s = run_stereo_outdoor(scene, 15, Pipeline::Params::kAutoSigma);
    SCOPED_TRACE(scene + " " + s.to_json());
    EXPECT_EQ(s.gt_frames, 15);
    EXPECT_GE(s.detection_rate(), 0.95);
    EXPECT_GE(s.precision(), 0.97);
    EXPECT_LE(s.expansion_error(), 0.05);
    // Stereo depth covers the near ground; the colour expansion beyond it must still happen.
    EXPECT_GE(s.recall(), 0.7);
  }
  // The control: passive stereo trusted as far as active IR stereo (0.2 px -> 5.4 m) puts false
  // ground on the road beside the sidewalk (measured precision 0.943, expansion error 0.18).
  const ScoreSummary control = run_stereo_outdoor("school_road", 15, 0.2f);
  SCOPED_TRACE("control " + control.to_json());
  EXPECT_LT(control.precision(), 0.96);
}

// Issue 11 sec. 2: a raised grass verge (0.12 m, sim:verge_street) beside the pavement was grown
// as ground from passive stereo depth. The matcher's disparity on the grass is unbiased but its
// robust error is 0.7-1.1 px (0.2 px on the pavement), so 16-26 % of the verge's stereo pixels at
// 2-3.5 m pass the 8 cm height test and RANSAC's 5 cm band; they seed grass into the colour model
// and colour grows the verge beyond. Each stereo pixel's own noise estimate now keeps them out.
// Measured (4 frames, seed 7): verge top traversable 2.1 % (one frame 8.5 %, three 0.0 %) with the
// test, 10.0 % without; precision 0.966 against 0.878.
TEST(PipelineModes, StereoHeightsOfARaisedVergeNeedTheirOwnNoise) {
  SimOptions o;
  o.frames = 4;
  o.seed = 7;
  o.render_stereo = true;
  o.passive_stereo = true;
  SimSource src("verge_street", o);
  std::vector<SimPose> poses;
  const std::vector<FrameSet> frames = test::own_frames(src, &poses);
  ASSERT_EQ(frames.size(), 4u);
  struct Run {
    ScoreSummary s;
    long verge = 0, verge_trav = 0;
  };
  auto run = [&](float gain) {
    Pipeline::Params p = Pipeline::Params::outdoor();
    p.set_mode("stereo", true);
    p.stereo_noise_gain = gain;
    p.stereo_offplane_cell_px = 0;  // the noise test alone (the off-plane test: next test)
    Pipeline pipeline(src.calibration(), p);
    const CameraIntrinsics& K = src.calibration().color;
    Run out;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const FrameSet& fr = frames[i];
      const Pipeline::FrameResult& r = pipeline.process(fr);
      EXPECT_EQ(r.status, Status::Ok) << r.reason;
      out.s.add(score_frame(r.traversable, r.expanded, fr.gt_mask, fr.depth, r.status));
      // The verge's top face: true height 0.12 m (from the true depth and pose).
      for (int v = 0; v < fr.gt_depth.rows; ++v)
        for (int u = 0; u < fr.gt_depth.cols; ++u) {
          const double z = fr.gt_depth.at<float>(v, u);
          if (!(z > 0.0)) continue;
          const Eigen::Vector3d x =
              poses[i].R_world_camera *
                  Eigen::Vector3d((u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z) +
              poses[i].position;
          if (std::abs(x.z() - 0.12) > 0.005) continue;
          ++out.verge;
          out.verge_trav += r.traversable.at<std::uint8_t>(v, u) != 0;
        }
    }
    return out;
  };
  const Run with_test = run(1.5f), without = run(0.f);
  const double share = double(with_test.verge_trav) / double(with_test.verge);
  const double share0 = double(without.verge_trav) / double(without.verge);
  std::cout << "verge_street stereo: verge top traversable " << share << " (without the test "
            << share0 << "), precision " << with_test.s.precision() << " (" << without.s.precision()
            << ")\n";
  EXPECT_GT(with_test.verge, 100000);  // the verge is in view in every frame
  EXPECT_LT(share, 0.04);
  EXPECT_GT(share0, 0.07);
  EXPECT_GE(with_test.s.precision(), 0.95);
  EXPECT_LT(without.s.precision(), 0.90);
  EXPECT_GE(with_test.s.recall_without_depth(), 0.9);
}

// Off-plane stereo (Params::stereo_offplane_*): after the noise test, 76 % of verge_street's false
// ground in stereo mode was grown by colour alone over pixels whose stereo the test took away --
// the verge's edge and the road 0.12 m down beside the parked cars, frames 9, 11 and 14 losing the
// Detection Rate to it. Their stereo, averaged over 24 x 24 px, is still clearly off the plane and
// now bars colour there. It only ever takes ground away: every traversable pixel with the test is
// traversable without it (same seeds, same colour model, more barrier). Measured (15 frames, seed
// 7): precision 0.983 / DR 1.00 / far recall 0.976, without 0.944 / 0.87 / 0.978; dual mode does
// not use it.
TEST(PipelineModes, OffPlaneStereoKeepsColourOffTheVergeAndTheRoad) {
  if (test::kSanitizerBuild) GTEST_SKIP() << "figures need the whole sequence (release)";
  SimOptions o;
  o.frames = 15;
  o.seed = 7;
  o.render_stereo = true;
  o.passive_stereo = true;
  SimSource src("verge_street", o);
  const std::vector<FrameSet> frames = test::own_frames(src);
  ASSERT_EQ(frames.size(), 15u);
  auto params = [](const char* mode, int cell) {
    Pipeline::Params p = Pipeline::Params::outdoor();
    p.set_mode(mode, true);
    p.stereo_offplane_cell_px = cell;
    return p;
  };
  Pipeline with(src.calibration(), params("stereo", 8)),
      without(src.calibration(), params("stereo", 0)), dual(src.calibration(), params("dual", 8));
  ScoreSummary s_with, s_without;
  long barred = 0, added = 0;
  for (const FrameSet& fr : frames) {
    const Pipeline::FrameResult& a = with.process(fr);
    ASSERT_EQ(a.status, Status::Ok) << a.reason;
    s_with.add(score_frame(a.traversable, a.expanded, fr.gt_mask, fr.depth, a.status));
    barred += a.offplane_barrier_px;
    ASSERT_EQ(a.offplane_barrier != nullptr, a.offplane_barrier_px > 0);
    const cv::Mat trav_with = a.traversable.clone();
    const Pipeline::FrameResult& b = without.process(fr);
    ASSERT_EQ(b.status, Status::Ok) << b.reason;
    EXPECT_EQ(b.offplane_barrier_px, 0);
    s_without.add(score_frame(b.traversable, b.expanded, fr.gt_mask, fr.depth, b.status));
    cv::Mat more;
    cv::bitwise_and(trav_with, ~b.traversable, more);
    added += cv::countNonZero(more);
    const Pipeline::FrameResult& d = dual.process(fr);
    EXPECT_EQ(d.offplane_barrier_px, 0) << "dual mode does not use the test";
  }
  std::cout << "verge_street stereo, off-plane stereo test: " << s_with.to_json()
            << "\nwithout: " << s_without.to_json() << "\n";
  EXPECT_EQ(added, 0) << "the test made pixels traversable";
  EXPECT_GT(barred, 15 * 5000);  // the verge's edge and the road beyond the kerb in every frame
  EXPECT_GE(s_with.precision(), 0.975);
  EXPECT_GE(s_with.detection_rate(), 0.999);
  EXPECT_GE(s_with.recall_without_depth(), s_without.recall_without_depth() - 0.01);
  EXPECT_LT(s_without.precision(), 0.95);
  EXPECT_LT(s_without.detection_rate(), 0.9);
}

// The heading change the obstacle tracks turn by is the world frame's: its forward axis is the
// optical axis' horizontal projection, which the simulator's head roll (3 deg at half the step
// frequency) swings by up to 0.3 deg a frame while the camera is pitched down. The gyro's vertical
// rate alone (what the tracks turned by before) misses that swing; the whole rotation over the
// frame does not. Truth: the heading of each frame's true optical axis.
TEST(PipelineHeading, FollowsTheWorldFramesTurnWhileThePitchedHeadRolls) {
  SimOptions o;
  o.frames = 40;
  o.render_stereo = false;
  SimSource src("hazard_room", o);
  Pipeline pipeline(src.calibration(), Pipeline::Params::indoor());
  const Eigen::Matrix3d R_ci = src.calibration().R_camera_imu;
  FrameSet f;
  double prev_heading = 0.0, worst = 0.0, worst_vertical = 0.0, swing = 0.0;
  int n = 0;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const Pipeline::FrameResult& r = pipeline.process(f);
    const SimPose pose = src.pose_at(f.stamp);
    const Eigen::Vector3d axis = pose.R_world_camera.col(2);
    const double heading = std::atan2(axis.x(), axis.y()) * 180.0 / M_PI;  // right > 0
    if (n > 0 && r.attitude.status == Status::Ok) {
      const double truth = heading - prev_heading;
      worst = std::max(worst, std::abs(r.heading_change_deg - truth));
      swing = std::max(swing, std::abs(truth));
      // The gyro's rate about the vertical alone, over the same samples.
      const Eigen::Vector3d up_imu =
          (r.attitude.R_world_camera.cast<double>() * R_ci).transpose() * Eigen::Vector3d::UnitZ();
      double vertical = 0.0;
      for (std::size_t i = 1; i < f.imu.size(); ++i)
        vertical += up_imu.dot(f.imu[i].gyro.cast<double>()) *
                    to_seconds(f.imu[i].stamp - f.imu[i - 1].stamp);
      vertical *= static_cast<double>(f.imu.size()) / static_cast<double>(f.imu.size() - 1);
      worst_vertical = std::max(worst_vertical, std::abs(-vertical * 180.0 / M_PI - truth));
    }
    prev_heading = heading;
    ++n;
  }
  std::printf(
      "heading change: true swing up to %.3f deg a frame; error %.4f deg (vertical rate "
      "alone %.4f)\n",
      swing, worst, worst_vertical);
  EXPECT_GT(swing, 0.15);          // the sway is there to be followed
  EXPECT_GT(worst_vertical, 0.1);  // ...and the vertical rate alone does not follow it
  // Measured 0.039 deg (the filtered attitude's own roll error moves the estimated forward axis).
  EXPECT_LT(worst, 0.06);
}

TEST(PipelineDeterminism, SameInputSameOutput) {
  SimOptions o;
  o.frames = 5;
  o.render_stereo = false;
  SimSource a("corridor", o), b("corridor", o);
  Pipeline pa(a.calibration(), Pipeline::Params::indoor()),
      pb(b.calibration(), Pipeline::Params::indoor());
  FrameSet fa, fb;
  while (a.grab(fa) == FrameSetSource::Grab::Ok) {
    ASSERT_EQ(b.grab(fb), FrameSetSource::Grab::Ok);
    const Pipeline::FrameResult& ra = pa.process(fa);
    const Pipeline::FrameResult& rb = pb.process(fb);
    ASSERT_EQ(ra.status, rb.status);
    EXPECT_EQ(cv::countNonZero(ra.traversable != rb.traversable), 0);
    EXPECT_EQ(ra.plane.d, rb.plane.d);
    for (std::size_t i = 0; i < ra.cues.size(); ++i)
      EXPECT_EQ(ra.cues[i].length_m, rb.cues[i].length_m);
  }
}

// Stereo and dual mode on two threads (set_mode's pipeline steps, grower, RANSAC and the
// enhancer's own steps) give exactly what every stage gives on one: the depth and its sources, the
// measured depth, the plane, the masks and the scan. Passive (the verge) and active (the cluttered
// room) pairs, 4 frames each (the room's last two recall its table from the head-clearance memory).
TEST(PipelineDeterminism, StereoModesGiveTheSameOutputOnOneAndTwoThreads) {
  for (const auto& [scene, passive] :
       {std::pair<const char*, bool>{"verge_street", true}, {"hazard_room", false}}) {
    SimOptions o;
    o.frames = 4;
    o.render_stereo = true;
    o.passive_stereo = passive;
    SimSource src(scene, o);
    const std::vector<FrameSet> frames = test::own_frames(src);
    for (const char* mode : {"stereo", "dual"}) {
      SCOPED_TRACE(std::string(scene) + " " + mode);
      Pipeline::Params two = passive ? Pipeline::Params::outdoor() : Pipeline::Params::indoor();
      two.set_mode(mode, passive);
      ASSERT_EQ(two.num_threads, 2);
      ASSERT_EQ(two.grow.num_threads, 2);
      ASSERT_EQ(two.ransac.num_threads, 2);
      ASSERT_EQ(two.enhancer.num_threads, 2);
      Pipeline::Params one = two;
      one.num_threads = one.grow.num_threads = one.ransac.num_threads = one.enhancer.num_threads =
          1;
      Pipeline p1(src.calibration(), one), p2(src.calibration(), two);
      long recalled = 0;  // cells of the head-clearance memory (hazard_room's table)
      for (const FrameSet& f : frames) {
        const Pipeline::FrameResult& a = p1.process(f);
        const cv::Mat depth = a.depth ? a.depth->clone() : cv::Mat();
        const cv::Mat source = a.depth_source ? a.depth_source->clone() : cv::Mat();
        const cv::Mat measured = a.measured_depth ? a.measured_depth->clone() : cv::Mat();
        const cv::Mat trav = a.traversable.clone(), expanded = a.expanded.clone();
        const Status status = a.status;
        const float d = a.plane.d;
        const VirtualScan scan = a.scan;
        const int memory_cells = a.head_memory_cells;
        const Pipeline::FrameResult& b = p2.process(f);
        EXPECT_EQ(memory_cells, b.head_memory_cells);
        recalled += memory_cells;
        ASSERT_EQ(status, Status::Ok) << a.reason;
        ASSERT_EQ(b.status, status) << b.reason;
        ASSERT_TRUE(b.depth && b.depth_source && b.measured_depth);
        EXPECT_EQ(cv::countNonZero(depth != *b.depth), 0);
        EXPECT_EQ(cv::countNonZero(source != *b.depth_source), 0);
        EXPECT_EQ(cv::countNonZero(measured != *b.measured_depth), 0);
        EXPECT_EQ(d, b.plane.d);
        EXPECT_EQ(cv::countNonZero(trav != b.traversable), 0);
        EXPECT_EQ(cv::countNonZero(expanded != b.expanded), 0);
        EXPECT_EQ(scan.body, b.scan.body);
        EXPECT_EQ(scan.head, b.scan.head);
        EXPECT_EQ(scan.dropoff, b.scan.dropoff);
        EXPECT_EQ(scan.unknown, b.scan.unknown);
      }
      if (!passive) {
        EXPECT_GT(recalled, 0);  // the memory ran in the frames compared
      }
    }
  }
}

// --- Bad input: never a crash, never "traversable" from data we do not have. ---

class PipelineBadInput : public ::testing::Test {
 protected:
  void SetUp() override {
    SimOptions o;
    o.frames = 8;
    o.render_stereo = false;
    src_ = std::make_unique<SimSource>("office", o);
    pipeline_ = std::make_unique<Pipeline>(src_->calibration(), Pipeline::Params::indoor());
    // Warm up on good frames so that the pipeline has a plane and cues to lose.
    for (int i = 0; i < 4; ++i) {
      ASSERT_EQ(src_->grab(frame_), FrameSetSource::Grab::Ok);
      ASSERT_EQ(pipeline_->process(frame_).status, Status::Ok);
    }
    ASSERT_EQ(src_->grab(frame_), FrameSetSource::Grab::Ok);
  }
  void expect_unknown(const Pipeline::FrameResult& r, Status expected) {
    EXPECT_EQ(r.status, expected) << r.reason;
    EXPECT_FALSE(r.reason.empty());
    EXPECT_EQ(cv::countNonZero(r.traversable), 0);
    EXPECT_EQ(r.trav_px, 0);
    ASSERT_EQ(r.cues.size(), 5u);
    for (const Cue& c : r.cues) EXPECT_EQ(c.state, CueState::Unknown);
  }
  std::unique_ptr<SimSource> src_;
  std::unique_ptr<Pipeline> pipeline_;
  FrameSet frame_;
};

TEST_F(PipelineBadInput, DepthColourSizeMismatch) {
  cv::Mat small;
  cv::resize(frame_.depth, small, cv::Size(320, 240), 0, 0, cv::INTER_NEAREST);
  frame_.depth = small;
  expect_unknown(pipeline_->process(frame_), Status::BadFrame);
}

TEST_F(PipelineBadInput, AllZeroDepth) {
  frame_.depth = cv::Mat::zeros(frame_.depth.size(), CV_32FC1);
  expect_unknown(pipeline_->process(frame_), Status::InsufficientDepth);
}

TEST_F(PipelineBadInput, AllNaNDepth) {
  frame_.depth =
      cv::Mat(frame_.depth.size(), CV_32FC1, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  expect_unknown(pipeline_->process(frame_), Status::InsufficientDepth);
}

TEST_F(PipelineBadInput, NaNAndInfSprinkledInDepthAreNotGround) {
  cv::Mat d = frame_.depth.clone();
  for (int v = 0; v < d.rows; v += 3) {
    for (int u = 0; u < d.cols; u += 3) {
      d.at<float>(v, u) = (u + v) % 2 ? std::numeric_limits<float>::quiet_NaN()
                                      : std::numeric_limits<float>::infinity();
    }
  }
  frame_.depth = d;
  const Pipeline::FrameResult& r = pipeline_->process(frame_);
  ASSERT_EQ(r.status, Status::Ok) << r.reason;
  // Precision against the ground truth is unharmed.
  const FrameScore s =
      score_frame(r.traversable, r.expanded, frame_.gt_mask, frame_.depth, r.status);
  EXPECT_GE(s.precision(), 0.97);
}

TEST_F(PipelineBadInput, MissingImuForAFrame) {
  frame_.imu.clear();
  expect_unknown(pipeline_->process(frame_), Status::NoImu);
}

TEST_F(PipelineBadInput, StaleImu) {
  for (ImuSample& s : frame_.imu) s.stamp -= kNanosPerSecond;  // one second old
  expect_unknown(pipeline_->process(frame_), Status::StaleImu);
}

TEST_F(PipelineBadInput, NoColourImage) {
  frame_.color = cv::Mat();
  expect_unknown(pipeline_->process(frame_), Status::BadFrame);
}

TEST_F(PipelineBadInput, UnreadableFrameFromTheSource) {
  frame_.error = "rgb/1.5.png: cannot decode";
  expect_unknown(pipeline_->process(frame_), Status::BadFrame);
}

TEST_F(PipelineBadInput, RecoversAfterTheBadFrame) {
  frame_.imu.clear();
  pipeline_->process(frame_);
  ASSERT_EQ(src_->grab(frame_), FrameSetSource::Grab::Ok);
  EXPECT_EQ(pipeline_->process(frame_).status, Status::Ok);
}

TEST(PipelineConfig, InvalidStageParamsAreReportedAtConstruction) {
  Pipeline::Params p = Pipeline::Params::indoor();
  p.ransac.inlier_threshold_m = -0.02f;
  p.min_valid_depth_fraction = 2.f;
  SimSource src("office");
  EXPECT_THROW(Pipeline pipeline(src.calibration(), p), ConfigError);
}

}  // namespace
}  // namespace trav
