// draw_overlay (run_outputs.hpp): what a person looks at to judge a frame (DIR/overlay/).
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "traversable/run_outputs.hpp"

namespace trav {

namespace {

cv::Scalar kind_colour(HazardKind k) {
  switch (k) {
    case HazardKind::Body:
      return {40, 40, 240};  // red
    case HazardKind::Head:
      return {240, 40, 240};  // magenta
    case HazardKind::Dropoff:
      return {0, 230, 255};  // yellow
  }
  return {255, 255, 255};
}

// Obstacles as kind-coloured boxes with their distance (the box is the projection of the obstacle's
// bearing span at its nearest distance between its bottom and top), and the scan as a top-down
// strip in the top-right corner: the camera at the bottom centre, one ray per bin to d2 (grey =
// unknown), body red, head magenta, drop-off yellow.
void draw_hazards(const Pipeline::FrameResult& r, const CameraIntrinsics& K, cv::Mat& out) {
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  const float h =
      r.encodable.known && r.encodable.camera_height_m > 0.f ? r.encodable.camera_height_m : 1.5f;
  const Eigen::Matrix3f Rt = r.attitude.R_world_camera.transpose();
  for (const Obstacle& o : r.obstacles) {
    std::vector<cv::Point> pts;
    for (float b : {o.from_deg, o.to_deg}) {
      for (float z : {o.bottom_m, o.top_m}) {
        const Eigen::Vector3f pw(o.distance_m * static_cast<float>(std::sin(b * kDeg)),
                                 o.distance_m * static_cast<float>(std::cos(b * kDeg)), z - h);
        const Eigen::Vector3f pc = Rt * pw;
        if (pc.z() < 0.05f) continue;
        pts.emplace_back(static_cast<int>(K.fx * pc.x() / pc.z() + K.cx),
                         static_cast<int>(K.fy * pc.y() / pc.z() + K.cy));
      }
    }
    if (pts.size() < 2) continue;
    const cv::Rect box = cv::boundingRect(pts) & cv::Rect(0, 0, out.cols, out.rows);
    if (box.area() <= 0) continue;
    const cv::Scalar col = kind_colour(o.kind);
    cv::rectangle(out, box, col, o.age_frames > 0 ? 1 : 2);
    std::ostringstream lab;
    lab << std::fixed << std::setprecision(1) << o.distance_m << "m";
    if (o.age_frames > 0) lab << " (mem)";
    const cv::Point at(box.x + 2, std::max(12, box.y - 4));
    cv::putText(out, lab.str(), at, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 3);
    cv::putText(out, lab.str(), at, cv::FONT_HERSHEY_SIMPLEX, 0.45, col, 1);
  }
  const VirtualScan& s = r.scan;
  if (s.bins() == 0) return;
  const float d2 = r.encodable.known && r.encodable.d2_m > 0.f ? r.encodable.d2_m : 5.f;
  const int sw = 180, sh = 110;
  const cv::Rect strip(out.cols - sw - 4, 28, sw, sh);
  if ((strip & cv::Rect(0, 0, out.cols, out.rows)) != strip) return;
  cv::Mat roi = out(strip);
  roi *= 0.35;
  const float scale = static_cast<float>(sh - 8) / d2;
  const cv::Point2f origin(sw * 0.5f, sh - 4.f);
  const auto at = [&](float bearing, float dist) {
    return cv::Point(
        static_cast<int>(origin.x + dist * scale * static_cast<float>(std::sin(bearing * kDeg))),
        static_cast<int>(origin.y - dist * scale * static_cast<float>(std::cos(bearing * kDeg))));
  };
  for (int i = 0; i < s.bins(); ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    const float b = s.centre_deg(i);
    const bool unknown = s.unknown[k] != 0;
    const float reach = std::isfinite(s.body[k]) ? std::min(s.body[k], d2) : d2;
    cv::line(roi, at(b, 0.f), at(b, reach),
             unknown ? cv::Scalar(120, 120, 120) : cv::Scalar(60, 160, 60), 1);
    if (std::isfinite(s.body[k]))
      cv::circle(roi, at(b, std::min(s.body[k], d2)), 2, kind_colour(HazardKind::Body), cv::FILLED);
    if (std::isfinite(s.head[k]))
      cv::circle(roi, at(b, std::min(s.head[k], d2)), 2, kind_colour(HazardKind::Head), cv::FILLED);
    if (std::isfinite(s.dropoff[k]))
      cv::circle(roi, at(b, std::min(s.dropoff[k], d2)), 2, kind_colour(HazardKind::Dropoff),
                 cv::FILLED);
  }
  cv::rectangle(out, strip, cv::Scalar(255, 255, 255), 1);
  std::ostringstream lab;
  lab << "scan to " << std::fixed << std::setprecision(0) << d2 << " m";
  cv::putText(out, lab.str(), {strip.x + 4, strip.y + 14}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
              cv::Scalar(255, 255, 255), 1);
}

}  // namespace

void draw_overlay(const cv::Mat& color, const Pipeline::FrameResult& r, const CameraIntrinsics& K,
                  cv::Mat& out) {
  if (color.empty()) {
    out.create(K.height, K.width, CV_8UC3);
    out.setTo(cv::Scalar(40, 40, 40));
  } else {
    color.copyTo(out);
  }
  // Tints: preliminary ground green, expanded area cyan (both at 45 %), so a person can see which
  // part came from depth and which from colour growing.
  const auto tint = [&out](const cv::Mat& mask, const cv::Scalar& bgr) {
    if (mask.empty() || mask.size() != out.size()) return;
    cv::Mat layer(out.size(), CV_8UC3, bgr);
    cv::Mat blended;
    cv::addWeighted(out, 0.55, layer, 0.45, 0.0, blended);
    blended.copyTo(out, mask);
  };
  if (r.status == Status::Ok) {
    cv::Mat prelim_trav;
    if (!r.prelim_mask.empty() && !r.traversable.empty())
      cv::bitwise_and(r.prelim_mask, r.traversable, prelim_trav);
    tint(prelim_trav, cv::Scalar(60, 200, 60));
    tint(r.expanded, cv::Scalar(230, 200, 40));
  } else {
    cv::rectangle(out, cv::Rect(0, 0, out.cols, out.rows), cv::Scalar(0, 0, 255), 8);
  }
  // Status line.
  std::ostringstream head;
  head << to_string(r.status);
  if (!r.reason.empty()) head << ": " << r.reason;
  cv::putText(out, head.str().substr(0, 80), {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0), 3);
  cv::putText(out, head.str().substr(0, 80), {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(255, 255, 255), 1);
  draw_hazards(r, K, out);
  // Cues: one bar per sector along the bottom, height = gain, label = length/width.
  const int n = static_cast<int>(r.cues.size());
  if (n == 0) return;
  const int w = out.cols / n;
  for (int i = 0; i < n; ++i) {
    const Cue& c = r.cues[static_cast<std::size_t>(i)];
    const cv::Scalar col = c.state == CueState::Ok        ? cv::Scalar(80, 220, 80)
                           : c.state == CueState::Blocked ? cv::Scalar(90, 90, 220)
                                                          : cv::Scalar(0, 165, 255);
    const int bar = static_cast<int>(std::clamp(c.gain, 0.f, 1.f) * 80.f);
    const int x0 = i * w + 6;
    cv::rectangle(out, cv::Rect(x0, out.rows - 30 - bar, w - 12, bar), col, cv::FILLED);
    std::ostringstream lab;
    if (c.state == CueState::Unknown)
      lab << "unknown";
    else if (c.state == CueState::Blocked)
      lab << "blocked";
    else
      lab << std::fixed << std::setprecision(1) << c.length_m << "m/" << c.width_m << "m";
    cv::putText(out, lab.str(), {x0, out.rows - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 3);
    cv::putText(out, lab.str(), {x0, out.rows - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.45, col, 1);
    if (i > 0)
      cv::line(out, {i * w, out.rows - 120}, {i * w, out.rows}, cv::Scalar(255, 255, 255), 1);
  }
}

}  // namespace trav
