#pragma once
/// @file
/// The coupling supervisor of a node: when to couple with the peer, how softly, and when to go
/// to the safe state. A pure state machine (inputs in, decision out), stepped once per cycle.
/// No equation of Shimono, Hatta and Motoi (2013): the paper assumes an ideal link.
///
/// Two checks on the peer, each cycle:
///   live:  the newest accepted peer sample ARRIVED at most peer_timeout_s ago (the gap between
///          arrivals; a cut or a stall is seen within the timeout plus one cycle, whatever the
///          delay);
///   young: its estimated age (time since arrival plus its time on the way, from the measured
///          round trip where the clocks are not synchronised) is at most max_delay_s.
/// A sample is fresh when both hold.
///
///   kWaiting --first fresh peer sample of known age--> kRampingIn --ramp_in_s--> kCoupled
///   kWaiting stays kWaiting with reason kPeerTooOld while live samples of known age arrive
///   older than max_delay_s
///   kRampingIn/kCoupled --no arrival for more than peer_timeout_s--> kSafe (reason kPeerTimeout)
///   kRampingIn/kCoupled --live, but older than max_delay_s--> kSafe (reason kPeerTooOld)
///   kRampingIn/kCoupled --peer session changed--> kSafe (reason kPeerSessionChanged)
///   kSafe(peer timeout, too old or session) --recouple_after_samples fresh samples, age
///   known--> kRampingIn
///   any --drive fault, non-finite command, travel or velocity limit--> kSafe, latched until
///   restart

#include <cstdint>

namespace hapnet::control {

/// Coupling state, as published in StateSample.coupling_state.
enum class CouplingState : std::uint8_t { kWaiting = 0, kRampingIn = 1, kCoupled = 2, kSafe = 3 };

/// Why a node is (or went) safe.
enum class SafeReason : std::uint8_t {
  kNone = 0,
  kWaitingForPeer,
  kPeerTimeout,
  kDriveFault,
  kNonFiniteCommand,
  kTravelLimit,    ///< An axis left its travel window.
  kVelocityLimit,  ///< An axis moved faster than its velocity limit.
  /// The peer's session changed while coupled (restart, or another publisher in its role):
  /// safe, then a new soft ramp-in once its samples are fresh.
  kPeerSessionChanged,
  /// The peer's samples arrive (live), of known age, but older than max_delay_s (a one-way
  /// delay above it, or a clock far off). Waiting: no coupling until they are young enough.
  /// Ramping in or coupled: safe, then a new soft ramp-in as after kPeerTimeout.
  kPeerTooOld,
};

/// What the drives do in the safe state.
enum class SafeAction : std::uint8_t {
  kHold,     ///< Hold position with a local PD loop (DOB-compensated).
  kDisable,  ///< Ramp the current to zero, then disable the drives.
};

/// "waiting", "ramping-in", "coupled" or "safe"; "?" for an unknown value. No equation of the
/// paper.
const char* CouplingStateName(CouplingState s) noexcept;
/// Readable name of @p r, e.g. "peer timeout"; "?" for an unknown value. No equation of the
/// paper.
const char* SafeReasonName(SafeReason r) noexcept;

/// Watchdog and coupling parameters.
struct WatchdogConfig {
  /// Liveness: no new peer sample arrived for longer than this: safe (kPeerTimeout). Unit: [s].
  double peer_timeout_s = 0.05;
  /// Largest acceptable age of the newest peer sample (time since its arrival plus its estimated
  /// time on the way): older, no coupling, or safe (kPeerTooOld). Above peer_timeout_s, since
  /// the age includes the gap since the arrival. Unit: [s].
  double max_delay_s = 0.3;
  double ramp_in_s = 1.0;     ///< Soft coupling ramp. Unit: [s].
  double safe_ramp_s = 0.02;  ///< Ramp from the last command to the safe one. Unit: [s].
  SafeAction safe_action = SafeAction::kHold;  ///< What the drives do in the safe state.
  int recouple_after_samples = 20;             ///< Consecutive fresh samples needed to re-couple.
};

/// One cycle's inputs.
struct SupervisorInput {
  double t_s = 0.0;         ///< Node time. Unit: [s].
  bool have_peer = false;   ///< A peer sample has ever been accepted.
  double peer_age_s = 1e9;  ///< Age of the newest accepted peer sample. Unit: [s].
  /// Time since the newest accepted peer sample arrived (1e9: never, not live). Unit: [s].
  double since_arrival_s = 1e9;
  /// Whether peer_age_s includes the time on the way; kWaiting and kSafe leave only when it does.
  bool peer_age_known = true;
  bool new_peer_sample = false;       ///< A new peer sample was accepted this cycle.
  bool peer_session_changed = false;  ///< The newest sample is of another session than before.
  bool drive_fault = false;           ///< The drives reported a fault this cycle (latches kSafe).
  bool non_finite_command = false;    ///< A command was not finite this cycle (latches kSafe).
  /// kTravelLimit or kVelocityLimit when an axis broke a limit this cycle; kNone otherwise.
  SafeReason limit = SafeReason::kNone;
};

/// One cycle's decision.
struct SupervisorOutput {
  CouplingState state = CouplingState::kWaiting;    ///< Coupling state after this cycle.
  SafeReason reason = SafeReason::kWaitingForPeer;  ///< Why safe or waiting; kNone otherwise.
  /// Weight of the bilateral command in [0, 1] (0 while waiting or safe, smoothstep when ramping).
  double bilateral_weight = 0.0;
  /// Progress of the ramp into the safe command in [0, 1] (kSafe only).
  double safe_progress = 0.0;
  bool entered_safe = false;     ///< This cycle entered kSafe.
  bool started_ramp_in = false;  ///< This cycle entered kRampingIn.
  bool became_coupled = false;   ///< This cycle entered kCoupled.
  /// The reason changed this cycle with no change of state (kWaiting: kPeerTooOld).
  bool reason_changed = false;
};

/// The coupling state machine of this file; starts in kWaiting (reason kWaitingForPeer).
class CouplingSupervisor {
 public:
  /// A supervisor with the timeouts and ramps of @p config; the values are not checked here.
  explicit CouplingSupervisor(const WatchdogConfig& config) : config_(config) {}
  /// One cycle: applies the transitions for @p in and returns the state, reason and weights
  /// (dimensionless, in [0, 1]). No equation of the paper. Never throws.
  SupervisorOutput Step(const SupervisorInput& in) noexcept;
  /// The current coupling state.
  CouplingState state() const noexcept { return state_; }
  /// Why the node is safe or waiting; kNone while ramping in or coupled.
  SafeReason reason() const noexcept { return reason_; }

 private:
  WatchdogConfig config_;
  CouplingState state_ = CouplingState::kWaiting;
  SafeReason reason_ = SafeReason::kWaitingForPeer;
  double state_since_s_ = 0.0;
  int fresh_samples_ = 0;
  bool latched_ = false;
};

/// Smoothstep 3 u^2 - 2 u^3 of u clamped to [0, 1] (dimensionless). No equation of the paper.
double Smoothstep(double u) noexcept;

}  // namespace hapnet::control
