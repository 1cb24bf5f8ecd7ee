#pragma once
/// @file
/// Durations in fixed bins (1 us up to 20 ms, 1 ms up to 2 s), and the one percentile definition of
/// hapnet (nearest rank), shared by the loop histograms, the node statistics and the latency
/// reports. Nothing here implements an equation of Shimono, Hatta and Motoi (2013), which assumes
/// an ideal link.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace hapnet::latency {

/// 0-based index of the @p p-th percentile (0..100) of @p count sorted values by the nearest-rank
/// method: the smallest value with at least p % of the values at or below it. @p p in [%].
/// No equation of the paper. Never throws; 0 when @p count is 0.
std::size_t NearestRankIndex(double p, std::size_t count) noexcept;

/// Histogram of durations: 1 us bins up to 20 ms, 1 ms bins from there to 2 s (a round trip
/// across a continent, or a stalled host), plus an overflow bin. No allocation after
/// construction; Add() is wait-free. No equation of the paper.
class LatencyHistogram {
 public:
  /// Number of 1 us bins, [0, 20 ms).
  static constexpr int kFineBins = 20000;
  /// Number of 1 ms bins after them, [20 ms, 2 s).
  static constexpr int kCoarseBins = 1980;
  /// Index of the overflow bin (>= 2 s); bins() has kOverflowBin + 1 entries.
  static constexpr int kOverflowBin = kFineBins + kCoarseBins;
  LatencyHistogram() : bins_(kOverflowBin + 1, 0) {}
  /// Start of bin @p i (0..kOverflowBin): bin i holds [BinStartNs(i), BinStartNs(i + 1)), the
  /// overflow bin [2 s, inf). Unit: [ns].
  static constexpr std::int64_t BinStartNs(std::size_t i) noexcept {
    return i <= static_cast<std::size_t>(kFineBins)
               ? static_cast<std::int64_t>(i) * 1000
               : kFineBins * 1000LL + static_cast<std::int64_t>(i - kFineBins) * 1'000'000;
  }
  /// Counts one duration @p ns ([ns]); negative values count as 0, >= 2 s as overflow.
  void Add(std::int64_t ns) noexcept;
  /// Number of durations added.
  std::uint64_t count() const noexcept { return count_; }
  /// Largest duration added (0 if none). Unit: [ns].
  std::int64_t max_ns() const noexcept { return max_ns_; }
  /// The @p p-th percentile (0..100), as the start of its bin (1 us resolution below 20 ms,
  /// 1 ms up to 2 s), or max_ns() when it lies in the overflow bin. Unit: [ns].
  std::int64_t Percentile(double p) const noexcept;
  /// Counts per bin, bin i for [BinStartNs(i), BinStartNs(i + 1)).
  const std::vector<std::uint64_t>& bins() const noexcept { return bins_; }

 private:
  std::vector<std::uint64_t> bins_;
  std::uint64_t count_ = 0;
  std::int64_t max_ns_ = 0;
};

}  // namespace hapnet::latency
