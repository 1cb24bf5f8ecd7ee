#include "hapnet/latency/latency.hpp"

#include "hapnet/latency/histogram.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace hapnet::latency {

EchoResult ComputeEcho(const EchoTimestamps& t) noexcept {
  EchoResult r;
  r.round_trip = (t.t4 - t.t1) - (t.t3 - t.t2);
  r.offset = ((t.t2 - t.t1) + (t.t3 - t.t4)) / 2;
  r.forward = t.t2 - t.t1;
  r.backward = t.t4 - t.t3;
  return r;
}

void StreamStats::Add(std::uint64_t seq, std::int64_t send_ns, std::int64_t receive_ns) {
  ++received_;
  if (!any_) {
    any_ = true;
    first_ = highest_ = seq;
  }
  if (seq < first_) {
    // An older sample than the first one seen: widen the window.
    std::vector<std::uint64_t> widened;
    const std::uint64_t shift = first_ - seq;
    widened.assign(seen_.size() + shift / 64 + 2, 0);
    for (std::uint64_t i = 0; i < seen_.size() * 64; ++i) {
      if (seen_[i / 64] >> (i % 64) & 1u) widened[(i + shift) / 64] |= 1ull << ((i + shift) % 64);
    }
    seen_.swap(widened);
    first_ = seq;
  }
  const std::uint64_t index = seq - first_;
  if (index / 64 >= seen_.size()) seen_.resize(index / 64 + 1, 0);
  const bool seen = (seen_[index / 64] >> (index % 64)) & 1u;
  if (seen) {
    ++duplicates_;
    return;
  }
  seen_[index / 64] |= 1ull << (index % 64);
  ++unique_;
  if (seq < highest_) ++reordered_;
  highest_ = std::max(highest_, seq);
  // RFC 3550 6.4.1: J += (|D| - J) / 16 with D the change in transit time.
  const std::int64_t transit = receive_ns - send_ns;
  if (have_transit_) {
    const double d = std::abs(static_cast<double>(transit - last_transit_));
    jitter_ns_ += (d - jitter_ns_) / 16.0;
  }
  last_transit_ = transit;
  have_transit_ = true;
}

std::uint64_t StreamStats::lost() const noexcept {
  if (!any_) return 0;
  return (highest_ - first_ + 1) - unique_;
}

double StreamStats::loss_fraction() const noexcept {
  if (!any_) return 0.0;
  return static_cast<double>(lost()) / static_cast<double>(highest_ - first_ + 1);
}

Summary Summarize(std::vector<std::int64_t>& v) {
  Summary s;
  s.count = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (auto x : v) sum += static_cast<double>(x);
  s.mean = sum / static_cast<double>(v.size());
  auto rank = [&](double p) { return static_cast<double>(v[NearestRankIndex(p, v.size())]); };
  s.p50 = rank(50);
  s.p90 = rank(90);
  s.p99 = rank(99);
  s.p999 = rank(99.9);
  s.min = static_cast<double>(v.front());
  s.max = static_cast<double>(v.back());
  return s;
}

std::string HistogramCsv(const std::vector<std::int64_t>& v, int bins) {
  std::string out = "bin_start_us,bin_end_us,count\n";
  if (v.empty() || bins < 1) return out;
  const double lo = static_cast<double>(v.front());
  const double hi = static_cast<double>(v.back());
  const double width = hi > lo ? (hi - lo) / bins : 1.0;
  std::vector<std::size_t> counts(static_cast<std::size_t>(bins), 0);
  for (auto x : v) {
    auto b = static_cast<std::size_t>((static_cast<double>(x) - lo) / width);
    ++counts[std::min(b, counts.size() - 1)];
  }
  char line[96];
  for (int i = 0; i < bins; ++i) {
    std::snprintf(line, sizeof(line), "%.3f,%.3f,%zu\n", (lo + i * width) / 1e3,
                  (lo + (i + 1) * width) / 1e3, counts[static_cast<std::size_t>(i)]);
    out += line;
  }
  return out;
}

std::string SummaryJson(const Summary& s) {
  char buf[320];
  std::snprintf(buf, sizeof(buf),
                "{\"count\": %zu, \"mean_us\": %.3f, \"p50_us\": %.3f, \"p90_us\": %.3f, "
                "\"p99_us\": %.3f, \"p999_us\": %.3f, \"min_us\": %.3f, \"max_us\": %.3f}",
                s.count, s.mean / 1e3, s.p50 / 1e3, s.p90 / 1e3, s.p99 / 1e3, s.p999 / 1e3,
                s.min / 1e3, s.max / 1e3);
  return buf;
}

}  // namespace hapnet::latency
