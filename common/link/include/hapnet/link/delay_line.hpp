#pragma once
/// @file
/// A link emulator for the nodes' receive path (this kernel has no netem): every accepted peer
/// sample is lost with a probability, or held for a fixed delay plus uniform jitter before the
/// loop may see it. Preallocated; Push/Release do not allocate.

#include <cstdint>
#include <random>
#include <vector>

namespace hapnet::link {

/// The one link impairment model of hapnet: a fixed delay, a uniform jitter and Bernoulli loss,
/// seeded. The lockstep simulation's links and the nodes' link emulator both use it. All zero: off.
struct Impairment {
  double delay_s = 0.0;    ///< Fixed extra delay. Unit: [s].
  double jitter_s = 0.0;   ///< Extra delay uniform in [0, jitter_s]. Unit: [s].
  double loss_rate = 0.0;  ///< Probability of dropping a sample.
  std::uint64_t seed = 1;
  bool enabled() const noexcept { return delay_s > 0 || jitter_s > 0 || loss_rate > 0; }
};

template <class T>
class DelayLine {
 public:
  /// @param capacity most samples in flight (delay + jitter) x rate, with margin.
  DelayLine(const Impairment& config, std::size_t capacity)
      : config_(config), slots_(capacity), rng_(config.seed) {}

  /// Offers @p value arriving at @p now_ns. @return false if the emulated link lost it (or the
  /// line is full, which is counted as overflow).
  bool Push(const T& value, std::int64_t now_ns) noexcept {
    if (config_.loss_rate > 0 && uniform_(rng_) < config_.loss_rate) {
      ++lost_;
      return false;
    }
    const double extra = config_.delay_s + config_.jitter_s * uniform_(rng_);
    for (Slot& s : slots_) {
      if (!s.used) {
        s.used = true;
        s.value = value;
        s.due_ns = now_ns + static_cast<std::int64_t>(extra * 1e9);
        s.order = next_order_++;
        ++in_flight_;
        return true;
      }
    }
    ++overflow_;
    return false;
  }

  /// Calls @p deliver(value, due_ns) for every sample due by @p now_ns, in arrival order of
  /// their emulated release (earliest due first).
  template <class F>
  void Release(std::int64_t now_ns, F&& deliver) noexcept {
    while (in_flight_ > 0) {
      Slot* next = nullptr;
      for (Slot& s : slots_) {
        if (s.used && s.due_ns <= now_ns &&
            (next == nullptr || s.due_ns < next->due_ns ||
             (s.due_ns == next->due_ns && s.order < next->order))) {
          next = &s;
        }
      }
      if (next == nullptr) return;
      next->used = false;
      --in_flight_;
      deliver(next->value, next->due_ns);
    }
  }

  /// Time until the next release, or @p idle_ns if nothing is in flight. Unit: [ns].
  std::int64_t NextDueIn(std::int64_t now_ns, std::int64_t idle_ns) const noexcept {
    std::int64_t best = idle_ns;
    for (const Slot& s : slots_) {
      if (s.used) best = std::min(best, s.due_ns > now_ns ? s.due_ns - now_ns : 0);
    }
    return best;
  }

  std::uint64_t lost() const noexcept { return lost_; }
  std::uint64_t overflow() const noexcept { return overflow_; }
  std::size_t in_flight() const noexcept { return in_flight_; }

 private:
  struct Slot {
    T value{};
    std::int64_t due_ns = 0;
    std::uint64_t order = 0;
    bool used = false;
  };
  Impairment config_;
  std::vector<Slot> slots_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  std::uint64_t next_order_ = 0, lost_ = 0, overflow_ = 0;
  std::size_t in_flight_ = 0;
};

}  // namespace hapnet::link
