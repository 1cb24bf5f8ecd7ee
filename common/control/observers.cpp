#include "hapnet/control/observers.hpp"

#include <cmath>

namespace hapnet::control {

double LowPassAlpha(double cutoff_rad_s, double period_s) noexcept {
  return -std::expm1(-cutoff_rad_s * period_s);
}

}  // namespace hapnet::control
