// ObstacleDetector (header: what and why). operator() runs the steps of Frame (one judged frame's
// constants over the workspace): build_thresholds (per range bin and depth source), sample_cloud
// (the sample grid into bearing x range cells, ground hits as expected returns), expected_returns
// (the frame's depth reach), judge_bin per bearing bin (flag_cells, nearest_body, body_cut,
// dropoff, judged_free, flag_barrier), find_objects, fold_planes (the planar surfaces into the scan
// and the objects) and find_dropoffs, track and remember (the tracks), write_barrier (the grower's
// barrier).
#include "traversable/obstacle_detector.hpp"

#include "traversable/encodable_space.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "mat_util.hpp"
#include "problems.hpp"
#include "traversable/depth_disparity_fusion.hpp"
#include "traversable/errors.hpp"

namespace trav {

// One histogram cell (bearing bin x range bin): counts per height band and the extremes the bin's
// judgement needs.
struct ObstacleCell {
  std::int32_t n_body = 0, n_low = 0, n_head = 0, n_ground = 0, n_below = 0, n_exp = 0, n_meas = 0,
               n_cut = 0;
  std::int32_t n_weak = 0, n_weak_low = 0;  // fused depth: body points of unvouched stereo
  float r_body = 0, r_head_min = 0, r_head_max = 0;
  float z_body_min = 0, z_body_max = 0, z_upper_min = 0;
  // Bearings of the leftmost and rightmost body points, as fractions of the bin [0, 1).
  float u_body_lo = 0, u_body_hi = 0;
  // Below-ground points are counted in the cell where their ray crossed the plane's level (where
  // the ground the wearer stands on is missing), r_below_min is the nearest such crossing.
  float r_ground_max = 0, r_below_min = 0, z_below_min = 0;
};

// One planar surface's contribution (fold_planes).
struct PlaneAccumulator {
  std::uint8_t kind = 0;  // 0 unused, else kPlaneBody / kPlaneHeadCand / kPlaneHead / kPlaneDrop
  int n = 0, n_free = 0;  // samples used; of a head candidate, those with nothing below
  float r_min = 0, r_max = 0, z_min = 0, z_max = 0;
  float from = 0, to = 0;                // deg, bearings of its left- and right-most samples
  float xl = 0, yl = 0, xr = 0, yr = 0;  // m, those samples' horizontal positions
};

struct ObstacleDetector::Workspace::Buffers {
  std::vector<ObstacleCell> cells;        // bins x range bins
  std::vector<std::int32_t> sample_cell;  // per sample: cell of its ground position, -1 none
  std::vector<float> sample_t;            // per sample without depth: depth of its ground point
  std::vector<std::int32_t> reach_hist;   // camera depths of the measured samples, 0.05 m bins
  std::vector<std::int32_t> blocks;       // fused depth: per image block, samples and sensor ones
  std::vector<std::uint8_t> flags;        // per cell: occupied / head / barrier bits
  std::vector<std::int16_t> label;        // per cell: component
  std::vector<std::int32_t> stack;
  std::vector<float> thr;          // per range bin and source: thresholds
  std::vector<float> drop_bottom;  // per bin: depth of the fall (m, < 0)
  std::vector<float> face;         // per bin x height slice: kFaceRanks nearest ranges, ascending
  std::vector<std::uint8_t> below_new;  // per bin: its nearest body receded below the view now
  // Per bin, for the moved memory (recall_moved): the body judge_bin measured (m, inf none), its
  // top's height above the ground, the bin's d1, and how it was judged (kBinJudged, kBinCut:
  // unknown because its body is cut by the view's lower edge, kBinUnknown otherwise).
  std::vector<float> bin_body, bin_top, bin_d1;
  std::vector<float> bin_u0, bin_u1;  // ...and the bin fraction its nearest cell's points span
  std::vector<std::uint8_t> bin_state;
  // per bin: the nearest remembered body below the view in it (whole; seen cut as a bound), m
  std::vector<float> bin_recall_near, bin_bound;
  std::vector<std::int32_t> fall;  // per bin: first supported below-ground cell, -1 none
  // Stereo depth (head_unseen_max_fraction): per bin x (range bins + 1), the difference arrays of
  // the rays crossing the head band with measured depth (seen) and without (unseen).
  std::vector<std::int32_t> band_seen, band_unseen;
  std::vector<Obstacle> found;   // this frame's measured obstacles
  std::vector<float> found_far;  // ...and the far end of each (m: its farthest cell's far edge)
  // Planar surfaces (fold_planes): per surface, its accumulator and its samples in the cells of
  // each histogram object (votes, kMaxPlanes x kMaxObstacles); per bin, their nearest body, head
  // and drop-off edge (and the height of the fall there).
  std::vector<PlaneAccumulator> plane_acc;
  std::vector<std::int32_t> plane_votes;
  std::vector<float> plane_body, plane_head, plane_drop, plane_drop_z;
};

ObstacleDetector::Workspace::Workspace() = default;
ObstacleDetector::Workspace::~Workspace() = default;
ObstacleDetector::Workspace::Workspace(Workspace&&) noexcept = default;
ObstacleDetector::Workspace& ObstacleDetector::Workspace::operator=(Workspace&&) noexcept = default;

namespace {

constexpr detail::Check check{"ObstacleDetector::Params::"};
constexpr float kPi = 3.14159265358979323846f;
constexpr float kRadToDeg = 180.f / kPi;
constexpr float kInf = std::numeric_limits<float>::infinity();
// Depth reach histogram: 0.05 m bins to 40 m; the reach is the depth this many samples reach.
constexpr int kReachBins = 800;
constexpr float kReachInvBin = 20.f;
constexpr int kReachSamples = 16;
// Frame counts of the per-bin memories saturate here ("never").
constexpr std::int32_t kNeverAge = 1000000;
// A cut body's face (cut_face_min_m): per bin and 0.05 m height slice, the kFaceRanks nearest
// ranges of its body points; the last of them is the slice's range (one or two stray points, a
// flying pixel at a silhouette, do not make a face).
constexpr float kFaceSlice = 0.05f;
constexpr int kFaceSlices = 64;  // 3.2 m: body_top of any rig height the parameters allow
constexpr int kFaceRanks = 3;

// How judge_bin judged a bin (Buffers::bin_state).
constexpr std::uint8_t kBinJudged = 0, kBinCut = 1, kBinUnknown = 2;
// m: a remembered body whose top is this much above the lower edge of the view is in view.
constexpr float kInViewMarginM = 0.05f;

// Cell flags.
constexpr std::uint8_t kOcc = 1;       // enough body points
constexpr std::uint8_t kHeadCand = 2;  // head-band points with free space below
constexpr std::uint8_t kHead = 4;      // part of an overhang
constexpr std::uint8_t kBar = 8;       // bars the grower
constexpr std::uint8_t kEdge = 16;     // weak cell beside an occupied one (widen_edges)

// Threshold table layout per (source, range bin).
constexpr int kThrBody = 0, kThrGround = 1, kThrBelow = 2, kThrSupport = 3, kThrSigmaZ = 4,
              kThrN = 5;

// What a planar surface is to the scan (PlaneAccumulator::kind).
constexpr std::uint8_t kPlaneBody = 1, kPlaneHeadCand = 2, kPlaneHead = 3, kPlaneDrop = 4;
// A head-band surface is an overhang when at least this fraction of its samples has nothing
// standing below it (the back of a wall shelf lies over the wall below it: the front is free).
constexpr float kPlaneFreeFraction = 0.5f;
// m: "below" an overhang's sample means at least this much lower (its own points' noise is not).
constexpr float kPlaneBelowMargin = 0.1f;
// Histogram objects holding this share of a surface's samples together are that surface; each with
// at least kPlaneJoinShare of them is merged into the one holding most.
constexpr float kPlaneSameShare = 0.5f;
constexpr float kPlaneJoinShare = 0.1f;

// atan2 in degrees with a minimax polynomial (max error 0.0006 deg). std::atan2
// costs ~20 ns per call; the stage calls it for ~77 000 samples a frame, which
// alone would take the 1.5 ms budget.
inline float atan2_deg(float y, float x) {
  const float ax = std::fabs(x), ay = std::fabs(y);
  const float mx = std::max(ax, ay);
  if (mx == 0.f) return 0.f;
  const float a = std::min(ax, ay) / mx;
  const float s = a * a;
  float r = ((-0.0464964749f * s + 0.15931422f) * s - 0.327622764f) * s * a + a;
  if (ay > ax) r = 1.57079637f - r;
  if (x < 0.f) r = kPi - r;
  if (y < 0.f) r = -r;
  return r * kRadToDeg;
}

}  // namespace

std::vector<std::string> ObstacleDetector::Params::validate() const {
  std::vector<std::string> pr;
  check(pr, bin_deg > 0.f && bin_deg <= 10.f, "bin_deg", bin_deg, "in (0, 10]");
  check(pr, range_bin_m >= 0.02f && range_bin_m <= 0.5f, "range_bin_m", range_bin_m,
        "in [0.02, 0.5]");
  check(pr, max_range_m > 0.f && max_range_m <= 40.f, "max_range_m", max_range_m, "in (0, 40]");
  check(pr, sample_step >= 1 && sample_step <= 4, "sample_step", sample_step, "in [1, 4]");
  check(pr, body_min_height_m > 0.f && body_min_height_m < 1.f, "body_min_height_m",
        body_min_height_m, "in (0, 1)");
  check(pr, body_above_camera_m >= 0.f && body_above_camera_m <= 1.f, "body_above_camera_m",
        body_above_camera_m, "in [0, 1]");
  check(pr, head_below_camera_m > 0.f && head_below_camera_m <= 2.f, "head_below_camera_m",
        head_below_camera_m, "in (0, 2]");
  check(pr, head_free_below_m >= body_min_height_m && head_free_below_m <= 2.f, "head_free_below_m",
        head_free_below_m, "in [body_min_height_m, 2]");
  check(pr, head_min_depth_m >= 0.f && head_min_depth_m <= 1.f, "head_min_depth_m",
        head_min_depth_m, "in [0, 1]");
  check(pr, dropoff_depth_m > 0.f && dropoff_depth_m < 1.f, "dropoff_depth_m", dropoff_depth_m,
        "in (0, 1)");
  check(pr, ground_tol_m > 0.f && ground_tol_m < body_min_height_m, "ground_tol_m", ground_tol_m,
        "in (0, body_min_height_m)");
  check(pr, noise_sigmas >= 0.f && noise_sigmas <= 10.f, "noise_sigmas", noise_sigmas,
        "in [0, 10]");
  check(pr, depth_noise_a_m >= 0.f && depth_noise_a_m <= 1.f, "depth_noise_a_m", depth_noise_a_m,
        "in [0, 1]");
  check(pr, depth_noise_b_per_m >= 0.f && depth_noise_b_per_m <= 1.f, "depth_noise_b_per_m",
        depth_noise_b_per_m, "in [0, 1]");
  check(pr, min_points >= 1 && min_points <= 1000, "min_points", min_points, "in [1, 1000]");
  check(pr, min_points_at_1m >= 0.f && min_points_at_1m <= 10000.f, "min_points_at_1m",
        min_points_at_1m, "in [0, 10000]");
  check(pr, merge_gap_m >= 0.f && merge_gap_m <= 2.f, "merge_gap_m", merge_gap_m, "in [0, 2]");
  check(pr, min_coverage > 0.f && min_coverage <= 1.f, "min_coverage", min_coverage, "in (0, 1]");
  check(pr, min_body_fraction >= 0.f && min_body_fraction < 1.f, "min_body_fraction",
        min_body_fraction, "in [0, 1)");
  check(pr, max_unobserved_m >= 0.f && max_unobserved_m <= 2.f, "max_unobserved_m",
        max_unobserved_m, "in [0, 2]");
  check(pr, min_expected >= 1 && min_expected <= 10000, "min_expected", min_expected,
        "in [1, 10000]");
  check(pr, ground_end_gap_m >= 0.1f && ground_end_gap_m <= 5.f, "ground_end_gap_m",
        ground_end_gap_m, "in [0.1, 5]");
  check(pr, ground_end_max_coverage >= 0.f && ground_end_max_coverage < 1.f,
        "ground_end_max_coverage", ground_end_max_coverage, "in [0, 1)");
  check(pr, near_quantile >= 0.f && near_quantile <= 0.5f, "near_quantile", near_quantile,
        "in [0, 0.5]");
  check(pr, range_margin >= 0.f && range_margin < 1.f, "range_margin", range_margin, "in [0, 1)");
  check(pr, dropoff_merge_m >= 0.f && dropoff_merge_m <= 2.f, "dropoff_merge_m", dropoff_merge_m,
        "in [0, 2]");
  check(pr, track_gate_deg > 0.f && track_gate_deg <= 90.f, "track_gate_deg", track_gate_deg,
        "in (0, 90]");
  check(pr, track_gate_m > 0.f && track_gate_m <= 5.f, "track_gate_m", track_gate_m, "in (0, 5]");
  check(pr, memory_frames >= 0 && memory_frames <= 300, "memory_frames", memory_frames,
        "in [0, 300]");
  check(pr, blind_memory_frames >= 0 && blind_memory_frames <= 300, "blind_memory_frames",
        blind_memory_frames, "in [0, 300]");
  check(pr, blind_memory_min_seen >= 1 && blind_memory_min_seen <= 100, "blind_memory_min_seen",
        blind_memory_min_seen, "in [1, 100]");
  check(pr, walk_frames_per_m >= 1.f && walk_frames_per_m <= 300.f, "walk_frames_per_m",
        walk_frames_per_m, "in [1, 300]");
  check(pr, memory_seen_far_m >= 0.f && memory_seen_far_m <= 40.f, "memory_seen_far_m",
        memory_seen_far_m, "in [0, 40]");
  check(pr, memory_margin_m >= 0.f && memory_margin_m <= 5.f, "memory_margin_m", memory_margin_m,
        "in [0, 5]");
  check(pr, barrier_support_factor >= 1.f && barrier_support_factor <= 100.f,
        "barrier_support_factor", barrier_support_factor, "in [1, 100]");
  check(pr, cut_margin_m >= 0.f && cut_margin_m <= 1.f, "cut_margin_m", cut_margin_m, "in [0, 1]");
  check(pr, cut_face_min_m >= 0.f && cut_face_min_m <= 1.f, "cut_face_min_m", cut_face_min_m,
        "in [0, 1]");
  check(pr, cut_face_lean_m >= 0.f && cut_face_lean_m <= 0.2f, "cut_face_lean_m", cut_face_lean_m,
        "in [0, 0.2]");
  check(pr, cut_face_max_margin_m >= 0.f && cut_face_max_margin_m <= 1.f, "cut_face_max_margin_m",
        cut_face_max_margin_m, "in [0, 1]");
  check(pr, cut_recede_frames >= 0 && cut_recede_frames <= 300, "cut_recede_frames",
        cut_recede_frames, "in [0, 300]");
  check(pr, recede_clearance_m >= 0.f && recede_clearance_m <= 1.f, "recede_clearance_m",
        recede_clearance_m, "in [0, 1]");
  check(pr, edge_min_points >= 0 && edge_min_points <= min_points, "edge_min_points",
        edge_min_points, "in [0, min_points]");
  check(pr, edge_spill_samples >= 0.f && edge_spill_samples <= 4.f, "edge_spill_samples",
        edge_spill_samples, "in [0, 4]");
  check(pr, edge_doubt_samples >= 0.f && edge_doubt_samples <= 16.f, "edge_doubt_samples",
        edge_doubt_samples, "in [0, 16]");
  check(pr, moved_memory_frames >= 0 && moved_memory_frames <= 300, "moved_memory_frames",
        moved_memory_frames, "in [0, 300]");
  check(pr, moved_drift_m >= 0.f && moved_drift_m <= 0.1f, "moved_drift_m", moved_drift_m,
        "in [0, 0.1]");
  check(pr, fused_sensor_block_px >= 4 && fused_sensor_block_px <= 64, "fused_sensor_block_px",
        fused_sensor_block_px, "in [4, 64]");
  check(pr, fused_min_sensor_fraction >= 0.f && fused_min_sensor_fraction < 1.f,
        "fused_min_sensor_fraction", fused_min_sensor_fraction, "in [0, 1)");
  check(pr, fused_weak_support_factor >= 1.f && fused_weak_support_factor <= 100.f,
        "fused_weak_support_factor", fused_weak_support_factor, "in [1, 100]");
  check(pr, head_unseen_max_fraction > 0.f && head_unseen_max_fraction <= 1.f,
        "head_unseen_max_fraction", head_unseen_max_fraction, "in (0, 1]");
  check(pr, barrier_max_bottom_m >= 0.f && barrier_max_bottom_m <= 3.f, "barrier_max_bottom_m",
        barrier_max_bottom_m, "in [0, 3]");
  check(pr, plane_max_rms_m > 0.f && plane_max_rms_m <= 0.2f, "plane_max_rms_m", plane_max_rms_m,
        "in (0, 0.2]");
  return pr;
}

ObstacleDetector::ObstacleDetector(Params params) : params_(std::move(params)) {
  throw_if_problems("obstacle detector parameters", params_.validate());
}

namespace {

// Frames a body that went below the view is remembered: blind_memory_frames, or the frames a
// walker going straight on takes to carry its inner edge out of the scan's bearings (it passes
// beside the wearer outside every bin; hazard_stairs: the waste bin leaves through the right edge
// of the view at 1.04 m and held the two outer bins unknown for 45 frames while the stage's edge
// behind it was in view). Bearing θ = atan(x / y) with x fixed and y falling reaches the edge E
// after y - |x| / tan E = d sin(E - |θ|) / sin E metres.
int blind_frames(const ObstacleDetector::Params& P, const CameraIntrinsics& K,
                 const ObstacleDetector::Track& t) {
  const Obstacle& o = t.last;
  const BearingRange br = nominal_bearings(K.fx, K.cx, K.width);
  const int nb = std::min(ObstacleDetector::kMaxBins,
                          static_cast<int>(std::ceil((br.to_deg - br.from_deg) / P.bin_deg)));
  const float right = br.from_deg + static_cast<float>(nb) * P.bin_deg;  // outer edge of the scan
  const bool on_right = o.bearing_deg >= 0.f;
  const float inner = on_right ? o.from_deg : -o.to_deg;  // |bearing| of its edge nearest ahead
  const float edge = on_right ? right : -br.from_deg;
  if (!(inner > 0.f) || !(edge > inner) || edge >= 89.f) return P.blind_memory_frames;
  // Its farthest part seen, at its inner edge's bearing: the last of it to leave (an object long
  // in the walking direction, a cabinet along the wall, stays in the outer bins until its far end
  // has passed: hazard_room, 14 frames from its near corner, the truth had it there 16 frames on).
  const float walk = std::max(0.f, std::max(o.distance_m, t.far_m)) *
                     std::sin((edge - inner) / kRadToDeg) / std::sin(edge / kRadToDeg);
  const float frames = std::ceil(walk * P.walk_frames_per_m);
  return frames >= static_cast<float>(P.blind_memory_frames) ? P.blind_memory_frames
                                                             : static_cast<int>(frames);
}

// Shifts a per-bin memory by s bins (a right turn moves what was in bin b + s into bin b); bins
// turned in from outside the scan get `none`.
template <class T>
void shift_bins(std::vector<T>& v, int s, T none) {
  const int nb = static_cast<int>(v.size());
  auto at = [](int b) { return static_cast<std::size_t>(b); };
  if (s > 0) {
    for (int b = 0; b < nb; ++b) v[at(b)] = b + s < nb ? v[at(b + s)] : none;
  } else if (s < 0) {
    for (int b = nb - 1; b >= 0; --b) v[at(b)] = b + s >= 0 ? v[at(b + s)] : none;
  }
}

// The per-bin memories (drop-off edges, nearest bodies): one frame older, turned with the heading;
// the edges' walked distance grows by this frame's step towards each bin's bearing (from_deg: the
// scan's first bin edge).
void age_edges(const ObstacleDetector::Params& P, const ObstacleDetector::Input& in, int nb,
               float from_deg, ObstacleDetector::State& st) {
  const std::size_t n = static_cast<std::size_t>(nb);
  if (st.edge_seen_m.size() != n || st.edge_walked_m.size() != n || st.body_seen_m.size() != n) {
    st.edge_seen_m.assign(n, kInf);
    st.edge_age.assign(n, 0);
    st.edge_walked_m.assign(n, 0.f);
    st.body_seen_m.assign(n, kInf);
    st.body_seen_clear_m.assign(n, kInf);
    st.body_seen_age.assign(n, kNeverAge);
    st.body_recede_age.assign(n, kNeverAge);
    st.body_below_m.assign(n, kInf);
    st.body_below_left.assign(n, 0);
    st.yaw_residual_deg = 0.f;
  }
  st.yaw_residual_deg += std::isfinite(in.yaw_change_deg) ? in.yaw_change_deg : 0.f;
  const int s = static_cast<int>(std::lround(st.yaw_residual_deg / P.bin_deg));
  st.yaw_residual_deg -= static_cast<float>(s) * P.bin_deg;
  shift_bins(st.edge_seen_m, s, kInf);
  shift_bins(st.edge_age, s, std::int32_t{0});
  shift_bins(st.edge_walked_m, s, 0.f);
  shift_bins(st.body_seen_m, s, kInf);
  shift_bins(st.body_seen_clear_m, s, kInf);
  shift_bins(st.body_seen_age, s, kNeverAge);
  shift_bins(st.body_recede_age, s, kNeverAge);
  shift_bins(st.body_below_m, s, kInf);
  shift_bins(st.body_below_left, s, std::int32_t{0});
  for (std::int32_t& a : st.edge_age) a = a < kNeverAge ? a + 1 : a;
  // Walked towards the bin's bearing: the known step's component along it (never less than 0: an
  // edge stepped back from is reported where it was) plus the drift allowance, else the pace.
  const bool moved = in.motion != nullptr && in.motion->known;
  const float tx = moved ? in.motion->translation_m.x() : 0.f;
  const float ty = moved ? in.motion->translation_m.y() : 0.f;
  for (int b = 0; b < nb; ++b) {
    float step = 1.f / P.walk_frames_per_m;
    if (moved) {
      const float a = (from_deg + (static_cast<float>(b) + 0.5f) * P.bin_deg) / kRadToDeg;
      step = std::max(0.f, tx * std::sin(a) + ty * std::cos(a)) + P.moved_drift_m;
    }
    st.edge_walked_m[static_cast<std::size_t>(b)] += step;
  }
  for (std::int32_t& a : st.body_seen_age) a = a < kNeverAge ? a + 1 : a;
  for (std::int32_t& a : st.body_recede_age) a = a < kNeverAge ? a + 1 : a;
  for (std::int32_t& a : st.body_below_left) a = a > 0 ? a - 1 : 0;
}

// The moved memory (Params::moved_memory_frames) into this frame's ground coordinates: a point of
// the previous frame lies at Rz(psi) p - t in this one (DepthOdometry: p_prev = Rz(-psi) (p + t),
// psi turned right, t the camera's step in this frame's axes). Without a known motion it is
// forgotten: nothing can say where it went.
void move_remembered(const ObstacleDetector::Params& P, const ObstacleDetector::Input& in,
                     ObstacleDetector::State& st) {
  auto& mem = st.remembered;
  if (mem.capacity() < static_cast<std::size_t>(ObstacleDetector::kMaxRemembered))
    mem.reserve(ObstacleDetector::kMaxRemembered);
  if (in.motion == nullptr || !in.motion->known || P.moved_memory_frames == 0) {
    mem.clear();
    st.moved_frames = 0;
    return;
  }
  ++st.moved_frames;
  const float psi = in.motion->yaw_change_deg / kRadToDeg;
  const float c = std::cos(psi), s = std::sin(psi);
  const float tx = in.motion->translation_m.x(), ty = in.motion->translation_m.y();
  auto move = [&](float& x, float& y) {
    const float nx = c * x - s * y - tx, ny = s * x + c * y - ty;
    x = nx;
    y = ny;
  };
  std::size_t n = 0;
  for (ObstacleDetector::Remembered m : mem) {
    if (++m.age > P.moved_memory_frames) continue;
    move(m.x0, m.y0);
    move(m.x1, m.y1);
    if (m.y0 <= 0.f && m.y1 <= 0.f) continue;  // passed
    mem[n++] = m;
  }
  mem.resize(n);
}

// Ages every track by one frame and keeps only those the memorising rule keeps
// (no measurement matched them this frame). Bearings turn with the heading (IMU
// yaw).
void age_tracks(const ObstacleDetector::Params& P, const ObstacleDetector::Input& in,
                ObstacleDetector::State& st) {
  auto& tr = st.tracks;
  for (std::size_t i = 0; i < tr.size();) {
    ObstacleDetector::Track& t = tr[i];
    if (!t.matched) {
      const float blind = t.last.kind == HazardKind::Dropoff
                              ? (in.limits.known ? in.limits.d1_m : 0.f)
                              : in.sensor_min_range_m;
      const bool keep = P.memory_frames > 0 && t.seen_far &&
                        t.last.distance_m <= blind + P.memory_margin_m &&
                        t.last.age_frames < P.memory_frames;
      // A low standing body that went below the lower edge of the view: the range at which the
      // view's edge passes above its top is d1 (of its bearing) x (1 - top / h).
      bool below = t.below_view;
      if (!keep && !below && t.last.kind == HazardKind::Body && in.limits.known && in.plane &&
          t.last.age_frames == 0 && t.seen_frames >= P.blind_memory_min_seen) {
        const float h = in.plane->height_of(Eigen::Vector3f(0.f, 0.f, in.camera_height_m));
        const float d1_b = EncodableSpace::ground_near_m(
            in.K, {in.sensor_min_range_m, std::max(in.limits.d2_m, in.sensor_min_range_m + 0.01f)},
            in.R_world_camera, h, t.last.bearing_deg);
        const float d1 = d1_b < kInf ? d1_b : in.limits.d1_m;
        const float r_view = d1 * (1.f - std::max(0.f, t.last.top_m) / std::max(h, 0.1f));
        below = t.last.top_m < h && t.last.distance_m <= r_view + P.memory_margin_m;
        if (below) t.below_frames = blind_frames(P, in.K, t);
      }
      const bool keep_below = below && t.last.age_frames < t.below_frames;
      if (!keep && !keep_below) {
        tr[i] = tr.back();
        tr.pop_back();
        continue;
      }
      t.below_view = !keep;
      ++t.last.age_frames;
      if (keep) t.last.distance_m = std::min(t.last.distance_m, blind);
    } else {
      t.below_view = false;
    }
    ++i;
  }
}

}  // namespace

namespace {

constexpr int kMaxObstacles = ObstacleDetector::kMaxObstacles;

// The input checks (a frame already judged unusable may come without a cloud: it is not read then).
void check_input(const ObstacleDetector::Params& P, const ObstacleDetector::Input& in) {
  const CameraIntrinsics& K = in.K;
  const bool judged = in.status == Status::Ok;
  if (judged && P.use_planes && in.planes) {
    const int s = in.planes_step;
    const cv::Mat& lab = in.planes->labels;
    const bool step_ok = s >= 1 && s <= 8;
    if (!step_ok || (!lab.empty() && (lab.type() != CV_8UC1 || lab.rows != (K.height + s - 1) / s ||
                                      lab.cols != (K.width + s - 1) / s))) {
      std::ostringstream os;
      os << "ObstacleDetector: plane label grid is " << lab.cols << "x" << lab.rows << " type "
         << lab.type() << " with planes_step " << s << ", expected CV_8UC1 "
         << (step_ok ? (K.width + s - 1) / s : 0) << "x" << (step_ok ? (K.height + s - 1) / s : 0)
         << " (planes_step in [1, 8], the segmenter's sample_step on the " << K.width << "x"
         << K.height << " cloud)";
      throw InputError(os.str());
    }
  }
  if (judged &&
      (in.cloud.type() != CV_32FC3 || in.cloud.cols != K.width || in.cloud.rows != K.height)) {
    std::ostringstream os;
    os << "ObstacleDetector: cloud is " << in.cloud.cols << "x" << in.cloud.rows << " type "
       << in.cloud.type() << ", expected " << K.width << "x" << K.height << " CV_32FC3";
    throw InputError(os.str());
  }
  if (judged && in.source &&
      (in.source->type() != CV_8UC1 || in.source->size() != in.cloud.size())) {
    std::ostringstream os;
    os << "ObstacleDetector: depth source map is " << in.source->cols << "x" << in.source->rows
       << " type " << in.source->type() << ", expected " << K.width << "x" << K.height
       << " CV_8UC1";
    throw InputError(os.str());
  }
}

// One judged frame of the detector: its constants (from the ground plane, the limits and the
// intrinsics) and the steps of operator() over the workspace.
class Frame {
 public:
  using Cell = ObstacleCell;
  Frame(const ObstacleDetector::Params& P, const ObstacleDetector::Input& in,
        ObstacleDetector::Workspace::Buffers& ws, ObstacleDetector::State& st,
        ObstacleDetector::Result& out, int nb, int nk, float from_deg);

  void build_thresholds();
  void sensor_blocks();
  int fused_check(int u, int v, float zc) const;
  int sample_cloud();
  void expected_returns();
  void flag_cells(int b);
  void widen_edges();
  void find_falls(bool widen);
  void judge_bin(int b);
  void hold_below();
  void recall_moved();
  void find_objects();
  void fold_planes();
  void find_dropoffs();
  void track();
  void remember();
  void write_barrier();

 private:
  int cell_of(float x, float y, float* range, float* frac = nullptr) const {
    const float r = std::sqrt(x * x + y * y);
    *range = r;
    const float fb = (atan2_deg(x, y) - from_deg) * inv_bin;
    if (!(fb >= 0.f) || fb >= static_cast<float>(nb)) return -1;
    if (frac != nullptr) *frac = fb - std::floor(fb);
    const int k = static_cast<int>(r * inv_dr);
    if (k >= nk) return -1;
    return static_cast<int>(fb) * nk + k;
  }
  float thr(int s, int k, int which) const {
    return ws.thr[static_cast<std::size_t>((s * nk + k) * kThrN + which)];
  }
  bool add_point(Cell* col, float* face, int k, float hgt, float r, float u, const float* t,
                 int bottom_rows, bool weak) const;
  void nearest_body(int b, float& body, float& head, int& k_body) const;
  float lateral_spill(int b) const;
  float edge_body(int b, int side, float frac) const;
  float edge_margin(float r, int src) const;
  bool edge_doubt(int b, float body_report, float before) const;
  bool body_cut(int b, float body, float d1_b) const;
  float cut_face(int b, float body) const;
  bool body_receded(int b, float body, float clearance, float d1_b);
  float body_clearance(int b, float body, float d1_b) const;
  void dropoff(int b, int k_body, float& drop, float& drop_bottom, bool& edge_unseen) const;
  bool judged_free(int b, float drop, float d1_b) const;
  void flag_barrier(int b, float drop);
  void band_ray(int b, float x, float y, float s_hi, bool seen);
  bool head_band_unseen(int b, float report) const;
  bool classify_planes();
  template <class F>
  void for_plane_samples(F&& visit) const;
  bool free_below(int b, int k, float hgt) const;
  void plane_objects(int n_hist);

  const ObstacleDetector::Params& P;
  const ObstacleDetector::Input& in;
  ObstacleDetector::Workspace::Buffers& ws;
  ObstacleDetector::State& st;
  ObstacleDetector::Result& out;
  const CameraIntrinsics& K;
  const int nb, nk;
  const float from_deg;
  bool widen_falls = false;
  const Plane& pl;
  const Eigen::Vector3f c;
  const Eigen::Matrix3f& R;
  float c_height, d1, d2, d2_expect, dr, inv_dr, inv_bin, body_top, head_bottom;
  float spill_frac = 0.f;  // edge_spill_samples as a fraction of a bin (0: off)
  float doubt_frac = 0.f;  // edge_doubt_samples as a fraction of a bin (0: off)
  Eigen::Vector3f nR0;
  float plane_c, ifx, ify, cx, cy;
  int step, k_d2, gap_bins, nbu = 0, nbv = 0;
  bool check_fused = false;
  bool check_band = false;  // head_unseen_max_fraction applies (passive stereo depth)
  std::size_t ncells;
};

Frame::Frame(const ObstacleDetector::Params& P_, const ObstacleDetector::Input& in_,
             ObstacleDetector::Workspace::Buffers& ws_, ObstacleDetector::State& st_,
             ObstacleDetector::Result& out_, int nb_, int nk_, float from_deg_)
    : P(P_),
      in(in_),
      ws(ws_),
      st(st_),
      out(out_),
      K(in_.K),
      nb(nb_),
      nk(nk_),
      from_deg(from_deg_),
      pl(*in_.plane),
      c(0.f, 0.f, in_.camera_height_m),
      R(in_.R_world_camera) {
  c_height = pl.height_of(c);  // camera height above the plane
  d1 = in.limits.d1_m;
  d2 = std::min(in.limits.d2_m, P.max_range_m);
  // A ground point beyond (1 - range_margin) x the depth range may fall outside it with noise or a
  // slightly lower surface: its missing return is no evidence.
  d2_expect = in.limits.d2_m * (1.f - P.range_margin);
  dr = P.range_bin_m;
  inv_dr = 1.f / dr;
  inv_bin = 1.f / P.bin_deg;
  // Sensor depth only, like the edge hysteresis: stereo noise beside an object is as often a
  // mismatch as its edge.
  if (in.kind == HazardSource::Depth && in.K.fx > 0.0)
    spill_frac = P.edge_spill_samples * static_cast<float>(P.sample_step) /
                 static_cast<float>(in.K.fx) * kRadToDeg * inv_bin;
  // Stereo depth: an edge's place is as uncertain as the matcher's support. Not on fused depth,
  // where the sensor's points place most edges (hazard_stairs dual: body within 0.98 -> 0.90).
  if (in.kind == HazardSource::Stereo && in.K.fx > 0.0)
    doubt_frac = std::min(0.5f, P.edge_doubt_samples * static_cast<float>(P.sample_step) /
                                    static_cast<float>(in.K.fx) * kRadToDeg * inv_bin);
  body_top = c_height + P.body_above_camera_m;
  head_bottom = c_height - P.head_below_camera_m;
  // Ray of a pixel without depth: R * ((u - cx) / fx, (v - cy) / fy, 1) (undistorted model; the
  // stage needs the cell, 0.1 m x 2 deg, not sub-pixel rays).
  nR0 = R.transpose() * pl.n;    // n . (R e_i)
  plane_c = pl.n.dot(c) + pl.d;  // height of the camera centre above the plane
  ifx = static_cast<float>(1.0 / K.fx);
  ify = static_cast<float>(1.0 / K.fy);
  cx = static_cast<float>(K.cx);
  cy = static_cast<float>(K.cy);
  step = P.sample_step;
  k_d2 = std::min(nk, static_cast<int>(std::ceil(d2 * inv_dr)));
  gap_bins = static_cast<int>(std::ceil(P.merge_gap_m * inv_dr - 1e-4f));
  ncells = static_cast<std::size_t>(nb * nk);
}

// Per range bin and depth source: thresholds widened by the height noise, and the support.
void Frame::build_thresholds() {
  ws.thr.resize(static_cast<std::size_t>(2 * nk * kThrN));
  const float step_scale = 4.f / static_cast<float>(P.sample_step * P.sample_step);
  for (int s = 0; s < 2; ++s) {
    for (int k = 0; k < nk; ++k) {
      const float r = (static_cast<float>(k) + 0.5f) * dr;
      const float slant = std::sqrt(r * r + c_height * c_height);
      float sigma_z = P.depth_noise_a_m + P.depth_noise_b_per_m * slant * slant;
      if (s == 1 && in.stereo_fB > 0.f) sigma_z = slant * slant * in.stereo_sigma_px / in.stereo_fB;
      const float sigma_h = P.noise_sigmas * sigma_z * std::max(c_height, 0.1f) / slant;
      float* t = &ws.thr[static_cast<std::size_t>((s * nk + k) * kThrN)];
      t[kThrBody] = std::max(P.body_min_height_m, sigma_h);
      t[kThrGround] = std::max(P.ground_tol_m, sigma_h);
      t[kThrBelow] = std::max(P.dropoff_depth_m, sigma_h);
      t[kThrSigmaZ] = sigma_z;
      t[kThrSupport] = std::max(static_cast<float>(P.min_points),
                                P.min_points_at_1m * step_scale / std::max(r, 0.3f));
    }
  }
}

// A measured point of height hgt at range r into its cell (thresholds t). True for a ground point:
// it is (within a few cm) where its own ray meets the plane, so it is counted there as an expected
// and measured return, without a second bearing and range (most samples are ground).
bool Frame::add_point(Cell* col, float* face, int k, float hgt, float r, float u, const float* t,
                      int bottom_rows, bool weak) const {
  Cell& cl = col[k];
  if (hgt >= t[kThrBody] && hgt <= body_top) {
    if (!weak) {
      // The face profile: insert r into the slice's kFaceRanks nearest (ascending).
      float* fr =
          face + std::min(kFaceSlices - 1, static_cast<int>(hgt * (1.f / kFaceSlice))) * kFaceRanks;
      if (r < fr[kFaceRanks - 1]) {
        int j = kFaceRanks - 1;
        for (; j > 0 && fr[j - 1] > r; --j) fr[j] = fr[j - 1];
        fr[j] = r;
      }
    }
    cl.n_cut += bottom_rows;
    cl.n_weak += weak;
    cl.n_weak_low += weak && hgt < P.head_free_below_m;
    if (cl.n_body++ == 0) {
      cl.r_body = r;
      cl.z_body_min = cl.z_body_max = hgt;
      cl.z_upper_min = kInf;
      cl.u_body_lo = cl.u_body_hi = u;
    } else {
      cl.r_body = std::min(cl.r_body, r);
      cl.z_body_min = std::min(cl.z_body_min, hgt);
      cl.z_body_max = std::max(cl.z_body_max, hgt);
      cl.u_body_lo = std::min(cl.u_body_lo, u);
      cl.u_body_hi = std::max(cl.u_body_hi, u);
    }
    if (hgt >= P.head_free_below_m) {
      cl.z_upper_min = std::min(cl.z_upper_min, hgt);
    } else {
      ++cl.n_low;
    }
    if (hgt >= head_bottom) {
      if (cl.n_head++ == 0) {
        cl.r_head_min = cl.r_head_max = r;
      } else {
        cl.r_head_min = std::min(cl.r_head_min, r);
        cl.r_head_max = std::max(cl.r_head_max, r);
      }
    }
  } else if (std::fabs(hgt) <= t[kThrGround]) {
    cl.r_ground_max = cl.n_ground++ == 0 ? r : std::max(cl.r_ground_max, r);
    ++cl.n_exp;
    ++cl.n_meas;
    return true;
  } else if (hgt < -t[kThrBelow]) {
    // Its ray passed the plane's level at r h / (h - hgt): the ground the wearer stands on is
    // missing there, so the fall's edge on this bearing is at most that far. Counted in that
    // cell: the point itself lies farther out (a hole 0.9 m deep seen from 1.55 m puts it at
    // 1.6 x that range), behind what stands beyond the edge and away from the fall of the next
    // bin, whose edge is at the same range (hazard_stairs: the hatch's corners were missed).
    const float r0 = r * c_height / (c_height - hgt);
    Cell& c0 = col[std::min(k, static_cast<int>(r0 * inv_dr))];
    if (c0.n_below++ == 0) {
      c0.r_below_min = r0;
      c0.z_below_min = hgt;
    } else {
      c0.r_below_min = std::min(c0.r_below_min, r0);
      c0.z_below_min = std::min(c0.z_below_min, hgt);
    }
  }
  return false;
}

// Fused depth: per block of fused_sensor_block_px, the samples (any or no depth) and those with
// sensor depth; a stereo point is judged against the 3 x 3 blocks around it (contradicted()).
void Frame::sensor_blocks() {
  check_fused = in.kind == HazardSource::Fused && in.sensor_max_range_m > 0.f && in.source &&
                in.stereo_fB > 0.f;
  if (!check_fused) return;
  const int bp = P.fused_sensor_block_px;
  nbu = (K.width + bp - 1) / bp;
  nbv = (K.height + bp - 1) / bp;
  ws.blocks.resize(static_cast<std::size_t>(2 * nbu * nbv));
  std::fill(ws.blocks.begin(), ws.blocks.end(), 0);
  const std::uint8_t kSensorSrc = static_cast<std::uint8_t>(DepthSource::Sensor);
  for (int v = 0; v < K.height; v += step) {
    const std::uint8_t* srow = in.source->ptr<std::uint8_t>(v);
    std::int32_t* brow = &ws.blocks[static_cast<std::size_t>(2 * (v / bp) * nbu)];
    for (int u = 0; u < K.width; u += step) {
      std::int32_t* bl = brow + 2 * (u / bp);
      ++bl[0];
      bl[1] += srow[u] == kSensorSrc;
    }
  }
}

// A stereo point of camera depth zc at (u, v) against the depth sensor: 0 with sensor depth
// around it (a hole the stereo fills), else 2 (contradicted) when nearer than the sensor's far
// limit by 3 stereo sigmas -- within its range the sensor's holes on a surface it sees are small,
// a region without any sensor return has nothing in range -- and 1 (unvouched) beyond it.
int Frame::fused_check(int u, int v, float zc) const {
  const int bp = P.fused_sensor_block_px;
  const int bu = u / bp, bv = v / bp;
  std::int32_t all = 0, sensor = 0;
  for (int j = std::max(0, bv - 1); j <= std::min(nbv - 1, bv + 1); ++j) {
    for (int i = std::max(0, bu - 1); i <= std::min(nbu - 1, bu + 1); ++i) {
      const std::int32_t* bl = &ws.blocks[static_cast<std::size_t>(2 * (j * nbu + i))];
      all += bl[0];
      sensor += bl[1];
    }
  }
  if (static_cast<float>(sensor) >= P.fused_min_sensor_fraction * static_cast<float>(all)) return 0;
  const float sigma = zc * zc * in.stereo_sigma_px / in.stereo_fB;
  return zc + 3.f * sigma < in.sensor_max_range_m ? 2 : 1;
}

// The sample grid (every step-th pixel): measured points into their cells and the depth reach
// histogram, their ray's ground hit as an expected and measured return; pixels without depth
// remember the cell and depth of their ground point (expected_returns). Returns the measured
// samples.
int Frame::sample_cloud() {
  check_band =
      in.kind == HazardSource::Stereo && in.stereo_passive && P.head_unseen_max_fraction < 1.f;
  if (check_band) {
    const std::size_t nband = static_cast<std::size_t>(nb * (nk + 1));
    ws.band_seen.resize(nband);
    ws.band_unseen.resize(nband);
    std::fill(ws.band_seen.begin(), ws.band_seen.end(), 0);
    std::fill(ws.band_unseen.begin(), ws.band_unseen.end(), 0);
  }
  if (ws.cells.size() != ncells) ws.cells.resize(ncells);
  std::fill(ws.cells.begin(), ws.cells.end(), Cell{});
  ws.face.resize(static_cast<std::size_t>(nb * kFaceSlices * kFaceRanks));
  std::fill(ws.face.begin(), ws.face.end(), kInf);
  const int su = (K.width + step - 1) / step, sv = (K.height + step - 1) / step;
  ws.sample_cell.resize(static_cast<std::size_t>(su * sv));
  const std::uint8_t kFilled = static_cast<std::uint8_t>(DepthSource::Filled);
  const std::uint8_t kNoneSrc = static_cast<std::uint8_t>(DepthSource::None);
  const std::uint8_t kStereoSrc = static_cast<std::uint8_t>(DepthSource::Stereo);
  int valid = 0;
  std::int32_t* sc = ws.sample_cell.data();
  ws.sample_t.resize(ws.sample_cell.size());
  float* stp = ws.sample_t.data();
  ws.reach_hist.resize(kReachBins);
  std::fill(ws.reach_hist.begin(), ws.reach_hist.end(), 0);
  const Eigen::Vector3f axis = R.col(2);  // optical axis in the world
  for (int v = 0; v < K.height; v += step) {
    const cv::Vec3f* row = in.cloud.ptr<cv::Vec3f>(v);
    const std::uint8_t* srow = in.source ? in.source->ptr<std::uint8_t>(v) : nullptr;
    const float yn = (static_cast<float>(v) - cy) * ify;
    // The two lowest sample rows: a body seen there is cut by the image's lower edge and may
    // reach nearer than it is seen.
    const int bottom_rows = v + 2 * step >= K.height ? 1 : 0;
    // The head band (passive stereo) is judged on every second sample in u and v: a quarter of
    // the rays give its coverage, and its cost (a division per ray) stays within the budget.
    const bool band_row = check_band && (v / step) % 2 == 0;
    for (int u = 0; u < K.width; u += step, ++sc, ++stp) {
      const bool band = band_row && (u / step) % 2 == 0;
      const cv::Vec3f& p = row[u];
      const std::uint8_t src = srow ? srow[u] : static_cast<std::uint8_t>(DepthSource::Sensor);
      *sc = -1;
      *stp = -1.f;
      const bool measured = std::isfinite(p[0]) && src != kFilled && src != kNoneSrc;
      const float zc =
          measured ? axis.x() * p[0] + axis.y() * p[1] + axis.z() * (p[2] - c.z()) : 0.f;
      const int fused = check_fused && measured && src == kStereoSrc ? fused_check(u, v, zc) : 0;
      if (measured && fused != 2) {
        ++valid;
        {
          const int hb = std::min(kReachBins - 1, std::max(0, static_cast<int>(zc * kReachInvBin)));
          ++ws.reach_hist[static_cast<std::size_t>(hb)];
        }
        float r, u_frac = 0.f;
        const int ci = cell_of(p[0], p[1], &r, &u_frac);
        *sc = ci;
        if (band) {
          // In the head band up to the point, or to where its ray (straight from the camera at
          // c_height) leaves the band.
          const float hgt = pl.n.x() * p[0] + pl.n.y() * p[1] + pl.n.z() * p[2] + pl.d;
          const float edge = hgt > body_top ? body_top : hgt < head_bottom ? head_bottom : hgt;
          const float s_hi = edge == hgt ? r : r * (edge - c_height) / (hgt - c_height);
          band_ray(ci >= 0 ? ci / nk : -1, p[0], p[1], s_hi, true);
        }
        if (ci >= 0) {
          const int k = ci % nk;
          const float* t =
              &ws.thr[static_cast<std::size_t>(((src == kStereoSrc) * nk + k) * kThrN)];
          const float hgt = pl.n.x() * p[0] + pl.n.y() * p[1] + pl.n.z() * p[2] + pl.d;
          if (add_point(&ws.cells[static_cast<std::size_t>(ci - k)],
                        &ws.face[static_cast<std::size_t>((ci / nk) * kFaceSlices * kFaceRanks)], k,
                        hgt, r, u_frac, t, bottom_rows, fused == 1))
            continue;
        }
        // Where its ray meets the ground plane: a return was expected there, and came.
        const float dx = p[0], dy = p[1], dz = p[2] - c.z();
        const float den = pl.n.x() * dx + pl.n.y() * dy + pl.n.z() * dz;
        if (den < 0.f) {
          const float tt = -plane_c / den;
          float rh;
          const int hi = cell_of(tt * dx, tt * dy, &rh);
          if (hi >= 0) {
            ++ws.cells[static_cast<std::size_t>(hi)].n_exp;
            ++ws.cells[static_cast<std::size_t>(hi)].n_meas;
          }
        }
      } else {
        const float xn = (static_cast<float>(u) - cx) * ifx;
        const float den = nR0.x() * xn + nR0.y() * yn + nR0.z();
        float wx = 0.f, wy = 0.f;  // the ray per unit camera depth, horizontal
        if (band) {
          wx = R(0, 0) * xn + R(0, 1) * yn + R(0, 2);
          wy = R(1, 0) * xn + R(1, 1) * yn + R(1, 2);
        }
        if (den < 0.f) {
          const float tt = -plane_c / den;  // camera depth of the ground point (ray z = 1)
          if (tt <= d2_expect) {
            const float gx = tt * (R(0, 0) * xn + R(0, 1) * yn + R(0, 2));
            const float gy = tt * (R(1, 0) * xn + R(1, 1) * yn + R(1, 2));
            float rh;
            *sc = cell_of(gx, gy, &rh);
            *stp = tt;  // counted as expected once the frame's depth reach is known
          }
        }
        if (band) {
          // Without a return: in the head band (height plane_c + den t at camera depth t) until
          // it leaves the band, or to d2.
          const float rho = std::sqrt(wx * wx + wy * wy);
          const float t_hi = den > 0.f   ? (body_top - plane_c) / den
                             : den < 0.f ? (head_bottom - plane_c) / den
                                         : kInf;
          band_ray(*sc >= 0 ? *sc / nk : -1, wx, wy, t_hi * rho, false);
        }
      }
    }
  }
  return valid;
}

// Passive stereo depth (head_unseen_max_fraction): the ray of a sample in bin b (-1: from its
// horizontal bearing (x, y)) is in the head band (head_bottom to body_top; the camera is inside it)
// from the sensor's nearest range to s_hi (where it leaves the band, returned or reached d2: the
// caller's). That stretch of its bin is counted as seen or unseen (difference arrays: +1 where it
// starts, -1 where it ends).
void Frame::band_ray(int b, float x, float y, float s_hi, bool seen) {
  if (b < 0) {
    const float fb = (atan2_deg(x, y) - from_deg) * inv_bin;
    if (!(fb >= 0.f) || fb >= static_cast<float>(nb)) return;
    b = static_cast<int>(fb);
  }
  const int k_lo = static_cast<int>(in.sensor_min_range_m * inv_dr);
  const int k_hi = std::min(nk, static_cast<int>(std::min(s_hi, d2) * inv_dr));
  if (k_hi <= k_lo) return;
  std::int32_t* d =
      (seen ? ws.band_seen : ws.band_unseen).data() + static_cast<std::size_t>(b * (nk + 1));
  ++d[k_lo];
  --d[k_hi];
}

// Passive stereo depth: whether a range cell of bin b nearer than report by more than two cells has
// its head band unseen: at least min_expected rays crossing it there returned no measured depth,
// more than head_unseen_max_fraction of all that cross it. A matcher on a passive pair returns
// nothing on a thin, weakly textured object at head height (a branch, a sign's edge) or on what
// lies behind it, while the ground below vouches for the bin: what it reports then stands behind
// that object. (An active pair's dots texture every surface in its range: there, as with a depth
// sensor, no return means nothing in range.)
bool Frame::head_band_unseen(int b, float report) const {
  const std::int32_t* sd = &ws.band_seen[static_cast<std::size_t>(b * (nk + 1))];
  const std::int32_t* ud = &ws.band_unseen[static_cast<std::size_t>(b * (nk + 1))];
  const int k_end = std::min(nk, static_cast<int>((report - 2.f * dr) * inv_dr));
  std::int32_t seen = 0, unseen = 0;
  for (int k = 0; k < k_end; ++k) {
    seen += sd[k];
    unseen += ud[k];
    if (unseen >= P.min_expected &&
        static_cast<float>(unseen) > P.head_unseen_max_fraction * static_cast<float>(seen + unseen))
      return true;
  }
  return false;
}

// The frame's depth reach: the camera depth that kReachSamples measured samples reach or exceed
// (a sensor's real reach falls short of its nominal range on dark or far surfaces, and a
// simulator's may differ from the calibration's). A missing return is expected only within it.
void Frame::expected_returns() {
  int acc = 0, bin = kReachBins - 1;
  for (; bin > 0; --bin) {
    acc += ws.reach_hist[static_cast<std::size_t>(bin)];
    if (acc >= kReachSamples) break;
  }
  out.depth_reach_m = static_cast<float>(bin) / kReachInvBin;
  const float limit = std::min(d2_expect, out.depth_reach_m * (1.f - P.range_margin));
  const std::int32_t* c2 = ws.sample_cell.data();
  const float* t2 = ws.sample_t.data();
  for (std::size_t i = 0; i < ws.sample_t.size(); ++i)
    if (t2[i] > 0.f && t2[i] <= limit && c2[i] >= 0)
      ++ws.cells[static_cast<std::size_t>(c2[i])].n_exp;
}

// Bin b's cells: occupied, head candidates, overhangs.
void Frame::flag_cells(int b) {
  const Cell* col = &ws.cells[static_cast<std::size_t>(b * nk)];
  std::uint8_t* fl = &ws.flags[static_cast<std::size_t>(b * nk)];
  for (int k = 0; k < k_d2; ++k) {
    const float support = ws.thr[static_cast<std::size_t>(k * kThrN + kThrSupport)];
    const Cell& cl = col[k];
    // Unvouched stereo points (fused depth, where the sensor returned nothing around them, beyond
    // its range) count 1 / fused_weak_support_factor: a real surface there fills its cells, a
    // patch of mismatches does not (hazard_stairs dual: 10-20 points a cell at 3.6-3.9 m above
    // the stairwell, where a 0.3 m-tall obstacle puts ~180).
    const float wk = 1.f - 1.f / P.fused_weak_support_factor;
    const float low = static_cast<float>(cl.n_low) - wk * static_cast<float>(cl.n_weak_low);
    const float upper = static_cast<float>(cl.n_body - cl.n_low) -
                        wk * static_cast<float>(cl.n_weak - cl.n_weak_low);
    const float low_all = low + static_cast<float>(cl.n_ground + cl.n_below);
    // Points above head_free_below_m are out of reach of ground noise: min_points suffices (the
    // top of a shelf seen at a grazing angle spreads few samples over many cells). The low band
    // needs the range-scaled support and must fill a fair part of its cell.
    const float min_pts = static_cast<float>(P.min_points);
    const bool occupied =
        upper >= min_pts || (low >= support && low >= P.min_body_fraction * low_all);
    if (occupied && cl.r_body <= d2) {
      fl[k] |= kOcc;
      if (static_cast<float>(cl.n_head) >= min_pts && cl.z_upper_min >= head_bottom - 1e-3f)
        fl[k] |= kHeadCand;
    }
  }
  // Overhang cells: head candidates with no standing body (an occupied cell that is no head
  // candidate) within head_min_depth_m nearer or farther in the bin. Near what rises below it, it
  // is that thing's top, a shelf on it or a poster on a wall, not an overhang the cane passes
  // under (the simulator's truth: the overhang region of a primitive minus 0.15 m around whatever
  // rises below it).
  const int behind = std::max(1, static_cast<int>(std::ceil(P.head_min_depth_m * inv_dr - 1e-4f)));
  for (int k = 0; k < k_d2; ++k) {
    if (!(fl[k] & kHeadCand)) continue;
    bool near_body = false;
    for (int j2 = std::max(0, k - behind); j2 <= std::min(k_d2 - 1, k + behind); ++j2)
      near_body |= (fl[j2] & kOcc) && !(fl[j2] & kHeadCand);
    if (!near_body) fl[k] |= kHead;
  }
  // A run of head candidates that starts right behind a standing body is the top of that body
  // seen from above (a counter, a tall box: the rest of it is hidden below its top).
  for (int k = 0; k < k_d2;) {
    if (!(fl[k] & kHeadCand)) {
      ++k;
      continue;
    }
    int k_end = k;
    while (k_end + 1 < k_d2 && (fl[k_end + 1] & kHeadCand)) ++k_end;
    bool after_body = false;
    for (int j2 = std::max(0, k - behind - 1); j2 < k; ++j2)
      after_body |= (fl[j2] & kOcc) && !(fl[j2] & kHeadCand);
    if (after_body)
      for (int j2 = k; j2 <= k_end; ++j2) fl[j2] &= static_cast<std::uint8_t>(~kHead);
    k = k_end + 1;
  }
}

// Hysteresis across bin edges: a cell with a few body points (edge_min_points, fewer than the
// support) beside an occupied standing-body cell of the next bin at about the same range is
// occupied too. The truth of a bin is the nearest point of anything in its wedge, so an object
// whose edge only clips a bin (a carton's corner: 7 points where 22 are needed) is in that bin;
// without this the bin reported the wall behind it (hazard_room, seed 7: 60 of 183 "farther" bins).
// One pass from the cells occupied on their own, so it widens an object by one bin at most.
void Frame::widen_edges() {
  for (int b = 0; b < nb; ++b) {
    const Cell* col = &ws.cells[static_cast<std::size_t>(b * nk)];
    std::uint8_t* fl = &ws.flags[static_cast<std::size_t>(b * nk)];
    for (int k = 0; k < k_d2; ++k) {
      if ((fl[k] & kOcc) || col[k].n_body < P.edge_min_points || col[k].r_body > d2) continue;
      bool beside = false;
      for (int bb = std::max(0, b - 1); bb <= std::min(nb - 1, b + 1) && !beside; bb += 2) {
        const std::uint8_t* f2 = &ws.flags[static_cast<std::size_t>(bb * nk)];
        for (int j = std::max(0, k - 1); j <= std::min(k_d2 - 1, k + 1); ++j)
          beside |= (f2[j] & kOcc) && !(f2[j] & (kHead | kEdge));
      }
      if (beside) fl[k] |= kEdge;
    }
  }
  for (std::size_t i = 0; i < ncells; ++i)
    if (ws.flags[i] & kEdge) ws.flags[i] = static_cast<std::uint8_t>((ws.flags[i] & ~kEdge) | kOcc);
}

// Per bin, the first cell before its first standing body whose below-ground points have the
// support: the fall that dropoff() starts from, and that widens a fall into the next bins.
void Frame::find_falls(bool widen) {
  widen_falls = widen;
  ws.fall.resize(static_cast<std::size_t>(nb));
  for (int b = 0; b < nb; ++b) {
    const Cell* col = &ws.cells[static_cast<std::size_t>(b * nk)];
    const std::uint8_t* fl = &ws.flags[static_cast<std::size_t>(b * nk)];
    std::int32_t k_fall = -1;
    for (int k = 0; k < k_d2; ++k) {
      if ((fl[k] & kOcc) && !(fl[k] & kHead)) break;
      const float support = ws.thr[static_cast<std::size_t>(k * kThrN + kThrSupport)];
      if (static_cast<float>(col[k].n_below) >= support) {
        k_fall = k;
        break;
      }
    }
    ws.fall[static_cast<std::size_t>(b)] = k_fall;
  }
}

// Bin b's nearest body and head, and the first standing (non-overhang) body cell k_body: the view
// of the floor ends there.
void Frame::nearest_body(int b, float& body, float& head, int& k_body) const {
  const Cell* col = &ws.cells[static_cast<std::size_t>(b * nk)];
  const std::uint8_t* fl = &ws.flags[static_cast<std::size_t>(b * nk)];
  body = kInf;
  head = kInf;
  k_body = k_d2;
  const int sigma_src = in.kind == HazardSource::Stereo && in.stereo_fB > 0.f ? 1 : 0;
  for (int k = 0; k < k_d2; ++k) {
    if (!(fl[k] & kOcc)) continue;
    if (body == kInf) {
      // Distance of the nearest body: the near_quantile of its points' ranges over the cells
      // within four depth sigmas behind the first occupied one (which noise may have put 3 sigma
      // in front of the surface) (linear within a cell), never nearer than that cell's nearest
      // point. The nearest single point would follow the noise (stereo at 4 m: sigma 0.15 m, the
      // nearest of ~300 points lies 3 sigma in front).
      const float sz = thr(sigma_src, k, kThrSigmaZ);
      const int k_end = std::min(k_d2, k + 1 + static_cast<int>(std::ceil(4.f * sz * inv_dr)));
      int total = 0;
      for (int j = k; j < k_end; ++j) total += col[j].n_body;
      const float target = P.near_quantile * static_cast<float>(total);
      float acc = 0.f, r_q = col[k].r_body;
      for (int j = k; j < k_end; ++j) {
        const float n = static_cast<float>(col[j].n_body);
        if (n > 0.f && acc + n >= target) {
          const float lo = j == k ? col[k].r_body : static_cast<float>(j) * dr;
          const float hi = static_cast<float>(j + 1) * dr;
          r_q = lo + (hi - lo) * std::max(0.f, target - acc) / n;
          break;
        }
        acc += n;
      }
      body = std::max(col[k].r_body, r_q);
    }
    if (fl[k] & kHead) {
      head = std::min(head, col[k].r_head_min);
    } else if (k_body == k_d2) {
      k_body = k;
    }
    // The nearest overhang is looked for behind the nearest body too, up to d2: a pole or a
    // bollard hides a sliver of the bin's wedge, not a sign or an awning across it (the truth's
    // head is the nearest overhang in the wedge; hazard_street dual: the awning's valance behind
    // the sign post, head detected 0.553 -> 0.737, seed 7).
    if (body < kInf && head < kInf) break;
  }
}

// A nearest body cut by the image's lower edge (its nearest part below the field of view): the bin
// keeps the distance seen but is unknown, the true nearest may be nearer. The same when its lowest
// point seen lies on the lower edge of the view: nearer than d1 (h - z) / h (straight ahead)
// nothing lower than z is seen (d1_b: this bin's d1).
bool Frame::body_cut(int b, float body, float d1_b) const {
  if (!(body < kInf)) return false;
  const Cell* col = &ws.cells[static_cast<std::size_t>(b * nk)];
  const std::uint8_t* fl = &ws.flags[static_cast<std::size_t>(b * nk)];
  bool cut = false;
  const int k0 = static_cast<int>(body * inv_dr);
  for (int k = std::max(0, k0 - 1); k < std::min(k_d2, k0 + 3); ++k) {
    if (!(fl[k] & kOcc)) continue;
    const float z_view = c_height * (1.f - col[k].r_body / std::max(d1_b, 0.1f));
    cut |= col[k].n_cut > 0 ||
           (z_view > P.body_min_height_m && col[k].z_body_min <= z_view + P.cut_margin_m);
  }
  return cut;
}

// The height of the nearest body's top (its cells within 0.2 m of its distance) above the lower
// edge of the view at its range (d1_b: this bin's d1); inf without a body.
float Frame::body_clearance(int b, float body, float d1_b) const {
  if (!(body < kInf)) return kInf;
  const Cell* col = &ws.cells[static_cast<std::size_t>(b * nk)];
  const std::uint8_t* fl = &ws.flags[static_cast<std::size_t>(b * nk)];
  const int k0 = static_cast<int>(body * inv_dr);
  float top = -kInf;
  for (int k = std::max(0, k0); k < std::min(k_d2, k0 + 2); ++k)
    if (fl[k] & kOcc) top = std::max(top, col[k].z_body_max);
  const float z_view = c_height * (1.f - body / std::max(d1_b, 0.1f));
  return top - z_view;
}

// A cut body whose face is seen to rise vertically from its lowest point seen (cut_face_min_m): the
// distance to report (its distance seen, less the margin of the lean allowed, extrapolated down to
// the lowest body height), or inf (not a vertical face: unknown). Geometry: the lower edge of the
// view passes at height z_lo at the body's range; anything of the same object nearer than it
// would have to lie below that ray. A vertical face seen over cut_face_min_m does not come
// nearer there, unless it leans; a horizontal surface (a seat, a table top, a carton's top) is
// seen in one height slice, and its near edge may lie anywhere below the view.
float Frame::cut_face(int b, float body) const {
  const float* fr = &ws.face[static_cast<std::size_t>(b * kFaceSlices * kFaceRanks)];
  auto range = [&](int j) { return fr[j * kFaceRanks + kFaceRanks - 1]; };
  const int sigma_src = in.kind == HazardSource::Stereo && in.stereo_fB > 0.f ? 1 : 0;
  const int kb = std::min(nk - 1, static_cast<int>(body * inv_dr));
  const float lean = std::max(P.cut_face_lean_m, 2.f * thr(sigma_src, kb, kThrSigmaZ));
  int s0 = -1;
  for (int j = 0; j < kFaceSlices && s0 < 0; ++j)
    if (range(j) <= body + lean) s0 = j;
  const int n = static_cast<int>(std::ceil(P.cut_face_min_m / kFaceSlice - 1e-4f));
  if (s0 < 0 || s0 + n > kFaceSlices) return kInf;
  const float r0 = range(s0);
  for (int j = s0 + 1; j < s0 + n; ++j)
    if (!(range(j) <= r0 + lean)) return kInf;
  // The face's lowest point seen is at most the top of its lowest slice; below it the face may
  // lean towards the wearer by the allowance, down to the lowest body height.
  const float hidden =
      std::max(0.f, static_cast<float>(s0 + 1) * kFaceSlice - thr(sigma_src, kb, kThrBody));
  const float margin = lean * hidden / P.cut_face_min_m;
  if (margin > P.cut_face_max_margin_m) return kInf;
  return std::max(0.f, std::min(body, r0) - margin);
}

// The bin's nearest body against the last frames': it receded when it came farther than it was
// measured in one of the 3 frames before (by max(0.1 m, 3 depth sigmas)) or vanished. Returns
// true while a recession is within cut_recede_frames (the guard of cut faces). A body that
// receded with its top within recede_clearance_m of the lower edge of the view went below it: the
// bin is held unknown (st.body_below_*). Updates the bin's memory with this frame's nearest body
// (its top's height above the view's lower edge: clearance).
bool Frame::body_receded(int b, float body, float clearance, float d1_b) {
  const std::size_t ub = static_cast<std::size_t>(b);
  const int sigma_src = in.kind == HazardSource::Stereo && in.stereo_fB > 0.f ? 1 : 0;
  const float prev = st.body_seen_m[ub];
  if (prev < kInf && st.body_seen_age[ub] <= 3) {
    const int kp = std::min(nk - 1, static_cast<int>(prev * inv_dr));
    const float eps = std::max(0.1f, 3.f * thr(sigma_src, kp, kThrSigmaZ));
    if (!(body <= prev + eps)) {
      st.body_recede_age[ub] = 0;
      if (P.recede_clearance_m > 0.f && st.body_seen_clear_m[ub] <= P.recede_clearance_m &&
          prev <= d1_b + P.memory_margin_m && P.blind_memory_frames > 0) {
        ws.below_new[ub] = 1;  // held by hold_below
        st.body_below_m[ub] = prev;
      }
    }
  }
  // Seen again where it was (or nearer): not below the view.
  if (st.body_below_left[ub] > 0 && body <= st.body_below_m[ub] + 0.1f) st.body_below_left[ub] = 0;
  if (body < kInf || st.body_seen_age[ub] > 3) {
    st.body_seen_m[ub] = body;
    st.body_seen_clear_m[ub] = clearance;
    st.body_seen_age[ub] = 0;
  }
  return st.body_recede_age[ub] <= P.cut_recede_frames;
}

// Drop-off: ground points below the plane after measured ground, or measured ground followed by a
// run of missing returns inside the depth range (before the first standing body k_body).
void Frame::dropoff(int b, int k_body, float& drop, float& drop_bottom, bool& edge_unseen) const {
  const Cell* col = &ws.cells[static_cast<std::size_t>(b * nk)];
  drop = kInf;
  edge_unseen = false;
  drop_bottom = -P.dropoff_depth_m;
  float g_last = -1.f;
  int run_exp = 0, run_meas = 0;
  bool ending_broken = false;
  // A few below-ground points (edge_min_points) within dropoff_merge_m of a neighbouring bin's
  // fall: a fall whose edge only clips this bin (a hatch's corner, the side of a hole running
  // across the bin) leaves a few here where the support needs many, and the bin read the ground
  // beside it as going on (the edge hysteresis of widen_edges, for drop-offs; the same range
  // window that makes adjacent bins' edges one drop-off object; hazard_stairs, the hatch: its
  // edge was missed or reported 0.15-0.25 m too far in the bins of its corners and sides).
  const int merge_cells = static_cast<int>(std::ceil(P.dropoff_merge_m * inv_dr - 1e-4f));
  auto beside_fall = [&](int k) {
    if (!widen_falls || col[k].n_below < P.edge_min_points) return false;
    for (int bb = std::max(0, b - 1); bb <= std::min(nb - 1, b + 1); bb += 2) {
      const int kf = ws.fall[static_cast<std::size_t>(bb)];
      if (kf >= 0 && std::abs(kf - k) <= merge_cells) return true;
    }
    return false;
  };
  // Two stretches: from the wearer to the first standing body (k_body), and from behind that body's
  // cells to the next standing body (dropoff_beyond_body). Behind a body the fall counts only after
  // ground of the wearer's level is seen again there: an edge hidden right behind the body is not
  // known to be anywhere (hazard_stairs: the stage's edge 1.1-1.6 m behind the waste bin).
  const std::uint8_t* fl = &ws.flags[static_cast<std::size_t>(b * nk)];
  auto standing = [&](int k) { return (fl[k] & kOcc) && !(fl[k] & kHead); };
  int k_from = 0, k_to = k_body;
  for (int stretch = 0; stretch < 2 && !(drop < kInf); ++stretch) {
    if (stretch == 1) {
      if (!P.dropoff_beyond_body) break;
      k_from = k_body;
      while (k_from < k_d2 && standing(k_from)) ++k_from;
      k_to = k_from;
      while (k_to < k_d2 && !standing(k_to)) ++k_to;
      g_last = -1.f;
      run_exp = run_meas = 0;
      ending_broken = false;
    }
    for (int k = k_from; k < k_to; ++k) {
      const Cell& cl = col[k];
      const float support = ws.thr[static_cast<std::size_t>(k * kThrN + kThrSupport)];
      if (static_cast<float>(cl.n_below) >= support || beside_fall(k)) {
        // The edge: the last ground before the fall, or nearer where a below-ground point's ray
        // crossed the plane's level nearer (a hole's edge runs across the bin: the ground beside it
        // went on in the bin past its nearest point); with no ground seen before the fall, at most
        // d1 (the edge is below the view).
        const bool unseen = !(g_last > 0.f && g_last < cl.r_below_min);
        if (stretch == 1 && unseen) break;
        edge_unseen = unseen;
        drop = std::min(cl.r_below_min, edge_unseen ? d1 : g_last);
        drop_bottom = cl.z_below_min;
        break;
      }
      if (static_cast<float>(cl.n_ground) >= support) {
        g_last = cl.r_ground_max;
        run_exp = run_meas = 0;
        ending_broken = false;
        continue;
      }
      if (g_last > 0.f && !ending_broken) {
        run_exp += cl.n_exp;
        run_meas += cl.n_meas;
        const float run_len = static_cast<float>(k + 1) * dr - g_last;
        if (run_len >= P.ground_end_gap_m && run_exp >= P.min_expected &&
            static_cast<float>(run_meas) <=
                P.ground_end_max_coverage * static_cast<float>(run_exp)) {
          drop = g_last;
          break;
        }
        // Returns that are not ground (low clutter, a slightly lower floor) right after the ground:
        // the ground did not end there (only a new stretch of ground re-opens the rule).
        if (cl.n_exp >= 2 && cl.n_meas * 2 >= cl.n_exp) ending_broken = true;
      }
    }
  }
}

// A bin with nothing measured within d2 is judged free only when the ground between d1 and the
// far limit (d2, or the drop-off edge) returned depth where it was expected.
bool Frame::judged_free(int b, float drop, float d1_b) const {
  const Cell* col = &ws.cells[static_cast<std::size_t>(b * nk)];
  const float far = drop < kInf ? drop : d2;
  const int k_far = std::min(nk, static_cast<int>(std::ceil(far * inv_dr)));
  // Coverage per cell, summed as range length: pixel counts would let the near ground (many
  // pixels per cell) vouch for the far ground (few).
  int e = 0, unobserved = 0, k_seen = -1;
  const int k_d1_b = std::min(nk, static_cast<int>(d1_b * inv_dr));
  for (int k = k_d1_b; k < k_far; ++k) {
    const Cell& cl = col[k];
    e += cl.n_exp;
    unobserved += cl.n_exp >= 2 &&
                  static_cast<float>(cl.n_meas) < P.min_coverage * static_cast<float>(cl.n_exp);
    if (cl.n_meas > 0) k_seen = k;
  }
  // ...and the measurements must reach the far limit: where the depth reaches less far than d2
  // (a dark floor, a sensor short of its nominal range), "nothing within d2" is not known.
  const bool reaches = static_cast<float>(k_seen + 1) * dr >= far * (1.f - P.range_margin);
  return reaches && e >= P.min_expected &&
         static_cast<float>(unobserved) * dr <= P.max_unobserved_m + 1e-4f;
}

// Bin b's barrier cells. Only well-supported cells bar: a cell that just passes the support (a few
// stereo mismatches at 5-7 m) may stay in the scan as a cautious "near", but must not cut the
// ground behind it out of the traversable area.
void Frame::flag_barrier(int b, float drop) {
  const Cell* col = &ws.cells[static_cast<std::size_t>(b * nk)];
  std::uint8_t* fl = &ws.flags[static_cast<std::size_t>(b * nk)];
  for (int k = 0; k < k_d2; ++k) {
    const float support = ws.thr[static_cast<std::size_t>(k * kThrN + kThrSupport)];
    if ((fl[k] & kOcc) && !(fl[k] & kHead) && col[k].z_body_min <= P.barrier_max_bottom_m &&
        static_cast<float>(col[k].n_body) >= P.barrier_support_factor * support)
      fl[k] |= kBar;
  }
  // Beyond a drop-off edge: every cell without measured ground of the wearer's level (the far
  // side of a hatch, where that ground resumes, stays growable).
  if (drop < kInf) {
    for (int k = std::min(nk, static_cast<int>(drop * inv_dr) + 1); k < nk; ++k) {
      const float support = ws.thr[static_cast<std::size_t>(k * kThrN + kThrSupport)];
      if (static_cast<float>(col[k].n_ground) < support) fl[k] |= kBar;
    }
  }
}

// Lateral spill (edge_spill_samples): the nearest range of a body (any occupied cell, overhangs
// included, as in nearest_body) in the next bins whose points come within spill_frac (of a bin) of
// the edge shared with bin b; inf when none does. The truth of a bin is anything in its wedge, and
// an object's edge seen in its last sample may reach up to a sample step farther, into bin b,
// leaving no point there while the ground seen beside it vouches for the bin (office, seed 7: a
// chair back's sliver 3.4 m away, a carton's far corner, an ottoman's side: 20 of 39 "farther"
// bins in 90 frames; hazard_street: the branch's end). Overhangs are not spilled as overhangs:
// that doubled the street's false near (0.022 -> 0.039) for 0.013 of head detection.
float Frame::lateral_spill(int b) const {
  float spill = kInf;
  // Bin b - 1 lies left of b: its points near its right edge spill into b; b + 1's near its left.
  if (b > 0) spill = std::min(spill, edge_body(b - 1, 1, spill_frac));
  if (b + 1 < nb) spill = std::min(spill, edge_body(b + 1, 0, spill_frac));
  return spill;
}

// The nearest range of a body (any occupied cell) of bin b whose points come within frac (of a
// bin) of its left (side 0) or right (side 1) edge; inf when none does.
float Frame::edge_body(int b, int side, float frac) const {
  const Cell* col = &ws.cells[static_cast<std::size_t>(b * nk)];
  const std::uint8_t* fl = &ws.flags[static_cast<std::size_t>(b * nk)];
  for (int k = 0; k < k_d2; ++k) {
    if (!(fl[k] & kOcc) || col[k].n_body == 0) continue;
    if (side == 0 ? col[k].u_body_lo <= frac : col[k].u_body_hi >= 1.f - frac) return col[k].r_body;
  }
  return kInf;
}

// How much farther than a neighbour's edge at range r a bin must read for that edge to matter: a
// range cell and four depth sigmas of source src (0 sensor, 1 stereo) there, the noise of the
// nearest-body window (inside an object the bins keep their own distance).
float Frame::edge_margin(float r, int src) const {
  const int k = std::min(nk - 1, static_cast<int>(r * inv_dr));
  return 4.f * thr(src, k, kThrSigmaZ) + dr;
}

// Edge doubt (edge_doubt_samples, stereo depth): a neighbour's body within doubt_frac of the edge
// shared with bin b, nearer by more than margin(range) than what b reports and than b's own body
// at that edge (a surface that goes on across the edge, a wall along the walk, is no object's
// end), and nearer than b's drop-off and overhang (met first: those keep the bin judged).
bool Frame::edge_doubt(int b, float body_report, float before) const {
  const int src = in.stereo_fB > 0.f ? 1 : 0;
  for (int side = 0; side < 2; ++side) {
    const int nbh = side == 0 ? b - 1 : b + 1;
    if (nbh < 0 || nbh >= nb) continue;
    const float spill = edge_body(nbh, 1 - side, doubt_frac);
    if (!(spill < before)) continue;
    const float m = edge_margin(spill, src);
    if (spill + m < body_report && spill + m < edge_body(b, side, doubt_frac)) return true;
  }
  return false;
}

// Per bin: occupied cells, overhangs, nearest body / head / drop-off, unknown.
void Frame::judge_bin(int b) {
  float body, head;
  int k_body;
  nearest_body(b, body, head, k_body);
  // d1 of this bin's bearing: at the sides of a pitched (and rolled) camera the lower edge of the
  // view meets the ground farther out than straight ahead, so low objects there are cut sooner.
  const float d1_bin = EncodableSpace::ground_near_m(
      in.K, {in.sensor_min_range_m, std::max(d2, in.sensor_min_range_m + 0.01f)}, in.R_world_camera,
      c_height, out.scan.centre_deg(b));
  const float d1_b = d1_bin < kInf ? d1_bin : d1;
  bool cut = body_cut(b, body, d1_b);
  // A cut body with a vertical face, in a bin whose nearest body did not recede lately, is
  // reported at its face's distance (less the lean margin).
  const float clearance = body_clearance(b, body, d1_b);
  const bool receded = body_receded(b, body, clearance, d1_b);
  float body_report = body;
  if (cut && P.cut_face_min_m > 0.f) {
    const float r = receded ? kInf : cut_face(b, body);
    if (r < kInf) {
      body_report = r;
      cut = false;
    } else {
      // A cut body that is no vertical face (a seat, a table top: its near part below the view)
      // guards the bin like a recession: when it has sunk below the view, what rises behind it (the
      // chair's back) is seen as a cut face no farther than it was, while the seat reaches nearer.
      st.body_recede_age[static_cast<std::size_t>(b)] = 0;
    }
  }
  float drop, drop_bottom;
  bool edge_unseen;
  dropoff(b, k_body, drop, drop_bottom, edge_unseen);
  // Judged? Something measured within d2 is; otherwise the ground must vouch for the bin. A fall
  // seen with no ground of the wearer's level before it (the edge is at or nearer than the lower
  // edge of the view) is judged too: the drop-off is reported at min(nearest fall, d1), the
  // farthest its edge can be; the stretch judged_free would check (d1 to the edge) is empty.
  // Without this the bins of an edge just below the view were unknown in every frame the walker
  // needs the warning most (hazard_stairs, frames 23-30: the floor hatch's near edge, 58 bins).
  const bool known = body < kInf || edge_unseen || judged_free(b, drop, d1_b);
  // An edge of the next bin's body that may reach into this one, where this bin reports farther
  // by more than a cell and the noise of the nearest-body window (inside an object the bin's own
  // distance stands). Judged bins only: the spill says where the nearest may be, not that nothing
  // is nearer.
  if (spill_frac > 0.f && known && !cut) {
    const float spill = lateral_spill(b);
    if (spill < kInf && spill + edge_margin(spill, 0) < body_report) body_report = spill;
  }
  // Stereo depth: such an edge, within the matcher's uncertainty of the shared edge, leaves the bin
  // unjudged instead (its few points beside an object are as often mismatches as its edge, so they
  // cannot say how near; but the far reading cannot be trusted either: hazard_room, stereo, 12
  // frames, seeds 7 / 11 / 3: farther 0.044 / 0.037 / 0.037 -> 0, the carton's, the bag's and the
  // table's edges). A drop-off or an overhang this bin reports before that edge is met first: the
  // bin stays judged (hazard_stairs stereo, seed 7: drop-off detected 0.82 -> 0.69 without this);
  // so does a bin whose own body reaches the shared edge as near (sim:corridor stereo, its walls
  // along the walk: body within 1.000 -> 0.884 without this, seed 11).
  const bool doubt =
      doubt_frac > 0.f && known && !cut && edge_doubt(b, body_report, std::min(drop, head));
  // The edge's memory: seen, it is remembered; below the view, the walker has come nearer to it
  // since by the steps walked towards its bearing (age_edges: the odometry's, or the assumed pace
  // where it is not known; hazard_stairs frames 27-30: the hatch's near edge 1.1-1.2 m away was
  // reported at d1, 1.36 m).
  const std::size_t ub = static_cast<std::size_t>(b);
  if (drop < kInf && !edge_unseen) {
    st.edge_seen_m[ub] = drop;
    st.edge_age[ub] = 0;
    st.edge_walked_m[ub] = 0.f;
  } else if (drop < kInf && st.edge_seen_m[ub] < kInf && st.edge_age[ub] <= P.memory_frames) {
    drop = std::min(drop, std::max(0.f, st.edge_seen_m[ub] - st.edge_walked_m[ub]));
  }
  out.scan.body[static_cast<std::size_t>(b)] = body_report;
  out.scan.head[static_cast<std::size_t>(b)] = head;
  out.scan.dropoff[static_cast<std::size_t>(b)] = drop;
  // Passive stereo: a head band mostly unseen nearer than what the bin reports leaves it unjudged.
  const bool unseen = check_band && known && !cut &&
                      head_band_unseen(b, std::min(body_report < kInf ? body_report : d2, d2));
  const bool judged = known && !cut && !unseen && !doubt;
  out.scan.unknown[static_cast<std::size_t>(b)] = judged ? 0 : 1;
  ws.bin_body[ub] = body_report;
  ws.bin_top[ub] =
      clearance < kInf ? clearance + c_height * (1.f - body / std::max(d1_b, 0.1f)) : 0.f;
  ws.bin_d1[ub] = d1_b;
  // The lateral extent of the nearest body's points in the bin (its first occupied cell).
  ws.bin_u0[ub] = 0.f;
  ws.bin_u1[ub] = 1.f;
  if (body < kInf) {
    const Cell* col = &ws.cells[static_cast<std::size_t>(b * nk)];
    const std::uint8_t* fl = &ws.flags[static_cast<std::size_t>(b * nk)];
    for (int k = std::max(0, static_cast<int>(body * inv_dr) - 1); k < k_d2; ++k) {
      if (!(fl[k] & kOcc) || col[k].n_body == 0) continue;
      ws.bin_u0[ub] = col[k].u_body_lo;
      ws.bin_u1[ub] = col[k].u_body_hi;
      break;
    }
  }
  ws.bin_state[ub] = judged ? kBinJudged : cut ? kBinCut : kBinUnknown;

  ws.drop_bottom[static_cast<std::size_t>(b)] = drop_bottom;
  if (P.write_barrier) flag_barrier(b, drop);
}

// Bins whose nearest body receded below the view (body_receded) are unknown, keeping the distance
// last seen, while a walker going straight on at walk_frames_per_m carries it out of them: each run
// of adjacent such bins is an object whose innermost part (the inner edge of its innermost bin, at
// its distance last seen p) drifts outwards in bearing; it passes a bin's outer edge theta_o after
// p cos(theta_i) - p sin(theta_i) / tan(theta_o) metres. Every bin from the run outwards to the
// edge of the scan is held that long (at most blind_memory_frames), as the blind memory holds a
// vanished track's bins (the object passes through them beside the wearer).
void Frame::hold_below() {
  const float half = 0.5f * P.bin_deg;
  for (int b0 = 0; b0 < nb;) {
    if (!ws.below_new[static_cast<std::size_t>(b0)]) {
      ++b0;
      continue;
    }
    int b1 = b0;
    while (b1 + 1 < nb && ws.below_new[static_cast<std::size_t>(b1 + 1)]) ++b1;
    const float c0 = out.scan.centre_deg(b0), c1 = out.scan.centre_deg(b1);
    const bool ahead = c0 - half <= 0.f && c1 + half >= 0.f;
    const bool right = ahead ? (c0 + c1 >= 0.f) : c0 > 0.f;
    const int inner = right ? b0 : b1;
    const float theta_i = ahead ? 0.f : std::fabs(out.scan.centre_deg(inner)) - half;  // deg, >= 0
    const float p = st.body_below_m[static_cast<std::size_t>(inner)];
    const int from = right ? b0 : 0, to = right ? nb - 1 : b1;
    for (int b = from; b <= to; ++b) {
      const float theta_o = std::fabs(out.scan.centre_deg(b)) + half;
      float walk = p;  // straight ahead: until it is passed
      if (theta_o < 89.f && theta_o > theta_i)
        walk = p * std::cos(theta_i / kRadToDeg) -
               p * std::sin(theta_i / kRadToDeg) / std::tan(theta_o / kRadToDeg);
      const float frames = std::ceil(std::max(0.f, walk) * P.walk_frames_per_m);
      const std::int32_t n = frames >= static_cast<float>(P.blind_memory_frames)
                                 ? P.blind_memory_frames
                                 : static_cast<std::int32_t>(frames);
      const std::size_t ub = static_cast<std::size_t>(b);
      if (n > st.body_below_left[ub]) {
        st.body_below_left[ub] = n;
        st.body_below_m[ub] = std::min(p, ws.below_new[ub] ? st.body_below_m[ub] : p);
      }
    }
    b0 = b1 + 1;
  }
  for (int b = 0; b < nb; ++b) {
    const std::size_t ub = static_cast<std::size_t>(b);
    if (st.body_below_left[ub] <= 0) continue;
    out.scan.unknown[ub] = 1;  // somewhere nearer than last seen, below the view
    out.scan.body[ub] = std::min(out.scan.body[ub], st.body_below_m[ub]);
  }
}

// The moved memory (Params::moved_memory_frames). Each body remembered from an earlier frame (the
// chord across its bin at its distance, moved with the odometry since) is looked up in the bins
// it now spans:
//  - in view (its top above the lower edge of the view at its range, beyond the sensor's minimum)
//    in a judged bin: this frame measured there; the memory is dropped (what is still there is
//    remembered afresh below);
//  - below the view (or nearer than the sensor sees): the bin reports it no farther than its
//    moved distance less moved_drift_m per frame since measured; a judged bin stays judged, and a
//    bin unknown only because its body is cut by the view's lower edge becomes judged when the
//    memory is no farther than what it sees (the chair's seat whose front went below the view);
//  - any other unknown bin only comes nearer;
//  - one seen cut (a bound: at least that near) makes a bin below the view unknown, never known.
// Then every judged bin's body is remembered for the next frames, and every cut one as a bound.
void Frame::recall_moved() {
  auto& mem = st.remembered;
  if (P.moved_memory_frames == 0) return;
  const float from = out.scan.from_deg, to = from + out.scan.bin_deg * static_cast<float>(nb);
  // Two distances at range r are the same body within 3 sensor depth sigmas and a range cell.
  auto same_tol = [&](float r) {
    return 3.f * thr(0, std::min(nk - 1, static_cast<int>(r * inv_dr)), kThrSigmaZ) + dr;
  };
  std::size_t kept = 0;
  for (std::size_t i = 0; i < mem.size(); ++i) {
    const ObstacleDetector::Remembered m = mem[i];
    const float r0 = std::hypot(m.x0, m.y0), r1 = std::hypot(m.x1, m.y1);
    float a0 = atan2_deg(m.x0, m.y0), a1 = atan2_deg(m.x1, m.y1);
    if (a0 > a1) std::swap(a0, a1);
    if (a1 < from || a0 >= to || a1 - a0 > 90.f) continue;  // out of the scan: beside the wearer
    const int b0 = std::max(0, static_cast<int>((a0 - from) * inv_bin));
    const int b1 = std::min(nb - 1, static_cast<int>((a1 - from) * inv_bin));
    const float near = std::min(r0, r1);
    const float report = std::max(0.f, near - P.moved_drift_m * static_cast<float>(m.age));
    const int bm = (b0 + b1) / 2;
    const float z_view =
        c_height * (1.f - near / std::max(ws.bin_d1[static_cast<std::size_t>(bm)], 0.1f));
    const bool in_view = near >= in.sensor_min_range_m && m.top_m > z_view + kInViewMarginM;
    if (in_view && ws.bin_state[static_cast<std::size_t>(bm)] == kBinJudged) continue;
    for (int b = b0; b <= b1; ++b) {
      const std::size_t ub = static_cast<std::size_t>(b);
      if (in_view && ws.bin_state[ub] == kBinJudged) continue;
      out.scan.body[ub] = std::min(out.scan.body[ub], report);
      if (m.bound) {
        if (!in_view) ws.bin_bound[ub] = std::min(ws.bin_bound[ub], report);
        continue;
      }
      if (!in_view) ws.bin_recall_near[ub] = std::min(ws.bin_recall_near[ub], report);
      if (ws.bin_state[ub] == kBinCut && !in_view && report <= ws.bin_body[ub] + same_tol(report))
        out.scan.unknown[ub] = 0;
    }
    mem[kept++] = m;
  }
  mem.resize(kept);
  // A body seen cut reached at least as near as its bound, maybe nearer: a bin where it lies below
  // the view is not judged unless a body remembered whole is there too, no farther (the same
  // object, measured before its lower part went out of view).
  for (int b = 0; b < nb; ++b) {
    const std::size_t ub = static_cast<std::size_t>(b);
    const float bound = ws.bin_bound[ub];
    if (!(bound < kInf)) continue;
    if (!(ws.bin_recall_near[ub] <= bound + same_tol(bound))) out.scan.unknown[ub] = 1;
  }
  for (int b = 0; b < nb && mem.size() < mem.capacity(); ++b) {
    const std::size_t ub = static_cast<std::size_t>(b);
    const float r = ws.bin_body[ub];
    if (ws.bin_state[ub] == kBinUnknown || !(r < kInf)) continue;
    // The chord across the part of the bin its nearest cell's points span.
    const float lo = out.scan.from_deg + (static_cast<float>(b) + ws.bin_u0[ub]) * P.bin_deg;
    const float hi = out.scan.from_deg + (static_cast<float>(b) + ws.bin_u1[ub]) * P.bin_deg;
    ObstacleDetector::Remembered m;
    m.x0 = r * std::sin(lo / kRadToDeg);
    m.y0 = r * std::cos(lo / kRadToDeg);
    m.x1 = r * std::sin(hi / kRadToDeg);
    m.y1 = r * std::cos(hi / kRadToDeg);
    m.top_m = ws.bin_top[ub];
    m.bound = ws.bin_state[ub] == kBinCut;
    mem.push_back(m);
  }
}

// Objects: connected components of standing-body cells and of overhang cells.
void Frame::find_objects() {
  ws.found.clear();
  ws.found.reserve(kMaxObstacles);
  ws.found_far.clear();
  ws.found_far.reserve(kMaxObstacles);
  ws.label.resize(ncells);
  std::fill(ws.label.begin(), ws.label.end(), std::int16_t{0});
  ws.stack.reserve(ncells);
  for (int pass = 0; pass < 2; ++pass) {
    const bool heads = pass == 1;
    auto is_type = [&](std::size_t i) {
      const std::uint8_t f = ws.flags[i];
      return (f & kOcc) && (((f & kHead) != 0) == heads);
    };
    for (std::size_t seed = 0; seed < ncells; ++seed) {
      if (ws.label[seed] != 0 || !is_type(seed)) continue;
      ws.stack.clear();
      ws.stack.push_back(static_cast<std::int32_t>(seed));
      // The label is the object's index in `found` + 1 (-1: not kept, the list is full), which
      // fold_planes reads to tell which object a surface's samples fall in.
      const std::int16_t id = ws.found.size() < static_cast<std::size_t>(kMaxObstacles)
                                  ? static_cast<std::int16_t>(ws.found.size() + 1)
                                  : std::int16_t{-1};
      ws.label[seed] = id;
      int b_min = nb, b_max = -1, k_max = 0;
      float r_min = kInf, z_min = kInf, z_max = -kInf;
      while (!ws.stack.empty()) {
        const int ci = ws.stack.back();
        ws.stack.pop_back();
        const int b = ci / nk, k = ci % nk;
        const Cell& cl = ws.cells[static_cast<std::size_t>(ci)];
        b_min = std::min(b_min, b);
        b_max = std::max(b_max, b);
        k_max = std::max(k_max, k);
        r_min = std::min(r_min, heads ? cl.r_head_min : cl.r_body);
        z_min = std::min(z_min, heads ? cl.z_upper_min : cl.z_body_min);
        z_max = std::max(z_max, cl.z_body_max);
        for (int db = -1; db <= 1; ++db) {
          const int bb = b + db;
          if (bb < 0 || bb >= nb) continue;
          for (int dk = -gap_bins - 1; dk <= gap_bins + 1; ++dk) {
            const int kk = k + dk;
            if (kk < 0 || kk >= nk) continue;
            const std::size_t ni = static_cast<std::size_t>(bb * nk + kk);
            if (ws.label[ni] != 0 || !is_type(ni)) continue;
            ws.label[ni] = id;
            ws.stack.push_back(static_cast<std::int32_t>(ni));
          }
        }
      }
      if (ws.found.size() >= static_cast<std::size_t>(kMaxObstacles)) continue;
      Obstacle o;
      o.kind = heads ? HazardKind::Head : HazardKind::Body;
      o.from_deg = from_deg + static_cast<float>(b_min) * P.bin_deg;
      o.to_deg = from_deg + static_cast<float>(b_max + 1) * P.bin_deg;
      o.bearing_deg = 0.5f * (o.from_deg + o.to_deg);
      o.distance_m = r_min;
      o.width_m = 2.f * r_min * std::tan(0.5f * (o.to_deg - o.from_deg) / kRadToDeg);
      o.bottom_m = z_min;
      o.top_m = z_max;
      o.source = in.kind;
      ws.found.push_back(o);
      ws.found_far.push_back(static_cast<float>(k_max + 1) * dr);
    }
  }
}

// Planar surfaces (PlaneSegmenter) into the scan and the objects (the header has the rules). What
// each surface is to the walker, from its role and height; false when none is used.
bool Frame::classify_planes() {
  const PlaneSegmenter::Result& pr = *in.planes;
  ws.plane_acc.resize(static_cast<std::size_t>(PlaneSegmenter::kMaxPlanes));
  const int np = std::min(static_cast<int>(pr.planes.size()), PlaneSegmenter::kMaxPlanes);
  bool any = false;
  for (int o = 0; o < PlaneSegmenter::kMaxPlanes; ++o) {
    PlaneAccumulator& a = ws.plane_acc[static_cast<std::size_t>(o)];
    a = PlaneAccumulator{};
    a.r_min = a.z_min = a.from = kInf;
    a.r_max = a.z_max = a.to = -kInf;
    if (o >= np) continue;
    const PlanarSurface& ps = pr.planes[static_cast<std::size_t>(o)];
    if (!(ps.rms_m <= P.plane_max_rms_m)) continue;
    switch (ps.role) {
      case PlaneRole::Wall:
      case PlaneRole::Front:
        // Its samples in the body band are body (a cabinet front, a riser, a door leaf).
        if (ps.top_m >= P.body_min_height_m && ps.bottom_m <= body_top) a.kind = kPlaneBody;
        break;
      case PlaneRole::StepUp:
      case PlaneRole::TableTop:
      case PlaneRole::HighShelf:
        // A step up lower than the body band is no body by the contract (a trip, not a collision).
        if (ps.height_m >= P.body_min_height_m && ps.height_m <= body_top)
          a.kind = ps.height_m >= head_bottom && ps.width_m >= P.head_min_depth_m ? kPlaneHeadCand
                                                                                  : kPlaneBody;
        break;
      case PlaneRole::StepDown:
        // Wholly below the ground's level by more than a drop-off's depth (a tread down, a hole's
        // bottom): a fall, not a slightly lower floor or a floor tilted by a wrong ground plane.
        if (ps.height_m < -P.dropoff_depth_m && ps.top_m < -0.5f * P.dropoff_depth_m)
          a.kind = kPlaneDrop;
        break;
      case PlaneRole::Floor:
      case PlaneRole::Slope:
        break;
    }
    any |= a.kind != 0;
  }
  return any;
}

// Calls visit(plane index, point, bin, range bin, horizontal range, height) for every
// labelled sample of a used surface that lies on its plane (a flying pixel at its border does not),
// measured (never filled; on fused depth not contradicted or unvouched by the sensor), projected
// onto the plane along its ray where the ray meets it at more than ~11 deg.
template <class F>
void Frame::for_plane_samples(F&& visit) const {
  const PlaneSegmenter::Result& pr = *in.planes;
  const cv::Mat& lab = pr.labels;
  const int ps = in.planes_step;
  const std::uint8_t kFilled = static_cast<std::uint8_t>(DepthSource::Filled);
  const std::uint8_t kNoneSrc = static_cast<std::uint8_t>(DepthSource::None);
  const std::uint8_t kStereoSrc = static_cast<std::uint8_t>(DepthSource::Stereo);
  const Eigen::Vector3f axis = R.col(2);
  const int np = std::min(static_cast<int>(pr.planes.size()), PlaneSegmenter::kMaxPlanes);
  for (int r = 0; r < lab.rows; ++r) {
    const int v = r * ps;
    const std::uint8_t* lrow = lab.ptr<std::uint8_t>(r);
    const cv::Vec3f* row = in.cloud.ptr<cv::Vec3f>(v);
    const std::uint8_t* srow = in.source ? in.source->ptr<std::uint8_t>(v) : nullptr;
    for (int cidx = 0; cidx < lab.cols; ++cidx) {
      const int L = lrow[cidx];
      if (L == 0 || L > np) continue;
      const PlaneAccumulator& a = ws.plane_acc[static_cast<std::size_t>(L - 1)];
      if (a.kind == 0) continue;
      const int u = cidx * ps;
      const cv::Vec3f& q = row[u];
      const std::uint8_t src = srow ? srow[u] : static_cast<std::uint8_t>(DepthSource::Sensor);
      if (src == kFilled || src == kNoneSrc || !std::isfinite(q[0]) || !std::isfinite(q[1]) ||
          !std::isfinite(q[2]))
        continue;
      Eigen::Vector3f p(q[0], q[1], q[2]);
      const Eigen::Vector3f ray = p - c;
      const float len = ray.norm();
      if (!(len > 0.f)) continue;
      if (check_fused && src == kStereoSrc && fused_check(u, v, axis.dot(ray)) != 0) continue;
      const PlanarSurface& s = pr.planes[static_cast<std::size_t>(L - 1)];
      float range;
      int ci = cell_of(p.x(), p.y(), &range);
      if (ci < 0) continue;
      const float sz = thr(src == kStereoSrc && in.stereo_fB > 0.f ? 1 : 0, ci % nk, kThrSigmaZ);
      const float res = s.n.dot(p) + s.d;
      if (std::fabs(res) > std::max(3.f * s.rms_m, P.noise_sigmas * sz) + 0.01f) continue;
      const float rn = s.n.dot(ray);
      if (std::fabs(rn) >= 0.2f * len) {
        p = c + (-(s.n.dot(c) + s.d) / rn) * ray;
        ci = cell_of(p.x(), p.y(), &range);
        if (ci < 0) continue;
      }
      const float hgt = pl.n.dot(p) + pl.d;
      visit(L - 1, p, ci / nk, ci % nk, range, hgt);
    }
  }
}

// Whether the space below a head-band surface's sample at (b, k), height hgt, is seen free: the
// floor below it returned (the rays under a free counter's front edge reach it; a cabinet below
// hides it, and what is not seen is not free) and no body point lies between head_free_below_m
// and its underside within head_min_depth_m in range (the cells' z_upper_min: the lowest body
// point above head_free_below_m).
bool Frame::free_below(int b, int k, float hgt) const {
  const Cell* col = &ws.cells[static_cast<std::size_t>(b * nk)];
  if (col[k].n_ground < P.min_points) return false;
  const int behind = std::max(1, static_cast<int>(std::ceil(P.head_min_depth_m * inv_dr - 1e-4f)));
  for (int j = std::max(0, k - behind); j <= std::min(nk - 1, k + behind); ++j) {
    const Cell& cl = col[j];
    if (cl.n_body - cl.n_low >= P.min_points && cl.z_upper_min < hgt - kPlaneBelowMargin)
      return false;
  }
  return true;
}

void Frame::fold_planes() {
  out.plane_objects = 0;
  if (!P.use_planes || !in.planes || in.planes->status != Status::Ok || in.planes->planes.empty() ||
      in.planes->labels.empty() || !classify_planes())
    return;
  const std::size_t unb = static_cast<std::size_t>(nb);
  ws.plane_body.assign(unb, kInf);
  ws.plane_head.assign(unb, kInf);
  ws.plane_drop.assign(unb, kInf);
  ws.plane_drop_z.assign(unb, 0.f);
  ws.plane_votes.assign(static_cast<std::size_t>(PlaneSegmenter::kMaxPlanes * kMaxObstacles), 0);
  bool head_cand = false;
  for_plane_samples([&](int o, const Eigen::Vector3f& p, int b, int k, float range, float hgt) {
    PlaneAccumulator& a = ws.plane_acc[static_cast<std::size_t>(o)];
    const std::size_t ub = static_cast<std::size_t>(b);
    if (a.kind == kPlaneDrop) {
      if (!(hgt < -P.dropoff_depth_m)) return;
      // The surface's near part is hidden by the edge: the ray to a sample crossed the ground's
      // level at range x h / (h - hgt), and the nearest such crossing is the edge (at most: where
      // the view's lower edge or a body hides more of it, the crossing lies farther).
      const float edge = range * c_height / (c_height - hgt);
      if (edge > d2) return;
      if (edge < ws.plane_drop[ub]) {
        ws.plane_drop[ub] = edge;
        ws.plane_drop_z[ub] = hgt;
      }
    } else {
      if (hgt < P.body_min_height_m || hgt > body_top || range > d2) return;
      ws.plane_body[ub] = std::min(ws.plane_body[ub], range);
      if (a.kind == kPlaneHeadCand) {
        head_cand = true;
        a.n_free += free_below(b, k, hgt);
      }
      const std::int16_t lab = ws.label[static_cast<std::size_t>(b * nk + k)];
      if (lab > 0) ++ws.plane_votes[static_cast<std::size_t>(o * kMaxObstacles + lab - 1)];
    }
    ++a.n;
    a.r_min = std::min(a.r_min, range);
    a.r_max = std::max(a.r_max, range);
    a.z_min = std::min(a.z_min, hgt);
    a.z_max = std::max(a.z_max, hgt);
    const float bearing = atan2_deg(p.x(), p.y());
    if (bearing < a.from) {
      a.from = bearing;
      a.xl = p.x();
      a.yl = p.y();
    }
    if (bearing > a.to) {
      a.to = bearing;
      a.xr = p.x();
      a.yr = p.y();
    }
  });
  if (head_cand) {
    // Overhangs: the nearest sample per bin with nothing below it, of the surfaces that are mostly
    // free below.
    bool any_head = false;
    for (PlaneAccumulator& a : ws.plane_acc) {
      if (a.kind != kPlaneHeadCand) continue;
      const bool head =
          a.n > 0 && static_cast<float>(a.n_free) >= kPlaneFreeFraction * static_cast<float>(a.n);
      a.kind = head ? kPlaneHead : kPlaneBody;
      any_head |= head;
    }
    if (any_head)
      for_plane_samples([&](int o, const Eigen::Vector3f&, int b, int k, float range, float hgt) {
        if (ws.plane_acc[static_cast<std::size_t>(o)].kind != kPlaneHead) return;
        if (hgt < head_bottom || hgt > body_top || !free_below(b, k, hgt)) return;
        float& h = ws.plane_head[static_cast<std::size_t>(b)];
        h = std::min(h, range);
      });
  }
  // The scan: distances only come nearer, and an unknown bin stays unknown (a surface says nothing
  // about what its segmentation missed). A drop-off edge only before the bin's nearest body (the
  // rays to a fall behind it cross the ground's level beyond the body: no edge distance).
  for (std::size_t b = 0; b < unb; ++b) {
    out.scan.body[b] = std::min(out.scan.body[b], ws.plane_body[b]);
    out.scan.head[b] = std::min(out.scan.head[b], ws.plane_head[b]);
    if (ws.plane_drop[b] < out.scan.dropoff[b] && ws.plane_drop[b] < out.scan.body[b]) {
      out.scan.dropoff[b] = ws.plane_drop[b];
      ws.drop_bottom[b] = std::min(ws.drop_bottom[b], ws.plane_drop_z[b]);
    }
  }
  plane_objects(static_cast<int>(ws.found.size()));
}

// Body and head surfaces as objects: merged into the histogram objects their samples lie in (the
// same thing is reported once: a wall the histogram cut in two at a door frame is one), else an
// object of their own. Drop-off surfaces are in the scan's drop-off edges, from which
// find_dropoffs makes the drop-off objects.
void Frame::plane_objects(int n_hist) {
  // alias[j] == j: object j stands; else it was merged into alias[j] (a chain ends at one that
  // stands).
  std::array<int, kMaxObstacles> alias{};
  for (int j = 0; j < kMaxObstacles; ++j) alias[static_cast<std::size_t>(j)] = j;
  const int np = std::min(static_cast<int>(in.planes->planes.size()), PlaneSegmenter::kMaxPlanes);
  for (int o = 0; o < np; ++o) {
    const PlaneAccumulator& a = ws.plane_acc[static_cast<std::size_t>(o)];
    if (a.kind == 0 || a.kind == kPlaneDrop || a.n < P.min_points) continue;
    const PlanarSurface& s = in.planes->planes[static_cast<std::size_t>(o)];
    Obstacle ob;
    ob.kind = a.kind == kPlaneHead ? HazardKind::Head : HazardKind::Body;
    ob.from_deg = a.from;
    ob.to_deg = a.to;
    ob.bearing_deg = 0.5f * (a.from + a.to);
    ob.distance_m = a.r_min;
    ob.width_m = std::hypot(a.xr - a.xl, a.yr - a.yl);
    // A step up stands on the ground (its riser); a wall or front spans its own heights, cut to
    // the body band's top; a table top or a shelf is the surface itself.
    ob.bottom_m = s.role == PlaneRole::StepUp                   ? 0.f
                  : s.orientation == PlaneOrientation::Vertical ? std::max(0.f, s.bottom_m)
                                                                : a.z_min;
    ob.top_m = std::min(
        body_top,
        std::max(a.z_max, s.orientation == PlaneOrientation::Vertical ? s.top_m : a.z_max));
    ob.source = in.kind;
    // The histogram objects that hold this surface's samples (an object merged into another by an
    // earlier surface votes for that one).
    const std::int32_t* votes = &ws.plane_votes[static_cast<std::size_t>(o * kMaxObstacles)];
    std::array<std::int32_t, kMaxObstacles> share{};
    for (int j = 0; j < n_hist; ++j) {
      int root = j;
      while (alias[static_cast<std::size_t>(root)] != root)
        root = alias[static_cast<std::size_t>(root)];
      share[static_cast<std::size_t>(root)] += votes[j];
    }
    int total = 0, best = -1;
    for (int j = 0; j < n_hist; ++j) {
      const std::int32_t v = share[static_cast<std::size_t>(j)];
      if (static_cast<float>(v) < kPlaneJoinShare * static_cast<float>(a.n)) continue;
      total += v;
      if (best < 0 || v > share[static_cast<std::size_t>(best)]) best = j;
    }
    ++out.plane_objects;
    if (best >= 0 && static_cast<float>(total) >= kPlaneSameShare * static_cast<float>(a.n)) {
      // The same thing: the object keeps its kind (the histogram's cells judged it) and takes the
      // surface's extent and the other objects of its kind holding it.
      Obstacle& t = ws.found[static_cast<std::size_t>(best)];
      float far = std::max(ws.found_far[static_cast<std::size_t>(best)], a.r_max);
      for (int j = 0; j < n_hist; ++j) {
        if (j == best || static_cast<float>(share[static_cast<std::size_t>(j)]) <
                             kPlaneJoinShare * static_cast<float>(a.n))
          continue;
        const Obstacle& m = ws.found[static_cast<std::size_t>(j)];
        if (m.kind != t.kind) continue;
        t.from_deg = std::min(t.from_deg, m.from_deg);
        t.to_deg = std::max(t.to_deg, m.to_deg);
        t.distance_m = std::min(t.distance_m, m.distance_m);
        t.width_m = std::max(t.width_m, m.width_m);
        t.bottom_m = std::min(t.bottom_m, m.bottom_m);
        t.top_m = std::max(t.top_m, m.top_m);
        far = std::max(far, ws.found_far[static_cast<std::size_t>(j)]);
        alias[static_cast<std::size_t>(j)] = best;
      }
      const float w0 = t.width_m;
      t.from_deg = std::min(t.from_deg, ob.from_deg);
      t.to_deg = std::max(t.to_deg, ob.to_deg);
      t.bearing_deg = 0.5f * (t.from_deg + t.to_deg);
      t.distance_m = std::min(t.distance_m, ob.distance_m);
      t.width_m =
          std::max({w0, ob.width_m,
                    2.f * t.distance_m * std::tan(0.5f * (t.to_deg - t.from_deg) / kRadToDeg)});
      t.bottom_m = std::min(t.bottom_m, ob.bottom_m);
      t.top_m = std::max(t.top_m, ob.top_m);
      ws.found_far[static_cast<std::size_t>(best)] = far;
    } else if (ws.found.size() < static_cast<std::size_t>(kMaxObstacles)) {
      ws.found.push_back(ob);
      ws.found_far.push_back(a.r_max);
    }
  }
  // Drop the merged objects (order kept: find_dropoffs sorts).
  std::size_t w = 0;
  for (std::size_t i = 0; i < ws.found.size(); ++i) {
    if (i < static_cast<std::size_t>(n_hist) && alias[i] != static_cast<int>(i)) continue;
    ws.found[w] = ws.found[i];
    ws.found_far[w] = ws.found_far[i];
    ++w;
  }
  ws.found.resize(w);
  ws.found_far.resize(w);
}

// Drop-offs: runs of adjacent bins whose edges lie at similar distances; then every object found,
// nearest first.
void Frame::find_dropoffs() {
  for (int b = 0; b < nb;) {
    const float e0 = out.scan.dropoff[static_cast<std::size_t>(b)];
    if (!(e0 < kInf)) {
      ++b;
      continue;
    }
    int b_end = b;
    float dmin = e0, bottom = ws.drop_bottom[static_cast<std::size_t>(b)], prev = e0;
    while (b_end + 1 < nb) {
      const float e = out.scan.dropoff[static_cast<std::size_t>(b_end + 1)];
      if (!(e < kInf) || std::fabs(e - prev) > P.dropoff_merge_m) break;
      ++b_end;
      prev = e;
      dmin = std::min(dmin, e);
      bottom = std::min(bottom, ws.drop_bottom[static_cast<std::size_t>(b_end)]);
    }
    if (ws.found.size() < static_cast<std::size_t>(kMaxObstacles)) {
      Obstacle o;
      o.kind = HazardKind::Dropoff;
      o.from_deg = from_deg + static_cast<float>(b) * P.bin_deg;
      o.to_deg = from_deg + static_cast<float>(b_end + 1) * P.bin_deg;
      o.bearing_deg = 0.5f * (o.from_deg + o.to_deg);
      o.distance_m = dmin;
      o.width_m = 2.f * dmin * std::tan(0.5f * (o.to_deg - o.from_deg) / kRadToDeg);
      o.bottom_m = bottom;
      o.top_m = 0.f;
      o.source = in.kind;
      ws.found.push_back(o);
      ws.found_far.push_back(dmin);
    }
    b = b_end + 1;
  }
  // Nearest first (insertion sort of both lists: at most kMaxObstacles, no allocation).
  for (std::size_t i = 1; i < ws.found.size(); ++i) {
    const Obstacle o = ws.found[i];
    const float f = ws.found_far[i];
    std::size_t j = i;
    for (; j > 0 && ws.found[j - 1].distance_m > o.distance_m; --j) {
      ws.found[j] = ws.found[j - 1];
      ws.found_far[j] = ws.found_far[j - 1];
    }
    ws.found[j] = o;
    ws.found_far[j] = f;
  }
}

// Tracking: nearest obstacles first take the closest track of their kind within the gates.
void Frame::track() {
  for (std::size_t i = 0; i < ws.found.size(); ++i) {
    Obstacle& o = ws.found[i];
    int best = -1;
    float best_cost = kInf;
    for (std::size_t j = 0; j < st.tracks.size(); ++j) {
      const ObstacleDetector::Track& t = st.tracks[j];
      if (t.matched || t.last.kind != o.kind) continue;
      const float dd = std::fabs(t.last.distance_m - o.distance_m);
      const bool overlap = o.from_deg - P.track_gate_deg <= t.last.to_deg &&
                           t.last.from_deg - P.track_gate_deg <= o.to_deg;
      if (dd > P.track_gate_m || !overlap) continue;
      const float cost =
          std::fabs(t.last.bearing_deg - o.bearing_deg) / P.track_gate_deg + dd / P.track_gate_m;
      if (cost < best_cost) {
        best_cost = cost;
        best = static_cast<int>(j);
      }
    }
    if (best >= 0) {
      ObstacleDetector::Track& t = st.tracks[static_cast<std::size_t>(best)];
      o.id = t.last.id;
      t.last = o;
      t.far_m = ws.found_far[i];
      t.matched = true;
      ++t.seen_frames;
      t.seen_far |= o.distance_m >= P.memory_seen_far_m;
    } else if (st.tracks.size() < static_cast<std::size_t>(kMaxObstacles)) {
      o.id = st.next_id++;
      ObstacleDetector::Track t;
      t.last = o;
      t.far_m = ws.found_far[i];
      t.matched = true;
      t.seen_frames = 1;
      t.seen_far = o.distance_m >= P.memory_seen_far_m;
      st.tracks.push_back(t);
    } else {
      o.id = st.next_id++;  // untracked (track list full): a fresh id each frame
    }
    out.obstacles.push_back(o);
  }
}

// Memorised obstacles (went into the sensor's blind zone): reported with age > 0, and in the scan.
void Frame::remember() {
  for (const ObstacleDetector::Track& t : st.tracks) {
    if (t.matched) continue;
    out.obstacles.push_back(t.last);
    const int b0 = std::max(0, out.scan.bin_of(std::max(t.last.from_deg, out.scan.from_deg)));
    const float to = std::min(t.last.to_deg, out.scan.from_deg + out.scan.bin_deg * nb - 1e-3f);
    const int b1 = out.scan.bin_of(to);
    if (b1 < 0) continue;
    // A body below the view drifts outwards in bearing while the wearer walks on (it passes
    // beside them), into bins where it was never seen: every bin from its span to the edge of the
    // view on its side is unknown (its own bins keep the distance last seen).
    // With the motion known since before it was last measured, the moved memory holds it where it
    // went (recall_moved: judged bins as bodies, cut ones as bounds that keep their bins unknown):
    // its bins are not held unknown-somewhere-nearer. Holding those the memory did not reach too
    // (the bins outwards of it) cost hazard_room 0.04 of body within for no change in farther
    // (seeds 7 / 11 / 3: 0.005 / 0.010 / 0.010 either way).
    if (t.below_view && st.moved_frames > t.last.age_frames) continue;
    const int e0 = t.below_view && t.last.bearing_deg < 0.f ? 0 : b0;
    const int e1 = t.below_view && t.last.bearing_deg >= 0.f ? nb - 1 : b1;
    for (int b = e0; b <= e1; ++b) {
      const std::size_t i = static_cast<std::size_t>(b);
      if (t.below_view) {
        out.scan.unknown[i] = 1;  // somewhere nearer than last seen, below the view
        if (b >= b0 && b <= b1) out.scan.body[i] = std::min(out.scan.body[i], t.last.distance_m);
        continue;
      }
      float& slot = t.last.kind == HazardKind::Dropoff ? out.scan.dropoff[i]
                    : t.last.kind == HazardKind::Head  ? out.scan.head[i]
                                                       : out.scan.body[i];
      slot = std::min(slot, t.last.distance_m);
      if (t.last.kind != HazardKind::Dropoff) {
        out.scan.body[i] = std::min(out.scan.body[i], t.last.distance_m);
        out.scan.unknown[i] = 0;
      }
    }
  }
}

// Grower barrier at the sample grid, each sample covering its step x step block.
void Frame::write_barrier() {
  const std::int32_t* s = ws.sample_cell.data();
  int n = 0;
  for (int v = 0; v < K.height; v += step) {
    for (int u = 0; u < K.width; u += step, ++s) {
      if (*s < 0 || !(ws.flags[static_cast<std::size_t>(*s)] & kBar)) continue;
      for (int dv = 0; dv < step && v + dv < K.height; ++dv) {
        std::uint8_t* row = out.barrier.ptr<std::uint8_t>(v + dv);
        for (int du = 0; du < step && u + du < K.width; ++du) row[u + du] = 255;
      }
      ++n;
    }
  }
  out.barrier_px = n * step * step;
}

}  // namespace

void ObstacleDetector::operator()(const Input& in, Workspace& ws, State& st, Result& out) const {
  const Params& P = params_;
  const CameraIntrinsics& K = in.K;
  check_input(P, in);
  // Scan geometry from the intrinsics.
  const BearingRange br = nominal_bearings(K.fx, K.cx, K.width);
  const int nb =
      std::min(kMaxBins, static_cast<int>(std::ceil((br.to_deg - br.from_deg) / P.bin_deg)));
  const int nk =
      std::min(kMaxRangeBins, static_cast<int>(std::ceil(P.max_range_m / P.range_bin_m)));
  out.scan.reset(nb, br.from_deg, P.bin_deg);
  out.obstacles.clear();
  out.obstacles.reserve(2 * kMaxObstacles);
  out.barrier_px = 0;
  out.valid_samples = 0;
  out.plane_objects = 0;
  if (P.write_barrier) {
    out.barrier.create(K.height, K.width, CV_8UC1);
    detail::zero(out.barrier);
  }
  if (st.tracks.capacity() < static_cast<std::size_t>(kMaxObstacles))
    st.tracks.reserve(kMaxObstacles);
  for (Track& t : st.tracks) {
    t.matched = false;
    t.last.bearing_deg -= in.yaw_change_deg;
    t.last.from_deg -= in.yaw_change_deg;
    t.last.to_deg -= in.yaw_change_deg;
  }
  age_edges(P, in, nb, br.from_deg, st);
  move_remembered(P, in, st);
  // Frames that cannot be judged: every bin unknown, no obstacles (tracks age).
  if (in.status != Status::Ok || in.plane == nullptr || !in.limits.known) {
    out.status = in.status != Status::Ok ? in.status
                 : in.plane == nullptr   ? Status::NoGround
                                         : Status::StaleImu;
    age_tracks(P, in, st);
    return;
  }
  if (!ws.buffers) ws.buffers = std::make_unique<Workspace::Buffers>();
  Frame f(P, in, *ws.buffers, st, out, nb, nk, br.from_deg);
  // 1. Thresholds per range bin; 2. the sample grid into cells; 3. expected returns.
  f.build_thresholds();
  f.sensor_blocks();
  const int valid = f.sample_cloud();
  out.valid_samples = valid;
  f.expected_returns();
  // 4. Each bearing bin judged.
  ws.buffers->flags.resize(static_cast<std::size_t>(nb * nk));
  std::fill(ws.buffers->flags.begin(), ws.buffers->flags.end(), std::uint8_t{0});
  ws.buffers->drop_bottom.resize(static_cast<std::size_t>(nb));
  for (int b = 0; b < nb; ++b) f.flag_cells(b);
  // Sensor depth only: with stereo noise a few body points beside an object are as often
  // mismatches (hazard_stairs dual, 12 frames: false near 0.14 -> 0.20 with it; hazard_room stereo
  // 0 -> 0.02).
  if (P.edge_min_points > 0 && in.kind == HazardSource::Depth) f.widen_edges();
  f.find_falls(P.edge_min_points > 0);
  ws.buffers->below_new.assign(static_cast<std::size_t>(nb), std::uint8_t{0});
  for (std::vector<float>* v : {&ws.buffers->bin_body, &ws.buffers->bin_top, &ws.buffers->bin_d1,
                                &ws.buffers->bin_u0, &ws.buffers->bin_u1})
    v->resize(static_cast<std::size_t>(nb));
  ws.buffers->bin_state.resize(static_cast<std::size_t>(nb));
  ws.buffers->bin_recall_near.assign(static_cast<std::size_t>(nb), kInf);
  ws.buffers->bin_bound.assign(static_cast<std::size_t>(nb), kInf);
  for (int b = 0; b < nb; ++b) f.judge_bin(b);
  f.recall_moved();
  f.hold_below();
  // 5. Objects, drop-offs, tracking and memory.
  f.find_objects();
  f.fold_planes();
  f.find_dropoffs();
  f.track();
  age_tracks(P, in, st);
  f.remember();
  // 6. The grower's barrier.
  if (P.write_barrier) f.write_barrier();
  out.status = valid > 0 ? Status::Ok : Status::InsufficientDepth;
  if (valid == 0) {
    // No depth at all: nothing can be judged, whatever coverage said.
    std::fill(out.scan.unknown.begin(), out.scan.unknown.end(), std::uint8_t{1});
  }
}

}  // namespace trav
