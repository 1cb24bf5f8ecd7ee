// hapnet-test-modes-echo: subscribes to <prefix>modes, the analyzer's ModesSample topic, and
// writes what it received as CSV (one row per sample: the master and slave sequences and the
// four THD values, %.17g), for tests that compare what another consumer shows with the topic
// itself. Runs for --duration seconds or until SIGTERM/SIGINT; exit code 0 when at least one
// sample came, 1 when none.
#include <CLI/CLI.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <thread>

#include "hapnet.h"
#include "hapnet/dds/dds.hpp"
#include "hapnet/dds/dds_config.hpp"

namespace {
std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"hapnet-test-modes-echo: the modes topic as CSV"};
  hapnet::dds::DdsSettings dds;
  std::string output;
  double duration_s = 10.0;
  app.add_option("--domain", dds.domain)->check(CLI::Range(0, 230));
  app.add_option("--topic-prefix", dds.topic_prefix);
  app.add_option("--dds-config", dds.config_file, "Cyclone DDS XML");
  app.add_option("--duration", duration_s, "listen this long [s]")->check(CLI::PositiveNumber);
  app.add_option("-o,--output", output, "CSV to write")->required();
  CLI11_PARSE(app, argc, argv);
  hapnet::dds::RouteCycloneLog();
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);
  std::FILE* out = std::fopen(output.c_str(), "w");
  if (out == nullptr) {
    std::cerr << "hapnet-test-modes-echo: cannot write " << output << std::endl;
    return 2;
  }
  std::fprintf(out, "master_sequence,slave_sequence,master_thd_x,master_thd_f,slave_thd_x,"
                    "slave_thd_f\n");
  long received = 0;
  try {
    const hapnet::dds::Participant participant(dds);
    hapnet::dds::Reader<hapnet_msg_ModesSample> reader(participant, &hapnet_msg_ModesSample_desc,
                                                        "modes", 4096);
    constexpr int kBatch = 256;
    static hapnet_msg_ModesSample samples[kBatch];
    static dds_sample_info_t infos[kBatch];
    const auto end = std::chrono::steady_clock::now() +
                     std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                         std::chrono::duration<double>(duration_s));
    while (!g_stop && std::chrono::steady_clock::now() < end) {
      const int n = reader.Take(samples, infos, kBatch);
      for (int i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const hapnet_msg_ModesSample& m = samples[i];
        std::fprintf(out, "%llu,%llu,%.17g,%.17g,%.17g,%.17g\n",
                     static_cast<unsigned long long>(m.master_sequence),
                     static_cast<unsigned long long>(m.slave_sequence), m.master_thd_x,
                     m.master_thd_f, m.slave_thd_x, m.slave_thd_f);
        ++received;
      }
      if (n <= 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  } catch (const std::exception& e) {
    std::cerr << "hapnet-test-modes-echo: " << e.what() << std::endl;
    std::fclose(out);
    return 2;
  }
  std::fclose(out);
  std::cout << "modes samples received: " << received << std::endl;
  return received > 0 ? 0 : 1;
}
