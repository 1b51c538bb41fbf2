#include "traversable/evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "traversable/errors.hpp"

namespace trav {
namespace {

// A GT frame must show at least this much traversable ground to count for the Detection Rate.
constexpr double kMinGtFraction = 0.01;
// A frame's detection is correct when its own precision and recall reach these
// (docs/evaluation.md).
constexpr double kDetectPrecision = 0.9;
constexpr double kDetectRecall = 0.5;

void check_mask(const cv::Mat& m, const char* name, const cv::Mat& ref) {
  if (m.empty()) return;
  if (m.type() != CV_8UC1) {
    throw InputError(std::string(name) + " must be an 8-bit single-channel mask, got OpenCV type " +
                     std::to_string(m.type()));
  }
  if (m.size() != ref.size()) {
    std::ostringstream os;
    os << name << " is " << m.cols << "x" << m.rows << ", ground truth is " << ref.cols << "x"
       << ref.rows;
    throw InputError(os.str());
  }
}

double ratio(long num, long den, double if_empty) {
  return den > 0 ? static_cast<double>(num) / static_cast<double>(den) : if_empty;
}

}  // namespace

FrameScore score_frame(const cv::Mat& traversable, const cv::Mat& expanded, const cv::Mat& gt_mask,
                       const cv::Mat& depth, Status status) {
  FrameScore s;
  s.status = status;
  if (gt_mask.empty()) return s;
  if (gt_mask.type() != CV_8UC1) throw InputError("ground-truth mask must be 8-bit single-channel");
  check_mask(traversable, "traversable mask", gt_mask);
  check_mask(expanded, "expanded mask", gt_mask);
  if (!depth.empty()) {
    if (depth.type() != CV_32FC1) throw InputError("depth for scoring must be CV_32FC1 metres");
    if (depth.size() != gt_mask.size())
      throw InputError("depth for scoring differs in size from the ground truth");
  }

  long gt_px = 0;
  for (int v = 0; v < gt_mask.rows; ++v) {
    const std::uint8_t* g = gt_mask.ptr<std::uint8_t>(v);
    const std::uint8_t* t = traversable.empty() ? nullptr : traversable.ptr<std::uint8_t>(v);
    const std::uint8_t* e = expanded.empty() ? nullptr : expanded.ptr<std::uint8_t>(v);
    const float* d = depth.empty() ? nullptr : depth.ptr<float>(v);
    for (int u = 0; u < gt_mask.cols; ++u) {
      const bool is_gt = g[u] != 0;
      const bool is_t = t != nullptr && t[u] != 0;
      gt_px += is_gt;
      if (is_gt && is_t) ++s.tp;
      if (!is_gt && is_t) ++s.fp;
      if (is_gt && !is_t) ++s.fn;
      if (e != nullptr && e[u] != 0) {
        ++s.expanded;
        if (!is_gt) ++s.expanded_wrong;
      }
      if (d != nullptr && is_gt) {
        const bool has_depth = std::isfinite(d[u]) && d[u] > 0.f;
        if (has_depth) {
          ++s.gt_with_depth;
          s.tp_with_depth += is_t;
        } else {
          ++s.gt_without_depth;
          s.tp_without_depth += is_t;
        }
      }
    }
  }
  s.has_gt = static_cast<double>(gt_px) >= kMinGtFraction * static_cast<double>(gt_mask.total());
  s.detected = s.has_gt && status == Status::Ok && s.precision() >= kDetectPrecision &&
               s.recall() >= kDetectRecall;
  return s;
}

void ScoreSummary::add(const FrameScore& s) {
  ++frames;
  if (s.has_gt) ++gt_frames;
  if (s.detected) ++detected_frames;
  tp += s.tp;
  fp += s.fp;
  fn += s.fn;
  gt_with_depth += s.gt_with_depth;
  tp_with_depth += s.tp_with_depth;
  gt_without_depth += s.gt_without_depth;
  tp_without_depth += s.tp_without_depth;
  expanded += s.expanded;
  expanded_wrong += s.expanded_wrong;
}

double ScoreSummary::detection_rate() const { return ratio(detected_frames, gt_frames, 0.0); }
double ScoreSummary::expansion_error() const { return ratio(expanded_wrong, expanded, 0.0); }
double ScoreSummary::iou() const { return ratio(tp, tp + fp + fn, 0.0); }
double ScoreSummary::precision() const { return ratio(tp, tp + fp, 0.0); }
double ScoreSummary::recall() const { return ratio(tp, tp + fn, 0.0); }
double ScoreSummary::recall_with_depth() const { return ratio(tp_with_depth, gt_with_depth, 0.0); }
double ScoreSummary::recall_without_depth() const {
  return ratio(tp_without_depth, gt_without_depth, 0.0);
}

std::string ScoreSummary::to_json() const {
  std::ostringstream os;
  os.precision(6);
  os << "{\"frames\": " << frames << ", \"gt_frames\": " << gt_frames
     << ", \"detected_frames\": " << detected_frames << ", \"detection_rate\": " << detection_rate()
     << ", \"expansion_error\": " << expansion_error() << ", \"iou\": " << iou()
     << ", \"precision\": " << precision() << ", \"recall\": " << recall()
     << ", \"recall_with_depth\": " << recall_with_depth()
     << ", \"recall_without_depth\": " << recall_without_depth() << ", \"tp\": " << tp
     << ", \"fp\": " << fp << ", \"fn\": " << fn << ", \"gt_without_depth\": " << gt_without_depth
     << ", \"expanded\": " << expanded << ", \"expanded_wrong\": " << expanded_wrong << "}";
  return os.str();
}

namespace {

void check_scan(const VirtualScan& s, const char* name) {
  const std::size_t n = s.body.size();
  if (s.head.size() != n || s.dropoff.size() != n || s.unknown.size() != n) {
    std::ostringstream os;
    os << name << " scan has " << n << " body, " << s.head.size() << " head, " << s.dropoff.size()
       << " dropoff and " << s.unknown.size() << " unknown bins: they must be equal";
    throw InputError(os.str());
  }
  if (n > 0 && !(s.bin_deg > 0.f)) {
    throw InputError(std::string(name) + " scan has bin_deg = " + std::to_string(s.bin_deg) +
                     ": must be > 0");
  }
}

// `, "key": v` with NaN as null (the to_json of the scores).
void json_rate(std::ostringstream& os, const char* key, double v) {
  os << ", \"" << key << "\": ";
  if (std::isnan(v)) {
    os << "null";
  } else {
    os << v;
  }
}

double rate(long num, long den) {
  return den > 0 ? static_cast<double>(num) / static_cast<double>(den)
                 : std::numeric_limits<double>::quiet_NaN();
}

float tolerance(float t) { return std::max(kScanTolAbs, kScanTolRel * t); }

// A report nearer than the truth by more than the tolerance, within the kind's range.
bool false_near(float p, float t, float range) {
  if (!(p <= range)) return false;
  if (t == VirtualScan::kNone) return true;
  return p < t - tolerance(t);
}

}  // namespace

ScanScore score_scan(const VirtualScan& predicted, const VirtualScan& truth) {
  check_scan(predicted, "predicted");
  check_scan(truth, "ground-truth");
  if (truth.bins() == 0) throw InputError("ground-truth scan has no bins");
  ScanScore s;
  s.frames = 1;
  for (int i = 0; i < truth.bins(); ++i) {
    const int j = predicted.bin_of(truth.centre_deg(i));
    const auto ui = static_cast<std::size_t>(i);
    const bool unknown = j < 0 || predicted.unknown[static_cast<std::size_t>(j)] != 0;
    const float tb = truth.body[ui], th = truth.head[ui], td = truth.dropoff[ui];
    const float pb = unknown ? VirtualScan::kNone : predicted.body[static_cast<std::size_t>(j)];
    const float ph = unknown ? VirtualScan::kNone : predicted.head[static_cast<std::size_t>(j)];
    const float pd = unknown ? VirtualScan::kNone : predicted.dropoff[static_cast<std::size_t>(j)];
    if (tb <= kScanBodyRange) {
      ++s.body_bins;
      if (unknown) {
        ++s.body_unknown;
      } else if (pb > tb + tolerance(tb)) {
        ++s.body_farther;
      } else if (pb < tb - tolerance(tb)) {
        ++s.body_nearer;
      } else {
        ++s.body_within;
      }
    }
    if (th <= kScanHazardRange) {
      ++s.head_bins;
      if (unknown) {
        ++s.head_unknown;
      } else if (std::abs(ph - th) <= tolerance(th)) {
        ++s.head_detected;
      }
    }
    if (td <= kScanHazardRange) {
      ++s.dropoff_bins;
      if (unknown) {
        ++s.dropoff_unknown;
      } else if (std::abs(pd - td) <= tolerance(td)) {
        ++s.dropoff_detected;
      }
    }
    if (!unknown) {
      ++s.known_bins;
      const bool fb = false_near(pb, tb, kScanBodyRange);
      const bool fh = false_near(ph, th, kScanHazardRange);
      const bool fd = false_near(pd, td, kScanHazardRange);
      s.false_near_body += fb;
      s.false_near_head += fh;
      s.false_near_dropoff += fd;
      s.false_near_any += fb || fh || fd;
    }
  }
  return s;
}

void ScanScore::add(const ScanScore& o) {
  frames += o.frames;
  body_bins += o.body_bins;
  body_within += o.body_within;
  body_farther += o.body_farther;
  body_nearer += o.body_nearer;
  body_unknown += o.body_unknown;
  head_bins += o.head_bins;
  head_detected += o.head_detected;
  head_unknown += o.head_unknown;
  dropoff_bins += o.dropoff_bins;
  dropoff_detected += o.dropoff_detected;
  dropoff_unknown += o.dropoff_unknown;
  known_bins += o.known_bins;
  false_near_body += o.false_near_body;
  false_near_head += o.false_near_head;
  false_near_dropoff += o.false_near_dropoff;
  false_near_any += o.false_near_any;
}

double ScanScore::body_within_rate() const { return rate(body_within, body_bins); }
double ScanScore::body_farther_rate() const { return rate(body_farther, body_bins); }
double ScanScore::body_unknown_rate() const { return rate(body_unknown, body_bins); }
double ScanScore::head_detection_rate() const { return rate(head_detected, head_bins); }
double ScanScore::dropoff_detection_rate() const { return rate(dropoff_detected, dropoff_bins); }
double ScanScore::false_near_rate() const { return rate(false_near_any, known_bins); }

std::string ScanScore::to_json() const {
  std::ostringstream os;
  os.precision(6);
  const auto r = [&os](const char* key, double v) { json_rate(os, key, v); };
  os << "{\"frames\": " << frames << ", \"body_bins\": " << body_bins
     << ", \"body_within\": " << body_within << ", \"body_farther\": " << body_farther
     << ", \"body_nearer\": " << body_nearer << ", \"body_unknown\": " << body_unknown
     << ", \"head_bins\": " << head_bins << ", \"head_detected\": " << head_detected
     << ", \"head_unknown\": " << head_unknown << ", \"dropoff_bins\": " << dropoff_bins
     << ", \"dropoff_detected\": " << dropoff_detected
     << ", \"dropoff_unknown\": " << dropoff_unknown << ", \"known_bins\": " << known_bins
     << ", \"false_near_body\": " << false_near_body << ", \"false_near_head\": " << false_near_head
     << ", \"false_near_dropoff\": " << false_near_dropoff
     << ", \"false_near_any\": " << false_near_any;
  r("body_within_rate", body_within_rate());
  r("body_farther_rate", body_farther_rate());
  r("body_unknown_rate", body_unknown_rate());
  r("head_detection_rate", head_detection_rate());
  r("dropoff_detection_rate", dropoff_detection_rate());
  r("false_near_rate", false_near_rate());
  os << "}";
  return os.str();
}

void CueScore::add(const CueScore& s) {
  frames += s.frames;
  ok += s.ok;
  blocked += s.blocked;
  unknown += s.unknown;
  false_clear += s.false_clear;
}

double CueScore::false_clear_rate() const { return rate(false_clear, ok); }
double CueScore::unknown_rate() const { return rate(unknown, ok + blocked + unknown); }

std::string CueScore::to_json() const {
  std::ostringstream os;
  os.precision(6);
  const auto r = [&os](const char* key, double v) { json_rate(os, key, v); };
  os << "{\"frames\": " << frames << ", \"ok\": " << ok << ", \"blocked\": " << blocked
     << ", \"unknown\": " << unknown << ", \"false_clear\": " << false_clear;
  r("false_clear_rate", false_clear_rate());
  r("unknown_rate", unknown_rate());
  os << "}";
  return os.str();
}

CueScore score_cues(const std::vector<Cue>& cues, const VirtualScan& truth, float hfov_deg) {
  check_scan(truth, "ground-truth");
  if (truth.bins() == 0) throw InputError("ground-truth scan has no bins");
  if (!(hfov_deg > 0.f && hfov_deg < 180.f))
    throw InputError("score_cues: hfov_deg = " + std::to_string(hfov_deg) +
                     ": must be in (0, 180)");
  CueScore s;
  s.frames = 1;
  const int S = static_cast<int>(cues.size());
  const float w = S > 0 ? hfov_deg / static_cast<float>(S) : 0.f;
  for (int k = 0; k < S; ++k) {
    const Cue& c = cues[static_cast<std::size_t>(k)];
    if (c.state == CueState::Unknown) {
      ++s.unknown;
      continue;
    }
    if (c.state == CueState::Blocked) {
      ++s.blocked;
      continue;
    }
    ++s.ok;
    const float lo = -0.5f * hfov_deg + static_cast<float>(k) * w;
    const float limit =
        std::min(kScanBodyRange, c.length_m - std::max(kCueTolAbs, kCueTolRel * c.length_m));
    int inside = 0, near = 0;
    for (int i = 0; i < truth.bins(); ++i) {
      const float centre = truth.centre_deg(i);
      if (centre < lo || centre >= lo + w) continue;
      ++inside;
      const auto ui = static_cast<std::size_t>(i);
      near += std::min({truth.body[ui], truth.head[ui], truth.dropoff[ui]}) < limit ? 1 : 0;
    }
    s.false_clear += inside > 0 && 4 * near >= 3 * inside ? 1 : 0;
  }
  return s;
}

}  // namespace trav
