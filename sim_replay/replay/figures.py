#!/usr/bin/python3
"""The paper's figures from a replay, drawn from what reached the bus:

  crawl-trajectory.png   the body's path in X-Y and its height (paper fig. 8)
  crawl-fx.png, crawl-fy.png, crawl-fz.png
                         each leg's force against time (figs. 9-11), as
                         recovered from the setpoint frames (f = -J^-T tau)
  crawl-friction.png     fx^2 + fy^2 against mu^2 fz^2 per leg (fig. 12)

Usage: figures.py TRAJECTORY.csv FORCES.csv OUTDIR [--mu MU] [--title TEXT]
                  [--rate HZ] [--require-no-skips]

TRAJECTORY.csv comes from hexforce-replay --trajectory-csv (what was sent),
FORCES.csv from hexforce-replay --verify --forces-csv (what the bus says):
its "states" column is the number of input states since the tick before,
1 where none was skipped. A tick that skipped states (a stall of the
player or of the daemon: a live run under TCG) is marked on every force
figure, shaded and said in the title, so that a step the stall made is
never taken for the method's; --require-no-skips refuses to draw (exit 1,
naming the ticks) from such a run: the docs' figures are drawn so, from the
offline run of sim_replay/replay/docs-figures.
Uses Debian's python3-matplotlib (Agg backend: no display needed)."""
import argparse
import csv
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ap = argparse.ArgumentParser()
ap.add_argument("trajectory")
ap.add_argument("forces")
ap.add_argument("outdir")
ap.add_argument("--mu", type=float, default=0.5)
ap.add_argument("--title", default="the paper's crawl through hexforced, from the bus")
ap.add_argument("--require-no-skips", action="store_true")
ap.add_argument("--rate", type=float, default=500.0, help="the body states' rate (Hz): a skipped state's width")
a = ap.parse_args()
os.makedirs(a.outdir, exist_ok=True)

traj = list(csv.DictReader(open(a.trajectory)))
forces = list(csv.DictReader(open(a.forces)))
if not traj or not forces:
    raise SystemExit("figures.py: empty input (%d trajectory rows, %d force rows)" % (len(traj), len(forces)))
t0 = float(forces[0]["t"])
tf = [float(r["t"]) - t0 for r in forces]
# ticks after which input states were skipped: (t, states skipped)
skips = [(float(r["t"]) - t0, int(r["states"]) - 1) for r in forces if int(r.get("states", 1)) > 1]
if skips and a.require_no_skips:
    raise SystemExit("figures.py: %d tick(s) skipped input states (the first at t = %.3f s, %d state(s)): "
                     "this run cannot draw the docs' figures" % (len(skips), skips[0][0], skips[0][1]))
names = ["1 left-middle", "2 right-front", "3 right-rear", "4 right-middle", "5 left-front", "6 left-rear"]

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
ax1.plot([float(r["x"]) for r in traj], [float(r["y"]) for r in traj])
ax1.set_xlabel("x (m)")
ax1.set_ylabel("y (m)")
ax1.set_title("body path (on a circle of radius 3.5 m)")
ax1.axis("equal")
ax1.grid(True)
ax2.plot([float(r["t"]) for r in traj], [float(r["z"]) for r in traj])
ax2.set_xlabel("t (s)")
ax2.set_ylabel("body height (m)")
ax2.set_title("h(t) = l1 + l3 + A sin(pi t)")
ax2.grid(True)
fig.suptitle("trajectory (paper fig. 8)")
fig.tight_layout()
fig.savefig(os.path.join(a.outdir, "crawl-trajectory.png"), dpi=110)
plt.close(fig)

for comp, figno in (("x", 9), ("y", 10), ("z", 11)):
    fig, ax = plt.subplots(figsize=(11, 5))
    for j in range(1, 7):
        ax.plot(tf, [float(r["f%s%d" % (comp, j)]) for r in forces], label="leg " + names[j - 1], lw=1)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("f%s (N)" % comp)
    title = "f%s per leg, recovered from the setpoint frames (paper fig. %d)" % (comp, figno)
    for t, n in skips:   # the span of the skipped states, at the tick that moved on
        ax.axvspan(t - n / a.rate, t, color="red", alpha=0.25, lw=0)
    if skips:
        title += "\n%d tick(s) skipped %d input state(s) in all (shaded: a stall, not the method)" % (
            len(skips), sum(n for _, n in skips))
    ax.set_title(title)
    ax.grid(True)
    ax.legend(ncol=3, fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(a.outdir, "crawl-f%s.png" % comp), dpi=110)
    plt.close(fig)

fig, axes = plt.subplots(2, 3, figsize=(12, 7), sharex=True)
for j in range(1, 7):
    ax = axes[(j - 1) // 3][(j - 1) % 3]
    ft2 = [float(r["fx%d" % j]) ** 2 + float(r["fy%d" % j]) ** 2 for r in forces]
    cone = [a.mu ** 2 * float(r["fz%d" % j]) ** 2 for r in forces]
    ax.plot(tf, cone, label="mu^2 fz^2", lw=1)
    ax.plot(tf, ft2, label="fx^2 + fy^2", lw=1)
    ax.set_title("leg " + names[j - 1], fontsize=9)
    ax.grid(True)
    if j == 1:
        ax.legend(fontsize=8)
    if j > 3:
        ax.set_xlabel("t (s)")
fig.suptitle("friction: fx^2 + fy^2 stays below mu^2 fz^2 (paper fig. 12), mu = %g" % a.mu)
fig.tight_layout()
fig.savefig(os.path.join(a.outdir, "crawl-friction.png"), dpi=110)
plt.close(fig)
print("figures.py: 5 figures in %s" % a.outdir)
