/*
 * qp.h: our dense active-set QP solver (Goldfarb-Idnani dual method), C++
 * and Eigen behind this extern "C" interface.
 *
 *   minimise    1/2 x^T H x + g^T x
 *   subject to  Aeq x = beq                      (meq dense rows)
 *               a_i . x[3 b_i .. 3 b_i + 2] <= ub_i   (block rows)
 *
 * Every inequality of the force distribution touches one foot's three force
 * components, so inequality rows are stored as (block, 3 coefficients,
 * upper bound): slack updates cost 3 flops a row instead of n.
 *
 * Storage: H is n x n column-major (symmetric, positive definite); Aeq is
 * meq x n row-major. The solver keeps pointers to nothing: all inputs are
 * read through Eigen::Map during QP_Solve only.
 *
 * No function here throws, allocates after QP_Create, or does I/O.
 */
#ifndef HEXFORCE_CONTROL_QP_H
#define HEXFORCE_CONTROL_QP_H

#ifdef __cplusplus
#define QP_NOEXCEPT noexcept
extern "C" {
#else
#define QP_NOEXCEPT
#endif

#define QP_MAX_N 18     /* variables: 6 feet x 3 */
#define QP_MAX_EQ 9     /* equality rows: 6 equilibrium (+ 3 ratio rows in tests) */
#define QP_MAX_INEQ 320 /* block rows: 6 feet x (32 facets + 6 torque + 1 fz), and the cone's
                          * refinement (control/fdist.c) */

typedef struct {
  int block;     /* which 3-variable block (foot) the row acts on */
  double a[3];   /* coefficients on x[3 block], x[3 block + 1], x[3 block + 2] */
  double ub;     /* a . x_block <= ub */
} qp_row;

typedef struct {
  int n;               /* number of variables, 1..QP_MAX_N, a multiple of 3 */
  int meq;             /* equality rows, 0..QP_MAX_EQ */
  const double *H;     /* n x n, column-major, symmetric positive definite */
  const double *g;     /* n */
  const double *Aeq;   /* meq x n, row-major */
  const double *beq;   /* meq */
  int nineq;           /* block inequality rows, 0..QP_MAX_INEQ */
  const qp_row *rows;
  int h_identity;      /* nonzero: H is the identity (the paper's Q = I); H may be NULL */
} qp_problem;

typedef enum {
  QP_OK = 0,
  QP_INFEASIBLE = 1,    /* no x satisfies all rows; binding_row: the row that could not be added */
  QP_DEGENERATE = 2,    /* the equality rows are inconsistent (rank-deficient Aeq) */
  QP_NOT_CONVEX = 3,    /* H is not positive definite */
  QP_BAD_INPUT = 4,     /* sizes out of range, NaN/Inf in the data */
  QP_MAX_ITER = 5       /* iteration limit: should not happen, reported not hidden */
} qp_status;

/* Warm start: the inequality rows active at the previous solution. Rows are
 * indices into qp_problem.rows, so the caller must keep the row order
 * stable between cycles for a warm start to help (it is always safe). */
typedef struct {
  int known;           /* 1: rows[] is the active set of a previous solve (even if empty) */
  int count;
  int rows[QP_MAX_N];
} qp_active_set;

typedef struct {
  qp_status status;
  double objective;    /* 1/2 x^T H x + g^T x at x */
  int iterations;      /* constraints added + dropped */
  int binding_row;     /* QP_INFEASIBLE: the inequality row that could not be met, else -1 */
  int eq_rank;         /* independent equality rows found */
} qp_info;

typedef struct qp_solver qp_solver;

/* Allocates a solver for up to QP_MAX_N variables. Returns NULL when out of
 * memory. Call once at start-up: QP_Solve never allocates. */
qp_solver *QP_Create(void) QP_NOEXCEPT;

/* Frees a solver from QP_Create; NULL is allowed. */
void QP_Destroy(qp_solver *solver) QP_NOEXCEPT;

/* Solves `problem`. x (n values) receives the solution, or the last iterate
 * when the status is not QP_OK (finite in every case; not written at all
 * when the sizes in `problem` are out of range).
 *
 * Warm start: if `warm` is not NULL and warm->known, the QP is first solved
 * with exactly those rows active (one factorisation of the active rows'
 * Gram matrix); if that point is primal and dual feasible it is the
 * optimum. Otherwise, and for a cold start, the dual method runs (trying
 * the warm rows first). On return *warm (if not NULL) holds the active
 * inequality rows at the solution, with known = 1 only when the status is
 * QP_OK (0 after any failure, bad input included). warm->count outside
 * [0, QP_MAX_N] is treated as no warm start.
 * Returns the status (also in info->status when info is not NULL). */
qp_status QP_Solve(qp_solver *solver, const qp_problem *problem, double *x, qp_active_set *warm,
                   qp_info *info) QP_NOEXCEPT;

const char *QP_StatusName(qp_status status) QP_NOEXCEPT;

#ifdef __cplusplus
}
#endif
#endif
