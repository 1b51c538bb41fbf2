// calib.yaml: parsing, every rule of docs/formats.md, exact round trip, presets.

#include "traversable/calibration.hpp"

#include <sys/stat.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "traversable/errors.hpp"

namespace trav {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;
using ::testing::Not;

namespace fs = std::filesystem;

const char* const kMinimal =
    "%YAML:1.0\n"
    "color: { width: 640, height: 480, fx: 525.0, fy: 525.0, cx: 319.5, cy: 239.5 }\n"
    "depth: { scale: 0.0002, registered_to_color: 1 }\n"
    "rig: { camera_height: 1.50 }\n";

// The message of the ConfigError `text` produces (fails the test if it parses).
std::string error_of(const std::string& text, const std::string& context = "calib.yaml") {
  try {
    parse_calibration(text, context);
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "parsed without error:\n" << text;
  return {};
}

fs::path temp_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("trav_calib_test_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

TEST(Calibration, ParsesTheDesignCardExample) {
  const Calibration c = parse_calibration(kMinimal, "calib.yaml");
  EXPECT_EQ(c.color.width, 640);
  EXPECT_EQ(c.color.height, 480);
  EXPECT_DOUBLE_EQ(c.color.fx, 525.0);
  EXPECT_DOUBLE_EQ(c.color.cy, 239.5);
  EXPECT_FALSE(c.color.has_distortion());
  EXPECT_DOUBLE_EQ(c.depth.scale, 0.0002);
  EXPECT_TRUE(c.depth.registered_to_color);
  EXPECT_FALSE(c.stereo.present);
  EXPECT_TRUE(c.R_camera_imu.isIdentity());
  EXPECT_DOUBLE_EQ(c.camera_height, 1.5);
}

TEST(Calibration, ParsesEverySectionInBlockStyle) {
  const std::string text =
      "%YAML:1.0\n"
      "color:\n  width: 640\n  height: 480\n  fx: 517.3\n  fy: 516.5\n  cx: 318.6\n  cy: 255.3\n"
      "  k1: 0.2624\n  k2: -0.9531\n  p1: -0.0054\n  p2: 0.0026\n  k3: 1.1633\n"
      "depth:\n  scale: 0.001\n  registered_to_color: 0\n  width: 320\n  height: 240\n  fx: 290\n  "
      "fy: 291\n"
      "  cx: 160\n  cy: 120\n  T_color_depth: [1,0,0,0.025, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n"
      "stereo:\n  baseline: 0.055\n  width: 640\n  height: 480\n  fx: 400\n  fy: 400\n  cx: 320\n  "
      "cy: 240\n"
      "  T_color_left: [1,0,0,-0.02, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n"
      "  left: { width: 640, height: 480, fx: 401, fy: 402, cx: 321, cy: 241, k1: -0.1 }\n"
      "  right: { width: 640, height: 480, fx: 403, fy: 404, cx: 322, cy: 242 }\n"
      "  R_right_left: [0,-1,0, 1,0,0, 0,0,1]\n"
      "  t_right_left: [-0.055, 0, 0]\n"
      "imu:\n  R_camera_imu: [-1,0,0, 0,-1,0, 0,0,1]\n"
      "rig:\n  camera_height: 1.2\n";
  const Calibration c = parse_calibration(text, "block.yaml");
  EXPECT_DOUBLE_EQ(c.color.dist[4], 1.1633);
  EXPECT_DOUBLE_EQ(c.color.dist[2], -0.0054);
  EXPECT_FALSE(c.depth.registered_to_color);
  EXPECT_EQ(c.depth.intrinsics.width, 320);
  EXPECT_DOUBLE_EQ(c.depth.T_color_depth(0, 3), 0.025);
  ASSERT_TRUE(c.stereo.present);
  EXPECT_DOUBLE_EQ(c.stereo.baseline, 0.055);
  EXPECT_DOUBLE_EQ(c.stereo.T_color_left(0, 3), -0.02);
  ASSERT_TRUE(c.stereo.has_raw);
  EXPECT_DOUBLE_EQ(c.stereo.left_raw.fy, 402);
  EXPECT_DOUBLE_EQ(c.stereo.left_raw.dist[0], -0.1);
  EXPECT_DOUBLE_EQ(c.stereo.right_raw.cy, 242);
  // Row-major: second row of R_right_left is [1 0 0].
  EXPECT_DOUBLE_EQ(c.stereo.R_right_left(1, 0), 1.0);
  EXPECT_DOUBLE_EQ(c.stereo.R_right_left(0, 1), -1.0);
  EXPECT_DOUBLE_EQ(c.stereo.t_right_left.x(), -0.055);
  EXPECT_DOUBLE_EQ(c.R_camera_imu(0, 0), -1.0);
  EXPECT_DOUBLE_EQ(c.camera_height, 1.2);
}

TEST(Calibration, AcceptsTextWithoutDirectiveAndBooleanWords) {
  const Calibration c = parse_calibration(
      "color: { width: 320, height: 240, fx: 300, fy: 300, cx: 160, cy: 120 }\n"
      "depth: { scale: 0.001, registered_to_color: true }\n",
      "nodirective.yaml");
  EXPECT_EQ(c.color.width, 320);
  EXPECT_TRUE(c.depth.registered_to_color);
}

TEST(Calibration, StringWhereANumberBelongsIsNamedWithItsKey) {
  const std::string msg = error_of(
      "%YAML:1.0\n"
      "color: { width: 640, height: 480, fx: abc, fy: 525.0, cx: 319.5, cy: 239.5 }\n"
      "depth: { scale: 0.0002, registered_to_color: 1 }\n",
      "/data/seq/calib.yaml");
  EXPECT_THAT(msg, HasSubstr("/data/seq/calib.yaml: "));
  EXPECT_THAT(msg, HasSubstr("color.fx: expected a number, got a string (\"abc\")"));
  // Reported once, as a type error, not again as "fx = 0: must be > 0".
  EXPECT_THAT(msg, Not(HasSubstr("color.fx = ")));
}

TEST(Calibration, NonIntegerWidthIsATypeError) {
  const std::string msg = error_of(
      "color: { width: 640.5, height: 480, fx: 525, fy: 525, cx: 319.5, cy: 239.5 }\n"
      "depth: { scale: 0.0002, registered_to_color: 1 }\n");
  EXPECT_THAT(msg, HasSubstr("color.width: expected an integer, got the real number 640.5"));
}

// Regression (fuzzing, calibration_fuzz in CI): a registered depth camera's own intrinsics are kept
// for the record and not validated, so "fx: 1e400" (inf) was accepted; saving that calibration
// wrote "inf", which does not read back. Every number must be finite wherever it stands.
TEST(Calibration, NonFiniteNumbersAreRefusedEvenWhereNotValidated) {
  const std::string msg = error_of(
      "color: { width: 640, height: 480, fx: 525, fy: 525, cx: 319.5, cy: 239.5 }\n"
      "depth: { scale: 0.0002, registered_to_color: 1, fx: 1e400,\n"
      "         T_color_depth: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -1e999, 0, 0, 0, 1] }\n");
  EXPECT_THAT(msg, HasSubstr("depth.fx: must be a finite number (read as inf or nan)"));
  EXPECT_THAT(msg, HasSubstr("depth.T_color_depth[11]: must be a finite number"));
}

TEST(Calibration, NegativeCameraHeight) {
  const std::string msg =
      error_of(std::string(kMinimal).replace(std::string(kMinimal).find("1.50"), 4, "-1.5"));
  EXPECT_THAT(msg, HasSubstr("rig.camera_height = -1.5: must be in (0, 3] m"));
}

TEST(Calibration, UnknownKeysAtAnyLevel) {
  std::string msg = error_of(std::string(kMinimal) + "lens: { f: 3 }\n");
  EXPECT_THAT(msg, HasSubstr("lens: unknown key (allowed here: color, depth, stereo, imu, rig)"));
  msg = error_of(
      "color: { width: 640, height: 480, fx: 525, fy: 525, cx: 319.5, cy: 239.5, fov: 60 }\n"
      "depth: { scale: 0.0002, registered_to_color: 1 }\n");
  EXPECT_THAT(msg, HasSubstr("color.fov: unknown key"));
  msg = error_of(
      std::string(kMinimal) +
      "stereo: { baseline: 0.07, width: 640, height: 480, fx: 500, fy: 500, cx: 320, cy: 240,\n"
      "          left: { width: 640, height: 480, fx: 500, fy: 500, cx: 320, cy: 240, gain: 2 },\n"
      "          right: { width: 640, height: 480, fx: 500, fy: 500, cx: 320, cy: 240 },\n"
      "          R_right_left: [1,0,0, 0,1,0, 0,0,1], t_right_left: [-0.07, 0, 0] }\n");
  EXPECT_THAT(msg, HasSubstr("stereo.left.gain: unknown key"));
}

TEST(Calibration, SeveralProblemsAreListedAtOnce) {
  const std::string msg = error_of(
      "%YAML:1.0\n"
      "color: { width: 640, fx: -525.0, fy: 525.0, cx: 900, cy: 239.5 }\n"
      "depth: { registered_to_color: 1, colour: 2 }\n"
      "imu: { R_camera_imu: [1,0,0, 0,1,0, 0,0,2] }\n"
      "rig: { camera_height: -1 }\n",
      "multi.yaml");
  EXPECT_THAT(msg, AllOf(HasSubstr("multi.yaml: "), HasSubstr("color.height: missing (required)"),
                         HasSubstr("color.fx = -525: must be > 0 px"),
                         HasSubstr("color.cx = 900: must be inside the image [0, 640] px"),
                         HasSubstr("depth.scale: missing (required)"),
                         HasSubstr("depth.colour: unknown key"),
                         HasSubstr("imu.R_camera_imu: must be a rotation matrix"),
                         HasSubstr("rig.camera_height = -1: must be in (0, 3] m")));
  // One message, problems separated by "; ".
  EXPECT_GE(std::count(msg.begin(), msg.end(), ';'), 6);
}

TEST(Calibration, MissingSectionsAreAllListed) {
  const std::string msg = error_of("rig: { camera_height: 1.5 }\n", "empty.yaml");
  EXPECT_THAT(
      msg, AllOf(HasSubstr("color: missing (required)"), HasSubstr("depth: missing (required)")));
}

TEST(Calibration, UnregisteredDepthNeedsItsOwnCamera) {
  const std::string msg = error_of(
      "color: { width: 640, height: 480, fx: 525, fy: 525, cx: 319.5, cy: 239.5 }\n"
      "depth: { scale: 0.001, registered_to_color: 0, width: 640 }\n");
  EXPECT_THAT(msg, AllOf(HasSubstr("depth.height: missing (required)"),
                         HasSubstr("depth.fx: missing (required)"),
                         HasSubstr("depth.T_color_depth: missing (required)")));
  EXPECT_THAT(msg, Not(HasSubstr("depth.width")));
}

TEST(Calibration, OutOfRangeValues) {
  const std::string msg = error_of(
      "color: { width: 640, height: 480, fx: 0, fy: 525, cx: 319.5, cy: -3 }\n"
      "depth: { scale: 0, registered_to_color: 1 }\n"
      "stereo: { baseline: -0.07, width: 640, height: 480, fx: 500, fy: 500, cx: 320, cy: 240,\n"
      "          T_color_left: [1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,1,1] }\n");
  EXPECT_THAT(msg, AllOf(HasSubstr("color.fx = 0: must be > 0 px"),
                         HasSubstr("color.cy = -3: must be inside the image [0, 480] px"),
                         HasSubstr("depth.scale = 0: must be in (0, 1] m per unit"),
                         HasSubstr("stereo.baseline = -0.07: must be in (0, 2] m"),
                         HasSubstr("stereo.T_color_left: last row must be 0 0 0 1")));
}

TEST(Calibration, WrongShapesAndTypes) {
  const std::string msg = error_of(std::string(kMinimal) + "imu: { R_camera_imu: [1, 0, 0] }\n");
  EXPECT_THAT(msg,
              HasSubstr("imu.R_camera_imu: expected a list of 9 numbers, got a list of 3 items"));
  const std::string msg2 =
      error_of(std::string(kMinimal) + "imu: { R_camera_imu: [1,0,0, 0,one,0, 0,0,1] }\n");
  EXPECT_THAT(msg2, HasSubstr("imu.R_camera_imu[4]: expected a number, got a string (\"one\")"));
  const std::string msg3 = error_of(
      "color: 5\n"
      "depth: { scale: 0.001, registered_to_color: 2 }\n");
  EXPECT_THAT(msg3,
              AllOf(HasSubstr("color: expected a map of keys ({ ... }), got the integer 5"),
                    HasSubstr("depth.registered_to_color: expected 0 or 1, got the integer 2")));
}

TEST(Calibration, IncompleteRawStereoListsWhatIsMissing) {
  const std::string msg =
      error_of(std::string(kMinimal) +
               "stereo: { baseline: 0.07, width: 640, height: 480, fx: 500, fy: 500, cx: 320,"
               " cy: 240, R_right_left: [1,0,0, 0,1,0, 0,0,1] }\n");
  EXPECT_THAT(msg, AllOf(HasSubstr("stereo.left: missing (required)"),
                         HasSubstr("stereo.right: missing (required)"),
                         HasSubstr("stereo.t_right_left: missing (required)")));
}

TEST(Calibration, MalformedYamlNamesFileAndLine) {
  const std::string msg = error_of(
      "%YAML:1.0\n"
      "color: { width: 640, height: 480\n"
      "  fx: [1,\n",
      "broken.yaml");
  EXPECT_THAT(msg, HasSubstr("broken.yaml: malformed YAML: line 3: "));
  const std::string msg2 = error_of("%YAML:1.0\n", "empty.yaml");
  EXPECT_THAT(msg2, HasSubstr("empty.yaml: malformed YAML"));
}

TEST(Calibration, DuplicateKeyIsAnError) {
  const std::string msg = error_of(std::string(kMinimal) + "rig: { camera_height: 1.2 }\n");
  EXPECT_THAT(msg, HasSubstr("rig: duplicate key"));
}

TEST(Calibration, MissingFileNamesFileAndReason) {
  try {
    load_calibration("/nonexistent/dir/calib.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/dir/calib.yaml: cannot open calibration file (No "
                                    "such file or directory)"));
  }
}

TEST(Calibration, SaveLoadRoundTripsExactly) {
  const fs::path dir = temp_dir("roundtrip");
  // Values with no short decimal form, every optional section.
  Calibration c = calibration_preset("tum-fr1");
  c.color.fx = 517.306408 + 1.0 / 3.0;
  c.depth.scale = 1.0 / 5000.0;
  c.depth.registered_to_color = false;
  c.depth.intrinsics = c.color;
  c.depth.intrinsics.cx = 100.0 / 7.0;
  c.depth.T_color_depth(0, 3) = 0.0251;
  c.stereo = calibration_preset("sim").stereo;
  c.stereo.has_raw = true;
  c.stereo.left_raw = c.color;
  c.stereo.right_raw = c.color;
  c.stereo.right_raw.dist[3] = 1e-7;
  const double a = 0.1;
  c.stereo.R_right_left << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  c.stereo.t_right_left = Eigen::Vector3d(-0.07, 1e-4, 2e-5);
  c.camera_height = 1.4321;
  ASSERT_TRUE(validate(c).empty());

  const std::string path = (dir / "calib.yaml").string();
  save_calibration(c, path);
  const Calibration back = load_calibration(path);
  EXPECT_TRUE(back == c);
  EXPECT_EQ(back.color.fx, c.color.fx);
  EXPECT_EQ(back.stereo.R_right_left, c.stereo.R_right_left);

  for (const std::string& name : calibration_preset_names()) {
    const Calibration p = calibration_preset(name);
    save_calibration(p, path);
    EXPECT_TRUE(load_calibration(path) == p) << name;
  }
  fs::remove_all(dir);
}

TEST(Calibration, SaveLoadRoundTripsHugeIntegralValues) {
  // Regression (calibration_fuzz): a focal length of 8.128e18 px was written as the bare digits
  // "8128496927445148672", which the reader took for an out-of-range int and refused.
  const fs::path dir = temp_dir("roundtrip_huge");
  Calibration c = calibration_preset("sim");
  c.color.fx = 8128496927445148672.0;
  c.color.fy = 2147483648.0;  // the first integral value beyond int32
  ASSERT_TRUE(validate(c).empty());
  const std::string path = (dir / "calib.yaml").string();
  save_calibration(c, path);
  std::ifstream in(path);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_THAT(text, HasSubstr("fx: 8.128496927445149e+18"));
  EXPECT_THAT(text, HasSubstr("fy: 2.147483648e+09"));
  const Calibration back = parse_calibration(text, "calib.yaml");
  EXPECT_EQ(back.color.fx, c.color.fx);
  EXPECT_EQ(back.color.fy, c.color.fy);
  EXPECT_TRUE(back == c);
  fs::remove_all(dir);
}

TEST(Calibration, SaveToUnwritablePathThrowsInputError) {
  EXPECT_THROW(save_calibration(calibration_preset("sim"), "/nonexistent/dir/calib.yaml"),
               InputError);
}

TEST(Calibration, TumPresetsHaveThePublishedValues) {
  // vision.in.tum.de, RGB-D dataset "file formats": fr1 517.3 516.5 318.6 255.3 (d 0.2624 -0.9531
  // -0.0054 0.0026 1.1633), fr2 520.9 521.0 325.1 249.7 (d 0.2312 -0.7849 -0.0033 -0.0001 0.9172),
  // fr3 535.4 539.2 320.1 247.6 without distortion; depth 5000 units per metre.
  struct Expected {
    const char* name;
    double fx, fy, cx, cy;
    std::array<double, 5> d;
  };
  const Expected table[] = {
      {"tum-fr1", 517.3, 516.5, 318.6, 255.3, {0.2624, -0.9531, -0.0054, 0.0026, 1.1633}},
      {"tum-fr2", 520.9, 521.0, 325.1, 249.7, {0.2312, -0.7849, -0.0033, -0.0001, 0.9172}},
      {"tum-fr3", 535.4, 539.2, 320.1, 247.6, {0, 0, 0, 0, 0}},
  };
  for (const Expected& e : table) {
    const Calibration c = calibration_preset(e.name);
    EXPECT_TRUE(validate(c).empty()) << e.name;
    EXPECT_EQ(c.color.width, 640);
    EXPECT_EQ(c.color.height, 480);
    // The table rounds to 0.1 px and 1e-4; the presets keep the full published precision.
    EXPECT_NEAR(c.color.fx, e.fx, 0.05) << e.name;
    EXPECT_NEAR(c.color.fy, e.fy, 0.05) << e.name;
    EXPECT_NEAR(c.color.cx, e.cx, 0.05) << e.name;
    EXPECT_NEAR(c.color.cy, e.cy, 0.05) << e.name;
    for (std::size_t i = 0; i < 5; ++i)
      EXPECT_NEAR(c.color.dist[i], e.d[i], 5e-5) << e.name << " d" << i;
    EXPECT_DOUBLE_EQ(c.depth.scale, 1.0 / 5000.0);
    EXPECT_TRUE(c.depth.registered_to_color);
    EXPECT_FALSE(c.stereo.present);
    // Kinect accelerometer axes: x left, y up, z forward.
    EXPECT_EQ(c.R_camera_imu, Eigen::Matrix3d(Eigen::Vector3d(-1, -1, 1).asDiagonal()));
  }
}

TEST(Calibration, SimPreset) {
  const Calibration c = calibration_preset("sim");
  EXPECT_TRUE(validate(c).empty());
  EXPECT_EQ(c.color.width, 640);
  EXPECT_DOUBLE_EQ(c.color.fx, 575.0);
  EXPECT_DOUBLE_EQ(c.color.fy, 575.0);
  EXPECT_DOUBLE_EQ(c.color.cx, 319.5);
  EXPECT_DOUBLE_EQ(c.color.cy, 239.5);
  EXPECT_DOUBLE_EQ(c.depth.scale, 0.001);
  EXPECT_TRUE(c.depth.registered_to_color);
  ASSERT_TRUE(c.stereo.present);
  EXPECT_FALSE(c.stereo.has_raw);
  EXPECT_DOUBLE_EQ(c.stereo.baseline, 0.07);
  EXPECT_TRUE(c.stereo.rectified == c.color);
  EXPECT_DOUBLE_EQ(c.stereo.T_color_left(0, 3), -0.025);
  EXPECT_TRUE((c.stereo.T_color_left.topLeftCorner<3, 3>().isIdentity()));
  EXPECT_TRUE(c.R_camera_imu.isIdentity());
  EXPECT_DOUBLE_EQ(c.camera_height, 1.5);
  // 575 px over 640 px: 2 atan(320 / 575) = 58.2 degrees.
  EXPECT_NEAR(c.color.hfov_deg(), 58.2, 0.1);
}

TEST(Calibration, UnknownPresetListsTheNames) {
  try {
    calibration_preset("kinect2");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(),
                AllOf(HasSubstr("\"kinect2\""), HasSubstr("tum-fr1, tum-fr2, tum-fr3, sim")));
  }
}

TEST(Calibration, ValidateAcceptsHandTypedRotations) {
  Calibration c = calibration_preset("sim");
  // 45 degrees about x with 4 significant digits: |R^T R - I| ~ 1e-5.
  c.R_camera_imu << 1, 0, 0, 0, 0.7071, -0.7071, 0, 0.7071, 0.7071;
  EXPECT_TRUE(validate(c).empty());
  // A reflection is not a rotation.
  c.R_camera_imu = Eigen::Vector3d(1, 1, -1).asDiagonal();
  ASSERT_EQ(validate(c).size(), 1u);
  EXPECT_THAT(validate(c)[0], HasSubstr("det = -1"));
}

// --- Hostile input (issue 14): each of these crashed, hung, wrapped or exhausted memory before the
// guard in front of cv::FileStorage (libtraversable/core/io/yaml_guard.hpp).

TEST(CalibrationHostile, DeepFlowNestingIsRefusedNotAStackOverflow) {
  const std::string text = "%YAML:1.0\na: " + std::string(80000, '[') + "\n";
  EXPECT_THAT(error_of(text), AllOf(HasSubstr("calib.yaml: malformed YAML: line 2"),
                                    HasSubstr("nested more than 8")));
  // Eight levels are still read (and then judged by the calibration rules).
  EXPECT_THAT(error_of("%YAML:1.0\ncolor: [[[[[[[[1]]]]]]]]\n"), Not(HasSubstr("nested")));
}

TEST(CalibrationHostile, ParserExceptionsBecomeAMalformedYamlError) {
  for (const char* text :
       {"%YAML:1.0\ncolor: { : 1 }\n", "color: { : 1 }\n", "%YAML:1.0\ncolor: {:}\n"}) {
    EXPECT_THAT(error_of(text), HasSubstr("calib.yaml: malformed YAML")) << text;
  }
}

TEST(CalibrationHostile, TheNineByteHangIsRefused) {
  for (const char* text : {"   -h\n0\n\n", "%YAML:1.0\n   -h\n0\n\n", "    - h\nb\n\n", "- 1\n"}) {
    EXPECT_THAT(error_of(text), HasSubstr("must be a map of sections")) << text;
  }
}

// Regression (fuzzing, calibration_fuzz with another seed): OpenCV 4.6 loops forever on
// "a: 1\n...-\nb: 1". The guard now lets through only the line forms our files use.
TEST(CalibrationHostile, OnlyTheLineFormsOurFilesUseReachTheParser) {
  const std::string head = "color: { width: 640, height: 480, fx: 5, fy: 5, cx: 3, cy: 2 }\n";
  EXPECT_THAT(error_of(head + "...-\ndepth: 1\n"),
              HasSubstr("line 2: document markers ('...') are not allowed"));
  EXPECT_THAT(error_of("color:\n  wi: 1\n...-\n: 0.2624\n  "),
              HasSubstr("line 3: document markers"));
  EXPECT_THAT(error_of(head + ": 0.2\n"), HasSubstr("line 2: expected 'name: value' or '- item'"));
  EXPECT_THAT(error_of(head + "---\ndepth: 1\n"),
              HasSubstr("line 2: '---' is allowed only before the first section"));
  EXPECT_THAT(error_of(head + "depth: [1,\n...\n]\n"),
              HasSubstr("line 3: document markers ('---', '...') inside"));
  EXPECT_THAT(error_of(head + "%TAG ! x\n"), HasSubstr("line 2: only a '%YAML' directive"));
  for (const char* v : {"&a 1", "*a", "!!opencv-matrix", "|", ">", "? x"}) {
    EXPECT_THAT(error_of(head + "depth: { scale: " + v + " }\n"),
                HasSubstr("starts a YAML feature these files do not use"))
        << v;
  }
  // What save_calibration writes and hand-written block lists are still read.
  const Calibration c =
      parse_calibration("%YAML:1.0\n---\n# comment\n" + head +
                            "depth:\n  scale: 0.001\n  registered_to_color: 1\n  range_m:\n    - "
                            "0.5\n    - 4.0\nrig: { camera_height: 1.5 }\n",
                        "calib.yaml");
  EXPECT_DOUBLE_EQ(c.depth.range_m[1], 4.0);
}

TEST(CalibrationHostile, IntegersDoNotWrap) {
  const std::string base = "depth: { scale: 0.0002, registered_to_color: 1 }\n";
  EXPECT_THAT(
      error_of("color: { width: 4294967936, height: 480, fx: 5, fy: 5, cx: 3, cy: 2 }\n" + base),
      AllOf(HasSubstr("line 1: integer '4294967936' is out of range"),
            Not(HasSubstr("width = 640"))));
  EXPECT_THAT(error_of("color: { width: 0x100000280, height: 480 }\n"), HasSubstr("out of range"));
  EXPECT_THAT(error_of("color: { width: -2147483649, height: 480 }\n"), HasSubstr("out of range"));
  EXPECT_THAT(error_of("color: { width: 0640, height: 480 }\n"), HasSubstr("leading zero"));
  // Reals and words that contain digits are not integers.
  EXPECT_THAT(error_of("color: { width: 99999999999.5 }\n"), Not(HasSubstr("out of range")));
}

TEST(CalibrationHostile, ImageSizeIsBoundedBeforeAnythingIsAllocated) {
  const std::string tail =
      "depth: { scale: 0.0002, registered_to_color: 1 }\nrig: { camera_height: 1.5 }\n";
  const std::string huge =
      "color: { width: 2147483647, height: 2147483647, fx: 5, fy: 5, cx: 3, cy: 2 }\n" + tail;
  EXPECT_THAT(error_of(huge),
              AllOf(HasSubstr("color.width = 2147483647: must be in [1, 4096] px"),
                    HasSubstr("color.height = 2147483647: must be in [1, 4096] px")));
  EXPECT_THAT(
      error_of("color: { width: 100000, height: 100000, fx: 5, fy: 5, cx: 3, cy: 2 }\n" + tail),
      HasSubstr("color.width = 100000: must be in [1, 4096] px"));
  const Calibration ok = parse_calibration(
      "color: { width: 4096, height: 4096, fx: 5, fy: 5, cx: 3, cy: 2 }\n" + tail, "calib.yaml");
  EXPECT_EQ(ok.color.width, kMaxImageSide);
}

TEST(CalibrationHostile, ControlBytesAreRefused) {
  std::string text = "color: { width: 640 }\n";
  text[17] = '\0';
  EXPECT_THAT(error_of(text), HasSubstr("line 1: control character (byte 0)"));
  EXPECT_THAT(error_of("color: \"a\x01"
                       "b\"\n"),
              HasSubstr("line 1: control character (byte 1)"));
}

TEST(CalibrationHostile, DeviceFifoAndHugeFilesAreRefusedWithoutReading) {
  EXPECT_THROW(
      {
        try {
          load_calibration("/dev/zero");
        } catch (const ConfigError& e) {
          EXPECT_STREQ(e.what(), "/dev/zero: calibration file is not a regular file");
          throw;
        }
      },
      ConfigError);
  const fs::path dir = temp_dir("fifo");
  const std::string fifo = (dir / "calib.yaml").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_THROW(load_calibration(fifo), ConfigError);  // returns at once: nothing opens the FIFO
  const std::string big = (dir / "big.yaml").string();
  {
    std::ofstream out(big);
    out << kMinimal;
    for (int i = 0; i < 30000; ++i) out << "# padding padding\n";
  }
  try {
    load_calibration(big);
    ADD_FAILURE() << "a 540 kB calib.yaml was accepted";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("is too large"));
  }
}

}  // namespace
}  // namespace trav
