#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "traversable/calibration.hpp"
#include "traversable/errors.hpp"
#include "traversable/pipeline.hpp"

namespace trav {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

std::string write_temp(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / "trav_params_test";
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p.string();
}

std::string load_error(const std::string& path) {
  try {
    load_pipeline_params(path);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

// p saved to a temporary file `name` and loaded back.
Pipeline::Params round_trip(const Pipeline::Params& p, const std::string& name) {
  const std::string path = write_temp(name, "");
  save_pipeline_params(p, path);
  return load_pipeline_params(path);
}

TEST(PipelineParams, RoundTripKeepsEveryField) {
  Pipeline::Params p = Pipeline::Params::outdoor();
  p.ransac.iterations = 77;
  p.ransac.seed = 12345;
  p.grow.hue_strict_deg = 3.5f;
  p.sonify.sectors = 7;
  p.attitude.use_gyro = false;
  p.min_valid_depth_fraction = 0.125f;
  const std::string path = (fs::temp_directory_path() / "trav_params_roundtrip.yaml").string();
  save_pipeline_params(p, path);
  const Pipeline::Params q = load_pipeline_params(path);
  EXPECT_EQ(q.ransac.iterations, 77);
  EXPECT_EQ(q.ransac.seed, 12345u);
  EXPECT_FLOAT_EQ(q.grow.hue_strict_deg, 3.5f);
  EXPECT_EQ(q.sonify.sectors, 7);
  EXPECT_FALSE(q.attitude.use_gyro);
  EXPECT_FLOAT_EQ(q.min_valid_depth_fraction, 0.125f);
  EXPECT_FLOAT_EQ(q.transform.max_depth_m, p.transform.max_depth_m);
}

// Off-plane stereo's fields (pipeline section) round-trip, and each range problem names its key.
TEST(PipelineParams, OffPlaneStereoFieldsRoundTripAndNameTheirProblems) {
  Pipeline::Params p = Pipeline::Params::outdoor();
  p.stereo_offplane_cell_px = 12;
  p.stereo_offplane_height_m = 0.07f;
  p.stereo_offplane_sigmas = 2.5f;
  p.stereo_offplane_support_px = 7;
  p.stereo_offplane_depth_factor = 1.5f;
  const Pipeline::Params q = round_trip(p, "offplane_roundtrip.yaml");
  EXPECT_EQ(q.stereo_offplane_cell_px, 12);
  EXPECT_FLOAT_EQ(q.stereo_offplane_height_m, 0.07f);
  EXPECT_FLOAT_EQ(q.stereo_offplane_sigmas, 2.5f);
  EXPECT_EQ(q.stereo_offplane_support_px, 7);
  EXPECT_FLOAT_EQ(q.stereo_offplane_depth_factor, 1.5f);
  const std::string bad = write_temp("offplane_bad.yaml",
                                     "%YAML:1.0\npipeline:\n  stereo_offplane_cell_px: 2\n"
                                     "  stereo_offplane_height_m: 0\n"
                                     "  stereo_offplane_sigmas: -1\n"
                                     "  stereo_offplane_support_px: 40\n"
                                     "  stereo_offplane_depth_factor: 0\n");
  const std::string msg = load_error(bad);
  for (const char* want : {
           "pipeline.stereo_offplane_cell_px = 2: must be 0 (off) or in [4, 32]",
           "pipeline.stereo_offplane_height_m = 0: must be in (0, 1]",
           "pipeline.stereo_offplane_sigmas = -1: must be in [0, 10]",
           "pipeline.stereo_offplane_support_px = 40: must be in [1, 31]",
           "pipeline.stereo_offplane_depth_factor = 0: must be in (0, 10]",
       }) {
    EXPECT_THAT(msg, HasSubstr(want));
  }
}

// Far stereo in the grower (pipeline section): the fields round-trip, each range problem is named.
TEST(PipelineParams, FarStereoShadowFieldsRoundTripAndNameTheirProblems) {
  Pipeline::Params p = Pipeline::Params::indoor();
  p.stereo_shadow_clear_sigmas = 2.5f;
  p.stereo_shadow_clear_max_m = 0.08f;
  p.stereo_far_head_clearance = false;
  const Pipeline::Params q = round_trip(p, "shadow_clear_roundtrip.yaml");
  EXPECT_FLOAT_EQ(q.stereo_shadow_clear_sigmas, 2.5f);
  EXPECT_FLOAT_EQ(q.stereo_shadow_clear_max_m, 0.08f);
  EXPECT_FALSE(q.stereo_far_head_clearance);
  const std::string bad = write_temp("shadow_clear_bad.yaml",
                                     "%YAML:1.0\npipeline:\n  stereo_shadow_clear_sigmas: 11\n"
                                     "  stereo_shadow_clear_max_m: 0.2\n");
  const std::string msg = load_error(bad);
  EXPECT_THAT(msg, HasSubstr("pipeline.stereo_shadow_clear_sigmas = 11: must be in [0, 10]"));
  EXPECT_THAT(msg, HasSubstr("pipeline.stereo_shadow_clear_max_m = 0.2: must be in (0, 0.15]"));
}

// The head-clearance memory (pipeline section): the fields round-trip, each range problem is named.
TEST(PipelineParams, HeadMemoryFieldsRoundTripAndNameTheirProblems) {
  Pipeline::Params p = Pipeline::Params::indoor();
  EXPECT_EQ(p.head_memory_frames, 30);
  EXPECT_EQ(p.head_memory_min_seen, 2);
  p.head_memory_frames = 12;
  p.head_memory_min_seen = 3;
  const Pipeline::Params q = round_trip(p, "head_memory_roundtrip.yaml");
  EXPECT_EQ(q.head_memory_frames, 12);
  EXPECT_EQ(q.head_memory_min_seen, 3);
  const std::string bad = write_temp("head_memory_bad.yaml",
                                     "%YAML:1.0\npipeline:\n  head_memory_frames: 301\n"
                                     "  head_memory_min_seen: 0\n");
  const std::string msg = load_error(bad);
  EXPECT_THAT(msg, HasSubstr("pipeline.head_memory_frames = 301: must be in [0, 300] (0 = off)"));
  EXPECT_THAT(msg, HasSubstr("pipeline.head_memory_min_seen = 0: must be in [1, 100]"));
}

// The `ground` section (issue 11): the method and VDisparityGround's fields round-trip, and each
// problem is named with its key.
TEST(PipelineParams, GroundSectionRoundTripsAndNamesItsProblems) {
  Pipeline::Params p = Pipeline::Params::outdoor();
  p.set_mode("stereo", true);
  p.ground_method = GroundMethod::CrossCheck;
  p.ground_check_max_angle_deg = 4.5f;
  p.ground_check_max_height_m = 0.2f;
  p.vdisparity.fit = VDisparityGround::LineFit::Hough;
  p.vdisparity.roll_compensation = VDisparityGround::RollCompensation::Rotate;
  p.vdisparity.no_roll = VDisparityGround::NoRollPolicy::Refuse;
  p.vdisparity.piecewise = true;
  p.vdisparity.max_disparity = 96;
  const std::string path =
      (fs::temp_directory_path() / ("trav_params_ground_" + std::to_string(::getpid()) + ".yaml"))
          .string();
  save_pipeline_params(p, path);
  const Pipeline::Params q = load_pipeline_params(path);
  fs::remove(path);
  EXPECT_EQ(q.ground_method, GroundMethod::CrossCheck);
  EXPECT_FLOAT_EQ(q.ground_check_max_angle_deg, 4.5f);
  EXPECT_FLOAT_EQ(q.ground_check_max_height_m, 0.2f);
  EXPECT_EQ(q.vdisparity.fit, VDisparityGround::LineFit::Hough);
  EXPECT_EQ(q.vdisparity.roll_compensation, VDisparityGround::RollCompensation::Rotate);
  EXPECT_EQ(q.vdisparity.no_roll, VDisparityGround::NoRollPolicy::Refuse);
  EXPECT_TRUE(q.vdisparity.piecewise);
  EXPECT_EQ(q.vdisparity.max_disparity, 96);
  EXPECT_EQ(Pipeline::Params{}.ground_method, GroundMethod::Ransac);  // the measured default
  EXPECT_EQ(Pipeline::Params{}.vdisparity.max_disparity, 0);          // the matcher's range

  const std::string bad = write_temp("ground_bad.yaml",
                                     "%YAML:1.0\nground:\n  method: lines\n"
                                     "  check_max_angle_deg: 0\n  max_disparity: 4\n"
                                     "  no_roll: maybe\n  max_slope_change_deg: 50\n");
  const std::string msg = load_error(bad);
  for (const char* want : {
           "ground.method = \"lines\": must be ransac, vdisparity or cross-check",
           "ground.check_max_angle_deg = 0: must be in (0, 45]",
           "ground.max_disparity = 4: must be in [8, 512]",
           "ground.no_roll = \"maybe\": must be estimate, widen or refuse",
           "ground.max_slope_change_deg = 50: must be in [min_slope_change_deg, 45]",
       }) {
    EXPECT_THAT(msg, HasSubstr(want));
  }
}

TEST(PipelineParams, PartialFileOverridesPreset) {
  const std::string path =
      write_temp("partial.yaml", "%YAML:1.0\npreset: outdoor\nransac:\n  iterations: 40\n");
  const Pipeline::Params q = load_pipeline_params(path);
  EXPECT_EQ(q.ransac.iterations, 40);
  EXPECT_FLOAT_EQ(q.transform.max_depth_m, Pipeline::Params::outdoor().transform.max_depth_m);
}

// Regression: a params.yaml that names the passive matcher preset but not
// pipeline.stereo_disparity_sigma_px used to keep the active-IR figure (0.2 px), which trusts
// passive stereo ground to 5.4 m instead of 3.6 m outdoors (school_road stereo-mode precision 0.943
// instead of 0.993, docs/stages/depth_enhancer.md). The figure now follows the preset unless set
// explicitly.
TEST(PipelineParams, PassivePresetInAFileGetsThePassiveDisparityNoise) {
  const Pipeline::Params a = load_pipeline_params(write_temp(
      "passive.yaml", "%YAML:1.0\npreset: outdoor\nmode: stereo\nstereo:\n  preset: passive\n"));
  EXPECT_FLOAT_EQ(a.effective_stereo_disparity_sigma_px(), 0.3f);
  const Pipeline::Params b =
      load_pipeline_params(write_temp("active.yaml", "%YAML:1.0\npreset: indoor\nmode: dual\n"));
  EXPECT_FLOAT_EQ(b.effective_stereo_disparity_sigma_px(), 0.2f);
  const Pipeline::Params c = load_pipeline_params(write_temp(
      "explicit.yaml",
      "%YAML:1.0\nstereo:\n  preset: passive\npipeline:\n  stereo_disparity_sigma_px: 0.25\n"));
  EXPECT_FLOAT_EQ(c.effective_stereo_disparity_sigma_px(), 0.25f);
  // set_mode with a passive pair resolves the same way.
  Pipeline::Params d = Pipeline::Params::outdoor();
  d.set_mode("stereo", true);
  EXPECT_FLOAT_EQ(d.effective_stereo_disparity_sigma_px(), 0.3f);
}

TEST(PipelineParams, EveryProblemIsListedAtOnce) {
  const std::string path = write_temp("bad.yaml",
                                      "%YAML:1.0\n"
                                      "ransac:\n  iterations: \"many\"\n  bogus: 1\n"
                                      "grow:\n  hue_loose_deg: [1, 2]\n"
                                      "sonfy:\n  sectors: 5\n"
                                      "attitude:\n  use_gyro: 3\n");
  const std::string msg = load_error(path);
  EXPECT_THAT(msg, HasSubstr(path));
  EXPECT_THAT(msg, HasSubstr("ransac.iterations = \"many\": must be an integer"));
  EXPECT_THAT(msg, HasSubstr("unknown key ransac.bogus"));
  EXPECT_THAT(msg, HasSubstr("grow.hue_loose_deg = a list: must be a number"));
  EXPECT_THAT(msg, HasSubstr("unknown section 'sonfy'"));
  EXPECT_THAT(msg, HasSubstr("attitude.use_gyro = 3: must be 0 or 1"));
}

TEST(PipelineParams, MissingAndMalformedFilesNameTheFile) {
  EXPECT_THAT(load_error("/nonexistent/params.yaml"),
              HasSubstr("/nonexistent/params.yaml: cannot open"));
  const std::string path = write_temp("malformed.yaml", "%YAML:1.0\nransac: {iterations: [1, 2\n");
  EXPECT_THAT(load_error(path), HasSubstr(path));
}

TEST(PipelineParams, UnknownPresetIsAnError) {
  const std::string path = write_temp("preset.yaml", "%YAML:1.0\npreset: moon\n");
  EXPECT_THAT(load_error(path), HasSubstr("preset = \"moon\": must be indoor or outdoor"));
}

TEST(PipelineParams, OutOfRangeValuesAreRejectedWhenTheFileIsRead) {
  const std::string path =
      write_temp("range.yaml", "%YAML:1.0\nransac:\n  inlier_threshold_m: -0.02\n");
  EXPECT_EQ(load_error(path), path + ": ransac.inlier_threshold_m = -0.02: must be in (0, 0.5]");
  // The stage refuses the same value on its own, with its own name.
  GroundRansac::Params r;
  r.inlier_threshold_m = -0.02f;
  try {
    GroundRansac g{r};
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_THAT(
        e.what(),
        HasSubstr(
            "GroundRansac: GroundRansac::Params::inlier_threshold_m = -0.02: must be in (0, 0.5]"));
  }
}

// Issue 15: a params.yaml gets *all* its problems in one ConfigError naming the file, type errors
// and range errors of every section together, each with the key as written in the file.
TEST(PipelineParams, EveryRangeProblemOfEverySectionIsListedWithItsKey) {
  const std::string path = write_temp("ranges.yaml",
                                      "%YAML:1.0\n"
                                      "ransac:\n  iterations: 20000000\n  num_threads: 3\n"
                                      "stereo:\n  min_disparity: 2147483647\n  preset: indoor\n"
                                      "grow:\n  canny_high: 5000\n"
                                      "walls:\n  max_range_m: 1000\n"
                                      "sonify:\n  angle_bin_deg: 0.001\n"
                                      "attitude:\n  max_imu_age_s: 0\n"
                                      "transform:\n  max_depth_m: 1000\n"
                                      "obstacles:\n  track_gate_m: 100\n"
                                      "enhance:\n  max_depth_m: 1000000.0\n"
                                      "pipeline:\n  previous_plane_frames: -1\n  matcher: bm\n");
  const std::string msg = load_error(path);
  EXPECT_EQ(msg.rfind(path + ": ", 0), 0u) << msg;
  for (const char* want : {
           "ransac.iterations = 20000000: must be in [1, 10000]",
           "ransac.num_threads = 3: must be 1 or 2",
           "stereo.min_disparity = 2147483647: must be in [0, 1024]",
           "stereo.preset = \"indoor\": must be active_ir or passive",
           "grow.canny_high = 5000: must be in [canny_low, 4096]",
           "walls.max_range_m = 1000: must be in (0, 100]",
           "sonify.angle_bin_deg = 0.001: must be in [0.25, 10]",
           "attitude.max_imu_age_s = 0: must be in (0, 10]",
           "transform.max_depth_m = 1000: must be in (min_depth_m (0.2), 100]",
           "obstacles.track_gate_m = 100: must be in (0, 5]",
           "enhance.max_depth_m = 1e+06: must be in (min_depth_m, 1000]",
           "pipeline.previous_plane_frames = -1: must be in [0, 300]",
           "pipeline.matcher = \"bm\": must be elas or sgbm",
       }) {
    EXPECT_THAT(msg, HasSubstr(want));
  }
  // One message per problem, nothing else: 13 problems joined by "; ".
  std::size_t joins = 0;
  for (std::size_t at = msg.find("; "); at != std::string::npos; at = msg.find("; ", at + 1))
    ++joins;
  EXPECT_EQ(joins, 12u) << msg;
}

TEST(PipelineParams, ValidateLabelsEachSectionAndTheConstructorListsThemAll) {
  Pipeline::Params p = Pipeline::Params::indoor();
  EXPECT_TRUE(p.validate().empty());
  EXPECT_TRUE(Pipeline::Params::outdoor().validate().empty());
  p.ransac.iterations = 0;
  p.grow.blur_ksize = 4;
  p.sonify.sectors = 0;
  p.walls.max_planes = 9;
  p.min_valid_depth_fraction = 2.f;
  p.stereo.num_disparities = 40;
  p.matcher = StereoKind::Sgbm;
  EXPECT_THAT(
      p.validate(),
      ::testing::ElementsAre(
          "ransac.iterations = 0: must be in [1, 10000]",
          "grow.blur_ksize = 4: must be odd and in [1, 31]",
          "walls.max_planes = 9: must be in [0, 8]", "sonify.sectors = 0: must be in [1, 64]",
          "pipeline.min_valid_depth_fraction = 2: must be in [0, 1]",
          "stereo.num_disparities = 40: must be in [16, 1024] and divisible by 16 (sgbm)"));
  try {
    Pipeline pipeline(calibration_preset("sim"), p);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind("Pipeline::Params: ransac.iterations = 0", 0), 0u) << what;
    EXPECT_THAT(what, HasSubstr("; stereo.num_disparities = 40"));
  }
}

// The same guard as calib.yaml (libtraversable/core/io/yaml_guard.hpp), issue 14.
TEST(PipelineParams, HostileFilesGetAFileAndReasonNeverACrashOrHang) {
  EXPECT_THAT(
      load_error(write_temp("deep.yaml", "%YAML:1.0\nransac: " + std::string(80000, '[') + "\n")),
      HasSubstr("deep.yaml: malformed YAML: line 2: [ ] / { } nested more than 8 deep"));
  EXPECT_THAT(load_error(write_temp("flowmap.yaml", "%YAML:1.0\nransac: { : 1 }\n")),
              HasSubstr("flowmap.yaml: malformed YAML"));
  EXPECT_THAT(load_error(write_temp("hang.yaml", "   -h\n0\n\n")),
              HasSubstr("must be a map of sections"));
  EXPECT_THAT(load_error(write_temp("wrap.yaml", "%YAML:1.0\nransac:\n  iterations: 4294967336\n")),
              HasSubstr("wrap.yaml: malformed YAML: line 3: integer '4294967336' is out of range"));
  EXPECT_EQ(load_error("/dev/zero"), "/dev/zero: parameter file is not a regular file");
  EXPECT_THAT(load_error("/nonexistent/params.yaml"),
              HasSubstr("/nonexistent/params.yaml: cannot open parameter file"));
}

// Issue 14: parameters had no upper bounds; each of these was accepted (and cost seconds per frame,
// a bad_alloc or an integer overflow in the matcher).
TEST(PipelineParams, UpperBoundsAreChecked) {
  const auto error_of = [](const Pipeline::Params& p) -> std::string {
    try {
      Pipeline pipeline(calibration_preset("sim"), p);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "no error";
  };
  Pipeline::Params p = Pipeline::Params::indoor();
  p.ransac.iterations = 20000000;
  EXPECT_THAT(error_of(p), HasSubstr("ransac.iterations = 20000000: must be in [1, 10000]"));
  p = Pipeline::Params::indoor();
  p.ransac.iterations = 10000;
  EXPECT_EQ(error_of(p), "no error");
  p = Pipeline::Params::outdoor();
  p.set_mode("stereo");
  p.stereo.min_disparity = 2147483647;
  EXPECT_THAT(error_of(p), HasSubstr("stereo.min_disparity = 2147483647: must be in [0, 1024]"));
  p = Pipeline::Params::indoor();
  p.previous_plane_frames = 1000000;
  EXPECT_THAT(error_of(p),
              HasSubstr("pipeline.previous_plane_frames = 1000000: must be in [0, 300]"));
}

// The planar surfaces in the obstacles: on with stereo depth (stereo, dual), off in the structure
// modes (docs/stages/obstacles.md, "Planar surfaces"); the file's `obstacles` section overrides the
// mode's choice.
TEST(PipelineParams, ModeChoosesPlaneObstaclesAndTheFileOverridesIt) {
  Pipeline::Params p = Pipeline::Params::indoor();
  EXPECT_FALSE(p.obstacles.use_planes);
  for (const char* m : {"stereo", "dual"}) {
    p.set_mode(m);
    EXPECT_TRUE(p.obstacles.use_planes) << m;
  }
  for (const char* m : {"structure", "structure+densify"}) {
    p.set_mode(m);
    EXPECT_FALSE(p.obstacles.use_planes) << m;
  }
  EXPECT_TRUE(load_pipeline_params(write_temp("planes_dual.yaml", "%YAML:1.0\nmode: dual\n"))
                  .obstacles.use_planes);
  const Pipeline::Params q = load_pipeline_params(
      write_temp("planes_off.yaml",
                 "%YAML:1.0\nmode: dual\nobstacles:\n  use_planes: 0\n  plane_max_rms_m: 0.05\n"));
  EXPECT_FALSE(q.obstacles.use_planes);
  EXPECT_FLOAT_EQ(q.obstacles.plane_max_rms_m, 0.05f);
  EXPECT_THAT(
      load_error(write_temp("planes_bad.yaml", "%YAML:1.0\nobstacles:\n  plane_max_rms_m: 0.5\n")),
      HasSubstr("plane_max_rms_m = 0.5: must be in (0, 0.2]"));
}

// The thread counts of stereo and dual mode (docs/performance.md): set by the mode, overridden by
// the file's keys, and bounded.
TEST(PipelineParams, StereoModesRunOnTwoThreadsAndTheFileCanSayOne) {
  for (const char* m : {"stereo", "dual"}) {
    Pipeline::Params p = Pipeline::Params::indoor();
    p.set_mode(m);
    EXPECT_EQ(p.num_threads, 2) << m;
    EXPECT_EQ(p.enhancer.num_threads, 2) << m;
    EXPECT_EQ(p.grow.num_threads, 2) << m;
    EXPECT_EQ(p.ransac.num_threads, 2) << m;
  }
  const Pipeline::Params s = Pipeline::Params::indoor();
  EXPECT_EQ(s.num_threads, 1);  // structure mode: one core
  EXPECT_EQ(s.grow.num_threads, 1);
  const Pipeline::Params q = load_pipeline_params(
      write_temp("threads_one.yaml",
                 "%YAML:1.0\nmode: stereo\npipeline:\n  num_threads: 1\nenhance:\n"
                 "  num_threads: 1\n"));
  EXPECT_EQ(q.num_threads, 1);
  EXPECT_EQ(q.enhancer.num_threads, 1);
  EXPECT_EQ(q.grow.num_threads, 2);
  const std::string msg = load_error(write_temp(
      "threads_bad.yaml", "%YAML:1.0\npipeline:\n  num_threads: 3\nenhance:\n  num_threads: 0\n"));
  EXPECT_THAT(msg, HasSubstr("pipeline.num_threads = 3: must be 1 or 2"));
  EXPECT_THAT(msg, HasSubstr("num_threads = 0: must be 1 or 2"));
}

// Found by the params fuzzer (tests/fuzz/params_fuzz.cpp): cv::FileNode::keys() asserted on an
// empty document and the cv::Exception escaped as an internal error.
TEST(PipelineParams, AnEmptyFileIsAMalformedYamlError) {
  EXPECT_EQ(load_error(write_temp("empty.yaml", "")),
            (fs::temp_directory_path() / "trav_params_test" / "empty.yaml").string() +
                ": malformed YAML: expected a map of sections (preset, mode, ransac, ...), got an "
                "empty document");
  EXPECT_THAT(load_error(write_temp("comments.yaml", "%YAML:1.0\n# nothing here\n")),
              HasSubstr("got an empty document"));
}

}  // namespace
}  // namespace trav
