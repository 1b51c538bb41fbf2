#pragma once
/// \file scenario_pipeline.hpp
/// The pipeline with automatic scenario selection (`--preset auto`, `--mode auto`): every frame
/// goes through the ScenarioSelector first, then through the Pipeline built for the decision
/// (Params::indoor()/outdoor() unless a params.yaml fixed them, the mode and the matcher preset of
/// Table II). A Pipeline is built the first time its scenario is chosen and kept (at most one per
/// distinct scenario, so switching back and forth allocates nothing after each has run once); on
/// a switch the one taking over is reset, so no attitude filter, previous plane or cue smoothing
/// from before is carried into a different sensor setup.

#include <memory>
#include <string>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/log.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/scenario_selector.hpp"
#include "traversable/types.hpp"

namespace trav {

class TRAV_EXPORT ScenarioPipeline {
 public:
  struct Params {
    /// The base the decision is applied to (a params.yaml's, or a preset's).
    Pipeline::Params base = Pipeline::Params::indoor();
    /// true (--preset auto): the environment picks Params::indoor() or outdoor() as the base;
    /// false: `base` is kept and only the mode and matcher preset follow the decision.
    bool set_preset = true;
    ScenarioSelector::Params selector;
    /// Non-empty ("elas" | "sgbm"): the matcher of every scenario (--matcher).
    std::string matcher;
    /// Every problem, each labelled with its field: "ScenarioPipeline::Params::matcher = ...",
    /// "ScenarioPipeline::Params::selector.<field> = ...", "ScenarioPipeline::Params::base.<key>
    /// = ..." (the base's params.yaml keys, as Pipeline::Params::validate() words them). Empty
    /// when valid.
    std::vector<std::string> validate() const;
  };

  /// Throws ConfigError listing every problem of validate() (and, after that, when the base does
  /// not fit the calibration).
  ScenarioPipeline(const Calibration& calib, Params params, ScenarioSelector::Hints hints,
                   LogSink* log = nullptr);

  /// Selects, then processes the frame with the pipeline of the decision. The references stay
  /// valid until the next call.
  const Pipeline::FrameResult& process(const FrameSet& frame);
  /// The decision of the last processed frame.
  const ScenarioSelector::Result& scenario() const { return selected_; }
  /// The parameters the last frame was processed with.
  const Pipeline::Params& pipeline_params() const;
  /// Forgets the selector's state and every pipeline's.
  void reset();

 private:
  Pipeline& pipeline_for(const Scenario& s);

  Calibration calib_;
  Params params_;
  ScenarioSelector::Hints hints_;
  LogSink* log_;
  ScenarioSelector selector_;
  ScenarioSelector::State state_;
  ScenarioSelector::Result selected_;
  struct Entry {
    Scenario scenario;
    Pipeline::Params params;
    std::unique_ptr<Pipeline> pipeline;
  };
  std::vector<Entry> pipelines_;
  int current_ = -1;
};

}  // namespace trav
