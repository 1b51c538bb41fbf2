// Consumer of trav::hw: an LP-BUS frame encoded and parsed back through the installed library.
#include <cstdio>

#include <traversable/imu_backends.hpp>

int main() {
  const std::vector<std::uint8_t> frame = trav::hw::LpBusParser::encode(1, 9, {1, 2, 3, 4});
  trav::hw::LpBusParser parser;
  std::vector<trav::hw::LpBusPacket> packets;
  parser.feed(frame.data(), frame.size(), packets);
  const bool ok = packets.size() == 1 && packets[0].command == 9 && packets[0].data.size() == 4 &&
                  parser.checksum_errors() == 0;
  std::printf("%s\n", ok ? "consumer ok" : "consumer FAILED");
  return ok ? 0 : 1;
}
