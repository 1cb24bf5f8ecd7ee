#pragma once
/// @file
/// Simulated hardware: linear motors, an operator's hand on the master, a deformable ball on the
/// slave. These are the embedded default in place of real drives.
///
/// Geometry: actuator k lies on a ray from a common centre at angle theta_k in the plane. Its
/// position x_k is the fingertip's travel along the ray, positive inward (towards the centre,
/// closing the hand), measured from the fully open position.
/// Motor: M x'' = Kt I - f_ext - friction(v), friction = Fc tanh(v / v_s) + B v.
/// f_ext is the reaction force of the environment against positive (inward) motion.

#include <limits>
#include <memory>
#include <vector>

#include "hapnet/modal/types.hpp"

namespace hapnet::sim {

/// True (not nominal) parameters of one linear motor and its encoder.
struct MotorParameters {
  double mass_kg = 0.55;                    ///< Moving mass M. Unit: [kg].
  double force_constant_N_per_A = 31.5;     ///< Kt. Unit: [N/A].
  double coulomb_friction_N = 0.2;          ///< Fc. Unit: [N].
  double viscous_friction_N_s_per_m = 1.0;  ///< B. Unit: [N s/m].
  double stiction_velocity_m_per_s = 1e-3;  ///< v_s, smoothing of sign(v). Unit: [m/s].
  /// Encoder quantum; 0 for an ideal sensor. Unit: [m].
  double encoder_resolution_m = 1e-8;
};

/// The operator's hand on the master: each fingertip is a spring-damper to an intent position.
struct HandParameters {
  std::vector<double> stiffness_N_per_m;  ///< Per finger. Unit: [N/m].
  std::vector<double> damping_N_s_per_m;  ///< Per finger. Unit: [N s/m].
};

/// A deformable ball grasped by the slave's fingertips.
struct BallParameters {
  /// Distance from a fingertip at x = 0 to the ball surface when the ball is centred. Unit: [m].
  double gap_m = 0.015;
  /// Hunt-Crossley contact f = k d^p (1 + c d'), d = indentation: k. Unit: [N/m^p].
  double contact_stiffness = 14000.0;
  double contact_exponent = 1.5;         ///< p (1.5 = Hertz). Dimensionless.
  double contact_damping_s_per_m = 0.5;  ///< c. Unit: [s/m].
  double mass_kg = 0.05;                 ///< Ball mass. Unit: [kg].
  /// The ball rests on a compliant stand that holds it when released. Unit: [N/m].
  double stand_stiffness_N_per_m = 150.0;
  double stand_damping_N_s_per_m = 3.0;  ///< Unit: [N s/m].
};

/// Operator intent per finger at time t, from the scenario.
class IntentSource {
 public:
  virtual ~IntentSource() = default;
  /// Intended positions ([m]) and velocities ([m/s]) of every finger at @p t_s.
  virtual void Evaluate(double t_s, AxisVector& position_m,
                        AxisVector& velocity_m_per_s) const noexcept = 0;
};

/// One side's physical system as the controller sees it: currents in, encoder positions out.
class Plant {
 public:
  virtual ~Plant() = default;
  /// Number of actuators.
  virtual int axes() const noexcept = 0;
  /// Encoder positions now (quantised). Unit: [m].
  virtual void Measure(AxisVector& position_m) const noexcept = 0;
  /// Applies @p current_A ([A]) from @p t_s for @p dt_s ([s]), integrating in substeps.
  virtual void Step(const AxisVector& current_A, double t_s, double dt_s) noexcept = 0;
  /// True positions. Unit: [m].
  virtual const AxisVector& position_m() const noexcept = 0;
  /// True velocities. Unit: [m/s].
  virtual const AxisVector& velocity_m_per_s() const noexcept = 0;
  /// True external (reaction) force on each actuator at the end of the last step. Unit: [N].
  virtual const AxisVector& external_force_N() const noexcept = 0;
};

/// N motors driven by currents against an environment force computed per substep.
class MotorArray {
 public:
  MotorArray(int axes, const MotorParameters& params, int substeps);
  int axes() const noexcept { return static_cast<int>(x_.size()); }
  int substeps() const noexcept { return substeps_; }
  const MotorParameters& parameters() const noexcept { return p_; }
  void Measure(AxisVector& position_m) const noexcept;
  /// One substep of length @p h_s with environment force @p f_ext_N (semi-implicit Euler).
  void Substep(const AxisVector& current_A, const AxisVector& f_ext_N, double h_s) noexcept;
  AxisVector& position_m() noexcept { return x_; }
  AxisVector& velocity_m_per_s() noexcept { return v_; }
  const AxisVector& position_m() const noexcept { return x_; }
  const AxisVector& velocity_m_per_s() const noexcept { return v_; }

 private:
  MotorParameters p_;
  int substeps_;
  // Reciprocals: these run for every axis on every substep and every measurement.
  double inv_mass_, inv_stiction_velocity_, counts_per_m_;
  AxisVector x_;
  AxisVector v_;
};

/// A single free motor with a prescribed external force, for observer tests.
class ForcedMotorPlant final : public Plant {
 public:
  ForcedMotorPlant(int axes, const MotorParameters& params, int substeps);
  /// Sets the external force applied from now on. Unit: [N].
  void SetExternalForce(const AxisVector& f_ext_N) noexcept { f_ext_ = f_ext_N; }
  int axes() const noexcept override { return motors_.axes(); }
  void Measure(AxisVector& position_m) const noexcept override { motors_.Measure(position_m); }
  void Step(const AxisVector& current_A, double t_s, double dt_s) noexcept override;
  const AxisVector& position_m() const noexcept override { return motors_.position_m(); }
  const AxisVector& velocity_m_per_s() const noexcept override {
    return motors_.velocity_m_per_s();
  }
  const AxisVector& external_force_N() const noexcept override { return f_ext_; }

 private:
  MotorArray motors_;
  AxisVector f_ext_;
};

/// Master side: motors whose fingertips are held by the operator's hand.
class HandPlant final : public Plant {
 public:
  HandPlant(int axes, const MotorParameters& motor, const HandParameters& hand, int substeps,
            std::shared_ptr<const IntentSource> intent);
  int axes() const noexcept override { return motors_.axes(); }
  void Measure(AxisVector& position_m) const noexcept override { motors_.Measure(position_m); }
  void Step(const AxisVector& current_A, double t_s, double dt_s) noexcept override;
  const AxisVector& position_m() const noexcept override { return motors_.position_m(); }
  const AxisVector& velocity_m_per_s() const noexcept override {
    return motors_.velocity_m_per_s();
  }
  const AxisVector& external_force_N() const noexcept override { return f_ext_; }
  /// Places the fingertips at the operator's intent at @p t_s, at rest relative to it.
  void ResetToIntent(double t_s) noexcept;

 private:
  void HandForce(double t_s) noexcept;
  MotorArray motors_;
  HandParameters hand_;
  std::shared_ptr<const IntentSource> intent_;
  AxisVector intent_x_, intent_v_, f_ext_;
  double intent_t_s_ = std::numeric_limits<double>::quiet_NaN();  ///< Time of intent_x_, intent_v_.
};

/// Slave side: motors whose fingertips grasp a deformable ball that moves in the plane.
class BallPlant final : public Plant {
 public:
  /// @param angles_rad actuator angles. Unit: [rad].
  BallPlant(const std::vector<double>& angles_rad, const MotorParameters& motor,
            const BallParameters& ball, int substeps);
  int axes() const noexcept override { return motors_.axes(); }
  void Measure(AxisVector& position_m) const noexcept override { motors_.Measure(position_m); }
  void Step(const AxisVector& current_A, double t_s, double dt_s) noexcept override;
  const AxisVector& position_m() const noexcept override { return motors_.position_m(); }
  const AxisVector& velocity_m_per_s() const noexcept override {
    return motors_.velocity_m_per_s();
  }
  const AxisVector& external_force_N() const noexcept override { return f_ext_; }
  /// Puts every fingertip at @p position_m ([m]), at rest, and the ball centred at rest.
  void Reset(const AxisVector& position_m) noexcept;
  /// Ball centre in the plane (x horizontal = direction of theta 0, y vertical). Unit: [m].
  double ball_x_m() const noexcept { return cx_; }
  double ball_y_m() const noexcept { return cy_; }
  /// Indentation of the ball at each fingertip (0 without contact). Unit: [m].
  const AxisVector& indentation_m() const noexcept { return indentation_; }

 private:
  void ContactForces() noexcept;
  MotorArray motors_;
  BallParameters ball_;
  AxisVector cos_, sin_;
  AxisVector f_ext_, indentation_;
  double cx_ = 0, cy_ = 0, vx_ = 0, vy_ = 0;
};

}  // namespace hapnet::sim
