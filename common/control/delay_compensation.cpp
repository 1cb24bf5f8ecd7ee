#include "hapnet/control/delay_compensation.hpp"

#include <algorithm>
#include <cmath>

namespace hapnet::control {

const char* DelayCompensationName(DelayCompensation m) noexcept {
  switch (m) {
    case DelayCompensation::kNone:
      return "none";
    case DelayCompensation::kTdpa:
      return "tdpa";
    case DelayCompensation::kMmt:
      return "mmt";
  }
  return "?";
}

PassivityController::PassivityController(int axes, double period_s, bool pooled) noexcept
    : axes_(axes), dt_(period_s), pooled_(pooled) {
  in_.setZero(axes);
  Reset(AxisVector::Zero(axes));
}

void PassivityController::Reset(const AxisVector& peer_energy_in_J) noexcept {
  // The own input energy stays cumulative: the peer keeps its baseline of it.
  out_.setZero(axes_);
  margin_.setZero(axes_);
  force_.setZero(axes_);
  peer_base_ = peer_energy_in_J.size() == axes_ ? peer_energy_in_J : AxisVector::Zero(axes_);
}

const AxisVector& PassivityController::Step(const AxisVector& force_N,
                                            const AxisVector& velocity_m_per_s,
                                            const AxisVector& peer_energy_in_J) noexcept {
  force_ = force_N;
  if (pooled_) return PooledStep(force_N, velocity_m_per_s, peer_energy_in_J);
  for (int i = 0; i < axes_; ++i) {
    const double peer_in = peer_energy_in_J.size() == axes_ ? peer_energy_in_J(i) : 0.0;
    // A peer that restarted counts from zero again.
    if (peer_in < peer_base_(i)) peer_base_(i) = 0.0;
    const double v = velocity_m_per_s(i);
    const double work = force_N(i) * v * dt_;  // > 0: the channel releases energy here
    if (work <= 0.0) {
      in_(i) -= work;
    } else {
      const double budget = std::max(0.0, (peer_in - peer_base_(i)) - out_(i));
      if (work > budget) {
        // The passivity controller: a damper in series, alpha = (work - budget) / (v^2 dt),
        // so that exactly the budget leaves. Written as the scaling it amounts to,
        // F' = F budget / work, which stays finite and no larger than F as v goes to 0.
        force_(i) = force_N(i) * (budget / work);
        dissipated_ += work - budget;
        out_(i) += budget;
      } else {
        out_(i) += work;
      }
    }
    margin_(i) = (peer_in - peer_base_(i)) - out_(i);
  }
  return force_;
}

const AxisVector& PassivityController::PooledStep(const AxisVector& force_N,
                                                  const AxisVector& velocity_m_per_s,
                                                  const AxisVector& peer_energy_in_J) noexcept {
  const bool have_peer = peer_energy_in_J.size() == axes_;
  double peer_total = 0.0, out_total = 0.0, release = 0.0;
  for (int i = 0; i < axes_; ++i) {
    const double peer_in = have_peer ? peer_energy_in_J(i) : 0.0;
    if (peer_in < peer_base_(i)) peer_base_(i) = 0.0;
    peer_total += peer_in - peer_base_(i);
    out_total += out_(i);
    const double work = force_N(i) * velocity_m_per_s(i) * dt_;
    if (work <= 0.0) {
      in_(i) -= work;
    } else {
      release += work;
    }
  }
  const double budget = std::max(0.0, peer_total - out_total);
  // Every releasing axis is scaled alike, so that exactly the budget leaves in all.
  const double scale = release > budget ? budget / release : 1.0;
  if (release > budget) dissipated_ += release - budget;
  for (int i = 0; i < axes_; ++i) {
    const double work = force_N(i) * velocity_m_per_s(i) * dt_;
    if (work > 0.0) {
      force_(i) = force_N(i) * scale;
      out_(i) += work * scale;
    }
  }
  margin_.setConstant(axes_, peer_total - out_total - release * scale);
  return force_;
}

}  // namespace hapnet::control
