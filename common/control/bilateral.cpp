#include "hapnet/control/bilateral.hpp"

#include <cstdio>

namespace hapnet::control {

const char* SideName(Side side) noexcept { return side == Side::kMaster ? "master" : "slave"; }

std::string ShortNumber(double value) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", value);
  return buf;
}

}  // namespace hapnet::control
