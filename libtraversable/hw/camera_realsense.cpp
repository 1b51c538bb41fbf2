// Intel RealSense (D400 family) through librealsense2's C++ API: depth, colour, the left/right IR
// pair and the motion module, behind ImageStreamSource / ImuSource. Compiled only when
// find_package(realsense2) succeeded (see libtraversable/hw/CMakeLists.txt and docs/hardware.md).
//
// Where librealsense2 has the pipeline callback (`pipeline::start(config, callback)`, detected at
// compile time), frames arrive on librealsense's own thread (the library adds no thread of its
// own): the callback stamps each frame on arrival, maps the device timestamp onto the steady clock
// and queues the frame handle per stream; each stream's grab() waits on its queue. Older versions
// (2.13, the oldest this was compiled against: docs/hardware.md) have no pipeline callback; there
// the streams' grab() calls take turns polling the pipeline (`poll_for_frames`) on the caller's
// thread and hand every frameset to the same code. Images are converted in grab(), on the
// caller's thread, so librealsense's thread only queues handles (and aligns when asked).
#include "camera_realsense.hpp"

#include <librealsense2/rs.hpp>

#include <array>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>
#include <type_traits>
#include <utility>

#include "traversable/errors.hpp"

namespace trav::hw {
namespace {

// librealsense2 2.13's rs2::device and rs2::sensor declare a copy assignment but no copy
// constructor, so every copy of one warns with -Wdeprecated-copy (an error here); later versions
// declare both. The copies are the library's intended use (handles to a shared device).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wdeprecated-copy"
#endif

// Does this librealsense2 have pipeline::start(config, callback)? (Not in 2.13.)
template <typename Pipe, typename = void>
struct HasCallbackStart : std::false_type {};
template <typename Pipe>
struct HasCallbackStart<
    Pipe, std::void_t<decltype(std::declval<Pipe&>().start(std::declval<const rs2::config&>(),
                                                           std::declval<void (*)(rs2::frame)>()))>>
    : std::true_type {};

constexpr std::size_t kVideoQueue = 4;   // frames per video stream; the oldest is dropped beyond
constexpr std::size_t kImuQueue = 2048;  // samples, ~5 s of a 400 Hz gyro
enum Slot : std::size_t { kColor = 0, kDepth = 1, kStereo = 2 };

// One frame (or IR pair) waiting to be grabbed.
struct Item {
  rs2::frame a, b;  // b: the right IR image of a pair
  Timestamp stamp = 0;
  std::uint64_t number = 0;
};

// What the librealsense callback and the stream objects share.
struct Shared {
  std::mutex m;
  std::condition_variable cv;
  struct Video {
    bool wanted = false;
    std::deque<Item> q;
    DeviceClockMapper clock;
  };
  std::array<Video, 3> video;
  bool want_imu = false;
  std::deque<ImuSample> imu;
  DeviceClockMapper imu_clock;
  bool have_accel = false;
  Eigen::Vector3f accel = Eigen::Vector3f::Zero();
  bool gone = false;
  std::string gone_reason;
  std::string callback_error;  // what the last failed callback threw; reported by the next grab
  std::unique_ptr<rs2::align> align;  // touched only by the callback thread

  void push_video(Slot s, rs2::frame a, rs2::frame b, Timestamp arrival) {
    Item it;
    it.number = static_cast<std::uint64_t>(a.get_frame_number());
    const Timestamp device = device_ms_to_ns(a.get_timestamp());
    it.a = std::move(a);
    it.b = std::move(b);
    std::lock_guard<std::mutex> lock(m);
    Video& v = video[s];
    it.stamp = v.clock.map(device, arrival);
    v.q.push_back(std::move(it));
    if (v.q.size() > kVideoQueue) v.q.pop_front();  // live: fresh beats complete
  }

  // The motion module sends accel and gyro as separate frames at different rates; each gyro
  // sample goes out with the latest accel sample (the slower, smoother signal).
  void on_motion(rs2::motion_frame f, Timestamp arrival) {  // by value: non-const in 2.13
    const rs2_vector d = f.get_motion_data();
    const Eigen::Vector3f v(d.x, d.y, d.z);
    const rs2_stream type = f.get_profile().stream_type();
    const Timestamp device = device_ms_to_ns(f.get_timestamp());
    std::lock_guard<std::mutex> lock(m);
    if (type == RS2_STREAM_ACCEL) {
      accel = v;
      have_accel = true;
      return;
    }
    if (type != RS2_STREAM_GYRO || !have_accel || !want_imu) return;
    ImuSample s;
    s.stamp = imu_clock.map(device, arrival);
    s.accel = accel;
    s.gyro = v;
    s.has_gyro = true;
    imu.push_back(s);
    if (imu.size() > kImuQueue) imu.pop_front();
  }

  // Pull mode (no pipeline callback): set by open_realsense; grab() polls through it.
  rs2::pipeline* pull = nullptr;
  std::mutex pull_mutex;  // one poller at a time

  // Pull mode: until `ready()` (checked under m) or `deadline`, whichever capture thread holds
  // pull_mutex polls the pipeline and dispatches what arrives; the others wait on cv. Caller
  // holds `lock` (on m); returns ready().
  template <typename Ready>
  bool wait_pull(std::unique_lock<std::mutex>& lock, Timestamp deadline, Ready ready) {
    while (!ready()) {
      if (steady_now() >= deadline) return false;
      lock.unlock();
      {
        std::unique_lock<std::mutex> pl(pull_mutex, std::try_to_lock);
        if (pl.owns_lock()) {
          rs2::frameset fs;
          bool got = false;
          try {
            got = pull->poll_for_frames(&fs);
          } catch (const rs2::error& e) {
            std::lock_guard<std::mutex> g(m);
            gone = true;
            gone_reason = std::string("polling frames failed: ") + e.what();
          }
          if (got) {
            on_frame(fs);
          } else {
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
          }
        }
      }
      lock.lock();
      if (!ready()) cv.wait_for(lock, std::chrono::milliseconds(2));
    }
    return true;
  }

  // Waits (callback mode) or pulls (pull mode) until ready() or the timeout; caller holds lock.
  template <typename Ready>
  bool wait(std::unique_lock<std::mutex>& lock, std::chrono::nanoseconds timeout, Ready ready) {
    if (pull != nullptr) return wait_pull(lock, steady_now() + timeout.count(), ready);
    return cv.wait_for(lock, timeout, ready);
  }

  void on_frame(const rs2::frame& f) {
    const Timestamp arrival = steady_now();
    if (rs2::frameset fs = f.as<rs2::frameset>()) {
      for (const rs2::frame& x : fs) {
        if (rs2::motion_frame mf = x.as<rs2::motion_frame>()) on_motion(mf, arrival);
      }
      rs2::depth_frame depth = fs.get_depth_frame();
      rs2::video_frame color = fs.get_color_frame();
      if (depth && color && align) depth = align->process(fs).get_depth_frame();
      if (depth && video[kDepth].wanted) push_video(kDepth, depth, rs2::frame(), arrival);
      if (color && video[kColor].wanted) push_video(kColor, color, rs2::frame(), arrival);
      if (video[kStereo].wanted) {
        rs2::video_frame left = fs.get_infrared_frame(1), right = fs.get_infrared_frame(2);
        if (left && right) push_video(kStereo, left, right, arrival);
      }
    } else if (rs2::motion_frame mf = f.as<rs2::motion_frame>()) {
      on_motion(mf, arrival);
    }
    cv.notify_all();
  }
};

// The context and the running pipeline; stopped when the last stream goes.
struct Device {
  rs2::context ctx;
  rs2::pipeline pipe{ctx};
  bool started = false;
  ~Device() {
    // Replacing the callback releases what the old one captured before the context goes.
    try {
      ctx.set_devices_changed_callback([](rs2::event_information&) {});
      if (started) pipe.stop();
    } catch (const std::exception&) {
      // Destructors must not throw; a device already gone cannot be stopped and needs nothing.
    }
  }
};

cv::Mat wrap(const rs2::video_frame& f, int type) {
  return cv::Mat(f.get_height(), f.get_width(), type, const_cast<void*>(f.get_data()),
                 static_cast<std::size_t>(f.get_stride_in_bytes()));
}

class RealSenseStream final : public ImageStreamSource {
 public:
  RealSenseStream(std::shared_ptr<Device> dev, std::shared_ptr<Shared> sh, Slot slot,
                  StreamKind kind, cv::Size size, double depth_scale, std::string name)
      : dev_(std::move(dev)),
        sh_(std::move(sh)),
        slot_(slot),
        kind_(kind),
        size_(size),
        depth_scale_(depth_scale),
        name_(std::move(name)) {}
  StreamKind kind() const override { return kind_; }
  cv::Size frame_size() const override { return size_; }
  std::string describe() const override { return name_ + "/" + to_string(kind_); }

 protected:
  SourceStatus do_grab(StreamFrame& out, std::chrono::nanoseconds timeout) override {
    Item it;
    {
      std::unique_lock<std::mutex> lock(sh_->m);
      Shared::Video& v = sh_->video[slot_];
      if (!sh_->wait(lock, timeout, [&] { return !v.q.empty() || sh_->gone; })) {
        if (sh_->callback_error.empty()) return SourceStatus::NotYet;
        set_error(describe() + ": librealsense2 callback failed: " + sh_->callback_error);
        sh_->callback_error.clear();
        return SourceStatus::Error;
      }
      if (v.q.empty()) {
        set_error(describe() + ": " + sh_->gone_reason);
        return SourceStatus::Gone;
      }
      it = std::move(v.q.front());
      v.q.pop_front();
    }
    try {
      const rs2::video_frame a = it.a.as<rs2::video_frame>();
      switch (kind_) {
        case StreamKind::Depth:
          depth_to_metres(wrap(a, CV_16UC1), depth_scale_, out.image);
          break;
        case StreamKind::Color:
          wrap(a, CV_8UC3).copyTo(out.image);
          break;
        case StreamKind::Stereo:
          wrap(a, CV_8UC1).copyTo(out.image);
          wrap(it.b.as<rs2::video_frame>(), CV_8UC1).copyTo(out.right);
          break;
      }
    } catch (const std::exception& e) {
      set_error(describe() + ": frame " + std::to_string(it.number) + ": " + e.what());
      return SourceStatus::Error;
    }
    if (kind_ != StreamKind::Stereo) out.right.release();
    out.stamp = it.stamp;
    out.stamp_str.clear();
    out.sequence = it.number;
    return SourceStatus::Ok;
  }

 private:
  std::shared_ptr<Device> dev_;
  std::shared_ptr<Shared> sh_;
  Slot slot_;
  StreamKind kind_;
  cv::Size size_;
  double depth_scale_;
  std::string name_;
};

class RealSenseImu final : public ImuSource {
 public:
  RealSenseImu(std::shared_ptr<Device> dev, std::shared_ptr<Shared> sh, std::string name)
      : dev_(std::move(dev)), sh_(std::move(sh)), name_(std::move(name)) {}
  std::string describe() const override { return name_ + "/imu"; }
  bool has_gyro() const override { return true; }

 protected:
  SourceStatus do_grab(std::vector<ImuSample>& out, std::chrono::nanoseconds timeout) override {
    std::unique_lock<std::mutex> lock(sh_->m);
    if (!sh_->wait(lock, timeout, [&] { return !sh_->imu.empty() || sh_->gone; }))
      return SourceStatus::NotYet;
    if (sh_->imu.empty()) {
      set_error(describe() + ": " + sh_->gone_reason);
      return SourceStatus::Gone;
    }
    out.insert(out.end(), sh_->imu.begin(), sh_->imu.end());
    sh_->imu.clear();
    return SourceStatus::Ok;
  }

 private:
  std::shared_ptr<Device> dev_;
  std::shared_ptr<Shared> sh_;
  std::string name_;
};

// Starts streaming: with the callback where librealsense2 has it, else in pull mode (the streams'
// grab() polls). A template so that the branch this librealsense2 lacks is never instantiated.
template <typename Pipe>
rs2::pipeline_profile start_pipeline(Pipe& pipe, const rs2::config& cfg,
                                     const std::shared_ptr<Shared>& sh) {
  if constexpr (HasCallbackStart<Pipe>::value) {
    std::weak_ptr<Shared> weak_frames = sh;
    return pipe.start(cfg, [weak_frames](rs2::frame f) {
      std::shared_ptr<Shared> s = weak_frames.lock();
      if (!s) return;
      try {
        s->on_frame(f);
      } catch (const std::exception& e) {
        // Nothing may escape into librealsense's thread; the next grab sees a gap, not a crash.
        std::lock_guard<std::mutex> lock(s->m);
        s->callback_error = e.what();
      }
    });
  } else {
    rs2::pipeline_profile profile = pipe.start(cfg);
    sh->pull = &pipe;  // the Device (which owns pipe) outlives every stream holding sh
    return profile;
  }
}

std::string mode_text(const RealSenseParams& p) {
  std::ostringstream os;
  os << p.width << "x" << p.height << "@" << p.fps;
  return os.str();
}

}  // namespace

CameraStreams open_realsense(const RealSenseParams& p, LogSink* log) {
  std::vector<std::string> problems;
  if (p.width <= 0 || p.height <= 0)
    problems.push_back("realsense: width x height = " + mode_text(p) + ": must be > 0");
  if (p.fps <= 0 || p.fps > 300)
    problems.push_back("realsense: fps = " + std::to_string(p.fps) + ": must be in (0, 300]");
  if (!p.color && !p.depth && !p.ir)
    problems.push_back("realsense: none of color, depth, ir requested");
  throw_if_problems("open_realsense", problems);

  auto dev = std::make_shared<Device>();
  auto sh = std::make_shared<Shared>();
  std::string serial;
  try {
    const rs2::device_list list = dev->ctx.query_devices();
    const std::uint32_t n = list.size();
    if (n == 0) {
      throw InputError(
          "realsense: no device found (0 devices enumerated by librealsense2; check the USB 3 "
          "cable "
          "and the udev rules)");
    }
    std::vector<std::string> serials;
    rs2::device chosen;
    for (std::uint32_t i = 0; i < n; ++i) {
      rs2::device d = list[i];
      const std::string s = d.supports(RS2_CAMERA_INFO_SERIAL_NUMBER)
                                ? d.get_info(RS2_CAMERA_INFO_SERIAL_NUMBER)
                                : "";
      serials.push_back(s);
      if (!chosen && (p.serial.empty() || s == p.serial)) chosen = d;
    }
    if (!chosen) {
      std::string all;
      for (const std::string& s : serials) all += " " + s;
      throw InputError("realsense: no device with serial " + p.serial + " (" + std::to_string(n) +
                       " devices enumerated:" + all + ")");
    }
    serial = chosen.supports(RS2_CAMERA_INFO_SERIAL_NUMBER)
                 ? chosen.get_info(RS2_CAMERA_INFO_SERIAL_NUMBER)
                 : "";
    // A motion module is a sensor offering accel/gyro profiles (rs2::motion_sensor, the newer
    // way to ask, is not in 2.13).
    bool has_motion = false;
    for (const rs2::sensor& s : chosen.query_sensors()) {
      for (const rs2::stream_profile& sp : s.get_stream_profiles()) {
        has_motion = has_motion || sp.stream_type() == RS2_STREAM_ACCEL ||
                     sp.stream_type() == RS2_STREAM_GYRO;
      }
    }
    if (p.imu == RealSenseParams::Imu::Required && !has_motion) {
      throw InputError("realsense:" + serial +
                       ": imu=1 requested but this device has no motion module");
    }
    const bool imu = has_motion && p.imu != RealSenseParams::Imu::Off;

    rs2::config cfg;
    if (!serial.empty()) cfg.enable_device(serial);
    if (p.depth) cfg.enable_stream(RS2_STREAM_DEPTH, p.width, p.height, RS2_FORMAT_Z16, p.fps);
    if (p.color) cfg.enable_stream(RS2_STREAM_COLOR, p.width, p.height, RS2_FORMAT_BGR8, p.fps);
    if (p.ir) {
      cfg.enable_stream(RS2_STREAM_INFRARED, 1, p.width, p.height, RS2_FORMAT_Y8, p.fps);
      cfg.enable_stream(RS2_STREAM_INFRARED, 2, p.width, p.height, RS2_FORMAT_Y8, p.fps);
    }
    if (imu) {
      cfg.enable_stream(RS2_STREAM_ACCEL, RS2_FORMAT_MOTION_XYZ32F);
      cfg.enable_stream(RS2_STREAM_GYRO, RS2_FORMAT_MOTION_XYZ32F);
    }
    sh->video[kColor].wanted = p.color;
    sh->video[kDepth].wanted = p.depth;
    sh->video[kStereo].wanted = p.ir;
    sh->want_imu = imu;
    if (p.align && p.color && p.depth) sh->align = std::make_unique<rs2::align>(RS2_STREAM_COLOR);

    // An unplugged camera stops calling back; this turns the removal into Gone for every stream.
    const rs2::device watched = chosen;
    std::weak_ptr<Shared> weak = sh;
    dev->ctx.set_devices_changed_callback([weak, watched](rs2::event_information& info) {
      if (!info.was_removed(watched)) return;
      if (std::shared_ptr<Shared> s = weak.lock()) {
        {
          std::lock_guard<std::mutex> lock(s->m);
          s->gone = true;
          s->gone_reason = "device unplugged";
        }
        s->cv.notify_all();
      }
    });

    const rs2::pipeline_profile profile = start_pipeline(dev->pipe, cfg, sh);
    dev->started = true;

    const double scale =
        p.depth
            ? static_cast<double>(profile.get_device().first<rs2::depth_sensor>().get_depth_scale())
            : 0.001;
    const std::string name = "realsense:" + serial;
    const cv::Size size(p.width, p.height);
    CameraStreams out;
    if (p.depth) {
      out.depth =
          std::make_unique<RealSenseStream>(dev, sh, kDepth, StreamKind::Depth, size, scale, name);
      out.depth_hz = p.fps;
    }
    if (p.color) {
      out.color =
          std::make_unique<RealSenseStream>(dev, sh, kColor, StreamKind::Color, size, scale, name);
      out.color_hz = p.fps;
    }
    if (p.ir) {
      out.stereo = std::make_unique<RealSenseStream>(dev, sh, kStereo, StreamKind::Stereo, size,
                                                     scale, name);
      out.stereo_hz = p.fps;
    }
    if (imu) {
      out.imu = std::make_unique<RealSenseImu>(dev, sh, name);
      out.imu_hz = profile.get_stream(RS2_STREAM_GYRO).fps();
    }
    out.depth_registered = static_cast<bool>(sh->align);
    std::ostringstream os;
    os << name << ": " << mode_text(p) << (p.depth ? " depth" : "") << (p.color ? " colour" : "")
       << (p.ir ? " ir-pair" : "") << (imu ? " imu" : "") << ", depth scale " << scale << " m/unit"
       << (out.depth_registered ? ", depth aligned to colour" : "");
    log_to(log, LogLevel::Info, "camera", os.str());
    return out;
  } catch (const rs2::error& e) {
    throw InputError("realsense:" + serial + ": " + e.get_failed_function() + "(" +
                     e.get_failed_args() + "): " + e.what() + " (requested " + mode_text(p) + ")");
  }
}

}  // namespace trav::hw
