#pragma once
/// @file
/// One bilateral cycle of one side: everything a control period decides, as a pure function of
/// the local drive reading and the newest peer state. The nodes (over DDS, on real or simulated
/// drives) and the lockstep simulation call the same code, so every physics test runs the cycle
/// that ships.
///
/// Per cycle: velocity, DOB and RFOB from the positions; the coupling supervisor (wait, soft
/// ramp-in, coupled, safe); the alignment offset taken at the start of coupling, fading with the
/// ramp; the blend of the bilateral and the safe command; the safe-state hold law; the travel
/// and velocity limits; the current limit. No I/O, no allocation, no exceptions after construction.
/// The bilateral command is eq. (3)-(6) of Shimono, Hatta and Motoi (2013) (SideController);
/// the supervision, ramps, safe state and limits are no equation of the paper.

#include <cstdint>
#include <vector>

#include "hapnet/control/deadband.hpp"
#include "hapnet/control/delay_compensation.hpp"
#include "hapnet/control/model_mediation.hpp"
#include "hapnet/control/side_controller.hpp"
#include "hapnet/control/supervisor.hpp"

namespace hapnet::control {

/// Status bits of a published sample (StateSample.status).
enum SampleStatus : std::uint32_t {
  kStatusSaturated = 1u << 0,   ///< A current was at its limit.
  kStatusNonFinite = 1u << 1,   ///< A command was not finite (its axis got 0 A).
  kStatusDriveFault = 1u << 2,  ///< The drives reported a fault.
  kStatusSafe = 1u << 3,        ///< The side is in its safe state.
  /// Telemetry records only: this cycle's sample was transmitted to the peer (always without a
  /// deadband; with one, only the samples that left it, keep-alives and state changes).
  kStatusTransmitted = 1u << 4,
};
/// Bits 8-15 of StateSample.status: the supervisor's SafeReason (why the side is safe or still
/// waiting; kNone while coupled). Read with StatusReason().
inline constexpr std::uint32_t kStatusReasonShift = 8;
/// Mask of the SafeReason bits 8-15 of StateSample.status.
inline constexpr std::uint32_t kStatusReasonMask = 0xffu << kStatusReasonShift;

/// Per-axis limits of a real device, checked every cycle; breaking one is a latched safe state
/// (reason kTravelLimit or kVelocityLimit) in that same cycle. An empty vector: no such limit.
struct AxisLimits {
  AxisVector travel_min_m;          ///< Travel window, lower end. Unit: [m].
  AxisVector travel_max_m;          ///< Upper end. Unit: [m].
  AxisVector velocity_max_m_per_s;  ///< |velocity| limit. Unit: [m/s].
  /// Whether a travel window is set (travel_min_m non-empty).
  bool has_travel() const noexcept { return travel_min_m.size() > 0; }
  /// Whether velocity limits are set (velocity_max_m_per_s non-empty).
  bool has_velocity() const noexcept { return velocity_max_m_per_s.size() > 0; }
};

/// PeerSignals::kIntegral: a peer sample that ends a gap of more than this many cycles without
/// a new one is taken as it is (velocity and force), and the integrals start again from it.
/// So is one whose sequence did not advance by the number of cycles since the last new one:
/// the delivery's timing shifted (two samples in one cycle, or one late), and nothing was lost.
inline constexpr int kMaxIntegralGapCycles = 8;
/// PeerSignals::kIntegral: a sample whose impulse brings back more force than (cycles held + 1)
/// times (the change of force since the last sample + this) is taken as it is. Unit: [N].
inline constexpr double kIntegralForceSlack_N = 0.1;
/// PeerSignals::kIntegral: with no cycle held, the impulse's growth must equal the sample's
/// force to this (plus 4 ulp of the impulse over the period): otherwise the peer's impulse is
/// not trusted, and the next gap is not brought back. Unit: [N].
inline constexpr double kIntegralForceRounding_N = 1e-9;

/// Parameters of a cycle.
struct CycleConfig {
  Side side = Side::kMaster;     ///< Which side this cycle runs.
  int axes = 0;                  ///< Number of axes N, 1 to kMaxAxes.
  ControlConfig control;         ///< Parameters of the side controller.
  WatchdogConfig watchdog;       ///< Parameters of the coupling supervisor.
  double hold_kp_per_s2 = 1e4;   ///< Local position hold in the safe state. Unit: [1/s^2].
  double hold_kv_per_s = 200.0;  ///< Unit: [1/s].
  bool standalone = false;       ///< Measure only: never couple (latency runs).
  AxisLimits limits;             ///< Travel and velocity limits (off by default).
  /// Deadband coding of the samples this side sends, and the reconstruction of those it
  /// receives (`link.deadband`; off by default). Both sides of a pair need the same setting.
  DeadbandSettings deadband;
  /// Actuator angles, needed by a deadband judged in the modal space. Unit: [rad].
  std::vector<double> angles_rad;
};

/// The SafeReason carried in a sample's status bits (kStatusReasonMask). No equation of the
/// paper. Never throws.
inline SafeReason StatusReason(std::uint32_t status) noexcept {
  return static_cast<SafeReason>((status & kStatusReasonMask) >> kStatusReasonShift);
}

/// The peer as the cycle sees it in this period.
struct PeerView {
  const SideState* state = nullptr;  ///< The newest accepted peer state; nullptr before the first.
  double age_s = 1e9;                ///< Estimated age of that state. Unit: [s].
  bool new_sample = false;           ///< A new peer state was accepted for this cycle.
  /// The peer stream's epoch of that state (PeerSequenceTracker::epoch): a change while
  /// coupled (a peer restart, another publisher in its role, a re-anchored sequence) decouples
  /// softly. 0: not known (no check).
  std::uint32_t stream_epoch = 0;
  /// The peer's sequence number of that state. 0: not known (PeerSignals::kIntegral then takes
  /// every new sample as it is).
  std::uint64_t sequence = 0;
  /// Whether age_s includes the sample's time on the way (a round trip is known): a side never
  /// starts to couple on samples whose age is not known (PeerInbox::AgeKnown).
  bool age_known = true;
  /// The measured one-way delay (half the windowed minimum round trip; 0 while none is known):
  /// what model mediation engages by. Unit: [s].
  double one_way_delay_s = 0.0;
  /// Time since that state arrived (PeerInbox: since its rx_monotonic_ns), the watchdog's
  /// liveness check (watchdog.peer_timeout_s). 1e9 (the default): not live, never couples.
  /// Unit: [s].
  double since_arrival_s = 1e9;
  /// The sender's CLOCK_MONOTONIC at that state (PeerSample::monotonic_time_ns): the deadband's
  /// reconstruction runs on the sender's clock. Unit: [s].
  double sample_time_s = 0.0;
};

/// What one cycle decided: the current to apply, and what to publish.
struct CycleResult {
  AxisVector current_A;              ///< Current reference to apply now, limited. Unit: [A].
  SupervisorOutput supervisor;       ///< Coupling state, weight and transitions of this cycle.
  std::uint32_t control_status = 0;  ///< ControlStatus bits of this cycle.
  std::uint32_t sample_status = 0;   ///< SampleStatus bits for the outgoing sample.
  /// Largest change of any axis' command since the last cycle, as force. Unit: [N].
  double force_step_N = 0.0;
  /// Largest distance of any axis from its position at the first cycle. Unit: [m].
  double excursion_m = 0.0;
  /// The first axis (1-based) that broke a limit this cycle; 0: none.
  int limit_axis = 0;
  /// Its position or velocity at that moment. Unit: [m] or [m/s].
  double limit_value = 0.0;
};

/// The cycle of one side.
class BilateralCycle {
 public:
  /// @throws std::invalid_argument on an out-of-range parameter: of the controller (as
  ///   SideController), a negative hold gain or watchdog time, ramp_in_s not > 0, or limits not
  ///   one per axis (travel min < max, velocity > 0).
  explicit BilateralCycle(const CycleConfig& config);

  /// Starts at rest at @p position_m ([m]): observers reset, waiting for the peer.
  void Reset(const AxisVector& position_m) noexcept;

  /// One control period at node time @p t_s ([s]) with this period's positions @p position_m
  /// ([m]), whether the drives reported a fault, and the peer as seen now. The bilateral part
  /// implements eq. (3)-(6) of Shimono, Hatta and Motoi (2013); currents in [A]. Never throws.
  const CycleResult& Step(double t_s, const AxisVector& position_m, bool drive_fault,
                          const PeerView& peer) noexcept;

  /// Whether the sample of the last Step() goes to the peer, its time @p sample_time_s being
  /// the sender's CLOCK_MONOTONIC as published ([s]). Always true without a deadband; with one,
  /// when a signal left its band, a keep-alive is due, or the status, coupling state or contact
  /// model changed. Call once per Step(), after it. Never throws.
  bool Transmit(double sample_time_s) noexcept;
  /// Samples Transmit() let through since construction.
  std::uint64_t transmitted() const noexcept { return transmitted_; }
  /// The deadband settings in use (enabled false: none).
  const DeadbandSettings& deadband() const noexcept { return config_.deadband; }
  /// The peer state the last Step() used (with a deadband, the reconstruction), or nullptr.
  const SideState* peer_used() const noexcept { return peer_used_; }
  /// The local state of the last Step(), with the current applied: the sample to publish.
  const SideState& local() const noexcept { return controller_.state(); }
  /// The decision of the last Step().
  const CycleResult& result() const noexcept { return result_; }
  /// The current coupling state.
  CouplingState state() const noexcept { return supervisor_.state(); }
  /// Why the side is safe or still waiting; kNone while ramping in or coupled.
  SafeReason reason() const noexcept { return supervisor_.reason(); }
  /// The side controller (observers and bilateral law).
  const SideController& controller() const noexcept { return controller_; }
  /// The delay compensation in use (control.delay_compensation) and its parts.
  DelayCompensation delay_compensation() const noexcept { return compensation_; }
  /// The time-domain passivity observer and controller of this side's port.
  const PassivityController& passivity() const noexcept { return passivity_; }
  /// Model mediation: the slave's contact estimator of axis @p axis.
  const ContactEstimator& contact_estimator(int axis) const noexcept {
    return estimators_[static_cast<std::size_t>(axis)];
  }
  /// Model mediation: the master's rendering of the slave's models.
  const ModelRenderer& model_renderer() const noexcept { return renderer_; }
  /// Model mediation: the weight of the model in the last Step()'s command, in [0, 1] (after the
  /// hand-over's smoothstep; 0 with other methods).
  double mediation() const noexcept { return mediation_weight_; }
  /// PeerSignals::kIntegral: the peer velocity the last Step() used in eq. (4). Unit: [m/s].
  const AxisVector& peer_velocity_used() const noexcept { return peer_velocity_; }
  /// PeerSignals::kIntegral: the peer force the last Step() used in eq. (5). Unit: [N].
  const AxisVector& peer_force_used() const noexcept { return peer_force_; }
  /// The parameters given at construction.
  const CycleConfig& config() const noexcept { return config_; }

 private:
  void SafeCurrent(AxisVector& current) noexcept;
  SafeReason CheckLimits(const SideState& local) noexcept;
  void IntegratePeer(const PeerView& peer, bool restart) noexcept;
  void UpdateMediation(const PeerView& peer, bool restart) noexcept;
  std::uint32_t MediatedCommand(const SideState& seen, const SideState& peer, double coupling,
                                AxisVector& current) noexcept;

  CycleConfig config_;
  SideController controller_;
  CouplingSupervisor supervisor_;
  DelayCompensation compensation_;
  PassivityController passivity_;
  std::vector<ContactEstimator> estimators_;  ///< Model mediation, slave: one per axis.
  ModelRenderer renderer_;                    ///< Model mediation, master.
  ContactModel seen_models_[kMaxAxes];        ///< The peer's models in this side's frame.
  AxisVector mediated_acceleration_;          ///< Unit: [m/s^2].
  double mediation_ = 0.0;                    ///< Hand-over progress towards the model, in [0, 1].
  double mediation_weight_ = 0.0;             ///< Its smoothstep: the weight used.
  bool mediation_engaged_ = false;            ///< The master's decision (with hysteresis).
  AxisVector coupling_force_, local_acceleration_;
  CycleResult result_;
  AxisVector bilateral_current_, safe_current_, entry_current_, last_current_;
  AxisVector hold_position_, alignment_offset_, start_position_;
  SideState aligned_peer_;
  std::vector<PseudoDifferentiator> peer_differentiator_;  ///< One per axis (kIntegral).
  AxisVector peer_velocity_;                               ///< Their output. Unit: [m/s].
  AxisVector peer_force_;                                  ///< The force used. Unit: [N].
  AxisVector peer_impulse_used_;                           ///< Its integral. Unit: [N s].
  AxisVector peer_last_force_;  ///< The force of the last new peer sample. Unit: [N].
  std::uint32_t peer_epoch_ = 0;
  bool started_ = false;
  int peer_held_cycles_ = 0;         ///< Cycles since the last new peer sample.
  std::uint64_t peer_sequence_ = 0;  ///< The sequence of that sample.
  bool peer_primed_ = false;
  bool peer_impulse_trusted_ = false;  ///< The last sample's impulse matched its force.
  // Deadband coding: the decision on what this side sends, the reconstruction of what it got.
  DeadbandCoder outgoing_, incoming_;
  SideState reconstructed_;  ///< The peer as reconstructed for this cycle.
  const SideState* peer_used_ = nullptr;
  std::uint32_t incoming_epoch_ = 0;
  std::uint32_t sent_status_ = 0;
  CouplingState sent_state_ = CouplingState::kWaiting;
  AxisVector sent_model_position_m_, sent_model_force_N_, sent_model_stiffness_N_per_m_;
  double sent_mediation_ = 0.0;
  std::uint64_t transmitted_ = 0;
};

}  // namespace hapnet::control
