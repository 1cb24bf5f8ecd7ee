// hapnet-canplan: the bus-load planner's highest cycle rates, per number of axes on one bus.
#include <CLI/CLI.hpp>

#include <cstdio>

#include "hapnet/can/busload.hpp"

int main(int argc, char** argv) {
  CLI::App app{"hapnet-canplan: highest CiA 402 CST cycle rate per bus, classic CAN and CAN FD"};
  double bitrate = 1e6, data_bitrate = 5e6, threshold = 0.8;
  int max_axes = 8;
  app.add_option("--bitrate", bitrate, "nominal bitrate [bit/s]")->capture_default_str();
  app.add_option("--data-bitrate", data_bitrate, "CAN FD data bitrate [bit/s]")
      ->capture_default_str();
  app.add_option("--limit", threshold, "bus-load limit (fraction)")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 1.0));
  app.add_option("--max-axes", max_axes, "table up to this many axes per bus")
      ->capture_default_str()
      ->check(CLI::Range(1, 127));
  CLI11_PARSE(app, argc, argv);
  hapnet::can::BusConfig classic, fd;
  classic.bitrate_bps = fd.bitrate_bps = bitrate;
  fd.fd = true;
  fd.data_bitrate_bps = data_bitrate;
  std::printf(
      "Per cycle: SYNC + per axis RPDO (4 bytes) + TPDO (8 bytes), worst-case stuffing,\n"
      "limit %.0f%% of the bus. Classic %.0f kbit/s; FD %.0f / %.0f kbit/s.\n\n",
      threshold * 100, bitrate / 1e3, bitrate / 1e3, data_bitrate / 1e3);
  std::printf(
      "| axes | classic: cycle bus time [us] | classic: max rate [Hz] | FD: cycle bus time [us] | "
      "FD: max rate [Hz] |\n");
  std::printf("|---|---|---|---|---|\n");
  for (int n = 1; n <= max_axes; ++n) {
    classic.nodes.assign(static_cast<std::size_t>(n), 1);
    fd.nodes.assign(static_cast<std::size_t>(n), 1);
    std::printf("| %d | %.1f | %.0f | %.1f | %.0f |\n", n,
                hapnet::can::CycleBusTime(classic, n) * 1e6,
                hapnet::can::MaxRate(classic, threshold), hapnet::can::CycleBusTime(fd, n) * 1e6,
                hapnet::can::MaxRate(fd, threshold));
  }
  return 0;
}
