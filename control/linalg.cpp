// linalg.cpp: the least-squares solve of linalg.h on Eigen, every matrix of
// a fixed maximum size so that a solve never touches the heap.

#include "control/linalg.h"

#include <Eigen/Dense>

namespace {

using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, LA_MAX_ROWS, LA_MAX_COLS>;
using RowVec = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, LA_MAX_ROWS, 1>;
using ColVec = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, LA_MAX_COLS, 1>;

}  // namespace

int LA_LeastSquares(int rows, int cols, const double *m, int ld, const double *r, double *u) noexcept
{
  if (rows < 1 || rows > LA_MAX_ROWS || cols < 0 || cols > LA_MAX_COLS || ld < rows || !m || !r || !u)
    return -1;
  if (cols == 0)
    return 0;
  const Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>> mm(m, rows, cols, Eigen::OuterStride<>(ld));
  const Eigen::Map<const Eigen::VectorXd> rr(r, rows);
  if (!mm.allFinite() || !rr.allFinite())
    return -1;
  const Mat a = mm;
  const RowVec b = rr;
  Eigen::ColPivHouseholderQR<Mat> qr(a);
  const ColVec x = qr.solve(b);
  if (!x.allFinite())
    return -1;
  Eigen::Map<Eigen::VectorXd>(u, cols) = x;
  return static_cast<int>(qr.rank());
}
