/* reduced.c: the paper's one-variable force distribution (see reduced.h). */
#include "control/reduced.h"

#include <math.h>
#include <string.h>

/* "W ~ 0": the three legs carry nothing (delta ~ 1 in double support). */
#define ZERO_WRENCH_REL 1e-9
/* A pivot smaller than this (relative to the largest entry) means rank < 8. */
#define PIVOT_REL 1e-10
/* Bounds crossing by less than this (relative) count as touching. */
#define BOUND_REL 1e-9

/* Equilibrium and ratio rows: A_bar of eq. 12 with W_bar on the right. */
static void build_equalities(const red_problem *pr, double k, double a[9][9], double b[9])
{
  memset(a, 0, sizeof(double) * 81);
  for (int j = 0; j < 3; j++) {
    const double *p = pr->feet[j];
    const int c = 3 * j;
    a[0][c] = 1.0; a[1][c + 1] = 1.0; a[2][c + 2] = 1.0;
    /* p x f: (py fz - pz fy, pz fx - px fz, px fy - py fx) */
    a[3][c + 1] = -p[2]; a[3][c + 2] = p[1];
    a[4][c] = p[2];      a[4][c + 2] = -p[0];
    a[5][c] = -p[1];     a[5][c + 1] = p[0];
    a[6 + j][c] = 1.0;   a[6 + j][c + 2] = -k;
  }
  for (int i = 0; i < 6; i++)
    b[i] = pr->w[i];
  b[6] = b[7] = b[8] = 0.0;
}

/* Inequality rows "row . G <= ub" with what each one is; returns count. */
static int build_inequalities(const red_problem *pr, double mu_star, double rows[27][9],
                              double ub[27], fd_constraint_ref ref[27])
{
  int m = 0;
  memset(rows, 0, sizeof(double) * 27 * 9);
  for (int j = 0; j < 3; j++) {
    const int c = 3 * j;
    for (int i = 0; i < 3; i++) {
      /* tau_i = -J[:, i] . f, |tau_i| <= tau_max */
      for (int s = 0; s < 2; s++) {
        const double sign = s == 0 ? -1.0 : 1.0;
        for (int r = 0; r < 3; r++)
          rows[m][c + r] = sign * pr->jac[j][r][i];
        ub[m] = pr->tau_max[j][i];
        ref[m] = (fd_constraint_ref){FD_C_TORQUE, pr->leg_id[j], i};
        m++;
      }
    }
    /* |f_y| <= mu* f_z, both sides (f_z >= 0 follows since mu* > 0) */
    rows[m][c + 1] = 1.0;  rows[m][c + 2] = -mu_star; ub[m] = 0.0;
    ref[m++] = (fd_constraint_ref){FD_C_FRICTION, pr->leg_id[j], -1};
    rows[m][c + 1] = -1.0; rows[m][c + 2] = -mu_star; ub[m] = 0.0;
    ref[m++] = (fd_constraint_ref){FD_C_FRICTION, pr->leg_id[j], -1};
    if (pr->fz_max > 0.0) {
      rows[m][c + 2] = 1.0; ub[m] = pr->fz_max;
      ref[m++] = (fd_constraint_ref){FD_C_FZ_MAX, pr->leg_id[j], -1};
    }
  }
  return m;
}

int RED_BuildConstraints(const red_problem *pr, double aeq[9][9], double beq[9],
                         double ain[27][9], double bin[27])
{
  if (!(pr->w[2] > 0.0))
    return -1;
  const double k = pr->w[0] / pr->w[2];
  if (!(fabs(k) < pr->mu))
    return -1;
  fd_constraint_ref ref[27];
  build_equalities(pr, k, aeq, beq);
  return build_inequalities(pr, sqrt(pr->mu * pr->mu - k * k), ain, bin, ref);
}

static fd_status fail(red_result *res, fd_status st, fd_reason reason, double value)
{
  res->status = st;
  res->reason = reason;
  res->value = value;
  memset(res->forces, 0, sizeof res->forces);
  return st;
}

fd_status RED_Solve(const red_problem *pr, red_result *res)
{
  memset(res, 0, sizeof *res);
  res->free_var = -1;
  res->bind[0].joint = res->bind[1].joint = -1;
  const double *w = pr->w;
  const double wmax = fmax(fmax(fabs(w[0]), fabs(w[1])), fmax(fabs(w[2]),
                      fmax(fmax(fabs(w[3]), fabs(w[4])), fabs(w[5]))));
  const double zero_tol = ZERO_WRENCH_REL * fmax(pr->w_scale, 1.0);

  /* Erratum to eq. 14: at delta = 1 the outgoing legs still carry the whole
   * load, W ~ 0 and k = W_x / W_z is undefined: the stance legs carry
   * nothing, which is the exact (and only) solution. */
  if (wmax <= zero_tol) {
    res->status = FD_OK;
    return FD_OK;
  }
  if (fabs(w[2]) <= zero_tol)
    return fail(res, FD_INFEASIBLE, FD_R_NO_NORMAL_LOAD, w[2]);
  if (w[2] < 0.0)
    return fail(res, FD_INFEASIBLE, FD_R_MUST_PULL, w[2]);

  const double k = w[0] / w[2];
  res->k = k;
  if (!(fabs(k) < pr->mu))
    return fail(res, FD_INVALID, FD_R_RATIO_EXCEEDS_MU, k);
  const double mu_star = sqrt(pr->mu * pr->mu - k * k);
  res->mu_star = mu_star;

  /* Eq. 12 without the redundant last ratio row: the sum of the ratio rows
   * is (F_x row) - k (F_z row). */
  double abar[9][9], wbar[9];
  build_equalities(pr, k, abar, wbar);
  double m[8][10];
  double amax = 0.0;
  for (int i = 0; i < 8; i++) {
    for (int c = 0; c < 9; c++) {
      m[i][c] = abar[i][c];
      amax = fmax(amax, fabs(m[i][c]));
    }
    m[i][9] = wbar[i];
  }
  /* Gauss-Jordan with full pivoting: columns permuted so that the free
   * variable is the one whose elimination would be least stable. */
  int perm[9] = {0, 1, 2, 3, 4, 5, 6, 7, 8};
  for (int s = 0; s < 8; s++) {
    int pr_row = s, pc = s;
    double best = 0.0;
    for (int i = s; i < 8; i++)
      for (int c = s; c < 9; c++)
        if (fabs(m[i][perm[c]]) > best) {
          best = fabs(m[i][perm[c]]);
          pr_row = i;
          pc = c;
        }
    if (best <= PIVOT_REL * amax)
      return fail(res, FD_DEGENERATE, FD_R_RANK, (double)s); /* rank of the 8 reduced rows */
    if (pr_row != s)
      for (int c = 0; c < 10; c++) {
        const double t = m[s][c]; m[s][c] = m[pr_row][c]; m[pr_row][c] = t;
      }
    const int tc = perm[s]; perm[s] = perm[pc]; perm[pc] = tc;
    const int col = perm[s];
    const double inv = 1.0 / m[s][col];
    for (int c = 0; c < 10; c++)
      m[s][c] *= inv;
    for (int i = 0; i < 8; i++) {
      if (i == s || m[i][col] == 0.0)
        continue;
      const double f = m[i][col];
      for (int c = 0; c < 10; c++)
        m[i][c] -= f * m[s][c];
    }
  }
  /* G = G0 + N x (eqs. 24-25) */
  const int fv = perm[8];
  double g0[9], nv[9];
  for (int s = 0; s < 8; s++) {
    g0[perm[s]] = m[s][9];
    nv[perm[s]] = -m[s][fv];
  }
  g0[fv] = 0.0;
  nv[fv] = 1.0;
  res->free_var = fv;

  /* a0 = 1/2 N^T Q N, a1 = p^T N + G0^T Q N (eq. 28, Q symmetric) */
  double a0 = 0.0, a1 = 0.0;
  for (int j = 0; j < 3; j++) {
    const int c = 3 * j;
    for (int r = 0; r < 3; r++) {
      double qn = 0.0;
      for (int s = 0; s < 3; s++)
        qn += pr->q[j][r][s] * nv[c + s];
      a0 += 0.5 * nv[c + r] * qn;
      a1 += g0[c + r] * qn;
    }
  }
  for (int i = 0; i < 9; i++)
    a1 += pr->p[i] * nv[i];

  /* Eq. 27: B N x <= C - B G0, row by row, into [b1, b2]. */
  double rows[27][9], ub[27];
  fd_constraint_ref ref[27];
  const int nrows = build_inequalities(pr, mu_star, rows, ub, ref);
  double b1 = -INFINITY, b2 = INFINITY;
  int lo_row = -1, hi_row = -1;
  for (int i = 0; i < nrows; i++) {
    double alpha = 0.0, beta = 0.0, mag = 0.0;
    for (int c = 0; c < 9; c++) {
      alpha += rows[i][c] * g0[c];
      beta += rows[i][c] * nv[c];
      mag += fabs(rows[i][c] * g0[c]);
    }
    const double room = ub[i] - alpha;
    if (fabs(beta) <= 1e-14 * (1.0 + mag)) {
      if (room < -BOUND_REL * (1.0 + fabs(ub[i]) + mag)) {
        res->bind[0] = ref[i];
        res->bind[1] = ref[i];
        return fail(res, FD_INFEASIBLE, FD_R_CONSTRAINTS, room);
      }
      continue;
    }
    const double bound = room / beta;
    if (beta > 0.0 && bound < b2) {
      b2 = bound;
      hi_row = i;
    } else if (beta < 0.0 && bound > b1) {
      b1 = bound;
      lo_row = i;
    }
  }
  res->b1 = b1;
  res->b2 = b2;
  if (b1 > b2) {
    if (b1 - b2 > BOUND_REL * (1.0 + fabs(b1) + fabs(b2))) {
      res->bind[0] = ref[lo_row];
      res->bind[1] = ref[hi_row];
      return fail(res, FD_INFEASIBLE, FD_R_CONSTRAINTS, b1 - b2);
    }
    b1 = b2 = 0.5 * (b1 + b2);
  }

  double x;
  if (a0 > 1e-15 * (1.0 + fabs(a1))) {
    x = -a1 / (2.0 * a0);
  } else {
    /* flat objective along N (singular Q): the end that a1 favours */
    x = a1 > 0.0 ? b1 : a1 < 0.0 ? b2 : 0.0;
  }
  if (x < b1) x = b1;
  if (x > b2) x = b2;
  if (!isfinite(x))
    return fail(res, FD_DEGENERATE, FD_R_OBJECTIVE, x);
  res->x = x;
  for (int j = 0; j < 3; j++)
    for (int r = 0; r < 3; r++)
      res->forces[j][r] = g0[3 * j + r] + nv[3 * j + r] * x;
  res->status = FD_OK;
  return FD_OK;
}
