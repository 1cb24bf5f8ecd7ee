#include "hapnet/analysis/summary.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "hapnet/analysis/offline.hpp"

namespace hapnet::analysis {
namespace {

void AddSide(const modal::SideModes& m, auto& acc) {
  if (std::isfinite(m.thd_position)) {
    acc.thd_x += m.thd_position;
    ++acc.n_thd_x;
  }
  if (std::isfinite(m.thd_force)) {
    acc.thd_f += m.thd_force;
    ++acc.n_thd_f;
  }
  if (m.content_position.allFinite()) {
    for (int i = 0; i < m.content_position.size(); ++i) acc.cr_x[i] += m.content_position(i);
    ++acc.n_cr_x;
  }
  if (m.content_force.allFinite()) {
    for (int i = 0; i < m.content_force.size(); ++i) acc.cr_f[i] += m.content_force(i);
    ++acc.n_cr_f;
  }
}

std::array<int, 2> TopTwo(const std::vector<double>& v) {
  std::array<int, 2> top{-1, -1};
  if (v.empty() || !std::isfinite(v[0])) return top;
  std::vector<int> idx(v.size());
  for (std::size_t i = 0; i < v.size(); ++i) idx[i] = static_cast<int>(i);
  std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) { return v[a] > v[b]; });
  top[0] = idx[0];
  if (idx.size() > 1) top[1] = idx[1];
  return top;
}

std::string Fmt(const char* format, double v) {
  if (!std::isfinite(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

}  // namespace

bool AddModeErrors(const PairModes& pm, std::vector<double>& sq_x,
                   std::vector<double>& sq_f) noexcept {
  const modal::SideModes &m = pm.master, &s = pm.slave;
  const auto n = static_cast<Eigen::Index>(sq_x.size());
  for (const AxisVector* v :
       {&m.position_modes_m, &s.position_modes_m, &m.force_modes_N, &s.force_modes_N}) {
    if (v->size() != n || !v->allFinite()) return false;
  }
  if (static_cast<Eigen::Index>(sq_f.size()) != n) return false;
  for (Eigen::Index j = 0; j < n; ++j) {
    const double ex = m.position_modes_m(j) - s.position_modes_m(j);
    const double ef = m.force_modes_N(j) + s.force_modes_N(j);
    sq_x[static_cast<std::size_t>(j)] += ex * ex;
    sq_f[static_cast<std::size_t>(j)] += ef * ef;
  }
  return true;
}

PhaseSummary::PhaseSummary(std::vector<std::string> mode_names)
    : mode_names_(std::move(mode_names)), direction_(mode_names_) {}

void PhaseSummary::Add(const record::RecordingRow& row, const std::string& label,
                       const PairModes& modes) {
  direction_.Add(row.t_s, label, modes);
  if (segments_.empty() || segments_.back().label != label) {
    Accum a;
    a.label = label;
    a.t_begin = row.t_s;
    for (auto& s : a.side) {
      s.cr_x.assign(mode_names_.size(), 0.0);
      s.cr_f.assign(mode_names_.size(), 0.0);
    }
    a.sq_mode_x.assign(mode_names_.size(), 0.0);
    a.sq_mode_f.assign(mode_names_.size(), 0.0);
    segments_.push_back(std::move(a));
  }
  Accum& a = segments_.back();
  a.t_end = row.t_s;
  ++a.rows;
  AddSide(modes.master, a.side[0]);
  AddSide(modes.slave, a.side[1]);
  if (AddModeErrors(modes, a.sq_mode_x, a.sq_mode_f)) ++a.mode_rows;
  for (int n = 0; n < row.master_position_m.size(); ++n) {
    const double ex = row.master_position_m(n) - row.slave_position_m(n);
    const double ef = row.master_force_N(n) + row.slave_force_N(n);
    a.sq_x += ex * ex;
    a.sq_f += ef * ef;
    a.max_x = std::max(a.max_x, std::abs(ex));
    ++a.samples;
  }
}

void PhaseSummary::Merge(Accum& into, const Accum& from) {
  into.t_end = from.t_end;
  into.rows += from.rows;
  into.sq_x += from.sq_x;
  into.sq_f += from.sq_f;
  into.max_x = std::max(into.max_x, from.max_x);
  into.samples += from.samples;
  into.mode_rows += from.mode_rows;
  for (std::size_t j = 0; j < into.sq_mode_x.size(); ++j) {
    into.sq_mode_x[j] += from.sq_mode_x[j];
    into.sq_mode_f[j] += from.sq_mode_f[j];
  }
  for (int s = 0; s < 2; ++s) {
    SideAccum& d = into.side[s];
    const SideAccum& f = from.side[s];
    d.thd_x += f.thd_x;
    d.thd_f += f.thd_f;
    d.n_thd_x += f.n_thd_x;
    d.n_thd_f += f.n_thd_f;
    d.n_cr_x += f.n_cr_x;
    d.n_cr_f += f.n_cr_f;
    for (std::size_t i = 0; i < d.cr_x.size(); ++i) {
      d.cr_x[i] += f.cr_x[i];
      d.cr_f[i] += f.cr_f[i];
    }
  }
}

PhaseStats PhaseSummary::Finish(const Accum& a, int segment) const {
  PhaseStats p;
  p.label = a.label;
  p.segment = segment;
  p.t_begin_s = a.t_begin;
  p.t_end_s = a.t_end;
  p.rows = a.rows;
  for (int s = 0; s < 2; ++s) {
    const SideAccum& acc = a.side[s];
    SideStats& out = s == 0 ? p.master : p.slave;
    out.mean_thd_x = acc.n_thd_x ? acc.thd_x / static_cast<double>(acc.n_thd_x) : modal::kUndefined;
    out.mean_thd_f = acc.n_thd_f ? acc.thd_f / static_cast<double>(acc.n_thd_f) : modal::kUndefined;
    out.defined_thd_f = a.rows ? static_cast<double>(acc.n_thd_f) / static_cast<double>(a.rows) : 0;
    out.mean_cr_x.resize(acc.cr_x.size());
    out.mean_cr_f.resize(acc.cr_f.size());
    for (std::size_t i = 0; i < acc.cr_x.size(); ++i) {
      out.mean_cr_x[i] =
          acc.n_cr_x ? acc.cr_x[i] / static_cast<double>(acc.n_cr_x) : modal::kUndefined;
      out.mean_cr_f[i] =
          acc.n_cr_f ? acc.cr_f[i] / static_cast<double>(acc.n_cr_f) : modal::kUndefined;
    }
    out.top_x = TopTwo(out.mean_cr_x);
    out.top_f = TopTwo(out.mean_cr_f);
  }
  const double samples = a.samples ? static_cast<double>(a.samples) : 1.0;
  p.rms_position_error_m = std::sqrt(a.sq_x / samples);
  p.rms_force_sum_N = std::sqrt(a.sq_f / samples);
  p.max_position_error_m = a.max_x;
  const double mode_rows = a.mode_rows ? static_cast<double>(a.mode_rows) : modal::kUndefined;
  for (std::size_t j = 0; j < a.sq_mode_x.size(); ++j) {
    p.rms_mode_position_error_m.push_back(std::sqrt(a.sq_mode_x[j] / mode_rows));
    p.rms_mode_force_sum_N.push_back(std::sqrt(a.sq_mode_f[j] / mode_rows));
  }
  return p;
}

std::vector<PhaseStats> PhaseSummary::Segments() const {
  std::vector<PhaseStats> out;
  for (std::size_t i = 0; i < segments_.size(); ++i) {
    out.push_back(Finish(segments_[i], static_cast<int>(i) + 1));
  }
  return out;
}

std::vector<PhaseStats> PhaseSummary::ByLabel() const {
  std::vector<Accum> merged;
  for (const Accum& a : segments_) {
    auto it = std::find_if(merged.begin(), merged.end(),
                           [&](const Accum& m) { return m.label == a.label; });
    if (it == merged.end()) {
      merged.push_back(a);
    } else {
      Merge(*it, a);
    }
  }
  std::vector<PhaseStats> out;
  for (std::size_t i = 0; i < merged.size(); ++i) {
    out.push_back(Finish(merged[i], static_cast<int>(i) + 1));
  }
  return out;
}

std::string PhaseSummary::Markdown() const {
  auto top = [&](const std::array<int, 2>& t, const std::vector<double>& cr) {
    if (t[0] < 0) return std::string("nan");
    std::string s = mode_names_[t[0]] + " " + Fmt("%.2f", cr[t[0]]);
    if (t[1] >= 0) s += ", " + mode_names_[t[1]] + " " + Fmt("%.2f", cr[t[1]]);
    return s;
  };
  std::ostringstream md;
  md << "| # | phase | t [s] | THD x m | THD x s | THD f m | THD f s | top CR x m | top CR x s "
        "| top CR f m | top CR f s | RMS x_m-x_s [um] | RMS f_m+f_s [N] |\n";
  md << "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const PhaseStats& p : Segments()) {
    md << "| " << p.segment << " | " << (p.label.empty() ? "-" : p.label) << " | "
       << Fmt("%.2f", p.t_begin_s) << "-" << Fmt("%.2f", p.t_end_s) << " | "
       << Fmt("%.4f", p.master.mean_thd_x) << " | " << Fmt("%.4f", p.slave.mean_thd_x) << " | "
       << Fmt("%.3f", p.master.mean_thd_f) << " | " << Fmt("%.3f", p.slave.mean_thd_f) << " | "
       << top(p.master.top_x, p.master.mean_cr_x) << " | " << top(p.slave.top_x, p.slave.mean_cr_x)
       << " | " << top(p.master.top_f, p.master.mean_cr_f) << " | "
       << top(p.slave.top_f, p.slave.mean_cr_f) << " | "
       << Fmt("%.2f", p.rms_position_error_m * 1e6) << " | " << Fmt("%.4f", p.rms_force_sum_N)
       << " |\n";
  }
  md << "\nTHD: eq. (17), mean over the samples where it is defined; an index is undefined "
        "(nan) while its modes' norm is below the floor (--floor-x-m, --floor-f-n). Content "
        "rates: |R_j| / sum |R_i|, the two modes with the highest mean. m = master, s = slave.\n";
  const auto labels = ByLabel();
  if (!mode_names_.empty() && !labels.empty()) {
    // Per mode: what a per-mode setting (control.modal_space) changes.
    md << "\n| phase |";
    for (const auto& name : mode_names_) md << " " << name << " |";
    md << "\n|---|";
    for (std::size_t j = 0; j < mode_names_.size(); ++j) md << "---|";
    md << "\n";
    for (const auto& p : labels) {
      md << "| " << (p.label.empty() ? "-" : p.label) << " |";
      for (std::size_t j = 0; j < mode_names_.size(); ++j) {
        md << " " << Fmt("%.2f", p.rms_mode_position_error_m[j] * 1e6) << " / "
           << Fmt("%.3f", p.rms_mode_force_sum_N[j]) << " |";
      }
      md << "\n";
    }
    md << "\nPer-mode tracking, each label's segments merged: RMS X_m - X_s [um] / RMS F_m + F_s "
          "[N], with X = T_N x and F = T_N f (eq. (9)-(10)) on both sides.\n";
  }
  // The manipulation's modes against the pure grasp: how much of the slave's force goes into
  // moving the object (a1 horizontally, b1 vertically) rather than into holding it (a0).
  const bool manipulated = std::any_of(labels.begin(), labels.end(), [](const PhaseStats& p) {
    return p.label == "horizontal" || p.label == "vertical";
  });
  if (manipulated && mode_names_.size() >= 3) {
    md << "\n| phase | slave CR f a0 | slave CR f a1 | slave CR f b1 |\n|---|---|---|---|\n";
    for (const auto& p : labels) {
      if (p.label != "grasp" && p.label != "horizontal" && p.label != "vertical") continue;
      const auto& cr = p.slave.mean_cr_f;
      md << "| " << p.label << " | " << Fmt("%.3f", cr.size() > 0 ? cr[0] : modal::kUndefined)
         << " | " << Fmt("%.3f", cr.size() > 1 ? cr[1] : modal::kUndefined) << " | "
         << Fmt("%.3f", cr.size() > 2 ? cr[2] : modal::kUndefined) << " |\n";
    }
    md << "\nForce content rates of the slave, mean over each label's segments.\n";
  }
  const std::string waste = direction_.Markdown();
  if (!waste.empty())
    md << "\nWaste force at direction changes (slave force THD, eq. (17)):\n\n" << waste;
  const PaperFindings f = Findings();
  if (f.labelled) {
    auto verdict = [](bool ok) { return ok ? "holds" : "does NOT hold"; };
    md << "\nSection 5.2 findings (Shimono, Hatta and Motoi 2013): "
       << (f.hold() ? "all hold" : "NOT all hold")
       << "\n\n- slave position THD in the grasp more than twice that in free motion ("
       << Fmt("%.4f", f.thd_x_grasp_slave) << " against " << Fmt("%.4f", f.thd_x_free_slave)
       << "): " << verdict(f.grasp_thd_over_free)
       << "\n- a0 first in the grasp (position, master and slave): " << verdict(f.a0_leads_grasp)
       << "\n- a1 second in horizontal manipulation: " << verdict(f.a1_in_horizontal)
       << "\n- b1 second in vertical manipulation: " << verdict(f.b1_in_vertical) << "\n";
  }
  return md.str();
}

PaperFindings PhaseSummary::Findings() const {
  PaperFindings f;
  const auto name = [this](int mode) {
    return mode < 0 || mode >= static_cast<int>(mode_names_.size()) ? std::string()
                                                                    : mode_names_[mode];
  };
  int seen = 0;
  for (const PhaseStats& ph : ByLabel()) {
    if (ph.label == "grasp") {
      ++seen;
      f.thd_x_grasp_slave = ph.slave.mean_thd_x;
      f.a0_leads_grasp = name(ph.slave.top_x[0]) == "a0" && name(ph.master.top_x[0]) == "a0";
    } else if (ph.label == "free") {
      ++seen;
      f.thd_x_free_slave = ph.slave.mean_thd_x;
    } else if (ph.label == "horizontal") {
      ++seen;
      f.a1_in_horizontal = name(ph.slave.top_x[1]) == "a1" && name(ph.master.top_x[1]) == "a1";
    } else if (ph.label == "vertical") {
      ++seen;
      f.b1_in_vertical = name(ph.slave.top_x[1]) == "b1" && name(ph.master.top_x[1]) == "b1";
    }
  }
  f.labelled = seen == 4;
  f.grasp_thd_over_free = std::isfinite(f.thd_x_grasp_slave) && std::isfinite(f.thd_x_free_slave) &&
                          f.thd_x_grasp_slave > 2.0 * f.thd_x_free_slave;
  return f;
}

}  // namespace hapnet::analysis
