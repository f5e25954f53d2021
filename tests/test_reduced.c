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

START_TEST(zero_wrench_carries_nothing)
{
  fd_problem pb;
  red_problem rp;
  paper_tripod(&pb);
  ck_assert_int_eq(make_reduced(&pb, &rp), 0);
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
  fd_problem pb;
  red_problem rp;
  paper_tripod(&pb);
  ck_assert_int_eq(make_reduced(&pb, &rp), 0);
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
  tcase_set_timeout(tc, 120);
  tcase_add_test(tc, scalar_equals_general_solver);
  tcase_add_test(tc, zero_wrench_carries_nothing);
  tcase_add_test(tc, literal_form_agrees_where_friction_binds);
  tcase_add_test(tc, ratio_beyond_mu_is_invalid);
  tcase_add_test(tc, pulling_is_infeasible);
  tcase_add_test(tc, collinear_feet_are_degenerate);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
