#pragma once
// Ray-cast scenes of rectangles for the plane and door tests and benchmarks: a 640x480 camera
// (f = 525) 1.5 m above the floor pitched down 20 deg, with the depth sensor's noise
// (sigma = 0.002 m + 0.0014 z^2, Khoshelham & Elberink 2012), seeded.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <vector>

#include "synthetic_camera.hpp"

namespace trav::test {

constexpr float kSceneCameraHeight = 1.5f;
constexpr float kScenePitchDeg = 20.f;

// Rectangle o + a e1 + b e2, a, b in [0, 1].
struct Rect {
  Eigen::Vector3f o, e1, e2;
  Eigen::Vector3f normal() const { return e1.cross(e2).normalized(); }
  Eigen::Vector3f centre() const { return o + 0.5f * (e1 + e2); }
};
inline Rect floor_rect(float x0, float x1, float y0, float y1, float z = 0.f) {
  return {{x0, y0, z}, {x1 - x0, 0, 0}, {0, y1 - y0, 0}};
}
// Wall facing the camera at y, x in [x0, x1], z in [z0, z1].
inline Rect front_wall(float y, float x0, float x1, float z0, float z1) {
  return {{x0, y, z0}, {x1 - x0, 0, 0}, {0, 0, z1 - z0}};
}
// Wall at x, y in [y0, y1], z in [z0, z1].
inline Rect side_wall(float x, float y0, float y1, float z0, float z1) {
  return {{x, y0, z0}, {0, y1 - y0, 0}, {0, 0, z1 - z0}};
}

/// World cloud (CV_32FC3, NaN = no return beyond 8 m) of the scene; `camera` (optional) gets the
/// same points in the camera frame. The camera is pitched down by pitch_deg.
inline cv::Mat render_rects(const std::vector<Rect>& scene, unsigned seed, float noise_scale = 1.f,
                            cv::Mat* camera = nullptr, float pitch_deg = kScenePitchDeg) {
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  const CameraIntrinsics K = vga_intrinsics();
  const Eigen::Matrix3f R = pitched_camera(pitch_deg);
  const Eigen::Vector3f c(0, 0, kSceneCameraHeight);
  cv::Mat cloud(480, 640, CV_32FC3);
  if (camera) camera->create(480, 640, CV_32FC3);
  cv::RNG rng(seed);
  // What does not depend on the pixel, once per rectangle (the same expressions as per pixel, so
  // the same floats): the ray cast is pixels x rectangles, and under the sanitizer builds (-O1,
  // Eigen not inlined) recomputing these per pixel made this loop most of the door tests' time.
  struct Pre {
    Eigen::Vector3f n;  // e1 x e2
    float n_oc;         // n . (o - c)
    float e1_sq, e2_sq;
  };
  std::vector<Pre> pre;
  pre.reserve(scene.size());
  for (const Rect& q : scene) {
    const Eigen::Vector3f n = q.e1.cross(q.e2);
    pre.push_back({n, n.dot(q.o - c), q.e1.squaredNorm(), q.e2.squaredNorm()});
  }
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const Eigen::Vector3f rc(static_cast<float>((u - K.cx) / K.fx),
                               static_cast<float>((v - K.cy) / K.fy), 1.f);
      const Eigen::Vector3f r = R * rc;
      float best = std::numeric_limits<float>::infinity();
      for (std::size_t i = 0; i < scene.size(); ++i) {
        const Rect& q = scene[i];
        const Pre& w = pre[i];
        const float den = w.n.dot(r);
        if (std::abs(den) < 1e-9f) continue;
        const float t = w.n_oc / den;
        if (!(t > 0.05f) || t >= best) continue;
        const Eigen::Vector3f p = c + t * r - q.o;
        const float a = p.dot(q.e1) / w.e1_sq, b = p.dot(q.e2) / w.e2_sq;
        if (a >= 0.f && a <= 1.f && b >= 0.f && b <= 1.f) best = t;
      }
      auto& px = cloud.at<cv::Vec3f>(v, u);
      if (!(best < 8.f)) {
        px = cv::Vec3f(kNaN, kNaN, kNaN);
        if (camera) camera->at<cv::Vec3f>(v, u) = px;
        continue;
      }
      // t is the camera depth (the ray has z = 1 in the camera frame).
      const float z = best + noise_scale * static_cast<float>(rng.gaussian(
                                               0.002 + 0.0014 * static_cast<double>(best * best)));
      const Eigen::Vector3f p = c + z * r;
      px = cv::Vec3f(p.x(), p.y(), p.z());
      if (camera) camera->at<cv::Vec3f>(v, u) = cv::Vec3f(z * rc.x(), z * rc.y(), z);
    }
  }
  return cloud;
}

}  // namespace trav::test
