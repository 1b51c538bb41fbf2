/// \file depth_odometry.cpp
/// Four-degree-of-freedom point-to-plane ICP between consecutive world clouds
/// (include/traversable/depth_odometry.hpp; docs/stages/obstacles.md, "Odometry").
#include "traversable/depth_odometry.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "problems.hpp"
#include "traversable/depth_disparity_fusion.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

constexpr detail::Check check{"DepthOdometry::Params::"};
constexpr float kPi = 3.14159265358979323846f;
constexpr float kDegToRad = kPi / 180.f;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
// The nearest camera depth aligned: the sensors' minimum range (closer points are flying pixels).
constexpr float kMinDepthM = 0.3f;
// Neighbours of a sample farther from it than this (+ this share of its depth) are across a depth
// jump: no normal there (an occluding edge has no surface to slide along).
constexpr float kJumpAbsM = 0.05f;
constexpr float kJumpRel = 0.05f;
// Normals within 30 deg of vertical are taken as vertical (sample_grid).
constexpr float kLevelNormalZ = 0.866f;
// m: a Gauss-Newton step shorter than this ends the iterations.
constexpr float kConvergedM = 2e-4f;
// Points this close to the ground level are floor (sample_grid).
constexpr float kFloorBandM = 0.08f;

bool finite3(const cv::Vec3f& p) {
  return std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
}

void check_input(const DepthOdometry::Input& in) {
  if (in.status != Status::Ok) return;  // not read
  const CameraIntrinsics& K = in.K;
  if (in.cloud.type() != CV_32FC3 || in.cloud.cols != K.width || in.cloud.rows != K.height) {
    std::ostringstream os;
    os << "DepthOdometry: cloud is " << in.cloud.cols << "x" << in.cloud.rows << " type "
       << in.cloud.type() << ", expected " << K.width << "x" << K.height << " CV_32FC3";
    throw InputError(os.str());
  }
  if (in.source && (in.source->type() != CV_8UC1 || in.source->size() != in.cloud.size())) {
    std::ostringstream os;
    os << "DepthOdometry: depth source map is " << in.source->cols << "x" << in.source->rows
       << " type " << in.source->type() << ", expected " << K.width << "x" << K.height
       << " CV_8UC1";
    throw InputError(os.str());
  }
}

// Camera depth of a world point of the cloud (its distance along the optical axis).
float camera_depth(const cv::Vec3f& p, const Eigen::Vector3f& axis, float h) {
  return axis.x() * p[0] + axis.y() * p[1] + axis.z() * (p[2] - h);
}

// The frame's samples at `step` (points, NaN where unusable); their normals are computed when a
// pair first needs one (normal_at), the frame after.
void sample_grid(const DepthOdometry::Input& in, int step, float max_range,
                 DepthOdometry::State& st) {
  const cv::Mat& cloud = in.cloud;
  const int cols = (cloud.cols + step - 1) / step, rows = (cloud.rows + step - 1) / step;
  const std::size_t n = static_cast<std::size_t>(cols) * static_cast<std::size_t>(rows);
  std::vector<Eigen::Vector3f>& pts = st.next_points;
  pts.resize(n);
  const Eigen::Vector3f axis = in.R_world_camera.col(2);
  const Eigen::Vector3f none(kNaN, kNaN, kNaN);
  for (int r = 0; r < rows; ++r) {
    const cv::Vec3f* row = cloud.ptr<cv::Vec3f>(r * step);
    const std::uint8_t* src = in.source ? in.source->ptr<std::uint8_t>(r * step) : nullptr;
    for (int c = 0; c < cols; ++c) {
      const cv::Vec3f& p = row[c * step];
      // Filled depth has no geometry of its own; stereo depth is off by centimetres at 2-4 m
      // (sim:hazard_room in stereo mode: 7.6 mm a frame median against 1.8 with the sensor's).
      const bool filled = src && src[c * step] != static_cast<std::uint8_t>(DepthSource::Sensor);
      const float z = camera_depth(p, axis, in.camera_height_m);
      const bool ok = !filled && finite3(p) && z >= kMinDepthM && z <= max_range;
      pts[static_cast<std::size_t>(r * cols + c)] = ok ? Eigen::Vector3f(p[0], p[1], p[2]) : none;
    }
  }
  st.next_cols = cols;
  st.next_rows = rows;
  // The samples this frame aligns: every other one of the grid (sample_step) with a point.
  st.aligned.clear();
  st.aligned.reserve(n);  // once: the count changes from frame to frame
  for (int r = 0; r < rows; r += 2)
    for (int c = 0; c < cols; c += 2) {
      const std::size_t i = static_cast<std::size_t>(r * cols + c);
      if (std::isfinite(pts[i].x())) st.aligned.push_back(static_cast<std::int32_t>(i));
    }
}

// The normal of the previous frame's sample j from the central differences of its grid (NaN at
// depth jumps and borders), computed once per frame on first use (State::normal_done).
const Eigen::Vector3f& normal_at(DepthOdometry::State& st, std::size_t j) {
  Eigen::Vector3f& out = st.normals[j];
  if (st.normal_done[j]) return out;
  st.normal_done[j] = 1;
  out = Eigen::Vector3f(kNaN, kNaN, kNaN);
  const int cols = st.cols, rows = st.rows;
  const int r = static_cast<int>(j) / cols, c = static_cast<int>(j) % cols;
  const std::vector<Eigen::Vector3f>& pts = st.points;
  if (r == 0 || c == 0 || r == rows - 1 || c == cols - 1 || !std::isfinite(pts[j].x())) return out;
  const Eigen::Vector3f& p = pts[j];
  const Eigen::Vector3f& l = pts[j - 1];
  const Eigen::Vector3f& rt = pts[j + 1];
  const Eigen::Vector3f& u = pts[j - static_cast<std::size_t>(cols)];
  const Eigen::Vector3f& d = pts[j + static_cast<std::size_t>(cols)];
  const Eigen::Vector3f axis = st.R_world_camera.col(2);
  const float jump =
      kJumpAbsM + kJumpRel * camera_depth({p.x(), p.y(), p.z()}, axis, st.camera_height_m);
  const float j2 = jump * jump;
  // NaN neighbours fail these comparisons too.
  if (!((l - p).squaredNorm() <= j2 && (rt - p).squaredNorm() <= j2 &&
        (u - p).squaredNorm() <= j2 && (d - p).squaredNorm() <= j2))
    return out;
  const Eigen::Vector3f cr = (rt - l).cross(d - u);
  const float len = cr.norm();
  if (!(len > 0.f)) return out;
  out = cr / len;
  // The floor (within kFloorBandM of the ground level) says nothing about horizontal motion, but
  // the sensor's disparity quantisation terraces it into patches of constant camera depth (2.8 cm
  // steps at 3 m), fixed to the camera: their normals point along the walk and pull the estimate
  // towards moving with the camera (sim:office: forward steps of 3.3 cm estimated at -4 cm). Its
  // normal is taken as exactly vertical, as is any near-level one.
  if (std::fabs(p.z()) <= kFloorBandM || std::fabs(out.z()) >= kLevelNormalZ)
    out = Eigen::Vector3f::UnitZ();
  return out;
}

// Smallest eigenvalue of the horizontal translation's information, t_z marginalised (the Schur
// complement of H's z entry).
float horizontal_information(const Eigen::Matrix3f& H) {
  if (!(H(2, 2) > 1e-9f)) return 0.f;
  const Eigen::Matrix2f S =
      H.block<2, 2>(0, 0) - H.block<2, 1>(0, 2) * H.block<1, 2>(2, 0) / H(2, 2);
  const float tr = S.trace(), det = S.determinant();
  const float disc = std::sqrt(std::max(0.f, 0.25f * tr * tr - det));
  return 0.5f * tr - disc;
}

}  // namespace

std::vector<std::string> DepthOdometry::Params::validate() const {
  std::vector<std::string> pr;
  check(pr, sample_step >= 2 && sample_step <= 16 && sample_step % 2 == 0, "sample_step",
        sample_step, "even, in [2, 16]");
  check(pr, iterations >= 1 && iterations <= 50, "iterations", iterations, "in [1, 50]");
  check(pr, max_range_m > 0.5f && max_range_m <= 20.f, "max_range_m", max_range_m, "in (0.5, 20]");
  check(pr, huber_m > 0.f && huber_m <= 0.2f, "huber_m", huber_m, "in (0, 0.2]");
  check(pr, pair_gate_m > 0.f && pair_gate_m <= 1.f, "pair_gate_m", pair_gate_m, "in (0, 1]");
  check(pr, max_step_m > 0.f && max_step_m <= 2.f, "max_step_m", max_step_m, "in (0, 2]");
  check(pr, min_pairs >= 10 && min_pairs <= 100000, "min_pairs", min_pairs, "in [10, 100000]");
  check(pr, max_horizontal_sigma_m > 0.f && max_horizontal_sigma_m <= 0.1f,
        "max_horizontal_sigma_m", max_horizontal_sigma_m, "in (0, 0.1]");
  check(pr, max_rms_m > 0.f && max_rms_m <= 0.2f, "max_rms_m", max_rms_m, "in (0, 0.2]");
  return pr;
}

DepthOdometry::DepthOdometry(Params params) : params_(params) {
  throw_if_problems("DepthOdometry", params_.validate());
}

void DepthOdometry::operator()(const Input& in, State& st, Result& out) const {
  const Params& P = params_;
  check_input(in);
  out = Result{};
  if (!P.enabled) {
    out.why = "off";
    st.reset();
    return;
  }
  if (in.status != Status::Ok) {
    out.status = in.status;
    out.why = "frame not usable";
    st.reset();
    return;
  }
  if (!in.heading_known) {
    out.status = Status::BadImu;
    out.why = "no heading change (no gyro)";
    st.reset();
    return;
  }
  const int pstep = P.sample_step / 2;
  sample_grid(in, pstep, P.max_range_m, st);
  auto finish = [&](const char* why) {
    out.why = why;
    out.known = why[0] == '\0';
    out.status = out.known ? Status::Ok : Status::InsufficientDepth;
    if (out.known) st.last_t = out.translation_m;
    std::swap(st.points, st.next_points);
    st.normals.resize(st.points.size());
    st.normal_done.assign(st.points.size(), std::uint8_t{0});
    st.cols = st.next_cols;
    st.rows = st.next_rows;
    st.step = pstep;
    st.R_world_camera = in.R_world_camera;
    st.camera_height_m = in.camera_height_m;
    st.valid = true;
  };
  if (!st.valid || st.step != pstep || st.cols != st.next_cols || st.rows != st.next_rows) {
    st.last_t.setZero();
    finish("no previous frame");
    return;
  }
  // Unknowns t = (t_x, t_y, t_z), seeded with the last step (constant velocity). The heading
  // change is the gyro's (Pipeline: the world frame's turn over the frame, good to ~0.04 deg):
  // refining it too let it trade against the lateral step where few surfaces face sideways
  // (sim:office, 60 frames: heading off by up to 1 deg, lateral steps of 9 cm a frame).
  Eigen::Vector3f t = st.last_t;
  const float psi = in.yaw_change_deg * kDegToRad;
  const float c = std::cos(psi), s = std::sin(psi);
  const Eigen::Matrix3f Rpt = st.R_world_camera.transpose();
  const Eigen::Vector3f cam_offset = Rpt * Eigen::Vector3f(0.f, 0.f, st.camera_height_m);
  const CameraIntrinsics& K = in.K;
  const float fx = static_cast<float>(K.fx), fy = static_cast<float>(K.fy);
  const float cx = static_cast<float>(K.cx), cy = static_cast<float>(K.cy);
  const float inv_ps = 1.f / static_cast<float>(pstep);
  const float gate2 = P.pair_gate_m * P.pair_gate_m;
  const int cols = st.cols, rows = st.rows;
  Eigen::Matrix3f H = Eigen::Matrix3f::Zero();
  int pairs = 0;
  double sse = 0.0;
  for (int it = 0; it < P.iterations; ++it) {
    H.setZero();
    Eigen::Vector3f g = Eigen::Vector3f::Zero();
    pairs = 0;
    sse = 0.0;
    for (const std::int32_t i : st.aligned) {
      const Eigen::Vector3f& p = st.next_points[static_cast<std::size_t>(i)];
      const Eigen::Vector3f v = p + t;
      const Eigen::Vector3f q(c * v.x() + s * v.y(), -s * v.x() + c * v.y(), v.z());
      const Eigen::Vector3f cam = Rpt * q - cam_offset;
      if (!(cam.z() > kMinDepthM)) continue;
      const float u = (fx * cam.x() / cam.z() + cx) * inv_ps;
      const float w = (fy * cam.y() / cam.z() + cy) * inv_ps;
      if (!(u > -0.5f && w > -0.5f)) continue;
      const int gu = static_cast<int>(u + 0.5f), gv = static_cast<int>(w + 0.5f);
      if (gu >= cols || gv >= rows) continue;
      const std::size_t j = static_cast<std::size_t>(gv * cols + gu);
      const Eigen::Vector3f& n = normal_at(st, j);
      if (!std::isfinite(n.x())) continue;
      const Eigen::Vector3f d = q - st.points[j];
      if (!(d.squaredNorm() <= gate2)) continue;
      const float e = n.dot(d);
      // d e / d t = n^T Rz(-psi).
      const Eigen::Vector3f J(n.x() * c - n.y() * s, n.x() * s + n.y() * c, n.z());
      const float ae = std::fabs(e);
      const float wt = ae <= P.huber_m ? 1.f : P.huber_m / ae;
      H.noalias() += wt * J * J.transpose();
      g.noalias() += wt * e * J;
      ++pairs;
      sse += static_cast<double>(e) * static_cast<double>(e);
    }
    if (pairs < P.min_pairs) break;
    const Eigen::Vector3f dx = H.ldlt().solve(-g);
    if (!dx.allFinite()) {
      pairs = 0;
      break;
    }
    t += dx;
    if (dx.norm() < kConvergedM) break;
  }
  out.yaw_change_deg = in.yaw_change_deg;
  out.translation_m = t;
  out.pairs = pairs;
  out.rms_m = pairs > 0 ? static_cast<float>(std::sqrt(sse / pairs)) : 0.f;
  const float info = horizontal_information(H);
  out.horizontal_sigma_m =
      info > 0.f ? out.rms_m / std::sqrt(info) : std::numeric_limits<float>::infinity();
  if (pairs < P.min_pairs) return finish("too few pairs");
  if (!t.allFinite() || out.translation_m.norm() > P.max_step_m)
    return finish("a step longer than a walker's");
  if (out.rms_m > P.max_rms_m) return finish("the clouds do not align");
  if (!(out.horizontal_sigma_m <= P.max_horizontal_sigma_m))
    return finish("the horizontal motion is not fixed by what is in view");
  finish("");
}

}  // namespace trav
