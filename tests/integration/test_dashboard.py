#!/usr/bin/python3
"""The live dashboard in a real browser (Debian's chromium headless, chromium-driver and
python3-selenium). Master, slave and `hapnet-analyzer live --http 127.0.0.1:0 --http-token T`
run the paper scenario at 1 kHz on loopback; the browser opens the printed URL. Checks:

- the data routes refuse a wrong or missing token (HTTP 401), the page opened in the browser
  with a wrong token shows the refusal and gets no frame, and the analyzer refuses to bind
  other than loopback without a token (exit 2, naming the token);
- the plots update: frames arrive (>= 10 a second), the charts' series grow, the time advances;
- the slave's force THD shown equals the analyzer's own result for that very pair on the
  `modes` topic (hapnet-test-modes-echo subscribes to it beside the browser; the sample of the
  shown master sequence) within the page's 5 significant digits (relative 1e-4), and the modes
  CSV holds the same value;
- Freeze stops the plots while frames still arrive, and Resume restarts them;
- the CSV download holds the last seconds in the recording's format (same columns);
- the slave killed (SIGKILL) while the master still runs: the master's safe-state event (peer
  timeout) appears on the page within 1 s.
With --screenshot PATH the full scenario runs and the page is saved during the manipulation
(the README's image). Skipped (exit status 77) where no browser can run.
Run: /usr/bin/python3 -m pytest -s test_dashboard.py [--build BUILD] [--source SOURCE] [--keep]
[--screenshot PNG]"""
import os
import re
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request

import pytest

import itest

DOMAIN = 165
PREFIX = "itest_dashboard_%d_" % os.getpid()
TOKEN = "t0k3n-%d" % os.getpid()
RATE_HZ = 1000
EVENT_LIMIT_S = 1.0


def browser():
    """A headless Chromium driven by Selenium; the test is skipped where none can run."""
    for path in ("/usr/bin/chromium", "/usr/bin/chromedriver"):
        if not os.access(path, os.X_OK):
            pytest.skip("%s missing (apt install chromium chromium-driver)" % path)
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.options import Options
        from selenium.webdriver.chrome.service import Service
    except ImportError as e:
        pytest.skip("python3-selenium missing (%s)" % e)
    opts = Options()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--window-size=1500,1250"):
        opts.add_argument(a)
    try:
        return webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
    except Exception as e:  # noqa: BLE001 - any failure to start means: no browser here
        pytest.skip("chromium does not start here (%s)" % str(e).splitlines()[0])


def http_status(url):
    try:
        with urllib.request.urlopen(url, timeout=5) as r:
            return r.status, r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.read()


def test_dashboard_browser(options, exe, work, processes, check):
    """The live dashboard in headless Chromium: token refusals (HTTP 401, and no bind beyond
    loopback without a token), the plots update (>= 10 frames a second), the shown slave force
    THD equals the analyzer's own (relative 1e-4), Freeze/Resume, the CSV download has the
    recording's columns, and the master's safe entry after a kill -9 of the slave is on the
    page within 1 s. Skipped without a browser."""
    exe.require("master", "slave", "analyzer", "test-modes-echo")
    driver = browser()
    f = work
    print("domain", DOMAIN, "prefix", PREFIX)
    cfg = os.path.join(options.source, "deploy", "config")
    common = ["--domain", str(DOMAIN), "--topic-prefix", PREFIX]
    env = dict(os.environ)
    env.pop("CYCLONEDDS_URI", None)
    full = bool(options.screenshot)
    # The master runs well past the kill (at 11 s, or after the screenshot at 19 s).
    duration_s = 26.0 if full else 18.0
    procs = processes(env, deadline=time.monotonic() + 150)
    echo_rc = None
    try:
        print("== binding other than loopback without a token is refused")
        r = subprocess.run([exe["analyzer"], "live", "-c", os.path.join(cfg, "analyzer.yaml"),
                            "--http", "0.0.0.0:0", "--duration", "1"] + common,
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                           timeout=30)
        check(r.returncode == 2 and "access token" in r.stdout,
              "--http 0.0.0.0:0 without a token: exit 2 naming the token (%d: %s)"
              % (r.returncode, r.stdout.strip().splitlines()[-1] if r.stdout else ""))

        procs.start("analyzer", [exe["analyzer"], "live", "-c",
                                 os.path.join(cfg, "analyzer.yaml"), "--http", "127.0.0.1:0",
                                 "--http-token", TOKEN, "--recording", f("rec.csv"),
                                 "--output", f("modes.csv"), "-q"] + common)
        ok = itest.wait_for(lambda: "dashboard at" in itest.read_text(procs.log("analyzer")), 10,
                            [procs["analyzer"]])
        url = re.search(r"dashboard at (\S+)", itest.read_text(procs.log("analyzer")))
        if not (ok and url):
            check(False, "the analyzer prints the dashboard's URL")
            return
        url = url.group(1)
        base = url.split("?")[0]
        print("  dashboard:", url)
        check(TOKEN in url, "the printed URL carries the token")
        print("== tokens")
        for what, u, want in (("no token", base + "layout", 401),
                              ("a wrong token", base + "layout?token=wrong", 401),
                              ("the wrong token on the stream", base + "events?token=x", 401),
                              ("the right token", base + "layout?token=" + TOKEN, 200)):
            code, _ = http_status(u)
            check(code == want, "%s: HTTP %d (want %d)" % (what, code, want))

        # The modes topic itself, as another subscriber sees it.
        procs.start("echo", [exe["test-modes-echo"], "--duration", str(duration_s + 5), "-o",
                             f("modes_topic.csv"), "--dds-config",
                             os.path.join(options.source, "deploy", "dds",
                                          "cyclonedds-loopback.xml")] + common)
        for side in ("slave", "master"):
            with open(f(side + ".yaml"), "w") as out:
                out.write("base: %s\nrate_hz: %d\n" % (os.path.join(cfg, side + ".yaml"), RATE_HZ))
        procs.start("slave", [exe["slave"], "-c", f("slave.yaml"), "-q"] + common)
        time.sleep(0.5)
        master = procs.start("master", [exe["master"], "-c", f("master.yaml"), "-q",
                                        "--stats-file", f("master.json"), "--duration",
                                        str(duration_s)] + common)
        started = time.monotonic()
        driver.get(url)
        js = lambda expr: driver.execute_script("return " + expr)
        print("== the plots update")
        got = itest.wait_for(lambda: (js("window.hapnet.frames") or 0) > 20 and
                             js("window.hapnet.times.length") > 20, 20)
        check(got, "frames arrive and are plotted (%s frames)" % js("window.hapnet.frames"))
        f0, n0, t0 = js("window.hapnet.frames"), js("window.hapnet.times.length"), \
            float(driver.find_element("id", "time").text or 0)
        time.sleep(2.0)
        f1, n1, t1 = js("window.hapnet.frames"), js("window.hapnet.times.length"), \
            float(driver.find_element("id", "time").text or 0)
        print("  in 2 s: frames %d -> %d, plotted points %d -> %d, t %.2f -> %.2f s"
              % (f0, f1, n0, n1, t0, t1))
        check(f1 - f0 >= 20, "at least 10 frames a second (%d in 2 s)" % (f1 - f0))
        check(n1 > n0 and t1 > t0 + 1.0, "the plots advance (points %d -> %d, t %.2f -> %.2f)"
              % (n0, n1, t0, t1))
        npos = js("window.hapnet.charts.positions.data.datasets[0].data.length")
        check(npos > 50, "the position chart holds a series (%d points)" % npos)
        ncx = js("window.hapnet.charts.contentX.data.datasets[0].data.length")
        ncf = js("window.hapnet.charts.content.data.datasets[0].data.length")
        check(ncx > 50 and ncf > 50, "Fig. 7 (c) and (d), the position and force content rates, "
              "hold series (%d, %d points)" % (ncx, ncf))
        modes_text = driver.find_element("id", "modes-list").text
        check("N = 5" in modes_text and "a0, a1, b1, a2, b2" in modes_text,
              "the page says which modes exist (%s)" % modes_text)

        print("== THD shown against the analyzer's own result")
        in_grasp = itest.wait_for(lambda: driver.find_element("id", "phase").text == "grasp" and
                                  driver.find_element("id", "thd-slave-f").text != "-", 15)
        check(in_grasp, "the page reaches the first grasp with a force THD shown")
        # One read of the three: a frame may land between two separate reads.
        shown_thd, shown_seq, shown_phase = js(
            "[document.getElementById('thd-slave-f').textContent, "
            "document.getElementById('thd-slave-f').dataset.mseq, "
            "document.getElementById('phase').textContent]")
        print("  page: slave force THD %s at master sequence %s (phase %s)"
              % (shown_thd, shown_seq, shown_phase))
        tracked = js("Array.from(document.querySelectorAll('#tracking tr')).slice(1).map("
                     "r => [r.cells[0].textContent, r.cells[1].textContent, "
                     "r.cells[2].textContent])")
        print("  per-mode tracking: %s" % tracked)
        check([r[0] for r in tracked] == ["a0", "a1", "b1", "a2", "b2"] and
              all(float(r[1]) >= 0 and float(r[2]) >= 0 for r in tracked
                  if r[1] != "-" and r[2] != "-") and
              sum(1 for r in tracked if r[1] != "-" and r[2] != "-") == 5,
              "the per-mode tracking table shows RMS X_m - X_s and F_m + F_s for every mode")

        print("== freeze")
        driver.find_element("id", "freeze").click()
        fa, ta = js("window.hapnet.frames"), driver.find_element("id", "time").text
        time.sleep(1.0)
        fb, tb = js("window.hapnet.frames"), driver.find_element("id", "time").text
        check(fb > fa and ta == tb, "frozen: frames still arrive (%d -> %d), the plots stand "
              "(t %s -> %s)" % (fa, fb, ta, tb))
        driver.find_element("id", "freeze").click()
        time.sleep(0.5)
        check(driver.find_element("id", "time").text != tb, "resumed: the plots move again")

        print("== download")
        href = driver.find_element("id", "download").get_attribute("href")
        code, body = http_status(href)
        text = body.decode(errors="replace")
        lines = [l for l in text.splitlines() if l and not l.startswith("#")]
        check(code == 200 and len(lines) > 1000, "the CSV download works (HTTP %d, %d lines)"
              % (code, len(lines)))
        with open(f("download.csv"), "w") as out:
            out.write(text)

        if full:
            time.sleep(max(0.0, 19.0 - (time.monotonic() - started)))
            driver.save_screenshot(options.screenshot)
            print("  screenshot:", options.screenshot)
        print("== the slave killed")
        time.sleep(max(0.0, 11.0 - (time.monotonic() - started)) if not full else 0.0)
        check(master.poll() is None, "the master still runs when the slave is killed (at %.1f s "
              "of its %.0f s)" % (time.monotonic() - started, duration_s))
        procs["slave"].send_signal(signal.SIGKILL)
        killed = time.monotonic()
        seen = itest.wait_for(lambda: js(
            "document.querySelector('#events li[data-side=master][data-state=safe]') !== null"),
            5)
        latency = time.monotonic() - killed
        text = js("(document.querySelector('#events li[data-side=master][data-state=safe]')"
                  " || {}).textContent")
        print("  page event after %.3f s: %s" % (latency, text))
        if not seen:
            print("  frames %s; events shown: %s" % (js("window.hapnet.frames"), js(
                "document.getElementById('events').textContent")))
        check(seen and latency <= EVENT_LIMIT_S and "peer timeout" in (text or ""),
              "the master's safe entry (peer timeout) is on the page within %.1f s (%.3f s)"
              % (EVENT_LIMIT_S, latency))
        print("== the page with a wrong token")
        driver.get(base + "?token=wrong-" + TOKEN)
        refused = itest.wait_for(lambda: "401" in (js("document.getElementById('status')"
                                                     ".textContent") or ""), 10)
        status_text = js("document.getElementById('status').textContent")
        check(refused and js("window.hapnet.frames") == 0,
              "the browser with a wrong token gets no data: status '%s', %s frames"
              % (status_text, js("window.hapnet.frames")))
        master.wait(timeout=procs.remaining(duration_s + 20))
        procs.stop("analyzer")
        echo_rc = procs.stop("echo")
    finally:
        driver.quit()
        procs.close()

    head_rec = [l for l in open(f("rec.csv")) if not l.startswith("#")][0]
    head_dl = [l for l in open(f("download.csv")) if not l.startswith("#")][0]
    check(head_rec == head_dl, "the download has the recording's columns")
    _, rec_header, rec_rows = itest.read_recording(f("rec.csv"))
    _, modes_header, modes_rows = itest.read_recording(f("modes.csv"))
    topic = {}
    with open(f("modes_topic.csv")) as src:
        head = src.readline().strip().split(",")
        for line in src:
            row = dict(zip(head, line.strip().split(",")))
            topic[int(row["master_sequence"])] = float(row["slave_thd_f"])
    print("  modes topic: %d samples received by hapnet-test-modes-echo (exit %s)"
          % (len(topic), echo_rc))
    check(len(topic) > 1000, "the modes topic was received beside the browser (%d samples)"
          % len(topic))
    seq = int(float(shown_seq))
    check(seq in topic, "the shown master sequence %d is on the modes topic" % seq)
    if seq in topic:
        ref = topic[seq]
        shown = float(shown_thd)
        print("  modes topic: slave force THD %.17g for master sequence %d" % (ref, seq))
        check(abs(shown - ref) <= 1e-4 * abs(ref) + 1e-9,
              "the page's THD %s equals the modes topic's %.8g within 1e-4 relative"
              % (shown_thd, ref))
        mseq = rec_header.index("m_seq")
        idx = [i for i, r in enumerate(rec_rows) if r[mseq] and float(r[mseq]) == seq]
        col = modes_header.index("s_thd_f") if "s_thd_f" in modes_header else None
        check(idx and col is not None and
              abs(float(modes_rows[idx[0]][col]) - ref) <= 1e-9 * abs(ref) + 1e-12,
              "the modes CSV holds the same THD for that pair")


if __name__ == "__main__":
    sys.exit(itest.run_with_pytest(__file__))
