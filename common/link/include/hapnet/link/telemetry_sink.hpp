#pragma once
/// @file
/// The telemetry path of a node, independent of the transport: each cycle the loop offers one
/// CycleRecord (what the side measured and commanded) to a TelemetrySink, which must never block
/// or allocate. The DDS sink (dds::TelemetryPublisher) queues it for a writer thread that sends
/// batches on a reliable topic, apart from the best-effort control exchange.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "hapnet/link/peer_sample.hpp"
#include "hapnet/modal/types.hpp"

namespace hapnet::link {

/// One control cycle of one side. Entries beyond the node's N axes are 0.
struct CycleRecord {
  /// The cycle's number, 1, 2, 3, ... per session (without a deadband, the sequence of the
  /// state sample of the same cycle).
  std::uint64_t sequence = 0;
  std::int64_t sample_time_ns = 0;      ///< CLOCK_REALTIME at the sample. Unit: [ns].
  std::int64_t monotonic_time_ns = 0;   ///< CLOCK_MONOTONIC of the cycle's deadline. Unit: [ns].
  std::uint32_t status = 0;             ///< control::SampleStatus bits.
  std::uint8_t phase = 255;             ///< Scenario phase index, 255: none.
  std::uint8_t coupling_state = 0;      ///< control::CouplingState.
  double coupling = 0.0;                ///< Bilateral weight in [0, 1].
  double mediation = 0.0;               ///< Model-mediation weight in [0, 1].
  std::int64_t last_round_trip_ns = 0;  ///< This side's latest round trip, 0: none. Unit: [ns].
  float peer_age_s = -1.0F;       ///< Age of the peer sample the cycle used, -1: none. Unit: [s].
  double position_m[kMaxAxes]{};  ///< Unit: [m].
  double velocity_m_per_s[kMaxAxes]{};  ///< Unit: [m/s].
  double force_N[kMaxAxes]{};           ///< RFOB reaction force estimate. Unit: [N].
  double current_A[kMaxAxes]{};         ///< Current reference applied. Unit: [A].
};

/// The record of the cycle whose published sample is @p s (@p axes used), with @p peer_age_s,
/// the age of the peer sample the cycle used ([s], -1: none). Real-time safe.
void ToCycleRecord(const PeerSample& s, int axes, float peer_age_s, CycleRecord& r) noexcept;

/// Counters of a telemetry sink. The loop's side counts offers and drops; the writer's side
/// counts what went out.
struct TelemetryCounters {
  std::uint64_t offered = 0;       ///< Records the loop offered.
  std::uint64_t dropped = 0;       ///< Records refused because the queue was full (lost for good).
  std::uint64_t written = 0;       ///< Records the writer has handed to the transport.
  std::uint64_t batches = 0;       ///< Batches written.
  std::uint64_t blocked = 0;       ///< Writes that timed out (readers behind); retried, not lost.
  std::uint64_t errors = 0;        ///< Writes that failed otherwise; their records are lost.
  std::size_t queue_capacity = 0;  ///< Records the queue holds.
  std::size_t queue_high_water = 0;  ///< Most records queued at once.
};

/// Where a node's loop hands its cycle records.
class TelemetrySink {
 public:
  virtual ~TelemetrySink() = default;
  /// Queues @p record; never blocks or allocates. @return false (and counts) if it was dropped.
  virtual bool Offer(const CycleRecord& record) noexcept = 0;
  /// The counters so far (any thread).
  virtual TelemetryCounters counters() const noexcept = 0;
  /// Set-up, before the first Offer(): the session of the records (the state samples' id).
  virtual void SetSession(std::uint32_t session_id) noexcept = 0;
  /// Teardown, after the last Offer(): sends what is queued and waits up to @p timeout_s ([s])
  /// for the readers to have it. May block. @return true if everything went out and was taken.
  virtual bool Flush(double timeout_s) noexcept = 0;
};

/// A single-producer single-consumer ring of capacity fixed at construction (the only
/// allocation, value-initialised so that its pages are touched before a loop runs), wait-free on
/// both ends.
template <class T>
class SpscRing {
 public:
  /// @param capacity the most items held at once (>= 1).
  explicit SpscRing(std::size_t capacity)
      : size_(capacity + 1), items_(std::make_unique<T[]>(capacity + 1)) {}
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  /// Producer. @return false if full.
  bool Push(const T& v) noexcept {
    const std::size_t h = head_.load(std::memory_order_relaxed);
    const std::size_t next = h + 1 == size_ ? 0 : h + 1;
    if (next == tail_.load(std::memory_order_acquire)) return false;
    items_[h] = v;
    head_.store(next, std::memory_order_release);
    return true;
  }
  /// Consumer: the oldest item, or nullptr when empty; valid until Pop().
  const T* Front() const noexcept {
    const std::size_t t = tail_.load(std::memory_order_relaxed);
    return t == head_.load(std::memory_order_acquire) ? nullptr : &items_[t];
  }
  /// Consumer: drops the oldest item (after Front() returned it).
  void Pop() noexcept {
    const std::size_t t = tail_.load(std::memory_order_relaxed);
    tail_.store(t + 1 == size_ ? 0 : t + 1, std::memory_order_release);
  }
  /// Items queued now (either thread; a snapshot).
  std::size_t size() const noexcept {
    const std::size_t h = head_.load(std::memory_order_acquire);
    const std::size_t t = tail_.load(std::memory_order_acquire);
    return h >= t ? h - t : h + size_ - t;
  }
  std::size_t capacity() const noexcept { return size_ - 1; }

 private:
  std::size_t size_;
  std::unique_ptr<T[]> items_;
  alignas(64) std::atomic<std::size_t> head_{0};
  alignas(64) std::atomic<std::size_t> tail_{0};
};

}  // namespace hapnet::link
