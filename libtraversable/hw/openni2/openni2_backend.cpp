#include "traversable/openni2_backend.hpp"

#include <OpenNI.h>

#include <algorithm>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "traversable/errors.hpp"

namespace trav::hw {
namespace {

void initialize_once() {
  if (openni::OpenNI::initialize() != openni::STATUS_OK) {
    throw InputError(std::string("openni2: initialisation failed: ") +
                     openni::OpenNI::getExtendedError());
  }
}

// The device is shared by its streams; it closes when the last stream goes.
struct DeviceHandle {
  openni::Device device;
  ~DeviceHandle() { device.close(); }
};

class OpenNI2Stream final : public ImageStreamSource {
 public:
  OpenNI2Stream(std::shared_ptr<DeviceHandle> dev, openni::SensorType sensor, StreamKind kind,
                const OpenNI2Params& p, const std::string& uri)
      : dev_(std::move(dev)), kind_(kind), uri_(uri) {
    const char* name = kind == StreamKind::Depth ? "depth" : "color";
    if (stream_.create(dev_->device, sensor) != openni::STATUS_OK) {
      throw InputError("openni2:" + uri + ": cannot create the " + name +
                       " stream: " + openni::OpenNI::getExtendedError());
    }
    const openni::SensorInfo& info = stream_.getSensorInfo();
    const openni::PixelFormat want =
        kind == StreamKind::Depth ? openni::PIXEL_FORMAT_DEPTH_1_MM : openni::PIXEL_FORMAT_RGB888;
    bool found = false;
    std::ostringstream offered;
    const auto& modes = info.getSupportedVideoModes();
    for (int i = 0; i < modes.getSize(); ++i) {
      const openni::VideoMode& m = modes[i];
      offered << (i ? ", " : "") << m.getResolutionX() << "x" << m.getResolutionY() << "@"
              << m.getFps() << " format " << static_cast<int>(m.getPixelFormat());
      if (!found && m.getResolutionX() == p.width && m.getResolutionY() == p.height &&
          m.getFps() == p.fps && m.getPixelFormat() == want) {
        found = stream_.setVideoMode(m) == openni::STATUS_OK;
      }
    }
    if (!found) {
      std::ostringstream os;
      os << "openni2:" << uri << ": the " << name << " stream offers no " << p.width << "x"
         << p.height << "@" << p.fps << " mode in the needed format; offered: " << offered.str();
      throw InputError(os.str());
    }
    // A worn camera must not mirror: the sonified left is the wearer's left.
    stream_.setMirroringEnabled(false);
    size_ = cv::Size(p.width, p.height);
  }
  ~OpenNI2Stream() override {
    stream_.stop();
    stream_.destroy();
  }
  void start() {
    if (stream_.start() != openni::STATUS_OK) {
      throw InputError("openni2:" + uri_ + ": cannot start the " + std::string(to_string(kind_)) +
                       " stream: " + openni::OpenNI::getExtendedError());
    }
  }
  StreamKind kind() const override { return kind_; }
  cv::Size frame_size() const override { return size_; }
  std::string describe() const override { return "openni2:" + uri_ + "/" + to_string(kind_); }

 protected:
  SourceStatus do_grab(StreamFrame& out, std::chrono::nanoseconds timeout) override {
    openni::VideoStream* streams[1] = {&stream_};
    int ready = -1;
    const int ms =
        static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(timeout).count());
    const openni::Status w = openni::OpenNI::waitForAnyStream(streams, 1, &ready, ms);
    if (w == openni::STATUS_TIME_OUT) return SourceStatus::NotYet;
    if (w != openni::STATUS_OK || stream_.readFrame(&frame_) != openni::STATUS_OK ||
        !frame_.isValid()) {
      set_error(describe() + ": device lost: " + openni::OpenNI::getExtendedError());
      return SourceStatus::Gone;
    }
    const Timestamp arrival = steady_now();
    const int w_px = frame_.getWidth(), h_px = frame_.getHeight();
    if (kind_ == StreamKind::Depth) {
      const cv::Mat raw(h_px, w_px, CV_16UC1, const_cast<void*>(frame_.getData()),
                        static_cast<std::size_t>(frame_.getStrideInBytes()));
      raw.convertTo(out.image, CV_32FC1, 0.001);  // 1 mm units -> metres, 0 stays 0
    } else {
      const cv::Mat raw(h_px, w_px, CV_8UC3, const_cast<void*>(frame_.getData()),
                        static_cast<std::size_t>(frame_.getStrideInBytes()));
      cv::cvtColor(raw, out.image, cv::COLOR_RGB2BGR);
    }
    out.right.release();
    out.sequence = static_cast<std::uint64_t>(frame_.getFrameIndex());
    // Device microseconds -> steady clock (min-filter on arrival - device).
    out.stamp = clock_.map(static_cast<Timestamp>(frame_.getTimestamp()) * 1000, arrival);
    out.stamp_str.clear();
    return SourceStatus::Ok;
  }

 private:
  std::shared_ptr<DeviceHandle> dev_;
  openni::VideoStream stream_;
  openni::VideoFrameRef frame_;
  StreamKind kind_;
  std::string uri_;
  cv::Size size_;
  DeviceClockMapper clock_;
};

}  // namespace

std::vector<std::string> OpenNI2Params::validate() const {
  std::vector<std::string> problems;
  std::ostringstream os;
  if (width <= 0 || height <= 0) {
    os << "OpenNI2Params::width x height = " << width << "x" << height << ": must be > 0";
    problems.push_back(os.str());
    os.str("");
  }
  if (fps <= 0 || fps > 120) {
    os << "OpenNI2Params::fps = " << fps << ": must be in (0, 120]";
    problems.push_back(os.str());
  }
  if (!color && !depth) problems.push_back("OpenNI2Params: neither color nor depth requested");
  return problems;
}

std::vector<std::string> openni2_device_uris() {
  initialize_once();
  openni::Array<openni::DeviceInfo> list;
  openni::OpenNI::enumerateDevices(&list);
  std::vector<std::string> uris;
  uris.reserve(static_cast<std::size_t>(list.getSize()));
  for (int i = 0; i < list.getSize(); ++i) uris.emplace_back(list[i].getUri());
  return uris;
}

OpenNI2Streams open_openni2(const OpenNI2Params& params) {
  throw_if_problems("open_openni2", params.validate());
  const std::vector<std::string> uris = openni2_device_uris();
  if (uris.empty()) {
    throw InputError(
        "openni2: no device connected (OpenNI2 found no Structure Sensor, Xtion or Kinect; check "
        "the "
        "USB cable and the udev permissions)");
  }
  std::string uri = params.uri.empty() ? uris.front() : params.uri;
  if (!params.uri.empty() && std::find(uris.begin(), uris.end(), params.uri) == uris.end()) {
    std::ostringstream os;
    os << "openni2: no device with URI " << params.uri << "; connected:";
    for (const std::string& u : uris) os << " " << u;
    throw InputError(os.str());
  }
  auto dev = std::make_shared<DeviceHandle>();
  if (dev->device.open(uri.c_str()) != openni::STATUS_OK) {
    throw InputError("openni2: cannot open device " + uri + ": " +
                     openni::OpenNI::getExtendedError());
  }
  OpenNI2Streams out;
  out.uri = uri;
  std::unique_ptr<OpenNI2Stream> depth, color;
  if (params.depth) {
    depth =
        std::make_unique<OpenNI2Stream>(dev, openni::SENSOR_DEPTH, StreamKind::Depth, params, uri);
  }
  if (params.color) {
    color =
        std::make_unique<OpenNI2Stream>(dev, openni::SENSOR_COLOR, StreamKind::Color, params, uri);
  }
  if (depth && color) {
    dev->device.setDepthColorSyncEnabled(true);
    if (params.registration &&
        dev->device.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR)) {
      out.registered = dev->device.setImageRegistrationMode(
                           openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) == openni::STATUS_OK;
    }
  }
  if (depth) depth->start();
  if (color) color->start();
  out.depth = std::move(depth);
  out.color = std::move(color);
  return out;
}

}  // namespace trav::hw
