#include "hapnet/link/peer_inbox.hpp"

#include <algorithm>
#include <cmath>

#include "hapnet/latency/record.hpp"

namespace hapnet::link {

void ToSideState(const PeerSample& s, int axes, control::SideState& st) noexcept {
  st.position_m.resize(axes);
  st.velocity_m_per_s.resize(axes);
  st.force_N.resize(axes);
  st.current_A.resize(axes);
  st.energy_in_J.resize(axes);
  st.force_impulse_N_s.resize(axes);
  st.model_position_m.resize(axes);
  st.model_force_N.resize(axes);
  st.model_stiffness_N_per_m.resize(axes);
  st.mediation = s.mediation;
  for (int i = 0; i < axes; ++i) {
    st.position_m(i) = s.position_m[i];
    st.velocity_m_per_s(i) = s.velocity_m_per_s[i];
    st.force_N(i) = s.force_N[i];
    st.current_A(i) = s.current_A[i];
    st.energy_in_J(i) = s.channel_energy_J[i];
    st.force_impulse_N_s(i) = s.force_impulse_N_s[i];
    st.model_position_m(i) = s.model_position_m[i];
    st.model_force_N(i) = s.model_force_N[i];
    st.model_stiffness_N_per_m(i) = s.model_stiffness_N_per_m[i];
  }
}

void FromSideState(const control::SideState& st, PeerSample& s) noexcept {
  const int n = static_cast<int>(st.position_m.size());
  const int energies = std::min(n, static_cast<int>(st.energy_in_J.size()));
  const int impulses = std::min(n, static_cast<int>(st.force_impulse_N_s.size()));
  const int models =
      std::min(n, static_cast<int>(std::min({st.model_position_m.size(), st.model_force_N.size(),
                                             st.model_stiffness_N_per_m.size()})));
  s.mediation = st.mediation;
  for (int i = 0; i < n; ++i) {
    s.position_m[i] = st.position_m(i);
    s.velocity_m_per_s[i] = st.velocity_m_per_s(i);
    s.force_N[i] = st.force_N(i);
    s.current_A[i] = st.current_A(i);
    s.channel_energy_J[i] = i < energies ? st.energy_in_J(i) : 0.0;
    s.force_impulse_N_s[i] = i < impulses ? st.force_impulse_N_s(i) : 0.0;
    s.model_position_m[i] = i < models ? static_cast<float>(st.model_position_m(i)) : 0.0f;
    s.model_force_N[i] = i < models ? static_cast<float>(st.model_force_N(i)) : 0.0f;
    s.model_stiffness_N_per_m[i] =
        i < models ? static_cast<float>(st.model_stiffness_N_per_m(i)) : 0.0f;
  }
  for (int i = n; i < kMaxAxes; ++i) {
    s.position_m[i] = s.velocity_m_per_s[i] = s.force_N[i] = s.current_A[i] = 0.0;
    s.channel_energy_J[i] = s.force_impulse_N_s[i] = 0.0;
    s.model_position_m[i] = s.model_force_N[i] = s.model_stiffness_N_per_m[i] = 0.0f;
  }
}

PeerInbox::PeerInbox(control::Side own_side, int axes, const Impairment& impairment, double rate_hz,
                     latency::LatencyRecord* record)
    : peer_side_(own_side == control::Side::kMaster ? 1 : 0),
      axes_(axes),
      record_(record),
      sent_monotonic_(kSendRing, 0),
      sent_realtime_(kSendRing, 0),
      sent_sequence_(kSendRing, 0) {
  if (impairment.enabled()) {
    const double in_flight_s = impairment.delay_s + impairment.jitter_s;
    emulator_ = std::make_unique<DelayLine<Arrival>>(
        impairment, static_cast<std::size_t>(std::ceil(in_flight_s * rate_hz * 1.5)) + 16);
  }
  ToSideState(newest_.sample, axes, newest_state_);
}

PeerInbox::Rejection PeerInbox::Check(const PeerSample& s) const noexcept {
  if (s.side != peer_side_ || s.axes != axes_ || s.sequence == 0) return Rejection::kHeader;
  for (int i = 0; i < axes_; ++i) {
    if (!std::isfinite(s.position_m[i]) || !std::isfinite(s.velocity_m_per_s[i]) ||
        !std::isfinite(s.force_N[i]) || !std::isfinite(s.channel_energy_J[i]) ||
        !std::isfinite(s.force_impulse_N_s[i]) || !std::isfinite(s.model_position_m[i]) ||
        !std::isfinite(s.model_force_N[i]) || !std::isfinite(s.model_stiffness_N_per_m[i])) {
      return Rejection::kNonFinite;
    }
  }
  return std::isfinite(s.coupling) && std::isfinite(s.mediation) ? Rejection::kNone
                                                                 : Rejection::kNonFinite;
}

void PeerInbox::Offer(const Arrival& a) noexcept {
  ++counters_.received;
  const Rejection check = Check(a.sample);
  if (check != Rejection::kNone) {
    ++counters_.invalid;
    ++(check == Rejection::kHeader ? counters_.invalid_header : counters_.invalid_non_finite);
    return;
  }
  using V = PeerSequenceTracker::Verdict;
  const V verdict = tracker_.Offer(a.sample.session_id, a.sample.sequence, a.rx_monotonic_ns,
                                   a.sample.monotonic_time_ns);
  if (verdict == V::kImplausibleJump || verdict == V::kSessionFlap) {
    ++counters_.invalid;
    ++(verdict == V::kImplausibleJump ? counters_.invalid_jump : counters_.invalid_session);
    return;
  }
  counters_.accepted = tracker_.accepted();
  counters_.lost = tracker_.lost();
  counters_.duplicates = tracker_.duplicates();
  counters_.out_of_order = tracker_.out_of_order();
  counters_.sessions = tracker_.sessions();
  if (verdict != V::kAccepted) return;
  if (emulator_) {
    Arrival held = a;  // the emulator keeps its own copy; the epoch goes with it
    held.stream_epoch = tracker_.epoch();
    emulator_->Push(held, a.rx_monotonic_ns);
    counters_.emulated_lost = emulator_->lost();
  } else {
    Deliver(a, a.rx_monotonic_ns, tracker_.epoch());
  }
}

void PeerInbox::NoteSent(std::uint64_t sequence, std::int64_t monotonic_ns,
                         std::int64_t realtime_ns) noexcept {
  const std::size_t i = sequence % kSendRing;
  sent_sequence_[i] = sequence;
  sent_monotonic_[i] = monotonic_ns;
  sent_realtime_[i] = realtime_ns;
}

void PeerInbox::Deliver(const Arrival& a, std::int64_t arrival_ns, std::uint32_t epoch) noexcept {
  const PeerSample& s = a.sample;
  if (have_peer_ && epoch == newest_.stream_epoch && s.sequence <= newest_.sample.sequence) {
    ++counters_.stale;
    return;
  }
  ++counters_.delivered;
  if (s.session_id != delay_session_) {
    delay_variation_.Reset();
    delay_session_ = s.session_id;
  }
  // The peer's monotonic clock where the sample has it (never stepped); latency probes carry only
  // the realtime source timestamp.
  const std::int64_t rx_realtime = a.rx_realtime_ns + (arrival_ns - a.rx_monotonic_ns);
  excess_ns_ = s.monotonic_time_ns != 0 ? delay_variation_.Add(s.monotonic_time_ns, arrival_ns)
                                        : delay_variation_.Add(a.source_time_ns, rx_realtime);
  std::int64_t rtt = 0;
  std::int64_t t1 = 0;
  if (s.echo_sequence != 0) {
    const std::size_t i = s.echo_sequence % kSendRing;
    if (sent_sequence_[i] == s.echo_sequence) {
      rtt = arrival_ns - sent_monotonic_[i] - s.echo_hold_ns;
      t1 = sent_realtime_[i];
    }
    if (rtt > 0 && rtt < 10'000'000'000LL) {
      round_trip_.Add(rtt);
      last_rtt_ns_ = rtt;
      rtt_floor_ns_ = rtt_floor_.Add(rtt, arrival_ns);
    } else {
      rtt = 0;
    }
  }
  if (record_ != nullptr) {
    record_->Add({s.sequence, s.echo_sequence, t1, a.source_time_ns - s.echo_hold_ns,
                  a.source_time_ns, rx_realtime, rtt});
  }
  newest_ = a;
  newest_.stream_epoch = epoch;
  newest_.rx_monotonic_ns = arrival_ns;
  newest_.rx_realtime_ns = rx_realtime;
  if (!have_peer_) first_arrival_ns_ = arrival_ns;
  have_peer_ = true;
  fresh_ = true;
}

bool PeerInbox::Update(std::int64_t now_ns) noexcept {
  if (emulator_) {
    emulator_->Release(
        now_ns, [this](const Arrival& a, std::int64_t due) { Deliver(a, due, a.stream_epoch); });
  }
  const bool fresh = fresh_;
  fresh_ = false;
  if (fresh) ToSideState(newest_.sample, axes_, newest_state_);
  return fresh;
}

double PeerInbox::AgeS(std::int64_t now_ns) const noexcept {
  if (!have_peer_) return 1e9;
  const double transit_s = 1e-9 * static_cast<double>(rtt_floor_ns_ / 2 + excess_ns_);
  return static_cast<double>(now_ns - newest_.rx_monotonic_ns) * 1e-9 + transit_s;
}

}  // namespace hapnet::link

namespace hapnet::link {

bool PeerInbox::AgeKnown(std::int64_t now_ns) const noexcept {
  return have_peer_ && (rtt_floor_ns_ > 0 || now_ns - first_arrival_ns_ >= kAgeUnknownLimitNs);
}

control::PeerView PeerInbox::View(std::int64_t now_ns, bool new_sample) const noexcept {
  control::PeerView v;
  v.state = have_peer_ ? &newest_state_ : nullptr;
  v.age_s = AgeS(now_ns);
  v.new_sample = new_sample;
  v.stream_epoch = have_peer_ ? newest_.stream_epoch : 0;
  v.sequence = have_peer_ ? newest_.sample.sequence : 0;
  v.age_known = AgeKnown(now_ns);
  v.one_way_delay_s = 1e-9 * static_cast<double>(rtt_floor_ns_ / 2);
  v.since_arrival_s =
      have_peer_ ? static_cast<double>(now_ns - newest_.rx_monotonic_ns) * 1e-9 : 1e9;
  v.sample_time_s = have_peer_ ? static_cast<double>(newest_.sample.monotonic_time_ns) * 1e-9 : 0.0;
  return v;
}

}  // namespace hapnet::link
