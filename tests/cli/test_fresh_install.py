#!/usr/bin/env python3
"""The robot's package on a fresh Debian 12 (issue 32): a minimal bookworm
made by mmdebstrap (--variant=apt, into a folder of this test's), the
robot .deb installed into it with apt (its Depends resolved from the
archive, as on a robot computer), and then, inside it:

  - no Java: no installed package whose name says java, jre or jdk;
  - the postinst made the service user and the command key, and
    `hexforced --check-config` passes on the installed configuration;
  - the operator tools run: hexforce-motor (a dry-run enable frame),
    hexforce-solve (the tripod solved on the daemon's configuration),
    hexforce-command --help, and hexforced with hexforce-monitor, in a
    network namespace of the test's own (LCM on its loopback only): the
    monitor sees the daemon IDLE.

Negative control: the same Java judge, run on this machine (which has the
JDK the build needs), must find Java.

Needs root (mmdebstrap's root mode, chroot) and the Debian archive.
Usage: test_fresh_install.py BUILD_DIR"""
import glob
import os
import shutil
import subprocess
import sys
import tempfile

build = os.path.abspath(sys.argv[1])
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, failures, finish, passes  # noqa: E402,F401

JAVA_JUDGE = "dpkg-query -W -f '${Package}\\n' | grep -Ei 'java|jre|jdk' || true"
TRIPOD = '{"feet": [[0.0, 0.35, -0.35], [0.3823, -0.3134, -0.35], [-0.3823, -0.3134, -0.35], [0.0, -0.35, -0.35], [0.3823, 0.3134, -0.35], [-0.3823, 0.3134, -0.35]], "mode": ["stance", "stance", "stance", "swing", "swing", "swing"], "load": [-5, 10, -250, 3, 1, 2]}'   # the paper's tripod, feet 0.1 m out from the hips

if os.geteuid() != 0:
    sys.exit("test_fresh_install: needs root (mmdebstrap's root mode and chroot)")

work = tempfile.mkdtemp(prefix="hexforce-fresh-", dir=build)
try:
    pkgs = os.path.join(work, "packages")
    r = subprocess.run(["cpack", "-G", "DEB", "-B", pkgs, "--config", os.path.join(build, "CPackConfig.cmake")],
                       capture_output=True, text=True, timeout=600)
    robot = glob.glob(os.path.join(pkgs, "hexforce_*.deb"))
    check(r.returncode == 0 and len(robot) == 1, "cpack made the robot's package (%s)" % r.stderr[-200:])
    root = os.path.join(work, "root")
    deb = os.path.basename(robot[0]) if robot else "none"
    hooks = ['copy-in %s /tmp' % (robot[0] if robot else "/nonexistent"),
             'chroot "$1" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q /tmp/%s' % deb]
    cmd = ["mmdebstrap", "--variant=apt", "--quiet"] + ["--customize-hook=" + h for h in hooks] + \
          ["bookworm", root, "http://deb.debian.org/debian"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
    check(r.returncode == 0, "mmdebstrap: a fresh bookworm with only the robot's package installed (%s)"
          % (r.stdout + r.stderr).strip()[-300:])

    def inside(script, netns=False, stdin=None):
        """script in the fresh system, with its /proc (a mount namespace of
        its own, so nothing is left mounted), and with netns a network of
        its own (LCM on its loopback only)."""
        setup = 'mount -t proc proc "$1/proc" && '
        if netns:
            setup += 'ip link set lo up && ip route add 224.0.0.0/4 dev lo && '
        args = ["unshare", "-m"] + (["-n"] if netns else []) + \
               ["sh", "-c", setup + 'exec chroot "$1" sh -c "$2"', "sh", root, script]
        return subprocess.run(args, capture_output=True, text=True, timeout=120, input=stdin)

    if r.returncode == 0:
        java = inside(JAVA_JUDGE).stdout.split()
        check(not java, "no Java installed with the robot's package (%s)" % (java[:4] or "none"))
        r = inside("getent passwd hexforce && stat -c '%a %U' /etc/hexforce/command.key && "
                   "hexforced --check-config")
        check(r.returncode == 0 and "600 hexforce" in r.stdout and "must be signed (key loaded)" in r.stdout,
              "the postinst made the user and the key (0600, hexforce's); hexforced --check-config passes (%s)"
              % (r.stdout + r.stderr).strip()[-200:])
        r = inside("hexforce-motor --dry-run --joint 1.1 enable")
        check(r.returncode == 0 and r.stdout.strip().endswith("can0 001#FFFFFFFFFFFFFFFC"),
              "hexforce-motor: a dry-run enable frame (%s)" % (r.stdout + r.stderr).strip()[-120:])
        r = inside("hexforce-solve", stdin=TRIPOD + "\n")
        check(r.returncode == 0 and '"status":"ok"' in r.stdout.replace(" ", ""),
              "hexforce-solve solves the tripod on the daemon's configuration (%s)"
              % (r.stdout + r.stderr).strip()[:120])
        r = inside("hexforce-command --help && hexforce-monitor --help")
        check(r.returncode == 0 and "usage: hexforce-command" in r.stdout and "usage: hexforce-monitor" in r.stdout,
              "hexforce-command and hexforce-monitor answer --help")
        r = inside("hexforced --dry-run=/dev/null --duration 6 2>/dev/null & "
                   "hexforce-monitor --once --timeout 5; rc=$?; wait; exit $rc", netns=True)
        check(r.returncode == 0 and r.stdout.startswith("hexforced: IDLE"),
              "hexforced runs, and hexforce-monitor sees it IDLE over LCM (%s)"
              % (r.stdout + r.stderr).strip()[:160])
    host_java = subprocess.run(["sh", "-c", JAVA_JUDGE], capture_output=True, text=True).stdout.split()
    check(host_java, "negative control: the same judge finds Java on this machine (%s)" % host_java[:3])
finally:
    shutil.rmtree(work, ignore_errors=True)
finish()
