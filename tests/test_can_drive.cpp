// CanDrive against hapnet's virtual CiA 402 drives on an in-memory bus, with a fake clock: the
// boot bytes, SDO abort and timeout, EMCY, heartbeat loss, missed TPDOs, bus-off, a full TX queue,
// fault reset, and the limits. Deterministic: no processes, no sockets, no sleeps.
#include <gtest/gtest.h>

#include <cstdio>
#include <functional>

#include "alloc_counter.hpp"
#include "hapnet/can/canopen.hpp"
#include "hapnet/control/bilateral_cycle.hpp"
#include "hapnet/drive/can_drive.hpp"
#include "hapnet/sim/scenario.hpp"
#include "hapnet/vdrives/virtual_drives.hpp"

using namespace hapnet;
using namespace hapnet::can;
using namespace hapnet::can::canopen;
using drive::CanDrive;
using drive::CanFaultKind;
using drive::DriveStatus;

namespace {

constexpr std::int64_t kMs = 1'000'000;

struct FakeClock final : drive::Clock {
  std::int64_t now = 1'000 * kMs;
  std::int64_t NowNs() const noexcept override { return now; }
};

// A frame queue that allocates only when it is made, so that cycles can be counted for
// allocations with the bus in the path.
class FrameRing {
 public:
  FrameRing() : buf_(1 << 14) {}
  void push_back(const CanFrame& f) {
    if (size() == buf_.size()) return;  // a test that floods it loses the excess
    buf_[tail_++ % buf_.size()] = f;
  }
  const CanFrame& front() const { return buf_[head_ % buf_.size()]; }
  void pop_front() { ++head_; }
  std::size_t size() const { return tail_ - head_; }
  bool empty() const { return size() == 0; }

 private:
  std::vector<CanFrame> buf_;
  std::size_t head_ = 0, tail_ = 0;
};

// Two queues and the wiring between the node's end and the drives' end.
struct MemoryBus {
  MemoryBus() { node_sent.reserve(1 << 16); }
  FrameRing to_drives, to_node;
  std::vector<CanFrame> node_sent;  // everything the node put on the bus, in order (the first
                                    // 65536 frames)
  // Called with each frame the node sends; true: the drives never see it (a test answers it).
  std::function<bool(const CanFrame&)> intercept;
  std::function<void(std::int64_t timeout_ns)> pump;  // runs the drives while the node waits
  BusState node_bus_state = BusState::kActive;
  int queue_full_sends = 0;  // the node's next sends that find the TX queue full
};

class NodeEnd final : public Transport {
 public:
  explicit NodeEnd(MemoryBus& bus) : bus_(bus) {}
  SendResult Send(const CanFrame& f) noexcept override {
    if (bus_.queue_full_sends > 0) {
      --bus_.queue_full_sends;
      ++stats_.tx_queue_full;
      return SendResult::kQueueFull;
    }
    if (bus_.node_sent.size() < bus_.node_sent.capacity()) bus_.node_sent.push_back(f);
    ++stats_.sent;
    if (!(bus_.intercept && bus_.intercept(f))) bus_.to_drives.push_back(f);
    return SendResult::kOk;
  }
  int Receive(CanFrame* out, int max) noexcept override {
    int n = 0;
    while (n < max && !bus_.to_node.empty()) {
      out[n++] = bus_.to_node.front();
      bus_.to_node.pop_front();
    }
    stats_.received += static_cast<std::uint64_t>(n);
    return n;
  }
  bool WaitReadable(std::int64_t timeout_ns) noexcept override {
    if (bus_.pump) bus_.pump(timeout_ns);
    return !bus_.to_node.empty();
  }
  BusState bus_state() const noexcept override { return bus_.node_bus_state; }
  const TransportStats& stats() const noexcept override { return stats_; }
  std::string name() const override { return "memory:node"; }

 private:
  MemoryBus& bus_;
  TransportStats stats_;
};

class DrivesEnd final : public Transport {
 public:
  explicit DrivesEnd(MemoryBus& bus) : bus_(bus) {}
  SendResult Send(const CanFrame& f) noexcept override {
    bus_.to_node.push_back(f);
    return SendResult::kOk;
  }
  int Receive(CanFrame* out, int max) noexcept override {
    int n = 0;
    while (n < max && !bus_.to_drives.empty()) {
      out[n++] = bus_.to_drives.front();
      bus_.to_drives.pop_front();
    }
    return n;
  }
  bool WaitReadable(std::int64_t) noexcept override { return !bus_.to_drives.empty(); }
  BusState bus_state() const noexcept override { return BusState::kActive; }
  const TransportStats& stats() const noexcept override { return stats_; }
  std::string name() const override { return "memory:drives"; }

 private:
  MemoryBus& bus_;
  TransportStats stats_;
};

constexpr int kAxes = 5;

// Five virtual drives (the master's: the operator's hand of paper.yaml) and a CanDrive on one
// classic bus, stepped by hand at 1 kHz.
struct Rig {
  explicit Rig(drive::CanDriveConfig node_config = Config(), bool activate = true,
               vdrives::FaultInjection faults = {}) {
    vdrives::VirtualDrivesConfig vc;
    vc.side = control::Side::kMaster;
    vc.scenario = sim::LoadScenario(std::string(HAPNET_SCENARIO_DIR) + "/paper.yaml");
    vc.nodes = {1, 2, 3, 4, 5};
    vc.counts_per_m.assign(kAxes, 1e8);
    vc.rated_force_N.assign(kAxes, 5.0);
    vc.sign.assign(kAxes, 1);
    vc.cycle_period_s = 1e-3;
    vc.scenario_start_delay_s = 0.1;
    vc.faults = faults;
    drives = std::make_unique<vdrives::VirtualDrives>(vc, std::make_unique<DrivesEnd>(bus));
    bus.pump = [this](std::int64_t timeout_ns) {
      if (!ServeDrives()) clock.now += timeout_ns;  // nothing came: the wait times out
    };
    std::vector<std::unique_ptr<Transport>> ends;
    ends.push_back(std::make_unique<NodeEnd>(bus));
    node = std::make_unique<CanDrive>(node_config, 1000.0, std::move(ends), clock);
    if (activate) node->Activate();
  }

  static drive::CanDriveConfig Config() {
    drive::CanDriveConfig c;
    BusConfig bus;
    bus.transport = "memory";
    bus.nodes = {1, 2, 3, 4, 5};
    c.buses = {bus};
    for (int i = 0; i < kAxes; ++i) {
      drive::CanAxisConfig a;
      a.counts_per_m = 1e8;
      a.rated_force_N = 5.0;
      c.axes.push_back(a);
    }
    return c;
  }

  // The drives handle what is on the bus and run their timers. @return whether they answered.
  bool ServeDrives() {
    const std::size_t before = bus.to_node.size();
    CanFrame f[64];
    int n = 0;
    while ((n = drives->transport().Receive(f, 64)) > 0) {
      for (int i = 0; i < n; ++i) drives->Handle(f[i], clock.now);
    }
    drives->Tick(clock.now);
    return bus.to_node.size() > before;
  }

  // One node cycle with @p current_A on every axis, then the drives answer and 1 ms passes.
  DriveStatus Cycle(double current_A = 0.0) {
    AxisVector x(kAxes);
    const DriveStatus r = node->Read(t, x);
    position = x;
    const DriveStatus w = node->Write(t, 1e-3, AxisVector::Constant(kAxes, current_A));
    ServeDrives();
    clock.now += kMs;
    t += 1e-3;
    return r == DriveStatus::kFault || w == DriveStatus::kFault ? DriveStatus::kFault
                                                                : DriveStatus::kOk;
  }
  int CyclesToEnable() {
    for (int k = 0; k < 50; ++k) {
      if (node->all_enabled()) return k;
      Cycle();
    }
    return -1;
  }
  // The node's frames with this COB-ID, in order.
  std::vector<CanFrame> Sent(std::uint32_t id) const {
    std::vector<CanFrame> r;
    for (const CanFrame& f : bus.node_sent) {
      if (f.id == id) r.push_back(f);
    }
    return r;
  }

  MemoryBus bus;
  FakeClock clock;
  std::unique_ptr<vdrives::VirtualDrives> drives;
  std::unique_ptr<CanDrive> node;
  AxisVector position;
  double t = 0.0;
};

std::vector<std::uint8_t> Bytes(const CanFrame& f) {
  return std::vector<std::uint8_t>(f.data.begin(), f.data.begin() + f.len);
}

}  // namespace

TEST(CanDrive, BootsWithExactlyTheConfiguredSdoDownloadsThenEnables) {
  drive::CanDriveConfig c = Rig::Config();
  for (auto& a : c.axes) {
    a.write_position_limit = true;
    a.position_min_m = -0.01;
    a.position_max_m = 0.02;
    a.max_force_N = 2.5;
  }
  c.axes[1].sign = -1;
  Rig rig(c);
  // Node 1: NMT reset communication, then the downloads, byte for byte.
  ASSERT_FALSE(rig.Sent(0x000).empty());
  EXPECT_EQ(Bytes(rig.Sent(0x000)[0]), (std::vector<std::uint8_t>{0x82, 0x01}));
  const std::vector<CanFrame> sdo = rig.Sent(0x601);
  const auto want = drive::ConfigurationRequests(1, c.axes[0], c.heartbeat_producer_ms);
  ASSERT_EQ(sdo.size(), want.size());
  ASSERT_EQ(want.size(), 20u);  // 17 for CST and the PDOs, 2 position limits, max torque
  EXPECT_EQ(Bytes(sdo[0]), (std::vector<std::uint8_t>{0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0}));
  EXPECT_EQ(Bytes(sdo[16]), (std::vector<std::uint8_t>{0x2B, 0x17, 0x10, 0x00, 10, 0, 0, 0}));
  // -0.01 m = -1 000 000 counts = 0xFFF0BDC0; +0.02 m = 2 000 000 = 0x001E8480.
  EXPECT_EQ(Bytes(sdo[17]),
            (std::vector<std::uint8_t>{0x23, 0x7D, 0x60, 0x01, 0xC0, 0xBD, 0xF0, 0xFF}));
  EXPECT_EQ(Bytes(sdo[18]),
            (std::vector<std::uint8_t>{0x23, 0x7D, 0x60, 0x02, 0x80, 0x84, 0x1E, 0x00}));
  // 2.5 N of 5 N rated: 500 per mille = 0x01F4.
  EXPECT_EQ(Bytes(sdo[19]), (std::vector<std::uint8_t>{0x2B, 0x72, 0x60, 0x00, 0xF4, 0x01, 0, 0}));
  // Axis 2 counts the other way: its window is mirrored.
  EXPECT_EQ(rig.drives->position_min_counts(1), -2'000'000);
  EXPECT_EQ(rig.drives->position_max_counts(1), 1'000'000);
  EXPECT_EQ(rig.drives->max_torque_permille(4), 500);
  // Nothing but these objects, on any drive.
  for (const vdrives::SdoRequestRecord& r : rig.drives->sdo_requests()) {
    bool listed = false;
    for (const auto& w : want) listed = listed || (w.index == r.index && w.subindex == r.subindex);
    EXPECT_TRUE(listed && r.download) << std::hex << r.index << ":" << int(r.subindex);
  }
  EXPECT_EQ(rig.drives->sdo_requests().size(), 5 * want.size());
  // CiA 402 enable sequence: shutdown, switch on, enable operation, in a few cycles.
  const int k = rig.CyclesToEnable();
  EXPECT_GE(k, 1);
  EXPECT_LE(k, 6);
  for (int i = 0; i < 50; ++i) EXPECT_EQ(rig.Cycle(), DriveStatus::kOk);
  EXPECT_EQ(rig.node->fault_kind(), CanFaultKind::kNone);
  // Coupling sends nothing: the virtual operator starts by itself after Operation Enabled.
  const std::size_t before = rig.bus.node_sent.size();
  rig.node->OnCoupled(0.1);
  EXPECT_EQ(rig.bus.node_sent.size(), before);
  for (int i = 0; i < 150; ++i) rig.Cycle();
  EXPECT_TRUE(rig.drives->scenario_started());
}

TEST(CanDrive, AnSdoAbortNamesAxisObjectAndCode) {
  MemoryBus* bus = nullptr;
  Rig rig(Rig::Config(), false);
  bus = &rig.bus;
  bus->intercept = [bus](const CanFrame& f) {
    if (f.id == 0x602 && f.data[1] == 0x17 && f.data[2] == 0x10) {
      SdoMessage abort;
      abort.kind = SdoMessage::Kind::kAbort;
      abort.index = 0x1017;
      abort.value = kAbortValueRange;
      bus->to_node.push_back(SdoReplyFrame(2, abort));
      return true;
    }
    return false;
  };
  try {
    rig.node->Activate();
    FAIL() << "activated";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    for (const char* part : {"axis 2", "node 2", "memory:node", "0x1017:0x00", "0x06090030"}) {
      EXPECT_NE(what.find(part), std::string::npos) << what << " lacks " << part;
    }
  }
}

TEST(CanDrive, AnSdoWithoutReplyTimesOutOnTheClock) {
  Rig rig(Rig::Config(), false);
  rig.bus.intercept = [](const CanFrame& f) { return f.id == 0x603 && f.data[1] == 0x00; };
  const std::int64_t start = rig.clock.now;
  EXPECT_THROW(
      {
        try {
          rig.node->Activate();
        } catch (const std::runtime_error& e) {
          EXPECT_NE(std::string(e.what()).find("axis 3"), std::string::npos) << e.what();
          EXPECT_NE(std::string(e.what()).find("no reply within 0.2"), std::string::npos)
              << e.what();
          throw;
        }
      },
      std::runtime_error);
  // The 0.2 s SDO timeout, measured on the injected clock.
  EXPECT_GE(rig.clock.now - start, 200 * kMs);
  EXPECT_LT(rig.clock.now - start, 400 * kMs);
}

TEST(CanDrive, ADriveThatNeverBootsIsNamed) {
  Rig rig(Rig::Config(), false);
  rig.bus.intercept = [](const CanFrame& f) { return f.id == 0 && f.data[1] == 4; };
  try {
    rig.node->Activate();
    FAIL() << "activated";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("axis 4 (node 4"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no boot-up"), std::string::npos) << e.what();
  }
}

TEST(CanDrive, EmcyFaultsWithinOneCycleAndQuickStopsTheEnabledDrives) {
  Rig rig;
  ASSERT_GE(rig.CyclesToEnable(), 0);
  Emcy e;
  e.error_code = 0x2310;
  e.error_register = 0x03;
  rig.bus.to_node.push_back(EmcyFrame(2, e));
  EXPECT_EQ(rig.Cycle(), DriveStatus::kFault);
  EXPECT_EQ(rig.node->fault_kind(), CanFaultKind::kEmcy);
  EXPECT_STREQ(rig.node->fault_text(),
               "axis 2 (node 2 on memory:node): EMCY error code 0x2310, error register 0x03");
  // That same cycle's RPDOs were already quick stops (controlword 0x0002), torque 0.
  const std::vector<CanFrame> rpdo = rig.Sent(0x201);
  ASSERT_FALSE(rpdo.empty());
  EXPECT_EQ(Bytes(rpdo.back()), (std::vector<std::uint8_t>{0x02, 0x00, 0x00, 0x00}));
}

TEST(CanDrive, HeartbeatLossIsDetectedWithinTheTimeoutPlusOneCycle) {
  vdrives::FaultInjection f;
  f.heartbeat_stop_at_s = 0.1;
  Rig rig(Rig::Config(), true, f);
  const std::int64_t start = rig.clock.now;
  int k = 0;
  while (rig.Cycle() == DriveStatus::kOk && k < 1000) ++k;
  EXPECT_EQ(rig.node->fault_kind(), CanFaultKind::kHeartbeatLost) << rig.node->fault_text();
  // Heartbeats stop 0.1 s after NMT start; the timeout is 50 ms; producer 10 ms.
  const double since_s = static_cast<double>(rig.clock.now - start) * 1e-9;
  EXPECT_GT(since_s, 0.1 + 0.05 - 0.012);
  EXPECT_LT(since_s, 0.1 + 0.05 + 0.002);
  EXPECT_NE(std::string(rig.node->fault_text()).find("heartbeat lost"), std::string::npos);
}

TEST(CanDrive, MissedTpdosFaultAfterMaxMissedPlusOneCycles) {
  Rig rig;
  ASSERT_GE(rig.CyclesToEnable(), 0);
  // The drives fall silent: no TPDO from now on.
  rig.bus.intercept = [](const CanFrame&) { return true; };
  int k = 0;
  while (rig.Cycle() == DriveStatus::kOk) ++k;
  // The first cycle still reads the TPDOs that answered the SYNC before the silence; then
  // max_missed_tpdo = 3: the 4th cycle without a TPDO faults.
  EXPECT_EQ(k, 4);
  EXPECT_EQ(rig.node->fault_kind(), CanFaultKind::kMissedTpdo);
  EXPECT_STREQ(rig.node->fault_text(), "axis 1 (node 1): no TPDO (0x181) for 4 cycles");
}

TEST(CanDrive, BusOffFaultsNamingTheBus) {
  Rig rig;
  ASSERT_GE(rig.CyclesToEnable(), 0);
  rig.bus.node_bus_state = BusState::kBusOff;
  EXPECT_EQ(rig.Cycle(), DriveStatus::kFault);
  EXPECT_EQ(rig.node->fault_kind(), CanFaultKind::kBusState);
  EXPECT_NE(std::string(rig.node->fault_text()).find("memory:node"), std::string::npos);
}

TEST(CanDrive, AFullTxQueueIsCountedAndFaultsOnlyWhenItPersists) {
  Rig rig;
  ASSERT_GE(rig.CyclesToEnable(), 0);
  // Two cycles with a failed send, then a good one: counted, no fault.
  for (int k = 0; k < 2; ++k) {
    rig.bus.queue_full_sends = 1;
    EXPECT_EQ(rig.Cycle(), DriveStatus::kOk);
  }
  EXPECT_EQ(rig.Cycle(), DriveStatus::kOk);
  EXPECT_EQ(rig.node->send_failures(), 2u);
  // Three in a row (max_send_failures = 3): a fault naming the bus.
  DriveStatus s = DriveStatus::kOk;
  for (int k = 0; k < 3; ++k) {
    rig.bus.queue_full_sends = 100;
    s = rig.Cycle();
  }
  EXPECT_EQ(s, DriveStatus::kFault);
  EXPECT_EQ(rig.node->fault_kind(), CanFaultKind::kSendFailures);
  EXPECT_NE(std::string(rig.node->fault_text()).find("3 cycles in a row"), std::string::npos)
      << rig.node->fault_text();
}

TEST(CanDrive, ABabblingBusCostsFramesNotTheDeadline) {
  drive::CanDriveConfig c = Rig::Config();
  c.max_rx_frames_per_cycle = 16;
  Rig rig(c);
  ASSERT_GE(rig.CyclesToEnable(), 0);
  CanFrame junk;
  junk.id = 0x7FF;
  junk.len = 8;
  for (int i = 0; i < 1000; ++i) rig.bus.to_node.push_back(junk);
  rig.Cycle();
  EXPECT_GE(rig.node->rx_limited_cycles(), 1u);
  EXPECT_GT(rig.bus.to_node.size(), 900u);  // at most 16 taken this cycle
}

TEST(CanDrive, ADriveLeftInFaultIsResetAtActivation) {
  Rig rig(Rig::Config(), false);
  rig.drives->InjectFault(2, 0x2310);
  ASSERT_EQ(rig.drives->state(2), DriveState::kFaultReactionActive);
  rig.drives->Handle(SyncFrame(), rig.clock.now);  // the reaction completes: Fault
  rig.node->Activate();
  bool reset_sent = false;
  for (const CanFrame& f : rig.Sent(0x203)) reset_sent = reset_sent || Bytes(f)[0] == 0x80;
  EXPECT_TRUE(reset_sent);
  EXPECT_NE(rig.drives->state(2), DriveState::kFault);
  EXPECT_GE(rig.CyclesToEnable(), 0);
  for (int k = 0; k < 20; ++k) EXPECT_EQ(rig.Cycle(), DriveStatus::kOk);
}

TEST(CanDrive, CyclesDoNotAllocate) {
  Rig rig;
  ASSERT_GE(rig.CyclesToEnable(), 0);
  AxisVector x(kAxes), i = AxisVector::Constant(kAxes, 0.01);
  std::uint64_t in_drive = 0;
  for (int k = 0; k < 500; ++k) {
    const auto before = test::AllocationCount();
    rig.node->Read(rig.t, x);
    rig.node->Write(rig.t, 1e-3, i);
    in_drive += test::AllocationCount() - before;
    rig.ServeDrives();
    rig.clock.now += kMs;
    rig.t += 1e-3;
  }
  EXPECT_EQ(in_drive, 0u);
}

// A peer that moves away at 5 mm/s pulls the coupled master (the operator's hand on its
// virtual drives) out of a +-1 mm travel window. The cycle goes safe in the cycle that reads the
// axis outside and holds it at the edge, against the hand: it stops within 0.5 mm of the window
// and settles back to within 0.1 mm of it.
TEST(CanDrive, ATravelLimitStopsTheAxisAtTheEdgeOfItsWindow) {
  Rig rig;
  AxisVector x(kAxes);
  rig.node->Read(0.0, x);
  const AxisVector start = x;  // the hand starts 4 mm closed: a window of +-1 mm around it
  const AxisVector lo = start.array() - 0.001, hi = start.array() + 0.001;
  control::CycleConfig k;
  k.side = control::Side::kMaster;
  k.axes = kAxes;
  k.control.period_s = 1e-3;
  k.control.velocity_cutoff_rad_s = 3000.0;
  k.limits.travel_min_m = lo;
  k.limits.travel_max_m = hi;
  k.watchdog.ramp_in_s = 0.2;
  control::BilateralCycle cycle(k);
  cycle.Reset(x);
  control::SideState peer;
  peer.position_m = x;
  peer.velocity_m_per_s.setZero(kAxes);
  peer.force_N.setZero(kAxes);
  peer.current_A.setZero(kAxes);
  control::PeerView view{&peer, 0.001, true};
  view.since_arrival_s = 0.001;  // a sample every cycle
  int tripped_at = -1;
  double worst_out_m = 0.0, last_out_m = 0.0;
  for (int n = 0; n < 4000; ++n) {
    const DriveStatus st = rig.node->Read(rig.t, x);
    ASSERT_EQ(st, DriveStatus::kOk) << rig.node->fault_text();
    const double pull = rig.t > 0.3 ? 0.005 * (rig.t - 0.3) : 0.0;
    peer.position_m = start + AxisVector::Constant(kAxes, pull);
    peer.velocity_m_per_s.setConstant(rig.t > 0.3 ? 0.005 : 0.0);
    const control::CycleResult& r = cycle.Step(rig.t, x, false, view);
    if (tripped_at < 0 && r.supervisor.entered_safe) {
      tripped_at = n;
      EXPECT_EQ(r.supervisor.reason, control::SafeReason::kTravelLimit);
      const int i = r.limit_axis - 1;  // the axis read outside, this very cycle
      ASSERT_GE(i, 0);
      EXPECT_TRUE(r.limit_value > hi(i) || r.limit_value < lo(i)) << r.limit_value;
      EXPECT_GT(n, 300);  // not before the peer pulled
    }
    const double out = ((x - hi).array().max((lo - x).array())).max(0.0).maxCoeff();
    if (tripped_at >= 0) worst_out_m = std::max(worst_out_m, out);
    last_out_m = out;
    rig.node->Write(rig.t, 1e-3, r.current_A);
    rig.ServeDrives();
    rig.clock.now += kMs;
    rig.t += 1e-3;
  }
  ASSERT_GE(tripped_at, 0) << "the hand never left the window";
  std::printf(
      "measured: tripped at cycle %d; at most %.3f mm outside the window, %.4f mm at the "
      "end\n",
      tripped_at, worst_out_m * 1e3, last_out_m * 1e3);
  EXPECT_EQ(cycle.reason(), control::SafeReason::kTravelLimit);
  EXPECT_LT(worst_out_m, 0.5e-3);
  EXPECT_LT(last_out_m, 0.1e-3);
}
