// trav-calibrate: chessboard calibration of a rig from image folders, or from a live stereo camera
// whose kept views are written to folders first (DESIGN.md "Contracts"; docs/calibration.md). Exit
// codes: 0 written, 2 bad input or configuration (nothing written), 1 internal error.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "common/live_app.hpp"
#include "traversable/calibration.hpp"
#include "traversable/encodable_space.hpp"
#include "traversable/errors.hpp"
#include "traversable/rig_calibration.hpp"
#include "traversable/source_registry.hpp"

namespace fs = std::filesystem;
namespace tc = trav::calibration;

namespace {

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

// "ax,ay,az" (m/s^2) -> vector; throws ConfigError naming the option.
Eigen::Vector3d parse_accel(const std::string& text) {
  Eigen::Vector3d a;
  char c1 = 0, c2 = 0;
  std::istringstream is(text);
  if (!(is >> a[0] >> c1 >> a[1] >> c2 >> a[2]) || c1 != ',' || c2 != ',' ||
      !(is >> std::ws).eof() || !a.allFinite() || a.norm() < 5.0 || a.norm() > 15.0) {
    throw trav::ConfigError("--accel \"" + text +
                            "\": expected ax,ay,az in m/s^2 of the IMU at rest (|a| about 9.81)");
  }
  return a;
}

// --gravity FILE: "<view> ax ay az" per line (m/s^2, IMU frame, at rest), '#' comments.
std::vector<tc::GravityReading> parse_gravity(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw trav::ConfigError("--gravity " + path + ": not a readable regular file");
  if (fs::file_size(path, ec) > 1024 * 1024)
    throw trav::ConfigError("--gravity " + path + ": larger than 1 MB, not a list of readings");
  std::ifstream in(path);
  std::vector<tc::GravityReading> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    const std::size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream is(line);
    tc::GravityReading r;
    if (!(is >> r.view)) continue;  // blank
    if (!(is >> r.accel[0] >> r.accel[1] >> r.accel[2]) || !(is >> std::ws).eof()) {
      throw trav::ConfigError("--gravity " + path + ":" + std::to_string(n) +
                              ": expected '<view> ax ay az' (m/s^2 at rest)");
    }
    out.push_back(r);
  }
  if (out.empty()) throw trav::ConfigError("--gravity " + path + ": no readings");
  return out;
}

struct CaptureOptions {
  std::string source, dir;
  double seconds = 600.0;
  int still_frames = 3;
  bool quiet = false;
};

std::string bars(const std::array<double, 4>& p) {
  std::ostringstream os;
  const char* names[4] = {"x", "y", "size", "skew"};
  for (int i = 0; i < 4; ++i) {
    const int full =
        static_cast<int>(std::lround(std::clamp(p[static_cast<std::size_t>(i)], 0.0, 1.0) * 10));
    os << (i ? "  " : "") << names[i] << " [" << std::string(static_cast<std::size_t>(full), '#')
       << std::string(static_cast<std::size_t>(10 - full), '.') << "]";
  }
  return os.str();
}

// Live capture: frames of the stereo camera `o.source` through ViewCollector; every kept pair is
// written to o.dir/left/NN.png and o.dir/right/NN.png (so the run can be replayed from those
// folders), with the coverage bars on stdout. Ends when the coverage is good enough, the stream
// ends, or after o.seconds. Returns the number of views kept.
int capture_views(const CaptureOptions& o, const tc::Board& board) {
  // Opened through the SourceRegistry like every source (trav-run's grammar and messages); the
  // rig is being calibrated, so the camera needs no --calib here.
  if (trav::app::sources().kind(o.source) != trav::SourceRegistry::Kind::Live) {
    throw trav::ConfigError("--source " + o.source + ": not a live camera (" +
                            trav::app::sources().usage(trav::SourceRegistry::Kind::Live) + ")");
  }
  trav::SourceRegistry::Context ctx;
  ctx.calibrating = true;
  trav::SourceRegistry::LiveSensors live = trav::app::sources().open_live(o.source, ctx);
  trav::SensorSet cam = live.open(0);
  if (!cam.stereo) {
    throw trav::ConfigError(
        "--source " + o.source +
        ": the camera has no stereo stream (calibration needs the left/right pair)");
  }
  tc::ViewCollector::Params vp;
  vp.detector.board = board;
  vp.still_frames = o.still_frames;
  tc::ViewCollector collect(vp);
  const tc::CaptureResult r = tc::capture_views(
      *cam.stereo, collect, o.dir, o.seconds,
      [&](const std::string& name, int frame, const tc::ViewCollector::Decision& d) {
        if (o.quiet) return;
        if (d.kept)
          std::cout << "view " << name << " kept (frame " << frame << ")  " << bars(d.progress)
                    << "\n";
        if (d.good_enough)
          std::cout << "coverage good enough after " << collect.kept() << " views\n";
      });
  if (!o.quiet) std::cout << "capture: " << r.frames << " frames, " << r.kept << " views kept\n";
  return static_cast<int>(r.kept);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"trav-calibrate: chessboard calibration of the rig (left/right stereo, IR, colour)"};
  std::map<std::string, std::string> dirs;
  std::string board_text, out_path, report_path;
  double square = 0.0, depth_scale = 0.001, camera_height = 1.5, user_height = 0.0;
  std::string accel_text, gravity_path;
  bool quiet = false;
  CaptureOptions cap;
  auto* left_opt = app.add_option("--left", dirs["left"], "folder of left-camera views");
  auto* right_opt = app.add_option("--right", dirs["right"], "folder of right-camera views");
  auto* source_opt = app.add_option(
      "--source", cap.source,
      "live stereo camera (a camera URI as in trav-run: uvc-stereo:..., sbs:..., realsense:...): "
      "capture the views first");
  auto* capture_opt =
      app.add_option("--capture", cap.dir,
                     "with --source: folder the kept views are written to (DIR/left, DIR/right)");
  app.add_option("--seconds", cap.seconds, "with --source: stop capturing after this long")
      ->check(CLI::Range(1.0, 3600.0))
      ->capture_default_str();
  app.add_option("--still-frames", cap.still_frames,
                 "with --source: consecutive frames the board must be still before a view is kept")
      ->check(CLI::Range(1, 300))
      ->capture_default_str();
  source_opt->needs(capture_opt)->excludes(left_opt)->excludes(right_opt);
  capture_opt->needs(source_opt);
  app.add_option("--ir", dirs["ir"], "folder of IR (depth) camera views");
  app.add_option("--color", dirs["color"],
                 "folder of colour camera views (when it is not the left camera)");
  app.add_option("--board", board_text, "inner corners COLSxROWS, e.g. 9x6")->required();
  app.add_option("--square", square, "square size, metres")->required();
  app.add_option("--depth-scale", depth_scale, "metres per depth unit written to depth.scale")
      ->capture_default_str();
  auto* height_opt = app.add_option("--camera-height", camera_height,
                                    "rig.camera_height written to calib.yaml, metres")
                         ->capture_default_str();
  app.add_option("--user-height", user_height,
                 "wearer's height, metres: rig.camera_height from it (eye height) and the "
                 "encodable-space figures")
      ->excludes(height_opt);
  app.add_option(
      "--accel", accel_text,
      "accelerometer at rest as worn, \"ax,ay,az\" m/s^2 in the IMU frame: the measured tilt");
  app.add_option("--gravity", gravity_path,
                 "accelerometer at rest per view, lines \"<view> ax ay az\" (m/s^2, IMU frame), "
                 "the board fixed in the world: imu.R_camera_imu from them");
  app.add_option("--out", out_path, "calib.yaml to write")->required();
  app.add_option("--report", report_path, "report.json to write");
  app.add_flag("--quiet,-q", quiet, "no summary on stdout");
  CLI11_PARSE(app, argc, argv);
  if (cap.source.empty() && (dirs["left"].empty() || dirs["right"].empty())) {
    std::cerr << "trav-calibrate: --left and --right (image folders) or --source and --capture (a "
                 "live stereo camera) are required\n";
    return 2;
  }
  cap.quiet = quiet;

  try {
    tc::RigParams rp;
    rp.mono.board.inner_corners = tc::Board::parse_size(board_text);
    rp.mono.board.square_m = square;
    rp.depth_scale = depth_scale;
    if (user_height != 0.0)
      camera_height = trav::EncodableSpace::camera_height_for_user(user_height);
    rp.camera_height = camera_height;
    std::optional<Eigen::Vector3d> accel;
    if (!accel_text.empty()) accel = parse_accel(accel_text);
    if (!gravity_path.empty()) rp.gravity = parse_gravity(gravity_path);
    trav::throw_if_problems("trav-calibrate", rp.validate());
    tc::CornerDetector::Params dp;
    dp.board = rp.mono.board;
    const tc::CornerDetector detect(dp);

    if (!cap.source.empty()) {
      if (capture_views(cap, rp.mono.board) == 0)
        throw trav::InputError("--source " + cap.source +
                               ": no view kept (no still, sharp board seen in both eyes)");
      dirs["left"] = (fs::path(cap.dir) / "left").string();
      dirs["right"] = (fs::path(cap.dir) / "right").string();
    }
    // Listed, paired by name, read and detected by the library (detection on two threads).
    cv::setNumThreads(2);
    const tc::FolderViews folders = tc::detect_folder_views(dirs, detect);
    std::vector<std::string> warnings = folders.warnings;
    const tc::RigResult rig = tc::calibrate_rig(folders.views, rp, &folders.images);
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

    // Tilt and the encodable space (Sound of Vision Table III) of each depth-giving sensor: the
    // rectified stereo pair and, with --ir, the depth (IR) camera, with their calib.yaml ranges.
    struct Sensor {
      std::string name;
      trav::CameraIntrinsics K;
      std::array<double, 2> range;
    };
    std::vector<Sensor> sensors{{"stereo", rig.calib.stereo.rectified, rig.calib.stereo.range_m}};
    if (!rig.calib.depth.registered_to_color) {
      sensors.push_back({"depth", rig.calib.depth.intrinsics, rig.calib.depth.range_m});
    }
    std::vector<double> vfovs;
    vfovs.reserve(sensors.size());
    for (const Sensor& s : sensors) vfovs.push_back(s.K.vfov_deg());
    const double recommended = trav::EncodableSpace::recommended_tilt_deg(vfovs);
    const trav::EncodableSpace space;
    double measured = std::nan("");
    if (accel) {
      // An accelerometer at rest reads +g along world up (DESIGN.md); the optical axis (camera z)
      // dips below the horizontal by asin(-up_z).
      const Eigen::Vector3d up = (rig.calib.R_camera_imu * *accel).normalized();
      measured = std::asin(std::clamp(-up.z(), -1.0, 1.0)) * 180.0 / CV_PI;
    }
    nlohmann::json tilt;
    tilt["camera_height_m"] = r4(camera_height);
    tilt["recommended_deg"] = r4(recommended);
    tilt["measured_deg"] = accel ? nlohmann::json(r4(measured)) : nlohmann::json(nullptr);
    const auto num = [](float v) {
      return std::isfinite(v) ? nlohmann::json(r4(v)) : nlohmann::json(nullptr);
    };
    nlohmann::json per = nlohmann::json::object();
    for (const Sensor& s : sensors) {
      nlohmann::json j;
      j["vfov_deg"] = r4(s.K.vfov_deg());
      const std::pair<const char*, double> at[2] = {{"at_recommended", recommended},
                                                    {"at_measured", measured}};
      for (const auto& [key, deg] : at) {
        if (std::isnan(deg)) {
          j[key] = nullptr;
          continue;
        }
        const trav::EncodableLimits e =
            space.from_vfov(s.K.vfov_deg(), s.range, camera_height, deg);
        j[key] = {{"d1_m", num(e.d1_m)}, {"d2_m", num(e.d2_m)}, {"head_min_m", num(e.head_min_m)}};
      }
      per[s.name] = j;
    }
    tilt["sensors"] = per;
    // The IMU-to-camera rotation needs accelerometer readings in three or more board-relative poses
    // (--gravity); image folders alone do not observe it.
    if (rig.imu) {
      tilt["R_camera_imu"] = {{"source", "gravity"},
                              {"views", rig.imu->views.size()},
                              {"residual_rms_deg", r4(rig.imu->residual_rms_deg)},
                              {"residual_max_deg", r4(rig.imu->residual_max_deg)},
                              {"spread_deg", r4(rig.imu->spread_deg)}};
    } else {
      tilt["R_camera_imu"] =
          "not observable from image folders without --gravity: identity written";
    }
    rep["tilt"] = tilt;

    if (!report_path.empty()) write_atomically(report_path, rep.dump(2) + "\n");
    write_atomically(out_path, yaml_text);

    for (const std::string& w : warnings) std::cerr << "trav-calibrate: warning: " << w << "\n";
    if (!quiet) {
      std::cout << std::fixed << std::setprecision(3);
      for (const auto& [role, r] : rig.cameras) {
        std::cout << role << ": " << r.used_views.size() << " views, RMS " << r.rms_px << " px, fx "
                  << r.intrinsics.fx << " fy " << r.intrinsics.fy << " cx " << r.intrinsics.cx
                  << " cy " << r.intrinsics.cy << ", coverage x " << r.coverage[0] << " y "
                  << r.coverage[1] << " size " << r.coverage[2] << " skew " << r.coverage[3];
        const auto refined = rig.refinement_rms_px.find(role);
        if (refined != rig.refinement_rms_px.end()) {
          std::cout << " (RMS " << refined->second.front() << " px before the board-plane "
                    << "refinement)";
        }
        std::cout << "\n";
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
      std::cout << "camera height " << camera_height << " m, recommended tilt " << recommended
                << " deg";
      if (accel) std::cout << ", measured tilt " << measured << " deg";
      std::cout << "\n";
      for (const auto& [name, j] : rep["tilt"]["sensors"].items()) {
        const auto& e = j[accel ? "at_measured" : "at_recommended"];
        std::cout << "  " << name << " (VFOV " << j["vfov_deg"].get<double>() << " deg) at the "
                  << (accel ? "measured" : "recommended") << " tilt: d1 " << e["d1_m"] << " m, d2 "
                  << e["d2_m"] << " m, head level from " << e["head_min_m"] << " m\n";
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
