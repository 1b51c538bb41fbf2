#pragma once
/// \file errors.hpp
/// The three error tiers of libtraversable (docs/errors.md):
///  1. bad configuration or bad input data  -> trav::ConfigError / trav::InputError (exceptions);
///  2. expected per-frame outcomes           -> trav::Status values inside each stage's Result;
///  3. broken internal contracts             -> TRAV_ASSERT (compiled out with NDEBUG, handler
///  hook).
/// The library never calls abort() or exit() and never prints.

#include <stdexcept>
#include <string>
#include <vector>

#include "traversable/export.hpp"

namespace trav {

/// A configuration (Params, calib.yaml, params.yaml, command line) violates a rule.
/// what() names the field, the value and the rule; several problems are joined with "; ".
class TRAV_EXPORT ConfigError : public std::runtime_error {
 public:
  explicit ConfigError(const std::string& message) : std::runtime_error(message) {}
  /// Joins every collected problem into one message, prefixed with `context` (e.g. a file name).
  static ConfigError from_problems(const std::string& context,
                                   const std::vector<std::string>& problems);
};

/// Input data cannot be used: a missing or unreadable file, a wrong image size or type, a corrupt
/// image, timestamps going backwards. what() names the thing and the reason.
class TRAV_EXPORT InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

/// Called when a TRAV_ASSERT fails in a build with assertions enabled. The default handler throws
/// std::logic_error; firmware may install one that records the failure and resets the pipeline.
using AssertHandler = void (*)(const char* expression, const char* file, int line,
                               const char* message);
/// Installs `handler` (nullptr restores the default) and returns the previous one. Not thread-safe;
/// call it once at start-up.
TRAV_EXPORT AssertHandler set_assert_handler(AssertHandler handler);
TRAV_EXPORT void assert_failed(const char* expression, const char* file, int line,
                               const char* message);

/// Throws ConfigError with "<context>: <problems joined>" when `problems` is not empty.
TRAV_EXPORT void throw_if_problems(const std::string& context,
                                   const std::vector<std::string>& problems);

}  // namespace trav

#ifdef NDEBUG
#define TRAV_ASSERT(expr, msg) ((void)0)
#else
#define TRAV_ASSERT(expr, msg) \
  ((expr) ? (void)0 : ::trav::assert_failed(#expr, __FILE__, __LINE__, (msg)))
#endif
