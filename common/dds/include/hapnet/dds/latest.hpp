#pragma once
/// @file
/// Lock-free single-producer, single-consumer "latest value" mailbox (a triple buffer). The
/// producer never waits for the consumer and vice versa; the consumer always gets the newest
/// complete value, never a torn one. Used between the DDS threads and the control loop.

#include <atomic>
#include <cstdint>

namespace hapnet::dds {

template <class T>
class LatestMailbox {
 public:
  /// Producer: the slot to fill before Publish().
  T& back() noexcept { return slots_[back_]; }
  /// Producer: makes back() the newest value.
  void Publish() noexcept {
    const std::uint8_t old =
        middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = old & kIndex;
  }
  /// Consumer: moves to the newest value if there is one. @return true if front() changed.
  bool Update() noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    const std::uint8_t old = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = old & kIndex;
    return true;
  }
  /// Consumer: the value taken by the last successful Update().
  const T& front() const noexcept { return slots_[front_]; }

 private:
  static constexpr std::uint8_t kIndex = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;
  T slots_[3]{};
  std::uint8_t back_ = 0;
  std::uint8_t front_ = 1;
  std::atomic<std::uint8_t> middle_{2};
};

}  // namespace hapnet::dds
