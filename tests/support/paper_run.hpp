// Test support: runs a scenario in the lockstep simulation and summarises it as the analyzer
// does (PhaseSummary), analysing every stride-th cycle. Header-only; for physics tests.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "hapnet/analysis/offline.hpp"
#include "hapnet/sim/lockstep.hpp"

namespace hapnet::test {

/// Called for every analysed row with its phase label and modes.
using RowVisitor = std::function<void(const std::string& label, const analysis::PairModes&)>;

/// Simulates @p scenario whole and summarises every @p stride-th cycle (10: 1 kHz at 10 kHz).
inline analysis::PhaseSummary SimulateAndSummarise(const sim::Scenario& scenario, int stride = 10,
                                                   const RowVisitor& visit = {}) {
  sim::LockstepSimulation s(scenario);
  analysis::PairAnalyzer analyzer(modal::DfsTransform::FromDegrees(scenario.angles_deg),
                                  modal::IndexFloors{});
  analysis::PhaseSummary summary(analyzer.transform().mode_names());
  record::RecordingRow row;
  analysis::PairModes modes;
  const auto cycles = static_cast<std::uint64_t>(scenario.duration_s() * scenario.rate_hz);
  for (std::uint64_t k = 0; k < cycles; ++k) {
    s.Step();
    if (k % static_cast<std::uint64_t>(stride) != 0) continue;
    row.t_s = s.sample_time_s();
    row.master_position_m = s.master_state().position_m;
    row.slave_position_m = s.slave_state().position_m;
    row.master_force_N = s.master_state().force_N;
    row.slave_force_N = s.slave_state().force_N;
    analyzer.Analyze(row, modes);
    const std::string& label = scenario.phases[s.phase_index()].label;
    summary.Add(row, label, modes);
    if (visit) visit(label, modes);
  }
  return summary;
}

/// The scenario file @p name of deploy/scenarios.
inline sim::Scenario PaperScenario(const std::string& name) {
  return sim::LoadScenario(std::string(HAPNET_SCENARIO_DIR) + "/" + name);
}

}  // namespace hapnet::test
