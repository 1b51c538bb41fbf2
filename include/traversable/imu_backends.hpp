#pragma once
/// \file imu_backends.hpp
/// IMU backends (target trav::hw), each an ImuSource:
///  - LpmsSource: LP-Research LPMS-CURS2 streaming LP-BUS binary packets over a serial port;
///  - Mpu6050Source: InvenSense MPU-6050 over Linux i2c-dev, reading its FIFO, behind a small
///    RegisterBus interface so a fake register map can stand in for the chip;
///  - TextImuSource: lines "timestamp ax ay az [gx gy gz]" over a serial port, or from a log file.
/// Serial ports are opened with termios (raw 8N1, no flow control); a path that is not a terminal
/// (a log file, a FIFO) is read as it is. A closed peer (USB unplugged, pty master closed, end of a
/// file) answers Gone.
///
/// What was tested against what: docs/live.md (pseudo-terminals and fake register maps only; no
/// real device was attached when these were written).

#include <array>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "traversable/hw_export.hpp"
#include "traversable/sensor_source.hpp"

namespace trav::hw {

/// A serial device (or any readable path) opened non-blocking, read with poll() and a timeout.
class TRAV_HW_EXPORT SerialPort {
 public:
  /// `baud` one of 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600 (ignored when the
  /// path is not a terminal). Throws InputError naming the path and the OS error.
  SerialPort(const std::string& path, int baud);
  ~SerialPort();
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  enum class Read { Data, Timeout, Closed, Error };
  /// Reads at most `capacity` bytes into `buf` within `timeout`; `got` is set to the count.
  Read read(std::uint8_t* buf, std::size_t capacity, std::size_t& got,
            std::chrono::nanoseconds timeout);
  /// Writes every byte or returns false.
  bool write(const std::uint8_t* data, std::size_t n);
  const std::string& path() const { return path_; }
  /// The last OS error text (after Read::Error / Closed).
  const std::string& error() const { return error_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::string error_;
};

/// LP-BUS frame: 0x3A, sensor id (u16 LE), command (u16 LE), data length (u16 LE), data,
/// LRC (u16 LE) = sum of the id, command, length and data bytes, 0x0D 0x0A.
/// (LP-Research, "LPMS Communication Protocol", LP-BUS packet format, lp-research.atlassian.net
/// wiki page 1100480628.)
struct LpBusPacket {
  std::uint16_t sensor_id = 0;
  std::uint16_t command = 0;
  std::vector<std::uint8_t> data;
};

/// Incremental LP-BUS parser: feed() bytes as they arrive (any split), complete packets come out.
/// Bytes before a start byte are skipped (resync); a bad LRC or terminator skips the start byte
/// and rescans, so a corrupt packet costs only itself.
class TRAV_HW_EXPORT LpBusParser {
 public:
  /// Longest data field accepted, bytes; a longer length field means a false start byte.
  static constexpr std::size_t kMaxData = 512;
  /// Appends `n` bytes; returns the packets completed, in order, into `out` (cleared first).
  void feed(const std::uint8_t* bytes, std::size_t n, std::vector<LpBusPacket>& out);
  std::uint64_t checksum_errors() const { return checksum_errors_; }
  std::uint64_t framing_errors() const { return framing_errors_; }  ///< bad terminator or length
  std::uint64_t skipped_bytes() const { return skipped_bytes_; }    ///< garbage before a start byte
  /// Builds a well-formed frame (tests, and the GET/SET commands a host sends).
  static std::vector<std::uint8_t> encode(std::uint16_t sensor_id, std::uint16_t command,
                                          const std::vector<std::uint8_t>& data);

 private:
  std::vector<std::uint8_t> buf_;
  std::uint64_t checksum_errors_ = 0, framing_errors_ = 0, skipped_bytes_ = 0;
};

/// LPMS-CURS2 in streaming mode. Every GET_SENSOR_DATA (command 9) packet carries, as 32-bit
/// little-endian floats after a u32 timestamp, the fields enabled with the sensor's transmit-data
/// setting, in the order of LP-Research's LPMS-URS2 output description (LPMS ASCII format page):
/// gyro (3), accelerometer (3), magnetometer (3), angular velocity (3), quaternion (w x y z),
/// Euler angles (3), linear acceleration (3). Params::fields must match the sensor's setting.
class TRAV_HW_EXPORT LpmsSource final : public ImuSource {
 public:
  enum Field : std::uint32_t {
    kGyro = 1u << 0,
    kAccel = 1u << 1,
    kMag = 1u << 2,
    kAngularVelocity = 1u << 3,
    kQuaternion = 1u << 4,
    kEuler = 1u << 5,
    kLinearAccel = 1u << 6,
  };
  struct Params {
    int baud = 115200;            ///< serial rate, see SerialPort
    std::uint16_t sensor_id = 1;  ///< packets from other ids are ignored; 0xFFFF = any
    std::uint32_t fields = kGyro | kAccel | kQuaternion;  ///< must include kAccel
    double timestamp_tick_s = 0.002;                      ///< seconds per timestamp count, (0, 1]
    /// m/s^2 per accelerometer unit: the sensor reports g. Negative if the firmware reports gravity
    /// as -1 g at rest (ImuSample wants +g up, specific force).
    double accel_scale = 9.80665;
    bool gyro_in_degrees = true;  ///< LPMS default output is deg/s; false = rad/s
    /// Stamp samples with the device clock mapped onto the steady clock (true) or with the
    /// arrival time (false).
    bool use_device_clock = true;
    std::vector<std::string> validate() const;
  };
  /// Opens the port. Throws ConfigError (Params) or InputError (port).
  LpmsSource(const std::string& path, Params params);
  std::string describe() const override { return "lpms:" + port_.path(); }
  bool has_gyro() const override { return (params_.fields & kGyro) != 0; }
  const LpBusParser& parser() const { return parser_; }
  /// Packets whose length does not fit Params::fields, and packets with other commands.
  std::uint64_t bad_layout() const { return bad_layout_; }
  /// Orientation of the newest sample (identity when the quaternion field is off).
  Eigen::Quaternionf last_orientation() const { return last_q_; }
  /// Bytes of one GET_SENSOR_DATA payload for `fields`.
  static std::size_t payload_size(std::uint32_t fields);

 protected:
  SourceStatus do_grab(std::vector<ImuSample>& out, std::chrono::nanoseconds timeout) override;

 private:
  Params params_;
  SerialPort port_;
  LpBusParser parser_;
  DeviceClockMapper clock_;
  std::vector<std::uint8_t> rx_;
  std::vector<LpBusPacket> packets_;
  std::uint64_t bad_layout_ = 0;
  Eigen::Quaternionf last_q_ = Eigen::Quaternionf::Identity();
  std::uint32_t last_tick_ = 0;
  std::int64_t tick_epoch_ = 0;  // counts u32 timestamp wraps
  bool have_tick_ = false;
};

/// Register access to a device on a bus (I2C here). Addresses and values are the chip's.
class TRAV_HW_EXPORT RegisterBus {
 public:
  virtual ~RegisterBus() = default;
  /// Reads `n` consecutive registers from `reg` (the chip auto-increments; the FIFO register
  /// does not). False on a bus error.
  virtual bool read(std::uint8_t reg, std::uint8_t* out, std::size_t n) = 0;
  virtual bool write(std::uint8_t reg, std::uint8_t value) = 0;
  virtual std::string describe() const = 0;
};

/// /dev/i2c-N through the i2c-dev ioctl interface: one I2C_RDWR transaction (register address
/// write + repeated-start read) per read, a two-byte write per register write.
class TRAV_HW_EXPORT I2cDevBus final : public RegisterBus {
 public:
  /// Throws InputError naming the path and the OS error.
  I2cDevBus(const std::string& path, std::uint8_t address);
  ~I2cDevBus() override;
  bool read(std::uint8_t reg, std::uint8_t* out, std::size_t n) override;
  bool write(std::uint8_t reg, std::uint8_t value) override;
  std::string describe() const override;

 private:
  std::string path_;
  std::uint8_t address_;
  int fd_ = -1;
};

/// MPU-6050 register map (InvenSense RM-MPU-6000A-00 rev 4.2), the registers this backend uses.
namespace mpu6050 {
constexpr std::uint8_t kSmplrtDiv = 0x19;
constexpr std::uint8_t kConfig = 0x1A;
constexpr std::uint8_t kGyroConfig = 0x1B;
constexpr std::uint8_t kAccelConfig = 0x1C;
constexpr std::uint8_t kFifoEn = 0x23;
constexpr std::uint8_t kIntStatus = 0x3A;
constexpr std::uint8_t kUserCtrl = 0x6A;
constexpr std::uint8_t kPwrMgmt1 = 0x6B;
constexpr std::uint8_t kFifoCountH = 0x72;
constexpr std::uint8_t kFifoRW = 0x74;
constexpr std::uint8_t kWhoAmI = 0x75;
constexpr std::uint8_t kWhoAmIValue = 0x68;
constexpr std::uint8_t kFifoOflowInt = 0x10;       ///< INT_STATUS bit 4
constexpr std::uint8_t kUserCtrlFifoEn = 0x40;     ///< USER_CTRL bit 6
constexpr std::uint8_t kUserCtrlFifoReset = 0x04;  ///< USER_CTRL bit 2
constexpr std::uint8_t kFifoEnAccelGyro = 0x78;    ///< XG, YG, ZG, ACCEL -> 12 bytes per sample
constexpr std::size_t kFifoSize = 1024;            ///< bytes
constexpr std::size_t kBytesPerSample = 12;        ///< accel xyz, gyro xyz, int16 big-endian
}  // namespace mpu6050

class TRAV_HW_EXPORT Mpu6050Source final : public ImuSource {
 public:
  struct Params {
    int accel_range_g = 4;     ///< full scale, one of 2, 4, 8, 16 (16384..2048 LSB/g)
    int gyro_range_dps = 500;  ///< full scale, one of 250, 500, 1000, 2000 (131..16.4 LSB/(deg/s))
    int dlpf = 3;              ///< CONFIG.DLPF_CFG, [1, 6] (1 kHz internal rate)
    int sample_rate_hz = 200;  ///< [4, 1000]; 1000 / (1 + SMPLRT_DIV) must hit it exactly
    /// Consecutive bus errors after which the device counts as lost (Gone), [1, 100].
    int max_bus_errors = 3;
    std::vector<std::string> validate() const;
  };
  /// Checks WHO_AM_I, wakes the chip (PWR_MGMT_1 = PLL with X gyro), sets rate, filter and
  /// ranges, resets and enables the FIFO for accel + gyro. Throws ConfigError (Params) or
  /// InputError (no answer or not an MPU-6050).
  Mpu6050Source(std::unique_ptr<RegisterBus> bus, Params params);
  std::string describe() const override { return "mpu6050:" + bus_->describe(); }
  bool has_gyro() const override { return true; }
  std::uint64_t fifo_overflows() const { return overflows_; }
  double accel_lsb_per_g() const { return accel_lsb_; }
  double gyro_lsb_per_dps() const { return gyro_lsb_; }

 protected:
  SourceStatus do_grab(std::vector<ImuSample>& out, std::chrono::nanoseconds timeout) override;

 private:
  bool reset_fifo();
  SourceStatus bus_failure(const char* what);
  Params params_;
  std::unique_ptr<RegisterBus> bus_;
  double accel_lsb_ = 0, gyro_lsb_ = 0;
  Timestamp period_ = 0;
  Timestamp last_stamp_ = 0;
  int bus_errors_ = 0;
  std::uint64_t overflows_ = 0;
  std::vector<std::uint8_t> fifo_;
};

/// Lines "timestamp ax ay az [gx gy gz]" (seconds, m/s^2, rad/s); '#' starts a comment line. The
/// same format as a recording's imu.txt and TUM's accelerometer.txt.
class TRAV_HW_EXPORT TextImuSource final : public ImuSource {
 public:
  struct Params {
    int baud = 115200;  ///< when the path is a terminal
    /// true: the line's timestamp is device time, mapped onto the steady clock (a live serial
    /// device); false: used as it is (a log file being replayed).
    bool map_to_steady = true;
    std::vector<std::string> validate() const;
  };
  TextImuSource(const std::string& path, Params params);
  std::string describe() const override { return "imu-text:" + port_.path(); }
  bool has_gyro() const override { return has_gyro_; }
  std::uint64_t bad_lines() const { return bad_lines_; }

 protected:
  SourceStatus do_grab(std::vector<ImuSample>& out, std::chrono::nanoseconds timeout) override;

 private:
  bool parse_line(const std::string& line, ImuSample& s);
  Params params_;
  SerialPort port_;
  DeviceClockMapper clock_;
  std::string line_;
  std::vector<std::uint8_t> rx_;
  std::uint64_t bad_lines_ = 0;
  bool has_gyro_ = false;
};

}  // namespace trav::hw
