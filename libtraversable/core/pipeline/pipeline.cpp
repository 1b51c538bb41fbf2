#include "traversable/pipeline.hpp"

#include <chrono>
#include <sstream>
#include <utility>

#include "mat_util.hpp"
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

}  // namespace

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
  constexpr detail::Check check{"pipeline."};
  check(pr, min_valid_depth_fraction >= 0.f && min_valid_depth_fraction <= 1.f,
        "min_valid_depth_fraction", min_valid_depth_fraction, "in [0, 1]");
  check(pr, previous_plane_frames >= 0 && previous_plane_frames <= 300, "previous_plane_frames",
        previous_plane_frames, "in [0, 300]");
  check(pr,
        stereo_disparity_sigma_px == kAutoSigma ||
            (stereo_disparity_sigma_px >= 0.f && stereo_disparity_sigma_px <= 10.f),
        "stereo_disparity_sigma_px", stereo_disparity_sigma_px,
        "in [0, 10], or -1 for automatic (from stereo.preset)");
  // Checked in every mode: a value out of range is a mistake even where this mode ignores it.
  append_section(pr, enhancer.validate(), "DepthEnhancer::Params::", "enhance");
  append_section(pr, stereo.validate(matcher), "StereoParams::", "stereo");
  return pr;
}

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
  }
  result_.obstacles.reserve(2 * ObstacleDetector::kMaxObstacles);
  result_.doors.reserve(DoorDetector::kMaxDoors);
}

// The IMU's heading change over the frame's samples, degrees, positive = turned right (for the
// obstacle tracks' bearings): gyro rotated into the world, its vertical component integrated.
float Pipeline::yaw_change_deg(const FrameSet& frame, const Eigen::Matrix3f& R_world_camera) const {
  const std::vector<ImuSample>& imu = frame.imu;
  if (imu.size() < 2) return 0.f;
  const Eigen::Vector3f up_in_imu =
      (R_world_camera * calib_.R_camera_imu.cast<float>()).transpose() * Eigen::Vector3f::UnitZ();
  double yaw = 0.0;
  int n = 0;
  for (std::size_t i = 1; i < imu.size(); ++i) {
    if (!imu[i].has_gyro) continue;
    const double dt = to_seconds(imu[i].stamp - imu[i - 1].stamp);
    if (!(dt > 0.0 && dt < 0.1)) continue;
    yaw += static_cast<double>(up_in_imu.dot(imu[i].gyro)) * dt;
    ++n;
  }
  if (n == 0) return 0.f;
  // The first sample's interval (from the previous frame's last sample) is not in this frame's set:
  // scale by the mean interval.
  yaw *= static_cast<double>(n + 1) / static_cast<double>(n);
  return static_cast<float>(-yaw * 180.0 / 3.14159265358979323846);  // counter-clockwise = left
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
  in.stereo_fB = stereo_fB_;
  in.stereo_sigma_px = params_.effective_stereo_disparity_sigma_px();
  in.yaw_change_deg = status == Status::Ok || r.attitude.status == Status::Ok
                          ? yaw_change_deg(frame, r.attitude.R_world_camera)
                          : 0.f;
  obstacles_(in, obstacles_ws_, obstacles_state_, obstacles_res_);
  r.scan = obstacles_res_.scan;  // capacity reused
  r.obstacles.clear();
  if (status == Status::Ok)
    r.obstacles.insert(r.obstacles.end(), obstacles_res_.obstacles.begin(),
                       obstacles_res_.obstacles.end());
  r.obstacle_barrier_px = status == Status::Ok ? obstacles_res_.barrier_px : 0;
  r.ms.obstacles += ms_since(t0);
}

void Pipeline::detect_doors() {
  FrameResult& r = result_;
  const auto t0 = Clock::now();
  const float h = static_cast<float>(calib_.camera_height);
  planes_({world_.cloud, enhancer_ ? &enhanced_.source : nullptr, &r.plane, h}, planes_ws_,
          planes_res_);
  doors_({world_.cloud, planes_res_, params_.planes.sample_step, &r.plane, h}, doors_ws_,
         doors_state_, doors_res_);
  r.doors.clear();
  r.doors.insert(r.doors.end(), doors_res_.doors.begin(), doors_res_.doors.end());
  r.doors_checked = true;
  r.ms.doors = ms_since(t0);
}

void Pipeline::reset() {
  attitude_state_.reset();
  obstacles_state_.reset();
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

const Pipeline::FrameResult& Pipeline::process(const FrameSet& frame) {
  const auto t_start = Clock::now();
  FrameResult& r = result_;
  frame_ = &frame;
  r.ms = StageTimes{};
  r.reason.clear();
  r.encodable = EncodableLimits{};  // unknown until the attitude is
  r.has_plane = false;
  r.valid_depth_px = r.prelim_px = r.wall_barrier_px = 0;
  r.walls = nullptr;
  r.depth = &frame.depth;
  r.depth_source = nullptr;
  r.density = DepthEnhancer::Density{};
  r.prelim_mask = cv::Mat();
  r.cloud = &world_.cloud;
  r.doors.clear();  // a frame that fails before the doors stage reports none (never the last ones)
  r.doors_checked = false;

  auto finish = [&]() -> const FrameResult& {
    r.ms.total = ms_since(t_start);
    return r;
  };

  if (!frame.error.empty()) {
    fail(Status::BadFrame, frame.error);
    return finish();
  }
  if (frame.color.empty()) {
    fail(Status::BadFrame, "frame has no colour image");
    return finish();
  }
  if (frame.color.type() != CV_8UC3 || frame.color.cols != K_.width ||
      frame.color.rows != K_.height) {
    std::ostringstream os;
    os << "colour image is " << frame.color.cols << "x" << frame.color.rows << " type "
       << frame.color.type() << ", calibration expects " << K_.width << "x" << K_.height
       << " CV_8UC3";
    fail(Status::BadFrame, os.str());
    return finish();
  }
  const bool needs_sensor_depth =
      !enhancer_ || params_.enhancer.mode == DepthEnhancer::Mode::Sensor;
  if (needs_sensor_depth && frame.depth.empty()) {
    fail(Status::InsufficientDepth, "frame has no depth image");
    return finish();
  }
  if (!frame.depth.empty() &&
      (frame.depth.type() != CV_32FC1 || frame.depth.size() != frame.color.size())) {
    std::ostringstream os;
    os << "depth image is " << frame.depth.cols << "x" << frame.depth.rows << " type "
       << frame.depth.type() << ", expected " << frame.color.cols << "x" << frame.color.rows
       << " CV_32FC1 registered to colour";
    fail(Status::BadFrame, os.str());
    return finish();
  }

  // 1. Attitude from the IMU samples of the frame's period.
  attitude_(frame.imu, frame.stamp, attitude_state_, r.attitude);
  if (r.attitude.status != Status::Ok) {
    fail(r.attitude.status, std::string("attitude: ") + to_string(r.attitude.status));
    return finish();
  }
  {
    const auto te = Clock::now();
    r.encodable = encodable_(K_, range_m_, r.attitude.R_world_camera,
                             static_cast<float>(calib_.camera_height));
    r.ms.obstacles = ms_since(te);
  }

  // 2. Depth enhancement (stereo / dual / densification), when configured.
  auto t0 = Clock::now();
  const cv::Mat* depth = &frame.depth;
  const cv::Mat* ransac_cloud = &world_.cloud;
  if (enhancer_) {
    (*enhancer_)(frame, enhance_ws_, enhanced_);
    r.ms.enhance = ms_since(t0);
    r.density = enhanced_.density;
    if (enhanced_.status != Status::Ok) {
      fail(enhanced_.status, "depth enhancer: " + enhanced_.message);
      return finish();
    }
    depth = &enhanced_.depth;
    // RANSAC and the grower get measured depth only: filled pixels never decide where the ground
    // is, and stereo depth only where its expected height error is within half the grower's ground
    // tolerance (stereo_trusted_depth_m_, fixed at construction). Farther stereo pixels are left to
    // colour, as beyond a depth sensor's range; the sonifier still uses all of it for distances.
    measured_depth_.create(enhanced_.depth.size(), CV_32FC1);
    const float zmax = stereo_trusted_depth_m_;
    for (int v = 0; v < measured_depth_.rows; ++v) {
      const float* src = enhanced_.depth.ptr<float>(v);
      const std::uint8_t* kind = enhanced_.source.ptr<std::uint8_t>(v);
      float* dst = measured_depth_.ptr<float>(v);
      for (int u = 0; u < measured_depth_.cols; ++u) {
        const bool keep =
            kind[u] == static_cast<std::uint8_t>(DepthSource::Sensor) ||
            (kind[u] == static_cast<std::uint8_t>(DepthSource::Stereo) && src[u] <= zmax);
        dst[u] = keep ? src[u] : 0.f;
      }
    }
  }
  r.depth = depth;
  if (enhancer_) r.depth_source = &enhanced_.source;

  // 3. World-frame cloud.
  t0 = Clock::now();
  transform_({*depth, K_, r.attitude.R_world_camera, static_cast<float>(calib_.camera_height)},
             world_);
  if (enhancer_) {
    transform_(
        {measured_depth_, K_, r.attitude.R_world_camera, static_cast<float>(calib_.camera_height)},
        measured_world_);
    ransac_cloud = &measured_world_.cloud;
  }
  r.ms.transform = ms_since(t0);
  r.valid_depth_px = world_.valid_px;
  const double valid_fraction =
      static_cast<double>(world_.valid_px) / static_cast<double>(K_.width * K_.height);
  if (valid_fraction < params_.min_valid_depth_fraction) {
    std::ostringstream os;
    os << "only " << world_.valid_px << " valid depth pixels (" << valid_fraction * 100.0 << " %)";
    fail(Status::InsufficientDepth, os.str());
    return finish();
  }

  // 4. Ground plane.
  t0 = Clock::now();
  const bool use_prior =
      have_previous_plane_ && previous_plane_age_ <= params_.previous_plane_frames;
  ransac_({*ransac_cloud, use_prior ? &previous_plane_ : nullptr}, ransac_ws_, ground_);
  r.ms.ransac = ms_since(t0);
  // The preliminary mask is shared by header (no copy); it is the RANSAC workspace's buffer.
  r.prelim_mask = ground_.ground_mask;
  r.prelim_px = ground_.prelim_px;
  if (ground_.status != Status::Ok) {
    ++previous_plane_age_;
    fail(ground_.status, std::string("ground: ") + to_string(ground_.status));
    return finish();
  }
  r.has_plane = true;
  r.plane = ground_.plane;
  previous_plane_ = ground_.plane;
  have_previous_plane_ = true;
  previous_plane_age_ = 0;

  // 5. Obstacles, overhangs and drop-offs on all the depth (filled pixels are never an obstacle by
  // themselves; the detector reads the source map).
  detect_obstacles(frame, Status::Ok);
  if (params_.detect_doors) detect_doors();

  // 6. Walls beyond the depth range, then expansion by seeded region growing.
  // The grower, like RANSAC, sees measured depth only (sensor or stereo): a filled pixel is an
  // interpolation and must neither confirm ground (loose colour threshold) nor act as a height
  // barrier; there colour decides, with the strict threshold, as beyond the depth range.
  // The wall stage sees the same depth: it bars exactly pixels the grower would judge by colour.
  const cv::Mat& grow_cloud = enhancer_ ? measured_world_.cloud : world_.cloud;
  const cv::Mat& grow_depth = enhancer_ ? measured_depth_ : *depth;
  t0 = Clock::now();
  VerticalPlaneBarrier::Input walls_in{grow_cloud,
                                       grow_depth,
                                       ground_.plane,
                                       K_,
                                       r.attitude.R_world_camera,
                                       static_cast<float>(calib_.camera_height)};
  if (enhancer_)
    walls_in.all_cloud = &world_.cloud;  // far stereo can still veto a wall seen through
  walls_(walls_in, walls_ws_, walls_res_);
  r.ms.walls = ms_since(t0);
  r.wall_barrier_px = walls_res_.barrier_px;
  r.walls = &walls_res_;
  t0 = Clock::now();
  SeededRegionGrower::Input grow_in{frame.color,
                                    ground_.ground_mask,
                                    grow_cloud,
                                    grow_depth,
                                    ground_.plane,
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
  grow_in.barrier = barrier;
  grower_(grow_in, grow_ws_, grown_);
  r.ms.grow = ms_since(t0);
  r.traversable = grown_.traversable;
  r.expanded = grown_.expanded;
  r.trav_px = grown_.trav_px;
  r.expanded_px = grown_.expanded_px;
  r.expanded_no_depth_px = grown_.expanded_no_depth_px;

  // 7. Direction cues.
  t0 = Clock::now();
  sonifier_({grown_.traversable, world_.cloud, ground_.plane, K_, r.attitude.R_world_camera,
             static_cast<float>(calib_.camera_height), Status::Ok},
            sonify_ws_, sonify_state_, r.cues);
  r.ms.sonify = ms_since(t0);
  r.status = Status::Ok;
  return finish();
}

}  // namespace trav
