#pragma once
/// @file
/// Scenarios: YAML files (deploy/scenarios/) that describe a whole experiment: the actuator
/// layout, controller, true plant parameters, the link, and the operator's intent as a list of
/// phases. See docs/scenarios.md for every key.

#include <cstdint>
#include <string>
#include <vector>

#include "hapnet/config/yaml_reader.hpp"
#include "hapnet/control/deadband.hpp"
#include "hapnet/control/side_controller.hpp"
#include "hapnet/control/supervisor.hpp"
#include "hapnet/link/delay_line.hpp"
#include "hapnet/sim/plant.hpp"

namespace hapnet::sim {

/// The phase labels of the paper's experiment (Section 5.2).
inline const std::vector<std::string> kPhaseLabels = {"free", "grasp", "horizontal", "vertical",
                                                      "release"};

/// One phase of the operator's intent. The intent per finger k is, with t_k = t - l_k,
///   x_k = s_k g(t_k) + (w_k - 1) max(0, g(t_k) - g_c) + c u_k |d(t_k)|
///         - h(t_k) cos(theta_k) - v(t_k) sin(theta_k),   d = (h, v),
/// where s_k is the finger's kinematic scale, and w_k its squeeze weight, which only acts once
/// the grasp passes the onset g_c (fingers move alike in the air but press unequally on an object).
/// l_k is the finger's lag behind the common intent (negative: a lead), c the grip-load coupling
/// (the hand tightens its grip with the load, which on the sprung stand grows with the
/// displacement |d| and peaks where the manipulation changes direction) and u_k the finger's share
/// of that extra grip (only its internal part, the modes beyond a0, a1, b1, with
/// grip_load_internal). docs/scenarios.md gives the human data behind the defaults of paper.yaml.
/// with grasp g moving smoothly (minimum jerk) from the previous phase's value to grasp_to_m
/// over transition_s, plus (1 - cos(2 pi n tau)) / 2 grasp_amplitude_m, and horizontal and
/// vertical displacements h, v = amplitude sin(2 pi n tau), tau = (t - start) / duration.
struct Phase {
  std::string label;                    ///< One of kPhaseLabels.
  double start_s = 0.0;                 ///< Unit: [s].
  double duration_s = 1.0;              ///< Unit: [s].
  double grasp_from_m = 0.0;            ///< Grasp intent at the start. Unit: [m].
  double grasp_to_m = 0.0;              ///< Grasp intent after the transition. Unit: [m].
  double transition_s = 1.0;            ///< Unit: [s].
  double grasp_amplitude_m = 0.0;       ///< Unit: [m].
  double horizontal_amplitude_m = 0.0;  ///< Unit: [m].
  double vertical_amplitude_m = 0.0;    ///< Unit: [m].
  double cycles = 1.0;                  ///< n, oscillations over the phase.
};

/// Link between master and slave in the lockstep simulation (each direction alike): the same
/// impairment model as the nodes' link emulator.
using LinkParameters = link::Impairment;

/// A complete experiment.
struct Scenario {
  std::string name;
  std::string description;
  std::string source_file;
  double rate_hz = 10000.0;        ///< Control rate. Unit: [Hz].
  int substeps = 4;                ///< Plant integration substeps per control period.
  std::vector<double> angles_deg;  ///< Actuator angles. Unit: [deg].
  control::ControlConfig control;  ///< Both sides use the same controller parameters.
  MotorParameters motor;           ///< True motor parameters, both sides.
  HandParameters hand;
  std::vector<double> finger_scale;    ///< s_k, the operator's per-finger grasp scale.
  std::vector<double> squeeze_weight;  ///< w_k, per-finger squeeze beyond the onset.
  double squeeze_onset_m = 0.0;        ///< g_c. Unit: [m].
  std::vector<double> finger_lag_s;    ///< l_k, each finger's lag behind the intent. Unit: [s].
  /// c, extra grasp per metre of manipulation displacement (grip-load coupling). Unit: [m/m].
  double grip_load_m_per_m = 0.0;
  std::vector<double> grip_load_weight;  ///< u_k, each finger's share of the extra grip.
  /// Keep only the internal part of u: its modes beyond a0, a1 and b1 (DFS, eq. (9)-(16)), so
  /// that the extra grip neither squeezes nor pushes the object as a whole but redistributes
  /// the fingers' forces among them.
  bool grip_load_internal = false;
  double initial_grasp_m = 0.003;  ///< Grasp intent at t = 0. Unit: [m].
  BallParameters ball;
  LinkParameters link;
  /// `link.deadband`: deadband coding of both directions (docs/deadband.md); off by default.
  control::DeadbandSettings deadband;
  control::WatchdogConfig watchdog;  ///< The coupling supervisor of both sides.
  double hold_kp_per_s2 = 1e4;       ///< Safe-state position hold. Unit: [1/s^2].
  double hold_kv_per_s = 200.0;      ///< Unit: [1/s].
  std::vector<Phase> phases;

  int axes() const noexcept { return static_cast<int>(angles_deg.size()); }
  double period_s() const noexcept { return 1.0 / rate_hz; }
  /// Sum of the phase durations. Unit: [s].
  double duration_s() const noexcept;
  /// Index of the phase at @p t_s (the last phase after the end).
  int PhaseIndexAt(double t_s) const noexcept;
  /// Actuator angles. Unit: [rad].
  std::vector<double> angles_rad() const;
};

/// Loads and validates a scenario. A file may start with `base: other.yaml` (relative to it):
/// the base is loaded and validated first, then this file's keys override it (mappings merge,
/// lists and scalars replace).
/// @throws config::ConfigError naming file, line, key and value.
Scenario LoadScenario(const std::string& path);

/// The operator's intent of a scenario.
class ScenarioIntent final : public IntentSource {
 public:
  explicit ScenarioIntent(const Scenario& scenario);
  void Evaluate(double t_s, AxisVector& position_m,
                AxisVector& velocity_m_per_s) const noexcept override;
  /// Grasp, horizontal and vertical intent (g, h, v) and their rates at @p t_s.
  void Modal(double t_s, double out[3], double rate[3]) const noexcept;

 private:
  /// Modal() and, as the 4th entry, the grip-load displacement |(h, v)| and its rate.
  void ModalWithLoad(double t_s, double g[4], double r[4]) const noexcept;
  /// Finger @p k's intent from ModalWithLoad()'s @p g and @p r (all fingers alike but for the
  /// lag: k only selects the weights).
  void Finger(int k, const double g[4], const double r[4], double& x_m,
              double& v_m_per_s) const noexcept;
  std::vector<Phase> phases_;
  AxisVector scale_, squeeze_, cos_, sin_, lag_s_, grip_weight_;
  double onset_m_;
  double grip_load_;
  bool lagged_ = false;
};

}  // namespace hapnet::sim
