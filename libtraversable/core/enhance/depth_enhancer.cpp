#include "traversable/depth_enhancer.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "mat_util.hpp"
#include "parallel.hpp"
#include "problems.hpp"
#include "traversable/errors.hpp"

namespace trav {

namespace {

cv::Mat dist_of(const CameraIntrinsics& K) {
  return (cv::Mat_<double>(1, 5) << K.dist[0], K.dist[1], K.dist[2], K.dist[3], K.dist[4]);
}

std::vector<std::string> check_stereo(const StereoCalibration& s) {
  std::vector<std::string> p;
  auto bad = [&](const std::string& what, double v, const char* rule) {
    std::ostringstream os;
    os << "stereo." << what << " = " << v << ": " << rule;
    p.push_back(os.str());
  };
  if (!s.present) {
    p.push_back("stereo: missing (a stereo or dual mode needs the stereo calibration)");
    return p;
  }
  if (!(s.baseline > 0.0)) bad("baseline", s.baseline, "must be > 0");
  const CameraIntrinsics& K = s.rectified;
  if (!s.has_raw) {
    if (K.width <= 0) bad("width", K.width, "must be > 0");
    if (K.height <= 0) bad("height", K.height, "must be > 0");
    if (!(K.fx > 0.0)) bad("fx", K.fx, "must be > 0");
    if (!(K.fy > 0.0)) bad("fy", K.fy, "must be > 0");
  } else {
    for (const CameraIntrinsics* r : {&s.left_raw, &s.right_raw}) {
      const char* which = r == &s.left_raw ? "left_raw" : "right_raw";
      if (r->width <= 0 || r->height <= 0 || !(r->fx > 0.0) || !(r->fy > 0.0))
        p.push_back(std::string("stereo.") + which + ": needs a positive size and focal lengths");
    }
    if (s.left_raw.width != s.right_raw.width || s.left_raw.height != s.right_raw.height)
      p.push_back("stereo.left_raw/right_raw: the two raw images must have one size");
  }
  return p;
}

DepthRegistration::Params reg_params(const DepthEnhancer::Params& p) {
  DepthRegistration::Params r = p.registration;
  r.num_threads = p.num_threads;
  r.min_depth_m = p.min_depth_m;
  r.max_depth_m = p.max_depth_m;
  return r;
}
DepthDisparityFusion::Params fusion_params(const DepthEnhancer::Params& p) {
  DepthDisparityFusion::Params f;
  f.num_threads = p.num_threads;
  f.min_depth_m = p.min_depth_m;
  f.max_depth_m = p.max_depth_m;
  return f;
}
GuidedDensifier::Params dens_params(const DepthEnhancer::Params& p) {
  GuidedDensifier::Params d = p.densifier;
  d.num_threads = p.num_threads;
  d.min_depth_m = p.min_depth_m;
  d.max_depth_m = p.max_depth_m;
  // With stereo the far range is measured by the matcher; only sensor-only filling needs the guard.
  if (p.mode == DepthEnhancer::Mode::Sensor) d.range_limit_m = p.sensor_max_range_m;
  return d;
}

// Validation happens before the members are built so that the user sees the enhancer's message.
const DepthEnhancer::Params& validated(const DepthEnhancer::Params& p) {
  throw_if_problems("DepthEnhancer", p.validate());
  return p;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// StereoRectifier

namespace {

// A stereo eye that is mostly black or saturated cannot be matched (DepthEnhancer::Params::
// max_clipped_fraction); every 4th pixel of every 4th row is enough to tell.
std::string clipped_eye(const cv::Mat& left, const cv::Mat& right, float max_fraction) {
  if (!(max_fraction < 1.f)) return {};
  for (int eye = 0; eye < 2; ++eye) {
    const cv::Mat& m = eye == 0 ? left : right;
    long dark = 0, bright = 0, n = 0;
    for (int v = 0; v < m.rows; v += 4) {
      const std::uint8_t* row = m.ptr<std::uint8_t>(v);
      for (int u = 0; u < m.cols; u += 4, ++n) {
        dark += row[u] <= 8;
        bright += row[u] >= 247;
      }
    }
    if (n == 0) continue;
    const char* name = eye == 0 ? "left" : "right";
    const double fd = static_cast<double>(dark) / n, fb = static_cast<double>(bright) / n;
    std::ostringstream os;
    os.precision(3);
    if (fd > max_fraction) {
      os << name << " stereo image is black: " << 100.0 * fd
         << " % of pixels <= 8 (covered lens or dead camera)";
      return os.str();
    }
    if (fb > max_fraction) {
      os << name << " stereo image is saturated: " << 100.0 * fb
         << " % of pixels >= 247 (sun in the lens?)";
      return os.str();
    }
  }
  return {};
}

}  // namespace

StereoRectifier::StereoRectifier(const StereoCalibration& s) {
  throw_if_problems("StereoRectifier", check_stereo(s));
  if (!s.has_raw) {
    rectified_ = s.rectified;
    baseline_ = s.baseline;
    input_size_ = cv::Size(s.rectified.width, s.rectified.height);
    return;
  }
  input_size_ = cv::Size(s.left_raw.width, s.left_raw.height);
  const cv::Size out_size = s.rectified.width > 0 && s.rectified.height > 0
                                ? cv::Size(s.rectified.width, s.rectified.height)
                                : input_size_;
  cv::Matx33d R;
  cv::Vec3d t;
  for (int i = 0; i < 3; ++i) {
    t[i] = s.t_right_left[i];
    for (int j = 0; j < 3; ++j) R(i, j) = s.R_right_left(i, j);
  }
  cv::Mat R1, R2, P1, P2, Q;
  const cv::Mat K1(s.left_raw.K()), K2(s.right_raw.K());
  cv::Rect roi1, roi2;
  cv::stereoRectify(K1, dist_of(s.left_raw), K2, dist_of(s.right_raw), input_size_, cv::Mat(R),
                    cv::Mat(t), R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, 0.0, out_size, &roi1,
                    &roi2);
  // A raw calibration that cannot be rectified into a horizontal pair with overlapping views is a
  // configuration error: matching its images would give garbage disparity, never an honest "none".
  std::vector<std::string> problems;
  if (!P1.empty() && !P2.empty() &&
      std::abs(P2.at<double>(1, 3)) > 1e-6 * std::abs(P2.at<double>(0, 0)) &&
      std::abs(P2.at<double>(1, 3)) > std::abs(P2.at<double>(0, 3))) {
    problems.push_back(
        "stereo: the raw pair is vertical (t_right_left mostly along y): only horizontal pairs are "
        "matched");
  }
  const double area = static_cast<double>(out_size.area());
  const double valid = std::min(roi1.area(), roi2.area()) / (area > 0 ? area : 1.0);
  if (!(valid >= 0.25)) {
    std::ostringstream os;
    os.precision(3);
    os << "stereo: rectification leaves " << 100.0 * valid
       << " % of the image valid in both views (R_right_left / t_right_left do not describe "
          "overlapping cameras)";
    problems.push_back(os.str());
  }
  if (!(P1.at<double>(0, 0) > 0.0) || !std::isfinite(P1.at<double>(0, 0)) ||
      !(-P2.at<double>(0, 3) / P2.at<double>(0, 0) > 0.0)) {
    problems.push_back(
        "stereo: rectification gives no positive focal length and baseline (is the right camera on "
        "the right?)");
  }
  throw_if_problems("StereoRectifier", problems);
  // Fixed-point maps (CV_16SC2 + CV_16UC1): the fastest form for cv::remap.
  cv::initUndistortRectifyMap(K1, dist_of(s.left_raw), R1, P1, out_size, CV_16SC2, map_l1_,
                              map_l2_);
  cv::initUndistortRectifyMap(K2, dist_of(s.right_raw), R2, P2, out_size, CV_16SC2, map_r1_,
                              map_r2_);
  R1.copyTo(cv::Mat(R1_));
  rectified_.width = out_size.width;
  rectified_.height = out_size.height;
  rectified_.fx = P1.at<double>(0, 0);
  rectified_.fy = P1.at<double>(1, 1);
  rectified_.cx = P1.at<double>(0, 2);
  rectified_.cy = P1.at<double>(1, 2);
  rectified_.dist = {};
  // P2 = [K | K (-B, 0, 0)^T]: the baseline after rectification.
  baseline_ = -P2.at<double>(0, 3) / P2.at<double>(0, 0);
}

void StereoRectifier::operator()(const cv::Mat& left, const cv::Mat& right, cv::Mat& left_rect,
                                 cv::Mat& right_rect) const {
  if (map_l1_.empty()) {
    left_rect = left;
    right_rect = right;
    return;
  }
  cv::remap(left, left_rect, map_l1_, map_l2_, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(0));
  cv::remap(right, right_rect, map_r1_, map_r2_, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
            cv::Scalar(0));
}

// ---------------------------------------------------------------------------------------------
// DepthEnhancer

const char* to_string(DepthEnhancer::Mode mode) {
  switch (mode) {
    case DepthEnhancer::Mode::Sensor:
      return "sensor";
    case DepthEnhancer::Mode::Stereo:
      return "stereo";
    case DepthEnhancer::Mode::Dual:
      return "dual";
  }
  return "?";
}

DepthEnhancer::Mode depth_enhancer_mode(const std::string& name) {
  if (name == "sensor" || name == "structure") return DepthEnhancer::Mode::Sensor;
  if (name == "stereo") return DepthEnhancer::Mode::Stereo;
  if (name == "dual") return DepthEnhancer::Mode::Dual;
  throw ConfigError("DepthEnhancer mode \"" + name +
                    "\": must be one of sensor, structure, stereo, dual");
}

std::vector<std::string> DepthEnhancer::Params::validate() const {
  constexpr detail::Check check{"DepthEnhancer::Params::"};
  std::vector<std::string> p;
  check(p, min_depth_m > 0.f && min_depth_m <= 10.f, "min_depth_m", min_depth_m, "in (0, 10]");
  // A threshold only (no cost grows with it); 1000 m leaves room for an uncalibrated pair with an
  // assumed f * B, whose depth scale is arbitrary (tests: the PCL car pair).
  check(p, max_depth_m > min_depth_m && max_depth_m <= 1000.f, "max_depth_m", max_depth_m,
        "in (min_depth_m, 1000]");
  check(p, sensor_max_range_m >= 0.f && sensor_max_range_m <= 100.f, "sensor_max_range_m",
        sensor_max_range_m, "in [0, 100]");
  check(p, min_density >= 0.f && min_density <= 1.f, "min_density", min_density, "in [0, 1]");
  check(p, max_clipped_fraction > 0.f && max_clipped_fraction <= 1.f, "max_clipped_fraction",
        max_clipped_fraction, "in (0, 1]");
  check(p, num_threads >= 1 && num_threads <= 2, "num_threads", num_threads, "1 or 2");
  // Nested stages with the range this enhancer gives them.
  if (p.empty()) {
    for (auto& s : reg_params(*this).validate()) p.push_back("registration: " + s);
    for (auto& s : dens_params(*this).validate()) p.push_back("densifier: " + s);
  }
  return p;
}

DepthEnhancer::Params DepthEnhancer::Params::sensor_only() {
  Params p;
  p.mode = Mode::Sensor;
  p.max_depth_m = 10.f;
  return p;
}
DepthEnhancer::Params DepthEnhancer::Params::stereo_only() {
  Params p;
  p.mode = Mode::Stereo;
  p.num_threads = 2;
  return p;
}
DepthEnhancer::Params DepthEnhancer::Params::dual() {
  Params p;
  p.mode = Mode::Dual;
  p.num_threads = 2;
  return p;
}

DepthEnhancer::DepthEnhancer(Params params, const Calibration& calib, const StereoMatcher* matcher)
    : params_(validated(params)),
      matcher_(matcher),
      registration_(reg_params(params_)),
      fusion_(fusion_params(params_)),
      densifier_(dens_params(params_)) {
  init(calib);
}

DepthEnhancer::DepthEnhancer(Params params, const Calibration& calib, StereoKind matcher_kind,
                             const StereoParams& stereo)
    : params_(validated(params)),
      registration_(reg_params(params_)),
      fusion_(fusion_params(params_)),
      densifier_(dens_params(params_)) {
  if (params_.mode != Mode::Sensor) {
    owned_ = make_stereo_matcher(matcher_kind, stereo);
    matcher_ = owned_.get();
  }
  init(calib);
}

DepthEnhancer::~DepthEnhancer() = default;
DepthEnhancer::DepthEnhancer(DepthEnhancer&&) noexcept = default;
DepthEnhancer& DepthEnhancer::operator=(DepthEnhancer&&) noexcept = default;

void DepthEnhancer::init(const Calibration& calib) {
  color_ = calib.color;
  std::vector<std::string> problems;
  if (color_.width <= 0 || color_.height <= 0 || !(color_.fx > 0.0) || !(color_.fy > 0.0))
    problems.push_back("color: needs a positive size and focal lengths");
  if (params_.mode != Mode::Sensor) {
    const std::string mode = to_string(params_.mode);
    for (auto& s : check_stereo(calib.stereo)) problems.push_back(s + " (mode " + mode + ")");
    if (matcher_ == nullptr)
      problems.push_back("mode " + mode + " needs a StereoMatcher, got none");
    throw_if_problems("DepthEnhancer", problems);
    rectifier_ = std::make_unique<StereoRectifier>(calib.stereo);
    const CameraIntrinsics& K = rectifier_->rectified();
    if (matcher_->max_disparity() >= K.width) {
      std::ostringstream os;
      os << "matcher " << matcher_->name() << ": disparity range [" << matcher_->min_disparity()
         << ", " << matcher_->max_disparity() << "] px does not fit the rectified width " << K.width
         << " px";
      problems.push_back(os.str());
    }
    // T_color_left maps the rectified left camera to colour. With raw calibration it is taken to
    // refer to the rectified frame as the calibration file defines it.
    T_color_left_ = calib.stereo.T_color_left;
    identity_registration_ = T_color_left_.isApprox(Eigen::Matrix4d::Identity(), 1e-12) &&
                             K.width == color_.width && K.height == color_.height &&
                             K.fx == color_.fx && K.fy == color_.fy && K.cx == color_.cx &&
                             K.cy == color_.cy;
  }
  throw_if_problems("DepthEnhancer", problems);
}

struct DepthEnhancer::Workspace::Scratch {
  cv::Mat left_rect, right_rect, stereo_depth_left, guide_grey;
  StereoMatcher::Workspace matcher;
  DepthRegistration::Workspace registration;
  DepthRegistration::Result registered;
  DepthDisparityFusion::Result fused;
  GuidedDensifier::Workspace densifier;
  GuidedDensifier::Result densified;
  int n_disp[2] = {0, 0};  // valid disparities per band of rows
};

DepthEnhancer::Workspace::Workspace() = default;
DepthEnhancer::Workspace::~Workspace() = default;
DepthEnhancer::Workspace::Workspace(Workspace&&) noexcept = default;
DepthEnhancer::Workspace& DepthEnhancer::Workspace::operator=(Workspace&&) noexcept = default;

void DepthEnhancer::operator()(const FrameSet& frame, Workspace& wsp, Result& out) const {
  if (!wsp.scratch_) wsp.scratch_ = std::make_unique<Workspace::Scratch>();
  Workspace::Scratch& ws = *wsp.scratch_;
  out.message.clear();
  out.density = Density{};
  out.used_sensor = out.used_stereo = false;
  const cv::Size csize(color_.width, color_.height);
  const double n_px = static_cast<double>(csize.area());
  auto fail = [&](Status s, const std::string& why) {
    out.status = s;
    out.message = why;
    out.depth.create(csize, CV_32FC1);
    detail::zero(out.depth);
    out.source.create(csize, CV_8UC1);
    detail::zero(out.source);
  };
  auto note = [&](const std::string& s) { out.message += (out.message.empty() ? "" : "; ") + s; };

  // Which inputs are usable for this frame.
  const bool has_color = !frame.color.empty();
  if (has_color && (frame.color.type() != CV_8UC3 || frame.color.size() != csize))
    return fail(Status::BadFrame, "colour image is " + detail::mat_str(frame.color) +
                                      ", calibration says " + std::to_string(csize.width) + "x" +
                                      std::to_string(csize.height) + " CV_8UC3");
  bool use_sensor = params_.mode != Mode::Stereo && !frame.depth.empty();
  bool use_stereo =
      params_.mode != Mode::Sensor && !frame.ir_left.empty() && !frame.ir_right.empty();
  if (use_sensor && (frame.depth.type() != CV_32FC1 || frame.depth.size() != csize)) {
    if (params_.mode == Mode::Sensor)
      return fail(Status::BadFrame, "depth image is " + detail::mat_str(frame.depth) +
                                        ", expected the colour size in CV_32FC1");
    note("depth image is " + detail::mat_str(frame.depth) + ", not used");
    use_sensor = false;
  }
  if (use_stereo) {
    const cv::Size in = rectifier_->input_size();
    const cv::Mat &l = frame.ir_left, &r = frame.ir_right;
    std::string why;
    if (l.type() != CV_8UC1 || r.type() != CV_8UC1)
      why = "stereo pair must be CV_8UC1, got left " + detail::mat_str(l) + ", right " +
            detail::mat_str(r);
    else if (l.size() != r.size())
      why =
          "stereo pair sizes differ: left " + detail::mat_str(l) + ", right " + detail::mat_str(r);
    else if (l.size() != in)
      why = "stereo pair is " + detail::mat_str(l) + ", calibration says " +
            std::to_string(in.width) + "x" + std::to_string(in.height);
    else
      why = clipped_eye(l, r, params_.max_clipped_fraction);
    if (!why.empty()) {
      if (params_.mode == Mode::Stereo || !use_sensor) return fail(Status::BadFrame, why);
      note(why + "; stereo not used");
      use_stereo = false;
    }
  }
  if (params_.mode == Mode::Sensor && !use_sensor)
    return fail(Status::BadFrame, "no depth image (sensor mode)");
  if (params_.mode == Mode::Stereo && !use_stereo)
    return fail(Status::BadFrame, "no stereo pair (stereo mode)");
  if (params_.mode == Mode::Dual) {
    if (!use_sensor && !use_stereo)
      return fail(Status::BadFrame, "neither depth nor a stereo pair (dual mode)");
    if (!use_sensor) note("no depth image: stereo only");
    if (!use_stereo) note("no stereo pair: sensor only");
  }

  const cv::Mat none;
  const cv::Mat* stereo_depth = &none;
  const cv::Mat* stereo_filled = &none;
  if (use_stereo) {
    (*rectifier_)(frame.ir_left, frame.ir_right, ws.left_rect, ws.right_rect);
    matcher_->compute(ws.left_rect, ws.right_rect, ws.matcher, out.disparity);
    // z = f B / d (left rectified frame); invalid disparity (< 0) and d -> 0 give no depth.
    const CameraIntrinsics& K = rectifier_->rectified();
    const float fb = static_cast<float>(K.fx * rectifier_->baseline());
    const float dmin = fb / params_.max_depth_m;
    ws.stereo_depth_left.create(out.disparity.size(), CV_32FC1);
    const int rows = out.disparity.rows, half = rows / 2;
    detail::two_tasks(params_.num_threads, [&](int t) {  // two bands of rows, counts per band
      int n = 0;
      for (int v = t == 0 ? 0 : half; v < (t == 0 ? half : rows); ++v) {
        const float* d = out.disparity.ptr<float>(v);
        float* z = ws.stereo_depth_left.ptr<float>(v);
        for (int u = 0; u < out.disparity.cols; ++u) {
          const bool ok = d[u] >= dmin;
          z[u] = ok ? fb / d[u] : 0.f;
          n += ok;
        }
      }
      ws.n_disp[t] = n;
    });
    out.density.stereo_left =
        static_cast<float>(ws.n_disp[0] + ws.n_disp[1]) / static_cast<float>(out.disparity.total());
    if (identity_registration_) {
      stereo_depth = &ws.stereo_depth_left;
    } else {
      const Eigen::Matrix4d T = T_color_left_;
      registration_({ws.stereo_depth_left, K, color_, T}, ws.registration, ws.registered);
      stereo_depth = &ws.registered.depth;
      stereo_filled = &ws.registered.filled;
    }
    out.used_stereo = true;
  }
  const cv::Mat& sensor = use_sensor ? frame.depth : none;
  out.used_sensor = use_sensor;
  fusion_({sensor, *stereo_depth, none, *stereo_filled}, ws.fused);
  out.density.fused = static_cast<float>(ws.fused.valid_px / n_px);
  if (use_stereo) out.density.stereo = static_cast<float>(cv::countNonZero(*stereo_depth) / n_px);
  // Valid sensor depth always wins the fusion, so its count is the sensor's own density.
  if (use_sensor) out.density.sensor = static_cast<float>(ws.fused.sensor_px / n_px);

  // Guide: colour, else the left rectified grey image when it is the colour camera's grid.
  const cv::Mat* guide = nullptr;
  if (has_color)
    guide = &frame.color;
  else if (use_stereo && identity_registration_)
    guide = &ws.left_rect;
  if (params_.densify && guide != nullptr) {
    densifier_({ws.fused.depth, *guide, ws.fused.source}, ws.densifier, ws.densified);
    cv::swap(out.depth, ws.densified.depth);
    cv::swap(out.source, ws.densified.source);
    out.density.in_range = ws.densified.density_in_range;
  } else {
    if (params_.densify) note("no colour guide: not densified");
    ws.fused.depth.copyTo(out.depth);
    ws.fused.source.copyTo(out.source);
    out.density.in_range = out.density.fused;
  }
  const int valid = cv::countNonZero(out.source);
  out.density.final = static_cast<float>(valid / n_px);
  if (out.density.final < params_.min_density) {
    out.status = Status::InsufficientDepth;
    std::ostringstream os;
    os << "depth density " << out.density.final << " below min_density " << params_.min_density;
    note(os.str());
    return;
  }
  out.status = Status::Ok;
}

}  // namespace trav
