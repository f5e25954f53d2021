/* certificate.c: the KKT conditions of a force distribution, from the
 * problem and the answer alone (see certificate.h). */
#include "control/certificate.h"

#include <assert.h>
#include <math.h>
#include <string.h>

#include "control/linalg.h"

static inline double max2(double a, double b) { return a > b ? a : b; }
static inline double min2(double a, double b) { return a < b ? a : b; }

#define MAX_ROWS (3 * HF_LEGS)
#define MAX_COLS (CERT_MAX_EQ + HF_LEGS * LA_MAX_LOCAL)   /* what the block solve takes */
/* The Gram matrices' ridge, relative to their largest diagonal entry: makes
 * them positive definite where the multipliers are not unique (the reduced
 * method's 9 equality rows have rank 8; a foot at the apex has more active
 * facets than dimensions), choosing among the solutions near the least
 * norm, and moves a unique solution by about this much. */
#define GRAM_RIDGE 1e-12

/* What one unknown of the stationarity rows is. */
typedef enum {
  COL_EQ,    /* an equality row's multiplier y_e (free) */
  COL_ROW    /* an active row's m_i >= 0 */
} col_kind;

typedef struct {
  int rows;                     /* 3 a foot */
  int cols;
  double m[MAX_COLS][MAX_ROWS]; /* column-major: m[c] is column c */
  col_kind kind[MAX_COLS];
  int foot[MAX_COLS];           /* the one foot whose rows it touches, or -1 (several) */
  double slack[MAX_COLS];       /* COL_ROW: the row's slack, N */
} columns;

static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* A new zero column; its index, or -1 when the solve takes no more. */
static int add_column(columns *cs, col_kind kind, int foot, double slack)
{
  if (cs->cols >= MAX_COLS)
    return -1;
  const int c = cs->cols++;
  memset(cs->m[c], 0, sizeof cs->m[c]);
  cs->kind[c] = kind;
  cs->foot[c] = foot;
  cs->slack[c] = slack;
  return c;
}

/* The primal residual and the unknowns: every equality row's (y), every
 * active row's (m_i, along its unit normal). Returns the primal residual,
 * or -1 when there are more unknowns than the solve takes. */
static double primal_and_columns(const cert_problem *pb, double fs, columns *cs)
{
  const int n = 3 * pb->legs;
  const double act = CERT_ACTIVE_REL * fs;
  double bmax = 0.0, eq = 0.0, viol = 0.0;
  cs->cols = 0;
  cs->rows = n;
  const double *f = &pb->f[0][0];   /* the forces as one vector of n */
  for (int e = 0; e < pb->meq; e++) {
    double v = -pb->beq[e];
    int foot = -2;   /* the one foot it touches (-2: none yet, -1: several) */
    for (int c = 0; c < n; c++) {
      v += pb->aeq[e][c] * f[c];
      if (pb->aeq[e][c] != 0.0)
        foot = foot == -2 || foot == c / 3 ? c / 3 : -1;
    }
    eq = max2(eq, fabs(v));
    bmax = max2(bmax, fabs(pb->beq[e]));
    const int col = add_column(cs, COL_EQ, foot < 0 ? -1 : foot, 0.0);
    if (col < 0)
      return -1.0;
    for (int c = 0; c < n; c++)
      cs->m[col][c] = -pb->aeq[e][c];
  }
  for (int i = 0; i < pb->nrows; i++) {
    const cert_row *r = &pb->rows[i];
    const double len = sqrt(dot3(r->a, r->a));
    if (!(len > 0.0))
      continue;   /* 0 . f <= ub: no direction (a negative ub is a model error ROB_Validate stops) */
    const double slack = (r->ub - dot3(r->a, pb->f[r->block])) / len;
    viol = max2(viol, -slack);
    if (slack > act)
      continue;
    const int col = add_column(cs, COL_ROW, r->block, max2(slack, 0.0));
    if (col < 0)
      return -1.0;
    for (int k = 0; k < 3; k++)
      cs->m[col][3 * r->block + k] = r->a[k] / len;
  }
  return max2(eq / (1.0 + max2(bmax, pb->scale)), viol / fs);
}

static int finite_problem(const cert_problem *pb)
{
  if (pb->legs < 1 || pb->legs > HF_LEGS || pb->meq < 0 || pb->meq > CERT_MAX_EQ || pb->nrows < 0 ||
      pb->nrows > CERT_MAX_ROWS || !(pb->scale >= 0.0 && isfinite(pb->scale)))
    return 0;
  double sum = 0.0;
  for (int a = 0; a < pb->legs; a++)
    for (int r = 0; r < 3; r++)
      sum += pb->f[a][r] + pb->p[a][r] + dot3(pb->q[a][r], pb->q[a][r]);
  for (int e = 0; e < pb->meq; e++) {
    sum += pb->beq[e];
    for (int c = 0; c < 3 * pb->legs; c++)
      sum += pb->aeq[e][c];
  }
  for (int i = 0; i < pb->nrows; i++) {
    if (pb->rows[i].block < 0 || pb->rows[i].block >= pb->legs)
      return 0;
    sum += dot3(pb->rows[i].a, pb->rows[i].a) + pb->rows[i].ub;
  }
  return isfinite(sum);
}

/* The least-squares multipliers by blocks (LA_BlockLeastSquares): each
 * foot's own columns (its active rows, an equality row on it alone)
 * eliminated, then the equality rows over several feet. 0, or -1 when it
 * does not apply (a foot with more columns than a block takes, more
 * shared rows) or fails. */
static int solve_by_blocks(const cert_problem *pb, const columns *cs, const double *rhs, double *u)
{
  double local[HF_LEGS][LA_MAX_LOCAL][3], lu[HF_LEGS][LA_MAX_LOCAL], y[LA_MAX_GLOBAL];
  int map[HF_LEGS][LA_MAX_LOCAL], global[LA_MAX_GLOBAL], ng = 0;
  la_block blk[HF_LEGS];
  for (int a = 0; a < pb->legs; a++) {
    blk[a].k = 0;
    blk[a].c = (const double (*)[3])local[a];
    blk[a].u = lu[a];
    memcpy(blk[a].r, &rhs[3 * a], sizeof blk[a].r);
  }
  for (int c = 0; c < cs->cols; c++) {
    const int a = cs->foot[c];
    if (a < 0) {
      if (ng == LA_MAX_GLOBAL)
        return -1;
      global[ng++] = c;
      continue;
    }
    if (blk[a].k == LA_MAX_LOCAL)
      return -1;
    memcpy(local[a][blk[a].k], &cs->m[c][3 * a], sizeof local[a][0]);
    map[a][blk[a].k++] = c;
  }
  for (int a = 0; a < pb->legs; a++)
    for (int r = 0; r < 3; r++)
      for (int j = 0; j < ng; j++)
        blk[a].g[r][j] = cs->m[global[j]][3 * a + r];
  if (LA_BlockLeastSquares(pb->legs, blk, ng, GRAM_RIDGE, y) != 0)
    return -1;
  for (int j = 0; j < ng; j++)
    u[global[j]] = y[j];
  for (int a = 0; a < pb->legs; a++)
    for (int k = 0; k < blk[a].k; k++)
      u[map[a][k]] = lu[a][k];
  return 0;
}

/* The rows two columns both touch (a column on one foot touches that
 * foot's 3 only): [*lo, *hi). */
static void shared_rows(const columns *cs, int c, int d, int *lo, int *hi)
{
  int l = cs->foot[c] < 0 ? 0 : 3 * cs->foot[c], h = cs->foot[c] < 0 ? cs->rows : l + 3;
  if (cs->foot[d] >= 0) {
    l = l > 3 * cs->foot[d] ? l : 3 * cs->foot[d];
    h = h < 3 * cs->foot[d] + 3 ? h : 3 * cs->foot[d] + 3;
  }
  *lo = l;
  *hi = h;
}

/* The least-squares multipliers with the columns of `passive` only (the
 * others 0): their normal equations (with the ridge), formed here for
 * those columns alone. 0, or -1 when there are more than LA_MAX_N of them
 * or the solve fails. */
static int solve_on(const columns *cs, const unsigned char *passive, const double *rhs, double *u)
{
  static_assert(LA_MAX_N <= MAX_COLS, "the passive set fits the columns");
  double gram[LA_MAX_N][LA_MAX_N], mtb[LA_MAX_N], dmax = 0.0;
  int map[LA_MAX_N], k = 0;
  for (int c = 0; c < cs->cols; c++) {
    u[c] = 0.0;
    if (passive[c]) {
      if (k == LA_MAX_N)
        return -1;
      map[k++] = c;
    }
  }
  for (int i = 0; i < k; i++) {   /* gram column-major, (r, i) at gram[i][r]: its lower triangle */
    const int c = map[i];
    int lo, hi;
    shared_rows(cs, c, c, &lo, &hi);
    mtb[i] = 0.0;
    for (int j = lo; j < hi; j++)
      mtb[i] += cs->m[c][j] * rhs[j];
    for (int r = i; r < k; r++) {
      shared_rows(cs, c, map[r], &lo, &hi);
      double v = 0.0;
      for (int j = lo; j < hi; j++)
        v += cs->m[c][j] * cs->m[map[r]][j];
      gram[i][r] = v;
    }
    dmax = max2(dmax, gram[i][i]);
  }
  for (int i = 0; i < k; i++)
    gram[i][i] += GRAM_RIDGE * dmax;
  if (k > 0 && LA_SolvePositive(k, &gram[0][0], LA_MAX_N, mtb, mtb) != 0)
    return -1;
  for (int i = 0; i < k; i++)
    u[map[i]] = mtb[i];
  return 0;
}

/* The least-squares multipliers with the rows' >= 0 (they are not unique:
 * several feet at their friction limit at once, a foot at the apex with
 * every facet active): Lawson and Hanson's NNLS ("Solving Least Squares
 * Problems", 1974, ch. 23), the equality rows' always in its passive set,
 * each step's least squares on the passive columns alone. A column that
 * joins and is pushed back at once is not tried again. 0, or -1 when a
 * solve fails. */
static int nonnegative_multipliers(const columns *cs, const double *rhs, double *u)
{
  double z[MAX_COLS];
  unsigned char passive[MAX_COLS] = {0}, tried[MAX_COLS] = {0};   /* past cols too: never garbage */
  for (int c = 0; c < cs->cols; c++)
    passive[c] = cs->kind[c] == COL_EQ;
  if (solve_on(cs, passive, rhs, u) != 0)
    return -1;
  double scale = 1.0;
  for (int j = 0; j < cs->rows; j++)
    scale = max2(scale, fabs(rhs[j]));
  for (int outer = 0; outer < MAX_COLS; outer++) {
    /* the row column most along the residual joins: w = M^T (b - M u) */
    double res[MAX_ROWS], best = 1e-12 * scale;
    for (int j = 0; j < cs->rows; j++)
      res[j] = rhs[j];
    for (int c = 0; c < cs->cols; c++)
      for (int j = 0; u[c] != 0.0 && j < cs->rows; j++)
        res[j] -= cs->m[c][j] * u[c];
    int join = -1;
    for (int c = 0; c < cs->cols; c++) {
      if (passive[c] || tried[c])
        continue;
      int lo, hi;
      shared_rows(cs, c, c, &lo, &hi);
      double w = 0.0;
      for (int j = lo; j < hi; j++)
        w += cs->m[c][j] * res[j];
      if (w > best) {
        best = w;
        join = c;
      }
    }
    if (join < 0)
      return 0;
    passive[join] = 1;
    for (int inner = 0; inner <= MAX_COLS; inner++) {
      if (solve_on(cs, passive, rhs, z) != 0)
        return -1;
      if (join >= 0 && !(z[join] > 0.0)) {   /* it gives nothing: out, and not again */
        passive[join] = 0;
        tried[join] = 1;
        break;
      }
      double alpha = 1.0;
      for (int c = 0; c < cs->cols; c++)
        if (passive[c] && cs->kind[c] == COL_ROW && z[c] <= 0.0 && u[c] - z[c] > 0.0 &&
            u[c] / (u[c] - z[c]) < alpha)
          alpha = u[c] / (u[c] - z[c]);
      for (int c = 0; c < cs->cols; c++)
        u[c] += alpha * (z[c] - u[c]);
      if (alpha >= 1.0)
        break;
      for (int c = 0; c < cs->cols; c++)
        if (passive[c] && cs->kind[c] == COL_ROW && u[c] <= 1e-15 * scale) {
          passive[c] = 0;
          u[c] = 0.0;
        }
      join = -1;
    }
  }
  return 0;
}

static int fail(fd_certificate *cert)
{
  for (int k = 0; k < FD_KKT_CONDITIONS; k++)
    cert->kkt[k] = 1.0;
  cert->ok = 0;
  return 0;
}

int CERT_Check(const cert_problem *pb, fd_certificate *cert)
{
  memset(cert, 0, sizeof *cert);
  cert->checked = 1;
  for (int k = 0; k < FD_KKT_CONDITIONS; k++)
    cert->tol[k] = CERT_TOL;
  if (!finite_problem(pb))
    return fail(cert);
  const int n = 3 * pb->legs;
  double fs = 0.0;
  for (int a = 0; a < pb->legs; a++)
    for (int r = 0; r < 3; r++)
      fs = max2(fs, fabs(pb->f[a][r]));
  fs += 1.0;
  columns cs;
  const double primal = primal_and_columns(pb, fs, &cs);
  if (primal < 0.0)
    return fail(cert);
  double grad[MAX_ROWS], rhs[MAX_ROWS], u[MAX_COLS];
  for (int a = 0; a < pb->legs; a++)
    for (int r = 0; r < 3; r++) {   /* the objective's gradient Q f + p, to be met by -(the rest) */
      grad[3 * a + r] = dot3(pb->q[a][r], pb->f[a]) + pb->p[a][r];
      rhs[3 * a + r] = -grad[3 * a + r];
    }
  if (solve_by_blocks(pb, &cs, rhs, u) != 0 && nonnegative_multipliers(&cs, rhs, u) != 0)
    return fail(cert);
  int negative = 0;
  for (int c = 0; c < cs.cols; c++)
    negative |= cs.kind[c] == COL_ROW && u[c] < 0.0;
  if (negative && nonnegative_multipliers(&cs, rhs, u) != 0)
    return fail(cert);
  /* g: the largest term of the stationarity rows, their scale, up to
   * CERT_TERMS_MAX times the gradient's */
  double g = 0.0, gradient = 0.0, stat = 0.0, dual = 0.0, comp = 0.0;
  for (int j = 0; j < n; j++) {
    double row = grad[j];
    gradient = max2(gradient, fabs(grad[j]));
    for (int c = 0; c < cs.cols; c++) {
      row += cs.m[c][j] * u[c];
      g = max2(g, fabs(cs.m[c][j] * u[c]));
    }
    stat = max2(stat, fabs(row));
  }
  g = 1.0 + min2(max2(g, gradient), CERT_TERMS_MAX * (1.0 + gradient));
  for (int c = 0; c < cs.cols; c++)
    if (cs.kind[c] == COL_ROW) {
      dual = max2(dual, -u[c]);
      comp = max2(comp, fabs(u[c]) * cs.slack[c]);
    }
  cert->kkt[FD_KKT_PRIMAL] = primal;
  cert->kkt[FD_KKT_DUAL] = dual / g;
  cert->kkt[FD_KKT_COMPLEMENTARITY] = comp / (g * fs);
  cert->kkt[FD_KKT_STATIONARITY] = stat / g;
  cert->active = cs.cols - pb->meq;
  cert->ok = 1;
  for (int k = 0; k < FD_KKT_CONDITIONS; k++)
    cert->ok &= cert->kkt[k] <= cert->tol[k];
  return cert->ok;
}
