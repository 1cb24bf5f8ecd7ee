#pragma once
/// @file
/// The real-time loop skeleton: absolute deadlines with clock_nanosleep(TIMER_ABSTIME) on
/// CLOCK_MONOTONIC, overruns counted, latency histograms, and the process set-up (mlockall,
/// SCHED_FIFO, CPU affinity) that warns and carries on without privileges.

#include <time.h>

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace hapnet::node {

/// CLOCK_MONOTONIC now. Unit: [ns].
std::int64_t MonotonicNs() noexcept;
/// CLOCK_REALTIME now. Unit: [ns].
std::int64_t RealtimeNs() noexcept;

/// Real-time settings of the loop thread.
struct RealtimeConfig {
  bool lock_memory = true;  ///< mlockall(MCL_CURRENT | MCL_FUTURE).
  int priority = 80;        ///< SCHED_FIFO priority 1..99; 0 = normal scheduling.
  int cpu = -1;             ///< CPU to pin the loop thread to; -1 = any.
};

/// Applies @p config to the calling thread. @return warnings for what could not be applied
/// (for example without CAP_SYS_NICE); never throws.
std::vector<std::string> ApplyRealtime(const RealtimeConfig& config);

/// Histogram of durations in 1 us bins up to 20 ms, plus an overflow bin. No allocation after
/// construction; Add() is wait-free.
class LatencyHistogram {
 public:
  static constexpr int kBins = 20000;
  LatencyHistogram() : bins_(kBins + 1, 0) {}
  void Add(std::int64_t ns) noexcept;
  std::uint64_t count() const noexcept { return count_; }
  std::int64_t max_ns() const noexcept { return max_ns_; }
  /// The @p p-th percentile (0..100), at bin resolution (1 us). Unit: [ns].
  std::int64_t Percentile(double p) const noexcept;
  const std::vector<std::uint64_t>& bins() const noexcept { return bins_; }

 private:
  std::vector<std::uint64_t> bins_;
  std::uint64_t count_ = 0;
  std::int64_t max_ns_ = 0;
};

/// Fixed-rate timing with absolute deadlines.
class LoopTimer {
 public:
  /// @param period_ns loop period. Unit: [ns].
  explicit LoopTimer(std::int64_t period_ns) : period_ns_(period_ns) {}
  /// Sets the first deadline one period from now.
  void Start() noexcept;
  /// Sleeps until the next deadline. A deadline already passed is an overrun and is counted; if it
  /// passed more than a period ago the schedule restarts from now (no burst of catch-up cycles).
  /// @return the wakeup latency (now - deadline). Unit: [ns].
  std::int64_t WaitNext() noexcept;
  /// The deadline of the current cycle (CLOCK_MONOTONIC). Unit: [ns].
  std::int64_t deadline_ns() const noexcept { return deadline_ns_; }
  std::int64_t period_ns() const noexcept { return period_ns_; }
  std::uint64_t overruns() const noexcept { return overruns_; }

 private:
  std::int64_t period_ns_;
  std::int64_t deadline_ns_ = 0;
  std::uint64_t overruns_ = 0;
};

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

}  // namespace hapnet::node
