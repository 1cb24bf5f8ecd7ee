#include "hapnet/control/modal_control.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "hapnet/control/side_controller.hpp"
#include "hapnet/modal/dfs.hpp"

namespace hapnet::control {
namespace {

// The products on the zero-padded matrices (leading dimension kMaxAxes), with P a compile-time
// size so that each output column stays in registers. Eigen's products for dynamic sizes (and
// for fixed ones of this size) went through its blocked kernels, which cost more than the
// arithmetic here: the modal cycle was 2.3 to 4 times the per-axis one. Built for AVX2 and FMA
// as well, chosen at load time where the CPU has them.
// Not under the sanitizers: ThreadSanitizer crashes in the IFUNC resolver, which runs before its
// runtime is up.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && \
    !defined(__SANITIZE_THREAD__) && !defined(__SANITIZE_ADDRESS__)
#define HAPNET_AVX2_CLONES __attribute__((target_clones("default", "arch=x86-64-v3")))
#else
#define HAPNET_AVX2_CLONES
#endif

template <int P>
HAPNET_AVX2_CLONES void MultiplyPadded(const double* t, const double* in, double* out,
                                       int columns) noexcept {
  using Column = Eigen::Matrix<double, P, 1>;
  for (int c = 0; c < columns; ++c) {
    const double* x = in + c * kMaxAxes;
    Column acc = Column::Zero();
    for (int k = 0; k < P; ++k) acc += Eigen::Map<const Column>(t + k * kMaxAxes) * x[k];
    Eigen::Map<Column>(out + c * kMaxAxes) = acc;
  }
}

void Multiply(int padded, const double* t, const double* in, double* out, int columns) noexcept {
  switch (padded) {
    case 4:
      MultiplyPadded<4>(t, in, out, columns);
      break;
    case 8:
      MultiplyPadded<8>(t, in, out, columns);
      break;
    default:
      MultiplyPadded<kMaxAxes>(t, in, out, columns);
  }
}

int PaddedSize(int n) { return n <= 4 ? 4 : (n <= 8 ? 8 : kMaxAxes); }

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
                               double dob_cutoff_rad_s, std::string* key) {
  const auto problem = [key](const char* about, std::string message) {
    if (key) *key = about;
    return message;
  };
  const BilateralGains g = ResolvedGains(s, defaults);
  const std::string role = std::string("role ") + ModeRoleName(s.role);
  for (const auto& [name, scale] :
       {std::pair{"position_scale", s.position_scale}, std::pair{"force_scale", s.force_scale}}) {
    if (!(scale > 0.0 && scale <= 100.0)) {
      return problem(name, "a scale must be in (0, 100], got " + ShortNumber(scale));
    }
  }
  if (!(g.kp_per_s2 >= 0.0 && g.kv_per_s >= 0.0 && g.kf_m_per_s2_N >= 0.0) ||
      !std::isfinite(g.kp_per_s2 + g.kv_per_s + g.kf_m_per_s2_N)) {
    return problem("role", "the gains must be finite and >= 0");
  }
  if (HasPosition(s.role)) {
    if (g.kp_per_s2 == 0.0 || g.kv_per_s == 0.0) {
      return problem(g.kp_per_s2 == 0.0 ? "kp_per_s2" : "kv_per_s",
                     role + " with kp_per_s2 " + ShortNumber(g.kp_per_s2) + " and kv_per_s " +
                         ShortNumber(g.kv_per_s) +
                         ": its position loop needs both gains above zero (with either at zero "
                         "it is not asymptotically stable)");
    }
    if (std::sqrt(g.kp_per_s2) > dob_cutoff_rad_s || g.kv_per_s > dob_cutoff_rad_s) {
      return problem(std::sqrt(g.kp_per_s2) > dob_cutoff_rad_s ? "kp_per_s2" : "kv_per_s",
                     role + ": a position loop of sqrt(kp_per_s2) " +
                         ShortNumber(std::sqrt(g.kp_per_s2)) + " rad/s and kv_per_s " +
                         ShortNumber(g.kv_per_s) + " 1/s is faster than the DOB (" +
                         ShortNumber(dob_cutoff_rad_s) + " rad/s), which cannot render it");
    }
  } else {
    if (std::isfinite(s.kp_per_s2) || std::isfinite(s.kv_per_s)) {
      return problem(std::isfinite(s.kp_per_s2) ? "kp_per_s2" : "kv_per_s",
                     role + " has no position coupling: kp_per_s2 and kv_per_s mean nothing there");
    }
    if (s.position_scale != 1.0) {
      return problem("position_scale",
                     role + " has no position coupling: position_scale means nothing there");
    }
  }
  if (!HasSlaveForce(s.role) && s.force_scale != 1.0) {
    return problem("force_scale", role +
                                      " keeps the slave's force from the master: force_scale "
                                      "means nothing there");
  }
  if (s.role == ModeRole::kForce && g.kf_m_per_s2_N == 0.0) {
    return problem("kf_m_per_s2_N",
                   role + " with kf_m_per_s2_N 0 controls nothing (use role free)");
  }
  return "";
}

std::string DescribeModalControl(const ModalControlConfig& config, const BilateralGains& defaults,
                                 int axes) {
  if (!config.enabled) return "per axis";
  std::string out = "modal space:";
  const char* sep = " ";
  for (int j = 0; j < std::min(axes, kMaxAxes); ++j) {
    if (!config.named[static_cast<std::size_t>(j)]) continue;
    const ModeSetting& s = config.modes[static_cast<std::size_t>(j)];
    const BilateralGains g = ResolvedGains(s, defaults);
    out += sep + modal::ModeName(j) + " " + ModeRoleName(s.role);
    if (HasPosition(s.role))
      out += " kp " + ShortNumber(g.kp_per_s2) + " kv " + ShortNumber(g.kv_per_s);
    out += " kf " + ShortNumber(g.kf_m_per_s2_N);
    if (s.position_scale != 1.0) out += " position_scale " + ShortNumber(s.position_scale);
    if (s.force_scale != 1.0) out += " force_scale " + ShortNumber(s.force_scale);
    sep = "; ";
  }
  return out;
}

ModalLaw::ModalLaw(std::span<const double> angles_rad, const ModalControlConfig& config,
                   const BilateralGains& defaults, double dob_cutoff_rad_s)
    : active_(config.enabled), n_(static_cast<int>(angles_rad.size())) {
  if (!active_) return;
  const modal::DfsTransform dfs(angles_rad);
  padded_ = PaddedSize(n_);
  t_padded_.setZero();
  t_inv_padded_.setZero();
  t_padded_.topLeftCorner(n_, n_) = dfs.matrix();
  t_inv_padded_.topLeftCorner(n_, n_) = dfs.inverse_matrix();
  padded_in_.setZero();
  padded_out_.setZero();
  const int n = n_;
  for (AxisVector* v : {&kp_, &kv_, &kf_, &alpha_, &beta_, &p_, &dm_, &ds_, &master_u_, &master_s_,
                        &slave_u_, &slave_s_, &modal_, &delta_}) {
    v->setZero(n);
  }
  in_.setZero();
  modes_.setZero();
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
  const int n = n_;
  in_.col(0).head(n) = m.position_m;
  in_.col(1).head(n) = s.position_m;
  in_.col(2).head(n) = m.velocity_m_per_s;
  in_.col(3).head(n) = s.velocity_m_per_s;
  in_.col(4).head(n) = m.force_N;
  in_.col(5).head(n) = s.force_N;
  Multiply(padded_, t_padded_.data(), in_.data(), modes_.data(), 6);
  const auto xm = modes_.col(0).head(n).array(), xs = modes_.col(1).head(n).array();
  const auto vm = modes_.col(2).head(n).array(), vs = modes_.col(3).head(n).array();
  const auto fm = modes_.col(4).head(n).array(), fs = modes_.col(5).head(n).array();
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
  Transform(t_inv_padded_, modal_, a);
}

void ModalLaw::MediateMaster(const AxisVector& model_force_N, double weight,
                             AxisVector& law) noexcept {
  // The models stand in for the slave's force: x''_m = -Kf (F_m + beta F_model) / 2 in the
  // modes that take the slave's force, blended with the law by the hand-over weight.
  Transform(t_padded_, model_force_N, delta_);
  delta_.array() = master_s_.array() *
                   (-0.5 * kf_.array() *
                        (weight * modes_.col(4).head(n_).array() + beta_.array() * delta_.array()) -
                    weight * modal_.array());
  Transform(t_inv_padded_, delta_, delta_);
  law += delta_;
}

void ModalLaw::MediateSlave(double weight, double coupling, AxisVector& law) noexcept {
  const auto al = alpha_.array();
  delta_.array() =
      p_.array() *
      (weight * coupling *
           (kp_.array() * (al * modes_.col(0).head(n_).array() - modes_.col(1).head(n_).array()) +
            kv_.array() * (al * modes_.col(2).head(n_).array() - modes_.col(3).head(n_).array())) -
       weight * modal_.array());
  Transform(t_inv_padded_, delta_, delta_);
  law += delta_;
}

void ModalLaw::Transform(const Square& m, const AxisVector& v, AxisVector& out) noexcept {
  padded_in_.head(n_) = v;
  Multiply(padded_, m.data(), padded_in_.data(), padded_out_.data(), 1);
  out = padded_out_.head(n_);
}

}  // namespace hapnet::control
