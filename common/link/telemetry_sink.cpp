#include "hapnet/link/telemetry_sink.hpp"

#include <cstring>

namespace hapnet::link {

void ToCycleRecord(const PeerSample& s, int axes, float peer_age_s, CycleRecord& r) noexcept {
  r.sequence = s.sequence;
  r.sample_time_ns = s.sample_time_ns;
  r.monotonic_time_ns = s.monotonic_time_ns;
  r.status = s.status;
  r.phase = s.phase;
  r.coupling_state = s.coupling_state;
  r.coupling = s.coupling;
  r.mediation = s.mediation;
  r.last_round_trip_ns = s.last_round_trip_ns;
  r.peer_age_s = peer_age_s;
  const std::size_t bytes = static_cast<std::size_t>(axes) * sizeof(double);
  std::memcpy(r.position_m, s.position_m, bytes);
  std::memcpy(r.velocity_m_per_s, s.velocity_m_per_s, bytes);
  std::memcpy(r.force_N, s.force_N, bytes);
  std::memcpy(r.current_A, s.current_A, bytes);
}

}  // namespace hapnet::link
