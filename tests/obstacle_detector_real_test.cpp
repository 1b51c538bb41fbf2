// ObstacleDetector on real Kinect depth: PCL's five_people.pcd (a corridor with five people
// standing in it, camera ~1.27 m above the floor). Labelled by hand from the cloud: every person is
// a body obstacle 1.5-5 m away, and nothing is reported between the camera and the nearest person.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "traversable/attitude_estimator.hpp"
#include "traversable/encodable_space.hpp"
#include "traversable/ground_ransac.hpp"
#include "traversable/obstacle_detector.hpp"
#include "traversable/pcl_interop.hpp"
#include "traversable/world_frame_transformer.hpp"

namespace trav {
namespace {

TEST(ObstacleDetectorReal, FivePeopleAreBodyObstacles) {
  cv::Mat cam;
  load_pcd(std::string(TRAV_DATA_DIR) + "/pcd_pcl_test/five_people.pcd", cam);
  CameraIntrinsics K;  // recovered exactly from the cloud (data README)
  K.width = 640;
  K.height = 480;
  K.fx = K.fy = 525.0;
  K.cx = 319.5;
  K.cy = 239.5;
  cv::Mat depth(480, 640, CV_32FC1);
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const float z = cam.at<cv::Vec3f>(v, u)[2];
      depth.at<float>(v, u) = std::isfinite(z) ? z : 0.f;
    }
  // The floor plane of PCL's people test gives the attitude (what the IMU would).
  const Eigen::Vector4d gt(-0.0103586, 0.997011, 0.0765573, -1.26614);
  const Eigen::Vector3f up = -(gt.head<3>().normalized()).cast<float>();
  const Eigen::Matrix3f R = AttitudeEstimator::from_up_in_camera(up);
  const float h = 1.27f;
  WorldFrameTransformer::Params tp;
  tp.max_depth_m = 8.f;
  const WorldFrameTransformer wft(tp);
  WorldFrameTransformer::Result world;
  wft({depth, K, R, h}, world);
  const GroundRansac ransac(GroundRansac::indoor());
  GroundRansac::Workspace rws;
  GroundRansac::Result g;
  ransac({world.cloud, nullptr}, rws, g);
  ASSERT_EQ(g.status, Status::Ok);
  const EncodableLimits L = EncodableSpace()(K, {0.5, 4.5}, R, h);  // Kinect v1 range
  ASSERT_TRUE(L.known);

  const ObstacleDetector det({});
  ObstacleDetector::Workspace ws;
  ObstacleDetector::State st;
  ObstacleDetector::Result r;
  ObstacleDetector::Input in{world.cloud, nullptr, &g.plane, L, K, R};
  in.camera_height_m = h;
  det(in, ws, st, r);
  ASSERT_EQ(r.status, Status::Ok);
  int people = 0;
  float nearest = 1e9f;
  for (const Obstacle& o : r.obstacles) {
    if (o.kind != HazardKind::Body) continue;
    nearest = std::min(nearest, o.distance_m);
    // A standing person: from the body band's bottom to above the camera (the band stops at h +
    // 0.3).
    if (o.bottom_m < 0.3f && o.top_m > 1.2f && o.distance_m > 1.f && o.distance_m < 5.f &&
        o.width_m > 0.2f && o.width_m < 2.5f)
      ++people;
  }
  RecordProperty("people_like_obstacles", people);
  EXPECT_GE(people, 3) << "five people stand in the corridor (some side by side may merge)";
  EXPECT_GT(nearest, 1.0f) << "nothing stands between the camera and the first person";
  int with_body = 0;
  for (int i = 0; i < r.scan.bins(); ++i) with_body += r.scan.body[i] < 5.f;
  EXPECT_GE(with_body, 8) << "people and corridor walls fill many bins";
}

}  // namespace
}  // namespace trav
