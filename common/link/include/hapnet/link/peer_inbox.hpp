#pragma once
/// @file
/// The receiving half of a side's link, run on the loop thread each cycle: every arrival is
/// validated (side, axes, finite values), its sequence tracked (loss, duplicates, reordering,
/// peer restarts), optionally impaired (emulated delay, jitter and loss), and the newest accepted
/// sample kept with its round trip (from the echo fields) and its estimated age. The nodes and
/// the lockstep simulation both use it. Preallocated; no call allocates or blocks.

#include <cstdint>
#include <memory>
#include <vector>

#include "hapnet/control/bilateral.hpp"
#include "hapnet/control/bilateral_cycle.hpp"
#include "hapnet/latency/histogram.hpp"
#include "hapnet/link/delay_line.hpp"
#include "hapnet/link/delay_variation.hpp"
#include "hapnet/link/peer_sample.hpp"
#include "hapnet/link/sequence.hpp"

namespace hapnet::latency {
class LatencyRecord;
}

namespace hapnet::link {

/// Counters of the peer stream.
struct InboxCounters {
  std::uint64_t received = 0;  ///< Arrivals offered.
  /// Refused: the sum of the four reasons below.
  std::uint64_t invalid = 0;
  std::uint64_t invalid_header = 0;      ///< Wrong side, axes, or sequence 0.
  std::uint64_t invalid_non_finite = 0;  ///< NaN or infinity in a used field.
  std::uint64_t invalid_jump = 0;        ///< A sequence jump no peer could have produced.
  std::uint64_t invalid_session = 0;     ///< A replaced session again, or a change too soon.
  std::uint64_t accepted = 0;            ///< New samples (the tracker's verdict).
  std::uint64_t lost = 0;                ///< Sequence gaps.
  std::uint64_t duplicates = 0;
  std::uint64_t out_of_order = 0;
  std::uint64_t sessions = 0;       ///< Peer sessions seen (restarts + 1).
  std::uint64_t emulated_lost = 0;  ///< Dropped by the emulated impairment.
  std::uint64_t delivered = 0;      ///< Became the newest sample.
  /// Released by the emulated impairment after a newer one (reordered by jitter), dropped.
  std::uint64_t stale = 0;
};

/// How long samples may come without a measured round trip before their age counts as known
/// without one (a peer that does not echo, such as another implementation). Unit: [ns].
inline constexpr std::int64_t kAgeUnknownLimitNs = 1'000'000'000;

class PeerInbox {
 public:
  /// @param own_side this side (the peer is the other one).
  /// @param impairment emulated delay, jitter and loss (all zero: off).
  /// @param rate_hz loop rate, to size the emulator. Unit: [Hz].
  /// @param record where each delivered sample's echo timestamps go (nullptr: nowhere).
  PeerInbox(control::Side own_side, int axes, const Impairment& impairment, double rate_hz,
            latency::LatencyRecord* record = nullptr);

  /// Validates, tracks and (through the impairment) queues one arrival.
  void Offer(const Arrival& arrival) noexcept;
  /// Delivers what is due by @p now_ns (CLOCK_MONOTONIC): the newest sample becomes current.
  /// @return true if a new sample was delivered since the last Update().
  bool Update(std::int64_t now_ns) noexcept;

  /// Records the send times of own sample @p sequence, for the round trip of its echo. [ns]
  void NoteSent(std::uint64_t sequence, std::int64_t monotonic_ns,
                std::int64_t realtime_ns) noexcept;

  /// A peer sample has been delivered.
  bool have_peer() const noexcept { return have_peer_; }
  /// The newest delivered sample and its arrival (rx_monotonic_ns after the emulated delay).
  const Arrival& newest() const noexcept { return newest_; }
  /// The newest sample as a side state (the first `axes` entries).
  const control::SideState& newest_state() const noexcept { return newest_state_; }
  /// Age of the newest sample at @p now_ns: time since its arrival plus its estimated transit
  /// (half the windowed minimum round trip plus its own queueing delay). No synchronised clocks
  /// are needed. 1e9 before the first. Unit: [s].
  double AgeS(std::int64_t now_ns) const noexcept;
  /// Whether AgeS() includes the transit: a round trip has been measured, or samples have come
  /// for kAgeUnknownLimitNs without one (a peer that does not echo). Before, a sample delayed
  /// longer than the peer timeout would look fresh. [ns]
  bool AgeKnown(std::int64_t now_ns) const noexcept;
  /// The peer as the cycle sees it at @p now_ns (CLOCK_MONOTONIC): the newest state, its age,
  /// the time since its arrival (after the emulated delay; 1e9 s before the first), its stream
  /// epoch, and @p new_sample (what Update() returned). [ns]
  control::PeerView View(std::int64_t now_ns, bool new_sample) const noexcept;
  std::int64_t last_round_trip_ns() const noexcept { return last_rtt_ns_; }
  const InboxCounters& counters() const noexcept { return counters_; }
  /// Round trips of every delivered sample with a usable echo.
  const latency::LatencyHistogram& round_trip() const noexcept { return round_trip_; }

 private:
  enum class Rejection { kNone, kHeader, kNonFinite };
  /// Why @p s is refused: kHeader (side, axes, sequence 0), kNonFinite, or kNone.
  Rejection Check(const PeerSample& s) const noexcept;
  void Deliver(const Arrival& a, std::int64_t arrival_ns, std::uint32_t epoch) noexcept;

  std::uint8_t peer_side_;
  int axes_;
  latency::LatencyRecord* record_;
  std::unique_ptr<DelayLine<Arrival>> emulator_;
  PeerSequenceTracker tracker_;
  DelayVariation delay_variation_;
  WindowedMinimum rtt_floor_;
  std::uint32_t delay_session_ = 0;
  static constexpr std::size_t kSendRing = 4096;
  std::vector<std::int64_t> sent_monotonic_, sent_realtime_;
  std::vector<std::uint64_t> sent_sequence_;
  Arrival newest_;
  control::SideState newest_state_;
  bool have_peer_ = false;
  std::int64_t excess_ns_ = 0;
  std::int64_t rtt_floor_ns_ = 0;
  std::int64_t first_arrival_ns_ = 0;  ///< The first delivered sample's arrival. [ns]
  std::int64_t last_rtt_ns_ = 0;
  bool fresh_ = false;
  latency::LatencyHistogram round_trip_;
  InboxCounters counters_;
};

}  // namespace hapnet::link
