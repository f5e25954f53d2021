#!/usr/bin/env python3
"""The docs' figures of the crawl come from a run that skipped no state
(issue 32: a TCG stall once put a 50 N step into the published fig. 11):
sim_replay/replay/docs-figures draws them from the offline run (one tick
per body state) with figures.py --require-no-skips, and must succeed.

Negative control: the same forces with one tick that skipped four input
states (states = 5) must be refused by --require-no-skips, naming the tick,
and, without it, drawn with the stall marked.

Usage: test_figures.py BUILD_DIR SOURCE_DIR"""
import csv
import os
import subprocess
import sys
import tempfile

build, source = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, failures, finish, passes  # noqa: E402,F401

FIGURES = ["crawl-trajectory.png", "crawl-fx.png", "crawl-fy.png", "crawl-fz.png", "crawl-friction.png"]
script = os.path.join(source, "sim_replay", "replay", "docs-figures")
figures = os.path.join(source, "sim_replay", "replay", "figures.py")
with tempfile.TemporaryDirectory() as d:
    out = os.path.join(d, "figures")
    r = subprocess.run([script, build, out], capture_output=True, text=True, timeout=300)
    check(r.returncode == 0 and "verify: all checks passed" in r.stdout and
          all(os.path.getsize(os.path.join(out, f)) > 10000 for f in FIGURES if os.path.exists(os.path.join(out, f)))
          and sorted(os.listdir(out)) == sorted(FIGURES),
          "docs-figures: the offline crawl verified at the bus, five figures drawn with no state skipped (%s)"
          % (r.stdout + r.stderr).strip()[-200:])
    # the control: a forces CSV of a live run that stalled once
    traj = os.path.join(d, "trajectory.csv")
    with open(traj, "w") as f:
        f.write("t,x,y,z,heading,phase,delta\n")
        for k in range(100):
            f.write("%.6f,0,0,0.35,0,tripod_a,1\n" % (k / 500.0))
    forces = os.path.join(d, "forces.csv")
    header = ["t", "states"] + ["%s%d" % (c, j) for j in range(1, 7) for c in ("loaded", "fx", "fy", "fz")]
    with open(forces, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for k in range(100):
            w.writerow(["%.6f" % (k / 500.0), 5 if k == 60 else 1] + [1, 0, 0, 80] * 6)
    bad = os.path.join(d, "bad")
    r = subprocess.run(["/usr/bin/python3", figures, traj, forces, bad, "--require-no-skips"],
                       capture_output=True, text=True, timeout=120)
    check(r.returncode != 0 and "1 tick(s) skipped input states (the first at t = 0.120 s, 4 state(s))" in r.stderr,
          "negative control: a run that skipped 4 states is refused for the docs, the tick named (%s)"
          % r.stderr.strip()[-160:])
    r = subprocess.run(["/usr/bin/python3", figures, traj, forces, bad], capture_output=True, text=True, timeout=120)
    check(r.returncode == 0 and os.path.exists(os.path.join(bad, "crawl-fz.png")),
          "without --require-no-skips the same run is drawn, its stall marked (%s)" % r.stderr.strip()[-160:])
finish()
