/* test_qp.c: the Goldfarb-Idnani solver against brute-force active-set
 * enumeration (an independent exact method on small problems), warm
 * starts, and its failure statuses. */
#include "control/qp.h"

#include <string.h>

#include "problem_gen.h"
#include "test_util.h"

#define N 6
#define MEQ 1
#define ROWS 8

typedef struct {
  double H[N * N], g[N], aeq[MEQ * N], beq[MEQ];
  qp_row rows[ROWS];
} small_qp;

static void random_qp(pg_rng *rng, small_qp *p)
{
  double m[N][N], x0[N];
  for (int i = 0; i < N; i++)
    for (int k = 0; k < N; k++)
      m[i][k] = PG_Uniform(rng, -1, 1);
  for (int i = 0; i < N; i++)
    for (int k = 0; k < N; k++) {
      double v = i == k ? 0.5 : 0.0;
      for (int r = 0; r < N; r++)
        v += m[r][i] * m[r][k];
      p->H[k * N + i] = v;
    }
  for (int i = 0; i < N; i++) {
    p->g[i] = PG_Uniform(rng, -5, 5);
    x0[i] = PG_Uniform(rng, -1, 1);
  }
  for (int e = 0; e < MEQ; e++) {
    double v = 0.0;
    for (int i = 0; i < N; i++) {
      p->aeq[e * N + i] = PG_Uniform(rng, -1, 1);
      v += p->aeq[e * N + i] * x0[i];
    }
    p->beq[e] = v;
  }
  for (int r = 0; r < ROWS; r++) {
    qp_row *w = &p->rows[r];
    w->block = r % 2;
    double v = 0.0;
    for (int c = 0; c < 3; c++) {
      w->a[c] = PG_Uniform(rng, -1, 1);
      v += w->a[c] * x0[3 * w->block + c];
    }
    w->ub = v + PG_Uniform(rng, 0.0, 0.5);   /* x0 is feasible */
  }
}

/* Solves the square system a z = b (size k) by Gaussian elimination with
 * partial pivoting; returns 0 if singular. */
static int gauss(double a[16][16], double b[16], int k)
{
  for (int c = 0; c < k; c++) {
    int piv = c;
    for (int r = c + 1; r < k; r++)
      if (fabs(a[r][c]) > fabs(a[piv][c]))
        piv = r;
    if (fabs(a[piv][c]) < 1e-12)
      return 0;
    for (int x = 0; x < k; x++) {
      const double t = a[c][x]; a[c][x] = a[piv][x]; a[piv][x] = t;
    }
    const double t = b[c]; b[c] = b[piv]; b[piv] = t;
    for (int r = 0; r < k; r++) {
      if (r == c)
        continue;
      const double f = a[r][c] / a[c][c];
      for (int x = c; x < k; x++)
        a[r][x] -= f * a[c][x];
      b[r] -= f * b[c];
    }
  }
  for (int c = 0; c < k; c++)
    b[c] /= a[c][c];
  return 1;
}

static double objective(const small_qp *p, const double *x)
{
  double v = 0.0;
  for (int i = 0; i < N; i++) {
    v += p->g[i] * x[i];
    for (int k = 0; k < N; k++)
      v += 0.5 * x[i] * p->H[k * N + i] * x[k];
  }
  return v;
}

/* Minimum over every active set of the equality-constrained minimum that is
 * feasible: the exact optimum of a strictly convex QP. */
static int brute_force(const small_qp *p, double best_x[N])
{
  double best = INFINITY;
  for (unsigned mask = 0; mask < (1u << ROWS); mask++) {
    const int act = __builtin_popcount(mask);
    if (act + MEQ > N)
      continue;
    const int k = N + MEQ + act;
    double a[16][16], b[16];
    memset(a, 0, sizeof a);
    for (int i = 0; i < N; i++) {
      for (int c = 0; c < N; c++)
        a[i][c] = p->H[c * N + i];
      b[i] = -p->g[i];
    }
    int row = N;
    for (int e = 0; e < MEQ; e++, row++) {
      for (int i = 0; i < N; i++)
        a[row][i] = a[i][row] = p->aeq[e * N + i];
      b[row] = p->beq[e];
    }
    for (int r = 0; r < ROWS; r++) {
      if (!(mask & (1u << r)))
        continue;
      for (int c = 0; c < 3; c++)
        a[row][3 * p->rows[r].block + c] = a[3 * p->rows[r].block + c][row] = p->rows[r].a[c];
      b[row++] = p->rows[r].ub;
    }
    if (!gauss(a, b, k))
      continue;
    int feasible = 1;
    for (int r = 0; r < ROWS && feasible; r++) {
      const qp_row *w = &p->rows[r];
      const double v = w->a[0] * b[3 * w->block] + w->a[1] * b[3 * w->block + 1] +
                       w->a[2] * b[3 * w->block + 2];
      feasible = v <= w->ub + 1e-9;
    }
    if (!feasible)
      continue;
    const double f = objective(p, b);
    if (f < best) {
      best = f;
      memcpy(best_x, b, sizeof(double) * N);
    }
  }
  return isfinite(best);
}

static qp_solver *solver;
static void setup(void) { solver = QP_Create(); ck_assert_ptr_nonnull(solver); }
static void teardown(void) { QP_Destroy(solver); }

START_TEST(matches_brute_force)
{
  pg_rng rng;
  PG_Seed(&rng, 11);
  int active_seen = 0, direct = 0;
  for (int n = 0; n < 400; n++) {
    small_qp p;
    random_qp(&rng, &p);
    /* every other problem with H = I, solved on the identity path */
    const int identity = n % 2;
    if (identity)
      for (int i = 0; i < N * N; i++)
        p.H[i] = i % (N + 1) == 0 ? 1.0 : 0.0;
    qp_problem qp = {N, MEQ, identity ? NULL : p.H, p.g, p.aeq, p.beq, ROWS, p.rows, identity};
    double x[N], xb[N];
    qp_info info;
    qp_active_set warm = {0, 0, {0}};
    ck_assert_int_eq(QP_Solve(solver, &qp, x, &warm, &info), QP_OK);
    ck_assert(brute_force(&p, xb));
    for (int i = 0; i < N; i++)
      ck_assert_double_eq_tol(x[i], xb[i], 1e-8);
    ck_assert_double_eq_tol(info.objective, objective(&p, x), 1e-9 * (1 + fabs(info.objective)));
    active_seen += warm.count > 0;
    /* warm start from the solution's own active set: same answer */
    double xw[N];
    ck_assert(warm.known);
    ck_assert_int_eq(QP_Solve(solver, &qp, xw, &warm, &info), QP_OK);
    for (int i = 0; i < N; i++)
      ck_assert_double_eq_tol(xw[i], x[i], 1e-10);
    direct += info.iterations == 0;   /* solved on the active set directly */
    /* and from a wrong active set: still the same answer */
    qp_active_set wrong = {1, 3, {0, 1, 2}};
    ck_assert_int_eq(QP_Solve(solver, &qp, xw, &wrong, &info), QP_OK);
    for (int i = 0; i < N; i++)
      ck_assert_double_eq_tol(xw[i], x[i], 1e-8);
  }
  ck_assert_int_gt(active_seen, 200);   /* the inequalities mattered */
  ck_assert_int_gt(direct, 390);        /* the warm path took nearly all */
}
END_TEST

START_TEST(infeasible_rows)
{
  const double H[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, g[3] = {0, 0, 0};
  const qp_row rows[2] = {{0, {1, 0, 0}, -1.0}, {0, {-1, 0, 0}, -1.0}};   /* x <= -1, x >= 1 */
  qp_problem qp = {3, 0, H, g, NULL, NULL, 2, rows, 0};
  double x[3];
  qp_info info;
  ck_assert_int_eq(QP_Solve(solver, &qp, x, NULL, &info), QP_INFEASIBLE);
  ck_assert_int_ge(info.binding_row, 0);
  ck_assert(TU_AllFinite(x, 3));
}
END_TEST

START_TEST(dependent_equalities)
{
  const double H[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, g[3] = {0, 0, 0};
  double aeq[6] = {1, 1, 0, 2, 2, 0}, beq[2] = {1, 2};   /* consistent duplicate */
  qp_problem qp = {3, 2, H, g, aeq, beq, 0, NULL, 0};
  double x[3];
  qp_info info;
  ck_assert_int_eq(QP_Solve(solver, &qp, x, NULL, &info), QP_OK);
  ck_assert_int_eq(info.eq_rank, 1);
  ck_assert_double_eq_tol(x[0], 0.5, 1e-12);
  ck_assert_double_eq_tol(x[1], 0.5, 1e-12);
  beq[1] = 3;   /* inconsistent */
  ck_assert_int_eq(QP_Solve(solver, &qp, x, NULL, &info), QP_DEGENERATE);
  ck_assert(TU_AllFinite(x, 3));
}
END_TEST

START_TEST(bad_inputs)
{
  double H[9] = {1, 0, 0, 0, -1, 0, 0, 0, 1}, g[3] = {0, 0, 0};
  qp_problem qp = {3, 0, H, g, NULL, NULL, 0, NULL, 0};
  double x[QP_MAX_N];
  ck_assert_int_eq(QP_Solve(solver, &qp, x, NULL, NULL), QP_NOT_CONVEX);
  H[4] = 1;
  g[1] = NAN;
  for (int i = 0; i < 3; i++)
    x[i] = 7.0;
  ck_assert_int_eq(QP_Solve(solver, &qp, x, NULL, NULL), QP_BAD_INPUT);
  for (int i = 0; i < 3; i++)   /* sizes known: x is zeroed, not left as it was */
    ck_assert_double_eq(x[i], 0.0);
  g[1] = 0;
  qp.n = 4;   /* not a multiple of 3 */
  ck_assert_int_eq(QP_Solve(solver, &qp, x, NULL, NULL), QP_BAD_INPUT);
  qp.n = 0;   /* no unknowns: a multiple of 3, and still nothing to solve */
  ck_assert_int_eq(QP_Solve(solver, &qp, x, NULL, NULL), QP_BAD_INPUT);
  qp.n = -3;
  ck_assert_int_eq(QP_Solve(solver, &qp, x, NULL, NULL), QP_BAD_INPUT);
  qp.n = 3;
  const qp_row bad_block = {1, {1, 0, 0}, 0.0};   /* block 1 of a 3-variable problem */
  qp.nineq = 1;
  qp.rows = &bad_block;
  ck_assert_int_eq(QP_Solve(solver, &qp, x, NULL, NULL), QP_BAD_INPUT);
  /* a row whose coefficients are finite but whose size overflows (its
   * products and norms would be inf, then NaN, inside the solver) */
  const qp_row huge[3] = {{0, {1e308, 1e308, 0}, 1.0}, {0, {1e308, 0, 1e308}, 1.0},
                          {0, {0, 1e308, 1e308}, 1.0}};
  for (int r = 0; r < 3; r++) {
    qp.rows = &huge[r];
    ck_assert_int_eq(QP_Solve(solver, &qp, x, NULL, NULL), QP_BAD_INPUT);
  }
}
END_TEST

int main(void)
{
  Suite *s = suite_create("qp");
  TCase *tc = tcase_create("core");
  tcase_add_checked_fixture(tc, setup, teardown);
  tcase_set_timeout(tc, 120);
  tcase_add_test(tc, matches_brute_force);
  tcase_add_test(tc, infeasible_rows);
  tcase_add_test(tc, dependent_equalities);
  tcase_add_test(tc, bad_inputs);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
