#include "hapnet/sim/plant.hpp"

#include <cmath>

#include "hapnet/control/observers.hpp"

namespace hapnet::sim {

MotorArray::MotorArray(int axes, const MotorParameters& params, int substeps)
    : p_(params),
      substeps_(substeps < 1 ? 1 : substeps),
      inv_mass_(1.0 / params.mass_kg),
      inv_stiction_velocity_(1.0 / params.stiction_velocity_m_per_s),
      counts_per_m_(params.encoder_resolution_m > 0.0 ? 1.0 / params.encoder_resolution_m : 0.0) {
  x_.setZero(axes);
  v_.setZero(axes);
}

void MotorArray::Measure(AxisVector& position_m) const noexcept {
  position_m.resize(x_.size());
  const double q = p_.encoder_resolution_m;
  for (int i = 0; i < x_.size(); ++i) {
    position_m(i) = q > 0.0 ? q * std::floor(x_(i) * counts_per_m_) : x_(i);
  }
}

void MotorArray::Substep(const AxisVector& current_A, const AxisVector& f_ext_N,
                         double h_s) noexcept {
  for (int i = 0; i < x_.size(); ++i) {
    const double friction =
        p_.coulomb_friction_N * control::SmoothSign(v_(i) * inv_stiction_velocity_) +
        p_.viscous_friction_N_s_per_m * v_(i);
    const double a = (p_.force_constant_N_per_A * current_A(i) - f_ext_N(i) - friction) * inv_mass_;
    v_(i) += h_s * a;
    x_(i) += h_s * v_(i);
  }
}

ForcedMotorPlant::ForcedMotorPlant(int axes, const MotorParameters& params, int substeps)
    : motors_(axes, params, substeps) {
  f_ext_.setZero(axes);
}

void ForcedMotorPlant::Step(const AxisVector& current_A, double, double dt_s) noexcept {
  const double h = dt_s / motors_.substeps();
  for (int s = 0; s < motors_.substeps(); ++s) motors_.Substep(current_A, f_ext_, h);
}

HandPlant::HandPlant(int axes, const MotorParameters& motor, const HandParameters& hand,
                     int substeps, std::shared_ptr<const IntentSource> intent)
    : motors_(axes, motor, substeps), hand_(hand), intent_(std::move(intent)) {
  intent_x_.setZero(axes);
  intent_v_.setZero(axes);
  f_ext_.setZero(axes);
}

void HandPlant::HandForce(double t_s) noexcept {
  // The intent is a function of time only, and a step ends where the next begins: it is
  // evaluated once there, not twice. The two times are computed differently (t + dt against
  // (k + 1) T) and may differ in the last bits; within a picosecond they are the same instant
  // (the intent moves by less than 1e-12 m in it).
  if (!(std::fabs(t_s - intent_t_s_) <= 1e-12)) {
    intent_->Evaluate(t_s, intent_x_, intent_v_);
    intent_t_s_ = t_s;
  }
  const AxisVector& x = motors_.position_m();
  const AxisVector& v = motors_.velocity_m_per_s();
  for (int i = 0; i < x.size(); ++i) {
    // The hand pushes the fingertip towards the intent; as a reaction force it opposes that.
    const double push = hand_.stiffness_N_per_m[i] * (intent_x_(i) - x(i)) +
                        hand_.damping_N_s_per_m[i] * (intent_v_(i) - v(i));
    f_ext_(i) = -push;
  }
}

void HandPlant::ResetToIntent(double t_s) noexcept {
  intent_->Evaluate(t_s, intent_x_, intent_v_);
  intent_t_s_ = t_s;
  motors_.position_m() = intent_x_;
  motors_.velocity_m_per_s() = intent_v_;
  HandForce(t_s);
}

void HandPlant::Step(const AxisVector& current_A, double t_s, double dt_s) noexcept {
  const double h = dt_s / motors_.substeps();
  for (int s = 0; s < motors_.substeps(); ++s) {
    HandForce(t_s + s * h);
    motors_.Substep(current_A, f_ext_, h);
  }
  HandForce(t_s + dt_s);
}

BallPlant::BallPlant(const std::vector<double>& angles_rad, const MotorParameters& motor,
                     const BallParameters& ball, int substeps)
    : motors_(static_cast<int>(angles_rad.size()), motor, substeps), ball_(ball) {
  const int n = static_cast<int>(angles_rad.size());
  cos_.resize(n);
  sin_.resize(n);
  for (int i = 0; i < n; ++i) {
    cos_(i) = std::cos(angles_rad[i]);
    sin_(i) = std::sin(angles_rad[i]);
  }
  f_ext_.setZero(n);
  indentation_.setZero(n);
}

void BallPlant::Reset(const AxisVector& position_m) noexcept {
  motors_.position_m() = position_m;
  motors_.velocity_m_per_s().setZero(position_m.size());
  cx_ = cy_ = vx_ = vy_ = 0.0;
  ContactForces();
}

void BallPlant::ContactForces() noexcept {
  const AxisVector& x = motors_.position_m();
  const AxisVector& v = motors_.velocity_m_per_s();
  for (int i = 0; i < x.size(); ++i) {
    // Ball surface along ray k moves outward by c.u_k when the centre moves by c.
    const double depth = x(i) - ball_.gap_m + cx_ * cos_(i) + cy_ * sin_(i);
    if (depth <= 0.0) {
      indentation_(i) = 0.0;
      f_ext_(i) = 0.0;
      continue;
    }
    const double depth_rate = v(i) + vx_ * cos_(i) + vy_ * sin_(i);
    // Hertz's exponent 1.5 (the default) as d sqrt(d): a third of pow's time, within an ulp.
    const double power = ball_.contact_exponent == 1.5 ? depth * std::sqrt(depth)
                                                       : std::pow(depth, ball_.contact_exponent);
    const double elastic = ball_.contact_stiffness * power;
    // Hunt-Crossley: damping scales with indentation, and the ball never pulls.
    const double f = elastic * (1.0 + ball_.contact_damping_s_per_m * depth_rate);
    indentation_(i) = depth;
    f_ext_(i) = f > 0.0 ? f : 0.0;
  }
}

void BallPlant::Step(const AxisVector& current_A, double, double dt_s) noexcept {
  const double h = dt_s / motors_.substeps();
  for (int s = 0; s < motors_.substeps(); ++s) {
    ContactForces();
    double fx = -ball_.stand_stiffness_N_per_m * cx_ - ball_.stand_damping_N_s_per_m * vx_;
    double fy = -ball_.stand_stiffness_N_per_m * cy_ - ball_.stand_damping_N_s_per_m * vy_;
    for (int i = 0; i < f_ext_.size(); ++i) {
      fx -= f_ext_(i) * cos_(i);
      fy -= f_ext_(i) * sin_(i);
    }
    vx_ += h * fx / ball_.mass_kg;
    vy_ += h * fy / ball_.mass_kg;
    cx_ += h * vx_;
    cy_ += h * vy_;
    motors_.Substep(current_A, f_ext_, h);
  }
  ContactForces();
}

}  // namespace hapnet::sim
