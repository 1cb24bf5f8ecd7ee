#include "hapnet/sim/lockstep.hpp"

#include <cmath>

namespace hapnet::sim {

control::CycleConfig CycleConfigOf(const Scenario& scenario, control::Side side) {
  control::CycleConfig c;
  c.side = side;
  c.axes = scenario.axes();
  c.control = scenario.control;
  c.watchdog = scenario.watchdog;
  c.hold_kp_per_s2 = scenario.hold_kp_per_s2;
  c.hold_kv_per_s = scenario.hold_kv_per_s;
  c.deadband = scenario.deadband;
  c.angles_rad = scenario.angles_rad();
  return c;
}

struct LockstepSimulation::SideRun {
  SideRun(const Scenario& s, control::Side side, const LinkParameters& impairment,
          link::PeerLink& l)
      : cycle(CycleConfigOf(s, side)), link(l), inbox(side, s.axes(), impairment, s.rate_hz) {
    out.side = side == control::Side::kMaster ? 0 : 1;
    out.axes = static_cast<std::uint8_t>(s.axes());
    out.session_id = side == control::Side::kMaster ? 0x6d617374u : 0x736c6176u;
  }
  control::BilateralCycle cycle;
  link::PeerLink& link;
  link::PeerInbox inbox;
  link::PeerSample out;
  link::Arrival arrivals[16];
  AxisVector measured;
  bool fresh = false;
  bool transmitted = false;  // the last cycle's sample went to the peer
  std::uint64_t sequence = 0;
};

LockstepSimulation::LockstepSimulation(const Scenario& scenario, std::optional<LinkParameters> link)
    : scenario_(scenario),
      period_s_(scenario.period_s()),
      intent_(std::make_shared<ScenarioIntent>(scenario)),
      master_plant_(std::make_unique<HandPlant>(scenario.axes(), scenario.motor, scenario.hand,
                                                scenario.substeps, intent_)),
      slave_plant_(std::make_unique<BallPlant>(scenario.angles_rad(), scenario.motor, scenario.ball,
                                               scenario.substeps)),
      master_(std::make_unique<SideRun>(scenario, control::Side::kMaster,
                                        link.value_or(scenario.link), link_.master())),
      slave_(std::make_unique<SideRun>(scenario, control::Side::kSlave,
                                       link.value_or(scenario.link), link_.slave())) {
  // Both devices start where the operator's hand is, at rest, so coupling starts without a jump.
  master_plant_->ResetToIntent(0.0);
  slave_plant_->Reset(master_plant_->position_m());
  master_plant_->Measure(master_->measured);
  master_->cycle.Reset(master_->measured);
  slave_plant_->Measure(slave_->measured);
  slave_->cycle.Reset(slave_->measured);
  // Pre-roll, as the nodes do: wait for the peer, ramp the coupling in, then start the scenario.
  // The hand holds its t = 0 intent meanwhile. Bounded: a link that never couples (total loss)
  // starts the scenario uncoupled after the ramp-in time plus one second.
  const auto max_cycles =
      static_cast<std::uint64_t>(std::ceil((scenario.watchdog.ramp_in_s + 1.0) / period_s_));
  for (std::uint64_t k = 0; k < max_cycles; ++k) {
    Cycle(static_cast<double>(node_cycle_) * period_s_, 0.0);
    if (master_->cycle.state() == control::CouplingState::kCoupled &&
        slave_->cycle.state() == control::CouplingState::kCoupled) {
      break;
    }
  }
  preroll_s_ = static_cast<double>(node_cycle_) * period_s_;
  stats_.cycles = 0;
  stats_.saturated_cycles_master = stats_.saturated_cycles_slave = stats_.non_finite_cycles = 0;
}

LockstepSimulation::~LockstepSimulation() = default;

const control::SideState& LockstepSimulation::master_state() const noexcept {
  return master_->cycle.local();
}
const control::SideState& LockstepSimulation::slave_state() const noexcept {
  return slave_->cycle.local();
}
const control::BilateralCycle& LockstepSimulation::master_cycle() const noexcept {
  return master_->cycle;
}
const control::BilateralCycle& LockstepSimulation::slave_cycle() const noexcept {
  return slave_->cycle;
}
const control::SideController& LockstepSimulation::master_controller() const noexcept {
  return master_->cycle.controller();
}
const control::SideController& LockstepSimulation::slave_controller() const noexcept {
  return slave_->cycle.controller();
}
bool LockstepSimulation::master_transmitted() const noexcept { return master_->transmitted; }
bool LockstepSimulation::slave_transmitted() const noexcept { return slave_->transmitted; }
const link::PeerInbox& LockstepSimulation::master_inbox() const noexcept { return master_->inbox; }
const link::PeerInbox& LockstepSimulation::slave_inbox() const noexcept { return slave_->inbox; }

void LockstepSimulation::RunSide(SideRun& side, Plant& plant, double node_t_s, std::int64_t now_ns,
                                 double scenario_t_s) noexcept {
  plant.Measure(side.measured);
  const control::PeerView peer = side.inbox.View(now_ns, side.fresh);
  const control::CycleResult& r = side.cycle.Step(node_t_s, side.measured, false, peer);
  plant.Step(r.current_A, scenario_t_s, period_s_);

  link::PeerSample& m = side.out;
  m.coupling_state = static_cast<std::uint8_t>(r.supervisor.state);
  m.status = r.sample_status;
  m.sample_time_ns = now_ns;
  m.monotonic_time_ns = now_ns;
  link::FromSideState(side.cycle.local(), m);
  m.coupling = r.supervisor.bilateral_weight;
  const bool echo = side.inbox.have_peer();
  m.echo_sequence = echo ? side.inbox.newest().sample.sequence : 0;
  m.echo_hold_ns = echo ? now_ns - side.inbox.newest().rx_monotonic_ns : 0;
  m.last_round_trip_ns = side.inbox.last_round_trip_ns();
  side.transmitted = side.cycle.Transmit(static_cast<double>(now_ns) * 1e-9);
  if (!side.transmitted) return;
  m.sequence = ++side.sequence;
  side.inbox.NoteSent(m.sequence, now_ns, now_ns);
  side.link.Publish(m, now_ns, now_ns);
}

std::uint32_t LockstepSimulation::Cycle(double node_t_s, double scenario_t_s) noexcept {
  const auto now_ns = static_cast<std::int64_t>(std::llround(node_t_s * 1e9));
  for (SideRun* side : {master_.get(), slave_.get()}) {
    const int k = side->link.Receive(side->arrivals, 16);
    for (int i = 0; i < k; ++i) side->inbox.Offer(side->arrivals[i]);
    side->fresh = side->inbox.Update(now_ns);
  }
  RunSide(*master_, *master_plant_, node_t_s, now_ns, scenario_t_s);
  RunSide(*slave_, *slave_plant_, node_t_s, now_ns, scenario_t_s);
  ++node_cycle_;
  const std::uint32_t m = master_->cycle.result().control_status;
  const std::uint32_t s = slave_->cycle.result().control_status;
  if (m & control::kCurrentSaturated) ++stats_.saturated_cycles_master;
  if (s & control::kCurrentSaturated) ++stats_.saturated_cycles_slave;
  if ((m | s) & control::kNonFiniteCommand) ++stats_.non_finite_cycles;
  if (master_->cycle.result().supervisor.entered_safe) ++stats_.safe_entries;
  if (slave_->cycle.result().supervisor.entered_safe) ++stats_.safe_entries;
  auto link_stats = [](const SideRun& from, const SideRun& to) {
    const link::InboxCounters& c = to.inbox.counters();
    return LinkStats{from.link.counters().sent, c.emulated_lost, c.delivered,
                     c.stale + c.out_of_order};
  };
  stats_.master_to_slave = link_stats(*master_, *slave_);
  stats_.slave_to_master = link_stats(*slave_, *master_);
  return m | s;
}

std::uint32_t LockstepSimulation::Step() noexcept {
  const double t = time_s();
  sample_time_s_ = t;
  phase_index_ = scenario_.PhaseIndexAt(t);
  const std::uint32_t status = Cycle(static_cast<double>(node_cycle_) * period_s_, t);
  ++cycle_;
  ++stats_.cycles;
  return status;
}

}  // namespace hapnet::sim
