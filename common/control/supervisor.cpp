#include "hapnet/control/supervisor.hpp"

namespace hapnet::control {

const char* CouplingStateName(CouplingState s) noexcept {
  switch (s) {
    case CouplingState::kWaiting:
      return "waiting";
    case CouplingState::kRampingIn:
      return "ramping-in";
    case CouplingState::kCoupled:
      return "coupled";
    case CouplingState::kSafe:
      return "safe";
  }
  return "?";
}

const char* SafeReasonName(SafeReason r) noexcept {
  switch (r) {
    case SafeReason::kNone:
      return "none";
    case SafeReason::kWaitingForPeer:
      return "waiting for peer";
    case SafeReason::kPeerTimeout:
      return "peer timeout";
    case SafeReason::kDriveFault:
      return "drive fault";
    case SafeReason::kNonFiniteCommand:
      return "non-finite command";
    case SafeReason::kTravelLimit:
      return "travel limit";
    case SafeReason::kVelocityLimit:
      return "velocity limit";
    case SafeReason::kPeerSessionChanged:
      return "peer session changed";
    case SafeReason::kPeerTooOld:
      return "peer samples too old";
  }
  return "?";
}

double Smoothstep(double u) noexcept {
  if (u <= 0.0) return 0.0;
  if (u >= 1.0) return 1.0;
  return u * u * (3.0 - 2.0 * u);
}

SupervisorOutput CouplingSupervisor::Step(const SupervisorInput& in) noexcept {
  SupervisorOutput out;
  auto enter = [&](CouplingState s, SafeReason r) {
    state_ = s;
    reason_ = r;
    state_since_s_ = in.t_s;
    if (s == CouplingState::kSafe) out.entered_safe = true;
    if (s == CouplingState::kRampingIn) out.started_ramp_in = true;
    if (s == CouplingState::kCoupled) out.became_coupled = true;
  };
  // Liveness by the gap since the last arrival, so that a long but steady link stays live; the
  // age (which includes the delay) only against the largest acceptable delay.
  const bool live = in.have_peer && in.since_arrival_s <= config_.peer_timeout_s;
  const bool young = in.have_peer && in.peer_age_s <= config_.max_delay_s;
  const bool fresh = live && young;
  fresh_samples_ =
      fresh && !in.peer_session_changed ? fresh_samples_ + (in.new_peer_sample ? 1 : 0) : 0;

  if (!latched_ && (in.drive_fault || in.non_finite_command || in.limit != SafeReason::kNone)) {
    latched_ = true;
    enter(CouplingState::kSafe, in.drive_fault          ? SafeReason::kDriveFault
                                : in.non_finite_command ? SafeReason::kNonFiniteCommand
                                                        : in.limit);
  }
  switch (state_) {
    case CouplingState::kWaiting:
      if (fresh && in.peer_age_known) {
        enter(CouplingState::kRampingIn, SafeReason::kNone);
      } else if (live && in.peer_age_known && in.new_peer_sample &&
                 reason_ != SafeReason::kPeerTooOld) {
        // Arriving, of known age, not young: the samples arrive too old.
        reason_ = SafeReason::kPeerTooOld;
        out.reason_changed = true;
      }
      break;
    case CouplingState::kRampingIn:
    case CouplingState::kCoupled:
      if (!live) {
        enter(CouplingState::kSafe, SafeReason::kPeerTimeout);
      } else if (!young) {
        enter(CouplingState::kSafe, SafeReason::kPeerTooOld);
      } else if (in.peer_session_changed) {
        enter(CouplingState::kSafe, SafeReason::kPeerSessionChanged);
      } else if (state_ == CouplingState::kRampingIn &&
                 in.t_s - state_since_s_ >= config_.ramp_in_s) {
        enter(CouplingState::kCoupled, SafeReason::kNone);
      }
      break;
    case CouplingState::kSafe:
      if (!latched_ && fresh && in.peer_age_known &&
          fresh_samples_ >= config_.recouple_after_samples) {
        enter(CouplingState::kRampingIn, SafeReason::kNone);
      }
      break;
  }
  out.state = state_;
  out.reason = reason_;
  switch (state_) {
    case CouplingState::kWaiting:
      out.bilateral_weight = 0.0;
      break;
    case CouplingState::kRampingIn:
      out.bilateral_weight = Smoothstep((in.t_s - state_since_s_) / config_.ramp_in_s);
      break;
    case CouplingState::kCoupled:
      out.bilateral_weight = 1.0;
      break;
    case CouplingState::kSafe:
      out.bilateral_weight = 0.0;
      out.safe_progress = config_.safe_ramp_s > 0.0
                              ? Smoothstep((in.t_s - state_since_s_) / config_.safe_ramp_s)
                              : 1.0;
      break;
  }
  return out;
}

}  // namespace hapnet::control
