#include "hapnet/control/observers.hpp"

#include <cmath>

namespace hapnet::control {

double LowPassAlpha(double cutoff_rad_s, double period_s) noexcept {
  return -std::expm1(-cutoff_rad_s * period_s);
}

double FrictionModel::Force(double v) const noexcept {
  return coulomb_N * std::tanh(v / stiction_velocity_m_per_s) + viscous_N_s_per_m * v;
}

}  // namespace hapnet::control
