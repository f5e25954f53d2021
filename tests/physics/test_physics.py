#!/usr/bin/env python3
"""The closed loop in physics: the paper's hexapod (config/paper-hexapod-ak80.yaml)
in MuJoCo (hexforce-sim) under hexforced's torques, judged by what the robot
does (docs/physics.md).

  test_physics.py BUILD_DIR SOURCE_DIR vcan|dry-run

vcan: hexforced on six vcan interfaces and hexforce-sim answering as the 18
drives (natively where the kernel has vcan, else in tests/vm: label physics).
dry-run: hexforced --dry-run piped into hexforce-sim (no SocketCAN, no
replies: the native loop of the fast suite, label closed-loop).
In tests/vm the guest's simulator has its MuJoCo stepped on the host over
a world link (hexforce-sim --world, a virtio-serial port): the daemon, the
bus, the drives, the planner and the metrics stay in the guest.

Each run plays a scenario of sim_replay/scenarios/ and must meet every target
the file states (issue 13's, never from the run): hexforce-sim judges them and
prints one "target" line each. Around that, this script checks what the
simulator cannot see of itself: the whole scenario simulated, the daemon
RUNNING to the end and exiting 0, no SAFE in its log.

The pipe runs stand, crawl (3 cycles), transitions, push, both slopes, a
stand with --realtime (the wall clock, not the bus) and the walk on RobStride
drives, and compares a summary of their metrics with
tests/data/physics-golden.txt (HEXFORCE_REGENERATE=1 writes it). On vcan
the stand and the crawl, against the same golden summary, and one walk
(stand, 1.5 gait cycles, stand) on each kind of drive brought up through
its answers: CiA 402 drives (config/paper-hexapod-cia402.yaml), Damiao
drives (config/paper-hexapod-damiao.yaml), and the robot of three kinds
(config/paper-hexapod-mixed.yaml: RobStride femurs and knees, MIT and
Damiao hips, both widths of frame on every bus): the robot stands and walks
through the real daemon on the real bus; the scenarios that ask the physics
rather than the bus run on the pipe only (VCAN_RUNS).
HEXFORCE_PHYSICS_ONLY=NAME,... runs only the runs and negative controls of
those names (a developer's second look; CI runs them all).

Negative controls, each a known defect that a check must reject (the run
fails and names the target): drives applying 0.7 x their torque (a wrong
torque constant) fail the stand's height (on vcan on Damiao drives too); a ground of mu 0.17 under a
configuration that says 0.5 fails the 10 deg slope's slip; and the crawl started
in a step (`--ease 0`: the paper's crawl begins at full speed) fails the jolt
bound that its eased start meets."""
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time

build, src, transport = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2]), sys.argv[3]
# dry-run-quick (the sanitizer build: its code paths, not every scenario
# again): the stand and its negative control only
quick = transport == "dry-run-quick"
if quick:
    transport = "dry-run"
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
import hftest.netns as lcm_netns  # noqa: E402
from hftest import timing  # noqa: E402

lcm_netns.enter(build, with_lcm=False)   # daemon and simulator speak LCM; this script does not
in_vm = os.environ.get("HEXFORCE_IN_VM") == "1"
if transport == "vcan":
    if shutil.which("modprobe"):
        subprocess.run(["modprobe", "vcan"], capture_output=True)
    for n in ["can%d" % i for i in range(6)]:
        subprocess.run(["ip", "link", "add", "dev", n, "type", "vcan"], check=True)
        subprocess.run(["ip", "link", "set", n, "up"], check=True)

SCENARIOS = os.path.join(src, "sim_replay", "scenarios")
GOLDEN = os.path.join(src, "tests", "data", "physics-golden.txt")
RATE = 500          # the test configuration's daemon.rate_hz
SETTLE = 1.0        # every scenario's settle

# name, scenario file, simulated seconds (the file's duration or its plan's length), extra options
PIPE_RUNS = [("stand", "stand", 10.0, []), ("crawl", "crawl", 15.2, []),
             ("transitions", "transitions", 18.2, []), ("push", "push", 11.6, []),
             ("slope-along", "slope-along", 10.0, []), ("slope-across", "slope-across", 10.0, []),
             # friction to the true cone (issue 30): mu 0.25 on 10 deg, a push down the slope
             ("slope-low-mu", "slope-low-mu", 10.0, []), ("slope-push", "slope-push", 6.0, []),
             # a robot's session (issue 30): from its belly up, down onto it, and both with a walk
             ("stand-up", "stand-up", 9.0, []), ("sit-down", "sit-down", 14.0, []),
             ("session", "session", 27.6, []),
             # physics against the wall clock (the drives' last commands each period), not the bus
             ("stand-realtime", "stand", 4.0, ["--realtime"]),
             # the walk on RobStride drives (29-bit frames, the drive's own Kp/Kd, issue 33)
             ("walk-robstride", "walk", 8.6, ["@paper-hexapod-robstride.yaml"])]
# Drives with a bring-up through their answers (CiA 402's SDO writes,
# Damiao's registers) walk on vcan only: the dry-run pipe carries the
# daemon's frames one way. The Damiao walk, and the robot of all three kinds
# beside CiA 402 (femurs and knees RobStride, hips MIT on legs 1-3 and
# Damiao on legs 4-6, one bus a leg), are VCAN_ONLY.
VCAN_ONLY = [("walk-damiao", "walk", 8.6, ["@paper-hexapod-damiao.yaml"]),
             ("walk-mixed", "walk", 8.6, ["@paper-hexapod-mixed.yaml"])]
# on vcan: the robot stands and walks (the paper's crawl) through the real
# daemon on the real bus, stands up from its belly and sits down onto it
# (the power-down's DISABLE disabling the drives on the bus), one walk of the transitions on CiA 402 drives
# (torque only: the daemon closes the swing legs' position loop itself),
# brought up over SDO, heartbeats, SYNC-clocked PDOs, and one on the robot
# whose buses carry RobStride femurs and knees and MIT or Damiao hips (11-
# and 29-bit frames on one bus, the RobStride replies through masked
# filters, the Damiao hips brought up through their registers). The pipe's other
# scenarios (transitions, push, slopes) ask the physics, the gait and the
# force distribution, not the bus: their frames are the crawl's kind, on
# the same buses, the same drives answering, and through the pipe the same
# daemon sends the same setpoints (the VM's runs matched the pipe's to the
# printed digit). In the TCG guest a simulated second takes 3 to 6 wall
# seconds (the daemon's ticks are late there: thousands of overruns a run),
# and the VM phase is the suite's longest: those run on the pipe only.
VCAN_RUNS = [r for r in PIPE_RUNS if r[0] in ("stand", "crawl", "stand-up", "sit-down")] + VCAN_ONLY + [
    ("walk-cia402", "walk", 8.6, ["@paper-hexapod-cia402.yaml"])]
# seconds judged as a push's recovery, not as the rest: 0.2 s pushed, 1 s to
# recover, 0.5 s held (sim_metrics.h SMT_RECOVERY, SMT_RECOVERY_HOLD)
RECOVERY = {"push": 2 * 1.7, "slope-push": 1.7}
# name, scenario, seconds, the defect, the target it must fail
NEGATIVE = [("stand-weak-drives", "stand", 2.5, ["--drive-scale", "0.7"], "height_error_max"),
            # the same defect on RobStride drives: their torque reaches the joints through
            # their own frames' scaling, and a drive that applies less fails the same target
            ("stand-weak-robstride", "stand", 2.5, ["@paper-hexapod-robstride.yaml", "--drive-scale", "0.7"],
             "height_error_max"),
            # a ground slicker than the configuration says, where friction is needed: the
            # 10 deg slope asks tan 10 deg = 0.18 of it (the crawl on flat ground slid on
            # 0.15 only while the stance Kd dragged the feet with the body; eased in, with
            # the feet's velocity targets, it holds on 0.02)
            ("slope-slippery", "slope-along", 4.0, ["--ground-mu", "0.17"], "slip_max"),
            # the crawl's speed and height stepped at its start (no easing, as the paper's
            # crawl starts): the body jolts
            ("crawl-step-start", "crawl", 3.0, ["--ease", "0"], "accel_switch_ratio"),
            # a walk's stop straight into six legs (the landed tripod loaded in one period)
            ("transitions-straight-stop", "transitions", 8.5, ["--load-ramp", "0.002"], "contact_step_stop_max"),
            # the QP's friction on the fixed 4-facet pyramid (the paper's eq. 9): it gives away
            # what the cone holds, and the robot falls where physics would have held it
            ("slope-low-mu-pyramid", "slope-low-mu", 2.0, ["%friction=pyramid"], "fallen"),
            ("slope-push-pyramid", "slope-push", 4.0, ["%friction=pyramid"], "fallen"),
            # standing up, the feet take the weight from the belly in one period
            ("stand-up-straight", "stand-up", 4.5, ["--load-share", "0.001"], "contact_step_switch_max"),
            # the power-down's DISABLE while the body is still coming down (at 0.18 m): it drops
            ("sit-down-early-disable", "sit-down", 14.0, ["--disable-at", "4"], "accel_phase_max"),
            # position targets only (no foot velocities, issue 30 before item 4): the swing
            # feet trail their targets and land off them
            ("transitions-position-targets", "transitions", 6.0, ["--position-targets"], "landing_error_max")]
if quick:
    PIPE_RUNS, NEGATIVE = PIPE_RUNS[:1], NEGATIVE[:1]
if transport == "vcan":
    # the judge is the pipe's, whose negative controls run in the fast
    # suite; on vcan one of them shows that a defect still fails here, and
    # the same defect on Damiao drives (which walk on vcan only: their
    # torque reaches the joints through their own frames' scaling)
    NEGATIVE = NEGATIVE[:1] + [("stand-weak-damiao", "stand", 2.5,
                                ["@paper-hexapod-damiao.yaml", "--drive-scale", "0.7"], "height_error_max")]
if os.environ.get("HEXFORCE_PHYSICS_ONLY"):
    _only = os.environ["HEXFORCE_PHYSICS_ONLY"].split(",")
    PIPE_RUNS, VCAN_RUNS = [r for r in PIPE_RUNS if r[0] in _only], [r for r in VCAN_RUNS if r[0] in _only]
    NEGATIVE = [r for r in NEGATIVE if r[0] in _only]


def world_port():
    """In tests/vm: the virtio-serial port of the world link (run-in-vm's
    org.hexforce.world), whose far end, on the host, steps MuJoCo
    (hexforce-sim --serve-world): the guest's own would take ~280 x as long.
    None natively."""
    if not in_vm:
        return None
    base = "/sys/class/virtio-ports"
    for port in sorted(os.listdir(base)) if os.path.isdir(base) else []:
        if open(os.path.join(base, port, "name")).read().strip() == "org.hexforce.world":
            return "/dev/" + port
    sys.exit("test_physics: no org.hexforce.world port in %s: tests/vm/run-in-vm gives one when the "
             "build has hexforce-sim" % base)


WORLD = world_port() if transport == "vcan" else None

# The golden summary: these metrics of these runs, each within 10 % of the
# recorded value or its unit's floor (a regression guard inside the targets;
# runs vary by a few % with the LCM timing of the daemon's first ticks).
GOLDEN_METRICS = {
    "stand": ["height_error_max", "tilt_max", "tau_rms"],
    "crawl": ["height_error_max", "tilt_max", "slip_max", "force_error_rms", "distance", "tau_rms",
              "accel_switch_ratio", "landing_error_max"],
    "transitions": ["height_error_max", "slip_max", "force_error_rms", "accel_switch_max",
                    "accel_phase_max", "tau_rms", "contact_step_stop_max", "landing_error_max"],
    "push": ["push_displaced_max", "push_recovered_error_max", "push_recovered_tilt_max"],
    "slope-along": ["slip_max", "tilt_max"],
    "slope-across": ["slip_max", "tilt_max"],
}
FLOOR = {"mm": 0.3, "deg": 0.05, "N": 0.5, "m": 0.01, "m/s^2": 0.05, "N_m": 0.1, "": 0.05}

from hftest import check, failures, finish, passes  # noqa: E402,F401




def config(tmp, robot="paper-hexapod-ak80.yaml", mu=None, friction=None):
    """The robot's configuration for the physics runs (sim-robot-config):
    the simulated robot's links' weight and joints' friction and the gains
    tuned on it; a scenario's ground friction as the daemon's contact.mu,
    and the friction model (a defect for a negative control)."""
    path = os.path.join(tmp, "sim-%s%s%s" % ("mu%g-" % mu if mu else "", friction + "-" if friction else "", robot))
    # behaviour, not timing: a stalled guest (or a loaded machine) must not
    # make the input stale; the physics is clocked by the bus either way
    daemon = ["rate_hz=%d" % RATE, "auto_enable=true", "sched_priority=0", "lock_memory=false",
              "input_timeout_ms=%d" % timing.PHYSICS_TIMEOUT_MS, "motor_timeout_ms=%d" % timing.PHYSICS_TIMEOUT_MS,
              "heartbeat_timeout_ms=%d" % timing.PHYSICS_HEARTBEAT_TIMEOUT_MS]
    text = subprocess.run([os.path.join(src, "sim_replay", "sim", "sim-robot-config"),
                           os.path.join(src, "config", robot)] + daemon,
                          check=True, capture_output=True, text=True).stdout
    if mu:
        text = re.sub(r"(?m)^  mu: *[0-9.]+", "  mu: %g" % mu, text, count=1)
    if friction and re.search(r"(?m)^  friction: ", text):
        text = re.sub(r"(?m)^  friction: *\w+", "  friction: %s" % friction, text, count=1)
    elif friction:
        text = re.sub(r"(?m)^(  mu: .*)$", r"\1\n  friction: %s" % friction, text, count=1)
    open(path, "w").write(text)
    return path


def scenario_mu(scenario):
    """The scenario's ground friction (its "mu:"), or None: the configuration's."""
    text = open(os.path.join(SCENARIOS, "sim-%s.yaml" % scenario)).read()
    m = re.search(r"(?m)^mu: *([0-9.]+)", text)
    return float(m.group(1)) if m else None


def run_config(tmp, scenario, extra):
    """A run's configuration and its hexforce-sim options: "@FILE" another
    robot, "%friction=MODEL" the QP's friction model (a defect), the
    scenario's mu the daemon's."""
    robot = [e[1:] for e in extra if e.startswith("@")]
    friction = [e.split("=", 1)[1] for e in extra if e.startswith("%friction=")]
    options = [e for e in extra if not e.startswith(("@", "%"))]
    return config(tmp, robot[0] if robot else "paper-hexapod-ak80.yaml", scenario_mu(scenario),
                  friction[0] if friction else None), options


class Run:
    """hexforced and hexforce-sim through one scenario."""

    def __init__(self, tmp, name, cfg, scenario, seconds, extra):
        self.name, self.seconds = name, seconds
        started = time.monotonic()
        log = open(os.path.join(tmp, name + ".daemon.log"), "w")
        sim = [os.path.join(build, "hexforce-sim"), "--config", cfg,
               "--scenario", os.path.join(SCENARIOS, "sim-%s.yaml" % scenario),
               "--duration", "%g" % seconds] + extra + (["--world", WORLD] if WORLD else [])
        budget = 60 + seconds * (30 if in_vm else 4)   # wall seconds: the TCG guest runs ~10x slower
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
        self.daemon_rc = d.wait(timeout=20)
        log.close()
        self.rc, self.out, self.err, self.log = r.returncode, r.stdout, r.stderr, open(log.name).read()
        print("-- %s (%s, %.1f s wall)\n%s" % (name, transport, time.monotonic() - started, r.stdout.strip()),
              flush=True)
        if r.returncode not in (0, 1):
            print(r.stderr)
        self.metrics, self.units, self.targets = {}, {}, {}
        for line in self.out.splitlines():
            p = line.split()
            if len(p) >= 3 and p[0] == "metric":
                self.metrics[p[1]] = float(p[2])
                self.units[p[1]] = p[3] if len(p) > 3 and not p[3].startswith("(") else ""
            if len(p) >= 2 and p[0] == "target":
                self.targets[p[1].rstrip(":")] = (line.endswith(": ok") or ": ok " in line, line)

    def ran_whole(self):
        """The scenario simulated and judged to its end, the daemon RUNNING throughout."""
        m = self.metrics
        want = 0.9 * (self.seconds - SETTLE - RECOVERY.get(self.name, 0.0)) * RATE
        check(m.get("simulated", 0) >= self.seconds - 0.01 and m.get("samples", 0) >= want,
              "%s: %.3f of %.3f s simulated, %d periods judged (>= %d)"
              % (self.name, m.get("simulated", 0), self.seconds, m.get("samples", 0), want))
        check(self.daemon_rc == 0, "%s: hexforced ran to the end and exits 0 on SIGTERM (%s)"
              % (self.name, self.daemon_rc))
        safe = [l for l in self.log.splitlines() if "-> SAFE" in l]
        check(not safe, "%s: no SAFE transition in the daemon's log (%s)" % (self.name, safe[:2]))

    def met(self):
        """Every target of the scenario met (hexforce-sim exit 0)."""
        check(len(self.targets) >= 4, "%s: the scenario states its targets (%d)" % (self.name, len(self.targets)))
        for name, (ok, line) in sorted(self.targets.items()):
            check(ok, "%s: %s" % (self.name, line))
        check(self.rc == 0, "%s: hexforce-sim exits 0: every target met, no fall (%d)" % (self.name, self.rc))


def golden(runs):
    """The summary against tests/data/physics-golden.txt (or regenerate it)."""
    lines = []
    for name, keys in GOLDEN_METRICS.items():
        if name not in runs and transport == "vcan":
            continue   # a pipe-only run
        for k in keys:
            r = runs[name]
            lines.append("%s %s %.3f %s" % (name, k, r.metrics.get(k, float("nan")), r.units.get(k, "") or "-"))
    if os.environ.get("HEXFORCE_REGENERATE") == "1" and transport == "dry-run":
        with open(GOLDEN, "w") as f:
            f.write("# tests/physics/test_physics.py's golden summary (HEXFORCE_REGENERATE=1 ctest -R physics_pipe)\n"
                    "# run metric value unit; each must stay within 10 % or its unit's floor\n")
            f.write("\n".join(lines) + "\n")
        print("regenerated " + GOLDEN)
        return
    want = {}
    for line in open(GOLDEN):
        if line.strip() and not line.startswith("#"):
            run, key, value, unit = line.split()
            want[(run, key)] = (float(value), "" if unit == "-" else unit)
    for line in lines:
        run, key, value, unit = line.split()
        got = float(value)
        ref, ref_unit = want.get((run, key), (None, None))
        if ref is None:
            check(False, "golden: %s %s is not in %s (HEXFORCE_REGENERATE=1)" % (run, key, GOLDEN))
            continue
        tol = max(0.1 * abs(ref), FLOOR.get(ref_unit, 0.05))
        check(abs(got - ref) <= tol, "golden: %s %s %.3f against %.3f %s (within %.3f)"
              % (run, key, got, ref, ref_unit, tol))


def rendered(tmp, cfg):
    """MuJoCo's offscreen renderer (sim_replay/sim/sim_render.py, EGL) draws a run: frames that show something."""
    trace, model, gif = (os.path.join(tmp, f) for f in ("render.csv", "render.xml", "render.gif"))
    Run(tmp, "render", cfg, "stand", 1.5, ["--trace-csv", trace, "--model-xml", model])
    python = os.path.join(src, "build", "render-venv", "bin", "python")
    r = subprocess.run([python, os.path.join(src, "sim_replay", "sim", "sim_render.py"), model, trace, gif,
                        "--fps", "4"], capture_output=True, text=True, timeout=120)
    print(r.stdout + r.stderr)
    frames, spread = 0, 0
    if r.returncode == 0:
        check_pixels = subprocess.run(
            [python, "-c", "import sys; from PIL import Image, ImageStat\n"
             "im = Image.open(sys.argv[1]); n = im.n_frames\n"
             "print(n, max(ImageStat.Stat(im.convert('L')).stddev))", gif],
            capture_output=True, text=True, timeout=60)
        if check_pixels.returncode == 0:
            frames, spread = check_pixels.stdout.split()
    check(r.returncode == 0 and int(frames) >= 5 and float(spread) > 10,
          "render: MuJoCo offscreen drew %s frames of the run, grey spread %s (> 10: not blank)" % (frames, spread))


def world_link(tmp, cfg):
    """The physics over a world link (hexforce-sim --serve-world, the VM's
    way) is the physics here, to the last printed digit; and a link that
    dies mid-run ends the run with exit 2, naming it (its negative
    control: a run that went on, or passed, without its physics)."""
    sock = os.path.join(tmp, "world.sock")
    srv = subprocess.Popen([os.path.join(build, "hexforce-sim"), "--serve-world", sock],
                           stderr=subprocess.DEVNULL)
    end = time.time() + 10
    while not os.path.exists(sock) and time.time() < end:
        time.sleep(0.05)
    here = Run(tmp, "link-here", cfg, "crawl", 3.0, [])
    there = Run(tmp, "link-there", cfg, "crawl", 3.0, ["--world", sock])
    lines = [[l for l in r.out.splitlines() if l.startswith(("metric", "target"))] for r in (here, there)]
    check(here.rc == 0 and there.rc == 0 and len(lines[0]) > 20 and lines[0] == lines[1],
          "world link: the crawl's %d metric and target lines over the link are those of MuJoCo here (rc %d, %d)"
          % (len(lines[0]), here.rc, there.rc))
    killer = threading.Timer(1.5, srv.kill)
    killer.start()
    cut = Run(tmp, "link-cut", cfg, "crawl", 3.0, ["--world", sock])
    killer.join()
    srv.wait(timeout=10)
    check(cut.rc == 2 and "--world %s: the world link: " % sock in cut.err,
          "world link: a link cut mid-run ends the run, exit 2, naming it (rc %d: %s)"
          % (cut.rc, cut.err.strip().splitlines()[-1:] or "no error"))


def main():
    tmp = os.path.join(build, "physics-" + transport)
    shutil.rmtree(tmp, ignore_errors=True)
    os.makedirs(tmp)
    cfg = config(tmp)

    runs = {}
    for name, scenario, seconds, extra in (PIPE_RUNS if transport == "dry-run" else VCAN_RUNS):
        run_cfg, extra = run_config(tmp, scenario, extra)
        r = runs[name] = Run(tmp, name, run_cfg, scenario, seconds, extra)
        r.ran_whole()
        r.met()

    for name, scenario, seconds, defect, target in NEGATIVE:
        run_cfg, options = run_config(tmp, scenario, defect)
        r = Run(tmp, name, run_cfg, scenario, seconds, options)
        ok, line = r.targets.get(target, (True, "no %s target line" % target))
        check(r.rc == 1 and not ok, "negative control: %s (%s) is rejected: %s"
              % (name, " ".join(defect), line))

    if not quick:
        # on vcan too: the bus, its replies and the drives' emulation give
        # the pipe's physics (the VM's runs matched it to the printed digit)
        golden(runs)
    if transport == "dry-run" and not quick:
        rendered(tmp, cfg)
        world_link(tmp, cfg)

    print("%d checks passed, %d failed" % (len(passes), len(failures)))
    for f in failures:
        print("FAIL " + f)
    sys.exit(1 if failures else 0)


main()
