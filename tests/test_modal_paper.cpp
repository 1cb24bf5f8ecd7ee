// Control in the modal space on the paper scenario (lockstep simulation, 10 kHz): the shipped
// settings of deploy/scenarios against paper.yaml, per mode (RMS X_m - X_s and F_m + F_s,
// X = T x, F = T f), with the Section 5.2 findings; a scaled mode; and the delay compensations
// with modal control at 50 ms.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <map>
#include <string>

#include "hapnet/sim/sweep.hpp"
#include "paper_run.hpp"

using namespace hapnet;

namespace {

constexpr int kA0 = 0, kA1 = 1, kB1 = 2, kA2 = 3, kB2 = 4;

// Per label: the summary's statistics, and the RMS of each side's mode forces and positions.
struct ModalRun {
  std::map<std::string, analysis::PhaseStats> by_label;
  analysis::PaperFindings findings;
  std::map<std::string, std::array<double, 5>> master_force_N, slave_force_N;
  std::map<std::string, std::array<double, 5>> master_x_m, slave_x_m;
  // RMS of alpha X_m - X_s and of F_m + beta F_s in a1 with alpha = 0.5, beta = 2.
  std::map<std::string, double> scaled_x_error_m, scaled_force_sum_N;
};

ModalRun Simulate(const sim::Scenario& s) {
  ModalRun r;
  std::map<std::string, long> rows;
  std::map<std::string, double> sq_sx, sq_sf;
  const auto summary = test::SimulateAndSummarise(
      s, 10, [&](const std::string& label, const analysis::PairModes& m) {
        ++rows[label];
        for (int j = 0; j < 5; ++j) {
          r.master_force_N[label][j] += std::pow(m.master.force_modes_N(j), 2);
          r.slave_force_N[label][j] += std::pow(m.slave.force_modes_N(j), 2);
          r.master_x_m[label][j] += std::pow(m.master.position_modes_m(j), 2);
          r.slave_x_m[label][j] += std::pow(m.slave.position_modes_m(j), 2);
        }
        sq_sx[label] +=
            std::pow(0.5 * m.master.position_modes_m(kA1) - m.slave.position_modes_m(kA1), 2);
        sq_sf[label] += std::pow(m.master.force_modes_N(kA1) + 2.0 * m.slave.force_modes_N(kA1), 2);
      });
  for (const auto& p : summary.ByLabel()) r.by_label[p.label] = p;
  r.findings = summary.Findings();
  for (auto& [label, n] : rows) {
    for (auto* m : {&r.master_force_N, &r.slave_force_N, &r.master_x_m, &r.slave_x_m}) {
      for (double& v : (*m)[label]) v = std::sqrt(v / static_cast<double>(n));
    }
    r.scaled_x_error_m[label] = std::sqrt(sq_sx[label] / static_cast<double>(n));
    r.scaled_force_sum_N[label] = std::sqrt(sq_sf[label] / static_cast<double>(n));
  }
  return r;
}

double X(const ModalRun& r, const std::string& label, int mode) {
  return r.by_label.at(label).rms_mode_position_error_m.at(static_cast<std::size_t>(mode));
}
double F(const ModalRun& r, const std::string& label, int mode) {
  return r.by_label.at(label).rms_mode_force_sum_N.at(static_cast<std::size_t>(mode));
}

// Each run once per process, when a test first needs it (ctest runs every test in a process of
// its own).
class ModalPaper : public ::testing::Test {
 protected:
  static const ModalRun& Of(const std::string& file) {
    static std::map<std::string, ModalRun> runs;
    auto it = runs.find(file);
    if (it == runs.end()) it = runs.emplace(file, Simulate(test::PaperScenario(file))).first;
    return it->second;
  }
  const ModalRun& per_axis() const { return Of("paper.yaml"); }
  const ModalRun& modal_defaults() const { return Of("paper-modal-per-axis.yaml"); }
  const ModalRun& grasp_soft() const { return Of("paper-grasp-soft.yaml"); }
  const ModalRun& stiff() const { return Of("paper-manipulation-stiff.yaml"); }
};

const char* const kLabels[] = {"free", "grasp", "horizontal", "vertical", "release"};

TEST_F(ModalPaper, ThePerAxisGainsInTheModalSpaceReproducePaperYaml) {
  ASSERT_TRUE(per_axis().findings.hold());
  EXPECT_TRUE(modal_defaults().findings.hold());
  for (const char* label : kLabels) {
    for (int j = 0; j < 5; ++j) {
      // The closed loop carries the rounding of the two products along 23 s, through the ball's
      // contact and the stand's friction: measured up to 1.5% in the smallest force modes.
      EXPECT_NEAR(X(modal_defaults(), label, j), X(per_axis(), label, j),
                  0.03 * X(per_axis(), label, j) + 1e-9)
          << label << " mode " << j;
      EXPECT_NEAR(F(modal_defaults(), label, j), F(per_axis(), label, j),
                  0.03 * F(per_axis(), label, j) + 1e-4)
          << label << " mode " << j;
    }
  }
}

TEST_F(ModalPaper, ASoftGraspIsForceFaithfulAndGivesWayInA0Only) {
  // Measured: a0's F_m + F_s in the grasp 0.076 N against 0.186 N, its X_m - X_s 3.0 against
  // 0.86 um: the slave yields to the ball, and the operator feels the grasp more truly.
  EXPECT_LE(F(grasp_soft(), "grasp", kA0), 0.5 * F(per_axis(), "grasp", kA0));
  EXPECT_GE(X(grasp_soft(), "grasp", kA0), 2.0 * X(per_axis(), "grasp", kA0));
  // The manipulation modes keep their tracking (within 20%).
  for (const int j : {kA1, kB1}) {
    EXPECT_LE(X(grasp_soft(), "horizontal", j), 1.2 * X(per_axis(), "horizontal", j)) << j;
    EXPECT_LE(X(grasp_soft(), "vertical", j), 1.2 * X(per_axis(), "vertical", j)) << j;
  }
  EXPECT_TRUE(grasp_soft().findings.hold());
}

TEST_F(ModalPaper, StiffManipulationKeepsTheDeformationForceFromTheMaster) {
  // b1 four times stiffer: half the error or less in vertical manipulation (0.16 against
  // 0.38 um measured).
  EXPECT_LE(X(stiff(), "vertical", kB1), 0.5 * X(per_axis(), "vertical", kB1));
  // a2 and b2 position only: the operator's fingers feel a fifth of the deformation force or
  // less (b2: 0.08 against 0.97 N measured, a2 0.035 against 0.17 N), while the slave's ball
  // pushes back in full.
  for (const char* label : {"grasp", "horizontal", "vertical"}) {
    for (const int j : {kA2, kB2}) {
      EXPECT_LE(stiff().master_force_N.at(label)[j], 0.25 * per_axis().master_force_N.at(label)[j])
          << label << " mode " << j;
      EXPECT_GE(stiff().slave_force_N.at(label)[j], 0.8 * per_axis().slave_force_N.at(label)[j])
          << label << " mode " << j;
    }
  }
}

TEST(ModalPaperScaled, StiffA1AndB1AloneHalveTheManipulationErrorsAndKeepTheFindings) {
  sim::Scenario s = test::PaperScenario("paper-manipulation-stiff.yaml");
  s.control.modal.named[kA2] = s.control.modal.named[kB2] = false;
  s.control.modal.modes[kA2] = s.control.modal.modes[kB2] = control::ModeSetting{};
  const ModalRun stiff = Simulate(s);
  const ModalRun paper = Simulate(test::PaperScenario("paper.yaml"));
  // Measured: a1 0.14 against 0.57 um in horizontal, b1 0.09 against 0.38 um in vertical.
  EXPECT_LE(X(stiff, "horizontal", kA1), 0.5 * X(paper, "horizontal", kA1));
  EXPECT_LE(X(stiff, "vertical", kB1), 0.5 * X(paper, "vertical", kB1));
  EXPECT_TRUE(stiff.findings.hold());
}

TEST(ModalPaperScaled, APositionAndAForceScaleOnA1) {
  sim::Scenario s = test::PaperScenario("paper.yaml");
  s.control.modal.enabled = true;
  s.control.modal.named[kA1] = true;
  s.control.modal.modes[kA1].position_scale = 0.5;  // fine manipulation: the slave moves half
  s.control.modal.modes[kA1].force_scale = 2.0;     // the master feels twice the slave's force
  const ModalRun r = Simulate(s);
  // The slave's a1 is half the master's, and the master's a1 force twice the slave's.
  const double xs = r.slave_x_m.at("horizontal")[kA1], xm = r.master_x_m.at("horizontal")[kA1];
  EXPECT_NEAR(xs / xm, 0.5, 0.05);
  EXPECT_LE(r.scaled_x_error_m.at("horizontal"), 0.02 * xs);
  EXPECT_LE(r.scaled_force_sum_N.at("horizontal"), 0.2 * r.master_force_N.at("horizontal")[kA1]);
  RecordProperty("a1_ratio", std::to_string(xs / xm));
}

sim::SweepPoint At50ms(const std::string& file, control::DelayCompensation method) {
  sim::Scenario s = test::PaperScenario(file);
  s.control.delay_compensation = static_cast<std::uint8_t>(method);
  return sim::RunSweep(s, {0.05}, {0.0}).at(0);
}

TEST(ModalPaperDelay, TdpaKeepsTheModalCouplingPassiveAt50ms) {
  for (const char* file : {"paper-modal-per-axis.yaml", "paper-grasp-soft.yaml"}) {
    const sim::SweepPoint p = At50ms(file, control::DelayCompensation::kTdpa);
    EXPECT_TRUE(p.stable) << file;
    EXPECT_GE(p.tdpa_min_margin_J, -1e-12) << file;  // the pooled account never below zero
    EXPECT_GT(p.tdpa_dissipated_J, 0.0) << file;
  }
}

TEST(ModalPaperDelay, ModelMediationKeepsStiffManipulationStableAt50ms) {
  // Measured: delayed tracking 77 um; the deformation force kept from the master counts in
  // f_m + f_s (2.6 N).
  const sim::SweepPoint p =
      At50ms("paper-manipulation-stiff.yaml", control::DelayCompensation::kMmt);
  EXPECT_TRUE(p.stable);
  EXPECT_EQ(p.safe_entries, 0u);
  EXPECT_LE(p.rms_delayed_tracking_m, 150e-6);
}

TEST(ModalPaperDelay, ModelMediationMeetsTheTransparencyGoalsWithASoftGraspAt50ms) {
  const sim::SweepPoint p = At50ms("paper-grasp-soft.yaml", control::DelayCompensation::kMmt);
  EXPECT_TRUE(p.stable);
  EXPECT_EQ(p.safe_entries, 0u);
  EXPECT_TRUE(p.findings_hold());
  EXPECT_LE(p.rms_delayed_tracking_m, 50e-6);
  EXPECT_LE(p.rms_delayed_force_N, 0.3);
  RecordProperty("delayed_tracking_um", std::to_string(p.rms_delayed_tracking_m * 1e6));
  RecordProperty("delayed_force_N", std::to_string(p.rms_delayed_force_N));
}

}  // namespace
