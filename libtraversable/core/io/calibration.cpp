// calib.yaml: reading (cv::FileStorage behind io/yaml_guard.hpp, which says why), validation,
// writing, presets. Format: docs/formats.md.

#include "traversable/calibration.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <string_view>

#include <Eigen/LU>

#include "io/yaml_guard.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

// ---------------------------------------------------------------------------------------------
// Formatting

std::string fmt(double v) {
  // Shortest text that reads back to the same double (std::to_chars round-trip guarantee): it keeps
  // save_calibration exact while staying readable ("517.306408", not "5.1730640800000005e+02").
  // A large integral value comes out as bare digits ("8128496927445148672"), which OpenCV's reader
  // would take for an int and our guard rejects as out of int32 range; those are written in
  // scientific form, which reads back as the same double.
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  if (std::fabs(v) > 2147483647.0 &&
      std::string_view(buf, r.ptr - buf).find_first_of(".e") == std::string_view::npos) {
    r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::scientific);
  }
  return std::string(buf, r.ptr);
}

std::string fmt_matrix(const double* data, int n) {
  std::string s = "[";
  for (int i = 0; i < n; ++i) {
    if (i != 0) s += (i % 4 == 0 && n == 16) || (i % 3 == 0 && n == 9) ? ",  " : ", ";
    s += fmt(data[i]);
  }
  return s + "]";
}

// ---------------------------------------------------------------------------------------------
// Validation

bool finite(double v) { return std::isfinite(v); }

// Largest |R^T R - I| accepted for a rotation typed by hand with ~4 significant digits.
constexpr double kRotationTolerance = 1e-3;

void check_rotation(const Eigen::Matrix3d& R, const std::string& key,
                    std::vector<std::string>& problems) {
  if (!R.allFinite()) {
    problems.push_back(key + ": must be finite");
    return;
  }
  const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = R.determinant();
  if (ortho > kRotationTolerance || det <= 0.0) {
    std::ostringstream os;
    os << key << ": must be a rotation matrix (R^T R = I within " << kRotationTolerance
       << ", det = +1); max |R^T R - I| = " << ortho << ", det = " << det;
    problems.push_back(os.str());
  }
}

void check_rigid(const Eigen::Matrix4d& T, const std::string& key,
                 std::vector<std::string>& problems) {
  if (!T.allFinite()) {
    problems.push_back(key + ": must be finite");
    return;
  }
  if (T(3, 0) != 0.0 || T(3, 1) != 0.0 || T(3, 2) != 0.0 || T(3, 3) != 1.0) {
    problems.push_back(key + ": last row must be 0 0 0 1");
  }
  check_rotation(T.topLeftCorner<3, 3>(), key + " rotation part", problems);
}

void check_range(const std::array<double, 2>& range, const std::string& key,
                 std::vector<std::string>& problems) {
  if (!(range[0] > 0.0 && range[1] > range[0] && range[1] <= 100.0)) {
    std::ostringstream os;
    os.precision(10);
    os << key << " = [" << range[0] << ", " << range[1] << "]: must satisfy 0 < min < max <= 100 m";
    problems.push_back(os.str());
  }
}

template <typename T>
std::string kv(const std::string& key, T value) {
  std::ostringstream os;
  os.precision(10);
  os << key << " = " << value;
  return os.str();
}

void check_intrinsics(const CameraIntrinsics& c, const std::string& p,
                      std::vector<std::string>& problems) {
  const std::string side = ": must be in [1, " + std::to_string(kMaxImageSide) + "] px";
  if (c.width <= 0 || c.width > kMaxImageSide) problems.push_back(kv(p + ".width", c.width) + side);
  if (c.height <= 0 || c.height > kMaxImageSide)
    problems.push_back(kv(p + ".height", c.height) + side);
  if (!(c.fx > 0.0) || !finite(c.fx)) problems.push_back(kv(p + ".fx", c.fx) + ": must be > 0 px");
  if (!(c.fy > 0.0) || !finite(c.fy)) problems.push_back(kv(p + ".fy", c.fy) + ": must be > 0 px");
  // The principal point range is only meaningful for a valid size (a bad size is reported above).
  if (!finite(c.cx) || (c.width > 0 && (c.cx < 0.0 || c.cx > c.width))) {
    problems.push_back(kv(p + ".cx", c.cx) + ": must be inside the image [0, " +
                       std::to_string(c.width) + "] px");
  }
  if (!finite(c.cy) || (c.height > 0 && (c.cy < 0.0 || c.cy > c.height))) {
    problems.push_back(kv(p + ".cy", c.cy) + ": must be inside the image [0, " +
                       std::to_string(c.height) + "] px");
  }
  static const char* const kDist[5] = {"k1", "k2", "p1", "p2", "k3"};
  for (int i = 0; i < 5; ++i) {
    if (!finite(c.dist[static_cast<std::size_t>(i)]))
      problems.push_back(p + "." + kDist[i] + ": must be finite");
  }
}

// ---------------------------------------------------------------------------------------------
// Reading. Every problem goes into `problems`; `bad` collects the keys already reported so that
// validation does not report the same key twice (a missing fx is not also "fx = 0: must be > 0").

class Reader {
 public:
  std::vector<std::string> problems;
  std::set<std::string> bad;

  // Reports keys of `map` not in `allowed`, and duplicated keys.
  void check_keys(const cv::FileNode& map, const std::string& prefix,
                  std::initializer_list<const char*> allowed) {
    std::set<std::string> seen;
    for (const std::string& k : map.keys()) {
      const std::string full = prefix.empty() ? k : prefix + "." + k;
      if (!seen.insert(k).second) {
        problems.push_back(full + ": duplicate key");
        bad.insert(full);
        continue;
      }
      bool ok = false;
      for (const char* a : allowed) ok = ok || k == a;
      if (!ok) {
        std::string list;
        for (const char* a : allowed) list += list.empty() ? a : std::string(", ") + a;
        problems.push_back(full + ": unknown key (allowed here: " + list + ")");
        bad.insert(full);
      }
    }
  }

  // A section that must be a map. Returns false (and reports) if present but not a map.
  bool section(const cv::FileNode& parent, const std::string& prefix, const char* key,
               bool required, cv::FileNode& out) {
    const std::string full = prefix.empty() ? key : prefix + "." + key;
    out = parent[key];
    if (out.empty() || out.isNone()) {
      if (required) missing(full);
      return false;
    }
    if (!out.isMap()) {
      wrong_type(full, out, "a map of keys ({ ... })");
      return false;
    }
    return true;
  }

  bool get_double(const cv::FileNode& map, const std::string& prefix, const char* key,
                  bool required, double& out) {
    const std::string full = prefix + "." + key;
    const cv::FileNode n = map[key];
    if (n.empty() || n.isNone()) {
      if (required) missing(full);
      return false;
    }
    if (!n.isInt() && !n.isReal()) {
      wrong_type(full, n, "a number");
      return false;
    }
    const double v = static_cast<double>(n);
    if (!std::isfinite(v)) return not_finite(full);
    out = v;
    return true;
  }

  bool get_int(const cv::FileNode& map, const std::string& prefix, const char* key, bool required,
               int& out) {
    const std::string full = prefix + "." + key;
    const cv::FileNode n = map[key];
    if (n.empty() || n.isNone()) {
      if (required) missing(full);
      return false;
    }
    if (!n.isInt()) {
      wrong_type(full, n, "an integer");
      return false;
    }
    out = static_cast<int>(n);
    return true;
  }

  // A word out of `allowed`; returns its index in `allowed`, or -1 (absent or wrong: then noted).
  int get_word(const cv::FileNode& map, const std::string& prefix, const char* key,
               std::initializer_list<const char*> allowed) {
    const std::string full = prefix + "." + key;
    const cv::FileNode n = map[key];
    if (n.empty() || n.isNone()) return -1;
    std::string list;
    for (const char* a : allowed) list += list.empty() ? a : std::string("|") + a;
    if (n.isString()) {
      int i = 0;
      for (const char* a : allowed) {
        if (n.string() == a) return i;
        ++i;
      }
    }
    wrong_type(full, n, list);
    return -1;
  }

  bool get_bool(const cv::FileNode& map, const std::string& prefix, const char* key, bool required,
                bool& out) {
    const std::string full = prefix + "." + key;
    const cv::FileNode n = map[key];
    if (n.empty() || n.isNone()) {
      if (required) missing(full);
      return false;
    }
    // OpenCV's YAML has no boolean type: accept 0/1 (what it writes) and the words true/false.
    if (n.isInt() && (static_cast<int>(n) == 0 || static_cast<int>(n) == 1)) {
      out = static_cast<int>(n) == 1;
      return true;
    }
    if (n.isString() && (n.string() == "true" || n.string() == "false")) {
      out = n.string() == "true";
      return true;
    }
    wrong_type(full, n, "0 or 1");
    return false;
  }

  // A flow or block sequence of exactly `count` numbers, row-major.
  bool get_numbers(const cv::FileNode& map, const std::string& prefix, const char* key,
                   bool required, std::size_t count, double* out) {
    const std::string full = prefix + "." + key;
    const cv::FileNode n = map[key];
    if (n.empty() || n.isNone()) {
      if (required) missing(full);
      return false;
    }
    if (!n.isSeq() || n.size() != count) {
      wrong_type(full, n, "a list of " + std::to_string(count) + " numbers");
      return false;
    }
    std::size_t i = 0;
    for (auto it = n.begin(); it != n.end(); ++it, ++i) {
      const cv::FileNode e = *it;
      if (!e.isInt() && !e.isReal()) {
        std::ostringstream os;
        os << full << "[" << i << "]: expected a number, got " << describe(e);
        problems.push_back(os.str());
        bad.insert(full);
        return false;
      }
      out[i] = static_cast<double>(e);
      if (!std::isfinite(out[i])) return not_finite(full + "[" + std::to_string(i) + "]");
    }
    return true;
  }

  // Every number in the file must be finite, including those kept only for the record (a registered
  // depth camera's own intrinsics), which validate() does not check: "1e400" reads as inf, and a
  // calibration holding one could not be saved and read back.
  bool not_finite(const std::string& full) {
    problems.push_back(full + ": must be a finite number (read as inf or nan)");
    bad.insert(full);
    return false;
  }

  void missing(const std::string& full) {
    problems.push_back(full + ": missing (required)");
    bad.insert(full);
  }

  void wrong_type(const std::string& full, const cv::FileNode& n, const std::string& expected) {
    problems.push_back(full + ": expected " + expected + ", got " + describe(n));
    bad.insert(full);
  }

  static std::string describe(const cv::FileNode& n) {
    if (n.isString()) return "a string (\"" + n.string() + "\")";
    if (n.isSeq()) return "a list of " + std::to_string(n.size()) + " items";
    if (n.isMap()) return "a map";
    if (n.isReal()) return "the real number " + fmt(static_cast<double>(n));
    if (n.isInt()) return "the integer " + std::to_string(static_cast<int>(n));
    return "nothing";
  }
};

void read_intrinsics(Reader& r, const cv::FileNode& map, const std::string& prefix, bool required,
                     CameraIntrinsics& c) {
  r.get_int(map, prefix, "width", required, c.width);
  r.get_int(map, prefix, "height", required, c.height);
  r.get_double(map, prefix, "fx", required, c.fx);
  r.get_double(map, prefix, "fy", required, c.fy);
  r.get_double(map, prefix, "cx", required, c.cx);
  r.get_double(map, prefix, "cy", required, c.cy);
  static const char* const kDist[5] = {"k1", "k2", "p1", "p2", "k3"};
  for (std::size_t i = 0; i < 5; ++i) r.get_double(map, prefix, kDist[i], false, c.dist[i]);
}

#define TRAV_INTRINSIC_KEYS "width", "height", "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"

Eigen::Matrix4d to_matrix4(const double* v) {
  Eigen::Matrix4d T;
  for (int i = 0; i < 16; ++i) T(i / 4, i % 4) = v[i];
  return T;
}

Eigen::Matrix3d to_matrix3(const double* v) {
  Eigen::Matrix3d R;
  for (int i = 0; i < 9; ++i) R(i / 3, i % 3) = v[i];
  return R;
}

Calibration parse_root(Reader& r, const cv::FileNode& root) {
  Calibration c;
  r.check_keys(root, "", {"color", "depth", "stereo", "imu", "rig"});

  cv::FileNode n;
  if (r.section(root, "", "color", true, n)) {
    r.check_keys(n, "color", {TRAV_INTRINSIC_KEYS});
    read_intrinsics(r, n, "color", true, c.color);
  } else {
    r.bad.insert("color");
  }

  if (r.section(root, "", "depth", true, n)) {
    r.check_keys(n, "depth",
                 {"scale", "registered_to_color", TRAV_INTRINSIC_KEYS, "T_color_depth", "range_m"});
    r.get_double(n, "depth", "scale", true, c.depth.scale);
    const bool have_reg =
        r.get_bool(n, "depth", "registered_to_color", true, c.depth.registered_to_color);
    // Depth in its own camera needs that camera and where it sits; registered depth may carry them
    // (they are kept for the record) but does not need them.
    const bool need_own = have_reg && !c.depth.registered_to_color;
    read_intrinsics(r, n, "depth", need_own, c.depth.intrinsics);
    double T[16];
    if (r.get_numbers(n, "depth", "T_color_depth", need_own, 16, T))
      c.depth.T_color_depth = to_matrix4(T);
    double range[2];
    if (r.get_numbers(n, "depth", "range_m", false, 2, range))
      c.depth.range_m = {range[0], range[1]};
  } else {
    r.bad.insert("depth");
  }

  if (r.section(root, "", "stereo", false, n)) {
    StereoCalibration& s = c.stereo;
    s.present = true;
    r.check_keys(n, "stereo",
                 {"baseline", "width", "height", "fx", "fy", "cx", "cy", "T_color_left", "left",
                  "right", "R_right_left", "t_right_left", "range_m", "kind"});
    r.get_double(n, "stereo", "baseline", true, s.baseline);
    r.get_int(n, "stereo", "width", true, s.rectified.width);
    r.get_int(n, "stereo", "height", true, s.rectified.height);
    r.get_double(n, "stereo", "fx", true, s.rectified.fx);
    r.get_double(n, "stereo", "fy", true, s.rectified.fy);
    r.get_double(n, "stereo", "cx", true, s.rectified.cx);
    r.get_double(n, "stereo", "cy", true, s.rectified.cy);
    double T[16];
    if (r.get_numbers(n, "stereo", "T_color_left", false, 16, T)) s.T_color_left = to_matrix4(T);
    double range[2];
    if (r.get_numbers(n, "stereo", "range_m", false, 2, range)) s.range_m = {range[0], range[1]};
    const int kind = r.get_word(n, "stereo", "kind", {"active", "passive"});
    if (kind >= 0)
      s.kind = kind == 0 ? StereoCalibration::Kind::Active : StereoCalibration::Kind::Passive;
    // Raw calibration: all four keys or none.
    const char* const raw_keys[4] = {"left", "right", "R_right_left", "t_right_left"};
    int raw_count = 0;
    for (const char* k : raw_keys) raw_count += n[k].empty() ? 0 : 1;
    if (raw_count > 0) {
      s.has_raw = true;
      cv::FileNode side;
      if (r.section(n, "stereo", "left", true, side)) {
        r.check_keys(side, "stereo.left", {TRAV_INTRINSIC_KEYS});
        read_intrinsics(r, side, "stereo.left", true, s.left_raw);
      } else {
        r.bad.insert("stereo.left");
      }
      if (r.section(n, "stereo", "right", true, side)) {
        r.check_keys(side, "stereo.right", {TRAV_INTRINSIC_KEYS});
        read_intrinsics(r, side, "stereo.right", true, s.right_raw);
      } else {
        r.bad.insert("stereo.right");
      }
      double R[9];
      if (r.get_numbers(n, "stereo", "R_right_left", true, 9, R)) s.R_right_left = to_matrix3(R);
      double t[3];
      if (r.get_numbers(n, "stereo", "t_right_left", true, 3, t))
        s.t_right_left = Eigen::Vector3d(t[0], t[1], t[2]);
    }
  }

  if (r.section(root, "", "imu", false, n)) {
    r.check_keys(n, "imu", {"R_camera_imu"});
    double R[9];
    if (r.get_numbers(n, "imu", "R_camera_imu", false, 9, R)) c.R_camera_imu = to_matrix3(R);
  }

  if (r.section(root, "", "rig", false, n)) {
    r.check_keys(n, "rig", {"camera_height", "environment"});
    r.get_double(n, "rig", "camera_height", false, c.camera_height);
    const int env = r.get_word(n, "rig", "environment", {"indoor", "outdoor"});
    if (env >= 0) c.environment = env == 0 ? RigEnvironment::Indoor : RigEnvironment::Outdoor;
  }
  return c;
}

// True when the validation message `p` is about a key the reader already reported (or a key inside
// a section that could not be read at all).
bool already_reported(const std::string& p, const std::set<std::string>& bad) {
  for (const std::string& b : bad) {
    if (p.compare(0, b.size(), b) != 0) continue;
    if (p.size() == b.size()) return true;
    const char next = p[b.size()];
    if (next == ' ' || next == ':' || next == '.' || next == '[') return true;
  }
  return false;
}

void emit_intrinsics(std::ostringstream& os, const CameraIntrinsics& c, bool with_size) {
  if (with_size) os << "width: " << c.width << ", height: " << c.height << ", ";
  os << "fx: " << fmt(c.fx) << ", fy: " << fmt(c.fy) << ", cx: " << fmt(c.cx)
     << ", cy: " << fmt(c.cy);
  if (c.has_distortion()) {
    os << ", k1: " << fmt(c.dist[0]) << ", k2: " << fmt(c.dist[1]) << ", p1: " << fmt(c.dist[2])
       << ", p2: " << fmt(c.dist[3]) << ", k3: " << fmt(c.dist[4]);
  }
}

bool same_intrinsics(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
         a.cx == b.cx && a.cy == b.cy && a.dist == b.dist;
}

CameraIntrinsics intrinsics(int w, int h, double fx, double fy, double cx, double cy,
                            std::array<double, 5> dist = {}) {
  CameraIntrinsics c;
  c.width = w;
  c.height = h;
  c.fx = fx;
  c.fy = fy;
  c.cx = cx;
  c.cy = cy;
  c.dist = dist;
  return c;
}

}  // namespace

bool operator==(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  return same_intrinsics(a, b);
}

bool operator==(const Calibration& a, const Calibration& b) {
  if (!same_intrinsics(a.color, b.color)) return false;
  if (a.depth.scale != b.depth.scale ||
      a.depth.registered_to_color != b.depth.registered_to_color ||
      !same_intrinsics(a.depth.intrinsics, b.depth.intrinsics) ||
      a.depth.T_color_depth != b.depth.T_color_depth || a.depth.range_m != b.depth.range_m) {
    return false;
  }
  if (a.stereo.present != b.stereo.present) return false;
  if (a.stereo.present) {
    const StereoCalibration& s = a.stereo;
    const StereoCalibration& t = b.stereo;
    if (s.baseline != t.baseline || !same_intrinsics(s.rectified, t.rectified) ||
        s.T_color_left != t.T_color_left || s.has_raw != t.has_raw || s.range_m != t.range_m ||
        s.kind != t.kind) {
      return false;
    }
    if (s.has_raw &&
        (!same_intrinsics(s.left_raw, t.left_raw) || !same_intrinsics(s.right_raw, t.right_raw) ||
         s.R_right_left != t.R_right_left || s.t_right_left != t.t_right_left)) {
      return false;
    }
  }
  return a.R_camera_imu == b.R_camera_imu && a.camera_height == b.camera_height &&
         a.environment == b.environment;
}

std::vector<std::string> validate(const Calibration& calib) {
  std::vector<std::string> problems;
  check_intrinsics(calib.color, "color", problems);

  const DepthCalibration& d = calib.depth;
  if (!(d.scale > 0.0 && d.scale <= 1.0))
    problems.push_back(kv("depth.scale", d.scale) + ": must be in (0, 1] m per unit");
  if (!d.registered_to_color) {
    check_intrinsics(d.intrinsics, "depth", problems);
    check_rigid(d.T_color_depth, "depth.T_color_depth", problems);
  }
  check_range(d.range_m, "depth.range_m", problems);

  const StereoCalibration& s = calib.stereo;
  if (s.present) {
    if (!(s.baseline > 0.0 && s.baseline <= 2.0)) {
      problems.push_back(kv("stereo.baseline", s.baseline) + ": must be in (0, 2] m");
    }
    check_intrinsics(s.rectified, "stereo", problems);
    if (s.rectified.has_distortion())
      problems.push_back("stereo: rectified intrinsics must have no distortion");
    check_rigid(s.T_color_left, "stereo.T_color_left", problems);
    check_range(s.range_m, "stereo.range_m", problems);
    if (s.has_raw) {
      check_intrinsics(s.left_raw, "stereo.left", problems);
      check_intrinsics(s.right_raw, "stereo.right", problems);
      check_rotation(s.R_right_left, "stereo.R_right_left", problems);
      if (!s.t_right_left.allFinite() || s.t_right_left.norm() <= 0.0) {
        problems.push_back("stereo.t_right_left: must be finite and non-zero");
      }
    }
  }

  check_rotation(calib.R_camera_imu, "imu.R_camera_imu", problems);
  if (!(calib.camera_height > 0.0 && calib.camera_height <= 3.0)) {
    problems.push_back(kv("rig.camera_height", calib.camera_height) + ": must be in (0, 3] m");
  }
  return problems;
}

Calibration parse_calibration(const std::string& yaml_text, const std::string& context) {
  // OpenCV reading from memory needs the "%YAML" directive to pick its YAML parser; a hand-written
  // file without it is still accepted.
  const bool has_directive = yaml_text.compare(0, 5, "%YAML") == 0;
  const std::string text = has_directive ? yaml_text : "%YAML:1.0\n" + yaml_text;
  const std::string guard = io::yaml_guard_problem(yaml_text);
  if (!guard.empty()) throw ConfigError(context + ": malformed YAML: " + guard);

  cv::FileStorage fs;
  try {
    fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    // OpenCV puts "(<line>): <reason>" of a parse error in `func`; otherwise its message is in
    // `err`.
    std::string reason = !e.func.empty() && e.func[0] == '(' ? e.func : e.err;
    int line = 0;
    const auto res = std::from_chars(reason.data() + std::min<std::size_t>(1, reason.size()),
                                     reason.data() + reason.size(), line);
    if (!reason.empty() && reason[0] == '(' && res.ec == std::errc() && *res.ptr == ')') {
      // Report the line of the user's text, not counting the directive we may have added.
      std::string rest(res.ptr + 1);
      if (rest.compare(0, 2, ": ") == 0) rest = rest.substr(2);
      reason = "line " + std::to_string(has_directive ? line : line - 1) + ": " + rest;
    }
    throw ConfigError(context + ": malformed YAML: " + reason);
  } catch (const std::exception& e) {
    // OpenCV 4.6 lets std::length_error out of some malformed flow maps ("color: { : 1 }").
    throw ConfigError(context + ": malformed YAML: the parser failed (" + e.what() + ")");
  }
  if (!fs.isOpened()) throw ConfigError(context + ": malformed YAML: OpenCV could not parse it");
  const cv::FileNode root = fs.root();
  if (!root.isMap())
    throw ConfigError(context + ": malformed YAML: expected a map with color and depth sections");

  Reader r;
  Calibration c = parse_root(r, root);
  for (const std::string& p : validate(c)) {
    if (!already_reported(p, r.bad)) r.problems.push_back(p);
  }
  throw_if_problems(context, r.problems);
  return c;
}

Calibration load_calibration(const std::string& path) {
  return parse_calibration(io::read_yaml_file(path, "calibration file"), path);
}

void save_calibration(const Calibration& calib, const std::string& path) {
  // Written by hand rather than with cv::FileStorage so that numbers come out in their shortest
  // exact form; the result is read back by cv::FileStorage (tested round trip).
  std::ostringstream os;
  os << "%YAML:1.0\n---\n";
  os << "# libtraversable calibration (docs/formats.md). Pixels, metres; transforms are row-major "
        "4x4.\n";
  os << "color: { ";
  emit_intrinsics(os, calib.color, true);
  os << " }\n";

  const DepthCalibration& d = calib.depth;
  os << "depth: { scale: " << fmt(d.scale)
     << ", registered_to_color: " << (d.registered_to_color ? 1 : 0);
  if (!d.registered_to_color || !same_intrinsics(d.intrinsics, CameraIntrinsics{})) {
    os << ",\n         ";
    emit_intrinsics(os, d.intrinsics, true);
  }
  if (!d.registered_to_color || d.T_color_depth != Eigen::Matrix4d::Identity()) {
    const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> T = d.T_color_depth;
    os << ",\n         T_color_depth: " << fmt_matrix(T.data(), 16);
  }
  if (d.range_m != DepthCalibration{}.range_m)
    os << ",\n         range_m: " << fmt_matrix(d.range_m.data(), 2);
  os << " }\n";

  const StereoCalibration& s = calib.stereo;
  if (s.present) {
    os << "stereo: { baseline: " << fmt(s.baseline) << ", ";
    emit_intrinsics(os, s.rectified, true);
    const Eigen::Matrix<double, 4, 4, Eigen::RowMajor> T = s.T_color_left;
    os << ",\n          T_color_left: " << fmt_matrix(T.data(), 16);
    if (s.range_m != StereoCalibration{}.range_m)
      os << ",\n          range_m: " << fmt_matrix(s.range_m.data(), 2);
    if (s.kind != StereoCalibration::Kind::Unknown) {
      os << ",\n          kind: "
         << (s.kind == StereoCalibration::Kind::Active ? "active" : "passive");
    }
    if (s.has_raw) {
      os << ",\n          left: { ";
      emit_intrinsics(os, s.left_raw, true);
      os << " },\n          right: { ";
      emit_intrinsics(os, s.right_raw, true);
      const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = s.R_right_left;
      os << " },\n          R_right_left: " << fmt_matrix(R.data(), 9)
         << ",\n          t_right_left: " << fmt_matrix(s.t_right_left.data(), 3);
    }
    os << " }\n";
  }

  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R = calib.R_camera_imu;
  os << "imu: { R_camera_imu: " << fmt_matrix(R.data(), 9) << " }\n";
  os << "rig: { camera_height: " << fmt(calib.camera_height);
  if (calib.environment != RigEnvironment::Unknown) {
    os << ", environment: " << (calib.environment == RigEnvironment::Indoor ? "indoor" : "outdoor");
  }
  os << " }\n";

  errno = 0;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) {
    const int e = errno;
    throw InputError(path + ": cannot write calibration file (" +
                     (e != 0 ? std::strerror(e) : "unknown reason") + ")");
  }
  out << os.str();
  out.flush();
  if (!out) throw InputError(path + ": error while writing calibration file");
}

std::vector<std::string> calibration_preset_names() {
  return {"tum-fr1", "tum-fr2", "tum-fr3", "sim"};
}

Calibration calibration_preset(const std::string& name) {
  Calibration c;
  if (name.rfind("tum-", 0) == 0) {
    // Published TUM RGB-D intrinsics of the colour camera (vision.in.tum.de "file formats" page;
    // the full-precision values are those of the dataset's ROS camera_info). Depth is
    // pre-registered by OpenNI and stored at 5000 units per metre.
    if (name == "tum-fr1") {
      c.color = intrinsics(640, 480, 517.306408, 516.469215, 318.643040, 255.313989,
                           {0.262383, -0.953104, -0.005358, 0.002628, 1.163314});
    } else if (name == "tum-fr2") {
      c.color = intrinsics(640, 480, 520.908620, 521.007327, 325.141442, 249.701764,
                           {0.231222, -0.784899, -0.003257, -0.000105, 0.917205});
    } else if (name == "tum-fr3") {
      // fr3 images were recorded with the factory calibration and are already undistorted.
      c.color = intrinsics(640, 480, 535.4, 539.2, 320.1, 247.6);
    } else {
      throw_if_problems("calibration preset",
                        {"unknown name \"" + name + "\"; known: tum-fr1, tum-fr2, tum-fr3, sim"});
    }
    c.depth.scale = 1.0 / 5000.0;
    c.depth.registered_to_color = true;
    c.depth.range_m = {0.5, 4.5};  // Kinect v1's documented depth range
    // The Kinect accelerometer logged by TUM reports specific force in axes x left, y up, z forward
    // (fr1/desk, camera looking down at a desk, reads ~(-0.08, +7.24, -6.66) m/s^2): a half turn
    // about the optical axis from the OpenCV camera frame. docs/formats.md explains the evidence.
    c.R_camera_imu = Eigen::Vector3d(-1.0, -1.0, 1.0).asDiagonal();
    return c;
  }
  if (name == "sim") {
    c.color = intrinsics(640, 480, 575.0, 575.0, 319.5, 239.5);
    c.depth.scale = 0.001;
    c.depth.registered_to_color = true;
    c.depth.range_m = {0.4, 4.0};  // SimDepthModel's indoor range (outdoor scenes: 0.5-6 m)
    c.stereo.present = true;
    c.stereo.baseline = 0.07;
    c.stereo.rectified = c.color;
    c.stereo.T_color_left = Eigen::Matrix4d::Identity();
    c.stereo.T_color_left(0, 3) = -0.025;
    c.camera_height = 1.5;
    return c;
  }
  throw_if_problems("calibration preset",
                    {"unknown name \"" + name + "\"; known: tum-fr1, tum-fr2, tum-fr3, sim"});
  return c;
}

}  // namespace trav
