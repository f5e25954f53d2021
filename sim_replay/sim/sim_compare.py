#!/usr/bin/env python3
"""The paper's comparison in closed loop: one scenario (1 s standing, then
the crawl) with the daemon's force distribution done three ways: the
reduced method (solver.method auto: reduced where it applies, else the
exact QP), the exact QP with identity weights, and the exact QP with torque
weights. Through hexforced --dry-run and hexforce-sim, in a network
namespace of its own (root). Prints a Markdown table.

  sim_compare.py BUILD_DIR SOURCE_DIR [SECONDS] [SCENARIO]

SCENARIO: the NAME of sim_replay/scenarios/sim-NAME.yaml (crawl).
HEXFORCE_TAU_MAX=N: the joints' limit, N m, for the daemon (the drives keep
the model's): a tighter one that binds, where the methods part."""
import os
import re
import subprocess
import sys
import tempfile

build, src = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
seconds = float(sys.argv[3]) if len(sys.argv) > 3 else 10.0
scenario = sys.argv[4] if len(sys.argv) > 4 else "crawl"
if os.environ.get("HEXFORCE_NETNS") != "1":
    os.execvpe("unshare", ["unshare", "-n", sys.executable] + sys.argv, dict(os.environ, HEXFORCE_NETNS="1"))
subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
subprocess.run(["ip", "route", "add", "224.0.0.0/4", "dev", "lo"], check=True)

METHODS = [("reduced (auto)", "auto", "identity"), ("exact QP, identity", "qp", "identity"),
           ("exact QP, torque weights", "qp", "torque"),
           ("naive: pseudo-inverse, torques clamped", "pinv", "identity")]
base = open(os.path.join(src, "config", "paper-hexapod-ak80.yaml")).read()
rows = []
with tempfile.TemporaryDirectory() as tmp:
    for label, method, weights in METHODS:
        text = re.sub(r"method: \w+", "method: " + method, base)
        text = re.sub(r"weights: \w+", "weights: " + weights, text)
        if os.environ.get("HEXFORCE_TAU_MAX"):
            t = float(os.environ["HEXFORCE_TAU_MAX"])
            text = re.sub(r"tau_max: \[18, 18, 18\]", "tau_max: [%g, %g, %g]" % (t, t, t), text)
        text += ("\ndaemon:\n  auto_enable: true\n  sched_priority: 0\n  lock_memory: false\n"
                 "  input_timeout_ms: 400\n  motor_timeout_ms: 400\n")
        cfg = os.path.join(tmp, method + "-" + weights + ".yaml")
        open(cfg, "w").write(text)
        d = subprocess.Popen([os.path.join(build, "hexforced"), "--config", cfg, "--dry-run"],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
        r = subprocess.run([os.path.join(build, "hexforce-sim"), "--config", cfg, "--dry-run-input",
                            "--scenario", os.path.join(src, "sim_replay", "scenarios", "sim-%s.yaml" % scenario),
                            "--duration", str(seconds)], stdin=d.stdout,
                           capture_output=True, text=True, timeout=60 + 4 * seconds)
        d.terminate()
        d.wait()
        m = {l.split()[1]: float(l.split()[2]) for l in r.stdout.splitlines() if l.startswith("metric ")}
        rows.append((label, m))
print("| %.1f s %s | RMS joint torque (N m) | peak (N m) | integral tau^2 dt (N^2 m^2 s) | "
      "smallest friction margin (N) | slip (mm) | roll/pitch (deg) | fell |" % (seconds, scenario))
print("|---|---|---|---|---|---|---|---|")
for label, m in rows:
    print("| %s | %.3f | %.2f | %.1f | %.2f | %.2f | %.2f | %s |" % (
        label, m.get("tau_rms", float("nan")), m.get("tau_peak", float("nan")),
        m.get("tau_integral", float("nan")), m.get("friction_margin_min", float("nan")),
        m.get("slip_max", float("nan")), m.get("tilt_max", float("nan")),
        "yes" if m.get("fallen") else "no"))
