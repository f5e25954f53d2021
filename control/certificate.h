/*
 * certificate.h: the optimality certificate of a force distribution, its
 * Karush-Kuhn-Tucker conditions checked on the problem its method was
 * given and the answer alone (never the solver's active set, multipliers
 * or iterates).
 *
 * The problem over the forces f (3 per foot, body frame):
 *   minimise    sum_a 1/2 f_a^T Q_a f_a + p_a^T f_a
 *   subject to  Aeq f = beq                  (equilibrium; the reduced method's ratio rows)
 *               r_i . f_{a(i)} <= ub_i       (torque bounds, f_n max, friction: the
 *                                             pyramid's facets, |f_t2| <= mu* f_n)
 * and its conditions at f, with multipliers y (free) and m_i >= 0:
 *   stationarity     Q_a f_a + p_a - Aeq_a^T y + sum_{i on a} m_i r_i = 0
 *   complementarity  m_i (ub_i - r_i . f) = 0
 * A row is active when its slack is within CERT_ACTIVE_REL; the
 * multipliers of the active rows and of the equality rows solve the
 * stationarity rows in the least-squares sense (control/linalg.h: one
 * foot's unknowns eliminated at a time, the equilibrium's 6 left), and
 * where an m_i comes out negative (several feet at their friction limit,
 * a foot carrying nothing: the multipliers are not unique) by non-negative
 * least squares. The four residuals, relative (dimensionless):
 *   primal           equilibrium / (1 + max(|beq|max, scale)); rows / (1 + |f|max) (rows
 *                    normalised to unit length, so in N)
 *   dual             the most negative m_i / g
 *   complementarity  |m_i slack_i| / (g (1 + |f|max))
 *   stationarity     the rows' largest residual / g
 * with g = 1 + the largest term of the stationarity rows, but no more
 * than CERT_TERMS_MAX x (1 + the gradient's largest component): terms that
 * large and cancelling are not a proof (multipliers of 1e11 against a
 * gradient of 1 would make any residual small beside them). All within
 * CERT_TOL: a certificate. (Complementarity holds by construction, the
 * multipliers on active rows only: it is reported, not relied on.)
 *
 * Pure arithmetic: no I/O, no allocation.
 */
#ifndef HEXFORCE_CONTROL_CERTIFICATE_H
#define HEXFORCE_CONTROL_CERTIFICATE_H

#include "control/fdist_types.h"

#define CERT_MAX_EQ 9        /* 6 equilibrium + 3 ratio rows (reduced) */
#define CERT_MAX_ROWS 384    /* the QP's rows (control/qp.h QP_MAX_INEQ) and the feet's bounds */

/* A row is active when its slack is at most this x (1 + |f|max) N. */
#define CERT_ACTIVE_REL 1e-7
/* Every residual's tolerance: a sound solve meets them to rounding
 * (1e-12); far below anything that matters. */
#define CERT_TOL 1e-6
/* How far the stationarity rows' terms may outgrow the gradient and still
 * scale its residual. The multipliers are the constraints' prices in the
 * objective's units; a moment arm of centimetres makes an equilibrium
 * multiplier some hundred times the gradient (the random problems of
 * test_fdist, hexforce-bench and the cone reference: at most 312x); 1e4
 * leaves 30x beyond that. */
#define CERT_TERMS_MAX 1e4

typedef struct {
  int block;        /* the foot (0 .. legs - 1) */
  double a[3];
  double ub;        /* a . f_block <= ub */
} cert_row;

typedef struct {
  int legs;                            /* 1 .. HF_LEGS */
  double scale;                        /* the load's scale, N (0: none): equilibrium's residual
                                        * is relative to 1 + max(|beq|max, scale) */
  double q[HF_LEGS][3][3];             /* objective blocks, symmetric */
  double p[HF_LEGS][3];
  int meq;                             /* 0 .. CERT_MAX_EQ */
  double aeq[CERT_MAX_EQ][3 * HF_LEGS];
  double beq[CERT_MAX_EQ];
  int nrows;                           /* 0 .. CERT_MAX_ROWS */
  cert_row rows[CERT_MAX_ROWS];
  double f[HF_LEGS][3];                /* the answer */
} cert_problem;

/* Checks f's KKT conditions on the problem. Fills every field of *cert
 * (checked = 1; never NaN). Returns cert->ok (1: a certificate, 0: a
 * residual is out of tolerance, or the data cannot be checked: more
 * active rows than the solve takes, a size out of range, a NaN). */
int CERT_Check(const cert_problem *problem, fd_certificate *cert);

#endif
