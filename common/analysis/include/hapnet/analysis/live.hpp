#pragma once
/// @file
/// `hapnet-analyzer live`: subscribes to both sides' telemetry (reliable batches of every cycle,
/// apart from the best-effort control exchange; dds/telemetry.hpp), pairs master and slave
/// cycles by time, and runs the same per-sample analysis as the offline path. It writes the same
/// recording and modes CSVs, publishes the results on "<prefix>modes", and prints a status line
/// each second.

#include <atomic>
#include <string>
#include <vector>

#include "hapnet/analysis/offline.hpp"
#include "hapnet/dashboard/dashboard.hpp"
#include "hapnet/dds/dds.hpp"

namespace hapnet::analysis {

/// Settings of a live run (from the analyzer YAML and the command line).
struct LiveOptions {
  dds::DdsSettings dds;
  /// Actuator angles. Unit: [deg]. (The phase labels come with the master's telemetry.)
  std::vector<double> angles_deg;
  modal::IndexFloors floors;
  std::string recording;    ///< Recording CSV to write ("" = none).
  std::string modes;        ///< Modes CSV to write ("" = none).
  double duration_s = 0.0;  ///< Stop after this long (0 = until signalled).
  /// Stop this long after the master's samples stop (0 = never). Unit: [s].
  double idle_stop_s = 0.0;
  double status_interval_s = 1.0;  ///< Unit: [s]; 0 = no status lines.
  /// Pair a master cycle with the slave cycle nearest in time. A master cycle with no later slave
  /// cycle yet waits until the master's own stream is this far past it (stream time: a stopped
  /// analyzer that catches up does not count as waiting), then pairs with the newest slave cycle
  /// or none. Unit: [s].
  double pairing_wait_s = 2.0;
  /// A master sample whose nearest slave sample (by the nodes' sample times, like the pairing)
  /// is further off than this is not paired: the slave is cut off, its newest sample is from
  /// before the outage, or from a burst of held-back samples after it. Unit: [s].
  double max_pair_skew_s = 0.1;
  /// Telemetry batches each reader holds until the analyzer takes them (reliable: a full reader
  /// holds the nodes' writers back, it loses nothing). 250 batches: 10 s at the nodes' default
  /// 40 ms a batch (about 28 MB at 10 kHz and N = 5).
  int history_batches = 250;
  /// SCHED_FIFO priority of Cyclone's receive and delivery threads in the analyzer (0 = normal
  /// scheduling). At 10 kHz beside real-time nodes a normal-priority receive thread is starved
  /// and its socket buffer overflows; a priority far below the nodes' (78-80) keeps up without
  /// delaying them.
  int receive_priority = 0;
  /// The live web page (`dashboard:` or --http); off unless a port is given.
  dashboard::DashboardOptions dashboard;
};

/// Counters of a live run.
struct LiveStats {
  long rows = 0;
  std::uint64_t master_samples = 0, slave_samples = 0;  ///< Cycles received.
  /// Cycles missing between those received (sequence gaps; after the first one seen).
  std::uint64_t master_lost = 0, slave_lost = 0;
  /// Cycles the nodes' own telemetry queues dropped (as the newest batch of each reports).
  std::uint64_t master_dropped = 0, slave_dropped = 0;
  std::uint64_t master_batches = 0, slave_batches = 0;
  std::uint64_t invalid = 0;  ///< Batches refused (wrong side or N, bad sizes, non-finite).
  double seconds = 0.0;
  double mean_pair_skew_ms = 0.0;  ///< Mean |t_master - t_slave| of the pairs. Unit: [ms].
  double last_round_trip_us = 0.0;
  /// Participants that never matched the analyzer's topics (DDS Security on; see PeerWatch).
  std::uint64_t refused_participants = 0;
  /// Master samples left unpaired because no slave sample was within max_pair_skew_s.
  std::uint64_t unpaired = 0;
  std::uint64_t dashboard_frames = 0;  ///< Frames the dashboard built (0 without one).
};

/// Runs until @p stop, the duration, or the idle stop (the analyzer's YAML is read by
/// app::LoadAnalyzerConfig). @return the statistics and the summary.
/// With a dashboard, its URL is printed on stderr once it listens.
/// @throws dds::DdsError, record::RecordingError, or std::runtime_error (the dashboard cannot
/// listen) during set-up.
LiveStats RunLive(const LiveOptions& options, const std::atomic<bool>& stop, PhaseSummary* summary);

}  // namespace hapnet::analysis
