// Python bindings of hapnet's analysis (pybind11): the DFS transform for given angles, modes,
// THD and content rates of NumPy arrays of shape (samples, N) computed in C++ row by row, the
// recording reader, and the per-phase summary. The same code as the C++ analyzer, so the
// results are the same numbers. Errors keep the C++ messages (ValueError, OSError).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "hapnet/analysis/offline.hpp"
#include "hapnet/modal/dfs.hpp"
#include "hapnet/modal/indices.hpp"
#include "hapnet/record/recording_csv.hpp"

namespace py = pybind11;
using hapnet::AxisVector;
using hapnet::modal::DfsTransform;
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

namespace {

/// Checks that @p a is (samples, n) and returns the number of samples.
py::ssize_t Rows(const Array& a, int n, const char* name) {
  if (a.ndim() != 2 || a.shape(1) != n) {
    std::string got = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) got += (i ? ", " : "") + std::to_string(a.shape(i));
    throw py::value_error(std::string(name) + " must have shape (samples, " + std::to_string(n) +
                          "), got " + got + ")");
  }
  return a.shape(0);
}

Array Matrix(py::ssize_t rows, int n) { return Array({rows, static_cast<py::ssize_t>(n)}); }

/// Applies @p fn(in_row, out_row) to every row: the loop stays in C++.
template <typename Fn>
Array MapRows(const Array& in, int n_in, int n_out, const char* name, Fn fn) {
  const py::ssize_t rows = Rows(in, n_in, name);
  Array out = Matrix(rows, n_out);
  const auto src = in.unchecked<2>();
  auto dst = out.mutable_unchecked<2>();
  AxisVector a(n_in), b(n_out);
  for (py::ssize_t r = 0; r < rows; ++r) {
    for (int i = 0; i < n_in; ++i) a(i) = src(r, i);
    fn(a, b);
    for (int i = 0; i < n_out; ++i) dst(r, i) = b(i);
  }
  return out;
}

Array Column(const std::vector<double>& v) {
  Array a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

DfsTransform MakeTransform(const std::vector<double>& angles_deg, double max_condition) {
  hapnet::modal::DfsOptions o;
  if (max_condition > 0) o.max_condition_number = max_condition;
  try {
    return DfsTransform::FromDegrees(angles_deg, o);
  } catch (const std::invalid_argument& e) {
    throw py::value_error(e.what());
  }
}

py::dict SideStatsDict(const hapnet::analysis::SideStats& s) {
  py::dict d;
  d["mean_thd_x"] = s.mean_thd_x;
  d["mean_thd_f"] = s.mean_thd_f;
  d["defined_thd_f"] = s.defined_thd_f;
  d["mean_cr_x"] = s.mean_cr_x;
  d["mean_cr_f"] = s.mean_cr_f;
  d["top_x"] = std::vector<int>(s.top_x.begin(), s.top_x.end());
  d["top_f"] = std::vector<int>(s.top_f.begin(), s.top_f.end());
  return d;
}

py::list StatsList(const std::vector<hapnet::analysis::PhaseStats>& stats) {
  py::list out;
  for (const auto& p : stats) {
    py::dict d;
    d["label"] = p.label;
    d["segment"] = p.segment;
    d["t_begin_s"] = p.t_begin_s;
    d["t_end_s"] = p.t_end_s;
    d["rows"] = p.rows;
    d["master"] = SideStatsDict(p.master);
    d["slave"] = SideStatsDict(p.slave);
    d["rms_position_error_m"] = p.rms_position_error_m;
    d["rms_force_sum_N"] = p.rms_force_sum_N;
    d["max_position_error_m"] = p.max_position_error_m;
    d["rms_mode_position_error_m"] = p.rms_mode_position_error_m;
    d["rms_mode_force_sum_N"] = p.rms_mode_force_sum_N;
    out.append(d);
  }
  return out;
}

}  // namespace

PYBIND11_MODULE(_hapnet, m) {
  m.doc() = "hapnet: DFS spatial modes, THD and content rates (Shimono, Hatta and Motoi, 2013)";
  py::register_exception<hapnet::record::RecordingError>(m, "RecordingError", PyExc_ValueError);

  py::class_<DfsTransform>(m, "DfsTransform",
                           "The DFS transform T_N of eq. (1)-(14) for N actuators at the given "
                           "angles [deg]. Refuses layouts that cannot separate the modes.")
      .def(py::init(&MakeTransform), py::arg("angles_deg"), py::arg("max_condition") = 0.0)
      .def_property_readonly("size", &DfsTransform::size)
      .def_property_readonly("mode_names", &DfsTransform::mode_names)
      .def_property_readonly("condition_number", &DfsTransform::condition_number)
      .def_property_readonly(
          "matrix",
          [](const DfsTransform& t) {
            const int n = t.size();
            Array a = Matrix(n, n);
            auto d = a.mutable_unchecked<2>();
            for (int i = 0; i < n; ++i)
              for (int j = 0; j < n; ++j) d(i, j) = t.matrix()(i, j);
            return a;
          },
          "T_N, (N, N): modes = T_N @ actuator values")
      .def(
          "modes",
          [](const DfsTransform& t, const Array& values) {
            return MapRows(values, t.size(), t.size(), "values",
                           [&t](const AxisVector& a, AxisVector& b) { t.Forward(a, b); });
          },
          py::arg("values"),
          "Modes X = T_N x of every row of values (samples, N); same units as the values.")
      .def(
          "actuators",
          [](const DfsTransform& t, const Array& modes) {
            return MapRows(modes, t.size(), t.size(), "modes",
                           [&t](const AxisVector& a, AxisVector& b) { t.Inverse(a, b); });
          },
          py::arg("modes"), "Actuator values x = T_N^-1 X of every row of modes (samples, N).");

  m.def(
      "thd",
      [](const Array& modes, double floor) {
        const py::ssize_t rows = modes.ndim() == 2 ? modes.shape(0) : -1;
        if (rows < 0) throw py::value_error("modes must have shape (samples, N)");
        const int n = static_cast<int>(modes.shape(1));
        Array out(rows);
        const auto src = modes.unchecked<2>();
        auto dst = out.mutable_unchecked<1>();
        AxisVector a(n);
        for (py::ssize_t r = 0; r < rows; ++r) {
          for (int i = 0; i < n; ++i) a(i) = src(r, i);
          dst(r) = hapnet::modal::TotalHarmonicDistortion(a, floor);
        }
        return out;
      },
      py::arg("modes"), py::arg("floor"),
      "THD of eq. (17) of every row of modes (samples, N) in DFS order; NaN below floor.");
  m.def(
      "content_rates",
      [](const Array& modes, double floor) {
        if (modes.ndim() != 2) throw py::value_error("modes must have shape (samples, N)");
        const int n = static_cast<int>(modes.shape(1));
        return MapRows(modes, n, n, "modes", [floor](const AxisVector& a, AxisVector& b) {
          hapnet::modal::ContentRates(a, floor, b);
        });
      },
      py::arg("modes"), py::arg("floor"),
      "Content rates of eq. (18)-(20), on magnitudes, of every row (fractions); NaN below floor.");
  m.def(
      "analyze",
      [](const std::vector<double>& angles_deg, const Array& x_m, const Array& f_N,
         double floor_x_m, double floor_f_N) {
        hapnet::modal::ModalAnalyzer an(MakeTransform(angles_deg, 0.0),
                                        hapnet::modal::IndexFloors{floor_x_m, floor_f_N});
        const int n = static_cast<int>(angles_deg.size());
        const py::ssize_t rows = Rows(x_m, n, "x_m");
        if (Rows(f_N, n, "f_N") != rows) throw py::value_error("x_m and f_N differ in samples");
        Array px = Matrix(rows, n), pf = Matrix(rows, n), cx = Matrix(rows, n),
              cf = Matrix(rows, n), tx(rows), tf(rows);
        const auto xs = x_m.unchecked<2>();
        const auto fs = f_N.unchecked<2>();
        auto dpx = px.mutable_unchecked<2>(), dpf = pf.mutable_unchecked<2>(),
             dcx = cx.mutable_unchecked<2>(), dcf = cf.mutable_unchecked<2>();
        auto dtx = tx.mutable_unchecked<1>(), dtf = tf.mutable_unchecked<1>();
        AxisVector x(n), f(n);
        hapnet::modal::SideModes s;
        for (py::ssize_t r = 0; r < rows; ++r) {
          for (int i = 0; i < n; ++i) {
            x(i) = xs(r, i);
            f(i) = fs(r, i);
          }
          an.Analyze(x, f, s);
          for (int i = 0; i < n; ++i) {
            dpx(r, i) = s.position_modes_m(i);
            dpf(r, i) = s.force_modes_N(i);
            dcx(r, i) = s.content_position(i);
            dcf(r, i) = s.content_force(i);
          }
          dtx(r) = s.thd_position;
          dtf(r) = s.thd_force;
        }
        py::dict d;
        d["position_modes_m"] = px;
        d["force_modes_N"] = pf;
        d["thd_x"] = tx;
        d["thd_f"] = tf;
        d["content_x"] = cx;
        d["content_f"] = cf;
        return d;
      },
      py::arg("angles_deg"), py::arg("x_m"), py::arg("f_N"),
      py::arg("floor_x_m") = hapnet::modal::IndexFloors{}.position_m,
      py::arg("floor_f_N") = hapnet::modal::IndexFloors{}.force_N,
      "Everything the analyzer computes for one side: modes, THD and content rates of positions "
      "x_m [m] and forces f_N [N], each (samples, N), with the analyzer's floors.");
  m.def(
      "read_recording",
      [](const std::string& path) {
        hapnet::record::RecordingReader reader(path);
        const int n = reader.axes();
        std::vector<double> t;
        std::vector<int> phase;
        std::vector<std::vector<double>> cols(4);
        hapnet::record::RecordingRow row;
        while (reader.Next(row)) {
          t.push_back(row.t_s);
          phase.push_back(row.phase);
          const AxisVector* v[4] = {&row.master_position_m, &row.slave_position_m,
                                    &row.master_force_N, &row.slave_force_N};
          for (int q = 0; q < 4; ++q)
            for (int i = 0; i < n; ++i) cols[q].push_back((*v[q])(i));
        }
        py::dict d;
        py::dict meta;
        for (const auto& [k, v] : reader.metadata()) meta[py::str(k)] = v;
        d["metadata"] = meta;
        d["axes"] = n;
        d["t_s"] = Column(t);
        const char* names[4] = {"master_position_m", "slave_position_m", "master_force_N",
                                "slave_force_N"};
        for (int q = 0; q < 4; ++q) {
          Array a = Column(cols[q]);
          d[names[q]] =
              a.reshape({static_cast<py::ssize_t>(t.size()), static_cast<py::ssize_t>(n)});
        }
        if (reader.has_phase()) {
          py::list labels;
          for (int p : phase) labels.append(p >= 0 ? reader.phase_labels()[p] : std::string());
          d["phase"] = labels;
        } else {
          d["phase"] = py::none();
        }
        return d;
      },
      py::arg("path"),
      "Reads a hapnet recording CSV: metadata, t_s (samples,), the four (samples, N) arrays "
      "[m] and [N], and phase labels (or None). Bad files raise RecordingError naming the file, "
      "line and column.");
  m.def(
      "summary",
      [](const std::string& path, std::optional<std::vector<double>> angles_deg, double floor_x_m,
         double floor_f_N) {
        hapnet::analysis::OfflineOptions o;
        o.input = path;
        o.angles_deg = angles_deg;
        o.floors = hapnet::modal::IndexFloors{floor_x_m, floor_f_N};
        hapnet::analysis::OfflineResult r = [&] {
          try {
            return hapnet::analysis::RunOffline(o);
          } catch (const std::invalid_argument& e) {
            throw py::value_error(e.what());
          }
        }();
        py::dict d;
        d["mode_names"] = r.mode_names;
        d["rows"] = r.rows;
        d["segments"] = StatsList(r.summary.Segments());
        d["by_label"] = StatsList(r.summary.ByLabel());
        d["markdown"] = r.summary.Markdown();
        return d;
      },
      py::arg("path"), py::arg("angles_deg") = py::none(),
      py::arg("floor_x_m") = hapnet::modal::IndexFloors{}.position_m,
      py::arg("floor_f_N") = hapnet::modal::IndexFloors{}.force_N,
      "The analyzer's per-phase summary of a recording (as `hapnet-analyzer offline --summary`).");
}
