#include "sync/sensor_pump.hpp"

#include <sstream>

#include "traversable/errors.hpp"

namespace trav::detail {
namespace {

ImageStreamSource* image_source(SensorSet& s, std::size_t i) {
  switch (i) {
    case 0:
      return s.color.get();
    case 1:
      return s.depth.get();
    case 2:
      return s.stereo.get();
    default:
      return nullptr;
  }
}

}  // namespace

SensorPump::SensorPump(SensorSet& sensors, SensorSync& sync, std::chrono::nanoseconds poll)
    : sensors_(sensors), sync_(sync), poll_(poll) {
  std::vector<std::string> problems;
  const SensorSync::Params& p = sync.params();
  const std::array<double, kStreamCount> rates{p.color.rate_hz, p.depth.rate_hz, p.stereo.rate_hz,
                                               p.imu.rate_hz};
  const std::array<StreamKind, 3> kinds{StreamKind::Color, StreamKind::Depth, StreamKind::Stereo};
  for (std::size_t i = 0; i < kStreamCount; ++i) {
    const char* name = to_string(static_cast<StreamId>(i));
    present_[i] = i < 3 ? image_source(sensors, i) != nullptr : sensors.imu != nullptr;
    if (present_[i] != (rates[i] > 0.0)) {
      std::ostringstream os;
      os << "stream " << name << ": "
         << (present_[i] ? "a source is given but the sync's rate_hz is 0"
                         : "the sync expects it (rate_hz > 0) but no source is given");
      problems.push_back(os.str());
    }
    if (i < 3 && present_[i] && image_source(sensors, i)->kind() != kinds[i]) {
      std::ostringstream os;
      os << "stream " << name << ": source " << image_source(sensors, i)->describe() << " delivers "
         << to_string(image_source(sensors, i)->kind()) << " frames";
      problems.push_back(os.str());
    }
  }
  throw_if_problems("SensorSet", problems);
}

bool SensorPump::all_gone() const {
  for (std::size_t i = 0; i < kStreamCount; ++i) {
    if (present_[i] && !gone_[i]) return false;
  }
  return true;
}

int SensorPump::choose() const {
  int best = -1;
  for (std::size_t i = 0; i < kStreamCount; ++i) {
    if (!present_[i] || gone_[i]) continue;
    if (static_cast<int>(i) == skip_) continue;
    if (best < 0) {
      best = static_cast<int>(i);
      continue;
    }
    const auto b = static_cast<std::size_t>(best);
    // A stream not read yet goes first; then the smallest newest stamp (ties: lower index).
    if (have_last_[b] && (!have_last_[i] || last_[i] < last_[b])) best = static_cast<int>(i);
  }
  if (best < 0 && skip_ >= 0 && present_[static_cast<std::size_t>(skip_)] &&
      !gone_[static_cast<std::size_t>(skip_)]) {
    best = skip_;
  }
  return best;
}

SensorPump::Step SensorPump::step(Report* report, Timestamp arrival) {
  if (pending_) {
    const auto id = static_cast<StreamId>(pending_id_);
    bool rejected = false;
    if (id == StreamId::Imu) {
      while (imu_next_ < imu_.size()) {
        if (sync_.push(imu_[imu_next_], arrival) == SensorSync::PushResult::Rejected) {
          rejected = true;
          break;
        }
        ++imu_next_;
      }
    } else {
      rejected = sync_.push(id, frame_, arrival) == SensorSync::PushResult::Rejected;
    }
    if (!rejected) {
      pending_ = false;
      blocked_once_ = false;
      flush_gone(id);
      return Step::Pushed;
    }
    if (blocked_once_ && sync_.decided() == decided_at_block_) {
      // Nothing was answered since the last refusal: waiting longer cannot help in one thread, so
      // the sample is dropped (counted) rather than stalling the whole pump.
      ++forced_drops_;
      pending_ = false;
      blocked_once_ = false;
      flush_gone(id);
      return Step::Idle;
    }
    blocked_once_ = true;
    decided_at_block_ = sync_.decided();
    return Step::Blocked;
  }

  const int c = choose();
  if (c < 0) return Step::AllGone;
  const auto i = static_cast<std::size_t>(c);
  const auto id = static_cast<StreamId>(i);
  SourceStatus st;
  std::string message;
  if (id == StreamId::Imu) {
    st = sensors_.imu->grab(imu_, poll_);
    message = sensors_.imu->last_error();
  } else {
    ImageStreamSource* src = image_source(sensors_, i);
    st = src->grab(frame_, poll_);
    message = src->last_error();
  }
  if (report != nullptr) {
    report->id = id;
    report->status = st;
    report->message = st == SourceStatus::Ok ? std::string() : message;
  }
  const bool has_data = id == StreamId::Imu ? !imu_.empty() : st == SourceStatus::Ok;
  skip_ = st == SourceStatus::NotYet ? c : -1;
  if (has_data) {
    have_last_[i] = true;
    last_[i] = id == StreamId::Imu ? imu_.back().stamp : frame_.stamp;
    pending_ = true;
    pending_id_ = c;
    imu_next_ = 0;
  }
  if (st == SourceStatus::Gone) {
    gone_[i] = true;
    // The sync hears of the loss only after the last samples went in, so windows close in order.
    mark_pending_[i] = true;
  }
  Step result = Step::Idle;
  if (pending_) {
    result = step(nullptr, arrival);
  } else {
    flush_gone(id);
  }
  if (result == Step::Idle && all_gone()) return Step::AllGone;
  return result;
}

void SensorPump::flush_gone(StreamId id) {
  const auto i = static_cast<std::size_t>(id);
  if (mark_pending_[i]) {
    mark_pending_[i] = false;
    sync_.mark_gone(id);
  }
}

}  // namespace trav::detail
