#pragma once
/// \file depth_odometry.hpp
/// How far the wearer walked since the previous frame, from the depth itself: the translation (and
/// the heading change, seeded by the IMU's) that carries this frame's world cloud onto the
/// previous one. The ObstacleDetector uses it to move what it remembers of bodies that went below
/// the lower edge of the view (docs/stages/obstacles.md, "Odometry").
///
/// Method: point-to-plane ICP with projective association (Chen & Medioni 1992; the projective
/// data association of KinectFusion, Newcombe et al. 2011), in the gravity-aligned world frame of
/// WorldFrameTransformer. The attitude (pitch, roll) comes from the IMU each frame, and so does the
/// heading change psi (the gyro's, integrated over the frame), so three degrees of freedom are
/// left: the translation t. A static point p of
/// this frame's cloud lies, in the previous frame's world coordinates, at Rz(-psi) (p + t): psi > 0
/// = turned right, t = the camera's displacement in this frame's axes (x right, y forward, z up).
/// Each Gauss-Newton step projects every sample of this frame, moved by the estimate, into the
/// previous camera, pairs it with the previous frame's sample there and minimises the Huber-
/// weighted distances along that sample's normal.
///
/// When it cannot tell (`Result::known` false, with the reason): no previous frame, too few
/// pairs, a residual too large after convergence (a jump: the sequence restarted, a frame was
/// dropped), a step longer than a walker makes between frames, or a geometry that does not fix
/// the horizontal translation (only floor in view: the weakest horizontal direction of the normal
/// equations has too little information). Nothing downstream may then move a memory.
///
/// Why hand-written: cv::rgbd::ICPOdometry (opencv_contrib) estimates all six degrees of freedom
/// (the IMU already knows three of them better than a depth alignment does: refining the heading
/// too let it trade against the lateral step, sim:office), has no degeneracy
/// report, and allocates its pyramids and correspondence images on every call; this stage
/// allocates nothing after the first frame (its buffers live in the caller-owned State).
/// No global state, no threads: one State per stream.

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/types.hpp"

namespace trav {

class TRAV_EXPORT DepthOdometry {
 public:
  struct Params {
    /// Estimate the motion (false: every Result is unknown, "off").
    bool enabled = true;
    /// px, 2..16: every this-many-th pixel of this frame is aligned; the previous frame is kept at
    /// half this step (denser, for the pairing)
    int sample_step = 8;
    int iterations = 4;        ///< 1..50: Gauss-Newton steps (the last step seeds each frame)
    float max_range_m = 5.f;   ///< m, (0.5, 20]: camera depth beyond this is not used (noise ~ z^2)
    float huber_m = 0.01f;     ///< m, (0, 0.2]: residuals beyond this weigh less (Huber)
    float pair_gate_m = 0.1f;  ///< m, (0, 1]: a pair farther apart than this is not used
    /// m, (0, 2]: the camera moves at most this far between frames (4.5 m/s at 30 fps); a longer
    /// step is a jump, not a walk
    float max_step_m = 0.15f;
    int min_pairs = 200;  ///< 10..100000: fewer pairs: unknown
    /// m, (0, 0.1]: the standard error of the horizontal translation in its weakest direction
    /// (the rms residual over the square root of the information there, t_z and the heading
    /// marginalised) must stay below this: a floor alone fixes nothing horizontally (infinite), a
    /// wall across the view a few mm
    float max_horizontal_sigma_m = 0.004f;
    /// m, (0, 0.2]: the rms point-to-plane residual after convergence must stay below this (the
    /// clouds did not align: a jump, a dropped frame, a scene that moved)
    float max_rms_m = 0.02f;
    /// Lists every violated rule (empty when valid).
    std::vector<std::string> validate() const;
  };

  struct Input {
    const cv::Mat& cloud;  ///< CV_32FC3 world cloud (WorldFrameTransformer), NaN = no point
    /// CV_8UC1 DepthSource per pixel (same size), or nullptr: every point is the depth sensor's.
    /// Only the sensor's points are aligned: filled depth has no geometry of its own, and stereo
    /// depth's errors of centimetres at 2-4 m made the steps 4x less precise (stereo mode
    /// therefore has no odometry)
    const cv::Mat* source = nullptr;
    const CameraIntrinsics& K;  ///< of the cloud's pixels
    const Eigen::Matrix3f& R_world_camera;
    float camera_height_m = 1.5f;  ///< the cloud's camera centre z
    float yaw_change_deg = 0.f;    ///< IMU heading change since the previous frame (right > 0)
    Status status = Status::Ok;    ///< not Ok: unknown, and the next frame has no previous one
    /// The heading change was measured (a gyro). Without one the turn is not known (not zero: a
    /// turn taken for none would be read as a sideways step): unknown, like a frame not Ok
    bool heading_known = true;
  };

  /// Caller-owned, one per stream: the previous frame's samples (world points and normals).
  struct State {
    std::vector<Eigen::Vector3f> points, normals;  ///< previous frame, its sample grid, NaN none
    std::vector<std::uint8_t> normal_done;         ///< normals[i] computed (on first use)
    int cols = 0, rows = 0, step = 0;
    std::vector<Eigen::Vector3f> next_points;  ///< this frame's, swapped in after
    int next_cols = 0, next_rows = 0;
    std::vector<std::int32_t> aligned;  ///< this frame's samples aligned (grid indices)
    Eigen::Matrix3f R_world_camera = Eigen::Matrix3f::Identity();  ///< previous frame's
    float camera_height_m = 0.f;
    bool valid = false;                                ///< a previous frame is held
    Eigen::Vector3f last_t = Eigen::Vector3f::Zero();  ///< the last known step (the next seed)
    void reset() {
      valid = false;
      last_t.setZero();
    }
  };

  struct Result {
    Status status = Status::NotReady;  ///< Ok when known
    bool known = false;
    /// m: the camera's displacement since the previous frame, in this frame's world axes
    Eigen::Vector3f translation_m = Eigen::Vector3f::Zero();
    float yaw_change_deg = 0.f;  ///< deg: the heading change (the gyro's, as given), right > 0
    int pairs = 0;               ///< pairs used in the last step
    float rms_m = 0.f;           ///< m: rms point-to-plane residual of those pairs
    /// m: standard error of the horizontal translation in its weakest direction
    /// (max_horizontal_sigma_m); inf when nothing fixes it
    float horizontal_sigma_m = 0.f;
    /// why it is unknown ("no previous frame", "too few pairs", ...); empty when known
    const char* why = "";
  };

  explicit DepthOdometry(Params params);
  const Params& params() const { return params_; }
  /// Throws InputError when the cloud or the source map has the wrong type or size.
  void operator()(const Input& in, State& state, Result& out) const;

 private:
  Params params_;
};

}  // namespace trav
