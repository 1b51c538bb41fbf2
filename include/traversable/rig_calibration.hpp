#pragma once
/// \file rig_calibration.hpp
/// Chessboard calibration of a rig (`trav::calibration`): corner detection, per-view quality,
/// ROS-camera_calibration-style coverage, single-camera and pairwise stereo calibration, and the
/// `calib.yaml` the pipeline reads (docs/calibration.md). Offline: nothing here is on a per-frame
/// path; OpenCV may use its own worker threads inside a call (cv::setNumThreads governs them).
///
/// Camera roles (DESIGN.md "Contracts"): `left`, `right` (the stereo pair), `ir` (the depth
/// camera: structured-light depth lives in its IR camera's frame), `color` (optional; without it
/// the colour camera is the rectified left camera).
///
/// Frames: OpenCV camera frames, metres. A pair result (R, t) maps a point of camera `a` into
/// camera `b`: p_b = R p_a + t (cv::stereoCalibrate's convention with a = first camera).

#include <array>
#include <functional>
#include <map>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"

namespace trav {
class ImageStreamSource;
}

namespace trav::calibration {

/// A planar chessboard.
struct TRAV_EXPORT Board {
  cv::Size inner_corners;  ///< inner corners (columns x rows), each >= 3; e.g. 9x6
  double square_m = 0.0;   ///< m, side of one square, in (0, 1]
  std::vector<std::string> validate() const;
  /// Board-frame corners (z = 0), row by row, in the order the detectors report them.
  std::vector<cv::Point3f> object_points() const;
  /// Parses "COLSxROWS" ("9x6"); throws ConfigError naming `text` and the rule.
  static cv::Size parse_size(const std::string& text);
};

/// ROS camera_calibration's per-view parameters, each in [0, 1]: board centre position across
/// the image (x, y; shrunk by half the board size so large boards are not penalised), apparent
/// size sqrt(board area / image area), and skew min(1, 2 |pi/2 - angle at the top-right corner|).
struct ViewParams {
  double x = 0.0, y = 0.0, size = 0.0, skew = 0.0;
};
TRAV_EXPORT ViewParams view_params(const std::vector<cv::Point2f>& corners, cv::Size inner_corners,
                                   cv::Size image_size);

/// One image's detection.
struct ViewDetection {
  std::string view;     ///< view name (file stem without the camera prefix)
  cv::Size image_size;  ///< px
  bool found = false;   ///< every inner corner found
  std::string method;   ///< "sb" (findChessboardCornersSB), "classic" (+ cornerSubPix), ""
  std::vector<cv::Point2f> corners;  ///< px, row by row, corner 0 next to a dark square
  double edge_width_px =
      0.0;               ///< cv::estimateChessboardSharpness: mean edge width, smaller = sharper
  bool blurred = false;  ///< edge_width_px > Params::max_edge_width_px
  ViewParams params;     ///< coverage parameters of this view
  std::string reason;    ///< why not found, or why flagged
};

/// Finds the board: findChessboardCornersSB first (sub-pixel accurate by construction), then the
/// classic detector refined with cornerSubPix. Corner order is made canonical (corner 0 next to a
/// dark square) so that the two detectors and the cameras of a pair agree; boards whose two
/// diagonal corners have the same colour (cols + rows even) cannot be disambiguated.
class TRAV_EXPORT CornerDetector {
 public:
  struct Params {
    Board board;
    bool use_sb = true;        ///< try findChessboardCornersSB first
    bool sb_accuracy = false;  ///< SB with CALIB_CB_ACCURACY (2x upsampled refinement, ~3x slower)
    /// Refine SB's corners with cornerSubPix (window from the local square size, at most
    /// subpix_half_window_px); a corner that moves by more than 0.5 px keeps SB's position.
    bool sb_subpix = true;
    bool classic_fallback = true;    ///< then findChessboardCorners + cornerSubPix
    int subpix_half_window_px = 5;   ///< px, cornerSubPix half window, in [2, 15]
    double max_edge_width_px = 4.0;  ///< px, > 1: views with wider edges are flagged as blurred
    std::vector<std::string> validate() const;
  };
  explicit CornerDetector(Params params);
  const Params& params() const { return params_; }
  /// `image`: CV_8UC1 or CV_8UC3 (BGR). Throws InputError for an empty image or another type.
  ViewDetection operator()(const cv::Mat& image, const std::string& view = "") const;

 private:
  Params params_;
};

/// Model-based corner refinement (Datta, Kim & Kanade 2009, "Accurate camera calibration using
/// iterative refinement of control points"): with a camera's intrinsics and a view's board pose
/// from a first solve, each corner's neighbourhood is resampled as the board looks from the front
/// (fronto-parallel and undistorted: straight edges at right angles), the corner is refined there
/// with cornerSubPix and mapped back through the same model. Image-space refiners are biased by the
/// board's tilt and the lens's curvature; this one is not, so a few rounds of solve -> refine ->
/// solve reduce the corner error. Then (Params::edge_fit) an X-junction model, two blurred straight
/// edges of the board through the corner seen through the same local model, is fitted by least
/// squares to the image's own pixels around it: on the rendered views of
/// rig_calibration_synthetic_test with the true model, corners 0.042 px RMS from the truth with
/// cornerSubPix alone, 0.011 px with the fit (docs/calibration.md). calibrate_rig does it when
/// given the images.
class TRAV_EXPORT BoardPlaneRefiner {
 public:
  struct Params {
    Board board;
    /// px: a refined corner farther than this from the model's prediction keeps its detected
    /// position (a poor pose or intrinsics), in (0, 5].
    double max_move_px = 1.0;
    /// cornerSubPix half window as a fraction of a square of the patch, in (0.1, 0.45]: the
    /// window stays inside the four squares around the corner.
    double window_fraction = 0.35;
    /// Then fit an X-junction model to the image's own pixels around each corner (two edges
    /// through the corner, each a blurred step, dark and bright levels and a linear illumination
    /// gradient), starting from cornerSubPix's position; a fit that diverges, has a poor residual
    /// or moves the corner more than max_fit_move_px keeps cornerSubPix's position.
    bool edge_fit = true;
    /// Half side of the fit's window on the board, as a fraction of a square, in [0.2, 0.45].
    double fit_window_fraction = 0.4;
    /// px: a fitted corner farther than this from cornerSubPix's position is rejected, in (0, 2].
    double max_fit_move_px = 0.5;
    std::vector<std::string> validate() const;
  };
  /// What one call did.
  struct Stats {
    int moved = 0;         ///< corners given a refined position
    int fitted = 0;        ///< of those, placed by the edge-model fit
    int fit_rejected = 0;  ///< edge fits rejected (cornerSubPix's position kept)
  };
  explicit BoardPlaneRefiner(Params params);
  const Params& params() const { return params_; }
  /// Refines `corners` (row by row, the board's order) of `image` (CV_8UC1 or CV_8UC3) seen with
  /// intrinsics `K` and board -> camera pose (rvec, tvec). Returns how many corners moved; those
  /// whose patch leaves the image keep their position. Throws InputError for another image type
  /// or a corner count that is not the board's.
  int operator()(const cv::Mat& image, const CameraIntrinsics& K, const cv::Vec3d& rvec,
                 const cv::Vec3d& tvec, std::vector<cv::Point2f>& corners) const {
    return refine(image, K, rvec, tvec, corners).moved;
  }
  /// The same, with the counts of what happened.
  Stats refine(const cv::Mat& image, const CameraIntrinsics& K, const cv::Vec3d& rvec,
               const cv::Vec3d& tvec, std::vector<cv::Point2f>& corners) const;

 private:
  Params params_;
};

/// Coverage of a set of kept views, ROS camera_calibration's rule: a view is kept only if the L1
/// distance of its ViewParams to every kept view's exceeds `min_distance`; progress per parameter
/// is (max - min) / range with ranges x 0.7, y 0.7, size 0.4, skew 0.5 (size and skew measured from
/// 0), capped at 1. Good enough when every bar is full or >= `enough_views` views are kept.
class TRAV_EXPORT Coverage {
 public:
  struct Params {
    double min_distance = 0.2;  ///< L1 distance in ViewParams space, >= 0
    int enough_views = 40;      ///< >= 1
    std::vector<std::string> validate() const;
  };
  Coverage() : Coverage(Params{}) {}
  explicit Coverage(Params params);
  /// Keeps `p` if it differs enough from the views kept so far; returns whether it was kept.
  bool offer(const ViewParams& p);
  /// Adds `p` whatever its distance (used to report the coverage of a fixed set of views).
  void add(const ViewParams& p) { kept_.push_back(p); }
  /// Progress bars x, y, size, skew in [0, 1].
  std::array<double, 4> progress() const;
  bool good_enough() const;
  std::size_t size() const { return kept_.size(); }

 private:
  Params params_;
  std::vector<ViewParams> kept_;
};

/// Live capture (trav-calibrate --source): decides, frame by frame of a stereo stream, which views
/// to keep. A pair is kept when the board is found in both eyes, neither is blurred, the board has
/// been still (every corner within `still_px` of the previous frame's, in both eyes) for
/// `still_frames` consecutive frames (motion blur and a rolling shutter bias a moving board), and
/// the left view differs enough from those kept (Coverage's rule). Offline and deterministic: the
/// caller owns the stream, the clock and the files.
class TRAV_EXPORT ViewCollector {
 public:
  struct Params {
    CornerDetector::Params detector;  ///< its board is the rig's board
    Coverage::Params coverage;
    int still_frames = 3;   ///< >= 1: consecutive frames with the board still (1 = no check)
    double still_px = 1.0;  ///< px, > 0: largest corner motion between frames that counts as still
    std::vector<std::string> validate() const;
  };
  struct Decision {
    bool kept = false;
    std::string reason;                ///< why not kept ("no board in right", "moving", ...)
    ViewDetection left, right;         ///< this frame's detections
    std::array<double, 4> progress{};  ///< coverage bars after this frame
    bool good_enough = false;          ///< Coverage::good_enough after this frame
  };
  explicit ViewCollector(Params params);
  /// One stereo frame (CV_8UC1 or CV_8UC3 each). `view` names it if kept.
  Decision offer(const cv::Mat& left, const cv::Mat& right, const std::string& view);
  std::size_t kept() const { return coverage_.size(); }

 private:
  Params params_;
  CornerDetector detector_;
  Coverage coverage_;
  std::vector<cv::Point2f> last_left_, last_right_;
  int still_ = 0;
};

/// Images by camera role and view name (the ViewDetection::view of their detections), for the
/// board-plane refinement.
using RigImages = std::map<std::string, std::map<std::string, cv::Mat>>;

/// Views of a rig read from image folders (trav-calibrate's input; docs/calibration.md).
struct FolderViews {
  std::map<std::string, std::vector<ViewDetection>> views;  ///< by role, views ordered by name
  RigImages images;                   ///< the same images, for calibrate_rig's refinement
  std::vector<std::string> warnings;  ///< views one camera has and the left one lacks, or back
};
/// `dirs`: folder by role ("left" required; empty entries are skipped). Views are paired across
/// folders by file stem; when some stems start with the role ("left01.jpg", "ir_7.png") only
/// those are that camera's and the prefix is dropped, so one folder can hold several cameras.
/// Every image is read before any detection; detection runs on OpenCV's worker threads
/// (cv::setNumThreads governs them). Throws InputError naming the folder or file and the reason:
/// not a folder, no images, two images for one view, an image that cannot be read.
TRAV_EXPORT FolderViews detect_folder_views(const std::map<std::string, std::string>& dirs,
                                            const CornerDetector& detect);

/// Live capture (trav-calibrate --source): every stereo frame of `stereo` is offered to `collect`;
/// each kept pair is written to DIR/left/NN.png and DIR/right/NN.png, so the run can be replayed
/// from those folders by detect_folder_views. Ends when the coverage is good enough, the stream is
/// gone, or after `seconds`. `on_frame` (optional) sees each frame's decision and the name the
/// next kept view gets (for progress output). Throws InputError when DIR/left or DIR/right cannot
/// be created or is not empty, or a view cannot be written.
struct CaptureResult {
  int frames = 0;            ///< stereo frames read
  std::size_t kept = 0;      ///< views kept and written
  bool good_enough = false;  ///< the coverage was good enough (ended early)
};
using CaptureHook =
    std::function<void(const std::string& view, int frame, const ViewCollector::Decision&)>;
TRAV_EXPORT CaptureResult capture_views(ImageStreamSource& stereo, ViewCollector& collect,
                                        const std::string& dir, double seconds,
                                        const CaptureHook& on_frame = {});

/// A view left out of a solve, and why.
struct Rejection {
  std::string camera, view, reason;
};

/// Single-camera calibration (cv::calibrateCameraExtended) with one round of outlier rejection:
/// views whose RMS error exceeds max(reject_factor x median, reject_min_px) are rejected and the
/// camera is solved again without them (docs/calibration.md).
class TRAV_EXPORT MonoCalibrator {
 public:
  struct Params {
    Board board;
    int flags = 0;               ///< cv::CALIB_* flags for calibrateCameraExtended
    double reject_factor = 3.0;  ///< >= 1: rejection threshold as a multiple of the median error
    double reject_min_px = 0.5;  ///< px, >= 0: views below this are never rejected
    int min_views = 6;           ///< >= 3: fewer usable views is an InputError
    double min_tilt_deg = 10.0;  ///< deg, >= 0: some view must tilt the board this much, else the
                                 ///< poses are degenerate (focal length not observable)
    double max_rel_focal_std =
        0.02;  ///< > 0: fx standard deviation / fx above this is an InputError
    std::vector<std::string> validate() const;
  };
  struct Result {
    std::string camera;
    CameraIntrinsics intrinsics;
    double rms_px = 0.0;          ///< RMS reprojection error of the final solve
    double initial_rms_px = 0.0;  ///< RMS of the first solve, over every detected view
    std::map<std::string, double> per_view_px;  ///< final solve; rejected views: first solve
    std::vector<std::string> used_views;        ///< views of the final solve
    std::vector<cv::Vec3d> rvecs, tvecs;        ///< board -> camera per used view
    std::array<double, 4> focal_centre_std{};   ///< standard deviations of fx, fy, cx, cy (px)
    std::vector<Rejection> rejected;            ///< outliers (the not-found views are not listed)
    std::array<double, 4> coverage{};           ///< Coverage::progress() of the used views
    double max_tilt_deg = 0.0;                  ///< largest board tilt from fronto-parallel
  };
  explicit MonoCalibrator(Params params);
  const Params& params() const { return params_; }
  /// `views`: detections of one camera (not-found views are skipped). Throws InputError when the
  /// views have different sizes, too few boards were found, or the poses are degenerate.
  Result operator()(const std::string& camera, const std::vector<ViewDetection>& views) const;

 private:
  Params params_;
};

/// Extrinsics of camera b relative to camera a (cv::stereoCalibrateExtended with the mono
/// intrinsics fixed), over the views both cameras used.
struct PairResult {
  std::string a, b;
  cv::Matx33d R = cv::Matx33d::eye();  ///< p_b = R p_a + t
  cv::Vec3d t;                         ///< m
  double rms_px = 0.0;                 ///< RMS reprojection error over both cameras
  double epipolar_px = 0.0;  ///< mean distance of undistorted points to their epipolar lines
  std::map<std::string, double> per_view_px;
  std::vector<std::string> views;
  double baseline_m() const { return cv::norm(t); }
};
/// Throws InputError when fewer than `min_views` views are shared by both solves.
TRAV_EXPORT PairResult calibrate_pair(const MonoCalibrator::Result& a,
                                      const std::vector<ViewDetection>& a_views,
                                      const MonoCalibrator::Result& b,
                                      const std::vector<ViewDetection>& b_views, const Board& board,
                                      int min_views = 5);

/// One accelerometer reading at rest, in the IMU frame (m/s^2; DESIGN.md: +g along world up),
/// taken while the rig held view `view` of a board that stayed fixed in the world.
struct GravityReading {
  std::string view;
  cv::Vec3d accel;
};

/// The IMU-to-camera rotation from gravity (docs/calibration.md). World up is one fixed direction u
/// in the board's frame, so for every view i with board rotation R_i (from the camera's solve):
/// R_camera_imu * a_i / |a_i| = R_i * u. Two views leave a one-parameter family of solutions (the
/// dot products a_i . a_j fix only one degree of freedom of u), so three or more are needed, in
/// poses that differ in tilt relative to gravity, not only in heading about it.
struct ImuAlignmentParams {
  int min_views = 3;              ///< >= 3
  double min_spread_deg = 15.0;   ///< the camera's up directions must span at least this
  double max_residual_deg = 1.0;  ///< RMS angle between R a_i and R_i u; above: something moved
                                  ///< (readings at rest are good to ~0.2 deg)
  double accel_tolerance = 0.15;  ///< |a| within (1 +- this) g, else the reading was not at rest
  std::vector<std::string> validate() const;
};
struct ImuAlignment {
  cv::Matx33d R_camera_imu =
      cv::Matx33d::eye();          ///< p_camera = R p_imu (calib.yaml imu.R_camera_imu)
  cv::Vec3d up_in_board;           ///< unit, world up in the board frame
  std::vector<std::string> views;  ///< views used (pose and reading)
  double residual_rms_deg = 0.0, residual_max_deg = 0.0;
  double spread_deg = 0.0;  ///< largest angle between two views' up directions in the camera
};
/// Throws InputError naming the reason when fewer than `min_views` views have both a pose in
/// `camera` and a reading, a reading is not finite or not at rest, the poses do not observe the
/// rotation (spread too small, or a second solution fits as well), or the residual is too large.
TRAV_EXPORT ImuAlignment align_imu_to_camera(const MonoCalibrator::Result& camera,
                                             const std::vector<GravityReading>& readings,
                                             const ImuAlignmentParams& params = {});

/// The whole rig.
struct RigParams {
  MonoCalibrator::Params mono;  ///< its `board` is the rig's board
  double depth_scale = 0.001;   ///< m per depth unit written to depth.scale, in (0, 1]
  double camera_height = 1.5;   ///< m, rig.camera_height, in (0, 3]
  /// Accelerometer readings at rest per view (board fixed in the world): with them imu.R_camera_imu
  /// is solved from the left camera's poses (align_imu_to_camera) and carried into the colour
  /// frame; without them it is written as identity and reported as not observed.
  std::vector<GravityReading> gravity;
  ImuAlignmentParams imu;
  /// Rounds of solve -> BoardPlaneRefiner -> solve per camera when calibrate_rig is given the
  /// images, in [0, 10]; 0 = the detectors' corners as they are.
  int refine_rounds = 3;
  std::vector<std::string> validate() const;
};

struct RigResult {
  std::map<std::string, MonoCalibrator::Result> cameras;  ///< by role
  PairResult left_right;
  std::optional<PairResult> left_ir, right_ir, left_color;
  std::optional<ImuAlignment>
      imu;  ///< R_camera_imu there is the raw left camera's; calib's is colour's
  std::vector<Rejection> rejected;  ///< outliers and views without a board
  std::vector<std::string> warnings;
  /// Per refined camera: the RMS reprojection error (px) of its solve before the board-plane
  /// refinement, then after each round.
  std::map<std::string, std::vector<double>> refinement_rms_px;
  /// Per refined camera, the last round's BoardPlaneRefiner counts summed over its views.
  std::map<std::string, BoardPlaneRefiner::Stats> refinement_stats;
  Calibration calib;  ///< what calib.yaml holds; passes trav::validate
};
/// `views` by role ("left", "right" required; "ir", "color" optional). Mono solves, then
/// left-right, left-ir, right-ir and left-color with fixed intrinsics, then cv::stereoRectify
/// (CALIB_ZERO_DISPARITY, alpha 0: the call the pipeline's StereoRectifier makes) for the
/// rectified keys. With `images` (every found view of a camera, else that camera is not
/// refined), each camera's corners are refined on the board plane (BoardPlaneRefiner,
/// RigParams::refine_rounds) before the pairs are solved. Throws InputError / ConfigError naming
/// the camera and the reason.
TRAV_EXPORT RigResult calibrate_rig(const std::map<std::string, std::vector<ViewDetection>>& views,
                                    const RigParams& params, const RigImages* images = nullptr);

}  // namespace trav::calibration
