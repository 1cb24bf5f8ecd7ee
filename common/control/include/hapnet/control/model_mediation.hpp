#pragma once
/// @file
/// Model-mediated teleoperation (MMT, control.delay_compensation: mmt; docs/control.md,
/// "Transparency under delay"): Mitra and Niemeyer (2008); Xu, Cizmeci, Schuwerk and Steinbach
/// (IEEE Access 2016). The slave estimates, per axis, a contact model of what it touches, f = k (x
/// - x0) in contact and 0 outside, by recursive least squares with forgetting on its own positions
/// and RFOB forces, and sends the model with its state. The master renders the model at its own
/// rate against its own position, so no delay lies inside its force loop, and a passivity observer
/// and controller on the rendered port keep the models and their updates from giving back more
/// than the operator put in (plus a finite initial storage). The slave tracks the
/// master's delayed position with its own position loop. Pure and allocation-free, stepped once
/// per control period. No equation of Shimono, Hatta and Motoi (2013), which assumes no delay.

#include <cstdint>

#include "hapnet/modal/types.hpp"

namespace hapnet::control {

/// Parameters of model mediation (control.mmt).
struct ModelMediationConfig {
  /// A slave axis is in contact once its reaction force exceeds this. Unit: [N].
  double contact_force_N = 0.1;
  /// And leaves contact once the force falls below this (hysteresis). Unit: [N].
  double release_force_N = 0.05;
  /// Memory of the estimator: the forgetting factor is exp(-period / forgetting_s). Unit: [s].
  double forgetting_s = 0.05;
  /// Largest stiffness the estimator reports. Unit: [N/m].
  double max_stiffness_N_per_m = 2e4;
  /// A remembered surface is forgotten once the slave is this far beyond it with no force (the
  /// object is gone). Unit: [m].
  double forget_distance_m = 1e-3;
  /// The master mediates (renders the model) while the measured one-way delay exceeds this, and
  /// returns to the paper's law below 0.8 times it; 0: always mediate. Unit: [s].
  double engage_delay_s = 0.025;
  /// Duration of the hand-over between the law and the model, each way. Unit: [s].
  double handover_s = 0.5;
  /// The damper the master renders with each model in contact. Unit: [N s/m].
  double damping_N_s_per_m = 4.0;
  /// The initial storage E_0 of the master's passivity observer: the most the models may ever
  /// give back beyond what the operator put in (and the damper took). Unit: [J].
  double initial_energy_J = 0.01;
};

/// One axis' contact model as sent: f(x) = max(0, force_N + stiffness_N_per_m (x - position_m)).
/// All zero: no object known (free space).
struct ContactModel {
  double position_m = 0.0;         ///< Anchor position x_a. Unit: [m].
  double force_N = 0.0;            ///< Model force at the anchor, >= 0. Unit: [N].
  double stiffness_N_per_m = 0.0;  ///< Local stiffness k, >= 0. Unit: [N/m].
};

/// The reaction force of @p model at position @p x_m ([m]), >= 0. Unit: [N]. Never throws.
double ContactModelForce(const ContactModel& model, double x_m) noexcept;

/// Throws std::invalid_argument naming the first out-of-range parameter of @p c.
void ValidateModelMediationConfig(const ModelMediationConfig& c);

/// The slave's estimator of one axis' contact model: recursive least squares with exponential
/// forgetting on f = k (x - x_r) + b, with the regressor centred on a low-pass x_r of the
/// position (so that a still finger does not confuse k with b), the covariance bounded (no
/// wind-up while the finger is still), and k projected onto [0, max_stiffness].
class ContactEstimator {
 public:
  /// An estimator stepped every @p period_s ([s]), no object known.
  ContactEstimator(const ModelMediationConfig& config, double period_s) noexcept;
  /// Forgets everything (no object known).
  void Reset() noexcept;
  /// One period with the slave's position @p x_m ([m]) and reaction force @p f_N ([N]).
  /// @return the model to send.
  const ContactModel& Update(double x_m, double f_N) noexcept;
  /// The model of the last Update().
  const ContactModel& model() const noexcept { return model_; }
  /// Whether the axis is in contact (force above the contact threshold, with hysteresis).
  bool in_contact() const noexcept { return in_contact_; }
  /// The estimated stiffness k. Unit: [N/m].
  double stiffness_N_per_m() const noexcept { return k_; }

  /// Bound of the covariance's stiffness entry. Unit: [1/m^2].
  static constexpr double kMaxCovarianceK = 1e7;
  /// Bound of the covariance's force entry (dimensionless).
  static constexpr double kMaxCovarianceB = 1.0;
  /// A surface is remembered after a release only with at least this stiffness. Unit: [N/m].
  static constexpr double kMinMemoryStiffness_N_per_m = 10.0;

 private:
  ModelMediationConfig config_;
  double lambda_;    ///< Forgetting factor per period.
  double centre_a_;  ///< Low-pass coefficient of the regressor's centre.
  bool in_contact_ = false;
  bool remembered_ = false;
  double x_ref_ = 0.0;  ///< Regressor centre. Unit: [m].
  double k_ = 0.0;      ///< Unit: [N/m].
  double b_ = 0.0;      ///< Force at x_ref_. Unit: [N].
  double p00_ = 0.0, p01_ = 0.0, p11_ = 0.0;
  ContactModel model_;
};

/// The master's rendering of the received models as a passive N-port. In contact each axis
/// renders its model's spring and a damper (ModelMediationConfig::damping_N_s_per_m). A
/// passivity observer sums the operator's work on all axes, integral(f . v dt), from an initial
/// storage E_0 (ModelMediationConfig::initial_energy_J); a passivity controller of the TDPA
/// form keeps it at or above zero. So the models, and every update of them, can never give back
/// more than the operator put in plus E_0: a late or stiffening model draws on that account,
/// and the damper's dissipation refills it.
class ModelRenderer {
 public:
  /// A renderer for @p axes axes stepped every @p period_s ([s]), with the damper
  /// @p damping_N_s_per_m ([N s/m]) and the initial storage @p initial_energy_J ([J]).
  ModelRenderer(int axes, double period_s, double damping_N_s_per_m = 4.0,
                double initial_energy_J = 0.01) noexcept;
  /// Starts the energy account afresh at E_0 (at every start of a coupling).
  void Reset() noexcept;
  /// One period: renders @p model (one per axis) at the master's positions @p position_m ([m])
  /// and velocities @p velocity_m_per_s ([m/s]), scaled by @p scale (in [0, 1]: the coupling
  /// ramp and the hand-over). @return the reaction force to render per axis ([N], >= 0),
  /// limited so that the port stays passive. Never throws.
  const AxisVector& Step(const ContactModel* model, const AxisVector& position_m,
                         const AxisVector& velocity_m_per_s, double scale = 1.0) noexcept;
  /// The observer's account: E_0 plus the operator's work on the models, all axes (>= 0).
  /// Unit: [J].
  double energy_J() const noexcept { return energy_; }
  /// The energy the passivity controller removed so far (all axes). Unit: [J].
  double dissipated_J() const noexcept { return dissipated_; }
  /// The models' force of the last Step(), before the passivity controller. Unit: [N].
  const AxisVector& model_force_N() const noexcept { return raw_; }

 private:
  int axes_;
  double dt_;
  double damping_N_s_per_m_;
  double initial_energy_J_;
  double energy_ = 0.0;
  AxisVector raw_, force_;
  double dissipated_ = 0.0;
};

}  // namespace hapnet::control
