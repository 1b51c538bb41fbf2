#pragma once
/// \file scenario_selector.hpp
/// Automatic scenario selection (Sound of Vision, Table II: which sensors work where): indoor vs
/// outdoor and normal vs low light from the data of each frame, with hysteresis, and from them the
/// operating mode (structure / stereo / dual) and the stereo matcher preset.
///
/// Per frame, on a grid subsample (no allocation):
///  - sky: the share of the upper image that is sky-coloured (bright and blue, or bright and
///    colourless as under an overcast sky) and, when there is sensor depth, has no depth;
///  - IR saturation: the share of the left IR image at or above `ir_saturation_dn` (sunlight);
///  - structured-light validity: the share of the lower half of the image with sensor depth (it
///    collapses in sunlight: the projected pattern is drowned);
///  - light: the mean luma of the colour image (DN) and its noise (Immerkaer 1996, "Fast noise
///    variance estimation": sigma = sqrt(pi/2) / (6 (W-2)(H-2)) * sum |I * N|, N the 3x3 Laplacian
///    difference mask [1 -2 1; -2 4 -2; 1 -2 1]).
/// These give an outdoor evidence and a low-light evidence in [0, 1] per frame, smoothed over
/// time (first-order, time constant `smoothing_s`); the decision changes only when the smoothed
/// evidence crosses the far threshold (`enter` above, `leave` below: hysteresis) and at least
/// `min_switch_interval_s` after the previous change. The first frame decides at once.
///
/// From (environment, light, which sensors the frames carry) the mode follows the rule behind
/// Table II: a structured-light sensor works indoors in any light and outdoors only without
/// sunlight; a passive stereo pair needs light; an active pair's projector works wherever the
/// sensor's does and outdoors in daylight it sees the scene's texture (passive). The mode is
/// dual when both depth sources work, structure or stereo when only one does. The matcher preset
/// is "passive" outdoors in daylight and for a pair stated passive (`stereo.kind`), else the
/// default (active). docs/stages/scenario_selector.md.
///
/// An explicit choice always wins over the data: Hints::env (a --preset flag, or rig.environment
/// from calib.yaml) fixes the environment, Hints::mode fixes the mode.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/pipeline.hpp"
#include "traversable/types.hpp"

namespace trav {

enum class SceneEnv : std::uint8_t { Indoor, Outdoor };
enum class SceneLight : std::uint8_t { Normal, Low };
TRAV_EXPORT const char* to_string(SceneEnv env);      ///< "indoor" | "outdoor"
TRAV_EXPORT const char* to_string(SceneLight light);  ///< "normal" | "low"

/// One decision: where we are, how much light there is, and what the pipeline should run.
struct Scenario {
  SceneEnv env = SceneEnv::Indoor;
  SceneLight light = SceneLight::Normal;
  std::string mode = "structure";  ///< "structure" | "stereo" | "dual"
  bool passive_stereo = false;     ///< matcher preset "passive" (else the default, active)
  /// true when this decision's mode, env or light differ from another's in a way that needs a
  /// different Pipeline (used to decide whether to rebuild).
  bool same_pipeline(const Scenario& o) const {
    return env == o.env && mode == o.mode && passive_stereo == o.passive_stereo;
  }
};

class TRAV_EXPORT ScenarioSelector {
 public:
  struct Params {
    /// px, [1, 32]: the measurements read every step-th pixel in each direction.
    int grid_step = 4;
    /// (0, 1]: the sky is looked for in this upper fraction of the colour image.
    float sky_region = 0.4f;
    /// DN, [0, 255]: a clear-sky pixel is at least this bright (max of B, G, R) ...
    int sky_min_value_dn = 150;
    /// DN, [0, 255]: ... and bluer than red by at least this (a blue-grey carpet is not: 10-20 DN);
    int sky_blue_excess_dn = 25;
    /// DN, [0, 255]: an overcast-sky pixel is colourless (max - min below `sky_grey_chroma_dn`) and
    /// at least this bright (an overcast sky saturates a camera exposed for the ground).
    int sky_grey_min_dn = 235;
    int sky_grey_chroma_dn = 12;  ///< DN, [0, 255]
    /// [0, sky_full): a sky share of the upper region up to this is no cue (indoors, white or
    /// blue-cast walls and over-exposed ceilings without depth make 4-9 % on the TUM and NYU
    /// frames of ../shared/data); the cue rises linearly to full at `sky_full` (a KITTI street
    /// image: 31 %).
    float sky_none = 0.10f;
    float sky_full = 0.25f;  ///< (sky_none, 1]
    /// DN, [1, 255]: an IR pixel at or above this is saturated.
    int ir_saturation_dn = 250;
    /// (0, 1]: a saturated share of the IR image at this value is a full saturation cue.
    float ir_saturated_full = 0.05f;
    /// [0, 1]: sensor-depth share of the lower half at or above which structured light counts as
    /// working (no cue); below it the cue rises linearly to full at `depth_collapsed`.
    float depth_working = 0.55f;
    float depth_collapsed = 0.15f;  ///< [0, depth_working)
    /// [0, 1]: the outdoor evidence a full cue gives on its own; the cues combine as a noisy OR,
    /// evidence = 1 - prod(1 - w_i c_i) over the cues the frame can give (no depth: no validity
    /// cue; no IR: no saturation cue), so any one strong cue decides and weak ones add up.
    float w_sky = 0.8f, w_ir = 0.7f, w_depth = 0.8f;
    /// DN, (0, 255]: mean luma at or below which the light is fully low; at or above
    /// `luma_normal_dn` fully normal, linear between.
    float luma_low_dn = 35.f;
    float luma_normal_dn = 70.f;  ///< DN, > luma_low_dn
    /// DN, > 0: image noise (Immerkaer) at or above this is full low-light evidence (a camera at
    /// its highest gain); the light evidence is the larger of the luma and noise evidences.
    float noise_low_dn = 4.0f;
    float noise_normal_dn = 2.5f;  ///< DN, (0, noise_low_dn)
    /// Hysteresis on the smoothed evidence, 0 < leave < enter < 1: switch to outdoor (low light)
    /// above `enter`, back below `leave`.
    float enter = 0.65f;
    float leave = 0.35f;
    /// s, [0, 60]: time constant of the evidence smoothing (0: none).
    double smoothing_s = 0.5;
    /// s, [0, 600]: at most one change of the decision in this time.
    double min_switch_interval_s = 3.0;

    std::vector<std::string> validate() const;
  };

  /// What is known without looking at the images. An explicit choice wins over the data.
  struct Hints {
    std::optional<SceneEnv> env;  ///< fixed environment (flag or metadata); nullopt = measure
    std::string env_source;       ///< who fixed it, for `why` ("--preset", "rig.environment")
    std::string mode;             ///< fixed mode ("structure"|"stereo"|"dual"); empty = choose
    StereoCalibration::Kind stereo_kind = StereoCalibration::Kind::Unknown;
    bool stereo_calibrated = false;  ///< calib.yaml has a stereo section
    /// rig.environment and stereo.kind of `calib` (env_source "rig.environment").
    static Hints from_calibration(const Calibration& calib);
  };

  /// This frame's measurements (NaN where the frame cannot give one).
  struct Measurements {
    float sky = 0.f;               ///< sky share of the upper region
    float ir_saturated = 0.f;      ///< saturated share of the left IR image (NaN: no IR)
    float depth_valid = 0.f;       ///< sensor-depth share of the lower half (NaN: no depth)
    float luma_dn = 0.f;           ///< mean luma, DN (NaN: no colour)
    float noise_dn = 0.f;          ///< Immerkaer noise sigma, DN (NaN: no colour)
    float outdoor_evidence = 0.f;  ///< this frame's, [0, 1]
    float low_evidence = 0.f;      ///< this frame's, [0, 1]
    bool has_depth = false, has_stereo = false, has_color = false;
  };

  /// Per-stream state (one per sequence or live run).
  struct State {
    bool initialised = false;
    Scenario current;
    float outdoor_smoothed = 0.f, low_smoothed = 0.f;
    Timestamp last_stamp = 0;
    Timestamp last_switch = 0;
    int switches = 0;  ///< changes of the decision after the first frame
    void reset() { *this = State{}; }
  };

  struct Result {
    Scenario scenario;
    Measurements m;
    bool switched = false;  ///< the decision changed at this frame (not on the first frame)
    bool held = false;      ///< the evidence asks for a change the switch interval still holds back
    /// One line: the decision and its reasons (the measurements, the rule, what was fixed).
    /// Its capacity is reused: no allocation per frame after the first.
    std::string why;
  };

  ScenarioSelector();
  explicit ScenarioSelector(Params params);
  /// Measures `frame`, updates `state` and writes the decision into `out`.
  void operator()(const FrameSet& frame, const Hints& hints, State& state, Result& out) const;
  /// Measurements only (no state).
  Measurements measure(const FrameSet& frame) const;
  /// The rule behind Table II: the mode and matcher preset for an environment and light given
  /// which depth sources the frames carry. `mode` is "structure" when neither is present.
  static Scenario table_ii(SceneEnv env, SceneLight light, bool has_depth, bool has_stereo,
                           StereoCalibration::Kind kind);
  const Params& params() const { return params_; }

 private:
  Params params_;
};

/// The frames.jsonl object of a decision: {"env": "indoor|outdoor", "light": "normal|low",
/// "mode": "structure|stereo|dual", "why": "..."} (the keys issue 11 fixes; the matcher preset
/// is in `why`).
TRAV_EXPORT std::string to_json(const Scenario& scenario, const std::string& why);

/// Pipeline parameters for a decision: with `set_preset` the base is Params::indoor() or
/// Params::outdoor() for the environment (else `params` is kept, e.g. from a params.yaml); then the
/// mode and, for stereo and dual, the matcher preset (set_mode).
TRAV_EXPORT void apply_scenario(const Scenario& scenario, bool set_preset,
                                Pipeline::Params& params);

}  // namespace trav
