#pragma once
/// @file
/// N CiA 402 drives in cyclic synchronous torque mode (CST) on one or more CAN buses, behind
/// the DriveInterface. Activate() boots them (NMT, SDO configuration, NMT start); each cycle
/// Read() takes the TPDOs answering the last SYNC and Write() sends one RPDO per axis and a
/// SYNC per bus. Monitoring turns a missing TPDO, an EMCY, a fault state, a lost heartbeat,
/// bus-off or error-passive into a kFault naming the axis, the object and the code.

#include <memory>
#include <string>
#include <vector>

#include "hapnet/can/busload.hpp"
#include "hapnet/can/canopen.hpp"
#include "hapnet/can/transport.hpp"
#include "hapnet/node/drive.hpp"
#include "hapnet/node/realtime.hpp"

namespace hapnet::node {

/// Unit conversion of one axis.
struct CanAxisConfig {
  double counts_per_m = 1e8;             ///< Encoder counts per metre of travel.
  double rated_force_N = 20.0;           ///< Force of 1000 per mille (object 0x6076). Unit: [N].
  double force_constant_N_per_A = 33.0;  ///< Kt used to turn the current reference into force.
  int sign = 1;                          ///< +1 or -1: drive direction versus hapnet's.
};

/// The CAN side of a node.
struct CanDriveConfig {
  std::vector<can::BusConfig> buses;
  std::vector<CanAxisConfig> axes;    ///< One per axis, in axis order.
  double bus_load_limit = 0.8;        ///< Refuse to start above this worst-case load.
  double boot_timeout_s = 3.0;        ///< Boot-up heartbeat and NMT start. Unit: [s].
  double sdo_timeout_s = 0.2;         ///< Per SDO transfer. Unit: [s].
  int heartbeat_producer_ms = 10;     ///< Written to 0x1017 of every drive.
  double heartbeat_timeout_s = 0.05;  ///< No heartbeat for this long: fault. Unit: [s].
  int max_missed_tpdo = 3;            ///< Consecutive cycles without a TPDO: fault.
  double enable_timeout_s = 1.0;      ///< Time to reach Operation Enabled. Unit: [s].
};

class CanDrive final : public DriveInterface {
 public:
  /// Opens the transports and checks the bus load at @p rate_hz.
  /// @throws std::invalid_argument (bus load) or std::runtime_error (transport).
  CanDrive(const CanDriveConfig& config, double rate_hz);
  ~CanDrive() override;
  int axes() const noexcept override { return static_cast<int>(axes_.size()); }
  /// Boots every drive: NMT reset communication, boot-up, SDO configuration (mode 10, PDO
  /// mappings and transmission types, heartbeat producer), NMT start.
  /// @throws std::runtime_error naming axis, node, object and abort code or timeout.
  void Activate() override;
  void Deactivate() noexcept override;
  DriveStatus Read(double t_s, AxisVector& position_m) noexcept override;
  DriveStatus Write(double t_s, double dt_s, const AxisVector& current_A) noexcept override;
  const char* fault_text() const noexcept override { return fault_text_; }
  void OnCoupled(double t_s) noexcept override;
  /// Whether every drive reports Operation Enabled.
  bool all_enabled() const noexcept;
  /// Time spent in Read() + Write() on CAN I/O in the last cycle. Unit: [ns].
  std::int64_t last_io_ns() const noexcept { return last_io_ns_; }
  const can::Transport& transport(int bus) const { return *transports_[bus]; }
  std::string StatsJson() const override;

 private:
  struct Axis {
    int bus = 0;
    std::uint8_t node = 0;
    CanAxisConfig conv;
    can::canopen::TpdoCst tpdo;
    bool have_tpdo = false;
    bool tpdo_this_cycle = false;
    int missed = 0;
    std::int64_t last_heartbeat_ns = 0;
    can::canopen::DriveState state = can::canopen::DriveState::kNotReadyToSwitchOn;
  };
  void Boot(Axis& a);
  can::canopen::SdoMessage Sdo(Axis& a, const can::canopen::SdoMessage& request, const char* what);
  void Download(Axis& a, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                std::uint8_t size, const char* what);
  void Poll(std::int64_t now_ns) noexcept;
  /// The frame as sent on bus @p bus: CAN FD with bit-rate switch on an FD bus.
  can::CanFrame OnBus(int bus, can::CanFrame f) const noexcept;
  void SetFault(const char* format, ...) noexcept;
  CanDriveConfig config_;
  double rate_hz_;
  std::vector<std::unique_ptr<can::Transport>> transports_;
  std::vector<Axis> axes_;
  bool faulted_ = false;
  bool active_ = false;
  bool toggle_ = false;
  double activate_time_s_ = -1.0;
  std::int64_t last_io_ns_ = 0;
  LatencyHistogram io_time_;        ///< CAN I/O time per cycle (Read + Write).
  std::uint64_t missed_tpdos_ = 0;  ///< Cycles x axes without a TPDO.
  std::uint64_t cycles_ = 0;
  char fault_text_[256] = "";
  can::CanFrame rx_[64];
};

}  // namespace hapnet::node
