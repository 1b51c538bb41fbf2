// Live twins of the simulator: pre-rendered loop, replayed on the steady clock with faults.
#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "rng.hpp"
#include "traversable/errors.hpp"
#include "traversable/sim_live.hpp"
#include "traversable/simulator.hpp"

namespace trav {

namespace {

void sleep_until_ns(Timestamp t) {
  const Timestamp now = steady_now();
  if (t > now) std::this_thread::sleep_for(std::chrono::nanoseconds(t - now));
}

bool in_window(double t_s, double from_s, double to_s) {
  return from_s >= 0.0 && t_s >= from_s && (to_s < 0.0 || t_s < to_s);
}

}  // namespace

double SimLiveFault::end_s(double fps) const {
  return kind == Kind::Burst ? at_s + static_cast<double>(frames) / fps : at_s + duration_s;
}

const char* to_string(SimLiveFault::Kind kind) {
  switch (kind) {
    case SimLiveFault::Kind::CameraStall:
      return "camera_stall";
    case SimLiveFault::Kind::CameraGone:
      return "camera_gone";
    case SimLiveFault::Kind::ImuStall:
      return "imu_stall";
    case SimLiveFault::Kind::Burst:
      return "burst";
    case SimLiveFault::Kind::ProjectorOff:
      return "projector_off";
  }
  return "?";
}

SimLiveFaults SimLiveFaults::random(std::uint64_t seed, double seconds, double first_s,
                                    double min_gap_s, double max_gap_s) {
  detail::SplitMix64 rng{seed};
  auto uniform = [&rng](double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(rng.next() >> 11) * 0x1.0p-53;
  };
  SimLiveFaults f;
  double t = std::max(first_s, 0.0);
  for (;;) {
    SimLiveFault q;
    q.kind = static_cast<SimLiveFault::Kind>(rng.below(4));
    q.at_s = t;
    switch (q.kind) {
      case SimLiveFault::Kind::CameraStall:
        q.duration_s = uniform(0.3, 2.0);
        break;
      case SimLiveFault::Kind::CameraGone:
      case SimLiveFault::Kind::ImuStall:
        q.duration_s = uniform(0.5, 2.5);
        break;
      case SimLiveFault::Kind::Burst:
        q.frames = 2 + static_cast<int>(rng.below(11));
        break;
      case SimLiveFault::Kind::ProjectorOff:  // not drawn: rng.below(4) covers the four above
        break;
    }
    // A burst lasts frames / fps; 1 s bounds it for any rate >= 12 fps.
    const double end = q.kind == SimLiveFault::Kind::Burst ? t + 1.0 : t + q.duration_s;
    if (end >= seconds) break;
    f.schedule.push_back(q);
    t = end + uniform(min_gap_s, std::max(min_gap_s, max_gap_s));
  }
  return f;
}

struct SimLiveRig::Clip {
  Calibration calib;
  double fps = 30.0;
  Timestamp period = 0;               // ns, camera
  std::vector<cv::Mat> color, depth;  // loop_frames each
  std::vector<cv::Mat> left, right;  // loop_frames each when the rig has a stereo camera, else none
  cv::Mat no_depth;                  // what the depth stream gives while the projector is off
  std::vector<ImuSample> imu;        // stamps are offsets in (0, loop] from the loop's start
  Timestamp loop = 0;                // ns, loop_frames * period
};

namespace {

// One camera stream of the rig. Colour and depth are separate sources (as OpenNI2 gives them),
// each with its own capture thread in the driver; both see the same faults (one device).
template <typename ClipT>
class SimLiveImage final : public ImageStreamSource {
 public:
  // `opened` (steady ns): when the device was (re)opened; frames start with the first one due at
  // or after it, and only faults after it apply. 0 = at time zero.
  SimLiveImage(std::shared_ptr<const ClipT> clip, StreamKind kind, Timestamp start,
               const SimLiveFaults& faults, Timestamp opened = 0)
      : clip_(std::move(clip)), kind_(kind), start_(start), faults_(faults) {
    if (opened > start_) {
      opened_s_ = to_seconds(opened - start_);
      next_ = static_cast<std::uint64_t>((opened - start_ + clip_->period - 1) / clip_->period);
    }
  }
  StreamKind kind() const override { return kind_; }
  cv::Size frame_size() const override {
    const CameraIntrinsics& k =
        kind_ == StreamKind::Stereo ? clip_->calib.stereo.rectified : clip_->calib.color;
    return {k.width, k.height};
  }
  std::string describe() const override {
    return kind_ == StreamKind::Color   ? "sim-live:color"
           : kind_ == StreamKind::Depth ? "sim-live:depth"
                                        : "sim-live:stereo";
  }

 protected:
  SourceStatus do_grab(StreamFrame& out, std::chrono::nanoseconds timeout) override {
    const SimLiveFaults& f = faults_;
    const Timestamp deadline = steady_now() + timeout.count();
    for (;;) {
      const Timestamp due = start_ + static_cast<Timestamp>(next_) * clip_->period;
      const double due_s = to_seconds(due - start_);
      // Gone is final for this object even when the device comes back (replug): reopen() then
      // gives new sources.
      if (in_window(due_s, f.unplug_at_s, f.unplug_is_gone ? -1.0 : f.replug_at_s)) {
        if (f.unplug_is_gone) {
          // The device is lost at the unplug instant, not before: wait for it like a frame.
          const Timestamp at = start_ + from_seconds(f.unplug_at_s);
          if (at > deadline) {
            sleep_until_ns(deadline);
            return SourceStatus::NotYet;
          }
          sleep_until_ns(at);
          set_error(describe() + ": camera unplugged");
          return SourceStatus::Gone;
        }
        if (f.replug_at_s < 0.0) {
          sleep_until_ns(deadline);
          return SourceStatus::NotYet;
        }
        // Frames due while unplugged are never captured: skip to the first one after the replug.
        const double frames_to_replug = std::ceil(f.replug_at_s * clip_->fps - 1e-9);
        next_ = std::max(next_ + 1, static_cast<std::uint64_t>(std::max(0.0, frames_to_replug)));
        continue;
      }
      Timestamp release = due;
      bool skip = false;
      // Faults over before this frame are passed for good (frames come in time order), so a run
      // of hours does not scan its whole past schedule per frame.
      while (fault_from_ < f.schedule.size() &&
             f.schedule[fault_from_].end_s(clip_->fps) <= due_s) {
        ++fault_from_;
      }
      for (std::size_t k = fault_from_; k < f.schedule.size(); ++k) {
        const SimLiveFault& q = f.schedule[k];
        if (q.at_s > due_s) break;  // sorted: no later fault touches this frame
        if (q.kind == SimLiveFault::Kind::CameraGone && q.at_s > opened_s_) {
          // Lost at the unplug instant (wait for it like a frame), final for this object.
          const Timestamp at = start_ + from_seconds(q.at_s);
          if (at > deadline) {
            sleep_until_ns(deadline);
            return SourceStatus::NotYet;
          }
          sleep_until_ns(at);
          set_error(describe() + ": camera unplugged");
          return SourceStatus::Gone;
        }
        if (q.kind == SimLiveFault::Kind::CameraStall && due_s < q.at_s + q.duration_s) {
          const double first = std::ceil((q.at_s + q.duration_s) * clip_->fps - 1e-9);
          next_ = std::max(next_ + 1, static_cast<std::uint64_t>(std::max(0.0, first)));
          skip = true;
          break;
        }
        if (q.kind == SimLiveFault::Kind::Burst) {
          const Timestamp b0 = start_ + from_seconds(q.at_s);
          const Timestamp b1 = b0 + static_cast<Timestamp>(q.frames) * clip_->period;
          if (due >= b0 && due < b1) release = std::max(release, b1);
        }
      }
      if (skip) continue;
      if (f.late_burst_frames > 0 && f.late_burst_at_s >= 0.0) {
        const Timestamp b0 = start_ + from_seconds(f.late_burst_at_s);
        const Timestamp b1 = b0 + static_cast<Timestamp>(f.late_burst_frames) * clip_->period;
        if (due >= b0 && due < b1) release = b1;  // held back, then handed over in one clump
      }
      if (release > deadline) {
        sleep_until_ns(deadline);
        return SourceStatus::NotYet;
      }
      sleep_until_ns(release);
      const std::size_t i = static_cast<std::size_t>(next_ % clip_->color.size());
      // Read-only headers of the loop: SensorSync copies the pixels into its ring on push.
      out.image = kind_ == StreamKind::Color    ? clip_->color[i]
                  : kind_ == StreamKind::Stereo ? clip_->left[i]
                  : projector_off(due_s)        ? clip_->no_depth
                                                : clip_->depth[i];
      out.right = kind_ == StreamKind::Stereo ? clip_->right[i] : cv::Mat();
      out.stamp = due;
      out.stamp_str.clear();
      out.sequence = next_ + 1;
      ++next_;
      return SourceStatus::Ok;
    }
  }

 private:
  bool projector_off(double due_s) const {
    const SimLiveFaults& f = faults_;
    if (in_window(due_s, f.projector_off_at_s, f.projector_on_at_s)) return true;
    for (std::size_t k = fault_from_; k < f.schedule.size(); ++k) {
      const SimLiveFault& q = f.schedule[k];
      if (q.at_s > due_s) break;
      if (q.kind == SimLiveFault::Kind::ProjectorOff && due_s < q.at_s + q.duration_s) return true;
    }
    return false;
  }

  std::shared_ptr<const ClipT> clip_;
  StreamKind kind_;
  Timestamp start_;
  SimLiveFaults faults_;
  double opened_s_ = -1.0;
  std::size_t fault_from_ = 0;  // schedule entries before it are over
  std::uint64_t next_ = 0;
};

template <typename ClipT>
class SimLiveImu final : public ImuSource {
 public:
  SimLiveImu(std::shared_ptr<const ClipT> clip, Timestamp start, const SimLiveFaults& faults,
             Timestamp opened = 0)
      : clip_(std::move(clip)), start_(start), faults_(faults) {
    if (opened > start_) {
      // The first sample due after `opened`.
      const Timestamp since = opened - start_;
      const std::size_t n = clip_->imu.size();
      const auto loops = static_cast<std::uint64_t>(since / clip_->loop);
      const Timestamp within = since % clip_->loop;
      std::size_t k = 0;
      while (k < n && clip_->imu[k].stamp <= within) ++k;
      next_ = loops * n + k;
    }
  }
  std::string describe() const override { return "sim-live:imu"; }
  bool has_gyro() const override { return true; }

 protected:
  SourceStatus do_grab(std::vector<ImuSample>& out, std::chrono::nanoseconds timeout) override {
    const SimLiveFaults& f = faults_;
    const Timestamp deadline = steady_now() + timeout.count();
    for (;;) {
      const std::size_t n = clip_->imu.size();
      const Timestamp due =
          start_ + static_cast<Timestamp>(next_ / n) * clip_->loop + clip_->imu[next_ % n].stamp;
      const double due_s = to_seconds(due - start_);
      bool stalled = false;
      while (fault_from_ < f.schedule.size() &&
             f.schedule[fault_from_].end_s(clip_->fps) <= due_s) {
        ++fault_from_;
      }
      for (std::size_t k = fault_from_; k < f.schedule.size(); ++k) {
        const SimLiveFault& q = f.schedule[k];
        if (q.at_s > due_s) break;
        if (q.kind == SimLiveFault::Kind::ImuStall && due_s < q.at_s + q.duration_s) stalled = true;
      }
      if (stalled) {
        ++next_;  // never measured
        continue;
      }
      if (in_window(due_s, f.imu_stall_at_s, f.imu_resume_at_s)) {
        // Never measured: skip it (a stalled IMU that never resumes just waits).
        if (f.imu_resume_at_s < 0.0) {
          if (!out.empty()) return SourceStatus::Ok;
          sleep_until_ns(deadline);
          return SourceStatus::NotYet;
        }
        ++next_;
        continue;
      }
      const Timestamp now = steady_now();
      if (due > now) {
        // Everything already due has been handed over; wait for the next sample only when there
        // is nothing to give yet.
        if (!out.empty()) return SourceStatus::Ok;
        if (due > deadline) {
          sleep_until_ns(deadline);
          return SourceStatus::NotYet;
        }
        sleep_until_ns(due);
      }
      ImuSample s = clip_->imu[next_ % n];
      s.stamp = due;
      out.push_back(s);
      ++next_;
    }
  }

 private:
  std::shared_ptr<const ClipT> clip_;
  Timestamp start_;
  SimLiveFaults faults_;
  std::size_t fault_from_ = 0;  // schedule entries before it are over
  std::uint64_t next_ = 0;
};

}  // namespace

SimOptions SimLiveRig::Params::default_sim() {
  SimOptions o;
  o.render_stereo = false;
  return o;
}

namespace {

std::string violation(const std::string& field, double value, const std::string& rule) {
  std::ostringstream os;
  os << field << " = " << value << ": must be " << rule;
  return os.str();
}

}  // namespace

std::vector<std::string> SimLiveRig::Params::validate() const {
  std::vector<std::string> p;
  if (loop_frames < 2 || loop_frames > 300) {
    p.push_back(violation("SimLiveRig::Params::loop_frames", loop_frames, "in [2, 300]"));
  }
  return p;
}

std::vector<std::string> SimLiveRig::validate_faults(const SimLiveFaults& f) {
  std::vector<std::string> p;
  if (f.replug_at_s >= 0.0 && !(f.unplug_at_s >= 0.0 && f.replug_at_s > f.unplug_at_s)) {
    p.push_back(
        violation("SimLiveFaults::replug_at_s", f.replug_at_s, "> unplug_at_s (an unplug first)"));
  }
  if (f.imu_resume_at_s >= 0.0 &&
      !(f.imu_stall_at_s >= 0.0 && f.imu_resume_at_s > f.imu_stall_at_s)) {
    p.push_back(violation("SimLiveFaults::imu_resume_at_s", f.imu_resume_at_s,
                          "> imu_stall_at_s (a stall first)"));
  }
  if (f.projector_on_at_s >= 0.0 &&
      !(f.projector_off_at_s >= 0.0 && f.projector_on_at_s > f.projector_off_at_s)) {
    p.push_back(violation("SimLiveFaults::projector_on_at_s", f.projector_on_at_s,
                          "> projector_off_at_s (a failure first)"));
  }
  if (f.late_burst_frames < 0 || f.late_burst_frames > 30) {
    p.push_back(violation("SimLiveFaults::late_burst_frames", f.late_burst_frames, "in [0, 30]"));
  }
  if (!f.schedule.empty() &&
      (f.unplug_at_s >= 0.0 || f.imu_stall_at_s >= 0.0 || f.projector_off_at_s >= 0.0 ||
       (f.late_burst_at_s >= 0.0 && f.late_burst_frames > 0))) {
    p.push_back(
        "SimLiveFaults::schedule: not together with the single faults (unplug_at_s, "
        "imu_stall_at_s, late_burst_at_s, projector_off_at_s)");
  }
  for (std::size_t i = 0; i < f.schedule.size(); ++i) {
    const SimLiveFault& q = f.schedule[i];
    const std::string at = "SimLiveFaults::schedule[" + std::to_string(i) + "]";
    if (!(q.at_s >= 0.0 && q.at_s <= 1e6))
      p.push_back(violation(at + ".at_s", q.at_s, "in [0, 1e6]"));
    if (i > 0 && q.at_s < f.schedule[i - 1].at_s) {
      p.push_back(violation(at + ".at_s", q.at_s, ">= the previous fault's (sorted by time)"));
    }
    if (q.kind == SimLiveFault::Kind::Burst) {
      if (q.frames < 1 || q.frames > 30)
        p.push_back(violation(at + ".frames", q.frames, "in [1, 30]"));
    } else if (!(q.duration_s > 0.0 && q.duration_s <= 3600.0)) {
      p.push_back(violation(at + ".duration_s", q.duration_s, "in (0, 3600]"));
    }
  }
  return p;
}

SimLiveRig::SimLiveRig(Params params) : params_(std::move(params)) {
  throw_if_problems("SimLiveRig", params_.validate());
  SimOptions o = params_.sim;
  o.render_stereo = params_.stereo;
  o.frames = params_.loop_frames + 1;
  // "office+school_road": the scenes back to back in the loop, each an equal share of it (walking
  // out of a door while live); one scene: SimSource.
  std::vector<std::string> scenes;
  {
    std::stringstream ss(params_.scene);
    std::string part;
    while (std::getline(ss, part, '+')) scenes.push_back(part);
  }
  std::unique_ptr<FrameSetSource> src;
  if (scenes.size() > 1) {
    o.frames = (params_.loop_frames + 1 + static_cast<int>(scenes.size()) - 1) /
               static_cast<int>(scenes.size());
    src = std::make_unique<SimSequenceSource>(scenes, o);
  } else {
    src = std::make_unique<SimSource>(params_.scene, o);  // ConfigError: unknown scene, bad options
    // As in a sequence (SimSequenceSource): outdoors the projected dots are lost in sunlight.
    auto* one = static_cast<SimSource*>(src.get());
    if (o.render_stereo && !o.passive_stereo && one->outdoor()) {
      o.passive_stereo = true;
      src = std::make_unique<SimSource>(params_.scene, o);
    }
  }
  FrameSetSource& sim = *src;
  auto clip = std::make_shared<Clip>();
  clip->calib = sim.calibration();
  clip->fps = o.fps;
  clip->period = static_cast<Timestamp>(std::llround(1e9 / o.fps));
  clip->loop = static_cast<Timestamp>(params_.loop_frames) * clip->period;
  FrameSet fs;
  for (int i = 0; i <= params_.loop_frames; ++i) {
    if (sim.grab(fs) != FrameSetSource::Grab::Ok) {
      throw InputError("SimLiveRig: sim:" + params_.scene + " frame " + std::to_string(i) + ": " +
                       fs.error);
    }
    // IMU samples of (frame 0, frame loop_frames], as offsets from frame 0 on the camera's period
    // grid, so that the loop repeats without a gap or an overlap.
    const Timestamp frame_offset = static_cast<Timestamp>(i) * clip->period;
    for (const ImuSample& s : fs.imu) {
      if (i == 0) continue;
      ImuSample m = s;
      m.stamp = frame_offset - (fs.stamp - s.stamp);
      if (m.stamp > 0 && m.stamp <= clip->loop &&
          (clip->imu.empty() || m.stamp > clip->imu.back().stamp)) {
        clip->imu.push_back(m);
      }
    }
    if (i < params_.loop_frames) {
      clip->color.push_back(fs.color.clone());
      clip->depth.push_back(fs.depth.clone());
      if (params_.stereo) {
        if (fs.ir_left.empty() || fs.ir_right.empty()) {
          throw InputError("SimLiveRig: sim:" + params_.scene + " frame " + std::to_string(i) +
                           ": the simulator rendered no stereo pair");
        }
        clip->left.push_back(fs.ir_left.clone());
        clip->right.push_back(fs.ir_right.clone());
      }
    }
  }
  if (clip->imu.empty()) throw InputError("SimLiveRig: the simulator gave no IMU samples");
  clip->no_depth = cv::Mat::zeros(clip->depth.front().size(), clip->depth.front().type());
  clip_ = std::move(clip);
}

SimLiveRig::~SimLiveRig() = default;

SensorSet SimLiveRig::open(Timestamp start, const SimLiveFaults& faults) const {
  throw_if_problems("SimLiveRig::open", validate_faults(faults));
  if (start == 0) start = steady_now();
  SensorSet set;
  set.color = std::make_unique<SimLiveImage<Clip>>(clip_, StreamKind::Color, start, faults);
  set.depth = std::make_unique<SimLiveImage<Clip>>(clip_, StreamKind::Depth, start, faults);
  if (!clip_->left.empty()) {
    set.stereo = std::make_unique<SimLiveImage<Clip>>(clip_, StreamKind::Stereo, start, faults);
  }
  set.imu = std::make_unique<SimLiveImu<Clip>>(clip_, start, faults);
  return set;
}

SensorSet SimLiveRig::reopen(Timestamp start, const SimLiveFaults& faults) const {
  throw_if_problems("SimLiveRig::reopen", validate_faults(faults));
  const Timestamp now = steady_now();
  if (!faults.schedule.empty()) {
    const double now_s = to_seconds(now - start);
    for (const SimLiveFault& q : faults.schedule) {
      if (q.kind == SimLiveFault::Kind::CameraGone && now_s >= q.at_s &&
          now_s < q.end_s(clip_->fps)) {
        std::ostringstream os;
        os << "sim-live: camera not present (unplugged at " << q.at_s << " s, back at "
           << q.end_s(clip_->fps) << " s; now " << now_s << " s)";
        throw InputError(os.str());
      }
    }
    // The device is back: the same time zero and schedule, from the first sample due now on.
    SensorSet set;
    set.color = std::make_unique<SimLiveImage<Clip>>(clip_, StreamKind::Color, start, faults, now);
    set.depth = std::make_unique<SimLiveImage<Clip>>(clip_, StreamKind::Depth, start, faults, now);
    if (!clip_->left.empty()) {
      set.stereo =
          std::make_unique<SimLiveImage<Clip>>(clip_, StreamKind::Stereo, start, faults, now);
    }
    set.imu = std::make_unique<SimLiveImu<Clip>>(clip_, start, faults, now);
    return set;
  }
  if (faults.unplug_at_s >= 0.0 &&
      (faults.replug_at_s < 0.0 || now < start + from_seconds(faults.replug_at_s))) {
    std::ostringstream os;
    os << "sim-live: camera not present (unplugged at " << faults.unplug_at_s << " s";
    if (faults.replug_at_s >= 0.0) {
      os << ", back at " << faults.replug_at_s << " s; now " << to_seconds(now - start) << " s)";
    } else {
      os << ", never back)";
    }
    throw InputError(os.str());
  }
  return open(now, SimLiveFaults{});
}

SensorSync::Params SimLiveRig::sync_params() const {
  SensorSync::Params p = SensorSync::Params::structure();
  p.color.rate_hz = clip_->fps;
  p.depth.rate_hz = clip_->fps;
  // The pair at the camera rate: with all three at one rate the stereo stream is the reference
  // (SensorSync: ties go to stereo), and each frame set gets one depth frame (dual mode's period).
  if (!clip_->left.empty()) p.stereo.rate_hz = clip_->fps;
  p.imu.rate_hz = params_.sim.imu_rate_hz;
  // A ring must hold the IMU samples of a stall_timeout plus a camera period with room to spare.
  p.imu.capacity =
      std::max<std::size_t>(p.imu.capacity, static_cast<std::size_t>(params_.sim.imu_rate_hz) * 2);
  return p;
}

const Calibration& SimLiveRig::calibration() const { return clip_->calib; }

}  // namespace trav
