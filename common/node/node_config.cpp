#include "hapnet/node/node_config.hpp"

#include <cmath>
#include <filesystem>

#include "hapnet/config/yaml_reader.hpp"

namespace hapnet::node {
namespace {

using config::kNonNegative;
using config::kPositive;
using config::MapReader;
using config::Range;

std::string Relative(const std::string& config_file, const std::string& path) {
  if (path.empty()) return path;
  const std::filesystem::path p(path);
  if (p.is_absolute()) return path;
  return (std::filesystem::path(config_file).parent_path() / p).lexically_normal().string();
}

}  // namespace

NodeConfig LoadNodeConfig(const std::string& path, control::Side side) {
  MapReader root = MapReader::LoadFile(path);
  NodeConfig c;
  c.source_file = path;
  c.side = side;
  const std::string side_text = root.String("side", control::SideName(side), {"master", "slave"});
  if (side_text != control::SideName(side)) {
    root.Fail("side", "this config is for the " + side_text + ", not the " +
                          control::SideName(side));
  }
  c.rate_hz = root.Number("rate_hz", c.rate_hz, Range{10.0, 20000.0, false});
  c.duration_s = root.Number("duration_s", c.duration_s, kNonNegative);
  c.stop_at_scenario_end = root.Boolean("stop_at_scenario_end", c.stop_at_scenario_end);
  c.stats_file = Relative(path, root.String("stats_file", ""));
  c.status_interval_s = root.Number("status_interval_s", c.status_interval_s, kNonNegative);

  MapReader drive = root.Map("drive");
  c.drive_backend = drive.String("backend", "sim", {"sim"});
  const std::string scenario_file = drive.String("scenario", "../scenarios/paper.yaml");
  const std::string scenario_path = Relative(path, scenario_file);
  if (!std::filesystem::exists(scenario_path)) {
    drive.Fail("scenario", "scenario file '" + scenario_path + "' does not exist");
  }
  c.scenario = sim::LoadScenario(scenario_path);
  drive.Finish();

  c.angles_deg = root.NumberList("angles_deg", c.scenario.angles_deg, 1, kMaxAxes,
                                 Range{-720.0, 720.0, false});
  if (c.angles_deg != c.scenario.angles_deg) {
    root.Fail("angles_deg", "the node's " + std::to_string(c.angles_deg.size()) +
                                " angles differ from those of the simulated plant in " +
                                scenario_path);
  }
  // Controller: the scenario's values, then this file's overrides, at this node's rate.
  c.control = c.scenario.control;
  sim::ReadControlConfig(root.Map("control"), c.control);
  c.control.period_s = 1.0 / c.rate_hz;
  // Keep plant substeps near 25 us whatever the loop rate.
  c.plant_substeps = std::max(c.scenario.substeps,
                              static_cast<int>(std::ceil(c.period_s() / 25e-6)));

  MapReader w = root.Map("watchdog");
  c.watchdog.peer_timeout_s = w.Number("peer_timeout_s", c.watchdog.peer_timeout_s,
                                       Range{0.0, 10.0, true});
  if (c.watchdog.peer_timeout_s < 2.0 * c.period_s()) {
    w.Fail("peer_timeout_s", "value " + std::to_string(c.watchdog.peer_timeout_s) +
                                 " is shorter than two loop periods");
  }
  c.watchdog.ramp_in_s = w.Number("ramp_in_s", c.watchdog.ramp_in_s, Range{0.0, 60.0, true});
  c.watchdog.safe_ramp_s = w.Number("safe_ramp_s", c.watchdog.safe_ramp_s, Range{0.0, 10.0, false});
  c.watchdog.safe_action =
      w.String("safe_action", "hold", {"hold", "disable"}) == "hold" ? SafeAction::kHold
                                                                     : SafeAction::kDisable;
  c.watchdog.recouple_after_samples =
      static_cast<int>(w.Integer("recouple_after_samples", c.watchdog.recouple_after_samples, 1,
                                 100000));
  c.hold_kp_per_s2 = w.Number("hold_kp_per_s2", c.hold_kp_per_s2, kNonNegative);
  c.hold_kv_per_s = w.Number("hold_kv_per_s", c.hold_kv_per_s, kNonNegative);
  w.Finish();

  MapReader rt = root.Map("realtime");
  c.realtime.lock_memory = rt.Boolean("lock_memory", c.realtime.lock_memory);
  c.realtime.priority = static_cast<int>(rt.Integer("priority", c.realtime.priority, 0, 99));
  c.realtime.cpu = static_cast<int>(rt.Integer("cpu", c.realtime.cpu, -1, 1023));
  rt.Finish();

  MapReader d = root.Map("dds");
  c.dds.domain = static_cast<int>(d.Integer("domain", c.dds.domain, 0, 230));
  c.dds.topic_prefix = d.String("topic_prefix", c.dds.topic_prefix);
  for (char ch : c.dds.topic_prefix) {
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '/')) {
      d.Fail("topic_prefix", "'" + c.dds.topic_prefix +
                                 "' may contain only letters, digits, '_' and '/'");
    }
  }
  c.dds.config_file = Relative(path, d.String("config_file", ""));
  if (!c.dds.config_file.empty() && !std::filesystem::exists(c.dds.config_file)) {
    d.Fail("config_file", "Cyclone DDS config '" + c.dds.config_file + "' does not exist");
  }
  d.Finish();
  root.Finish();
  try {
    control::ValidateControlConfig(c.control);
  } catch (const std::invalid_argument& e) {
    root.Fail("control", e.what());
  }
  return c;
}

}  // namespace hapnet::node
