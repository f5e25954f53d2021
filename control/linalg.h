/*
 * linalg.h: small dense linear algebra for control/, C++ and Eigen behind
 * this extern "C" interface (like control/qp.h).
 *
 * Storage: matrices are column-major with a leading dimension ld >= rows:
 * element (r, c) at m[c * ld + r]. Sizes have a fixed maximum, so that
 * nothing here touches the heap; no function throws or does I/O.
 */
#ifndef HEXFORCE_CONTROL_LINALG_H
#define HEXFORCE_CONTROL_LINALG_H

#ifdef __cplusplus
#define LA_NOEXCEPT noexcept
extern "C" {
#else
#define LA_NOEXCEPT
#endif

#define LA_MAX_N 96       /* LA_SolvePositive's size */
#define LA_MAX_GLOBAL 9   /* LA_BlockLeastSquares: unknowns every block sees */
#define LA_MAX_LOCAL 48   /* ... and a block's own */

/* Solves a x = b for a symmetric positive definite a (n x n, its lower
 * triangle read, the upper never) by Cholesky factorisation. x has n
 * entries and may be b. Returns 0, or -1 (x not written) when n is out of
 * range, the data are not finite or a is not positive definite. */
int LA_SolvePositive(int n, const double *a, int ld, const double *b, double *x) LA_NOEXCEPT;

/* One block of LA_BlockLeastSquares: 3 rows, its own k columns c[0..k-1]
 * (3 values each), the global columns' part g (3 x nglobal, row-major,
 * rows of LA_MAX_GLOBAL), the right-hand side r; u receives its k
 * unknowns. */
typedef struct {
  int k;
  const double (*c)[3];
  double g[3][LA_MAX_GLOBAL];
  double r[3];
  double *u;
} la_block;

/* The least-squares solution of sum over blocks of |C_b u_b + G_b y - r_b|^2
 * (y the nglobal unknowns every block shares), each block's own unknowns
 * eliminated first (its projector I - C (C^T C + e)^-1 C^T), then y from
 * the nglobal x nglobal normal equations; e, on every Gram matrix, is
 * `ridge` times its largest diagonal entry (it chooses, among many
 * solutions, near the least-norm one). y has nglobal entries. Returns 0, or
 * -1 (nothing written) when a size is out of range, the data are not
 * finite or a Gram matrix is not positive definite. */
int LA_BlockLeastSquares(int nblocks, la_block *blocks, int nglobal, double ridge, double *y) LA_NOEXCEPT;

#ifdef __cplusplus
}
#endif
#endif
