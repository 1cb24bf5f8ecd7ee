"""Shared pieces of the multi-process integration tests: checks, child processes with logs,
polling, and the CSV/JSON outputs of the nodes and the analyzer. Stdlib only."""

import csv
import json
import os
import signal
import subprocess
import time

failures = []


def check(ok, what):
    """Prints one ok/FAIL line and remembers failures for the exit code."""
    print(("  ok    " if ok else "  FAIL  ") + what, flush=True)
    if not ok:
        failures.append(what)
    return ok


def exit_code():
    if failures:
        print("== %d check(s) failed:" % len(failures))
        for f in failures:
            print("   -", f)
        return 1
    print("== all checks passed")
    return 0


def read_text(path):
    try:
        with open(path, errors="replace") as f:
            return f.read()
    except OSError:
        return ""


def tail(path, n=25):
    return "".join(read_text(path).splitlines(keepends=True)[-n:])


def load_json(path, what):
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        check(False, "%s readable: %s" % (what, e))
        return {}


def read_recording(path):
    """Returns (metadata dict, header list, rows as lists of strings) of a hapnet CSV."""
    meta = {}
    with open(path, newline="") as f:
        lines = f.read().splitlines()
    i = 0
    while i < len(lines) and lines[i].startswith("#"):
        key, _, value = lines[i][1:].partition(":")
        meta[key.strip()] = value.strip()
        i += 1
    reader = csv.reader(lines[i:])
    header = next(reader)
    return meta, header, [r for r in reader if r]


def segments(phases, times, name):
    """Start time of the contiguous segment each row belongs to (None for other phases)."""
    starts, start, prev = [], None, None
    for p, t in zip(phases, times):
        if p == name:
            if prev != name:
                start = t
            starts.append(start)
        else:
            starts.append(None)
        prev = p
    return starts


def wait_for(pred, timeout_s, procs=()):
    """Polls pred() every 20 ms; False on timeout or once one of procs has exited."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if pred():
            return True
        if any(p.poll() is not None for p in procs):
            return pred()
        time.sleep(0.02)
    return pred()


class Processes:
    """Child processes, each logging to <work>/<name>.log; all killed by close()."""

    def __init__(self, work, env=None):
        self.work = work
        self.env = env
        self.procs = {}
        self._logs = []

    def log(self, name):
        return os.path.join(self.work, name + ".log")

    def start(self, name, cmd):
        log = open(self.log(name), "wb")
        self._logs.append(log)
        p = subprocess.Popen(cmd, cwd=self.work, env=self.env, stdout=log,
                             stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        self.procs[name] = p
        return p

    def stop(self, name, timeout_s=15.0):
        """SIGTERM, then the exit code; SIGKILL (and a failed check) after timeout_s."""
        p = self.procs[name]
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
        try:
            return p.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            check(False, "%s stops within %g s of SIGTERM" % (name, timeout_s))
            p.kill()
            return p.wait()

    def close(self):
        for p in self.procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
        for log in self._logs:
            log.close()
        self._logs = []
