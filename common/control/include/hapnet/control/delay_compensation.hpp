#pragma once
/// @file
/// Time-delay compensation inside the one bilateral cycle (docs/control.md, "Delay
/// compensation"): the time-domain passivity approach with the time-delay power network (Ryu,
/// Artigas and Preusche, IEEE TRO 26(2), 2010). Each side accounts the energy that enters and
/// leaves the channel at its port, sends its cumulative input energy with its state, and
/// dissipates (a variable damper on its coupling force) whatever it would release beyond the
/// energy the peer has put in. Passive, hence stable, at any delay, jitter or loss. Pure and
/// allocation-free, stepped once per control period. No equation of Shimono, Hatta and Motoi
/// (2013), which assumes no delay; kNone runs its eq. (3)-(6) unchanged.

#include <cstdint>

#include "hapnet/control/bilateral.hpp"
#include "hapnet/control/side_controller.hpp"

namespace hapnet::control {

/// How the cycle compensates the communication delay.
enum class DelayCompensation : std::uint8_t {
  kNone = 0,  ///< The paper's law on the received peer state.
  kTdpa = 1,  ///< Time-domain passivity (observer and controller, TDPN).
  /// Model-mediated teleoperation (hapnet/control/model_mediation.hpp), engaged by the measured
  /// delay (ModelMediationConfig::engage_delay_s), the paper's law below it.
  kMmt = 2,
};

/// "none", "tdpa", "mmt"; "?" for an unknown value. No equation of the paper.
const char* DelayCompensationName(DelayCompensation m) noexcept;

/// The passivity observer and controller of one side's channel port. No equation of the paper.
class PassivityController {
 public:
  /// A controller for @p axes axes stepped every @p period_s ([s]); all energies zero.
  /// @p pooled: one energy account over all axes (the law couples the axes, as the modal law
  /// does: energy that enters at one axis may leave at another), instead of one per axis.
  explicit PassivityController(int axes, double period_s, bool pooled = false) noexcept;
  /// Starts the accounting afresh (at every start of a coupling), taking @p peer_energy_in_J as
  /// the peer's baseline. Unit: [J].
  void Reset(const AxisVector& peer_energy_in_J) noexcept;
  /// One period: the coupling force @p force_N the law asks for at this port (per axis, [N],
  /// positive along the axis), the local velocity @p velocity_m_per_s and the peer's cumulative
  /// input energy as received @p peer_energy_in_J ([J]). Limits the output so that this port
  /// never releases more energy than the peer put in. No equation of the paper: the TDPN of
  /// docs/control.md. Never throws. @return the force to apply ([N]).
  const AxisVector& Step(const AxisVector& force_N, const AxisVector& velocity_m_per_s,
                         const AxisVector& peer_energy_in_J) noexcept;
  /// Cumulative energy this port has taken into the channel (what the peer may release).
  /// Unit: [J].
  const AxisVector& energy_in_J() const noexcept { return in_; }
  /// Cumulative energy this port has released from the channel. Unit: [J].
  const AxisVector& energy_out_J() const noexcept { return out_; }
  /// Energy dissipated by the controller so far (all axes). Unit: [J].
  double dissipated_J() const noexcept { return dissipated_; }
  /// The observer's margin per axis: peer input since the reset minus this port's output.
  /// Never below zero with the controller on. Pooled: every entry is the one account's margin.
  /// Unit: [J].
  const AxisVector& margin_J() const noexcept { return margin_; }
  /// Whether the axes share one energy account.
  bool pooled() const noexcept { return pooled_; }

 private:
  const AxisVector& PooledStep(const AxisVector& force_N, const AxisVector& velocity_m_per_s,
                               const AxisVector& peer_energy_in_J) noexcept;

  int axes_;
  double dt_;
  bool pooled_;
  AxisVector in_, out_, peer_base_, margin_, force_;
  double dissipated_ = 0.0;
};

}  // namespace hapnet::control
