#include "hapnet/can/transport.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <netdb.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include "hapnet/can/cannelloni.hpp"

namespace hapnet::can {
namespace {

std::runtime_error SysError(const std::string& what) {
  return std::runtime_error(what + ": " + std::strerror(errno));
}

bool WaitFd(int fd, std::int64_t timeout_ns) noexcept {
  pollfd p{fd, POLLIN, 0};
  if (timeout_ns < 0) timeout_ns = 0;
  // ppoll keeps sub-millisecond timeouts (poll would round 100 us down to a busy loop).
  const timespec ts{static_cast<time_t>(timeout_ns / 1000000000),
                    static_cast<long>(timeout_ns % 1000000000)};
  return ppoll(&p, 1, &ts, nullptr) > 0;
}

bool Passes(const std::vector<IdFilter>& filters, const CanFrame& f) noexcept {
  if (filters.empty() || f.error) return true;
  for (const IdFilter& flt : filters) {
    if ((f.id & flt.mask) == (flt.id & flt.mask)) return true;
  }
  return false;
}

// Updates the bus state from a Linux error frame (can_id has CAN_ERR_FLAG).
void ApplyErrorFrame(const CanFrame& f, BusState& state, TransportStats& stats) noexcept {
  ++stats.error_frames;
  if (f.id & CAN_ERR_BUSOFF) {
    state = BusState::kBusOff;
    ++stats.bus_off;
  }
  if (f.id & CAN_ERR_CRTL) {
    ++stats.controller_problems;
    const std::uint8_t c = f.len > 1 ? f.data[1] : 0;
    if (c & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE)) {
      state = BusState::kPassive;
    } else if (c & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING)) {
      if (state != BusState::kBusOff) state = BusState::kWarning;
    }
#ifdef CAN_ERR_CRTL_ACTIVE
    if (c & CAN_ERR_CRTL_ACTIVE) state = BusState::kActive;
#endif
  }
  if (f.id & CAN_ERR_RESTARTED) state = BusState::kActive;
}

class SocketCanTransport final : public Transport {
 public:
  SocketCanTransport(const std::string& iface, const std::vector<IdFilter>& filters, bool fd)
      : iface_(iface), fd_mode_(fd) {
    sock_ = socket(PF_CAN, SOCK_RAW, CAN_RAW);
    if (sock_ < 0) throw SysError("socketcan:" + iface + ": socket(PF_CAN) failed (no AF_CAN?)");
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, iface.c_str(), IFNAMSIZ - 1);
    if (ioctl(sock_, SIOCGIFINDEX, &ifr) < 0) {
      const auto e = SysError("socketcan:" + iface + ": no such CAN interface");
      close(sock_);
      throw e;
    }
    if (!filters.empty()) {
      std::vector<can_filter> kf;
      for (const IdFilter& f : filters) kf.push_back({f.id, f.mask | CAN_EFF_FLAG | CAN_RTR_FLAG});
      if (setsockopt(sock_, SOL_CAN_RAW, CAN_RAW_FILTER, kf.data(),
                     static_cast<socklen_t>(kf.size() * sizeof(can_filter))) < 0) {
        const auto e = SysError("socketcan:" + iface + ": setting the ID filters failed");
        close(sock_);
        throw e;
      }
    }
    can_err_mask_t err = CAN_ERR_BUSOFF | CAN_ERR_CRTL | CAN_ERR_TX_TIMEOUT | CAN_ERR_RESTARTED;
    setsockopt(sock_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err, sizeof(err));
    if (fd) {
      const int on = 1;
      if (setsockopt(sock_, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof(on)) < 0) {
        const auto e = SysError("socketcan:" + iface + ": CAN FD not supported (MTU 72 needed)");
        close(sock_);
        throw e;
      }
    }
    const int on = 1;
    setsockopt(sock_, SOL_SOCKET, SO_TIMESTAMP, &on, sizeof(on));
    setsockopt(sock_, SOL_SOCKET, SO_RXQ_OVFL, &on, sizeof(on));
    fcntl(sock_, F_SETFL, fcntl(sock_, F_GETFL) | O_NONBLOCK);
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (bind(sock_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) < 0) {
      const auto e = SysError("socketcan:" + iface + ": bind failed");
      close(sock_);
      throw e;
    }
  }
  ~SocketCanTransport() override { close(sock_); }

  SendResult Send(const CanFrame& f) noexcept override {
    // The kernel refuses an FD frame on a classic socket (EINVAL); no system call for it.
    if (f.fd && !fd_mode_) {
      ++stats_.tx_errors;
      return SendResult::kError;
    }
    canfd_frame k{};
    k.can_id = LinuxCanId(f);
    k.len = f.len;
    if (f.fd)
      k.flags = static_cast<std::uint8_t>((f.brs ? CANFD_BRS : 0) | (f.esi ? CANFD_ESI : 0));
    std::memcpy(k.data, f.data.data(), f.len);
    const std::size_t size = f.fd ? CANFD_MTU : CAN_MTU;
    const ssize_t n = write(sock_, &k, size);
    if (n == static_cast<ssize_t>(size)) {
      ++stats_.sent;
      return SendResult::kOk;
    }
    if (errno == ENOBUFS || errno == EAGAIN) {
      ++stats_.tx_queue_full;
      return SendResult::kQueueFull;
    }
    ++stats_.tx_errors;
    return SendResult::kError;
  }

  int Receive(CanFrame* out, int max) noexcept override {
    int count = 0;
    while (count < max) {
      canfd_frame k{};
      iovec iov{&k, sizeof(k)};
      char control[CMSG_SPACE(sizeof(timeval)) + CMSG_SPACE(sizeof(std::uint32_t))];
      msghdr msg{};
      msg.msg_iov = &iov;
      msg.msg_iovlen = 1;
      msg.msg_control = control;
      msg.msg_controllen = sizeof(control);
      const ssize_t n = recvmsg(sock_, &msg, MSG_DONTWAIT);
      if (n < 0) {
        if (errno != EAGAIN && errno != EWOULDBLOCK) ++stats_.rx_errors;
        break;
      }
      CanFrame& f = out[count];
      f = CanFrame{};
      SetFromLinuxCanId(f, k.can_id);
      f.fd = n == static_cast<ssize_t>(CANFD_MTU);
      f.brs = f.fd && (k.flags & CANFD_BRS);
      f.esi = f.fd && (k.flags & CANFD_ESI);
      f.len = k.len;
      std::memcpy(f.data.data(), k.data, k.len <= 64 ? k.len : 64);
      for (cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_TIMESTAMP) {
          timeval tv{};
          std::memcpy(&tv, CMSG_DATA(c), sizeof(tv));
          f.rx_time_ns = static_cast<std::int64_t>(tv.tv_sec) * 1000000000LL + tv.tv_usec * 1000LL;
        } else if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
          std::uint32_t dropped = 0;
          std::memcpy(&dropped, CMSG_DATA(c), sizeof(dropped));
          stats_.rx_overflows = dropped;
        }
      }
      if (f.error) ApplyErrorFrame(f, state_, stats_);
      ++stats_.received;
      ++count;
    }
    return count;
  }

  bool WaitReadable(std::int64_t timeout_ns) noexcept override { return WaitFd(sock_, timeout_ns); }
  BusState bus_state() const noexcept override { return state_; }
  const TransportStats& stats() const noexcept override { return stats_; }
  std::string name() const override { return "socketcan:" + iface_; }

 private:
  std::string iface_;
  bool fd_mode_;
  int sock_ = -1;
  BusState state_ = BusState::kActive;
  TransportStats stats_;
};

// cannelloni over UDP: frames are batched by Send() and leave as one datagram in Flush().
class CannelloniTransport final : public Transport {
 public:
  CannelloniTransport(const std::string& spec, const std::string& host, int port, int local_port,
                      const std::vector<IdFilter>& filters)
      : spec_(spec), filters_(filters) {
    sock_ = socket(AF_INET, SOCK_DGRAM, 0);
    if (sock_ < 0) throw SysError(spec + ": socket failed");
    sockaddr_in local{};
    local.sin_family = AF_INET;
    local.sin_port = htons(static_cast<std::uint16_t>(local_port));
    local.sin_addr.s_addr = htonl(INADDR_ANY);
    if (local_port > 0 && bind(sock_, reinterpret_cast<sockaddr*>(&local), sizeof(local)) < 0) {
      const auto e = SysError(spec + ": cannot bind UDP port " + std::to_string(local_port));
      close(sock_);
      throw e;
    }
    addrinfo hints{};
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_DGRAM;
    addrinfo* res = nullptr;
    if (getaddrinfo(host.c_str(), nullptr, &hints, &res) != 0 || res == nullptr) {
      close(sock_);
      throw std::runtime_error(spec + ": cannot resolve host '" + host + "'");
    }
    remote_ = *reinterpret_cast<sockaddr_in*>(res->ai_addr);
    remote_.sin_port = htons(static_cast<std::uint16_t>(port));
    freeaddrinfo(res);
    fcntl(sock_, F_SETFL, fcntl(sock_, F_GETFL) | O_NONBLOCK);
  }
  ~CannelloniTransport() override { close(sock_); }

  SendResult Send(const CanFrame& f) noexcept override {
    if (pending_ == kMaxPending) Flush();
    if (pending_ == kMaxPending) {
      ++stats_.tx_queue_full;
      return SendResult::kQueueFull;
    }
    tx_frames_[pending_++] = f;
    // Keep each datagram within the packet limit (worst case 64-byte FD frames).
    std::uint8_t probe[kCannelloniMaxPacket];
    if (EncodeCannelloni(seq_, tx_frames_, pending_, probe, sizeof(probe)) == 0) {
      --pending_;
      Flush();
      tx_frames_[pending_++] = f;
    }
    return SendResult::kOk;
  }

  void Flush() noexcept override {
    if (pending_ == 0) return;
    std::uint8_t packet[kCannelloniMaxPacket];
    const std::size_t size = EncodeCannelloni(seq_++, tx_frames_, pending_, packet, sizeof(packet));
    const ssize_t n = size == 0
                          ? -1
                          : sendto(sock_, packet, size, 0,
                                   reinterpret_cast<const sockaddr*>(&remote_), sizeof(remote_));
    if (n == static_cast<ssize_t>(size)) {
      stats_.sent += pending_;
    } else if (errno == ENOBUFS || errno == EAGAIN) {
      stats_.tx_queue_full += pending_;
    } else {
      stats_.tx_errors += pending_;
    }
    pending_ = 0;
  }

  int Receive(CanFrame* out, int max) noexcept override {
    int count = 0;
    while (count < max) {
      if (reading_) {
        CanFrame f;
        if (reader_.Next(f)) {
          f.rx_time_ns = rx_time_ns_;
          ++stats_.received;
          if (f.error) ApplyErrorFrame(f, state_, stats_);
          if (Passes(filters_, f)) out[count++] = f;
          continue;
        }
        // The frames of a bad datagram before the bad one are kept; the rest are counted.
        if (reader_.error() != DecodeError::kOk) {
          ++stats_.malformed;
          stats_.malformed_frames_dropped += reader_.announced() - reader_.decoded();
        }
        reading_ = false;
      }
      const ssize_t n = recv(sock_, packet_.data(), packet_.size(), MSG_DONTWAIT | MSG_TRUNC);
      if (n < 0) {
        if (errno != EAGAIN && errno != EWOULDBLOCK) ++stats_.rx_errors;
        break;
      }
      if (static_cast<std::size_t>(n) > packet_.size()) {  // cannot happen with a UDP socket
        ++stats_.malformed;
        continue;
      }
      timespec now{};
      clock_gettime(CLOCK_REALTIME, &now);
      rx_time_ns_ = static_cast<std::int64_t>(now.tv_sec) * 1000000000LL + now.tv_nsec;
      if (reader_.Open(packet_.data(), static_cast<std::size_t>(n)) != DecodeError::kOk &&
          reader_.error() != DecodeError::kTrailingBytes) {
        ++stats_.malformed;
        continue;
      }
      reading_ = true;
    }
    return count;
  }

  bool WaitReadable(std::int64_t timeout_ns) noexcept override {
    return (reading_ && reader_.decoded() < reader_.announced() &&
            reader_.error() == DecodeError::kOk) ||
           WaitFd(sock_, timeout_ns);
  }
  BusState bus_state() const noexcept override { return state_; }
  const TransportStats& stats() const noexcept override { return stats_; }
  std::string name() const override { return spec_; }

 private:
  static constexpr std::size_t kMaxPending = 128;
  std::string spec_;
  std::vector<IdFilter> filters_;
  int sock_ = -1;
  sockaddr_in remote_{};
  std::uint8_t seq_ = 0;
  CanFrame tx_frames_[kMaxPending];
  std::size_t pending_ = 0;
  // Any datagram upstream cannelloni can send (it fills up to its MTU or -m bytes), read frame
  // by frame so that its frame count has no limit here.
  std::vector<std::uint8_t> packet_ = std::vector<std::uint8_t>(kCannelloniMaxDatagram);
  CannelloniReader reader_;
  bool reading_ = false;
  std::int64_t rx_time_ns_ = 0;
  BusState state_ = BusState::kActive;
  TransportStats stats_;
};

int ParsePort(const std::string& spec, const std::string& text) {
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || v < 1 || v > 65535) {
    throw std::runtime_error(spec + ": '" + text + "' is not a UDP port (1-65535)");
  }
  return static_cast<int>(v);
}

}  // namespace

const char* BusStateName(BusState s) noexcept {
  switch (s) {
    case BusState::kActive:
      return "error-active";
    case BusState::kWarning:
      return "error-warning";
    case BusState::kPassive:
      return "error-passive";
    case BusState::kBusOff:
      return "bus-off";
  }
  return "?";
}

std::unique_ptr<Transport> OpenTransport(const std::string& spec,
                                         const std::vector<IdFilter>& filters, bool fd) {
  const auto colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  const std::string rest = colon == std::string::npos ? "" : spec.substr(colon + 1);
  if (kind == "socketcan") {
    if (rest.empty()) throw std::runtime_error(spec + ": expected socketcan:IFACE");
    return std::make_unique<SocketCanTransport>(rest, filters, fd);
  }
  if (kind == "cannelloni") {
    std::vector<std::string> parts;
    std::size_t start = 0;
    while (true) {
      const auto c = rest.find(':', start);
      parts.push_back(rest.substr(start, c == std::string::npos ? std::string::npos : c - start));
      if (c == std::string::npos) break;
      start = c + 1;
    }
    if (parts.size() < 2 || parts.size() > 3 || parts[0].empty()) {
      throw std::runtime_error(spec + ": expected cannelloni:HOST:PORT[:LOCALPORT]");
    }
    const int port = ParsePort(spec, parts[1]);
    const int local = parts.size() == 3 ? ParsePort(spec, parts[2]) : port;
    return std::make_unique<CannelloniTransport>(spec, parts[0], port, local, filters);
  }
  throw std::runtime_error("unknown CAN transport '" + spec +
                           "' (expected socketcan:IFACE or cannelloni:HOST:PORT[:LOCALPORT])");
}

}  // namespace hapnet::can
