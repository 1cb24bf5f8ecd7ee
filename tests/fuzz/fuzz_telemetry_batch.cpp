// libFuzzer: the analyzer's acceptance of arbitrary telemetry batches (what a participant with
// valid credentials could publish on <prefix>slave_telemetry): ValidateTelemetryBatch, then the
// per-record analysis the live analyzer runs on what it accepts. An accepted batch holds only
// finite values of the expected side and N, in increasing sequence, with phase labels fit for a
// CSV cell and a label for every phase index; its analysis never crashes.
#include <array>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "hapnet/analysis/offline.hpp"
#include "hapnet/dds/telemetry.hpp"

using namespace hapnet;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  constexpr int kAxes = 5;
  if (size < 5) return 0;
  // Header: side, axes, the claimed counts of records, values and phase labels; the rest fills
  // the records, the values and then the labels.
  hapnet_msg_TelemetryBatch b{};
  b.side = data[0];
  b.axes = data[1];
  const std::uint32_t records = data[2] % 40;
  const std::uint32_t values = static_cast<std::uint32_t>(data[3]) * 2;
  std::vector<hapnet_msg_TelemetryRecord> rec(records);
  std::vector<double> val(values);
  const std::uint32_t label_count = data[4] % 8;
  std::vector<std::array<char, 32>> labels(label_count);
  std::size_t at = 5;
  const auto take = [&](void* out, std::size_t n) {
    const std::size_t k = at < size ? std::min(n, size - at) : 0;
    std::memcpy(out, data + at, k);
    at += k;
  };
  for (auto& r : rec) take(&r, sizeof r);
  for (auto& v : val) take(&v, sizeof v);
  for (auto& l : labels) take(l.data(), l.size());
  b.records = {records, records, rec.data(), false};
  b.axis_values = {values, values, val.data(), false};
  b.phase_labels = {label_count, label_count, reinterpret_cast<char(*)[32]>(labels.data()), false};
  if (!dds::ValidateTelemetryBatch(b, 1, kAxes).empty()) return 0;
  if (b.side != 1 || b.axes != kAxes || values != records * 4 * kAxes) std::abort();
  static const std::vector<double> kAngles{-100, 25, 70, 110, 150};
  static const analysis::PairAnalyzer analyzer(modal::DfsTransform::FromDegrees(kAngles),
                                               modal::IndexFloors{});
  record::RecordingRow row;
  row.master_position_m = AxisVector::Constant(kAxes, 0.01);
  row.master_force_N = AxisVector::Constant(kAxes, 0.1);
  row.slave_position_m.resize(kAxes);
  row.slave_force_N.resize(kAxes);
  analysis::PairModes pm;
  for (const auto& l : labels) {
    const std::size_t len = strnlen(l.data(), l.size());
    if (len == 0 || len == l.size()) std::abort();  // empty or unterminated, accepted
    for (std::size_t i = 0; i < len; ++i) {
      const char ch = l[i];
      if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '_' && ch != '-') std::abort();
    }
  }
  for (std::uint32_t k = 0; k < records; ++k) {
    if (k > 0 && rec[k].sequence_number <= rec[k - 1].sequence_number) std::abort();
    if (rec[k].phase != link::kNoPhase && rec[k].phase >= label_count) std::abort();
    const double* v = val.data() + k * 4 * kAxes;
    for (int i = 0; i < 4 * kAxes; ++i) {
      if (!std::isfinite(v[i])) std::abort();  // a non-finite value was accepted
    }
    for (int i = 0; i < kAxes; ++i) {
      row.slave_position_m(i) = v[i];
      row.slave_force_N(i) = v[2 * kAxes + i];
    }
    analyzer.Analyze(row, pm);
  }
  return 0;
}
