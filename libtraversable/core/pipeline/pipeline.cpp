#include "traversable/pipeline.hpp"

#include "pipeline/head_memory.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <sstream>
#include <utility>

#include <opencv2/core/hal/intrin.hpp>

#include "mat_util.hpp"
#include "parallel.hpp"
#include "problems.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

AttitudeEstimator::Params attitude_params(const Calibration& calib, AttitudeEstimator::Params p) {
  // The calibration is the authority on how the IMU is mounted.
  p.R_camera_imu = calib.R_camera_imu.cast<float>();
  return p;
}

// The Params, or ConfigError listing every problem of every section: checked before any stage is
// built, so a bad configuration is reported whole, not one stage at a time.
Pipeline::Params validated(Pipeline::Params p) {
  throw_if_problems("Pipeline::Params", p.validate());
  return p;
}

// Box sums of a CV_32FC1 image over (2r+1)^2 squares, zero outside the image, in two passes:
// box_rows the horizontal sums of rows [v0, v1) into `tmp` (through a zero-padded row `pad`),
// box_cols the vertical sums of those into rows [v0, v1) of `dst` (it reads r rows beyond the
// band, so every row's horizontal sums must be done first). Each sum is taken whole, 2r+1 taps a
// pass, not as a sliding sum: the loops have no dependency from one column to the next, so the
// compiler vectorises them, and there is no drift to accumulate in float. Hand-written:
// cv::boxFilter builds a filter engine (heap allocations) on every call, and this runs every
// stereo frame, on two bands of rows.
void box_rows(const cv::Mat& src, int r, int v0, int v1, std::vector<float>& pad, cv::Mat& tmp) {
  const int W = src.cols, taps = 2 * r + 1;
  pad.assign(static_cast<std::size_t>(W + 2 * r), 0.f);
  for (int v = v0; v < v1; ++v) {
    std::copy_n(src.ptr<float>(v), W, pad.data() + r);
    float* t = tmp.ptr<float>(v);
    const float* p = pad.data();
    std::fill_n(t, W, 0.f);
    for (int k = 0; k < taps; ++k)
      for (int u = 0; u < W; ++u) t[u] += p[u + k];
  }
}
void box_cols(const cv::Mat& tmp, int r, int v0, int v1, cv::Mat& dst) {
  const int W = tmp.cols, H = tmp.rows;
  for (int v = v0; v < v1; ++v) {
    float* d = dst.ptr<float>(v);
    std::fill_n(d, W, 0.f);
    for (int y = std::max(0, v - r); y <= std::min(H - 1, v + r); ++y) {
      const float* t = tmp.ptr<float>(y);
      for (int u = 0; u < W; ++u) d[u] += t[u];
    }
  }
}

}  // namespace

const char* to_string(GroundMethod m) {
  switch (m) {
    case GroundMethod::Ransac:
      return "ransac";
    case GroundMethod::VDisparity:
      return "vdisparity";
    case GroundMethod::CrossCheck:
      return "cross-check";
  }
  return "?";
}

bool from_string(const std::string& text, GroundMethod& out) {
  if (text == "ransac")
    out = GroundMethod::Ransac;
  else if (text == "vdisparity")
    out = GroundMethod::VDisparity;
  else if (text == "cross-check")
    out = GroundMethod::CrossCheck;
  else
    return false;
  return true;
}

VDisparityGround::Params Pipeline::Params::default_vdisparity() {
  VDisparityGround::Params p;
  p.max_disparity = 0;  // the matcher's range
  return p;
}

void Pipeline::Params::set_mode(const std::string& mode, bool passive_stereo) {
  if (mode == "structure") {
    use_enhancer = false;
  } else if (mode == "structure+densify") {
    use_enhancer = true;
    enhancer = DepthEnhancer::Params::sensor_only();
  } else if (mode == "stereo") {
    use_enhancer = true;
    enhancer = DepthEnhancer::Params::stereo_only();
  } else if (mode == "dual") {
    use_enhancer = true;
    enhancer = DepthEnhancer::Params::dual();
  } else {
    throw ConfigError("mode '" + mode + "': must be structure, structure+densify, stereo or dual");
  }
  // PlaneSegmenter's surfaces in the obstacles where stereo depth is in play: on hazard_room, dual
  // mode, 12 frames, they cut the dangerous "farther" error from 0.044-0.050 to 0.003-0.006 (seeds
  // 7, 3, 11), stereo 0.044-0.047 to 0.037-0.044; in structure mode the gain is <= 0.003 and the
  // segmenter's ~1.7 ms would take the pipeline below its 120 fps (docs/stages/obstacles.md,
  // "Planar surfaces").
  obstacles.use_planes = mode == "stereo" || mode == "dual";
  // The stereo modes run the Pipeline's own steps, the grower and the world transform on two
  // threads, as the matcher and the enhancer's own steps (DepthEnhancer::Params::num_threads, 2 in
  // its stereo presets): a
  // stereo frame has no core to spare for anything else, and on one thread the rest of the frame
  // kept stereo mode below its 40 fps (docs/performance.md). Both give the same masks and clouds
  // on 1 and 2 threads. Structure mode keeps 1 (its budget is met on one core).
  if (mode == "stereo" || mode == "dual") {
    num_threads = 2;
    grow.num_threads = 2;
    ransac.num_threads = 2;
  }
  if (passive_stereo) {
    stereo.preset = ElasPreset::Passive;
    stereo_disparity_sigma_px = kAutoSigma;  // resolves to the passive figure, 0.3
  }
}

float Pipeline::Params::effective_stereo_disparity_sigma_px() const {
  if (stereo_disparity_sigma_px != kAutoSigma) return stereo_disparity_sigma_px;
  // Passive pairs match less precisely than active ones on the ground ahead (slanted, natural
  // texture, no dots): our matcher's robust disparity error on the simulator's outdoor ground at
  // 3-5 m is 0.28-0.34 px (0.14-0.17 px with the active pair indoors). With 0.2 the ground stages
  // trusted passive stereo to 5.4 m outdoors, where its heights are off by 8-14 cm on average:
  // school_road stereo mode precision 0.943, expansion error 0.18; with 0.3 (3.6 m) 0.994 / 0.012
  // (docs/stages/depth_enhancer.md).
  return stereo.preset == ElasPreset::Passive ? 0.3f : 0.2f;
}

std::vector<std::string> Pipeline::Params::validate() const {
  using detail::append_section;
  std::vector<std::string> pr;
  append_section(pr, attitude.validate(), "AttitudeEstimator::Params::", "attitude");
  append_section(pr, transform.validate(), "WorldFrameTransformer::Params::", "transform");
  append_section(pr, ransac.validate(), "GroundRansac::Params::", "ransac");
  append_section(pr, grow.validate(), "SeededRegionGrower::Params::", "grow");
  append_section(pr, walls.validate(), "VerticalPlaneBarrier::Params::", "walls");
  append_section(pr, sonify.validate(), "DirectionSonifier::Params::", "sonify");
  append_section(pr, obstacles.validate(), "ObstacleDetector::Params::", "obstacles");
  append_section(pr, odometry.validate(), "DepthOdometry::Params::", "odometry");
  append_section(pr, announce.validate(), "DoorAnnouncer::Params::", "announce");
  constexpr detail::Check check{"pipeline."};
  check(pr, min_valid_depth_fraction >= 0.f && min_valid_depth_fraction <= 1.f,
        "min_valid_depth_fraction", min_valid_depth_fraction, "in [0, 1]");
  check(pr, previous_plane_frames >= 0 && previous_plane_frames <= 300, "previous_plane_frames",
        previous_plane_frames, "in [0, 300]");
  check(pr, num_threads >= 1 && num_threads <= 2, "num_threads", num_threads, "1 or 2");
  check(pr,
        stereo_disparity_sigma_px == kAutoSigma ||
            (stereo_disparity_sigma_px >= 0.f && stereo_disparity_sigma_px <= 10.f),
        "stereo_disparity_sigma_px", stereo_disparity_sigma_px,
        "in [0, 10], or -1 for automatic (from stereo.preset)");
  check(pr,
        stereo_noise_window_px >= 3 && stereo_noise_window_px <= 31 &&
            stereo_noise_window_px % 2 == 1,
        "stereo_noise_window_px", stereo_noise_window_px, "odd, in [3, 31]");
  check(pr, stereo_noise_gain >= 0.f && stereo_noise_gain <= 10.f, "stereo_noise_gain",
        stereo_noise_gain, "in [0, 10] (0 = off)");
  check(pr,
        stereo_offplane_cell_px == 0 ||
            (stereo_offplane_cell_px >= 4 && stereo_offplane_cell_px <= 32),
        "stereo_offplane_cell_px", stereo_offplane_cell_px, "0 (off) or in [4, 32]");
  check(pr, stereo_offplane_height_m > 0.f && stereo_offplane_height_m <= 1.f,
        "stereo_offplane_height_m", stereo_offplane_height_m, "in (0, 1]");
  check(pr, stereo_offplane_sigmas >= 0.f && stereo_offplane_sigmas <= 10.f,
        "stereo_offplane_sigmas", stereo_offplane_sigmas, "in [0, 10]");
  check(pr, stereo_offplane_depth_factor > 0.f && stereo_offplane_depth_factor <= 10.f,
        "stereo_offplane_depth_factor", stereo_offplane_depth_factor, "in (0, 10]");
  check(pr, stereo_offplane_support_px >= 1 && stereo_offplane_support_px <= 31,
        "stereo_offplane_support_px", stereo_offplane_support_px, "in [1, 31]");
  check(pr, stereo_shadow_clear_sigmas >= 0.f && stereo_shadow_clear_sigmas <= 10.f,
        "stereo_shadow_clear_sigmas", stereo_shadow_clear_sigmas, "in [0, 10] (0 = off)");
  check(pr, stereo_shadow_clear_max_m > 0.f && stereo_shadow_clear_max_m <= 0.15f,
        "stereo_shadow_clear_max_m", stereo_shadow_clear_max_m, "in (0, 0.15]");
  check(pr, head_memory_frames >= 0 && head_memory_frames <= 300, "head_memory_frames",
        head_memory_frames, "in [0, 300] (0 = off)");
  check(pr, head_memory_min_seen >= 1 && head_memory_min_seen <= 100, "head_memory_min_seen",
        head_memory_min_seen, "in [1, 100]");
  // Checked in every mode: a value out of range is a mistake even where this mode ignores it.
  append_section(pr, enhancer.validate(), "DepthEnhancer::Params::", "enhance");
  append_section(pr, stereo.validate(matcher), "StereoParams::", "stereo");
  // max_disparity 0 = the matcher's range (resolved at construction); every other field as is.
  VDisparityGround::Params vp = vdisparity;
  if (vp.max_disparity == 0) vp.max_disparity = 64;
  append_section(pr, vp.validate(), "VDisparityGround::Params::", "ground");
  constexpr detail::Check gcheck{"ground."};
  gcheck(pr, ground_check_max_angle_deg > 0.f && ground_check_max_angle_deg <= 45.f,
         "check_max_angle_deg", ground_check_max_angle_deg, "in (0, 45]");
  gcheck(pr, ground_check_max_height_m > 0.f && ground_check_max_height_m <= 1.f,
         "check_max_height_m", ground_check_max_height_m, "in (0, 1]");
  return pr;
}

Pipeline::~Pipeline() = default;
Pipeline::Pipeline(Pipeline&&) noexcept = default;
Pipeline& Pipeline::operator=(Pipeline&&) noexcept = default;

Pipeline::Params Pipeline::Params::indoor() {
  Params p;
  p.ransac = GroundRansac::indoor();
  p.grow = SeededRegionGrower::indoor();
  p.transform.max_depth_m = 8.0f;
  return p;
}

Pipeline::Params Pipeline::Params::outdoor() {
  Params p;
  p.ransac = GroundRansac::outdoor();
  p.grow = SeededRegionGrower::outdoor();
  p.transform.max_depth_m = 15.0f;
  return p;
}

Pipeline::Pipeline(const Calibration& calib, Params params, LogSink* log)
    : calib_(calib),
      params_(validated(std::move(params))),
      log_(log),
      attitude_(attitude_params(calib, params_.attitude)),
      transform_(params_.transform),
      ransac_(params_.ransac),
      grower_(params_.grow),
      walls_(params_.walls),
      sonifier_(params_.sonify),
      obstacles_(params_.obstacles),
      odometry_(params_.odometry),
      planes_(params_.planes),
      doors_(params_.doors) {
  throw_if_problems("calibration", validate(calib_));
  if (params_.use_enhancer) {
    enhancer_ =
        std::make_unique<DepthEnhancer>(params_.enhancer, calib_, params_.matcher, params_.stereo);
  }
  K_ = calib_.color;
  // Height error of a stereo ground point at depth z: sigma_z * (h / z) with sigma_z = z^2 sigma_d
  // / (f B), i.e. z sigma_d h / (f B); trusted while that is <= half the grower's ground tolerance.
  const float sigma_px = params_.effective_stereo_disparity_sigma_px();
  if (calib_.stereo.present && sigma_px > 0.f) {
    stereo_trusted_depth_m_ =
        static_cast<float>(0.5 * params_.grow.ground_height_tol_m * calib_.stereo.rectified.fx *
                           calib_.stereo.baseline / (sigma_px * calib_.camera_height));
  }
  result_.cues.reserve(static_cast<std::size_t>(params_.sonify.sectors));
  // The depth the obstacle stage sees, its range and its noise model follow the mode.
  const DepthEnhancer::Mode mode = enhancer_ ? params_.enhancer.mode : DepthEnhancer::Mode::Sensor;
  range_m_ = calib_.depth.range_m;
  if (mode != DepthEnhancer::Mode::Sensor) {
    hazard_source_ =
        mode == DepthEnhancer::Mode::Stereo ? HazardSource::Stereo : HazardSource::Fused;
    range_m_ =
        mode == DepthEnhancer::Mode::Stereo
            ? calib_.stereo.range_m
            : std::array<double, 2>{std::min(calib_.depth.range_m[0], calib_.stereo.range_m[0]),
                                    std::max(calib_.depth.range_m[1], calib_.stereo.range_m[1])};
    stereo_fB_ = static_cast<float>(calib_.stereo.rectified.fx * calib_.stereo.baseline);
    use_offplane_ = params_.stereo_offplane_cell_px > 0 && mode == DepthEnhancer::Mode::Stereo;
    use_shadow_clear_ = params_.stereo_shadow_clear_sigmas > 0.f && stereo_fB_ > 0.f &&
                        params_.grow.shadow_run_px > 0;
    if (use_shadow_clear_) {  // sized here: the first frame that needs them may be any frame
      constexpr auto kCells = static_cast<std::size_t>(SeededRegionGrower::kOverhangCells *
                                                       SeededRegionGrower::kOverhangCells);
      shadow_clear_.create(K_.height, K_.width, CV_8UC1);
      // The far (and remembered) overhangs join the grower's barrier in barrier_ in whichever
      // frame first has one.
      barrier_.create(K_.height, K_.width, CV_8UC1);
      far_overhang_.create(K_.height, K_.width, CV_8UC1);
      far_high_.assign(kCells, 0);
      far_low_.assign(kCells, 0);
      far_flag_.assign(kCells, 0);
      far_low_cm_.assign(kCells, 255);
      if (params_.head_memory_frames > 0 && params_.stereo_far_head_clearance) {
        memory_ = std::make_unique<detail::HeadMemory>();
        memory_->configure(params_.head_memory_frames, params_.head_memory_min_seen);
      }
    }
  }
  result_.obstacles.reserve(2 * ObstacleDetector::kMaxObstacles);
  result_.doors.reserve(DoorDetector::kMaxDoors);
  // The v-disparity ground needs the disparity: stereo and dual mode only.
  if (mode != DepthEnhancer::Mode::Sensor && params_.ground_method != GroundMethod::Ransac) {
    ground_method_ = params_.ground_method;
    VDisparityGround::Params vp = params_.vdisparity;
    if (vp.max_disparity == 0)
      vp.max_disparity =
          std::min(512, params_.stereo.min_disparity + params_.stereo.num_disparities);
    vdisparity_ = std::make_unique<VDisparityGround>(vp);
    const CameraIntrinsics& R = calib_.stereo.rectified;
    vdisparity_camera_ = {R.fx, R.fy, R.cx, R.cy, calib_.stereo.baseline};
  }
}

// The heading change of the world frame since the previous frame, degrees, positive = turned right
// (for the obstacle tracks' bearings and the head memory). The world frame's forward axis is the
// horizontal projection of the optical axis (AttitudeEstimator), so its heading turns with the
// camera's rotation about the vertical *and* with a roll of the pitched camera (the optical axis
// swings sideways when a camera pitched down by 20 deg rolls: sim:office's head sway, up to 0.3 deg
// a frame the gyro's vertical rate alone does not see). Hence the gyro's rotation over the frame,
// dR (camera of the previous frame -> camera of this one), carries the previous optical axis into
// this frame's world, b = R_world_camera dR^T z, and the turn is the angle from b's heading to this
// frame's forward axis.
float Pipeline::yaw_change_deg(const FrameSet& frame, const Eigen::Matrix3f& R_world_camera) const {
  const std::vector<ImuSample>& imu = frame.imu;
  if (imu.size() < 2) return 0.f;
  const Eigen::Matrix3d R_ci = calib_.R_camera_imu;
  Eigen::Matrix3d dR = Eigen::Matrix3d::Identity();  // previous camera -> this camera
  double total = 0.0;
  int n = 0;
  auto step = [&](const Eigen::Vector3f& gyro, double dt) {
    const Eigen::Vector3d w = R_ci * gyro.cast<double>() * dt;  // camera axes
    const double a = w.norm();
    if (a > 0.0) dR = dR * Eigen::AngleAxisd(a, w / a).toRotationMatrix();
  };
  for (std::size_t i = 1; i < imu.size(); ++i) {
    if (!imu[i].has_gyro) continue;
    const double dt = to_seconds(imu[i].stamp - imu[i - 1].stamp);
    if (!(dt > 0.0 && dt < 0.1)) continue;
    step(imu[i].gyro, dt);
    total += dt;
    ++n;
  }
  if (n == 0) return 0.f;
  // The first sample's interval (from the previous frame's last sample) is not in this frame's set:
  // at the first sample's rate over the mean interval.
  if (imu[0].has_gyro) step(imu[0].gyro, total / n);
  // dR is the rotation of this camera relative to the previous one; dR^T z is the previous optical
  // axis in this camera's axes.
  const Eigen::Vector3d b =
      R_world_camera.cast<double>() * (dR.transpose() * Eigen::Vector3d::UnitZ());
  if (!(std::hypot(b.x(), b.y()) > 1e-6)) return 0.f;
  // Turned right by psi: the previous forward axis lies psi to the left of this one's (+y).
  return static_cast<float>(-std::atan2(b.x(), b.y()) * 180.0 / 3.14159265358979323846);
}

float Pipeline::heading_change(const FrameSet& frame) {
  FrameResult& r = result_;
  if (!heading_ready_) {
    r.heading_change_deg =
        r.attitude.status == Status::Ok ? yaw_change_deg(frame, r.attitude.R_world_camera) : 0.f;
    heading_ready_ = true;
  }
  return r.heading_change_deg;
}

// The motion since the previous frame, on the same cloud (a frame not judged breaks the chain). It
// needs the gyro's heading change: without a gyro (an accelerometer-only recording such as TUM's)
// the turn is not known, not zero, and a turn taken for none would be read as a sideways step; the
// odometry is then not run (unknown, every frame).
void Pipeline::estimate_motion(const FrameSet& frame, Status status) {
  if (motion_ready_) return;
  FrameResult& r = result_;
  const bool gyro = std::any_of(frame.imu.begin(), frame.imu.end(),
                                [](const ImuSample& s) { return s.has_gyro; });
  const float h = static_cast<float>(calib_.camera_height);
  odometry_({world_.cloud, enhancer_ ? &enhanced_.source : nullptr, K_, r.attitude.R_world_camera,
             h, heading_change(frame), status, gyro},
            odometry_state_, r.odometry);
  motion_ready_ = true;
}

void Pipeline::detect_obstacles(const FrameSet& frame, Status status) {
  FrameResult& r = result_;
  const auto t0 = Clock::now();
  ObstacleDetector::Input in{world_.cloud,
                             enhancer_ ? &enhanced_.source : nullptr,
                             r.has_plane ? &r.plane : nullptr,
                             r.encodable,
                             K_,
                             r.attitude.R_world_camera};
  in.camera_height_m = static_cast<float>(calib_.camera_height);
  in.kind = hazard_source_;
  in.status = status;
  in.sensor_min_range_m = static_cast<float>(range_m_[0]);
  // Fused depth: the sensor's own far limit, against which stereo is checked where the sensor
  // returned nothing (ObstacleDetector::Input::sensor_max_range_m).
  if (hazard_source_ == HazardSource::Fused)
    in.sensor_max_range_m = static_cast<float>(calib_.depth.range_m[1]);
  in.stereo_fB = stereo_fB_;
  in.stereo_sigma_px = params_.effective_stereo_disparity_sigma_px();
  in.stereo_passive = params_.stereo.preset == ElasPreset::Passive;
  in.yaw_change_deg = heading_change(frame);
  estimate_motion(frame, status);
  if (r.odometry.known) in.motion = &r.odometry;
  // This frame's planar surfaces, when they were segmented for the obstacles (segment_planes).
  if (status == Status::Ok && planes_ready_ && params_.obstacles.use_planes) {
    in.planes = &planes_res_;
    in.planes_step = params_.planes.sample_step;
  }
  obstacles_(in, obstacles_ws_, obstacles_state_, obstacles_res_);
  r.scan = obstacles_res_.scan;  // capacity reused
  r.obstacles.clear();
  if (status == Status::Ok)
    r.obstacles.insert(r.obstacles.end(), obstacles_res_.obstacles.begin(),
                       obstacles_res_.obstacles.end());
  r.obstacle_barrier_px = status == Status::Ok ? obstacles_res_.barrier_px : 0;
  r.ms.obstacles += ms_since(t0);
}

// Planar surfaces on all the depth (filled pixels are never a surface), for the obstacles
// (ObstacleDetector::Params::use_planes: timed with them) and the doors (timed with those).
void Pipeline::segment_planes() {
  FrameResult& r = result_;
  const auto t0 = Clock::now();
  const float h = static_cast<float>(calib_.camera_height);
  planes_({world_.cloud, enhancer_ ? &enhanced_.source : nullptr, &r.plane, h}, planes_ws_,
          planes_res_);
  planes_ready_ = true;
  (params_.obstacles.use_planes ? r.ms.obstacles : r.ms.doors) += ms_since(t0);
}

void Pipeline::detect_doors(const FrameSet& frame) {
  FrameResult& r = result_;
  const auto t0 = Clock::now();
  const float h = static_cast<float>(calib_.camera_height);
  // The colour image is registered to the cloud (check_inputs: same size as the depth): closed
  // doors come from its lines.
  DoorDetector::Input din{world_.cloud, planes_res_, params_.planes.sample_step, &r.plane, h};
  din.color = &frame.color;
  doors_(din, doors_ws_, doors_state_, doors_res_);
  r.doors.clear();
  r.doors.insert(r.doors.end(), doors_res_.doors.begin(), doors_res_.doors.end());
  r.doors_checked = true;
  r.doors_low_light = doors_res_.low_light;
  r.ms.doors += ms_since(t0);
}

void Pipeline::reset() {
  attitude_state_.reset();
  obstacles_state_.reset();
  odometry_state_.reset();
  doors_state_.reset();
  sonify_state_.reset();
  have_previous_plane_ = false;
  previous_plane_age_ = 0;
}

void Pipeline::fail(Status status, std::string reason) {
  FrameResult& r = result_;
  r.status = status;
  r.reason = std::move(reason);
  // Why a frame could not be judged, for whoever listens (a view of the reason: no allocation).
  log_to(log_, LogLevel::Debug, "Pipeline", r.reason);
  // The scan says unknown in every bin and there are no obstacles (never empty-and-clear); the
  // detector ages its tracks.
  detect_obstacles(*frame_, status);
  r.trav_px = r.expanded_px = r.expanded_no_depth_px = 0;
  // Safety rule 1: nothing is traversable in a frame we could not judge. The masks keep the colour
  // size (an output writer always has an image to write) and are cleared. The preliminary mask is
  // RANSAC's when RANSAC ran (it shows what was rejected), else cleared too.
  const cv::Size size(K_.width, K_.height);
  fail_trav_.create(size, CV_8UC1);
  detail::zero(fail_trav_);
  r.traversable = fail_trav_;
  r.expanded = fail_trav_;
  if (r.prelim_mask.empty()) {
    r.prelim_mask = fail_trav_;
    r.prelim_px = 0;
  }
  // Every cue says Unknown: the sonifier does this for any non-Ok status, through its smoothing
  // state so that the audio cannot keep a stale "clear".
  const auto t0 = Clock::now();
  const Plane plane = r.has_plane ? r.plane : Plane{};
  sonifier_({r.traversable, world_.cloud, plane, K_, r.attitude.R_world_camera,
             static_cast<float>(calib_.camera_height), status},
            sonify_ws_, sonify_state_, r.cues);
  r.ms.sonify = ms_since(t0);
}

void Pipeline::begin_frame(const FrameSet& frame) {
  FrameResult& r = result_;
  frame_ = &frame;
  r.ms = StageTimes{};
  r.reason.clear();
  r.encodable = EncodableLimits{};  // unknown until the attitude is
  r.has_plane = false;
  r.valid_depth_px = r.prelim_px = r.wall_barrier_px = r.offplane_barrier_px = 0;
  r.head_memory_cells = 0;
  memory_ran_ = false;
  heading_ready_ = false;
  motion_ready_ = false;
  r.heading_change_deg = 0.f;
  r.walls = nullptr;
  r.offplane_barrier = nullptr;
  r.depth = &frame.depth;
  r.depth_source = nullptr;
  r.measured_depth = nullptr;
  r.density = DepthEnhancer::Density{};
  r.prelim_mask = cv::Mat();
  r.cloud = &world_.cloud;
  r.doors.clear();  // a frame that fails before the doors stage reports none (never the last ones)
  planes_ready_ = false;
  r.doors_checked = false;
  r.doors_low_light = false;
  r.ground_check = FrameResult::GroundCheck{};
  r.ground_check.method = ground_method_;
  depth_ = &frame.depth;
  ransac_cloud_ = &world_.cloud;
}

bool Pipeline::check_inputs(const FrameSet& frame) {
  if (!frame.error.empty()) {
    fail(Status::BadFrame, frame.error);
    return false;
  }
  if (frame.color.empty()) {
    fail(Status::BadFrame, "frame has no colour image");
    return false;
  }
  if (frame.color.type() != CV_8UC3 || frame.color.cols != K_.width ||
      frame.color.rows != K_.height) {
    std::ostringstream os;
    os << "colour image is " << frame.color.cols << "x" << frame.color.rows << " type "
       << frame.color.type() << ", calibration expects " << K_.width << "x" << K_.height
       << " CV_8UC3";
    fail(Status::BadFrame, os.str());
    return false;
  }
  const bool needs_sensor_depth =
      !enhancer_ || params_.enhancer.mode == DepthEnhancer::Mode::Sensor;
  if (needs_sensor_depth && frame.depth.empty()) {
    fail(Status::InsufficientDepth, "frame has no depth image");
    return false;
  }
  if (!frame.depth.empty() &&
      (frame.depth.type() != CV_32FC1 || frame.depth.size() != frame.color.size())) {
    std::ostringstream os;
    os << "depth image is " << frame.depth.cols << "x" << frame.depth.rows << " type "
       << frame.depth.type() << ", expected " << frame.color.cols << "x" << frame.color.rows
       << " CV_32FC1 registered to colour";
    fail(Status::BadFrame, os.str());
    return false;
  }
  return true;
}

// 1. Attitude from the IMU samples of the frame's period.
bool Pipeline::estimate_attitude(const FrameSet& frame) {
  FrameResult& r = result_;
  attitude_(frame.imu, frame.stamp, attitude_state_, r.attitude);
  if (r.attitude.status != Status::Ok) {
    fail(r.attitude.status, std::string("attitude: ") + to_string(r.attitude.status));
    return false;
  }
  heading_change(frame);  // before the two tasks that read it
  const auto te = Clock::now();
  r.encodable =
      encodable_(K_, range_m_, r.attitude.R_world_camera, static_cast<float>(calib_.camera_height));
  r.ms.obstacles = ms_since(te);
  return true;
}

// 2. Depth enhancement (stereo / dual / densification), when configured.
bool Pipeline::enhance_depth(const FrameSet& frame) {
  FrameResult& r = result_;
  if (!enhancer_) return true;
  const auto t0 = Clock::now();
  (*enhancer_)(frame, enhance_ws_, enhanced_);
  r.ms.enhance = ms_since(t0);
  r.density = enhanced_.density;
  if (enhanced_.status != Status::Ok) {
    fail(enhanced_.status, "depth enhancer: " + enhanced_.message);
    return false;
  }
  depth_ = &enhanced_.depth;
  const bool per_pixel = params_.stereo_noise_gain > 0.f && stereo_fB_ > 0.f &&
                         std::isfinite(stereo_trusted_depth_m_) &&
                         params_.enhancer.mode != DepthEnhancer::Mode::Sensor;
  measure_depth(per_pixel);
  r.ms.enhance = ms_since(t0);  // the measured depth's noise test included
  r.depth = depth_;
  r.depth_source = &enhanced_.source;
  r.measured_depth = &measured_depth_;
  return true;
}

// 2a. measured_depth_: the sensor pixels, and the stereo pixels within the trusted depth whose
// own noise passes (per_pixel). Each stereo pixel's disparity noise is the RMS over the window of
// the residual of the disparity f B / z from its local mean (the mean over the window centred on
// that pixel, so a disparity linear in the image -- any plane -- has no residual): noise_sq_sum_
// (sum of the squared residuals) and noise_count_ (stereo pixels in the window). Measured on the
// simulator's verge_street (9 px, 4 frames): median 0.16 px on the pavement, 0.50 on the raised
// grass verge and 0.39 on the road beyond the kerb, against a robust disparity error of
// 0.18-0.24 / 0.72-1.12 / 0.53-0.60 px (docs/stages/depth_enhancer.md).
// Two bands of rows (DepthEnhancer::Params::num_threads), three steps whose box sums read r rows
// beyond their band: each task writes only its own rows, so the result is the same for 1 and 2.
void Pipeline::measure_depth(bool per_pixel) {
  const cv::Mat& depth = enhanced_.depth;
  const cv::Mat& source = enhanced_.source;
  const int H = depth.rows, W = depth.cols, half = H / 2;
  const int r = params_.stereo_noise_window_px / 2;
  const int threads = params_.num_threads;
  constexpr auto kStereo = static_cast<std::uint8_t>(DepthSource::Stereo);
  constexpr auto kSensor = static_cast<std::uint8_t>(DepthSource::Sensor);
  measured_depth_.create(depth.size(), CV_32FC1);
  // RANSAC and the grower get measured depth only: filled pixels never decide where the ground
  // is, and stereo depth only where its expected height error is within half the grower's ground
  // tolerance (stereo_trusted_depth_m_, fixed at construction). Farther stereo pixels are left to
  // colour, as beyond a depth sensor's range; the sonifier still uses all of it for distances.
  // z * sigma_d * h / (f B) <= tol / 2, i.e. z * sigma_d <= zmax * sigma (the depth limit's own
  // product), with sigma_d the pixel's own noise estimate, never below the global figure.
  const float zmax = stereo_trusted_depth_m_;
  const float sigma = params_.effective_stereo_disparity_sigma_px();
  const float budget = zmax * sigma;
  const float gain = params_.stereo_noise_gain;
  const float min_count = static_cast<float>(params_.stereo_noise_window_px);
  auto measured_rows = [&](int v0, int v1) {
    for (int v = v0; v < v1; ++v) {
      const float* src = depth.ptr<float>(v);
      const std::uint8_t* kind = source.ptr<std::uint8_t>(v);
      float* dst = measured_depth_.ptr<float>(v);
      const float* sq = per_pixel ? noise_sq_sum_.ptr<float>(v) : nullptr;
      const float* cnt = per_pixel ? noise_count_.ptr<float>(v) : nullptr;
      for (int u = 0; u < W; ++u) {
        bool keep = kind[u] == kSensor || (kind[u] == kStereo && src[u] <= zmax);
        if (keep && per_pixel && kind[u] == kStereo) {
          const float rough = cnt[u] >= min_count ? std::sqrt(std::max(0.f, sq[u]) / cnt[u]) : 0.f;
          keep = cnt[u] >= min_count && src[u] * std::max(sigma, gain * rough) <= budget;
        }
        dst[u] = keep ? src[u] : 0.f;
      }
    }
  };
  if (!per_pixel) {
    detail::two_tasks(threads, [&](int t) { measured_rows(t == 0 ? 0 : half, t == 0 ? half : H); });
    return;
  }
  for (cv::Mat* m : {&noise_disp_, &noise_valid_, &noise_hd_, &noise_hv_, &noise_sum_,
                     &noise_count_, &noise_he_, &noise_sq_sum_})
    m->create(depth.size(), CV_32FC1);
  // The disparities and their validity, and their horizontal sums.
  detail::two_tasks(threads, [&](int t) {
    const int v0 = t == 0 ? 0 : half, v1 = t == 0 ? half : H;
    for (int v = v0; v < v1; ++v) {
      const float* z = depth.ptr<float>(v);
      const std::uint8_t* kind = source.ptr<std::uint8_t>(v);
      float* d = noise_disp_.ptr<float>(v);
      float* m = noise_valid_.ptr<float>(v);
      for (int u = 0; u < W; ++u) {
        const bool ok = kind[u] == kStereo && z[u] > 0.f;
        d[u] = ok ? stereo_fB_ / z[u] : 0.f;
        m[u] = ok ? 1.f : 0.f;
      }
    }
    box_rows(noise_disp_, r, v0, v1, noise_cols_[t], noise_hd_);
    box_rows(noise_valid_, r, v0, v1, noise_cols_[t], noise_hv_);
  });
  // Their box sums; the residuals squared (noise_disp_ is reused for them) and their horizontal
  // sums.
  detail::two_tasks(threads, [&](int t) {
    const int v0 = t == 0 ? 0 : half, v1 = t == 0 ? half : H;
    box_cols(noise_hd_, r, v0, v1, noise_sum_);
    box_cols(noise_hv_, r, v0, v1, noise_count_);
    for (int v = v0; v < v1; ++v) {
      float* d = noise_disp_.ptr<float>(v);
      const float* m = noise_valid_.ptr<float>(v);
      const float* s = noise_sum_.ptr<float>(v);
      const float* c = noise_count_.ptr<float>(v);
      for (int u = 0; u < W; ++u) {
        const float e = m[u] > 0.f ? d[u] - s[u] / std::max(c[u], 1.f) : 0.f;
        d[u] = e * e;
      }
    }
    box_rows(noise_disp_, r, v0, v1, noise_cols_[t], noise_he_);
  });
  // The residuals' box sums, then the measured depth of the same rows.
  detail::two_tasks(threads, [&](int t) {
    const int v0 = t == 0 ? 0 : half, v1 = t == 0 ? half : H;
    box_cols(noise_he_, r, v0, v1, noise_sq_sum_);
    measured_rows(v0, v1);
  });
}

// 3. World-frame cloud (and the measured-depth cloud the ground stages see).
bool Pipeline::build_clouds() {
  FrameResult& r = result_;
  const auto t0 = Clock::now();
  const float h = static_cast<float>(calib_.camera_height);
  if (enhancer_) {
    // The two clouds as two tasks (Params::num_threads), each on transform.num_threads.
    detail::two_tasks(params_.num_threads, [&](int task) {
      if (task == 0)
        transform_({*depth_, K_, r.attitude.R_world_camera, h}, world_);
      else
        transform_({measured_depth_, K_, r.attitude.R_world_camera, h}, measured_world_);
    });
    ransac_cloud_ = &measured_world_.cloud;
  } else {
    transform_({*depth_, K_, r.attitude.R_world_camera, h}, world_);
  }
  r.ms.transform = ms_since(t0);
  r.valid_depth_px = world_.valid_px;
  const double valid_fraction =
      static_cast<double>(world_.valid_px) / static_cast<double>(K_.width * K_.height);
  if (valid_fraction < params_.min_valid_depth_fraction) {
    std::ostringstream os;
    os << "only " << world_.valid_px << " valid depth pixels (" << valid_fraction * 100.0 << " %)";
    fail(Status::InsufficientDepth, os.str());
    return false;
  }
  return true;
}

// 4. Ground plane: RANSAC on the cloud, VDisparityGround on the disparity, or both cross-checked.
// On success r.plane / r.prelim_mask / r.prelim_px hold the ground the later stages use.
bool Pipeline::find_ground() {
  FrameResult& r = result_;
  const auto t0 = Clock::now();
  Status status = Status::Ok;
  std::string why;
  switch (ground_method_) {
    case GroundMethod::Ransac:
      status = fit_ransac_ground(why);
      break;
    case GroundMethod::VDisparity:
      status = fit_vdisparity_ground(why);
      break;
    case GroundMethod::CrossCheck:
      status = fit_vdisparity_ground(why);
      if (status == Status::Ok) status = fit_ransac_ground(why);
      if (status == Status::Ok) status = cross_check(why);
      break;
  }
  r.ms.ransac = ms_since(t0);
  if (status != Status::Ok) {
    ++previous_plane_age_;
    fail(status, std::move(why));
    return false;
  }
  r.has_plane = true;
  previous_plane_ = r.plane;
  have_previous_plane_ = true;
  previous_plane_age_ = 0;
  return true;
}

Status Pipeline::fit_ransac_ground(std::string& why) {
  FrameResult& r = result_;
  const bool use_prior =
      have_previous_plane_ && previous_plane_age_ <= params_.previous_plane_frames;
  ransac_({*ransac_cloud_, use_prior ? &previous_plane_ : nullptr}, ransac_ws_, ground_);
  // The preliminary mask is shared by header (no copy); it is the RANSAC workspace's buffer.
  r.prelim_mask = ground_.ground_mask;
  r.prelim_px = ground_.prelim_px;
  if (ground_.status != Status::Ok) {
    why = std::string("ground: ") + to_string(ground_.status);
    return ground_.status;
  }
  r.plane = ground_.plane;
  return Status::Ok;
}

Status Pipeline::fit_vdisparity_ground(std::string& why) {
  FrameResult& r = result_;
  FrameResult::GroundCheck& g = r.ground_check;
  // The disparity camera (left rectified) is rotated from the colour camera by T_color_left.
  const Eigen::Matrix3f R_world_left =
      r.attitude.R_world_camera * calib_.stereo.T_color_left.block<3, 3>(0, 0).cast<float>();
  VDisparityGround::Input in{enhanced_.disparity, vdisparity_camera_,
                             EncodableSpace::roll_deg(R_world_left),
                             EncodableSpace::tilt_deg(R_world_left)};
  (*vdisparity_)(in, vdisparity_ws_, vdisparity_res_);
  g.vdisparity_ran = true;
  g.vdisparity_status = vdisparity_res_.status;
  g.vdisparity_reason = vdisparity_res_.reason;
  g.roll_compensated = vdisparity_res_.roll_compensated;
  g.vdisparity_pitch_deg = vdisparity_res_.pitch_deg;
  g.vdisparity_height_m = vdisparity_res_.camera_height_m;
  if (vdisparity_res_.status != Status::Ok) {
    why = std::string("ground (v-disparity): ") + to_string(vdisparity_res_.status);
    if (*vdisparity_res_.reason != '\0') why += std::string(", ") + vdisparity_res_.reason;
    return vdisparity_res_.status;
  }
  const Plane plane = vdisparity_world_plane();
  if (plane.inclination_deg() > params_.ransac.max_inclination_deg) {
    std::ostringstream os;
    os.precision(3);
    os << "ground (v-disparity): " << to_string(Status::SteepGround) << ", "
       << plane.inclination_deg() << " deg";
    why = os.str();
    return Status::SteepGround;
  }
  if (ground_method_ == GroundMethod::CrossCheck) return Status::Ok;  // RANSAC's mask
  // The preliminary ground: measured pixels of the world cloud within RANSAC's inlier threshold
  // of the v-disparity plane, in the colour image as the grower needs it.
  const cv::Mat& cloud = *ransac_cloud_;
  vdisparity_mask_.create(cloud.size(), CV_8UC1);
  const float thr = params_.ransac.inlier_threshold_m;
  int count = 0;
  for (int v = 0; v < cloud.rows; ++v) {
    const cv::Vec3f* p = cloud.ptr<cv::Vec3f>(v);
    std::uint8_t* m = vdisparity_mask_.ptr<std::uint8_t>(v);
    for (int u = 0; u < cloud.cols; ++u) {
      // NaN for a pixel without a point: not ground.
      const float h =
          plane.n.x() * p[u][0] + plane.n.y() * p[u][1] + plane.n.z() * p[u][2] + plane.d;
      const bool in_band = std::abs(h) < thr;
      m[u] = in_band ? 255 : 0;
      count += in_band ? 1 : 0;
    }
  }
  r.prelim_mask = vdisparity_mask_;
  r.prelim_px = count;
  r.plane = plane;
  return Status::Ok;
}

// CrossCheck: the two planes must agree; the frame then goes on with RANSAC's plane and mask.
Status Pipeline::cross_check(std::string& why) {
  FrameResult::GroundCheck& g = result_.ground_check;
  g.compared = true;
  const Plane vd = vdisparity_world_plane();
  g.angle_deg = static_cast<float>(std::acos(std::clamp(vd.n.dot(ground_.plane.n), -1.f, 1.f)) *
                                   180.0 / 3.14159265358979323846);
  const Eigen::Vector3f camera(0.f, 0.f, static_cast<float>(calib_.camera_height));
  g.height_diff_m = vd.height_of(camera) - ground_.plane.height_of(camera);
  g.agree = g.angle_deg <= params_.ground_check_max_angle_deg &&
            std::abs(g.height_diff_m) <= params_.ground_check_max_height_m;
  if (g.agree) return Status::Ok;
  std::ostringstream os;
  os.precision(3);
  os << "ground: v-disparity and RANSAC disagree (normals " << g.angle_deg
     << " deg apart, camera heights " << g.height_diff_m << " m apart; at most "
     << params_.ground_check_max_angle_deg << " deg and " << params_.ground_check_max_height_m
     << " m)";
  why = os.str();
  return Status::NoGround;
}

// The v-disparity plane (left rectified camera frame: normal_camera . X = camera_height_m) in the
// world frame: X_colour = R_cl X_left + t_cl, X_world = R_wc X_colour + (0, 0, camera_height).
Plane Pipeline::vdisparity_world_plane() const {
  const Eigen::Matrix3f R_cl = calib_.stereo.T_color_left.block<3, 3>(0, 0).cast<float>();
  const Eigen::Vector3f t_cl = calib_.stereo.T_color_left.block<3, 1>(0, 3).cast<float>();
  const Eigen::Vector3f down_colour = R_cl * vdisparity_res_.normal_camera.normalized();
  const float h_colour = vdisparity_res_.camera_height_m + down_colour.dot(t_cl);
  const Eigen::Vector3f down_world = result_.attitude.R_world_camera * down_colour;
  Plane p;
  p.n = -down_world;
  p.d = h_colour + static_cast<float>(calib_.camera_height) * down_world.z();
  return p;
}

// 5a. Off-plane stereo (Params::stereo_offplane_*): the pixels without measured depth whose
// neighbourhood's stereo and filled depth lies, on average, clearly off the ground plane bar
// colour-only growth. On verge_street the noise test (estimate_stereo_noise) takes away the stereo
// heights of the grass verge (0.12 m up) and of the road beyond the kerb (0.12 m down), whose
// disparity error is 0.5-1.1 px but unbiased; colour then grew into both (76 % of stereo mode's
// false ground). Their mean height over a 24 x 24 px window is still clear of the plane. Stereo
// mode only: in dual mode the sensor's depth covers the near ground, and the test cost far
// recall there (school_road 0.95 -> 0.91, hazard_room 0.68 -> 0.67) for no precision needed.
// Cells of stereo_offplane_cell_px: counts and sums per cell in one pass, the 3 x 3-cell window per
// cell, then the mask. A hand-written cell grid, not cv::boxFilter (it builds a filter engine per
// call) nor a per-pixel box (the decision is per cell; the cost is one pass over the image).
int Pipeline::offplane_barrier() {
  const int c = params_.stereo_offplane_cell_px;
  const cv::Mat& cloud = world_.cloud;
  const int W = cloud.cols, H = cloud.rows;
  const int cw = (W + c - 1) / c, ch = (H + c - 1) / c;
  const std::size_t cells = static_cast<std::size_t>(cw) * static_cast<std::size_t>(ch);
  cell_n_.assign(cells, 0.f);
  cell_s_.assign(cells, 0.f);
  cell_s2_.assign(cells, 0.f);
  cell_z_.assign(cells, 0.f);
  const Plane& plane = result_.plane;
  // A height beyond +-0.5 m (a car body, a table top) counts as 0.5 m: the window is off the plane
  // either way, and a few such pixels should not decide a window that is otherwise ground.
  constexpr float kClamp = 0.5f;
  for (int v = 0; v < H; ++v) {
    const cv::Vec3f* p = cloud.ptr<cv::Vec3f>(v);
    const float* depth = depth_->ptr<float>(v);
    float* sz = cell_z_.data() + static_cast<std::size_t>(v / c) * cw;
    float* n = cell_n_.data() + static_cast<std::size_t>(v / c) * cw;
    float* s = cell_s_.data() + static_cast<std::size_t>(v / c) * cw;
    float* s2 = cell_s2_.data() + static_cast<std::size_t>(v / c) * cw;
    for (int u = 0; u < W; ++u) {
      const float h =
          plane.n.x() * p[u][0] + plane.n.y() * p[u][1] + plane.n.z() * p[u][2] + plane.d;
      if (!std::isfinite(h)) continue;  // no point
      const float hc = std::clamp(h, -kClamp, kClamp);
      const int k = u / c;
      n[k] += 1.f;
      s[k] += hc;
      s2[k] += hc * hc;
      sz[k] += depth[u];
    }
  }
  // The decision per cell into offplane_cells_ (1 = bar): a cell's window sums read its
  // neighbours' raw sums, so the sums are not overwritten.
  const float min_n = 0.25f * 9.f * static_cast<float>(c * c);
  const float support =
      static_cast<float>(params_.stereo_offplane_support_px * params_.stereo_offplane_support_px);
  const float thr = params_.stereo_offplane_height_m, k_sig = params_.stereo_offplane_sigmas;
  const float zcap = params_.stereo_offplane_depth_factor * stereo_trusted_depth_m_;
  offplane_cells_.assign(cells, 0);
  int barred_cells = 0;
  for (int y = 0; y < ch; ++y)
    for (int x = 0; x < cw; ++x) {
      float n = 0.f, s = 0.f, s2 = 0.f, sz = 0.f;
      for (int yy = std::max(0, y - 1); yy <= std::min(ch - 1, y + 1); ++yy)
        for (int xx = std::max(0, x - 1); xx <= std::min(cw - 1, x + 1); ++xx) {
          const std::size_t i = static_cast<std::size_t>(yy) * cw + xx;
          n += cell_n_[i];
          s += cell_s_[i];
          s2 += cell_s2_[i];
          sz += cell_z_[i];
        }
      if (n < min_n) continue;
      const float mean = s / n;
      const float var = std::max(0.f, s2 / n - mean * mean);
      const float se = std::sqrt(var * support / n);
      // Farther, the matcher's error is no longer zero on average over a window (verge_street,
      // 8-10 m: whole windows of pavement 0.3-0.45 m "up", 0.5-0.6 px of disparity; school_road's
      // level grass at 4.5-5 m 0.1-0.19 m "up"), and the test would bar true ground.
      if (sz > zcap * n) continue;
      if (std::abs(mean) > thr && std::abs(mean) > k_sig * se) {
        offplane_cells_[static_cast<std::size_t>(y) * cw + x] = 1;
        ++barred_cells;
      }
    }
  offplane_.create(cloud.size(), CV_8UC1);
  if (barred_cells == 0) return 0;
  int count = 0;
  for (int v = 0; v < H; ++v) {
    const float* z = measured_depth_.ptr<float>(v);
    const std::uint8_t* cell = offplane_cells_.data() + static_cast<std::size_t>(v / c) * cw;
    std::uint8_t* o = offplane_.ptr<std::uint8_t>(v);
    for (int u = 0; u < W; ++u) {
      const bool bar = cell[u / c] != 0 && !(z[u] > 0.f);
      o[u] = bar ? 255 : 0;
      count += bar ? 1 : 0;
    }
  }
  return count;
}

// 5-6. Obstacles and doors on all the depth, walls beyond the depth range, then expansion by
// 5b. Far stereo in the grower (Params::stereo_shadow_clear_*, stereo_far_head_clearance). The
// grower bars colour growth in a column above an obstacle's depth until measured ground follows;
// beyond the depth the grower is given there is none, so on hazard_room (seed 7, dual mode) the
// floor beyond the carton, the bag and the table stayed barred: without the occlusion shadow far
// recall is 0.81 instead of 0.68 (no other barrier or threshold costs more than 0.07). The stereo
// the grower is not given still measures that floor, with a known noise: a "quiet" pixel of it
// (tolerance stereo_shadow_clear_sigmas x its height noise, at most stereo_shadow_clear_max_m) is
// marked 255 within that tolerance of the plane, 1 off it; filled pixels never are. Marks only end
// or keep shadows: colour still decides every pixel, and a marked pixel is never depth for the
// height test. The quiet pixels' overhead points (a table top, a cabinet) also fill a
// head-clearance grid by the grower's own rule (its 1-in-4 subsample and thresholds), whose cells
// bar the pixels whose ray meets the ground in them and take away their seeds (far_overhang_: the
// cells' ground squares projected into the image and filled): without it the floor the shadow rule
// reaches includes floor under the table's far half and the upper cabinet, and stereo precision
// falls 0.9611 -> 0.9594 (seed 11); with it 0.9646 (0.9617 barring only pixels without the
// grower's depth: the RANSAC seeds under the table's far half were most of stereo mode's false
// ground).
int Pipeline::shadow_clear() {
  const cv::Mat& cloud = world_.cloud;
  shadow_clear_.create(cloud.size(), CV_8UC1);
  const float sigma = params_.effective_stereo_disparity_sigma_px();
  const float k = params_.stereo_shadow_clear_sigmas, cap = params_.stereo_shadow_clear_max_m;
  // The tolerance per unit of disparity noise at depth z is a z with a = k camera_height / (f B);
  // the pixel's noise is max(sigma, gain sqrt(sq / cnt)). Squared and multiplied through by cnt,
  // "tolerance <= cap" and "|h| <= tolerance" need neither a root nor a division per pixel.
  const float a = k * static_cast<float>(calib_.camera_height) / stereo_fB_;
  const bool rough = params_.stereo_noise_gain > 0.f && !noise_count_.empty() &&
                     noise_count_.size() == cloud.size();
  const float g2 = params_.stereo_noise_gain * params_.stereo_noise_gain;
  const float s2 = sigma * sigma, cap2 = cap * cap;
  const float min_count = rough ? static_cast<float>(params_.stereo_noise_window_px) : 0.f;
  const Eigen::Vector3f n = result_.plane.n;
  const float d = result_.plane.d;
  constexpr auto kStereo = static_cast<std::uint8_t>(DepthSource::Stereo);
  const int W = cloud.cols;
  int count = 0;
  // One pixel (the vector loop below makes the same decisions with the same operations).
  auto mark = [&](const float* c, const std::uint8_t* kind, const float* z, const float* used,
                  const float* sq, const float* cnt, int u) {
    const float h = n.x() * c[3 * u] + n.y() * c[3 * u + 1] + n.z() * c[3 * u + 2] + d;
    const float az = a * z[u], az2 = az * az, h2 = h * h;
    const float q = sq != nullptr ? std::max(0.f, sq[u]) : 0.f, m = cnt != nullptr ? cnt[u] : 1.f;
    const bool cand = kind[u] == kStereo && !(used[u] > 0.f) && z[u] > 0.f && m >= min_count &&
                      h == h;  // NOLINT(misc-redundant-expression): NaN test
    const bool quiet = cand && az2 * s2 <= cap2 && az2 * g2 * q <= cap2 * m;
    const bool on = quiet && (h2 <= az2 * s2 || h2 * m <= az2 * g2 * q);
    return static_cast<std::uint8_t>(on ? 255 : quiet ? 1 : 0);
  };
  for (int v = 0; v < cloud.rows; ++v) {
    const float* c = cloud.ptr<float>(v);
    const std::uint8_t* kind = enhanced_.source.ptr<std::uint8_t>(v);
    const float* z = enhanced_.depth.ptr<float>(v);
    const float* used = measured_depth_.ptr<float>(v);
    const float* sq = rough ? noise_sq_sum_.ptr<float>(v) : nullptr;
    const float* cnt = rough ? noise_count_.ptr<float>(v) : nullptr;
    std::uint8_t* o = shadow_clear_.ptr<std::uint8_t>(v);
    int u = 0;
#if CV_SIMD128
    {
      // OpenCV's universal intrinsics: the compiler does not vectorise the 3-channel cloud reads
      // together with the byte output (as in the grower's label pass).
      using namespace cv;
      const v_float32x4 vnx = v_setall_f32(n.x()), vny = v_setall_f32(n.y()),
                        vnz = v_setall_f32(n.z()), vd = v_setall_f32(d), va = v_setall_f32(a);
      const v_float32x4 vs2 = v_setall_f32(s2), vcap2 = v_setall_f32(cap2), vg2 = v_setall_f32(g2);
      const v_float32x4 vmin = v_setall_f32(min_count), zero = v_setzero_f32(),
                        one_f = v_setall_f32(1.f);
      const v_uint32x4 stereo = v_setall_u32(kStereo);
      const v_int32x4 c255 = v_setall_s32(255), c1 = v_setall_s32(1), c0 = v_setzero_s32();
      v_int32x4 quiet_n = v_setzero_s32();
      for (; u + 8 <= W; u += 8) {
        v_int32x4 codes[2];
        for (int g = 0; g < 2; ++g) {
          const int uk = u + 4 * g;
          // Most pixels are not stereo the grower lacks: their cloud is never read.
          const v_float32x4 us = v_load(used + uk);
          const v_float32x4 pre =
              v_reinterpret_as_f32(v_load_expand_q(kind + uk) == stereo) & ~(us > zero);
          if (!v_check_any(pre)) {
            codes[g] = c0;
            continue;
          }
          v_float32x4 px, py, pz;
          v_load_deinterleave(c + 3 * uk, px, py, pz);
          const v_float32x4 h = vnx * px + vny * py + vnz * pz + vd;
          const v_float32x4 zz = v_load(z + uk);
          const v_float32x4 q = sq != nullptr ? v_max(zero, v_load(sq + uk)) : zero;
          const v_float32x4 m = cnt != nullptr ? v_load(cnt + uk) : one_f;
          const v_float32x4 az = va * zz, az2 = az * az, h2 = h * h;
          const v_float32x4 cand = pre & (zz > zero) & (m >= vmin) &
                                   (h == h);  // NOLINT(misc-redundant-expression): NaN test
          const v_float32x4 quiet = cand & (az2 * vs2 <= vcap2) & (az2 * vg2 * q <= vcap2 * m);
          const v_float32x4 on = quiet & ((h2 <= az2 * vs2) | (h2 * m <= az2 * vg2 * q));
          const v_int32x4 qi = v_reinterpret_as_s32(quiet), oi = v_reinterpret_as_s32(on);
          codes[g] = v_select(oi, c255, v_select(qi, c1, c0));
          quiet_n -= qi;  // a true lane is -1
        }
        v_pack_u_store(o + u, v_pack(codes[0], codes[1]));
      }
      count += v_reduce_sum(quiet_n);
    }
#endif
    for (; u < W; ++u) {
      o[u] = mark(c, kind, z, used, sq, cnt, u);
      count += o[u] != 0;
    }
  }
  far_overhang_px_ = 0;
  if (!params_.stereo_far_head_clearance || !(params_.grow.head_clearance_m > 0.f)) return count;
  // Far head clearance: the quiet pixels off the plane (1), on the grower's 1-in-4 subsample,
  // counted per 0.1 m ground cell as overhead (overhang_min_height_m .. head_clearance_m) or low
  // (from 0.12 m, clear of the quiet pixels' own tolerance, to overhang_min_height_m); a cell is
  // overhung by the grower's rule (overhang_min_points overhead, at most one low in eight).
  constexpr int GC = SeededRegionGrower::kOverhangCells;
  constexpr float kCell = SeededRegionGrower::kOverhangCellM, kX0 = -0.5f * GC * kCell;
  auto cell_of = [&](float x, float y) {
    const float fx = (x - kX0) / kCell, fy = y / kCell;
    if (!(fx >= 0.f && fy >= 0.f && fx < float(GC) && fy < float(GC))) return -1;
    return static_cast<int>(fy) * GC + static_cast<int>(fx);
  };
  const float h_over = params_.grow.overhang_min_height_m, h_head = params_.grow.head_clearance_m;
  const float h_low = std::max(params_.grow.ground_height_tol_m, 2.f * cap);
  far_high_.assign(static_cast<std::size_t>(GC * GC), 0);
  far_low_.assign(static_cast<std::size_t>(GC * GC), 0);
  far_low_cm_.assign(static_cast<std::size_t>(GC * GC), 255);
  for (int v = 0; v < cloud.rows; v += 2) {
    const cv::Vec3f* c = cloud.ptr<cv::Vec3f>(v);
    const std::uint8_t* o = shadow_clear_.ptr<std::uint8_t>(v);
    for (int u = 0; u < W; u += 2) {
      if (o[u] != 1) continue;
      const float h = n.x() * c[u][0] + n.y() * c[u][1] + n.z() * c[u][2] + d;
      if (!(h > h_low && h < h_head)) continue;
      const int cell = cell_of(c[u][0], c[u][1]);
      if (cell < 0) continue;
      std::uint16_t& kk = (h >= h_over ? far_high_ : far_low_)[static_cast<std::size_t>(cell)];
      if (kk < 65535) ++kk;
      std::uint8_t& cm = far_low_cm_[static_cast<std::size_t>(cell)];
      if (h >= h_over) cm = std::min(cm, static_cast<std::uint8_t>(std::min(255.f, h * 100.f)));
    }
  }
  far_flag_.assign(static_cast<std::size_t>(GC * GC), 0);
  const int min_pts = params_.grow.overhang_min_points;
  int bx0 = GC, bx1 = -1, by0 = GC, by1 = -1;  // the overhung cells' bounding box
  for (int i = 0; i < GC * GC; ++i) {
    const auto ii = static_cast<std::size_t>(i);
    if (!(far_high_[ii] >= min_pts && 8 * int(far_low_[ii]) <= int(far_high_[ii]))) continue;
    far_flag_[ii] = 1;
    bx0 = std::min(bx0, i % GC);
    bx1 = std::max(bx1, i % GC);
    by0 = std::min(by0, i / GC);
    by1 = std::max(by1, i / GC);
  }
  if (memory_) recall_overhangs(bx0, bx1, by0, by1);
  if (bx1 < 0) return count;
  // Pixels without the grower's depth whose ray meets the ground in such a cell bar the grower:
  // each overhung cell's ground square projected into the colour image and filled (the image of a
  // planar quadrilateral is the quadrilateral of its corners' images), then the pixels with the
  // grower's depth cleared. Cells with a corner less than 0.1 m in front of the camera are left
  // out (their image is unbounded; they are under the wearer, not ahead).
  const Eigen::Matrix3f Rt = result_.attitude.R_world_camera.transpose();
  const Eigen::Vector3f cam(0.f, 0.f, static_cast<float>(calib_.camera_height));
  const float fx = static_cast<float>(K_.fx), fy = static_cast<float>(K_.fy);
  const float cx = static_cast<float>(K_.cx), cy = static_cast<float>(K_.cy);
  // The plane's height at (x, y): the ground point of the cell's corner lies on the fitted plane.
  const bool level = std::fabs(n.z()) > 1e-3f;
  if (!level) return count;
  far_overhang_.create(cloud.size(), CV_8UC1);
  for (int v = 0; v < far_overhang_.rows; ++v)
    std::memset(far_overhang_.ptr<std::uint8_t>(v), 0, static_cast<std::size_t>(W));
  int row0 = cloud.rows, row1 = -1;  // the rows the filled quadrilaterals touch
  for (int y = by0; y <= by1; ++y)
    for (int x = bx0; x <= bx1; ++x) {
      if (!far_flag_[static_cast<std::size_t>(y * GC + x)]) continue;
      float qx[4], qy[4];
      bool ok = true;
      const float xs[4] = {kX0 + kCell * x, kX0 + kCell * (x + 1), kX0 + kCell * (x + 1),
                           kX0 + kCell * x};
      const float ys[4] = {kCell * y, kCell * y, kCell * (y + 1), kCell * (y + 1)};
      for (int q = 0; q < 4 && ok; ++q) {
        const float zg = -(n.x() * xs[q] + n.y() * ys[q] + d) / n.z();
        const Eigen::Vector3f pc = Rt * (Eigen::Vector3f(xs[q], ys[q], zg) - cam);
        ok = pc.z() > 0.1f;
        qx[q] = fx * pc.x() / pc.z() + cx;
        qy[q] = fy * pc.y() / pc.z() + cy;
      }
      if (!ok) continue;
      // Scan conversion of the convex quadrilateral: the pixels whose centres lie inside it (by
      // hand, not cv::fillConvexPoly, which allocates per call).
      const float ymin = std::min({qy[0], qy[1], qy[2], qy[3]});
      const float ymax = std::max({qy[0], qy[1], qy[2], qy[3]});
      const int v0 = std::max(0, static_cast<int>(std::ceil(ymin)));
      const int v1 = std::min(cloud.rows - 1, static_cast<int>(std::floor(ymax)));
      for (int v = v0; v <= v1; ++v) {
        float xl = std::numeric_limits<float>::infinity(), xr = -xl;
        const float fv = static_cast<float>(v);
        for (int e = 0; e < 4; ++e) {
          const int f = (e + 1) % 4;
          const float ya = qy[e], yb = qy[f];
          if ((fv < ya && fv < yb) || (fv > ya && fv > yb)) continue;
          const float xv = ya == yb ? qx[e] : qx[e] + (fv - ya) * (qx[f] - qx[e]) / (yb - ya);
          xl = std::min(xl, ya == yb ? std::min(qx[e], qx[f]) : xv);
          xr = std::max(xr, ya == yb ? std::max(qx[e], qx[f]) : xv);
        }
        const int u0 = std::max(0, static_cast<int>(std::ceil(xl)));
        const int u1 = std::min(W - 1, static_cast<int>(std::floor(xr)));
        if (u0 > u1) continue;
        std::memset(far_overhang_.ptr<std::uint8_t>(v) + u0, 255,
                    static_cast<std::size_t>(u1 - u0 + 1));
        row0 = std::min(row0, v);
        row1 = std::max(row1, v);
      }
    }
  int barred = 0, unseeded = 0;
  for (int v = std::max(0, row0); v <= std::min(row1, cloud.rows - 1); ++v) {
    const std::uint8_t* o = far_overhang_.ptr<std::uint8_t>(v);
    std::uint8_t* pm = result_.prelim_mask.ptr<std::uint8_t>(v);
    for (int u = 0; u < W; ++u) {
      // Under a far overhang the floor is barred with depth too: its seeds are taken away (the
      // mask is this frame's, rebuilt by the ground stage every frame) and it joins the barrier.
      unseeded += o[u] != 0 && pm[u] != 0;
      pm[u] = o[u] != 0 ? 0 : pm[u];
      barred += o[u] != 0;
    }
  }
  far_overhang_px_ = barred;
  result_.prelim_px -= unseeded;
  return count;
}

// 5c. Head-clearance memory (Params::head_memory_frames). A table top seen overhead in one frame
// leaves the view as the walker nears it (the camera looks down; the top passes out of the image's
// side or bottom before the floor under it does), or is seen only in stereo the noise test takes
// away: then nothing in the frame says that the floor under it lacks head clearance, and RANSAC
// seeds it (hazard_room, stereo mode, seed 11: 20 k of the 54 k false-positive pixels were seeds
// on the floor under the table, 8.6 k of them where the top above was outside the image and 10 k
// where it was on a pixel without the grower's depth). The cells found overhung are kept in a
// grid fixed in a frame dead-reckoned from the IMU's heading and the depth odometry's step (where
// it is not known, as in stereo mode: obstacles.walk_frames_per_m, the pace the obstacles'
// memories assume then), and barred again in later frames where the frame cannot see their
// overhead point.
void Pipeline::recall_overhangs(int& bx0, int& bx1, int& by0, int& by1) {
  using detail::HeadMemory;
  constexpr int GC = HeadMemory::kCells;
  constexpr float kCell = HeadMemory::kCellM, kX0 = HeadMemory::kX0;
  // The step: the odometry's where known (estimate_motion ran before the two tasks), else the
  // pace the obstacles' memories assume.
  const double yaw =
      static_cast<double>(result_.heading_change_deg) * (3.14159265358979323846 / 180.0);
  if (result_.odometry.known)
    memory_->begin(yaw, static_cast<double>(result_.odometry.translation_m.x()),
                   static_cast<double>(result_.odometry.translation_m.y()));
  else
    memory_->begin(yaw, 1.0 / static_cast<double>(params_.obstacles.walk_frames_per_m));
  memory_ran_ = true;
  const Eigen::Vector3f n = result_.plane.n;
  const float d = result_.plane.d;
  if (!(std::fabs(n.z()) > 1e-3f)) return;
  const Eigen::Matrix3f Rt = result_.attitude.R_world_camera.transpose();
  const Eigen::Vector3f cam(0.f, 0.f, static_cast<float>(calib_.camera_height));
  const float fx = static_cast<float>(K_.fx), fy = static_cast<float>(K_.fy);
  const float cx = static_cast<float>(K_.cx), cy = static_cast<float>(K_.cy);
  const int W = K_.width, H = K_.height;
  const cv::Mat& measured = enhancer_ ? measured_depth_ : *depth_;
  // A surface at the remembered point: depth within this of the point's (m, and fraction of its
  // depth: the noise of the stereo the noise test rejected, 0.16 m mean on the table top pixels it
  // took away; a point 4 cm off a table top seen at 20 deg lands 0.12 m along the ray from it).
  constexpr float kNearM = 0.1f, kNearFraction = 0.15f;
  // Only the ground within the depth the grower trusts (where RANSAC seeds and height decides);
  // farther, the far head clearance of this frame decides alone.
  const float max_range = std::min(stereo_trusted_depth_m_, static_cast<float>(range_m_[1]));
  const float max_range2 = max_range * max_range;
  int cells = 0;
  for (int y = 0; y < HeadMemory::kSpanY; ++y)
    for (int x = GC / 2 - HeadMemory::kSpanX; x < GC / 2 + HeadMemory::kSpanX; ++x) {
      const auto i = static_cast<std::size_t>(y * GC + x);
      if (far_flag_[i]) continue;
      const float xc = kX0 + kCell * (static_cast<float>(x) + 0.5f);
      const float yc = kCell * (static_cast<float>(y) + 0.5f);
      float h = 0.f;
      if (xc * xc + yc * yc > max_range2 || !memory_->recall(x, y, h)) continue;
      // Its lowest overhead point now: outside the image (or behind the camera), the cell is
      // recalled. On a pixel with the grower's depth this frame's own head clearance decides. On
      // one without, it is recalled only where the depth the grower was not given (stereo the
      // noise test took away, filled) puts a surface at the point; not where there is no depth,
      // nor where the depth lies well beyond or before it (seen through, under or past what was
      // remembered: a sign's or a branch's points smeared along their rays).
      const float zg = -(n.x() * xc + n.y() * yc + d) / n.z();
      const Eigen::Vector3f pc = Rt * (Eigen::Vector3f(xc, yc, zg + h) - cam);
      if (pc.z() > 0.1f) {
        const float u = fx * pc.x() / pc.z() + cx, v = fy * pc.y() / pc.z() + cy;
        if (u >= 0.f && v >= 0.f && u < static_cast<float>(W) && v < static_cast<float>(H)) {
          const int iu = static_cast<int>(u), iv = static_cast<int>(v);
          if (measured.at<float>(iv, iu) > 0.f) continue;
          if (!(std::fabs(depth_->at<float>(iv, iu) - pc.z()) <= pc.z() * kNearFraction + kNearM))
            continue;
        }
      }
      far_flag_[i] = 2;
      ++cells;
      bx0 = std::min(bx0, x);
      bx1 = std::max(bx1, x);
      by0 = std::min(by0, y);
      by1 = std::max(by1, y);
    }
  result_.head_memory_cells = cells;
}

// After the grower: the cells overhung in this frame (the grower's own head clearance and the far
// head clearance, not the remembered ones) are remembered with their lowest overhead point.
void Pipeline::remember_overhangs() {
  using detail::HeadMemory;
  constexpr int GC = HeadMemory::kCells;
  const std::uint8_t* flag = grow_ws_.overhung_cells();
  const std::uint8_t* low_cm = grow_ws_.overhang_height_cm();
  for (int y = 0; y < HeadMemory::kSpanY; ++y)
    for (int x = GC / 2 - HeadMemory::kSpanX; x < GC / 2 + HeadMemory::kSpanX; ++x) {
      const auto i = static_cast<std::size_t>(y * GC + x);
      const bool grown = flag != nullptr && low_cm != nullptr && flag[i] != 0;
      const bool far = far_flag_[i] == 1;
      if (!grown && !far) continue;
      memory_->remember(x, y,
                        std::min(grown ? low_cm[i] : std::uint8_t{255},
                                 far ? far_low_cm_[i] : std::uint8_t{255}));
    }
}

// seeded region growing on the plane and preliminary mask of find_ground().
void Pipeline::grow_ground(const FrameSet& frame) {
  FrameResult& r = result_;
  // Obstacles, overhangs and drop-offs on all the depth (filled pixels are never an obstacle by
  // themselves; the detector reads the source map).
  // The grower, like RANSAC, sees measured depth only (sensor or stereo): a filled pixel is an
  // interpolation and must neither confirm ground (loose colour threshold) nor act as a height
  // barrier; there colour decides, with the strict threshold, as beyond the depth range.
  // The wall stage sees the same depth: it bars exactly pixels the grower would judge by colour.
  const cv::Mat& grow_cloud = enhancer_ ? measured_world_.cloud : world_.cloud;
  const cv::Mat& grow_depth = enhancer_ ? measured_depth_ : *depth_;
  // Two independent tasks (Params::num_threads): the obstacles (task 0), and the off-plane stereo
  // test, the walls and the far stereo marks (task 1) read the same clouds and plane and write only
  // their own results (the marks also take seeds from the preliminary mask, which no stage of task
  // 0 reads); the doors and the grower need both.
  int offplane_px = 0, shadow_px = 0;
  // The head memory (task 1, in shadow_clear) moves with this frame's step: found first.
  if (memory_ && use_shadow_clear_) {
    const auto tm = Clock::now();
    estimate_motion(frame, Status::Ok);
    r.ms.obstacles += ms_since(tm);
  }
  detail::two_tasks(params_.num_threads, [&](int task) {
    if (task == 0) {
      if (params_.detect_doors || params_.obstacles.use_planes) segment_planes();
      detect_obstacles(frame, Status::Ok);
      return;
    }
    // Off-plane stereo (it only ever takes ground away): its barrier joins the grower's below.
    offplane_px = use_offplane_ ? offplane_barrier() : 0;
    const auto tw = Clock::now();
    VerticalPlaneBarrier::Input walls_in{grow_cloud,
                                         grow_depth,
                                         r.plane,
                                         K_,
                                         r.attitude.R_world_camera,
                                         static_cast<float>(calib_.camera_height)};
    if (enhancer_)
      walls_in.all_cloud = &world_.cloud;  // far stereo can still veto a wall seen through
    walls_(walls_in, walls_ws_, walls_res_);
    r.ms.walls = ms_since(tw);
    // Far stereo (Params::stereo_shadow_clear_*): ends occlusion shadows; its overhead cells bar.
    if (use_shadow_clear_) shadow_px = shadow_clear();
  });
  if (params_.detect_doors) detect_doors(frame);
  r.offplane_barrier_px = offplane_px;
  r.offplane_barrier = offplane_px > 0 ? &offplane_ : nullptr;
  r.wall_barrier_px = walls_res_.barrier_px;
  r.walls = &walls_res_;
  auto t0 = Clock::now();
  SeededRegionGrower::Input grow_in{frame.color,
                                    r.prelim_mask,
                                    grow_cloud,
                                    grow_depth,
                                    r.plane,
                                    K_,
                                    r.attitude.R_world_camera,
                                    static_cast<float>(calib_.camera_height)};
  // The grower's barrier: the walls beyond the depth range and the obstacles' and drop-offs' cells.
  const cv::Mat* barrier = nullptr;
  if (obstacles_res_.barrier_px > 0 && walls_res_.barrier_px > 0) {
    barrier_.create(walls_res_.barrier.size(), CV_8UC1);
    for (int v = 0; v < barrier_.rows; ++v) {
      const std::uint8_t* a = walls_res_.barrier.ptr<std::uint8_t>(v);
      const std::uint8_t* b = obstacles_res_.barrier.ptr<std::uint8_t>(v);
      std::uint8_t* o = barrier_.ptr<std::uint8_t>(v);
      for (int u = 0; u < barrier_.cols; ++u) o[u] = a[u] | b[u];
    }
    barrier = &barrier_;
  } else if (obstacles_res_.barrier_px > 0) {
    barrier = &obstacles_res_.barrier;
  } else if (walls_res_.barrier_px > 0) {
    barrier = &walls_res_.barrier;
  }
  if (shadow_px > 0) grow_in.shadow_clear = &shadow_clear_;
  for (const auto& [mask, px] :
       {std::pair<const cv::Mat*, int>{&offplane_, offplane_px},
        std::pair<const cv::Mat*, int>{&far_overhang_, far_overhang_px_}}) {
    if (px == 0) continue;
    if (barrier == nullptr) {
      barrier = mask;
    } else {
      if (barrier != &barrier_) barrier->copyTo(barrier_);
      cv::bitwise_or(barrier_, *mask, barrier_);
      barrier = &barrier_;
    }
  }
  grow_in.barrier = barrier;
  grower_(grow_in, grow_ws_, grown_);
  if (memory_ran_) remember_overhangs();
  r.ms.grow = ms_since(t0);
  r.traversable = grown_.traversable;
  r.expanded = grown_.expanded;
  r.trav_px = grown_.trav_px;
  r.expanded_px = grown_.expanded_px;
  r.expanded_no_depth_px = grown_.expanded_no_depth_px;

  // 7. Direction cues.
  t0 = Clock::now();
  // The scan's unknown bins make their sectors Unknown (an overhang or a body the ground cannot
  // show); without obstacle detection the scan has no bins and decides nothing.
  sonifier_(
      {grown_.traversable, world_.cloud, r.plane, K_, r.attitude.R_world_camera,
       static_cast<float>(calib_.camera_height), Status::Ok, r.scan.bins() > 0 ? &r.scan : nullptr},
      sonify_ws_, sonify_state_, r.cues);
  r.ms.sonify = ms_since(t0);
}

const Pipeline::FrameResult& Pipeline::process(const FrameSet& frame) {
  const auto t_start = Clock::now();
  begin_frame(frame);
  if (check_inputs(frame) && estimate_attitude(frame) && enhance_depth(frame) && build_clouds() &&
      find_ground()) {
    grow_ground(frame);
    result_.status = Status::Ok;
  }
  if (result_.status != Status::Ok && memory_) memory_->reset();  // no ground: the memory ends
  result_.ms.total = ms_since(t_start);
  return result_;
}

}  // namespace trav
