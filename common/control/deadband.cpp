#include "hapnet/control/deadband.hpp"

#include <algorithm>
#include <cmath>

namespace hapnet::control {

const char* DeadbandReconstructionName(DeadbandReconstruction r) noexcept {
  return r == DeadbandReconstruction::kPredict ? "predict" : "hold";
}

const char* DeadbandSpaceName(DeadbandSpace s) noexcept {
  return s == DeadbandSpace::kModes ? "modes" : "axes";
}

double DeadbandChannels::Reconstruct(int i, double t_s) const noexcept {
  if (transmissions_ == 0 || i >= n_) return 0.0;
  const double dt = std::clamp(t_s - t_last_s_, 0.0, horizon_s_);
  return last_[i] + slope_[i] * dt;
}

bool DeadbandChannels::Outside(const double* values, int n, double t_s,
                               const DeadbandThreshold& threshold,
                               const double* floor_scale) const noexcept {
  if (transmissions_ == 0 || n != n_ || !threshold.coded()) return true;
  for (int i = 0; i < n; ++i) {
    const double shown = Reconstruct(i, t_s);
    const double floor =
        floor_scale != nullptr ? threshold.floor * floor_scale[i] : threshold.floor;
    const double band = std::max(threshold.fraction * std::abs(shown), floor);
    // Not "<=": a NaN is outside every band, so it is sent and the receiver refuses it.
    if (!(std::abs(values[i] - shown) <= band)) return true;
  }
  return false;
}

void DeadbandChannels::Transmit(const double* values, int n, double t_s,
                                const double* slopes) noexcept {
  const int k = std::clamp(n, 0, kMaxAxes);
  const double dt = t_s - t_last_s_;
  // A slope over more than the horizon is no slope of the signal (samples were lost).
  const bool two_points = transmissions_ > 0 && k == n_ && dt > 0.0 && dt <= horizon_s_;
  for (int i = 0; i < k; ++i) {
    double slope = 0.0;
    if (reconstruction_ == DeadbandReconstruction::kPredict) {
      slope = slopes != nullptr ? slopes[i] : two_points ? (values[i] - last_[i]) / dt : 0.0;
      if (!std::isfinite(slope)) slope = 0.0;
    }
    slope_[i] = slope;
    last_[i] = values[i];
  }
  n_ = k;
  t_last_s_ = t_s;
  ++transmissions_;
}

DeadbandCoder::DeadbandCoder(const DeadbandSettings& settings, const AxisMatrix* modes) noexcept
    : s_(settings),
      modal_(settings.space == DeadbandSpace::kModes && modes != nullptr),
      position_(settings.reconstruction, settings.keepalive_period_s()),
      velocity_(settings.reconstruction, settings.keepalive_period_s()),
      force_(settings.reconstruction, settings.keepalive_period_s()) {
  if (modal_) {
    modes_ = *modes;
    // A mode's floor is the actuators' floor through T: independent noise of one floor on each
    // actuator moves mode j by |row j of T| floors (so that noise triggers a mode as often as
    // it triggers an actuator).
    for (int j = 0; j < modes_.rows() && j < kMaxAxes; ++j) floor_scale_[j] = modes_.row(j).norm();
  }
}

void DeadbandCoder::Reset() noexcept {
  position_.Reset();
  velocity_.Reset();
  force_.Reset();
  transmitted_ = 0;
}

bool DeadbandCoder::Decide(double t_s, const AxisVector& position_m,
                           const AxisVector& velocity_m_per_s, const AxisVector& force_N,
                           bool must_send) noexcept {
  const int n = static_cast<int>(std::min<Eigen::Index>(position_m.size(), kMaxAxes));
  if (modal_ && modes_.cols() == n) {
    x_.noalias() = modes_ * position_m;
    v_.noalias() = modes_ * velocity_m_per_s;
    f_.noalias() = modes_ * force_N;
  } else {
    x_ = position_m;
    v_ = velocity_m_per_s;
    f_ = force_N;
  }
  // A keep-alive is due one period after the last transmission (small slack for rounding).
  const bool keepalive = s_.keepalive_hz > 0.0 && position_.started() &&
                         t_s - t_last_s_ >= 1.0 / s_.keepalive_hz - 1e-9;
  const double* scale = modal_ ? floor_scale_ : nullptr;
  const bool send = must_send || keepalive || n != n_ ||
                    position_.Outside(x_.data(), n, t_s, s_.position, scale) ||
                    velocity_.Outside(v_.data(), n, t_s, s_.velocity, scale) ||
                    force_.Outside(f_.data(), n, t_s, s_.force, scale);
  if (send) Record(t_s, x_, v_, f_);
  return send;
}

void DeadbandCoder::Received(double t_s, const AxisVector& position_m,
                             const AxisVector& velocity_m_per_s,
                             const AxisVector& force_N) noexcept {
  Record(t_s, position_m, velocity_m_per_s, force_N);
}

void DeadbandCoder::Record(double t_s, const AxisVector& x, const AxisVector& v,
                           const AxisVector& f) noexcept {
  const int n = static_cast<int>(std::min<Eigen::Index>(x.size(), kMaxAxes));
  // The position is predicted along the velocity sent with it: exact at the sample, where a
  // slope between two samples would lag by half their interval.
  position_.Transmit(x.data(), n, t_s, v.data());
  // The force is held: the slope between two samples of a force estimate is mostly its noise
  // (measured on the paper scenario: 520 samples a second instead of 160, docs/deadband.md).
  static constexpr double kHeld[kMaxAxes]{};
  velocity_.Transmit(v.data(), n, t_s);
  force_.Transmit(f.data(), n, t_s, kHeld);
  n_ = n;
  t_last_s_ = t_s;
  ++transmitted_;
}

void DeadbandCoder::Reconstruct(double t_s, AxisVector& position_m, AxisVector& velocity_m_per_s,
                                AxisVector& force_N) const noexcept {
  if (!started()) return;
  position_m.resize(n_);
  velocity_m_per_s.resize(n_);
  force_N.resize(n_);
  for (int i = 0; i < n_; ++i) {
    position_m(i) = position_.Reconstruct(i, t_s);
    velocity_m_per_s(i) = velocity_.Reconstruct(i, t_s);
    force_N(i) = force_.Reconstruct(i, t_s);
  }
}

}  // namespace hapnet::control
