#pragma once
/// @file
/// Worst-case CAN bus load of the cyclic exchange, computed from the configuration before the
/// node starts: frame bits with worst-case bit stuffing, classic or FD, bitrates, cycle rate and
/// axes per bus.
///
/// Classic CAN, 11-bit identifier, s data bytes: 55 + 10 s bits (Davis, Burns, Bril, Lukkien
/// 2007, worst-case stuffing). CAN FD: 34 bits at the nominal rate (arbitration, control, ACK,
/// EOF and intermission with stuffing) plus 1.25 (10 + 8 s + CRC) bits at the data rate, CRC 17
/// bits up to 16 data bytes, else 21. Per cycle and bus: one SYNC (0 bytes), and per axis one
/// RPDO (4 bytes: controlword, target torque) and one TPDO (8 bytes: statusword, position,
/// torque).

#include <string>
#include <vector>

namespace hapnet::can {

/// One bus of a side.
struct BusConfig {
  std::string transport;          ///< "socketcan:can0" or "cannelloni:HOST:PORT[:LOCAL]".
  double bitrate_bps = 1e6;       ///< Nominal (arbitration) bitrate. Unit: [bit/s].
  double data_bitrate_bps = 5e6;  ///< CAN FD data-phase bitrate. Unit: [bit/s].
  bool fd = false;                ///< CAN FD frames.
  std::vector<int> nodes;         ///< Node ids of the drives on this bus, one per axis.
  std::vector<int> axes;          ///< Axis index (0-based) of each node.
};

/// Time a frame with @p data_bytes occupies the bus. Unit: [s].
double FrameTime(const BusConfig& bus, int data_bytes) noexcept;

/// Bus time of one cycle's exchange for @p axes drives. Unit: [s].
double CycleBusTime(const BusConfig& bus, int axes) noexcept;

/// The load of one bus at @p rate_hz, as a fraction of the bus capacity.
double BusLoad(const BusConfig& bus, double rate_hz) noexcept;

/// The highest cycle rate at which the bus stays at or below @p threshold. Unit: [Hz].
double MaxRate(const BusConfig& bus, double threshold) noexcept;

/// Checks every bus at @p rate_hz against @p threshold.
/// @throws std::invalid_argument naming the bus, its load and the highest rate it allows.
void CheckBusLoad(const std::vector<BusConfig>& buses, double rate_hz, double threshold);

}  // namespace hapnet::can
