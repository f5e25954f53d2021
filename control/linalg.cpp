// linalg.cpp: the solves of linalg.h on Eigen, every matrix of a fixed
// maximum size so that a solve never touches the heap.

#include "control/linalg.h"

#include <Eigen/Dense>

namespace {

using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, LA_MAX_N, LA_MAX_N>;
using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, LA_MAX_N, 1>;

}  // namespace

int LA_SolvePositive(int n, const double *a, int ld, const double *b, double *x) noexcept
{
  if (n < 1 || n > LA_MAX_N || ld < n || !a || !b || !x)
    return -1;
  const Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>> am(a, n, n, Eigen::OuterStride<>(ld));
  const Eigen::Map<const Eigen::VectorXd> bm(b, n);
  if (!am.allFinite() || !bm.allFinite())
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
