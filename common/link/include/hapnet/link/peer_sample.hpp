#pragma once
/// @file
/// A side's sample as exchanged with its peer, independent of the transport: the fields of the
/// IDL's hapnet::msg::StateSample as plain C++ (the DDS link converts), and what the receiving
/// side knows of its arrival.

#include <cstdint>

#include "hapnet/control/side_controller.hpp"
#include "hapnet/modal/types.hpp"

namespace hapnet::link {

/// Phase value of a sample outside any scenario phase.
inline constexpr std::uint8_t kNoPhase = 255;

/// One published sample. Entries beyond `axes` are 0.
struct PeerSample {
  std::uint8_t side = 0;            ///< 0 master, 1 slave.
  std::uint8_t axes = 0;            ///< N, 1..kMaxAxes.
  std::uint8_t phase = kNoPhase;    ///< Scenario phase index (simulated master), kNoPhase: none.
  std::uint8_t coupling_state = 0;  ///< control::CouplingState.
  std::uint32_t status = 0;         ///< control::SampleStatus bits.
  std::uint32_t session_id = 0;     ///< Random per publisher run: a restart is a new session.
  std::uint64_t sequence = 0;       ///< 1, 2, 3, ... per session.
  std::int64_t sample_time_ns = 0;  ///< CLOCK_REALTIME at the sample. Unit: [ns].
  /// CLOCK_MONOTONIC of the instant the sample stands for: the cycle's deadline. Unit: [ns].
  std::int64_t monotonic_time_ns = 0;
  double position_m[kMaxAxes]{};        ///< Unit: [m].
  double velocity_m_per_s[kMaxAxes]{};  ///< Unit: [m/s].
  double force_N[kMaxAxes]{};           ///< RFOB reaction force estimate. Unit: [N].
  double current_A[kMaxAxes]{};         ///< Current reference applied. Unit: [A].
  double coupling = 0.0;                ///< Bilateral weight in [0, 1].
  std::uint64_t echo_sequence = 0;      ///< The peer sequence echoed (0: none yet).
  std::int64_t echo_hold_ns = 0;        ///< From receiving echo_sequence to sending this. [ns]
  std::int64_t last_round_trip_ns = 0;  ///< The sender's latest round trip, 0: none. Unit: [ns].
  double channel_energy_J[kMaxAxes]{};  ///< Cumulative channel input energy (TDPA). Unit: [J].
  /// Integral of force_N over the sender's cycles since it started. Unit: [N s].
  double force_impulse_N_s[kMaxAxes]{};
  /// Model mediation: the sender's contact model per axis (control::ContactModel). Unit: [m].
  /// Single precision, as on the wire.
  float model_position_m[kMaxAxes]{};
  float model_force_N[kMaxAxes]{};            ///< Unit: [N].
  float model_stiffness_N_per_m[kMaxAxes]{};  ///< Unit: [N/m].
  double mediation = 0.0;                     ///< Weight of the model in [0, 1].
};

/// A peer sample as it arrived at this side.
struct Arrival {
  PeerSample sample;
  std::int64_t rx_monotonic_ns = 0;  ///< CLOCK_MONOTONIC at the take. Unit: [ns].
  std::int64_t rx_realtime_ns = 0;   ///< CLOCK_REALTIME at the take. Unit: [ns].
  std::int64_t source_time_ns = 0;   ///< The sender's source timestamp. Unit: [ns].
  /// Set by PeerInbox: the tracker's stream epoch when the sample was accepted.
  std::uint32_t stream_epoch = 0;
};

/// Copies the first @p axes entries of @p s into @p state (position, velocity, force, current).
void ToSideState(const PeerSample& s, int axes, control::SideState& state) noexcept;

/// Copies @p state into @p s (entries beyond its size become 0).
void FromSideState(const control::SideState& state, PeerSample& s) noexcept;

}  // namespace hapnet::link
