#pragma once
/// \file source_registry.hpp
/// The one seam that opens every source by URI (grammar: docs/formats.md, "Source URIs"):
///
///   uri    = scheme [ ":" target ] [ "?" option *( "&" option ) ]
///   scheme = letter *( letter / digit / "-" / "_" )          (lower-case by convention)
///   option = key "=" value                key non-empty, each key at most once
///
/// A scheme is registered once, as one of three kinds:
///   - playback: gives a FrameSetSource (core: sim:, tum:, rec:);
///   - live: gives the sensor set for SensorSync, the sync parameters, the source's own
///     calibration when it has one, and scenario hints (core: sim-live:; trav::hw: its cameras);
///   - imu: gives a separate ImuSource and its rate (trav::hw: lpms:, mpu6050:, text:).
/// SourceRegistry::core() has core's schemes; trav::hw adds its own by an explicit call,
/// trav::hw::register_sources(registry) (hw_sources.hpp): a static initialiser in a static library
/// would be dropped by the linker, and a registry that silently lacks the cameras is worse than
/// one call.

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "traversable/calibration.hpp"
#include "traversable/export.hpp"
#include "traversable/frame_set_source.hpp"
#include "traversable/log.hpp"
#include "traversable/scenario_hints.hpp"
#include "traversable/sensor_source.hpp"
#include "traversable/sensor_sync.hpp"
#include "traversable/types.hpp"

namespace trav {

/// A source URI taken apart (see the grammar above).
struct SourceUri {
  std::string uri;                             ///< the whole text, for messages
  std::string scheme;                          ///< "sim", "rec", "openni2", ...
  std::string target;                          ///< scene, folder, device; may be empty
  std::map<std::string, std::string> options;  ///< key=value pairs after '?'

  /// The value of `key`, or nullopt.
  std::optional<std::string> option(const std::string& key) const;
  /// Every option key not in `known` as one problem each: "unknown option 'k' (known: a, b)".
  std::vector<std::string> unknown_options(const std::vector<std::string>& known) const;
};

/// Splits `uri` by the grammar above. Throws ConfigError naming the URI and the reason: no scheme,
/// a scheme with characters outside the grammar, an empty option ("a=1&&b=2", a trailing '&' or
/// '?'), an option that is not key=value or has an empty key, a key given twice. Does not look the
/// scheme up (SourceRegistry does).
TRAV_EXPORT SourceUri parse_source_uri(const std::string& uri);

/// Reads option values of one URI, collecting every problem (so that all are reported at once).
class TRAV_EXPORT UriOptions {
 public:
  /// Checks `u`'s keys against `known` (unknown ones are problems).
  UriOptions(const SourceUri& u, const std::vector<std::string>& known);
  /// A finite number in [lo, hi]; `fallback` when absent.
  double number(const std::string& key, double fallback, double lo, double hi);
  /// An integer in [lo, hi]; `fallback` when absent.
  long integer(const std::string& key, long fallback, long lo, long hi);
  /// 0 or 1; `fallback` when absent.
  bool flag(const std::string& key, bool fallback);
  bool has(const std::string& key) const { return u_.options.count(key) > 0; }
  /// Throws ConfigError "source 'URI': problem; problem" when there are problems.
  void throw_if_problems() const;

 private:
  const SourceUri& u_;
  std::vector<std::string> problems_;
};

/// What the openers of a SourceRegistry get besides the URI.
struct SourceContext {
  /// --calib: a calib.yaml path or a preset name replacing the source's own calibration
  /// (required by sources without one: a TUM folder without calib.yaml, a hardware camera).
  std::string calib;
  /// The caller is calibrating the rig (trav-calibrate --source): a live camera that needs
  /// `calib` opens without one (LiveSensors::calibration stays default, not to be used).
  bool calibrating = false;
  LogSink* log = nullptr;
  /// Told before slow work starts (e.g. "sim-live:office: rendering 90 frames to replay
  /// live..."), so that a caller can say why nothing happens yet; may be empty.
  std::function<void(const std::string&)> progress;
};

class TRAV_EXPORT SourceRegistry {
 public:
  using Context = SourceContext;

  /// What a live scheme opened. The sensors are opened by open() (first time, e.g. after the
  /// pipeline is built, so that simulated sensors are not born late) and reopen() (after a camera
  /// stream reported Gone; throws while the device is away).
  struct LiveSensors {
    /// Sync parameters: the default policy (SensorSync::Params{}; sim-live: the rig's
    /// sync_params()) with the rates of the streams the device has, 0 for those it has not.
    SensorSync::Params sync;
    Calibration calibration;  ///< the source's own, or Context::calib's when given
    ScenarioHints hints;
    /// Hands over the sensors; `start`: the instant simulated sensors start (steady clock, ns),
    /// ignored by hardware. Called once.
    std::function<SensorSet(Timestamp start)> open;
    /// Opens the sensors again (same `start` semantics as the first open()).
    std::function<SensorSet()> reopen;
  };

  /// A separate IMU (--imu), opened.
  struct Imu {
    std::unique_ptr<ImuSource> source;
    double rate_hz = 0.0;  ///< nominal rate for SensorSync::Params::imu.rate_hz
  };

  enum class Kind { Playback, Live, Imu };

  using PlaybackOpener =
      std::function<std::unique_ptr<FrameSetSource>(const SourceUri&, const Context&)>;
  using LiveOpener = std::function<LiveSensors(const SourceUri&, const Context&)>;
  using ImuOpener = std::function<Imu(const SourceUri&, const Context&)>;
  /// Hints from the URI alone (nothing opened); a scheme without one gives Environment::Unknown.
  using HintsFn = std::function<ScenarioHints(const SourceUri&)>;

  /// An empty registry (tests; callers usually start from core()).
  SourceRegistry() = default;
  /// A registry with core's schemes: sim, tum, rec (playback) and sim-live (live).
  static SourceRegistry core();

  /// Registers `scheme` (grammar above). `usage` is the form shown in messages, e.g.
  /// "sim:NAME[?frames=N&...]". Throws ConfigError when the scheme is malformed or taken.
  void add_playback(const std::string& scheme, const std::string& usage, PlaybackOpener open,
                    HintsFn hints = {});
  void add_live(const std::string& scheme, const std::string& usage, LiveOpener open,
                HintsFn hints = {});
  void add_imu(const std::string& scheme, const std::string& usage, ImuOpener open);

  /// The kind of `uri`'s scheme; nullopt when the URI is malformed or its scheme not registered.
  std::optional<Kind> kind(const std::string& uri) const;
  bool has(const std::string& scheme) const { return entries_.count(scheme) > 0; }
  /// Registered schemes of one kind, in name order.
  std::vector<std::string> schemes(Kind kind) const;
  /// "sim:NAME[...] | tum:DIR | ..." for the schemes of `kind`.
  std::string usage(Kind kind) const;

  /// Opens a playback URI. Throws ConfigError for a malformed URI, an unknown scheme (naming it
  /// and listing the known ones), a scheme of another kind, or a bad option; InputError/ConfigError
  /// from the source itself.
  std::unique_ptr<FrameSetSource> open_playback(const std::string& uri,
                                                const Context& ctx = {}) const;
  /// Opens a live URI (same errors as open_playback()).
  LiveSensors open_live(const std::string& uri, const Context& ctx = {}) const;
  /// Opens an IMU URI (same errors).
  Imu open_imu(const std::string& uri, const Context& ctx = {}) const;
  /// Hints for `uri` without opening it (Environment::Unknown for a scheme without hints). Throws
  /// ConfigError for a malformed URI or an unknown scheme.
  ScenarioHints hints(const std::string& uri) const;

 private:
  struct Entry {
    Kind kind;
    std::string usage;
    PlaybackOpener playback;
    LiveOpener live;
    ImuOpener imu;
    HintsFn hints;
  };
  void add(const std::string& scheme, Entry e);
  const Entry& find(const SourceUri& u, Kind kind) const;
  std::map<std::string, Entry> entries_;
};

}  // namespace trav
