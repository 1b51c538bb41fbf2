// GuidedDensifier on synthetic scenes with known depth: holes in a textured plane are filled to
// < 2 cm, depth does not bleed across a colour edge between two depths, nothing is invented beyond
// the fill radius, and measured pixels are never changed.
#include <cmath>
#include <limits>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "traversable/errors.hpp"
#include "traversable/guided_densifier.hpp"

namespace trav {
namespace {

constexpr int W = 640, H = 480;

// Depth of the plane z = 2.0 + 0.002 * (v - 240) + 0.001 * (u - 320)... expressed through 1/z
// being affine in (u, v) for a plane seen by a pinhole camera.
cv::Mat plane_depth() {
  cv::Mat d(H, W, CV_32FC1);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u)
      d.at<float>(v, u) = 1.f / (0.5f + 0.0003f * static_cast<float>(v - 240) +
                                 0.0001f * static_cast<float>(u - 320));
  return d;
}

// Smooth random texture (blurred noise), like floor carpet: the guide varies without edges.
cv::Mat texture(std::uint32_t seed, int lo, int hi) {
  cv::Mat n(H, W, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(n, cv::RNG::UNIFORM, cv::Scalar::all(lo), cv::Scalar::all(hi));
  cv::GaussianBlur(n, n, cv::Size(0, 0), 2.0);
  return n;
}

// Random round holes plus scattered single-pixel dropouts.
cv::Mat punch_holes(const cv::Mat& depth, std::uint32_t seed, int n_holes, int max_r,
                    double dropout) {
  cv::Mat d = depth.clone();
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> xu(0, W - 1), yu(0, H - 1), ru(2, max_r);
  for (int i = 0; i < n_holes; ++i)
    cv::circle(d, {xu(rng), yu(rng)}, ru(rng), cv::Scalar(0.f), cv::FILLED);
  std::bernoulli_distribution drop(dropout);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u)
      if (drop(rng)) d.at<float>(v, u) = 0.f;
  return d;
}

TEST(GuidedDensifier, FillsHolesInAPlaneToUnderTwoCentimetres) {
  const cv::Mat truth = plane_depth();
  const cv::Mat sparse = punch_holes(truth, 7, 300, 10, 0.2);
  const cv::Mat guide = texture(3, 60, 200);
  const GuidedDensifier densify{GuidedDensifier::Params{}};
  GuidedDensifier::Workspace ws;
  GuidedDensifier::Result out;
  const cv::Mat none;
  densify({sparse, guide, none}, ws, out);

  const int holes = W * H - cv::countNonZero(sparse);
  ASSERT_GT(holes, W * H / 4);  // a sparse input: ~30 % missing
  EXPECT_EQ(out.input_valid_px, W * H - holes);
  EXPECT_EQ(out.filled_px, holes);  // every hole is within the fill radius
  EXPECT_EQ(out.valid_px, W * H);
  EXPECT_FLOAT_EQ(out.density_in_range, 1.f);
  // The fill is a zeroth-order (weighted mean) estimate: inside the image the window surrounds the
  // hole and the error is second order; at the image border the window is one-sided and the
  // depth gradient of the plane (up to 1.6 mm/px here) biases it by ~radius/2 px of gradient.
  const int r = GuidedDensifier::Params{}.radius_px;
  double max_err = 0, max_err_border = 0;
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const float z = out.depth.at<float>(v, u);
      if (sparse.at<float>(v, u) > 0.f) {
        ASSERT_EQ(z, sparse.at<float>(v, u));  // measured depth is never changed
        ASSERT_EQ(out.source.at<std::uint8_t>(v, u), 1);
      } else {
        ASSERT_EQ(out.source.at<std::uint8_t>(v, u), 3);
        const double err = std::abs(z - truth.at<float>(v, u));
        const bool inner = u >= r && v >= r && u < W - r && v < H - r;
        (inner ? max_err : max_err_border) = std::max(inner ? max_err : max_err_border, err);
      }
    }
  EXPECT_LT(max_err, 0.02);
  EXPECT_LT(max_err_border, 0.03);
}

// Left of column 320: near surface (1.5 m, dark red); right: far surface (3.0 m, light grey).
// The depth edge carries a 16 px hole band (as at real depth edges) plus scattered holes.
struct EdgeScene {
  cv::Mat truth, sparse, guide;
};
EdgeScene edge_scene() {
  EdgeScene e;
  e.truth.create(H, W, CV_32FC1);
  e.truth.colRange(0, 320).setTo(1.5f);
  e.truth.colRange(320, W).setTo(3.0f);
  cv::Mat left = texture(11, 30, 90), right = texture(12, 150, 230);
  e.guide.create(H, W, CV_8UC3);
  left.colRange(0, 320).copyTo(e.guide.colRange(0, 320));
  right.colRange(320, W).copyTo(e.guide.colRange(320, W));
  cv::Mat lg = e.guide.colRange(0, 320);
  cv::multiply(lg, cv::Scalar(0.5, 0.6, 1.8), lg);  // reddish
  e.sparse = punch_holes(e.truth, 5, 150, 8, 0.15);
  e.sparse.colRange(312, 328).setTo(0.f);
  return e;
}

TEST(GuidedDensifier, DoesNotBleedAcrossAColourEdge) {
  const EdgeScene e = edge_scene();
  const GuidedDensifier densify{GuidedDensifier::Params{}};
  GuidedDensifier::Workspace ws;
  GuidedDensifier::Result out;
  const cv::Mat none;
  densify({e.sparse, e.guide, none}, ws, out);

  // The same normalised convolution without a colour guide (uniform guide: plain box average) is
  // what bleeds: it is the reference that shows the guide matters.
  const cv::Mat flat(H, W, CV_8UC3, cv::Scalar::all(128));
  GuidedDensifier::Result blind;
  densify({e.sparse, flat, none}, ws, blind);

  int band = 0, bad = 0, blind_bad = 0, band_filled = 0;
  double max_err = 0;
  for (int v = 0; v < H; ++v)
    for (int u = 300; u < 340; ++u) {
      if (e.sparse.at<float>(v, u) > 0.f) continue;
      ++band;
      const float t = e.truth.at<float>(v, u);
      const float z = out.depth.at<float>(v, u), zb = blind.depth.at<float>(v, u);
      if (z > 0.f) {
        ++band_filled;
        const double err = std::abs(z - t);
        max_err = std::max(max_err, err);
        if (err > 0.10) ++bad;
      }
      if (zb > 0.f && std::abs(zb - t) > 0.10) ++blind_bad;
    }
  ASSERT_GT(band, 16 * H);
  EXPECT_EQ(band_filled, band);
  // Bleeding = a filled pixel more than 10 cm off the depth of its own surface (the two surfaces
  // are 1.5 m apart). The subsampled guide blurs the edge over ~1 cell, so a few pixels right at
  // the edge may mix; the blind fill mixes the whole band.
  EXPECT_LT(bad, band / 50) << "bad " << bad << " of " << band << ", max err " << max_err;
  EXPECT_GT(blind_bad, band / 3) << blind_bad << " of " << band;
  // Every filled value lies between the two surfaces (no overshoot of the linear model).
  double mn, mx;
  cv::minMaxLoc(out.depth, &mn, &mx, nullptr, nullptr, out.source == 3);
  EXPECT_GT(mn, 1.5 - 0.05);
  EXPECT_LT(mx, 3.0 + 0.05);
}

TEST(GuidedDensifier, InventsNothingBeyondTheFillRadius) {
  // Measurements only in the left 200 columns; the rest of the image never had any.
  cv::Mat truth = plane_depth();
  cv::Mat sparse = truth.clone();
  sparse.colRange(200, W).setTo(0.f);
  const cv::Mat guide = texture(4, 40, 220);
  GuidedDensifier::Params p;
  p.max_fill_radius_px = 24;
  const GuidedDensifier densify{p};
  GuidedDensifier::Workspace ws;
  GuidedDensifier::Result out;
  const cv::Mat none;
  densify({sparse, guide, none}, ws, out);
  // The reach is quantised to the subsampling grid: at most radius + subsample px.
  for (int v = 0; v < H; ++v)
    for (int u = 200 + p.max_fill_radius_px + p.subsample; u < W; ++u)
      ASSERT_EQ(out.depth.at<float>(v, u), 0.f) << u << "," << v;
  // Nearer holes are filled (part of the measurable range) and correct.
  int filled_near = 0;
  for (int v = 0; v < H; ++v)
    for (int u = 200; u < 200 + p.max_fill_radius_px - p.subsample; ++u) {
      const float z = out.depth.at<float>(v, u);
      if (z > 0.f) {
        ++filled_near;
        EXPECT_NEAR(z, truth.at<float>(v, u), 0.1);
      }
    }
  EXPECT_GT(filled_near, H * (p.max_fill_radius_px - p.subsample) * 9 / 10);
  EXPECT_EQ(out.filled_px, cv::countNonZero(out.source == 3));
  EXPECT_EQ(out.valid_px, out.input_valid_px + out.filled_px);
  // Radius 0 switches filling off.
  p.max_fill_radius_px = 0;
  GuidedDensifier::Result off;
  GuidedDensifier{p}({sparse, guide, none}, ws, off);
  EXPECT_EQ(off.filled_px, 0);
  EXPECT_EQ(cv::countNonZero(off.depth), cv::countNonZero(sparse));
}

TEST(GuidedDensifier, KeepsSourceCodesAndAcceptsAGreyGuide) {
  const cv::Mat truth = plane_depth();
  const cv::Mat sparse = punch_holes(truth, 9, 100, 6, 0.1);
  cv::Mat source(H, W, CV_8UC1, cv::Scalar(0));
  source.setTo(2, sparse > 0);
  source.rowRange(0, 10).setTo(1, sparse.rowRange(0, 10) > 0);
  cv::Mat grey;
  cv::cvtColor(texture(2, 50, 200), grey, cv::COLOR_BGR2GRAY);
  const GuidedDensifier densify{GuidedDensifier::Params{}};
  GuidedDensifier::Workspace ws;
  GuidedDensifier::Result out;
  densify({sparse, grey, source}, ws, out);
  for (int v = 0; v < H; ++v)
    for (int u = 0; u < W; ++u) {
      const std::uint8_t s = out.source.at<std::uint8_t>(v, u);
      if (sparse.at<float>(v, u) > 0.f)
        ASSERT_EQ(s, source.at<std::uint8_t>(v, u));
      else
        ASSERT_EQ(s, 3);
    }
  cv::Mat err;
  cv::absdiff(out.depth, truth, err);
  double mx, mx_inner;
  cv::minMaxLoc(err, nullptr, &mx);
  cv::minMaxLoc(err(cv::Rect(16, 16, W - 32, H - 32)), nullptr, &mx_inner);
  EXPECT_LT(mx_inner, 0.02);
  EXPECT_LT(mx, 0.03);  // one-sided windows at the border, see the first test
}

// Two threads (Params::num_threads) give exactly one thread's output: on the colour-edge scene
// (640x480: two bands of rows, the grid's two chains) and on a size that is not a multiple of the
// subsampling (642x481: one band, OpenCV's area resampling).
TEST(GuidedDensifier, TwoThreadsGiveOneThreadsOutput) {
  const EdgeScene e = edge_scene();
  const cv::Rect odd(0, 0, 642 - 2, 481 - 1);  // filled in below to 642x481
  cv::Mat sparse_odd, guide_odd;
  cv::copyMakeBorder(e.sparse(odd), sparse_odd, 0, 1, 0, 2, cv::BORDER_REFLECT);
  cv::copyMakeBorder(e.guide(odd), guide_odd, 0, 1, 0, 2, cv::BORDER_REFLECT);
  const cv::Mat none;
  for (const auto& [sparse, guide] :
       {std::pair<cv::Mat, cv::Mat>{e.sparse, e.guide}, {sparse_odd, guide_odd}}) {
    SCOPED_TRACE(std::to_string(sparse.cols) + "x" + std::to_string(sparse.rows));
    GuidedDensifier::Params p;
    GuidedDensifier::Workspace ws1, ws2;
    GuidedDensifier::Result one, two;
    GuidedDensifier{p}({sparse, guide, none}, ws1, one);
    p.num_threads = 2;
    GuidedDensifier{p}({sparse, guide, none}, ws2, two);
    GuidedDensifier{p}({sparse, guide, none}, ws2, two);  // a reused workspace too
    ASSERT_GT(one.filled_px, 20000);
    EXPECT_EQ(cv::countNonZero(one.depth != two.depth), 0);
    EXPECT_EQ(cv::countNonZero(one.source != two.source), 0);
    EXPECT_EQ(one.filled_px, two.filled_px);
    EXPECT_EQ(one.input_valid_px, two.input_valid_px);
    EXPECT_EQ(one.reachable_holes_px, two.reachable_holes_px);
  }
}

TEST(GuidedDensifier, RejectsBadParamsAndInput) {
  GuidedDensifier::Params p;
  p.radius_px = 1;
  p.eps = 0.f;
  p.min_confidence = 1.5f;
  p.num_threads = 3;
  try {
    GuidedDensifier g(p);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("GuidedDensifier::Params::radius_px = 1: must be in [2, 128]"),
              std::string::npos)
        << m;
    EXPECT_NE(m.find("GuidedDensifier::Params::eps = 0: must be > 0"), std::string::npos) << m;
    EXPECT_NE(m.find("min_confidence = 1.5"), std::string::npos) << m;
    EXPECT_NE(m.find("GuidedDensifier::Params::num_threads = 3: must be 1 or 2"), std::string::npos)
        << m;
  }
  const GuidedDensifier g{GuidedDensifier::Params{}};
  GuidedDensifier::Workspace ws;
  GuidedDensifier::Result out;
  const cv::Mat none;
  cv::Mat d(48, 64, CV_32FC1, cv::Scalar(1.f)), guide(48, 64, CV_8UC3), small(40, 64, CV_8UC3);
  cv::Mat d16(48, 64, CV_16UC1);
  EXPECT_THROW(g({d, small, none}, ws, out), InputError);
  EXPECT_THROW(g({d16, guide, none}, ws, out), InputError);
  EXPECT_THROW(g({d, guide, small}, ws, out), InputError);
}

}  // namespace
}  // namespace trav
