#include "traversable/sensor_source.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <thread>

#include "problems.hpp"
#include "traversable/errors.hpp"

namespace trav {

const char* to_string(SourceStatus status) {
  switch (status) {
    case SourceStatus::Ok:
      return "ok";
    case SourceStatus::NotYet:
      return "not_yet";
    case SourceStatus::Gone:
      return "gone";
    case SourceStatus::Error:
      return "error";
  }
  return "?";
}

const char* to_string(StreamKind kind) {
  switch (kind) {
    case StreamKind::Color:
      return "color";
    case StreamKind::Depth:
      return "depth";
    case StreamKind::Stereo:
      return "stereo";
  }
  return "?";
}

namespace {

int expected_type(StreamKind kind) {
  switch (kind) {
    case StreamKind::Color:
      return CV_8UC3;
    case StreamKind::Depth:
      return CV_32FC1;
    case StreamKind::Stereo:
      return CV_8UC1;
  }
  return -1;
}

// Sleeps until `due` (steady ns) but at most `timeout`; true when `due` was reached.
bool pace_until(Timestamp due, std::chrono::nanoseconds timeout) {
  const Timestamp now = steady_now();
  if (now >= due) return true;
  const Timestamp wait = std::min<Timestamp>(due - now, timeout.count());
  if (wait > 0) std::this_thread::sleep_for(std::chrono::nanoseconds(wait));
  return steady_now() >= due;
}

}  // namespace

SourceStatus ImageStreamSource::grab(StreamFrame& out, std::chrono::nanoseconds timeout) {
  if (gone_) return SourceStatus::Gone;
  const SourceStatus s = do_grab(out, timeout);
  if (s == SourceStatus::Gone) {
    gone_ = true;
    if (last_error_.empty()) last_error_ = describe() + ": stream gone";
    return s;
  }
  if (s != SourceStatus::Ok) return s;

  std::ostringstream problem;
  const int type = expected_type(kind());
  const cv::Size size = frame_size();
  if (out.image.empty()) {
    problem << "empty image";
  } else if (out.image.type() != type) {
    problem << to_string(kind()) << " image has OpenCV type " << out.image.type() << ", expected "
            << type;
  } else if (!size.empty() && out.image.size() != size) {
    problem << to_string(kind()) << " image is " << out.image.cols << "x" << out.image.rows
            << ", stream says " << size.width << "x" << size.height;
  } else if (kind() == StreamKind::Stereo &&
             (out.right.type() != type || out.right.size() != out.image.size())) {
    problem << "right stereo image missing or differing from the left one in size or type";
  } else if (have_last_ && out.stamp <= last_stamp_) {
    problem << "timestamp " << out.stamp << " ns does not follow the previous one (" << last_stamp_
            << " ns)";
  }
  const std::string p = problem.str();
  if (!p.empty()) {
    ++rejected_;
    last_error_ = describe() + ": " + p;
    return SourceStatus::Error;
  }
  have_last_ = true;
  last_stamp_ = out.stamp;
  return SourceStatus::Ok;
}

SourceStatus ImuSource::grab(std::vector<ImuSample>& out, std::chrono::nanoseconds timeout) {
  out.clear();
  if (gone_) return SourceStatus::Gone;
  const SourceStatus s = do_grab(out, timeout);
  if (s == SourceStatus::Gone) {
    gone_ = true;
    if (last_error_.empty()) last_error_ = describe() + ": stream gone";
  }
  // Gone may still come with the last samples read before the disconnect; check them too.
  std::size_t kept = 0;
  std::size_t removed = 0;
  for (std::size_t i = 0; i < out.size(); ++i) {
    const ImuSample& m = out[i];
    const bool finite = m.accel.allFinite() && (!m.has_gyro || m.gyro.allFinite());
    if (!finite || (have_last_ && m.stamp <= last_stamp_)) {
      ++removed;
      continue;
    }
    have_last_ = true;
    last_stamp_ = m.stamp;
    if (kept != i) out[kept] = m;
    ++kept;
  }
  out.resize(kept);
  if (removed > 0) {
    rejected_ += removed;
    std::ostringstream os;
    os << describe() << ": " << removed
       << " sample(s) with a non-increasing stamp or non-finite values removed";
    last_error_ = os.str();
  }
  if (s == SourceStatus::Ok && kept == 0)
    return removed > 0 ? SourceStatus::Error : SourceStatus::NotYet;
  return s;
}

namespace {
constexpr Timestamp kMaxTimestamp = std::numeric_limits<Timestamp>::max();
constexpr Timestamp kMinTimestamp = std::numeric_limits<Timestamp>::min();
Timestamp sat_sub(Timestamp a, Timestamp b) {
  Timestamp r = 0;
  if (__builtin_sub_overflow(a, b, &r)) return b < 0 ? kMaxTimestamp : kMinTimestamp;
  return r;
}
Timestamp sat_add(Timestamp a, Timestamp b) {
  Timestamp r = 0;
  if (__builtin_add_overflow(a, b, &r)) return b > 0 ? kMaxTimestamp : kMinTimestamp;
  return r;
}
}  // namespace

DeviceClockMapper::DeviceClockMapper() : DeviceClockMapper(Params{}) {}

std::vector<std::string> DeviceClockMapper::Params::validate() const {
  constexpr detail::Check check{"DeviceClockMapper::Params::"};
  std::vector<std::string> pr;
  check(pr, detail::in_range<std::size_t>(window, 1, 4096), "window", window, "in [1, 4096]");
  check(pr, reset_after > 0, "reset_after", reset_after, "> 0");
  return pr;
}

DeviceClockMapper::DeviceClockMapper(Params params) : params_(params) {
  throw_if_problems("DeviceClockMapper", params_.validate());
  diffs_.assign(params_.window, 0);
}

Timestamp DeviceClockMapper::map(Timestamp device, Timestamp arrival) {
  if (have_last_ && device < sat_sub(last_device_, params_.reset_after)) {
    // The device clock restarted: the old offsets describe another epoch.
    count_ = 0;
    next_ = 0;
    ++resets_;
  }
  have_last_ = true;
  last_device_ = device;
  // Saturating: a garbled device stamp (a large negative one, say) must not overflow; it is a
  // wrong offset for one window, never undefined behaviour.
  diffs_[next_] = sat_sub(arrival, device);
  next_ = (next_ + 1) % diffs_.size();
  count_ = std::min(count_ + 1, diffs_.size());
  // The window is small (<= 4096) and this runs once per sample; a linear scan keeps the memory
  // fixed and the code obvious.
  offset_ = *std::min_element(diffs_.begin(), diffs_.begin() + static_cast<std::ptrdiff_t>(count_));
  Timestamp out = sat_add(device, offset_);
  if (last_out_ != 0 && out <= last_out_)
    out = last_out_ == kMaxTimestamp ? last_out_ : last_out_ + 1;
  last_out_ = out;
  return out;
}

MemoryImageStream::MemoryImageStream(StreamKind kind, cv::Size size,
                                     std::vector<StreamFrame> frames)
    : MemoryImageStream(kind, size, std::move(frames), Params{}) {}

MemoryImageStream::MemoryImageStream(StreamKind kind, cv::Size size,
                                     std::vector<StreamFrame> frames, Params params)
    : kind_(kind), size_(size), frames_(std::move(frames)), params_(params) {
  throw_if_problems("MemoryImageStream", params_.validate());
}

std::vector<std::string> MemoryImageStream::Params::validate() const { return {}; }

std::string MemoryImageStream::describe() const { return std::string("mem:") + to_string(kind_); }

SourceStatus MemoryImageStream::do_grab(StreamFrame& out, std::chrono::nanoseconds timeout) {
  if (next_ >= frames_.size()) {
    if (params_.stall_at_end) {
      std::this_thread::sleep_for(timeout);
      return SourceStatus::NotYet;
    }
    set_error(describe() + ": end of frames");
    return SourceStatus::Gone;
  }
  const StreamFrame& f = frames_[next_];
  if (params_.realtime) {
    if (wall_start_ == 0) wall_start_ = steady_now();
    if (!pace_until(wall_start_ + (f.stamp - frames_.front().stamp), timeout))
      return SourceStatus::NotYet;
  }
  out.stamp = f.stamp;
  out.stamp_str = f.stamp_str;
  out.sequence = f.sequence;
  f.image.copyTo(out.image);
  if (f.right.empty()) {
    out.right.release();
  } else {
    f.right.copyTo(out.right);
  }
  ++next_;
  return SourceStatus::Ok;
}

MemoryImuSource::MemoryImuSource(std::vector<ImuSample> samples)
    : MemoryImuSource(std::move(samples), Params{}) {}

MemoryImuSource::MemoryImuSource(std::vector<ImuSample> samples, Params params)
    : samples_(std::move(samples)), params_(params) {
  throw_if_problems("MemoryImuSource", params_.validate());
}

std::vector<std::string> MemoryImuSource::Params::validate() const {
  constexpr detail::Check check{"MemoryImuSource::Params::"};
  std::vector<std::string> pr;
  // The upper bound keeps a typo (a negative number through size_t) from meaning "everything".
  check(pr, detail::in_range<std::size_t>(batch, 1, std::size_t{1} << 20), "batch", batch,
        "in [1, 1048576]");
  return pr;
}

bool MemoryImuSource::has_gyro() const { return !samples_.empty() && samples_.front().has_gyro; }

SourceStatus MemoryImuSource::do_grab(std::vector<ImuSample>& out,
                                      std::chrono::nanoseconds timeout) {
  if (next_ >= samples_.size()) {
    if (params_.stall_at_end) {
      std::this_thread::sleep_for(timeout);
      return SourceStatus::NotYet;
    }
    set_error(describe() + ": end of samples");
    return SourceStatus::Gone;
  }
  const std::size_t end = std::min(samples_.size(), next_ + params_.batch);
  if (params_.realtime) {
    if (wall_start_ == 0) wall_start_ = steady_now();
    if (!pace_until(wall_start_ + (samples_[end - 1].stamp - samples_.front().stamp), timeout)) {
      return SourceStatus::NotYet;
    }
  }
  out.insert(out.end(), samples_.begin() + static_cast<std::ptrdiff_t>(next_),
             samples_.begin() + static_cast<std::ptrdiff_t>(end));
  next_ = end;
  return SourceStatus::Ok;
}

}  // namespace trav
