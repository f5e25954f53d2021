/*
 * reduced.h: the paper's reduced force distribution for three stance legs
 * (sections III-IV, with the errata of docs/design.md section 3).
 *
 * Global ratio f_x,j = k f_z,j with k = W_x / W_z of the wrench W the three
 * feet must supply; |f_y,j| <= mu* f_z,j with mu* = sqrt(mu^2 - k^2), which
 * with the ratio rows is exactly the friction cone. Equilibrium (6 rows) and
 * the 3 ratio rows form a 9 x 9 system of rank 8. The ratio rows are
 * eliminated first (unit pivots: f_x = k f_z), the then redundant F_x row is
 * dropped, and Gauss-Jordan elimination with full pivoting on the remaining
 * 5 rows gives the paper's [I_8 A_r] G = W_r (eq. 21), so G = G0 + N x with
 * one free variable x (eq. 25). The 18 torque rows and 6 f_y rows (eq. 20, plus 3 f_z <= fz_max
 * rows if set) bound x to [b1, b2]; the objective 1/2 G^T Q G + p^T G
 * becomes a0 x^2 + a1 x + a2, minimised in closed form (eq. 28).
 */
#ifndef HEXFORCE_CONTROL_REDUCED_H
#define HEXFORCE_CONTROL_REDUCED_H

#include "control/fdist_types.h"

typedef struct {
  double feet[3][3];          /* the three stance feet, body frame */
  const double (*jac[3])[3];  /* their Jacobians, row-major 3x3 */
  double tau_max[3][3];
  double w[6];                /* wrench the three feet must supply */
  double w_scale;             /* magnitude of the whole load, for "W ~ 0" */
  double q[3][3][3];          /* objective blocks Q_j (symmetric 3x3) */
  int q_identity;             /* nonzero: every Q_j = I (the paper's Q); q is not read */
  double p[9];                /* objective linear term */
  double mu;
  double fz_max;              /* 0 = none */
  int leg_id[3];              /* 1..6, for messages */
} red_problem;

typedef struct {
  fd_status status;
  fd_reason reason;
  double value;
  fd_constraint_ref bind[2];  /* infeasible: the rows giving b1 and b2 */
  double forces[3][3];
  double k, mu_star;
  double x, b1, b2;
  int free_var;               /* which of the 9 unknowns is x (0..8) */
} red_result;

/* Solves the reduced problem. Fills *res; returns res->status. Never
 * produces NaN forces (they are zero unless the status is FD_OK). */
fd_status RED_Solve(const red_problem *prob, red_result *res);

/* The reduced constraint set as matrices, for checking RED_Solve against a
 * general QP: 9 equality rows (6 equilibrium + 3 ratio rows, row-major
 * 9 x 9) and the inequality rows as "row . G <= ub" (row-major, count x 9).
 * Returns the number of inequality rows (<= 27), or -1 if k is undefined. */
int RED_BuildConstraints(const red_problem *prob, double aeq[9][9], double beq[9],
                         double ain[27][9], double bin[27]);

#endif
