#pragma once
/// @file
/// Waste force at the direction changes of a manipulation (Section 5.2, Fig. 7(b): "much waste
/// force is generated when the operator changes the direction of the manipulation"): the
/// slave's force THD (eq. (17)) near the direction changes against mid-stroke. No equation of
/// Shimono, Hatta and Motoi (2013) beyond eq. (17): the windows and means are hapnet's.

#include <string>
#include <vector>

#include "hapnet/modal/indices.hpp"

namespace hapnet::analysis {

struct PairModes;

/// Where a sample counts as near a direction change or mid-stroke. The measured modal
/// velocity is no clean sinusoid (it jumps where the load on the stand changes sign), so the
/// windows are placed by time around the measured direction changes instead, as wide as the
/// velocity criterion makes them for a sinusoidal stroke: near a change |v| < near_fraction
/// peak, i.e. within asin(near_fraction) / pi of the half-period P around it; mid-stroke
/// |v| > mid_fraction peak, i.e. within acos(mid_fraction) / pi P of the stroke's middle.
struct DirectionChangeOptions {
  double near_fraction = 0.2;  ///< Near a direction change: below this fraction of the peak.
  double mid_fraction = 0.8;   ///< Mid-stroke: above this fraction of the peak velocity.
  /// The direction changes are the extremes of the slave's position mode smoothed over this
  /// span, with a hysteresis of a quarter of its range. Unit: [s].
  double smooth_s = 0.05;
};

/// One manipulation label ("horizontal" follows a1, "vertical" b1), all its segments merged.
struct DirectionChangeStats {
  std::string label;  ///< Phase label.
  std::string mode;   ///< The position mode whose velocity defines the windows ("a1", "b1").
  double near_thd_f = modal::kUndefined;  ///< Mean slave force THD (eq. (17)) near changes.
  double mid_thd_f = modal::kUndefined;   ///< Mean slave force THD (eq. (17)) mid-stroke.
  long near_rows = 0;                     ///< Samples near direction changes (THD defined).
  long mid_rows = 0;                      ///< Samples mid-stroke (THD defined).
  /// near_thd_f / mid_thd_f, dimensionless (NaN if either is undefined or mid_thd_f <= 0).
  double ratio() const noexcept;
};

/// Collects the manipulation phases of an analysed run ("horizontal" and "vertical") and
/// compares the slave's force THD near direction changes with mid-stroke. No equation of the
/// paper: means of eq. (17) (Section 5.2, Fig. 7(b)).
class DirectionChangeSummary {
 public:
  /// @param mode_names the modes in DFS order (a0, a1, b1, ...); needs a1 and b1 (N >= 3),
  ///   else the manipulation phases are ignored (never an error).
  /// @param options where a sample counts as near a direction change or mid-stroke.
  explicit DirectionChangeSummary(std::vector<std::string> mode_names,
                                  DirectionChangeOptions options = {});
  /// Adds one analysed sample at @p t_s ([s]) in phase @p label; other labels are ignored.
  /// No equation of the paper. Throws nothing of its own (only std::bad_alloc).
  void Add(double t_s, const std::string& label, const PairModes& modes);
  /// One entry per manipulation label seen, in order of first appearance. No equation of the
  /// paper: means of eq. (17).
  std::vector<DirectionChangeStats> Results() const;
  /// The results as a markdown table ("" when the run has no manipulation phase).
  std::string Markdown() const;

 private:
  struct Segment {
    std::string label;
    int mode = 0;
    std::vector<double> t_s, x_m, thd;
  };
  std::vector<std::string> mode_names_;
  DirectionChangeOptions options_;
  std::vector<Segment> segments_;
};

}  // namespace hapnet::analysis
