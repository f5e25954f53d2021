#!/usr/bin/env python3
"""Integration (CTest label `integration`): hexforced on vcan, fed by
hexforce-replay (which answers as the drives and records the bus), inside a
network namespace of this test's own with its own can0..can5 and lo.
Judged by the bus and the daemon's log:

  crawl        one gait cycle: every check of the verifier passes
  stand        six legs standing (the exact QP every tick): every check passes
  literal      the paper's literal limits: SAFE with reason infeasible, damping
  stale        the input stops mid-cycle: SAFE (stale), damping, and back
  estop        an e-stop mid-cycle: only disable frames after it, latched
  silent       a motor stops answering: SAFE naming it, damping
  cia402       the crawl on CiA 402 drives: the enable state machine, torques
               within limits, every drive every tick, >= 95 % of the ticks
               judged (equilibrium at the drives' reported positions reported)
  cia402-faults  a CiA 402 node that drops to fault (reset and back), and one
               whose heartbeat and PDOs stop
  robstride    the crawl on RobStride drives (29-bit frames), and on a robot
               with RobStride femurs and knees and MIT (legs 1-3) or Damiao
               (legs 4-6) hips on each bus
  robstride-faults  a RobStride drive that reports a fault (one clearing
               stop for one CLEAR_FAULT, and back), and one that stops answering
  damiao       the crawl on Damiao drives (MIT frames, a master id each,
               brought up through their registers)
  damiao-faults  a Damiao drive that reports a fault (one clear-error for
               one CLEAR_FAULT, and back), and one that stops answering
  bus          an interface goes down and comes back: SAFE, then RUNNING

Needs root and vcan: scripts/test runs it natively or in tests/vm. In the VM
(HEXFORCE_IN_VM=1, a TCG guest that stalls now and then) the daemon's
timeouts are raised (tests/lib/hftest/timing.py holds every margin): behaviour, not
timing. The verifier judges every tick: RUNNING from the enable to the
crawl's end, except in the windows each run's injected fault declares.

Usage: test_integration.py BUILD_DIR SOURCE_DIR [SCENARIO...]
HEXFORCE_KEEP_LOGS=DIR keeps every run's config, daemon log and candump in
a directory under DIR (otherwise they are kept only on failure: in the VM,
under BUILD_DIR/test-logs, since the guest's /tmp is gone when it stops)."""
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

build, src = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
only = sys.argv[3:]
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
import hftest.netns as lcm_netns  # noqa: E402
from hftest import timing  # noqa: E402

lcm_netns.enter(build, with_lcm=False)   # replay and daemon speak LCM; this script does not
in_vm = timing.IN_VM
if shutil.which("modprobe"):   # the VM loads vcan itself
    subprocess.run(["modprobe", "vcan"], capture_output=True)
IFS = ["can%d" % i for i in range(6)]
for n in IFS:
    subprocess.run(["ip", "link", "add", "dev", n, "type", "vcan"], check=True)
    subprocess.run(["ip", "link", "set", n, "up"], check=True)

from hftest import check, failures, finish, passes  # noqa: E402,F401
from hftest.frames import mit_fields  # noqa: E402




RATE = timing.RATE_HZ
GAP_MS = timing.GAP_MS


def config(tmp, name, base="paper-hexapod-ak80.yaml", extra=""):
    path = os.path.join(tmp, name + ".yaml")
    text = open(os.path.join(src, "config", base)).read()
    key = os.path.join(tmp, name + ".key")
    if not os.path.exists(key):
        subprocess.run([os.path.join(build, "hexforce-command"), "--new-key", key], check=True,
                       capture_output=True)
    text += "\ndaemon:\n  rate_hz: %d\n  sched_priority: 50\n  command_key: \"%s\"\n" % (RATE, key)
    if in_vm:
        # heartbeats: the emulator's 10 Hz ones stall with the guest (1 s seen)
        text += timing.VM_DAEMON_TIMEOUTS
    open(path, "w").write(text + extra)
    return path


NOT_PLAYED = "hexforce-replay: not played as declared:"


def run(tmp, name, args, base="paper-hexapod-ak80.yaml", extra="", during=None, cycles="0.6"):
    """hexforced + hexforce-replay; returns (replay rc, replay stdout, daemon log, bus file).
    A run the player could not play as declared (it stalled through a whole
    phase of the gait, or a pause too late for the daemon's return: the
    TCG guest stalls now and then, daemon and player alike) judges nothing
    the scenario asked for: it is played once more, and says so. A second
    such run is judged as it is (its checks then fail on what is missing)."""
    got = run_once(tmp, name, args, base, extra, during, cycles)
    why = [l for l in got[1].splitlines() if l.startswith(NOT_PLAYED)]
    if why:
        late = [l for l in got[1].splitlines() if l.startswith("hexforce-replay: the player woke late")]
        print("note %s: played once more, the first run was %s%s" % (
            name, why[0][len(NOT_PLAYED):].strip(), (" (%s)" % late[0][len("hexforce-replay: "):]) if late else ""))
        got = run_once(tmp, name, args, base, extra, during, cycles)
    return got


def run_once(tmp, name, args, base, extra, during, cycles):
    cfg = config(tmp, name, base, extra)
    bus = os.path.join(tmp, name + ".candump")
    err = open(os.path.join(tmp, name + ".log"), "w")
    d = subprocess.Popen([os.path.join(build, "hexforced"), "--config", cfg], stderr=err)
    # until its loop starts (it logs the line just before READY=1): in the
    # VM, mlockall faulting in every library over 9p can take seconds
    # (the replay then waits for RUNNING itself, repeating its ENABLE)
    end = time.time() + timing.START_S
    while time.time() < end and d.poll() is None and \
            not re.search(r"hexforced [^:]+: \d+ bus\(es\)", open(err.name).read()):
        time.sleep(0.05)
    cmd = [os.path.join(build, "hexforce-replay"), "--config", cfg, "--rate", str(RATE),
           "--cycles", cycles, "--enable", "--command-key", os.path.join(tmp, name + ".key"),
           "--emulate", "--warmup", "1", "--record", bus,
           "--verify", "--max-gap-ms", str(GAP_MS), "--recover-s", str(timing.RECOVER_S)] + args
    th = None
    if during:
        th = threading.Thread(target=during, daemon=True)
        th.start()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if th:
        th.join()
    d.send_signal(signal.SIGTERM)
    rc = d.wait(timeout=10)
    err.close()
    log = open(err.name).read()
    check(rc == 0, "%s: hexforced exits 0 on SIGTERM" % name)
    # the verifier's report, then its notes and the player's (stderr)
    return r.returncode, r.stdout + r.stderr, log, bus


def bus_kinds(bus):
    """The daemon's frames in time order: 'cmd', 'fc', 'fd' (replies skipped)."""
    out = []
    for line in open(bus):
        p = line.split()
        if len(p) < 3:
            continue
        cid, data = p[2].split("#")
        if not 1 <= int(cid, 16) <= 3:
            continue
        out.append((float(p[0].strip("()")),
                    "fc" if data.endswith("FFFFFFFFFFFFFC") and data.startswith("FFFFFFFF") else
                    "fd" if data.startswith("FFFFFFFFFFFFFF") else "cmd", data))
    out.sort()
    return [(k, d) for _, k, d in out]


def failed_lines(out, log=None):
    """The verifier's first FAIL lines, to name what failed; with the
    daemon's log, the transitions out of RUNNING it logged (why)."""
    lines = [l.strip() for l in out.splitlines() if l.strip().startswith("FAIL")][:3]
    if lines:   # the player's and verifier's notes (stderr): drops, stretches out of RUNNING
        lines += [l.strip() for l in out.splitlines() if l.startswith("hexforce-replay:")][:4]
    if lines and log:   # the daemon's transitions, faults and lost frames
        lines += ["daemon: " + l.split("hexforced: ", 1)[-1] for l in log.splitlines()
                  if re.search(r"RUNNING -> |fault (raised|cleared)|queue full|dropped|overflow", l)][:6]
    return (": " + "; ".join(lines)) if lines else ""


def golden(out, key):
    m = re.search(r"^golden: %s (\S+)$" % key, out, re.M)
    return float(m.group(1)) if m else None


def safe_while_played(out, log):
    """The daemon's state in the last status the player heard (at the play's
    end), and the "-> SAFE: joint" transitions of the log at or before that
    status's tick. Once the play is over the drives are no longer emulated
    while the replay verifies (over a second in a loaded guest, past the
    motor timeout), so a drive "silent" after it is the world gone, not a
    fault of the daemon's."""
    m = re.search(r"^hexforced \(last status\): (\w+) .*?; (\d+) ticks, ", out, re.M)
    if not m:
        return "unknown (no status line)", []
    end = int(m.group(2))
    safe = [int(t) for t in re.findall(r"-> SAFE: joint [^\n]*\(tick (\d+)\)", log)]
    return m.group(1), [t for t in safe if t <= end]


def is_damping(data, kd=1.0):
    _, _, kp, kdu, t = mit_fields(bytes.fromhex(data))
    return kp == 0 and abs(kdu * 5.0 / 4095 - kd) < 0.002 and t in (2047, 2048)




def whole_bus_decodes(bus, dbc, kinds, what):
    """Every frame of the recording (the daemon's and the drives' answers)
    decodes with the project's DBC (cantools, the venv test_dbc made), and
    each kind named is there."""
    py = os.path.join(build, "dbc-venv", "bin", "python")
    r = subprocess.run([py, os.path.join(src, "tests", "lib", "dbc_decode.py"), os.path.join(build, dbc), bus],
                       capture_output=True, text=True, timeout=300)
    got = dict(kv.split("=", 1) for kv in r.stdout.split() if re.match(r"^[A-Za-z_][A-Za-z0-9_]*=\d+$", kv))
    check(r.returncode == 0 and got.get("bad") == "0" and all(int(got.get(k, "0")) > 0 for k in kinds),
          "%s: every frame of the recording decodes with %s, the drives' replies among them (%s)"
          % (what, dbc, (r.stdout + r.stderr).strip()[-240:]))


def cia402_judged_enough(out):
    """The 95 % rules of a cia402 verify's output, as (ok, text) pairs:
    torques judged on 95 % of the ticks from the enable to the crawl's end,
    and as many paired with the daemon's answers (the frames carry torques
    alone: each tick is paired with the daemon's own account of it, the
    body state it answered and the torques and gains it sent, and judged at
    that state's angles, within the quantisation, as an MIT tick is)."""
    judged, in_crawl = golden(out, "crawl_judged") or 0, golden(out, "crawl_ticks") or 0
    paired = re.search(r"torque-only ticks\s+(\d+) paired with the daemon's answers \(of (\d+) read\), "
                       r"(\d+) unpaired", out)
    return [(in_crawl > 100 and judged >= 0.95 * in_crawl,
             "torques judged on %d of the %d ticks from the enable to the crawl's end (>= 95 %%)" % (judged, in_crawl)),
            (paired is not None and int(paired.group(1)) >= 0.95 * max(in_crawl, 1),
             "ticks paired with the daemon's answers (%s)" % (paired.group(0) if paired else "no such line"))]


def robstride_negative_control(tmp, name, bus):
    """The RobStride run's recording, verified again with every motion
    frame's torque 1 % high (the 16-bit field in the identifier's bits
    23..8, about its zero 0x7FFF): the verifier decodes the torque where
    the protocol puts it, and this must fail equilibrium."""
    cfg = os.path.join(tmp, name + ".yaml")

    def scaled(line):
        p = line.split()
        if len(p) < 3 or len(p[2].split("#")[0]) != 8 or not p[2].startswith("01"):
            return line
        cid, data = p[2].split("#")
        i = int(cid, 16)
        u = (i >> 8) & 0xFFFF
        u = max(0, min(0xFFFF, 0x7FFF + int(round((u - 0x7FFF) * 1.01))))
        return "%s %s %08X#%s" % (p[0], p[1], (i & ~0xFFFF00) | u << 8, data)

    path = os.path.join(tmp, name + "-negative.candump")
    open(path, "w").write("\n".join(scaled(l) for l in open(bus).read().splitlines()) + "\n")
    r = subprocess.run([os.path.join(build, "hexforce-replay"), "--config", cfg, "--rate", str(RATE),
                        "--cycles", "0.5", "--verify-log", path, "--max-gap-ms", str(GAP_MS)],
                       capture_output=True, text=True, timeout=120)
    check(r.returncode == 1 and "equilibrium" in r.stdout,
          "%s negative control, every torque 1 %% high in the identifiers: verify fails (%s)"
          % (name, failed_lines(r.stdout)[2:] or "rc %d" % r.returncode))


def damiao_negative_control(tmp, bus):
    """The Damiao run's recording, verified again with every MIT command's
    torque (its 12 bits in d[6..7], about its zero 2047.5) 3 % high: the
    verifier decodes the torque where the protocol puts it, and this must
    fail equilibrium. (3 %: a 12-bit step over +-54 N m is 0.026 N m, the
    crawl's smallest torques a few of them.)"""
    cfg = os.path.join(tmp, "damiao.yaml")

    def scaled(line):
        p = line.split()
        if len(p) < 3 or len(p[2].split("#")[0]) != 3:
            return line
        cid, data = p[2].split("#")
        if int(cid, 16) not in (1, 2, 3) or len(data) != 16 or data.startswith("FFFFFFFFFFFFFF"):
            return line
        raw = bytes.fromhex(data)
        t = (raw[6] & 0xF) << 8 | raw[7]
        t = max(0, min(0xFFF, int(round(2047.5 + (t - 2047.5) * 1.03))))
        raw = raw[:6] + bytes([(raw[6] & 0xF0) | t >> 8, t & 0xFF])
        return "%s %s %s#%s" % (p[0], p[1], cid, raw.hex().upper())

    path = os.path.join(tmp, "damiao-negative.candump")
    open(path, "w").write("\n".join(scaled(l) for l in open(bus).read().splitlines()) + "\n")
    r = subprocess.run([os.path.join(build, "hexforce-replay"), "--config", cfg, "--rate", str(RATE),
                        "--cycles", "0.5", "--verify-log", path, "--max-gap-ms", str(GAP_MS)],
                       capture_output=True, text=True, timeout=120)
    check(r.returncode == 1 and "equilibrium" in r.stdout,
          "damiao negative control, every torque 3 %% high in the commands: verify fails (%s)"
          % (failed_lines(r.stdout)[2:] or "rc %d" % r.returncode))


def drive_fault_and_silence(tmp, case, tag, base, error_text, error_name, is_clear, clear_name, to_silent,
                            silent_ok):
    """A drive-fault case (robstride-faults, damiao-faults): joint 3.2's
    drive reports a fault 1 s in (SAFE naming it, latched; one clearing
    frame, `is_clear` of a candump line's fields, for the one signed
    CLEAR_FAULT; RUNNING from its tick on), then joint 4.2's drive stops
    answering (SAFE naming it; its last 50 commands, `to_silent`, each
    `silent_ok`: no torque, no Kp)."""
    rc, out, log, bus = run(tmp, tag + "fault", ["--fault-at", "3.2:1.0", "--clear-fault-at", "1.5"], base=base,
                            extra="  auto_recover: true\n", cycles="0.6")
    m7 = re.search(r"RUNNING -> SAFE: (joint 3\.2 \(leg 3 femur, can2\)[^\n]*)", log)
    check(m7 is not None and error_text in m7.group(1) and "latched" in m7.group(1),
          "%s: SAFE naming joint 3.2's %s, latched (%s)"
          % (case, error_name, m7.group(1) if m7 else re.findall(r"RUNNING -> SAFE: [^\n]*", log)))
    lines = [l.split() for l in open(bus) if len(l.split()) > 2]
    clears = [l[2] for l in lines if is_clear(l)]
    check(len(clears) == 1, "%s: exactly one %s to it, for the one CLEAR_FAULT (%d)" % (case, clear_name, len(clears)))
    # the clearing frames go out in the CLEAR_FAULT's tick, so RUNNING comes
    # in that tick (logged just before the reset's line) or later
    cleared = re.search(r"clear_fault \(hexforce-replay: fault cleared\): 1 latched drive fault\(s\) "
                        r"cleared, a fault reset sent to 1 \(joint 3\.2\) \(tick (\d+)\)", log)
    recovered = re.search(r"SAFE -> RUNNING: auto_recover[^\n]*\(tick (\d+)\)", log[m7.end():] if m7 else "")
    check(cleared is not None and recovered is not None and int(recovered.group(1)) >= int(cleared.group(1)),
          "%s: SAFE until the signed CLEAR_FAULT, RUNNING from its tick on (%s)"
          % (case, re.findall(r"(?:-> [A-Z]+|clear_fault \()[^\n]*", log)[-6:]))
    rc, out, log, bus = run(tmp, tag + "silent", ["--mute-at", "4.2:1.0"], base=base, cycles=timing.MUTE_CYCLES)
    named = re.search(r"(RUNNING -> SAFE|fault raised in state SAFE): joint 4\.2 \(leg 4 femur, "
                      r"can3\) (silent|never)", log)
    check(named is not None, "%s: SAFE naming joint 4.2 once its feedback stops (%s)"
          % (case, re.findall(r"(?:-> [A-Z]+|fault raised in state [A-Z]+): [^\n]*", log)[:6]))
    lines = [l.split() for l in open(bus) if len(l.split()) > 2]
    last = [l[2] for l in lines if to_silent(l)][-50:]
    check(last and all(silent_ok(f) for f in last),
          "%s: no torque and no Kp to the silent drive at the end (%d frames)" % (case, len(last)))


def cia402_negative_controls(tmp, bus):
    """The cia402 run's recording, verified again with a known defect in
    it: every torque 0.3 % high in the frames and in the daemon's answers
    alike (a daemon that computes them wrong and says so), one stance leg
    reported as swinging, and no answers at all; each must fail, by name."""
    cfg = os.path.join(tmp, "cia402.yaml")
    answers = open(bus + ".answers").read().splitlines()

    def rpdo_scaled(line):
        p = line.split()
        if len(p) < 3:
            return line
        cid, data = p[2].split("#")
        if not (0x201 <= int(cid, 16) <= 0x27F) or len(data) < 8:
            return line
        raw = int.from_bytes(bytes.fromhex(data[4:8]), "little", signed=True)
        raw = max(-32768, min(32767, int(round(raw * 1.003))))
        return "%s %s %s#%s%s%s" % (p[0], p[1], cid, data[:4], raw.to_bytes(2, "little", signed=True).hex().upper(),
                                    data[8:])

    def answer_scaled(line, factor, swing_leg=None):
        if line.startswith("#"):
            return line
        v = line.split()
        tau = ["%.9g" % (float(x) * factor) for x in v[2:20]]
        kp = v[20:38]
        if swing_leg is not None and all(float(k) == 0 for k in kp[3 * swing_leg:3 * swing_leg + 3]):
            kp[3 * swing_leg] = "30"
        return " ".join(v[:2] + tau + kp)

    frames = open(bus).read().splitlines()

    def one_not_operating(lines):
        """One drive told, for one tick mid-run, to switch on rather than to
        operate (controlword 0x0007): a tick out of RUNNING, named by joint."""
        rpdo = [k for k, l in enumerate(lines) if len(l.split()) > 2 and l.split()[2][:2] == "20"
                and l.split()[2].split("#")[1][:4] == "0F00"]
        k = rpdo[len(rpdo) // 2]
        p = lines[k].split()
        cid, data = p[2].split("#")
        out = list(lines)
        out[k] = "%s %s %s#0700%s" % (p[0], p[1], cid, data[4:])
        return out

    cases = [("every torque 0.3 % high", [rpdo_scaled(l) for l in frames], [answer_scaled(l, 1.003) for l in answers],
              "equilibrium:"),
             ("leg 1 said to swing where it stands", frames, [answer_scaled(l, 1.0, 0) for l in answers],
              "swing setpoints while the scenario has the leg"),
             ("no answers file", frames, None, "no answers file"),
             ("one drive told to switch on, not to operate, for a tick", one_not_operating(frames), answers,
              "not told to operate) from crawl time"),
             # every other answer lost (a listener that keeps up half the
             # time): what is paired passes, the 95 % rules must not
             ("half the answers lost", frames, [l for k, l in enumerate(answers) if l.startswith("#") or k % 2],
              None)]
    for what, fr, an, want in cases:
        path = os.path.join(tmp, "cia402-negative.candump")
        open(path, "w").write("\n".join(fr) + "\n")
        args = [os.path.join(build, "hexforce-replay"), "--config", cfg, "--rate", str(RATE),
                "--cycles", "0.5", "--verify-log", path, "--max-gap-ms", str(GAP_MS)]
        if an is not None:
            open(path + ".answers", "w").write("\n".join(an) + "\n")
            args += ["--answers", path + ".answers"]
        r = subprocess.run(args, capture_output=True, text=True, timeout=120)
        if want is None:
            rules = cia402_judged_enough(r.stdout)
            check(not all(ok for ok, _ in rules), "cia402 negative control, %s: the 95 %% rules fail it (%s)"
                  % (what, "; ".join(t for ok, t in rules if not ok) or "both passed"))
            continue
        check(r.returncode == 1 and want in r.stdout,
              "cia402 negative control, %s: verify fails (%s)" % (what, failed_lines(r.stdout)[2:] or
                                                                  "rc %d" % r.returncode))


def main():
    keep = os.environ.get("HEXFORCE_KEEP_LOGS")
    tmp = tempfile.mkdtemp(prefix="hexforce-int-", dir=keep or None)
    scen = os.path.join(src, "sim_replay", "scenarios")
    want = lambda n: not only or n in only  # noqa: E731
    try:
        if want("crawl"):
            print("-- crawl: one gait cycle")
            rc, out, log, bus = run(tmp, "crawl", ["--scenario", os.path.join(scen, "paper-crawl.yaml")], cycles="1")
            check(rc == 0 and "verify: all checks passed" in out,
                  "crawl: every check passed (%s checks, equilibrium error %s N)%s"
                  % (re.search(r"checks\s+(.*)", out).group(1) if "checks" in out else "?",
                     golden(out, "max_force_err"), failed_lines(out, log)))
            # one cycle: tripod, double support, tripod, double support
            check((golden(out, "switches") or 0) >= 3, "crawl: the phase switches were seen (%d of the cycle's 3)"
                  % (golden(out, "switches") or 0))
            whole_bus_decodes(bus, "hexforce-mit-ak80-9.dbc", ["MIT_CMD", "MIT_REPLY"], "crawl")
        if want("stand"):
            print("-- stand: six legs, the exact QP")
            rc, out, log, bus = run(tmp, "stand", ["--scenario", os.path.join(scen, "paper-stand.yaml")])
            check(rc == 0 and "verify: all checks passed" in out,
                  "stand: every check passed%s" % failed_lines(out, log))
            check(golden(out, "min_loaded_legs") == 6 and golden(out, "max_loaded_legs") == 6,
                  "stand: six legs loaded in every tick")
        if want("literal"):
            print("-- literal: the paper's literal parameters (tau_max 10 N m)")
            rc, out, log, bus = run(tmp, "literal", [], base="paper-hexapod.yaml", cycles="0.3")
            check(re.search(r"RUNNING -> SAFE: infeasible for \d+ ticks", log) is not None,
                  "literal: SAFE with reason infeasible")
            kinds = bus_kinds(bus)
            cmds = [d for k, d in kinds if k == "cmd"]
            check(len(cmds) > 100 and all(is_damping(d) for d in cmds[-100:]),
                  "literal: damping on the bus (%d setpoints, the last 100 damping)" % len(cmds))
            check(golden(out, "loaded_ticks") == 0, "literal: no tick with forces reached the bus")
        if want("stale"):
            print("-- stale: the input stops mid-cycle (%s s), longer than the input timeout" % timing.STALE_PAUSE)
            rc, out, log, bus = run(tmp, "stale", ["--pause-at", timing.STALE_PAUSE], extra="  auto_recover: true\n",
                                    cycles=timing.STALE_CYCLES)
            check("RUNNING -> SAFE: stale input" in log, "stale: SAFE with reason stale input")
            check("SAFE -> RUNNING: auto_recover" in log, "stale: back to RUNNING when input returns")
            check((golden(out, "damping_ticks") or 0) > 10, "stale: damping ticks on the bus (%s)" % golden(out, "damping_ticks"))
            check(rc == 0, "stale: every other check passed %s" % re.findall(r"FAIL .*", out)[:3])
        if want("estop"):
            print("-- estop: an e-stop mid-cycle")
            rc, out, log, bus = run(tmp, "estop", ["--estop-at", "1.0"], cycles="0.5")
            check("-> ESTOP: estop command" in log, "estop: ESTOP on the command")
            kinds = [k for k, _ in bus_kinds(bus)]
            last_cmd = max(i for i, k in enumerate(kinds) if k == "cmd")
            first_fd_after = next((i for i in range(last_cmd, len(kinds)) if kinds[i] == "fd"), None)
            check(first_fd_after is not None and all(k == "fd" for k in kinds[last_cmd + 1:]),
                  "estop: after it only disable frames (%d of them)" % (len(kinds) - last_cmd - 1))
            check("-> ESTOP" in log and re.search(r"ESTOP -> (RUNNING|SAFE)", log) is None,
                  "estop: latched until shutdown")
        if want("silent"):
            print("-- silent: joint 2.2 (motor 4) stops answering")
            rc, out, log, bus = run(tmp, "silent", ["--mute-at", "2.2:1.0"], cycles=timing.MUTE_CYCLES)
            check(re.search(r"RUNNING -> SAFE: joint 2\.2 \(leg 2 femur, can1\) (silent|never)", log) is not None,
                  "silent: SAFE naming joint 2.2 (leg 2 femur, can1)")
            cmds = [d for k, d in bus_kinds(bus) if k == "cmd"]
            check(all(is_damping(d) for d in cmds[-90:]), "silent: damping to every motor at the end")
        if want("cia402"):
            print("-- cia402: the crawl with CiA 402 drives (emulated: NMT, SDO, statusword, PDOs)")
            rc, out, log, bus = run(tmp, "cia402", [], base="paper-hexapod-cia402.yaml", cycles="0.5")
            state, safe = safe_while_played(out, log)
            check("IDLE -> RUNNING" in log and state == "RUNNING" and not safe,
                  "cia402: RUNNING to the play's end, every drive answering (last status %s%s)" % (
                      state, "" if not safe else "; %s" % re.findall(r"-> [A-Z]+: [^\n]*", log)[:4]))
            frames = [l.split()[2] for l in open(bus) if len(l.split()) > 2]
            sw = [f for f in frames if f[:1] == "1" and f[1:3] in ("81", "82", "83")]
            check(any(f.split("#")[1][:4] == "2700" for f in sw),
                  "cia402: the drives reached operation enabled (statusword 0x0027)")
            torques = [f for f in frames if f[:1] == "2" and f[1:3] in ("01", "02", "03") and f.endswith("#") is False]
            nonzero = [f for f in torques if f.split("#")[1][4:8] != "0000"]
            check(len(nonzero) > 100, "cia402: torque setpoints on the bus (%d non-zero RPDO1)" % len(nonzero))
            # held to none, as the MIT runs: the "split ticks" of earlier
            # loaded runs (up to 5 of 611) were the recording's ragged end,
            # which the verifier failed because the late recorder's answers,
            # stamped after the daemon's last frame it heard, stretched what
            # it took the recording to cover (test_replay_golden has it)
            inc = golden(out, "incomplete_ticks")
            inc = -1 if inc is None else int(inc)   # -1: the verifier said nothing
            ticks_seen = golden(out, "crawl_ticks") or 0
            check(inc == 0, "cia402: every drive commanded every tick (%d without every setpoint, of %d)%s"
                  % (inc, ticks_seen, "" if inc == 0 else "\n       " + "\n       ".join(
                      [l for l in out.splitlines() if "hexforce-replay:" in l or "without joint" in l][:12])))
            tau = golden(out, "max_tau_ratio")
            check(tau is not None and tau <= 1.0, "cia402: no torque beyond tau_max (%s)" % tau)
            for ok, what in cia402_judged_enough(out):
                check(ok, "cia402: " + what)
            m = re.search(r"largest error / its bound\s+(\S+)", out)
            check(rc == 0, "cia402: equilibrium, friction and continuity on every judged tick (largest error / "
                  "its bound %s)%s" % (m.group(1) if m else "?", failed_lines(out, log)))
            cia402_negative_controls(tmp, bus)
            whole_bus_decodes(bus, "hexforce-cia402.dbc", ["RPDO1", "TPDO1", "TPDO2", "SYNC", "HEARTBEAT", "SDO_TX"],
                              "cia402")
        if want("cia402-faults"):
            print("-- cia402-faults: a node that drops to fault, then one whose heartbeat and PDOs stop")
            # the drive fault latches (issue 11): auto_recover does not
            # cover it, and no fault reset goes out until the signed
            # CLEAR_FAULT at 1.5 s, which sends exactly one
            rc, out, log, bus = run(tmp, "cia402f", ["--fault-at", "3.2:1.0", "--clear-fault-at", "1.5"],
                                    base="paper-hexapod-cia402.yaml",
                                    extra="  auto_recover: true\n", cycles="0.6")
            m7 = re.search(r"RUNNING -> SAFE: (joint 3\.2 \(leg 3 femur, can2\)[^\n]*)", log)
            check(m7 is not None and "CiA 402 fault" in m7.group(1) and "latched" in m7.group(1),
                  "cia402-faults: SAFE naming joint 3.2's fault, latched (%s)" % (m7.group(1) if m7 else
                                                                             re.findall(r"RUNNING -> SAFE: [^\n]*", log)))
            frames = [l.split()[2] for l in open(bus) if len(l.split()) > 2]
            resets = [f for f in frames if f.startswith("202#") and int(f.split("#")[1][:2], 16) & 0x80]
            check(len(resets) == 1, "cia402-faults: exactly one fault reset (controlword bit 7) to it, "
                  "for the one CLEAR_FAULT (%d)" % len(resets))
            cleared = log.find("clear_fault (hexforce-replay: fault cleared): 1 latched drive fault(s) cleared, "
                               "a fault reset sent to 1 (joint 3.2)")
            recovered = log.find("SAFE -> RUNNING: auto_recover", m7.start() if m7 else 0)
            check(cleared >= 0 and recovered > cleared,
                  "cia402-faults: SAFE until the signed CLEAR_FAULT, RUNNING after it%s"
                  % ("" if cleared >= 0 and recovered > cleared else
                     " (%s)" % re.findall(r"(?:-> [A-Z]+|fault [a-z]+(?: in state [A-Z]+)?|clear_fault)[^\n]*", log)[-6:]))
            rc, out, log, bus = run(tmp, "cia402s", ["--mute-at", "4.2:1.0"], base="paper-hexapod-cia402.yaml",
                                    cycles=timing.MUTE_CYCLES)
            # named by the transition, or, if something else (a TCG stall)
            # had already made it SAFE, by a fault raised in SAFE
            # its PDOs and its heartbeat stop: either names it (in a slow guest
            # the heartbeat's timeout can come first if a stall had already made it SAFE)
            named = re.search(r"(RUNNING -> SAFE|fault raised in state SAFE): joint 4\.2 \(leg 4 femur, "
                              r"can3\) (silent|never|heartbeat missing)", log)
            check(named is not None and re.search(r"RUNNING -> SAFE", log) is not None,
                  "cia402-faults: SAFE naming joint 4.2 once its heartbeat and PDOs stop (%s)"
                  % re.findall(r"(?:-> [A-Z]+|fault raised in state [A-Z]+): [^\n]*", log)[:6])
            cmds = [l.split()[2] for l in open(bus) if len(l.split()) > 2 and l.split()[2][:2] == "20"]
            check(cmds and all(c.split("#")[1][4:8] in ("0000",) for c in cmds[-36:]),
                  "cia402-faults: no torque to any node at the end (%d RPDO1 checked)" % min(36, len(cmds)))
        if want("robstride"):
            print("-- robstride: the crawl on RobStride drives (29-bit frames), and on a robot mixing them with MIT")
            for name, base in (("robstride", "paper-hexapod-robstride.yaml"), ("mixed", "paper-hexapod-mixed.yaml")):
                rc, out, log, bus = run(tmp, name, [], base=base, cycles="0.5")
                state, safe = safe_while_played(out, log)
                check("IDLE -> RUNNING" in log and state == "RUNNING" and not safe,
                      "%s: RUNNING to the play's end, every drive answering (last status %s%s)" % (
                          name, state, "" if not safe else "; %s" % re.findall(r"-> [A-Z]+: [^\n]*", log)[:4]))
                lines = [l.split() for l in open(bus) if len(l.split()) > 2]
                ext = [(l[1], l[2]) for l in lines if len(l[2].split("#")[0]) == 8]
                motion = [f for _, f in ext if f[:2] == "01"]
                feedback = [f for _, f in ext if f[:2] == "02"]
                running = [f for f in feedback if int(f[2:4], 16) >> 6 == 2]
                check(len(motion) > 100 and len(running) > 100,
                      "%s: motion frames on the bus (%d) and feedback from running drives (%d of %d)"
                      % (name, len(motion), len(running), len(feedback)))
                if name == "mixed":
                    both = {i for i, f in ext} & {l[1] for l in lines if len(l[2].split("#")[0]) == 3}
                    check(len(both) == 6, "mixed: 11-bit (MIT or Damiao) frames and 29-bit RobStride frames on each of "
                          "the six buses (%s)" % sorted(both))
                inc = golden(out, "incomplete_ticks")
                check(inc == 0, "%s: every drive commanded every tick (%s without every setpoint)" % (name, inc))
                tau = golden(out, "max_tau_ratio")
                check(tau is not None and tau <= 1.0, "%s: no torque beyond tau_max (%s)" % (name, tau))
                judged = golden(out, "crawl_ticks") or 0
                check(rc == 0 and judged > 100, "%s: equilibrium, friction and continuity on every judged tick "
                      "(%d)%s" % (name, judged, failed_lines(out, log)))
                robstride_negative_control(tmp, name, bus)
        if want("robstride-faults"):
            print("-- robstride-faults: a drive that reports a fault, then one that stops answering")
            drive_fault_and_silence(
                tmp, "robstride-faults", "rs", "paper-hexapod-robstride.yaml",
                "reports error 4", "over-temperature bit (error 4)",
                lambda l: l[1] == "can2" and l[2].startswith("0400FD02#01"), "stop that clears faults",
                # motion frames to it: no torque (0x7FFF in the id's 16 bits is 0 N m) and no Kp
                lambda l: l[1] == "can3" and l[2][:2] == "01" and l[2][6:8] == "02",
                lambda f: f[2:6] == "7FFF" and f.split("#")[1][8:12] == "0000")
        if want("damiao"):
            print("-- damiao: the crawl on Damiao drives (MIT frames, a master id each)")
            rc, out, log, bus = run(tmp, "damiao", [], base="paper-hexapod-damiao.yaml", cycles="0.5")
            state, safe = safe_while_played(out, log)
            check("IDLE -> RUNNING" in log and state == "RUNNING" and not safe,
                  "damiao: RUNNING to the play's end, every drive answering (last status %s%s)" % (
                      state, "" if not safe else "; %s" % re.findall(r"-> [A-Z]+: [^\n]*", log)[:4]))
            lines = [l.split()[2].split("#") for l in open(bus) if len(l.split()) > 2]
            regs = [d for i, d in lines if i == "7FF"]
            commands = [d for i, d in lines if i in ("001", "002", "003") and not d.startswith("FFFFFFFFFFFFFF")]
            enabled = [d for i, d in lines if i in ("011", "012", "013") and int(d[0], 16) == 1]
            check(len(regs) >= 90 and len(commands) > 100 and len(enabled) > 100,
                  "damiao: 18 x 5 register requests (%d), MIT commands (%d), feedback from enabled drives (%d)"
                  % (len(regs), len(commands), len(enabled)))
            inc = golden(out, "incomplete_ticks")
            check(inc == 0, "damiao: every drive commanded every tick (%s without every setpoint)" % inc)
            tau = golden(out, "max_tau_ratio")
            check(tau is not None and tau <= 1.0, "damiao: no torque beyond tau_max (%s)" % tau)
            judged = golden(out, "crawl_ticks") or 0
            check(rc == 0 and judged > 100, "damiao: equilibrium, friction and continuity on every judged tick "
                  "(%d)%s" % (judged, failed_lines(out, log)))
            damiao_negative_control(tmp, bus)
        if want("damiao-faults"):
            print("-- damiao-faults: a drive that reports a fault, then one that stops answering")
            drive_fault_and_silence(
                tmp, "damiao-faults", "dm", "paper-hexapod-damiao.yaml",
                "reports error 11", "MOS over-temperature state (error 11 = 0xB)",
                lambda l: l[1] == "can2" and l[2] == "002#FFFFFFFFFFFFFFFB", "clear-error",
                # commands to it: no Kp (d[3] low nibble, d[4]) and no torque (0x7FF)
                lambda l: l[1] == "can3" and l[2].startswith("002#") and not l[2].startswith("002#FFFFFFFFFFFFFF"),
                lambda f: f.split("#")[1][7] == "0" and f.split("#")[1][8:10] == "00" and
                f.split("#")[1][13:16] == "7FF")
        if want("bus"):
            print("-- bus: can2 down for 0.5 s, then up")

            def flapped_run():
                """The bus run, can2 down 1.5 s in for 0.5 s, by an `ip -batch -`
                started before it (an exec of ip took seconds in the loaded
                guest: the link came up after the run had ended). Returns the
                run's (rc, out, log, bus), the down and up times and the
                run's length, s."""
                ip = subprocess.Popen(["ip", "-batch", "-"], stdin=subprocess.PIPE, text=True)
                flapped, t0 = [], []

                def flap():
                    # from the replay's start (the thread starts with it): 1 s
                    # warm-up and 0.5 s of crawl, then down for 0.5 s; the run
                    # goes on for more than 2 s after it (1.5 cycles): the VM
                    # can take a while to reopen and hear the drives again
                    t0.append(time.time())
                    for cmd, wait in (("down", 1.5), ("up", 0.5)):
                        time.sleep(wait)
                        ip.stdin.write("link set can2 %s\n" % cmd)
                        ip.stdin.flush()
                        flapped.append(round(time.time() - t0[0], 2))
                r = run(tmp, "bus", [], extra="  auto_recover: true\n", during=flap, cycles="1.5")
                ip.stdin.close()
                return r, ip.wait(timeout=30), flapped, round(time.time() - t0[0], 2)

            (rc, out, log, bus), ip_rc, flapped, length = flapped_run()
            if len(flapped) == 2 and flapped[1] > length - 2 * timing.RECOVER_S:
                # the fault came too late to see the recovery (the guest
                # stalled the flapping thread): that run proved nothing, so
                # it runs once more, said here; a second miss fails below
                print("note bus: can2 up at %s s of a %s s run, too late to see it recover: once more"
                      % (flapped[1], length))
                (rc, out, log, bus), ip_rc, flapped, length = flapped_run()
            check(len(flapped) == 2 and ip_rc == 0 and flapped[1] <= length - 2 * timing.RECOVER_S,
                  "bus: can2 down at %s s and up at %s s of the %s s run" % (flapped[:1], flapped[1:2], length))
            check(re.search(r"RUNNING -> SAFE: (bus can2 down|motor \d+ \(leg 3 [a-z ]+, can2\))", log) is not None,
                  "bus: SAFE when can2 goes down (%s)" % (re.findall(r"RUNNING -> SAFE: [^(]*", log)[:1]))
            # what the daemon does when can2 returns: the bus fault clears
            # (and it reopens the interface if its socket went stale)
            check("fault cleared: bus" in log, "bus: the bus fault clears once can2 is back")
            recovered = "SAFE -> RUNNING: auto_recover" in log
            # RUNNING again also needs the emulated drives on can2 to answer
            # again: the replay reopens a socket that lived through the flap
            # (afresh if still down 0.3 s on); what each side saw, on failure
            why = "" if recovered else "\n" + "\n".join(
                "       " + l for l in [l for l in out.splitlines() if "can2" in l][:6] +
                [l for l in log.splitlines() if "can2" in l or "->" in l][-8:])
            check(recovered, "bus: RUNNING again once can2 is back (auto_recover)" + why)
    finally:
        if not failures and not keep:
            shutil.rmtree(tmp, ignore_errors=True)
        elif timing.IN_VM and not keep:
            # the guest's /tmp dies with it: a failed run's recordings and
            # logs go to the build directory, which the host keeps
            dest = os.path.join(build, "test-logs", os.path.basename(tmp))
            shutil.copytree(tmp, dest, dirs_exist_ok=True)
            print("kept", dest)
        else:
            print("kept", tmp)
    finish()


main()
