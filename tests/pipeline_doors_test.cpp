// The doors stage inside the Pipeline (params.detect_doors): it runs on Ok frames only, reports
// nothing on frames it did not judge, is off by default, and its params.yaml section round-trips
// (steady-state allocation with it on: allocation_test's PipelineSteadyStateDoors).
// sim:corridor's doors are closed leaves 2 cm proud of the side walls; the colour model needs the
// lintel line and wall above it, which the walk (camera pitched 12-20 deg down, 1.45 m high) never
// has in view within 5 m, so the corridor -- walls, skirting, a pillar, a bin -- must give no door
// at all. The colour path runs on every Ok frame (the frame's colour image is passed).
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "traversable/errors.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/simulator.hpp"

namespace trav {
namespace {

TEST(PipelineDoors, CorridorGivesNoFalseDoorAndOnlyOkFramesAreChecked) {
  SimOptions o;
  o.frames = 20;
  o.render_stereo = false;
  SimSource src("corridor", o);
  Pipeline::Params p = Pipeline::Params::indoor();
  p.detect_doors = true;
  Pipeline pipeline(src.calibration(), p);
  FrameSet f;
  int ok = 0;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const auto& r = pipeline.process(f);
    EXPECT_EQ(r.doors_checked, r.status == Status::Ok);
    EXPECT_TRUE(r.doors.empty()) << "frame " << f.index << ": a door at "
                                 << r.doors.front().bearing_deg << " deg";
    if (r.status == Status::Ok) {
      ++ok;
      EXPECT_GT(r.ms.doors, 0.0);
    }
  }
  EXPECT_GE(ok, 15);
}

TEST(PipelineDoors, OffByDefault) {
  SimOptions o;
  o.frames = 3;
  o.render_stereo = false;
  SimSource src("corridor", o);
  Pipeline pipeline(src.calibration(), Pipeline::Params::indoor());
  FrameSet f;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const auto& r = pipeline.process(f);
    EXPECT_FALSE(r.doors_checked);
    EXPECT_EQ(r.ms.doors, 0.0);
  }
}

TEST(PipelineDoors, ParamsSectionRoundTripsAndIsValidated) {
  Pipeline::Params p = Pipeline::Params::indoor();
  p.detect_doors = true;
  p.doors.min_width_m = 0.7f;
  p.planes.sample_step = 3;
  const std::string path = ::testing::TempDir() + "doors_params.yaml";
  save_pipeline_params(p, path);
  const Pipeline::Params q = load_pipeline_params(path);
  EXPECT_TRUE(q.detect_doors);
  EXPECT_FLOAT_EQ(q.doors.min_width_m, 0.7f);
  EXPECT_EQ(q.planes.sample_step, 3);
  std::remove(path.c_str());
  SimSource src("corridor");
  p.doors.max_width_m = 0.5f;  // below min_width_m
  EXPECT_THROW(Pipeline(src.calibration(), p), ConfigError);
}

}  // namespace
}  // namespace trav
