/* test_kinematics.c: FK, IK and Jacobian of the leg model. */
#include "control/kinematics.h"

#include "problem_gen.h"
#include "test_util.h"

static hf_robot robot;
static void setup(void) { ROB_SetPaperDefaults(&robot); }

START_TEST(neutral_pose)
{
  const double q[3] = {0.0, 0.0, HF_PI / 2};
  for (int j = 0; j < HF_LEGS; j++) {
    double f[3];
    KIN_Forward(&robot, j, q, f);
    const hf_leg_model *m = &robot.leg[j];
    ck_assert_double_eq_tol(f[0], m->hip[0] + 0.20 * cos(m->yaw), 1e-12);
    ck_assert_double_eq_tol(f[1], m->hip[1] + 0.20 * sin(m->yaw), 1e-12);
    ck_assert_double_eq_tol(f[2], -0.05 - 0.30, 1e-12);
  }
  /* paper leg 1 is left-middle, 2 right-front */
  ck_assert_double_eq_tol(robot.leg[0].hip[1], 0.25, 1e-15);
  ck_assert_double_eq_tol(robot.leg[1].hip[0], 0.305, 1e-15);
  ck_assert_double_eq_tol(robot.leg[1].hip[1], -0.25, 1e-15);
}
END_TEST

START_TEST(fk_ik_round_trip)
{
  pg_rng rng;
  PG_Seed(&rng, 1);
  int tested = 0;
  for (int n = 0; n < 20000; n++) {
    const int j = n % HF_LEGS;
    double q[3] = {PG_Uniform(&rng, -1.5, 1.5), PG_Uniform(&rng, -1.5, 1.5),
                   PG_Uniform(&rng, 0.05, 3.0)};
    double foot[3], q2[3];
    KIN_Forward(&robot, j, q, foot);
    /* skip poses whose foot is on the yaw axis or behind it (r <= 0): IK
     * returns the r > 0 branch, a different but equally valid solution */
    const double r = robot.l2 * cos(q[1]) + robot.l3 * cos(q[1] + q[2]);
    if (r < 1e-3)
      continue;
    int bad;
    ck_assert_int_eq(KIN_Inverse(&robot, j, foot, q2, &bad), KIN_OK);
    for (int i = 0; i < 3; i++)
      ck_assert_double_eq_tol(q2[i], q[i], 1e-8);
    tested++;
  }
  ck_assert_int_gt(tested, 10000);
}
END_TEST

/* Over the whole joint-limit box of every leg (edges included), the
 * forward kinematics inverted: the foot reached again within 1e-9 m and the
 * angles within the limits, the same angles where the pose is
 * well-conditioned; refused (a joint named, never a NaN) only past a limit
 * (by up to 0.5 rad) or with the foot behind the yaw axis; feet past the leg's reach, out of reach. The seed is drawn at run
 * time and printed (HEXFORCE_TEST_SEED). */
START_TEST(ik_fk_whole_workspace)
{
  pg_rng rng;
  PG_Seed(&rng, TU_Seed("ik_fk_whole_workspace"));
  int within = 0, past = 0;
  for (int n = 0; n < 30000; n++) {
    const int j = n % HF_LEGS;
    const hf_leg_model *m = &robot.leg[j];
    double q[3], foot[3], q2[3], foot2[3];
    const int beyond = n % 5 == 0;
    for (int i = 0; i < 3; i++) {
      const double lo = m->q_min[i], hi = m->q_max[i], edge = PG_Uniform(&rng, 0.0, 1.0);
      q[i] = edge < 0.05 ? lo : edge < 0.1 ? hi : PG_Uniform(&rng, lo, hi);
    }
    const int bad_joint = (int)PG_Uniform(&rng, 0.0, 2.999);
    if (beyond)
      q[bad_joint] += PG_Uniform(&rng, 0.0, 1.0) < 0.5 ? -PG_Uniform(&rng, 0.01, 0.5) : PG_Uniform(&rng, 0.01, 0.5);
    KIN_Forward(&robot, j, q, foot);
    int bad = -1;
    const kin_status st = KIN_Inverse(&robot, j, foot, q2, &bad);
    ck_assert(TU_AllFinite(q2, 3));
    /* r: the foot's distance out from the yaw axis; r <= 0 (behind it) has
     * the other yaw branch, which KIN_Inverse does not take (its r > 0 one
     * is then half a turn round, past the yaw limit) */
    const double r = robot.l2 * cos(q[1]) + robot.l3 * cos(q[1] + q[2]);
    if (st == KIN_OK || st == KIN_SINGULAR) {
      KIN_Forward(&robot, j, q2, foot2);
      for (int i = 0; i < 3; i++) {
        ck_assert_double_eq_tol(foot2[i], foot[i], 1e-9);
        ck_assert(q2[i] >= m->q_min[i] - 1e-12 && q2[i] <= m->q_max[i] + 1e-12);
      }
      /* the same angles where the pose is well-conditioned: the knee
       * neither straight nor folded (there acos turns rounding into 1e-8
       * rad) */
      if (!beyond && r > 1e-3 && fabs(sin(q[2])) > 0.01 && st == KIN_OK)
        for (int i = 0; i < 3; i++)
          ck_assert_double_eq_tol(q2[i], q[i], 1e-8);
      within += !beyond;
    } else {
      /* refused only past a limit, or behind the yaw axis; a joint named */
      ck_assert_int_eq(st, KIN_JOINT_LIMIT);
      /* ... or a hair past one where the pose sits on it and is ill-conditioned
       * (acos near a straight or folded knee: 1e-13 rad of rounding) */
      int on_limit = 0;
      for (int i = 0; i < 3; i++)
        on_limit |= q[i] == m->q_min[i] || q[i] == m->q_max[i];
      ck_assert_msg(beyond || r <= 1e-3 || (on_limit && r < 1e-2), "leg %d: q (%g, %g, %g) within its limits, r %g, refused",
                    j + 1, q[0], q[1], q[2], r);
      ck_assert(bad >= 0 && bad < 3);
      past++;
    }
    /* a foot twice the leg's length from its hip: out of reach */
    double out[3];
    for (int i = 0; i < 3; i++)
      out[i] = m->hip[i] + 2.0 * (foot[i] - m->hip[i]) / (1e-9 + sqrt(pow(foot[0] - m->hip[0], 2) +
                                                                        pow(foot[1] - m->hip[1], 2) +
                                                                        pow(foot[2] - m->hip[2], 2))) *
                                    (robot.l1 + robot.l2 + robot.l3);
    ck_assert_int_eq(KIN_Inverse(&robot, j, out, q2, &bad), KIN_OUT_OF_REACH);
    ck_assert(TU_AllFinite(q2, 3));
  }
  ck_assert_int_gt(within, 12000);
  /* a foot on the yaw axis past reach (straight below the hip, 0.6 to 1 m):
   * out of reach, not "on the yaw axis" (which a stance leg may be) */
  for (int k = 0; k < 5; k++) {
    const hf_leg_model *m = &robot.leg[k];
    const double below[3] = {m->hip[0], m->hip[1], m->hip[2] - robot.l1 - 0.6 - 0.1 * k};
    double q2[3];
    int bad;
    ck_assert_int_eq(KIN_Inverse(&robot, k, below, q2, &bad), KIN_OUT_OF_REACH);
    ck_assert(TU_AllFinite(q2, 3));
  }
  ck_assert_int_gt(past, 1000);
}
END_TEST

START_TEST(knee_down_branch)
{
  robot.knee_up = 0;
  robot.leg[2].q_min[2] = -HF_PI;
  const double q[3] = {0.2, 0.9, -1.2};
  double foot[3], q2[3];
  KIN_Forward(&robot, 2, q, foot);
  ck_assert_int_eq(KIN_Inverse(&robot, 2, foot, q2, NULL), KIN_OK);
  for (int i = 0; i < 3; i++)
    ck_assert_double_eq_tol(q2[i], q[i], 1e-9);
}
END_TEST

START_TEST(jacobian_matches_central_differences)
{
  pg_rng rng;
  PG_Seed(&rng, 2);
  for (int n = 0; n < 3000; n++) {
    const int j = n % HF_LEGS;
    double q[3] = {PG_Uniform(&rng, -1.5, 1.5), PG_Uniform(&rng, -1.5, 1.5),
                   PG_Uniform(&rng, 0.05, 3.0)};
    double jac[3][3];
    KIN_Jacobian(&robot, j, q, jac);
    const double h = 1e-6;
    for (int c = 0; c < 3; c++) {
      double qp[3] = {q[0], q[1], q[2]}, qm[3] = {q[0], q[1], q[2]}, fp[3], fm[3];
      qp[c] += h;
      qm[c] -= h;
      KIN_Forward(&robot, j, qp, fp);
      KIN_Forward(&robot, j, qm, fm);
      for (int r = 0; r < 3; r++)
        ck_assert_double_eq_tol(jac[r][c], (fp[r] - fm[r]) / (2 * h), 1e-8);
    }
  }
}
END_TEST

START_TEST(ik_jacobian_equals_fk_jacobian)
{
  /* KIN_InverseAll builds J from the IK's sines and cosines. */
  pg_rng rng;
  PG_Seed(&rng, 3);
  for (int n = 0; n < 500; n++) {
    double feet[HF_LEGS][3], q[HF_LEGS][3], jac[HF_LEGS][3][3], ref[3][3];
    kin_status st[HF_LEGS];
    int bad[HF_LEGS];
    for (int j = 0; j < HF_LEGS; j++) {
      double qq[3], r;
      do {   /* feet in front of the yaw axis (r > 0), where IK is unique */
        qq[0] = PG_Uniform(&rng, -1, 1);
        qq[1] = PG_Uniform(&rng, -1, 1);
        qq[2] = PG_Uniform(&rng, 0.3, 2.5);
        r = robot.l2 * cos(qq[1]) + robot.l3 * cos(qq[1] + qq[2]);
      } while (r < 1e-3);
      KIN_Forward(&robot, j, qq, feet[j]);
    }
    ck_assert_int_eq(KIN_InverseAll(&robot, feet, q, jac, st, bad), 0);
    for (int j = 0; j < HF_LEGS; j++) {
      KIN_Jacobian(&robot, j, q[j], ref);
      for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
          ck_assert_double_eq_tol(jac[j][r][c], ref[r][c], 1e-12);
    }
  }
}
END_TEST

START_TEST(virtual_work)
{
  /* tau = -J^T f: the work the motors do through dq equals minus the work
   * of the ground force through the foot's displacement: tau.dq = -f.dp */
  pg_rng rng;
  PG_Seed(&rng, 4);
  for (int n = 0; n < 3000; n++) {
    const int j = n % HF_LEGS;
    double q[3] = {PG_Uniform(&rng, -1, 1), PG_Uniform(&rng, -1, 1), PG_Uniform(&rng, 0.2, 2.8)};
    double f[3] = {PG_Uniform(&rng, -50, 50), PG_Uniform(&rng, -50, 50), PG_Uniform(&rng, 0, 150)};
    double jac[3][3], tau[3];
    KIN_Jacobian(&robot, j, q, jac);
    for (int i = 0; i < 3; i++)
      tau[i] = -(jac[0][i] * f[0] + jac[1][i] * f[1] + jac[2][i] * f[2]);
    double dq[3], q2[3], p1[3], p2[3];
    for (int i = 0; i < 3; i++) {
      dq[i] = PG_Uniform(&rng, -1e-6, 1e-6);
      q2[i] = q[i] + dq[i];
    }
    KIN_Forward(&robot, j, q, p1);
    KIN_Forward(&robot, j, q2, p2);
    const double w_motor = tau[0] * dq[0] + tau[1] * dq[1] + tau[2] * dq[2];
    const double w_ground = -(f[0] * (p2[0] - p1[0]) + f[1] * (p2[1] - p1[1]) + f[2] * (p2[2] - p1[2]));
    ck_assert_double_eq_tol(w_motor, w_ground, 1e-9);
  }
}
END_TEST

START_TEST(unreachable_and_invalid_targets)
{
  double q[3];
  int bad;
  const double far[3] = {0.0, 1.5, -0.3};
  ck_assert_int_eq(KIN_Inverse(&robot, 0, far, q, &bad), KIN_OUT_OF_REACH);
  ck_assert(TU_AllFinite(q, 3));
  const double nan_foot[3] = {NAN, 0.3, -0.3};
  ck_assert_int_eq(KIN_Inverse(&robot, 0, nan_foot, q, &bad), KIN_NOT_FINITE);
  ck_assert(TU_AllFinite(q, 3));
  /* leg 1 (left-middle, mount +90 deg) with its foot straight behind the
   * hip: yaw of -90 deg + ... beyond the +-pi/2 limit */
  const double behind[3] = {-0.2, 0.25 - 0.05, -0.3};
  ck_assert_int_eq(KIN_Inverse(&robot, 0, behind, q, &bad), KIN_JOINT_LIMIT);
  ck_assert_int_eq(bad, 0);
  const double on_axis[3] = {0.0, 0.25, -0.35};
  ck_assert_int_eq(KIN_Inverse(&robot, 0, on_axis, q, &bad), KIN_SINGULAR);
}
END_TEST

START_TEST(atan2_matches_libm)
{
  pg_rng rng;
  PG_Seed(&rng, 9);
  double worst = 0.0;
  for (int n = 0; n < 2000000; n++) {
    /* magnitudes over many decades, every quadrant and the axes */
    const double e1 = PG_Uniform(&rng, -8, 8), e2 = PG_Uniform(&rng, -8, 8);
    double y = PG_Uniform(&rng, -1, 1) * pow(10.0, e1), x = PG_Uniform(&rng, -1, 1) * pow(10.0, e2);
    if (n % 1000 == 0) y = 0.0;
    if (n % 1000 == 1) x = 0.0;
    if (n % 1000 == 2) x = y;
    worst = fmax(worst, fabs(KIN_Atan2(y, x) - atan2(y, x)));
  }
  ck_assert_double_le(worst, 1e-15);
  const double cases[][2] = {{0.0, 1.0}, {0.0, -1.0}, {-0.0, -1.0}, {1.0, 0.0}, {-1.0, 0.0},
                             {0.0, 0.0}, {-0.0, 0.0}, {1e-300, 1.0}, {1.0, 1e-300},
                             {1.7e308, 1e308}, {-1e308, 1.7e308}, {2e-323, 3e-323},
                             {-3e-323, -2e-323}, {1e-310, 1e-309}};
  for (unsigned i = 0; i < sizeof cases / sizeof cases[0]; i++)
    ck_assert_double_eq_tol(KIN_Atan2(cases[i][0], cases[i][1]), atan2(cases[i][0], cases[i][1]),
                            1e-15);
}
END_TEST

/* The swing feet's joint velocities (KIN_JointVelocity): J qd = v to a
 * relative 1e-2 wherever the foot is at least 0.1 m out from its yaw axis
 * and the knee bent (the poses a leg walks in); bounded and finite at the
 * singular ones (the foot on the yaw axis, the leg stretched); not finite
 * in, zeros out. */
/* The height of the point a fraction `along` down link `link` (1 femur, 2
 * tibia) of leg j at q: the links' centres from the forward kinematics of
 * shortened legs. */
static double point_z(int j, const double q[3], int link, double along)
{
  hf_robot r = robot;
  if (link == 1) {
    r.l2 *= along;
    r.l3 = 1e-12;
  } else {
    r.l3 *= along;
  }
  double p[3];
  KIN_Forward(&r, j, q, p);
  return p[2];
}

/* The weight's torque is dV/dq of the links' potential (central
 * differences), zero on the yaw axis and with no masses; the bound holds
 * it everywhere. */
START_TEST(leg_weight_torque_is_the_potentials_gradient)
{
  double tau[3];
  const double q0[3] = {0.2, -0.3, 1.9};
  KIN_LegWeightTorque(&robot, q0, tau);
  ck_assert(tau[0] == 0.0 && tau[1] == 0.0 && tau[2] == 0.0);   /* masses 0 */
  robot.femur_mass = 0.4;
  robot.tibia_mass = 0.7;
  pg_rng rng;
  PG_Seed(&rng, 11);
  for (int n = 0; n < 200; n++) {
    const int j = n % HF_LEGS;
    double q[3];
    for (int i = 0; i < 3; i++)
      q[i] = PG_Uniform(&rng, robot.leg[j].q_min[i], robot.leg[j].q_max[i]);
    KIN_LegWeightTorque(&robot, q, tau);
    for (int i = 0; i < 3; i++) {
      const double h = 1e-6;
      double qp[3] = {q[0], q[1], q[2]}, qm[3] = {q[0], q[1], q[2]};
      qp[i] += h;
      qm[i] -= h;
      const double vp = robot.femur_mass * point_z(j, qp, 1, 0.5) + robot.tibia_mass * point_z(j, qp, 2, 0.5);
      const double vm = robot.femur_mass * point_z(j, qm, 1, 0.5) + robot.tibia_mass * point_z(j, qm, 2, 0.5);
      const double want = robot.gravity * (vp - vm) / (2 * h);
      ck_assert_msg(fabs(tau[i] - want) < 1e-6, "leg %d joint %d: %.9f against dV/dq %.9f", j + 1, i + 1,
                    tau[i], want);
      ck_assert_double_le(fabs(tau[i]), KIN_FeedforwardBound(&robot, i) + 1e-12);
    }
  }
  /* the bound is reached: the femur horizontal, the tibia too */
  const double flat[3] = {0.0, 0.0, 0.0};
  KIN_LegWeightTorque(&robot, flat, tau);
  ck_assert_double_eq_tol(fabs(tau[1]), KIN_FeedforwardBound(&robot, 1), 1e-12);
  ck_assert_double_eq_tol(fabs(tau[2]), KIN_FeedforwardBound(&robot, 2), 1e-12);
}
END_TEST

/* The joints' friction is fed forward along each velocity target, ramped
 * in over KIN_FRICTION_BAND and whole beyond it; none without friction; a
 * NaN target gives a NaN (never a silent 0). */
START_TEST(feedforward_friction_along_the_target)
{
  const double q[3] = {0.1, 0.2, 1.6};
  double ff[3];
  const double still[3] = {0.0, 0.0, 0.0}, fast[3] = {1.0, -2.0, 0.5};
  KIN_JointFeedforward(&robot, q, fast, ff);
  ck_assert(ff[0] == 0.0 && ff[1] == 0.0 && ff[2] == 0.0);   /* no masses, no friction */
  robot.joint_friction = 0.3;
  KIN_JointFeedforward(&robot, q, fast, ff);
  ck_assert_double_eq(ff[0], 0.3);
  ck_assert_double_eq(ff[1], -0.3);
  ck_assert_double_eq(ff[2], 0.3);
  KIN_JointFeedforward(&robot, q, still, ff);
  ck_assert(ff[0] == 0.0 && ff[1] == 0.0 && ff[2] == 0.0);
  const double slow[3] = {0.25 * KIN_FRICTION_BAND, -0.5 * KIN_FRICTION_BAND, 0.999 * KIN_FRICTION_BAND};
  KIN_JointFeedforward(&robot, q, slow, ff);
  ck_assert_double_eq_tol(ff[0], 0.075, 1e-15);
  ck_assert_double_eq_tol(ff[1], -0.15, 1e-15);
  ck_assert_double_le(ff[2], 0.3);
  ck_assert_double_gt(ff[2], 0.299);
  /* with the weight: the sum, and within the bound */
  robot.femur_mass = robot.tibia_mass = 0.2;
  double w[3];
  KIN_LegWeightTorque(&robot, q, w);
  KIN_JointFeedforward(&robot, q, fast, ff);
  for (int i = 0; i < 3; i++) {
    ck_assert_double_eq_tol(ff[i], w[i] + (fast[i] > 0 ? 0.3 : -0.3), 1e-15);
    ck_assert_double_le(fabs(ff[i]), KIN_FeedforwardBound(&robot, i) + 1e-12);
  }
  ck_assert_double_eq(KIN_FeedforwardBound(&robot, 0), 0.3);   /* the yaw axis carries no weight */
  const double bad[3] = {NAN, 0.0, 0.0};
  KIN_JointFeedforward(&robot, q, bad, ff);
  ck_assert(isnan(ff[0]));
}
END_TEST

START_TEST(joint_velocity_inverts_the_jacobian)
{
  pg_rng rng;
  PG_Seed(&rng, 7);
  int tested = 0;
  for (int n = 0; n < 20000; n++) {
    const int j = n % HF_LEGS;
    const double q[3] = {PG_Uniform(&rng, -0.8, 0.8), PG_Uniform(&rng, -0.6, 0.6), PG_Uniform(&rng, 0.8, 2.2)};
    const double v[3] = {PG_Uniform(&rng, -1, 1), PG_Uniform(&rng, -1, 1), PG_Uniform(&rng, -1, 1)};
    if (robot.l2 * cos(q[1]) + robot.l3 * cos(q[1] + q[2]) < 0.1)
      continue;   /* near the yaw axis: the damping's, checked below */
    double jac[3][3], qd[3];
    KIN_Jacobian(&robot, j, q, jac);
    ck_assert_int_eq(KIN_JointVelocity(&robot, j, q, v, qd), 0);
    const double vn = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    double err = 0.0;
    for (int r = 0; r < 3; r++) {
      const double jv = jac[r][0] * qd[0] + jac[r][1] * qd[1] + jac[r][2] * qd[2];
      err = fmax(err, fabs(jv - v[r]));
    }
    ck_assert_msg(err <= 1e-2 * vn, "leg %d: |J qd - v| = %g for |v| = %g", j + 1, err, vn);
    tested++;
  }
  ck_assert_int_gt(tested, 5000);
  /* singular: the foot on the yaw axis (r = 0: q3 folds the leg back onto
   * the hip), and the leg stretched (q3 = 0); 1 m/s asked */
  const double v[3] = {1.0, 0.0, 0.0};
  const double sing[2][3] = {{0.3, 0.2, acos(-0.1 / 0.3) + 0.0}, {0.0, 0.0, 0.0}};
  for (int k = 0; k < 2; k++) {
    double qd[3];
    ck_assert_int_eq(KIN_JointVelocity(&robot, 0, sing[k], v, qd), 0);
    for (int i = 0; i < 3; i++)
      ck_assert_msg(isfinite(qd[i]) && fabs(qd[i]) <= 1.0 / (2 * KIN_DAMPING) + 1e-9, "qd[%d] = %g", i, qd[i]);
  }
  double qd[3] = {9, 9, 9};
  const double bad[3] = {NAN, 0, 0}, q0[3] = {0, 0, 1.5};
  ck_assert_int_eq(KIN_JointVelocity(&robot, 0, q0, bad, qd), -1);
  ck_assert(qd[0] == 0.0 && qd[1] == 0.0 && qd[2] == 0.0);
  ck_assert_int_eq(KIN_JointVelocity(&robot, 0, bad, v, qd), -1);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("kinematics");
  TCase *tc = tcase_create("core");
  tcase_add_checked_fixture(tc, setup, NULL);
  tcase_set_timeout(tc, 60);
  tcase_add_test(tc, neutral_pose);
  tcase_add_test(tc, ik_fk_whole_workspace);
  tcase_add_test(tc, atan2_matches_libm);
  tcase_add_test(tc, joint_velocity_inverts_the_jacobian);
  tcase_add_test(tc, leg_weight_torque_is_the_potentials_gradient);
  tcase_add_test(tc, feedforward_friction_along_the_target);
  tcase_add_test(tc, fk_ik_round_trip);
  tcase_add_test(tc, knee_down_branch);
  tcase_add_test(tc, jacobian_matches_central_differences);
  tcase_add_test(tc, ik_jacobian_equals_fk_jacobian);
  tcase_add_test(tc, virtual_work);
  tcase_add_test(tc, unreachable_and_invalid_targets);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
