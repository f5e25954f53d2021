// qp_solver.cpp: Goldfarb-Idnani dual active-set QP (Math. Programming 27,
// 1983), dense, on Eigen matrices with a fixed maximum size so that a solve
// never touches the heap.
//
// The method keeps J and R with H^-1 = J J^T and J^T N_active = [R; 0]:
// J's first q columns span the active normals (in H's metric), its last
// n - q columns their null space. Adding a violated row is a step along
// z = J2 J2^T n; dropping a row restores triangularity with Givens
// rotations. It starts from the unconstrained minimum, adds the equality
// rows, then adds the most violated inequality until none is violated.
//
// Internally rows are "n . x >= b": a block row a . x <= ub is n = -a,
// b = -ub, so its slack n . x - b = ub - a . x is >= 0 when satisfied.

#include "control/qp.h"

#include <Eigen/Dense>
#include <cmath>
#include <new>

namespace {

using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, QP_MAX_N, QP_MAX_N>;
using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, QP_MAX_N, 1>;
using ConstMatMap = Eigen::Map<const Eigen::MatrixXd>;

// A row counts as satisfied when its slack is >= -kFeasTol * (1 + |bound|).
constexpr double kFeasTol = 1e-10;
// n is taken as dependent on the active normals when the part of d = J^T n
// outside their span is this small relative to |d|.
constexpr double kDependentTol = 1e-11;
// An equality row found dependent is consistent when its slack is within this
// (relative to 1 + |b| + |n|_1 |x|_inf).
constexpr double kConsistentTol = 1e-9;

}  // namespace

struct qp_solver {
  Mat J;                       // H^-1 = J J^T; J^T N_active = [R; 0]
  Mat R;                       // upper triangular, q x q in the top-left
  Vec x;
  Vec d, z;
  Eigen::Matrix<double, QP_MAX_N, 1> u;   // multipliers of the active rows
  Eigen::Matrix<double, QP_MAX_N, 1> r;
  int active[QP_MAX_N];        // active row ids: < meq equality, else meq + block row
  double eq_sign[QP_MAX_EQ];   // +1 or -1: equality rows are flipped to be "violated"
  unsigned char is_active[QP_MAX_INEQ];
  double slack[QP_MAX_INEQ];
  int q;
  // warm path: M = C J (active rows times J), S = M M^T, its Cholesky factor
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor, QP_MAX_N, QP_MAX_N> M;
  Mat S;
  Eigen::LLT<Mat> llt;
  Vec lam, xw;
};

namespace {

// Normal (in ">=" form) of row id, into a dense n-vector.
struct RowView {
  const qp_problem *p;
  const qp_solver *s;
  bool is_eq(int id) const { return id < p->meq; }
  // d = J^T n for row id
  void jt_times_normal(const Mat &J, int id, Vec &d) const {
    const int n = p->n;
    if (is_eq(id)) {
      d.setZero(n);
      const double sg = s->eq_sign[id];
      const double *row = p->Aeq + static_cast<long>(id) * n;
      for (int i = 0; i < n; i++) {
        const double a = sg * row[i];
        if (a != 0.0)
          d.noalias() += a * J.row(i).transpose().head(n);
      }
    } else {
      const qp_row &rw = p->rows[id - p->meq];
      const int b = 3 * rw.block;
      d = -(rw.a[0] * J.row(b) + rw.a[1] * J.row(b + 1) + rw.a[2] * J.row(b + 2)).transpose();
    }
  }
  double slack(int id, const Vec &x) const {
    if (is_eq(id)) {
      const double *row = p->Aeq + static_cast<long>(id) * p->n;
      double v = 0.0;
      for (int i = 0; i < p->n; i++)
        v += row[i] * x[i];
      return s->eq_sign[id] * (v - p->beq[id]);
    }
    const qp_row &rw = p->rows[id - p->meq];
    const int b = 3 * rw.block;
    return rw.ub - (rw.a[0] * x[b] + rw.a[1] * x[b + 1] + rw.a[2] * x[b + 2]);
  }
  double bound_scale(int id) const {
    return 1.0 + std::fabs(is_eq(id) ? p->beq[id] : p->rows[id - p->meq].ub);
  }
};

// Rotates columns (k, k+1) of J with (c, s): col_k' = c col_k + s col_k+1.
inline void rotate_columns(Mat &J, int k, double c, double s)
{
  for (int i = 0; i < J.rows(); i++) {
    const double a = J(i, k), b = J(i, k + 1);
    J(i, k) = c * a + s * b;
    J(i, k + 1) = -s * a + c * b;
  }
}

// Appends row id with d = J^T n: rotates d[q+1..] to zero, updating J, then
// sets R's new column.
void add_constraint(qp_solver *s, int n, int id)
{
  Vec &d = s->d;
  for (int k = n - 1; k > s->q; k--) {
    const double a = d[k - 1], b = d[k];
    if (b == 0.0)
      continue;
    const double h = std::hypot(a, b);
    const double c = a / h, sn = b / h;
    d[k - 1] = h;
    d[k] = 0.0;
    rotate_columns(s->J, k - 1, c, sn);
  }
  for (int i = 0; i <= s->q; i++)
    s->R(i, s->q) = d[i];
  for (int i = s->q + 1; i < n; i++)
    s->R(i, s->q) = 0.0;
  s->active[s->q] = id;
  s->q++;
}

// Removes the active row at position l, re-triangularising R and rotating J.
void drop_constraint(qp_solver *s, const qp_problem *p, int l)
{
  const int q = s->q;
  if (s->active[l] >= p->meq)
    s->is_active[s->active[l] - p->meq] = 0;
  for (int j = l; j < q - 1; j++) {
    s->active[j] = s->active[j + 1];
    s->u[j] = s->u[j + 1];
    for (int i = 0; i < q; i++)
      s->R(i, j) = s->R(i, j + 1);
  }
  for (int j = l; j < q - 1; j++) {
    const double a = s->R(j, j), b = s->R(j + 1, j);
    if (b == 0.0)
      continue;
    const double h = std::hypot(a, b);
    const double c = a / h, sn = b / h;
    for (int k = j; k < q - 1; k++) {
      const double r1 = s->R(j, k), r2 = s->R(j + 1, k);
      s->R(j, k) = c * r1 + sn * r2;
      s->R(j + 1, k) = -sn * r1 + c * r2;
    }
    rotate_columns(s->J, j, c, sn);
  }
  s->q = q - 1;
}

// z = J2 d2, r = R^-1 d1 for the current d. Returns |d2|^2 (= z . n).
double step_directions(qp_solver *s, int n)
{
  const int q = s->q;
  s->z.setZero(n);
  double dd2 = 0.0;
  for (int k = q; k < n; k++) {
    s->z.noalias() += s->d[k] * s->J.col(k).head(n);
    dd2 += s->d[k] * s->d[k];
  }
  for (int i = q - 1; i >= 0; i--) {
    double v = s->d[i];
    for (int k = i + 1; k < q; k++)
      v -= s->R(i, k) * s->r[k];
    s->r[i] = v / s->R(i, i);
  }
  return dd2;
}

// The warm path: take the previous active set as equalities and solve that
// equality-constrained QP directly (range space: with C the active rows,
// x = x0 + H^-1 C^T lam, (C H^-1 C^T) lam = b - C x0, H^-1 = J J^T). If
// every other row holds and every active inequality's multiplier has the
// right sign, x is the optimum and no iteration is needed; otherwise the
// caller runs the dual method. Returns true on success (x in s->xw).
// The warm rows marked active; false if one is out of range or listed twice.
bool mark_warm_rows(qp_solver *s, const qp_problem *p, const qp_active_set *warm)
{
  for (int a = 0; a < warm->count; a++) {
    const int r = warm->rows[a];
    if (r < 0 || r >= p->nineq || s->is_active[r])
      return false;
    s->is_active[r] = 1;
  }
  return true;
}

// M = C J for the active rows C (the equalities, then the warm rows), and
// in s->lam their right-hand side less C x0 (computed from C directly, for
// accuracy).
void active_rows(qp_solver *s, const qp_problem *p, const qp_active_set *warm, bool identity_h, int m)
{
  const int n = p->n, meq = p->meq;
  auto &M = s->M;
  M.setZero(m, n);
  Vec &b = s->lam;
  b.resize(m);
  for (int e = 0; e < meq; e++) {
    const double *row = p->Aeq + static_cast<long>(e) * n;
    double cx = 0.0;
    for (int i = 0; i < n; i++) {
      cx += row[i] * s->x[i];
      if (identity_h)
        M(e, i) = row[i];
      else if (row[i] != 0.0)
        for (int k = 0; k < n; k++)
          M(e, k) += row[i] * s->J(i, k);
    }
    b[e] = p->beq[e] - cx;
  }
  for (int a = 0; a < warm->count; a++) {
    const qp_row &rw = p->rows[warm->rows[a]];
    const int c = 3 * rw.block, i = meq + a;
    if (identity_h) {
      M(i, c) = rw.a[0]; M(i, c + 1) = rw.a[1]; M(i, c + 2) = rw.a[2];
    } else {
      for (int k = 0; k < n; k++)
        M(i, k) = rw.a[0] * s->J(c, k) + rw.a[1] * s->J(c + 1, k) + rw.a[2] * s->J(c + 2, k);
    }
    b[i] = rw.ub - (rw.a[0] * s->x[c] + rw.a[1] * s->x[c + 1] + rw.a[2] * s->x[c + 2]);
  }
}

// S = M M^T (= C H^-1 C^T); with H = I from the structure: a block row
// touches 3 variables, two of different blocks are orthogonal.
void active_gram(qp_solver *s, const qp_problem *p, const qp_active_set *warm, bool identity_h, int m)
{
  const int n = p->n, meq = p->meq;
  const auto &M = s->M;
  s->S.resize(m, m);
  if (!identity_h) {
    s->S.noalias() = M.topLeftCorner(m, n).lazyProduct(M.topLeftCorner(m, n).transpose());
    return;
  }
  for (int i = 0; i < meq; i++)
    for (int j = 0; j <= i; j++) {
      double v = 0.0;
      for (int k = 0; k < n; k++)
        v += M(i, k) * M(j, k);
      s->S(i, j) = s->S(j, i) = v;
    }
  for (int a = 0; a < warm->count; a++) {
    const qp_row &ra = p->rows[warm->rows[a]];
    const int ca = 3 * ra.block, i = meq + a;
    for (int e = 0; e < meq; e++) {
      const double v = M(e, ca) * ra.a[0] + M(e, ca + 1) * ra.a[1] + M(e, ca + 2) * ra.a[2];
      s->S(i, e) = s->S(e, i) = v;
    }
    for (int b2 = 0; b2 <= a; b2++) {
      const qp_row &rb = p->rows[warm->rows[b2]];
      const double v = rb.block != ra.block ? 0.0 : ra.a[0] * rb.a[0] + ra.a[1] * rb.a[1] + ra.a[2] * rb.a[2];
      s->S(i, meq + b2) = s->S(meq + b2, i) = v;
    }
  }
}

// S's Cholesky factor, refused when badly conditioned (a dependent active
// set makes S singular in all but rounding: the dual method sorts it out).
bool factor_gram(qp_solver *s, int m)
{
  s->llt.compute(s->S);
  if (s->llt.info() != Eigen::Success)
    return false;
  const auto &L = s->llt.matrixLLT();
  double dmin = INFINITY, dmax = 0.0;
  for (int i = 0; i < m; i++) {
    dmin = std::fmin(dmin, std::fabs(L(i, i)));
    dmax = std::fmax(dmax, std::fabs(L(i, i)));
  }
  return dmin > 1e-7 * dmax;
}

// x = x0 + J M^T lam into s->xw (lam in s->lam).
void step_from_multipliers(qp_solver *s, const qp_problem *p, bool identity_h, int m)
{
  const int n = p->n;
  const auto &M = s->M;
  const Vec &lam = s->lam;
  Vec &t = s->d;
  for (int k = 0; k < n; k++) {
    double v = 0.0;
    for (int i = 0; i < m; i++)
      v += M(i, k) * lam[i];
    t[k] = v;
  }
  Vec &x = s->xw;
  x.resize(n);
  for (int i = 0; i < n; i++) {
    double v = s->x[i];
    if (identity_h) {
      v += t[i];
    } else {
      for (int k = 0; k < n; k++)
        v += s->J(i, k) * t[k];
    }
    x[i] = v;
  }
}

// The warm solution is the optimum: every active inequality's multiplier
// has the right sign (a . x <= ub active means H x + g = -mu a, mu >= 0,
// i.e. lam = -mu <= 0) and every row left out holds.
bool warm_optimal(const qp_solver *s, const qp_problem *p, const qp_active_set *warm)
{
  const Vec &lam = s->lam, &x = s->xw;
  for (int a = 0; a < warm->count; a++)
    if (lam[p->meq + a] > 1e-9 * (1.0 + std::fabs(lam[p->meq + a])))
      return false;
  for (int r = 0; r < p->nineq; r++) {
    if (s->is_active[r])
      continue;
    const qp_row &rw = p->rows[r];
    const int c = 3 * rw.block;
    const double slack = rw.ub - (rw.a[0] * x[c] + rw.a[1] * x[c + 1] + rw.a[2] * x[c + 2]);
    if (slack < -kFeasTol * (1.0 + std::fabs(rw.ub)))
      return false;
  }
  return true;
}

bool solve_on_active_set(qp_solver *s, const qp_problem *p, const qp_active_set *warm,
                         bool identity_h)
{
  const int m = p->meq + warm->count;
  if (m <= 0 || m > p->n || !mark_warm_rows(s, p, warm))
    return false;
  active_rows(s, p, warm, identity_h, m);
  active_gram(s, p, warm, identity_h, m);
  if (!factor_gram(s, m))
    return false;
  s->llt.solveInPlace(s->lam);
  step_from_multipliers(s, p, identity_h, m);
  return warm_optimal(s, p, warm);
}

// 1/2 x^T H x + g^T x (loops: a Map product would allocate a temporary)
double objective_at(const qp_problem *p, const Vec &x)
{
  const int n = p->n;
  double obj = 0.0;
  for (int i = 0; i < n; i++) {
    double hx = x[i];
    if (!p->h_identity) {
      hx = 0.0;
      for (int k = 0; k < n; k++)
        hx += p->H[k * n + i] * x[k];
    }
    obj += x[i] * (0.5 * hx + p->g[i]);
  }
  return obj;
}

// NaN and Inf survive a sum of absolute values (which cannot cancel), so
// one test at the end finds them: the input check costs an add an element.
bool all_finite(const double *v, long count)
{
  double sum = 0.0;
  for (long i = 0; i < count; i++)
    sum += std::fabs(v[i]);
  return std::isfinite(sum);
}

// Initial J = L^-T from H = L L^T. Returns false if H is not positive definite.
bool factor_hessian(qp_solver *s, const qp_problem *p, bool *identity_out)
{
  const int n = p->n;
  // Q = I (the paper's objective) is common: then J = I, no factorisation.
  *identity_out = p->h_identity != 0;
  if (p->h_identity)
    return true;   // J = I, set only if the dual method runs (the warm path needs none)
  ConstMatMap H(p->H, n, n);
  Mat L(n, n);
  L.setZero();
  // Cholesky by hand (fixed-capacity storage; Eigen's LLT would be as good,
  // this keeps the zero blocks of a block-diagonal H cheap).
  for (int j = 0; j < n; j++) {
    double v = H(j, j);
    for (int k = 0; k < j; k++)
      v -= L(j, k) * L(j, k);
    if (!(v > 0.0) || !std::isfinite(v))
      return false;
    const double ljj = std::sqrt(v);
    L(j, j) = ljj;
    for (int i = j + 1; i < n; i++) {
      double w = H(i, j);
      for (int k = 0; k < j; k++)
        w -= L(i, k) * L(j, k);
      L(i, j) = w / ljj;
    }
  }
  // J = L^-T, i.e. J^T = L^-1: solve L X = I column by column.
  s->J.setZero(n, n);
  for (int c = 0; c < n; c++) {
    for (int i = c; i < n; i++) {
      double v = i == c ? 1.0 : 0.0;
      for (int k = c; k < i; k++)
        v -= L(i, k) * s->J(c, k);
      s->J(c, i) = v / L(i, i);   // X(i, c) stored transposed
    }
  }
  return true;
}

// The caller's problem has sane sizes and pointers (x is not written
// when it has not: its size is unknown).
bool sizes_ok(const qp_solver *s, const qp_problem *p, const double *x_out)
{
  const int n = p ? p->n : 0;
  return s && p && x_out && n >= 1 && n <= QP_MAX_N && n % 3 == 0 && p->meq >= 0 &&
         p->meq <= QP_MAX_EQ && p->nineq >= 0 && p->nineq <= QP_MAX_INEQ &&
         (p->H || p->h_identity) && p->g && (p->meq == 0 || (p->Aeq && p->beq)) &&
         (p->nineq == 0 || p->rows);
}

// Every number of the problem is finite and every row's block is inside x.
bool values_ok(const qp_problem *p, int n)
{
  if ((!p->h_identity && !all_finite(p->H, static_cast<long>(n) * n)) || !all_finite(p->g, n) ||
      (p->meq && (!all_finite(p->Aeq, static_cast<long>(p->meq) * n) ||
                  !all_finite(p->beq, p->meq))))
    return false;
  double sum = 0.0;
  bool blocks_ok = true;
  for (int i = 0; i < p->nineq; i++) {
    const qp_row &rw = p->rows[i];
    blocks_ok &= rw.block >= 0 && 3 * rw.block + 2 < n;
    sum += std::fabs(rw.a[0]) + std::fabs(rw.a[1]) + std::fabs(rw.a[2]) + std::fabs(rw.ub);
  }
  return blocks_ok && std::isfinite(sum);
}

// The unconstrained minimum x = -H^-1 g = -J J^T g (explicit loops: a
// product with a Map of dynamic size would allocate its temporary on the
// heap).
void unconstrained_minimum(qp_solver *s, const qp_problem *p, int n, bool identity_h)
{
  s->x.resize(n);
  s->d.resize(n);
  s->z.resize(n);
  if (identity_h) {
    for (int i = 0; i < n; i++)
      s->x[i] = -p->g[i];
    return;
  }
  for (int k = 0; k < n; k++) {
    double jg = 0.0;
    for (int i = 0; i < n; i++)
      jg += s->J(i, k) * p->g[i];
    s->d[k] = jg;
  }
  for (int i = 0; i < n; i++) {
    double v = 0.0;
    for (int k = 0; k < n; k++)
      v += s->J(i, k) * s->d[k];
    s->x[i] = -v;
  }
}

// The warm set, solved on its own: if it is optimal, the answer (x_out,
// info; the set stays as it is) and true.
bool finish_warm(qp_solver *s, const qp_problem *p, qp_active_set *warm, bool identity_h, double *x_out,
                 qp_info *info)
{
  if (!solve_on_active_set(s, p, warm, identity_h))
    return false;
  warm->known = 1;
  s->x = s->xw;
  info->eq_rank = p->meq;
  s->q = 0;
  for (int i = 0; i < p->n; i++)
    x_out[i] = s->x[i];
  info->objective = objective_at(p, s->x);
  info->status = QP_OK;
  return true;
}

// Where the dual method stands in choosing rows: the next equality, the
// next warm row.
struct pick_state {
  int next_eq, warm_pos;
};

// Step 1: the next row to add, with its slack in *sp: equalities first
// (each flipped to be "violated"), then the warm rows still violated, then
// the most violated row (scaled by its bound). -1: every row satisfied.
// (always inlined, as step_to_row: the dual loop's two steps, split for
// reading; out of line they cost the six-leg cold solve 2-3 % in
// hexforce-bench, inlined nothing against the unsplit loop)
[[gnu::always_inline]] inline int choose_row(qp_solver *s, const qp_problem *p, const RowView &rows,
                                             const qp_active_set *warm, bool warm_usable, pick_state *ps,
                                             double *sp)
{
  const int meq = p->meq;
  if (ps->next_eq < meq) {
    const int id = ps->next_eq++;
    s->eq_sign[id] = 1.0;
    double v = rows.slack(id, s->x);
    if (v > 0.0) {
      s->eq_sign[id] = -1.0;
      v = -v;
    }
    *sp = v;
    return id;
  }
  for (int i = 0; i < p->nineq; i++)
    s->slack[i] = s->is_active[i] ? 0.0 : rows.slack(meq + i, s->x);
  while (warm_usable && ps->warm_pos < warm->count) {
    const int r = warm->rows[ps->warm_pos++];
    if (r >= 0 && r < p->nineq && !s->is_active[r] && s->slack[r] < -kFeasTol * rows.bound_scale(meq + r)) {
      *sp = s->slack[r];
      return meq + r;
    }
  }
  int pid = -1;
  double worst = 0.0;
  for (int i = 0; i < p->nineq; i++) {
    if (s->is_active[i])
      continue;
    const double scaled = s->slack[i] / rows.bound_scale(meq + i);
    if (scaled < -kFeasTol && scaled < worst) {
      worst = scaled;
      pid = meq + i;
      *sp = s->slack[i];
    }
  }
  return pid;
}

// A row whose normal depends on the active rows' and that no active
// inequality can make room for: an equality consistent with them is
// skipped (QP_OK), an inconsistent one is degenerate, an inequality is
// infeasible (its row named).
qp_status dependent_row(const qp_solver *s, const qp_problem *p, const RowView &rows, int pid, double sp,
                        qp_info *info)
{
  const int n = p->n;
  if (!rows.is_eq(pid)) {
    info->binding_row = pid - p->meq;
    return QP_INFEASIBLE;
  }
  double row_l1 = 0.0, x_inf = 0.0;
  for (int i = 0; i < n; i++) {
    row_l1 += std::fabs(p->Aeq[static_cast<long>(pid) * n + i]);
    x_inf = std::fmax(x_inf, std::fabs(s->x[i]));
  }
  const double scale = rows.bound_scale(pid) + x_inf * row_l1;
  return std::fabs(sp) <= kConsistentTol * scale ? QP_OK : QP_DEGENERATE;
}

// Step 2: moves until row pid is active (a full step: it is added) or an
// active row must leave first (a partial, dual step: it is dropped, and
// again). Returns QP_OK once pid is added or skipped, else the status that
// ends the solve.
[[gnu::always_inline]] inline qp_status step_to_row(qp_solver *s, const qp_problem *p, const RowView &rows,
                                                    int pid, double sp, int max_iter, qp_info *info)
{
  const int n = p->n, meq = p->meq;
  double up = 0.0;   // multiplier of row pid
  for (;;) {
    if (++info->iterations > max_iter)
      return QP_MAX_ITER;
    rows.jt_times_normal(s->J, pid, s->d);
    const double dnorm2 = s->d.head(n).squaredNorm();
    const double dd2 = step_directions(s, n);
    const bool dependent = dd2 <= kDependentTol * kDependentTol * dnorm2 || dnorm2 == 0.0;
    // partial (dual) step: the largest t keeping active inequality
    // multipliers >= 0 (equality multipliers are free)
    double t1 = INFINITY;
    int l = -1;
    for (int j = 0; j < s->q; j++) {
      if (s->active[j] < meq)
        continue;
      if (s->r[j] > 0.0) {
        const double tj = s->u[j] / s->r[j];
        if (tj < t1) {
          t1 = tj;
          l = j;
        }
      }
    }
    const double t2 = dependent ? INFINITY : -sp / dd2;
    if (dependent && l < 0)
      return dependent_row(s, p, rows, pid, sp, info);
    const double t = t1 < t2 ? t1 : t2;
    // No finite step (data so large that the slack or the directions
    // overflowed to inf or NaN): stop, rather than drop a row that does
    // not exist. Found by fuzzing the daemon's input.
    if (!std::isfinite(t))
      return QP_DEGENERATE;
    for (int j = 0; j < s->q; j++)
      s->u[j] -= t * s->r[j];
    up += t;
    if (!dependent)
      s->x.noalias() += t * s->z;
    if (t == t2) {
      add_constraint(s, n, pid);
      s->u[s->q - 1] = up;
      if (pid >= meq)
        s->is_active[pid - meq] = 1;
      else
        info->eq_rank++;
      return QP_OK;
    }
    drop_constraint(s, p, l);
    sp = rows.slack(pid, s->x);
  }
}

// The end of a dual solve: x (non-finite entries as 0), the active set for
// the next warm start (known only when optimal), the objective.
qp_status finish(qp_solver *s, const qp_problem *p, double *x_out, qp_active_set *warm, qp_info *info,
                 qp_status status)
{
  for (int i = 0; i < p->n; i++)
    x_out[i] = std::isfinite(s->x[i]) ? s->x[i] : 0.0;
  if (warm) {
    warm->count = 0;
    for (int j = 0; j < s->q; j++)
      if (s->active[j] >= p->meq)
        warm->rows[warm->count++] = s->active[j] - p->meq;
    warm->known = status == QP_OK;
  }
  info->objective = objective_at(p, s->x);
  info->status = status;
  return status;
}

}  // namespace

extern "C" {

qp_solver *QP_Create(void) noexcept
{
  qp_solver *s = new (std::nothrow) qp_solver;
  if (s)
    s->q = 0;
  return s;
}

void QP_Destroy(qp_solver *solver) noexcept
{
  delete solver;
}

qp_status QP_Solve(qp_solver *s, const qp_problem *p, double *x_out, qp_active_set *warm,
                   qp_info *info) noexcept
{
  qp_info local;
  if (!info)
    info = &local;
  info->status = QP_BAD_INPUT;
  info->objective = 0.0;
  info->iterations = 0;
  info->binding_row = -1;
  info->eq_rank = 0;
  // A warm set is trusted only when it says so and has a sane size; any
  // early return below leaves it marked unknown.
  const bool warm_usable = warm && warm->known && warm->count >= 0 && warm->count <= QP_MAX_N;
  if (warm) {
    if (!warm_usable)
      warm->count = 0;
    warm->known = 0;
  }
  if (!sizes_ok(s, p, x_out))
    return QP_BAD_INPUT;
  const int n = p->n;
  for (int i = 0; i < n; i++)
    x_out[i] = 0.0;
  if (!values_ok(p, n))
    return QP_BAD_INPUT;
  bool identity_h = false;
  if (!factor_hessian(s, p, &identity_h)) {
    info->status = QP_NOT_CONVEX;
    return QP_NOT_CONVEX;
  }
  const RowView rows{p, s};
  unconstrained_minimum(s, p, n, identity_h);
  for (int i = 0; i < p->nineq; i++)
    s->is_active[i] = 0;
  if (warm_usable) {
    if (finish_warm(s, p, warm, identity_h, x_out, info))
      return QP_OK;
    for (int i = 0; i < p->nineq; i++)
      s->is_active[i] = 0;
  }
  // the dual method (Goldfarb-Idnani) from the unconstrained minimum
  if (identity_h)
    s->J.setIdentity(n, n);
  s->R.setZero(n, n);
  s->q = 0;
  for (int i = 0; i < p->meq; i++)
    s->eq_sign[i] = 1.0;
  const int max_iter = 10 * (p->meq + p->nineq + n) + 50;
  pick_state ps{0, 0};
  qp_status status = QP_OK;
  for (;;) {
    double sp = 0.0;
    const int pid = choose_row(s, p, rows, warm, warm_usable, &ps, &sp);
    if (pid < 0)
      break;   // every row satisfied: optimal
    status = step_to_row(s, p, rows, pid, sp, max_iter, info);
    if (status != QP_OK)
      break;
  }
  return finish(s, p, x_out, warm, info, status);
}

const char *QP_StatusName(qp_status status) noexcept
{
  switch (status) {
  case QP_OK: return "ok";
  case QP_INFEASIBLE: return "infeasible";
  case QP_DEGENERATE: return "degenerate";
  case QP_NOT_CONVEX: return "not convex";
  case QP_BAD_INPUT: return "bad input";
  case QP_MAX_ITER: return "iteration limit";
  }
  return "?";
}

}  // extern "C"
