// What the live analyzer's thread spends per paired cycle at N = 5: the recording's row, the
// modal analysis of both sides, the phase summary, the dashboard, and all of them together (what
// RunLive does per pair). Rows vary as a run's do (ten significant digits in every value).
#include <benchmark/benchmark.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "hapnet/analysis/offline.hpp"
#include "hapnet/analysis/summary.hpp"
#include "hapnet/dashboard/dashboard.hpp"
#include "hapnet/record/recording_csv.hpp"

namespace {

constexpr int kAxes = 5;
constexpr int kRows = 1024;  // distinct rows, cycled

const std::vector<double>& Angles() {
  static const std::vector<double> a{-100, 25, 70, 110, 150};
  return a;
}

std::vector<hapnet::record::RecordingRow> Rows() {
  std::vector<hapnet::record::RecordingRow> rows(kRows);
  for (int k = 0; k < kRows; ++k) {
    auto& r = rows[static_cast<std::size_t>(k)];
    r.t_s = 1e-4 * k + 3.0;
    r.master_position_m.resize(kAxes);
    r.slave_position_m.resize(kAxes);
    r.master_force_N.resize(kAxes);
    r.slave_force_N.resize(kAxes);
    for (int i = 0; i < kAxes; ++i) {
      const double ph = 0.37 * i + 1e-3 * k;
      r.master_position_m(i) = 4.1e-3 * std::sin(ph) + 1.3e-6 * std::cos(7 * ph);
      r.slave_position_m(i) = r.master_position_m(i) - 2.7e-7 * std::sin(3 * ph);
      r.master_force_N(i) = 1.7 * std::cos(ph) + 0.013 * std::sin(11 * ph);
      r.slave_force_N(i) = -r.master_force_N(i) + 0.021 * std::cos(5 * ph);
    }
  }
  return rows;
}

void Extras(const hapnet::record::RecordingRow& row, int k, double* e) {
  e[0] = 100000.0 + k;
  e[1] = 99990.0 + k;
  e[2] = 2.5e-5 * std::sin(row.t_s);
  e[3] = 1.0;
  e[4] = 1.0;
}

void BM_RecordingRow(benchmark::State& state) {
  const auto rows = Rows();
  std::string out;
  out.reserve(1 << 16);
  const std::string_view phase = "grasp";
  double extras[hapnet::record::kPairExtraColumns];
  int k = 0;
  for (auto _ : state) {
    const auto& r = rows[static_cast<std::size_t>(k)];
    Extras(r, k, extras);
    hapnet::record::AppendRow(out, r, kAxes, &phase, extras, hapnet::record::kPairExtraColumns);
    if (out.size() > (1 << 15)) out.clear();
    k = (k + 1) % kRows;
  }
  benchmark::DoNotOptimize(out.data());
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_RecordingRow);

// One value of a row as the recording writes it (%.10g), against std::to_chars.
void BM_FormatNumber(benchmark::State& state) {
  const auto rows = Rows();
  const bool fast = state.range(0) != 0;
  char buf[64];
  int k = 0, i = 0;
  for (auto _ : state) {
    const auto& r = rows[static_cast<std::size_t>(k)];
    const double v = (i & 1) ? r.master_force_N(i >> 1) : r.master_position_m(i >> 1);
    char* end = fast ? hapnet::record::FormatG10(buf, v)
                     : std::to_chars(buf, buf + 64, v, std::chars_format::general, 10).ptr;
    benchmark::DoNotOptimize(end);
    if (++i == 2 * kAxes) {
      i = 0;
      k = (k + 1) % kRows;
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_FormatNumber)->ArgName("fast")->Arg(0)->Arg(1);

void BM_PairAnalyze(benchmark::State& state) {
  const auto rows = Rows();
  hapnet::analysis::PairAnalyzer an(hapnet::modal::DfsTransform::FromDegrees(Angles()), {});
  hapnet::analysis::PairModes pm;
  int k = 0;
  for (auto _ : state) {
    an.Analyze(rows[static_cast<std::size_t>(k)], pm);
    benchmark::DoNotOptimize(pm.slave.thd_force);
    k = (k + 1) % kRows;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PairAnalyze);

hapnet::dashboard::Layout DashLayout(const hapnet::analysis::PairAnalyzer& an) {
  hapnet::dashboard::Layout l;
  l.angles_deg = Angles();
  l.mode_names = an.transform().mode_names();
  l.phase_labels = {"free", "grasp"};
  return l;
}

// Everything RunLive does per pair, with @p what: 1 the recording (a file under /tmp), 2 the
// summary, 4 the dashboard (no browser; a frame at the default 25 Hz).
void BM_AnalyzerPair(benchmark::State& state) {
  const int what = static_cast<int>(state.range(0));
  const auto rows = Rows();
  hapnet::analysis::PairAnalyzer an(hapnet::modal::DfsTransform::FromDegrees(Angles()), {});
  const auto path = std::filesystem::temp_directory_path() / "hapnet-bench-analyzer.csv";
  std::optional<hapnet::record::RecordingWriter> rec;
  if (what & 1) {
    rec.emplace(path.string(), hapnet::record::Metadata{}, kAxes, true,
                hapnet::record::PairExtraColumns());
  }
  std::optional<hapnet::analysis::PhaseSummary> summary;
  if (what & 2) summary.emplace(an.transform().mode_names());
  std::optional<hapnet::dashboard::Dashboard> dash;
  if (what & 4) {
    hapnet::dashboard::DashboardOptions o;
    o.port = 0;
    dash.emplace(o, DashLayout(an));
  }
  hapnet::analysis::PairModes pm;
  const std::string labels[2] = {"free", "grasp"};
  double extras[hapnet::record::kPairExtraColumns];
  int k = 0;
  std::int64_t n = 0;
  for (auto _ : state) {
    const auto& r = rows[static_cast<std::size_t>(k)];
    const std::string& label = labels[(n >> 14) & 1];
    Extras(r, k, extras);
    an.Analyze(r, pm);
    if (rec) rec->Write(r, label, extras);
    if (summary) summary->Add(r, label, pm);
    if (dash) dash->FeedPair(r, label, pm, extras);
    // The analyzer's wakeup every 200 pairs (10 ms at 10 kHz).
    if (++n % 200 == 0) {
      if (rec) rec->FlushIfDue();
      if (dash) dash->FlushPending();
    }
    k = (k + 1) % kRows;
  }
  if (rec) rec->Close();
  std::filesystem::remove(path);
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_AnalyzerPair)
    ->ArgName("what")
    ->Arg(0)   // the modal analysis alone
    ->Arg(1)   // + the recording
    ->Arg(2)   // + the summary
    ->Arg(4)   // + the dashboard
    ->Arg(7);  // all, as the demo's analyzer

}  // namespace
BENCHMARK_MAIN();
