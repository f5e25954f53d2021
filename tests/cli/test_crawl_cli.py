#!/usr/bin/env python3
"""hexforce-crawl: the paper's crawl offline, literal and feasible limits."""
import os
import re
import subprocess
import sys

crawl, config = sys.argv[1], sys.argv[2]
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, failures, finish, passes  # noqa: E402,F401




ok = subprocess.run([crawl, "--robot", config + "/paper-hexapod-ak80.yaml", "--cycles", "1"],
                    capture_output=True, text=True, timeout=120)
check(ok.returncode == 0, "AK80 limits: every tick feasible (exit %d)" % ok.returncode)
m = re.search(r"summary: (\d+) ticks, (\d+) ok", ok.stdout)
check(m is not None and m.group(1) == m.group(2) == "2200", "2200 ticks at 500 Hz, all ok")
m = re.search(r"within a phase ([0-9.]+) N, at a phase switch ([0-9.]+) N", ok.stdout)
check(m is not None and float(m.group(2)) <= float(m.group(1)), "no jump at a phase switch")
check("double (1-2-3 out)" in ok.stdout and "tripod 4-5-6" in ok.stdout, "table shows every phase")

lit = subprocess.run([crawl, "--robot", config + "/paper-hexapod.yaml", "--cycles", "0.1"],
                     capture_output=True, text=True, timeout=120)
check(lit.returncode == 1, "literal paper limits: exit 1")
check("infeasible" in lit.stdout and "torque limit" in lit.stdout, "literal: infeasible, torque limit named")

bad = subprocess.run([crawl, "--rate", "0"], capture_output=True, text=True)
check(bad.returncode == 2 and "--rate" in bad.stderr, "bad --rate: exit 2 naming it")
finish()
