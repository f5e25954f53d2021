#!/usr/bin/env python3
"""The operator's tools against a running hexforced (--dry-run, in a network
namespace of this test's own).

hexforce-command: each command is confirmed by the daemon's own status
(ESTOP, then a signed CLEAR_FAULT out of it), a command the daemon refuses
is said to be refused and exits 1, and one sent to no daemon is not
confirmed and exits 1 within its --wait. Negative control: an ENABLE that
cannot be obeyed (no body state: the daemon stays out of RUNNING) is
reported not confirmed, naming the state.

hexforce-monitor: --once shows the state the daemon is in (IDLE, then
ESTOP after an e-stop), its buses and its legs' torques against the
configuration's limits; --json the same as one JSON object; with no daemon
it exits 1 after --timeout.

Usage: test_operator_cli.py BUILD_DIR CONFIG_DIR"""
import json
import os
import subprocess
import sys
import tempfile
import time

build, config_dir = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
import hftest.netns as lcm_netns  # noqa: E402
from hftest import timing  # noqa: E402

lcm_netns.enter(build, with_lcm=False)
from hftest import check, failures, finish, passes  # noqa: E402,F401
CMD = os.path.join(build, "hexforce-command")
MON = os.path.join(build, "hexforce-monitor")
# a confirmation at status_hz 1: the first status, then the next (2 s), with room for a loaded machine
WAIT = "%g" % max(6.0, timing.WAIT_S)
# where nothing is to come (no daemon; an enable it cannot obey), a second
# is as good as any wait: the tools must give up and say so
SHORT = "1"




def monitor(*args, wait=WAIT):
    r = subprocess.run([MON, "--lcm-url", lcm_netns.URL, "--timeout", wait, "--once"] + list(args),
                       capture_output=True, text=True, timeout=60)
    return r.returncode, r.stdout, r.stderr.strip()


def command(*args, key=None, wait=WAIT):
    a = [CMD, "--lcm-url", lcm_netns.URL, "--wait", wait] + (["--key", key] if key else []) + list(args)
    t = time.time()
    r = subprocess.run(a, capture_output=True, text=True, timeout=60)
    return r.returncode, (r.stdout + r.stderr).strip(), time.time() - t


with tempfile.TemporaryDirectory() as tmp:
    key, other = os.path.join(tmp, "command.key"), os.path.join(tmp, "other.key")
    for k in (key, other):
        subprocess.run([CMD, "--new-key", k], check=True, capture_output=True)
    cfg = os.path.join(tmp, "hexforced.yaml")
    open(cfg, "w").write(open(os.path.join(config_dir, "paper-hexapod-ak80.yaml")).read() +
                         "\ndaemon:\n  sched_priority: 0\n  lock_memory: false\n  command_key: %s\n"
                         "  status_hz: 1\n  state_file: %s\n"
                         "  lcm_url: \"%s\"\n" % (key, os.path.join(tmp, "state"), lcm_netns.URL))

    rc, out, took = command("estop", wait=SHORT)
    check(rc == 1 and "not confirmed: no status from hexforced" in out and took < float(SHORT) + 2,
          "no daemon: estop sent, not confirmed, exit 1 after its --wait (%.1f s: %s)" % (took, out.splitlines()[-1:]))
    rc, out, _ = command("disable", wait=SHORT)
    check(rc == 1 and "no status" in out, "no daemon: disable not confirmed, exit 1")
    rc, out, err = monitor(wait=SHORT)
    check(rc == 1 and "no status from hexforced" in err, "no daemon: hexforce-monitor --once exits 1, saying so")

    log = open(os.path.join(tmp, "hexforced.log"), "w")
    d = subprocess.Popen([os.path.join(build, "hexforced"), "--config", cfg, "--dry-run=/dev/null"], stderr=log)
    try:
        rc, out, _ = command("disable")
        check(rc == 0 and "disable confirmed: hexforced is IDLE" in out, "disable confirmed: IDLE (%s)" % out)
        # refused while the daemon is already in the state the command asks
        # for (IDLE): a refusal, never "confirmed"
        rc, out, _ = command("clear-fault", key=other)
        check(rc == 1 and "refused by hexforced: a bad MAC" in out,
              "a clear-fault with another key, the daemon IDLE: refused, not confirmed (%s)" % out.splitlines()[-1:])
        rc, out, err = monitor("--config", cfg)
        check(rc == 0 and out.startswith("hexforced: IDLE") and "can5" in out and "/18 " in out,
              "hexforce-monitor --once: IDLE, the six buses, torques against tau_max 18 (%s)"
              % (out.splitlines()[:1] or err))
        # an 80 x 24 terminal shows it whole (piped: no line is cut)
        wide = [l for l in out.splitlines() if len(l) > 80]
        check(rc == 0 and len(out.splitlines()) <= 23 and not wide,
              "hexforce-monitor's view fits 80 x 24: %d lines, none over 80 columns (%s)"
              % (len(out.splitlines()), wide[:1]))
        rc, out, err = monitor("--json")
        try:
            j = json.loads(out)
        except ValueError:
            j = {}
        check(rc == 0 and j.get("state") == "IDLE" and len(j.get("buses", [])) == 6 and
              j.get("dry_run") is True and "loop" in j and "commands" in j and
              isinstance(j.get("inputs", {}).get("dropped"), int),
              "hexforce-monitor --once --json: one object, state IDLE, 6 buses, inputs dropped (%s)"
              % (out[:80] or err))
        rc, out, _ = command("estop")
        check(rc == 0 and "estop confirmed and recorded: hexforced is ESTOP" in out and
              open(os.path.join(tmp, "state")).read().startswith("estop 1\n"),
              "estop confirmed and recorded: ESTOP, the state file says so (%s)" % out)
        rc, out, err = monitor()
        check(rc == 0 and out.startswith("hexforced: ESTOP"), "hexforce-monitor shows the ESTOP (%s)"
              % (out.splitlines()[:1] or err))
        rc, out, _ = command("clear-fault")
        check(rc == 1 and "refused by hexforced: unsigned" in out,
              "an unsigned clear-fault: refused, named, exit 1 (%s)" % out.splitlines()[-1:])
        rc, out, _ = command("clear-fault", key=other)
        check(rc == 1 and "refused by hexforced: a bad MAC" in out,
              "clear-fault signed with another key: refused, a bad MAC, exit 1 (%s)" % out.splitlines()[-1:])
        rc, out, _ = command("clear-fault", key=key)
        check(rc == 0 and "clear-fault confirmed: hexforced is IDLE" in out,
              "a signed clear-fault: confirmed, out of ESTOP (%s)" % out)
        # a command that changes no state is answered all the same: its
        # outcome sends a status at once (status_hz 1 would be a second)
        rc, out, _ = command("clear-fault", key=key)
        check(rc == 0 and "clear-fault confirmed: hexforced is IDLE" in out,
              "a signed clear-fault in IDLE: confirmed by its answer (%s)" % out)
        # negative control: an enable the daemon cannot obey (no body state)
        # (a wait of more than the status period of 1 s: a status to send on)
        rc, out, took = command("enable", key=key, wait="2.5")
        check(rc == 1 and "enable sent, not confirmed within" in out and "hexforced is" in out and
              took < 2.5 + 2,
              "negative control: enable without input: not confirmed, the state named, exit 1 after "
              "--wait (%.1f s: %s)" % (took, out.splitlines()[-1:]))
    finally:
        d.terminate()
        d.wait(timeout=15)
        log.close()
    text = open(log.name).read()
    check("unsigned" in text and "ESTOP" in text, "the daemon's log shows the ESTOP and the refused unsigned command")

finish()
