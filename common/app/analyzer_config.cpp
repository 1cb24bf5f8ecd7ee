#include "hapnet/app/analyzer_config.hpp"

#include <stdexcept>
#include <vector>

#include "hapnet/config/yaml_reader.hpp"
#include "hapnet/dds/dds_config.hpp"
#include "hapnet/modal/dfs.hpp"
#include "hapnet/sim/scenario.hpp"

namespace hapnet::app {

using config::MapReader;

analysis::LiveOptions LoadAnalyzerConfig(const std::string& path) {
  MapReader root = MapReader::LoadFile(path);
  analysis::LiveOptions o;
  MapReader d = root.Map("dds");
  o.dds = dds::ReadDdsSettings(d, path, "analyzer");
  const std::string scenario = config::RelativeTo(path, root.String("scenario", ""));
  std::vector<double> scenario_angles;
  if (!scenario.empty()) {
    if (!config::FileExists(scenario)) {
      root.Fail("scenario", "scenario file '" + scenario + "' does not exist");
    }
    scenario_angles = sim::LoadScenario(scenario).angles_deg;
  }
  o.angles_deg =
      root.NumberList("angles_deg", scenario_angles, 1, kMaxAxes, config::Range{-720, 720, false});
  if (o.angles_deg.empty()) root.Fail("", "give 'angles_deg' or a 'scenario' to take them from");
  try {
    (void)modal::DfsTransform::FromDegrees(o.angles_deg);
  } catch (const std::invalid_argument& e) {
    root.Fail("angles_deg", e.what());
  }
  MapReader f = root.Map("floors");
  o.floors.position_m = f.Number("position_m", o.floors.position_m, config::kPositive);
  o.floors.force_N = f.Number("force_N", o.floors.force_N, config::kPositive);
  f.Finish();
  MapReader out = root.Map("output");
  o.recording = config::RelativeTo(path, out.String("recording", ""));
  o.modes = config::RelativeTo(path, out.String("modes", ""));
  out.Finish();
  o.duration_s = root.Number("duration_s", 0.0, config::kNonNegative);
  o.idle_stop_s = root.Number("idle_stop_s", 0.0, config::kNonNegative);
  o.status_interval_s = root.Number("status_interval_s", 1.0, config::kNonNegative);
  o.pairing_wait_s = root.Number("pairing_wait_s", o.pairing_wait_s, config::Range{0, 60, false});
  o.max_pair_skew_s = root.Number("max_pair_skew_s", o.max_pair_skew_s, config::Range{0, 10, true});
  if (root.Has("history_depth")) {
    root.Fail("history_depth",
              "the analyzer now takes reliable telemetry batches: use history_batches (batches "
              "each reader holds, 250 = 10 s at 40 ms a batch)");
  }
  o.history_batches =
      static_cast<int>(root.Integer("history_batches", o.history_batches, 2, 100000));
  o.receive_priority = static_cast<int>(root.Integer("receive_priority", 0, 0, 99));
  MapReader dash = root.Map("dashboard");
  o.dashboard = dashboard::ReadDashboard(dash, path);
  root.Finish();
  return o;
}

}  // namespace hapnet::app
