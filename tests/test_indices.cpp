// THD (eq. 17) and content rates (eq. 18-20) against hand-computed answers.
#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.hpp"
#include "hapnet/modal/indices.hpp"

using hapnet::AxisVector;
using namespace hapnet::modal;

TEST(Thd, MatchesEquation17) {
  AxisVector r(5);
  r << 3.0, 0.0, 4.0, 1.0, -2.0;  // fundamental norm 5, harmonics norm sqrt(5)
  EXPECT_NEAR(TotalHarmonicDistortion(r, 1e-9), std::sqrt(5.0) / 5.0, 1e-15);
}

TEST(Thd, IsZeroWithoutHarmonicsAndNanBelowTheFloor) {
  AxisVector r3(3);
  r3 << 1.0, -0.5, 0.25;
  EXPECT_EQ(TotalHarmonicDistortion(r3, 1e-9), 0.0);
  AxisVector r5(5);
  r5 << 1e-4, 0.0, 0.0, 1.0, 0.0;  // almost no fundamental: undefined, not inf
  EXPECT_TRUE(std::isnan(TotalHarmonicDistortion(r5, 0.05)));
  EXPECT_TRUE(std::isnan(TotalHarmonicDistortion(AxisVector::Zero(5), 1e-9)));
  r5(0) = NAN;
  EXPECT_TRUE(std::isnan(TotalHarmonicDistortion(r5, 1e-9)));
}

TEST(ContentRate, IsMagnitudeFractionsSummingToOne) {
  AxisVector r(5), cr;
  r << 2.0, -1.0, 0.5, -0.25, 0.25;  // sum |R| = 4
  ContentRates(r, 1e-9, cr);
  AxisVector expected(5);
  expected << 0.5, 0.25, 0.125, 0.0625, 0.0625;
  EXPECT_LT((cr - expected).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_NEAR(cr.sum(), 1.0, 1e-15);
  // The paper's plain sum would give 2 / 1.5 > 1 here; magnitudes stay within [0, 1].
  EXPECT_LE(cr.maxCoeff(), 1.0);
}

TEST(ContentRate, IsNanBelowTheFloor) {
  AxisVector r(5), cr;
  r << 0.01, -0.01, 0.0, 0.0, 0.0;
  ContentRates(r, 0.05, cr);
  ASSERT_EQ(cr.size(), 5);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(std::isnan(cr(i)));
}

TEST(ModalAnalyzer, AnalysesASampleWithoutAllocating) {
  const ModalAnalyzer analyzer(
      DfsTransform::FromDegrees(std::vector<double>{-100, 25, 70, 110, 150}),
      IndexFloors{1e-9, 0.05});
  AxisVector x(5), f(5);
  x << 0.018, 0.017, 0.019, 0.016, 0.0175;
  f << 2.0, 1.0, 1.5, 0.8, 0.7;
  SideModes out;
  analyzer.Analyze(x, f, out);  // warm up
  const auto before = hapnet::test::AllocationCount();
  for (int i = 0; i < 1000; ++i) {
    x(0) += 1e-6;
    analyzer.Analyze(x, f, out);
  }
  EXPECT_EQ(hapnet::test::AllocationCount(), before);
  EXPECT_TRUE(std::isfinite(out.thd_position));
  EXPECT_NEAR(out.content_force.sum(), 1.0, 1e-12);
}
