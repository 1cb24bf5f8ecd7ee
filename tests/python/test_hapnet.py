"""The Python bindings (import hapnet) against the C++ analyzer and against NumPy.

A recording of the paper scenario comes from hapnet-sim (1 kHz rows); hapnet-analyzer offline
writes its modes CSV and summary. The bindings must give the same numbers as that CSV (each
value printed as the CSV prints it, 10 significant digits: the same text), the same summary
text, and agree with a NumPy implementation of eq. (15)-(20) written here from the paper.

Run by CTest (python_bindings) as: /usr/bin/python3 -m pytest tests/python, with
HAPNET_BUILD=<build dir> and PYTHONPATH=<build dir>/python."""
import math
import os
import subprocess

import numpy as np
import pytest

import hapnet

BUILD = os.environ.get("HAPNET_BUILD", os.path.join(os.path.dirname(__file__), "../../build"))
SOURCE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
ANGLES = [-100.0, 25.0, 70.0, 110.0, 150.0]


@pytest.fixture(scope="session")
def run(tmp_path_factory):
    """The recording, the C++ analyzer's modes CSV and summary of the paper scenario."""
    d = tmp_path_factory.mktemp("hapnet")
    rec, modes, summ = d / "rec.csv", d / "modes.csv", d / "summary.md"
    bindir = os.path.join(BUILD, "bin")
    subprocess.run([os.path.join(bindir, "hapnet-sim"), "-s",
                    os.path.join(SOURCE, "deploy", "scenarios", "paper.yaml"), "-o", str(rec),
                    "--record-rate", "1000"], check=True, stdout=subprocess.DEVNULL)
    subprocess.run([os.path.join(bindir, "hapnet-analyzer"), "offline", "-i", str(rec), "-o",
                    str(modes), "--summary", "--summary-file", str(summ)], check=True,
                   stdout=subprocess.DEVNULL)
    return {"rec": str(rec), "modes": str(modes), "summary": str(summ)}


def cpp_modes(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
        rows = [line.rstrip("\n").split(",") for line in f]
    return header, rows


def g10(v):
    """A number as the recording and modes CSVs print it (record::AppendNumber: %.10g)."""
    return "nan" if math.isnan(v) else "%.10g" % v


def numpy_w(angles_deg):
    """T_N^-1 of eq. (15)-(16): column n (1-based) is 1, cos(|n/2| theta) for even n,
    sin(|n/2| theta) for odd n > 1."""
    th = np.radians(angles_deg)
    n = len(th)
    w = np.empty((n, n))
    for col in range(1, n + 1):
        w[:, col - 1] = (1.0 if col == 1 else
                         np.cos((col // 2) * th) if col % 2 == 0 else np.sin((col // 2) * th))
    return w


def numpy_indices(modes, floor):
    """THD of eq. (17) and content rates of eq. (18)-(20) on magnitudes, per row; NaN below
    the floor, as hapnet documents."""
    fund = np.sqrt(np.sum(modes[:, :3] ** 2, axis=1))
    thd = np.sqrt(np.sum(modes[:, 3:] ** 2, axis=1)) / np.where(fund < floor, np.nan, fund)
    s = np.sum(np.abs(modes), axis=1)
    cr = np.abs(modes) / np.where(s < floor, np.nan, s)[:, None]
    return thd, cr


def test_the_transform_is_eq_15_and_refuses_bad_layouts():
    t = hapnet.DfsTransform(ANGLES)
    assert t.mode_names == ["a0", "a1", "b1", "a2", "b2"]
    np.testing.assert_allclose(t.matrix, np.linalg.inv(numpy_w(ANGLES)), rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="actuators 1 and 2 are at the same angle"):
        hapnet.DfsTransform([10.0, 370.0, 100.0])
    with pytest.raises(ValueError):
        hapnet.DfsTransform([])
    with pytest.raises(ValueError, match=r"shape \(samples, 5\)"):
        t.modes(np.zeros((3, 4)))


def test_modes_round_trip_without_a_python_loop():
    t = hapnet.DfsTransform(ANGLES)
    x = np.random.default_rng(1).normal(size=(1000, 5))
    m = t.modes(x)
    np.testing.assert_allclose(m, x @ t.matrix.T, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(t.actuators(m), x, rtol=1e-10, atol=1e-12)


def test_the_recording_reader(run):
    rec = hapnet.read_recording(run["rec"])
    n = len(rec["t_s"])
    assert n > 20000 and rec["axes"] == 5 and rec["angles_deg"] == ANGLES
    for key in ("master_position_m", "slave_position_m", "master_force_N", "slave_force_N"):
        assert rec[key].shape == (n, 5)
    assert set(rec["phase"]) >= {"free", "grasp", "horizontal", "vertical"}
    df = hapnet.read_recording_df(run["rec"])
    assert list(df.columns[:3]) == ["t", "m_x1", "m_x2"] and len(df) == n
    assert df.attrs["angles_deg"] == "-100,25,70,110,150"


def test_a_bad_recording_names_file_and_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("# angles_deg: 0,120,240\nt,m_x1,m_x2,m_x3,s_x1,s_x2,s_x3,m_f1,m_f2,m_f3,"
                   "s_f1,s_f2,s_f3\n0,1,2,3,4,5,6,7,8,9,10,11,12\n0.1,1,2,nan,4,5,6,7,8,9,10,11,12\n")
    with pytest.raises(hapnet.RecordingError, match=r"bad.csv:4"):
        hapnet.read_recording(str(bad))


def test_analysis_equals_the_cpp_analyzer_exactly(run):
    rec = hapnet.read_recording(run["rec"])
    header, rows = cpp_modes(run["modes"])
    assert len(rows) == len(rec["t_s"])
    col = {c: i for i, c in enumerate(header)}
    names = ["a0", "a1", "b1", "a2", "b2"]
    for side, p in (("master", "m"), ("slave", "s")):
        res = hapnet.analyze(rec["angles_deg"], rec[side + "_position_m"], rec[side + "_force_N"])
        checks = [("%s_X_%s" % (p, m), res["position_modes_m"][:, k]) for k, m in
                  enumerate(names)]
        checks += [("%s_F_%s" % (p, m), res["force_modes_N"][:, k]) for k, m in enumerate(names)]
        checks += [("%s_thd_x" % p, res["thd_x"]), ("%s_thd_f" % p, res["thd_f"])]
        checks += [("%s_cr_f_%s" % (p, m), res["content_f"][:, k]) for k, m in enumerate(names)]
        checks += [("%s_cr_x_%s" % (p, m), res["content_x"][:, k]) for k, m in enumerate(names)]
        for name, values in checks:
            c = col[name]
            diff = [i for i, v in enumerate(values) if g10(v) != rows[i][c]]
            assert not diff, "%s row %d: python %s, C++ %s" % (name, diff[0], g10(values[diff[0]]),
                                                               rows[diff[0]][c])


def test_analysis_agrees_with_numpy_eq_15_to_20(run):
    rec = hapnet.read_recording(run["rec"])
    t_inv = np.linalg.inv(numpy_w(rec["angles_deg"]))
    for q, floor, mk, tk, ck in (("slave_position_m", 1e-9, "position_modes_m", "thd_x",
                                  "content_x"),
                                 ("slave_force_N", 0.05, "force_modes_N", "thd_f", "content_f")):
        modes = rec[q] @ t_inv.T
        thd, cr = numpy_indices(modes, floor)
        res = hapnet.analyze(rec["angles_deg"], rec["slave_position_m"], rec["slave_force_N"])
        np.testing.assert_allclose(res[mk], modes, rtol=1e-9, atol=1e-15)
        np.testing.assert_allclose(res[tk], thd, rtol=1e-9, atol=1e-12, equal_nan=True)
        np.testing.assert_allclose(res[ck], cr, rtol=1e-9, atol=1e-12, equal_nan=True)
        np.testing.assert_allclose(hapnet.thd(modes, floor), thd, rtol=1e-9, equal_nan=True)
        np.testing.assert_allclose(hapnet.content_rates(modes, floor), cr, rtol=1e-9,
                                   equal_nan=True)


def test_the_summary_is_the_analyzers(run):
    s = hapnet.summary(run["rec"])
    with open(run["summary"]) as f:  # the analyzer's file: a title line, then the table
        assert f.read() == "# Summary of %s\n\n%s" % (run["rec"], s["markdown"])
    grasp = [p for p in s["by_label"] if p["label"] == "grasp"][0]
    free = [p for p in s["by_label"] if p["label"] == "free"][0]
    assert grasp["slave"]["mean_thd_x"] > 2 * free["slave"]["mean_thd_x"]  # Section 5.2
    # Per mode: RMS X_m - X_s and F_m + F_s, against the modes computed here from the recording.
    assert len(grasp["rms_mode_position_error_m"]) == len(s["mode_names"])
    rec = hapnet.read_recording(run["rec"])
    t = hapnet.DfsTransform([float(a) for a in rec["metadata"]["angles_deg"].split(",")])
    rows = [k for k, label in enumerate(rec["phase"]) if label == "grasp"]
    dx = t.modes(rec["master_position_m"][rows]) - t.modes(rec["slave_position_m"][rows])
    df = t.modes(rec["master_force_N"][rows]) + t.modes(rec["slave_force_N"][rows])
    for j in range(len(s["mode_names"])):
        assert abs(grasp["rms_mode_position_error_m"][j] - (dx[:, j] ** 2).mean() ** 0.5) <= \
            1e-9 + 1e-6 * grasp["rms_mode_position_error_m"][j]
        assert abs(grasp["rms_mode_force_sum_N"][j] - (df[:, j] ** 2).mean() ** 0.5) <= \
            1e-9 + 1e-6 * grasp["rms_mode_force_sum_N"][j]


@pytest.mark.parametrize("angles", [[10.0, 370.0, 100.0, 1.0, 2.0],
                                    [0.0, 0.0001, 120.0, 240.0, 60.0]],
                         ids=["same-angle", "ill-conditioned"])
def test_bad_layouts_are_refused_with_the_cpp_analyzers_message(run, angles):
    """The bindings refuse a layout with the very text the C++ analyzer prints for it."""
    with pytest.raises(ValueError) as py:
        hapnet.DfsTransform(angles)
    cli = subprocess.run([os.path.join(BUILD, "bin", "hapnet-analyzer"), "offline", "-i",
                          run["rec"], "-o", os.devnull, "--angles-deg",
                          ",".join("%g" % a for a in angles)],
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert cli.returncode != 0
    assert str(py.value) in cli.stdout, (str(py.value), cli.stdout)


def test_the_fig7_example_in_docs_draws_fig7(run, tmp_path):
    """docs/fig7_example.py, the ten-line example of docs/library.md, on the paper recording."""
    png = tmp_path / "fig7.png"
    subprocess.run(["/usr/bin/python3", os.path.join(SOURCE, "docs", "fig7_example.py"), run["rec"],
                    str(png)], check=True, env=dict(os.environ, MPLBACKEND="Agg"))
    with open(png, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    assert png.stat().st_size > 20000
