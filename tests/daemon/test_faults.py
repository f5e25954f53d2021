#!/usr/bin/env python3
"""Fault injection (CTest label `faults`): hexforced --dry-run fed over LCM
udpm inside a network namespace of this test's own, judged by its status
counters and the frames of its candump log.

  flood      10x the loop rate for 3 s, then a burst of 100,000 states
  raw        truncated and foreign-fingerprint LCM packets, and datagrams
             that are not LCM at all, sent straight to the group's port
  seq        seq going backwards, utime jumping
  nan        a storm of NaN / Inf states
  stance     degenerate stances: three feet on a line, two, one, none
  kill       SIGKILL, then a restart: the motors come back disabled
  watchdog   a 1.5 s stall: no WATCHDOG=1 while it lasts

For each: the daemon keeps running (or exits as asked), nothing non-finite
or beyond tau_max reaches the bus, and the counters account for every
input: received = used + superseded + rejected (+ at most one pending).

Usage: test_faults.py HEXFORCED CONFIG_DIR BUILD_DIR"""
import math
import os
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time

hexforced, config_dir, build = sys.argv[1], sys.argv[2], sys.argv[3]
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
import hftest.netns as lcm_netns  # noqa: E402
from hftest import timing  # noqa: E402

LCM_URL, GROUP, PORT = lcm_netns.URL, lcm_netns.GROUP, lcm_netns.PORT

lcm_netns.enter(build)
import lcm  # noqa: E402
import hexforce  # noqa: E402
from hftest.frames import HIPS, body_state, mit_fields  # noqa: E402

from hftest import check, failures, finish, passes  # noqa: E402,F401
STATUS = None
TAU_MAX = 18.0
WATCHDOG_S = 0.4   # the WATCHDOG_USEC the watchdog scenario gives the daemon




def state(seq, **kw):
    m = body_state(seq)
    for k, v in kw.items():
        setattr(m, k, v)
    return m.encode()


def accounted(s):
    rejected = sum(s.reject_count)
    pending = s.inputs_received - s.inputs_used - s.inputs_superseded - rejected
    return 0 <= pending <= 1, rejected, pending


def bus_setpoints(path):
    """(motor, torque code) of every setpoint in a dry-run candump log."""
    out = []
    for line in open(path):
        p = line.split()
        if len(p) < 3:
            continue
        cid, data = p[2].split("#")
        if data.startswith("FFFFFFFFFFFFFF"):
            continue
        out.append(((p[1], cid), mit_fields(bytes.fromhex(data))[4]))   # the raw torque
    return out


def bus_ok(path):
    """Every setpoint on the bus decodes to a torque within tau_max, and
    none sits on the frame's rails (code 0 or 4095: where a NaN or an
    unclamped torque would be encoded, since tau_max is the AK80-9's 18 N m
    range itself)."""
    sp = bus_setpoints(path)
    worst = max((abs(t * 36.0 / 4095 - 18.0) for _, t in sp), default=0.0)
    rails = sum(1 for _, t in sp if t in (0, 4095))
    return worst <= TAU_MAX + 0.01 and rails == 0, worst, len(sp)


def standing_throughout(path):
    """Every motor's torque the standing one throughout: at most 3 codes a
    motor (the quantisation's neighbours), all 18 motors seen."""
    codes = {}
    for motor, t in bus_setpoints(path):
        codes.setdefault(motor, set()).add(t)
    counts = sorted(len(c) for c in codes.values())
    return len(codes) == 18 and all(n <= 3 for n in counts), counts


def udp_drops(pid, only=None):
    """Datagrams the kernel dropped at process pid's UDP sockets (a full
    receive buffer: the LCM thread off the CPU on a loaded machine), summed
    from /proc/net/udp's drops column over the sockets pid holds. What the
    daemon never saw it cannot count: with this, every datagram sent is
    either in its counters or here. only: that socket of ours alone."""
    inodes = {str(os.fstat(only.fileno()).st_ino)} if only else set()
    fd_dir = "/proc/%d/fd" % pid
    for fd in [] if only else os.listdir(fd_dir):
        try:
            link = os.readlink(os.path.join(fd_dir, fd))
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    drops = 0
    for table in ("/proc/%d/net/udp" % pid, "/proc/%d/net/udp6" % pid):
        try:
            with open(table) as f:
                next(f)
                for line in f:
                    col = line.split()
                    if col[9] in inodes:
                        drops += int(col[-1])
        except OSError:
            pass
    return drops


def watchdog_pets(srv, seconds):
    """The times of the WATCHDOG=1 notifications on srv for that long."""
    pets, end = [], time.time() + seconds
    while time.time() < end:
        try:
            if b"WATCHDOG=1" in srv.recv(4096):
                pets.append(time.time())
        except socket.timeout:
            pass
    return pets


def watchdog_judged(pets):
    """(stalled, regular, text): a gap over 1.2 s (no pet during the 1.5 s
    stall); every other gap under WATCHDOG_USEC, 0.4 s (systemd fires on a
    longer one; the loop pets at a quarter of it, and the logger thread
    that sends the pets may be late on a loaded machine: 0.28 s seen), with
    a pet before the stall and five or more after it."""
    gaps = [b - a for a, b in zip(pets, pets[1:])]
    if not gaps:
        return False, False, "%d pets" % len(pets)
    at = gaps.index(max(gaps))
    others = gaps[:at] + gaps[at + 1:]
    stalled = len(pets) > 5 and max(gaps) > 1.2
    regular = bool(others) and max(others) < WATCHDOG_S and at >= 1 and len(gaps) - at - 1 >= 5
    return stalled, regular, ("largest gap %.2f s, largest other %.3f s, %d pets before it, %d after"
                              % (max(gaps), max(others) if others else -1, at + 1, len(gaps) - at - 1))


class Daemon:
    def __init__(self, tmp, name, extra="", args=(), env=None, auto_enable=True):
        self.cfg = os.path.join(tmp, name + ".yaml")
        open(self.cfg, "w").write(open(os.path.join(config_dir, "paper-hexapod-ak80.yaml")).read() +
                                  "\ndaemon:\n  auto_enable: %s\n  auto_recover: true\n"
                                  "  sched_priority: 0\n  lock_memory: false\n  lcm_url: \"%s\"\n%s"
                                  % ("true" if auto_enable else "false", LCM_URL, extra))
        self.log = os.path.join(tmp, name + ".candump")
        self.err = open(os.path.join(tmp, name + ".stderr"), "w")
        if STATUS:   # forget the last instance's status: wait for this one's
            STATUS.forget()
        self.p = subprocess.Popen([hexforced, "--config", self.cfg, "--dry-run=" + self.log] + list(args),
                                  stderr=self.err, env=env)

    def stop(self, sig=signal.SIGTERM):
        self.p.send_signal(sig)
        rc = self.p.wait(timeout=15)
        self.err.close()
        return rc


def steady(lc, stop, start_seq, rate=250.0):
    def run():
        seq = start_seq
        while not stop.is_set():
            lc.publish("HEXFORCE_BODY_STATE", state(seq))
            seq += 1
            time.sleep(1.0 / rate)
    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


def main():
    global STATUS
    lc = lcm.LCM(LCM_URL)
    status = STATUS = lcm_netns.StatusWatcher(lc, timeout=max(5.0, timing.WAIT_S))
    tmp = tempfile.mkdtemp(prefix="hexforce-faults-")

    print("-- flood: 10x the loop rate for 3 s, then a burst of 100,000 states")
    d = Daemon(tmp, "flood")
    check(status.wait(lambda s: s.ticks > 0) is not None, "flood: the daemon is up")
    seq, t0, sent = 1, time.time(), 0
    while time.time() - t0 < 3.0:   # 5 kHz
        lc.publish("HEXFORCE_BODY_STATE", state(seq))
        seq += 1
        sent += 1
        time.sleep(0.0002)
    s = status.wait(lambda s: s.state == hexforce.status_t.RUNNING)
    check(s is not None, "flood: RUNNING through %d states in 3 s" % sent)
    pkt = state(seq)
    for k in range(100000):   # as fast as Python goes; the kernel drops what does not fit
        lc.publish("HEXFORCE_BODY_STATE", state(seq + k) if k % 1000 == 0 else pkt)
    seq += 100000
    stop = threading.Event()
    th = steady(lc, stop, seq + 1)
    s = status.wait(lambda s: s.state == hexforce.status_t.RUNNING and s.input_age_us < 100000)
    ok, rejected, pending = accounted(s) if s else (False, 0, 0)
    check(s is not None and d.p.poll() is None, "flood: still RUNNING, fresh input, after the burst")
    check(ok, "flood: %d received = %d used + %d superseded + %d rejected (+%d pending)"
          % (s.inputs_received, s.inputs_used, s.inputs_superseded, rejected, pending) if s else "flood: status")
    check(s is not None and s.ticks > 0 and s.period_us > 0, "flood: the loop kept ticking (%d ticks, %d overruns)"
          % (s.ticks, s.overruns) if s else "flood")
    stop.set()
    th.join()
    check(d.stop() == 0, "flood: SIGTERM, exit 0")
    ok, worst, n = bus_ok(d.log)
    check(ok and n > 100, "flood: %d setpoints on the bus, max |tau| %.2f N m" % (n, worst))

    print("-- raw: truncated, foreign-fingerprint and non-LCM datagrams to the group")
    # the kernel's drop count is part of the judge: it must see drops
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1)
    sink.bind(("127.0.0.1", 0))
    src = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for _ in range(200):
        src.sendto(b"x" * 512, sink.getsockname())
    check(udp_drops(os.getpid(), sink) > 0, "the judge's drop count sees a full socket's drops (%d)"
          % udp_drops(os.getpid(), sink))
    sink.close()
    src.close()
    d = Daemon(tmp, "raw")
    status.wait(lambda s: s.ticks > 0)
    stop = threading.Event()
    th = steady(lc, stop, 1)
    good = state(999999)
    for k in range(200):
        lc.publish("HEXFORCE_BODY_STATE", good[: k % len(good)])            # truncated
        lc.publish("HEXFORCE_BODY_STATE", b"\x12\x34\x56\x78\x9a\xbc\xde\xf0" + good[8:])   # foreign fingerprint
        lc.publish("HEXFORCE_COMMAND", good[: k % 60])                        # garbage commands
        time.sleep(0.002)   # paced, so that the kernel's socket buffer drops none
    raw = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    raw.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
    for k in range(200):
        raw.sendto(os.urandom(k + 1), (GROUP, PORT))                          # not LCM at all
        raw.sendto(struct.pack(">II", 0x4c433032, k) + os.urandom(40), (GROUP, PORT))   # LCM magic, junk
        time.sleep(0.002)
    raw.close()
    s = status.wait(lambda s: s.state == hexforce.status_t.RUNNING and s.commands_rejected >= 190 and
                    dict(zip(s.reject_reason, s.reject_count)).get("malformed", 0) + s.inputs_dropped +
                    udp_drops(d.p.pid) >= 400) or status.latest
    r = dict(zip(s.reject_reason, s.reject_count)) if s else {}
    dropped = udp_drops(d.p.pid)
    check(s is not None and d.p.poll() is None, "raw: still RUNNING")
    # 200 truncated and 200 foreign fingerprints over LCM (the raw junk is
    # mostly ignored by LCM itself: a channel nobody subscribed): at least
    # 400 malformed, less only by what was dropped before the daemon decoded
    # it, by the kernel or from the LCM thread's full ring
    lost = dropped + (s.inputs_dropped if s else 0)
    check(r.get("malformed", 0) + lost >= 400,
          "raw: truncated and foreign packets counted as malformed (%s; dropped before decoding: %d by the "
          "kernel, %d from the LCM thread's ring)" % (r.get("malformed"), dropped, s.inputs_dropped if s else -1))
    check(s is not None and s.commands_rejected >= 190, "raw: garbage commands counted (%s)" % (s.commands_rejected if s else None))
    ok, rejected, pending = accounted(s) if s else (False, 0, 0)
    check(ok, "raw: every input accounted for")
    stop.set()
    th.join()
    check(d.stop() == 0, "raw: exit 0")

    print("-- seq backwards, utime jumps")
    d = Daemon(tmp, "seq")
    status.wait(lambda s: s.ticks > 0)
    for k in range(1, 200):
        lc.publish("HEXFORCE_BODY_STATE", state(1000 + k))
        time.sleep(0.004)
    for k in range(50):
        lc.publish("HEXFORCE_BODY_STATE", state(500 + k))                     # backwards
        lc.publish("HEXFORCE_BODY_STATE", state(2000 + k, utime=(k % 2) * 10 ** 15))   # utime jumps
        time.sleep(0.008)
    s = status.settled(lambda s: dict(zip(s.reject_reason, s.reject_count)).get("seq", 0) >= 45) or status.latest
    r = dict(zip(s.reject_reason, s.reject_count))
    # a loaded machine (the ASan build) may lose a datagram on loopback
    # before the daemon's socket: the accounting below covers what arrived
    check(45 <= r.get("seq", 0) <= 50, "seq: the states going backwards dropped and counted (%s of 50 sent)"
          % r.get("seq"))
    check(s.state == hexforce.status_t.SAFE and "stale" in s.reason or s.state == hexforce.status_t.RUNNING,
          "seq: no fault from them (state %d, %s)" % (s.state, s.reason))
    check(accounted(s)[0], "seq: every input accounted for")
    check(d.stop() == 0, "seq: exit 0")

    print("-- nan: a storm of NaN / Inf states, between valid ones, while RUNNING")
    # RUNNING first, so that the storm meets a loop that sends setpoints;
    # then 2000 non-finite states interleaved with 2000 valid ones (1 kHz)
    # (non-finite input is judged, not staleness: a loaded machine stalled
    # this publisher past the default 50 ms once, and the daemon rightly
    # went SAFE as stale in the storm)
    d = Daemon(tmp, "nan", extra="  input_timeout_ms: %d\n" % timing.BEHAVIOUR_INPUT_TIMEOUT_MS)
    stop = threading.Event()
    th = steady(lc, stop, 1)
    check(status.wait(lambda s: s.state == hexforce.status_t.RUNNING) is not None, "nan: RUNNING standing")
    stop.set()
    th.join()
    with status.lock:
        n0 = len(status.all)
    seq = 10 ** 6
    for k in range(1, 4001):
        bad = [float("nan"), float("inf"), -float("inf")][k % 3]
        if k % 2:
            lc.publish("HEXFORCE_BODY_STATE", state(seq + k))
        else:
            lc.publish("HEXFORCE_BODY_STATE", state(seq + k, load=[0, 0, bad, 0, 0, 0]) if k % 4 else
                       state(seq + k, feet=[[bad, 0, 0]] * 6))
        time.sleep(0.001)
    # counted as they arrive: until the count stops growing (5 statuses)
    s, last = status.latest, -1
    while s is not None and dict(zip(s.reject_reason, s.reject_count)).get("not_finite", 0) != last:
        last = dict(zip(s.reject_reason, s.reject_count)).get("not_finite", 0)
        s = status.later(5)
    s = s or status.latest
    with status.lock:
        during = status.all[n0:]
    r = dict(zip(s.reject_reason, s.reject_count))
    # loopback may drop a datagram at the daemon's socket on a loaded
    # machine (4 of 120 runs lost 0.8 % at most): the kernel counts those,
    # the daemon counts the rest
    dropped = udp_drops(d.p.pid) + s.inputs_dropped
    check(2000 - dropped <= r.get("not_finite", 0) <= 2000,
          "nan: the non-finite states rejected as not_finite (%s of 2000 sent, %d dropped before decoding: "
          "by the kernel at the daemon's sockets or from the LCM thread's ring)" % (r.get("not_finite"), dropped))
    check(accounted(s)[0], "nan: every input accounted for (%d received = %d used + %d superseded + %d rejected)"
          % (s.inputs_received, s.inputs_used, s.inputs_superseded, sum(s.reject_count)))
    # a non-finite state is invalid input: SAFE, naming it, until the next
    # valid one brings it back (auto_recover); nothing else
    away = [x for x in during if x.state != hexforce.status_t.RUNNING]
    check(during and away and all("not finite" in x.reason for x in away) and
          any(x.state == hexforce.status_t.RUNNING for x in during),
          "nan: SAFE only on the non-finite states, naming them, RUNNING again on the valid ones "
          "(%d statuses: %s)" % (len(during), sorted({(x.state, x.reason) for x in during})[:4]))
    check(d.stop() == 0, "nan: exit 0")
    ok, counts = standing_throughout(d.log)
    check(ok, "nan: every motor's torque is the standing one throughout (at most 3 codes each: %s)" % counts)
    ok, worst, n = bus_ok(d.log)
    check(ok and n >= 18 * 1000, "nan: %d setpoints on the bus during and around the storm, every one finite "
          "and within tau_max (max |tau| %.2f N m)" % (n, worst))
    nan_log = d.log

    print("-- stance: degenerate stances (three feet on a line, two, one, none)")
    d = Daemon(tmp, "stance", extra="  input_timeout_ms: 200\n")   # stance, not staleness, is judged
    status.wait(lambda s: s.ticks > 0)
    # one publisher throughout (no gap for the input to go stale); `now` is
    # the stance it sends
    now, stop = [{}], threading.Event()

    def run():
        seq = 1
        while not stop.is_set():
            lc.publish("HEXFORCE_BODY_STATE", state(seq, **now[0]))
            seq += 1
            time.sleep(1.0 / 250)
    th = threading.Thread(target=run, daemon=True)
    th.start()
    check(status.wait(lambda s: s.state == hexforce.status_t.RUNNING) is not None, "stance: RUNNING standing")
    left = [j for j, (hx, hy) in enumerate(HIPS) if hy > 0]
    line = [[hx, hy + 0.2 * (1 if hy > 0 else -1), 0.0] for hx, hy in HIPS]   # y = +-0.45
    too_few = "stance leg%s with a load to carry: the force distribution needs 3 to 6"
    cases = [("three feet on a line", dict(feet=line, mode=[1 if j in left else 0 for j in range(6)]),
              "rank-deficient, rank 5): collinear or coincident feet"),
             ("two feet", dict(mode=[1, 0, 0, 1, 0, 0]), "invalid: 2 " + too_few % "s"),
             ("one foot", dict(mode=[1, 0, 0, 0, 0, 0]), "invalid: 1 " + too_few % ""),
             ("no foot on the ground", dict(mode=[0] * 6), "invalid: 0 " + too_few % "s")]
    infeasible_before = status.latest.infeasible_ticks
    for name, kw, why in cases:
        now[0] = kw
        s = status.wait(lambda s: s.state == hexforce.status_t.SAFE, timeout=2.0)
        check(s is not None and why in s.reason,
              "stance: %s: SAFE (%s)" % (name, s.reason if s else status.latest.reason))
        s = status.later(3) or status.latest   # held there three statuses (0.3 s): SAFE, still running
        check(s.state == hexforce.status_t.SAFE and d.p.poll() is None,
              "stance: %s held 0.3 s: still SAFE, still running" % name)
        now[0] = {}
        s = status.wait(lambda s: s.state == hexforce.status_t.RUNNING, timeout=2.0)
        check(s is not None and d.p.poll() is None, "stance: %s: standing again, RUNNING" % name)
    s = status.wait(lambda s: accounted(s)[0]) or status.latest
    ok, rejected, pending = accounted(s)
    # at least half of the 4 x 0.3 s held at 500 Hz (a slow build overruns)
    check(s.infeasible_ticks - infeasible_before >= 4 * 0.3 * 500 / 2,
          "stance: %d ticks counted infeasible" % (s.infeasible_ticks - infeasible_before))
    check(ok and rejected == 0, "stance: %d received = %d used + %d superseded, none rejected (+%d pending)"
          % (s.inputs_received, s.inputs_used, s.inputs_superseded, pending))
    check(d.stop() == 0, "stance: exit 0")   # while still publishing: no stale at the end
    stop.set()
    th.join()
    ok, worst, n = bus_ok(d.log)
    check(ok and n > 1000, "stance: %d setpoints, max |tau| %.2f N m, none beyond tau_max" % (n, worst))
    err = open(d.err.name).read()
    safe = [l.split("RUNNING -> SAFE: ")[1] for l in err.splitlines() if "RUNNING -> SAFE: " in l]
    check(len(safe) == len(cases), "stance: one SAFE transition per case, nothing else (%s)" % safe)

    print("-- kill: SIGKILL mid-run, then a restart")
    d = Daemon(tmp, "kill1")
    stop = threading.Event()
    th = steady(lc, stop, 1)
    check(status.wait(lambda s: s.state == hexforce.status_t.RUNNING) is not None, "kill: RUNNING")
    d.p.send_signal(signal.SIGKILL)
    d.p.wait()
    d.err.close()
    stop.set()
    th.join()
    # the same robot restarted (as systemd would after the kill), this time
    # without auto_enable: nothing but an enable command may start motors
    d2 = Daemon(tmp, "kill2", auto_enable=False)
    stop = threading.Event()
    th = steady(lc, stop, 10 ** 6)
    status.wait(lambda s: s.inputs_received >= 25)   # a second of input at 250 Hz
    s = status.later(10)                              # and ten statuses on
    check(s is not None and s.state == hexforce.status_t.IDLE, "kill: after the restart IDLE, not RUNNING")
    stop.set()
    th.join()
    d2.stop()
    lines = [l.split()[2] for l in open(d2.log) if len(l.split()) > 2]
    check(lines and all(l.endswith("FFFFFFFFFFFFFFFD") for l in lines) and
          {l.split("#")[0] for l in lines[:18]} == {"001", "002", "003"},
          "kill: the restarted daemon sent only disable frames, to every motor first (%d)" % len(lines))

    print("-- watchdog: a 1.5 s stall")
    sock_dir = tempfile.mkdtemp(prefix="hexforce-wd-")
    path = os.path.join(sock_dir, "notify")
    srv = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    srv.bind(path)
    srv.settimeout(0.1)
    env = dict(os.environ, NOTIFY_SOCKET=path, WATCHDOG_USEC="%d" % round(WATCHDOG_S * 1e6))
    d = Daemon(tmp, "wd", args=["--inject-stall", "500:1500"], env=env)
    pets = watchdog_pets(srv, 4.0)
    stalled, regular, how = watchdog_judged(pets)
    check(stalled, "watchdog: no WATCHDOG=1 during the stall (%s; systemd's 0.4 s watchdog would have fired)"
          % how)
    check(regular, "watchdog: petted every ~0.1 s otherwise (%s)" % how)
    check(d.stop() == 0, "watchdog: exit 0")
    stalled_pets = pets

    print("-- negative controls: each judge above fails a known defect")
    # the same daemon without the stall: the stall check must not pass a
    # loop that never stopped petting
    d = Daemon(tmp, "wd-nostall", env=env)
    pets = watchdog_pets(srv, 2.5)
    srv.close()
    check(d.stop() == 0 and len(pets) > 5 and not watchdog_judged(pets)[0],
          "negative control: no stall injected, the stall check fails (%s)" % watchdog_judged(pets)[2])
    # the stalled run's pets with the petting stopped for a watchdog
    # interval more, two pets after the stall: the regular check must fail it
    gaps = [y - x for x, y in zip(stalled_pets, stalled_pets[1:])]
    j = gaps.index(max(gaps)) + 3 if gaps else 0
    late = stalled_pets[:j] + [t + WATCHDOG_S for t in stalled_pets[j:]]
    check(gaps and not watchdog_judged(late)[1],
          "negative control: a gap of one watchdog interval more outside the stall fails the regular check (%s)"
          % watchdog_judged(late)[2])
    # the NaN storm's bus log with one setpoint added on the frame's rail
    # (where a NaN torque encodes), and with one motor's torque moving
    # (three more codes): bus_ok and the standing check must fail them
    frames = [l for l in open(nan_log).read().splitlines() if len(l.split()) > 2]
    p = next(l.split() for l in frames if not l.split()[2].split("#")[1].startswith("FFFFFFFFFFFFFF"))
    cid, data = p[2].split("#")
    code = mit_fields(bytes.fromhex(data))[4]   # the raw torque: bytes 6 (low nibble) and 7

    def with_code(c):
        return " ".join(p[:2] + ["%s#%s%X%02X" % (cid, data[:13], c >> 8, c & 0xFF)])
    railed, moved = os.path.join(tmp, "nan-railed.candump"), os.path.join(tmp, "nan-moved.candump")
    open(railed, "w").write("\n".join(frames + [with_code(0xFFF)]) + "\n")
    open(moved, "w").write("\n".join(frames + [with_code((code + k) % 4095) for k in (40, 41, 42)]) + "\n")
    check(bus_ok(nan_log)[0] and not bus_ok(railed)[0],
          "negative control: a setpoint on the rail (a NaN's code) fails bus_ok")
    check(not standing_throughout(moved)[0], "negative control: one motor's torque moving during the storm "
          "fails the standing check (%s)" % standing_throughout(moved)[1])

    status.stop = True
    finish()


main()
