// libFuzzer: the camera URI grammar ("scheme[:target][?key=value&...]") of parse_camera_uri and
// is_camera_uri, which every live source string goes through before any device is opened.

#include <cstdint>
#include <string>

#include "traversable/camera_backends.hpp"
#include "traversable/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string uri(reinterpret_cast<const char*>(data), size);
  (void)trav::hw::is_camera_uri(uri);
  try {
    const trav::hw::CameraUri u = trav::hw::parse_camera_uri(uri);
    if (u.scheme.empty()) __builtin_trap();  // documented: an empty scheme throws
  } catch (const trav::ConfigError&) {
  }
  return 0;
}
