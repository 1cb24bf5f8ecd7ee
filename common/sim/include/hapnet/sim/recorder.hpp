#pragma once
/// @file
/// Writes a lockstep simulation as a recording CSV: the standard columns, the phase, and
/// hapnet-sim's extras (m_i{n}, s_i{n} currents in A, ball_x_m, ball_y_m).

#include <optional>
#include <string>
#include <vector>

#include "hapnet/record/recording_csv.hpp"
#include "hapnet/sim/lockstep.hpp"

namespace hapnet::sim {

/// The recording metadata of a scenario run: scenario, source, angles, rates, link.
record::Metadata RecordingMetadata(const Scenario& scenario, const LinkParameters& link,
                                   double record_rate_hz);

class LockstepRecorder {
 public:
  /// @throws record::RecordingError if @p path cannot be created.
  LockstepRecorder(const Scenario& scenario, const LinkParameters& link, double record_rate_hz,
                   const std::string& path);
  /// Writes the last cycle of @p sim.
  void Write(const LockstepSimulation& sim);
  void Close() { writer_.Close(); }

 private:
  int n_;
  record::RecordingWriter writer_;
  std::vector<double> extras_;
  record::RecordingRow row_;
};

/// The simulated plant of one side of @p scenario: the operator's hand at its initial intent
/// (master) or the ball with the fingertips at the initial grasp (slave).
std::unique_ptr<Plant> MakeSidePlant(const Scenario& scenario, control::Side side, int substeps);

}  // namespace hapnet::sim
