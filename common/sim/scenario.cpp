#include "hapnet/sim/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>

#include "hapnet/config/yaml_reader.hpp"
#include "hapnet/control/control_yaml.hpp"
#include "hapnet/modal/dfs.hpp"

namespace hapnet::sim {
namespace {

using config::ConfigError;
using config::kNonNegative;
using config::kPositive;
using config::MapReader;
using config::Range;

}  // namespace

namespace {

void ReadMotor(MapReader m, MotorParameters& p) {
  p.mass_kg = m.Number("mass_kg", p.mass_kg, kPositive);
  p.force_constant_N_per_A =
      m.Number("force_constant_N_per_A", p.force_constant_N_per_A, kPositive);
  p.coulomb_friction_N = m.Number("coulomb_friction_N", p.coulomb_friction_N, kNonNegative);
  p.viscous_friction_N_s_per_m =
      m.Number("viscous_friction_N_s_per_m", p.viscous_friction_N_s_per_m, kNonNegative);
  p.stiction_velocity_m_per_s =
      m.Number("stiction_velocity_m_per_s", p.stiction_velocity_m_per_s, kPositive);
  p.encoder_resolution_m =
      m.Number("encoder_resolution_m", p.encoder_resolution_m, Range{0.0, 1e-3, false});
  m.Finish();
}

void ReadBall(MapReader m, BallParameters& b) {
  b.gap_m = m.Number("gap_m", b.gap_m, kNonNegative);
  b.contact_stiffness = m.Number("contact_stiffness", b.contact_stiffness, kPositive);
  b.contact_exponent = m.Number("contact_exponent", b.contact_exponent, Range{1.0, 3.0, false});
  b.contact_damping_s_per_m =
      m.Number("contact_damping_s_per_m", b.contact_damping_s_per_m, kNonNegative);
  b.mass_kg = m.Number("mass_kg", b.mass_kg, kPositive);
  b.stand_stiffness_N_per_m =
      m.Number("stand_stiffness_N_per_m", b.stand_stiffness_N_per_m, kNonNegative);
  b.stand_damping_N_s_per_m =
      m.Number("stand_damping_N_s_per_m", b.stand_damping_N_s_per_m, kNonNegative);
  m.Finish();
}

void ReadLink(MapReader m, LinkParameters& l, control::DeadbandSettings& deadband,
              const control::WatchdogConfig& watchdog) {
  control::ReadDeadband(m.Map("deadband"), deadband, watchdog);
  l.delay_s = m.Number("delay_s", l.delay_s, Range{0.0, 1.0, false});
  l.jitter_s = m.Number("jitter_s", l.jitter_s, Range{0.0, 1.0, false});
  l.loss_rate = m.Number("loss_rate", l.loss_rate, Range{0.0, 0.99, false});
  l.seed = static_cast<std::uint64_t>(m.Integer("seed", static_cast<long>(l.seed), 0, 1L << 62));
  m.Finish();
}

}  // namespace

namespace {

Scenario Parse(MapReader& root, const std::string& path) {
  Scenario s;
  s.source_file = path;
  root.String("base", "");
  s.name = root.String("name", std::filesystem::path(path).stem().string());
  s.description = root.String("description", "");
  s.rate_hz = root.Number("rate_hz", s.rate_hz, Range{10.0, 100000.0, false});
  s.substeps = static_cast<int>(root.Integer("substeps", s.substeps, 1, 100));
  if (!root.Has("angles_deg")) root.Fail("", "missing required key 'angles_deg'");
  s.angles_deg = root.NumberList("angles_deg", {}, 1, kMaxAxes, Range{-720.0, 720.0, false});
  try {
    (void)modal::DfsTransform::FromDegrees(s.angles_deg);
  } catch (const std::invalid_argument& e) {
    root.Fail("angles_deg", e.what());
  }
  const std::size_t n = s.angles_deg.size();
  s.control.period_s = 1.0 / s.rate_hz;
  control::ReadControlConfig(root.Map("control"), s.control, static_cast<int>(n));
  ReadMotor(root.Map("motor"), s.motor);
  MapReader hand = root.Map("hand");
  s.hand.stiffness_N_per_m = hand.NumberOrList("stiffness_N_per_m", 300.0, n, kPositive);
  s.hand.damping_N_s_per_m = hand.NumberOrList("damping_N_s_per_m", 4.0, n, kNonNegative);
  s.finger_scale = hand.NumberOrList("finger_scale", 1.0, n, Range{0.0, 2.0, true});
  s.squeeze_weight = hand.NumberOrList("squeeze_weight", 1.0, n, Range{0.0, 5.0, false});
  s.squeeze_onset_m = hand.Number("squeeze_onset_m", 0.0, Range{-0.1, 0.1, false});
  s.finger_lag_s = hand.NumberOrList("finger_lag_s", 0.0, n, Range{-0.5, 0.5, false});
  s.grip_load_m_per_m = hand.Number("grip_load_m_per_m", 0.0, Range{0.0, 10.0, false});
  s.grip_load_weight = hand.NumberOrList("grip_load_weight", 1.0, n, Range{0.0, 5.0, false});
  s.grip_load_internal = hand.Boolean("grip_load_internal", false);
  if (s.grip_load_internal && n < 4) {
    hand.Fail("grip_load_internal", "needs at least 4 actuators (modes beyond a0, a1, b1)");
  }
  hand.Finish();
  ReadBall(root.Map("ball"), s.ball);
  MapReader watchdog = root.Map("watchdog");
  control::ReadWatchdog(watchdog, s.watchdog, s.hold_kp_per_s2, s.hold_kv_per_s, s.period_s());
  watchdog.Finish();
  ReadLink(root.Map("link"), s.link, s.deadband, s.watchdog);
  s.initial_grasp_m = root.Number("initial_grasp_m", s.initial_grasp_m, Range{-0.1, 0.1, false});

  double t = 0.0;
  double grasp = s.initial_grasp_m;
  for (MapReader& p : root.MapList("phases")) {
    Phase ph;
    ph.label = p.RequiredString("label", kPhaseLabels);
    ph.duration_s = p.RequiredNumber("duration_s", Range{0.0, 3600.0, true});
    ph.start_s = t;
    ph.grasp_from_m = grasp;
    ph.grasp_to_m = p.Number("grasp_m", grasp, Range{-0.1, 0.1, false});
    ph.transition_s = p.Number("transition_s", ph.duration_s, kPositive);
    if (ph.transition_s > ph.duration_s) {
      p.Fail("transition_s", "value " + std::to_string(ph.transition_s) +
                                 " is longer than the phase (duration_s " +
                                 std::to_string(ph.duration_s) + ")");
    }
    MapReader osc = p.Map("oscillation");
    ph.grasp_amplitude_m = osc.Number("grasp_m", 0.0, Range{-0.1, 0.1, false});
    ph.horizontal_amplitude_m = osc.Number("horizontal_m", 0.0, Range{-0.1, 0.1, false});
    ph.vertical_amplitude_m = osc.Number("vertical_m", 0.0, Range{-0.1, 0.1, false});
    ph.cycles = osc.Number("cycles", 1.0, Range{0.0, 1000.0, false});
    osc.Finish();
    p.Finish();
    s.phases.push_back(ph);
    t += ph.duration_s;
    grasp = ph.grasp_to_m;
  }
  root.Finish();
  try {
    control::ValidateControlConfig(s.control);
  } catch (const std::invalid_argument& e) {
    root.Fail("control", e.what());
  }
  return s;
}

double MinimumJerk(double tau) {
  if (tau <= 0.0) return 0.0;
  if (tau >= 1.0) return 1.0;
  return tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau));
}

double MinimumJerkRate(double tau) {
  if (tau <= 0.0 || tau >= 1.0) return 0.0;
  return 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau);
}

}  // namespace

double Scenario::duration_s() const noexcept {
  double d = 0.0;
  for (const Phase& p : phases) d += p.duration_s;
  return d;
}

int Scenario::PhaseIndexAt(double t_s) const noexcept {
  for (int i = 0; i < static_cast<int>(phases.size()); ++i) {
    if (t_s < phases[i].start_s + phases[i].duration_s) return i;
  }
  return static_cast<int>(phases.size()) - 1;
}

std::vector<double> Scenario::angles_rad() const {
  std::vector<double> out;
  for (double a : angles_deg) out.push_back(a * std::numbers::pi / 180.0);
  return out;
}

Scenario LoadScenario(const std::string& path) {
  MapReader root =
      config::LoadWithBase(path, [](MapReader& base) { (void)Parse(base, base.file()); });
  return Parse(root, path);
}

ScenarioIntent::ScenarioIntent(const Scenario& scenario)
    : phases_(scenario.phases),
      onset_m_(scenario.squeeze_onset_m),
      grip_load_(scenario.grip_load_m_per_m) {
  const int n = scenario.axes();
  for (AxisVector* v : {&scale_, &squeeze_, &cos_, &sin_, &lag_s_, &grip_weight_}) v->setZero(n);
  const std::vector<double> rad = scenario.angles_rad();
  // Scenarios built in code (not loaded) may leave the operator-model lists empty.
  auto at = [](const std::vector<double>& v, int i, double fallback) {
    return i < static_cast<int>(v.size()) ? v[i] : fallback;
  };
  for (int i = 0; i < n; ++i) {
    scale_(i) = at(scenario.finger_scale, i, 1.0);
    squeeze_(i) = at(scenario.squeeze_weight, i, 1.0) - 1.0;
    cos_(i) = std::cos(rad[i]);
    sin_(i) = std::sin(rad[i]);
    lag_s_(i) = at(scenario.finger_lag_s, i, 0.0);
    grip_weight_(i) = at(scenario.grip_load_weight, i, 1.0);
    if (lag_s_(i) != 0.0) lagged_ = true;
  }
  if (scenario.grip_load_internal && n > 3) {
    const modal::DfsTransform dfs(rad);
    AxisVector modes(n);
    dfs.Forward(grip_weight_, modes);
    modes.head(3).setZero();
    dfs.Inverse(modes, grip_weight_);
  }
}

void ScenarioIntent::Modal(double t_s, double out[3], double rate[3]) const noexcept {
  const Phase* p = &phases_.back();
  for (const Phase& ph : phases_) {
    if (t_s < ph.start_s + ph.duration_s) {
      p = &ph;
      break;
    }
  }
  const double local = std::clamp(t_s - p->start_s, 0.0, p->duration_s);
  const double tau = local / p->duration_s;
  const double tt = local / p->transition_s;
  const double w = 2.0 * std::numbers::pi * p->cycles;
  const double dg = p->grasp_to_m - p->grasp_from_m;
  out[0] = p->grasp_from_m + dg * MinimumJerk(tt);
  rate[0] = dg * MinimumJerkRate(tt) / p->transition_s;
  out[1] = rate[1] = out[2] = rate[2] = 0.0;
  if (p->grasp_amplitude_m == 0.0 && p->horizontal_amplitude_m == 0.0 &&
      p->vertical_amplitude_m == 0.0) {
    return;
  }
  const double sin_wt = std::sin(w * tau);
  const double cos_wt = std::cos(w * tau);
  const double w_per_s = w / p->duration_s;
  out[0] += p->grasp_amplitude_m * 0.5 * (1.0 - cos_wt);
  rate[0] += p->grasp_amplitude_m * 0.5 * w_per_s * sin_wt;
  out[1] = p->horizontal_amplitude_m * sin_wt;
  rate[1] = p->horizontal_amplitude_m * w_per_s * cos_wt;
  out[2] = p->vertical_amplitude_m * sin_wt;
  rate[2] = p->vertical_amplitude_m * w_per_s * cos_wt;
}

void ScenarioIntent::Finger(int k, const double g[4], const double r[4], double& x_m,
                            double& v_m_per_s) const noexcept {
  const bool beyond = g[0] > onset_m_;
  x_m = g[0] * scale_(k) + (beyond ? g[0] - onset_m_ : 0.0) * squeeze_(k) +
        grip_load_ * grip_weight_(k) * g[3] - g[1] * cos_(k) - g[2] * sin_(k);
  v_m_per_s = r[0] * scale_(k) + (beyond ? r[0] : 0.0) * squeeze_(k) +
              grip_load_ * grip_weight_(k) * r[3] - r[1] * cos_(k) - r[2] * sin_(k);
}

void ScenarioIntent::ModalWithLoad(double t_s, double g[4], double r[4]) const noexcept {
  Modal(t_s, g, r);
  // |d| of the manipulation displacement d = (h, v), and its rate; at d = 0 the rate of |d| is
  // taken as 0 (a cusp of measure zero). sqrt, not hypot: millimetres cannot overflow, and hypot
  // is five times slower.
  g[3] = grip_load_ != 0.0 ? std::sqrt(g[1] * g[1] + g[2] * g[2]) : 0.0;
  r[3] = g[3] > 0.0 ? (g[1] * r[1] + g[2] * r[2]) / g[3] : 0.0;
}

void ScenarioIntent::Evaluate(double t_s, AxisVector& position_m,
                              AxisVector& velocity_m_per_s) const noexcept {
  double g[4];
  double r[4];
  const int n = static_cast<int>(scale_.size());
  if (!lagged_) ModalWithLoad(t_s, g, r);
  for (int k = 0; k < n; ++k) {
    if (lagged_) ModalWithLoad(t_s - lag_s_(k), g, r);
    Finger(k, g, r, position_m(k), velocity_m_per_s(k));
  }
}

}  // namespace hapnet::sim
