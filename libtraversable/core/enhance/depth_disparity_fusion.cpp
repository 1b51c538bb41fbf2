#include "traversable/depth_disparity_fusion.hpp"

#include <sstream>

#include "parallel.hpp"
#include "traversable/errors.hpp"

namespace trav {

std::vector<std::string> DepthDisparityFusion::Params::validate() const {
  std::vector<std::string> p;
  auto field = [](const char* name, double v) {
    std::ostringstream os;
    os << "DepthDisparityFusion::Params::" << name << " = " << v << ": ";
    return os.str();
  };
  if (!(min_depth_m > 0.f)) p.push_back(field("min_depth_m", min_depth_m) + "must be > 0");
  if (!(max_depth_m > min_depth_m))
    p.push_back(field("max_depth_m", max_depth_m) + "must be > min_depth_m");
  if (num_threads < 1 || num_threads > 2)
    p.push_back(field("num_threads", num_threads) + "must be 1 or 2");
  return p;
}

DepthDisparityFusion::DepthDisparityFusion(Params params) : params_(params) {
  throw_if_problems("DepthDisparityFusion", params_.validate());
}

namespace {

void check(const cv::Mat& m, int type, cv::Size size, const char* what) {
  if (m.empty()) return;
  if (m.type() != type || m.size() != size) {
    std::ostringstream os;
    os << "DepthDisparityFusion: " << what << " must be "
       << (type == CV_32FC1 ? "CV_32FC1" : "CV_8UC1") << " " << size.width << "x" << size.height
       << ", got type " << m.type() << " " << m.cols << "x" << m.rows;
    throw InputError(os.str());
  }
}

}  // namespace

void DepthDisparityFusion::operator()(const Input& in, Result& out) const {
  if (in.sensor.empty() && in.stereo.empty())
    throw InputError("DepthDisparityFusion: both the sensor and the stereo depth are empty");
  const cv::Size size = in.sensor.empty() ? in.stereo.size() : in.sensor.size();
  check(in.sensor, CV_32FC1, size, "sensor depth");
  check(in.stereo, CV_32FC1, size, "stereo depth");
  check(in.sensor_filled, CV_8UC1, size, "sensor_filled");
  check(in.stereo_filled, CV_8UC1, size, "stereo_filled");
  out.depth.create(size, CV_32FC1);
  out.source.create(size, CV_8UC1);
  const float zmin = params_.min_depth_m, zmax = params_.max_depth_m;
  const auto kSensor = static_cast<std::uint8_t>(DepthSource::Sensor);
  const auto kStereo = static_cast<std::uint8_t>(DepthSource::Stereo);
  const auto kFilled = static_cast<std::uint8_t>(DepthSource::Filled);
  // Per band of rows (Params::num_threads): sensor, stereo and filled counts.
  int counts[2][3] = {{0, 0, 0}, {0, 0, 0}};
  const int half = size.height / 2;
  detail::two_tasks(params_.num_threads, [&](int t) {
    int n_sensor = 0, n_stereo = 0, n_filled = 0;
    for (int v = t == 0 ? 0 : half; v < (t == 0 ? half : size.height); ++v) {
      const float* a = in.sensor.empty() ? nullptr : in.sensor.ptr<float>(v);
      const float* b = in.stereo.empty() ? nullptr : in.stereo.ptr<float>(v);
      const std::uint8_t* fa =
          in.sensor_filled.empty() ? nullptr : in.sensor_filled.ptr<std::uint8_t>(v);
      const std::uint8_t* fb =
          in.stereo_filled.empty() ? nullptr : in.stereo_filled.ptr<std::uint8_t>(v);
      float* d = out.depth.ptr<float>(v);
      std::uint8_t* s = out.source.ptr<std::uint8_t>(v);
      for (int u = 0; u < size.width; ++u) {
        const float za = a ? a[u] : 0.f, zb = b ? b[u] : 0.f;
        // Measured sensor depth first, then measured stereo depth, and only then filled values of
        // either (a filled sensor pixel must not hide a measured stereo one).
        const bool va = za >= zmin && za <= zmax, vb = zb >= zmin && zb <= zmax;  // false for NaN
        const bool ma = va && !(fa && fa[u]), mb = vb && !(fb && fb[u]);
        if (ma) {
          d[u] = za;
          s[u] = kSensor;
          ++n_sensor;
        } else if (mb) {
          d[u] = zb;
          s[u] = kStereo;
          ++n_stereo;
        } else if (va || vb) {
          d[u] = va ? za : zb;
          s[u] = kFilled;
          ++n_filled;
        } else {
          d[u] = 0.f;
          s[u] = 0;
        }
      }
    }
    counts[t][0] = n_sensor;
    counts[t][1] = n_stereo;
    counts[t][2] = n_filled;
  });
  out.sensor_px = counts[0][0] + counts[1][0];
  out.stereo_px = counts[0][1] + counts[1][1];
  out.filled_px = counts[0][2] + counts[1][2];
  out.valid_px = out.sensor_px + out.stereo_px + out.filled_px;
}

}  // namespace trav
