#!/usr/bin/env python3
"""Install and packaging: `cmake --install` into a staging directory puts the
daemon, the tools, the unit file, the default configuration, the jar and the
Python types in their places; CPack builds a .deb holding the same; the unit
scores "OK" (<= 2.0) in `systemd-analyze security --offline=true`.

`cmake --install --prefix P` writes nothing outside P (its manifest), and
every installed command then works with the source and build trees hidden
(a mount namespace with an empty tmpfs over each): --help and --version,
and a real run on the install's own data (the default robot model beside
its bin/, config/data_path.h).

Usage: test_install.py BUILD_DIR SOURCE_DIR [--no-spy]   (--no-spy: HEXFORCE_SPY=OFF)"""
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile

build, source = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
VERSION = re.search(r"project\(hexforce VERSION (\S+)", open(os.path.join(source, "CMakeLists.txt")).read()).group(1)
SPY = "--no-spy" not in sys.argv
COMMANDS = ["sbin/hexforced", "sbin/hexforce-setup", "bin/hexforce-solve", "bin/hexforce-motor", "bin/hexforce-crawl",
            "bin/hexforce-replay", "bin/hexforce-command", "bin/hexforce-monitor"] + (["bin/hexforce-spy"] if SPY else [])
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, failures, finish, passes  # noqa: E402,F401
from hftest.elf import has_dwarf  # noqa: E402




with tempfile.TemporaryDirectory(dir=build) as stage:
    r = subprocess.run(["cmake", "--install", build, "--prefix", "/usr"],
                       env=dict(os.environ, DESTDIR=stage), capture_output=True, text=True)
    check(r.returncode == 0, "cmake --install (DESTDIR staging) " + r.stderr[-300:])
    want = ["usr/sbin/hexforced", "usr/bin/hexforce-solve", "usr/bin/hexforce-motor",
            "usr/bin/hexforce-crawl", "usr/bin/hexforce-command", "usr/bin/hexforce-replay", "usr/lib/systemd/system/hexforced.service",
            "usr/lib/sysusers.d/hexforce.conf", "etc/hexforce/hexforced.yaml",
            "usr/lib/python3/dist-packages/hexforce/status_t.py"]
    want += ["usr/bin/hexforce-spy", "usr/share/hexforce/java/hexforce-lcmtypes.jar"] if SPY else []
    for w in want:
        check(os.path.exists(os.path.join(stage, w)), "installed: /" + w)
    unit = open(os.path.join(stage, "usr/lib/systemd/system/hexforced.service")).read()
    check("ExecStart=/usr/sbin/hexforced --config /etc/hexforce/hexforced.yaml" in unit,
          "the unit starts the installed daemon with the installed configuration")
    if SPY:
        spy = open(os.path.join(stage, "usr/bin/hexforce-spy")).read()
        check("/usr/share/hexforce/java/hexforce-lcmtypes.jar" in spy and "jchart2d" in spy,
              "installed hexforce-spy uses the installed jar and jchart2d")
    else:
        check(not os.path.exists(os.path.join(stage, "usr/bin/hexforce-spy")) and
              not os.path.exists(os.path.join(stage, "usr/share/hexforce/java")),
              "HEXFORCE_SPY=OFF: neither hexforce-spy nor the jar installed")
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
    debs = sorted((f for f in os.listdir(pkgdir) if f.endswith(".deb")), key=lambda f: f.split("_")[0])
    names = [d.split("_")[0] for d in debs]
    expected = ["hexforce", "hexforce-dev", "hexforce-replay"] + (["hexforce-spy"] if SPY else [])
    check(r.returncode == 0 and names == expected,
          "cpack builds %s (%s)" % (", ".join(expected), debs or r.stderr[-300:]))
    if names == expected:
        by_name = dict(zip(names, (os.path.join(pkgdir, d) for d in debs)))
        contents = {n: subprocess.run(["dpkg-deb", "-c", f], capture_output=True, text=True).stdout
                    for n, f in by_name.items()}
        infos = {n: subprocess.run(["dpkg-deb", "-I", f], capture_output=True, text=True).stdout
                 for n, f in by_name.items()}
        # the robot's package: no Java, no test world, its docs and models
        robot_c, robot_i = contents["hexforce"], infos["hexforce"]
        relations = "\n".join(re.findall(r"^ (?:Pre-)?Depends: .*$|^ Recommends: .*$", robot_i, re.M))
        check(relations and not re.search(r"java|jre|jdk|jchart", relations, re.I) and ".jar" not in robot_c,
              "the robot's package (hexforce) neither holds nor depends on Java (%s)" % relations)
        check(all(t not in robot_c for t in ("bin/hexforce-replay", "bin/hexforce-crawl", "bin/hexforce-spy",
                                             "/scenarios/")),
              "the robot's package holds no replay, crawl, spy or scenario")
        for w in ["./usr/share/doc/hexforce/robot.md", "./usr/share/doc/hexforce/daemon.md",
                  "./usr/share/doc/hexforce/examples/80-hexforce-can.network",
                  "./usr/share/doc/hexforce/examples/80-hexforce-can.link",
                  "./usr/share/hexforce/config/paper-hexapod-cia402.yaml", "./usr/bin/hexforce-motor",
                  "./usr/share/man/man1/hexforce-motor.1.gz"]:
            check(w in robot_c, "the robot's package holds " + w)
        # its whole dependency closure, as apt resolves it from this
        # machine's package lists: nothing Java in it
        def closure_of(info):
            direct = re.search(r"^ Depends: (.*)$", info, re.M)
            alts = [a.strip().split(" ")[0] for d in (direct.group(1) if direct else "").split(",")
                    for a in d.split("|")]
            out = subprocess.run(["apt-cache", "depends", "--recurse", "--no-recommends", "--no-suggests",
                                  "--no-conflicts", "--no-breaks", "--no-replaces", "--no-enhances"] + alts,
                                 capture_output=True, text=True).stdout
            return sorted({l.strip() for l in out.splitlines() if not l.startswith(" ")})
        pulled = closure_of(robot_i)
        javas = [p for p in pulled if re.search(r"java|jre|jdk", p)]
        check(len(pulled) > 10 and not javas, "apt's closure of the robot package's Depends (%d packages) "
              "holds no Java (%s)" % (len(pulled), javas[:4]))
        # (negative control: a Depends whose names say nothing of Java,
        # Debian's ant, whose runtime is a JRE two steps down)
        deep = [p for p in closure_of(" Depends: ant\n") if re.search(r"java|jre|jdk", p)]
        check(deep, "negative control: the same judge finds the Java deep in ant's closure (%s)" % deep[:3])
        if SPY:
            spy_c, spy_i = contents["hexforce-spy"], infos["hexforce-spy"]
            check("./usr/bin/hexforce-spy" in spy_c and "/hexforce-lcmtypes.jar" in spy_c and
                  "default-jre-headless" in spy_i and "Architecture: all" in spy_i,
                  "hexforce-spy holds the wrapper and the jar, depends on a Java runtime, Architecture: all")
        rep_c, rep_i = contents["hexforce-replay"], infos["hexforce-replay"]
        check(all(w in rep_c for w in ("./usr/bin/hexforce-replay", "./usr/bin/hexforce-crawl",
                                       "./usr/share/hexforce/scenarios/paper-stand.yaml",
                                       "./usr/share/man/man1/hexforce-replay.1.gz")) and
              "hexforce (= %s)" % VERSION in rep_i,
              "hexforce-replay holds the replay, the crawl, their scenarios and pages; depends on hexforce")
        dev = by_name["hexforce-dev"]
        c = subprocess.run(["dpkg-deb", "-c", dev], capture_output=True, text=True).stdout
        for w in ["./usr/include/hexforce/control/fdist.h", "./usr/include/hexforce/hexforce_body_state_t.h",
                  "./usr/share/hexforce/lcmtypes/body_state_t.lcm", "/libhexforce.a", "/pkgconfig/hexforce.pc",
                  "/cmake/hexforce/hexforceConfig.cmake"]:
            check(w in c, "hexforce-dev holds " + w)
        info = subprocess.run(["dpkg-deb", "-I", dev], capture_output=True, text=True).stdout
        check("Depends: hexforce (= %s), liblcm-dev, libyaml-dev" % VERSION in info,
              "hexforce-dev depends on hexforce of its version, liblcm-dev and libyaml-dev")
        c = robot_c
        check("/usr/include/" not in c and "libhexforce.a" not in c, "hexforce holds nothing of the -dev side")
        for w in ["./usr/sbin/hexforced", "./usr/lib/systemd/system/hexforced.service",
                  "./etc/hexforce/hexforced.yaml",
                  "./usr/share/man/man8/hexforced.8.gz", "./usr/share/man/man5/hexforced.yaml.5.gz",
                  "./usr/share/man/man1/hexforce-command.1.gz"]:
            check(w in c, "the .deb holds " + w)
        deb = by_name["hexforce"]
        info = subprocess.run(["dpkg-deb", "-I", deb], capture_output=True, text=True).stdout
        depends = re.search(r"^ Depends: (.*)$", info, re.M)
        depends = depends.group(1) if depends else ""
        check(all(d in depends for d in ("liblcm1", "libc6", "libssl3", "libyaml-0-2", "libsystemd0")),
              "the .deb's Depends come from dpkg-shlibdeps (libc6, libssl3 for libcrypto, ...): %s" % depends)
        check(all(m in info for m in ("postinst", "prerm", "postrm")),
              "the .deb has postinst (user, key), prerm (stop) and postrm (purge)")
        ctl = os.path.join(pkgdir, "control")
        subprocess.run(["dpkg-deb", "-e", deb, ctl], check=True)
        check(open(os.path.join(ctl, "conffiles")).read().split() == ["/etc/hexforce/hexforced.yaml"],
              "the configuration is a conffile (an upgrade keeps the user's)")
        root = os.path.join(pkgdir, "root")
        subprocess.run(["dpkg-deb", "-x", deb, root], check=True)
        subprocess.run(["dpkg-deb", "-x", by_name["hexforce-replay"], root], check=True)
        kinds = {c: subprocess.run(["file", "-b", os.path.join(root, "usr", c)], capture_output=True,
                                   text=True).stdout for c in COMMANDS if not c.endswith(("spy", "setup"))}
        check(all("ELF" in k and ", stripped" in k for k in kinds.values()),
              "the .deb's binaries are stripped (%s)" % {c: k[:40] for c, k in kinds.items() if ", stripped" not in k})
        ddebs = sorted(f for f in os.listdir(pkgdir) if f.endswith(".ddeb"))
        dbg = "".join(subprocess.run(["dpkg-deb", "-c", os.path.join(pkgdir, d)], capture_output=True,
                                     text=True).stdout for d in ddebs)
        ids = re.findall(r"BuildID\[sha1\]=([0-9a-f]+)", " ".join(kinds.values()))
        check([d.split("_")[0] for d in ddebs] == ["hexforce-dbgsym", "hexforce-replay-dbgsym"] and
              len(ids) == len(kinds) and
              all("usr/lib/debug/.build-id/%s/%s.debug" % (i[:2], i[2:]) in dbg for i in ids),
              "the -dbgsym packages (hexforce's, hexforce-replay's) hold each binary's debug symbols, by build-id (%s)"
              % ddebs)
        # the debug files hold DWARF (not only symbols): a Release build's too
        dbg_root = os.path.join(pkgdir, "dbg-root")
        for d in ddebs:
            subprocess.run(["dpkg-deb", "-x", os.path.join(pkgdir, d), dbg_root], check=True)
        debug_files = [os.path.join(dp, f) for dp, _, fs in os.walk(dbg_root) for f in fs if f.endswith(".debug")]
        check(debug_files and all(has_dwarf(f) for f in debug_files),
              "each of the %d debug files of the -dbgsym packages holds DWARF (.debug_info, .debug_line)"
              % len(debug_files))
        lint = subprocess.run(["lintian", "--fail-on", "none", "-I", "--pedantic"] + list(by_name.values()) +
                              [os.path.join(pkgdir, d) for d in ddebs], capture_output=True, text=True, timeout=300)
        tags = [l for l in lint.stdout.splitlines() if re.match(r"^[EW]: ", l)]
        check(lint.returncode == 0 and not tags, "lintian --pedantic: no error or warning on any package (%s): %s"
              % (", ".join(names), tags[:6] or lint.stderr.strip()[-120:] or "clean"))
        hardening = [l for l in lint.stdout.splitlines() if " hardening-" in l]
        check(lint.returncode == 0 and not hardening, "lintian -I --pedantic: no hardening tag, every binary built "
              "with dpkg-buildflags' hardening (fortify, stack protector, relro, bindnow) (%s)" % hardening[:4])
        # negative controls: the same package without its conffiles, and with
        # one command built without the hardening flags
        bad_dir, bad = os.path.join(pkgdir, "bad"), os.path.join(pkgdir, "bad.deb")
        subprocess.run(["dpkg-deb", "-R", deb, bad_dir], check=True)
        os.remove(os.path.join(bad_dir, "DEBIAN", "conffiles"))
        plain_c = os.path.join(pkgdir, "plain.c")
        open(plain_c, "w").write("#include <stdio.h>\n#include <string.h>\nint main(int argc, char **argv)\n"
                                 "{\n  char b[64];\n  strcpy(b, argv[0]);\n  printf(\"%s %d\\n\", b, argc);\n"
                                 "  return 0;\n}\n")
        subprocess.run(["gcc", "-O2", "-U_FORTIFY_SOURCE", "-fno-stack-protector", "-Wl,-z,lazy", "-Wl,-z,norelro",
                        "-s", "-o", os.path.join(bad_dir, "usr", "bin", "hexforce-command"), plain_c], check=True)
        subprocess.run(["dpkg-deb", "--root-owner-group", "-b", bad_dir, bad], check=True, capture_output=True)
        lint = subprocess.run(["lintian", "--fail-on", "none", "-I", bad], capture_output=True, text=True,
                              timeout=300)
        check("E: hexforce: file-in-etc-not-marked-as-conffile" in lint.stdout,
              "negative control: lintian flags the package without its conffiles")
        check(all("hexforce: %s [usr/bin/hexforce-command]" % t in lint.stdout
                  for t in ("hardening-no-bindnow", "hardening-no-relro")),
              "negative control: lintian -I flags a command built without the hardening flags (%s)" %
              [l for l in lint.stdout.splitlines() if "hardening" in l][:3])



def hidden(cmd, **kw):
    """cmd with the build and source trees hidden (empty tmpfs over each)."""
    script = 'mount -t tmpfs none "$1" && mount -t tmpfs none "$2" && shift 2 && exec "$@"'
    return subprocess.run(["unshare", "-rm", "sh", "-c", script, "sh", build, source] + cmd,
                          capture_output=True, text=True, timeout=120, **kw)


def tripod_problem():
    hips = [(0, 0.25), (0.305, -0.25), (-0.305, -0.25), (0, -0.25), (0.305, 0.25), (-0.305, 0.25)]
    feet = [[x + 0.1 * math.cos(math.atan2(y, x)), y + 0.1 * math.sin(math.atan2(y, x)), -0.35] for x, y in hips]
    return json.dumps({"feet": feet, "mode": ["stance"] * 3 + ["swing"] * 3, "load": [-5, 10, -250, 3, 1, 2],
                       "tau_max": [18, 18, 18]}) + "\n"


prefix_root = tempfile.mkdtemp(prefix="hexforce-prefix-")   # outside both trees
try:
    pfx = os.path.join(prefix_root, "opt")
    r = subprocess.run(["cmake", "--install", build, "--prefix", pfx], capture_output=True, text=True,
                       env={k: v for k, v in os.environ.items() if k != "DESTDIR"})
    manifest = open(os.path.join(build, "install_manifest.txt")).read().split() if r.returncode == 0 else []
    outside = [f for f in manifest if not f.startswith(pfx + "/")]
    check(r.returncode == 0 and len(manifest) > 10 and not outside,
          "cmake --install --prefix P: all %d files under P (outside: %s)" % (len(manifest), outside[:3] or "none"))
    check(os.path.exists(os.path.join(pfx, "etc/hexforce/hexforced.yaml")),
          "--prefix P puts the configuration in P/etc/hexforce, not /etc")
    probe = hidden(["ls", os.path.join(source, "config")])
    check(probe.returncode != 0, "the source tree is hidden from the installed commands (ls config/: rc %d)"
          % probe.returncode)
    for c in COMMANDS:
        exe, name = os.path.join(pfx, c), os.path.basename(c)
        h, v = hidden([exe, "--help"]), hidden([exe, "--version"])
        check(h.returncode == 0 and "usage" in h.stdout.lower() and v.returncode == 0 and
              v.stdout.strip() == "%s %s" % (name, VERSION),
              "installed %s: --help exits 0 with its usage, --version prints \"%s\" (%d, %d: %s)"
              % (name, v.stdout.strip() or name + " " + VERSION, h.returncode, v.returncode,
                 (h.stderr + v.stderr).strip()[-120:]))
        bad = hidden([exe, "--no-such-option"])
        check(bad.returncode == 2 and bad.stderr.strip(), "installed %s: an unknown option is a usage error "
              "on stderr, exit 2 (%d)" % (name, bad.returncode))
    # every tool's default: the daemon's configuration of its install
    # (P/etc/hexforce/hexforced.yaml); without it, the paper's model
    daemon_conf = os.path.join(pfx, "etc/hexforce/hexforced.yaml")
    default = os.path.join(pfx, "share/hexforce/config/paper-hexapod.yaml")
    r = hidden([os.path.join(pfx, "bin/hexforce-solve")], input=tripod_problem())
    check(r.returncode == 0 and '"status":"ok"' in r.stdout.replace(" ", ""),
          "installed hexforce-solve solves a tripod on its default, the install's configuration (%s)"
          % (r.stdout.strip()[:80] or r.stderr.strip()[-160:]))
    r = hidden([os.path.join(pfx, "bin/hexforce-crawl"), "--cycles", "0.05"])
    check(r.returncode in (0, 1) and daemon_conf in r.stdout and "summary:" in r.stdout,
          "installed hexforce-crawl runs on the daemon's configuration %s (rc %d %s)"
          % (daemon_conf, r.returncode, r.stderr.strip()[-160:]))
    os.rename(daemon_conf, daemon_conf + ".away")
    r = hidden([os.path.join(pfx, "bin/hexforce-crawl"), "--cycles", "0.05"])
    os.rename(daemon_conf + ".away", daemon_conf)
    # (exit 1: the paper's 10 N m joints cannot carry its crawl, which this
    # model says; it ran on the install's model to its summary)
    check(r.returncode in (0, 1) and default in r.stdout and "summary:" in r.stdout,
          "without the daemon's configuration, installed hexforce-crawl runs on the model %s (rc %d %s)"
          % (default, r.returncode, r.stderr.strip()[-160:]))
    r = hidden([os.path.join(pfx, "bin/hexforce-crawl"), "--config", "paper-hexapod-cia402", "--cycles", "0.05"])
    check(r.returncode in (0, 1) and os.path.join(pfx, "share/hexforce/config/paper-hexapod-cia402.yaml") in r.stdout,
          "installed hexforce-crawl finds an installed model by its name (rc %d %s)"
          % (r.returncode, r.stderr.strip()[-160:]))
    r = hidden([os.path.join(pfx, "bin/hexforce-motor"), "budget"])
    check(r.returncode == 0 and "verdict" in r.stdout, "installed hexforce-motor reads its default joint map (%s)"
          % r.stderr.strip()[-160:])
    # hexforce-setup (the README's step after cmake --install) in a staging root:
    # the user from the sysusers entry, the key its own, mode 0600; again: both kept
    sroot = os.path.join(prefix_root, "root")
    subprocess.run(["cmake", "--install", build, "--prefix", "/usr"], env=dict(os.environ, DESTDIR=sroot),
                   capture_output=True, check=True)
    setup = os.path.join(sroot, "usr/sbin/hexforce-setup")
    r = subprocess.run([setup, "--root", sroot], capture_output=True, text=True, timeout=60)
    r2 = subprocess.run([setup, "--root", sroot], capture_output=True, text=True, timeout=60)
    passwd = open(os.path.join(sroot, "etc/passwd")).read() if os.path.exists(os.path.join(sroot, "etc/passwd")) else ""
    user = [l.split(":") for l in passwd.splitlines() if l.startswith("hexforce:")]
    skey = os.path.join(sroot, "etc/hexforce/command.key")
    st = os.stat(skey) if os.path.exists(skey) else None
    check(r.returncode == 0 and user and st is not None and st.st_mode & 0o777 == 0o600 and
          st.st_uid == int(user[0][2]) and r2.returncode == 0 and "kept" in r2.stdout,
          "hexforce-setup --root: user hexforce (%s), its key mode 0600 owned by it; a second run keeps both (%s)"
          % (user[0][2] if user else "none", (r.stderr + r2.stderr).strip()[-120:]))
    key = os.path.join(prefix_root, "command.key")
    r = hidden([os.path.join(pfx, "bin/hexforce-command"), "--new-key", key])
    conf = os.path.join(prefix_root, "hexforced.yaml")
    open(conf, "w").write(open(os.path.join(pfx, "etc/hexforce/hexforced.yaml")).read()
                          .replace("/etc/hexforce/command.key", key))
    r2 = hidden([os.path.join(pfx, "sbin/hexforced"), "--check-config", "--config", conf])
    check(r.returncode == 0 and r2.returncode == 0, "installed hexforced passes --check-config on the installed "
          "configuration with a new key (%s)" % (r.stderr + r2.stderr).strip()[-160:])
    # a planner built against the installed -dev side alone (the trees
    # hidden): with pkg-config, and with find_package(hexforce); it solves
    # the tripod through libhexforce and publishes a body_state_t
    planner_src = os.path.join(prefix_root, "planner")
    shutil.copytree(os.path.join(source, "tests/data/planner"), planner_src)
    libdir = [d for d, _, files in os.walk(pfx) if "hexforce.pc" in files]
    pc = libdir[0] if libdir else os.path.join(pfx, "lib/pkgconfig")
    robot = os.path.join(pfx, "share/hexforce/config/paper-hexapod-ak80.yaml")
    env = dict(os.environ, PKG_CONFIG_PATH=pc)
    exe = os.path.join(planner_src, "planner-pc")
    # the headers are <hexforce/...>: no folder of a generic name (config/)
    # on a planner's include path, and the installed headers' own includes
    # say hexforce/ too
    cflags = hidden(["pkg-config", "--cflags", "hexforce"], env=env).stdout.split()
    incs = [os.path.join(dp, f) for dp, _, fs in os.walk(os.path.join(pfx, "include/hexforce")) for f in fs
            if f.endswith(".h") and os.path.basename(dp) in ("config", "control", "drivers")]
    bad_incs = [(os.path.basename(h), l.strip()) for h in incs for l in open(h)
                if l.startswith('#include "') and not l.startswith('#include "hexforce/')]
    check(incs and not bad_incs and all(not f.endswith("/include/hexforce") for f in cflags),
          "pkg-config's Cflags name include/ (%s), and the %d installed headers include hexforce/... (%s)"
          % (cflags, len(incs), bad_incs[:2] or "none other"))
    # libhexforce is static only: plain --libs must link as --static does
    # (issue 32: without --static, remainder@@GLIBC and libyaml were missing)
    for how in ("--libs", "--libs --static"):
        r = hidden(["sh", "-c", 'cc -std=c11 -o "$1" "$2" $(pkg-config --cflags %s hexforce) && "$1" "$3"' % how,
                    "sh", exe, os.path.join(planner_src, "planner.c"), robot], env=env)
        check(r.returncode == 0 and r.stdout.startswith("planner: ok, ok"),
              "a planner built with pkg-config %s against the installed -dev side solves and publishes (%s)"
              % (how, r.stdout.strip() or r.stderr.strip()[-300:]))
    pb = os.path.join(planner_src, "build")
    r = hidden(["sh", "-c", 'cmake -S "$1" -B "$2" -DCMAKE_PREFIX_PATH="$3" >/dev/null && '
                'cmake --build "$2" >/dev/null && "$2/planner" "$4"', "sh", planner_src, pb, pfx, robot])
    check(r.returncode == 0 and r.stdout.startswith("planner: ok, ok"),
          "a planner built with find_package(hexforce) solves and publishes (%s)"
          % (r.stdout.strip() or r.stderr.strip()[-300:]))
    check(os.path.exists(os.path.join(pfx, "share/hexforce/lcmtypes/body_state_t.lcm")),
          "the .lcm files are installed (share/hexforce/lcmtypes) for planners in other languages")
    # bash completion: options from each command's --help, a file after an
    # option its --help says takes one, hexforce-command's verbs
    comp = os.path.join(pfx, "share/bash-completion/completions")
    script = ('source /usr/share/bash-completion/bash_completion; source "%s/hexforce-solve"; '
              'complete_words() { COMP_WORDS=("$@"); COMP_CWORD=$(($# - 1)); COMP_LINE="$*"; COMP_POINT=${#COMP_LINE}; '
              '_hexforce "$1" "${COMP_WORDS[-1]}" "${COMP_WORDS[-2]}"; echo "${COMPREPLY[*]}"; }; '
              'cd "%s"; complete_words hexforce-solve --ro; complete_words hexforce-command e; '
              'complete_words hexforce-solve --robot share/hexforce/config/paper-hexapod-a; '
              'complete_words hexforce-monitor --j' % (comp, pfx))
    r = subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, PATH=os.path.join(pfx, "bin") + ":" + os.environ["PATH"]))
    got = r.stdout.splitlines()
    want = ["--robot", "enable estop", "share/hexforce/config/paper-hexapod-ak80.yaml", "--json"]
    check(all(os.path.exists(os.path.join(comp, os.path.basename(c))) for c in COMMANDS) and got == want,
          "bash completion for every command: options from --help, files after --robot, the verbs (%s%s)"
          % (got, r.stderr.strip()[-120:]))
    # a man page for every command and for the configuration file, installed
    # and rendered (help2man over --help; scdoc)
    pages = [(os.path.basename(c), "8" if c.startswith("sbin/") else "1") for c in COMMANDS]
    for name, sec in pages + [("hexforced.yaml", "5")]:
        page = os.path.join(pfx, "share/man/man%s/%s.%s.gz" % (sec, name, sec))
        r = subprocess.run(["man", "-l", page], capture_output=True, text=True,
                           env=dict(os.environ, MANWIDTH="100", MAN_KEEP_FORMATTING="0"))
        text = re.sub(r".\x08", "", r.stdout)
        want = "--version" if sec != "5" else "daemon:"
        check(r.returncode == 0 and re.search(r"^NAME\s*\n\s+%s - \S" % re.escape(name), text, re.M) and
              want in text, "man page %s(%s) installed and rendered: NAME, and %s in it" % (name, sec, want))
    # systemd-analyze verify on the staged unit: its ExecStart there (a
    # tmpfs over /usr/sbin in a mount namespace, the staged hexforced in it)
    # and its Documentation=man:hexforced(8) found in the staged man pages;
    # without them (the negative control) verify fails naming the page
    unit = os.path.join(pfx, "lib/systemd/system/hexforced.service")
    staged_unit = os.path.join(prefix_root, "hexforced.service")
    open(staged_unit, "w").write(open(unit).read().replace(pfx + "/", "/usr/"))
    script = ('mount -t tmpfs none /usr/sbin && cp "$1" /usr/sbin/hexforced && shift && exec "$@"')
    verify = ["unshare", "-rm", "sh", "-c", script, "sh", os.path.join(pfx, "sbin/hexforced"),
              "systemd-analyze", "verify", staged_unit]
    good = subprocess.run(verify, capture_output=True, text=True, timeout=60,
                          env=dict(os.environ, MANPATH=os.path.join(pfx, "share/man")))
    check(good.returncode == 0, "systemd-analyze verify: the unit, its ExecStart and its man page (%s)"
          % (good.stdout + good.stderr).strip()[-200:])
    bad = subprocess.run(verify, capture_output=True, text=True, timeout=60,
                         env={k: v for k, v in os.environ.items() if k != "MANPATH"})
    check(bad.returncode != 0 and "man hexforced(8)" in bad.stdout + bad.stderr,
          "negative control: without the man pages verify fails on man:hexforced(8) (%s)"
          % (bad.stdout + bad.stderr).strip()[-120:])
finally:
    shutil.rmtree(prefix_root, ignore_errors=True)

finish()
