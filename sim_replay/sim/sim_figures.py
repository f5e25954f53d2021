#!/usr/bin/env python3
"""Figures of a closed-loop run from hexforce-sim --trace-csv, the paper's
set beside what the robot did: each foot's normal force and friction ratio
|f_t| / f_n measured by the physics beside the ones hexforced commanded,
the body's path against the plan, its height and attitude, and an
animation of the robot (a 3-D stick figure: the body's hips to its feet)
as a GIF.

  sim_figures.py TRACE.csv OUT_DIR [--title TEXT] [--no-animation]"""
import csv
import math
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib import animation  # noqa: E402

trace, out = sys.argv[1], sys.argv[2]
title = sys.argv[sys.argv.index("--title") + 1] if "--title" in sys.argv else "hexforce-sim"
rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(open(trace))]
os.makedirs(out, exist_ok=True)
t = [r["t"] for r in rows]


def save(fig, name):
    path = os.path.join(out, name)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print("sim_figures: " + path)


fig, ax = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
ax[0].plot(t, [1e3 * (r["z"] - r["z_des"]) for r in rows], lw=0.8)
ax[0].set_ylabel("height error (mm)")
ax[0].set_title(title + ": body height and attitude")
ax[1].plot(t, [r["roll_deg"] for r in rows], lw=0.8, label="roll")
ax[1].plot(t, [r["pitch_deg"] for r in rows], lw=0.8, label="pitch")
ax[1].set_ylabel("deg")
ax[1].set_xlabel("t (s)")
ax[1].legend()
save(fig, "sim-height-attitude.png")

def per_leg(name, what, measured, commanded):
    """One panel per leg: measured(r, leg) beside commanded(r, leg) over time."""
    fig, axes = plt.subplots(3, 2, figsize=(9, 7), sharex=True)
    for j in range(6):
        a = axes[j % 3][j // 3]
        a.plot(t, [measured(r, j + 1) for r in rows], lw=0.8, label="measured (MuJoCo)")
        a.plot(t, [commanded(r, j + 1) for r in rows], lw=0.8, ls="--", label="commanded (hexforced)")
        a.set_title("leg %d: %s" % (j + 1, what), fontsize=9)
        if j == 0:
            a.legend(fontsize=7)
    for a in axes[-1]:
        a.set_xlabel("t (s)")
    save(fig, name)


def ratio(r, j, prefix):
    """|f_t| / f_n of leg j's force (level ground: the normal is z); NaN in swing or unloaded."""
    fz = r["%s%d_z" % (prefix, j)]
    if r["mode%d" % j] == 0 or not fz > 5.0:
        return float("nan")
    return math.hypot(r["%s%d_x" % (prefix, j)], r["%s%d_y" % (prefix, j)]) / fz


per_leg("sim-forces.png", "normal force (N)", lambda r, j: r["f%d_z" % j], lambda r, j: r["cmd%d_z" % j])
per_leg("sim-friction.png", "friction ratio |f_t| / f_n", lambda r, j: ratio(r, j, "f"),
        lambda r, j: ratio(r, j, "cmd"))

fig, ax = plt.subplots(figsize=(6, 5))
ax.plot([r["x_des"] for r in rows], [r["y_des"] for r in rows], lw=1.5, ls="--", label="planned")
ax.plot([r["x"] for r in rows], [r["y"] for r in rows], lw=0.8, label="simulated")
ax.set_xlabel("x (m)")
ax.set_ylabel("y (m)")
ax.set_aspect("equal", adjustable="datalim")
ax.set_title(title + ": the body's path")
ax.legend()
save(fig, "sim-path.png")

if "--no-animation" not in sys.argv:
    step = max(1, len(rows) // 150)
    frames = rows[::step]
    fig = plt.figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")

    def draw(r):
        ax.cla()
        cx, cy = r["x"], r["y"]
        ax.set_xlim(cx - 0.5, cx + 0.5)
        ax.set_ylim(cy - 0.5, cy + 0.5)
        ax.set_zlim(0, 0.5)
        ax.set_title("%s  t = %.2f s" % (title, r["t"]))
        feet = [(r["foot%d_x" % j], r["foot%d_y" % j], r["foot%d_z" % j]) for j in range(1, 7)]
        body = (r["x"], r["y"], r["z"])
        for j, f in enumerate(feet):
            colour = "tab:blue" if r["mode%d" % (j + 1)] != 0 else "tab:orange"
            ax.plot([body[0], f[0]], [body[1], f[1]], [body[2], f[2]], color=colour, lw=2)
            ax.scatter([f[0]], [f[1]], [f[2]], color=colour, s=12)
        ax.scatter([body[0]], [body[1]], [body[2]], color="black", s=40)
        return []

    anim = animation.FuncAnimation(fig, lambda i: draw(frames[i]), frames=len(frames), interval=100)
    path = os.path.join(out, "sim-walk.gif")
    anim.save(path, writer=animation.PillowWriter(fps=10))
    plt.close(fig)
    print("sim_figures: " + path + " (blue: a foot in stance, orange: in swing)")
