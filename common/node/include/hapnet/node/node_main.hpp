#pragma once
/// @file
/// The shared main() of hapnet-master and hapnet-slave: command line, config, drives, signals,
/// run, statistics.

#include "hapnet/control/bilateral.hpp"

namespace hapnet::node {

/// Runs a node for @p side. @return the process exit code (0 on a clean stop, 2 on bad config).
int NodeMain(control::Side side, int argc, char** argv);

}  // namespace hapnet::node
