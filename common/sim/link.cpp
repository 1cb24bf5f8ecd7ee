#include "hapnet/sim/link.hpp"

#include <cmath>

namespace hapnet::sim {

LinkChannel::LinkChannel(const LinkParameters& params, double period_s, int axes)
    : p_(params), rng_(params.seed) {
  // Every sample is delivered or superseded before its slot is reused.
  const auto slots = static_cast<std::size_t>(std::ceil((p_.delay_s + p_.jitter_s) / period_s)) + 4;
  ring_.resize(slots);
  for (Entry& e : ring_) {
    e.state.position_m.setZero(axes);
    e.state.velocity_m_per_s.setZero(axes);
    e.state.force_N.setZero(axes);
    e.state.current_A.setZero(axes);
  }
  current_ = ring_[0].state;
}

void LinkChannel::Send(const control::SideState& state, double t_s) noexcept {
  ++stats_.sent;
  const std::uint64_t seq = next_sequence_++;
  const double u_loss = uniform_(rng_);
  const double u_jitter = uniform_(rng_);
  if (u_loss < p_.loss_rate) {
    ++stats_.lost;
    return;
  }
  Entry& e = ring_[head_];
  head_ = (head_ + 1) % ring_.size();
  e.state = state;
  e.send_time_s = t_s;
  e.arrival_s = t_s + p_.delay_s + p_.jitter_s * u_jitter;
  e.sequence = seq;
  e.valid = true;
}

const control::SideState* LinkChannel::Receive(double t_s) noexcept {
  const Entry* newest = nullptr;
  for (Entry& e : ring_) {
    if (!e.valid || e.arrival_s > t_s) continue;
    e.valid = false;
    if (e.sequence <= delivered_sequence_) {
      ++stats_.stale;
      continue;
    }
    if (newest != nullptr) ++stats_.stale;  // superseded in the same cycle
    if (newest == nullptr || e.sequence > newest->sequence) newest = &e;
  }
  if (newest != nullptr) {
    delivered_sequence_ = newest->sequence;
    current_ = newest->state;
    received_send_time_s_ = newest->send_time_s;
    have_current_ = true;
    ++stats_.delivered;
  }
  return have_current_ ? &current_ : nullptr;
}

}  // namespace hapnet::sim
