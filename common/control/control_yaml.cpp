#include "hapnet/control/control_yaml.hpp"

#include <cstdio>
#include <string>

#include "hapnet/modal/dfs.hpp"

namespace hapnet::control {
namespace {

using config::kNonNegative;
using config::kPositive;
using config::MapReader;
using config::Range;

}  // namespace

void ReadModalSpace(MapReader ms, ControlConfig& c, int axes) {
  if (!ms.node().IsMap()) return;
  std::string names;
  for (int j = 0; j < axes; ++j) names += (j ? ", " : "") + modal::ModeName(j);
  for (const auto& entry : ms.node()) {
    const std::string name = entry.first.as<std::string>();
    int j = 0;
    while (j < axes && modal::ModeName(j) != name) ++j;
    if (j == axes) {
      ms.Fail(name, "no mode '" + name + "' with " + std::to_string(axes) +
                        " actuators (the modes are " + names + ")");
    }
    MapReader e = ms.Map(name);
    ModeSetting& st = c.modal.modes[static_cast<std::size_t>(j)];
    const std::string role =
        e.String("role", ModeRoleName(st.role), {"bilateral", "position", "force", "free"});
    st.role = role == "position" ? ModeRole::kPosition
              : role == "force"  ? ModeRole::kForce
              : role == "free"   ? ModeRole::kFree
                                 : ModeRole::kBilateral;
    const Range gain{0.0, 1e12, false};
    if (e.Has("kp_per_s2")) st.kp_per_s2 = e.Number("kp_per_s2", 0.0, gain);
    if (e.Has("kv_per_s")) st.kv_per_s = e.Number("kv_per_s", 0.0, gain);
    if (e.Has("kf_m_per_s2_N")) st.kf_m_per_s2_N = e.Number("kf_m_per_s2_N", 0.0, gain);
    const Range scale{0.0, 100.0, true};
    st.position_scale = e.Number("position_scale", st.position_scale, scale);
    st.force_scale = e.Number("force_scale", st.force_scale, scale);
    e.Finish();
    c.modal.named[static_cast<std::size_t>(j)] = true;
    c.modal.enabled = true;
    if (const std::string why = ModeSettingProblem(st, c.gains, c.dob_cutoff_rad_s); !why.empty()) {
      // At the key the problem is about, where the user wrote one.
      const char* key = "role";
      for (const char* k :
           {"force_scale", "position_scale", "kp_per_s2", "kv_per_s", "kf_m_per_s2_N"}) {
        if (e.Has(k) && why.find(k) != std::string::npos) {
          key = k;
          break;
        }
      }
      e.Fail(e.Has(key) ? key : "", "mode " + name + ": " + why);
    }
  }
}

void ReadControlConfig(MapReader m, ControlConfig& c, int axes) {
  c.nominal_mass_kg = m.Number("nominal_mass_kg", c.nominal_mass_kg, kPositive);
  c.nominal_force_constant_N_per_A =
      m.Number("nominal_force_constant_N_per_A", c.nominal_force_constant_N_per_A, kPositive);
  c.gains.kp_per_s2 = m.Number("kp_per_s2", c.gains.kp_per_s2, kNonNegative);
  c.gains.kv_per_s = m.Number("kv_per_s", c.gains.kv_per_s, kNonNegative);
  c.gains.kf_m_per_s2_N = m.Number("kf_m_per_s2_N", c.gains.kf_m_per_s2_N, kNonNegative);
  c.dob_cutoff_rad_s = m.Number("dob_cutoff_rad_s", c.dob_cutoff_rad_s, kPositive);
  c.rfob_cutoff_rad_s = m.Number("rfob_cutoff_rad_s", c.rfob_cutoff_rad_s, kPositive);
  c.velocity_cutoff_rad_s = m.Number("velocity_cutoff_rad_s", c.velocity_cutoff_rad_s, kPositive);
  c.current_limit_A = m.Number("current_limit_A", c.current_limit_A, Range{0.0, 1000.0, true});
  const std::string method =
      m.String("delay_compensation",
               DelayCompensationName(static_cast<DelayCompensation>(c.delay_compensation)),
               {"none", "tdpa", "mmt"});
  c.delay_compensation = static_cast<std::uint8_t>(method == "tdpa"  ? DelayCompensation::kTdpa
                                                   : method == "mmt" ? DelayCompensation::kMmt
                                                                     : DelayCompensation::kNone);
  c.peer_signals = m.String("peer_signals", PeerSignalsName(c.peer_signals),
                            {"integral", "received"}) == "received"
                       ? PeerSignals::kReceived
                       : PeerSignals::kIntegral;
  MapReader f = m.Map("rfob_friction");
  c.rfob_friction.coulomb_N = f.Number("coulomb_N", c.rfob_friction.coulomb_N, kNonNegative);
  c.rfob_friction.viscous_N_s_per_m =
      f.Number("viscous_N_s_per_m", c.rfob_friction.viscous_N_s_per_m, kNonNegative);
  c.rfob_friction.stiction_velocity_m_per_s =
      f.Number("stiction_velocity_m_per_s", c.rfob_friction.stiction_velocity_m_per_s, kPositive);
  f.Finish();
  MapReader mm = m.Map("mmt");
  ModelMediationConfig& x = c.mmt;
  x.contact_force_N = mm.Number("contact_force_N", x.contact_force_N, Range{0.0, 1e4, true});
  x.release_force_N = mm.Number("release_force_N", x.release_force_N, Range{0.0, 1e4, false});
  if (!(x.release_force_N < x.contact_force_N)) {
    mm.Fail("release_force_N", "value " + std::to_string(x.release_force_N) +
                                   " is not below contact_force_N " +
                                   std::to_string(x.contact_force_N));
  }
  x.forgetting_s = mm.Number("forgetting_s", x.forgetting_s, Range{0.0, 100.0, true});
  x.max_stiffness_N_per_m =
      mm.Number("max_stiffness_N_per_m", x.max_stiffness_N_per_m, Range{0.0, 1e9, true});
  x.forget_distance_m = mm.Number("forget_distance_m", x.forget_distance_m, Range{0.0, 1.0, false});
  x.engage_delay_s = mm.Number("engage_delay_s", x.engage_delay_s, Range{0.0, 10.0, false});
  x.handover_s = mm.Number("handover_s", x.handover_s, Range{0.0, 60.0, true});
  x.damping_N_s_per_m = mm.Number("damping_N_s_per_m", x.damping_N_s_per_m, Range{0.0, 1e4, false});
  x.initial_energy_J = mm.Number("initial_energy_J", x.initial_energy_J, Range{0.0, 100.0, false});
  mm.Finish();
  ReadModalSpace(m.Map("modal_space"), c, axes);
  m.Finish();
}

void ReadWatchdog(MapReader& w, WatchdogConfig& wd, double& hold_kp_per_s2, double& hold_kv_per_s,
                  double period_s) {
  wd.peer_timeout_s = w.Number("peer_timeout_s", wd.peer_timeout_s, Range{0.0, 10.0, true});
  if (wd.peer_timeout_s < 2.0 * period_s) {
    w.Fail("peer_timeout_s",
           "value " + std::to_string(wd.peer_timeout_s) + " is shorter than two loop periods");
  }
  wd.max_delay_s = w.Number("max_delay_s", wd.max_delay_s, Range{0.0, 10.0, true});
  // The age includes the gap since the arrival: a limit at or below the timeout would shorten
  // the timeout and report a cut as samples too old.
  if (!(wd.max_delay_s > wd.peer_timeout_s)) {
    w.Fail(w.Has("max_delay_s") ? "max_delay_s" : "peer_timeout_s",
           "max_delay_s " + ShortNumber(wd.max_delay_s) + " must be above peer_timeout_s " +
               ShortNumber(wd.peer_timeout_s) +
               " (a sample's age includes the time since its arrival)");
  }
  wd.ramp_in_s = w.Number("ramp_in_s", wd.ramp_in_s, Range{0.0, 60.0, true});
  wd.safe_ramp_s = w.Number("safe_ramp_s", wd.safe_ramp_s, Range{0.0, 10.0, false});
  wd.safe_action = w.String("safe_action", "hold", {"hold", "disable"}) == "hold"
                       ? SafeAction::kHold
                       : SafeAction::kDisable;
  wd.recouple_after_samples =
      static_cast<int>(w.Integer("recouple_after_samples", wd.recouple_after_samples, 1, 100000));
  hold_kp_per_s2 = w.Number("hold_kp_per_s2", hold_kp_per_s2, Range{0.0, 1e12, false});
  hold_kv_per_s = w.Number("hold_kv_per_s", hold_kv_per_s, Range{0.0, 1e12, false});
}

void ReadLimits(MapReader& m, int axes, AxisLimits& limits) {
  const std::size_t n = static_cast<std::size_t>(axes);
  const bool has_min = m.Has("travel_min_m"), has_max = m.Has("travel_max_m");
  if (has_min != has_max) {
    m.Fail(has_min ? "travel_min_m" : "travel_max_m",
           "a travel window needs both travel_min_m and travel_max_m");
  }
  if (has_min) {
    const auto lo = m.NumberOrList("travel_min_m", 0.0, n, Range{-10.0, 10.0, false});
    const auto hi = m.NumberOrList("travel_max_m", 0.0, n, Range{-10.0, 10.0, false});
    limits.travel_min_m.resize(axes);
    limits.travel_max_m.resize(axes);
    for (std::size_t i = 0; i < n; ++i) {
      if (!(lo[i] < hi[i])) {
        m.Fail("travel_max_m", "axis " + std::to_string(i + 1) + ": travel_max_m " +
                                   std::to_string(hi[i]) + " is not above travel_min_m " +
                                   std::to_string(lo[i]));
      }
      limits.travel_min_m(static_cast<int>(i)) = lo[i];
      limits.travel_max_m(static_cast<int>(i)) = hi[i];
    }
  }
  if (m.Has("velocity_max_m_per_s")) {
    const auto v = m.NumberOrList("velocity_max_m_per_s", 0.0, n, Range{0.0, 100.0, true});
    limits.velocity_max_m_per_s.resize(axes);
    for (std::size_t i = 0; i < n; ++i) limits.velocity_max_m_per_s(static_cast<int>(i)) = v[i];
  }
}

void ReadDeadband(MapReader m, DeadbandSettings& d, const WatchdogConfig& watchdog) {
  d.enabled = m.Boolean("enabled", d.enabled);
  const Range fraction{0.0, 1.0, false};
  MapReader k = m.Map("fraction");
  d.position.fraction = k.Number("position", d.position.fraction, fraction);
  d.velocity.fraction = k.Number("velocity", d.velocity.fraction, fraction);
  d.force.fraction = k.Number("force", d.force.fraction, fraction);
  k.Finish();
  MapReader f = m.Map("floor");
  d.position.floor = f.Number("position_m", d.position.floor, Range{0.0, 0.01, false});
  d.velocity.floor = f.Number("velocity_m_per_s", d.velocity.floor, Range{0.0, 1.0, false});
  d.force.floor = f.Number("force_N", d.force.floor, Range{0.0, 100.0, false});
  f.Finish();
  d.space = m.String("space", DeadbandSpaceName(d.space), {"axes", "modes"}) == "modes"
                ? DeadbandSpace::kModes
                : DeadbandSpace::kAxes;
  d.reconstruction = m.String("reconstruction", DeadbandReconstructionName(d.reconstruction),
                              {"hold", "predict"}) == "predict"
                         ? DeadbandReconstruction::kPredict
                         : DeadbandReconstruction::kHold;
  d.keepalive_hz = m.Number("keepalive_hz", d.keepalive_hz, Range{0.0, 1e5, true});
  if (d.enabled && !(2.0 / d.keepalive_hz <= watchdog.peer_timeout_s)) {
    m.Fail("keepalive_hz", "value " + ShortNumber(d.keepalive_hz) +
                               " Hz is too slow: a keep-alive every " +
                               ShortNumber(1e3 / d.keepalive_hz) +
                               " ms does not come twice within watchdog.peer_timeout_s " +
                               ShortNumber(watchdog.peer_timeout_s * 1e3) +
                               " ms (the watchdog judges the peer's liveness on the keep-alives)");
  }
  m.Finish();
}

}  // namespace hapnet::control
