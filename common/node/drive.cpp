#include "hapnet/node/drive.hpp"

namespace hapnet::node {

SimulatedDrive::SimulatedDrive(std::unique_ptr<sim::Plant> plant, bool has_intent)
    : plant_(std::move(plant)), has_intent_(has_intent) {
  zero_.setZero(plant_->axes());
}

DriveStatus SimulatedDrive::Read(double, AxisVector& position_m) noexcept {
  plant_->Measure(position_m);
  return DriveStatus::kOk;
}

DriveStatus SimulatedDrive::Write(double t_s, double dt_s, const AxisVector& current_A) noexcept {
  // A disabled drive produces no force, but the plant (and the operator's hand) still moves.
  plant_->Step(enabled_ ? current_A : zero_, ScenarioTime(t_s), dt_s);
  return DriveStatus::kOk;
}

void SimulatedDrive::StartScenario(double t_s) noexcept {
  if (started_ || !has_intent_) return;
  started_ = true;
  origin_s_ = t_s;
}

double SimulatedDrive::ScenarioTime(double t_s) const noexcept {
  return started_ && t_s > origin_s_ ? t_s - origin_s_ : 0.0;
}

}  // namespace hapnet::node
