#include "hapnet/link/deadband.hpp"

#include <algorithm>
#include <cmath>

namespace hapnet::link {

double DeadbandChannels::Reconstruct(int i, double t_s) const noexcept {
  if (transmissions_ == 0 || i >= n_) return 0.0;
  return last_[i] + slope_[i] * (t_s - t_last_s_);
}

bool DeadbandChannels::Outside(const double* values, int n, double t_s,
                               const DeadbandThreshold& threshold) const noexcept {
  if (transmissions_ == 0 || n != n_ || !(threshold.fraction > 0.0)) return true;
  for (int i = 0; i < n; ++i) {
    const double shown = Reconstruct(i, t_s);
    const double band = std::max(threshold.fraction * std::abs(shown), threshold.floor);
    // Not "<=": a NaN is outside every band, so it is sent and the receiver refuses it.
    if (!(std::abs(values[i] - shown) <= band)) return true;
  }
  return false;
}

void DeadbandChannels::Transmit(const double* values, int n, double t_s) noexcept {
  const int k = std::min(n, kMaxAxes);
  const double dt = t_s - t_last_s_;
  for (int i = 0; i < k; ++i) {
    slope_[i] = reconstruction_ == DeadbandReconstruction::kPredict && transmissions_ > 0 &&
                        n == n_ && dt > 0.0
                    ? (values[i] - last_[i]) / dt
                    : 0.0;
    last_[i] = values[i];
  }
  n_ = k;
  t_last_s_ = t_s;
  ++transmissions_;
}

DeadbandCoder::DeadbandCoder(const DeadbandSettings& settings) noexcept
    : s_(settings),
      position_(settings.reconstruction),
      velocity_(settings.reconstruction),
      force_(settings.reconstruction) {}

void DeadbandCoder::Reset() noexcept {
  position_.Reset();
  velocity_.Reset();
  force_.Reset();
  transmitted_ = 0;
}

bool DeadbandCoder::Decide(double t_s, const double* position_m, const double* velocity_m_per_s,
                           const double* force_N, int n) noexcept {
  // A keep-alive is due one period after the last transmission (small slack for rounding).
  const bool keepalive = s_.keepalive_hz > 0.0 && position_.started() &&
                         t_s - t_last_s_ >= 1.0 / s_.keepalive_hz - 1e-9;
  const bool send = keepalive || position_.Outside(position_m, n, t_s, s_.position) ||
                    velocity_.Outside(velocity_m_per_s, n, t_s, s_.velocity) ||
                    force_.Outside(force_N, n, t_s, s_.force);
  if (send) Received(t_s, position_m, velocity_m_per_s, force_N, n);
  return send;
}

void DeadbandCoder::Received(double t_s, const double* position_m, const double* velocity_m_per_s,
                             const double* force_N, int n) noexcept {
  position_.Transmit(position_m, n, t_s);
  velocity_.Transmit(velocity_m_per_s, n, t_s);
  force_.Transmit(force_N, n, t_s);
  t_last_s_ = t_s;
  ++transmitted_;
}

void DeadbandCoder::Reconstruct(double t_s, int n, double* position_m, double* velocity_m_per_s,
                                double* force_N) const noexcept {
  for (int i = 0; i < n; ++i) {
    position_m[i] = position_.Reconstruct(i, t_s);
    velocity_m_per_s[i] = velocity_.Reconstruct(i, t_s);
    force_N[i] = force_.Reconstruct(i, t_s);
  }
}

}  // namespace hapnet::link
