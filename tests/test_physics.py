#!/usr/bin/env python3
"""The closed loop in physics: the paper's hexapod (config/paper-hexapod-ak80.yaml)
in MuJoCo (hexforce-sim) under hexforced's torques, judged by what the robot
does (docs/physics.md).

  test_physics.py BUILD_DIR SOURCE_DIR vcan|dry-run

vcan: hexforced on six vcan interfaces and hexforce-sim answering as the 18
drives (natively where the kernel has vcan, else in tests/vm: label physics).
dry-run: hexforced --dry-run piped into hexforce-sim (no SocketCAN, no
replies: the native loop of the fast suite).

Runs and targets (issue 13; a threshold from the issue's spec, never from
the run): stand (height error <= 2 mm, roll/pitch <= 0.5 deg, no fall),
push (60 N lateral for 0.2 s while standing: within 5 mm and 1 deg of the
plan 1 s after it, no fall; the push while crawling is not met yet),
crawl (>= 3 gait cycles: height <= 10 mm, roll/pitch <= 2 deg, slip <= 2 mm
per stance, force fidelity RMS <= 5 N, the planned distance travelled,
no fall), and a negative control: the stand with every drive applying 0.7 x
its torque (a wrong torque constant) must fail the stand's height target.
slope (10 s standing on 10 deg, across and along it, mu 0.5: slip <= 1 mm).
The daemon must stay RUNNING from its auto_enable to the end. The vcan run
judges the bus path with the stand, the crawl and the negative control; in
the VM, where MuJoCo runs ~300x slower, with one gait cycle (the suite's
time budget); the pipe judges 3 cycles, the push and the slopes."""
import os
import re
import shutil
import signal
import subprocess
import sys
import time

build, src, transport = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2]), sys.argv[3]
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lcm_netns  # noqa: E402

lcm_netns.enter(build, with_lcm=False)   # daemon and simulator speak LCM; this script does not
in_vm = os.environ.get("HEXFORCE_IN_VM") == "1"
if transport == "vcan":
    if shutil.which("modprobe"):
        subprocess.run(["modprobe", "vcan"], capture_output=True)
    for n in ["can%d" % i for i in range(6)]:
        subprocess.run(["ip", "link", "add", "dev", n, "type", "vcan"], check=True)
        subprocess.run(["ip", "link", "set", n, "up"], check=True)

passes, failures = [], []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    (passes if cond else failures).append(what)


def config(tmp):
    path = os.path.join(tmp, "sim.yaml")
    text = open(os.path.join(src, "config", "paper-hexapod-ak80.yaml")).read()
    # behaviour, not timing: a stalled guest (or a loaded machine) must not
    # make the input stale; the physics is clocked by the bus either way
    text += ("\ndaemon:\n  rate_hz: 500\n  auto_enable: true\n  sched_priority: 0\n"
             "  lock_memory: false\n  input_timeout_ms: 400\n  motor_timeout_ms: 400\n")
    open(path, "w").write(text)
    return path


def metrics(out):
    m = {}
    for line in out.splitlines():
        p = line.split()
        if len(p) >= 3 and p[0] == "metric":
            m[p[1]] = float(p[2])
    return m


def run(tmp, name, cfg, sim_args, seconds):
    """hexforced and hexforce-sim for `seconds` simulated: (sim rc, stdout, daemon log)."""
    log = open(os.path.join(tmp, name + ".daemon.log"), "w")
    sim = [os.path.join(build, "hexforce-sim"), "--config", cfg, "--duration", str(seconds)] + sim_args
    budget = 60 + seconds * (60 if in_vm else 4)   # wall seconds: the guest runs MuJoCo 300x slower
    if transport == "dry-run":
        d = subprocess.Popen([os.path.join(build, "hexforced"), "--config", cfg, "--dry-run"],
                             stdout=subprocess.PIPE, stderr=log)
        r = subprocess.run(sim + ["--dry-run-input"], stdin=d.stdout, capture_output=True, text=True,
                           timeout=budget)
    else:
        d = subprocess.Popen([os.path.join(build, "hexforced"), "--config", cfg], stderr=log)
        end = time.time() + 30
        while time.time() < end and d.poll() is None and \
                not re.search(r"hexforced [^:]+: \d+ bus\(es\)", open(log.name).read()):
            time.sleep(0.05)
        r = subprocess.run(sim, capture_output=True, text=True, timeout=budget)
    d.send_signal(signal.SIGTERM)
    daemon_rc = d.wait(timeout=20)
    log.close()
    daemon_log = open(log.name).read()
    print("-- %s (%s)\n%s" % (name, transport, r.stdout.strip()), flush=True)
    if r.returncode not in (0, 1):
        print(r.stderr)
    check(daemon_rc == 0, "%s: hexforced ran to the end and exits 0 on SIGTERM (%s)" % (name, daemon_rc))
    # the whole run was simulated and judged (a daemon that died would end it early: stdin's end)
    m = metrics(r.stdout)
    settle = float(sim_args[sim_args.index("--settle") + 1]) if "--settle" in sim_args else 1.0
    want = 0.9 * (seconds - settle) * 500
    check(m.get("simulated", 0) >= seconds - 0.01 and m.get("samples", 0) >= want,
          "%s: %.3f of %.3f s simulated, %d periods judged (>= %d)"
          % (name, m.get("simulated", 0), seconds, m.get("samples", 0), want))
    return r.returncode, r.stdout, daemon_log


def daemon_ran(name, out, log):
    m = re.search(r"daemon (\S+) \(([^)]*)\), (\d+) status messages not RUNNING after RUNNING", out)
    check(m is not None and m.group(1) == "RUNNING" and m.group(3) == "0",
          "%s: the daemon RUNNING from auto_enable to the end (%s)" % (name, m.group(0) if m else out[-200:]))
    safe = [l for l in log.splitlines() if "-> SAFE" in l]
    check(not safe, "%s: no SAFE transition in the daemon's log (%s)" % (name, safe[:2]))


def main():
    tmp = os.path.join(build, "physics-" + transport)
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    cfg = config(tmp)

    vm_short = transport == "vcan" and in_vm   # MuJoCo under TCG: ~14 s of wall a simulated s
    rc, out, log = run(tmp, "stand", cfg, ["--scenario", "stand", "--settle", "1"], 3 if vm_short else 4)
    m = metrics(out)
    check(rc == 0 and m.get("fallen") == 0, "stand: no fall")
    check(m.get("height_error_max", 1e9) <= 2.0, "stand: height error %.3f mm <= 2 mm" % m.get("height_error_max", -1))
    check(m.get("tilt_max", 1e9) <= 0.5, "stand: roll/pitch %.3f deg <= 0.5 deg" % m.get("tilt_max", -1))
    daemon_ran("stand", out, log)

    cycles = 1 if vm_short else 3
    seconds = 1.0 + cycles * 22 * 0.2 + 0.2   # 1 s standing, then 3 gait cycles of 22 tp
    rc, out, log = run(tmp, "crawl", cfg, ["--scenario", "crawl", "--settle", "1"], seconds)
    m = metrics(out)
    planned = 0.04 * (seconds - 1.0)   # the paper's crawl at 0.04 m/s
    check(rc == 0 and m.get("fallen") == 0, "crawl: no fall over %d gait cycles" % cycles)
    check(abs(m.get("distance", 0) - planned) <= 0.05 * planned,
          "crawl: %.3f m travelled, planned %.3f m (within 5 %%)" % (m.get("distance", -1), planned))
    check(m.get("height_error_max", 1e9) <= 10.0, "crawl: height error %.3f mm <= 10 mm" % m.get("height_error_max", -1))
    check(m.get("tilt_max", 1e9) <= 2.0, "crawl: roll/pitch %.3f deg <= 2 deg" % m.get("tilt_max", -1))
    check(m.get("slip_max", 1e9) <= 2.0, "crawl: slip %.3f mm <= 2 mm per stance" % m.get("slip_max", -1))
    check(m.get("force_error_rms", 1e9) <= 5.0,
          "crawl: force fidelity RMS %.3f N <= 5 N (measured contact force against the commanded)"
          % m.get("force_error_rms", -1))
    check(m.get("tau_ratio_max", 1e9) <= 1.0, "crawl: |tau| / tau_max %.3f <= 1" % m.get("tau_ratio_max", -1))
    check(m.get("force_samples", 0) >= 3 * 0.9 * (seconds - 1.0) * 500,
          "crawl: force fidelity judged on %d stance foot periods (three feet or more a period)"
          % m.get("force_samples", 0))
    daemon_ran("crawl", out, log)

    # push: 60 N lateral for 0.2 s while standing; back within 5 mm and 1 deg
    # of the plan 1 s after it ends, no fall. (While crawling the target is
    # not met: a tripod has no distribution within friction and the knees'
    # 18 N m under that push, the daemon goes SAFE and the robot falls;
    # docs/physics.md. Not judged here until it is.)
    pushes = (("push-stand", "stand", 2.0, 4.5),) if transport == "dry-run" else ()
    for name, scenario, at, seconds in pushes:
        rc, out, log = run(tmp, name, cfg, ["--scenario", scenario, "--push-at", "%g:60" % at,
                                            "--settle", "%g" % (at + 1.2)], seconds)
        m = metrics(out)
        check(rc == 0 and m.get("fallen") == 0, "%s: no fall under a 60 N push at %g s" % (name, at))
        # the positive control: 60 N x 0.2 s = 12 N s on 25.5 kg is 0.47 m/s;
        # against the 2 Hz body loop that moves it over a centimetre
        check(m.get("displaced_max", 0) >= 5.0,
              "%s: the push moved the body %.3f mm (>= 5 mm: it acted)" % (name, m.get("displaced_max", -1)))
        back = max(m.get("path_error_max", 1e9), m.get("height_error_max", 1e9))
        check(back <= 5.0, "%s: within %.3f mm of the plan 1 s after the push (<= 5 mm)" % (name, back))
        check(m.get("tilt_max", 1e9) <= 1.0, "%s: roll/pitch %.3f deg 1 s after it (<= 1 deg)"
              % (name, m.get("tilt_max", -1)))
        daemon_ran(name, out, log)

    # slope: standing 10 s on 10 deg, across and along it, mu 0.5: slip <= 1 mm
    slopes = (("slope-along", "0"), ("slope-across", "90")) if transport == "dry-run" else ()
    for name, heading in slopes:
        rc, out, log = run(tmp, name, cfg, ["--scenario", "stand", "--slope", "10",
                                            "--slope-heading", heading, "--settle", "1"], 10)
        m = metrics(out)
        check(rc == 0 and m.get("fallen") == 0, "%s: no fall on a 10 deg slope" % name)
        check(m.get("slip_max", 1e9) <= 1.0, "%s: slip %.3f mm over 10 s (<= 1 mm)" % (name, m.get("slip_max", -1)))
        daemon_ran(name, out, log)

    # negative control: the same stand with mis-scaled drives must fail its target
    rc, out, log = run(tmp, "stand-weak-drives", cfg, ["--scenario", "stand", "--settle", "1",
                                                        "--drive-scale", "0.7"], 2 if vm_short else 2.5)
    m = metrics(out)
    daemon_ran("stand-weak-drives", out, log)   # sagging, not SAFE: the drives are the defect
    check(m.get("height_error_max", 0) > 2.0,
          "negative control: drives at 0.7 x torque sag %.3f mm, over the 2 mm target: the check rejects it"
          % m.get("height_error_max", -1))

    print("%d checks passed, %d failed" % (len(passes), len(failures)))
    for f in failures:
        print("FAIL " + f)
    sys.exit(1 if failures else 0)


main()
