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

#include <filesystem>
#include <fstream>
#include <sstream>

#include "hapnet/latency/report.hpp"

TEST(Report, KnownAnswersFromASyntheticRecording) {
  const auto dir = std::filesystem::temp_directory_path() / "hapnet-latency-report-test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "m.csv").string();
  {
    std::ofstream f(path);
    f << "# side: master\n# host: h\n# rate_hz: 1000\n# mode: standalone\n"
      << "peer_seq,echo_seq,t1_ns,t2_ns,t3_ns,t4_ns,rtt_ns\n";
    // 100 samples; 10 and 20 lost; 30 out as 31,30; 40 duplicated.
    std::vector<int> seqs;
    for (int i = 1; i <= 100; ++i) {
      if (i == 10 || i == 20) continue;
      if (i == 30) {
        seqs.push_back(31);
        seqs.push_back(30);
        ++i;
        continue;
      }
      seqs.push_back(i);
      if (i == 40) seqs.push_back(40);
    }
    for (int s : seqs) {
      const long long t1 = s * 1'000'000LL;
      const long long t2 = t1 + 40'000;   // 40 us out
      const long long t3 = t2 + 300'000;  // held 300 us
      const long long t4 = t3 + 60'000;   // 60 us back
      f << s << ',' << s << ',' << t1 << ',' << t2 << ',' << t3 << ',' << t4 << ',' << 100'000
        << '\n';
    }
  }
  hapnet::latency::ReportOptions o;
  o.inputs = {path};
  o.output_dir = (dir / "out").string();
  const std::string text = hapnet::latency::WriteReport(o);
  std::ifstream j(o.output_dir + "/latency.json");
  std::stringstream js;
  js << j.rdbuf();
  const std::string json = js.str();
  EXPECT_NE(json.find("\"lost\": 2,"), std::string::npos) << json;
  EXPECT_NE(json.find("\"duplicates\": 1,"), std::string::npos) << json;
  EXPECT_NE(json.find("\"reordered\": 1,"), std::string::npos) << json;
  EXPECT_NE(json.find("\"round_trip\": {\"count\": 99, \"mean_us\": 100.000, \"p50_us\": 100.000"),
            std::string::npos)
      << json;
  EXPECT_NE(json.find("\"one_way_master_to_peer\": {\"count\": 99, \"mean_us\": 40.000"),
            std::string::npos)
      << json;
  EXPECT_NE(json.find("\"one_way_peer_to_master\": {\"count\": 99, \"mean_us\": 60.000"),
            std::string::npos)
      << json;
  EXPECT_NE(text.find("One-way delays: shown"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(o.output_dir + "/latency-percentiles.csv"));
  EXPECT_TRUE(std::filesystem::exists(o.output_dir + "/rtt-histogram-master.csv"));
  std::filesystem::remove_all(dir);
}

TEST(Report, RefusesBadRecordingsNamingFileAndLine) {
  const auto dir = std::filesystem::temp_directory_path() / "hapnet-latency-bad-test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "bad.csv").string();
  std::ofstream(path) << "peer_seq,echo_seq,t1_ns,t2_ns,t3_ns,t4_ns,rtt_ns\n1,1,2,3,x,5,6\n";
  hapnet::latency::ReportOptions o;
  o.inputs = {path};
  o.output_dir = (dir / "out").string();
  try {
    hapnet::latency::WriteReport(o);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv:2:5: not an integer: 'x'"), std::string::npos)
        << e.what();
  }
  std::filesystem::remove_all(dir);
}
