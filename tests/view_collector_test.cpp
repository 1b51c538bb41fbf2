// ViewCollector (live calibration capture) on OpenCV's 13 real stereo views (shared/data
// calib_opencv_chessboard, 9x6 inner corners): a board held still for N frames is kept once, a
// moving one or one missing from an eye is not; and trav-calibrate --source on the side-by-side
// replay twin of the UVC stereo camera captures, writes and calibrates from the same views.
#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "traversable/errors.hpp"
#include "traversable/rig_calibration.hpp"

namespace tc = trav::calibration;
namespace fs = std::filesystem;
using ::testing::HasSubstr;

namespace {

const std::vector<std::string> kViews = {"01", "02", "03", "04", "05", "06", "07",
                                         "08", "09", "11", "12", "13", "14"};

cv::Mat view(const std::string& eye, const std::string& v) {
  const std::string p = std::string(TRAV_DATA_DIR) + "/calib_opencv_chessboard/" + eye + v + ".jpg";
  cv::Mat m = cv::imread(p, cv::IMREAD_GRAYSCALE);
  if (m.empty()) ADD_FAILURE() << "cannot read " << p;
  return m;
}

tc::ViewCollector::Params params(int still) {
  tc::ViewCollector::Params p;
  p.detector.board.inner_corners = {9, 6};
  p.detector.board.square_m = 0.025;
  p.still_frames = still;
  return p;
}

}  // namespace

TEST(ViewCollector, AStillBoardIsKeptOnceAfterItsStillFrames) {
  tc::ViewCollector c(params(3));
  const cv::Mat l = view("left", "01"), r = view("right", "01");
  EXPECT_EQ(c.offer(l, r, "a").reason, "moving (hold the board still)");  // first sight
  EXPECT_FALSE(c.offer(l, r, "a").kept);
  const tc::ViewCollector::Decision third = c.offer(l, r, "a");
  EXPECT_TRUE(third.kept) << third.reason;
  EXPECT_EQ(third.left.corners.size(), 54u);
  // Still held: the same view again is refused by the coverage rule, not kept twice.
  for (int i = 0; i < 3; ++i) c.offer(l, r, "b");
  EXPECT_THAT(c.offer(l, r, "b").reason, HasSubstr("too close to a view already kept"));
  EXPECT_EQ(c.kept(), 1u);
}

TEST(ViewCollector, MovingBoardsAndOneEyeAloneAreNotKept) {
  tc::ViewCollector c(params(2));
  // A different view every frame: the board never holds still.
  for (const std::string& v : kViews)
    EXPECT_FALSE(c.offer(view("left", v), view("right", v), v).kept) << v;
  EXPECT_EQ(c.kept(), 0u);
  // The board in one eye only.
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  EXPECT_EQ(c.offer(view("left", "03"), blank, "x").reason, "no board in right");
  EXPECT_EQ(c.offer(blank, view("right", "03"), "x").reason, "no board in left");
}

TEST(ViewCollector, HeldViewsOfTheRealSequenceAreAllKeptWhenTheyDiffer) {
  tc::ViewCollector c(params(3));
  int kept = 0;
  for (const std::string& v : kViews)
    for (int i = 0; i < 3; ++i) kept += c.offer(view("left", v), view("right", v), v).kept ? 1 : 0;
  // ROS's distance rule keeps only views that differ by more than 0.2 in (x, y, size, skew) from
  // every kept one; OpenCV's 13 views were taken to differ, and most do.
  std::printf("kept %d of %zu held views\n", kept, kViews.size());
  EXPECT_GE(kept, 8);
  EXPECT_LE(kept, 13);
  EXPECT_EQ(static_cast<std::size_t>(kept), c.kept());
}

TEST(ViewCollector, ParametersAreValidated) {
  tc::ViewCollector::Params p = params(0);
  p.still_px = -1;
  try {
    tc::ViewCollector c(p);
    FAIL() << "accepted";
  } catch (const trav::ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("still_frames = 0: must be in [1, 300]"));
    EXPECT_THAT(e.what(), HasSubstr("still_px = -1: must be in (0, 50] px"));
  }
}

#ifdef TRAV_TEST_HAVE_CALIBRATE_APP
// The whole live path on the UVC camera's twin: side-by-side frames (each view held for 3 frames)
// replayed from a folder, captured, written, calibrated.
TEST(ViewCollector, TravCalibrateCapturesFromTheStereoCameraTwin) {
  // Per process: two worktrees' suites running at once shared the fixed name and clashed.
  const fs::path dir =
      fs::path(::testing::TempDir()) / ("trav_capture_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "sbs");
  int n = 0;
  for (const std::string& v : kViews) {
    cv::Mat sbs;
    cv::hconcat(view("left", v), view("right", v), sbs);
    for (int i = 0; i < 3; ++i) {
      char name[32];
      std::snprintf(name, sizeof name, "f%03d.png", n++);
      ASSERT_TRUE(cv::imwrite((dir / "sbs" / name).string(), sbs));
    }
  }
  const std::string cmd =
      std::string(TRAV_BINARY_DIR) + "/apps/trav-calibrate --source sbs:" + (dir / "sbs").string() +
      " --capture " + (dir / "views").string() + " --board 9x6 --square 0.025 --out " +
      (dir / "calib.yaml").string() + " --report " + (dir / "report.json").string() + " > " +
      (dir / "out.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << std::ifstream(dir / "out.txt").rdbuf();
  std::stringstream out;
  out << std::ifstream(dir / "out.txt").rdbuf();
  EXPECT_THAT(out.str(), HasSubstr("view 01 kept (frame 3)"));
  EXPECT_THAT(out.str(), HasSubstr("capture: 39 frames"));
  int written = 0;
  for (const auto& e : fs::directory_iterator(dir / "views" / "left"))
    written += e.path().extension() == ".png";
  EXPECT_GE(written, 8);
  EXPECT_TRUE(fs::exists(dir / "views" / "right" / "01.png"));
  const trav::Calibration c = trav::load_calibration((dir / "calib.yaml").string());
  // OpenCV's pair: fx ~ 535 px, baseline ~ 83 mm (the folder-mode test's figures).
  EXPECT_NEAR(c.stereo.left_raw.fx, 535.0, 15.0);
  EXPECT_NEAR(c.stereo.baseline, 0.083, 0.004);
  // A second capture into the same folder is refused (views would be mixed).
  const std::string again =
      cmd.substr(0, cmd.find(" > ")) + " > /dev/null 2> " + (dir / "err.txt").string();
  EXPECT_NE(std::system(again.c_str()), 0);
  std::stringstream err;
  err << std::ifstream(dir / "err.txt").rdbuf();
  EXPECT_THAT(err.str(), HasSubstr("not empty"));
  if (!HasFailure()) fs::remove_all(dir);  // kept for a look when the test failed
}
#endif
