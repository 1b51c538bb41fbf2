#pragma once
/// \file door_detector.hpp
/// Doorways in walls from depth and colour (Sound of Vision's indoor scenario), as the `doors` list
/// of DESIGN.md ("Contracts for what comes after the ground").
///
/// Physical model: a door is an opening in a wall plane (PlaneSegmenter's `Wall` surfaces),
/// bounded by two jambs `min_width_m`..`max_width_m` apart, standing on the ground and reaching at
/// least `min_height_m`, with a lintel (wall above the opening, below `max_height_m`). Per wall,
/// every grid sample is placed on the wall's horizontal axis where its viewing ray crosses the
/// plane: samples on the wall are *wall*, samples clearly behind it (`through_margin_m` plus three
/// depth sigmas) are *through* (the view continues beyond the wall plane). Along the axis, in 0.04
/// m bins over the height band [band_low_m, band_high_m], a run of through bins between wall bins
/// on both sides is an opening; its jambs lie midway between the last wall and the first through
/// sample; it must reach down to `max_sill_m` (a window or a niche does not stand on the floor) and
/// have wall above it over at least half its width (corridor corners and pillars have none).
///
/// State from what is seen through the opening: **ajar** when a vertical plane at 15..80 deg to the
/// wall fills at least `leaf_fraction` of the opening (a leaf turned on its hinge), **open** when
/// the median depth beyond the wall plane is at least `min_open_depth_m`; a shallower recess is a
/// niche or an open cabinet, not a door.
///
/// **Closed** doors (a leaf within `closed_max_offset_m` of the wall plane, which depth alone does
/// not tell from the wall at the sensor's noise) come from the depth-registered colour image when
/// one is given (`Input::color`): every pixel of every `color_row_step`-th row that lies on a wall
/// (within the through margin of its plane) is placed on the wall by its viewing ray -- exact,
/// since depth noise is along the ray -- into cells of 0.02 m along the axis x 0.05 m of height,
/// which count the pixels with a colour edge across the wall's vertical (a jamb, the leaf's side
/// gap) and along it (the lintel gap). A closed door is a pair of neighbouring *jamb lines* (an
/// edge in at least `jamb_line_fraction` of the cells from 0.1 m to 1.85 m and in half of those
/// below 0.45 m: it stands on the floor), min_width_m..max_width_m apart, with no jamb line between
/// them (two leaves: a wardrobe, a lift's centre-opening doors) and the same wall colour beside
/// both (within `max_wall_colour_step` in every channel: beyond the middle line of two leaves is
/// the other leaf) and a colour step of at least `min_leaf_colour_step` across each jamb (wall to
/// leaf; none across two like leaves' middle line), a *lintel line* (an edge in half
/// of the cells across at one height in min_height_m..max_height_m), wall seen above that line
/// and beside both jambs (a wardrobe up to the ceiling, a corridor corner or a cabinet's front
/// have none), and the leaf between them seen on the wall plane at a mean offset of at most
/// `closed_max_offset_m` (a niche is deeper) with no depth through it (an opening is depth's).
/// Without colour the depth model above still runs; with a colour image too dark or too noisy for
/// the edge threshold (mean luma of the walls' pixels below `min_color_luma`, or their noise above
/// `max_color_noise`) the detector runs depth-only by itself and says so (Result::low_light).
///
/// Distances and bearings follow hazards.hpp: bearing atan2(x, y) of the opening's centre on the
/// wall plane at half its height, distance horizontal from the point below the camera.
/// Tracking (caller-owned State): a door is reported once it was found in `confirm_frames`
/// consecutive frames (gated by bearing and distance), its width and height the median of its last
/// detections, and kept for `hold_frames` frames without a detection. Each track has an id (1, 2,
/// ...) that its door keeps for as long as it is tracked; a new track never reuses one (not even
/// after State::reset()), so the audio interface can announce a door once per id.
/// Deterministic; no allocation per frame after warm-up. docs/stages/doors.md.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "traversable/export.hpp"
#include "traversable/plane_segmenter.hpp"
#include "traversable/types.hpp"

namespace trav {

enum class DoorState : std::uint8_t { Open, Closed, Ajar, Unknown };
TRAV_EXPORT const char* to_string(DoorState s);  ///< "open" | "closed" | "ajar" | "unknown"

/// One door ("doors" in frames.jsonl; `id` is C++ only: DESIGN.md's keys are fixed).
struct Door {
  /// Track identity, >= 1, stable while the door is tracked (DoorDetector::State); 0 for a
  /// detection not (yet) tracked (Result::candidates).
  int id = 0;
  float bearing_deg = 0.f;  ///< deg, centre of the opening (positive = right)
  float distance_m =
      0.f;               ///< m, horizontal distance to the centre of the opening in the wall plane
  float width_m = 0.f;   ///< m, clear width jamb to jamb
  float height_m = 0.f;  ///< m, floor to lintel
  DoorState state = DoorState::Unknown;
};

class TRAV_EXPORT DoorDetector {
 public:
  static constexpr int kMaxBins = 512;  ///< axis bins per wall (20 m at 0.04 m)
  static constexpr int kMaxDoors = 16;
  static constexpr int kHistory = 5;        ///< detections a track keeps for its medians
  static constexpr int kMaxColorWalls = 6;  ///< walls examined in colour per frame (largest first)

  struct Params {
    float min_width_m = 0.6f;        ///< m, > 0: narrowest clear width of a door
    float max_width_m = 1.3f;        ///< m, > min_width_m: widest
    float min_height_m = 1.9f;       ///< m, > 0: lowest lintel
    float max_height_m = 2.6f;       ///< m, > min_height_m: highest lintel (higher: a passage)
    float max_sill_m = 0.3f;         ///< m, >= 0: the view through reaches down to this height
    float band_low_m = 0.3f;         ///< m, >= 0: height band that classifies the axis bins ...
    float band_high_m = 1.7f;        ///< m, > band_low_m: ... (below the lintel, above the floor)
    float through_margin_m = 0.05f;  ///< m, > 0: through = behind the wall plane by this + 3 sigma
    float depth_noise_a_m = 0.002f;  ///< m, >= 0: depth sigma = a + b z^2
    float depth_noise_b_per_m = 0.0014f;  ///< 1/m, >= 0
    float min_jamb_m = 0.12f;       ///< m, > 0: wall seen beside each jamb, at least this wide
    float min_open_depth_m = 0.5f;  ///< m, > 0: open when the view continues this far behind
    float leaf_fraction = 0.3f;     ///< (0, 1]: ajar when a leaf plane fills this much
    int confirm_frames = 2;         ///< 1..10: consecutive detections before a door is reported
    int hold_frames = 3;            ///< 0..30: frames a door is kept without a detection
    float track_gate_deg = 6.f;     ///< deg, > 0
    float track_gate_m = 0.5f;      ///< m, > 0
    // Closed doors from the colour image (Input::color).
    int color_row_step = 4;             ///< px, 1..8: every this-many-th row is examined
    int edge_threshold = 24;            ///< 1..255: colour edge when a channel steps this much
    float jamb_line_fraction = 0.7f;    ///< (0, 1]: a jamb line has an edge in this many cells
    float closed_max_offset_m = 0.05f;  ///< m, > 0: the leaf's mean offset from the wall plane
    float max_wall_colour_step = 40.f;  ///< > 0: the walls beside both jambs differ less
    /// m, > 0: closed doors farther than this are not reported: a 1 cm gap (a lift's middle line)
    /// is one pixel there, and a lift's two leaves become one
    float closed_max_range_m = 5.f;
    float min_leaf_colour_step = 12.f;  ///< >= 0: the colour steps this much across a jamb
    /// Low light (docs/stages/doors.md, "Low light"): the colour pass runs only when the walls'
    /// pixels are bright enough and quiet enough for the edge threshold. [0, 255]: their mean
    /// luma (BT.601, 0..255) is at least this ...
    float min_color_luma = 30.f;
    /// ... (0, 255]: and their noise, levels of one channel (sigma estimated from the median
    /// |difference| of horizontal neighbours), at most this. Calibrated on sim:doors: the colour
    /// model found its closed door on every frame up to noise ~5.7 (light 0.07) and on 4 of 15
    /// at ~6.7 (light 0.05); the edge threshold (24) is then 2.7 sigmas of a neighbour difference
    float max_color_noise = 6.2f;

    /// Lists every violated rule (empty when valid).
    std::vector<std::string> validate() const;
  };

  struct Input {
    const cv::Mat& cloud;  ///< CV_32FC3 world cloud, the one given to the PlaneSegmenter
    const PlaneSegmenter::Result& planes;  ///< of this cloud (same sample_step)
    int sample_step = 4;                   ///< the PlaneSegmenter's sample_step
    const Plane* ground = nullptr;         ///< ground plane, nullptr: world z = 0
    float camera_height_m = 1.5f;          ///< camera centre (0, 0, h)
    /// CV_8UC3 colour image registered to the cloud (same size), or nullptr: no closed doors
    const cv::Mat* color = nullptr;
  };

  /// Scratch buffers, reused across frames: give each thread its own. Their layout is private
  /// (door_detector.cpp); the first frame allocates them, later frames nothing.
  struct TRAV_EXPORT Workspace {
    Workspace();
    ~Workspace();
    Workspace(Workspace&&) noexcept;
    Workspace& operator=(Workspace&&) noexcept;
    Workspace(const Workspace&) = delete;
    Workspace& operator=(const Workspace&) = delete;
    struct Scratch;  ///< defined in door_detector.cpp

   private:
    friend class DoorDetector;
    std::unique_ptr<Scratch> scratch_;
  };
  struct Track {
    int id = 0;  ///< the door's id, given when the track starts
    Door last;
    std::array<float, kHistory> widths{}, heights{};
    int n_hist = 0, hits = 0, misses = 0;
    bool matched = false;
  };
  struct State {
    std::vector<Track> tracks;
    int next_id = 1;  ///< id of the next new track
    /// Forgets the tracks; ids go on counting, so a door seen after a reset is never taken for
    /// one announced before it.
    void reset() { tracks.clear(); }
  };
  struct Result {
    Status status = Status::NotReady;  ///< the planes' status
    std::vector<Door> doors;           ///< confirmed doors, nearest first
    std::vector<Door> candidates;      ///< this frame's detections (before confirmation; id 0)
    /// The colour pass ran (a colour image, walls, light enough): closed doors can be found.
    bool color_used = false;
    /// A colour image was given but too dark or too noisy (min_color_luma, max_color_noise): the
    /// detector ran depth-only (open and ajar doors, no closed ones).
    bool low_light = false;
    float wall_luma = 0.f;    ///< mean luma of the walls' pixels (0 when not measured)
    float color_noise = 0.f;  ///< their noise sigma, levels of the green channel
  };

  explicit DoorDetector(Params params);
  const Params& params() const { return params_; }
  /// Throws InputError when the cloud or the label grid does not match.
  void operator()(const Input& in, Workspace& ws, State& state, Result& out) const;

 private:
  Params params_;
};

}  // namespace trav
