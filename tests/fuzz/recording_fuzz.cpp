// libFuzzer: a whole recording folder read by RecordingSource. The input is split at the first
// three 0xFF bytes into rgb.txt, depth.txt, imu.txt and calib.yaml (missing parts: empty files);
// the images the lists name do not exist, so every frame must come out as a frame error or the
// source must refuse the folder with an InputError / ConfigError.

#include <filesystem>
#include <string>
#include <vector>

#include "fuzz_util.hpp"
#include "traversable/errors.hpp"
#include "traversable/recording.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::string> parts(4);
  std::size_t part = 0;
  for (std::size_t i = 0; i < size; ++i) {
    if (data[i] == 0xFF && part < 3) {
      ++part;
      continue;
    }
    parts[part] += static_cast<char>(data[i]);
  }
  const std::string dir = trav::fuzz::scratch_dir() + "/rec";
  std::filesystem::create_directories(dir);
  const char* const names[4] = {"rgb.txt", "depth.txt", "imu.txt", "calib.yaml"};
  for (int k = 0; k < 4; ++k) {
    trav::fuzz::write_scratch(
        std::string("rec/") + names[k],
        reinterpret_cast<const std::uint8_t*>(parts[static_cast<std::size_t>(k)].data()),
        parts[static_cast<std::size_t>(k)].size());
  }
  try {
    trav::RecordingSource src(dir);
    trav::FrameSet f;
    for (int n = 0; n < 64; ++n) {
      const trav::FrameSetSource::Grab g = src.grab(f);
      if (g == trav::FrameSetSource::Grab::End) break;
      if (g == trav::FrameSetSource::Grab::Ok) __builtin_trap();  // no image exists to be read
    }
  } catch (const trav::InputError&) {
  } catch (const trav::ConfigError&) {
  }
  return 0;
}
