#include "traversable/frame_set_source.hpp"

#include <sstream>

namespace trav {
namespace {

// Returns an empty string when `m` is empty or of the expected size and type, else the reason.
std::string check_image(const cv::Mat& m, const char* name, int type, int width, int height) {
  if (m.empty()) return {};
  std::ostringstream os;
  if (m.type() != type) {
    os << name << " has OpenCV type " << m.type() << ", expected " << type;
  } else if (width > 0 && (m.cols != width || m.rows != height)) {
    os << name << " is " << m.cols << "x" << m.rows << ", calibration says " << width << "x"
       << height;
  }
  return os.str();
}

}  // namespace

FrameSetSource::Grab FrameSetSource::grab(FrameSet& out) {
  out.error.clear();
  const Grab g = do_grab(out);
  if (g != Grab::Ok) return g;

  const Calibration& c = calibration();
  std::string problem =
      check_image(out.color, "colour image", CV_8UC3, c.color.width, c.color.height);
  if (problem.empty()) {
    // Depth is registered to colour by the time it reaches a FrameSet.
    problem = check_image(out.depth, "depth image", CV_32FC1, c.color.width, c.color.height);
  }
  if (problem.empty() && !out.ir_left.empty() && !out.ir_right.empty() &&
      out.ir_left.size() != out.ir_right.size()) {
    problem = "stereo pair sizes differ";
  }
  if (problem.empty() && out.color.empty() && out.depth.empty() && out.ir_left.empty()) {
    problem = "frame has no image at all";
  }
  if (problem.empty() && have_last_ && out.stamp <= last_stamp_) {
    std::ostringstream os;
    os << "timestamp " << out.stamp_str << " (" << out.stamp
       << " ns) does not follow the previous one (" << last_stamp_ << " ns)";
    problem = os.str();
  }
  if (!problem.empty()) {
    out.error = problem;
    return Grab::FrameError;
  }
  have_last_ = true;
  last_stamp_ = out.stamp;
  return Grab::Ok;
}

}  // namespace trav
