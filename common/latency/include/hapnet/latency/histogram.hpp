#pragma once
/// @file
/// Durations in fixed 1 us bins, and the one percentile definition of hapnet (nearest rank),
/// shared by the loop histograms, the node statistics and the latency reports. Nothing here
/// implements an equation of Shimono, Hatta and Motoi (2013), which assumes an ideal link.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace hapnet::latency {

/// 0-based index of the @p p-th percentile (0..100) of @p count sorted values by the nearest-rank
/// method: the smallest value with at least p % of the values at or below it. @p p in [%].
/// No equation of the paper. Never throws; 0 when @p count is 0.
std::size_t NearestRankIndex(double p, std::size_t count) noexcept;

/// Histogram of durations in 1 us bins up to 20 ms, plus an overflow bin. No allocation after
/// construction; Add() is wait-free. No equation of the paper.
class LatencyHistogram {
 public:
  /// Number of 1 us bins (20 ms); bins() has one more, the overflow bin.
  static constexpr int kBins = 20000;
  LatencyHistogram() : bins_(kBins + 1, 0) {}
  /// Counts one duration @p ns ([ns]); negative values count as 0, >= 20 ms as overflow.
  void Add(std::int64_t ns) noexcept;
  /// Number of durations added.
  std::uint64_t count() const noexcept { return count_; }
  /// Largest duration added (0 if none). Unit: [ns].
  std::int64_t max_ns() const noexcept { return max_ns_; }
  /// The @p p-th percentile (0..100), at bin resolution (1 us). Unit: [ns].
  std::int64_t Percentile(double p) const noexcept;
  /// Counts per bin: bin i holds [i, i + 1) us; the last (index kBins) the overflow.
  const std::vector<std::uint64_t>& bins() const noexcept { return bins_; }

 private:
  std::vector<std::uint64_t> bins_;
  std::uint64_t count_ = 0;
  std::int64_t max_ns_ = 0;
};

}  // namespace hapnet::latency
