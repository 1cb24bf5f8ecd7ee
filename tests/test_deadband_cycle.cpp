// The deadband in the one bilateral cycle and on the paper scenario (link.deadband): what a
// side transmits (keep-alives, state changes at once), what it reconstructs (predicted
// position, held energy), no allocation, the keep-alive refused when the watchdog could not
// judge liveness on it; and, in the lockstep simulation of the paper scenario, the goals at
// k = 10%: 95% fewer samples each way, the Section 5.2 findings, RMS x_m - x_s at most 2 times
// and RMS f_m + f_s at most 1.5 times that without the deadband, no safe entry. The force bound
// fails for a deadband that drops every change (only keep-alives).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "alloc_counter.hpp"
#include "hapnet/control/bilateral_cycle.hpp"
#include "hapnet/sim/scenario.hpp"
#include "hapnet/sim/sweep.hpp"

using namespace hapnet;
using namespace hapnet::control;

namespace {

constexpr int kAxes = 3;
constexpr double kPeriod = 1e-3;

CycleConfig Config(bool deadband) {
  CycleConfig c;
  c.side = Side::kMaster;
  c.axes = kAxes;
  c.control.period_s = kPeriod;
  c.watchdog.peer_timeout_s = 0.05;
  c.watchdog.ramp_in_s = 0.2;
  c.deadband.enabled = deadband;
  c.deadband.keepalive_hz = 200.0;  // every 5 cycles
  c.angles_rad = {0.0, 2.0 * M_PI / 3.0, 4.0 * M_PI / 3.0};
  return c;
}

SideState PeerAt(double x_m, double v_m_per_s, double energy_J) {
  SideState s;
  s.position_m = AxisVector::Constant(kAxes, x_m);
  s.velocity_m_per_s = AxisVector::Constant(kAxes, v_m_per_s);
  s.force_N = AxisVector::Constant(kAxes, 0.5);
  s.current_A = AxisVector::Zero(kAxes);
  s.energy_in_J = AxisVector::Constant(kAxes, energy_J);
  return s;
}

TEST(DeadbandCycle, WithoutADeadbandEverySampleGoesOut) {
  BilateralCycle c(Config(false));
  const AxisVector here = AxisVector::Zero(kAxes);
  for (int k = 0; k < 50; ++k) {
    c.Step(k * kPeriod, here, false, PeerView{});
    EXPECT_TRUE(c.Transmit(k * kPeriod));
  }
  EXPECT_EQ(c.transmitted(), 50u);
}

TEST(DeadbandCycle, AStillSideSendsOnlyKeepalivesAndAFaultAtOnce) {
  BilateralCycle c(Config(true));
  const AxisVector here = AxisVector::Constant(kAxes, 0.01);
  c.Reset(here);
  std::vector<int> sent;
  for (int k = 0; k < 23; ++k) {
    c.Step(k * kPeriod, here, false, PeerView{});
    if (c.Transmit(k * kPeriod)) sent.push_back(k);
  }
  EXPECT_EQ(sent, (std::vector<int>{0, 5, 10, 15, 20}));
  // A drive fault: the safe state's status goes out in the cycle it happens.
  c.Step(23 * kPeriod, here, true, PeerView{});
  EXPECT_EQ(c.state(), CouplingState::kSafe);
  EXPECT_TRUE(c.Transmit(23 * kPeriod));
  c.Step(24 * kPeriod, here, true, PeerView{});
  EXPECT_FALSE(c.Transmit(24 * kPeriod));
}

TEST(DeadbandCycle, TheReceivedSampleIsPredictedAlongItsVelocityAndItsEnergyHeld) {
  BilateralCycle c(Config(true));  // predict (the default)
  c.Reset(AxisVector::Constant(kAxes, 0.01));
  const SideState peer = PeerAt(0.01, 0.02, 0.3);
  PeerView v;
  v.state = &peer;
  v.new_sample = true;
  v.age_s = v.since_arrival_s = 0.0;
  v.sample_time_s = 100.0;  // the sender's clock
  v.stream_epoch = 1;
  c.Step(0.0, AxisVector::Constant(kAxes, 0.01), false, v);
  ASSERT_NE(c.peer_used(), nullptr);
  EXPECT_EQ(c.peer_used()->position_m(0), 0.01);
  // 3 ms later, no new sample: 20 mm/s * 3 ms = 60 um ahead; the energy is what was sent.
  v.new_sample = false;
  v.age_s = v.since_arrival_s = 0.003;
  c.Step(0.003, AxisVector::Constant(kAxes, 0.01), false, v);
  EXPECT_NEAR(c.peer_used()->position_m(1), 0.01006, 1e-12);
  EXPECT_EQ(c.peer_used()->energy_in_J(2), 0.3);
  // The prediction stops at one keep-alive period (5 ms): a cut link is not extrapolated.
  v.age_s = v.since_arrival_s = 0.030;
  c.Step(0.030, AxisVector::Constant(kAxes, 0.01), false, v);
  EXPECT_NEAR(c.peer_used()->position_m(0), 0.0101, 1e-12);
}

TEST(DeadbandCycle, StepAndTransmitDoNotAllocate) {
  CycleConfig cfg = Config(true);
  cfg.deadband.space = DeadbandSpace::kModes;
  BilateralCycle c(cfg);
  c.Reset(AxisVector::Constant(kAxes, 0.01));
  SideState peer = PeerAt(0.01, 0.0, 0.0);
  PeerView v;
  v.state = &peer;
  v.age_s = v.since_arrival_s = 0.001;
  v.stream_epoch = 1;
  const AxisVector here = AxisVector::Constant(kAxes, 0.01);
  const std::uint64_t before = test::AllocationCount();
  for (int k = 0; k < 500; ++k) {
    peer.position_m.array() += 1e-6;
    v.new_sample = k % 3 == 0;
    v.sample_time_s = k * kPeriod;
    c.Step(k * kPeriod, here, false, v);
    c.Transmit(k * kPeriod);
  }
  EXPECT_EQ(test::AllocationCount(), before);
  EXPECT_EQ(c.state(), CouplingState::kCoupled);
}

TEST(DeadbandCycle, AKeepaliveTheWatchdogCannotJudgeIsRefused) {
  CycleConfig cfg = Config(true);
  cfg.deadband.keepalive_hz = 30.0;  // 33 ms: not twice within 50 ms
  try {
    BilateralCycle c(cfg);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("keepalive_hz"), std::string::npos) << e.what();
  }
  cfg.deadband.keepalive_hz = 40.0;  // 25 ms: two within 50 ms
  EXPECT_NO_THROW(BilateralCycle{cfg});
}

sim::SweepPoint PaperRun(const DeadbandSettings& deadband, double delay_s = 0.0,
                         DelayCompensation method = DelayCompensation::kNone) {
  sim::Scenario s = sim::LoadScenario(std::string(HAPNET_SCENARIO_DIR) + "/paper.yaml");
  s.deadband = deadband;
  s.control.delay_compensation = static_cast<std::uint8_t>(method);
  return sim::RunSweep(s, {delay_s}, {0.0}).at(0);
}

TEST(DeadbandPaper, TenPercentMeetsTheGoals) {
  const sim::SweepPoint off = PaperRun(DeadbandSettings{});
  DeadbandSettings d;  // k = 10% for velocity and force, predict, per axis
  d.enabled = true;
  const sim::SweepPoint on = PaperRun(d);
  ASSERT_EQ(off.sent_per_s_master_to_slave, 10000.0);
  EXPECT_LE(on.sent_per_s_master_to_slave, 0.05 * off.sent_per_s_master_to_slave);
  EXPECT_LE(on.sent_per_s_slave_to_master, 0.05 * off.sent_per_s_slave_to_master);
  EXPECT_TRUE(on.stable);
  EXPECT_EQ(on.safe_entries, 0u);
  EXPECT_TRUE(on.findings_hold());
  EXPECT_LE(on.rms_position_error_m, 2.0 * off.rms_position_error_m);
  EXPECT_LE(on.rms_force_sum_N, 1.5 * off.rms_force_sum_N);
  RecordProperty("sent_per_s", std::to_string(on.sent_per_s_master_to_slave));
  RecordProperty("rms_x_um", std::to_string(on.rms_position_error_m * 1e6));
}

TEST(DeadbandPaper, ADeadbandThatDropsEveryChangeFailsTheBounds) {
  const sim::SweepPoint off = PaperRun(DeadbandSettings{});
  DeadbandSettings d;
  d.enabled = true;
  d.reconstruction = DeadbandReconstruction::kHold;
  d.position.floor = 0.01;  // no change triggers: keep-alives only
  d.velocity = {0.0, 1.0};
  d.force = {0.0, 100.0};
  const sim::SweepPoint on = PaperRun(d);
  EXPECT_LE(on.sent_per_s_master_to_slave, 210.0);
  // Measured: the positions still track (0.99 um, the keep-alives at 200 Hz), but the force
  // error doubles (0.25 against 0.12 N).
  EXPECT_GT(on.rms_force_sum_N, 1.5 * off.rms_force_sum_N);
}

TEST(DeadbandPaper, WorksWithTheDelayCompensationAt50ms) {
  DeadbandSettings d;
  d.enabled = true;
  // Time-domain passivity: the energies carried are those the sender had (never predicted), so
  // the observer's margin stays >= 0.
  const sim::SweepPoint tdpa = PaperRun(d, 0.05, DelayCompensation::kTdpa);
  EXPECT_TRUE(tdpa.stable);
  EXPECT_GE(tdpa.tdpa_min_margin_J, 0.0);
  EXPECT_GT(tdpa.tdpa_dissipated_J, 0.0);
  EXPECT_LE(tdpa.sent_per_s_master_to_slave, 1500.0);
  // Model mediation: the model goes out when the force it renders leaves the force band.
  const sim::SweepPoint off = PaperRun(DeadbandSettings{}, 0.05, DelayCompensation::kMmt);
  const sim::SweepPoint mmt = PaperRun(d, 0.05, DelayCompensation::kMmt);
  EXPECT_TRUE(mmt.stable);
  EXPECT_EQ(mmt.safe_entries, 0u);
  EXPECT_TRUE(mmt.findings_hold());
  EXPECT_LE(mmt.sent_per_s_master_to_slave, 500.0);
  EXPECT_LE(mmt.sent_per_s_slave_to_master, 500.0);
  EXPECT_LE(mmt.rms_delayed_tracking_m, 2.0 * off.rms_delayed_tracking_m);
  EXPECT_LE(mmt.rms_delayed_force_N, 1.5 * off.rms_delayed_force_N);
}

}  // namespace
