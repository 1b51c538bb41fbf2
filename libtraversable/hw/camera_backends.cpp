// Camera URIs (open_camera), the depth conversion shared by the depth backends, and the
// side-by-side replay twin of the UVC stereo camera. See docs/hardware.md.
#include "traversable/camera_backends.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string_view>
#include <thread>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "camera_realsense.hpp"
#include "traversable/errors.hpp"
#include "traversable/openni2_backend.hpp"
#include "traversable/source_registry.hpp"
#include "traversable/uvc_stereo.hpp"

namespace trav::hw {
namespace {

namespace fs = std::filesystem;

// Every camera scheme open_camera knows, compiled in or not.
constexpr std::array<std::string_view, 4> kCameraSchemes = {"openni2", "uvc-stereo", "sbs",
                                                            "realsense"};

// Reads the options of one URI against the keys its backend knows; every problem is collected.
class Options {
 public:
  Options(const CameraUri& u, const std::string& uri, std::vector<std::string> known)
      : u_(u), uri_(uri), known_(std::move(known)) {
    for (const auto& [k, v] : u_.options) {
      if (std::find(known_.begin(), known_.end(), k) == known_.end()) {
        std::string list;
        for (const std::string& n : known_) list += (list.empty() ? "" : ", ") + n;
        problems_.push_back("unknown option '" + k + "' (known: " + list + ")");
      }
    }
  }
  int integer(const std::string& key, int fallback) {
    const auto it = u_.options.find(key);
    if (it == u_.options.end()) return fallback;
    char* end = nullptr;
    const long v = std::strtol(it->second.c_str(), &end, 10);
    if (it->second.empty() || *end != '\0' || v < -1'000'000 || v > 1'000'000) {
      problems_.push_back("option " + key + "=" + it->second + " is not an integer");
      return fallback;
    }
    return static_cast<int>(v);
  }
  double real(const std::string& key, double fallback) {
    const auto it = u_.options.find(key);
    if (it == u_.options.end()) return fallback;
    char* end = nullptr;
    const double v = std::strtod(it->second.c_str(), &end);
    if (it->second.empty() || *end != '\0' || !std::isfinite(v)) {
      problems_.push_back("option " + key + "=" + it->second + " is not a number");
      return fallback;
    }
    return v;
  }
  bool flag(const std::string& key, bool fallback) {
    const auto it = u_.options.find(key);
    if (it == u_.options.end()) return fallback;
    if (it->second == "1" || it->second == "true" || it->second == "on") return true;
    if (it->second == "0" || it->second == "false" || it->second == "off") return false;
    problems_.push_back("option " + key + "=" + it->second + " must be 0/1, true/false or on/off");
    return fallback;
  }
  std::string text(const std::string& key, const std::string& fallback) const {
    const auto it = u_.options.find(key);
    return it == u_.options.end() ? fallback : it->second;
  }
  void add_problem(std::string p) { problems_.push_back(std::move(p)); }
  void check() const { throw_if_problems(uri_, problems_); }

 private:
  const CameraUri& u_;
  std::string uri_;
  std::vector<std::string> known_;
  std::vector<std::string> problems_;
};

CameraStreams open_uvc(const CameraUri& u, const std::string& uri, LogSink* log) {
  Options o(u, uri, {"width", "height", "fps"});
  const int width = o.integer("width", 1280), height = o.integer("height", 480),
            fps = o.integer("fps", 30);
  if (width <= 0 || width % 2 != 0) {
    o.add_problem("width = " + std::to_string(width) +
                  ": the side-by-side frame width must be even and > 0");
  }
  if (u.target.empty()) o.add_problem("no device: expected uvc-stereo:/dev/videoN");
  o.check();
  UvcStereoSource::Params p;
  p.device = u.target;
  p.width = width / 2;  // UvcStereoSource counts one eye
  p.height = height;
  p.fps = fps;
  CameraStreams out;
  out.uri = uri;
  out.stereo = std::make_unique<UvcStereoSource>(p);
  out.stereo_hz = fps;
  log_to(log, LogLevel::Info, "camera",
         "uvc-stereo: " + u.target + " " + std::to_string(width) + "x" + std::to_string(height) +
             " side by side at " + std::to_string(fps) + " fps requested (split into two " +
             std::to_string(width / 2) + "x" + std::to_string(height) + " grey eyes)");
  return out;
}

CameraStreams open_sbs(const CameraUri& u, const std::string& uri, LogSink* log) {
  Options o(u, uri, {"fps"});
  SideBySideReplaySource::Params p;
  p.path = u.target;
  p.fps = o.real("fps", 0.0);
  o.check();
  CameraStreams out;
  out.uri = uri;
  auto src = std::make_unique<SideBySideReplaySource>(p);
  const cv::Size size = src->frame_size();
  out.stereo = std::move(src);
  // Unpaced replay has no rate of its own; SensorSync needs one, so the UVC default is assumed.
  out.stereo_hz = p.fps > 0.0 ? p.fps : 15.0;
  log_to(log, LogLevel::Info, "camera",
         "sbs: replaying " + u.target + " as " + std::to_string(size.width) + "x" +
             std::to_string(size.height) + " stereo pairs");
  return out;
}

CameraStreams open_openni2_uri(const CameraUri& u, const std::string& uri, LogSink* log) {
#ifdef TRAV_HW_HAVE_OPENNI2
  Options o(u, uri, {"width", "height", "fps", "color", "depth", "registration"});
  OpenNI2Params p;
  p.uri = u.target;
  p.width = o.integer("width", p.width);
  p.height = o.integer("height", p.height);
  p.fps = o.integer("fps", p.fps);
  p.color = o.flag("color", p.color);
  p.depth = o.flag("depth", p.depth);
  p.registration = o.flag("registration", p.registration);
  o.check();
  OpenNI2Streams s = open_openni2(p);
  CameraStreams out;
  out.uri = uri;
  out.color = std::move(s.color);
  out.depth = std::move(s.depth);
  out.color_hz = out.color ? p.fps : 0.0;
  out.depth_hz = out.depth ? p.fps : 0.0;
  out.depth_registered = s.registered;
  log_to(log, LogLevel::Info, "camera", "openni2: opened " + s.uri);
  if (out.color && out.depth && !s.registered) {
    log_to(log, LogLevel::Warn, "camera",
           "openni2: " + s.uri +
               (p.registration ? " has no hardware depth-to-colour registration"
                               : ": hardware registration switched off") +
               "; depth must be registered in software (DepthRegistration)");
  }
  return out;
#else
  (void)u;
  (void)log;
  throw InputError(
      uri +
      ": this build of trav::hw has no OpenNI2 backend (pkg-config found no libopenni2 when it "
      "was configured; install libopenni2-dev and reconfigure)");
#endif
}

CameraStreams open_realsense_uri(const CameraUri& u, const std::string& uri, LogSink* log) {
#ifdef TRAV_HW_HAVE_REALSENSE2
  Options o(u, uri, {"width", "height", "fps", "color", "depth", "ir", "imu", "align"});
  RealSenseParams p;
  p.serial = u.target;
  p.width = o.integer("width", p.width);
  p.height = o.integer("height", p.height);
  p.fps = o.integer("fps", p.fps);
  p.color = o.flag("color", p.color);
  p.depth = o.flag("depth", p.depth);
  p.ir = o.flag("ir", p.ir);
  p.align = o.flag("align", p.align);
  const std::string imu = o.text("imu", "auto");
  if (imu == "auto") {
    p.imu = RealSenseParams::Imu::IfPresent;
  } else {
    p.imu = o.flag("imu", false) ? RealSenseParams::Imu::Required : RealSenseParams::Imu::Off;
  }
  o.check();
  CameraStreams out = open_realsense(p, log);
  out.uri = uri;
  return out;
#else
  (void)u;
  (void)log;
  throw InputError(
      uri +
      ": this build of trav::hw has no RealSense backend (find_package(realsense2) found no "
      "librealsense2 when it was configured; see docs/hardware.md)");
#endif
}

bool image_extension(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  constexpr std::array<std::string_view, 8> kExt = {".png", ".jpg", ".jpeg", ".pgm",
                                                    ".ppm", ".bmp", ".tif",  ".tiff"};
  return std::find(kExt.begin(), kExt.end(), e) != kExt.end();
}

}  // namespace

CameraUri parse_camera_uri(const std::string& uri) {
  // The one source grammar (source_registry.hpp, docs/formats.md "Source URIs").
  SourceUri s = parse_source_uri(uri);
  CameraUri u;
  u.scheme = std::move(s.scheme);
  u.target = std::move(s.target);
  u.options = std::move(s.options);
  return u;
}

bool is_camera_uri(const std::string& uri) {
  const std::string head = uri.substr(0, uri.find_first_of(":?"));
  return std::find(kCameraSchemes.begin(), kCameraSchemes.end(), head) != kCameraSchemes.end();
}

std::vector<std::string> camera_schemes() {
  std::vector<std::string> out;
#ifdef TRAV_HW_HAVE_OPENNI2
  out.emplace_back("openni2");
#endif
  out.emplace_back("uvc-stereo");
  out.emplace_back("sbs");
#ifdef TRAV_HW_HAVE_REALSENSE2
  out.emplace_back("realsense");
#endif
  return out;
}

void CameraStreams::move_into(SensorSet& set) {
  std::vector<std::string> taken;
  if (color && set.color) taken.push_back("color");
  if (depth && set.depth) taken.push_back("depth");
  if (stereo && set.stereo) taken.push_back("stereo");
  if (imu && set.imu) taken.push_back("imu");
  if (!taken.empty()) {
    std::string list;
    for (const std::string& t : taken) list += (list.empty() ? "" : ", ") + t;
    throw ConfigError(uri + ": the sensor set already has a " + list +
                      " stream (two devices for one role)");
  }
  if (color) set.color = std::move(color);
  if (depth) set.depth = std::move(depth);
  if (stereo) set.stereo = std::move(stereo);
  if (imu) set.imu = std::move(imu);
}

void CameraStreams::apply_rates(SensorSync::Params& params) const {
  if (color_hz > 0.0) params.color.rate_hz = color_hz;
  if (depth_hz > 0.0) params.depth.rate_hz = depth_hz;
  if (stereo_hz > 0.0) params.stereo.rate_hz = stereo_hz;
  if (imu_hz > 0.0) params.imu.rate_hz = imu_hz;
}

CameraStreams open_camera(const std::string& uri, LogSink* log) {
  const CameraUri u = parse_camera_uri(uri);
  if (u.scheme == "uvc-stereo") return open_uvc(u, uri, log);
  if (u.scheme == "sbs") return open_sbs(u, uri, log);
  if (u.scheme == "openni2") return open_openni2_uri(u, uri, log);
  if (u.scheme == "realsense") return open_realsense_uri(u, uri, log);
  std::string list;
  for (const std::string& s : camera_schemes()) list += (list.empty() ? "" : ", ") + s;
  throw ConfigError("camera '" + uri + "': unknown scheme '" + u.scheme +
                    "' (this build has: " + list + ")");
}

std::unique_ptr<FrameSetSource> open_camera_source(const std::string& uri, const Calibration& calib,
                                                   SensorSync::Params sync,
                                                   std::unique_ptr<ImuSource> imu, LogSink* log) {
  CameraStreams cam = open_camera(uri, log);
  if (cam.imu && imu) {
    throw ConfigError(uri + ": the camera has its own IMU and another one (" + imu->describe() +
                      ") was given; use one");
  }
  sync.color.rate_hz = sync.depth.rate_hz = sync.stereo.rate_hz = 0.0;
  const double requested_imu_hz = sync.imu.rate_hz;
  sync.imu.rate_hz = 0.0;
  cam.apply_rates(sync);
  if (imu) {
    if (requested_imu_hz <= 0.0) {
      throw ConfigError(uri + ": an IMU (" + imu->describe() +
                        ") was given but SensorSync::Params::imu.rate_hz is 0");
    }
    sync.imu.rate_hz = requested_imu_hz;
  }
  SensorSet set;
  cam.move_into(set);
  if (imu) set.imu = std::move(imu);
  return std::make_unique<SyncedSource>(std::move(set), sync, calib);
}

void depth_to_metres(const cv::Mat& raw, double metres_per_unit, cv::Mat& out) {
  if (!(metres_per_unit > 0.0 && metres_per_unit <= 1.0)) {
    std::ostringstream os;
    os << "depth_to_metres: metres_per_unit = " << metres_per_unit << ": must be in (0, 1]";
    throw ConfigError(os.str());
  }
  if (raw.empty() || raw.type() != CV_16UC1) {
    std::ostringstream os;
    os << "depth_to_metres: raw depth " << raw.cols << "x" << raw.rows << " of OpenCV type "
       << raw.type() << ": must be a non-empty CV_16UC1 image";
    throw InputError(os.str());
  }
  // A linear scale keeps 0 at 0, so "no measurement" survives the conversion.
  raw.convertTo(out, CV_32FC1, metres_per_unit);
}

Timestamp device_ms_to_ns(double ms) { return static_cast<Timestamp>(std::llround(ms * 1e6)); }

// ---- SideBySideReplaySource

std::vector<std::string> SideBySideReplaySource::Params::validate() const {
  std::vector<std::string> problems;
  if (path.empty()) problems.push_back("SideBySideReplaySource::Params::path: must not be empty");
  if (!(fps >= 0.0 && fps <= 240.0)) {
    std::ostringstream os;
    os << "SideBySideReplaySource::Params::fps = " << fps << ": must be in [0, 240]";
    problems.push_back(os.str());
  }
  return problems;
}

struct SideBySideReplaySource::Impl {
  explicit Impl(Params p) : params_(std::move(p)) {}
  bool read_next(cv::Mat& sbs);

  Params params_;
  std::vector<std::string> files_;  // folder mode; empty for a video
  cv::VideoCapture video_;
  std::size_t next_ = 0, count_ = 0;
  cv::Mat sbs_;
  bool have_first_ = false;
  cv::Size size_;
  Timestamp start_ = 0, last_stamp_ = 0;
  std::uint64_t sequence_ = 0;
};

SideBySideReplaySource::SideBySideReplaySource(Params params)
    : impl_(std::make_unique<Impl>(std::move(params))) {
  Impl& m = *impl_;
  throw_if_problems("SideBySideReplaySource", m.params_.validate());
  std::error_code ec;
  const fs::path p(m.params_.path);
  if (fs::is_directory(p, ec)) {
    for (const fs::directory_entry& e : fs::directory_iterator(p, ec)) {
      if (e.is_regular_file(ec) && image_extension(e.path())) m.files_.push_back(e.path().string());
    }
    std::sort(m.files_.begin(), m.files_.end());
    if (m.files_.empty())
      throw InputError("sbs: " + m.params_.path + ": the folder holds no image files");
    m.count_ = m.files_.size();
  } else if (fs::is_regular_file(p, ec)) {
    if (!m.video_.open(m.params_.path, cv::CAP_ANY)) {
      throw InputError("sbs: " + m.params_.path + ": OpenCV cannot read this video file");
    }
    const double n = m.video_.get(cv::CAP_PROP_FRAME_COUNT);
    m.count_ = n > 0.0 ? static_cast<std::size_t>(n) : 0;
  } else {
    throw InputError("sbs: " + m.params_.path + ": no such folder or file");
  }
  if (!m.read_next(m.sbs_) || m.sbs_.empty())
    throw InputError("sbs: " + m.params_.path + ": the first frame cannot be read");
  if (m.sbs_.cols % 2 != 0 || (m.sbs_.type() != CV_8UC1 && m.sbs_.type() != CV_8UC3)) {
    std::ostringstream os;
    os << "sbs: " << m.params_.path << ": the first frame is " << m.sbs_.cols << "x" << m.sbs_.rows
       << " of OpenCV type " << m.sbs_.type()
       << "; a side-by-side frame needs an even width and 8-bit grey or BGR";
    throw InputError(os.str());
  }
  m.size_ = cv::Size(m.sbs_.cols / 2, m.sbs_.rows);
  m.have_first_ = true;
}

bool SideBySideReplaySource::Impl::read_next(cv::Mat& sbs) {
  if (!files_.empty()) {
    if (next_ >= files_.size()) return false;
    // IMREAD_UNCHANGED keeps grey frames grey (no round trip through BGR); 16-bit files are
    // refused by the type check in split_side_by_side.
    try {
      sbs = cv::imread(files_[next_++], cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception&) {
      // OpenCV throws on a header above its pixel limit (a 100000x100000 PNG): that frame cannot
      // be read, the replay goes on (do_grab reports it as an Error).
      sbs.release();
    }
    return true;
  }
  return video_.read(sbs);
}

SideBySideReplaySource::~SideBySideReplaySource() = default;
cv::Size SideBySideReplaySource::frame_size() const { return impl_->size_; }
std::string SideBySideReplaySource::describe() const { return "sbs:" + impl_->params_.path; }
std::size_t SideBySideReplaySource::frames() const { return impl_->count_; }

SourceStatus SideBySideReplaySource::do_grab(StreamFrame& out, std::chrono::nanoseconds timeout) {
  Impl& m = *impl_;
  if (m.params_.fps > 0.0 && m.sequence_ > 0) {
    const Timestamp due = m.start_ + static_cast<Timestamp>(std::llround(
                                         static_cast<double>(m.sequence_) * 1e9 / m.params_.fps));
    Timestamp now = steady_now();
    if (now < due) {
      std::this_thread::sleep_for(
          std::min<std::chrono::nanoseconds>(timeout, std::chrono::nanoseconds(due - now)));
      now = steady_now();
      if (now < due) return SourceStatus::NotYet;
    }
  }
  if (!m.have_first_) {
    if (!m.read_next(m.sbs_)) {
      set_error(describe() + ": end of the replay after " + std::to_string(m.sequence_) +
                " frames");
      return SourceStatus::Gone;
    }
    if (m.sbs_.empty()) {
      set_error(describe() + ": frame " + std::to_string(m.sequence_ + 1) + " cannot be read");
      ++m.sequence_;  // a broken file is skipped, the replay goes on
      return SourceStatus::Error;
    }
  }
  m.have_first_ = false;
  // Stamped when handed over, as the live UVC camera is; strictly increasing even if two grabs
  // fall in the same clock tick.
  const Timestamp now = steady_now();
  if (m.sequence_ == 0) m.start_ = now;
  out.stamp = std::max(now, m.last_stamp_ + 1);
  m.last_stamp_ = out.stamp;
  ++m.sequence_;
  try {
    split_side_by_side(m.sbs_, out.image, out.right);
  } catch (const InputError& e) {
    set_error(describe() + ": frame " + std::to_string(m.sequence_) + ": " + e.what());
    return SourceStatus::Error;
  }
  out.stamp_str.clear();
  out.sequence = m.sequence_;
  return SourceStatus::Ok;
}

}  // namespace trav::hw
