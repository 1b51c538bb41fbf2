// The source URI grammar (parse_source_uri), the registry that maps schemes to openers, and core's
// schemes: sim:, tum:, rec: (playback) and sim-live: (live). See docs/formats.md, "Source URIs".
#include "traversable/source_registry.hpp"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "io/sequence.hpp"
#include "traversable/errors.hpp"
#include "traversable/live_run.hpp"
#include "traversable/recording.hpp"
#include "traversable/sim_live.hpp"
#include "traversable/simulator.hpp"
#include "traversable/tum_source.hpp"

namespace trav {
namespace {

// Bounds in messages: "1000000", "-1e+06" would be harder to read.
std::string format_number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.15g", x);
  return buf;
}

std::string join(const std::vector<std::string>& items, const char* sep = ", ") {
  std::string out;
  for (const std::string& s : items) out += (out.empty() ? "" : sep) + s;
  return out;
}

// The scheme is the text up to the first ':' or '?' (so "realsense?ir=1" has scheme realsense).
std::string scheme_of(const std::string& uri) { return uri.substr(0, uri.find_first_of(":?")); }

// "" when `s` is a scheme by the grammar, else why not.
std::string scheme_problem(const std::string& s) {
  if (s.empty()) return "no scheme";
  if (!std::isalpha(static_cast<unsigned char>(s[0])))
    return "scheme '" + s + "' must start with a letter";
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (!(std::isalnum(u) || c == '-' || c == '_')) {
      return "scheme '" + s + "' may hold only letters, digits, '-' and '_'";
    }
  }
  return "";
}

const char* kind_name(SourceRegistry::Kind k) {
  switch (k) {
    case SourceRegistry::Kind::Playback:
      return "a playback source";
    case SourceRegistry::Kind::Live:
      return "a live source";
    case SourceRegistry::Kind::Imu:
      return "an IMU";
  }
  return "?";
}

ScenarioHints sim_hints(const SourceUri& u, const std::string& fallback_scene) {
  ScenarioHints h;
  h.scene = u.target.empty() ? fallback_scene : u.target;
  if (const std::optional<SimSceneInfo> info = sim_scene_info(h.scene)) {
    h.environment =
        info->outdoor ? ScenarioHints::Environment::Outdoor : ScenarioHints::Environment::Indoor;
  }
  return h;
}

// ---- core's schemes

std::unique_ptr<FrameSetSource> open_sim(const SourceUri& u, const SourceRegistry::Context& ctx) {
  if (u.target.empty())
    throw ConfigError("source '" + u.uri + "': nothing after 'sim:' (sim:NAME, NAME one of " +
                      join(sim_scene_names()) + ")");
  if (!ctx.calib.empty())
    throw ConfigError("source '" + u.uri +
                      "': the simulator has its own calibration; drop --calib");
  UriOptions opt(u, {"frames", "fps", "seed", "imu_rate", "walking", "stereo", "passive", "noise",
                     "light", "sun"});
  SimOptions o;
  o.frames = static_cast<int>(opt.integer("frames", o.frames, 0, 10'000'000));
  o.fps = opt.number("fps", o.fps, -1e6, 1e6);
  o.seed = static_cast<std::uint64_t>(opt.integer("seed", static_cast<long>(o.seed), 0, 1L << 53));
  o.imu_rate_hz = opt.number("imu_rate", o.imu_rate_hz, -1e6, 1e6);
  o.walking = opt.flag("walking", o.walking);
  // Structure mode does not need the stereo pair; render it only when asked (it costs a second
  // render).
  o.render_stereo = opt.flag("stereo", false);
  o.passive_stereo = opt.flag("passive", o.passive_stereo);
  o.depth_noise = opt.flag("noise", o.depth_noise);
  o.light = opt.number("light", o.light, 0.0, 1.0);
  o.sun_washout = opt.number("sun", o.sun_washout, 0.0, 1.0);
  opt.throw_if_problems();
  // "office+school_road": the scenes back to back as one sequence (walking out of a door); its
  // environment is left to the data (hints: unknown).
  if (u.target.find('+') != std::string::npos) {
    std::vector<std::string> scenes;
    std::stringstream ss(u.target);
    std::string part;
    while (std::getline(ss, part, '+')) scenes.push_back(part);
    return std::make_unique<SimSequenceSource>(scenes, o);
  }
  return std::make_unique<SimSource>(u.target, o);
}

// tum:DIR and rec:DIR: the target is the folder; they take no options.
std::unique_ptr<FrameSetSource> open_tum(const SourceUri& u, const SourceRegistry::Context& ctx) {
  if (u.target.empty()) throw ConfigError("source '" + u.uri + "': nothing after 'tum:' (tum:DIR)");
  UriOptions(u, {}).throw_if_problems();
  return std::make_unique<TumSource>(u.target, ctx.calib, TumOptions{}, ctx.log);
}

std::unique_ptr<FrameSetSource> open_rec(const SourceUri& u, const SourceRegistry::Context& ctx) {
  if (u.target.empty()) throw ConfigError("source '" + u.uri + "': nothing after 'rec:' (rec:DIR)");
  UriOptions(u, {}).throw_if_problems();
  return std::make_unique<RecordingSource>(u.target, ctx.calib, ctx.log);
}

// sim-live:NAME[?unplug=S&replug=S&gone=1&imu_stall=S&imu_resume=S&burst_at=S&burst_frames=N&
//               projector_off=S&projector_on=S&loop=N&light=F&sun=F&stereo=0|1&passive=0|1]
SourceRegistry::LiveSensors open_sim_live(const SourceUri& u, const SourceRegistry::Context& ctx) {
  // Fault times are seconds into the run and counts are small: the bound keeps "replug=inf" (a run
  // that never ends and ignores --seconds) and int casts of 1e300 out.
  constexpr double kBound = 1e6;
  UriOptions opt(u,
                 {"unplug", "replug", "gone", "imu_stall", "imu_resume", "burst_at", "burst_frames",
                  "projector_off", "projector_on", "loop", "light", "sun", "stereo", "passive"});
  SimLiveRig::Params rp;
  rp.scene = u.target.empty() ? "office" : u.target;
  SimLiveFaults f;
  f.unplug_at_s = opt.number("unplug", f.unplug_at_s, -kBound, kBound);
  f.replug_at_s = opt.number("replug", f.replug_at_s, -kBound, kBound);
  f.unplug_is_gone = opt.flag("gone", f.unplug_is_gone);
  f.imu_stall_at_s = opt.number("imu_stall", f.imu_stall_at_s, -kBound, kBound);
  f.imu_resume_at_s = opt.number("imu_resume", f.imu_resume_at_s, -kBound, kBound);
  f.late_burst_at_s = opt.number("burst_at", f.late_burst_at_s, -kBound, kBound);
  f.late_burst_frames =
      static_cast<int>(opt.integer("burst_frames", f.late_burst_frames, -1'000'000, 1'000'000));
  f.projector_off_at_s = opt.number("projector_off", f.projector_off_at_s, -kBound, kBound);
  f.projector_on_at_s = opt.number("projector_on", f.projector_on_at_s, -kBound, kBound);
  rp.loop_frames = static_cast<int>(opt.integer("loop", rp.loop_frames, -1'000'000, 1'000'000));
  // The renderer's light and sunlight, as sim: (a dim scene; the structured light drowned).
  rp.sim.light = opt.number("light", rp.sim.light, 0.0, 1.0);
  rp.sim.sun_washout = opt.number("sun", rp.sim.sun_washout, 0.0, 1.0);
  // A stereo camera beside the depth sensor (stereo, dual and auto mode); passive: no dots.
  rp.stereo = opt.flag("stereo", rp.stereo);
  rp.sim.passive_stereo = opt.flag("passive", rp.sim.passive_stereo);
  opt.throw_if_problems();
  throw_if_problems("source '" + u.uri + "'", SimLiveRig::validate_faults(f));

  if (ctx.progress) {
    ctx.progress("sim-live:" + rp.scene + ": rendering " + std::to_string(rp.loop_frames) +
                 (rp.stereo ? " frames (with the stereo pair)" : " frames") + " to replay live...");
  }
  auto rig = std::make_shared<const SimLiveRig>(rp);
  SourceRegistry::LiveSensors live;
  live.sync = rig->sync_params();
  live.calibration = ctx.calib.empty() ? rig->calibration() : io::load_override(ctx.calib);
  live.hints = sim_hints(u, "office");
  auto start = std::make_shared<Timestamp>(0);
  live.open = [rig, start, f](Timestamp t) {
    *start = t;
    return rig->open(t, f);
  };
  live.reopen = [rig, start, f]() { return rig->reopen(*start, f); };
  return live;
}

}  // namespace

// ---- grammar

std::optional<std::string> SourceUri::option(const std::string& key) const {
  const auto it = options.find(key);
  if (it == options.end()) return std::nullopt;
  return it->second;
}

std::vector<std::string> SourceUri::unknown_options(const std::vector<std::string>& known) const {
  std::vector<std::string> out;
  for (const auto& [k, v] : options) {
    (void)v;
    bool ok = false;
    for (const std::string& n : known) ok = ok || n == k;
    if (!ok) {
      out.push_back("unknown option '" + k + "'" +
                    (known.empty() ? std::string(" (this scheme takes none)")
                                   : " (known: " + join(known) + ")"));
    }
  }
  return out;
}

SourceUri parse_source_uri(const std::string& uri) {
  SourceUri u;
  u.uri = uri;
  u.scheme = scheme_of(uri);
  const std::string bad = scheme_problem(u.scheme);
  if (!bad.empty())
    throw ConfigError("source '" + uri + "': " + bad +
                      " (expected scheme[:target][?key=value&...])");
  const std::size_t q = uri.find('?');
  const std::string head = uri.substr(0, q);
  if (head.size() > u.scheme.size()) u.target = head.substr(u.scheme.size() + 1);
  if (q == std::string::npos) return u;
  const std::string query = uri.substr(q + 1);
  std::size_t begin = 0;
  while (true) {
    const std::size_t end = query.find('&', begin);
    const std::string item =
        query.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
    const std::size_t eq = item.find('=');
    if (item.empty())
      throw ConfigError("source '" + uri + "': empty option (options are key=value joined by '&')");
    if (eq == std::string::npos || eq == 0)
      throw ConfigError("source '" + uri + "': option '" + item + "' must be key=value");
    const std::string key = item.substr(0, eq);
    if (!u.options.emplace(key, item.substr(eq + 1)).second) {
      throw ConfigError("source '" + uri + "': option '" + key + "' given twice");
    }
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  return u;
}

UriOptions::UriOptions(const SourceUri& u, const std::vector<std::string>& known)
    : u_(u), problems_(u.unknown_options(known)) {}

double UriOptions::number(const std::string& key, double fallback, double lo, double hi) {
  const auto it = u_.options.find(key);
  if (it == u_.options.end()) return fallback;
  const std::string& v = it->second;
  char* end = nullptr;
  const double x = std::strtod(v.c_str(), &end);
  if (v.empty() || end == nullptr || *end != '\0' ||
      std::isspace(static_cast<unsigned char>(v[0]))) {
    problems_.push_back("option " + key + "=" + v + " is not a number");
    return fallback;
  }
  if (!(std::isfinite(x) && x >= lo && x <= hi)) {
    problems_.push_back("option " + key + "=" + v + " must be finite, in [" + format_number(lo) +
                        ", " + format_number(hi) + "]");
    return fallback;
  }
  return x;
}

long UriOptions::integer(const std::string& key, long fallback, long lo, long hi) {
  const auto it = u_.options.find(key);
  if (it == u_.options.end()) return fallback;
  const std::string& v = it->second;
  char* end = nullptr;
  errno = 0;
  const long x = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || end == nullptr || *end != '\0' ||
      std::isspace(static_cast<unsigned char>(v[0])) || errno == ERANGE) {
    problems_.push_back("option " + key + "=" + v + " is not an integer");
    return fallback;
  }
  if (x < lo || x > hi) {
    problems_.push_back("option " + key + "=" + v + " must be in [" + std::to_string(lo) + ", " +
                        std::to_string(hi) + "]");
    return fallback;
  }
  return x;
}

bool UriOptions::flag(const std::string& key, bool fallback) {
  const auto it = u_.options.find(key);
  if (it == u_.options.end()) return fallback;
  if (it->second == "1") return true;
  if (it->second == "0") return false;
  problems_.push_back("option " + key + "=" + it->second + " must be 0 or 1");
  return fallback;
}

void UriOptions::throw_if_problems() const {
  trav::throw_if_problems("source '" + u_.uri + "'", problems_);
}

// ---- registry

SourceRegistry SourceRegistry::core() {
  SourceRegistry r;
  r.add_playback("sim",
                 "sim:NAME[+NAME...][?frames=N&fps=F&seed=N&imu_rate=F&walking=0|1&stereo=0|1&"
                 "passive=0|1&noise=0|1"
                 "&light=F&sun=F]",
                 open_sim, [](const SourceUri& u) { return sim_hints(u, ""); });
  r.add_playback("tum", "tum:DIR", open_tum);
  r.add_playback("rec", "rec:DIR", open_rec);
  r.add_live("sim-live",
             "sim-live:NAME[?unplug=S&replug=S&gone=0|1&imu_stall=S&imu_resume=S&burst_at=S&burst_"
             "frames=N&projector_off=S&projector_on=S&loop=N&light=F&sun=F&stereo=0|1&passive=0|1]",
             open_sim_live, [](const SourceUri& u) { return sim_hints(u, "office"); });
  return r;
}

void SourceRegistry::add(const std::string& scheme, Entry e) {
  const std::string bad = scheme_problem(scheme);
  if (!bad.empty()) throw ConfigError("SourceRegistry: " + bad);
  if (entries_.count(scheme) > 0)
    throw ConfigError("SourceRegistry: scheme '" + scheme + "' is registered already");
  entries_.emplace(scheme, std::move(e));
}

void SourceRegistry::add_playback(const std::string& scheme, const std::string& usage,
                                  PlaybackOpener open, HintsFn hints) {
  if (!open)
    throw ConfigError("SourceRegistry: scheme '" + scheme + "' registered without an opener");
  Entry e{Kind::Playback, usage, std::move(open), {}, {}, std::move(hints)};
  add(scheme, std::move(e));
}

void SourceRegistry::add_live(const std::string& scheme, const std::string& usage, LiveOpener open,
                              HintsFn hints) {
  if (!open)
    throw ConfigError("SourceRegistry: scheme '" + scheme + "' registered without an opener");
  Entry e{Kind::Live, usage, {}, std::move(open), {}, std::move(hints)};
  add(scheme, std::move(e));
}

void SourceRegistry::add_imu(const std::string& scheme, const std::string& usage, ImuOpener open) {
  if (!open)
    throw ConfigError("SourceRegistry: scheme '" + scheme + "' registered without an opener");
  Entry e{Kind::Imu, usage, {}, {}, std::move(open), {}};
  add(scheme, std::move(e));
}

std::optional<SourceRegistry::Kind> SourceRegistry::kind(const std::string& uri) const {
  const auto it = entries_.find(scheme_of(uri));
  if (it == entries_.end()) return std::nullopt;
  return it->second.kind;
}

std::vector<std::string> SourceRegistry::schemes(Kind kind) const {
  std::vector<std::string> out;
  for (const auto& [s, e] : entries_) {
    if (e.kind == kind) out.push_back(s);
  }
  return out;
}

std::string SourceRegistry::usage(Kind kind) const {
  std::vector<std::string> forms;
  for (const auto& [s, e] : entries_) {
    if (e.kind == kind) forms.push_back(e.usage);
  }
  return join(forms, " | ");
}

const SourceRegistry::Entry& SourceRegistry::find(const SourceUri& u, Kind kind) const {
  const auto it = entries_.find(u.scheme);
  if (it == entries_.end()) {
    std::vector<std::string> all;
    for (const auto& [s, e] : entries_) all.push_back(s);
    throw ConfigError("source '" + u.uri + "': unknown scheme '" + u.scheme + "' (known: " +
                      join(all) + "; " + kind_name(kind) + " is " + usage(kind) + ")");
  }
  if (it->second.kind != kind) {
    throw ConfigError("source '" + u.uri + "': '" + u.scheme + ":' is " +
                      kind_name(it->second.kind) + ", not " + kind_name(kind));
  }
  return it->second;
}

std::unique_ptr<FrameSetSource> SourceRegistry::open_playback(const std::string& uri,
                                                              const Context& ctx) const {
  const SourceUri u = parse_source_uri(uri);
  return find(u, Kind::Playback).playback(u, ctx);
}

SourceRegistry::LiveSensors SourceRegistry::open_live(const std::string& uri,
                                                      const Context& ctx) const {
  const SourceUri u = parse_source_uri(uri);
  return find(u, Kind::Live).live(u, ctx);
}

SourceRegistry::Imu SourceRegistry::open_imu(const std::string& uri, const Context& ctx) const {
  const SourceUri u = parse_source_uri(uri);
  return find(u, Kind::Imu).imu(u, ctx);
}

ScenarioHints SourceRegistry::hints(const std::string& uri) const {
  const SourceUri u = parse_source_uri(uri);
  const auto it = entries_.find(u.scheme);
  if (it == entries_.end()) {
    std::vector<std::string> all;
    for (const auto& [s, e] : entries_) all.push_back(s);
    throw ConfigError("source '" + uri + "': unknown scheme '" + u.scheme +
                      "' (known: " + join(all) + ")");
  }
  return it->second.hints ? it->second.hints(u) : ScenarioHints{};
}

// The library's one-call entry point for playback (frame_set_source.hpp): core's schemes only.
std::unique_ptr<FrameSetSource> open_source(const std::string& uri,
                                            const std::string& calib_override, LogSink* log) {
  SourceRegistry::Context ctx;
  ctx.calib = calib_override;
  ctx.log = log;
  return SourceRegistry::core().open_playback(uri, ctx);
}

}  // namespace trav
