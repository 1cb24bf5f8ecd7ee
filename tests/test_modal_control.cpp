// Control in the modal space (control.modal_space): with every mode at the per-axis gains the
// modal law equals the per-axis law to rounding, over several layouts, N up to 16, both sides
// and any coupling weight; the roles and scales against hand-computed answers on a uniform
// layout; the refusals of unstable or meaningless settings; no allocation in the cycle; the
// pooled passivity account.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "hapnet/control/bilateral_cycle.hpp"
#include "hapnet/control/modal_control.hpp"
#include "hapnet/control/side_controller.hpp"
#include "hapnet/modal/dfs.hpp"

using namespace hapnet;
using namespace hapnet::control;

namespace {

std::vector<double> Uniform(int n, double offset_rad = 0.0) {
  std::vector<double> a;
  for (int k = 0; k < n; ++k) a.push_back(offset_rad + 2.0 * M_PI * k / n);
  return a;
}

std::vector<double> Degrees(std::initializer_list<double> deg) {
  std::vector<double> a;
  for (const double d : deg) a.push_back(d * M_PI / 180.0);
  return a;
}

SideState RandomState(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> x(-5e-3, 5e-3), v(-0.05, 0.05), f(-3.0, 3.0);
  SideState s;
  s.position_m.resize(n);
  s.velocity_m_per_s.resize(n);
  s.force_N.resize(n);
  for (int i = 0; i < n; ++i) {
    s.position_m(i) = x(rng);
    s.velocity_m_per_s(i) = v(rng);
    s.force_N(i) = f(rng);
  }
  return s;
}

// A state with the given positions ([m]) and forces ([N]) per actuator, at rest.
SideState State(const AxisVector& x, const AxisVector& f) {
  SideState s;
  s.position_m = x;
  s.velocity_m_per_s = AxisVector::Zero(x.size());
  s.force_N = f;
  return s;
}

ModalControlConfig AllDefaults() {
  ModalControlConfig m;
  m.enabled = true;
  return m;
}

TEST(ModalControl, EqualsThePerAxisLawAtTheDefaults) {
  const std::vector<std::vector<double>> layouts = {
      {0.0},
      Uniform(2),
      Uniform(3, 0.3),
      Degrees({-60, 10, 80, 150, 220}),  // the five fingers of deploy/scenarios/paper.yaml
      Uniform(5),
      Degrees({0, 40, 100, 170, 200, 260, 300}),
      Uniform(8, 0.1),
      Uniform(16),
  };
  std::mt19937 rng(7);
  const BilateralGains g{2.3e4, 310.0, 1.7};
  for (const auto& angles : layouts) {
    const int n = static_cast<int>(angles.size());
    const ModalLaw law(angles, AllDefaults(), g, 600.0);
    ModalLaw modal = law;
    for (const Side side : {Side::kMaster, Side::kSlave}) {
      for (const double c : {0.0, 0.37, 1.0}) {
        for (int trial = 0; trial < 20; ++trial) {
          const SideState local = RandomState(n, rng), peer = RandomState(n, rng);
          AxisVector a;
          a.resize(n);
          modal.Acceleration(side, local, peer, c, a);
          for (int i = 0; i < n; ++i) {
            const AxisSample l{local.position_m(i), local.velocity_m_per_s(i), local.force_N(i)};
            const AxisSample p{peer.position_m(i), peer.velocity_m_per_s(i), peer.force_N(i)};
            const double expected = SideAccelerationReference(side, l, p, g, c);
            // Rounding of two N x N products on accelerations of up to about 1e3 m/s^2.
            EXPECT_NEAR(a(i), expected, 1e-10 * (1.0 + std::abs(expected)))
                << "N " << n << " axis " << i << " side " << SideName(side) << " c " << c;
          }
        }
      }
    }
  }
}

TEST(ModalControl, CurrentsOfACycleEqualThePerAxisCycleAtTheDefaults) {
  for (const auto& angles : {Degrees({-60, 10, 80, 150, 220}), Uniform(16, 0.2)}) {
    const int n = static_cast<int>(angles.size());
    CycleConfig c;
    c.axes = n;
    c.control.period_s = 1e-4;
    c.watchdog.ramp_in_s = 0.01;
    c.angles_rad = angles;
    CycleConfig m = c;
    m.control.modal = AllDefaults();
    for (const Side side : {Side::kMaster, Side::kSlave}) {
      c.side = m.side = side;
      BilateralCycle per_axis(c), modal(m);
      std::mt19937 rng(3);
      const AxisVector zero = AxisVector::Zero(n);
      per_axis.Reset(zero);
      modal.Reset(zero);
      double worst_A = 0.0;
      for (int k = 0; k < 2000; ++k) {
        SideState peer = RandomState(n, rng);
        peer.current_A = zero;
        PeerView view;
        view.state = &peer;
        view.age_s = 1e-4;
        view.new_sample = true;
        view.since_arrival_s = 0.0;
        view.sequence = static_cast<std::uint64_t>(k + 1);
        const AxisVector x = AxisVector::Constant(n, 1e-4 * std::sin(1e-3 * k));
        const CycleResult& a = per_axis.Step(k * 1e-4, x, false, view);
        const AxisVector current_a = a.current_A;
        const CycleResult& b = modal.Step(k * 1e-4, x, false, view);
        worst_A = std::max(worst_A, (current_a - b.current_A).cwiseAbs().maxCoeff());
      }
      EXPECT_EQ(modal.state(), CouplingState::kCoupled);
      EXPECT_LT(worst_A, 1e-11) << "N " << n << " " << SideName(side);
    }
  }
}

// N = 4 at 0, 90, 180 and 270 degrees: the modes a0, a1, b1, a2; a force of 1 N on every
// actuator is a0 = 1 N alone.
class Uniform4 : public ::testing::Test {
 protected:
  static constexpr int kN = 4;
  const std::vector<double> angles_ = Uniform(kN);
  const BilateralGains g_{1e4, 200.0, 1.0};
  const modal::DfsTransform dfs_{angles_};

  AxisVector Mode(int j, double value) const {
    AxisVector m = AxisVector::Zero(kN);
    m(j) = value;
    return dfs_.inverse_matrix() * m;  // the actuator pattern of that mode alone
  }
  AxisVector Modes(const AxisVector& actuators) const { return dfs_.matrix() * actuators; }
  AxisVector Run(const ModalControlConfig& cfg, Side side, const SideState& local,
                 const SideState& peer, double c = 1.0) const {
    ModalLaw law(angles_, cfg, g_, 600.0);
    AxisVector a;
    a.resize(kN);
    law.Acceleration(side, local, peer, c, a);
    return Modes(a);
  }
};

TEST_F(Uniform4, RolePositionKeepsTheSlavesForceFromTheMaster) {
  ModalControlConfig cfg = AllDefaults();
  cfg.modes[0].role = ModeRole::kPosition;  // a0
  const AxisVector zero = AxisVector::Zero(kN);
  // The slave squeezes 2 N in a0 and 1 N in b1; the master is free, both at the origin.
  const SideState master = State(zero, zero);
  const SideState slave = State(zero, Mode(0, 2.0) + Mode(2, 1.0));
  const AxisVector am = Run(cfg, Side::kMaster, master, slave);
  EXPECT_NEAR(am(0), 0.0, 1e-12);         // a0: nothing of the slave's force
  EXPECT_NEAR(am(2), -0.5 * 1.0, 1e-12);  // b1: -Kf F_s / 2, the paper's law
  // The slave does not yield to its own a0 force either: it follows the master.
  const AxisVector as = Run(cfg, Side::kSlave, slave, master);
  EXPECT_NEAR(as(0), 0.0, 1e-12);
  EXPECT_NEAR(as(2), -0.5 * 1.0, 1e-12);
  // A position error of 1 um in a0 drives only the slave, with the whole differential mode.
  const SideState master_ahead = State(Mode(0, 1e-6), zero);
  EXPECT_NEAR(Run(cfg, Side::kMaster, master_ahead, State(zero, zero))(0), 0.0, 1e-12);
  EXPECT_NEAR(Run(cfg, Side::kSlave, State(zero, zero), master_ahead)(0), 1e4 * 1e-6, 1e-12);
}

TEST_F(Uniform4, ScalesAndGainsActOnTheirModeOnly) {
  ModalControlConfig cfg = AllDefaults();
  cfg.modes[1].position_scale = 0.5;  // a1: the slave moves half as far
  cfg.modes[1].force_scale = 2.0;     // and the master feels twice the slave's force
  cfg.modes[3].kp_per_s2 = 4e4;       // a2 stiffer
  const AxisVector zero = AxisVector::Zero(kN);
  // The master 2 um ahead in a1 and in a2; the slave at 1 um in a1 pressing 1 N in a1.
  const SideState master = State(Mode(1, 2e-6) + Mode(3, 2e-6), zero);
  const SideState slave = State(Mode(1, 1e-6), Mode(1, 1.0));
  const AxisVector am = Run(cfg, Side::kMaster, master, slave);
  const AxisVector as = Run(cfg, Side::kSlave, slave, master);
  // a1: alpha X_m - X_s = 0, so no position term; C = -Kf (0 + beta F_s) = -2.
  EXPECT_NEAR(am(1), 0.5 * -2.0, 1e-12);
  EXPECT_NEAR(as(1), 0.5 * 0.5 * -2.0, 1e-12);
  // a2: D = -Kp 2e-6 = -0.08 m/s^2 with Kp = 4e4; the paper's halves.
  EXPECT_NEAR(am(3), 0.5 * -0.08, 1e-12);
  EXPECT_NEAR(as(3), -0.5 * -0.08, 1e-12);
  // The error dynamics of each mode are D: alpha x''_m - x''_s.
  EXPECT_NEAR(0.5 * am(1) - as(1), 0.0, 1e-12);
  EXPECT_NEAR(am(3) - as(3), -0.08, 1e-12);
  // The other modes are the paper's law (all zero here).
  EXPECT_NEAR(am(0), 0.0, 1e-12);
  EXPECT_NEAR(am(2), 0.0, 1e-12);
}

TEST_F(Uniform4, RolesForceAndFree) {
  ModalControlConfig cfg = AllDefaults();
  cfg.modes[2].role = ModeRole::kForce;  // b1
  cfg.modes[3].role = ModeRole::kFree;   // a2
  const AxisVector zero = AxisVector::Zero(kN);
  // 3 um of position error in b1 and a2; forces of 1 N (master) and 2 N (slave) in both.
  const SideState master = State(Mode(2, 3e-6) + Mode(3, 3e-6), Mode(2, 1.0) + Mode(3, 1.0));
  const SideState slave = State(zero, Mode(2, 2.0) + Mode(3, 2.0));
  const AxisVector am = Run(cfg, Side::kMaster, master, slave);
  const AxisVector as = Run(cfg, Side::kSlave, slave, master);
  // b1, force: no position coupling, the common mode -Kf (1 + 2) / 2 on both sides.
  EXPECT_NEAR(am(2), -1.5, 1e-12);
  EXPECT_NEAR(as(2), -1.5, 1e-12);
  // a2, free: each side its own force only.
  EXPECT_NEAR(am(3), -0.5, 1e-12);
  EXPECT_NEAR(as(3), -1.0, 1e-12);
  // The coupling weight scales only what comes from the peer.
  const AxisVector am0 = Run(cfg, Side::kMaster, master, slave, 0.0);
  EXPECT_NEAR(am0(2), -0.5, 1e-12);
  EXPECT_NEAR(am0(3), -0.5, 1e-12);
}

TEST(ModalControl, UnstableOrMeaninglessSettingsAreRefused) {
  const BilateralGains g{1e4, 200.0, 1.0};
  const auto problem = [&](ModeSetting s) { return ModeSettingProblem(s, g, 600.0); };
  EXPECT_EQ(problem(ModeSetting{}), "");
  ModeSetting s;
  s.role = ModeRole::kPosition;
  s.force_scale = 2.0;
  EXPECT_NE(problem(s).find("force_scale means nothing"), std::string::npos) << problem(s);
  s = ModeSetting{};
  s.role = ModeRole::kPosition;
  s.kp_per_s2 = 0.0;
  EXPECT_NE(problem(s).find("not asymptotically stable"), std::string::npos) << problem(s);
  s.kp_per_s2 = 1e4;
  s.kv_per_s = 0.0;
  EXPECT_NE(problem(s).find("not asymptotically stable"), std::string::npos) << problem(s);
  s = ModeSetting{};
  s.kp_per_s2 = 1e6;  // 1000 rad/s, above the DOB's 600
  EXPECT_NE(problem(s).find("faster than the DOB"), std::string::npos) << problem(s);
  s = ModeSetting{};
  s.role = ModeRole::kForce;
  s.position_scale = 0.5;
  EXPECT_NE(problem(s).find("position_scale means nothing"), std::string::npos) << problem(s);
  s = ModeSetting{};
  s.role = ModeRole::kFree;
  s.kp_per_s2 = 1e4;
  EXPECT_NE(problem(s).find("kp_per_s2 and kv_per_s mean nothing"), std::string::npos);
  s = ModeSetting{};
  s.role = ModeRole::kForce;
  s.kf_m_per_s2_N = 0.0;
  EXPECT_NE(problem(s).find("controls nothing"), std::string::npos);
  s = ModeSetting{};
  s.position_scale = 0.0;
  EXPECT_NE(problem(s).find("(0, 100]"), std::string::npos);
  // A role without position coupling is fine with per-axis gains of zero.
  s = ModeSetting{};
  s.role = ModeRole::kForce;
  EXPECT_EQ(ModeSettingProblem(s, BilateralGains{0.0, 0.0, 1.0}, 600.0), "");
  // The law names the mode.
  ModalControlConfig cfg = AllDefaults();
  cfg.modes[2].role = ModeRole::kPosition;
  cfg.modes[2].kp_per_s2 = 0.0;
  try {
    ModalLaw law(Uniform(5), cfg, g, 600.0);
    FAIL() << "accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("control.modal_space.b1"), std::string::npos) << e.what();
  }
}

TEST(ModalControl, TheCycleNeedsTheAnglesAndDoesNotAllocate) {
  CycleConfig c;
  c.axes = 16;
  c.control.period_s = 1e-4;
  c.control.modal = AllDefaults();
  c.control.modal.modes[0].role = ModeRole::kPosition;
  c.watchdog.ramp_in_s = 0.05;
  c.control.mmt.handover_s = 0.1;
  c.control.delay_compensation = static_cast<std::uint8_t>(DelayCompensation::kTdpa);
  EXPECT_THROW(BilateralCycle{c}, std::invalid_argument);  // no angles
  c.angles_rad = Uniform(16);
  for (const auto method : {DelayCompensation::kTdpa, DelayCompensation::kMmt}) {
    for (const Side side : {Side::kMaster, Side::kSlave}) {
      c.side = side;
      c.control.delay_compensation = static_cast<std::uint8_t>(method);
      c.control.mmt.engage_delay_s = 0.0;  // mediate at once
      BilateralCycle cycle(c);
      const AxisVector zero = AxisVector::Zero(16);
      cycle.Reset(zero);
      std::mt19937 rng(5);
      SideState peer = RandomState(16, rng);
      peer.current_A = zero;
      peer.energy_in_J = AxisVector::Constant(16, 1.0);
      peer.model_position_m = zero;
      peer.model_force_N = AxisVector::Constant(16, 0.5);
      peer.model_stiffness_N_per_m = AxisVector::Constant(16, 1000.0);
      peer.mediation = 1.0;
      PeerView view;
      view.state = &peer;
      view.age_s = 1e-4;
      view.new_sample = true;
      view.since_arrival_s = 0.0;
      view.one_way_delay_s = 0.05;
      const std::uint64_t before = test::AllocationCount();
      for (int k = 0; k < 5000; ++k) {
        view.sequence = static_cast<std::uint64_t>(k + 1);
        cycle.Step(k * 1e-4, zero, false, view);
      }
      EXPECT_EQ(test::AllocationCount(), before) << DelayCompensationName(method);
      EXPECT_EQ(cycle.state(), CouplingState::kCoupled);
      EXPECT_TRUE(cycle.result().current_A.allFinite());
      if (method == DelayCompensation::kTdpa) {
        EXPECT_TRUE(cycle.passivity().pooled());
      }
      if (method == DelayCompensation::kMmt && side == Side::kMaster) {
        EXPECT_GT(cycle.mediation(), 0.99);
      }
    }
  }
}

TEST(PooledPassivity, OneAccountLetsEnergyLeaveAtAnotherAxisAndNoMore) {
  // Axis 0 took 1 mJ in at the peer; this port releases on axis 1. Per axis, axis 1 would have
  // no budget; pooled, 1 mJ may leave there and then nothing more.
  const double dt = 1e-3;
  PassivityController per_axis(2, dt), pooled(2, dt, true);
  AxisVector peer_in(2);
  peer_in << 1e-3, 0.0;
  AxisVector force(2), velocity(2);
  force << 0.0, 1.0;     // 1 N ...
  velocity << 0.0, 0.4;  // ... at 0.4 m/s: 0.4 mJ a cycle
  EXPECT_NEAR(per_axis.Step(force, velocity, peer_in)(1), 0.0, 1e-15);
  double released_J = 0.0;
  for (int k = 0; k < 4; ++k) {
    released_J += pooled.Step(force, velocity, peer_in)(1) * 0.4 * dt;
    EXPECT_GE(pooled.margin_J().minCoeff(), -1e-15);
  }
  EXPECT_NEAR(released_J, 1e-3, 1e-12);
  EXPECT_NEAR(pooled.dissipated_J(), 4 * 0.4e-3 - 1e-3, 1e-12);
  EXPECT_NEAR(pooled.margin_J()(0), 0.0, 1e-15);
}

}  // namespace
