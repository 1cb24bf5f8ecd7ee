#pragma once
/// @file
/// A bilateral node (master or slave): its fixed-rate loop on its own drives, and the DDS
/// threads that exchange samples with the peer.
///
/// Threads:
///  - loop (SCHED_FIFO if allowed): read drives, observers, supervisor, bilateral law, write
///    drives, hand the own sample to the sender. No allocation, locks, exceptions or I/O.
///  - receiver: waits on the peer topic, validates samples, tracks sequences and round trips, and
///    puts the newest accepted sample into a lock-free mailbox.
///  - sender: woken by the loop (semaphore), publishes every queued own sample.
///  - the caller's thread: status lines and event logging, from lock-free queues and counters.

#include <semaphore.h>

#include <atomic>
#include <memory>
#include <string>
#include <thread>

#include "hapnet.h"
#include "hapnet/control/side_controller.hpp"
#include "hapnet/dds/dds.hpp"
#include "hapnet/dds/latest.hpp"
#include "hapnet/dds/peer_watch.hpp"
#include "hapnet/node/delay_line.hpp"
#include "hapnet/node/delay_variation.hpp"
#include "hapnet/node/drive.hpp"
#include "hapnet/node/node_config.hpp"
#include "hapnet/node/realtime.hpp"
#include "hapnet/node/supervisor.hpp"

namespace hapnet::node {

/// Status bits of a StateSample.
enum StatusFlags : std::uint32_t {
  kStatusSaturated = 1u << 0,
  kStatusNonFinite = 1u << 1,
  kStatusDriveFault = 1u << 2,
  kStatusSafe = 1u << 3,
};

/// Something the loop reports; logged by a non-real-time thread.
struct NodeEvent {
  enum class Kind : std::uint8_t { kStartedRampIn, kCoupled, kEnteredSafe };
  Kind kind = Kind::kEnteredSafe;
  SafeReason reason = SafeReason::kNone;
  double t_s = 0.0;               ///< Node time. Unit: [s].
  double peer_age_s = 0.0;        ///< Age of the newest peer sample then. Unit: [s].
  double wake_latency_s = 0.0;    ///< Wakeup latency of that cycle. Unit: [s].
  std::int64_t monotonic_ns = 0;  ///< CLOCK_MONOTONIC at the start of that cycle. Unit: [ns].
  /// Max per-cycle command change [N] of the ramp-in that ended here (kCoupled only).
  double ramp_force_step_N = 0.0;
};

/// Name of an event kind as written in the statistics JSON ("ramp_in", "coupled", "safe").
const char* NodeEventName(NodeEvent::Kind k) noexcept;

/// Counters and histograms of a run.
struct NodeStats {
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;
  LatencyHistogram wakeup_latency;  ///< Deadline to wakeup.
  LatencyHistogram compute_time;    ///< Wakeup to end of the cycle's work.
  LatencyHistogram round_trip;      ///< NTP-style round trip to the peer.
  LatencyHistogram peer_age;        ///< Age of the peer sample when the law used it.
  std::uint64_t saturated_cycles = 0;
  std::uint64_t stale_cycles = 0;  ///< Cycles whose newest peer sample was older than the timeout.
  std::uint64_t safe_entries = 0;
  std::uint64_t ramp_ins = 0;
  double max_safe_detection_s = 0.0;   ///< Max (peer age at safe entry - wake latency). Unit: [s].
  double max_ramp_force_step_N = 0.0;  ///< Max per-cycle command change while ramping in.
  double max_coupled_force_step_N = 0.0;  ///< The same while coupled, for comparison.
  std::uint64_t sent = 0, send_errors = 0, send_queue_full = 0;
  std::uint64_t received = 0, accepted = 0, lost = 0, duplicates = 0, out_of_order = 0;
  std::uint64_t invalid = 0, sessions = 0;
  std::uint64_t events_dropped = 0;
  std::uint64_t emulated_lost = 0;           ///< Samples the link emulator dropped.
  std::int64_t first_safe_monotonic_ns = 0;  ///< CLOCK_MONOTONIC of the first safe entry.
  /// Largest distance of any axis from where it was at the first cycle. Unit: [m].
  double max_excursion_m = 0.0;
  /// Participants seen on the domain that never matched this node's topics (security on).
  std::uint64_t refused_participants = 0;
  SafeReason first_safe_reason = SafeReason::kNone;
};

class BilateralNode {
 public:
  /// @param drive the drives (simulated plant or CiA 402 over CAN).
  /// @throws dds::DdsError or std::runtime_error during set-up.
  BilateralNode(const NodeConfig& config, std::unique_ptr<DriveInterface> drive);
  ~BilateralNode();
  BilateralNode(const BilateralNode&) = delete;
  BilateralNode& operator=(const BilateralNode&) = delete;

  /// Runs until @p stop is set or the configured duration or scenario ends, then puts the
  /// drives in their safe state. Logs events and status lines on this thread.
  void Run(const std::atomic<bool>& stop);

  /// One control cycle at node time @p t_s with wakeup latency @p wake_latency_ns. Public for
  /// tests; Run() calls it from the loop thread.
  void Cycle(double t_s, std::int64_t wake_latency_ns) noexcept;

  /// Starts and stops the DDS threads (Run() does this itself).
  void StartCommunication();
  void StopCommunication();

  const NodeStats& stats() const noexcept { return stats_; }
  CouplingState state() const noexcept { return supervisor_.state(); }
  /// The statistics as JSON.
  std::string StatsJson() const;
  /// A one-screen text summary of the statistics.
  std::string StatsText() const;
  /// Writes the latency recording (one row per received peer sample) and the loop-timing
  /// histograms (@p path with "-loop" before the extension) if recording was enabled.
  /// @throws std::runtime_error on a write error.
  void WriteLatencyRecord(const std::string& path) const;

 private:
  struct Incoming {
    hapnet_msg_StateSample sample;
    std::int64_t rx_monotonic_ns;
    std::int64_t rx_realtime_ns;       ///< CLOCK_REALTIME at the take (t4 of the echo).
    std::int64_t source_time_ns;       ///< The peer's dds_write_ts timestamp (t3).
    std::int64_t excess_delay_ns = 0;  ///< Queueing delay on the way (DelayVariation).
  };
  /// One received peer sample of a latency recording (all times in ns).
  struct LatencyRecord {
    std::uint64_t peer_sequence;
    std::uint64_t echo_sequence;  ///< our sequence the peer echoes (0: none)
    std::int64_t t1;              ///< our CLOCK_REALTIME send time of echo_sequence
    std::int64_t t2;              ///< peer receive of it: t3 - echo_hold
    std::int64_t t3;              ///< peer send (source timestamp)
    std::int64_t t4;              ///< our receive (CLOCK_REALTIME, after emulated delay)
    std::int64_t round_trip;      ///< from the monotonic clocks, as the node measures it
  };
  struct Outgoing {
    hapnet_msg_StateSample sample;
    std::int64_t echo_rx_monotonic_ns;
  };
  void ReceiveLoop() noexcept;
  void SendLoop() noexcept;
  bool ValidPeer(const hapnet_msg_StateSample& s) const noexcept;
  void SafeCurrent(AxisVector& current) noexcept;
  void DrainEvents();
  /// Max per-cycle command change of the ramp-in under way (loop thread). Unit: [N].
  double ramp_step_N_ = 0.0;
  /// Events of the run for the statistics JSON, oldest first; capped at kMaxEventLog.
  std::vector<NodeEvent> event_log_;
  static constexpr std::size_t kMaxEventLog = 1000;
  std::uint64_t events_not_listed_ = 0;  ///< Events beyond kMaxEventLog (logged, not listed).

  NodeConfig config_;
  std::unique_ptr<DriveInterface> drive_;
  bool scenario_started_ = false;
  double scenario_origin_s_ = 0.0;
  control::SideController controller_;
  CouplingSupervisor supervisor_;
  dds::Participant participant_;
  dds::Writer<hapnet_msg_StateSample> writer_;
  dds::Reader<hapnet_msg_StateSample> reader_;
  // Latency runs with a payload: probe topics in place of the state topics.
  std::unique_ptr<dds::Writer<hapnet_msg_LatencyProbe>> probe_writer_;
  std::unique_ptr<dds::Reader<hapnet_msg_LatencyProbe>> probe_reader_;
  std::vector<std::uint8_t> probe_payload_;
  std::unique_ptr<dds::PeerWatchThread> peer_watch_;  // with DDS Security only

  // Loop state (loop thread only).
  AxisVector position_, current_, bilateral_current_, safe_current_, entry_current_, last_current_;
  AxisVector hold_position_, alignment_offset_, start_position_;
  control::SideState peer_state_;
  bool have_peer_ = false;
  std::uint64_t peer_sequence_ = 0;
  std::int64_t peer_rx_ns_ = 0;
  std::int64_t peer_excess_ns_ = 0;  ///< Queueing delay of the newest peer sample. Unit: [ns].
  std::uint64_t sequence_ = 0;
  std::uint32_t session_id_;
  std::uint32_t control_status_ = 0;
  std::int64_t origin_ns_ = 0;
  NodeStats stats_;

  // Cross-thread.
  dds::LatestMailbox<Incoming> inbox_;
  std::unique_ptr<DelayLine<Incoming>> emulator_;  // receiver thread only; null when off
  SpscQueue<Outgoing, 64> outbox_;  // every sample is sent, so gaps at the peer are real loss
  sem_t send_signal_;
  SpscQueue<NodeEvent, 256> events_;
  std::atomic<bool> comm_stop_{false};
  std::atomic<bool> loop_done_{false};
  std::atomic<std::int64_t> last_round_trip_ns_{0};
  std::atomic<std::int64_t> round_trip_floor_ns_{0};  ///< Windowed minimum round trip [ns].
  std::atomic<int> live_state_{0};
  std::atomic<std::uint64_t> live_accepted_{0}, live_lost_{0}, live_cycles_{0};
  static constexpr std::size_t kSendRing = 4096;
  std::unique_ptr<std::atomic<std::int64_t>[]> send_times_;
  std::unique_ptr<std::atomic<std::int64_t>[]> send_times_realtime_;
  std::vector<LatencyRecord> latency_records_;  // receiver thread; preallocated
  std::size_t latency_count_ = 0;
  std::thread receiver_, sender_;
  bool comm_running_ = false;
};

}  // namespace hapnet::node
