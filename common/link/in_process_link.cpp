#include "hapnet/link/in_process_link.hpp"

#include <vector>

namespace hapnet::link {

// One direction: a ring of arrivals, single-threaded (the lockstep simulation and tests step
// both sides from one thread).
struct InProcessLink::Queue {
  explicit Queue(std::size_t capacity) : ring(capacity) {}
  std::vector<Arrival> ring;
  std::size_t head = 0, size = 0;
  std::uint64_t overflow = 0;
};

class InProcessLink::Endpoint final : public PeerLink {
 public:
  Endpoint(Queue& out, Queue& in) : out_(out), in_(in) {}
  bool Publish(const PeerSample& sample, std::int64_t now_monotonic_ns,
               std::int64_t now_realtime_ns) noexcept override {
    ++counters_.sent;
    if (out_.size == out_.ring.size()) {
      ++out_.overflow;  // the receiver stopped reading: newest wins, as on a real socket
      return true;
    }
    // Wrapped by a subtraction, not %: a 64-bit division costs more than the rest of the call.
    std::size_t i = out_.head + out_.size;
    if (i >= out_.ring.size()) i -= out_.ring.size();
    Arrival& a = out_.ring[i];
    a.sample = sample;
    a.rx_monotonic_ns = now_monotonic_ns;
    a.rx_realtime_ns = now_realtime_ns;
    a.source_time_ns = now_realtime_ns;
    ++out_.size;
    return true;
  }
  int Receive(Arrival* out, int max) noexcept override {
    int k = 0;
    while (k < max && in_.size > 0) {
      out[k++] = in_.ring[in_.head];
      if (++in_.head == in_.ring.size()) in_.head = 0;
      --in_.size;
    }
    return k;
  }
  LinkCounters counters() const noexcept override {
    LinkCounters c = counters_;
    c.receive_overflow = in_.overflow;
    return c;
  }

 private:
  Queue& out_;
  Queue& in_;
  LinkCounters counters_;
};

InProcessLink::InProcessLink(std::size_t capacity)
    : to_master_(std::make_unique<Queue>(capacity)),
      to_slave_(std::make_unique<Queue>(capacity)),
      master_(std::make_unique<Endpoint>(*to_slave_, *to_master_)),
      slave_(std::make_unique<Endpoint>(*to_master_, *to_slave_)) {}

InProcessLink::~InProcessLink() = default;

PeerLink& InProcessLink::master() noexcept { return *master_; }
PeerLink& InProcessLink::slave() noexcept { return *slave_; }

}  // namespace hapnet::link
