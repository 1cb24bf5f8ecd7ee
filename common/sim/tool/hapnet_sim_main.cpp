// hapnet-sim: the whole bilateral system stepped in lockstep in one process.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "hapnet/config/yaml_reader.hpp"
#include "hapnet/record/recording_csv.hpp"
#include "hapnet/sim/lockstep.hpp"

namespace {

std::string Join(const std::vector<double>& v) {
  std::ostringstream s;
  for (std::size_t i = 0; i < v.size(); ++i) s << (i ? "," : "") << v[i];
  return s.str();
}

int Run(const std::string& scenario_path, const std::string& output, double record_rate_hz,
        double duration_s, std::optional<hapnet::sim::LinkParameters> link, bool quiet) {
  const hapnet::sim::Scenario scenario = hapnet::sim::LoadScenario(scenario_path);
  hapnet::sim::LockstepSimulation sim(scenario, link);
  const int n = scenario.axes();
  const double duration = duration_s > 0 ? duration_s : scenario.duration_s();
  const auto total_cycles = static_cast<std::uint64_t>(std::llround(duration * scenario.rate_hz));
  std::uint64_t decimation = 1;
  if (record_rate_hz > 0) {
    decimation = static_cast<std::uint64_t>(std::llround(scenario.rate_hz / record_rate_hz));
    if (decimation < 1) decimation = 1;
  }
  const auto& lp = link.value_or(scenario.link);
  hapnet::record::Metadata meta{
      {"scenario", scenario.name},
      {"source", scenario.source_file},
      {"angles_deg", Join(scenario.angles_deg)},
      {"rate_hz", std::to_string(scenario.rate_hz)},
      {"record_rate_hz", std::to_string(scenario.rate_hz / static_cast<double>(decimation))},
      {"link_delay_s", std::to_string(lp.delay_s)},
      {"link_jitter_s", std::to_string(lp.jitter_s)},
      {"link_loss_rate", std::to_string(lp.loss_rate)},
      {"generator", "hapnet-sim"}};
  std::vector<std::string> extras;
  for (const char* q : {"m_i", "s_i"}) {
    for (int i = 1; i <= n; ++i) extras.push_back(q + std::to_string(i));
  }
  extras.push_back("ball_x_m");
  extras.push_back("ball_y_m");
  hapnet::record::RecordingWriter writer(output, meta, n, true, extras);
  std::vector<double> extra_values(extras.size());
  hapnet::record::RecordingRow row;

  const auto start = std::chrono::steady_clock::now();
  auto last_report = start;
  std::uint32_t status_any = 0;
  for (std::uint64_t k = 0; k < total_cycles; ++k) {
    status_any |= sim.Step();
    if (k % decimation != 0) continue;
    const auto& m = sim.master_state();
    const auto& s = sim.slave_state();
    row.t_s = sim.sample_time_s();
    row.master_position_m = m.position_m;
    row.slave_position_m = s.position_m;
    row.master_force_N = m.force_N;
    row.slave_force_N = s.force_N;
    for (int i = 0; i < n; ++i) {
      extra_values[i] = m.current_A(i);
      extra_values[n + i] = s.current_A(i);
    }
    extra_values[2 * n] = sim.slave_plant().ball_x_m();
    extra_values[2 * n + 1] = sim.slave_plant().ball_y_m();
    writer.Write(row, scenario.phases[sim.phase_index()].label, extra_values.data());
    const auto now = std::chrono::steady_clock::now();
    if (!quiet && now - last_report > std::chrono::seconds(2)) {
      last_report = now;
      std::fprintf(stderr, "hapnet-sim: %5.1f%% (t = %.2f s of %.2f s)\n",
                   100.0 * static_cast<double>(k) / static_cast<double>(total_cycles),
                   sim.time_s(), duration);
    }
  }
  writer.Close();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto& st = sim.stats();
  std::fprintf(stderr,
               "hapnet-sim: %s: %.2f s simulated at %.0f Hz (N = %d) in %.2f s wall, real-time "
               "factor %.1f; %llu cycles, current saturated in %llu (master) / %llu (slave), "
               "non-finite %llu; link lost %llu/%llu m->s, %llu/%llu s->m -> %s\n",
               scenario.name.c_str(), duration, scenario.rate_hz, n, wall, duration / wall,
               static_cast<unsigned long long>(st.cycles),
               static_cast<unsigned long long>(st.saturated_cycles_master),
               static_cast<unsigned long long>(st.saturated_cycles_slave),
               static_cast<unsigned long long>(st.non_finite_cycles),
               static_cast<unsigned long long>(st.master_to_slave.lost),
               static_cast<unsigned long long>(st.master_to_slave.sent),
               static_cast<unsigned long long>(st.slave_to_master.lost),
               static_cast<unsigned long long>(st.slave_to_master.sent), output.c_str());
  return (status_any & hapnet::control::kNonFiniteCommand) ? 3 : 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hapnet-sim: lockstep simulation of master, slave and link on one machine"};
  std::string scenario, output;
  double record_rate_hz = 0, duration_s = 0;
  double delay_s = -1, jitter_s = -1, loss = -1;
  bool quiet = false;
  app.add_option("--scenario,-s", scenario, "scenario YAML (deploy/scenarios/paper.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--output,-o", output, "recording CSV to write")->required();
  app.add_option("--record-rate", record_rate_hz, "record every k-th cycle to get this rate [Hz] "
                 "(default: every cycle)")->check(CLI::PositiveNumber);
  app.add_option("--duration", duration_s, "stop after this time [s] (default: whole scenario)")
      ->check(CLI::PositiveNumber);
  app.add_option("--delay", delay_s, "override the link's one-way delay [s]")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--jitter", jitter_s, "override the link's jitter [s]")->check(CLI::Range(0.0, 1.0));
  app.add_option("--loss", loss, "override the link's loss rate")->check(CLI::Range(0.0, 0.99));
  app.add_flag("--quiet,-q", quiet, "no progress lines");
  CLI11_PARSE(app, argc, argv);
  try {
    std::optional<hapnet::sim::LinkParameters> link;
    if (delay_s >= 0 || jitter_s >= 0 || loss >= 0) {
      link = hapnet::sim::LoadScenario(scenario).link;
      if (delay_s >= 0) link->delay_s = delay_s;
      if (jitter_s >= 0) link->jitter_s = jitter_s;
      if (loss >= 0) link->loss_rate = loss;
    }
    return Run(scenario, output, record_rate_hz, duration_s, link, quiet);
  } catch (const std::exception& e) {
    std::cerr << "hapnet-sim: error: " << e.what() << "\n";
    return 2;
  }
}
