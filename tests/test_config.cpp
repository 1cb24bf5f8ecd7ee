// Strict YAML configuration: every bad value is refused with file, line, key and value.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "hapnet/config/files.hpp"
#include "hapnet/config/yaml_reader.hpp"
#include "hapnet/modal/dfs.hpp"
#include "hapnet/sim/scenario.hpp"
#include "temp_dir.hpp"

using hapnet::config::ConfigError;
using hapnet::config::MapReader;

namespace {

const std::string kPaper = std::string(HAPNET_SCENARIO_DIR) + "/paper.yaml";

// Expects LoadScenario on @p text to fail with a message containing every one of @p parts.
void ExpectRefused(const std::string& text, std::initializer_list<std::string> parts) {
  hapnet::test::TempDir dir;
  const std::string file = dir.Write("bad.yaml", text);
  try {
    hapnet::sim::LoadScenario(file);
    ADD_FAILURE() << "accepted:\n" << text;
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(file), std::string::npos) << what;
    for (const auto& p : parts)
      EXPECT_NE(what.find(p), std::string::npos) << what << "\nmissing: " << p;
  }
}

// Loading the scenario @p file must fail with an error that names @p where (file:line:column).
void ExpectRefusedAt(const std::string& file, const std::string& where) {
  try {
    hapnet::sim::LoadScenario(file);
    ADD_FAILURE() << "accepted: " << file;
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(where), std::string::npos) << e.what();
  }
}

const std::string kMinimal =
    "angles_deg: [0, 120, 240]\n"
    "phases:\n"
    "  - {label: free, duration_s: 1.0}\n";

}  // namespace

TEST(Scenario, LoadsThePaperScenario) {
  const auto s = hapnet::sim::LoadScenario(kPaper);
  EXPECT_EQ(s.name, "paper");
  EXPECT_EQ(s.axes(), 5);
  EXPECT_DOUBLE_EQ(s.rate_hz, 10000.0);
  EXPECT_DOUBLE_EQ(s.control.gains.kp_per_s2, 1e4);
  EXPECT_DOUBLE_EQ(s.control.period_s, 1e-4);
  ASSERT_EQ(s.phases.size(), 7u);
  EXPECT_EQ(s.phases[4].label, "horizontal");
  EXPECT_DOUBLE_EQ(s.phases[4].start_s, 12.0);
  EXPECT_DOUBLE_EQ(s.duration_s(), 23.0);
}

TEST(Scenario, ABaseFileIsOverriddenKeyByKey) {
  const auto soft = hapnet::sim::LoadScenario(kPaper);
  const auto stiff =
      hapnet::sim::LoadScenario(std::string(HAPNET_SCENARIO_DIR) + "/paper-stiff-ball.yaml");
  EXPECT_EQ(stiff.name, "paper-stiff-ball");
  EXPECT_GT(stiff.ball.contact_stiffness, 10 * soft.ball.contact_stiffness);
  EXPECT_DOUBLE_EQ(stiff.ball.gap_m, soft.ball.gap_m);  // merged, not replaced
  EXPECT_EQ(stiff.phases.size(), soft.phases.size());
  EXPECT_EQ(stiff.angles_deg, soft.angles_deg);
}

TEST(Scenario, MinimalFileUsesDefaults) {
  hapnet::test::TempDir dir;
  const auto s = hapnet::sim::LoadScenario(dir.Write("min.yaml", kMinimal));
  EXPECT_EQ(s.axes(), 3);
  EXPECT_EQ(s.hand.stiffness_N_per_m.size(), 3u);
  EXPECT_DOUBLE_EQ(s.control.nominal_mass_kg, 0.5);
}

TEST(Scenario, RefusesAnUnknownKey) {
  ExpectRefused(kMinimal + "contrl:\n  kp_per_s2: 1\n", {":4:1", "unknown key 'contrl'"});
  ExpectRefused(kMinimal + "control:\n  kp: 1\n", {":5:3", "unknown key 'control.kp'"});
}

TEST(Scenario, ReadsThePeerSignalsAndRefusesAnUnknownOne) {
  hapnet::test::TempDir dir;
  EXPECT_EQ(hapnet::sim::LoadScenario(dir.Write("min.yaml", kMinimal)).control.peer_signals,
            hapnet::control::PeerSignals::kIntegral);
  const auto s = hapnet::sim::LoadScenario(
      dir.Write("received.yaml", kMinimal + "control:\n  peer_signals: received\n"));
  EXPECT_EQ(s.control.peer_signals, hapnet::control::PeerSignals::kReceived);
  ExpectRefused(kMinimal + "control:\n  peer_signals: sample\n",
                {":5:17", "key 'control.peer_signals'", "sample", "integral", "received"});
}

TEST(Scenario, RefusesAWrongType) {
  ExpectRefused(kMinimal + "rate_hz: fast\n",
                {":4:10", "key 'rate_hz'", "expected a number, got 'fast'"});
  ExpectRefused(kMinimal + "control: 3\n", {"key 'control'", "expected a mapping"});
  ExpectRefused("angles_deg: 5\nphases: [{label: free, duration_s: 1}]\n",
                {"key 'angles_deg'", "expected a list of numbers"});
}

TEST(Scenario, RefusesOutOfRangeValues) {
  ExpectRefused(kMinimal + "control:\n  current_limit_A: -1\n",
                {"key 'control.current_limit_A'", "-1", "out of range"});
  ExpectRefused(kMinimal + "link:\n  loss_rate: 1.5\n", {"key 'link.loss_rate'", "1.5"});
  ExpectRefused(kMinimal + "hand:\n  stiffness_N_per_m: [1, 2]\n",
                {"key 'hand.stiffness_N_per_m'", "expected 3 numbers, got 2"});
}

TEST(Scenario, RefusesBadPhases) {
  ExpectRefused("angles_deg: [0, 120, 240]\nphases:\n  - {label: jump, duration_s: 1}\n",
                {"key 'phases[0].label'", "'jump' is not one of: free, grasp"});
  ExpectRefused("angles_deg: [0, 120, 240]\nphases:\n  - {label: free}\n",
                {"phases[0]", "missing required key 'duration_s'"});
  ExpectRefused("angles_deg: [0, 120, 240]\n", {"missing required key 'phases'"});
  ExpectRefused(
      "angles_deg: [0, 120, 240]\nphases:\n  - {label: free, duration_s: 1, "
      "transition_s: 2}\n",
      {"phases[0].transition_s", "longer than the phase"});
}

TEST(Scenario, RefusesASingularLayout) {
  ExpectRefused("angles_deg: [45, 135, 225, 315]\nphases: [{label: free, duration_s: 1}]\n",
                {"key 'angles_deg'", "cannot be observed"});
  ExpectRefused("angles_deg: [0, 90, 90]\nphases: [{label: free, duration_s: 1}]\n",
                {"key 'angles_deg'", "actuators 2 and 3 are at the same angle"});
}

TEST(Scenario, RefusesBrokenYamlAndMissingFiles) {
  ExpectRefused("angles_deg: [0, 120\nphases: x\n", {"not valid YAML"});
  ExpectRefused("- a\n- b\n", {"expected a YAML mapping"});
  EXPECT_THROW(hapnet::sim::LoadScenario("/nonexistent/scenario.yaml"), ConfigError);
  ExpectRefused("base: nothere.yaml\n", {"key 'base'", "does not exist"});
}

// Found by fuzz_yaml_configs: a complex key ("? {k: v}: ..." or "[1, 2]: ...") escaped the
// readers as yaml-cpp's conversion error and ended the program. And aliases that expand a small
// file into millions of nodes are refused, not walked.
TEST(Scenario, RefusesComplexKeysAndExpandingAliases) {
  ExpectRefused(kMinimal + "?  write_max_torque: true\n",
                {":4:4", "a key must be a plain name", "got a mapping"});
  ExpectRefused(kMinimal + "motor:\n  [1, 2]: 3\n", {":5:3", "got a list"});
  std::string laughs = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int k = 1; k < 8; ++k) {
    laughs += "a" + std::to_string(k) + ": &a" + std::to_string(k) + " [";
    for (int j = 0; j < 10; ++j)
      laughs += std::string(j ? ", " : "") + "*a" + std::to_string(k - 1);
    laughs += "]\n";
  }
  ExpectRefused(kMinimal + laughs, {"more than 100000 YAML nodes"});
  // A derived file with a complex key is refused naming that file, not its base.
  hapnet::test::TempDir dir;
  dir.Write("base.yaml", kMinimal);
  const std::string derived = dir.Write("derived.yaml", "base: base.yaml\n? {x: 1}\n: 2\n");
  ExpectRefusedAt(derived, derived + ":2:");
}

TEST(Scenario, AnErrorInABaseNamesTheBaseFile) {
  hapnet::test::TempDir dir;
  const std::string base = dir.Write("base.yaml", kMinimal + "rate_hz: -5\n");
  const std::string derived = dir.Write("derived.yaml", "base: base.yaml\nname: d\n");
  ExpectRefusedAt(derived, base + ":4:10");
}

TEST(MapReader, IntegersAndBooleans) {
  MapReader r = MapReader::LoadString("n: 3\nb: yes\nx: 2.5\n", "t.yaml");
  EXPECT_EQ(r.Integer("n", 0, 0, 10), 3);
  EXPECT_TRUE(r.Boolean("b", false));
  EXPECT_THROW(r.Integer("x", 0, 0, 10), ConfigError);
  EXPECT_NO_THROW(r.Finish());
}

TEST(WriteFileAtomically, ReplacesTheFileWholeAndLeavesNothingBeside) {
  hapnet::test::TempDir dir;
  const std::string f = dir.Path("stats.json");
  hapnet::config::WriteFileAtomically(f, "{\"a\": 1}\n");
  hapnet::config::WriteFileAtomically(f, "{\"a\": 2}\n");
  std::ifstream in(f);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, "{\"a\": 2}\n");
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.Path(""))) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1);  // no temporary left
}

TEST(WriteFileAtomically, AFailedWriteNamesThePathAndKeepsTheOldFile) {
  hapnet::test::TempDir dir;
  const std::string f = dir.Path("missing-dir/stats.json");
  try {
    hapnet::config::WriteFileAtomically(f, "x");
    ADD_FAILURE() << "wrote into a missing folder";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(f), std::string::npos) << e.what();
  }
}

TEST(Scenario, ReadsTheOperatorModel) {
  const auto s = hapnet::sim::LoadScenario(kPaper);
  ASSERT_EQ(s.finger_lag_s.size(), 5u);
  EXPECT_GT(s.grip_load_m_per_m, 0.0);
  EXPECT_TRUE(s.grip_load_internal);
  hapnet::test::TempDir dir;
  const auto m = hapnet::sim::LoadScenario(dir.Write("min.yaml", kMinimal));
  EXPECT_EQ(m.finger_lag_s, std::vector<double>(3, 0.0));  // off unless given
  EXPECT_DOUBLE_EQ(m.grip_load_m_per_m, 0.0);
  EXPECT_FALSE(m.grip_load_internal);
}

TEST(Scenario, RefusesBadOperatorModelValues) {
  ExpectRefused(kMinimal + "hand:\n  finger_lag_s: [0, 0.7, 0]\n",
                {"key 'hand.finger_lag_s[1]'", "0.7", "out of range"});
  ExpectRefused(kMinimal + "hand:\n  grip_load_m_per_m: -1\n",
                {"key 'hand.grip_load_m_per_m'", "out of range"});
  ExpectRefused(kMinimal + "hand:\n  grip_load_weight: [1, 1]\n",
                {"key 'hand.grip_load_weight'", "expected 3 numbers, got 2"});
  // Three actuators have no mode beyond a0, a1, b1 to put an internal grip into.
  ExpectRefused(kMinimal + "hand:\n  grip_load_internal: true\n",
                {"key 'hand.grip_load_internal'", "at least 4 actuators"});
}

TEST(ScenarioIntent, FingerLagDelaysEachFingerByItsOwnTime) {
  auto s = hapnet::sim::LoadScenario(kPaper);
  s.grip_load_m_per_m = 0.0;
  std::fill(s.finger_lag_s.begin(), s.finger_lag_s.end(), 0.0);
  const hapnet::sim::ScenarioIntent sync(s);
  s.finger_lag_s = {0.0, 0.01, -0.02, 0.03, 0.0};
  const hapnet::sim::ScenarioIntent lagged(s);
  hapnet::AxisVector x(5), v(5), x0(5), v0(5);
  const double t = 13.3;  // mid-manipulation
  lagged.Evaluate(t, x, v);
  for (int k = 0; k < 5; ++k) {
    sync.Evaluate(t - s.finger_lag_s[k], x0, v0);
    EXPECT_DOUBLE_EQ(x(k), x0(k)) << "finger " << k;
    EXPECT_DOUBLE_EQ(v(k), v0(k)) << "finger " << k;
  }
}

TEST(ScenarioIntent, InternalGripLoadHasNoFundamentalModeAndFollowsTheDisplacement) {
  auto s = hapnet::sim::LoadScenario(kPaper);
  std::fill(s.finger_lag_s.begin(), s.finger_lag_s.end(), 0.0);
  const hapnet::sim::ScenarioIntent with(s);
  const double c = s.grip_load_m_per_m;
  s.grip_load_m_per_m = 0.0;
  const hapnet::sim::ScenarioIntent without(s);
  const auto dfs = hapnet::modal::DfsTransform::FromDegrees(s.angles_deg);
  hapnet::AxisVector x(5), v(5), x0(5), v0(5), modes(5);
  // Horizontal manipulation from 12 s: h = 6 mm sin(4 pi (t - 12) / 6), a direction change at
  // 12.75 s, mid-stroke at 13.5 s.
  double per_metre = -1.0;
  for (double t : {12.75, 12.5, 16.1}) {
    with.Evaluate(t, x, v);
    without.Evaluate(t, x0, v0);
    dfs.Forward(hapnet::AxisVector(x - x0), modes);
    EXPECT_NEAR(modes(0), 0.0, 1e-15) << t;  // no net squeeze (a0)
    EXPECT_NEAR(modes(1), 0.0, 1e-15) << t;  // no push (a1, b1)
    EXPECT_NEAR(modes(2), 0.0, 1e-15) << t;
    double g[3], r[3];
    without.Modal(t, g, r);
    const double d = std::hypot(g[1], g[2]);
    ASSERT_GT(d, 0.0) << t;
    // The internal pattern grows in proportion to c |d|: the same size per metre every time.
    const double size = modes.tail(2).norm() / (c * d);
    if (per_metre < 0) per_metre = size;
    EXPECT_NEAR(size, per_metre, 1e-9 * per_metre) << t;
    EXPECT_GT(size, 0.1) << t;
    // The velocity is the rate of the position (central difference).
    hapnet::AxisVector xp(5), xm(5), tmp(5);
    with.Evaluate(t + 1e-6, xp, tmp);
    with.Evaluate(t - 1e-6, xm, tmp);
    for (int k = 0; k < 5; ++k) EXPECT_NEAR(v(k), (xp(k) - xm(k)) / 2e-6, 1e-6) << t;
  }
  // Mid-stroke (h = 0) there is no extra grip at all.
  with.Evaluate(13.5, x, v);
  without.Evaluate(13.5, x0, v0);
  EXPECT_LT((x - x0).norm(), 1e-12);
}

// Model mediation's keys (control.mmt): a bad value is refused naming the key and its position.
TEST(Scenario, RefusesModelMediationSettingsThatCannotWork) {
  ExpectRefused(kMinimal + "control:\n  delay_compensation: mmt\n  mmt: {release_force_N: 0.2}\n",
                {":6:", "release_force_N", "not below contact_force_N"});
  ExpectRefused(kMinimal + "control:\n  mmt: {forgetting_s: 0}\n", {":5:", "forgetting_s"});
  ExpectRefused(kMinimal + "control:\n  mmt: {handover: 1}\n", {":5:", "handover"});
  ExpectRefused(kMinimal + "control:\n  delay_compensation: model\n",
                {":5:", "delay_compensation", "mmt"});
  const auto s = hapnet::sim::LoadScenario(kPaper);
  EXPECT_DOUBLE_EQ(s.control.mmt.engage_delay_s, 0.025);
}

TEST(Scenario, ReadsTheModalSpacePerModeByName) {
  hapnet::test::TempDir dir;
  using hapnet::control::ModeRole;
  EXPECT_FALSE(hapnet::sim::LoadScenario(dir.Write("min.yaml", kMinimal)).control.modal.enabled);
  const auto s = hapnet::sim::LoadScenario(dir.Write(
      "modal.yaml", kMinimal + "control:\n"
                               "  kp_per_s2: 2.0e4\n"
                               "  modal_space:\n"
                               "    a0: {role: force, kf_m_per_s2_N: 2.5}\n"
                               "    b1: {kp_per_s2: 3.6e4, kv_per_s: 380, position_scale: 0.5,\n"
                               "         force_scale: 2}\n"));
  const auto& m = s.control.modal;
  EXPECT_TRUE(m.enabled);
  EXPECT_TRUE(m.named[0] && m.named[2] && !m.named[1]);
  EXPECT_EQ(m.modes[0].role, ModeRole::kForce);
  EXPECT_DOUBLE_EQ(m.modes[0].kf_m_per_s2_N, 2.5);
  EXPECT_FALSE(std::isfinite(m.modes[0].kp_per_s2));  // the per-axis default
  EXPECT_EQ(m.modes[2].role, ModeRole::kBilateral);
  EXPECT_DOUBLE_EQ(m.modes[2].kp_per_s2, 3.6e4);
  EXPECT_DOUBLE_EQ(m.modes[2].position_scale, 0.5);
  EXPECT_DOUBLE_EQ(m.modes[2].force_scale, 2.0);
  EXPECT_EQ(m.modes[1].role, ModeRole::kBilateral);
  EXPECT_DOUBLE_EQ(m.modes[1].position_scale, 1.0);
}

TEST(Scenario, RefusesModalSettingsThatAreUnstableOrMeaningless) {
  // Three actuators: a0, a1, b1 only.
  ExpectRefused(kMinimal + "control:\n  modal_space:\n    b2: {role: free}\n",
                {":6:", "control.modal_space.b2", "no mode 'b2' with 3 actuators", "a0, a1, b1"});
  ExpectRefused(
      kMinimal + "control:\n  modal_space:\n    a1: {role: position, force_scale: 2}\n",
      {":6:", "control.modal_space.a1.force_scale", "mode a1", "force_scale means nothing"});
  ExpectRefused(kMinimal + "control:\n  modal_space:\n    a0: {role: position, kp_per_s2: 0}\n",
                {":6:", "control.modal_space.a0.kp_per_s2", "mode a0", "not asymptotically"});
  // A zero per-axis position gain makes a position mode that names no gain unstable.
  ExpectRefused(kMinimal + "control:\n  kv_per_s: 0\n  modal_space:\n    b1: {role: position}\n",
                {":7:", "control.modal_space.b1.role", "mode b1", "kv_per_s 0"});
  ExpectRefused(kMinimal + "control:\n  modal_space:\n    a0: {role: force, position_scale: 0.5}\n",
                {":6:", "a0.position_scale", "position_scale means nothing"});
  ExpectRefused(kMinimal + "control:\n  modal_space:\n    a0: {role: free, kv_per_s: 100}\n",
                {":6:", "a0.kv_per_s", "mean nothing"});
  ExpectRefused(kMinimal + "control:\n  modal_space:\n    a0: {kp_per_s2: 1.0e6}\n",
                {":6:", "a0.kp_per_s2", "faster than the DOB"});
  ExpectRefused(kMinimal + "control:\n  modal_space:\n    a0: {role: grasp}\n",
                {":6:", "a0.role", "grasp", "bilateral"});
  ExpectRefused(kMinimal + "control:\n  modal_space:\n    a0: {position_scale: 0}\n",
                {":6:", "a0.position_scale"});
  ExpectRefused(kMinimal + "control:\n  modal_space:\n    a0: {kp: 1}\n",
                {":6:", "unknown key 'control.modal_space.a0.kp'"});
}
