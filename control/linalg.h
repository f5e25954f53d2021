/*
 * linalg.h: small dense linear algebra for control/, C++ and Eigen behind
 * this extern "C" interface (like control/qp.h).
 *
 * Storage: matrices are column-major (element (r, c) at m[c * rows + r]).
 * Sizes have a fixed maximum, so that nothing here touches the heap; no
 * function throws or does I/O.
 */
#ifndef HEXFORCE_CONTROL_LINALG_H
#define HEXFORCE_CONTROL_LINALG_H

#ifdef __cplusplus
#define LA_NOEXCEPT noexcept
extern "C" {
#else
#define LA_NOEXCEPT
#endif

#define LA_MAX_ROWS 18   /* 6 feet x 3 force components */
#define LA_MAX_COLS 64

/* The least-squares solution u of m u ~ r (m rows x cols, column-major
 * with a leading dimension ld >= rows: element (r, c) at m[c * ld + r]), by Householder QR with column pivoting: where m is rank-deficient, the
 * basic solution (the columns past the numerical rank get 0). u has cols
 * entries. Returns the numerical rank (0 .. min(rows, cols)), or -1 (u not
 * written) when a size is out of range or the data are not finite. */
int LA_LeastSquares(int rows, int cols, const double *m, int ld, const double *r, double *u) LA_NOEXCEPT;

#ifdef __cplusplus
}
#endif
#endif
