#include "hapnet/latency/histogram.hpp"

#include <cmath>

namespace hapnet::latency {

std::size_t NearestRankIndex(double p, std::size_t count) noexcept {
  if (count == 0) return 0;
  const double rank = std::ceil(p / 100.0 * static_cast<double>(count) - 1e-9);
  if (rank <= 1.0) return 0;
  const auto k = static_cast<std::size_t>(rank) - 1;
  return k < count ? k : count - 1;
}

void LatencyHistogram::Add(std::int64_t ns) noexcept {
  if (ns < 0) ns = 0;
  std::int64_t bin = ns / 1000;
  if (bin >= kFineBins) bin = kFineBins + (ns - kFineBins * 1000LL) / 1'000'000;
  ++bins_[bin < kOverflowBin ? static_cast<std::size_t>(bin) : kOverflowBin];
  ++count_;
  if (ns > max_ns_) max_ns_ = ns;
}

std::int64_t LatencyHistogram::Percentile(double p) const noexcept {
  if (count_ == 0) return 0;
  const std::size_t target = NearestRankIndex(p, count_);
  std::uint64_t seen = 0;
  for (std::size_t i = 0; i < bins_.size(); ++i) {
    seen += bins_[i];
    if (seen > target) return i < static_cast<std::size_t>(kOverflowBin) ? BinStartNs(i) : max_ns_;
  }
  return max_ns_;
}

}  // namespace hapnet::latency
