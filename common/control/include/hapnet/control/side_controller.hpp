#pragma once
/// @file
/// One side's controller for N axes: pseudo-differentiation, DOB, RFOB, the bilateral law per
/// axis, and the current reference I_ref = (M_n / Kt_n) x''_ref + f_dis_hat / Kt_n, checked for
/// finiteness and saturated. No I/O, no allocation after construction. The law is eq. (3)-(6)
/// of Shimono, Hatta and Motoi (2013); the current reference has no equation in the paper.

#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "hapnet/control/bilateral.hpp"
#include "hapnet/control/modal_control.hpp"
#include "hapnet/control/model_mediation.hpp"
#include "hapnet/control/observers.hpp"
#include "hapnet/modal/types.hpp"

namespace hapnet::control {

/// How the peer's velocity (eq. (4)) and force (eq. (5)) are taken from its samples. No
/// equation of the paper.
enum class PeerSignals : std::uint8_t {
  /// Integral-preserving (docs/control.md, "Lost samples"). The velocity is the receiver's own
  /// pseudo-differentiator (velocity_cutoff_rad_s) on the peer positions as seen each cycle, and
  /// the force comes from the peer's force impulse (SideState::force_impulse_N_s): a lost sample
  /// is held for a cycle, and the next one brings what the held cycle missed (a late one is
  /// taken as it is). With one new sample per cycle both equal what the peer sent (the velocity
  /// exactly, with the same cut-off and period; the force to rounding).
  kIntegral = 0,
  /// The velocity and force fields of the peer's sample: a lost sample's are never seen.
  kReceived = 1,
};

/// "integral" or "received". No equation of the paper. Never throws.
const char* PeerSignalsName(PeerSignals v) noexcept;

/// Parameters of a side controller. Defaults are Table 1 of the paper.
struct ControlConfig {
  double period_s = 1e-4;                        ///< Sampling period st. Unit: [s].
  double nominal_mass_kg = 0.5;                  ///< M_n. Unit: [kg].
  double nominal_force_constant_N_per_A = 33.0;  ///< Kt_n. Unit: [N/A].
  BilateralGains gains;                          ///< Kp, Kv, Kf.
  double dob_cutoff_rad_s = 600.0;               ///< g_dis. Unit: [rad/s].
  double rfob_cutoff_rad_s = 600.0;              ///< g_env. Unit: [rad/s].
  /// Cut-off of the pseudo-differentiation. The DOB's disturbance rejection has the time
  /// constant 1/g_dis only when this is well above g_dis (docs/control.md). Unit: [rad/s].
  double velocity_cutoff_rad_s = 20000.0;
  double current_limit_A = 10.0;  ///< |I_ref| limit. Unit: [A].
  FrictionModel rfob_friction;    ///< Friction removed by the RFOB.
  /// Time-delay compensation: 0 none, 1 time-domain passivity, 2 model mediation
  /// (DelayCompensation in hapnet/control/delay_compensation.hpp).
  std::uint8_t delay_compensation = 0;
  /// Parameters of model mediation (delay_compensation 2).
  ModelMediationConfig mmt;
  /// How the peer's velocity and force enter eq. (4)-(5) (PeerSignals).
  PeerSignals peer_signals = PeerSignals::kIntegral;
  /// The law per DFS mode (`control.modal_space`, hapnet/control/modal_control.hpp); off: the
  /// law per axis with `gains`.
  ModalControlConfig modal;
};

/// Status bits of one control step.
enum ControlStatus : std::uint32_t {
  kControlOk = 0,
  kCurrentSaturated = 1u << 0,  ///< At least one axis hit the current limit.
  kNonFiniteCommand = 1u << 1,  ///< At least one axis computed NaN/inf; its current is set to 0.
};

/// The state one side publishes to its peer: per-axis position, velocity and force.
struct SideState {
  AxisVector position_m;        ///< Unit: [m].
  AxisVector velocity_m_per_s;  ///< Unit: [m/s].
  AxisVector force_N;           ///< RFOB estimate. Unit: [N].
  AxisVector current_A;         ///< Current reference last applied. Unit: [A].
  /// Energy this side's port has put into the channel, cumulative (time-domain passivity; zero
  /// with other methods). Unit: [J].
  AxisVector energy_in_J;
  /// Integral of force_N over this side's cycles since its Reset (the rectangle rule, one
  /// period per cycle): what lets a receiver keep the force impulse of samples it missed
  /// (PeerSignals::kIntegral). Unit: [N s].
  AxisVector force_impulse_N_s;
  /// Model mediation (slave): the contact model of each axis (ContactModel: anchor position
  /// [m], force at the anchor [N], stiffness [N/m]); zero with other methods.
  AxisVector model_position_m;
  AxisVector model_force_N;            ///< Unit: [N].
  AxisVector model_stiffness_N_per_m;  ///< Unit: [N/m].
  /// Model mediation: the weight of the model in this side's command, 0 (the paper's law) to 1;
  /// the master decides it and the slave follows the master's. Dimensionless.
  double mediation = 0.0;
};

/// Checks @p current_A for finiteness (non-finite -> 0, flag kNonFiniteCommand) and clamps it to
/// +-limit_A (flag kCurrentSaturated). No equation of the paper. Units: [A]. Never throws.
/// @return the current to apply. Unit: [A].
inline double LimitCurrent(double current_A, double limit_A, std::uint32_t& status) noexcept {
  if (!std::isfinite(current_A)) {
    status |= kNonFiniteCommand;
    return 0.0;
  }
  if (current_A > limit_A) {
    status |= kCurrentSaturated;
    return limit_A;
  }
  if (current_A < -limit_A) {
    status |= kCurrentSaturated;
    return -limit_A;
  }
  return current_A;
}

/// Controller of one side with N axes: eq. (3)-(6) of Shimono, Hatta and Motoi (2013) per axis,
/// or per DFS mode when config.modal is enabled (ModalLaw).
class SideController {
 public:
  /// @p angles_rad ([rad], one per axis) are needed only by the modal law (config.modal).
  /// @throws std::invalid_argument if @p axes is outside 1..kMaxAxes, a parameter of
  ///   @p config is out of range (ValidateControlConfig), or the modal law is on without one
  ///   valid angle per axis.
  SideController(Side side, int axes, const ControlConfig& config,
                 std::span<const double> angles_rad = {});

  /// Starts at rest at @p position_m ([m]): velocity, estimates and current zero.
  void Reset(const AxisVector& position_m) noexcept;

  /// Updates velocity, DOB and RFOB from this cycle's positions ([m]) and returns the local state
  /// to publish ([m], [m/s], [N]). Uses the current applied during the previous period.
  /// No equation of the paper: pseudo-differentiation, and the DOB and RFOB of Fig. 1.
  /// Never throws.
  const SideState& Observe(const AxisVector& position_m) noexcept;

  /// Computes the current reference of every axis from the local state of the last Observe()
  /// and the peer's latest state. Implements eq. (3)-(6) of Shimono, Hatta and Motoi (2013) per
  /// axis, then I_ref = (M_n / Kt_n) x''_ref + f_dis_hat / Kt_n into @p current_A ([A]).
  /// @p coupling dimensionless, in [0, 1] (1: full bilateral coupling). Never throws.
  /// @return ControlStatus bits.
  std::uint32_t Command(const SideState& peer, double coupling, AxisVector& current_A) noexcept;

  /// The law's acceleration reference ([m/s^2]) for each axis against @p peer, from the local
  /// state of the last Observe(), without changing anything (the passivity controller uses it).
  /// Implements eq. (3)-(6) of Shimono, Hatta and Motoi (2013). @p coupling dimensionless.
  void LawAcceleration(const SideState& peer, double coupling,
                       AxisVector& acceleration_m_per_s2) const noexcept;

  /// The current reference I_ref = (M_n / Kt_n) x''_ref + f_dis_hat / Kt_n for the acceleration
  /// references @p acceleration_m_per_s2 ([m/s^2]) with the DOB estimates of the last Observe(),
  /// checked and limited (LimitCurrent) into @p current_A ([A]). Changes nothing else. No
  /// equation of the paper. Never throws. @return ControlStatus bits.
  std::uint32_t CurrentReference(const AxisVector& acceleration_m_per_s2,
                                 AxisVector& current_A) const noexcept;

  /// Tells the observers which current was actually applied this period, when the caller
  /// blended or replaced the Command() output (safe state, soft coupling). Unit: [A].
  void SetAppliedCurrent(const AxisVector& current_A) noexcept { state_.current_A = current_A; }
  /// The channel energy to publish with the state (time-domain passivity). Unit: [J].
  void SetChannelEnergy(const AxisVector& energy_in_J) noexcept {
    state_.energy_in_J = energy_in_J;
  }
  /// The contact model of axis @p axis to publish (model mediation). Units: [m], [N], [N/m].
  void SetContactModel(int axis, const ContactModel& m) noexcept {
    state_.model_position_m(axis) = m.position_m;
    state_.model_force_N(axis) = m.force_N;
    state_.model_stiffness_N_per_m(axis) = m.stiffness_N_per_m;
  }
  /// The mediation weight to publish (model mediation), in [0, 1].
  void SetMediation(double weight) noexcept { state_.mediation = weight; }

  /// Acceleration references of the last Command(). Unit: [m/s^2].
  const AxisVector& acceleration_reference() const noexcept { return acceleration_ref_; }
  /// DOB estimates of the last Observe(). Unit: [N].
  const AxisVector& disturbance_N() const noexcept { return disturbance_; }
  /// The local state of the last Observe(); current_A from the last Command() or
  /// SetAppliedCurrent().
  const SideState& state() const noexcept { return state_; }
  /// Master or slave.
  Side side() const noexcept { return side_; }
  /// Number of axes N.
  int axes() const noexcept { return axes_; }
  /// The parameters given at construction.
  const ControlConfig& config() const noexcept { return config_; }
  /// The modal law (Active() false: the law runs per axis).
  const ModalLaw& modal_law() const noexcept { return modal_law_; }
  /// The modal law, for model mediation's change of its output.
  ModalLaw& modal_law() noexcept { return modal_law_; }

 private:
  Side side_;
  int axes_;
  ControlConfig config_;
  mutable ModalLaw modal_law_;  // its scratch changes in the const LawAcceleration()
  std::vector<PseudoDifferentiator> velocity_;
  std::vector<DisturbanceObserver> dob_;
  std::vector<ReactionForceObserver> rfob_;
  SideState state_;
  AxisVector disturbance_;
  AxisVector acceleration_ref_;
};

/// Validates @p config. No equation of the paper.
/// @throws std::invalid_argument naming the parameter and value.
void ValidateControlConfig(const ControlConfig& config);

}  // namespace hapnet::control
