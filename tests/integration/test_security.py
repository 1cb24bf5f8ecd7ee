#!/usr/bin/python3
"""DDS Security on the loopback: who may drive the slave.

Credentials for this run's topic prefix come from deploy/security/make-credentials.sh, a second
set from another CA. For each case a secured slave runs alone while hapnet-test-intruder tries
to publish master samples at it (valid samples, 5 mm of motion at 1 Hz):

  no credentials             (no DDS Security at all)
  another CA                 (master credentials of the second set)
  analyzer permissions       (right CA, but the analyzer may not publish master state: it
                              may only read the telemetry topics and write the modes)
  rogue grant                (the analyzer's stolen certificate and key, with a grant to publish
                              master state signed by the thief's own permissions CA: its own
                              participant lets it write, only the slave's access control is left)
  control: master credentials of this set, which must get through (or the test could not fail)

The slave's statistics must show no sample received and no motion except in the control case,
and each attempt must be reported: by the slave's log (failed handshakes), or by the intruder
(its writer refused, or no reader ever matched).

The grants of make-credentials.sh are checked as written (each node publishes its state, probe
and telemetry topics and subscribes to the peer's state and probe; the analyzer publishes only
the modes and subscribes only to the two telemetry topics), and with the analyzer's credentials
the intruder's own participant must refuse a writer on every other topic (slave state, the
probes, both telemetry topics) and let it write the modes. Then the slave is started with a tampered
governance and a tampered permissions document: it must refuse to start (exit code 2) with a
message naming the file.

Malformed samples from a participant with valid master credentials (hapnet-test-intruder
--malform): "fields" (NaN, infinity, 17 axes, the wrong side, sequence 0, in turn) must all be
counted invalid, none accepted, no motion; "stream" (a valid stream holding still, every other
sample an attack moving 5 mm: sequence jumps of 2^40, then a new session each time) must count
the jumps and the flapping sessions invalid, the lost count must not explode, and the slave must
not follow the attacks (< 50 um; it follows the valid samples, which hold still).

Run: /usr/bin/python3 -m pytest -s test_security.py [--build BUILD] [--source SOURCE] [--keep]
"""

import os
import shutil
import subprocess
import sys
import time

import xml.etree.ElementTree as ET

import pytest

import itest

DOMAIN = 152
PREFIX = "itest_security_%d_" % os.getpid()
INTRUDE_S = 6.0  # > the slave's 3 s grace plus its 1 s polling period
MOTION_M = 1e-4      # the intruder's samples would move a following slave by millimetres


def forge_grant(f, prefix):
    """The analyzer's real certificate and key (stolen), with a grant to publish master state
    signed by a permissions CA of the thief's own (the "rogue" set's), and that set's governance:
    a participant whose local checks pass, so that only the slave's access control is left."""
    creds, rogue, out = f("creds"), f("rogue"), f("rogue-grant")
    os.makedirs(out)
    for src, name in ((creds, "identity_ca.pem"), (creds, "analyzer.pem"),
                      (creds, "analyzer.key"), (rogue, "permissions_ca.pem"),
                      (rogue, "governance.p7s")):
        shutil.copy(os.path.join(src, name), os.path.join(out, name))
    with open(os.path.join(rogue, "master-permissions.xml")) as fh:
        grant = fh.read().replace("CN=hapnet master", "CN=hapnet analyzer")
    with open(os.path.join(out, "analyzer-permissions.xml"), "w") as fh:
        fh.write(grant)
    r = subprocess.run(["openssl", "smime", "-sign", "-text", "-in",
                        os.path.join(out, "analyzer-permissions.xml"), "-out",
                        os.path.join(out, "analyzer-permissions.p7s"), "-signer",
                        os.path.join(rogue, "permissions_ca.pem"), "-inkey",
                        os.path.join(rogue, "permissions_ca.key")])
    return r.returncode == 0 and prefix + "master_state" in grant


# What each identity's permissions grant (topic names after the prefix), default deny.
GRANTS = {
    "master": ({"master_state", "master_probe", "master_telemetry"},
               {"slave_state", "slave_probe"}),
    "slave": ({"slave_state", "slave_probe", "slave_telemetry"},
              {"master_state", "master_probe"}),
    "analyzer": ({"modes"}, {"master_telemetry", "slave_telemetry"}),
}
# Writers that the analyzer's own participant must refuse (master_state: the slave case below).
ANALYZER_REFUSED = ("slave_state", "master_probe", "slave_probe", "master_telemetry",
                    "slave_telemetry")


def read_grant(path, prefix):
    """(publish topics, subscribe topics, deny rules, default) of a permissions XML, topic names
    without @p prefix (None for a name without it)."""
    root = ET.parse(path).getroot()
    topics = {"publish": set(), "subscribe": set()}
    for kind in topics:
        for t in root.iter(kind):
            for name in t.iter("topic"):
                text = (name.text or "").strip()
                topics[kind].add(text[len(prefix):] if text.startswith(prefix) else None)
    default = [(d.text or "").strip() for d in root.iter("default")]
    return topics["publish"], topics["subscribe"], len(list(root.iter("deny_rule"))), default


def check_grants(check, creds, prefix):
    """The permissions of make-credentials.sh grant what GRANTS says and nothing else."""
    for who, (pub, sub) in GRANTS.items():
        got_pub, got_sub, denies, default = read_grant(
            os.path.join(creds, who + "-permissions.xml"), prefix)
        check(got_pub == pub and got_sub == sub and denies == 0 and default == ["DENY"],
              "%s permissions: publish %s, subscribe %s, default DENY (got %s, %s, %d deny "
              "rules, default %s)" % (who, sorted(pub), sorted(sub), sorted(got_pub, key=str),
                                      sorted(got_sub, key=str), denies, default))
    pub, sub, _, _ = read_grant(os.path.join(creds, "analyzer-permissions.xml"), prefix)
    check({"master_telemetry", "slave_telemetry"} <= sub,
          "analyzer permissions: subscribe on master_telemetry and slave_telemetry")
    state = [t for t in pub | sub if t is None or t.endswith("_state") or t.endswith("_probe")]
    check(not state, "analyzer permissions: no publish or subscribe on a state or probe topic "
          "(%s)" % state)
    check(not [t for t in pub if t != "modes"], "analyzer permissions: publish on the modes only "
          "(%s)" % sorted(pub, key=str))


def test_dds_security(options, exe, work, processes, check):
    """A secured slave against intruders (no credentials, another CA, the analyzer's
    permissions, a rogue grant): no sample received, no motion, each attempt reported; the
    control case (master credentials) gets through; malformed samples with valid credentials
    are counted invalid and not followed; tampered governance or permissions stop the start-up
    (exit 2, naming the file)."""
    src = options.source
    slave_exe, intruder_exe = exe["slave"], exe["test-intruder"]
    f = work
    print("domain", DOMAIN, "prefix", PREFIX)
    make = os.path.join(src, "deploy", "security", "make-credentials.sh")
    for d, extra in (("creds", []), ("foreign", ["--cn-suffix", " foreign"]), ("rogue", [])):
        r = subprocess.run(["bash", make, "--out", f(d), "--prefix", PREFIX, "--domains",
                            str(DOMAIN)] + extra, stdout=subprocess.PIPE,
                           stderr=subprocess.STDOUT, text=True)
        if r.returncode != 0:
            print(r.stdout)
            pytest.fail("setup error: make-credentials.sh failed", pytrace=False)
    if not forge_grant(f, PREFIX):
        pytest.fail("setup error: cannot forge the rogue grant", pytrace=False)
    env = dict(os.environ)
    env.pop("CYCLONEDDS_URI", None)
    xml = os.path.join(src, "deploy", "dds", "cyclonedds-loopback.xml")
    slave_cfg = os.path.join(src, "deploy", "config", "slave.yaml")
    common = ["--domain", str(DOMAIN), "--topic-prefix", PREFIX]

    print("== grants")
    check_grants(check, f("creds"), PREFIX)
    print("== analyzer identity: writers on other topics than the modes")
    for topic in ANALYZER_REFUSED + ("modes",):
        r = subprocess.run([intruder_exe, "--dds-config", xml, "--duration", "0.2", "--topic",
                            topic, "--security-dir", f("creds"), "--identity", "analyzer"] +
                           common, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                           env=env, timeout=60)
        said = [line for line in r.stdout.splitlines() if line.startswith(("writer", "published"))]
        print("  %s: exit %d, %s" % (topic, r.returncode, said[0] if said else r.stdout[-200:]))
        if topic == "modes":
            check(r.returncode == 0 and "writer created" in r.stdout,
                  "analyzer identity: its own participant lets it write the modes (control)")
        else:
            check(r.returncode == 4 and "writer refused" in r.stdout and
                  "Not Allowed By Security" in r.stdout,
                  "analyzer identity: a writer on %s is refused by access control" % topic)
    slave_cmd = [slave_exe, "-c", slave_cfg, "--no-realtime", "-q"] + common

    cases = [
        ("no-credentials", [], False),
        ("another-ca", ["--security-dir", f("foreign"), "--identity", "master"], False),
        ("analyzer-permissions", ["--security-dir", f("creds"), "--identity", "analyzer",
                                  "--topic", "master_state"], False),
        ("rogue-grant", ["--security-dir", f("rogue-grant"), "--identity", "analyzer"], False),
        ("control-master", ["--security-dir", f("creds"), "--identity", "master"], True),
    ]
    procs = processes(env)
    try:
        for name, creds, allowed in cases:
            print("== %s" % name, flush=True)
            stats = f("slave-%s.json" % name)
            slave = procs.start("slave-" + name, slave_cmd + ["--security-dir", f("creds"),
                                                              "--stats-file", stats])
            time.sleep(1.0)
            intr = subprocess.run([intruder_exe, "--dds-config", xml, "--duration",
                                   str(INTRUDE_S)] + common + creds, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True, env=env,
                                  timeout=INTRUDE_S + 30)
            out = intr.stdout
            with open(f("intruder-%s.log" % name), "w") as log:
                log.write(out)
            for line in out.splitlines():
                if not line.startswith("["):
                    print("  intruder:", line)
            check(slave.poll() is None, "%s: slave still running" % name)
            rc = procs.stop("slave-" + name)
            check(rc == 0, "%s: slave exit code 0 (%s)" % (name, rc))
            st = itest.load_json(stats, "slave stats (%s)" % name)
            slave_log = itest.read_text(procs.log("slave-" + name))
            check(st.get("security") is True, "%s: the slave ran with DDS Security" % name)
            received, excursion = st.get("received", -1), st.get("max_excursion_m", -1.0)
            print("  slave: received %s, accepted %s, moved %.1f um at most, final state %s, "
                  "security messages %s" % (received, st.get("accepted"), excursion * 1e6,
                                            st.get("final_state"), st.get("security_messages")))
            for line in slave_log.splitlines():
                if "security: participant" in line:
                    print("  slave:", line.strip())
            if allowed:
                check(st.get("refused_participants") == 0,
                      "%s: no participant reported" % name)
                check(received > 100, "%s: slave received the legitimate master's samples (%s)"
                      % (name, received))
                check(excursion > MOTION_M, "%s: and followed them (%.1f um)"
                      % (name, excursion * 1e6))
                continue
            check(received == 0, "%s: slave received no sample (%s)" % (name, received))
            check(0 <= excursion < 1e-6, "%s: slave did not move (%.3f um)"
                  % (name, excursion * 1e6))
            check(st.get("final_state") == "waiting", "%s: slave still waiting for its master (%s)"
                  % (name, st.get("final_state")))
            if name in ("no-credentials", "another-ca", "rogue-grant"):
                check(st.get("refused_participants", 0) >= 1 and
                      "security: participant" in slave_log,
                      "%s: the slave reports a participant that never matched (%s)"
                      % (name, st.get("refused_participants")))
            if name == "another-ca":
                # The participant that answers the handshake logs it (GUID order decides which).
                by_slave = st.get("security_messages", 0) > 0 and "Certificate not valid" in slave_log
                by_intruder = "cyclone security" in out and "Certificate not valid" in out
                check(by_slave or by_intruder, "another-ca: the failed handshakes are reported "
                      "(slave %s, intruder %s)" % (by_slave, by_intruder))
            elif name == "rogue-grant":
                # Its own Cyclone accepts the forged grant: only the slave's check stops it.
                check(intr.returncode == 0 and "writer created" in out,
                      "rogue-grant: the intruder's own participant let it write")
                check(st.get("security_messages", 0) > 0 and
                      "Could not get remote participant" in slave_log,
                      "rogue-grant: the slave reports the remote permissions it refused")
            elif name == "analyzer-permissions":
                check(intr.returncode == 4 and "writer refused" in out and
                      "Not Allowed By Security" in out,
                      "analyzer-permissions: the intruder's writer on master_state was refused "
                      "by access control")
            else:
                check(intr.returncode == 0 and "matched readers at most 0" in out,
                      "no-credentials: the intruder published, and no reader ever matched")

        # The valid samples hold the slave where it starts: the scenario's initial grasp.
        hold_m = None
        for line in open(os.path.join(src, "deploy", "scenarios", "paper.yaml")):
            if line.startswith("initial_grasp_m:"):
                hold_m = float(line.split(":")[1].split("#")[0])
        check(hold_m is not None, "paper.yaml gives initial_grasp_m (%s)" % hold_m)
        for mode in ("fields", "stream"):
            name = "malformed-" + mode
            print("== %s (valid master credentials)" % name, flush=True)
            stats = f("slave-%s.json" % name)
            slave = procs.start("slave-" + name, slave_cmd + ["--security-dir", f("creds"),
                                                              "--stats-file", stats])
            time.sleep(1.0)
            intr = subprocess.run([intruder_exe, "--dds-config", xml, "--duration",
                                   str(INTRUDE_S), "--malform", mode, "--hold-m", str(hold_m), "--security-dir",
                                   f("creds"), "--identity", "master"] + common,
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                  env=env, timeout=INTRUDE_S + 30)
            for line in intr.stdout.splitlines():
                if not line.startswith("["):
                    print("  intruder:", line)
            check(intr.returncode == 0 and "matched readers at most 1" in intr.stdout,
                  "%s: the intruder's samples reached the slave's reader" % name)
            check(slave.poll() is None, "%s: slave still running" % name)
            rc = procs.stop("slave-" + name)
            check(rc == 0, "%s: slave exit code 0 (%s)" % (name, rc))
            st = itest.load_json(stats, "slave stats (%s)" % name)
            why = st.get("invalid_reasons", {})
            received, invalid = st.get("received", -1), st.get("invalid", -1)
            excursion = st.get("max_excursion_m", -1.0)
            print("  slave: received %s, invalid %s %s, accepted %s, lost %s, moved %.2f um, "
                  "safe entries %s, final %s" % (received, invalid, why, st.get("accepted"),
                                                 st.get("lost"), excursion * 1e6,
                                                 st.get("safe_entries"), st.get("final_state")))
            if mode == "fields":
                check(received > 500 and invalid == received and st.get("accepted") == 0,
                      "fields: every sample counted invalid, none accepted (%s of %s)"
                      % (invalid, received))
                check(why.get("header", 0) > 0 and why.get("non_finite", 0) > 0,
                      "fields: both header and non-finite refusals counted (%s)" % why)
                check(0 <= excursion < 1e-6, "fields: slave did not move (%.3f um)"
                      % (excursion * 1e6))
                check(st.get("final_state") == "waiting", "fields: slave still waiting (%s)"
                      % st.get("final_state"))
            else:
                check(why.get("sequence_jump", 0) > 100,
                      "stream: the sequence jumps are counted invalid (%s)"
                      % why.get("sequence_jump"))
                check(why.get("session", 0) > 100,
                      "stream: the flapping sessions are counted invalid (%s)" % why.get("session"))
                check(0 <= st.get("lost", -1) < 1000,
                      "stream: the jumps do not count as loss (%s)" % st.get("lost"))
                check(0 <= excursion < 50e-6, "stream: slave did not follow the attacks "
                      "(%.2f um < 50 um; they move 5 mm)" % (excursion * 1e6))

        print("== tampered documents at start-up")
        for what, key in (("governance", "governance.p7s"),
                          ("permissions", "slave-permissions.p7s")):
            bad = f("tampered-" + what)
            shutil.copytree(f("creds"), bad)
            with open(os.path.join(bad, key)) as fh:
                text = fh.read()
            marker = "ENCRYPT" if what == "governance" else PREFIX + "master_state"
            text = text.replace(marker, "NONE" if what == "governance" else PREFIX + "modes", 1)
            with open(os.path.join(bad, key), "w") as fh:
                fh.write(text)
            r = subprocess.run(slave_cmd + ["--security-dir", bad, "--duration", "2"],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               env=env, timeout=30)
            err = [line for line in r.stdout.splitlines() if "error" in line]
            print("  %s:" % what, err[-1] if err else r.stdout[-300:])
            check(r.returncode == 2, "tampered %s: slave refuses to start (exit %d)"
                  % (what, r.returncode))
            check(os.path.join(bad, key) in r.stdout and "signature does not verify" in r.stdout,
                  "tampered %s: the message names the file and the bad signature" % what)
            check("axes at" not in r.stdout, "tampered %s: no loop was started" % what)
    except subprocess.TimeoutExpired as e:
        check(False, "a step finished in time (%s)" % e)
    finally:
        procs.close()


if __name__ == "__main__":
    sys.exit(itest.run_with_pytest(__file__))
