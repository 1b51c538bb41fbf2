#pragma once
/// \file vdisparity_ground.hpp
/// Stereo-only ground from the v-disparity histogram (Labayrade et al. 2002; Sound of Vision's
/// ground detection in the stereo pipeline), with the camera roll compensated from the IMU.
///
/// For a rectified pair over a planar ground, with the roll about the optical axis removed, every
/// image row v sees the ground at one disparity: d(v) = a v + b (a > 0 below the horizon). With the
/// ground's normal n = (0, cos θ, sin θ) in the un-rolled camera frame (θ the downward pitch) and
/// the camera h above it:
///     a = fx B cos θ / (h fy),   b + a cy = fx B sin θ / h
/// so  θ = atan2(b + a cy, a fy),  h = fx B / hypot(b + a cy, a fy),  horizon row = -b / a.
/// Steps:
///  1. roll compensation from the IMU roll φ (right side down positive):
///     - Exact (default): each pixel's row is remapped while accumulating,
///       v' = cy + fy (sin φ (u - cx) / fx + cos φ (v - cy) / fy), nothing resampled;
///     - Rotate (the paper's): the disparity image is rotated about (cx, cy) by φ with cubic
///       interpolation (cv::warpAffine; invalid pixels as NaN so they never blend into valid ones),
///       then accumulated row by row;
///  2. the histogram H[v'][d] (1 px disparity bins, [0, max_disparity));
///  3. per row, the dominant disparity (peak bin, sub-bin by the weighted mean of the peak and its
///     neighbours) when the row has enough support;
///  4. the line d = a v' + b through the row peaks: RANSAC on row pairs (rejecting slopes whose
///  pitch
///     or height is implausible before counting) or cv::HoughLines on the thresholded histogram
///     (LineFit::Hough), then a weighted least-squares refit on the inlier rows;
///  5. pitch, camera height, the camera-frame plane, and the ground mask: pixels whose disparity is
///     within the tolerance of the line at their (compensated) row.
/// Without a roll (no IMU) the stage estimates it from the data, widens its tolerances, or refuses
/// (NoRollPolicy); `roll_compensated` = false says so in the result.
/// Measurements and the choice of defaults: docs/stages/vdisparity_ground.md.

#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "traversable/export.hpp"
#include "traversable/types.hpp"

namespace trav {

class TRAV_EXPORT VDisparityGround {
 public:
  enum class RollCompensation : std::uint8_t {
    Exact,   ///< remap every pixel's row while accumulating (nothing resampled)
    Rotate,  ///< rotate the disparity image by the roll, cubic interpolation (Sound of Vision)
  };
  enum class LineFit : std::uint8_t {
    Ransac,  ///< RANSAC on the per-row peaks
    Hough,   ///< cv::HoughLines on the thresholded histogram
  };
  enum class NoRollPolicy : std::uint8_t {
    /// fit as if level, estimate the roll from the ground pixels' disparity plane
    /// (d = alpha u + beta v + c: tan(roll) = alpha fx / (beta fy)), clamp it to
    /// max_uncompensated_roll_deg and fit again; roll_compensated = false, roll_estimated = true
    Estimate,
    /// assume no roll and widen the tolerances by the smear a roll of max_uncompensated_roll_deg
    /// causes across the half-width (a * W/2 * tan(roll)): only safe on narrow, short-baseline
    /// images (17 px of disparity on KITTI's 1241 px, 0.54 m rig: everything becomes ground)
    Widen,
    Refuse,  ///< Status::NoImu, empty mask
  };

  struct Params {
    /// Histogram columns: disparities [0, max_disparity) px, in [8, 512].
    int max_disparity = 64;
    RollCompensation roll_compensation = RollCompensation::Exact;
    LineFit fit = LineFit::Ransac;
    NoRollPolicy no_roll = NoRollPolicy::Estimate;
    /// deg, [0, 45]: the roll assumed possible when there is no IMU (Estimate clamps to it, Widen
    /// widens by it).
    float max_uncompensated_roll_deg = 5.f;
    /// deg, [0, 60]: |roll| larger than this is compensated no further (a head tilted that far is
    /// not walking); the histogram is sized for it.
    float max_roll_deg = 45.f;
    /// px, >= 1: a row's peak counts only with at least this many pixels in its peak bins.
    int min_row_support = 12;
    /// (0, 1]: ... and at least this fraction of the row's valid pixels (a row where the ground is
    /// a sliver beside a wall is left out).
    float min_row_fraction = 0.15f;
    /// A row peak is an inlier when within max(inlier_tol_px, d * inlier_height_tol_m / h) of the
    /// line: a height offset dh above the ground changes a ground pixel's disparity by about
    /// d * dh / h, so the tolerance is a height where disparity resolves it and a noise floor where
    /// it does not. px in (0, 20]; m in (0, 1].
    float inlier_tol_px = 0.4f;
    float inlier_height_tol_m = 0.05f;
    /// The ground mask's tolerance, the same way: max(mask_tol_px, d * mask_height_tol_m / h).
    /// px in (0, 20]; m in (0, 1].
    float mask_tol_px = 0.5f;
    float mask_height_tol_m = 0.08f;
    /// deg, (0, 45]: with the IMU's pitch given, a line whose pitch is farther than this from it is
    /// rejected (a wall seen by a camera pitched up is, in v-disparity, a ground seen from a camera
    /// pitched down; only the IMU tells them apart).
    float max_pitch_error_deg = 8.f;
    /// >= 1: RANSAC hypotheses. The ground holds most row peaks below the horizon (an inlier
    /// fraction w >= 0.5 on every test scene), so 64 pairs miss it with probability (1 - w^2)^64 <
    /// 1e-7.
    int ransac_iterations = 64;
    std::uint64_t seed = 0x76646973ULL;  ///< RANSAC seed; same seed + input -> same line
    /// >= 2: fewer inlier rows -> NoGround.
    int min_inlier_rows = 25;
    /// deg: plausible downward pitch of the ground-facing camera, [min, max] in [-30, 89].
    float min_pitch_deg = -10.f;
    float max_pitch_deg = 60.f;
    /// m: plausible camera height above the ground, 0 < min < max <= 10.
    float min_height_m = 0.3f;
    float max_height_m = 3.0f;
    /// Piecewise ground: after the main line, fit a second one through the row peaks it left out
    /// on the far (or near) side; keep it when the two meet (a continuous ground whose slope
    /// changes at the break row, not a kerb or a step) and the slope change is within [min, max]
    /// deg, (0, 45]. Pitch, height and the plane are the near segment's (the ground underfoot);
    /// the mask follows each segment on its side of the break.
    bool piecewise = false;
    float min_slope_change_deg = 2.f;
    float max_slope_change_deg = 20.f;
    /// [1, 2]: threads for accumulation and the mask (cv::parallel_for_; the histogram is summed
    /// from per-thread parts in a fixed order, so 1 and 2 threads give identical results).
    int num_threads = 1;

    /// Every violation, "VDisparityGround::Params::field = value: must be ..."; empty when valid.
    std::vector<std::string> validate() const;
  };

  /// The rectified pair's geometry (StereoCalibration::rectified and baseline).
  struct Camera {
    double fx = 0, fy = 0, cx = 0, cy = 0;
    double baseline_m = 0;
  };

  struct Input {
    const cv::Mat& disparity;  ///< CV_32FC1 px of the left rectified image; <= 0 or NaN = none
    Camera camera;
    /// deg, right side down positive (EncodableSpace::roll_deg of the attitude); NaN = no IMU.
    float roll_deg = std::numeric_limits<float>::quiet_NaN();
    /// deg, downward pitch of the optical axis (EncodableSpace::tilt_deg); NaN = unknown.
    float pitch_deg = std::numeric_limits<float>::quiet_NaN();
  };

  struct Result {
    Status status = Status::NotReady;  ///< Ok, NoGround, InsufficientDepth, NoImu, SteepGround
    const char* reason = "";           ///< static text, empty when Ok
    bool roll_compensated = false;     ///< true: the IMU's roll was compensated
    bool roll_estimated = false;       ///< no IMU: the roll was estimated from the data (Estimate)
    float roll_deg = 0.f;              ///< roll used, deg
    float slope = 0.f;                 ///< a, px of disparity per row
    float intercept = 0.f;             ///< b, px
    float pitch_deg = 0.f;             ///< θ, downward pitch of the optical axis over the ground
    float camera_height_m = 0.f;       ///< h
    float horizon_row = 0.f;           ///< -b / a in the compensated image
    /// Ground plane in the (rolled) camera frame: normal_camera . X = camera_height_m for ground
    /// points; normal_camera is the unit normal pointing from the camera down to the ground.
    Eigen::Vector3f normal_camera = Eigen::Vector3f::UnitY();
    /// Piecewise: 2 when a second segment was kept, else 1. The far segment is d = far_slope v'
    /// + far_intercept for compensated rows v' < break_row; slope_change_deg is the far segment's
    /// pitch minus the near one's (positive: the ground rises ahead).
    int segments = 1;
    float break_row = std::numeric_limits<float>::quiet_NaN();
    float far_slope = 0.f, far_intercept = 0.f, slope_change_deg = 0.f;
    int rows_with_peak = 0;  ///< histogram rows with a supported peak
    int inlier_rows = 0;     ///< of those, on the line (on either segment)
    int valid_px = 0;        ///< pixels with a disparity
    int ground_px = 0;       ///< pixels in ground_mask
    cv::Mat ground_mask;     ///< CV_8UC1 255 = ground, size of the disparity image
  };

  /// Scratch reused between frames (no allocation after the first frame of a given size). Its
  /// buffers are private to the stage (libtraversable/core/stages/vdisparity_ground.cpp), so they
  /// can change without changing the ABI; two views are public for measurement.
  struct TRAV_EXPORT Workspace {
    struct Buffers;
    Workspace();
    ~Workspace();
    Workspace(Workspace&&) noexcept;
    Workspace& operator=(Workspace&&) noexcept;
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    /// Rotate mode: the last frame's rotated disparity (empty before the first Rotate frame).
    const cv::Mat& rotated() const;
    /// Hough fit: the last frame's thresholded histogram image (empty before the first one).
    const cv::Mat& hough_image() const;
    std::unique_ptr<Buffers> buffers;
  };

  explicit VDisparityGround(Params params);
  const Params& params() const { return params_; }
  /// Throws InputError for a disparity that is not CV_32FC1 or a camera with fx, fy or baseline <=
  /// 0.
  void operator()(const Input& in, Workspace& ws, Result& out) const;

  /// The histogram's row offset: histogram row = compensated row + offset (rows above and below the
  /// image are kept for rolled images). Rows in the histogram: image rows + 2 * offset.
  int row_offset(int image_width, int image_height) const;

 private:
  // Steps 2-5 at a given roll (deg); `widen`: the no-IMU tolerance widening.
  void fit(const Input& in, float roll_deg, bool widen, Workspace& ws, Result& out) const;

  Params params_;
};

/// params.yaml names: "exact" / "rotate", "ransac" / "hough", "estimate" / "widen" / "refuse".
TRAV_EXPORT const char* to_string(VDisparityGround::RollCompensation v);
TRAV_EXPORT const char* to_string(VDisparityGround::LineFit v);
TRAV_EXPORT const char* to_string(VDisparityGround::NoRollPolicy v);
TRAV_EXPORT bool from_string(const std::string& text, VDisparityGround::RollCompensation& out);
TRAV_EXPORT bool from_string(const std::string& text, VDisparityGround::LineFit& out);
TRAV_EXPORT bool from_string(const std::string& text, VDisparityGround::NoRollPolicy& out);

/// Cross-check of the stereo ground against GroundRansac's world plane on the same frame.
struct GroundAgreement {
  bool agree = false;
  float angle_deg = 0.f;      ///< between the two ground normals
  float height_diff_m = 0.f;  ///< v-disparity camera height minus the RANSAC plane's camera height
};
/// `R_world_camera` is the frame's attitude (camera of the disparity image) and `camera_height_m`
/// the nominal height at which the world cloud was built (the world origin is below the camera at
/// that height). Agreement: angle <= max_angle_deg and |height_diff| <= max_height_m. A v-disparity
/// result that is not Ok never agrees.
TRAV_EXPORT GroundAgreement compare_grounds(const VDisparityGround::Result& vd,
                                            const Plane& ransac_world,
                                            const Eigen::Matrix3f& R_world_camera,
                                            float camera_height_m, float max_angle_deg = 3.f,
                                            float max_height_m = 0.10f);

}  // namespace trav
