#pragma once
/// @file
/// Fixed-maximum-size vector and matrix types shared by the modal, control and simulation code.
/// Their storage is inline (no heap), so they can be used on the real-time path.

#include <Eigen/Core>

namespace hapnet {

/// Largest number of actuators (axes) per side that any part of hapnet supports.
inline constexpr int kMaxAxes = 16;

/// A vector of one value per actuator or per mode, up to kMaxAxes long, stored inline.
using AxisVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxAxes, 1>;

/// An N x N matrix (N <= kMaxAxes), stored inline.
using AxisMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxAxes, kMaxAxes>;

}  // namespace hapnet
