#pragma once
/// @file
/// The seam between a node's cycle and its peer, after moteus's Transport: publish this side's
/// sample, receive what arrived from the peer. Implementations: DDS (hapnet::dds::DdsPeerLink,
/// the nodes) and in-process (InProcessLink, the lockstep simulation and tests). Both calls are
/// real-time safe: bounded, allocation-free, never blocking.

#include <cstdint>

#include "hapnet/link/peer_sample.hpp"
#include "hapnet/link/telemetry_sink.hpp"

namespace hapnet::link {

/// Counters of a link's own transport.
struct LinkCounters {
  std::uint64_t sent = 0;         ///< Samples handed to the transport.
  std::uint64_t send_errors = 0;  ///< Publishes the transport refused.
  /// Arrivals dropped because the receive queue was full (the loop did not keep up).
  std::uint64_t receive_overflow = 0;
  /// Arrivals discarded because the loop had not started yet (stale by the time it runs).
  std::uint64_t before_start = 0;
  /// Participants seen that never matched this side's topics (DDS Security on; else 0).
  std::uint64_t refused_participants = 0;
};

class PeerLink {
 public:
  virtual ~PeerLink() = default;
  /// Publishes @p sample at @p now_monotonic_ns / @p now_realtime_ns (the source timestamp).
  /// @return false if the transport refused it.
  virtual bool Publish(const PeerSample& sample, std::int64_t now_monotonic_ns,
                       std::int64_t now_realtime_ns) noexcept = 0;
  /// Moves up to @p max peer samples that arrived since the last call into @p out, oldest first.
  /// @return how many.
  virtual int Receive(Arrival* out, int max) noexcept = 0;
  virtual LinkCounters counters() const noexcept = 0;
  /// The link's telemetry path for the recording (batched, reliable), or nullptr if it has none.
  virtual TelemetrySink* telemetry() noexcept { return nullptr; }
};

}  // namespace hapnet::link
