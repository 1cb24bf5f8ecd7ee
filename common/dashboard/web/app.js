// hapnet live dashboard: frames arrive by Server-Sent Events (/events), about update_hz a
// second; the plots redraw at most 10 times a second from a rolling window. Read-only.
"use strict";
(function () {
  const WINDOW_S = 20;          // seconds shown
  const REDRAW_MS = 100;        // plot refresh period
  const token = new URLSearchParams(location.search).get("token");
  const q = (path) => token ? path + (path.includes("?") ? "&" : "?") + "token=" +
                              encodeURIComponent(token) : path;
  const $ = (id) => document.getElementById(id);
  // The offline figures' phase colours (analyzer/plot_modes.py, PHASE_COLOURS and
  // EXTRA_PHASE_COLOURS), with their alpha; tests/python/test_phase_colours.py keeps them equal.
  const PHASE_ALPHA = 0.55;
  const PHASE_COLOURS = { free: "#d9d9d9", grasp: "#b8e3b0", horizontal: "#b3cde8",
                          vertical: "#f9cf9c", release: "#dcc6e8" };
  const EXTRA_PHASE_COLOURS = ["#f7f3a1", "#f4b6c2", "#b2e2e2", "#e6d3b3", "#c7e9c0", "#fdd0a2"];
  const extraPhase = {};
  const phaseColour = (label) => {
    if (label === "coupling" || !label) return "rgba(0,0,0,0.04)";
    let hex = PHASE_COLOURS[label.toLowerCase()];
    if (!hex) {
      if (!(label in extraPhase)) {
        extraPhase[label] = EXTRA_PHASE_COLOURS[Object.keys(extraPhase).length %
                                                EXTRA_PHASE_COLOURS.length];
      }
      hex = extraPhase[label];
    }
    const v = parseInt(hex.slice(1), 16);
    return "rgba(" + (v >> 16) + "," + ((v >> 8) & 255) + "," + (v & 255) + "," + PHASE_ALPHA + ")";
  };
  const AXIS_COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
                        "#e377c2", "#7f7f7f", "#bcbd22", "#17becf", "#393b79", "#637939",
                        "#8c6d31", "#843c39", "#7b4173", "#3182bd"];
  const state = { layout: null, frames: 0, frozen: false, times: [], phases: [], charts: {},
                  lastFrame: null, seenEvents: new Set(), dirty: false };
  window.hapnet = state;  // for tests and the curious

  // Shades the background of every chart by the scenario phase of each point's time.
  const phasePlugin = {
    id: "phases",
    beforeDatasetsDraw(chart) {
      const { ctx, chartArea, scales } = chart;
      const t = state.times, p = state.phases;
      if (!t.length || !scales.x) return;
      ctx.save();
      let start = 0;
      for (let i = 1; i <= t.length; ++i) {
        if (i === t.length || p[i] !== p[start]) {
          const x0 = Math.max(scales.x.getPixelForValue(t[start]), chartArea.left);
          const x1 = Math.min(scales.x.getPixelForValue(t[Math.min(i, t.length - 1)]),
                              chartArea.right);
          ctx.fillStyle = phaseColour(p[start]);
          if (x1 > x0) ctx.fillRect(x0, chartArea.top, x1 - x0, chartArea.bottom - chartArea.top);
          start = i;
        }
      }
      ctx.restore();
    },
  };

  function lineChart(id, datasets, yTitle, yRange) {
    return new Chart($(id), {
      type: "line",
      data: { datasets },
      plugins: [phasePlugin],
      options: {
        animation: false, parsing: false, normalized: true, responsive: true,
        maintainAspectRatio: false, spanGaps: false,
        elements: { point: { radius: 0 }, line: { borderWidth: 1.2 } },
        scales: { x: { type: "linear", title: { display: true, text: "t [s]" } },
                  y: Object.assign({ title: { display: true, text: yTitle } }, yRange || {}) },
        plugins: { legend: { labels: { boxWidth: 10, font: { size: 10 } } }, decimation: {
          enabled: false } },
      },
    });
  }

  function series(label, colour, dashed) {
    return { label, data: [], borderColor: colour, backgroundColor: colour,
             borderDash: dashed ? [4, 3] : [] };
  }

  function setUp(layout) {
    state.layout = layout;
    const n = layout.axes, modes = layout.mode_names;
    $("modes-list").textContent = "N = " + n + ": modes " + modes.join(", ");
    const perAxis = (prefix) => {
      const d = [];
      for (let k = 0; k < n; ++k) d.push(series(prefix + (k + 1) + " m", AXIS_COLOURS[k], false));
      for (let k = 0; k < n; ++k) d.push(series(prefix + (k + 1) + " s", AXIS_COLOURS[k], true));
      return d;
    };
    const perMode = () => {
      const d = [];
      modes.forEach((m, k) => d.push(series(m + " s", AXIS_COLOURS[k], false)));
      modes.forEach((m, k) => d.push(series(m + " m", AXIS_COLOURS[k], true)));
      return d;
    };
    state.charts.positions = lineChart("positions", perAxis("x"), "mm");
    state.charts.forces = lineChart("forces", perAxis("f"), "N");
    state.charts.positionModes = lineChart("position-modes", perMode(), "mm");
    state.charts.forceModes = lineChart("force-modes", perMode(), "N");
    state.charts.thd = lineChart("thd", [series("THD x slave", "#1f77b4", false),
                                         series("THD f slave", "#d62728", false),
                                         series("THD x master", "#1f77b4", true),
                                         series("THD f master", "#d62728", true)], "THD");
    state.charts.contentX = lineChart("content-x", modes.map((m, k) =>
      series(m, AXIS_COLOURS[k], false)), "content rate", { min: 0, max: 1 });
    state.charts.content = lineChart("content", modes.map((m, k) =>
      series(m, AXIS_COLOURS[k], false)), "content rate", { min: 0, max: 1 });
    const table = $("tracking");
    modes.forEach((m) => {
      const row = table.insertRow();
      row.insertCell().textContent = m;
      row.insertCell().id = "track-x-" + m;
      row.insertCell().id = "track-f-" + m;
    });
    $("download").href = q("history.csv?seconds=" + layout.history_s);
    $("download").textContent = "Download the last " + layout.history_s + " s (CSV)";
  }

  const fmt = (v, d) => (v === null || v === undefined || !isFinite(v)) ? "-" : v.toFixed(d);
  const sig = (v) => (v === null || v === undefined || !isFinite(v)) ? "-" : v.toPrecision(5);

  function push(ds, t, v) {
    ds.data.push({ x: t, y: v === null ? NaN : v });
  }

  function onFrame(f) {
    state.frames += 1;
    $("frames").textContent = state.frames;
    state.lastFrame = f;
    showNodes(f);
    showEvents(f.events || []);
    if (f.t_s === undefined || state.frozen) return;
    const n = state.layout.axes, c = state.charts, t = f.t_s;
    state.times.push(t);
    state.phases.push(f.phase);
    for (let k = 0; k < n; ++k) {
      push(c.positions.data.datasets[k], t, f.mx[k] * 1e3);
      push(c.positions.data.datasets[n + k], t, f.sx[k] * 1e3);
      push(c.forces.data.datasets[k], t, f.mf[k]);
      push(c.forces.data.datasets[n + k], t, f.sf[k]);
      push(c.positionModes.data.datasets[k], t, f.slave.x[k] * 1e3);
      push(c.positionModes.data.datasets[n + k], t, f.master.x[k] * 1e3);
      push(c.forceModes.data.datasets[k], t, f.slave.f[k]);
      push(c.forceModes.data.datasets[n + k], t, f.master.f[k]);
      push(c.contentX.data.datasets[k], t, f.slave.content_x[k]);
      push(c.content.data.datasets[k], t, f.slave.content_f[k]);
    }
    push(c.thd.data.datasets[0], t, f.slave.thd_x);
    push(c.thd.data.datasets[1], t, f.slave.thd_f);
    push(c.thd.data.datasets[2], t, f.master.thd_x);
    push(c.thd.data.datasets[3], t, f.master.thd_f);
    const from = t - WINDOW_S;
    let drop = 0;
    while (drop < state.times.length && state.times[drop] < from) ++drop;
    if (drop > 0) {
      state.times.splice(0, drop);
      state.phases.splice(0, drop);
      for (const ch of Object.values(c)) for (const ds of ch.data.datasets) ds.data.splice(0, drop);
    }
    $("time").textContent = fmt(t, 2);
    $("phase").textContent = f.phase || "-";
    $("thd-master-x").textContent = sig(f.master.thd_x);
    $("thd-master-f").textContent = sig(f.master.thd_f);
    $("thd-slave-x").textContent = sig(f.slave.thd_x);
    $("thd-slave-f").textContent = sig(f.slave.thd_f);
    $("thd-mseq").textContent = f.m_seq;
    if (f.tracking) {
      state.layout.mode_names.forEach((m, k) => {
        const x = f.tracking.rms_x_m[k];
        $("track-x-" + m).textContent = fmt(x === null ? NaN : x * 1e6, 2);
        $("track-f-" + m).textContent = fmt(f.tracking.rms_f_N[k], 3);
      });
      $("tracking-phase").textContent = f.tracking.phase || "-";
      $("tracking-rows").textContent = f.tracking.rows;
    }
    $("thd-slave-f").dataset.mseq = f.m_seq;
    state.dirty = true;
  }

  function showNodes(f) {
    (f.nodes || []).forEach((v, k) => {
      const side = k === 0 ? "master" : "slave";
      $("state-" + side).textContent = v.seen ? v.state : "not seen";
      $("reason-" + side).textContent = v.seen ? v.reason : "-";
      $("rtt-" + side).textContent = fmt(v.round_trip_us, 1);
      $("lost-" + side).textContent = v.lost;
      $("age-" + side).textContent = fmt(v.age_ms, 2);
      $("rate-" + side).textContent = fmt(v.rate_hz, 0);
    });
  }

  function showEvents(events) {
    const list = $("events");
    for (const e of events) {
      if (state.seenEvents.has(e.id)) continue;
      state.seenEvents.add(e.id);
      const li = document.createElement("li");
      li.className = e.state;
      li.dataset.side = e.side;
      li.dataset.state = e.state;
      li.dataset.reason = e.reason;
      li.textContent = "+" + e.t_s.toFixed(2) + " s  " + e.side + ": " + e.state +
                       (e.state === "safe" || e.state === "waiting" ? " (" + e.reason + ")" : "");
      list.insertBefore(li, list.firstChild);
    }
  }

  function drawLayout() {
    const f = state.lastFrame, L = state.layout;
    if (!f || !f.sf || !L) return;
    const cv = $("layout"), ctx = cv.getContext("2d"), r = 90, cx = 120, cy = 120;
    ctx.clearRect(0, 0, cv.width, cv.height);
    ctx.strokeStyle = "#bbb";
    ctx.beginPath();
    ctx.arc(cx, cy, r, 0, 2 * Math.PI);
    ctx.stroke();
    const fmax = Math.max(1, ...f.sf.map(Math.abs));
    L.angles_deg.forEach((a, k) => {
      const th = a * Math.PI / 180, x = cx + r * Math.cos(th), y = cy - r * Math.sin(th);
      const u = Math.min(1, Math.abs(f.sf[k]) / fmax);
      ctx.fillStyle = "rgb(" + Math.round(60 + 195 * u) + "," + Math.round(90 * (1 - u)) + "," +
                      Math.round(200 * (1 - u)) + ")";
      ctx.beginPath();
      ctx.arc(x, y, 14, 0, 2 * Math.PI);
      ctx.fill();
      ctx.fillStyle = "#000";
      ctx.font = "11px sans-serif";
      ctx.textAlign = "center";
      ctx.fillText((k + 1) + ": " + f.sf[k].toFixed(2) + " N", x, y + 28);
      ctx.fillText(a + "\u00b0", x, y + 4);
    });
  }

  $("freeze").addEventListener("click", () => {
    state.frozen = !state.frozen;
    $("freeze").textContent = state.frozen ? "Resume" : "Freeze";
    $("status").className = "badge " + (state.frozen ? "frozen" : "live");
    $("status").textContent = state.frozen ? "frozen" : "live";
  });

  setInterval(() => {
    if (!state.dirty) return;
    state.dirty = false;
    const t = state.times;
    for (const ch of Object.values(state.charts)) {
      ch.options.scales.x.min = t.length ? t[t.length - 1] - WINDOW_S : 0;
      ch.options.scales.x.max = t.length ? t[t.length - 1] : WINDOW_S;
      ch.update("none");
    }
    drawLayout();
  }, REDRAW_MS);

  fetch(q("layout")).then((r) => {
    if (!r.ok) throw new Error("layout: HTTP " + r.status);
    return r.json();
  }).then((layout) => {
    setUp(layout);
    const es = new EventSource(q("events"));
    es.onopen = () => { if (!state.frozen) { $("status").className = "badge live";
                                             $("status").textContent = "live"; } };
    es.onmessage = (m) => onFrame(JSON.parse(m.data));
    es.onerror = () => { $("status").className = "badge lost";
                         $("status").textContent = "disconnected"; };
  }).catch((e) => { $("status").className = "badge lost"; $("status").textContent = String(e); });
})();
