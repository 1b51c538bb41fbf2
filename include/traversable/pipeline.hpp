#pragma once
/// \file pipeline.hpp
/// The traversable-area pipeline (Yang 2016): [depth enhancement ->] attitude -> world cloud ->
/// RANSAC ground -> encodable space -> obstacles, overhangs and drop-offs (ObstacleDetector) ->
/// walls beyond the depth range (VerticalPlaneBarrier) -> seeded region growing (barred by the
/// walls and by the obstacles' and drop-offs' cells) -> direction cues. Modes: structure (sensor
/// depth as it comes), or with the DepthEnhancer in front: structure + densification, stereo (depth
/// from the stereo pair), dual (stereo fused with sensor depth). With the enhancer, RANSAC sees
/// only *measured* depth (sensor or stereo); the grower sees the densified depth, whose filled
/// pixels are only used to check heights (safety rule 1). Composes the stages, owns their
/// workspaces and the per-stream state (attitude filter, previous plane, cue smoothing), and times
/// each stage.
///
/// Safety (DESIGN.md): a frame whose status is not Ok has an all-zero traversable mask and every
/// cue Unknown; nothing is ever reported traversable from data we do not have.

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "traversable/attitude_estimator.hpp"
#include "traversable/calibration.hpp"
#include "traversable/depth_enhancer.hpp"
#include "traversable/depth_odometry.hpp"
#include "traversable/direction_sonifier.hpp"
#include "traversable/door_announcer.hpp"
#include "traversable/door_detector.hpp"
#include "traversable/encodable_space.hpp"
#include "traversable/export.hpp"
#include "traversable/ground_ransac.hpp"
#include "traversable/log.hpp"
#include "traversable/obstacle_detector.hpp"
#include "traversable/plane_segmenter.hpp"
#include "traversable/seeded_region_grower.hpp"
#include "traversable/types.hpp"
#include "traversable/vdisparity_ground.hpp"
#include "traversable/vertical_plane_barrier.hpp"
#include "traversable/world_frame_transformer.hpp"

namespace trav {
namespace detail {
class HeadMemory;
}

/// Which stage finds the ground plane (params.yaml `ground.method`). VDisparity and CrossCheck need
/// a disparity image: they apply in stereo and dual mode; the structure modes always use RANSAC
/// (FrameResult::ground_check.method says which ran).
enum class GroundMethod : std::uint8_t {
  Ransac,      ///< GroundRansac on the world cloud of measured depth (every mode)
  VDisparity,  ///< VDisparityGround on the stereo disparity, its plane turned into the world frame
  /// both on the same frame; the frame is judged only when they agree (within
  /// ground_check_max_angle_deg and ground_check_max_height_m), with RANSAC's plane; a
  /// disagreement or a failure of either is Status::NoGround with the figures in `reason`.
  CrossCheck,
};
TRAV_EXPORT const char* to_string(GroundMethod m);  ///< "ransac", "vdisparity", "cross-check"
TRAV_EXPORT bool from_string(const std::string& text, GroundMethod& out);

class TRAV_EXPORT Pipeline {
 public:
  struct Params {
    AttitudeEstimator::Params attitude;
    WorldFrameTransformer::Params transform;
    GroundRansac::Params ransac;
    SeededRegionGrower::Params grow;
    /// Walls beyond the depth range: no-depth pixels that see a wall are barriers for the grower.
    VerticalPlaneBarrier::Params walls;
    DirectionSonifier::Params sonify;
    /// Obstacles, overhangs and drop-offs (params.yaml section `obstacles`); their cells bar the
    /// grower (write_barrier).
    ObstacleDetector::Params obstacles;
    /// How far the wearer walked since the previous frame (params.yaml section `odometry`): the
    /// ObstacleDetector moves its memory of bodies and drop-off edges below the view with it
    /// (Input::motion), and the head-clearance memory steps with it.
    DepthOdometry::Params odometry;
    /// Planar surfaces and doors (params.yaml section `doors`): off by default. Depth only: open
    /// and ajar doors, no closed ones (docs/stages/doors.md); costs ~1.7 ms of CPU a frame.
    bool detect_doors = false;
    PlaneSegmenter::Params planes;
    DoorDetector::Params doors;
    /// When the audio interface announces a door (params.yaml section `announce`). The Pipeline
    /// does not use it: RunLoop's DoorAnnouncer does, after each frame (docs/audio.md, "Doors").
    DoorAnnouncer::Params announce;
    /// [0, 1]: a frame with a smaller fraction of valid depth pixels is InsufficientDepth.
    float min_valid_depth_fraction = 0.02f;
    /// [0, 300]: frames a plane may be carried as the RANSAC prior (10 s at 30 fps); 0 disables it.
    int previous_plane_frames = 5;
    /// 1..2: the Pipeline's own steps on two threads of OpenCV's pool: the measured depth's
    /// per-pixel noise test on two bands of rows, the world cloud beside the measured-depth cloud,
    /// and after the ground the obstacles (with their planar surfaces) beside the off-plane stereo
    /// test and the wall barrier. The same result as 1. set_mode makes it 2 in stereo and dual
    /// mode (docs/performance.md).
    int num_threads = 1;
    /// Put the DepthEnhancer in front of the transformer (stereo/dual modes need it).
    bool use_enhancer = false;
    DepthEnhancer::Params enhancer;
    /// px, [0, 10] (or kAutoSigma, the default): disparity noise of the stereo matcher on good
    /// pixels. Stereo depth farther than 0.5 * grow.ground_height_tol_m * f * B / (sigma *
    /// camera_height) (its ground-height error would exceed half the tolerance) is not used to find
    /// or grow the ground; colour decides there. 0 uses all stereo depth. 0.2 for active IR pairs
    /// (measured: our matcher's robust disparity error is 0.14-0.17 px on the simulator's indoor
    /// floors at 0-5 m and 0.20-0.23 px on the Middlebury pairs); 0.3 for passive pairs (0.28-0.34
    /// px on the simulator's outdoor ground at 3-5 m, where the limit falls).
    /// docs/stages/depth_enhancer.md. kAutoSigma (the default): chosen from stereo.preset when the
    /// Pipeline is built, 0.3 for "passive" and 0.2 otherwise, so a params.yaml that only names the
    /// passive preset gets the passive figure; see effective_stereo_disparity_sigma_px().
    static constexpr float kAutoSigma = -1.f;
    float stereo_disparity_sigma_px = kAutoSigma;
    /// Per-pixel stereo noise (docs/stages/depth_enhancer.md, "Which enhanced depth the ground
    /// stages see"). The sigma above holds on good ground; on grass, on a road beside a kerb and
    /// at steps the matcher's robust disparity error is 3-5x larger (0.5-1.1 px on the simulator's
    /// verge_street, median still ~0), and the height test cannot tell a 0.12 m verge from the
    /// pavement. Each stereo pixel's own noise is estimated as stereo_noise_gain x the RMS, over a
    /// stereo_noise_window_px square, of the disparity's residual from its local mean (zero on a
    /// plane seen in a rectified pair, whose disparity is linear in the image); the pixel is used
    /// to find and grow the ground only while z * max(sigma, that) * camera_height / (f B) <= half
    /// the grower's ground tolerance, and with at least one stereo pixel per window row.
    /// stereo_noise_gain 0 turns the per-pixel test off (the depth limit above stays).
    int stereo_noise_window_px = 9;  ///< px, odd, [3, 31]
    float stereo_noise_gain = 1.5f;  ///< [0, 10]; 0 = off
    /// Off-plane stereo (docs/stages/depth_enhancer.md, "Off-plane stereo bars colour-only
    /// growth"): stereo depth too noisy for a per-pixel height still tells, averaged, a verge 0.12
    /// m up or a road 0.12 m down from the ground. The colour image is cut into square cells of
    /// stereo_offplane_cell_px; over each cell and its 8 neighbours the mean height above the plane
    /// of the stereo and filled pixels is taken, and where it is farther from the plane than
    /// stereo_offplane_height_m and than stereo_offplane_sigmas standard errors (the heights'
    /// spread over the window, counting one independent sample per stereo_offplane_support_px
    /// square: the matcher's error is correlated over its support), the cell's pixels without
    /// measured depth bar the grower (colour never grows there). The window needs stereo or filled
    /// depth on a quarter of its pixels, and its mean depth within stereo_offplane_depth_factor x
    /// the trusted stereo depth above (farther, whole windows of passive stereo are off by 0.3-0.6
    /// px). Stereo mode only; stereo_offplane_cell_px 0 turns it off. It only ever removes ground.
    int stereo_offplane_cell_px = 8;             ///< px, 0 (off) or [4, 32]
    float stereo_offplane_height_m = 0.06f;      ///< m, (0, 1]
    float stereo_offplane_sigmas = 3.f;          ///< [0, 10]
    int stereo_offplane_support_px = 5;          ///< px, [1, 31]
    float stereo_offplane_depth_factor = 1.25f;  ///< (0, 10], x the trusted stereo depth
    /// Far stereo in the grower (docs/stages/grower_and_sonifier.md, "Far stereo ends the
    /// occlusion shadow"). A stereo pixel the grower is not given (beyond the trusted depth, or
    /// rough) is "quiet" when stereo_shadow_clear_sigmas x its own height noise, z * max(sigma,
    /// stereo_noise_gain x its RMS) * camera_height / (f B), is at most stereo_shadow_clear_max_m.
    /// A quiet pixel within that tolerance of the plane counts as ground for the grower's
    /// occlusion shadow (SeededRegionGrower::Input::shadow_clear), one off it keeps the shadow:
    /// floor seen beyond a carton or a table is no longer barred for colour growth by the obstacle
    /// in front of it. With stereo_far_head_clearance, the quiet pixels also fill a head-clearance
    /// grid (the grower's rule: overhead points in a 0.1 m cell and few low ones), and the pixels
    /// whose ray meets the ground in an overhung cell bar the grower and are no seeds (the far
    /// half of a table, an upper cabinet seen only in far stereo). Stereo and dual mode;
    /// stereo_shadow_clear_sigmas 0 turns both off. They never add depth the grower decides on,
    /// and only ever take ground away where they are not ending a shadow.
    float stereo_shadow_clear_sigmas = 1.5f;  ///< [0, 10]; 0 = off
    float stereo_shadow_clear_max_m = 0.06f;  ///< m, (0, 0.15]
    bool stereo_far_head_clearance = true;
    /// 0..300 frames: head-clearance memory (docs/stages/grower_and_sonifier.md, "Head-clearance
    /// memory"). A 0.1 m ground cell found overhung (the grower's head clearance on the measured
    /// depth, or the far head clearance above) is remembered for this many frames, fixed in a
    /// frame dead-reckoned from the IMU's heading and the depth odometry's step (FrameResult::
    /// odometry; where it is not known, as in stereo mode, the walking pace the obstacle memories
    /// assume, obstacles.walk_frames_per_m), with the height of its lowest overhead point. In a
    /// later frame that does not find it overhung, a remembered cell bars the floor under it (and
    /// takes its seeds) as the far head clearance does, within the depth the grower trusts and only
    /// where the frame cannot judge that overhead point itself: it lies outside the colour image
    /// or behind the camera, or on a pixel without the grower's depth whose other depth (stereo
    /// the noise test took away, filled) is within 0.1 m + 15 % of the point's (a table top seen
    /// only in rejected stereo). Where the frame has the grower's depth there, its own head
    /// clearance decides; where it has none, or depth well beyond or before the point, nothing is
    /// recalled. A frame without a ground plane ends the memory. Stereo and dual mode, with
    /// stereo_far_head_clearance; 0 = off.
    int head_memory_frames = 30;
    /// 1..100: ...a cell is recalled only once found overhung in at least this many frames of the
    /// memory (the points of a thin sign smeared along their rays flag other cells in each frame)
    int head_memory_min_seen = 2;
    StereoKind matcher = StereoKind::Elas;  ///< ours (after Geiger 2010) or OpenCV's SGBM
    StereoParams stereo;                    ///< matcher parameters
    /// The ground stage (params.yaml section `ground`). The choice of default:
    /// docs/stages/vdisparity_ground.md ("In the pipeline").
    GroundMethod ground_method = GroundMethod::Ransac;
    /// VDisparityGround's parameters. max_disparity 0 (the default) = the matcher's range
    /// (stereo.min_disparity + stereo.num_disparities, at most 512).
    VDisparityGround::Params vdisparity = default_vdisparity();
    /// CrossCheck: the two ground planes agree when their normals are within this angle, deg in
    /// (0, 45], and the camera's height above them within this, m in (0, 1].
    float ground_check_max_angle_deg = 3.f;
    float ground_check_max_height_m = 0.10f;
    static VDisparityGround::Params default_vdisparity();

    static Params indoor();
    static Params outdoor();
    /// `mode`: "structure", "structure+densify", "stereo" or "dual"; sets use_enhancer/enhancer,
    /// obstacles.use_planes (on in stereo and dual mode), grow.num_threads and
    /// transform.num_threads (2 in stereo and dual mode, else left) and, for passive outdoor pairs,
    /// the matcher preset "passive" (whose automatic stereo_disparity_sigma_px is 0.3). Throws
    /// ConfigError for an unknown mode.
    void set_mode(const std::string& mode, bool passive_stereo = false);
    /// stereo_disparity_sigma_px with kAutoSigma resolved from stereo.preset.
    float effective_stereo_disparity_sigma_px() const;
    /// Every problem of every section, each labelled with its params.yaml key
    /// ("ransac.iterations = 20000000: must be in [1, 10000]", "pipeline.min_valid_depth_fraction
    /// = 2: must be in [0, 1]"), the enhancer and the stereo matcher in every mode. The ranges
    /// are listed in docs/formats.md ("params.yaml"). Empty when valid.
    std::vector<std::string> validate() const;
  };

  /// Milliseconds per stage for one frame (steady clock). `walls` is the VerticalPlaneBarrier
  /// (trav-run's frames.jsonl counts it in "grow"); `obstacles` the EncodableSpace and the
  /// ObstacleDetector; `ransac` the ground stage, whichever method (VDisparityGround too).
  struct StageTimes {
    double sync = 0, enhance = 0, transform = 0, ransac = 0, walls = 0, grow = 0, sonify = 0,
           obstacles = 0, doors = 0, total = 0;
  };

  struct FrameResult {
    Status status = Status::NotReady;
    std::string reason;  ///< one line; empty when Ok
    bool has_plane = false;
    Plane plane;  ///< valid when has_plane
    AttitudeEstimator::Result attitude;
    int valid_depth_px = 0;
    const cv::Mat* depth =
        nullptr;  ///< the depth the pipeline used (enhanced when the enhancer ran)
    /// CV_8UC1 DepthSource code of each pixel of *depth (0 none, 1 sensor, 2 stereo, 3 filled) when
    /// the enhancer ran; nullptr otherwise (then every pixel with depth is the sensor's).
    const cv::Mat* depth_source = nullptr;
    /// The depth RANSAC and the grower saw when the enhancer ran (CV_32FC1, 0 = none): sensor
    /// pixels and the stereo pixels that passed the depth limit and the per-pixel noise test
    /// (Params::stereo_disparity_sigma_px, stereo_noise_*), never filled ones; nullptr otherwise
    /// (then they saw *depth). For diagnostics (tests, the acceptance breakdown).
    const cv::Mat* measured_depth = nullptr;
    DepthEnhancer::Density density;  ///< when the enhancer ran
    int prelim_px = 0;
    int trav_px = 0;
    int expanded_px = 0;
    int expanded_no_depth_px = 0;
    int wall_barrier_px = 0;  ///< no-depth pixels barred as walls beyond the depth range
    /// Pixels without measured depth barred because their neighbourhood's stereo and filled depth
    /// is off the plane on average (Params::stereo_offplane_*; stereo mode).
    int offplane_barrier_px = 0;
    /// Ground cells barred by the head-clearance memory alone (Params::head_memory_frames).
    int head_memory_cells = 0;
    /// CV_8UC1 255 = barred as off-plane stereo (owned by the pipeline); nullptr when none.
    const cv::Mat* offplane_barrier = nullptr;
    /// The VerticalPlaneBarrier's walls and mask of this frame (owned by the pipeline); nullptr
    /// unless the frame got as far as growing.
    const VerticalPlaneBarrier::Result* walls = nullptr;
    cv::Mat prelim_mask;  ///< CV_8UC1 255 = preliminary ground (RANSAC inliers)
    cv::Mat traversable;  ///< CV_8UC1 255 = traversable; all 0 unless status Ok
    cv::Mat expanded;     ///< CV_8UC1 255 = traversable and not preliminary
    const cv::Mat* cloud =
        nullptr;            ///< world cloud of this frame (CV_32FC3), owned by the pipeline
    std::vector<Cue> cues;  ///< params.sonify.sectors cues
    /// The frame's encodable space (known = false when the attitude is not: stale or no IMU).
    EncodableLimits encodable;
    /// The virtual scan; every bin unknown unless status is Ok.
    VirtualScan scan;
    /// Obstacles, overhangs and drop-offs (measured and memorised); empty unless status is Ok.
    std::vector<Obstacle> obstacles;
    int obstacle_barrier_px = 0;  ///< pixels the obstacles and drop-offs bar for the grower
    /// deg, right > 0: the world frame's heading change since the previous frame, from the gyro
    /// (0 without one, or when the attitude is not known): the obstacle tracks turn by it. The
    /// world's forward axis is the optical axis' horizontal projection, so a roll of the pitched
    /// camera turns it too
    float heading_change_deg = 0.f;
    /// The motion since the previous frame (DepthOdometry), timed with the obstacles; unknown
    /// unless this frame and the one before got as far as the obstacles.
    DepthOdometry::Result odometry;
    /// Doors (confirmed over frames); empty unless params.detect_doors and status is Ok.
    std::vector<Door> doors;
    bool doors_checked = false;  ///< the doors stage ran this frame (frames.jsonl: else null)
    /// The doors stage ran depth-only because the colour image was too dark or too noisy
    /// (DoorDetector::Result::low_light): no closed doors this frame.
    bool doors_low_light = false;
    /// The ground stage's own account: `method` is the one that ran this frame (Ransac in the
    /// structure modes, whatever ground_method says); the rest is filled when VDisparityGround ran.
    struct GroundCheck {
      GroundMethod method = GroundMethod::Ransac;
      bool vdisparity_ran = false;
      Status vdisparity_status = Status::NotReady;
      const char* vdisparity_reason = "";  ///< static text, empty when Ok
      bool roll_compensated = false;       ///< the IMU's roll was compensated (always, with an IMU)
      float vdisparity_pitch_deg = 0.f, vdisparity_height_m = 0.f;
      bool compared = false;  ///< CrossCheck: both stages found a plane and were compared
      bool agree = false;
      float angle_deg = 0.f;      ///< between the two planes' normals
      float height_diff_m = 0.f;  ///< camera height above the v-disparity plane minus RANSAC's
    };
    GroundCheck ground_check;
    StageTimes ms;
  };

  /// Throws ConfigError when the calibration is invalid, or listing every problem of
  /// params.validate().
  Pipeline(const Calibration& calib, Params params, LogSink* log = nullptr);
  ~Pipeline();
  Pipeline(Pipeline&&) noexcept;
  Pipeline& operator=(Pipeline&&) noexcept;

  /// Processes one frame. The returned reference stays valid until the next call; its buffers are
  /// reused (no allocation after the first frames of a given size).
  const FrameResult& process(const FrameSet& frame);

  /// Forgets the attitude filter, the previous plane and the cue smoothing (e.g. after a seek).
  void reset();

  const Params& params() const { return params_; }
  const Calibration& calibration() const { return calib_; }

 private:
  void fail(Status status, std::string reason);
  void detect_obstacles(const FrameSet& frame, Status status);
  /// FrameResult::odometry of this frame, computed once (by the obstacles, or before the two
  /// tasks when the head memory, in the other task, needs it too).
  void estimate_motion(const FrameSet& frame, Status status);
  void detect_doors(const FrameSet& frame);
  void segment_planes();
  // The named steps of process(); each returns false when it failed the frame.
  void begin_frame(const FrameSet& frame);
  bool check_inputs(const FrameSet& frame);
  bool estimate_attitude(const FrameSet& frame);
  bool enhance_depth(const FrameSet& frame);
  void measure_depth(bool per_pixel);
  /// Params::stereo_offplane_*: the pixels of offplane_ (255) that bar the grower; their count.
  int offplane_barrier();
  /// Params::stereo_shadow_clear_*: shadow_clear_ (255 = quiet far stereo on the plane, 1 = off
  /// it) and, with stereo_far_head_clearance, far_overhang_; the count of quiet pixels.
  int shadow_clear();
  /// Params::head_memory_frames: remembered overhung cells that this frame cannot see marked 2 in
  /// far_flag_ (the bounding box widened to hold them); after the grower, this frame's overhung
  /// cells remembered.
  void recall_overhangs(int& bx0, int& bx1, int& by0, int& by1);
  void remember_overhangs();
  bool build_clouds();
  bool find_ground();
  // The ground stages: Ok, or the status that fails the frame and `why`.
  Status fit_ransac_ground(std::string& why);
  Status fit_vdisparity_ground(std::string& why);
  Status cross_check(std::string& why);
  Plane vdisparity_world_plane() const;
  void grow_ground(const FrameSet& frame);
  float yaw_change_deg(const FrameSet& frame, const Eigen::Matrix3f& R_world_camera) const;
  /// FrameResult::heading_change_deg of this frame, computed once (the obstacles and the head
  /// memory read it from the two tasks after the attitude, which computes it first).
  float heading_change(const FrameSet& frame);

  Calibration calib_;
  Params params_;
  LogSink* log_;
  AttitudeEstimator attitude_;
  WorldFrameTransformer transform_;
  GroundRansac ransac_;
  SeededRegionGrower grower_;
  VerticalPlaneBarrier walls_;
  std::unique_ptr<DepthEnhancer> enhancer_;
  DepthEnhancer::Workspace enhance_ws_;
  DepthEnhancer::Result enhanced_;
  cv::Mat measured_depth_;
  /// Per-pixel stereo noise (Params::stereo_noise_*): the disparity f B / z of the stereo pixels
  /// and its validity, their box sums, the residuals' squares and their box sums; the horizontal
  /// sums of each (noise_h*_), a padded row per task.
  cv::Mat noise_disp_, noise_valid_, noise_sum_, noise_count_, noise_sq_sum_;
  cv::Mat noise_hd_, noise_hv_, noise_he_;
  std::vector<float> noise_cols_[2];
  /// Off-plane stereo: per cell the count, sum and sum of squares of the heights; the barrier.
  std::vector<float> cell_n_, cell_s_, cell_s2_, cell_z_;
  std::vector<std::uint8_t> offplane_cells_;  ///< 1 = the cell's window is off the plane
  cv::Mat offplane_;
  bool use_offplane_ = false;      ///< stereo mode with stereo_offplane_cell_px > 0
  cv::Mat shadow_clear_;           ///< far stereo on the plane (Params::stereo_shadow_clear_*)
  bool use_shadow_clear_ = false;  ///< stereo or dual mode with stereo_shadow_clear_sigmas > 0
  /// Far head clearance: per 0.1 m ground cell the far stereo points overhead / low; the barrier.
  std::vector<std::uint16_t> far_high_, far_low_;
  std::vector<std::uint8_t> far_flag_;    ///< 1 = overhung in far stereo, 2 = remembered only
  std::vector<std::uint8_t> far_low_cm_;  ///< per cell: lowest far overhead point, cm (255 none)
  /// Head-clearance memory (Params::head_memory_frames; pipeline/head_memory.hpp).
  std::unique_ptr<detail::HeadMemory> memory_;
  bool memory_ran_ = false;     ///< recall_overhangs ran this frame (the pose is this frame's)
  bool heading_ready_ = false;  ///< result_.heading_change_deg is this frame's
  bool motion_ready_ = false;   ///< result_.odometry is this frame's
  cv::Mat far_overhang_;
  int far_overhang_px_ = 0;
  float stereo_trusted_depth_m_ = std::numeric_limits<float>::infinity();
  WorldFrameTransformer::Result measured_world_;
  DirectionSonifier sonifier_;
  EncodableSpace encodable_;
  ObstacleDetector obstacles_;
  ObstacleDetector::Workspace obstacles_ws_;
  ObstacleDetector::State obstacles_state_;
  DepthOdometry odometry_;
  DepthOdometry::State odometry_state_;
  ObstacleDetector::Result obstacles_res_;
  cv::Mat barrier_;  ///< walls | obstacles, the grower's barrier
  PlaneSegmenter planes_;
  PlaneSegmenter::Workspace planes_ws_;
  PlaneSegmenter::Result planes_res_;
  bool planes_ready_ = false;  ///< planes_res_ is this frame's (segment_planes ran)
  DoorDetector doors_;
  DoorDetector::Workspace doors_ws_;
  DoorDetector::State doors_state_;
  DoorDetector::Result doors_res_;
  const FrameSet* frame_ = nullptr;  ///< the frame being processed
  HazardSource hazard_source_ = HazardSource::Depth;
  std::array<double, 2> range_m_{0.4, 5.0};
  float stereo_fB_ = 0.f;

  CameraIntrinsics K_;
  AttitudeEstimator::State attitude_state_;
  WorldFrameTransformer::Result world_;
  GroundRansac::Workspace ransac_ws_;
  GroundRansac::Result ground_;
  GroundMethod ground_method_ = GroundMethod::Ransac;  ///< the method that runs (mode permitting)
  std::unique_ptr<VDisparityGround> vdisparity_;       ///< when ground_method_ is not Ransac
  VDisparityGround::Camera vdisparity_camera_;
  VDisparityGround::Workspace vdisparity_ws_;
  VDisparityGround::Result vdisparity_res_;
  cv::Mat vdisparity_mask_;  ///< the preliminary mask of the v-disparity plane (colour image)
  const cv::Mat* ransac_cloud_ = nullptr;  ///< this frame's cloud for the ground stage
  const cv::Mat* depth_ = nullptr;         ///< this frame's depth (enhanced when the enhancer ran)
  VerticalPlaneBarrier::Workspace walls_ws_;
  VerticalPlaneBarrier::Result walls_res_;
  SeededRegionGrower::Workspace grow_ws_;
  SeededRegionGrower::Result grown_;
  DirectionSonifier::Workspace sonify_ws_;
  DirectionSonifier::State sonify_state_;
  cv::Mat fail_trav_;  ///< all-zero mask returned for frames that are not Ok
  bool have_previous_plane_ = false;
  int previous_plane_age_ = 0;
  Plane previous_plane_;
  FrameResult result_;
};

/// Reads a params.yaml (OpenCV FileStorage YAML) over `base`: sections `attitude`, `transform`,
/// `ransac`, `ground`, `walls`, `grow`, `sonify`, `obstacles`, `doors`, `announce`, `pipeline` (and
/// `enhance`, `stereo`), each with the Params field names. Unknown sections or keys and wrong types
/// are errors; all problems are listed in one ConfigError naming the file. `preset: indoor|outdoor`
/// at top level selects the base.
TRAV_EXPORT Pipeline::Params load_pipeline_params(const std::string& path);
/// Writes every field (the effective configuration) as params.yaml.
TRAV_EXPORT void save_pipeline_params(const Pipeline::Params& params, const std::string& path);

}  // namespace trav
