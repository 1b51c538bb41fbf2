// libFuzzer: the text IMU protocol ("<stamp> ax ay az [gx gy gz]" lines) as a live device sends
// it, through TextImuSource reading a file and mapping device time onto the steady clock.

#include <chrono>
#include <vector>

#include "fuzz_util.hpp"
#include "traversable/errors.hpp"
#include "traversable/imu_backends.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = trav::fuzz::write_scratch("imu.txt", data, size);
  trav::hw::TextImuSource::Params p;
  p.map_to_steady = (size > 0 && (data[0] & 1) != 0);
  trav::hw::TextImuSource src(path, p);
  std::vector<trav::ImuSample> out;
  trav::Timestamp last = 0;
  bool have = false;
  for (int n = 0; n < 1000; ++n) {
    const trav::SourceStatus s = src.grab(out, std::chrono::milliseconds(0));
    for (const trav::ImuSample& m : out) {
      if (!m.accel.allFinite() || (have && m.stamp <= last)) __builtin_trap();  // grab()'s contract
      have = true;
      last = m.stamp;
    }
    if (s == trav::SourceStatus::Gone) break;
  }
  return 0;
}
