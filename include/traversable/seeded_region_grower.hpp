#pragma once
/// \file seeded_region_grower.hpp
/// Expands the preliminary ground into the traversable area (Yang 2016, Sec. 3.3).
/// Seeds are the preliminary-ground pixels. A neighbour joins the region when:
///  - it is not on a Canny edge of the colour image;
///  - where it has depth: its height above the ground plane is within `ground_height_tol_m`, and
///    neither the height step nor the relative depth step to the pixel it grows from is a jump;
///    colour must match within the *loose* threshold (height confirms ground);
///  - where it has no depth: colour must match within the *strict* threshold, and the pixel must
///  lie
///    below the horizon of the ground plane (its ray meets the plane ahead of the camera).
/// Colour match: hue difference where saturation and value are high enough for hue to mean
/// anything; below the saturation gate a distance on value/chroma instead (grey floors, asphalt).
/// Each candidate is compared with the pixel it grows from *and* with the seeds' colour histogram
/// (hue; value x chroma), so a slow gradient cannot drift the region off the floor's colours.
/// Algorithm, parameters and measurements: docs/stages/grower_and_sonifier.md.
/// Growth is breadth-first over 4-neighbours from the seed pixels; whether a pixel joins depends
/// only on it and the pixel it grows from, so the region is the set reachable from the seeds and
/// the same input gives the same mask (whatever the visiting order or the thread count).

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/types.hpp"

namespace trav {

class TRAV_EXPORT SeededRegionGrower {
 public:
  struct Params {
    float hue_loose_deg = 12.f;     ///< deg, (0, 90]: hue tolerance where height confirms ground
    float hue_strict_deg = 6.f;     ///< deg, (0, hue_loose_deg]: hue tolerance with colour only
    float saturation_gate = 0.18f;  ///< [0, 1]: below this saturation hue is not used
    float value_min = 0.12f;        ///< [0, 1]: below this value (dark) hue is not used
    float grey_loose = 0.10f;       ///< (0, 1]: value/chroma distance, height-confirmed
    float grey_strict = 0.05f;      ///< (0, grey_loose]: value/chroma distance, colour only
    double canny_low = 40.0;        ///< [0, 4096]: Canny hysteresis low threshold
    double canny_high = 110.0;      ///< [canny_low, 4096]: Canny high threshold
    float ground_height_tol_m =
        0.05f;  ///< m, (0, 1]: height above plane for a depth pixel to be ground
    float max_height_step_m =
        0.03f;  ///< m, (0, 1]: height jump between neighbours that stops growth
    float max_depth_step_ratio = 0.06f;  ///< (0, 1]: |dz|/z between neighbours that stops growth
    /// m, (0, 100]: ray-plane intersections farther than this (horizontal range) are not grown. 25
    /// m: beyond it a 0.14 m curb spans < 3 px at fx 575 (the blur and Canny cannot show it), one
    /// image row spans > 0.7 m of ground at 1.5 m camera height, and 0.5 deg of attitude error
    /// moves the ray-plane range by > 14 %, so growth there would be unverified (was 30, outdoor
    /// 40).
    float max_range_m = 25.f;
    int blur_ksize = 5;  ///< odd, [1, 31]: Gaussian blur before HSV (texture noise)
    /// 1..2: 2 runs every pass (image preparation, Canny, labels, seed pass, growth) as two
    /// parallel tasks; the masks are the same for 1 and 2 (docs/stages/grower_and_sonifier.md,
    /// session 4).
    int num_threads = 1;
    /// [0, 0.1]: a colour bin of the seed colour model counts only when it holds at least this
    /// fraction of the (non-edge) seed pixels; rejects a few mislabelled seeds (e.g. the foot of a
    /// low obstacle) without needing a unimodal floor.
    float seed_model_min_fraction = 0.0005f;
    /// m, [0, max_range_m): a pixel *without* depth whose ray-plane range is shorter than this
    /// never grows. Inside it the depth sensor should have seen the floor, so missing depth there
    /// means something else (a dark or shiny object, the unregistered image border); 0 disables the
    /// rule.
    float no_depth_min_range_m = 0.f;
    /// px, 0..64: occlusion shadow. Scanning each image column from the bottom (near) up, this many
    /// consecutive depth pixels off the plane mark the column as "behind an obstacle" until as many
    /// consecutive ground pixels follow; pixels *without* depth in that state never grow (the far
    /// part of a platform top, a box top beyond the depth range). 0 disables.
    int shadow_run_px = 3;
    /// [0, 1], 0 disables: soft edges. A pixel without depth is a barrier when its HSV value
    /// changes by more than this across `soft_edge_span_px` (horizontally or vertically). The blur
    /// spreads a real boundary over several pixels, so Canny (per-pixel gradient) and the
    /// neighbour-to-neighbour test both miss the far edge of a drop-off or the foot of a
    /// floor-coloured obstacle; shading on a floor changes far less over a few pixels.
    /// 0.04 (~10 grey levels) chosen on the simulator scenes: docs/stages/grower_and_sonifier.md.
    float soft_edge_value = 0.04f;
    int soft_edge_span_px = 4;  ///< px, even, [2, 16]: baseline of the soft-edge difference
    /// Colour-only growth keeps one pixel away from every barrier (closes the one- and two-pixel
    /// gaps Canny leaves where an obstacle's silhouette meets floor of the same shade).
    bool colour_only_barrier_margin = true;
    /// m, 0 or [overhang_min_height_m + 0.1, 3]: head clearance. Ground under something that is
    /// between overhang_min_height_m and this height above the plane (a table top, a shelf, a low
    /// beam) is not traversable, whether the ground pixel has depth (it is then not a seed either)
    /// or reaches the ground by its ray. 0 disables.
    float head_clearance_m = 2.0f;
    /// m, > ground_height_tol_m: world points from this height up to head_clearance_m are
    /// overhead structure. A grid cell counts as overhung when it holds at least
    /// `overhang_min_points` of them and at most one in eight points between the ground tolerance
    /// and this height (a wall or a box reaches down to the floor; a table top leaves a gap).
    float overhang_min_height_m = 0.5f;
    int overhang_min_points =
        4;  ///< [1, 1000]: points (of a 1-in-4 subsample) that make a cell overhung
    /// Every violated rule, one message each ("SeededRegionGrower::Params::<field> = <value>: must
    /// be <rule>"); empty when valid. The constructor throws ConfigError listing them all.
    std::vector<std::string> validate() const;
  };
  struct Input {
    const cv::Mat& color;        ///< CV_8UC3 BGR
    const cv::Mat& prelim_mask;  ///< CV_8UC1 255 = preliminary ground (seeds)
    const cv::Mat& cloud;        ///< CV_32FC3 world cloud, NaN = none (same size)
    const cv::Mat& depth;        ///< CV_32FC1 m, 0/NaN = none (same size)
    const Plane& plane;          ///< ground plane in the world frame
    const CameraIntrinsics& K;   ///< colour intrinsics (for ray-plane intersection)
    const Eigen::Matrix3f& R_world_camera;
    float camera_height_m;
    /// Optional CV_8UC1 of the colour size, non-zero = never grown into (joins the Canny edges as a
    /// barrier, barrier margin included; seeds stay seeds): VerticalPlaneBarrier's walls beyond the
    /// depth range. nullptr: none.
    const cv::Mat* barrier = nullptr;
    /// Optional CV_8UC1 of the colour size, 255 = the pixel's ray is known to meet the ground
    /// from depth the grower is not given (far stereo on the plane within its noise, beyond the
    /// depth it trusts for heights). Such pixels (only those without `depth`) count as ground for
    /// the occlusion shadow (Params::shadow_run_px): a run of them ends the shadow of an obstacle
    /// in the column as measured ground would. They are never seeds, never depth for the height
    /// test, and colour alone (strict threshold) still decides whether they grow. nullptr: none.
    const cv::Mat* shadow_clear = nullptr;
  };
  struct Result {
    cv::Mat traversable;  ///< CV_8UC1 255 = traversable (prelim + expanded)
    cv::Mat expanded;     ///< CV_8UC1 255 = traversable but not preliminary
    int trav_px = 0;
    int expanded_px = 0;
    int expanded_no_depth_px = 0;  ///< expanded pixels without depth (reached through colour only)
  };
  /// Colour model of the seeds, rebuilt every frame (fixed size, no allocation).
  /// Hue: 128 bins over 360 deg; grey: 64 x 64 bins over (value, chroma), both 0..255.
  static constexpr int kHueBins = 128;
  static constexpr int kGreyBins = 64;
  /// Head-clearance grid: x in [-12.8, 12.8) m, y (forward) in [0, 25.6) m, 0.1 m cells.
  static constexpr int kOverhangCells = 256;
  static constexpr float kOverhangCellM = 0.1f;
  /// Per-thread buffers of the grower (images, Canny stacks, labels, queues, colour tables),
  /// sized on the first frame of a given size and reused: nothing is allocated after that. Opaque:
  /// its layout is private to the library (not ABI). Movable, not copyable.
  struct TRAV_EXPORT Workspace {
    Workspace();
    ~Workspace();
    Workspace(Workspace&&) noexcept;
    Workspace& operator=(Workspace&&) noexcept;
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    /// The last frame's barrier edges (Canny of the blurred image, with Input::barrier), CV_8UC1
    /// 255 = edge; a view of the workspace's buffer (valid until the next frame); empty before the
    /// first frame. For diagnostics and tests.
    cv::Mat edges() const;
    /// The last frame's head-clearance grid (kOverhangCells^2 cells of kOverhangCellM, x from
    /// -kOverhangCells / 2 cells, row-major by forward distance): 1 = overhung (Params::
    /// head_clearance_m), and the lowest overhead point's height above the plane per cell in cm
    /// (255: none, or 2.55 m and higher; meaningful where overhung). Views of the workspace's
    /// buffers, valid until the next frame; nullptr before the first frame or with head clearance
    /// off. The Pipeline's head-clearance memory reads them (Pipeline::Params::head_memory_frames).
    const std::uint8_t* overhung_cells() const;
    const std::uint8_t* overhang_height_cm() const;
    struct Scratch;  ///< defined in seeded_region_grower.cpp

   private:
    friend class SeededRegionGrower;
    std::unique_ptr<Scratch> scratch_;
  };

  explicit SeededRegionGrower(Params params);
  const Params& params() const { return params_; }
  static Params indoor();
  static Params outdoor();
  void operator()(const Input& in, Workspace& ws, Result& out) const;

 private:
  Params params_;
};

}  // namespace trav
