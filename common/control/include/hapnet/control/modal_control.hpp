#pragma once
/// @file
/// Bilateral control in the paper's modal space (docs/control.md, "Control in the modal space"):
/// the law of eq. (3)-(6) of Shimono, Hatta and Motoi (2013) applied per DFS mode, X = T x and
/// F = T f (eq. (9)-(10)), with gains, master-to-slave scales and a role per mode, and the modal
/// acceleration references taken back to the actuators through T^-1 (eq. (13)-(14)). With every
/// mode at the per-axis gains, unscaled and bilateral, it equals the per-axis law to rounding.
///
/// Per mode j, with position scale alpha (the slave follows alpha X_m) and force scale beta (the
/// master feels beta F_s), both sides compute
///   D_j = -c p_j (Kp_j (alpha X_m - X_s) + Kv_j (alpha V_m - V_s))       differential, eq. (4)
///   C_j = -Kf_j (u_j F_m + s_j beta F_s)  (the peer's force times c)    common, eq. (5)
/// and the acceleration reference of the mode, eq. (6) generalised so that
/// alpha x''_m - x''_s = D_j and the common mode moves both sides alike:
///   master  A_m = C_j / 2 + d_m D_j       slave  A_s = alpha C_j / 2 + d_s D_j
/// The role sets p (position coupling), u and s (which forces enter C) and the shares d_m, d_s:
///   bilateral  p = u = s = 1, d_m = 1 / (2 alpha), d_s = -1/2   (the paper's law at alpha = 1)
///   position   p = u = 1, s = 0, d_m = 0, d_s = -1: the slave follows, the master feels nothing
///              of the slave in this mode (its own common-mode force servo only)
///   force      p = 0, u = s = 1: force control only, no position coupling
///   free       p = 0; each side its own force servo only (u = 1 on the master, s = 1 on the
///              slave): the mode is not coupled
/// c is the coupling weight of the soft ramp-in (1 coupled). No allocation, no exceptions after
/// construction.

#include <array>
#include <cstdint>
#include <limits>
#include <span>
#include <string>

#include "hapnet/control/bilateral.hpp"
#include "hapnet/modal/types.hpp"

namespace hapnet::control {

struct SideState;

/// What a mode's coupling does (`control.modal_space.<mode>.role`).
enum class ModeRole : std::uint8_t {
  kBilateral = 0,  ///< Position in the differential mode and force in the common mode.
  kPosition = 1,   ///< The slave follows the master's position; no slave force at the master.
  kForce = 2,      ///< Force control only: the common mode, no position coupling.
  kFree = 3,       ///< Not coupled: each side renders only its own force servo.
};

/// "bilateral", "position", "force", "free"; "?" otherwise. Never throws.
const char* ModeRoleName(ModeRole role) noexcept;

/// A mode gain that is not set: the mode takes the per-axis gain.
inline constexpr double kModeGainUnset = std::numeric_limits<double>::quiet_NaN();

/// The setting of one mode. A gain that is not finite (the default, kModeGainUnset) takes the
/// per-axis gain of the controller (`kp_per_s2`, `kv_per_s`, `kf_m_per_s2_N`).
struct ModeSetting {
  ModeRole role = ModeRole::kBilateral;   ///< The mode's coupling.
  double kp_per_s2 = kModeGainUnset;      ///< Kp of eq. (4) for this mode. Unit: [1/s^2].
  double kv_per_s = kModeGainUnset;       ///< Kv of eq. (4). Unit: [1/s].
  double kf_m_per_s2_N = kModeGainUnset;  ///< Kf of eq. (5). Unit: [(m/s^2)/N].
  /// alpha: the slave's mode follows alpha times the master's (0.5: the slave moves half as
  /// far). Dimensionless, > 0.
  double position_scale = 1.0;
  /// beta: the master feels beta times the slave's mode force. Dimensionless, > 0.
  double force_scale = 1.0;
};

/// `control.modal_space`: off (every mode the per-axis law) unless a mode is named.
struct ModalControlConfig {
  bool enabled = false;  ///< Whether the law runs in the modal space.
  /// Per mode in the paper's order (a0, a1, b1, a2, ...); only the first N are used.
  std::array<ModeSetting, kMaxAxes> modes{};
  /// Whether mode i was named in the configuration (the others keep the defaults).
  std::array<bool, kMaxAxes> named{};
};

/// The per-mode gains of @p s, with the unset ones taken from @p defaults. Never throws.
BilateralGains ResolvedGains(const ModeSetting& s, const BilateralGains& defaults) noexcept;

/// Why mode setting @p s (mode @p name, per-axis defaults @p defaults, DOB cut-off
/// @p dob_cutoff_rad_s [rad/s]) is unstable or meaningless, or "" when it is neither:
/// a role `position` or `bilateral` with a zero Kp or Kv (the mode's position loop would not be
/// asymptotically stable) or a position loop faster than the DOB (sqrt(Kp) or Kv above the
/// cut-off); a role `force` with a zero Kf; a force scale on a role without the slave's force
/// (`position`, `free`); a position scale or position gain on a role without position coupling
/// (`force`, `free`); a scale outside (0, 100]. With a problem, @p key (if given) gets the
/// setting's key it is about (`kp_per_s2`, `force_scale`, ...; `role` where it is the role's).
std::string ModeSettingProblem(const ModeSetting& s, const BilateralGains& defaults,
                               double dob_cutoff_rad_s, std::string* key = nullptr);

/// A one-line description of the law for @p axes modes with per-axis gains @p defaults:
/// "per axis", or "modal space: " and each named mode with its role, resolved gains and scales
/// ("a0 bilateral kp 2500 kv 100 kf 2", "a1 ... position_scale 0.5"). For statistics and logs.
std::string DescribeModalControl(const ModalControlConfig& config, const BilateralGains& defaults,
                                 int axes);

/// The modal law of one side for N actuators at given angles.
class ModalLaw {
 public:
  /// An inactive law (Active() false).
  ModalLaw() = default;
  /// The law for the actuator angles @p angles_rad ([rad], N of them, a layout DfsTransform
  /// accepts), the settings @p config and the per-axis gains @p defaults.
  /// @throws std::invalid_argument on a bad layout, or a mode setting with a problem
  ///   (ModeSettingProblem), naming the mode.
  ModalLaw(std::span<const double> angles_rad, const ModalControlConfig& config,
           const BilateralGains& defaults, double dob_cutoff_rad_s);

  /// Whether the law runs in the modal space (config.enabled).
  bool Active() const noexcept { return active_; }
  /// Number of actuators (modes) N.
  int size() const noexcept { return n_; }

  /// The acceleration reference of every actuator of @p side ([m/s^2]) from its own state
  /// @p local and the peer's @p peer ([m], [m/s], [N]), at coupling weight @p coupling
  /// (dimensionless, in [0, 1]). The mode's references are kept (modal_reference()).
  /// Implements eq. (3)-(6) of Shimono, Hatta and Motoi (2013) per mode of eq. (9)-(10), back
  /// through eq. (13)-(14). Never throws.
  void Acceleration(Side side, const SideState& local, const SideState& peer, double coupling,
                    AxisVector& acceleration_m_per_s2) noexcept;

  /// Model mediation, master: the change to the law's acceleration @p law ([m/s^2], in place)
  /// that renders the models' forces @p model_force_N ([N], already weighted by the hand-over
  /// and the coupling) in place of the slave's force, in the modes whose role takes the slave's
  /// force; @p weight is the hand-over weight (dimensionless). Uses the last Acceleration().
  /// Never throws.
  void MediateMaster(const AxisVector& model_force_N, double weight, AxisVector& law) noexcept;
  /// Model mediation, slave: the change to @p law ([m/s^2], in place) that puts the slave's own
  /// servo on the master's delayed position (per mode, alpha X_m - X_s, the states of the last
  /// Acceleration()) in the modes with position coupling, at hand-over weight @p weight and
  /// coupling @p coupling (dimensionless). Never throws.
  void MediateSlave(double weight, double coupling, AxisVector& law) noexcept;

  /// The modal acceleration references of the last Acceleration(). Unit: [m/s^2].
  const AxisVector& modal_reference() const noexcept { return modal_; }

 private:
  using Square = Eigen::Matrix<double, kMaxAxes, kMaxAxes>;
  using Columns = Eigen::Matrix<double, kMaxAxes, 6>;
  using Padded = Eigen::Matrix<double, kMaxAxes, 1>;
  // out.head(n) = m * v.head(n), with m and v zero beyond n.
  void Transform(const Square& m, const AxisVector& v, AxisVector& out) noexcept;

  bool active_ = false;
  int n_ = 0;
  int padded_ = 4;  // n rounded up to 4, 8 or 16: the size of the fixed-size products
  Square t_padded_, t_inv_padded_;  // T_N and T_N^-1, zero beyond n
  // Per mode: gains, scales and the role's factors (see the file comment).
  AxisVector kp_, kv_, kf_, alpha_, beta_, p_, dm_, ds_;
  AxisVector master_u_, master_s_, slave_u_, slave_s_;  // u and s as each side uses them
  // Columns x_m, x_s, v_m, v_s, f_m, f_s in the actuators, then in the modes (zero beyond n).
  Columns in_, modes_;
  Padded padded_in_, padded_out_;
  AxisVector modal_, delta_;
};

}  // namespace hapnet::control
