// Section 5.2's findings reproduced on the simulated experiment (deploy/scenarios/paper.yaml).
#include <gtest/gtest.h>

#include <map>

#include "hapnet/analysis/offline.hpp"
#include "hapnet/sim/lockstep.hpp"

using namespace hapnet;

namespace {

// Simulates a scenario and summarises it per phase label, analysing every 10th cycle (1 kHz).
std::map<std::string, analysis::PhaseStats> Analyse(const std::string& file) {
  const sim::Scenario scenario = sim::LoadScenario(std::string(HAPNET_SCENARIO_DIR) + "/" + file);
  sim::LockstepSimulation s(scenario);
  analysis::PairAnalyzer analyzer(modal::DfsTransform::FromDegrees(scenario.angles_deg),
                                  modal::IndexFloors{});
  analysis::PhaseSummary summary(analyzer.transform().mode_names());
  record::RecordingRow row;
  analysis::PairModes modes;
  const auto cycles = static_cast<std::uint64_t>(scenario.duration_s() * scenario.rate_hz);
  for (std::uint64_t k = 0; k < cycles; ++k) {
    s.Step();
    if (k % 10 != 0) continue;
    row.t_s = s.sample_time_s();
    row.master_position_m = s.master_state().position_m;
    row.slave_position_m = s.slave_state().position_m;
    row.master_force_N = s.master_state().force_N;
    row.slave_force_N = s.slave_state().force_N;
    analyzer.Analyze(row, modes);
    summary.Add(row, scenario.phases[s.phase_index()].label, modes);
  }
  std::map<std::string, analysis::PhaseStats> out;
  for (const auto& p : summary.ByLabel()) out[p.label] = p;
  return out;
}

std::string Name(int mode) { return mode < 0 ? "none" : modal::ModeName(mode); }

class PaperFindings : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    soft_ = new auto(Analyse("paper.yaml"));
    stiff_ = new auto(Analyse("paper-stiff-ball.yaml"));
  }
  static void TearDownTestSuite() {
    delete soft_;
    delete stiff_;
  }
  static std::map<std::string, analysis::PhaseStats>* soft_;
  static std::map<std::string, analysis::PhaseStats>* stiff_;
};
std::map<std::string, analysis::PhaseStats>* PaperFindings::soft_ = nullptr;
std::map<std::string, analysis::PhaseStats>* PaperFindings::stiff_ = nullptr;

}  // namespace

TEST_F(PaperFindings, SoftBallGraspHasHigherPositionThdThanFreeMotion) {
  const double grasp = soft_->at("grasp").slave.mean_thd_x;
  const double free = soft_->at("free").slave.mean_thd_x;
  EXPECT_GT(grasp, 2.0 * free) << "grasp " << grasp << " free " << free;
}

TEST_F(PaperFindings, GraspModeHasTheHighestContentRateDuringThePureGrasp) {
  const auto& g = soft_->at("grasp");
  EXPECT_EQ(Name(g.slave.top_x[0]), "a0");
  EXPECT_EQ(Name(g.master.top_x[0]), "a0");
  EXPECT_EQ(Name(g.slave.top_f[0]), "a0");
  EXPECT_GT(g.slave.mean_cr_x[0], 0.5);
}

TEST_F(PaperFindings, A0AndA1LeadDuringHorizontalManipulation) {
  const auto& h = soft_->at("horizontal");
  EXPECT_EQ(Name(h.slave.top_x[0]), "a0");
  EXPECT_EQ(Name(h.slave.top_x[1]), "a1");
  EXPECT_EQ(Name(h.master.top_x[1]), "a1");
}

TEST_F(PaperFindings, A0AndB1LeadDuringVerticalManipulation) {
  const auto& v = soft_->at("vertical");
  EXPECT_EQ(Name(v.slave.top_x[0]), "a0");
  EXPECT_EQ(Name(v.slave.top_x[1]), "b1");
  EXPECT_EQ(Name(v.master.top_x[1]), "b1");
}

TEST_F(PaperFindings, StiffBallGivesLowerPositionThdThanTheSoftOne) {
  for (const char* phase : {"grasp", "horizontal", "vertical"}) {
    EXPECT_LT(stiff_->at(phase).slave.mean_thd_x, 0.5 * soft_->at(phase).slave.mean_thd_x) << phase;
  }
}

TEST_F(PaperFindings, ForceIndicesAreDefinedInContact) {
  // Once in contact the force modes are far above the floor, so THD of force is defined; the
  // grasp phases begin with a third of their time closing in on the ball through the air.
  EXPECT_GT(soft_->at("grasp").slave.defined_thd_f, 0.75);
  EXPECT_GT(soft_->at("horizontal").slave.defined_thd_f, 0.99);
}
