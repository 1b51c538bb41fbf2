// libFuzzer: MPU-6050 register reads. A fake I2C bus answers every read (WHO_AM_I, FIFO count,
// FIFO data, interrupt status) with the next input bytes, and fails a transfer when the input says
// so; Mpu6050Source must configure, read and recover without crashing or emitting bad samples.

#include <chrono>
#include <cstring>
#include <memory>
#include <vector>

#include "traversable/errors.hpp"
#include "traversable/imu_backends.hpp"

namespace {

class FuzzBus final : public trav::hw::RegisterBus {
 public:
  FuzzBus(const std::uint8_t* d, std::size_t n) : d_(d), n_(n) {}
  bool read(std::uint8_t reg, std::uint8_t* out, std::size_t n) override {
    if (reg == trav::hw::mpu6050::kWhoAmI && first_who_) {
      first_who_ = false;  // let configuration succeed most of the time, then anything goes
      out[0] = trav::hw::mpu6050::kWhoAmIValue;
      return true;
    }
    if (pos_ < n_ && d_[pos_] == 0xEE) {  // a failed transfer
      ++pos_;
      return false;
    }
    for (std::size_t i = 0; i < n; ++i) out[i] = pos_ < n_ ? d_[pos_++] : 0;
    return true;
  }
  bool write(std::uint8_t, std::uint8_t) override { return true; }
  std::string describe() const override { return "fuzz-i2c"; }
  bool exhausted() const { return pos_ >= n_; }

 private:
  const std::uint8_t* d_;
  std::size_t n_;
  std::size_t pos_ = 0;
  bool first_who_ = true;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  auto bus = std::make_unique<FuzzBus>(data, size);
  FuzzBus* raw = bus.get();
  try {
    trav::hw::Mpu6050Source src(std::move(bus), trav::hw::Mpu6050Source::Params{});
    std::vector<trav::ImuSample> out;
    for (int n = 0; n < 200 && !raw->exhausted(); ++n) {
      const trav::SourceStatus s = src.grab(out, std::chrono::milliseconds(0));
      for (const trav::ImuSample& m : out) {
        if (!m.accel.allFinite() || !m.gyro.allFinite()) __builtin_trap();
      }
      if (s == trav::SourceStatus::Gone) break;
    }
  } catch (const trav::ConfigError&) {
  } catch (const trav::InputError&) {
  }
  return 0;
}
