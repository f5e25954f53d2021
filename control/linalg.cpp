// linalg.cpp: the solves of linalg.h: LA_SolvePositive on Eigen, every
// matrix of a fixed maximum size so that a solve never touches the heap;
// LA_BlockLeastSquares's 1 x 1 to 9 x 9 ones by hand (below).

#include "control/linalg.h"

#include <Eigen/Dense>
#include <cmath>

namespace {

using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, LA_MAX_N, LA_MAX_N>;
using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, LA_MAX_N, 1>;

// The small solves of LA_BlockLeastSquares, by hand: a foot's Gram matrix
// is 1 x 1 to 3 x 3 as a rule, where Eigen's dynamic-size path costs ten
// times the arithmetic. a is k x k, row-major with row stride ld, its lower
// triangle factored in place (a + ridge x its largest diagonal entry).
bool cholesky(int k, double *a, int ld, double ridge)
{
  double dmax = 0.0;
  for (int i = 0; i < k; i++)
    dmax = a[i * ld + i] > dmax ? a[i * ld + i] : dmax;
  for (int i = 0; i < k; i++)
    a[i * ld + i] += ridge * dmax;
  for (int j = 0; j < k; j++) {
    double d = a[j * ld + j];
    for (int m = 0; m < j; m++)
      d -= a[j * ld + m] * a[j * ld + m];
    if (!(d > 0.0))
      return false;
    d = std::sqrt(d);
    a[j * ld + j] = d;
    for (int i = j + 1; i < k; i++) {
      double v = a[i * ld + j];
      for (int m = 0; m < j; m++)
        v -= a[i * ld + m] * a[j * ld + m];
      a[i * ld + j] = v / d;
    }
  }
  return true;
}

// x = (L L^T)^-1 x, L the factor cholesky() left.
void cholesky_solve(int k, const double *l, int ld, double *x)
{
  for (int i = 0; i < k; i++) {
    for (int m = 0; m < i; m++)
      x[i] -= l[i * ld + m] * x[m];
    x[i] /= l[i * ld + i];
  }
  for (int i = k - 1; i >= 0; i--) {
    for (int m = i + 1; m < k; m++)
      x[i] -= l[m * ld + i] * x[m];
    x[i] /= l[i * ld + i];
  }
}

// One block's factored Gram matrix C^T C and its projector P = I - C (C^T
// C)^-1 C^T (false: not positive definite).
struct BlockPart {
  double gram[LA_MAX_LOCAL][LA_MAX_LOCAL];
  double p[3][3];
  bool set(const la_block &b, double ridge)
  {
    for (int r = 0; r < 3; r++)
      for (int c = 0; c < 3; c++)
        p[r][c] = r == c ? 1.0 : 0.0;
    if (b.k == 0)
      return true;
    for (int i = 0; i < b.k; i++)
      for (int j = 0; j <= i; j++)
        gram[i][j] = b.c[i][0] * b.c[j][0] + b.c[i][1] * b.c[j][1] + b.c[i][2] * b.c[j][2];
    if (!cholesky(b.k, &gram[0][0], LA_MAX_LOCAL, ridge))
      return false;
    for (int r = 0; r < 3; r++) {   // column r of C (C^T C)^-1 C^T e_r
      double w[LA_MAX_LOCAL];
      for (int j = 0; j < b.k; j++)
        w[j] = b.c[j][r];
      cholesky_solve(b.k, &gram[0][0], LA_MAX_LOCAL, w);
      for (int q = 0; q < 3; q++)
        for (int j = 0; j < b.k; j++)
          p[q][r] -= b.c[j][q] * w[j];
    }
    return true;
  }
};

}  // namespace

int LA_SolvePositive(int n, const double *a, int ld, const double *b, double *x) noexcept
{
  if (n < 1 || n > LA_MAX_N || ld < n || !a || !b || !x)
    return -1;
  const Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>> am(a, n, n, Eigen::OuterStride<>(ld));
  const Eigen::Map<const Eigen::VectorXd> bm(b, n);
  // the lower triangle only: the upper may hold anything (never read)
  for (int c = 0; c < n; c++)
    if (!am.col(c).tail(n - c).allFinite())
      return -1;
  if (!bm.allFinite())
    return -1;
  Eigen::LLT<Mat> llt(am);   // reads the lower triangle
  if (llt.info() != Eigen::Success)
    return -1;
  const Vec sol = llt.solve(Vec(bm));
  if (!sol.allFinite())
    return -1;
  Eigen::Map<Eigen::VectorXd>(x, n) = sol;
  return 0;
}

int LA_BlockLeastSquares(int nblocks, la_block *blocks, int nglobal, double ridge, double *y) noexcept
{
  if (nblocks < 1 || nglobal < 0 || nglobal > LA_MAX_GLOBAL || !blocks || !y)
    return -1;
  BlockPart part;   // a block at a time: its factor kept if small, else made again for its unknowns
  constexpr int kKept = 8, kKeptBlocks = 8;
  double kept[kKeptBlocks][kKept][kKept];
  double s[LA_MAX_GLOBAL][LA_MAX_GLOBAL] = {{0}}, t[LA_MAX_GLOBAL] = {0};
  for (int i = 0; i < nblocks; i++) {
    const la_block &b = blocks[i];
    if (b.k < 0 || b.k > LA_MAX_LOCAL || (b.k && (!b.c || !b.u)) || !part.set(b, ridge))
      return -1;
    for (int r = 0; i < kKeptBlocks && r < b.k && b.k <= kKept; r++)
      for (int c = 0; c <= r; c++)
        kept[i][r][c] = part.gram[r][c];
    double pg[3][LA_MAX_GLOBAL], pr[3];   // P G_b and P r_b
    for (int q = 0; q < 3; q++) {
      pr[q] = part.p[q][0] * b.r[0] + part.p[q][1] * b.r[1] + part.p[q][2] * b.r[2];
      for (int j = 0; j < nglobal; j++)
        pg[q][j] = part.p[q][0] * b.g[0][j] + part.p[q][1] * b.g[1][j] + part.p[q][2] * b.g[2][j];
    }
    for (int j = 0; j < nglobal; j++) {
      t[j] += b.g[0][j] * pr[0] + b.g[1][j] * pr[1] + b.g[2][j] * pr[2];
      for (int m = 0; m <= j; m++)
        s[j][m] += b.g[0][j] * pg[0][m] + b.g[1][j] * pg[1][m] + b.g[2][j] * pg[2][m];
    }
  }
  if (nglobal > 0) {
    if (!cholesky(nglobal, &s[0][0], LA_MAX_GLOBAL, ridge))
      return -1;
    cholesky_solve(nglobal, &s[0][0], LA_MAX_GLOBAL, t);
  }
  for (int j = 0; j < nglobal; j++)
    if (!std::isfinite(t[j]))
      return -1;
  for (int i = 0; i < nblocks; i++) {   // each block's own, given y
    const la_block &b = blocks[i];
    if (b.k == 0)
      continue;
    const bool small = i < kKeptBlocks && b.k <= kKept;
    if (!small)
      part.set(b, ridge);
    double r[3], u[LA_MAX_LOCAL];
    for (int q = 0; q < 3; q++) {
      r[q] = b.r[q];
      for (int j = 0; j < nglobal; j++)
        r[q] -= b.g[q][j] * t[j];
    }
    for (int j = 0; j < b.k; j++)
      u[j] = b.c[j][0] * r[0] + b.c[j][1] * r[1] + b.c[j][2] * r[2];
    if (small)
      cholesky_solve(b.k, &kept[i][0][0], kKept, u);
    else
      cholesky_solve(b.k, &part.gram[0][0], LA_MAX_LOCAL, u);
    for (int j = 0; j < b.k; j++) {
      if (!std::isfinite(u[j]))
        return -1;
      b.u[j] = u[j];
    }
  }
  for (int j = 0; j < nglobal; j++)
    y[j] = t[j];
  return 0;
}
