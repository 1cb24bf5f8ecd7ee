#pragma once
/// @file
/// The latency recording of a node: one row per received peer sample with the four echo
/// timestamps, written at exit and read by `hapnet-analyzer latency`. One format, one writer, one
/// reader. Beside it, "<stem>-loop<ext>" holds the loop-timing histograms.
///
///   # side: master            (also host, rate_hz, mode, sample_bytes)
///   peer_seq,echo_seq,t1_ns,t2_ns,t3_ns,t4_ns,rtt_ns
///
/// Nothing here implements an equation of Shimono, Hatta and Motoi (2013).

#include <cstdint>
#include <string>
#include <vector>

#include "hapnet/latency/histogram.hpp"

namespace hapnet::latency {

/// One received peer sample. Unit: [ns] for the times.
struct RecordRow {
  std::uint64_t peer_sequence = 0;  ///< Sequence number of the received peer sample.
  std::uint64_t echo_sequence = 0;  ///< Our sequence the peer echoes (0: none).
  std::int64_t t1 = 0;              ///< Our CLOCK_REALTIME send time of echo_sequence (0: unknown).
  std::int64_t t2 = 0;              ///< Peer receive of it: t3 - echo hold.
  std::int64_t t3 = 0;              ///< Peer send (source timestamp).
  std::int64_t t4 = 0;              ///< Our receive (CLOCK_REALTIME, after any emulated delay).
  std::int64_t round_trip = 0;  ///< From the monotonic clocks, as the node measured it (0: none).
};

/// The header lines of a recording.
struct RecordHeader {
  /// @var side
  /// The recording node's side: "master" or "slave".
  /// @var host
  /// Host name of the recording node.
  /// @var mode
  /// "standalone" (measure only, never coupled) or "in situ".
  std::string side, host, mode;
  double rate_hz = 0.0;  ///< Control rate of the node. Unit: [Hz].
  int sample_bytes = 0;  ///< Size of one published sample. Unit: [bytes].
};

/// Rows of a run, preallocated: Add() never allocates; rows beyond the capacity are counted.
class LatencyRecord {
 public:
  /// Room for @p capacity rows, allocated now.
  explicit LatencyRecord(std::size_t capacity) : rows_(capacity) {}
  /// Stores @p row, or counts it as dropped when the record is full. Never throws.
  void Add(const RecordRow& row) noexcept {
    if (count_ < rows_.size()) {
      rows_[count_++] = row;
    } else {
      ++dropped_;
    }
  }
  /// Number of rows stored.
  std::size_t size() const noexcept { return count_; }
  /// Number of rows not stored because the record was full.
  std::uint64_t dropped() const noexcept { return dropped_; }
  /// Row @p i, 0 <= i < size() (unchecked).
  const RecordRow& operator[](std::size_t i) const noexcept { return rows_[i]; }
  /// Writes the recording (times in [ns]). No equation of the paper.
  /// @throws std::runtime_error naming the file on a write error.
  void Write(const std::string& path, const RecordHeader& header) const;

 private:
  std::vector<RecordRow> rows_;
  std::size_t count_ = 0;
  std::uint64_t dropped_ = 0;
};

/// A recording as read back.
struct RecordFile {
  RecordHeader header;          ///< The `# key: value` lines (empty or 0 where absent).
  std::vector<RecordRow> rows;  ///< The data rows in file order.
};

/// Reads a recording (times in [ns]). No equation of the paper.
/// @throws std::runtime_error naming file, line and column of what is wrong (unreadable or
///   empty file, a bad cell, a row without 7 cells).
RecordFile ReadLatencyRecord(const std::string& path);

/// "<dir>/<stem>-loop<ext>" for a recording path. No equation of the paper.
std::string LoopHistogramPath(const std::string& record_path);

/// Writes the loop-timing histograms (rows with any count): bin_start_us ([us]) and the three
/// counts; @p rate_hz in [Hz]. No equation of the paper.
/// @throws std::runtime_error naming the file on a write error.
void WriteLoopHistograms(const std::string& path, const std::string& side, double rate_hz,
                         const LatencyHistogram& wakeup, const LatencyHistogram& compute,
                         const LatencyHistogram& peer_age);

}  // namespace hapnet::latency
