#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <sstream>
#include <thread>

#include "traversable/errors.hpp"
#include "traversable/imu_backends.hpp"

namespace trav::hw {

I2cDevBus::I2cDevBus(const std::string& path, std::uint8_t address)
    : path_(path), address_(address) {
  fd_ = ::open(path.c_str(), O_RDWR | O_CLOEXEC);
  if (fd_ < 0) throw InputError("cannot open I2C bus " + path + ": " + std::strerror(errno));
}

I2cDevBus::~I2cDevBus() {
  if (fd_ >= 0) ::close(fd_);
}

bool I2cDevBus::read(std::uint8_t reg, std::uint8_t* out, std::size_t n) {
  // One combined transaction (write the register address, repeated start, read n bytes), so no
  // other master can slip in between and the FIFO is read in one burst.
  i2c_msg msgs[2]{};
  msgs[0].addr = address_;
  msgs[0].flags = 0;
  msgs[0].len = 1;
  msgs[0].buf = &reg;
  msgs[1].addr = address_;
  msgs[1].flags = I2C_M_RD;
  msgs[1].len = static_cast<__u16>(n);
  msgs[1].buf = out;
  i2c_rdwr_ioctl_data data{msgs, 2};
  return ::ioctl(fd_, I2C_RDWR, &data) == 2;
}

bool I2cDevBus::write(std::uint8_t reg, std::uint8_t value) {
  std::uint8_t buf[2]{reg, value};
  i2c_msg msg{};
  msg.addr = address_;
  msg.flags = 0;
  msg.len = 2;
  msg.buf = buf;
  i2c_rdwr_ioctl_data data{&msg, 1};
  return ::ioctl(fd_, I2C_RDWR, &data) == 1;
}

std::string I2cDevBus::describe() const {
  std::ostringstream os;
  os << path_ << "@0x" << std::hex << static_cast<int>(address_);
  return os.str();
}

std::vector<std::string> Mpu6050Source::Params::validate() const {
  std::vector<std::string> problems;
  std::ostringstream os;
  if (accel_range_g != 2 && accel_range_g != 4 && accel_range_g != 8 && accel_range_g != 16) {
    os << "Mpu6050Source::Params::accel_range_g = " << accel_range_g << ": must be 2, 4, 8 or 16";
    problems.push_back(os.str());
    os.str("");
  }
  if (gyro_range_dps != 250 && gyro_range_dps != 500 && gyro_range_dps != 1000 &&
      gyro_range_dps != 2000) {
    os << "Mpu6050Source::Params::gyro_range_dps = " << gyro_range_dps
       << ": must be 250, 500, 1000 or 2000";
    problems.push_back(os.str());
    os.str("");
  }
  if (dlpf < 1 || dlpf > 6) {
    os << "Mpu6050Source::Params::dlpf = " << dlpf << ": must be in [1, 6]";
    problems.push_back(os.str());
    os.str("");
  }
  if (sample_rate_hz < 4 || sample_rate_hz > 1000 || 1000 % sample_rate_hz != 0) {
    os << "Mpu6050Source::Params::sample_rate_hz = " << sample_rate_hz
       << ": must be in [4, 1000] and divide 1000 (1 kHz / (1 + SMPLRT_DIV))";
    problems.push_back(os.str());
    os.str("");
  }
  if (max_bus_errors < 1 || max_bus_errors > 100) {
    os << "Mpu6050Source::Params::max_bus_errors = " << max_bus_errors << ": must be in [1, 100]";
    problems.push_back(os.str());
  }
  return problems;
}

Mpu6050Source::Mpu6050Source(std::unique_ptr<RegisterBus> bus, Params params)
    : params_(params), bus_(std::move(bus)) {
  throw_if_problems("Mpu6050Source", params_.validate());
  if (!bus_) throw ConfigError("Mpu6050Source: no register bus given");
  namespace r = mpu6050;
  std::uint8_t who = 0;
  if (!bus_->read(r::kWhoAmI, &who, 1)) throw InputError(describe() + ": no answer to WHO_AM_I");
  if (who != r::kWhoAmIValue) {
    std::ostringstream os;
    os << describe() << ": WHO_AM_I = 0x" << std::hex << static_cast<int>(who)
       << ", expected 0x68 (not an MPU-6050)";
    throw InputError(os.str());
  }
  // Register values from the register map: FS_SEL / AFS_SEL sit in bits 4:3.
  const int afs = params_.accel_range_g == 2   ? 0
                  : params_.accel_range_g == 4 ? 1
                  : params_.accel_range_g == 8 ? 2
                                               : 3;
  const int fs = params_.gyro_range_dps == 250    ? 0
                 : params_.gyro_range_dps == 500  ? 1
                 : params_.gyro_range_dps == 1000 ? 2
                                                  : 3;
  accel_lsb_ = 16384.0 / static_cast<double>(1 << afs);
  static constexpr double kGyroLsb[4] = {131.0, 65.5, 32.8, 16.4};
  gyro_lsb_ = kGyroLsb[fs];
  period_ = kNanosPerSecond / params_.sample_rate_hz;
  const bool ok =
      bus_->write(r::kPwrMgmt1, 0x01) &&  // wake, clock from the X gyro PLL
      bus_->write(r::kSmplrtDiv, static_cast<std::uint8_t>(1000 / params_.sample_rate_hz - 1)) &&
      bus_->write(r::kConfig, static_cast<std::uint8_t>(params_.dlpf)) &&
      bus_->write(r::kGyroConfig, static_cast<std::uint8_t>(fs << 3)) &&
      bus_->write(r::kAccelConfig, static_cast<std::uint8_t>(afs << 3)) &&
      bus_->write(r::kFifoEn, r::kFifoEnAccelGyro) && reset_fifo();
  if (!ok) throw InputError(describe() + ": configuration writes failed");
  fifo_.resize(r::kFifoSize);
}

bool Mpu6050Source::reset_fifo() {
  namespace r = mpu6050;
  return bus_->write(r::kUserCtrl, r::kUserCtrlFifoReset) &&
         bus_->write(r::kUserCtrl, r::kUserCtrlFifoEn);
}

SourceStatus Mpu6050Source::bus_failure(const char* what) {
  ++bus_errors_;
  if (bus_errors_ >= params_.max_bus_errors) {
    set_error(describe() + ": device lost (" + std::to_string(bus_errors_) +
              " bus errors in a row, last: " + what + ")");
    return SourceStatus::Gone;
  }
  set_error(describe() + ": bus error reading " + what);
  return SourceStatus::Error;
}

SourceStatus Mpu6050Source::do_grab(std::vector<ImuSample>& out, std::chrono::nanoseconds timeout) {
  namespace r = mpu6050;
  std::uint8_t status = 0;
  if (!bus_->read(r::kIntStatus, &status, 1)) return bus_failure("INT_STATUS");
  if ((status & r::kFifoOflowInt) != 0) {
    // The FIFO wrapped: its content is no longer aligned to sample boundaries, so all of it is
    // discarded and the FIFO restarted. The gap shows up in SensorSync's health as missed samples.
    ++overflows_;
    if (!reset_fifo()) return bus_failure("USER_CTRL");
    bus_errors_ = 0;
    set_error(describe() + ": FIFO overflow, samples lost");
    return SourceStatus::Error;
  }
  std::uint8_t cnt[2]{};
  if (!bus_->read(r::kFifoCountH, cnt, 2)) return bus_failure("FIFO_COUNT");
  bus_errors_ = 0;
  const std::size_t count = static_cast<std::size_t>((cnt[0] << 8) | cnt[1]);
  const std::size_t n = std::min(count, r::kFifoSize) / r::kBytesPerSample;
  if (n == 0) {
    // Nothing yet: wait about one sample period (bounded by the caller's timeout) before saying so.
    std::this_thread::sleep_for(
        std::min<std::chrono::nanoseconds>(timeout, std::chrono::nanoseconds(period_)));
    return SourceStatus::NotYet;
  }
  const Timestamp arrival = steady_now();
  // The FIFO register does not auto-increment: a burst read of it returns consecutive FIFO bytes.
  // Chunks keep each I2C transfer short.
  const std::size_t bytes = n * r::kBytesPerSample;
  for (std::size_t off = 0; off < bytes;) {
    const std::size_t chunk = std::min<std::size_t>(bytes - off, 16 * r::kBytesPerSample);
    if (!bus_->read(r::kFifoRW, fifo_.data() + off, chunk)) return bus_failure("FIFO_R_W");
    off += chunk;
  }
  const float g = kGravity / static_cast<float>(accel_lsb_);
  const float w = static_cast<float>(M_PI / 180.0 / gyro_lsb_);
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint8_t* p = fifo_.data() + k * r::kBytesPerSample;
    auto s16 = [&](int i) {
      return static_cast<float>(static_cast<std::int16_t>((p[i] << 8) | p[i + 1]));
    };
    ImuSample s;
    s.accel = Eigen::Vector3f(s16(0), s16(2), s16(4)) * g;
    s.gyro = Eigen::Vector3f(s16(6), s16(8), s16(10)) * w;
    s.has_gyro = true;
    // The chip has no timestamps: the newest sample was taken just before the read, the others
    // one sample period apart before it.
    s.stamp = arrival - static_cast<Timestamp>(n - 1 - k) * period_;
    if (s.stamp <= last_stamp_) s.stamp = last_stamp_ + 1;
    last_stamp_ = s.stamp;
    out.push_back(s);
  }
  return SourceStatus::Ok;
}

}  // namespace trav::hw
