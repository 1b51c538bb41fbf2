#include "traversable/scenario_pipeline.hpp"

#include <utility>

#include "problems.hpp"
#include "traversable/errors.hpp"
#include "traversable/stereo_matcher.hpp"

namespace trav {

namespace {

ScenarioPipeline::Params checked(ScenarioPipeline::Params p) {
  throw_if_problems("ScenarioPipeline", p.validate());
  return p;
}

}  // namespace

std::vector<std::string> ScenarioPipeline::Params::validate() const {
  using detail::append_section;
  std::vector<std::string> pr;
  StereoKind kind{};
  if (!matcher.empty() && !from_string(matcher, kind)) {
    pr.push_back("ScenarioPipeline::Params::matcher = \"" + matcher + "\": must be elas or sgbm");
  }
  append_section(pr, selector.validate(),
                 "ScenarioSelector::Params::", "ScenarioPipeline::Params::selector");
  // Pipeline::Params words its problems with params.yaml keys ("ransac.iterations = ..."): all
  // of each message follows the "base." prefix.
  append_section(pr, base.validate(), "", "ScenarioPipeline::Params::base");
  return pr;
}

ScenarioPipeline::ScenarioPipeline(const Calibration& calib, Params params,
                                   ScenarioSelector::Hints hints, LogSink* log)
    : calib_(calib),
      params_(checked(std::move(params))),
      hints_(std::move(hints)),
      log_(log),
      selector_(params_.selector) {
  // Every scenario's pipeline is checked here, not at its first frame: a base that does not fit
  // the calibration fails at once.
  Pipeline check(calib_, params_.base, log_);
  (void)check;
  pipelines_.reserve(8);
}

Pipeline& ScenarioPipeline::pipeline_for(const Scenario& s) {
  for (std::size_t i = 0; i < pipelines_.size(); ++i) {
    if (pipelines_[i].scenario.same_pipeline(s)) {
      if (static_cast<int>(i) != current_) pipelines_[i].pipeline->reset();
      current_ = static_cast<int>(i);
      return *pipelines_[i].pipeline;
    }
  }
  Entry e;
  e.scenario = s;
  e.params = params_.base;
  apply_scenario(s, params_.set_preset, e.params);
  if (!params_.matcher.empty())
    from_string(params_.matcher, e.params.matcher);  // checked in the constructor
  e.pipeline = std::make_unique<Pipeline>(calib_, e.params, log_);
  log_to(log_, LogLevel::Info, "ScenarioPipeline",
         std::string("built the ") + to_string(s.env) + " " + s.mode + " pipeline");
  pipelines_.push_back(std::move(e));
  current_ = static_cast<int>(pipelines_.size()) - 1;
  return *pipelines_.back().pipeline;
}

const Pipeline::FrameResult& ScenarioPipeline::process(const FrameSet& frame) {
  selector_(frame, hints_, state_, selected_);
  if (selected_.switched) {
    log_to(log_, LogLevel::Info, "ScenarioPipeline",
           "frame " + std::to_string(frame.index) + ": " + selected_.why);
  }
  return pipeline_for(selected_.scenario).process(frame);
}

const Pipeline::Params& ScenarioPipeline::pipeline_params() const {
  return current_ >= 0 ? pipelines_[static_cast<std::size_t>(current_)].params : params_.base;
}

void ScenarioPipeline::reset() {
  state_.reset();
  for (Entry& e : pipelines_) e.pipeline->reset();
}

}  // namespace trav
