#pragma once
/// \file ground_ransac.hpp
/// Ground plane from the world cloud (Yang 2016, Sec. 3.2):
///  1. height pre-filter: candidate points within `candidate_band_m` of the expected ground level
///     (world z = 0, or the previous plane), on a grid subsample of the organised cloud;
///  2. RANSAC: sample 3 candidates, compute the plane normal and reject it by inclination against
///     world up *before* counting inliers (Yang 2016, Eq. for the normal angle);
///  3. score each hypothesis on the subsample by MSAC (sum of max(0, thr^2 - r^2): a point's vote
///     falls with its height above the plane, so a plane rolled through a stepped street does not
///     outvote the level ground it cuts); keep the best; optionally also score the previous
///     frame's plane;
///  4. least-squares refit on all inliers of the full-resolution cloud; preliminary ground mask =
///     pixels within `inlier_threshold_m` of the refitted plane.
/// Deterministic for a given seed. Reports NoGround rather than guessing.
/// Statuses: InsufficientDepth (fewer than `min_candidates` valid subsampled points), NoGround
/// (depth but too few candidates at ground height, no hypothesis within the inclination limit, or
/// the best one below `min_inliers` / `min_inlier_fraction`), SteepGround (the refitted plane is
/// steeper than `max_inclination_deg`; the plane is reported, the mask is empty). The mask is empty
/// unless Ok. Algorithm, parameters and measurements: docs/stages/geometry.md.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "traversable/export.hpp"
#include "traversable/types.hpp"

namespace trav {

class TRAV_EXPORT GroundRansac {
 public:
  struct Params {
    float inlier_threshold_m = 0.03f;  ///< m, (0, 0.5]: |height above plane| for an inlier
    /// deg, (0, 45]: walkable slope. Sampled planes steeper than this +
    /// sample_inclination_margin_deg are rejected before counting; a refitted plane steeper than
    /// this -> Status::SteepGround.
    float max_inclination_deg = 10.0f;
    /// deg, [0, 45]: extra slope allowed for *sampled* planes, so that a ramp a little beyond the
    /// walkable limit is still fitted and reported as SteepGround (with its plane) instead of
    /// vanishing as NoGround. 0 = reject sampled planes at max_inclination_deg exactly.
    float sample_inclination_margin_deg = 10.0f;
    float candidate_band_m =
        0.35f;                 ///< m, (0, 3]: height pre-filter half-width around expected ground
    int iterations = 100;      ///< [1, 10000]: RANSAC hypotheses (rejected ones count)
    int subsample_step = 4;    ///< [1, 64]: grid step (px) of the candidate subsample
    int min_candidates = 200;  ///< [3, 1e6]: fewer candidates -> InsufficientDepth
    float min_inlier_fraction = 0.05f;  ///< (0, 1]: best plane's inliers / subsampled valid points
    int min_inliers = 150;  ///< [3, 1e6]: absolute minimum inliers (subsample) for a plane
    std::uint64_t seed = 0x7261767eULL;  ///< RNG seed; same seed + input -> same plane
    bool use_previous_plane = true;      ///< also score the previous plane as a hypothesis
    /// 0..5: least-squares refits on all full-resolution inliers, each re-selecting the inliers of
    /// the previous fit; they start from a fit to the subsample inliers of the best hypothesis.
    /// 0 = keep the best 3-point hypothesis as it is.
    int refit_iterations = 2;
    /// 1..2: threads for inlier counting and the full-resolution passes (cv::parallel_for_). The
    /// result is bit-identical for 1 and 2 (fixed split, fixed reduction order).
    int num_threads = 1;
    /// Every violated rule, one message each ("GroundRansac::Params::<field> = <value>: must be
    /// <rule>"); empty when valid. The constructor throws ConfigError listing them all.
    std::vector<std::string> validate() const;
  };
  struct Input {
    const cv::Mat& cloud;             ///< CV_32FC3 world cloud, NaN = none
    const Plane* previous = nullptr;  ///< previous frame's plane (may be null)
  };
  struct Result {
    Status status = Status::NotReady;
    Plane plane;
    cv::Mat ground_mask;          ///< CV_8UC1, 255 = preliminary ground
    int prelim_px = 0;            ///< non-zero pixels of ground_mask
    int candidates = 0;           ///< subsampled candidates after the height pre-filter
    int inliers = 0;              ///< inliers of the best hypothesis on the subsample
    float inlier_ratio = 0.f;     ///< inliers / candidates
    int hypotheses_rejected = 0;  ///< sampled planes rejected by inclination (or degenerate)
    int valid_subsampled =
        0;  ///< subsampled pixels with a point (denominator of min_inlier_fraction)
    bool used_previous = false;  ///< the previous plane won over every sampled hypothesis
  };
  /// Scratch reused between frames (no allocation after the first frame of a given size).
  /// Scratch buffers, reused across frames: give each thread its own. Their layout is private
  /// (ground_ransac.cpp); the first frame of a size allocates them, later frames nothing.
  struct TRAV_EXPORT Workspace {
    Workspace();
    ~Workspace();
    Workspace(Workspace&&) noexcept;
    Workspace& operator=(Workspace&&) noexcept;
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    struct Scratch;  ///< defined in ground_ransac.cpp

   private:
    friend class GroundRansac;
    std::unique_ptr<Scratch> scratch_;
  };

  explicit GroundRansac(Params params);
  const Params& params() const { return params_; }
  static Params indoor();
  static Params outdoor();
  void operator()(const Input& in, Workspace& ws, Result& out) const;

 private:
  Params params_;
};

}  // namespace trav
