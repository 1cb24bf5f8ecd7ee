#include "hapnet/sim/sweep.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "hapnet/analysis/offline.hpp"
#include "hapnet/analysis/summary.hpp"
#include "hapnet/modal/indices.hpp"
#include "hapnet/sim/lockstep.hpp"

namespace hapnet::sim {

DelayedTransparency::DelayedTransparency(int delay_cycles, double period_s, int labels,
                                         std::uint64_t max_cycles, double window_s)
    : delay_(std::max(delay_cycles, 0)),
      window_cycles_(std::max(1, static_cast<int>(std::lround(window_s / period_s)))),
      master_x_(static_cast<std::size_t>(delay_) + 1),
      slave_f_(static_cast<std::size_t>(delay_) + 1),
      per_label_(static_cast<std::size_t>(std::max(labels, 1))),
      per_label_undelayed_(per_label_.size()),
      per_label_size_(per_label_.size(), 0) {
  for (auto& v : per_label_) v.resize(static_cast<std::size_t>(max_cycles));
  for (auto& v : per_label_undelayed_) v.resize(static_cast<std::size_t>(max_cycles));
}

void DelayedTransparency::Add(const AxisVector& master_position_m,
                              const AxisVector& slave_position_m, const AxisVector& master_force_N,
                              const AxisVector& slave_force_N, int label) noexcept {
  const std::size_t ring = master_x_.size();
  const std::size_t now = static_cast<std::size_t>(k_ % ring);
  master_x_[now] = master_position_m;
  slave_f_[now] = slave_force_N;
  ++k_;
  if (k_ <= static_cast<std::uint64_t>(delay_)) return;
  // The oldest entry of the ring is T cycles old.
  const std::size_t then = static_cast<std::size_t>(k_ % ring);
  last_max_ = (master_x_[then] - slave_position_m).cwiseAbs().maxCoeff();
  const double ex = (master_x_[then] - slave_position_m).squaredNorm();
  const double ef = (master_force_N + slave_f_[then]).squaredNorm();
  sq_x_ += ex;
  sq_f_ += ef;
  n_ += static_cast<std::uint64_t>(slave_position_m.size());
  const std::size_t l =
      static_cast<std::size_t>(std::clamp(label, 0, static_cast<int>(per_label_.size()) - 1));
  if (per_label_size_[l] < per_label_[l].size()) {
    const double axes = static_cast<double>(slave_position_m.size());
    per_label_undelayed_[l][per_label_size_[l]] =
        (master_position_m - slave_position_m).squaredNorm() / axes;
    per_label_[l][per_label_size_[l]++] = ex / axes;
  }
}

double DelayedTransparency::rms_tracking_m() const noexcept {
  return n_ ? std::sqrt(sq_x_ / static_cast<double>(n_)) : 0.0;
}

double DelayedTransparency::rms_force_N() const noexcept {
  return n_ ? std::sqrt(sq_f_ / static_cast<double>(n_)) : 0.0;
}

double DelayedTransparency::Ratio(
    const std::vector<std::vector<double>>& per_label) const noexcept {
  double worst = std::nan("");
  const auto w = static_cast<std::size_t>(window_cycles_);
  for (std::size_t l = 0; l < per_label.size(); ++l) {
    const std::size_t size = per_label_size_[l];
    if (size < 2 * w) continue;
    double first = 0.0, last = 0.0;
    for (std::size_t i = 0; i < w; ++i) {
      first += per_label[l][i];
      last += per_label[l][size - w + i];
    }
    const double ratio = first > 0.0 ? std::sqrt(last / first) : (last > 0.0 ? 1e9 : 1.0);
    if (!(worst >= ratio)) worst = ratio;
  }
  return worst;
}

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
        std::vector<std::string> labels;
        std::vector<int> label_of_phase;
        for (const Phase& ph : scenario.phases) {
          auto it = std::find(labels.begin(), labels.end(), ph.label);
          label_of_phase.push_back(static_cast<int>(it - labels.begin()));
          if (it == labels.end()) labels.push_back(ph.label);
        }
        DelayedTransparency delayed(static_cast<int>(std::lround(delay * scenario.rate_hz)),
                                    scenario.period_s(), static_cast<int>(labels.size()), cycles);
        double mediation_sum = 0.0;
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
        const std::uint64_t sent0_m2s = s.stats().master_to_slave.sent;
        const std::uint64_t sent0_s2m = s.stats().slave_to_master.sent;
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
          delayed.Add(m.position_m, sl.position_m, m.force_N, sl.force_N,
                      label_of_phase[static_cast<std::size_t>(s.phase_index())]);
          if (!std::isfinite(max_ex) || delayed.last_max_tracking_error_m() > 0.01 ||
              m.position_m.cwiseAbs().maxCoeff() > 0.1) {
            p.stable = false;
            break;
          }
          p.max_position_error_m = std::max(p.max_position_error_m, max_ex);
          mediation_sum += s.master_cycle().mediation();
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
        p.safe_entries = s.stats().safe_entries;
        const double run_s =
            static_cast<double>(std::max<std::uint64_t>(k, 1)) * scenario.period_s();
        p.sent_per_s_master_to_slave =
            static_cast<double>(s.stats().master_to_slave.sent - sent0_m2s) / run_s;
        p.sent_per_s_slave_to_master =
            static_cast<double>(s.stats().slave_to_master.sent - sent0_s2m) / run_s;
        for (const control::BilateralCycle* c : {&s.master_cycle(), &s.slave_cycle()}) {
          p.tdpa_dissipated_J += c->passivity().dissipated_J();
          p.mmt_dissipated_J += c->model_renderer().dissipated_J();
        }
        p.rms_delayed_tracking_m = delayed.rms_tracking_m();
        p.rms_delayed_force_N = delayed.rms_force_N();
        p.drift_ratio = delayed.drift_ratio();
        p.delayed_drift_ratio = delayed.delayed_drift_ratio();
        p.mean_mediation = k ? mediation_sum / static_cast<double>(k) : 0.0;
        const double n = samples ? static_cast<double>(samples) : 1.0;
        p.rms_position_error_m = std::sqrt(sq_x / n);
        p.rms_force_sum_N = std::sqrt(sq_f / n);
        const bool whole = k == cycles;
        const analysis::PaperFindings found = summary.Findings();
        p.mean_thd_x_slave = found.thd_x_grasp_slave;
        p.thd_x_free_slave = found.thd_x_free_slave;
        // The findings need the whole scenario: a run cut short holds none.
        p.a0_leads_grasp = whole && found.a0_leads_grasp;
        p.a1_in_horizontal = whole && found.a1_in_horizontal;
        p.b1_in_vertical = whole && found.b1_in_vertical;
        p.grasp_thd_over_free = whole && found.grasp_thd_over_free;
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
      "a1_in_horizontal,b1_in_vertical,findings_hold,tdpa_dissipated_J,tdpa_min_margin_J,"
      "rms_delayed_tracking_um,rms_delayed_force_N,drift_ratio,delayed_drift_ratio,mean_mediation,"
      "mmt_dissipated_J,sent_per_s_m2s,sent_per_s_s2m,safe_entries\n";
  char line[512];
  for (const SweepPoint& p : points) {
    std::snprintf(line, sizeof(line),
                  "%.3f,%.3f,%.3f,%.4f,%.5f,%.4f,%.5f,%d,%.5f,%d,%d,%d,%d,%d,%.6g,%.6g,%.4f,%.5f,"
                  "%.4f,%.4f,%.4f,%.6g,%.1f,%.1f,%llu\n",
                  p.delay_s * 1e3, p.jitter_s * 1e3, p.loss_rate, p.rms_position_error_m * 1e6,
                  p.rms_force_sum_N, p.max_position_error_m * 1e6, p.mean_thd_x_slave,
                  p.stable ? 1 : 0, p.thd_x_free_slave, p.grasp_thd_over_free ? 1 : 0,
                  p.a0_leads_grasp ? 1 : 0, p.a1_in_horizontal ? 1 : 0, p.b1_in_vertical ? 1 : 0,
                  p.findings_hold() ? 1 : 0, p.tdpa_dissipated_J, p.tdpa_min_margin_J,
                  p.rms_delayed_tracking_m * 1e6, p.rms_delayed_force_N, p.drift_ratio,
                  p.delayed_drift_ratio, p.mean_mediation, p.mmt_dissipated_J,
                  p.sent_per_s_master_to_slave, p.sent_per_s_slave_to_master,
                  static_cast<unsigned long long>(p.safe_entries));
    csv += line;
  }
  return csv;
}

}  // namespace hapnet::sim
