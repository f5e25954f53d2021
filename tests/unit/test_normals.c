/* test_normals.c: friction about the ground's contact normal (issue 11,
 * docs/design.md section 4), through FD_Solve: a pitched body on flat ground
 * gets the ground-frame forces of a level one; a 10 degree slope with
 * mu = 0.3 holds a load that body-z friction cannot; the reduced method and
 * the QP, rotated with their problem, rotate their forces; differing
 * normals leave the reduction; bad normals are invalid input. */
#include "control/fdist.h"

#include <stdio.h>
#include <string.h>

#include "test_util.h"

static hf_robot robot;
static fd_solver *solver;

static void setup(void)
{
  TU_Ak80Robot(&robot);
  for (int j = 0; j < HF_LEGS; j++)
    for (int i = 0; i < 3; i++)
      robot.leg[j].tau_max[i] = 1000.0;   /* friction is judged here, not torque */
  solver = FD_Create();
  ck_assert_ptr_nonnull(solver);
}
static void teardown(void) { FD_Destroy(solver); }

/* Rotation about y (pitch) then x (roll): body to world. */
static void rotation(double pitch, double roll, double r[3][3])
{
  const double cp = cos(pitch), sp = sin(pitch), cr = cos(roll), sr = sin(roll);
  const double ry[3][3] = {{cp, 0, sp}, {0, 1, 0}, {-sp, 0, cp}};
  const double rx[3][3] = {{1, 0, 0}, {0, cr, -sr}, {0, sr, cr}};
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++)
      r[i][k] = rx[i][0] * ry[0][k] + rx[i][1] * ry[1][k] + rx[i][2] * ry[2][k];
}

/* Rotation by angle a about the horizontal axis at azimuth az. */
static void axis_rotation(double az, double a, double r[3][3])
{
  const double u[3] = {cos(az), sin(az), 0.0}, c = cos(a), s = sin(a);
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++)
      r[i][k] = (i == k ? c : 0.0) + (1.0 - c) * u[i] * u[k];
  r[0][2] += s * u[1];  r[1][2] -= s * u[0];
  r[2][0] -= s * u[1];  r[2][1] += s * u[0];
}

static void mul(const double r[3][3], const double x[3], double y[3])
{
  for (int i = 0; i < 3; i++)
    y[i] = r[i][0] * x[0] + r[i][1] * x[1] + r[i][2] * x[2];
}
static void mul_t(const double r[3][3], const double x[3], double y[3])
{
  for (int i = 0; i < 3; i++)
    y[i] = r[0][i] * x[0] + r[1][i] * x[1] + r[2][i] * x[2];
}

/* Feet on the ground radially out from the hips, in the world with the
 * CoG at the origin and the ground 0.35 m below; the tripod {1,2,3}. */
static void level_tripod(fd_problem *pb, double fx_ratio)
{
  memset(pb, 0, sizeof *pb);
  for (int j = 0; j < HF_LEGS; j++) {
    const hf_leg_model *m = &robot.leg[j];
    pb->feet[j][0] = m->hip[0] + 0.1 * cos(m->yaw);
    pb->feet[j][1] = m->hip[1] + 0.1 * sin(m->yaw);
    pb->feet[j][2] = -0.35;
    pb->mode[j] = j < 3 ? HF_MODE_STANCE : HF_MODE_SWING;
  }
  const double load[6] = {fx_ratio * 250.0, 10, -250, 3, 1, 2};
  memcpy(pb->load, load, sizeof load);
}

/* The same world seen from a body rotated by r (body to world): feet,
 * load and normals into the body frame; normal_world NULL: no normals
 * given (the body's z axis: the old, wrong default). */
static void seen_from(const fd_problem *world, const double r[3][3], const double *normal_world,
                      fd_problem *body)
{
  *body = *world;
  for (int j = 0; j < HF_LEGS; j++) {
    mul_t(r, world->feet[j], body->feet[j]);
    if (normal_world)
      mul_t(r, normal_world, body->normals[j]);
    else
      memset(body->normals[j], 0, sizeof body->normals[j]);
  }
  mul_t(r, &world->load[0], &body->load[0]);
  mul_t(r, &world->load[3], &body->load[3]);
}

/* Largest difference (N) between world forces and r times body forces. */
static double world_gap(const fd_result *world, const fd_result *body, const double r[3][3])
{
  double gap = 0.0;
  for (int j = 0; j < HF_LEGS; j++) {
    double f[3];
    mul(r, body->forces[j], f);
    for (int i = 0; i < 3; i++)
      gap = fmax(gap, fabs(f[i] - world->forces[j][i]));
  }
  return gap;
}

START_TEST(pitched_body_same_ground_forces)
{
  /* a lateral load at 0.4 of the normal one: inside the cone (0.5) and the
   * 8-facet pyramid (0.46) about the ground's normal, outside both about a
   * body z pitched 10 degrees (tan(atan 0.4 + 10 deg) = 0.62) */
  robot.pyramid_facets = 8;
  fd_problem level, pitched;
  level_tripod(&level, 0.4);
  double r[3][3];
  rotation(10.0 * HF_PI / 180.0, 0.0, r);
  const double up[3] = {0, 0, 1};
  seen_from(&level, r, up, &pitched);
  const hf_method methods[3] = {HF_METHOD_QP, HF_METHOD_REDUCED, HF_METHOD_AUTO};
  for (int k = 0; k < 3; k++) {
    fd_result a, b;
    ck_assert_int_eq(FD_Solve(solver, &robot, &level, methods[k], &a), FD_OK);
    ck_assert_int_eq(FD_Solve(solver, &robot, &pitched, methods[k], &b), FD_OK);
    const double gap = world_gap(&a, &b, r);
    printf("pitched 10 deg, %s: ground-frame forces within %.2e N of the level body's\n",
           ROB_MethodName(methods[k]), gap);
    ck_assert_double_le(gap, 1e-6);
    ck_assert_double_le(b.residual, 1e-9);
  }
  /* the negative control: friction about the pitched body's z axis (no
   * normals given) does not give the level body's forces */
  fd_problem body_z;
  seen_from(&level, r, NULL, &body_z);
  for (int k = 0; k < 2; k++) {
    fd_result a, b;
    FD_Solve(solver, &robot, &level, methods[k], &a);
    const fd_status st = FD_Solve(solver, &robot, &body_z, methods[k], &b);
    ck_assert_msg(st != FD_OK || world_gap(&a, &b, r) > 1.0,
                  "%s: body-z friction matched the ground's", ROB_MethodName(methods[k]));
  }
}
END_TEST

START_TEST(slope_ten_degrees_mu_point_three)
{
  /* a level body on a 10 degree slope rising to +x (ground normal tilted
   * to -x), mu = 0.3, and a load whose ground force leans 20 degrees
   * downhill from vertical: 10 degrees from the slope's normal (ratio 0.18,
   * inside the 4-facet pyramid's 0.21 and the cone's 0.3), 20 from the
   * body's z (0.36: outside both) */
  robot.mu = 0.3;
  const double a = 10.0 * HF_PI / 180.0;
  const double n[3] = {-sin(a), 0.0, cos(a)};
  fd_problem pb;
  level_tripod(&pb, 0.0);
  for (int j = 0; j < HF_LEGS; j++)
    pb.feet[j][2] = -0.35 + pb.feet[j][0] * tan(a);
  pb.load[0] = 250.0 * tan(20.0 * HF_PI / 180.0);
  pb.load[1] = pb.load[3] = pb.load[4] = pb.load[5] = 0.0;
  fd_problem flat = pb;   /* the same, friction about the body's z */
  for (int j = 0; j < HF_LEGS; j++)
    memcpy(pb.normals[j], n, sizeof n);
  fd_result r;
  for (int k = 0; k < 2; k++) {
    const hf_method m = k ? HF_METHOD_REDUCED : HF_METHOD_QP;
    ck_assert_int_eq(FD_Solve(solver, &robot, &pb, m, &r), FD_OK);
    for (int j = 0; j < 3; j++) {   /* each foot inside the cone about n */
      const double *f = r.forces[j];
      const double fn = f[0] * n[0] + f[1] * n[1] + f[2] * n[2];
      const double ft[3] = {f[0] - fn * n[0], f[1] - fn * n[1], f[2] - fn * n[2]};
      ck_assert_double_gt(fn, 0.0);
      ck_assert_double_le(sqrt(ft[0] * ft[0] + ft[1] * ft[1] + ft[2] * ft[2]), 0.3 * fn + 1e-9);
    }
    ck_assert_int_ne(FD_Solve(solver, &robot, &flat, m, &r), FD_OK);
  }
  /* and with gravity alone it stands with either (tan 10 deg = 0.18 < 0.21) */
  pb.load[0] = 0.0;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_OK);
}
END_TEST

START_TEST(reduced_and_qp_rotate_with_the_problem)
{
  fd_problem level, tilted;
  level_tripod(&level, 0.1);
  double r[3][3];
  /* about a horizontal axis (the ground frame is the body's turned by the
   * smallest rotation onto the normal: this one) */
  axis_rotation(HF_PI / 6.0, 10.0 * HF_PI / 180.0, r);
  const double up[3] = {0, 0, 1};
  seen_from(&level, r, up, &tilted);
  fd_result red_l, red_t, qp_l, qp_t;
  ck_assert_int_eq(FD_Solve(solver, &robot, &level, HF_METHOD_REDUCED, &red_l), FD_OK);
  ck_assert_int_eq(FD_Solve(solver, &robot, &tilted, HF_METHOD_REDUCED, &red_t), FD_OK);
  ck_assert_int_eq(FD_Solve(solver, &robot, &level, HF_METHOD_QP, &qp_l), FD_OK);
  ck_assert_int_eq(FD_Solve(solver, &robot, &tilted, HF_METHOD_QP, &qp_t), FD_OK);
  ck_assert_double_le(world_gap(&red_l, &red_t, r), 1e-6);
  ck_assert_double_le(world_gap(&qp_l, &qp_t, r), 1e-6);
  /* and the two methods differ on the tilted problem just as on the level
   * one (the global ratio against the pyramid) */
  double d_level = 0.0, d_tilted = 0.0;
  for (int j = 0; j < HF_LEGS; j++) {
    double a[3], b[3];
    mul(r, red_t.forces[j], a);
    mul(r, qp_t.forces[j], b);
    for (int i = 0; i < 3; i++) {
      d_level = fmax(d_level, fabs(red_l.forces[j][i] - qp_l.forces[j][i]));
      d_tilted = fmax(d_tilted, fabs(a[i] - b[i]));
    }
  }
  printf("reduced vs qp: %.6f N level, %.6f N on the common tilted normal\n", d_level, d_tilted);
  ck_assert_double_le(fabs(d_level - d_tilted), 1e-6);
}
END_TEST

START_TEST(differing_and_bad_normals)
{
  fd_problem pb;
  level_tripod(&pb, 0.1);
  const double a = 5.0 * HF_PI / 180.0;
  const double n1[3] = {sin(a), 0.0, cos(a)};
  memcpy(pb.normals[0], n1, sizeof n1);   /* leg 1 on a ramp, legs 2 and 3 flat */
  fd_result r;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_REDUCED, &r), FD_INVALID);
  ck_assert_int_eq(r.reason, FD_R_REDUCED_NORMALS);
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_OK);
  ck_assert_int_eq(r.method, HF_METHOD_QP);
  /* any length gives the direction; zero is the body's z */
  fd_problem scaled = pb;
  for (int i = 0; i < 3; i++)
    scaled.normals[0][i] = 7.0 * n1[i];
  fd_result rs;
  ck_assert_int_eq(FD_Solve(solver, &robot, &scaled, HF_METHOD_QP, &rs), FD_OK);
  for (int i = 0; i < 3; i++)
    ck_assert_double_eq_tol(rs.forces[0][i], r.forces[0][i], 1e-9);
  pb.normals[1][2] = NAN;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_INVALID);
  ck_assert_int_eq(r.reason, FD_R_BAD_NORMAL);
  ck_assert_int_eq(r.reason_leg, 2);
  ck_assert(TU_ResultFinite(&r));
  pb.normals[1][0] = 1e-9;
  pb.normals[1][1] = pb.normals[1][2] = 0.0;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_INVALID);
  char why[200];
  FD_DescribeResult(&r, why, sizeof why);
  ck_assert_msg(strstr(why, "leg 2: contact normal") != NULL, "%s", why);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("normals");
  TCase *tc = tcase_create("core");
  tcase_add_checked_fixture(tc, setup, teardown);
  tcase_add_test(tc, pitched_body_same_ground_forces);
  tcase_add_test(tc, slope_ten_degrees_mu_point_three);
  tcase_add_test(tc, reduced_and_qp_rotate_with_the_problem);
  tcase_add_test(tc, differing_and_bad_normals);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
