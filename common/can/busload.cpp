#include "hapnet/can/busload.hpp"

#include <cstdio>
#include <stdexcept>

namespace hapnet::can {

double FrameTime(const BusConfig& bus, int data_bytes) noexcept {
  if (!bus.fd) return (55.0 + 10.0 * data_bytes) / bus.bitrate_bps;
  const double crc = data_bytes <= 16 ? 17.0 : 21.0;
  const double data_bits = 1.25 * (10.0 + 8.0 * data_bytes + crc);
  return 34.0 / bus.bitrate_bps + data_bits / bus.data_bitrate_bps;
}

double CycleBusTime(const BusConfig& bus, int axes) noexcept {
  return FrameTime(bus, 0) + axes * (FrameTime(bus, 4) + FrameTime(bus, 8));
}

double BusLoad(const BusConfig& bus, double rate_hz) noexcept {
  return CycleBusTime(bus, static_cast<int>(bus.nodes.size())) * rate_hz;
}

double MaxRate(const BusConfig& bus, double threshold) noexcept {
  return threshold / CycleBusTime(bus, static_cast<int>(bus.nodes.size()));
}

void CheckBusLoad(const std::vector<BusConfig>& buses, double rate_hz, double threshold) {
  for (const BusConfig& bus : buses) {
    const double load = BusLoad(bus, rate_hz);
    if (load > threshold) {
      char msg[512];
      std::snprintf(msg, sizeof(msg),
                    "bus %s: %zu axes at %.0f Hz need %.0f%% of the bus (%s %.0f kbit/s%s), above "
                    "the %.0f%% limit; this bus allows at most %.0f Hz, or split the axes over "
                    "more buses",
                    bus.transport.c_str(), bus.nodes.size(), rate_hz, load * 100.0,
                    bus.fd ? "CAN FD" : "classic CAN", bus.bitrate_bps / 1e3,
                    bus.fd ? (" / " + std::to_string(static_cast<int>(bus.data_bitrate_bps / 1e3)) +
                              " kbit/s data")
                                 .c_str()
                           : "",
                    threshold * 100.0, MaxRate(bus, threshold));
      throw std::invalid_argument(msg);
    }
  }
}

}  // namespace hapnet::can
