#pragma once
/// \file depth_registration.hpp
/// Depth image of camera A -> depth image in camera B's pixel grid (Sound of Vision, steps 1-5):
///  1. back-project every valid pixel (u, v, z) of A: p_a = z * K_a^-1 (u, v, 1)^T;
///  2. transform into B: p_b = R_b_a p_a + t_b_a;
///  3. project: (u', v') = (fx_b x/z + cx_b, fy_b y/z + cy_b);
///  4. round to the nearest pixel;
///  5. z-buffer: where several points land on one pixel the smallest depth (the nearer surface)
///     wins, because the farther one is occluded from B.
/// Points behind B (z_b <= min_depth_m), outside [min_depth_m, max_depth_m] or outside B's image
/// are dropped. Both intrinsics must describe undistorted (or rectified) images: distortion
/// coefficients are ignored.
///
/// Forward warping leaves 1-px cracks where B sees a surface at a finer sampling than A did
/// (B closer, larger focal length, or surfaces turned towards B), and through such cracks points of
/// an occluded background leak into the foreground. With `close_cracks` a pixel is filled (or a
/// leaked background pixel replaced) by the mean of two opposite neighbours (left/right, up/down,
/// or a diagonal pair where a row crack crosses a column crack) that agree within `crack_depth_tol`
/// and are nearer than the pixel. Such pixels are marked in Result::filled so later stages can
/// treat them as filled, not measured. Cost: one pass over A (the projection loop vectorises) plus
/// one pass over B.

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"

namespace trav {

class TRAV_EXPORT DepthRegistration {
 public:
  struct Params {
    float min_depth_m = 0.1f;       ///< m, > 0: nearer depth (in A and in B) is dropped
    float max_depth_m = 40.0f;      ///< m, > min_depth_m: farther depth is dropped
    bool close_cracks = true;       ///< fill 1-px forward-warping cracks (marked in Result::filled)
    float crack_depth_tol = 0.03f;  ///< relative, (0, 1): the two neighbours that close a crack
                                    ///< must agree within this fraction of their depth
    /// 1..2: 2 projects the two halves of A's rows, merges and closes cracks as two parallel
    /// tasks on OpenCV's pool (the same output as 1; docs/stages/depth_enhancer.md).
    int num_threads = 1;
    /// Every violated rule, "DepthRegistration::Params::field = value: must be ...".
    std::vector<std::string> validate() const;
  };
  struct Input {
    const cv::Mat& depth;          ///< CV_32FC1 metres in A, 0/NaN/negative = none, size of K_a
    const CameraIntrinsics& K_a;   ///< intrinsics of the source image (size must match depth)
    const CameraIntrinsics& K_b;   ///< intrinsics of the target image (output size)
    const Eigen::Matrix4d& T_b_a;  ///< rigid transform A -> B, metres
  };
  struct Result {
    cv::Mat depth;       ///< CV_32FC1 metres in B's grid, 0 = none
    cv::Mat filled;      ///< CV_8UC1, 255 where the depth came from crack closing, else 0
    int valid_px = 0;    ///< pixels of `depth` > 0 (filled ones included)
    int filled_px = 0;   ///< pixels filled by crack closing
    int dropped_px = 0;  ///< valid source pixels that fell behind B, out of range or outside B
  };
  /// Scratch reused between frames: the back-projection rays of A, cached for the last K_a.
  /// Scratch buffers, reused across frames: give each thread its own. Their layout is private
  /// (depth_registration.cpp); the first frame of a size allocates them, later frames nothing.
  struct TRAV_EXPORT Workspace {
    Workspace();
    ~Workspace();
    Workspace(Workspace&&) noexcept;
    Workspace& operator=(Workspace&&) noexcept;
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    struct Scratch;  ///< defined in depth_registration.cpp

   private:
    friend class DepthRegistration;
    std::unique_ptr<Scratch> scratch_;
  };

  explicit DepthRegistration(Params params);
  const Params& params() const { return params_; }
  /// Throws InputError if depth is not CV_32FC1 of K_a's size or an intrinsic is not positive.
  void operator()(const Input& in, Workspace& ws, Result& out) const;

 private:
  Params params_;
};

}  // namespace trav
