#include "hapnet/dds/peer_link.hpp"

#include <time.h>

#include <cstring>

#include "hapnet.h"

namespace hapnet::dds {
namespace {

std::int64_t Now(clockid_t clock) noexcept {
  timespec ts{};
  clock_gettime(clock, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void ToWire(const link::PeerSample& s, hapnet_msg_StateSample& m) noexcept {
  m.side = s.side;
  m.axes = s.axes;
  m.phase = s.phase;
  m.coupling_state = s.coupling_state;
  m.status = s.status;
  m.session_id = s.session_id;
  m.sequence_number = s.sequence;
  m.sample_time_ns = s.sample_time_ns;
  m.monotonic_time_ns = s.monotonic_time_ns;
  std::memcpy(m.position_m, s.position_m, sizeof m.position_m);
  std::memcpy(m.velocity_m_per_s, s.velocity_m_per_s, sizeof m.velocity_m_per_s);
  std::memcpy(m.force_N, s.force_N, sizeof m.force_N);
  std::memcpy(m.current_A, s.current_A, sizeof m.current_A);
  m.coupling = s.coupling;
  m.echo_sequence = s.echo_sequence;
  m.echo_hold_ns = s.echo_hold_ns;
  m.last_round_trip_ns = s.last_round_trip_ns;
  std::memcpy(m.channel_energy_J, s.channel_energy_J, sizeof m.channel_energy_J);
  std::memcpy(m.force_impulse_N_s, s.force_impulse_N_s, sizeof m.force_impulse_N_s);
  std::memcpy(m.model_position_m, s.model_position_m, sizeof m.model_position_m);
  std::memcpy(m.model_force_N, s.model_force_N, sizeof m.model_force_N);
  std::memcpy(m.model_stiffness_N_per_m, s.model_stiffness_N_per_m,
              sizeof m.model_stiffness_N_per_m);
  m.mediation = s.mediation;
}

void FromWire(const hapnet_msg_StateSample& m, link::PeerSample& s) noexcept {
  s.side = m.side;
  s.axes = m.axes;
  s.phase = m.phase;
  s.coupling_state = m.coupling_state;
  s.status = m.status;
  s.session_id = m.session_id;
  s.sequence = m.sequence_number;
  s.sample_time_ns = m.sample_time_ns;
  s.monotonic_time_ns = m.monotonic_time_ns;
  std::memcpy(s.position_m, m.position_m, sizeof s.position_m);
  std::memcpy(s.velocity_m_per_s, m.velocity_m_per_s, sizeof s.velocity_m_per_s);
  std::memcpy(s.force_N, m.force_N, sizeof s.force_N);
  std::memcpy(s.current_A, m.current_A, sizeof s.current_A);
  s.coupling = m.coupling;
  s.echo_sequence = m.echo_sequence;
  s.echo_hold_ns = m.echo_hold_ns;
  s.last_round_trip_ns = m.last_round_trip_ns;
  std::memcpy(s.channel_energy_J, m.channel_energy_J, sizeof s.channel_energy_J);
  std::memcpy(s.force_impulse_N_s, m.force_impulse_N_s, sizeof s.force_impulse_N_s);
  std::memcpy(s.model_position_m, m.model_position_m, sizeof s.model_position_m);
  std::memcpy(s.model_force_N, m.model_force_N, sizeof s.model_force_N);
  std::memcpy(s.model_stiffness_N_per_m, m.model_stiffness_N_per_m,
              sizeof s.model_stiffness_N_per_m);
  s.mediation = m.mediation;
}

}  // namespace

int StateSampleBytes() noexcept { return static_cast<int>(sizeof(hapnet_msg_StateSample)); }

int ProbeBytes(int payload_bytes) noexcept {
  // CDR aligns every primitive to its own size (up to 8), from the start of the payload.
  std::size_t at = 0;
  const auto field = [&at](std::size_t size) { at = (at + size - 1) / size * size + size; };
  const hapnet_msg_LatencyProbe p{};
  field(sizeof p.side);
  field(sizeof p.session_id);
  field(sizeof p.sequence_number);
  field(sizeof p.echo_sequence);
  field(sizeof p.echo_hold_ns);
  field(sizeof p.payload._length);
  // The serialized data is padded to a multiple of 4 (the encapsulation options say by how much).
  return static_cast<int>((at + static_cast<std::size_t>(payload_bytes) + 3) / 4 * 4);
}

DdsPeerLink::DdsPeerLink(const Participant& participant, control::Side side, int axes,
                         int payload_bytes, bool publish_from_thread)
    : axes_(axes), payload_bytes_(payload_bytes) {
  const bool probe = payload_bytes > 0;
  const dds_topic_descriptor_t* desc =
      probe ? &hapnet_msg_LatencyProbe_desc : &hapnet_msg_StateSample_desc;
  const std::string suffix = probe ? "_probe" : "_state";
  const std::string own = control::SideName(side);
  const std::string peer = side == control::Side::kMaster ? "slave" : "master";
  if (probe) payload_.assign(static_cast<std::size_t>(payload_bytes), 0xA5);
  writer_topic_ = CreateTopic(participant, desc, own + suffix);
  reader_topic_ = CreateTopic(participant, desc, peer + suffix);
  dds_qos_t* wqos = CreateRealtimeQos(Endpoint::kWriter);
  writer_ = Entity(dds_create_writer(participant.get(), writer_topic_.get(), wqos, nullptr));
  dds_delete_qos(wqos);
  dds_listener_t* listener = dds_create_listener(this);
  dds_lset_data_available(listener, &DdsPeerLink::OnDataAvailable);
  dds_qos_t* rqos = CreateRealtimeQos(Endpoint::kReader);
  reader_ = Entity(dds_create_reader(participant.get(), reader_topic_.get(), rqos, listener));
  dds_delete_listener(listener);
  dds_delete_qos(rqos);
  Check(writer_.get(), "dds_create_writer " + own + suffix);
  Check(reader_.get(), "dds_create_reader " + peer + suffix);
  if (publish_from_thread) {
    if (sem_init(&send_signal_, 0, 0) != 0) throw DdsError("sem_init failed");
    sender_ = std::thread([this] { SendLoop(); });
  }
}

void DdsPeerLink::SendLoop() noexcept {
  while (!closing_.load(std::memory_order_relaxed)) {
    sem_wait(&send_signal_);
    Outgoing o;
    while (outbound_.Pop(o)) {
      if (Write(o.sample, o.source_time_ns)) {
        thread_sent_.fetch_add(1, std::memory_order_relaxed);
      } else {
        thread_errors_.fetch_add(1, std::memory_order_relaxed);
      }
    }
  }
}

DdsPeerLink::~DdsPeerLink() {
  // Detach the listener before the queue goes: Cyclone waits for a running callback to return.
  closing_.store(true);
  if (sender_.joinable()) {
    sem_post(&send_signal_);
    sender_.join();
    sem_destroy(&send_signal_);
  }
  if (reader_.get() > 0) dds_set_listener(reader_.get(), nullptr);
}

void DdsPeerLink::OnDataAvailable(dds_entity_t reader, void* arg) {
  static_cast<DdsPeerLink*>(arg)->TakeAll(reader);
}

void DdsPeerLink::TakeAll(dds_entity_t reader) noexcept {
  constexpr int kMax = 16;
  void* loans[kMax];
  dds_sample_info_t infos[kMax];
  while (!closing_.load(std::memory_order_relaxed)) {
    for (void*& l : loans) l = nullptr;
    const dds_return_t k = dds_take(reader, loans, infos, kMax, kMax);
    if (k <= 0) return;
    const std::int64_t rx = Now(CLOCK_MONOTONIC);
    const std::int64_t rx_realtime = Now(CLOCK_REALTIME);
    if (!receiving_.load(std::memory_order_acquire)) {
      before_start_.fetch_add(static_cast<std::uint64_t>(k), std::memory_order_relaxed);
      dds_return_loan(reader, loans, k);
      if (k < kMax) return;
      continue;
    }
    for (int i = 0; i < k; ++i) {
      if (!infos[i].valid_data) continue;
      link::Arrival a;
      a.rx_monotonic_ns = rx;
      a.rx_realtime_ns = rx_realtime;
      a.source_time_ns = infos[i].source_timestamp;
      if (payload_bytes_ > 0) {
        // Probe samples stand for state samples at rest: only sequence and echo fields matter.
        const auto* p = static_cast<const hapnet_msg_LatencyProbe*>(loans[i]);
        a.sample.side = p->side;
        a.sample.axes = static_cast<std::uint8_t>(axes_);
        a.sample.session_id = p->session_id;
        a.sample.sequence = p->sequence_number;
        a.sample.echo_sequence = p->echo_sequence;
        a.sample.echo_hold_ns = p->echo_hold_ns;
      } else {
        FromWire(*static_cast<const hapnet_msg_StateSample*>(loans[i]), a.sample);
      }
      if (!inbound_.Push(a)) overflow_.fetch_add(1, std::memory_order_relaxed);
    }
    dds_return_loan(reader, loans, k);
    if (k < kMax) return;
  }
}

bool DdsPeerLink::Publish(const link::PeerSample& sample, std::int64_t /*now_monotonic_ns*/,
                          std::int64_t now_realtime_ns) noexcept {
  if (sender_.joinable()) {
    if (!outbound_.Push({sample, now_realtime_ns})) {
      outbound_full_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    sem_post(&send_signal_);
    return true;
  }
  const bool ok = Write(sample, now_realtime_ns);
  if (ok) {
    ++sent_;
  } else {
    ++send_errors_;
  }
  return ok;
}

bool DdsPeerLink::Write(const link::PeerSample& sample, std::int64_t now_realtime_ns) noexcept {
  dds_return_t rc = 0;
  if (payload_bytes_ > 0) {
    hapnet_msg_LatencyProbe probe{};
    probe.side = sample.side;
    probe.session_id = sample.session_id;
    probe.sequence_number = sample.sequence;
    probe.echo_sequence = sample.echo_sequence;
    probe.echo_hold_ns = sample.echo_hold_ns;
    probe.payload._maximum = static_cast<std::uint32_t>(payload_.size());
    probe.payload._length = static_cast<std::uint32_t>(payload_.size());
    probe.payload._buffer = payload_.data();
    probe.payload._release = false;
    rc = dds_write_ts(writer_.get(), &probe, now_realtime_ns);
  } else {
    hapnet_msg_StateSample m;
    ToWire(sample, m);
    rc = dds_write_ts(writer_.get(), &m, now_realtime_ns);
  }
  return rc >= 0;
}

int DdsPeerLink::Receive(link::Arrival* out, int max) noexcept {
  if (!receiving_.load(std::memory_order_relaxed))
    receiving_.store(true, std::memory_order_release);
  int k = 0;
  while (k < max && inbound_.Pop(out[k])) ++k;
  return k;
}

link::LinkCounters DdsPeerLink::counters() const noexcept {
  link::LinkCounters c;
  c.sent = sent_ + thread_sent_.load(std::memory_order_relaxed);
  c.send_errors = send_errors_ + thread_errors_.load(std::memory_order_relaxed) +
                  outbound_full_.load(std::memory_order_relaxed);
  c.receive_overflow = overflow_.load(std::memory_order_relaxed);
  c.before_start = before_start_.load(std::memory_order_relaxed);
  return c;
}

}  // namespace hapnet::dds
