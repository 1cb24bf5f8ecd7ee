#pragma once
/// @file
/// Reports participants that show up on the domain but never match this node's topics.

#include <atomic>
#include <cstdint>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "hapnet/dds/dds.hpp"

namespace hapnet::dds {

/// Remote participants announce themselves (SPDP) whether or not they can authenticate. With
/// DDS Security on, one that has matched none of this participant's readers and writers for a
/// grace time failed authentication (no credentials, another CA), holds no permission for these
/// topics, or simply uses other topics (another system's prefix on the same domain): its
/// samples never reach the node, and this reports it. Setup and Poll() run
/// outside the real-time loop.
class PeerWatch {
 public:
  /// Watches for @p p, whose endpoints are @p readers and @p writers.
  /// @throws DdsError if the builtin participant reader cannot be created.
  PeerWatch(const Participant& p, std::vector<dds_entity_t> readers,
            std::vector<dds_entity_t> writers);
  /// Looks at the participants announced so far. @return one line for each participant that
  /// has now been unmatched for @p grace_ns (reported once; again if it rematches and drops).
  /// Unit: [ns] (CLOCK_MONOTONIC for @p now_ns).
  std::vector<std::string> Poll(std::int64_t now_ns, std::int64_t grace_ns);
  /// Participants reported so far.
  std::uint64_t reported() const noexcept { return reported_; }

 private:
  struct Seen {
    std::int64_t first_ns;
    bool reported;
  };
  std::vector<std::string> MatchedParticipants() const;
  Entity reader_;
  std::vector<dds_entity_t> readers_, writers_;
  std::string own_;
  std::map<std::string, Seen> seen_;
  std::uint64_t reported_ = 0;
};

/// A PeerWatch on a thread of its own, polling every second with a 3 s grace, each report logged
/// as a spdlog warning "<who>: security: ...". Cyclone's builtin-topic and matching calls can
/// wait for its discovery locks for a good part of a second while peers (re)authenticate, so
/// the caller's threads (event logging, sample handling) never wait for them.
class PeerWatchThread {
 public:
  /// A legitimate peer authenticates and matches well within this (about 0.1-0.5 s here).
  static constexpr std::int64_t kGraceNs = 3'000'000'000;
  /// Starts watching for @p p (see PeerWatch). @throws DdsError as PeerWatch does.
  PeerWatchThread(const Participant& p, std::vector<dds_entity_t> readers,
                  std::vector<dds_entity_t> writers, std::string who);
  /// Stops and joins the thread.
  ~PeerWatchThread();
  PeerWatchThread(const PeerWatchThread&) = delete;
  PeerWatchThread& operator=(const PeerWatchThread&) = delete;
  /// Participants reported so far; any thread.
  std::uint64_t reported() const noexcept { return reported_.load(); }

 private:
  PeerWatch watch_;
  std::string who_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint64_t> reported_{0};
  std::thread thread_;
};

}  // namespace hapnet::dds
