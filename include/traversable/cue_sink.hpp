#pragma once
/// \file cue_sink.hpp
/// Where a run's cues go to be heard: the seam between the core run loop (trav::RunLoop, which has
/// no audio dependency) and trav::audio, which implements it (audio_out.hpp: OfflineAudio renders
/// a WAV file on the frames' timeline, LiveAudio renders to the playback device and/or a WAV file
/// in real time on its own thread). A firmware build may implement it for its own output.
#include <vector>

#include "traversable/direction_sonifier.hpp"
#include "traversable/door_detector.hpp"
#include "traversable/export.hpp"
#include "traversable/hazards.hpp"

namespace trav {

class TRAV_EXPORT CueSink {
 public:
  virtual ~CueSink();
  /// Live: set the render thread going (before the first frame); offline: nothing.
  virtual void start() {}
  /// Stops rendering and closes any file; called once at the end of the run.
  virtual void stop() {}
  /// Every processed frame's cues (and, live, the no-data switches between frames): `no_data`
  /// true means the input is missing (not merely unknown). Never called concurrently with itself.
  virtual void update(const std::vector<Cue>& cues, bool no_data) = 0;
  /// After update() for a processed frame: its overhangs and drop-offs (empty silences them).
  virtual void update_hazards(const std::vector<Obstacle>& obstacles) = 0;
  /// After update_hazards() for a processed frame whose DoorAnnouncer chose `door`: announce it
  /// once (AudioRenderer::announce_door). A sink without a door sound ignores it.
  virtual void announce_door(const Door& door) { (void)door; }
  /// Offline: render `seconds` of audio for the frame just given (the audio timeline follows the
  /// frame stamps, so a recording sounds as it happened). A live sink renders on the wall clock
  /// and ignores it.
  virtual void advance(double seconds) { (void)seconds; }

 protected:
  CueSink() = default;
  CueSink(const CueSink&) = default;
  CueSink& operator=(const CueSink&) = default;
};

}  // namespace trav
