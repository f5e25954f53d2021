/* test_reduced.c: the paper's scalar method against the general QP solver
 * on the same reduced constraints, and its special cases. */
#include "control/reduced.h"

#include <math.h>
#include <string.h>

#include "control/qp.h"
#include "problem_gen.h"
#include "test_util.h"

static hf_robot robot;
static double jac[HF_LEGS][3][3];

static void setup(void) { TU_Ak80Robot(&robot); }

/* A reduced problem for the stance tripod of pb, Q = I, p = 0. */
static int make_reduced(const fd_problem *pb, red_problem *rp)
{
  double q[HF_LEGS][3];
  kin_status st[HF_LEGS];
  int bad[HF_LEGS];
  if (KIN_InverseAll(&robot, pb->feet, q, jac, st, bad) != 0)
    return -1;
  memset(rp, 0, sizeof *rp);
  int a = 0;
  for (int j = 0; j < HF_LEGS; j++) {
    if (pb->mode[j] != HF_MODE_STANCE)
      continue;
    memcpy(rp->feet[a], pb->feet[j], sizeof rp->feet[a]);
    rp->jac[a] = (const double (*)[3])jac[j];
    for (int i = 0; i < 3; i++) {
      rp->tau_max[a][i] = robot.leg[j].tau_max[i];
      rp->q[a][i][i] = 1.0;
    }
    rp->leg_id[a] = j + 1;
    a++;
  }
  for (int i = 0; i < 6; i++) {
    rp->w[i] = -pb->load[i];
    rp->w_scale = fmax(rp->w_scale, fabs(rp->w[i]));
  }
  rp->mu = robot.mu;
  return 0;
}

/* The general QP on the literal 9 x 9 form of eq. 12 (RED_BuildConstraints,
 * Q = I) must find the forces the scalar method found. */
static void expect_literal_form_agrees(qp_solver *qs, const red_problem *rp, const red_result *rr)
{
  double aeq[9][9], beq[9], ain[27][9], bin[27];
  const int m = RED_BuildConstraints(rp, aeq, beq, ain, bin);
  ck_assert_int_ge(m, 24);
  qp_row rows[27];
  for (int i = 0; i < m; i++) {
    int block = -1;
    for (int c = 0; c < 9; c++)
      if (ain[i][c] != 0.0)
        block = c / 3;
    ck_assert_int_ge(block, 0);
    rows[i] = (qp_row){block, {ain[i][3 * block], ain[i][3 * block + 1], ain[i][3 * block + 2]}, bin[i]};
  }
  double H[81] = {0}, g[9] = {0}, x[9];
  for (int i = 0; i < 9; i++)
    H[i * 9 + i] = 1.0;
  /* all 9 equality rows, the redundant one included: the solver must
   * find it dependent and consistent */
  qp_problem qp = {9, 9, H, g, &aeq[0][0], beq, m, rows, 0};
  qp_info info;
  ck_assert_int_eq(QP_Solve(qs, &qp, x, NULL, &info), QP_OK);
  ck_assert_int_eq(info.eq_rank, 8);
  for (int a = 0; a < 3; a++)
    for (int c = 0; c < 3; c++)
      ck_assert_double_eq_tol(rr->forces[a][c], x[3 * a + c], 1e-9);
}

START_TEST(scalar_equals_general_solver)
{
  pg_rng rng;
  PG_Seed(&rng, 21);
  qp_solver *qs = QP_Create();
  int compared = 0;
  for (int n = 0; n < 3000; n++) {
    fd_problem pb;
    red_problem rp;
    PG_Random(&rng, &robot, NULL, PG_TRIPOD, &pb);
    if (make_reduced(&pb, &rp) != 0)
      continue;
    red_result rr;
    if (RED_Solve(&rp, &rr) != FD_OK)
      continue;
    expect_literal_form_agrees(qs, &rp, &rr);
    /* x is the unknown the reduction left free, as reported */
    ck_assert(rr.free_var >= 0 && rr.free_var < 9);
    ck_assert_double_eq_tol(rr.forces[rr.free_var / 3][rr.free_var % 3], rr.x, 1e-9 * (1 + fabs(rr.x)));
    compared++;
  }
  QP_Destroy(qs);
  ck_assert_int_gt(compared, 1000);
}
END_TEST

static void paper_tripod(fd_problem *pb)
{
  memset(pb, 0, sizeof *pb);
  for (int j = 0; j < HF_LEGS; j++) {
    const hf_leg_model *m = &robot.leg[j];
    pb->feet[j][0] = m->hip[0] + 0.1 * cos(m->yaw);
    pb->feet[j][1] = m->hip[1] + 0.1 * sin(m->yaw);
    pb->feet[j][2] = -0.35;
    pb->mode[j] = j < 3 ? HF_MODE_STANCE : HF_MODE_SWING;
  }
  const double load[6] = {-5, 10, -250, 3, 1, 2};
  memcpy(pb->load, load, sizeof load);
}

/* The reduced problem of the paper's tripod and load. */
static void paper_reduced(red_problem *rp)
{
  fd_problem pb;
  paper_tripod(&pb);
  ck_assert_int_eq(make_reduced(&pb, rp), 0);
}

START_TEST(zero_wrench_carries_nothing)
{
  red_problem rp;
  paper_reduced(&rp);
  memset(rp.w, 0, sizeof rp.w);
  rp.w[2] = 1e-12;   /* delta = 1 up to rounding */
  red_result rr;
  ck_assert_int_eq(RED_Solve(&rp, &rr), FD_OK);
  for (int a = 0; a < 3; a++)
    for (int c = 0; c < 3; c++)
      ck_assert_double_eq(rr.forces[a][c], 0.0);
}
END_TEST

/* The lateral friction rows of the literal form, each side where it binds:
 * a sideways load on the paper tripod, strong motors, until some foot has
 * |f_y| = mu* f_z; the general QP on the literal rows must agree there (a
 * row missing from RED_BuildConstraints would let it find a smaller norm). */
START_TEST(literal_form_agrees_where_friction_binds)
{
  qp_solver *qs = QP_Create();
  for (int side = -1; side <= 1; side += 2) {
    int bound = 0;
    for (double fy = 0.0; fy <= 200.0 && !bound; fy += 2.0) {
      fd_problem pb;
      red_problem rp;
      paper_tripod(&pb);
      pb.load[0] = pb.load[3] = pb.load[4] = pb.load[5] = 0.0;
      pb.load[1] = side * fy;
      ck_assert_int_eq(make_reduced(&pb, &rp), 0);
      for (int a = 0; a < 3; a++)
        for (int i = 0; i < 3; i++)
          rp.tau_max[a][i] = 80.0;   /* friction binds before a torque does */
      red_result rr;
      if (RED_Solve(&rp, &rr) != FD_OK)
        break;
      for (int a = 0; a < 3; a++) {
        const double fz = rr.forces[a][2];
        if (fz > 1.0 && fabs(fabs(rr.forces[a][1]) - rr.mu_star * fz) < 1e-6 * (1 + fz) &&
            (rr.forces[a][1] > 0) == (side < 0)) {
          bound = 1;
          expect_literal_form_agrees(qs, &rp, &rr);
        }
      }
    }
    ck_assert_msg(bound, "the %s side of the lateral friction never bound", side < 0 ? "-y" : "+y");
  }
  QP_Destroy(qs);
}
END_TEST

/* A flat objective along the free direction (Q = 0, a linear term only):
 * the solution sits at the end of [b1, b2] the linear term favours, so
 * with the term's sign flipped it moves to the other end, and each is no
 * worse for its own term than the other. */
START_TEST(flat_objective_takes_the_favoured_end)
{
  red_problem rp;
  paper_reduced(&rp);
  memset(rp.q, 0, sizeof rp.q);
  const double p[9] = {0.3, -0.2, 1.0, -0.5, 0.1, 0.7, 0.2, 0.4, -1.1};
  red_result plus, minus;
  memcpy(rp.p, p, sizeof p);
  ck_assert_int_eq(RED_Solve(&rp, &plus), FD_OK);
  for (int i = 0; i < 9; i++)
    rp.p[i] = -p[i];
  ck_assert_int_eq(RED_Solve(&rp, &minus), FD_OK);
  ck_assert_double_lt(plus.b1, plus.b2);
  double lin_plus = 0, lin_minus = 0;
  for (int a = 0; a < 3; a++)
    for (int c = 0; c < 3; c++) {
      lin_plus += p[3 * a + c] * plus.forces[a][c];
      lin_minus += p[3 * a + c] * minus.forces[a][c];
    }
  ck_assert(plus.x == plus.b1 || plus.x == plus.b2);
  ck_assert(minus.x == minus.b1 || minus.x == minus.b2);
  ck_assert_double_ne(plus.x, minus.x);
  ck_assert_double_lt(lin_plus, lin_minus);   /* p . G is lower where p put it */
}
END_TEST

/* Which unknown the reduction leaves free follows from the feet: on flat
 * ground it is an f_y; with foot 3 right above foot 1 its f_z has no
 * moment arm about foot 1 and is the one left free. Either way the
 * reported x is that unknown's value. */
START_TEST(free_variable_follows_the_feet)
{
  static const double eye[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  red_problem rp;
  memset(&rp, 0, sizeof rp);
  const double feet[2][3][3] = {{{0.2, 0.3, -0.35}, {-0.2, -0.2, -0.35}, {0.25, -0.3, -0.35}},
                                {{0.2, 0.3, -0.35}, {-0.2, -0.2, -0.35}, {0.2, 0.3, -0.25}}};
  const int want_free[2][2] = {{4, 7}, {8, 8}};   /* f_y2 or f_y3; f_z3 */
  for (int c = 0; c < 2; c++) {
    memcpy(rp.feet, feet[c], sizeof rp.feet);
    for (int a = 0; a < 3; a++) {
      rp.jac[a] = eye;
      rp.leg_id[a] = a + 1;
      for (int i = 0; i < 3; i++)
        rp.tau_max[a][i] = 1e4;
    }
    /* the centre of pressure where the feet can put it: inside the first
     * triangle; on the second's line (feet 1 and 3 share x and y), at
     * (0, 0.05) */
    const double w[2][6] = {{0, 5, 250, 0, 0, 0}, {0, 0, 250, 12.5, 0, 0}};
    memcpy(rp.w, w[c], sizeof rp.w);
    rp.w_scale = 250;
    rp.q_identity = 1;
    rp.mu = 0.6;
    red_result rr;
    ck_assert_int_eq(RED_Solve(&rp, &rr), FD_OK);
    ck_assert_msg(rr.free_var == want_free[c][0] || rr.free_var == want_free[c][1], "case %d: x is unknown %d",
                  c, rr.free_var);
    ck_assert_double_eq_tol(rr.forces[rr.free_var / 3][rr.free_var % 3], rr.x, 1e-9 * (1 + fabs(rr.x)));
  }
}
END_TEST

/* A wrench just above the zero tolerance (1e-9 x max(w_scale, 1)) on a
 * light load (w_scale 1.5e-9: below 1, the tolerance's floor is 1e-9) is
 * carried, not taken for zero: the normal forces sum to it. */
START_TEST(tiny_wrench_above_the_tolerance_is_carried)
{
  static const double eye[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  static const double feet[3][3] = {{0.2, 0.3, -0.35}, {-0.2, -0.2, -0.35}, {0.25, -0.3, -0.35}};
  red_problem rp;
  memset(&rp, 0, sizeof rp);
  memcpy(rp.feet, feet, sizeof rp.feet);
  for (int a = 0; a < 3; a++) {
    rp.jac[a] = eye;
    rp.leg_id[a] = a + 1;
    for (int i = 0; i < 3; i++)
      rp.tau_max[a][i] = 1e4;
  }
  const double w[6] = {0, 0, 1.5e-9, 0, 0, 0};
  memcpy(rp.w, w, sizeof rp.w);
  rp.w_scale = 1.5e-9;
  rp.q_identity = 1;
  rp.mu = 0.6;
  red_result rr;
  ck_assert_int_eq(RED_Solve(&rp, &rr), FD_OK);
  const double fz = rr.forces[0][2] + rr.forces[1][2] + rr.forces[2][2];
  ck_assert_msg(fabs(fz - 1.5e-9) < 1e-15, "normal forces sum to %g, not 1.5e-9", fz);
}
END_TEST

START_TEST(ratio_beyond_mu_is_invalid)
{
  fd_problem pb;
  red_problem rp;
  paper_tripod(&pb);
  pb.load[0] = -200.0;   /* k = 0.8 > mu = 0.5 */
  ck_assert_int_eq(make_reduced(&pb, &rp), 0);
  red_result rr;
  ck_assert_int_eq(RED_Solve(&rp, &rr), FD_INVALID);
  ck_assert_int_eq(rr.reason, FD_R_RATIO_EXCEEDS_MU);
  ck_assert_double_eq_tol(rr.value, 0.8, 1e-12);
}
END_TEST

START_TEST(pulling_is_infeasible)
{
  fd_problem pb;
  red_problem rp;
  paper_tripod(&pb);
  pb.load[2] = 250.0;   /* the load lifts the body */
  ck_assert_int_eq(make_reduced(&pb, &rp), 0);
  red_result rr;
  ck_assert_int_eq(RED_Solve(&rp, &rr), FD_INFEASIBLE);
  ck_assert_int_eq(rr.reason, FD_R_MUST_PULL);
}
END_TEST

START_TEST(collinear_feet_are_degenerate)
{
  red_problem rp;
  paper_reduced(&rp);
  /* three feet on the line y = -0.3, z = -0.35 */
  const double line[3][3] = {{0.2, -0.3, -0.35}, {0.0, -0.3, -0.35}, {-0.2, -0.3, -0.35}};
  memcpy(rp.feet, line, sizeof line);
  red_result rr;
  ck_assert_int_eq(RED_Solve(&rp, &rr), FD_DEGENERATE);
  ck_assert_int_eq(rr.reason, FD_R_RANK);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("reduced");
  TCase *tc = tcase_create("core");
  tcase_add_checked_fixture(tc, setup, NULL);
  tcase_add_test(tc, tiny_wrench_above_the_tolerance_is_carried);
  tcase_set_timeout(tc, 120);
  tcase_add_test(tc, scalar_equals_general_solver);
  tcase_add_test(tc, zero_wrench_carries_nothing);
  tcase_add_test(tc, literal_form_agrees_where_friction_binds);
  tcase_add_test(tc, flat_objective_takes_the_favoured_end);
  tcase_add_test(tc, free_variable_follows_the_feet);
  tcase_add_test(tc, ratio_beyond_mu_is_invalid);
  tcase_add_test(tc, pulling_is_infeasible);
  tcase_add_test(tc, collinear_feet_are_degenerate);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
