/* test_certificate.c: the KKT certificate (control/certificate.c) on
 * problems whose optimum is known in closed form, one foot at a time (a
 * free optimum, a binding row, the cone's and a pyramid's boundary, the
 * apex), each beside a point that is not optimal and the condition that
 * must reject it; then FD_Solve's answers carrying theirs. */
#include "control/certificate.h"

#include <math.h>
#include <string.h>

#include "control/fdist.h"
#include "control/linalg.h"
#include "problem_gen.h"
#include "test_util.h"

/* One foot, Q = I, objective gradient f + p, no equality rows. */
static cert_problem one_foot(double px, double py, double pz)
{
  cert_problem cp;
  memset(&cp, 0, sizeof cp);
  cp.legs = 1;
  for (int i = 0; i < 3; i++)
    cp.q[0][i][i] = 1.0;
  cp.p[0][0] = px;
  cp.p[0][1] = py;
  cp.p[0][2] = pz;
  return cp;
}

/* The inscribed pyramid of `facets` facets and mu about +z (facet k's
 * normal at 2 pi k / N), as rows of foot 0. */
static void add_pyramid(cert_problem *cp, double mu, int facets)
{
  for (int k = 0; k < facets; k++) {
    const double t = 2.0 * HF_PI * k / facets;
    cp->rows[cp->nrows++] = (cert_row){0, {cos(t), sin(t), -mu * cos(HF_PI / facets)}, 0.0};
  }
}

static void set_force(cert_problem *cp, double x, double y, double z)
{
  cp->f[0][0] = x;
  cp->f[0][1] = y;
  cp->f[0][2] = z;
}

static int within(const fd_certificate *c, fd_kkt_condition k) { return c->kkt[k] <= c->tol[k]; }

START_TEST(free_optimum_and_a_point_beside_it)
{
  cert_problem cp = one_foot(-1.0, 0.0, -2.0);
  fd_certificate c;
  set_force(&cp, 1.0, 0.0, 2.0);   /* f = -p */
  ck_assert(CERT_Check(&cp, &c));
  ck_assert_int_eq(c.checked, 1);
  ck_assert_int_eq(c.active, 0);
  set_force(&cp, 1.1, 0.0, 2.0);
  ck_assert(!CERT_Check(&cp, &c));
  ck_assert(!within(&c, FD_KKT_STATIONARITY));
  ck_assert(within(&c, FD_KKT_PRIMAL));
}
END_TEST

START_TEST(binding_row_its_sign_and_its_violation)
{
  cert_problem cp = one_foot(-1.0, 0.0, -2.0);
  cp.nrows = 1;
  cp.rows[0] = (cert_row){0, {0.0, 0.0, 2.0}, 2.0};   /* f_z <= 1, not a unit row */
  fd_certificate c;
  set_force(&cp, 1.0, 0.0, 1.0);   /* the row binds, its multiplier 1 > 0 */
  ck_assert(CERT_Check(&cp, &c));
  ck_assert_int_eq(c.active, 1);
  /* the same point with the objective pulling f_z down: the row would have
   * to push (a negative multiplier), so f_z = 0 is better */
  cp.p[0][2] = 0.0;
  ck_assert(!CERT_Check(&cp, &c));
  ck_assert(!within(&c, FD_KKT_STATIONARITY) || !within(&c, FD_KKT_DUAL));
  /* past the row: primal, named (0.5 N over, on a scale of 1 + 1.5) */
  cp.p[0][2] = -2.0;
  set_force(&cp, 1.0, 0.0, 1.5);
  ck_assert(!CERT_Check(&cp, &c));
  ck_assert_double_eq_tol(c.kkt[FD_KKT_PRIMAL], 0.5 / 2.5, 1e-12);
}
END_TEST

/* The 4-facet pyramid of mu = 0.5: facet 0 is f_x <= a f_z, a = mu cos 45
 * deg; v = (1, 0, 1) projects onto its plane. */
START_TEST(pyramid_facet_and_a_turn_along_it)
{
  cert_problem cp = one_foot(-1.0, 0.0, -1.0);
  add_pyramid(&cp, 0.5, 4);
  const double a = 0.5 * cos(HF_PI / 4), s = (1.0 - a) / (1.0 + a * a);
  fd_certificate c;
  set_force(&cp, 1.0 - s, 0.0, 1.0 + s * a);
  ck_assert(CERT_Check(&cp, &c));
  ck_assert_int_eq(c.active, 1);
  /* along the facet, off the projection: still on it, not the optimum */
  set_force(&cp, 1.0 - s, 0.1, 1.0 + s * a);
  ck_assert(!CERT_Check(&cp, &c));
  ck_assert(within(&c, FD_KKT_PRIMAL));
  /* the cone's optimum (0.6, 0, 1.2) is outside this pyramid: primal */
  set_force(&cp, 0.6, 0.0, 1.2);
  ck_assert(!CERT_Check(&cp, &c));
  ck_assert(!within(&c, FD_KKT_PRIMAL));
}
END_TEST

/* At the apex every facet is active and their multipliers are not unique:
 * the gradient must lie in the cone they span (the non-negative solve
 * finds them), which it does when the objective pushes the foot off the
 * ground, and does not when it pulls sideways harder than mu allows. Of
 * 4 facets and of 32 (more active rows than dimensions). */
START_TEST(apex_multipliers_not_unique)
{
  const int facets[2] = {4, 32};
  for (int k = 0; k < 2; k++) {
    cert_problem cp = one_foot(0.02, 0.01, 1.0);
    add_pyramid(&cp, 0.5, facets[k]);
    fd_certificate c;
    set_force(&cp, 0.0, 0.0, 0.0);
    ck_assert_msg(CERT_Check(&cp, &c), "%d facets: %g %g %g %g", facets[k], c.kkt[0], c.kkt[1], c.kkt[2], c.kkt[3]);
    ck_assert_int_eq(c.active, facets[k]);
    cp.p[0][0] = 1.0;
    cp.p[0][2] = 0.1;
    ck_assert(!CERT_Check(&cp, &c));
    ck_assert(!within(&c, FD_KKT_STATIONARITY) || !within(&c, FD_KKT_DUAL));
  }
}
END_TEST

START_TEST(bad_data_is_not_a_certificate)
{
  cert_problem cp = one_foot(-1.0, 0.0, -2.0);
  fd_certificate c;
  set_force(&cp, NAN, 0.0, 2.0);
  ck_assert(!CERT_Check(&cp, &c));
  ck_assert(TU_AllFinite(c.kkt, FD_KKT_CONDITIONS));
  cp = one_foot(-1.0, 0.0, -2.0);
  cp.legs = 0;
  ck_assert(!CERT_Check(&cp, &c));
}
END_TEST

/* Every answer FD_Solve calls ok carries a certificate that holds, for the
 * reduced method and the QP (cone and pyramid); with FD_SetCompareQP the
 * reduced answer's distance from the QP's is reported, and its objective
 * is no better than the QP's on the cone (its ratio rows only restrict),
 * to the refinement's tolerance. */
START_TEST(solver_answers_carry_their_certificate)
{
  hf_robot robot;
  TU_Ak80Robot(&robot);
  fd_solver *s = FD_Create();
  FD_SetCompareQP(s, 1);
  pg_rng rng;
  PG_Seed(&rng, 31);
  int certified = 0, compared = 0;
  for (int n = 0; n < 600; n++) {
    fd_problem pb;
    if (PG_Random(&rng, &robot, s, (pg_kind)(n % 3), &pb) != 0)
      continue;
    robot.friction = n % 2 ? HF_FRICTION_CONE : HF_FRICTION_PYRAMID;
    fd_result r;
    const hf_method m = n % 4 == 0 ? HF_METHOD_QP : HF_METHOD_AUTO;
    if (FD_Solve(s, &robot, &pb, m, &r) != FD_OK)
      continue;
    ck_assert_int_eq(r.cert.checked, 1);
    ck_assert_int_eq(r.cert.ok, 1);
    for (int k = 0; k < FD_KKT_CONDITIONS; k++)
      ck_assert_double_le(r.cert.kkt[k], r.cert.tol[k]);
    certified++;
    if (r.method == HF_METHOD_REDUCED) {
      ck_assert_int_eq(r.cert.qp_compared, 1);
      if (robot.friction == HF_FRICTION_CONE)
        ck_assert_double_ge(r.cert.qp_objective_gap, -1e-3 * (1.0 + fabs(r.objective)));
      compared++;
    }
  }
  ck_assert_int_gt(certified, 300);
  ck_assert_int_gt(compared, 50);
  /* multipliers that are not unique: nothing to carry with the legs'
   * weight in the objective (every foot at the apex, the only forces the
   * cones admit), and a leg whose joints may carry nothing (its margin the
   * whole limit) */
  robot.femur_mass = 0.3;
  robot.tibia_mass = 0.2;
  int apex = 0, bound = 0;
  for (int n = 0; n < 200; n++) {
    fd_problem pb;
    if (PG_Random(&rng, &robot, s, n % 2 ? PG_SIX : PG_TRIPOD, &pb) != 0)
      continue;
    robot.friction = n % 4 < 2 ? HF_FRICTION_CONE : HF_FRICTION_PYRAMID;
    fd_problem none = pb;
    memset(none.load, 0, sizeof none.load);
    fd_result r;
    ck_assert_int_eq(FD_Solve(s, &robot, &none, n % 3 == 0 ? HF_METHOD_QP : HF_METHOD_AUTO, &r), FD_OK);
    ck_assert(r.cert.checked && r.cert.ok);
    apex++;
    for (int j = 0; j < HF_LEGS; j++)
      if (pb.mode[j] == HF_MODE_STANCE) {
        for (int i = 0; i < 3; i++)
          pb.tau_margin[j][i] = robot.leg[j].tau_max[i] * (n % 2 ? 1.0 : i == 1);
        break;
      }
    if (FD_Solve(s, &robot, &pb, HF_METHOD_QP, &r) == FD_OK) {
      ck_assert(r.cert.checked && r.cert.ok);
      bound++;
    } else {
      ck_assert_int_ne(r.reason, FD_R_CERTIFICATE);
    }
  }
  ck_assert_int_gt(apex, 100);
  ck_assert_int_gt(bound, 20);
  FD_Destroy(s);
}
END_TEST

/* Answers whose multipliers are far from unique, each certified: six feet
 * with nothing to carry on a 16-facet pyramid (every facet of every foot
 * active: 96 rows at their apex), a load of 1e-12 N beside the legs'
 * weight (the reduction's zeros, no ratio k to speak of), and an outgoing
 * tripod at delta = 1 carrying a 5,000 N load all but 3e-6 N of it. */
START_TEST(far_from_unique_multipliers_certified)
{
  hf_robot robot;
  TU_Ak80Robot(&robot);
  robot.femur_mass = 0.3;
  robot.tibia_mass = 0.2;
  fd_solver *s = FD_Create();
  pg_rng rng;
  PG_Seed(&rng, 57);
  int n16 = 0, noise = 0;
  for (int n = 0; n < 120; n++) {
    fd_problem pb;
    if (PG_Random(&rng, &robot, s, n % 2 ? PG_SIX : PG_TRIPOD, &pb) != 0)
      continue;
    hf_robot r16 = robot;
    r16.friction = HF_FRICTION_PYRAMID;
    r16.pyramid_facets = 16;
    fd_problem none = pb;
    memset(none.load, 0, sizeof none.load);
    fd_result r;
    ck_assert_int_eq(FD_Solve(s, &r16, &none, HF_METHOD_QP, &r), FD_OK);
    ck_assert_msg(r.cert.checked && r.cert.ok, "%d: %g %g %g %g", n, r.cert.kkt[0], r.cert.kkt[1], r.cert.kkt[2],
                  r.cert.kkt[3]);
    n16++;
    none.load[2] = -1e-12;
    none.load[0] = 3e-13;
    for (int m = 0; m < 3; m++) {   /* auto, reduced (a tripod only), qp */
      if (n % 2 && m == HF_METHOD_REDUCED)
        continue;
      ck_assert_int_eq(FD_Solve(s, &robot, &none, (hf_method)m, &r), FD_OK);
      ck_assert(r.cert.checked && r.cert.ok);
      noise++;
    }
  }
  ck_assert_int_gt(n16, 50);
  ck_assert_int_gt(noise, 150);
  /* the unloading tripod's latched forces carry the load but 3e-6 N */
  fd_problem pb;
  ck_assert_int_eq(PG_Random(&rng, &robot, s, PG_TRIPOD, &pb), 0);
  for (int i = 0; i < 6; i++)
    pb.load[i] *= 20.0;   /* ~5,000 N */
  fd_result tri;
  hf_robot strong = robot;
  for (int j = 0; j < HF_LEGS; j++)
    for (int i = 0; i < 3; i++)
      strong.leg[j].tau_max[i] = 1000.0;
  ck_assert_int_eq(FD_Solve(s, &strong, &pb, HF_METHOD_QP, &tri), FD_OK);
  {
    fd_problem out = pb;
    for (int j = 0; j < HF_LEGS; j++) {
      out.mode[j] = pb.mode[j] == HF_MODE_STANCE ? HF_MODE_UNLOADING : HF_MODE_STANCE;
      memcpy(out.latched[j], tri.forces[j], sizeof out.latched[j]);
    }
    out.delta = 1.0;
    out.load[2] += 3e-6;
    fd_result r;
    ck_assert_int_eq(FD_Solve(s, &strong, &out, HF_METHOD_AUTO, &r), FD_OK);
    ck_assert_msg(r.cert.ok, "%g %g %g %g", r.cert.kkt[0], r.cert.kkt[1], r.cert.kkt[2], r.cert.kkt[3]);
  }
  FD_Destroy(s);
}
END_TEST

/* LA_BlockLeastSquares on one block of three own columns (its Gram matrix
 * 3 x 3, factored by the hand-written Cholesky) and no shared unknowns:
 * C u = r has the exact solution u = (1, -2, 0.5), which a least-squares
 * solve with a ridge of 1e-12 must return. */
START_TEST(block_least_squares_of_a_full_rank_block)
{
  static const double c[3][3] = {{2.0, 0.5, -1.0}, {0.3, 1.5, 0.2}, {-0.4, 0.1, 3.0}};   /* columns */
  const double want[3] = {1.0, -2.0, 0.5};
  double u[3] = {0, 0, 0}, y[1] = {0};
  la_block b;
  memset(&b, 0, sizeof b);
  b.k = 3;
  b.c = c;
  b.u = u;
  for (int i = 0; i < 3; i++)
    b.r[i] = c[0][i] * want[0] + c[1][i] * want[1] + c[2][i] * want[2];
  ck_assert_int_eq(LA_BlockLeastSquares(1, &b, 0, 1e-12, y), 0);
  for (int j = 0; j < 3; j++)
    ck_assert_msg(fabs(u[j] - want[j]) < 1e-9, "u[%d] = %.12g, want %g", j, u[j], want[j]);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("certificate");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, free_optimum_and_a_point_beside_it);
  tcase_add_test(tc, block_least_squares_of_a_full_rank_block);
  tcase_add_test(tc, binding_row_its_sign_and_its_violation);
  tcase_add_test(tc, pyramid_facet_and_a_turn_along_it);
  tcase_add_test(tc, apex_multipliers_not_unique);
  tcase_add_test(tc, bad_data_is_not_a_certificate);
  tcase_add_test(tc, solver_answers_carry_their_certificate);
  tcase_add_test(tc, far_from_unique_multipliers_certified);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
