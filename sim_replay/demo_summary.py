#!/usr/bin/python3
"""The demo's closing summary, for a newcomer: what was verified at the bus
(hexforce-replay's verify.txt), what in physics (hexforce-sim's sim.txt),
the key figures beside their targets, and where the files are.

  demo_summary.py OUT_DIR BUS_PATH PHYSICS_PATH

BUS_PATH and PHYSICS_PATH say on which path each step ran (scripts/demo
chose them). The verdicts are the tools' own (their exit status ended the
demo before this if one failed); this only reads what they printed, and
exits 1 naming what it could not find."""
import glob
import os
import re
import sys


def die(why):
    sys.exit("demo_summary: " + why)


def read(path):
    try:
        return open(path).read()
    except OSError as e:
        die("%s: %s" % (path, e.strerror))


def find(text, pattern, path):
    m = re.search(pattern, text, re.M)
    if not m:
        die("%s: no line matching %r" % (path, pattern))
    return m.groups()


def bus_rows(out):
    path = os.path.join(out, "verify.txt")
    text = read(path)
    passed, checks = find(text, r"^\s+checks\s+(\d+) of (\d+) passed", path)
    judged, crawl, pct = find(text, r"^\s+ticks judged\s+(\d+) of (\d+) .*\(([\d.]+) %\)", path)
    ratio, = find(text, r"^\s+largest error / its bound\s+([\d.]+)", path)
    force, force_bound = find(text, r"^\s+max equilibrium error, force\s+([\d.]+) N \(bound there ([\d.]+) N\)", path)
    use, = find(text, r"\|f_t\| / mu f_z at most ([\d.]+)", path)
    tau, = find(text, r"^\s+max \|tau\| / tau_max\s+([\d.]+)", path)
    switch, nsw, within = find(text, r"^\s+max force change per state\s+([\d.]+) N at (\d+) switches; "
                               r"within a phase ([\d.]+) N", path)
    cycles, = find(text, r"^\s+gait cycles verified\s+([\d.]+)", path)
    return [
        ("checks on every tick", "%s of %s passed" % (passed, checks), "all", ""),
        ("ticks judged, enable to the crawl's end", "%s of %s (%s %%)" % (judged, crawl, pct), "100 %", ""),
        ("gait cycles verified", cycles, "1.1 played", ""),
        ("equilibrium error / its quantisation bound", ratio, "<= 1",
         "force %s N, bound %s N" % (force, force_bound)),
        ("friction used, |f_t| / (mu f_z)", use, "<= 1", "the cone, legs with f_z >= 1 N"),
        ("|tau| / tau_max", tau, "<= 1", "AK80-9, 18 N m"),
        ("force change per state at a switch", switch + " N", "the gait's rate",
         "%s switches; within a phase %s N" % (nsw, within)),
    ]


# hexforce-sim's target names, as a newcomer reads them (docs/physics.md)
PHYSICS_NAMES = {
    "fallen": "fell (1: body below half its height)",
    "height_error_max": "body height against the plan, worst",
    "tilt_max": "roll and pitch, worst",
    "slip_max": "a stance foot's slip, worst",
    "force_error_rms": "contact force against the commanded, RMS",
    "tau_ratio_max": "|tau| / tau_max, worst",
    "distance_ratio": "distance walked / planned",
    "force_feet_per_period": "stance feet judged a period",
    "daemon_running": "hexforced RUNNING from its enable",
    "daemon_not_running": "statuses not RUNNING after that",
    "landing_error_max": "a swing foot from its target at touchdown, worst",
    "contact_step_switch_max": "a foot's force change in one period at a switch, worst",
    "contact_step_stop_max": "... at a stop's switches, worst",
    "contact_step_phase_max": "... within a phase, worst",
    "accel_switch_ratio": "unplanned jolt at a switch / within a phase",
}


def physics_rows(out):
    path = os.path.join(out, "sim.txt")
    text = read(path)
    rows = []
    for m in re.finditer(r"^target (\S+) ([-\d.]+) ?(\S*) ([<>]=) ([-\d.]+): (.*)$", text, re.M):
        name, value, unit, op, bound, verdict = m.groups()
        rows.append((PHYSICS_NAMES.get(name, name), (value + " " + unit).strip(), op + " " + bound, verdict))
    if not rows:
        die("%s: no target lines" % path)
    met, = find(text, r"^hexforce-sim: \S+: (.*)$", path)
    simulated, periods = find(text, r"([\d.]+) s simulated in (\d+) periods", path)
    return rows, met, simulated, periods


def table(rows):
    for what, value, target, note in rows:
        print("  %-44s %-24s %-16s %s" % (what, value, target, note))


def main():
    if len(sys.argv) != 4:
        die("usage: demo_summary.py OUT_DIR BUS_PATH PHYSICS_PATH")
    out, bus_path, physics_path = sys.argv[1:]
    print("== 6. summary")
    print("At the bus (step 2, %s): hexforced drove 18 motors on can0..can5;" % bus_path)
    print("hexforce-replay played the paper's crawl over LCM, answered as the drives, and decoded")
    print("every setpoint frame back into foot forces (f = -J^-T tau):")
    print("  %-44s %-24s %-16s" % ("", "figure", "target"))
    table(bus_rows(out))
    rows, met, simulated, periods = physics_rows(out)
    print()
    print("In physics (step 4, %s): MuJoCo's hexapod under hexforced's" % physics_path)
    print("torques, %s s simulated in %s periods of 2 ms, judged by MuJoCo's own contact forces" % (simulated, periods))
    print("and body motion:")
    print("  %-44s %-24s %-16s" % ("", "figure", "target"))
    table(rows)
    print("  " + met)
    print()
    print("Files, in %s:" % out)
    groups = [("the paper's figures, drawn from the recorded bus", "crawl-*.png"),
              ("the physics' figures", "sim-*.png"),
              ("the animation (MuJoCo's renderer; a stick figure beside it)", "sim-walk*.gif"),
              ("the bus as recorded (candump format) and the LCM log", "crawl.candump crawl.lcmlog"),
              ("what was judged, and the daemon's log", "verify.txt sim.txt hexforced.log sim-hexforced.log")]
    for what, patterns in groups:
        names = sorted(os.path.basename(p) for pat in patterns.split() for p in glob.glob(os.path.join(out, pat)))
        if not names:
            die("%s: none of %s" % (out, patterns))
        print("  %-60s %s" % (what + ":", " ".join(names)))


main()
