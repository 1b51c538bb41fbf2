#pragma once
/// \file simulator.hpp
/// The `sim:NAME` source: an analytic ray-caster of walkable scenes (docs/simulator.md).
///
/// Every frame is rendered from scratch by casting one ray per pixel against planes/rectangles,
/// axis-aligned boxes, vertical cylinders and spheres:
///  - colour (CV_8UC3 BGR 640x480): per-surface textured albedo (value noise at several scales,
///    tiles, decals), Lambertian + ambient shading, exposure, vignetting, gamma and sensor noise;
///  - depth (CV_32FC1 metres, 0 = none, registered to colour) from a structured-light model:
///    range limits, sigma_z growing with z^2, disparity quantisation, dropout with range, grazing
///    incidence, dark/specular materials, depth edges, projector and IR-camera shadows, holes;
///  - the rectified IR stereo pair (active: projected dots; or passive: texture only) with the true
///    disparity of the left image;
///  - IMU samples (200 Hz) of a walking, swaying head: specific force and body rates with noise;
///  - ground truth: traversable mask, noise-free depth and the virtual scan (nearest body, overhang
///    and drop-off per bearing bin, trav::VirtualScan) computed from the analytic geometry.
/// The same options (seed included) give bit-identical frames, in any order (seek) and with any
/// number of threads.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "traversable/calibration.hpp"
#include "traversable/door_detector.hpp"
#include "traversable/export.hpp"
#include "traversable/frame_set_source.hpp"
#include "traversable/types.hpp"

namespace trav {

/// Structured-light depth sensor model (R200/Kinect-like). All distances are depth z along the
/// colour camera's optical axis, metres. docs/simulator.md gives the formulas.
struct SimDepthModel {
  double min_range_m = 0.4;  ///< m, indoor: nearer than this there is no depth, > 0
  double max_range_m = 4.0;  ///< m, indoor: farther than this there is no depth, > min_range_m
  double outdoor_min_range_m = 0.5;  ///< m, outdoor scenes, > 0
  double outdoor_max_range_m = 6.0;  ///< m, outdoor scenes, > outdoor_min_range_m
  double sigma_z_coeff = 1.5e-3;     ///< 1/m: sigma_z = sigma_z_coeff * z^2 (Gaussian), >= 0
  /// px: the sensor's disparity (fx * stereo baseline / z) is rounded to multiples of this, > 0
  double disparity_step_px = 1.0 / 16.0;
  double random_dropout = 0.02;  ///< probability of a lone missing pixel anywhere in range, [0, 1]
  double blob_holes =
      0.02;  ///< fraction of the image lost to round holes of 2-6 px radius, [0, 0.3]
  /// extra dropout probability at the far range limit, growing as ((z - min) / (max - min))^2, [0,
  /// 1]
  double range_dropout = 0.3;
  double outdoor_dropout = 0.15;  ///< extra dropout everywhere in outdoor scenes (sunlight), [0, 1]
  /// below this |cos| of the incidence angle, dropout rises linearly to 1 at grazing, [0, 1)
  double grazing_cos = 0.2;
  double edge_dropout = 0.5;  ///< probability at a depth discontinuity (> 4 % of z), [0, 1]
};

struct SimOptions {
  int frames = 90;             ///< frames in the sequence, >= 1
  double fps = 30.0;           ///< colour/depth frame rate, Hz, in (0, 1000]
  double imu_rate_hz = 200.0;  ///< accelerometer+gyro rate, Hz, in [fps, 10000]
  std::uint64_t seed = 1;      ///< all noise is seeded: same options -> bit-identical frames
  bool walking = true;         ///< walk forward ~1 m/s with head bob/sway; false = standing still
  bool render_stereo =
      true;  ///< also render the IR stereo pair (active, projected dots) + gt_disparity
  bool passive_stereo = false;  ///< render a passive (texture-only, no dots) pair instead (outdoor)
  bool depth_noise =
      true;  ///< structured-light noise/range/dropout model on; false = perfect depth in range
  /// outdoor scenes: obstacles, trees and walls cast hard sun shadows (on any surface); off by
  /// default, a harder test for colour region growing (shadow edges across the ground)
  bool sun_shadows = false;
  /// Illumination, (0, 1]: 1 = the scene's own light; below 1 the ambient light and the sun are
  /// dimmed (dusk, a dark room). The colour camera at its highest gain shows the scene darker by
  /// this factor with its noise amplified by 1/sqrt(light); a passive IR pair dims the same way,
  /// an active pair keeps its projected dots (the structured-light sensor is its own light).
  double light = 1.0;
  /// [0, 1], outdoor scenes: sunlight drowns the structured-light pattern on sunlit surfaces, extra
  /// dropout sun_washout * min(1, 1.5 cos(sun incidence)). 1: a Kinect-class sensor in direct sun
  /// (almost no depth on sunlit ground). 0, the default: the sensor keeps working outdoors (the
  /// structure-mode outdoor scenes assume it).
  double sun_washout = 0.0;
  int num_threads =
      2;  ///< rows are rendered by at most this many cv::parallel_for_ stripes, [1, 16]
  /// Fill FrameSet::gt_scan: the ground-truth virtual scan of every frame from the noise-free
  /// geometry (docs/simulator.md, "Ground-truth scan"); false leaves gt_scan with 0 bins.
  bool ground_truth_scan = true;
  double scan_bin_deg = 2.0;  ///< deg, width of the ground-truth scan's bearing bins, (0, 30]
  /// m, the truth's far limit d2: bins with nothing of a kind nearer than this hold kNone, (0,
  /// 100]. 10 m: the stereo camera's far limit in Sound of Vision (Table III), beyond every
  /// sensor's d2.
  double d2_truth_m = 10.0;
  SimDepthModel depth_model;  ///< used when depth_noise (the range limits always apply)
};

/// True pose of the colour camera (= IMU) at an instant, in the scene frame: z up, ground of the
/// start position at z = 0, y the walking direction of a scene with zero heading.
struct SimPose {
  Eigen::Matrix3d R_world_camera = Eigen::Matrix3d::Identity();  ///< colour camera -> scene
  Eigen::Vector3d position = Eigen::Vector3d::Zero();            ///< m, camera centre in the scene
};

/// Ground truth of a door scene's doors and door-like things at one instant
/// (SimSource::door_truth; docs/simulator.md, "Door scenes").
struct SimDoorTruth {
  /// "open", "ajar", "closed"; look-alikes: "wardrobe", "niche", "cabinet"
  std::string kind;
  bool is_door = false;                  ///< false: a look-alike, never to be reported as a door
  DoorState state = DoorState::Unknown;  ///< a door's state; Unknown for a look-alike
  float width_m = 0.f;                   ///< m, clear width of the opening (or the thing's front)
  float height_m = 0.f;                  ///< m, floor to lintel (or the thing's top)
  /// deg and m: the centre of the opening on the wall's face at half its height, in the frame of
  /// DoorDetector and the ground-truth scan (origin below the camera, y the horizontal projection
  /// of the optical axis, bearing positive to the right, distance horizontal)
  float bearing_deg = 0.f, distance_m = 0.f;
  /// the opening's four corners (floor and lintel at both jambs) project into the colour image
  /// with a 2 px margin and in front of the camera
  bool in_view = false;
};

/// The built-in scene names: office, corridor, school_road, playground, dropoff, steps, open_field,
/// the hazard scenes and the door scenes `doors` and `door_lookalikes` (docs/simulator.md).
TRAV_EXPORT std::vector<std::string> sim_scene_names();

/// What a built-in scene is, without rendering it: the metadata parameter selection reads
/// (SourceRegistry::hints(), trav-run --preset auto).
struct SimSceneInfo {
  std::string name;
  bool outdoor = false;  ///< sky, sunlight, outdoor depth range (SimSource::outdoor())
};
/// The scene called `name` (without "sim:"), nullopt for a name not in sim_scene_names().
TRAV_EXPORT std::optional<SimSceneInfo> sim_scene_info(const std::string& name);

class TRAV_EXPORT SimSource : public FrameSetSource {
 public:
  /// `scene` is one of sim_scene_names() (without the "sim:" prefix). Throws ConfigError listing
  /// the valid names for an unknown scene, and naming every invalid option.
  explicit SimSource(const std::string& scene, SimOptions options = {});
  ~SimSource() override;

  const Calibration& calibration() const override;
  std::string describe() const override;  ///< "sim:office"
  std::optional<std::size_t> size() const override;
  bool seek(std::size_t index) override;
  bool has_ground_truth() const override { return true; }

  const SimOptions& options() const;
  /// Timestamp of frame `index`: 1 s + index / fps, ns.
  Timestamp stamp_of(std::size_t index) const;
  /// True pose of the camera at `stamp` (any instant, also between frames).
  SimPose pose_at(Timestamp stamp) const;
  /// The scene's true camera height above the user's ground when not bobbing, m (the calibration
  /// says the nominal 1.5).
  double true_camera_height() const;
  /// True when the scene is outdoors (sky, sunlight, outdoor depth range).
  bool outdoor() const;
  /// The scene's doors and door-like things as seen at `stamp` (the true pose); empty for a scene
  /// without any (only `doors` and `door_lookalikes` have them). Allocates the returned vector.
  std::vector<SimDoorTruth> door_truth(Timestamp stamp) const;

 protected:
  Grab do_grab(FrameSet& out) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Simulator scenes played back to back as one sequence (`sim:office+school_road`): walking out of
/// a door is an indoor scene followed by an outdoor one. Each part renders `options.frames` frames
/// of its scene with the shared options (outdoor parts with a passive pair: sunlight drowns the
/// projector); stamps and indices run on without a gap (1 s + index / fps), so the sequence looks
/// like one recording. The calibration is the first part's (every scene has the same cameras; the
/// depth range stated is the first part's); its rig.environment is unknown when the parts are
/// indoors and outdoors (a single SimSource states its scene's).
class TRAV_EXPORT SimSequenceSource : public FrameSetSource {
 public:
  /// `scenes`: at least one name of sim_scene_names(). Throws ConfigError as SimSource does.
  SimSequenceSource(const std::vector<std::string>& scenes, SimOptions options = {});
  ~SimSequenceSource() override;

  const Calibration& calibration() const override;
  std::string describe() const override;  ///< "sim:office+school_road"
  std::optional<std::size_t> size() const override;
  bool seek(std::size_t index) override;
  bool has_ground_truth() const override { return true; }

  /// Index of the first frame of part `k` (k < parts()).
  std::size_t part_start(std::size_t k) const;
  std::size_t parts() const;
  /// The part that renders frame `index`.
  const SimSource& part_of(std::size_t index) const;

 protected:
  Grab do_grab(FrameSet& out) override;

 private:
  std::vector<std::unique_ptr<SimSource>> parts_;
  Calibration calib_;
  std::size_t next_ = 0;
  std::size_t per_part_ = 0;
  std::string name_;
};

}  // namespace trav
