#include "hapnet/analysis/live.hpp"

#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <optional>
#include <thread>

#include "hapnet.h"
#include "hapnet/analysis/fifo.hpp"
#include "hapnet/control/bilateral_cycle.hpp"
#include "hapnet/dds/peer_watch.hpp"
#include "hapnet/dds/telemetry.hpp"
#include "hapnet/rt/realtime.hpp"

namespace hapnet::analysis {
namespace {

// What the pairing keeps of a cycle. Trivial, so that a FIFO's storage stays untouched (not
// resident) until used.
struct Cycle {
  std::uint64_t sequence;
  std::int64_t t_ns;
  std::int64_t last_round_trip_ns;
  std::uint8_t phase;
  bool transmitted;         // its sample went to the peer (control::kStatusTransmitted)
  std::uint16_t label_set;  // master: the labels of its phase index (RunLive's label_sets)
  double position_m[kMaxAxes];
  double force_N[kMaxAxes];
};

// The FIFOs of cycles are FixedFifo<Cycle>: a deque allocated a block per 290-byte cycle,
// 20 000 allocations a second at 10 kHz.
using CycleFifo = FixedFifo<Cycle>;

// Continuity of one side's stream of cycles: gaps between the cycles received are lost cycles.
struct SideTrack {
  std::uint32_t session = 0;
  bool started = false;
  std::uint64_t next = 0;  // the sequence expected next
  std::uint64_t lost = 0, received = 0, batches = 0, dropped = 0;
  std::uint64_t dropped_before = 0;  // what earlier sessions' nodes dropped
  std::uint64_t last_batch = 0;
  bool new_batch = false;  // the last Offer() began a batch
  std::int64_t newest_t_ns = 0;

  // @return false for a cycle already seen (a repeated batch of this session).
  bool Offer(const dds::TelemetryBatchInfo& b, const link::CycleRecord& r) {
    new_batch = false;
    if (!started || b.session_id != session) {
      if (started) dropped_before += dropped;
      started = true;
      session = b.session_id;
      next = r.sequence;
      dropped = 0;
      last_batch = 0;
    }
    if (b.batch_sequence != last_batch) {
      last_batch = b.batch_sequence;
      new_batch = true;
      ++batches;
      dropped = b.dropped_records;
    }
    if (r.sequence < next) return false;
    lost += r.sequence - next;
    next = r.sequence + 1;
    ++received;
    newest_t_ns = r.sample_time_ns;
    return true;
  }
  std::uint64_t total_dropped() const { return dropped_before + dropped; }
};

void Fill(const analysis::PairModes& pm, int n, const Cycle& m, const Cycle& s,
          hapnet_msg_ModesSample& out) {
  out.axes = static_cast<std::uint8_t>(n);
  out.phase = m.phase;
  out.master_sequence = m.sequence;
  out.slave_sequence = s.sequence;
  out.sample_time_ns = m.t_ns;
  for (int i = 0; i < kMaxAxes; ++i) {
    const bool u = i < n;
    out.master_position_modes_m[i] = u ? pm.master.position_modes_m(i) : 0.0;
    out.master_force_modes_N[i] = u ? pm.master.force_modes_N(i) : 0.0;
    out.slave_position_modes_m[i] = u ? pm.slave.position_modes_m(i) : 0.0;
    out.slave_force_modes_N[i] = u ? pm.slave.force_modes_N(i) : 0.0;
    out.master_content_x[i] = u ? pm.master.content_position(i) : 0.0;
    out.master_content_f[i] = u ? pm.master.content_force(i) : 0.0;
    out.slave_content_x[i] = u ? pm.slave.content_position(i) : 0.0;
    out.slave_content_f[i] = u ? pm.slave.content_force(i) : 0.0;
  }
  out.master_thd_x = pm.master.thd_position;
  out.master_thd_f = pm.master.thd_force;
  out.slave_thd_x = pm.slave.thd_position;
  out.slave_thd_f = pm.slave.thd_force;
}

std::int64_t RealtimeNow() {
  timespec t{};
  clock_gettime(CLOCK_REALTIME, &t);
  return static_cast<std::int64_t>(t.tv_sec) * 1000000000LL + t.tv_nsec;
}

// Throws record::RecordingError if @p path cannot be written, and leaves no file behind that
// was not there (a run stopped before the master's first batch writes no output).
void CheckCanCreate(const std::string& path) {
  const bool existed = access(path.c_str(), F_OK) == 0;
  if (existed ? access(path.c_str(), W_OK) != 0 : !std::ofstream(path, std::ios::app)) {
    throw record::RecordingError(path + ": cannot create the file");
  }
  if (!existed) std::remove(path.c_str());
}

// Cycles of one side waiting for their partner: at most 10 s of them at 10 kHz.
constexpr std::size_t kMaxPendingCycles = 100000;

}  // namespace

LiveStats RunLive(const LiveOptions& o, const std::atomic<bool>& stop, PhaseSummary* summary) {
  const int n = static_cast<int>(o.angles_deg.size());
  PairAnalyzer analyzer(modal::DfsTransform::FromDegrees(o.angles_deg), o.floors);
  dds::Participant participant(o.dds);
  dds::TelemetrySubscriber master_reader(participant, control::Side::kMaster, n, o.history_batches);
  dds::TelemetrySubscriber slave_reader(participant, control::Side::kSlave, n, o.history_batches);
  dds::Writer<hapnet_msg_ModesSample> modes_writer(participant, &hapnet_msg_ModesSample_desc,
                                                   "modes");
  if (o.receive_priority > 0) {
    rt::RealtimeConfig rtc;
    rtc.lock_memory = false;
    rtc.priority = o.receive_priority;
    rtc.cpu_dma_latency_us = -1;
    for (const auto& w : rt::ApplyRealtimeToThreads(rt::CycloneSamplePathThreads(), rtc)) {
      std::fprintf(stderr, "hapnet-analyzer: %s\n", w.c_str());
    }
  }
  std::optional<dds::PeerWatchThread> peer_watch;
  if (o.dds.security.enabled) {
    peer_watch.emplace(participant,
                       std::vector<dds_entity_t>{master_reader.reader(), slave_reader.reader()},
                       std::vector<dds_entity_t>{modes_writer.get()}, "analyzer");
  }
  // The phase labels come with the master's telemetry; the outputs, whose columns depend on
  // whether there are any, are opened with its first batch. Whether they can be written is
  // checked now.
  for (const std::string* path : {&o.recording, &o.modes}) {
    if (!path->empty()) CheckCanCreate(*path);
  }
  // Every set of labels the master's sessions have brought (a new master process may run
  // another scenario): each master cycle keeps the index of the set its batch came with.
  std::vector<std::vector<std::string>> label_sets(1);
  std::uint16_t label_set = 0;
  bool labels_known = false;
  std::optional<record::RecordingWriter> rec;
  std::optional<ModesCsvWriter> modes;
  const auto open_outputs = [&] {
    const bool with_phase = !label_sets[label_set].empty();
    if (!o.recording.empty() && !rec) {
      rec.emplace(o.recording,
                  record::Metadata{{"angles_deg", record::JoinNumbers(o.angles_deg)},
                                   {"generator", "hapnet-analyzer live"},
                                   {"dds_domain", std::to_string(o.dds.domain)},
                                   {"topic_prefix", o.dds.topic_prefix}},
                  n, with_phase, record::PairExtraColumns());
    }
    if (!o.modes.empty() && !modes) {
      modes.emplace(o.modes, analyzer.transform().mode_names(), with_phase);
    }
  };
  if (summary) *summary = PhaseSummary(analyzer.transform().mode_names());

  std::optional<dashboard::Dashboard> dash;
  if (o.dashboard.enabled()) {
    dashboard::Layout layout;
    layout.angles_deg = o.angles_deg;
    layout.mode_names = analyzer.transform().mode_names();
    layout.recording_metadata = {{"angles_deg", record::JoinNumbers(o.angles_deg)},
                                 {"generator", "hapnet-analyzer live (dashboard download)"},
                                 {"dds_domain", std::to_string(o.dds.domain)},
                                 {"topic_prefix", o.dds.topic_prefix}};
    dash.emplace(o.dashboard, std::move(layout));
    std::fprintf(stderr, "hapnet-analyzer: dashboard at %s\n", dash->url().c_str());
  }

  LiveStats st;
  SideTrack mtrack, strack;
  CycleFifo pending_master(kMaxPendingCycles);
  CycleFifo recent_slave(kMaxPendingCycles);
  record::RecordingRow row;
  row.master_position_m.resize(n);
  row.slave_position_m.resize(n);
  row.master_force_N.resize(n);
  row.slave_force_N.resize(n);
  PairModes pm;
  hapnet_msg_ModesSample out{};
  std::int64_t t0_ns = 0;
  double skew_sum = 0.0;
  const auto start = std::chrono::steady_clock::now();
  auto last_master = start;
  bool seen_master = false;
  auto next_status = start + std::chrono::milliseconds(
                                 static_cast<long>(std::max(o.status_interval_s, 0.1) * 1000));
  std::uint64_t status_m = 0, status_s = 0;
  static const std::string kNoPhase;
  static const std::string kCoupling = "coupling";
  const auto wait_ns = static_cast<std::int64_t>(o.pairing_wait_s * 1e9);
  int modes_subscribers = 0;  // matched readers of the modes topic, checked once per wakeup
  const auto max_skew_ns = static_cast<std::int64_t>(o.max_pair_skew_s * 1e9);

  auto emit = [&](const Cycle& m, const Cycle& s) {
    if (t0_ns == 0) t0_ns = m.t_ns;
    row.t_s = static_cast<double>(m.t_ns - t0_ns) * 1e-9;
    for (int i = 0; i < n; ++i) {
      row.master_position_m(i) = m.position_m[i];
      row.slave_position_m(i) = s.position_m[i];
      row.master_force_N(i) = m.force_N[i];
      row.slave_force_N(i) = s.force_N[i];
    }
    analyzer.Analyze(row, pm);
    // Before the master's scenario starts (waiting for and ramping in the coupling).
    const std::vector<std::string>& labels = label_sets[m.label_set];
    const std::string& label = m.phase < labels.size() ? labels[m.phase]
                               : !labels.empty()       ? kCoupling
                                                       : kNoPhase;
    const double skew = static_cast<double>(m.t_ns - s.t_ns) * 1e-9;
    skew_sum += std::abs(skew);
    // m_sent and s_sent mark the rows whose sample went to the peer (all without a deadband).
    const double extras[record::kPairExtraColumns] = {
        static_cast<double>(m.sequence), static_cast<double>(s.sequence), skew,
        m.transmitted ? 1.0 : 0.0, s.transmitted ? 1.0 : 0.0};
    if (rec) rec->Write(row, label, extras);
    if (modes) modes->Write(row.t_s, label, pm);
    if (summary) summary->Add(row, label, pm);
    if (dash) dash->FeedPair(row, label, pm, extras);
    // Serialising 10 000 samples a second for nobody cost the analyzer a tenth of its time.
    if (modes_subscribers > 0) {
      Fill(pm, n, m, s, out);
      modes_writer.Write(out, m.t_ns);
    }
    st.last_round_trip_us = static_cast<double>(m.last_round_trip_ns) / 1000.0;
    ++st.rows;
  };

  // Both streams are complete and in order, so a merge finds each master cycle's nearest slave
  // cycle: of the slave cycles around its time, the two that bracket it.
  auto pair_ready = [&](bool flush) {
    while (!pending_master.empty()) {
      const Cycle& m = pending_master.front();
      while (recent_slave.size() >= 2 && recent_slave[1].t_ns <= m.t_ns) recent_slave.pop_front();
      const bool later_slave = !recent_slave.empty() && recent_slave.back().t_ns >= m.t_ns;
      const bool waited = pending_master.back().t_ns - m.t_ns > wait_ns;
      if (!later_slave && !waited && !flush) return;
      if (recent_slave.empty()) {
        ++st.unpaired;
      } else {
        const Cycle* best = &recent_slave.front();
        if (recent_slave.size() >= 2 &&
            std::llabs(recent_slave[1].t_ns - m.t_ns) < std::llabs(best->t_ns - m.t_ns)) {
          best = &recent_slave[1];
        }
        // Pairs are made by the nodes' sample times (synchronised clocks): a nearest slave cycle
        // this far off is from before an outage of the slave. No pair then.
        if (std::llabs(best->t_ns - m.t_ns) > max_skew_ns) {
          ++st.unpaired;
        } else {
          emit(m, *best);
        }
      }
      pending_master.pop_front();
    }
  };

  // The master's phase labels, from each of its batches. The outputs keep the columns they were
  // opened with (a phase column or not).
  const auto take_labels = [&](const dds::TelemetryBatchInfo& b) {
    const std::vector<std::string>& now = label_sets[label_set];
    bool same = labels_known && static_cast<int>(now.size()) == b.phase_label_count;
    for (int i = 0; same && i < b.phase_label_count; ++i) same = now[i] == b.phase_labels[i];
    if (same) return;
    if (labels_known && label_sets.size() < 65535) {
      label_sets.emplace_back();
      label_set = static_cast<std::uint16_t>(label_sets.size() - 1);
    }
    label_sets[label_set].assign(b.phase_labels, b.phase_labels + b.phase_label_count);
    labels_known = true;
    if (dash) dash->SetPhaseLabels(label_sets[label_set]);
    open_outputs();
  };

  const auto take = [&](dds::TelemetrySubscriber& reader, bool is_master) {
    SideTrack& track = is_master ? mtrack : strack;
    link::CycleRecord last{};
    std::uint64_t in_batch = 0;
    const auto feed_node = [&](const link::CycleRecord& r, std::uint64_t samples) {
      dashboard::NodeView v;
      v.coupling_state = r.coupling_state;
      v.reason = static_cast<std::uint8_t>(control::StatusReason(r.status));
      v.round_trip_us = static_cast<double>(r.last_round_trip_ns) * 1e-3;
      v.age_ms = static_cast<double>(RealtimeNow() - r.sample_time_ns) * 1e-6;
      v.lost = track.lost;
      v.sequence = r.sequence;
      v.samples = samples;
      dash->FeedNode(is_master ? 0 : 1, v);
    };
    const int k = reader.Take([&](const dds::TelemetryBatchInfo& b, const link::CycleRecord& r) {
      const bool fresh = track.Offer(b, r);
      if (is_master && track.new_batch) take_labels(b);
      if (!fresh) return;
      // A change of state is fed at once (the page lists it as an event); the rest once a batch.
      if (dash && in_batch > 0 && r.coupling_state != last.coupling_state) {
        feed_node(last, in_batch);
        in_batch = 0;
      }
      last = r;
      ++in_batch;
      CycleFifo& fifo = is_master ? pending_master : recent_slave;
      if (fifo.size() == fifo.capacity()) {
        fifo.pop_front();
        if (is_master) ++st.unpaired;
      }
      Cycle& c = fifo.push_back();
      c.sequence = r.sequence;
      c.t_ns = r.sample_time_ns;
      c.last_round_trip_ns = r.last_round_trip_ns;
      c.phase = r.phase;
      c.transmitted = (r.status & control::kStatusTransmitted) != 0;
      c.label_set = label_set;
      std::memcpy(c.position_m, r.position_m, sizeof c.position_m);
      std::memcpy(c.force_N, r.force_N, sizeof c.force_N);
    });
    if (dash && in_batch > 0) feed_node(last, in_batch);
    if (is_master && in_batch > 0) {
      seen_master = true;
      last_master = std::chrono::steady_clock::now();
    }
    return k;
  };

  while (!stop.load()) {
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - start).count();
    if (o.duration_s > 0 && elapsed >= o.duration_s) break;
    if (o.idle_stop_s > 0 && seen_master &&
        std::chrono::duration<double>(now - last_master).count() > o.idle_stop_s) {
      break;
    }
    // The batches come every few milliseconds; a wakeup per batch period is enough.
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    modes_subscribers = modes_writer.MatchedReaders();
    // Each take drains what has arrived (a backlog after a stall too); pairs follow at once.
    take(master_reader, true);
    take(slave_reader, false);
    pair_ready(false);
    // Slave cycles before the newest master cycle are no longer needed (the master's stream is
    // in order), but for the one that brackets it; the slave stream may run ahead.
    if (pending_master.empty()) {
      while (recent_slave.size() >= 2 && recent_slave[1].t_ns <= mtrack.newest_t_ns) {
        recent_slave.pop_front();
      }
    }
    pending_master.Compact();
    recent_slave.Compact();
    if (rec) rec->FlushIfDue();
    if (dash) dash->FlushPending();
    if (o.status_interval_s > 0 && now >= next_status) {
      next_status += std::chrono::milliseconds(static_cast<long>(o.status_interval_s * 1000));
      std::fprintf(stderr,
                   "hapnet-analyzer: %6.1f s  master %5.0f Hz  slave %5.0f Hz  lost m %llu s %llu"
                   "  rtt %7.1f us  THD x_s %.4f  rows %ld\n",
                   elapsed, static_cast<double>(mtrack.received - status_m) / o.status_interval_s,
                   static_cast<double>(strack.received - status_s) / o.status_interval_s,
                   static_cast<unsigned long long>(mtrack.lost),
                   static_cast<unsigned long long>(strack.lost), st.last_round_trip_us,
                   pm.slave.thd_position, st.rows);
      status_m = mtrack.received;
      status_s = strack.received;
    }
  }
  // What arrived while the loop ended (the nodes' last batches, flushed at their exit).
  while (take(master_reader, true) + take(slave_reader, false) > 0) pair_ready(false);
  pair_ready(true);
  open_outputs();  // a run without a master still leaves the outputs' headers
  if (rec) rec->Close();
  if (modes) modes->Close();
  st.master_samples = mtrack.received;
  st.slave_samples = strack.received;
  st.master_lost = mtrack.lost;
  st.slave_lost = strack.lost;
  st.master_dropped = mtrack.total_dropped();
  st.slave_dropped = strack.total_dropped();
  st.master_batches = mtrack.batches;
  st.slave_batches = strack.batches;
  st.invalid = master_reader.invalid() + slave_reader.invalid();
  st.refused_participants = peer_watch ? peer_watch->reported() : 0;
  st.dashboard_frames = dash ? dash->frames() : 0;
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  st.mean_pair_skew_ms = st.rows ? skew_sum / static_cast<double>(st.rows) * 1e3 : 0.0;
  return st;
}

}  // namespace hapnet::analysis
