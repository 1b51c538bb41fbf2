// RunPipeline (run_pipeline.hpp): one fixed Pipeline, or a ScenarioPipeline when a selector runs.
#include "traversable/run_pipeline.hpp"

#include <utility>

#include "traversable/cue_sink.hpp"
#include "traversable/errors.hpp"
#include "traversable/stereo_matcher.hpp"

namespace trav {

CueSink::~CueSink() = default;

RunPipeline::RunPipeline(const Calibration& calib, Params params, LogSink* log)
    : calib_(calib), sectors_(params.base.sonify.sectors) {
  if (params.selects()) {
    ScenarioPipeline::Params sp;
    sp.base = std::move(params.base);
    sp.set_preset = params.auto_preset;
    sp.selector = params.selector;
    sp.matcher = params.matcher;
    if (!params.auto_mode && params.hints.mode.empty()) {
      throw ConfigError(
          "RunPipeline::Params: auto_preset without auto_mode needs hints.mode (the fixed mode: "
          "structure, structure+densify, stereo or dual)");
    }
    scenario_ = std::make_unique<ScenarioPipeline>(calib_, std::move(sp), params.hints, log);
  } else {
    if (!params.matcher.empty() && !from_string(params.matcher, params.base.matcher)) {
      throw ConfigError("RunPipeline::Params::matcher = \"" + params.matcher +
                        "\": must be elas or sgbm");
    }
    fixed_ = std::make_unique<Pipeline>(calib_, params.base, log);
  }
}

RunPipeline::~RunPipeline() = default;

const Pipeline::FrameResult& RunPipeline::process(const FrameSet& frame) {
  return scenario_ ? scenario_->process(frame) : fixed_->process(frame);
}

const ScenarioSelector::Result* RunPipeline::scenario() const {
  return scenario_ ? &scenario_->scenario() : nullptr;
}

const Pipeline::Params& RunPipeline::params() const {
  return scenario_ ? scenario_->pipeline_params() : fixed_->params();
}

}  // namespace trav
