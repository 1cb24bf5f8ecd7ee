// Latency arithmetic against synthetic timestamp streams with known answers.
#include <gtest/gtest.h>

#include <random>

#include "hapnet/latency/latency.hpp"

using namespace hapnet::latency;

TEST(Echo, RoundTripOffsetAndOneWayDelays) {
  // The peer's clock runs 5 ms ahead; 120 us out, 80 us back, held 300 us at the peer.
  const std::int64_t offset = 5'000'000;
  EchoTimestamps t;
  t.t1 = 1'000'000'000;
  t.t2 = t.t1 + 120'000 + offset;
  t.t3 = t.t2 + 300'000;
  t.t4 = t.t3 - offset + 80'000;
  const EchoResult r = ComputeEcho(t);
  EXPECT_EQ(r.round_trip, 200'000);
  // NTP's offset is exact for symmetric paths; with 120/80 us it is off by half the asymmetry.
  EXPECT_EQ(r.offset, offset + (120'000 - 80'000) / 2);
  // With synchronised clocks (offset 0) the one-way delays are exact.
  t.t2 -= offset;
  t.t3 -= offset;
  const EchoResult s = ComputeEcho(t);
  EXPECT_EQ(s.forward, 120'000);
  EXPECT_EQ(s.backward, 80'000);
  EXPECT_EQ(s.round_trip, 200'000);
}

TEST(StreamStats, CountsLossDuplicatesAndReordering) {
  StreamStats s;
  // 1..10 with 4 and 7 lost, 5 duplicated, 9 arriving before 8.
  for (std::uint64_t seq : {1, 2, 3, 5, 5, 6, 9, 8, 10}) s.Add(seq, 0, 0);
  EXPECT_EQ(s.received(), 9u);
  EXPECT_EQ(s.unique(), 8u);
  EXPECT_EQ(s.duplicates(), 1u);
  EXPECT_EQ(s.reordered(), 1u);
  EXPECT_EQ(s.lost(), 2u);
  EXPECT_DOUBLE_EQ(s.loss_fraction(), 0.2);
}

TEST(StreamStats, AStreamStartingLateAndReorderedAtTheStart) {
  StreamStats s;
  for (std::uint64_t seq : {1002, 1000, 1001, 1003}) s.Add(seq, 0, 0);
  EXPECT_EQ(s.lost(), 0u);
  EXPECT_EQ(s.reordered(), 2u);
}

TEST(StreamStats, JitterFollowsRfc3550) {
  // Constant transit: no jitter.
  StreamStats flat;
  for (int i = 0; i < 100; ++i) flat.Add(i, i * 1'000'000, i * 1'000'000 + 50'000);
  EXPECT_NEAR(flat.jitter_ns(), 0.0, 1e-9);
  // Transit alternating 50/150 us: |D| = 100 us each time, J converges to 100 us.
  StreamStats alt;
  for (int i = 0; i < 2000; ++i) {
    alt.Add(i, i * 1'000'000, i * 1'000'000 + (i % 2 ? 150'000 : 50'000));
  }
  EXPECT_NEAR(alt.jitter_ns(), 100'000.0, 1.0);
  // The first step from J = 0 is |D| / 16.
  StreamStats one;
  one.Add(1, 0, 50'000);
  one.Add(2, 1'000'000, 1'150'000);
  EXPECT_NEAR(one.jitter_ns(), 100'000.0 / 16.0, 1e-9);
}

TEST(Summary, NearestRankPercentiles) {
  std::vector<std::int64_t> v;
  for (int i = 1000; i >= 1; --i) v.push_back(i * 1000);  // 1..1000 us, reversed
  const Summary s = Summarize(v);
  EXPECT_EQ(s.count, 1000u);
  EXPECT_DOUBLE_EQ(s.p50, 500'000);
  EXPECT_DOUBLE_EQ(s.p90, 900'000);
  EXPECT_DOUBLE_EQ(s.p99, 990'000);
  EXPECT_DOUBLE_EQ(s.p999, 999'000);
  EXPECT_DOUBLE_EQ(s.max, 1'000'000);
  EXPECT_DOUBLE_EQ(s.min, 1'000);
  EXPECT_DOUBLE_EQ(s.mean, 500'500);
  const std::string csv = HistogramCsv(v, 10);
  EXPECT_NE(csv.find("1.000,100.900,100"), std::string::npos) << csv;
  EXPECT_NE(SummaryJson(s).find("\"p99_us\": 990.000"), std::string::npos);
}
