// trav-calibrate: chessboard calibration of a rig from image folders (DESIGN.md "Contracts";
// docs/calibration.md). Exit codes: 0 written, 2 bad input or configuration (nothing written),
// 1 internal error.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/errors.hpp"
#include "traversable/rig_calibration.hpp"

namespace fs = std::filesystem;
namespace tc = trav::calibration;

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool is_image(const fs::path& p) {
  static const std::set<std::string> ext{".png", ".jpg", ".jpeg", ".bmp",
                                         ".pgm", ".ppm", ".tif",  ".tiff"};
  return ext.count(lower(p.extension().string())) != 0;
}

// The images of one camera, by view name. Views are paired across folders by file stem; when some
// stems start with the role ("left01.jpg", "ir_7.png"), only those are this camera's and the prefix
// (and a following '_' or '-') is dropped, so one folder can hold several cameras' views.
std::map<std::string, fs::path> list_views(const std::string& role, const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw trav::InputError("--" + role + " " + dir + ": not a folder");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.is_regular_file() && is_image(e.path())) files.push_back(e.path());
  }
  const bool prefixed = std::any_of(files.begin(), files.end(), [&](const fs::path& p) {
    return lower(p.stem().string()).rfind(role, 0) == 0;
  });
  std::map<std::string, fs::path> out;
  for (const fs::path& p : files) {
    std::string stem = p.stem().string();
    if (prefixed) {
      if (lower(stem).rfind(role, 0) != 0) continue;
      stem = stem.substr(role.size());
      if (!stem.empty() && (stem[0] == '_' || stem[0] == '-')) stem = stem.substr(1);
    }
    if (stem.empty()) continue;
    if (!out.emplace(stem, p).second) {
      throw trav::InputError("--" + role + " " + dir + ": two images for view " + stem + " (" +
                             out[stem].filename().string() + ", " + p.filename().string() + ")");
    }
  }
  if (out.empty())
    throw trav::InputError("--" + role + " " + dir + ": no images (.png, .jpg, ...)");
  return out;
}

// Writes `text` to `path` through a temporary file renamed into place: a failed run leaves no
// half-written file, and an existing file is only replaced by a complete one.
void write_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw trav::InputError(path + ": cannot write");
    out << text;
    out.flush();
    if (!out) throw trav::InputError(path + ": error while writing");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw trav::InputError(path + ": cannot write (" + ec.message() + ")");
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

double r4(double v) { return std::round(v * 1e4) / 1e4; }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"trav-calibrate: chessboard calibration of the rig (left/right stereo, IR, colour)"};
  std::map<std::string, std::string> dirs;
  std::string board_text, out_path, report_path;
  double square = 0.0, depth_scale = 0.001, camera_height = 1.5;
  bool quiet = false;
  app.add_option("--left", dirs["left"], "folder of left-camera views")->required();
  app.add_option("--right", dirs["right"], "folder of right-camera views")->required();
  app.add_option("--ir", dirs["ir"], "folder of IR (depth) camera views");
  app.add_option("--color", dirs["color"],
                 "folder of colour camera views (when it is not the left camera)");
  app.add_option("--board", board_text, "inner corners COLSxROWS, e.g. 9x6")->required();
  app.add_option("--square", square, "square size, metres")->required();
  app.add_option("--depth-scale", depth_scale, "metres per depth unit written to depth.scale")
      ->capture_default_str();
  app.add_option("--camera-height", camera_height,
                 "rig.camera_height written to calib.yaml, metres")
      ->capture_default_str();
  app.add_option("--out", out_path, "calib.yaml to write")->required();
  app.add_option("--report", report_path, "report.json to write");
  app.add_flag("--quiet,-q", quiet, "no summary on stdout");
  CLI11_PARSE(app, argc, argv);

  try {
    tc::RigParams rp;
    rp.mono.board.inner_corners = tc::Board::parse_size(board_text);
    rp.mono.board.square_m = square;
    rp.depth_scale = depth_scale;
    rp.camera_height = camera_height;
    trav::throw_if_problems("trav-calibrate", rp.validate());
    tc::CornerDetector::Params dp;
    dp.board = rp.mono.board;
    const tc::CornerDetector detect(dp);

    std::map<std::string, std::map<std::string, fs::path>> files;
    for (const auto& [role, dir] : dirs) {
      if (!dir.empty()) files[role] = list_views(role, dir);
    }
    std::vector<std::string> warnings;
    // Views are paired by name: say which a camera lacks.
    const auto& left = files.at("left");
    for (const auto& [role, f] : files) {
      if (role == "left") continue;
      std::vector<std::string> missing, extra;
      for (const auto& [v, p] : left)
        if (f.count(v) == 0) missing.push_back(v);
      for (const auto& [v, p] : f)
        if (left.count(v) == 0) extra.push_back(v);
      const auto join = [](const std::vector<std::string>& v) {
        std::string s;
        for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
        return s;
      };
      if (!missing.empty()) {
        warnings.push_back(role + ": no image for view(s) " + join(missing) +
                           " of the left folder; "
                           "those views calibrate the left camera only");
      }
      if (!extra.empty()) {
        warnings.push_back(role + ": view(s) " + join(extra) +
                           " have no left image; they calibrate "
                           "the " +
                           role + " camera only");
      }
    }

    std::map<std::string, std::vector<tc::ViewDetection>> views;
    for (const auto& [role, f] : files) {
      for (const auto& [v, p] : f) {
        const cv::Mat img = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
        if (img.empty())
          throw trav::InputError(p.string() + ": cannot read the image (missing or corrupt)");
        views[role].push_back(detect(img, v));
      }
    }

    const tc::RigResult rig = tc::calibrate_rig(views, rp);
    warnings.insert(warnings.end(), rig.warnings.begin(), rig.warnings.end());

    // calib.yaml: through save_calibration (the library's writer) into a temporary file, checked by
    // loading it back, then renamed into place.
    const std::string tmp_yaml = out_path + ".tmp";
    trav::save_calibration(rig.calib, tmp_yaml);
    if (trav::load_calibration(tmp_yaml) != rig.calib) {
      throw std::runtime_error(out_path + ": the written calibration does not load back unchanged");
    }
    const std::string yaml_text = read_text(tmp_yaml);
    std::error_code ec;
    fs::remove(tmp_yaml, ec);

    nlohmann::json rep;
    rep["cameras"] = nlohmann::json::object();
    for (const auto& [role, r] : rig.cameras) {
      nlohmann::json cam;
      cam["rms_px"] = r4(r.rms_px);
      nlohmann::json pv = nlohmann::json::object();
      for (const auto& [v, e] : r.per_view_px) pv[v] = r4(e);
      cam["per_view_px"] = pv;
      cam["coverage"] = {{"x", r4(r.coverage[0])},
                         {"y", r4(r.coverage[1])},
                         {"size", r4(r.coverage[2])},
                         {"skew", r4(r.coverage[3])}};
      rep["cameras"][role] = cam;
    }
    rep["stereo"] = {{"rms_px", r4(rig.left_right.rms_px)},
                     {"epipolar_px", r4(rig.left_right.epipolar_px)},
                     {"baseline_m", std::round(rig.left_right.baseline_m() * 1e6) / 1e6}};
    nlohmann::json rej = nlohmann::json::array();
    for (const tc::Rejection& r : rig.rejected)
      rej.push_back({{"camera", r.camera}, {"view", r.view}, {"reason", r.reason}});
    rep["rejected"] = rej;

    if (!report_path.empty()) write_atomically(report_path, rep.dump(2) + "\n");
    write_atomically(out_path, yaml_text);

    for (const std::string& w : warnings) std::cerr << "trav-calibrate: warning: " << w << "\n";
    if (!quiet) {
      std::cout << std::fixed << std::setprecision(3);
      for (const auto& [role, r] : rig.cameras) {
        std::cout << role << ": " << r.used_views.size() << " views, RMS " << r.rms_px << " px, fx "
                  << r.intrinsics.fx << " fy " << r.intrinsics.fy << " cx " << r.intrinsics.cx
                  << " cy " << r.intrinsics.cy << ", coverage x " << r.coverage[0] << " y "
                  << r.coverage[1] << " size " << r.coverage[2] << " skew " << r.coverage[3]
                  << "\n";
      }
      const auto pair = [](const tc::PairResult& p) {
        std::cout << p.a << "-" << p.b << ": " << p.views.size() << " views, RMS " << p.rms_px
                  << " px, epipolar " << p.epipolar_px << " px, baseline "
                  << p.baseline_m() * 1000.0 << " mm\n";
      };
      pair(rig.left_right);
      if (rig.left_ir) pair(*rig.left_ir);
      if (rig.right_ir) pair(*rig.right_ir);
      if (rig.left_color) pair(*rig.left_color);
      for (const tc::Rejection& r : rig.rejected) {
        std::cout << "rejected " << r.camera << " view " << r.view << ": " << r.reason << "\n";
      }
      std::cout << "wrote " << out_path << (report_path.empty() ? "" : " and " + report_path)
                << "\n";
    }
    return 0;
  } catch (const trav::ConfigError& e) {
    std::cerr << "trav-calibrate: error: " << e.what() << "\n";
    return 2;
  } catch (const trav::InputError& e) {
    std::cerr << "trav-calibrate: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "trav-calibrate: internal error: " << e.what() << "\n";
    return 1;
  }
}
