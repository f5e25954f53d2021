#!/usr/bin/env python3
"""hexforced's command line: --version, --check-config (the bus table, exit
0; a broken or over-budget configuration, exit 2 with FILE:LINE: KEY), the
daemon: section's checks, --print-config (its output loads back and prints
the same), usage errors, a missing CAN interface (exit 1, named), and a
short --dry-run to stdout in the candump format; the state file's directory
checked at start and by --check-config (missing, not a directory, read-only:
exit 2, the path named; state_file: none starts, saying so).

Usage: test_hexforced_cli.py HEXFORCED CONFIG_DIR"""
import os
import re
import subprocess
import sys
import tempfile

exe, config_dir = sys.argv[1], sys.argv[2]
ak80 = os.path.join(config_dir, "paper-hexapod-ak80.yaml")
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, failures, finish, passes  # noqa: E402,F401




def run(*args, timeout=20):
    return subprocess.run([exe] + list(args), capture_output=True, text=True, timeout=timeout)


r = run("--version")
check(r.returncode == 0 and re.match(r"hexforced \d+\.\d+\.\d+", r.stdout), "--version: " + r.stdout.strip())

r = run("--config", ak80, "--check-config")
check(r.returncode == 0 and "ok: 18 motors on 6 interface(s) at 500 Hz" in r.stdout, "--check-config: ok, exit 0")
check(r.stdout.count("37.5%") == 6, "--check-config prints the bus budget table (6 buses at 37.5 %)")

with tempfile.TemporaryDirectory() as d:
    def cfg(extra, name="c.yaml", base=ak80):
        p = os.path.join(d, name)
        open(p, "w").write(open(base).read() + extra)
        return p

    import json
    r = run("--config", ak80, "--check-config", "--json")
    try:
        j = json.loads(r.stdout)
    except ValueError:
        j = {}
    check(r.returncode == 0 and j.get("ok") is True and j.get("motors") == 18 and j.get("interfaces") == 6 and
          [round(b["load"], 6) for b in j.get("budget", {}).get("buses", [])] == [0.375] * 6 and
          j.get("commands") in ("signed", "unsigned", "refused") and "state_file" in j,
          "--check-config --json: one object, ok, 18 motors, six buses at 37.5 %%, commands, state file (%s)"
          % r.stdout[:160])
    r = run("--config", cfg("daemon:\n  rate_hz: 1500\n", name="over-json.yaml"), "--check-config", "--json")
    try:
        j = json.loads(r.stdout)
    except ValueError:
        j = {}
    check(r.returncode == 2 and j.get("ok") is False and "over 100 %" in r.stderr,
          "--check-config --json on an overloaded bus: ok false, exit 2, the reason on stderr (%s)" % r.stdout[:80])
    r = run("--config", cfg("daemon:\n  rate_hz: 1500\n"), "--check-config")
    check(r.returncode == 2 and "over 100 %" in r.stderr and "112.5%" in r.stderr,
          "a rate that overloads the buses: exit 2, the table shows 112.5 %% (%s)" % r.stderr.strip().splitlines()[-1])
    r = run("--config", cfg("daemon:\n  input_timeout_ms: -5\n"), "--check-config")
    line = len(open(ak80).read().splitlines()) + 2
    check(r.returncode == 2 and ("c.yaml:%d: daemon.input_timeout_ms:" % line) in r.stderr,
          "a bad daemon key: exit 2 with FILE:LINE: KEY (%s)" % r.stderr.strip())
    # tau_max past what the drive can apply (AK80-9: 18 N m, gear 1) is refused:
    # the drive would saturate and break the force balance (issue 11)
    over = cfg("", name="over.yaml", base=ak80)
    open(over, "w").write(open(ak80).read().replace("tau_max: [18, 18, 18]", "tau_max: [18, 20, 18]", 1))
    r = run("--config", over, "--check-config")
    joint_line = [i for i, l in enumerate(open(over).read().splitlines(), 1) if "{leg: 1, joint: 2," in l][0]
    check(r.returncode == 2 and ("over.yaml:%d: joints[]: leg 1 femur (joint 1.2): tau_max 20 N m is above what "
          "its mit drive can apply (18 N m" % joint_line) in r.stderr,
          "tau_max above the drive's torque range x gear ratio: exit 2, FILE:LINE of the joint's entry (%d) "
          "and the joint named (%s)" % (joint_line, r.stderr.strip()))
    # a feed-forward (the links' weight and the joints' friction) that can
    # take a joint's whole tau_max leaves the distribution nothing: refused
    # by --check-config as at start
    heavy = os.path.join(d, "heavy.yaml")
    open(heavy, "w").write(open(ak80).read().replace("  joint_friction: 0 ", "  joint_friction: 17.9 ", 1)
                           .replace("  femur_mass: 0 ", "  femur_mass: 0.5 ", 1))
    r = run("--config", heavy, "--check-config")
    check(r.returncode == 2 and "leg 1 joint 2: the feed-forward (the links' weight and joint_friction) reaches"
          in r.stderr, "a feed-forward reaching tau_max: --check-config exit 2, named (%s)" % r.stderr.strip())
    r = run("--config", cfg("daemon:\n  heartbeat_timeout_ms: -1\n"), "--check-config")
    check(r.returncode == 2 and "daemon.heartbeat_timeout_ms" in r.stderr, "a bad heartbeat_timeout_ms: exit 2")
    r = run("--config", cfg("daemon:\n  rate: 500\n"), "--check-config")
    check(r.returncode == 2 and "daemon.rate: unknown key" in r.stderr, "an unknown daemon key is an error")
    r = run("--config", cfg("daemon:\n  auto_enable: maybe\n"), "--check-config")
    check(r.returncode == 2 and "expected true or false" in r.stderr, "a boolean that is not one")
    r = run("--config", cfg("daemon:\n  lcm_url: \"udpm://239.255.76.67:7667?ttl=1\"\n"), "--check-config")
    check(r.returncode == 0 and "ttl=1, traffic may leave this host" in r.stdout,
          "a URL with ttl=1 is accepted with a warning")
    for url in ("udpm://239.255.76.67:7667", "udpm://239.255.76.67:7667?recv_buf_size=65536&ttl=0",
                "memq://"):
        r = run("--config", cfg("daemon:\n  lcm_url: \"%s\"\n" % url), "--check-config")
        check(r.returncode == 0 and "warning: LCM" not in r.stdout,
              "%s: no ttl warning (LCM's default ttl is 0)" % url)
    r = run("--config", cfg("daemon:\n  lcm_url: \"udpm://239.255.76.67:7667?ttl=01x\"\n"), "--check-config")
    check(r.returncode == 2 and ("c.yaml:%d: daemon.lcm_url:" % line) in r.stderr and "ttl must be" in r.stderr,
          "a ttl that is not a number: exit 2 with FILE:LINE: KEY (%s)" % r.stderr.strip())
    r = run("--config", ak80, "--lcm-url", "udpm://239.255.76.67:7667?ttl=300", "--check-config")
    check(r.returncode == 2 and "--lcm-url" in r.stderr and "0..255" in r.stderr,
          "--lcm-url with ttl=300: exit 2, named (%s)" % r.stderr.strip())
    r = run("--config", os.path.join(d, "missing.yaml"), "--check-config")
    check(r.returncode == 2 and "missing.yaml: cannot open" in r.stderr, "a missing file: exit 2, named")

    r = run("--config", ak80, "--print-config")
    check(r.returncode == 0 and "daemon:" in r.stdout and "rate_hz: 500" in r.stdout,
          "--print-config prints the defaults of the daemon: section")
    printed = os.path.join(d, "printed.yaml")
    open(printed, "w").write(r.stdout)
    r2 = run("--config", printed, "--check-config")
    check(r2.returncode == 0, "the printed configuration loads back (%s)" % r2.stderr.strip()[-200:])
    r3 = run("--config", printed, "--print-config")
    strip = lambda t: "\n".join(l for l in t.splitlines() if not l.startswith("#"))  # noqa: E731
    check(r3.returncode == 0 and strip(r3.stdout) == strip(r.stdout), "and prints the same again")

    r = run("--config", ak80, "--frobnicate")
    check(r.returncode == 2 and "usage:" in r.stderr, "an unknown option: usage, exit 2")
    r = run("--config", ak80, "--rate", "5")
    check(r.returncode == 2 and "--rate 5" in r.stderr, "--rate out of range: exit 2, named")

    renamed = cfg("", "nocan.yaml", ak80)
    txt = open(renamed).read().replace("interface: can0,", "interface: hfnosuch0,")
    open(renamed, "w").write(txt)
    r = run("--config", renamed, "--lcm-url", "memq://")
    check(r.returncode == 1 and "hfnosuch0" in r.stderr, "no such CAN interface: exit 1, named (%s)" % r.stderr.strip()[-120:])

    quiet = cfg("daemon:\n  sched_priority: 0\n  lock_memory: false\n", "quiet.yaml")
    r = run("--config", quiet, "--dry-run", "--lcm-url", "memq://", "--duration", "0.3")
    lines = r.stdout.splitlines()
    ok = all(re.match(r"^\(\d+\.\d{6}\) can[0-5] 00[1-3]#[0-9A-F]{16}$", l) for l in lines)
    check(r.returncode == 0 and len(lines) >= 36 and ok,
          "--dry-run to stdout: %d candump lines, all well-formed" % len(lines))
    check(all(l.endswith("FFFFFFFFFFFFFFFD") for l in lines), "IDLE: only disable frames (FD)")
    check("<5>hexforced: dry run" in r.stderr and "<5>hexforced: end of run" in r.stderr,
          "logs to a pipe (the journal's stream) carry sd-daemon priority prefixes")
    # on a terminal a person reads them: the same lines without the prefix
    import pty
    leader, follower = pty.openpty()
    p = subprocess.Popen([exe, "--config", quiet, "--dry-run=/dev/null", "--lcm-url", "memq://",
                          "--duration", "0.3"], stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                         stderr=follower)
    os.close(follower)
    tty = b""
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:   # EIO: the daemon closed the terminal's last end
            break
        if not chunk:
            break
        tty += chunk
    os.close(leader)
    rc = p.wait(timeout=30)
    tty = tty.decode(errors="replace")
    check(rc == 0 and "hexforced: dry run" in tty and "hexforced: end of run" in tty and not re.search(r"<\d>", tty),
          "logs to a terminal carry no priority prefix (%r)" % tty[:160])

    # --input-log refuses what is not an LCM log, naming it (it once ran 0 ticks, exit 0)
    notlog = os.path.join(os.path.dirname(quiet), "not-a-log.txt")
    open(notlog, "w").write("(1.0) can0 001#00\n")
    r = run("--config", quiet, "--dry-run=/dev/null", "--input-log", notlog)
    check(r.returncode == 2 and "not an LCM log" in r.stderr and notlog in r.stderr,
          "--input-log on a candump file: exit 2, \"not an LCM log\" (%s)" % r.stderr.strip()[-100:])
    empty = os.path.join(os.path.dirname(quiet), "empty.lcmlog")
    open(empty, "w").close()
    r = run("--config", quiet, "--dry-run=/dev/null", "--input-log", empty)
    check(r.returncode == 2 and "empty" in r.stderr, "--input-log on an empty file: exit 2, named")

    # the state file's directory is checked at start and by --check-config
    # (a write, fsync'd and removed): missing, not a directory, read-only,
    # each refused naming the path; daemon.state_file: none starts, saying
    # that an e-stop does not survive a restart (issue 28)
    def state_cfg(path, name):
        return cfg("daemon:\n  sched_priority: 0\n  lock_memory: false\n  state_file: %s\n" % path, name)

    def in_ro(directory, *args):
        """hexforced with `directory` read-only: a read-only bind mount in a
        mount namespace of its own as root (root writes through mode bits),
        else mode 0555."""
        if os.geteuid() == 0:
            return subprocess.run(["unshare", "-m", "sh", "-c", 'mount --make-rprivate / && '
                                   'mount -o bind,ro "$0" "$0" && exec "$@"', directory, exe] + list(args),
                                  capture_output=True, text=True, timeout=20)
        os.chmod(directory, 0o555)
        try:
            return run(*args)
        finally:
            os.chmod(directory, 0o755)

    good_dir = os.path.join(d, "state-ok")
    os.mkdir(good_dir)
    good = state_cfg(os.path.join(good_dir, "state"), "state-ok.yaml")
    r = run("--config", good, "--check-config")
    check(r.returncode == 0 and "state file: %s/state: ok" % good_dir in r.stdout and
          os.listdir(good_dir) == [],
          "--check-config: a writable state directory ok, the probe removed (%s)" % r.stdout.strip().splitlines()[-1:])
    file_dir = os.path.join(d, "a-file")
    open(file_dir, "w").close()
    ro_dir = os.path.join(d, "state-ro")
    os.mkdir(ro_dir)
    cases = [("missing", os.path.join(d, "no-such-dir", "state"), "directory %s does not exist" %
              os.path.join(d, "no-such-dir")),
             ("not a directory", os.path.join(file_dir, "state"), "%s is not a directory" % file_dir),
             ("read-only", os.path.join(ro_dir, "state"), "cannot write a file beside it")]
    for what, path, why in cases:
        c = state_cfg(path, "state-%s.yaml" % what.replace(" ", "-"))
        for mode in (["--check-config"], ["--dry-run=/dev/null", "--lcm-url", "memq://", "--duration", "0.3"]):
            r = in_ro(ro_dir, "--config", c, *mode) if what == "read-only" else run("--config", c, *mode)
            check(r.returncode == 2 and path in r.stderr and why in r.stderr and "state_file: none" in r.stderr,
                  "state directory %s: %s refused, exit 2, the path and the cure named (%s)"
                  % (what, mode[0], r.stderr.strip().splitlines()[-1:]))
    check(os.listdir(ro_dir) == [], "the read-only directory was not written")
    none = state_cfg("none", "state-none.yaml")
    r = run("--config", none, "--check-config")
    check(r.returncode == 0 and "state file: none (daemon.state_file: none): an e-stop does not survive" in r.stdout,
          "daemon.state_file: none: --check-config says e-stops do not survive a restart, exit 0")
    r = run("--config", none, "--dry-run=/dev/null", "--lcm-url", "memq://", "--duration", "0.3")
    check(r.returncode == 0 and "daemon.state_file: none: an e-stop does not survive a restart" in r.stderr,
          "daemon.state_file: none: the daemon starts and logs it")
    r = run("--config", quiet, "--dry-run=/dev/null", "--lcm-url", "memq://", "--duration", "0.3")
    check(r.returncode == 0 and "<4>hexforced: no state file" in r.stderr,
          "no state file configured: the daemon starts with a warning at every start")

finish()
