// The telemetry path: the ring between the loop and the writer thread, the batch sizes, a batch's
// validation, and records through Cyclone DDS in one process (publisher to subscriber), in order
// and equal value for value, with what a full ring drops counted and missing at the receiver.
#include <dds/dds.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "hapnet.h"
#include "hapnet/dds/telemetry.hpp"

namespace {

using hapnet::dds::TelemetryBatchInfo;
using hapnet::dds::TelemetryOptions;
using hapnet::link::CycleRecord;

TEST(SpscRing, DeliversInOrderRefusesWhenFullAndCountsSize) {
  hapnet::link::SpscRing<int> ring(3);
  EXPECT_EQ(ring.capacity(), 3u);
  EXPECT_EQ(ring.Front(), nullptr);
  EXPECT_TRUE(ring.Push(1));
  EXPECT_TRUE(ring.Push(2));
  EXPECT_TRUE(ring.Push(3));
  EXPECT_FALSE(ring.Push(4));
  EXPECT_EQ(ring.size(), 3u);
  for (int want : {1, 2}) {
    ASSERT_NE(ring.Front(), nullptr);
    EXPECT_EQ(*ring.Front(), want);
    ring.Pop();
  }
  EXPECT_TRUE(ring.Push(5));  // wraps around
  EXPECT_TRUE(ring.Push(6));
  EXPECT_FALSE(ring.Push(7));
  std::vector<int> rest;
  while (ring.Front() != nullptr) {
    rest.push_back(*ring.Front());
    ring.Pop();
  }
  EXPECT_EQ(rest, (std::vector<int>{3, 5, 6}));
  EXPECT_EQ(ring.size(), 0u);
}

TEST(Telemetry, RecordsPerBatchFollowsTheRateAndTheIdlBound) {
  TelemetryOptions o;  // 40 ms a batch
  EXPECT_EQ(hapnet::dds::RecordsPerBatch(o, 10000.0), 400);
  EXPECT_EQ(hapnet::dds::RecordsPerBatch(o, 20000.0), 800);  // the highest rate fits
  EXPECT_EQ(hapnet::dds::RecordsPerBatch(o, 1000.0), 40);
  o.batch_s = 0.01;
  EXPECT_EQ(hapnet::dds::RecordsPerBatch(o, 50.0), 1);  // at least one cycle a batch
  o.batch_s = 0.1;
  EXPECT_EQ(hapnet::dds::RecordsPerBatch(o, 10000.0), 1000);
  EXPECT_THROW(hapnet::dds::RecordsPerBatch(o, 20000.0), std::invalid_argument);
  o.batch_s = 0.0;
  EXPECT_THROW(hapnet::dds::RecordsPerBatch(o, 1000.0), std::invalid_argument);
}

// A batch of two records of 2 axes as a sender builds it.
struct Batch {
  hapnet_msg_TelemetryRecord records[2]{};
  double values[16]{};
  hapnet_msg_TelemetryBatch b{};
  Batch() {
    b.side = 1;
    b.axes = 2;
    b.records = {2, 2, records, false};
    b.axis_values = {16, 16, values, false};
    records[0].sequence_number = 7;
    records[1].sequence_number = 8;
    records[0].phase = records[1].phase = hapnet::link::kNoPhase;
  }
};

TEST(Telemetry, ValidateNamesWhatIsWrongWithABatch) {
  Batch ok;
  EXPECT_EQ(hapnet::dds::ValidateTelemetryBatch(ok.b, 1, 2), "");
  EXPECT_EQ(hapnet::dds::ValidateTelemetryBatch(ok.b, 0, 2), "side 1, expected 0");
  EXPECT_EQ(hapnet::dds::ValidateTelemetryBatch(ok.b, 1, 5), "2 axes, expected 5");
  Batch short_values;
  short_values.b.axis_values._length = 15;
  EXPECT_EQ(hapnet::dds::ValidateTelemetryBatch(short_values.b, 1, 2),
            "15 axis values for 2 records of 2 axes (expected 16)");
  Batch nan;
  nan.values[8 + 5] = std::numeric_limits<double>::quiet_NaN();  // record 2: force of axis 2
  EXPECT_EQ(hapnet::dds::ValidateTelemetryBatch(nan.b, 1, 2),
            "non-finite force of axis 2 in record 2");
  Batch order;
  order.records[1].sequence_number = 7;
  EXPECT_EQ(hapnet::dds::ValidateTelemetryBatch(order.b, 1, 2),
            "record sequence numbers not increasing at record 2");
  Batch empty;
  empty.b.records._length = 0;
  empty.b.axis_values._length = 0;
  EXPECT_EQ(hapnet::dds::ValidateTelemetryBatch(empty.b, 1, 2), "no records");
  // Phase indices need labels, and labels must be fit for a CSV cell.
  Batch unnamed;
  unnamed.records[1].phase = 0;
  EXPECT_EQ(hapnet::dds::ValidateTelemetryBatch(unnamed.b, 1, 2),
            "phase 0 in record 2 has no label (0 labels)");
  char labels[2][32] = {"free", "grasp"};
  Batch named;
  named.records[0].phase = 1;
  named.records[1].phase = hapnet::link::kNoPhase;
  named.b.phase_labels = {2, 2, labels, false};
  EXPECT_EQ(hapnet::dds::ValidateTelemetryBatch(named.b, 1, 2), "");
  named.records[0].phase = 2;
  EXPECT_EQ(hapnet::dds::ValidateTelemetryBatch(named.b, 1, 2),
            "phase 2 in record 1 has no label (2 labels)");
  named.records[0].phase = 1;
  std::strcpy(labels[1], "gr,asp");
  EXPECT_EQ(hapnet::dds::ValidateTelemetryBatch(named.b, 1, 2),
            "phase label 2 'gr,asp' has a character other than a letter, a digit, '_' or '-'");
  labels[1][0] = '\0';
  EXPECT_EQ(hapnet::dds::ValidateTelemetryBatch(named.b, 1, 2), "phase label 2 is empty");
  std::memset(labels[1], 'x', 32);  // no terminating NUL within the bound
  EXPECT_EQ(hapnet::dds::ValidateTelemetryBatch(named.b, 1, 2),
            "phase label 2 'xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx' is longer than 31 characters");
}

TEST(Telemetry, PhaseLabelsProblemNamesTheLabelAndTheBound) {
  using hapnet::dds::PhaseLabelsProblem;
  EXPECT_EQ(PhaseLabelsProblem({}), "");
  EXPECT_EQ(PhaseLabelsProblem({"free", "grasp", "pinch_2", "re-lease"}), "");
  EXPECT_EQ(PhaseLabelsProblem({"free", "a b"}),
            "phase label 2 'a b' has a character other than a letter, a digit, '_' or '-'");
  EXPECT_EQ(PhaseLabelsProblem({std::string(32, 'y')}),
            "phase label 1 '" + std::string(32, 'y') + "' is longer than 31 characters");
  EXPECT_EQ(PhaseLabelsProblem(std::vector<std::string>(65, "free")),
            "65 phases, more than the 64 a telemetry batch names");
  EXPECT_EQ(PhaseLabelsProblem(std::vector<std::string>(64, "free")), "");
}

constexpr const char* kConfig =
    "<General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces>"
    "<AllowMulticast>false</AllowMulticast></General>"
    "<Discovery><ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>50"
    "</MaxAutoParticipantIndex><Peers><Peer Address=\"127.0.0.1\"/></Peers></Discovery>";

CycleRecord RecordOf(std::uint64_t k, int axes) {
  CycleRecord r;
  r.sequence = k;
  r.sample_time_ns = 1'000'000'000LL + static_cast<std::int64_t>(k) * 100'000;
  r.monotonic_time_ns = static_cast<std::int64_t>(k) * 100'000;
  r.status = static_cast<std::uint32_t>(k % 7);
  r.phase = static_cast<std::uint8_t>(k % 5);
  r.coupling_state = 2;
  r.coupling = 1.0 / static_cast<double>(k);
  r.mediation = 0.25;
  r.last_round_trip_ns = 80'000 + static_cast<std::int64_t>(k);
  r.peer_age_s = 1e-4F;
  for (int i = 0; i < axes; ++i) {
    const double x = static_cast<double>(k) * 1e-7 + i;
    r.position_m[i] = 0.01 + x * 1e-3;
    r.velocity_m_per_s[i] = -x;
    r.force_N[i] = std::sin(x);
    r.current_A[i] = x * 1e-2;
  }
  return r;
}

// Publisher and subscriber in one process on a domain of this test's own.
struct Path {
  explicit Path(double queue_s) {
    domain_ = dds_create_domain(227, kConfig);
    hapnet::dds::DdsSettings s;
    s.domain = 227;
    s.topic_prefix = "test_telemetry_";
    participant = std::make_unique<hapnet::dds::Participant>(s);
    subscriber = std::make_unique<hapnet::dds::TelemetrySubscriber>(
        *participant, hapnet::control::Side::kSlave, kAxes, 1000);
    TelemetryOptions o;
    o.queue_s = queue_s;
    publisher = std::make_unique<hapnet::dds::TelemetryPublisher>(
        *participant, hapnet::control::Side::kSlave, kAxes, 1000.0, o, kLabels);
    publisher->SetSession(4242);
  }
  ~Path() {
    publisher.reset();
    subscriber.reset();
    participant.reset();
    dds_delete(domain_);
  }
  // Everything received, in order, until @p n records or 5 s.
  std::vector<CycleRecord> Receive(std::size_t n, std::vector<TelemetryBatchInfo>* infos) {
    std::vector<CycleRecord> got;
    const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (got.size() < n && std::chrono::steady_clock::now() < until) {
      subscriber->Take([&](const TelemetryBatchInfo& b, const CycleRecord& r) {
        if (infos != nullptr &&
            (infos->empty() || infos->back().batch_sequence != b.batch_sequence)) {
          infos->push_back(b);
          // The labels point into the received batch: kept as text.
          labels.emplace_back(b.phase_labels, b.phase_labels + b.phase_label_count);
        }
        got.push_back(r);
      });
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return got;
  }
  static constexpr int kAxes = 3;
  inline static const std::vector<std::string> kLabels = {"free", "grasp", "horizontal", "vertical",
                                                          "release"};
  std::vector<std::vector<std::string>> labels;  // each batch's phase labels
  dds_entity_t domain_;
  std::unique_ptr<hapnet::dds::Participant> participant;
  std::unique_ptr<hapnet::dds::TelemetrySubscriber> subscriber;
  std::unique_ptr<hapnet::dds::TelemetryPublisher> publisher;
};

TEST(Telemetry, EveryRecordArrivesInOrderValueForValue) {
  Path p(2.0);
  constexpr int kRecords = 1000;  // 1 s at 1 kHz, in batches of 10
  for (int k = 1; k <= kRecords; ++k) {
    ASSERT_TRUE(p.publisher->Offer(RecordOf(static_cast<std::uint64_t>(k), Path::kAxes)));
    if (k % 100 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(p.publisher->Flush(2.0));
  std::vector<TelemetryBatchInfo> infos;
  const std::vector<CycleRecord> got = p.Receive(kRecords, &infos);
  ASSERT_EQ(got.size(), static_cast<std::size_t>(kRecords));
  for (int k = 1; k <= kRecords; ++k) {
    const CycleRecord want = RecordOf(static_cast<std::uint64_t>(k), Path::kAxes);
    const CycleRecord& r = got[static_cast<std::size_t>(k - 1)];
    ASSERT_EQ(r.sequence, want.sequence);
    EXPECT_EQ(r.sample_time_ns, want.sample_time_ns);
    EXPECT_EQ(r.monotonic_time_ns, want.monotonic_time_ns);
    EXPECT_EQ(r.status, want.status);
    EXPECT_EQ(r.phase, want.phase);
    EXPECT_EQ(r.coupling, want.coupling);
    EXPECT_EQ(r.last_round_trip_ns, want.last_round_trip_ns);
    EXPECT_EQ(r.peer_age_s, want.peer_age_s);
    for (int i = 0; i < Path::kAxes; ++i) {
      EXPECT_EQ(r.position_m[i], want.position_m[i]);  // bit for bit
      EXPECT_EQ(r.velocity_m_per_s[i], want.velocity_m_per_s[i]);
      EXPECT_EQ(r.force_N[i], want.force_N[i]);
      EXPECT_EQ(r.current_A[i], want.current_A[i]);
    }
    EXPECT_EQ(r.position_m[Path::kAxes], 0.0);  // beyond N: not sent, 0
  }
  ASSERT_FALSE(infos.empty());
  for (std::size_t i = 0; i < infos.size(); ++i) {
    EXPECT_EQ(infos[i].batch_sequence, i + 1);
    EXPECT_EQ(infos[i].session_id, 4242u);
    EXPECT_EQ(infos[i].side, 1);
    EXPECT_EQ(infos[i].dropped_records, 0u);
    EXPECT_LE(infos[i].records, 1000);
    EXPECT_EQ(p.labels[i], Path::kLabels) << "batch " << i + 1;
  }
  const hapnet::link::TelemetryCounters c = p.publisher->counters();
  EXPECT_EQ(c.offered, static_cast<std::uint64_t>(kRecords));
  EXPECT_EQ(c.written, static_cast<std::uint64_t>(kRecords));
  EXPECT_EQ(c.dropped, 0u);
  EXPECT_EQ(c.errors, 0u);
  EXPECT_EQ(c.batches, infos.size());
  EXPECT_EQ(c.queue_capacity, 2000u);  // 2 s at 1 kHz
  EXPECT_EQ(p.subscriber->invalid(), 0u);
}

TEST(Telemetry, AFullRingDropsCountedAndTheGapIsWhatWasDropped) {
  Path p(0.05);  // 50 records at 1 kHz
  constexpr int kRecords = 5000;
  int refused = 0;
  for (int k = 1; k <= kRecords; ++k) {
    if (!p.publisher->Offer(RecordOf(static_cast<std::uint64_t>(k), Path::kAxes))) ++refused;
  }
  EXPECT_TRUE(p.publisher->Flush(2.0));
  const hapnet::link::TelemetryCounters c = p.publisher->counters();
  EXPECT_GT(c.dropped, 0u);  // 5000 offers at once cannot fit a ring of 50
  EXPECT_EQ(c.dropped, static_cast<std::uint64_t>(refused));
  EXPECT_EQ(c.offered, static_cast<std::uint64_t>(kRecords));
  EXPECT_EQ(c.written + c.dropped, c.offered);
  EXPECT_LE(c.queue_high_water, 50u);
  std::vector<TelemetryBatchInfo> infos;
  const std::vector<CycleRecord> got = p.Receive(c.written, &infos);
  ASSERT_EQ(got.size(), c.written);
  std::uint64_t gaps = 0;
  for (std::size_t i = 1; i < got.size(); ++i) gaps += got[i].sequence - got[i - 1].sequence - 1;
  gaps += got.front().sequence - 1 + (kRecords - got.back().sequence);
  EXPECT_EQ(gaps, c.dropped);
  ASSERT_FALSE(infos.empty());
  EXPECT_LE(infos.back().dropped_records, c.dropped);  // what the sender had dropped by then
}

}  // namespace
