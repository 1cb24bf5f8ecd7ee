// DFS spatial modal decomposition: known waves, round trips, refused layouts.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "hapnet/modal/dfs.hpp"

using hapnet::AxisVector;
using hapnet::modal::DfsTransform;

namespace {

std::vector<double> Uniform(int n) {
  std::vector<double> a;
  for (int k = 0; k < n; ++k) a.push_back(2.0 * std::numbers::pi * k / n);
  return a;
}

// A uniform layout with every actuator moved by up to 30% of the spacing.
std::vector<double> NonUniform(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::vector<double> a = Uniform(n);
  for (double& x : a) x += u(rng) * 2.0 * std::numbers::pi / n + 0.4;
  return a;
}

// Synthesises r_k = sum_j R_j w_j(theta_k) directly from the wave definition.
AxisVector Wave(const std::vector<double>& angles, const AxisVector& modes) {
  AxisVector r = AxisVector::Zero(static_cast<int>(angles.size()));
  for (std::size_t k = 0; k < angles.size(); ++k) {
    for (int j = 0; j < modes.size(); ++j) {
      const int order = (j + 1) / 2;
      const double w =
          j == 0 ? 1.0 : (j % 2 == 1 ? std::cos(order * angles[k]) : std::sin(order * angles[k]));
      r(static_cast<int>(k)) += modes(j) * w;
    }
  }
  return r;
}

}  // namespace

TEST(Dfs, ModeNamesFollowThePaper) {
  const char* expected[] = {"a0", "a1", "b1", "a2", "b2", "a3", "b3", "a4"};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(hapnet::modal::ModeName(i), expected[i]);
  const DfsTransform t(Uniform(4));
  EXPECT_EQ(t.mode_names(), (std::vector<std::string>{"a0", "a1", "b1", "a2"}));
}

TEST(Dfs, RecoversKnownSpatialWavesForUniformAndNonUniformLayouts) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.02, 0.02);
  for (int n = 1; n <= hapnet::kMaxAxes; ++n) {
    for (const auto& angles : {Uniform(n), NonUniform(n, 100u + static_cast<unsigned>(n))}) {
      const DfsTransform t(angles);
      AxisVector modes(n);
      for (int j = 0; j < n; ++j) modes(j) = u(rng);
      AxisVector recovered;
      t.Forward(Wave(angles, modes), recovered);
      ASSERT_EQ(recovered.size(), n);
      EXPECT_LT((recovered - modes).cwiseAbs().maxCoeff(), 1e-12) << "N = " << n;
    }
  }
}

TEST(Dfs, PureGraspIsA0AndPlaneShiftIsA1B1) {
  const std::vector<double> angles{-100.0 * std::numbers::pi / 180, 0.44, 1.22, 1.92, 2.62};
  const DfsTransform t(angles);
  AxisVector x(5), modes;
  x.setConstant(0.017);
  t.Forward(x, modes);
  EXPECT_NEAR(modes(0), 0.017, 1e-15);
  EXPECT_LT(modes.tail(4).cwiseAbs().maxCoeff(), 1e-14);
  // Moving the object by (dx, dy) shifts fingertip k by dx cos + dy sin: modes a1 and b1.
  for (int k = 0; k < 5; ++k) x(k) = 0.003 * std::cos(angles[k]) - 0.002 * std::sin(angles[k]);
  t.Forward(x, modes);
  EXPECT_NEAR(modes(1), 0.003, 1e-15);
  EXPECT_NEAR(modes(2), -0.002, 1e-15);
  EXPECT_LT(std::abs(modes(0)) + modes.tail(2).cwiseAbs().sum(), 1e-14);
}

TEST(Dfs, RoundTripIsExactTo1e12) {
  for (int n = 1; n <= hapnet::kMaxAxes; ++n) {
    const DfsTransform t(NonUniform(n, static_cast<unsigned>(n)));
    AxisVector x = AxisVector::Random(n), modes, back;
    t.Forward(x, modes);
    t.Inverse(modes, back);
    EXPECT_LT((back - x).cwiseAbs().maxCoeff(), 1e-12) << "N = " << n;
    EXPECT_LT((t.matrix() * t.inverse_matrix() - hapnet::AxisMatrix::Identity(n, n))
                  .cwiseAbs()
                  .maxCoeff(),
              1e-12);
  }
}

TEST(Dfs, TwoActuatorsAtZeroAndPiAreTheHadamardProjection) {
  const DfsTransform t(std::vector<double>{0.0, std::numbers::pi});
  hapnet::AxisMatrix h2(2, 2);
  h2 << 1, 1, 1, -1;
  // T_2^-1 is H_2 of eq. (3): a0 is the common mode, a1 the differential mode.
  EXPECT_LT((t.inverse_matrix() - h2).cwiseAbs().maxCoeff(), 1e-15);
  // T_2 is H_2^-1 = H_2 / 2, eq. (6).
  EXPECT_LT((t.matrix() - 0.5 * h2).cwiseAbs().maxCoeff(), 1e-15);
  AxisVector x(2), modes;
  x << 0.010, 0.004;  // x_m, x_s
  t.Forward(x, modes);
  EXPECT_NEAR(modes(0), (0.010 + 0.004) / 2, 1e-15);
  EXPECT_NEAR(modes(1), (0.010 - 0.004) / 2, 1e-15);
}

TEST(Dfs, UniformLayoutIsWellConditioned) {
  // Columns are orthogonal; a0 (and a_{N/2} for even N) has norm sqrt(N), the others sqrt(N/2).
  EXPECT_NEAR(DfsTransform(Uniform(2)).condition_number(), 1.0, 1e-9);
  for (int n = 3; n <= hapnet::kMaxAxes; ++n) {
    EXPECT_NEAR(DfsTransform(Uniform(n)).condition_number(), std::sqrt(2.0), 1e-9) << n;
  }
  EXPECT_NEAR(DfsTransform(Uniform(1)).condition_number(), 1.0, 1e-12);
}

TEST(Dfs, RefusesEqualAnglesNamingTheActuators) {
  try {
    DfsTransform::FromDegrees(std::vector<double>{0, 90, 180, 450});
    FAIL() << "accepted two actuators at 90 deg";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("actuators 2 and 4 are at the same angle"),
              std::string::npos)
        << e.what();
  }
}

TEST(Dfs, RefusesALayoutInWhichAModeCannotBeObserved) {
  // cos(2 theta) = 0 at 45, 135, 225 and 315 deg: mode a2 is invisible.
  try {
    DfsTransform::FromDegrees(std::vector<double>{45, 135, 225, 315});
    FAIL() << "accepted a layout blind to a2";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("singular"), std::string::npos) << what;
    EXPECT_NE(what.find("1.00 a2"), std::string::npos) << what;
    EXPECT_NE(what.find("cannot be observed"), std::string::npos) << what;
  }
}

TEST(Dfs, RefusesIllConditionedLayoutsAboveTheBound) {
  // Nearly blind to a2: accepted with the default bound, refused with a tight one.
  const std::vector<double> almost{45.0, 135.0, 225.0, 315.5};
  const DfsTransform ok = DfsTransform::FromDegrees(almost);
  EXPECT_GT(ok.condition_number(), 50.0);
  EXPECT_THROW(DfsTransform::FromDegrees(almost, {.max_condition_number = 50.0}),
               std::invalid_argument);
}

TEST(Dfs, RefusesBadSizesAndNonFiniteAngles) {
  EXPECT_THROW(DfsTransform(std::vector<double>{}), std::invalid_argument);
  EXPECT_THROW(DfsTransform(Uniform(17)), std::invalid_argument);
  EXPECT_THROW(DfsTransform(std::vector<double>{0.0, NAN}), std::invalid_argument);
}

TEST(Dfs, ParsesAngleLists) {
  EXPECT_EQ(hapnet::modal::ParseAnglesDeg("-100, 25,70,110 ,150"),
            (std::vector<double>{-100, 25, 70, 110, 150}));
  EXPECT_THROW(hapnet::modal::ParseAnglesDeg("10,x,30"), std::invalid_argument);
  EXPECT_THROW(hapnet::modal::ParseAnglesDeg("10,,30"), std::invalid_argument);
}
