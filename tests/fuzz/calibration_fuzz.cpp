// libFuzzer: calib.yaml text through parse_calibration (the guard, cv::FileStorage, the reader and
// validate()). Any outcome but a Calibration or a ConfigError is a finding; a parsed calibration
// must also survive save_calibration -> load_calibration unchanged.

#include <cstdint>
#include <string>

#include "fuzz_util.hpp"
#include "traversable/calibration.hpp"
#include "traversable/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  trav::Calibration c;
  try {
    c = trav::parse_calibration(text, "calib.yaml");
  } catch (const trav::ConfigError&) {
    return 0;
  }
  const std::string path = trav::fuzz::scratch_dir() + "/roundtrip.yaml";
  trav::save_calibration(c, path);
  if (!(trav::load_calibration(path) == c)) __builtin_trap();
  return 0;
}
