// Views of a rig from image folders and from a live stereo stream (trav-calibrate's two inputs,
// docs/calibration.md): the folders are listed and paired by view name, every image read before
// any work (a corrupt one stops the run with its name), then detected on OpenCV's worker threads;
// a live capture offers each stereo frame to a ViewCollector and writes the kept pairs, so the run
// can be replayed from the folders it wrote.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <filesystem>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>

#include "traversable/errors.hpp"
#include "traversable/rig_calibration.hpp"
#include "traversable/sensor_source.hpp"

namespace trav::calibration {

namespace fs = std::filesystem;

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

// The images of one camera, by view name. When some stems start with the role ("left01.jpg",
// "ir_7.png"), only those are this camera's and the prefix (and a following '_' or '-') is
// dropped, so one folder can hold several cameras' views.
std::map<std::string, fs::path> list_views(const std::string& role, const std::string& dir) {
  std::error_code ec;
  const std::string what = role + " folder " + dir;
  if (!fs::is_directory(dir, ec)) throw InputError(what + ": not a folder");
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
      throw InputError(what + ": two images for view " + stem + " (" +
                       out[stem].filename().string() + ", " + p.filename().string() + ")");
    }
  }
  if (out.empty()) throw InputError(what + ": no images (.png, .jpg, ...)");
  return out;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

}  // namespace

FolderViews detect_folder_views(const std::map<std::string, std::string>& dirs,
                                const CornerDetector& detect) {
  std::map<std::string, std::map<std::string, fs::path>> files;
  for (const auto& [role, dir] : dirs) {
    if (!dir.empty()) files[role] = list_views(role, dir);
  }
  if (files.count("left") == 0) throw ConfigError("detect_folder_views: no left folder");
  FolderViews out;
  // Views are paired by name: say which a camera lacks.
  const auto& left = files.at("left");
  for (const auto& [role, f] : files) {
    if (role == "left") continue;
    std::vector<std::string> missing, extra;
    for (const auto& [v, p] : left)
      if (f.count(v) == 0) missing.push_back(v);
    for (const auto& [v, p] : f)
      if (left.count(v) == 0) extra.push_back(v);
    if (!missing.empty()) {
      out.warnings.push_back(role + ": no image for view(s) " + join(missing) +
                             " of the left folder; those views calibrate the left camera only");
    }
    if (!extra.empty()) {
      out.warnings.push_back(role + ": view(s) " + join(extra) +
                             " have no left image; they calibrate the " + role + " camera only");
    }
  }
  for (const auto& [role, f] : files) {
    std::vector<cv::Mat> imgs;
    std::vector<std::string> names;
    for (const auto& [v, p] : f) {
      cv::Mat img = cv::imread(p.string(), cv::IMREAD_GRAYSCALE);
      if (img.empty())
        throw InputError(p.string() + ": cannot read the image (missing or corrupt)");
      out.images[role][v] = img;
      imgs.push_back(img);
      names.push_back(v);
    }
    std::vector<ViewDetection>& views = out.views[role];
    views.resize(imgs.size());
    cv::parallel_for_(cv::Range(0, static_cast<int>(imgs.size())), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        const std::size_t k = static_cast<std::size_t>(i);
        views[k] = detect(imgs[k], names[k]);
      }
    });
  }
  return out;
}

CaptureResult capture_views(ImageStreamSource& stereo, ViewCollector& collect,
                            const std::string& dir, double seconds, const CaptureHook& on_frame) {
  for (const char* role : {"left", "right"}) {
    const fs::path d = fs::path(dir) / role;
    std::error_code ec;
    fs::create_directories(d, ec);
    if (ec) {
      throw InputError("capture folder " + dir + ": cannot create " + d.string() + " (" +
                       ec.message() + ")");
    }
    if (!fs::is_empty(d, ec)) {
      throw InputError("capture folder " + d.string() +
                       ": not empty (the views of an earlier capture would be mixed in)");
    }
  }
  CaptureResult res;
  StreamFrame f;
  const auto start = std::chrono::steady_clock::now();
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() <
         seconds) {
    const SourceStatus st = stereo.grab(f, std::chrono::milliseconds(500));
    if (st == SourceStatus::Gone) break;
    if (st != SourceStatus::Ok) continue;
    ++res.frames;
    char name[16];
    std::snprintf(name, sizeof name, "%02zu", collect.kept() + 1);
    const ViewCollector::Decision d = collect.offer(f.image, f.right, name);
    if (d.kept) {
      for (const auto& [role, img] : {std::pair<const char*, const cv::Mat&>{"left", f.image},
                                      std::pair<const char*, const cv::Mat&>{"right", f.right}}) {
        const std::string path = (fs::path(dir) / role / (std::string(name) + ".png")).string();
        if (!cv::imwrite(path, img)) throw InputError(path + ": cannot write the view");
      }
    }
    if (on_frame) on_frame(name, res.frames, d);
    if (d.good_enough) {
      res.good_enough = true;
      break;
    }
  }
  res.kept = collect.kept();
  return res;
}

}  // namespace trav::calibration
