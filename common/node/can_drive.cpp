#include "hapnet/node/can_drive.hpp"

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <stdexcept>

#include "hapnet/node/realtime.hpp"

namespace hapnet::node {
namespace {

using namespace hapnet::can;
using namespace hapnet::can::canopen;

std::string Hex(std::uint32_t v, int width) {
  char b[16];
  std::snprintf(b, sizeof(b), "0x%0*X", width, v);
  return b;
}

std::vector<IdFilter> DriveFilters() {
  // Everything the drives send: EMCY/TPDO1 (0x080-0x1FF), SDO replies (0x580-0x5FF), heartbeats.
  return {{0x080, 0x780}, {0x100, 0x700}, {0x580, 0x780}, {0x700, 0x780}};
}

}  // namespace

CanDrive::CanDrive(const CanDriveConfig& config, double rate_hz)
    : config_(config), rate_hz_(rate_hz) {
  CheckBusLoad(config.buses, rate_hz, config.bus_load_limit);
  for (std::size_t b = 0; b < config.buses.size(); ++b) {
    const BusConfig& bus = config.buses[b];
    transports_.push_back(OpenTransport(bus.transport, DriveFilters(), bus.fd));
    for (std::size_t i = 0; i < bus.nodes.size(); ++i) {
      Axis a;
      a.bus = static_cast<int>(b);
      a.node = static_cast<std::uint8_t>(bus.nodes[i]);
      axes_.push_back(a);
    }
  }
  if (axes_.size() != config.axes.size()) {
    throw std::invalid_argument("the CAN buses list " + std::to_string(axes_.size()) +
                                " drives but there are " + std::to_string(config.axes.size()) +
                                " axis conversions");
  }
  for (std::size_t i = 0; i < axes_.size(); ++i) axes_[i].conv = config.axes[i];
}

CanDrive::~CanDrive() { Deactivate(); }

CanFrame CanDrive::OnBus(int bus, CanFrame f) const noexcept {
  f.fd = config_.buses[bus].fd;
  f.brs = f.fd;
  return f;
}

SdoMessage CanDrive::Sdo(Axis& a, const SdoMessage& request, const char* what) {
  Transport& t = *transports_[a.bus];
  t.Send(SdoRequestFrame(a.node, request));
  t.Flush();
  const std::int64_t deadline =
      MonotonicNs() + static_cast<std::int64_t>(config_.sdo_timeout_s * 1e9);
  while (MonotonicNs() < deadline) {
    if (!t.WaitReadable(1000000)) continue;
    const int n = t.Receive(rx_, 64);
    for (int i = 0; i < n; ++i) {
      SdoMessage reply;
      if (!DecodeSdoReply(rx_[i], a.node, reply)) continue;
      if (reply.index != request.index || reply.subindex != request.subindex) continue;
      if (reply.kind == SdoMessage::Kind::kAbort) {
        throw std::runtime_error("axis " + std::to_string(&a - axes_.data() + 1) + " (node " +
                                 std::to_string(a.node) + " on " + t.name() + "): SDO " + what +
                                 " " + Hex(request.index, 4) + ":" + Hex(request.subindex, 2) +
                                 " aborted with " + Hex(reply.value, 8) + " (" +
                                 AbortCodeText(reply.value) + ")");
      }
      return reply;
    }
  }
  throw std::runtime_error("axis " + std::to_string(&a - axes_.data() + 1) + " (node " +
                           std::to_string(a.node) + " on " + t.name() + "): SDO " + what + " " +
                           Hex(request.index, 4) + ":" + Hex(request.subindex, 2) +
                           ": no reply within " + std::to_string(config_.sdo_timeout_s) + " s");
}

void CanDrive::Download(Axis& a, std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                        std::uint8_t size, const char* what) {
  Sdo(a, SdoDownload(index, sub, value, size), what);
}

void CanDrive::Boot(Axis& a) {
  Transport& t = *transports_[a.bus];
  t.Send(NmtFrame(NmtCommand::kResetCommunication, a.node));
  t.Flush();
  const std::int64_t deadline =
      MonotonicNs() + static_cast<std::int64_t>(config_.boot_timeout_s * 1e9);
  bool booted = false;
  while (!booted && MonotonicNs() < deadline) {
    if (!t.WaitReadable(5000000)) continue;
    const int n = t.Receive(rx_, 64);
    for (int i = 0; i < n; ++i) {
      std::uint8_t node = 0;
      NmtState st{};
      if (DecodeHeartbeat(rx_[i], node, st) && node == a.node && st == NmtState::kBootUp) {
        booted = true;
      }
    }
  }
  if (!booted) {
    throw std::runtime_error("axis " + std::to_string(&a - axes_.data() + 1) + " (node " +
                             std::to_string(a.node) + " on " + t.name() +
                             "): no boot-up message within " +
                             std::to_string(config_.boot_timeout_s) +
                             " s after NMT reset communication (is the drive powered and on "
                             "this bus?)");
  }
  const std::uint32_t rpdo = kRpdo1Base + a.node;
  const std::uint32_t tpdo = kTpdo1Base + a.node;
  Download(a, kModesOfOperation, 0, static_cast<std::uint8_t>(kModeCyclicSynchronousTorque), 1,
           "write modes of operation (CST = 10)");
  Download(a, kRpdo1Communication, 1, 0x80000000u | rpdo, 4, "disable RPDO1");
  Download(a, kRpdo1Mapping, 0, 0, 1, "clear RPDO1 mapping");
  Download(a, kRpdo1Mapping, 1, MappingEntry(kControlword, 0, 16), 4, "map controlword");
  Download(a, kRpdo1Mapping, 2, MappingEntry(kTargetTorque, 0, 16), 4, "map target torque");
  Download(a, kRpdo1Mapping, 0, 2, 1, "set RPDO1 mapping count");
  Download(a, kRpdo1Communication, 2, 1, 1, "RPDO1 transmission type (synchronous)");
  Download(a, kRpdo1Communication, 1, rpdo, 4, "enable RPDO1");
  Download(a, kTpdo1Communication, 1, 0x80000000u | tpdo, 4, "disable TPDO1");
  Download(a, kTpdo1Mapping, 0, 0, 1, "clear TPDO1 mapping");
  Download(a, kTpdo1Mapping, 1, MappingEntry(kStatusword, 0, 16), 4, "map statusword");
  Download(a, kTpdo1Mapping, 2, MappingEntry(kPositionActual, 0, 32), 4, "map position actual");
  Download(a, kTpdo1Mapping, 3, MappingEntry(kTorqueActual, 0, 16), 4, "map torque actual");
  Download(a, kTpdo1Mapping, 0, 3, 1, "set TPDO1 mapping count");
  Download(a, kTpdo1Communication, 2, 1, 1, "TPDO1 transmission type (every SYNC)");
  Download(a, kTpdo1Communication, 1, tpdo, 4, "enable TPDO1");
  Download(a, kHeartbeatProducer, 0, static_cast<std::uint32_t>(config_.heartbeat_producer_ms), 2,
           "heartbeat producer time");
}

void CanDrive::Activate() {
  for (Axis& a : axes_) Boot(a);
  for (std::size_t b = 0; b < transports_.size(); ++b) {
    for (const Axis& a : axes_) {
      if (a.bus == static_cast<int>(b)) transports_[b]->Send(NmtFrame(NmtCommand::kStart, a.node));
    }
    transports_[b]->Flush();
  }
  std::int64_t now = MonotonicNs();
  for (Axis& a : axes_) a.last_heartbeat_ns = now;
  // One SYNC so that the first Read() has real positions, not zeros.
  for (std::size_t b = 0; b < transports_.size(); ++b) {
    transports_[b]->Send(OnBus(static_cast<int>(b), SyncFrame()));
    transports_[b]->Flush();
  }
  const std::int64_t deadline = now + static_cast<std::int64_t>(config_.boot_timeout_s * 1e9);
  auto all_reported = [&] {
    for (const Axis& a : axes_) {
      if (!a.have_tpdo) return false;
    }
    return true;
  };
  // A dropped TPDO is not an error yet: SYNC again until every drive has answered.
  std::int64_t next_sync = now + 5000000;
  while (!all_reported() && MonotonicNs() < deadline) {
    transports_[0]->WaitReadable(1000000);
    Poll(MonotonicNs());
    if (MonotonicNs() >= next_sync) {
      for (std::size_t b = 0; b < transports_.size(); ++b) {
        transports_[b]->Send(OnBus(static_cast<int>(b), SyncFrame()));
        transports_[b]->Flush();
      }
      next_sync += 5000000;
    }
  }
  for (std::size_t i = 0; i < axes_.size(); ++i) {
    if (!axes_[i].have_tpdo) {
      throw std::runtime_error(
          "axis " + std::to_string(i + 1) + " (node " + std::to_string(axes_[i].node) + " on " +
          transports_[axes_[i].bus]->name() + "): no TPDO after NMT start and SYNC");
    }
  }
  now = MonotonicNs();
  for (Axis& a : axes_) {
    a.last_heartbeat_ns = now;
    a.tpdo_this_cycle = true;
  }
  active_ = true;
  faulted_ = false;
  activate_time_s_ = -1.0;
}

void CanDrive::Deactivate() noexcept {
  if (!active_) return;
  for (Axis& a : axes_) {
    transports_[a.bus]->Send(RpdoFrame(a.node, RpdoCst{kCwDisableVoltage, 0}));
  }
  for (auto& t : transports_) {
    t->Send(SyncFrame());
    t->Send(NmtFrame(NmtCommand::kPreOperational, 0));
    t->Flush();
  }
  active_ = false;
}

void CanDrive::SetFault(const char* format, ...) noexcept {
  if (faulted_) return;
  faulted_ = true;
  va_list args;
  va_start(args, format);
  std::vsnprintf(fault_text_, sizeof(fault_text_), format, args);
  va_end(args);
}

void CanDrive::Poll(std::int64_t now_ns) noexcept {
  for (std::size_t b = 0; b < transports_.size(); ++b) {
    Transport& t = *transports_[b];
    int n = 0;
    while ((n = t.Receive(rx_, 64)) > 0) {
      for (int i = 0; i < n; ++i) {
        const CanFrame& f = rx_[i];
        if (f.error) continue;
        for (Axis& a : axes_) {
          if (a.bus != static_cast<int>(b)) continue;
          TpdoCst p;
          std::uint8_t node = 0;
          NmtState st{};
          Emcy e;
          if (DecodeTpdo(f, a.node, p)) {
            a.tpdo = p;
            a.have_tpdo = true;
            a.tpdo_this_cycle = true;
            a.state = DecodeStatusword(p.statusword);
          } else if (DecodeHeartbeat(f, node, st) && node == a.node) {
            a.last_heartbeat_ns = now_ns;
          } else if (DecodeEmcy(f, node, e) && node == a.node && e.error_code != 0) {
            SetFault("axis %d (node %u on %s): EMCY error code 0x%04X, error register 0x%02X",
                     static_cast<int>(&a - axes_.data()) + 1, a.node, t.name().c_str(),
                     e.error_code, e.error_register);
          }
        }
      }
    }
    if (t.bus_state() == BusState::kBusOff || t.bus_state() == BusState::kPassive) {
      SetFault("bus %s is %s", t.name().c_str(), BusStateName(t.bus_state()));
    }
  }
}

DriveStatus CanDrive::Read(double t_s, AxisVector& position_m) noexcept {
  const std::int64_t start = MonotonicNs();
  Poll(start);
  position_m.resize(axes());
  for (int i = 0; i < axes(); ++i) {
    Axis& a = axes_[i];
    a.missed = a.tpdo_this_cycle ? 0 : a.missed + 1;
    if (!a.tpdo_this_cycle) ++missed_tpdos_;
    a.tpdo_this_cycle = false;
    if (activate_time_s_ >= 0.0 && a.missed > config_.max_missed_tpdo) {
      SetFault("axis %d (node %u): no TPDO (0x%03X) for %d cycles", i + 1, a.node,
               kTpdo1Base + a.node, a.missed);
    }
    if (a.have_tpdo &&
        (a.state == DriveState::kFault || a.state == DriveState::kFaultReactionActive)) {
      SetFault("axis %d (node %u): drive in %s (statusword 0x%04X)", i + 1, a.node,
               DriveStateName(a.state), a.tpdo.statusword);
    }
    const double lost_s = static_cast<double>(start - a.last_heartbeat_ns) * 1e-9;
    if (lost_s > config_.heartbeat_timeout_s) {
      SetFault("axis %d (node %u): heartbeat lost (none for %.1f ms, producer %d ms)", i + 1,
               a.node, lost_s * 1e3, config_.heartbeat_producer_ms);
    }
    position_m(i) = a.conv.sign * static_cast<double>(a.tpdo.position_counts) / a.conv.counts_per_m;
  }
  if (activate_time_s_ < 0.0) activate_time_s_ = t_s;
  if (!all_enabled() && !faulted_ && t_s - activate_time_s_ > config_.enable_timeout_s) {
    for (int i = 0; i < axes(); ++i) {
      if (axes_[i].state != DriveState::kOperationEnabled) {
        SetFault("axis %d (node %u): not Operation Enabled after %.1f s (state: %s)", i + 1,
                 axes_[i].node, config_.enable_timeout_s, DriveStateName(axes_[i].state));
        break;
      }
    }
  }
  last_io_ns_ = MonotonicNs() - start;
  return faulted_ ? DriveStatus::kFault : DriveStatus::kOk;
}

DriveStatus CanDrive::Write(double, double, const AxisVector& current_A) noexcept {
  const std::int64_t start = MonotonicNs();
  toggle_ = !toggle_;
  for (int i = 0; i < axes(); ++i) {
    Axis& a = axes_[i];
    RpdoCst p;
    if (faulted_) {
      p.controlword = a.state == DriveState::kOperationEnabled ? kCwQuickStop : kCwDisableVoltage;
    } else {
      p.controlword = ControlwordTowardsEnabled(a.state, toggle_);
      const double force = a.conv.sign * current_A(i) * a.conv.force_constant_N_per_A;
      double permille = std::round(force / a.conv.rated_force_N * 1000.0);
      if (!std::isfinite(permille)) permille = 0.0;
      permille = std::clamp(permille, -32767.0, 32767.0);
      p.target_torque_permille =
          a.state == DriveState::kOperationEnabled ? static_cast<std::int16_t>(permille) : 0;
    }
    transports_[a.bus]->Send(OnBus(a.bus, RpdoFrame(a.node, p)));
  }
  for (std::size_t b = 0; b < transports_.size(); ++b) {
    transports_[b]->Send(OnBus(static_cast<int>(b), SyncFrame()));
    transports_[b]->Flush();
  }
  last_io_ns_ += MonotonicNs() - start;
  io_time_.Add(last_io_ns_);
  ++cycles_;
  return faulted_ ? DriveStatus::kFault : DriveStatus::kOk;
}

std::string CanDrive::StatsJson() const {
  std::string j = "{\"backend\": \"can\", \"axes\": " + std::to_string(axes()) +
                  ", \"cycles\": " + std::to_string(cycles_) +
                  ", \"missed_tpdos\": " + std::to_string(missed_tpdos_) +
                  ", \"io_us_p50\": " + std::to_string(io_time_.Percentile(50) / 1000) +
                  ", \"io_us_p99\": " + std::to_string(io_time_.Percentile(99) / 1000) +
                  ", \"io_us_max\": " + std::to_string(io_time_.max_ns() / 1000) +
                  ", \"fault\": \"" + fault_text_ + "\", \"buses\": [";
  for (std::size_t b = 0; b < transports_.size(); ++b) {
    const auto& st = transports_[b]->stats();
    j += std::string(b ? ", " : "") + "{\"name\": \"" + transports_[b]->name() +
         "\", \"state\": \"" + BusStateName(transports_[b]->bus_state()) +
         "\", \"sent\": " + std::to_string(st.sent) +
         ", \"received\": " + std::to_string(st.received) +
         ", \"tx_queue_full\": " + std::to_string(st.tx_queue_full) +
         ", \"error_frames\": " + std::to_string(st.error_frames) +
         ", \"malformed\": " + std::to_string(st.malformed) +
         ", \"load_at_rate\": " + std::to_string(BusLoad(config_.buses[b], rate_hz_)) + "}";
  }
  return j + "]}";
}

void CanDrive::OnCoupled(double) noexcept {
  const SdoMessage m = SdoDownload(kVirtualScenarioStart, 0, 1, 1);
  for (Axis& a : axes_) transports_[a.bus]->Send(SdoRequestFrame(a.node, m));
}

bool CanDrive::all_enabled() const noexcept {
  for (const Axis& a : axes_) {
    if (a.state != DriveState::kOperationEnabled) return false;
  }
  return true;
}

}  // namespace hapnet::node
