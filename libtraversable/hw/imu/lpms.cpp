#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include "traversable/errors.hpp"
#include "traversable/imu_backends.hpp"

namespace trav::hw {
namespace {

constexpr std::uint8_t kStart = 0x3A;
constexpr std::uint16_t kGetSensorData = 9;  // LP-BUS GET_SENSOR_DATA / GET_IMU_DATA
constexpr std::size_t kHeader = 7;           // start, id (2), command (2), length (2)
constexpr std::size_t kTrailer = 4;          // LRC (2), 0x0D, 0x0A

std::uint16_t u16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }

float f32(const std::uint8_t* p) {
  // LP-BUS floats are IEEE-754 little-endian, as is every host this targets.
  std::uint32_t bits = static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
                       (static_cast<std::uint32_t>(p[2]) << 16) |
                       (static_cast<std::uint32_t>(p[3]) << 24);
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

}  // namespace

std::vector<std::uint8_t> LpBusParser::encode(std::uint16_t sensor_id, std::uint16_t command,
                                              const std::vector<std::uint8_t>& data) {
  // Sized once and filled by index (GCC 12 misreports push_back/insert sequences here under -O3).
  std::vector<std::uint8_t> f(kHeader + data.size() + kTrailer);
  const auto len = static_cast<std::uint16_t>(data.size());
  f[0] = kStart;
  const std::uint16_t head[3] = {sensor_id, command, len};
  for (std::size_t i = 0; i < 3; ++i) {
    f[1 + 2 * i] = static_cast<std::uint8_t>(head[i] & 0xFF);
    f[2 + 2 * i] = static_cast<std::uint8_t>(head[i] >> 8);
  }
  std::copy(data.begin(), data.end(), f.begin() + static_cast<std::ptrdiff_t>(kHeader));
  std::uint16_t lrc = 0;
  for (std::size_t i = 1; i < kHeader + data.size(); ++i)
    lrc = static_cast<std::uint16_t>(lrc + f[i]);
  const std::size_t t = kHeader + data.size();
  f[t] = static_cast<std::uint8_t>(lrc & 0xFF);
  f[t + 1] = static_cast<std::uint8_t>(lrc >> 8);
  f[t + 2] = 0x0D;
  f[t + 3] = 0x0A;
  return f;
}

void LpBusParser::feed(const std::uint8_t* bytes, std::size_t n, std::vector<LpBusPacket>& out) {
  out.clear();
  buf_.insert(buf_.end(), bytes, bytes + n);
  std::size_t pos = 0;
  for (;;) {
    // Resync: skip to the next start byte.
    std::size_t start = pos;
    while (start < buf_.size() && buf_[start] != kStart) ++start;
    skipped_bytes_ += start - pos;
    pos = start;
    if (buf_.size() - pos < kHeader) break;
    const std::uint8_t* h = buf_.data() + pos;
    const std::size_t len = u16(h + 5);
    if (len > kMaxData) {
      ++framing_errors_;
      ++pos;  // a data byte that happened to be 0x3A: rescan after it
      continue;
    }
    if (buf_.size() - pos < kHeader + len + kTrailer) break;  // wait for the rest
    std::uint16_t lrc = 0;
    for (std::size_t i = 1; i < kHeader + len; ++i) lrc = static_cast<std::uint16_t>(lrc + h[i]);
    const std::uint8_t* t = h + kHeader + len;
    if (t[2] != 0x0D || t[3] != 0x0A) {
      ++framing_errors_;
      ++pos;
      continue;
    }
    if (u16(t) != lrc) {
      ++checksum_errors_;
      ++pos;
      continue;
    }
    LpBusPacket p;
    p.sensor_id = u16(h + 1);
    p.command = u16(h + 3);
    p.data.assign(h + kHeader, h + kHeader + len);
    out.push_back(std::move(p));
    pos += kHeader + len + kTrailer;
  }
  buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(pos));
}

std::vector<std::string> LpmsSource::Params::validate() const {
  std::vector<std::string> problems;
  std::ostringstream os;
  if ((fields & kAccel) == 0) problems.push_back("LpmsSource::Params::fields: must include kAccel");
  if (fields >= (1u << 7)) {
    os << "LpmsSource::Params::fields = " << fields << ": unknown bits (valid: 0..127)";
    problems.push_back(os.str());
    os.str("");
  }
  if (!(timestamp_tick_s > 0.0 && timestamp_tick_s <= 1.0)) {
    os << "LpmsSource::Params::timestamp_tick_s = " << timestamp_tick_s << ": must be in (0, 1]";
    problems.push_back(os.str());
    os.str("");
  }
  if (!(std::abs(accel_scale) > 0.0) || !std::isfinite(accel_scale)) {
    os << "LpmsSource::Params::accel_scale = " << accel_scale << ": must be finite and non-zero";
    problems.push_back(os.str());
  }
  return problems;
}

std::size_t LpmsSource::payload_size(std::uint32_t fields) {
  std::size_t floats = 0;
  if (fields & kGyro) floats += 3;
  if (fields & kAccel) floats += 3;
  if (fields & kMag) floats += 3;
  if (fields & kAngularVelocity) floats += 3;
  if (fields & kQuaternion) floats += 4;
  if (fields & kEuler) floats += 3;
  if (fields & kLinearAccel) floats += 3;
  return 4 + 4 * floats;
}

namespace {
LpmsSource::Params checked(LpmsSource::Params p) {
  throw_if_problems("LpmsSource", p.validate());
  return p;
}
}  // namespace

LpmsSource::LpmsSource(const std::string& path, Params params)
    : params_(checked(std::move(params))), port_(path, params_.baud) {
  rx_.resize(4096);
}

SourceStatus LpmsSource::do_grab(std::vector<ImuSample>& out, std::chrono::nanoseconds timeout) {
  std::size_t got = 0;
  const SerialPort::Read r = port_.read(rx_.data(), rx_.size(), got, timeout);
  if (r == SerialPort::Read::Error) {
    set_error(describe() + ": read failed: " + port_.error());
    return SourceStatus::Error;
  }
  const Timestamp arrival = steady_now();
  if (got > 0)
    parser_.feed(rx_.data(), got, packets_);
  else
    packets_.clear();
  const std::size_t expected = payload_size(params_.fields);
  const float deg = static_cast<float>(M_PI / 180.0);
  for (const LpBusPacket& p : packets_) {
    if ((params_.sensor_id != 0xFFFF && p.sensor_id != params_.sensor_id) ||
        p.command != kGetSensorData || p.data.size() != expected) {
      ++bad_layout_;
      continue;
    }
    const std::uint8_t* d = p.data.data();
    const std::uint32_t tick =
        static_cast<std::uint32_t>(d[0]) | (static_cast<std::uint32_t>(d[1]) << 8) |
        (static_cast<std::uint32_t>(d[2]) << 16) | (static_cast<std::uint32_t>(d[3]) << 24);
    if (have_tick_ && tick < last_tick_ && last_tick_ - tick > 0x80000000u)
      ++tick_epoch_;  // u32 wrap
    have_tick_ = true;
    last_tick_ = tick;
    d += 4;
    ImuSample s;
    auto vec3 = [&]() {
      Eigen::Vector3f v(f32(d), f32(d + 4), f32(d + 8));
      d += 12;
      return v;
    };
    if (params_.fields & kGyro) {
      s.gyro = vec3() * (params_.gyro_in_degrees ? deg : 1.f);
      s.has_gyro = true;
    }
    if (params_.fields & kAccel) s.accel = vec3() * static_cast<float>(params_.accel_scale);
    if (params_.fields & kMag) d += 12;
    if (params_.fields & kAngularVelocity) d += 12;
    if (params_.fields & kQuaternion) {
      last_q_ = Eigen::Quaternionf(f32(d), f32(d + 4), f32(d + 8), f32(d + 12));
      d += 16;
    }
    const double device_s =
        (static_cast<double>(tick_epoch_) * 4294967296.0 + tick) * params_.timestamp_tick_s;
    s.stamp = params_.use_device_clock ? clock_.map(from_seconds(device_s), arrival) : arrival;
    // Several packets read at once share an arrival time; keep their order in the stamps.
    if (!out.empty() && s.stamp <= out.back().stamp) s.stamp = out.back().stamp + 1;
    out.push_back(s);
  }
  if (r == SerialPort::Read::Closed) {
    set_error(describe() + ": device disconnected (" + port_.error() + ")");
    return SourceStatus::Gone;
  }
  return out.empty() ? SourceStatus::NotYet : SourceStatus::Ok;
}

}  // namespace trav::hw
