#!/usr/bin/env python3
"""sim_replay/sim/sim-robot-config, the configuration hexforced runs with in
the physics: for every shipped robot file it writes the simulated robot's
links' masses and joints' friction where the file has none (0 or missing),
keeps a file's own values, sets the scenario's mu, appends the daemon:
section (the tuned swing_kp, then the keys given, which replace it), and
hexforced accepts the result (--check-config) and reads those values
(--print-config). Files it cannot rewrite safely (a flow-style leg:, keys
indented otherwise, a daemon: section of their own) are refused, exit 1,
naming why, and it writes nothing then.

Usage: test_sim_robot_config.py HEXFORCED SOURCE_DIR"""
import os
import re
import subprocess
import sys
import tempfile

hexforced, src = sys.argv[1], os.path.abspath(sys.argv[2])
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, failures, finish, passes  # noqa: E402,F401

tool = os.path.join(src, "sim_replay", "sim", "sim-robot-config")
tmp = tempfile.mkdtemp(prefix="test_sim_robot_config.")


def run(*args):
    return subprocess.run([tool] + list(args), capture_output=True, text=True, timeout=30)


def printed(text):
    """hexforced --print-config's leg:, contact: and daemon: values of text."""
    path = os.path.join(tmp, "c.yaml")
    open(path, "w").write(text)
    ok = subprocess.run([hexforced, "--config", path, "--check-config"], capture_output=True, text=True,
                        timeout=30).returncode == 0
    r = subprocess.run([hexforced, "--config", path, "--print-config"], capture_output=True, text=True, timeout=30)
    return ok, dict(re.findall(r"^  (\w+): ([^\n]*)$", r.stdout, re.M))


scenario = os.path.join(src, "sim_replay", "scenarios", "sim-slope-low-mu.yaml")
for robot in ("paper-hexapod.yaml", "paper-hexapod-ak80.yaml", "paper-hexapod-cia402.yaml",
              "paper-hexapod-robstride.yaml", "paper-hexapod-mixed.yaml", "paper-hexapod-damiao.yaml"):
    r = run(os.path.join(src, "config", robot), scenario, "rate_hz=400", "swing_kp=45")
    ok, v = printed(r.stdout) if r.returncode == 0 else (False, {})
    check(r.returncode == 0 and ok, "%s: written and accepted by hexforced --check-config (%d %s)"
          % (robot, r.returncode, r.stderr.strip()))
    check(v.get("femur_mass") == "0.05" and v.get("tibia_mass") == "0.05" and v.get("joint_friction") == "0.1",
          "%s: the simulated robot's masses and friction (%s %s %s)"
          % (robot, v.get("femur_mass"), v.get("tibia_mass"), v.get("joint_friction")))
    check(v.get("mu") == "0.25", "%s: the scenario's mu (%s)" % (robot, v.get("mu")))
    check(v.get("rate_hz") == "400" and v.get("swing_kp") == "45",
          "%s: the keys given, over the tuned one (rate_hz %s, swing_kp %s)" % (robot, v.get("rate_hz"),
                                                                              v.get("swing_kp")))

ak80 = open(os.path.join(src, "config", "paper-hexapod-ak80.yaml")).read()
own = os.path.join(tmp, "own.yaml")
open(own, "w").write(ak80.replace("  femur_mass: 0 ", "  femur_mass: 0.3 ").replace("  joint_friction: 0 ",
                                                                                    "  joint_friction: 0.2 "))
r = run(own)
ok, v = printed(r.stdout)
check(r.returncode == 0 and ok and v.get("femur_mass") == "0.3" and v.get("joint_friction") == "0.2"
      and v.get("tibia_mass") == "0.05" and v.get("swing_kp") == "60",
      "a file's own values kept, the missing ones filled, the tuned gain (%s %s %s %s)"
      % (v.get("femur_mass"), v.get("joint_friction"), v.get("tibia_mass"), v.get("swing_kp")))
missing = os.path.join(tmp, "missing.yaml")
open(missing, "w").write(re.sub(r"(?m)^  joint_friction:.*\n", "", ak80))
r = run(missing)
ok, v = printed(r.stdout)
check(r.returncode == 0 and ok and v.get("joint_friction") == "0.1" and "\n# Per-leg overrides" in r.stdout,
      "a missing key is added inside the leg: section, the rest kept (%s)" % v.get("joint_friction"))

for name, text, why in (("flow", "name: x\nleg: {l1: 0.05}\ncontact:\n  mu: 0.5\n", "leg: must be a block"),
                        ("indent", "name: x\nleg:\n    l1: 0.05\ncontact:\n  mu: 0.5\n", "indented by two spaces"),
                        ("daemon", ak80 + "\ndaemon:\n  rate_hz: 500\n", "a daemon: section of its own"),
                        ("noleg", "name: x\ncontact:\n  mu: 0.5\n", "no leg: section")):
    path = os.path.join(tmp, name + ".yaml")
    open(path, "w").write(text)
    r = run(path)
    check(r.returncode == 1 and why in r.stderr and r.stdout == "",
          "refused, naming why, writing nothing: %s (%d, %s)" % (name, r.returncode, r.stderr.strip()))
r = run()
check(r.returncode == 2 and "usage" in r.stderr, "no file: usage, exit 2 (%d)" % r.returncode)
finish()
