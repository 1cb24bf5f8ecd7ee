#include "hapnet/node/bilateral_node.hpp"

#include <spdlog/spdlog.h>

#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace hapnet::node {
namespace {

using control::Side;

constexpr std::uint8_t kNoPhase = 255;

std::uint32_t NewSessionId() {
  std::random_device rd;
  std::uint32_t id = 0;
  while (id == 0) id = rd();
  return id;
}

std::string Us(std::int64_t ns) {
  std::ostringstream s;
  s.precision(1);
  s << std::fixed << static_cast<double>(ns) / 1000.0;
  return s.str();
}

std::string HistJson(const LatencyHistogram& h) {
  std::ostringstream s;
  s << "{\"count\": " << h.count() << ", \"p50_us\": " << Us(h.Percentile(50))
    << ", \"p90_us\": " << Us(h.Percentile(90)) << ", \"p99_us\": " << Us(h.Percentile(99))
    << ", \"p999_us\": " << Us(h.Percentile(99.9)) << ", \"max_us\": " << Us(h.max_ns()) << "}";
  return s.str();
}

}  // namespace

BilateralNode::BilateralNode(const NodeConfig& config, std::unique_ptr<DriveInterface> drive)
    : config_(config),
      drive_(std::move(drive)),
      controller_(config.side, config.axes(), config.control),
      supervisor_(config.watchdog),
      participant_(config.dds),
      writer_(participant_, &hapnet_msg_StateSample_desc,
              std::string(control::SideName(config.side)) + "_state"),
      reader_(participant_, &hapnet_msg_StateSample_desc,
              std::string(config.side == Side::kMaster ? "slave" : "master") + "_state"),
      session_id_(NewSessionId()),
      send_times_(new std::atomic<std::int64_t>[kSendRing]),
      send_times_realtime_(new std::atomic<std::int64_t>[kSendRing]) {
  if (drive_->axes() != config.axes()) {
    throw std::runtime_error("the drives have " + std::to_string(drive_->axes()) +
                             " axes, the config " + std::to_string(config.axes()));
  }
  if (sem_init(&send_signal_, 0, 0) != 0) throw std::runtime_error("sem_init failed");
  if (config.payload_bytes > 0) {
    if (!config.standalone) {
      throw std::runtime_error("--payload-bytes needs --standalone (probe samples carry no state)");
    }
    const std::string own = std::string(control::SideName(config.side)) + "_probe";
    const std::string peer =
        std::string(config.side == Side::kMaster ? "slave" : "master") + "_probe";
    probe_writer_ = std::make_unique<dds::Writer<hapnet_msg_LatencyProbe>>(
        participant_, &hapnet_msg_LatencyProbe_desc, own);
    probe_reader_ = std::make_unique<dds::Reader<hapnet_msg_LatencyProbe>>(
        participant_, &hapnet_msg_LatencyProbe_desc, peer);
    probe_payload_.assign(static_cast<std::size_t>(config.payload_bytes), 0xA5);
  }
  if (config.dds.security.enabled) {
    std::vector<dds_entity_t> readers{reader_.get()}, writers{writer_.get()};
    if (probe_reader_) {
      readers.push_back(probe_reader_->get());
      writers.push_back(probe_writer_->get());
    }
    peer_watch_ = std::make_unique<dds::PeerWatchThread>(participant_, readers, writers,
                                                         control::SideName(config.side));
  }
  const int n = config.axes();
  for (AxisVector* v : {&position_, &current_, &bilateral_current_, &safe_current_, &entry_current_,
                        &last_current_, &hold_position_, &alignment_offset_}) {
    v->setZero(n);
  }
  peer_state_.position_m.setZero(n);
  peer_state_.velocity_m_per_s.setZero(n);
  peer_state_.force_N.setZero(n);
  peer_state_.current_A.setZero(n);
  for (std::size_t i = 0; i < kSendRing; ++i) {
    send_times_[i].store(0);
    send_times_realtime_[i].store(0);
  }
  if (!config.latency_record_file.empty()) {
    const double seconds = config.duration_s > 0 ? config.duration_s + 5.0 : 600.0;
    // At most 4 M rows (about 224 MB); a longer run records its first 4 M samples.
    latency_records_.resize(std::min<std::size_t>(
        static_cast<std::size_t>(seconds * config.rate_hz) + 1024, 4'000'000));
  }
  if (config.link_emulator.enabled()) {
    const double in_flight_s = config.link_emulator.delay_s + config.link_emulator.jitter_s;
    emulator_ = std::make_unique<DelayLine<Incoming>>(
        config.link_emulator,
        static_cast<std::size_t>(std::ceil(in_flight_s * config.rate_hz * 1.5)) + 16);
  }
  drive_->Activate();
  drive_->Read(0.0, position_);
  controller_.Reset(position_);
  hold_position_ = position_;
}

BilateralNode::~BilateralNode() {
  StopCommunication();
  drive_->Deactivate();
  sem_destroy(&send_signal_);
}

bool BilateralNode::ValidPeer(const hapnet_msg_StateSample& s) const noexcept {
  const std::uint8_t peer_side = config_.side == Side::kMaster ? 1 : 0;
  if (s.side != peer_side || s.axes != config_.axes() || s.sequence_number == 0) return false;
  for (int i = 0; i < s.axes; ++i) {
    if (!std::isfinite(s.position_m[i]) || !std::isfinite(s.velocity_m_per_s[i]) ||
        !std::isfinite(s.force_N[i])) {
      return false;
    }
  }
  return std::isfinite(s.coupling);
}

void BilateralNode::ReceiveLoop() noexcept {
  hapnet_msg_StateSample samples[16];
  dds_sample_info_t infos[16];
  PeerSequenceTracker tracker;
  DelayVariation delay_variation;
  WindowedMinimum rtt_floor;
  std::uint32_t delay_session = 0;
  // A sample reaches the loop when it arrives, or, with the link emulator, when it is released.
  auto deliver = [&](const Incoming& in, std::int64_t arrival) {
    const hapnet_msg_StateSample& s = in.sample;
    if (s.session_id != delay_session) {
      delay_variation.Reset();
      delay_session = s.session_id;
    }
    // The peer's monotonic clock where the sample has it (never stepped); probes carry only the
    // realtime source timestamp.
    const std::int64_t excess =
        s.monotonic_time_ns != 0
            ? delay_variation.Add(s.monotonic_time_ns, arrival)
            : delay_variation.Add(in.source_time_ns,
                                  in.rx_realtime_ns + (arrival - in.rx_monotonic_ns));
    std::int64_t rtt = 0;
    if (s.echo_sequence != 0) {
      const std::int64_t sent = send_times_[s.echo_sequence % kSendRing].load();
      rtt = arrival - sent - s.echo_hold_ns;
      if (sent > 0 && rtt > 0 && rtt < 10000000000LL) {
        stats_.round_trip.Add(rtt);
        last_round_trip_ns_.store(rtt, std::memory_order_relaxed);
        round_trip_floor_ns_.store(rtt_floor.Add(rtt, arrival), std::memory_order_relaxed);
      } else {
        rtt = 0;
      }
    }
    if (latency_count_ < latency_records_.size()) {
      const std::int64_t t4 = in.rx_realtime_ns + (arrival - in.rx_monotonic_ns);
      latency_records_[latency_count_++] = {
          s.sequence_number,
          s.echo_sequence,
          s.echo_sequence ? send_times_realtime_[s.echo_sequence % kSendRing].load() : 0,
          in.source_time_ns - s.echo_hold_ns,
          in.source_time_ns,
          t4,
          rtt};
    }
    Incoming& slot = inbox_.back();
    slot = in;
    slot.rx_monotonic_ns = arrival;
    slot.excess_delay_ns = excess;
    inbox_.Publish();
  };
  // Every taken sample: validate, track its sequence, then hand it on (through the emulator
  // when one is configured).
  auto accept = [&](const hapnet_msg_StateSample& s, const Incoming& in) {
    ++stats_.received;
    if (!ValidPeer(s)) {
      ++stats_.invalid;
      return;
    }
    if (tracker.Offer(s.session_id, s.sequence_number) != PeerSequenceTracker::Verdict::kAccepted) {
      return;
    }
    if (emulator_) {
      emulator_->Push(in, in.rx_monotonic_ns);
    } else {
      deliver(in, in.rx_monotonic_ns);
    }
  };
  while (!comm_stop_.load(std::memory_order_relaxed)) {
    if (emulator_) {
      emulator_->Release(MonotonicNs(), deliver);
      stats_.emulated_lost = emulator_->lost();
    }
    const std::int64_t wait_ns =
        emulator_ ? emulator_->NextDueIn(MonotonicNs(), DDS_MSECS(50)) : DDS_MSECS(50);
    if (probe_reader_) {
      // Probe samples become state samples at the peer's rest position: only the sequence
      // and echo fields matter to a latency run.
      if (probe_reader_->Wait(wait_ns) > 0) {
        void* loans[16];
        const dds_return_t k = probe_reader_->TakeLoan(loans, infos, 16);
        const std::int64_t rx = MonotonicNs();
        const std::int64_t rx_realtime = RealtimeNs();
        for (int i = 0; i < k; ++i) {
          if (!infos[i].valid_data) continue;
          const auto* p = static_cast<const hapnet_msg_LatencyProbe*>(loans[i]);
          hapnet_msg_StateSample& st = samples[i];
          st = hapnet_msg_StateSample{};
          st.side = p->side;
          st.axes = static_cast<std::uint8_t>(config_.axes());
          st.session_id = p->session_id;
          st.sequence_number = p->sequence_number;
          st.echo_sequence = p->echo_sequence;
          st.echo_hold_ns = p->echo_hold_ns;
          accept(st, Incoming{st, rx, rx_realtime, infos[i].source_timestamp});
        }
        if (k > 0) probe_reader_->ReturnLoan(loans, k);
      }
    } else if (reader_.Wait(wait_ns) > 0) {
      const dds_return_t n = reader_.Take(samples, infos, 16);
      const std::int64_t rx = MonotonicNs();
      const std::int64_t rx_realtime = RealtimeNs();
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        accept(samples[i], Incoming{samples[i], rx, rx_realtime, infos[i].source_timestamp});
      }
    }
    stats_.accepted = tracker.accepted();
    stats_.lost = tracker.lost();
    stats_.duplicates = tracker.duplicates();
    stats_.out_of_order = tracker.out_of_order();
    stats_.sessions = tracker.sessions();
    live_accepted_.store(tracker.accepted(), std::memory_order_relaxed);
    live_lost_.store(tracker.lost(), std::memory_order_relaxed);
  }
}

void BilateralNode::SendLoop() noexcept {
  while (true) {
    timespec deadline{};
    clock_gettime(CLOCK_REALTIME, &deadline);
    deadline.tv_nsec += 50000000;
    if (deadline.tv_nsec >= 1000000000) {
      deadline.tv_nsec -= 1000000000;
      ++deadline.tv_sec;
    }
    sem_timedwait(&send_signal_, &deadline);
    if (comm_stop_.load(std::memory_order_relaxed)) break;
    Outgoing out;
    while (outbox_.Pop(out)) {
      const std::int64_t now = MonotonicNs();
      out.sample.echo_hold_ns = out.sample.echo_sequence != 0 ? now - out.echo_rx_monotonic_ns : 0;
      send_times_[out.sample.sequence_number % kSendRing].store(now);
      const std::int64_t now_realtime = RealtimeNs();
      send_times_realtime_[out.sample.sequence_number % kSendRing].store(now_realtime);
      dds_return_t rc = 0;
      if (probe_writer_) {
        hapnet_msg_LatencyProbe probe{};
        probe.side = out.sample.side;
        probe.session_id = out.sample.session_id;
        probe.sequence_number = out.sample.sequence_number;
        probe.echo_sequence = out.sample.echo_sequence;
        probe.echo_hold_ns = out.sample.echo_hold_ns;
        probe.payload._maximum = static_cast<std::uint32_t>(probe_payload_.size());
        probe.payload._length = static_cast<std::uint32_t>(probe_payload_.size());
        probe.payload._buffer = probe_payload_.data();
        probe.payload._release = false;
        rc = probe_writer_->Write(probe, now_realtime);
      } else {
        rc = writer_.Write(out.sample, now_realtime);
      }
      if (rc < 0) {
        ++stats_.send_errors;
      } else {
        ++stats_.sent;
      }
    }
  }
}

void BilateralNode::StartCommunication() {
  if (comm_running_) return;
  comm_stop_ = false;
  // The DDS threads run just below the loop's priority, so that a sample is never left waiting
  // behind ordinary work.
  RealtimeConfig io = config_.realtime;
  io.lock_memory = false;
  io.priority = io.priority > 1 ? io.priority - 1 : 0;
  receiver_ = std::thread([this, io] {
    ApplyRealtime(io);
    ReceiveLoop();
  });
  sender_ = std::thread([this, io] {
    ApplyRealtime(io);
    SendLoop();
  });
  comm_running_ = true;
}

void BilateralNode::StopCommunication() {
  if (!comm_running_) return;
  comm_stop_ = true;
  sem_post(&send_signal_);
  receiver_.join();
  sender_.join();
  comm_running_ = false;
}

void BilateralNode::SafeCurrent(AxisVector& current) noexcept {
  if (config_.watchdog.safe_action == SafeAction::kDisable) {
    current.setZero(config_.axes());
    return;
  }
  const auto& st = controller_.state();
  const double mass_over_kt =
      config_.control.nominal_mass_kg / config_.control.nominal_force_constant_N_per_A;
  std::uint32_t status = 0;
  for (int i = 0; i < config_.axes(); ++i) {
    const double a = -config_.hold_kp_per_s2 * (st.position_m(i) - hold_position_(i)) -
                     config_.hold_kv_per_s * st.velocity_m_per_s(i);
    current(i) =
        control::LimitCurrent(mass_over_kt * a + controller_.disturbance_N()(i) /
                                                     config_.control.nominal_force_constant_N_per_A,
                              config_.control.current_limit_A, status);
  }
}

void BilateralNode::Cycle(double t_s, std::int64_t wake_latency_ns) noexcept {
  const std::int64_t cycle_start = MonotonicNs();
  const int n = config_.axes();
  const DriveStatus read_status = drive_->Read(t_s, position_);
  const control::SideState& local = controller_.Observe(position_);
  if (stats_.cycles == 0) start_position_ = position_;
  stats_.max_excursion_m =
      std::max(stats_.max_excursion_m, (position_ - start_position_).cwiseAbs().maxCoeff());

  bool new_sample = false;
  if (inbox_.Update()) {
    const Incoming& in = inbox_.front();
    for (int i = 0; i < n; ++i) {
      peer_state_.position_m(i) = in.sample.position_m[i];
      peer_state_.velocity_m_per_s(i) = in.sample.velocity_m_per_s[i];
      peer_state_.force_N(i) = in.sample.force_N[i];
    }
    peer_sequence_ = in.sample.sequence_number;
    peer_rx_ns_ = in.rx_monotonic_ns;
    peer_excess_ns_ = in.excess_delay_ns;
    have_peer_ = true;
    new_sample = true;
  }
  // Age of the peer's data: time since it arrived, plus the time it spent on the way: half the
  // smallest recent round trip for the base delay, plus this very sample's queueing delay. So a
  // link whose queues hold samples back is seen as stale even while samples keep arriving, and
  // samples that queued up during an outage and arrive in a burst once the link is back are
  // stale on arrival. A single long round trip (an old echo released by the outage on the way
  // out) does not age fresh incoming samples. No synchronised clocks are needed.
  const double transit_s =
      1e-9 * static_cast<double>(round_trip_floor_ns_.load(std::memory_order_relaxed) / 2 +
                                 peer_excess_ns_);
  const double peer_age_s =
      have_peer_ ? static_cast<double>(cycle_start - peer_rx_ns_) * 1e-9 + transit_s : 1e9;

  SupervisorInput sin;
  sin.t_s = t_s;
  sin.have_peer = have_peer_;
  sin.peer_age_s = peer_age_s;
  sin.new_peer_sample = new_sample;
  sin.drive_fault = read_status != DriveStatus::kOk;
  sin.non_finite_command = (control_status_ & control::kNonFiniteCommand) != 0;
  if (config_.standalone) sin.have_peer = false;  // measure only: never couple
  const SupervisorOutput sup = supervisor_.Step(sin);
  if (have_peer_ && peer_age_s > config_.watchdog.peer_timeout_s) ++stats_.stale_cycles;

  if (sup.started_ramp_in) {
    // Align: the position error at the moment of coupling is taken out and fades with the ramp.
    alignment_offset_ = config_.side == Side::kMaster ? local.position_m - peer_state_.position_m
                                                      : local.position_m - peer_state_.position_m;
    ++stats_.ramp_ins;
    ramp_step_N_ = 0.0;
    events_.Push({NodeEvent::Kind::kStartedRampIn, SafeReason::kNone, t_s, peer_age_s,
                  static_cast<double>(wake_latency_ns) * 1e-9, cycle_start, 0.0});
  }
  if (sup.became_coupled) {
    // The operator's scenario starts once the coupling is complete.
    if (!scenario_started_) {
      scenario_started_ = true;
      scenario_origin_s_ = t_s;
      drive_->OnCoupled(t_s);
    }
    events_.Push({NodeEvent::Kind::kCoupled, SafeReason::kNone, t_s, peer_age_s,
                  static_cast<double>(wake_latency_ns) * 1e-9, cycle_start, ramp_step_N_});
  }
  if (sup.entered_safe) {
    entry_current_ = last_current_;
    hold_position_ = local.position_m;
    ++stats_.safe_entries;
    if (stats_.first_safe_monotonic_ns == 0) {
      stats_.first_safe_monotonic_ns = cycle_start;
      stats_.first_safe_reason = sup.reason;
    }
    const double detection = peer_age_s - static_cast<double>(wake_latency_ns) * 1e-9;
    if (sup.reason == SafeReason::kPeerTimeout && detection > stats_.max_safe_detection_s) {
      stats_.max_safe_detection_s = detection;
    }
    events_.Push({NodeEvent::Kind::kEnteredSafe, sup.reason, t_s, peer_age_s,
                  static_cast<double>(wake_latency_ns) * 1e-9, cycle_start, 0.0});
  }
  if (sup.state == CouplingState::kWaiting) hold_position_ = local.position_m;

  control_status_ = 0;
  SafeCurrent(safe_current_);
  switch (sup.state) {
    case CouplingState::kWaiting:
      current_ = safe_current_;
      break;
    case CouplingState::kRampingIn:
    case CouplingState::kCoupled: {
      const double w = sup.bilateral_weight;
      // The peer as seen through the fading alignment offset: no jump at the start of coupling.
      control::SideState aligned = peer_state_;
      aligned.position_m = peer_state_.position_m + (1.0 - w) * alignment_offset_;
      control_status_ = controller_.Command(aligned, w, bilateral_current_);
      current_ = w * bilateral_current_ + (1.0 - w) * safe_current_;
      break;
    }
    case CouplingState::kSafe: {
      const double q = sup.safe_progress;
      current_ = (1.0 - q) * entry_current_ + q * safe_current_;
      if (sup.reason == SafeReason::kDriveFault || sup.reason == SafeReason::kNonFiniteCommand) {
        current_.setZero(n);
      }
      break;
    }
  }
  std::uint32_t limit_status = 0;
  for (int i = 0; i < n; ++i) {
    current_(i) = control::LimitCurrent(current_(i), config_.control.current_limit_A, limit_status);
  }
  control_status_ |= limit_status;
  if (control_status_ & control::kCurrentSaturated) ++stats_.saturated_cycles;

  const double step_N = (current_ - last_current_).cwiseAbs().maxCoeff() *
                        config_.control.nominal_force_constant_N_per_A;
  if (sup.state == CouplingState::kRampingIn && !sup.started_ramp_in) {
    stats_.max_ramp_force_step_N = std::max(stats_.max_ramp_force_step_N, step_N);
    ramp_step_N_ = std::max(ramp_step_N_, step_N);
  } else if (sup.state == CouplingState::kCoupled && !sup.became_coupled) {
    stats_.max_coupled_force_step_N = std::max(stats_.max_coupled_force_step_N, step_N);
  }
  last_current_ = current_;
  controller_.SetAppliedCurrent(current_);
  drive_->Write(t_s, config_.period_s(), current_);

  // Publish: the observers use the current actually applied from now on.
  Outgoing out;
  hapnet_msg_StateSample& m = out.sample;
  m.side = config_.side == Side::kMaster ? 0 : 1;
  m.axes = static_cast<std::uint8_t>(n);
  m.phase = kNoPhase;
  if (scenario_started_ && !config_.scenario.phases.empty()) {
    m.phase = static_cast<std::uint8_t>(config_.scenario.PhaseIndexAt(t_s - scenario_origin_s_));
  }
  m.coupling_state = static_cast<std::uint8_t>(sup.state);
  m.status = (control_status_ & control::kCurrentSaturated ? kStatusSaturated : 0u) |
             (control_status_ & control::kNonFiniteCommand ? kStatusNonFinite : 0u) |
             (read_status != DriveStatus::kOk ? kStatusDriveFault : 0u) |
             (sup.state == CouplingState::kSafe ? kStatusSafe : 0u);
  m.session_id = session_id_;
  m.sequence_number = ++sequence_;
  m.sample_time_ns = RealtimeNs();
  m.monotonic_time_ns = cycle_start;
  for (int i = 0; i < kMaxAxes; ++i) {
    const bool used = i < n;
    m.position_m[i] = used ? local.position_m(i) : 0.0;
    m.velocity_m_per_s[i] = used ? local.velocity_m_per_s(i) : 0.0;
    m.force_N[i] = used ? local.force_N(i) : 0.0;
    m.current_A[i] = used ? current_(i) : 0.0;
  }
  m.coupling = sup.bilateral_weight;
  m.echo_sequence = have_peer_ ? peer_sequence_ : 0;
  m.echo_hold_ns = 0;
  m.last_round_trip_ns = last_round_trip_ns_.load(std::memory_order_relaxed);
  out.echo_rx_monotonic_ns = peer_rx_ns_;
  if (!outbox_.Push(out)) ++stats_.send_queue_full;
  sem_post(&send_signal_);

  ++stats_.cycles;
  live_cycles_.store(stats_.cycles, std::memory_order_relaxed);
  live_state_.store(static_cast<int>(sup.state), std::memory_order_relaxed);
  stats_.wakeup_latency.Add(wake_latency_ns);
  if (have_peer_) stats_.peer_age.Add(static_cast<std::int64_t>(peer_age_s * 1e9));
  stats_.compute_time.Add(MonotonicNs() - cycle_start);
}

const char* NodeEventName(NodeEvent::Kind k) noexcept {
  switch (k) {
    case NodeEvent::Kind::kStartedRampIn:
      return "ramp_in";
    case NodeEvent::Kind::kCoupled:
      return "coupled";
    case NodeEvent::Kind::kEnteredSafe:
      return "safe";
  }
  return "unknown";
}

void BilateralNode::DrainEvents() {
  NodeEvent e;
  while (events_.Pop(e)) {
    if (event_log_.size() < kMaxEventLog) {
      event_log_.push_back(e);
    } else {
      ++events_not_listed_;
    }
    const char* side = control::SideName(config_.side);
    switch (e.kind) {
      case NodeEvent::Kind::kStartedRampIn:
        spdlog::info(
            "{}: t={:.3f} s: peer seen (sample age {:.1f} ms), aligning and ramping the "
            "coupling in over {:.2f} s",
            side, e.t_s, e.peer_age_s * 1e3, config_.watchdog.ramp_in_s);
        break;
      case NodeEvent::Kind::kCoupled:
        spdlog::info("{}: t={:.3f} s: coupled", side, e.t_s);
        break;
      case NodeEvent::Kind::kEnteredSafe:
        if (e.reason == SafeReason::kDriveFault) {
          // The drive wrote its text before the loop queued the event (release/acquire).
          spdlog::error(
              "{}: t={:.3f} s: SAFE STATE (drive fault): {}; drives quick-stopped and "
              "disabled",
              side, e.t_s, drive_->fault_text());
          break;
        }
        spdlog::warn(
            "{}: t={:.3f} s: SAFE STATE ({}): newest peer sample {:.1f} ms old "
            "(timeout {:.1f} ms, wakeup latency {:.3f} ms); drives {}",
            side, e.t_s, SafeReasonName(e.reason), e.peer_age_s * 1e3,
            config_.watchdog.peer_timeout_s * 1e3, e.wake_latency_s * 1e3,
            config_.watchdog.safe_action == SafeAction::kHold ? "hold position"
                                                              : "ramp to zero and disable");
        break;
    }
  }
}

void BilateralNode::Run(const std::atomic<bool>& stop) {
  StartCommunication();
  loop_done_ = false;
  std::atomic<bool> loop_stop{false};
  std::vector<std::string> rt_warnings;
  std::thread loop([&] {
    rt_warnings = ApplyRealtime(config_.realtime);
    LoopTimer timer(static_cast<std::int64_t>(std::llround(1e9 / config_.rate_hz)));
    timer.Start();
    origin_ns_ = timer.deadline_ns();
    while (!loop_stop.load(std::memory_order_relaxed)) {
      const std::int64_t latency = timer.WaitNext();
      const double t = static_cast<double>(MonotonicNs() - origin_ns_ - latency) * 1e-9;
      Cycle(t, latency);
      stats_.overruns = timer.overruns();
      if (config_.duration_s > 0 && t >= config_.duration_s) break;
      if (config_.stop_at_scenario_end && config_.side == Side::kMaster && scenario_started_ &&
          t - scenario_origin_s_ >= config_.scenario.duration_s()) {
        break;
      }
    }
    loop_done_ = true;
  });
  bool warned = false;
  auto next_status = std::chrono::steady_clock::now();
  while (!loop_done_.load() && !stop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!warned && live_cycles_.load() > 0) {
      for (const auto& w : rt_warnings) spdlog::warn("{}: {}", control::SideName(config_.side), w);
      warned = true;
    }
    DrainEvents();
    if (config_.status_interval_s > 0 && std::chrono::steady_clock::now() >= next_status) {
      next_status +=
          std::chrono::milliseconds(static_cast<long>(config_.status_interval_s * 1000.0));
      const double progress = config_.duration_s > 0
                                  ? 100.0 * static_cast<double>(live_cycles_.load()) /
                                        (config_.duration_s * config_.rate_hz)
                                  : 0.0;
      spdlog::info("{}: {}cycles {} state {} peer accepted {} lost {} rtt {:.1f} us",
                   control::SideName(config_.side),
                   config_.duration_s > 0 ? fmt::format("{:5.1f}% ", progress) : std::string(),
                   live_cycles_.load(),
                   CouplingStateName(static_cast<CouplingState>(live_state_.load())),
                   live_accepted_.load(), live_lost_.load(),
                   static_cast<double>(last_round_trip_ns_.load()) / 1000.0);
    }
  }
  loop_stop = true;
  loop.join();
  if (peer_watch_) stats_.refused_participants = peer_watch_->reported();
  DrainEvents();
  // Leave the drives safe: ramp nothing more, just disable.
  drive_->Deactivate();
  StopCommunication();
  stats_.events_dropped = events_.dropped();
}

std::string BilateralNode::StatsJson() const {
  const NodeStats& s = stats_;
  std::ostringstream j;
  j << "{\n  \"side\": \"" << control::SideName(config_.side) << "\",\n"
    << "  \"rate_hz\": " << config_.rate_hz << ",\n"
    << "  \"axes\": " << config_.axes() << ",\n"
    << "  \"cycles\": " << s.cycles << ",\n"
    << "  \"overruns\": " << s.overruns << ",\n"
    << "  \"final_state\": \"" << CouplingStateName(supervisor_.state()) << "\",\n"
    << "  \"final_reason\": \"" << SafeReasonName(supervisor_.reason()) << "\",\n"
    << "  \"wakeup_latency\": " << HistJson(s.wakeup_latency) << ",\n"
    << "  \"compute_time\": " << HistJson(s.compute_time) << ",\n"
    << "  \"round_trip\": " << HistJson(s.round_trip) << ",\n"
    << "  \"peer_age\": " << HistJson(s.peer_age) << ",\n"
    << "  \"saturated_cycles\": " << s.saturated_cycles << ",\n"
    << "  \"stale_cycles\": " << s.stale_cycles << ",\n"
    << "  \"safe_entries\": " << s.safe_entries << ",\n"
    << "  \"ramp_ins\": " << s.ramp_ins << ",\n"
    << "  \"max_safe_detection_ms\": " << s.max_safe_detection_s * 1e3 << ",\n"
    << "  \"peer_timeout_ms\": " << config_.watchdog.peer_timeout_s * 1e3 << ",\n"
    << "  \"period_ms\": " << config_.period_s() * 1e3 << ",\n"
    << "  \"max_ramp_force_step_N\": " << s.max_ramp_force_step_N << ",\n"
    << "  \"max_coupled_force_step_N\": " << s.max_coupled_force_step_N << ",\n"
    << "  \"sent\": " << s.sent << ",\n"
    << "  \"send_errors\": " << s.send_errors << ",\n"
    << "  \"send_queue_full\": " << s.send_queue_full << ",\n"
    << "  \"received\": " << s.received << ",\n"
    << "  \"accepted\": " << s.accepted << ",\n"
    << "  \"lost\": " << s.lost << ",\n"
    << "  \"duplicates\": " << s.duplicates << ",\n"
    << "  \"out_of_order\": " << s.out_of_order << ",\n"
    << "  \"invalid\": " << s.invalid << ",\n"
    << "  \"peer_sessions\": " << s.sessions << ",\n"
    << "  \"events_dropped\": " << s.events_dropped << ",\n"
    << "  \"emulated_lost\": " << s.emulated_lost << ",\n"
    << "  \"max_excursion_m\": " << s.max_excursion_m << ",\n"
    << "  \"security\": " << (config_.dds.security.enabled ? "true" : "false") << ",\n"
    << "  \"security_messages\": " << dds::SecurityMessageCount() << ",\n"
    << "  \"refused_participants\": " << s.refused_participants << ",\n"
    << "  \"first_safe_monotonic_ns\": " << s.first_safe_monotonic_ns << ",\n"
    << "  \"first_safe_reason\": \"" << SafeReasonName(s.first_safe_reason) << "\",\n"
    << "  \"events_not_listed\": " << events_not_listed_ << ",\n"
    << "  \"events\": [";
  for (std::size_t i = 0; i < event_log_.size(); ++i) {
    const NodeEvent& e = event_log_[i];
    j << (i ? ",\n" : "\n") << "    {\"kind\": \"" << NodeEventName(e.kind) << "\", \"reason\": \""
      << SafeReasonName(e.reason) << "\", \"t_s\": " << e.t_s
      << ", \"monotonic_ns\": " << e.monotonic_ns << ", \"peer_age_ms\": " << e.peer_age_s * 1e3
      << ", \"wake_latency_ms\": " << e.wake_latency_s * 1e3
      << ", \"ramp_force_step_N\": " << e.ramp_force_step_N << "}";
  }
  j << (event_log_.empty() ? "],\n" : "\n  ],\n") << "  \"drive\": " << drive_->StatsJson()
    << "\n}\n";
  return j.str();
}

void BilateralNode::WriteLatencyRecord(const std::string& path) const {
  if (path.empty()) return;
  std::ofstream out(path);
  char host[256] = "";
  gethostname(host, sizeof(host) - 1);
  out << "# side: " << control::SideName(config_.side) << "\n# host: " << host
      << "\n# rate_hz: " << config_.rate_hz
      << "\n# mode: " << (config_.standalone ? "standalone" : "in situ") << "\n# sample_bytes: "
      << (config_.payload_bytes > 0
              ? 36 + config_.payload_bytes  // probe header (side .. echo_hold, length) + payload
              : static_cast<int>(sizeof(hapnet_msg_StateSample)))
      << "\n"
      << "peer_seq,echo_seq,t1_ns,t2_ns,t3_ns,t4_ns,rtt_ns\n";
  for (std::size_t i = 0; i < latency_count_; ++i) {
    const LatencyRecord& r = latency_records_[i];
    out << r.peer_sequence << ',' << r.echo_sequence << ',' << r.t1 << ',' << r.t2 << ',' << r.t3
        << ',' << r.t4 << ',' << r.round_trip << '\n';
  }
  if (!out) throw std::runtime_error(path + ": cannot write the latency recording");
  const std::filesystem::path p(path);
  const std::string loop_path =
      (p.parent_path() / (p.stem().string() + "-loop" + p.extension().string())).string();
  std::ofstream loop(loop_path);
  loop << "# side: " << control::SideName(config_.side) << "\n# rate_hz: " << config_.rate_hz
       << "\nbin_start_us,wakeup_latency,compute_time,peer_age\n";
  const auto& w = stats_.wakeup_latency.bins();
  const auto& c = stats_.compute_time.bins();
  const auto& a = stats_.peer_age.bins();
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (w[i] == 0 && c[i] == 0 && a[i] == 0) continue;
    loop << i << ',' << w[i] << ',' << c[i] << ',' << a[i] << '\n';
  }
  if (!loop) throw std::runtime_error(loop_path + ": cannot write the loop-timing histograms");
}

std::string BilateralNode::StatsText() const {
  const NodeStats& s = stats_;
  std::ostringstream t;
  t << control::SideName(config_.side) << " statistics: " << s.cycles << " cycles at "
    << config_.rate_hz << " Hz, " << s.overruns << " overruns\n"
    << "  wakeup latency us  p50 " << Us(s.wakeup_latency.Percentile(50)) << "  p99 "
    << Us(s.wakeup_latency.Percentile(99)) << "  max " << Us(s.wakeup_latency.max_ns()) << "\n"
    << "  compute time us    p50 " << Us(s.compute_time.Percentile(50)) << "  p99 "
    << Us(s.compute_time.Percentile(99)) << "  max " << Us(s.compute_time.max_ns()) << "\n"
    << "  round trip us      p50 " << Us(s.round_trip.Percentile(50)) << "  p99 "
    << Us(s.round_trip.Percentile(99)) << "  max " << Us(s.round_trip.max_ns()) << " ("
    << s.round_trip.count() << " samples)\n"
    << "  peer: received " << s.received << ", accepted " << s.accepted << ", lost " << s.lost
    << ", duplicates " << s.duplicates << ", out of order " << s.out_of_order << ", invalid "
    << s.invalid << ", sessions " << s.sessions << "\n"
    << "  sent " << s.sent << " (errors " << s.send_errors << "), safe entries " << s.safe_entries
    << ", ramp-ins " << s.ramp_ins << ", stale cycles " << s.stale_cycles << ", saturated cycles "
    << s.saturated_cycles << "\n"
    << "  final state " << CouplingStateName(supervisor_.state()) << " ("
    << SafeReasonName(supervisor_.reason()) << ")\n";
  return t.str();
}

}  // namespace hapnet::node
