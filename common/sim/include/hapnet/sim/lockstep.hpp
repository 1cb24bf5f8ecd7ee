#pragma once
/// @file
/// Lockstep simulation of the whole bilateral system in one process: the master plant (hand)
/// and the slave plant (ball), each run by the same control::BilateralCycle the nodes ship, with
/// the nodes' receive path (link::PeerInbox: validation, sequence tracking, impairment, round
/// trip and sample age) over an in-process link.
///
/// Each cycle at node time t: both sides take what has arrived from the peer by t; then each
/// reads its plant, steps its cycle (supervisor, observers, bilateral law, safe state, limits),
/// applies the current for one period and publishes its sample. A sample published at t is seen
/// by the peer at the next cycle at the earliest, as between two nodes running side by side.
///
/// Like the nodes, the sides first wait for each other and ramp the coupling in (the scenario's
/// `watchdog`); the operator's scenario starts once the master is coupled. The constructor runs
/// that pre-roll, so time_s() (scenario time) starts at 0 with the coupling complete.

#include <cstdint>
#include <memory>
#include <optional>

#include "hapnet/control/bilateral_cycle.hpp"
#include "hapnet/link/in_process_link.hpp"
#include "hapnet/link/peer_inbox.hpp"
#include "hapnet/sim/plant.hpp"
#include "hapnet/sim/scenario.hpp"

namespace hapnet::sim {

/// Counters of one direction of the link.
struct LinkStats {
  std::uint64_t sent = 0;       ///< Samples offered to the link.
  std::uint64_t lost = 0;       ///< Samples dropped by the loss model.
  std::uint64_t delivered = 0;  ///< Samples handed to the receiver as its newest.
  std::uint64_t stale = 0;      ///< Samples that arrived after a newer one and were dropped.
};

/// Statistics of a lockstep run (after the pre-roll).
struct LockstepStats {
  std::uint64_t cycles = 0;
  std::uint64_t saturated_cycles_master = 0;  ///< Cycles with a current at its limit.
  std::uint64_t saturated_cycles_slave = 0;
  std::uint64_t non_finite_cycles = 0;  ///< Cycles in which a command was not finite.
  std::uint64_t safe_entries = 0;       ///< Safe-state entries of either side, pre-roll included.
  LinkStats master_to_slave;
  LinkStats slave_to_master;
};

/// The simulation. Construct, then Step() or Run().
class LockstepSimulation {
 public:
  /// @param link overrides the scenario's link parameters if given.
  explicit LockstepSimulation(const Scenario& scenario,
                              std::optional<LinkParameters> link = std::nullopt);
  ~LockstepSimulation();

  /// Advances one control cycle. @return the control status bits of both sides, OR-ed.
  std::uint32_t Step() noexcept;

  /// Scenario time of the next cycle. Unit: [s].
  double time_s() const noexcept { return static_cast<double>(cycle_) * period_s_; }
  std::uint64_t cycle() const noexcept { return cycle_; }
  const Scenario& scenario() const noexcept { return scenario_; }
  /// State published by each side in the last cycle (the recorded values).
  const control::SideState& master_state() const noexcept;
  const control::SideState& slave_state() const noexcept;
  const control::BilateralCycle& master_cycle() const noexcept;
  const control::BilateralCycle& slave_cycle() const noexcept;
  const control::SideController& master_controller() const noexcept;
  const control::SideController& slave_controller() const noexcept;
  /// Whether the last cycle's sample of each side went to its peer (always, without a deadband).
  bool master_transmitted() const noexcept;
  bool slave_transmitted() const noexcept;
  const link::PeerInbox& master_inbox() const noexcept;
  const link::PeerInbox& slave_inbox() const noexcept;
  const HandPlant& master_plant() const noexcept { return *master_plant_; }
  const BallPlant& slave_plant() const noexcept { return *slave_plant_; }
  /// Scenario time at which the last cycle's samples were taken. Unit: [s].
  double sample_time_s() const noexcept { return sample_time_s_; }
  /// Node time it took both sides to couple before the scenario started. Unit: [s].
  double preroll_s() const noexcept { return preroll_s_; }
  /// Phase index of the last cycle.
  int phase_index() const noexcept { return phase_index_; }
  const LockstepStats& stats() const noexcept { return stats_; }

 private:
  struct SideRun;
  std::uint32_t Cycle(double node_t_s, double scenario_t_s) noexcept;
  void RunSide(SideRun& side, Plant& plant, double node_t_s, std::int64_t now_ns,
               double scenario_t_s) noexcept;

  Scenario scenario_;
  double period_s_;
  std::shared_ptr<ScenarioIntent> intent_;
  std::unique_ptr<HandPlant> master_plant_;
  std::unique_ptr<BallPlant> slave_plant_;
  link::InProcessLink link_;
  std::unique_ptr<SideRun> master_, slave_;
  std::uint64_t cycle_ = 0;
  std::uint64_t node_cycle_ = 0;
  double preroll_s_ = 0.0;
  double sample_time_s_ = 0.0;
  int phase_index_ = 0;
  LockstepStats stats_;
};

/// The cycle configuration of @p side in @p scenario (controller, watchdog, hold law).
control::CycleConfig CycleConfigOf(const Scenario& scenario, control::Side side);

}  // namespace hapnet::sim
