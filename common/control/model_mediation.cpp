#include "hapnet/control/model_mediation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hapnet::control {
namespace {

void Require(bool ok, const char* name, double v, const char* what) {
  if (!ok) {
    throw std::invalid_argument(std::string("mmt.") + name + " must be " + what + ", got " +
                                std::to_string(v));
  }
}

}  // namespace

double ContactModelForce(const ContactModel& m, double x_m) noexcept {
  const double f = m.force_N + m.stiffness_N_per_m * (x_m - m.position_m);
  return std::isfinite(f) && f > 0.0 ? f : 0.0;
}

void ValidateModelMediationConfig(const ModelMediationConfig& c) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  Require(positive(c.contact_force_N), "contact_force_N", c.contact_force_N, "> 0");
  Require(std::isfinite(c.release_force_N) && c.release_force_N >= 0.0 &&
              c.release_force_N < c.contact_force_N,
          "release_force_N", c.release_force_N, ">= 0 and below contact_force_N");
  Require(positive(c.forgetting_s), "forgetting_s", c.forgetting_s, "> 0");
  Require(positive(c.max_stiffness_N_per_m), "max_stiffness_N_per_m", c.max_stiffness_N_per_m,
          "> 0");
  Require(std::isfinite(c.forget_distance_m) && c.forget_distance_m >= 0.0, "forget_distance_m",
          c.forget_distance_m, ">= 0");
  Require(std::isfinite(c.engage_delay_s) && c.engage_delay_s >= 0.0, "engage_delay_s",
          c.engage_delay_s, ">= 0");
  Require(positive(c.handover_s), "handover_s", c.handover_s, "> 0");
  Require(std::isfinite(c.damping_N_s_per_m) && c.damping_N_s_per_m >= 0.0, "damping_N_s_per_m",
          c.damping_N_s_per_m, ">= 0");
  Require(std::isfinite(c.initial_energy_J) && c.initial_energy_J >= 0.0, "initial_energy_J",
          c.initial_energy_J, ">= 0");
}

ContactEstimator::ContactEstimator(const ModelMediationConfig& config, double period_s) noexcept
    : config_(config),
      lambda_(std::exp(-period_s / config.forgetting_s)),
      centre_a_(1.0 - std::exp(-period_s / config.forgetting_s)) {}

void ContactEstimator::Reset() noexcept {
  in_contact_ = remembered_ = false;
  x_ref_ = k_ = b_ = p00_ = p01_ = p11_ = 0.0;
  model_ = ContactModel{};
}

const ContactModel& ContactEstimator::Update(double x, double f) noexcept {
  if (!std::isfinite(x) || !std::isfinite(f)) {
    Reset();
    return model_;
  }
  if (!in_contact_) {
    if (f <= config_.contact_force_N) {
      if (remembered_ && x > model_.position_m + config_.forget_distance_m) Reset();
      return model_;
    }
    // A new contact keeps the stiffness of the remembered surface, if any, as its first guess.
    in_contact_ = true;
    if (!remembered_) k_ = 0.0;
    remembered_ = false;
    x_ref_ = x;
    b_ = f;
    p00_ = kMaxCovarianceK;
    p01_ = 0.0;
    p11_ = kMaxCovarianceB;
  }
  // Re-centre the regressor on the low-passed position: theta' = A theta, P' = A P A^T with
  // A = [1 0; d 1].
  const double d = centre_a_ * (x - x_ref_);
  x_ref_ += d;
  b_ += k_ * d;
  p11_ += 2.0 * d * p01_ + d * d * p00_;
  p01_ += d * p00_;

  const double phi0 = x - x_ref_;
  const double e = f - (k_ * phi0 + b_);
  const double q0 = p00_ * phi0 + p01_, q1 = p01_ * phi0 + p11_;
  const double den = lambda_ + phi0 * q0 + q1;
  const double g0 = q0 / den, g1 = q1 / den;
  k_ += g0 * e;
  b_ += g1 * e;
  p00_ = std::min((p00_ - g0 * q0) / lambda_, kMaxCovarianceK);
  p11_ = std::min((p11_ - g1 * q1) / lambda_, kMaxCovarianceB);
  const double cross = 0.999 * std::sqrt(std::max(0.0, p00_ * p11_));
  p01_ = std::clamp((p01_ - g0 * q1) / lambda_, -cross, cross);
  if (!(std::isfinite(k_) && std::isfinite(b_) && std::isfinite(p00_) && p00_ >= 0.0 &&
        p11_ >= 0.0)) {
    k_ = 0.0;
    b_ = f;
    p00_ = kMaxCovarianceK;
    p01_ = 0.0;
    p11_ = kMaxCovarianceB;
  }
  k_ = std::clamp(k_, 0.0, config_.max_stiffness_N_per_m);

  const double fit = std::max(0.0, k_ * phi0 + b_);
  if (f < config_.release_force_N) {
    in_contact_ = false;
    if (k_ >= kMinMemoryStiffness_N_per_m) {
      // The surface stays where the fit meets zero force: the next grasp is felt there at once.
      remembered_ = true;
      model_ = ContactModel{x - fit / k_, 0.0, k_};
    } else {
      model_ = ContactModel{};
    }
    return model_;
  }
  model_ = ContactModel{x, fit, k_};
  return model_;
}

ModelRenderer::ModelRenderer(int axes, double period_s, double damping_N_s_per_m,
                             double initial_energy_J) noexcept
    : axes_(axes),
      dt_(period_s),
      damping_N_s_per_m_(damping_N_s_per_m),
      initial_energy_J_(initial_energy_J) {
  Reset();
}

void ModelRenderer::Reset() noexcept {
  raw_.setZero(axes_);
  force_.setZero(axes_);
  energy_ = initial_energy_J_;
}

const AxisVector& ModelRenderer::Step(const ContactModel* model, const AxisVector& position_m,
                                      const AxisVector& velocity_m_per_s, double scale) noexcept {
  scale = std::isfinite(scale) ? std::clamp(scale, 0.0, 1.0) : 0.0;
  for (int i = 0; i < axes_; ++i) {
    const double spring = ContactModelForce(model[i], position_m(i));
    // In contact the model is a spring and a damper: the damper's work is what lets the account
    // recover from what model updates took out of it. A finger cannot pull: no net pull.
    const double damped =
        spring > 0.0 ? std::max(0.0, spring + damping_N_s_per_m_ * velocity_m_per_s(i)) : 0.0;
    raw_(i) = scale * damped;
  }
  force_ = raw_;
  // Reaction force convention: f . v > 0 is the operator's work on the model. One account for
  // all axes: a grasped object passes energy from finger to finger, and so may the model.
  const double work = force_.dot(velocity_m_per_s) * dt_;
  if (!std::isfinite(work)) {
    force_.setZero(axes_);
  } else if (energy_ + work < 0.0) {
    // The passivity controller: the models would give back more than the operator put in (and
    // the initial storage): scale the forces so that exactly what is left leaves (the TDPA
    // controller's form, finite as v -> 0).
    dissipated_ += -work - energy_;
    force_ *= energy_ / -work;
    energy_ = 0.0;
  } else {
    energy_ += work;
  }
  return force_;
}

}  // namespace hapnet::control
