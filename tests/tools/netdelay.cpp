// hapnet-test-netdelay: a network delay made by the kernel, below hapnet and Cyclone DDS, where
// the kernel has no netem. An iptables rule hands packets to NFQUEUE --queue-num Q; this program
// takes each, and the kernel holds it until this program accepts it, --delay-ms after it
// arrived (plus a uniform --jitter-ms, order kept). Run in the network namespace of the rule.
// At SIGTERM/SIGINT every held packet is accepted, and the statistics (packets, the largest
// number held, how late each was released against its due time) are written as JSON to
// --stats (or stdout). The delay counts from when this program reads the packet's notification
// (microseconds after the kernel queued it). Exit code 0, 1 when the queue cannot be bound,
// CLI11's codes on bad usage.
#include <arpa/inet.h>
#include <linux/netfilter.h>
#include <poll.h>
#include <sched.h>
#include <sys/socket.h>
#include <time.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

extern "C" {
#include <libnetfilter_queue/libnetfilter_queue.h>
}

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <deque>
#include <iostream>
#include <random>
#include <stdexcept>

#include "hapnet/config/files.hpp"
#include "hapnet/latency/histogram.hpp"

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

std::int64_t NowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

struct Held {
  std::uint32_t id = 0;
  std::int64_t due_ns = 0;
};

struct State {
  std::deque<Held> held;
  std::int64_t delay_ns = 0;
  std::int64_t jitter_ns = 0;
  std::int64_t last_due_ns = 0;
  std::mt19937_64 rng{1};
  std::uint64_t packets = 0;
  std::size_t max_held = 0;
  hapnet::latency::LatencyHistogram late;  // release time - due time, per packet
};

int OnPacket(nfq_q_handle*, nfgenmsg*, nfq_data* nfa, void* data) {
  auto* s = static_cast<State*>(data);
  const nfqnl_msg_packet_hdr* ph = nfq_get_msg_packet_hdr(nfa);
  if (ph == nullptr) return 0;
  std::int64_t due = NowNs() + s->delay_ns;
  if (s->jitter_ns > 0) {
    due += static_cast<std::int64_t>(
        std::uniform_real_distribution<double>(0.0, static_cast<double>(s->jitter_ns))(s->rng));
  }
  // The order is kept: a packet is never released before one that came earlier.
  due = std::max(due, s->last_due_ns);
  s->last_due_ns = due;
  s->held.push_back({ntohl(ph->packet_id), due});
  s->max_held = std::max(s->max_held, s->held.size());
  ++s->packets;
  return 0;
}

// Hands every notification the kernel has ready to OnPacket, without waiting. Overflows (the
// kernel dropped notifications; its queue kept the packets) are counted, not fatal.
void DrainNotifications(nfq_handle* h, int fd, std::uint64_t& overflows) {
  alignas(8) static char buffer[1 << 16];
  for (;;) {
    const ssize_t n = recv(fd, buffer, sizeof buffer, MSG_DONTWAIT);
    if (n > 0) {
      nfq_handle_packet(h, buffer, static_cast<int>(n));
    } else if (n < 0 && errno == ENOBUFS) {
      ++overflows;
    } else {
      return;
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hapnet-test-netdelay: delays the packets of an NFQUEUE"};
  int queue = 0;
  double delay_ms = 0.0, jitter_ms = 0.0;
  int priority = 0;
  std::string stats;
  app.add_option("--queue", queue, "NFQUEUE number of the iptables rule")
      ->check(CLI::Range(0, 65535));
  app.add_option("--delay-ms", delay_ms, "delay of every packet [ms]")
      ->required()
      ->check(CLI::Range(0.0, 10000.0));
  app.add_option("--jitter-ms", jitter_ms, "uniform extra delay up to this [ms]")
      ->check(CLI::Range(0.0, 10000.0));
  app.add_option("--priority", priority, "SCHED_FIFO priority (0: normal scheduling)")
      ->check(CLI::Range(0, 99));
  app.add_option("--stats", stats, "JSON file for the statistics (default: stdout)");
  double batch_us = 0.0;
  app.add_option("--batch-us", batch_us,
                 "release what is due together, waking at most this long after the first due "
                 "time (0: one verdict per packet, on time) [us]")
      ->check(CLI::Range(0.0, 10000.0));
  CLI11_PARSE(app, argc, argv);

  const auto batch_ns = static_cast<std::int64_t>(batch_us * 1e3);
  State s;
  s.delay_ns = static_cast<std::int64_t>(delay_ms * 1e6);
  s.jitter_ns = static_cast<std::int64_t>(jitter_ms * 1e6);
  if (priority > 0) {
    sched_param sp{};
    sp.sched_priority = priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      std::fprintf(stderr, "hapnet-test-netdelay: SCHED_FIFO %d: %s\n", priority,
                   std::strerror(errno));
      return 1;
    }
  }
  nfq_handle* h = nfq_open();
  if (h == nullptr) {
    std::fprintf(stderr, "hapnet-test-netdelay: nfq_open: %s (root? nfnetlink_queue?)\n",
                 std::strerror(errno));
    return 1;
  }
  nfq_bind_pf(h, AF_INET);
  nfq_q_handle* qh = nfq_create_queue(h, static_cast<std::uint16_t>(queue), &OnPacket, &s);
  if (qh == nullptr) {
    std::fprintf(stderr, "hapnet-test-netdelay: queue %d: %s (already bound?)\n", queue,
                 std::strerror(errno));
    nfq_close(h);
    return 1;
  }
  if (nfq_set_mode(qh, NFQNL_COPY_META, 0) < 0) {
    std::fprintf(stderr, "hapnet-test-netdelay: metadata mode: %s\n", std::strerror(errno));
    nfq_destroy_queue(qh);
    nfq_close(h);
    return 1;
  }
  nfq_set_queue_maxlen(qh, 65536);
  nfnl_rcvbufsiz(nfq_nfnlh(h), 16 << 20);
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);
  const int fd = nfq_fd(h);
  std::fprintf(stderr, "hapnet-test-netdelay: queue %d, delay %.3f ms, jitter %.3f ms\n", queue,
               delay_ms, jitter_ms);
  std::uint64_t overflows = 0;
  while (!g_stop) {
    const std::int64_t now = NowNs();
    if (batch_ns == 0) {
      while (!s.held.empty() && s.held.front().due_ns <= now) {
        nfq_set_verdict(qh, s.held.front().id, NF_ACCEPT, 0, nullptr);
        s.late.Add(NowNs() - s.held.front().due_ns);
        s.held.pop_front();
      }
    } else if (!s.held.empty() && s.held.front().due_ns <= now) {
      // Everything due goes in one verdict: the kernel accepts every queued packet up to that
      // id, and the ids rise in the order the packets came (which the due times keep).
      std::uint32_t last = 0;
      const std::int64_t released = NowNs();
      while (!s.held.empty() && s.held.front().due_ns <= now) {
        last = s.held.front().id;
        s.late.Add(released - s.held.front().due_ns);
        s.held.pop_front();
      }
      nfq_set_verdict_batch(qh, last, NF_ACCEPT);
    }
    timespec wait{0, 100000000};  // at most 0.1 s, to see a signal
    if (!s.held.empty()) {
      // With --batch-us, the wake-up waits that long past the first due time, so that the
      // packets due meanwhile go with it: fewer wake-ups and verdicts at 10 kHz.
      const std::int64_t left =
          std::max<std::int64_t>(0, s.held.front().due_ns + batch_ns - NowNs());
      wait = {static_cast<time_t>(left / 1000000000), static_cast<long>(left % 1000000000)};
    }
    pollfd p{fd, POLLIN, 0};
    if (ppoll(&p, 1, &wait, nullptr) > 0) DrainNotifications(h, fd, overflows);
  }
  // What is still held, and what the kernel has queued but not yet notified, goes through.
  DrainNotifications(h, fd, overflows);
  for (const Held& e : s.held) nfq_set_verdict(qh, e.id, NF_ACCEPT, 0, nullptr);
  nfq_destroy_queue(qh);
  nfq_close(h);

  const nlohmann::json j = {{"queue", queue},
                            {"delay_ms", delay_ms},
                            {"jitter_ms", jitter_ms},
                            {"packets", s.packets},
                            {"max_held", s.max_held},
                            {"notification_overflows", overflows},
                            {"late_p50_us", static_cast<double>(s.late.Percentile(50.0)) * 1e-3},
                            {"late_p99_us", static_cast<double>(s.late.Percentile(99.0)) * 1e-3},
                            {"late_max_us", static_cast<double>(s.late.max_ns()) * 1e-3}};
  if (stats.empty()) {
    std::cout << j.dump() << '\n';
    return 0;
  }
  try {
    hapnet::config::WriteFileAtomically(stats, j.dump() + '\n');
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "hapnet-test-netdelay: %s\n", e.what());
    return 1;
  }
  return 0;
}
