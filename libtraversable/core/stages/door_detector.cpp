#include "traversable/door_detector.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "traversable/errors.hpp"

namespace trav {

const char* to_string(DoorState s) {
  switch (s) {
    case DoorState::Open:
      return "open";
    case DoorState::Closed:
      return "closed";
    case DoorState::Ajar:
      return "ajar";
    case DoorState::Unknown:
      return "unknown";
  }
  return "unknown";
}

namespace {

constexpr const char* kCtx = "DoorDetector::Params::";
constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kDeg = 57.29577951308232f;
constexpr float kBinM = 0.04f;

template <typename T>
void check(std::vector<std::string>& problems, bool ok, const char* field, T value,
           const char* rule) {
  if (ok) return;
  std::ostringstream os;
  os << kCtx << field << " = " << value << ": must be " << rule;
  problems.push_back(os.str());
}

enum class BinKind { Empty, Wall, Through };

template <std::size_t N>
float median_of(const std::array<float, N>& a, int n) {
  // Insertion sort of at most kHistory values (std::sort on this short array trips GCC 12's
  // -Warray-bounds with a false positive).
  std::array<float, N> b = a;
  for (int i = 1; i < n; ++i)
    for (int j = i; j > 0 && b[static_cast<std::size_t>(j - 1)] > b[static_cast<std::size_t>(j)];
         --j)
      std::swap(b[static_cast<std::size_t>(j - 1)], b[static_cast<std::size_t>(j)]);
  return n % 2
             ? b[static_cast<std::size_t>(n / 2)]
             : 0.5f * (b[static_cast<std::size_t>(n / 2 - 1)] + b[static_cast<std::size_t>(n / 2)]);
}

}  // namespace

std::vector<std::string> DoorDetector::Params::validate() const {
  std::vector<std::string> pr;
  const Params& p = *this;
  check(pr, p.min_width_m > 0.f, "min_width_m", p.min_width_m, "> 0");
  check(pr, p.max_width_m > p.min_width_m && p.max_width_m <= 5.f, "max_width_m", p.max_width_m,
        "in (min_width_m, 5]");
  check(pr, p.min_height_m > 0.f, "min_height_m", p.min_height_m, "> 0");
  check(pr, p.max_height_m > p.min_height_m && p.max_height_m <= 5.f, "max_height_m",
        p.max_height_m, "in (min_height_m, 5]");
  check(pr, p.max_sill_m >= 0.f && p.max_sill_m < p.min_height_m, "max_sill_m", p.max_sill_m,
        "in [0, min_height_m)");
  check(pr, p.band_low_m >= 0.f, "band_low_m", p.band_low_m, ">= 0");
  check(pr, p.band_high_m > p.band_low_m && p.band_high_m < p.min_height_m, "band_high_m",
        p.band_high_m, "in (band_low_m, min_height_m)");
  check(pr, p.through_margin_m > 0.f && p.through_margin_m <= 1.f, "through_margin_m",
        p.through_margin_m, "in (0, 1]");
  check(pr, p.depth_noise_a_m >= 0.f, "depth_noise_a_m", p.depth_noise_a_m, ">= 0");
  check(pr, p.depth_noise_b_per_m >= 0.f, "depth_noise_b_per_m", p.depth_noise_b_per_m, ">= 0");
  check(pr, p.min_jamb_m > 0.f && p.min_jamb_m <= 2.f, "min_jamb_m", p.min_jamb_m, "in (0, 2]");
  check(pr, p.min_open_depth_m > 0.f, "min_open_depth_m", p.min_open_depth_m, "> 0");
  check(pr, p.leaf_fraction > 0.f && p.leaf_fraction <= 1.f, "leaf_fraction", p.leaf_fraction,
        "in (0, 1]");
  check(pr, p.confirm_frames >= 1 && p.confirm_frames <= 10, "confirm_frames", p.confirm_frames,
        "in [1, 10]");
  check(pr, p.hold_frames >= 0 && p.hold_frames <= 30, "hold_frames", p.hold_frames, "in [0, 30]");
  check(pr, p.track_gate_deg > 0.f, "track_gate_deg", p.track_gate_deg, "> 0");
  check(pr, p.track_gate_m > 0.f, "track_gate_m", p.track_gate_m, "> 0");
  return pr;
}

DoorDetector::DoorDetector(Params params) : params_(params) {
  throw_if_problems("DoorDetector", params_.validate());
}

void DoorDetector::operator()(const Input& in, Workspace& ws, State& state, Result& out) const {
  const Params& P = params_;
  const int s = in.sample_step;
  if (in.cloud.empty() || in.cloud.type() != CV_32FC3)
    throw InputError("DoorDetector: cloud must be a non-empty CV_32FC3 world cloud");
  if (s < 1 || in.planes.labels.type() != CV_8UC1 ||
      in.planes.labels.cols != (in.cloud.cols + s - 1) / s ||
      in.planes.labels.rows != (in.cloud.rows + s - 1) / s)
    throw InputError("DoorDetector: the plane labels (" + std::to_string(in.planes.labels.cols) +
                     "x" + std::to_string(in.planes.labels.rows) +
                     ") are not the sample grid of the cloud at sample_step " + std::to_string(s));
  if (ws.bins.size() < static_cast<std::size_t>(kMaxBins))
    ws.bins.resize(static_cast<std::size_t>(kMaxBins));
  if (ws.found.capacity() < static_cast<std::size_t>(kMaxDoors)) ws.found.reserve(kMaxDoors);
  if (out.doors.capacity() < static_cast<std::size_t>(kMaxDoors)) out.doors.reserve(kMaxDoors);
  if (out.candidates.capacity() < static_cast<std::size_t>(kMaxDoors))
    out.candidates.reserve(kMaxDoors);
  if (state.tracks.capacity() < static_cast<std::size_t>(kMaxDoors))
    state.tracks.reserve(kMaxDoors);
  ws.found.clear();
  out.status = in.planes.status;

  const Eigen::Vector3f cam(0.f, 0.f, in.camera_height_m);
  const auto height = [&](const Eigen::Vector3f& p) {
    return in.ground ? in.ground->height_of(p) : p.z();
  };
  const float cos15 = std::cos(15.f / kDeg), cos80 = std::cos(80.f / kDeg);
  const int gw = in.planes.labels.cols, gh = in.planes.labels.rows;

  for (std::size_t w = 0; out.status == Status::Ok && w < in.planes.planes.size(); ++w) {
    const PlanarSurface& W = in.planes.planes[w];
    if (W.role != PlaneRole::Wall) continue;
    const float a0 = W.axis_min_m;
    const int nb = std::min(kMaxBins, static_cast<int>((W.axis_max_m - a0) / kBinM) + 1);
    if (nb < 3) continue;
    for (int b = 0; b < nb; ++b) {
      Bin& B = ws.bins[static_cast<std::size_t>(b)];
      B = Bin{};
      B.wall_min_a = B.thru_min_a = kInf;
      B.wall_max_a = B.thru_max_a = -kInf;
      B.lintel = kInf;
    }
    const float nc = W.n.dot(cam) + W.d;  // camera's distance in front of the wall (> 0)
    if (!(nc > 0.f)) continue;
    for (int r = 0; r < gh; ++r) {
      const auto* row = in.cloud.ptr<cv::Vec3f>(r * s);
      const std::uint8_t* lab = in.planes.labels.ptr<std::uint8_t>(r);
      for (int c = 0; c < gw; ++c) {
        const cv::Vec3f& v = row[c * s];
        const Eigen::Vector3f p(v[0], v[1], v[2]);
        if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) continue;
        const Eigen::Vector3f ray = p - cam;
        const float den = W.n.dot(ray);
        if (!(den < -1e-6f)) continue;  // parallel to the wall or looking away from it
        const float t = -nc / den;      // the wall plane at camera + t ray
        const float behind = -(W.n.dot(p) + W.d);
        const float rng = ray.norm();
        const float sigma = P.depth_noise_a_m + P.depth_noise_b_per_m * rng * rng;
        const bool on_wall = lab[c] == static_cast<std::uint8_t>(w + 1);
        // A sample of a vertical plane turned 15..80 deg from the wall: a leaf on its hinge. Near
        // the hinge it is within the margin of the wall plane but still inside the opening.
        bool leafy = false;
        if (lab[c] && !on_wall) {
          const PlanarSurface& L = in.planes.planes[static_cast<std::size_t>(lab[c] - 1)];
          const float ca = std::abs(L.n.dot(W.n));
          leafy = L.orientation == PlaneOrientation::Vertical && ca < cos15 && ca > cos80;
        }
        const bool through =
            !on_wall && (behind > P.through_margin_m + 3.f * sigma || (leafy && behind > 0.f));
        if (!on_wall && !through && behind < -(P.through_margin_m + 3.f * sigma))
          continue;  // in front of the wall: an occluder, says nothing about the wall
        const Eigen::Vector3f q = through ? Eigen::Vector3f(cam + t * ray) : p;
        const float a = W.axis.dot(q);
        const int b = static_cast<int>((a - a0) / kBinM);
        if (b < 0 || b >= nb) continue;
        Bin& B = ws.bins[static_cast<std::size_t>(b)];
        const float h = height(q);
        if (!through) {
          if (h > P.band_high_m) B.lintel = std::min(B.lintel, h);
          if (h < P.band_low_m || h > P.band_high_m) continue;
          ++B.wall;
          B.wall_min_a = std::min(B.wall_min_a, a);
          B.wall_max_a = std::max(B.wall_max_a, a);
          continue;
        }
        if (h <= P.max_sill_m) ++B.low_through;
        if (h < P.band_low_m || h > P.band_high_m) continue;
        ++B.through;
        B.thru_min_a = std::min(B.thru_min_a, a);
        B.thru_max_a = std::max(B.thru_max_a, a);
        if (behind >= P.min_open_depth_m) ++B.deep;
        if (leafy) ++B.leaf;
      }
    }
    const auto kind = [&](int b) {
      const Bin& B = ws.bins[static_cast<std::size_t>(b)];
      if (B.through >= 2 && B.through >= 2 * B.wall) return BinKind::Through;
      if (B.wall >= 2 && B.wall > B.through) return BinKind::Wall;
      return BinKind::Empty;
    };
    const int jamb_bins = std::max(1, static_cast<int>(std::ceil(P.min_jamb_m / kBinM)));
    // A run of wall bins (up to one empty bin inside) of at least jamb_bins, starting at `from`
    // and going in direction `dir`; returns the bin next to the opening, or -1.
    const auto jamb = [&](int from, int dir) {
      int b = from, walls = 0, first = -1, gaps = 0;
      while (b >= 0 && b < nb && walls < jamb_bins) {
        const BinKind k = kind(b);
        if (k == BinKind::Wall) {
          if (first < 0) first = b;
          ++walls;
        } else if (k == BinKind::Through || ++gaps > 1) {
          return -1;
        }
        b += dir;
      }
      return walls >= jamb_bins ? first : -1;
    };
    for (int b = 0; b < nb;) {
      if (kind(b) != BinKind::Through) {
        ++b;
        continue;
      }
      int e = b, gaps = 0;
      for (int k = b + 1; k < nb; ++k) {
        const BinKind bk = kind(k);
        if (bk == BinKind::Through) {
          e = k;
          gaps = 0;
        } else if (bk == BinKind::Wall || ++gaps > 2) {
          break;
        }
      }
      const int i0 = b, i1 = e;
      b = e + 1;
      const int jl = jamb(i0 - 1, -1), jr = jamb(i1 + 1, +1);
      if (jl < 0 || jr < 0) continue;  // no wall on one side: a corner or a gap, not a doorway
      const Bin &L = ws.bins[static_cast<std::size_t>(jl)],
                &R = ws.bins[static_cast<std::size_t>(jr)];
      float tmin = kInf, tmax = -kInf;
      std::int32_t thru = 0, leaf = 0, deep = 0, low = 0;
      int with_lintel = 0, n_run = 0;
      std::array<float, kMaxBins> lint{};
      for (int k = i0; k <= i1; ++k) {
        const Bin& B = ws.bins[static_cast<std::size_t>(k)];
        tmin = std::min(tmin, B.thru_min_a);
        tmax = std::max(tmax, B.thru_max_a);
        thru += B.through;
        leaf += B.leaf;
        deep += B.deep;
        low += B.low_through;
        ++n_run;
        if (std::isfinite(B.lintel)) lint[static_cast<std::size_t>(with_lintel++)] = B.lintel;
      }
      // Jambs midway between the last wall sample and the first sample seen through.
      const float left = 0.5f * (L.wall_max_a + tmin), right = 0.5f * (R.wall_min_a + tmax);
      const float width = right - left;
      if (width < P.min_width_m || width > P.max_width_m) continue;
      if (low < 2) continue;                  // does not reach down to the floor: window, niche
      if (2 * with_lintel < n_run) continue;  // no wall above: corridor corner, pillar, passage
      std::sort(lint.begin(), lint.begin() + with_lintel);
      const float top = lint[static_cast<std::size_t>(with_lintel / 2)];
      if (top < P.min_height_m || top > P.max_height_m) continue;
      DoorState st;
      if (static_cast<float>(leaf) >= P.leaf_fraction * static_cast<float>(thru))
        st = DoorState::Ajar;
      else if (2 * deep >= thru)
        st = DoorState::Open;
      else
        continue;  // a shallow recess: a niche or an open cupboard
      const float ac = 0.5f * (left + right);
      const Eigen::Vector3f centre = W.centroid + (ac - W.axis.dot(W.centroid)) * W.axis;
      if (ws.found.size() >= static_cast<std::size_t>(kMaxDoors)) break;
      Door d;
      d.bearing_deg = std::atan2(centre.x(), centre.y()) * kDeg;
      d.distance_m = std::hypot(centre.x(), centre.y());
      d.width_m = width;
      d.height_m = top;
      d.state = st;
      ws.found.push_back(d);
    }
  }
  out.candidates.clear();
  for (const Door& d : ws.found) out.candidates.push_back(d);

  // Tracking: match each detection to the nearest track within the gates.
  for (Track& t : state.tracks) t.matched = false;
  for (const Door& d : ws.found) {
    Track* best = nullptr;
    float best_cost = kInf;
    for (Track& t : state.tracks) {
      if (t.matched) continue;
      const float db = std::abs(t.last.bearing_deg - d.bearing_deg);
      const float dd = std::abs(t.last.distance_m - d.distance_m);
      if (db > P.track_gate_deg || dd > P.track_gate_m) continue;
      const float cost = db / P.track_gate_deg + dd / P.track_gate_m;
      if (cost < best_cost) {
        best_cost = cost;
        best = &t;
      }
    }
    if (!best) {
      if (state.tracks.size() >= static_cast<std::size_t>(kMaxDoors)) continue;
      state.tracks.emplace_back();
      best = &state.tracks.back();
    }
    Track& t = *best;
    t.matched = true;
    t.last = d;
    t.widths[static_cast<std::size_t>(t.n_hist % kHistory)] = d.width_m;
    t.heights[static_cast<std::size_t>(t.n_hist % kHistory)] = d.height_m;
    ++t.n_hist;
    ++t.hits;
    t.misses = 0;
  }
  for (Track& t : state.tracks)
    if (!t.matched) {
      ++t.misses;
      if (t.hits < P.confirm_frames) t.hits = 0;  // confirmation needs consecutive frames
    }
  state.tracks.erase(
      std::remove_if(
          state.tracks.begin(), state.tracks.end(),
          [&](const Track& t) { return t.misses > P.hold_frames || (t.hits == 0 && !t.matched); }),
      state.tracks.end());
  out.doors.clear();
  for (const Track& t : state.tracks) {
    if (t.hits < P.confirm_frames) continue;
    Door d = t.last;
    const int n = std::min(t.n_hist, kHistory);
    d.width_m = median_of(t.widths, n);
    d.height_m = median_of(t.heights, n);
    out.doors.push_back(d);
  }
  std::sort(out.doors.begin(), out.doors.end(),
            [](const Door& a, const Door& b) { return a.distance_m < b.distance_m; });
}

}  // namespace trav
