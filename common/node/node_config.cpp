#include "hapnet/node/node_config.hpp"

#include <cmath>
#include <filesystem>

#include "hapnet/config/yaml_reader.hpp"
#include "hapnet/control/control_yaml.hpp"
#include "hapnet/dds/dds_config.hpp"
#include "hapnet/dds/telemetry.hpp"

namespace hapnet::node {
namespace {

using config::kNonNegative;
using config::kPositive;
using config::MapReader;
using config::Range;

}  // namespace

namespace {

NodeConfig Parse(MapReader& root, const std::string& path, control::Side side,
                 const SimDefaultsFn& sim_defaults) {
  NodeConfig c;
  c.source_file = path;
  c.side = side;
  const std::string side_text = root.String("side", control::SideName(side), {"master", "slave"});
  if (side_text != control::SideName(side)) {
    root.Fail("side",
              "this config is for the " + side_text + ", not the " + control::SideName(side));
  }
  c.rate_hz = root.Number("rate_hz", c.rate_hz, Range{10.0, 20000.0, false});
  c.duration_s = root.Number("duration_s", c.duration_s, kNonNegative);
  c.stop_at_scenario_end = root.Boolean("stop_at_scenario_end", c.stop_at_scenario_end);
  c.stats_file = config::RelativeTo(path, root.String("stats_file", ""));
  c.status_interval_s = root.Number("status_interval_s", c.status_interval_s, kNonNegative);

  MapReader drive = root.Map("drive");
  c.drive_backend = drive.String("backend", "sim", {"sim", "can"});
  DriveDefaults defaults;
  std::size_t axes_total = 0;
  bool write_position_limit = false, write_max_torque = false;
  if (c.drive_backend == "sim") {
    const std::string scenario_file = drive.String("scenario", "../scenarios/paper.yaml");
    c.sim_scenario_file = config::RelativeTo(path, scenario_file);
    if (!config::FileExists(c.sim_scenario_file)) {
      drive.Fail("scenario", "scenario file '" + c.sim_scenario_file + "' does not exist");
    }
    if (!sim_defaults) drive.Fail("backend", "this program has no simulated drives");
    defaults = sim_defaults(c.sim_scenario_file);
    if (const std::string p = dds::PhaseLabelsProblem(defaults.phase_labels); !p.empty()) {
      drive.Fail("scenario", "its phases cannot go with the telemetry: " + p);
    }
  } else {
    if (drive.Has("scenario")) {
      drive.Fail("scenario",
                 "is for backend: sim only; a config for real drives gives angles_deg, control "
                 "and limits itself");
    }
    MapReader can = drive.Map("can");
    CanDriveConfig& k = c.can;
    k.bus_load_limit = can.Number("bus_load_limit", k.bus_load_limit, Range{0.0, 1.0, true});
    k.boot_timeout_s = can.Number("boot_timeout_s", k.boot_timeout_s, kPositive);
    k.sdo_timeout_s = can.Number("sdo_timeout_s", k.sdo_timeout_s, kPositive);
    k.heartbeat_producer_ms =
        static_cast<int>(can.Integer("heartbeat_producer_ms", k.heartbeat_producer_ms, 1, 65535));
    k.heartbeat_timeout_s = can.Number("heartbeat_timeout_s", k.heartbeat_timeout_s, kPositive);
    if (k.heartbeat_timeout_s * 1e3 < 2.0 * k.heartbeat_producer_ms) {
      can.Fail("heartbeat_timeout_s", "must be at least two heartbeat producer periods (" +
                                          std::to_string(2 * k.heartbeat_producer_ms) + " ms)");
    }
    k.max_missed_tpdo =
        static_cast<int>(can.Integer("max_missed_tpdo", k.max_missed_tpdo, 0, 1000));
    k.enable_timeout_s = can.Number("enable_timeout_s", k.enable_timeout_s, kPositive);
    k.max_rx_frames_per_cycle = static_cast<int>(
        can.Integer("max_rx_frames_per_cycle", k.max_rx_frames_per_cycle, 0, 100000));
    k.max_send_failures =
        static_cast<int>(can.Integer("max_send_failures", k.max_send_failures, 1, 100000));
    for (MapReader& b : can.MapList("buses")) {
      can::BusConfig bus;
      bus.transport = b.RequiredString("transport");
      if (bus.transport.rfind("socketcan:", 0) != 0 && bus.transport.rfind("cannelloni:", 0) != 0) {
        b.Fail("transport", "'" + bus.transport +
                                "' is not socketcan:IFACE or cannelloni:HOST:PORT[:LOCALPORT]");
      }
      bus.bitrate_bps = b.Number("bitrate_bps", bus.bitrate_bps, Range{10e3, 1e6, false});
      bus.fd = b.Boolean("fd", false);
      bus.data_bitrate_bps =
          b.Number("data_bitrate_bps", bus.data_bitrate_bps, Range{bus.bitrate_bps, 12e6, false});
      for (double id : b.NumberList("nodes", {}, 1, 127, Range{1, 127, false})) {
        if (id != std::floor(id)) b.Fail("nodes", "node ids are integers 1..127");
        bus.nodes.push_back(static_cast<int>(id));
      }
      if (bus.nodes.empty()) b.Fail("nodes", "a bus needs at least one drive");
      for (std::size_t i = 0; i < bus.nodes.size(); ++i) {
        for (std::size_t j = i + 1; j < bus.nodes.size(); ++j) {
          if (bus.nodes[i] == bus.nodes[j]) {
            b.Fail("nodes",
                   "node id " + std::to_string(bus.nodes[i]) + " appears twice on this bus");
          }
        }
      }
      axes_total += bus.nodes.size();
      b.Finish();
      k.buses.push_back(bus);
    }
    MapReader ax = can.Map("axes");
    const auto counts = ax.NumberOrList("counts_per_m", 1e8, axes_total, kPositive);
    const auto rated = ax.NumberOrList("rated_force_N", 20.0, axes_total, kPositive);
    const auto sign = ax.NumberOrList("sign", 1.0, axes_total, Range{-1.0, 1.0, false});
    write_position_limit = ax.Boolean("write_position_limit", true);
    write_max_torque = ax.Boolean("write_max_torque", true);
    for (std::size_t i = 0; i < axes_total; ++i) {
      if (sign[i] != 1.0 && sign[i] != -1.0) ax.Fail("sign", "each sign is 1 or -1");
      CanAxisConfig a;
      a.counts_per_m = counts[i];
      a.rated_force_N = rated[i];
      a.sign = static_cast<int>(sign[i]);
      k.axes.push_back(a);
    }
    ax.Finish();
    can.Finish();
  }
  drive.Finish();

  if (c.drive_backend == "can" && !root.Has("angles_deg")) {
    root.Fail("",
              "missing required key 'angles_deg' (the actuator angles [deg]; backend: can "
              "has no scenario to take them from)");
  }
  c.angles_deg =
      root.NumberList("angles_deg", defaults.angles_deg, 1, kMaxAxes, Range{-720.0, 720.0, false});
  if (c.drive_backend == "sim" && c.angles_deg != defaults.angles_deg) {
    root.Fail("angles_deg", "the node's " + std::to_string(c.angles_deg.size()) +
                                " angles differ from those of the simulated plant in " +
                                c.sim_scenario_file);
  }
  if (c.drive_backend == "can" && axes_total != c.angles_deg.size()) {
    root.Fail("angles_deg", "there are " + std::to_string(c.angles_deg.size()) +
                                " actuator angles but the CAN buses list " +
                                std::to_string(axes_total) + " drives");
  }
  // Controller: the backend's defaults (Table 1 for real drives, the scenario's for simulated
  // ones), then this file's overrides, at this node's rate.
  c.control = defaults.control;
  c.phase_labels = defaults.phase_labels;
  control::ReadControlConfig(root.Map("control"), c.control, c.axes());
  c.control.period_s = 1.0 / c.rate_hz;

  MapReader lim = root.Map("limits");
  control::ReadLimits(lim, c.axes(), c.limits);
  lim.Finish();

  MapReader w = root.Map("watchdog");
  control::ReadWatchdog(w, c.watchdog, c.hold_kp_per_s2, c.hold_kv_per_s, c.period_s());
  w.Finish();

  MapReader lk = root.Map("link");
  control::ReadDeadband(lk.Map("deadband"), c.deadband, c.watchdog);
  lk.Finish();

  MapReader em = root.Map("link_emulator");
  c.link_emulator.delay_s = em.Number("delay_s", 0.0, Range{0.0, 1.0, false});
  c.link_emulator.jitter_s = em.Number("jitter_s", 0.0, Range{0.0, 1.0, false});
  c.link_emulator.loss_rate = em.Number("loss_rate", 0.0, Range{0.0, 0.99, false});
  c.link_emulator.seed = static_cast<std::uint64_t>(em.Integer("seed", 1, 0, 1L << 62));
  em.Finish();

  MapReader rt = root.Map("realtime");
  c.realtime.lock_memory = rt.Boolean("lock_memory", c.realtime.lock_memory);
  c.realtime.priority = static_cast<int>(rt.Integer("priority", c.realtime.priority, 0, 99));
  c.realtime.cpu = static_cast<int>(rt.Integer("cpu", c.realtime.cpu, -1, 1023));
  c.realtime.cpu_dma_latency_us = static_cast<int>(
      rt.Integer("cpu_dma_latency_us", c.realtime.cpu_dma_latency_us, -1, 1000000));
  rt.Finish();

  MapReader d = root.Map("dds");
  c.dds = dds::ReadDdsSettings(d, path, control::SideName(side));

  MapReader tm = root.Map("telemetry");
  c.telemetry.enabled = tm.Boolean("enabled", c.telemetry.enabled);
  c.telemetry.batch_s = tm.Number("batch_s", c.telemetry.batch_s, Range{1e-4, 0.1, true});
  c.telemetry.queue_s = tm.Number("queue_s", c.telemetry.queue_s, Range{0.05, 60.0, true});
  c.telemetry.history_s = tm.Number("history_s", c.telemetry.history_s, Range{0.0, 60.0, true});
  if (c.telemetry.queue_s < 2.0 * c.telemetry.batch_s) {
    tm.Fail("queue_s", "the telemetry queue must hold at least two batches (2 * batch_s = " +
                           std::to_string(2.0 * c.telemetry.batch_s) + " s)");
  }
  try {
    (void)dds::RecordsPerBatch(c.telemetry, c.rate_hz);
  } catch (const std::invalid_argument& e) {
    tm.Fail("batch_s", e.what());
  }
  tm.Finish();
  root.Finish();
  try {
    control::ValidateControlConfig(c.control);
  } catch (const std::invalid_argument& e) {
    root.Fail("control", e.what());
  }
  if (c.drive_backend == "can") {
    for (std::size_t i = 0; i < c.can.axes.size(); ++i) {
      CanAxisConfig& a = c.can.axes[i];
      a.force_constant_N_per_A = c.control.nominal_force_constant_N_per_A;
      // The drive enforces the same limits if this host dies (0x607D, 0x6072).
      a.write_position_limit = write_position_limit && c.limits.has_travel();
      if (a.write_position_limit) {
        a.position_min_m = c.limits.travel_min_m(static_cast<int>(i));
        a.position_max_m = c.limits.travel_max_m(static_cast<int>(i));
      }
      a.max_force_N = write_max_torque && c.control.current_limit_A > 0.0
                          ? c.control.current_limit_A * a.force_constant_N_per_A
                          : 0.0;
    }
    try {
      can::CheckBusLoad(c.can.buses, c.rate_hz, c.can.bus_load_limit);
    } catch (const std::invalid_argument& e) {
      root.Fail(root.Has("rate_hz") ? "rate_hz" : "drive", e.what());
    }
  }
  return c;
}

std::vector<std::string> PathKeys() {
  std::vector<std::string> keys = dds::DdsPathKeys();
  keys.push_back("drive.scenario");
  keys.push_back("stats_file");
  return keys;
}

}  // namespace

NodeConfig LoadNodeConfig(const std::string& path, control::Side side,
                          const SimDefaultsFn& sim_defaults) {
  MapReader root = config::LoadWithBase(
      path,
      [side, &sim_defaults](MapReader& base) {
        (void)Parse(base, base.file(), side, sim_defaults);
      },
      PathKeys());
  return Parse(root, path, side, sim_defaults);
}

}  // namespace hapnet::node
