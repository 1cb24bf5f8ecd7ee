#pragma once
/// @file
/// Sequence numbers of a peer's sample stream: what is new, what is a duplicate or late, and
/// how many samples were lost. One tracker for the nodes, the lockstep simulation and the analyzer.

#include <cstdint>

namespace hapnet::link {

/// Classifies incoming peer samples: accepts only newer ones, counts duplicates, out-of-order
/// samples and sequence gaps (loss). A new session id (peer restart) starts over.
class PeerSequenceTracker {
 public:
  enum class Verdict : std::uint8_t { kAccepted, kDuplicate, kOutOfOrder };
  Verdict Offer(std::uint32_t session_id, std::uint64_t sequence) noexcept;
  std::uint64_t accepted() const noexcept { return accepted_; }
  std::uint64_t duplicates() const noexcept { return duplicates_; }
  std::uint64_t out_of_order() const noexcept { return out_of_order_; }
  std::uint64_t lost() const noexcept { return lost_; }
  std::uint64_t sessions() const noexcept { return sessions_; }
  std::uint64_t last_sequence() const noexcept { return last_; }

 private:
  std::uint32_t session_ = 0;
  bool have_ = false;
  std::uint64_t last_ = 0;
  std::uint64_t accepted_ = 0, duplicates_ = 0, out_of_order_ = 0, lost_ = 0, sessions_ = 0;
};

}  // namespace hapnet::link
