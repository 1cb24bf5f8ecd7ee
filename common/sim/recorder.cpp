#include "hapnet/sim/recorder.hpp"

#include <sstream>

namespace hapnet::sim {
namespace {

std::vector<std::string> ExtraColumns(int n) {
  std::vector<std::string> extras;
  for (const char* q : {"m_i", "s_i"}) {
    for (int i = 1; i <= n; ++i) extras.push_back(q + std::to_string(i));
  }
  extras.push_back("ball_x_m");
  extras.push_back("ball_y_m");
  return extras;
}

}  // namespace

record::Metadata RecordingMetadata(const Scenario& scenario, const LinkParameters& link,
                                   double record_rate_hz) {
  return {{"scenario", scenario.name},
          {"source", scenario.source_file},
          {"angles_deg", record::JoinNumbers(scenario.angles_deg)},
          {"rate_hz", std::to_string(scenario.rate_hz)},
          {"record_rate_hz", std::to_string(record_rate_hz)},
          {"link_delay_s", std::to_string(link.delay_s)},
          {"link_jitter_s", std::to_string(link.jitter_s)},
          {"link_loss_rate", std::to_string(link.loss_rate)},
          {"generator", "hapnet-sim"}};
}

LockstepRecorder::LockstepRecorder(const Scenario& scenario, const LinkParameters& link,
                                   double record_rate_hz, const std::string& path)
    : n_(scenario.axes()),
      writer_(path, RecordingMetadata(scenario, link, record_rate_hz), n_, true, ExtraColumns(n_)),
      extras_(static_cast<std::size_t>(2 * n_ + 2)) {}

void LockstepRecorder::Write(const LockstepSimulation& sim) {
  const auto& m = sim.master_state();
  const auto& s = sim.slave_state();
  row_.t_s = sim.sample_time_s();
  row_.master_position_m = m.position_m;
  row_.slave_position_m = s.position_m;
  row_.master_force_N = m.force_N;
  row_.slave_force_N = s.force_N;
  for (int i = 0; i < n_; ++i) {
    extras_[static_cast<std::size_t>(i)] = m.current_A(i);
    extras_[static_cast<std::size_t>(n_ + i)] = s.current_A(i);
  }
  extras_[static_cast<std::size_t>(2 * n_)] = sim.slave_plant().ball_x_m();
  extras_[static_cast<std::size_t>(2 * n_ + 1)] = sim.slave_plant().ball_y_m();
  writer_.Write(row_, sim.scenario().phases[static_cast<std::size_t>(sim.phase_index())].label,
                extras_.data());
}

std::unique_ptr<Plant> MakeSidePlant(const Scenario& s, control::Side side, int substeps) {
  if (side == control::Side::kMaster) {
    auto hand = std::make_unique<HandPlant>(s.axes(), s.motor, s.hand, substeps,
                                            std::make_shared<ScenarioIntent>(s));
    hand->ResetToIntent(0.0);
    return hand;
  }
  auto ball = std::make_unique<BallPlant>(s.angles_rad(), s.motor, s.ball, substeps);
  // The fingertips start at the operator's initial grasp, so first contact needs no big move.
  ball->Reset(AxisVector::Constant(s.axes(), s.initial_grasp_m));
  return ball;
}

}  // namespace hapnet::sim
