#include "hapnet/sim/sweep.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "hapnet/modal/indices.hpp"
#include "hapnet/sim/lockstep.hpp"

namespace hapnet::sim {

std::vector<SweepPoint> RunSweep(const Scenario& scenario, const std::vector<double>& delays_s,
                                 const std::vector<double>& loss_rates, int analysis_stride,
                                 double duration_s) {
  const modal::ModalAnalyzer analyzer(modal::DfsTransform::FromDegrees(scenario.angles_deg),
                                      modal::IndexFloors{});
  std::vector<SweepPoint> out;
  const double duration = duration_s > 0 ? duration_s : scenario.duration_s();
  const auto cycles = static_cast<std::uint64_t>(duration * scenario.rate_hz);
  for (double delay : delays_s) {
    for (double loss : loss_rates) {
      LinkParameters link = scenario.link;
      link.delay_s = delay;
      link.loss_rate = loss;
      // The sweep measures the coupling, not the watchdog: the timeout stays above the delay.
      Scenario swept = scenario;
      swept.watchdog.peer_timeout_s =
          std::max(scenario.watchdog.peer_timeout_s, 2.0 * (delay + link.jitter_s) + 0.05);
      LockstepSimulation s(swept, link);
      SweepPoint p;
      p.delay_s = delay;
      p.loss_rate = loss;
      double sq_x = 0, sq_f = 0, thd_sum = 0;
      long samples = 0, thd_n = 0;
      modal::SideModes modes;
      for (std::uint64_t k = 0; k < cycles; ++k) {
        s.Step();
        const auto& m = s.master_state();
        const auto& sl = s.slave_state();
        const AxisVector ex = m.position_m - sl.position_m;
        const AxisVector ef = m.force_N + sl.force_N;
        sq_x += ex.squaredNorm();
        sq_f += ef.squaredNorm();
        samples += ex.size();
        const double max_ex = ex.cwiseAbs().maxCoeff();
        if (!std::isfinite(max_ex)) {
          p.stable = false;
          break;
        }
        p.max_position_error_m = std::max(p.max_position_error_m, max_ex);
        if (max_ex > 0.01 || m.position_m.cwiseAbs().maxCoeff() > 0.1) {
          p.stable = false;
          break;
        }
        if (k % static_cast<std::uint64_t>(analysis_stride) == 0 &&
            scenario.phases[s.phase_index()].label == "grasp") {
          analyzer.Analyze(sl.position_m, sl.force_N, modes);
          if (std::isfinite(modes.thd_position)) {
            thd_sum += modes.thd_position;
            ++thd_n;
          }
        }
      }
      if (s.stats().non_finite_cycles > 0 || s.stats().safe_entries > 0) p.stable = false;
      const double n = samples ? static_cast<double>(samples) : 1.0;
      p.rms_position_error_m = std::sqrt(sq_x / n);
      p.rms_force_sum_N = std::sqrt(sq_f / n);
      p.mean_thd_x_slave = thd_n ? thd_sum / static_cast<double>(thd_n) : modal::kUndefined;
      out.push_back(p);
    }
  }
  return out;
}

std::string SweepCsv(const std::vector<SweepPoint>& points) {
  std::string csv =
      "delay_ms,loss_rate,rms_position_error_um,rms_force_sum_N,max_position_error_um,"
      "mean_thd_x_slave,stable\n";
  char line[256];
  for (const SweepPoint& p : points) {
    std::snprintf(line, sizeof(line), "%.3f,%.3f,%.4f,%.5f,%.4f,%.5f,%d\n", p.delay_s * 1e3,
                  p.loss_rate, p.rms_position_error_m * 1e6, p.rms_force_sum_N,
                  p.max_position_error_m * 1e6, p.mean_thd_x_slave, p.stable ? 1 : 0);
    csv += line;
  }
  return csv;
}

}  // namespace hapnet::sim
