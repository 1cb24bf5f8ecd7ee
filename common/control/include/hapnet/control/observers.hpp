#pragma once
/// @file
/// Discrete-time velocity estimation, disturbance observer (DOB) and reaction force observer
/// (RFOB) for one linear-motor axis, Section 2 of Shimono, Hatta and Motoi (2013).
///
/// Discretisation (see docs/control.md): every first-order lag g/(s+g) is discretised with its
/// pole matched exactly, y[k] = y[k-1] + alpha (u[k] - y[k-1]), alpha = 1 - exp(-g T), which is
/// exact for inputs held constant over a period and stable for any g T. Derivatives are
/// backward differences. The current used by the observers at cycle k is the one applied during
/// the previous period (after saturation), the velocity the one estimated at cycle k.
///
/// The paper gives no numbered equation for these: the DOB (its ref. [22]) and the RFOB (its
/// ref. [23]) are blocks of its Fig. 1. The RFOB supplies the forces f_m, f_s of eq. (2)-(5).

#include <cmath>

namespace hapnet::control {

/// alpha = 1 - exp(-cutoff * period) of a matched-pole first-order lag. No equation of the
/// paper: the discretisation of docs/control.md. Never throws.
/// @param cutoff_rad_s cut-off frequency. Unit: [rad/s]. @param period_s Unit: [s].
/// @return alpha, dimensionless, in (0, 1] for positive arguments.
double LowPassAlpha(double cutoff_rad_s, double period_s) noexcept;

/// First-order low-pass g/(s+g), matched-pole discretisation. No equation of the paper.
class FirstOrderLowPass {
 public:
  FirstOrderLowPass() = default;
  /// @param cutoff_rad_s Unit: [rad/s]. @param period_s Unit: [s].
  FirstOrderLowPass(double cutoff_rad_s, double period_s)
      : alpha_(LowPassAlpha(cutoff_rad_s, period_s)) {}
  /// Sets the output to @p value.
  void Reset(double value) noexcept { y_ = value; }
  /// Advances one period with input @p u and returns the output (in the unit of @p u).
  double Update(double u) noexcept {
    y_ += alpha_ * (u - y_);
    return y_;
  }
  /// The last output.
  double value() const noexcept { return y_; }
  /// The filter coefficient alpha = 1 - exp(-g T) (dimensionless).
  double alpha() const noexcept { return alpha_; }

 private:
  double alpha_ = 1.0;
  double y_ = 0.0;
};

/// Velocity by pseudo-differentiation, v = g s / (s + g) x: the backward difference of the
/// position, low-pass filtered. No equation of the paper: the velocity x' of eq. (4), as in
/// docs/control.md.
class PseudoDifferentiator {
 public:
  PseudoDifferentiator() = default;
  /// @param cutoff_rad_s Unit: [rad/s]. @param period_s Unit: [s].
  PseudoDifferentiator(double cutoff_rad_s, double period_s)
      : filter_(cutoff_rad_s, period_s), per_period_(1.0 / period_s) {}
  /// Starts at rest at @p position_m. Unit: [m].
  void Reset(double position_m) noexcept {
    last_position_m_ = position_m;
    filter_.Reset(0.0);
  }
  /// Continues another differentiator of the same cut-off and period that last saw
  /// @p position_m ([m]) and returned @p velocity_m_per_s ([m/s]): fed the same positions from
  /// then on, both return the same velocities.
  void Reset(double position_m, double velocity_m_per_s) noexcept {
    last_position_m_ = position_m;
    filter_.Reset(velocity_m_per_s);
  }
  /// Takes the position at this cycle ([m]) and returns the velocity estimate ([m/s]).
  double Update(double position_m) noexcept {
    // A multiplication by 1/T, not a division: the observers run for every axis every cycle.
    const double difference = (position_m - last_position_m_) * per_period_;
    last_position_m_ = position_m;
    return filter_.Update(difference);
  }
  /// Last velocity estimate. Unit: [m/s].
  double velocity_m_per_s() const noexcept { return filter_.value(); }

 private:
  FirstOrderLowPass filter_;
  double per_period_ = 1.0;  ///< 1/T. Unit: [1/s].
  double last_position_m_ = 0.0;
};

/// Nominal plant and filter parameters shared by the DOB and the RFOB.
struct ObserverParameters {
  double nominal_mass_kg = 0.5;                  ///< M_n. Unit: [kg].
  double nominal_force_constant_N_per_A = 33.0;  ///< Kt_n. Unit: [N/A].
  double cutoff_rad_s = 600.0;                   ///< g_dis or g_env. Unit: [rad/s].
  double period_s = 1e-4;                        ///< Sampling period. Unit: [s].
};

/// Disturbance observer: f_dis_hat = g/(s+g) (Kt_n I - M_n s v), the low-passed force balance
/// of the nominal plant M_n x'' = Kt_n I - f_dis. Sign: f_dis opposes positive motion.
/// No equation of the paper: the DOB block of its Fig. 1 (ref. [22]), as in docs/control.md.
class DisturbanceObserver {
 public:
  DisturbanceObserver() = default;
  /// An observer for the nominal plant and cut-off of @p p; estimate zero.
  explicit DisturbanceObserver(const ObserverParameters& p)
      : p_(p),
        filter_(p.cutoff_rad_s, p.period_s),
        mass_per_period_(p.nominal_mass_kg / p.period_s) {}
  /// Starts with zero estimate at velocity @p velocity_m_per_s.
  void Reset(double velocity_m_per_s) noexcept {
    last_velocity_ = velocity_m_per_s;
    filter_.Reset(0.0);
  }
  /// One period of the DOB (Fig. 1; no equation of the paper). Never throws.
  /// @param applied_current_A current applied during the last period. Unit: [A].
  /// @param velocity_m_per_s velocity at this cycle. Unit: [m/s].
  /// @param known_force_N force already modelled, subtracted from the estimate (the RFOB's
  ///   friction model). Unit: [N].
  /// @return the estimate. Unit: [N].
  double Update(double applied_current_A, double velocity_m_per_s,
                double known_force_N = 0.0) noexcept {
    // M_n x'' as M_n/T times the velocity's backward difference.
    const double inertial_N = mass_per_period_ * (velocity_m_per_s - last_velocity_);
    last_velocity_ = velocity_m_per_s;
    return filter_.Update(p_.nominal_force_constant_N_per_A * applied_current_A - inertial_N -
                          known_force_N);
  }
  /// Last estimate. Unit: [N].
  double estimate_N() const noexcept { return filter_.value(); }
  /// The parameters given at construction.
  const ObserverParameters& parameters() const noexcept { return p_; }

 private:
  ObserverParameters p_;
  FirstOrderLowPass filter_;
  double mass_per_period_ = 5e3;  ///< M_n / T. Unit: [kg/s].
  double last_velocity_ = 0.0;
};

/// tanh(x), the smooth sign of the friction models (the RFOB's and the simulated motor's), by one
/// exp instead of glibc's expm1-based tanh, which took a quarter of the simulation's time.
/// Within 2e-16 absolute of std::tanh, odd, and exactly +-1 where std::tanh is (|x| > 19.1).
/// No equation of the paper.
/// @param x dimensionless (a velocity over the stiction velocity). @return in [-1, 1].
inline double SmoothSign(double x) noexcept {
  if (x > 20.0) return 1.0;
  if (x < -20.0) return -1.0;
  const double e = std::exp(-2.0 * std::fabs(x));
  const double t = (1.0 - e) / (1.0 + e);
  return x < 0.0 ? -t : t;
}

/// Friction model the RFOB removes from the disturbance: Coulomb plus viscous, as identified.
/// No equation of the paper.
struct FrictionModel {
  double coulomb_N = 0.0;                   ///< Unit: [N].
  double viscous_N_s_per_m = 0.0;           ///< Unit: [N s/m].
  double stiction_velocity_m_per_s = 1e-3;  ///< Smoothing of sign(v). Unit: [m/s].
  /// Friction force at velocity @p v ([m/s]). Unit: [N].
  double Force(double v) const noexcept {
    return coulomb_N * SmoothSign(v / stiction_velocity_m_per_s) + viscous_N_s_per_m * v;
  }
};

/// Reaction force observer: the disturbance observer with the identified friction removed, so
/// that its estimate is the external (reaction) force f_ext of M x'' = Kt I - f_ext - friction.
/// No equation of the paper: the RFOB block of its Fig. 1 (ref. [23]); its estimate is the f_m
/// or f_s of eq. (2)-(5).
class ReactionForceObserver {
 public:
  ReactionForceObserver() = default;
  /// An observer for the nominal plant of @p p that removes @p friction; estimate zero.
  ReactionForceObserver(const ObserverParameters& p, const FrictionModel& friction)
      : dob_(p), friction_(friction) {}
  /// Starts with zero estimate at velocity @p velocity_m_per_s ([m/s]).
  void Reset(double velocity_m_per_s) noexcept { dob_.Reset(velocity_m_per_s); }
  /// See DisturbanceObserver::Update (units [A], [m/s]). Never throws.
  /// @return f_ext estimate. Unit: [N].
  double Update(double applied_current_A, double velocity_m_per_s) noexcept {
    return dob_.Update(applied_current_A, velocity_m_per_s, friction_.Force(velocity_m_per_s));
  }
  /// Last estimate. Unit: [N].
  double estimate_N() const noexcept { return dob_.estimate_N(); }

 private:
  DisturbanceObserver dob_;
  FrictionModel friction_;
};

}  // namespace hapnet::control
