#!/usr/bin/env python3
"""The source tree's layers (docs/design.md, section 1), checked.

Usage: check_layers.py SOURCE_DIR

Every quoted include of ours must come from a folder the including
folder may use (the table below is the design card's "may include"
column); a protocol's frames are included only in drivers/ and the drives'
emulation; and no code outside drivers/ compares a driver's name (callers
test a method table's slot, or dispatch on the table's address).

The negative control: the same rules run over a scratch tree with one
known violation of each kind, and must reject every one, or the check
proves nothing.
"""
import os
import re
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, finish  # noqa: E402

LCM = "lcmtypes"   # the generated headers: "hexforce_*_t.h", no folder
BASE = ["control/", "drivers/", "config/", "cli/"]
# folder -> the include prefixes (ours) its files may use
MAY_INCLUDE = {
    "cli/": ["cli/"],
    "control/": ["control/"],
    "drivers/": ["drivers/"],
    "config/": ["config/", "control/", "drivers/", "cli/"],
    "daemon/core/": ["control/", "drivers/", "config/", "daemon/core/"],   # no LCM: daemon/io marshals
    "daemon/io/": BASE + ["daemon/", LCM],
    "sim_replay/world/": BASE + ["sim_replay/world/"],
    "sim_replay/replay/": BASE + ["sim_replay/world/", "sim_replay/replay/", "daemon/io/command_auth.h", LCM],
    "sim_replay/sim/": BASE + ["sim_replay/world/", "sim_replay/sim/", LCM],
    "tools/": BASE + ["daemon/", "tools/", LCM],
}
# a protocol's frames: only the drivers, and the drives' emulation (the other end of the bus)
FRAMES = re.compile(r'#include\s+"drivers/(mit|cia402|robstride|damiao)_frame\.h"')
FRAMES_MAY = ("drivers/", "sim_replay/world/drive_emu.c")
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)
NAME_COMPARE = re.compile(r'str(n?case)?cmp\s*\([^;]*->\s*name\b[^;]*"(mit|cia402|robstride|damiao)"|'
                          r'str(n?case)?cmp\s*\([^;]*"(mit|cia402|robstride|damiao)"[^;]*->\s*name\b')


def allowed(folder, inc):
    for prefix in MAY_INCLUDE[folder]:
        if prefix == LCM:
            if "/" not in inc and re.fullmatch(r"hexforce_[a-z_]+_t\.h", inc):
                return True
        elif inc.startswith(prefix):
            return True
    return False


def violations(top):
    found = []
    for folder in MAY_INCLUDE:
        root = os.path.join(top, folder)
        for dirpath, _, files in os.walk(root):
            for f in sorted(files):
                if not f.endswith((".c", ".h", ".cpp")):
                    continue
                path = os.path.join(dirpath, f)
                rel = os.path.relpath(path, top)
                # a file belongs to the deepest folder of the table that holds it
                owner = max((k for k in MAY_INCLUDE if rel.startswith(k)), key=len)
                if owner != folder:
                    continue
                text = open(path, encoding="utf-8", errors="replace").read()
                for m in INCLUDE.finditer(text):
                    line = text.count("\n", 0, m.start()) + 1
                    inc = m.group(1)
                    if not allowed(folder, inc):
                        found.append("%s:%d: includes \"%s\" (%s may include %s)"
                                     % (rel, line, inc, folder, ", ".join(MAY_INCLUDE[folder])))
                for m in FRAMES.finditer(text):
                    if not rel.startswith(FRAMES_MAY):
                        line = text.count("\n", 0, m.start()) + 1
                        found.append("%s:%d: includes a protocol's frames outside drivers/" % (rel, line))
                if not rel.startswith("drivers/"):
                    for m in NAME_COMPARE.finditer(text):
                        line = text.count("\n", 0, m.start()) + 1
                        found.append("%s:%d: compares a driver's name outside drivers/" % (rel, line))
    return found


def negative_control():
    """One violation of each kind in a scratch tree: each must be found."""
    cases = {
        "sim_replay/sim/x.c": '#include "sim_replay/replay/play_record.h"\n',
        "sim_replay/replay/x.c": '#include "sim_replay/sim/sim_planner.h"\n',
        "daemon/io/x.c": '#include "drivers/cia402_frame.h"\n',
        "sim_replay/world/x.c": 'int f(const motor_driver *d) { return !strcmp(d->name, "mit"); }\n',
        "control/x.c": '#include "drivers/motor.h"\n',
        "daemon/core/x.c": '#include "daemon/io/motor_io.h"\n',
        "daemon/core/y.c": '#include "hexforce_status_t.h"\n',
        "drivers/x.c": '#include "hexforce_status_t.h"\n',
    }
    caught = 0
    for rel, text in cases.items():
        with tempfile.TemporaryDirectory() as top:
            for folder in MAY_INCLUDE:
                os.makedirs(os.path.join(top, folder), exist_ok=True)
            with open(os.path.join(top, rel), "w") as f:
                f.write(text)
            got = violations(top)
            ok = any(g.startswith(rel + ":") for g in got)
            check(ok, "negative control: %s (%s) is caught" % (rel, text.strip()[:60]))
            caught += ok
    return caught


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: check_layers.py SOURCE_DIR")
    top = sys.argv[1]
    found = violations(top)
    for v in found:
        print("  " + v)
    nfiles = sum(len([f for f in fs if f.endswith((".c", ".h", ".cpp"))])
                 for folder in MAY_INCLUDE for _, _, fs in os.walk(os.path.join(top, folder)))
    check(nfiles > 100, "the tree has the project's sources (%d files in the table's folders)" % nfiles)
    check(not found, "no include goes outside its layer, no protocol's frames or driver-name "
          "compare outside drivers/ (%d found)" % len(found))
    negative_control()
    finish()


if __name__ == "__main__":
    main()
