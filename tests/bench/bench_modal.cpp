// Benchmarks of the spatial modal analysis per sample: DFS forward transform alone, and the
// whole per-side analysis (DFS of x and f, THD and content rates of both), for N = 5 (the
// paper's non-uniform hand) and N = 16 (the largest supported, a near-uniform ring).
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include "hapnet/modal/dfs.hpp"
#include "hapnet/modal/indices.hpp"
#include "hapnet/modal/types.hpp"

namespace {

using hapnet::AxisVector;
using hapnet::modal::DfsTransform;
using hapnet::modal::ModalAnalyzer;
using hapnet::modal::SideModes;

constexpr std::size_t kTableLength = 1024;

/// Actuator angles in degrees: the paper's five fingers, or N around a ring at 360/N spacing,
/// each nudged by a few degrees so the layout is not exactly uniform.
std::vector<double> AnglesDeg(int axes) {
  if (axes == 5) return {-100.0, 25.0, 70.0, 110.0, 150.0};
  std::vector<double> angles;
  const double spacing = 360.0 / axes;
  for (int k = 0; k < axes; ++k) angles.push_back(spacing * k + 3.0 * std::sin(1.7 * k));
  return angles;
}

/// Positions ([m]) and forces ([N]) of one side, varying sample by sample: a grasp with a
/// drifting per-finger spread, forces around 1 N of either sign per finger, a few free-motion
/// samples with almost no force (below the floor, NaN indices) mixed in.
struct ModalInputs {
  std::vector<AxisVector> x, f;
};

ModalInputs MakeModalInputs(int axes) {
  ModalInputs in;
  in.x.reserve(kTableLength);
  in.f.reserve(kTableLength);
  for (std::size_t k = 0; k < kTableLength; ++k) {
    const double t = static_cast<double>(k) / static_cast<double>(kTableLength);
    AxisVector x(axes), f(axes);
    for (int i = 0; i < axes; ++i) {
      const double phase = 2.0 * std::numbers::pi * (t + 0.37 * i);
      x(i) = 0.012 + 0.002 * std::sin(phase) + 0.0005 * std::cos(3.0 * phase);
      f(i) = (k % 64 == 0) ? 1e-4 * std::sin(phase) : 1.0 + 0.8 * std::sin(phase + 0.5 * i);
    }
    in.x.push_back(x);
    in.f.push_back(f);
  }
  return in;
}

/// DFS + THD + content rates of one side for one sample (ModalAnalyzer::Analyze).
void BM_ModalAnalyze(benchmark::State& state) {
  const int axes = static_cast<int>(state.range(0));
  const ModalAnalyzer analyzer(DfsTransform::FromDegrees(AnglesDeg(axes)));
  const ModalInputs in = MakeModalInputs(axes);
  SideModes out;
  std::size_t k = 0;
  for (auto _ : state) {
    analyzer.Analyze(in.x[k], in.f[k], out);
    benchmark::DoNotOptimize(out.force_modes_N.data());
    benchmark::DoNotOptimize(out.content_force.data());
    benchmark::DoNotOptimize(out.thd_force);
    benchmark::ClobberMemory();
    k = (k + 1) % kTableLength;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
  state.SetLabel("one side (x and f), N=" + std::to_string(axes));
}
BENCHMARK(BM_ModalAnalyze)->ArgName("N")->Arg(5)->Arg(16);

/// DfsTransform::Forward() alone: modes = T_N r for one vector.
void BM_DfsForward(benchmark::State& state) {
  const int axes = static_cast<int>(state.range(0));
  const DfsTransform dfs = DfsTransform::FromDegrees(AnglesDeg(axes));
  const ModalInputs in = MakeModalInputs(axes);
  AxisVector modes(axes);
  std::size_t k = 0;
  for (auto _ : state) {
    dfs.Forward(in.x[k], modes);
    benchmark::DoNotOptimize(modes.data());
    benchmark::ClobberMemory();
    k = (k + 1) % kTableLength;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
  state.SetLabel("N=" + std::to_string(axes));
}
BENCHMARK(BM_DfsForward)->ArgName("N")->Arg(5)->Arg(16);

}  // namespace

BENCHMARK_MAIN();
