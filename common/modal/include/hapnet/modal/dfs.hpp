#pragma once
/// @file
/// Spatial modal decomposition by discrete Fourier series expansion (DFS), Section 3 of
/// Shimono, Hatta and Motoi (2013), eq. (9)-(16).
///
/// N linear actuators sit at angles theta_k (rad) around a common centre. A quantity r measured
/// at every actuator (position in m, or force in N) is read as samples of a spatial wave of
/// period 2*pi:
///   r_k = R_a0 + R_a1 cos(theta_k) + R_b1 sin(theta_k) + R_a2 cos(2 theta_k) + ...
/// that is r = T_N^-1 R, eq. (13)-(16). The modes are ordered and named a0, a1, b1, a2, b2, ...
/// (a0: grasping, a1: horizontal manipulation, b1: vertical manipulation). For even N the last
/// mode is a_{N/2}, which has no b partner. T_N = (T_N^-1)^-1 is computed once, at configuration.

#include <span>
#include <string>
#include <vector>

#include "hapnet/modal/types.hpp"

namespace hapnet::modal {

/// Name of mode @p index (0-based) in the paper's order: 0 -> "a0", 1 -> "a1", 2 -> "b1", ...
/// Implements the mode order of eq. (11)-(12) of Shimono, Hatta and Motoi (2013).
std::string ModeName(int index);

/// Spatial order of mode @p index: 0 for a0, 1 for a1 and b1, 2 for a2 and b2, ...
/// (dimensionless). Implements the order |n/2| of eq. (16) of Shimono, Hatta and Motoi (2013).
constexpr int ModeOrder(int index) noexcept { return (index + 1) / 2; }

/// T_N^-1 for the given actuator angles. Implements eq. (15)-(16) of Shimono, Hatta and Motoi
/// (2013). Unit of the angles: [rad]; the entries are dimensionless.
/// Entry (k, n) with 0-based column n: 1 for n = 0; cos(((n+1)/2) theta_k) for odd n;
/// sin(((n+1)/2) theta_k) for even n > 0. Requires 1 <= angles.size() <= kMaxAxes.
/// @throws std::invalid_argument if angles.size() is outside 1..kMaxAxes. Angles are not
///   checked here (DfsTransform checks them).
AxisMatrix InverseTransformMatrix(std::span<const double> angles_rad);

/// Options for accepting an actuator arrangement.
struct DfsOptions {
  /// Largest accepted 2-norm condition number of T_N^-1 (dimensionless). Above it, measurement
  /// noise of 1 part in 10^6 of full scale would be amplified to the size of a whole mode, so the
  /// modes carry no information. Uniform layouts have a condition number of about sqrt(2).
  /// No equation of the paper: hapnet's acceptance test of a layout.
  double max_condition_number = 1e6;
};

/// The DFS transform for one actuator arrangement. Implements eq. (9)-(16) of Shimono, Hatta
/// and Motoi (2013): eq. (9)-(10) forward, (13)-(14) inverse, T_N^-1 by eq. (15)-(16).
class DfsTransform {
 public:
  /// Builds the transform for actuator angles in [rad]: T_N^-1 by eq. (15)-(16) of Shimono,
  /// Hatta and Motoi (2013), and T_N = (T_N^-1)^-1 (the paper's "calculated from T_N^-1").
  /// @throws std::invalid_argument if N is outside 1..kMaxAxes, an angle is not finite, two
  ///   actuators share an angle (mod 2 pi), or T_N^-1 is singular or its condition number is above
  ///   DfsOptions::max_condition_number; the message says which actuators or which mode are the
  ///   cause.
  explicit DfsTransform(std::span<const double> angles_rad, DfsOptions options = {});

  /// Same as the constructor (eq. (15)-(16)), with angles in [deg].
  /// @throws std::invalid_argument as the constructor.
  static DfsTransform FromDegrees(std::span<const double> angles_deg, DfsOptions options = {});

  /// Number of actuators N (= number of modes).
  int size() const noexcept { return static_cast<int>(angles_rad_.size()); }
  /// Actuator angles. Unit: [rad].
  const std::vector<double>& angles_rad() const noexcept { return angles_rad_; }
  /// Mode names in order: a0, a1, b1, ...
  const std::vector<std::string>& mode_names() const noexcept { return mode_names_; }
  /// T_N^-1 (modes to actuators), eq. (15).
  const AxisMatrix& inverse_matrix() const noexcept { return inverse_; }
  /// T_N (actuators to modes) of eq. (9)-(10).
  const AxisMatrix& matrix() const noexcept { return forward_; }
  /// 2-norm condition number of T_N^-1 (dimensionless).
  double condition_number() const noexcept { return condition_number_; }

  /// Modes = T_N r. Implements eq. (9)-(10) of Shimono, Hatta and Motoi (2013).
  /// @p actuator_values has size N; units [m] (x, eq. (9)) or [N] (f, eq. (10)), and @p modes
  /// gets the same unit. No allocation; never throws.
  void Forward(const AxisVector& actuator_values, AxisVector& modes) const noexcept {
    modes.noalias() = forward_ * actuator_values;
  }
  /// r = T_N^-1 modes. Implements eq. (13)-(14) of Shimono, Hatta and Motoi (2013).
  /// @p modes has size N; units [m] (eq. (13)) or [N] (eq. (14)), and @p actuator_values gets
  /// the same unit. No allocation; never throws.
  void Inverse(const AxisVector& modes, AxisVector& actuator_values) const noexcept {
    actuator_values.noalias() = inverse_ * modes;
  }

 private:
  std::vector<double> angles_rad_;
  std::vector<std::string> mode_names_;
  AxisMatrix inverse_;
  AxisMatrix forward_;
  double condition_number_ = 0.0;
};

/// Parses a comma-separated list of angles in degrees, e.g. "-90,20,65,115,160".
/// No equation of the paper. @return the angles in [deg].
/// @throws std::invalid_argument naming the offending item.
std::vector<double> ParseAnglesDeg(const std::string& text);

}  // namespace hapnet::modal
