// align_imu_to_camera: the IMU-to-camera rotation from accelerometer readings at rest in several
// poses of a board fixed in the world (rig_calibration.hpp states the model).
//
// Steps: (1) pair each reading with its view's board rotation R_i; (2) a global search over world
// up u in the board frame (a Fibonacci sphere of 4000 directions, ~3 deg apart), each with the
// closed-form best rotation for it (Kabsch / Wahba by SVD); (3) least-squares refinement of the
// rotation and u together from the best direction (cv::LMSolver); (4) observability: the same
// refinement from the best direction more than 20 deg away must come back to the first solution or
// fit clearly worse, else a second rotation explains the readings as well and none is written.
// The search and the model are hand-written: OpenCV and Eigen solve Wahba's problem for known
// vector pairs, not with one unknown direction shared by all pairs; the refinement is OpenCV's
// LMSolver.

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/calib3d.hpp>
#include <sstream>

#include "calib_text.hpp"
#include "traversable/errors.hpp"
#include "traversable/rig_calibration.hpp"

namespace trav::calibration {
namespace {

constexpr double kG = 9.80665;
constexpr double kDeg = 180.0 / CV_PI;

struct Pair {
  std::string view;
  cv::Matx33d R_board;  // board -> camera
  cv::Vec3d a;          // unit, IMU frame
};

// The rotation R minimising sum |R a_i - R_i u|^2 (Kabsch).
cv::Matx33d best_rotation(const std::vector<Pair>& pairs, const cv::Vec3d& u) {
  cv::Matx33d H = cv::Matx33d::zeros();
  for (const Pair& p : pairs) H += p.a * (p.R_board * u).t();
  cv::Matx33d U, Vt;
  cv::Matx31d S;
  cv::SVD::compute(H, S, U, Vt);
  const cv::Matx33d V = Vt.t();
  const double d = cv::determinant(V * U.t()) < 0.0 ? -1.0 : 1.0;
  return V * cv::Matx33d(1, 0, 0, 0, 1, 0, 0, 0, d) * U.t();
}

double angle_deg(const cv::Vec3d& x, const cv::Vec3d& y) {
  return std::acos(std::clamp(x.dot(y) / (cv::norm(x) * cv::norm(y)), -1.0, 1.0)) * kDeg;
}

struct Fit {
  cv::Matx33d R = cv::Matx33d::eye();
  cv::Vec3d u;
  double rms_deg = 0.0, max_deg = 0.0;
};

Fit evaluate(const std::vector<Pair>& pairs, const cv::Vec3d& u, const cv::Matx33d& R) {
  Fit f;
  f.R = R;
  f.u = u;
  double sum = 0.0;
  for (const Pair& p : pairs) {
    const double e = angle_deg(R * p.a, p.R_board * u);
    sum += e * e;
    f.max_deg = std::max(f.max_deg, e);
  }
  f.rms_deg = std::sqrt(sum / static_cast<double>(pairs.size()));
  return f;
}

// Levenberg-Marquardt (cv::LMSolver) over the rotation (Rodrigues vector) and u (two tangent
// steps from the start direction), residuals R a_i - R_i u: the joint least-squares solution.
class AlignmentCost : public cv::LMSolver::Callback {
 public:
  AlignmentCost(const std::vector<Pair>& pairs, const cv::Vec3d& u0) : pairs_(pairs), u0_(u0) {
    const cv::Vec3d helper = std::abs(u0[0]) < 0.9 ? cv::Vec3d(1, 0, 0) : cv::Vec3d(0, 1, 0);
    e1_ = cv::normalize(u0.cross(helper));
    e2_ = u0.cross(e1_);
  }
  cv::Vec3d direction(const double* p) const {
    return cv::normalize(u0_ + p[3] * e1_ + p[4] * e2_);
  }
  static cv::Matx33d rotation(const double* p) {
    cv::Matx33d R;
    cv::Rodrigues(cv::Vec3d(p[0], p[1], p[2]), R);
    return R;
  }
  void residuals(const double* p, double* r) const {
    const cv::Matx33d R = rotation(p);
    const cv::Vec3d u = direction(p);
    for (std::size_t i = 0; i < pairs_.size(); ++i) {
      const cv::Vec3d e = R * pairs_[i].a - pairs_[i].R_board * u;
      for (int k = 0; k < 3; ++k) r[3 * i + static_cast<std::size_t>(k)] = e[k];
    }
  }
  bool compute(cv::InputArray param, cv::OutputArray err, cv::OutputArray J) const override {
    const cv::Mat p = param.getMat();
    const int m = static_cast<int>(3 * pairs_.size());
    err.create(m, 1, CV_64F);
    cv::Mat e = err.getMat();
    residuals(p.ptr<double>(), e.ptr<double>());
    if (J.needed()) {
      J.create(m, 5, CV_64F);
      cv::Mat Jm = J.getMat();
      std::vector<double> plus(static_cast<std::size_t>(m)), minus(static_cast<std::size_t>(m));
      for (int j = 0; j < 5; ++j) {
        double q[5];
        for (int k = 0; k < 5; ++k) q[k] = p.at<double>(k);
        const double h = 1e-7;
        q[j] += h;
        residuals(q, plus.data());
        q[j] -= 2 * h;
        residuals(q, minus.data());
        for (int i = 0; i < m; ++i)
          Jm.at<double>(i, j) =
              (plus[static_cast<std::size_t>(i)] - minus[static_cast<std::size_t>(i)]) / (2 * h);
      }
    }
    return true;
  }

 private:
  const std::vector<Pair>& pairs_;
  cv::Vec3d u0_, e1_, e2_;
};

Fit refine(const std::vector<Pair>& pairs, const cv::Vec3d& u0) {
  const cv::Matx33d R0 = best_rotation(pairs, u0);
  cv::Vec3d rv;
  cv::Rodrigues(R0, rv);
  cv::Mat p = (cv::Mat_<double>(5, 1) << rv[0], rv[1], rv[2], 0.0, 0.0);
  const cv::Ptr<AlignmentCost> cost = cv::makePtr<AlignmentCost>(pairs, u0);
  cv::LMSolver::create(cost, 200, 1e-15)->run(p);
  const cv::Vec3d u = cost->direction(p.ptr<double>());
  return evaluate(pairs, u, AlignmentCost::rotation(p.ptr<double>()));
}

}  // namespace

std::vector<std::string> ImuAlignmentParams::validate() const {
  std::vector<std::string> p;
  if (min_views < 3) p.push_back(detail::kv("min_views", min_views) + ": must be >= 3");
  if (!(min_spread_deg > 0.0 && min_spread_deg <= 90.0))
    p.push_back(detail::kv("min_spread_deg", min_spread_deg) + ": must be in (0, 90]");
  if (!(max_residual_deg > 0.0 && max_residual_deg <= 20.0))
    p.push_back(detail::kv("max_residual_deg", max_residual_deg) + ": must be in (0, 20]");
  if (!(accel_tolerance > 0.0 && accel_tolerance < 1.0))
    p.push_back(detail::kv("accel_tolerance", accel_tolerance) + ": must be in (0, 1)");
  return p;
}

ImuAlignment align_imu_to_camera(const MonoCalibrator::Result& camera,
                                 const std::vector<GravityReading>& readings,
                                 const ImuAlignmentParams& params) {
  throw_if_problems("align_imu_to_camera", params.validate());
  const std::string who = "IMU-to-camera rotation (" + camera.camera + " camera)";
  // (1) Readings paired with the views the camera's solve kept.
  std::map<std::string, std::size_t> pose_of;
  for (std::size_t i = 0; i < camera.used_views.size() && i < camera.rvecs.size(); ++i)
    pose_of[camera.used_views[i]] = i;
  std::vector<Pair> pairs;
  std::map<std::string, int> seen;
  for (const GravityReading& r : readings) {
    if (++seen[r.view] > 1) throw InputError(who + ": view " + r.view + " has two readings");
    const double g = cv::norm(r.accel);
    if (!std::isfinite(g)) throw InputError(who + ": view " + r.view + ": reading is not finite");
    if (std::abs(g / kG - 1.0) > params.accel_tolerance) {
      std::ostringstream os;
      os << who << ": view " << r.view << ": |a| = " << g << " m/s^2 is not 1 g within "
         << params.accel_tolerance * 100 << " % (the rig was not at rest)";
      throw InputError(os.str());
    }
    const auto it = pose_of.find(r.view);
    if (it == pose_of.end()) continue;  // no board pose for it (not found or rejected)
    Pair p;
    p.view = r.view;
    cv::Rodrigues(camera.rvecs[it->second], p.R_board);
    p.a = r.accel / g;
    pairs.push_back(p);
  }
  if (pairs.size() < static_cast<std::size_t>(params.min_views)) {
    throw InputError(who + ": " + std::to_string(pairs.size()) +
                     " views have both a board pose and a reading, at least " +
                     std::to_string(params.min_views) + " are needed");
  }
  // (2) Global search over u.
  constexpr int kDirections = 4000;
  const double golden = CV_PI * (3.0 - std::sqrt(5.0));
  std::vector<cv::Vec3d> dirs(kDirections);
  std::vector<double> cost(kDirections);
  for (int k = 0; k < kDirections; ++k) {
    const double z = 1.0 - 2.0 * (k + 0.5) / kDirections;
    const double r = std::sqrt(1.0 - z * z);
    dirs[k] = cv::Vec3d(r * std::cos(golden * k), r * std::sin(golden * k), z);
    cost[k] = evaluate(pairs, dirs[k], best_rotation(pairs, dirs[k])).rms_deg;
  }
  const int best = static_cast<int>(std::min_element(cost.begin(), cost.end()) - cost.begin());
  // (3) Refinement.
  const Fit fit = refine(pairs, dirs[best]);
  // (4) Observability.
  int second = -1;
  for (int k = 0; k < kDirections; ++k) {
    if (angle_deg(dirs[k], fit.u) > 20.0 && (second < 0 || cost[k] < cost[second])) second = k;
  }
  const Fit other = refine(pairs, dirs[second]);
  ImuAlignment out;
  out.R_camera_imu = fit.R;
  out.up_in_board = fit.u;
  for (const Pair& p : pairs) out.views.push_back(p.view);
  out.residual_rms_deg = fit.rms_deg;
  out.residual_max_deg = fit.max_deg;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    for (std::size_t j = i + 1; j < pairs.size(); ++j) {
      out.spread_deg =
          std::max(out.spread_deg, angle_deg(pairs[i].R_board * fit.u, pairs[j].R_board * fit.u));
    }
  }
  std::ostringstream os;
  os.precision(3);
  if (out.spread_deg < params.min_spread_deg) {
    os << who << ": not observable: the views' up directions span only " << out.spread_deg
       << " deg (at least " << params.min_spread_deg
       << "): tilt the rig forward, back and sideways, not only turn it";
    throw InputError(os.str());
  }
  if (angle_deg(other.u, fit.u) > 5.0 && other.rms_deg < fit.rms_deg + 0.5) {
    os << who << ": not observable: a second rotation " << angle_deg(other.u, fit.u)
       << " deg away fits as well (RMS " << other.rms_deg << " vs " << fit.rms_deg
       << " deg): add poses that tilt the rig about other axes";
    throw InputError(os.str());
  }
  if (fit.rms_deg > params.max_residual_deg) {
    os << who << ": residual RMS " << fit.rms_deg << " deg is above " << params.max_residual_deg
       << " deg: the board or the rig moved, or the readings were not at rest";
    throw InputError(os.str());
  }
  return out;
}

}  // namespace trav::calibration
