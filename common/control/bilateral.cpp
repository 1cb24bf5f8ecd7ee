#include "hapnet/control/bilateral.hpp"

namespace hapnet::control {

const char* SideName(Side side) noexcept { return side == Side::kMaster ? "master" : "slave"; }

ModalAcceleration BilateralModalReference(const AxisSample& master, const AxisSample& slave,
                                          const BilateralGains& gains, double coupling) noexcept {
  ModalAcceleration out;
  out.differential_m_per_s2 =
      -coupling * (gains.kp_per_s2 * (master.position_m - slave.position_m) +
                   gains.kv_per_s * (master.velocity_m_per_s - slave.velocity_m_per_s));
  out.common_m_per_s2 = -gains.kf_m_per_s2_N * (master.force_N + slave.force_N);
  return out;
}

double SideAccelerationReference(Side side, const AxisSample& local, const AxisSample& peer,
                                 const BilateralGains& gains, double coupling) noexcept {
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
