#pragma once
/// \file direction_sonifier.hpp
/// Traversable mask -> N direction cues (Yang 2016, Sec. 4: five directions; louder = longer
/// traversable path, higher pitch = wider). Each traversable pixel is placed on the ground plane
/// (its world point where depth exists, else its ray-plane intersection) and binned by azimuth
/// atan2(x, y) into N equal sectors over the colour camera's horizontal FOV. Per sector:
///  - length_m: distance from the user to which the sector's ground is traversable without a gap
///    longer than `max_gap_m`, starting from the nearest visible ground;
///  - width_m: lateral extent, perpendicular to the sector's centre direction, of the contiguous
///    traversable run of azimuth cells (over the whole FOV, not only the sector) that contains the
///    sector's best cell, median over the range bins of the sector's path; clipped by the FOV;
///  - gain = curve(length), pitch_hz = curve(width) (documented, configurable);
///  - state: Ok, Blocked (judged, nothing traversable), or Unknown (cannot judge: frame status not
///    Ok, or too little of the sector observed). Unknown is never rendered as silence.
/// Temporal smoothing with hysteresis lives in the caller-owned State.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/types.hpp"

namespace trav {

struct VirtualScan;

enum class CueState : std::uint8_t { Ok, Blocked, Unknown };
TRAV_EXPORT const char* to_string(CueState s);

struct Cue {
  float azimuth_deg = 0.f;  ///< sector centre, degrees, positive to the right
  float length_m = 0.f;     ///< traversable length, m
  float width_m = 0.f;      ///< traversable width, m
  float gain = 0.f;         ///< [0, 1]
  float pitch_hz = 0.f;     ///< Hz
  CueState state = CueState::Unknown;
};

class TRAV_EXPORT DirectionSonifier {
 public:
  struct Params {
    int sectors = 5;             ///< [1, 64], Yang 2016 uses 5
    float max_length_m = 10.f;   ///< m, (0, 100]: length at which gain saturates
    float max_width_m = 3.f;     ///< m, (0, 20]: width at which pitch saturates
    float range_bin_m = 0.25f;   ///< m, [0.01, 2]: range bin for length/width
    float max_gap_m = 0.5f;      ///< m, [0, 100]: untraversable gap that ends a sector's path
    float gain_min = 0.1f;       ///< [0, 1]: gain of a sector with the shortest non-zero length
    float gain_gamma = 1.0f;     ///< (0, 10]: gain = gain_min + (1-gain_min) * (L/max_length)^gamma
    float pitch_min_hz = 220.f;  ///< Hz, [20, 4000]: pitch at zero width
    float pitch_octaves = 2.f;   ///< (0, 6]: pitch = pitch_min * 2^(octaves * W/max_width)
    float min_observed_fraction =
        0.05f;                     ///< [0, 1]: sector pixels with ground info needed to judge it
    float smoothing_alpha = 0.5f;  ///< (0, 1]: exponential smoothing weight of the new frame
    float hysteresis_m = 0.3f;     ///< m, [0, 10]: length change smaller than this is ignored
    int unknown_after_frames =
        1;                     ///< [1, 300]: consecutive unknown frames before a cue says Unknown
    float max_range_m = 15.f;  ///< m, > range_bin_m, <= 1000 range bins, <= 100: ground points
                               ///< farther than this are ignored
    float angle_bin_deg =
        1.f;              ///< deg, [0.25, 10]: azimuth resolution of the polar grid (for width)
    int sample_step = 3;  ///< px, 1..16: every sample_step-th pixel in u and v is binned
    /// (0, 1]: a grid cell is free when its traversable samples are at least this fraction of its
    /// samples; a range bin ends the path at once when its depth-confirmed obstacle samples
    /// outnumber its traversable ones.
    float min_bin_fraction = 0.3f;
    float width_hysteresis_m = 0.15f;  ///< m, [0, 10]: width change smaller than this is ignored
    /// [0, 1]: with Input::scan, an Ok sector whose scan bins (those whose centre lies in it) are
    /// unknown in more than this fraction says Unknown whatever its ground shows: the floor can be
    /// free under what the scan could not judge (an overhang passive stereo does not see, a body
    /// remembered below the view). Blocked stays Blocked. 1 switches the rule off.
    float max_unknown_scan_fraction = 0.5f;
    /// With Input::scan, an Ok sector's length ends where fewer than min_bin_fraction of its scan
    /// bins are free of a body, an overhang or a drop-off edge: the floor under a branch at head
    /// height is free, the way is not. Blocked when that is nearer than range_bin_m.
    bool scan_caps_length = true;
    /// Every violated rule, one message each ("DirectionSonifier::Params::<field> = <value>: must
    /// be <rule>"); empty when valid. The constructor throws ConfigError listing them all.
    std::vector<std::string> validate() const;
  };
  struct Input {
    const cv::Mat& traversable;  ///< CV_8UC1 255 = traversable
    const cv::Mat& cloud;        ///< CV_32FC3 world cloud, NaN = none
    const Plane& plane;
    const CameraIntrinsics& K;
    const Eigen::Matrix3f& R_world_camera;
    float camera_height_m;
    Status frame_status;  ///< not Ok -> every cue Unknown
    /// The frame's virtual scan (ObstacleDetector), or null: its unknown bins make sectors Unknown
    /// (Params::max_unknown_scan_fraction), its hazards end their paths
    /// (Params::scan_caps_length). Bearings as the sectors' (positive = right).
    const VirtualScan* scan = nullptr;
  };
  struct State {
    std::vector<Cue> smoothed;
    std::vector<int> unknown_run;
    void reset() {
      smoothed.clear();
      unknown_run.clear();
    }
  };
  /// Scratch buffers, reused across frames: give each thread its own. Their layout is private
  /// (direction_sonifier.cpp); the first frame allocates them, later frames of the same
  /// intrinsics nothing.
  struct TRAV_EXPORT Workspace {
    Workspace();
    ~Workspace();
    Workspace(Workspace&&) noexcept;
    Workspace& operator=(Workspace&&) noexcept;
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    struct Scratch;  ///< defined in direction_sonifier.cpp

   private:
    friend class DirectionSonifier;
    std::unique_ptr<Scratch> scratch_;
  };

  explicit DirectionSonifier(Params params);
  const Params& params() const { return params_; }
  /// Writes params().sectors cues into `cues` (resized once, then reused).
  void operator()(const Input& in, Workspace& ws, State& state, std::vector<Cue>& cues) const;

 private:
  Params params_;
};

}  // namespace trav
