#include "hapnet/dds/peer_watch.hpp"

#include <spdlog/spdlog.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

namespace hapnet::dds {
namespace {

std::string GuidText(const dds_guid_t& g) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%02x%02x%02x%02x:%02x%02x%02x%02x:%02x%02x%02x%02x", g.v[0],
                g.v[1], g.v[2], g.v[3], g.v[4], g.v[5], g.v[6], g.v[7], g.v[8], g.v[9], g.v[10],
                g.v[11]);
  return buf;  // the participant prefix: the last four bytes are the entity id
}

}  // namespace

PeerWatch::PeerWatch(const Participant& p, std::vector<dds_entity_t> readers,
                     std::vector<dds_entity_t> writers)
    : readers_(std::move(readers)), writers_(std::move(writers)) {
  reader_ =
      Entity(Check(dds_create_reader(p.get(), DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr),
                   "creating the DCPSParticipant reader"));
  dds_guid_t g;
  Check(dds_get_guid(p.get(), &g), "reading the participant GUID");
  own_ = GuidText(g);
}

std::vector<std::string> PeerWatch::MatchedParticipants() const {
  using ListFn = dds_return_t (*)(dds_entity_t, dds_instance_handle_t*, size_t);
  using DataFn = dds_builtintopic_endpoint_t* (*)(dds_entity_t, dds_instance_handle_t);
  std::vector<std::string> out;
  const auto add = [&out](const std::vector<dds_entity_t>& endpoints, ListFn list, DataFn data) {
    dds_instance_handle_t handles[64];
    for (const dds_entity_t ep : endpoints) {
      const dds_return_t n = list(ep, handles, 64);
      for (int i = 0; i < std::min<int>(n, 64); ++i) {
        if (dds_builtintopic_endpoint_t* e = data(ep, handles[i])) {
          out.push_back(GuidText(e->participant_key));
          dds_builtintopic_free_endpoint(e);
        }
      }
    }
  };
  add(readers_, dds_get_matched_publications, dds_get_matched_publication_data);
  add(writers_, dds_get_matched_subscriptions, dds_get_matched_subscription_data);
  return out;
}

std::vector<std::string> PeerWatch::Poll(std::int64_t now_ns, std::int64_t grace_ns) {
  void* samples[16];
  dds_sample_info_t infos[16];
  while (true) {
    for (auto& s : samples) s = nullptr;
    const dds_return_t n = dds_take(reader_.get(), samples, infos, 16, 16);
    if (n <= 0) break;
    for (int i = 0; i < n; ++i) {
      const auto* part = static_cast<const dds_builtintopic_participant_t*>(samples[i]);
      const std::string key = GuidText(part->key);
      if (key == own_) continue;
      if (infos[i].instance_state != DDS_IST_ALIVE) {
        seen_.erase(key);
      } else if (!seen_.count(key)) {
        seen_[key] = Seen{now_ns, false};
      }
    }
    dds_return_loan(reader_.get(), samples, n);
  }
  std::vector<std::string> lines;
  const std::vector<std::string> matched = MatchedParticipants();
  for (auto& [key, s] : seen_) {
    const bool is_matched = std::find(matched.begin(), matched.end(), key) != matched.end();
    if (is_matched) {
      s = Seen{now_ns, false};
    } else if (!s.reported && now_ns - s.first_ns >= grace_ns) {
      s.reported = true;
      ++reported_;
      lines.push_back("participant " + key + " has been on the domain for " +
                      std::to_string((now_ns - s.first_ns) / 1'000'000) +
                      " ms without matching any of this node's topics: it failed DDS Security "
                      "authentication, has no permission for them, or uses other topics (another "
                      "topic prefix); none of its data is taken");
    }
  }
  return lines;
}

PeerWatchThread::PeerWatchThread(const Participant& p, std::vector<dds_entity_t> readers,
                                 std::vector<dds_entity_t> writers, std::string who)
    : watch_(p, std::move(readers), std::move(writers)), who_(std::move(who)) {
  thread_ = std::thread([this] {
    while (!stop_.load()) {
      timespec ts{};
      clock_gettime(CLOCK_MONOTONIC, &ts);
      const std::int64_t now = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
      for (const std::string& line : watch_.Poll(now, kGraceNs)) {
        spdlog::warn("{}: security: {}", who_, line);
      }
      reported_.store(watch_.reported());
      for (int i = 0; i < 25 && !stop_.load(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }
  });
}

PeerWatchThread::~PeerWatchThread() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

}  // namespace hapnet::dds
