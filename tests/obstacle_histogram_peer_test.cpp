// Issue 10 §2: "histogram segmentation (depth-map histogram per image column band, or a polar
// occupancy histogram in the world frame -- measure which is better and say so)". ObstacleDetector
// builds the polar one (world bearing x distance cells). This test builds the other, Sound of
// Vision's depth-map histogram per image column band, as a peer on the same frames, the same
// ground plane and the same world cloud, and scores both against the simulator's ground-truth scan
// (score_scan) on the hazard scenes. Only the body figures are compared: the peer has no overhang
// or drop-off rule of its own.
//
// The peer, per frame: each image column u belongs to the scan bin of its column angle
// atan((u - cx) / fx) (the band); every second pixel with a world point counts towards its band's
// measurements, and, when it stands in a height band above the ground plane, goes into its band's
// histogram of horizontal distance (0.1 m cells). A band with >= 30 measurements is known, and its
// body distance is the nearest point of the nearest cell holding >= 8 points (a single noisy point
// is not an obstacle); a band with fewer is unknown. A column band has no place for an object's
// bottom and top, so the height band decides alone what is a body: 0.10-1.20 m (what the body meets
// below an overhang) or 0.10-2.00 m (everything up to head height); both are measured.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "traversable/evaluation.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/simulator.hpp"

namespace trav {
namespace {

constexpr float kCellM = 0.1f;
constexpr int kCells = 100;  // 10 m
constexpr int kMinCellPoints = 8;
constexpr int kMinBandPoints = 30;
constexpr float kBodyLowM = 0.10f;
constexpr float kBodyHighM[] = {1.20f, 2.00f};

// The column-band histogram scan (the peer), in the layout of `like`.
void column_band_scan(const Pipeline::FrameResult& r, const CameraIntrinsics& K,
                      const VirtualScan& like, float body_high_m, VirtualScan& out) {
  out.reset(like.bins(), like.from_deg, like.bin_deg);
  if (r.status != Status::Ok || !r.has_plane || r.cloud == nullptr) return;
  const cv::Mat& cloud = *r.cloud;
  const int bins = like.bins();
  std::vector<std::array<int, kCells>> count(static_cast<std::size_t>(bins));
  std::vector<std::array<float, kCells>> nearest(static_cast<std::size_t>(bins));
  std::vector<int> measured(static_cast<std::size_t>(bins), 0);
  for (auto& c : count) c.fill(0);
  for (auto& n : nearest) n.fill(VirtualScan::kNone);
  std::vector<int> band(static_cast<std::size_t>(cloud.cols));
  for (int u = 0; u < cloud.cols; ++u) {
    const double deg = std::atan((u - K.cx) / K.fx) * 180.0 / M_PI;
    band[static_cast<std::size_t>(u)] = out.bin_of(static_cast<float>(deg));
  }
  for (int v = 0; v < cloud.rows; v += 2) {
    const auto* row = cloud.ptr<cv::Vec3f>(v);
    for (int u = 0; u < cloud.cols; u += 2) {
      const int b = band[static_cast<std::size_t>(u)];
      const cv::Vec3f& p = row[u];
      if (b < 0 || !std::isfinite(p[0])) continue;
      const auto ub = static_cast<std::size_t>(b);
      ++measured[ub];
      const float h = r.plane.height_of(Eigen::Vector3f(p[0], p[1], p[2]));
      if (!(h > kBodyLowM && h <= body_high_m)) continue;
      const float d = std::hypot(p[0], p[1]);
      const int cell = static_cast<int>(d / kCellM);
      if (cell < 0 || cell >= kCells) continue;
      ++count[ub][static_cast<std::size_t>(cell)];
      nearest[ub][static_cast<std::size_t>(cell)] =
          std::min(nearest[ub][static_cast<std::size_t>(cell)], d);
    }
  }
  for (int b = 0; b < bins; ++b) {
    const auto ub = static_cast<std::size_t>(b);
    if (measured[ub] < kMinBandPoints) continue;
    out.unknown[ub] = 0;
    for (int c = 0; c < kCells; ++c) {
      if (count[ub][static_cast<std::size_t>(c)] >= kMinCellPoints) {
        out.body[ub] = nearest[ub][static_cast<std::size_t>(c)];
        break;
      }
    }
  }
}

struct Pair {
  ScanScore polar, band[2];  // band[k]: the column-band peer with kBodyHighM[k]
};

Pair run_both(const std::string& scene, const std::string& mode, int frames, std::uint64_t seed) {
  SimOptions o;
  o.frames = frames;
  o.seed = seed;
  o.render_stereo = mode != "structure";
  SimSource src(scene, o);
  // The parameters pipeline_hazards_test uses for the scene (the street: outdoor).
  Pipeline::Params p =
      scene == "hazard_street" ? Pipeline::Params::outdoor() : Pipeline::Params::indoor();
  p.set_mode(mode);
  Pipeline pipeline(src.calibration(), p);
  Pair s;
  VirtualScan peer;
  FrameSet f;
  while (src.grab(f) == FrameSetSource::Grab::Ok) {
    const Pipeline::FrameResult& r = pipeline.process(f);
    if (f.gt_scan.bins() == 0) continue;
    s.polar.add(score_scan(r.scan, f.gt_scan));
    for (int k = 0; k < 2; ++k) {
      column_band_scan(r, src.calibration().color, r.scan, kBodyHighM[k], peer);
      s.band[k].add(score_scan(peer, f.gt_scan));
    }
  }
  const auto line = [&](const char* what, const ScanScore& x) {
    std::printf(
        "%-13s %-9s seed %2llu %-11s body within %.3f farther %.3f nearer %.3f unknown %.3f "
        "false near (body) %.3f\n",
        scene.c_str(), mode.c_str(), static_cast<unsigned long long>(seed), what,
        x.body_within_rate(), x.body_farther_rate(),
        x.body_bins ? double(x.body_nearer) / double(x.body_bins) : 0.0, x.body_unknown_rate(),
        x.known_bins ? double(x.false_near_body) / double(x.known_bins) : 0.0);
  };
  line("polar", s.polar);
  line("band <1.2 m", s.band[0]);
  line("band <2.0 m", s.band[1]);
  return s;
}

double false_near_body(const ScanScore& s) {
  return s.known_bins ? double(s.false_near_body) / double(s.known_bins) : 0.0;
}

// The measured answer, pinned: on the cluttered room and the street, on two seeds, either height
// band of the column-band histogram errs where the polar detector does not -- the low band reports
// bodies farther than they are or not at all (tall obstacles seen only above 1.2 m, objects whose
// column angle is not their bearing under the camera's tilt), the high band reports overhangs as
// bodies in the way (false near) -- so the sum of the dangerous error and the false near is larger
// by more than 0.1 for both. ObstacleDetector keeps the polar histogram
// (docs/stages/obstacle_detector.md).
TEST(ObstacleHistogramPeer, PolarBeatsTheColumnBandHistogram) {
  // Ten frames in every build (~13 s under ASan): the margins below are measured over ten frames.
  // Three leave 90 known bins on the street, where the five false-near bins of its first frames
  // (three of them the lateral spill's) read as 0.056 against the 0.05 target.
  const int frames = 10;
  for (const char* scene : {"hazard_room", "hazard_street"}) {
    for (const std::uint64_t seed : {7ull, 3ull}) {
      SCOPED_TRACE(std::string(scene) + " seed " + std::to_string(seed));
      const Pair s = run_both(scene, "structure", frames, seed);
      ASSERT_GT(s.polar.body_bins, 0);
      const double polar = s.polar.body_farther_rate() + false_near_body(s.polar);
      EXPECT_LE(false_near_body(s.polar), 0.05);  // the false-near target
      for (const ScanScore& band : s.band)
        EXPECT_GT(band.body_farther_rate() + false_near_body(band), polar + 0.1);
    }
  }
}

}  // namespace
}  // namespace trav
