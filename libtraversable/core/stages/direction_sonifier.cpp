// DirectionSonifier (direction_sonifier.hpp has the method). operator() runs these steps over
// the workspace's private Scratch (one function each below):
//   check_input     -- mask, cloud and intrinsics agree (only for a frame that is judged);
//   bin_samples     -- every sample_step-th pixel into the polar grid (range x tan(azimuth)),
//                      counted as traversable, obstacle (depth) or unjudged (no depth);
//   measure_sector  -- per sector: observed enough?, length walked outwards, median width
//                      (free_width at each free range bin);
//   smooth_and_map  -- temporal smoothing with hysteresis (State), then gain and pitch curves.
#include "traversable/direction_sonifier.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>

#include "problems.hpp"
#include "traversable/errors.hpp"
#include "traversable/hazards.hpp"

namespace trav {

const char* to_string(CueState s) {
  switch (s) {
    case CueState::Ok:
      return "ok";
    case CueState::Blocked:
      return "blocked";
    case CueState::Unknown:
      return "unknown";
  }
  return "unknown";
}

namespace {

constexpr float kPi = 3.14159265358979f;
constexpr detail::Check check{"DirectionSonifier::Params::"};

}  // namespace

std::vector<std::string> DirectionSonifier::Params::validate() const {
  const Params& p = *this;
  std::vector<std::string> pr;
  check(pr, p.sectors >= 1 && p.sectors <= 64, "sectors", p.sectors, "in [1, 64]");
  check(pr, p.max_length_m > 0.f && p.max_length_m <= 100.f, "max_length_m", p.max_length_m,
        "in (0, 100]");
  check(pr, p.max_width_m > 0.f && p.max_width_m <= 20.f, "max_width_m", p.max_width_m,
        "in (0, 20]");
  // Lower bounds on the bins bound the polar grid (range bins x azimuth bins x 3 counters): at
  // most 1000 x 720 x 3 int32, 8.6 MB, instead of an allocation as large as a tiny bin asks for.
  check(pr, p.range_bin_m >= 0.01f && p.range_bin_m <= 2.f, "range_bin_m", p.range_bin_m,
        "in [0.01, 2]");
  check(pr, p.max_gap_m >= 0.f && p.max_gap_m <= 100.f, "max_gap_m", p.max_gap_m, "in [0, 100]");
  check(pr, p.gain_min >= 0.f && p.gain_min <= 1.f, "gain_min", p.gain_min, "in [0, 1]");
  check(pr, p.gain_gamma > 0.f && p.gain_gamma <= 10.f, "gain_gamma", p.gain_gamma, "in (0, 10]");
  check(pr, p.pitch_min_hz >= 20.f && p.pitch_min_hz <= 4000.f, "pitch_min_hz", p.pitch_min_hz,
        "in [20, 4000]");
  check(pr, p.pitch_octaves > 0.f && p.pitch_octaves <= 6.f, "pitch_octaves", p.pitch_octaves,
        "in (0, 6]");
  check(pr, p.min_observed_fraction >= 0.f && p.min_observed_fraction <= 1.f,
        "min_observed_fraction", p.min_observed_fraction, "in [0, 1]");
  check(pr, p.smoothing_alpha > 0.f && p.smoothing_alpha <= 1.f, "smoothing_alpha",
        p.smoothing_alpha, "in (0, 1]");
  check(pr, p.hysteresis_m >= 0.f && p.hysteresis_m <= 10.f, "hysteresis_m", p.hysteresis_m,
        "in [0, 10]");
  check(pr, p.unknown_after_frames >= 1 && p.unknown_after_frames <= 300, "unknown_after_frames",
        p.unknown_after_frames, "in [1, 300]");
  check(pr,
        p.max_range_m > p.range_bin_m && p.max_range_m <= 1000.f * p.range_bin_m &&
            p.max_range_m <= 100.f,
        "max_range_m", p.max_range_m, "> range_bin_m, <= 1000 range bins and <= 100");
  check(pr, p.angle_bin_deg >= 0.25f && p.angle_bin_deg <= 10.f, "angle_bin_deg", p.angle_bin_deg,
        "in [0.25, 10]");
  check(pr, p.sample_step >= 1 && p.sample_step <= 16, "sample_step", p.sample_step, "in [1, 16]");
  check(pr, p.min_bin_fraction > 0.f && p.min_bin_fraction <= 1.f, "min_bin_fraction",
        p.min_bin_fraction, "in (0, 1]");
  check(pr, p.width_hysteresis_m >= 0.f && p.width_hysteresis_m <= 10.f, "width_hysteresis_m",
        p.width_hysteresis_m, "in [0, 10]");
  check(pr, p.max_unknown_scan_fraction >= 0.f && p.max_unknown_scan_fraction <= 1.f,
        "max_unknown_scan_fraction", p.max_unknown_scan_fraction, "in [0, 1]");
  return pr;
}

namespace {

// The message is built only on failure: the per-frame check must not allocate.
constexpr detail::Require require{"DirectionSonifier"};

using detail::size_str;

enum Kind { kTrav = 0, kObstacle = 1, kUnjudged = 2 };

// One frame's measurement of a sector, before smoothing.
struct Measure {
  CueState state = CueState::Unknown;
  float length = 0.f;
  float width = 0.f;
};

}  // namespace

DirectionSonifier::DirectionSonifier(Params params) : params_(params) {
  throw_if_problems("DirectionSonifier", params_.validate());
}

struct DirectionSonifier::Workspace::Scratch {
  std::vector<float> bins;  // per range bin: free width (m), for the median
  // range bins x azimuth bins x {traversable, obstacle (depth, not traversable), unjudged (no
  // depth, not traversable)} sample counts
  std::vector<std::int32_t> cells;
  std::vector<float> bin_edge_rad;  // azimuth bin edges, rad (azimuth bins + 1)
  std::vector<float> scan_near;     // per scan bin of a sector: its nearest hazard, m (unknown: 0)
};

DirectionSonifier::Workspace::Workspace() = default;
DirectionSonifier::Workspace::~Workspace() = default;
DirectionSonifier::Workspace::Workspace(Workspace&&) noexcept = default;
DirectionSonifier::Workspace& DirectionSonifier::Workspace::operator=(Workspace&&) noexcept =
    default;

namespace {

using Scratch = DirectionSonifier::Workspace::Scratch;

void check_input(const DirectionSonifier::Input& in) {
  require(!in.traversable.empty() && in.traversable.type() == CV_8UC1,
          [&] { return "traversable mask must be a non-empty CV_8UC1 image"; });
  require(in.cloud.type() == CV_32FC3 && in.cloud.size() == in.traversable.size(), [&] {
    return "cloud must be CV_32FC3 of the mask size " +
           size_str(in.traversable.cols, in.traversable.rows) + ", got " +
           size_str(in.cloud.cols, in.cloud.rows);
  });
  require(in.K.width == in.traversable.cols && in.K.height == in.traversable.rows && in.K.fx > 0 &&
              in.K.fy > 0,
          [&] {
            return "intrinsics " + size_str(in.K.width, in.K.height) +
                   " (fx, fy > 0) must match the mask size " +
                   size_str(in.traversable.cols, in.traversable.rows);
          });
}

// The polar grid of one frame: nr range bins x na azimuth bins, uniform in tan(azimuth) so that
// binning needs one division per sample and no atan2 (the per-sample cost is what the 0.2 ms
// budget allows); S sectors of sector_w over [-half_fov, half_fov].
struct Grid {
  int nr = 0, na = 0;
  float half_fov = 0, sector_w = 0, t_max = 0, dt = 0;
  const std::int32_t* cells = nullptr;
  int cell(int rb, int a, int k) const { return cells[(rb * na + a) * 3 + k]; }
  int total(int rb, int a) const {
    return cell(rb, a, kTrav) + cell(rb, a, kObstacle) + cell(rb, a, kUnjudged);
  }
  bool free(int rb, int a, float f) const {
    const int t = cell(rb, a, kTrav);
    return t > 0 && static_cast<float>(t) >=
                        f * static_cast<float>(t + cell(rb, a, kObstacle) + cell(rb, a, kUnjudged));
  }
  bool empty(int rb, int a) const { return total(rb, a) == 0; }
  float sector_centre(int s) const { return -half_fov + (static_cast<float>(s) + 0.5f) * sector_w; }
};

// Sizes and clears the grid, then counts every sample_step-th pixel into it: a pixel with depth
// at its world point, one without along its camera ray down to the ground plane (unjudged unless
// the mask says traversable).
void bin_samples(const DirectionSonifier::Params& P, const DirectionSonifier::Input& in,
                 Scratch& ws, Grid& g) {
  g.nr = static_cast<int>(std::ceil(P.max_range_m / P.range_bin_m));
  g.na = std::max(P.sectors,
                  static_cast<int>(std::ceil(2.f * g.half_fov * 180.f / kPi / P.angle_bin_deg)));
  const int nr = g.nr, na = g.na;
  g.t_max = std::tan(g.half_fov);
  g.dt = 2.f * g.t_max / static_cast<float>(na);
  const float t_max = g.t_max, dt = g.dt;
  const float inv_dt = 1.f / dt;
  const float inv_rb = 1.f / P.range_bin_m;
  ws.cells.assign(static_cast<std::size_t>(nr) * na * 3, 0);
  ws.bin_edge_rad.resize(static_cast<std::size_t>(na) + 1);
  for (int a = 0; a <= na; ++a) ws.bin_edge_rad[a] = std::atan(-t_max + a * dt);
  ws.bins.resize(static_cast<std::size_t>(nr));
  std::int32_t* cells = ws.cells.data();
  g.cells = cells;

  const Eigen::Vector3f n = in.plane.n;
  const float cam_above = n.z() * in.camera_height_m + in.plane.d;
  const Eigen::Matrix3f& R = in.R_world_camera;
  const float ifx = static_cast<float>(1.0 / in.K.fx), ify = static_cast<float>(1.0 / in.K.fy);
  const float cx = static_cast<float>(in.K.cx), cy = static_cast<float>(in.K.cy);
  const float max_r2 = P.max_range_m * P.max_range_m;
  const int step = P.sample_step;
  const Eigen::Vector3f du = R.col(0) * (ifx * static_cast<float>(step));

  for (int v = step / 2; v < in.traversable.rows; v += step) {
    const std::uint8_t* m = in.traversable.ptr<std::uint8_t>(v);
    const float* c = in.cloud.ptr<float>(v);
    const int u0 = step / 2;
    // Camera ray of (u0, v) in the world frame; it advances by `du` per sample.
    Eigen::Vector3f ray = R * Eigen::Vector3f((u0 - cx) * ifx, (v - cy) * ify, 1.f);
    for (int u = u0; u < in.traversable.cols; u += step, ray += du) {
      const float* p = c + 3 * u;
      float gx, gy;
      const bool has_depth = p[0] == p[0];
      if (has_depth) {
        gx = p[0];
        gy = p[1];
      } else {
        const float nr_dot = n.dot(ray);
        if (!(nr_dot < -1e-6f) || !(cam_above > 0.f)) continue;  // at or above the horizon
        const float t = cam_above / -nr_dot;
        gx = t * ray.x();
        gy = t * ray.y();
      }
      if (!(gy > 1e-3f)) continue;  // behind or below the user
      const float r2 = gx * gx + gy * gy;
      if (!(r2 < max_r2)) continue;
      const int a = static_cast<int>((gx / gy + t_max) * inv_dt);
      if (a < 0 || a >= na) continue;  // outside the FOV sectors (near corners of a tilted view)
      const int rb = std::min(nr - 1, static_cast<int>(std::sqrt(r2) * inv_rb));
      const int kind = m[u] ? kTrav : (has_depth ? kObstacle : kUnjudged);
      ++cells[(rb * na + a) * 3 + kind];
    }
  }
}

// Width at range bin rb of the sector [a0, a1] centred at ac: the run of free (or sample-less)
// azimuth cells through the sector's most traversable cell, edges trimmed to free cells. Returns
// false when no cell of the sector is free.
bool free_width(const DirectionSonifier::Params& P, const Scratch& ws, const Grid& g, int rb,
                int a0, int a1, float ac, float& width) {
  const float f = P.min_bin_fraction;
  int best = -1, best_t = 0;
  for (int a = a0; a <= a1; ++a) {
    if (g.free(rb, a, f) && g.cell(rb, a, kTrav) > best_t) {
      best_t = g.cell(rb, a, kTrav);
      best = a;
    }
  }
  if (best < 0) return false;
  int lo = best, hi = best;
  for (int a = best - 1; a >= 0 && (g.free(rb, a, f) || g.empty(rb, a)); --a) {
    if (g.free(rb, a, f)) lo = a;
  }
  for (int a = best + 1; a < g.na && (g.free(rb, a, f) || g.empty(rb, a)); ++a) {
    if (g.free(rb, a, f)) hi = a;
  }
  const float r = (static_cast<float>(rb) + 0.5f) * P.range_bin_m;
  width = r * (std::sin(ws.bin_edge_rad[hi + 1] - ac) - std::sin(ws.bin_edge_rad[lo] - ac));
  return true;
}

// Sector s of this frame: Unknown when it holds too few judged samples, else its free length
// (walking outwards from the nearest range bin with a sample until a depth-confirmed obstacle or
// a gap longer than max_gap_m) and the median of its free widths; Blocked when nothing is free.
Measure measure_sector(const DirectionSonifier::Params& P, Scratch& ws, const Grid& g, int s) {
  const int nr = g.nr, na = g.na;
  const float ac = g.sector_centre(s);
  // Azimuth cells whose centre lies in the sector.
  int a0 = na, a1 = -1;
  for (int a = 0; a < na; ++a) {
    const float centre = 0.5f * (ws.bin_edge_rad[a] + ws.bin_edge_rad[a + 1]);
    if (centre >= -g.half_fov + s * g.sector_w && centre < -g.half_fov + (s + 1) * g.sector_w) {
      a0 = std::min(a0, a);
      a1 = std::max(a1, a);
    }
  }
  Measure mm;
  if (a1 < a0) return mm;
  long judged = 0, total = 0;
  for (int rb = 0; rb < nr; ++rb) {
    for (int a = a0; a <= a1; ++a) {
      judged += g.cell(rb, a, kTrav) + g.cell(rb, a, kObstacle);
      total += g.total(rb, a);
    }
  }
  if (total == 0 ||
      static_cast<float>(judged) < P.min_observed_fraction * static_cast<float>(total))
    return mm;
  const float f = P.min_bin_fraction;
  int first = -1, last_free = -1;
  float gap = 0.f;
  int n_width = 0;
  for (int rb = 0; rb < nr; ++rb) {
    int t = 0, o = 0, u = 0;
    for (int a = a0; a <= a1; ++a) {
      t += g.cell(rb, a, kTrav);
      o += g.cell(rb, a, kObstacle);
      u += g.cell(rb, a, kUnjudged);
    }
    if (first < 0) {
      if (t + o + u == 0) continue;
      first = rb;
    }
    const bool free_bin = t > 0 && static_cast<float>(t) >= f * static_cast<float>(t + o + u);
    if (free_bin) {
      last_free = rb;
      gap = 0.f;
      float w = 0.f;
      if (free_width(P, ws, g, rb, a0, a1, ac, w)) ws.bins[n_width++] = w;
      continue;
    }
    if (o > t) break;  // depth-confirmed obstacle across the sector at this range
    gap += P.range_bin_m;
    if (gap > P.max_gap_m) break;
  }
  if (last_free < 0) {
    mm.state = CueState::Blocked;
  } else {
    mm.state = CueState::Ok;
    mm.length = static_cast<float>(last_free + 1) * P.range_bin_m;
    if (n_width > 0) {
      auto mid = ws.bins.begin() + n_width / 2;
      std::nth_element(ws.bins.begin(), mid, ws.bins.begin() + n_width);
      mm.width = *mid;
    }
  }
  return mm;
}

// What the scan says of sector s's Ok measurement: Unknown when more than
// max_unknown_scan_fraction of the bins whose centre lies in the sector are unknown; else, with
// scan_caps_length, the length no farther than the distance beyond which fewer than
// min_bin_fraction of the sector's bins are free of a body, an overhang or a drop-off edge (the
// sonifier's own rule for a range bin of ground samples, applied to bins; an unknown bin is never
// free), Blocked when that is less than one range bin. A scan without bins in the sector (another
// FOV) changes nothing.
void apply_scan(const DirectionSonifier::Params& P, const VirtualScan& scan, const Grid& g, int s,
                Scratch& ws, Measure& mm) {
  if (!(scan.bin_deg > 0.f) || mm.state != CueState::Ok) return;
  const float lo = (-g.half_fov + static_cast<float>(s) * g.sector_w) * 180.f / kPi;
  const float hi = lo + g.sector_w * 180.f / kPi;
  int inside = 0, unknown = 0;
  ws.scan_near.resize(static_cast<std::size_t>(scan.bins()));
  for (int i = 0; i < scan.bins(); ++i) {
    const float c = scan.centre_deg(i);
    if (c < lo || c >= hi) continue;
    ++inside;
    const auto ui = static_cast<std::size_t>(i);
    // An unknown bin is never free: its hazard is taken at 0 m.
    const bool unk = scan.unknown[ui] != 0;
    unknown += unk ? 1 : 0;
    ws.scan_near[static_cast<std::size_t>(inside - 1)] =
        unk ? 0.f : std::min({scan.body[ui], scan.head[ui], scan.dropoff[ui]});
  }
  if (inside == 0) return;
  if (P.max_unknown_scan_fraction < 1.f &&
      static_cast<float>(unknown) > P.max_unknown_scan_fraction * static_cast<float>(inside)) {
    mm = Measure{};  // Unknown
    return;
  }
  if (!P.scan_caps_length) return;
  // The (inside - need_free)-th nearest hazard (0-based): beyond it fewer than need_free bins,
  // min_bin_fraction of the sector's, are free.
  const int need_free =
      std::max(1, static_cast<int>(std::ceil(P.min_bin_fraction * static_cast<float>(inside))));
  auto kth = ws.scan_near.begin() + (inside - need_free);
  std::nth_element(ws.scan_near.begin(), kth, ws.scan_near.begin() + inside);
  const float cap = *kth;
  if (!(cap < mm.length)) return;
  if (cap < P.range_bin_m) {
    mm.state = CueState::Blocked;
    mm.length = 0.f;
    mm.width = 0.f;
  } else {
    mm.length = cap;
  }
}

// Temporal smoothing with hysteresis (State). Shrinking length/width beyond the hysteresis is
// followed at once (a new obstacle must be heard now); growth is smoothed exponentially, so a
// "clearer" answer needs several frames of evidence. Unknown is never smoothed into a value. Then
// the curves (Yang 2016, Sec. 4: louder = longer, higher = wider).
void smooth_and_map(const DirectionSonifier::Params& P, DirectionSonifier::State& state,
                    std::vector<Cue>& cues) {
  const int S = P.sectors;
  if (state.smoothed.size() != static_cast<std::size_t>(S) ||
      state.unknown_run.size() != static_cast<std::size_t>(S)) {
    state.smoothed.assign(static_cast<std::size_t>(S), Cue{});
    state.unknown_run.assign(static_cast<std::size_t>(S), 0);
  }
  const float alpha = P.smoothing_alpha;
  auto follow = [&](float prev, float now, float hyst) {
    if (now < prev - hyst) return now;
    if (now > prev + hyst) return prev + alpha * (now - prev);
    return prev;
  };
  for (int s = 0; s < S; ++s) {
    Cue& sm = state.smoothed[s];
    Cue& out = cues[s];
    int& run = state.unknown_run[s];
    if (out.state == CueState::Unknown) {
      ++run;
      if (run >= P.unknown_after_frames || sm.state == CueState::Unknown) {
        sm = Cue{};
        sm.azimuth_deg = out.azimuth_deg;
        sm.state = CueState::Unknown;
        out = sm;
      } else {
        // Grace frames: keep the last judged cue but shrink its length linearly to zero, so a stale
        // answer never stays as "clear" as it was.
        const float keep =
            1.f - static_cast<float>(run) / static_cast<float>(P.unknown_after_frames);
        out = sm;
        out.length_m *= keep;
      }
    } else {
      run = 0;
      if (sm.state == CueState::Unknown) {
        sm = out;  // nothing to blend with
      } else if (out.state == CueState::Blocked) {
        sm.state = CueState::Blocked;
        sm.length_m = 0.f;
        sm.width_m = 0.f;
      } else if (sm.state == CueState::Blocked) {
        if (out.length_m > P.hysteresis_m) sm = out;  // re-open only on clear evidence
      } else {
        sm.length_m = follow(sm.length_m, out.length_m, P.hysteresis_m);
        sm.width_m = follow(sm.width_m, out.width_m, P.width_hysteresis_m);
      }
      sm.azimuth_deg = out.azimuth_deg;
      out = sm;
    }
    if (out.state == CueState::Ok) {
      const float l = std::min(out.length_m, P.max_length_m) / P.max_length_m;
      const float w = std::min(out.width_m, P.max_width_m) / P.max_width_m;
      out.gain = P.gain_min + (1.f - P.gain_min) * std::pow(l, P.gain_gamma);
      out.pitch_hz = P.pitch_min_hz * std::exp2(P.pitch_octaves * w);
    } else if (out.state == CueState::Blocked) {
      out.gain = 0.f;
      out.pitch_hz = P.pitch_min_hz;
    } else {
      out.gain = 0.f;
      out.pitch_hz = 0.f;
    }
  }
}

}  // namespace

void DirectionSonifier::operator()(const Input& in, Workspace& wsp, State& state,
                                   std::vector<Cue>& cues) const {
  const Params& P = params_;
  const int S = P.sectors;
  const bool ok_frame = usable(in.frame_status);
  if (ok_frame) check_input(in);
  if (!wsp.scratch_) wsp.scratch_ = std::make_unique<Workspace::Scratch>();
  Scratch& ws = *wsp.scratch_;

  // Sectors: S equal azimuth intervals over the symmetric horizontal FOV [-hfov/2, hfov/2].
  Grid g;
  g.half_fov = static_cast<float>(ok_frame ? in.K.hfov_deg() : 60.0) * 0.5f * kPi / 180.f;
  g.sector_w = 2.f * g.half_fov / static_cast<float>(S);
  cues.resize(static_cast<std::size_t>(S));
  for (int s = 0; s < S; ++s) {
    cues[s] = Cue{};
    cues[s].azimuth_deg = g.sector_centre(s) * 180.f / kPi;
  }

  if (ok_frame) {
    bin_samples(P, in, ws, g);
    for (int s = 0; s < S; ++s) {
      Measure mm = measure_sector(P, ws, g, s);
      if (in.scan != nullptr) apply_scan(P, *in.scan, g, s, ws, mm);
      cues[s].state = mm.state;
      if (mm.state == CueState::Unknown) continue;
      cues[s].length_m = mm.length;
      cues[s].width_m = mm.width;
    }
  } else {
    for (auto& c : cues) c.state = CueState::Unknown;
  }
  smooth_and_map(P, state, cues);
}

}  // namespace trav
