#include "common/run_output.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <sstream>
#include <utility>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "traversable/errors.hpp"

namespace fs = std::filesystem;

namespace trav::app {
namespace {

double round3(double v) { return std::round(v * 1000.0) / 1000.0; }

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(mid), v.end());
  return v[mid];
}

}  // namespace

nlohmann::ordered_json frame_record(const std::string& stamp, const Pipeline::FrameResult& r,
                                    double sync_ms) {
  nlohmann::ordered_json j;
  j["stamp"] = stamp;
  j["status"] = to_string(r.status);
  if (r.has_plane) {
    j["plane"] = nlohmann::ordered_json::array(
        {static_cast<double>(r.plane.n.x()), static_cast<double>(r.plane.n.y()),
         static_cast<double>(r.plane.n.z()), static_cast<double>(r.plane.d)});
  } else {
    j["plane"] = nullptr;
  }
  j["prelim_px"] = r.prelim_px;
  j["trav_px"] = r.trav_px;
  nlohmann::ordered_json cues = nlohmann::ordered_json::array();
  for (const Cue& c : r.cues) {
    nlohmann::ordered_json cj;
    cj["azimuth_deg"] = round3(c.azimuth_deg);
    cj["length_m"] = round3(c.length_m);
    cj["width_m"] = round3(c.width_m);
    cj["gain"] = round3(c.gain);
    cj["pitch_hz"] = round3(c.pitch_hz);
    cj["state"] = to_string(c.state);
    cues.push_back(std::move(cj));
  }
  j["cues"] = std::move(cues);
  nlohmann::ordered_json ms;
  ms["sync"] = round3(sync_ms);
  ms["enhance"] = round3(r.ms.enhance);
  ms["transform"] = round3(r.ms.transform);
  ms["ransac"] = round3(r.ms.ransac);
  // The wall barrier is part of the growing step here (DESIGN.md fixes these keys).
  ms["grow"] = round3(r.ms.walls + r.ms.grow);
  ms["sonify"] = round3(r.ms.sonify);
  ms["total"] = round3(r.ms.total + sync_ms);
  j["ms"] = std::move(ms);
  if (!r.reason.empty()) j["reason"] = r.reason;
  if (r.depth_source != nullptr) {
    // The enhancer's density breakdown (shares of the colour image): sensor, stereo in the left
    // rectified image, stereo registered to colour, fused, and the final (densified) depth.
    nlohmann::ordered_json d;
    d["sensor"] = round3(r.density.sensor);
    d["stereo_left"] = round3(r.density.stereo_left);
    d["stereo"] = round3(r.density.stereo);
    d["fused"] = round3(r.density.fused);
    d["final"] = round3(r.density.final);
    d["in_range"] = round3(r.density.in_range);
    j["density"] = std::move(d);
  }
  j["expanded_px"] = r.expanded_px;
  j["valid_depth_px"] = r.valid_depth_px;
  // DESIGN.md, "Contracts for what comes after the ground": null for unknown limits and kNone.
  const auto metres = [](float v) -> nlohmann::ordered_json {
    if (!std::isfinite(v)) return nullptr;
    return round3(v);
  };
  nlohmann::ordered_json enc;
  enc["d1_m"] = r.encodable.known ? metres(r.encodable.d1_m) : nullptr;
  enc["d2_m"] = r.encodable.known ? metres(r.encodable.d2_m) : nullptr;
  enc["head_min_m"] = r.encodable.known ? metres(r.encodable.head_min_m) : nullptr;
  j["encodable"] = std::move(enc);
  nlohmann::ordered_json scan;
  scan["from_deg"] = round3(r.scan.from_deg);
  scan["bin_deg"] = round3(r.scan.bin_deg);
  const auto bins = [&](const std::vector<float>& v) {
    nlohmann::ordered_json a = nlohmann::ordered_json::array();
    for (float x : v) a.push_back(metres(x));
    return a;
  };
  scan["body"] = bins(r.scan.body);
  scan["head"] = bins(r.scan.head);
  scan["dropoff"] = bins(r.scan.dropoff);
  nlohmann::ordered_json unknown = nlohmann::ordered_json::array();
  for (std::uint8_t u : r.scan.unknown) unknown.push_back(u != 0);
  scan["unknown"] = std::move(unknown);
  j["scan"] = std::move(scan);
  nlohmann::ordered_json obstacles = nlohmann::ordered_json::array();
  for (const Obstacle& o : r.obstacles) {
    nlohmann::ordered_json oj;
    oj["id"] = o.id;
    oj["kind"] = to_string(o.kind);
    oj["bearing_deg"] = round3(o.bearing_deg);
    oj["from_deg"] = round3(o.from_deg);
    oj["to_deg"] = round3(o.to_deg);
    oj["distance_m"] = round3(o.distance_m);
    oj["width_m"] = round3(o.width_m);
    oj["bottom_m"] = round3(o.bottom_m);
    oj["top_m"] = round3(o.top_m);
    oj["source"] = to_string(o.source);
    obstacles.push_back(std::move(oj));
  }
  j["obstacles"] = std::move(obstacles);
  // DESIGN.md's `doors`; null when the doors stage did not run (off in params.yaml, or the frame
  // was not judged): "not looked" is not "no door".
  if (r.doors_checked) {
    nlohmann::ordered_json doors = nlohmann::ordered_json::array();
    for (const Door& d : r.doors) {
      nlohmann::ordered_json dj;
      dj["bearing_deg"] = round3(d.bearing_deg);
      dj["distance_m"] = round3(d.distance_m);
      dj["width_m"] = round3(d.width_m);
      dj["height_m"] = round3(d.height_m);
      dj["state"] = to_string(d.state);
      doors.push_back(std::move(dj));
    }
    j["doors"] = std::move(doors);
  } else {
    j["doors"] = nullptr;
  }
  return j;
}

std::string frame_file_stem(const FrameSet& f) {
  const std::string& s = f.stamp_str;
  const bool safe =
      !s.empty() && s.size() < 128 && s.find("..") == std::string::npos &&
      std::all_of(s.begin(), s.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
      });
  if (safe) return s;
  return "frame_" + std::to_string(f.index);
}

namespace {

cv::Scalar kind_colour(HazardKind k) {
  switch (k) {
    case HazardKind::Body:
      return {40, 40, 240};  // red
    case HazardKind::Head:
      return {240, 40, 240};  // magenta
    case HazardKind::Dropoff:
      return {0, 230, 255};  // yellow
  }
  return {255, 255, 255};
}

// Obstacles as kind-coloured boxes with their distance (the box is the projection of the obstacle's
// bearing span at its nearest distance between its bottom and top), and the scan as a top-down
// strip in the top-right corner: the camera at the bottom centre, one ray per bin to d2 (grey =
// unknown), body red, head magenta, drop-off yellow.
void draw_hazards(const Pipeline::FrameResult& r, const CameraIntrinsics& K, cv::Mat& out) {
  constexpr double kDeg = 3.14159265358979323846 / 180.0;
  const float h =
      r.encodable.known && r.encodable.camera_height_m > 0.f ? r.encodable.camera_height_m : 1.5f;
  const Eigen::Matrix3f Rt = r.attitude.R_world_camera.transpose();
  for (const Obstacle& o : r.obstacles) {
    std::vector<cv::Point> pts;
    for (float b : {o.from_deg, o.to_deg}) {
      for (float z : {o.bottom_m, o.top_m}) {
        const Eigen::Vector3f pw(o.distance_m * static_cast<float>(std::sin(b * kDeg)),
                                 o.distance_m * static_cast<float>(std::cos(b * kDeg)), z - h);
        const Eigen::Vector3f pc = Rt * pw;
        if (pc.z() < 0.05f) continue;
        pts.emplace_back(static_cast<int>(K.fx * pc.x() / pc.z() + K.cx),
                         static_cast<int>(K.fy * pc.y() / pc.z() + K.cy));
      }
    }
    if (pts.size() < 2) continue;
    const cv::Rect box = cv::boundingRect(pts) & cv::Rect(0, 0, out.cols, out.rows);
    if (box.area() <= 0) continue;
    const cv::Scalar col = kind_colour(o.kind);
    cv::rectangle(out, box, col, o.age_frames > 0 ? 1 : 2);
    std::ostringstream lab;
    lab << std::fixed << std::setprecision(1) << o.distance_m << "m";
    if (o.age_frames > 0) lab << " (mem)";
    const cv::Point at(box.x + 2, std::max(12, box.y - 4));
    cv::putText(out, lab.str(), at, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 3);
    cv::putText(out, lab.str(), at, cv::FONT_HERSHEY_SIMPLEX, 0.45, col, 1);
  }
  const VirtualScan& s = r.scan;
  if (s.bins() == 0) return;
  const float d2 = r.encodable.known && r.encodable.d2_m > 0.f ? r.encodable.d2_m : 5.f;
  const int sw = 180, sh = 110;
  const cv::Rect strip(out.cols - sw - 4, 28, sw, sh);
  if ((strip & cv::Rect(0, 0, out.cols, out.rows)) != strip) return;
  cv::Mat roi = out(strip);
  roi *= 0.35;
  const float scale = static_cast<float>(sh - 8) / d2;
  const cv::Point2f origin(sw * 0.5f, sh - 4.f);
  const auto at = [&](float bearing, float dist) {
    return cv::Point(
        static_cast<int>(origin.x + dist * scale * static_cast<float>(std::sin(bearing * kDeg))),
        static_cast<int>(origin.y - dist * scale * static_cast<float>(std::cos(bearing * kDeg))));
  };
  for (int i = 0; i < s.bins(); ++i) {
    const std::size_t k = static_cast<std::size_t>(i);
    const float b = s.centre_deg(i);
    const bool unknown = s.unknown[k] != 0;
    const float reach = std::isfinite(s.body[k]) ? std::min(s.body[k], d2) : d2;
    cv::line(roi, at(b, 0.f), at(b, reach),
             unknown ? cv::Scalar(120, 120, 120) : cv::Scalar(60, 160, 60), 1);
    if (std::isfinite(s.body[k]))
      cv::circle(roi, at(b, std::min(s.body[k], d2)), 2, kind_colour(HazardKind::Body), cv::FILLED);
    if (std::isfinite(s.head[k]))
      cv::circle(roi, at(b, std::min(s.head[k], d2)), 2, kind_colour(HazardKind::Head), cv::FILLED);
    if (std::isfinite(s.dropoff[k]))
      cv::circle(roi, at(b, std::min(s.dropoff[k], d2)), 2, kind_colour(HazardKind::Dropoff),
                 cv::FILLED);
  }
  cv::rectangle(out, strip, cv::Scalar(255, 255, 255), 1);
  std::ostringstream lab;
  lab << "scan to " << std::fixed << std::setprecision(0) << d2 << " m";
  cv::putText(out, lab.str(), {strip.x + 4, strip.y + 14}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
              cv::Scalar(255, 255, 255), 1);
}

}  // namespace

void draw_overlay(const cv::Mat& color, const Pipeline::FrameResult& r, const CameraIntrinsics& K,
                  cv::Mat& out) {
  if (color.empty()) {
    out.create(K.height, K.width, CV_8UC3);
    out.setTo(cv::Scalar(40, 40, 40));
  } else {
    color.copyTo(out);
  }
  // Tints: preliminary ground green, expanded area cyan (both at 45 %), so a person can see which
  // part came from depth and which from colour growing.
  const auto tint = [&out](const cv::Mat& mask, const cv::Scalar& bgr) {
    if (mask.empty() || mask.size() != out.size()) return;
    cv::Mat layer(out.size(), CV_8UC3, bgr);
    cv::Mat blended;
    cv::addWeighted(out, 0.55, layer, 0.45, 0.0, blended);
    blended.copyTo(out, mask);
  };
  if (r.status == Status::Ok) {
    cv::Mat prelim_trav;
    if (!r.prelim_mask.empty() && !r.traversable.empty())
      cv::bitwise_and(r.prelim_mask, r.traversable, prelim_trav);
    tint(prelim_trav, cv::Scalar(60, 200, 60));
    tint(r.expanded, cv::Scalar(230, 200, 40));
  } else {
    cv::rectangle(out, cv::Rect(0, 0, out.cols, out.rows), cv::Scalar(0, 0, 255), 8);
  }
  // Status line.
  std::ostringstream head;
  head << to_string(r.status);
  if (!r.reason.empty()) head << ": " << r.reason;
  cv::putText(out, head.str().substr(0, 80), {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0), 3);
  cv::putText(out, head.str().substr(0, 80), {8, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(255, 255, 255), 1);
  draw_hazards(r, K, out);
  // Cues: one bar per sector along the bottom, height = gain, label = length/width.
  const int n = static_cast<int>(r.cues.size());
  if (n == 0) return;
  const int w = out.cols / n;
  for (int i = 0; i < n; ++i) {
    const Cue& c = r.cues[static_cast<std::size_t>(i)];
    const cv::Scalar col = c.state == CueState::Ok        ? cv::Scalar(80, 220, 80)
                           : c.state == CueState::Blocked ? cv::Scalar(90, 90, 220)
                                                          : cv::Scalar(0, 165, 255);
    const int bar = static_cast<int>(std::clamp(c.gain, 0.f, 1.f) * 80.f);
    const int x0 = i * w + 6;
    cv::rectangle(out, cv::Rect(x0, out.rows - 30 - bar, w - 12, bar), col, cv::FILLED);
    std::ostringstream lab;
    if (c.state == CueState::Unknown)
      lab << "unknown";
    else if (c.state == CueState::Blocked)
      lab << "blocked";
    else
      lab << std::fixed << std::setprecision(1) << c.length_m << "m/" << c.width_m << "m";
    cv::putText(out, lab.str(), {x0, out.rows - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 3);
    cv::putText(out, lab.str(), {x0, out.rows - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.45, col, 1);
    if (i > 0)
      cv::line(out, {i * w, out.rows - 120}, {i * w, out.rows}, cv::Scalar(255, 255, 255), 1);
  }
}

std::string overwrite_problem(const std::string& out_dir, const std::vector<std::string>& inputs,
                              const std::string& wav_path, const std::string& record_dir) {
  std::error_code ec;
  const auto norm = [&](const std::string& p) {
    return fs::weakly_canonical(fs::absolute(p, ec), ec);
  };
  const fs::path out = norm(out_dir);
  // What the run writes: files by name, folders by prefix.
  std::vector<fs::path> files = {out / "params.yaml", out / "frames.jsonl", out / "summary.json"};
  std::vector<fs::path> folders = {out / "masks", out / "overlay"};
  if (!wav_path.empty()) files.push_back(norm(wav_path));
  if (!record_dir.empty()) folders.push_back(norm(record_dir));
  for (const std::string& in : inputs) {
    if (in.empty() || !fs::exists(in, ec)) continue;  // a preset name, or reported when opened
    const fs::path r = norm(in);
    const auto inside = [&](const fs::path& dir) {
      const auto mismatch = std::mismatch(dir.begin(), dir.end(), r.begin(), r.end());
      return mismatch.first == dir.end();
    };
    bool hit = false;
    for (const fs::path& f : files) hit = hit || f == r;
    for (const fs::path& d : folders) hit = hit || inside(d);
    if (hit)
      return in +
             ": the run would overwrite this file it reads (choose another --out, --wav or "
             "--record)";
  }
  return {};
}

RunWriter::RunWriter(const std::string& dir, bool overlay, bool dump_depth)
    : dir_(dir), overlay_(overlay), dump_depth_(dump_depth) {
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "masks", ec);
  if (ec) throw InputError(dir + ": cannot create output folder (" + ec.message() + ")");
  for (const char* sub : {"depth", "depth_source"}) {
    if (!dump_depth_) break;
    fs::create_directories(fs::path(dir) / sub, ec);
    if (ec) throw InputError(dir + "/" + sub + ": cannot create folder (" + ec.message() + ")");
  }
  if (overlay_) {
    fs::create_directories(fs::path(dir) / "overlay", ec);
    if (ec) throw InputError(dir + "/overlay: cannot create folder (" + ec.message() + ")");
  }
  jsonl_.open(fs::path(dir) / "frames.jsonl", std::ios::out | std::ios::trunc);
  if (!jsonl_) throw InputError(dir + "/frames.jsonl: cannot open for writing");
  png_params_ = {cv::IMWRITE_PNG_COMPRESSION, 1};
}

void RunWriter::write(const FrameSet& frame, const Pipeline::FrameResult& r,
                      const CameraIntrinsics& K, double sync_ms) {
  const std::string stem = frame_file_stem(frame);
  const std::string stamp = frame.stamp_str.empty() ? stem : frame.stamp_str;
  nlohmann::ordered_json rec = frame_record(stamp, r, sync_ms);
  if (!scenario_json_.empty()) rec["scenario"] = nlohmann::ordered_json::parse(scenario_json_);
  jsonl_ << rec.dump() << '\n';
  jsonl_.flush();
  if (!jsonl_) throw InputError(dir_ + "/frames.jsonl: write failed (disk full?)");
  const std::string mask_path = (fs::path(dir_) / "masks" / (stem + ".png")).string();
  if (r.traversable.empty() || !cv::imwrite(mask_path, r.traversable, png_params_)) {
    throw InputError(mask_path + ": cannot write mask");
  }
  if (dump_depth_) {
    // The depth every later stage used, in mm (uint16, 0 = none), and where each pixel came from.
    const cv::Size size = frame.color.empty() ? cv::Size(K.width, K.height) : frame.color.size();
    depth_mm_.create(size, CV_16UC1);
    depth_src_.create(size, CV_8UC1);
    depth_mm_.setTo(0);
    depth_src_.setTo(0);
    const cv::Mat* d = r.depth;
    if (d != nullptr && !d->empty() && d->type() == CV_32FC1 && d->size() == size) {
      const cv::Mat* src = r.depth_source;
      const bool has_src = src != nullptr && src->size() == size && src->type() == CV_8UC1;
      for (int v = 0; v < size.height; ++v) {
        const float* z = d->ptr<float>(v);
        const std::uint8_t* k = has_src ? src->ptr<std::uint8_t>(v) : nullptr;
        auto* mm = depth_mm_.ptr<std::uint16_t>(v);
        auto* out = depth_src_.ptr<std::uint8_t>(v);
        for (int u = 0; u < size.width; ++u) {
          if (!(z[u] > 0.f) || !std::isfinite(z[u])) continue;
          mm[u] = static_cast<std::uint16_t>(std::min(65535.f, std::round(z[u] * 1000.f)));
          out[u] = has_src ? k[u] : static_cast<std::uint8_t>(1);  // structure mode: the sensor's
        }
      }
    }
    for (const auto& [sub, img] :
         {std::pair<const char*, const cv::Mat*>{"depth", &depth_mm_},
          std::pair<const char*, const cv::Mat*>{"depth_source", &depth_src_}}) {
      const std::string path = (fs::path(dir_) / sub / (stem + ".png")).string();
      if (!cv::imwrite(path, *img, png_params_)) throw InputError(path + ": cannot write " + sub);
    }
  }
  if (overlay_) {
    draw_overlay(frame.color, r, K, overlay_img_);
    const std::string path = (fs::path(dir_) / "overlay" / (stem + ".png")).string();
    if (!cv::imwrite(path, overlay_img_, png_params_))
      throw InputError(path + ": cannot write overlay");
  }
}

void RunStats::add(const Pipeline::FrameResult& r, double sync_ms) {
  ++frames_;
  ++statuses_[to_string(r.status)];
  ms_["sync"].push_back(sync_ms);
  ms_["enhance"].push_back(r.ms.enhance);
  ms_["transform"].push_back(r.ms.transform);
  ms_["ransac"].push_back(r.ms.ransac);
  ms_["grow"].push_back(r.ms.walls + r.ms.grow);
  ms_["sonify"].push_back(r.ms.sonify);
  ms_["obstacles"].push_back(r.ms.obstacles);
  ms_["doors"].push_back(r.ms.doors);
  ms_["total"].push_back(r.ms.total + sync_ms);
}

long RunStats::ok_frames() const {
  const auto it = statuses_.find("ok");
  return it == statuses_.end() ? 0 : it->second;
}

nlohmann::ordered_json RunStats::to_json(double wall_s) const {
  nlohmann::ordered_json j;
  j["frames"] = frames_;
  j["wall_s"] = round3(wall_s);
  j["fps"] = wall_s > 0 ? round3(static_cast<double>(frames_) / wall_s) : 0.0;
  nlohmann::ordered_json med;
  for (const char* k : {"sync", "enhance", "transform", "ransac", "grow", "sonify", "obstacles",
                        "doors", "total"}) {
    const auto it = ms_.find(k);
    med[k] = it == ms_.end() ? 0.0 : round3(median(it->second));
  }
  j["median_ms"] = med;
  j["statuses"] = statuses_;
  return j;
}

std::string RunStats::to_text(double wall_s) const {
  std::ostringstream os;
  os << std::fixed << std::setprecision(2);
  os << "frames: " << frames_ << "  wall: " << wall_s << " s  fps (incl. source and output): "
     << (wall_s > 0 ? static_cast<double>(frames_) / wall_s : 0.0) << "\n";
  os << "median ms:";
  for (const char* k : {"transform", "ransac", "grow", "sonify", "obstacles", "total"}) {
    const auto it = ms_.find(k);
    os << "  " << k << " " << std::setprecision(3) << (it == ms_.end() ? 0.0 : median(it->second));
  }
  os << "\nstatuses:";
  for (const auto& [k, v] : statuses_) os << "  " << k << " " << v;
  os << "\n";
  return os.str();
}

RunOutputs::RunOutputs(const std::string& dir, bool overlay, const CameraIntrinsics& K,
                       const Pipeline::Params& params, bool dump_depth)
    : dir_(dir), K_(K) {
  if (dir_.empty()) return;
  writer_ = std::make_unique<RunWriter>(dir_, overlay, dump_depth);
  save_params(params);
}

void RunOutputs::save_params(const Pipeline::Params& params) const {
  if (dir_.empty()) return;
  save_pipeline_params(params, (fs::path(dir_) / "params.yaml").string());
}

void RunOutputs::set_scenario(const std::string& json, bool switched) {
  scenario_json_ = json;
  if (switched) ++scenario_switches_;
  if (writer_) writer_->set_scenario(json);
}

void RunOutputs::add(const FrameSet& frame, const Pipeline::FrameResult& r, double sync_ms) {
  if (writer_) writer_->write(frame, r, K_, sync_ms);
  stats_.add(r, sync_ms);
  if (!frame.gt_mask.empty()) {
    have_gt_ = true;
    scores_.add(score_frame(r.traversable, r.expanded, frame.gt_mask, frame.depth, r.status));
  }
  if (frame.gt_scan.bins() > 0 && r.scan.bins() > 0) {
    have_gt_scan_ = true;
    scan_scores_.add(score_scan(r.scan, frame.gt_scan));
  }
}

void RunOutputs::write_summary(const std::string& source, double wall_s) const {
  if (dir_.empty()) return;
  nlohmann::ordered_json summary;
  summary["source"] = source;
  summary["run"] = stats_.to_json(wall_s);
  if (have_gt_) summary["evaluation"] = nlohmann::ordered_json::parse(scores_.to_json());
  if (have_gt_scan_)
    summary["scan_evaluation"] = nlohmann::ordered_json::parse(scan_scores_.to_json());
  if (!scenario_json_.empty()) {
    summary["scenario"] = nlohmann::ordered_json::parse(scenario_json_);
    summary["scenario"]["switches"] = scenario_switches_;
  }
  const std::string path = (fs::path(dir_) / "summary.json").string();
  std::ofstream out(path);
  out << summary.dump(2) << "\n";
  if (!out) throw InputError(path + ": write failed");
}

std::string RunOutputs::truth_text() const {
  std::string out;
  char line[512];
  if (have_gt_) {
    std::snprintf(line, sizeof line,
                  "ground truth: detection rate %.3f  expansion error %.3f  IoU %.3f  precision "
                  "%.3f  recall %.3f"
                  "  (with depth %.3f, without depth %.3f)\n",
                  scores_.detection_rate(), scores_.expansion_error(), scores_.iou(),
                  scores_.precision(), scores_.recall(), scores_.recall_with_depth(),
                  scores_.recall_without_depth());
    out += line;
  }
  if (have_gt_scan_) {
    // NaN (nothing of that kind within range in the run) prints as nan.
    std::snprintf(
        line, sizeof line,
        "scan vs truth: body within %.3f  farther %.3f  unknown %.3f  head %.3f  drop-off %.3f"
        "  false near %.3f\n",
        scan_scores_.body_within_rate(), scan_scores_.body_farther_rate(),
        scan_scores_.body_unknown_rate(), scan_scores_.head_detection_rate(),
        scan_scores_.dropoff_detection_rate(), scan_scores_.false_near_rate());
    out += line;
  }
  return out;
}

}  // namespace trav::app
