#pragma once
/// \file guided_densifier.hpp
/// Colour-guided densification of a sparse depth image (Yang 2016, Sec. 3.1: the re-matched depth
/// is completed with a guided filter to 100 % density).
///
/// Method: normalised convolution (Knutsson & Westin 1993) with the guided filter (He, Sun & Tang,
/// TPAMI 2013, Eq. 19-21 for a colour guide) in its subsampled form, the fast guided filter
/// (He & Sun 2015, arXiv:1505.00996):
///     1 / D_hole = GF_I(V / D) / GF_I(V),   V = 1 where depth is valid, 0 elsewhere.
/// Inverse depth is averaged because it is affine in (u, v) on a plane (floors, walls), so the
/// weighted mean has no curvature bias on a floor whose depth grows quadratically with image row.
/// Inside a window where the guide separates two surfaces, the linear model of each filter follows
/// the guide, so in the limit eps -> 0 the ratio returns the depth of the surface whose colour the
/// pixel has (no bleeding across colour edges); where the window is one colour it is an ordinary
/// normalised box average. The coefficients (a, b) are computed on the guide and inputs subsampled
/// by `subsample`, box-filtered, and applied with bilinear interpolation to the full-resolution
/// guide (He & Sun 2015, Alg. 2) with colour-weighted taps (joint-bilateral upsampling, Kopf et
/// al. 2007, so the model of the pixel's own side of an edge is used), which is what makes it cost
/// < 1 ms here instead of the ~8 ms of the full-resolution colour guided filter.
///
/// Only holes are written: measured pixels keep their depth exactly. A hole is filled only when
///  - a measured pixel lies within `max_fill_radius_px` (Chebyshev distance, evaluated on the
///    subsampled grid, so the reach is quantised to `subsample` px), i.e. it is inside the
///    measurable range of the sensor: large unmeasured regions (sky, out-of-range floor) stay
///    empty;
///  - the normalised confidence GF_I(V) >= `min_confidence`: the window held enough measurements;
///  - the result lies within [min_depth_m, max_depth_m], and, with a `range_limit_m`, no measured
///    depth in the support comes within `range_guard_m` of the sensor's far limit;
/// A filled value is clamped to the range of measured (cell-mean) depth inside the filter support,
/// so the linear model cannot overshoot beyond the surfaces around the hole.
/// Filled pixels are coded DepthSource::Filled (3) in the source map; the safety rules treat them
/// as estimated, never measured.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "traversable/depth_disparity_fusion.hpp"
#include "traversable/export.hpp"

namespace trav {

class TRAV_EXPORT GuidedDensifier {
 public:
  struct Params {
    int radius_px = 16;  ///< px at full resolution, [2, 128]: guided-filter window radius
    int subsample = 4;   ///< [1, 8]: subsampling factor s of the fast guided filter;
                         ///< radius_px / subsample must be >= 1
    float eps = 1e-3f;   ///< > 0: regulariser on the guide in [0,1]^3 units (He 2013
                         ///< Eq. 19): smaller follows weaker colour edges
    /// >= 0, guide units ([0,1] per channel): colour distance at which a tap of the coefficient
    /// upsampling gets half weight (joint-bilateral upsampling); 0 = plain bilinear (He & Sun 2015)
    float edge_sigma = 0.05f;
    float min_confidence = 0.1f;  ///< (0, 1]: GF(V) below this leaves the hole empty
    int max_fill_radius_px = 24;  ///< px, >= 0: holes farther than this from a measurement stay
                                  ///< empty (0 = no filling at all)
    float min_depth_m = 0.1f;     ///< m, > 0: filled depth nearer than this is rejected
    float max_depth_m = 40.0f;    ///< m, > min_depth_m: filled depth farther is rejected; measured
                                  ///< depth outside [min, max] counts as a hole
    /// m, >= 0: the measuring sensor's far range limit (0 = none). A hole whose support holds
    /// measured depth within `range_guard_m` of it is left empty: past its far limit a sensor
    /// returns nothing, so such a hole is probably beyond the measurable range, not a dropout.
    float range_limit_m = 0.f;
    float range_guard_m = 0.3f;  ///< m, >= 0: see range_limit_m
    /// 1..2: 2 runs each step as two parallel tasks on OpenCV's pool (two bands of rows at full
    /// resolution; the coefficients beside the reach on the subsampled grid); the same output as 1.
    int num_threads = 1;
    /// Every violated rule, "GuidedDensifier::Params::field = value: must be ...".
    std::vector<std::string> validate() const;
  };
  struct Input {
    const cv::Mat& depth;  ///< CV_32FC1 m, 0/NaN = hole
    const cv::Mat& guide;  ///< CV_8UC3 BGR or CV_8UC1 grey, same size
    /// CV_8UC1 DepthSource codes of `depth` (e.g. DepthDisparityFusion::Result::source), or empty:
    /// then every valid pixel is taken as Sensor.
    const cv::Mat& source;
  };
  struct Result {
    cv::Mat depth;               ///< CV_32FC1 m, 0 = none; measured pixels unchanged
    cv::Mat source;              ///< CV_8UC1 DepthSource codes; filled holes = Filled (3)
    int input_valid_px = 0;      ///< valid pixels of the input
    int filled_px = 0;           ///< holes filled by this call
    int valid_px = 0;            ///< valid pixels of the output
    int reachable_holes_px = 0;  ///< holes within max_fill_radius_px of a measurement
    /// valid_px / (input_valid_px + reachable_holes_px): 1 = every pixel inside the measurable
    /// range has depth.
    float density_in_range = 0.f;
  };
  /// Scratch of the subsampled filter, reused between frames.
  /// Scratch buffers, reused across frames: give each thread its own. Their layout is private
  /// (guided_densifier.cpp); the first frame of a size allocates them, later frames nothing.
  struct TRAV_EXPORT Workspace {
    Workspace();
    ~Workspace();
    Workspace(Workspace&&) noexcept;
    Workspace& operator=(Workspace&&) noexcept;
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    struct Scratch;  ///< defined in guided_densifier.cpp

   private:
    friend class GuidedDensifier;
    std::unique_ptr<Scratch> scratch_;
  };

  explicit GuidedDensifier(Params params);
  const Params& params() const { return params_; }
  /// Throws InputError for wrong types or mismatched sizes.
  void operator()(const Input& in, Workspace& ws, Result& out) const;

 private:
  Params params_;
};

}  // namespace trav
