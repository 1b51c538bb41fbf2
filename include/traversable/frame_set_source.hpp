#pragma once
/// \file frame_set_source.hpp
/// A source of synchronised FrameSets: TUM sequences, recordings, the simulator, or a live
/// SensorSync. Non-virtual interface: grab() checks what every backend must guarantee (monotonic
/// stamps, image sizes matching the calibration) and then calls the backend's do_grab().

#include <cstddef>
#include <memory>
#include <optional>
#include <string>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/log.hpp"
#include "traversable/types.hpp"

namespace trav {

class TRAV_EXPORT FrameSetSource {
 public:
  enum class Grab {
    Ok,          ///< `out` holds a complete frame
    FrameError,  ///< this frame could not be read; out.error says why, out.stamp/stamp_str are set
                 ///< when known. The next grab() moves on to the next frame.
    End,         ///< no more frames (end of a recording, or a live source that is gone)
  };

  virtual ~FrameSetSource() = default;
  FrameSetSource(const FrameSetSource&) = delete;
  FrameSetSource& operator=(const FrameSetSource&) = delete;

  /// Fills `out` with the next frame. Reuses out's buffers where the backend can. A backend result
  /// that breaks the contract (stamp not increasing, colour/depth size differing from the
  /// calibration, wrong image type) is turned into FrameError with a message saying so.
  Grab grab(FrameSet& out);

  /// Calibration of this source's cameras (valid after construction).
  virtual const Calibration& calibration() const = 0;
  /// "sim:office", "tum:/path", "rec:/path", ...
  virtual std::string describe() const = 0;
  /// Number of frames when known (playback), nullopt for live sources.
  virtual std::optional<std::size_t> size() const { return std::nullopt; }
  /// Moves so that the next grab() returns frame `index`. Returns false (and does not move) if the
  /// source cannot seek (live) or `index` is out of range.
  virtual bool seek(std::size_t index) {
    (void)index;
    return false;
  }
  /// Moves to the first frame whose stamp is >= `stamp` (ns). Returns false (and does not move) if
  /// there is none or the source cannot seek by stamp (live sources, the simulator).
  virtual bool seek_stamp(Timestamp stamp) {
    (void)stamp;
    return false;
  }
  /// True when the frames carry ground-truth masks.
  virtual bool has_ground_truth() const { return false; }

 protected:
  FrameSetSource() = default;
  virtual Grab do_grab(FrameSet& out) = 0;
  /// Forgets the previous stamp, so that the frame after a backwards seek() passes grab()'s
  /// increasing-stamp check. Call it from seek().
  void restart_stamp_check() { have_last_ = false; }

 private:
  bool have_last_ = false;
  Timestamp last_stamp_ = 0;
};

/// Opens the playback URIs "sim:NAME", "tum:DIR", "rec:DIR": SourceRegistry::core().open_playback()
/// (source_registry.hpp, which also opens live sources and those of trav::hw). `calib_override` (a
/// calib.yaml path or a preset name, may be empty) replaces the source's own calibration; a TUM
/// folder without calib.yaml needs it. Throws ConfigError/InputError naming the URI and the reason.
TRAV_EXPORT std::unique_ptr<FrameSetSource> open_source(const std::string& uri,
                                                        const std::string& calib_override = "",
                                                        LogSink* log = nullptr);

}  // namespace trav
