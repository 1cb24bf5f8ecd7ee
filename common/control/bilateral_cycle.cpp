#include "hapnet/control/bilateral_cycle.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "hapnet/modal/dfs.hpp"

namespace hapnet::control {
namespace {

// The sender's coder: in the modal space it judges T x, T v and T f.
DeadbandCoder OutgoingCoder(const CycleConfig& c) {
  const DeadbandSettings& d = c.deadband;
  if (!d.enabled || d.space != DeadbandSpace::kModes) return DeadbandCoder(d);
  if (c.angles_rad.size() != static_cast<std::size_t>(c.axes)) {
    throw std::invalid_argument("link.deadband.space: modes needs the angles of the " +
                                std::to_string(c.axes) + " actuators");
  }
  const modal::DfsTransform t(c.angles_rad);
  return DeadbandCoder(d, &t.matrix());
}

// The receiver reconstructs per actuator whatever space the sender judged in (the header).
DeadbandSettings IncomingSettings(DeadbandSettings d) {
  d.space = DeadbandSpace::kAxes;
  return d;
}

void RequireNonNegative(const char* name, double v) {
  if (!(v >= 0.0 && v < 1e300)) {
    throw std::invalid_argument(std::string(name) + " must be a finite number >= 0, got " +
                                std::to_string(v));
  }
}

}  // namespace

BilateralCycle::BilateralCycle(const CycleConfig& config)
    : config_(config),
      controller_(config.side, config.axes, config.control, config.angles_rad),
      supervisor_(config.watchdog),
      compensation_(static_cast<DelayCompensation>(config.control.delay_compensation)),
      passivity_(config.axes, config.control.period_s, config.control.modal.enabled),
      estimators_(static_cast<std::size_t>(std::max(config.axes, 0)),
                  ContactEstimator(config.control.mmt, config.control.period_s)),
      renderer_(config.axes, config.control.period_s, config.control.mmt.damping_N_s_per_m,
                config.control.mmt.initial_energy_J),
      outgoing_(OutgoingCoder(config)),
      incoming_(IncomingSettings(config.deadband)) {
  RequireNonNegative("hold_kp_per_s2", config.hold_kp_per_s2);
  RequireNonNegative("hold_kv_per_s", config.hold_kv_per_s);
  RequireNonNegative("watchdog.peer_timeout_s", config.watchdog.peer_timeout_s);
  RequireNonNegative("watchdog.ramp_in_s", config.watchdog.ramp_in_s);
  if (!(config.watchdog.ramp_in_s > 0.0)) {
    throw std::invalid_argument("watchdog.ramp_in_s must be > 0 (a soft coupling), got " +
                                std::to_string(config.watchdog.ramp_in_s));
  }
  RequireNonNegative("watchdog.safe_ramp_s", config.watchdog.safe_ramp_s);
  const AxisLimits& l = config.limits;
  if (l.has_travel() &&
      (l.travel_min_m.size() != config.axes || l.travel_max_m.size() != config.axes ||
       !(l.travel_max_m.array() > l.travel_min_m.array()).all())) {
    throw std::invalid_argument("limits: the travel window needs min < max for each of the " +
                                std::to_string(config.axes) + " axes");
  }
  if (l.has_velocity() && (l.velocity_max_m_per_s.size() != config.axes ||
                           !(l.velocity_max_m_per_s.array() > 0.0).all())) {
    throw std::invalid_argument("limits: velocity_max_m_per_s needs a value > 0 for each of the " +
                                std::to_string(config.axes) + " axes");
  }
  const DeadbandSettings& d = config.deadband;
  if (d.enabled) {
    for (const auto& [name, t] : {std::pair{"position", d.position},
                                  std::pair{"velocity", d.velocity}, std::pair{"force", d.force}}) {
      RequireNonNegative((std::string("link.deadband.") + name + " fraction").c_str(), t.fraction);
      RequireNonNegative((std::string("link.deadband.") + name + " floor").c_str(), t.floor);
    }
    // The watchdog judges liveness on the keep-alives: one must come within the timeout.
    if (!(d.keepalive_hz > 0.0 && 2.0 / d.keepalive_hz <= config.watchdog.peer_timeout_s)) {
      throw std::invalid_argument(
          "link.deadband.keepalive_hz " + std::to_string(d.keepalive_hz) +
          " must be at least 2 / watchdog.peer_timeout_s = " +
          std::to_string(2.0 / config.watchdog.peer_timeout_s) +
          " Hz (the watchdog judges the peer's liveness on its keep-alives)");
    }
  }
  peer_differentiator_.assign(
      config.axes,
      PseudoDifferentiator(config.control.velocity_cutoff_rad_s, config.control.period_s));
  Reset(AxisVector::Zero(config.axes));
}

void BilateralCycle::Reset(const AxisVector& position_m) noexcept {
  const int n = config_.axes;
  controller_.Reset(position_m);
  supervisor_ = CouplingSupervisor(config_.watchdog);
  for (AxisVector* v : {&result_.current_A, &bilateral_current_, &safe_current_, &entry_current_,
                        &last_current_, &alignment_offset_}) {
    v->setZero(n);
  }
  aligned_peer_ = controller_.state();
  peer_velocity_.setZero(n);
  peer_force_.setZero(n);
  peer_impulse_used_.setZero(n);
  peer_last_force_.setZero(n);
  peer_primed_ = false;
  peer_held_cycles_ = 0;
  peer_sequence_ = 0;
  peer_impulse_trusted_ = false;
  for (ContactEstimator& e : estimators_) e.Reset();
  renderer_.Reset();
  for (ContactModel& m : seen_models_) m = ContactModel{};
  mediated_acceleration_.setZero(n);
  mediation_ = mediation_weight_ = 0.0;
  mediation_engaged_ = false;
  hold_position_ = position_m;
  start_position_ = position_m;
  result_ = CycleResult{};
  result_.current_A.setZero(n);
  started_ = false;
  outgoing_.Reset();
  incoming_.Reset();
  incoming_epoch_ = 0;
  peer_used_ = nullptr;
}

void BilateralCycle::SafeCurrent(AxisVector& current) noexcept {
  const int n = config_.axes;
  if (config_.watchdog.safe_action == SafeAction::kDisable) {
    current.setZero(n);
    return;
  }
  const SideState& st = controller_.state();
  AxisVector hold(n);
  for (int i = 0; i < n; ++i) {
    hold(i) = -config_.hold_kp_per_s2 * (st.position_m(i) - hold_position_(i)) -
              config_.hold_kv_per_s * st.velocity_m_per_s(i);
  }
  controller_.CurrentReference(hold, current);
}

void BilateralCycle::IntegratePeer(const PeerView& peer, bool restart) noexcept {
  const SideState& p = *peer.state;
  const int n = config_.axes;
  const int gap = peer_held_cycles_;
  if (!peer.new_sample) {
    // Saturated: past kMaxIntegralGapCycles the next sample starts again anyway.
    peer_held_cycles_ = std::min(peer_held_cycles_ + 1, kMaxIntegralGapCycles + 1);
  } else {
    // Only a gap the held cycles stood in for (as many samples as cycles) has something to
    // bring; a shift in the delivery's timing has not. After a longer gap the missed change
    // would come as one large pulse.
    const bool in_step = peer.sequence != 0 && peer_sequence_ != 0 &&
                         peer.sequence - peer_sequence_ == static_cast<std::uint64_t>(gap) + 1;
    restart = restart || !in_step || gap > kMaxIntegralGapCycles;
    peer_held_cycles_ = 0;
    peer_sequence_ = peer.sequence;
  }
  const bool has_impulse = p.force_impulse_N_s.size() == n;
  const double t = config_.control.period_s;
  const double per_period = 1.0 / t;
  if (peer.new_sample && !restart && peer_primed_) {
    // The impulse's growth since the last sample, less what the held cycles used, is the force
    // of this cycle. With no gap it is the new force to rounding, which proves the peer's
    // impulse; only a proven impulse brings a gap's forces back, and those lay near the last and
    // the new force. Anything else (no impulse, one that does not match the forces, overflow)
    // is no force the peer had: the sample is then taken as it is.
    restart = !has_impulse || (gap > 0 && !peer_impulse_trusted_);
    for (int i = 0; i < n && !restart; ++i) {
      const double f = p.force_N(i);
      const double correction = (p.force_impulse_N_s(i) - peer_impulse_used_(i)) * per_period - f;
      const double bound =
          gap == 0 ? kIntegralForceRounding_N + 4.0 * std::numeric_limits<double>::epsilon() *
                                                    std::abs(p.force_impulse_N_s(i)) * per_period
                   : (gap + 1) * (std::abs(f - peer_last_force_(i)) + kIntegralForceSlack_N);
      if (!(std::isfinite(bound) && std::abs(correction) <= bound)) restart = true;
    }
    peer_impulse_trusted_ = !restart;
  }
  if (restart || !peer_primed_) {
    // Seeded as if the held cycles so far had run from this sample.
    const double held_s = peer_held_cycles_ * t;
    for (int i = 0; i < n; ++i) {
      peer_differentiator_[i].Reset(p.position_m(i) + held_s * p.velocity_m_per_s(i),
                                    p.velocity_m_per_s(i));
      peer_impulse_used_(i) = (has_impulse ? p.force_impulse_N_s(i) : 0.0) + held_s * p.force_N(i);
    }
    peer_velocity_ = p.velocity_m_per_s;
    peer_force_ = p.force_N;
    peer_last_force_ = p.force_N;
    peer_impulse_trusted_ = false;
    peer_primed_ = true;
    return;
  }
  if (peer_held_cycles_ > kMaxIntegralGapCycles) {
    // A gap too long to bring back (the next sample starts again): from here on the held
    // sample as received. The prediction below stops growing at the saturated count, and the
    // differentiator would take the peer to a standstill (measured: 10 ms of uniform jitter,
    // where most cycles hold a sample, raised the force error from 0.16 to 0.41 N RMS).
    peer_velocity_ = p.velocity_m_per_s;
    peer_force_ = p.force_N;
    return;
  }
  for (int i = 0; i < n; ++i) {
    // A held cycle feeds the differentiator the position the peer's velocity predicts: after the
    // gap only the prediction's error comes as a pulse.
    peer_velocity_(i) = peer_differentiator_[i].Update(p.position_m(i) + peer_held_cycles_ * t *
                                                                             p.velocity_m_per_s(i));
    if (peer.new_sample) {
      peer_force_(i) = (p.force_impulse_N_s(i) - peer_impulse_used_(i)) * per_period;
      peer_impulse_used_(i) = p.force_impulse_N_s(i);
      peer_last_force_(i) = p.force_N(i);
    } else {
      peer_force_(i) = p.force_N(i);
      peer_impulse_used_(i) += t * p.force_N(i);
    }
  }
}

void BilateralCycle::UpdateMediation(const PeerView& peer, bool restart) noexcept {
  const ModelMediationConfig& m = config_.control.mmt;
  if (config_.side == Side::kSlave) {
    // The master decides; the slave follows its weight as received, a one-way delay later.
    const double w = peer.state->mediation;
    mediation_ = mediation_weight_ = std::isfinite(w) ? std::clamp(w, 0.0, 1.0) : 0.0;
    return;
  }
  if (m.engage_delay_s <= 0.0 || peer.one_way_delay_s > m.engage_delay_s) {
    mediation_engaged_ = true;
  } else if (peer.one_way_delay_s < 0.8 * m.engage_delay_s) {
    mediation_engaged_ = false;
  }
  const double target = mediation_engaged_ ? 1.0 : 0.0;
  if (restart) {
    // A coupling starts from the safe command through its own ramp: no hand-over needed.
    mediation_ = target;
  } else {
    const double step = config_.control.period_s / m.handover_s;
    mediation_ += std::clamp(target - mediation_, -step, step);
  }
  mediation_weight_ = Smoothstep(mediation_);
}

std::uint32_t BilateralCycle::MediatedCommand(const SideState& seen, const SideState& peer,
                                              double coupling, AxisVector& current) noexcept {
  const int n = config_.axes;
  const ControlConfig& c = config_.control;
  const SideState& st = controller_.state();
  const AxisVector& law = controller_.acceleration_reference();
  const double beta = mediation_weight_;
  AxisVector& a = mediated_acceleration_;
  a.resize(n);
  if (config_.side == Side::kMaster) {
    // The slave's models, in the master's frame (the alignment offset fades with the ramp).
    const bool has_models = peer.model_position_m.size() == n && peer.model_force_N.size() == n &&
                            peer.model_stiffness_N_per_m.size() == n;
    for (int i = 0; i < n; ++i) {
      seen_models_[i] =
          has_models
              ? ContactModel{peer.model_position_m(i) + (1.0 - coupling) * alignment_offset_(i),
                             peer.model_force_N(i), peer.model_stiffness_N_per_m(i)}
              : ContactModel{};
    }
    const AxisVector& f =
        renderer_.Step(seen_models_, st.position_m, st.velocity_m_per_s, beta * coupling);
    if (ModalLaw& modal = controller_.modal_law(); modal.Active()) {
      a = law;
      modal.MediateMaster(f, beta, a);
      return controller_.CurrentReference(a, current);
    }
    // The common mode's force servo against the model instead of the delayed slave force:
    // x''_m = -Kf (f_m + f_model) / 2, eq. (5)-(6) with the model standing in for f_s.
    for (int i = 0; i < n; ++i) {
      a(i) = (1.0 - beta) * law(i) - 0.5 * c.gains.kf_m_per_s2_N * (beta * st.force_N(i) + f(i));
    }
  } else if (ModalLaw& modal = controller_.modal_law(); modal.Active()) {
    // The servo per mode with position coupling, on the modes of the law's view of the master.
    a = law;
    modal.MediateSlave(beta, coupling, a);
  } else {
    // The slave's own position loop on the master's delayed position (the paper's Kp, Kv).
    for (int i = 0; i < n; ++i) {
      const double servo = c.gains.kp_per_s2 * (seen.position_m(i) - st.position_m(i)) +
                           c.gains.kv_per_s * (seen.velocity_m_per_s(i) - st.velocity_m_per_s(i));
      a(i) = (1.0 - beta) * law(i) + beta * coupling * servo;
    }
  }
  return controller_.CurrentReference(a, current);
}

SafeReason BilateralCycle::CheckLimits(const SideState& local) noexcept {
  const AxisLimits& l = config_.limits;
  result_.limit_axis = 0;
  result_.limit_value = 0.0;
  for (int i = 0; i < config_.axes; ++i) {
    const double x = local.position_m(i);
    if (l.has_travel() && !(x >= l.travel_min_m(i) && x <= l.travel_max_m(i))) {
      result_.limit_axis = i + 1;
      result_.limit_value = x;
      return SafeReason::kTravelLimit;
    }
    const double v = local.velocity_m_per_s(i);
    if (l.has_velocity() && !(std::abs(v) <= l.velocity_max_m_per_s(i))) {
      result_.limit_axis = i + 1;
      result_.limit_value = v;
      return SafeReason::kVelocityLimit;
    }
  }
  return SafeReason::kNone;
}

const CycleResult& BilateralCycle::Step(double t_s, const AxisVector& position_m, bool drive_fault,
                                        const PeerView& received) noexcept {
  const int n = config_.axes;
  CycleResult& r = result_;
  PeerView peer = received;
  if (config_.deadband.enabled && peer.state != nullptr) {
    // The transmitted sample stands (held or predicted) until the next one. It is no older than
    // its time on the way while the sender keeps its keep-alive promise, so only the time since
    // the arrival beyond one keep-alive period counts towards its age.
    if (peer.stream_epoch != incoming_epoch_) {
      incoming_.Reset();
      incoming_epoch_ = peer.stream_epoch;
    }
    const SideState& p = *peer.state;
    if (peer.new_sample || !incoming_.started()) {
      incoming_.Received(peer.sample_time_s, p.position_m, p.velocity_m_per_s, p.force_N);
    }
    reconstructed_ = p;
    // Up to the sender's time one shortest one-way delay ago: the time since the arrival plus
    // the sample's delay beyond the shortest (its jitter), which the age holds.
    const double since_sample_s =
        std::max(peer.age_s - peer.one_way_delay_s, std::min(peer.since_arrival_s, 1.0));
    incoming_.Reconstruct(peer.sample_time_s + since_sample_s, reconstructed_.position_m,
                          reconstructed_.velocity_m_per_s, reconstructed_.force_N);
    peer.state = &reconstructed_;
    peer.age_s -= std::min(peer.since_arrival_s, config_.deadband.keepalive_period_s());
  }
  peer_used_ = peer.state;
  const SideState& local = controller_.Observe(position_m);
  if (!started_) {
    start_position_ = position_m;
    started_ = true;
  }
  r.excursion_m = (position_m - start_position_).cwiseAbs().maxCoeff();
  const SafeReason limit = CheckLimits(local);
  const bool mediated = compensation_ == DelayCompensation::kMmt;
  if (mediated && config_.side == Side::kSlave) {
    for (int i = 0; i < n; ++i) {
      controller_.SetContactModel(i, estimators_[static_cast<std::size_t>(i)].Update(
                                         local.position_m(i), local.force_N(i)));
    }
  }

  SupervisorInput in;
  in.t_s = t_s;
  in.have_peer = peer.state != nullptr && !config_.standalone;
  in.peer_age_s = peer.age_s;
  in.since_arrival_s = peer.since_arrival_s;
  in.peer_age_known = peer.age_known;
  in.new_peer_sample = peer.new_sample;
  in.peer_session_changed =
      peer.stream_epoch != 0 && peer_epoch_ != 0 && peer.stream_epoch != peer_epoch_;
  if (peer.stream_epoch != 0) peer_epoch_ = peer.stream_epoch;
  in.drive_fault = drive_fault;
  // A non-finite command of the last cycle (its axis already got 0 A) latches the safe state.
  in.non_finite_command = (r.control_status & kNonFiniteCommand) != 0;
  in.limit = limit;
  const SupervisorOutput sup = supervisor_.Step(in);
  r.supervisor = sup;
  // The deadband's reconstruction stands between transmitted samples instead of the integrals.
  const bool integral =
      config_.control.peer_signals == PeerSignals::kIntegral && !config_.deadband.enabled;
  if (integral && in.have_peer) IntegratePeer(peer, in.peer_session_changed || sup.started_ramp_in);

  if (sup.started_ramp_in) {
    // The position error at the moment of coupling is taken out and fades with the ramp.
    alignment_offset_ = local.position_m - peer.state->position_m;
    passivity_.Reset(peer.state->energy_in_J);
    renderer_.Reset();
  }
  if (sup.entered_safe) {
    entry_current_ = last_current_;
    hold_position_ = local.position_m;
    if (config_.limits.has_travel()) {
      // Held inside the window: an axis that left it is brought back to its edge.
      hold_position_ = hold_position_.cwiseMax(config_.limits.travel_min_m)
                           .cwiseMin(config_.limits.travel_max_m);
    }
  }
  if (sup.state == CouplingState::kWaiting) hold_position_ = local.position_m;

  std::uint32_t status = 0;
  // Fully coupled, the safe command has weight 0 (and is finite), so it is not computed.
  const bool blend_safe = !(sup.state == CouplingState::kCoupled && sup.bilateral_weight == 1.0);
  if (blend_safe) SafeCurrent(safe_current_);
  AxisVector& current = r.current_A;
  switch (sup.state) {
    case CouplingState::kWaiting:
      current = safe_current_;
      break;
    case CouplingState::kRampingIn:
    case CouplingState::kCoupled: {
      const double w = sup.bilateral_weight;
      // The peer seen through the fading alignment offset: no jump at the start of coupling.
      // Fully coupled, the offset has faded (weight 0), and the peer is seen as it is.
      if (blend_safe) {
        aligned_peer_.position_m = peer.state->position_m + (1.0 - w) * alignment_offset_;
      } else if (integral) {
        aligned_peer_.position_m = peer.state->position_m;
      }
      if (blend_safe || integral) {
        aligned_peer_.velocity_m_per_s = integral ? peer_velocity_ : peer.state->velocity_m_per_s;
        aligned_peer_.force_N = integral ? peer_force_ : peer.state->force_N;
      }
      const SideState& seen = (blend_safe || integral) ? aligned_peer_ : *peer.state;
      status = controller_.Command(seen, w, bilateral_current_);
      if (mediated) {
        // The law's aligned view of the peer for the servo; the models as received.
        UpdateMediation(peer, sup.started_ramp_in);
        if (mediation_weight_ > 0.0) {
          status = MediatedCommand(seen, *peer.state, w, bilateral_current_);
        }
      }
      if (compensation_ == DelayCompensation::kTdpa) {
        // The channel's force at this port: what the peer's data adds to the law. The local
        // force term (-Kf f_local / 2, the common mode's mass reduction) and the DOB's share are
        // this side's own, not the network's: the law at coupling 0.
        const ControlConfig& cc = config_.control;
        controller_.LawAcceleration(seen, 0.0, local_acceleration_);
        coupling_force_ =
            cc.nominal_mass_kg * (controller_.acceleration_reference() - local_acceleration_);
        const AxisVector& limited =
            passivity_.Step(coupling_force_, local.velocity_m_per_s, peer.state->energy_in_J);
        bilateral_current_ += (limited - coupling_force_) / cc.nominal_force_constant_N_per_A;
      }
      if (blend_safe) {
        current = w * bilateral_current_ + (1.0 - w) * safe_current_;
      } else {
        current = bilateral_current_;
      }
      break;
    }
    case CouplingState::kSafe: {
      const double q = sup.safe_progress;
      current = (1.0 - q) * entry_current_ + q * safe_current_;
      if (sup.reason == SafeReason::kDriveFault || sup.reason == SafeReason::kNonFiniteCommand) {
        current.setZero(n);
      } else if (sup.reason == SafeReason::kTravelLimit ||
                 sup.reason == SafeReason::kVelocityLimit) {
        // No ramp from the command that broke the limit: the hold (or zero) at once.
        current = safe_current_;
      }
      break;
    }
  }
  for (int i = 0; i < n; ++i) {
    current(i) = LimitCurrent(current(i), config_.control.current_limit_A, status);
  }
  r.control_status = status;
  r.force_step_N = (current - last_current_).cwiseAbs().maxCoeff() *
                   config_.control.nominal_force_constant_N_per_A;
  last_current_ = current;
  controller_.SetAppliedCurrent(current);
  if (compensation_ == DelayCompensation::kTdpa)
    controller_.SetChannelEnergy(passivity_.energy_in_J());
  if (mediated) controller_.SetMediation(mediation_weight_);
  r.sample_status = (status & kCurrentSaturated ? kStatusSaturated : 0u) |
                    (status & kNonFiniteCommand ? kStatusNonFinite : 0u) |
                    (drive_fault ? kStatusDriveFault : 0u) |
                    (sup.state == CouplingState::kSafe ? kStatusSafe : 0u) |
                    (static_cast<std::uint32_t>(sup.reason) << kStatusReasonShift);
  return r;
}

bool BilateralCycle::Transmit(double sample_time_s) noexcept {
  const DeadbandSettings& d = config_.deadband;
  if (!d.enabled) {
    ++transmitted_;
    return true;
  }
  const SideState& s = controller_.state();
  // What the peer acts on at once goes out at once: a safe entry, a reason, a coupling state.
  bool must = !outgoing_.started() || result_.sample_status != sent_status_ ||
              supervisor_.state() != sent_state_;
  if (compensation_ == DelayCompensation::kMmt) {
    // The model (slave) and the hand-over weight (master) are not in the deadband's signals.
    const int n = config_.axes;
    const bool models = s.model_position_m.size() == n && sent_model_position_m_.size() == n;
    for (int i = 0; models && !must && i < n; ++i) {
      // A new model matters by the force it renders where the finger is, judged as the force.
      const double x = s.position_m(i);
      const double now = ContactModelForce(
          {s.model_position_m(i), s.model_force_N(i), s.model_stiffness_N_per_m(i)}, x);
      const double sent = ContactModelForce(
          {sent_model_position_m_(i), sent_model_force_N_(i), sent_model_stiffness_N_per_m_(i)}, x);
      must = std::abs(now - sent) > std::max(d.force.fraction * sent, d.force.floor);
    }
    must = must || (s.model_position_m.size() == n) != (sent_model_position_m_.size() == n) ||
           std::abs(s.mediation - sent_mediation_) > 0.01 ||
           (s.mediation != sent_mediation_ && (s.mediation == 0.0 || s.mediation == 1.0));
  }
  if (!outgoing_.Decide(sample_time_s, s.position_m, s.velocity_m_per_s, s.force_N, must)) {
    return false;
  }
  sent_status_ = result_.sample_status;
  sent_state_ = supervisor_.state();
  sent_model_position_m_ = s.model_position_m;
  sent_model_force_N_ = s.model_force_N;
  sent_model_stiffness_N_per_m_ = s.model_stiffness_N_per_m;
  sent_mediation_ = s.mediation;
  ++transmitted_;
  return true;
}

}  // namespace hapnet::control
