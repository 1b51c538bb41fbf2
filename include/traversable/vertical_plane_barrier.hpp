#pragma once
/// \file vertical_plane_barrier.hpp
/// Walls beyond the depth range: which pixels *without* depth look at a wall rather than at the
/// floor.
///
/// A wall of the floor's own colour whose far part lies beyond the depth sensor's range cannot be
/// told from floor by colour, and a single no-depth pixel has no height. But the near part of the
/// same wall *was* measured. This stage fits vertical planes to the off-ground depth points (seen
/// from above, a wall is a line of floor cells holding points over a range of heights), and marks
/// every no-depth pixel whose viewing ray meets such a plane, inside the plane's extent, before it
/// meets the ground plane: that pixel sees the wall, not floor. The SeededRegionGrower takes the
/// mask as a barrier (colour-only growth never enters it); pixels with depth are left to height.
///
/// Extent: along the wall, the span of its inlier cells, and beyond an end only when that end was
/// cut by the sensor's range, not by the wall's own end: the end lies at the frame's depth reach,
/// the wall runs away from the camera there (so its continuation is beyond the reach), and no probe
/// just beyond the end sees through where the wall would be (measured depth clearly farther than
/// the probe: a doorway or the wall's real end within range). Such an end is extended to
/// `max_range_m` from the camera. A wall with no such end is left alone: within the range its
/// no-depth pixels are dropouts or dark parts, the grower's business (occlusion shadow, edges).
/// Vertically: from the ground (when the structure reaches down to `min_height_m`, i.e. stands on
/// the floor) to its highest measured point plus `end_margin_m`.
///
/// Frames: world frame of WorldFrameTransformer (z up, y forward, camera centre at (0, 0, h)),
/// heights measured from the given ground plane. Deterministic: the line RANSAC uses its own fixed
/// seed, so the same input gives the same mask. docs/stages/grower_and_sonifier.md, "Walls beyond
/// the depth range".

#include <Eigen/Core>
#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/types.hpp"

namespace trav {

class TRAV_EXPORT VerticalPlaneBarrier {
 public:
  static constexpr int kMaxPlanes = 8;
  /// Floor-plan grid of the off-ground points: x in [-12.8, 12.8), y in [-3.2, 22.4) m, 0.1 m cells
  /// (the transformer's depth limit is 8 m indoors and 15 m outdoors).
  static constexpr int kGridCells = 256;
  static constexpr float kCellM = 0.1f;
  static constexpr int kReachBins = 512;  ///< depth histogram of the reach: 0.05 m bins to 25.6 m

  struct Params {
    /// 0..kMaxPlanes: vertical planes fitted per frame; 0 disables the stage (empty mask).
    int max_planes = 4;
    /// m, (0, 1]: points at least this high above the ground plane are structure. 0.10 = twice the
    /// grower's ground tolerance (floor noise never counts).
    float min_height_m = 0.10f;
    /// m, > min_height_m + min_vertical_extent_m, <= 5: higher points are ignored (ceilings,
    /// lamps).
    float max_height_m = 2.2f;
    /// m, (0, 2]: a floor cell is *vertical structure* when its points span at least this height.
    /// 0.25: a wall seen from 1-4 m spans metres per cell; a tread, a box top or a table top spans
    /// one height (+- noise), a curb 0.14 m and a stair riser 0.16 m (those are the grower's height
    /// test's business, and their lines would bar the floor behind a kerb).
    float min_vertical_extent_m = 0.25f;
    /// 1..1000: sampled points a vertical cell needs. A wall seen from 1-4 m puts 25-300 samples
    /// (step 2) in each 0.1 m cell; scattered off-ground noise (passive stereo on grass) a few.
    int min_cell_points = 8;
    /// px, 1..8: every this-many-th pixel in u and v is read.
    int sample_step = 2;
    /// m, (0, 0.5]: distance of a cell's mean point from the wall line for it to be an inlier (a
    /// cell's mean lies within ~2 cm of the wall; 0.06 allows sensor noise at 4 m and 1-2 deg of
    /// yaw drift along a metre of wall).
    float line_tolerance_m = 0.06f;
    /// m, (0, 10]: shortest wall segment taken. The near part of a wall often shows only 0.5-1 m
    /// between the image border and the depth limit (sim:steps: 0.6 m of the right wall in some
    /// frames); tree trunks and poles (< 0.4 m across) stay below it.
    float min_length_m = 0.5f;
    /// m, [kCellM, 5]: gap between inlier cells that splits a line into segments (two cabinets in a
    /// row are two planes).
    float max_gap_m = 0.3f;
    /// m, (line_tolerance_m, 2]: and [0, 10]: a wall is thin. Vertical cells beside a segment
    /// (farther from its line than line_tolerance_m, within max_thickness_m, along its span) may
    /// number at most max_beside_fraction x its inlier cells; a line through a cluster (a chair's
    /// back, seat and legs seen with stereo depth: lines at 35-55 deg through it, 10-13 cells) is
    /// no wall.
    float max_thickness_m = 0.3f;
    float max_beside_fraction = 0.25f;
    int ransac_iterations = 64;  ///< 1..10000: line hypotheses per plane
    /// m, [0, 1]: the barrier's top is the wall's highest measured point plus this (one grid cell;
    /// seen from farther away the rays to the far wall meet it lower, not higher), and its bottom,
    /// for a structure that does not reach the floor, its lowest point minus this.
    float end_margin_m = 0.1f;
    /// m, (0, 2]: the continuation probes sit this far (and half as far) beyond a segment's end.
    float probe_distance_m = 0.3f;
    /// m, (0, 100]: horizontal range from the camera to which an unobserved end is extended; 25 m
    /// is the grower's max_range_m (nothing is grown farther).
    float max_range_m = 25.f;
    /// [0, 1): an end counts as cut by the sensor's range when its camera depth is at least
    /// (1 - range_margin) x the frame's depth reach. 0.1: the end cell is 0.1 m long and its points
    /// spread over the wall's heights, so its corners lie a few % either side of the cut.
    float range_margin = 0.1f;
    /// [0, 1]: ...and only when the wall runs away from the camera there, its camera depth growing
    /// by at least this many metres per metre along it (0.5: within ~55 deg of the view direction
    /// at 25 deg pitch). A face turned towards the camera (a box front, a chair back, the arc of a
    /// tree trunk) lies at about one depth: its sideways continuation would have been measured.
    float min_recession = 0.5f;
    /// [0, 1]: an extended wall is dropped when more than this fraction of the measured pixels in
    /// its image polygon (and at least 8 of every 4th) are points *behind* it, beyond the observed
    /// segment: the view passes where the wall would be. 0.05 allows depth noise at the crease.
    float max_seen_through = 0.05f;
    /// Every violated rule, one message each ("VerticalPlaneBarrier::Params::<field> = <value>:
    /// must be <rule>"); empty when valid. The constructor throws ConfigError listing them all.
    std::vector<std::string> validate() const;
  };
  struct Input {
    const cv::Mat& cloud;       ///< CV_32FC3 world cloud, NaN = no point
    const cv::Mat& depth;       ///< CV_32FC1 m, 0/NaN = none (same size)
    const Plane& plane;         ///< ground plane in the world frame
    const CameraIntrinsics& K;  ///< colour intrinsics (same size)
    const Eigen::Matrix3f& R_world_camera;
    float camera_height_m;
    /// Optional CV_32FC3 world cloud of *all* the depth the frame has (same size), when `cloud`
    /// holds only the trusted part (stereo and dual modes: far stereo depth is left out). Used only
    /// to drop an extended wall that points are seen through (max_seen_through); nullptr: `cloud`.
    const cv::Mat* all_cloud = nullptr;
  };
  /// One vertical plane n.x * x + n.y * y = c (world, metres; n unit), with its extents.
  struct Wall {
    Eigen::Vector2f normal = Eigen::Vector2f::UnitX();
    Eigen::Vector2f dir = Eigen::Vector2f::UnitY();  ///< along the wall
    Eigen::Vector2f origin =
        Eigen::Vector2f::Zero();  ///< a point on the line (centroid of the inliers)
    float s_min = 0, s_max = 0;   ///< m along dir from origin: observed inlier span
    float bar_min = 0,
          bar_max = 0;  ///< m along dir: span of the barrier (0, 0: no extended end, no barrier)
    bool extended_min = false,
         extended_max = false;           ///< end cut by the depth range: continued to max_range_m
    float h_min = 0, h_max = 0;          ///< m above the ground: observed heights
    float bar_h_min = 0, bar_h_max = 0;  ///< m above the ground: heights used for the barrier
    int cells = 0;                       ///< inlier grid cells of the segment
  };
  struct Result {
    /// CV_8UC1 255 = pixel without depth whose ray meets a wall before the ground (colour size).
    cv::Mat barrier;
    std::array<Wall, kMaxPlanes> walls{};
    int num_walls = 0;
    int barrier_px = 0;
    int vertical_cells = 0;   ///< grid cells that held vertical structure
    float depth_reach_m = 0;  ///< m: depth reached by the farthest measurements of the frame
  };
  /// Per-thread buffers of the stage (floor-plan grid, line RANSAC scratch, polygon mask), sized
  /// on the first frame and reused: nothing is allocated after that. Opaque: its layout is private
  /// to the library (not ABI). Movable, not copyable.
  struct TRAV_EXPORT Workspace {
    Workspace();
    ~Workspace();
    Workspace(Workspace&&) noexcept;
    Workspace& operator=(Workspace&&) noexcept;
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    struct Scratch;  ///< defined in vertical_plane_barrier.cpp

   private:
    friend class VerticalPlaneBarrier;
    std::unique_ptr<Scratch> scratch_;
  };

  explicit VerticalPlaneBarrier(Params params);
  const Params& params() const { return params_; }
  void operator()(const Input& in, Workspace& ws, Result& out) const;

 private:
  Params params_;
};

}  // namespace trav
