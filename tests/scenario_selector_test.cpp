// ScenarioSelector: one test per rule on synthetic frames with a known answer, Table II, the
// hints that win over the data, the hysteresis, and the simulated walk out of a door.
#include "traversable/scenario_selector.hpp"

#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "traversable/errors.hpp"
#include "traversable/scenario_pipeline.hpp"
#include "traversable/simulator.hpp"

namespace trav {
namespace {

constexpr int kW = 640, kH = 480;

// An indoor-looking frame: grey walls above, a grey floor below, sensor depth everywhere, mean luma
// ~110 DN, noise `noise_dn`.
FrameSet room(double noise_dn = 1.0, std::uint64_t seed = 1) {
  FrameSet f;
  f.color.create(kH, kW, CV_8UC3);
  f.color.rowRange(0, kH / 2).setTo(cv::Scalar(120, 120, 125));  // BGR: a warm grey wall
  f.color.rowRange(kH / 2, kH).setTo(cv::Scalar(100, 100, 100));
  cv::Mat n(kH, kW, CV_16SC3);
  cv::RNG rng(seed);
  rng.fill(n, cv::RNG::NORMAL, 0, noise_dn);
  cv::Mat c16;
  f.color.convertTo(c16, CV_16SC3);
  c16 += n;
  c16.convertTo(f.color, CV_8UC3);
  f.depth = cv::Mat(kH, kW, CV_32FC1, cv::Scalar(2.0f));
  return f;
}

void add_stereo(FrameSet& f, double saturated_share) {
  f.ir_left = cv::Mat(kH, kW, CV_8UC1, cv::Scalar(60));
  f.ir_right = f.ir_left.clone();
  const int rows = static_cast<int>(std::lround(saturated_share * kH));
  if (rows > 0) f.ir_left.rowRange(0, rows).setTo(255);
}

ScenarioSelector::Hints stereo_hints() {
  ScenarioSelector::Hints h;
  h.stereo_calibrated = true;
  return h;
}

TEST(ScenarioSelector, ParamsNameEveryViolation) {
  ScenarioSelector::Params p;
  p.enter = 0.3f;
  p.leave = 0.5f;
  p.grid_step = 0;
  p.luma_normal_dn = 10.f;
  try {
    ScenarioSelector s(p);
    FAIL() << "accepted invalid params";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("enter/leave = 0.3/0.5: must be 0 < leave < enter < 1"), std::string::npos)
        << m;
    EXPECT_NE(m.find("grid_step = 0"), std::string::npos) << m;
    EXPECT_NE(m.find("luma_normal_dn = 10"), std::string::npos) << m;
  }
}

// Rule 1, sky: a blue, bright, depthless upper image is outdoors; the same colour with depth on it
// (a painted wall) and a blue-grey carpet-coloured one are not.
TEST(ScenarioSelector, SkyRule) {
  const ScenarioSelector sel;
  FrameSet f = room();
  const int sky_rows = static_cast<int>(0.4 * kH * 0.3);           // 30 % of the sky region
  f.color.rowRange(0, sky_rows).setTo(cv::Scalar(230, 190, 150));  // BGR clear sky
  f.depth.rowRange(0, sky_rows).setTo(0.f);
  ScenarioSelector::Measurements m = sel.measure(f);
  EXPECT_NEAR(m.sky, 0.3125, 0.001);  // 15 of the 48 grid rows
  EXPECT_NEAR(m.outdoor_evidence, 0.8f, 0.01f);
  // Half-way between sky_none and sky_full: half the cue. 5 %, as indoor walls give: none.
  FrameSet half = room();
  half.color.rowRange(0, 34).setTo(cv::Scalar(230, 190, 150));  // 9 grid rows: 0.1875
  half.depth.rowRange(0, 34).setTo(0.f);
  EXPECT_NEAR(sel.measure(half).outdoor_evidence, 0.8f * (0.1875f - 0.1f) / 0.15f, 0.01f);
  FrameSet little = room();
  little.color.rowRange(0, 10).setTo(cv::Scalar(230, 190, 150));
  little.depth.rowRange(0, 10).setTo(0.f);
  EXPECT_EQ(sel.measure(little).outdoor_evidence, 0.f);

  FrameSet wall = f;
  wall.depth = cv::Mat(kH, kW, CV_32FC1, cv::Scalar(2.0f));  // measured: a wall, not the sky
  EXPECT_EQ(sel.measure(wall).sky, 0.f);

  FrameSet carpet = f;
  carpet.color.rowRange(0, sky_rows).setTo(cv::Scalar(150, 135, 130));  // blue-grey, 20 DN excess
  EXPECT_EQ(sel.measure(carpet).sky, 0.f);
  EXPECT_LE(sel.measure(room()).outdoor_evidence, 0.01f);
}

// Rule 2, IR saturation: 10 % of the IR image at 255 is outdoors (sunlight), 1 % is weak evidence.
TEST(ScenarioSelector, IrSaturationRule) {
  const ScenarioSelector sel;
  FrameSet f = room();
  add_stereo(f, 0.10);
  ScenarioSelector::Measurements m = sel.measure(f);
  EXPECT_NEAR(m.ir_saturated, 0.10, 0.01);
  EXPECT_NEAR(m.outdoor_evidence, 0.7f, 0.01f);  // w_ir alone
  add_stereo(f, 0.01);
  m = sel.measure(f);
  EXPECT_NEAR(m.ir_saturated, 0.0167, 0.001);  // rows 0 and 4 of the 4-px grid
  EXPECT_NEAR(m.outdoor_evidence, 0.7f * m.ir_saturated / 0.05f, 0.01f);
  add_stereo(f, 0.0);
  EXPECT_EQ(sel.measure(f).outdoor_evidence, 0.f);
}

// Rule 3, structured-light collapse: 5 % valid depth on the lower half in normal light is outdoors.
TEST(ScenarioSelector, DepthCollapseRule) {
  const ScenarioSelector sel;
  FrameSet f = room();
  f.depth.setTo(0.f);
  f.depth.rowRange(kH / 2, kH / 2 + static_cast<int>(0.05 * kH / 2)).setTo(2.f);
  ScenarioSelector::Measurements m = sel.measure(f);
  EXPECT_NEAR(m.depth_valid, 0.05, 0.01);
  EXPECT_NEAR(m.outdoor_evidence, 0.8f, 0.01f);
  // Half-way between working (0.55) and collapsed (0.15): half the cue.
  f.depth.setTo(0.f);
  f.depth.rowRange(kH / 2, kH / 2 + static_cast<int>(0.35 * kH / 2)).setTo(2.f);
  EXPECT_NEAR(sel.measure(f).outdoor_evidence, 0.4f, 0.03f);
  EXPECT_EQ(sel.measure(room()).depth_valid, 1.f);
}

// Rule 4, exposure: mean luma 20 DN is low light, 110 DN normal, 52 DN half-way.
TEST(ScenarioSelector, LumaRule) {
  const ScenarioSelector sel;
  FrameSet f = room();
  EXPECT_NEAR(sel.measure(f).luma_dn, 110.f, 2.f);
  EXPECT_EQ(sel.measure(f).low_evidence, 0.f);
  f.color = f.color * (20.0 / 110.0);
  EXPECT_NEAR(sel.measure(f).luma_dn, 20.f, 1.f);
  EXPECT_EQ(sel.measure(f).low_evidence, 1.f);
  FrameSet g = room();
  g.color = g.color * (52.5 / 110.0);
  EXPECT_NEAR(sel.measure(g).low_evidence, 0.5f, 0.06f);
}

// Rule 5, noise: Immerkaer's estimate recovers a known Gaussian sigma on a flat image, and a
// camera at high gain (sigma 6 DN) at a normal luma is low light.
TEST(ScenarioSelector, NoiseRule) {
  const ScenarioSelector sel;
  for (double sigma : {1.0, 3.0, 6.0}) {
    const ScenarioSelector::Measurements m = sel.measure(room(sigma, 7));
    EXPECT_NEAR(m.noise_dn, sigma, 0.12 * sigma + 0.15)
        << sigma;  // 8-bit rounding adds ~0.3 DN rms
  }
  EXPECT_EQ(sel.measure(room(1.0)).low_evidence, 0.f);
  EXPECT_EQ(sel.measure(room(6.0)).low_evidence, 1.f);
}

TEST(ScenarioSelector, TableII) {
  using K = StereoCalibration::Kind;
  const auto in = SceneEnv::Indoor, out = SceneEnv::Outdoor;
  const auto nor = SceneLight::Normal, low = SceneLight::Low;
  struct Row {
    SceneEnv env;
    SceneLight light;
    bool depth, stereo;
    K kind;
    const char* mode;
    bool passive;
  };
  const Row rows[] = {
      {in, nor, true, true, K::Unknown, "dual", false},  // both work
      {in, nor, true, false, K::Unknown, "structure", false},
      {in, nor, false, true, K::Unknown, "stereo", false},
      {in, nor, true, true, K::Passive, "dual", true},        // a passive pair: passive preset
      {in, low, true, true, K::Active, "dual", false},        // the projector is its own light
      {in, low, true, true, K::Passive, "structure", false},  // a passive pair needs light
      {out, nor, true, true, K::Unknown, "stereo", true},  // sunlight: no structured light, no dots
      {out, nor, true, true, K::Active, "stereo", true},
      {out, nor, true, false, K::Unknown, "structure", false},  // nothing better to run
      {out, low, true, true, K::Passive, "structure", false},   // night: the sensor works again
      {out, low, false, true, K::Passive, "stereo", true},  // only the pair (why says unreliable)
  };
  for (const Row& r : rows) {
    const Scenario s = ScenarioSelector::table_ii(r.env, r.light, r.depth, r.stereo, r.kind);
    EXPECT_EQ(s.mode, r.mode) << to_string(r.env) << " " << to_string(r.light) << " depth "
                              << r.depth << " stereo " << r.stereo;
    EXPECT_EQ(s.passive_stereo, r.passive) << to_string(r.env) << " " << to_string(r.light);
  }
}

// Explicit choices win: rig.environment over a sky, --mode over the table, stereo.kind picks the
// preset.
TEST(ScenarioSelector, HintsWinOverTheData) {
  const ScenarioSelector sel;
  FrameSet f = room();
  f.color.rowRange(0, 100).setTo(cv::Scalar(230, 190, 150));
  f.depth.rowRange(0, 100).setTo(0.f);
  add_stereo(f, 0.0);
  ScenarioSelector::State st;
  ScenarioSelector::Result r;
  sel(f, stereo_hints(), st, r);
  EXPECT_EQ(r.scenario.env, SceneEnv::Outdoor);
  EXPECT_EQ(r.scenario.mode, "stereo");
  EXPECT_NE(r.why.find("outdoor: evidence"), std::string::npos) << r.why;

  Calibration c = calibration_preset("sim");
  c.environment = RigEnvironment::Indoor;
  c.stereo.kind = StereoCalibration::Kind::Passive;
  ScenarioSelector::Hints h = ScenarioSelector::Hints::from_calibration(c);
  st.reset();
  sel(f, h, st, r);
  EXPECT_EQ(r.scenario.env, SceneEnv::Indoor);
  EXPECT_EQ(r.scenario.mode, "dual");
  EXPECT_TRUE(r.scenario.passive_stereo);
  EXPECT_NE(r.why.find("indoor: rig.environment"), std::string::npos) << r.why;

  h.mode = "structure";
  st.reset();
  sel(f, h, st, r);
  EXPECT_EQ(r.scenario.mode, "structure");
  EXPECT_FALSE(r.scenario.passive_stereo);
  EXPECT_NE(r.why.find("structure: --mode"), std::string::npos) << r.why;
  EXPECT_EQ(to_json(r.scenario, "a \"b\"")
                .find("{\"env\": \"indoor\", \"light\": \"normal\", \"mode\": \"structure\""),
            0u);
  EXPECT_NE(to_json(r.scenario, "a \"b\"").find("\"why\": \"a \\\"b\\\"\"}"), std::string::npos);
}

// Hysteresis: a lone outdoor-looking frame changes nothing; a sustained change switches once it
// has been seen for a while; flickering evidence switches at most once per min_switch_interval_s.
TEST(ScenarioSelector, Hysteresis) {
  const ScenarioSelector sel;
  FrameSet indoor = room();
  FrameSet outdoor = room();
  outdoor.depth.setTo(0.f);  // collapsed structured light: evidence 0.8
  ScenarioSelector::State st;
  ScenarioSelector::Result r;
  auto at = [](FrameSet& f, int k) {
    f.index = static_cast<std::size_t>(k);
    f.stamp = kNanosPerSecond + k * kNanosPerSecond / 30;
  };
  int k = 0;
  for (; k < 120; ++k) {  // 4 s indoors with one outdoor-looking frame at 2 s
    FrameSet& f = k == 60 ? outdoor : indoor;
    at(f, k);
    sel(f, ScenarioSelector::Hints{}, st, r);
    EXPECT_EQ(r.scenario.env, SceneEnv::Indoor) << k;
  }
  int switched_at = -1;
  for (; k < 240; ++k) {  // then outdoors for good
    at(outdoor, k);
    sel(outdoor, ScenarioSelector::Hints{}, st, r);
    if (r.switched) switched_at = k;
  }
  EXPECT_EQ(st.switches, 1);
  // The smoothed evidence (tau 0.5 s) passes enter = 0.65 from 0 towards 0.8 after
  // -0.5 ln(1 - 0.65 / 0.8) = 0.84 s: frame 120 + 25.
  EXPECT_NEAR(switched_at, 145, 2);

  // Flicker every 1.5 s for 12 s (each half long enough to cross a threshold): at most one
  // switch per 3 s, and some.
  st.reset();
  int last = -1000, switches = 0;
  for (int j = 0; j < 360; ++j) {
    FrameSet& f = (j / 45) % 2 == 0 ? indoor : outdoor;
    at(f, j);
    sel(f, ScenarioSelector::Hints{}, st, r);
    if (r.switched) {
      EXPECT_GE(j - last, 90) << j;
      last = j;
      ++switches;
    }
  }
  EXPECT_GE(switches, 2);
  EXPECT_LE(switches, 4);
}

// Walking out of a door: office, then a sunlit street (the sensor's pattern drowned by the sun),
// with the stereo pair. One switch, indoor -> outdoor, dual -> passive stereo, within 1 s of the
// door.
TEST(ScenarioSelector, WalkingOutOfADoorSwitchesOnce) {
  SimOptions o;
  // 2.5 s per part at 15 fps (the selector smooths and holds in seconds, not frames; half the
  // frames of 30 fps keep this test at ~2 min under ASan instead of ~4).
  o.fps = 15.0;
  o.frames = 38;
  o.render_stereo = true;
  o.sun_washout = 1.0;
  o.ground_truth_scan = false;
  SimSequenceSource src({"office", "school_road"}, o);
  ASSERT_EQ(src.size().value(), 76u);
  const ScenarioSelector sel;
  ScenarioSelector::State st;
  ScenarioSelector::Result r;
  ScenarioSelector::Hints h = ScenarioSelector::Hints::from_calibration(src.calibration());
  FrameSet f;
  int switched_at = -1;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    sel(f, h, st, r);
    const bool truth_outdoor = src.part_of(f.index).outdoor();
    if (r.switched) switched_at = static_cast<int>(f.index);
    if (f.index < 38) {
      EXPECT_FALSE(truth_outdoor);
      EXPECT_EQ(r.scenario.env, SceneEnv::Indoor) << f.index << ": " << r.why;
      EXPECT_EQ(r.scenario.mode, "dual") << f.index;
    }
    if (f.index == 3 || f.index == 40 || f.index == 70)
      std::printf("frame %zu: %s\n", f.index, r.why.c_str());
  }
  EXPECT_EQ(st.switches, 1);
  EXPECT_GE(switched_at, 38);
  EXPECT_LE(switched_at, 38 + 15);  // 0.84 s of smoothing lag for a step to 0.8 evidence
  std::printf("door at frame 38, switch at frame %d\n", switched_at);
  EXPECT_EQ(r.scenario.env, SceneEnv::Outdoor) << r.why;
  EXPECT_EQ(r.scenario.mode, "stereo");
  EXPECT_TRUE(r.scenario.passive_stereo);
}

// The same walk through the ScenarioPipeline: each part processed with its own pipeline, the
// ground found in both.
TEST(ScenarioPipeline, RunsThePipelineOfTheDecision) {
  SimOptions o;
  o.frames = 20;
  o.render_stereo = true;
  o.sun_washout = 1.0;
  o.ground_truth_scan = false;
  ScenarioSelector::Params sp;
  sp.min_switch_interval_s = 0.3;
  sp.smoothing_s = 0.05;
  SimSequenceSource src({"office", "school_road"}, o);
  ScenarioPipeline::Params p;
  p.selector = sp;
  ScenarioPipeline pipe(src.calibration(), p,
                        ScenarioSelector::Hints::from_calibration(src.calibration()));
  FrameSet f;
  int ok_in = 0, ok_out = 0;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const Pipeline::FrameResult& r = pipe.process(f);
    const bool outdoor_part = f.index >= 20;
    if (f.index == 10) {
      EXPECT_EQ(pipe.scenario().scenario.mode, "dual");
      EXPECT_TRUE(pipe.pipeline_params().use_enhancer);
    }
    if (f.index == 39) {
      EXPECT_EQ(pipe.scenario().scenario.mode, "stereo");
      EXPECT_EQ(pipe.pipeline_params().stereo.preset, trav::ElasPreset::Passive);
    }
    if (r.status == Status::Ok) (outdoor_part ? ok_out : ok_in)++;
  }
  EXPECT_GE(ok_in, 15);
  EXPECT_GE(ok_out, 10);
}

// Every field of ScenarioPipeline::Params is checked, each problem names its field, and all of
// them come together in one ConfigError from the constructor (no selector error first).
TEST(ScenarioPipeline, ValidateListsEveryProblemByField) {
  EXPECT_TRUE(ScenarioPipeline::Params{}.validate().empty());
  ScenarioPipeline::Params p;
  p.matcher = "bm";
  p.selector.grid_step = 0;
  p.base.ransac.iterations = 0;
  p.base.min_valid_depth_fraction = 2.f;
  const std::vector<std::string> pr = p.validate();
  ASSERT_EQ(pr.size(), 4u);
  EXPECT_EQ(pr[0], "ScenarioPipeline::Params::matcher = \"bm\": must be elas or sgbm");
  EXPECT_EQ(pr[1], "ScenarioPipeline::Params::selector.grid_step = 0: must be in [1, 32]");
  EXPECT_EQ(pr[2], "ScenarioPipeline::Params::base.ransac.iterations = 0: must be in [1, 10000]");
  EXPECT_EQ(pr[3],
            "ScenarioPipeline::Params::base.pipeline.min_valid_depth_fraction = 2: must be in "
            "[0, 1]");
  for (const char* m : {"", "elas", "sgbm"}) {
    ScenarioPipeline::Params q;
    q.matcher = m;
    EXPECT_TRUE(q.validate().empty()) << m;
  }
  const Calibration calib = calibration_preset("sim");
  try {
    ScenarioPipeline pipe(calib, p, ScenarioSelector::Hints::from_calibration(calib));
    FAIL() << "invalid Params accepted";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    for (const std::string& problem : pr) EXPECT_NE(what.find(problem), std::string::npos) << what;
  }
}

// Real frames the thresholds were not tuned on: indoor RGB-D (TUM, NYU, SUN RGB-D; Kinect-class
// sensors) read as indoors in normal light, a KITTI road image (colour, no depth) as outdoors.
TEST(ScenarioSelector, RealFrames) {
  const std::string data = TRAV_DATA_DIR;
  struct Case {
    const char* color;
    const char* depth;
    bool outdoor;
  };
  const Case cases[] = {
      {"rgbd_slambook_tum_desk/1.png", "rgbd_slambook_tum_desk/1_depth.png", false},
      {"rgbd_slambook_tum_desk/2.png", "rgbd_slambook_tum_desk/2_depth.png", false},
      {"rgbd_open3d_samples/tum/TUM_color.png", "rgbd_open3d_samples/tum/TUM_depth.png", false},
      {"rgbd_open3d_samples/nyu/NYU_color.ppm", "rgbd_open3d_samples/nyu/NYU_depth.pgm", false},
      {"rgbd_open3d_samples/sun/SUN_color.jpg", "rgbd_open3d_samples/sun/SUN_depth.png", false},
      {"rgbd_slambook_nyu_home/color/1.png", "rgbd_slambook_nyu_home/depth/1.pgm", false},
      {"rgbd_slambook_nyu_home/color/3.png", "rgbd_slambook_nyu_home/depth/3.pgm", false},
      {"road_kitti_lane_gt/training/image_2/um_000000.png", nullptr, true},
  };
  const ScenarioSelector sel;
  for (const Case& c : cases) {
    FrameSet f;
    f.color = cv::imread(data + "/" + c.color, cv::IMREAD_COLOR);
    ASSERT_FALSE(f.color.empty()) << c.color;
    if (c.depth != nullptr) {
      const cv::Mat raw = cv::imread(data + "/" + c.depth, cv::IMREAD_ANYDEPTH);
      ASSERT_FALSE(raw.empty()) << c.depth;
      raw.convertTo(f.depth, CV_32FC1, 1e-3);  // validity is what counts here, not the scale
    }
    const ScenarioSelector::Measurements m = sel.measure(f);
    std::printf("%-52s sky %.3f depth %.3f luma %.0f noise %.2f -> outdoor %.2f low %.2f\n",
                c.color, m.sky, m.depth_valid, m.luma_dn, m.noise_dn, m.outdoor_evidence,
                m.low_evidence);
    if (c.outdoor) {
      EXPECT_GE(m.outdoor_evidence, 0.5f) << c.color;
    } else {
      EXPECT_LT(m.outdoor_evidence, 0.35f) << c.color;
    }
  }
}

// calib.yaml: rig.environment and stereo.kind round-trip, and a wrong word is named.
TEST(ScenarioCalibration, KeysRoundTripAndBadValuesAreNamed) {
  Calibration c = calibration_preset("sim");
  c.environment = RigEnvironment::Outdoor;
  c.stereo.kind = StereoCalibration::Kind::Passive;
  const std::string path = std::string(TRAV_BINARY_DIR) + "/scenario_calib.yaml";
  save_calibration(c, path);
  const Calibration back = load_calibration(path);
  EXPECT_TRUE(back == c);
  EXPECT_EQ(back.environment, RigEnvironment::Outdoor);
  EXPECT_EQ(back.stereo.kind, StereoCalibration::Kind::Passive);
  Calibration d = c;
  d.environment = RigEnvironment::Indoor;
  EXPECT_FALSE(d == c);

  const std::string base =
      "%YAML:1.0\ncolor: { width: 640, height: 480, fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5 }\n"
      "depth: { scale: 0.001, registered_to_color: 1 }\n";
  try {
    parse_calibration(base + "rig: { camera_height: 1.5, environment: beach }\n", "t.yaml");
    FAIL() << "accepted environment: beach";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("rig.environment"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("indoor|outdoor"), std::string::npos) << e.what();
  }
  try {
    parse_calibration(
        base +
            "stereo: { baseline: 0.07, width: 640, height: 480, fx: 525.0, fy: 525.0, "
            "cx: 319.5, cy: 239.5, kind: 3 }\n",
        "t.yaml");
    FAIL() << "accepted kind: 3";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("stereo.kind"), std::string::npos) << e.what();
  }
  const Calibration none = parse_calibration(base, "t.yaml");
  EXPECT_EQ(none.environment, RigEnvironment::Unknown);
}

}  // namespace
}  // namespace trav
