#pragma once
/// @file
/// The hardware interface of a node, after ros2_control's SystemInterface: lifecycle steps
/// outside the loop (Activate/Deactivate, which may throw), Read/Write inside it (noexcept,
/// returning a status). The in-process simulated plant and, later, CiA 402 drives on CAN sit
/// behind it; the control code does not change.

#include <memory>
#include <string>

#include "hapnet/modal/types.hpp"
#include "hapnet/sim/plant.hpp"

namespace hapnet::node {

/// Result of a Read or Write.
enum class DriveStatus : std::uint8_t { kOk = 0, kFault = 1 };

class DriveInterface {
 public:
  virtual ~DriveInterface() = default;
  virtual int axes() const noexcept = 0;
  /// Brings the drives to the state in which they accept currents. @throws on failure.
  virtual void Activate() = 0;
  /// Disables the drives (zero torque). Safe to call more than once.
  virtual void Deactivate() noexcept = 0;
  /// Positions at node time @p t_s. Unit: [m].
  virtual DriveStatus Read(double t_s, AxisVector& position_m) noexcept = 0;
  /// Applies @p current_A ([A]) for the period starting at @p t_s, of length @p dt_s.
  virtual DriveStatus Write(double t_s, double dt_s, const AxisVector& current_A) noexcept = 0;
  /// Human-readable reason of the last kFault (axis, object, code).
  virtual const char* fault_text() const noexcept { return ""; }
  /// Called once when the bilateral coupling is complete (simulated drives start the operator's
  /// scenario then). Real-time safe.
  virtual void OnCoupled(double /*t_s*/) noexcept {}
  /// Backend statistics as a JSON object (not called from the loop).
  virtual std::string StatsJson() const { return "{}"; }
};

/// A simulated plant as drives. Before StartScenario() the operator's intent stays at its
/// t = 0 value; afterwards the scenario clock runs from that instant.
class SimulatedDrive final : public DriveInterface {
 public:
  SimulatedDrive(std::unique_ptr<sim::Plant> plant, bool has_intent);
  int axes() const noexcept override { return plant_->axes(); }
  void Activate() override { enabled_ = true; }
  void Deactivate() noexcept override { enabled_ = false; }
  DriveStatus Read(double t_s, AxisVector& position_m) noexcept override;
  DriveStatus Write(double t_s, double dt_s, const AxisVector& current_A) noexcept override;
  /// Starts the operator's intent timeline at node time @p t_s.
  void StartScenario(double t_s) noexcept;
  void OnCoupled(double t_s) noexcept override { StartScenario(t_s); }
  bool scenario_started() const noexcept { return started_; }
  /// Scenario time at node time @p t_s. Unit: [s].
  double ScenarioTime(double t_s) const noexcept;
  const sim::Plant& plant() const noexcept { return *plant_; }

 private:
  std::unique_ptr<sim::Plant> plant_;
  bool has_intent_;
  bool enabled_ = false;
  bool started_ = false;
  double origin_s_ = 0.0;
  AxisVector zero_;
};

}  // namespace hapnet::node
