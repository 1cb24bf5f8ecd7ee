// Uses the installed package as an outside project would, one check per exported library:
// - hapnet::modal: the paper's five-finger layout, a pure a1 position pattern (X = T x puts all
//   of it in a1: THD 0) and a force pattern with an a2 part (THD > 0);
// - hapnet::control: one side's controller holds still with no peer force and no error;
// - hapnet::analysis (with record and config): RunOffline on a three-row recording it writes;
// - hapnet::latency: the nearest-rank summary of known values.
// Prints the results and exits 0 when they are right.
#include <cmath>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "hapnet/analysis/offline.hpp"
#include "hapnet/control/side_controller.hpp"
#include "hapnet/latency/latency.hpp"
#include "hapnet/modal/dfs.hpp"
#include "hapnet/modal/indices.hpp"

namespace {

bool Modal(const std::vector<double>& angles) {
  const auto t = hapnet::modal::DfsTransform::FromDegrees(angles);
  hapnet::modal::ModalAnalyzer analyzer(t);
  hapnet::AxisVector x(5), f(5);
  for (int k = 0; k < 5; ++k) {
    const double th = angles[k] * M_PI / 180.0;
    x(k) = 0.002 * std::cos(th);            // a pure a1 displacement
    f(k) = 1.0 + 0.5 * std::cos(2.0 * th);  // a0 and a2 (a higher mode: THD > 0)
  }
  hapnet::modal::SideModes m;
  analyzer.Analyze(x, f, m);
  std::printf("modes:");
  for (const auto& name : t.mode_names()) std::printf(" %s", name.c_str());
  std::printf("\nposition modes [m]:");
  for (int k = 0; k < 5; ++k) std::printf(" %.6g", m.position_modes_m(k));
  std::printf("\nTHD x %.6g, THD f %.6g\n", m.thd_position, m.thd_force);
  return t.mode_names().size() == 5 && std::abs(m.position_modes_m(1) - 0.002) < 1e-12 &&
         m.thd_position < 1e-9 && m.thd_force > 0.1;
}

bool Control() {
  hapnet::control::ControlConfig c;
  hapnet::control::SideController master(hapnet::control::Side::kMaster, 5, c);
  const hapnet::AxisVector x = hapnet::AxisVector::Constant(5, 0.01);
  master.Reset(x);
  const hapnet::control::SideState peer = master.Observe(x);
  hapnet::AxisVector current;
  const std::uint32_t status = master.Command(peer, 1.0, current);
  std::printf("control: current %.3g A, status %u\n", current.cwiseAbs().maxCoeff(), status);
  return status == 0 && current.cwiseAbs().maxCoeff() < 1e-12;
}

bool Analysis(const std::vector<double>& angles) {
  // In a folder of its own under the system's temporary directory, removed afterwards: never
  // into the working directory (a source tree).
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("hapnet-consumer-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "recording.csv").string();
  {
    std::ofstream out(path);
    out << "# angles_deg: -100,25,70,110,150\nt";
    for (const char* q : {"m_x", "s_x", "m_f", "s_f"}) {
      for (int k = 1; k <= 5; ++k) out << ',' << q << k;
    }
    out << ",phase\n";
    for (int row = 0; row < 3; ++row) {
      out << row * 1e-3;
      for (int q = 0; q < 4; ++q) {
        for (int k = 0; k < 5; ++k) {
          const double th = angles[k] * M_PI / 180.0;
          out << ',' << (q < 2 ? 0.002 * std::cos(th) : (q == 2 ? 1.0 : -1.0));
        }
      }
      out << ",grasp\n";
    }
  }
  hapnet::analysis::OfflineOptions o;
  o.input = path;
  const hapnet::analysis::OfflineResult r = hapnet::analysis::RunOffline(o);
  std::filesystem::remove_all(dir);
  std::printf("analysis: %ld rows, N = %d, %s\n", r.rows, r.axes,
              r.mode_names.empty() ? "-" : r.mode_names[1].c_str());
  return r.rows == 3 && r.axes == 5 && r.mode_names.size() == 5 && r.mode_names[1] == "a1";
}

bool Latency() {
  std::vector<std::int64_t> v{5, 1, 4, 2, 3};
  const hapnet::latency::Summary s = hapnet::latency::Summarize(v);
  std::printf("latency: p50 %.0f ns, max %.0f ns\n", s.p50, s.max);
  return s.count == 5 && s.p50 == 3 && s.max == 5 && s.min == 1;
}

}  // namespace

int main() {
  const std::vector<double> angles{-100, 25, 70, 110, 150};
  const bool ok = Modal(angles) && Control() && Analysis(angles) && Latency();
  std::printf("%s\n", ok ? "consumer: ok" : "consumer: WRONG");
  return ok ? 0 : 1;
}
