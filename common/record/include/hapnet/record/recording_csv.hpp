#pragma once
/// @file
/// The recording CSV, written by hapnet-sim and by real runs, read by the offline analyzer.
///
/// Format: optional leading `# key: value` metadata lines (`# angles_deg: a,b,...`,
/// `# rate_hz: 10000`, ...), a header row, then one row per sample. Columns: `t` [s]; for every
/// axis n = 1..N, `m_x{n}`, `s_x{n}` [m] and `m_f{n}`, `s_f{n}` [N, RFOB estimate]; an optional
/// `phase` label; any further columns, which readers ignore. Column order is free.
///
/// Nothing here implements an equation of Shimono, Hatta and Motoi (2013): it stores the x and
/// f of eq. (7)-(8) for both sides.

#include <chrono>
#include <cstdint>
#include <fstream>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "hapnet/modal/types.hpp"

namespace hapnet::record {

/// A malformed or unreadable recording. what() is "FILE:LINE:COL (column NAME): message".
class RecordingError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Number of extra columns of a live pair recording (hapnet-analyzer live, and its dashboard's
/// download): PairExtraColumns().
inline constexpr int kPairExtraColumns = 5;
/// The extra columns of a live pair recording, in order: m_seq and s_seq (the paired cycles'
/// numbers), pair_skew_s (master time less slave time [s]), m_sent and s_sent (1 where the
/// cycle's sample went to the peer, 0 where a deadband kept it back).
const std::vector<std::string>& PairExtraColumns();

/// One sample of both sides.
struct RecordingRow {
  double t_s = 0.0;              ///< Unit: [s].
  int phase = -1;                ///< Index into RecordingReader::phase_labels(), -1 if none.
  AxisVector master_position_m;  ///< Unit: [m].
  AxisVector slave_position_m;   ///< Unit: [m].
  AxisVector master_force_N;     ///< Unit: [N].
  AxisVector slave_force_N;      ///< Unit: [N].
};

/// Ordered `# key: value` metadata.
using Metadata = std::vector<std::pair<std::string, std::string>>;

/// Streams a recording row by row.
class RecordingReader {
 public:
  /// Opens @p path and reads metadata and header.
  /// @throws RecordingError if unreadable, empty, without header, or missing a required column.
  explicit RecordingReader(const std::string& path);

  /// Number of axes N, from the m_x{n} columns.
  int axes() const noexcept { return axes_; }
  /// The `# key: value` metadata lines, in file order.
  const Metadata& metadata() const noexcept { return metadata_; }
  /// Value of metadata @p key, if present.
  std::optional<std::string> Meta(const std::string& key) const;
  /// Whether the header has a `phase` column.
  bool has_phase() const noexcept { return phase_column_ >= 0; }
  /// Phase labels seen so far, in order of first appearance.
  const std::vector<std::string>& phase_labels() const noexcept { return phase_labels_; }
  /// The path given at construction.
  const std::string& path() const noexcept { return path_; }
  /// Line number of the last row read (1-based, counting metadata and header).
  long line() const noexcept { return line_number_; }

  /// Reads the next row into @p row (units as in RecordingRow). No equation of the paper.
  /// @return false at the end of the file.
  /// @throws RecordingError on a short row, a non-numeric or non-finite cell, or time going back.
  bool Next(RecordingRow& row);

 private:
  [[noreturn]] void Fail(int column, const std::string& message) const;
  /// The next line (without its newline) from the read-ahead buffer; false at the end.
  bool ReadLine(std::string_view& line);
  std::string path_;
  std::ifstream in_;
  std::vector<char> chunk_;  // read-ahead buffer: whole blocks, lines found with memchr
  std::size_t pos_ = 0, len_ = 0;
  bool eof_ = false;
  long line_number_ = 0;
  Metadata metadata_;
  std::vector<std::string> columns_;
  int axes_ = 0;
  int t_column_ = -1;
  int phase_column_ = -1;
  // column index for each (quantity, axis): m_x, s_x, m_f, s_f
  std::vector<int> m_x_, s_x_, m_f_, s_f_;
  std::vector<std::string> phase_labels_;
  std::vector<std::string_view> cells_;
  double last_t_ = -1e300;
};

/// Writes a recording. Extra columns follow the standard ones.
class RecordingWriter {
 public:
  /// @throws RecordingError if @p path cannot be created.
  RecordingWriter(const std::string& path, const Metadata& metadata, int axes, bool with_phase,
                  const std::vector<std::string>& extra_columns = {});
  /// Writes one row; @p extras must have one value per extra column. No equation of the paper.
  /// @throws RecordingError on a write error (when it flushes, see Flush()).
  void Write(const RecordingRow& row, std::string_view phase, const double* extras = nullptr);
  /// Hands every complete row so far to the kernel (one write ending at a row boundary), so that
  /// a killed process leaves a file of whole rows. Write() does this itself at least every
  /// kFlushInterval. @throws RecordingError on a write error.
  void Flush();
  /// Flush() if the last one is kFlushIntervalS or more ago. A caller whose rows may stop (the
  /// live analyzer when the master goes quiet) calls it regularly, so that the rows it has
  /// written reach the kernel within kFlushIntervalS even when no further row comes.
  /// @throws RecordingError on a write error.
  void FlushIfDue();
  /// Longest time a written row stays in the process. Unit: [s].
  static constexpr double kFlushIntervalS = 0.5;
  /// Flushes and closes. @throws RecordingError on a write error.
  void Close();
  ~RecordingWriter();

 private:
  std::string path_;
  std::ofstream out_;
  int axes_;
  bool with_phase_;
  std::size_t extras_;
  std::string buffer_;
  std::chrono::steady_clock::time_point last_flush_;
};

/// The head of a recording: `# key: value` lines, then the column names (t, m_x1..N, s_x1..N,
/// m_f1..N, s_f1..N, phase if @p with_phase, the extra columns), ending in a newline. No
/// equation of the paper.
std::string RecordingHeader(const Metadata& metadata, int axes, bool with_phase,
                            const std::vector<std::string>& extra_columns = {});

/// Appends one row in the recording's format to @p out: the first @p axes entries of each
/// vector, the phase label where @p phase is given, and @p extra_count extra values. No
/// equation of the paper; units as in RecordingRow.
void AppendRow(std::string& out, const RecordingRow& row, int axes, const std::string_view* phase,
               const double* extras, std::size_t extra_count);

/// Writes @p value as printf's "%.10g" (ten significant digits, trailing zeros dropped), the
/// same characters as std::to_chars(general, 10), into @p out (at least 32 bytes).
/// @return one past the last character (it may write further, within the 32 bytes). Whole
/// numbers below 10^10 (zero too) are written as integers; values outside 1e-13 <= |x| < 1e15,
/// non-finite values and those too close to a rounding tie to decide in double arithmetic are
/// left to std::to_chars; the rest take a path about three times as fast (on a recording's
/// values). No equation of the paper. Never throws.
char* FormatG10(char* out, double value) noexcept;

/// Appends @p value to @p out with 10 significant digits (%g style); NaN as `nan`. No equation
/// of the paper.
void AppendNumber(std::string& out, double value);

/// "a,b,c" from numbers, as in the `# angles_deg:` metadata. No equation of the paper.
std::string JoinNumbers(const std::vector<double>& values);

/// Splits @p line at commas into @p cells (views into @p line), without allocation once warm.
/// No equation of the paper.
void SplitCsv(std::string_view line, std::vector<std::string_view>& cells);

}  // namespace hapnet::record
