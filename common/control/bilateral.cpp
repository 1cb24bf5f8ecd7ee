#include "hapnet/control/bilateral.hpp"

namespace hapnet::control {

const char* SideName(Side side) noexcept { return side == Side::kMaster ? "master" : "slave"; }

}  // namespace hapnet::control
