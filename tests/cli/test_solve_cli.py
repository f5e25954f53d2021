#!/usr/bin/env python3
"""hexforce-solve as a user runs it: JSON Lines in, one result per line out,
bad lines answered with "invalid" and the stream going on."""
import json
import os
import math
import subprocess
import sys

solve, config = sys.argv[1], sys.argv[2]
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "lib"))  # tests/lib: hftest
from hftest import check, failures, finish, passes  # noqa: E402,F401




def feet(reach=0.1, z=-0.35):
    hips = [(0, 0.25), (0.305, -0.25), (-0.305, -0.25), (0, -0.25), (0.305, 0.25), (-0.305, 0.25)]
    out = []
    for x, y in hips:
        a = math.atan2(y, x)
        out.append([x + reach * math.cos(a), y + reach * math.sin(a), z])
    return out


tripod = {"feet": feet(), "mode": ["stance"] * 3 + ["swing"] * 3, "load": [-5, 10, -250, 3, 1, 2]}
lines = [
    json.dumps(dict(tripod)),                                      # 1 literal: infeasible
    json.dumps(dict(tripod, tau_max=[18, 18, 18])),                # 2 ok, reduced
    json.dumps(dict(tripod, tau_max=[18, 18, 18], method="qp", pyramid=8, fz_max=400)),  # 3
    "{not json",                                                   # 4
    json.dumps(dict(tripod, colour="red")),                        # 5 unknown key
    json.dumps(dict(tripod, mode=["stance"] * 2 + ["jump"] + ["swing"] * 3)),  # 6
    "",                                                            # blank: skipped
    json.dumps(dict(tripod, feet=feet(reach=1.0), tau_max=[18, 18, 18])),  # 7 unreachable
    '{"feet": [[NaN, 0, 0]]}',                                     # 8 NaN is not JSON
    json.dumps(dict(tripod, mode=["unloading"] * 3 + ["stance"] * 3, tau_max=[18, 18, 18],
                    latched=[[0, 0, 0]] * 6)),                     # 9 missing delta
    json.dumps(dict(tripod, mode=["stance"] * 6, tau_max=[18, 18, 18], weights="torque")),  # 10
]
proc = subprocess.run([solve, "--robot", config + "/paper-hexapod.yaml"],
                      input="\n".join(lines) + "\n", capture_output=True, text=True, timeout=60)
check(proc.returncode == 0, "exit status 0 (got %d, stderr %r)" % (proc.returncode, proc.stderr))
out = [json.loads(l) for l in proc.stdout.splitlines()]
check(len(out) == 10, "one result per non-blank line (got %d)" % len(out))
keys = {"status", "reason", "method", "forces", "joints", "torques", "objective", "residual", "solve_ns",
        "leg_kinematics"}
for i, r in enumerate(out):
    check(keys <= set(r), "line %d has every output key" % (i + 1))
    flat = [v for m in ("forces", "joints", "torques") for row in r[m] for v in row]
    check(all(math.isfinite(v) for v in flat) and len(flat) == 54, "line %d: 6x3 finite matrices" % (i + 1))

expect = ["infeasible", "ok", "ok", "invalid", "invalid", "invalid", "unreachable", "invalid",
          "invalid", "ok"]
for i, (r, st) in enumerate(zip(out, expect)):
    check(r["status"] == st, "line %d status %s (got %s: %s)" % (i + 1, st, r["status"], r["reason"]))
check("torque limit" in out[0]["reason"], "literal paper parameters: reason names the torque limit")
check(out[1]["method"] == "reduced" and out[1]["residual"] <= 1e-9, "auto tripod uses the reduced method")
check(out[2]["method"] == "qp", "method qp is honoured")
check(abs(sum(f[2] for f in out[1]["forces"]) - 250) < 1e-9, "feet carry Fz = 250 N (sum f = -F)")
check("line 4: JSON" in out[3]["reason"], "bad JSON names the line")
check(out[3]["leg_kinematics"] == ["not computed"] * 6 and out[1]["leg_kinematics"] == ["ok"] * 6,
      "leg_kinematics: ok when solved, not computed when the input failed first")
check("colour: unknown key" in out[4]["reason"], "unknown key is named")
check("mode[2]" in out[5]["reason"], "bad mode is named")
check("leg 1" in out[6]["reason"] or "leg" in out[6]["reason"], "unreachable names the leg")
check("delta" in out[8]["reason"], "missing delta is named")
check(out[9]["method"] == "qp", "six stance legs use the QP")
# the stages of a solve: IK, assembly and the solver proper, each timed and
# within the whole solve's time; none for a line that never reached IK
for i in (1, 2, 9):
    st = out[i].get("stage_ns", {})
    check(set(st) == {"kinematics", "assembly", "solve", "certificate"} and all(v > 0 for v in st.values()) and
          sum(st.values()) <= out[i]["solve_ns"],
          "line %d: stage_ns, each > 0, together within solve_ns (%s of %s)" % (i + 1, st, out[i]["solve_ns"]))
check(out[3]["stage_ns"] == {"kinematics": 0, "assembly": 0, "solve": 0, "certificate": 0}, "bad JSON: no stage timed")
# every ok answer carries its optimality certificate, each residual within
# the tolerance printed beside it; a failed solve has none to carry
conditions = ("primal", "dual", "complementarity", "stationarity")
for i in (1, 2, 9):
    c = out[i]["certificate"]
    check(c["checked"] and c["ok"] and all(0 <= c[k] <= c["tolerance"][k] for k in conditions),
          "line %d: certificate holds (%s)" % (i + 1, c))
check(not out[0]["certificate"]["checked"] and not out[0]["certificate"]["ok"],
      "infeasible: no certificate (%s)" % out[0]["certificate"])
check("qp_distance" not in out[1]["certificate"], "no --compare-qp: no distance from the QP")
proc = subprocess.run([solve, "--robot", config + "/paper-hexapod.yaml", "--compare-qp"],
                      input=lines[1] + "\n" + lines[9] + "\n", capture_output=True, text=True, timeout=60)
cq = [json.loads(l) for l in proc.stdout.splitlines()]
check(len(cq) == 2 and cq[0]["method"] == "reduced" and cq[0]["certificate"]["qp_distance"] >= 0 and
      math.isfinite(cq[0]["certificate"]["qp_objective_gap"]) and "qp_distance" not in cq[1]["certificate"],
      "--compare-qp: the reduced answer's distance from the QP's, none for a QP answer (%s)" %
      [r["certificate"] for r in cq])
check(out[6]["stage_ns"]["kinematics"] > 0 and out[6]["stage_ns"]["solve"] == 0,
      "unreachable: IK timed, no solve (%s)" % out[6]["stage_ns"])

# contact normals (body frame): a common tilted one keeps the reduced
# method, differing ones go to the QP, a zero row is the body's z; a short
# one is named (issue 11)
t = math.radians(10)
tilted = [[-math.sin(t), 0, math.cos(t)]] * 6
mixed = [[0, 0, 0]] * 6
mixed = [[math.sin(t), 0, math.cos(t)]] + mixed[1:]
nl = [json.dumps(dict(tripod, tau_max=[18, 18, 18], normals=tilted)),
      json.dumps(dict(tripod, tau_max=[18, 18, 18], normals=mixed)),
      json.dumps(dict(tripod, tau_max=[18, 18, 18], normals=[[0, 0, 0]] * 6)),
      json.dumps(dict(tripod, tau_max=[18, 18, 18], normals=[[1e-9, 0, 0]] + [[0, 0, 1]] * 5)),
      json.dumps(dict(tripod, tau_max=[18, 18, 18], normals=[[0, 0, 1]] * 5))]
proc = subprocess.run([solve, "--robot", config + "/paper-hexapod.yaml"],
                      input="\n".join(nl) + "\n", capture_output=True, text=True, timeout=60)
no = [json.loads(l) for l in proc.stdout.splitlines()]
check(len(no) == 5 and no[0]["status"] == "ok" and no[0]["method"] == "reduced",
      "normals: a common tilted normal keeps the reduced method (%s)" % (no[0]["reason"] if no else None))
check(len(no) == 5 and no[1]["status"] == "ok" and no[1]["method"] == "qp",
      "normals: differing normals go to the QP")
check(len(no) == 5 and no[2]["forces"] == out[1]["forces"], "normals: zero rows are the body's z axis")
check(len(no) == 5 and no[3]["status"] == "invalid" and "normals[0]: too short" in no[3]["reason"],
      "normals: a row too short for a direction is named (%s)" % (no[3]["reason"] if len(no) > 3 else None))
check(len(no) == 5 and no[4]["status"] == "invalid" and "normals" in no[4]["reason"],
      "normals: 5 rows instead of 6 is named (%s)" % (no[4]["reason"] if len(no) > 4 else None))

# friction (docs/design.md section 3.3): the cone by default carries a push
# of 0.4 of the weight across the 4-facet pyramid's facet (its reach there:
# 0.354 for mu 0.5), the fixed pyramid asked for by "friction" does not;
# a bad value is named
push = dict(tripod, mode=["stance"] * 6, tau_max=[18, 18, 18], load=[100, 0, -250, 0, 0, 0], method="qp")
fl = [json.dumps(push), json.dumps(dict(push, friction="pyramid")), json.dumps(dict(push, friction="exact"))]
proc = subprocess.run([solve, "--robot", config + "/paper-hexapod.yaml"],
                      input="\n".join(fl) + "\n", capture_output=True, text=True, timeout=60)
fr = [json.loads(l) for l in proc.stdout.splitlines()]
check(len(fr) == 3 and fr[0]["status"] == "ok" and all(
    math.hypot(f[0], f[1]) <= 0.5 * f[2] + 1e-9 for f in fr[0]["forces"]),
    "friction: the cone carries 0.4 of the weight sideways, inside the cone (%s)"
    % (fr[0]["reason"] if fr else None))
check(len(fr) == 3 and fr[1]["status"] == "infeasible" and "friction" in fr[1]["reason"],
      "friction: the fixed 4-facet pyramid cannot, naming friction (%s)" % (fr[1]["reason"] if len(fr) > 1 else None))
check(len(fr) == 3 and fr[2]["status"] == "invalid" and "friction: expected" in fr[2]["reason"],
      "friction: a bad value is named (%s)" % (fr[2]["reason"] if len(fr) > 2 else None))

# loading legs (docs/design.md section 3.2): the blend of the tripod's
# distribution and the six legs', lambda : 1 - lambda; the factor required
six = dict(tripod, mode=["stance"] * 6, tau_max=[18, 18, 18])
ll = [json.dumps(dict(tripod, tau_max=[18, 18, 18])), json.dumps(six),
      json.dumps(dict(six, mode=["stance"] * 3 + ["loading"] * 3, loading=0.25)),
      json.dumps(dict(six, mode=["stance"] * 3 + ["loading"] * 3)),
      json.dumps(dict(six, mode=["stance"] * 3 + ["loading"] * 3, loading=1.5))]
proc = subprocess.run([solve, "--robot", config + "/paper-hexapod.yaml"],
                      input="\n".join(ll) + "\n", capture_output=True, text=True, timeout=60)
lo = [json.loads(l) for l in proc.stdout.splitlines()]
blend_ok = len(lo) == 5 and lo[2]["status"] == "ok" and all(
    abs(lo[2]["forces"][j][c] - (0.75 * lo[0]["forces"][j][c] + 0.25 * lo[1]["forces"][j][c])) < 1e-6
    for j in range(6) for c in range(3))
check(blend_ok, "loading: lambda 0.25 gives 0.75 x the tripod's forces + 0.25 x the six legs' (%s)"
      % (lo[2]["reason"] if len(lo) > 2 else None))
check(len(lo) == 5 and lo[3]["status"] == "invalid" and "loading: required with loading legs" in lo[3]["reason"],
      "loading: the factor missing is named (%s)" % (lo[3]["reason"] if len(lo) > 3 else None))
check(len(lo) == 5 and lo[4]["status"] == "invalid" and "loading: 1.5 is outside [0, 1]" in lo[4]["reason"],
      "loading: a factor out of range is named (%s)" % (lo[4]["reason"] if len(lo) > 4 else None))

bad = subprocess.run([solve, "--robot", "/nonexistent.yaml"], input="", capture_output=True, text=True)
check(bad.returncode == 2 and "/nonexistent.yaml" in bad.stderr, "a missing robot file: exit 2 naming it")

# one convention for every tool (issue 32): --config, in both option forms,
# with --robot kept as its alias; an installed model found by its name, and
# a name that is none of them answered with the ones there are
TRIPOD_LINE = json.dumps(dict(tripod, tau_max=[18, 18, 18])) + "\n"
forms = {"--config FILE": ["--config", config + "/paper-hexapod-ak80.yaml"],
         "--config=FILE": ["--config=" + config + "/paper-hexapod-ak80.yaml"],
         "--robot FILE": ["--robot", config + "/paper-hexapod-ak80.yaml"],
         "--robot=FILE": ["--robot=" + config + "/paper-hexapod-ak80.yaml"],
         "--config NAME": ["--config", "paper-hexapod-ak80"],
         "--config NAME.yaml": ["--config=paper-hexapod-ak80.yaml"]}
answers = {}
for form, args in forms.items():
    r = subprocess.run([solve, *args], input=TRIPOD_LINE, capture_output=True, text=True)
    if r.returncode == 0:
        result = json.loads(r.stdout)
        result.pop("solve_ns", None), result.pop("stage_ns", None)   # times differ run to run
        answers[form] = (0, json.dumps(result, sort_keys=True))
    else:
        answers[form] = (r.returncode, r.stderr.strip())
check(len({a for a in answers.values()}) == 1 and answers["--config FILE"][0] == 0,
      "--config FILE, --config=FILE, --robot, and an installed model's name give the same answer (%r)"
      % {f: a[1][-80:] for f, a in answers.items()})
r = subprocess.run([solve, "--config", "paper-hexapod-ak8O"], input="", capture_output=True, text=True)
check(r.returncode == 2 and "paper-hexapod-ak8O: cannot open" in r.stderr and
      "the installed models, by name: paper-hexapod, paper-hexapod-ak80, paper-hexapod-cia402, paper-hexapod-damiao, paper-hexapod-mixed, paper-hexapod-robstride" in r.stderr,
      "a name that is no model: exit 2, the installed models listed (%s)" % r.stderr.strip()[-200:])

finish()
