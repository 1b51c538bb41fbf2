// RunOutputs (run_outputs.hpp): frames.jsonl, masks, the depth dump, params.yaml, summary.json and
// the run statistics, one place for offline and live runs.
#include "traversable/run_outputs.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "traversable/errors.hpp"
#include "traversable/pipeline.hpp"

namespace fs = std::filesystem;

namespace trav {
namespace {

double round3(double v) { return std::round(v * 1000.0) / 1000.0; }

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(mid), v.end());
  return v[mid];
}

// The per-frame record as one JSON object, keys in the documented order (DESIGN.md).
// `sync_ms` is the time the source took to deliver the frame (the pipeline does not see it).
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
  if (r.ground_check.vdisparity_ran) {
    // ground.method vdisparity or cross-check (stereo and dual modes): what the v-disparity stage
    // found and, for cross-check, how far it was from GroundRansac's plane (docs/formats.md).
    const Pipeline::FrameResult::GroundCheck& g = r.ground_check;
    nlohmann::ordered_json gc;
    gc["method"] = to_string(g.method);
    gc["vdisparity_status"] = to_string(g.vdisparity_status);
    gc["roll_compensated"] = g.roll_compensated;
    gc["pitch_deg"] = round3(g.vdisparity_pitch_deg);
    gc["height_m"] = round3(g.vdisparity_height_m);
    gc["compared"] = g.compared;
    if (g.compared) {
      gc["agree"] = g.agree;
      gc["angle_deg"] = round3(g.angle_deg);
      gc["height_diff_m"] = round3(g.height_diff_m);
    }
    j["ground_check"] = std::move(gc);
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

}  // namespace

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

// The per-frame files of a run with a folder. Its buffers (overlay image, depth dump, PNG
// parameters) are kept between frames.
class RunOutputs::Writer {
 public:
  Writer(const std::string& dir, bool overlay, bool dump_depth);
  void set_scenario(std::string json) { scenario_json_ = std::move(json); }
  void write(const FrameSet& frame, const Pipeline::FrameResult& r, const CameraIntrinsics& K,
             double sync_ms);

 private:
  std::string dir_;
  bool overlay_;
  bool dump_depth_ = false;
  std::string scenario_json_;
  cv::Mat depth_mm_, depth_src_;
  std::ofstream jsonl_;
  cv::Mat overlay_img_;
  std::vector<int> png_params_;
};

RunOutputs::Writer::Writer(const std::string& dir, bool overlay, bool dump_depth)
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

void RunOutputs::Writer::write(const FrameSet& frame, const Pipeline::FrameResult& r,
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

std::string RunStats::to_json(double wall_s) const {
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
  return j.dump();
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

RunOutputs::RunOutputs(const Params& params, const CameraIntrinsics& K,
                       const Pipeline::Params& pipeline)
    : dir_(params.dir), K_(K) {
  if (dir_.empty()) return;
  writer_ = std::make_unique<Writer>(dir_, params.overlay, params.dump_depth);
  save_params(pipeline);
}

RunOutputs::~RunOutputs() = default;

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
    const auto hfov = static_cast<float>(K_.hfov_deg());
    if (hfov > 0.f && hfov < 180.f) cue_scores_.add(score_cues(r.cues, frame.gt_scan, hfov));
  }
}

void RunOutputs::write_summary(const std::string& source, double wall_s) const {
  if (dir_.empty()) return;
  nlohmann::ordered_json summary;
  summary["source"] = source;
  summary["run"] = nlohmann::ordered_json::parse(stats_.to_json(wall_s));
  if (have_gt_) summary["evaluation"] = nlohmann::ordered_json::parse(scores_.to_json());
  if (have_gt_scan_) {
    summary["scan_evaluation"] = nlohmann::ordered_json::parse(scan_scores_.to_json());
    summary["cue_evaluation"] = nlohmann::ordered_json::parse(cue_scores_.to_json());
  }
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
    std::snprintf(line, sizeof line,
                  "cues vs truth: false clear %.3f of %ld Ok  unknown %.3f of %ld\n",
                  cue_scores_.false_clear_rate(), cue_scores_.ok, cue_scores_.unknown_rate(),
                  cue_scores_.ok + cue_scores_.blocked + cue_scores_.unknown);
    out += line;
  }
  return out;
}

}  // namespace trav
