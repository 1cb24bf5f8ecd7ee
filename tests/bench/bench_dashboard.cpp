// What the dashboard costs the analyzer's thread per pair (FeedPair) and per node sample
// (FeedNode), with a frame built at the default 25 Hz; no browser connected.
#include <benchmark/benchmark.h>

#include <vector>

#include "hapnet/dashboard/dashboard.hpp"
#include "hapnet/modal/dfs.hpp"
#include "hapnet/modal/indices.hpp"

namespace {

hapnet::dashboard::Layout Layout() {
  hapnet::dashboard::Layout l;
  l.angles_deg = {-100, 25, 70, 110, 150};
  l.mode_names = {"a0", "a1", "b1", "a2", "b2"};
  l.phase_labels = {"free", "grasp"};
  return l;
}

// A pair of the paper's layout and its modes.
void SamplePair(hapnet::record::RecordingRow& row, hapnet::analysis::PairModes& pm) {
  const std::vector<double> angles{-100, 25, 70, 110, 150};
  const hapnet::modal::ModalAnalyzer an(hapnet::modal::DfsTransform::FromDegrees(angles));
  row.master_position_m = hapnet::AxisVector::LinSpaced(5, 0.011, 0.019);
  row.slave_position_m = row.master_position_m * 0.999;
  row.master_force_N = hapnet::AxisVector::LinSpaced(5, 0.1, 0.5);
  row.slave_force_N = -row.master_force_N;
  an.Analyze(row.master_position_m, row.master_force_N, pm.master);
  an.Analyze(row.slave_position_m, row.slave_force_N, pm.slave);
}

// A dashboard on any free port, and a pair to feed it.
struct Setup {
  Setup() : dash(Options(), Layout()) { SamplePair(row, pm); }
  static hapnet::dashboard::DashboardOptions Options() {
    hapnet::dashboard::DashboardOptions o;
    o.port = 0;
    return o;
  }
  hapnet::dashboard::Dashboard dash;
  hapnet::record::RecordingRow row;
  hapnet::analysis::PairModes pm;
};

void BM_FeedPairAndNode(benchmark::State& state) {
  Setup b;
  auto& [dash, row, pm] = b;
  hapnet::dashboard::NodeView node;
  node.coupling_state = 2;
  const std::string label = "grasp";
  double t = 0.0;
  for (auto _ : state) {
    t += 1e-4;
    row.t_s = t;
    const double extras[hapnet::record::kPairExtraColumns] = {t, t, 0.0, 1.0, 1.0};
    dash.FeedNode(0, node);
    dash.FeedNode(1, node);
    dash.FeedPair(row, label, pm, extras);
  }
  state.counters["frames"] = static_cast<double>(dash.frames());
}
BENCHMARK(BM_FeedPairAndNode);

// One event: a node's state change goes into the event list (full: 200 events, after many
// changes) and builds a frame at once.
void BM_Event(benchmark::State& state) {
  Setup b;
  auto& [dash, row, pm] = b;
  const double extras[hapnet::record::kPairExtraColumns] = {1, 1, 1e-5, 1.0, 1.0};
  dash.FeedPair(row, "grasp", pm, extras);
  hapnet::dashboard::NodeView node;
  std::uint8_t s = 0;
  for (int i = 0; i < 200; ++i) {
    node.coupling_state = s ^= 1;
    dash.FeedNode(0, node);
  }
  const auto before = dash.frames();
  for (auto _ : state) {
    node.coupling_state = s ^= 1;
    dash.FeedNode(0, node);
  }
  state.counters["frames"] = static_cast<double>(dash.frames() - before);
}
BENCHMARK(BM_Event);

}  // namespace
BENCHMARK_MAIN();
