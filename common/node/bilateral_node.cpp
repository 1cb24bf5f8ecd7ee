#include "hapnet/node/bilateral_node.hpp"

#include <spdlog/spdlog.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <random>
#include <thread>

#include "hapnet/dds/dds.hpp"
#include "hapnet/dds/peer_link.hpp"
#include "hapnet/dds/peer_watch.hpp"
#include "hapnet/dds/telemetry.hpp"
#include "hapnet/latency/record.hpp"
#include "hapnet/link/peer_inbox.hpp"
#include "hapnet/node/loop_runner.hpp"

namespace hapnet::node {
namespace {

using control::Side;

std::uint32_t NewSessionId() {
  std::random_device rd;
  std::uint32_t id = 0;
  while (id == 0) id = rd();
  return id;
}

control::CycleConfig CycleConfigOf(const NodeConfig& c) {
  control::CycleConfig k;
  k.side = c.side;
  k.axes = c.axes();
  k.control = c.control;
  k.watchdog = c.watchdog;
  k.hold_kp_per_s2 = c.hold_kp_per_s2;
  k.hold_kv_per_s = c.hold_kv_per_s;
  k.standalone = c.standalone;
  k.limits = c.limits;
  k.deadband = c.deadband;
  for (double a : c.angles_deg) k.angles_rad.push_back(a * M_PI / 180.0);
  return k;
}

// The DDS link with what it needs alive: participant, the telemetry path and, with DDS
// Security, the peer watch.
class NodeDdsLink final : public link::PeerLink {
 public:
  explicit NodeDdsLink(const NodeConfig& c)
      : participant_(c.dds),
        link_(participant_, c.side, c.axes(), c.payload_bytes, c.dds.publish_from_thread) {
    std::vector<dds_entity_t> writers{link_.writer()};
    if (c.telemetry.enabled && !c.standalone) {
      dds::TelemetryOptions t = c.telemetry;
      t.priority = c.realtime.priority > 3 ? c.realtime.priority - 3 : 0;
      telemetry_ = std::make_unique<dds::TelemetryPublisher>(participant_, c.side, c.axes(),
                                                             c.rate_hz, t, c.phase_labels);
      writers.push_back(telemetry_->writer());
    }
    if (c.dds.security.enabled) {
      watch_ = std::make_unique<dds::PeerWatchThread>(participant_,
                                                      std::vector<dds_entity_t>{link_.reader()},
                                                      writers, control::SideName(c.side));
    }
  }
  ~NodeDdsLink() override {
    telemetry_.reset();  // its writer thread before the participant
  }
  link::TelemetrySink* telemetry() noexcept override { return telemetry_.get(); }
  bool Publish(const link::PeerSample& s, std::int64_t mono, std::int64_t real) noexcept override {
    return link_.Publish(s, mono, real);
  }
  int Receive(link::Arrival* out, int max) noexcept override { return link_.Receive(out, max); }
  link::LinkCounters counters() const noexcept override {
    link::LinkCounters c = link_.counters();
    c.refused_participants = watch_ ? watch_->reported() : 0;
    return c;
  }

 private:
  dds::Participant participant_;
  dds::DdsPeerLink link_;
  std::unique_ptr<dds::TelemetryPublisher> telemetry_;
  std::unique_ptr<dds::PeerWatchThread> watch_;
};

}  // namespace

std::unique_ptr<link::PeerLink> MakeDdsPeerLink(const NodeConfig& config) {
  return std::make_unique<NodeDdsLink>(config);
}

struct BilateralNode::Impl {
  Impl(const NodeConfig& c, std::unique_ptr<DriveInterface> d, std::unique_ptr<link::PeerLink> l)
      : config(c),
        drive(std::move(d)),
        peer(std::move(l)),
        cycle(CycleConfigOf(c)),
        record(c.latency_record_file.empty()
                   ? nullptr
                   : std::make_unique<latency::LatencyRecord>(std::min<std::size_t>(
                         static_cast<std::size_t>((c.duration_s > 0 ? c.duration_s + 5.0 : 600.0) *
                                                  c.rate_hz) +
                             1024,
                         4'000'000))),
        inbox(c.side, c.axes(), c.link_emulator, c.rate_hz, record.get()),
        telemetry(RunInfo{
            control::SideName(c.side), c.rate_hz, c.axes(), c.watchdog.peer_timeout_s,
            c.watchdog.max_delay_s, c.dds.security.enabled,
            c.deadband.enabled ? std::string(control::DeadbandSpaceName(c.deadband.space)) + ", " +
                                     control::DeadbandReconstructionName(c.deadband.reconstruction)
                               : "off",
            control::DescribeModalControl(c.control.modal, c.control.gains, c.axes())}),
        session_id(NewSessionId()) {
    if (drive->axes() != c.axes()) {
      throw std::runtime_error("the drives have " + std::to_string(drive->axes()) +
                               " axes, the config " + std::to_string(c.axes()));
    }
    if (c.standalone && c.deadband.enabled) {
      throw std::runtime_error(
          "--standalone measures every sample's round trip: turn link.deadband off for a latency "
          "run");
    }
    if (c.payload_bytes > 0 && !c.standalone) {
      throw std::runtime_error("--payload-bytes needs --standalone (probe samples carry no state)");
    }
    position.setZero(c.axes());
    telemetry_sink = peer->telemetry();
    if (telemetry_sink != nullptr) telemetry_sink->SetSession(session_id);
    out.side = c.side == Side::kMaster ? 0 : 1;
    out.axes = static_cast<std::uint8_t>(c.axes());
    out.session_id = session_id;
    drive->Activate();
    drive->Read(0.0, position);
    cycle.Reset(position);
  }

  bool Cycle(double t_s, std::int64_t wake_latency_ns, std::uint64_t overruns) noexcept;
  void LogEvent(const NodeEvent& e) const;

  NodeConfig config;
  std::unique_ptr<DriveInterface> drive;
  std::unique_ptr<link::PeerLink> peer;
  control::BilateralCycle cycle;
  std::unique_ptr<latency::LatencyRecord> record;
  link::PeerInbox inbox;
  Telemetry telemetry;
  LoopRunner runner;
  std::uint32_t session_id;
  AxisVector position;
  link::PeerSample out;
  link::TelemetrySink* telemetry_sink = nullptr;  // owned by peer; nullptr: no telemetry path
  link::CycleRecord record_out;
  // Per cycle, so that a backlog after a stall drains in a few cycles; the rest waits.
  static constexpr int kMaxArrivals = 256;
  link::Arrival arrivals[kMaxArrivals];
  std::uint64_t sequence = 0;       // samples sent to the peer
  std::uint64_t cycles = 0;         // cycles run (the telemetry records' sequence)
  std::int64_t loop_origin_ns = 0;  // CLOCK_MONOTONIC of node time 0 (the first deadline less t)
  bool origin_known = false;
  bool coupled_once = false;
  double tdpa_min_margin_J = 0.0;
};

bool BilateralNode::Impl::Cycle(double t_s, std::int64_t wake_latency_ns,
                                std::uint64_t overruns) noexcept {
  const std::int64_t start = MonotonicNs();
  const DriveStatus read_status = drive->Read(t_s, position);
  const int k = peer->Receive(arrivals, kMaxArrivals);
  for (int i = 0; i < k; ++i) inbox.Offer(arrivals[i]);
  const control::PeerView view = inbox.View(start, inbox.Update(start));
  const control::CycleResult& r = cycle.Step(t_s, position, read_status != DriveStatus::kOk, view);
  if (cycle.delay_compensation() == control::DelayCompensation::kTdpa) {
    tdpa_min_margin_J = std::min(tdpa_min_margin_J, cycle.passivity().margin_J().minCoeff());
  }
  telemetry.OnCycle(r, t_s, view.age_s, view.since_arrival_s, inbox.have_peer(), wake_latency_ns,
                    start);
  if (r.supervisor.became_coupled && !coupled_once) {
    // A simulated operator starts its scenario once the coupling is complete.
    coupled_once = true;
    drive->OnCoupled(t_s);
  }
  drive->Write(t_s, config.period_s(), r.current_A);

  const int phase = drive->ScenarioPhase(t_s);
  out.phase = phase < 0 ? link::kNoPhase : static_cast<std::uint8_t>(phase);
  out.coupling_state = static_cast<std::uint8_t>(r.supervisor.state);
  out.status = r.sample_status;
  // The instant the sample stands for is the cycle's deadline: after a stall the catch-up
  // cycles come microseconds apart, but their drive readings one period apart, and so must the
  // deadband's clock on both ends (else every catch-up cycle leaves the predicted band).
  if (!origin_known) {
    loop_origin_ns = start - wake_latency_ns - std::llround(t_s * 1e9);
    origin_known = true;
  }
  out.monotonic_time_ns = loop_origin_ns + std::llround(t_s * 1e9);
  link::FromSideState(cycle.local(), out);
  out.coupling = r.supervisor.bilateral_weight;
  out.last_round_trip_ns = inbox.last_round_trip_ns();
  const std::int64_t now = MonotonicNs();
  const std::int64_t now_realtime = RealtimeNs();
  out.sample_time_ns = now_realtime;
  const bool echo = inbox.have_peer();
  out.echo_sequence = echo ? inbox.newest().sample.sequence : 0;
  out.echo_hold_ns = echo ? now - inbox.newest().rx_monotonic_ns : 0;
  const bool transmit = cycle.Transmit(static_cast<double>(out.monotonic_time_ns) * 1e-9);
  if (transmit) {
    out.sequence = ++sequence;
    inbox.NoteSent(out.sequence, now, now_realtime);
    peer->Publish(out, now, now_realtime);
  }
  ++cycles;
  if (telemetry_sink != nullptr) {
    link::ToCycleRecord(out, config.axes(),
                        inbox.have_peer() ? static_cast<float>(view.age_s) : -1.0F, record_out);
    // The recording counts cycles, not transmissions, and marks the transmitted ones.
    record_out.sequence = cycles;
    if (transmit) record_out.status |= control::kStatusTransmitted;
    telemetry_sink->Offer(record_out);
  }
  const std::int64_t end = MonotonicNs();
  telemetry.OnCycleEnd(end - start, end - now, end, overruns, inbox);

  if (config.duration_s > 0 && t_s >= config.duration_s) return false;
  return !(config.stop_at_scenario_end && drive->ScenarioFinished(t_s));
}

void BilateralNode::Impl::LogEvent(const NodeEvent& e) const {
  const char* side = control::SideName(config.side);
  switch (e.kind) {
    case NodeEvent::Kind::kStartedRampIn:
      spdlog::info(
          "{}: t={:.3f} s: peer seen (sample age {:.1f} ms), aligning and ramping the coupling "
          "in over {:.2f} s",
          side, e.t_s, e.peer_age_s * 1e3, config.watchdog.ramp_in_s);
      break;
    case NodeEvent::Kind::kCoupled:
      spdlog::info("{}: t={:.3f} s: coupled", side, e.t_s);
      break;
    case NodeEvent::Kind::kWaiting:
      spdlog::warn(
          "{}: t={:.3f} s: not coupling ({}): peer samples arrive {:.1f} ms old, above the "
          "{:.1f} ms largest acceptable delay (a one-way delay above watchdog.max_delay_s, or a "
          "clock far off?); waiting for younger ones",
          side, e.t_s, control::SafeReasonName(e.reason), e.peer_age_s * 1e3,
          config.watchdog.max_delay_s * 1e3);
      break;
    case NodeEvent::Kind::kEnteredSafe:
      if (e.reason == SafeReason::kDriveFault) {
        // The drive wrote its text before the loop queued the event (release/acquire).
        spdlog::error(
            "{}: t={:.3f} s: SAFE STATE (drive fault): {}; drives quick-stopped and "
            "disabled",
            side, e.t_s, drive->fault_text());
        break;
      }
      if (e.reason == SafeReason::kTravelLimit || e.reason == SafeReason::kVelocityLimit) {
        const int i = e.limit_axis - 1;
        const bool travel = e.reason == SafeReason::kTravelLimit;
        const control::AxisLimits& l = config.limits;
        spdlog::error(
            "{}: t={:.3f} s: SAFE STATE ({}): axis {} at {:.6g} {} (limit {}); drives {}, "
            "latched until restart",
            side, e.t_s, control::SafeReasonName(e.reason), e.limit_axis, e.limit_value,
            travel ? "m" : "m/s",
            travel && l.has_travel()
                ? fmt::format("[{:.6g}, {:.6g}] m", l.travel_min_m(i), l.travel_max_m(i))
            : !travel && l.has_velocity() ? fmt::format("{:.6g} m/s", l.velocity_max_m_per_s(i))
                                          : std::string("?"),
            config.watchdog.safe_action == control::SafeAction::kHold
                ? "hold inside the travel window"
                : "ramp to zero and disable");
        break;
      }
      spdlog::warn(
          "{}: t={:.3f} s: SAFE STATE ({}): no peer sample for {:.1f} ms (timeout {:.1f} ms), "
          "newest {:.1f} ms old (largest acceptable delay {:.1f} ms), wakeup latency {:.3f} ms; "
          "drives {}",
          side, e.t_s, control::SafeReasonName(e.reason), e.since_arrival_s * 1e3,
          config.watchdog.peer_timeout_s * 1e3, e.peer_age_s * 1e3,
          config.watchdog.max_delay_s * 1e3, e.wake_latency_s * 1e3,
          config.watchdog.safe_action == control::SafeAction::kHold ? "hold position"
                                                                    : "ramp to zero and disable");
      break;
  }
}

BilateralNode::BilateralNode(const NodeConfig& config, std::unique_ptr<DriveInterface> drive,
                             std::unique_ptr<link::PeerLink> link)
    : impl_(std::make_unique<Impl>(config, std::move(drive), std::move(link))) {}

BilateralNode::~BilateralNode() {
  impl_->runner.Stop();
  impl_->drive->Deactivate();
}

bool BilateralNode::Cycle(double t_s, std::int64_t wake_latency_ns) noexcept {
  return impl_->Cycle(t_s, wake_latency_ns, impl_->telemetry.stats().overruns);
}

void BilateralNode::Run(const std::atomic<bool>& stop) {
  Impl& m = *impl_;
  const char* side = control::SideName(m.config.side);
  // Cyclone's receive and delivery threads run just below the loop, so that a sample is never
  // left waiting behind ordinary work; its XML cannot name all of them (recvUC).
  RealtimeConfig io = m.config.realtime;
  io.lock_memory = false;
  io.priority = io.priority > 2 ? io.priority - 2 : 0;
  if (m.config.deadband.enabled && m.config.realtime.priority > 0) {
    // With a deadband they sleep between a few hundred samples a second, and below the loop a
    // woken one waited up to 51 ms on this VM (peer timeouts in 4 of 9 runs); above it, at most
    // 11 ms (1 of 11). At 10 kHz without a deadband, above the loop overran a third of the
    // cycles (docs/deadband.md).
    io.priority = std::min(m.config.realtime.priority + 2, 99);
  }
  auto raise_cyclone = [&] {
    if (io.priority <= 0) return;
    for (const auto& w : ApplyRealtimeToThreads(CycloneSamplePathThreads(), io)) {
      spdlog::warn("{}: {}", side, w);
    }
  };
  raise_cyclone();
  m.runner.Start(m.config.rate_hz, m.config.realtime,
                 [&m](double t, std::int64_t latency, std::uint64_t overruns) noexcept {
                   return m.Cycle(t, latency, overruns);
                 });
  bool warned = false, raised_again = false;
  auto next_status = std::chrono::steady_clock::now();
  const auto started = next_status;
  while (!m.runner.done() && !stop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!warned && m.runner.started()) {
      for (const auto& w : m.runner.warnings()) spdlog::warn("{}: {}", side, w);
      warned = true;
    }
    // Cyclone starts some threads on first match (the delivery queue): raise them too.
    if (!raised_again && std::chrono::steady_clock::now() - started > std::chrono::seconds(1)) {
      raise_cyclone();
      raised_again = true;
    }
    m.telemetry.DrainEvents([&m](const NodeEvent& e) { m.LogEvent(e); });
    if (m.config.status_interval_s > 0 && std::chrono::steady_clock::now() >= next_status) {
      next_status +=
          std::chrono::milliseconds(static_cast<long>(m.config.status_interval_s * 1000.0));
      const auto cycles = m.telemetry.live_cycles();
      const double progress = m.config.duration_s > 0 ? 100.0 * static_cast<double>(cycles) /
                                                            (m.config.duration_s * m.config.rate_hz)
                                                      : 0.0;
      spdlog::info("{}: {}cycles {} state {} peer accepted {} lost {} rtt {:.1f} us", side,
                   m.config.duration_s > 0 ? fmt::format("{:5.1f}% ", progress) : std::string(),
                   cycles, control::CouplingStateName(m.telemetry.live_state()),
                   m.telemetry.live_accepted(), m.telemetry.live_lost(),
                   static_cast<double>(m.telemetry.live_round_trip_ns()) / 1000.0);
    }
  }
  m.runner.Stop();
  m.telemetry.DrainEvents([&m](const NodeEvent& e) { m.LogEvent(e); });
  // Leave the drives safe: ramp nothing more, just disable.
  m.drive->Deactivate();
  if (m.telemetry_sink != nullptr && !m.telemetry_sink->Flush(2.0)) {
    spdlog::warn(
        "{}: telemetry: not every batch was acknowledged within 2 s of the end (an "
        "analyzer behind or gone)",
        side);
  }
  Finish();
}

void BilateralNode::Finish() {
  impl_->telemetry.Finish(impl_->inbox, impl_->peer->counters());
  if (impl_->telemetry_sink != nullptr) {
    impl_->telemetry.stats().has_telemetry = true;
    impl_->telemetry.stats().telemetry = impl_->telemetry_sink->counters();
  }
  impl_->telemetry.stats().refused_participants = impl_->peer->counters().refused_participants;
}

const NodeStats& BilateralNode::stats() const noexcept { return impl_->telemetry.stats(); }
CouplingState BilateralNode::state() const noexcept { return impl_->cycle.state(); }

std::string BilateralNode::StatsJson() const {
  const control::BilateralCycle& c = impl_->cycle;
  CompensationStats k;
  k.method = control::DelayCompensationName(c.delay_compensation());
  k.dissipated_J = c.passivity().dissipated_J();
  k.min_margin_J = impl_->tdpa_min_margin_J;
  k.mediation = c.mediation();
  k.mmt_dissipated_J = c.model_renderer().dissipated_J();
  k.mmt_energy_J = c.model_renderer().energy_J();
  return impl_->telemetry.Json(c.state(), c.reason(), impl_->drive->StatsJson(),
                               dds::SecurityMessageCount(), k);
}

std::string BilateralNode::StatsText() const {
  return impl_->telemetry.Text(impl_->cycle.state(), impl_->cycle.reason());
}

void BilateralNode::WriteLatencyRecord(const std::string& path) const {
  const Impl& m = *impl_;
  if (path.empty() || !m.record) return;
  char host[256] = "";
  gethostname(host, sizeof(host) - 1);
  latency::RecordHeader h;
  h.side = control::SideName(m.config.side);
  h.host = host;
  h.rate_hz = m.config.rate_hz;
  h.mode = m.config.standalone ? "standalone" : "in situ";
  h.sample_bytes = m.config.payload_bytes > 0 ? dds::ProbeBytes(m.config.payload_bytes)
                                              : dds::StateSampleBytes();
  m.record->Write(path, h);
  const NodeStats& s = m.telemetry.stats();
  latency::WriteLoopHistograms(latency::LoopHistogramPath(path), h.side, m.config.rate_hz,
                               s.wakeup_latency, s.compute_time, s.peer_age);
}

}  // namespace hapnet::node
