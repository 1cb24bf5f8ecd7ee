#pragma once
/// @file
/// Modal analysis of recordings: per-sample modes, THD and content rates of both sides, the
/// modes CSV, and the offline run used by `hapnet-analyzer offline`. The per-sample code is the
/// same for live analysis. The per-sample code implements eq. (9)-(10), (17) and (18)-(20) of
/// Shimono, Hatta and Motoi (2013); the files and the run around it implement no equation.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "hapnet/analysis/summary.hpp"
#include "hapnet/modal/dfs.hpp"
#include "hapnet/modal/indices.hpp"
#include "hapnet/record/recording_csv.hpp"

namespace hapnet::analysis {

/// Modal information of both sides at one instant (eq. (9)-(10), (17), (18)-(20); units as in
/// modal::SideModes).
struct PairModes {
  modal::SideModes master;  ///< Modes and indices of the master side.
  modal::SideModes slave;   ///< Modes and indices of the slave side.
};

/// Analyses one sample of both sides. No allocation per sample.
class PairAnalyzer {
 public:
  /// An analyzer for both sides with one actuator arrangement @p transform and @p floors.
  PairAnalyzer(modal::DfsTransform transform, modal::IndexFloors floors)
      : analyzer_(std::move(transform), floors) {}
  /// Modes, THD and content rates (on magnitudes) of the master and slave positions ([m]) and
  /// forces ([N]) of @p row, each of size N, into @p out. Implements eq. (9)-(10), (17) and
  /// (18)-(20) of Shimono, Hatta and Motoi (2013). Never throws.
  void Analyze(const record::RecordingRow& row, PairModes& out) const noexcept {
    analyzer_.Analyze(row.master_position_m, row.master_force_N, out.master);
    analyzer_.Analyze(row.slave_position_m, row.slave_force_N, out.slave);
  }
  /// The DFS transform in use.
  const modal::DfsTransform& transform() const noexcept { return analyzer_.transform(); }

 private:
  modal::ModalAnalyzer analyzer_;
};

/// Column names of the modes CSV for @p mode_names, in order. No equation of the paper.
std::vector<std::string> ModesCsvColumns(const std::vector<std::string>& mode_names,
                                         bool with_phase);

/// Writes the modes CSV: t, phase (optional), then per side m, s: {side}_X_{mode},
/// {side}_F_{mode}, {side}_thd_x, {side}_thd_f, {side}_cr_x_{mode}, {side}_cr_f_{mode}.
/// Undefined indices are written as `nan`. Modes in [m] (X) and [N] (F), THD and content rates
/// dimensionless. No equation of the paper: it writes the results of eq. (9)-(10), (17)-(20).
class ModesCsvWriter {
 public:
  /// @throws record::RecordingError if @p path cannot be created.
  ModesCsvWriter(const std::string& path, const std::vector<std::string>& mode_names,
                 bool with_phase);
  /// Appends the row of time @p t_s ([s]), label @p phase (ignored without a phase column) and
  /// @p modes. Buffered; a write error is reported by Close(), not here.
  void Write(double t_s, std::string_view phase, const PairModes& modes);
  /// Formats that row into @p out instead (thread-safe: no state is touched).
  void AppendRow(std::string& out, double t_s, std::string_view phase,
                 const PairModes& modes) const;
  /// Writes rows formatted by AppendRow, after what Write() has buffered.
  void WriteText(std::string_view text);
  /// @throws record::RecordingError on a write error.
  void Close();
  ~ModesCsvWriter();

 private:
  std::string path_;
  std::ofstream out_;
  bool with_phase_;
  std::string buffer_;
};

/// Options of an offline run.
struct OfflineOptions {
  std::string input;                              ///< Recording CSV.
  std::string output;                             ///< Modes CSV to write ("" = none).
  std::optional<std::vector<double>> angles_deg;  ///< Overrides the recording's metadata.
  modal::IndexFloors floors;  ///< Floors below which THD and content rates are NaN.
  modal::DfsOptions dfs;      ///< Acceptance of the actuator arrangement.
};

/// Result of an offline run.
struct OfflineResult {
  long rows = 0;                        ///< Data rows analysed.
  int axes = 0;                         ///< Number of actuators N.
  std::vector<double> angles_deg;       ///< Actuator angles used. Unit: [deg].
  std::vector<std::string> mode_names;  ///< Mode names in DFS order: a0, a1, b1, ...
  PhaseSummary summary;                 ///< Per-phase statistics of the run.
  double seconds = 0.0;                 ///< Wall time of read + compute + write. Unit: [s].
};

/// Reads @p options.input, writes @p options.output, and summarises per phase. Implements
/// eq. (9)-(10), (17) and (18)-(20) of Shimono, Hatta and Motoi (2013) on every row (PairAnalyzer).
/// @throws record::RecordingError (file, line, column) if the recording is unreadable, malformed
///   or has no data rows, or the modes CSV cannot be written.
/// @throws std::invalid_argument naming the file if the angles are missing, malformed, not one
///   per actuator, or not an acceptable arrangement (DfsTransform).
OfflineResult RunOffline(const OfflineOptions& options);

/// Runs the plotting script (analyzer/plot_modes.py) with Debian's python3 on a recording and
/// its modes CSV, writing PNGs into @p out_dir. The script is found through $HAPNET_PLOT_SCRIPT,
/// else config::DataPath() ($HAPNET_DATA_DIR, `<exe>/../share/hapnet` of an installed tree, the
/// source tree); the interpreter is $HAPNET_PYTHON or /usr/bin/python3. No equation of the paper.
/// @throws std::runtime_error if the script is not found, the interpreter cannot be started or
///   the script fails; std::filesystem::filesystem_error if @p out_dir cannot be created.
void RunPlotScript(const std::string& recording, const std::string& modes,
                   const std::string& out_dir, const std::string& title);

}  // namespace hapnet::analysis
