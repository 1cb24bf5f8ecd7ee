#pragma once
/// @file
/// Lockstep simulation of the whole bilateral system in one process: the master plant (hand)
/// and controller, the slave plant (ball) and controller, and a link model in each direction.
///
/// Each control cycle at t = k T, on both sides: measure positions; update velocity, DOB and
/// RFOB; publish the local state on the link; take the newest peer state that has arrived by t;
/// compute the current reference; apply it to the plant for one period (in substeps).

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>

#include "hapnet/control/side_controller.hpp"
#include "hapnet/sim/link.hpp"
#include "hapnet/sim/plant.hpp"
#include "hapnet/sim/scenario.hpp"

namespace hapnet::sim {

/// Statistics of a lockstep run.
struct LockstepStats {
  std::uint64_t cycles = 0;
  std::uint64_t saturated_cycles_master = 0;  ///< Cycles with a current at its limit.
  std::uint64_t saturated_cycles_slave = 0;
  std::uint64_t non_finite_cycles = 0;  ///< Cycles in which a command was not finite.
  LinkStats master_to_slave;
  LinkStats slave_to_master;
};

/// The simulation. Construct, then Step() or Run().
class LockstepSimulation {
 public:
  /// @param link overrides the scenario's link parameters if given.
  explicit LockstepSimulation(const Scenario& scenario,
                              std::optional<LinkParameters> link = std::nullopt);

  /// Advances one control cycle. @return the control status bits of both sides, OR-ed.
  std::uint32_t Step() noexcept;

  /// Time of the next cycle. Unit: [s].
  double time_s() const noexcept { return static_cast<double>(cycle_) * period_s_; }
  std::uint64_t cycle() const noexcept { return cycle_; }
  const Scenario& scenario() const noexcept { return scenario_; }
  /// State published by each side in the last cycle (the recorded values).
  const control::SideState& master_state() const noexcept { return master_ctrl_.state(); }
  const control::SideState& slave_state() const noexcept { return slave_ctrl_.state(); }
  const control::SideController& master_controller() const noexcept { return master_ctrl_; }
  const control::SideController& slave_controller() const noexcept { return slave_ctrl_; }
  const HandPlant& master_plant() const noexcept { return *master_plant_; }
  const BallPlant& slave_plant() const noexcept { return *slave_plant_; }
  /// Time at which the last cycle's samples were taken. Unit: [s].
  double sample_time_s() const noexcept { return sample_time_s_; }
  /// Phase index of the last cycle.
  int phase_index() const noexcept { return phase_index_; }
  const LockstepStats& stats() const noexcept { return stats_; }

 private:
  Scenario scenario_;
  double period_s_;
  std::shared_ptr<ScenarioIntent> intent_;
  std::unique_ptr<HandPlant> master_plant_;
  std::unique_ptr<BallPlant> slave_plant_;
  control::SideController master_ctrl_;
  control::SideController slave_ctrl_;
  LinkChannel to_slave_;
  LinkChannel to_master_;
  AxisVector measured_, master_current_, slave_current_;
  std::uint64_t cycle_ = 0;
  double sample_time_s_ = 0.0;
  int phase_index_ = 0;
  LockstepStats stats_;
};

}  // namespace hapnet::sim
