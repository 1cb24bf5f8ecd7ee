#pragma once
/// @file
/// Transit-time estimates for peer samples without synchronised clocks.

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>

namespace hapnet::link {

/// Minimum of a value over its last kBuckets one-second buckets of samples. Buckets advance only
/// when values arrive, so the minimum of before a pause in the stream survives a short pause
/// (an outage whose held-back samples arrive in a burst afterwards); buckets older than kMaxAgeNs
/// are dropped, so a long pause starts afresh. Pure and allocation-free.
class WindowedMinimum {
 public:
  static constexpr int kBuckets = 10;
  static constexpr std::int64_t kBucketNs = 1'000'000'000;
  /// Longer than any network queue holds packets (ARP gives up after about 3 s).
  static constexpr std::int64_t kMaxAgeNs = 60'000'000'000;

  /// Adds @p value seen at local time @p now_ns. @return the minimum over the window.
  std::int64_t Add(std::int64_t value, std::int64_t now_ns) noexcept {
    bool changed = false;
    while (count_ > 0 &&
           now_ns - start_ns_[(head_ - count_ + 1 + kBuckets) % kBuckets] > kMaxAgeNs) {
      --count_;  // the oldest bucket has expired
      changed = true;
    }
    if (count_ == 0 || now_ns - start_ns_[head_] >= kBucketNs) {
      head_ = (head_ + 1) % kBuckets;
      start_ns_[head_] = now_ns;
      min_[head_] = value;
      count_ = std::min(count_ + 1, kBuckets);
      changed = true;
    } else {
      min_[head_] = std::min(min_[head_], value);
    }
    // The closed buckets change only when the window moves: their minimum is kept, not
    // recomputed for every sample (this runs twice per received sample).
    if (changed) {
      older_min_ = std::numeric_limits<std::int64_t>::max();
      for (int i = 1; i < count_; ++i) {
        older_min_ = std::min(older_min_, min_[(head_ - i + kBuckets) % kBuckets]);
      }
    }
    return std::min(min_[head_], older_min_);
  }
  /// Forgets every value.
  void Reset() noexcept { count_ = 0; }

 private:
  std::array<std::int64_t, kBuckets> min_{};
  std::int64_t older_min_ = std::numeric_limits<std::int64_t>::max();  ///< Over all but head_.
  std::array<std::int64_t, kBuckets> start_ns_{};
  int head_ = 0;
  int count_ = 0;
};

/// For each sample, (local arrival - peer send time) is the clock offset plus the one-way delay.
/// Its windowed minimum stands for the offset plus the smallest delay, so the excess over it is
/// the time the sample spent waiting in queues on the way in: a saturated link, or the ARP queue
/// that flushes samples held during a link outage once the link is back. Unlike half a round
/// trip, it concerns only the direction the sample came, and this very sample. A clock drift of
/// d ppm between the hosts biases it by at most d * 70 us (the oldest bucket's age).
class DelayVariation {
 public:
  /// Queueing delays are reported up to this; a larger one (or garbage) is stale anyway.
  static constexpr std::int64_t kMaxExcessNs = 10'000'000'000;

  /// Adds a sample sent at @p peer_send_ns (peer's clock) and received at @p local_rx_ns (local
  /// clock). @return its excess delay over the baseline, in [0, kMaxExcessNs]. Unit: [ns].
  /// Send times far from the local clock (a forged or corrupt sample) saturate instead of
  /// overflowing, so they can only make samples look stale, never fresh.
  std::int64_t Add(std::int64_t peer_send_ns, std::int64_t local_rx_ns) noexcept {
    constexpr std::int64_t kLimit = std::int64_t{1} << 61;
    const std::int64_t d = std::clamp(SaturatingSub(local_rx_ns, peer_send_ns), -kLimit, kLimit);
    return std::clamp(d - baseline_.Add(d, local_rx_ns), std::int64_t{0}, kMaxExcessNs);
  }
  /// Forgets the baseline (a new peer session: another clock origin).
  void Reset() noexcept { baseline_.Reset(); }

 private:
  static std::int64_t SaturatingSub(std::int64_t a, std::int64_t b) noexcept {
    std::int64_t r;
    if (__builtin_sub_overflow(a, b, &r)) {
      return b < 0 ? std::numeric_limits<std::int64_t>::max()
                   : std::numeric_limits<std::int64_t>::min();
    }
    return r;
  }
  WindowedMinimum baseline_;
};

}  // namespace hapnet::link
