#pragma once
/// @file
/// The real-time loop skeleton: absolute deadlines with clock_nanosleep(TIMER_ABSTIME) on
/// CLOCK_MONOTONIC, overruns counted, latency histograms, and the process set-up (mlockall,
/// SCHED_FIFO, CPU affinity) that warns and carries on without privileges, for the nodes' loops
/// and for the threads of any hapnet process (the analyzer's receive threads).

#include <time.h>

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace hapnet::rt {

/// CLOCK_MONOTONIC now. Unit: [ns].
std::int64_t MonotonicNs() noexcept;
/// CLOCK_REALTIME now. Unit: [ns].
std::int64_t RealtimeNs() noexcept;

/// Real-time settings of the loop thread.
struct RealtimeConfig {
  bool lock_memory = true;  ///< mlockall(MCL_CURRENT | MCL_FUTURE).
  int priority = 80;        ///< SCHED_FIFO priority 1..99; 0 = normal scheduling.
  int cpu = -1;             ///< CPU to pin the loop thread to; -1 = any.
  /// CPU wake-up latency the process asks the kernel's PM QoS for while the loop runs
  /// (/dev/cpu_dma_latency, as cyclictest does): 0 keeps idle CPUs out of sleep states (on a VM's
  /// haltpoll driver this halves the wakeup latency). -1 = leave the system's setting. Unit: [us].
  int cpu_dma_latency_us = 0;
};

/// Holds a PM QoS CPU latency request (/dev/cpu_dma_latency) for its lifetime; the kernel drops
/// the request when the file is closed. Setup only.
class CpuLatencyRequest {
 public:
  CpuLatencyRequest() = default;
  ~CpuLatencyRequest() { Release(); }
  CpuLatencyRequest(const CpuLatencyRequest&) = delete;
  CpuLatencyRequest& operator=(const CpuLatencyRequest&) = delete;
  /// Requests @p latency_us ([us]; negative: nothing). @return a warning, or "" when it is held
  /// or nothing was asked.
  std::string Request(int latency_us);
  /// Drops the request.
  void Release() noexcept;
  bool held() const noexcept { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

/// Applies @p config to the calling thread. @return warnings for what could not be applied
/// (for example without CAP_SYS_NICE); never throws.
std::vector<std::string> ApplyRealtime(const RealtimeConfig& config);

/// Applies @p config's priority and CPU (never memory locking) to every thread of this process
/// whose name is one of @p names: Cyclone DDS's receive and delivery threads ("recvUC" among
/// them), which its XML configuration cannot all name. Setup only. @return warnings.
std::vector<std::string> ApplyRealtimeToThreads(const std::vector<std::string>& names,
                                                const RealtimeConfig& config);

/// Sets the nice value of every thread of this process named in @p names (a negative value
/// needs CAP_SYS_NICE). Setup only. @return warnings for the threads it could not change.
std::vector<std::string> NiceThreads(const std::vector<std::string>& names, int nice);

/// Cyclone DDS's threads on the sample path: receive (unicast, multicast) and user-data
/// delivery, by the names ApplyRealtimeToThreads() looks for.
const std::vector<std::string>& CycloneSamplePathThreads();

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

}  // namespace hapnet::rt
