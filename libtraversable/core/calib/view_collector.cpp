// ViewCollector: which frames of a live stereo stream become calibration views (rig_calibration.hpp
// states the rule). Steps per frame: detect in both eyes; refuse a missing or blurred board; count
// how long the board has been still; offer a still view to the coverage rule.

#include <cmath>

#include "calib_text.hpp"
#include "traversable/errors.hpp"
#include "traversable/rig_calibration.hpp"

namespace trav::calibration {
namespace {

// Largest corner displacement between two detections of the same board (inf if they differ in
// count, e.g. the previous frame had no board).
double largest_motion(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b) {
  if (a.empty() || a.size() != b.size()) return INFINITY;
  double m = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i)
    m = std::max(m, static_cast<double>(cv::norm(a[i] - b[i])));
  return m;
}

}  // namespace

std::vector<std::string> ViewCollector::Params::validate() const {
  std::vector<std::string> p = detector.validate();
  for (const std::string& q : coverage.validate()) p.push_back(q);
  if (still_frames < 1 || still_frames > 300)
    p.push_back(detail::kv("ViewCollector::Params::still_frames", still_frames) +
                ": must be in [1, 300]");
  if (!(still_px > 0.0 && still_px <= 50.0))
    p.push_back(detail::kv("ViewCollector::Params::still_px", still_px) +
                ": must be in (0, 50] px");
  return p;
}

ViewCollector::ViewCollector(Params params)
    : params_(std::move(params)), detector_(params_.detector), coverage_(params_.coverage) {
  throw_if_problems("ViewCollector", params_.validate());
}

ViewCollector::Decision ViewCollector::offer(const cv::Mat& left, const cv::Mat& right,
                                             const std::string& view) {
  Decision d;
  d.left = detector_(left, view);
  d.right = detector_(right, view);
  const double motion = std::max(largest_motion(d.left.corners, last_left_),
                                 largest_motion(d.right.corners, last_right_));
  last_left_ = d.left.found ? d.left.corners : std::vector<cv::Point2f>{};
  last_right_ = d.right.found ? d.right.corners : std::vector<cv::Point2f>{};
  if (!d.left.found || !d.right.found) {
    still_ = 0;
    d.reason = std::string("no board in ") + (!d.left.found ? "left" : "right");
  } else if (d.left.blurred || d.right.blurred) {
    still_ = 0;
    d.reason = "blurred";
  } else {
    still_ = motion <= params_.still_px ? still_ + 1 : 1;
    if (still_ < params_.still_frames) {
      d.reason = "moving (hold the board still)";
    } else if (!coverage_.offer(d.left.params)) {
      d.reason = "too close to a view already kept (move or tilt the board)";
    } else {
      d.kept = true;
      still_ = 0;  // the next view needs its own still period
    }
  }
  d.progress = coverage_.progress();
  d.good_enough = coverage_.good_enough();
  return d;
}

}  // namespace trav::calibration
