#include "hapnet/can/canopen.hpp"

namespace hapnet::can::canopen {
namespace {

CanFrame Frame(std::uint32_t id, std::uint8_t len) noexcept {
  CanFrame f;
  f.id = id;
  f.len = len;
  return f;
}

void PutLe(std::uint8_t* p, std::uint32_t v, int bytes) noexcept {
  for (int i = 0; i < bytes; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

std::uint32_t GetLe(const std::uint8_t* p, int bytes) noexcept {
  std::uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}

// Classic or FD frames with an 11-bit identifier carry CANopen; CAN FD only changes the timing.
bool Plain(const CanFrame& f) noexcept { return !f.extended && !f.rtr && !f.error; }

// Expedited download command specifier for n data bytes: 0x23, 0x27, 0x2B, 0x2F.
std::uint8_t DownloadCs(std::uint8_t size) noexcept {
  return static_cast<std::uint8_t>(0x23 | ((4 - size) << 2));
}
std::uint8_t UploadReplyCs(std::uint8_t size) noexcept {
  return static_cast<std::uint8_t>(0x43 | ((4 - size) << 2));
}

void FillSdo(CanFrame& f, std::uint8_t cs, const SdoMessage& m, std::uint32_t data) noexcept {
  f.data[0] = cs;
  PutLe(&f.data[1], m.index, 2);
  f.data[3] = m.subindex;
  PutLe(&f.data[4], data, 4);
}

}  // namespace

CanFrame NmtFrame(NmtCommand command, std::uint8_t node) noexcept {
  CanFrame f = Frame(kNmtId, 2);
  f.data[0] = static_cast<std::uint8_t>(command);
  f.data[1] = node;
  return f;
}

bool DecodeNmt(const CanFrame& f, NmtCommand& command, std::uint8_t& node) noexcept {
  if (!Plain(f) || f.id != kNmtId || f.len != 2) return false;
  command = static_cast<NmtCommand>(f.data[0]);
  node = f.data[1];
  return true;
}

CanFrame SyncFrame() noexcept { return Frame(kSyncId, 0); }
bool IsSync(const CanFrame& f) noexcept { return Plain(f) && f.id == kSyncId && f.len <= 1; }

CanFrame HeartbeatFrame(std::uint8_t node, NmtState state) noexcept {
  CanFrame f = Frame(kHeartbeatBase + node, 1);
  f.data[0] = static_cast<std::uint8_t>(state);
  return f;
}

bool DecodeHeartbeat(const CanFrame& f, std::uint8_t& node, NmtState& state) noexcept {
  if (!Plain(f) || f.id <= kHeartbeatBase || f.id > kHeartbeatBase + 127 || f.len != 1) {
    return false;
  }
  node = static_cast<std::uint8_t>(f.id - kHeartbeatBase);
  state = static_cast<NmtState>(f.data[0] & 0x7F);
  return true;
}

CanFrame EmcyFrame(std::uint8_t node, const Emcy& e) noexcept {
  CanFrame f = Frame(kEmcyBase + node, 8);
  PutLe(&f.data[0], e.error_code, 2);
  f.data[2] = e.error_register;
  for (int i = 0; i < 5; ++i) f.data[3 + i] = e.vendor[i];
  return f;
}

bool DecodeEmcy(const CanFrame& f, std::uint8_t& node, Emcy& e) noexcept {
  if (!Plain(f) || f.id <= kEmcyBase || f.id > kEmcyBase + 127 || f.len != 8) return false;
  node = static_cast<std::uint8_t>(f.id - kEmcyBase);
  e.error_code = static_cast<std::uint16_t>(GetLe(&f.data[0], 2));
  e.error_register = f.data[2];
  for (int i = 0; i < 5; ++i) e.vendor[i] = f.data[3 + i];
  return true;
}

SdoMessage SdoDownload(std::uint16_t index, std::uint8_t subindex, std::uint32_t value,
                       std::uint8_t size) noexcept {
  SdoMessage m;
  m.kind = SdoMessage::Kind::kDownload;
  m.index = index;
  m.subindex = subindex;
  m.value = value;
  m.size = size;
  return m;
}

CanFrame SdoRequestFrame(std::uint8_t node, const SdoMessage& m) noexcept {
  CanFrame f = Frame(kSdoClientToServer + node, 8);
  switch (m.kind) {
    case SdoMessage::Kind::kDownload:
      FillSdo(f, DownloadCs(m.size), m, m.value);
      break;
    case SdoMessage::Kind::kUpload:
      FillSdo(f, 0x40, m, 0);
      break;
    default:
      FillSdo(f, 0x80, m, m.value);
      break;  // abort
  }
  return f;
}

CanFrame SdoReplyFrame(std::uint8_t node, const SdoMessage& m) noexcept {
  CanFrame f = Frame(kSdoServerToClient + node, 8);
  switch (m.kind) {
    case SdoMessage::Kind::kDownloadAck:
      FillSdo(f, 0x60, m, 0);
      break;
    case SdoMessage::Kind::kUploadReply:
      FillSdo(f, UploadReplyCs(m.size), m, m.value);
      break;
    default:
      FillSdo(f, 0x80, m, m.value);
      break;  // abort
  }
  return f;
}

namespace {
bool DecodeSdo(const CanFrame& f, std::uint32_t id, bool request, SdoMessage& m) noexcept {
  if (!Plain(f) || f.id != id || f.len != 8) return false;
  const std::uint8_t cs = f.data[0];
  m.index = static_cast<std::uint16_t>(GetLe(&f.data[1], 2));
  m.subindex = f.data[3];
  m.value = GetLe(&f.data[4], 4);
  m.size = 4;
  if (cs == 0x80) {
    m.kind = SdoMessage::Kind::kAbort;
    return true;
  }
  if (request) {
    if ((cs & 0xF3) == 0x23) {  // expedited download with size indicated
      m.kind = SdoMessage::Kind::kDownload;
      m.size = static_cast<std::uint8_t>(4 - ((cs >> 2) & 0x3));
      if (m.size == 3) return false;  // hapnet never writes 3-byte objects
      m.value &= m.size == 4 ? 0xFFFFFFFFu : ((1u << (8 * m.size)) - 1);
      return true;
    }
    if (cs == 0x40) {
      m.kind = SdoMessage::Kind::kUpload;
      m.value = 0;
      return true;
    }
    return false;
  }
  if (cs == 0x60) {
    m.kind = SdoMessage::Kind::kDownloadAck;
    m.value = 0;
    return true;
  }
  if ((cs & 0xF3) == 0x43) {
    m.kind = SdoMessage::Kind::kUploadReply;
    m.size = static_cast<std::uint8_t>(4 - ((cs >> 2) & 0x3));
    m.value &= m.size == 4 ? 0xFFFFFFFFu : ((1u << (8 * m.size)) - 1);
    return true;
  }
  return false;
}
}  // namespace

bool DecodeSdoRequest(const CanFrame& f, std::uint8_t node, SdoMessage& m) noexcept {
  return DecodeSdo(f, kSdoClientToServer + node, true, m);
}

bool DecodeSdoReply(const CanFrame& f, std::uint8_t node, SdoMessage& m) noexcept {
  return DecodeSdo(f, kSdoServerToClient + node, false, m);
}

const char* AbortCodeText(std::uint32_t code) noexcept {
  switch (code) {
    case kAbortTimeout:
      return "SDO protocol timed out";
    case kAbortUnsupportedCommand:
      return "client/server command specifier not valid or unknown";
    case kAbortReadOnly:
      return "attempt to write a read only object";
    case kAbortNoObject:
      return "object does not exist in the object dictionary";
    case kAbortLengthMismatch:
      return "data type does not match, length of service parameter does not match";
    case kAbortNoSubindex:
      return "sub-index does not exist";
    case kAbortValueRange:
      return "invalid value for parameter (download only)";
    case kAbortGeneral:
      return "general error";
    case kAbortWrongState:
      return "data cannot be transferred because of the present device state";
    default:
      return "unknown abort code";
  }
}

CanFrame RpdoFrame(std::uint8_t node, const RpdoCst& p) noexcept {
  CanFrame f = Frame(kRpdo1Base + node, 4);
  PutLe(&f.data[0], p.controlword, 2);
  PutLe(&f.data[2], static_cast<std::uint16_t>(p.target_torque_permille), 2);
  return f;
}

bool DecodeRpdo(const CanFrame& f, std::uint8_t node, RpdoCst& p) noexcept {
  if (!Plain(f) || f.id != kRpdo1Base + node || f.len != 4) return false;
  p.controlword = static_cast<std::uint16_t>(GetLe(&f.data[0], 2));
  p.target_torque_permille = static_cast<std::int16_t>(GetLe(&f.data[2], 2));
  return true;
}

CanFrame TpdoFrame(std::uint8_t node, const TpdoCst& p) noexcept {
  CanFrame f = Frame(kTpdo1Base + node, 8);
  PutLe(&f.data[0], p.statusword, 2);
  PutLe(&f.data[2], static_cast<std::uint32_t>(p.position_counts), 4);
  PutLe(&f.data[6], static_cast<std::uint16_t>(p.torque_actual_permille), 2);
  return f;
}

bool DecodeTpdo(const CanFrame& f, std::uint8_t node, TpdoCst& p) noexcept {
  if (!Plain(f) || f.id != kTpdo1Base + node || f.len != 8) return false;
  p.statusword = static_cast<std::uint16_t>(GetLe(&f.data[0], 2));
  p.position_counts = static_cast<std::int32_t>(GetLe(&f.data[2], 4));
  p.torque_actual_permille = static_cast<std::int16_t>(GetLe(&f.data[6], 2));
  return true;
}

const char* DriveStateName(DriveState s) noexcept {
  switch (s) {
    case DriveState::kNotReadyToSwitchOn:
      return "not ready to switch on";
    case DriveState::kSwitchOnDisabled:
      return "switch on disabled";
    case DriveState::kReadyToSwitchOn:
      return "ready to switch on";
    case DriveState::kSwitchedOn:
      return "switched on";
    case DriveState::kOperationEnabled:
      return "operation enabled";
    case DriveState::kQuickStopActive:
      return "quick stop active";
    case DriveState::kFaultReactionActive:
      return "fault reaction active";
    case DriveState::kFault:
      return "fault";
  }
  return "?";
}

DriveState DecodeStatusword(std::uint16_t sw) noexcept {
  if ((sw & 0x4F) == 0x00) return DriveState::kNotReadyToSwitchOn;
  if ((sw & 0x4F) == 0x40) return DriveState::kSwitchOnDisabled;
  if ((sw & 0x6F) == 0x21) return DriveState::kReadyToSwitchOn;
  if ((sw & 0x6F) == 0x23) return DriveState::kSwitchedOn;
  if ((sw & 0x6F) == 0x27) return DriveState::kOperationEnabled;
  if ((sw & 0x6F) == 0x07) return DriveState::kQuickStopActive;
  if ((sw & 0x4F) == 0x0F) return DriveState::kFaultReactionActive;
  if ((sw & 0x4F) == 0x08) return DriveState::kFault;
  return DriveState::kNotReadyToSwitchOn;
}

std::uint16_t EncodeStatusword(DriveState s) noexcept {
  constexpr std::uint16_t kVoltage = 0x10;
  switch (s) {
    case DriveState::kNotReadyToSwitchOn:
      return 0x0000;
    case DriveState::kSwitchOnDisabled:
      return 0x0040;
    case DriveState::kReadyToSwitchOn:
      return 0x0021 | kVoltage;
    case DriveState::kSwitchedOn:
      return 0x0023 | kVoltage;
    case DriveState::kOperationEnabled:
      return 0x0027 | kVoltage;
    case DriveState::kQuickStopActive:
      return 0x0007 | kVoltage;
    case DriveState::kFaultReactionActive:
      return 0x000F | kVoltage;
    case DriveState::kFault:
      return 0x0008 | kVoltage;
  }
  return 0;
}

std::uint16_t ControlwordTowardsEnabled(DriveState s, bool toggle) noexcept {
  switch (s) {
    case DriveState::kSwitchOnDisabled:
      return kCwShutdown;
    case DriveState::kReadyToSwitchOn:
      return kCwSwitchOn;
    case DriveState::kSwitchedOn:
    case DriveState::kOperationEnabled:
      return kCwEnableOperation;
    case DriveState::kFault:
      return toggle ? kCwFaultReset : kCwDisableVoltage;
    default:
      return kCwDisableVoltage;
  }
}

void Cia402StateMachine::ApplyControlword(std::uint16_t cw) noexcept {
  const bool reset_bit = (cw & 0x80) != 0;
  const bool reset_edge = reset_bit && !last_reset_bit_;
  last_reset_bit_ = reset_bit;
  if (state_ == DriveState::kFault) {
    if (reset_edge) state_ = DriveState::kSwitchOnDisabled;
    return;
  }
  if (state_ == DriveState::kFaultReactionActive || reset_bit) return;
  const bool disable_voltage = (cw & 0x82) == 0x00;
  const bool quick_stop = (cw & 0x86) == 0x02;
  const bool shutdown = (cw & 0x87) == 0x06;
  const bool switch_on = (cw & 0x8F) == 0x07;
  const bool enable = (cw & 0x8F) == 0x0F;
  switch (state_) {
    case DriveState::kNotReadyToSwitchOn:
      break;
    case DriveState::kSwitchOnDisabled:
      if (shutdown) state_ = DriveState::kReadyToSwitchOn;
      break;
    case DriveState::kReadyToSwitchOn:
      if (disable_voltage || quick_stop)
        state_ = DriveState::kSwitchOnDisabled;
      else if (switch_on || enable)
        state_ = DriveState::kSwitchedOn;
      break;
    case DriveState::kSwitchedOn:
      if (disable_voltage || quick_stop)
        state_ = DriveState::kSwitchOnDisabled;
      else if (shutdown)
        state_ = DriveState::kReadyToSwitchOn;
      else if (enable)
        state_ = DriveState::kOperationEnabled;
      break;
    case DriveState::kOperationEnabled:
      if (disable_voltage)
        state_ = DriveState::kSwitchOnDisabled;
      else if (quick_stop)
        state_ = DriveState::kQuickStopActive;
      else if (shutdown)
        state_ = DriveState::kReadyToSwitchOn;
      else if (switch_on)
        state_ = DriveState::kSwitchedOn;
      break;
    case DriveState::kQuickStopActive:
      if (disable_voltage) state_ = DriveState::kSwitchOnDisabled;
      break;
    default:
      break;
  }
}

void Cia402StateMachine::Fault() noexcept {
  if (state_ != DriveState::kFault) state_ = DriveState::kFaultReactionActive;
}

void Cia402StateMachine::Tick() noexcept {
  if (state_ == DriveState::kFaultReactionActive) state_ = DriveState::kFault;
  if (state_ == DriveState::kNotReadyToSwitchOn) state_ = DriveState::kSwitchOnDisabled;
}

}  // namespace hapnet::can::canopen
