// DepthRegistration against an analytic scene rendered in both cameras: a slanted back wall and a
// box in front of it. The answer in B is known exactly, so the registered depth must match it where
// B sees what A saw, hold the box (the nearer surface) where box and wall land on the same pixel,
// and stay empty where B sees wall that the box hides from A.
#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "traversable/depth_registration.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

CameraIntrinsics make_K(int w, int h, double f) {
  CameraIntrinsics K;
  K.width = w;
  K.height = h;
  K.fx = K.fy = f;
  K.cx = (w - 1) / 2.0;
  K.cy = (h - 1) / 2.0;
  return K;
}

// Scene in A's frame: wall n.p = 4 with n tilted (slanted, so depth varies over the image), and
// an axis-aligned box [-0.3,0.3] x [-0.35,0.25] x [1.8,2.3].
struct Hit {
  float depth = 0.f;  // z in the rendering camera
  bool box = false;
};

Hit cast(const Eigen::Vector3d& o, const Eigen::Vector3d& dir, const Eigen::Vector3d& cam_z) {
  double best = std::numeric_limits<double>::infinity();
  bool box = false;
  const Eigen::Vector3d n = Eigen::Vector3d(0.25, -0.1, 1.0).normalized();
  const double denom = n.dot(dir);
  if (std::abs(denom) > 1e-9) {
    const double t = (4.0 - n.dot(o)) / denom;
    if (t > 0) best = t;
  }
  const Eigen::Vector3d lo(-0.3, -0.35, 1.8), hi(0.3, 0.25, 2.3);
  double t0 = 0, t1 = std::numeric_limits<double>::infinity();
  bool ok = true;
  for (int k = 0; k < 3 && ok; ++k) {
    if (std::abs(dir[k]) < 1e-12) {
      ok = o[k] >= lo[k] && o[k] <= hi[k];
      continue;
    }
    double a = (lo[k] - o[k]) / dir[k], b = (hi[k] - o[k]) / dir[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
    ok = t0 <= t1;
  }
  if (ok && t0 > 0 && t0 < best) {
    best = t0;
    box = true;
  }
  Hit h;
  if (std::isfinite(best)) h.depth = static_cast<float>(best * dir.dot(cam_z));
  h.box = box;
  return h;
}

// Renders depth (and a box mask) in a camera with pose T_cam_a (A -> camera).
void render(const CameraIntrinsics& K, const Eigen::Matrix4d& T_cam_a, cv::Mat& depth,
            cv::Mat& box) {
  depth.create(K.height, K.width, CV_32FC1);
  box.create(K.height, K.width, CV_8UC1);
  const Eigen::Matrix4d T_a_cam = T_cam_a.inverse();
  const Eigen::Matrix3d R = T_a_cam.topLeftCorner<3, 3>();
  const Eigen::Vector3d o = T_a_cam.topRightCorner<3, 1>();
  const Eigen::Vector3d cam_z = R.col(2);
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d d_cam((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      const Hit h = cast(o, R * d_cam, cam_z);
      depth.at<float>(v, u) = h.depth;
      box.at<std::uint8_t>(v, u) = h.box ? 255 : 0;
    }
}

Eigen::Matrix4d pose_b_a() {
  // B: 12 cm to the right of A (so B sees A's points shifted left), yawed 3 deg, pitched 2 deg.
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(3.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()) *
                             Eigen::AngleAxisd(2.0 * M_PI / 180.0, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = -R * Eigen::Vector3d(0.12, 0.0, 0.0);
  return T;
}

TEST(DepthRegistration, MatchesTheSceneRenderedInTheTargetCamera) {
  const CameraIntrinsics Ka = make_K(640, 480, 570.0);
  const CameraIntrinsics Kb = make_K(640, 480, 525.0);  // wider view: no magnification cracks
  const Eigen::Matrix4d T_b_a = pose_b_a();
  cv::Mat da, boxa, db, boxb;
  render(Ka, Eigen::Matrix4d::Identity(), da, boxa);
  render(Kb, T_b_a, db, boxb);

  DepthRegistration::Params p;
  p.close_cracks = false;
  const DepthRegistration reg(p);
  DepthRegistration::Workspace ws;
  DepthRegistration::Result out;
  reg({da, Ka, Kb, T_b_a}, ws, out);
  ASSERT_EQ(out.depth.size(), cv::Size(640, 480));

  // Where does each B pixel's true 3D point fall in A, and does A see it (not hidden by the box)?
  const Eigen::Matrix4d T_a_b = T_b_a.inverse();
  int agree = 0, seen = 0, box_px = 0, box_ok = 0, hidden = 0, hidden_empty = 0;
  for (int v = 2; v < 478; ++v)
    for (int u = 2; u < 638; ++u) {
      const float zb = db.at<float>(v, u);
      ASSERT_GT(zb, 0.f);
      const Eigen::Vector4d pb(zb * (u - Kb.cx) / Kb.fx, zb * (v - Kb.cy) / Kb.fy, zb, 1.0);
      const Eigen::Vector4d pa = T_a_b * pb;
      const double ua = Ka.fx * pa.x() / pa.z() + Ka.cx, va = Ka.fy * pa.y() / pa.z() + Ka.cy;
      if (ua < 2 || va < 2 || ua > 637 || va > 477) continue;
      const float za =
          da.at<float>(static_cast<int>(std::lround(va)), static_cast<int>(std::lround(ua)));
      const bool visible_in_a = std::abs(za - pa.z()) < 0.02;
      // Skip pixels next to a depth edge in B: there rounding legitimately picks either side.
      cv::Mat win = db(cv::Rect(u - 2, v - 2, 5, 5));
      double mn, mx;
      cv::minMaxLoc(win, &mn, &mx);
      if (mx - mn > 0.1) continue;
      const float r = out.depth.at<float>(v, u);
      if (visible_in_a) {
        ++seen;
        // Rounding to the nearest pixel moves a point by <= 0.5 px; on the slanted wall that is
        // well under 1 cm of depth.
        if (r > 0.f && std::abs(r - zb) < 0.01f) ++agree;
        if (boxb.at<std::uint8_t>(v, u)) {
          ++box_px;
          if (r > 0.f && std::abs(r - zb) < 0.01f) ++box_ok;
        }
      } else {
        ++hidden;
        if (r == 0.f) ++hidden_empty;
      }
    }
  ASSERT_GT(seen, 200000);
  ASSERT_GT(box_px, 20000);
  ASSERT_GT(hidden, 1500);  // the wall strip hidden from A by the box
  // B's grid is coarser than A's (smaller focal length), so every B pixel receives a point.
  EXPECT_GT(static_cast<double>(agree) / seen, 0.995);
  // Wall points behind the box land on the box pixels too: the z-buffer must keep the box.
  EXPECT_GT(static_cast<double>(box_ok) / box_px, 0.995);
  // No depth is invented where B sees a surface A could not.
  EXPECT_GT(static_cast<double>(hidden_empty) / hidden, 0.95);
  EXPECT_EQ(out.filled_px, 0);
  EXPECT_EQ(cv::countNonZero(out.filled), 0);
}

TEST(DepthRegistration, CrackClosingFillsMagnificationCracksAndMarksThem) {
  const CameraIntrinsics Ka = make_K(320, 240, 285.0);
  const CameraIntrinsics Kb = make_K(640, 480, 700.0);  // 2.4x finer sampling: cracks everywhere
  const Eigen::Matrix4d T_b_a = pose_b_a();
  cv::Mat da, boxa, db, boxb;
  render(Ka, Eigen::Matrix4d::Identity(), da, boxa);
  render(Kb, T_b_a, db, boxb);
  (void)boxa;

  DepthRegistration::Params p;
  p.close_cracks = false;
  DepthRegistration::Workspace ws;
  DepthRegistration::Result raw, closed;
  DepthRegistration{p}({da, Ka, Kb, T_b_a}, ws, raw);
  p.close_cracks = true;
  DepthRegistration{p}({da, Ka, Kb, T_b_a}, ws, closed);

  // Interior of the box in B (eroded, away from its silhouette).
  cv::Mat inner;
  cv::erode(boxb, inner, cv::Mat::ones(7, 7, CV_8U));
  const int n = cv::countNonZero(inner);
  ASSERT_GT(n, 10000);
  int raw_valid = 0, closed_ok = 0;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      if (!inner.at<std::uint8_t>(v, u)) continue;
      const float zb = db.at<float>(v, u);
      const float r0 = raw.depth.at<float>(v, u), r1 = closed.depth.at<float>(v, u);
      if (r0 > 0.f && std::abs(r0 - zb) < 0.02f) ++raw_valid;
      if (r1 > 0.f && std::abs(r1 - zb) < 0.02f) ++closed_ok;
    }
  // 2.4x magnification: a single forward-warped point covers ~1/5.8 of the target pixels, so raw
  // cracks are everywhere; one round of 1-px crack closing cannot fill that (it is meant for
  // the ~1-px cracks of similar cameras), but it must add correct depth and mark it.
  EXPECT_LT(static_cast<double>(raw_valid) / n, 0.5);
  EXPECT_GT(closed_ok, raw_valid + n / 10);
  EXPECT_GT(closed.filled_px, 0);
  EXPECT_EQ(cv::countNonZero(closed.filled), closed.filled_px);
  EXPECT_EQ(closed.valid_px, cv::countNonZero(closed.depth));
  // Every pixel marked filled was empty (or a background leak) before, and every unmarked pixel
  // is exactly the raw z-buffer value.
  cv::Mat unmarked_diff;
  cv::absdiff(raw.depth, closed.depth, unmarked_diff);
  unmarked_diff.setTo(0.f, closed.filled);
  EXPECT_EQ(cv::countNonZero(unmarked_diff), 0);
}

// Two threads (Params::num_threads) give exactly one thread's output. Each task projects every
// other row of A into its own z-buffer. B's grid is far coarser than A's (f 250 against 570), so
// points of both tasks land on the same pixels of B and the merge of the two z-buffers decides
// there (checked: > 10 000 such pixels). With B finer (f 700) cracks are everywhere, and crack
// closing runs across the boundary of its two bands.
TEST(DepthRegistration, TwoThreadsGiveOneThreadsOutput) {
  const CameraIntrinsics Ka = make_K(640, 480, 570.0);
  for (const double fb : {250.0, 700.0}) {  // coarser (merge conflicts), finer (cracks everywhere)
    SCOPED_TRACE(fb);
    const CameraIntrinsics Kb = make_K(640, 480, fb);
    const Eigen::Matrix4d T_b_a = pose_b_a();
    cv::Mat da, boxa;
    render(Ka, Eigen::Matrix4d::Identity(), da, boxa);
    DepthRegistration::Params p;
    DepthRegistration::Workspace ws1, ws2;
    DepthRegistration::Result one, two;
    DepthRegistration{p}({da, Ka, Kb, T_b_a}, ws1, one);
    p.num_threads = 2;
    DepthRegistration{p}({da, Ka, Kb, T_b_a}, ws2, two);
    DepthRegistration{p}({da, Ka, Kb, T_b_a}, ws2, two);  // a reused workspace too
    if (fb < 525.0) {
      // How many pixels of B both tasks reach (A's even and odd rows registered alone).
      cv::Mat even = da.clone(), odd = da.clone();
      for (int v = 0; v < da.rows; ++v) (v % 2 ? even : odd).row(v).setTo(0.f);
      DepthRegistration::Result re, ro;
      DepthRegistration{p}({even, Ka, Kb, T_b_a}, ws1, re);
      DepthRegistration{p}({odd, Ka, Kb, T_b_a}, ws1, ro);
      EXPECT_GT(cv::countNonZero((re.depth > 0.f) & (ro.depth > 0.f)), 10000);
    } else {
      EXPECT_GT(one.filled_px, 10000);
    }
    EXPECT_EQ(cv::countNonZero(one.depth != two.depth), 0);
    EXPECT_EQ(cv::countNonZero(one.filled != two.filled), 0);
    EXPECT_EQ(one.valid_px, two.valid_px);
    EXPECT_EQ(one.filled_px, two.filled_px);
    EXPECT_EQ(one.dropped_px, two.dropped_px);
    EXPECT_GT(one.valid_px, 50000);
  }
}

// Crack closing on noisy depth with holes (like passive stereo's: +-5 % noise, 25 % holes, far
// pixels behind near ones), against the rule written out here: a pixel between two agreeing
// neighbours (left/right, up/down, the diagonals; both > 0, within crack_depth_tol of the nearer)
// that are nearer than what it holds (or it holds nothing) takes the nearest such pair's mean.
// Registered onto itself (identity, same intrinsics), the z-buffer is the input, so what changes
// is crack closing alone; the vectorised loop must give the rule's pixels and values exactly.
TEST(DepthRegistration, CrackClosingOnNoisyDepthFollowsItsRuleExactly) {
  const CameraIntrinsics K = make_K(640, 480, 525.0);
  cv::Mat depth(480, 640, CV_32FC1);
  cv::RNG rng(11);
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const double base = u < 320 ? 2.0 : 6.0;  // a near and a far surface
      const double z = base * (1.0 + rng.uniform(-0.05, 0.05));
      depth.at<float>(v, u) = rng.uniform(0.0, 1.0) < 0.25 ? 0.f : static_cast<float>(z);
    }
  DepthRegistration::Params p;
  const Eigen::Matrix4d I = Eigen::Matrix4d::Identity();
  DepthRegistration::Workspace ws;
  DepthRegistration::Result out;
  DepthRegistration{p}({depth, K, K, I}, ws, out);
  const float tol = p.crack_depth_tol;
  auto closes = [tol](float a, float b, float c) {
    if (a <= 0.f || b <= 0.f) return false;
    const float lo = std::min(a, b), hi = std::max(a, b);
    return hi - lo <= tol * lo && (c == 0.f || c > hi * (1.f + tol));
  };
  int want_filled = 0, mismatches = 0;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const float c = depth.at<float>(v, u);
      float want = c;
      if (v > 0 && v < 479 && u > 0 && u < 639) {
        auto at = [&](int dv, int du) { return depth.at<float>(v + dv, u + du); };
        const float pairs[4][2] = {{at(0, -1), at(0, 1)},
                                   {at(-1, 0), at(1, 0)},
                                   {at(-1, -1), at(1, 1)},
                                   {at(-1, 1), at(1, -1)}};
        float best = 0.f;
        for (const auto& pr : pairs)
          if (closes(pr[0], pr[1], c)) {
            const float m = 0.5f * (pr[0] + pr[1]);
            if (best == 0.f || m < best) best = m;
          }
        if (best > 0.f) {
          want = best;
          ++want_filled;
        }
      }
      const bool filled = out.filled.at<std::uint8_t>(v, u) != 0;
      if (out.depth.at<float>(v, u) != want || filled != (want != c)) ++mismatches;
    }
  EXPECT_GT(want_filled, 20000);  // holes between agreeing neighbours, far pixels between near
  EXPECT_EQ(out.filled_px, want_filled);
  EXPECT_EQ(mismatches, 0);
}

TEST(DepthRegistration, SimilarCamerasCloseOnePixelCracks) {
  // Same focal length, B nearer to the scene by 0.25 m: ~10 % magnification leaves isolated
  // 1-px cracks, which crack closing must remove almost entirely.
  const CameraIntrinsics K = make_K(640, 480, 525.0);
  Eigen::Matrix4d T_b_a = Eigen::Matrix4d::Identity();
  T_b_a(2, 3) = -0.25;
  cv::Mat da, boxa, db, boxb;
  render(K, Eigen::Matrix4d::Identity(), da, boxa);
  render(K, T_b_a, db, boxb);
  DepthRegistration::Params p;
  DepthRegistration::Workspace ws;
  DepthRegistration::Result raw, closed;
  p.close_cracks = false;
  DepthRegistration{p}({da, K, K, T_b_a}, ws, raw);
  p.close_cracks = true;
  DepthRegistration{p}({da, K, K, T_b_a}, ws, closed);
  cv::Mat inner;
  cv::erode(boxb, inner, cv::Mat::ones(5, 5, CV_8U));
  const int n = cv::countNonZero(inner);
  ASSERT_GT(n, 10000);
  int raw_holes = 0, closed_holes = 0, closed_bad = 0;
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      if (!inner.at<std::uint8_t>(v, u)) continue;
      if (raw.depth.at<float>(v, u) == 0.f) ++raw_holes;
      const float r = closed.depth.at<float>(v, u);
      if (r == 0.f)
        ++closed_holes;
      else if (std::abs(r - db.at<float>(v, u)) > 0.01f)
        ++closed_bad;
    }
  EXPECT_GT(raw_holes, n / 20) << raw_holes << " of " << n;
  EXPECT_EQ(closed_holes + closed_bad, 0) << closed_holes << " holes, " << closed_bad << " bad";
  EXPECT_LT(closed_holes, n / 500);
  EXPECT_LT(closed_bad, n / 500);
}

TEST(DepthRegistration, DropsPointsBehindTheCameraAndOutsideTheImage) {
  const CameraIntrinsics K = make_K(160, 120, 140.0);
  cv::Mat d(120, 160, CV_32FC1, cv::Scalar(2.0f));
  d.at<float>(0, 0) = std::numeric_limits<float>::quiet_NaN();
  d.at<float>(0, 1) = -1.f;
  // B looks backwards (180 deg about y): every point of A is behind it.
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  DepthRegistration::Workspace ws;
  DepthRegistration::Result out;
  const DepthRegistration reg{DepthRegistration::Params{}};
  reg({d, K, K, T}, ws, out);
  EXPECT_EQ(out.valid_px, 0);
  EXPECT_EQ(out.dropped_px, 160 * 120 - 2);
  // B shifted 10 m sideways: everything projects outside its image.
  Eigen::Matrix4d S = Eigen::Matrix4d::Identity();
  S(0, 3) = 10.0;
  reg({d, K, K, S}, ws, out);
  EXPECT_EQ(out.valid_px, 0);
  EXPECT_EQ(out.dropped_px, 160 * 120 - 2);
  // Identity: the image comes back unchanged (2 invalid pixels stay empty).
  reg({d, K, K, Eigen::Matrix4d::Identity()}, ws, out);
  EXPECT_EQ(out.valid_px, 160 * 120 - 2);
  EXPECT_FLOAT_EQ(out.depth.at<float>(60, 80), 2.0f);
  EXPECT_EQ(out.depth.at<float>(0, 0), 0.f);
}

TEST(DepthRegistration, RejectsBadParamsAndInput) {
  DepthRegistration::Params p;
  p.min_depth_m = -1.f;
  p.crack_depth_tol = 2.f;
  p.num_threads = 0;
  try {
    DepthRegistration r(p);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("DepthRegistration::Params::min_depth_m = -1: must be > 0"), std::string::npos)
        << m;
    EXPECT_NE(m.find("crack_depth_tol = 2"), std::string::npos) << m;
    EXPECT_NE(m.find("DepthRegistration::Params::num_threads = 0: must be 1 or 2"),
              std::string::npos)
        << m;
  }
  const DepthRegistration reg{DepthRegistration::Params{}};
  const CameraIntrinsics K = make_K(160, 120, 140.0);
  cv::Mat wrong(100, 160, CV_32FC1, cv::Scalar(1.f));
  DepthRegistration::Workspace ws;
  DepthRegistration::Result out;
  const Eigen::Matrix4d I = Eigen::Matrix4d::Identity();
  EXPECT_THROW(reg({wrong, K, K, I}, ws, out), InputError);
  cv::Mat u16(120, 160, CV_16UC1, cv::Scalar(1000));
  EXPECT_THROW(reg({u16, K, K, I}, ws, out), InputError);
}

}  // namespace
}  // namespace trav
