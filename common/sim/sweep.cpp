#include "hapnet/sim/sweep.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "hapnet/analysis/offline.hpp"
#include "hapnet/analysis/summary.hpp"
#include "hapnet/modal/indices.hpp"
#include "hapnet/sim/lockstep.hpp"

namespace hapnet::sim {

std::vector<SweepPoint> RunSweep(const Scenario& scenario, const std::vector<double>& delays_s,
                                 const std::vector<double>& loss_rates, int analysis_stride,
                                 double duration_s, const std::vector<double>& jitters_s) {
  const modal::DfsTransform transform = modal::DfsTransform::FromDegrees(scenario.angles_deg);
  std::vector<SweepPoint> out;
  const double duration = duration_s > 0 ? duration_s : scenario.duration_s();
  const auto cycles = static_cast<std::uint64_t>(duration * scenario.rate_hz);
  for (double delay : delays_s) {
    for (double jitter : jitters_s) {
      for (double loss : loss_rates) {
        LinkParameters link = scenario.link;
        link.delay_s = delay;
        link.jitter_s = jitter;
        link.loss_rate = loss;
        // The sweep measures the coupling, not the watchdog. Liveness goes by the gap between
        // arrivals, whatever the delay; a live sample is at most delay + jitter + peer_timeout_s
        // old, so only a delay near or beyond watchdog.max_delay_s needs a larger limit.
        Scenario swept = scenario;
        swept.watchdog.max_delay_s = std::max(scenario.watchdog.max_delay_s,
                                              delay + jitter + scenario.watchdog.peer_timeout_s);
        LockstepSimulation s(swept, link);
        analysis::PairAnalyzer analyzer(transform, modal::IndexFloors{});
        analysis::PhaseSummary summary(analyzer.transform().mode_names());
        record::RecordingRow row;
        analysis::PairModes modes;
        SweepPoint p;
        p.delay_s = delay;
        p.jitter_s = jitter;
        p.loss_rate = loss;
        double sq_x = 0, sq_f = 0;
        long samples = 0;
        std::uint64_t k = 0;
        for (; k < cycles; ++k) {
          s.Step();
          const auto& m = s.master_state();
          const auto& sl = s.slave_state();
          const AxisVector ex = m.position_m - sl.position_m;
          const AxisVector ef = m.force_N + sl.force_N;
          sq_x += ex.squaredNorm();
          sq_f += ef.squaredNorm();
          samples += ex.size();
          const double max_ex = ex.cwiseAbs().maxCoeff();
          if (!std::isfinite(max_ex) || max_ex > 0.01 || m.position_m.cwiseAbs().maxCoeff() > 0.1) {
            p.stable = false;
            break;
          }
          p.max_position_error_m = std::max(p.max_position_error_m, max_ex);
          for (const control::BilateralCycle* c : {&s.master_cycle(), &s.slave_cycle()}) {
            if (c->delay_compensation() != control::DelayCompensation::kTdpa) continue;
            p.tdpa_min_margin_J =
                std::min(p.tdpa_min_margin_J, c->passivity().margin_J().minCoeff());
          }
          if (k % static_cast<std::uint64_t>(analysis_stride) != 0) continue;
          row.t_s = s.sample_time_s();
          row.master_position_m = m.position_m;
          row.slave_position_m = sl.position_m;
          row.master_force_N = m.force_N;
          row.slave_force_N = sl.force_N;
          analyzer.Analyze(row, modes);
          summary.Add(row, scenario.phases[s.phase_index()].label, modes);
        }
        if (s.stats().non_finite_cycles > 0 || s.stats().safe_entries > 0) p.stable = false;
        for (const control::BilateralCycle* c : {&s.master_cycle(), &s.slave_cycle()}) {
          p.tdpa_dissipated_J += c->passivity().dissipated_J();
        }
        const double n = samples ? static_cast<double>(samples) : 1.0;
        p.rms_position_error_m = std::sqrt(sq_x / n);
        p.rms_force_sum_N = std::sqrt(sq_f / n);
        p.mean_thd_x_slave = modal::kUndefined;
        p.thd_x_free_slave = modal::kUndefined;
        const auto name = [](int mode) { return mode < 0 ? std::string() : modal::ModeName(mode); };
        const bool whole = k == cycles;
        for (const analysis::PhaseStats& ph : summary.ByLabel()) {
          if (ph.label == "grasp") {
            p.mean_thd_x_slave = ph.slave.mean_thd_x;
            p.a0_leads_grasp =
                whole && name(ph.slave.top_x[0]) == "a0" && name(ph.master.top_x[0]) == "a0";
          } else if (ph.label == "free") {
            p.thd_x_free_slave = ph.slave.mean_thd_x;
          } else if (ph.label == "horizontal") {
            p.a1_in_horizontal =
                whole && name(ph.slave.top_x[1]) == "a1" && name(ph.master.top_x[1]) == "a1";
          } else if (ph.label == "vertical") {
            p.b1_in_vertical =
                whole && name(ph.slave.top_x[1]) == "b1" && name(ph.master.top_x[1]) == "b1";
          }
        }
        p.grasp_thd_over_free = whole && std::isfinite(p.mean_thd_x_slave) &&
                                std::isfinite(p.thd_x_free_slave) &&
                                p.mean_thd_x_slave > 2.0 * p.thd_x_free_slave;
        out.push_back(p);
      }
    }
  }
  return out;
}

std::string SweepCsv(const std::vector<SweepPoint>& points) {
  std::string csv =
      "delay_ms,jitter_ms,loss_rate,rms_position_error_um,rms_force_sum_N,max_position_error_um,"
      "mean_thd_x_slave,stable,thd_x_free_slave,grasp_thd_over_free,a0_leads_grasp,"
      "a1_in_horizontal,b1_in_vertical,findings_hold,tdpa_dissipated_J,tdpa_min_margin_J\n";
  char line[512];
  for (const SweepPoint& p : points) {
    std::snprintf(line, sizeof(line),
                  "%.3f,%.3f,%.3f,%.4f,%.5f,%.4f,%.5f,%d,%.5f,%d,%d,%d,%d,%d,%.6g,%.6g\n",
                  p.delay_s * 1e3, p.jitter_s * 1e3, p.loss_rate, p.rms_position_error_m * 1e6,
                  p.rms_force_sum_N, p.max_position_error_m * 1e6, p.mean_thd_x_slave,
                  p.stable ? 1 : 0, p.thd_x_free_slave, p.grasp_thd_over_free ? 1 : 0,
                  p.a0_leads_grasp ? 1 : 0, p.a1_in_horizontal ? 1 : 0, p.b1_in_vertical ? 1 : 0,
                  p.findings_hold() ? 1 : 0, p.tdpa_dissipated_J, p.tdpa_min_margin_J);
    csv += line;
  }
  return csv;
}

}  // namespace hapnet::sim
