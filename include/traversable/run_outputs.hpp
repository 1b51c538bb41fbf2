#pragma once
/// \file run_outputs.hpp
/// What a run writes and counts per processed frame, offline and live alike (DESIGN.md "Files the
/// project reads and writes" and "Contracts for what comes after the ground"): with a folder DIR,
/// DIR/params.yaml at construction, then per frame one DIR/frames.jsonl line (keys in the
/// documented order, "scenario" last when a ScenarioSelector decided), DIR/masks/<stem>.png, and
/// when asked DIR/overlay/<stem>.png, DIR/depth/<stem>.png and DIR/depth_source/<stem>.png; at the
/// end DIR/summary.json. Always the run statistics and, for frames that carry truth, the scores.
///
/// trav::RunLoop (run_loop.hpp) feeds it from the loop that processed the frame (the offline loop,
/// or LiveRunner's pipeline thread); a firmware build without a folder only counts.
///
/// Allocation: the image buffers (overlay, depth dump) and the PNG parameters are kept between
/// frames; the JSON line of a frame is built per frame (it goes to a file, never to the wearer).
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "traversable/evaluation.hpp"
#include "traversable/export.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/types.hpp"

namespace trav {

/// Colour image with preliminary ground (green), expanded area (cyan), obstacles, the virtual scan,
/// the cues and the status drawn (DIR/overlay/). `out` is reused.
TRAV_EXPORT void draw_overlay(const cv::Mat& color, const Pipeline::FrameResult& r,
                              const CameraIntrinsics& K, cv::Mat& out);

/// A file name for a frame: the stamp string exactly as the source gave it when it is a safe file
/// name, else "frame_<index>".
TRAV_EXPORT std::string frame_file_stem(const FrameSet& f);

/// "" if a run writing into `out_dir` (params.yaml, frames.jsonl, summary.json, masks/, overlay/)
/// and to `wav_path` / `record_dir` overwrites none of the files it reads (`inputs`: --config,
/// --calib; empty entries and preset names are skipped); else why, naming the option.
TRAV_EXPORT std::string overwrite_problem(const std::string& out_dir,
                                          const std::vector<std::string>& inputs,
                                          const std::string& wav_path,
                                          const std::string& record_dir);

/// Per-stage timings and statuses of a run, for the end-of-run summary.
class TRAV_EXPORT RunStats {
 public:
  /// `sync_ms`: the time the source took to deliver the frame (0 live).
  void add(const Pipeline::FrameResult& r, double sync_ms);
  /// The summary's "run" object: frames, wall_s, fps, median_ms per stage, statuses (JSON text).
  std::string to_json(double wall_s) const;
  /// Three lines: frames / wall / fps, median ms per stage, statuses.
  std::string to_text(double wall_s) const;
  long frames() const { return frames_; }
  long ok_frames() const;

 private:
  long frames_ = 0;
  std::map<std::string, long> statuses_;
  std::map<std::string, std::vector<double>> ms_;
};

class TRAV_EXPORT RunOutputs {
 public:
  struct Params {
    /// Output folder; empty: nothing is written, only counted.
    std::string dir;
    bool overlay = false;     ///< also DIR/overlay/<stem>.png
    bool dump_depth = false;  ///< also DIR/depth/ (uint16 mm) and DIR/depth_source/ (0..3)
  };
  /// Creates DIR, DIR/masks (and the optional folders) and writes DIR/params.yaml. Throws
  /// InputError when DIR cannot be created or written.
  RunOutputs(const Params& params, const CameraIntrinsics& K, const Pipeline::Params& pipeline);
  ~RunOutputs();
  RunOutputs(const RunOutputs&) = delete;
  RunOutputs& operator=(const RunOutputs&) = delete;

  /// The ScenarioSelector's decision (trav::to_json of it) for the next frames' "scenario" key and
  /// the summary; `switched` counts a switch. Never called: no "scenario" key.
  void set_scenario(const std::string& json, bool switched);
  /// Rewrites DIR/params.yaml (a scenario run: the parameters of the last frame's scenario).
  void save_params(const Pipeline::Params& params) const;
  /// One processed frame. Throws InputError when a file cannot be written (disk full). Called from
  /// one thread at a time.
  void add(const FrameSet& frame, const Pipeline::FrameResult& r, double sync_ms);
  /// DIR/summary.json: the source, the run statistics, the evaluations when there was truth, the
  /// last scenario and its switch count. Nothing without a folder.
  void write_summary(const std::string& source, double wall_s) const;
  /// The "ground truth: ...", "scan vs truth: ..." and "cues vs truth: ..." lines (each ending in
  /// a newline) for the frames that had truth; empty when none had.
  std::string truth_text() const;
  const RunStats& stats() const { return stats_; }
  const std::string& dir() const { return dir_; }
  int scenario_switches() const { return scenario_switches_; }

 private:
  class Writer;
  std::string dir_;
  CameraIntrinsics K_;
  std::unique_ptr<Writer> writer_;
  RunStats stats_;
  ScoreSummary scores_;
  bool have_gt_ = false;
  ScanScore scan_scores_;  // issue 10's scan figures, when the source has a true scan
  CueScore cue_scores_;    // the cues against the same truth
  bool have_gt_scan_ = false;
  std::string scenario_json_;  // the last decision; empty without a ScenarioSelector
  int scenario_switches_ = 0;
};

}  // namespace trav
