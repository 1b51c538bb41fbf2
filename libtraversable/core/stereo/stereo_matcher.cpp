#include "traversable/stereo_matcher.hpp"

#include <opencv2/calib3d.hpp>
#include <sstream>
#include <vector>

#include "problems.hpp"
#include "traversable/errors.hpp"

namespace trav {

StereoMatcher::Workspace::Workspace() = default;
StereoMatcher::Workspace::~Workspace() = default;
StereoMatcher::Workspace::Workspace(Workspace&&) noexcept = default;
StereoMatcher::Workspace& StereoMatcher::Workspace::operator=(Workspace&&) noexcept = default;

StereoMatcher::~StereoMatcher() = default;

using detail::mat_str;

void StereoMatcher::check_input(const cv::Mat& left, const cv::Mat& right) const {
  const bool fits = !left.empty() && !right.empty() && left.type() == CV_8UC1 &&
                    right.type() == CV_8UC1 && left.size() == right.size() &&
                    max_disparity() < left.cols;
  if (fits)
    return;  // the messages below are only built for bad input: a good frame allocates nothing
  const std::string who = "StereoMatcher(" + name() + ")";
  if (left.empty() || right.empty())
    throw InputError(who + ": " + (left.empty() ? "left" : "right") + " image is empty");
  if (left.type() != CV_8UC1 || right.type() != CV_8UC1)
    throw InputError(who + ": the pair must be 8-bit single channel (CV_8UC1), got left " +
                     mat_str(left) + ", right " + mat_str(right));
  if (left.size() != right.size())
    throw InputError(who + ": left and right differ in size (left " + mat_str(left) + ", right " +
                     mat_str(right) + "); the pair must be rectified to one size");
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

std::vector<std::string> SgbmMatcher::Params::validate() const {
  constexpr detail::Check check{"SgbmMatcher::Params::"};
  using detail::in_range;
  std::vector<std::string> pr;
  // Upper bounds (issue 14): 2^31 - 1 overflowed min + num in the matcher. StereoSGBM adds P1 and
  // P2 to 16-bit path costs: 16384 keeps them far from overflow (OpenCV's own example for colour
  // blocks of 11 px uses 32 * 3 * 11^2 = 11616).
  check(pr, in_range(min_disparity, 0, 1024), "min_disparity", min_disparity, "in [0, 1024]");
  check(pr, in_range(num_disparities, 16, 1024) && num_disparities % 16 == 0, "num_disparities",
        num_disparities, "in [16, 1024] and divisible by 16");
  check(pr, in_range(block_size, 1, 11) && block_size % 2 == 1, "block_size", block_size,
        "odd and in [1, 11]");
  check(pr, in_range(p1, 0, 16384), "p1", p1, "in [0, 16384]");
  check(pr, in_range(p2, 0, 16384), "p2", p2, "in [0, 16384]");
  if (p2 > 0 && p2 <= (p1 > 0 ? p1 : 8 * block_size * block_size))
    check(pr, false, "p2", p2, "> p1");
  check(pr, in_range(disp12_max_diff, -1, 1024), "disp12_max_diff", disp12_max_diff,
        "in [-1, 1024] (-1 = off)");
  check(pr, in_range(pre_filter_cap, 1, 63), "pre_filter_cap", pre_filter_cap, "in [1, 63]");
  check(pr, in_range(uniqueness_ratio, 0, 100), "uniqueness_ratio", uniqueness_ratio,
        "in [0, 100]");
  check(pr, in_range(speckle_window_size, 0, 1000000), "speckle_window_size", speckle_window_size,
        "in [0, 1000000]");
  check(pr, in_range(speckle_range, 0, 64), "speckle_range", speckle_range, "in [0, 64]");
  return pr;
}

SgbmMatcher::SgbmMatcher(Params params) : params_(params) {
  throw_if_problems("SgbmMatcher", params_.validate());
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

const char* to_string(StereoKind kind) { return kind == StereoKind::Sgbm ? "sgbm" : "elas"; }
const char* to_string(ElasPreset preset) {
  return preset == ElasPreset::Passive ? "passive" : "active_ir";
}
const char* to_string(SgbmMatcher::Mode mode) {
  switch (mode) {
    case SgbmMatcher::Mode::Sgbm:
      return "sgbm";
    case SgbmMatcher::Mode::HH:
      return "hh";
    case SgbmMatcher::Mode::ThreeWay:
      return "3way";
  }
  return "3way";
}

bool from_string(const std::string& text, StereoKind& out) {
  if (text == "elas")
    out = StereoKind::Elas;
  else if (text == "sgbm")
    out = StereoKind::Sgbm;
  else
    return false;
  return true;
}
bool from_string(const std::string& text, ElasPreset& out) {
  if (text == "active_ir")
    out = ElasPreset::ActiveIr;
  else if (text == "passive")
    out = ElasPreset::Passive;
  else
    return false;
  return true;
}
bool from_string(const std::string& text, SgbmMatcher::Mode& out) {
  if (text == "3way")
    out = SgbmMatcher::Mode::ThreeWay;
  else if (text == "sgbm")
    out = SgbmMatcher::Mode::Sgbm;
  else if (text == "hh")
    out = SgbmMatcher::Mode::HH;
  else
    return false;
  return true;
}

std::vector<std::string> StereoParams::validate(StereoKind kind) const {
  constexpr detail::Check check{"StereoParams::"};
  using detail::in_range;
  std::vector<std::string> pr;
  check(pr, in_range(min_disparity, 0, 1024), "min_disparity", min_disparity, "in [0, 1024]");
  if (kind == StereoKind::Sgbm) {
    check(pr, in_range(num_disparities, 16, 1024) && num_disparities % 16 == 0, "num_disparities",
          num_disparities, "in [16, 1024] and divisible by 16 (sgbm)");
  } else {
    check(pr, in_range(num_disparities, 2, 1024), "num_disparities", num_disparities,
          "in [2, 1024]");
  }
  check(pr, in_range(num_threads, 1, 8), "num_threads", num_threads, "in [1, 8]");
  check(pr, in_range(block_size, 1, 11) && block_size % 2 == 1, "block_size", block_size,
        "odd and in [1, 11]");
  return pr;
}

std::unique_ptr<StereoMatcher> make_stereo_matcher(StereoKind kind, const StereoParams& params) {
  throw_if_problems("make_stereo_matcher", params.validate(kind));
  if (kind == StereoKind::Sgbm) {
    SgbmMatcher::Params p;
    p.mode = params.sgbm_mode;
    p.min_disparity = params.min_disparity;
    p.num_disparities = params.num_disparities;
    p.block_size = params.block_size;
    return std::make_unique<SgbmMatcher>(p);
  }
  LargeScaleMatcher::Params p = params.preset == ElasPreset::Passive
                                    ? LargeScaleMatcher::Params::passive()
                                    : LargeScaleMatcher::Params::active_ir();
  p.min_disparity = params.min_disparity;
  p.num_disparities = params.num_disparities;
  p.num_threads = params.num_threads;
  return std::make_unique<LargeScaleMatcher>(p);
}

}  // namespace trav
