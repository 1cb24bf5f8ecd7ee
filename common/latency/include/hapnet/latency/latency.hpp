#pragma once
/// @file
/// Latency arithmetic for measurement runs, as pure functions over timestamp streams:
/// round trip and clock offset by the NTP four-timestamp method, one-way delays when clocks are
/// synchronised, loss / duplicate / reordering counts, RFC 3550 inter-arrival jitter, and
/// percentile summaries. Nothing here implements an equation of Shimono, Hatta and Motoi
/// (2013), which assumes an ideal link.

#include <cstdint>
#include <string>
#include <vector>

namespace hapnet::latency {

/// The four timestamps of one echo. Unit: [ns].
///   t1: local send of the probe (local clock)    t2: peer receive (peer clock)
///   t3: peer send of the echo (peer clock)       t4: local receive of the echo (local clock)
struct EchoTimestamps {
  /// @var t1
  /// Local send of the probe, local clock. Unit: [ns].
  /// @var t2
  /// Peer receive of the probe, peer clock. Unit: [ns].
  /// @var t3
  /// Peer send of the echo, peer clock. Unit: [ns].
  /// @var t4
  /// Local receive of the echo, local clock. Unit: [ns].
  std::int64_t t1 = 0, t2 = 0, t3 = 0, t4 = 0;
};

/// Results of one echo. Unit: [ns].
struct EchoResult {
  std::int64_t round_trip = 0;  ///< (t4 - t1) - (t3 - t2): needs no clock synchronisation.
  std::int64_t offset = 0;      ///< ((t2 - t1) + (t3 - t4)) / 2: peer clock minus local clock.
  std::int64_t forward = 0;     ///< t2 - t1: one-way, local to peer (synchronised clocks only).
  std::int64_t backward = 0;    ///< t4 - t3: one-way, peer to local (synchronised clocks only).
};

/// Round trip, clock offset and one-way delays of one echo by the NTP four-timestamp method.
/// No equation of the paper. Units: [ns]. Never throws.
EchoResult ComputeEcho(const EchoTimestamps& t) noexcept;

/// Counts of a received sequence-number stream and its RFC 3550 jitter.
class StreamStats {
 public:
  /// A sample with sequence @p seq sent at @p send_ns (sender clock) arrived at @p receive_ns
  /// (receiver clock); times in [ns]. No equation of the paper (RFC 3550, 6.4.1, for the
  /// jitter). Throws only std::bad_alloc (the sequence bitmap grows with the range seen).
  void Add(std::uint64_t seq, std::int64_t send_ns, std::int64_t receive_ns);
  /// Samples added, duplicates included.
  std::uint64_t received() const noexcept { return received_; }
  /// Distinct sequence numbers received.
  std::uint64_t unique() const noexcept { return unique_; }
  /// Samples whose sequence number had already been received.
  std::uint64_t duplicates() const noexcept { return duplicates_; }
  /// Distinct samples that arrived after one with a higher sequence number.
  std::uint64_t reordered() const noexcept { return reordered_; }
  /// Sequence numbers in [first, last] never received.
  std::uint64_t lost() const noexcept;
  /// Loss as a fraction of the expected samples (dimensionless, 0 when none received).
  double loss_fraction() const noexcept;
  /// RFC 3550 interarrival jitter J. Unit: [ns].
  double jitter_ns() const noexcept { return jitter_ns_; }

 private:
  std::uint64_t received_ = 0, unique_ = 0, duplicates_ = 0, reordered_ = 0;
  std::uint64_t first_ = 0, highest_ = 0;
  bool any_ = false;
  std::vector<std::uint64_t> seen_;  // bitmap over sequence numbers
  double jitter_ns_ = 0.0;
  std::int64_t last_transit_ = 0;
  bool have_transit_ = false;
};

/// Percentiles of a set of durations. Unit: [ns].
struct Summary {
  std::size_t count = 0;  ///< Number of values (all other fields 0 when none).
  /// @var mean
  /// Arithmetic mean. Unit: [ns].
  /// @var p50
  /// Median. Unit: [ns].
  /// @var p90
  /// 90th percentile. Unit: [ns].
  /// @var p99
  /// 99th percentile. Unit: [ns].
  /// @var p999
  /// 99.9th percentile. Unit: [ns].
  /// @var min
  /// Smallest value. Unit: [ns].
  /// @var max
  /// Largest value. Unit: [ns].
  double mean = 0, p50 = 0, p90 = 0, p99 = 0, p999 = 0, min = 0, max = 0;
};

/// Summarises @p values ([ns], sorted in place). Percentiles use the nearest rank. No equation
/// of the paper. @return all fields 0 when @p values is empty.
Summary Summarize(std::vector<std::int64_t>& values);

/// A histogram of @p values with @p bins equal bins from min to max, as CSV lines
/// "bin_start_us,bin_end_us,count". @p sorted_values in [ns], bin edges in [us]; only the
/// header line when @p sorted_values is empty or @p bins < 1. No equation of the paper.
std::string HistogramCsv(const std::vector<std::int64_t>& sorted_values, int bins);

/// Summary as a JSON object with values in microseconds [us]. No equation of the paper.
std::string SummaryJson(const Summary& s);

}  // namespace hapnet::latency
