#pragma once
/// \file scenario_hints.hpp
/// What a source says about the scene it looks at, before a frame is processed: the input of
/// parameter selection (trav-run's `--preset auto` today, automatic scenario selection later).
/// Given by SourceRegistry::hints() (from the URI alone, nothing opened) and with every opened live
/// source (SourceRegistry::LiveSensors::hints). A plain value: no behaviour, cheap to copy.

#include <string>

namespace trav {

struct ScenarioHints {
  /// Where the source is. Unknown: the source cannot tell (a TUM folder, a recording, a camera);
  /// the caller decides (trav-run: indoor parameters unless --preset outdoor).
  enum class Environment { Unknown, Indoor, Outdoor };
  Environment environment = Environment::Unknown;
  /// The simulator scene behind a sim: or sim-live: URI ("office", ...); empty for other sources.
  std::string scene;

  bool outdoor() const { return environment == Environment::Outdoor; }
};

/// "unknown", "indoor", "outdoor".
inline const char* to_string(ScenarioHints::Environment e) {
  switch (e) {
    case ScenarioHints::Environment::Indoor:
      return "indoor";
    case ScenarioHints::Environment::Outdoor:
      return "outdoor";
    case ScenarioHints::Environment::Unknown:
      break;
  }
  return "unknown";
}

}  // namespace trav
