#pragma once
/// @file
/// The peer link over Cyclone DDS: this side's sample is written from the loop thread straight
/// to a best-effort writer (a non-blocking UDP send; best-effort writers never wait for acks or
/// history), and the peer's samples are taken in a Cyclone data-available listener, on Cyclone's
/// own receive thread, into a wait-free queue that the loop drains each cycle. No thread of
/// hapnet's own sits between the loop and the sockets, and no wake-up is needed per sample.
///
/// Latency runs with a payload exchange LatencyProbe samples on the "_probe" topics instead.

#include <semaphore.h>

#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

#include "hapnet/control/bilateral.hpp"
#include "hapnet/dds/dds.hpp"
#include "hapnet/link/peer_link.hpp"
#include "hapnet/link/spsc_queue.hpp"

namespace hapnet::dds {

/// Size of the wire type hapnet::msg::StateSample in memory. Unit: [byte].
int StateSampleBytes() noexcept;
/// Serialized size (XCDR1, without the 4-byte encapsulation header) of a LatencyProbe with
/// @p payload_bytes of payload: its fixed fields with their CDR alignment, the sequence's length
/// word, and the payload, padded to a multiple of 4 as serialized. [bytes]
int ProbeBytes(int payload_bytes) noexcept;

class DdsPeerLink final : public link::PeerLink {
 public:
  /// Creates the writer of this side's topic and the reader of the peer's ("<prefix>master_state"
  /// and "<prefix>slave_state", or the "_probe" topics when @p payload_bytes > 0).
  /// @throws DdsError during set-up.
  /// @param publish_from_thread write from a sender thread (DdsSettings::publish_from_thread).
  DdsPeerLink(const Participant& participant, control::Side side, int axes, int payload_bytes = 0,
              bool publish_from_thread = false);
  ~DdsPeerLink() override;
  DdsPeerLink(const DdsPeerLink&) = delete;
  DdsPeerLink& operator=(const DdsPeerLink&) = delete;

  bool Publish(const link::PeerSample& sample, std::int64_t now_monotonic_ns,
               std::int64_t now_realtime_ns) noexcept override;
  int Receive(link::Arrival* out, int max) noexcept override;
  link::LinkCounters counters() const noexcept override;

  /// The reader and writer handles (the DDS Security peer watch matches against them).
  dds_entity_t reader() const noexcept { return reader_.get(); }
  dds_entity_t writer() const noexcept { return writer_.get(); }

 private:
  static void OnDataAvailable(dds_entity_t reader, void* arg);
  bool Write(const link::PeerSample& sample, std::int64_t source_time_ns) noexcept;
  void SendLoop() noexcept;
  void TakeAll(dds_entity_t reader) noexcept;

  int axes_;
  int payload_bytes_;
  std::vector<std::uint8_t> payload_;
  Entity writer_topic_, reader_topic_;
  Entity writer_, reader_;
  // Filled by Cyclone's receive thread (single producer: Cyclone serialises a reader's
  // listener calls), drained by the loop. 1024 samples: 0.1 s at 10 kHz, twice the default
  // peer timeout, so that a backlog released after a stall of the loop or the receive thread
  // fits (256 overflowed under compile load at 10 kHz).
  link::SpscQueue<link::Arrival, 1024> inbound_;
  std::uint64_t sent_ = 0, send_errors_ = 0;  // loop thread
  std::atomic<std::uint64_t> overflow_{0};
  // Set by the loop's first Receive(): until then arrivals are taken and discarded, so that a
  // node slow to start (a loaded host) neither fills the queue with stale samples nor counts
  // the newer ones it then had to refuse as lost.
  std::atomic<bool> receiving_{false};
  std::atomic<std::uint64_t> before_start_{0};
  std::atomic<bool> closing_{false};
  struct Outgoing {
    link::PeerSample sample;
    std::int64_t source_time_ns;
  };
  link::SpscQueue<Outgoing, 64> outbound_;  // loop -> sender thread (publish_from_thread only)
  sem_t send_signal_{};
  std::atomic<std::uint64_t> thread_sent_{0}, thread_errors_{0}, outbound_full_{0};
  std::thread sender_;
};

}  // namespace hapnet::dds
