#pragma once
/// @file
/// Reports participants that show up on the domain but never match this node's topics.

#include <cstdint>
#include <map>
#include <string>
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

}  // namespace hapnet::dds
