// The deadband coder against hand-computed sequences: k = 0 sends every sample, a constant
// signal only keep-alives, a step once, Weber's fraction relative to what the receiver shows,
// the floor near zero, the predictor (position along the velocity sent, force along the slope
// between two samples, stopping at the horizon), the modal space, and the receiver showing
// exactly what the sender assumed it shows.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "hapnet/control/deadband.hpp"
#include "hapnet/modal/dfs.hpp"

namespace {

using hapnet::AxisVector;
using hapnet::control::DeadbandCoder;
using hapnet::control::DeadbandReconstruction;
using hapnet::control::DeadbandSettings;
using hapnet::control::DeadbandSpace;

constexpr double kDt = 1e-3;  // 1 kHz

DeadbandSettings Settings(double k, DeadbandReconstruction r = DeadbandReconstruction::kHold,
                          double keepalive_hz = 10.0) {
  DeadbandSettings s;
  s.enabled = true;
  s.position = {k, 1e-6};
  s.velocity = {k, 1e-4};
  s.force = {k, 1e-3};
  s.reconstruction = r;
  s.keepalive_hz = keepalive_hz;
  return s;
}

AxisVector One(double v) { return AxisVector::Constant(1, v); }

// The cycles (0-based) at which the coder sends x[k] (position of one axis, its velocity v[k]
// or 0, and a force f[k] or a fixed 1 N).
std::vector<int> Sent(DeadbandCoder& c, const std::vector<double>& x,
                      const std::vector<double>& v = {}, const std::vector<double>& f = {}) {
  std::vector<int> sent;
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (c.Decide(static_cast<double>(k) * kDt, One(x[k]), One(v.empty() ? 0.0 : v[k]),
                 One(f.empty() ? 1.0 : f[k]))) {
      sent.push_back(static_cast<int>(k));
    }
  }
  return sent;
}

TEST(Deadband, AFractionOfZeroWithoutFloorsSendsEverySample) {
  DeadbandSettings s = Settings(0.0);
  s.position.floor = s.velocity.floor = s.force.floor = 0.0;
  DeadbandCoder c(s);
  const std::vector<double> x(50, 0.01);  // constant
  EXPECT_EQ(Sent(c, x).size(), 50u);
  EXPECT_EQ(c.transmitted(), 50u);
}

TEST(Deadband, AConstantSignalSendsOnlyKeepalives) {
  for (auto r : {DeadbandReconstruction::kHold, DeadbandReconstruction::kPredict}) {
    DeadbandCoder c(Settings(0.1, r, 10.0));  // every 100 ms
    const std::vector<double> x(350, 0.01);
    EXPECT_EQ(Sent(c, x), (std::vector<int>{0, 100, 200, 300}));
  }
}

TEST(Deadband, AStepSendsOnce) {
  DeadbandCoder c(Settings(0.1, DeadbandReconstruction::kHold, 0.0));  // no keep-alive
  std::vector<double> x(100, 0.010);
  for (std::size_t k = 40; k < x.size(); ++k) x[k] = 0.012;  // +20%, held
  EXPECT_EQ(Sent(c, x), (std::vector<int>{0, 40}));
  AxisVector p, v, f;
  c.Reconstruct(99 * kDt, p, v, f);
  EXPECT_EQ(p(0), 0.012);  // the receiver holds the step's value
  EXPECT_EQ(f(0), 1.0);
}

TEST(Deadband, TheBandIsWebersFractionOfWhatTheReceiverShows) {
  DeadbandCoder c(Settings(0.1, DeadbandReconstruction::kHold, 0.0));
  // From 1.0 (sent): 1.09 stays inside 10%, 1.11 leaves it; the band then follows 1.11.
  const std::vector<double> x{1.0, 1.05, 1.09, 1.11, 1.2, 1.23, 1.0};
  // 1.2 - 1.11 = 0.09 < 0.111: inside; 1.23 - 1.11 = 0.12 > 0.111: sent; 1.0: sent.
  EXPECT_EQ(Sent(c, x), (std::vector<int>{0, 3, 5, 6}));
}

TEST(Deadband, ChangesBelowTheFloorNeverSend) {
  DeadbandCoder c(Settings(0.1, DeadbandReconstruction::kHold, 0.0));
  // Around zero the Weber band vanishes; the 1 um floor keeps sub-micron noise off the wire.
  const std::vector<double> x{0.0, 0.4e-6, -0.9e-6, 0.5e-6, 1.5e-6, 1.6e-6};
  EXPECT_EQ(Sent(c, x), (std::vector<int>{0, 4}));
}

TEST(Deadband, HoldSendsARampEveryFewCyclesAndPredictionOnce) {
  // x = 10 mm + 20 mm/s t with its exact velocity, 1% band (100 um at 10 mm).
  std::vector<double> x(60), v(60, 0.02);
  for (std::size_t k = 0; k < x.size(); ++k) x[k] = 0.01 + 0.02 * static_cast<double>(k) * kDt;
  DeadbandSettings s = Settings(0.01, DeadbandReconstruction::kHold, 0.0);
  s.velocity = s.force = {0.0, 1.0};  // only the position is judged
  DeadbandCoder hold(s);
  // Hold: the ramp moves 20 um a cycle; 120 um > 1% of 10.00, 10.12, 10.24 mm (100-102.4 um)
  // after 6 cycles each time, 100 um after 5 does not.
  EXPECT_EQ(Sent(hold, x, v), (std::vector<int>{0, 6, 12, 18, 24, 30, 36, 42, 48, 54}));
  s.reconstruction = DeadbandReconstruction::kPredict;
  DeadbandCoder predict(s);
  // Predict: the position along the velocity sent with it is the ramp itself.
  EXPECT_EQ(Sent(predict, x, v), (std::vector<int>{0}));
  AxisVector p, vr, f;
  predict.Reconstruct(50 * kDt, p, vr, f);
  EXPECT_NEAR(p(0), x[50], 1e-15);
}

TEST(Deadband, PredictionOfTheVelocityFollowsTwoSamplesAndStopsAtTheHorizon) {
  // v = 0.1 m/s + 1.05 m/s^2 t; 10% band; no keep-alive, so the horizon is 0.1 s. The position
  // is left out (a floor of 1 m).
  std::vector<double> x(160, 0.0), v(160);
  for (std::size_t k = 0; k < v.size(); ++k) v[k] = 0.1 + 1.05 * static_cast<double>(k) * kDt;
  DeadbandSettings s = Settings(0.1, DeadbandReconstruction::kPredict, 0.0);
  s.position = {0.0, 1.0};
  DeadbandCoder c(s);
  // Sent at 0; with no slope yet the velocity leaves 0.01 m/s at 10 ms (0.0105; 0.00945 at
  // 9 ms). The slope (0.1105 - 0.1) / 0.010 then predicts the ramp exactly, until the
  // prediction stops 100 ms later and holds 0.1 + 1.05 * 0.110 = 0.2155 m/s: the ramp leaves
  // its 0.02155 m/s band 21 ms after that (0.02205; 0.021 at 20 ms). Two samples 121 ms apart,
  // more than the horizon, give no slope: 0.23755 m/s is held, and left by 0.02376 m/s 23 ms
  // later (0.02415).
  EXPECT_EQ(Sent(c, x, v), (std::vector<int>{0, 10, 131, 154}));
}

TEST(Deadband, PredictionHoldsTheForce) {
  // f = 1 N + 10.5 N/s t, 10% band: predict sends it as hold does (0.105 N at 10 ms, then
  // 10% of 1.105 N, ...).
  std::vector<double> x(40, 0.0), f(40);
  for (std::size_t k = 0; k < f.size(); ++k) f[k] = 1.0 + 10.5 * static_cast<double>(k) * kDt;
  DeadbandCoder predict(Settings(0.1, DeadbandReconstruction::kPredict, 0.0));
  DeadbandCoder hold(Settings(0.1, DeadbandReconstruction::kHold, 0.0));
  EXPECT_EQ(Sent(predict, x, {}, f), (std::vector<int>{0, 10, 21, 33}));
  EXPECT_EQ(Sent(hold, x, {}, f), (std::vector<int>{0, 10, 21, 33}));
}

TEST(Deadband, ANonFiniteValueIsAlwaysSent) {
  DeadbandCoder c(Settings(0.5, DeadbandReconstruction::kHold, 0.0));
  const std::vector<double> x{0.01, std::numeric_limits<double>::quiet_NaN(), 0.01};
  // The NaN leaves every band (sent, for the receiver to refuse); the band then holds the NaN,
  // so the finite value after it is sent too.
  EXPECT_EQ(Sent(c, x), (std::vector<int>{0, 1, 2}));
}

TEST(Deadband, ASampleTheSenderMustSendIsSent) {
  DeadbandCoder c(Settings(0.1, DeadbandReconstruction::kHold, 0.0));
  EXPECT_TRUE(c.Decide(0.0, One(0.01), One(0.0), One(1.0)));
  EXPECT_FALSE(c.Decide(kDt, One(0.01), One(0.0), One(1.0)));
  EXPECT_TRUE(c.Decide(2 * kDt, One(0.01), One(0.0), One(1.0), true));
  EXPECT_EQ(c.transmitted(), 2u);
}

TEST(Deadband, TheModalSpaceJudgesTheModes) {
  // Three actuators at 0, 120 and 240 deg: a0 = mean, a1 = 2/3 sum x cos, b1 = 2/3 sum x sin.
  // The modes' floors are the 1 um floor times the rows' norms: 0.577 um (a0), 0.816 um (a1,
  // b1).
  const std::vector<double> angles{0.0, 2.0 * M_PI / 3.0, 4.0 * M_PI / 3.0};
  const hapnet::modal::DfsTransform t(angles);
  DeadbandSettings s = Settings(0.0, DeadbandReconstruction::kHold, 0.0);
  AxisVector x0 = AxisVector::Constant(3, 0.01), zero = AxisVector::Zero(3);
  AxisVector x1 = x0;
  x1(0) += 1.15e-6;  // one finger 1.15 um: a0 +0.38 um, a1 +0.77 um, b1 0: within the floors
  DeadbandCoder axes(s);
  s.space = DeadbandSpace::kModes;
  DeadbandCoder modes(s, &t.matrix());
  for (DeadbandCoder* c : {&axes, &modes}) ASSERT_TRUE(c->Decide(0.0, x0, zero, zero));
  EXPECT_TRUE(axes.Decide(kDt, x1, zero, zero));
  EXPECT_FALSE(modes.Decide(kDt, x1, zero, zero));
  AxisVector x2 = x0;
  x2.array() += 0.7e-6;  // the whole hand 0.7 um: a0 leaves its band, no actuator its own
  EXPECT_TRUE(modes.Decide(2 * kDt, x2, zero, zero));
  EXPECT_FALSE(axes.Decide(2 * kDt, x1 + (x2 - x0), zero, zero));
}

TEST(Deadband, TheReceiverShowsWhatTheSenderAssumes) {
  // A five-finger sine; the sender judges in the modal space, the receiver reconstructs per
  // actuator: T times the receiver's reconstruction is the sender's, to rounding.
  const std::vector<double> angles{-100 * M_PI / 180, 25 * M_PI / 180, 70 * M_PI / 180,
                                   110 * M_PI / 180, 150 * M_PI / 180};
  const hapnet::modal::DfsTransform t(angles);
  for (auto r : {DeadbandReconstruction::kHold, DeadbandReconstruction::kPredict}) {
    DeadbandSettings s = Settings(0.05, r, 20.0);
    DeadbandCoder receiver(s);
    s.space = DeadbandSpace::kModes;
    DeadbandCoder sender(s, &t.matrix());
    AxisVector x(5), v(5), f(5), xs, vs, fs, xr, vr, fr, modes;
    for (int k = 0; k < 400; ++k) {
      const double time = k * kDt, w = 2.0 * M_PI * 2.0;
      for (int i = 0; i < 5; ++i) {
        x(i) = 0.01 + 0.002 * (1.0 + 0.1 * i) * std::sin(w * time);
        v(i) = 0.002 * (1.0 + 0.1 * i) * w * std::cos(w * time);
        f(i) = 0.5 + 0.2 * std::sin(w * time + i);
      }
      if (sender.Decide(time, x, v, f)) receiver.Received(time, x, v, f);
      sender.Reconstruct(time, xs, vs, fs);
      receiver.Reconstruct(time, xr, vr, fr);
      t.Forward(xr, modes);
      ASSERT_LE((modes - xs).cwiseAbs().maxCoeff(), 1e-15) << k;
      t.Forward(fr, modes);
      ASSERT_LE((modes - fs).cwiseAbs().maxCoeff(), 1e-14) << k;
    }
    EXPECT_LT(sender.transmitted(), 400u);
    EXPECT_EQ(sender.transmitted(), receiver.transmitted());
  }
}

}  // namespace
