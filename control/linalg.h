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

#define LA_MAX_N 64

/* Solves a x = b for a symmetric positive definite a (n x n, its lower
 * triangle read) by Cholesky factorisation. x has n entries and may be b.
 * Returns 0, or -1 (x not written) when n is out of range, the data are
 * not finite or a is not positive definite. */
int LA_SolvePositive(int n, const double *a, int ld, const double *b, double *x) LA_NOEXCEPT;

#ifdef __cplusplus
}
#endif
#endif
