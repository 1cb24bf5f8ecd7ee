#pragma once
/// @file
/// Perceptual deadband coding of a side's state stream (issue 26, first part: the coder; the
/// bilateral cycle does not use it yet). After Hinterseer, Steinbach et al.: a sample is sent
/// only when a signal leaves its deadband around what the receiver already shows, by Weber's
/// law, |x - x_hat| > max(k |x_hat|, floor), or when a keep-alive is due.
///
/// Both ends run the same reconstruction from the transmitted samples alone, so the sender
/// knows what the receiver shows:
/// - hold: the last transmitted value (zero-order hold);
/// - predict: first order, the last transmitted value plus the slope between the last two.
///
/// A kind of signal whose fraction k is 0 is not deadband-coded: every cycle is sent. Pure
/// functions of their inputs, no allocation, for up to kMaxAxes channels per kind.

#include <cstdint>

#include "hapnet/modal/types.hpp"

namespace hapnet::link {

/// How the receiver reconstructs between transmitted samples.
enum class DeadbandReconstruction : std::uint8_t { kHold, kPredict };

/// The deadband of one kind of signal (position, velocity or force).
struct DeadbandThreshold {
  double fraction = 0.0;  ///< Weber fraction k (0: every cycle sent). Unitless.
  double floor = 0.0;     ///< Changes below this never trigger a send. Unit: the signal's.
};

/// The channels of one kind of signal as both ends of a deadband-coded link see them.
class DeadbandChannels {
 public:
  /// @param reconstruction hold or predict.
  explicit DeadbandChannels(
      DeadbandReconstruction reconstruction = DeadbandReconstruction::kHold) noexcept
      : reconstruction_(reconstruction) {}
  /// Forgets every transmission (a new session).
  void Reset() noexcept { transmissions_ = 0; }
  /// Whether anything was transmitted yet.
  bool started() const noexcept { return transmissions_ > 0; }
  /// What the receiver shows for channel @p i at time @p t_s ([s], the sender's clock).
  double Reconstruct(int i, double t_s) const noexcept;
  /// Whether any of the @p n values at @p t_s is outside the deadband @p threshold around the
  /// reconstruction (true before the first transmission, and always for a fraction of 0).
  bool Outside(const double* values, int n, double t_s,
               const DeadbandThreshold& threshold) const noexcept;
  /// Records that the @p n values were transmitted at @p t_s (both ends call it).
  void Transmit(const double* values, int n, double t_s) noexcept;

 private:
  DeadbandReconstruction reconstruction_;
  std::uint64_t transmissions_ = 0;
  int n_ = 0;
  double t_last_s_ = 0.0;
  double last_[kMaxAxes]{};
  double slope_[kMaxAxes]{};  // per second; 0 with hold
};

/// A side's stream of position, velocity and force (N channels each) under one deadband.
struct DeadbandSettings {
  DeadbandThreshold position;  ///< Floor in [m].
  DeadbandThreshold velocity;  ///< Floor in [m/s].
  DeadbandThreshold force;     ///< Floor in [N].
  DeadbandReconstruction reconstruction = DeadbandReconstruction::kHold;
  /// A sample is sent at least this often, whatever the signals do. Unit: [Hz].
  double keepalive_hz = 50.0;
};

/// The sender's decision and both ends' reconstruction of a state stream.
class DeadbandCoder {
 public:
  explicit DeadbandCoder(const DeadbandSettings& settings) noexcept;
  void Reset() noexcept;
  /// Sender: whether the sample of @p n axes at @p t_s ([s]) must be sent; if so, it is
  /// recorded as transmitted.
  bool Decide(double t_s, const double* position_m, const double* velocity_m_per_s,
              const double* force_N, int n) noexcept;
  /// Receiver: a transmitted sample arrived (its own time @p t_s, the sender's clock).
  void Received(double t_s, const double* position_m, const double* velocity_m_per_s,
                const double* force_N, int n) noexcept;
  /// What the receiver shows at @p t_s: @p n values of each kind into the arrays.
  void Reconstruct(double t_s, int n, double* position_m, double* velocity_m_per_s,
                   double* force_N) const noexcept;
  /// Samples sent (Decide() true) or received since Reset().
  std::uint64_t transmitted() const noexcept { return transmitted_; }

 private:
  DeadbandSettings s_;
  DeadbandChannels position_, velocity_, force_;
  double t_last_s_ = 0.0;
  std::uint64_t transmitted_ = 0;
};

}  // namespace hapnet::link
