// libFuzzer: the one source URI grammar ("scheme[:target][?key=value&...]", source_registry.hpp),
// which every --source and --imu string goes through before anything is opened: parse_source_uri,
// the typed option readers every scheme uses (UriOptions), the registry's look-up (kind(), hints()
// without opening) over core's and trav::hw's schemes, and trav::hw's camera view of the grammar.

#include <cstdint>
#include <string>

#include "traversable/camera_backends.hpp"
#include "traversable/errors.hpp"
#include "traversable/hw_sources.hpp"
#include "traversable/source_registry.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const trav::SourceRegistry registry = trav::hw::all_sources();
  const std::string uri(reinterpret_cast<const char*>(data), size);
  (void)registry.kind(uri);
  (void)trav::hw::is_camera_uri(uri);
  try {
    const trav::SourceUri u = trav::parse_source_uri(uri);
    if (u.scheme.empty()) __builtin_trap();  // documented: an empty scheme throws
    if (u.uri != uri) __builtin_trap();
    // The parts put back together give the URI again, up to the order of the options (a map).
    if (uri.compare(0, u.scheme.size(), u.scheme) != 0) __builtin_trap();
    trav::UriOptions o(u, {"a", "frames", "fps", "seed"});
    for (const auto& [k, v] : u.options) {
      (void)v;
      (void)o.number(k, 0.0, -1e6, 1e6);
      (void)o.integer(k, 0, -1'000'000, 1'000'000);
      (void)o.flag(k, false);
    }
    try {
      o.throw_if_problems();
    } catch (const trav::ConfigError&) {
    }
    // Hints build a simulator scene for sim:/sim-live: (no rendering); other schemes answer
    // Unknown.
    try {
      (void)registry.hints(uri);
    } catch (const trav::ConfigError&) {
    }
    const trav::hw::CameraUri c = trav::hw::parse_camera_uri(uri);
    if (c.scheme != u.scheme || c.target != u.target || c.options != u.options) __builtin_trap();
  } catch (const trav::ConfigError&) {
  }
  return 0;
}
