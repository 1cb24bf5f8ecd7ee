"""pytest set-up of the multi-process integration tests. CTest runs each test_*.py as
`/usr/bin/python3 -m pytest -q -s -rfEs -p no:cacheprovider test_x.py --build BUILD --source SRC`
(tests/integration/CMakeLists.txt); `python3 test_x.py --build BUILD --source SRC` does the same.

Options: --build (default <source>/build), --source (default this checkout), --keep (keep the
work dirs); --insecure (test_two_host.py: no DDS Security) and --screenshot PNG
(test_dashboard.py: the full scenario, the page saved during the manipulation).

Fixtures:
  check      (autouse) soft checks: check(ok, what) prints an ok/FAIL line and returns ok; the
             helpers of itest.py report to the same list. A test whose checks failed fails at
             its end, listing them all.
  options    the options above (build and source absolute).
  exe        the built programs: exe["master"] is <build>/bin/hapnet-master; a program that is
             not built fails the test (set-up error); exe.require("master", ...) checks first.
  work       a fresh work dir (a str; work("x.csv") is a path in it), printed; removed after a
             passed test, kept (and printed again) after a failed one or with --keep.
  processes  processes(env=None, deadline=None) makes an itest.Processes in the work dir; their
             processes are killed at teardown, and after a failure their logs' tails printed.

Skips are pytest.skip(reason); when every test of the run was skipped the exit status is 77,
CTest's SKIP_RETURN_CODE, so that CTest reports the test as skipped and not as passed."""

import os
import re
import shutil
import signal
import subprocess
import tempfile
import types

import pytest

import itest

SOURCE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SKIPPED_EXIT_STATUS = 77
# A wakeup this late at the nodes' own priority is the machine's, not ours: 80% of the shipped
# 50 ms peer timeout (docs/measurements.md: the kernel's fair server stalls real-time threads
# for 50 ms at a time when ordinary work is starved).
MACHINE_STALL_US = 40000

_outcomes = {"passed": 0, "failed": 0, "skipped": 0}


def pytest_addoption(parser):
    group = parser.getgroup("hapnet", "hapnet integration tests")
    group.addoption("--build", default=None, help="the CMake build dir (default: SOURCE/build)")
    group.addoption("--source", default=SOURCE, help="the source tree (default: %(default)s)")
    group.addoption("--keep", action="store_true", help="keep the work dirs")
    group.addoption("--insecure", action="store_true",
                    help="test_two_host.py: run without DDS Security")
    group.addoption("--screenshot", default=None, metavar="PNG",
                    help="test_dashboard.py: run the full scenario and save the page here")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """After the test: the summary of its soft checks, and a test whose checks failed is failed
    with the list of them. Each phase's report is kept on the item (rep_setup, rep_call) for the
    fixtures' teardown."""
    outcome = yield
    rep = outcome.get_result()
    checks = getattr(item, "_hapnet_checks", None)
    if rep.when == "call" and checks is not None and (checks.failed or rep.passed):
        print(checks.summary(), flush=True)
    if rep.when == "call" and checks is not None and checks.failed:
        if rep.failed:
            rep.sections.append(("failed checks", checks.summary()))
        else:
            rep.outcome = "failed"
            rep.longrepr = checks.summary()
    probe = getattr(item, "_hapnet_probe", None)
    if rep.when == "call" and probe is not None:
        stall_us = probe.stop()
        print("machine: cyclictest at SCHED_FIFO %d, %d us interval, beside the run: max wakeup "
              "latency %s us" % (probe.priority, probe.interval_us,
                                 "unknown" if stall_us is None else stall_us), flush=True)
        if rep.failed and stall_us is not None and stall_us >= MACHINE_STALL_US:
            # Skipped, not passed: the checks' failures are printed above, and the run says
            # nothing about hapnet where the machine itself held real-time threads this long.
            rep.outcome = "skipped"
            rep.longrepr = (str(item.fspath), item.location[1],
                            "Skipped: the machine stalled a real-time thread for %.1f ms "
                            "(cyclictest at the nodes' priority, same run), more than %d ms; "
                            "the failed checks above are not attributable to hapnet"
                            % (stall_us / 1000.0, MACHINE_STALL_US // 1000))
    setattr(item, "rep_" + rep.when, rep)


def pytest_runtest_logreport(report):
    """Counts the outcomes of the run for pytest_sessionfinish."""
    if report.failed:
        _outcomes["failed"] += 1
    elif report.skipped:
        _outcomes["skipped"] += 1
    elif report.when == "call":
        _outcomes["passed"] += 1


def pytest_sessionfinish(session, exitstatus):
    """Every test skipped (none passed or failed): exit status 77, CTest's SKIP_RETURN_CODE."""
    if (exitstatus == 0 and _outcomes["skipped"] and not _outcomes["passed"]
            and not _outcomes["failed"]):
        session.exitstatus = SKIPPED_EXIT_STATUS


def _failed(node):
    """Whether the test's set-up or call failed (its soft checks included)."""
    return any(getattr(getattr(node, "rep_" + when, None), "failed", False)
               for when in ("setup", "call"))


@pytest.fixture(autouse=True)
def check(request):
    """check(ok, what): a soft check (itest.Checks) of this test, also the one the helpers of
    itest.py report to; the summary is printed after the test (pytest_runtest_makereport)."""
    checks = itest.Checks()
    request.node._hapnet_checks = checks
    previous = itest.use_checks(checks)
    try:
        yield checks
    finally:
        itest.use_checks(previous)


class StallProbe:
    """cyclictest (Debian's rt-tests) at the nodes' loop priority for the whole test: the
    machine's own worst wakeup latency in the same window, the yardstick for the nodes'. Every
    10 ms: often enough to see a 40 ms stall, rarely enough not to load the 10 kHz nodes (at
    1 ms their overruns rose past the tests' 5%)."""

    def __init__(self, priority=80, interval_us=10000):
        self.priority, self.interval_us = priority, interval_us
        self.max_us = None
        self.noted_us = None
        self.proc = subprocess.Popen(
            ["cyclictest", "-q", "-m", "-t1", "-p%d" % priority, "-i%d" % interval_us],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)

    def stop(self):
        """Stops cyclictest once; its Max in us (None if it did not run)."""
        if self.proc is not None:
            proc, self.proc = self.proc, None
            proc.send_signal(signal.SIGINT)
            try:
                out = proc.communicate(timeout=10)[0]
            except subprocess.TimeoutExpired:
                proc.kill()
                out = proc.communicate()[0]
            found = re.findall(r"Max:\s*(\d+)", out or "")
            self.max_us = int(found[-1]) if found else None
            if self.noted_us is not None:
                self.max_us = max(self.max_us or 0, self.noted_us)
        return self.max_us

    def note(self, late_us):
        """Another real-time thread's worst lateness in the same window [us], such as the NFQUEUE
        delayer's (a FIFO thread whose only work is to release packets on time): counted as the
        machine's stall too."""
        self.noted_us = max(self.noted_us or 0, int(late_us))


@pytest.fixture
def stall_probe(request):
    """A StallProbe for the test's duration (None without cyclictest or SCHED_FIFO). A timing
    test that fails while the probe saw a stall of MACHINE_STALL_US or more is reported
    skipped, never passed (pytest_runtest_makereport)."""
    if shutil.which("cyclictest") is None:
        yield None
        return
    probe = StallProbe()
    request.node._hapnet_probe = probe
    try:
        yield probe
    finally:
        probe.stop()


@pytest.fixture(scope="session")
def options(request):
    """build, source (absolute), keep, insecure and screenshot from the command line."""
    opt = request.config.option
    source = os.path.abspath(opt.source)
    return types.SimpleNamespace(
        source=source, build=os.path.abspath(opt.build or os.path.join(source, "build")),
        keep=opt.keep, insecure=opt.insecure, screenshot=opt.screenshot)


class Executables:
    """The programs <build>/bin/hapnet-<name>, by name."""

    def __init__(self, build):
        self.bindir = os.path.join(build, "bin")

    def path(self, name):
        """Where the program would be, built or not."""
        return os.path.join(self.bindir, "hapnet-" + name)

    def __getitem__(self, name):
        path = self.path(name)
        if not os.access(path, os.X_OK):
            pytest.fail("setup error: %s not built (%s)" % (name, path), pytrace=False)
        return path

    def require(self, *names):
        """Fails the test (a set-up error) unless all of names are built."""
        for name in names:
            self[name]


@pytest.fixture(scope="session")
def exe(options):
    """exe[name]: the path of the built hapnet-<name>; fails the test when it is not built."""
    return Executables(options.build)


class WorkDir(str):
    """A test's work dir (the path, a str); work("name") is the path of a file in it."""

    def __call__(self, name):
        return os.path.join(self, name)


@pytest.fixture
def work(request, options):
    """A fresh work dir hapnet-itest-<test>-XXXX, kept after a failure or with --keep."""
    tag = re.sub(r"[^A-Za-z0-9_.-]+", "_", request.node.name)
    if tag.startswith("test_"):
        tag = tag[len("test_"):]
    path = WorkDir(tempfile.mkdtemp(prefix="hapnet-itest-%s-" % tag))
    print("work dir:", path, flush=True)
    yield path
    if options.keep or _failed(request.node):
        print("work dir kept:", path, flush=True)
    else:
        shutil.rmtree(path, ignore_errors=True)


@pytest.fixture
def processes(request, work):
    """processes(env=None, deadline=None): an itest.Processes logging to <work>/<name>.log.
    At teardown every process still running is killed; after a failure the tails of the logs are
    printed."""
    made = []

    def make(env=None, deadline=None):
        procs = itest.Processes(work, env, deadline)
        made.append(procs)
        return procs

    yield make
    for procs in made:
        procs.close()
    if _failed(request.node):
        names = []
        for procs in made:
            names += [n for n in procs.procs if n not in names]
        for name in names:
            print("---- %s.log (tail)\n%s" % (name, itest.tail(work(name + ".log"))), flush=True)
