#include "hapnet/control/modal_control.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "hapnet/control/side_controller.hpp"
#include "hapnet/modal/dfs.hpp"

namespace hapnet::control {
namespace {

std::string Text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

double Or(double value, double fallback) { return std::isfinite(value) ? value : fallback; }

bool HasPosition(ModeRole r) { return r == ModeRole::kBilateral || r == ModeRole::kPosition; }
bool HasSlaveForce(ModeRole r) { return r == ModeRole::kBilateral || r == ModeRole::kForce; }

}  // namespace

const char* ModeRoleName(ModeRole role) noexcept {
  switch (role) {
    case ModeRole::kBilateral:
      return "bilateral";
    case ModeRole::kPosition:
      return "position";
    case ModeRole::kForce:
      return "force";
    case ModeRole::kFree:
      return "free";
  }
  return "?";
}

BilateralGains ResolvedGains(const ModeSetting& s, const BilateralGains& d) noexcept {
  return {Or(s.kp_per_s2, d.kp_per_s2), Or(s.kv_per_s, d.kv_per_s),
          Or(s.kf_m_per_s2_N, d.kf_m_per_s2_N)};
}

std::string ModeSettingProblem(const ModeSetting& s, const BilateralGains& defaults,
                               double dob_cutoff_rad_s) {
  const BilateralGains g = ResolvedGains(s, defaults);
  const std::string role = std::string("role ") + ModeRoleName(s.role);
  for (const double scale : {s.position_scale, s.force_scale}) {
    if (!(scale > 0.0 && scale <= 100.0)) {
      return "a scale must be in (0, 100], got " + Text(scale);
    }
  }
  if (!(g.kp_per_s2 >= 0.0 && g.kv_per_s >= 0.0 && g.kf_m_per_s2_N >= 0.0) ||
      !std::isfinite(g.kp_per_s2 + g.kv_per_s + g.kf_m_per_s2_N)) {
    return "the gains must be finite and >= 0";
  }
  if (HasPosition(s.role)) {
    if (g.kp_per_s2 == 0.0 || g.kv_per_s == 0.0) {
      return role + " with kp_per_s2 " + Text(g.kp_per_s2) + " and kv_per_s " +
             Text(g.kv_per_s) +
             ": its position loop needs both gains above zero (with either at zero it is not "
             "asymptotically stable)";
    }
    if (std::sqrt(g.kp_per_s2) > dob_cutoff_rad_s || g.kv_per_s > dob_cutoff_rad_s) {
      return role + ": a position loop of sqrt(kp_per_s2) " + Text(std::sqrt(g.kp_per_s2)) +
             " rad/s and kv_per_s " + Text(g.kv_per_s) + " 1/s is faster than the DOB (" +
             Text(dob_cutoff_rad_s) + " rad/s), which cannot render it";
    }
  } else {
    if (std::isfinite(s.kp_per_s2) || std::isfinite(s.kv_per_s)) {
      return role + " has no position coupling: kp_per_s2 and kv_per_s mean nothing there";
    }
    if (s.position_scale != 1.0) {
      return role + " has no position coupling: position_scale means nothing there";
    }
  }
  if (!HasSlaveForce(s.role) && s.force_scale != 1.0) {
    return role + " keeps the slave's force from the master: force_scale means nothing there";
  }
  if (s.role == ModeRole::kForce && g.kf_m_per_s2_N == 0.0) {
    return role + " with kf_m_per_s2_N 0 controls nothing (use role free)";
  }
  return "";
}

ModalLaw::ModalLaw(std::span<const double> angles_rad, const ModalControlConfig& config,
                   const BilateralGains& defaults, double dob_cutoff_rad_s)
    : active_(config.enabled), n_(static_cast<int>(angles_rad.size())) {
  if (!active_) return;
  const modal::DfsTransform dfs(angles_rad);
  t_ = dfs.matrix();
  t_inv_ = dfs.inverse_matrix();
  const int n = n_;
  for (AxisVector* v : {&kp_, &kv_, &kf_, &alpha_, &beta_, &p_, &dm_, &ds_, &master_u_,
                        &master_s_, &slave_u_, &slave_s_, &modal_, &delta_}) {
    v->setZero(n);
  }
  in_.setZero(n, 6);
  modes_.setZero(n, 6);
  for (int j = 0; j < n; ++j) {
    const ModeSetting& s = config.modes[static_cast<std::size_t>(j)];
    if (const std::string why = ModeSettingProblem(s, defaults, dob_cutoff_rad_s); !why.empty()) {
      throw std::invalid_argument("control.modal_space." + modal::ModeName(j) + ": " + why);
    }
    const BilateralGains g = ResolvedGains(s, defaults);
    kp_(j) = g.kp_per_s2;
    kv_(j) = g.kv_per_s;
    kf_(j) = g.kf_m_per_s2_N;
    alpha_(j) = s.position_scale;
    beta_(j) = s.force_scale;
    p_(j) = HasPosition(s.role) ? 1.0 : 0.0;
    // Master: its own force always; the slave's where the role takes it.
    master_u_(j) = 1.0;
    master_s_(j) = HasSlaveForce(s.role) ? 1.0 : 0.0;
    // Slave: the master's force unless the mode is free; its own where the role takes it, or
    // alone in a free mode.
    slave_u_(j) = s.role == ModeRole::kFree ? 0.0 : 1.0;
    slave_s_(j) = (HasSlaveForce(s.role) || s.role == ModeRole::kFree) ? 1.0 : 0.0;
    dm_(j) = s.role == ModeRole::kBilateral ? 0.5 / s.position_scale : 0.0;
    ds_(j) = s.role == ModeRole::kBilateral ? -0.5 : (s.role == ModeRole::kPosition ? -1.0 : 0.0);
  }
}

void ModalLaw::Acceleration(Side side, const SideState& local, const SideState& peer,
                            double coupling, AxisVector& a) noexcept {
  const bool master = side == Side::kMaster;
  const SideState& m = master ? local : peer;
  const SideState& s = master ? peer : local;
  in_.col(0) = m.position_m;
  in_.col(1) = s.position_m;
  in_.col(2) = m.velocity_m_per_s;
  in_.col(3) = s.velocity_m_per_s;
  in_.col(4) = m.force_N;
  in_.col(5) = s.force_N;
  modes_.noalias() = t_ * in_;
  const auto xm = modes_.col(0).array(), xs = modes_.col(1).array();
  const auto vm = modes_.col(2).array(), vs = modes_.col(3).array();
  const auto fm = modes_.col(4).array(), fs = modes_.col(5).array();
  const auto al = alpha_.array();
  // D: the differential mode's reference, eq. (4), on the scaled error.
  delta_.array() =
      -coupling * p_.array() * (kp_.array() * (al * xm - xs) + kv_.array() * (al * vm - vs));
  if (master) {
    modal_.array() =
        -0.5 * kf_.array() *
            (master_u_.array() * fm + coupling * master_s_.array() * beta_.array() * fs) +
        dm_.array() * delta_.array();
  } else {
    modal_.array() =
        -0.5 * al * kf_.array() *
            (coupling * slave_u_.array() * fm + slave_s_.array() * beta_.array() * fs) +
        ds_.array() * delta_.array();
  }
  a.noalias() = t_inv_ * modal_;
}

void ModalLaw::MediateMaster(const AxisVector& model_force_N, double weight,
                             AxisVector& law) noexcept {
  // The models stand in for the slave's force: x''_m = -Kf (F_m + beta F_model) / 2 in the
  // modes that take the slave's force, blended with the law by the hand-over weight.
  delta_.noalias() = t_ * model_force_N;
  delta_.array() = master_s_.array() *
                   (-0.5 * kf_.array() * (weight * modes_.col(4).array() +
                                          beta_.array() * delta_.array()) -
                    weight * modal_.array());
  law.noalias() += t_inv_ * delta_;
}

void ModalLaw::MediateSlave(double weight, double coupling, AxisVector& law) noexcept {
  const auto al = alpha_.array();
  delta_.array() =
      p_.array() *
      (weight * coupling *
           (kp_.array() * (al * modes_.col(0).array() - modes_.col(1).array()) +
            kv_.array() * (al * modes_.col(2).array() - modes_.col(3).array())) -
       weight * modal_.array());
  law.noalias() += t_inv_ * delta_;
}

}  // namespace hapnet::control
