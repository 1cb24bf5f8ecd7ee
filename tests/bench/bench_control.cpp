// Benchmarks of the control path: one control cycle of both sides (N = 5 and 16); one bilateral
// cycle of both sides (BilateralCycle::Step: observers, supervisor, law, limits) per axis and in
// the modal space (control.modal_space, N = 5 and 16); and one full lockstep cycle of the
// simulation (controllers, links and plant substeps) on paper.yaml.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "hapnet/control/bilateral_cycle.hpp"
#include "hapnet/control/side_controller.hpp"
#include "hapnet/modal/types.hpp"
#include "hapnet/sim/lockstep.hpp"
#include "hapnet/sim/scenario.hpp"

namespace {

using hapnet::AxisVector;
using hapnet::control::ControlConfig;
using hapnet::control::Side;
using hapnet::control::SideController;

const std::string kPaperScenario = std::string(HAPNET_SCENARIO_DIR) + "/paper.yaml";

// Length of the input tables: 1000 cycles = 0.1 s at 10 kHz, an integer number of periods of
// every input signal, so wrapping around is seamless and the observers never see a jump.
constexpr int kTableLength = 1000;

/// Encoder positions of both sides over one table period: a grasp of about 10 mm with a 10 Hz,
/// 1 mm oscillation, a different phase per finger; the slave trails the master by a few cycles
/// and presses 0.1 mm less (the ball's indentation), quantised like a 10 nm encoder.
struct ControlInputs {
  std::vector<AxisVector> master, slave;
};

ControlInputs MakeControlInputs(int axes) {
  ControlInputs in;
  in.master.reserve(kTableLength);
  in.slave.reserve(kTableLength);
  const double w = 2.0 * std::numbers::pi * 10.0 / 10000.0;  // 10 Hz at 10 kHz, rad per cycle
  const auto quantise = [](double x) { return std::round(x / 1e-8) * 1e-8; };
  for (int k = 0; k < kTableLength; ++k) {
    AxisVector m(axes), s(axes);
    for (int i = 0; i < axes; ++i) {
      const double phase = 0.7 * i;
      const double tk = static_cast<double>(k);
      m(i) = quantise(0.010 + 0.001 * std::sin(w * tk + phase) + 0.0002 * std::sin(3 * w * tk));
      s(i) = quantise(0.0099 + 0.001 * std::sin(w * (tk - 3.0) + phase) +
                      0.0002 * std::sin(3 * w * (tk - 3.0)));
    }
    in.master.push_back(m);
    in.slave.push_back(s);
  }
  return in;
}

/// One control cycle of both sides: master Observe(), slave Observe(), then each side's
/// Command() against the other's freshly published state. Inputs change every iteration.
void BM_ControlCycle(benchmark::State& state) {
  const int axes = static_cast<int>(state.range(0));
  const ControlConfig config;  // Table 1 of the paper, as in paper.yaml
  SideController master(Side::kMaster, axes, config);
  SideController slave(Side::kSlave, axes, config);
  const ControlInputs in = MakeControlInputs(axes);
  master.Reset(in.master[0]);
  slave.Reset(in.slave[0]);
  AxisVector master_current = AxisVector::Zero(axes);
  AxisVector slave_current = AxisVector::Zero(axes);
  std::uint32_t status = 0;
  std::size_t k = 0;
  for (auto _ : state) {
    const auto& ms = master.Observe(in.master[k]);
    const auto& ss = slave.Observe(in.slave[k]);
    status |= master.Command(ss, 1.0, master_current);
    status |= slave.Command(ms, 1.0, slave_current);
    benchmark::DoNotOptimize(master_current.data());
    benchmark::DoNotOptimize(slave_current.data());
    benchmark::ClobberMemory();
    if (++k == in.master.size()) k = 0;
  }
  benchmark::DoNotOptimize(status);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
  state.SetLabel("both sides, N=" + std::to_string(axes));
  if (status & hapnet::control::kNonFiniteCommand) state.SkipWithError("non-finite command");
}
BENCHMARK(BM_ControlCycle)->Arg(5)->Arg(16);

/// One bilateral cycle of both sides (BilateralCycle::Step, coupled), each against the other's
/// state of the previous cycle: range(0) axes at uniform angles, range(1) 0 per axis, 1 in the
/// modal space with every mode named (a0 soft, a1 and b1 stiff, the rest position only: every
/// role's path runs).
void BM_BilateralCycle(benchmark::State& state) {
  using namespace hapnet::control;
  const int axes = static_cast<int>(state.range(0));
  const bool modal = state.range(1) != 0;
  CycleConfig c;
  c.axes = axes;
  c.control.period_s = 1e-4;
  c.watchdog.ramp_in_s = 0.01;
  for (int i = 0; i < axes; ++i) c.angles_rad.push_back(2.0 * std::numbers::pi * i / axes);
  if (modal) {
    ModalControlConfig& m = c.control.modal;
    m.enabled = true;
    for (int j = 0; j < axes; ++j) {
      m.named[static_cast<std::size_t>(j)] = true;
      ModeSetting& s = m.modes[static_cast<std::size_t>(j)];
      if (j == 0) {
        s.kp_per_s2 = 2500.0;
        s.kv_per_s = 100.0;
        s.kf_m_per_s2_N = 2.0;
      } else if (j <= 2) {
        s.kp_per_s2 = 4e4;
        s.kv_per_s = 400.0;
      } else {
        s.role = ModeRole::kPosition;
      }
    }
  }
  c.side = Side::kMaster;
  BilateralCycle master(c);
  c.side = Side::kSlave;
  BilateralCycle slave(c);
  const ControlInputs in = MakeControlInputs(axes);
  master.Reset(in.master[0]);
  slave.Reset(in.slave[0]);
  SideState master_sent = master.local(), slave_sent = slave.local();
  PeerView to_master, to_slave;
  for (PeerView* v : {&to_master, &to_slave}) {
    v->age_s = 1e-4;
    v->new_sample = true;
    v->since_arrival_s = 0.0;
  }
  to_master.state = &slave_sent;
  to_slave.state = &master_sent;
  std::size_t k = 0;
  std::uint64_t cycle = 0;
  std::uint32_t status = 0;
  const auto step = [&] {
    const double t_s = static_cast<double>(cycle) * 1e-4;
    to_master.sequence = to_slave.sequence = ++cycle;
    status |= master.Step(t_s, in.master[k], false, to_master).control_status;
    status |= slave.Step(t_s, in.slave[k], false, to_slave).control_status;
    master_sent = master.local();
    slave_sent = slave.local();
    if (++k == in.master.size()) k = 0;
  };
  for (int warm_up = 0; warm_up < 1000; ++warm_up) step();  // through the 10 ms ramp-in
  for (auto _ : state) {
    step();
    benchmark::DoNotOptimize(master_sent.current_A.data());
    benchmark::DoNotOptimize(slave_sent.current_A.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
  state.SetLabel(std::string(modal ? "modal space" : "per axis") +
                 ", both sides, N=" + std::to_string(axes));
  if (status & kNonFiniteCommand) state.SkipWithError("non-finite command");
  if (master.state() != CouplingState::kCoupled) {
    state.SkipWithError((std::string("not coupled: ") + SafeReasonName(master.reason()) +
                         " state " + std::to_string(static_cast<int>(master.state())) + " after " +
                         std::to_string(cycle))
                            .c_str());
  }
}
BENCHMARK(BM_BilateralCycle)->ArgNames({"N", "modal"})->ArgsProduct({{5, 16}, {0, 1}});

/// Builds the paper simulation and steps it (untimed) to @p start_s.
void StartSimulation(std::optional<hapnet::sim::LockstepSimulation>& sim,
                     const hapnet::sim::Scenario& scenario, double start_s) {
  sim.emplace(scenario);
  const auto start_cycles = static_cast<std::uint64_t>(std::llround(start_s * scenario.rate_hz));
  while (sim->cycle() < start_cycles) sim->Step();
}

/// One full lockstep cycle (both controllers, both link directions, both plants with their
/// substeps) of paper.yaml, starting at @p range(0) ms into the scenario: 0 is free motion in
/// the air, 12500 the horizontal manipulation of the grasped ball (contact forces active). At the
/// end of the scenario the simulation restarts (untimed).
void BM_LockstepStep(benchmark::State& state) {
  const hapnet::sim::Scenario scenario = hapnet::sim::LoadScenario(kPaperScenario);
  const double start_s = static_cast<double>(state.range(0)) / 1000.0;
  const auto end_cycles =
      static_cast<std::uint64_t>(std::llround(scenario.duration_s() * scenario.rate_hz));
  std::optional<hapnet::sim::LockstepSimulation> sim;
  StartSimulation(sim, scenario, start_s);
  std::uint32_t status = 0;
  for (auto _ : state) {
    status |= sim->Step();
    benchmark::DoNotOptimize(sim->master_state().current_A.data());
    if (sim->cycle() >= end_cycles) {
      state.PauseTiming();
      StartSimulation(sim, scenario, start_s);
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
  // Simulated seconds per second of measured time, i.e. the real-time factor: shown as
  // "sim_s=F/s" (a rate counter is divided by the measured time).
  state.counters["sim_s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * scenario.period_s(), benchmark::Counter::kIsRate);
  state.SetLabel(scenario.name + ", N=" + std::to_string(scenario.axes()) + ", " +
                 std::to_string(scenario.substeps) + " substeps");
  if (status & hapnet::control::kNonFiniteCommand) state.SkipWithError("non-finite command");
}
BENCHMARK(BM_LockstepStep)->ArgName("start_ms")->Arg(0)->Arg(12500);

}  // namespace

BENCHMARK_MAIN();
