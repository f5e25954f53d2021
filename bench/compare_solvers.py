#!/usr/bin/env python3
"""Compare our QP force-distribution solver against DAQP and OSQP.

Each input line (JSON Lines) is one problem
    minimize 0.5 x'Hx + f'x   s.t.  A_eq x = b_eq,  A_in x <= b_in
together with our solver's answer "x" (null = we reported infeasible) and
our solve time "ns".  Every problem is re-solved with DAQP (the reference:
an exact dual active-set method) and OSQP (ADMM, tight tolerances + polishing).

Timings are the solvers' INTERNAL timers (no Python overhead):
  DAQP: info["setup_time"] + info["solve_time"]                 (seconds)
  OSQP: info.setup_time + info.solve_time + info.polish_time    (seconds,
        equals info.run_time on a first solve)
Exit status: 0 if all good, 1 if any problem disagrees with DAQP
(|dx|_inf > tol, or infeasible/feasible verdicts differ).

Usage: compare_solvers.py FILE.jsonl [FILE2.jsonl ...] [--json OUT]
           [--repeat N] [--tol 1e-6] [--daqp-primal-tol 1e-9]
Needs: numpy, scipy, daqp (0.11.x), osqp (1.1.x).
"""
import argparse
import contextlib
import json
import math
import os
import sys
import warnings
from importlib import metadata

import numpy as np
import scipy.sparse as sp
import daqp
import osqp

DAQP_EQ = 5          # sense flag: ACTIVE(1) | IMMUTABLE(4) = equality row
DAQP_INEQ = 0        # sense flag: ordinary inequality row
DAQP_INF = 1e30      # DAQP's internal "infinity" (DAQP_INF in constants.h)
DAQP_OK = (1, 2)     # exitflags: 1 optimal, 2 soft-optimal; -1 infeasible, ...


def as_matrix(rows, n):
    """JSON list-of-rows -> float64 (k, n) array; handles [] / missing."""
    a = np.asarray(rows if rows is not None else [], dtype=np.float64)
    return a.reshape(-1, n)


def load_problem(d):
    n = int(d["n"])
    H = as_matrix(d["H"], n)
    H = 0.5 * (H + H.T)                        # enforce exact symmetry
    f = np.asarray(d["f"], dtype=np.float64)
    Aeq, Ain = as_matrix(d.get("A_eq"), n), as_matrix(d.get("A_in"), n)
    beq = np.asarray(d.get("b_eq") or [], dtype=np.float64)
    bin_ = np.asarray(d.get("b_in") or [], dtype=np.float64)
    assert H.shape == (n, n) and f.shape == (n,)
    assert len(beq) == len(Aeq) and len(bin_) == len(Ain)
    return H, f, Aeq, beq, Ain, bin_


def objective(H, f, x):
    return 0.5 * x @ H @ x + f @ x


def best_of(repeat, solve, *a):
    """Run a solver `repeat` times; keep the last answer and the MIN internal time
    (single cold calls are dominated by cache/allocator noise)."""
    runs = [solve(*a) for _ in range(max(1, repeat))]
    return (runs[-1][0], min(r[1] for r in runs)) + tuple(runs[-1][2:3]) + \
        tuple(min(r[k] for r in runs) for k in range(3, len(runs[-1])))


def solve_daqp(H, f, Aeq, beq, Ain, bin_, primal_tol):
    """General-constraint interface: blower <= A x <= bupper, sense per row."""
    A = np.ascontiguousarray(np.vstack([Aeq, Ain]))
    bu = np.concatenate([beq, bin_])
    bl = np.concatenate([beq, np.full(len(bin_), -DAQP_INF)])
    # sense MUST be C int (int32): an int64 array raises "Buffer dtype mismatch".
    sense = np.array([DAQP_EQ] * len(beq) + [DAQP_INEQ] * len(bin_), dtype=np.int32)
    x, _fval, flag, info = daqp.solve(H, f, A, bu, bl, sense, primal_tol=primal_tol)
    t_ns = (info["setup_time"] + info["solve_time"]) * 1e9   # seconds -> ns
    return (np.asarray(x) if flag in DAQP_OK else None), t_ns, int(flag), info["solve_time"] * 1e9


@contextlib.contextmanager
def c_stdout_silenced():
    """OSQP's C code printf()s "Polishing not needed ..." even with verbose=False
    (whenever no constraint is active); mute fd 1 so the tables stay clean."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        try:
            yield
        finally:
            os.dup2(saved, 1)
            os.close(saved)


def solve_osqp(H, f, Aeq, beq, Ain, bin_):
    """OSQP 1.x: l <= A x <= u, P given as upper triangle in CSC."""
    P = sp.triu(sp.csc_matrix(H), format="csc")
    A = sp.csc_matrix(np.vstack([Aeq, Ain]))
    l = np.concatenate([beq, np.full(len(bin_), -np.inf)])   # clipped to OSQP_INFTY
    u = np.concatenate([beq, bin_])
    s = osqp.OSQP()
    # 1.x names: 'polishing' (old 'polish' deprecated), default polishing is OFF
    # and verbose is ON, so both must be set explicitly.
    s.setup(P, f, A, l, u, eps_abs=1e-9, eps_rel=1e-9, polishing=True,
            polish_refine_iter=10, max_iter=1_000_000, verbose=False)
    with c_stdout_silenced():
        r = s.solve(raise_error=False)
    i = r.info
    t_ns = (i.setup_time + i.solve_time + i.polish_time) * 1e9   # seconds -> ns
    ok = i.status_val in (osqp.SolverStatus.OSQP_SOLVED,
                          osqp.SolverStatus.OSQP_SOLVED_INACCURATE)
    # status_polish: 1 ok, 0 not run, -1 failed, 2 not needed (no active set)
    status = f"{i.status}/polish={i.status_polish}"
    return (np.array(r.x) if ok else None), t_ns, status, \
        i.status_val == osqp.SolverStatus.OSQP_SOLVED


def pct(v, q):
    return float(np.percentile(v, q)) if len(v) else math.nan


def summarize(rows):
    """Per-set figures from the per-problem records."""
    ours = [r["ns"] for r in rows if r["x_ok"]]
    dq = [r["daqp_ns"] for r in rows if r["x_ok"]]
    oq = [r["osqp_ns"] for r in rows if r["x_ok"]]
    dxd = [r["dx_daqp"] for r in rows if r["x_ok"]]
    dxo = [r["dx_osqp"] for r in rows if r["x_ok"]]
    om = pct(ours, 50)
    med = lambda k: pct([r[k] for r in rows if r["x_ok"] and math.isfinite(r[k])], 50)  # noqa: E731
    return {
        "ours_solve_stage_median_ns": med("solve_ns"),
        "daqp_solve_only_median_ns": med("daqp_solve_ns"),
        "reduced_median_ns": med("reduced_ns"),
        "reduced_solve_stage_median_ns": med("reduced_solve_ns"),
        "count": len(rows),
        "compared": len(ours),
        "ours_infeasible": sum(not r["x_ok"] for r in rows),
        "ours_median_ns": om, "ours_p99_ns": pct(ours, 99),
        "daqp_median_ns": pct(dq, 50), "daqp_p99_ns": pct(dq, 99),
        "osqp_median_ns": pct(oq, 50), "osqp_p99_ns": pct(oq, 99),
        "ratio_daqp_over_ours": pct(dq, 50) / om if ours else math.nan,
        "ratio_osqp_over_ours": pct(oq, 50) / om if ours else math.nan,
        "max_dx_daqp": max(dxd, default=math.nan),
        "max_dx_osqp": max(dxo, default=math.nan),
        "max_dobj_daqp": max((r["dobj_daqp"] for r in rows if r["x_ok"]), default=math.nan),
        "max_dobj_osqp": max((r["dobj_osqp"] for r in rows if r["x_ok"]), default=math.nan),
        "n_dx_daqp_gt_tol": sum(r["dx_daqp"] > r["tol"] for r in rows if r["x_ok"]),
        "n_verdict_mismatch": sum(r["verdict_mismatch"] for r in rows),
        "daqp_not_optimal": sum(r["daqp_flag"] not in DAQP_OK for r in rows),
        "osqp_not_solved": sum(not r["osqp_solved"] for r in rows),
    }


def parse_args():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+", help="JSON Lines problem files")
    ap.add_argument("--json", metavar="OUT", help="write summary figures as JSON")
    ap.add_argument("--tol", type=float, default=1e-6, help="|dx|_inf limit vs DAQP [N]")
    ap.add_argument("--daqp-primal-tol", type=float, default=1e-9,
                    help="DAQP primal feasibility tol (its default 1e-6 lets inactive "
                         "rows be violated by up to 1e-6, too loose for a 1e-6 check)")
    ap.add_argument("--repeat", type=int, default=1,
                    help="solve each problem N times, report min internal time (default 1)")
    return ap.parse_args()


def compare_one(args, where, d, failures):
    """One problem solved by DAQP and OSQP, against ours: its row (and any
    disagreement appended to failures)."""
    H, f, Aeq, beq, Ain, bin_ = load_problem(d)
    xd, td, flag, td_solve = best_of(args.repeat, solve_daqp, H, f, Aeq, beq, Ain, bin_,
                                     args.daqp_primal_tol)
    xo, to, ostat, osolved = best_of(args.repeat, solve_osqp, H, f, Aeq, beq, Ain, bin_)
    x = None if d.get("x") is None else np.asarray(d["x"], dtype=np.float64)
    r = {"where": where, "x_ok": x is not None,
         "ns": float(d.get("ns", math.nan)), "daqp_ns": td, "osqp_ns": to,
         "solve_ns": float(d.get("solve_ns", math.nan)), "daqp_solve_ns": td_solve,
         "reduced_ns": float(d.get("reduced_ns", math.nan)),
         "reduced_solve_ns": float(d.get("reduced_solve_ns", math.nan)),
         "daqp_flag": flag, "osqp_status": ostat, "osqp_solved": osolved,
         "tol": args.tol,
         # we say infeasible but DAQP solved it, or vice versa
         "verdict_mismatch": (x is None) != (xd is None)}
    if x is not None:
        fo = objective(H, f, x)
        # a failed reference solve counts as an infinite deviation
        r["dx_daqp"] = float(np.max(np.abs(xd - x), initial=0.0)) if xd is not None else math.inf
        r["dx_osqp"] = float(np.max(np.abs(xo - x), initial=0.0)) if xo is not None else math.inf
        r["dobj_daqp"] = abs(objective(H, f, xd) - fo) if xd is not None else math.inf
        r["dobj_osqp"] = abs(objective(H, f, xo) - fo) if xo is not None else math.inf
        if r["dx_daqp"] > args.tol:
            failures.append(f"{where} set={d['set']}: |dx|_inf vs DAQP = "
                            f"{r['dx_daqp']:.3e} (DAQP exitflag {flag})")
    if r["verdict_mismatch"]:
        failures.append(f"{where} set={d['set']}: ours "
                        f"{'infeasible' if x is None else 'solved'}, "
                        f"DAQP exitflag {flag}")
    return r


def print_timing(summary, w):
    """The timing table (ns, solver-internal timers)."""
    print("Timing [ns]  (DAQP = setup+solve, OSQP = setup+solve+polish; "
          "ratios = solver median / our median)")
    hdr = (f"{'set':<{w}} {'count':>6} {'infeas':>6} {'our_med':>10} {'our_p99':>10} "
           f"{'daqp_med':>10} {'daqp_p99':>10} {'osqp_med':>10} {'osqp_p99':>10} "
           f"{'daqp/our':>9} {'osqp/our':>9}")
    print(hdr + "\n" + "-" * len(hdr))
    for s, m in summary.items():
        print(f"{s:<{w}} {m['count']:>6} {m['ours_infeasible']:>6} {m['ours_median_ns']:>10.0f} "
              f"{m['ours_p99_ns']:>10.0f} {m['daqp_median_ns']:>10.0f} {m['daqp_p99_ns']:>10.0f} "
              f"{m['osqp_median_ns']:>10.0f} {m['osqp_p99_ns']:>10.0f} "
              f"{m['ratio_daqp_over_ours']:>9.2f} {m['ratio_osqp_over_ours']:>9.2f}")


def print_like_with_like(summary, w):
    """Like with like (issue 16): our stages against DAQP's; returns the
    targets (what, ratio, bound)."""
    print("\nLike with like [ns, medians]: our solve stage (stage_ns: the solver proper) and our whole "
          "path (IK to torques)\nagainst DAQP's setup + solve and its solve alone, on the same problems. "
          "DAQP is cold in every row\n(its Python API has no hot start): the warm rows set our warm "
          "solve against its cold one, and are no target.")
    hdr = (f"{'set':<{w}} {'method':>8} {'our_solve':>10} {'our_whole':>10} {'daqp_s+s':>10} "
           f"{'daqp_solve':>10} {'s+s/solve':>10} {'solve/whole':>11}")
    print(hdr + "\n" + "-" * len(hdr))
    targets = []
    for s, m in summary.items():
        rows_for = [("qp", m["ours_solve_stage_median_ns"], m["ours_median_ns"])]
        if math.isfinite(m["reduced_median_ns"]):
            rows_for.insert(0, ("reduced", m["reduced_solve_stage_median_ns"], m["reduced_median_ns"]))
        for method, solve, whole in rows_for:
            r1 = m["daqp_median_ns"] / solve if solve else math.nan
            r2 = m["daqp_solve_only_median_ns"] / whole if whole else math.nan
            print(f"{s:<{w}} {method:>8} {solve:>10.0f} {whole:>10.0f} {m['daqp_median_ns']:>10.0f} "
                  f"{m['daqp_solve_only_median_ns']:>10.0f} {r1:>10.2f} {r2:>11.2f}")
            if method == "reduced":
                targets.append((f"{s}: reduced solve stage >= 10 x faster than DAQP setup + solve", r1, 10))
                targets.append((f"{s}: reduced whole path >= 3 x faster than DAQP's solve alone", r2, 3))
        if s.startswith("exact-six") and s.endswith("-cold"):
            targets.append((f"{s}: exact QP whole path >= 1.5 x faster than DAQP setup + solve (cold)",
                            m["ratio_daqp_over_ours"], 1.5))
    print("\nTargets (issue 16), ratios of medians of this run:")
    for what, ratio, bound in targets:
        print(f"  {'met   ' if ratio >= bound else 'MISSED'} {what}: {ratio:.2f} x")
    return targets


def print_accuracy(summary, w, tol):
    """The accuracy table."""
    print(f"\nAccuracy  (|dx| = max inf-norm of x_solver - x_ours; |dobj| = max objective "
          f"difference; >tol = #problems with |dx| vs DAQP > {tol:g})")
    hdr = (f"{'set':<{w}} {'dx_daqp':>10} {'dx_osqp':>10} {'dobj_daqp':>10} {'dobj_osqp':>10} "
           f"{'>tol':>5} {'verdict!=':>9} {'daqp_fail':>9} {'osqp_fail':>9}")
    print(hdr + "\n" + "-" * len(hdr))
    for s, m in summary.items():
        print(f"{s:<{w}} {m['max_dx_daqp']:>10.2e} {m['max_dx_osqp']:>10.2e} "
              f"{m['max_dobj_daqp']:>10.2e} {m['max_dobj_osqp']:>10.2e} "
              f"{m['n_dx_daqp_gt_tol']:>5} {m['n_verdict_mismatch']:>9} "
              f"{m['daqp_not_optimal']:>9} {m['osqp_not_solved']:>9}")


def write_json(path, tol, summary, failures, targets):
    with open(path, "w") as fh:
        # NaN/inf are not valid JSON: write them as null
        clean = {s: {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                     for k, v in m.items()} for s, m in summary.items()}
        json.dump({"tol": tol, "sets": clean, "n_failures": len(failures),
                   "targets": [{"what": t, "ratio": r, "bound": b, "met": r >= b} for t, r, b in targets],
                   "failures_first5": failures[:5],
                   "versions": {p: metadata.version(p) for p in ("daqp", "osqp", "numpy")}},
                  fh, indent=2)


def main():
    args = parse_args()
    warnings.simplefilter("ignore", PendingDeprecationWarning)   # osqp raise_error notice
    by_set, failures = {}, []
    for path in args.files:
        with open(path) as fh:
            for lineno, line in enumerate(fh, 1):
                if line.strip():
                    d = json.loads(line)
                    by_set.setdefault(d["set"], []).append(compare_one(args, f"{path}:{lineno}", d, failures))
    summary = {s: summarize(rows) for s, rows in by_set.items()}
    w = max([len("set")] + [len(s) for s in summary])
    print_timing(summary, w)
    targets = print_like_with_like(summary, w)
    print_accuracy(summary, w, args.tol)
    if args.json:
        write_json(args.json, args.tol, summary, failures, targets)
    if failures:
        print(f"\nFAIL: {len(failures)} problem(s) disagree with DAQP; first 5:")
        for msg in failures[:5]:
            print("  " + msg)
        return 1
    print("\nOK: all problems agree with DAQP within tolerance")
    return 0


if __name__ == "__main__":
    sys.exit(main())
