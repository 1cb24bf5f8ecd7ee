// Pseudo-differentiation, DOB and RFOB against the plant simulator: time constants and accuracy.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "hapnet/control/observers.hpp"
#include "hapnet/control/side_controller.hpp"
#include "hapnet/sim/plant.hpp"

using namespace hapnet;
using namespace hapnet::control;

namespace {

constexpr double kPeriod = 1e-4;  // Table 1

sim::MotorParameters ExactMotor() {
  sim::MotorParameters m;
  m.mass_kg = 0.5;
  m.force_constant_N_per_A = 33.0;
  m.coulomb_friction_N = 0.0;
  m.viscous_friction_N_s_per_m = 0.0;
  m.encoder_resolution_m = 0.0;
  return m;
}

}  // namespace

TEST(LowPass, AlphaIsTheMatchedPole) {
  EXPECT_NEAR(LowPassAlpha(600.0, 1e-4), 1.0 - std::exp(-0.06), 1e-15);
  FirstOrderLowPass f(1000.0, 1e-3);
  f.Reset(0.0);
  f.Update(1.0);  // one period of a unit step: 1 - e^-1
  EXPECT_NEAR(f.value(), 1.0 - std::exp(-1.0), 1e-15);
}

TEST(PseudoDifferentiator, ConvergesToTheSlopeOfARamp) {
  PseudoDifferentiator d(20000.0, kPeriod);
  d.Reset(0.0);
  double v = 0;
  for (int k = 1; k <= 100; ++k) v = d.Update(0.05 * k * kPeriod);  // 0.05 m/s
  EXPECT_NEAR(v, 0.05, 1e-9);
}

TEST(PseudoDifferentiator, ContinuesAnotherFromItsLastPositionAndVelocity) {
  PseudoDifferentiator original(20000.0, 1e-4), copy(20000.0, 1e-4);
  original.Reset(0.0);
  double x = 0.0;
  for (int k = 1; k <= 50; ++k) original.Update(x = 1e-3 * std::sin(0.01 * k));
  copy.Reset(x, original.velocity_m_per_s());
  for (int k = 51; k <= 200; ++k) {
    x = 1e-3 * std::sin(0.01 * k);
    EXPECT_EQ(copy.Update(x), original.Update(x)) << "cycle " << k;
  }
}

// A motor under pure acceleration control (reference 0) takes a step disturbance. The DOB
// estimate must follow the step as a first-order lag of time constant 1/g_dis, so the
// acceleration error decays with that time constant.
TEST(DisturbanceObserver, RejectsAStepDisturbanceWithTimeConstantOneOverGdis) {
  ControlConfig c;
  c.period_s = kPeriod;
  const double g_dis = c.dob_cutoff_rad_s;
  SideController ctrl(Side::kMaster, 1, c);
  sim::ForcedMotorPlant plant(1, ExactMotor(), 10);
  AxisVector x(1), current(1), disturbance(1);
  ctrl.Reset(AxisVector::Zero(1));
  disturbance << 2.0;  // N, from t = 0
  plant.SetExternalForce(disturbance);
  // A peer frozen at this side's own state, with the bilateral gains off: x''_ref = 0.
  c.gains = {0.0, 0.0, 0.0};
  SideController accel(Side::kMaster, 1, c);
  accel.Reset(AxisVector::Zero(1));
  double t63 = -1.0;
  double estimate_at_5tau = 0.0;
  for (int k = 0; k < 200; ++k) {
    plant.Measure(x);
    const SideState& s = accel.Observe(x);
    const double t = k * kPeriod;
    if (t63 < 0 && accel.disturbance_N()(0) >= (1.0 - std::exp(-1.0)) * 2.0) t63 = t;
    if (std::abs(t - 5.0 / g_dis) < kPeriod / 2) estimate_at_5tau = accel.disturbance_N()(0);
    accel.Command(s, 0.0, current);
    plant.Step(current, t, kPeriod);
  }
  ASSERT_GT(t63, 0.0);
  // One period of measurement delay is inherent in a sampled observer.
  EXPECT_NEAR(t63, 1.0 / g_dis + kPeriod, 0.05 / g_dis) << "time to 63% of the step";
  EXPECT_NEAR(estimate_at_5tau, 2.0 * (1.0 - std::exp(-5.0)), 0.02 * 2.0);
}

// A motor held still by a PD position loop takes a known external force; the RFOB estimate must
// be within 2% of it 5/g_env after the step.
TEST(ReactionForceObserver, EstimatesAKnownForceWithin2PercentAfter5OverGenv) {
  ControlConfig c;
  c.period_s = kPeriod;
  SideController ctrl(Side::kSlave, 1, c);
  sim::ForcedMotorPlant plant(1, ExactMotor(), 10);
  ctrl.Reset(AxisVector::Zero(1));
  // The peer: a master held at 0 and at rest, pushing nothing.
  SideState peer;
  peer.position_m = AxisVector::Zero(1);
  peer.velocity_m_per_s = AxisVector::Zero(1);
  peer.force_N = AxisVector::Zero(1);
  AxisVector x(1), current(1), f(1);
  const double step_time = 0.05;
  const double g_env = c.rfob_cutoff_rad_s;
  double estimate = 0.0;
  for (int k = 0; k * kPeriod <= step_time + 5.0 / g_env + 1e-9; ++k) {
    const double t = k * kPeriod;
    f << (t >= step_time ? 3.0 : 0.0);
    plant.SetExternalForce(f);
    plant.Measure(x);
    estimate = ctrl.Observe(x).force_N(0);
    ctrl.Command(peer, 1.0, current);
    plant.Step(current, t, kPeriod);
  }
  EXPECT_NEAR(estimate, 3.0, 0.02 * 3.0);
}

TEST(ReactionForceObserver, RemovesTheIdentifiedFriction) {
  ObserverParameters p;
  p.period_s = kPeriod;
  FrictionModel friction{0.3, 2.0, 1e-3};
  ReactionForceObserver rfob(p, friction);
  rfob.Reset(0.1);
  // Constant velocity, the current exactly balances friction: no external force.
  const double current = friction.Force(0.1) / p.nominal_force_constant_N_per_A;
  for (int k = 0; k < 2000; ++k) rfob.Update(current, 0.1);
  EXPECT_NEAR(rfob.estimate_N(), 0.0, 1e-9);
}

// The friction models' smooth sign is tanh by one exp: within 2e-16 of std::tanh everywhere,
// odd, and exactly +-1 where std::tanh is.
TEST(SmoothSign, IsTanhWithinTwoUlpsOfOne) {
  double worst = 0.0;
  for (double x = -25.0; x <= 25.0; x += 1e-4) {
    worst = std::max(worst, std::fabs(SmoothSign(x) - std::tanh(x)));
    EXPECT_EQ(SmoothSign(-x), -SmoothSign(x)) << x;
  }
  for (double x : {1e-300, 1e-12, 1e-6, 0.3, 19.0, 19.5, 20.0, 21.0, 1e300}) {
    worst = std::max(worst, std::fabs(SmoothSign(x) - std::tanh(x)));
    if (std::tanh(x) == 1.0) {
      EXPECT_EQ(SmoothSign(x), 1.0) << x;
    }
  }
  EXPECT_EQ(SmoothSign(0.0), 0.0);
  EXPECT_LE(worst, 2.3e-16);
}

TEST(LimitCurrent, SaturatesAndZeroesNonFinite) {
  std::uint32_t status = 0;
  EXPECT_EQ(LimitCurrent(2.0, 5.0, status), 2.0);
  EXPECT_EQ(status, kControlOk);
  EXPECT_EQ(LimitCurrent(-7.0, 5.0, status), -5.0);
  EXPECT_EQ(status, kCurrentSaturated);
  status = 0;
  EXPECT_EQ(LimitCurrent(NAN, 5.0, status), 0.0);
  EXPECT_EQ(LimitCurrent(INFINITY, 5.0, status), 0.0);
  EXPECT_EQ(status, kNonFiniteCommand);
}

TEST(SideController, ANonFinitePeerSampleGivesZeroCurrentAndAFlag) {
  ControlConfig c;
  SideController ctrl(Side::kSlave, 2, c);
  ctrl.Reset(AxisVector::Zero(2));
  AxisVector x = AxisVector::Zero(2), current;
  const SideState local = ctrl.Observe(x);
  SideState peer = local;
  peer.position_m(1) = NAN;
  const std::uint32_t status = ctrl.Command(peer, 1.0, current);
  EXPECT_TRUE(status & kNonFiniteCommand);
  EXPECT_EQ(current(1), 0.0);
  EXPECT_TRUE(std::isfinite(current(0)));
}

TEST(SideController, RefusesBadParameters) {
  ControlConfig c;
  c.current_limit_A = 0.0;
  EXPECT_THROW(SideController(Side::kMaster, 5, c), std::invalid_argument);
  c = ControlConfig{};
  EXPECT_THROW(SideController(Side::kMaster, 0, c), std::invalid_argument);
  EXPECT_THROW(SideController(Side::kMaster, 17, c), std::invalid_argument);
}
