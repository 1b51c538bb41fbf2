#include "traversable/world_frame_transformer.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/utility.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "parallel.hpp"
#include "problems.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

using detail::str;

bool same_intrinsics(const CameraIntrinsics& a, const CameraIntrinsics& b) {
  return a.width == b.width && a.height == b.height && a.fx == b.fx && a.fy == b.fy &&
         a.cx == b.cx && a.cy == b.cy && a.dist == b.dist;
}

// Per-pixel undistorted rays for a distorted camera, built once per intrinsics (cv::undistortPoints
// iterates the inverse distortion model; doing that per frame would cost ~10 ms).
void ensure_rays(const CameraIntrinsics& K, cv::Mat& rays, CameraIntrinsics& rays_for) {
  if (!rays.empty() && same_intrinsics(K, rays_for)) return;
  cv::Mat pixels(K.height * K.width, 1, CV_32FC2);
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u)
      pixels.at<cv::Vec2f>(v * K.width + u) =
          cv::Vec2f(static_cast<float>(u), static_cast<float>(v));
  cv::Mat undist;
  cv::undistortPoints(pixels, undist, cv::Mat(K.K()),
                      cv::Mat(1, 5, CV_64F, const_cast<double*>(K.dist.data())));
  rays = undist.reshape(2, K.height).clone();
  rays_for = K;
}

struct RowArgs {
  float R[9];  // row-major R_world_camera
  float h;
  float min_d, max_d;
};

// One row, pinhole without distortion. Ray of pixel u: ((u - cx)/fx, (v - cy)/fy, 1); R applied to
// it splits into a per-row constant b = R (0, ry, 1) and a per-column term a * (u - cx) with
// a = R e_x / fx, so each pixel costs three multiply-adds and one multiply. An invalid depth is
// replaced by NaN before the multiply, which makes all three coordinates NaN without a branch and
// lets the compiler vectorise the loop.
int transform_row_pinhole(const float* d, float* xyz, float* hgt, int width, float cx, float inv_fx,
                          float ry, const RowArgs& a) {
  const float* R = a.R;
  const float bx = R[1] * ry + R[2], by = R[4] * ry + R[5], bz = R[7] * ry + R[8];
  const float ax = R[0] * inv_fx, ay = R[3] * inv_fx, az = R[6] * inv_fx;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  int valid = 0;
  for (int u = 0; u < width; ++u) {
    const float z = d[u];
    // False for NaN; 0 (no measurement), negatives and +-inf fall outside (0, max].
    const bool ok = z > 0.f && z >= a.min_d && z <= a.max_d;
    const float m = ok ? z : nan;
    const float t = static_cast<float>(u) - cx;
    const float wz = m * (bz + az * t) + a.h;
    xyz[3 * u + 0] = m * (bx + ax * t);
    xyz[3 * u + 1] = m * (by + ay * t);
    xyz[3 * u + 2] = wz;
    hgt[u] = wz;
    valid += ok ? 1 : 0;
  }
  return valid;
}

int transform_row_rays(const float* d, const cv::Vec2f* ray, float* xyz, float* hgt, int width,
                       const RowArgs& a) {
  const float* R = a.R;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  int valid = 0;
  for (int u = 0; u < width; ++u) {
    const float z = d[u];
    const bool ok = z > 0.f && z >= a.min_d && z <= a.max_d;
    const float m = ok ? z : nan;
    const float rx = ray[u][0], ry = ray[u][1];
    const float wz = m * (R[6] * rx + R[7] * ry + R[8]) + a.h;
    xyz[3 * u + 0] = m * (R[0] * rx + R[1] * ry + R[2]);
    xyz[3 * u + 1] = m * (R[3] * rx + R[4] * ry + R[5]);
    xyz[3 * u + 2] = wz;
    hgt[u] = wz;
    valid += ok ? 1 : 0;
  }
  return valid;
}

}  // namespace

std::vector<std::string> WorldFrameTransformer::Params::validate() const {
  constexpr detail::Check check{"WorldFrameTransformer::Params::"};
  std::vector<std::string> pr;
  check(pr, min_depth_m >= 0.f && min_depth_m <= 10.f, "min_depth_m", min_depth_m, "in [0, 10]");
  check(pr, max_depth_m > min_depth_m && max_depth_m <= 100.f, "max_depth_m", max_depth_m,
        ("in (min_depth_m (" + detail::str(min_depth_m) + "), 100]").c_str());
  check(pr, num_threads >= 1 && num_threads <= 2, "num_threads", num_threads, "1 or 2");
  return pr;
}

WorldFrameTransformer::WorldFrameTransformer(Params params) : params_(params) {
  throw_if_problems("WorldFrameTransformer", params_.validate());
}

void WorldFrameTransformer::operator()(const Input& in, Result& out) const {
  const CameraIntrinsics& K = in.K;
  // A const char*, not a std::string: this runs every frame, and a string this long would allocate.
  const char* const ctx = "WorldFrameTransformer: ";
  if (in.depth.empty() || in.depth.type() != CV_32FC1)
    throw InputError(std::string(ctx) +
                     "depth must be a non-empty CV_32FC1 image in metres (got type " +
                     cv::typeToString(in.depth.type()) + ", " + str(in.depth.cols) + "x" +
                     str(in.depth.rows) + ")");
  if (!(K.fx > 0 && K.fy > 0) || K.width <= 0 || K.height <= 0)
    throw InputError(std::string(ctx) + "intrinsics must have fx, fy > 0 and a positive size");
  if (in.depth.cols != K.width || in.depth.rows != K.height)
    throw InputError(std::string(ctx) + "depth is " + str(in.depth.cols) + "x" +
                     str(in.depth.rows) + " but the intrinsics are " + str(K.width) + "x" +
                     str(K.height));
  const Eigen::Matrix3f& Rw = in.R_world_camera;
  if (!Rw.allFinite() ||
      (Rw.transpose() * Rw - Eigen::Matrix3f::Identity()).cwiseAbs().maxCoeff() > 1e-3f)
    throw InputError(std::string(ctx) + "R_world_camera is not a finite rotation matrix");
  if (!std::isfinite(in.camera_height_m))
    throw InputError(std::string(ctx) + "camera_height_m is not finite");

  out.cloud.create(K.height, K.width, CV_32FC3);
  out.height.create(K.height, K.width, CV_32FC1);
  const bool distorted = K.has_distortion();
  if (distorted) ensure_rays(K, out.rays, out.rays_for);

  RowArgs args{};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) args.R[3 * r + c] = Rw(r, c);
  args.h = in.camera_height_m;
  args.min_d = params_.min_depth_m;
  args.max_d = params_.max_depth_m;
  const float cx = static_cast<float>(K.cx);
  const float inv_fx = static_cast<float>(1.0 / K.fx);

  const cv::Mat& depth = in.depth;
  cv::Mat& cloud = out.cloud;
  cv::Mat& height = out.height;
  const cv::Mat& rays = out.rays;
  auto rows = [&](int v0, int v1) {
    int valid = 0;
    for (int v = v0; v < v1; ++v) {
      const float* d = depth.ptr<float>(v);
      float* xyz = cloud.ptr<float>(v);
      float* hgt = height.ptr<float>(v);
      if (distorted) {
        valid += transform_row_rays(d, rays.ptr<cv::Vec2f>(v), xyz, hgt, K.width, args);
      } else {
        const float ry = static_cast<float>((v - K.cy) / K.fy);
        valid += transform_row_pinhole(d, xyz, hgt, K.width, cx, inv_fx, ry, args);
      }
    }
    return valid;
  };

  if (params_.num_threads <= 1) {
    out.valid_px = rows(0, K.height);
    return;
  }
  // Two stripes of rows on OpenCV's pool; counts go to fixed slots (no allocation, no atomics).
  std::array<int, 2> counts{0, 0};
  const int half = K.height / 2;
  detail::two_tasks(2, [&](int s) {
    counts[static_cast<std::size_t>(s)] = s == 0 ? rows(0, half) : rows(half, K.height);
  });
  out.valid_px = counts[0] + counts[1];
}

}  // namespace trav
