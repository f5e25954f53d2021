#!/usr/bin/env python3
"""The generated DBCs decode, with cantools (from PyPI, in a venv under the
build directory): the very frames hexforce-motor encodes, to within one
quantisation step; a reply laid out as the drivers decode it; every frame
of a whole recording of the paper's crawl through hexforced (MIT: each a
command or one of the protocol's special frames, enter/exit motor mode and
zero, which share the commands' ids and are told by their bytes); every
frame of a CiA 402 crawl's (NMT, SDO, SYNC, RPDO1: the bring-up's SDO
writes decode to the driver's list); and the drives' CiA 402 replies
(TPDO1, TPDO2, an SDO answer, a heartbeat) laid out as the driver reads
them; RobStride's frames (hexforce-motor's setpoints, a feedback captured
on a real RS03, a crawl's whole recording), looked up by the identifier
masked as robstride_dbc.py says, the torque read from the identifier;
Damiao's (hexforce-motor's setpoints, a feedback laid out by hand from the
manual, a bring-up's register requests and a recording's every frame).

Usage: test_dbc.py HEXFORCE_MOTOR CONFIG_DIR MIT_DBC BUILD_DIR CIA402_DBC SOURCE_DIR"""
import tempfile
import os
import subprocess
import sys
import venv

motor, config, dbc, build, cia_dbc, source = sys.argv[1:7]
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, failures, finish, passes  # noqa: E402,F401




env_dir = os.path.join(build, "dbc-venv")
py = os.path.join(env_dir, "bin", "python")
if not os.path.exists(os.path.join(env_dir, "ok")):
    venv.create(env_dir, with_pip=True)
    subprocess.run([py, "-m", "pip", "install", "-q", "cantools"], check=True)
    open(os.path.join(env_dir, "ok"), "w").close()

cases = [(0.0, 0.0, 0.0, 0.0, 0.0), (1.234, -3.5, 40.0, 0.8, 2.5), (-12.5, 50.0, 500.0, 5.0, -18.0),
         (7.77, 12.0, 123.0, 2.2, 9.1)]
# ... and 40 drawn over each field's whole range (the seed drawn now and
# printed; HEXFORCE_TEST_SEED replays it), the range's ends among them
import random  # noqa: E402
seed = int(os.environ.get("HEXFORCE_TEST_SEED") or random.SystemRandom().randrange(1 << 31))
print("test_dbc: seed %d (again: HEXFORCE_TEST_SEED=%d)" % (seed, seed))
rng = random.Random(seed)
ranges = ((-12.5, 12.5), (-50.0, 50.0), (0.0, 500.0), (0.0, 5.0), (-18.0, 18.0))
for n in range(40):
    cases.append(tuple(round(rng.choice((lo, hi)) if n % 8 == 0 else rng.uniform(lo, hi), 6) for lo, hi in ranges))
lines = []
for q, qd, kp, kd, tau in cases:
    r = subprocess.run([motor, "--config", os.path.join(config, "paper-hexapod-ak80.yaml"), "--dry-run",
                        "--joint", "3.2", "set", str(q), str(qd), str(kp), str(kd), str(tau)],
                       capture_output=True, text=True, check=True)
    lines.append(r.stdout.strip())
check(len(lines) == len(cases), "hexforce-motor encoded %d setpoints" % len(cases))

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

# the Python tests' own MIT decoder (tests/lib/hftest/frames.py, which
# test_daemon reads the bus with) decodes as the DBC does: 2000 random
# command frames, every field; its negative control, the same decoder with
# one range wrong (torque +-19 N m), must disagree
agree_script = r'''
import random, sys, cantools
sys.path.insert(0, sys.argv[2])
from hftest.frames import AK, mit_decode
db = cantools.database.load_file(sys.argv[1])
m = db.get_message_by_frame_id(1)
rng = random.Random(29)
names = {"p": "position", "v": "velocity", "kp": "kp", "kd": "kd", "t": "torque"}
def agree(ranges):
    worst = 0.0
    for _ in range(2000):
        data = bytes(rng.randrange(256) for _ in range(8))
        if data[:7] == b"\xff" * 7:
            continue
        mine, theirs = mit_decode(data.hex(), ranges), m.decode(data, scaling=True)
        worst = max(worst, max(abs(mine[k] - theirs[n]) for k, n in names.items()))
    return worst
print(agree(AK), agree(dict(AK, t=19.0)))
'''
out = subprocess.run([py, "-c", agree_script, dbc, os.path.join(source, "tests", "lib")], capture_output=True, text=True)
worst = out.stdout.split() if out.returncode == 0 else ["nan", "nan"]
check(out.returncode == 0 and float(worst[0]) < 1e-9,
      "hftest.frames.mit_decode agrees with the DBC on 2000 random frames (largest difference %s) %s"
      % (worst[0], out.stderr.strip()[-200:]))
check(out.returncode == 0 and float(worst[1]) > 0.01,
      "negative control: a decoder with one range wrong disagrees with the DBC (by %s)" % worst[1])

# whole recordings: the paper's crawl through hexforced offline (MIT), and
# the same on CiA 402 drives (dry run: the daemon's side of the bring-up)
with tempfile.TemporaryDirectory() as d:
    scenario = os.path.join(source, "sim_replay", "scenarios", "paper-crawl.yaml")
    for robot, kind, want_db in (("paper-hexapod-ak80.yaml", "mit", dbc), ("paper-hexapod-cia402.yaml", "cia402", cia_dbc)):
        cfg = os.path.join(d, kind + ".yaml")
        open(cfg, "w").write(open(os.path.join(config, robot)).read() + "\ndaemon:\n  auto_enable: true\n")
        log, bus = os.path.join(d, kind + ".lcmlog"), os.path.join(d, kind + ".candump")
        subprocess.run([os.path.join(build, "hexforce-replay"), "--config", cfg, "--scenario", scenario,
                        "--write-log", log, "--cycles", "0.5", "--rate", "500"], check=True, capture_output=True)
        subprocess.run([os.path.join(build, "hexforced"), "--config", cfg, "--dry-run=" + bus, "--input-log", log],
                       check=True, capture_output=True)
        frames = sum(1 for _ in open(bus))
        out = subprocess.run([py, os.path.join(source, "tests", "lib", "dbc_decode.py"), want_db, bus],
                             capture_output=True, text=True)
        got = dict(w.split("=", 1) for w in out.stdout.split() if "=" in w)
        check(out.returncode == 0 and got.get("bad") == "0" and
              sum(int(v) for k, v in got.items() if k not in ("bad", "first_sdo")) == frames,
              "%s: every one of the %d frames of a crawl's recording decodes (%s)"
              % (kind, frames, (out.stdout + out.stderr).strip()[-300:]))
        if kind == "mit":
            check(int(got.get("MIT_CMD", 0)) > 0 and got.get("MIT_SPECIAL") == "18",
                  "mit: commands, and the 18 enables as the protocol's special frames, told apart")
        else:
            check(all(int(got.get(n, 0)) > 0 for n in ("NMT", "SDO_RX", "SYNC", "RPDO1")) and
                  got.get("first_sdo") == "6060.0=10",
                  "cia402: NMT, SDO, SYNC and RPDO1 frames, the first SDO write 0x6060 = 10 (torque mode)")

replies = r'''
import sys, cantools
db = cantools.database.load_file(sys.argv[1])
t1 = db.decode_message(0x181, bytes([0x27, 0x00, 0x18, 0xFC, 0xFF, 0xFF]))
t2 = db.decode_message(0x282, bytes([0x10, 0x27, 0, 0, 0x9C, 0xFF]))
sdo = db.decode_message(0x583, bytes([0x60, 0x60, 0x60, 0, 0, 0, 0, 0]), decode_choices=False)
hb = db.decode_message(0x701, bytes([5]))
print(t1["statusword"], t1["position"], t2["velocity"], t2["torque"], sdo["command"], hex(sdo["index"]), hb["state"])
'''
out = subprocess.run([py, "-c", replies, cia_dbc], capture_output=True, text=True)
check(out.stdout.split() == ["39", "-1000", "10000", "-100", "96", "0x6060", "operational"],
      "cia402 replies: TPDO1 statusword 0x0027 and position -1000, TPDO2 velocity and torque -100, "
      "an SDO answer 0x60 for 0x6060, a heartbeat operational (%s)" % (out.stdout + out.stderr).strip()[-200:])

# RobStride (29-bit identifiers whose bits 23..8 carry data): the setpoints
# hexforce-motor encodes, decoded by cantools with the identifier masked
# (its data fields) and by this test from the identifier (the torque, by
# the manual's formula, written here), each within one 16-bit step of the
# RS03's ranges; a feedback laid out as the manual says, captured on a real
# RS03 (robstride_ros_sample issue 1); a crawl's whole recording.
rs_dbc = os.path.join(build, "hexforce-robstride-rs03.dbc")
RS03 = ((-12.57, 12.57), (-20.0, 20.0), (0.0, 5000.0), (0.0, 100.0), (-60.0, 60.0))
rs_cases = [(0.0, 0.0, 0.0, 0.0, 0.0), (1.0, -2.0, 100.0, 2.5, 10.0)] + [
    tuple(round(rng.choice((lo, hi)) if n % 8 == 0 else rng.uniform(lo, hi), 6) for lo, hi in RS03) for n in range(30)]
rs_lines = []
for case in rs_cases:
    r = subprocess.run([motor, "--config", os.path.join(config, "paper-hexapod-robstride.yaml"), "--dry-run",
                        "--joint", "3.2", "set"] + [str(x) for x in case], capture_output=True, text=True, check=True)
    rs_lines.append(r.stdout.strip().splitlines()[-1])
rs_script = r"""
import sys, cantools
db = cantools.database.load_file(sys.argv[1], frame_id_mask=0x1F0000FF)
for line in sys.argv[2:]:
    ident, data = line.split(" ")[2].split("#")
    i = int(ident, 16)
    m = db.get_message_by_frame_id(i)
    s = m.decode(bytes.fromhex(data))
    print(m.name, s["position"], s["velocity"], s["kp"], s["kd"], (i >> 8) & 0xFFFF, i & 0xFF)
"""
out = subprocess.run([py, "-c", rs_script, rs_dbc] + rs_lines, capture_output=True, text=True)
rows = [l.split() for l in out.stdout.splitlines()]
worst, names_ok = 0.0, len(rows) == len(rs_cases)
for case, row in zip(rs_cases, rows):
    names_ok &= row[0] == "RS_MOTION_2" and row[6] == "2"
    tau = int(row[5]) * 120.0 / 65535 - 60.0
    got = [float(x) for x in row[1:5]] + [tau]
    for k, ((lo, hi), want, have) in enumerate(zip(RS03, case, got)):
        worst = max(worst, abs(have - min(max(want, lo), hi)) / ((hi - lo) / 65535))
check(out.returncode == 0 and names_ok and worst <= 1.0,
      "robstride: %d setpoints decode (data by the DBC, torque from the identifier) within %.2f of a 16-bit step %s"
      % (len(rows), worst, out.stderr.strip()[-200:]))
fb_script = r"""
import sys, cantools
db = cantools.database.load_file(sys.argv[1], frame_id_mask=0x1F0000FF)
m = db.get_message_by_frame_id(0x02000AFD)
s = m.decode(bytes.fromhex("A6D4808C7FFF0140"))
print(m.name, round(s["position"], 6), round(s["velocity"], 6), round(s["torque"], 6), s["temperature"])
"""
out = subprocess.run([py, "-c", fb_script, rs_dbc], capture_output=True, text=True)
want = [42708 * 25.14 / 65535 - 12.57, 32908 * 40.0 / 65535 - 20.0, 32767 * 120.0 / 65535 - 60.0, 32.0]
got = out.stdout.split()
check(len(got) == 5 and got[0] == "RS_FEEDBACK" and all(abs(float(g) - w) < 1e-5 for g, w in zip(got[1:], want)),
      "robstride: a captured RS03 feedback (motor 10 to host 0xFD) decodes to the manual's fields (%s)"
      % (out.stdout + out.stderr).strip()[-200:])
with tempfile.TemporaryDirectory() as d:
    cfg = os.path.join(d, "robstride.yaml")
    open(cfg, "w").write(open(os.path.join(config, "paper-hexapod-robstride.yaml")).read() +
                         "\ndaemon:\n  auto_enable: true\n")
    log, bus = os.path.join(d, "rs.lcmlog"), os.path.join(d, "rs.candump")
    subprocess.run([os.path.join(build, "hexforce-replay"), "--config", cfg, "--scenario",
                    os.path.join(source, "sim_replay", "scenarios", "paper-crawl.yaml"),
                    "--write-log", log, "--cycles", "0.5", "--rate", "500"], check=True, capture_output=True)
    subprocess.run([os.path.join(build, "hexforced"), "--config", cfg, "--dry-run=" + bus, "--input-log", log],
                   check=True, capture_output=True)
    frames = sum(1 for _ in open(bus))
    out = subprocess.run([py, os.path.join(source, "tests", "lib", "dbc_decode.py"), "--mask", "0x1F0000FF", rs_dbc,
                          bus], capture_output=True, text=True)
    got = dict(w.split("=", 1) for w in out.stdout.split() if "=" in w)
    check(out.returncode == 0 and got.get("bad") == "0" and int(got.get("RS_MOTION", 0)) > 0 and
          int(got.get("RS_ENABLE", 0)) == 18 and int(got.get("RS_WRITE", 0)) == 36 and
          sum(int(v) for k, v in got.items() if k != "bad") == frames,
          "robstride: every one of the %d frames of a crawl's recording decodes: motion frames, 18 enables, "
          "36 parameter writes (%s)" % (frames, (out.stdout + out.stderr).strip()[-300:]))
    out = subprocess.run([py, os.path.join(source, "tests", "lib", "dbc_decode.py"), rs_dbc, bus],
                         capture_output=True, text=True)
    check("bad=0" not in out.stdout, "negative control: unmasked, the motion frames' torque in the identifier "
          "names no message (%s)" % out.stdout.strip()[:120])

# Damiao (DM-J8009: +-12.5 rad, +-45 rad/s, +-54 N m; CAN ids 1-3, master
# ids 0x11-0x13): hexforce-motor's setpoints (the operator's word that the
# drive is brought up) decoded within one step; a feedback laid out here
# from the manual (state 1, CAN id 2, p 0x9000, v 0x7FF, t 0xA00, 35 and 41
# deg C); a register request.
dm_dbc = os.path.join(build, "hexforce-damiao-dm-j8009.dbc")
DM = ((-12.5, 12.5), (-45.0, 45.0), (0.0, 500.0), (0.0, 5.0), (-54.0, 54.0))
dm_cases = [(0.0, 0.0, 0.0, 0.5, 0.0), (1.0, -2.0, 100.0, 2.5, 10.0), (12.5, 45.0, 500.0, 5.0, 54.0)] + [
    tuple(round(rng.choice((lo, hi)) if n % 8 == 0 else rng.uniform(lo, hi), 6) for lo, hi in DM) for n in range(30)]
dm_lines = []
for case in dm_cases:
    r = subprocess.run([motor, "--config", os.path.join(config, "paper-hexapod-damiao.yaml"), "--dry-run",
                        "--joint", "3.2", "set"] + [str(x) for x in case], capture_output=True, text=True, check=True)
    dm_lines.append(r.stdout.strip().splitlines()[-1])
dm_script = r"""
import sys, cantools
db = cantools.database.load_file(sys.argv[1])
for line in sys.argv[2:]:
    ident, data = line.split(" ")[2].split("#")
    m = db.get_message_by_frame_id(int(ident, 16))
    s = m.decode(bytes.fromhex(data))
    print(m.name, s["position"], s["velocity"], s["kp"], s["kd"], s["torque"])
"""
out = subprocess.run([py, "-c", dm_script, dm_dbc] + dm_lines, capture_output=True, text=True)
rows = [l.split() for l in out.stdout.splitlines()]
worst, names_ok = 0.0, len(rows) == len(dm_cases)
for case, row, line in zip(dm_cases, rows, dm_lines):
    names_ok &= row[0] == "DM_CMD_2"
    # every field at its top would be the bytes of a special (FB..FE): the
    # driver moves the torque down to FFA, 5 steps, and names it clamped
    # (test_damiao); within one step of that here
    guard = line.endswith("#FFFFFFFFFFFFFFFA")
    for k, ((lo, hi), bits, want, have) in enumerate(zip(DM, (16, 12, 12, 12, 12), case,
                                                         [float(x) for x in row[1:6]])):
        step = (hi - lo) / (2 ** bits - 1)
        if guard and k == 4:
            want = hi - 5 * step
        worst = max(worst, abs(have - min(max(want, lo), hi)) / step)
check(out.returncode == 0 and names_ok and worst <= 1.0,
      "damiao: %d setpoints decode within %.2f of a step (the all-top one off the specials) %s"
      % (len(rows), worst, out.stderr.strip()[-200:]))
fb_script = r"""
import sys, cantools
db = cantools.database.load_file(sys.argv[1])
m = db.get_message_by_frame_id(0x12)
s = m.decode(bytes.fromhex("1290007FFA002329"), decode_choices=False)
print(m.name, s["state"], s["motor_id"], round(s["position"], 6), round(s["velocity"], 6), round(s["torque"], 6),
      s["t_mos"], s["t_rotor"])
r = db.get_message_by_frame_id(0x7FF).decode(bytes.fromhex("0200331700000000"), decode_choices=False)
print(r["can_id"], r["op"], r["register"], r["value"])
"""
out = subprocess.run([py, "-c", fb_script, dm_dbc], capture_output=True, text=True)
want = [1, 2, 0x9000 * 25.0 / 65535 - 12.5, 0x7FF * 90.0 / 4095 - 45.0, 0xA00 * 108.0 / 4095 - 54.0, 35, 41]
got = out.stdout.split()
check(len(got) == 12 and got[0] == "DM_FEEDBACK_2" and all(abs(float(g) - w) < 1e-5 for g, w in zip(got[1:8], want))
      and got[8:] == ["2", "51", "23", "0"],
      "damiao: a feedback laid out from the manual and a TMAX read request decode to their fields (%s)"
      % (out.stdout + out.stderr).strip()[-200:])
with tempfile.TemporaryDirectory() as d:
    cfg = os.path.join(d, "damiao.yaml")
    open(cfg, "w").write(open(os.path.join(config, "paper-hexapod-damiao.yaml")).read() +
                         "\ndaemon:\n  auto_enable: true\n")
    log, bus = os.path.join(d, "dm.lcmlog"), os.path.join(d, "dm.candump")
    subprocess.run([os.path.join(build, "hexforce-replay"), "--config", cfg, "--scenario",
                    os.path.join(source, "sim_replay", "scenarios", "paper-crawl.yaml"),
                    "--write-log", log, "--cycles", "0.5", "--rate", "500"], check=True, capture_output=True)
    subprocess.run([os.path.join(build, "hexforced"), "--config", cfg, "--dry-run=" + bus, "--input-log", log],
                   check=True, capture_output=True)
    frames = sum(1 for _ in open(bus))
    out = subprocess.run([py, os.path.join(source, "tests", "lib", "dbc_decode.py"), dm_dbc, bus],
                         capture_output=True, text=True)
    got = dict(w.split("=", 1) for w in out.stdout.split() if "=" in w)
    # dry-run: no drive answers, so each bring-up stays at its first
    # request (sent step_tries times) and every command carries nothing
    check(out.returncode == 0 and got.get("bad") == "0" and int(got.get("DM_CMD", 0)) > 0 and
          int(got.get("DM_REGISTER", 0)) == 18 * 3 and
          sum(int(v) for k, v in got.items() if k != "bad") == frames,
          "damiao: every one of the %d frames of a dry-run recording decodes: commands, 18 x 3 register "
          "requests (%s)" % (frames, (out.stdout + out.stderr).strip()[-300:]))
finish()
