// The bilateral law's signs, and the closed loop in the lockstep simulation: tracking bounds in
// free motion and steady contact, stability with link delay, and no allocation per cycle.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "alloc_counter.hpp"
#include "hapnet/control/bilateral.hpp"
#include "hapnet/control/delay_compensation.hpp"
#include "hapnet/record/recording_csv.hpp"
#include "hapnet/sim/lockstep.hpp"
#include "hapnet/sim/recorder.hpp"
#include "hapnet/sim/sweep.hpp"

using namespace hapnet;
using namespace hapnet::control;

namespace {

const std::string kPaper = std::string(HAPNET_SCENARIO_DIR) + "/paper.yaml";

struct Bounds {
  double free_max_x_error_m = 0;     // max |x_m - x_s| in free motion
  double contact_max_x_error_m = 0;  // max |x_m - x_s| in steady contact
  double contact_max_f_sum_N = 0;    // max |f_m + f_s| in steady contact
  double contact_min_force_N = 1e9;  // smallest slave force in steady contact (is it grasping?)
  double max_abs_position_m = 0;     // anywhere
  std::uint64_t non_finite = 0;
};

// Runs a scenario and measures the transparency errors per kind of phase. Steady contact is the
// second half of each `grasp` phase after its transition.
Bounds Measure(const sim::Scenario& scenario, std::optional<sim::LinkParameters> link = {}) {
  sim::LockstepSimulation s(scenario, link);
  Bounds b;
  const auto cycles = static_cast<std::uint64_t>(scenario.duration_s() * scenario.rate_hz);
  for (std::uint64_t k = 0; k < cycles; ++k) {
    s.Step();
    const sim::Phase& p = scenario.phases[s.phase_index()];
    const double local = s.sample_time_s() - p.start_s;
    const auto& m = s.master_state();
    const auto& sl = s.slave_state();
    const double ex = (m.position_m - sl.position_m).cwiseAbs().maxCoeff();
    const double ef = (m.force_N + sl.force_N).cwiseAbs().maxCoeff();
    b.max_abs_position_m = std::max(b.max_abs_position_m, m.position_m.cwiseAbs().maxCoeff());
    if (p.label == "free" && local > p.transition_s) {
      b.free_max_x_error_m = std::max(b.free_max_x_error_m, ex);
    }
    if (p.label == "grasp" && local > p.transition_s + 0.5 * (p.duration_s - p.transition_s)) {
      b.contact_max_x_error_m = std::max(b.contact_max_x_error_m, ex);
      b.contact_max_f_sum_N = std::max(b.contact_max_f_sum_N, ef);
      b.contact_min_force_N = std::min(b.contact_min_force_N, sl.force_N.minCoeff());
    }
  }
  b.non_finite = s.stats().non_finite_cycles;
  std::printf(
      "measured: free max|x_m-x_s| %.2f um, contact max|x_m-x_s| %.2f um, "
      "contact max|f_m+f_s| %.4f N, contact min f_s %.3f N\n",
      b.free_max_x_error_m * 1e6, b.contact_max_x_error_m * 1e6, b.contact_max_f_sum_N,
      b.contact_min_force_N);
  return b;
}

}  // namespace

TEST(BilateralLaw, PositionErrorPullsTheSidesTogether) {
  const BilateralGains g;  // Table 1
  const AxisSample ahead{0.011, 0.0, 0.0}, behind{0.010, 0.0, 0.0};
  // Master 1 mm ahead: master decelerates, slave accelerates, each by Kp e / 2.
  EXPECT_NEAR(SideAccelerationReference(Side::kMaster, ahead, behind, g), -5.0, 1e-12);
  EXPECT_NEAR(SideAccelerationReference(Side::kSlave, behind, ahead, g), 5.0, 1e-12);
  const ModalAcceleration a = BilateralModalReference(ahead, behind, g);
  EXPECT_NEAR(a.differential_m_per_s2, -10.0, 1e-12);
  EXPECT_NEAR(a.common_m_per_s2, 0.0, 1e-12);
}

TEST(BilateralLaw, ForceImbalanceMovesBothSidesTogether) {
  const BilateralGains g;
  // The object pushes back 2 N, the operator pushes in only 1.5 N: f_m + f_s = 0.5 N > 0, so
  // both sides yield (move outward) at Kf (f_m + f_s) / 2.
  const AxisSample master{0.02, 0.0, -1.5}, slave{0.02, 0.0, 2.0};
  EXPECT_NEAR(SideAccelerationReference(Side::kMaster, master, slave, g), -0.25, 1e-12);
  EXPECT_NEAR(SideAccelerationReference(Side::kSlave, slave, master, g), -0.25, 1e-12);
  // Uncoupled (no peer), a side only follows its own force.
  EXPECT_NEAR(SideAccelerationReference(Side::kMaster, master, slave, g, 0.0), 0.75, 1e-12);
}

TEST(BilateralLaw, VelocityErrorIsDamped) {
  const BilateralGains g;
  const AxisSample fast{0.0, 0.01, 0.0}, still{0.0, 0.0, 0.0};
  EXPECT_NEAR(SideAccelerationReference(Side::kMaster, fast, still, g), -1.0, 1e-12);
  EXPECT_NEAR(SideAccelerationReference(Side::kSlave, still, fast, g), 1.0, 1e-12);
}

// Stated bounds (docs/control.md): free motion |x_m - x_s| < 20 um; steady contact
// |x_m - x_s| < 20 um and |f_m + f_s| < 0.1 N (grasp forces are 1-3 N), paper scenario, 10 kHz.
TEST(BilateralLoop, TracksInFreeMotionAndSteadyContact) {
  const Bounds b = Measure(sim::LoadScenario(kPaper));
  EXPECT_EQ(b.non_finite, 0u);
  EXPECT_LT(b.free_max_x_error_m, 20e-6);
  EXPECT_LT(b.contact_max_x_error_m, 20e-6);
  EXPECT_LT(b.contact_max_f_sum_N, 0.1);
  EXPECT_GT(b.contact_min_force_N, 0.2) << "the slave must actually be grasping the ball";
}

TEST(BilateralLoop, StiffBallContactStaysTransparent) {
  const Bounds b =
      Measure(sim::LoadScenario(std::string(HAPNET_SCENARIO_DIR) + "/paper-stiff-ball.yaml"));
  EXPECT_EQ(b.non_finite, 0u);
  EXPECT_LT(b.contact_max_x_error_m, 20e-6);
  EXPECT_LT(b.contact_max_f_sum_N, 0.1);
}

// paper.yaml integrates its plants once per 0.1 ms period (substeps: 1). That is converged for
// this plant: against 8 substeps (12.5 us) the positions differ by a few micrometres at most,
// and the steady grasp's mean force and its tracking are the same, for the rubber ball and for
// the stiff one. (Sample by sample the force estimates differ by up to 50 mN, as they do between
// 4 and 16 substeps: the encoder's quantisation noise through the observers, not the step.)
TEST(BilateralLoop, OneSubstepPerPeriodIsConvergedAtTenKilohertz) {
  for (const char* file : {"/paper.yaml", "/paper-stiff-ball.yaml"}) {
    sim::Scenario coarse = sim::LoadScenario(std::string(HAPNET_SCENARIO_DIR) + file);
    ASSERT_EQ(coarse.substeps, 1) << file;
    ASSERT_EQ(coarse.rate_hz, 1e4) << file;
    sim::Scenario fine = coarse;
    fine.substeps = 8;
    // Free motion, a grasp and the next free motion: 9 s.
    sim::LockstepSimulation a(coarse), b(fine);
    double max_dx_m = 0.0, max_track_a_m = 0.0, max_track_b_m = 0.0;
    AxisVector sum_f_a = AxisVector::Zero(coarse.axes()), sum_f_b = sum_f_a;
    int steady = 0;
    for (int k = 0; k < 90000; ++k) {
      a.Step();
      b.Step();
      max_dx_m =
          std::max(max_dx_m,
                   (a.slave_state().position_m - b.slave_state().position_m).cwiseAbs().maxCoeff());
      const sim::Phase& p = coarse.phases[a.phase_index()];
      if (p.label == "grasp" && a.sample_time_s() - p.start_s > p.transition_s + 1.0) {
        sum_f_a += a.slave_state().force_N;
        sum_f_b += b.slave_state().force_N;
        ++steady;
        max_track_a_m = std::max(
            max_track_a_m,
            (a.master_state().position_m - a.slave_state().position_m).cwiseAbs().maxCoeff());
        max_track_b_m = std::max(
            max_track_b_m,
            (b.master_state().position_m - b.slave_state().position_m).cwiseAbs().maxCoeff());
      }
    }
    ASSERT_GT(steady, 5000) << file;
    const double mean_df_N = (sum_f_a - sum_f_b).cwiseAbs().maxCoeff() / steady;
    const double mean_f_N = sum_f_b.cwiseAbs().maxCoeff() / steady;
    std::printf(
        "%s: 1 vs 8 substeps: max|dx_s| %.3f um, steady grasp mean f_s differs by %.3f mN "
        "(of %.3f N), max|x_m-x_s| %.3f / %.3f um\n",
        file, max_dx_m * 1e6, mean_df_N * 1e3, mean_f_N, max_track_a_m * 1e6, max_track_b_m * 1e6);
    EXPECT_LT(max_dx_m, 8e-6) << file;
    EXPECT_LT(mean_df_N, 1e-3 * mean_f_N) << file;
    EXPECT_LT(max_track_a_m, 1.5 * max_track_b_m + 0.05e-6) << file;
  }
}

// With 1 ms one-way delay each way the loop stays stable, bounded, and within the same tracking
// bounds as without delay (the delay acts as a drag on the common mode, docs/control.md).
TEST(BilateralLoop, StaysStableWithOneMillisecondOfDelay) {
  sim::LinkParameters link;
  link.delay_s = 1e-3;
  const Bounds b = Measure(sim::LoadScenario(kPaper), link);
  EXPECT_EQ(b.non_finite, 0u);
  EXPECT_LT(b.max_abs_position_m, 0.05);
  EXPECT_LT(b.free_max_x_error_m, 20e-6);
  EXPECT_LT(b.contact_max_x_error_m, 20e-6);
  EXPECT_LT(b.contact_max_f_sum_N, 0.1);
}

TEST(BilateralLoop, StaysStableWithJitterAndLoss) {
  sim::LinkParameters link;
  link.delay_s = 1e-3;
  link.jitter_s = 0.5e-3;
  link.loss_rate = 0.05;
  const Bounds b = Measure(sim::LoadScenario(kPaper), link);
  EXPECT_EQ(b.non_finite, 0u);
  EXPECT_LT(b.max_abs_position_m, 0.05);
  EXPECT_LT(b.free_max_x_error_m, 20e-6);
  EXPECT_LT(b.contact_max_f_sum_N, 0.1);
}

// RMS of x_m - x_s over all axes in steady grasp: more than 2 s into each "grasp" phase.
double SteadyGraspRms(const sim::Scenario& scenario, const sim::LinkParameters& link) {
  sim::LockstepSimulation s(scenario, link);
  const auto cycles = static_cast<std::uint64_t>(scenario.duration_s() * scenario.rate_hz);
  double sum = 0.0;
  std::uint64_t n = 0;
  for (std::uint64_t k = 0; k < cycles; ++k) {
    s.Step();
    const sim::Phase& p = scenario.phases[s.phase_index()];
    if (p.label != "grasp" || s.sample_time_s() - p.start_s <= 2.0) continue;
    sum += (s.master_state().position_m - s.slave_state().position_m).squaredNorm();
    n += static_cast<std::uint64_t>(scenario.axes());
  }
  return n ? std::sqrt(sum / static_cast<double>(n)) : std::nan("");
}

// Issue 13's goal, in the lockstep simulation: 10% loss each way leaves steady-grasp tracking
// as it is. The integral peer signals (docs/control.md, "Lost samples") add at most 1 nm RMS
// (a tenth of an encoder count) at 1 kHz and at 10 kHz; taken as received, the held samples'
// lost force and velocity changes add more than 5 nm.
TEST(BilateralLoop, TenPercentLossLeavesSteadyGraspTrackingAsItIs) {
  const std::string dir = std::string(HAPNET_SCENARIO_DIR) + "/../../tests/integration/config/";
  for (const char* file : {"grasp-short-1khz.yaml", "grasp-short.yaml"}) {
    for (PeerSignals signals : {PeerSignals::kIntegral, PeerSignals::kReceived}) {
      sim::Scenario scenario = sim::LoadScenario(dir + file);
      scenario.control.peer_signals = signals;
      sim::LinkParameters link = scenario.link;
      const double clean = SteadyGraspRms(scenario, link);
      link.loss_rate = 0.1;
      const double lossy = SteadyGraspRms(scenario, link);
      std::printf("measured: %s, %s: steady-grasp RMS x_m-x_s %.3f nm, %.3f nm at 10%% loss\n",
                  file, PeerSignalsName(signals), clean * 1e9, lossy * 1e9);
      EXPECT_LT(clean, 2e-9) << file;
      if (signals == PeerSignals::kIntegral) {
        EXPECT_LT(lossy, clean + 1e-9) << file;
      } else {
        EXPECT_GT(lossy, clean + 5e-9) << file << ": the test tells the two apart";
      }
    }
  }
}

TEST(BilateralLoop, AControlCycleDoesNotAllocate) {
  sim::LinkParameters link;
  link.delay_s = 2e-3;
  link.jitter_s = 1e-3;
  link.loss_rate = 0.1;
  sim::LockstepSimulation s(sim::LoadScenario(kPaper), link);
  for (int k = 0; k < 100; ++k) s.Step();
  const auto before = test::AllocationCount();
  for (int k = 0; k < 20000; ++k) s.Step();
  EXPECT_EQ(test::AllocationCount(), before);
}

// Time-domain passivity at 100 ms one-way (10 ms jitter, 20% loss) on the paper scenario: the
// coupling stays bounded, and the observer never sees the channel release more energy than
// entered it. Without compensation the same case is unstable, so this can fail.
TEST(DelayCompensation, PassivityKeepsTheCouplingStableAt100ms) {
  const sim::Scenario s = sim::LoadScenario(std::string(HAPNET_SCENARIO_DIR) + "/paper.yaml");
  auto run = [&](control::DelayCompensation m) {
    sim::Scenario x = s;
    x.control.delay_compensation = static_cast<std::uint8_t>(m);
    return sim::RunSweep(x, {0.1}, {0.2}, 10, 13.0, {0.01}).front();
  };
  const sim::SweepPoint tdpa = run(control::DelayCompensation::kTdpa);
  EXPECT_TRUE(tdpa.stable) << "max |x_m - x_s| " << tdpa.max_position_error_m;
  EXPECT_LT(tdpa.max_position_error_m, 5e-3);  // the drift the passivity method trades
  EXPECT_GE(tdpa.tdpa_min_margin_J, -1e-12);
  EXPECT_GT(tdpa.tdpa_dissipated_J, 0.0);  // the controller acted
  const sim::SweepPoint none = run(control::DelayCompensation::kNone);
  EXPECT_FALSE(none.stable);
}

// A long but steady link, 60 ms one-way, with the DEFAULT watchdog (peer_timeout_s 0.05 below
// the delay, max_delay_s 0.3): liveness goes by the gap between arrivals, so the pair couples
// in the pre-roll and stays coupled through 4 s of the paper scenario (tdpa keeps the delayed
// coupling stable) with no safe entry. Before max_delay_s every sample was too old: it never
// coupled.
TEST(Watchdog, ASixtyMillisecondLinkCouplesWithTheDefaultWatchdog) {
  sim::Scenario x = sim::LoadScenario(kPaper);
  ASSERT_DOUBLE_EQ(x.watchdog.peer_timeout_s, 0.05);
  ASSERT_DOUBLE_EQ(x.watchdog.max_delay_s, 0.3);
  x.control.delay_compensation = static_cast<std::uint8_t>(control::DelayCompensation::kTdpa);
  sim::LinkParameters link = x.link;
  link.delay_s = 0.060;
  link.jitter_s = 0.0;
  link.loss_rate = 0.0;
  sim::LockstepSimulation s(x, link);
  ASSERT_EQ(s.master_cycle().state(), CouplingState::kCoupled) << "pre-roll";
  ASSERT_EQ(s.slave_cycle().state(), CouplingState::kCoupled) << "pre-roll";
  const auto cycles = static_cast<int>(4.0 * x.rate_hz);
  double max_abs_position_m = 0.0;
  for (int k = 0; k < cycles; ++k) {
    s.Step();
    ASSERT_EQ(s.master_cycle().state(), CouplingState::kCoupled) << "cycle " << k;
    ASSERT_EQ(s.slave_cycle().state(), CouplingState::kCoupled) << "cycle " << k;
    max_abs_position_m =
        std::max(max_abs_position_m, s.slave_state().position_m.cwiseAbs().maxCoeff());
  }
  EXPECT_EQ(s.stats().safe_entries, 0u);
  EXPECT_EQ(s.stats().non_finite_cycles, 0u);
  EXPECT_LT(max_abs_position_m, 0.05);
  // The delay is there: a 120 ms round trip, samples older than the 50 ms timeout.
  EXPECT_GE(s.master_inbox().last_round_trip_ns(), 120'000'000);
  EXPECT_LT(s.master_inbox().last_round_trip_ns(), 122'000'000);
}

// Below the delay where the plain law holds (20 ms), the passivity controller is not needed and
// barely acts: the same tracking as without it.
TEST(DelayCompensation, PassivityLeavesAStableCouplingAloneAt20ms) {
  sim::Scenario s = sim::LoadScenario(std::string(HAPNET_SCENARIO_DIR) + "/paper.yaml");
  sim::Scenario x = s;
  x.control.delay_compensation = static_cast<std::uint8_t>(control::DelayCompensation::kTdpa);
  const sim::SweepPoint tdpa = sim::RunSweep(x, {0.02}, {0.0}, 10, 13.0).front();
  const sim::SweepPoint none = sim::RunSweep(s, {0.02}, {0.0}, 10, 13.0).front();
  ASSERT_TRUE(tdpa.stable && none.stable);
  EXPECT_NEAR(tdpa.rms_position_error_m, none.rms_position_error_m,
              0.05 * none.rms_position_error_m);
  EXPECT_LT(tdpa.tdpa_dissipated_J, 1e-6);
}

// The recorder writes on its own thread; a write error there (here: a full disk) must still
// reach the caller, as a RecordingError from Write() or Close(), never be lost.
TEST(LockstepRecorder, AWriteErrorOnTheWriterThreadReachesTheCaller) {
  const auto scenario = hapnet::sim::LoadScenario(std::string(HAPNET_SCENARIO_DIR) + "/paper.yaml");
  hapnet::sim::LockstepSimulation sim(scenario);
  bool thrown = false;
  try {
    hapnet::sim::LockstepRecorder recorder(scenario, scenario.link, scenario.rate_hz, "/dev/full");
    for (int k = 0; k < 20000; ++k) {
      sim.Step();
      recorder.Write(sim);
    }
    recorder.Close();
  } catch (const hapnet::record::RecordingError& e) {
    thrown = true;
    EXPECT_NE(std::string(e.what()).find("/dev/full"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(thrown);
}

// Transparency at 50 ms one-way (docs/control.md, "Transparency under delay"): with model
// mediation the coupling is stable in all four link cases (0 and 10 ms jitter, 0 and 20% loss),
// the slave tracks the master's delayed position within 50 um RMS, the master feels the
// slave's delayed force within 0.3 N RMS, and the paper's Section 5.2 findings hold. Passivity
// alone (tdpa) drifts a millimetre and loses the findings: this can fail.
TEST(DelayCompensation, ModelMediationTracksTheDelayedMasterAt50ms) {
  const sim::Scenario s = sim::LoadScenario(kPaper);
  auto run = [&](control::DelayCompensation m, std::vector<double> losses,
                 std::vector<double> jitters_s) {
    sim::Scenario x = s;
    x.control.delay_compensation = static_cast<std::uint8_t>(m);
    return sim::RunSweep(x, {0.05}, losses, 10, 0.0, jitters_s);
  };
  for (const sim::SweepPoint& p : run(control::DelayCompensation::kMmt, {0.0, 0.2}, {0.0, 0.01})) {
    SCOPED_TRACE(testing::Message() << "jitter " << p.jitter_s << " s, loss " << p.loss_rate);
    std::printf(
        "mmt 50 ms, jitter %.0f ms, loss %.0f%%: RMS x_m(t-T)-x_s %.1f um, "
        "f_m(t)+f_s(t-T) %.3f N, findings %d\n",
        p.jitter_s * 1e3, p.loss_rate * 100, p.rms_delayed_tracking_m * 1e6, p.rms_delayed_force_N,
        p.findings_hold() ? 1 : 0);
    EXPECT_TRUE(p.stable);
    EXPECT_DOUBLE_EQ(p.mean_mediation, 1.0);
    EXPECT_LT(p.rms_delayed_tracking_m, 50e-6);
    EXPECT_LT(p.rms_delayed_force_N, 0.3);
    EXPECT_TRUE(p.findings_hold());
  }
  const sim::SweepPoint tdpa = run(control::DelayCompensation::kTdpa, {0.0}, {0.0}).front();
  EXPECT_GT(tdpa.rms_delayed_tracking_m, 50e-6);
  EXPECT_GT(tdpa.rms_delayed_force_N, 0.3);
  EXPECT_FALSE(tdpa.findings_hold());
}

// 200 ms one-way with jitter and loss: stable, and no drift that grows with time: the RMS of
// x_m - x_s over the last 5 s of a 20 s manipulation is within 1.2 times that over its first
// 5 s, at the same point of the stroke. (The delayed tracking's own ratio is printed: a few
// 50-120 um excursions of the slave's servo under a 5 N grasp make its 5 s RMS vary by 1.1-1.9
// from window to window, with no growing bias.) Passivity alone drifts: this can fail.
TEST(DelayCompensation, ModelMediationStaysBoundedAt200ms) {
  sim::Scenario s =
      sim::LoadScenario(std::string(HAPNET_SCENARIO_DIR) + "/paper-long-manipulation.yaml");
  s.control.delay_compensation = static_cast<std::uint8_t>(control::DelayCompensation::kMmt);
  // The clean link and the worst one (the sweep covers all four; this keeps the suite short).
  std::vector<sim::SweepPoint> points = sim::RunSweep(s, {0.2}, {0.0}, 10, 0.0, {0.0});
  points.push_back(sim::RunSweep(s, {0.2}, {0.2}, 10, 0.0, {0.01}).front());
  for (const sim::SweepPoint& p : points) {
    SCOPED_TRACE(testing::Message() << "jitter " << p.jitter_s << " s, loss " << p.loss_rate);
    std::printf(
        "mmt 200 ms, jitter %.0f ms, loss %.0f%%: drift ratio %.3f (delayed tracking "
        "%.3f), RMS x_m(t-T)-x_s %.1f um\n",
        p.jitter_s * 1e3, p.loss_rate * 100, p.drift_ratio, p.delayed_drift_ratio,
        p.rms_delayed_tracking_m * 1e6);
    EXPECT_TRUE(p.stable);
    ASSERT_TRUE(std::isfinite(p.drift_ratio));
    EXPECT_LE(p.drift_ratio, 1.2);
  }
}

// Below the delay at which model mediation engages (25 ms), the cycle runs the paper's law
// unchanged: the same tracking as without compensation, to rounding.
TEST(DelayCompensation, ModelMediationLeavesShortDelaysToThePapersLaw) {
  sim::Scenario s = sim::LoadScenario(kPaper);
  sim::Scenario x = s;
  x.control.delay_compensation = static_cast<std::uint8_t>(control::DelayCompensation::kMmt);
  const sim::SweepPoint mmt = sim::RunSweep(x, {0.02}, {0.0}, 10, 13.0).front();
  const sim::SweepPoint none = sim::RunSweep(s, {0.02}, {0.0}, 10, 13.0).front();
  ASSERT_TRUE(mmt.stable && none.stable);
  EXPECT_DOUBLE_EQ(mmt.mean_mediation, 0.0);
  EXPECT_NEAR(mmt.rms_position_error_m, none.rms_position_error_m,
              1e-9 * none.rms_position_error_m);
  EXPECT_NEAR(mmt.rms_force_sum_N, none.rms_force_sum_N, 1e-9 * none.rms_force_sum_N);
}
