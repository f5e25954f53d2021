#!/usr/bin/env python3
"""Golden regression, gpsd style: the paper's crawl scenario
(sim_replay/scenarios/paper-crawl.yaml) written as an LCM log of body
states, run through the real controller offline (hexforced --input-log
--dry-run: one tick per state at the log's times, so the output depends on
the input alone), verified at the bus (hexforce-replay --verify-log), and
compared with tests/data/paper-crawl.chk: the verifier's figures within a
tolerance, and a sample of the frames exactly. Also the verifier at the
recording's edges: a partial tick at the end is cut, one in the middle fails.
And negative controls, each a known defect the verifier must reject: most of
the run in SAFE (damping), one damping tick inside a phase, every torque
0.3 % high, and a planner's glitch (one state's delta halved) that keeps
equilibrium but jumps a foot's force.

  test_replay_golden.py BUILD_DIR SOURCE_DIR [--regenerate]

--regenerate rewrites the .chk after a deliberate change and shows the diff."""
import difflib
import os
import re
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, finish  # noqa: E402
from hftest.frames import mit_fields  # noqa: E402

build, src = sys.argv[1], sys.argv[2]
regenerate = "--regenerate" in sys.argv[3:]
chk = os.path.join(src, "tests", "data", "paper-crawl.chk")
REL, ABS = 1e-6, 1e-9
SAMPLE = 997   # every 997th frame of the bus goes into the .chk


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode not in (0, 1):
        sys.exit("FAIL %s: exit %d\n%s" % (" ".join(cmd), r.returncode, r.stderr))
    return r


def verify_edges(frames, cfg, scenario, d):
    """The verifier at the recording's edges: the last two ticks with only
    can5's frames (as when the recorder's other sockets stopped first) are
    cut, not failed; the same hole in the middle of the run is a failure of
    each of the two ticks (and only those: the next tick does not take their
    missing frames). Returns the failures."""
    stamps = sorted({l.split()[0] for l in frames})
    out = []
    # a recorder that was late answers its backlog after the daemon's last
    # frame it heard, stamped when it does: answers on every bus 0.2 s after
    # the end must not stretch what the recording covers of the daemon
    last = float(stamps[-1].strip("()"))
    late_answers = ["(%.6f) %s 000#017FFF7FF7FF" % (last + 0.2, "can%d" % b) for b in range(6)]
    for where, tick_stamps, want_rc in (("end", stamps[-2:], 0), ("end, answers after it", stamps[-2:], 0),
                                        ("middle", stamps[500:502], 1)):
        holed = [l for l in frames if not (l.split()[0] in tick_stamps and l.split()[1] != "can5")]
        if "answers" in where:
            holed += late_answers
        path = os.path.join(d, "holed-%s.candump" % where.replace(" ", "_").replace(",", ""))
        open(path, "w").write("\n".join(holed) + "\n")
        v = run([os.path.join(build, "hexforce-replay"), "--config", cfg, "--scenario", scenario,
                 "--verify-log", path])
        cut = "ticks cut by the recording         1" in v.stdout
        at_end = where.startswith("end")
        incomplete = "golden: incomplete_ticks %d" % (1 if at_end else 2) in v.stdout
        ok = v.returncode == want_rc and (cut and not incomplete if at_end else incomplete and not cut)
        check(ok, "two ticks with only can5's frames %s: %s" %
              ("at the " + where if at_end else "in the middle",
               "cut by the recording, not judged" if at_end else "an incomplete tick, failed"))
        if not ok:
            out.append(where + ":\n" + v.stdout)
    # can0's socket stopped in the middle of a tick, after its first motor's
    # frame (seen in a loaded VM run): at the end that tick is cut (the next,
    # without can0, is the recording's last, never judged whole or not); the
    # same hole in the middle fails both
    def can0_stops(tick_stamps):
        return [l for l in frames if not (l.split()[1] == "can0" and l.split()[0] in tick_stamps and
                                          (l.split()[0] != tick_stamps[0] or not l.split()[2].startswith("001#")))]
    for where, tick_stamps, want_rc in (("end", stamps[-2:], 0), ("middle", stamps[500:502], 1)):
        path = os.path.join(d, "can0-stops-%s.candump" % where)
        open(path, "w").write("\n".join(can0_stops(tick_stamps)) + "\n")
        v = run([os.path.join(build, "hexforce-replay"), "--config", cfg, "--scenario", scenario,
                 "--verify-log", path])
        cut = re.search(r"ticks cut by the recording\s+(\d+)", v.stdout)
        cut = int(cut.group(1)) if cut else 0
        incomplete = "golden: incomplete_ticks %d" % (0 if where == "end" else 2) in v.stdout
        ok = v.returncode == want_rc and incomplete and cut == (1 if where == "end" else 0)
        check(ok, "can0 stopped after joint 1.1's frame, %s: %s (%d cut)" %
              ("at the end" if where == "end" else "in the middle",
               "cut by the recording, not judged" if where == "end" else "two incomplete ticks, failed", cut))
        if not ok:
            out.append("can0 stops, " + where + ":\n" + v.stdout)
    # --max-incomplete-percent (for a recorder known to lose frames; no run of
    # the suite needs it since the ragged end is judged right): one such hole
    # noted and passed; 20 of them (0.9 % of the ticks) still fail the run
    for holes, want_rc in ((1, 0), (20, 1)):
        gone = {stamps[500 + 40 * k] for k in range(holes)}
        holed = [l for l in frames if not (l.split()[0] in gone and l.split()[1] != "can5")]
        path = os.path.join(d, "holed-%d.candump" % holes)
        open(path, "w").write("\n".join(holed) + "\n")
        v = run([os.path.join(build, "hexforce-replay"), "--config", cfg, "--scenario", scenario,
                 "--verify-log", path, "--max-incomplete-percent", "0.5"])
        ok = v.returncode == want_rc and ("golden: incomplete_ticks %d" % holes) in v.stdout and \
            (want_rc == 0 or "ticks without every setpoint (at most 0.5 % allowed)" in v.stdout) and \
            (want_rc == 1 or "verify: all checks passed" in v.stdout)
        check(ok, "%d incomplete tick(s) with --max-incomplete-percent 0.5: %s"
              % (holes, "noted, the run passes" if want_rc == 0 else "over the share, the run fails"))
        if not ok:
            out.append("%d holes:\n%s\n%s" % (holes, v.stdout, v.stderr))
    return out


# the AK80-9's MIT ranges (config/paper-hexapod-ak80.yaml) and the daemon's damping_kd
T_MAX, KD_MAX, DAMPING_KD = 18.0, 5.0, 1.0


def mit_bytes(p, v, kp, kd, t):
    return bytes([p >> 8, p & 255, v >> 4, (v & 15) << 4 | kp >> 8, kp & 255, kd >> 4,
                  (kd & 15) << 4 | t >> 8, t & 255])


def rewrite(frames, change):
    """Each setpoint frame's fields through change(tick, fields) (tick: its
    index among the log's stamps); specials and replies as they were."""
    stamps = {s: i for i, s in enumerate(sorted({l.split()[0] for l in frames}))}
    out = []
    for l in frames:
        ts, ifn, fr = l.split()
        cid, data = fr.split("#")
        raw = bytes.fromhex(data)
        if len(raw) == 8 and raw[:7] != b"\xff" * 7:
            raw = mit_bytes(*change(stamps[ts], mit_fields(raw)))
        out.append("%s %s %s#%s" % (ts, ifn, cid, raw.hex().upper()))
    return out


def damping_from(first, last):
    damp = [None, 2047, 0, int(DAMPING_KD * 4095 / KD_MAX), 2047]
    return lambda k, f: [f[0]] + damp[1:] if first <= k < last else f


def torque_scaled(factor):
    to_u = lambda x: max(0, min(4095, int((x + T_MAX) * 4095 / (2 * T_MAX))))  # noqa: E731
    return lambda k, f: f[:4] + [to_u((f[4] * 2 * T_MAX / 4095 - T_MAX) * factor)]


def negative_controls(frames, cfg, scenario, d, glitched_bus):
    """Each known defect must fail the verifier, naming it. Returns the failures."""
    cases = [("most of the run in SAFE (ticks 310 to the end damping)", rewrite(frames, damping_from(310, 10 ** 9)),
              "damping (SAFE) from crawl time 0.620 s"),
             ("one damping tick inside a phase (tick 1000)", rewrite(frames, damping_from(1000, 1001)),
              "damping (SAFE) from crawl time 2.000 s"),
             ("every torque 0.3 % high", rewrite(frames, torque_scaled(1.003)), "equilibrium: force error"),
             ("a planner's glitch: delta halved for one state at 2.0 s", glitched_bus, "a force change of")]
    out = []
    for what, lines, named in cases:
        path = os.path.join(d, "defect.candump")
        open(path, "w").write("\n".join(lines) + "\n")
        v = run([os.path.join(build, "hexforce-replay"), "--config", cfg, "--scenario", scenario,
                 "--verify-log", path])
        ok = v.returncode == 1 and named in v.stdout
        check(ok, "negative control, %s: rejected, naming it (%s)" % (what, named))
        if not ok:
            out.append("negative control %s:\n%s" % (what, v.stdout))
    return out


def bad_scenarios(cfg, bus, d):
    """A scenario file that is wrong is refused, exit 2, "FILE:LINE: KEY:
    reason" (the configuration's own reader, config/config_yaml.c)."""
    out = []
    cases = [("radius: 2\nspeed: 9\n", ":2: speed: 9 is outside [0, 5]"),
             ("gait: walk\n", ":1: gait: expected crawl or stand"),
             ("radius: 2\nradius: 3\n", ":2: radius: duplicate key in the document"),
             ("tp: fast\n", ":1: tp: expected a finite number"),
             ("foo: 1\n", ":1: foo: unknown key"),
             ("load: [1, 2]\n", ":1: load: expected [Fx, Fy, Fz, Mx, My, Mz]"),
             ("- 1\n", ":1: (document): expected a mapping"),
             ("radius: [\n", "YAML syntax")]
    for i, (text, said) in enumerate(cases):
        path = os.path.join(d, "bad%d.yaml" % i)
        open(path, "w").write(text)
        r = subprocess.run([os.path.join(build, "hexforce-replay"), "--config", cfg, "--scenario", path,
                            "--verify-log", bus], capture_output=True, text=True)
        ok = r.returncode == 2 and (path + said if said.startswith(":") else said) in r.stderr
        check(ok, "a bad scenario refused, exit 2: %s" % said)
        if not ok:
            out.append("bad scenario %r: exit %d, %s" % (text, r.returncode, r.stderr.strip()))
    return out


with tempfile.TemporaryDirectory() as d:
    cfg = os.path.join(d, "robot.yaml")
    open(cfg, "w").write(open(os.path.join(src, "config", "paper-hexapod-ak80.yaml")).read() +
                         "\ndaemon:\n  auto_enable: true\n")
    log, bus = os.path.join(d, "crawl.lcmlog"), os.path.join(d, "bus.candump")
    scenario = os.path.join(src, "sim_replay", "scenarios", "paper-crawl.yaml")
    run([os.path.join(build, "hexforce-replay"), "--config", cfg, "--scenario", scenario,
         "--write-log", log, "--cycles", "1", "--rate", "500"])
    run([os.path.join(build, "hexforced"), "--config", cfg, "--dry-run=" + bus, "--input-log", log])
    v = run([os.path.join(build, "hexforce-replay"), "--config", cfg, "--scenario", scenario,
             "--verify-log", bus])
    lines = ["# tests/data/paper-crawl.chk: the paper's crawl, one cycle at 500 Hz, through",
             "# hexforced --input-log --dry-run, verified at the bus. Regenerate with",
             "#   tests/daemon/test_replay_golden.py build . --regenerate"]
    lines += [l for l in v.stdout.splitlines() if l.startswith("golden:")]
    frames = open(bus).read().splitlines()
    edge_results = verify_edges(frames, cfg, scenario, d)
    glitched_log, glitched_bus = os.path.join(d, "glitch.lcmlog"), os.path.join(d, "glitch.candump")
    run([os.path.join(build, "hexforce-replay"), "--config", cfg, "--scenario", scenario,
         "--write-log", glitched_log, "--cycles", "1", "--rate", "500", "--delta-glitch-at", "2.0"])
    run([os.path.join(build, "hexforced"), "--config", cfg, "--dry-run=" + glitched_bus, "--input-log", glitched_log])
    edge_results += negative_controls(frames, cfg, scenario, d, open(glitched_bus).read().splitlines())
    edge_results += bad_scenarios(cfg, bus, d)
    cycles_ok = "gait cycles verified               1.00" in v.stdout
    check(cycles_ok, "the clean run: one gait cycle verified")
    if not cycles_ok:
        edge_results.append("the clean run's cycles verified:\n" + v.stdout)
    lines.append("golden: frames %d" % len(frames))
    lines += ["frame %d: %s" % (i, frames[i]) for i in range(0, len(frames), SAMPLE)]
    got = "\n".join(lines) + "\n"

if regenerate:
    old = open(chk).read() if os.path.exists(chk) else ""
    sys.stdout.writelines(difflib.unified_diff(old.splitlines(True), got.splitlines(True), chk, "new"))
    open(chk, "w").write(got)
    print("regenerated", chk)
    sys.exit(0)

want = open(chk).read().splitlines()
have = got.splitlines()
differences = []


def parse(ls):
    return {l.split(":", 1)[0] + ":" + l.split()[1] if l.startswith("golden:") else l.split(":", 1)[0]:
            l for l in ls if not l.startswith("#")}


w, h = parse(want), parse(have)
for key, line in w.items():
    if key not in h:
        differences.append("missing: " + line)
        continue
    if line.startswith("golden:"):
        a, b = float(line.split()[2]), float(h[key].split()[2])
        if abs(a - b) > max(ABS, REL * abs(a)):
            differences.append("%s: %s expected, %s now" % (key, a, b))
    elif line != h[key]:
        differences.append("%s differs:\n  expected %s\n  now      %s" % (key, line, h[key]))
for key in h:
    if key not in w:
        differences.append("new: " + h[key])
for f in differences + edge_results:   # the details of what failed above and here
    print("  " + f)
check(not differences, "%d golden figures and %d sampled frames match %s (%d differences)" %
      (sum(1 for k in w if k.startswith("golden")), sum(1 for k in w if k.startswith("frame")), chk,
       len(differences)))
fails = [l for l in want if l.startswith("golden: failed_checks")]
check(fails and fails[0].split()[2] == "0", "the golden outcome itself has no failed checks")
finish()
