#include "hapnet/node/telemetry.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <sstream>

namespace hapnet::node {
namespace {

// Samples a second over a run of @p cycles at @p rate_hz (0 before the first cycle).
double PerSecond(std::uint64_t samples, std::uint64_t cycles, double rate_hz) {
  if (cycles == 0 || !(rate_hz > 0.0)) return 0.0;
  return std::round(static_cast<double>(samples) * rate_hz / static_cast<double>(cycles) * 10.0) /
         10.0;
}

using nlohmann::json;

double Us(std::int64_t ns) { return std::round(static_cast<double>(ns) / 100.0) / 10.0; }

json Hist(const LatencyHistogram& h) {
  return {{"count", h.count()},
          {"p50_us", Us(h.Percentile(50))},
          {"p90_us", Us(h.Percentile(90))},
          {"p99_us", Us(h.Percentile(99))},
          {"p999_us", Us(h.Percentile(99.9))},
          {"max_us", Us(h.max_ns())}};
}

}  // namespace

const char* NodeEventName(NodeEvent::Kind k) noexcept {
  switch (k) {
    case NodeEvent::Kind::kStartedRampIn:
      return "ramp_in";
    case NodeEvent::Kind::kCoupled:
      return "coupled";
    case NodeEvent::Kind::kEnteredSafe:
      return "safe";
    case NodeEvent::Kind::kWaiting:
      return "waiting";
  }
  return "unknown";
}

void Telemetry::OnCycle(const control::CycleResult& r, double t_s, double peer_age_s,
                        double since_arrival_s, bool have_peer, std::int64_t wake_latency_ns,
                        std::int64_t cycle_start_ns) noexcept {
  NodeStats& s = stats_;
  const control::SupervisorOutput& sup = r.supervisor;
  const double wake_s = static_cast<double>(wake_latency_ns) * 1e-9;
  auto event = [&](NodeEvent::Kind kind, SafeReason reason) {
    NodeEvent e;
    e.kind = kind;
    e.reason = reason;
    e.t_s = t_s;
    e.peer_age_s = peer_age_s;
    e.since_arrival_s = since_arrival_s;
    e.wake_latency_s = wake_s;
    e.monotonic_ns = cycle_start_ns;
    return e;
  };
  s.max_excursion_m = std::max(s.max_excursion_m, r.excursion_m);
  if (have_peer && (since_arrival_s > info_.peer_timeout_s || peer_age_s > info_.max_delay_s)) {
    ++s.stale_cycles;
  }
  if (sup.started_ramp_in) {
    ++s.ramp_ins;
    ramp_step_N_ = 0.0;
    events_.Push(event(NodeEvent::Kind::kStartedRampIn, SafeReason::kNone));
  }
  if (sup.became_coupled) {
    NodeEvent e = event(NodeEvent::Kind::kCoupled, SafeReason::kNone);
    e.ramp_force_step_N = ramp_step_N_;
    events_.Push(e);
  }
  if (sup.entered_safe) {
    ++s.safe_entries;
    if (s.first_safe_monotonic_ns == 0) {
      s.first_safe_monotonic_ns = cycle_start_ns;
      s.first_safe_reason = sup.reason;
    }
    // Liveness is judged from the last arrival, so its detection is measured from there too.
    const double detection = since_arrival_s - wake_s;
    if (sup.reason == SafeReason::kPeerTimeout && detection > s.max_safe_detection_s) {
      s.max_safe_detection_s = detection;
    }
    NodeEvent e = event(NodeEvent::Kind::kEnteredSafe, sup.reason);
    e.limit_axis = r.limit_axis;
    e.limit_value = r.limit_value;
    events_.Push(e);
  }
  if (sup.reason_changed) events_.Push(event(NodeEvent::Kind::kWaiting, sup.reason));
  if (r.control_status & control::kCurrentSaturated) ++s.saturated_cycles;
  if (sup.state == CouplingState::kRampingIn && !sup.started_ramp_in) {
    s.max_ramp_force_step_N = std::max(s.max_ramp_force_step_N, r.force_step_N);
    ramp_step_N_ = std::max(ramp_step_N_, r.force_step_N);
  } else if (sup.state == CouplingState::kCoupled && !sup.became_coupled) {
    s.max_coupled_force_step_N = std::max(s.max_coupled_force_step_N, r.force_step_N);
  }
  s.wakeup_latency.Add(wake_latency_ns);
  if (have_peer) s.peer_age.Add(static_cast<std::int64_t>(std::min(peer_age_s, 1e3) * 1e9));
  live_state_.store(static_cast<int>(sup.state), std::memory_order_relaxed);
}

void Telemetry::OnCycleEnd(std::int64_t cycle_ns, std::int64_t publish_ns,
                           std::int64_t end_monotonic_ns, std::uint64_t overruns,
                           const link::PeerInbox& inbox) noexcept {
  ++stats_.cycles;
  stats_.last_cycle_end_monotonic_ns = end_monotonic_ns;
  stats_.overruns = overruns;
  stats_.compute_time.Add(cycle_ns - publish_ns);
  stats_.publish_time.Add(publish_ns);
  stats_.cycle_time.Add(cycle_ns);
  live_cycles_.store(stats_.cycles, std::memory_order_relaxed);
  live_accepted_.store(inbox.counters().accepted, std::memory_order_relaxed);
  live_lost_.store(inbox.counters().lost, std::memory_order_relaxed);
  live_rtt_.store(inbox.last_round_trip_ns(), std::memory_order_relaxed);
}

void Telemetry::Finish(const link::PeerInbox& inbox, const link::LinkCounters& link) {
  stats_.peer = inbox.counters();
  stats_.round_trip = inbox.round_trip();
  stats_.link = link;
  stats_.events_dropped = events_.dropped();
}

std::string Telemetry::Json(CouplingState final_state, SafeReason final_reason,
                            const std::string& drive_json, std::uint64_t security_messages,
                            const CompensationStats& compensation) const {
  const NodeStats& s = stats_;
  json events = json::array();
  for (const NodeEvent& e : event_log_) {
    events.push_back({{"kind", NodeEventName(e.kind)},
                      {"reason", control::SafeReasonName(e.reason)},
                      {"t_s", e.t_s},
                      {"monotonic_ns", e.monotonic_ns},
                      {"peer_age_ms", e.peer_age_s * 1e3},
                      {"since_arrival_ms", e.since_arrival_s * 1e3},
                      {"wake_latency_ms", e.wake_latency_s * 1e3},
                      {"ramp_force_step_N", e.ramp_force_step_N},
                      {"limit_axis", e.limit_axis},
                      {"limit_value", e.limit_value}});
  }
  json drive = json::object();
  if (!drive_json.empty()) drive = json::parse(drive_json, nullptr, false);
  const json j = {{"side", info_.side},
                  {"rate_hz", info_.rate_hz},
                  {"axes", info_.axes},
                  {"cycles", s.cycles},
                  {"overruns", s.overruns},
                  {"final_state", control::CouplingStateName(final_state)},
                  {"final_reason", control::SafeReasonName(final_reason)},
                  {"wakeup_latency", Hist(s.wakeup_latency)},
                  {"compute_time", Hist(s.compute_time)},
                  {"publish_time", Hist(s.publish_time)},
                  {"cycle_time", Hist(s.cycle_time)},
                  {"round_trip", Hist(s.round_trip)},
                  {"last_round_trip_ms", static_cast<double>(live_rtt_.load()) * 1e-6},
                  {"peer_age", Hist(s.peer_age)},
                  {"saturated_cycles", s.saturated_cycles},
                  {"stale_cycles", s.stale_cycles},
                  {"safe_entries", s.safe_entries},
                  {"ramp_ins", s.ramp_ins},
                  {"max_safe_detection_ms", s.max_safe_detection_s * 1e3},
                  {"peer_timeout_ms", info_.peer_timeout_s * 1e3},
                  {"max_delay_ms", info_.max_delay_s * 1e3},
                  {"period_ms", 1e3 / info_.rate_hz},
                  {"max_ramp_force_step_N", s.max_ramp_force_step_N},
                  {"max_coupled_force_step_N", s.max_coupled_force_step_N},
                  {"sent", s.link.sent},
                  // Per second of the run: what the deadband let through, each way.
                  {"samples_sent_per_s", PerSecond(s.link.sent, s.cycles, info_.rate_hz)},
                  {"samples_received_per_s", PerSecond(s.peer.accepted, s.cycles, info_.rate_hz)},
                  {"deadband", info_.deadband},
                  {"control_law", info_.control_law},
                  {"send_errors", s.link.send_errors},
                  {"receive_overflow", s.link.receive_overflow},
                  {"received_before_start", s.link.before_start},
                  {"received", s.peer.received},
                  {"accepted", s.peer.accepted},
                  {"lost", s.peer.lost},
                  {"duplicates", s.peer.duplicates},
                  {"out_of_order", s.peer.out_of_order},
                  {"invalid", s.peer.invalid},
                  {"invalid_reasons",
                   {{"header", s.peer.invalid_header},
                    {"non_finite", s.peer.invalid_non_finite},
                    {"sequence_jump", s.peer.invalid_jump},
                    {"session", s.peer.invalid_session}}},
                  {"peer_sessions", s.peer.sessions},
                  {"events_dropped", s.events_dropped},
                  {"emulated_lost", s.peer.emulated_lost},
                  {"max_excursion_m", s.max_excursion_m},
                  {"security", info_.security},
                  {"security_messages", security_messages},
                  {"refused_participants", s.refused_participants},
                  {"first_safe_monotonic_ns", s.first_safe_monotonic_ns},
                  {"last_cycle_end_monotonic_ns", s.last_cycle_end_monotonic_ns},
                  {"first_safe_reason", control::SafeReasonName(s.first_safe_reason)},
                  {"events_not_listed", events_not_listed_},
                  {"events", events},
                  {"telemetry",
                   {{"enabled", s.has_telemetry},
                    {"offered", s.telemetry.offered},
                    {"dropped", s.telemetry.dropped},
                    {"written", s.telemetry.written},
                    {"batches", s.telemetry.batches},
                    {"blocked", s.telemetry.blocked},
                    {"errors", s.telemetry.errors},
                    {"queue_capacity", s.telemetry.queue_capacity},
                    {"queue_high_water", s.telemetry.queue_high_water}}},
                  {"drive", drive},
                  {"delay_compensation",
                   {{"method", compensation.method},
                    {"dissipated_J", compensation.dissipated_J},
                    {"min_margin_J", compensation.min_margin_J},
                    {"mediation", compensation.mediation},
                    {"mmt_dissipated_J", compensation.mmt_dissipated_J},
                    {"mmt_energy_J", compensation.mmt_energy_J}}}};
  return j.dump(2) + "\n";
}

std::string Telemetry::Text(CouplingState final_state, SafeReason final_reason) const {
  const NodeStats& s = stats_;
  auto us = [](std::int64_t ns) {
    std::ostringstream o;
    o.precision(1);
    o << std::fixed << static_cast<double>(ns) / 1000.0;
    return o.str();
  };
  const LatencyHistogram& rt = s.round_trip;
  std::ostringstream t;
  t << info_.side << " statistics: " << s.cycles << " cycles at " << info_.rate_hz << " Hz, "
    << s.overruns << " overruns\n"
    << "  wakeup latency us  p50 " << us(s.wakeup_latency.Percentile(50)) << "  p99 "
    << us(s.wakeup_latency.Percentile(99)) << "  max " << us(s.wakeup_latency.max_ns()) << "\n"
    << "  compute time us    p50 " << us(s.compute_time.Percentile(50)) << "  p99 "
    << us(s.compute_time.Percentile(99)) << "  max " << us(s.compute_time.max_ns()) << "\n"
    << "  publish time us    p50 " << us(s.publish_time.Percentile(50)) << "  p99 "
    << us(s.publish_time.Percentile(99)) << "  max " << us(s.publish_time.max_ns()) << "\n"
    << "  round trip us      p50 " << us(rt.Percentile(50)) << "  p99 " << us(rt.Percentile(99))
    << "  max " << us(rt.max_ns()) << " (" << rt.count() << " samples)\n"
    << "  peer: received " << s.peer.received << ", accepted " << s.peer.accepted << ", lost "
    << s.peer.lost << ", duplicates " << s.peer.duplicates << ", out of order "
    << s.peer.out_of_order << ", invalid " << s.peer.invalid << " (header " << s.peer.invalid_header
    << ", non-finite " << s.peer.invalid_non_finite << ", sequence jump " << s.peer.invalid_jump
    << ", session " << s.peer.invalid_session << "), sessions " << s.peer.sessions << "\n"
    << "  sent " << s.link.sent << " (" << PerSecond(s.link.sent, s.cycles, info_.rate_hz)
    << " a second; received " << PerSecond(s.peer.accepted, s.cycles, info_.rate_hz)
    << " a second; deadband " << info_.deadband << "; errors " << s.link.send_errors
    << "), safe entries " << s.safe_entries << ", ramp-ins " << s.ramp_ins << ", stale cycles "
    << s.stale_cycles << ", saturated cycles " << s.saturated_cycles << "\n"
    << "  control law: " << info_.control_law << "\n";
  if (s.has_telemetry) {
    t << "  telemetry: offered " << s.telemetry.offered << ", written " << s.telemetry.written
      << " in " << s.telemetry.batches << " batches, dropped " << s.telemetry.dropped
      << ", writes held up " << s.telemetry.blocked << ", errors " << s.telemetry.errors
      << ", queue high water " << s.telemetry.queue_high_water << " of "
      << s.telemetry.queue_capacity << "\n";
  }
  t << "  final state " << control::CouplingStateName(final_state) << " ("
    << control::SafeReasonName(final_reason) << ")\n";
  return t.str();
}

}  // namespace hapnet::node
