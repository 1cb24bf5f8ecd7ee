// Section 5.2's findings reproduced on the simulated experiment (deploy/scenarios/paper.yaml).
#include <gtest/gtest.h>

#include <algorithm>
#include <map>

#include "hapnet/analysis/offline.hpp"
#include "hapnet/sim/lockstep.hpp"
#include "paper_run.hpp"

using namespace hapnet;

namespace {

analysis::PhaseSummary Simulate(const sim::Scenario& scenario) {
  return test::SimulateAndSummarise(scenario);
}

sim::Scenario Load(const std::string& file) { return test::PaperScenario(file); }

std::map<std::string, analysis::PhaseStats> ByLabel(const analysis::PhaseSummary& summary) {
  std::map<std::string, analysis::PhaseStats> out;
  for (const auto& p : summary.ByLabel()) out[p.label] = p;
  return out;
}

std::map<std::string, analysis::PhaseStats> Analyse(const std::string& file) {
  return ByLabel(Simulate(Load(file)));
}

// Slave force THD near direction changes over mid-stroke, per manipulation label.
std::map<std::string, analysis::DirectionChangeStats> WasteForce(const sim::Scenario& scenario) {
  std::map<std::string, analysis::DirectionChangeStats> out;
  for (const auto& r : Simulate(scenario).direction_changes().Results()) out[r.label] = r;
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

// Fig. 7(b): "much waste force is generated when the operator changes the direction of the
// manipulation". Windows as in the issue: near a change where a sinusoidal stroke's |modal
// velocity| is below 20% of its peak, mid-stroke above 80% (DirectionChangeSummary).
TEST(WasteForce, SlaveForceThdRisesWhereTheManipulationChangesDirection) {
  const auto w = WasteForce(Load("paper.yaml"));
  for (const char* phase : {"horizontal", "vertical"}) {
    ASSERT_TRUE(w.count(phase)) << phase;
    const auto& r = w.at(phase);
    EXPECT_GT(r.near_rows, 300) << phase;  // every direction change of the phase counted
    EXPECT_GT(r.mid_rows, 500) << phase;
    EXPECT_GE(r.ratio(), 1.2) << phase << ": near " << r.near_thd_f << " mid " << r.mid_thd_f;
  }
}

// The same without the grip-load coupling and the finger lags: a synchronous hand that does not
// tighten with the load gives no waste force at the direction changes (the old model, ratio
// 0.97 and 0.95 measured), so the test above can fail.
TEST(WasteForce, DisappearsWithoutTheOperatorModel) {
  auto s = Load("paper.yaml");
  s.grip_load_m_per_m = 0.0;
  std::fill(s.finger_lag_s.begin(), s.finger_lag_s.end(), 0.0);
  const auto w = WasteForce(s);
  for (const char* phase : {"horizontal", "vertical"}) {
    const double ratio = w.at(phase).ratio();
    EXPECT_GT(ratio, 0.85) << phase;
    EXPECT_LT(ratio, 1.1) << phase;
  }
}

// Finger lags alone do not make it: a time shift makes the fingers disagree in proportion to
// the stroke's velocity, which is largest mid-stroke and zero at the direction change.
TEST(WasteForce, FingerLagsAloneDoNotMakeIt) {
  auto s = Load("paper.yaml");
  s.grip_load_m_per_m = 0.0;
  s.finger_lag_s = {0.0, 0.02, -0.015, 0.03, 0.045};
  const auto w = WasteForce(s);
  for (const char* phase : {"horizontal", "vertical"}) {
    EXPECT_LT(w.at(phase).ratio(), 1.1) << phase;
  }
}

// In manipulation the content rate of the mode that moves the object (a1 horizontally, b1
// vertically) stays close to its value while only grasping: the unequal squeeze on the
// non-uniform layout already pushes the ball against its stand with a steady a1 and b1 force,
// and the manipulation's load (the stand, 150 N/m over the 6 mm stroke; the 50 g ball's inertia
// is negligible) swings about that offset, so the mean magnitude changes little.
TEST_F(PaperFindings, ManipulationContentRatesStayNearTheGraspValues) {
  const auto& g = soft_->at("grasp").slave.mean_cr_f;
  const auto& h = soft_->at("horizontal").slave.mean_cr_f;
  const auto& v = soft_->at("vertical").slave.mean_cr_f;
  EXPECT_GT(h[1], g[1]);                // a1 rises in the horizontal manipulation...
  EXPECT_LT(h[1], 1.3 * g[1]);          // ...but by less than 30%
  EXPECT_NEAR(v[2], g[2], 0.3 * g[2]);  // b1 in the vertical one within 30% of the grasp
}

TEST(PaperFindingsVerdict, TheSummaryJudgesTheFourFindings) {
  const analysis::PhaseSummary summary = Simulate(Load("paper.yaml"));
  const analysis::PaperFindings f = summary.Findings();
  ASSERT_TRUE(f.labelled);
  EXPECT_TRUE(f.grasp_thd_over_free);
  EXPECT_TRUE(f.a0_leads_grasp);
  EXPECT_TRUE(f.a1_in_horizontal);
  EXPECT_TRUE(f.b1_in_vertical);
  const auto labels = ByLabel(summary);
  EXPECT_EQ(f.thd_x_grasp_slave, labels.at("grasp").slave.mean_thd_x);
  EXPECT_EQ(f.thd_x_free_slave, labels.at("free").slave.mean_thd_x);
  EXPECT_NE(
      summary.Markdown().find("Section 5.2 findings (Shimono, Hatta and Motoi 2013): all hold"),
      std::string::npos);
  // A run without the paper's labels is not judged.
  const analysis::PhaseSummary none({"a0", "a1", "b1"});
  EXPECT_FALSE(none.Findings().labelled);
  EXPECT_FALSE(none.Findings().hold());
  EXPECT_EQ(none.Markdown().find("Section 5.2"), std::string::npos);
}
