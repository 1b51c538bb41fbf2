#pragma once
/// \file run_pipeline.hpp
/// The pipeline a run processes its frames with: either one fixed trav::Pipeline, or a
/// trav::ScenarioPipeline whose ScenarioSelector decides per frame (`--preset auto`, `--mode auto`;
/// issue 11 §3) -- the same object offline (RunLoop over a FrameSetSource) and live (LiveRunner's
/// pipeline thread), so the decision, its hysteresis (ScenarioSelector::Params::
/// min_switch_interval_s, 3 s by default: at most one switch in that time) and the "scenario" key
/// of frames.jsonl are the same in both.
#include <memory>
#include <string>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/log.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/scenario_pipeline.hpp"
#include "traversable/scenario_selector.hpp"
#include "traversable/types.hpp"

namespace trav {

class TRAV_EXPORT RunPipeline {
 public:
  struct Params {
    /// A params.yaml's parameters or a preset's (Pipeline::Params::indoor()/outdoor()), the mode
    /// already set unless the selector chooses it.
    Pipeline::Params base = Pipeline::Params::indoor();
    /// The ScenarioSelector picks the preset (indoor()/outdoor()) from the data (--preset auto
    /// without a params.yaml).
    bool auto_preset = false;
    /// The ScenarioSelector picks the mode and the matcher preset (--mode auto); without it and
    /// with auto_preset the mode is hints.mode, which must then be set (the fixed mode).
    bool auto_mode = false;
    /// What is fixed without looking (rig.environment, stereo.kind, an explicit --preset/--mode).
    ScenarioSelector::Hints hints;
    ScenarioSelector::Params selector;
    /// Non-empty ("elas" | "sgbm"): the matcher of every scenario.
    std::string matcher;
    /// True when a ScenarioSelector runs (auto_preset or auto_mode).
    bool selects() const { return auto_preset || auto_mode; }
  };

  /// Throws ConfigError for invalid parameters (the base, the selector's, the matcher name).
  RunPipeline(const Calibration& calib, Params params, LogSink* log = nullptr);
  ~RunPipeline();
  RunPipeline(const RunPipeline&) = delete;
  RunPipeline& operator=(const RunPipeline&) = delete;

  /// Processes one frame (selecting first when a selector runs). The reference stays valid until
  /// the next call.
  const Pipeline::FrameResult& process(const FrameSet& frame);
  /// The decision of the last processed frame; nullptr without a selector.
  const ScenarioSelector::Result* scenario() const;
  /// The parameters the last frame was processed with (before the first: the base).
  const Pipeline::Params& params() const;
  const Calibration& calibration() const { return calib_; }
  /// Cue sectors of every frame's result (sonify.sectors of the base: no scenario changes it).
  int sectors() const { return sectors_; }

 private:
  Calibration calib_;
  int sectors_ = 0;
  std::unique_ptr<Pipeline> fixed_;
  std::unique_ptr<ScenarioPipeline> scenario_;
};

}  // namespace trav
