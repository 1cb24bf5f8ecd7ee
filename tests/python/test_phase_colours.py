"""The dashboard shades its charts by phase in the colours of the offline figures: the tables in
common/dashboard/web/app.js and analyzer/plot_modes.py must agree, alpha included."""

import ast
import os
import re

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")


def python_tables():
    tree = ast.parse(open(os.path.join(ROOT, "analyzer", "plot_modes.py")).read())
    found = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name):
            if node.targets[0].id in ("PHASE_COLOURS", "EXTRA_PHASE_COLOURS"):
                found[node.targets[0].id] = ast.literal_eval(node.value)
    src = open(os.path.join(ROOT, "analyzer", "plot_modes.py")).read()
    found["alpha"] = float(re.search(r"axvspan\(.*alpha=([0-9.]+)", src).group(1))
    return found


def js_tables():
    src = open(os.path.join(ROOT, "common", "dashboard", "web", "app.js")).read()
    main = re.search(r"const PHASE_COLOURS = \{(.*?)\};", src, re.S).group(1)
    extra = re.search(r"const EXTRA_PHASE_COLOURS = \[(.*?)\];", src, re.S).group(1)
    return {"PHASE_COLOURS": dict(re.findall(r"(\w+): \"(#[0-9a-f]{6})\"", main)),
            "EXTRA_PHASE_COLOURS": re.findall(r"\"(#[0-9a-f]{6})\"", extra),
            "alpha": float(re.search(r"const PHASE_ALPHA = ([0-9.]+);", src).group(1))}


def test_dashboard_and_figures_shade_phases_alike():
    py, js = python_tables(), js_tables()
    assert js["PHASE_COLOURS"] == py["PHASE_COLOURS"]
    assert js["EXTRA_PHASE_COLOURS"] == py["EXTRA_PHASE_COLOURS"]
    assert js["alpha"] == py["alpha"]
    assert set(py["PHASE_COLOURS"]) >= {"free", "grasp", "horizontal", "vertical", "release"}
