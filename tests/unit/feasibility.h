/*
 * feasibility.h: an independent judge of "no forces meet equilibrium and
 * every limit", for the tests. It shares nothing with control/fdist.c but
 * the kinematics: its own equilibrium rows, its own limit rows (torque
 * |(-J^T f)_i| <= tau_max_i - margin, the inscribed friction pyramid about
 * the body's z axis, f_z <= fz_max), and its own method: projected gradient
 * descent of the squared violations over the equilibrium's affine set,
 * which is convex, so that what it cannot push below a tolerance is not
 * there to be found.
 *
 * Problems with contact normals are not modelled (the random ones have
 * none): FEAS_MinViolation returns -1 for them.
 */
#ifndef HEXFORCE_TESTS_FEASIBILITY_H
#define HEXFORCE_TESTS_FEASIBILITY_H

#include <math.h>
#include <string.h>

#include "control/fdist_types.h"
#include "control/kinematics.h"

#define FEAS_MAX_ROWS (HF_LEGS * 40)

typedef struct {
  double a[3 * HF_LEGS];
  double ub;
} feas_row;

/* Solves the 6x6 SPD system M y = r in place (Cholesky). Returns 0 or -1. */
static int feas_solve6(double M[6][6], double r[6])
{
  double L[6][6] = {{0}};
  for (int i = 0; i < 6; i++)
    for (int j = 0; j <= i; j++) {
      double s = M[i][j];
      for (int k = 0; k < j; k++)
        s -= L[i][k] * L[j][k];
      if (i == j) {
        if (!(s > 1e-12))
          return -1;
        L[i][i] = sqrt(s);
      } else {
        L[i][j] = s / L[j][j];
      }
    }
  for (int i = 0; i < 6; i++) {
    for (int k = 0; k < i; k++)
      r[i] -= L[i][k] * r[k];
    r[i] /= L[i][i];
  }
  for (int i = 5; i >= 0; i--) {
    for (int k = i + 1; k < 6; k++)
      r[i] -= L[k][i] * r[k];
    r[i] /= L[i][i];
  }
  return 0;
}

/* M = A A^T (6x6) of the equilibrium rows. */
static void feas_gram(double A[6][3 * HF_LEGS], int n, double M[6][6])
{
  for (int i = 0; i < 6; i++)
    for (int j = 0; j < 6; j++) {
      M[i][j] = 0;
      for (int c = 0; c < n; c++)
        M[i][j] += A[i][c] * A[j][c];
    }
}

/* v minus its component out of the affine set's directions: v - A^T (A A^T)^-1 A v. */
static int feas_project(double A[6][3 * HF_LEGS], int n, double v[3 * HF_LEGS])
{
  double M[6][6], r[6];
  feas_gram(A, n, M);
  for (int i = 0; i < 6; i++) {
    r[i] = 0;
    for (int c = 0; c < n; c++)
      r[i] += A[i][c] * v[c];
  }
  if (feas_solve6(M, r) != 0)
    return -1;
  for (int c = 0; c < n; c++)
    for (int i = 0; i < 6; i++)
      v[c] -= A[i][c] * r[i];
  return 0;
}

/* The smallest largest violation (N or N m) of every limit that forces in
 * equilibrium with pb's load can reach, after `iterations` steps; -1 if the
 * problem is outside this model (normals) or the stance cannot carry a
 * wrench in every direction (rank). */
static double FEAS_MinViolation(const hf_robot *rb, const fd_problem *pb, int iterations)
{
  int leg_of[HF_LEGS], s = 0;
  double fixed[HF_LEGS][3] = {{0}};
  for (int j = 0; j < HF_LEGS; j++) {
    const double *nm = pb->normals[j];
    if (nm[0] != 0.0 || nm[1] != 0.0 || nm[2] != 0.0)
      return -1;
    if (pb->mode[j] == HF_MODE_STANCE)
      leg_of[s++] = j;
    else if (pb->mode[j] == HF_MODE_UNLOADING)
      for (int k = 0; k < 3; k++)
        fixed[j][k] = pb->delta * pb->latched[j][k];
  }
  const int n = 3 * s;
  double q[HF_LEGS][HF_JOINTS], jac[HF_LEGS][3][HF_JOINTS];
  kin_status ks[HF_LEGS];
  int bad[HF_LEGS];
  KIN_InverseAll(rb, pb->feet, q, jac, ks, bad);
  /* equilibrium: sum f = -F, sum p x f = -M, less the unloading legs' share */
  double A[6][3 * HF_LEGS] = {{0}}, b[6];
  for (int i = 0; i < 6; i++)
    b[i] = -pb->load[i];
  for (int j = 0; j < HF_LEGS; j++) {
    const double *p = pb->feet[j], *f = fixed[j];
    b[0] -= f[0]; b[1] -= f[1]; b[2] -= f[2];
    b[3] -= p[1] * f[2] - p[2] * f[1];
    b[4] -= p[2] * f[0] - p[0] * f[2];
    b[5] -= p[0] * f[1] - p[1] * f[0];
  }
  for (int v = 0; v < s; v++) {
    const double *p = pb->feet[leg_of[v]];
    const int c = 3 * v;
    A[0][c] = A[1][c + 1] = A[2][c + 2] = 1.0;
    A[3][c + 1] = -p[2]; A[3][c + 2] = p[1];
    A[4][c] = p[2];      A[4][c + 2] = -p[0];
    A[5][c] = -p[1];     A[5][c + 1] = p[0];
  }
  /* the limits, as rows a . x <= ub (fixed legs: their violation is a constant) */
  static feas_row rows[FEAS_MAX_ROWS];
  int nr = 0;
  double constant = 0.0;
  const int N = rb->pyramid_facets;
  for (int j = 0; j < HF_LEGS; j++) {
    if (pb->mode[j] == HF_MODE_SWING)
      continue;
    int col = -1;
    for (int k = 0; k < s; k++)
      if (leg_of[k] == j)
        col = 3 * k;
    double tr[3][3];   /* tau_i = tr[i] . f = -(J^T f)_i */
    for (int i = 0; i < 3; i++)
      for (int r = 0; r < 3; r++)
        tr[i][r] = -jac[j][r][i];
    for (int i = 0; i < 3; i++) {
      const double bound = fmax(0.0, rb->leg[j].tau_max[i] - pb->tau_margin[j][i]);
      if (col < 0) {
        const double tau = tr[i][0] * fixed[j][0] + tr[i][1] * fixed[j][1] + tr[i][2] * fixed[j][2];
        constant = fmax(constant, fabs(tau) - bound);
        continue;
      }
      for (int sgn = -1; sgn <= 1; sgn += 2) {
        memset(&rows[nr], 0, sizeof rows[nr]);
        for (int r = 0; r < 3; r++)
          rows[nr].a[col + r] = sgn * tr[i][r];
        rows[nr++].ub = bound;
      }
    }
    if (col < 0)
      continue;
    for (int k = 0; k < N; k++) {
      const double th = 2 * HF_PI * k / N;
      memset(&rows[nr], 0, sizeof rows[nr]);
      rows[nr].a[col] = cos(th);
      rows[nr].a[col + 1] = sin(th);
      rows[nr].a[col + 2] = -rb->mu * cos(HF_PI / N);
      rows[nr++].ub = 0.0;
    }
    if (rb->fz_max > 0) {
      memset(&rows[nr], 0, sizeof rows[nr]);
      rows[nr].a[col + 2] = 1.0;
      rows[nr++].ub = rb->fz_max;
    }
  }
  /* x0: the least-norm point of the affine set (project 0 onto it) */
  double x[3 * HF_LEGS] = {0}, g[3 * HF_LEGS];
  {
    double M[6][6], y[6];
    feas_gram(A, n, M);
    memcpy(y, b, sizeof y);
    if (feas_solve6(M, y) != 0)
      return -1;
    for (int c = 0; c < n; c++)
      for (int i = 0; i < 6; i++)
        x[c] += A[i][c] * y[i];
  }
  double L = 0;
  for (int r = 0; r < nr; r++)
    for (int c = 0; c < n; c++)
      L += rows[r].a[c] * rows[r].a[c];
  /* Nesterov's accelerated descent: y the extrapolated point, both on the
   * affine set (x and the previous x are); the violation judged at x */
  double y[3 * HF_LEGS], xp[3 * HF_LEGS];
  memcpy(y, x, sizeof y);
  memcpy(xp, x, sizeof xp);
  double worst = 0, checkpoint = INFINITY;
  for (int it = 0; it <= iterations; it++) {
    worst = 0;
    for (int r = 0; r < nr; r++) {
      double e = -rows[r].ub;
      for (int c = 0; c < n; c++)
        e += rows[r].a[c] * x[c];
      worst = fmax(worst, e);
    }
    if (worst <= 0 || it == iterations)
      break;
    /* stalled: under 0.1 % lower over 2000 steps while still above 1e-3,
     * where the feasible problems are long at 0 */
    if (it % 2000 == 0) {
      if (it > 0 && worst > 1e-3 && worst > 0.999 * checkpoint)
        break;
      checkpoint = worst;
    }
    memset(g, 0, sizeof g);
    for (int r = 0; r < nr; r++) {
      double e = -rows[r].ub;
      for (int c = 0; c < n; c++)
        e += rows[r].a[c] * y[c];
      if (e > 0)
        for (int c = 0; c < n; c++)
          g[c] += e * rows[r].a[c];
    }
    if (feas_project(A, n, g) != 0)
      return -1;
    const double mom = (double)it / (it + 3);
    for (int c = 0; c < n; c++) {
      const double xn = y[c] - g[c] / L;
      y[c] = xn + mom * (xn - x[c]);
      xp[c] = x[c];
      x[c] = xn;
    }
  }
  worst = fmax(worst, 0.0);
  return fmax(worst, constant);
}

#endif
