// Steady-state frames allocate nothing: malloc and friends are interposed in this executable
// (glibc resolves the library's and OpenCV's calls to these definitions too), and the pipeline is
// run over simulator frames after a warm-up with counting switched on.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "sim_frames.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/simulator.hpp"
// Last: it defines malloc and friends.
#include "malloc_counter.hpp"

namespace trav {
namespace {

using test::CountAllocations;

std::vector<FrameSet> grab_frames(const std::string& scene, int n) {
  SimOptions o;
  o.frames = n;
  o.render_stereo = false;
  SimSource src(scene, o);
  std::vector<FrameSet> frames(static_cast<std::size_t>(n));
  for (FrameSet& f : frames) {
    FrameSet tmp;
    EXPECT_EQ(src.grab(tmp), FrameSetSource::Grab::Ok);
    f = tmp;  // each frame keeps its own buffers (the source may reuse tmp's)
    f.color = tmp.color.clone();
    f.depth = tmp.depth.clone();
    f.gt_mask = tmp.gt_mask.clone();
  }
  return frames;
}

// The inputs of each stage for the last of `n` simulator frames, taken from a real pipeline run
// after a warm-up: the stage tests below call the stages on these on their own.
struct StageInputs {
  std::vector<FrameSet> frames;
  Calibration calib;
  cv::Mat cloud, prelim, trav;
  Plane plane;
  Eigen::Matrix3f R = Eigen::Matrix3f::Identity();
  float h = 0.f;
  const FrameSet& frame() const { return frames.back(); }
};

void stage_inputs(const std::string& scene, int n, const Pipeline::Params& params,
                  StageInputs& in) {
  in.frames = grab_frames(scene, n);
  in.calib = SimSource(scene).calibration();
  Pipeline pipeline(in.calib, params);
  for (const FrameSet& f : in.frames) pipeline.process(f);
  const Pipeline::FrameResult& r = pipeline.process(in.frame());
  ASSERT_EQ(r.status, Status::Ok) << r.reason;
  in.cloud = r.cloud->clone();
  in.prelim = r.prelim_mask.clone();
  in.trav = r.traversable.clone();
  in.plane = r.plane;
  in.R = r.attitude.R_world_camera;
  in.h = static_cast<float>(in.calib.camera_height);
}

TEST(Allocation, InterposerCountsAllocations) {
  // The test would pass vacuously if the interposition did not work: prove that it does.
  CountAllocations c;
  cv::Mat m(480, 640, CV_32FC1);
  std::vector<int>* v = new std::vector<int>(100);
  delete v;
  EXPECT_GE(c.count(), 2);
}

void expect_no_steady_state_allocation(const std::string& scene, const Pipeline::Params& params) {
  const std::vector<FrameSet> frames = grab_frames(scene, 24);
  SimSource src(scene);
  Pipeline pipeline(src.calibration(), params);
  for (int i = 0; i < 12; ++i) pipeline.process(frames[static_cast<std::size_t>(i)]);
  long ok = 0;
  long allocations = 0;
  {
    CountAllocations c;
    for (int i = 12; i < 24; ++i)
      ok += pipeline.process(frames[static_cast<std::size_t>(i)]).status == Status::Ok;
    allocations = c.count();
  }
  EXPECT_EQ(ok, 12) << "steady-state frames must be judged for the test to mean anything";
  EXPECT_EQ(allocations, 0) << scene << ": allocations in 12 steady-state frames";
}

// Each stage on its own, fed with the inputs of a real pipeline frame: names the stage that
// allocates.
TEST(Allocation, EachStageSteadyState) {
  StageInputs in;
  ASSERT_NO_FATAL_FAILURE(stage_inputs("office", 6, Pipeline::Params::indoor(), in));
  const FrameSet& f = in.frame();
  const Calibration& calib = in.calib;
  const cv::Mat &cloud = in.cloud, &prelim = in.prelim, &trav = in.trav;
  const Plane& plane = in.plane;
  const Eigen::Matrix3f& R = in.R;
  const float h = in.h;
  const Pipeline::Params p = Pipeline::Params::indoor();

  AttitudeEstimator att(p.attitude);
  AttitudeEstimator::State att_state;
  AttitudeEstimator::Result att_out;
  WorldFrameTransformer wft(p.transform);
  WorldFrameTransformer::Result world;
  GroundRansac ransac(p.ransac);
  GroundRansac::Workspace rws;
  GroundRansac::Result ground;
  SeededRegionGrower grower(p.grow);
  SeededRegionGrower::Workspace gws;
  SeededRegionGrower::Result grown;
  DirectionSonifier sonifier(p.sonify);
  DirectionSonifier::Workspace sws;
  DirectionSonifier::State sstate;
  std::vector<Cue> cues;
  auto run = [&](int stage) {
    switch (stage) {
      case 0:
        att(f.imu, f.stamp, att_state, att_out);
        break;
      case 1:
        wft({f.depth, calib.color, R, h}, world);
        break;
      case 2:
        ransac({cloud, &plane}, rws, ground);
        break;
      case 3:
        grower({f.color, prelim, cloud, f.depth, plane, calib.color, R, h}, gws, grown);
        break;
      case 4:
        sonifier({trav, cloud, plane, calib.color, R, h, Status::Ok}, sws, sstate, cues);
        break;
    }
  };
  const char* names[] = {"AttitudeEstimator", "WorldFrameTransformer", "GroundRansac",
                         "SeededRegionGrower", "DirectionSonifier"};
  for (int stage = 0; stage < 5; ++stage) {
    for (int i = 0; i < 3; ++i) run(stage);  // warm-up
    CountAllocations c;
    for (int i = 0; i < 5; ++i) run(stage);
    EXPECT_EQ(c.count(), 0) << names[stage] << " allocates in steady state";
  }
}

// The grower on two threads (one cv::parallel_for_ per phase) allocates nothing either: its task
// lambdas fit std::function's small buffer, and its image preparation is its own.
TEST(Allocation, GrowerTwoThreadsSteadyState) {
  StageInputs si;
  ASSERT_NO_FATAL_FAILURE(stage_inputs("school_road", 4, Pipeline::Params::outdoor(), si));
  const FrameSet& f = si.frame();
  SeededRegionGrower::Params p = SeededRegionGrower::outdoor();
  p.num_threads = 2;
  SeededRegionGrower grower(p);
  SeededRegionGrower::Workspace ws;
  SeededRegionGrower::Result grown;
  const SeededRegionGrower::Input in{f.color,  si.prelim,      si.cloud, f.depth,
                                     si.plane, si.calib.color, si.R,     si.h};
  for (int i = 0; i < 3; ++i) grower(in, ws, grown);  // warm-up (and OpenCV's pool started)
  CountAllocations c;
  for (int i = 0; i < 10; ++i) grower(in, ws, grown);
  EXPECT_EQ(c.count(), 0) << "SeededRegionGrower with num_threads = 2 allocates in steady state";
  EXPECT_GT(grown.expanded_px, 0);
}

// The wall barrier on sim:steps, where its polygons are drawn every frame (the side walls run on
// beyond the depth range), and the grower taking it as a barrier: neither allocates.
TEST(Allocation, WallBarrierSteadyState) {
  StageInputs si;
  ASSERT_NO_FATAL_FAILURE(stage_inputs("steps", 8, Pipeline::Params::indoor(), si));
  const FrameSet& f = si.frame();
  const Pipeline::Params p = Pipeline::Params::indoor();
  VerticalPlaneBarrier walls(p.walls);
  VerticalPlaneBarrier::Workspace ws;
  VerticalPlaneBarrier::Result res;
  SeededRegionGrower grower(p.grow);
  SeededRegionGrower::Workspace gws;
  SeededRegionGrower::Result grown;
  SeededRegionGrower::Input gin{f.color,  si.prelim,      si.cloud, f.depth,
                                si.plane, si.calib.color, si.R,     si.h};
  gin.barrier = &res.barrier;
  auto run = [&] {
    walls({si.cloud, f.depth, si.plane, si.calib.color, si.R, si.h}, ws, res);
    grower(gin, gws, grown);
  };
  for (int i = 0; i < 3; ++i) run();
  ASSERT_GT(res.barrier_px, 1000) << "the test needs walls beyond the depth range";
  CountAllocations c;
  for (int i = 0; i < 10; ++i) run();
  EXPECT_EQ(c.count(), 0)
      << "VerticalPlaneBarrier + grower with its barrier allocate in steady state";
}

// The obstacle detector (scan, objects, tracks, barrier) on a real pipeline frame of sim:steps (its
// drop-off and walls put cells, components and barrier pixels in every frame).
TEST(Allocation, ObstacleDetectorSteadyState) {
  StageInputs si;
  ASSERT_NO_FATAL_FAILURE(stage_inputs("steps", 6, Pipeline::Params::indoor(), si));
  const Pipeline::Params p = Pipeline::Params::indoor();
  ObstacleDetector det(p.obstacles);
  ObstacleDetector::Workspace ws;
  ObstacleDetector::State st;
  ObstacleDetector::Result res;
  EncodableLimits L = EncodableSpace()(si.calib.color, si.calib.depth.range_m, si.R, si.h);
  ObstacleDetector::Input in{si.cloud, nullptr, &si.plane, L, si.calib.color, si.R};
  in.camera_height_m = si.h;
  for (int i = 0; i < 3; ++i) det(in, ws, st, res);
  ASSERT_GT(res.obstacles.size(), 0u) << "the test needs obstacles";
  ASSERT_GT(res.barrier_px, 0);
  CountAllocations c;
  for (int i = 0; i < 10; ++i) det(in, ws, st, res);
  EXPECT_EQ(c.count(), 0) << "ObstacleDetector allocates in steady state";
}

// The moved memory in use: hazard_room, where DepthOdometry knows the step in every frame and the
// memory holds the carton and the chair below the view (the steady-state frames 12-23 are those).
TEST(Allocation, PipelineSteadyStateMovedMemory) {
  expect_no_steady_state_allocation("hazard_room", Pipeline::Params::indoor());
}

TEST(Allocation, PipelineSteadyStateSteps) {
  expect_no_steady_state_allocation("steps", Pipeline::Params::indoor());
}

TEST(Allocation, PipelineSteadyStateIndoor) {
  expect_no_steady_state_allocation("office", Pipeline::Params::indoor());
}

TEST(Allocation, PipelineSteadyStateDoors) {
  Pipeline::Params p = Pipeline::Params::indoor();
  p.detect_doors = true;
  expect_no_steady_state_allocation("corridor", p);
}

// The obstacles with PlaneSegmenter's surfaces folded in (walls, the steps' treads and the
// drop-off of sim:steps).
TEST(Allocation, PipelineSteadyStatePlaneObstacles) {
  Pipeline::Params p = Pipeline::Params::indoor();
  p.obstacles.use_planes = true;
  expect_no_steady_state_allocation("steps", p);
}

TEST(Allocation, PipelineSteadyStateOutdoor) {
  expect_no_steady_state_allocation("school_road", Pipeline::Params::outdoor());
}

// Stereo and dual mode: the DepthEnhancer (matcher, registration, the GuidedDensifier's grid
// filters, fusion) and the off-plane stereo test (Params::stereo_offplane_*) allocate nothing after
// warm-up. Before the densifier's own grid filters (enhance/grid_filters.hpp) OpenCV's resize,
// boxFilter, erode and dilate made 41 allocations per frame here.
long enhanced_mode_allocations(const char* scene, bool passive, const char* mode,
                               int offplane_cell_px) {
  SimOptions o;
  o.frames = 16;
  o.render_stereo = true;
  o.passive_stereo = passive;
  SimSource src(scene, o);
  const std::vector<FrameSet> frames = test::own_frames(src);
  EXPECT_EQ(frames.size(), 16u);
  Pipeline::Params p = passive ? Pipeline::Params::outdoor() : Pipeline::Params::indoor();
  p.set_mode(mode, true);
  p.stereo_offplane_cell_px = offplane_cell_px;
  Pipeline pipeline(src.calibration(), p);
  for (int i = 0; i < 8; ++i) pipeline.process(frames[static_cast<std::size_t>(i)]);
  long ok = 0, barred = 0;
  CountAllocations c;
  for (int i = 8; i < 16; ++i) {
    const Pipeline::FrameResult& r = pipeline.process(frames[static_cast<std::size_t>(i)]);
    ok += r.status == Status::Ok;
    barred += r.offplane_barrier_px;
  }
  const long n = c.count();
  EXPECT_EQ(ok, 8) << "steady-state frames must be judged for the test to mean anything";
  if (offplane_cell_px > 0 && passive && std::string(mode) == "stereo") {  // the verge
    EXPECT_GT(barred, 0) << "the off-plane test must run for the count to mean anything";
  }
  return n;
}

TEST(Allocation, PipelineSteadyStateStereoOffPlane) {
  EXPECT_EQ(enhanced_mode_allocations("verge_street", true, "stereo", 8), 0)
      << "allocations in 8 steady-state stereo frames (passive pair) with the off-plane test";
  EXPECT_EQ(enhanced_mode_allocations("verge_street", true, "stereo", 0), 0)
      << "allocations in 8 steady-state stereo frames (passive pair) without it";
}

TEST(Allocation, PipelineSteadyStateDualAndActiveStereo) {
  EXPECT_EQ(enhanced_mode_allocations("office", false, "dual", 8), 0)
      << "allocations in 8 steady-state dual-mode frames (active pair)";
  EXPECT_EQ(enhanced_mode_allocations("office", false, "stereo", 8), 0)
      << "allocations in 8 steady-state stereo frames (active pair)";
}

}  // namespace
}  // namespace trav
