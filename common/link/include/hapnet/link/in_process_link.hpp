#pragma once
/// @file
/// Two PeerLink endpoints in one process, connected back to back: what one publishes, the other
/// receives, stamped with the publish time. Delay, jitter and loss are not modelled here but by
/// the receiving PeerInbox's impairment, the same model the nodes' link emulator uses.

#include <cstddef>
#include <memory>

#include "hapnet/link/peer_link.hpp"

namespace hapnet::link {

class InProcessLink {
 public:
  /// @param capacity samples each direction holds before the oldest are refused.
  explicit InProcessLink(std::size_t capacity = 64);
  ~InProcessLink();
  InProcessLink(const InProcessLink&) = delete;
  InProcessLink& operator=(const InProcessLink&) = delete;
  /// The master's and the slave's endpoint; they live as long as this object.
  PeerLink& master() noexcept;
  PeerLink& slave() noexcept;

 private:
  struct Queue;
  class Endpoint;
  std::unique_ptr<Queue> to_master_, to_slave_;
  std::unique_ptr<Endpoint> master_, slave_;
};

}  // namespace hapnet::link
