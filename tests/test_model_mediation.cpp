// Model-mediated teleoperation (control.delay_compensation: mmt): the slave's contact estimator
// and the master's passive rendering against known answers, and the hand-over between the
// paper's law and the model in the one bilateral cycle.
#include <gtest/gtest.h>

#include <cmath>
#include <deque>
#include <random>

#include "alloc_counter.hpp"
#include "hapnet/control/bilateral_cycle.hpp"
#include "hapnet/control/model_mediation.hpp"

using namespace hapnet;
using namespace hapnet::control;

namespace {

constexpr double kPeriod = 1e-4;

// A linear wall f = k (x - x0) for x > x0.
double Wall(double x, double k, double x0) { return x > x0 ? k * (x - x0) : 0.0; }

}  // namespace

TEST(ContactModel, ForceIsTheClippedLineThroughTheAnchor) {
  EXPECT_NEAR(ContactModelForce({0.02, 1.0, 500.0}, 0.022), 2.0, 1e-12);
  EXPECT_NEAR(ContactModelForce({0.02, 1.0, 500.0}, 0.019), 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(ContactModelForce({0.02, 1.0, 500.0}, 0.017), 0.0);  // off the surface
  EXPECT_DOUBLE_EQ(ContactModelForce({}, 0.05), 0.0);                   // free space
  EXPECT_DOUBLE_EQ(ContactModelForce({0.0, NAN, 1.0}, 0.0), 0.0);
}

TEST(ModelMediationConfig, RefusesParametersThatCannotWork) {
  ModelMediationConfig c;
  EXPECT_NO_THROW(ValidateModelMediationConfig(c));
  c.release_force_N = c.contact_force_N;
  EXPECT_THROW(ValidateModelMediationConfig(c), std::invalid_argument);
  c = ModelMediationConfig{};
  c.forgetting_s = 0.0;
  EXPECT_THROW(ValidateModelMediationConfig(c), std::invalid_argument);
  c = ModelMediationConfig{};
  c.handover_s = -1.0;
  try {
    ValidateModelMediationConfig(c);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mmt.handover_s"), std::string::npos) << e.what();
  }
}

// A finger pressing a linear wall (k = 800 N/m at x0 = 15 mm) to and fro: the estimate finds
// the stiffness and the force, and after the release the surface stays where the wall is.
TEST(ContactEstimator, FindsTheStiffnessAndSurfaceOfALinearWall) {
  ModelMediationConfig cfg;
  ContactEstimator e(cfg, kPeriod);
  const double k = 800.0, x0 = 0.015;
  for (int i = 0; i < 20000; ++i) {  // 2 s: 14 mm to 18 mm and back, at 0.5 Hz
    const double t = i * kPeriod;
    const double x = 0.016 - 0.002 * std::cos(M_PI * t);
    e.Update(x, Wall(x, k, x0));
    if (t > 0.5 && t < 1.5) {
      ASSERT_TRUE(e.in_contact()) << t;
      EXPECT_NEAR(e.model().stiffness_N_per_m, k, 0.01 * k) << t;
      EXPECT_NEAR(e.model().position_m, x, 1e-12);
      EXPECT_NEAR(e.model().force_N, Wall(x, k, x0), 1e-3) << t;
    }
  }
  EXPECT_FALSE(e.in_contact());
  // Released: the remembered surface is where the release threshold and the fit put it.
  EXPECT_DOUBLE_EQ(e.model().force_N, 0.0);
  EXPECT_NEAR(e.model().stiffness_N_per_m, k, 0.01 * k);
  EXPECT_NEAR(e.model().position_m, x0, 5e-6);
  EXPECT_NEAR(ContactModelForce(e.model(), 0.017), Wall(0.017, k, x0), 0.01);
}

TEST(ContactEstimator, ContactStartsAndEndsWithHysteresis) {
  ModelMediationConfig cfg;  // enter above 0.1 N, leave below 0.05 N
  ContactEstimator e(cfg, kPeriod);
  e.Update(0.01, 0.08);
  EXPECT_FALSE(e.in_contact());
  EXPECT_DOUBLE_EQ(e.model().force_N, 0.0);
  e.Update(0.01, 0.12);
  EXPECT_TRUE(e.in_contact());
  EXPECT_NEAR(e.model().force_N, 0.12, 1e-9);
  e.Update(0.01, 0.07);
  EXPECT_TRUE(e.in_contact());
  e.Update(0.01, 0.04);
  EXPECT_FALSE(e.in_contact());
}

// A still finger in a steady grasp with 0.03 N of force noise and one encoder count of position
// noise for 10 s: the covariance bound keeps the stiffness from wandering.
TEST(ContactEstimator, AStillFingerDoesNotWindUp) {
  ModelMediationConfig cfg;
  ContactEstimator e(cfg, kPeriod);
  const double k = 600.0, x0 = 0.015;
  for (int i = 0; i < 10000; ++i) {  // learn: press in by 2 mm over 1 s
    const double x = x0 - 1e-4 + 2.1e-3 * i / 10000.0;
    e.Update(x, Wall(x, k, x0));
  }
  ASSERT_NEAR(e.stiffness_N_per_m(), k, 0.02 * k);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.03);
  std::uniform_int_distribution<int> count(-1, 1);
  const double xs = x0 + 2e-3;
  for (int i = 0; i < 100000; ++i) {
    const double x = xs + 1e-8 * count(rng);
    e.Update(x, Wall(xs, k, x0) + noise(rng));
    ASSERT_TRUE(e.in_contact());
  }
  EXPECT_NEAR(e.stiffness_N_per_m(), k, 0.05 * k);
  EXPECT_NEAR(e.model().force_N, Wall(xs, k, x0), 0.02);
}

TEST(ContactEstimator, ForgetsASurfaceTheFingerPassesFreely) {
  ModelMediationConfig cfg;  // forget_distance_m 1 mm
  ContactEstimator e(cfg, kPeriod);
  for (int i = 0; i <= 10000; ++i) {
    const double x = 0.014 + 0.004 * std::sin(M_PI * i / 10000.0);  // in and out of the wall
    e.Update(x, Wall(x, 900.0, 0.015));
  }
  ASSERT_FALSE(e.in_contact());
  ASSERT_GT(e.model().stiffness_N_per_m, 0.0);  // remembered
  e.Update(0.0155, 0.0);                        // inside the remembered surface, no force
  EXPECT_GT(e.model().stiffness_N_per_m, 0.0);  // within forget_distance_m: kept
  e.Update(0.0165, 0.0);                        // beyond it: the object is gone
  EXPECT_DOUBLE_EQ(e.model().stiffness_N_per_m, 0.0);
  EXPECT_DOUBLE_EQ(ContactModelForce(e.model(), 0.02), 0.0);
}

TEST(ContactEstimator, NonFiniteInputForgetsTheModel) {
  ContactEstimator e(ModelMediationConfig{}, kPeriod);
  e.Update(0.01, 0.5);
  ASSERT_TRUE(e.in_contact());
  e.Update(NAN, 0.5);
  EXPECT_FALSE(e.in_contact());
  EXPECT_DOUBLE_EQ(e.model().force_N, 0.0);
}

// A fixed spring rendered through a press and a release (no damper, no initial storage): the
// force is the model's, the passivity controller never acts, and the account ends near zero
// (what went in came out).
TEST(ModelRenderer, RendersAFixedSpringUntouched) {
  ModelRenderer r(1, kPeriod, 0.0, 0.0);
  const ContactModel spring{0.015, 0.0, 500.0};
  AxisVector x(1), v(1);
  double prev = 0.014;
  for (int i = 0; i <= 20000; ++i) {
    x(0) = 0.014 + 0.003 * std::sin(M_PI * i / 20000.0);
    v(0) = (x(0) - prev) / kPeriod;
    prev = x(0);
    const AxisVector& f = r.Step(&spring, x, v);
    ASSERT_NEAR(f(0), Wall(x(0), 500.0, 0.015), 1e-12) << i;
    ASSERT_GE(r.energy_J(), 0.0);
  }
  EXPECT_DOUBLE_EQ(r.dissipated_J(), 0.0);
  // 0.5 k d^2 = 1 mJ went in; the rectangle rule keeps a little of it (less than 1%).
  EXPECT_LT(r.energy_J(), 1e-5);
}

namespace {

// Presses a 200 N/m spring 2 mm in and out; pressed, the model stiffens to 1000 N/m (an update
// that adds 1.6 mJ). Returns the operator's work in and the work the model gave back. [J]
std::pair<double, double> StiffenWhilePressed(ModelRenderer& r) {
  AxisVector x = AxisVector::Constant(1, 0.015), v(1);
  double work_in = 0.0, work_out = 0.0;
  ContactModel m{0.015, 0.0, 200.0};
  const int n = 10000;
  for (int i = 0; i <= 2 * n; ++i) {
    const double xi = 0.015 + 0.002 * std::sin(M_PI * i / (2.0 * n));
    v(0) = i == 0 ? 0.0 : (xi - x(0)) / kPeriod;
    x(0) = xi;
    if (i == n) m.stiffness_N_per_m = 1000.0;
    const double w = r.Step(&m, x, v)(0) * v(0) * kPeriod;
    (w > 0 ? work_in : work_out) += std::abs(w);
    EXPECT_GE(r.energy_J(), 0.0);
  }
  return {work_in, work_out};
}

}  // namespace

// A model update that stiffens the spring while it is pressed would give back more than the
// operator put in: the controller cuts the force so that the account never goes below zero,
// and what it removes is exactly the excess.
TEST(ModelRenderer, AStiffeningUpdateInjectsNoEnergy) {
  ModelRenderer r(1, kPeriod, 0.0, 0.0);
  const auto [work_in, work_out] = StiffenWhilePressed(r);
  EXPECT_LE(work_out, work_in + 1e-12);
  EXPECT_NEAR(work_in, 0.5 * 200.0 * 4e-6, 2e-5);                      // 0.4 mJ
  EXPECT_NEAR(r.dissipated_J(), 0.5 * (1000.0 - 200.0) * 4e-6, 5e-5);  // 1.6 mJ
}

// With an initial storage E_0 the models may give back at most E_0 more than they got: the
// same update then costs the controller only the part beyond E_0.
TEST(ModelRenderer, TheInitialStorageBoundsWhatUpdatesMayGiveBack) {
  ModelRenderer r(1, kPeriod, 0.0, 1e-3);
  const auto [work_in, work_out] = StiffenWhilePressed(r);
  EXPECT_LE(work_out, work_in + 1e-3 + 1e-12);
  EXPECT_NEAR(work_out, work_in + 1e-3, 5e-5);  // all of E_0 was used
  EXPECT_NEAR(r.dissipated_J(), 1.6e-3 - 1e-3, 5e-5);
}

// The damper rendered in contact dissipates the operator's motion into the account: a press
// at 10 mm/s into a spring and out again leaves b v^2 t in it.
TEST(ModelRenderer, TheDamperRefillsTheAccount) {
  const double b = 2.0, speed = 0.01;
  ModelRenderer r(1, kPeriod, b, 0.0);
  const ContactModel spring{0.015, 0.0, 500.0};
  AxisVector x = AxisVector::Constant(1, 0.0151), v(1);
  double in_contact_s = 0.0;
  for (int i = 0; i < 4000; ++i) {  // 0.2 s in, 0.2 s out
    v(0) = i < 2000 ? speed : -speed;
    x(0) += v(0) * kPeriod;
    const double f = r.Step(&spring, x, v)(0);
    EXPECT_NEAR(f, std::max(0.0, Wall(x(0), 500.0, 0.015) + b * v(0)), 1e-12);
    if (f > 0.0) in_contact_s += kPeriod;
  }
  EXPECT_NEAR(r.energy_J(), b * speed * speed * in_contact_s, 2e-6);
  EXPECT_DOUBLE_EQ(r.dissipated_J(), 0.0);
}

namespace {

PeerView View(const SideState& s, double age_s, double one_way_delay_s) {
  PeerView v;
  v.state = &s;
  v.age_s = age_s;
  v.since_arrival_s = 0.0;
  v.new_sample = true;
  v.one_way_delay_s = one_way_delay_s;
  return v;
}

// One axis per side on an ideal plant M x'' = Kt I - f: the master pushed by a spring hand
// towards 20-21 mm, the slave against a 600 N/m wall at 15 mm; samples cross a fixed delay.
struct Pair {
  static constexpr int kAxes = 2;
  explicit Pair(double period_s) : dt(period_s) {
    for (Side side : {Side::kMaster, Side::kSlave}) {
      CycleConfig c;
      c.side = side;
      c.axes = kAxes;
      c.control.period_s = period_s;
      c.control.delay_compensation = static_cast<std::uint8_t>(DelayCompensation::kMmt);
      c.watchdog.peer_timeout_s = 1.0;
      c.watchdog.ramp_in_s = 0.1;
      (side == Side::kMaster ? master : slave) = std::make_unique<BilateralCycle>(c);
    }
    x_m = v_m = x_s = v_s = AxisVector::Constant(kAxes, 0.0);
    x_m.setConstant(0.014);
    x_s.setConstant(0.014);
    master->Reset(x_m);
    slave->Reset(x_s);
  }
  // One cycle with the given one-way delay [cycles] and the delay the master measures [s].
  void Step(int delay_cycles, double measured_delay_s) {
    const double t = static_cast<double>(k++) * dt;
    to_slave.push_back(master->local());
    to_master.push_back(slave->local());
    while (static_cast<int>(to_slave.size()) > delay_cycles + 1) to_slave.pop_front();
    while (static_cast<int>(to_master.size()) > delay_cycles + 1) to_master.pop_front();
    seen_by_slave = to_slave.front();
    seen_by_master = to_master.front();
    const PeerView pm = View(seen_by_master, delay_cycles * dt, measured_delay_s);
    const PeerView ps = View(seen_by_slave, delay_cycles * dt, measured_delay_s);
    const AxisVector im = master->Step(t, x_m, false, pm).current_A;
    const AxisVector is = slave->Step(t, x_s, false, ps).current_A;
    step_A = std::max(step_A, (im - last_m).cwiseAbs().maxCoeff());
    last_m = im;
    const double mass = 0.5, kt = 33.0;
    for (int i = 0; i < kAxes; ++i) {
      // The hand squeezes and relaxes by 1 mm at 0.5 Hz: the hand-overs happen in motion.
      const double intent = 0.020 + 0.001 * i + 0.001 * std::sin(M_PI * t);
      const double hand = 300.0 * (intent - x_m(i)) - 4.0 * v_m(i);
      v_m(i) += dt * (kt * im(i) + hand) / mass;
      x_m(i) += dt * v_m(i);
      v_s(i) += dt * (kt * is(i) - Wall(x_s(i), 600.0, 0.015)) / mass;
      x_s(i) += dt * v_s(i);
    }
  }
  double dt;
  std::unique_ptr<BilateralCycle> master, slave;
  AxisVector x_m, v_m, x_s, v_s, last_m = AxisVector::Zero(kAxes);
  std::deque<SideState> to_slave, to_master;
  SideState seen_by_slave, seen_by_master;
  std::uint64_t k = 0;
  double step_A = 0.0;
};

}  // namespace

// The master engages the model once the measured delay passes engage_delay_s (25 ms), over
// handover_s (0.5 s) with a smoothstep, and hands back below 0.8 times it; the slave follows
// the master's weight. Neither hand-over steps the command more than the steady grasp does.
TEST(ModelMediation, HandsOverBetweenTheLawAndTheModelWithoutAJolt) {
  Pair p(1e-3);
  const int d = 10;                                 // 10 ms on the wire
  for (int i = 0; i < 3000; ++i) p.Step(d, 0.010);  // couple, close on the wall, settle
  ASSERT_EQ(p.master->state(), CouplingState::kCoupled);
  ASSERT_DOUBLE_EQ(p.master->mediation(), 0.0);
  ASSERT_GT(p.slave->local().force_N.minCoeff(), 0.5);  // grasping the wall
  p.step_A = 0.0;
  for (int i = 0; i < 500; ++i) p.Step(d, 0.010);
  const double steady_step_A = p.step_A;
  p.step_A = 0.0;
  for (int i = 1; i <= 250; ++i) p.Step(d, 0.030);  // the link slows: engage
  EXPECT_NEAR(p.master->mediation(), 0.5, 0.01);    // smoothstep(0.5) after half of 0.5 s
  for (int i = 0; i < 1250; ++i) p.Step(d, 0.030);
  EXPECT_DOUBLE_EQ(p.master->mediation(), 1.0);
  EXPECT_DOUBLE_EQ(p.slave->mediation(), 1.0);
  const double engage_step_A = p.step_A;
  p.step_A = 0.0;
  for (int i = 0; i < 1500; ++i) p.Step(d, 0.021);  // within the hysteresis: stays
  EXPECT_DOUBLE_EQ(p.master->mediation(), 1.0);
  for (int i = 0; i < 1500; ++i) p.Step(d, 0.015);  // below 0.8 x 25 ms: back to the law
  EXPECT_DOUBLE_EQ(p.master->mediation(), 0.0);
  EXPECT_DOUBLE_EQ(p.slave->mediation(), 0.0);
  const double release_step_A = p.step_A;
  std::printf("largest command step per cycle: steady %.2e A, engaging %.2e A, back %.2e A\n",
              steady_step_A, engage_step_A, release_step_A);
  // No jolt: no rougher than the steady squeeze (a newton in one cycle would be 30 mA).
  EXPECT_LT(engage_step_A, 1.5 * steady_step_A);
  EXPECT_LT(release_step_A, 1.5 * steady_step_A);
  EXPECT_EQ(p.master->state(), CouplingState::kCoupled);
  EXPECT_EQ(p.slave->state(), CouplingState::kCoupled);
  // Mediated, the slave still grasps the wall as the master's hand asks.
  EXPECT_GT(p.slave->local().force_N.minCoeff(), 0.5);
}

TEST(ModelMediation, AMediatedCycleDoesNotAllocate) {
  Pair p(1e-3);
  for (int i = 0; i < 2000; ++i) p.Step(60, 0.060);
  ASSERT_DOUBLE_EQ(p.master->mediation(), 1.0);
  const auto before = test::AllocationCount();
  const PeerView pm = View(p.seen_by_master, 0.06, 0.06);
  const PeerView ps = View(p.seen_by_slave, 0.06, 0.06);
  for (int i = 0; i < 1000; ++i) {
    p.master->Step(2.0 + i * 1e-3, p.x_m, false, pm);
    p.slave->Step(2.0 + i * 1e-3, p.x_s, false, ps);
  }
  EXPECT_EQ(test::AllocationCount(), before);
}
