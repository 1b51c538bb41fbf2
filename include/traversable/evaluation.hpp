#pragma once
/// \file evaluation.hpp
/// Scoring traversable masks and virtual scans against ground truth (docs/evaluation.md defines
/// every metric).
///
/// Per frame, with GT mask G (255 = traversable), output T, its expanded part E (T minus the
/// preliminary RANSAC ground) and the sensor depth D:
///  - pixel counts TP = |T and G|, FP = |T and not G|, FN = |G and not T|;
///  - recall split by whether the GT pixel has valid sensor depth (the expansion's job is the
///    pixels without depth).
/// Over a sequence (pooled pixel counts):
///  - Detection Rate (DR): fraction of frames with a GT traversable area (>= 1 % of the image)
///  whose
///    detection is correct: status Ok, pixel precision >= 0.9 and recall >= 0.5 in that frame;
///  - Expansion Error (EE): expanded pixels that are not GT traversable / all expanded pixels;
///  - IoU = TP / (TP + FP + FN), precision = TP / (TP + FP), recall = TP / (TP + FN).

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "traversable/direction_sonifier.hpp"
#include "traversable/export.hpp"
#include "traversable/hazards.hpp"
#include "traversable/types.hpp"

namespace trav {

struct FrameScore {
  bool has_gt = false;    ///< the frame has a GT mask with >= 1 % traversable pixels
  bool detected = false;  ///< counted as a correct detection for DR
  Status status = Status::NotReady;
  long tp = 0, fp = 0, fn = 0;
  long gt_with_depth = 0, tp_with_depth = 0;
  long gt_without_depth = 0, tp_without_depth = 0;
  long expanded = 0, expanded_wrong = 0;
  double precision() const { return tp + fp > 0 ? double(tp) / double(tp + fp) : 1.0; }
  double recall() const { return tp + fn > 0 ? double(tp) / double(tp + fn) : 1.0; }
  double iou() const { return tp + fp + fn > 0 ? double(tp) / double(tp + fp + fn) : 1.0; }
};

/// Scores one frame. `expanded` and `depth` may be empty (then EE / the depth split are not
/// counted). Throws InputError when the non-empty images differ in size or type.
TRAV_EXPORT FrameScore score_frame(const cv::Mat& traversable, const cv::Mat& expanded,
                                   const cv::Mat& gt_mask, const cv::Mat& depth, Status status);

/// Accumulates FrameScores over a sequence.
struct TRAV_EXPORT ScoreSummary {
  long frames = 0, gt_frames = 0, detected_frames = 0;
  long tp = 0, fp = 0, fn = 0;
  long gt_with_depth = 0, tp_with_depth = 0, gt_without_depth = 0, tp_without_depth = 0;
  long expanded = 0, expanded_wrong = 0;

  void add(const FrameScore& s);
  double detection_rate() const;
  double expansion_error() const;
  double iou() const;
  double precision() const;
  double recall() const;
  double recall_with_depth() const;
  double recall_without_depth() const;
  /// One JSON object with every figure ({"frames": ..., "detection_rate": ...}).
  std::string to_json() const;
};

/// Scoring a predicted virtual scan against the simulator's ground-truth scan (docs/evaluation.md,
/// "Virtual scan"). Each truth bin i is compared with the predicted bin holding the truth bin's
/// centre bearing (a predicted scan with another layout is fine; a truth bin no predicted bin
/// covers counts as predicted unknown). tol(t) = max(kScanTolAbs, kScanTolRel * t).
///  - body, over bins with truth body t <= kScanBodyRange: within = the prediction is known and
///    |p - t| <= tol(t); farther = known and p > t + tol(t) (kNone counts as farther: the dangerous
///    error); nearer = known and p < t - tol(t); unknown = marked unknown.
///  - head and dropoff, over bins with truth t <= kScanHazardRange: detected = known and
///    |p - t| <= tol(t); unknown = marked unknown.
///  - false near, over every truth bin whose prediction is known: per kind, the prediction p is
///    within that kind's range (body kScanBodyRange, head/dropoff kScanHazardRange) and
///    p < t - tol(t) (with t = kNone: any such report); "any" = at least one kind is.
/// Rates are over sums of bins pooled over the frames; NaN (null in JSON) when nothing was judged.
constexpr float kScanBodyRange = 4.f;    ///< m, body bins judged when the truth is this near
constexpr float kScanHazardRange = 3.f;  ///< m, head / dropoff bins judged when this near
constexpr float kScanTolAbs = 0.15f;     ///< m
constexpr float kScanTolRel = 0.10f;     ///< of the true distance

struct TRAV_EXPORT ScanScore {
  long frames = 0;
  long body_bins = 0, body_within = 0, body_farther = 0, body_nearer = 0, body_unknown = 0;
  long head_bins = 0, head_detected = 0, head_unknown = 0;
  long dropoff_bins = 0, dropoff_detected = 0, dropoff_unknown = 0;
  long known_bins = 0;  ///< truth bins whose prediction is known (the false-near denominator)
  long false_near_body = 0, false_near_head = 0, false_near_dropoff = 0, false_near_any = 0;

  void add(const ScanScore& s);           ///< pools another frame's (or sequence's) counts
  double body_within_rate() const;        ///< body_within / body_bins (target >= 0.90)
  double body_farther_rate() const;       ///< body_farther / body_bins (target <= 0.02)
  double body_unknown_rate() const;       ///< body_unknown / body_bins
  double head_detection_rate() const;     ///< head_detected / head_bins (target >= 0.85)
  double dropoff_detection_rate() const;  ///< dropoff_detected / dropoff_bins (target >= 0.85)
  double false_near_rate() const;         ///< false_near_any / known_bins (target <= 0.05)
  /// One JSON object with every count and rate (NaN rates as null).
  std::string to_json() const;
};

/// Scores one frame's predicted scan against its truth. Throws InputError when either scan's
/// vectors differ in length, its bin width is not > 0, or the truth has no bins.
TRAV_EXPORT ScanScore score_scan(const VirtualScan& predicted, const VirtualScan& truth);

/// The direction cues against a ground-truth scan (docs/evaluation.md, "Direction cues"). An Ok
/// cue says its sector's ground is clear to length_m L; it is a **false clear** when at least
/// three quarters of the truth bins whose centre lies in its sector (S equal sectors over
/// [-hfov/2, hfov/2], as DirectionSonifier's) hold a body, overhang or drop-off edge nearer than
/// min(L - max(kCueTolAbs, kCueTolRel L), kScanBodyRange): no walker-wide way is left through the
/// rest (a quarter of a 12.7 deg sector is 0.06 m per metre of range).
constexpr float kCueTolAbs = 0.3f;   ///< m: the cue's range bin (0.25 m) and the truth's own
constexpr float kCueTolRel = 0.10f;  ///< of the cue's length

struct TRAV_EXPORT CueScore {
  long frames = 0;
  long ok = 0, blocked = 0, unknown = 0;  ///< cue-frames by state
  long false_clear = 0;                   ///< Ok cue-frames that are false clears
  void add(const CueScore& s);
  double false_clear_rate() const;  ///< false_clear / ok; NaN when no cue was Ok
  double unknown_rate() const;      ///< unknown / all cue-frames; NaN when none
  /// One JSON object with every count and rate (NaN rates as null).
  std::string to_json() const;
};

/// Scores one frame's cues against its truth scan. Throws InputError when the truth has no bins
/// or its bin width is not > 0, or hfov_deg is not in (0, 180).
TRAV_EXPORT CueScore score_cues(const std::vector<Cue>& cues, const VirtualScan& truth,
                                float hfov_deg);

}  // namespace trav
