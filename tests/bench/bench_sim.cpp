// Benchmarks of the whole simulation, the in-process equivalent of `hapnet-sim`: build the
// lockstep simulation of paper.yaml and step it through the whole scenario, with and without
// writing the recording CSV every cycle. Reports realtime_factor = simulated s / wall s.
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "hapnet/record/recording_csv.hpp"
#include "hapnet/sim/lockstep.hpp"
#include "hapnet/sim/recorder.hpp"
#include "hapnet/sim/scenario.hpp"

namespace {

const std::string kPaperScenario = std::string(HAPNET_SCENARIO_DIR) + "/paper.yaml";

/// A recording file in the temporary directory ($TMPDIR), removed on destruction.
struct TempFile {
  std::filesystem::path path = std::filesystem::temp_directory_path() /
                               ("hapnet-bench-rec-" + std::to_string(::getpid()) + ".csv");
  ~TempFile() {
    std::error_code ec;
    std::filesystem::remove(path, ec);
  }
};

/// Runs paper.yaml for @p duration_s (0: the whole scenario) per iteration, optionally writing
/// the recording every cycle. The timed part is what hapnet-sim times: construction of the
/// simulation is included (it is tiny), loading the YAML is not.
void BM_Sim(benchmark::State& state, double duration_s, bool record) {
  const hapnet::sim::Scenario scenario = hapnet::sim::LoadScenario(kPaperScenario);
  const double duration = duration_s > 0 ? duration_s : scenario.duration_s();
  const auto total_cycles = static_cast<std::uint64_t>(std::llround(duration * scenario.rate_hz));
  const TempFile file;
  double wall_total = 0.0;
  std::uint64_t bytes = 0;
  std::uint32_t status = 0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    {
      hapnet::sim::LockstepSimulation sim(scenario);
      std::optional<hapnet::sim::LockstepRecorder> recorder;
      if (record) recorder.emplace(scenario, scenario.link, scenario.rate_hz, file.path.string());
      for (std::uint64_t k = 0; k < total_cycles; ++k) {
        status |= sim.Step();
        if (recorder) recorder->Write(sim);
      }
      if (recorder) recorder->Close();
      benchmark::DoNotOptimize(sim.slave_plant().ball_x_m());
    }
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    state.SetIterationTime(wall);
    wall_total += wall;
    if (record) bytes += static_cast<std::uint64_t>(std::filesystem::file_size(file.path));
  }
  const double iterations = static_cast<double>(state.iterations());
  state.counters["realtime_factor"] = benchmark::Counter(iterations * duration / wall_total);
  state.counters["sim_duration_s"] = benchmark::Counter(duration);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(total_cycles));
  if (record) state.SetBytesProcessed(static_cast<std::int64_t>(bytes));
  state.SetLabel(scenario.name + (record ? ", recording every cycle" : ", no recording"));
  if (status & hapnet::control::kNonFiniteCommand) state.SkipWithError("non-finite command");
}

// The whole 23 s scenario, once: the real-time factor of `hapnet-sim` without and with the
// recording. The 1 s variants are quick (used by the bench_smoke test).
BENCHMARK_CAPTURE(BM_Sim, paper, 0.0, false)
    ->UseManualTime()
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Sim, paper_recording, 0.0, true)
    ->UseManualTime()
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Sim, paper_first_1s, 1.0, false)
    ->UseManualTime()
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Sim, paper_first_1s_recording, 1.0, true)
    ->UseManualTime()
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
