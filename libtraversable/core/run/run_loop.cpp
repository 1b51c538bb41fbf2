// RunLoop (run_loop.hpp): the one loop of offline and live runs -- outputs, recording and audio
// each in one place, the frame processing through one RunPipeline.
#include "traversable/run_loop.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <thread>
#include <utility>

#include "io/sequence.hpp"
#include "traversable/errors.hpp"
#include "traversable/recording.hpp"
#include "traversable/scenario_selector.hpp"

namespace trav {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

}  // namespace

std::vector<std::string> RunLoop::Params::validate() const {
  std::vector<std::string> p;
  if (!(std::isfinite(seconds) && seconds >= 0.0 && seconds <= 1e7)) {
    std::ostringstream os;
    os << "RunLoop::Params::seconds = " << seconds << ": must be in [0, 1e7] (0 = no limit)";
    p.push_back(os.str());
  }
  for (std::string& q : live.validate()) p.push_back(std::move(q));
  return p;
}

RunLoop::RunLoop(Params params, RunPipeline& pipeline, CueSink* audio, LogSink* log)
    : params_(std::move(params)),
      pipeline_(pipeline),
      audio_(audio),
      log_(log),
      announcer_(pipeline.params().announce) {
  throw_if_problems("RunLoop", params_.validate());
  outputs_ = std::make_unique<RunOutputs>(params_.outputs, pipeline_.calibration().color,
                                          pipeline_.params());
  scenario_json_.reserve(512);
}

RunLoop::~RunLoop() = default;

void RunLoop::output(const FrameSet& frame, const Pipeline::FrameResult& r, double sync_ms) {
  const ScenarioSelector::Result* sc = pipeline_.scenario();
  // Without a folder only the switches are counted: no JSON per frame (a firmware's live path
  // allocates nothing for it after warm-up; a switch builds a Pipeline anyway).
  if (sc != nullptr && (!outputs_->dir().empty() || sc->switched)) {
    scenario_json_ = to_json(sc->scenario, sc->why);
    outputs_->set_scenario(scenario_json_, sc->switched);
  }
  outputs_->add(frame, r, sync_ms);
}

bool RunLoop::announce(const FrameSet& frame, const Pipeline::FrameResult& r,
                       std::atomic<bool>* door_request) {
  // A scenario switch builds a new Pipeline, whose door ids start again at 1.
  const ScenarioSelector::Result* sc = pipeline_.scenario();
  if (sc != nullptr && sc->switched) announce_state_.reset();
  DoorAnnouncer::Input in;
  in.stamp = frame.stamp;
  in.status = r.status;
  in.doors = &r.doors;
  in.encodable = &r.encodable;
  in.cues = &r.cues;
  in.requested = door_request != nullptr && door_request->exchange(false);
  const DoorAnnouncer::Result a = announcer_(in, announce_state_);
  if (!a.announce()) return false;
  if (audio_ != nullptr) audio_->announce_door(a.door);
  return true;
}

void RunLoop::finish(const std::string& source, double wall_s) {
  // A scenario run's effective parameters are those of the last frame's scenario; frames.jsonl
  // says which scenario each frame had.
  if (pipeline_.scenario() != nullptr) outputs_->save_params(pipeline_.params());
  outputs_->write_summary(source, wall_s);
}

RunLoop::Result RunLoop::run(FrameSetSource& src, const Hooks& hooks) {
  // The recording: every frame read, on this thread. A frame the source could not read is listed
  // in DIR/dropped.txt with its reason, as the live recorder lists what it could not record (the
  // same file, so nothing read is lost silently and both recordings have the same files).
  std::unique_ptr<RecordingWriter> recorder;
  std::ofstream dropped;
  if (!params_.record_dir.empty()) {
    recorder = std::make_unique<RecordingWriter>(params_.record_dir, src.calibration());
    const std::string path = (std::filesystem::path(params_.record_dir) / "dropped.txt").string();
    dropped.open(path, std::ios::out | std::ios::trunc);
    dropped << "# frames read but NOT recorded: frame_error (the source could not read the frame)\n"
               "# timestamp reason; no lines below = no frame was lost\n";
    dropped.flush();
    if (!dropped) throw InputError("recording " + params_.record_dir + ": cannot create " + path);
  }
  std::optional<std::size_t> total = src.size();
  if (params_.max_frames > 0 && (!total || *total > params_.max_frames)) total = params_.max_frames;
  if (audio_ != nullptr) audio_->start();

  // --realtime: frame k is processed no earlier than its stamp's offset from the first frame.
  bool paced = false;
  Timestamp first_stamp = 0;
  Clock::time_point first_wall{};
  Timestamp last_audio_stamp = 0;
  FrameSet frame;
  Result res;
  const auto t_run = Clock::now();
  while (!total || res.frames < *total) {
    const auto t0 = Clock::now();
    const FrameSetSource::Grab g = src.grab(frame);
    const double sync_ms = 1e3 * seconds_since(t0);
    if (g == FrameSetSource::Grab::End) break;
    if (params_.realtime && g == FrameSetSource::Grab::Ok) {
      if (!paced) {
        paced = true;
        first_stamp = frame.stamp;
        first_wall = Clock::now();
      }
      std::this_thread::sleep_until(first_wall +
                                    std::chrono::nanoseconds(frame.stamp - first_stamp));
    }
    if (g == FrameSetSource::Grab::FrameError) {
      log_to(log_, LogLevel::Warn, "trav-run",
             "frame " + std::to_string(frame.index) + " (" + frame.stamp_str + "): " + frame.error);
      if (frame.error.empty()) frame.error = "frame could not be read";
      if (recorder) {
        dropped << io::format_stamp(frame.stamp) << " frame_error\n";
        dropped.flush();
        if (!dropped)
          throw InputError("recording " + params_.record_dir + ": dropped.txt: write failed");
      }
    } else if (recorder) {
      recorder->write(frame);
    }
    const Pipeline::FrameResult& r = pipeline_.process(frame);
    output(frame, r, sync_ms);
    if (audio_ != nullptr) {
      // No data (the frame could not be read) sounds different from unknown (read, but not
      // judgeable: an IMU stall gives Unknown cues, as in the live path; docs/live_run.md).
      audio_->update(r.cues, r.status == Status::BadFrame);
      audio_->update_hazards(r.obstacles);  // overhangs and drop-offs (none unless the frame is Ok)
    }
    if (announce(frame, r, hooks.door_request)) ++res.doors_announced;
    if (audio_ != nullptr) {
      // The audio timeline follows the frame stamps, so a recording sounds as it happened.
      const double dt = last_audio_stamp == 0 || frame.stamp <= last_audio_stamp
                            ? 1.0 / 30.0
                            : std::min(0.5, to_seconds(frame.stamp - last_audio_stamp));
      last_audio_stamp = frame.stamp;
      audio_->advance(dt);
    }
    ++res.frames;
    if (hooks.progress) hooks.progress(res.frames, total);
  }
  if (recorder) recorder->close();
  if (audio_ != nullptr) audio_->stop();
  res.wall_s = seconds_since(t_run);
  finish(src.describe(), res.wall_s);
  return res;
}

RunLoop::Result RunLoop::run_live(const std::string& name, const SensorSync::Params& sync,
                                  const LiveRunner::SensorFactory& open, const Hooks& hooks) {
  if (!open) throw ConfigError("RunLoop::run_live: the sensor factory is empty");
  LiveRunner::Params rp = params_.live;
  rp.record_dir = params_.record_dir;
  if (rp.log == nullptr) rp.log = log_;
  // Audio: the cues of every processed frame and the no-data switches between frames (the
  // runner's policies) go to the sink at once; the frame's hazards after them.
  LiveRunner::AudioHook audio = [this](const std::vector<Cue>& cues, bool no_data) {
    if (audio_ != nullptr) audio_->update(cues, no_data);
  };
  // The outputs, fed from the pipeline thread. A write failure (disk full) stops the writing, not
  // the run (the wearer keeps the audio); it is reported in the Result.
  std::string output_error;
  // Door announcements, counted on the pipeline thread (read after the runner has joined it).
  int doors_announced = 0;
  std::atomic<bool>* door_request = hooks.door_request;
  LiveRunner::ResultHook on_result = [this, &output_error, &doors_announced, door_request](
                                         const FrameSet& f, const Pipeline::FrameResult& r) {
    if (audio_ != nullptr) audio_->update_hazards(r.obstacles);
    if (announce(f, r, door_request)) ++doors_announced;
    if (!output_error.empty()) return;
    try {
      output(f, r, 0.0);
    } catch (const std::exception& e) {
      output_error = e.what();
    }
  };
  std::unique_ptr<LiveRunner> runner =
      params_.reopen ? std::make_unique<LiveRunner>(rp, pipeline_, sync, open, audio, on_result,
                                                    hooks.on_event)
                     : std::make_unique<LiveRunner>(rp, pipeline_, sync, open(), audio, on_result,
                                                    hooks.on_event);
  if (audio_ != nullptr) audio_->start();
  const auto t_run = Clock::now();
  try {
    runner->run(std::chrono::nanoseconds(params_.seconds > 0 ? from_seconds(params_.seconds) : 0),
                hooks.interrupt);
  } catch (...) {
    if (audio_ != nullptr) audio_->stop();
    throw;
  }
  Result res;
  res.wall_s = seconds_since(t_run);
  if (audio_ != nullptr) audio_->stop();
  res.live = runner->report();
  res.frames = static_cast<std::size_t>(res.live->processed);
  res.doors_announced = doors_announced;
  res.output_error = output_error;
  if (output_error.empty()) finish(name, res.wall_s);
  return res;
}

}  // namespace trav
