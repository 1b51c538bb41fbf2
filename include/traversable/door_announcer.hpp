#pragma once
/// \file door_announcer.hpp
/// When a door is announced (issue 13 §2: "a door within the encodable space is announced by the
/// audio interface on request or when the path leads into it, not continuously"). The decision
/// only; the sound is AudioRenderer::announce_door() (docs/audio.md, "Doors"). RunLoop runs it
/// after every processed frame and hands each announcement to the CueSink.
///
/// Per frame, from the DoorDetector's `doors` (with their track ids), the frame's encodable space
/// and cues, an announcement is made when the frame is judged (status Ok, encodable space known)
/// and at least `min_interval_s` after the previous one (so one motif never cuts off another):
///  - **on request** (Mode::OnRequest or Both; Input::requested, from
///    RunLoop::Hooks::door_request): the nearest door within d2 of the encodable space. A request
///    is answered by the first frame allowed to announce; a frame that is not judged drops it (the
///    no-data sound is playing then), and a request with no door within d2 is answered by nothing.
///  - **path** (Mode::Path or Both): the nearest door the path leads into -- within
///    `path_distance_m` (and d2), its bearing within `path_sector_deg` of straight ahead (the
///    direction the wearer faces) or of the best traversable direction (the azimuth of the Ok cue
///    with the largest gain: the longest, widest free path) -- once per door id, and again only
///    after `repeat_s` (0: never again) while the path still leads into it. A door without a track
///    id (0) is announced on request only.
/// A door beyond d2 is never announced (it is not in the encodable space). Deterministic (frame
/// stamps, no clock); no allocation (fixed-size State).
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "traversable/direction_sonifier.hpp"
#include "traversable/door_detector.hpp"
#include "traversable/export.hpp"
#include "traversable/hazards.hpp"
#include "traversable/types.hpp"

namespace trav {

class TRAV_EXPORT DoorAnnouncer {
 public:
  /// params.yaml `announce.mode`: off | on_request | path | both.
  enum class Mode : std::uint8_t { Off, OnRequest, Path, Both };
  /// Why an announcement was made.
  enum class Trigger : std::uint8_t { None, Request, Path };
  /// Door ids remembered for repeat_s (the oldest is forgotten first beyond this).
  static constexpr int kMemory = 32;

  struct Params {
    Mode mode = Mode::Both;
    /// m, [0.5, 10]: the path leads into a door nearer than this (and within d2).
    float path_distance_m = 3.f;
    /// deg, [2, 45]: ... whose bearing is within this of straight ahead or of the best
    /// traversable direction (half-width of each sector).
    float path_sector_deg = 15.f;
    /// s, [0, 600]: a door (by id) is announced again for the path after this long; 0 = once per
    /// id. A request always announces.
    float repeat_s = 30.f;
    /// s, [0.5, 10]: no announcement within this of the previous one (the motif lasts < 1 s).
    float min_interval_s = 1.5f;
    /// Every violation, "DoorAnnouncer::Params::field = value: must be ..."; empty when valid.
    std::vector<std::string> validate() const;
  };

  struct Input {
    Timestamp stamp = 0;                         ///< ns, the frame's stamp (monotonic within a run)
    Status status = Status::NotReady;            ///< the frame's status: only Ok frames announce
    const std::vector<Door>* doors = nullptr;    ///< the frame's doors (ids >= 1), any order
    const EncodableLimits* encodable = nullptr;  ///< the frame's encodable space (d2_m)
    const std::vector<Cue>* cues = nullptr;      ///< the frame's cues (best direction); may be null
    bool requested = false;                      ///< a request arrived since the last frame
  };

  struct State {
    struct Seen {
      int id = 0;
      Timestamp at = 0;  ///< stamp of its last announcement
    };
    std::array<Seen, kMemory> announced{};
    int count = 0;
    bool pending = false;  ///< a request not answered yet
    bool any = false;      ///< an announcement was made (then `last` is valid)
    Timestamp last = 0;    ///< stamp of the last announcement
    /// Forgets every announcement and a pending request (a new Pipeline: new door ids).
    void reset() { *this = State{}; }
  };

  struct Result {
    Trigger trigger = Trigger::None;  ///< None: nothing to announce this frame
    Door door;                        ///< the door to announce (when trigger != None)
    bool announce() const { return trigger != Trigger::None; }
  };

  /// Throws ConfigError listing every problem of params.validate().
  explicit DoorAnnouncer(Params params);
  const Params& params() const { return params_; }
  /// The frame's decision. Throws InputError when doors or encodable is null.
  Result operator()(const Input& in, State& state) const;

 private:
  Params params_;
};

TRAV_EXPORT const char* to_string(
    DoorAnnouncer::Mode m);  ///< "off" | "on_request" | "path" | "both"
TRAV_EXPORT bool from_string(const std::string& text, DoorAnnouncer::Mode& out);
TRAV_EXPORT const char* to_string(DoorAnnouncer::Trigger t);  ///< "none" | "request" | "path"

}  // namespace trav
