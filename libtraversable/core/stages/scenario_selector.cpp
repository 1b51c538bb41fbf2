#include "traversable/scenario_selector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

float clamp01(float x) { return std::min(1.f, std::max(0.f, x)); }

// Linear ramp: 0 at `zero`, 1 at `one` (either order), clamped.
float ramp(float x, float zero, float one) { return clamp01((x - zero) / (one - zero)); }

std::string num(double x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

bool known_mode(const std::string& m) {
  return m == "structure" || m == "structure+densify" || m == "stereo" || m == "dual";
}

}  // namespace

const char* to_string(SceneEnv env) { return env == SceneEnv::Outdoor ? "outdoor" : "indoor"; }
const char* to_string(SceneLight light) { return light == SceneLight::Low ? "low" : "normal"; }

std::vector<std::string> ScenarioSelector::Params::validate() const {
  std::vector<std::string> p;
  const std::string c = "ScenarioSelector::Params::";
  auto in = [&](const char* name, double v, double lo, double hi, bool lo_open) {
    const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && v <= hi;
    if (!ok) {
      p.push_back(c + name + " = " + num(v) + ": must be in " + (lo_open ? "(" : "[") + num(lo) +
                  ", " + num(hi) + "]");
    }
  };
  in("grid_step", grid_step, 1, 32, false);
  in("sky_region", sky_region, 0, 1, true);
  in("sky_min_value_dn", sky_min_value_dn, 0, 255, false);
  in("sky_blue_excess_dn", sky_blue_excess_dn, 0, 255, false);
  in("sky_grey_min_dn", sky_grey_min_dn, 0, 255, false);
  in("sky_grey_chroma_dn", sky_grey_chroma_dn, 0, 255, false);
  in("sky_full", sky_full, 0, 1, true);
  if (!(std::isfinite(sky_none) && sky_none >= 0.f && sky_none < sky_full)) {
    p.push_back(c + "sky_none = " + num(sky_none) + ": must be in [0, sky_full = " + num(sky_full) +
                ")");
  }
  in("ir_saturation_dn", ir_saturation_dn, 1, 255, false);
  in("ir_saturated_full", ir_saturated_full, 0, 1, true);
  in("depth_working", depth_working, 0, 1, false);
  if (!(std::isfinite(depth_collapsed) && depth_collapsed >= 0.f &&
        depth_collapsed < depth_working)) {
    p.push_back(c + "depth_collapsed = " + num(depth_collapsed) +
                ": must be in [0, depth_working = " + num(depth_working) + ")");
  }
  in("w_sky", w_sky, 0, 1, false);
  in("w_ir", w_ir, 0, 1, false);
  in("w_depth", w_depth, 0, 1, false);
  in("luma_low_dn", luma_low_dn, 0, 255, true);
  if (!(std::isfinite(luma_normal_dn) && luma_normal_dn > luma_low_dn && luma_normal_dn <= 255.f)) {
    p.push_back(c + "luma_normal_dn = " + num(luma_normal_dn) +
                ": must be in (luma_low_dn = " + num(luma_low_dn) + ", 255]");
  }
  in("noise_low_dn", noise_low_dn, 0, 255, true);
  if (!(std::isfinite(noise_normal_dn) && noise_normal_dn > 0.f &&
        noise_normal_dn < noise_low_dn)) {
    p.push_back(c + "noise_normal_dn = " + num(noise_normal_dn) +
                ": must be in (0, noise_low_dn = " + num(noise_low_dn) + ")");
  }
  if (!(std::isfinite(enter) && std::isfinite(leave) && leave > 0.f && leave < enter &&
        enter < 1.f)) {
    p.push_back(c + "enter/leave = " + num(enter) + "/" + num(leave) +
                ": must be 0 < leave < enter < 1");
  }
  in("smoothing_s", smoothing_s, 0, 60, false);
  in("min_switch_interval_s", min_switch_interval_s, 0, 600, false);
  return p;
}

ScenarioSelector::Hints ScenarioSelector::Hints::from_calibration(const Calibration& calib) {
  Hints h;
  if (calib.environment != RigEnvironment::Unknown) {
    h.env = calib.environment == RigEnvironment::Outdoor ? SceneEnv::Outdoor : SceneEnv::Indoor;
    h.env_source = "rig.environment";
  }
  h.stereo_calibrated = calib.stereo.present;
  h.stereo_kind = calib.stereo.kind;
  return h;
}

ScenarioSelector::ScenarioSelector() : ScenarioSelector(Params{}) {}

ScenarioSelector::ScenarioSelector(Params params) : params_(params) {
  throw_if_problems("ScenarioSelector", params_.validate());
}

ScenarioSelector::Measurements ScenarioSelector::measure(const FrameSet& frame) const {
  const Params& P = params_;
  const int step = P.grid_step;
  Measurements m;
  m.has_color = !frame.color.empty() && frame.color.type() == CV_8UC3;
  m.has_depth = !frame.depth.empty() && frame.depth.type() == CV_32FC1;
  m.has_stereo =
      !frame.ir_left.empty() && !frame.ir_right.empty() && frame.ir_left.type() == CV_8UC1;
  const bool depth_aligned = m.has_depth && m.has_color && frame.depth.size() == frame.color.size();

  // Sky in the upper region (colour), and no sensor depth there when there is depth.
  m.sky = 0.f;
  m.luma_dn = kNaN;
  m.noise_dn = kNaN;
  if (m.has_color) {
    const cv::Mat& c = frame.color;
    const int top = std::max(1, static_cast<int>(std::lround(P.sky_region * c.rows)));
    long sky = 0, n = 0;
    for (int v = 0; v < top; v += step) {
      const auto* row = c.ptr<cv::Vec3b>(v);
      const float* drow = depth_aligned ? frame.depth.ptr<float>(v) : nullptr;
      for (int u = 0; u < c.cols; u += step) {
        ++n;
        if (drow != nullptr && drow[u] > 0.f && std::isfinite(drow[u]))
          continue;  // measured: not sky
        const int b = row[u][0], g = row[u][1], r = row[u][2];
        const int hi = std::max(b, std::max(g, r)), lo = std::min(b, std::min(g, r));
        const bool blue = hi >= P.sky_min_value_dn && b - r >= P.sky_blue_excess_dn && b >= g - 4;
        const bool grey = hi >= P.sky_grey_min_dn && hi - lo < P.sky_grey_chroma_dn;
        if (blue || grey) ++sky;
      }
    }
    m.sky = n > 0 ? static_cast<float>(sky) / static_cast<float>(n) : 0.f;

    // Luma and Immerkaer's noise estimate on the grid (3x3 mask centred on every step-th pixel).
    double luma = 0.0, lap = 0.0;
    long nl = 0, nn = 0;
    auto Y = [&](const cv::Vec3b& p) { return 0.114 * p[0] + 0.587 * p[1] + 0.299 * p[2]; };
    for (int v = 0; v < c.rows; v += step) {
      const auto* row = c.ptr<cv::Vec3b>(v);
      const bool inner_v = v >= 1 && v + 1 < c.rows;
      const auto* up = inner_v ? c.ptr<cv::Vec3b>(v - 1) : nullptr;
      const auto* dn = inner_v ? c.ptr<cv::Vec3b>(v + 1) : nullptr;
      for (int u = 0; u < c.cols; u += step) {
        luma += Y(row[u]);
        ++nl;
        if (!inner_v || u < 1 || u + 1 >= c.cols) continue;
        // Green channel only: the noise of one channel, as the colour sensor's DN.
        const int s = up[u - 1][1] - 2 * up[u][1] + up[u + 1][1] - 2 * row[u - 1][1] +
                      4 * row[u][1] - 2 * row[u + 1][1] + dn[u - 1][1] - 2 * dn[u][1] +
                      dn[u + 1][1];
        lap += std::abs(s);
        ++nn;
      }
    }
    m.luma_dn = nl > 0 ? static_cast<float>(luma / nl) : kNaN;
    // Immerkaer: sigma = sqrt(pi/2) / 6 * mean |I * N|.
    m.noise_dn = nn > 0 ? static_cast<float>(std::sqrt(M_PI / 2.0) / 6.0 * lap / nn) : kNaN;
  }

  // Structured-light validity in the lower half (the ground the sensor should see).
  m.depth_valid = kNaN;
  if (m.has_depth) {
    const cv::Mat& d = frame.depth;
    long valid = 0, n = 0;
    for (int v = d.rows / 2; v < d.rows; v += step) {
      const float* row = d.ptr<float>(v);
      for (int u = 0; u < d.cols; u += step) {
        ++n;
        if (row[u] > 0.f && std::isfinite(row[u])) ++valid;
      }
    }
    m.depth_valid = n > 0 ? static_cast<float>(valid) / static_cast<float>(n) : kNaN;
  }

  m.ir_saturated = kNaN;
  if (m.has_stereo) {
    const cv::Mat& ir = frame.ir_left;
    long sat = 0, n = 0;
    for (int v = 0; v < ir.rows; v += step) {
      const auto* row = ir.ptr<std::uint8_t>(v);
      for (int u = 0; u < ir.cols; u += step) {
        ++n;
        if (row[u] >= P.ir_saturation_dn) ++sat;
      }
    }
    m.ir_saturated = n > 0 ? static_cast<float>(sat) / static_cast<float>(n) : kNaN;
  }

  // Light first: in the dark the colour cues say nothing and structured light does not collapse.
  float low = 0.f;
  if (m.has_color) {
    low = std::max(ramp(m.luma_dn, P.luma_normal_dn, P.luma_low_dn),
                   ramp(m.noise_dn, P.noise_normal_dn, P.noise_low_dn));
  }
  m.low_evidence = low;

  // Outdoor evidence: noisy OR of the cues this frame has.
  float none = 1.f;
  if (m.has_color) none *= 1.f - P.w_sky * ramp(m.sky, P.sky_none, P.sky_full);
  if (m.has_stereo) none *= 1.f - P.w_ir * ramp(m.ir_saturated, 0.f, P.ir_saturated_full);
  if (m.has_depth)
    none *= 1.f - P.w_depth * ramp(m.depth_valid, P.depth_working, P.depth_collapsed);
  m.outdoor_evidence = 1.f - none;
  return m;
}

Scenario ScenarioSelector::table_ii(SceneEnv env, SceneLight light, bool has_depth, bool has_stereo,
                                    StereoCalibration::Kind kind) {
  using Kind = StereoCalibration::Kind;
  const bool daylight_outdoors = env == SceneEnv::Outdoor && light == SceneLight::Normal;
  // Structured light works indoors in any light and outdoors without sunlight.
  const bool depth_works = has_depth && !daylight_outdoors;
  // A pair works where it has light: the scene's (normal light) or its own projector (active:
  // wherever the structured-light sensor would work).
  const bool active_pair = kind != Kind::Passive;
  const bool stereo_works =
      has_stereo && (light == SceneLight::Normal || (active_pair && !daylight_outdoors));
  Scenario s;
  s.env = env;
  s.light = light;
  if (depth_works && stereo_works) {
    s.mode = "dual";
  } else if (stereo_works || (has_stereo && !depth_works)) {
    // (the second case: nothing works well, the pair is the only depth there is; why says so)
    s.mode = "stereo";
  } else {
    s.mode = "structure";  // the sensor works, or there is nothing else
  }
  // The projector is drowned by sunlight outdoors: the pair sees texture only.
  s.passive_stereo = s.mode != "structure" && (daylight_outdoors || kind == Kind::Passive);
  return s;
}

void ScenarioSelector::operator()(const FrameSet& frame, const Hints& hints, State& state,
                                  Result& out) const {
  const Params& P = params_;
  out.m = measure(frame);
  const Measurements& m = out.m;

  // Smoothing: first-order low-pass with time constant smoothing_s (frame gaps counted).
  const bool first = !state.initialised;
  if (first) {
    state.outdoor_smoothed = m.outdoor_evidence;
    state.low_smoothed = m.low_evidence;
  } else {
    const double dt = std::max(0.0, to_seconds(frame.stamp - state.last_stamp));
    const float a =
        P.smoothing_s > 0.0 ? static_cast<float>(1.0 - std::exp(-dt / P.smoothing_s)) : 1.f;
    state.outdoor_smoothed += a * (m.outdoor_evidence - state.outdoor_smoothed);
    state.low_smoothed += a * (m.low_evidence - state.low_smoothed);
  }
  state.last_stamp = frame.stamp;

  // Environment and light wanted by the evidence (hysteresis around the current decision).
  auto wanted = [&](bool current_high, float e) {
    if (first) return e >= 0.5f;
    return current_high ? e > P.leave : e >= P.enter;
  };
  const SceneEnv env_data = wanted(state.current.env == SceneEnv::Outdoor, state.outdoor_smoothed)
                                ? SceneEnv::Outdoor
                                : SceneEnv::Indoor;
  const SceneLight light_data = wanted(state.current.light == SceneLight::Low, state.low_smoothed)
                                    ? SceneLight::Low
                                    : SceneLight::Normal;
  const SceneEnv env = hints.env ? *hints.env : env_data;
  const SceneLight light = light_data;

  Scenario next =
      table_ii(env, light, m.has_depth, m.has_stereo && hints.stereo_calibrated, hints.stereo_kind);
  if (known_mode(hints.mode)) next.mode = hints.mode;
  if (next.mode == "structure" || next.mode == "structure+densify") next.passive_stereo = false;

  out.switched = false;
  out.held = false;
  const bool change =
      !first &&
      (next.env != state.current.env || next.light != state.current.light ||
       next.mode != state.current.mode || next.passive_stereo != state.current.passive_stereo);
  if (first) {
    state.current = next;
    state.initialised = true;
    // The first decision is not a switch: the first change may follow at once.
    state.last_switch = frame.stamp - from_seconds(P.min_switch_interval_s);
  } else if (change) {
    if (to_seconds(frame.stamp - state.last_switch) >= P.min_switch_interval_s) {
      state.current = next;
      state.last_switch = frame.stamp;
      ++state.switches;
      out.switched = true;
    } else {
      out.held = true;
    }
  }
  out.scenario = state.current;

  // why: "<env> (<reason>); <light> (<reason>); <mode>[ passive] (<rule>)[; held ...]".
  const Scenario& s = state.current;
  char buf[512];
  int k = 0;
  // Every caller passes a literal format; text without arguments goes through "%s", so no
  // instantiation has a format string the compiler cannot see.
  auto put = [&](const char* fmt, auto... args) {
    if (k >= static_cast<int>(sizeof buf)) return;
    if constexpr (sizeof...(args) == 0) {
      k += std::snprintf(buf + k, sizeof buf - k, "%s", fmt);
    } else {
      k += std::snprintf(buf + k, sizeof buf - k, fmt, args...);
    }
  };
  if (hints.env) {
    put("%s: %s", to_string(s.env), hints.env_source.empty() ? "stated" : hints.env_source.c_str());
  } else {
    put("%s: evidence %.2f (sky %.2f", to_string(s.env), state.outdoor_smoothed, m.sky);
    if (m.has_stereo) put(", IR saturated %.2f", m.ir_saturated);
    if (m.has_depth) put(", sensor depth %.2f", m.depth_valid);
    put(")");
  }
  if (m.has_color) {
    put("; %s light: evidence %.2f (luma %.0f DN, noise %.1f DN)", to_string(s.light),
        state.low_smoothed, m.luma_dn, m.noise_dn);
  } else {
    put("; %s light: no colour image", to_string(s.light));
  }
  if (known_mode(hints.mode)) {
    put("; %s: --mode", s.mode.c_str());
  } else {
    const bool sees_depth = m.has_depth, sees_pair = m.has_stereo && hints.stereo_calibrated;
    put("; %s%s: Table II (%s%s)", s.mode.c_str(), s.passive_stereo ? " passive" : "",
        sees_depth ? "depth sensor" : "no depth sensor",
        sees_pair ? ", stereo pair" : ", no stereo pair");
    if (s.mode == "stereo" && s.light == SceneLight::Low && s.passive_stereo)
      put(", passive pair in low light: unreliable");
  }
  if (out.held) {
    put("; held: last change %.1f s ago (< %.1f s)", to_seconds(frame.stamp - state.last_switch),
        P.min_switch_interval_s);
  }
  out.why.assign(buf, static_cast<std::size_t>(std::min<int>(k, sizeof buf - 1)));
}

std::string to_json(const Scenario& s, const std::string& why) {
  std::string j = "{\"env\": \"";
  j += to_string(s.env);
  j += "\", \"light\": \"";
  j += to_string(s.light);
  j += "\", \"mode\": \"" + s.mode;
  j += "\", \"why\": \"";
  for (const char ch : why) {
    if (ch == '"' || ch == '\\') {
      j += '\\';
      j += ch;
    } else if (static_cast<unsigned char>(ch) < 0x20) {
      j += ' ';
    } else {
      j += ch;
    }
  }
  j += "\"}";
  return j;
}

void apply_scenario(const Scenario& scenario, bool set_preset, Pipeline::Params& params) {
  if (set_preset) {
    params = scenario.env == SceneEnv::Outdoor ? Pipeline::Params::outdoor()
                                               : Pipeline::Params::indoor();
  }
  params.set_mode(scenario.mode, scenario.passive_stereo);
}

}  // namespace trav
