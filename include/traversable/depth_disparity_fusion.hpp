#pragma once
/// \file depth_disparity_fusion.hpp
/// Fuses sensor (structured-light) depth with stereo depth in one pixel grid (Sound of Vision:
/// valid sensor depth overrides stereo depth, because its error at short range is smaller and it
/// does not suffer from stereo's matching errors on repetitive texture). Both inputs are depth
/// images in metres in the same camera (here: registered to colour). The source of every output
/// pixel is kept in a CV_8UC1 map with the DepthSource codes below, so later stages and the safety
/// rules can tell measured from estimated depth.

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "traversable/export.hpp"

namespace trav {

/// Per-pixel source codes of the source map (CV_8UC1). Stable values: recordings and tests use
/// them.
enum class DepthSource : std::uint8_t {
  None = 0,    ///< no depth
  Sensor = 1,  ///< measured by the depth sensor
  Stereo = 2,  ///< from stereo matching (z = f B / d)
  Filled = 3,  ///< estimated: crack closing of a registration or colour-guided densification
};

class TRAV_EXPORT DepthDisparityFusion {
 public:
  struct Params {
    float min_depth_m = 0.1f;   ///< m, > 0: nearer depth (either input) is no measurement
    float max_depth_m = 40.0f;  ///< m, > min_depth_m: farther depth is no measurement
    /// 1..2: 2 fuses two bands of rows as two parallel tasks on OpenCV's pool (the same output).
    int num_threads = 1;
    /// Every violated rule, "DepthDisparityFusion::Params::field = value: must be ...".
    std::vector<std::string> validate() const;
  };
  struct Input {
    const cv::Mat& sensor;  ///< CV_32FC1 m, 0/NaN = none; may be empty (stereo only)
    const cv::Mat& stereo;  ///< CV_32FC1 m, 0/NaN = none, same size; may be empty (sensor only)
    /// Optional CV_8UC1 masks (non-zero = the pixel was filled, not measured, e.g.
    /// DepthRegistration::Result::filled); such pixels are coded Filled. Empty = none filled.
    const cv::Mat& sensor_filled;
    const cv::Mat& stereo_filled;
  };
  struct Result {
    cv::Mat depth;      ///< CV_32FC1 m, 0 = none
    cv::Mat source;     ///< CV_8UC1 DepthSource codes
    int sensor_px = 0;  ///< pixels coded Sensor
    int stereo_px = 0;  ///< pixels coded Stereo
    int filled_px = 0;  ///< pixels coded Filled
    int valid_px = 0;   ///< all pixels with depth
  };

  explicit DepthDisparityFusion(Params params);
  const Params& params() const { return params_; }
  /// Throws InputError if both inputs are empty, a type is not CV_32FC1/CV_8UC1 or sizes differ.
  void operator()(const Input& in, Result& out) const;

 private:
  Params params_;
};

}  // namespace trav
