// Recordings: RecordingSource (rec:DIR playback) and RecordingWriter (trav-run --record).
// Format and crash-safety argument: docs/formats.md, "Recordings".

#include "traversable/recording.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "io/png_stored.hpp"
#include "io/sequence.hpp"
#include "traversable/errors.hpp"

namespace trav {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------------------------
// Reader

std::vector<std::string> RecordingOptions::validate() const {
  std::vector<std::string> problems;
  io::check_options("RecordingOptions", max_association_dt_s, imu_window_s, problems);
  if (max_association_dt_s == 0.0)
    problems.push_back("RecordingOptions::max_association_dt_s = 0: must be > 0");
  return problems;
}

struct RecordingSource::Impl {
  io::Sequence seq;
  std::size_t next = 0;
};

RecordingSource::RecordingSource(const std::string& dir, const std::string& calib_override,
                                 LogSink* log, RecordingOptions options)
    : impl_(std::make_unique<Impl>()) {
  throw_if_problems("RecordingSource", options.validate());
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw InputError("recording folder " + dir + " does not exist");
  if (!fs::is_directory(dir, ec)) throw InputError("recording folder " + dir + " is not a folder");

  io::Sequence& s = impl_->seq;
  s.dir = dir;
  const fs::path root(dir);
  const std::string own_calib = (root / "calib.yaml").string();
  if (!calib_override.empty()) {
    s.calib = io::load_override(calib_override);
  } else if (fs::exists(own_calib, ec)) {
    s.calib = load_calibration(own_calib);
  } else {
    throw ConfigError("recording folder " + dir +
                      " has no calib.yaml (every recording has one; --calib replaces it)");
  }
  // Depth with depth.registered_to_color = 0 (a calibrated Structure-Sensor rig records it in the
  // IR camera) is registered to colour frame by frame (io::Sequence::read).

  // A recording cut off while a line was being appended ends in a line without '\n': ignore it.
  io::ListRules rules;
  rules.ignore_unterminated_last_line = true;
  const auto list = [&](const char* name, std::vector<io::ImageEntry>& out) {
    const std::string p = (root / name).string();
    if (!fs::exists(p, ec)) return false;
    out = io::read_image_list(p, rules);
    return true;
  };
  const bool have_rgb = list("rgb.txt", s.ref);
  list("depth.txt", s.depth);
  const bool have_left = list("ir_left.txt", s.ir_left);
  list("ir_right.txt", s.ir_right);
  if (!have_rgb && !have_left)
    throw InputError("recording folder " + dir + " has neither rgb.txt nor ir_left.txt");
  if (s.ref.empty() && !s.ir_left.empty()) {
    s.reference = io::Sequence::Reference::IrLeft;
    s.ref = s.ir_left;
  }

  Timestamp max_dt = from_seconds(options.max_association_dt_s);
  const Timestamp period = io::median_period(s.ref);
  // A frame recorded without depth must not borrow its neighbour's, one period away.
  if (period > 0)
    max_dt = std::min(max_dt, static_cast<Timestamp>(0.49 * static_cast<double>(period)));
  s.depth_of = io::associate(s.ref, s.depth, max_dt);
  if (s.reference == io::Sequence::Reference::Color)
    s.ir_left_of = io::associate(s.ref, s.ir_left, max_dt);
  s.ir_right_of = io::associate(s.ref, s.ir_right, max_dt);

  const std::string imu = (root / "imu.txt").string();
  const std::string accel = (root / "accelerometer.txt").string();
  if (fs::exists(imu, ec)) {
    s.imu = io::read_imu_list(imu, /*allow_gyro=*/true, rules);
  } else if (fs::exists(accel, ec)) {
    s.imu = io::read_imu_list(accel, /*allow_gyro=*/false, rules);
  } else {
    log_to(log, LogLevel::Info, "rec", dir + " has no imu.txt: frames carry no IMU samples");
  }
  s.first_imu_window = from_seconds(options.imu_window_s);
  s.scan_ground_truth();
}

RecordingSource::~RecordingSource() = default;

const Calibration& RecordingSource::calibration() const { return impl_->seq.calib; }
std::string RecordingSource::describe() const { return "rec:" + impl_->seq.dir; }
std::optional<std::size_t> RecordingSource::size() const { return impl_->seq.ref.size(); }
bool RecordingSource::has_ground_truth() const { return !impl_->seq.gt_files.empty(); }

bool RecordingSource::seek_stamp(Timestamp stamp) {
  const std::size_t i = io::first_at_or_after(impl_->seq.ref, stamp);
  return i < impl_->seq.ref.size() && seek(i);
}

bool RecordingSource::seek(std::size_t index) {
  if (index >= impl_->seq.ref.size()) return false;
  impl_->next = index;
  restart_stamp_check();
  return true;
}

FrameSetSource::Grab RecordingSource::do_grab(FrameSet& out) {
  if (impl_->next >= impl_->seq.ref.size()) return Grab::End;
  return impl_->seq.read(impl_->next++, out);
}

// ---------------------------------------------------------------------------------------------
// Writer

namespace {

std::string errno_text(int e) { return e != 0 ? std::strerror(e) : "unknown reason"; }

// Writes all of `data` to `fd`, retrying on EINTR and short writes.
bool write_all(int fd, const void* data, std::size_t size) {
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    p += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

// An append-only list file; POSIX rather than iostreams because crash safety needs fsync().
class ListFile {
 public:
  ~ListFile() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool is_open() const { return fd_ >= 0; }
  const std::string& path() const { return path_; }

  void open(const std::string& path, const std::string& header) {
    path_ = path;
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd_ < 0) throw InputError(path + ": cannot create (" + errno_text(errno) + ")");
    if (!write_all(fd_, header.data(), header.size()))
      throw InputError(path + ": write failed (" + errno_text(errno) + ")");
  }
  // Lines of the current frame, written with one write() when committed.
  std::string pending;
  void commit() {
    if (pending.empty()) return;
    if (!write_all(fd_, pending.data(), pending.size())) {
      throw InputError(path_ + ": write failed (" + errno_text(errno) + ")");
    }
    pending.clear();
    dirty_ = true;
  }
  void sync() {
    if (fd_ < 0 || !dirty_) return;
    if (::fsync(fd_) != 0) throw InputError(path_ + ": fsync failed (" + errno_text(errno) + ")");
    dirty_ = false;
  }
  void close() {
    if (fd_ < 0) return;
    sync();
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) throw InputError(path_ + ": close failed (" + errno_text(errno) + ")");
  }

 private:
  std::string path_;
  int fd_ = -1;
  bool dirty_ = false;
};

void write_file(const std::string& path, const std::vector<uchar>& data) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError(path + ": cannot create (" + errno_text(errno) + ")");
  bool ok = write_all(fd, data.data(), data.size());
  int e = ok ? 0 : errno;
  if (::close(fd) != 0 && ok) {
    ok = false;
    e = errno;
  }
  if (!ok) throw InputError(path + ": write failed (" + errno_text(e) + ")");
}

// Stamp text used in lists and file names: the source's own string when it is decimal seconds of
// exactly this stamp (TUM and recorded sources), else the canonical "<s>.<9 digits>".
std::string stamp_text(Timestamp t, const std::string& given) {
  Timestamp parsed = 0;
  if (!given.empty() && io::parse_stamp(given, parsed) && parsed == t) return given;
  return io::format_stamp(t);
}

const char* const kListHeader =
    "# file: 'libtraversable recording' (docs/formats.md)\n# timestamp filename\n";

}  // namespace

std::vector<std::string> RecordingWriter::Options::validate() const {
  std::vector<std::string> problems;
  if (sync_every_frames < 0) {
    problems.push_back("RecordingWriter::Options::sync_every_frames = " +
                       std::to_string(sync_every_frames) + ": must be >= 0");
  }
  if (png_compression < 0 || png_compression > 9) {
    problems.push_back("RecordingWriter::Options::png_compression = " +
                       std::to_string(png_compression) + ": must be in [0, 9]");
  }
  return problems;
}

struct RecordingWriter::Impl {
  std::string dir;
  Calibration calib;
  Options opt;
  ListFile rgb, depth, ir_left, ir_right, imu;
  bool reference_is_color = true;
  bool closed = false;
  std::size_t frames = 0;
  std::size_t clamped = 0;
  bool have_last = false;
  Timestamp last_stamp = 0;
  bool have_imu = false;
  Timestamp last_imu = 0;
  bool have_depth = false;
  Timestamp last_depth = 0;
  bool have_stereo = false;
  Timestamp last_stereo = 0;
  // Reused between frames.
  std::vector<int> png_params;
  std::vector<uchar> png, png_scratch;
  cv::Mat units, depth16, valid, scratch;
  int dir_fd = -1;  // for syncfs() and the final fsync of the folder

  ~Impl() {
    if (dir_fd >= 0) ::close(dir_fd);
  }

  std::string subdir(const char* name) {
    const fs::path p = fs::path(dir) / name;
    std::error_code ec;
    fs::create_directories(p, ec);
    if (ec) throw InputError(p.string() + ": cannot create folder (" + ec.message() + ")");
    return p.string();
  }

  void encode_and_write(const std::string& path, const cv::Mat& image) {
    if (opt.png_compression == 0 && io::png_stored_supports(image)) {
      // Level 0 (the live default): our own stored-block encoder, ~10x less CPU than libpng's at
      // level 0 (io/png_stored.hpp).
      io::encode_png_stored(image, png, png_scratch);
    } else {
      try {
        if (!cv::imencode(".png", image, png, png_params))
          throw InputError(path + ": PNG encoding failed");
      } catch (const cv::Exception& e) {
        throw InputError(path + ": PNG encoding failed (" + e.err + ")");
      }
    }
    write_file(path, png);
  }

  // Metres -> uint16 units of calib.depth.scale; NaN, inf and <= 0 -> 0 (none); saturates at 65535.
  void quantise_depth(const cv::Mat& metres) {
    metres.convertTo(units, CV_32F, 1.0 / calib.depth.scale);
    cv::compare(metres, 0.0, valid, cv::CMP_GT);        // false for NaN
    cv::compare(metres, FLT_MAX, scratch, cv::CMP_LE);  // false for +inf
    cv::bitwise_and(valid, scratch, valid);
    cv::compare(units, 65535.5, scratch, cv::CMP_GE);
    cv::bitwise_and(scratch, valid, scratch);
    clamped += static_cast<std::size_t>(cv::countNonZero(scratch));
    units.convertTo(depth16, CV_16U);  // rounds to nearest and saturates
    cv::bitwise_not(valid, scratch);
    depth16.setTo(0, scratch);
  }
};

RecordingWriter::RecordingWriter(const std::string& dir, const Calibration& calib)
    : RecordingWriter(dir, calib, Options{}) {}

RecordingWriter::RecordingWriter(const std::string& dir, const Calibration& calib, Options options)
    : impl_(std::make_unique<Impl>()) {
  throw_if_problems("RecordingWriter", options.validate());
  throw_if_problems("RecordingWriter calibration", validate(calib));
  Impl& m = *impl_;
  m.dir = dir;
  m.opt = options;
  m.calib = calib;
  // Depth in a FrameSet is registered to colour, so that is what the recording holds.
  m.calib.depth.registered_to_color = true;
  // Z_RLE after the PNG row filters: on the TUM frames ~20 % less CPU and ~14 % smaller files than
  // zlib's default strategy at level 1 (OpenCV switches to the default strategy when a level is
  // set).
  m.png_params = {cv::IMWRITE_PNG_COMPRESSION, options.png_compression, cv::IMWRITE_PNG_STRATEGY,
                  cv::IMWRITE_PNG_STRATEGY_RLE};

  const fs::path root(dir);
  std::error_code ec;
  fs::create_directories(root, ec);
  if (ec || !fs::is_directory(root, ec))
    throw InputError("recording folder " + dir + ": cannot create (" + ec.message() + ")");
  for (const char* list : {"rgb.txt", "ir_left.txt"}) {
    if (fs::exists(root / list, ec) && !options.overwrite) {
      throw InputError("recording folder " + dir + " already holds a recording (" + list +
                       "); choose another folder or allow overwrite");
    }
  }
  if (options.overwrite) {
    for (const char* f : {"rgb.txt", "depth.txt", "ir_left.txt", "ir_right.txt", "imu.txt",
                          "accelerometer.txt", "calib.yaml"}) {
      fs::remove(root / f, ec);
    }
    for (const char* d : {"rgb", "depth", "ir_left", "ir_right", "gt"})
      fs::remove_all(root / d, ec);
  }
  save_calibration(m.calib, (root / "calib.yaml").string());
  m.dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (m.dir_fd < 0)
    throw InputError("recording folder " + dir + ": cannot open (" + errno_text(errno) + ")");
  m.rgb.open((root / "rgb.txt").string(), std::string("# color images\n") + kListHeader);
  m.depth.open((root / "depth.txt").string(), std::string("# depth maps\n") + kListHeader);
  m.imu.open((root / "imu.txt").string(),
             "# imu data: m/s^2 (specific force) and rad/s in the IMU frame; gyro columns only "
             "when measured\n"
             "# timestamp ax ay az [gx gy gz]\n");
}

RecordingWriter::~RecordingWriter() {
  try {
    close();
  } catch (...) {
    // A destructor must not throw; a caller who cares about the last flush calls close().
  }
}

std::size_t RecordingWriter::frames_written() const { return impl_->frames; }
std::size_t RecordingWriter::clamped_depth_pixels() const { return impl_->clamped; }

void RecordingWriter::write(const FrameSet& f) {
  Impl& m = *impl_;
  const std::string where = "recording " + m.dir + ", frame " +
                            (f.stamp_str.empty() ? std::to_string(f.stamp) : f.stamp_str);
  if (m.closed) throw InputError(where + ": the writer is closed");

  // Everything is checked before anything is written, so a rejected frame leaves no trace.
  const auto check = [&](const cv::Mat& img, int type, const char* name) {
    if (!img.empty() && img.type() != type) {
      throw InputError(where + ": " + name + " has OpenCV type " + std::to_string(img.type()) +
                       ", expected " + std::to_string(type));
    }
  };
  check(f.color, CV_8UC3, "colour image");
  check(f.depth, CV_32FC1, "depth image");
  check(f.ir_left, CV_8UC1, "left stereo image");
  check(f.ir_right, CV_8UC1, "right stereo image");
  check(f.gt_mask, CV_8UC1, "ground-truth mask");
  if (f.stamp < 0) throw InputError(where + ": negative timestamp");
  if (m.have_last && f.stamp <= m.last_stamp) {
    throw InputError(where + ": timestamp " + std::to_string(f.stamp) +
                     " ns does not follow the previous frame's (" + std::to_string(m.last_stamp) +
                     " ns)");
  }
  if (m.frames == 0) {
    if (f.color.empty() && f.ir_left.empty())
      throw InputError(where + ": frame has neither colour nor a stereo image");
    m.reference_is_color = !f.color.empty();
  } else if (m.reference_is_color == f.color.empty()) {
    throw InputError(where +
                     (m.reference_is_color
                          ? ": frame has no colour image, but the recording's reference "
                            "stream is colour"
                          : ": frame has a colour image, but the recording started without"));
  }
  if (!m.reference_is_color && f.ir_left.empty())
    throw InputError(where + ": stereo-only frame without its left image");
  const Timestamp depth_stamp = f.depth_stamp != 0 ? f.depth_stamp : f.stamp;
  const Timestamp stereo_stamp = f.stereo_stamp != 0 ? f.stereo_stamp : f.stamp;
  const bool new_depth = !f.depth.empty() && !(m.have_depth && depth_stamp == m.last_depth);
  const bool new_stereo = (!f.ir_left.empty() || !f.ir_right.empty()) &&
                          !(m.have_stereo && stereo_stamp == m.last_stereo);
  if (!m.reference_is_color && !new_stereo) {
    throw InputError(where + ": stereo-only frame repeats the previous stereo timestamp");
  }
  if (new_depth && m.have_depth && depth_stamp < m.last_depth) {
    throw InputError(where + ": depth timestamp goes backwards");
  }
  if (new_stereo && m.have_stereo && stereo_stamp < m.last_stereo) {
    throw InputError(where + ": stereo timestamp goes backwards");
  }

  const std::string ref = stamp_text(f.stamp, f.stamp_str);
  const std::string dstr = depth_stamp == f.stamp ? ref : io::format_stamp(depth_stamp);
  const std::string sstr = stereo_stamp == f.stamp ? ref : io::format_stamp(stereo_stamp);
  const bool sync = m.opt.sync_every_frames > 0 &&
                    (m.frames + 1) % static_cast<std::size_t>(m.opt.sync_every_frames) == 0;

  // 1. Image files. Not listed yet, so a crash here leaves at most unreferenced files.
  if (!f.color.empty()) {
    m.encode_and_write(m.subdir("rgb") + "/" + ref + ".png", f.color);
    m.rgb.pending += ref + " rgb/" + ref + ".png\n";
  }
  if (new_depth) {
    m.quantise_depth(f.depth);
    m.encode_and_write(m.subdir("depth") + "/" + dstr + ".png", m.depth16);
    m.depth.pending += dstr + " depth/" + dstr + ".png\n";
  }
  if (new_stereo && !f.ir_left.empty()) {
    if (!m.ir_left.is_open())
      m.ir_left.open((fs::path(m.dir) / "ir_left.txt").string(),
                     std::string("# left stereo images\n") + kListHeader);
    m.encode_and_write(m.subdir("ir_left") + "/" + sstr + ".png", f.ir_left);
    m.ir_left.pending += sstr + " ir_left/" + sstr + ".png\n";
  }
  if (new_stereo && !f.ir_right.empty()) {
    if (!m.ir_right.is_open())
      m.ir_right.open((fs::path(m.dir) / "ir_right.txt").string(),
                      std::string("# right stereo images\n") + kListHeader);
    m.encode_and_write(m.subdir("ir_right") + "/" + sstr + ".png", f.ir_right);
    m.ir_right.pending += sstr + " ir_right/" + sstr + ".png\n";
  }
  if (!f.gt_mask.empty()) m.encode_and_write(m.subdir("gt") + "/" + ref + ".png", f.gt_mask);

  // 2. IMU lines; samples already written by an overlapping window are skipped. %.9g prints a float
  // so that it reads back bit-identical.
  for (const ImuSample& s : f.imu) {
    if (m.have_imu && s.stamp <= m.last_imu) continue;
    if (s.stamp < 0) throw InputError(where + ": negative IMU timestamp");
    char line[256];
    int n = std::snprintf(line, sizeof line, "%s %.9g %.9g %.9g", io::format_stamp(s.stamp).c_str(),
                          static_cast<double>(s.accel.x()), static_cast<double>(s.accel.y()),
                          static_cast<double>(s.accel.z()));
    if (s.has_gyro) {
      n += std::snprintf(line + n, sizeof line - static_cast<std::size_t>(n), " %.9g %.9g %.9g",
                         static_cast<double>(s.gyro.x()), static_cast<double>(s.gyro.y()),
                         static_cast<double>(s.gyro.z()));
    }
    m.imu.pending.append(line, static_cast<std::size_t>(n));
    m.imu.pending += '\n';
    m.have_imu = true;
    m.last_imu = s.stamp;
  }

  // 2b. At a sync point the images become durable before any line that lists them: syncfs() writes
  // back the images of every frame since the last sync point in one device flush (fsync per image
  // costs ~8 ms each on this class of disk, see docs/formats.md).
  if (sync && ::syncfs(m.dir_fd) != 0)
    throw InputError(where + ": syncfs failed (" + errno_text(errno) + ")");

  // 3. List lines, the reference list last: a frame exists once its reference line is complete.
  m.imu.commit();
  m.depth.commit();
  if (m.ir_right.is_open()) m.ir_right.commit();
  if (m.ir_left.is_open()) m.ir_left.commit();
  if (m.reference_is_color) m.rgb.commit();
  if (sync) {
    m.imu.sync();
    m.depth.sync();
    m.ir_right.sync();
    m.ir_left.sync();
    m.rgb.sync();
  }

  if (new_depth) {
    m.have_depth = true;
    m.last_depth = depth_stamp;
  }
  if (new_stereo) {
    m.have_stereo = true;
    m.last_stereo = stereo_stamp;
  }
  m.have_last = true;
  m.last_stamp = f.stamp;
  ++m.frames;
}

void RecordingWriter::close() {
  Impl& m = *impl_;
  if (m.closed) return;
  m.closed = true;
  // Images written since the last sync point, and the new directory entries, become durable first.
  if (m.dir_fd >= 0 && ::syncfs(m.dir_fd) != 0) {
    throw InputError("recording " + m.dir + ": syncfs failed (" + errno_text(errno) + ")");
  }
  m.imu.close();
  m.depth.close();
  m.ir_right.close();
  m.ir_left.close();
  m.rgb.close();
}

}  // namespace trav
