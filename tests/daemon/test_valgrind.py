#!/usr/bin/env python3
"""The daemon's replay run under valgrind memcheck: one gait cycle of the
crawl (an LCM log of body states) through hexforced --input-log --dry-run,
and its verification, with no memcheck error and no definite leak.

Usage: test_valgrind.py BUILD_DIR SOURCE_DIR"""
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, finish  # noqa: E402

build, src = sys.argv[1], sys.argv[2]
VG = ["valgrind", "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite",
      "--track-origins=yes", "-q"]
with tempfile.TemporaryDirectory() as d:
    cfg = os.path.join(d, "robot.yaml")
    open(cfg, "w").write(open(os.path.join(src, "config", "paper-hexapod-ak80.yaml")).read() +
                         "\ndaemon:\n  auto_enable: true\n  sched_priority: 0\n  lock_memory: false\n")
    log, bus = os.path.join(d, "crawl.lcmlog"), os.path.join(d, "bus.candump")
    subprocess.run([os.path.join(build, "hexforce-replay"), "--config", cfg, "--write-log", log,
                    "--cycles", "1"], check=True, capture_output=True)
    for name, cmd in (
            ("hexforced --input-log", [os.path.join(build, "hexforced"), "--config", cfg,
                                       "--dry-run=" + bus, "--input-log", log]),
            ("hexforce-replay --verify-log", [os.path.join(build, "hexforce-replay"), "--config", cfg,
                                              "--verify-log", bus])):
        r = subprocess.run(VG + cmd, capture_output=True, text=True)
        ok = r.returncode == 0 and "== " not in r.stderr.replace("==\n", "")
        if not check(ok, "%s under memcheck: exit %d" % (name, r.returncode)):
            print(r.stderr[-3000:])
    n = sum(1 for _ in open(bus))
    check(n > 39000, "the run went through: %d frames" % n)
finish()
