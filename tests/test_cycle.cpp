// The one bilateral cycle (control::BilateralCycle) that nodes and the lockstep simulation run:
// waiting and holding, ramp-in without a jump, the safe state on a stale peer or a drive fault,
// non-finite commands, the current limit, and standalone runs that never couple.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "alloc_counter.hpp"
#include "hapnet/control/bilateral_cycle.hpp"
#include "hapnet/control/delay_compensation.hpp"

using namespace hapnet;
using namespace hapnet::control;

namespace {

constexpr int kAxes = 3;
constexpr double kPeriod = 1e-3;

CycleConfig Config() {
  CycleConfig c;
  c.side = Side::kMaster;
  c.axes = kAxes;
  c.control.period_s = kPeriod;
  c.watchdog.peer_timeout_s = 0.05;
  c.watchdog.ramp_in_s = 0.2;
  c.watchdog.safe_ramp_s = 0.02;
  return c;
}

SideState Peer(double position_m) {
  SideState s;
  s.position_m = AxisVector::Constant(kAxes, position_m);
  s.velocity_m_per_s = AxisVector::Zero(kAxes);
  s.force_N = AxisVector::Zero(kAxes);
  s.current_A = AxisVector::Zero(kAxes);
  s.force_impulse_N_s = AxisVector::Zero(kAxes);
  return s;
}

// A peer as its own cycle would publish it: positions through its pseudo-differentiator, a
// varying force (1.1-1.95 N times @p force_scale), and the force's impulse (SideController's
// rectangle rule).
class SyntheticPeer {
 public:
  explicit SyntheticPeer(double force_scale = 1.0)
      : differentiator_(ControlConfig{}.velocity_cutoff_rad_s, kPeriod), scale_(force_scale) {
    state_ = Peer(0.0);
    state_.force_impulse_N_s = AxisVector::Zero(kAxes);
    differentiator_.Reset(0.0);
  }
  // Advances one sender cycle; sample j (1, 2, ...) has a slow sinusoidal motion and force.
  const SideState& Next() {
    ++sequence_;
    const double t = static_cast<double>(sequence_) * kPeriod;
    const double x = 1e-3 * std::sin(2.0 * t) + 2e-4 * std::sin(37.0 * t);
    const double v = differentiator_.Update(x);
    const double f = scale_ * (1.5 + 0.4 * std::sin(23.0 * t) + 0.05 * std::sin(311.0 * t));
    for (int i = 0; i < kAxes; ++i) {
      state_.position_m(i) = x;
      state_.velocity_m_per_s(i) = v;
      state_.force_N(i) = f;
      state_.force_impulse_N_s(i) += kPeriod * f;
    }
    return state_;
  }
  const SideState& state() const { return state_; }
  std::uint64_t sequence() const { return sequence_; }

 private:
  PseudoDifferentiator differentiator_;
  double scale_;
  SideState state_;
  std::uint64_t sequence_ = 0;
};

// A view of a peer sample with no time on the way: it arrived @p age_s ago (since_arrival_s =
// age_s). No arguments: no peer yet.
PeerView Arrived(const SideState* state = nullptr, double age_s = 1e9, bool new_sample = false,
                 std::uint32_t epoch = 0, std::uint64_t sequence = 0) {
  PeerView v{state, age_s, new_sample, epoch, sequence};
  v.since_arrival_s = age_s;
  return v;
}

CycleConfig IntegralConfig(PeerSignals signals) {
  CycleConfig c = Config();
  c.control.peer_signals = signals;
  return c;
}

// Couples @p c (Reset at zero) with @p peer for 300 cycles, one sample per cycle; @p seen ends as
// the last sample. Returns the next cycle's index.
int CoupleInStep(BilateralCycle& c, SyntheticPeer& peer, SideState& seen) {
  const AxisVector here = AxisVector::Zero(kAxes);
  int k = 0;
  for (; k < 300; ++k) {
    seen = peer.Next();
    c.Step(k * kPeriod, here, false, Arrived(&seen, 0.001, true, 0, peer.sequence()));
  }
  return k;
}

}  // namespace

TEST(BilateralCycle, WaitsHoldingItsPositionUntilThePeerAppears) {
  BilateralCycle c(Config());
  const AxisVector home = AxisVector::Zero(kAxes);
  c.Reset(home);
  c.Step(0.0, home, false, Arrived());
  EXPECT_EQ(c.state(), CouplingState::kWaiting);
  // Pushed 1 mm off, the hold law pulls back (negative current on a positive error).
  const CycleResult& r = c.Step(kPeriod, AxisVector::Constant(kAxes, 1e-3), false, Arrived());
  EXPECT_EQ(c.state(), CouplingState::kWaiting);
  EXPECT_LT(r.current_A(0), 0.0);
  EXPECT_EQ(r.supervisor.bilateral_weight, 0.0);
}

TEST(BilateralCycle, RampsInWithoutAJumpDespiteAPositionOffset) {
  BilateralCycle c(Config());
  const AxisVector here = AxisVector::Zero(kAxes);
  c.Reset(here);
  const SideState peer = Peer(2e-3);  // 2 mm away: direct coupling would command ~10 N
  double max_step_N = 0.0;
  int k = 0;
  for (; k < 400; ++k) {
    const CycleResult& r = c.Step(k * kPeriod, here, false, Arrived(&peer, 0.001, true));
    if (k > 0) max_step_N = std::max(max_step_N, r.force_step_N);
    if (r.supervisor.became_coupled) break;
  }
  EXPECT_EQ(c.state(), CouplingState::kCoupled);
  EXPECT_NEAR(k * kPeriod, 0.2, 2 * kPeriod) << "coupled after ramp_in_s";
  EXPECT_LT(max_step_N, 0.5) << "the alignment offset fades with the ramp";
}

TEST(BilateralCycle, StalePeerGoesSafeInTheFirstLateCycleAndBlendsToTheHoldCommand) {
  CycleConfig cfg = Config();
  cfg.watchdog.ramp_in_s = 2 * kPeriod;
  BilateralCycle c(cfg);
  const AxisVector here = AxisVector::Zero(kAxes);
  c.Reset(here);
  const SideState peer = Peer(0.0);
  for (int k = 0; k < 10; ++k) c.Step(k * kPeriod, here, false, Arrived(&peer, 0.001, true));
  ASSERT_EQ(c.state(), CouplingState::kCoupled);
  const CycleResult& late = c.Step(10 * kPeriod, here, false, Arrived(&peer, 0.051, false));
  EXPECT_TRUE(late.supervisor.entered_safe);
  EXPECT_EQ(c.reason(), SafeReason::kPeerTimeout);
  EXPECT_TRUE(late.sample_status & kStatusSafe);
  // After safe_ramp_s the command is the hold law's alone: pushed off, it pulls back.
  CycleResult r;
  for (int k = 11; k < 40; ++k) {
    r = c.Step(k * kPeriod, AxisVector::Constant(kAxes, 1e-3), false, Arrived(&peer, 1.0, false));
  }
  EXPECT_DOUBLE_EQ(r.supervisor.safe_progress, 1.0);
  EXPECT_LT(r.current_A(0), 0.0);
}

TEST(BilateralCycle, DriveFaultCutsTheCurrentAtOnceAndLatches) {
  BilateralCycle c(Config());
  const AxisVector here = AxisVector::Zero(kAxes);
  c.Reset(here);
  const SideState peer = Peer(1e-3);
  for (int k = 0; k < 300; ++k) c.Step(k * kPeriod, here, false, Arrived(&peer, 0.001, true));
  const CycleResult& r = c.Step(0.3, here, true, Arrived(&peer, 0.001, true));
  EXPECT_EQ(c.reason(), SafeReason::kDriveFault);
  EXPECT_EQ(r.current_A.cwiseAbs().maxCoeff(), 0.0);
  EXPECT_TRUE(r.sample_status & kStatusDriveFault);
  for (int k = 301; k < 400; ++k) c.Step(k * kPeriod, here, false, Arrived(&peer, 0.001, true));
  EXPECT_EQ(c.state(), CouplingState::kSafe) << "latched until restart";
}

TEST(BilateralCycle, NonFiniteCommandGivesZeroCurrentAndLatchesSafe) {
  CycleConfig cfg = Config();
  cfg.watchdog.ramp_in_s = 2 * kPeriod;
  BilateralCycle c(cfg);
  const AxisVector here = AxisVector::Zero(kAxes);
  c.Reset(here);
  SideState peer = Peer(0.0);
  for (int k = 0; k < 5; ++k) c.Step(k * kPeriod, here, false, Arrived(&peer, 0.001, true));
  peer.force_N(1) = std::numeric_limits<double>::infinity();
  const CycleResult& r = c.Step(5 * kPeriod, here, false, Arrived(&peer, 0.001, true));
  EXPECT_TRUE(r.control_status & kNonFiniteCommand);
  EXPECT_EQ(r.current_A(1), 0.0);
  c.Step(6 * kPeriod, here, false, Arrived(&peer, 0.001, true));
  EXPECT_EQ(c.reason(), SafeReason::kNonFiniteCommand);
  EXPECT_EQ(c.result().current_A.cwiseAbs().maxCoeff(), 0.0);
}

TEST(BilateralCycle, LimitsTheCurrent) {
  CycleConfig cfg = Config();
  cfg.watchdog.ramp_in_s = 2 * kPeriod;
  cfg.control.current_limit_A = 0.5;
  BilateralCycle c(cfg);
  const AxisVector here = AxisVector::Zero(kAxes);
  c.Reset(here);
  const SideState far = Peer(0.05);  // a 5 cm error with the offset gone asks for far more
  CycleResult r;
  for (int k = 0; k < 5; ++k) r = c.Step(k * kPeriod, here, false, Arrived(&far, 0.001, true));
  // Without a ramp the alignment offset is gone at once: the law sees the full error.
  EXPECT_TRUE(r.control_status & kCurrentSaturated);
  EXPECT_LE(r.current_A.cwiseAbs().maxCoeff(), 0.5);
}

TEST(BilateralCycle, StandaloneNeverCouples) {
  CycleConfig cfg = Config();
  cfg.standalone = true;
  BilateralCycle c(cfg);
  const AxisVector here = AxisVector::Zero(kAxes);
  c.Reset(here);
  const SideState peer = Peer(0.0);
  for (int k = 0; k < 500; ++k) c.Step(k * kPeriod, here, false, Arrived(&peer, 0.001, true));
  EXPECT_EQ(c.state(), CouplingState::kWaiting);
}

TEST(BilateralCycle, AStepDoesNotAllocate) {
  BilateralCycle c(Config());
  const AxisVector here = AxisVector::Zero(kAxes);
  c.Reset(here);
  const SideState peer = Peer(1e-3);
  c.Step(0.0, here, false, Arrived(&peer, 0.001, true));
  const auto before = test::AllocationCount();
  for (int k = 1; k < 2000; ++k) c.Step(k * kPeriod, here, false, Arrived(&peer, 0.001, true));
  EXPECT_EQ(test::AllocationCount(), before);
}

TEST(BilateralCycle, RefusesAnInstantRampIn) {
  CycleConfig cfg = Config();
  cfg.watchdog.ramp_in_s = 0.0;
  EXPECT_THROW(BilateralCycle c(cfg), std::invalid_argument);
}

// A travel window: the cycle that reads an axis outside is already safe (reason, axis, value),
// latched, and commands the hold towards the window's edge at once, without the safe ramp.
TEST(BilateralCycle, LeavingTheTravelWindowIsSafeInThatCycleAndHoldsAtTheEdge) {
  CycleConfig k = Config();
  k.limits.travel_min_m = AxisVector::Constant(kAxes, -0.002);
  k.limits.travel_max_m = AxisVector::Constant(kAxes, 0.002);
  BilateralCycle c(k);
  AxisVector x = AxisVector::Zero(kAxes);
  c.Reset(x);
  const SideState peer = Peer(0.0);
  double t = 0.0;
  for (int n = 0; n < 300; ++n, t += kPeriod) c.Step(t, x, false, Arrived(&peer, 0.001, true));
  ASSERT_EQ(c.state(), CouplingState::kCoupled);
  x(1) = 0.0021;  // axis 2 is pushed 0.1 mm past the window
  const CycleResult& r = c.Step(t, x, false, Arrived(&peer, 0.001, true));
  EXPECT_TRUE(r.supervisor.entered_safe);
  EXPECT_EQ(r.supervisor.reason, SafeReason::kTravelLimit);
  EXPECT_EQ(r.limit_axis, 2);
  EXPECT_DOUBLE_EQ(r.limit_value, 0.0021);
  EXPECT_LT(r.current_A(1), -0.5);  // pulled back hard, in this very cycle (hold kp 1e4)
  // Latched: back inside, with a fresh peer, it stays safe.
  x(1) = 0.0;
  for (int n = 0; n < 200; ++n) {
    t += kPeriod;
    c.Step(t, x, false, Arrived(&peer, 0.001, true));
  }
  EXPECT_EQ(c.state(), CouplingState::kSafe);
  EXPECT_EQ(c.reason(), SafeReason::kTravelLimit);
}

TEST(BilateralCycle, MovingFasterThanTheVelocityLimitIsSafeInThatCycle) {
  CycleConfig k = Config();
  k.limits.velocity_max_m_per_s = AxisVector::Constant(kAxes, 0.2);
  BilateralCycle c(k);
  AxisVector x = AxisVector::Zero(kAxes);
  c.Reset(x);
  double t = 0.0;
  int tripped = -1;
  for (int n = 0; n < 200 && tripped < 0; ++n, t += kPeriod) {
    x(0) = 0.3 * t;  // 0.3 m/s on axis 1
    if (c.Step(t, x, false, Arrived()).supervisor.entered_safe) tripped = n;
  }
  EXPECT_EQ(c.reason(), SafeReason::kVelocityLimit);
  EXPECT_EQ(c.result().limit_axis, 1);
  EXPECT_GT(c.result().limit_value, 0.2);
  // The velocity estimate (pseudo-differentiation at 20 000 rad/s) passes 0.2 m/s within a few
  // cycles of the motion starting.
  EXPECT_GE(tripped, 1);
  EXPECT_LE(tripped, 3);
}

TEST(BilateralCycle, RefusesLimitsThatCannotHold) {
  CycleConfig k = Config();
  k.limits.travel_min_m = AxisVector::Constant(kAxes, 0.002);
  k.limits.travel_max_m = AxisVector::Constant(kAxes, 0.001);
  EXPECT_THROW(BilateralCycle{k}, std::invalid_argument);
  k = Config();
  k.limits.velocity_max_m_per_s = AxisVector::Constant(kAxes - 1, 1.0);
  EXPECT_THROW(BilateralCycle{k}, std::invalid_argument);
}

// The passivity controller against known answers: it lets out exactly the energy the peer put
// in, and dissipates the rest with a damper in series.
TEST(PassivityController, ReleasesNoMoreThanThePeerPutIn) {
  PassivityController pc(1, 1e-3);
  pc.Reset(AxisVector::Zero(1));
  const AxisVector v = AxisVector::Constant(1, 0.1);  // 0.1 m/s
  const AxisVector f = AxisVector::Constant(1, 2.0);  // 2 N along the motion: 0.2 mJ per period
  // No energy from the peer: nothing may leave, the force is damped to zero work.
  AxisVector out = pc.Step(f, v, AxisVector::Zero(1));
  EXPECT_NEAR(out(0) * v(0), 0.0, 1e-12);
  EXPECT_NEAR(pc.dissipated_J(), 2.0 * 0.1 * 1e-3, 1e-12);
  // The peer has put in 0.5 mJ: two full periods (0.4 mJ), then 0.1 mJ of the third.
  const AxisVector peer = AxisVector::Constant(1, 5e-4);
  EXPECT_DOUBLE_EQ(pc.Step(f, v, peer)(0), 2.0);
  EXPECT_DOUBLE_EQ(pc.Step(f, v, peer)(0), 2.0);
  out = pc.Step(f, v, peer);
  EXPECT_NEAR(out(0) * v(0) * 1e-3, 1e-4, 1e-12);
  EXPECT_NEAR(out(0), 1.0, 1e-9);  // 2 N - alpha v with alpha = (0.2 - 0.1) mJ / (v^2 dt)
  EXPECT_NEAR(pc.energy_out_J()(0), 5e-4, 1e-12);
  EXPECT_GE(pc.margin_J()(0), -1e-15);
  // Pushed back by the device (force against the motion), the port takes energy in.
  pc.Step(AxisVector::Constant(1, -3.0), v, peer);
  EXPECT_NEAR(pc.energy_in_J()(0), 3.0 * 0.1 * 1e-3, 1e-12);
}

TEST(PassivityController, APeerThatRestartedCountsFromZero) {
  PassivityController pc(1, 1e-3);
  pc.Reset(AxisVector::Constant(1, 10.0));  // the peer had put in 10 J before
  const AxisVector v = AxisVector::Constant(1, 0.1), f = AxisVector::Constant(1, 2.0);
  // It restarts: its counter reads 1 mJ. That is what it has put in since.
  pc.Step(f, v, AxisVector::Constant(1, 1e-3));
  EXPECT_NEAR(pc.energy_out_J()(0), 2e-4, 1e-12);
  EXPECT_NEAR(pc.margin_J()(0), 1e-3 - 2e-4, 1e-12);
}

// PeerSignals (docs/control.md, "Lost samples"): with one new sample per cycle the integral
// signals are the received ones, so the command is the same.
TEST(PeerSignals, WithOneSamplePerCycleTheIntegralSignalsAreTheReceivedOnes) {
  BilateralCycle integral(IntegralConfig(PeerSignals::kIntegral));
  BilateralCycle received(IntegralConfig(PeerSignals::kReceived));
  const AxisVector here = AxisVector::Constant(kAxes, 1e-4);
  integral.Reset(here);
  received.Reset(here);
  SyntheticPeer peer;
  double max_velocity_diff = 0.0, max_force_diff = 0.0, max_current_diff = 0.0;
  for (int k = 0; k < 600; ++k) {
    const SideState& p = peer.Next();
    const PeerView view = Arrived(&p, 0.001, true, 0, peer.sequence());
    const AxisVector a = integral.Step(k * kPeriod, here, false, view).current_A;
    const AxisVector& b = received.Step(k * kPeriod, here, false, view).current_A;
    max_current_diff = std::max(max_current_diff, (a - b).cwiseAbs().maxCoeff());
    max_velocity_diff =
        std::max(max_velocity_diff,
                 (integral.peer_velocity_used() - p.velocity_m_per_s).cwiseAbs().maxCoeff());
    max_force_diff =
        std::max(max_force_diff, (integral.peer_force_used() - p.force_N).cwiseAbs().maxCoeff());
  }
  EXPECT_EQ(integral.state(), CouplingState::kCoupled);
  EXPECT_EQ(max_velocity_diff, 0.0) << "the same differentiator on the same positions";
  EXPECT_LT(max_force_diff, 1e-9) << "the impulse's difference, to rounding";
  EXPECT_LT(max_current_diff, 1e-10);
}

// A lost sample is held for a cycle; the next brings back the force impulse and the position
// change the held cycle missed. Over the run, the force impulse and the velocity integral the
// law used match the peer's to rounding; taken as received, each loss costs its force change.
TEST(PeerSignals, LostSamplesKeepTheForceImpulseAndThePositionChange) {
  BilateralCycle integral(IntegralConfig(PeerSignals::kIntegral));
  BilateralCycle received(IntegralConfig(PeerSignals::kReceived));
  const AxisVector here = AxisVector::Zero(kAxes);
  integral.Reset(here);
  received.Reset(here);
  SyntheticPeer peer;
  SideState seen;
  double impulse_integral = 0.0, impulse_received = 0.0, displacement = 0.0;
  double start_impulse = 0.0, start_position = 0.0, max_force_N = 0.0;
  int lost = 0;
  const int start = 300, cycles = 1300;  // coupled from cycle 200 (ramp_in_s 0.2 s)
  for (int k = 0; k < cycles; ++k) {
    const SideState& p = peer.Next();
    // Samples 7, 17, 27, ... are lost, and 50, 51 (two in a row).
    const bool lose = k > start && (k % 10 == 7 || k % 100 == 50 || k % 100 == 51);
    if (!lose) seen = p;
    const PeerView view = Arrived(&seen, 0.001, !lose, 0, lose ? 0 : peer.sequence());
    integral.Step(k * kPeriod, here, false, view);
    received.Step(k * kPeriod, here, false, view);
    if (k == start) {
      start_impulse = p.force_impulse_N_s(0);
      start_position = p.position_m(0);
    }
    if (k > start) {
      lost += lose;
      impulse_integral += kPeriod * integral.peer_force_used()(0);
      impulse_received += kPeriod * seen.force_N(0);
      displacement += kPeriod * integral.peer_velocity_used()(0);
      max_force_N = std::max(max_force_N, std::abs(integral.peer_force_used()(0)));
    }
  }
  ASSERT_EQ(integral.state(), CouplingState::kCoupled);
  ASSERT_EQ(lost, 120);
  // The last sample arrived (k = 1299): both integrals are complete.
  const double peer_impulse = peer.state().force_impulse_N_s(0) - start_impulse;
  EXPECT_NEAR(impulse_integral, peer_impulse, 1e-12);
  EXPECT_GT(std::abs(impulse_received - peer_impulse), 1e-5) << "the held forces' error";
  // The differentiator's output integrates to the position change, less its lag (a few cut-off
  // periods of the last velocity): within 1 nm.
  EXPECT_NEAR(displacement, peer.state().position_m(0) - start_position, 1e-9);
  EXPECT_LT(max_force_N, 2.0 + 0.1) << "no pulse: the force stays near the peer's 1.1-1.95 N";
}

// Two samples in one cycle and none in the next: the delivery's timing shifted, nothing was
// lost. The newer sample is taken as it is (no doubled force), and so is a late one. Forces of
// 11-20 mN: the late sample's wrong correction (minus the last force) would pass the impulse's
// plausibility bound, so only the sequence check keeps it out.
TEST(PeerSignals, ATimingShiftIsNotALoss) {
  BilateralCycle c(IntegralConfig(PeerSignals::kIntegral));
  const AxisVector here = AxisVector::Zero(kAxes);
  c.Reset(here);
  SyntheticPeer peer(0.01);
  SideState seen;
  int k = CoupleInStep(c, peer, seen);
  peer.Next();
  seen = peer.Next();  // two at once: sequence + 2 with no cycle held
  c.Step(k++ * kPeriod, here, false, Arrived(&seen, 0.001, true, 0, peer.sequence()));
  EXPECT_EQ(c.peer_force_used()(0), seen.force_N(0));
  EXPECT_EQ(c.peer_velocity_used()(0), seen.velocity_m_per_s(0));
  c.Step(k++ * kPeriod, here, false, Arrived(&seen, 0.001, false, 0, peer.sequence()));
  seen = peer.Next();  // late: sequence + 1 after a held cycle
  c.Step(k++ * kPeriod, here, false, Arrived(&seen, 0.001, true, 0, peer.sequence()));
  EXPECT_EQ(c.peer_force_used()(0), seen.force_N(0));
  EXPECT_EQ(c.peer_velocity_used()(0), seen.velocity_m_per_s(0));
}

// A gap of kMaxIntegralGapCycles held cycles is brought back; one cycle more is taken as it is.
TEST(PeerSignals, AGapOfAtMostTheLimitIsBroughtBack) {
  for (const int held : {kMaxIntegralGapCycles, kMaxIntegralGapCycles + 1}) {
    SCOPED_TRACE(held);
    BilateralCycle c(IntegralConfig(PeerSignals::kIntegral));
    const AxisVector here = AxisVector::Zero(kAxes);
    c.Reset(here);
    SyntheticPeer peer;
    SideState seen;
    int k = CoupleInStep(c, peer, seen);
    double missed = 0.0;  // the held forces' error, which the next sample brings back
    const std::uint64_t held_sequence = peer.sequence();
    for (int h = 0; h < held; ++h, ++k) {
      missed += peer.Next().force_N(0) - seen.force_N(0);
      c.Step(k * kPeriod, here, false, Arrived(&seen, 0.001, false, 0, held_sequence));
    }
    seen = peer.Next();
    c.Step(k * kPeriod, here, false, Arrived(&seen, 0.001, true, 0, peer.sequence()));
    if (held <= kMaxIntegralGapCycles) {
      EXPECT_NEAR(c.peer_force_used()(0), seen.force_N(0) + missed, 1e-9);
      EXPECT_GT(std::abs(missed), 1e-3) << "a test that tells the two apart";
    } else {
      EXPECT_EQ(c.peer_force_used()(0), seen.force_N(0));
    }
  }
}

// A sample held for longer than the limit (10 ms of jitter holds most cycles' samples, a stall
// holds them for 100 ms): the law keeps the held sample's velocity and force, as received,
// through every held cycle. Before, the prediction stopped growing at the limit and the
// differentiator took the peer's velocity to zero (the force error under 10 ms of jitter rose
// from 0.16 to 0.41 N RMS in the paper scenario).
TEST(PeerSignals, ASampleHeldPastTheLimitKeepsItsVelocityAndForce) {
  BilateralCycle c(IntegralConfig(PeerSignals::kIntegral));
  const AxisVector here = AxisVector::Zero(kAxes);
  c.Reset(here);
  SyntheticPeer peer;
  SideState seen;
  int k = CoupleInStep(c, peer, seen);
  ASSERT_GT(std::abs(seen.velocity_m_per_s(0)), 1e-4) << "a test that tells the two apart";
  const std::uint64_t held_sequence = peer.sequence();
  double worst_velocity = 0.0, worst_force = 0.0;
  for (int h = 0; h < 10 * kMaxIntegralGapCycles; ++h, ++k) {
    c.Step(k * kPeriod, here, false, Arrived(&seen, 0.001, false, 0, held_sequence));
    worst_velocity =
        std::max(worst_velocity, std::abs(c.peer_velocity_used()(0) - seen.velocity_m_per_s(0)));
    worst_force = std::max(worst_force, std::abs(c.peer_force_used()(0) - seen.force_N(0)));
  }
  EXPECT_LT(worst_velocity, 1e-9 + 1e-6 * std::abs(seen.velocity_m_per_s(0)));
  EXPECT_EQ(worst_force, 0.0);
}

// A gap longer than kMaxIntegralGapCycles, a peer that sends no impulse (an empty vector, or
// zeros), and one whose impulse jumps: each new sample is taken as it is. Forces of 55-98 mN,
// within the plausibility bound of a gap: a peer without an impulse must never get its force
// zeroed or inverted after a loss.
TEST(PeerSignals, ALongGapOrAnImpulseThatDoesNotMatchIsTakenAsReceived) {
  for (const char* kind : {"long gap", "no impulse", "zero impulse", "impulse jump"}) {
    SCOPED_TRACE(kind);
    BilateralCycle c(IntegralConfig(PeerSignals::kIntegral));
    const AxisVector here = AxisVector::Zero(kAxes);
    c.Reset(here);
    SyntheticPeer peer(0.05);
    SideState seen;
    const std::string what = kind;
    for (int k = 0; k < 400; ++k) {
      const SideState& p = peer.Next();
      const bool long_gap = what == "long gap" && k >= 300 && k < 301 + kMaxIntegralGapCycles;
      // The others lose every 5th sample.
      const bool held = long_gap || (what != "long gap" && k > 210 && k % 5 == 0);
      if (!held) seen = p;
      if (what == "no impulse") seen.force_impulse_N_s.resize(0);
      if (what == "zero impulse") seen.force_impulse_N_s.setZero();
      if (what == "impulse jump" && k == 352) seen.force_impulse_N_s(0) += 1.0;  // 1000 N for 1 ms
      c.Step(k * kPeriod, here, false, Arrived(&seen, 0.001, !held, 0, peer.sequence()));
      const bool check = what == "long gap"       ? k == 301 + kMaxIntegralGapCycles
                         : what == "impulse jump" ? k == 352 || k == 353
                                                  : k > 210 && !held;
      if (check) {
        ASSERT_EQ(c.peer_force_used()(0), seen.force_N(0)) << "cycle " << k;
        ASSERT_EQ(c.peer_velocity_used()(0), seen.velocity_m_per_s(0)) << "cycle " << k;
      }
    }
  }
}
