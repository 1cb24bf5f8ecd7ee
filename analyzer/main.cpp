// hapnet-analyzer: DFS spatial modes, THD and content rates of a bilateral run.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <csignal>

#include "hapnet/analysis/live.hpp"
#include "hapnet/analysis/offline.hpp"
#include "hapnet/app/analyzer_config.hpp"
#include "hapnet/config/files.hpp"
#include "hapnet/dds/dds_config.hpp"
#include "hapnet/latency/report.hpp"

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

void WriteSummary(const hapnet::analysis::PhaseSummary& summary, const std::string& path,
                  const std::string& source) {
  const std::string md = summary.Markdown();
  std::cout << md;
  std::ofstream out(path);
  out << "# Summary of " << source << "\n\n" << md;
  if (!out) throw std::runtime_error(path + ": cannot write the summary");
  std::cerr << "hapnet-analyzer: summary written to " << path << "\n";
}

int Offline(const hapnet::analysis::OfflineOptions& options, bool summary,
            const std::string& summary_path, const std::string& plot_dir) {
  const auto result = hapnet::analysis::RunOffline(options);
  std::cerr << "hapnet-analyzer: " << result.rows << " rows, N = " << result.axes << ", "
            << result.seconds << " s (" << static_cast<double>(result.rows) / result.seconds
            << " rows/s) -> " << options.output << "\n";
  if (summary) {
    WriteSummary(
        result.summary,
        summary_path.empty()
            ? std::filesystem::path(options.output).replace_extension(".summary.md").string()
            : summary_path,
        options.input);
  }
  if (!plot_dir.empty()) {
    hapnet::analysis::RunPlotScript(options.input, options.output, plot_dir,
                                    std::filesystem::path(options.input).filename().string());
    std::cerr << "hapnet-analyzer: figures written to " << plot_dir << "/\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "hapnet-analyzer: spatial modal analysis (DFS, THD, content rates) of master/slave runs"};
  app.require_subcommand(1);

  hapnet::analysis::OfflineOptions options;
  std::string angles;
  bool summary = false;
  std::string summary_path;
  std::string plot_dir;
  CLI::App* offline = app.add_subcommand("offline", "analyse a recording CSV");
  offline
      ->add_option("--input,-i", options.input, "recording CSV (t, m_x{n}, s_x{n}, m_f{n}, s_f{n})")
      ->required();
  offline->add_option("--output,-o", options.output, "modes CSV to write")->required();
  offline->add_option("--angles-deg", angles,
                      "actuator angles in degrees, comma-separated (default: from the recording's "
                      "'# angles_deg:' metadata)");
  offline
      ->add_option("--floor-x-m", options.floors.position_m,
                   "position modes below this norm give nan indices [m]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  offline
      ->add_option("--floor-f-n", options.floors.force_N,
                   "force modes below this norm give nan indices [N]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  offline
      ->add_option("--max-condition", options.dfs.max_condition_number,
                   "largest accepted condition number of T_N^-1")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  offline->add_flag("--summary", summary, "print the per-phase summary and write it as markdown");
  offline->add_option("--summary-file", summary_path,
                      "where to write the markdown summary (default: OUTPUT with .summary.md)");
  offline->add_option("--plot", plot_dir, "write Fig. 6 and Fig. 7 style PNGs into this folder");

  std::string live_config, live_prefix, live_dds, live_recording, live_modes, live_plot;
  int live_domain = -1;
  double live_duration = -1, live_idle = -1;
  bool live_summary = false, live_quiet = false;
  CLI::App* live = app.add_subcommand("live", "subscribe to a running master and slave");
  live->add_option("--config,-c", live_config, "analyzer YAML (deploy/config/analyzer.yaml)")
      ->required();
  live->add_option("--domain", live_domain, "override dds.domain")->check(CLI::Range(0, 230));
  live->add_option("--topic-prefix", live_prefix, "override dds.topic_prefix");
  live->add_option("--dds-config", live_dds, "override dds.config_file");
  std::string live_security;
  bool live_no_security = false;
  live->add_option("--security-dir", live_security,
                   "turn DDS Security on with the analyzer credentials in this folder "
                   "(deploy/security/make-credentials.sh)");
  live->add_flag("--no-security", live_no_security, "turn DDS Security off (override)");
  live->add_option("--recording", live_recording, "recording CSV to write (override)");
  live->add_option("--output,-o", live_modes, "modes CSV to write (override)");
  live->add_option("--duration", live_duration, "stop after this long [s]");
  live->add_option("--idle-stop", live_idle, "stop this long after the master goes quiet [s]");
  live->add_flag("--summary", live_summary, "print and write the per-phase summary at the end");
  live->add_option("--plot", live_plot, "write the figures into this folder at the end");
  live->add_flag("--quiet,-q", live_quiet, "no status lines");
  std::string live_http, live_token;
  live->add_option("--http", live_http,
                   "serve the live dashboard on ADDRESS:PORT (127.0.0.1:8080; port 0: any free "
                   "one; other than loopback needs --http-token)");
  live->add_option("--http-token", live_token, "access token of the dashboard (override)");

  hapnet::latency::ReportOptions lat;
  std::string clocks = "auto";
  bool lat_plot = false;
  CLI::App* latency = app.add_subcommand(
      "latency", "report a latency run: nodes' --latency-record CSVs (one or both sides)");
  latency->add_option("--input,-i", lat.inputs, "latency recording(s) of the master and/or slave")
      ->required()
      ->expected(1, 2);
  latency->add_option("--output-dir,-o", lat.output_dir, "where the CSV, JSON, text and PNG go")
      ->required();
  latency
      ->add_option("--clocks", clocks,
                   "auto (synchronised if one host), synchronised (PTP/chrony) or unsynchronised")
      ->check(CLI::IsMember({"auto", "synchronised", "unsynchronised"}));
  latency->add_option("--bins", lat.histogram_bins, "histogram bins")->capture_default_str();
  latency->add_flag("--plot", lat_plot, "also write latency.png (histogram and time series)");

  CLI11_PARSE(app, argc, argv);
  try {
    if (latency->parsed()) {
      lat.clocks = clocks == "synchronised"     ? hapnet::latency::ClockSync::kSynchronised
                   : clocks == "unsynchronised" ? hapnet::latency::ClockSync::kUnsynchronised
                                                : hapnet::latency::ClockSync::kAuto;
      std::cout << hapnet::latency::WriteReport(lat);
      if (lat_plot) {
        const std::string script = hapnet::config::DataPath(
            "plot_latency.py",
            (std::filesystem::path(HAPNET_PLOT_SCRIPT_DIR) / "plot_latency.py").string());
        if (script.empty()) {
          throw std::runtime_error(
              "plot_latency.py not found (in $HAPNET_DATA_DIR, "
              "<prefix>/share/hapnet or the source tree)");
        }
        std::string cmd =
            "/usr/bin/python3 " + script + " --output " + lat.output_dir + "/latency.png";
        for (const auto& in : lat.inputs) cmd += " --input " + in;
        if (std::system(cmd.c_str()) != 0) throw std::runtime_error("the latency plot failed");
      }
      std::cerr << "hapnet-analyzer: latency report in " << lat.output_dir << "/\n";
      return 0;
    }
    if (live->parsed()) {
      hapnet::analysis::LiveOptions o = hapnet::app::LoadAnalyzerConfig(live_config);
      if (live_domain >= 0) o.dds.domain = live_domain;
      if (!live_prefix.empty()) o.dds.topic_prefix = live_prefix;
      if (!live_dds.empty()) o.dds.config_file = live_dds;
      if (!live_security.empty()) hapnet::dds::EnableSecurity(o.dds, live_security, "analyzer");
      if (live_no_security) o.dds.security.enabled = false;
      spdlog::set_default_logger(spdlog::stderr_color_mt("hapnet"));
      spdlog::set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
      hapnet::dds::RouteCycloneLog();
      if (!live_recording.empty()) o.recording = live_recording;
      if (!live_modes.empty()) o.modes = live_modes;
      if (live_duration >= 0) o.duration_s = live_duration;
      if (live_idle >= 0) o.idle_stop_s = live_idle;
      if (live_quiet) o.status_interval_s = 0;
      if (!live_http.empty()) hapnet::dashboard::ParseHttpAddress(live_http, o.dashboard);
      if (!live_token.empty()) o.dashboard.token = live_token;
      hapnet::dashboard::CheckDashboard(o.dashboard);
      if ((live_summary || !live_plot.empty()) && (o.recording.empty() || o.modes.empty())) {
        throw std::invalid_argument(
            "--summary and --plot need both the recording and the modes "
            "output (output.recording, output.modes)");
      }
      std::signal(SIGINT, OnSignal);
      std::signal(SIGTERM, OnSignal);
      hapnet::analysis::PhaseSummary summary_acc;
      std::cerr << "hapnet-analyzer: live on DDS domain " << o.dds.domain << ", prefix '"
                << o.dds.topic_prefix << "', N = " << o.angles_deg.size() << ", DDS Security "
                << (o.dds.security.enabled ? "on" : "off") << "\n";
      const auto st = hapnet::analysis::RunLive(o, g_stop, &summary_acc);
      std::cerr << "hapnet-analyzer: live run " << st.seconds << " s: " << st.rows
                << " paired rows; master samples " << st.master_samples << " (lost "
                << st.master_lost << "), slave samples " << st.slave_samples << " (lost "
                << st.slave_lost << "), telemetry batches " << st.master_batches << " / "
                << st.slave_batches << ", dropped by the nodes " << st.master_dropped << " / "
                << st.slave_dropped << ", invalid " << st.invalid << ", unpaired " << st.unpaired
                << ", mean pairing skew " << st.mean_pair_skew_ms << " ms";
      if (o.dashboard.enabled()) std::cerr << ", dashboard frames " << st.dashboard_frames;
      if (o.dds.security.enabled) {
        std::cerr << ", participants that never matched " << st.refused_participants;
      }
      std::cerr << "\n";
      if (!o.recording.empty()) std::cerr << "hapnet-analyzer: recording " << o.recording << "\n";
      if (!o.modes.empty()) std::cerr << "hapnet-analyzer: modes " << o.modes << "\n";
      if (live_summary && st.rows > 0) {
        WriteSummary(summary_acc,
                     std::filesystem::path(o.modes).replace_extension(".summary.md").string(),
                     o.recording);
      }
      if (!live_plot.empty() && st.rows > 0) {
        hapnet::analysis::RunPlotScript(o.recording, o.modes, live_plot, "live run");
        std::cerr << "hapnet-analyzer: figures written to " << live_plot << "/\n";
      }
      return st.rows > 0 ? 0 : 3;
    }
    if (!angles.empty()) options.angles_deg = hapnet::modal::ParseAnglesDeg(angles);
    return Offline(options, summary, summary_path, plot_dir);
  } catch (const std::exception& e) {
    std::cerr << "hapnet-analyzer: error: " << e.what() << "\n";
    return 2;
  }
}
