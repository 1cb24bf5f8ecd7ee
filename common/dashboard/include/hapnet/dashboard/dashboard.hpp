#pragma once
/// @file
/// The live dashboard of `hapnet-analyzer live --http ADDR:PORT`: a read-only web page of the
/// running system (the paper's Fig. 6 and 7 as they happen, both nodes' links and coupling
/// states, every safe-state event), served from the analyzer's process.
///
/// The analyzer's thread only hands over data (Feed*): it never waits for the web side. Frames
/// (a decimated view, update_hz per second) are swapped in under a try-lock and a stalled
/// browser costs frames, not data; the last history_s seconds of pairs are kept for the CSV
/// download in the recording's format. HTTP runs on cpp-httplib's own threads; there are only
/// GET routes, so nothing on the page can command a node.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "hapnet/analysis/offline.hpp"
#include "hapnet/config/yaml_reader.hpp"
#include "hapnet/record/recording_csv.hpp"

namespace hapnet::dashboard {

/// Settings of the dashboard (analyzer YAML `dashboard:` and `--http`, `--http-token`).
struct DashboardOptions {
  std::string address = "127.0.0.1";  ///< Address to bind; other than loopback needs a token.
  int port = -1;                      ///< TCP port; 0: any free one; -1: no dashboard.
  /// Access token: when set, every request for data (layout, frames, events, the CSV) needs it
  /// (`?token=` or `Authorization: Bearer`); the page's own files (HTML, script, style) hold no
  /// data and load without. Must be set to bind other than 127.0.0.1 / ::1 / localhost.
  std::string token;
  /// Frames per second sent to each browser: 25, as often as the nodes' telemetry batches
  /// (40 ms) bring new pairs. Unit: [Hz].
  double update_hz = 25.0;
  double history_s = 60.0;  ///< What the CSV download holds. Unit: [s].
  std::string web_root;     ///< The page's files ("" = the installed or source copy).
  bool enabled() const noexcept { return port >= 0; }
};

/// Reads the `dashboard:` section of the analyzer YAML (address, port, token, update_hz,
/// history_s, web_root). @throws config::ConfigError naming the key.
DashboardOptions ReadDashboard(config::MapReader& section, const std::string& file);

/// Parses `ADDR:PORT` (or `PORT`, or `[v6]:PORT`) of `--http` into @p o.
/// @throws std::invalid_argument naming what is wrong.
void ParseHttpAddress(const std::string& text, DashboardOptions& o);

/// Refuses a binding other than loopback without a token, a bad rate or history.
/// @throws std::invalid_argument naming the setting.
void CheckDashboard(const DashboardOptions& o);

/// What the page knows of the set-up.
struct Layout {
  std::vector<double> angles_deg;       ///< Actuator angles. Unit: [deg].
  std::vector<std::string> mode_names;  ///< a0, a1, b1, ... as the transform names them.
  /// The master's phases (may be empty; the live analyzer sets them from the master's telemetry
  /// with SetPhaseLabels()).
  std::vector<std::string> phase_labels;
  record::Metadata recording_metadata;  ///< `# key: value` lines of the CSV download.
};

/// One node as the analyzer last saw it.
struct NodeView {
  std::uint8_t coupling_state = 0;  ///< control::CouplingState.
  std::uint8_t reason = 0;          ///< control::SafeReason (sample status bits 8-15).
  double round_trip_us = 0.0;       ///< The node's last round trip. Unit: [us].
  double age_ms = 0.0;         ///< Receive time less the sample's time (synchronised clocks). [ms]
  std::uint64_t lost = 0;      ///< Samples of this node the analyzer missed.
  std::uint64_t sequence = 0;  ///< Newest sequence number.
  double rate_hz = 0.0;        ///< Samples per second over the last second. Unit: [Hz].
  bool seen = false;
  /// Samples of the node this update stands for (a telemetry batch feeds its newest record once,
  /// for all of them): counted in rate_hz.
  std::uint64_t samples = 1;
};

class Dashboard {
 public:
  /// Binds and starts serving. @throws std::invalid_argument (options) or std::runtime_error
  /// (the address cannot be bound, the page's files are missing).
  Dashboard(const DashboardOptions& options, Layout layout);
  ~Dashboard();
  Dashboard(const Dashboard&) = delete;
  Dashboard& operator=(const Dashboard&) = delete;

  /// One sample of a node (side 0 master, 1 slave), accepted by the analyzer.
  void FeedNode(int side, const NodeView& view);
  /// One analysed pair: the recording row, its phase label, the modes and indices, and the
  /// recording's extra columns (record::PairExtraColumns). The row joins the download history
  /// in blocks of 512, or at the next FlushPending().
  void FeedPair(const record::RecordingRow& row, const std::string& label,
                const analysis::PairModes& modes, const double extras[record::kPairExtraColumns]);
  /// Adds the pairs that FeedPair() has kept back (a block not full yet, or a download held the
  /// history) to the history, unless a download holds it now. The live analyzer calls this once
  /// per wakeup (every 10 ms), so that the download is never more than that behind.
  void FlushPending();
  /// The labels of the master's phase indices, as its telemetry names them: for the page's
  /// layout and the CSV download's phase column.
  void SetPhaseLabels(const std::vector<std::string>& labels);

  /// The page's address, with the token where one is needed.
  std::string url() const;
  /// Frames built and handed to the server so far.
  std::uint64_t frames() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace hapnet::dashboard
