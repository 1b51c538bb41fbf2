#include "traversable/rig_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <set>
#include <sstream>

#include "calib_text.hpp"
#include "traversable/errors.hpp"

namespace trav::calibration {

namespace {

using detail::kv;

std::string px(double v) {
  std::ostringstream os;
  os.precision(3);
  os << v << " px";
  return os.str();
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  double m = *mid;
  if (v.size() % 2 == 0) m = (m + *std::max_element(v.begin(), mid)) / 2.0;
  return m;
}

CameraIntrinsics to_intrinsics(const cv::Mat& K, const cv::Mat& D, cv::Size size) {
  CameraIntrinsics c;
  c.width = size.width;
  c.height = size.height;
  c.fx = K.at<double>(0, 0);
  c.fy = K.at<double>(1, 1);
  c.cx = K.at<double>(0, 2);
  c.cy = K.at<double>(1, 2);
  for (int i = 0; i < 5 && i < static_cast<int>(D.total()); ++i)
    c.dist[static_cast<std::size_t>(i)] = D.at<double>(i);
  return c;
}

cv::Mat dist_mat(const CameraIntrinsics& c) {
  return (cv::Mat_<double>(1, 5) << c.dist[0], c.dist[1], c.dist[2], c.dist[3], c.dist[4]);
}

Eigen::Matrix4d rigid(const cv::Matx33d& R, const cv::Vec3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) T(i, j) = R(i, j);
    T(i, 3) = t[i];
  }
  return T;
}

Eigen::Matrix4d inverse_rigid(const Eigen::Matrix4d& T) {
  Eigen::Matrix4d I = Eigen::Matrix4d::Identity();
  I.topLeftCorner<3, 3>() = T.topLeftCorner<3, 3>().transpose();
  I.topRightCorner<3, 1>() = -I.topLeftCorner<3, 3>() * T.topRightCorner<3, 1>();
  return I;
}

struct Solve {
  cv::Mat K, D;
  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat std_intr, per_view;
  double rms = 0.0;
};

Solve solve(const std::vector<std::vector<cv::Point3f>>& obj,
            const std::vector<std::vector<cv::Point2f>>& img, cv::Size size, int flags) {
  Solve s;
  s.K = cv::Mat::eye(3, 3, CV_64F);
  s.D = cv::Mat::zeros(1, 5, CV_64F);
  cv::Mat std_extr;
  // The C++ overload with standard deviations and per-view errors (Python:
  // calibrateCameraExtended).
  s.rms = cv::calibrateCamera(
      obj, img, size, s.K, s.D, s.rvecs, s.tvecs, s.std_intr, std_extr, s.per_view, flags,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
  return s;
}

}  // namespace

std::vector<std::string> MonoCalibrator::Params::validate() const {
  std::vector<std::string> p = board.validate();
  for (std::string& s : p) s = "MonoCalibrator::Params::board: " + s;
  const int unsupported = cv::CALIB_RATIONAL_MODEL | cv::CALIB_THIN_PRISM_MODEL |
                          cv::CALIB_TILTED_MODEL | cv::CALIB_USE_INTRINSIC_GUESS;
  if ((flags & unsupported) != 0) {
    p.push_back(kv("MonoCalibrator::Params::flags", flags) +
                ": rational, thin-prism, tilted models and intrinsic guesses are not supported "
                "(calib.yaml holds k1, k2, p1, p2, k3)");
  }
  if (!(reject_factor >= 1.0))
    p.push_back(kv("MonoCalibrator::Params::reject_factor", reject_factor) + ": must be >= 1");
  if (!(reject_min_px >= 0.0))
    p.push_back(kv("MonoCalibrator::Params::reject_min_px", reject_min_px) + ": must be >= 0");
  if (min_views < 3)
    p.push_back(kv("MonoCalibrator::Params::min_views", min_views) + ": must be >= 3");
  if (!(min_tilt_deg >= 0.0 && min_tilt_deg < 90.0)) {
    p.push_back(kv("MonoCalibrator::Params::min_tilt_deg", min_tilt_deg) + ": must be in [0, 90)");
  }
  if (!(max_rel_focal_std > 0.0)) {
    p.push_back(kv("MonoCalibrator::Params::max_rel_focal_std", max_rel_focal_std) +
                ": must be > 0");
  }
  return p;
}

MonoCalibrator::MonoCalibrator(Params params) : params_(std::move(params)) {
  throw_if_problems("MonoCalibrator", params_.validate());
}

MonoCalibrator::Result MonoCalibrator::operator()(const std::string& camera,
                                                  const std::vector<ViewDetection>& views) const {
  Result r;
  r.camera = camera;
  if (views.empty()) throw InputError("camera " + camera + ": no views");
  const cv::Size size = views.front().image_size;
  for (const ViewDetection& v : views) {
    if (v.image_size != size) {
      std::ostringstream os;
      os << "camera " << camera << ": view " << v.view << " is " << v.image_size.width << "x"
         << v.image_size.height << ", view " << views.front().view << " is " << size.width << "x"
         << size.height << " (one camera, one image size)";
      throw InputError(os.str());
    }
  }
  const std::vector<cv::Point3f> board = params_.board.object_points();
  std::vector<const ViewDetection*> found;
  for (const ViewDetection& v : views) {
    if (v.found && v.corners.size() == board.size()) found.push_back(&v);
  }
  if (found.empty()) {
    std::ostringstream os;
    os << "camera " << camera << ": no " << params_.board.inner_corners.width << "x"
       << params_.board.inner_corners.height << " chessboard found in any of " << views.size()
       << " views (does --board count the inner corners of the board in these images?)";
    throw InputError(os.str());
  }
  if (static_cast<int>(found.size()) < params_.min_views) {
    std::ostringstream os;
    os << "camera " << camera << ": chessboard found in " << found.size() << " of " << views.size()
       << " views, at least " << params_.min_views
       << " are needed (does --board count the inner corners of the board in these images?)";
    throw InputError(os.str());
  }

  const auto run = [&](const std::vector<const ViewDetection*>& use) {
    std::vector<std::vector<cv::Point3f>> obj(use.size(), board);
    std::vector<std::vector<cv::Point2f>> img;
    img.reserve(use.size());
    for (const ViewDetection* v : use) img.push_back(v->corners);
    return solve(obj, img, size, params_.flags);
  };

  Solve first = run(found);
  r.initial_rms_px = first.rms;
  std::vector<double> errs;
  errs.reserve(static_cast<std::size_t>(first.per_view.rows));
  for (int i = 0; i < first.per_view.rows; ++i) errs.push_back(first.per_view.at<double>(i));
  const double med = median(errs);
  const double limit = std::max(params_.reject_factor * med, params_.reject_min_px);
  std::vector<const ViewDetection*> kept;
  for (std::size_t i = 0; i < found.size(); ++i) {
    if (errs[i] > limit) {
      std::ostringstream os;
      os << "reprojection error " << px(errs[i]) << " > " << params_.reject_factor << " x median "
         << px(med) << " (limit " << px(limit) << ")";
      r.rejected.push_back({camera, found[i]->view, os.str()});
      r.per_view_px[found[i]->view] = errs[i];
    } else {
      kept.push_back(found[i]);
    }
  }
  Solve fin = first;
  if (kept.size() != found.size()) {
    if (static_cast<int>(kept.size()) < params_.min_views) {
      std::ostringstream os;
      os << "camera " << camera << ": " << kept.size() << " views left after rejecting "
         << found.size() - kept.size() << " outliers, at least " << params_.min_views
         << " are needed";
      throw InputError(os.str());
    }
    fin = run(kept);
  }
  r.intrinsics = to_intrinsics(fin.K, fin.D, size);
  r.rms_px = fin.rms;
  for (int i = 0; i < 4; ++i)
    r.focal_centre_std[static_cast<std::size_t>(i)] = fin.std_intr.at<double>(i);
  Coverage cov;
  for (std::size_t i = 0; i < kept.size(); ++i) {
    r.used_views.push_back(kept[i]->view);
    r.per_view_px[kept[i]->view] = fin.per_view.at<double>(static_cast<int>(i));
    r.rvecs.emplace_back(fin.rvecs[i]);
    r.tvecs.emplace_back(fin.tvecs[i]);
    cov.add(kept[i]->params);
    cv::Matx33d R;
    cv::Rodrigues(fin.rvecs[i], R);
    const double tilt = std::acos(std::min(1.0, std::abs(R(2, 2)))) * 180.0 / CV_PI;
    r.max_tilt_deg = std::max(r.max_tilt_deg, tilt);
  }
  r.coverage = cov.progress();

  // Fronto-parallel boards leave the focal length and the board distance interchangeable
  // (Zhang 2000, sec. 3.3): the solve "succeeds" with an arbitrary fx. Refuse it.
  // With CALIB_FIX_ASPECT_RATIO only fy is free (fx's deviation is 0): take the larger.
  const double rel_std =
      std::max(r.focal_centre_std[0], r.focal_centre_std[1]) / std::max(1e-9, r.intrinsics.fy);
  if (r.max_tilt_deg < params_.min_tilt_deg || !(rel_std <= params_.max_rel_focal_std) ||
      !(r.intrinsics.fx > 0.0) || !(r.intrinsics.fy > 0.0)) {
    std::ostringstream os;
    os.precision(3);
    os << "camera " << camera << ": degenerate poses: the most tilted board is " << r.max_tilt_deg
       << " deg from fronto-parallel (needs >= " << params_.min_tilt_deg
       << " deg) and fx = " << r.intrinsics.fx << " has a standard deviation of " << 100.0 * rel_std
       << " % (limit " << 100.0 * params_.max_rel_focal_std
       << " %): tilt the board by 20-45 deg in several views";
    throw InputError(os.str());
  }
  return r;
}

PairResult calibrate_pair(const MonoCalibrator::Result& a,
                          const std::vector<ViewDetection>& a_views,
                          const MonoCalibrator::Result& b,
                          const std::vector<ViewDetection>& b_views, const Board& board,
                          int min_views) {
  PairResult p;
  p.a = a.camera;
  p.b = b.camera;
  std::map<std::string, const ViewDetection*> in_b;
  for (const ViewDetection& v : b_views) in_b[v.view] = &v;
  const std::set<std::string> b_used(b.used_views.begin(), b.used_views.end());
  std::vector<std::vector<cv::Point2f>> pa, pb;
  for (const std::string& name : a.used_views) {
    if (b_used.count(name) == 0) continue;
    const ViewDetection* vb = in_b.at(name);
    const auto va = std::find_if(a_views.begin(), a_views.end(),
                                 [&](const ViewDetection& v) { return v.view == name; });
    if (va == a_views.end()) continue;
    p.views.push_back(name);
    pa.push_back(va->corners);
    pb.push_back(vb->corners);
  }
  if (static_cast<int>(p.views.size()) < min_views) {
    std::ostringstream os;
    os << "pair " << a.camera << "-" << b.camera << ": the board is seen (and kept) by both in "
       << p.views.size() << " views, at least " << min_views << " are needed";
    throw InputError(os.str());
  }
  const std::vector<std::vector<cv::Point3f>> obj(p.views.size(), board.object_points());
  cv::Mat Ka(a.intrinsics.K()), Da = dist_mat(a.intrinsics), Kb(b.intrinsics.K()),
                                Db = dist_mat(b.intrinsics);
  cv::Mat R, T, E, F, per_view;
  // The overload with per-view errors (Python: stereoCalibrateExtended).
  p.rms_px = cv::stereoCalibrate(
      obj, pa, pb, Ka, Da, Kb, Db, cv::Size(a.intrinsics.width, a.intrinsics.height), R, T, E, F,
      per_view, cv::CALIB_FIX_INTRINSIC,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
  p.R = cv::Matx33d(R);
  p.t = cv::Vec3d(T);
  for (std::size_t i = 0; i < p.views.size(); ++i) {
    const double ea = per_view.at<double>(static_cast<int>(i), 0);
    const double eb = per_view.at<double>(static_cast<int>(i), 1);
    p.per_view_px[p.views[i]] = std::sqrt((ea * ea + eb * eb) / 2.0);
  }
  // Epipolar error as OpenCV's stereo_calib sample measures it: undistorted points against the
  // epipolar lines of their partners, both ways.
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < p.views.size(); ++i) {
    std::vector<cv::Point2f> ua, ub;
    cv::undistortPoints(pa[i], ua, Ka, Da, cv::noArray(), Ka);
    cv::undistortPoints(pb[i], ub, Kb, Db, cv::noArray(), Kb);
    std::vector<cv::Vec3f> la, lb;
    cv::computeCorrespondEpilines(ua, 1, F, lb);
    cv::computeCorrespondEpilines(ub, 2, F, la);
    for (std::size_t j = 0; j < ua.size(); ++j) {
      sum += std::abs(lb[j][0] * ub[j].x + lb[j][1] * ub[j].y + lb[j][2]) +
             std::abs(la[j][0] * ua[j].x + la[j][1] * ua[j].y + la[j][2]);
      n += 2;
    }
  }
  p.epipolar_px = n > 0 ? sum / static_cast<double>(n) : 0.0;
  return p;
}

std::vector<std::string> RigParams::validate() const {
  std::vector<std::string> p = mono.validate();
  if (!(depth_scale > 0.0 && depth_scale <= 1.0))
    p.push_back(kv("RigParams::depth_scale", depth_scale) + ": must be in (0, 1] m per unit");
  if (!(camera_height > 0.0 && camera_height <= 3.0))
    p.push_back(kv("RigParams::camera_height", camera_height) + ": must be in (0, 3] m");
  for (const std::string& q : imu.validate()) p.push_back("RigParams::imu." + q);
  if (refine_rounds < 0 || refine_rounds > 10)
    p.push_back(kv("RigParams::refine_rounds", refine_rounds) + ": must be in [0, 10]");
  return p;
}

namespace {

// The images of every found view of `v`, or why the camera cannot be refined.
std::string missing_image(const std::string& role, const std::vector<ViewDetection>& v,
                          const RigImages& images) {
  const auto cam = images.find(role);
  if (cam == images.end()) return role + ": no images given";
  for (const ViewDetection& d : v) {
    if (!d.found) continue;
    const auto img = cam->second.find(d.view);
    if (img == cam->second.end()) return role + " view " + d.view + ": no image given";
    if (img->second.size() != d.image_size) {
      return role + " view " + d.view + ": the image's size is not the detection's";
    }
  }
  return "";
}

// Rounds of BoardPlaneRefiner over the views the last solve used (their poses), each followed by
// a new solve (with its own outlier rejection); `r` ends as the last solve.
void refine_camera(const std::string& role, const MonoCalibrator& mono, int rounds,
                   const std::map<std::string, cv::Mat>& images, std::vector<ViewDetection>& v,
                   MonoCalibrator::Result& r, std::vector<double>& rms,
                   BoardPlaneRefiner::Stats& last) {
  BoardPlaneRefiner::Params rp;
  rp.board = mono.params().board;
  const BoardPlaneRefiner refine(rp);
  rms.push_back(r.rms_px);
  for (int round = 0; round < rounds; ++round) {
    last = BoardPlaneRefiner::Stats{};
    for (std::size_t i = 0; i < r.used_views.size(); ++i) {
      const auto d = std::find_if(
          v.begin(), v.end(), [&](const ViewDetection& x) { return x.view == r.used_views[i]; });
      const BoardPlaneRefiner::Stats st =
          refine.refine(images.at(d->view), r.intrinsics, r.rvecs[i], r.tvecs[i], d->corners);
      last.moved += st.moved;
      last.fitted += st.fitted;
      last.fit_rejected += st.fit_rejected;
    }
    r = mono(role, v);
    rms.push_back(r.rms_px);
  }
}

}  // namespace

RigResult calibrate_rig(const std::map<std::string, std::vector<ViewDetection>>& given,
                        const RigParams& params, const RigImages* images) {
  throw_if_problems("calibrate_rig", params.validate());
  for (const auto& [role, v] : given) {
    if (role != "left" && role != "right" && role != "ir" && role != "color") {
      throw ConfigError("calibrate_rig: unknown camera role \"" + role +
                        "\" (left, right, ir, color)");
    }
  }
  if (given.count("left") == 0 || given.count("right") == 0) {
    throw ConfigError("calibrate_rig: the left and the right camera are required");
  }
  RigResult out;
  const MonoCalibrator mono(params.mono);
  // The refinement moves corners: the pairs are solved on the refined ones.
  std::map<std::string, std::vector<ViewDetection>> views = given;
  for (auto& [role, v] : views) {
    for (const ViewDetection& d : v) {
      if (!d.found) out.rejected.push_back({role, d.view, d.reason});
      if (d.found && d.blurred) out.warnings.push_back(role + " view " + d.view + ": " + d.reason);
    }
    MonoCalibrator::Result r = mono(role, v);
    if (images != nullptr && params.refine_rounds > 0) {
      const std::string why = missing_image(role, v, *images);
      if (why.empty()) {
        refine_camera(role, mono, params.refine_rounds, images->at(role), v, r,
                      out.refinement_rms_px[role], out.refinement_stats[role]);
      } else {
        out.warnings.push_back(why + " (its corners are not refined on the board plane)");
      }
    }
    out.rejected.insert(out.rejected.end(), r.rejected.begin(), r.rejected.end());
    out.cameras.emplace(role, std::move(r));
  }
  const MonoCalibrator::Result& L = out.cameras.at("left");
  const MonoCalibrator::Result& Rr = out.cameras.at("right");
  const cv::Size size(L.intrinsics.width, L.intrinsics.height);
  if (Rr.intrinsics.width != size.width || Rr.intrinsics.height != size.height) {
    std::ostringstream os;
    os << "calibrate_rig: left images are " << size.width << "x" << size.height << ", right images "
       << Rr.intrinsics.width << "x" << Rr.intrinsics.height << " (a stereo pair needs one size)";
    throw InputError(os.str());
  }
  const Board& board = params.mono.board;
  out.left_right = calibrate_pair(L, views.at("left"), Rr, views.at("right"), board);

  cv::Mat R1, R2, P1, P2, Q;
  const cv::Mat K1(L.intrinsics.K()), K2(Rr.intrinsics.K());
  cv::stereoRectify(K1, dist_mat(L.intrinsics), K2, dist_mat(Rr.intrinsics), size,
                    cv::Mat(out.left_right.R), cv::Mat(out.left_right.t), R1, R2, P1, P2, Q,
                    cv::CALIB_ZERO_DISPARITY, 0.0, size);

  Calibration& c = out.calib;
  StereoCalibration& s = c.stereo;
  s.present = true;
  s.rectified.width = size.width;
  s.rectified.height = size.height;
  s.rectified.fx = P1.at<double>(0, 0);
  s.rectified.fy = P1.at<double>(1, 1);
  s.rectified.cx = P1.at<double>(0, 2);
  s.rectified.cy = P1.at<double>(1, 2);
  s.baseline = -P2.at<double>(0, 3) / P2.at<double>(0, 0);
  s.has_raw = true;
  s.left_raw = L.intrinsics;
  s.right_raw = Rr.intrinsics;
  for (int i = 0; i < 3; ++i) {
    s.t_right_left[i] = out.left_right.t[i];
    for (int j = 0; j < 3; ++j) s.R_right_left(i, j) = out.left_right.R(i, j);
  }
  // Raw left camera -> rectified left camera: p_rect = R1 p_raw.
  const Eigen::Matrix4d T_rect_raw = rigid(cv::Matx33d(R1), cv::Vec3d(0, 0, 0));

  Eigen::Matrix4d T_color_raw = T_rect_raw;
  if (views.count("color") != 0) {
    out.left_color =
        calibrate_pair(L, views.at("left"), out.cameras.at("color"), views.at("color"), board);
    c.color = out.cameras.at("color").intrinsics;
    T_color_raw = rigid(out.left_color->R, out.left_color->t);
  } else {
    // Sound of Vision: the rectified left image is the colour map.
    c.color = s.rectified;
  }
  s.T_color_left = T_color_raw * inverse_rigid(T_rect_raw);

  c.depth.scale = params.depth_scale;
  if (views.count("ir") != 0) {
    const MonoCalibrator::Result& ir = out.cameras.at("ir");
    out.left_ir = calibrate_pair(L, views.at("left"), ir, views.at("ir"), board);
    out.right_ir = calibrate_pair(Rr, views.at("right"), ir, views.at("ir"), board);
    c.depth.registered_to_color = false;
    c.depth.intrinsics = ir.intrinsics;
    // ir -> left raw -> colour.
    c.depth.T_color_depth = T_color_raw * inverse_rigid(rigid(out.left_ir->R, out.left_ir->t));
    if (ir.intrinsics.has_distortion()) {
      out.warnings.push_back(
          "ir: depth.intrinsics carry lens distortion, which DepthRegistration ignores: the "
          "depth images must be undistorted ones");
    }
  } else {
    c.depth.registered_to_color = true;
    out.warnings.push_back(
        "no ir camera: depth is written as registered_to_color 1; structure and dual mode need "
        "--ir views");
  }
  c.camera_height = params.camera_height;
  if (!params.gravity.empty()) {
    // p_left = R_left_imu p_imu, and the colour camera sees p_color = R_color_left_raw p_left.
    out.imu = align_imu_to_camera(L, params.gravity, params.imu);
    const Eigen::Matrix3d R_color_raw = T_color_raw.topLeftCorner<3, 3>();
    Eigen::Matrix3d R_left_imu;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) R_left_imu(i, j) = out.imu->R_camera_imu(i, j);
    c.R_camera_imu = R_color_raw * R_left_imu;
  }

  const std::vector<std::string> problems = trav::validate(c);
  if (!problems.empty())
    throw_if_problems("calibrate_rig: the solved calibration is invalid", problems);
  return out;
}

}  // namespace trav::calibration
