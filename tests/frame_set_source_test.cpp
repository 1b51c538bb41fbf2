// The non-virtual grab() enforces what every backend must guarantee.
#include "traversable/frame_set_source.hpp"

#include <deque>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace trav {
namespace {

using ::testing::HasSubstr;

class ScriptedSource : public FrameSetSource {
 public:
  explicit ScriptedSource(std::deque<FrameSet> frames) : frames_(std::move(frames)) {
    calib_.color = {64, 48, 50.0, 50.0, 31.5, 23.5, {}};
  }
  const Calibration& calibration() const override { return calib_; }
  std::string describe() const override { return "scripted"; }

 protected:
  Grab do_grab(FrameSet& out) override {
    if (frames_.empty()) return Grab::End;
    out = frames_.front();
    frames_.pop_front();
    return Grab::Ok;
  }

 private:
  Calibration calib_;
  std::deque<FrameSet> frames_;
};

FrameSet make_frame(Timestamp stamp, cv::Size color = {64, 48}, cv::Size depth = {64, 48}) {
  FrameSet f;
  f.stamp = stamp;
  f.stamp_str = std::to_string(stamp);
  f.color = cv::Mat(color, CV_8UC3, cv::Scalar(1, 2, 3));
  f.depth = cv::Mat(depth, CV_32FC1, cv::Scalar(1.0f));
  return f;
}

TEST(FrameSetSource, PassesGoodFramesThrough) {
  ScriptedSource s({make_frame(10), make_frame(20)});
  FrameSet f;
  EXPECT_EQ(s.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(f.stamp, 10);
  EXPECT_EQ(s.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(f.stamp, 20);
  EXPECT_EQ(s.grab(f), FrameSetSource::Grab::End);
}

TEST(FrameSetSource, TimestampsGoingBackwardsAreAFrameErrorAndTheStreamContinues) {
  ScriptedSource s(
      {make_frame(10), make_frame(30), make_frame(20), make_frame(30), make_frame(40)});
  FrameSet f;
  EXPECT_EQ(s.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(s.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(s.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(f.error, HasSubstr("does not follow the previous one"));
  EXPECT_EQ(s.grab(f),
            FrameSetSource::Grab::FrameError);  // a duplicate stamp is not "after" either
  EXPECT_EQ(s.grab(f), FrameSetSource::Grab::Ok);
  EXPECT_EQ(f.stamp, 40);
  EXPECT_TRUE(f.error.empty());
}

TEST(FrameSetSource, WrongSizesAndTypesAreFrameErrors) {
  FrameSet wrong_type = make_frame(3);
  wrong_type.depth = cv::Mat(48, 64, CV_16UC1, cv::Scalar(1000));
  ScriptedSource s({make_frame(1, {32, 24}), make_frame(2, {64, 48}, {32, 24}), wrong_type});
  FrameSet f;
  EXPECT_EQ(s.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(f.error, HasSubstr("colour image is 32x24, calibration says 64x48"));
  EXPECT_EQ(s.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(f.error, HasSubstr("depth image is 32x24"));
  EXPECT_EQ(s.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(f.error, HasSubstr("depth image has OpenCV type"));
}

TEST(FrameSetSource, AFrameWithoutAnyImageIsAnError) {
  FrameSet empty;
  empty.stamp = 5;
  ScriptedSource s({empty});
  FrameSet f;
  EXPECT_EQ(s.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(f.error, HasSubstr("no image"));
}

TEST(FrameSetSource, MismatchedStereoPair) {
  FrameSet st = make_frame(5);
  st.ir_left = cv::Mat(48, 64, CV_8UC1, cv::Scalar(0));
  st.ir_right = cv::Mat(24, 64, CV_8UC1, cv::Scalar(0));
  ScriptedSource s({st});
  FrameSet f;
  EXPECT_EQ(s.grab(f), FrameSetSource::Grab::FrameError);
  EXPECT_THAT(f.error, HasSubstr("stereo pair sizes differ"));
}

}  // namespace
}  // namespace trav
