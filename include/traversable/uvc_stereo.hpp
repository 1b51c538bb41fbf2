#pragma once
/// \file uvc_stereo.hpp
/// A UVC stereo camera that delivers both eyes side by side in one frame (LI-OV580-style), read
/// through OpenCV's VideoCapture (V4L2 backend by default) and split into a left/right
/// ImageStreamSource pair (StreamKind::Stereo, CV_8UC1 each).
///
/// Timestamps: steady clock when the frame was handed over (V4L2 buffers are stamped on
/// CLOCK_MONOTONIC, the clock steady_clock uses on Linux, but OpenCV does not expose them
/// reliably, so the hand-over time is used; its latency is constant to within a frame).
/// VideoCapture::read() blocks until a frame (V4L2's own select timeout); `timeout` is not
/// honoured. The split assumes a rectified pair; rectification from calib.yaml's raw stereo section
/// is the DepthEnhancer's job.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "traversable/hw_export.hpp"
#include "traversable/sensor_source.hpp"

namespace trav::hw {

/// Splits a side-by-side frame (width 2w, BGR or grey) into left and right grey images of width w.
/// Throws InputError when the width is odd or the type is not CV_8UC1/CV_8UC3.
TRAV_HW_EXPORT void split_side_by_side(const cv::Mat& sbs, cv::Mat& left, cv::Mat& right);

class TRAV_HW_EXPORT UvcStereoSource final : public ImageStreamSource {
 public:
  /// cv::CAP_V4L2, spelled out so that this header does not pull in opencv2/videoio.hpp.
  static constexpr int kApiV4l2 = 200;
  struct Params {
    std::string device = "/dev/video0";  ///< a V4L2 device path, or any name `api` understands
    int api = kApiV4l2;                  ///< OpenCV capture API (cv::CAP_IMAGES replays files)
    int width = 640;                     ///< px of ONE eye, > 0 (the sensor frame is 2 x width)
    int height = 480;                    ///< px, > 0
    int fps = 30;                        ///< requested rate, (0, 240]; the driver may pick another
    std::vector<std::string> validate() const;
  };
  /// Opens and configures the camera. Throws ConfigError (Params) or InputError (cannot open, or
  /// the first frame is not 2*width x height).
  explicit UvcStereoSource(Params params);
  ~UvcStereoSource() override;
  StreamKind kind() const override { return StreamKind::Stereo; }
  cv::Size frame_size() const override;
  std::string describe() const override;

 protected:
  SourceStatus do_grab(StreamFrame& out, std::chrono::nanoseconds timeout) override;

 private:
  struct Impl;  // OpenCV's VideoCapture and the frame read at open (uvc_stereo.cpp)
  std::unique_ptr<Impl> impl_;
};

}  // namespace trav::hw
