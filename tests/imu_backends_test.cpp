// IMU backends against pseudo-terminals (openpty) fed with synthetic byte streams, and the
// MPU-6050 against a fake register map. No real device is involved.
#include "traversable/imu_backends.hpp"

#include <fcntl.h>
#include <pty.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <deque>
#include <fstream>
#include <limits>
#include <thread>

#include "traversable/errors.hpp"

namespace trav::hw {
namespace {

using namespace std::chrono_literals;

// A pseudo-terminal: the backend opens `path` (the slave), the test writes into `master`.
struct Pty {
  int master = -1, slave = -1;
  std::string path;
  Pty() {
    char name[128] = {};
    if (::openpty(&master, &slave, name, nullptr, nullptr) != 0)
      throw std::runtime_error("openpty failed");
    path = name;
  }
  // Once the backend has the slave open the test's own slave fd is not needed; closing it means a
  // closed master is the only thing keeping the backend's reads going.
  void release_slave() {
    if (slave >= 0) ::close(slave);
    slave = -1;
  }
  void write(const std::vector<std::uint8_t>& bytes) const {
    ASSERT_EQ(::write(master, bytes.data(), bytes.size()), static_cast<ssize_t>(bytes.size()));
  }
  void write(const std::string& s) const { write(std::vector<std::uint8_t>(s.begin(), s.end())); }
  void close_master() {
    if (master >= 0) ::close(master);
    master = -1;
  }
  ~Pty() {
    close_master();
    release_slave();
  }
};

void put_f32(std::vector<std::uint8_t>& d, float f) {
  std::uint32_t b;
  std::memcpy(&b, &f, 4);
  for (int i = 0; i < 4; ++i) d.push_back(static_cast<std::uint8_t>((b >> (8 * i)) & 0xFF));
}

// GET_SENSOR_DATA payload for the default fields: tick, gyro (deg/s), accel (g), quaternion wxyz.
std::vector<std::uint8_t> lpms_packet(std::uint32_t tick, Eigen::Vector3f gyro_dps,
                                      Eigen::Vector3f accel_g, Eigen::Vector4f q_wxyz,
                                      std::uint16_t id = 1) {
  std::vector<std::uint8_t> d;
  for (int i = 0; i < 4; ++i) d.push_back(static_cast<std::uint8_t>((tick >> (8 * i)) & 0xFF));
  for (int i = 0; i < 3; ++i) put_f32(d, gyro_dps[i]);
  for (int i = 0; i < 3; ++i) put_f32(d, accel_g[i]);
  for (int i = 0; i < 4; ++i) put_f32(d, q_wxyz[i]);
  return LpBusParser::encode(id, 9, d);
}

std::vector<ImuSample> grab_n(ImuSource& src, std::size_t n, SourceStatus* last = nullptr) {
  std::vector<ImuSample> all, batch;
  SourceStatus s = SourceStatus::NotYet;
  for (int tries = 0; tries < 50 && all.size() < n; ++tries) {
    s = src.grab(batch, 20ms);
    all.insert(all.end(), batch.begin(), batch.end());
    if (s == SourceStatus::Gone) break;
  }
  if (last != nullptr) *last = s;
  return all;
}

TEST(LpBus, EncodedFrameHasTheDocumentedLayoutAndChecksum) {
  const std::vector<std::uint8_t> f = LpBusParser::encode(0x0201, 0x0009, {0x10, 0x20});
  const std::vector<std::uint8_t> expected{
      0x3A, 0x01, 0x02, 0x09, 0x00, 0x02, 0x00, 0x10, 0x20,
      // LRC = 0x01 + 0x02 + 0x09 + 0x00 + 0x02 + 0x00 + 0x10 + 0x20
      0x3E, 0x00, 0x0D, 0x0A};
  EXPECT_EQ(f, expected);
}

TEST(LpmsSource, DecodesValidPacketsIntoSiUnits) {
  Pty pty;
  LpmsSource src(pty.path, LpmsSource::Params{});
  pty.release_slave();
  std::vector<std::uint8_t> bytes;
  for (std::uint32_t k = 0; k < 5; ++k) {
    const auto p = lpms_packet(100 + 5 * k, {90.f, 0.f, -45.f}, {0.f, 0.f, 1.f + 0.01f * k},
                               {1.f, 0.f, 0.f, 0.f});
    bytes.insert(bytes.end(), p.begin(), p.end());
  }
  pty.write(bytes);
  const std::vector<ImuSample> s = grab_n(src, 5);
  ASSERT_EQ(s.size(), 5u);
  for (std::size_t k = 0; k < s.size(); ++k) {
    EXPECT_NEAR(s[k].accel.z(), (1.f + 0.01f * static_cast<float>(k)) * 9.80665f, 1e-4f);
    EXPECT_NEAR(s[k].gyro.x(), static_cast<float>(M_PI / 2), 1e-5f);
    EXPECT_NEAR(s[k].gyro.z(), static_cast<float>(-M_PI / 4), 1e-5f);
    EXPECT_TRUE(s[k].has_gyro);
    if (k > 0) {
      EXPECT_GT(s[k].stamp, s[k - 1].stamp);
    }
  }
  EXPECT_NEAR(src.last_orientation().w(), 1.f, 1e-6f);
  EXPECT_EQ(src.parser().checksum_errors(), 0u);
}

TEST(LpmsSource, CorruptedChecksumsAreSkippedAndCounted) {
  Pty pty;
  LpmsSource src(pty.path, LpmsSource::Params{});
  pty.release_slave();
  std::vector<std::uint8_t> bytes;
  for (std::uint32_t k = 0; k < 4; ++k) {
    auto p = lpms_packet(10 * k, {0.f, 0.f, 0.f}, {0.f, 0.f, static_cast<float>(k)},
                         {1.f, 0.f, 0.f, 0.f});
    if (k == 1) p[20] ^= 0x40;  // a flipped bit inside the data
    bytes.insert(bytes.end(), p.begin(), p.end());
  }
  pty.write(bytes);
  const std::vector<ImuSample> s = grab_n(src, 3);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_NEAR(s[0].accel.z(), 0.f, 1e-6f);
  EXPECT_NEAR(s[1].accel.z(), 2.f * 9.80665f, 1e-4f);
  EXPECT_NEAR(s[2].accel.z(), 3.f * 9.80665f, 1e-4f);
  EXPECT_EQ(src.parser().checksum_errors(), 1u);
}

TEST(LpmsSource, APacketSplitAcrossWritesComesOutOnceComplete) {
  Pty pty;
  LpmsSource src(pty.path, LpmsSource::Params{});
  pty.release_slave();
  const auto p = lpms_packet(7, {0.f, 0.f, 0.f}, {0.f, 1.f, 0.f}, {1.f, 0.f, 0.f, 0.f});
  std::vector<ImuSample> batch;
  const std::size_t cuts[] = {0, 3, 11, 40, p.size()};
  for (std::size_t i = 0; i + 1 < std::size(cuts); ++i) {
    pty.write(std::vector<std::uint8_t>(p.begin() + static_cast<std::ptrdiff_t>(cuts[i]),
                                        p.begin() + static_cast<std::ptrdiff_t>(cuts[i + 1])));
    const SourceStatus st = src.grab(batch, 50ms);
    if (i + 2 < std::size(cuts)) {
      EXPECT_EQ(st, SourceStatus::NotYet) << "piece " << i;
      EXPECT_TRUE(batch.empty());
    } else {
      ASSERT_EQ(st, SourceStatus::Ok);
      ASSERT_EQ(batch.size(), 1u);
      EXPECT_NEAR(batch[0].accel.y(), 9.80665f, 1e-4f);
    }
  }
}

TEST(LpmsSource, GarbageBeforeAHeaderIsSkippedIncludingFalseStartBytes) {
  Pty pty;
  LpmsSource src(pty.path, LpmsSource::Params{});
  pty.release_slave();
  // 5 plain garbage bytes, then a false start (0x3A followed by an absurd length), then a packet.
  std::vector<std::uint8_t> bytes{0x00, 0xFF, 0x13, 0x37, 0x42, 0x3A,
                                  0x01, 0x00, 0x09, 0x00, 0xFF, 0x7F};
  const auto p = lpms_packet(1, {0.f, 0.f, 0.f}, {1.f, 0.f, 0.f}, {1.f, 0.f, 0.f, 0.f});
  bytes.insert(bytes.end(), p.begin(), p.end());
  pty.write(bytes);
  const std::vector<ImuSample> s = grab_n(src, 1);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_NEAR(s[0].accel.x(), 9.80665f, 1e-4f);
  EXPECT_EQ(src.parser().framing_errors(), 1u);
  EXPECT_EQ(src.parser().skipped_bytes(), 5u + 6u);  // the garbage and the false frame's header
}

TEST(LpmsSource, PacketsOfOtherSensorsOrCommandsAreIgnored) {
  Pty pty;
  LpmsSource src(pty.path, LpmsSource::Params{});
  pty.release_slave();
  std::vector<std::uint8_t> bytes =
      lpms_packet(1, {0.f, 0.f, 0.f}, {1.f, 0.f, 0.f}, {1.f, 0.f, 0.f, 0.f}, 2);
  const auto ack = LpBusParser::encode(1, 0, {});
  const auto ok = lpms_packet(2, {0.f, 0.f, 0.f}, {0.f, 0.f, 1.f}, {1.f, 0.f, 0.f, 0.f});
  bytes.insert(bytes.end(), ack.begin(), ack.end());
  bytes.insert(bytes.end(), ok.begin(), ok.end());
  pty.write(bytes);
  const std::vector<ImuSample> s = grab_n(src, 1);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_NEAR(s[0].accel.z(), 9.80665f, 1e-4f);
  EXPECT_EQ(src.bad_layout(), 2u);
}

TEST(LpmsSource, PeerClosedIsGoneAfterTheLastBytesAndStaysGone) {
  Pty pty;
  LpmsSource src(pty.path, LpmsSource::Params{});
  pty.release_slave();
  pty.write(lpms_packet(1, {0.f, 0.f, 0.f}, {0.f, 0.f, 1.f}, {1.f, 0.f, 0.f, 0.f}));
  std::vector<ImuSample> batch;
  ASSERT_EQ(src.grab(batch, 100ms), SourceStatus::Ok);
  EXPECT_EQ(batch.size(), 1u);
  pty.close_master();
  SourceStatus st = SourceStatus::NotYet;
  for (int i = 0; i < 10 && st != SourceStatus::Gone; ++i) st = src.grab(batch, 20ms);
  EXPECT_EQ(st, SourceStatus::Gone);
  EXPECT_NE(src.last_error().find("disconnected"), std::string::npos) << src.last_error();
  EXPECT_EQ(src.grab(batch, 20ms), SourceStatus::Gone);
}

TEST(LpmsSource, ParamsAndMissingPortAreReported) {
  LpmsSource::Params p;
  p.fields = LpmsSource::kGyro;
  p.timestamp_tick_s = 0;
  try {
    LpmsSource s("/dev/null", p);
    FAIL();
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("fields: must include kAccel"), std::string::npos) << m;
    EXPECT_NE(m.find("timestamp_tick_s = 0: must be in (0, 1]"), std::string::npos) << m;
  }
  try {
    LpmsSource s("/dev/ttyDOES_NOT_EXIST", LpmsSource::Params{});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open serial port /dev/ttyDOES_NOT_EXIST"),
              std::string::npos);
  }
  EXPECT_EQ(
      LpmsSource::payload_size(LpmsSource::kGyro | LpmsSource::kAccel | LpmsSource::kQuaternion),
      4u + 40u);
}

TEST(DeviceClockMapper, MinFilterRecoversTheOffsetDespiteTransportLatency) {
  DeviceClockMapper m;
  const Timestamp offset = 5 * kNanosPerSecond;
  // Latency 1..9 ms, the minimum (1 ms) seen every 10 samples.
  Timestamp worst = 0;
  for (Timestamp k = 0; k < 500; ++k) {
    const Timestamp device = k * 10'000'000;
    const Timestamp latency = 1'000'000 + ((k * 7) % 10) * 900'000;
    const Timestamp mapped = m.map(device, device + offset + latency);
    if (k >= 10) worst = std::max(worst, std::abs(mapped - (device + offset + 1'000'000)));
  }
  EXPECT_EQ(worst, 0) << "after 10 samples the min-filter has the 1 ms minimum latency";
  EXPECT_EQ(m.offset(), offset + 1'000'000);
  // A device reboot (clock back to 0) restarts the estimate.
  const Timestamp after = m.map(0, 20 * kNanosPerSecond);
  EXPECT_EQ(m.resets(), 1u);
  EXPECT_EQ(after, 20 * kNanosPerSecond);
}

// A fake MPU-6050 register file with a FIFO, behaving as the register map describes.
class FakeMpu final : public RegisterBus {
 public:
  std::array<std::uint8_t, 128> regs{};
  std::deque<std::uint8_t> fifo;
  bool overflowed = false;
  bool failing = false;
  std::vector<std::pair<std::uint8_t, std::uint8_t>> writes;
  FakeMpu() { regs[mpu6050::kWhoAmI] = mpu6050::kWhoAmIValue; }

  bool read(std::uint8_t reg, std::uint8_t* out, std::size_t n) override {
    if (failing) return false;
    if (reg == mpu6050::kFifoRW) {
      for (std::size_t i = 0; i < n; ++i) {
        if (fifo.empty()) return false;
        out[i] = fifo.front();
        fifo.pop_front();
      }
      return true;
    }
    if (reg == mpu6050::kIntStatus) {
      out[0] = static_cast<std::uint8_t>(regs[reg] | (overflowed ? mpu6050::kFifoOflowInt : 0));
      overflowed = false;  // INT_STATUS clears on read
      return n == 1;
    }
    if (reg == mpu6050::kFifoCountH) {
      out[0] = static_cast<std::uint8_t>(fifo.size() >> 8);
      out[1] = static_cast<std::uint8_t>(fifo.size() & 0xFF);
      return n == 2;
    }
    for (std::size_t i = 0; i < n; ++i) out[i] = regs[reg + i];
    return true;
  }
  bool write(std::uint8_t reg, std::uint8_t value) override {
    if (failing) return false;
    writes.emplace_back(reg, value);
    regs[reg] = value;
    if (reg == mpu6050::kUserCtrl && (value & mpu6050::kUserCtrlFifoReset)) fifo.clear();
    return true;
  }
  std::string describe() const override { return "fake"; }

  void add_sample(std::array<std::int16_t, 3> a, std::array<std::int16_t, 3> g) {
    if ((regs[mpu6050::kUserCtrl] & mpu6050::kUserCtrlFifoEn) == 0) return;
    for (std::int16_t v : {a[0], a[1], a[2], g[0], g[1], g[2]}) {
      fifo.push_back(static_cast<std::uint8_t>(static_cast<std::uint16_t>(v) >> 8));
      fifo.push_back(static_cast<std::uint8_t>(static_cast<std::uint16_t>(v) & 0xFF));
    }
    while (fifo.size() > mpu6050::kFifoSize) {
      fifo.pop_front();
      overflowed = true;
    }
  }
};

TEST(Mpu6050Source, ConfiguresRangesRateAndFifo) {
  auto bus = std::make_unique<FakeMpu>();
  FakeMpu* fake = bus.get();
  Mpu6050Source src(std::move(bus), Mpu6050Source::Params{});
  EXPECT_EQ(fake->regs[mpu6050::kPwrMgmt1], 0x01);
  EXPECT_EQ(fake->regs[mpu6050::kSmplrtDiv], 4);       // 1 kHz / (1 + 4) = 200 Hz
  EXPECT_EQ(fake->regs[mpu6050::kGyroConfig], 0x08);   // FS_SEL = 1: +-500 deg/s
  EXPECT_EQ(fake->regs[mpu6050::kAccelConfig], 0x08);  // AFS_SEL = 1: +-4 g
  EXPECT_EQ(fake->regs[mpu6050::kConfig], 3);
  EXPECT_EQ(fake->regs[mpu6050::kFifoEn], 0x78);
  EXPECT_EQ(fake->regs[mpu6050::kUserCtrl], mpu6050::kUserCtrlFifoEn);
  EXPECT_DOUBLE_EQ(src.accel_lsb_per_g(), 8192.0);
  EXPECT_DOUBLE_EQ(src.gyro_lsb_per_dps(), 65.5);
}

TEST(Mpu6050Source, ReadsTheFifoWithScaleFactorsAndEvenlySpacedStamps) {
  auto bus = std::make_unique<FakeMpu>();
  FakeMpu* fake = bus.get();
  Mpu6050Source src(std::move(bus), Mpu6050Source::Params{});
  for (int k = 0; k < 10; ++k)
    fake->add_sample({0, 4096, 8192}, {655, 0, static_cast<std::int16_t>(-131 * k)});
  std::vector<ImuSample> s;
  const Timestamp before = steady_now();
  ASSERT_EQ(src.grab(s, 10ms), SourceStatus::Ok);
  ASSERT_EQ(s.size(), 10u);
  EXPECT_NEAR(s[0].accel.y(), 0.5f * kGravity, 1e-4f);  // 4096 / 8192 LSB/g
  EXPECT_NEAR(s[0].accel.z(), kGravity, 1e-4f);
  EXPECT_NEAR(s[0].gyro.x(), 10.0 * M_PI / 180.0, 1e-5);      // 655 / 65.5 = 10 deg/s
  EXPECT_NEAR(s[9].gyro.z(), -9 * 2.0 * M_PI / 180.0, 1e-5);  // -1179 / 65.5 = -18 deg/s
  for (std::size_t k = 1; k < s.size(); ++k) EXPECT_EQ(s[k].stamp - s[k - 1].stamp, 5'000'000);
  EXPECT_GE(s.back().stamp, before);
  EXPECT_TRUE(fake->fifo.empty());
  EXPECT_EQ(src.grab(s, 1ms), SourceStatus::NotYet);
}

TEST(Mpu6050Source, FifoOverflowResetsTheFifoAndIsCounted) {
  auto bus = std::make_unique<FakeMpu>();
  FakeMpu* fake = bus.get();
  Mpu6050Source src(std::move(bus), Mpu6050Source::Params{});
  for (int k = 0; k < 100; ++k) fake->add_sample({1, 2, 3}, {4, 5, 6});  // 1200 bytes > 1024
  std::vector<ImuSample> s;
  EXPECT_EQ(src.grab(s, 1ms), SourceStatus::Error);
  EXPECT_TRUE(s.empty());
  EXPECT_EQ(src.fifo_overflows(), 1u);
  EXPECT_TRUE(fake->fifo.empty()) << "misaligned content is discarded";
  EXPECT_NE(src.last_error().find("FIFO overflow"), std::string::npos);
  fake->add_sample({0, 0, 8192}, {0, 0, 0});
  ASSERT_EQ(src.grab(s, 1ms), SourceStatus::Ok);
  ASSERT_EQ(s.size(), 1u);
  EXPECT_NEAR(s[0].accel.z(), kGravity, 1e-4f);
}

TEST(Mpu6050Source, BusErrorsBecomeGoneAfterTheLimit) {
  auto bus = std::make_unique<FakeMpu>();
  FakeMpu* fake = bus.get();
  Mpu6050Source src(std::move(bus), Mpu6050Source::Params{});
  fake->failing = true;
  std::vector<ImuSample> s;
  EXPECT_EQ(src.grab(s, 1ms), SourceStatus::Error);
  EXPECT_EQ(src.grab(s, 1ms), SourceStatus::Error);
  EXPECT_EQ(src.grab(s, 1ms), SourceStatus::Gone);
  EXPECT_NE(src.last_error().find("device lost"), std::string::npos) << src.last_error();
  fake->failing = false;
  EXPECT_EQ(src.grab(s, 1ms), SourceStatus::Gone) << "Gone is final";
}

TEST(Mpu6050Source, RejectsAnotherChipAndBadParams) {
  auto bus = std::make_unique<FakeMpu>();
  bus->regs[mpu6050::kWhoAmI] = 0x70;
  try {
    Mpu6050Source src(std::move(bus), Mpu6050Source::Params{});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("WHO_AM_I = 0x70, expected 0x68"), std::string::npos)
        << e.what();
  }
  Mpu6050Source::Params p;
  p.accel_range_g = 3;
  p.sample_rate_hz = 300;
  try {
    Mpu6050Source src(std::make_unique<FakeMpu>(), p);
    FAIL();
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("accel_range_g = 3: must be 2, 4, 8 or 16"), std::string::npos) << m;
    EXPECT_NE(m.find("sample_rate_hz = 300"), std::string::npos) << m;
  }
  EXPECT_THROW(I2cDevBus("/dev/i2c-99", 0x68), InputError);
}

TEST(TextImuSource, ParsesLinesSplitAcrossWritesAndCountsBadOnes) {
  Pty pty;
  TextImuSource::Params p;
  p.map_to_steady = false;
  TextImuSource src(pty.path, p);
  pty.release_slave();
  pty.write("# timestamp ax ay az gx gy gz\n10.000 0.1 9.8 0.2 0.01 0.02 0.03\r\n10.0");
  pty.write("05 0.1 9.7 0.2\nnot a line\n10.010 1 2 3 4 5\n10.015 0 9.81 0\n");
  const std::vector<ImuSample> s = grab_n(src, 3);
  ASSERT_EQ(s.size(), 3u);
  EXPECT_EQ(s[0].stamp, 10'000'000'000);
  EXPECT_TRUE(s[0].has_gyro);
  EXPECT_NEAR(s[0].gyro.z(), 0.03f, 1e-6f);
  EXPECT_EQ(s[1].stamp, 10'005'000'000);
  EXPECT_FALSE(s[1].has_gyro);
  EXPECT_NEAR(s[1].accel.y(), 9.7f, 1e-6f);
  EXPECT_EQ(s[2].stamp, 10'015'000'000);
  EXPECT_EQ(src.bad_lines(), 2u);  // "not a line" and the 6-number line
  EXPECT_TRUE(src.has_gyro());
}

TEST(TextImuSource, ReplaysALogFileWithItsOwnStampsThenGone) {
  const std::string path = ::testing::TempDir() + "imu_text_log.txt";
  {
    std::ofstream f(path);
    f << "1305031102.175304 -0.0386 -9.6973 -0.7549\n1305031102.185304 -0.0390 -9.7000 -0.7500\n";
  }
  TextImuSource::Params p;
  p.map_to_steady = false;
  TextImuSource src(path, p);
  SourceStatus last = SourceStatus::Ok;
  const std::vector<ImuSample> s = grab_n(src, 3, &last);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].stamp, Timestamp{1305031102175304000});  // exact, not via a double
  EXPECT_EQ(s[1].stamp - s[0].stamp, 10'000'000);
  EXPECT_NEAR(s[0].accel.y(), -9.6973f, 1e-5f);
  EXPECT_EQ(last, SourceStatus::Gone);
}

// Issue 14: one garbled line with a huge or hugely negative stamp overflowed int64 nanoseconds in
// the parser and in DeviceClockMapper (arrival - device). Now such a line is a bad line.
TEST(TextImuSource, StampsOutsideTheDocumentedRangeAreBadLines) {
  const std::string path = ::testing::TempDir() + "imu_text_huge.txt";
  {
    std::ofstream f(path);
    f << "10.000 0 9.8 0\n999999999999.999999999 0 9.8 0\n-99999999999 0 9.8 0\n4000000001 0 9.8 "
         "0\n"
         "-4000000000 0 9.8 0\n10.010 0 9.8 0\n";
  }
  TextImuSource::Params p;
  p.map_to_steady = true;  // through the clock mapper, as a live device
  TextImuSource src(path, p);
  SourceStatus last = SourceStatus::Ok;
  const std::vector<ImuSample> s = grab_n(src, 6, &last);
  EXPECT_EQ(src.bad_lines(), 3u);  // 12 digits, 11 digits, 4000000001 s
  EXPECT_EQ(last, SourceStatus::Gone);
}

TEST(DeviceClockMapper, ExtremeDeviceStampsSaturateInsteadOfOverflowing) {
  DeviceClockMapper m;
  const Timestamp big = std::numeric_limits<Timestamp>::max();
  const Timestamp small = std::numeric_limits<Timestamp>::min();
  // arrival - device = 1e9 - min saturates at max (it would wrap to min + 1e9), so the output is
  // min + max = -1 rather than a wrapped sum.
  EXPECT_EQ(m.map(small, 1'000'000'000), -1);
  EXPECT_EQ(m.offset(), big);
  // The min-filter takes the smaller difference 2e9 - max: the output is the arrival time again.
  EXPECT_EQ(m.map(big, 2'000'000'000), 2'000'000'000);
  EXPECT_EQ(m.resets(), 0u);
  // max -> 0 is a clock restart (last_device - reset_after does not overflow either).
  EXPECT_EQ(m.map(0, 3'000'000'000), 3'000'000'000);
  EXPECT_EQ(m.resets(), 1u);
}

TEST(TextImuSource, DisconnectIsGone) {
  Pty pty;
  TextImuSource src(pty.path, TextImuSource::Params{});
  pty.release_slave();
  pty.write("1.0 0 0 9.8\n");
  std::vector<ImuSample> batch;
  ASSERT_EQ(src.grab(batch, 100ms), SourceStatus::Ok);
  pty.close_master();
  SourceStatus st = SourceStatus::NotYet;
  for (int i = 0; i < 10 && st != SourceStatus::Gone; ++i) st = src.grab(batch, 20ms);
  EXPECT_EQ(st, SourceStatus::Gone);
}

}  // namespace
}  // namespace trav::hw
