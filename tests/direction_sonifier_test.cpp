// DirectionSonifier: corridors and walls of known size, ray-cast analytically, in; lengths and
// widths in metres out. Camera 1.5 m above the floor, pitched 20 deg down, 640x480, f = 525 px
// (HFOV 62.7 deg); depth exists up to 5 m of camera depth, beyond it only the ray-plane geometry.
#include "traversable/direction_sonifier.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "params_range.hpp"
#include "synthetic_camera.hpp"
#include "traversable/errors.hpp"
#include "traversable/hazards.hpp"
// Last: it defines malloc and friends (see the header).
#include "malloc_counter.hpp"

namespace trav {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// Floor z = 0 bounded by optional walls x = left_x (< 0), x = right_x (> 0) and y = end_y, all
// vertical and 3 m high. Traversable = floor pixels (what a perfect grower returns).
struct Corridor {
  float left_x = -1e9f, right_x = 1e9f, end_y = 1e9f;
  float depth_max = 5.f;
  float pitch_deg = 20.f;
  float camera_height = 1.5f;
};

struct Frame {
  cv::Mat mask, cloud;
  CameraIntrinsics K;
  Eigen::Matrix3f R;
  Plane plane;
  float camera_height = 1.5f;
};

Frame render(const Corridor& c) {
  Frame f;
  f.K = test::vga_intrinsics();
  f.camera_height = c.camera_height;
  f.R = test::pitched_camera(c.pitch_deg);
  f.mask.create(480, 640, CV_8UC1);
  f.cloud.create(480, 640, CV_32FC3);
  const Eigen::Vector3f o(0, 0, c.camera_height);
  for (int v = 0; v < 480; ++v) {
    for (int u = 0; u < 640; ++u) {
      const Eigen::Vector3f r =
          f.R * Eigen::Vector3f(static_cast<float>((u - f.K.cx) / f.K.fx),
                                static_cast<float>((v - f.K.cy) / f.K.fy), 1.f);
      float best = 1e9f;
      bool floor = false;
      if (r.z() < 0) {
        best = -o.z() / r.z();
        floor = true;
      }
      auto wall = [&](float t) {
        const Eigen::Vector3f q = o + t * r;
        if (t > 0 && t < best && q.z() >= 0.f && q.z() <= 3.f) {
          best = t;
          floor = false;
        }
      };
      if (r.x() < 0) wall((c.left_x - o.x()) / r.x());
      if (r.x() > 0) wall((c.right_x - o.x()) / r.x());
      if (r.y() > 0) wall((c.end_y - o.y()) / r.y());
      const Eigen::Vector3f q = o + best * r;
      const bool hit = best < 1e8f;
      f.mask.at<std::uint8_t>(v, u) = floor ? 255 : 0;
      f.cloud.at<cv::Vec3f>(v, u) =
          hit && best <= c.depth_max ? cv::Vec3f(q.x(), q.y(), q.z()) : cv::Vec3f(kNaN, kNaN, kNaN);
    }
  }
  return f;
}

struct Sonify {
  DirectionSonifier sonifier;
  DirectionSonifier::Workspace ws;
  DirectionSonifier::State state;
  std::vector<Cue> cues;
  explicit Sonify(const DirectionSonifier::Params& p) : sonifier(p) {}
  const std::vector<Cue>& operator()(const Frame& f, Status status = Status::Ok) {
    sonifier({f.mask, f.cloud, f.plane, f.K, f.R, f.camera_height, status}, ws, state, cues);
    return cues;
  }
};

DirectionSonifier::Params no_smoothing() {
  DirectionSonifier::Params p;
  p.smoothing_alpha = 1.f;
  p.hysteresis_m = 0.f;
  p.width_hysteresis_m = 0.f;
  return p;
}

TEST(DirectionSonifier, StraightCorridorGivesItsLengthAndWidthInTheCentreSector) {
  for (const float width : {1.2f, 1.6f, 2.4f}) {
    for (const float length : {4.f, 6.f, 9.f}) {
      Corridor c;
      c.left_x = -width / 2;
      c.right_x = width / 2;
      c.end_y = length;
      Sonify s(no_smoothing());
      const auto& cues = s(render(c));
      ASSERT_EQ(cues.size(), 5u);
      const Cue& centre = cues[2];
      const auto& p = s.sonifier.params();
      EXPECT_EQ(centre.state, CueState::Ok);
      EXPECT_NEAR(centre.azimuth_deg, 0.f, 1e-4f);
      // the centre sector (+-6.3 deg) sees floor up to the end wall: length within one range bin
      EXPECT_NEAR(centre.length_m, length, p.range_bin_m) << "W " << width << " L " << length;
      // width: edges quantised to one azimuth cell (1 deg) each side at the median range, plus the
      // cells where wall foot and floor share a cell
      const float median_range = 0.5f * (1.5f + length);
      const float tol =
          2.f * median_range * std::tan(p.angle_bin_deg * static_cast<float>(M_PI) / 180.f) + 0.1f;
      EXPECT_NEAR(centre.width_m, width, tol) << "W " << width << " L " << length;
    }
  }
}

TEST(DirectionSonifier, LeftWallBlocksTheLeftSectors) {
  Corridor c;
  c.left_x = -0.3f;  // a wall 30 cm to the left, open floor elsewhere up to a wall 8 m ahead
  c.end_y = 8.f;
  Sonify s(no_smoothing());
  const auto& cues = s(render(c));
  EXPECT_EQ(cues[0].state, CueState::Blocked);
  EXPECT_EQ(cues[0].gain, 0.f);
  // the second sector (-18.8 .. -6.3 deg) sees floor only until the wall crosses it (~2.7 m)
  EXPECT_LT(cues[1].length_m, 3.f);
  EXPECT_EQ(cues[2].state, CueState::Ok);
  EXPECT_NEAR(cues[2].length_m, 8.f, 0.25f);
  EXPECT_GT(cues[4].length_m, 7.f);
  // the two right sectors see open floor: wider than the left ones, louder
  EXPECT_GT(cues[4].gain, cues[1].gain);
  // the mirror image
  Corridor m;
  m.right_x = 0.3f;
  m.end_y = 8.f;
  Sonify s2(no_smoothing());
  const auto& mc = s2(render(m));
  EXPECT_EQ(mc[4].state, CueState::Blocked);
  EXPECT_LT(mc[3].length_m, 3.f);
  EXPECT_NEAR(mc[3].length_m, cues[1].length_m, 0.25f);
}

TEST(DirectionSonifier, GainRisesWithLengthAndPitchWithWidth) {
  float last_gain = -1.f;
  for (const float length : {2.5f, 4.f, 6.f, 8.f}) {
    Corridor c;
    c.left_x = -0.8f;
    c.right_x = 0.8f;
    c.end_y = length;
    Sonify s(no_smoothing());
    const Cue centre = s(render(c))[2];
    EXPECT_GT(centre.gain, last_gain) << length;
    last_gain = centre.gain;
    const auto& p = s.sonifier.params();
    EXPECT_NEAR(
        centre.gain,
        p.gain_min + (1 - p.gain_min) * std::pow(centre.length_m / p.max_length_m, p.gain_gamma),
        1e-5f);
  }
  float last_pitch = 0.f;
  for (const float width : {0.8f, 1.2f, 1.8f, 2.6f}) {
    Corridor c;
    c.left_x = -width / 2;
    c.right_x = width / 2;
    c.end_y = 6.f;
    Sonify s(no_smoothing());
    const Cue centre = s(render(c))[2];
    EXPECT_GT(centre.pitch_hz, last_pitch) << width;
    last_pitch = centre.pitch_hz;
    const auto& p = s.sonifier.params();
    EXPECT_NEAR(centre.pitch_hz,
                p.pitch_min_hz * std::exp2(p.pitch_octaves * centre.width_m / p.max_width_m),
                1e-2f);
  }
}

TEST(DirectionSonifier, UnknownFrameStatusMakesEveryCueUnknownAndNeverKeepsTheOldLength) {
  Corridor c;
  c.end_y = 7.f;
  const Frame f = render(c);
  auto p = DirectionSonifier::Params{};
  p.unknown_after_frames = 3;
  Sonify s(p);
  for (int i = 0; i < 5; ++i) s(f);
  const float ok_length = s.cues[2].length_m;
  ASSERT_GT(ok_length, 6.f);
  // grace frames: judged cue kept but its length shrinks
  s(f, Status::StaleImu);
  EXPECT_EQ(s.cues[2].state, CueState::Ok);
  EXPECT_LT(s.cues[2].length_m, ok_length);
  const float l1 = s.cues[2].length_m;
  s(f, Status::StaleImu);
  EXPECT_LT(s.cues[2].length_m, l1);
  s(f, Status::StaleImu);
  for (const Cue& cue : s.cues) {
    EXPECT_EQ(cue.state, CueState::Unknown);
    EXPECT_EQ(cue.length_m, 0.f);
    EXPECT_EQ(cue.gain, 0.f);
    EXPECT_STREQ(to_string(cue.state), "unknown");
  }
  // and it stays unknown, however long
  for (int i = 0; i < 4; ++i) s(f, Status::NoGround);
  EXPECT_EQ(s.cues[2].state, CueState::Unknown);
  // with the default (1 frame) the very first bad frame is unknown
  Sonify d(DirectionSonifier::Params{});
  d(f);
  d(f, Status::BadFrame);
  for (const Cue& cue : d.cues) EXPECT_EQ(cue.state, CueState::Unknown);
  // a good frame after unknown takes the measurement as it is (no blending from zero)
  d(f);
  EXPECT_NEAR(d.cues[2].length_m, ok_length, 0.25f);
  // an unknown frame does not even need a valid mask
  const cv::Mat empty;
  d.sonifier({empty, empty, f.plane, f.K, f.R, f.camera_height, Status::NoGround}, d.ws, d.state,
             d.cues);
  EXPECT_EQ(d.cues[0].state, CueState::Unknown);
}

TEST(DirectionSonifier, NothingGrownWithoutDepthIsUnknownButDepthObstaclesAreBlocked) {
  Corridor c;
  c.end_y = 7.f;
  Frame f = render(c);
  f.mask.setTo(0);
  Frame no_depth = f;
  no_depth.cloud = cv::Mat(480, 640, CV_32FC3, cv::Scalar::all(kNaN));
  Sonify s(no_smoothing());
  for (const Cue& cue : s(no_depth)) EXPECT_EQ(cue.state, CueState::Unknown);
  // same non-traversable mask, but depth shows what is there: judged, blocked
  Sonify s2(no_smoothing());
  for (const Cue& cue : s2(f)) EXPECT_EQ(cue.state, CueState::Blocked);
}

TEST(DirectionSonifier, HysteresisSuppressesFlickerButFollowsARealChange) {
  Corridor a, b, shorter;
  a.end_y = 6.f;
  b.end_y = 6.3f;  // one range bin more: the flicker of a noisy far edge
  shorter.end_y = 3.f;
  const Frame fa = render(a), fb = render(b), fs = render(shorter);
  DirectionSonifier::Params p;  // defaults: alpha 0.5, hysteresis 0.3 m
  Sonify s(p);
  s(fa);
  const float base = s.cues[2].length_m;
  for (int i = 0; i < 10; ++i) {
    s(i % 2 ? fa : fb);
    EXPECT_EQ(s.cues[2].length_m, base) << i;
  }
  // the unsmoothed measurement really does flicker
  Sonify raw(no_smoothing());
  const float raw_a = raw(fa)[2].length_m;
  const float raw_b = raw(fb)[2].length_m;
  EXPECT_NEAR(raw_b - raw_a, 0.25f, 1e-4f);
  // a wall appears at 3 m: followed at once (shorter is never delayed)
  s(fs);
  EXPECT_NEAR(s.cues[2].length_m, 3.f, 0.25f);
  // it goes away: followed within 4 frames to within the hysteresis
  for (int i = 0; i < 4; ++i) s(fa);
  EXPECT_NEAR(s.cues[2].length_m, base, p.hysteresis_m);
  EXPECT_GT(s.cues[2].length_m, 5.f);
}

TEST(DirectionSonifier, ThreeFiveSevenSectorsCoverTheFovSymmetrically) {
  Corridor c;
  c.left_x = -0.8f;
  c.right_x = 0.8f;
  c.end_y = 6.f;
  const Frame f = render(c);
  const float half_fov = static_cast<float>(f.K.hfov_deg()) / 2;
  for (const int n : {3, 5, 7}) {
    auto p = no_smoothing();
    p.sectors = n;
    Sonify s(p);
    const auto& cues = s(f);
    ASSERT_EQ(cues.size(), static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      EXPECT_NEAR(cues[i].azimuth_deg, -half_fov + (i + 0.5f) * 2 * half_fov / n, 1e-3f);
      EXPECT_NEAR(cues[i].azimuth_deg, -cues[n - 1 - i].azimuth_deg, 1e-3f);
      EXPECT_NEAR(cues[i].length_m, cues[n - 1 - i].length_m, 0.25f) << n << " sectors, " << i;
    }
    EXPECT_NEAR(cues[n / 2].length_m, 6.f, 0.25f) << n;
    // outer sectors leave the 1.6 m corridor early
    EXPECT_LT(cues[0].length_m, 3.f) << n;
  }
}

TEST(DirectionSonifier, SteadyStateReusesItsBuffers) {
  Corridor c;
  c.end_y = 6.f;
  const Frame f = render(c);
  Sonify s(DirectionSonifier::Params{});
  s(f);
  const void* cues = s.cues.data();
  {
    // The workspace's buffers are private: that they are reused shows as no allocation at all.
    test::CountAllocations count;
    for (int i = 0; i < 3; ++i) s(f);
    EXPECT_EQ(count.count(), 0);
  }
  EXPECT_EQ(s.cues.data(), cues);
}

TEST(DirectionSonifier, ParamsAndInputValidation) {
  DirectionSonifier::Params p;
  p.sectors = 0;
  p.smoothing_alpha = 0.f;
  p.max_gap_m = -1.f;
  p.unknown_after_frames = 0;
  p.sample_step = 0;
  try {
    DirectionSonifier s(p);
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_THAT(m,
                ::testing::HasSubstr("DirectionSonifier::Params::sectors = 0: must be in [1, 64]"));
    EXPECT_THAT(m, ::testing::HasSubstr(
                       "DirectionSonifier::Params::smoothing_alpha = 0: must be in (0, 1]"));
    EXPECT_THAT(
        m, ::testing::HasSubstr("DirectionSonifier::Params::max_gap_m = -1: must be in [0, 100]"));
    EXPECT_THAT(m, ::testing::HasSubstr(
                       "DirectionSonifier::Params::unknown_after_frames = 0: must be in [1, 300]"));
    EXPECT_THAT(
        m, ::testing::HasSubstr("DirectionSonifier::Params::sample_step = 0: must be in [1, 16]"));
  }
  Corridor c;
  const Frame f = render(c);
  Sonify s(DirectionSonifier::Params{});
  const cv::Mat small(240, 320, CV_32FC3, cv::Scalar::all(kNaN));
  try {
    s.sonifier({f.mask, small, f.plane, f.K, f.R, f.camera_height, Status::Ok}, s.ws, s.state,
               s.cues);
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr(
                              "cloud must be CV_32FC3 of the mask size 640x480, got 320x240"));
  }
  cv::Mat mask16;
  f.mask.convertTo(mask16, CV_16UC1);
  EXPECT_THROW(s.sonifier({mask16, f.cloud, f.plane, f.K, f.R, f.camera_height, Status::Ok}, s.ws,
                          s.state, s.cues),
               InputError);
  EXPECT_STREQ(to_string(CueState::Blocked), "blocked");
  EXPECT_STREQ(to_string(CueState::Ok), "ok");
}

// Every numeric field's documented range (direction_sonifier.hpp, docs/formats.md).
TEST(DirectionSonifier, EveryParameterHasBothBounds) {
  using P = DirectionSonifier::Params;
  using test::above;
  using test::expect_range;
  P b;
  expect_range(b, &P::sectors, "sectors", 1, 0, 64, 65, "in [1, 64]");
  expect_range(b, &P::max_length_m, "max_length_m", 1e-3f, 0.f, 100.f, above(100.f), "in (0, 100]");
  expect_range(b, &P::max_width_m, "max_width_m", 1e-3f, 0.f, 20.f, above(20.f), "in (0, 20]");
  P r = b;
  r.max_range_m = 10.f;  // <= 1000 bins of the smallest range_bin_m tried
  expect_range(r, &P::range_bin_m, "range_bin_m", 0.01f, test::below(0.01f), 2.f, above(2.f),
               "in [0.01, 2]");
  expect_range(b, &P::max_gap_m, "max_gap_m", 0.f, -1e-3f, 100.f, above(100.f), "in [0, 100]");
  expect_range(b, &P::gain_min, "gain_min", 0.f, -1e-3f, 1.f, above(1.f), "in [0, 1]");
  expect_range(b, &P::gain_gamma, "gain_gamma", 1e-3f, 0.f, 10.f, above(10.f), "in (0, 10]");
  expect_range(b, &P::pitch_min_hz, "pitch_min_hz", 20.f, test::below(20.f), 4000.f, above(4000.f),
               "in [20, 4000]");
  expect_range(b, &P::pitch_octaves, "pitch_octaves", 1e-3f, 0.f, 6.f, above(6.f), "in (0, 6]");
  expect_range(b, &P::min_observed_fraction, "min_observed_fraction", 0.f, -1e-3f, 1.f, above(1.f),
               "in [0, 1]");
  expect_range(b, &P::smoothing_alpha, "smoothing_alpha", 1e-3f, 0.f, 1.f, above(1.f), "in (0, 1]");
  expect_range(b, &P::hysteresis_m, "hysteresis_m", 0.f, -1e-3f, 10.f, above(10.f), "in [0, 10]");
  expect_range(b, &P::unknown_after_frames, "unknown_after_frames", 1, 0, 300, 301, "in [1, 300]");
  P m = b;
  m.range_bin_m = 0.1f;  // 100 m is 1000 bins of 0.1 m
  expect_range(m, &P::max_range_m, "max_range_m", above(0.1f), 0.1f, 100.f, above(100.f),
               "> range_bin_m, <= 1000 range bins and <= 100");
  expect_range(b, &P::angle_bin_deg, "angle_bin_deg", 0.25f, test::below(0.25f), 10.f, above(10.f),
               "in [0.25, 10]");
  expect_range(b, &P::sample_step, "sample_step", 1, 0, 16, 17, "in [1, 16]");
  expect_range(b, &P::min_bin_fraction, "min_bin_fraction", 1e-3f, 0.f, 1.f, above(1.f),
               "in (0, 1]");
  expect_range(b, &P::width_hysteresis_m, "width_hysteresis_m", 0.f, -1e-3f, 10.f, above(10.f),
               "in [0, 10]");
  expect_range(b, &P::max_unknown_scan_fraction, "max_unknown_scan_fraction", 0.f, -1e-3f, 1.f,
               above(1.f), "in [0, 1]");
}

// A scan of 2 deg bins over the frame's nominal FOV, every bin known and clear.
VirtualScan clear_scan(const Frame& f) {
  const float hfov = static_cast<float>(f.K.hfov_deg());
  const int n = static_cast<int>(std::ceil(hfov / 2.f));
  VirtualScan scan;
  scan.reset(n, -0.5f * hfov, 2.f);
  std::fill(scan.unknown.begin(), scan.unknown.end(), std::uint8_t{0});
  return scan;
}

// Bins whose centre lies in sector s of S (the sonifier's sectors over the same FOV).
std::vector<int> sector_bins(const VirtualScan& scan, const Frame& f, int S, int s) {
  const float hfov = static_cast<float>(f.K.hfov_deg()), w = hfov / static_cast<float>(S);
  const float lo = -0.5f * hfov + static_cast<float>(s) * w;
  std::vector<int> bins;
  for (int i = 0; i < scan.bins(); ++i)
    if (scan.centre_deg(i) >= lo && scan.centre_deg(i) < lo + w) bins.push_back(i);
  return bins;
}

// The floor is free under an overhang; the scan knows it is there. Open floor to a wall 8 m ahead,
// a branch at 2.3 m across the centre sector: its cue ends at 2.3 m (the branch's distance, not
// a range bin's edge), the others keep the 8 m or more their floor shows. With one bin in three of
// the sector clear the way stays open (min_bin_fraction 0.3 needs 2 of its 6); one in six is not.
TEST(DirectionSonifier, ScanHazardsEndTheSectorsPathWhereItsFloorCannotShowThem) {
  Corridor c;
  c.end_y = 8.f;
  const Frame f = render(c);
  Sonify s(no_smoothing());
  VirtualScan scan = clear_scan(f);
  const std::vector<int> centre = sector_bins(scan, f, 5, 2);
  ASSERT_EQ(centre.size(), 6u);  // 63.4 deg FOV / 5 sectors / 2 deg bins
  for (const int i : centre) scan.head[static_cast<std::size_t>(i)] = 2.3f;
  s.sonifier({f.mask, f.cloud, f.plane, f.K, f.R, f.camera_height, Status::Ok, &scan}, s.ws,
             s.state, s.cues);
  EXPECT_EQ(s.cues[2].state, CueState::Ok);
  EXPECT_NEAR(s.cues[2].length_m, 2.3f, 1e-4f);
  // the others see floor to the end wall (obliquely in the outer sectors: farther than 8 m)
  for (const int k : {0, 1, 3, 4}) EXPECT_GT(s.cues[k].length_m, 7.75f) << k;

  // Two of six bins clear: the path goes on to the floor's 8 m; one of six: it ends at 2.3 m.
  scan.head[static_cast<std::size_t>(centre[0])] = VirtualScan::kNone;
  scan.head[static_cast<std::size_t>(centre[5])] = VirtualScan::kNone;
  Sonify s2(no_smoothing());
  s2.sonifier({f.mask, f.cloud, f.plane, f.K, f.R, f.camera_height, Status::Ok, &scan}, s2.ws,
              s2.state, s2.cues);
  EXPECT_NEAR(s2.cues[2].length_m, 8.f, 0.25f);
  scan.head[static_cast<std::size_t>(centre[0])] = 2.3f;
  Sonify s3(no_smoothing());
  s3.sonifier({f.mask, f.cloud, f.plane, f.K, f.R, f.camera_height, Status::Ok, &scan}, s3.ws,
              s3.state, s3.cues);
  EXPECT_NEAR(s3.cues[2].length_m, 2.3f, 1e-4f);

  // A body or a drop-off edge ends it the same way; one nearer than a range bin blocks it.
  VirtualScan drop = clear_scan(f);
  for (const int i : centre) drop.dropoff[static_cast<std::size_t>(i)] = 3.1f;
  drop.body[static_cast<std::size_t>(centre[2])] = 0.2f;
  Sonify s4(no_smoothing());
  s4.sonifier({f.mask, f.cloud, f.plane, f.K, f.R, f.camera_height, Status::Ok, &drop}, s4.ws,
              s4.state, s4.cues);
  EXPECT_NEAR(s4.cues[2].length_m, 3.1f, 1e-4f);
  for (const int i : centre) drop.body[static_cast<std::size_t>(i)] = 0.2f;
  Sonify s5(no_smoothing());
  s5.sonifier({f.mask, f.cloud, f.plane, f.K, f.R, f.camera_height, Status::Ok, &drop}, s5.ws,
              s5.state, s5.cues);
  EXPECT_EQ(s5.cues[2].state, CueState::Blocked);
  EXPECT_EQ(s5.cues[2].gain, 0.f);

  // Switched off, the floor alone decides.
  DirectionSonifier::Params off = no_smoothing();
  off.scan_caps_length = false;
  Sonify s6(off);
  s6.sonifier({f.mask, f.cloud, f.plane, f.K, f.R, f.camera_height, Status::Ok, &scan}, s6.ws,
              s6.state, s6.cues);
  EXPECT_NEAR(s6.cues[2].length_m, 8.f, 0.25f);
}

// Where the scan cannot judge most of a sector, its cue is Unknown however clear its floor looks;
// a Blocked sector stays Blocked (a verdict from data), and half a sector unknown is not most of
// it: the path then ends where the known half is barred (an unknown bin is never free).
TEST(DirectionSonifier, ScanUnknownInMostOfASectorMakesItsClearCueUnknownNeverBlockedOnes) {
  Corridor c;
  c.left_x = -0.3f;  // the left sector is Blocked by a wall
  c.end_y = 8.f;
  const Frame f = render(c);
  VirtualScan scan = clear_scan(f);
  std::fill(scan.unknown.begin(), scan.unknown.end(), std::uint8_t{1});
  Sonify s(no_smoothing());
  s.sonifier({f.mask, f.cloud, f.plane, f.K, f.R, f.camera_height, Status::Ok, &scan}, s.ws,
             s.state, s.cues);
  EXPECT_EQ(s.cues[0].state, CueState::Blocked);
  for (const int k : {2, 3, 4}) EXPECT_EQ(s.cues[k].state, CueState::Unknown) << k;

  VirtualScan half = clear_scan(f);
  const std::vector<int> centre = sector_bins(half, f, 5, 2);
  for (std::size_t j = 0; j < centre.size(); ++j) {
    const auto i = static_cast<std::size_t>(centre[j]);
    if (j < 3)
      half.unknown[i] = 1;
    else
      half.body[i] = 4.f;
  }
  Sonify s2(no_smoothing());
  s2.sonifier({f.mask, f.cloud, f.plane, f.K, f.R, f.camera_height, Status::Ok, &half}, s2.ws,
              s2.state, s2.cues);
  EXPECT_EQ(s2.cues[2].state, CueState::Ok);
  EXPECT_NEAR(s2.cues[2].length_m, 4.f, 1e-4f);
  half.unknown[static_cast<std::size_t>(centre[3])] = 1;  // 4 of 6
  Sonify s3(no_smoothing());
  s3.sonifier({f.mask, f.cloud, f.plane, f.K, f.R, f.camera_height, Status::Ok, &half}, s3.ws,
              s3.state, s3.cues);
  EXPECT_EQ(s3.cues[2].state, CueState::Unknown);

  DirectionSonifier::Params off = no_smoothing();
  off.max_unknown_scan_fraction = 1.f;
  off.scan_caps_length = false;
  Sonify s4(off);
  s4.sonifier({f.mask, f.cloud, f.plane, f.K, f.R, f.camera_height, Status::Ok, &scan}, s4.ws,
              s4.state, s4.cues);
  for (const int k : {2, 3, 4}) EXPECT_EQ(s4.cues[k].state, CueState::Ok) << k;
}

}  // namespace
}  // namespace trav
