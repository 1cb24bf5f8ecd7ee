#!/usr/bin/python3
"""Integration test: the live analyzer's recording survives kill -9. Master, slave and
`hapnet-analyzer live` on loopback (the shipped 10 kHz configs); about 5 s after the analyzer
started recording it is killed with SIGKILL. The recording must then hold only whole rows (the
file ends with a newline), `hapnet-analyzer offline` must read it to the end (exit 0), and it must
hold every row the analyzer had made 1 s before the kill: RecordingWriter::kFlushIntervalS
(0.5 s) plus a stated 0.5 s of slack. The analyzer's own count comes from its status line (every
0.2 s), so a busy host that leaves the analyzer fewer samples makes fewer rows, not a failure.

Run: /usr/bin/python3 -m pytest -s test_recording_kill.py [--build BUILD] [--source SOURCE]
[--keep]"""
import os
import re
import signal
import subprocess
import sys
import time

import itest

DOMAIN = 163
PREFIX = "itest_reckill_%d_" % os.getpid()
RATE_HZ = 10000
RECORD_S = 5.0
MAX_LOST_S = 1.0   # the flush interval (0.5 s) plus 0.5 s of slack for a busy host
STATUS_S = 0.2     # the analyzer's status interval here
MIN_ROWS = 5000    # 0.5 s at 10 kHz: fewer made before the count, and the check proves little


def rows_made(log_path):
    """The analyzer's row count in its latest status line ("... rows N"), 0 before the first."""
    with open(log_path, "rb") as fh:
        found = re.findall(rb"rows (\d+)\n", fh.read())
    return int(found[-1]) if found else 0


def test_recording_survives_kill(options, exe, work, processes, check):
    """kill -9 of the live analyzer 5 s into its recording at 10 kHz: the file ends on a whole
    row, `hapnet-analyzer offline` reads it (exit 0), and it holds every row the analyzer had
    made (by its status line) 1 s before the kill."""
    cfg = os.path.join(options.source, "deploy", "config")
    f = work
    print("domain", DOMAIN, "prefix", PREFIX)
    common = ["--domain", str(DOMAIN), "--topic-prefix", PREFIX]
    env = dict(os.environ)
    env.pop("CYCLONEDDS_URI", None)
    # The shipped analyzer config with status lines every STATUS_S (and its paths made absolute).
    with open(os.path.join(cfg, "analyzer.yaml")) as fh:
        text = fh.read()
    analyzer_cfg = text.replace("../", os.path.join(options.source, "deploy") + "/").replace(
        "status_interval_s: 1.0", "status_interval_s: %g" % STATUS_S)
    assert "status_interval_s: %g" % STATUS_S in analyzer_cfg, "analyzer.yaml changed its form"
    with open(f("analyzer.yaml"), "w") as fh:
        fh.write(analyzer_cfg)
    procs = processes(env, deadline=time.monotonic() + 80)
    rec = f("rec.csv")
    try:
        analyzer = procs.start("analyzer", [exe["analyzer"], "live", "-c", f("analyzer.yaml"),
                                            "--recording", rec, "--output", f("modes.csv")]
                               + common)
        procs.start("slave", [exe["slave"], "-c", os.path.join(cfg, "slave.yaml"), "-q"] + common)
        time.sleep(0.5)
        procs.start("master", [exe["master"], "-c", os.path.join(cfg, "master.yaml"),
                               "--duration", "30", "-q"] + common)
        # Wait for the first rows, then record RECORD_S more; the count MAX_LOST_S before the end.
        itest.wait_for(lambda: os.path.exists(rec) and os.path.getsize(rec) > 4096, 20,
                       procs=(analyzer,))
        t_first = time.monotonic()
        time.sleep(RECORD_S - MAX_LOST_S)
        made = rows_made(procs.log("analyzer"))
        time.sleep(MAX_LOST_S)
        analyzer.send_signal(signal.SIGKILL)
        t_kill = time.monotonic()
        analyzer.wait(10)
        check(analyzer.returncode == -signal.SIGKILL, "the analyzer was killed by SIGKILL (%s)"
              % analyzer.returncode)
        procs.stop_many(("master", "slave"))
    finally:
        procs.close()
    with open(rec, "rb") as fh:
        data = fh.read()
    check(data.endswith(b"\n"), "the recording ends with a whole row (last byte %r)" % data[-1:])
    r = subprocess.run([exe["analyzer"], "offline", "-i", rec, "-o", f("modes-offline.csv"),
                        "--summary"], capture_output=True, text=True, timeout=60)
    check(r.returncode == 0, "hapnet-analyzer offline reads the killed recording (exit %d: %s)"
          % (r.returncode, r.stderr.strip()[-300:]))
    _, header, rows = itest.read_recording(rec)
    recorded_s = t_kill - t_first
    print("  measured: %d rows in the file, %.2f s recorded before the kill (%.0f rows/s); the "
          "analyzer had made %d rows %.1f s before the kill" % (
              len(rows), recorded_s, len(rows) / recorded_s, made, MAX_LOST_S))
    check(made >= MIN_ROWS, "the analyzer made rows before the count (%d >= %d)"
          % (made, MIN_ROWS))
    check(len(rows) >= made, "every row made %.1f s before the kill is in the file (%d >= %d)"
          % (MAX_LOST_S, len(rows), made))
    check("m_seq" in header, "the recording has an m_seq column")
    col = header.index("m_seq") if "m_seq" in header else 0
    seq = [int(float(row[col])) for row in rows]
    check(all(b > a for a, b in zip(seq, seq[1:])),
          "the rows' master sequence numbers rise from row to row (no row twice or torn)")


if __name__ == "__main__":
    sys.exit(itest.run_with_pytest(__file__))
