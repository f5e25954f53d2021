#!/usr/bin/env python3
"""hexforce-motor as a person runs it: --dry-run frames in candump format,
the bus-budget table and its refusal, clear usage errors. With --vcan
(label vcan, as root with the vcan module): the same frames really go out
on six virtual interfaces, captured with candump."""
import os
import re
import subprocess
import sys
import tempfile
import time

motor, config = sys.argv[1], sys.argv[2]
vcan = "--vcan" in sys.argv
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, failures, finish, passes  # noqa: E402,F401




def run(*args):
    return subprocess.run([motor, *args], capture_output=True, text=True, timeout=60)


line_re = re.compile(r"^\(\d+\.\d{6}\) (\S+) ([0-9A-F]{3})#([0-9A-F]*)$")
ak80 = os.path.join(config, "paper-hexapod-ak80.yaml")

if not vcan:
    r = run("--config", ak80, "--dry-run", "--joint", "2.2", "set", "0", "0", "0", "0", "0")
    m = line_re.match(r.stdout.strip())
    check(r.returncode == 0 and m and m.groups() == ("can1", "002", "7FFF7FF0000007FF"),
          "all-zero setpoint of leg 2 femur: can1 002#7FFF7FF0000007FF (got %r)" % r.stdout)
    r = run("--config", ak80, "--dry-run", "--all", "enable")
    lines = r.stdout.splitlines()
    check(len(lines) == 18 and all(l.endswith("#FFFFFFFFFFFFFFFC") for l in lines), "enable --all: 18 FC frames")
    check(sorted({line_re.match(l).group(1) for l in lines}) == ["can%d" % i for i in range(6)],
          "one interface per leg")
    r = run("--config", ak80, "--dry-run", "--joint", "1.1", "zero")
    check([l[-2:] for l in r.stdout.splitlines()] == ["FD", "FE"], "zero: exit motor mode (FD) before FE")
    r = run("--config", ak80, "budget", "1000")
    check(r.returncode == 0 and r.stdout.count("75.0%") == 6, "budget at 1 kHz: six buses at 75 %")
    r = run("--config", ak80, "budget", "1500")
    check(r.returncode == 2 and "REFUSED" in r.stdout and "refused" in r.stderr, "budget at 1.5 kHz: refused, exit 2")
    import json
    for rate, load, verdict, rc in (("1000", 0.75, "ok", 0), ("1500", 1.125, "refused", 2)):
        r = run("--config", ak80, "--json", "budget", rate)
        try:
            j = json.loads(r.stdout)
        except ValueError:
            j = {}
        buses = j.get("buses", [])
        check(r.returncode == rc and j.get("rate_hz") == float(rate) and j.get("ok") == (rc == 0) and
              [b["bus"] for b in buses] == ["can%d" % i for i in range(6)] and
              all(b["motors"] == 3 and abs(b["load"] - load) < 1e-9 and b["verdict"] == verdict for b in buses),
              "budget --json at %s Hz: six buses, load %.3f, %s, exit %d (%s)" % (rate, load, verdict, rc, r.stdout[:120]))
    r = run("--config", ak80, "--joint", "7.1", "enable")
    check(r.returncode == 2 and "--joint" in r.stderr, "bad joint: exit 2 naming --joint")
    r = run("--config", ak80, "--dry-run", "--joint", "1.1", "set", "nan", "0", "0", "0", "0")
    check(r.returncode == 2 and "Q = 'nan'" in r.stderr, "NaN setpoint refused, naming the field")
    r = run("--config", ak80, "--dry-run", "--joint", "1.1", "set", "99", "0", "0", "0", "0")
    check(r.returncode == 0 and "clamped" in r.stderr and r.stdout.strip().endswith("FFFF7FF0000007FF"),
          "out-of-range position clamped, and said so")
    r = run("--config", "/nonexistent.yaml", "--all", "enable")
    check(r.returncode == 2 and "/nonexistent.yaml" in r.stderr, "missing config: exit 2 naming it")
    # the whole file is checked, as hexforced checks it (issue 12: these loaded)
    import tempfile
    with open(ak80) as f:
        base = f.read()
    with tempfile.TemporaryDirectory() as d:
        for extra, named in (("daemonn:\n  rate_hz: 500\n", "daemonn: unknown section"),
                             ("leg:\n  l2: -0.2\n", "leg.l2: must be > 0"),
                             ("contact:\n  mu: 0.5x\n", "contact.mu: '0.5x' is not a finite number")):
            text = base
            top = extra.split(":")[0] + ":"
            if "\n" + top in text:   # replace the section the file has
                head, rest = text.split("\n" + top, 1)
                rest = rest.split("\n", 1)[1]
                while rest.startswith(" ") or rest.startswith("#"):
                    rest = rest.split("\n", 1)[1]
                text = head + "\n" + extra + rest
            else:
                text += extra
            path = os.path.join(d, "bad.yaml")
            with open(path, "w") as f:
                f.write(text)
            r = run("--config", path, "--dry-run", "--all", "enable")
            check(r.returncode == 2 and named in r.stderr, "refused, naming %r (%s)" % (named, r.stderr.strip()[-160:]))
else:
    # real interfaces hfvm0..5, a config whose joint map uses them
    names = ["hfvm%d" % i for i in range(6)]
    for n in names:
        subprocess.run(["ip", "link", "delete", "dev", n], capture_output=True)
        subprocess.run(["ip", "link", "add", "dev", n, "type", "vcan"], check=True)
        subprocess.run(["ip", "link", "set", "up", "dev", n], check=True)
    text = open(ak80).read()
    for i in range(6):
        text = text.replace("interface: can%d," % i, "interface: %s," % names[i])
    cfg = tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False)
    cfg.write(text)
    cfg.close()
    dump = subprocess.Popen(["candump", "-L", *names], stdout=subprocess.PIPE, text=True)
    time.sleep(0.8)   # candump up before the first frame (slow under TCG)
    sent = run("--config", cfg.name, "--all", "enable")
    sent2 = run("--config", cfg.name, "--all", "set", "0.1", "0", "20", "1", "2.5")
    dry = run("--config", cfg.name, "--dry-run", "--all", "set", "0.1", "0", "20", "1", "2.5")
    time.sleep(0.4)
    dump.terminate()
    out = dump.communicate(timeout=10)[0].splitlines()
    check(sent.returncode == 0 and sent2.returncode == 0, "enable and set sent on six vcan interfaces (%r %r)"
          % (sent.stderr, sent2.stderr))
    frames = [l.split(" ", 1)[1] for l in out]
    expect = [l.split(" ", 1)[1] for l in dry.stdout.splitlines()]
    check(len(frames) == 36, "candump saw 36 frames (got %d)" % len(frames))
    # candump merges its sockets in arrival order: compare per interface
    def per_if(ls):
        d = {}
        for l in ls:
            iface, frame = l.split(" ")
            d.setdefault(iface, []).append(frame)
        return d
    check(per_if(frames[18:]) == per_if(expect), "the frames on the bus are the dry-run frames, in order per interface")
    check(all(f.endswith("#FFFFFFFFFFFFFFFC") for f in frames[:18]), "the 18 enable frames first")

    # stream: an MIT drive answers only commands, so the tool asks it with a
    # command of no gains and no torque, and prints each reply on the joint
    # side (through direction and zero_offset) and on the motor side. A
    # drive on hfvm0 id 1, emulated here, answers every command with the
    # motor at raw position 35389 (1.000019 rad on an AK80-9's +-12.5 rad).
    import socket
    import struct
    import threading
    seen = []
    stop = threading.Event()
    def drive():
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        s.bind(("hfvm0",))
        s.settimeout(0.1)
        while not stop.is_set():
            try:
                can_id, dlc, data = struct.unpack("=IB3x8s", s.recv(16))
            except socket.timeout:
                continue
            if can_id != 1 or dlc != 8:
                continue
            seen.append(data.hex().upper())
            reply = bytes([1, 35389 >> 8, 35389 & 0xFF, 0x7F, 0xF7, 0xFF])
            s.send(struct.pack("=IB3x8s", 0, 6, reply.ljust(8, b"\0")))
        s.close()
    emu = threading.Thread(target=drive, daemon=True)   # (never holds the test past its end)
    emu.start()
    flipped = text.replace("{leg: 1, joint: 1, interface: hfvm0, id: 1, protocol: mit, model: AK80-9, direction: 1, zero_offset: 0.0",
                           "{leg: 1, joint: 1, interface: hfvm0, id: 1, protocol: mit, model: AK80-9, direction: -1, zero_offset: 0.25")
    check(flipped != text, "the stream test's config flips leg 1 joint 1 (direction -1, zero_offset 0.25)")
    with open(cfg.name, "w") as f:
        f.write(flipped)
    try:
        r = run("--config", cfg.name, "--joint", "1.1", "stream", "0.5")
    finally:
        stop.set()
        emu.join(timeout=5)
    motor_q = 35389 * 25.0 / 65535 - 12.5
    rows = [l for l in r.stdout.splitlines() if l.split()[1:5] == ["leg", "1", "joint", "1"]]
    check(r.returncode == 0 and len(rows) >= 10, "stream printed the drive's replies (%d rows, rc %d, %r)"
          % (len(rows), r.returncode, r.stderr[-200:]))
    got = [(float(l.split()[6]), float(l.split()[l.split().index("motor") + 1])) for l in rows]
    check(all(abs(q - (motor_q - 0.25) / -1.0) < 1e-4 and abs(m - motor_q) < 1e-4 for q, m in got),
          "each row: joint q = (motor - zero_offset) / direction = %.4f, motor %.4f (got %r)"
          % ((motor_q - 0.25) / -1.0, motor_q, got[:2]))
    check(len(seen) >= 10 and set(seen) == {"7FFF7FF0000007FF"},
          "the drive was asked only with no gains and no torque (%d commands, %r)" % (len(seen), sorted(set(seen))[:3]))
    # one master: with another sender commanding the drives (as hexforced
    # would, every 2 ms), the tool refuses and names it; the stream above,
    # with none, was the control
    busy = threading.Event()
    def other_master():
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        s.bind(("hfvm0",))
        while not busy.is_set():
            s.send(struct.pack("=IB3x8s", 2, 8, bytes.fromhex("7FFF7FF0000007FF")))
            time.sleep(0.002)
        s.close()
    master = threading.Thread(target=other_master, daemon=True)
    master.start()
    try:
        r = run("--config", cfg.name, "--joint", "1.1", "stream", "0.5")
    finally:
        busy.set()
        master.join(timeout=5)
    check(r.returncode == 1 and "another sender commands its drives (id 0x002" in r.stderr and
          "hexforced" in r.stderr and not any(l.split()[1:2] == ["leg"] for l in r.stdout.splitlines()),
          "with another master on the bus, stream refuses, naming it, and commands nothing (%s)"
          % r.stderr.strip()[-200:])
    # Damiao: enable runs the drive's bring-up through its answers (CAN
    # timeout, MIT mode, its PMAX/VMAX/TMAX against the model, FC), as
    # hexforced does; a drive emulated here from the manual's frames (not
    # the project's frames module) answers on master id 0x11. Its TMAX
    # register holding another model's (28 N m) must fail the bring-up,
    # named: the negative control.
    def damiao_drive(tmax, stop, log):
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
        s.bind(("hfvm0",))
        s.settimeout(0.1)
        regs = {21: struct.pack("<f", 12.5), 22: struct.pack("<f", 45.0), 23: struct.pack("<f", tmax),
                9: bytes(4), 10: bytes(4)}
        enabled = 0
        while not stop.is_set():
            try:
                can_id, dlc, data = struct.unpack("=IB3x8s", s.recv(16))
            except socket.timeout:
                continue
            if can_id == 0x7FF and data[0:2] == b"\x01\x00" and data[2] in (0x33, 0x55):
                if data[2] == 0x55:
                    regs[data[3]] = data[4:8]
                log.append("reg %02X %d" % (data[2], data[3]))
                s.send(struct.pack("=IB3x8s", 0x11, 8, data[0:4] + regs.get(data[3], bytes(4))))
            elif can_id == 1 and dlc == 8:
                if data == b"\xff" * 7 + b"\xfc":
                    enabled = 1
                s.send(struct.pack("=IB3x8s", 0x11, 8, bytes([enabled << 4 | 1, 0x80, 0, 0x80, 0x08, 0, 30, 30])))
        s.close()
    # (leg 1's three joints: one 11-bit protocol a bus)
    dm_text = "\n".join(l if not l.lstrip().startswith("- {leg: 1, joint:") else
                         "  - {leg: 1, joint: %s, interface: hfvm0, id: %s, master_id: %d, protocol: damiao, "
                         "model: DM-J8009, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}"
                         % (l.split("joint: ")[1][0], l.split("joint: ")[1][0], 16 + int(l.split("joint: ")[1][0]))
                         for l in text.splitlines()) + "\n"
    check("protocol: damiao" in dm_text, "the Damiao case's config has leg 1 joint 1 on a Damiao drive")
    with open(cfg.name, "w") as f:
        f.write(dm_text)
    for tmax, want_rc, named in ((54.0, 0, "brought up, enabled"),
                                 (28.0, 1, "register 23 (TMAX) is 28 on the drive, 54 in model 'DM-J8009'")):
        stop, log = threading.Event(), []
        emu = threading.Thread(target=damiao_drive, args=(tmax, stop, log), daemon=True)
        emu.start()
        time.sleep(0.3)   # its socket bound before the first request (slow under TCG)
        try:
            r = run("--config", cfg.name, "--joint", "1.1", "enable")
        finally:
            stop.set()
            emu.join(timeout=5)
        check(r.returncode == want_rc and named in r.stderr,
              "damiao enable, TMAX %g on the drive: exit %d, '%s' (exit %d, %s; the drive saw %s)"
              % (tmax, want_rc, named, r.returncode, r.stderr.strip()[-200:], log))
        check(log[:2] == ["reg 55 9", "reg 55 10"], "damiao: the CAN timeout and MIT mode written first (%s)" % log[:5])
    for n in names:
        subprocess.run(["ip", "link", "delete", "dev", n])
    os.unlink(cfg.name)

finish()
