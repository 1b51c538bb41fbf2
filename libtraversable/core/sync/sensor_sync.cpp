// SensorSync (sensor_sync.hpp has the rules). pop() -> decide_locked answers for the oldest
// reference frame in these steps (one member function each below):
//   mark_stalls_locked -- which streams have stalled, measured on the data's own clock;
//   match_locked       -- 1. every image stream's slots matched; wait while one could change;
//   missing_locked     -- 2. a required stream (or IMU) without data: the frame is impossible;
//   fill_locked        -- 3. the FrameSet filled by exchanging buffers with the rings.
#include "traversable/sensor_sync.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>

#include "io/sequence.hpp"
#include "traversable/errors.hpp"

namespace trav {

const char* to_string(StreamId id) {
  switch (id) {
    case StreamId::Color:
      return "color";
    case StreamId::Depth:
      return "depth";
    case StreamId::Stereo:
      return "stereo";
    case StreamId::Imu:
      return "imu";
  }
  return "?";
}

namespace {

std::size_t idx(StreamId id) { return static_cast<std::size_t>(id); }

// TUM-style seconds with microseconds, the form FrameSet::stamp_str uses elsewhere.
std::string format_stamp(Timestamp t) { return io::format_stamp(t, 6); }

}  // namespace

// One stream: a fixed-capacity ring kept sorted by stamp, plus its decision state and health.
struct SensorSync::StreamRing {
  StreamId id = StreamId::Color;
  StreamParams p;
  bool enabled = false;
  Timestamp period = 0;             // ns
  std::vector<StreamFrame> frames;  // image streams
  std::vector<ImuSample> samples;   // the IMU
  std::size_t cap = 0, head = 0, count = 0;
  bool have_latest = false;
  Timestamp latest = 0;
  bool have_horizon = false;
  Timestamp horizon = 0;  // samples with stamp <= horizon are late
  double interval_ema = 0.0;
  StreamHealth h;

  bool is_imu() const { return id == StreamId::Imu; }
  std::size_t phys(std::size_t i) const { return (head + i) % cap; }
  Timestamp stamp_at(std::size_t i) const {
    return is_imu() ? samples[phys(i)].stamp : frames[phys(i)].stamp;
  }
  void swap_slots(std::size_t a, std::size_t b) {
    if (is_imu()) {
      std::swap(samples[phys(a)], samples[phys(b)]);
    } else {
      std::swap(frames[phys(a)], frames[phys(b)]);
    }
  }
  void pop_front() {
    head = (head + 1) % cap;
    --count;
  }
  void flush() {
    head = 0;
    count = 0;
  }
};

SensorSync::Params SensorSync::Params::structure() {
  Params p;
  p.color.rate_hz = 30.0;
  p.depth.rate_hz = 30.0;
  p.imu.rate_hz = 100.0;
  return p;
}

SensorSync::Params SensorSync::Params::stereo_only() {
  Params p;
  p.stereo.rate_hz = 15.0;
  p.imu.rate_hz = 200.0;
  return p;
}

SensorSync::Params SensorSync::Params::dual() {
  Params p;
  p.stereo.rate_hz = 15.0;
  p.depth.rate_hz = 30.0;
  p.imu.rate_hz = 200.0;
  return p;
}

std::vector<std::string> SensorSync::Params::validate() const {
  std::vector<std::string> problems;
  auto check_stream = [&](const char* name, const StreamParams& s) {
    std::ostringstream os;
    if (s.rate_hz != 0.0 && !(s.rate_hz > 0.0 && s.rate_hz <= 2000.0)) {
      os << "SensorSync::Params::" << name << ".rate_hz = " << s.rate_hz
         << ": must be 0 or in (0, 2000]";
      problems.push_back(os.str());
      os.str("");
    }
    if (s.capacity < 2 || s.capacity > 65536) {
      os << "SensorSync::Params::" << name << ".capacity = " << s.capacity
         << ": must be in [2, 65536]";
      problems.push_back(os.str());
    }
  };
  check_stream("color", color);
  check_stream("depth", depth);
  check_stream("stereo", stereo);
  check_stream("imu", imu);
  if (color.rate_hz == 0.0 && depth.rate_hz == 0.0 && stereo.rate_hz == 0.0) {
    problems.push_back(
        "SensorSync::Params: no image stream enabled (color, depth and stereo rate_hz are 0): "
        "at least one is needed as the time reference");
  }
  std::ostringstream os;
  if (!(tolerance > 0.0 && tolerance <= 0.5)) {
    os << "SensorSync::Params::tolerance = " << tolerance << ": must be in (0, 0.5]";
    problems.push_back(os.str());
    os.str("");
  }
  if (stall_timeout != 0 && stall_timeout < 1'000'000) {
    os << "SensorSync::Params::stall_timeout = " << stall_timeout
       << ": must be 0 or >= 1 ms (1000000 ns)";
    problems.push_back(os.str());
    os.str("");
  }
  if (!(imu_window_periods >= 1.0 && imu_window_periods <= 100.0)) {
    os << "SensorSync::Params::imu_window_periods = " << imu_window_periods
       << ": must be in [1, 100]";
    problems.push_back(os.str());
    os.str("");
  }
  if (!(imu_reorder_periods >= 0.0 && imu_reorder_periods <= 10.0)) {
    os << "SensorSync::Params::imu_reorder_periods = " << imu_reorder_periods
       << ": must be in [0, 10]";
    problems.push_back(os.str());
    os.str("");
  }
  if (clock_step <= 0) {
    os << "SensorSync::Params::clock_step = " << clock_step << ": must be > 0";
    problems.push_back(os.str());
  }
  return problems;
}

SensorSync::SensorSync(Params params) : params_(params) {
  throw_if_problems("SensorSync", params_.validate());
  const std::array<const StreamParams*, kStreamCount> sp{&params_.color, &params_.depth,
                                                         &params_.stereo, &params_.imu};
  for (std::size_t i = 0; i < kStreamCount; ++i) {
    auto s = std::make_unique<StreamRing>();
    s->id = static_cast<StreamId>(i);
    s->p = *sp[i];
    s->enabled = s->p.rate_hz > 0.0;
    s->h.enabled = s->enabled;
    if (s->enabled) {
      s->period = static_cast<Timestamp>(std::llround(1e9 / s->p.rate_hz));
      s->cap = s->p.capacity;
      if (s->is_imu()) {
        s->samples.resize(s->cap);
      } else {
        s->frames.resize(s->cap);
      }
    }
    streams_[i] = std::move(s);
  }
  // The slowest image stream is the reference; ties prefer stereo, then colour, then depth (the
  // stereo frame leads in dual mode, colour in structure mode).
  const std::array<StreamId, 3> order{StreamId::Stereo, StreamId::Color, StreamId::Depth};
  double slowest = 0.0;
  for (StreamId id : order) {
    const StreamRing& s = *streams_[idx(id)];
    if (s.enabled && (slowest == 0.0 || s.p.rate_hz < slowest)) {
      slowest = s.p.rate_hz;
      reference_ = id;
    }
  }
}

SensorSync::~SensorSync() = default;

// Health of a stream after a sample at `t` was stored (called with the mutex held): intervals only
// from in-order samples; clock steps, missed periods, jitter and the rate estimate.
void SensorSync::note_sample(StreamRing& s, Timestamp t, Timestamp arrival) {
  if (!have_first_) {
    have_first_ = true;
    first_stamp_ = t;
  }
  if (s.have_latest && t > s.latest) {
    const Timestamp dt = t - s.latest;
    if (dt > params_.clock_step) {
      ++s.h.clock_steps;
      // After a forward step the other streams have not had a chance to follow yet: measure their
      // stall from the step, not from their last pre-step sample.
      first_stamp_ = std::max(first_stamp_, t);
    } else {
      const double ratio = static_cast<double>(dt) / static_cast<double>(s.period);
      if (ratio > 1.0 + 2.0 * params_.tolerance) {
        s.h.missed += static_cast<std::uint64_t>(std::max(0.0, std::round(ratio) - 1.0));
      } else {
        s.h.worst_jitter = std::max(s.h.worst_jitter, std::abs(ratio - 1.0));
      }
      s.interval_ema =
          s.interval_ema == 0.0 ? static_cast<double>(dt) : 0.9 * s.interval_ema + 0.1 * dt;
      s.h.rate_hz = 1e9 / s.interval_ema;
    }
  }
  if (!s.have_latest || t > s.latest) {
    s.have_latest = true;
    s.latest = t;
  }
  ++s.h.received;
  s.h.last_stamp = s.latest;
  if (arrival != 0) s.h.last_arrival = arrival;
}

SensorSync::PushResult SensorSync::push(StreamId id, const StreamFrame& frame, Timestamp arrival,
                                        Timestamp* dropped_stamp) {
  TRAV_ASSERT(id != StreamId::Imu, "image push on the IMU stream");
  std::lock_guard<std::mutex> lock(mutex_);
  StreamRing& s = *streams_[idx(id)];
  if (!s.enabled || s.is_imu()) return PushResult::Disabled;
  const Timestamp t = frame.stamp;
  // Shared bookkeeping for both push() overloads is inlined here and in the IMU overload; the
  // difference is only how a slot is filled.
  if (s.have_latest && t < s.latest - params_.clock_step) {
    s.h.flushed += s.count;
    s.flush();
    s.have_horizon = false;
    s.have_latest = false;
    ++s.h.clock_steps;
    if (id == reference_) have_prev_ref_ = false;
  }
  if (s.have_horizon && t <= s.horizon) {
    ++s.h.late;
    return PushResult::Late;
  }
  for (std::size_t i = 0; i < s.count; ++i) {
    if (s.stamp_at(i) == t) {
      ++s.h.duplicates;
      return PushResult::Duplicate;
    }
  }
  PushResult result = PushResult::Accepted;
  if (s.count == s.cap) {
    if (params_.overflow == OverflowPolicy::DropOldest) {
      if (dropped_stamp != nullptr) *dropped_stamp = s.stamp_at(0);
      s.pop_front();
      ++s.h.overflow;
      result = PushResult::DroppedOldest;
    } else {
      if (params_.overflow == OverflowPolicy::DropNewest) ++s.h.overflow;
      return PushResult::Rejected;
    }
  }
  StreamFrame& slot = s.frames[s.phys(s.count)];
  slot.stamp = t;
  slot.stamp_str = frame.stamp_str;
  slot.sequence = frame.sequence;
  frame.image.copyTo(slot.image);
  if (frame.right.empty()) {
    slot.right.release();
  } else {
    frame.right.copyTo(slot.right);
  }
  ++s.count;
  for (std::size_t i = s.count - 1; i > 0 && s.stamp_at(i - 1) > t; --i) s.swap_slots(i - 1, i);

  note_sample(s, t, arrival);
  return result;
}

SensorSync::PushResult SensorSync::push(const ImuSample& sample, Timestamp arrival) {
  std::lock_guard<std::mutex> lock(mutex_);
  StreamRing& s = *streams_[idx(StreamId::Imu)];
  if (!s.enabled) return PushResult::Disabled;
  const Timestamp t = sample.stamp;
  if (s.have_latest && t < s.latest - params_.clock_step) {
    s.h.flushed += s.count;
    s.flush();
    s.have_horizon = false;
    s.have_latest = false;
    ++s.h.clock_steps;
  }
  if (s.have_horizon && t <= s.horizon) {
    ++s.h.late;
    return PushResult::Late;
  }
  // Samples normally arrive in order: checking the newest few held ones for a duplicate is enough
  // for an in-order stream and exact for a reordered one because the ring is sorted.
  for (std::size_t i = s.count; i > 0; --i) {
    const Timestamp ti = s.stamp_at(i - 1);
    if (ti == t) {
      ++s.h.duplicates;
      return PushResult::Duplicate;
    }
    if (ti < t) break;
  }
  PushResult result = PushResult::Accepted;
  if (s.count == s.cap) {
    if (params_.overflow == OverflowPolicy::DropOldest) {
      s.pop_front();
      ++s.h.overflow;
      result = PushResult::DroppedOldest;
    } else {
      if (params_.overflow == OverflowPolicy::DropNewest) ++s.h.overflow;
      return PushResult::Rejected;
    }
  }
  s.samples[s.phys(s.count)] = sample;
  ++s.count;
  for (std::size_t i = s.count - 1; i > 0 && s.stamp_at(i - 1) > t; --i) s.swap_slots(i - 1, i);
  note_sample(s, t, arrival);
  return result;
}

void SensorSync::mark_gone(StreamId id) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    streams_[idx(id)]->h.gone = true;
  }
  space_.notify_all();
}

void SensorSync::purge_locked(StreamRing& s, Timestamp before) {
  while (s.count > 0 && s.stamp_at(0) < before) {
    const Timestamp t = s.stamp_at(0);
    if (!s.have_horizon || t > s.horizon) {
      s.have_horizon = true;
      s.horizon = t;
    }
    s.pop_front();
  }
}

SensorSync::Answer SensorSync::pop(FrameSet& out, DepthPeriod* period) {
  Answer a;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    a = decide_locked(out, period);
  }
  if (a != Answer::NotYet) space_.notify_all();
  return a;
}

// One reference frame's matches and IMU window, handed from step to step of decide_locked.
struct SensorSync::Decision {
  Timestamp t = 0;       // the reference frame's stamp
  Timestamp imu_lo = 0;  // the IMU window is (imu_lo, t]
  std::array<std::array<std::ptrdiff_t, DepthPeriod::kMax + 1>, kStreamCount> match{};
  std::array<std::size_t, kStreamCount> slots{};
  std::size_t imu_begin = 0, imu_end = 0;  // ring positions of the IMU window
};

void SensorSync::mark_stalls_locked(Timestamp t) {
  Timestamp data_now = t;
  for (const auto& sp : streams_) {
    if (sp->enabled && sp->have_latest) data_now = std::max(data_now, sp->latest);
  }
  auto stalled = [&](const StreamRing& s) {
    const Timestamp eff = s.have_latest ? std::max(s.latest, first_stamp_) : first_stamp_;
    return params_.stall_timeout > 0 && data_now - eff > params_.stall_timeout;
  };
  for (auto& sp : streams_) {
    if (sp->enabled) sp->h.stalled = stalled(*sp);
  }
}

// 1. Match every image stream's slots against what it has delivered so far, and wait while a
// match could still change. Each stream delivers in stamp order, so once its newest sample is
// at least as far past a slot's centre as the best candidate is from it, no later sample can be
// nearer: the slot is final. That closes a slot as soon as a frame at or after its centre has
// arrived, instead of waiting a whole period for the next frame; and the answer is the same
// whatever the arrival timing, because it only depends on which prefix of the stream is known.
// Returns whether every stream is closed for this frame.
bool SensorSync::match_locked(Decision& d) {
  const StreamRing& r = *streams_[idx(reference_)];
  const Timestamp t = d.t;
  for (auto& m : d.match) m.fill(-1);
  bool closed_all = true;
  for (auto& sp : streams_) {
    StreamRing& s = *sp;
    if (!s.enabled || s.id == reference_) continue;
    if (s.is_imu()) {
      purge_locked(s, d.imu_lo + 1);  // samples <= imu_lo are behind every future window
      // A sample at t itself belongs to the window; the slack lets a neighbour arrive late.
      const Timestamp slack =
          static_cast<Timestamp>(params_.imu_reorder_periods * static_cast<double>(s.period));
      const bool closed = s.h.gone || (s.have_latest && s.latest >= t + slack) || s.h.stalled;
      closed_all = closed_all && closed;
      continue;
    }
    const Timestamp tol = static_cast<Timestamp>(params_.tolerance * static_cast<double>(s.period));
    const std::size_t k = std::min<std::size_t>(
        DepthPeriod::kMax + 1,
        std::max<std::size_t>(
            1, static_cast<std::size_t>(
                   std::llround(static_cast<double>(r.period) / static_cast<double>(s.period)))));
    d.slots[idx(s.id)] = k;
    purge_locked(s, t - static_cast<Timestamp>(k - 1) * s.period - tol);
    bool final_slots = true;
    for (std::size_t j = 0; j < k; ++j) {
      const Timestamp c = t - static_cast<Timestamp>(j) * s.period;
      Timestamp best = tol + 1;
      for (std::size_t i = 0; i < s.count; ++i) {
        const Timestamp dist = std::abs(s.stamp_at(i) - c);
        if (dist < best) {  // ties keep the earlier frame, so a later equal one never changes it
          best = dist;
          d.match[idx(s.id)][j] = static_cast<std::ptrdiff_t>(i);
        }
      }
      const Timestamp bound = d.match[idx(s.id)][j] < 0 || !params_.close_on_reach ? tol + 1 : best;
      final_slots = final_slots && s.have_latest && s.latest - c >= bound;
    }
    const bool closed = s.h.gone || s.h.stalled || final_slots;
    closed_all = closed_all && closed;
  }
  return closed_all;
}

// 2. A required stream without a frame for slot 0 (or a required IMU without a sample in the
// window) makes this reference frame impossible: returns why (the first such stream), counted
// as unmatched on it; empty when the frame can be filled. Sets the IMU window.
std::string SensorSync::missing_locked(Decision& d) {
  const Timestamp t = d.t;
  std::string reason;
  for (auto& sp : streams_) {
    StreamRing& s = *sp;
    if (!s.enabled || s.id == reference_ || s.is_imu()) continue;
    if (d.match[idx(s.id)][0] < 0 && s.p.required && reason.empty()) {
      const Timestamp tol =
          static_cast<Timestamp>(params_.tolerance * static_cast<double>(s.period));
      std::ostringstream os;
      os << "no " << to_string(s.id) << " frame within +-" << tol / 1000000.0 << " ms of the "
         << to_string(reference_) << " frame at " << format_stamp(t);
      if (s.h.gone)
        os << " (stream gone)";
      else if (s.h.stalled)
        os << " (stream stalled)";
      reason = os.str();
      ++s.h.unmatched;
    }
  }
  StreamRing& imu = *streams_[idx(StreamId::Imu)];
  d.imu_begin = d.imu_end = 0;
  if (imu.enabled) {
    while (d.imu_begin < imu.count && imu.stamp_at(d.imu_begin) <= d.imu_lo) ++d.imu_begin;
    d.imu_end = d.imu_begin;
    while (d.imu_end < imu.count && imu.stamp_at(d.imu_end) <= t) ++d.imu_end;
    if (d.imu_end == d.imu_begin && imu.p.required && reason.empty()) {
      std::ostringstream os;
      os << "no IMU sample in the period ending at " << format_stamp(t);
      if (imu.h.gone)
        os << " (stream gone)";
      else if (imu.h.stalled)
        os << " (stream stalled)";
      reason = os.str();
      ++imu.h.unmatched;
    }
  }
  return reason;
}

// 3. Fill the FrameSet by exchanging buffers with the rings: the reference frame, each stream's
// slot-0 match, the earlier depth slots into `period`, the IMU window. The reference frame is
// already the ring's front (and is popped here).
void SensorSync::fill_locked(const Decision& d, FrameSet& out, DepthPeriod* period) {
  StreamRing& r = *streams_[idx(reference_)];
  StreamFrame& rf = r.frames[r.phys(0)];
  out.error.clear();
  out.gt_mask.release();
  out.gt_depth.release();
  out.gt_disparity.release();
  bool have_color = false, have_depth = false, have_stereo = false;
  auto take = [&](StreamId id, StreamFrame& f) {
    switch (id) {
      case StreamId::Color:
        std::swap(out.color, f.image);
        have_color = true;
        break;
      case StreamId::Depth:
        std::swap(out.depth, f.image);
        out.depth_stamp = f.stamp;
        have_depth = true;
        break;
      case StreamId::Stereo:
        std::swap(out.ir_left, f.image);
        std::swap(out.ir_right, f.right);
        out.stereo_stamp = f.stamp;
        have_stereo = true;
        break;
      case StreamId::Imu:
        break;
    }
  };
  take(reference_, rf);
  r.pop_front();
  if (period != nullptr) period->count = 0;
  for (auto& sp : streams_) {
    StreamRing& s = *sp;
    if (!s.enabled || s.id == reference_ || s.is_imu()) continue;
    Timestamp newest_used = 0;
    bool used = false;
    for (std::size_t j = 0; j < d.slots[idx(s.id)]; ++j) {
      const std::ptrdiff_t m = d.match[idx(s.id)][j];
      if (m < 0) continue;
      StreamFrame& f = s.frames[s.phys(static_cast<std::size_t>(m))];
      if (j == 0) {
        take(s.id, f);
      } else if (period != nullptr && s.id == StreamId::Depth) {
        std::swap(period->depth[period->count], f.image);
        period->stamp[period->count] = f.stamp;
        ++period->count;
      }
      newest_used = used ? std::max(newest_used, f.stamp) : f.stamp;
      used = true;
    }
    // Frames are used in time order: nothing at or before a used frame is used later.
    if (used) purge_locked(s, newest_used + 1);
  }
  if (!have_color) out.color.release();
  if (!have_depth) {
    out.depth.release();
    out.depth_stamp = 0;
  }
  if (!have_stereo) {
    out.ir_left.release();
    out.ir_right.release();
    out.stereo_stamp = 0;
  }
  const StreamRing& imu = *streams_[idx(StreamId::Imu)];
  out.imu.clear();
  for (std::size_t i = d.imu_begin; i < d.imu_end; ++i) out.imu.push_back(imu.samples[imu.phys(i)]);
}

SensorSync::Answer SensorSync::decide_locked(FrameSet& out, DepthPeriod* period) {
  StreamRing& r = *streams_[idx(reference_)];
  if (r.count == 0) {
    if (r.h.gone) {
      out.stamp_str.clear();
      out.error = std::string("reference stream ") + to_string(reference_) + " is gone";
      return Answer::Never;
    }
    return Answer::NotYet;
  }
  Decision d;
  d.t = r.stamp_at(0);
  const Timestamp t = d.t;
  mark_stalls_locked(t);
  const Timestamp imu_window =
      static_cast<Timestamp>(params_.imu_window_periods * static_cast<double>(r.period));
  d.imu_lo = have_prev_ref_ ? std::max(prev_ref_, t - imu_window) : t - imu_window;
  if (!match_locked(d)) return Answer::NotYet;
  const std::string reason = missing_locked(d);

  const StreamFrame& rf = r.frames[r.phys(0)];
  out.index = static_cast<std::size_t>(decided_);
  out.stamp = t;
  out.stamp_str = rf.stamp_str.empty() ? format_stamp(t) : rf.stamp_str;
  ++decided_;
  have_prev_ref_ = true;
  prev_ref_ = t;
  r.have_horizon = true;
  r.horizon = t;

  StreamRing& imu = *streams_[idx(StreamId::Imu)];
  auto consume_imu = [&] {
    if (!imu.enabled) return;
    purge_locked(imu, t + 1);
    imu.have_horizon = true;
    imu.horizon = std::max(imu.horizon, t);
  };
  if (!reason.empty()) {
    out.error = reason;
    r.pop_front();
    consume_imu();
    return Answer::Never;
  }
  fill_locked(d, out, period);
  consume_imu();
  return Answer::Ready;
}

bool SensorSync::wait_for_space(StreamId id, std::chrono::nanoseconds timeout) {
  std::unique_lock<std::mutex> lock(mutex_);
  const StreamRing& s = *streams_[idx(id)];
  return space_.wait_for(lock, timeout, [&] { return s.count < s.cap || s.h.gone; });
}

StreamHealth SensorSync::health(StreamId id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return streams_[idx(id)]->h;
}

std::size_t SensorSync::held(StreamId id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return streams_[idx(id)]->count;
}

bool SensorSync::finished() const {
  std::lock_guard<std::mutex> lock(mutex_);
  const StreamRing& r = *streams_[idx(reference_)];
  return r.h.gone && r.count == 0;
}

std::uint64_t SensorSync::decided() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return decided_;
}

}  // namespace trav
