#!/usr/bin/env python3
"""Properties every force-distribution answer must have, over problems
Hypothesis draws (python3-hypothesis), through hexforce-solve's JSON:

  - no NaN or Inf anywhere in any result, and a known status;
  - every "ok": its optimality certificate checked and holding (each KKT
    residual within the tolerance printed beside it), equilibrium to
    FD_RESIDUAL_TOL, every joint within tau_max, every stance foot inside
    the cone of mu about its normal, swing feet carrying nothing;
  - every verdict of the exact QP on the cone agrees with an independent
    conic solver (Clarabel, tests/reference/check_cone.py's rule: "ok"
    inside the true cone within 1 % of its optimum; "infeasible" infeasible
    for the cone of 0.99 mu); on the fixed pyramid, with Clarabel's QP on
    the same rows (check_cone.judge_rows: "ok" within 1e-6 of its optimum,
    "infeasible" infeasible for the rows tightened by 1e-6);
  - the reduced method's answer no better than the QP's (its ratio rows
    only restrict) to the refinement's tolerance.

Problems: 3-6 stance legs (any of them unloading or loading beside), feet
around the hips within reach and past it, one slope normal or one per
foot up to 20 deg, mu 0.2-0.8, lateral pushes up to 1.1 mu of the weight,
moments, torque limits 4-18 N m, an f_n max or none, either friction
model and objective weights.

Negative controls, each must be rejected: a torque 1 % past its limit, a
certificate that failed, a NaN, a stance foot outside its cone, a pyramid
answer's "ok" turned "infeasible", a pyramid answer 0.1 % off its optimum;
and the fixed 4-facet pyramid's verdicts judged against the cone (some
disagree).

usage: test_solver_properties.py HEXFORCE_SOLVE ROBOT.yaml [--examples N]
"""
import argparse
import json
import math
import os
import random
import subprocess
import sys

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import seed as seed_of
from hypothesis import strategies as st

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, os.pardir, "reference"))
import check_cone  # noqa: E402  (Clarabel on the exact cone)

A, B = 0.25, 0.61   # the paper robot's half-width and length (config/paper-hexapod*.yaml)
HIPS = [(0.0, A), (B / 2, -A), (-B / 2, -A), (0.0, -A), (B / 2, A), (-B / 2, A)]
STATUSES = {"ok", "infeasible", "unreachable", "degenerate", "invalid"}
RESIDUAL_TOL = 1e-9   # control/fdist_types.h FD_RESIDUAL_TOL
TORQUE_SLACK = 1e-9   # relative, as control/fdist.c's unloading check
CONE_SLACK = 1e-9


def unit(v):
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v)
    return v / n if n > 0 else np.array([0.0, 0.0, 1.0])


@st.composite
def problems(draw):
    """A problem as hexforce-solve's JSON (without "method")."""
    height = draw(st.floats(0.30, 0.40))
    far = draw(st.integers(0, 9)) == 0   # now and then a foot past its reach
    feet = []
    for x, y in HIPS:
        ang = math.atan2(y, x) + draw(st.floats(-0.35, 0.35))
        reach = draw(st.floats(0.05, 0.6 if far else 0.17))
        feet.append([x + reach * math.cos(ang), y + reach * math.sin(ang), -height + draw(st.floats(-0.02, 0.02))])
    stance = draw(st.lists(st.booleans(), min_size=6, max_size=6))
    extra = draw(st.sampled_from(["none", "unloading", "loading"]))
    mode = ["stance" if s else ("swing" if extra == "none" or draw(st.booleans()) else extra) for s in stance]
    mu = draw(st.floats(0.2, 0.8))
    weight = draw(st.floats(100.0, 300.0))
    push = draw(st.floats(0.0, 1.1)) * mu * weight
    heading = draw(st.floats(-math.pi, math.pi))
    moments = [draw(st.floats(-8.0, 8.0)) for _ in range(3)]
    p = {"feet": feet, "mode": mode, "mu": mu,
         "load": [push * math.cos(heading), push * math.sin(heading), -weight] + moments,
         "friction": draw(st.sampled_from(["cone", "cone", "pyramid"])),
         "weights": draw(st.sampled_from(["identity", "torque"]))}
    if draw(st.booleans()):
        p["tau_max"] = [draw(st.floats(4.0, 18.0)) for _ in range(3)]
    if draw(st.integers(0, 3)) == 0:
        p["fz_max"] = draw(st.floats(40.0, 200.0))
    tilt = draw(st.floats(0.0, math.radians(20)))
    if tilt > 0:
        per_foot = draw(st.booleans())
        normals = []
        for _ in range(6):
            h = draw(st.floats(-math.pi, math.pi)) if per_foot or not normals else None
            normals.append([math.sin(tilt) * math.cos(h), math.sin(tilt) * math.sin(h), math.cos(tilt)]
                           if h is not None else normals[0])
        p["normals"] = normals
    if "unloading" in mode:
        share = weight / 6.0
        p["latched"] = [[draw(st.floats(-0.2, 0.2)) * share, draw(st.floats(-0.2, 0.2)) * share,
                         draw(st.floats(0.0, 1.0)) * share] for _ in range(6)]
        p["delta"] = draw(st.floats(0.0, 1.0))
    if "loading" in mode:
        p["loading"] = draw(st.floats(0.0, 1.0))
    return p


def solve(binary, robot, lines, *flags):
    proc = subprocess.run([binary, "--robot", robot, *flags], input="".join(json.dumps(l) + "\n" for l in lines),
                          capture_output=True, text=True, timeout=60)
    if proc.returncode != 0:
        raise AssertionError(f"hexforce-solve exited {proc.returncode}: {proc.stderr}")
    return [json.loads(l) for l in proc.stdout.splitlines()]


def all_finite(v):
    if isinstance(v, dict):
        return all(all_finite(x) for x in v.values())
    if isinstance(v, list):
        return all(all_finite(x) for x in v)
    return not isinstance(v, float) or math.isfinite(v)


def tau_max_of(problem):
    return problem.get("tau_max", [18.0, 18.0, 18.0])   # the robot file's


def answer_faults(problem, r):
    """What is wrong with one result (a list of words; empty: nothing)."""
    faults = []
    if not all_finite(r):
        faults.append("a NaN or Inf in the result")
    if r["status"] not in STATUSES:
        faults.append(f"unknown status {r['status']}")
    if r["status"] != "ok":
        return faults
    c = r["certificate"]
    if not (c["checked"] and c["ok"]):
        faults.append(f"ok without a certificate that holds ({c})")
    for k in ("primal", "dual", "complementarity", "stationarity"):
        if not c[k] <= c["tolerance"][k]:
            faults.append(f"certificate {k} {c[k]:.3g} above {c['tolerance'][k]:.3g}")
    f = np.asarray(r["forces"], dtype=float)
    loaded = [m != "swing" for m in problem["mode"]]
    feet = np.asarray(problem["feet"], dtype=float)
    wrench = np.zeros(6)
    for j in range(6):
        if loaded[j]:
            wrench[:3] += f[j]
            wrench[3:] += np.cross(feet[j], f[j])
    w_scale = max(abs(x) for x in problem["load"])
    if np.max(np.abs(wrench + np.asarray(problem["load"]))) > RESIDUAL_TOL * (1 + w_scale):
        faults.append("equilibrium missed")
    tmax = tau_max_of(problem)
    for j in range(6):
        for i in range(3):
            if abs(r["torques"][j][i]) > tmax[i] * (1 + TORQUE_SLACK):
                faults.append(f"leg {j + 1} joint {i}: |tau| {abs(r['torques'][j][i]):.6g} > {tmax[i]:.6g}")
        if not loaded[j] and np.any(f[j] != 0.0):
            faults.append(f"leg {j + 1} swings yet carries {f[j]}")
        if problem["mode"][j] == "stance" and r["method"] != "pinv":
            n = unit(problem.get("normals", [[0, 0, 0]] * 6)[j])
            fn = n @ f[j]
            if np.linalg.norm(f[j] - fn * n) > problem["mu"] * fn + CONE_SLACK * (1 + np.linalg.norm(f[j])):
                faults.append(f"leg {j + 1} outside its cone")
    return faults


MARGIN = 1e-5   # of the load: "strictly feasible" below (the QP's boundary verdicts were seen to 3.4e-8)


def strictly_feasible(d, mu):
    """Whether the problem has forces with room to spare: every stance foot
    pressing by MARGIN of the load and every row slack by MARGIN (relative),
    on the cone of mu. A problem feasible only on its boundary (the centre of
    gravity exactly on an edge of the support polygon: a foot must carry
    exactly 0) flips with a 1e-7 N m push; either verdict is right there."""
    n = d["n"]
    eps = MARGIN * (1.0 + max(abs(b) for b in d["b_eq"]))
    ain = [list(row) for row in d["A_in"]]
    bin_ = [b - MARGIN * (1.0 + abs(b)) for b in d["b_in"]]
    for a, nv in enumerate(d["normals"]):
        row = [0.0] * n
        row[3 * a:3 * a + 3] = list(-unit(nv))
        ain.append(row)
        bin_.append(-eps)
    status, _ = check_cone.solve_cone(dict(d, A_in=ain, b_in=bin_), mu)
    return status == "Solved"


def agreement_fault(r):
    """check_cone's judgement of a QP answer on the cone (None: agrees);
    an "infeasible" of a problem with no strictly feasible forces agrees."""
    d = dict(r["qp"], status=r["status"])
    why, _ = check_cone.judge(d, 0.01)
    if why and r["status"] == "infeasible" and not strictly_feasible(d, d["mu"] * (1 - check_cone.INFEASIBLE_MARGIN)):
        return None
    if why and r["status"] == "ok" and "Clarabel says" in why and not strictly_feasible(d, d["mu"]):
        return None   # a boundary problem Clarabel is unsure of (NumericalError, AlmostSolved): no judge there
    return why


JUDGED = {"on the cone": 0, "on the pyramid's rows": 0}   # QP verdicts an independent solver judged


def check_problem(args, problem):
    lines = [dict(problem, method="qp"), dict(problem, method="auto"), dict(problem, method="reduced")]
    out = solve(args.solve, args.robot, lines, "--qp", "--compare-qp")
    assert len(out) == 3, f"{len(out)} results for 3 lines"
    for line, r in zip(lines, out):
        faults = answer_faults(line, r)
        assert not faults, f"method {line['method']}: {faults}: {r['reason']}"
    qp = out[0]
    no_loading = "loading" not in problem["mode"]
    if problem["friction"] == "cone" and no_loading and "qp" in qp and qp["status"] in ("ok", "infeasible"):
        why = agreement_fault(qp)
        JUDGED["on the cone"] += 1
        assert why is None, f"the QP's verdict against Clarabel's: {why}"
    if problem["friction"] == "pyramid" and no_loading and "qp" in qp and qp["status"] in ("ok", "infeasible"):
        why, _ = check_cone.judge_rows(dict(qp["qp"], status=qp["status"]))
        JUDGED["on the pyramid's rows"] += 1
        assert why is None, f"the QP's verdict on the pyramid against Clarabel's QP on the same rows: {why}"
    red = out[2]
    if red["status"] == "ok" and "qp_objective_gap" in red["certificate"] and problem["friction"] == "cone":
        gap = red["certificate"]["qp_objective_gap"]
        assert gap >= -1e-3 * (1 + abs(red["objective"])), f"the reduced answer beats the QP's by {-gap}"


def negative_controls(args):
    """Each check above must reject a known defect."""
    rejected = []
    tripod = {"feet": [[x + 0.1 * math.cos(math.atan2(y, x)), y + 0.1 * math.sin(math.atan2(y, x)), -0.35]
                       for x, y in HIPS], "mode": ["stance"] * 3 + ["swing"] * 3, "mu": 0.5,
              "load": [-5, 10, -250, 3, 1, 2], "method": "qp"}
    good = solve(args.solve, args.robot, [tripod], "--qp")[0]
    assert good["status"] == "ok" and not answer_faults(tripod, good), "the control's own answer is sound"
    bad = json.loads(json.dumps(good))
    j, i = max(((j, i) for j in range(3) for i in range(3)), key=lambda ji: abs(good["torques"][ji[0]][ji[1]]))
    bad["torques"][j][i] = math.copysign(18.0 * 1.01, good["torques"][j][i])
    rejected.append(("a torque 1 % past its limit", bool(answer_faults(tripod, bad))))
    bad = json.loads(json.dumps(good))
    bad["certificate"]["ok"] = False
    rejected.append(("a certificate that failed", bool(answer_faults(tripod, bad))))
    bad = json.loads(json.dumps(good))
    bad["joints"][4][1] = float("nan")
    rejected.append(("a NaN", bool(answer_faults(tripod, bad))))
    bad = json.loads(json.dumps(good))
    bad["forces"][0][0] += 0.6 * bad["forces"][0][2]   # tangential past mu 0.5 ...
    bad["forces"][1][0] -= 0.6 * bad["forces"][0][2]   # ... equilibrium kept in F_x
    rejected.append(("a foot outside its cone", bool(answer_faults(tripod, bad))))
    # a pyramid answer's verdict turned, and its forces 0.1 % off the optimum,
    # judged on its own rows
    p = dict(tripod, friction="pyramid", pyramid=4, load=[-5, 10, -200, 3, 1, 2])
    r = solve(args.solve, args.robot, [p], "--qp")[0]
    assert r["status"] == "ok" and check_cone.judge_rows(dict(r["qp"], status="ok"))[0] is None, \
        "the pyramid control's own answer agrees"
    rejected.append(("a pyramid ok said infeasible", check_cone.judge_rows(dict(r["qp"], status="infeasible"))[0]
                     is not None))
    off = [1.001 * v for v in r["qp"]["x"]]
    rejected.append(("a pyramid ok 0.1 % off its optimum", check_cone.judge_rows(dict(r["qp"], status="ok", x=off))[0]
                     is not None))
    # the fixed pyramid's verdicts near the friction limit, judged on the cone
    disagree = 0
    for k in range(12):
        push = (0.72 + 0.02 * k) * 0.5 * 250.0
        p = dict(tripod, friction="pyramid", pyramid=4, load=[push, 0.0, -250.0, 0, 0, 0])
        r = solve(args.solve, args.robot, [p], "--qp")[0]
        if "qp" in r and r["status"] in ("ok", "infeasible") and agreement_fault(r) is not None:
            disagree += 1
    rejected.append(("the 4-facet pyramid's verdicts against the cone", disagree > 0))
    ok = True
    for what, was in rejected:
        print(f"{'ok  ' if was else 'FAIL'} negative control: {what} {'rejected' if was else 'NOT rejected'}")
        ok &= was
    return ok


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("solve")
    ap.add_argument("robot")
    ap.add_argument("--examples", type=int, default=150)
    args = ap.parse_args()

    seed = int(os.environ.get("HEXFORCE_TEST_SEED") or random.SystemRandom().randrange(1 << 31))
    print(f"test_solver_properties: seed {seed} (again: HEXFORCE_TEST_SEED={seed})")

    @seed_of(seed)
    @settings(max_examples=args.examples, deadline=None, database=None, print_blob=True,
              suppress_health_check=[HealthCheck.too_slow])
    @given(problems())
    def every_answer(problem):
        try:
            check_problem(args, problem)
        except AssertionError as e:
            raise AssertionError(f"{e}\n  problem: {json.dumps(problem)}") from None

    ok = negative_controls(args)
    try:
        every_answer()
        print(f"ok   {args.examples} drawn problems x 3 methods: every property holds")
        for where, count in JUDGED.items():   # a judge that never ran judged nothing
            print(f"{'ok  ' if count else 'FAIL'} {count} of the QP's verdicts judged by Clarabel {where}")
            ok &= count > 0
    except Exception as e:   # Hypothesis has printed the falsifying example
        print(f"FAIL a drawn problem breaks a property: {e}")
        ok = False
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
