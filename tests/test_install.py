#!/usr/bin/env python3
"""Install and packaging: `cmake --install` into a staging directory puts the
daemon, the tools, the unit file, the default configuration, the jar and the
Python types in their places; CPack builds a .deb holding the same; the unit
scores "OK" (<= 2.0) in `systemd-analyze security --offline=true`.

Usage: test_install.py BUILD_DIR"""
import os
import re
import subprocess
import sys
import tempfile

build = sys.argv[1]
passes, failures = [], []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    (passes if cond else failures).append(what)


with tempfile.TemporaryDirectory(dir=build) as stage:
    r = subprocess.run(["cmake", "--install", build, "--prefix", "/usr"],
                       env=dict(os.environ, DESTDIR=stage), capture_output=True, text=True)
    check(r.returncode == 0, "cmake --install (DESTDIR staging) " + r.stderr[-300:])
    want = ["usr/sbin/hexforced", "usr/bin/hexforce-solve", "usr/bin/hexforce-motor",
            "usr/bin/hexforce-crawl", "usr/bin/hexforce-spy", "usr/bin/hexforce-command", "usr/bin/hexforce-replay", "usr/lib/systemd/system/hexforced.service",
            "usr/lib/sysusers.d/hexforce.conf", "etc/hexforce/hexforced.yaml",
            "usr/share/java/hexforce-lcmtypes.jar", "usr/lib/python3/dist-packages/hexforce/status_t.py"]
    for w in want:
        check(os.path.exists(os.path.join(stage, w)), "installed: /" + w)
    unit = open(os.path.join(stage, "usr/lib/systemd/system/hexforced.service")).read()
    check("ExecStart=/usr/sbin/hexforced --config /etc/hexforce/hexforced.yaml" in unit,
          "the unit starts the installed daemon with the installed configuration")
    spy = open(os.path.join(stage, "usr/bin/hexforce-spy")).read()
    check("/usr/share/java/hexforce-lcmtypes.jar" in spy and "jchart2d" in spy,
          "installed hexforce-spy uses the installed jar and jchart2d")
    installed = os.path.join(stage, "etc/hexforce/hexforced.yaml")
    text = open(installed).read()
    check("command_key: /etc/hexforce/command.key" in text, "the installed configuration asks for signed commands")
    r = subprocess.run([os.path.join(stage, "usr/sbin/hexforced"), "--check-config", "--config", installed],
                       capture_output=True, text=True)
    if os.path.exists("/etc/hexforce/command.key"):
        check(r.returncode == 0, "the installed configuration passes --check-config")
    else:
        check(r.returncode == 2 and "daemon.command_key" in r.stderr and "command.key" in r.stderr,
              "without its key (made by the .deb's postinst) --check-config names it: %s" % r.stderr.strip()[-120:])
    key = os.path.join(stage, "command.key")
    subprocess.run([os.path.join(stage, "usr/bin/hexforce-command"), "--new-key", key], check=True,
                   capture_output=True)
    local = os.path.join(stage, "local.yaml")
    open(local, "w").write(text.replace("/etc/hexforce/command.key", key))
    r = subprocess.run([os.path.join(stage, "usr/sbin/hexforced"), "--check-config", "--config", local],
                       capture_output=True, text=True)
    check(r.returncode == 0 and "must be signed (key loaded)" in r.stdout,
          "with a key, the installed configuration passes --check-config")
    r = subprocess.run(["systemd-analyze", "security", "--offline=true",
                        os.path.join(stage, "usr/lib/systemd/system/hexforced.service")],
                       capture_output=True, text=True)
    m = re.search(r"Overall exposure level for \S+: ([0-9.]+) (\w+)", r.stdout)
    check(m is not None and float(m.group(1)) <= 2.0,
          "systemd-analyze security --offline=true: %s" % (m.group(0) if m else r.stdout[-200:] + r.stderr[-200:]))

with tempfile.TemporaryDirectory(dir=build) as pkgdir:
    r = subprocess.run(["cpack", "-G", "DEB", "-B", pkgdir, "--config",
                        os.path.join(build, "CPackConfig.cmake")], capture_output=True, text=True)
    debs = [f for f in os.listdir(pkgdir) if f.endswith(".deb")]
    check(r.returncode == 0 and len(debs) == 1, "cpack builds one .deb (%s)" % (debs or r.stderr[-300:]))
    if debs:
        c = subprocess.run(["dpkg-deb", "-c", os.path.join(pkgdir, debs[0])], capture_output=True, text=True).stdout
        for w in ["./usr/sbin/hexforced", "./usr/lib/systemd/system/hexforced.service",
                  "./etc/hexforce/hexforced.yaml", "./usr/share/java/hexforce-lcmtypes.jar"]:
            check(w in c, "the .deb holds " + w)
        info = subprocess.run(["dpkg-deb", "-I", os.path.join(pkgdir, debs[0])], capture_output=True, text=True).stdout
        check("liblcm1" in info and "postinst" in info, "the .deb depends on liblcm1 and creates the user (postinst)")

print("%d passed, %d failed" % (len(passes), len(failures)))
sys.exit(1 if failures else 0)
