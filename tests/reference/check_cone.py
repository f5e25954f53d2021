#!/usr/bin/env python3
"""Our QP's friction against the exact cone, judged by Clarabel (an
interior-point conic solver, PyPI), on the problems tests/reference/
cone_problems.c wrote.

Each problem is solved again by Clarabel as the second-order cone program
    minimise 1/2 x'Hx + f'x   s.t.  A_eq x = b_eq,  A_in x <= b_in,
                                    |f_a - (n_a . f_a) n_a| <= mu n_a . f_a
(A_in: our rows other than friction; one cone per stance foot). The rule
our QP must meet (docs/design.md section 3.3), each breach a disagreement:
  - every "infeasible" of ours is infeasible for the cone of mu (1 - 1 %);
  - every "ok" of ours is inside the true cone, meets the rows and
    equilibrium, and its objective is within 1 % of the cone's optimum.

With --rows, each problem is judged on its own rows instead (friction as
the rows it was given, A_fr x <= b_fr: the fixed pyramid's facets), by
Clarabel's QP on the same rows: every "infeasible" of ours infeasible for
the rows tightened by 1e-6 (1 + |b|), every "ok" meeting the rows and
within 1e-6 (1 + |optimum|) of the rows' optimum.

Usage: check_cone.py FILE.jsonl [--rows] [--expect-disagreements] [--tol-objective T]
Exit 0 when the verdict is as expected (none, or with
--expect-disagreements at least one: the negative control), else 1.
"""
import argparse
import json
import sys

import clarabel
import numpy as np
import scipy.sparse as sp

INFEASIBLE_MARGIN = 0.01   # "to within 1 %": our infeasible must be the cone of 0.99 mu's
CONE_TOL = 1e-9            # inside the cone, N (relative to 1 + |f|)
ROW_TOL = 1e-7             # equilibrium and rows, N / N m (relative to 1 + |b|)
INFEASIBLE = ("PrimalInfeasible",)   # Clarabel's only word that confirms our "infeasible"
# --rows: the problem on its own rows (no cone), where both solve one QP
ROWS_MARGIN = 1e-6         # our infeasible: the rows tightened by this x (1 + |b|) infeasible too
ROWS_OBJECTIVE_TOL = 1e-6  # our ok: objective within this x (1 + |optimum|) of Clarabel's


def as_matrix(rows, n):
    return np.asarray(rows if rows else [], dtype=np.float64).reshape(-1, n)


def tangent_basis(nv):
    """Two unit vectors spanning the plane normal to nv."""
    a = np.array([1.0, 0.0, 0.0]) if abs(nv[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(nv, a)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(nv, t1)


def solve_cone(d, mu):
    """Clarabel on the problem with friction coefficient mu: (status, x)."""
    n = d["n"]
    H = as_matrix(d["H"], n)
    H = 0.5 * (H + H.T)
    f = np.asarray(d["f"], dtype=np.float64)
    aeq, ain = as_matrix(d["A_eq"], n), as_matrix(d["A_in"], n)
    beq, bin_ = np.asarray(d["b_eq"], dtype=np.float64), np.asarray(d["b_in"], dtype=np.float64)
    blocks, rhs = [aeq, ain], [beq, bin_]
    cones = [clarabel.ZeroConeT(len(beq)), clarabel.NonnegativeConeT(len(bin_))]
    for a, nv in enumerate(d["normals"]):
        nv = np.asarray(nv, dtype=np.float64)
        nv = nv / np.linalg.norm(nv) if np.linalg.norm(nv) > 0 else np.array([0.0, 0.0, 1.0])
        t1, t2 = tangent_basis(nv)
        g = np.zeros((3, n))
        g[0, 3 * a:3 * a + 3] = -mu * nv       # s = -G x: (mu n.f, t1.f, t2.f) in the SOC
        g[1, 3 * a:3 * a + 3] = -t1
        g[2, 3 * a:3 * a + 3] = -t2
        blocks.append(g)
        rhs.append(np.zeros(3))
        cones.append(clarabel.SecondOrderConeT(3))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(sp.csc_matrix(np.triu(H)), f, sp.csc_matrix(np.vstack(blocks)),
                                    np.concatenate(rhs), cones, settings)
    sol = solver.solve()
    return str(sol.status), np.asarray(sol.x)


def solve_rows(d, tighten=0.0):
    """Clarabel on the problem's own rows, friction as the rows we were
    given (A_fr x <= b_fr: the pyramid's facets), every inequality row
    tightened by tighten x (1 + |b|): (status, x)."""
    n = d["n"]
    H = as_matrix(d["H"], n)
    H = 0.5 * (H + H.T)
    aeq = as_matrix(d["A_eq"], n)
    ain = np.vstack([as_matrix(d["A_in"], n), as_matrix(d["A_fr"], n)])
    bin_ = np.concatenate([np.asarray(d["b_in"], dtype=np.float64), np.asarray(d["b_fr"], dtype=np.float64)])
    bin_ = bin_ - tighten * (1.0 + np.abs(bin_))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(sp.csc_matrix(np.triu(H)), np.asarray(d["f"], dtype=np.float64),
                                    sp.csc_matrix(np.vstack([aeq, ain])),
                                    np.concatenate([np.asarray(d["b_eq"], dtype=np.float64), bin_]),
                                    [clarabel.ZeroConeT(len(aeq)), clarabel.NonnegativeConeT(len(bin_))], settings)
    sol = solver.solve()
    return str(sol.status), np.asarray(sol.x)


def rows_excess(d, x):
    """The largest excess of x over the rows (friction's included) and
    equilibrium, relative to 1 + |b| (<= 0: it meets them), as (name, excess)."""
    n = d["n"]
    worst = ("none", -np.inf)
    for key_a, key_b, name in (("A_in", "b_in", "a row"), ("A_fr", "b_fr", "a friction row")):
        a, b = as_matrix(d[key_a], n), np.asarray(d[key_b], dtype=np.float64)
        if len(b):
            e = (a @ x - b) / (1.0 + np.abs(b)) - ROW_TOL
            worst = max(worst, (name, float(e.max())), key=lambda t: t[1])
    aeq, beq = as_matrix(d["A_eq"], n), np.asarray(d["b_eq"], dtype=np.float64)
    e = np.abs(aeq @ x - beq) / (1.0 + np.abs(beq)) - ROW_TOL
    return max(worst, ("equilibrium", float(e.max())), key=lambda t: t[1])


def judge_rows(d, tol_objective=ROWS_OBJECTIVE_TOL):
    """Our verdict on the problem as it was given (the friction rows its
    own: the fixed pyramid's), against Clarabel's QP on the same rows:
    None if they agree, else the disagreement in words; and the
    objective gap (ours - Clarabel's) / (1 + |Clarabel's|) where both solved.
      - our "infeasible": the rows tightened by ROWS_MARGIN have no
        solution either (a problem feasible only on its boundary may go
        either way);
      - our "ok": it meets every row and equilibrium, and its objective is
        Clarabel's optimum's to tol_objective."""
    if d["status"] != "ok":
        st, _ = solve_rows(d, ROWS_MARGIN)
        if st == "Solved":
            return f"we say infeasible; the rows tightened by {ROWS_MARGIN:g} are not", None
        if st not in INFEASIBLE:
            return f"we say infeasible; Clarabel on the tightened rows is undecided ({st})", None
        return None, None
    x = np.asarray(d["x"], dtype=np.float64)
    name, excess = rows_excess(d, x)
    if excess > 0:
        return f"our ok leaves {name} by {excess:.3g}", None
    st, xr = solve_rows(d)
    if st != "Solved":
        return f"our ok meets the rows, yet Clarabel says {st} (not Solved)", None
    ref, ours = objective(d, xr), objective(d, x)
    gap = (ours - ref) / (1.0 + abs(ref))
    if gap > tol_objective:
        return f"our objective {ours:.9g} is {gap:.3g} above the rows' optimum {ref:.9g}", gap
    return None, gap


def objective(d, x):
    n = d["n"]
    H = as_matrix(d["H"], n)
    return 0.5 * x @ H @ x + np.asarray(d["f"]) @ x


def ours_in_cone(d, x):
    """The largest excess of our answer over the true cone, the rows and
    equilibrium (<= 0: inside), as (name, excess)."""
    n = d["n"]
    worst = ("none", -np.inf)
    for a, nv in enumerate(d["normals"]):
        nv = np.asarray(nv, dtype=np.float64)
        nv = nv / np.linalg.norm(nv) if np.linalg.norm(nv) > 0 else np.array([0.0, 0.0, 1.0])
        fa = x[3 * a:3 * a + 3]
        fn = nv @ fa
        excess = np.linalg.norm(fa - fn * nv) - d["mu"] * fn - CONE_TOL * (1 + np.linalg.norm(fa))
        worst = max(worst, (f"cone of foot {a}", excess), key=lambda w: w[1])
    aeq, ain = as_matrix(d["A_eq"], n), as_matrix(d["A_in"], n)
    beq, bin_ = np.asarray(d["b_eq"]), np.asarray(d["b_in"])
    if len(beq):
        e = np.max(np.abs(aeq @ x - beq) - ROW_TOL * (1 + np.abs(beq)))
        worst = max(worst, ("equilibrium", e), key=lambda w: w[1])
    if len(bin_):
        e = np.max(ain @ x - bin_ - ROW_TOL * (1 + np.abs(bin_)))
        worst = max(worst, ("a torque or normal-force row", e), key=lambda w: w[1])
    return worst


def judge(d, tol_objective):
    """None if the problem agrees, else the disagreement in words; and
    the objective gap (ours - cone's) / |cone's| where both solved."""
    ours_ok = d["status"] == "ok"
    if not ours_ok:
        st, _ = solve_cone(d, d["mu"] * (1 - INFEASIBLE_MARGIN))
        if st == "Solved":
            return "we say infeasible; the cone of 0.99 mu is not", None
        if st not in INFEASIBLE:
            return f"we say infeasible; Clarabel on the cone of 0.99 mu is undecided ({st})", None
        return None, "band" if solve_cone(d, d["mu"])[0] == "Solved" else None
    x = np.asarray(d["x"], dtype=np.float64)
    name, excess = ours_in_cone(d, x)
    if excess > 0:
        return f"our ok leaves {name} by {excess:.3g}", None
    st, xr = solve_cone(d, d["mu"])
    if st != "Solved":
        return f"our ok is inside the cone, yet Clarabel says {st} (not Solved)", None
    ref, ours = objective(d, xr), objective(d, x)
    gap = (ours - ref) / max(abs(ref), 1e-9)
    if gap > tol_objective:
        return f"our objective {ours:.6g} is {100 * gap:.2f} % above the cone's optimum {ref:.6g}", gap
    return None, gap


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("file")
    ap.add_argument("--expect-disagreements", action="store_true",
                    help="the negative control: exit 0 only if some problem disagrees")
    ap.add_argument("--tol-objective", type=float, default=None,
                    help="the objective's tolerance (default 0.01 on the cone, 1e-6 with --rows)")
    ap.add_argument("--rows", action="store_true",
                    help="judge each problem on its own rows, friction as the rows it was given "
                         "(the fixed pyramid's facets), not on the cone")
    args = ap.parse_args()
    tol = args.tol_objective if args.tol_objective is not None else ROWS_OBJECTIVE_TOL if args.rows else 0.01
    total = ok = infeasible = band = 0
    disagreements = []
    gaps = []
    with open(args.file) as fh:
        for line in fh:
            d = json.loads(line)
            total += 1
            ok += d["status"] == "ok"
            infeasible += d["status"] == "infeasible"
            why, gap = judge_rows(d, tol) if args.rows else judge(d, tol)
            if gap == "band":
                band += 1
            elif gap is not None:
                gaps.append(gap)
            if why:
                disagreements.append((total, why))
    gaps = np.asarray(gaps) if gaps else np.zeros(1)
    judge_name = "their own rows (Clarabel's QP)" if args.rows else "the exact cone"
    print(f"check_cone: {args.file}: {total} problems, {ok} ok, {infeasible} infeasible; "
          f"{len(disagreements)} disagreements with {judge_name} (Clarabel {clarabel.__version__})")
    if not args.rows:
        print(f"check_cone: {band} of our infeasible are feasible for the cone of mu itself "
              f"(inside the 1 % band the rule allows)")
    unit, scale = ("", 1.0) if args.rows else (" %", 100.0)
    print(f"check_cone: objective above the optimum: median {scale * np.median(gaps):.4g}{unit}, "
          f"p99 {scale * np.percentile(gaps, 99):.4g}{unit}, max {scale * gaps.max():.4g}{unit}")
    for line_no, why in disagreements[:10]:
        print(f"  line {line_no}: {why}")
    if args.expect_disagreements:
        good = len(disagreements) > 0
        print("check_cone: negative control " + ("rejected, as it must be" if good else "NOT rejected"))
    else:
        good = not disagreements and total >= 1
    return 0 if good else 1


if __name__ == "__main__":
    sys.exit(main())
