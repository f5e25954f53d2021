#!/usr/bin/env python3
"""Soak: hexforced for a while at a given rate, fed body states over LCM udpm
inside a network namespace of its own, frames to /dev/null (--dry-run).
Samples the daemon's RSS, open descriptors, overruns and wake-up latency
every --every seconds and prints them; fails (exit 1) if RSS grows by more
than --max-rss-growth KiB after the warm-up sample, if any descriptor is
added, or if the daemon stops.

  bench/soak.py BUILD_DIR CONFIG [--minutes M] [--rate HZ] [--every S]
                [--max-rss-growth KIB]

Python's LCM comes from PyPI in BUILD_DIR/lcm-venv (created on first use)."""
import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time

ap = argparse.ArgumentParser()
ap.add_argument("build")
ap.add_argument("config")
ap.add_argument("--minutes", type=float, default=10.0)
ap.add_argument("--rate", type=float, default=1000.0)
ap.add_argument("--every", type=float, default=30.0)
ap.add_argument("--max-rss-growth", type=float, default=64.0)
args = ap.parse_args()
build = os.path.abspath(args.build)

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "lib"))  # hftest
import hftest.netns as lcm_netns  # noqa: E402

lcm_netns.enter(build)
import lcm  # noqa: E402
import hexforce  # noqa: E402

URL = lcm_netns.URL
with tempfile.TemporaryDirectory() as tmp:
    cfg = os.path.join(tmp, "soak.yaml")
    open(cfg, "w").write(open(args.config).read() +
                         "\ndaemon:\n  auto_enable: true\n  auto_recover: true\n  rate_hz: %g\n"
                         "  motor_timeout_ms: 0\n" % args.rate)
    err = open(os.path.join(tmp, "stderr"), "w")
    p = subprocess.Popen([os.path.join(build, "hexforced"), "--config", cfg, "--dry-run=/dev/null",
                          "--lcm-url", URL], stderr=err)
    lc = lcm.LCM(URL)
    latest = [None]
    lc.subscribe("HEXFORCE_STATUS", lambda ch, d: latest.__setitem__(0, hexforce.status_t.decode(d)))
    stop = threading.Event()

    def feed():
        import math
        A, B = 0.25, 0.61
        hips = [(0, A), (B / 2, -A), (-B / 2, -A), (0, -A), (B / 2, A), (-B / 2, A)]
        seq = 1
        while not stop.is_set():
            m = hexforce.body_state_t()
            m.utime, m.seq = int(time.time() * 1e6), seq
            m.position, m.orientation = [0, 0, 0.35], [1, 0, 0, 0]
            m.feet = [[hx + 0.2 * math.cos(math.atan2(hy, hx)), hy + 0.2 * math.sin(math.atan2(hy, hx)), 0.0]
                      for hx, hy in hips]
            m.mode, m.delta = [1] * 6, 1.0
            m.load = [0, 0, -250 + 20 * math.sin(seq * 0.01), 0, 0, 0]
            lc.publish("HEXFORCE_BODY_STATE", m.encode())
            seq += 1
            time.sleep(0.002)

    def handle():
        while not stop.is_set():
            lc.handle_timeout(100)

    for f in (feed, handle):
        threading.Thread(target=f, daemon=True).start()

    def sample():
        rss = fds = None
        for line in open("/proc/%d/status" % p.pid):
            if line.startswith("VmRSS:"):
                rss = int(line.split()[1])
        fds = len(os.listdir("/proc/%d/fd" % p.pid))
        return rss, fds

    print("soak: %.1f min at %g Hz, a sample every %g s" % (args.minutes, args.rate, args.every))
    print("%8s %10s %5s %10s %10s %10s %8s %9s" % ("t (s)", "RSS (KiB)", "fds", "ticks", "overruns",
                                                 "wake p99", "state", "inputs"))
    t0 = time.time()
    samples = []
    ok = True
    while time.time() - t0 < args.minutes * 60:
        time.sleep(min(args.every, max(0.0, args.minutes * 60 - (time.time() - t0))))
        if p.poll() is not None:
            print("FAIL hexforced exited with %s" % p.returncode)
            ok = False
            break
        rss, fds = sample()
        s = latest[0]
        samples.append((time.time() - t0, rss, fds))
        print("%8.0f %10d %5d %10s %10s %10s %8s %9s" % (
            time.time() - t0, rss, fds, s.ticks if s else "-", s.overruns if s else "-",
            "%.0f us" % s.wake_p99_us if s else "-",
            ["IDLE", "RUNNING", "SAFE", "ESTOP"][s.state] if s else "-", s.inputs_received if s else "-"),
            flush=True)
    stop.set()
    p.terminate()
    rc = p.wait(timeout=10)
    err.close()
    if rc != 0:
        print("FAIL exit status %d" % rc)
        ok = False
    if len(samples) >= 2:
        base = samples[0]
        growth = max(r for _, r, _ in samples) - base[1]
        fd_growth = max(f for _, _, f in samples) - base[2]
        print("RSS growth after the first sample: %d KiB (limit %g); descriptors: %+d"
              % (growth, args.max_rss_growth, fd_growth))
        if growth > args.max_rss_growth:
            print("FAIL RSS grew by %d KiB" % growth)
            ok = False
        if fd_growth > 0:
            print("FAIL descriptors grew by %d" % fd_growth)
            ok = False
    else:
        print("FAIL fewer than two samples")
        ok = False
    print("soak: %s" % ("ok" if ok else "FAILED"))
    sys.exit(0 if ok else 1)
