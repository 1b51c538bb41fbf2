#include <cmath>
#include <cstdlib>
#include <sstream>

#include "traversable/errors.hpp"
#include "traversable/imu_backends.hpp"

namespace trav::hw {

namespace {

constexpr Timestamp kMaxTextImuSeconds = 4'000'000'000;

// Parses "[-]seconds[.fraction]" (|seconds| <= kMaxTextImuSeconds) exactly to nanoseconds: a double
// holds only ~0.2 us at today's epoch seconds (1.3e9), which would make 10 ms steps come out
// as 9.99987 ms.
bool parse_stamp(const char*& p, Timestamp& out) {
  while (*p == ' ' || *p == '\t') ++p;
  bool neg = false;
  if (*p == '-' || *p == '+') neg = *p++ == '-';
  if (*p < '0' || *p > '9') return false;
  Timestamp sec = 0;
  int digits = 0;
  while (*p >= '0' && *p <= '9') {
    if (++digits > 10) return false;
    sec = sec * 10 + (*p++ - '0');
  }
  // |stamp| <= 4e9 s keeps the nanoseconds (and DeviceClockMapper's arrival - device) in int64.
  if (sec > kMaxTextImuSeconds) return false;
  Timestamp frac = 0;
  int frac_digits = 0;
  if (*p == '.') {
    ++p;
    while (*p >= '0' && *p <= '9') {
      if (frac_digits < 9) {
        frac = frac * 10 + (*p - '0');
        ++frac_digits;
      }
      ++p;
    }
  }
  for (int i = frac_digits; i < 9; ++i) frac *= 10;
  if (*p != ' ' && *p != '\t') return false;
  out = (neg ? -1 : 1) * (sec * kNanosPerSecond + frac);
  return true;
}

}  // namespace

std::vector<std::string> TextImuSource::Params::validate() const { return {}; }

TextImuSource::TextImuSource(const std::string& path, Params params)
    : params_(params), port_(path, params.baud) {
  throw_if_problems("TextImuSource", params_.validate());
  rx_.resize(4096);
}

bool TextImuSource::parse_line(const std::string& line, ImuSample& s) {
  // strtod rather than streams: this runs per sample on a small CPU, and must accept exactly
  // 4 or 7 numbers with nothing else on the line.
  const char* p = line.c_str();
  Timestamp stamp = 0;
  if (!parse_stamp(p, stamp)) return false;
  double v[7];
  int k = 1;
  for (; k < 8; ++k) {
    char* end = nullptr;
    const double x = std::strtod(p, &end);
    if (end == p) break;
    if (k == 7 || !std::isfinite(x)) return false;
    v[k] = x;
    p = end;
  }
  while (*p == ' ' || *p == '\t' || *p == '\r') ++p;
  if (*p != '\0' || (k != 4 && k != 7)) return false;
  s.stamp = stamp;
  s.accel =
      Eigen::Vector3f(static_cast<float>(v[1]), static_cast<float>(v[2]), static_cast<float>(v[3]));
  s.has_gyro = k == 7;
  if (s.has_gyro)
    s.gyro = Eigen::Vector3f(static_cast<float>(v[4]), static_cast<float>(v[5]),
                             static_cast<float>(v[6]));
  return true;
}

SourceStatus TextImuSource::do_grab(std::vector<ImuSample>& out, std::chrono::nanoseconds timeout) {
  std::size_t got = 0;
  const SerialPort::Read r = port_.read(rx_.data(), rx_.size(), got, timeout);
  if (r == SerialPort::Read::Error) {
    set_error(describe() + ": read failed: " + port_.error());
    return SourceStatus::Error;
  }
  const Timestamp arrival = steady_now();
  for (std::size_t i = 0; i < got; ++i) {
    const char c = static_cast<char>(rx_[i]);
    if (c != '\n') {
      // A line longer than any valid one is garbage (a wrong baud rate); drop it early.
      if (line_.size() < 256) line_.push_back(c);
      continue;
    }
    std::size_t b = line_.find_first_not_of(" \t\r");
    if (b != std::string::npos && line_[b] != '#') {
      ImuSample s;
      if (parse_line(line_, s)) {
        if (params_.map_to_steady) s.stamp = clock_.map(s.stamp, arrival);
        has_gyro_ = has_gyro_ || s.has_gyro;
        out.push_back(s);
      } else {
        ++bad_lines_;
      }
    }
    line_.clear();
  }
  if (r == SerialPort::Read::Closed) {
    set_error(describe() + ": " + port_.error());
    return SourceStatus::Gone;
  }
  return out.empty() ? SourceStatus::NotYet : SourceStatus::Ok;
}

}  // namespace trav::hw
