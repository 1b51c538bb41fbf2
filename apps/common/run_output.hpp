#pragma once
// Output of trav-run (DESIGN.md "Files the project reads and writes"): DIR/masks/<stamp>.png,
// DIR/frames.jsonl, optional DIR/overlay/<stamp>.png, DIR/summary.json.
#include <fstream>
#include <map>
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
nlohmann::ordered_json frame_record(const std::string& stamp, const Pipeline::FrameResult& r, double sync_ms);

/// Colour image with preliminary ground (green), expanded area (cyan), the cues and the status drawn.
void draw_overlay(const cv::Mat& color, const Pipeline::FrameResult& r, const CameraIntrinsics& K, cv::Mat& out);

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
  /// Creates DIR, DIR/masks (and DIR/overlay). Throws InputError when DIR cannot be created/written.
  /// With `dump_depth` also DIR/depth/<stem>.png (uint16 mm, registered to colour, 0 = none) and
  /// DIR/depth_source/<stem>.png (8-bit: 0 none, 1 sensor, 2 stereo, 3 filled), DESIGN.md.
  RunWriter(const std::string& dir, bool overlay, bool dump_depth = false);
  /// The "scenario" object (trav::to_json of the ScenarioSelector's decision) of the next frames'
  /// lines; empty = no "scenario" key.
  void set_scenario(std::string json) { scenario_json_ = std::move(json); }
  void write(const FrameSet& frame, const Pipeline::FrameResult& r, const CameraIntrinsics& K, double sync_ms);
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

}  // namespace trav::app
