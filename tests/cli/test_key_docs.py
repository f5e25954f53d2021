#!/usr/bin/env python3
"""The daemon's keys as documented agree with the one key table that drives
the loader (`KEYS` in config/daemon_settings.c): docs/daemon.md's table of
the `daemon:` section has a row for every key and no other, each row's
default is what `hexforced --print-config` prints for a configuration with
no `daemon:` section, and the hexforced.yaml(5) source names every key.
Negative control: the same judge, run on the table with one row taken out
and one default changed, must name both.

Usage: test_key_docs.py HEXFORCED SOURCE_DIR"""
import os
import re
import subprocess
import sys

hexforced, src = sys.argv[1], os.path.abspath(sys.argv[2])
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, failures, finish, passes  # noqa: E402,F401




def table_keys():
    text = open(os.path.join(src, "config", "daemon_settings.c")).read()
    body = text[text.index("static const dkey KEYS[]"):]
    body = body[:body.index("};")]
    return re.findall(r'\b(?:NUM|INT|BOOL|STR)\("(\w+)"', body)


def printed_defaults():
    r = subprocess.run([hexforced, "--config", os.path.join(src, "config", "paper-hexapod-ak80.yaml"),
                        "--print-config"], capture_output=True, text=True, timeout=30)
    if r.returncode != 0:
        sys.exit("test_key_docs: --print-config failed: " + r.stderr)
    section = r.stdout[r.stdout.index("\ndaemon:\n"):]
    return dict(re.findall(r"^  (\w+): (.*)$", section, re.M))


def doc_rows(doc):
    """{key: default as documented} from the `daemon:` section's table."""
    section = doc[doc.index("## The `daemon:` section"):]
    section = section[:section.index("\n## ", 3)]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.split("|")[1:-1]]
        if len(cells) < 3 or not cells[0].startswith("`"):
            continue
        keys = re.findall(r"`(\w+)`", cells[0])
        defaults = [d.strip() for d in cells[1].split(",")] if len(keys) > 1 else [cells[1]]
        for k, d in zip(keys, defaults + [""] * len(keys)):
            rows[k] = d
    return rows


def same(doc_default, printed):
    """A number or a boolean documented as printed (1.0 is 1, 1e-3 is
    0.001); strings (paths, URLs, "none") are prose, not judged."""
    if printed in ("true", "false"):
        return doc_default == printed
    try:
        return float(doc_default.strip("`")) == float(printed)
    except ValueError:
        return not re.fullmatch(r"-?[0-9.e+-]+", printed)   # a string printed: any prose will do


def judge(keys, printed, rows, man):
    """The disagreements, each named."""
    problems = ["%s: in KEYS, no row in docs/daemon.md" % k for k in keys if k not in rows]
    problems += ["%s: a row in docs/daemon.md, not in KEYS" % k for k in rows if k not in keys]
    problems += ["%s: docs/daemon.md says %s, --print-config %s" % (k, rows[k], printed[k])
                 for k in keys if k in rows and k in printed and not same(rows[k], printed[k])]
    problems += ["%s: not named in hexforced.yaml.5.scd" % k for k in keys if "*%s*" % k not in man]
    return problems


keys = table_keys()
printed = printed_defaults()
doc = open(os.path.join(src, "docs", "daemon.md")).read()
man = open(os.path.join(src, "docs", "man", "hexforced.yaml.5.scd")).read()
rows = doc_rows(doc)
check(len(keys) >= 25 and len(rows) >= 25, "%d keys in KEYS, %d rows in docs/daemon.md" % (len(keys), len(rows)))
check(set(printed) <= set(keys), "--print-config prints only keys of KEYS (%d)" % len(printed))
problems = judge(keys, printed, rows, man)
check(not problems, "docs/daemon.md and hexforced.yaml(5) agree with KEYS and the defaults%s"
      % ("" if not problems else ": " + "; ".join(problems)))
# negative control: one row gone, one default changed
doctored = dict(rows)
doctored.pop("torque_scale", None)
doctored["rate_hz"] = "400"
control = judge(keys, printed, doctored, man)
check(any(p.startswith("torque_scale: in KEYS, no row") for p in control) and
      any(p.startswith("rate_hz: docs/daemon.md says 400") for p in control),
      "negative control: a missing row and a wrong default are named (%s)" % "; ".join(control))


def section_keys():
    """Every key the can, motor_models and joints sections read, from the
    loader itself (config/joint_map_section.c: its CY_LastIs tests and its
    name tables), so a key added there must be documented."""
    text = open(os.path.join(src, "config", "joint_map_section.c")).read()
    found = set(re.findall(r'CY_LastIs\(key, "(\w+)"\)', text))
    for table in re.findall(r"_names\[\d+\] = \{([^}]*)\}", text) + re.findall(r"fields\[\d+\] = \{([^}]*)\}", text):
        found |= set(re.findall(r'"(\w+)"', table))
    return found


def undocumented(keys, man):
    return sorted(k for k in keys if "*%s*" % k not in man)


joint_keys = section_keys()
check({"interfaces", "master_id", "reply_bytes", "rated_torque", "counts_per_rad", "kp"} <= joint_keys,
      "the joint map's keys read from its loader (%d)" % len(joint_keys))
missing = undocumented(joint_keys, man)
check(not missing, "hexforced.yaml(5) names every key of can, motor_models and joints%s"
      % ("" if not missing else ": missing " + ", ".join(missing)))
check("*motor_models:*" in man, "hexforced.yaml(5) has a motor_models section")
control = undocumented(joint_keys, man.replace("*counts_per_rad*", "counts_per_rad"))
check(control == ["counts_per_rad"], "negative control: a key taken out of the page is named (%r)" % control)

finish()
