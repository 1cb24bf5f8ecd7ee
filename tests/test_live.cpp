// The live analyzer in one process with telemetry publishers standing in for the nodes: the
// phase labels come from the master's batches, and a master restarted with another scenario
// labels only its own cycles with its labels, also when the first master's cycles are still
// waiting for their slave partners as the new labels arrive.
#include <dds/dds.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "hapnet/analysis/live.hpp"
#include "hapnet/dds/telemetry.hpp"
#include "hapnet/record/recording_csv.hpp"
#include "temp_dir.hpp"

namespace {

using hapnet::control::Side;
using hapnet::link::CycleRecord;

constexpr int kDomain = 226;
constexpr int kAxes = 5;
constexpr const char* kPrefix = "test_live_labels_";
constexpr const char* kConfig =
    "<General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>50"
    "</MaxAutoParticipantIndex><Peers><Peer Address=\"127.0.0.1\"/></Peers></Discovery>";

// Cycle k of a 1 kHz stream, at 1 s + k ms, in phase @p phase.
CycleRecord Cycle(std::uint64_t sequence, std::int64_t k, std::uint8_t phase) {
  CycleRecord r;
  r.sequence = sequence;
  r.sample_time_ns = 1'000'000'000LL + k * 1'000'000LL;
  r.monotonic_time_ns = k * 1'000'000LL;
  r.phase = phase;
  r.coupling_state = 2;
  for (int i = 0; i < kAxes; ++i) {
    r.position_m[i] = 0.01 + 1e-6 * static_cast<double>(k + i);
    r.force_N[i] = 0.2 + 0.01 * i;
  }
  return r;
}

TEST(LiveAnalyzer, LabelsEachMasterSessionsCyclesWithItsOwnPhaseLabels) {
  const dds_entity_t domain = dds_create_domain(kDomain, kConfig);
  ASSERT_GT(domain, 0);
  hapnet::test::TempDir dir;
  hapnet::analysis::LiveOptions o;
  o.dds.domain = kDomain;
  o.dds.topic_prefix = kPrefix;
  o.angles_deg = {-100, 25, 70, 110, 150};
  o.recording = dir.Path("rec.csv");
  o.duration_s = 20.0;  // a bound; the idle stop ends it
  o.idle_stop_s = 1.0;
  o.status_interval_s = 0.0;
  std::atomic<bool> stop{false};
  hapnet::analysis::LiveStats st;
  std::thread analyzer([&] { st = hapnet::analysis::RunLive(o, stop, nullptr); });
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // its readers match first

  hapnet::dds::DdsSettings s;
  s.domain = kDomain;
  s.topic_prefix = kPrefix;
  {
    hapnet::dds::Participant p(s);
    hapnet::dds::TelemetryOptions t;
    // The first master: 100 cycles free, 100 grasp. Then one with another scenario: 200
    // cycles of its only phase, horizontal. The slave's cycles come last, so every master
    // cycle still waits for its partner when the second master's labels arrive.
    {
      hapnet::dds::TelemetryPublisher m1(p, Side::kMaster, kAxes, 1000.0, t, {"free", "grasp"});
      m1.SetSession(11);
      for (int k = 1; k <= 200; ++k) ASSERT_TRUE(m1.Offer(Cycle(k, k, k <= 100 ? 0 : 1)));
      ASSERT_TRUE(m1.Flush(5.0));
    }
    {
      hapnet::dds::TelemetryPublisher m2(p, Side::kMaster, kAxes, 1000.0, t, {"horizontal"});
      m2.SetSession(22);
      for (int k = 1; k <= 200; ++k) ASSERT_TRUE(m2.Offer(Cycle(k, 300 + k, 0)));
      ASSERT_TRUE(m2.Flush(5.0));
    }
    hapnet::dds::TelemetryPublisher slave(p, Side::kSlave, kAxes, 1000.0, t);
    slave.SetSession(33);
    for (int k = 1; k <= 600; ++k) {
      ASSERT_TRUE(slave.Offer(Cycle(k, k, hapnet::link::kNoPhase)));
    }
    ASSERT_TRUE(slave.Flush(5.0));
    analyzer.join();
  }
  dds_delete(domain);

  EXPECT_EQ(st.rows, 400u);
  EXPECT_EQ(st.master_lost, 0u);
  EXPECT_EQ(st.invalid, 0u);
  hapnet::record::RecordingReader reader(o.recording);
  ASSERT_TRUE(reader.has_phase());
  hapnet::record::RecordingRow row;
  std::vector<std::string> labels;
  while (reader.Next(row)) labels.push_back(reader.phase_labels()[row.phase]);
  ASSERT_EQ(labels.size(), 400u);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    const char* want = i < 100 ? "free" : i < 200 ? "grasp" : "horizontal";
    ASSERT_EQ(labels[i], want) << "row " << i + 1;
  }
}

}  // namespace
