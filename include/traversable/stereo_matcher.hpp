#pragma once
/// \file stereo_matcher.hpp
/// Dense disparity from a rectified 8-bit stereo pair, behind one interface with two
/// implementations:
///
///  - `LargeScaleMatcher` ("elas"): our matcher after Geiger, Roser & Urtasun, "Efficient
///  Large-Scale
///    Stereo Matching", ACCV 2010, written from the paper (libelas is GPL and was not used or
///    read). Sobel descriptors -> robust support points on a grid -> Delaunay triangulation ->
///    per-pixel MAP disparity under the paper's piecewise-planar prior -> left-right check ->
///    speckle removal, gap interpolation, adaptive mean filter. See docs/stages/stereo_matching.md.
///  - `SgbmMatcher` ("sgbm"): OpenCV's cv::StereoSGBM (Hirschmueller 2008), modes SGBM, HH and
///  3WAY.
///
/// Output convention (both implementations):
///   disparity is CV_32FC1, the size of the left image, in pixels of the LEFT image, so that the
///   left pixel (u, v) corresponds to the right pixel (u - d, v). **Invalid pixels are negative
///   (exactly kInvalidDisparity = -1)**: no match, failed left-right check, removed speckle, too
///   little texture or outside the searchable part of the image. Valid values lie in
///   [min_disparity, max_disparity()].
///
/// Bad input throws trav::InputError: empty images, different sizes, not CV_8UC1, or a disparity
/// range that does not fit the image width. A uniform (texture-free) image gives no valid pixels.
///
/// Both matchers are immutable after construction and compute() is const: all scratch lives in the
/// caller's Workspace (one per thread), so after the first frame of a given size nothing is
/// allocated.

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "traversable/export.hpp"

namespace trav {

/// Value written to pixels without a disparity.
constexpr float kInvalidDisparity = -1.f;

class TRAV_EXPORT StereoMatcher {
 public:
  /// Per-thread scratch. Default-construct one per thread and pass it to every compute() call of
  /// that thread; the matcher creates its private buffers in it on first use and reuses them.
  /// A workspace may be handed to a different matcher: it is then re-initialised once.
  struct TRAV_EXPORT Workspace {
    struct Scratch {
      virtual ~Scratch() = default;
    };
    Workspace();
    ~Workspace();
    Workspace(Workspace&&) noexcept;
    Workspace& operator=(Workspace&&) noexcept;
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    std::unique_ptr<Scratch> scratch;  ///< owned by whichever matcher used it last
  };

  virtual ~StereoMatcher();
  /// left/right: rectified CV_8UC1 images of the same size (the pair's epipolar lines are rows).
  /// disparity: CV_32FC1, left image size, px; invalid = kInvalidDisparity (< 0). Its buffer is
  /// reused when it already has the right size and type.
  virtual void compute(const cv::Mat& left, const cv::Mat& right, Workspace& ws,
                       cv::Mat& disparity) const = 0;
  /// Smallest and largest disparity searched, px (inclusive).
  virtual int min_disparity() const = 0;
  virtual int max_disparity() const = 0;
  /// "elas" or "sgbm" (the kind accepted by make_stereo_matcher).
  virtual std::string name() const = 0;

 protected:
  /// Throws InputError unless left/right are non-empty CV_8UC1 of equal size and the disparity
  /// range [min_disparity, max_disparity] leaves at least one searchable column.
  void check_input(const cv::Mat& left, const cv::Mat& right) const;
};

/// Our large-scale matcher after Geiger et al. 2010 (see the file comment and the stage doc).
class TRAV_EXPORT LargeScaleMatcher final : public StereoMatcher {
 public:
  struct Params {
    // --- disparity range and threads
    int min_disparity = 0;     ///< px, [0, 1024]: smallest disparity searched
    int num_disparities = 64;  ///< >= 2: disparities searched are [min, min + num - 1]
    /// [1, 8]: row bands per step, run through cv::parallel_for_ (OpenCV's pool; 2 by default)
    int num_threads = 2;
    /// x86-64: score the dense step with AVX2 when the CPU has it (checked at run time); false =
    /// the portable 128-bit path. Both give bit-identical disparities (tested); only speed differs.
    bool allow_avx2 = true;
    // --- support points (paper: "support points")
    int support_step = 8;         ///< px, [2, 32]: grid step of candidate support points
    float support_ratio = 0.85f;  ///< (0, 1): uniqueness, best SAD / second-best SAD must be below
    /// [0, 2048]: minimum descriptor texture of a support point (sum over the 16 pattern samples of
    /// |Sobel response|, Sobel responses saturated to +-128)
    int support_texture = 10;
    int lr_threshold = 2;  ///< px, [0, 64]: left-right check tolerance (support points and dense)
    int incon_window = 5;  ///< grid cells, [1, 64]: half-width of the consistency neighbourhood
    int incon_threshold = 5;  ///< px, [0, 64]: neighbours closer than this in disparity agree
    int incon_min_support =
        5;  ///< [0, 1000]: support points with fewer agreeing neighbours are dropped
    bool add_corners = true;  ///< extend the triangulation to the image corners
    // --- dense matching (paper: generative model, MAP disparity; (P), (L), (E) in the stage doc)
    int grid_size = 20;     ///< px, [4, 256]: cell size of the candidate-disparity grid vector
    int grid_radius = 0;    ///< px, [0, 16]: each support disparity d adds d-r..d+r to its cells
    float beta = 0.04f;     ///< (0, 100]: weight of the SAD likelihood (L)
    float gamma = 3.0f;     ///< [0, 1000]: uniform part of the prior (P)
    float sigma = 1.0f;     ///< px, (0, 64]: std. dev. of the Gaussian part of the prior (P)
    int prior_radius = 1;   ///< px, [0, 16]: disparities within round(mu) +- radius are searched
    int match_texture = 1;  ///< [0, 2048]: pixels with less descriptor texture get no disparity
    bool subpixel = true;   ///< parabola fit of the cost around the minimum
    bool lr_full_search = true;  ///< right map for the left-right check: true = its own grid vector
                                 ///< (the paper); false = its prior window plus the disparities the
                                 ///< left map proposes for the pixel (cheaper)
    // --- post-processing (paper: "postprocessing")
    /// px, [0, 1000000]: connected regions of similar disparity smaller than this are removed (0 =
    /// off)
    int speckle_size = 200;
    float speckle_diff = 1.0f;  ///< px, [0, 64]: max neighbour difference inside one speckle region
    /// px, [0, 1024]: row/column gaps up to this width are interpolated (0 = off)
    int gap_width = 3;
    float gap_disc = 3.0f;  ///< px, [0, 1024]: gap ends further apart than this are filled with the
                            ///< smaller (background) disparity, closer ends linearly
    bool adaptive_mean = true;  ///< 3x3 mean over neighbours within mean_diff of the centre
    float mean_diff = 2.0f;     ///< px, (0, 64]: similarity bound of the adaptive mean
    /// Every violated rule ("LargeScaleMatcher::Params::<field> = <value>: must be <rule>").
    std::vector<std::string> validate() const;

    /// Active IR pairs (RealSense-like projected dots): 64 disparities, gaps up to 20 px filled,
    /// the cheaper right map for the left-right check.
    static Params active_ir();
    /// Passive pairs (RGB/grey, natural texture): 64 disparities, the paper's full left-right
    /// check, gaps up to 3 px filled. These are the defaults above.
    static Params passive();
  };

  explicit LargeScaleMatcher(Params params);
  const Params& params() const { return params_; }
  void compute(const cv::Mat& left, const cv::Mat& right, Workspace& ws,
               cv::Mat& disparity) const override;
  int min_disparity() const override { return params_.min_disparity; }
  int max_disparity() const override { return params_.min_disparity + params_.num_disparities - 1; }
  std::string name() const override { return "elas"; }

 private:
  Params params_;
};

/// OpenCV's semi-global block matcher as the peer and fallback.
class TRAV_EXPORT SgbmMatcher final : public StereoMatcher {
 public:
  enum class Mode { Sgbm, HH, ThreeWay };  ///< cv::StereoSGBM::MODE_SGBM, MODE_HH, MODE_SGBM_3WAY
  struct Params {
    int min_disparity = 0;     ///< px, [0, 1024]
    int num_disparities = 64;  ///< [16, 1024], divisible by 16 (cv::StereoSGBM requirement)
    int block_size = 5;        ///< odd, [1, 11]: matched block side, px
    int p1 = 0;  ///< [0, 16384]: penalty for +-1 disparity changes; 0 = 8 * block_size^2
    int p2 = 0;  ///< [0, 16384], > p1 when set: penalty for larger changes; 0 = 32 * block_size^2
    int disp12_max_diff = 1;        ///< px, [-1, 1024], -1 disables: left-right check tolerance
    int pre_filter_cap = 63;        ///< [1, 63]: clip of the x-derivative prefilter
    int uniqueness_ratio = 10;      ///< %, [0, 100]: margin the best cost must win by
    int speckle_window_size = 100;  ///< px, [0, 1000000]: speckle filter region size (0 = off)
    int speckle_range = 2;  ///< px, [0, 64]: max disparity variation inside a speckle region
    Mode mode =
        Mode::ThreeWay;  ///< 3WAY: fastest on 2 cores; HH: full 8 directions, much more memory
    /// Every violated rule ("SgbmMatcher::Params::<field> = <value>: must be <rule>").
    std::vector<std::string> validate() const;
  };

  explicit SgbmMatcher(Params params);
  const Params& params() const { return params_; }
  void compute(const cv::Mat& left, const cv::Mat& right, Workspace& ws,
               cv::Mat& disparity) const override;
  int min_disparity() const override { return params_.min_disparity; }
  int max_disparity() const override { return params_.min_disparity + params_.num_disparities - 1; }
  std::string name() const override { return "sgbm"; }

 private:
  Params params_;
};

/// The matchers make_stereo_matcher builds.
enum class StereoKind : std::uint8_t {
  Elas,  ///< LargeScaleMatcher (ours, after Geiger 2010); text "elas"
  Sgbm,  ///< SgbmMatcher (OpenCV's StereoSGBM); text "sgbm"
};
/// The LargeScaleMatcher presets StereoParams choose between.
enum class ElasPreset : std::uint8_t {
  ActiveIr,  ///< LargeScaleMatcher::Params::active_ir(); text "active_ir"
  Passive,   ///< LargeScaleMatcher::Params::passive(); text "passive"
};
/// Text forms (params.yaml, trav-run --matcher): "elas"/"sgbm", "active_ir"/"passive",
/// "sgbm"/"hh"/"3way".
TRAV_EXPORT const char* to_string(StereoKind kind);
TRAV_EXPORT const char* to_string(ElasPreset preset);
TRAV_EXPORT const char* to_string(SgbmMatcher::Mode mode);
/// Parses a text form; false (out unchanged) for any other text.
TRAV_EXPORT bool from_string(const std::string& text, StereoKind& out);
TRAV_EXPORT bool from_string(const std::string& text, ElasPreset& out);
TRAV_EXPORT bool from_string(const std::string& text, SgbmMatcher::Mode& out);

/// The few settings trav-run / params.yaml choose a matcher with.
struct TRAV_EXPORT StereoParams {
  int min_disparity = 0;                     ///< px, [0, 1024]
  int num_disparities = 64;                  ///< [2, 1024]; Sgbm: [16, 1024] and divisible by 16
  int num_threads = 2;                       ///< [1, 8]; Elas only (SGBM uses OpenCV's pool)
  ElasPreset preset = ElasPreset::ActiveIr;  ///< Elas only
  SgbmMatcher::Mode sgbm_mode = SgbmMatcher::Mode::ThreeWay;  ///< Sgbm only
  int block_size = 5;  ///< px, odd, [1, 11]; Sgbm only (checked for both)
  /// Every violated rule for a matcher of `kind` ("StereoParams::<field> = <value>: must be ...").
  std::vector<std::string> validate(StereoKind kind) const;
};

/// Throws ConfigError listing every problem of `params` for `kind` (StereoParams::validate).
TRAV_EXPORT std::unique_ptr<StereoMatcher> make_stereo_matcher(StereoKind kind,
                                                               const StereoParams& params);

}  // namespace trav
