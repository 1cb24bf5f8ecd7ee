// Node pieces: the coupling supervisor, sequence tracking, the lock-free mailboxes, the loop
// timer, node configs, and a whole node cycle without allocation.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <limits>
#include <thread>

#include "alloc_counter.hpp"
#include "hapnet/app/node_main.hpp"
#include "hapnet/config/yaml_reader.hpp"
#include "hapnet/link/delay_line.hpp"
#include "hapnet/link/delay_variation.hpp"
#include "hapnet/link/in_process_link.hpp"
#include "hapnet/link/peer_inbox.hpp"
#include "hapnet/link/sequence.hpp"
#include "hapnet/node/bilateral_node.hpp"
#include "hapnet/node/node_config.hpp"
#include "hapnet/node/realtime.hpp"
#include "hapnet/sim/recorder.hpp"
#include "hapnet/sim/simulated_drive.hpp"
#include "temp_dir.hpp"

using namespace hapnet;
using namespace hapnet::node;
using namespace hapnet::control;
using namespace hapnet::link;

namespace {

const std::string kConfigDir = std::string(HAPNET_SCENARIO_DIR) + "/../config";

// A node owns its link; tests keep the in-process pair and hand each node a view of one end.
class LinkEnd final : public PeerLink {
 public:
  explicit LinkEnd(PeerLink& end) : end_(end) {}
  bool Publish(const PeerSample& s, std::int64_t m, std::int64_t r) noexcept override {
    return !cut && end_.Publish(s, m, r);
  }
  int Receive(Arrival* out, int max) noexcept override { return cut ? 0 : end_.Receive(out, max); }
  LinkCounters counters() const noexcept override { return end_.counters(); }
  bool cut = false;  ///< Nothing passes (a cable pulled).

 private:
  PeerLink& end_;
};

// These tests step the nodes by hand at 1 ms; the shipped configs run at 10 kHz.
NodeConfig At1kHz(NodeConfig c) {
  c.rate_hz = 1000.0;
  c.control.period_s = 1e-3;
  return c;
}

SupervisorInput Fresh(double t, bool new_sample = true) {
  SupervisorInput in;
  in.t_s = t;
  in.have_peer = true;
  in.peer_age_s = 0.001;
  in.since_arrival_s = 0.001;
  in.new_peer_sample = new_sample;
  return in;
}

// A steady stream of samples @p age_s old that arrived @p since_arrival_s ago (node time t).
SupervisorInput Stream(double t, double age_s, double since_arrival_s = 0.0) {
  SupervisorInput in = Fresh(t, since_arrival_s == 0.0);
  in.peer_age_s = age_s;
  in.since_arrival_s = since_arrival_s;
  return in;
}

}  // namespace

TEST(Supervisor, WaitsThenRampsInSoftlyThenCouples) {
  WatchdogConfig c;
  c.ramp_in_s = 1.0;
  CouplingSupervisor s(c);
  SupervisorInput none;
  none.t_s = 0.0;
  EXPECT_EQ(s.Step(none).state, CouplingState::kWaiting);
  EXPECT_EQ(s.Step(none).bilateral_weight, 0.0);
  SupervisorOutput o = s.Step(Fresh(0.5));
  EXPECT_TRUE(o.started_ramp_in);
  EXPECT_EQ(o.bilateral_weight, 0.0);  // no jump at the first coupled cycle
  o = s.Step(Fresh(1.0));
  EXPECT_NEAR(o.bilateral_weight, 0.5, 1e-12);  // smoothstep at half way
  o = s.Step(Fresh(1.5));
  EXPECT_TRUE(o.became_coupled);
  EXPECT_EQ(o.bilateral_weight, 1.0);
}

// A sample whose time on the way is not known yet (no round trip measured) may be older than it
// looks: waiting (and safe) are left only once it is known.
TEST(Supervisor, NeverStartsToCoupleOnSamplesOfUnknownAge) {
  WatchdogConfig c;
  c.recouple_after_samples = 1;
  CouplingSupervisor s(c);
  SupervisorInput unknown = Fresh(0.1);
  unknown.peer_age_known = false;
  for (int k = 0; k < 100; ++k) {
    unknown.t_s = 0.1 + 1e-3 * k;
    ASSERT_EQ(s.Step(unknown).state, CouplingState::kWaiting);
  }
  EXPECT_TRUE(s.Step(Fresh(0.2)).started_ramp_in);
  SupervisorInput late = Fresh(0.3);
  late.peer_age_s = late.since_arrival_s = 1.0;
  EXPECT_TRUE(s.Step(late).entered_safe);
  unknown.t_s = 0.4;
  EXPECT_EQ(s.Step(unknown).state, CouplingState::kSafe);
  EXPECT_TRUE(s.Step(Fresh(0.5)).started_ramp_in);
}

// Samples that keep arriving, of known age, but older than max_delay_s (a one-way delay above
// it): the node keeps waiting and says why, once, and still couples when they become young.
TEST(Supervisor, SaysWhenThePeersSamplesArriveTooOld) {
  WatchdogConfig c;
  c.peer_timeout_s = 0.05;
  c.max_delay_s = 0.3;
  CouplingSupervisor s(c);
  SupervisorInput old = Fresh(0.1);
  old.peer_age_s = 0.301;
  old.peer_age_known = false;  // before the first round trip: plain waiting
  SupervisorOutput o = s.Step(old);
  EXPECT_EQ(o.state, CouplingState::kWaiting);
  EXPECT_EQ(o.reason, SafeReason::kWaitingForPeer);
  EXPECT_FALSE(o.reason_changed);
  old.peer_age_known = true;
  old.new_peer_sample = false;  // no sample this cycle: nothing arrived too old yet
  EXPECT_EQ(s.Step(old).reason, SafeReason::kWaitingForPeer);
  old.new_peer_sample = true;
  o = s.Step(old);
  EXPECT_EQ(o.state, CouplingState::kWaiting);
  EXPECT_EQ(o.reason, SafeReason::kPeerTooOld);
  EXPECT_TRUE(o.reason_changed);
  EXPECT_EQ(o.bilateral_weight, 0.0);
  EXPECT_STREQ(control::SafeReasonName(o.reason), "peer samples too old");
  for (int k = 0; k < 50; ++k) {
    old.t_s = 0.2 + 1e-3 * k;
    o = s.Step(old);
    ASSERT_FALSE(o.reason_changed) << "reported once, not every cycle";
    ASSERT_EQ(o.state, CouplingState::kWaiting);
  }
  o = s.Step(Fresh(0.3));
  EXPECT_TRUE(o.started_ramp_in);
  EXPECT_EQ(o.reason, SafeReason::kNone);
}

// The inbox knows a sample's age once an echo gave a round trip, or after
// kAgeUnknownLimitNs of samples from a peer that never echoes.
TEST(PeerInbox, KnowsTheAgeOnceARoundTripIsMeasuredOrAfterTheLimit) {
  for (const bool echoes : {true, false}) {
    SCOPED_TRACE(echoes ? "a peer that echoes" : "a peer that never echoes");
    PeerInbox inbox(control::Side::kMaster, 2, Impairment{}, 1000.0);
    const std::int64_t t0 = 5'000'000'000;
    EXPECT_FALSE(inbox.AgeKnown(t0));
    for (std::uint64_t k = 1; k <= 3; ++k) inbox.NoteSent(k, t0 + 1'000'000 * (k - 1), 0);
    Arrival a;
    a.sample.side = 1;
    a.sample.axes = 2;
    a.sample.session_id = 7;
    a.sample.sequence = 1;
    a.sample.monotonic_time_ns = t0;
    a.rx_monotonic_ns = t0 + 60'000'000;  // 60 ms on the way
    inbox.Offer(a);
    inbox.Update(a.rx_monotonic_ns);
    ASSERT_TRUE(inbox.have_peer());
    EXPECT_FALSE(inbox.AgeKnown(a.rx_monotonic_ns)) << "no round trip yet";
    EXPECT_FALSE(inbox.View(a.rx_monotonic_ns, true).age_known);
    a.sample.sequence = 2;
    a.sample.echo_sequence = echoes ? 1 : 0;  // our sample 1, sent at t0
    a.sample.echo_hold_ns = 0;
    a.rx_monotonic_ns = t0 + 120'000'000;
    inbox.Offer(a);
    inbox.Update(a.rx_monotonic_ns);
    EXPECT_EQ(inbox.AgeKnown(a.rx_monotonic_ns), echoes);
    if (echoes) {
      EXPECT_GE(inbox.AgeS(a.rx_monotonic_ns), 0.059) << "half the 120 ms round trip";
    }
    const std::int64_t later = t0 + 60'000'000 + kAgeUnknownLimitNs;
    EXPECT_TRUE(inbox.AgeKnown(later));
  }
}

TEST(Supervisor, PeerTimeoutGoesSafeInTheFirstLateCycleAndRecouplesSoftly) {
  WatchdogConfig c;
  c.peer_timeout_s = 0.05;
  c.ramp_in_s = 0.1;
  c.recouple_after_samples = 3;
  CouplingSupervisor s(c);
  s.Step(Fresh(0.0));
  s.Step(Fresh(0.2));
  ASSERT_EQ(s.state(), CouplingState::kCoupled);
  SupervisorInput late = Fresh(0.3, false);
  late.peer_age_s = late.since_arrival_s = 0.050;  // exactly at the timeout: still live
  EXPECT_EQ(s.Step(late).state, CouplingState::kCoupled);
  late.peer_age_s = late.since_arrival_s = 0.051;
  SupervisorOutput o = s.Step(late);
  EXPECT_TRUE(o.entered_safe);
  EXPECT_EQ(o.reason, SafeReason::kPeerTimeout);
  EXPECT_EQ(o.safe_progress, 0.0);
  // Two fresh samples are not enough, the third re-couples through a new ramp.
  EXPECT_EQ(s.Step(Fresh(0.4)).state, CouplingState::kSafe);
  EXPECT_EQ(s.Step(Fresh(0.401)).state, CouplingState::kSafe);
  o = s.Step(Fresh(0.402));
  EXPECT_TRUE(o.started_ramp_in);
  EXPECT_EQ(o.bilateral_weight, 0.0);
}

// A long but steady link: every sample is 120 ms old (above the 50 ms timeout), but one arrives
// every cycle. Liveness goes by the gap between arrivals, the age against max_delay_s (0.3 s):
// it couples and stays coupled (before max_delay_s it waited, kPeerTooOld, for ever).
TEST(Supervisor, ASteadyStreamOfOldSamplesCouples) {
  WatchdogConfig c;  // the defaults: peer_timeout_s 0.05, max_delay_s 0.3
  c.ramp_in_s = 0.1;
  ASSERT_DOUBLE_EQ(c.peer_timeout_s, 0.05);
  ASSERT_DOUBLE_EQ(c.max_delay_s, 0.3);
  CouplingSupervisor s(c);
  SupervisorOutput o = s.Step(Stream(0.0, 0.120));
  EXPECT_TRUE(o.started_ramp_in);
  int coupled_at = -1;
  for (int k = 1; k <= 1000; ++k) {
    o = s.Step(Stream(k / 1000.0, 0.120));
    ASSERT_FALSE(o.entered_safe) << "cycle " << k;
    ASSERT_NE(o.reason, SafeReason::kPeerTooOld) << "cycle " << k;
    if (o.became_coupled) coupled_at = k;
  }
  EXPECT_EQ(coupled_at, 100) << "after ramp_in_s";
  EXPECT_EQ(s.state(), CouplingState::kCoupled);
}

// The same 120 ms-old stream stops arriving: the side stays coupled while the gap since the
// last arrival is at most peer_timeout_s, and goes safe (peer timeout) in the first cycle past
// it, 51 ms on at 1 kHz, long before the age (171 ms) reaches max_delay_s.
TEST(Supervisor, ArrivalsThatStopGoSafeInTheFirstCycleTheGapExceedsTheTimeout) {
  WatchdogConfig c;
  c.ramp_in_s = 0.01;
  CouplingSupervisor s(c);
  int k = 0;
  for (; k < 100; ++k) s.Step(Stream(k / 1000.0, 0.120));
  ASSERT_EQ(s.state(), CouplingState::kCoupled);
  const int last_arrival = k - 1;
  int safe_at = -1, entries = 0;
  for (int gap = 1; gap <= 200; ++gap) {
    const SupervisorOutput o =
        s.Step(Stream((last_arrival + gap) / 1000.0, 0.120 + gap / 1000.0, gap / 1000.0));
    if (o.entered_safe) {
      ++entries;
      safe_at = gap;
      EXPECT_EQ(o.reason, SafeReason::kPeerTimeout);
    }
    if (gap <= 50) {
      ASSERT_EQ(o.state, CouplingState::kCoupled) << "gap " << gap << " ms";
    }
  }
  EXPECT_EQ(safe_at, 51) << "the first cycle whose gap exceeds 50 ms";
  EXPECT_EQ(entries, 1);
  EXPECT_EQ(s.reason(), SafeReason::kPeerTimeout) << "still the timeout once the age is 320 ms";
}

// Samples older than max_delay_s: waiting stays waiting (kPeerTooOld, said once); a coupled side
// whose samples grow too old while they still arrive every cycle goes safe with kPeerTooOld (not
// the timeout: the link is live), and re-couples through a new ramp after
// recouple_after_samples young samples.
TEST(Supervisor, SamplesOlderThanTheLargestDelayNeverCoupleAndMakeACoupledSideSafe) {
  WatchdogConfig c;
  c.max_delay_s = 0.3;
  c.ramp_in_s = 0.01;
  c.recouple_after_samples = 5;
  CouplingSupervisor waiting(c);
  int reported = 0;
  for (int k = 0; k < 500; ++k) {
    const SupervisorOutput o = waiting.Step(Stream(k / 1000.0, 0.301));
    ASSERT_EQ(o.state, CouplingState::kWaiting) << "cycle " << k;
    ASSERT_EQ(o.bilateral_weight, 0.0);
    if (o.reason_changed) ++reported;
  }
  EXPECT_EQ(waiting.reason(), SafeReason::kPeerTooOld);
  EXPECT_EQ(reported, 1);
  EXPECT_TRUE(waiting.Step(Stream(0.5, 0.300)).started_ramp_in) << "exactly at the limit: young";

  CouplingSupervisor s(c);
  int k = 0;
  for (; k < 100; ++k) s.Step(Stream(k / 1000.0, 0.120));
  ASSERT_EQ(s.state(), CouplingState::kCoupled);
  EXPECT_EQ(s.Step(Stream(k++ / 1000.0, 0.300)).state, CouplingState::kCoupled);
  SupervisorOutput o = s.Step(Stream(k++ / 1000.0, 0.301));
  EXPECT_TRUE(o.entered_safe);
  EXPECT_EQ(o.reason, SafeReason::kPeerTooOld);
  EXPECT_STREQ(control::SafeReasonName(o.reason), "peer samples too old");
  for (int n = 0; n < 50; ++n) {
    o = s.Step(Stream(k++ / 1000.0, 0.400));
    ASSERT_EQ(o.state, CouplingState::kSafe);
    ASSERT_FALSE(o.entered_safe) << "one entry";
  }
  int cycles = 1;
  while (!s.Step(Stream(k++ / 1000.0, 0.120)).started_ramp_in && cycles < 100) ++cycles;
  EXPECT_EQ(cycles, 5) << "recouple_after_samples young samples";
}

// The inbox's view through a 60 ms emulated delay (the peer echoes, so the round trip, 120 ms,
// is known): each cycle's delivery makes since_arrival_s 0 while the age is the 60 ms transit;
// once the peer falls silent, since_arrival_s counts from the last delayed arrival, 1 ms a
// cycle, and a default supervisor fed from the view stays coupled until it passes 50 ms.
TEST(PeerInbox, ViewGivesTheTimeSinceTheNewestArrivalBehindAnEmulatedDelay) {
  Impairment delay;
  delay.delay_s = 0.060;
  PeerInbox inbox(control::Side::kMaster, 2, delay, 1000.0);
  WatchdogConfig wc;
  wc.ramp_in_s = 0.05;
  CouplingSupervisor sup(wc);
  const std::int64_t t0 = 10'000'000'000, ms = 1'000'000;
  const int silent_from = 1000;  // the peer's last sample leaves at t0 + 999 ms
  int last_delivery = -1, safe_at = -1;
  for (int k = 0; k < 1200; ++k) {
    const std::int64_t now = t0 + k * ms;
    inbox.NoteSent(static_cast<std::uint64_t>(k + 1), now, 0);
    if (k < silent_from) {
      Arrival a;
      a.sample.side = 1;
      a.sample.axes = 2;
      a.sample.session_id = 9;
      a.sample.sequence = static_cast<std::uint64_t>(k + 1);
      a.sample.monotonic_time_ns = now;
      // The peer answers our sample that reached it 60 ms ago, at once: a 120 ms round trip.
      a.sample.echo_sequence = k >= 60 ? static_cast<std::uint64_t>(k - 60 + 1) : 0;
      a.rx_monotonic_ns = now;
      inbox.Offer(a);
    }
    const bool delivered = inbox.Update(now);
    const PeerView v = inbox.View(now, delivered);
    if (k < 60) {
      ASSERT_EQ(v.state, nullptr) << "nothing through the 60 ms delay yet, cycle " << k;
      EXPECT_EQ(v.since_arrival_s, 1e9);
      continue;
    }
    if (delivered) last_delivery = k;
    EXPECT_EQ(delivered, k < silent_from + 60) << "cycle " << k;
    EXPECT_NEAR(v.since_arrival_s, (k - last_delivery) * 1e-3, 1e-12) << "cycle " << k;
    if (k >= 200) {
      ASSERT_TRUE(v.age_known);
      EXPECT_NEAR(v.age_s - v.since_arrival_s, 0.060, 1e-6) << "half the round trip";
    }
    SupervisorInput in;
    in.t_s = k * 1e-3;
    in.have_peer = v.state != nullptr;
    in.peer_age_s = v.age_s;
    in.since_arrival_s = v.since_arrival_s;
    in.peer_age_known = v.age_known;
    in.new_peer_sample = v.new_sample;
    if (sup.Step(in).entered_safe && safe_at < 0) safe_at = k;
    if (k == silent_from) {
      EXPECT_EQ(sup.state(), CouplingState::kCoupled);
    }
  }
  EXPECT_EQ(last_delivery, silent_from + 59);
  EXPECT_EQ(safe_at, last_delivery + 51);
  EXPECT_EQ(sup.reason(), SafeReason::kPeerTimeout);
}

// The statistics measure a timeout's detection from the last arrival (the liveness check), not
// from the sample's age, and report both limits.
TEST(Telemetry, MeasuresDetectionFromTheLastArrivalAndReportsBothLimits) {
  Telemetry tm(RunInfo{"master", 1000.0, 2, 0.05, 0.3, false});
  control::CycleResult r;
  r.supervisor.state = CouplingState::kSafe;
  r.supervisor.reason = SafeReason::kPeerTimeout;
  r.supervisor.entered_safe = true;
  // A 120 ms-old stream whose arrivals stopped 51 ms ago; the cycle woke 0.1 ms late.
  tm.OnCycle(r, 1.0, 0.171, 0.051, true, 100'000, 5'000'000'000);
  EXPECT_NEAR(tm.stats().max_safe_detection_s, 0.0509, 1e-12);
  EXPECT_EQ(tm.stats().stale_cycles, 1u);
  r.supervisor.reason = SafeReason::kPeerTooOld;  // not a detection of a cut
  tm.OnCycle(r, 1.1, 0.9, 0.2, true, 0, 5'100'000'000);
  EXPECT_NEAR(tm.stats().max_safe_detection_s, 0.0509, 1e-12);
  std::vector<NodeEvent> events;
  tm.DrainEvents([&](const NodeEvent& e) { events.push_back(e); });
  ASSERT_EQ(events.size(), 2u);
  EXPECT_DOUBLE_EQ(events[0].since_arrival_s, 0.051);
  EXPECT_DOUBLE_EQ(events[0].peer_age_s, 0.171);
  const auto j =
      nlohmann::json::parse(tm.Json(CouplingState::kSafe, SafeReason::kPeerTimeout, "", 0));
  EXPECT_DOUBLE_EQ(j.at("peer_timeout_ms").get<double>(), 50.0);
  EXPECT_DOUBLE_EQ(j.at("max_delay_ms").get<double>(), 300.0);
  EXPECT_NEAR(j.at("max_safe_detection_ms").get<double>(), 50.9, 1e-9);
  EXPECT_DOUBLE_EQ(j.at("events").at(0).at("since_arrival_ms").get<double>(), 51.0);
}

TEST(Supervisor, DriveFaultAndNonFiniteCommandsLatch) {
  CouplingSupervisor s(WatchdogConfig{});
  s.Step(Fresh(0.0));
  SupervisorInput f = Fresh(0.01);
  f.drive_fault = true;
  SupervisorOutput o = s.Step(f);
  EXPECT_TRUE(o.entered_safe);
  EXPECT_EQ(o.reason, SafeReason::kDriveFault);
  for (int k = 0; k < 100; ++k)
    EXPECT_EQ(s.Step(Fresh(0.02 + k * 0.001)).state, CouplingState::kSafe);
  CouplingSupervisor t(WatchdogConfig{});
  SupervisorInput nf = Fresh(0.0);
  nf.non_finite_command = true;
  EXPECT_EQ(t.Step(nf).reason, SafeReason::kNonFiniteCommand);
}

TEST(Supervisor, SafeRampProgressesOverSafeRampTime) {
  WatchdogConfig c;
  c.safe_ramp_s = 0.02;
  CouplingSupervisor s(c);
  s.Step(Fresh(0.0));
  SupervisorInput late = Fresh(1.0, false);
  late.peer_age_s = late.since_arrival_s = 1.0;
  s.Step(late);
  late.t_s = 1.01;
  EXPECT_NEAR(s.Step(late).safe_progress, 0.5, 1e-12);
  late.t_s = 1.03;
  EXPECT_EQ(s.Step(late).safe_progress, 1.0);
}

TEST(PeerSequenceTracker, CountsLossDuplicatesReorderingAndRestarts) {
  PeerSequenceTracker t;
  using V = PeerSequenceTracker::Verdict;
  const std::int64_t ms = 1'000'000;
  EXPECT_EQ(t.Offer(7, 1, 0), V::kAccepted);
  EXPECT_EQ(t.Offer(7, 2, ms), V::kAccepted);
  EXPECT_EQ(t.Offer(7, 5, 4 * ms), V::kAccepted);  // 3 and 4 lost
  EXPECT_EQ(t.Offer(7, 5, 4 * ms), V::kDuplicate);
  EXPECT_EQ(t.Offer(7, 4, 4 * ms), V::kOutOfOrder);
  EXPECT_EQ(t.lost(), 2u);
  EXPECT_EQ(t.duplicates(), 1u);
  EXPECT_EQ(t.out_of_order(), 1u);
  EXPECT_EQ(t.Offer(9, 1, 2000 * ms), V::kAccepted);  // the peer restarted: new session
  EXPECT_EQ(t.sessions(), 2u);
  EXPECT_EQ(t.accepted(), 4u);
}

// A jump beyond what 100 kHz could produce since the last sample is refused, and does not make
// the genuine samples that follow look old; a long outage allows a proportionally long gap.
TEST(PeerSequenceTracker, RefusesSequenceJumpsNoPeerCouldProduce) {
  PeerSequenceTracker t;
  using V = PeerSequenceTracker::Verdict;
  const std::int64_t ms = 1'000'000;
  ASSERT_EQ(t.Offer(7, 100, 0), V::kAccepted);
  EXPECT_EQ(t.Offer(7, 1ull << 62, ms), V::kImplausibleJump);
  EXPECT_EQ(t.Offer(7, 101 + 4096 + 101, ms), V::kImplausibleJump);  // slack 4096 + 100 in 1 ms
  EXPECT_EQ(t.Offer(7, 101 + 4096 + 99, ms), V::kAccepted);
  EXPECT_EQ(t.implausible_jumps(), 2u);
  EXPECT_EQ(t.lost(), 4096u + 99u);
  EXPECT_EQ(t.Offer(7, 4297 + 10'000'000, 200'000 * ms), V::kAccepted);  // 200 s later: fine
  EXPECT_EQ(t.Offer(7, 4297 + 10'000'001, 200'001 * ms), V::kAccepted);
}

// A receiver that stalled takes the samples after a long real loss in one burst: their arrival
// times are the same, their own times (the sender's clock) tell how long the gap was.
TEST(PeerSequenceTracker, JumpsAreBoundedByTheSendersClockWhereSamplesCarryIt) {
  PeerSequenceTracker t;
  using V = PeerSequenceTracker::Verdict;
  const std::int64_t ms = 1'000'000;
  ASSERT_EQ(t.Offer(7, 1000, 100 * ms, 5000 * ms), V::kAccepted);
  // 2 s of the sender's 10 kHz lost, taken 1 ms after the last arrival.
  EXPECT_EQ(t.Offer(7, 21000, 101 * ms, 7000 * ms), V::kAccepted);
  EXPECT_EQ(t.lost(), 19999u);
  // A sample claiming 2^40 further on, 1 ms later by its own clock: refused.
  EXPECT_EQ(t.Offer(7, 21001 + (1ull << 40), 102 * ms, 7001 * ms), V::kImplausibleJump);
}

// A session whose first sample was a jump (the reader matched just then): the genuine samples
// that follow, far behind it, re-anchor the session after kReanchorRun of them.
TEST(PeerSequenceTracker, ReanchorsASessionThatStartedOnAJump) {
  PeerSequenceTracker t;
  using V = PeerSequenceTracker::Verdict;
  const std::int64_t ms = 1'000'000;
  ASSERT_EQ(t.Offer(7, 1ull << 40, 0), V::kAccepted);
  for (int k = 1; k < PeerSequenceTracker::kReanchorRun; ++k) {
    EXPECT_EQ(t.Offer(7, 100 + k, k * ms), V::kOutOfOrder) << k;
    EXPECT_EQ(t.Offer(7, (1ull << 40) + 5000 * k, k * ms), V::kImplausibleJump) << k;
  }
  EXPECT_EQ(t.Offer(7, 100 + PeerSequenceTracker::kReanchorRun, 8 * ms), V::kAccepted);
  EXPECT_EQ(t.last_sequence(), 108u);
  EXPECT_EQ(t.Offer(7, 109, 9 * ms), V::kAccepted);
  EXPECT_EQ(t.Offer(7, 1ull << 41, 9 * ms), V::kImplausibleJump);
  EXPECT_EQ(t.lost(), 0u);
  // Old samples just behind are out of order, not a new anchor.
  for (int k = 0; k < 20; ++k) EXPECT_EQ(t.Offer(7, 90 + (k % 5), 10 * ms), V::kOutOfOrder);
  EXPECT_EQ(t.last_sequence(), 109u);
}

// Sessions that alternate (two publishers under one role, or an old run's samples coming back)
// and sessions that change faster than a process can restart are refused.
TEST(PeerSequenceTracker, RefusesSessionFlapping) {
  PeerSequenceTracker t;
  using V = PeerSequenceTracker::Verdict;
  const std::int64_t ms = 1'000'000;
  ASSERT_EQ(t.Offer(1, 1, 0), V::kAccepted);
  EXPECT_EQ(t.Offer(2, 1, 100 * ms), V::kSessionFlap);  // too soon after the first
  EXPECT_EQ(t.Offer(1, 2, 101 * ms), V::kAccepted);
  EXPECT_EQ(t.Offer(2, 1, 600 * ms), V::kAccepted);  // a genuine restart
  for (std::uint32_t s = 10; s < 20; ++s) {          // a new session every 10 ms: all refused
    EXPECT_EQ(t.Offer(s, 1, (600 + 10 * (s - 9)) * ms), V::kSessionFlap) << s;
  }
  EXPECT_EQ(t.Offer(1, 3, 2000 * ms), V::kSessionFlap);  // the replaced session is not taken back
  EXPECT_EQ(t.Offer(2, 2, 2001 * ms), V::kAccepted);
  EXPECT_EQ(t.session_flaps(), 12u);
  EXPECT_EQ(t.sessions(), 2u);
}

// Another session while coupled: safe at once (the hold ramp), then a new soft ramp-in after
// recouple_after_samples fresh samples of the new session.
TEST(Supervisor, PeerSessionChangeDecouplesAndRampsInAgain) {
  WatchdogConfig c;
  c.ramp_in_s = 0.1;
  c.recouple_after_samples = 5;
  CouplingSupervisor s(c);
  double t = 0.0;
  for (; t < 0.2; t += 0.001) s.Step(Fresh(t));
  ASSERT_EQ(s.state(), CouplingState::kCoupled);
  SupervisorInput changed = Fresh(t);
  changed.peer_session_changed = true;
  const SupervisorOutput out = s.Step(changed);
  EXPECT_TRUE(out.entered_safe);
  EXPECT_EQ(out.reason, SafeReason::kPeerSessionChanged);
  int cycles = 0;
  for (; s.state() == CouplingState::kSafe && cycles < 100; ++cycles) s.Step(Fresh(t += 0.001));
  EXPECT_EQ(cycles, 5);
  EXPECT_EQ(s.state(), CouplingState::kRampingIn);
}

// A peer clock 3.7 s off ours, 150 us base delay with 0-40 us jitter at 1 kHz; then a 1.5 s
// outage whose samples were queued (ARP queue) and arrive in one burst when the link is back.
TEST(DelayVariation, ExcessIsTheQueueingDelayEvenAfterAnOutage) {
  hapnet::link::DelayVariation dv;
  const std::int64_t offset = 3'700'000'000, base = 150'000, ms = 1'000'000;
  std::int64_t max_normal = 0;
  for (int k = 0; k < 5000; ++k) {
    const std::int64_t sent = k * ms;
    const std::int64_t jitter = (k * 7919) % 40'000;
    max_normal = std::max(max_normal, dv.Add(sent - offset, sent + base + jitter));
  }
  EXPECT_LT(max_normal, 40'000);        // within the jitter: a steady link has no queueing delay
  const std::int64_t back = 6500 * ms;  // the link comes back at 6.5 s
  for (int k = 5000; k < 6500; ++k) {
    const std::int64_t sent = k * ms;
    const std::int64_t excess = dv.Add(sent - offset, back + base + (k - 5000) * 1000);
    // The burst's samples waited from their sending until the link was back.
    EXPECT_NEAR(static_cast<double>(excess), static_cast<double>(back - sent + (k - 5000) * 1000),
                1000.0 + 40'000.0);
  }
  // Fresh samples after the burst: back to the baseline at once.
  EXPECT_LT(dv.Add(6600 * ms - offset, 6600 * ms + base), 40'000);
  // A new session (another clock origin) starts a new baseline.
  dv.Reset();
  EXPECT_EQ(dv.Add(0, 123'456'789), 0);
  EXPECT_EQ(dv.Add(ms, 123'456'789 + ms + 20'000), 20'000);
}

TEST(WindowedMinimum, KeepsTheMinimumOfTheLastTenSecondsOfValuesAcrossPauses) {
  hapnet::link::WindowedMinimum m;
  const std::int64_t s = 1'000'000'000;
  EXPECT_EQ(m.Add(500, 0), 500);
  EXPECT_EQ(m.Add(200, s / 2), 200);
  EXPECT_EQ(m.Add(900, 3 * s), 200);
  EXPECT_EQ(m.Add(900, 40 * s), 200);  // a pause does not age the window ...
  for (int k = 0; k < 9; ++k) EXPECT_EQ(m.Add(900, (41 + k) * s), k < 7 ? 200 : 900) << k;
  EXPECT_EQ(m.Add(300, 50 * s), 300);
  EXPECT_EQ(m.Add(700, 111 * s), 700);  // ... unless it outlasts kMaxAgeNs
  m.Reset();
  EXPECT_EQ(m.Add(1000, 200 * s), 1000);
}

// A baseline that rose for good (a longer route) stops counting as queueing after ten buckets.
TEST(DelayVariation, ForgetsAnOldBaselineAfterTenSecondsOfSamples) {
  hapnet::link::DelayVariation dv;
  const std::int64_t ms = 1'000'000;
  for (int k = 0; k < 2000; ++k) dv.Add(k * ms, k * ms + 100'000);
  std::int64_t first = -1, last = -1;
  for (int k = 2000; k < 14000; ++k) {
    last = dv.Add(k * ms, k * ms + 5 * ms);
    if (first < 0) first = last;
  }
  EXPECT_EQ(first, 4'900'000);  // at first the longer route looks like queueing ...
  EXPECT_EQ(last, 0);           // ... until the old buckets have been replaced
}

// Two hosts whose clocks drift apart by 20 ppm; the link is down for an hour. The baseline of
// before the outage has expired, so the first fresh samples do not look queued by the 72 ms
// the clocks drifted meanwhile (which would keep the node safe for another 10 s).
TEST(DelayVariation, ALongOutageStartsAFreshBaseline) {
  hapnet::link::DelayVariation dv;
  const std::int64_t ms = 1'000'000, base = 200'000;
  auto peer_clock = [](std::int64_t local) { return local - local / 50'000; };  // 20 ppm slow
  for (int k = 0; k < 20000; ++k) dv.Add(peer_clock(k * ms), k * ms + base);
  const std::int64_t back = 3'600'000 * ms;
  for (int k = 0; k < 100; ++k) {
    const std::int64_t t = back + k * ms;
    EXPECT_LT(dv.Add(peer_clock(t), t + base), 1 * ms) << k;
  }
}

// Forged or corrupt send times (no DDS Security, a broken peer) saturate: a sample can only
// look stale, never fresher than it is, and nothing overflows.
TEST(DelayVariation, ExtremeSendTimesNeverMakeSamplesLookFresh) {
  hapnet::link::DelayVariation dv;
  const std::int64_t ms = 1'000'000;
  for (int k = 0; k < 100; ++k) dv.Add(k * ms, k * ms + 100'000);
  for (std::int64_t forged : {std::numeric_limits<std::int64_t>::min(),
                              std::numeric_limits<std::int64_t>::max(), std::int64_t{0}}) {
    const std::int64_t e = dv.Add(forged, 100 * ms);
    EXPECT_GE(e, 0);
    EXPECT_LE(e, hapnet::link::DelayVariation::kMaxExcessNs);
  }
  const std::int64_t next = dv.Add(101 * ms, 101 * ms + 100'000);
  EXPECT_GE(next, 0);
  EXPECT_LE(next, hapnet::link::DelayVariation::kMaxExcessNs);
}

TEST(SpscQueue, DeliversInOrderAndRefusesWhenFull) {
  SpscQueue<int, 4> q;  // capacity 3
  EXPECT_TRUE(q.Push(1));
  EXPECT_TRUE(q.Push(2));
  EXPECT_TRUE(q.Push(3));
  EXPECT_FALSE(q.Push(4));
  EXPECT_EQ(q.dropped(), 1u);
  int v = 0;
  for (int expected : {1, 2, 3}) {
    ASSERT_TRUE(q.Pop(v));
    EXPECT_EQ(v, expected);
  }
  EXPECT_FALSE(q.Pop(v));
}

TEST(LatencyHistogram, PercentilesAtMicrosecondResolution) {
  LatencyHistogram h;
  for (int i = 1; i <= 100; ++i) h.Add(i * 1000);  // 1..100 us
  EXPECT_EQ(h.Percentile(50), 50000);
  EXPECT_EQ(h.Percentile(99), 99000);
  EXPECT_EQ(h.max_ns(), 100000);
  h.Add(3'000'000'000);  // beyond the last bin (2 s): reported as the maximum
  EXPECT_EQ(h.Percentile(100), 3'000'000'000);
}

TEST(LatencyHistogram, MillisecondBinsFrom20msTo2s) {
  EXPECT_EQ(LatencyHistogram::BinStartNs(LatencyHistogram::kFineBins - 1), 19'999'000);
  EXPECT_EQ(LatencyHistogram::BinStartNs(LatencyHistogram::kFineBins), 20'000'000);
  EXPECT_EQ(LatencyHistogram::BinStartNs(LatencyHistogram::kFineBins + 1), 21'000'000);
  EXPECT_EQ(LatencyHistogram::BinStartNs(LatencyHistogram::kOverflowBin), 2'000'000'000);
  LatencyHistogram h;
  // Round trips of a 60 ms path each way: 120.3 ms falls in the [120, 121) ms bin.
  for (int i = 0; i < 99; ++i) h.Add(120'300'000 + i * 1000);
  h.Add(19'999'999);  // the last 1 us bin
  h.Add(20'000'000);  // the first 1 ms bin
  EXPECT_EQ(h.bins()[LatencyHistogram::kFineBins - 1], 1u);
  EXPECT_EQ(h.bins()[LatencyHistogram::kFineBins], 1u);
  EXPECT_EQ(h.bins()[LatencyHistogram::kFineBins + 100], 99u);
  EXPECT_EQ(h.Percentile(50), 120'000'000);
  EXPECT_EQ(h.Percentile(0), 19'999'000);
  EXPECT_EQ(h.bins()[LatencyHistogram::kOverflowBin], 0u);
  h.Add(1'999'999'999);
  EXPECT_EQ(h.bins()[LatencyHistogram::kOverflowBin - 1], 1u);
  h.Add(2'000'000'000);
  EXPECT_EQ(h.bins()[LatencyHistogram::kOverflowBin], 1u);
}

TEST(LoopTimer, CountsOverrunsAndDoesNotBurst) {
  // A 40 ms period, so that a busy machine's scheduling delays (a few ms) cannot add overruns.
  LoopTimer t(40'000'000);
  t.Start();
  t.WaitNext();
  std::this_thread::sleep_for(std::chrono::milliseconds(130));  // miss three deadlines
  const std::int64_t before = MonotonicNs();
  t.WaitNext();
  t.WaitNext();
  EXPECT_EQ(t.overruns(), 1u);
  // After an overrun the schedule restarts: the next cycle waits about one period, not none.
  EXPECT_GE(MonotonicNs() - before, 36'000'000);
}

TEST(NodeConfig, LoadsTheShippedConfigs) {
  const NodeConfig m = app::LoadNodeConfig(kConfigDir + "/master.yaml", control::Side::kMaster);
  EXPECT_EQ(m.axes(), 5);
  EXPECT_DOUBLE_EQ(m.rate_hz, 10000.0);  // the paper's rate
  EXPECT_DOUBLE_EQ(m.control.period_s, 1e-4);
  EXPECT_NE(m.sim_scenario_file.find("paper.yaml"), std::string::npos);
  // The scenario's phase labels, for the telemetry.
  EXPECT_EQ(m.phase_labels, (std::vector<std::string>{"free", "grasp", "free", "grasp",
                                                      "horizontal", "vertical", "release"}));
  EXPECT_FALSE(m.limits.has_travel());
  EXPECT_EQ(m.watchdog.safe_action, SafeAction::kHold);
  EXPECT_DOUBLE_EQ(m.watchdog.peer_timeout_s, 0.05);
  EXPECT_DOUBLE_EQ(m.watchdog.max_delay_s, 0.3);
  const NodeConfig s = app::LoadNodeConfig(kConfigDir + "/slave.yaml", control::Side::kSlave);
  EXPECT_FALSE(s.stop_at_scenario_end);
  EXPECT_FALSE(m.deadband.enabled);  // off by default
  for (auto [file, side] : {std::pair{"/master-deadband.yaml", control::Side::kMaster},
                            std::pair{"/slave-deadband.yaml", control::Side::kSlave}}) {
    const NodeConfig d = app::LoadNodeConfig(kConfigDir + file, side);
    EXPECT_TRUE(d.deadband.enabled) << file;
    EXPECT_EQ(d.deadband.reconstruction, control::DeadbandReconstruction::kPredict);
    EXPECT_EQ(d.deadband.space, control::DeadbandSpace::kAxes);
    EXPECT_DOUBLE_EQ(d.deadband.force.fraction, 0.1);
    EXPECT_DOUBLE_EQ(d.deadband.force.floor, 0.05);
    EXPECT_DOUBLE_EQ(d.deadband.keepalive_hz, 200.0);
    EXPECT_DOUBLE_EQ(d.rate_hz, 10000.0);  // the rest from its base
  }
  EXPECT_FALSE(m.control.modal.enabled);  // the per-axis law by default
  for (auto [file, side] : {std::pair{"/master-grasp-soft.yaml", control::Side::kMaster},
                            std::pair{"/slave-grasp-soft.yaml", control::Side::kSlave}}) {
    const NodeConfig d = app::LoadNodeConfig(kConfigDir + file, side);
    ASSERT_TRUE(d.control.modal.enabled) << file;
    EXPECT_TRUE(d.control.modal.named[0] && !d.control.modal.named[1]);
    EXPECT_DOUBLE_EQ(d.control.modal.modes[0].kp_per_s2, 2500.0);
    EXPECT_DOUBLE_EQ(d.control.modal.modes[0].kf_m_per_s2_N, 2.0);
  }
  for (auto [file, side] : {std::pair{"/master-manipulation-stiff.yaml", control::Side::kMaster},
                            std::pair{"/slave-manipulation-stiff.yaml", control::Side::kSlave}}) {
    const NodeConfig d = app::LoadNodeConfig(kConfigDir + file, side);
    ASSERT_TRUE(d.control.modal.enabled) << file;
    EXPECT_EQ(d.control.modal.modes[3].role, control::ModeRole::kPosition);
    EXPECT_EQ(d.control.modal.modes[4].role, control::ModeRole::kPosition);
    EXPECT_DOUBLE_EQ(d.control.modal.modes[1].kp_per_s2, 4e4);
  }
}

TEST(NodeConfig, RefusesBadFilesNamingFileKeyAndValue) {
  test::TempDir dir;
  const std::string scen = std::string(HAPNET_SCENARIO_DIR) + "/paper.yaml";
  auto refuse = [&](const std::string& body, control::Side side,
                    std::initializer_list<std::string> parts) {
    const std::string f = dir.Write("n.yaml", "drive: {scenario: " + scen + "}\n" + body);
    try {
      app::LoadNodeConfig(f, side);
      ADD_FAILURE() << "accepted:\n" << body;
    } catch (const config::ConfigError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(f), std::string::npos) << what;
      for (const auto& p : parts)
        EXPECT_NE(what.find(p), std::string::npos) << what << "\nmissing " << p;
    }
  };
  refuse("side: slave\n", control::Side::kMaster, {"key 'side'", "for the slave, not the master"});
  refuse("rate_hz: 0\n", control::Side::kMaster, {":2:10", "key 'rate_hz'", "out of range"});
  refuse("rate: 100\n", control::Side::kMaster, {"unknown key 'rate'"});
  refuse("watchdog: {peer_timeout_s: 0.0001}\n", control::Side::kMaster,
         {"watchdog.peer_timeout_s", "shorter than two loop periods"});
  refuse("watchdog: {max_delay_s: 0}\n", control::Side::kMaster,
         {"key 'watchdog.max_delay_s'", "out of range"});
  refuse("watchdog: {max_delay_s: -0.3}\n", control::Side::kMaster,
         {"key 'watchdog.max_delay_s'", "out of range"});
  refuse("watchdog: {max_delay_s: inf}\n", control::Side::kMaster,
         {"key 'watchdog.max_delay_s'", "expected a finite number"});
  refuse("watchdog: {max_delay_s: nan}\n", control::Side::kMaster,
         {"key 'watchdog.max_delay_s'", "expected a finite number"});
  refuse("watchdog: {max_delay_s: 0.05}\n", control::Side::kMaster,
         {":2:25", "key 'watchdog.max_delay_s'", "must be above peer_timeout_s 0.05"});
  // The old workaround for a long link (a timeout above the delay) now says what to set.
  refuse("watchdog: {peer_timeout_s: 0.5}\n", control::Side::kSlave,
         {"key 'watchdog.peer_timeout_s'", "max_delay_s 0.3", "must be above peer_timeout_s 0.5"});
  refuse("watchdog: {safe_action: brake}\n", control::Side::kMaster,
         {"watchdog.safe_action", "'brake' is not one of: hold, disable"});
  refuse("dds: {domain: 300}\n", control::Side::kSlave, {"key 'dds.domain'", "300"});
  refuse("dds: {topic_prefix: 'a b'}\n", control::Side::kSlave, {"dds.topic_prefix", "'a b'"});
  refuse("dds: {config_file: nothere.xml}\n", control::Side::kSlave,
         {"dds.config_file", "does not exist"});
  refuse("angles_deg: [0, 90, 180]\n", control::Side::kMaster,
         {"key 'angles_deg'", "differ from those of the simulated plant"});
  refuse("control: {current_limit_A: abc}\n", control::Side::kMaster,
         {"control.current_limit_A", "expected a number, got 'abc'"});
  refuse("realtime: {priority: 200}\n", control::Side::kMaster, {"realtime.priority", "200"});
  refuse("telemetry: {batch_s: 0}\n", control::Side::kMaster,
         {":2:22", "key 'telemetry.batch_s'", "out of range"});
  refuse("telemetry: {batch_s: 0.05, queue_s: 0.08}\n", control::Side::kSlave,
         {"key 'telemetry.queue_s'", "at least two batches"});
  refuse("rate_hz: 20000\ntelemetry: {batch_s: 0.1}\n", control::Side::kMaster,
         {"key 'telemetry.batch_s'", "above the 1000 a batch holds"});
  refuse("telemetry: {enabled: maybe}\n", control::Side::kMaster, {"telemetry.enabled"});
  refuse("telemetry: {depth: 3}\n", control::Side::kMaster, {"unknown key 'telemetry.depth'"});
  refuse("link: {deadband: {enabled: true, keepalive_hz: 30}}\n", control::Side::kMaster,
         {":2:48", "key 'link.deadband.keepalive_hz'", "30 Hz is too slow",
          "watchdog.peer_timeout_s 50 ms"});
  refuse("link: {deadband: {fraction: {force: 1.5}}}\n", control::Side::kSlave,
         {"key 'link.deadband.fraction.force'", "out of range"});
  refuse("link: {deadband: {space: joints}}\n", control::Side::kSlave,
         {"link.deadband.space", "'joints' is not one of: axes, modes"});
  refuse("link: {deadband: {reconstruction: linear}}\n", control::Side::kSlave,
         {"link.deadband.reconstruction", "'linear' is not one of: hold, predict"});
  refuse("link: {deadband: {floor: {force: 0.1}}}\n", control::Side::kSlave,
         {"unknown key 'link.deadband.floor.force'"});
  refuse("link: {delay_s: 0.01}\n", control::Side::kSlave, {"unknown key 'link.delay_s'"});
  // control.modal_space: checked per mode, named with its file position.
  refuse("control: {modal_space: {b3: {role: free}}}\n", control::Side::kMaster,
         {":2:", "control.modal_space.b3", "no mode 'b3' with 5 actuators", "a0, a1, b1, a2, b2"});
  refuse("control: {modal_space: {a2: {role: position, force_scale: 3}}}\n", control::Side::kSlave,
         {":2:", "control.modal_space.a2.force_scale", "mode a2", "force_scale means nothing"});
  refuse("control:\n  modal_space:\n    a0: {role: position, kv_per_s: 0}\n",
         control::Side::kMaster, {":4:", "control.modal_space.a0.kv_per_s", "not asymptotically"});
  const std::string f = dir.Write("m.yaml", "drive: {scenario: missing.yaml}\n");
  EXPECT_THROW(app::LoadNodeConfig(f, control::Side::kMaster), config::ConfigError);
  // More phases than a telemetry batch can name.
  std::string phases = "base: " + scen + "\nphases:\n";
  for (int i = 0; i < 65; ++i) phases += "  - {label: free, duration_s: 0.1}\n";
  const std::string many = dir.Write("many.yaml", phases);
  const std::string g = dir.Write("g.yaml", "drive: {scenario: " + many + "}\n");
  try {
    app::LoadNodeConfig(g, control::Side::kMaster);
    ADD_FAILURE() << "a scenario of 65 phases was accepted";
  } catch (const config::ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("drive.scenario"), std::string::npos) << what;
    EXPECT_NE(what.find("65 phases, more than the 64"), std::string::npos) << what;
  }
}

// A whole node cycle (drives, observers, supervisor, law, outgoing sample) without allocating.
TEST(BilateralNode, ACycleDoesNotAllocate) {
  NodeConfig c = At1kHz(app::LoadNodeConfig(kConfigDir + "/slave.yaml", control::Side::kSlave));
  c.dds.domain = 211;
  c.dds.topic_prefix = "hapnet_test_alloc_";
  const sim::Scenario scenario = sim::LoadScenario(c.sim_scenario_file);
  auto plant =
      std::make_unique<sim::BallPlant>(scenario.angles_rad(), scenario.motor, scenario.ball, 40);
  plant->Reset(AxisVector::Constant(c.axes(), 0.004));
  auto drive = std::make_unique<sim::SimulatedDrive>(std::move(plant), scenario, false);
  InProcessLink wire;
  BilateralNode node(c, std::move(drive), std::make_unique<LinkEnd>(wire.slave()));
  for (int k = 0; k < 10; ++k) node.Cycle(k * 1e-3, 0);
  const auto before = test::AllocationCount();
  for (int k = 10; k < 5010; ++k) node.Cycle(k * 1e-3, 1000);
  EXPECT_EQ(test::AllocationCount(), before);
  EXPECT_EQ(node.state(), CouplingState::kWaiting);
  EXPECT_EQ(node.stats().cycles, 5010u);
}

// With link.deadband on, a waiting node sends only its keep-alives (200 Hz: every 5th cycle at
// 1 kHz), counts them as sent and a second, and still allocates nothing; a latency run with a
// deadband is refused.
TEST(BilateralNode, ADeadbandNodeSendsItsKeepalivesOnly) {
  NodeConfig c =
      At1kHz(app::LoadNodeConfig(kConfigDir + "/slave-deadband.yaml", control::Side::kSlave));
  const sim::Scenario scenario = sim::LoadScenario(c.sim_scenario_file);
  auto make_drive = [&] {
    auto plant =
        std::make_unique<sim::BallPlant>(scenario.angles_rad(), scenario.motor, scenario.ball, 40);
    plant->Reset(AxisVector::Constant(c.axes(), 0.004));
    return std::make_unique<sim::SimulatedDrive>(std::move(plant), scenario, false);
  };
  InProcessLink wire(4096);
  BilateralNode node(c, make_drive(), std::make_unique<LinkEnd>(wire.slave()));
  // The keep-alives run on the cycles' deadlines (node time here, stepped by hand 1 ms apart
  // and much faster than that): one every 5 cycles.
  for (int k = 0; k < 10; ++k) node.Cycle(k * 1e-3, 0);
  const auto before = test::AllocationCount();
  for (int k = 10; k < 1000; ++k) node.Cycle(k * 1e-3, 1000);
  EXPECT_EQ(test::AllocationCount(), before);
  node.Finish();
  EXPECT_EQ(node.stats().link.sent, 200u);
  const std::string json = node.StatsJson();
  EXPECT_NE(json.find("\"deadband\": \"axes, predict\""), std::string::npos) << json;
  // 1000 cycles at 1 kHz: one second of the node's time.
  EXPECT_NE(json.find("\"samples_sent_per_s\": 200.0"), std::string::npos) << json;
  // When the loop stopped, for a peer's "after this node stopped" (CLOCK_MONOTONIC, the last
  // cycle's end: within this test's run).
  const std::int64_t end_ns = node.stats().last_cycle_end_monotonic_ns;
  EXPECT_GT(end_ns, 0);
  EXPECT_LE(end_ns, MonotonicNs());
  EXPECT_NE(json.find("\"last_cycle_end_monotonic_ns\": " + std::to_string(end_ns)),
            std::string::npos)
      << json;
  c.standalone = true;
  try {
    BilateralNode latency(c, make_drive(), std::make_unique<LinkEnd>(wire.slave()));
    ADD_FAILURE() << "a standalone run with a deadband was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("link.deadband"), std::string::npos) << e.what();
  }
}

// Master and slave nodes in one process over real DDS: they couple, and once coupled a cycle of
// each (peer sample in, bilateral law, sample out) still does not allocate on the loop thread.
TEST(BilateralNode, CoupledCyclesOverDdsDoNotAllocate) {
  auto make = [](control::Side side) {
    NodeConfig c = At1kHz(app::LoadNodeConfig(
        kConfigDir + (side == control::Side::kMaster ? "/master.yaml" : "/slave.yaml"), side));
    c.dds.domain = 212;
    c.dds.topic_prefix = "hapnet_test_coupled_";
    // The loop thread itself must not allocate. With publish_from: loop, Cyclone's dds_write
    // mallocs twice per sample in the calling thread (this counter sees malloc too), so the
    // write goes to the sender thread here; README, "Node architecture", states the loop mode.
    c.dds.publish_from_thread = true;
    c.watchdog.ramp_in_s = 0.05;
    c.watchdog.peer_timeout_s = 0.5;  // the test thread is not a real-time loop
    c.watchdog.max_delay_s = 1.0;     // (and a sample's age includes the stall)
    return std::make_unique<BilateralNode>(c, app::MakeDrive(c), MakeDdsPeerLink(c));
  };
  auto master = make(control::Side::kMaster);
  auto slave = make(control::Side::kSlave);
  double t = 0.0;
  for (int k = 0; k < 20000 && !(master->state() == CouplingState::kCoupled &&
                                 slave->state() == CouplingState::kCoupled);
       ++k, t += 1e-3) {
    master->Cycle(t, 0);
    slave->Cycle(t, 0);
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  ASSERT_EQ(master->state(), CouplingState::kCoupled);
  ASSERT_EQ(slave->state(), CouplingState::kCoupled);
  const auto before = test::AllocationCount();
  for (int k = 0; k < 2000; ++k, t += 1e-3) {
    master->Cycle(t, 0);
    slave->Cycle(t, 0);
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  EXPECT_EQ(test::AllocationCount(), before);
  EXPECT_EQ(master->state(), CouplingState::kCoupled);
  master->Finish();
  EXPECT_GT(master->stats().peer.accepted, 1000u);
  EXPECT_GT(master->stats().round_trip.count(), 100u);
}

TEST(DelayLine, DelaysAndLosesAsConfigured) {
  Impairment c;
  c.delay_s = 0.005;
  c.jitter_s = 0.002;
  c.loss_rate = 0.1;
  DelayLine<int> line(c, 64);
  std::vector<double> delays;
  std::int64_t now = 0;
  int pushed = 0, last = -1, reordered = 0;
  for (int k = 0; k < 20000; ++k, now += 1'000'000) {  // one sample per millisecond
    if (line.Push(k, now)) ++pushed;
    line.Release(now, [&](int v, std::int64_t due) {
      delays.push_back(static_cast<double>(now - (static_cast<std::int64_t>(v) * 1'000'000)) *
                       1e-9);
      if (v < last) ++reordered;
      last = std::max(last, v);
      EXPECT_LE(due, now);
    });
  }
  EXPECT_EQ(line.overflow(), 0u);
  EXPECT_NEAR(static_cast<double>(line.lost()) / 20000.0, 0.1, 0.01);
  double sum = 0, lo = 1, hi = 0;
  for (double d : delays) {
    sum += d;
    lo = std::min(lo, d);
    hi = std::max(hi, d);
  }
  // Released at the first 1 ms tick at or after the due time: delay in [5, 8) ms.
  EXPECT_GE(lo, 0.005);
  EXPECT_LT(hi, 0.008);
  EXPECT_NEAR(sum / static_cast<double>(delays.size()), 0.0065, 0.0005);
  EXPECT_GT(reordered, 0) << "jitter larger than the sample period reorders samples";
  EXPECT_EQ(static_cast<int>(delays.size()) + static_cast<int>(line.in_flight()), pushed);
}

// Two nodes wired through the in-process link, stepped from this thread: they couple, go safe
// once the link is cut and the newest sample is older than the timeout, and re-couple softly.
TEST(BilateralNode, InProcessPairCouplesGoesSafeWhenCutAndRecouples) {
  InProcessLink wire;
  LinkEnd* ends[2] = {nullptr, nullptr};
  auto make = [&](control::Side side) {
    NodeConfig c = At1kHz(app::LoadNodeConfig(
        kConfigDir + (side == control::Side::kMaster ? "/master.yaml" : "/slave.yaml"), side));
    c.watchdog.ramp_in_s = 0.05;
    c.watchdog.peer_timeout_s = 0.05;
    c.link_emulator.delay_s = 0.002;  // a round trip of 4 ms (plus the stepping)
    auto end =
        std::make_unique<LinkEnd>(side == control::Side::kMaster ? wire.master() : wire.slave());
    ends[side == control::Side::kMaster ? 0 : 1] = end.get();
    return std::make_unique<BilateralNode>(c, app::MakeDrive(c), std::move(end));
  };
  auto master = make(control::Side::kMaster);
  auto slave = make(control::Side::kSlave);
  double t = 0.0;
  auto step = [&](int cycles) {
    for (int k = 0; k < cycles; ++k, t += 1e-3) {
      master->Cycle(t, 0);
      slave->Cycle(t, 0);
      std::this_thread::sleep_for(std::chrono::microseconds(1000));  // the age is wall time
    }
  };
  step(120);
  ASSERT_EQ(master->state(), CouplingState::kCoupled);
  ASSERT_EQ(slave->state(), CouplingState::kCoupled);
  ends[0]->cut = ends[1]->cut = true;
  const auto cut = std::chrono::steady_clock::now();
  while (master->state() != CouplingState::kSafe &&
         std::chrono::steady_clock::now() - cut < std::chrono::seconds(2)) {
    step(1);
  }
  const double detect_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - cut).count();
  EXPECT_EQ(master->state(), CouplingState::kSafe);
  EXPECT_GE(detect_s, 0.045);
  EXPECT_LT(detect_s, 0.5) << "safe within the timeout plus scheduling";
  ends[0]->cut = ends[1]->cut = false;
  step(200);  // 20 fresh samples, then a 50 ms ramp-in
  EXPECT_EQ(master->state(), CouplingState::kCoupled);
  EXPECT_EQ(slave->state(), CouplingState::kCoupled);
  master->Finish();
  EXPECT_EQ(master->stats().safe_entries, 1u);
  EXPECT_EQ(master->stats().ramp_ins, 2u);
  EXPECT_GT(master->stats().round_trip.count(), 100u);
  EXPECT_GE(master->stats().round_trip.Percentile(50), 4'000'000);
  EXPECT_LT(master->stats().max_ramp_force_step_N, 1.0) << "re-coupling is soft";
}

// A config for real drives names no scenario and needs nothing of the simulation: it loads
// without the simulated backend at all (no SimDefaultsFn), with the device's limits.
TEST(NodeConfig, RealDriveConfigsNeedNoSimulation) {
  for (const char* f : {"/hardware-master.yaml", "/master-can.yaml"}) {
    const NodeConfig c = node::LoadNodeConfig(kConfigDir + f, control::Side::kMaster);
    EXPECT_EQ(c.drive_backend, "can") << f;
    EXPECT_TRUE(c.sim_scenario_file.empty()) << f;
    EXPECT_EQ(c.axes(), 5) << f;
    ASSERT_TRUE(c.limits.has_travel()) << f;
    ASSERT_EQ(c.can.axes.size(), 5u);
    EXPECT_TRUE(c.can.axes[0].write_position_limit);
    EXPECT_DOUBLE_EQ(c.can.axes[0].position_max_m, c.limits.travel_max_m(0));
    EXPECT_DOUBLE_EQ(c.can.axes[0].max_force_N,
                     c.control.current_limit_A * c.control.nominal_force_constant_N_per_A);
  }
  const NodeConfig h =
      node::LoadNodeConfig(kConfigDir + "/hardware-slave.yaml", control::Side::kSlave);
  EXPECT_DOUBLE_EQ(h.limits.travel_max_m(4), 0.015);
  EXPECT_DOUBLE_EQ(h.limits.velocity_max_m_per_s(0), 0.5);
  EXPECT_DOUBLE_EQ(h.control.period_s, 1e-3);
  // The simulated backend without the simulation is refused, naming the key.
  EXPECT_THROW(node::LoadNodeConfig(kConfigDir + "/master.yaml", control::Side::kMaster),
               config::ConfigError);
}

TEST(NodeConfig, RefusesSimulationInARealDriveConfigAndBadLimits) {
  test::TempDir dir;
  const std::string base = kConfigDir + "/hardware-master.yaml";
  auto refuse = [&](const std::string& body, std::initializer_list<std::string> parts) {
    const std::string f = dir.Write("h.yaml", "base: " + base + "\n" + body);
    try {
      node::LoadNodeConfig(f, control::Side::kMaster);
      ADD_FAILURE() << "accepted:\n" << body;
    } catch (const config::ConfigError& e) {
      const std::string what = e.what();
      for (const auto& p : parts)
        EXPECT_NE(what.find(p), std::string::npos) << what << "\nmissing " << p;
    }
  };
  refuse("drive: {scenario: ../scenarios/paper.yaml}\n",
         {"drive.scenario", "is for backend: sim only"});
  refuse("limits: {travel_min_m: 0.01, travel_max_m: 0.01}\n",
         {"limits.travel_max_m", "axis 1", "is not above travel_min_m"});
  refuse("limits: {travel_min_m: [-0.01, -0.01], travel_max_m: 0.01}\n", {"limits.travel_min_m"});
  refuse("angles_deg: [0, 90, 180]\n", {"angles_deg", "3 actuator angles", "5 drives"});
  const std::string f =
      dir.Write("bare.yaml",
                "side: master\ndrive: {backend: can, can: {buses: [{transport: 'socketcan:can0', "
                "nodes: [1]}]}}\n");
  try {
    node::LoadNodeConfig(f, control::Side::kMaster);
    ADD_FAILURE() << "accepted a CAN config without angles";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("missing required key 'angles_deg'"), std::string::npos)
        << e.what();
  }
}

// A config with base: named by a relative path (-c sub/n.yaml): the base's own relative paths
// (its scenario, its Cyclone XML) still resolve beside the base, not beside this file.
TEST(NodeConfig, ARelativeConfigPathWithBaseAnchorsTheBasesPaths) {
  test::TempDir dir;
  std::filesystem::create_directories(dir.Path("sub"));
  const std::string base =
      std::filesystem::relative(std::filesystem::absolute(kConfigDir + "/slave.yaml"),
                                dir.Path("sub"))
          .string();  // ../../../work/.../deploy/config/slave.yaml: relative, as in a checkout
  dir.Write("sub/n.yaml", "base: " + base + "\nrate_hz: 2000\n");
  const auto cwd = std::filesystem::current_path();
  std::filesystem::current_path(dir.Path(""));
  NodeConfig c;
  EXPECT_NO_THROW(c = app::LoadNodeConfig("sub/n.yaml", control::Side::kSlave));
  std::filesystem::current_path(cwd);
  EXPECT_DOUBLE_EQ(c.rate_hz, 2000.0);
  EXPECT_TRUE(std::filesystem::exists(c.dds.config_file)) << c.dds.config_file;
  EXPECT_TRUE(std::filesystem::exists(c.sim_scenario_file)) << c.sim_scenario_file;
}

// Found by fuzz_yaml_configs: a base path the system refuses (too long) made std::filesystem
// throw past the config reader. It is a ConfigError naming the key now.
TEST(NodeConfig, ABasePathTheSystemRefusesIsAConfigError) {
  test::TempDir dir;
  const std::string f = dir.Write("n.yaml", "base: /" + std::string(5000, 'x') + "\n");
  try {
    app::LoadNodeConfig(f, control::Side::kMaster);
    ADD_FAILURE() << "accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("key 'base'"), std::string::npos) << e.what();
  }
}
