#pragma once
/// @file
/// What a node reports: counters and histograms of its run, the events its loop raises (queued
/// wait-free for the logging thread), live values for status lines, and the statistics as JSON
/// (nlohmann::json) and as text. The loop thread writes through OnCycle() only; everything else
/// runs on the caller's thread.

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "hapnet/control/bilateral_cycle.hpp"
#include "hapnet/link/peer_inbox.hpp"
#include "hapnet/link/peer_link.hpp"
#include "hapnet/link/spsc_queue.hpp"
#include "hapnet/node/realtime.hpp"

namespace hapnet::node {

using control::CouplingState;
using control::SafeReason;

/// Something the loop reports; logged by a non-real-time thread.
struct NodeEvent {
  /// kWaiting: the reason for waiting changed (SafeReason::kPeerTooOld).
  enum class Kind : std::uint8_t { kStartedRampIn, kCoupled, kEnteredSafe, kWaiting };
  Kind kind = Kind::kEnteredSafe;
  SafeReason reason = SafeReason::kNone;
  double t_s = 0.0;               ///< Node time. Unit: [s].
  double peer_age_s = 0.0;        ///< Age of the newest peer sample then. Unit: [s].
  double wake_latency_s = 0.0;    ///< Wakeup latency of that cycle. Unit: [s].
  std::int64_t monotonic_ns = 0;  ///< CLOCK_MONOTONIC at the start of that cycle. Unit: [ns].
  /// Max per-cycle command change [N] of the ramp-in that ended here (kCoupled only).
  double ramp_force_step_N = 0.0;
  int limit_axis = 0;            ///< 1-based axis that broke a limit (travel or velocity); 0: none.
  double limit_value = 0.0;      ///< Its position [m] or velocity [m/s].
  double since_arrival_s = 0.0;  ///< Time since the newest peer sample arrived then. Unit: [s].
};

/// Name of an event kind as written in the statistics JSON ("ramp_in", "coupled", "safe",
/// "waiting").
const char* NodeEventName(NodeEvent::Kind k) noexcept;

/// The delay compensation of a run, for the statistics.
struct CompensationStats {
  const char* method = "none";
  double dissipated_J = 0.0;  ///< Energy the passivity controller took out (all axes). [J]
  double min_margin_J = 0.0;  ///< Lowest passivity-observer margin seen (>= 0: passive). [J]
  /// Model mediation: the weight of the model at the end of the run, in [0, 1].
  double mediation = 0.0;
  /// Model mediation, master: energy the rendered port's passivity controller took out, and the
  /// observer's account at the end (E_0 plus the operator's work; ModelRenderer). [J]
  double mmt_dissipated_J = 0.0;
  double mmt_energy_J = 0.0;
};

/// Counters and histograms of a run.
struct NodeStats {
  std::uint64_t cycles = 0;
  std::uint64_t overruns = 0;
  LatencyHistogram wakeup_latency;  ///< Deadline to wakeup.
  LatencyHistogram compute_time;    ///< The cycle without its publish: drives, peer, control.
  LatencyHistogram publish_time;    ///< The link's Publish() alone (the DDS write).
  LatencyHistogram cycle_time;      ///< Wakeup to the end of the cycle (compute plus publish).
  LatencyHistogram peer_age;        ///< Age of the peer sample when the law used it.
  LatencyHistogram round_trip;      ///< NTP-style round trip (copied at the end of the run).
  std::uint64_t saturated_cycles = 0;
  /// Cycles whose newest peer sample was not fresh: none arrived for longer than peer_timeout_s,
  /// or it was older than max_delay_s.
  std::uint64_t stale_cycles = 0;
  std::uint64_t safe_entries = 0;
  std::uint64_t ramp_ins = 0;
  /// Max over kPeerTimeout entries of (time since the last peer arrival at safe entry - wake
  /// latency): how long after the last arrival a cut or stall was detected. Unit: [s].
  double max_safe_detection_s = 0.0;
  double max_ramp_force_step_N = 0.0;     ///< Max per-cycle command change while ramping in.
  double max_coupled_force_step_N = 0.0;  ///< The same while coupled, for comparison.
  std::uint64_t events_dropped = 0;
  std::int64_t first_safe_monotonic_ns = 0;  ///< CLOCK_MONOTONIC of the first safe entry.
  /// CLOCK_MONOTONIC at the end of the last cycle: when the loop stopped (by its duration, the
  /// scenario's end or a signal), for a peer's "after this node stopped". Unit: [ns].
  std::int64_t last_cycle_end_monotonic_ns = 0;
  /// Largest distance of any axis from where it was at the first cycle. Unit: [m].
  double max_excursion_m = 0.0;
  /// Participants seen on the domain that never matched this node's topics (security on).
  std::uint64_t refused_participants = 0;
  SafeReason first_safe_reason = SafeReason::kNone;
  link::InboxCounters peer;  ///< The peer stream (copied at the end of the run).
  link::LinkCounters link;   ///< The transport (copied at the end of the run).
  /// The telemetry path (copied at the end of the run; all 0 without one).
  link::TelemetryCounters telemetry;
  bool has_telemetry = false;  ///< The node published telemetry.
};

/// Fixed facts of a run for the statistics.
struct RunInfo {
  std::string side;
  double rate_hz = 0.0;
  int axes = 0;
  double peer_timeout_s = 0.0;  ///< watchdog.peer_timeout_s. Unit: [s].
  double max_delay_s = 0.0;     ///< watchdog.max_delay_s. Unit: [s].
  bool security = false;
  /// `link.deadband`: "off", or its space and reconstruction ("axes, predict").
  std::string deadband = "off";
  /// The bilateral law: "per axis" or the named modes of `control.modal_space`
  /// (control::DescribeModalControl).
  std::string control_law = "per axis";
};

class Telemetry {
 public:
  explicit Telemetry(RunInfo info) : info_(std::move(info)) {}

  /// Loop thread: accounts one cycle's decision and queues its events. @p peer_age_s is the
  /// newest peer sample's estimated age, @p since_arrival_s the time since it arrived (both
  /// [s], as in control::PeerView).
  void OnCycle(const control::CycleResult& r, double t_s, double peer_age_s, double since_arrival_s,
               bool have_peer, std::int64_t wake_latency_ns, std::int64_t cycle_start_ns) noexcept;
  /// Loop thread: the cycle's timing after its publish: the whole cycle and the publish alone,
  /// and the cycle's end (CLOCK_MONOTONIC, @p end_monotonic_ns). Unit: [ns].
  void OnCycleEnd(std::int64_t cycle_ns, std::int64_t publish_ns, std::int64_t end_monotonic_ns,
                  std::uint64_t overruns, const link::PeerInbox& inbox) noexcept;

  /// Caller's thread: pops queued events into the event log; @p log is called for each.
  template <class F>
  void DrainEvents(F&& log) {
    NodeEvent e;
    while (events_.Pop(e)) {
      if (event_log_.size() < kMaxEventLog) {
        event_log_.push_back(e);
      } else {
        ++events_not_listed_;
      }
      log(e);
    }
  }

  /// Live values for status lines (any thread).
  std::uint64_t live_cycles() const noexcept { return live_cycles_.load(); }
  std::uint64_t live_accepted() const noexcept { return live_accepted_.load(); }
  std::uint64_t live_lost() const noexcept { return live_lost_.load(); }
  std::int64_t live_round_trip_ns() const noexcept { return live_rtt_.load(); }
  CouplingState live_state() const noexcept {
    return static_cast<CouplingState>(live_state_.load());
  }

  /// After the loop: the end-of-run counters of the peer stream and the transport.
  void Finish(const link::PeerInbox& inbox, const link::LinkCounters& link);

  NodeStats& stats() noexcept { return stats_; }
  const NodeStats& stats() const noexcept { return stats_; }
  /// The statistics as a JSON document; @p drive_json is the drive backend's object.
  std::string Json(CouplingState final_state, SafeReason final_reason,
                   const std::string& drive_json, std::uint64_t security_messages,
                   const CompensationStats& compensation = CompensationStats{}) const;
  /// A one-screen text summary.
  std::string Text(CouplingState final_state, SafeReason final_reason) const;

 private:
  RunInfo info_;
  NodeStats stats_;
  double ramp_step_N_ = 0.0;
  link::SpscQueue<NodeEvent, 256> events_;
  std::vector<NodeEvent> event_log_;
  static constexpr std::size_t kMaxEventLog = 1000;
  std::uint64_t events_not_listed_ = 0;
  std::atomic<std::uint64_t> live_cycles_{0}, live_accepted_{0}, live_lost_{0};
  std::atomic<std::int64_t> live_rtt_{0};
  std::atomic<int> live_state_{0};
};

}  // namespace hapnet::node
