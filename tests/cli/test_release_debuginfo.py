#!/usr/bin/env python3
"""A Release build carries debug information (issue 32: its -dbgsym package
once held none): a Release tree of this source is configured, one command
built, and its DWARF (.debug_info, .debug_line) looked for. Negative control:
the same binary with its debug sections stripped must be found without.

Usage: test_release_debuginfo.py BUILD_DIR SOURCE_DIR"""
import os
import subprocess
import sys
import tempfile

build, source = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, failures, finish, passes  # noqa: E402,F401
from hftest.elf import has_dwarf  # noqa: E402


with tempfile.TemporaryDirectory(dir=build) as d:
    rel = os.path.join(d, "release")
    r = subprocess.run(["cmake", "-S", source, "-B", rel, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
                        "-DHEXFORCE_SIM=OFF", "-DHEXFORCE_SPY=OFF"], capture_output=True, text=True, timeout=600)
    if r.returncode == 0:
        r = subprocess.run(["cmake", "--build", rel, "--target", "hexforce-command"], capture_output=True,
                           text=True, timeout=1000)
    exe, stripped = os.path.join(rel, "hexforce-command"), os.path.join(d, "stripped")
    check(r.returncode == 0 and os.path.exists(exe), "a Release tree builds hexforce-command (%s)"
          % (r.stdout + r.stderr).strip()[-200:])
    if os.path.exists(exe):
        subprocess.run(["objcopy", "--strip-debug", exe, stripped], check=True)
        check(has_dwarf(exe), "the Release build's command carries DWARF (.debug_info, .debug_line) for its -dbgsym")
        check(not has_dwarf(stripped), "negative control: the same binary stripped of its debug sections has none")
finish()
