// libFuzzer: the TUM / recording list files (rgb.txt, depth.txt, ir_*.txt, accelerometer.txt,
// imu.txt, groundtruth.txt) through the shared readers in io/sequence.hpp. The first byte picks the
// reader and the rules, the rest is the file.

#include <cstdint>

#include "fuzz_util.hpp"
#include "io/sequence.hpp"
#include "traversable/errors.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::string path = trav::fuzz::write_scratch("list.txt", data + 1, size - 1);
  trav::io::ListRules rules;
  rules.ignore_unterminated_last_line = (data[0] & 0x10) != 0;
  try {
    switch (data[0] % 4) {
      case 0: {
        const auto l = trav::io::read_image_list(path, rules);
        for (std::size_t i = 1; i < l.size(); ++i) {
          if (!(l[i - 1].stamp < l[i].stamp)) __builtin_trap();  // the reader promises strict order
        }
        trav::io::associate(l, l, 20'000'000);
        trav::io::median_period(l);
        break;
      }
      case 1:
        trav::io::read_imu_list(path, true, rules);
        break;
      case 2:
        trav::io::read_imu_list(path, false, rules);
        break;
      case 3:
        trav::io::read_pose_list(path, rules);
        break;
    }
  } catch (const trav::InputError&) {
  }
  std::string s(reinterpret_cast<const char*>(data), size);
  trav::Timestamp t = 0;
  if (trav::io::parse_stamp(s, t) && t < 0) __builtin_trap();  // stamps are never negative
  return 0;
}
