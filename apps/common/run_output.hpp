#pragma once
// Output of trav-run (DESIGN.md "Files the project reads and writes"): DIR/masks/<stamp>.png,
// DIR/frames.jsonl, optional DIR/overlay/<stamp>.png, DIR/summary.json.
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "traversable/evaluation.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/types.hpp"

namespace trav::app {

/// Per-frame record as one JSON object, keys in the documented order.
/// `sync_ms` is the time the source took to deliver the frame (the pipeline does not see it).
nlohmann::ordered_json frame_record(const std::string& stamp, const Pipeline::FrameResult& r,
                                    double sync_ms);

/// Colour image with preliminary ground (green), expanded area (cyan), the cues and the status
/// drawn.
void draw_overlay(const cv::Mat& color, const Pipeline::FrameResult& r, const CameraIntrinsics& K,
                  cv::Mat& out);

/// A file name for a frame: the stamp string exactly as the source gave it when it is a safe file
/// name, else "frame_<index>".
std::string frame_file_stem(const FrameSet& f);

/// "" if a run writing into `out_dir` (params.yaml, frames.jsonl, summary.json, masks/, overlay/)
/// and to `wav_path` / `record_dir` overwrites none of the files it reads (`inputs`: --config,
/// --calib; empty entries and preset names are skipped); else why, naming the option.
std::string overwrite_problem(const std::string& out_dir, const std::vector<std::string>& inputs,
                              const std::string& wav_path, const std::string& record_dir);

class RunWriter {
 public:
  /// Creates DIR, DIR/masks (and DIR/overlay). Throws InputError when DIR cannot be
  /// created/written. With `dump_depth` also DIR/depth/<stem>.png (uint16 mm, registered to colour,
  /// 0 = none) and DIR/depth_source/<stem>.png (8-bit: 0 none, 1 sensor, 2 stereo, 3 filled),
  /// DESIGN.md.
  RunWriter(const std::string& dir, bool overlay, bool dump_depth = false);
  /// The "scenario" object (trav::to_json of the ScenarioSelector's decision) of the next frames'
  /// lines; empty = no "scenario" key.
  void set_scenario(std::string json) { scenario_json_ = std::move(json); }
  void write(const FrameSet& frame, const Pipeline::FrameResult& r, const CameraIntrinsics& K,
             double sync_ms);
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  bool overlay_;
  bool dump_depth_ = false;
  std::string scenario_json_;
  cv::Mat depth_mm_, depth_src_;
  std::ofstream jsonl_;
  cv::Mat overlay_img_;
  std::vector<int> png_params_;
};

/// Collects per-stage timings and statuses for the end-of-run summary.
class RunStats {
 public:
  void add(const Pipeline::FrameResult& r, double sync_ms);
  nlohmann::ordered_json to_json(double wall_s) const;
  std::string to_text(double wall_s) const;
  long frames() const { return frames_; }
  long ok_frames() const;

 private:
  long frames_ = 0;
  std::map<std::string, long> statuses_;
  std::map<std::string, std::vector<double>> ms_;
};

/// What every run writes and counts per processed frame, offline and live alike (one place, so a
/// per-frame output added here reaches both): with a folder, DIR/params.yaml at construction, then
/// per frame a frames.jsonl line, masks/<stem>.png (and overlay/<stem>.png), and at the end
/// summary.json; always the run statistics and the ground-truth scores when frames carry truth.
/// add() is called from one thread at a time (the offline loop, or LiveRunner's pipeline thread).
class RunOutputs {
 public:
  /// `dir` empty: nothing is written, only counted. Throws InputError when DIR cannot be written.
  /// `dump_depth`: also DIR/depth/ and DIR/depth_source/ per frame (RunWriter).
  RunOutputs(const std::string& dir, bool overlay, const CameraIntrinsics& K,
             const Pipeline::Params& params, bool dump_depth = false);
  /// The ScenarioSelector's decision (trav::to_json) for the next frames' "scenario" key and the
  /// summary; `switched` counts a switch.
  void set_scenario(const std::string& json, bool switched);
  /// Rewrites DIR/params.yaml (a scenario run: the parameters of the last frame's scenario).
  void save_params(const Pipeline::Params& params) const;
  /// `sync_ms`: the time the source took to deliver the frame (0 live: the sync runs on its own
  /// thread, capture-to-result latency is in LiveRunner's report).
  void add(const FrameSet& frame, const Pipeline::FrameResult& r, double sync_ms);
  /// DIR/summary.json: the source, the run statistics, and the evaluations when there was truth.
  void write_summary(const std::string& source, double wall_s) const;
  /// The "ground truth: ..." and "scan vs truth: ..." lines (each ending in a newline) for the
  /// frames that had truth; empty when none had.
  std::string truth_text() const;
  const RunStats& stats() const { return stats_; }
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  CameraIntrinsics K_;
  std::unique_ptr<RunWriter> writer_;
  RunStats stats_;
  ScoreSummary scores_;
  bool have_gt_ = false;
  ScanScore scan_scores_;  // issue 10's scan figures, when the source has a true scan
  bool have_gt_scan_ = false;
  std::string scenario_json_;  // the last decision; empty without a ScenarioSelector
  int scenario_switches_ = 0;
};

}  // namespace trav::app
