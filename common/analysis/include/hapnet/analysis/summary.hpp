#pragma once
/// @file
/// Per-phase summary of an analysed run: mean THD, the leading content rates and the
/// transparency errors, for each contiguous phase segment. No equation of Shimono, Hatta and
/// Motoi (2013) of its own: means of eq. (17)-(20), and the errors of the goals eq. (1)-(2).

#include <array>
#include <string>
#include <vector>

#include "hapnet/analysis/direction_change.hpp"
#include "hapnet/modal/indices.hpp"
#include "hapnet/record/recording_csv.hpp"

namespace hapnet::analysis {

struct PairModes;

/// Means of one side over a segment. NaN samples are left out of the means.
struct SideStats {
  double mean_thd_x = modal::kUndefined;  ///< Mean position THD, eq. (17) (dimensionless).
  double mean_thd_f = modal::kUndefined;  ///< Mean force THD, eq. (17) (dimensionless).
  double defined_thd_f = 0.0;             ///< Fraction of samples whose force THD is defined.
  std::vector<double> mean_cr_x;          ///< Mean position content rate per mode, eq. (18)-(20).
  std::vector<double> mean_cr_f;          ///< Mean force content rate per mode, eq. (18)-(20).
  /// The two position modes with the highest mean content rate, as indices (-1 if undefined).
  std::array<int, 2> top_x{-1, -1};
  /// The two force modes with the highest mean content rate, as indices (-1 if undefined).
  std::array<int, 2> top_f{-1, -1};
};

/// Statistics of one contiguous phase segment (or of all segments with one label).
struct PhaseStats {
  std::string label;                ///< Phase label ("" if the recording has none).
  int segment = 0;                  ///< 1-based segment number in time order.
  double t_begin_s = 0;             ///< Unit: [s].
  double t_end_s = 0;               ///< Unit: [s].
  long rows = 0;                    ///< Rows in the segment.
  SideStats master;                 ///< Means of the master side.
  SideStats slave;                  ///< Means of the slave side.
  double rms_position_error_m = 0;  ///< RMS of x_m - x_s (eq. (1)), rows and axes. Unit: [m].
  double rms_force_sum_N = 0;       ///< RMS of f_m + f_s (eq. (2)), rows and axes. Unit: [N].
  double max_position_error_m = 0;  ///< Max |x_m - x_s| (eq. (1)). Unit: [m].
  /// Per DFS mode (a0, a1, b1, ...): RMS of X_m - X_s over the rows, X = T_N x of eq. (9) on
  /// both sides. Unit: [m].
  std::vector<double> rms_mode_position_error_m;
  /// Per DFS mode: RMS of F_m + F_s, F = T_N f of eq. (10). Unit: [N].
  std::vector<double> rms_mode_force_sum_N;
};

/// The findings of Section 5.2 of Shimono, Hatta and Motoi (2013) on a run of the paper
/// scenario's phases (labels free, grasp, horizontal, vertical), from the means of each label's
/// segments: the slave's position THD (eq. (17)) in the grasp more than twice that in free
/// motion; a0 first in the grasp; a1 second in horizontal and b1 second in vertical manipulation
/// (position content rates, eq. (18)-(20), master and slave).
struct PaperFindings {
  bool labelled = false;  ///< The run has the four labels (otherwise nothing was judged).
  double thd_x_grasp_slave = modal::kUndefined;  ///< Dimensionless.
  double thd_x_free_slave = modal::kUndefined;   ///< Dimensionless.
  bool grasp_thd_over_free = false;  ///< Slave position THD in the grasp > 2x in free motion.
  bool a0_leads_grasp = false;       ///< a0 has the top position content rate in the grasp.
  bool a1_in_horizontal = false;     ///< a1 second in horizontal manipulation.
  bool b1_in_vertical = false;       ///< b1 second in vertical manipulation.
  /// All four hold.
  bool hold() const noexcept {
    return grasp_thd_over_free && a0_leads_grasp && a1_in_horizontal && b1_in_vertical;
  }
};

/// Adds each mode's (X_m - X_s)^2 and (F_m + F_s)^2 of @p pm (X = T x, F = T f of eq. (9)-(10)
/// on both sides; [m^2], [N^2]) to @p sq_x and @p sq_f, one entry per mode. No equation of the
/// paper: the sums of the per-mode tracking errors. @return false, adding nothing, when a side's
/// modes are missing or not finite. Never throws.
bool AddModeErrors(const PairModes& pm, std::vector<double>& sq_x,
                   std::vector<double>& sq_f) noexcept;

/// Accumulates rows into phase segments. No equation of the paper (see the file comment).
class PhaseSummary {
 public:
  PhaseSummary() = default;
  /// A summary for modes named @p mode_names in DFS order (a0, a1, b1, ...).
  explicit PhaseSummary(std::vector<std::string> mode_names);
  /// Adds one analysed sample in phase @p label (positions [m], forces [N] in @p row). No
  /// equation of the paper: sums for the means of eq. (17)-(20) and the errors of eq. (1)-(2).
  /// Throws nothing of its own (only std::bad_alloc when a segment starts).
  void Add(const record::RecordingRow& row, const std::string& label, const PairModes& modes);
  /// The segments in time order.
  std::vector<PhaseStats> Segments() const;
  /// All segments with the same label merged, in order of first appearance.
  std::vector<PhaseStats> ByLabel() const;
  /// The summary as markdown: a table with one row per segment; the per-mode tracking (RMS of
  /// X_m - X_s and F_m + F_s per mode and label); then, where the run has them,
  /// the slave's force content rates of a0, a1 and b1 while grasping and manipulating, and the
  /// force THD at the manipulation's direction changes (DirectionChangeSummary); and the
  /// Section 5.2 findings (Findings()) where the run has the paper's labels.
  std::string Markdown() const;
  /// The Section 5.2 findings on the labels so far (PaperFindings).
  PaperFindings Findings() const;
  /// The waste force at direction changes of the manipulation phases.
  const DirectionChangeSummary& direction_changes() const noexcept { return direction_; }
  /// The mode names given at construction.
  const std::vector<std::string>& mode_names() const noexcept { return mode_names_; }

 private:
  struct SideAccum {
    double thd_x = 0, thd_f = 0;
    long n_thd_x = 0, n_thd_f = 0;
    std::vector<double> cr_x, cr_f;
    long n_cr_x = 0, n_cr_f = 0;
  };
  struct Accum {
    std::string label;
    double t_begin = 0, t_end = 0;
    long rows = 0;
    SideAccum side[2];
    double sq_x = 0, sq_f = 0, max_x = 0;
    long samples = 0;
    std::vector<double> sq_mode_x, sq_mode_f;  // per mode, over the rows with finite modes
    long mode_rows = 0;
  };
  static void Merge(Accum& into, const Accum& from);
  PhaseStats Finish(const Accum& a, int segment) const;
  std::vector<std::string> mode_names_;
  std::vector<Accum> segments_;
  DirectionChangeSummary direction_{{}};
};

}  // namespace hapnet::analysis
