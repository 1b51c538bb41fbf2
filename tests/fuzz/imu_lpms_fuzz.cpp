// libFuzzer: LP-BUS binary frames, both straight into LpBusParser in arbitrary splits and through
// LpmsSource (packet decoding, device clock mapping) reading them from a file.

#include <chrono>
#include <vector>

#include "fuzz_util.hpp"
#include "traversable/errors.hpp"
#include "traversable/imu_backends.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  trav::hw::LpBusParser parser;
  std::vector<trav::hw::LpBusPacket> packets;
  const std::size_t split = size > 0 ? data[0] % 17 + 1 : 1;
  for (std::size_t i = 0; i < size; i += split) {
    parser.feed(data + i, std::min(split, size - i), packets);
    for (const auto& p : packets) {
      if (p.data.size() > trav::hw::LpBusParser::kMaxData) __builtin_trap();
    }
  }
  const std::string path = trav::fuzz::write_scratch("lpms.bin", data, size);
  trav::hw::LpmsSource::Params params;
  params.sensor_id = 0xFFFF;
  params.fields = size > 1 ? (data[1] | trav::hw::LpmsSource::kAccel) & 0x7f : params.fields;
  try {
    trav::hw::LpmsSource src(path, params);
    std::vector<trav::ImuSample> out;
    for (int n = 0; n < 1000; ++n) {
      const trav::SourceStatus s = src.grab(out, std::chrono::milliseconds(0));
      for (const trav::ImuSample& m : out) {
        if (!m.accel.allFinite()) __builtin_trap();  // grab() removes non-finite samples
      }
      if (s == trav::SourceStatus::Gone) break;
    }
  } catch (const trav::ConfigError&) {
  } catch (const trav::InputError&) {
  }
  return 0;
}
