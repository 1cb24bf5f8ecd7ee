#include "hapnet/app/node_main.hpp"

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <cmath>
#include <csignal>
#include <fstream>
#include <iostream>

#include "hapnet/config/files.hpp"
#include "hapnet/config/yaml_reader.hpp"
#include "hapnet/dds/dds_config.hpp"
#include "hapnet/drive/can_drive.hpp"
#include "hapnet/node/bilateral_node.hpp"
#include "hapnet/node/node_config.hpp"
#include "hapnet/sim/scenario.hpp"
#include "hapnet/sim/simulated_drive.hpp"

namespace hapnet::app {
namespace {

using node::NodeConfig;

std::atomic<bool> g_stop{false};

void OnSignal(int) { g_stop.store(true); }

}  // namespace

node::DriveDefaults SimDriveDefaults(const std::string& scenario_path) {
  const sim::Scenario s = sim::LoadScenario(scenario_path);
  node::DriveDefaults d{s.angles_deg, s.control, {}};
  for (const auto& p : s.phases) d.phase_labels.push_back(p.label);
  return d;
}

NodeConfig LoadNodeConfig(const std::string& path, control::Side side) {
  return node::LoadNodeConfig(path, side, SimDriveDefaults);
}

std::unique_ptr<drive::DriveInterface> MakeDrive(const NodeConfig& c) {
  if (c.drive_backend == "can") return std::make_unique<drive::CanDrive>(c.can, c.rate_hz);
  const sim::Scenario s = sim::LoadScenario(c.sim_scenario_file);
  // Plant substeps near 25 us whatever the loop rate.
  const int substeps = std::max(s.substeps, static_cast<int>(std::ceil(c.period_s() / 25e-6)));
  return sim::SimulatedDrive::ForSide(s, c.side, substeps);
}

int NodeMain(control::Side side, int argc, char** argv) {
  const std::string name = std::string("hapnet-") + control::SideName(side);
  CLI::App app{name + ": the " + control::SideName(side) +
               " side of the bilateral system (fixed-rate loop, DDS to the peer)"};
  std::string config_file, stats_file, prefix, dds_config;
  int domain = -1;
  double duration = -1.0, rate = -1.0;
  bool no_rt = false, quiet = false, standalone = false;
  std::string latency_record;
  app.add_option("--config,-c", config_file, "node config YAML (deploy/config/*.yaml)")->required();
  app.add_option("--domain", domain, "override dds.domain")->check(CLI::Range(0, 230));
  app.add_option("--topic-prefix", prefix, "override dds.topic_prefix");
  app.add_option("--dds-config", dds_config, "override dds.config_file (Cyclone XML)");
  std::string security_dir;
  bool no_security = false;
  app.add_option("--security-dir", security_dir,
                 "turn DDS Security on with this side's credentials in this folder "
                 "(deploy/security/make-credentials.sh)");
  app.add_flag("--no-security", no_security, "turn DDS Security off (override)");
  app.add_option("--duration", duration, "override duration_s [s]")->check(CLI::NonNegativeNumber);
  app.add_option("--rate", rate, "override rate_hz [Hz]")->check(CLI::Range(10.0, 20000.0));
  app.add_option("--stats-file", stats_file, "write statistics JSON here at exit");
  app.add_flag("--no-realtime", no_rt, "do not ask for SCHED_FIFO or mlockall");
  app.add_option("--latency-record", latency_record,
                 "record every received peer sample's echo timestamps into this CSV "
                 "(analyse with hapnet-analyzer latency)");
  int payload_bytes = 0;
  long samples = 0;
  app.add_option("--samples", samples, "stop after this many cycles (samples sent)")
      ->check(CLI::PositiveNumber);
  app.add_option("--payload-bytes", payload_bytes,
                 "with --standalone: exchange probe samples of this payload instead of the "
                 "580-byte state sample")
      ->check(CLI::Range(1, 65000));
  app.add_flag("--standalone", standalone,
               "latency run only: publish and measure, never couple or move the drives");
  app.add_flag("--quiet,-q", quiet, "no status lines");
  CLI11_PARSE(app, argc, argv);
  // Logs go to stderr with the statistics; stdout stays free for tools.
  spdlog::set_default_logger(spdlog::stderr_color_mt("hapnet"));
  spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
  dds::RouteCycloneLog();

  NodeConfig config;
  try {
    config = LoadNodeConfig(config_file, side);
    if (domain >= 0) config.dds.domain = domain;
    if (!prefix.empty()) config.dds.topic_prefix = prefix;
    if (!dds_config.empty()) config.dds.config_file = dds_config;
    if (!security_dir.empty())
      dds::EnableSecurity(config.dds, security_dir, control::SideName(side));
    if (no_security) config.dds.security.enabled = false;
    if (duration >= 0) config.duration_s = duration;
    if (rate > 0) {
      config.rate_hz = rate;
      config.control.period_s = 1.0 / rate;
    }
    if (!stats_file.empty()) config.stats_file = stats_file;
    if (no_rt) config.realtime = node::RealtimeConfig{false, 0, -1, -1};
    if (quiet) config.status_interval_s = 0;
    if (!latency_record.empty()) config.latency_record_file = latency_record;
    if (standalone) config.standalone = true;
    if (samples > 0) config.duration_s = static_cast<double>(samples) / config.rate_hz;
    if (payload_bytes > 0) {
      if (!standalone) throw std::invalid_argument("--payload-bytes needs --standalone");
      config.payload_bytes = payload_bytes;
    }
  } catch (const std::exception& e) {
    std::cerr << name << ": error: " << e.what() << "\n";
    return 2;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  try {
    node::BilateralNode node(config, MakeDrive(config), node::MakeDdsPeerLink(config));
    spdlog::info(
        "{}: {} axes at {} Hz, DDS domain {} prefix '{}', DDS Security {}, waiting for the peer",
        name, config.axes(), config.rate_hz, config.dds.domain, config.dds.topic_prefix,
        config.dds.security.enabled ? "on" : "off");
    node.Run(g_stop);
    std::cerr << node.StatsText();
    node.WriteLatencyRecord(config.latency_record_file);
    if (!config.latency_record_file.empty()) {
      spdlog::info("{}: latency recording written to {}", name, config.latency_record_file);
    }
    if (!config.stats_file.empty()) {
      // Atomically: a reader (a test, a dashboard) never sees half a file.
      try {
        config::WriteFileAtomically(config.stats_file, node.StatsJson());
        spdlog::info("{}: statistics written to {}", name, config.stats_file);
      } catch (const std::exception& e) {
        std::cerr << name << ": " << e.what() << "\n";
      }
    }
  } catch (const std::exception& e) {
    std::cerr << name << ": error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}

}  // namespace hapnet::app
