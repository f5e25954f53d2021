#!/usr/bin/env python3
"""One command-line convention for every command (issue 32): each takes an
option's value as `--opt VAL` and as `--opt=VAL` alike, and words a usage
error alike ("PROGRAM: unknown or ambiguous option '--x'", exit 2). For
each command, one option with a value is given both ways, and the two runs
must agree (exit status and output; times and paths masked); then an
unknown option must be refused in those words.

Negative control: the judge itself, handed two runs that disagree (a
command that took only one form), must say so.

hexforce-setup runs with a systemd-sysusers of the test's first in PATH that
changes nothing and fails, so that even a --root the script failed to read
could never touch this machine's users or keys.

Usage: test_option_forms.py BUILD_DIR SOURCE_DIR [--no-spy]"""
import os
import re
import subprocess
import sys
import tempfile

build, source = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, failures, finish, passes  # noqa: E402,F401

ak80 = os.path.join(source, "config", "paper-hexapod-ak80.yaml")
scratch = tempfile.mkdtemp(prefix="hexforce-forms-")
fake_bin = os.path.join(scratch, "bin")
os.makedirs(fake_bin)
with open(os.path.join(fake_bin, "systemd-sysusers"), "w") as f:
    f.write("#!/bin/sh\necho 'systemd-sysusers of the test: nothing done' >&2\nexit 3\n")
os.chmod(os.path.join(fake_bin, "systemd-sysusers"), 0o755)
ENV = dict(os.environ, PATH=fake_bin + os.pathsep + os.environ.get("PATH", ""))
# command, the option given both ways, its value, the rest of the line (a
# run that ends by itself: a check, a dry run, a refusal)
CASES = [
    ("hexforced", "--config", ak80, ["--check-config"]),
    ("hexforced", "--rate", "250", ["--config", ak80, "--check-config"]),
    ("hexforce-solve", "--config", ak80, []),
    ("hexforce-solve", "--robot", ak80, []),
    ("hexforce-motor", "--config", ak80, ["budget", "1000"]),
    ("hexforce-motor", "--joint", "2.2", ["--config", ak80, "--dry-run", "set", "0", "0", "0", "0", "0"]),
    ("hexforce-crawl", "--cycles", "0.02", ["--config", ak80]),
    ("hexforce-replay", "--config", ak80, ["--write-log", os.path.join(scratch, "x.lcm"), "--cycles", "0.02"]),
    ("hexforce-command", "--lcm-url", "memq://", ["--wait", "0", "estop"]),
    ("hexforce-monitor", "--timeout", "0.2", ["--lcm-url", "memq://", "--once"]),
    ("hexforce-setup", "--root", os.path.join(scratch, "no-such-root"), []),
]
if "--no-spy" not in sys.argv:   # (HEXFORCE_SPY=OFF builds none)
    CASES.append(("hexforce-spy", "--lcm-url", "memq://", ["--no-such-option"]))


def run(cmd, args):
    r = subprocess.run([os.path.join(build, cmd)] + args, input="", capture_output=True, text=True, timeout=60,
                       env=ENV)
    mask = lambda t: re.sub(r"\d+ [nu]s|\d+\.\d+|\d{5,}", "N", t)   # times, counters
    return r.returncode, mask(r.stdout), mask(r.stderr)


def disagree(a, b):
    return a != b


for cmd, opt, val, rest in CASES:
    spaced = run(cmd, [opt, val] + rest)
    joined = run(cmd, ["%s=%s" % (opt, val)] + rest)
    check(not disagree(spaced, joined), "%s: %s VAL and %s=VAL agree (exit %d, %d: %s)"
          % (cmd, opt, opt, spaced[0], joined[0], (spaced[2] or joined[2]).strip()[-140:]))
    bad = run(cmd, ["--no-such-option"])
    check(bad[0] == 2 and "%s: unknown or ambiguous option '--no-such-option'" % cmd in bad[2],
          "%s: an unknown option: exit 2, in the one wording (%s)" % (cmd, bad[2].strip().splitlines()[:1]))

# negative control: the old hexforce-spy's parsing (--lcm-url=URL only),
# judged the same way, must be caught
old_spy = os.path.join(scratch, "old-spy")
with open(old_spy, "w") as f:
    f.write('#!/bin/sh\nfor a in "$@"; do case "$a" in --lcm-url=*) ;; *) echo "unknown argument $a" >&2; '
            'exit 2 ;; esac; done\necho ok\n')
os.chmod(old_spy, 0o755)
check(disagree(run(old_spy, ["--lcm-url", "memq://"]), run(old_spy, ["--lcm-url=memq://"])),
      "negative control: a command that takes one form only (the old hexforce-spy's parsing) is caught")
finish()
