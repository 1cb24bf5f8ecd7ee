#include "hapnet/link/sequence.hpp"

namespace hapnet::link {

PeerSequenceTracker::Verdict PeerSequenceTracker::Offer(std::uint32_t session_id,
                                                        std::uint64_t sequence) noexcept {
  if (!have_ || session_id != session_) {
    have_ = true;
    session_ = session_id;
    last_ = sequence;
    ++accepted_;
    ++sessions_;
    return Verdict::kAccepted;
  }
  if (sequence == last_) {
    ++duplicates_;
    return Verdict::kDuplicate;
  }
  if (sequence < last_) {
    ++out_of_order_;
    return Verdict::kOutOfOrder;
  }
  lost_ += sequence - last_ - 1;
  last_ = sequence;
  ++accepted_;
  return Verdict::kAccepted;
}

}  // namespace hapnet::link
