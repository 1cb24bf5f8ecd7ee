#pragma once
/// @file
/// Acceleration-based bilateral control through the second-order Hadamard projection,
/// Section 2 of Shimono, Hatta and Motoi (2013), eq. (1)-(6), with the signs derived in
/// docs/control.md (eq. (4)-(5) as printed would be unstable with reaction forces).
///
/// Convention: x is the actuator position (positive inward, towards the grasped object), f the
/// reaction force of M x'' = Kt I - f: the force the environment (operator's hand or object)
/// exerts against positive motion. An operator pushing the master inward gives f_m < 0; an object
/// squeezed by the slave gives f_s > 0. Goals: x_m - x_s -> 0 and f_m + f_s -> 0, eq. (1)-(2);
/// the modes x_dif = x_m - x_s and f_com = f_m + f_s are the Hadamard projection of eq. (3).
///
///   x''_dif_ref = -Kp (x_m - x_s) - Kv (v_m - v_s)     position control, differential mode (4)
///   x''_com_ref = -Kf (f_m + f_s)                      force control, common mode (5)
///   x''_m_ref = (x''_com_ref + x''_dif_ref) / 2        inverse Hadamard projection (6)
///   x''_s_ref = (x''_com_ref - x''_dif_ref) / 2

#include <string>

namespace hapnet::control {

/// Which side of the bilateral pair.
enum class Side { kMaster, kSlave };

/// "master" or "slave". No equation of the paper. Never throws.
const char* SideName(Side side) noexcept;

/// @p value as a user would write it in a config ("%g": 0.3, not 0.300000), for messages.
std::string ShortNumber(double value);

/// One axis of one side as exchanged with the peer.
struct AxisSample {
  double position_m = 0.0;        ///< Unit: [m].
  double velocity_m_per_s = 0.0;  ///< Unit: [m/s].
  double force_N = 0.0;           ///< RFOB reaction-force estimate, f of eq. (2). Unit: [N].
};

/// Controller gains of Table 1, used in eq. (4)-(5).
struct BilateralGains {
  double kp_per_s2 = 1e4;      ///< Position gain Kp of eq. (4). Unit: [1/s^2].
  double kv_per_s = 200.0;     ///< Velocity gain Kv of eq. (4). Unit: [1/s].
  double kf_m_per_s2_N = 1.0;  ///< Force gain Kf of eq. (5). Unit: [(m/s^2)/N].
};

/// Modal acceleration references of one axis, the outputs of eq. (4)-(5).
struct ModalAcceleration {
  double common_m_per_s2 = 0.0;        ///< x''_com_ref of eq. (5). Unit: [m/s^2].
  double differential_m_per_s2 = 0.0;  ///< x''_dif_ref of eq. (4). Unit: [m/s^2].
};

/// The modal references for one axis. Implements eq. (3)-(5) of Shimono, Hatta and Motoi
/// (2013), with the signs of docs/control.md. Samples in [m], [m/s], [N]; @return in [m/s^2].
/// @p coupling (dimensionless, in [0, 1]) scales the position error; 1 is full bilateral
/// coupling (SideAccelerationReference also scales the peer's force). Never throws.
inline ModalAcceleration BilateralModalReference(const AxisSample& master, const AxisSample& slave,
                                                 const BilateralGains& gains,
                                                 double coupling = 1.0) noexcept {
  ModalAcceleration out;
  out.differential_m_per_s2 =
      -coupling * (gains.kp_per_s2 * (master.position_m - slave.position_m) +
                   gains.kv_per_s * (master.velocity_m_per_s - slave.velocity_m_per_s));
  out.common_m_per_s2 = -gains.kf_m_per_s2_N * (master.force_N + slave.force_N);
  return out;
}

/// Acceleration reference of @p side for one axis, from its own sample and the peer's.
/// Implements eq. (3)-(6) of Shimono, Hatta and Motoi (2013) (the row of eq. (6) for @p side),
/// with the signs of docs/control.md. Samples in [m], [m/s], [N]; @return in [m/s^2].
/// @p coupling (dimensionless, in [0, 1]) scales everything that depends on the peer (the
/// position error and the peer's force); 0 leaves the side following only its own force.
/// Never throws.
inline double SideAccelerationReference(Side side, const AxisSample& local, const AxisSample& peer,
                                        const BilateralGains& gains,
                                        double coupling = 1.0) noexcept {
  AxisSample scaled_peer = peer;
  scaled_peer.force_N = coupling * peer.force_N;
  if (side == Side::kMaster) {
    const ModalAcceleration a = BilateralModalReference(local, scaled_peer, gains, coupling);
    return 0.5 * (a.common_m_per_s2 + a.differential_m_per_s2);
  }
  const ModalAcceleration a = BilateralModalReference(scaled_peer, local, gains, coupling);
  return 0.5 * (a.common_m_per_s2 - a.differential_m_per_s2);
}

}  // namespace hapnet::control
