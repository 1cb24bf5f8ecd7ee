#pragma once
/// @file
/// A fixed-capacity single-producer single-consumer queue between two threads, wait-free on
/// both ends (the DDS receive callback and the loop; the loop and the logging thread).

#include <atomic>
#include <cstddef>
#include <cstdint>

namespace hapnet::link {

/// Fixed-capacity single-producer single-consumer queue, wait-free on both ends. Push fails (and
/// counts) when full rather than blocking.
template <class T, std::size_t N>
class SpscQueue {
 public:
  bool Push(const T& v) noexcept {
    const std::size_t h = head_.load(std::memory_order_relaxed);
    const std::size_t next = (h + 1) % N;
    if (next == tail_.load(std::memory_order_acquire)) {
      ++dropped_;
      return false;
    }
    items_[h] = v;
    head_.store(next, std::memory_order_release);
    return true;
  }
  bool Pop(T& v) noexcept {
    const std::size_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_.load(std::memory_order_acquire)) return false;
    v = items_[t];
    tail_.store((t + 1) % N, std::memory_order_release);
    return true;
  }
  std::uint64_t dropped() const noexcept { return dropped_; }

 private:
  T items_[N]{};
  std::atomic<std::size_t> head_{0};
  std::atomic<std::size_t> tail_{0};
  std::uint64_t dropped_ = 0;
};

}  // namespace hapnet::link
