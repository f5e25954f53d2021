#!/usr/bin/env python3
"""The generated DBC decodes, with cantools (from PyPI, in a venv under the
build directory), the very frames hexforce-motor encodes, to within one
quantisation step; and a reply laid out as the drivers decode it."""
import os
import subprocess
import sys
import venv

motor, config, dbc, build = sys.argv[1:5]
passes, failures = [], []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    (passes if cond else failures).append(what)


env_dir = os.path.join(build, "dbc-venv")
py = os.path.join(env_dir, "bin", "python")
if not os.path.exists(os.path.join(env_dir, "ok")):
    venv.create(env_dir, with_pip=True)
    subprocess.run([py, "-m", "pip", "install", "-q", "cantools"], check=True)
    open(os.path.join(env_dir, "ok"), "w").close()

cases = [(0.0, 0.0, 0.0, 0.0, 0.0), (1.234, -3.5, 40.0, 0.8, 2.5), (-12.5, 50.0, 500.0, 5.0, -18.0),
         (7.77, 12.0, 123.0, 2.2, 9.1)]
lines = []
for q, qd, kp, kd, tau in cases:
    r = subprocess.run([motor, "--config", os.path.join(config, "paper-hexapod-ak80.yaml"), "--dry-run",
                        "--joint", "3.2", "set", str(q), str(qd), str(kp), str(kd), str(tau)],
                       capture_output=True, text=True, check=True)
    lines.append(r.stdout.strip())
check(len(lines) == 4, "hexforce-motor encoded 4 setpoints")

script = r'''
import sys, cantools
db = cantools.database.load_file(sys.argv[1])
for line in sys.argv[2:]:
    frame = line.split(" ")[2]
    ident, data = frame.split("#")
    m = db.get_message_by_frame_id(int(ident, 16))
    s = m.decode(bytes.fromhex(data))
    print(m.name, s["position"], s["velocity"], s["kp"], s["kd"], s["torque"])
reply = db.get_message_by_frame_id(0)
r = reply.decode(bytes([2, 0x80, 0x00, 0x80, 0x08, 0x00]))
print("REPLY", r["motor_id"], r["position"], r["velocity"], r["torque"])
'''
out = subprocess.run([py, "-c", script, dbc, *lines], capture_output=True, text=True)
check(out.returncode == 0, "cantools loads the DBC and decodes (%s)" % out.stderr.strip()[-200:])
rows = out.stdout.splitlines()
steps = (25 / 65535, 100 / 4095, 500 / 4095, 5 / 4095, 36 / 4095)
for (q, qd, kp, kd, tau), row in zip(cases, rows):
    name, *vals = row.split()
    got = list(map(float, vals))
    want = (q, qd, kp, kd, tau)
    ok = name == "MIT_CMD_2" and all(abs(g - w) <= s * 1.0001 for g, w, s in zip(got, want, steps))
    check(ok, "%s decodes to %s (got %s)" % (name, want, got))
rep = rows[-1].split() if rows else []
check(len(rep) == 5 and rep[1] == "2" and abs(float(rep[2]) - (0x8000 * 25 / 65535 - 12.5)) < 1e-9
      and abs(float(rep[3]) - (0x800 * 100 / 4095 - 50)) < 1e-9 and abs(float(rep[4]) - (0x800 * 36 / 4095 - 18)) < 1e-9,
      "a reply decodes field by field as drivers/driver_mit.c does (%s)" % rows[-1:])
print("%d passed, %d failed" % (len(passes), len(failures)))
sys.exit(1 if failures else 0)
