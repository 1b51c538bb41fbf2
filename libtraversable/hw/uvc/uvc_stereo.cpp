#include "traversable/uvc_stereo.hpp"

#include <sstream>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "traversable/errors.hpp"

namespace trav::hw {

void split_side_by_side(const cv::Mat& sbs, cv::Mat& left, cv::Mat& right) {
  if (sbs.empty() || sbs.cols % 2 != 0 || (sbs.type() != CV_8UC1 && sbs.type() != CV_8UC3)) {
    std::ostringstream os;
    os << "side-by-side frame " << sbs.cols << "x" << sbs.rows << " type " << sbs.type()
       << ": needs an even width and CV_8UC1 or CV_8UC3";
    throw InputError(os.str());
  }
  const int w = sbs.cols / 2;
  const cv::Mat l = sbs(cv::Rect(0, 0, w, sbs.rows)), r = sbs(cv::Rect(w, 0, w, sbs.rows));
  if (sbs.type() == CV_8UC3) {
    cv::cvtColor(l, left, cv::COLOR_BGR2GRAY);
    cv::cvtColor(r, right, cv::COLOR_BGR2GRAY);
  } else {
    l.copyTo(left);
    r.copyTo(right);
  }
}

std::vector<std::string> UvcStereoSource::Params::validate() const {
  std::vector<std::string> problems;
  std::ostringstream os;
  if (device.empty()) problems.push_back("UvcStereoSource::Params::device: must not be empty");
  if (width <= 0 || height <= 0) {
    os << "UvcStereoSource::Params::width x height = " << width << "x" << height << ": must be > 0";
    problems.push_back(os.str());
    os.str("");
  }
  if (fps <= 0 || fps > 240) {
    os << "UvcStereoSource::Params::fps = " << fps << ": must be in (0, 240]";
    problems.push_back(os.str());
  }
  return problems;
}

static_assert(UvcStereoSource::kApiV4l2 == cv::CAP_V4L2, "uvc_stereo.hpp spells out cv::CAP_V4L2");

struct UvcStereoSource::Impl {
  explicit Impl(Params p) : params_(std::move(p)) {}
  Params params_;
  cv::VideoCapture cap_;
  cv::Mat sbs_;
  bool have_first_ = false;  // the frame read at open to check the size
  std::uint64_t sequence_ = 0;
};

UvcStereoSource::UvcStereoSource(Params params) : impl_(std::make_unique<Impl>(std::move(params))) {
  Impl& m = *impl_;
  throw_if_problems("UvcStereoSource", m.params_.validate());
  if (!m.cap_.open(m.params_.device, m.params_.api)) {
    throw InputError("uvc-stereo: cannot open " + m.params_.device + " (no such camera, or busy)");
  }
  if (m.params_.api != cv::CAP_IMAGES) {
    m.cap_.set(cv::CAP_PROP_FRAME_WIDTH, 2.0 * m.params_.width);
    m.cap_.set(cv::CAP_PROP_FRAME_HEIGHT, m.params_.height);
    m.cap_.set(cv::CAP_PROP_FPS, m.params_.fps);
  }
  // The first frame tells whether the camera accepted the side-by-side size.
  if (!m.cap_.read(m.sbs_) || m.sbs_.empty()) {
    throw InputError("uvc-stereo: " + m.params_.device + " opened but delivered no frame");
  }
  if (m.sbs_.cols != 2 * m.params_.width || m.sbs_.rows != m.params_.height) {
    std::ostringstream os;
    os << "uvc-stereo: " << m.params_.device << " delivers " << m.sbs_.cols << "x" << m.sbs_.rows
       << ", expected a side-by-side " << 2 * m.params_.width << "x" << m.params_.height;
    throw InputError(os.str());
  }
  m.have_first_ = true;
}

UvcStereoSource::~UvcStereoSource() = default;
cv::Size UvcStereoSource::frame_size() const {
  return {impl_->params_.width, impl_->params_.height};
}
std::string UvcStereoSource::describe() const { return "uvc-stereo:" + impl_->params_.device; }

SourceStatus UvcStereoSource::do_grab(StreamFrame& out, std::chrono::nanoseconds) {
  Impl& m = *impl_;
  if (!m.have_first_ && (!m.cap_.read(m.sbs_) || m.sbs_.empty())) {
    set_error(describe() + ": no more frames (camera unplugged or stream ended)");
    return SourceStatus::Gone;
  }
  m.have_first_ = false;
  const Timestamp now = steady_now();
  try {
    split_side_by_side(m.sbs_, out.image, out.right);
  } catch (const InputError& e) {
    set_error(describe() + ": " + e.what());
    return SourceStatus::Error;
  }
  out.stamp = now;
  out.stamp_str.clear();
  out.sequence = ++m.sequence_;
  return SourceStatus::Ok;
}

}  // namespace trav::hw
