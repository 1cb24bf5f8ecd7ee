#pragma once
/// @file
/// Evaluation indices of spatial modal information, Section 4 of Shimono, Hatta and Motoi (2013).
///
/// THD, eq. (17): sqrt(sum_{i>=2} R_ai^2 + R_bi^2) / sqrt(R_a0^2 + R_a1^2 + R_b1^2).
///
/// Content rates, eq. (18)-(20). The paper divides each R by the plain sum of all modes. Modes
/// are signed (a grasp can be negative, a manipulation goes both ways), so the plain sum can
/// vanish or change sign and the "percentages" then leave [0, 1]. hapnet reads the equations on
/// magnitudes: cr_j = |R_j| / sum_i |R_i|, which are fractions in [0, 1] summing to 1 and agree
/// with the paper whenever all modes are non-negative.
///
/// Where a denominator is below a floor (free motion with almost no force), the index carries no
/// information and is NaN, never inf or 0. Units of the floor: those of R ([m] or [N]).

#include <limits>

#include "hapnet/modal/dfs.hpp"
#include "hapnet/modal/types.hpp"

namespace hapnet::modal {

/// Quiet NaN, the value of an undefined index.
inline constexpr double kUndefined = std::numeric_limits<double>::quiet_NaN();

/// THD of modes in DFS order. Implements eq. (17) of Shimono, Hatta and Motoi (2013).
/// @param modes R in [m] or [N]. @param floor in the unit of @p modes.
/// @return dimensionless; NaN if the fundamental norm is below @p floor or any mode is not
///   finite; 0 for N <= 3 (no higher harmonics). Never throws.
double TotalHarmonicDistortion(const AxisVector& modes, double floor) noexcept;

/// Content rates on magnitudes into @p rates (resized to modes.size(), no allocation).
/// Implements eq. (18)-(20) of Shimono, Hatta and Motoi (2013), read on |R| (see above).
/// @param modes R in [m] or [N]. @param floor in the unit of @p modes.
/// @param rates dimensionless fractions; all NaN if sum |R| is below @p floor or any mode is
///   not finite. Never throws.
void ContentRates(const AxisVector& modes, double floor, AxisVector& rates) noexcept;

/// Floors below which the indices are undefined.
struct IndexFloors {
  /// Floor on the position denominators. Unit: [m].
  double position_m = 1e-9;
  /// Floor on the force denominators. Unit: [N]. The default is well above the RFOB noise of
  /// the simulated drives at rest and well below a light touch.
  double force_N = 0.05;
};

/// All modal information of one side at one instant.
struct SideModes {
  AxisVector position_modes_m;       ///< X = T_N x, eq. (9). Unit: [m].
  AxisVector force_modes_N;          ///< F = T_N f, eq. (10). Unit: [N].
  double thd_position = kUndefined;  ///< THD of X, eq. (17) (dimensionless).
  double thd_force = kUndefined;     ///< THD of F, eq. (17) (dimensionless).
  AxisVector content_position;       ///< Content rates of X, eq. (18)-(20) (fractions).
  AxisVector content_force;          ///< Content rates of F, eq. (18)-(20) (fractions).
};

/// Modes, THD and content rates of one side, per sample, without allocation: eq. (9)-(10),
/// (17) and (18)-(20) of Shimono, Hatta and Motoi (2013).
class ModalAnalyzer {
 public:
  /// @param transform the actuator arrangement. @param floors see IndexFloors.
  explicit ModalAnalyzer(DfsTransform transform, IndexFloors floors = {})
      : transform_(std::move(transform)), floors_(floors) {}

  /// Computes everything for positions @p x_m ([m]) and forces @p f_N ([N]), each of size N.
  /// Implements eq. (9)-(10), (17) and (18)-(20) of Shimono, Hatta and Motoi (2013); units of
  /// @p out as in SideModes. Never throws.
  void Analyze(const AxisVector& x_m, const AxisVector& f_N, SideModes& out) const noexcept;

  /// The DFS transform of eq. (9)-(16) for this side's actuator arrangement.
  const DfsTransform& transform() const noexcept { return transform_; }
  /// The floors below which the indices are NaN.
  const IndexFloors& floors() const noexcept { return floors_; }

 private:
  DfsTransform transform_;
  IndexFloors floors_;
};

}  // namespace hapnet::modal
