#!/usr/bin/env python3
"""hexforce-monitor's text view fits an 80 x 24 terminal (issue 32) for a
daemon that has run for days: a status with six buses, every counter in
the millions and billions, a refused command, a reduced torque scale and a
reason of ordinary length, with forces and torques against 100 N m limits,
is drawn in at most 23 lines (the 24th holds the cursor) of at most 80
columns, piped (nothing cut). Negative control: the same judge, on a view
whose reason is 300 characters long, must find the line too wide; on a
terminal of 80 columns (a pty) that line is cut to 80 with "...".

The messages are the test's own, published in a network namespace of its
own (tests/lib/hftest/netns.py), as hexforced would publish them.

Usage: test_monitor_view.py BUILD_DIR SOURCE_DIR"""
import os
import pty
import struct
import subprocess
import sys
import tempfile
import termios
import fcntl
import threading
import time

build, source = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
import hftest.netns as lcm_netns  # noqa: E402

lcm_netns.enter(build)
import hexforce  # noqa: E402
import lcm  # noqa: E402
from hftest import check, failures, finish, passes  # noqa: E402,F401

MON = os.path.join(build, "hexforce-monitor")
ROWS, COLUMNS = 24, 80


def status(reason):
    s = hexforce.status_t()
    s.utime, s.state, s.reason = int(time.time() * 1e6), hexforce.status_t.SAFE, reason
    s.faults = ["joint 4.2 (leg 4 femur, can3) silent for 25 ms"]
    s.nfaults = len(s.faults)
    s.period_us, s.wake_p50_us, s.wake_p99_us, s.wake_max_us = 2000.0, 61.0, 412.0, 2873.0
    s.send_p50_us, s.send_p99_us, s.send_max_us = 9.0, 37.0, 412.0
    s.overruns, s.input_age_us, s.ticks = 123456, 12345, 4_321_000_000
    s.ifname = ["can%d" % i for i in range(6)]
    s.ninterfaces = 6
    big = 8_640_000_000   # 5 days of a 500 Hz bus's frames, and then some
    s.tx_frames = [big + i for i in range(6)]
    s.tx_dropped = [123456] * 6
    s.rx_frames = [big - i for i in range(6)]
    s.error_frames, s.bus_off, s.error_passive = [654321] * 6, [99999] * 6, [100000] * 6
    s.bus_load, s.unknown_frames = [0.375] * 6, [7_000_000] * 6
    s.dry_run = 0
    s.inputs_received, s.inputs_used, s.inputs_superseded, s.inputs_dropped = 4_321_000_000, 4_320_000_000, 999_999, 123_456_789
    s.reject_reason, s.reject_count = ["invalid"], [1_234_567]
    s.nrejects = 1
    s.commands_received, s.commands_rejected = 1_000_001, 999_999
    s.commands_unsigned, s.commands_bad_mac, s.commands_replayed = 333_333, 333_333, 333_333
    s.outcome_counter, s.outcome_command, s.outcome = [42], [hexforce.command_t.CLEAR_FAULT], ["bad_mac"]
    s.noutcomes = 1
    s.estop_recorded, s.torque_scale = 0, 0.3
    s.infeasible_ticks, s.setpoints_clamped, s.setpoints_replaced = 12_345_678, 98_765_432, 1_000_000
    return s


def companions():
    f = hexforce.force_distribution_t()
    f.forces = [[-123.4, 234.5, -345.6]] * 6
    f.method, f.status, f.reason = hexforce.force_distribution_t.QP, hexforce.force_distribution_t.OK, ""
    f.kkt = [0.0] * 4
    j = hexforce.joint_command_t()
    for name in ("q", "qd", "kp", "kd"):
        setattr(j, name, [0.0] * 18)
    j.tau = [-99.99] * 18
    j.clamped = [0] * 18
    return f, j


def view(reason, pty_columns=None):
    """The monitor's --once text while the test publishes; (exit, text)."""
    lc = lcm.LCM(lcm_netns.URL)
    done = threading.Event()
    f, j = companions()

    def publish():
        while not done.is_set():
            lc.publish("HEXFORCE_FORCES", f.encode())
            lc.publish("HEXFORCE_JOINT_COMMAND", j.encode())
            lc.publish("HEXFORCE_STATUS", status(reason).encode())
            time.sleep(0.05)
    pub = threading.Thread(target=publish, daemon=True)
    pub.start()
    with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as cfg:   # 100 N m limits
        cfg.write(open(os.path.join(source, "config", "paper-hexapod-ak80.yaml")).read()
                  .replace("tau_max: [18, 18, 18]", "tau_max: [100, 100, 100]")
                  .replace("model: AK80-9", "model: BIG"))
        cfg.write("motor_models:\n  - {name: BIG, p: [-12.5, 12.5], v: [-50, 50], kp: [0, 500], kd: [0, 5], "
                  "t: [-100, 100]}\n")
    args = [MON, "--lcm-url", lcm_netns.URL, "--once", "--timeout", "10", "--config", cfg.name]
    try:
        if pty_columns is None:
            r = subprocess.run(args, capture_output=True, text=True, timeout=60)
            return r.returncode, r.stdout + r.stderr
        leader, follower = pty.openpty()
        fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", ROWS, pty_columns, 0, 0))
        p = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=follower, stderr=subprocess.PIPE)
        os.close(follower)
        out = b""
        while True:
            try:
                chunk = os.read(leader, 4096)
            except OSError:
                break
            if not chunk:
                break
            out += chunk
        os.close(leader)
        return p.wait(timeout=60), out.decode(errors="replace").replace("\r\n", "\n")
    finally:
        done.set()
        pub.join(timeout=5)
        os.unlink(cfg.name)


def too_big(text):
    """What keeps the view from an 80 x 24 terminal: (lines, the too-wide lines)."""
    lines = text.rstrip("\n").split("\n")
    return len(lines), [l for l in lines if len(l) > COLUMNS]


rc, text = view("motor: joint 4.2 (leg 4 femur, can3) silent for 25 ms")
n, wide = too_big(text)
check(rc == 0 and n <= ROWS - 1 and not wide and "1235k" in text and "8640M" in text,
      "a long-running daemon's view: %d lines (at most %d), none over %d columns, counters as 1235k, 8640M (%s)"
      % (n, ROWS - 1, COLUMNS, wide[:1] or text.splitlines()[:1]))
check("-99.99/30   333%" in text and "last: clear_fault bad_mac" in text,
      "torques against 100 N m limits at the torque scale 0.3 (30 N m) fit their cells; the last command is shown")
rc, text = view("x" * 300)
n, wide = too_big(text)
check(rc == 0 and len(wide) == 1, "negative control: a 300-character reason is found too wide piped (%d wide)"
      % len(wide))
rc, text = view("x" * 300, pty_columns=COLUMNS)
first = [l for l in text.split("\n") if l.startswith("hexforced:")]
check(rc == 0 and first and len(first[0]) == COLUMNS and first[0].endswith("..."),
      "on an 80-column terminal the same line is cut to 80 with \"...\" (%r)" % (first[:1],))
finish()
