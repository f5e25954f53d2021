/* reduced.c: the paper's one-variable force distribution (see reduced.h). */
#include "control/reduced.h"

#include <math.h>
#include <string.h>

/* max of two values that are never NaN here (libm fmax is an out-of-line
 * call because of its NaN rules; this runs in the cycle) */
static inline double max2(double a, double b) { return a > b ? a : b; }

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

/* The interval [lo, hi] for x, narrowed row by row; a row whose beta is 0
 * and that does not hold for any x sets `violated`. */
typedef struct {
  double lo, hi;
  fd_constraint_ref lo_ref, hi_ref;
  int violated;
  fd_constraint_ref violated_ref;
} interval;

static inline void bound_row(interval *iv, double alpha, double beta, double ub, double mag,
                             fd_constraint_class cls, int leg, int joint)
{
  const double room = ub - alpha;
  if (fabs(beta) <= 1e-14 * (1.0 + mag)) {
    if (room < -BOUND_REL * (1.0 + fabs(ub) + mag) && !iv->violated) {
      iv->violated = 1;
      iv->violated_ref = (fd_constraint_ref){cls, leg, joint};
    }
    return;
  }
  const double bound = room / beta;
  if (beta > 0.0) {
    if (bound < iv->hi) {
      iv->hi = bound;
      iv->hi_ref = (fd_constraint_ref){cls, leg, joint};
    }
  } else if (bound > iv->lo) {
    iv->lo = bound;
    iv->lo_ref = (fd_constraint_ref){cls, leg, joint};
  }
}

/* Eqs. 10-11: the ratio k = W_x / W_z the active legs share, and the
 * friction left to f_y, mu* = sqrt(mu^2 - k^2). Returns -1 to go on, or
 * the status that ends the solve: W ~ 0 (erratum to eq. 14: at delta = 1
 * the outgoing legs still carry the whole load and k is undefined: the
 * stance legs carry nothing, the exact and only solution), no normal load,
 * a pull, or |k| >= mu. */
static int ratio_and_cone(const red_problem *pr, red_result *res)
{
  const double *w = pr->w;
  const double wmax = max2(max2(fabs(w[0]), fabs(w[1])), max2(fabs(w[2]),
                      max2(max2(fabs(w[3]), fabs(w[4])), fabs(w[5]))));
  const double zero_tol = ZERO_WRENCH_REL * max2(pr->w_scale, 1.0);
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
  res->mu_star = sqrt(pr->mu * pr->mu - k * k);
  return -1;
}

/* Eq. 12 -> 13 -> 21: Gauss-Jordan on the paper's 9 x 9 system with the
 * pivot order its structure gives:
 *  - the three ratio rows f_x,j - k f_z,j = 0 are unit pivots on the f_x
 *    columns: f_x,j = k f_z,j. The F_x row then is exactly k times the F_z
 *    row, the redundant row, and is dropped;
 *  - the F_z and F_y rows (all ones) are unit pivots on f_z,1 and f_y,1:
 *    f_z,1 = W_z - f_z,2 - f_z,3, f_y,1 = W_y - f_y,2 - f_y,3, which turns
 *    the moment rows into moments about foot 1 (differences of foot
 *    coordinates, no growth);
 *  - the three moment rows in (f_z,2, f_z,3, f_y,2, f_y,3) are reduced with
 *    full pivoting (here), leaving one free variable x.
 * RED_BuildConstraints keeps the literal 9 x 9 form; the tests check the
 * two against each other. m: the moment rows, columns 0 f_z2, 1 f_z3,
 * 2 f_y2, 3 f_y3, 4 the right-hand side; perm[c]: the unknown now in
 * column c. Returns 0, or the rank of the 8 rows when it is short. */
static int reduce_moments(const red_problem *pr, double k, double m[3][5], int perm[4])
{
  const double *w = pr->w;
  const double *p1 = pr->feet[0], *p2 = pr->feet[1], *p3 = pr->feet[2];
  const double wy = w[1], wz = w[2];
  const double rows[3][5] = {
    /* M_x = sum py fz - pz fy */
    {p2[1] - p1[1], p3[1] - p1[1], -(p2[2] - p1[2]), -(p3[2] - p1[2]),
     w[3] - p1[1] * wz + p1[2] * wy},
    /* M_y = sum (k pz - px) fz */
    {(k * p2[2] - p2[0]) - (k * p1[2] - p1[0]), (k * p3[2] - p3[0]) - (k * p1[2] - p1[0]), 0.0,
     0.0, w[4] - (k * p1[2] - p1[0]) * wz},
    /* M_z = sum px fy - k py fz */
    {-k * (p2[1] - p1[1]), -k * (p3[1] - p1[1]), p2[0] - p1[0], p3[0] - p1[0],
     w[5] + k * p1[1] * wz - p1[0] * wy},
  };
  memcpy(m, rows, sizeof rows);
  double amax = 0.0;
  for (int i = 0; i < 3; i++)
    for (int c = 0; c < 4; c++)
      amax = max2(amax, fabs(m[i][c]));
  for (int c = 0; c < 4; c++)
    perm[c] = c;
  for (int st = 0; st < 3; st++) {
    int pr_row = st, pc = st;
    double best = 0.0;
    for (int i = st; i < 3; i++)
      for (int c = st; c < 4; c++) {
        const double v = fabs(m[i][c]);
        if (v > best) {
          best = v;
          pr_row = i;
          pc = c;
        }
      }
    if (best <= PIVOT_REL * amax)
      return st + 5;
    if (pr_row != st)
      for (int c = 0; c < 5; c++) {
        const double t = m[st][c]; m[st][c] = m[pr_row][c]; m[pr_row][c] = t;
      }
    if (pc != st) {
      for (int i = 0; i < 3; i++) {
        const double t = m[i][st]; m[i][st] = m[i][pc]; m[i][pc] = t;
      }
      const int t = perm[st]; perm[st] = perm[pc]; perm[pc] = t;
    }
    const double inv = 1.0 / m[st][st];
    for (int c = st; c < 5; c++)
      m[st][c] *= inv;
    for (int i = 0; i < 3; i++) {
      const double f = m[i][st];
      if (i == st || f == 0.0)
        continue;
      for (int c = st; c < 5; c++)
        m[i][c] -= f * m[st][c];
    }
  }
  return 0;
}

/* Eq. 25: G = G0 + N x, from the reduced moment rows: (f_z2, f_z3, f_y2,
 * f_y3) = v0 + vn x, then leg 1 by the force rows and every f_x = k f_z.
 * Returns the free variable's position in G. */
static int solution_line(const red_problem *pr, double k, const double m[3][5], const int perm[4],
                         double g0[9], double nv[9])
{
  const double wy = pr->w[1], wz = pr->w[2];
  double v0[4], vn[4];
  for (int st = 0; st < 3; st++) {
    v0[perm[st]] = m[st][4];
    vn[perm[st]] = -m[st][3];
  }
  v0[perm[3]] = 0.0;
  vn[perm[3]] = 1.0;
  static const int free_index[4] = {5, 8, 4, 7};   /* position in G of each unknown */
  const double fz0[3] = {wz - v0[0] - v0[1], v0[0], v0[1]}, fzn[3] = {-vn[0] - vn[1], vn[0], vn[1]};
  const double fy0[3] = {wy - v0[2] - v0[3], v0[2], v0[3]}, fyn[3] = {-vn[2] - vn[3], vn[2], vn[3]};
  for (int j = 0; j < 3; j++) {
    g0[3 * j] = k * fz0[j];   nv[3 * j] = k * fzn[j];
    g0[3 * j + 1] = fy0[j];   nv[3 * j + 1] = fyn[j];
    g0[3 * j + 2] = fz0[j];   nv[3 * j + 2] = fzn[j];
  }
  return free_index[perm[3]];
}

/* Eq. 28: the objective along the line, a0 x^2 + a1 x + const, with
 * a0 = 1/2 N^T Q N, a1 = p^T N + G0^T Q N (Q symmetric). */
static void objective_coefficients(const red_problem *pr, const double g0[9], const double nv[9], double *a0,
                                   double *a1)
{
  *a0 = 0.0;
  *a1 = 0.0;
  if (pr->q_identity) {
    for (int i = 0; i < 9; i++) {
      *a0 += 0.5 * nv[i] * nv[i];
      *a1 += g0[i] * nv[i];
    }
  } else {
    for (int j = 0; j < 3; j++) {
      const int c = 3 * j;
      for (int r = 0; r < 3; r++) {
        double qn = 0.0;
        for (int t = 0; t < 3; t++)
          qn += pr->q[j][r][t] * nv[c + t];
        *a0 += 0.5 * nv[c + r] * qn;
        *a1 += g0[c + r] * qn;
      }
    }
  }
  for (int i = 0; i < 9; i++)
    *a1 += pr->p[i] * nv[i];
}

/* Eq. 27 row by row into [b1, b2]: a row alpha + beta x <= ub. Per leg:
 * 6 torque rows (|-J[:, i] . f| <= tau_max), 2 rows |f_y| <= mu* f_z,
 * and f_z <= fz_max when set. */
static void bound_rows(const red_problem *pr, double mu_star, const double g0[9], const double nv[9],
                       interval *iv)
{
  *iv = (interval){-INFINITY, INFINITY, {FD_C_NONE, 0, -1}, {FD_C_NONE, 0, -1}, 0, {FD_C_NONE, 0, -1}};
  for (int j = 0; j < 3; j++) {
    const double *f0 = &g0[3 * j], *nj = &nv[3 * j];
    const int leg = pr->leg_id[j];
    for (int i = 0; i < 3; i++) {
      const double c0 = pr->jac[j][0][i], c1 = pr->jac[j][1][i], c2 = pr->jac[j][2][i];
      const double t0 = -(c0 * f0[0] + c1 * f0[1] + c2 * f0[2]);
      const double t1 = -(c0 * nj[0] + c1 * nj[1] + c2 * nj[2]);
      const double tm = fabs(c0 * f0[0]) + fabs(c1 * f0[1]) + fabs(c2 * f0[2]);
      const double tmax = pr->tau_max[j][i];
      bound_row(iv, t0, t1, tmax, tm, FD_C_TORQUE, leg, i);
      bound_row(iv, -t0, -t1, tmax, tm, FD_C_TORQUE, leg, i);
    }
    const double fm = fabs(f0[1]) + mu_star * fabs(f0[2]);
    bound_row(iv, f0[1] - mu_star * f0[2], nj[1] - mu_star * nj[2], 0.0, fm, FD_C_FRICTION, leg, -1);
    bound_row(iv, -f0[1] - mu_star * f0[2], -nj[1] - mu_star * nj[2], 0.0, fm, FD_C_FRICTION, leg,
              -1);
    if (pr->fz_max > 0.0)
      bound_row(iv, f0[2], nj[2], pr->fz_max, fabs(f0[2]), FD_C_FZ_MAX, leg, -1);
  }
}

/* Eq. 28's minimiser x* = -a1 / (2 a0) clamped to [b1, b2] (an interval
 * crossed by rounding only is its midpoint; an empty one is infeasible),
 * and the forces G0 + N x. */
static fd_status choose_x(const interval *iv, double a0, double a1, const double g0[9], const double nv[9],
                          red_result *res)
{
  if (iv->violated) {
    res->bind[0] = res->bind[1] = iv->violated_ref;
    return fail(res, FD_INFEASIBLE, FD_R_CONSTRAINTS, 0.0);
  }
  double b1 = iv->lo, b2 = iv->hi;
  res->b1 = b1;
  res->b2 = b2;
  if (b1 > b2) {
    if (b1 - b2 > BOUND_REL * (1.0 + fabs(b1) + fabs(b2))) {
      res->bind[0] = iv->lo_ref;
      res->bind[1] = iv->hi_ref;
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

fd_status RED_Solve(const red_problem *pr, red_result *res)
{
  memset(res, 0, sizeof *res);
  res->free_var = -1;
  res->bind[0].joint = res->bind[1].joint = -1;
  const int ended = ratio_and_cone(pr, res);
  if (ended >= 0)
    return (fd_status)ended;
  double m[3][5];
  int perm[4];
  const int rank = reduce_moments(pr, res->k, m, perm);
  if (rank)
    return fail(res, FD_DEGENERATE, FD_R_RANK, (double)rank); /* rank of the 8 rows */
  double g0[9], nv[9], a0, a1;
  res->free_var = solution_line(pr, res->k, m, perm, g0, nv);
  objective_coefficients(pr, g0, nv, &a0, &a1);
  interval iv;
  bound_rows(pr, res->mu_star, g0, nv, &iv);
  return choose_x(&iv, a0, a1, g0, nv, res);
}
