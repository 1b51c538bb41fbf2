#pragma once
/// \file world_frame_transformer.hpp
/// Depth + intrinsics + attitude + rig height -> organised world-frame cloud and height map.
/// For pixel (u, v) with depth z: p_c = z * ((u - cx)/fx, (v - cy)/fy, 1);
/// p_w = R_world_camera * p_c + (0, 0, camera_height). Height = p_w.z (Yang 2016, Sec. 3.2).

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/types.hpp"

namespace trav {

class TRAV_EXPORT WorldFrameTransformer {
 public:
  struct Params {
    float min_depth_m = 0.2f;   ///< m, >= 0: nearer depth is treated as no measurement
    float max_depth_m = 10.0f;  ///< m, > min_depth_m: farther depth is treated as no measurement
    int num_threads = 1;        ///< 1..2 (cv::parallel_for_ over rows when 2)
    /// Every violated rule, one message each ("WorldFrameTransformer::Params::<field> = <value>:
    /// must be <rule>"); empty when valid. The constructor throws ConfigError listing them all.
    std::vector<std::string> validate() const;
  };
  struct Input {
    const cv::Mat& depth;                   ///< CV_32FC1 metres, 0/NaN = none, size of K
    const CameraIntrinsics& K;              ///< intrinsics of the depth image (registered = colour)
    const Eigen::Matrix3f& R_world_camera;  ///< from AttitudeEstimator
    float camera_height_m;                  ///< rig.camera_height
  };
  struct Result {
    cv::Mat cloud;     ///< CV_32FC3 world (x, y, z) m, NaN where no depth
    cv::Mat height;    ///< CV_32FC1 world z m, NaN where no depth
    int valid_px = 0;  ///< pixels with a point
    /// Cache for distorted intrinsics only: CV_32FC2 undistorted normalised ray (x/z, y/z) per
    /// pixel, built by cv::undistortPoints on the first frame with `rays_for` intrinsics and reused
    /// after. Empty (and unused) for undistorted intrinsics, whose rays are computed on the fly.
    cv::Mat rays;
    CameraIntrinsics rays_for;
  };

  explicit WorldFrameTransformer(Params params);
  const Params& params() const { return params_; }
  /// Throws InputError if depth is not CV_32FC1 of K's size.
  void operator()(const Input& in, Result& out) const;

 private:
  Params params_;
};

}  // namespace trav
