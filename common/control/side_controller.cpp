#include "hapnet/control/side_controller.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "hapnet/modal/dfs.hpp"

namespace hapnet::control {
namespace {

void RequirePositive(const char* name, double value) {
  if (!(std::isfinite(value) && value > 0.0)) {
    throw std::invalid_argument(std::string("control parameter ") + name +
                                " must be a positive finite number, got " + std::to_string(value));
  }
}

void RequireNonNegative(const char* name, double value) {
  if (!(std::isfinite(value) && value >= 0.0)) {
    throw std::invalid_argument(std::string("control parameter ") + name +
                                " must be a finite number >= 0, got " + std::to_string(value));
  }
}

}  // namespace

const char* PeerSignalsName(PeerSignals v) noexcept {
  return v == PeerSignals::kReceived ? "received" : "integral";
}

void ValidateControlConfig(const ControlConfig& c) {
  RequirePositive("period_s", c.period_s);
  RequirePositive("nominal_mass_kg", c.nominal_mass_kg);
  RequirePositive("nominal_force_constant_N_per_A", c.nominal_force_constant_N_per_A);
  RequireNonNegative("kp", c.gains.kp_per_s2);
  RequireNonNegative("kv", c.gains.kv_per_s);
  RequireNonNegative("kf", c.gains.kf_m_per_s2_N);
  RequirePositive("dob_cutoff_rad_s", c.dob_cutoff_rad_s);
  RequirePositive("rfob_cutoff_rad_s", c.rfob_cutoff_rad_s);
  RequirePositive("velocity_cutoff_rad_s", c.velocity_cutoff_rad_s);
  RequirePositive("current_limit_A", c.current_limit_A);
  if (c.delay_compensation > 2) {
    throw std::invalid_argument("delay_compensation must be 0 (none), 1 (tdpa) or 2 (mmt), got " +
                                std::to_string(c.delay_compensation));
  }
  if (c.peer_signals != PeerSignals::kIntegral && c.peer_signals != PeerSignals::kReceived) {
    throw std::invalid_argument("peer_signals must be 0 (integral) or 1 (received), got " +
                                std::to_string(static_cast<int>(c.peer_signals)));
  }
  ValidateModelMediationConfig(c.mmt);
  for (int j = 0; j < kMaxAxes; ++j) {
    if (!c.modal.named[static_cast<std::size_t>(j)]) continue;
    const std::string why =
        ModeSettingProblem(c.modal.modes[static_cast<std::size_t>(j)], c.gains, c.dob_cutoff_rad_s);
    if (!why.empty()) {
      throw std::invalid_argument("control.modal_space." + modal::ModeName(j) + ": " + why);
    }
  }
  RequireNonNegative("rfob_friction.coulomb_N", c.rfob_friction.coulomb_N);
  RequireNonNegative("rfob_friction.viscous_N_s_per_m", c.rfob_friction.viscous_N_s_per_m);
  RequirePositive("rfob_friction.stiction_velocity_m_per_s",
                  c.rfob_friction.stiction_velocity_m_per_s);
}

SideController::SideController(Side side, int axes, const ControlConfig& config,
                               std::span<const double> angles_rad)
    : side_(side), axes_(axes), config_(config) {
  if (axes < 1 || axes > kMaxAxes) {
    throw std::invalid_argument("a side needs 1 to " + std::to_string(kMaxAxes) + " axes, got " +
                                std::to_string(axes));
  }
  ValidateControlConfig(config);
  if (config.modal.enabled) {
    if (angles_rad.size() != static_cast<std::size_t>(axes)) {
      throw std::invalid_argument("control.modal_space needs the angles of the " +
                                  std::to_string(axes) + " actuators, got " +
                                  std::to_string(angles_rad.size()));
    }
    modal_law_ = ModalLaw(angles_rad, config.modal, config.gains, config.dob_cutoff_rad_s);
  }
  ObserverParameters dob{config.nominal_mass_kg, config.nominal_force_constant_N_per_A,
                         config.dob_cutoff_rad_s, config.period_s};
  ObserverParameters rfob = dob;
  rfob.cutoff_rad_s = config.rfob_cutoff_rad_s;
  for (int i = 0; i < axes; ++i) {
    velocity_.emplace_back(config.velocity_cutoff_rad_s, config.period_s);
    dob_.emplace_back(dob);
    rfob_.emplace_back(rfob, config.rfob_friction);
  }
  AxisVector zero = AxisVector::Zero(axes);
  Reset(zero);
}

void SideController::Reset(const AxisVector& position_m) noexcept {
  state_.position_m = position_m;
  state_.velocity_m_per_s.setZero(axes_);
  state_.force_N.setZero(axes_);
  state_.current_A.setZero(axes_);
  state_.energy_in_J.setZero(axes_);
  state_.force_impulse_N_s.setZero(axes_);
  state_.model_position_m.setZero(axes_);
  state_.model_force_N.setZero(axes_);
  state_.model_stiffness_N_per_m.setZero(axes_);
  state_.mediation = 0.0;
  disturbance_.setZero(axes_);
  acceleration_ref_.setZero(axes_);
  for (int i = 0; i < axes_; ++i) {
    velocity_[i].Reset(position_m(i));
    dob_[i].Reset(0.0);
    rfob_[i].Reset(0.0);
  }
}

const SideState& SideController::Observe(const AxisVector& position_m) noexcept {
  for (int i = 0; i < axes_; ++i) {
    const double v = velocity_[i].Update(position_m(i));
    state_.position_m(i) = position_m(i);
    state_.velocity_m_per_s(i) = v;
    disturbance_(i) = dob_[i].Update(state_.current_A(i), v);
    state_.force_N(i) = rfob_[i].Update(state_.current_A(i), v);
    state_.force_impulse_N_s(i) += config_.period_s * state_.force_N(i);
  }
  return state_;
}

void SideController::LawAcceleration(const SideState& peer, double coupling,
                                     AxisVector& acceleration_m_per_s2) const noexcept {
  acceleration_m_per_s2.resize(axes_);
  if (modal_law_.Active()) {
    modal_law_.Acceleration(side_, state_, peer, coupling, acceleration_m_per_s2);
    return;
  }
  for (int i = 0; i < axes_; ++i) {
    const AxisSample local{state_.position_m(i), state_.velocity_m_per_s(i), state_.force_N(i)};
    const AxisSample remote{peer.position_m(i), peer.velocity_m_per_s(i), peer.force_N(i)};
    acceleration_m_per_s2(i) =
        SideAccelerationReference(side_, local, remote, config_.gains, coupling);
  }
}

std::uint32_t SideController::CurrentReference(const AxisVector& acceleration_m_per_s2,
                                               AxisVector& current_A) const noexcept {
  std::uint32_t status = kControlOk;
  current_A.resize(axes_);
  const double mass_over_kt = config_.nominal_mass_kg / config_.nominal_force_constant_N_per_A;
  for (int i = 0; i < axes_; ++i) {
    const double raw = mass_over_kt * acceleration_m_per_s2(i) +
                       disturbance_(i) / config_.nominal_force_constant_N_per_A;
    current_A(i) = LimitCurrent(raw, config_.current_limit_A, status);
  }
  return status;
}

std::uint32_t SideController::Command(const SideState& peer, double coupling,
                                      AxisVector& current_A) noexcept {
  LawAcceleration(peer, coupling, acceleration_ref_);
  const std::uint32_t status = CurrentReference(acceleration_ref_, current_A);
  state_.current_A = current_A;
  return status;
}

}  // namespace hapnet::control
