#pragma once
/// @file
/// The telemetry path over Cyclone DDS, apart from the best-effort control exchange: each node
/// publishes its cycles in batches (TelemetryBatch, `batch_s` of cycles each) on the reliable
/// topic "<prefix>master_telemetry" or "<prefix>slave_telemetry", and the analyzer takes every
/// one of them.
///
/// The loop only copies its CycleRecord into a wait-free ring (TelemetryPublisher::Offer). A
/// writer thread of normal priority wakes once per batch period, packs what is queued and writes
/// it. A reader that is slow or stopped makes that write wait (reliable, bounded history), never
/// the loop: the ring fills instead, and only a ring that is full drops records, counted.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "hapnet.h"
#include "hapnet/control/bilateral.hpp"
#include "hapnet/dds/dds.hpp"
#include "hapnet/link/telemetry_sink.hpp"

namespace hapnet::dds {

/// Settings of a node's telemetry path (YAML `telemetry:`).
struct TelemetryOptions {
  bool enabled = true;  ///< Publish the telemetry topic.
  /// Cycles per batch, as time: one write per period. 40 ms: at 10 kHz a batch a tenth as
  /// costly to receive per cycle as one of 10 ms, and a live view at 25 Hz. Unit: [s].
  double batch_s = 0.04;
  /// The ring between the loop and the writer: how long the readers may hold the writer up before
  /// records are dropped. Unit: [s].
  double queue_s = 2.0;
  /// The writer's history (reliable, KEEP_ALL up to this much, TRANSIENT_LOCAL): what a late
  /// analyzer still gets, and how far a slow one may fall behind before the writer waits (and the
  /// ring fills). Unit: [s].
  double history_s = 3.0;
  /// SCHED_FIFO priority of the writer thread; 0 = normal scheduling. The nodes set it below
  /// Cyclone's receive threads (the loop's priority minus 3): that thread holds the telemetry
  /// writer's lock while it writes, and the receive thread needs the same lock for the
  /// analyzer's acknowledgements, so a writer preempted by ordinary load would hold up the
  /// delivery of the peer's samples behind it.
  int priority = 0;
};

/// Cycles per batch at @p rate_hz ([Hz]): round(batch_s * rate_hz), at least 1, at most 1000
/// (the IDL bound). Throws std::invalid_argument if it would exceed 1000 cycles.
int RecordsPerBatch(const TelemetryOptions& options, double rate_hz);

/// The QoS of the telemetry topics: reliable, TRANSIENT_LOCAL (the last @p depth batches for a
/// late reader: the durability-service history), KEEP_ALL with resource limits of @p depth
/// batches. A writer whose readers are @p depth batches behind waits at most @p max_blocking_s
/// ([s]) for room, then its thread retries while the node's ring fills; a full reader pushes back
/// on the writer instead of dropping. Topics get the reliability and durability alone. The caller
/// deletes the QoS.
dds_qos_t* CreateTelemetryQos(Endpoint endpoint, int depth, double max_blocking_s);

/// The topic name (before the prefix) of @p side's telemetry: "master_telemetry".
std::string TelemetryTopic(control::Side side);

/// Longest phase label a batch carries (the IDL's string<31>). Unit: [characters].
constexpr int kMaxPhaseLabelChars = 31;

/// What is wrong with @p labels as a batch's phase labels ("" if nothing): more than
/// hapnet::msg::MAX_PHASES of them, or a label that is empty, longer than kMaxPhaseLabelChars or
/// has a character other than a letter, a digit, '_' or '-' (a recording's CSV cell).
std::string PhaseLabelsProblem(const std::vector<std::string>& labels);

/// A node's telemetry publisher (link::TelemetrySink).
class TelemetryPublisher final : public link::TelemetrySink {
 public:
  /// @param rate_hz the loop rate ([Hz]), to size the batches, ring and history.
  /// @param phase_labels the labels of the phase indices the records carry (the node's
  ///   scenario; empty without one), sent in every batch.
  /// @throws DdsError or std::invalid_argument (naming the problem) during set-up.
  TelemetryPublisher(const Participant& participant, control::Side side, int axes, double rate_hz,
                     const TelemetryOptions& options,
                     const std::vector<std::string>& phase_labels = {});
  ~TelemetryPublisher() override;
  TelemetryPublisher(const TelemetryPublisher&) = delete;
  TelemetryPublisher& operator=(const TelemetryPublisher&) = delete;

  bool Offer(const link::CycleRecord& record) noexcept override;
  link::TelemetryCounters counters() const noexcept override;
  void SetSession(std::uint32_t session_id) noexcept override;
  bool Flush(double timeout_s) noexcept override;

  dds_entity_t writer() const noexcept { return writer_.get(); }

 private:
  void Run() noexcept;
  void StopThread() noexcept;
  // Packs queued records into the batch (if none is pending) and writes it. @return true if a
  // batch went out; false if the queue was empty or the write must be retried.
  bool WriteOne() noexcept;

  int axes_;
  int per_batch_;
  std::int64_t period_ns_;
  Entity topic_, writer_;
  link::SpscRing<link::CycleRecord> ring_;
  std::vector<hapnet_msg_TelemetryRecord> records_;
  std::vector<double> values_;
  std::unique_ptr<char[][kMaxPhaseLabelChars + 1]> labels_;
  hapnet_msg_TelemetryBatch batch_{};  // its sequences point into records_, values_, labels_
  bool pending_ = false;               // writer thread: batch_ holds records not yet written
  std::uint64_t batch_sequence_ = 0;
  std::atomic<std::uint32_t> session_{0};
  std::atomic<bool> closing_{false};
  std::mutex wake_mu_;  // the writer thread's sleep, cut short by StopThread()
  std::condition_variable wake_;
  // Loop thread.
  std::atomic<std::uint64_t> offered_{0}, dropped_{0};
  std::atomic<std::size_t> high_water_{0};
  // Writer thread.
  std::atomic<std::uint64_t> written_{0}, batches_{0}, blocked_{0}, errors_{0};
  int priority_;
  std::thread thread_;
};

/// The header of a received batch.
struct TelemetryBatchInfo {
  std::uint8_t side = 0;
  int axes = 0;
  std::uint32_t session_id = 0;
  std::uint64_t batch_sequence = 0;
  std::uint64_t dropped_records = 0;  ///< Cycles the sender's queue had dropped so far.
  int records = 0;
  /// The labels of the records' phase indices (NUL-terminated), valid during the callback.
  const char (*phase_labels)[kMaxPhaseLabelChars + 1] = nullptr;
  int phase_label_count = 0;
};

/// The analyzer's reader of one side's telemetry: reliable, KEEP_ALL up to @p depth batches.
class TelemetrySubscriber {
 public:
  /// @throws DdsError during set-up.
  TelemetrySubscriber(const Participant& participant, control::Side side, int axes, int depth);
  ~TelemetrySubscriber();
  TelemetrySubscriber(const TelemetrySubscriber&) = delete;
  TelemetrySubscriber& operator=(const TelemetrySubscriber&) = delete;
  /// Takes every batch received so far. Valid batches (this side, N axes, sizes that agree,
  /// finite positions and forces) are passed to @p on_record record by record, in order; the
  /// others are counted in invalid(). @return the batches taken, or a negative return code.
  int Take(
      const std::function<void(const TelemetryBatchInfo&, const link::CycleRecord&)>& on_record);
  std::uint64_t invalid() const noexcept { return invalid_; }
  dds_entity_t reader() const noexcept { return reader_.get(); }

 private:
  std::uint8_t side_;
  int axes_;
  Entity topic_, reader_;
  std::uint64_t invalid_ = 0;
  // What Take() deserialises into, kept from take to take: Cyclone reuses their sequences'
  // buffers, where a loan's are allocated and freed for every batch.
  std::vector<hapnet_msg_TelemetryBatch> samples_;
};

/// Checks a received batch against @p side and @p axes. @return "" if it is valid, else what is
/// wrong with it (for the analyzer's count and tests).
std::string ValidateTelemetryBatch(const hapnet_msg_TelemetryBatch& batch, std::uint8_t side,
                                   int axes);

}  // namespace hapnet::dds
