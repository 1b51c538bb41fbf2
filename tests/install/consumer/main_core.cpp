#include <cstdio>

#include <traversable/traversable.hpp>

int main() {
  // A level floor 1.5 m below a camera pitched 30 degrees down: the consumer must find it.
  const trav::Calibration calib = trav::calibration_preset("sim");
  const Eigen::Matrix3f R = trav::AttitudeEstimator::from_pitch_roll(30.f, 0.f);
  cv::Mat depth(calib.color.height, calib.color.width, CV_32FC1, cv::Scalar(0.f));
  const Eigen::Vector3f up_c = R.transpose() * Eigen::Vector3f::UnitZ();
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const Eigen::Vector3f ray((u - calib.color.cx) / calib.color.fx,
                                (v - calib.color.cy) / calib.color.fy, 1.f);
      const float down = -up_c.dot(ray);
      if (down > 1e-3f) depth.at<float>(v, u) = static_cast<float>(calib.camera_height) / down;
    }
  }
  trav::WorldFrameTransformer transform({});
  trav::WorldFrameTransformer::Result world;
  transform({depth, calib.color, R, static_cast<float>(calib.camera_height)}, world);
  trav::GroundRansac ransac(trav::GroundRansac::indoor());
  trav::GroundRansac::Workspace ws;
  trav::GroundRansac::Result ground;
  ransac({world.cloud, nullptr}, ws, ground);
  std::printf("status %s inclination %.3f deg d %.4f\n", trav::to_string(ground.status),
              ground.plane.inclination_deg(), ground.plane.d);
  const bool ok = ground.status == trav::Status::Ok && ground.plane.inclination_deg() < 0.5f &&
                  std::abs(ground.plane.d) < 0.01f;
  std::printf("%s\n", ok ? "consumer ok" : "consumer FAILED");
  return ok ? 0 : 1;
}
