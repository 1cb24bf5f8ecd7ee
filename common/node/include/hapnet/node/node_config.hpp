#pragma once
/// @file
/// Configuration of hapnet-master and hapnet-slave (YAML, validated before anything moves).
/// See deploy/config/*.yaml for commented examples and the README for every key.

#include <functional>
#include <string>
#include <vector>

#include "hapnet/control/bilateral.hpp"
#include "hapnet/control/bilateral_cycle.hpp"
#include "hapnet/control/side_controller.hpp"
#include "hapnet/control/supervisor.hpp"
#include "hapnet/dds/dds.hpp"
#include "hapnet/dds/telemetry.hpp"
#include "hapnet/drive/can_drive.hpp"
#include "hapnet/link/delay_line.hpp"
#include "hapnet/node/realtime.hpp"

namespace hapnet::node {

using control::CouplingState;
using control::SafeAction;
using control::SafeReason;
using control::WatchdogConfig;
using drive::CanAxisConfig;
using drive::CanDriveConfig;

/// Everything a node needs.
struct NodeConfig {
  std::string source_file;
  control::Side side = control::Side::kMaster;
  double rate_hz = 1000.0;  ///< Loop rate. Unit: [Hz].
  double duration_s = 0.0;  ///< Stop after this long; 0 = until SIGINT/SIGTERM. Unit: [s].
  /// Master with a simulated hand: stop when the scenario's intent ends.
  bool stop_at_scenario_end = true;
  std::vector<double> angles_deg;  ///< Actuator angles. Unit: [deg].
  /// Labels of the drives' phase indices (the simulated scenario's phases; none for real
  /// drives), sent with the telemetry so that the analyzer needs no scenario file for them.
  std::vector<std::string> phase_labels;
  control::ControlConfig control;
  WatchdogConfig watchdog;
  RealtimeConfig realtime;
  dds::DdsSettings dds;
  /// The telemetry path for the analyzer and recorders (DDS links only; not in standalone runs).
  dds::TelemetryOptions telemetry;
  /// Travel and velocity limits of the device (and the current limit in control).
  control::AxisLimits limits;
  /// "sim": the in-process plant of a scenario; "can": CiA 402 drives on CAN.
  std::string drive_backend = "sim";
  CanDriveConfig can;              ///< The buses and axes when drive_backend is "can".
  std::string sim_scenario_file;   ///< The scenario of the simulated drives (backend "sim").
  std::string stats_file;          ///< JSON statistics written at exit ("" = none).
  double status_interval_s = 1.0;  ///< Status line period; 0 = none. Unit: [s].
  /// Latency recording: one row per received peer sample ("" = off).
  std::string latency_record_file;
  /// Standalone latency run: publish and measure, never couple or move the drives.
  bool standalone = false;
  /// Standalone runs only: exchange LatencyProbe samples of this many payload bytes instead of
  /// StateSample (0 = StateSample).
  int payload_bytes = 0;
  /// Emulated delay and loss on the receive path (off by default).
  link::Impairment link_emulator;
  /// `link.deadband`: deadband coding of the samples sent to the peer and the reconstruction of
  /// those received (docs/deadband.md); off by default. Both nodes need the same setting.
  control::DeadbandSettings deadband;
  double hold_kp_per_s2 = 1e4;   ///< Local position hold in the safe state. Unit: [1/s^2].
  double hold_kv_per_s = 200.0;  ///< Unit: [1/s].

  int axes() const noexcept { return static_cast<int>(angles_deg.size()); }
  double period_s() const noexcept { return 1.0 / rate_hz; }
};

/// What a drive backend gives a config that does not say it itself.
struct DriveDefaults {
  std::vector<double> angles_deg;  ///< Unit: [deg].
  control::ControlConfig control;  ///< Gains (Table 1 by default).
  /// Labels of the phase indices the drives report (DriveInterface::ScenarioPhase), in order.
  std::vector<std::string> phase_labels;
};

/// Defaults of `backend: sim` from its scenario file (absolute path). @throws on a bad file.
using SimDefaultsFn = std::function<DriveDefaults(const std::string& scenario_path)>;

/// Loads and validates a node config for @p side. Relative paths (scenario, DDS XML) are taken
/// relative to the config file. A file may start with `base: other.yaml` and override it.
/// `backend: can` takes nothing from a simulation: angles_deg is required, the gains default to
/// Table 1, and drive.scenario is refused. `backend: sim` takes its angles and gains from
/// @p sim_defaults (refused when it is empty). @throws config::ConfigError naming file, line,
/// key and value.
NodeConfig LoadNodeConfig(const std::string& path, control::Side side,
                          const SimDefaultsFn& sim_defaults = {});

}  // namespace hapnet::node
