#pragma once
/// \file plane_segmenter.hpp
/// Planar surfaces of the scene (Sound of Vision's indoor scenario: walls, table tops, steps,
/// cabinet fronts) from the organised world cloud, labelled vertical / horizontal / other, with
/// their extent and height above the ground.
///
/// Method (organised segmentation on a sample grid, in the spirit of Holz & Behnke's fast
/// organised plane segmentation and Feng et al.'s agglomerative clustering, done on the grid of
/// every `sample_step`-th pixel):
///  1. Normals per sample from the cross product of its left-right and up-down neighbours' world
///     points (no normal across a depth jump: a neighbour farther than `max_jump_rel` x range).
///  2. Region growing over the 4-connected grid: a neighbour joins when its normal is within
///     `grow_angle_deg` of the region's plane and its point within a depth-dependent distance
///     (`dist_a_m` + `dist_b_per_m` x range^2, the sensor's noise model) of that plane; the
///     region's plane is refitted (least squares on its moments) each time it doubles.
///  3. Merging across the image: regions of at least `min_samples` whose planes agree (normal
///  within
///     `merge_angle_deg`, each centroid within `merge_dist_m` of the other's plane) are one
///     surface, e.g. a wall cut in two by a door frame or a table top behind a cup.
///  4. Per surface: least-squares plane, rms residual, orientation from the angle between its
///  normal
///     and the ground normal (`vertical_tol_deg`, `horizontal_tol_deg`), a role (floor, step up,
///     step down, table top, wall, other) from its height, and its extent: bearings, nearest
///     horizontal distance, bottom and top above the ground, length along its horizontal in-plane
///     axis and width across it.
///
/// Why hand-written rather than cv::rgbd::RgbdPlane or PCL's OrganizedMultiPlaneSegmentation: both
/// were measured in bench/plane_segmenter_bench.cpp on the same 640x480 scenes
/// (docs/performance.md, docs/stages/planes.md): they work on every pixel and take tens of
/// milliseconds, against a budget of 3 ms; neither labels orientation or heights above a ground
/// plane.
///
/// Frames: world frame of WorldFrameTransformer (z up, y forward, camera centre at (0, 0, h)).
/// Heights are measured from the given ground plane, or from world z = 0 when there is none.
/// Filled depth (DepthSource::Filled) is never used: an interpolation is no evidence of a surface.
/// Deterministic; no allocation per frame after the first frame of a size.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "traversable/export.hpp"
#include "traversable/types.hpp"

namespace trav {

/// Orientation of a planar surface relative to the ground.
enum class PlaneOrientation : std::uint8_t { Vertical, Horizontal, Other };
TRAV_EXPORT const char* to_string(PlaneOrientation o);  ///< "vertical" | "horizontal" | "other"

/// What a planar surface is to a walker, from its orientation and height.
enum class PlaneRole : std::uint8_t {
  Floor,      ///< horizontal, within floor_tol_m of the ground
  StepUp,     ///< horizontal, above the floor up to step_max_m (a tread, a kerb, a low platform)
  StepDown,   ///< horizontal, below the floor (a tread down, a sunken floor)
  TableTop,   ///< horizontal, between step_max_m and table_max_m (tables, desks, counters, beds)
  HighShelf,  ///< horizontal, higher than table_max_m
  Wall,       ///< vertical, standing on the ground (bottom within stand_tol_m) and tall
  Front,  ///< vertical, not a wall: a cabinet front, a riser, a box side, a door leaf off the floor
  Slope,  ///< neither vertical nor horizontal (a ramp, a slanted lid)
};
TRAV_EXPORT const char* to_string(PlaneRole r);

/// One planar surface.
struct PlanarSurface {
  Eigen::Vector3f n = Eigen::Vector3f::UnitZ();  ///< unit normal (world), pointing to the camera
  float d = 0.f;                                 ///< plane n.p + d = 0 (world, m)
  Eigen::Vector3f centroid = Eigen::Vector3f::Zero();  ///< m, world
  PlaneOrientation orientation = PlaneOrientation::Other;
  PlaneRole role = PlaneRole::Slope;
  int samples = 0;       ///< grid samples in the surface
  float rms_m = 0.f;     ///< m, rms point-to-plane residual
  float tilt_deg = 0.f;  ///< deg, angle between the normal and the ground's up
  float height_m = 0.f;  ///< m, centroid's height above the ground
  float bottom_m = 0.f;  ///< m, lowest point above the ground
  float top_m = 0.f;     ///< m, highest point above the ground
  float length_m = 0.f;  ///< m, extent along the horizontal in-plane axis (`axis`)
  float width_m = 0.f;   ///< m, extent across it, in the plane (vertical span for a wall)
  Eigen::Vector3f axis = Eigen::Vector3f::UnitX();  ///< horizontal in-plane axis (world, unit)
  float axis_min_m = 0.f;  ///< m, extent along `axis` of the projections axis.p of its points
  float axis_max_m = 0.f;
  float distance_m = 0.f;  ///< m, nearest horizontal distance from the point below the camera
  float from_deg = 0.f;    ///< deg, left-most bearing (positive = right)
  float to_deg = 0.f;      ///< deg, right-most bearing
};

class TRAV_EXPORT PlaneSegmenter {
 public:
  static constexpr int kMaxPlanes = 64;  ///< capacity of the surface list (largest first)

  struct Params {
    int sample_step = 4;      ///< px, 1..8: every this-many-th pixel in u and v is a sample
    float max_range_m = 8.f;  ///< m, (0, 40]: farther points are ignored
    float max_jump_rel =
        0.08f;  ///< (0, 1]: no normal across neighbours farther apart than this x range
    float grow_angle_deg = 15.f;  ///< deg, (0, 45]: normal tolerance when growing
    float dist_a_m = 0.015f;      ///< m, > 0: point-to-plane tolerance when growing, at 0 m ...
    float dist_b_per_m = 0.006f;  ///< 1/m, >= 0: ... plus this x range^2 (sensor depth noise)
    int min_samples = 40;         ///< >= 3: a region with fewer samples is no surface
    float merge_angle_deg = 8.f;  ///< deg, [0, 45]: merge regions with normals this close ...
    float merge_dist_m = 0.05f;   ///< m, >= 0: ... and centroids this close to the other's plane
    float vertical_tol_deg =
        12.f;  ///< deg, [0, 45]: vertical when the normal is this close to horizontal
    float horizontal_tol_deg =
        12.f;  ///< deg, [0, 45]: horizontal when the normal is this close to up
    // Roles.
    float floor_tol_m =
        0.06f;  ///< m, (0, 0.5): a horizontal surface this close to the ground is floor
    float step_max_m = 0.40f;   ///< m, > floor_tol_m: higher horizontal surfaces are table tops
    float table_max_m = 1.20f;  ///< m, > step_max_m: higher ones are shelves
    float stand_tol_m =
        0.15f;  ///< m, >= 0: a vertical surface starting this low stands on the ground
    float wall_min_top_m = 1.5f;     ///< m, > 0: ... and a wall reaches at least this high
    float wall_min_length_m = 0.5f;  ///< m, >= 0: ... and is at least this long

    /// Lists every violated rule (empty when valid).
    std::vector<std::string> validate() const;
  };

  struct Input {
    const cv::Mat& cloud;  ///< CV_32FC3 world cloud (WorldFrameTransformer), NaN = no point
    /// CV_8UC1 DepthSource per pixel (same size), or nullptr: every point is measured
    const cv::Mat* source = nullptr;
    const Plane* ground = nullptr;  ///< ground plane of the frame, nullptr: world z = 0
    float camera_height_m = 1.5f;   ///< camera centre is (0, 0, camera_height_m)
  };

  /// Scratch buffers, reused across frames: give each thread its own. Their layout is private
  /// (plane_segmenter.cpp); the first frame of a size allocates them, later frames nothing.
  struct TRAV_EXPORT Workspace {
    Workspace();
    ~Workspace();
    Workspace(Workspace&&) noexcept;
    Workspace& operator=(Workspace&&) noexcept;
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    struct Scratch;  ///< defined in plane_segmenter.cpp

   private:
    friend class PlaneSegmenter;
    std::unique_ptr<Scratch> scratch_;
  };
  struct Result {
    Status status = Status::NotReady;   ///< Ok, or InsufficientDepth when no sample has a point
    std::vector<PlanarSurface> planes;  ///< largest first, at most kMaxPlanes
    /// CV_8UC1 grid (rows = ceil(H / step), cols = ceil(W / step)): 1 + index in `planes`, 0 none.
    /// Sample (r, c) is pixel (r * step, c * step).
    cv::Mat labels;
    int valid_samples = 0;  ///< samples with a measured point in range
  };

  explicit PlaneSegmenter(Params params);
  const Params& params() const { return params_; }
  /// Throws InputError when the cloud or the source map has the wrong type or size.
  void operator()(const Input& in, Workspace& ws, Result& out) const;

 private:
  Params params_;
};

}  // namespace trav
