#pragma once
/// \file log.hpp
/// The one injectable logging sink. Stages never print; the few that have something to say
/// (a source skipping a corrupt frame, a pipeline changing status) take a `LogSink*` that may be
/// null. Apps install a sink that writes to stderr; firmware routes it to its own logger.

#include <string_view>

#include "traversable/export.hpp"

namespace trav {

enum class LogLevel { Debug, Info, Warn, Error };
TRAV_EXPORT const char* to_string(LogLevel level);

class TRAV_EXPORT LogSink {
 public:
  virtual ~LogSink() = default;
  /// Called from whatever thread the caller runs on; implementations must be thread-safe if the
  /// same sink is handed to several threads.
  virtual void log(LogLevel level, std::string_view component, std::string_view message) = 0;
};

/// Logs through `sink` when it is not null.
inline void log_to(LogSink* sink, LogLevel level, std::string_view component,
                   std::string_view message) {
  if (sink != nullptr) sink->log(level, component, message);
}

}  // namespace trav
