// libFuzzer: every YAML reader on the same arbitrary file: node configs (master and slave, with
// base: to the shipped files allowed), analyzer live configs, virtual drives configs and
// scenarios. A bad file must end in config::ConfigError naming the file (or a base it names);
// anything else escaping is a crash.
#include <cstdlib>

#include "fuzz_support.hpp"
#include "hapnet/app/analyzer_config.hpp"
#include "hapnet/app/node_main.hpp"
#include "hapnet/config/yaml_reader.hpp"
#include "hapnet/sim/scenario.hpp"
#include "hapnet/vdrives/virtual_drives.hpp"

namespace {

template <class F>
void Expect(F&& load) {
  try {
    load();
  } catch (const hapnet::config::ConfigError&) {
    // the documented refusal
  } catch (const hapnet::dds::DdsError&) {
    // a DDS config file that Cyclone refuses (the analyzer checks its XML)
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = hapnet::fuzz::AsFile(data, size, ".yaml");
  Expect([&] { hapnet::app::LoadNodeConfig(path, hapnet::control::Side::kMaster); });
  Expect([&] { hapnet::app::LoadNodeConfig(path, hapnet::control::Side::kSlave); });
  Expect([&] { hapnet::sim::LoadScenario(path); });
  Expect([&] { hapnet::vdrives::LoadVirtualDrivesConfig(path); });
  Expect([&] { hapnet::app::LoadAnalyzerConfig(path); });
  return 0;
}
