#pragma once
/// @file
/// Perceptual deadband coding of a side's state stream (`link.deadband`, docs/deadband.md).
/// After Hinterseer, Steinbach et al.: a sample is sent only when a signal leaves its deadband
/// around what the receiver already shows, by Weber's law |x - x_hat| > max(k |x_hat|, floor),
/// when a keep-alive is due, or when the sender says it must (a state change).
///
/// Both ends run the same reconstruction from the transmitted samples alone, so the sender
/// knows what the receiver shows:
/// - hold: the last transmitted value (zero-order hold, as Hinterseer);
/// - predict: first order from the last transmitted sample: the position along the transmitted
///   velocity, the velocity along the slope between the last two transmitted samples; the force
///   is held (the slope between two samples of a force estimate is mostly its noise). The
///   prediction stops at one keep-alive period after the sample (then it holds): the sender
///   promises a sample by then, and a cut link must not be extrapolated.
///
/// The decision can be taken on the DFS modes (T x, T v, T f: space kModes) instead of the
/// actuators. Both reconstructions are linear and per channel, so the receiver reconstructs
/// per actuator whatever space the sender decided in: the modes of its reconstruction are the
/// reconstruction of the modes.
///
/// No equation of Shimono, Hatta and Motoi (2013). Pure functions of their inputs; no
/// allocation, no exceptions, for up to kMaxAxes channels per kind.

#include <cstdint>

#include "hapnet/modal/types.hpp"

namespace hapnet::control {

/// How the receiver reconstructs between transmitted samples.
enum class DeadbandReconstruction : std::uint8_t { kHold, kPredict };

/// Where the deadband is judged: on each actuator's signals or on their DFS modes.
enum class DeadbandSpace : std::uint8_t { kAxes, kModes };

/// Name of @p r as in the config ("hold", "predict").
const char* DeadbandReconstructionName(DeadbandReconstruction r) noexcept;
/// Name of @p s as in the config ("axes", "modes").
const char* DeadbandSpaceName(DeadbandSpace s) noexcept;

/// The deadband of one kind of signal (position, velocity or force).
struct DeadbandThreshold {
  double fraction = 0.0;  ///< Weber fraction k. Unitless.
  double floor = 0.0;     ///< Changes below this never trigger a send. Unit: the signal's.
  /// Whether the kind is coded at all: with k = 0 and floor = 0 every change is sent.
  bool coded() const noexcept { return fraction > 0.0 || floor > 0.0; }
};

/// A side's stream of position, velocity and force (N channels each) under one deadband.
struct DeadbandSettings {
  bool enabled = false;  ///< Off: every cycle's sample is sent (the default).
  /// The position's Weber fraction defaults to 0: the origin of a position is arbitrary, so
  /// its size says nothing of what is perceived; what is, is the force a position error makes
  /// in the peer's position loop (m Kp e). The floor is then the band. Unit of the floor: [m].
  DeadbandThreshold position{0.0, 1e-6};
  DeadbandThreshold velocity{0.1, 1e-3};  ///< Floor in [m/s].
  /// Floor in [N]: above the RFOB estimate's cycle-to-cycle noise (about 0.015 N RMS on the
  /// simulated drives at 10 kHz), which would otherwise trigger most cycles.
  DeadbandThreshold force{0.1, 0.05};
  DeadbandReconstruction reconstruction = DeadbandReconstruction::kPredict;  ///< Hold or predict.
  DeadbandSpace space = DeadbandSpace::kAxes;  ///< Judged per actuator or on the DFS modes.
  /// A sample is sent at least this often, whatever the signals do; the watchdog's
  /// peer_timeout_s must hold at least two periods. 200 Hz gives ten in the default 50 ms
  /// timeout, so that 20% loss trips it by chance once in 0.2^10 timeouts. Unit: [Hz].
  double keepalive_hz = 200.0;
  /// The keep-alive period, or 0.1 s without keep-alives: also the longest prediction. [s].
  double keepalive_period_s() const noexcept {
    return keepalive_hz > 0.0 ? 1.0 / keepalive_hz : 0.1;
  }
};

/// The channels of one kind of signal as both ends of a deadband-coded link see them.
class DeadbandChannels {
 public:
  /// @param reconstruction hold or predict; @param horizon_s the longest prediction ([s]).
  explicit DeadbandChannels(DeadbandReconstruction reconstruction = DeadbandReconstruction::kHold,
                            double horizon_s = 0.1) noexcept
      : reconstruction_(reconstruction), horizon_s_(horizon_s) {}
  /// Forgets every transmission (a new session).
  void Reset() noexcept { transmissions_ = 0; }
  /// Whether anything was transmitted yet.
  bool started() const noexcept { return transmissions_ > 0; }
  /// What the receiver shows for channel @p i at time @p t_s ([s], the sender's clock).
  double Reconstruct(int i, double t_s) const noexcept;
  /// Whether any of the @p n values at @p t_s is outside the deadband @p threshold around the
  /// reconstruction (true before the first transmission, and always for an uncoded kind). A
  /// non-finite value is outside every band. @p floor_scale (or nullptr: 1) multiplies the
  /// floor per channel.
  bool Outside(const double* values, int n, double t_s, const DeadbandThreshold& threshold,
               const double* floor_scale = nullptr) const noexcept;
  /// Records that the @p n values were transmitted at @p t_s (both ends call it). With
  /// predict, @p slopes (per second, or nullptr: the slope from the last transmission) is the
  /// prediction's slope from here on.
  void Transmit(const double* values, int n, double t_s, const double* slopes = nullptr) noexcept;

 private:
  DeadbandReconstruction reconstruction_;
  double horizon_s_;
  std::uint64_t transmissions_ = 0;
  int n_ = 0;
  double t_last_s_ = 0.0;
  double last_[kMaxAxes]{};
  double slope_[kMaxAxes]{};  // per second; 0 with hold
};

/// The sender's decision and both ends' reconstruction of a state stream.
class DeadbandCoder {
 public:
  /// @param settings the deadband (copied).
  /// @param modes T_N (actuators to modes) when settings.space is kModes; ignored otherwise
  ///   (and then may be nullptr). Copied.
  explicit DeadbandCoder(const DeadbandSettings& settings = {},
                         const AxisMatrix* modes = nullptr) noexcept;
  /// Forgets every transmission (a new session of the stream).
  void Reset() noexcept;
  /// Sender: whether the sample of N axes at @p t_s ([s]) must be sent (@p must_send forces
  /// it); if so it is recorded as transmitted. Units [m], [m/s], [N].
  bool Decide(double t_s, const AxisVector& position_m, const AxisVector& velocity_m_per_s,
              const AxisVector& force_N, bool must_send = false) noexcept;
  /// Receiver: a transmitted sample arrived (its own time @p t_s, the sender's clock).
  void Received(double t_s, const AxisVector& position_m, const AxisVector& velocity_m_per_s,
                const AxisVector& force_N) noexcept;
  /// What the receiver shows at @p t_s (the sender's clock): N values of each kind, N that of
  /// the last Received(). Nothing is written before the first.
  void Reconstruct(double t_s, AxisVector& position_m, AxisVector& velocity_m_per_s,
                   AxisVector& force_N) const noexcept;
  /// Whether a sample was transmitted since Reset().
  bool started() const noexcept { return position_.started(); }
  /// Samples sent (Decide() true) or received since Reset().
  std::uint64_t transmitted() const noexcept { return transmitted_; }
  /// The settings given at construction.
  const DeadbandSettings& settings() const noexcept { return s_; }

 private:
  void Record(double t_s, const AxisVector& x, const AxisVector& v, const AxisVector& f) noexcept;

  DeadbandSettings s_;
  bool modal_ = false;
  AxisMatrix modes_;
  double floor_scale_[kMaxAxes]{};  // modal: the 2-norm of each row of T_N
  DeadbandChannels position_, velocity_, force_;
  AxisVector x_, v_, f_;  // the values judged (modes or actuators)
  int n_ = 0;
  double t_last_s_ = 0.0;
  std::uint64_t transmitted_ = 0;
};

}  // namespace hapnet::control
