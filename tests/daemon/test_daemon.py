#!/usr/bin/env python3
"""hexforced end to end, over LCM udpm inside a network namespace of this
test's own (only `lo`, multicast routed to it), judged by the frames that
reach the bus: a candump log (--dry-run, or candump on vcan with --vcan).

Usage: test_daemon.py HEXFORCED CONFIG_DIR BUILD_DIR [--vcan]

Scenarios: a standing stance (every motor commanded every tick, no torque
beyond tau_max); stale input (damping to all 18 motors within timeout + 2
periods); NaN, non-unit quaternion, garbage modes, unreachable feet (no
out-of-limit frame, each rejection counted by reason, still running);
e-stop latching; SIGTERM (damping, then disable frames, exit 0); an injected
slow tick (overruns counted); READY, WATCHDOG and STOPPING on a notify
socket of the test's own. With --vcan (in the VM where the kernel has no
CAN), against a Python MIT responder: replies decoded, a silent motor, one
reporting a drive error, controller error frames injected raw onto the bus
(error-passive: a warning; bus-off: SAFE and damping; restarted), a
transmit queue rate-limited by tc (ENOBUFS), an interface down and up. Python's LCM comes from PyPI in a venv under the
build directory (Debian has no python3-lcm)."""
import hashlib
import hmac
import math
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

if len(sys.argv) < 4:
    sys.exit(__doc__)
hexforced, config_dir, build = sys.argv[1], sys.argv[2], sys.argv[3]
vcan = "--vcan" in sys.argv[4:]

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
import hftest.netns as lcm_netns  # noqa: E402
from hftest import timing  # noqa: E402

lcm_netns.enter(build)
LCM_URL = lcm_netns.URL
import lcm  # noqa: E402
import hexforce  # noqa: E402
from hftest.frames import AK, HIPS, body_state, mit_decode, standing_feet  # noqa: E402,F401  (tests/lib/hftest/frames.py)

from hftest import check, failures, finish, passes  # noqa: E402,F401




# --- the robot: the AK80 configuration, tau_max 16 so that the drive's own
# range (+-18) cannot hide a limit violation ---------------------------------
TAU_MAX = 16.0
RATE = 250.0 if vcan else 500.0   # the VM runs under TCG, several times slower
# in the VM (--vcan runs there where the kernel has no CAN) the TCG guest
# stalls the publisher for tens of ms now and then: a longer input timeout
# (behaviour, not timing, is judged there)
TIMEOUT_MS = 250.0 if vcan else 50.0
DAMPING_KD = 1.5
L1, L2, L3 = 0.05, 0.20, 0.30


def write_key(path):
    with open(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600), "w") as f:
        f.write(KEY.hex() + "\n")


def write_config(path, ifnames, extra="", input_timeout_ms=None):
    src = open(os.path.join(config_dir, "paper-hexapod-ak80.yaml")).read()
    src = src.replace("tau_max: [18, 18, 18]", "tau_max: [%g, %g, %g]" % ((TAU_MAX,) * 3))
    for i, name in enumerate(ifnames):
        src = src.replace("interface: can%d," % i, "interface: %s," % name)
    src += """
daemon:
  rate_hz: %g
  input_timeout_ms: %g
  damping_kd: %g
  motor_timeout_ms: %g
  sched_priority: 0
  lock_memory: false
  lcm_url: "%s"
  command_key: "%s"
%s""" % (RATE, input_timeout_ms or TIMEOUT_MS, DAMPING_KD, 250 if vcan else 0, LCM_URL, path + ".key", extra)
    write_key(path + ".key")
    open(path, "w").write(src)


KEY = bytes(range(32))   # the daemon's daemon.command_key (written by write_config)


def signed(cmd, reason="test", key=KEY, counter=None):
    """A command_t signed as lcmtypes/command_t.lcm says: HMAC-SHA256 of its
    encoding with the mac zeroed; the counter is the wall clock in us."""
    c = hexforce.command_t()
    c.utime = int(time.time() * 1e6)
    c.command = cmd
    c.reason = reason
    c.counter = counter if counter is not None else c.utime
    c.mac = bytes(32)
    if key is not None:
        c.mac = hmac.new(key, c.encode(), hashlib.sha256).digest()
    return c.encode()


def command(lc, cmd, reason="test", key=KEY):
    lc.publish("HEXFORCE_COMMAND", signed(cmd, reason, key))


def wait_for(cond, timeout):
    """Until cond() holds, at most timeout s. Returns whether it did."""
    end = time.time() + timeout
    while time.time() < end:
        if cond():
            return True
        time.sleep(0.02)
    return cond()


def estop_until_seen(lc, status, reason):
    """An e-stop as an operator's tool sends it: again every 0.2 s until the
    status shows ESTOP (a loaded machine's daemon once dropped the one
    datagram), within the status wait. Returns that status, or None."""
    end = time.time() + status.timeout
    while time.time() < end:
        command(lc, hexforce.command_t.ESTOP, reason)
        s = status.wait(lambda s: s.state == hexforce.status_t.ESTOP, timeout=0.2)
        if s is not None:
            return s
    return None


def read_log(path, ifnames):
    """candump lines -> list of (tick time, motor index 0..17, decoded): the
    daemon's frames only (ids 1..3; replies come from id 0). A tick is a run
    of frames in which no motor repeats; its time is its first frame's, so
    that a dry run (one stamp a tick) and candump (one a frame) read alike.
    Special frames (FC, FD) and commands repeat independently: an enable
    tick has both for every motor."""
    out, seen, t_tick = [], {True: set(), False: set()}, None
    for line in open(path):
        parts = line.split()
        if len(parts) < 3 or "#" not in parts[2]:
            continue
        t = float(parts[0].strip("()"))
        ifn = parts[1]
        cid, data = parts[2].split("#")
        if ifn not in ifnames or not 1 <= int(cid, 16) <= 3:
            continue
        motor = 3 * ifnames.index(ifn) + int(cid, 16) - 1
        x = mit_decode(data)
        kind = x is not None and "special" in x   # an enable tick holds FC and a command per motor
        if motor in seen[kind] or t_tick is None:
            seen, t_tick = {True: set(), False: set()}, t
        seen[kind].add(motor)
        out.append((t_tick, motor, x))
    return out


T_STEP = 2 * 18.0 / 4095   # one quantisation step of tau
KD_STEP = 5.0 / 4095


def is_damping(fr):
    return fr is not None and "t" in fr and fr["kp"] == 0 and abs(fr["t"]) <= T_STEP and \
        abs(fr["kd"] - DAMPING_KD) <= KD_STEP


RUNNING_DAEMONS = []


def fresh_input(status):
    """Until the daemon has counted body states (ENABLE needs fresh input)."""
    return status.wait(lambda s: s.inputs_received >= 5) is not None


class Daemon:
    def __init__(self, tmp, name, ifnames, extra="", args=(), env=None, input_timeout_ms=None):
        self.cfg = os.path.join(tmp, name + ".yaml")
        write_config(self.cfg, ifnames, extra, input_timeout_ms)
        self.log = os.path.join(tmp, name + ".log")
        self.err = open(os.path.join(tmp, name + ".stderr"), "w")
        self.ifnames = ifnames
        cmd = [hexforced, "--config", self.cfg] + list(args)
        self.dump = None
        if vcan:
            # one socket on every interface: the kernel's order, not candump's
            # (a large receive buffer: the VM is slow to schedule candump)
            # (line-buffered: its last lines must be on disk when it stops)
            self.dump = subprocess.Popen(["stdbuf", "-oL", "candump", "-L", "-r", "8388608", "any"],
                                         stdout=open(self.log, "w"))
            time.sleep(0.3)
        else:
            cmd.append("--dry-run=" + self.log)
        self.p = subprocess.Popen(cmd, stderr=self.err, env=env)
        RUNNING_DAEMONS.append(self)

    def kill(self):
        """After a test error: nothing of ours outlives the test."""
        for p in (self.p, self.dump):
            if p and p.poll() is None:
                p.kill()
                p.wait()

    def wait_ready(self, status, timeout=10.0):
        """Until this instance publishes its first status (slow in the VM)."""
        status.forget()
        return status.wait(lambda s: s.ticks > 0, timeout=timeout) is not None

    def stop(self, sig=signal.SIGTERM):
        self.p.send_signal(sig)
        rc = self.p.wait(timeout=10)
        if self.dump:
            # candump stops at once on SIGINT, dropping what it has not read
            # yet: wait until it has written everything
            size, still = -1, 0
            while still < 4:
                time.sleep(0.25)
                now = os.path.getsize(self.log)
                still = still + 1 if now == size else 0
                size = now
            self.dump.send_signal(signal.SIGINT)
            try:
                self.dump.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.dump.kill()
                self.dump.wait()
        self.err.close()
        return rc

    def frames(self):
        return read_log(self.log, self.ifnames)

    def stderr(self):
        return open(self.err.name).read()

    def stderr_now(self):
        """What it has logged so far, while it runs."""
        self.err.flush()
        return open(self.err.name).read()


def publisher(lc, stop, seq0, make, rate=250.0):
    """Publishes make(seq) at rate until stop is set; returns the last time."""
    seq = seq0
    last = [0.0]

    def run():
        nonlocal seq
        while not stop.is_set():
            lc.publish("HEXFORCE_BODY_STATE", make(seq).encode())
            last[0] = time.time()
            seq += 1
            time.sleep(1.0 / rate)
    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t, last


class Responder:
    """The drives, on vcan: every MIT command frame answered with a 6-byte
    reply from id 0 (d0 = motor id, the commanded position echoed, zero
    velocity and current); motors in `mute` stay silent; a motor in `error`
    answers in the 8-byte firmware's form, with temperature 40 degC and
    that drive error code."""

    def __init__(self, names):
        self.mute, self.error, self.stop, self.replies = set(), {}, False, 0
        self.socks = []
        for n in names:
            sk = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
            sk.bind((n,))
            sk.settimeout(0.05)
            self.socks.append(sk)
        self.threads = [threading.Thread(target=self.run, args=(b,), daemon=True)
                        for b in range(len(names))]
        for t in self.threads:
            t.start()

    def run(self, b):
        import struct
        sk = self.socks[b]
        while not self.stop:
            try:
                fr = sk.recv(16)
            except socket.timeout:
                continue
            except OSError:
                time.sleep(0.05)   # the interface went down
                continue
            cid, dlc = struct.unpack("=IB", fr[:5])
            data = fr[8:8 + dlc]
            if not 1 <= cid <= 3 or dlc != 8 or 3 * b + cid - 1 in self.mute:
                continue
            if data[:7] == b"\xff" * 7 and data[7] != 0xFC:
                continue   # exit / zero: no reply
            p = data[0:2] if data[:7] != b"\xff" * 7 else b"\x80\x00"
            reply = bytes([cid]) + p + b"\x7f\xf7\xff"
            code = self.error.get(3 * b + cid - 1)
            if code is not None:
                reply += bytes([40, code])
            try:
                sk.send(struct.pack("=IB3x8s", 0, len(reply), reply.ljust(8, b"\x00")))
                self.replies += 1
            except OSError:
                pass

    def close(self):
        self.stop = True
        for t in self.threads:
            t.join()
        for sk in self.socks:
            sk.close()


def setup_vcan(names):
    for n in names:
        subprocess.run(["ip", "link", "delete", n], capture_output=True)
        subprocess.run(["ip", "link", "add", "dev", n, "type", "vcan"], check=True)
        subprocess.run(["ip", "link", "set", n, "up"], check=True)


def main():
    ifnames = ["hfd%d" % i for i in range(6)] if vcan else ["can%d" % i for i in range(6)]
    if vcan:
        setup_vcan(ifnames)
    lc = lcm.LCM(LCM_URL)
    status = lcm_netns.StatusWatcher(lc, timeout=timing.WAIT_S)
    responder = Responder(ifnames) if vcan else None
    # logs on a local disk: in the VM the build directory is a slow 9p share
    # whose writes could stall the daemon's loop
    tmp = tempfile.mkdtemp(prefix="hexforced-test-", dir=None if vcan else build)
    try:
        scenario_standing_and_stale(tmp, lc, status, ifnames)
        scenario_bad_input(tmp, lc, status, ifnames)
        scenario_estop(tmp, lc, status, ifnames)
        scenario_authentication(tmp, lc, status, ifnames)
        scenario_torque_scale(tmp, lc, status, ifnames)
        scenario_restart(tmp, lc, status, ifnames)
        scenario_stalled_state_file(tmp, lc, status, ifnames)
        scenario_overrun_and_notify(tmp, lc, status, ifnames)
        if vcan:
            scenario_motor_and_bus_faults(tmp, lc, status, ifnames, responder)
    finally:
        for d in RUNNING_DAEMONS:
            d.kill()
        status.stop = True
        if responder:
            responder.close()
        if not failures:
            shutil.rmtree(tmp, ignore_errors=True)
        else:
            print("kept", tmp)
    finish()


def scenario_standing_and_stale(tmp, lc, status, ifnames):
    print("-- standing, then stale input, then SIGTERM")
    d = Daemon(tmp, "stale", ifnames)
    stop = threading.Event()
    check(d.wait_ready(status), "the daemon publishes its status")
    th, last = publisher(lc, stop, 1, lambda s: body_state(s))
    check(fresh_input(status), "the daemon receives the body states")
    command(lc, hexforce.command_t.ENABLE, "test: stand")
    s = status.wait(lambda s: s.state == hexforce.status_t.RUNNING)
    check(s is not None, "RUNNING after an enable command with a standing stance")
    status.later(5)   # standing for five statuses (half a second at 10 Hz)
    stop.set()
    th.join()
    t_last = last[0]
    s = status.wait(lambda s: s.state == hexforce.status_t.SAFE)
    check(s is not None and "stale" in s.reason, "SAFE with reason stale input (%s)" % (s.reason if s else None))
    ov_before = s.overruns if s else 0
    s2 = status.later(2)
    rc = d.stop(signal.SIGTERM)
    check(rc == 0, "SIGTERM: exit status 0 (got %s)" % rc)
    fr = d.frames()
    cmds = [(t, m, x) for t, m, x in fr if x and "t" in x]
    # while running: every motor commanded every tick, nothing beyond tau_max
    running = [(t, m, x) for t, m, x in cmds if x["kp"] == 0 and not is_damping(x)]
    ticks = {}
    for t, m, x in running:
        ticks.setdefault(round(t, 6), set()).add(m)
    full = sum(1 for v in ticks.values() if len(v) == 18)
    sizes = sorted(len(v) for v in ticks.values())
    kinds = {}
    for t, m, x in cmds:
        k = "stance" if x["kp"] == 0 and not is_damping(x) else "damping" if is_damping(x) else "kp%g" % x["kp"]
        kinds[k] = kinds.get(k, 0) + 1
    # how many ticks the daemon itself ran in RUNNING (its log names the
    # ticks of both transitions): the guest's speed varies (TCG at 250 Hz
    # overruns, counted), so that count is the measure, not the clock's
    err = d.stderr()
    t_run = re.search(r"IDLE -> RUNNING: [^\n]* \(tick (\d+)\)", err)
    t_safe = re.search(r"RUNNING -> SAFE: [^\n]* \(tick (\d+)\)", err)
    running_ticks = int(t_safe.group(1)) - int(t_run.group(1)) if t_run and t_safe else 0
    # every RUNNING tick but the first (no solve yet: damping) and the
    # stale one sends stance setpoints to all 18 motors; natively 0.5 s of it
    need = max(10, running_ticks - 2) if vcan else 51
    check(len(ticks) >= need and full == len(ticks),
          "standing: %d ticks with stance setpoints (of %d RUNNING ticks the daemon counted), every "
          "one to all 18 motors (smallest: %s; frames by kind %s; %d overruns counted)"
          % (len(ticks), running_ticks, sizes[:5], kinds, s2.overruns if s2 else -1))
    worst = max((abs(x["t"]) for _, _, x in cmds), default=0)
    check(worst <= TAU_MAX + T_STEP, "no torque beyond tau_max: max |tau| %.3f <= %.1f N m" % (worst, TAU_MAX))
    femur = [x["t"] for _, m, x in running if m % 3 == 1]
    check(femur and min(abs(f) for f in femur) > 1.0, "stance femur torques carry the load (|tau| > 1 N m)")
    # stale: the first tick at which all 18 motors get damping
    damp = {}
    for t, m, x in cmds:
        if is_damping(x) and t > t_last:
            damp.setdefault(round(t, 6), set()).add(m)
    first = min((t for t, ms in damp.items() if len(ms) == 18), default=None)
    period = 1.0 / RATE
    bound = TIMEOUT_MS * 1e-3 + 2 * period
    ov = (s2.overruns - ov_before) if s2 else 0
    # a shared VM wakes late now and then: the daemon's own counters (overruns
    # and the window's worst wake-up latency) say by how much
    late = max(st.wake_max_us for st in status.all[-10:]) * 1e-6 if status.all else 0.0
    m_age = re.search(r"RUNNING -> SAFE: stale input: last body state (\d+) ms ago", d.stderr())
    if m_age and vcan:
        # in the TCG guest a stall can fall inside the loop rather than its
        # sleep: timing is not judged there (docs/design.md section 6), only shown
        print("     in the VM: SAFE when the last state was %s ms old (timeout %.0f ms)"
              % (m_age.group(1), TIMEOUT_MS))
    elif m_age:
        own = float(m_age.group(1)) * 1e-3
        check(own <= bound + late,
              "the daemon's own measure: SAFE when the last state was %.0f ms old (bound %.1f ms "
              "+ worst wake-up %.2f ms)" % (own * 1e3, bound * 1e3, late * 1e3))
    else:
        check(False, "the stale transition names the age of the last state")
    if vcan:
        first = None   # the VM's clocks differ across processes: judged above
    elif first is not None:
        lat = first - t_last
        check(lat <= bound + max(0, ov) * period + late,
              "stale input -> damping on all 18 motors %.1f ms after the last body state "
              "(bound: timeout + 2 periods = %.1f ms; counted meanwhile: %d overruns, "
              "worst wake-up %.2f ms)" % (lat * 1e3, bound * 1e3, ov, late * 1e3))
    elif not vcan:
        check(False, "stale input -> damping on all 18 motors")
    if vcan:
        after = [ms for t, ms in sorted(damp.items())]
        check(any(len(ms) == 18 for ms in after), "stale input -> damping on all 18 motors")
    # SIGTERM: the last frames are damping for all, then disable (FD) for all
    tail = fr[-36:]
    check(all(x and x.get("special") == 0xFD for _, _, x in tail[18:]) and
          sorted(m for _, m, _ in tail[18:]) == list(range(18)),
          "SIGTERM: disable frames (FD) to every motor, last")
    check(all(is_damping(x) for _, _, x in tail[:18]) and sorted(m for _, m, _ in tail[:18]) == list(range(18)),
          "SIGTERM: damping to every motor before the disable frames")
    err = d.stderr()
    check("<4>hexforced: state RUNNING -> SAFE: stale input" in err,
          "the transition is logged with an sd-daemon priority prefix")


def scenario_bad_input(tmp, lc, status, ifnames):
    print("-- NaN, non-unit quaternion, garbage modes, unreachable feet")
    d = Daemon(tmp, "bad", ifnames, extra="  auto_enable: true\n  auto_recover: true\n")
    check(d.wait_ready(status), "the daemon publishes its status")
    seq = [1]

    def send(m):
        lc.publish("HEXFORCE_BODY_STATE", m.encode())
        seq[0] += 1

    stop = threading.Event()
    th, _ = publisher(lc, stop, 1000, lambda s: body_state(s))
    s = status.wait(lambda s: s.state == hexforce.status_t.RUNNING and s.inputs_used > 20)
    check(s is not None, "auto_enable: RUNNING on valid input")
    stop.set()
    th.join()
    base = 100000
    bad = []
    nan_feet = standing_feet()
    nan_feet[2][1] = float("nan")
    bad.append(("not_finite", body_state(base + 1, feet=nan_feet)))
    bad.append(("quaternion", body_state(base + 2, quat=(0.9, 0.0, 0.0, 0.0))))
    bad.append(("mode", body_state(base + 3, mode=[1, 1, 7, 1, 1, 1])))
    inf_load = body_state(base + 4, load=[0, 0, float("inf"), 0, 0, 0])
    bad.append(("not_finite", inf_load))
    for _, m in bad:
        for k in range(5):
            m.seq += 10
            lc.publish("HEXFORCE_BODY_STATE", m.encode())
            time.sleep(0.004)
    lc.publish("HEXFORCE_BODY_STATE", b"\x00\x01garbage")
    # unreachable stance feet (2 m away): a valid message the solver refuses
    far = standing_feet(reach=2.0)
    for k in range(75):   # 0.3 s: long enough for the 10 Hz status to see it
        lc.publish("HEXFORCE_BODY_STATE", body_state(base + 100 + k, feet=far).encode())
        time.sleep(0.004)
    s = status.wait(lambda s: status.rejects(s).get("mode", 0) >= 5 and
                    status.rejects(s).get("malformed", 0) >= 1)
    r = status.rejects(s) if s else {}
    check(r.get("not_finite", 0) == 10 and r.get("quaternion", 0) == 5 and r.get("mode", 0) == 5,
          "rejections counted by reason: %s" % r)
    check(r.get("malformed", 0) == 1, "a packet that does not decode is counted as malformed")
    s = status.wait(lambda s: s.state == hexforce.status_t.SAFE)
    check(s is not None and ("unreachable" in s.reason or "invalid" in s.reason),
          "SAFE on invalid / unreachable input (%s)" % (s.reason if s else None))
    seen = any(any("unreachable" in f for f in st.faults) for st in list(status.all))
    if not seen:
        seen = status.wait(lambda s: any("unreachable" in f for f in s.faults)) is not None
    check(seen, "unreachable stance feet: fault 'unreachable' reported")
    # accounting: received = used + superseded + rejected (+ at most one pending)
    accounted = lambda s: 0 <= s.inputs_received - (s.inputs_used + s.inputs_superseded +  # noqa: E731
                                                    sum(s.reject_count)) <= 1
    s = status.wait(accounted) or status.latest
    check(accounted(s),
          "every body state accounted for: %d received, %d used, %d superseded, %d rejected"
          % (s.inputs_received, s.inputs_used, s.inputs_superseded, sum(s.reject_count)))
    # valid input again: auto_recover
    stop = threading.Event()
    th, _ = publisher(lc, stop, base + 1000, lambda s: body_state(s))
    s = status.wait(lambda s: s.state == hexforce.status_t.RUNNING)
    check(s is not None, "auto_recover: RUNNING again on fresh valid input")
    stop.set()
    th.join()
    check(d.p.poll() is None, "the daemon is still running after the bad input")
    rc = d.stop()
    fr = d.frames()
    worst = max((abs(x["t"]) for _, _, x in fr if x and "t" in x), default=0)
    check(worst <= TAU_MAX + T_STEP, "no torque beyond tau_max on the bus: max %.3f N m" % worst)
    check(rc == 0, "exit 0")


def scenario_estop(tmp, lc, status, ifnames):
    print("-- e-stop latches")
    d = Daemon(tmp, "estop", ifnames)
    stop = threading.Event()
    check(d.wait_ready(status), "the daemon publishes its status")
    th, _ = publisher(lc, stop, 1, lambda s: body_state(s))
    check(fresh_input(status), "the daemon receives the body states")
    command(lc, hexforce.command_t.ENABLE, "test")
    check(status.wait(lambda s: s.state == hexforce.status_t.RUNNING) is not None, "RUNNING")
    s = estop_until_seen(lc, status, "test: e-stop button")
    check(s is not None, "ESTOP on command")
    n = status.latest.commands_received
    command(lc, hexforce.command_t.ENABLE, "test: enable without clearing")
    s = status.settled(lambda s: s.commands_received > n)
    check(s is not None and s.state == hexforce.status_t.ESTOP,
          "ENABLE (received: %s) does not leave ESTOP (latched)" % (s.commands_received if s else None))
    command(lc, hexforce.command_t.CLEAR_FAULT, "test: cleared")
    check(status.wait(lambda s: s.state == hexforce.status_t.IDLE) is not None, "CLEAR_FAULT -> IDLE")
    command(lc, hexforce.command_t.ENABLE, "test: again")
    check(status.wait(lambda s: s.state == hexforce.status_t.RUNNING) is not None, "ENABLE -> RUNNING again")
    stop.set()
    th.join()
    d.stop()
    fr = d.frames()
    # judged by order, not by clocks (the VM's clocks are not to be trusted
    # across processes): from the e-stop's disable frames to the next enable
    # (FC) only disable frames; and only two enables in all, so the refused
    # one sent nothing
    kinds = [("fc" if x.get("special") == 0xFC else "fd" if x.get("special") == 0xFD else "cmd")
             for _, _, x in fr if x]
    fcs = [i for i, k in enumerate(kinds) if k == "fc"]
    check(len(fcs) == 36, "two enables reached the bus, 18 FC frames each (%d FC frames)" % len(fcs))
    first_cmd = kinds.index("cmd") if "cmd" in kinds else None
    estop_fd = next((i for i in range(first_cmd or 0, len(kinds)) if kinds[i] == "fd"), None)
    second = next((i for i in fcs if estop_fd is not None and i > estop_fd), None)
    window = kinds[estop_fd:second] if estop_fd is not None and second is not None else []
    check(window and all(k == "fd" for k in window),
          "between the e-stop and the next enable only disable frames (%d frames, %d not FD)"
          % (len(window), sum(1 for k in window if k != "fd")))
    check("Refused" in d.stderr() or "refused" in d.stderr(), "the refused enable is logged")



def scenario_torque_scale(tmp, lc, status, ifnames):
    """Bring-up at reduced torque (issue 28), end to end: hexforce-command
    torque-scale 0.4 (signed) while standing; confirmed once the status
    shows it; from then on no stance torque on the bus above 0.4 x tau_max
    (plus one quantisation step); recorded in the state file and in force
    after a restart; a scale the stand cannot carry (0.05) goes SAFE; one
    above the configuration's daemon.torque_scale is refused."""
    print("-- torque scale: bring-up at 40 %, then too low, across a restart")
    state = os.path.join(tmp, "scale.state")
    extra = "  state_file: %s\n  torque_scale: 0.6\n" % state
    # behaviour, not timing: the tool's runs beside the body states' sender
    # must not make the input stale on a loaded machine (SAFE would be the
    # stale input's, not the scale's)
    d = Daemon(tmp, "scale", ifnames, extra=extra, input_timeout_ms=timing.BEHAVIOUR_INPUT_TIMEOUT_MS)
    cmd = os.path.join(build, "hexforce-command")
    key = d.cfg + ".key"

    def tool(*args):
        r = subprocess.run([cmd, "--lcm-url", LCM_URL, "--key", key, "--wait", "%g" % max(10.0, timing.WAIT_S)]
                           + list(args), capture_output=True, text=True, timeout=60)
        return r.returncode, (r.stdout + r.stderr).strip()

    stop = threading.Event()
    check(d.wait_ready(status), "the daemon publishes its status")
    th, _ = publisher(lc, stop, 1, lambda s: body_state(s))
    try:
        s = status.wait(lambda s: abs(s.torque_scale - 0.6) < 1e-9)
        check(s is not None, "the configuration's torque_scale 0.6 in force from the start")
        check(fresh_input(status), "the daemon receives the body states")
        command(lc, hexforce.command_t.ENABLE, "test: stand")
        check(status.wait(lambda s: s.state == hexforce.status_t.RUNNING) is not None, "RUNNING")
        status.later(10)   # a second standing at 0.6: the negative control's frames
        rc, out = tool("torque-scale", "0.4")
        t_scaled = time.time()
        check(rc == 0 and "every joint's limit is 40 %" in out, "torque-scale 0.4: confirmed (%s)" % out)
        check("torque_scale 0.4\n" in open(state).read(), "the state file records torque_scale 0.4")
        rc, out = tool("torque-scale", "0.8")
        check(rc == 1 and "not a scale from 0.001 to its daemon.torque_scale" in out,
              "torque-scale 0.8, above the configuration's 0.6: refused (%s)" % out)
        status.later(5)
        check(status.latest.state == hexforce.status_t.RUNNING, "still RUNNING at 40 %")
        rc, out = tool("torque-scale", "0.05")
        check(rc == 0, "torque-scale 0.05: confirmed (%s)" % out)
        s = status.wait(lambda s: s.state == hexforce.status_t.SAFE)
        check(s is not None and "infeasible" in s.reason,
              "at 5 %% the stand cannot be carried: SAFE, infeasible (%s)" % (s.reason if s else None))
    finally:
        stop.set()
        th.join()
    d.stop()
    err = d.stderr()
    m = re.search(r"torque scale 0\.4 \(hexforce-command\)[^\n]*\(tick (\d+)\)", err)
    check(m is not None, "the log names the scale and who set it")
    # every stance frame after the scale acted: within 0.4 x tau_max
    fr = d.frames()
    stance = [(t, mm, x) for t, mm, x in fr if x and "t" in x and x["kp"] == 0 and not is_damping(x)]
    after = [x["t"] for t, mm, x in stance if t > t_scaled]
    worst = max((abs(v) for v in after), default=None)
    check(after and worst <= 0.4 * TAU_MAX + T_STEP,
          "%d stance setpoints after the confirmation, |tau| at most %.2f N m (0.4 x %g = %.2f)"
          % (len(after), worst or 0.0, TAU_MAX, 0.4 * TAU_MAX))
    before = [abs(x["t"]) for t, mm, x in stance if t < t_scaled - 0.5]
    check(before and max(before) > 0.4 * TAU_MAX + T_STEP,
          "negative control: before it, at 0.6, the stand used more (%.2f N m)" % max(before or [0.0]))
    # a restart: the operator's 0.05 is kept
    d = Daemon(tmp, "scale2", ifnames, extra=extra, input_timeout_ms=timing.BEHAVIOUR_INPUT_TIMEOUT_MS)
    check(d.wait_ready(status), "restarted")
    s = status.wait(lambda s: s.ticks > 0)
    check(s is not None and abs(s.torque_scale - 0.05) < 1e-9,
          "after the restart the operator's torque scale is in force (%s)" % (s.torque_scale if s else None))
    d.stop()


def scenario_restart(tmp, lc, status, ifnames):
    print("-- the e-stop latch and the command counter survive a crash (state file)")
    sdir = os.path.join(tmp, "state-dir")
    os.makedirs(sdir, exist_ok=True)
    env = dict(os.environ, STATE_DIRECTORY=sdir)   # as systemd's StateDirectory= sets it
    state = os.path.join(sdir, "state")
    d = Daemon(tmp, "restart1", ifnames, env=env)
    check(d.wait_ready(status), "the daemon publishes its status")
    stop = threading.Event()
    th, _ = publisher(lc, stop, 1, lambda s: body_state(s))
    # an ENABLE before the first body state goes RUNNING, then SAFE (stale)
    # at once: a loaded CI run's did, and RUNNING never showed
    check(fresh_input(status), "the daemon receives the body states")
    good = signed(hexforce.command_t.ENABLE, "before the crash")
    lc.publish("HEXFORCE_COMMAND", good)
    # an ENABLE or a CLEAR_FAULT acts once its record is on disk: as long
    # as the disk takes (a loaded CI run's fsync took over 5 s)
    check(status.wait(lambda s: s.state == hexforce.status_t.RUNNING, timeout=timing.DISK_S) is not None,
          "RUNNING")
    check(estop_until_seen(lc, status, "test: e-stop, then a crash") is not None, "ESTOP")
    # the e-stop acts first, the LCM thread records it right after (an
    # fsync: on a loaded machine seconds)
    latched = lambda: os.path.exists(state) and open(state).read().startswith("estop 1\n")  # noqa: E731
    check(wait_for(latched, timing.DISK_S), "the latch reaches the disk after ESTOP shows (%r)"
          % (open(state).read() if os.path.exists(state) else ""))
    d.stop(signal.SIGKILL)   # a crash: no shutdown path runs
    d = Daemon(tmp, "restart2", ifnames, env=env)
    check(d.wait_ready(status), "a new instance publishes its status")
    s = status.latest
    check(s.state == hexforce.status_t.ESTOP and "latched before the restart" in s.reason,
          "it starts in ESTOP, latched before the restart (%s: %s)" % (s.state, s.reason))
    command(lc, hexforce.command_t.ENABLE, "test: enable without clearing")
    check(status.wait(lambda s: s.state != hexforce.status_t.ESTOP, timeout=1.0) is None,
          "a signed ENABLE does not leave it")
    lc.publish("HEXFORCE_COMMAND", good)   # recorded before the crash, replayed
    check(status.wait(lambda s: s.commands_replayed >= 1) is not None,
          "the ENABLE signed before the crash, replayed: refused as replayed")
    ahead = signed(hexforce.command_t.CLEAR_FAULT, "from the future",
                   counter=int((time.time() + 60) * 1e6))
    lc.publish("HEXFORCE_COMMAND", ahead)
    check(status.wait(lambda s: s.commands_rejected >= 2) is not None and
          status.latest.state == hexforce.status_t.ESTOP,
          "a CLEAR_FAULT whose counter is 60 s ahead of the daemon's clock: refused")
    command(lc, hexforce.command_t.CLEAR_FAULT, "test: cleared after the restart")
    check(status.wait(lambda s: s.state == hexforce.status_t.IDLE, timeout=timing.DISK_S) is not None,
          "a signed CLEAR_FAULT: IDLE")
    check(open(state).read().startswith("estop 0\n"), "the cleared latch is on disk")
    command(lc, hexforce.command_t.ENABLE, "test: again")
    check(status.wait(lambda s: s.state == hexforce.status_t.RUNNING, timeout=timing.DISK_S) is not None,
          "ENABLE: RUNNING")
    stop.set()
    th.join()
    d.stop()
    err = d.stderr()
    check("latched before this start" in err and "counter ahead of the daemon's clock" in err,
          "the restored latch and the refusal are logged")
    # negative control: the same restart with an empty state directory starts IDLE
    os.remove(state)
    d = Daemon(tmp, "restart3", ifnames, env=env)
    check(d.wait_ready(status), "an instance without a latch publishes its status")
    check(status.latest.state == hexforce.status_t.IDLE, "without the state file it starts IDLE")
    d.stop()

def scenario_stalled_state_file(tmp, lc, status, ifnames):
    print("-- the state file's disk hangs: the loop ticks on and the e-stop acts at once")
    # the state file's temporary is a FIFO: opening it for writing waits for
    # a reader, as a write to a hung disk waits (a loaded CI machine's fsync
    # once held the loop thread, which then wrote it, for over 3 s: no frame
    # went out and the e-stop never acted)
    sdir = os.path.join(tmp, "stalled-dir")
    os.makedirs(sdir, exist_ok=True)
    env = dict(os.environ, STATE_DIRECTORY=sdir)
    d = Daemon(tmp, "stalled", ifnames, env=env)
    check(d.wait_ready(status), "the daemon publishes its status")
    stop = threading.Event()
    th, _ = publisher(lc, stop, 1, lambda s: body_state(s))
    check(fresh_input(status), "the daemon receives the body states")
    command(lc, hexforce.command_t.ENABLE, "before the stall")
    check(status.wait(lambda s: s.state == hexforce.status_t.RUNNING, timeout=timing.DISK_S) is not None,
          "RUNNING")
    fifo = os.path.join(sdir, "state.tmp")
    os.mkfifo(fifo)
    check(estop_until_seen(lc, status, "test: e-stop on a hung disk") is not None,
          "ESTOP shows while the state file's write still waits")
    t0 = status.latest.ticks
    # half a second of ticks at the configured rate, on a loop that must not wait
    check(status.wait(lambda s: s.ticks >= t0 + RATE * 0.5) is not None,
          "the loop ticks on while the command gate waits on the disk")
    # and the body states still arrive: the gate's wait is not the LCM
    # thread's (it was: a CLEAR_FAULT's fsync of over 5 s on a loaded machine
    # starved the loop of input, and the robot went SAFE on stale input)
    n0 = status.latest.inputs_used
    s = status.wait(lambda s: s.inputs_used >= n0 + 20)
    check(s is not None and 0 <= s.input_age_us < 1e3 * TIMEOUT_MS,
          "body states still reach the loop while the gate waits (%s used since, input %s us old)"
          % (s.inputs_used - n0 if s else None, s.input_age_us if s else None))
    size0 = os.path.getsize(d.log) if not vcan else 0
    if not vcan:
        check(wait_for(lambda: os.path.getsize(d.log) > size0, timing.WAIT_S),
              "frames still go out (the dry run's log grows)")
    # the disk comes back: the write goes through (into the FIFO, whose fsync
    # fails: counted and logged), and the next e-stop is recorded
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    check(wait_for(lambda: "state file not written" in d.stderr_now(), timing.DISK_S),
          "the write that waited fails, and is logged")
    os.close(reader)
    state = os.path.join(sdir, "state")
    command(lc, hexforce.command_t.ESTOP, "test: e-stop, disk back")
    check(wait_for(lambda: os.path.exists(state) and open(state).read().startswith("estop 1\n"),
                   timing.DISK_S), "with the disk back the latch is on disk")
    stop.set()
    th.join()
    check(d.stop() == 0, "it stops cleanly")


def scenario_authentication(tmp, lc, status, ifnames):
    print("-- signed commands: unsigned, wrong key, tampered, replayed ENABLE refused; ESTOP obeyed")
    d = Daemon(tmp, "auth", ifnames)
    check(d.wait_ready(status), "the daemon publishes its status")
    stop = threading.Event()
    th, _ = publisher(lc, stop, 1, lambda s: body_state(s))
    check(fresh_input(status), "the daemon receives the body states")
    lc.publish("HEXFORCE_COMMAND", signed(hexforce.command_t.ENABLE, "no mac", key=None))
    lc.publish("HEXFORCE_COMMAND", signed(hexforce.command_t.ENABLE, "other key", key=bytes(32)))
    good = signed(hexforce.command_t.ENABLE, "the operator")
    tampered = bytearray(good)
    tampered[-40] ^= 1   # one bit of the counter
    lc.publish("HEXFORCE_COMMAND", bytes(tampered))
    s = status.settled(lambda s: s.commands_unsigned + s.commands_bad_mac >= 3) or status.latest
    check(s.state == hexforce.status_t.IDLE, "still IDLE after three bad ENABLEs")
    check(s.commands_unsigned == 1 and s.commands_bad_mac == 2,
          "counted: %d unsigned, %d bad MAC" % (s.commands_unsigned, s.commands_bad_mac))
    lc.publish("HEXFORCE_COMMAND", good)
    check(status.wait(lambda s: s.state == hexforce.status_t.RUNNING) is not None, "the signed ENABLE: RUNNING")
    lc.publish("HEXFORCE_COMMAND", signed(hexforce.command_t.ESTOP, "unsigned e-stop", key=None))
    check(status.wait(lambda s: s.state == hexforce.status_t.ESTOP) is not None, "an unsigned ESTOP is obeyed")
    lc.publish("HEXFORCE_COMMAND", signed(hexforce.command_t.CLEAR_FAULT, "clear"))
    check(status.wait(lambda s: s.state == hexforce.status_t.IDLE) is not None, "a signed CLEAR_FAULT: IDLE")
    lc.publish("HEXFORCE_COMMAND", good)   # recorded and replayed
    s = status.settled(lambda s: s.commands_replayed >= 1) or status.latest
    check(s.state == hexforce.status_t.IDLE and s.commands_replayed == 1,
          "the same ENABLE again (replayed): refused and counted (%d)" % s.commands_replayed)
    check(s.commands_rejected == 4, "every refusal counted in commands_rejected (%d)" % s.commands_rejected)
    stop.set()
    th.join()
    d.stop()
    check("command enable refused: bad_mac" in d.stderr() and "refused: replayed" in d.stderr(),
          "the refusals are logged with their reason")


def scenario_overrun_and_notify(tmp, lc, status, ifnames):
    print("-- an injected slow tick; READY / WATCHDOG / STOPPING on our notify socket")
    # sd_notify needs an absolute path; /tmp, because the VM's 9p share
    # cannot hold a socket
    sock_dir = tempfile.mkdtemp(prefix="hexforced-notify-")
    sock_path = os.path.join(sock_dir, "notify.sock")
    srv = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    srv.bind(sock_path)
    srv.settimeout(0.2)
    env = dict(os.environ, NOTIFY_SOCKET=sock_path, WATCHDOG_USEC="200000")
    d = Daemon(tmp, "notify", ifnames, extra="  auto_enable: true\n",
               args=["--inject-stall", "200:60"], env=env)
    stop = threading.Event()
    th, _ = publisher(lc, stop, 1, lambda s: body_state(s))
    got = []
    # from READY=1 on (a sanitizer build in the VM takes a second or more to
    # get there), 2 s of the loop
    end = time.time() + 20.0
    while time.time() < end and not any("READY=1" in g for g in got):
        try:
            got.append(srv.recv(4096).decode())
        except socket.timeout:
            pass
    end = time.time() + 2.0
    while time.time() < end:
        try:
            got.append(srv.recv(4096).decode())
        except socket.timeout:
            pass
    # past the stalled tick (200) for sure: a slow guest may not have got
    # there in those 2 s, and then the checks below would judge nothing
    # (reading the notify socket meanwhile, as systemd does)
    end = time.time() + timing.WAIT_S
    while time.time() < end and not (status.latest and status.latest.ticks > 260):
        try:
            got.append(srv.recv(4096).decode())
        except socket.timeout:
            pass
    check(status.latest is not None and status.latest.ticks > 260, "the loop got past the stalled tick")
    stop.set()
    th.join()
    s = status.latest
    want = int(0.060 * RATE) - 2
    check(s is not None and s.overruns >= want,
          "a 60 ms tick at %g Hz: overruns counted (%s >= %d)" % (RATE, s.overruns if s else None, want))
    # wake to frames sent: the injected stall sits between the wake and the
    # tick, so one window's max holds it (a status the VM's loopback may
    # drop: there the log's since-start figure is judged); natively the
    # windows without it stay within a period (the frames go out before
    # anything is published); in the TCG guest a tick itself takes ~4 ms
    with status.lock:
        mine = [x for x in status.all if x.ticks > 0 and x.utime >= s.utime - 3_000_000]
    worst = max((x.send_max_us for x in mine), default=0.0)
    typical = sorted(x.send_p50_us for x in mine)
    median = typical[len(typical) // 2] if typical else -1.0
    if not vcan:
        check(worst >= 60000.0, "the stalled tick's wake to frames sent is published (%.0f us >= 60000)"
              % worst)
        check(0.0 < median < 1e6 / RATE, "wake to frames sent, median window: %.0f us, within a period "
              "(%.0f us)" % (median, 1e6 / RATE))
    else:
        check(median > 0.0, "wake to frames sent is published (median window %.0f us)" % median)
    d.stop()
    m = re.search(r"max wake to frames sent (\d+) us", d.stderr())
    check(m is not None and int(m.group(1)) >= 60000,
          "the stalled tick's wake to frames sent, in the log at the end (%s us >= 60000)"
          % (m.group(1) if m else "no such line"))
    try:
        while True:
            got.append(srv.recv(4096).decode())
    except socket.timeout:
        pass
    text = "\n".join(got)
    check("READY=1" in text, "READY=1 on the notify socket")
    check(text.count("WATCHDOG=1") >= 4, "WATCHDOG=1 from the loop (%d times in 2 s at 200 ms)" % text.count("WATCHDOG=1"))
    check("STOPPING=1" in text, "STOPPING=1 at shutdown")
    fr = d.frames()
    ts = sorted({round(t, 6) for t, _, _ in fr})
    gaps = [b - a for a, b in zip(ts, ts[1:])]
    run = longest = 0
    for g in gaps:   # catch-up would be ~30 ticks back to back
        run = run + 1 if g < 0.0002 else 0
        longest = max(longest, run)
    check(longest <= 3, "no burst of catch-up ticks after the stall (longest run of "
          "back-to-back ticks: %d)" % longest)
    srv.close()
    shutil.rmtree(sock_dir, ignore_errors=True)


# linux/can/error.h
CAN_ERR_FLAG, CAN_ERR_CRTL, CAN_ERR_BUSOFF, CAN_ERR_RESTARTED = 0x20000000, 0x4, 0x40, 0x100
CAN_ERR_CRTL_TX_PASSIVE = 0x20
MARKER_ID = 0x7FF   # a data frame no motor answers and the daemon does not read


def inject(ifname, can_id, data=b""):
    """One frame sent raw onto the interface, as the controller or a device
    would: vcan hands error frames (CAN_ERR_FLAG) to every socket that asked
    for them, the daemon's included."""
    import struct
    sk = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    try:
        sk.bind((ifname,))
        sk.send(struct.pack("=IB3x8s", can_id, 8, data.ljust(8, b"\x00")))
    finally:
        sk.close()


def error_frames_end_to_end(d, lc, status, ifnames):
    """Controller error frames on a live bus, through the daemon's sockets:
    error-passive is a warning (counted, logged, still RUNNING); bus-off is
    a fault (SAFE naming the interface, damping to every motor, back to
    RUNNING 100 ms after the last, by auto_recover); a restart is logged."""
    print("-- vcan: error frames on the bus: error-passive, bus-off, restarted")
    passive_if, off_if = ifnames[3], ifnames[4]
    with status.lock:
        n0 = len(status.all)
    inject(passive_if, CAN_ERR_FLAG | CAN_ERR_CRTL, bytes([0, CAN_ERR_CRTL_TX_PASSIVE]))
    s = status.wait(lambda s: s.error_passive[3] >= 1)
    check(s is not None and s.error_frames[3] == 1 and s.error_passive[3] == 1 and s.bus_off[3] == 0,
          "error-passive on %s: counted (error_frames %s, error_passive %s)"
          % (passive_if, s.error_frames[3] if s else None, s.error_passive[3] if s else None))
    status.later(5)   # a window of five statuses (half a second at 10 Hz)
    with status.lock:
        since = status.all[n0:]
    # a warning: no fault names the bus (a guest stall can still make the
    # input stale or a motor silent for a moment: that is not this check's)
    named = [x for x in since if x.state != hexforce.status_t.RUNNING and
             any(passive_if in f and "motor" not in f for f in list(x.faults) + [x.reason])]
    stalls = [x for x in since if x.state != hexforce.status_t.RUNNING and x not in named]
    check(since and not named and all("stale" in x.reason or "silent" in x.reason for x in stalls),
          "error-passive is a warning: no fault names %s (%d status messages%s)"
          % (passive_if, len(since), "".join("; %d %s %s" % (x.state, x.reason, list(x.faults))
                                               for x in since if x.state != hexforce.status_t.RUNNING)))
    # the marker dates the bus-off in the candump log
    inject(off_if, MARKER_ID)
    inject(off_if, CAN_ERR_FLAG | CAN_ERR_BUSOFF)
    s = status.wait(lambda s: s.state == hexforce.status_t.SAFE)
    check(s is not None and ("bus %s bus-off" % off_if) in s.reason,
          "bus-off on %s: SAFE (%s)" % (off_if, s.reason if s else None))
    s = status.wait(lambda s: s.state == hexforce.status_t.RUNNING)
    check(s is not None and s.bus_off[4] == 1 and s.error_frames[4] == 1,
          "100 ms after the bus-off: RUNNING again (auto_recover), bus_off counted (%s)"
          % (list(s.bus_off) if s else None))
    inject(off_if, CAN_ERR_FLAG | CAN_ERR_RESTARTED)
    s = status.wait(lambda s: s.error_frames[4] >= 2)
    check(s is not None and s.state == hexforce.status_t.RUNNING and s.bus_off[4] == 1,
          "controller restarted on %s: counted, still RUNNING" % off_if)
    # the log line comes at the status rate, from the logging side
    end = time.time() + status.timeout
    while time.time() < end and "%s: controller restarted" % off_if not in d.stderr():
        time.sleep(0.05)
    return MARKER_ID


def transmit_queue_full(d, status, ifnames):
    """A token bucket on one interface's transmit queue (tc tbf, 10 kbit/s,
    a tenth of what the loop sends there): sends fail with ENOBUFS. The
    drops are counted and logged, the other buses are untouched, the loop
    keeps running; once the qdisc is gone the drops stop."""
    slow = ifnames[1]
    print("-- vcan: %s's transmit queue rate-limited (tc tbf): ENOBUFS" % slow)
    s0 = status.latest
    r = subprocess.run(["tc", "qdisc", "add", "dev", slow, "root", "tbf", "rate", "10kbit",
                        "burst", "64", "limit", "64"], capture_output=True, text=True)
    check(r.returncode == 0, "tc tbf on %s%s" % (slow, (": " + r.stderr.strip()) if r.returncode else ""))
    s1 = status.wait(lambda s: s.tx_dropped[1] - s0.tx_dropped[1] > 100) or status.latest
    s1 = status.later(5) or s1   # the other buses watched for five statuses more
    dropped = [a - b for a, b in zip(s1.tx_dropped, s0.tx_dropped)]
    check(dropped[1] > 100 and all(x == 0 for i, x in enumerate(dropped) if i != 1),
          "ENOBUFS: frames dropped and counted on %s only (%s)" % (slow, dropped))
    check(d.p.poll() is None and s1.ticks > s0.ticks, "the loop kept ticking (%d ticks; state %s: %s)"
          % (s1.ticks - s0.ticks, ["IDLE", "RUNNING", "SAFE", "ESTOP"][s1.state], s1.reason))
    subprocess.run(["tc", "qdisc", "del", "dev", slow, "root"], capture_output=True)
    s2 = status.later(5) or status.latest   # what was queued has drained
    status.later(10)                        # and ten statuses on, no new drop
    s3 = status.wait(lambda s: s.state == hexforce.status_t.RUNNING)
    check(s3 is not None and s3.tx_dropped[1] == s2.tx_dropped[1],
          "the qdisc removed: no more drops, RUNNING (%s)" % (s3.reason if s3 else status.latest.reason))


def damping_after_marker(d, ifnames, marker_if):
    """From the candump log: the daemon's frames after the marker, as ticks;
    True if every motor got damping before commands resumed."""
    lines = open(d.log).read().splitlines()
    at = next((i for i, ln in enumerate(lines)
               if " %s %03X#" % (marker_if, MARKER_ID) in ln), None)
    if at is None:
        return None
    tail = d.log + ".after-marker"
    with open(tail, "w") as f:
        f.write("\n".join(lines[at + 1:]) + "\n")
    damped = set()
    for _, m, x in read_log(tail, ifnames):
        if is_damping(x):
            damped.add(m)
        if len(damped) == 18:
            return True
    return False


def scenario_motor_and_bus_faults(tmp, lc, status, ifnames, responder):
    print("-- vcan: replies decoded; a motor that stops answering, one reporting an error; error frames; "
          "an interface down and up")
    d = Daemon(tmp, "faults", ifnames, extra="  auto_enable: true\n  auto_recover: true\n")
    check(d.wait_ready(status), "the daemon publishes its status")
    stop = threading.Event()
    th, _ = publisher(lc, stop, 1, lambda s: body_state(s))
    js = []
    lc.subscribe("HEXFORCE_JOINT_STATE", lambda ch, data: js.append(hexforce.joint_state_t.decode(data)))
    s = status.wait(lambda s: s.state == hexforce.status_t.RUNNING and s.inputs_used > 50, timeout=5)
    check(s is not None, "RUNNING with every motor answering")
    check(s is not None and min(s.rx_frames) > 50, "replies received on every interface (%s)" % (list(s.rx_frames) if s else None))
    ages = [m.age_us for m in js[-5:]]
    check(ages and all(0 <= a < 100000 for a in ages[-1]), "joint state: every motor heard recently (age < 100 ms)")
    responder.mute.add(7)
    s = status.wait(lambda s: s.state == hexforce.status_t.SAFE, timeout=5)
    check(s is not None and "joint 3.2 (leg 3 femur" in s.reason and "silent" in s.reason,
          "a motor that stops answering: SAFE (%s)" % (s.reason if s else None))
    responder.mute.clear()
    s = status.wait(lambda s: s.state == hexforce.status_t.RUNNING, timeout=5)
    check(s is not None, "it answers again: RUNNING (auto_recover)")
    responder.error[13] = 5
    s = status.wait(lambda s: s.state == hexforce.status_t.SAFE, timeout=5)
    check(s is not None and "joint 5.2 (leg 5 femur" in s.reason and "reports error 5" in s.reason,
          "a motor reporting drive error 5: SAFE naming it (%s)" % (s.reason if s else None))
    responder.error[13] = 0
    # a drive fault latches: auto_recover never covers it (issue 11)
    s = status.wait(lambda s: s.state == hexforce.status_t.RUNNING, timeout=1.0)
    check(s is None, "its error clears (code 0): still SAFE, the drive fault is latched")
    s = status.wait(lambda s: any("joint 5.2" in f and "latched" in f for f in s.faults), timeout=2)
    check(s is not None, "status names it latched until a signed clear_fault (%s)"
          % (list(s.faults) if s else None))
    command(lc, hexforce.command_t.CLEAR_FAULT, "test: drive checked")
    s = status.wait(lambda s: s.state == hexforce.status_t.RUNNING, timeout=5)
    check(s is not None, "a signed CLEAR_FAULT: one fault reset, then RUNNING (auto_recover)")
    del responder.error[13]
    error_frames_end_to_end(d, lc, status, ifnames)
    transmit_queue_full(d, status, ifnames)
    subprocess.run(["ip", "link", "set", ifnames[2], "down"], check=True)
    s = status.wait(lambda s: s.state == hexforce.status_t.SAFE, timeout=5)
    check(s is not None and (ifnames[2] in s.reason or "motor" in s.reason),
          "%s down: SAFE (%s)" % (ifnames[2], s.reason if s else None))
    subprocess.run(["ip", "link", "set", ifnames[2], "up"], check=True)
    s = status.wait(lambda s: s.state == hexforce.status_t.RUNNING, timeout=8)
    check(s is not None, "%s up again: reopened, RUNNING" % ifnames[2])
    stop.set()
    th.join()
    check(d.p.poll() is None, "still running")
    check(d.stop() == 0, "SIGTERM: exit 0")
    check("SAFE -> RUNNING: auto_recover" in d.stderr(), "the recovery is logged")
    check(damping_after_marker(d, ifnames, ifnames[4]) is True,
          "bus-off: damping frames to all 18 motors (candump, after the marker)")
    err = d.stderr()
    for what in ("%s: controller error-passive" % ifnames[3], "%s: bus-off" % ifnames[4],
                 "%s: controller restarted" % ifnames[4], "%s: transmit queue full (ENOBUFS)" % ifnames[1]):
        check(what in err, "logged: '%s'" % what)


main()
