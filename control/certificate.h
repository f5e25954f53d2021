/*
 * certificate.h: the optimality certificate of a force distribution, its
 * Karush-Kuhn-Tucker conditions checked on the problem and the answer alone
 * (never the solver's active set or multipliers).
 *
 * The problem over the forces f (3 per foot, body frame):
 *   minimise    sum_a 1/2 f_a^T Q_a f_a + p_a^T f_a
 *   subject to  Aeq f = beq                       (equilibrium; ratio rows)
 *               r_i . f_{a(i)} <= ub_i            (torque, f_n max, rows)
 *               f_a in K_a                        (friction, CERT_CONE or
 *                                                  CERT_PYRAMID; none with
 *                                                  CERT_ROWS)
 * and its conditions at f, with multipliers y (free), m_i >= 0 and
 * z_a in K_a* (the dual cone):
 *   stationarity     Q_a f_a + p_a - Aeq_a^T y + sum m_i r_i - z_a = 0
 *   complementarity  m_i (ub_i - r_i . f) = 0,  z_a . f_a = 0
 * The multipliers are found from f: a row is active when its slack is
 * within CERT_ACTIVE_REL, a foot's friction is active on a pyramid's
 * facets (z_a along their inward normals), on the cone's boundary (z_a
 * orthogonal to f_a, CERT_CONE_TURN) or at the apex (z_a free), and y, m, z
 * solve the stationarity rows in the least-squares sense
 * (control/linalg.h), with the signed ones >= 0. The four residuals are
 * relative (dimensionless):
 *   primal           equilibrium / (1 + |beq|max); rows, cone / (1 + |f|max)
 *                    (rows normalised to unit length, so in N)
 *   dual             wrong-signed m_i, z_a outside K_a*, / g (z_a's: / max(g,
 *                    |z_a|))
 *   complementarity  |m_i slack_i|, |z_a . f_a|, / (g (1 + |f|max))
 *   stationarity     the rows' largest residual / g
 * with g = 1 + the largest term of the stationarity rows. Every one within
 * its tolerance (CERT_TOL; the cone's dual more, CERT_CONE_TURN)
 * is a certificate.
 *
 * Pure arithmetic: no I/O, no allocation.
 */
#ifndef HEXFORCE_CONTROL_CERTIFICATE_H
#define HEXFORCE_CONTROL_CERTIFICATE_H

#include "control/fdist_types.h"
#include "control/friction_cone.h"

#define CERT_MAX_EQ 9                 /* 6 equilibrium + 3 ratio rows (reduced) */
#define CERT_MAX_ROWS (HF_LEGS * 9)   /* torque (6), f_n max (1), |f_y| (2) a foot */

/* A row is active when its slack is at most this x (1 + |f|max) N. */
#define CERT_ACTIVE_REL 1e-7
/* Tolerance of every residual but the cone's stationarity: a sound solve
 * meets them to rounding (1e-12); far below anything that matters. */
#define CERT_TOL 1e-6
/* The cone's answer is the optimum of an inscribed pyramid whose facets,
 * where they bind, are within FC_FINE_COS of the cone (half angle <= 1.8
 * deg, control/friction_cone.h). A foot within that band of the cone
 * counts as on it: its friction multiplier z_a, the facet's normal, is
 * orthogonal to f_a (complementarity exact), and turned about f_a from the
 * normal of that plane by at most the facet's half angle, so z_a is sought
 * in that wedge: tan(half angle) = sqrt(1 - FC_FINE_COS^2) / FC_FINE_COS =
 * 0.03164 either side (rounded up). Such a z_a lies outside the cone's
 * dual by at most mu (1 - FC_FINE_COS) of itself (f_a inside the cone by
 * the band) and mu tan^2 / 2 sqrt(1 + tan^2) (the wedge's turn): the cone's
 * dual tolerance, about 1e-3 mu. */
#define CERT_CONE_TURN 0.0317

typedef enum {
  CERT_ROWS = 0,    /* friction is in the rows (the reduced method's |f_y| <= mu* f_z) */
  CERT_CONE,        /* |f_t| <= mu f_n about each foot's normal */
  CERT_PYRAMID      /* the inscribed pyramid of `facets` facets (facet k's normal at 2 pi k / N) */
} cert_friction;

typedef struct {
  int block;        /* the foot (0 .. legs - 1) */
  double a[3];
  double ub;        /* a . f_block <= ub */
} cert_row;

typedef struct {
  int legs;                            /* 1 .. HF_LEGS */
  double q[HF_LEGS][3][3];             /* objective blocks, symmetric */
  double p[HF_LEGS][3];
  int meq;                             /* 0 .. CERT_MAX_EQ */
  double aeq[CERT_MAX_EQ][3 * HF_LEGS];
  double beq[CERT_MAX_EQ];
  int nrows;                           /* 0 .. CERT_MAX_ROWS */
  cert_row rows[CERT_MAX_ROWS];
  cert_friction friction;
  double mu;
  int facets;                          /* CERT_PYRAMID: 3 .. 32 */
  double ground[HF_LEGS][3][3];        /* each foot's ground frame: rows t1, t2, n */
  double f[HF_LEGS][3];                /* the answer */
} cert_problem;

/* Checks f's KKT conditions on the problem. Fills every field of *cert
 * (checked = 1; never NaN). Returns cert->ok (1: a certificate, 0: a
 * residual is out of tolerance or the data cannot be checked). */
int CERT_Check(const cert_problem *problem, fd_certificate *cert);

#endif
