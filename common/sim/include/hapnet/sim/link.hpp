#pragma once
/// @file
/// A one-way link model for the lockstep simulation: fixed delay plus uniform jitter, and
/// Bernoulli loss. The receiver always uses the newest sample that has arrived; older samples
/// that arrive late (reordered by jitter) are dropped and counted, as the real nodes do.

#include <cstdint>
#include <random>
#include <vector>

#include "hapnet/control/side_controller.hpp"
#include "hapnet/sim/scenario.hpp"

namespace hapnet::sim {

/// Counters of one direction.
struct LinkStats {
  std::uint64_t sent = 0;       ///< Samples offered to the link.
  std::uint64_t lost = 0;       ///< Samples dropped by the loss model.
  std::uint64_t delivered = 0;  ///< Samples handed to the receiver as its newest.
  std::uint64_t stale = 0;      ///< Samples that arrived after a newer one and were dropped.
};

/// One direction of the link. Preallocates at construction; Send/Receive never allocate.
class LinkChannel {
 public:
  /// @param period_s control period, used to size the queue. Unit: [s].
  LinkChannel(const LinkParameters& params, double period_s, int axes);
  /// Offers the sample @p state taken at @p t_s ([s]).
  void Send(const control::SideState& state, double t_s) noexcept;
  /// The newest sample arrived by @p t_s, or nullptr before the first arrival.
  const control::SideState* Receive(double t_s) noexcept;
  /// Send time of the sample last returned by Receive(). Unit: [s].
  double received_send_time_s() const noexcept { return received_send_time_s_; }
  const LinkStats& stats() const noexcept { return stats_; }

 private:
  struct Entry {
    control::SideState state;
    double send_time_s = 0.0;
    double arrival_s = 0.0;
    std::uint64_t sequence = 0;
    bool valid = false;
  };
  LinkParameters p_;
  std::vector<Entry> ring_;
  std::size_t head_ = 0;  // next slot to write
  std::uint64_t next_sequence_ = 1;
  std::uint64_t delivered_sequence_ = 0;
  control::SideState current_;
  double received_send_time_s_ = 0.0;
  bool have_current_ = false;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  LinkStats stats_;
};

}  // namespace hapnet::sim
