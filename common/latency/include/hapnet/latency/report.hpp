#pragma once
/// @file
/// `hapnet-analyzer latency`: the report of a latency recording written by a node
/// (`--latency-record`), or of both nodes' recordings: round trip, clock offset, one-way delays
/// when the clocks are synchronised, loss, duplicates, reordering, jitter, and the loop timing.
/// Nothing here implements an equation of Shimono, Hatta and Motoi (2013).

#include <string>
#include <vector>

namespace hapnet::latency {

/// Whether the two sides' clocks may be compared directly.
enum class ClockSync { kAuto, kSynchronised, kUnsynchronised };

/// Options of `hapnet-analyzer latency`.
struct ReportOptions {
  std::vector<std::string> inputs;      ///< One or two `--latency-record` CSVs.
  std::string output_dir;               ///< Where the CSV, JSON and text go.
  ClockSync clocks = ClockSync::kAuto;  ///< kAuto: synchronised if both ran on one host.
  int histogram_bins = 100;             ///< Equal-width bins of each round-trip histogram.
};

/// Reads the recordings, writes latency.json, latency-percentiles.csv,
/// `rtt-histogram-<side>.csv` and latency.txt into the output folder. No equation of the paper.
/// @return the text summary (times in [us]).
/// @throws std::runtime_error if @p options has not one or two inputs, or naming the file and line
///   of bad input.
/// @throws std::filesystem::filesystem_error if the output folder cannot be created.
std::string WriteReport(const ReportOptions& options);

}  // namespace hapnet::latency
