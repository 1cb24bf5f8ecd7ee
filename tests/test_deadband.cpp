// The deadband coder (issue 26's first part) against hand-computed sequences: k = 0 sends every
// sample, a constant signal only keep-alives, a step once, Weber's fraction relative to what the
// receiver shows, the floor near zero, and first-order prediction sending a ramp twice.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "hapnet/link/deadband.hpp"

namespace {

using hapnet::link::DeadbandCoder;
using hapnet::link::DeadbandReconstruction;
using hapnet::link::DeadbandSettings;

constexpr double kDt = 1e-3;  // 1 kHz

DeadbandSettings Settings(double k, DeadbandReconstruction r = DeadbandReconstruction::kHold,
                          double keepalive_hz = 10.0) {
  DeadbandSettings s;
  s.position = {k, 1e-6};
  s.velocity = {k, 1e-4};
  s.force = {k, 1e-3};
  s.reconstruction = r;
  s.keepalive_hz = keepalive_hz;
  return s;
}

// The cycles (0-based) at which the coder sends x[k] (position of one axis; velocity and force
// held at fixed values that never leave their deadband).
std::vector<int> Sent(DeadbandCoder& c, const std::vector<double>& x) {
  std::vector<int> sent;
  const double v = 0.0, f = 1.0;
  for (int k = 0; k < static_cast<int>(x.size()); ++k) {
    if (c.Decide(k * kDt, &x[static_cast<std::size_t>(k)], &v, &f, 1)) sent.push_back(k);
  }
  return sent;
}

TEST(Deadband, AFractionOfZeroSendsEverySample) {
  DeadbandCoder c(Settings(0.0));
  const std::vector<double> x(50, 0.01);  // constant
  EXPECT_EQ(Sent(c, x).size(), 50u);
  EXPECT_EQ(c.transmitted(), 50u);
}

TEST(Deadband, AConstantSignalSendsOnlyKeepalives) {
  DeadbandCoder c(Settings(0.1, DeadbandReconstruction::kHold, 10.0));  // every 100 ms
  const std::vector<double> x(350, 0.01);
  EXPECT_EQ(Sent(c, x), (std::vector<int>{0, 100, 200, 300}));
}

TEST(Deadband, AStepSendsOnce) {
  DeadbandCoder c(Settings(0.1, DeadbandReconstruction::kHold, 0.0));  // no keep-alive
  std::vector<double> x(100, 0.010);
  for (std::size_t k = 40; k < x.size(); ++k) x[k] = 0.012;  // +20%, held
  EXPECT_EQ(Sent(c, x), (std::vector<int>{0, 40}));
  double p = 0, v = 0, f = 0;
  c.Reconstruct(99 * kDt, 1, &p, &v, &f);
  EXPECT_EQ(p, 0.012);  // the receiver holds the step's value
  EXPECT_EQ(f, 1.0);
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

TEST(Deadband, PredictionSendsARampTwiceAndHoldSendsItOften) {
  std::vector<double> x(200);
  for (std::size_t k = 0; k < x.size(); ++k) x[k] = 0.01 + 0.02 * static_cast<double>(k) * kDt;
  DeadbandCoder predict(Settings(0.01, DeadbandReconstruction::kPredict, 0.0));
  // The first sample; then, with no slope yet, the ramp leaves the 100 um band (1% of 10 mm)
  // after 6 cycles (120 um); from then on the slope between the two transmissions predicts
  // every later sample exactly.
  const std::vector<int> p = Sent(predict, x);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0], 0);
  EXPECT_EQ(p[1], 6);  // 0.02 m/s * 6 ms = 120 um > 1% of 10.0 mm = 100 um
  double pos = 0, v = 0, f = 0;
  predict.Reconstruct(150 * kDt, 1, &pos, &v, &f);
  EXPECT_NEAR(pos, x[150], 1e-12);
  // Hold sends whenever the ramp has moved 1% beyond the held value.
  DeadbandCoder hold(Settings(0.01, DeadbandReconstruction::kHold, 0.0));
  EXPECT_GT(Sent(hold, x).size(), 10u);
}

TEST(Deadband, ANonFiniteValueIsAlwaysSent) {
  DeadbandCoder c(Settings(0.5, DeadbandReconstruction::kHold, 0.0));
  const std::vector<double> x{0.01, std::numeric_limits<double>::quiet_NaN(), 0.01};
  // The NaN leaves every band (sent, for the receiver to refuse); the band then holds the NaN,
  // so the finite value after it is sent too.
  EXPECT_EQ(Sent(c, x), (std::vector<int>{0, 1, 2}));
}

TEST(Deadband, TheReceiverReconstructsWhatTheSenderModels) {
  DeadbandCoder sender(Settings(0.05, DeadbandReconstruction::kPredict, 20.0));
  DeadbandCoder receiver(Settings(0.05, DeadbandReconstruction::kPredict, 20.0));
  const double v = 0.0, f = 0.5;
  for (int k = 0; k < 400; ++k) {
    const double t = k * kDt;
    const double x = 0.01 + 0.002 * std::sin(2.0 * M_PI * 2.0 * t);
    if (sender.Decide(t, &x, &v, &f, 1)) receiver.Received(t, &x, &v, &f, 1);
    double ps = 0, vs = 0, fs = 0, pr = 0, vr = 0, fr = 0;
    sender.Reconstruct(t, 1, &ps, &vs, &fs);
    receiver.Reconstruct(t, 1, &pr, &vr, &fr);
    ASSERT_EQ(ps, pr) << k;
    ASSERT_LE(std::abs(x - pr), 0.05 * std::abs(pr) + 1e-12) << k;  // within the band
  }
  EXPECT_LT(sender.transmitted(), 200u);  // fewer than half the cycles
  EXPECT_EQ(sender.transmitted(), receiver.transmitted());
}

}  // namespace
