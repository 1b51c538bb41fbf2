#pragma once
/// \file depth_enhancer.hpp
/// Dense depth registered to the colour camera, from sensor depth and/or a stereo pair
/// (Yang 2016, Sec. 3.1; Sound of Vision's dual mode):
///
///   rectify (StereoRectifier) -> match (StereoMatcher) -> z = f B / d in the left rectified frame
///   -> register to colour (DepthRegistration) -> fuse with sensor depth (DepthDisparityFusion)
///   -> densify (GuidedDensifier, colour guide)
///
/// Modes: Sensor (sensor depth, densified), Stereo (stereo depth only), Dual (both, sensor depth
/// overrides stereo). Output: CV_32FC1 metres in the colour image (0 = none), the per-pixel
/// DepthSource map (0 none, 1 sensor, 2 stereo, 3 filled), density statistics and a Status.
///
/// Errors: a mode that needs stereo without a stereo calibration or without a matcher, or a
/// disparity range wider than the rectified image, is a ConfigError at construction. Per frame:
/// missing or mismatched inputs -> Status::BadFrame with `message` (in Dual mode a missing stream
/// degrades to the other one and is reported in `message`), too little depth ->
/// Status::InsufficientDepth.

#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "traversable/calibration.hpp"
#include "traversable/depth_disparity_fusion.hpp"
#include "traversable/depth_registration.hpp"
#include "traversable/export.hpp"
#include "traversable/guided_densifier.hpp"
#include "traversable/stereo_matcher.hpp"
#include "traversable/types.hpp"

namespace trav {

/// Rectification of a raw stereo pair, built once from the calibration: when
/// StereoCalibration::has_raw, cv::stereoRectify (CALIB_ZERO_DISPARITY, alpha 0) and
/// cv::initUndistortRectifyMap give fixed-point remap tables, and every frame is cv::remap-ped into
/// caller-owned buffers. Without raw calibration the pair is taken as already rectified and passes
/// through untouched (no copy).
class TRAV_EXPORT StereoRectifier {
 public:
  /// Throws ConfigError if the stereo calibration is absent or invalid.
  explicit StereoRectifier(const StereoCalibration& stereo);
  /// Intrinsics of the rectified left image: from stereoRectify's P1 when has_raw, else
  /// StereoCalibration::rectified.
  const CameraIntrinsics& rectified() const { return rectified_; }
  /// Baseline of the rectified pair, m (from P2 when has_raw).
  double baseline() const { return baseline_; }
  /// Size the raw input images must have.
  cv::Size input_size() const { return input_size_; }
  /// Rotation from the raw left camera to the rectified left camera (identity without raw).
  const cv::Matx33d& R_rect_raw() const { return R1_; }
  bool remaps() const { return !map_l1_.empty(); }
  /// left/right: CV_8UC1 of input_size(). Outputs point at the inputs when no remap is needed.
  void operator()(const cv::Mat& left, const cv::Mat& right, cv::Mat& left_rect,
                  cv::Mat& right_rect) const;

 private:
  CameraIntrinsics rectified_;
  double baseline_ = 0.0;
  cv::Size input_size_;
  cv::Matx33d R1_ = cv::Matx33d::eye();
  cv::Mat map_l1_, map_l2_, map_r1_, map_r2_;
};

class TRAV_EXPORT DepthEnhancer {
 public:
  enum class Mode : std::uint8_t {
    Sensor,  ///< structure mode: sensor depth (already registered to colour), densified
    Stereo,  ///< stereo mode: depth from the stereo pair only
    Dual,    ///< dual mode: stereo depth with sensor depth overriding it
  };
  struct Params {
    Mode mode = Mode::Sensor;
    bool densify = true;        ///< run the GuidedDensifier (needs colour, or a grey guide)
    float min_depth_m = 0.2f;   ///< m, (0, 10]: stereo depth nearer than this is dropped
    float max_depth_m = 20.0f;  ///< m, (min_depth_m, 1000]: stereo depth farther than this is
                                ///< dropped (also the limit of fused and filled depth)
    /// m, [0, 100]: far range limit of the depth sensor (structured light: ~4 m indoors; 0 = none).
    /// In Sensor mode the densifier does not fill next to depth this far (GuidedDensifier::
    /// Params::range_limit_m): beyond it the sensor is blind, the holes are not dropouts.
    float sensor_max_range_m = 4.0f;
    float min_density = 0.05f;  ///< [0, 1]: output valid fraction below this -> InsufficientDepth
    /// (0, 1]: an eye of the stereo pair with more than this fraction of its pixels black (<= 8) or
    /// saturated (>= 247) is not matched (a covered lens, a dead camera, the sun in the lens):
    /// stereo mode gives BadFrame with the reason, dual mode falls back to the sensor and says so.
    /// Real active-IR images in the dark are mostly dim, not black; 1 disables the check.
    float max_clipped_fraction = 0.8f;
    /// 1..2: the enhancer's own steps (disparity to depth, registration to colour, fusion, the
    /// densifier) as two parallel tasks on OpenCV's pool, the same output as 1 (the matcher has
    /// its own StereoParams::num_threads). 2 in the stereo_only() and dual() presets: in stereo
    /// mode the second core otherwise idles through them (docs/performance.md).
    int num_threads = 1;
    DepthRegistration::Params registration;  ///< stereo depth -> colour (its range is overridden
                                             ///< by min/max_depth_m)
    GuidedDensifier::Params densifier;       ///< its range is overridden by min/max_depth_m
    /// Every violated rule ("DepthEnhancer::Params::..."); the nested stages' params (with the
    /// range this enhancer gives them) are checked once its own fields are valid.
    std::vector<std::string> validate() const;
    /// Presets: indoor structure mode; stereo/dual with an active IR pair.
    static Params sensor_only();
    static Params stereo_only();
    static Params dual();
  };
  /// Fractions of the colour image's pixels (0..1).
  struct Density {
    float sensor = 0.f;       ///< valid sensor depth
    float stereo_left = 0.f;  ///< valid disparity in the left rectified image
    float stereo = 0.f;       ///< stereo depth registered to colour
    float fused = 0.f;        ///< after fusion (sensor + re-matched)
    float final = 0.f;        ///< after densification (the output)
    float in_range = 0.f;     ///< densifier: output / (measured + holes within its reach)
  };
  struct Result {
    Status status = Status::NotReady;
    std::string message;  ///< why, when status is not Ok or a Dual stream was missing
    cv::Mat depth;        ///< CV_32FC1 m in the colour image, 0 = none
    cv::Mat source;       ///< CV_8UC1 DepthSource codes
    cv::Mat disparity;    ///< CV_32FC1 px in the left rectified image, < 0 = none (stereo modes)
    Density density;
    bool used_sensor = false, used_stereo = false;
  };
  /// Everything reused between frames (the stages' workspaces and intermediate images): give
  /// each thread its own. Its layout is private (depth_enhancer.cpp); move-only.
  struct TRAV_EXPORT Workspace {
    Workspace();
    ~Workspace();
    Workspace(Workspace&&) noexcept;
    Workspace& operator=(Workspace&&) noexcept;
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    struct Scratch;  ///< defined in depth_enhancer.cpp

   private:
    friend class DepthEnhancer;
    std::unique_ptr<Scratch> scratch_;
  };

  /// Borrows `matcher` (may be null in Sensor mode); it must outlive the enhancer.
  /// Throws ConfigError for invalid params, a stereo mode without stereo calibration or matcher, or
  /// a disparity range that does not fit the rectified width.
  DepthEnhancer(Params params, const Calibration& calib, const StereoMatcher* matcher);
  /// Owns a matcher made by make_stereo_matcher(kind, stereo).
  DepthEnhancer(Params params, const Calibration& calib, StereoKind matcher_kind,
                const StereoParams& stereo = {});
  ~DepthEnhancer();
  DepthEnhancer(DepthEnhancer&&) noexcept;
  DepthEnhancer& operator=(DepthEnhancer&&) noexcept;

  const Params& params() const { return params_; }
  /// Null without stereo.
  const StereoRectifier* rectifier() const { return rectifier_.get(); }
  /// Uses frame.depth (CV_32FC1 m registered to colour), frame.ir_left/ir_right (CV_8UC1) and
  /// frame.color (CV_8UC3, the densifier's guide) as the mode needs them.
  void operator()(const FrameSet& frame, Workspace& ws, Result& out) const;

 private:
  void init(const Calibration& calib);

  Params params_;
  CameraIntrinsics color_;
  std::unique_ptr<StereoMatcher> owned_;
  const StereoMatcher* matcher_ = nullptr;
  std::unique_ptr<StereoRectifier> rectifier_;
  Eigen::Matrix4d T_color_left_ = Eigen::Matrix4d::Identity();
  bool identity_registration_ = false;  ///< left rectified == colour camera: no warp needed
  DepthRegistration registration_;
  DepthDisparityFusion fusion_;
  GuidedDensifier densifier_;
};

TRAV_EXPORT const char* to_string(DepthEnhancer::Mode mode);
/// "sensor" | "stereo" | "dual"; throws ConfigError listing the names otherwise.
TRAV_EXPORT DepthEnhancer::Mode depth_enhancer_mode(const std::string& name);

}  // namespace trav
