#include "hapnet/analysis/live.hpp"
#include "hapnet/node/realtime.hpp"

#include <time.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <optional>
#include <sstream>
#include <thread>

#include "hapnet.h"
#include "hapnet/config/yaml_reader.hpp"
#include "hapnet/control/bilateral_cycle.hpp"
#include "hapnet/dds/dds_config.hpp"
#include "hapnet/dds/peer_watch.hpp"
#include "hapnet/link/sequence.hpp"
#include "hapnet/sim/scenario.hpp"

namespace hapnet::analysis {
namespace {

using config::MapReader;

bool Valid(const hapnet_msg_StateSample& s, std::uint8_t side, int axes) {
  if (s.side != side || s.axes != axes) return false;
  for (int i = 0; i < axes; ++i) {
    if (!std::isfinite(s.position_m[i]) || !std::isfinite(s.force_N[i])) return false;
  }
  return true;
}

void Fill(const analysis::PairModes& pm, int n, const hapnet_msg_StateSample& m,
          const hapnet_msg_StateSample& s, hapnet_msg_ModesSample& out) {
  out.axes = static_cast<std::uint8_t>(n);
  out.phase = m.phase;
  out.master_sequence = m.sequence_number;
  out.slave_sequence = s.sequence_number;
  out.sample_time_ns = m.sample_time_ns;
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

}  // namespace

LiveOptions LoadLiveConfig(const std::string& path) {
  MapReader root = MapReader::LoadFile(path);
  LiveOptions o;
  MapReader d = root.Map("dds");
  o.dds = dds::ReadDdsSettings(d, path, "analyzer");
  const std::string scenario = config::RelativeTo(path, root.String("scenario", ""));
  std::vector<double> scenario_angles;
  if (!scenario.empty()) {
    if (!config::FileExists(scenario)) {
      root.Fail("scenario", "scenario file '" + scenario + "' does not exist");
    }
    const sim::Scenario s = sim::LoadScenario(scenario);
    scenario_angles = s.angles_deg;
    for (const auto& p : s.phases) o.phase_labels.push_back(p.label);
  }
  o.angles_deg =
      root.NumberList("angles_deg", scenario_angles, 1, kMaxAxes, config::Range{-720, 720, false});
  if (o.angles_deg.empty()) root.Fail("", "give 'angles_deg' or a 'scenario' to take them from");
  try {
    (void)modal::DfsTransform::FromDegrees(o.angles_deg);
  } catch (const std::invalid_argument& e) {
    root.Fail("angles_deg", e.what());
  }
  MapReader f = root.Map("floors");
  o.floors.position_m = f.Number("position_m", o.floors.position_m, config::kPositive);
  o.floors.force_N = f.Number("force_N", o.floors.force_N, config::kPositive);
  f.Finish();
  MapReader out = root.Map("output");
  o.recording = config::RelativeTo(path, out.String("recording", ""));
  o.modes = config::RelativeTo(path, out.String("modes", ""));
  out.Finish();
  o.duration_s = root.Number("duration_s", 0.0, config::kNonNegative);
  o.idle_stop_s = root.Number("idle_stop_s", 0.0, config::kNonNegative);
  o.status_interval_s = root.Number("status_interval_s", 1.0, config::kNonNegative);
  o.pairing_wait_s = root.Number("pairing_wait_s", o.pairing_wait_s, config::Range{0, 1, false});
  o.max_pair_skew_s = root.Number("max_pair_skew_s", o.max_pair_skew_s, config::Range{0, 10, true});
  o.history_depth = static_cast<int>(root.Integer("history_depth", o.history_depth, 16, 1000000));
  o.receive_priority = static_cast<int>(root.Integer("receive_priority", 0, 0, 99));
  MapReader dash = root.Map("dashboard");
  o.dashboard = dashboard::ReadDashboard(dash, path);
  root.Finish();
  return o;
}

LiveStats RunLive(const LiveOptions& o, const std::atomic<bool>& stop, PhaseSummary* summary) {
  const int n = static_cast<int>(o.angles_deg.size());
  PairAnalyzer analyzer(modal::DfsTransform::FromDegrees(o.angles_deg), o.floors);
  dds::Participant participant(o.dds);
  dds::Reader<hapnet_msg_StateSample> master_reader(participant, &hapnet_msg_StateSample_desc,
                                                    "master_state", o.history_depth);
  dds::Reader<hapnet_msg_StateSample> slave_reader(participant, &hapnet_msg_StateSample_desc,
                                                   "slave_state", o.history_depth);
  dds::Writer<hapnet_msg_ModesSample> modes_writer(participant, &hapnet_msg_ModesSample_desc,
                                                   "modes");
  if (o.receive_priority > 0) {
    node::RealtimeConfig rt;
    rt.lock_memory = false;
    rt.priority = o.receive_priority;
    rt.cpu_dma_latency_us = -1;
    for (const auto& w : node::ApplyRealtimeToThreads(node::CycloneSamplePathThreads(), rt)) {
      std::fprintf(stderr, "hapnet-analyzer: %s\n", w.c_str());
    }
  }
  // Samples wait for the analysis thread in the readers' histories (history_depth, 0.8 s at
  // 10 kHz) but for the receive thread in a socket buffer that holds about 90 ms: when the
  // nodes leave little CPU, the receive thread must win it. Without CAP_SYS_NICE this is
  // refused, and the analyzer runs as before.
  (void)node::NiceThreads(node::CycloneSamplePathThreads(), -5);
  std::optional<dds::PeerWatchThread> peer_watch;
  if (o.dds.security.enabled) {
    peer_watch.emplace(participant,
                       std::vector<dds_entity_t>{master_reader.get(), slave_reader.get()},
                       std::vector<dds_entity_t>{modes_writer.get()}, "analyzer");
  }
  const bool with_phase = !o.phase_labels.empty();
  std::optional<record::RecordingWriter> rec;
  if (!o.recording.empty()) {
    rec.emplace(o.recording,
                record::Metadata{{"angles_deg", record::JoinNumbers(o.angles_deg)},
                                 {"generator", "hapnet-analyzer live"},
                                 {"dds_domain", std::to_string(o.dds.domain)},
                                 {"topic_prefix", o.dds.topic_prefix}},
                n, with_phase, std::vector<std::string>{"m_seq", "s_seq", "pair_skew_s"});
  }
  std::optional<ModesCsvWriter> modes;
  if (!o.modes.empty()) modes.emplace(o.modes, analyzer.transform().mode_names(), with_phase);
  if (summary) *summary = PhaseSummary(analyzer.transform().mode_names());

  std::optional<dashboard::Dashboard> dash;
  if (o.dashboard.enabled()) {
    dashboard::Layout layout;
    layout.angles_deg = o.angles_deg;
    layout.mode_names = analyzer.transform().mode_names();
    layout.phase_labels = o.phase_labels;
    layout.recording_metadata = {{"angles_deg", record::JoinNumbers(o.angles_deg)},
                                 {"generator", "hapnet-analyzer live (dashboard download)"},
                                 {"dds_domain", std::to_string(o.dds.domain)},
                                 {"topic_prefix", o.dds.topic_prefix}};
    dash.emplace(o.dashboard, std::move(layout));
    std::fprintf(stderr, "hapnet-analyzer: dashboard at %s\n", dash->url().c_str());
  }

  LiveStats st;
  link::PeerSequenceTracker mtrack, strack;
  std::deque<hapnet_msg_StateSample> pending_master;
  std::deque<hapnet_msg_StateSample> recent_slave;
  hapnet_msg_StateSample buf[32];
  dds_sample_info_t info[32];
  record::RecordingRow row;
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

  auto emit = [&](const hapnet_msg_StateSample& m, const hapnet_msg_StateSample& s) {
    if (t0_ns == 0) t0_ns = m.sample_time_ns;
    row.t_s = static_cast<double>(m.sample_time_ns - t0_ns) * 1e-9;
    row.master_position_m.resize(n);
    row.slave_position_m.resize(n);
    row.master_force_N.resize(n);
    row.slave_force_N.resize(n);
    for (int i = 0; i < n; ++i) {
      row.master_position_m(i) = m.position_m[i];
      row.slave_position_m(i) = s.position_m[i];
      row.master_force_N(i) = m.force_N[i];
      row.slave_force_N(i) = s.force_N[i];
    }
    analyzer.Analyze(row, pm);
    // Before the master's scenario starts (waiting for and ramping in the coupling).
    static const std::string kCoupling = "coupling";
    const std::string& label = m.phase < o.phase_labels.size() ? o.phase_labels[m.phase]
                               : with_phase                    ? kCoupling
                                                               : kNoPhase;
    const double skew = static_cast<double>(m.sample_time_ns - s.sample_time_ns) * 1e-9;
    skew_sum += std::abs(skew);
    if (rec) {
      const double extras[3] = {static_cast<double>(m.sequence_number),
                                static_cast<double>(s.sequence_number), skew};
      rec->Write(row, label, extras);
    }
    if (modes) modes->Write(row.t_s, label, pm);
    if (summary) summary->Add(row, label, pm);
    if (dash) {
      const double extras[3] = {static_cast<double>(m.sequence_number),
                                static_cast<double>(s.sequence_number), skew};
      dash->FeedPair(row, label, pm, extras);
    }
    Fill(pm, n, m, s, out);
    modes_writer.Write(out, m.sample_time_ns);
    st.last_round_trip_us = static_cast<double>(m.last_round_trip_ns) / 1000.0;
    ++st.rows;
  };

  auto pair_ready = [&](bool flush) {
    while (!pending_master.empty() && !recent_slave.empty()) {
      const hapnet_msg_StateSample& m = pending_master.front();
      const bool later_slave = recent_slave.back().sample_time_ns >= m.sample_time_ns;
      const timespec now_ts = [] {
        timespec t{};
        clock_gettime(CLOCK_REALTIME, &t);
        return t;
      }();
      const std::int64_t now =
          static_cast<std::int64_t>(now_ts.tv_sec) * 1000000000LL + now_ts.tv_nsec;
      const bool waited = static_cast<double>(now - m.sample_time_ns) * 1e-9 > o.pairing_wait_s;
      if (!later_slave && !waited && !flush) return;
      const hapnet_msg_StateSample* best = &recent_slave.front();
      for (const auto& a : recent_slave) {
        if (std::llabs(a.sample_time_ns - m.sample_time_ns) <
            std::llabs(best->sample_time_ns - m.sample_time_ns)) {
          best = &a;
        }
      }
      // Pairs are made by the nodes' sample times (synchronised clocks, like the pairing
      // itself): a nearest slave sample this far off is from before an outage, or from a burst
      // of held-back samples after it. No pair then.
      if (std::llabs(best->sample_time_ns - m.sample_time_ns) >
          static_cast<std::int64_t>(o.max_pair_skew_s * 1e9)) {
        ++st.unpaired;
      } else {
        emit(m, *best);
      }
      pending_master.pop_front();
    }
  };

  while (!stop.load()) {
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - start).count();
    if (o.duration_s > 0 && elapsed >= o.duration_s) break;
    if (o.idle_stop_s > 0 && seen_master &&
        std::chrono::duration<double>(now - last_master).count() > o.idle_stop_s) {
      break;
    }
    // Batches, not a wakeup per sample: at 10 kHz two topics would wake this thread 20 000
    // times a second, and on a VM each wakeup costs more than the sample's analysis. The
    // readers' histories hold the samples of the millisecond meanwhile.
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    // Drain both readers in step, 32 samples of each at a time, so that a backlog after a stall
    // (file I/O, the scheduler) is taken before the history overwrites it, and pairs are still
    // made from slave samples of the same moment.
    for (bool more = true; more;) {
      more = false;
      for (auto* reader : {&master_reader, &slave_reader}) {
        const bool is_master = reader == &master_reader;
        const dds_return_t k = reader->Take(buf, info, 32);
        if (k == 32) more = true;
        for (int i = 0; i < k; ++i) {
          if (!info[i].valid_data) continue;
          if (!Valid(buf[i], is_master ? 0 : 1, n)) {
            ++st.invalid;
            continue;
          }
          auto& tracker = is_master ? mtrack : strack;
          const auto verdict = tracker.Offer(
              buf[i].session_id, buf[i].sequence_number,
              std::chrono::duration_cast<std::chrono::nanoseconds>(now.time_since_epoch()).count(),
              buf[i].monotonic_time_ns);
          if (verdict == link::PeerSequenceTracker::Verdict::kImplausibleJump ||
              verdict == link::PeerSequenceTracker::Verdict::kSessionFlap) {
            ++st.invalid;
            continue;
          }
          if (verdict != link::PeerSequenceTracker::Verdict::kAccepted) continue;
          if (dash) {
            dashboard::NodeView v;
            v.coupling_state = buf[i].coupling_state;
            v.reason = static_cast<std::uint8_t>(control::StatusReason(buf[i].status));
            v.round_trip_us = static_cast<double>(buf[i].last_round_trip_ns) * 1e-3;
            timespec rt{};
            clock_gettime(CLOCK_REALTIME, &rt);
            const std::int64_t rx_ns =
                static_cast<std::int64_t>(rt.tv_sec) * 1000000000LL + rt.tv_nsec;
            v.age_ms = static_cast<double>(rx_ns - buf[i].sample_time_ns) * 1e-6;
            v.lost = tracker.lost();
            v.sequence = buf[i].sequence_number;
            dash->FeedNode(is_master ? 0 : 1, v);
          }
          if (is_master) {
            ++st.master_samples;
            seen_master = true;
            last_master = now;
            pending_master.push_back(buf[i]);
            if (pending_master.size() > 10000) pending_master.pop_front();
          } else {
            ++st.slave_samples;
            recent_slave.push_back(buf[i]);
            if (recent_slave.size() > 64) recent_slave.pop_front();
          }
        }
      }
      pair_ready(false);
    }
    if (rec) rec->FlushIfDue();
    if (dash) dash->FlushPending();
    if (o.status_interval_s > 0 && now >= next_status) {
      next_status += std::chrono::milliseconds(static_cast<long>(o.status_interval_s * 1000));
      std::fprintf(stderr,
                   "hapnet-analyzer: %6.1f s  master %5.0f Hz  slave %5.0f Hz  loss m %llu s %llu"
                   "  rtt %7.1f us  THD x_s %.4f  rows %ld\n",
                   elapsed, static_cast<double>(st.master_samples - status_m) / o.status_interval_s,
                   static_cast<double>(st.slave_samples - status_s) / o.status_interval_s,
                   static_cast<unsigned long long>(mtrack.lost()),
                   static_cast<unsigned long long>(strack.lost()), st.last_round_trip_us,
                   pm.slave.thd_position, st.rows);
      status_m = st.master_samples;
      status_s = st.slave_samples;
    }
  }
  pair_ready(true);
  if (rec) rec->Close();
  if (modes) modes->Close();
  st.master_lost = mtrack.lost();
  st.slave_lost = strack.lost();
  st.refused_participants = peer_watch ? peer_watch->reported() : 0;
  st.dashboard_frames = dash ? dash->frames() : 0;
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  st.mean_pair_skew_ms = st.rows ? skew_sum / static_cast<double>(st.rows) * 1e3 : 0.0;
  return st;
}

}  // namespace hapnet::analysis
