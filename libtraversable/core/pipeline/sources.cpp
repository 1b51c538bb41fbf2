#include <cstdlib>
#include <map>
#include <sstream>

#include "traversable/errors.hpp"
#include "traversable/frame_set_source.hpp"
#include "traversable/recording.hpp"
#include "traversable/simulator.hpp"
#include "traversable/tum_source.hpp"

namespace trav {
namespace {

// "name?key=value&key=value" -> name and the options, each checked against `allowed`.
std::string split_query(const std::string& uri, const std::string& rest, std::map<std::string, std::string>& opts) {
  const std::size_t q = rest.find('?');
  if (q == std::string::npos) return rest;
  std::stringstream ss(rest.substr(q + 1));
  std::string item;
  while (std::getline(ss, item, '&')) {
    const std::size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0) throw ConfigError(uri + ": option '" + item + "' must be key=value");
    opts[item.substr(0, eq)] = item.substr(eq + 1);
  }
  return rest.substr(0, q);
}

double number(const std::string& uri, const std::string& key, const std::string& v) {
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || end == nullptr || *end != '\0') throw ConfigError(uri + ": option " + key + "=" + v + " is not a number");
  return x;
}

std::unique_ptr<FrameSetSource> open_sim(const std::string& uri, const std::string& rest) {
  std::map<std::string, std::string> opts;
  const std::string scene = split_query(uri, rest, opts);
  SimOptions o;
  std::vector<std::string> problems;
  for (const auto& [k, v] : opts) {
    if (k == "frames") o.frames = static_cast<int>(number(uri, k, v));
    else if (k == "fps") o.fps = number(uri, k, v);
    else if (k == "seed") o.seed = static_cast<std::uint64_t>(number(uri, k, v));
    else if (k == "imu_rate") o.imu_rate_hz = number(uri, k, v);
    else if (k == "walking") o.walking = number(uri, k, v) != 0.0;
    else if (k == "stereo") o.render_stereo = number(uri, k, v) != 0.0;
    else if (k == "passive") o.passive_stereo = number(uri, k, v) != 0.0;
    else if (k == "noise") o.depth_noise = number(uri, k, v) != 0.0;
    else if (k == "light") o.light = number(uri, k, v);
    else if (k == "sun") o.sun_washout = number(uri, k, v);
    else problems.push_back("unknown option '" + k + "' (known: frames, fps, seed, imu_rate, walking, stereo, passive, noise, light, sun)");
  }
  throw_if_problems(uri, problems);
  // Structure mode does not need the stereo pair; render it only when asked (it costs a second render).
  if (opts.count("stereo") == 0) o.render_stereo = false;
  // "office+school_road": the scenes back to back as one sequence (walking out of a door).
  if (scene.find('+') != std::string::npos) {
    std::vector<std::string> scenes;
    std::stringstream ss(scene);
    std::string part;
    while (std::getline(ss, part, '+')) scenes.push_back(part);
    return std::make_unique<SimSequenceSource>(scenes, o);
  }
  return std::make_unique<SimSource>(scene, o);
}

}  // namespace

std::unique_ptr<FrameSetSource> open_source(const std::string& uri, const std::string& calib_override, LogSink* log) {
  const std::size_t colon = uri.find(':');
  if (colon == std::string::npos || colon == 0) {
    throw ConfigError("source '" + uri + "': expected sim:NAME, tum:DIR or rec:DIR");
  }
  const std::string scheme = uri.substr(0, colon);
  const std::string rest = uri.substr(colon + 1);
  if (rest.empty()) throw ConfigError("source '" + uri + "': nothing after '" + scheme + ":'");
  if (scheme == "sim") {
    if (!calib_override.empty()) throw ConfigError("source '" + uri + "': the simulator has its own calibration; drop --calib");
    return open_sim(uri, rest);
  }
  if (scheme == "tum") return std::make_unique<TumSource>(rest, calib_override, TumOptions{}, log);
  if (scheme == "rec") return std::make_unique<RecordingSource>(rest, calib_override, log);
  throw ConfigError("source '" + uri + "': unknown scheme '" + scheme + "' (known: sim, tum, rec)");
}

}  // namespace trav
