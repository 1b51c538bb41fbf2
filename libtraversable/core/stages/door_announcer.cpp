// DoorAnnouncer (door_announcer.hpp): which door, if any, the audio interface announces this
// frame.
#include "traversable/door_announcer.hpp"

#include <cmath>

#include "problems.hpp"
#include "traversable/errors.hpp"

namespace trav {
namespace {

Timestamp ns_of(float seconds) {
  return static_cast<Timestamp>(std::llround(static_cast<double>(seconds) * 1e9));
}

// A door the encodable space holds: judged, finite, not beyond d2.
bool encodable(const Door& d, const EncodableLimits& e) {
  return std::isfinite(d.bearing_deg) && std::isfinite(d.distance_m) && d.distance_m >= 0.f &&
         d.distance_m <= e.d2_m;
}

// Azimuth of the Ok cue with the largest gain (the ties: the one nearer straight ahead); false
// when no cue is Ok with a gain above 0 (no free path to follow).
bool best_direction(const std::vector<Cue>* cues, float& azimuth_deg) {
  if (cues == nullptr) return false;
  float best_gain = 0.f;
  bool found = false;
  for (const Cue& c : *cues) {
    if (c.state != CueState::Ok || !(c.gain > 0.f) || !std::isfinite(c.azimuth_deg)) continue;
    if (!found || c.gain > best_gain ||
        (c.gain == best_gain && std::abs(c.azimuth_deg) < std::abs(azimuth_deg))) {
      best_gain = c.gain;
      azimuth_deg = c.azimuth_deg;
      found = true;
    }
  }
  return found;
}

}  // namespace

std::vector<std::string> DoorAnnouncer::Params::validate() const {
  std::vector<std::string> p;
  constexpr detail::Check check{"DoorAnnouncer::Params::"};
  using detail::in_range;
  check(p, mode == Mode::Off || mode == Mode::OnRequest || mode == Mode::Path || mode == Mode::Both,
        "mode", static_cast<int>(mode), "off, on_request, path or both");
  check(p, in_range(path_distance_m, 0.5f, 10.f), "path_distance_m", path_distance_m,
        "in [0.5, 10]");
  check(p, in_range(path_sector_deg, 2.f, 45.f), "path_sector_deg", path_sector_deg, "in [2, 45]");
  check(p, in_range(repeat_s, 0.f, 600.f), "repeat_s", repeat_s, "in [0, 600] (0 = once per door)");
  check(p, in_range(min_interval_s, 0.5f, 10.f), "min_interval_s", min_interval_s, "in [0.5, 10]");
  return p;
}

DoorAnnouncer::DoorAnnouncer(Params params) : params_(std::move(params)) {
  throw_if_problems("DoorAnnouncer", params_.validate());
}

DoorAnnouncer::Result DoorAnnouncer::operator()(const Input& in, State& state) const {
  const Params& P = params_;
  if (in.doors == nullptr || in.encodable == nullptr)
    throw InputError("DoorAnnouncer: the frame's doors and encodable space are required");
  Result out;
  const bool on_request = P.mode == Mode::OnRequest || P.mode == Mode::Both;
  const bool on_path = P.mode == Mode::Path || P.mode == Mode::Both;
  if (in.requested && on_request) state.pending = true;
  const bool judged = in.status == Status::Ok && in.encodable->known;
  if (!judged) {
    state.pending = false;  // answered by the no-data / unknown sounds, not later from old doors
    return out;
  }
  if (state.any && in.stamp - state.last < ns_of(P.min_interval_s)) return out;

  const Door* pick = nullptr;
  if (state.pending) {
    state.pending = false;
    for (const Door& d : *in.doors)
      if (encodable(d, *in.encodable) && (pick == nullptr || d.distance_m < pick->distance_m))
        pick = &d;
    if (pick != nullptr) out.trigger = Trigger::Request;
  }
  if (pick == nullptr && on_path) {
    float best = 0.f;
    const bool has_best = best_direction(in.cues, best);
    const Timestamp repeat = ns_of(P.repeat_s);
    for (const Door& d : *in.doors) {
      // Once per id needs an id: an untracked detection (id 0) is heard on request only.
      if (d.id <= 0 || !encodable(d, *in.encodable) || d.distance_m > P.path_distance_m) continue;
      const bool ahead = std::abs(d.bearing_deg) <= P.path_sector_deg ||
                         (has_best && std::abs(d.bearing_deg - best) <= P.path_sector_deg);
      if (!ahead) continue;
      bool recent = false;
      for (int k = 0; k < state.count; ++k) {
        const State::Seen& s = state.announced[static_cast<std::size_t>(k)];
        if (s.id == d.id) recent = P.repeat_s <= 0.f || in.stamp - s.at < repeat;
      }
      if (recent) continue;
      if (pick == nullptr || d.distance_m < pick->distance_m) pick = &d;
    }
    if (pick != nullptr) out.trigger = Trigger::Path;
  }
  if (pick == nullptr) return out;
  out.door = *pick;
  state.any = true;
  state.last = in.stamp;
  // Remember the id (a request counts too: the path does not repeat what was just heard).
  int slot = -1, oldest = 0;
  for (int k = 0; k < state.count; ++k) {
    const State::Seen& s = state.announced[static_cast<std::size_t>(k)];
    if (s.id == pick->id) slot = k;
    if (s.at < state.announced[static_cast<std::size_t>(oldest)].at) oldest = k;
  }
  if (slot < 0) slot = state.count < kMemory ? state.count++ : oldest;
  state.announced[static_cast<std::size_t>(slot)] = {pick->id, in.stamp};
  return out;
}

const char* to_string(DoorAnnouncer::Mode m) {
  switch (m) {
    case DoorAnnouncer::Mode::Off:
      return "off";
    case DoorAnnouncer::Mode::OnRequest:
      return "on_request";
    case DoorAnnouncer::Mode::Path:
      return "path";
    case DoorAnnouncer::Mode::Both:
      return "both";
  }
  return "?";
}

bool from_string(const std::string& text, DoorAnnouncer::Mode& out) {
  for (const DoorAnnouncer::Mode m : {DoorAnnouncer::Mode::Off, DoorAnnouncer::Mode::OnRequest,
                                      DoorAnnouncer::Mode::Path, DoorAnnouncer::Mode::Both}) {
    if (text == to_string(m)) {
      out = m;
      return true;
    }
  }
  return false;
}

const char* to_string(DoorAnnouncer::Trigger t) {
  switch (t) {
    case DoorAnnouncer::Trigger::None:
      return "none";
    case DoorAnnouncer::Trigger::Request:
      return "request";
    case DoorAnnouncer::Trigger::Path:
      return "path";
  }
  return "?";
}

}  // namespace trav
