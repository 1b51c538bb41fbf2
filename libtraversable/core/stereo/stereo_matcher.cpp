#include "traversable/stereo_matcher.hpp"

#include <opencv2/calib3d.hpp>
#include <sstream>
#include <vector>

#include "traversable/errors.hpp"

namespace trav {

StereoMatcher::Workspace::Workspace() = default;
StereoMatcher::Workspace::~Workspace() = default;
StereoMatcher::Workspace::Workspace(Workspace&&) noexcept = default;
StereoMatcher::Workspace& StereoMatcher::Workspace::operator=(Workspace&&) noexcept = default;

StereoMatcher::~StereoMatcher() = default;

namespace {

std::string describe(const cv::Mat& m) {
  std::ostringstream os;
  os << m.cols << "x" << m.rows << " type " << cv::typeToString(m.type());
  return os.str();
}

}  // namespace

void StereoMatcher::check_input(const cv::Mat& left, const cv::Mat& right) const {
  const bool fits = !left.empty() && !right.empty() && left.type() == CV_8UC1 &&
                   right.type() == CV_8UC1 && left.size() == right.size() &&
                   max_disparity() < left.cols;
  if (fits) return;  // the messages below are only built for bad input: a good frame allocates nothing
  const std::string who = "StereoMatcher(" + name() + ")";
  if (left.empty() || right.empty())
    throw InputError(who + ": " + (left.empty() ? "left" : "right") + " image is empty");
  if (left.type() != CV_8UC1 || right.type() != CV_8UC1)
    throw InputError(who + ": the pair must be 8-bit single channel (CV_8UC1), got left " +
                     describe(left) + ", right " + describe(right));
  if (left.size() != right.size())
    throw InputError(who + ": left and right differ in size (left " + describe(left) + ", right " +
                     describe(right) + "); the pair must be rectified to one size");
  if (max_disparity() >= left.cols)
    throw InputError(who + ": disparity range [" + std::to_string(min_disparity()) + ", " +
                     std::to_string(max_disparity()) + "] px does not fit the image width " +
                     std::to_string(left.cols) + " px");
}

// ----------------------------------------------------------------------------------------------
// SgbmMatcher

namespace {

struct SgbmScratch final : StereoMatcher::Workspace::Scratch {
  // cv::StereoSGBM keeps its working buffers inside the object and compute() mutates it, so one
  // instance per workspace keeps the matcher itself immutable and shareable between threads.
  cv::Ptr<cv::StereoSGBM> sgbm;
  const SgbmMatcher* owner = nullptr;
  cv::Mat fixed_point;  // CV_16S, disparity * 16
};

int sgbm_mode(SgbmMatcher::Mode m) {
  switch (m) {
    case SgbmMatcher::Mode::Sgbm:
      return cv::StereoSGBM::MODE_SGBM;
    case SgbmMatcher::Mode::HH:
      return cv::StereoSGBM::MODE_HH;
    case SgbmMatcher::Mode::ThreeWay:
      return cv::StereoSGBM::MODE_SGBM_3WAY;
  }
  return cv::StereoSGBM::MODE_SGBM_3WAY;
}

}  // namespace

SgbmMatcher::SgbmMatcher(Params params) : params_(params) {
  std::vector<std::string> problems;
  auto bad = [&](const std::string& field, double value, const std::string& rule) {
    std::ostringstream os;
    os << "SgbmMatcher::Params::" << field << " = " << value << ": must be " << rule;
    problems.push_back(os.str());
  };
  const Params& p = params_;
  // Upper bounds (issue 14): 2^31 - 1 overflowed min + num in the matcher.
  if (p.min_disparity < 0 || p.min_disparity > 1024) bad("min_disparity", p.min_disparity, "in [0, 1024]");
  if (p.num_disparities <= 0 || p.num_disparities > 1024 || p.num_disparities % 16 != 0)
    bad("num_disparities", p.num_disparities, "in [16, 1024] and divisible by 16");
  if (p.block_size < 1 || p.block_size > 11 || p.block_size % 2 == 0)
    bad("block_size", p.block_size, "odd and in [1, 11]");
  if (p.p1 < 0) bad("p1", p.p1, ">= 0");
  if (p.p2 < 0) bad("p2", p.p2, ">= 0");
  if (p.p2 > 0 && p.p2 <= (p.p1 > 0 ? p.p1 : 8 * p.block_size * p.block_size))
    bad("p2", p.p2, "> p1");
  if (p.pre_filter_cap < 1 || p.pre_filter_cap > 63)
    bad("pre_filter_cap", p.pre_filter_cap, "in [1, 63]");
  if (p.uniqueness_ratio < 0 || p.uniqueness_ratio > 100)
    bad("uniqueness_ratio", p.uniqueness_ratio, "in [0, 100]");
  if (p.speckle_window_size < 0) bad("speckle_window_size", p.speckle_window_size, ">= 0");
  if (p.speckle_range < 0) bad("speckle_range", p.speckle_range, ">= 0");
  throw_if_problems("SgbmMatcher", problems);
}

void SgbmMatcher::compute(const cv::Mat& left, const cv::Mat& right, Workspace& ws,
                          cv::Mat& disparity) const {
  check_input(left, right);
  auto* s = dynamic_cast<SgbmScratch*>(ws.scratch.get());
  if (s == nullptr || s->owner != this) {
    auto fresh = std::make_unique<SgbmScratch>();
    const Params& p = params_;
    // OpenCV's documented choice for one channel: P1 = 8 * block^2, P2 = 32 * block^2.
    const int area = p.block_size * p.block_size;
    const int p1 = p.p1 > 0 ? p.p1 : 8 * area;
    const int p2 = p.p2 > 0 ? p.p2 : 32 * area;
    fresh->sgbm = cv::StereoSGBM::create(p.min_disparity, p.num_disparities, p.block_size, p1, p2,
                                         p.disp12_max_diff, p.pre_filter_cap, p.uniqueness_ratio,
                                         p.speckle_window_size, p.speckle_range, sgbm_mode(p.mode));
    fresh->owner = this;
    s = fresh.get();
    ws.scratch = std::move(fresh);
  }
  s->sgbm->compute(left, right, s->fixed_point);
  disparity.create(left.size(), CV_32FC1);
  // StereoSGBM writes 16 * d as CV_16S and (min_disparity - 1) * 16 where it has no match.
  const int invalid_below = params_.min_disparity * 16;
  for (int v = 0; v < left.rows; ++v) {
    const short* src = s->fixed_point.ptr<short>(v);
    float* dst = disparity.ptr<float>(v);
    for (int u = 0; u < left.cols; ++u)
      dst[u] =
          src[u] >= invalid_below ? static_cast<float>(src[u]) * (1.f / 16.f) : kInvalidDisparity;
  }
}

// ----------------------------------------------------------------------------------------------
// factory

std::unique_ptr<StereoMatcher> make_stereo_matcher(const std::string& kind,
                                                   const StereoParams& params) {
  if (kind == "elas") {
    LargeScaleMatcher::Params p;
    if (params.preset == "active_ir") {
      p = LargeScaleMatcher::Params::active_ir();
    } else if (params.preset == "passive") {
      p = LargeScaleMatcher::Params::passive();
    } else {
      throw ConfigError("make_stereo_matcher: StereoParams::preset = \"" + params.preset +
                        "\": must be \"active_ir\" or \"passive\"");
    }
    p.min_disparity = params.min_disparity;
    p.num_disparities = params.num_disparities;
    p.num_threads = params.num_threads;
    return std::make_unique<LargeScaleMatcher>(p);
  }
  if (kind == "sgbm") {
    SgbmMatcher::Params p;
    if (params.sgbm_mode == "3way") {
      p.mode = SgbmMatcher::Mode::ThreeWay;
    } else if (params.sgbm_mode == "sgbm") {
      p.mode = SgbmMatcher::Mode::Sgbm;
    } else if (params.sgbm_mode == "hh") {
      p.mode = SgbmMatcher::Mode::HH;
    } else {
      throw ConfigError("make_stereo_matcher: StereoParams::sgbm_mode = \"" + params.sgbm_mode +
                        "\": must be \"3way\", \"sgbm\" or \"hh\"");
    }
    p.min_disparity = params.min_disparity;
    p.num_disparities = params.num_disparities;
    p.block_size = params.block_size;
    return std::make_unique<SgbmMatcher>(p);
  }
  throw ConfigError("make_stereo_matcher: kind = \"" + kind + "\": must be \"elas\" or \"sgbm\"");
}

}  // namespace trav
