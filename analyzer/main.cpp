// hapnet-analyzer: DFS spatial modes, THD and content rates of a bilateral run.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "hapnet/analysis/offline.hpp"

namespace {

int Offline(const hapnet::analysis::OfflineOptions& options, bool summary,
            const std::string& summary_path, const std::string& plot_dir) {
  const auto result = hapnet::analysis::RunOffline(options);
  std::cerr << "hapnet-analyzer: " << result.rows << " rows, N = " << result.axes << ", "
            << result.seconds << " s (" << static_cast<double>(result.rows) / result.seconds
            << " rows/s) -> " << options.output << "\n";
  if (summary) {
    const std::string md = result.summary.Markdown();
    std::cout << md;
    const std::string path = summary_path.empty()
                                 ? std::filesystem::path(options.output).replace_extension(
                                       ".summary.md").string()
                                 : summary_path;
    std::ofstream out(path);
    out << "# Summary of " << options.input << "\n\n" << md;
    if (!out) throw std::runtime_error(path + ": cannot write the summary");
    std::cerr << "hapnet-analyzer: summary written to " << path << "\n";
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
  CLI::App app{"hapnet-analyzer: spatial modal analysis (DFS, THD, content rates) of master/slave runs"};
  app.require_subcommand(1);

  hapnet::analysis::OfflineOptions options;
  std::string angles;
  bool summary = false;
  std::string summary_path;
  std::string plot_dir;
  CLI::App* offline = app.add_subcommand("offline", "analyse a recording CSV");
  offline->add_option("--input,-i", options.input, "recording CSV (t, m_x{n}, s_x{n}, m_f{n}, s_f{n})")
      ->required();
  offline->add_option("--output,-o", options.output, "modes CSV to write")->required();
  offline->add_option("--angles-deg", angles,
                      "actuator angles in degrees, comma-separated (default: from the recording's "
                      "'# angles_deg:' metadata)");
  offline->add_option("--floor-x-m", options.floors.position_m,
                      "position modes below this norm give nan indices [m]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  offline->add_option("--floor-f-n", options.floors.force_N,
                      "force modes below this norm give nan indices [N]")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  offline->add_option("--max-condition", options.dfs.max_condition_number,
                      "largest accepted condition number of T_N^-1")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  offline->add_flag("--summary", summary, "print the per-phase summary and write it as markdown");
  offline->add_option("--summary-file", summary_path,
                      "where to write the markdown summary (default: OUTPUT with .summary.md)");
  offline->add_option("--plot", plot_dir, "write Fig. 6 and Fig. 7 style PNGs into this folder");

  CLI11_PARSE(app, argc, argv);
  try {
    if (!angles.empty()) options.angles_deg = hapnet::modal::ParseAnglesDeg(angles);
    return Offline(options, summary, summary_path, plot_dir);
  } catch (const std::exception& e) {
    std::cerr << "hapnet-analyzer: error: " << e.what() << "\n";
    return 2;
  }
}
