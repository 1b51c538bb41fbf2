#pragma once
/// \file obstacle_detector.hpp
/// What stands in the way of the walker: body obstacles, head-level overhangs
/// and drop-offs, as an obstacle list and a virtual scan (DESIGN.md, "Contracts
/// for what comes after the ground").
///
/// Method: histogram segmentation in a polar occupancy grid of the world frame
/// (Sound of Vision's "histogram segmentation", done on the world cloud rather
/// than on the disparity image so that heights come from the ground plane).
/// Every `sample_step`-th pixel is put in a cell (bearing bin x range bin) and
/// counted by height band above the ground plane:
///  - body: [body_min_height_m, h + body_above_camera_m] (h = camera height
///  above the plane);
///  - head band: [h - head_below_camera_m, h + body_above_camera_m], with the
///  cell's lowest point
///    above head_free_below_m (an overhang has free space below it down to 0.5
///    m);
///  - ground: |height| <= ground tolerance; below: height < -dropoff_depth_m.
/// Thresholds widen with the depth noise of each point's source (sensor: a + b
/// z^2; stereo: z^2 sigma_d / (f B)) mapped to a height error (x h / slant
/// range), so noise on distant ground is neither an obstacle nor a drop-off.
/// Filled depth (DepthSource::Filled) is never counted: an interpolation is no
/// evidence of an obstacle. A cell is occupied only with enough points (support
/// scaled with 1 / range: a surface of fixed size covers fewer pixels farther
/// away), so dropouts and flying pixels make no phantom obstacles.
///
/// Every sample (with or without depth) is also cast onto the ground plane
/// along its ray: the cell it lands in *expected* a return there. Coverage
/// (measured / expected) decides whether a bin can be judged, and a run of
/// expected-but-missing returns right after measured ground ("the ground ends
/// early inside the depth range") is a drop-off edge, like ground points below
/// the plane.
///
/// Per bin: nearest body (any occupied body cell), nearest overhang (a run of
/// head cells, not just behind a body cell of the same bin -- the top of a tall
/// box seen from above is no overhang -- at least head_min_depth_m deep),
/// nearest drop-off edge (the last ground before the fall, below-ground points
/// counted where their ray crosses the plane's level; an edge below the view is
/// at most d1 away and comes nearer from where it was last seen). Objects:
/// 8-connected components of the occupied cells (body and head separately),
/// drop-offs as runs of adjacent bins with edges at similar distance. Tracking
/// over frames (caller-owned State): stable ids by kind, bearing and distance
/// gating; an obstacle measured at >= memory_seen_far_m that disappears within
/// memory_margin_m of the nearest distance the sensor sees for its kind (the
/// sensor's min range; d1 for drop-offs) is kept for memory_frames frames with
/// age_frames > 0, its bearing turned by the IMU's yaw change (Sound of
/// Vision's "memorising").
///
/// Unknown: every bin of a frame whose input status is not Ok, whose ground
/// plane is missing or whose encodable limits are unknown (stale IMU); else a
/// bin without an obstacle is unknown unless at least min_coverage of the
/// samples expected on the ground between d1 and d2 (or the drop-off) returned
/// depth. Nothing outside the encodable space is ever reported free. Fused
/// depth: a stereo point where the depth sensor returned nothing around it is
/// not counted within the sensor's range (the sensor would have seen it) and
/// weighs less beyond it.
///
/// Planar surfaces (optional, Input::planes from PlaneSegmenter on the same cloud and ground; Sound
/// of Vision's indoor "planar-surface detection and combination into objects"), each sample
/// projected onto its fitted plane along its ray (the fit removes the depth noise):
///  - vertical surfaces (walls, cabinet fronts, door leaves) are body: their samples between
///    body_min_height_m and h + body_above_camera_m give each bin's nearest body;
///  - horizontal surfaces between body_min_height_m and h + body_above_camera_m (a step up of at
///    least 0.15 m, table tops, shelves) are body; one in the head band is a head overhang when
///    it is at least head_min_depth_m deep and the space below most of its samples is seen free:
///    the floor below them returned depth (what is not seen is not free: a cabinet below a
///    counter hides it) and no body point lies between head_free_below_m and the surface within
///    head_min_depth_m in range;
///  - horizontal surfaces wholly below the ground by more than dropoff_depth_m (a tread down, the
///    bottom of a hole, a sunken floor) are a drop-off: the edge on a bearing is where the ray to
///    the surface's nearest sample crossed the ground's level (the edge occludes the surface's
///    near part), before the bin's first standing body.
/// They only lower the scan's distances (never turn an unknown bin known). A body or head surface
/// whose samples lie mostly (>= 1/2) in the cells of histogram objects is merged into them (the one
/// holding most takes its extent and absorbs the others holding >= 1/10 of it: one wall, one
/// object), else it is an object of its own; both are tracked like the others. Drop-off surfaces
/// become drop-off objects through the scan's edges. Step ups lower than body_min_height_m are no
/// body by the contract and are not reported.
///
/// The stage also writes a barrier mask for the SeededRegionGrower: samples
/// whose ground position lies in a standing obstacle's cell, or beyond a
/// drop-off edge. docs/stages/obstacles.md.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/depth_odometry.hpp"
#include "traversable/export.hpp"
#include "traversable/hazards.hpp"
#include "traversable/plane_segmenter.hpp"
#include "traversable/types.hpp"

namespace trav {

class TRAV_EXPORT ObstacleDetector {
 public:
  static constexpr int kMaxBins = 180;       ///< bearing bins
  static constexpr int kMaxRangeBins = 400;  ///< range bins
  static constexpr int kMaxObstacles = 64;   ///< capacity of the obstacle list and the tracks

  struct Params {
    float bin_deg = 2.f;       ///< deg, (0, 10]: width of a scan bin
    float range_bin_m = 0.1f;  ///< m, [0.02, 0.5]: depth of a histogram cell
    float max_range_m = 10.f;  ///< m, (0, 40]: histogram extent (d2 of the frame caps reports)
    int sample_step = 2;       ///< px, 1..4: every this-many-th pixel in u and v is read
    /// m, (0, 1): lowest surface that counts as a body obstacle (DESIGN.md:
    /// 0.15)
    float body_min_height_m = 0.15f;
    /// m, [0, 1]: highest body surface above the camera (DESIGN.md: h + 0.3)
    float body_above_camera_m = 0.3f;
    /// m, (0, 2] (and below h): head band starts this far below the camera (DESIGN.md: h -
    /// 0.5)
    float head_below_camera_m = 0.5f;
    /// m, [body_min_height_m, 2]: an overhang has no surface between this and
    /// its underside
    float head_free_below_m = 0.5f;
    /// m, [0, 1]: an overhang reaches at least this far beyond anything standing below it
    /// (DESIGN.md's "at least 0.15 m deep", read as the simulator's truth reads it: the top of a
    /// tall box or a shelf on a cabinet is no overhang; a hanging sign with nothing below is)
    float head_min_depth_m = 0.15f;
    /// m, [0, 1]: a bin's nearest body whose lowest point seen is within this of the lower edge of
    /// the view at its range (or in the image's two lowest sample rows) may reach nearer out of
    /// view: the bin keeps the distance seen and is unknown
    float cut_margin_m = 0.1f;
    /// m, [0, 1]: a cut body (cut_margin_m) is reported after all, at its distance seen less the
    /// lean margin below, when its face is seen to rise vertically at least this far from its
    /// lowest point seen: every 0.05 m height slice up to here holds points (the third nearest of
    /// the bin's points in the slice) no farther than the lowest slice's + the lean allowance. A
    /// vertical face (a bin, a cabinet, a pole) whose lowest part is out of view comes no nearer
    /// below it; a horizontal surface (a chair seat, a table top, a carton's top) spans one slice
    /// and stays unknown. 0: off (every cut body unknown)
    float cut_face_min_m = 0.2f;
    /// m, [0, 0.2]: the lean allowance of a cut face (widened to 2 depth sigmas of its range): the
    /// lowest slice may lie this much nearer than the slices above it over cut_face_min_m. The
    /// face is extrapolated at that lean down to body_min_height_m: the report comes nearer by
    /// lean x (lowest height seen - body_min_height_m) / cut_face_min_m
    float cut_face_lean_m = 0.03f;
    /// m, [0, 1]: ...a cut face whose extrapolated margin exceeds this stays unknown
    float cut_face_max_margin_m = 0.1f;
    /// 0..300: a cut face is not reported in a bin whose nearest body receded (was measured
    /// nearer by more than max(0.1 m, 3 depth sigmas) in one of the 3 frames before, or vanished)
    /// or was a cut body that is no vertical face, in the last this-many frames: what was nearer
    /// may have gone below the view (the seat of a chair in front of its back, the near part of a
    /// carton). 45 = blind_memory_frames' 1.5 s
    int cut_recede_frames = 45;
    /// m, [0, 1]: a bin's nearest body whose top was at most this far above the lower edge of the
    /// view at its range, and that receded (as for cut_recede_frames), went below the view: the
    /// bin is unknown (keeping the distance last seen) for as long as the body memory of
    /// blind_memory_frames would hold it, per bin: a walker at walk_frames_per_m takes
    /// d sin(E - |bearing|) / sin(E) m to carry it out of the scan. The per-bin form of the blind
    /// memory, for an object whose track does not vanish (its outer bins sink below the view
    /// while its inner ones are measured) or does not survive to vanish. 0: off (the default:
    /// with 0.15 hazard_room's dangerous error falls 0.038 -> 0.012, but the hanging sign's head
    /// bins behind the sunken carton go unknown with it, head detected 0.98 -> 0.81;
    /// docs/stages/obstacles.md)
    float recede_clearance_m = 0.f;
    /// [0, min_points]: a cell with at least this many body points beside an occupied cell of the
    /// next bin (range within one cell) is occupied too: an object's edge that only clips a bin
    /// (0: off). Sensor depth only (Input::kind Depth): with stereo noise such points beside an
    /// object are as often mismatches
    int edge_min_points = 3;
    /// samples, [0, 4]: a standing body whose points come within this many sample steps
    /// (sample_step / fx rad each) of its bin's edge may reach into the next bin, leaving no point
    /// there: a judged next bin reports no farther than that body's nearest point in the cell
    /// (lateral spill; 0: off). Sensor depth only (Input::kind Depth), like edge_min_points
    float edge_spill_samples = 1.f;
    /// samples, [0, 16]: on stereo depth (Input::kind Stereo), a body whose points come within
    /// this many sample steps of its bin's edge, beside a judged bin that reads farther by more
    /// than a cell and four depth sigmas, leaves that bin unknown (edge doubt): the edge's place
    /// is as uncertain as the matcher's support, and the few points beside it are as often
    /// mismatches (so they do not report it near, as the lateral spill does). Not where that bin's
    /// own body reaches the shared edge as near (a surface going on across it), nor where its
    /// drop-off or overhang is nearer than the edge (0: off)
    float edge_doubt_samples = 1.f;
    /// Look for a drop-off behind the bin's first standing body too (up to the next), where ground
    /// of the wearer's level is seen again behind it before the fall (a waste bin in front of a
    /// stage's edge); the edge itself is never reported hidden behind the body
    bool dropoff_beyond_body = true;
    /// m, (0, 1): the ground falls away by more than this at a drop-off
    /// (DESIGN.md: 0.10)
    float dropoff_depth_m = 0.10f;
    /// m, (0, body_min_height_m): |height| within this is ground (before noise
    /// widening)
    float ground_tol_m = 0.05f;
    /// [0, 10]: thresholds are widened to this many height-noise sigmas of the
    /// point's depth source
    float noise_sigmas = 3.f;
    float depth_noise_a_m = 0.002f;       ///< m, [0, 1]: sensor depth noise sigma = a + b z^2
    float depth_noise_b_per_m = 0.0014f;  ///< 1/m, [0, 1] (Khoshelham & Elberink 2012: ~0.0014)
    /// [1, 1000]: an occupied cell needs at least max(min_points, min_points_at_1m /
    /// range) samples. A surface 0.3 m tall across a 2 deg bin puts ~700 /
    /// range samples (fx 525, step 2) in its cells, so 40 / range keeps a
    /// factor > 10 for real obstacles; 6: a far cell of ground holds only 5-30
    /// samples, and 3 noisy ones in it made phantoms (stereo at 6.5 m, tests).
    int min_points = 6;
    float min_points_at_1m = 40.f;  ///< [0, 10000] (at sample_step 2; scaled by (2 / step)^2)
    /// [0, 1): ...and when it has too few body points above head_free_below_m,
    /// its low body points must be at least this fraction of its low, ground
    /// and below-ground points (the noise tail of a cell of ground is a small
    /// fraction of it; a low obstacle fills its cells)
    float min_body_fraction = 0.25f;
    /// m, [0, 2]: gap in range bridged when grouping cells into one object
    float merge_gap_m = 0.2f;
    /// (0, 1]: a cell of ground is observed when this fraction of the samples
    /// expected on it returned depth (or hit something nearer)
    float min_coverage = 0.5f;
    /// m, [0, 2]: a bin without an obstacle is judged when the unobserved cells
    /// between d1 and its far limit (d2, or its drop-off edge) add up to at
    /// most this length (an obstacle deeper than this in an unobserved stretch
    /// would be missed)
    float max_unobserved_m = 0.3f;
    int min_expected = 8;  ///< [1, 10000]: ...and at least this many samples were expected
    /// m, [0.1, 5]: a run of missing returns at least this long right after
    /// measured ground, inside the depth range, is a drop-off edge (the ground
    /// ends early)
    float ground_end_gap_m = 0.5f;
    float ground_end_max_coverage = 0.15f;  ///< [0, 1): ...with at most this fraction returned
    /// [0, 0.5]: a bin's body distance is this quantile of the ranges of its
    /// nearest object's points within four depth sigmas (0: the nearest point;
    /// depth noise puts single points several sigma in front of a surface)
    float near_quantile = 0.05f;
    /// [0, 1): a sample without depth is expected to return only where its
    /// ground point lies within (1 - range_margin) x the depth range's far end
    /// (d2)
    float range_margin = 0.1f;
    /// m, [0, 2]: drop-off edges of adjacent bins within this are one drop-off
    /// object
    float dropoff_merge_m = 0.4f;
    // Tracking.
    float track_gate_deg = 8.f;      ///< deg, (0, 90]: bearing gate of a track match
    float track_gate_m = 0.6f;       ///< m, (0, 5]: distance gate of a track match
    int memory_frames = 20;          ///< 0..300: frames a memorised obstacle is kept (0 disables)
    float memory_seen_far_m = 1.0f;  ///< m, [0, 40]: memorised only when once measured this far
    float memory_margin_m = 0.5f;    ///< m, [0, 5]: ...and last seen this close to its blind limit
    /// 0..300: frames a standing body that vanished below the lower edge of the view (last seen
    /// within memory_margin_m of the range where the view's edge passes above its top: d1 of its
    /// bearing x (1 - top / h)) keeps its bins unknown. Without a known motion its distance is
    /// anywhere nearer; the bins must not read clear (a carton walked into the blind zone below
    /// the view): 45 = 1.5 s, the time a 1 m/s walker takes to pass an object seen last at 1.5 m.
    /// Not applied where the motion has been known since it was last measured (the moved memory
    /// holds it: moved_memory_frames)
    int blind_memory_frames = 45;
    /// 1..100: ...when it was measured in at least this many frames (a one-frame phantom is not
    /// remembered)
    int blind_memory_min_seen = 3;
    /// frames per metre, [1, 300]: the walking pace the memories assume without a known motion
    /// (in a frame whose Input::motion is unknown), 30 = 1 m/s at 30 fps, the pace
    /// blind_memory_frames' 45 frames assume (1.5 m). A body below the view is remembered at most
    /// for the frames a walker takes to carry it out of the scan's bearings (walking straight on,
    /// its inner edge reaches the outermost bin's edge after d sin(E - |inner|) / sin(E) m, E that
    /// edge's bearing: an object that left through the side of the view is beside the wearer, in no
    /// bin). A drop-off edge that went below the view is reported at min(the bound d1, its distance
    /// last seen - the distance walked towards its bearing since) for memory_frames: per frame the
    /// known motion's step along the bearing (never less than 0) plus moved_drift_m, or 1 /
    /// walk_frames_per_m where the motion is not known (a slower walker is warned nearer than the
    /// edge is, never farther)
    float walk_frames_per_m = 30.f;
    /// 0..300: frames a body measured in a judged bin is remembered, moved each frame with the
    /// odometry (Input::motion), once it has gone below the lower edge of the view (or nearer than
    /// the sensor's minimum range): its bins report it at its moved distance, as known, instead
    /// of unknown-somewhere-nearer (the blind memory's rule, which still applies whenever the
    /// motion is not known). A frame without a known motion forgets it all. 0: off
    int moved_memory_frames = 45;
    /// m per frame, [0, 0.1]: a remembered body (and a drop-off edge below the view) is reported
    /// this much nearer for every frame since it was measured (the odometry's error adds up: 1.8 mm
    /// a frame median, 4-9 mm at the 90th percentile on the structure sensor, sim:hazard_room and
    /// hazard_street)
    float moved_drift_m = 0.003f;
    /// px, 4..64: fused depth: the sensor's coverage is judged in blocks of this size, over the
    /// 3 x 3 blocks around a stereo point
    int fused_sensor_block_px = 16;
    /// [0, 1): ...a stereo point within the sensor's range is contradicted where fewer than this
    /// fraction of the samples of those blocks have sensor depth (the sensor's holes on a surface
    /// it sees are small; where it returned nothing in range, there is nothing in range: the
    /// stairwell of hazard_stairs, whose far steps stereo put 1-2 m too near, 0.5-0.8 m above the
    /// floor; an IR-dark surface is then unseen, and its bins unknown, not clear)
    float fused_min_sensor_fraction = 0.1f;
    /// [1, 100]: ...and beyond the sensor's range such a stereo point is unvouched: it counts
    /// 1 / this towards a cell's support (4: a real surface fills its cells with tens of times the
    /// support, a patch of mismatches just passes it)
    float fused_weak_support_factor = 4.f;
    /// (0, 1]: passive stereo depth only (Input::kind Stereo, Input::stereo_passive): a bin is
    /// unknown (keeping its distances) when, in a range cell nearer than its nearest body (or d2)
    /// by more than 2 range cells, at least min_expected of the samples whose rays cross the head
    /// band there (h - head_below_camera_m to h + body_above_camera_m) returned no measured depth
    /// and they are more than this fraction of all such rays. A stereo matcher returns nothing on a
    /// thin, weakly textured object at head height (hazard_street, passive pair: the branch at 3.3
    /// m, 80-90 of ~85 samples per bin without depth); the ground then vouches for the bin and it
    /// reported what stands behind (farther 0.51). 1: off
    float head_unseen_max_fraction = 0.7f;
    /// Write the grower barrier (standing obstacles' cells and the ground
    /// beyond drop-offs).
    bool write_barrier = true;
    /// m, [0, 3]: a body cell bars the grower only when its lowest point is this
    /// close to the ground (standing on it; an overhang is the grower's
    /// head-clearance business)
    float barrier_max_bottom_m = 0.3f;
    /// [1, 100]: a cell bars the grower only with this many times the support (points of any
    /// height): 4 keeps every real obstacle of the tests and sim scenes (hundreds of points per
    /// cell) and leaves out cells of a few stereo mismatches (sim:corridor dual mode, 6 frames:
    /// recall without depth 0.83 with 1, 0.89 with 4, 0.92 without the barrier; expansion error
    /// 0.011 with either factor, 0.034 without; docs/stages/obstacles.md)
    float barrier_support_factor = 4.f;
    /// Fold the planar surfaces of Input::planes into the objects and the scan (the Pipeline runs
    /// PlaneSegmenter for it when true; Pipeline::Params::set_mode turns it on in stereo and dual
    /// mode, where it was measured to help)
    bool use_planes = false;
    /// m, (0, 0.2]: a surface whose rms residual exceeds this is not used (a noisy fit of stereo
    /// mismatches or of clutter is no evidence of a surface)
    float plane_max_rms_m = 0.03f;

    /// Lists every violated rule (empty when valid).
    std::vector<std::string> validate() const;
  };

  struct Input {
    const cv::Mat& cloud;  ///< CV_32FC3 world cloud (WorldFrameTransformer), NaN = no point
    /// CV_8UC1 DepthSource per pixel (same size), or nullptr: every point is
    /// sensor depth
    const cv::Mat* source = nullptr;
    /// ground plane, nullptr when lost (the scan is then all unknown)
    const Plane* plane = nullptr;
    const EncodableLimits& limits;  ///< of this frame; !known -> all unknown
    const CameraIntrinsics& K;      ///< colour intrinsics (bearings, rays)
    const Eigen::Matrix3f& R_world_camera;
    float camera_height_m = 1.5f;             ///< nominal rig height (the cloud's camera centre z)
    HazardSource kind = HazardSource::Depth;  ///< reported as each obstacle's source
    Status status = Status::Ok;               ///< the frame's status so far; not Ok -> all unknown
    float sensor_min_range_m = 0.4f;          ///< m: the depth sensor's nearest range (memorising)
    /// m: fused depth (kind Fused): the depth sensor's far limit (camera depth), 0 = not given.
    /// A stereo point nearer than it by 3 stereo sigmas, where the sensor returned (almost)
    /// nothing around it (fused_sensor_block_px), is contradicted by the sensor: not counted
    float sensor_max_range_m = 0.f;
    /// px*m: f * B of the stereo pair for the stereo noise model (0: no stereo)
    float stereo_fB = 0.f;
    float stereo_sigma_px = 0.2f;  ///< px: disparity noise of the matcher
    /// The stereo pair is passive (no projected pattern: the matcher returns nothing on weakly
    /// textured surfaces at any range, so a missing stereo return is no evidence of free space;
    /// Params::head_unseen_max_fraction). An active pair's dots texture everything in its range
    bool stereo_passive = false;
    float yaw_change_deg = 0.f;  ///< deg: heading turned right since the previous frame (IMU)
    /// The motion since the previous frame (DepthOdometry, known), or nullptr when it is not
    /// known: the memory of bodies below the view (Params::moved_memory_frames) is moved with it,
    /// and forgotten without it
    const DepthOdometry::Result* motion = nullptr;
    /// Planar surfaces of this frame (PlaneSegmenter on the same cloud, source map and ground
    /// plane), or nullptr: used when Params::use_planes. Their label grid must have the size
    /// ceil(H / planes_step) x ceil(W / planes_step)
    const PlaneSegmenter::Result* planes = nullptr;
    int planes_step = 4;  ///< px: the PlaneSegmenter's sample_step (its label grid's spacing)
  };

  struct Track {
    Obstacle last;            ///< last report (age_frames counts frames since measured)
    bool seen_far = false;    ///< once measured at >= memory_seen_far_m
    bool below_view = false;  ///< memorised because it went below the view (bins unknown)
    /// frames a below-view track is kept (blind_memory_frames, or fewer when it leaves the scan's
    /// bearings sooner)
    int below_frames = 0;
    float far_m = 0.f;    ///< m: the far end of what was last measured (its farthest cell)
    int seen_frames = 0;  ///< frames it was measured in
    bool matched = false;
  };
  /// A body remembered by its nearest face in one scan bin: the chord across the bin at its
  /// distance, in the current frame's world ground coordinates (x right, y forward, m).
  struct Remembered {
    float x0 = 0.f, y0 = 0.f, x1 = 0.f, y1 = 0.f;
    float top_m = 0.f;     ///< m: its top above the ground
    std::int32_t age = 0;  ///< frames since it was measured
    /// seen cut by the lower edge of the view: it reached at least this near (its bins become
    /// unknown, never judged, by it)
    bool bound = false;
  };
  static constexpr int kMaxRemembered = kMaxBins * 48;  ///< capacity of State::remembered
  /// Caller-owned tracking state (one per stream); reset() forgets every track.
  struct State {
    /// bodies measured, moved with the odometry (Params::moved_memory_frames)
    std::vector<Remembered> remembered;
    std::int32_t moved_frames = 0;  ///< frames the motion has been known in a row
    std::vector<Track> tracks;
    int next_id = 1;
    /// per scan bin: the drop-off edge's distance when last seen (m, inf none) and frames since,
    /// shifted with the yaw (yaw_residual_deg: the turn not yet a whole bin)
    std::vector<float> edge_seen_m;
    std::vector<std::int32_t> edge_age;
    /// per scan bin: the distance walked towards its bearing since the edge was last seen (m)
    std::vector<float> edge_walked_m;
    /// per scan bin, shifted with the yaw like the edges: the nearest body measured (m, inf none),
    /// its top's height above the lower edge of the view there (m) and frames since, frames since
    /// that body receded (cut_recede_frames); a body that receded below the view
    /// (recede_clearance_m): its distance last seen and the frames its bin stays unknown
    std::vector<float> body_seen_m, body_seen_clear_m, body_below_m;
    std::vector<std::int32_t> body_seen_age, body_recede_age, body_below_left;
    float yaw_residual_deg = 0.f;
    void reset() {
      tracks.clear();
      next_id = 1;
      remembered.clear();
      moved_frames = 0;
      edge_seen_m.clear();
      edge_age.clear();
      edge_walked_m.clear();
      body_seen_m.clear();
      body_seen_clear_m.clear();
      body_below_m.clear();
      body_seen_age.clear();
      body_recede_age.clear();
      body_below_left.clear();
      yaw_residual_deg = 0.f;
    }
  };
  /// Scratch buffers reused over frames: one per thread, caller-owned. Opaque (like
  /// StereoMatcher::Workspace): the polar histogram's cells and per-sample buffers are the stage's
  /// own layout, created on the first frame and reused (no allocation after warm-up).
  struct TRAV_EXPORT Workspace {
    struct Buffers;
    Workspace();
    ~Workspace();
    Workspace(Workspace&&) noexcept;
    Workspace& operator=(Workspace&&) noexcept;
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    std::unique_ptr<Buffers> buffers;  ///< created by the detector on first use
  };
  struct Result {
    Status status = Status::NotReady;
    std::vector<Obstacle> obstacles;  ///< measured and memorised, nearest first
    VirtualScan scan;
    int plane_objects = 0;  ///< objects from planar surfaces this frame (merged or on their own)
    cv::Mat barrier;        ///< CV_8UC1 255 = never grown into (colour size)
    int barrier_px = 0;
    int valid_samples = 0;      ///< samples with measured (not filled) depth
    float depth_reach_m = 0.f;  ///< m: camera depth the frame's farthest measurements reach
  };

  explicit ObstacleDetector(Params params);
  const Params& params() const { return params_; }
  /// Throws InputError when the cloud or the source map has the wrong type or
  /// size.
  void operator()(const Input& in, Workspace& ws, State& state, Result& out) const;

 private:
  Params params_;
};

}  // namespace trav
