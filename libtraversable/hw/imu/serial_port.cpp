#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "traversable/errors.hpp"
#include "traversable/imu_backends.hpp"

namespace trav::hw {
namespace {

bool baud_constant(int baud, speed_t& out) {
  switch (baud) {
    case 9600:
      out = B9600;
      return true;
    case 19200:
      out = B19200;
      return true;
    case 38400:
      out = B38400;
      return true;
    case 57600:
      out = B57600;
      return true;
    case 115200:
      out = B115200;
      return true;
    case 230400:
      out = B230400;
      return true;
    case 460800:
      out = B460800;
      return true;
    case 921600:
      out = B921600;
      return true;
    default:
      return false;
  }
}

}  // namespace

SerialPort::SerialPort(const std::string& path, int baud) : path_(path) {
  speed_t speed{};
  if (!baud_constant(baud, speed)) {
    throw ConfigError("SerialPort " + path + ": baud = " + std::to_string(baud) +
                      ": must be one of 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600");
  }
  fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0 && errno == EACCES)
    fd_ = ::open(path.c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) throw InputError("cannot open serial port " + path + ": " + std::strerror(errno));
  if (::isatty(fd_) == 1) {
    termios tio{};
    if (::tcgetattr(fd_, &tio) != 0) {
      const std::string e = std::strerror(errno);
      ::close(fd_);
      throw InputError("cannot read terminal settings of " + path + ": " + e);
    }
    // Raw 8N1, no flow control, no echo or line processing: the IMUs send binary or plain lines.
    ::cfmakeraw(&tio);
    tio.c_cflag |= CLOCAL | CREAD;
    tio.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | CSTOPB | PARENB);
    ::cfsetispeed(&tio, speed);
    ::cfsetospeed(&tio, speed);
    tio.c_cc[VMIN] = 0;
    tio.c_cc[VTIME] = 0;
    if (::tcsetattr(fd_, TCSANOW, &tio) != 0) {
      const std::string e = std::strerror(errno);
      ::close(fd_);
      throw InputError("cannot configure serial port " + path + ": " + e);
    }
  }
}

SerialPort::~SerialPort() {
  if (fd_ >= 0) ::close(fd_);
}

SerialPort::Read SerialPort::read(std::uint8_t* buf, std::size_t capacity, std::size_t& got,
                                  std::chrono::nanoseconds timeout) {
  got = 0;
  pollfd p{fd_, POLLIN, 0};
  const int ms =
      static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(timeout).count());
  const int r = ::poll(&p, 1, ms);
  if (r < 0) {
    if (errno == EINTR) return Read::Timeout;
    error_ = std::strerror(errno);
    return Read::Error;
  }
  if (r == 0) return Read::Timeout;
  // Read whatever is there first: a peer that wrote and then hung up still delivers its bytes.
  const ssize_t n = ::read(fd_, buf, capacity);
  if (n > 0) {
    got = static_cast<std::size_t>(n);
    return Read::Data;
  }
  if (n == 0) {
    error_ = "end of stream";
    return Read::Closed;
  }
  if (errno == EAGAIN || errno == EINTR) {
    if ((p.revents & (POLLHUP | POLLERR)) != 0) {
      error_ = "peer hung up";
      return Read::Closed;
    }
    return Read::Timeout;
  }
  // A pseudo-terminal whose master closed, or a USB adapter unplugged, reads EIO.
  error_ = std::strerror(errno);
  return errno == EIO || errno == ENXIO || errno == ENODEV ? Read::Closed : Read::Error;
}

bool SerialPort::write(const std::uint8_t* data, std::size_t n) {
  std::size_t done = 0;
  while (done < n) {
    const ssize_t w = ::write(fd_, data + done, n - done);
    if (w < 0) {
      if (errno == EAGAIN || errno == EINTR) {
        pollfd p{fd_, POLLOUT, 0};
        ::poll(&p, 1, 100);
        continue;
      }
      error_ = std::strerror(errno);
      return false;
    }
    done += static_cast<std::size_t>(w);
  }
  return true;
}

}  // namespace trav::hw
