#pragma once
/// @file
/// YAML readers of the control settings shared by scenarios (hapnet-sim) and node configs: the
/// `control:` gains, the `watchdog:` section and the `limits:` of a device. Setup only; every
/// error names file, line, key and value (config::ConfigError).

#include "hapnet/config/yaml_reader.hpp"
#include "hapnet/control/bilateral_cycle.hpp"
#include "hapnet/control/delay_compensation.hpp"
#include "hapnet/control/side_controller.hpp"
#include "hapnet/control/supervisor.hpp"

namespace hapnet::control {

/// Reads the `control:` mapping (keys as in docs/scenarios.md) over the values in @p c, for
/// @p axes actuators: `modal_space:` names modes a0, a1, b1, ... of N = @p axes, each checked
/// with the per-axis gains read before it (ModeSettingProblem). @throws config::ConfigError.
void ReadControlConfig(config::MapReader m, ControlConfig& c, int axes);

/// Reads a `watchdog:` section (peer_timeout_s, max_delay_s, ramp_in_s, safe_ramp_s,
/// safe_action, recouple_after_samples, hold_kp_per_s2, hold_kv_per_s) over the given defaults,
/// for a loop of period @p period_s ([s]). peer_timeout_s must be at least two periods;
/// max_delay_s in (0, 10] s and above peer_timeout_s. The caller finishes @p m.
/// @throws config::ConfigError.
void ReadWatchdog(config::MapReader& m, WatchdogConfig& watchdog, double& hold_kp_per_s2,
                  double& hold_kv_per_s, double period_s);

/// Reads a `limits:` section for @p axes axes: travel_min_m and travel_max_m (both or neither;
/// a number for every axis or a list of one per axis) and velocity_max_m_per_s (likewise).
/// Absent keys leave that limit off. The caller finishes @p m. @throws config::ConfigError.
void ReadLimits(config::MapReader& m, int axes, AxisLimits& limits);

/// Reads a `deadband:` section of `link:` (enabled, fraction {position, velocity, force},
/// floor {position_m, velocity_m_per_s, force_N}, space axes|modes, reconstruction
/// hold|predict, keepalive_hz) over @p d. keepalive_hz must be at least 2 / @p watchdog's
/// peer_timeout_s (the watchdog judges liveness on the keep-alives). Finishes @p m.
/// @throws config::ConfigError naming the key.
void ReadDeadband(config::MapReader m, DeadbandSettings& d, const WatchdogConfig& watchdog);

}  // namespace hapnet::control
