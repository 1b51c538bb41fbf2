#pragma once
// Ray-cast scenes of rectangles for the plane and door tests and benchmarks: a 640x480 camera
// (f = 525) 1.5 m above the floor pitched down 20 deg, with the depth sensor's noise
// (sigma = 0.002 m + 0.0014 z^2, Khoshelham & Elberink 2012), seeded, and optionally the colour
// image registered to it (each rectangle's colour, shaded by the angle of incidence, with the
// colour camera's noise, sigma 2 levels). The ray cast (cast_rects) is the cost; the noise
// (shade_cast) is cheap, so tests render several noisy frames of one cast.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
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
  cv::Vec3b colour{180, 180, 180};  ///< BGR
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

/// Per pixel the ray's depth t (camera z; infinity: no return) and the rectangle hit (-1 none).
struct RectCast {
  cv::Mat t;   ///< CV_32FC1
  cv::Mat id;  ///< CV_32SC1
  float pitch_deg = kScenePitchDeg;
};

inline RectCast cast_rects(const std::vector<Rect>& scene, float pitch_deg = kScenePitchDeg) {
  const CameraIntrinsics K = vga_intrinsics();
  const Eigen::Matrix3f R = pitched_camera(pitch_deg);
  const Eigen::Vector3f c(0, 0, kSceneCameraHeight);
  RectCast out;
  out.pitch_deg = pitch_deg;
  out.t.create(480, 640, CV_32FC1);
  out.id.create(480, 640, CV_32SC1);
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
      int hit = -1;
      for (std::size_t i = 0; i < scene.size(); ++i) {
        const Rect& q = scene[i];
        const Pre& w = pre[i];
        const float den = w.n.dot(r);
        if (std::abs(den) < 1e-9f) continue;
        const float t = w.n_oc / den;
        if (!(t > 0.05f) || t >= best) continue;
        const Eigen::Vector3f p = c + t * r - q.o;
        const float a = p.dot(q.e1) / w.e1_sq, b = p.dot(q.e2) / w.e2_sq;
        if (a >= 0.f && a <= 1.f && b >= 0.f && b <= 1.f) {
          best = t;
          hit = static_cast<int>(i);
        }
      }
      out.t.at<float>(v, u) = best;
      out.id.at<int>(v, u) = hit;
    }
  }
  return out;
}

/// World cloud (CV_32FC3, NaN = no return beyond 8 m) of a cast with the depth noise of `seed`;
/// `camera` (optional) gets the same points in the camera frame, `color` (optional) the colour
/// image (CV_8UC3; no return: dark grey).
inline cv::Mat shade_cast(const RectCast& cast, const std::vector<Rect>& scene, unsigned seed,
                          float noise_scale = 1.f, cv::Mat* camera = nullptr,
                          cv::Mat* color = nullptr) {
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  const CameraIntrinsics K = vga_intrinsics();
  const Eigen::Matrix3f R = pitched_camera(cast.pitch_deg);
  const Eigen::Vector3f c(0, 0, kSceneCameraHeight);
  cv::Mat cloud(480, 640, CV_32FC3);
  if (camera) camera->create(480, 640, CV_32FC3);
  if (color) color->create(480, 640, CV_8UC3);
  cv::RNG rng(seed);
  cv::RNG crng(seed ^ 0x9e3779b9u);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const float best = cast.t.at<float>(v, u);
      const Eigen::Vector3f rc(static_cast<float>((u - K.cx) / K.fx),
                               static_cast<float>((v - K.cy) / K.fy), 1.f);
      const Eigen::Vector3f r = R * rc;
      if (color) {
        const int id = cast.id.at<int>(v, u);
        cv::Vec3b& px = color->at<cv::Vec3b>(v, u);
        if (id < 0) {
          px = cv::Vec3b(25, 25, 25);
        } else {
          const Rect& q = scene[static_cast<std::size_t>(id)];
          const float shade = 0.8f + 0.2f * std::abs(q.normal().dot(r.normalized()));
          for (int ch = 0; ch < 3; ++ch)
            px[ch] = cv::saturate_cast<std::uint8_t>(shade * q.colour[ch] + crng.gaussian(2.0));
        }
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

/// cast_rects and shade_cast in one.
inline cv::Mat render_rects(const std::vector<Rect>& scene, unsigned seed, float noise_scale = 1.f,
                            cv::Mat* camera = nullptr, float pitch_deg = kScenePitchDeg,
                            cv::Mat* color = nullptr) {
  return shade_cast(cast_rects(scene, pitch_deg), scene, seed, noise_scale, camera, color);
}

}  // namespace trav::test
