#!/usr/bin/env python3
"""The .deb as a robot's computer gets it: installed with dpkg on a machine
whose PID 1 is systemd, the service started, watched and commanded, the
package upgraded, removed and purged, every maintainer script run for real.

The host half builds the package (cpack) and a defective copy of it, then
boots tests/vm/run-in-vm --systemd, whose root is an overlay of this
machine's under a tmpfs: dpkg, systemd-sysusers and the service change
nothing here. The guest half (--guest) runs there as systemd's one service:

  install   dpkg -i: the user (systemd-sysusers), the key readable by the
            service only, the unit known but neither enabled nor started;
            systemd-analyze verify on the installed unit (its man page);
  service   systemctl start (Type=notify: READY=1 once the six vcan buses
            and LCM are open), hexforce-monitor --once shows it IDLE; an
            e-stop confirmed, kept across a restart (StateDirectory, under
            the unit's sandbox), cleared by a signed CLEAR_FAULT;
  upgrade   the same package again: postinst restarts the running service
            (a new main PID), the user's edit of the conffile kept;
  remove    dpkg -r: prerm stops the service, the configuration and key
            stay; dpkg -P: postrm takes the key, /etc/hexforce and the
            state directory;
  negative  the package without its prerm: dpkg -r leaves the daemon
            running until systemd, its unit gone, kills it on the watchdog
            (motors still enabled); the same judge rejects it.

Usage: test_service.py BUILD_DIR SOURCE_DIR
       test_service.py --guest BUILD_DIR SOURCE_DIR PACKAGE_DIR"""
import os
import re
import shutil
import subprocess
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, failures, finish, passes  # noqa: E402,F401
UNIT = "hexforced.service"
ETC = "/etc/hexforce"
KEY = ETC + "/command.key"
WAIT = 60   # s: a systemctl or dpkg step, or a confirmation, in the TCG guest




def run(*cmd, timeout=WAIT):
    r = subprocess.run(list(cmd), capture_output=True, text=True, timeout=timeout)
    return r.returncode, (r.stdout + r.stderr).strip()


def host(build, source):
    """Packages the build, makes the defective copy and runs the guest half in the VM."""
    pkgdir = os.path.join(build, "service-test")
    shutil.rmtree(pkgdir, ignore_errors=True)
    os.makedirs(pkgdir)
    r = subprocess.run(["cpack", "-G", "DEB", "-B", pkgdir, "--config", os.path.join(build, "CPackConfig.cmake")],
                       capture_output=True, text=True)
    debs = [f for f in os.listdir(pkgdir) if re.match(r"hexforce_.*\.deb$", f)]
    if r.returncode != 0 or len(debs) != 1:
        sys.exit("test_service: cpack built no hexforce .deb: " + r.stderr[-400:])
    os.rename(os.path.join(pkgdir, debs[0]), os.path.join(pkgdir, "hexforce.deb"))
    # the defect: no prerm, so nothing stops the service before its files go
    tree = os.path.join(pkgdir, "no-prerm")
    subprocess.run(["dpkg-deb", "-R", os.path.join(pkgdir, "hexforce.deb"), tree], check=True)
    os.remove(os.path.join(tree, "DEBIAN", "prerm"))
    subprocess.run(["dpkg-deb", "--root-owner-group", "-b", tree, os.path.join(pkgdir, "hexforce-no-prerm.deb")],
                   check=True, capture_output=True)
    shutil.rmtree(tree)
    vm = os.path.join(source, "tests", "vm", "run-in-vm")
    env = dict(os.environ, HEXFORCE_VM_TIMEOUT=os.environ.get("HEXFORCE_VM_TIMEOUT", "900"))
    r = subprocess.run([vm, "--systemd", build, sys.executable or "python3", os.path.abspath(__file__), "--guest",
                        build, source, pkgdir], env=env)
    sys.exit(r.returncode)


def systemctl(*args):
    return run("systemctl", *args)


def prop(name):
    return systemctl("show", "-p", name, "--value", UNIT)[1]


def state():
    """The daemon's state as hexforce-monitor --once reports it, or what it said instead."""
    rc, out = run("hexforce-monitor", "--once", "--timeout", "10")
    m = re.match(r"hexforced: (\w+)", out)
    return m.group(1) if rc == 0 and m else "no status (%s)" % out[-120:]


def wait_state(want, timeout=WAIT):
    """Waits for the monitor to report WANT; returns the last state seen."""
    end, seen = time.monotonic() + timeout, None
    while time.monotonic() < end:
        seen = state()
        if seen == want:
            break
        time.sleep(0.5)
    return seen


def command(*args):
    return run("hexforce-command", "--wait", "30", "--key", KEY, *args)


def diagnose():
    """What a failed confirmation leaves to read: a fresh status, the
    daemon's threads and where each waits, the UDP sockets' queues, the
    journal's end."""
    print("-- diagnosis: hexforce-monitor --once now: %s" % run("hexforce-monitor", "--once", "--timeout", "10")[1])
    pid = prop("MainPID")
    for task in sorted(os.listdir("/proc/%s/task" % pid)) if os.path.isdir("/proc/%s/task" % pid) else []:
        base = "/proc/%s/task/%s/" % (pid, task)
        try:
            print("-- thread %s %s: wchan %s, %s" % (task, open(base + "comm").read().strip(),
                                                   open(base + "wchan").read().strip(),
                                                   open(base + "stat").read().split()[2]))
        except OSError as e:
            print("-- thread %s: %s" % (task, e))
    print("-- ss -uamnp:\n%s" % run("ss", "-uamnp")[1][-3000:])
    print("-- journal:\n%s" % run("journalctl", "-u", UNIT, "--no-pager", "-o", "short-monotonic")[1][-4000:])


def buses():
    """The installed configuration's six interfaces, as vcan, and LCM's multicast on lo."""
    names = sorted(set(re.findall(r"interface: (\w+)", open(os.path.join(ETC, "hexforced.yaml")).read())))
    for n in names:
        subprocess.run(["ip", "link", "add", "dev", n, "type", "vcan"], capture_output=True)
        subprocess.run(["ip", "link", "set", n, "up"], check=True)
    subprocess.run(["ip", "route", "replace", "224.0.0.0/4", "dev", "lo"], check=True)
    return names


def stopped_cleanly(pid):
    """The judge of a removal: the daemon that ran (main PID pid) is gone,
    and went by its own orderly stop (SIGTERM: damping, every motor
    disabled, its last line "stopped after N ticks" in the journal), not
    killed. Without a prerm nothing stops it: once its unit file is gone
    systemd drops its watchdog pings and kills it with SIGABRT, motors
    enabled. Returns (judged clean, what was seen)."""
    end = time.monotonic() + WAIT
    while pid not in ("", "0") and os.path.exists("/proc/" + pid) and time.monotonic() < end:
        time.sleep(0.2)
    if pid in ("", "0") or os.path.exists("/proc/" + pid):
        return False, "main PID %s still running" % pid
    end, log = time.monotonic() + 10, ""   # journald's stream of the exited process drains
    while time.monotonic() < end:
        log = run("journalctl", "--no-pager", "-o", "cat", "_PID=" + pid)[1]
        if "stopped after" in log:
            return True, "main PID %s gone: %s" % (pid, log.splitlines()[-1][-120:])
        time.sleep(0.5)
    return False, "main PID %s gone without its orderly stop (%s)" % (pid, log[-160:])


def guest(build, source, pkgdir):
    deb = os.path.join(pkgdir, "hexforce.deb")
    check(os.path.isdir("/run/systemd/system") and os.readlink("/proc/1/exe").endswith("/systemd"),
          "the guest's PID 1 is systemd (%s)" % os.readlink("/proc/1/exe"))

    # a robot's Debian: no policy-rc.d vetoing the maintainer scripts'
    # starts (tests/vm/guest-init removes a container host's from the
    # guest's overlay root, and man-db's auto-update with it)
    check(not os.path.exists("/usr/sbin/policy-rc.d"), "the guest has no policy-rc.d (guest-init's systemd mode)")

    # --- install -----------------------------------------------------------
    rc, out = run("dpkg", "-i", deb, timeout=3 * WAIT)
    check(rc == 0, "dpkg -i hexforce.deb (%s)" % out[-300:])
    rc, out = run("getent", "passwd", "hexforce")
    check(rc == 0 and out.endswith(":/nonexistent:/usr/sbin/nologin"),
          "postinst: the service user, made by systemd-sysusers (%s)" % out)
    st = os.stat(KEY) if os.path.exists(KEY) else None
    user = run("id", "-u", "hexforce")[1]
    check(st is not None and str(st.st_uid) == user and st.st_mode & 0o077 == 0,
          "postinst: %s, the service user's, for it alone (%s)"
          % (KEY, "uid %d mode %o" % (st.st_uid, st.st_mode & 0o777) if st else "missing"))
    check(systemctl("is-enabled", UNIT)[1] == "disabled" and systemctl("is-active", UNIT)[1] == "inactive",
          "postinst: the unit known, neither enabled nor started (%s, %s)"
          % (systemctl("is-enabled", UNIT)[1], systemctl("is-active", UNIT)[1]))
    rc, out = run("systemd-analyze", "verify", "/usr/lib/systemd/system/" + UNIT)
    check(rc == 0 and not out, "systemd-analyze verify of the installed unit, with its man page (%s)" % out[-300:])

    # --- service -----------------------------------------------------------
    names = buses()
    check(len(names) == 6, "the installed configuration's buses up as vcan (%s)" % names)
    rc, out = systemctl("start", UNIT)
    check(rc == 0 and systemctl("is-active", UNIT)[1] == "active",
          "systemctl start: Type=notify, READY=1 (%s)" % (out[-200:] or systemctl("is-active", UNIT)[1]))
    if failures:
        # every later step needs the running service: say why it did not
        # start and stop here rather than wait out each step's timeout
        print(systemctl("status", "-l", "--no-pager", UNIT)[1])
        print(run("journalctl", "-u", UNIT, "--no-pager", "-o", "cat")[1][-3000:])
        print("%d passed, %d failed (the rest not run: no service)" % (len(passes), len(failures)))
        sys.exit(1)
    check(wait_state("IDLE") == "IDLE", "hexforce-monitor --once: the service IDLE (%s)" % state())
    rc, out = command("estop")
    check(rc == 0 and "estop confirmed and recorded: hexforced is ESTOP" in out, "hexforce-command estop confirmed (%s)" % out)
    pid = prop("MainPID")
    rc, out = systemctl("restart", UNIT)
    check(rc == 0 and prop("MainPID") != pid, "systemctl restart: a new daemon (%s)" % (out[-200:] or prop("MainPID")))
    seen = wait_state("ESTOP")
    check(seen == "ESTOP", "the e-stop latch outlives the restart, in the unit's StateDirectory (%s)" % seen)
    rc, out = command("clear-fault", "--reason", "test_service")
    check(rc == 0 and "clear-fault confirmed: hexforced is IDLE" in out,
          "a CLEAR_FAULT signed with the installed key: IDLE (%s)" % out)
    if rc != 0:
        diagnose()
    rc, out = run("journalctl", "-u", UNIT, "--no-pager", "-o", "cat")
    check("CLEAR_FAULT" in out or "clear" in out.lower(), "the daemon's log is in the journal (%s)" % out[-200:])

    # --- upgrade -----------------------------------------------------------
    with open(os.path.join(ETC, "hexforced.yaml"), "a") as f:
        f.write("# the robot's own edit\n")
    pid = prop("MainPID")
    rc, out = run("dpkg", "-i", "--force-confold", deb, timeout=3 * WAIT)
    check(rc == 0, "dpkg -i again: an upgrade (%s)" % out[-300:])
    check(systemctl("is-active", UNIT)[1] == "active" and prop("MainPID") not in ("0", pid),
          "postinst on upgrade: the running service restarted (main PID %s, then %s)" % (pid, prop("MainPID")))
    check("# the robot's own edit" in open(os.path.join(ETC, "hexforced.yaml")).read(),
          "the upgrade keeps the user's edit of the conffile")
    seen = wait_state("IDLE")
    check(seen == "IDLE", "the upgraded service IDLE (%s)" % seen)

    # --- remove and purge ------------------------------------------------------
    pid = prop("MainPID")
    rc, out = run("dpkg", "-r", "hexforce", timeout=3 * WAIT)
    check(rc == 0, "dpkg -r hexforce (%s)" % out[-300:])
    clean, seen = stopped_cleanly(pid)
    check(clean and systemctl("is-active", UNIT)[1] != "active",
          "prerm: the service stopped, in order, on removal (%s)" % seen)
    check(os.path.exists(os.path.join(ETC, "hexforced.yaml")) and os.path.exists(KEY),
          "removal keeps the configuration and the key")
    check(os.path.isdir("/var/lib/hexforce"), "removal keeps the state directory (the e-stop latch)")
    rc, out = run("dpkg", "-P", "hexforce", timeout=3 * WAIT)
    check(rc == 0, "dpkg -P hexforce (%s)" % out[-300:])
    check(not os.path.exists(ETC) and not os.path.exists("/var/lib/hexforce"),
          "postrm purge: the key, /etc/hexforce and /var/lib/hexforce gone (%s)"
          % [p for p in (KEY, ETC, "/var/lib/hexforce") if os.path.exists(p)])

    # --- negative control: the same judge, on a package without its prerm
    rc, out = run("dpkg", "-i", os.path.join(pkgdir, "hexforce-no-prerm.deb"), timeout=3 * WAIT)
    rc2, out2 = systemctl("start", UNIT)
    pid = prop("MainPID")
    check(rc == 0 and rc2 == 0 and pid not in ("", "0"),
          "the package without prerm installed and started (%s)" % (out[-200:] + out2[-200:]))
    run("dpkg", "-r", "hexforce", timeout=3 * WAIT)
    clean, seen = stopped_cleanly(pid)
    check(not clean, "negative control: without its prerm, dpkg -r does not stop the daemon in order, "
          "and the removal judge rejects it (%s)" % seen)
    systemctl("stop", UNIT)

    if failures:
        print(run("journalctl", "--no-pager", "-o", "short-monotonic", "-u", UNIT)[1][-4000:])
    finish()


if __name__ == "__main__":
    if len(sys.argv) == 5 and sys.argv[1] == "--guest":
        guest(*[os.path.abspath(a) for a in sys.argv[2:]])
    elif len(sys.argv) == 3:
        host(*[os.path.abspath(a) for a in sys.argv[1:]])
    else:
        sys.exit(__doc__)
