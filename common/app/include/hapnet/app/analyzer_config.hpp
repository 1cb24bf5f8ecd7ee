#pragma once
/// @file
/// The analyzer's YAML (`hapnet-analyzer live -c`): DDS, the angles (or a scenario to take them
/// from; the phase labels come with the master's telemetry), floors, outputs, pairing and the
/// dashboard. It sits with the
/// programs' mains because a scenario file is the simulation's format; the live analysis itself
/// (analysis/live.hpp) needs neither the simulation nor the nodes.

#include <string>

#include "hapnet/analysis/live.hpp"

namespace hapnet::app {

/// Loads the analyzer YAML. Relative paths are taken relative to the file.
/// @throws config::ConfigError naming file, line, key and value.
analysis::LiveOptions LoadAnalyzerConfig(const std::string& path);

}  // namespace hapnet::app
