// hapnet-sim: the whole bilateral system stepped in lockstep in one process.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "hapnet/config/yaml_reader.hpp"
#include "hapnet/modal/dfs.hpp"
#include "hapnet/record/recording_csv.hpp"
#include "hapnet/sim/lockstep.hpp"
#include "hapnet/sim/recorder.hpp"
#include "hapnet/sim/sweep.hpp"

namespace {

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
  const double record_rate = scenario.rate_hz / static_cast<double>(decimation);
  hapnet::sim::LockstepRecorder recorder(scenario, link.value_or(scenario.link), record_rate,
                                         output);

  const std::uint64_t sent0_m2s = sim.stats().master_to_slave.sent;
  const std::uint64_t sent0_s2m = sim.stats().slave_to_master.sent;
  const auto start = std::chrono::steady_clock::now();
  auto last_report = start;
  std::uint32_t status_any = 0;
  for (std::uint64_t k = 0; k < total_cycles; ++k) {
    status_any |= sim.Step();
    if (k % decimation != 0) continue;
    recorder.Write(sim);
    const auto now = std::chrono::steady_clock::now();
    if (!quiet && now - last_report > std::chrono::seconds(2)) {
      last_report = now;
      std::fprintf(stderr, "hapnet-sim: %5.1f%% (t = %.2f s of %.2f s)\n",
                   100.0 * static_cast<double>(k) / static_cast<double>(total_cycles), sim.time_s(),
                   duration);
    }
  }
  recorder.Close();
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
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
  // Per direction, as the nodes count them: what the deadband (link.deadband) let through.
  const double run_s = static_cast<double>(st.cycles) / scenario.rate_hz;
  std::fprintf(
      stderr,
      "hapnet-sim: samples sent a second: master->slave %.0f, slave->master %.0f, of "
      "%.0f cycles a second (deadband %s)\n",
      static_cast<double>(st.master_to_slave.sent - sent0_m2s) / run_s,
      static_cast<double>(st.slave_to_master.sent - sent0_s2m) / run_s, scenario.rate_hz,
      scenario.deadband.enabled
          ? (std::string(hapnet::control::DeadbandSpaceName(scenario.deadband.space)) + ", " +
             hapnet::control::DeadbandReconstructionName(scenario.deadband.reconstruction))
                .c_str()
          : "off");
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
  app.add_option("--output,-o", output, "recording CSV to write");
  std::string sweep_delays, sweep_losses, sweep_output;
  app.add_option("--sweep-delays-ms", sweep_delays,
                 "sweep: one-way delays in ms, comma-separated (e.g. 0,1,2,5,10,20,50)");
  app.add_option("--sweep-losses", sweep_losses,
                 "sweep: loss rates, comma-separated (e.g. 0,0.05,0.1,0.2)");
  std::string sweep_jitters = "0";
  app.add_option("--sweep-jitters-ms", sweep_jitters,
                 "sweep: uniform jitters in ms, comma-separated (default 0)");
  app.add_option("--sweep-output", sweep_output,
                 "sweep: CSV to write (delay, loss, RMS errors, THD, stable)");
  app.add_option("--record-rate", record_rate_hz,
                 "record every k-th cycle to get this rate [Hz] "
                 "(default: every cycle)")
      ->check(CLI::PositiveNumber);
  app.add_option("--duration", duration_s, "stop after this time [s] (default: whole scenario)")
      ->check(CLI::PositiveNumber);
  app.add_option("--delay", delay_s, "override the link's one-way delay [s]")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--jitter", jitter_s, "override the link's jitter [s]")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--loss", loss, "override the link's loss rate")->check(CLI::Range(0.0, 0.99));
  app.add_flag("--quiet,-q", quiet, "no progress lines");
  CLI11_PARSE(app, argc, argv);
  try {
    if (!sweep_output.empty() || !sweep_delays.empty() || !sweep_losses.empty()) {
      if (sweep_output.empty() || sweep_delays.empty() || sweep_losses.empty()) {
        throw std::invalid_argument(
            "a sweep needs --sweep-delays-ms, --sweep-losses and --sweep-output");
      }
      const auto scenario_data = hapnet::sim::LoadScenario(scenario);
      std::vector<double> delays = hapnet::modal::ParseAnglesDeg(sweep_delays);
      for (double& d : delays) {
        if (d < 0 || d > 1000) throw std::invalid_argument("sweep delay out of 0..1000 ms");
        d *= 1e-3;
      }
      const std::vector<double> losses = hapnet::modal::ParseAnglesDeg(sweep_losses);
      for (double l : losses) {
        if (l < 0 || l >= 1) throw std::invalid_argument("sweep loss rates must be in [0, 1)");
      }
      const auto start = std::chrono::steady_clock::now();
      std::vector<double> jitters = hapnet::modal::ParseAnglesDeg(sweep_jitters);
      for (double& j : jitters) {
        if (j < 0 || j > 1000) throw std::invalid_argument("sweep jitter out of 0..1000 ms");
        j *= 1e-3;
      }
      const auto points =
          hapnet::sim::RunSweep(scenario_data, delays, losses, 10, duration_s, jitters);
      std::ofstream out(sweep_output);
      out << "# scenario: " << scenario_data.name << "\n# angles_deg: ";
      for (std::size_t i = 0; i < scenario_data.angles_deg.size(); ++i) {
        out << (i ? "," : "") << scenario_data.angles_deg[i];
      }
      out << "\n" << hapnet::sim::SweepCsv(points);
      if (!out) throw std::runtime_error(sweep_output + ": cannot write");
      std::cout << hapnet::sim::SweepCsv(points);
      std::fprintf(stderr, "hapnet-sim: sweep of %zu points in %.1f s -> %s\n", points.size(),
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(),
                   sweep_output.c_str());
      return 0;
    }
    if (output.empty()) throw std::invalid_argument("--output is required (or a sweep)");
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
