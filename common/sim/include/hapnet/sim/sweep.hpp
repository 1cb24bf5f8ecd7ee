#pragma once
/// @file
/// Transparency against link delay and loss: the lockstep simulation of a scenario repeated over
/// a grid of one-way delays and loss rates, each point summarised by the RMS of x_m - x_s and of
/// f_m + f_s, stability, and the slave's mean position THD.

#include <cstdint>
#include <string>
#include <vector>

#include "hapnet/sim/scenario.hpp"

namespace hapnet::sim {

/// Transparency under a one-way delay T (docs/control.md, "Transparency under delay"): the
/// slave's tracking of the master's delayed position, RMS of x_m(t - T) - x_s(t), and the
/// master's rendering of the slave's delayed force, RMS of f_m(t) + f_s(t - T), over all axes
/// and cycles from T on; and whether the tracking error drifts: per phase label with at least
/// 2 window_s of time in it, the RMS over the last window_s of that label's cycles against the
/// first window_s. Preallocated at construction; Add() does not allocate.
class DelayedTransparency {
 public:
  /// @p delay_cycles T in control periods (>= 0); @p period_s ([s]); @p labels the number of
  /// distinct phase labels; @p max_cycles the most cycles Add() will see.
  DelayedTransparency(int delay_cycles, double period_s, int labels, std::uint64_t max_cycles,
                      double window_s = 5.0);
  /// One cycle: this cycle's positions ([m]) and forces ([N]) of both sides, and its phase
  /// label's index in [0, labels).
  void Add(const AxisVector& master_position_m, const AxisVector& slave_position_m,
           const AxisVector& master_force_N, const AxisVector& slave_force_N, int label) noexcept;
  /// Largest |x_m(t - T) - x_s(t)| of any axis in the last Add() (0 before T). Unit: [m].
  double last_max_tracking_error_m() const noexcept { return last_max_; }
  /// RMS of x_m(t - T) - x_s(t). Unit: [m].
  double rms_tracking_m() const noexcept;
  /// RMS of f_m(t) + f_s(t - T). Unit: [N].
  double rms_force_N() const noexcept;
  /// The largest ratio, over the labels with at least 2 windows of time, of the RMS of
  /// x_m(t) - x_s(t) over the label's last window to that over its first; NaN when no label has
  /// that much time. A drift that grows with time raises it; the error the delay itself makes
  /// (v T) repeats with the motion and does not.
  double drift_ratio() const noexcept { return Ratio(per_label_undelayed_); }
  /// The same ratio for the delayed tracking x_m(t - T) - x_s(t).
  double delayed_drift_ratio() const noexcept { return Ratio(per_label_); }

 private:
  int delay_;
  int window_cycles_;
  std::vector<AxisVector> master_x_, slave_f_;  ///< Ring of the last delay_ + 1 cycles.
  std::uint64_t k_ = 0;
  double sq_x_ = 0.0, sq_f_ = 0.0, last_max_ = 0.0;
  std::uint64_t n_ = 0;
  double Ratio(const std::vector<std::vector<double>>& per_label) const noexcept;
  std::vector<std::vector<double>> per_label_;  ///< Per label: per-cycle squared delayed error.
  std::vector<std::vector<double>> per_label_undelayed_;  ///< Per label: x_m - x_s, squared.
  std::vector<std::size_t> per_label_size_;
};

/// One grid point.
struct SweepPoint {
  double delay_s = 0.0;               ///< One-way delay, each direction. Unit: [s].
  double jitter_s = 0.0;              ///< Uniform jitter on top of it. Unit: [s].
  double loss_rate = 0.0;             ///< Fraction of samples lost, each direction.
  double rms_position_error_m = 0.0;  ///< Over all axes and cycles. Unit: [m].
  double rms_force_sum_N = 0.0;       ///< Unit: [N].
  double max_position_error_m = 0.0;  ///< Unit: [m].
  double mean_thd_x_slave = 0.0;      ///< Mean slave position THD while grasping.
  /// Bounded: no non-finite command, no safe entry, |x| < 0.1 m, and |x_m(t - T) - x_s(t)| < 10 mm
  /// (with T the one-way delay: a slave that follows the delayed master is v T behind it).
  bool stable = true;
  // Section 5.2's findings on this run (the whole scenario; false when it was cut short).
  double thd_x_free_slave = 0.0;     ///< Mean slave position THD in free motion.
  bool grasp_thd_over_free = false;  ///< Slave position THD in grasp > 2x in free motion.
  bool a0_leads_grasp = false;       ///< a0 has the top content rate in grasp (both sides).
  bool a1_in_horizontal = false;     ///< a1 second in horizontal manipulation (both sides).
  bool b1_in_vertical = false;       ///< b1 second in vertical manipulation (both sides).
  bool findings_hold() const noexcept {
    return grasp_thd_over_free && a0_leads_grasp && a1_in_horizontal && b1_in_vertical;
  }
  /// Time-domain passivity: energy its controllers dissipated (both sides), and the lowest
  /// observer margin seen (energy the channel released beyond what entered: never below 0 with
  /// the controller on). Unit: [J].
  double tdpa_dissipated_J = 0.0;
  double tdpa_min_margin_J = 0.0;
  /// DelayedTransparency with T = delay_s: RMS of x_m(t - T) - x_s(t) [m], of f_m(t) + f_s(t - T)
  /// [N], and the drift ratio (NaN when no phase label has 10 s).
  double rms_delayed_tracking_m = 0.0;
  double rms_delayed_force_N = 0.0;
  double drift_ratio = 0.0;
  double delayed_drift_ratio = 0.0;  ///< DelayedTransparency::delayed_drift_ratio.
  /// Model mediation: the master's mean model weight, and the energy its renderer's passivity
  /// controller removed. Unit: [J].
  double mean_mediation = 0.0;
  double mmt_dissipated_J = 0.0;
  /// Samples sent a second each way over the run (the rate without a deadband). Unit: [1/s].
  double sent_per_s_master_to_slave = 0.0;
  double sent_per_s_slave_to_master = 0.0;
  std::uint64_t safe_entries = 0;  ///< Safe-state entries of either side, pre-roll included.
};

/// Runs the grid (delays x jitters x losses) over the first @p duration_s of the scenario (0:
/// all of it). @p analysis_stride analyses every n-th cycle.
std::vector<SweepPoint> RunSweep(const Scenario& scenario, const std::vector<double>& delays_s,
                                 const std::vector<double>& loss_rates, int analysis_stride = 10,
                                 double duration_s = 0.0,
                                 const std::vector<double>& jitters_s = {0.0});

/// The points as CSV with a header row.
std::string SweepCsv(const std::vector<SweepPoint>& points);

}  // namespace hapnet::sim
