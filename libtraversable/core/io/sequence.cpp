#include "io/sequence.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "traversable/errors.hpp"

namespace trav::io {
namespace {

namespace fs = std::filesystem;

// Calls fn(line_number, line) for every non-blank, non-comment line. A '\r' before '\n' is dropped
// (lists edited on Windows).
void for_each_line(const std::string& text, const ListRules& rules,
                   const std::function<void(int, std::string_view)>& fn) {
  std::size_t pos = 0;
  int line_no = 0;
  while (pos < text.size()) {
    ++line_no;
    const std::size_t nl = text.find('\n', pos);
    if (nl == std::string::npos && rules.ignore_unterminated_last_line) return;
    const std::size_t end = nl == std::string::npos ? text.size() : nl;
    std::string_view line(text.data() + pos, end - pos);
    pos = end + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const std::size_t first = line.find_first_not_of(" \t");
    if (first == std::string_view::npos || line[first] == '#') continue;
    fn(line_no, line);
  }
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    if (i >= line.size()) break;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

[[noreturn]] void line_error(const std::string& path, int line, const std::string& reason) {
  throw InputError(path + ":" + std::to_string(line) + ": " + reason);
}

Timestamp stamp_field(const std::string& path, int line, std::string_view token) {
  Timestamp t = 0;
  if (!parse_stamp(token, t)) {
    line_error(path, line,
               "timestamp '" + std::string(token) +
                   "' is not decimal seconds in [0, 9000000000] (digits, optional '.' and up to 9 "
                   "digits)");
  }
  return t;
}

double number_field(const std::string& path, int line, std::string_view token, const char* name) {
  // std::from_chars is locale-independent, unlike strtod.
  double v = 0.0;
  const auto r = std::from_chars(token.data(), token.data() + token.size(), v);
  if (r.ec != std::errc() || r.ptr != token.data() + token.size() || !std::isfinite(v)) {
    line_error(path, line,
               std::string(name) + " '" + std::string(token) + "' is not a finite number");
  }
  return v;
}

void check_order(const std::string& path, int line, Timestamp t, std::string_view t_str,
                 bool have_prev, Timestamp prev, const std::string& prev_str, int prev_line,
                 bool strict) {
  if (!have_prev) return;
  if (t < prev || (strict && t == prev)) {
    line_error(path, line,
               "timestamp " + std::string(t_str) + (t == prev ? " repeats" : " goes backwards") +
                   " (previous " + prev_str + " at line " + std::to_string(prev_line) + ")");
  }
}

}  // namespace

bool parse_stamp(std::string_view text, Timestamp& out) {
  const std::size_t dot = text.find('.');
  const std::string_view whole = text.substr(0, dot);
  const std::string_view frac =
      dot == std::string_view::npos ? std::string_view() : text.substr(dot + 1);
  if (whole.empty() || frac.size() > 9) return false;
  if (dot != std::string_view::npos && frac.empty()) return false;
  for (char ch : whole)
    if (ch < '0' || ch > '9') return false;
  for (char ch : frac)
    if (ch < '0' || ch > '9') return false;
  // int64 nanoseconds end at 9.22e9 s: more than 10 digits, or 10 digits above kMaxStampSeconds,
  // would overflow s * 1e9 (and a valid later stamp then read as "goes backwards").
  if (whole.size() > 10) return false;
  std::int64_t s = 0;
  std::from_chars(whole.data(), whole.data() + whole.size(), s);
  if (s > kMaxStampSeconds) return false;
  std::int64_t ns = 0;
  for (std::size_t i = 0; i < 9; ++i) ns = ns * 10 + (i < frac.size() ? frac[i] - '0' : 0);
  out = s * kNanosPerSecond + ns;
  return true;
}

std::size_t format_stamp(Timestamp t, char* buf, std::size_t size, int digits) {
  if (size == 0) return 0;
  digits = std::clamp(digits, 1, 9);
  // On the magnitude as unsigned: -INT64_MIN does not fit int64.
  const bool negative = t < 0;
  const std::uint64_t a =
      negative ? 0 - static_cast<std::uint64_t>(t) : static_cast<std::uint64_t>(t);
  const std::uint64_t per_s = static_cast<std::uint64_t>(kNanosPerSecond);
  std::uint64_t frac = a % per_s;
  for (int i = digits; i < 9; ++i) frac /= 10;
  const int n = std::snprintf(buf, size, "%s%llu.%0*llu", negative ? "-" : "",
                              static_cast<unsigned long long>(a / per_s), digits,
                              static_cast<unsigned long long>(frac));
  return n < 0 ? 0 : std::min(static_cast<std::size_t>(n), size - 1);
}

std::string format_stamp(Timestamp t, int digits) {
  char buf[32];
  const std::size_t n = format_stamp(t, buf, sizeof buf, digits);
  return std::string(buf, n);
}

std::string read_text_file(const std::string& path) {
  std::error_code ec;
  if (fs::exists(path, ec) && !fs::is_regular_file(path, ec))
    throw InputError(path + ": cannot open (not a regular file)");
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int e = errno;
    throw InputError(path + ": cannot open (" + (e != 0 ? std::strerror(e) : "unknown reason") +
                     ")");
  }
  std::ostringstream os;
  os << in.rdbuf();
  if (in.bad()) throw InputError(path + ": read error");
  return os.str();
}

std::vector<ImageEntry> read_image_list(const std::string& path, const ListRules& rules) {
  const std::string text = read_text_file(path);
  std::vector<ImageEntry> out;
  for_each_line(text, rules, [&](int line, std::string_view s) {
    const std::vector<std::string_view> f = split(s);
    if (f.size() != 2) {
      line_error(path, line,
                 "expected 'timestamp filename', got " + std::to_string(f.size()) + " fields");
    }
    ImageEntry e;
    e.stamp = stamp_field(path, line, f[0]);
    e.stamp_str = std::string(f[0]);
    e.file = std::string(f[1]);
    e.line = line;
    if (!out.empty()) {
      check_order(path, line, e.stamp, e.stamp_str, true, out.back().stamp, out.back().stamp_str,
                  out.back().line, true);
    }
    out.push_back(std::move(e));
  });
  return out;
}

std::vector<ImuSample> read_imu_list(const std::string& path, bool allow_gyro,
                                     const ListRules& rules) {
  const std::string text = read_text_file(path);
  std::vector<ImuSample> out;
  std::string prev_str;
  int prev_line = 0;
  for_each_line(text, rules, [&](int line, std::string_view s) {
    const std::vector<std::string_view> f = split(s);
    if (!(f.size() == 4 || (allow_gyro && f.size() == 7))) {
      line_error(path, line,
                 std::string(allow_gyro ? "expected 'timestamp ax ay az [gx gy gz]'"
                                        : "expected 'timestamp ax ay az'") +
                     ", got " + std::to_string(f.size()) + " fields");
    }
    ImuSample m;
    m.stamp = stamp_field(path, line, f[0]);
    check_order(path, line, m.stamp, f[0], !out.empty(), out.empty() ? 0 : out.back().stamp,
                prev_str, prev_line, false);
    static const char* const kNames[6] = {"ax", "ay", "az", "gx", "gy", "gz"};
    for (int i = 0; i < 3; ++i)
      m.accel[i] = static_cast<float>(number_field(path, line, f[1 + i], kNames[i]));
    if (f.size() == 7) {
      for (int i = 0; i < 3; ++i)
        m.gyro[i] = static_cast<float>(number_field(path, line, f[4 + i], kNames[3 + i]));
      m.has_gyro = true;
    }
    prev_str = std::string(f[0]);
    prev_line = line;
    out.push_back(m);
  });
  return out;
}

std::vector<TumPose> read_pose_list(const std::string& path, const ListRules& rules) {
  const std::string text = read_text_file(path);
  std::vector<TumPose> out;
  std::string prev_str;
  int prev_line = 0;
  for_each_line(text, rules, [&](int line, std::string_view s) {
    const std::vector<std::string_view> f = split(s);
    if (f.size() != 8)
      line_error(
          path, line,
          "expected 'timestamp tx ty tz qx qy qz qw', got " + std::to_string(f.size()) + " fields");
    TumPose p;
    p.stamp = stamp_field(path, line, f[0]);
    check_order(path, line, p.stamp, f[0], !out.empty(), out.empty() ? 0 : out.back().stamp,
                prev_str, prev_line, true);
    static const char* const kNames[7] = {"tx", "ty", "tz", "qx", "qy", "qz", "qw"};
    double v[7];
    for (int i = 0; i < 7; ++i) v[i] = number_field(path, line, f[1 + i], kNames[i]);
    p.t = Eigen::Vector3d(v[0], v[1], v[2]);
    p.q = Eigen::Quaterniond(v[6], v[3], v[4], v[5]);
    if (std::abs(p.q.norm() - 1.0) > 1e-3)
      line_error(path, line, "quaternion is not of unit length");
    p.q.normalize();
    prev_str = std::string(f[0]);
    prev_line = line;
    out.push_back(p);
  });
  return out;
}

std::vector<int> associate(const std::vector<ImageEntry>& reference,
                           const std::vector<ImageEntry>& other, Timestamp max_dt) {
  std::vector<int> out(reference.size(), -1);
  for (std::size_t i = 0; i < reference.size(); ++i) {
    const Timestamp t = reference[i].stamp;
    const auto it = std::lower_bound(other.begin(), other.end(), t,
                                     [](const ImageEntry& e, Timestamp v) { return e.stamp < v; });
    int best = -1;
    Timestamp best_dt = 0;
    if (it != other.end()) {
      best = static_cast<int>(it - other.begin());
      best_dt = it->stamp - t;
    }
    if (it != other.begin()) {
      const Timestamp dt = t - std::prev(it)->stamp;
      // Ties go to the earlier frame: it had already been captured at the reference instant.
      if (best < 0 || dt <= best_dt) {
        best = static_cast<int>(it - other.begin()) - 1;
        best_dt = dt;
      }
    }
    if (best >= 0 && best_dt <= max_dt) out[i] = best;
  }
  return out;
}

std::size_t first_at_or_after(const std::vector<ImageEntry>& entries, Timestamp t) {
  const auto it = std::lower_bound(entries.begin(), entries.end(), t,
                                   [](const ImageEntry& e, Timestamp v) { return e.stamp < v; });
  return static_cast<std::size_t>(it - entries.begin());
}

Timestamp median_period(const std::vector<ImageEntry>& reference) {
  if (reference.size() < 2) return 0;
  std::vector<Timestamp> d(reference.size() - 1);
  for (std::size_t i = 1; i < reference.size(); ++i)
    d[i - 1] = reference[i].stamp - reference[i - 1].stamp;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return d[d.size() / 2];
}

Calibration load_override(const std::string& calib_override) {
  std::string names;
  for (const std::string& name : calibration_preset_names()) {
    if (name == calib_override) return calibration_preset(name);
    names += (names.empty() ? "" : ", ") + name;
  }
  std::error_code ec;
  if (!fs::exists(calib_override, ec)) {
    throw ConfigError("calibration '" + calib_override + "': neither a preset (" + names +
                      ") nor an existing file");
  }
  return load_calibration(calib_override);
}

void check_options(const char* type, double max_dt, double imu_window,
                   std::vector<std::string>& problems) {
  std::ostringstream os;
  if (!(max_dt >= 0.0 && max_dt <= 10.0)) {
    os << type << "::max_association_dt_s = " << max_dt << ": must be in [0, 10] s";
    problems.push_back(os.str());
    os.str("");
  }
  if (!(imu_window > 0.0 && imu_window <= 10.0)) {
    os << type << "::imu_window_s = " << imu_window << ": must be in (0, 10] s";
    problems.push_back(os.str());
  }
}

void Sequence::scan_ground_truth() {
  const fs::path gt = fs::path(dir) / "gt";
  std::error_code ec;
  has_gt_dir = fs::is_directory(gt, ec);
  if (!has_gt_dir) return;
  for (const auto& entry : fs::directory_iterator(gt, ec)) {
    if (entry.path().extension() == ".png") gt_files.insert(entry.path().filename().string());
  }
}

namespace {

// What a PNG's IHDR chunk says (PNG spec, section 11.2.2), read before decoding so that a header
// claiming 100000x100000 px or the wrong pixel type costs 33 bytes, not gigabytes and seconds.
struct PngHeader {
  bool is_png = false;
  bool valid = false;
  std::uint32_t width = 0, height = 0;
  int bit_depth = 0;
  int channels = 0;  // as decoded by OpenCV with IMREAD_UNCHANGED (palette: 3)
};

PngHeader read_png_header(const std::string& path) {
  PngHeader h;
  unsigned char b[33];
  std::ifstream in(path, std::ios::binary);
  in.read(reinterpret_cast<char*>(b), sizeof b);
  const std::size_t got = static_cast<std::size_t>(in.gcount());
  static const unsigned char kSig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (got < 8 || std::memcmp(b, kSig, 8) != 0) return h;
  h.is_png = true;
  if (got < 33 || std::memcmp(b + 12, "IHDR", 4) != 0) return h;
  const auto be32 = [&](int o) {
    return (std::uint32_t{b[o]} << 24) | (std::uint32_t{b[o + 1]} << 16) |
           (std::uint32_t{b[o + 2]} << 8) | b[o + 3];
  };
  h.width = be32(16);
  h.height = be32(20);
  h.bit_depth = b[24];
  switch (b[25]) {
    case 0:
      h.channels = 1;
      break;
    case 2:  // RGB
    case 3:  // palette, expanded to RGB
      h.channels = 3;
      break;
    case 4:
      h.channels = 2;
      break;
    case 6:
      h.channels = 4;
      break;
    default:
      return h;
  }
  h.valid = h.width > 0 && h.height > 0;
  return h;
}

const char* type_words(int type) {
  switch (type) {
    case CV_16UC1:
      return "16-bit single-channel";
    case CV_8UC1:
      return "8-bit single-channel";
    case CV_8UC3:
      return "8-bit colour (3 channels)";
  }
  return "?";
}

// The header's pixel type against what the caller needs; "" if it fits. A colour image may be a
// palette or RGBA PNG (OpenCV converts both to BGR), never greyscale (a depth or IR image listed as
// colour) nor 16-bit; single-channel images must be greyscale PNGs of the right bit depth.
std::string header_type_problem(const PngHeader& h, int type) {
  bool ok = false;
  if (type == CV_8UC3) ok = h.bit_depth == 8 && h.channels >= 3;
  if (type == CV_8UC1) ok = h.bit_depth <= 8 && h.channels == 1;
  if (type == CV_16UC1) ok = h.bit_depth == 16 && h.channels == 1;
  if (ok) return {};
  std::ostringstream os;
  os << "must be " << type_words(type) << ", got " << h.bit_depth << "-bit with " << h.channels
     << " channel(s)";
  return os.str();
}

}  // namespace

std::string Sequence::read_image(const std::string& file, int flags, int type, int width,
                                 int height, const char* what, cv::Mat& out) {
  const std::string path = (fs::path(dir) / file).string();
  std::error_code ec;
  // Checked first so that a missing file is named as such (and OpenCV does not log about it).
  if (!fs::is_regular_file(path, ec)) {
    out.release();
    return path + ": cannot read " + what + " (file missing)";
  }
  const PngHeader h = read_png_header(path);
  if (h.is_png) {
    std::ostringstream os;
    if (!h.valid) {
      os << path << ": cannot read " << what << " (corrupt or not an image)";
    } else if (h.width > static_cast<std::uint32_t>(kMaxImageSide) ||
               h.height > static_cast<std::uint32_t>(kMaxImageSide)) {
      os << path << ": " << what << " is " << h.width << "x" << h.height
         << " by its PNG header, larger than " << kMaxImageSide << " px a side (not decoded)";
    } else if (const std::string why = header_type_problem(h, type); !why.empty()) {
      os << path << ": " << what << " " << why;
    } else if (width > 0 && (h.width != static_cast<std::uint32_t>(width) ||
                             h.height != static_cast<std::uint32_t>(height))) {
      os << path << ": " << what << " is " << h.width << "x" << h.height << ", calibration says "
         << width << "x" << height;
    }
    if (!os.str().empty()) {
      out.release();
      return os.str();
    }
  }
  try {
    out = cv::imread(path, flags);
  } catch (const std::exception& e) {
    // OpenCV throws (rather than returning empty) on a size above its own pixel limit, e.g. a JPEG.
    out.release();
    return path + ": cannot read " + what + " (" + e.what() + ")";
  }
  if (out.empty()) return path + ": cannot read " + what + " (corrupt or not an image)";
  if (out.type() != type) {
    std::ostringstream os;
    os << path << ": " << what << " must be "
       << (type == CV_16UC1 ? "16-bit single-channel" : "8-bit single-channel") << ", got "
       << (out.depth() == CV_8U    ? 8
           : out.depth() == CV_16U ? 16
                                   : 32)
       << "-bit with " << out.channels() << " channel(s)";
    out.release();
    return os.str();
  }
  if (out.cols > kMaxImageSide || out.rows > kMaxImageSide ||
      (width > 0 && (out.cols != width || out.rows != height))) {
    std::ostringstream os;
    os << path << ": " << what << " is " << out.cols << "x" << out.rows << ", calibration says "
       << width << "x" << height;
    out.release();
    return os.str();
  }
  return {};
}

FrameSetSource::Grab Sequence::read(std::size_t index, FrameSet& out) {
  const ImageEntry& r = ref[index];
  out.index = index;
  out.stamp = r.stamp;
  out.stamp_str = r.stamp_str;
  out.depth_stamp = 0;
  out.stereo_stamp = 0;
  out.gt_depth.release();
  out.gt_disparity.release();
  out.color.release();
  out.depth.release();
  out.ir_left.release();
  out.ir_right.release();
  out.gt_mask.release();
  out.imu.clear();

  const CameraIntrinsics& c = calib.color;
  const int stereo_w = calib.stereo.present ? calib.stereo.rectified.width : 0;
  const int stereo_h = calib.stereo.present ? calib.stereo.rectified.height : 0;
  std::string problem;

  if (reference == Reference::Color) {
    problem =
        read_image(r.file, cv::IMREAD_COLOR, CV_8UC3, c.width, c.height, "colour image", out.color);
  }
  if (problem.empty() && depth_of[index] >= 0) {
    const ImageEntry& d = depth[static_cast<std::size_t>(depth_of[index])];
    const bool own = !calib.depth.registered_to_color;
    const CameraIntrinsics& dk = own ? calib.depth.intrinsics : c;
    problem = read_image(d.file, cv::IMREAD_UNCHANGED, CV_16UC1, dk.width, dk.height, "depth image",
                         raw_depth_);
    if (problem.empty()) {
      // 0 stays 0 (no measurement): the scale is a pure multiplication.
      if (own) {
        if (!registration_)
          registration_ = std::make_unique<DepthRegistration>(DepthRegistration::Params{});
        raw_depth_.convertTo(depth_m_, CV_32F, calib.depth.scale);
        (*registration_)({depth_m_, calib.depth.intrinsics, c, calib.depth.T_color_depth}, reg_ws_,
                         reg_out_);
        reg_out_.depth.copyTo(out.depth);
      } else {
        raw_depth_.convertTo(out.depth, CV_32F, calib.depth.scale);
      }
      out.depth_stamp = d.stamp;
    }
  }
  const int left = reference == Reference::IrLeft ? static_cast<int>(index)
                   : ir_left_of.empty()           ? -1
                                                  : ir_left_of[index];
  if (problem.empty() && left >= 0) {
    const ImageEntry& e = ir_left[static_cast<std::size_t>(left)];
    problem = read_image(e.file, cv::IMREAD_UNCHANGED, CV_8UC1, stereo_w, stereo_h,
                         "left stereo image", out.ir_left);
    if (problem.empty()) out.stereo_stamp = e.stamp;
  }
  const int right = ir_right_of.empty() ? -1 : ir_right_of[index];
  if (problem.empty() && right >= 0) {
    const ImageEntry& e = ir_right[static_cast<std::size_t>(right)];
    problem = read_image(e.file, cv::IMREAD_UNCHANGED, CV_8UC1, stereo_w, stereo_h,
                         "right stereo image", out.ir_right);
  }
  if (problem.empty() && has_gt_dir && gt_files.count(r.stamp_str + ".png") != 0) {
    const int w = reference == Reference::Color ? c.width : stereo_w;
    const int h = reference == Reference::Color ? c.height : stereo_h;
    problem = read_image("gt/" + r.stamp_str + ".png", cv::IMREAD_UNCHANGED, CV_8UC1, w, h,
                         "ground-truth mask", out.gt_mask);
  }

  // IMU samples of the period that ended at this frame: (previous reference stamp, stamp].
  const Timestamp from = index > 0 ? ref[index - 1].stamp : r.stamp - first_imu_window;
  const auto by_stamp = [](Timestamp v, const ImuSample& m) { return v < m.stamp; };
  const auto begin = std::upper_bound(imu.begin(), imu.end(), from, by_stamp);
  const auto end = std::upper_bound(begin, imu.end(), r.stamp, by_stamp);
  out.imu.insert(out.imu.end(), begin, end);

  if (!problem.empty()) {
    out.error = problem;
    out.color.release();
    out.depth.release();
    out.ir_left.release();
    out.ir_right.release();
    out.gt_mask.release();
    return FrameSetSource::Grab::FrameError;
  }
  return FrameSetSource::Grab::Ok;
}

}  // namespace trav::io
