#pragma once
// Ray-casting renderer of the simulator: colour + depth + ground truth from the colour camera, and
// the rectified IR (or passive) stereo pair with its true disparity.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "sim/sim_scene.hpp"
#include "traversable/calibration.hpp"
#include "traversable/simulator.hpp"

namespace trav::sim {

// GT horizon: ground farther than this (horizontal distance from the camera) is not traversable
// in the ground truth, m.
constexpr double kGtHorizon = 25.0;
// Obstacles whose bottom is lower than this above the ground make the ground under them
// non-traversable (the wearer's head would hit them), m.
constexpr double kHeadClearance = 2.0;

// Offsets along the colour camera's x axis, m (calibration preset "sim").
constexpr double kLeftIrX = -0.025;
constexpr double kBaseline = 0.07;
constexpr double kProjectorX = kLeftIrX + 0.5 * kBaseline;

struct ScreenRect {
  int u0 = 0, u1 = -1, v0 = 0, v1 = -1;  // inclusive pixel bounds; empty when u1 < u0
};

struct Hit {
  double t =
      0.0;  // ray parameter = depth z along the optical axis (rays have unit z in the camera)
  int prim = -1;
  int face = 0;  // Box: 2 * axis + (1 if the max side); Cylinder: 0 side, 1 top, 2 bottom
};

class Renderer {
 public:
  Renderer(const Scene& scene, const CameraIntrinsics& intrinsics, const SimOptions& options);

  // Colour camera at `pose`: fills colour (CV_8UC3), depth/gt_depth (CV_32FC1), gt_mask (CV_8UC1).
  void render_color(const SimPose& pose, std::size_t frame, cv::Mat& color, cv::Mat& depth,
                    cv::Mat& gt_depth, cv::Mat& gt_mask);
  // Rectified stereo pair (CV_8UC1) and the true disparity of the left image (CV_32FC1).
  void render_stereo(const SimPose& pose, std::size_t frame, cv::Mat& left, cv::Mat& right,
                     cv::Mat& gt_disparity);

 private:
  struct Row {  // per-stripe scratch, sized once
    std::vector<int> list;
    std::vector<Hit> hit[2];
    std::vector<std::uint8_t> hidden_a, hidden_b;
    std::vector<float> drop;
    std::vector<std::uint8_t> mask;
  };
  struct View {
    Eigen::Vector3d o;
    Eigen::Matrix3d R;
    std::vector<ScreenRect> rects;
  };

  void cull(View& view) const;
  void cast_row(const View& view, int v, Row& row, std::vector<Hit>& hits) const;
  bool intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& inv,
                 const int* list, int n, int u, const std::vector<ScreenRect>& rects,
                 Hit& hit) const;
  Eigen::Vector3d normal(const Hit& hit, const Eigen::Vector3d& p) const;
  // `footprint`: the long axis of the pixel's footprint on the surface (m), which fades the
  // octaves; `grain_footprint`: the side of a square of the footprint's area, which fades the
  // grain.
  Eigen::Vector3f albedo(const Material& m, const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                         double footprint, double grain_footprint) const;
  float ir_texture(const Material& m, const Eigen::Vector3d& p, const Eigen::Vector3d& n,
                   double footprint) const;
  Eigen::Vector3f irradiance(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const;
  Eigen::Vector3f sky(const Eigen::Vector3d& d) const;
  bool traversable(const Hit& hit, const Eigen::Vector3d& p, const Eigen::Vector3d& cam) const;
  float dot_pattern(double xp, double yp) const;
  // 1 where the sun reaches `p`, 0 where an obstacle blocks it (always 1 without sun_shadows).
  float sun_visibility(const Eigen::Vector3d& p) const;
  void build_shadow_grid();
  // Ambient occlusion of a point on a horizontal surface by the walls and obstacles rising next to
  // it (contact shadows at their bases), in (0, 1].
  float ambient_occlusion(const Eigen::Vector3d& p, const Eigen::Vector3d& n) const;
  /// Share of the upper hemisphere's (cosine-weighted) irradiance an overhead box hides from p.
  double overhead_form_factor(const Eigen::Vector3d& p, const Primitive& q) const;
  void build_ao_grid();
  float to_display(float linear) const;

  void color_row(const View& view, int v, std::size_t frame, Row& row, cv::Mat& color,
                 cv::Mat& depth, cv::Mat& gt_depth, cv::Mat& gt_mask) const;
  void stereo_row(const View& left, const View& right, const View& projector, int v,
                  std::size_t frame, Row& row, cv::Mat& ir_left, cv::Mat& ir_right,
                  cv::Mat& gt_disparity) const;
  template <class Body>
  void for_rows(const Body& body);

  const Scene& scene_;
  CameraIntrinsics K_;
  SimOptions opt_;
  int threads_ = 1;
  float ir_gain_ = 1.f;  // DN per unit of IR radiance
  std::vector<Row> rows_;
  std::vector<float> display_lut_;  // linear radiance (indexed by sqrt) -> 8-bit display value
  View views_[4];                   // colour, left, right, projector
  // Sun shadows: every non-ground primitive's bounding box projected along the sun onto z = 0,
  // binned in a uniform grid. A ray from p towards the sun projects to the single point
  // p - sun * p.z / sun.z, so only the primitives binned there can block it.
  struct ShadowGrid {
    double x0 = 0.0, y0 = 0.0, cell = 1.0;
    int nx = 0, ny = 0;
    std::vector<int> start, items;
    std::vector<ScreenRect> all;  // "whole image" rectangles, to reuse intersect() for shadow rays
  } shadow_;
  // Walls and obstacles binned by their footprint grown by the occlusion radius.
  struct AoGrid {
    double x0 = 0.0, y0 = 0.0, cell = 1.0;
    int nx = 0, ny = 0;
    std::vector<int> start, items;
  } ao_;
  /// Boxes that float above the ground (table tops, shelves, a chair back): they shade the floor
  /// under them from the point lights (hard shadows) and from the ambient term (form factor).
  std::vector<int> overhead_;
  /// Share of the point lights' direct light reaching p past the overhead boxes, per light in 0/1.
  bool light_visible(const Eigen::Vector3d& p, const Eigen::Vector3d& light) const;
};

}  // namespace trav::sim
