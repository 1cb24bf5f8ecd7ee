#include "hapnet/sim/lockstep.hpp"

namespace hapnet::sim {

LockstepSimulation::LockstepSimulation(const Scenario& scenario, std::optional<LinkParameters> link)
    : scenario_(scenario),
      period_s_(scenario.period_s()),
      intent_(std::make_shared<ScenarioIntent>(scenario)),
      master_plant_(std::make_unique<HandPlant>(scenario.axes(), scenario.motor, scenario.hand,
                                                scenario.substeps, intent_)),
      slave_plant_(std::make_unique<BallPlant>(scenario.angles_rad(), scenario.motor, scenario.ball,
                                               scenario.substeps)),
      master_ctrl_(control::Side::kMaster, scenario.axes(), scenario.control),
      slave_ctrl_(control::Side::kSlave, scenario.axes(), scenario.control),
      to_slave_(link.value_or(scenario.link), period_s_, scenario.axes()),
      to_master_(link.value_or(scenario.link), period_s_, scenario.axes()) {
  // Both devices start where the operator's hand is, at rest, so coupling starts without a jump.
  master_plant_->ResetToIntent(0.0);
  slave_plant_->Reset(master_plant_->position_m());
  master_plant_->Measure(measured_);
  master_ctrl_.Reset(measured_);
  slave_plant_->Measure(measured_);
  slave_ctrl_.Reset(measured_);
  master_current_.setZero(scenario.axes());
  slave_current_.setZero(scenario.axes());
}

std::uint32_t LockstepSimulation::Step() noexcept {
  const double t = time_s();
  sample_time_s_ = t;
  phase_index_ = scenario_.PhaseIndexAt(t);

  master_plant_->Measure(measured_);
  to_slave_.Send(master_ctrl_.Observe(measured_), t);
  slave_plant_->Measure(measured_);
  to_master_.Send(slave_ctrl_.Observe(measured_), t);

  std::uint32_t status = 0;
  const control::SideState* slave_seen = to_master_.Receive(t);
  const control::SideState* master_seen = to_slave_.Receive(t);
  // Until a side has heard from its peer it runs uncoupled, against a peer frozen at its own state.
  const std::uint32_t m = master_ctrl_.Command(slave_seen ? *slave_seen : master_ctrl_.state(),
                                               slave_seen ? 1.0 : 0.0, master_current_);
  const std::uint32_t s = slave_ctrl_.Command(master_seen ? *master_seen : slave_ctrl_.state(),
                                              master_seen ? 1.0 : 0.0, slave_current_);
  if (m & control::kCurrentSaturated) ++stats_.saturated_cycles_master;
  if (s & control::kCurrentSaturated) ++stats_.saturated_cycles_slave;
  if ((m | s) & control::kNonFiniteCommand) ++stats_.non_finite_cycles;
  status = m | s;

  master_plant_->Step(master_current_, t, period_s_);
  slave_plant_->Step(slave_current_, t, period_s_);
  ++cycle_;
  ++stats_.cycles;
  stats_.master_to_slave = to_slave_.stats();
  stats_.slave_to_master = to_master_.stats();
  return status;
}

}  // namespace hapnet::sim
