/* test_fdist.c: the force distribution end to end: every constraint on
 * random problems, the paper's literal parameters, gait continuity, warm
 * starts and every bad-input class. */
#include "control/fdist.h"
#include "control/kinematics.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "problem_gen.h"
#include "sim_replay/world/paper_crawl.h"
#include "test_util.h"
#include "feasibility.h"

static hf_robot robot;
static fd_solver *solver;
/* Every joint's torque limit, N m. */
static void every_tau_max(double v)
{
  for (int j = 0; j < HF_LEGS; j++)
    for (int i = 0; i < 3; i++)
      robot.leg[j].tau_max[i] = v;
}

static void setup(void) { TU_Ak80Robot(&robot); solver = FD_Create(); ck_assert_ptr_nonnull(solver); }
static void teardown(void) { FD_Destroy(solver); }

/* Every constraint of the method used, with a rounding tolerance. */
static void check_solution(const fd_problem *pb, const fd_result *r)
{
  ck_assert(TU_ResultFinite(r));
  ck_assert_double_le(r->residual, 1e-9);
  double w[6];
  FD_FeetWrench(pb, r->forces, w);
  for (int i = 0; i < 6; i++)
    ck_assert_double_eq_tol(w[i], -pb->load[i], 1e-9);
  const int N = robot.pyramid_facets;
  for (int j = 0; j < HF_LEGS; j++) {
    const double *f = r->forces[j];
    if (pb->mode[j] == HF_MODE_SWING) {
      ck_assert(f[0] == 0.0 && f[1] == 0.0 && f[2] == 0.0);
      continue;
    }
    for (int i = 0; i < 3; i++)
      ck_assert_double_le(fabs(r->torques[j][i]), robot.leg[j].tau_max[i] * (1 + 1e-9));
    if (pb->mode[j] != HF_MODE_STANCE)
      continue;
    ck_assert_double_ge(f[2], -1e-9);
    if (r->method == HF_METHOD_QP && robot.friction == HF_FRICTION_CONE) {
      ck_assert_double_le(hypot(f[0], f[1]), robot.mu * f[2] + 1e-9);   /* the cone itself */
    } else if (r->method == HF_METHOD_QP) {
      for (int k = 0; k < N; k++) {
        const double th = 2 * HF_PI * k / N;
        ck_assert_double_le(cos(th) * f[0] + sin(th) * f[1],
                            robot.mu * cos(HF_PI / N) * f[2] + 1e-9);
      }
    } else {
      ck_assert_double_le(hypot(f[0], f[1]), robot.mu * f[2] + 1e-9);
      ck_assert_double_eq_tol(f[0], r->k * f[2], 1e-9);   /* global ratio */
    }
  }
}

/* An FD_INFEASIBLE verdict, confirmed: relaxing the rows it names (a torque
 * limit raised a hundredfold, friction to mu = 5, no normal-force limit)
 * must make the same problem solvable, or name other rows, which are then
 * relaxed in turn (at most 4 rounds); and a solution found must meet the
 * relaxed limits. Returns 1 if confirmed. */
static int confirm_infeasible(const fd_problem *pb, hf_method method, const fd_result *r)
{
  hf_robot relaxed = robot;
  fd_result rr = *r;
  for (int round = 0; round < 4; round++) {
    if (rr.status != FD_INFEASIBLE || rr.reason != FD_R_CONSTRAINTS)
      return 0;
    for (int b = 0; b < 2; b++) {
      const fd_constraint_ref *c = &rr.bind[b];
      if (c->cls == FD_C_TORQUE && c->leg >= 1 && c->joint >= 0)
        relaxed.leg[c->leg - 1].tau_max[c->joint] *= 100.0;
      else if (c->cls == FD_C_FRICTION)
        relaxed.mu = 5.0;
      else if (c->cls == FD_C_FZ_MAX)
        relaxed.fz_max = 0.0;
      else if (b == 0)
        return 0;   /* an infeasible verdict must name at least one row */
    }
    if (FD_Solve(solver, &relaxed, pb, method, &rr) == FD_OK) {
      for (int j = 0; j < HF_LEGS; j++)
        for (int i = 0; i < 3; i++)
          ck_assert_double_le(fabs(rr.torques[j][i]), relaxed.leg[j].tau_max[i] * (1 + 1e-9));
      return 1;
    }
  }
  return 0;
}

/* The independent judge's steps: every feasible random problem reaches a
 * violation of exactly 0 within it (the accelerated descent converges). */
#define FEAS_ITERATIONS 20000
/* ... which takes about 30 ms a verdict here: it judges every 16th
 * infeasible verdict (32 of 505; all of them took 11 s of the suite and of
 * every known mutant run against test_fdist), the named rows' relaxation
 * judges every one */
#define FEAS_JUDGE_EVERY 16

static int last_infeasible;   /* of the last random_problems */

static void random_problems(pg_kind kind, hf_method method, int facets, int count)
{
  pg_rng rng;
  PG_Seed(&rng, 100 + (uint64_t)kind * 10 + (uint64_t)method);
  robot.pyramid_facets = facets;
  int ok = 0, tried = 0, infeasible = 0, confirmed = 0, other = 0;
  for (int n = 0; n < count; n++) {
    fd_problem pb;
    if (PG_Random(&rng, &robot, solver, kind, &pb) != 0)
      continue;
    fd_result r;
    tried++;
    const fd_status st = FD_Solve(solver, &robot, &pb, method, &r);
    ck_assert(TU_ResultFinite(&r));
    if (st == FD_OK) {
      ok++;
      check_solution(&pb, &r);
      /* the independent judge finds a feasible point too (every 40th: its
       * own control, that it does reach 0 where forces exist) */
      if (r.method == HF_METHOD_QP && ok % 40 == 0)
        ck_assert_double_eq(FEAS_MinViolation(&robot, &pb, FEAS_ITERATIONS), 0.0);
    } else if (st == FD_INFEASIBLE) {
      infeasible++;
      /* the rows named matter; and for the exact QP, whose verdict is about
       * every force in equilibrium, the independent judge finds none either */
      const int named = confirm_infeasible(&pb, method, &r);
      const int judged = r.method == HF_METHOD_QP && infeasible % FEAS_JUDGE_EVERY == 1;
      const double v = judged ? FEAS_MinViolation(&robot, &pb, FEAS_ITERATIONS) : 1.0;
      ck_assert_msg(v > 1e-6, "QP says infeasible, but forces within %g of every limit exist", v);
      confirmed += named;
    } else {
      other++;   /* the reduced method's own preconditions (|k| >= mu, normals) */
      ck_assert(method != HF_METHOD_QP);
    }
  }
  /* the generator is built to make mostly feasible problems; every
   * infeasible verdict is confirmed, and each set holds some */
  ck_assert_int_gt(ok, tried / 2);
  ck_assert_int_eq(ok + infeasible + other, tried);
  ck_assert_msg(confirmed == infeasible, "%d of %d infeasible verdicts confirmed", confirmed, infeasible);
  last_infeasible = infeasible;
}

START_TEST(random_reduced_tripod)
{
  random_problems(PG_TRIPOD, HF_METHOD_REDUCED, 4, 3000);
  ck_assert_int_gt(last_infeasible, 0);   /* some verdicts to confirm */
}
END_TEST
START_TEST(random_reduced_double) { random_problems(PG_DOUBLE, HF_METHOD_REDUCED, 4, 3000); }
END_TEST
/* on the tripods the QP is infeasible only through its pyramid (the
 * generator keeps inside the cone's reach): the pyramid's verdicts are
 * confirmed, and the cone's answers met */
START_TEST(random_qp_tripod)
{
  robot.friction = HF_FRICTION_PYRAMID;
  random_problems(PG_TRIPOD, HF_METHOD_QP, 4, 3000);
  ck_assert_int_gt(last_infeasible, 0);
  robot.friction = HF_FRICTION_CONE;
  random_problems(PG_TRIPOD, HF_METHOD_QP, 4, 3000);
}
END_TEST

/* The cone gives nothing away against a pyramid of 4, 8 or 16 facets
 * (its own first pyramid has 4; its fine one holds all three): where the
 * pyramid has an optimum the cone has one no worse, and it carries problems
 * the pyramid cannot (its objective no worse, to within the refinement's
 * tolerance). Pushes at the friction limit: a third along the
 * pyramid's vertices (0.985..1 mu: there it reaches the cone itself), a
 * third across its facets' middles (from 0.05 mu inside its reach,
 * mu cos(pi/N), to 0.995 mu), a third anywhere (0..0.9 mu). */
START_TEST(cone_never_worse_than_pyramid)
{
  fd_solver *other = FD_Create();
  pg_rng rng;
  PG_Seed(&rng, 4242);
  const int facet_counts[3] = {4, 8, 16};
  for (int c = 0; c < 3; c++) {
    hf_robot pyramid = robot;
    pyramid.friction = HF_FRICTION_PYRAMID;
    pyramid.pyramid_facets = facet_counts[c];
    const int N = facet_counts[c];
    int both = 0, cone_only = 0;
    for (int n = 0; n < 1500; n++) {
      fd_problem pb;
      if (PG_Random(&rng, &robot, solver, PG_SIX, &pb) != 0)
        continue;
      const int kind = n % 3, k = (int)PG_Uniform(&rng, 0.0, N - 1e-9);
      double ratio = PG_Uniform(&rng, 0.0, 0.9), dir = PG_Uniform(&rng, -HF_PI, HF_PI);
      if (kind < 2) {
        ratio = kind == 0 ? PG_Uniform(&rng, 0.985, 1.0) : PG_Uniform(&rng, cos(HF_PI / N) - 0.05, 0.995);
        dir = kind == 0 ? (2.0 * k + 1.0) * HF_PI / N : 2.0 * HF_PI * k / N;
        pb.load[3] = pb.load[4] = pb.load[5] = 0.0;
      }
      pb.load[0] = ratio * robot.mu * fabs(pb.load[2]) * cos(dir);
      pb.load[1] = ratio * robot.mu * fabs(pb.load[2]) * sin(dir);
      fd_result rc, rp;
      const fd_status sc = FD_Solve(solver, &robot, &pb, HF_METHOD_QP, &rc);
      const fd_status sp = FD_Solve(other, &pyramid, &pb, HF_METHOD_QP, &rp);
      if (sp == FD_OK) {
        ck_assert_msg(sc == FD_OK, "%d facets: the pyramid holds problem %d, the cone says %s %g %g %g %g act %d", N, n,
                      FD_StatusName(sc), rc.cert.kkt[0], rc.cert.kkt[1], rc.cert.kkt[2], rc.cert.kkt[3], rc.cert.active);
        /* no worse, up to the refinement's own tolerance (its facets end
         * within 0.05 % of the cone, where the pyramid's vertex is on it) */
        ck_assert_double_le(rc.objective, rp.objective + 1e-3 * fabs(rp.objective));
        both++;
      } else if (sc == FD_OK) {
        ck_assert_double_le(rc.residual, 1e-9);
        for (int j = 0; j < HF_LEGS; j++)
          ck_assert_double_le(hypot(rc.forces[j][0], rc.forces[j][1]), robot.mu * rc.forces[j][2] + 1e-9);
        cone_only++;
      }
    }
    ck_assert_msg(both > 100 && cone_only > 0, "%d facets: both ok %d, the cone alone %d", N, both, cone_only);
  }
  FD_Destroy(other);
}
END_TEST
/* six and four legs with tight limits (tau_max 4.5 and 9 N m, mu 0.3): infeasible
 * verdicts of the exact QP on more legs, each confirmed */
START_TEST(random_qp_tight_limits)
{
  robot.mu = 0.3;
  every_tau_max(4.5);
  random_problems(PG_SIX, HF_METHOD_QP, 8, 1000);
  const int six = last_infeasible;
  /* double support: the outgoing tripod's own solution must exist at the
   * limits (the generator), so they are looser there */
  every_tau_max(9.0);
  random_problems(PG_DOUBLE, HF_METHOD_QP, 8, 1000);
  ck_assert_msg(six > 0 && last_infeasible > 0, "infeasible: %d six-leg, %d four-leg", six, last_infeasible);
}
END_TEST
START_TEST(random_qp_double) { random_problems(PG_DOUBLE, HF_METHOD_QP, 8, 2000); }
END_TEST
START_TEST(random_qp_six_8_facets) { random_problems(PG_SIX, HF_METHOD_QP, 8, 3000); }
END_TEST
START_TEST(random_auto_torque_weights)
{
  robot.weights = HF_WEIGHTS_TORQUE;
  robot.femur_mass = 0.3;
  robot.tibia_mass = 0.2;
  random_problems(PG_TRIPOD, HF_METHOD_AUTO, 6, 2000);
  random_problems(PG_SIX, HF_METHOD_AUTO, 6, 1000);
}
END_TEST

/* --- optimality, judged without the solver's own objective code --------- */

/* Height of leg j's point at q with link lengths (femur, tibia) scaled. */
static double link_z(int j, const double q[3], double femur, double tibia)
{
  hf_robot r = robot;
  r.l2 *= femur;
  r.l3 *= tibia;
  double p[3];
  KIN_Forward(&r, j, q, p);
  return p[2];
}

/* The torque that holds leg j's own weight at q: dV/dq of the links'
 * potential energy, centres at mid-length, by central differences. */
static void holding_torque(int j, const double q[3], double tg[3])
{
  const double h = 1e-6;
  for (int i = 0; i < 3; i++) {
    double qp[3] = {q[0], q[1], q[2]}, qm[3] = {q[0], q[1], q[2]};
    qp[i] += h;
    qm[i] -= h;
    const double vp = robot.femur_mass * link_z(j, qp, 0.5, 0.0) + robot.tibia_mass * link_z(j, qp, 1.0, 0.5);
    const double vm = robot.femur_mass * link_z(j, qm, 0.5, 0.0) + robot.tibia_mass * link_z(j, qm, 1.0, 0.5);
    tg[i] = robot.gravity * (vp - vm) / (2 * h);
  }
}

/* The objective as fdist.h states it, from first principles: per stance
 * leg 1/2 |J^T f|^2_w - tau_g^T w J^T f (torque weights), or
 * 1/2 |f|^2 - tau_g^T J^T f (identity); J from the kinematics at IK angles. */
static double objective_of(const fd_problem *pb, const double forces[HF_LEGS][3])
{
  double q[HF_LEGS][HF_JOINTS], jac[HF_LEGS][3][HF_JOINTS];
  kin_status ks[HF_LEGS];
  int bad[HF_LEGS];
  KIN_InverseAll(&robot, pb->feet, q, jac, ks, bad);
  double obj = 0;
  for (int j = 0; j < HF_LEGS; j++) {
    if (pb->mode[j] != HF_MODE_STANCE)
      continue;
    double tg[3], jtf[3];
    holding_torque(j, q[j], tg);
    for (int i = 0; i < 3; i++)
      jtf[i] = jac[j][0][i] * forces[j][0] + jac[j][1][i] * forces[j][1] + jac[j][2][i] * forces[j][2];
    for (int i = 0; i < 3; i++) {
      const double w = robot.weights == HF_WEIGHTS_TORQUE ? robot.q_weight[i] : 1.0;
      if (robot.weights == HF_WEIGHTS_TORQUE)
        obj += 0.5 * w * jtf[i] * jtf[i];
      obj -= tg[i] * w * jtf[i];
    }
    if (robot.weights != HF_WEIGHTS_TORQUE)
      obj += 0.5 * (forces[j][0] * forces[j][0] + forces[j][1] * forces[j][1] + forces[j][2] * forces[j][2]);
  }
  return obj;
}

/* Both weightings, with and without the legs' weight: each QP solution's
 * objective is the one stated, and no worse than the other weighting's
 * solution, a feasible point of the same constraints. */
START_TEST(qp_objective_and_optimality)
{
  pg_rng rng;
  PG_Seed(&rng, 11);
  robot.pyramid_facets = 8;
  int compared = 0;
  /* no leg weight; both links; the femur alone; the tibia alone */
  const double femur[4] = {0.0, 0.4, 0.4, 0.0}, tibia[4] = {0.0, 0.25, 0.0, 0.25};
  for (int masses = 0; masses < 4; masses++) {
    robot.femur_mass = femur[masses];
    robot.tibia_mass = tibia[masses];
    for (int n = 0; n < 250; n++) {
      fd_problem pb;
      if (PG_Random(&rng, &robot, solver, n % 2 ? PG_SIX : PG_TRIPOD, &pb) != 0)
        continue;
      fd_result r[2];
      fd_status st[2];
      for (int wgt = 0; wgt < 2; wgt++) {
        robot.weights = wgt ? HF_WEIGHTS_TORQUE : HF_WEIGHTS_IDENTITY;
        st[wgt] = FD_Solve(solver, &robot, &pb, HF_METHOD_QP, &r[wgt]);
        if (st[wgt] == FD_OK) {
          const double mine = objective_of(&pb, (const double(*)[3])r[wgt].forces);
          ck_assert_msg(fabs(mine - r[wgt].objective) <= 1e-6 * (1 + fabs(mine)),
                        "%s weights, masses %d: objective %.9g reported, %.9g stated", wgt ? "torque" : "identity",
                        masses, r[wgt].objective, mine);
        }
      }
      if (st[0] != FD_OK || st[1] != FD_OK)
        continue;
      for (int wgt = 0; wgt < 2; wgt++) {
        robot.weights = wgt ? HF_WEIGHTS_TORQUE : HF_WEIGHTS_IDENTITY;
        const double own = objective_of(&pb, (const double(*)[3])r[wgt].forces);
        const double other = objective_of(&pb, (const double(*)[3])r[1 - wgt].forces);
        ck_assert_msg(own <= other + 1e-7 * (1 + fabs(own)), "%s weights: %.9g, the other's solution %.9g",
                      wgt ? "torque" : "identity", own, other);
      }
      /* the weightings differ: so do the solutions (the flag is honoured) */
      double diff = 0;
      for (int j = 0; j < HF_LEGS; j++)
        for (int c = 0; c < 3; c++)
          diff = fmax(diff, fabs(r[0].forces[j][c] - r[1].forces[j][c]));
      ck_assert_double_gt(diff, 1e-3);
      compared++;
    }
  }
  ck_assert_int_gt(compared, 600);
}
END_TEST

START_TEST(warm_equals_cold)
{
  pg_rng rng;
  PG_Seed(&rng, 7);
  fd_solver *cold = FD_Create();
  FD_SetWarmStart(cold, 0);
  /* limits low enough that rows are active, so there is a set to reuse */
  robot.pyramid_facets = 8;
  robot.mu = 0.3;
  every_tau_max(6.0);
  int warm_used = 0, feasible = 0;
  fd_problem pb;
  PG_Random(&rng, &robot, solver, PG_SIX, &pb);
  for (int n = 0; n < 2000; n++) {
    /* a slowly drifting stance, as cycle follows cycle */
    for (int i = 0; i < 6; i++)
      pb.load[i] += PG_Uniform(&rng, -0.5, 0.5);
    fd_result rw, rc;
    const fd_status sw = FD_Solve(solver, &robot, &pb, HF_METHOD_QP, &rw);
    const fd_status sc = FD_Solve(cold, &robot, &pb, HF_METHOD_QP, &rc);
    ck_assert_int_eq(sw, sc);
    warm_used += rw.warm_started;
    feasible += sw == FD_OK;
    for (int j = 0; j < HF_LEGS; j++)
      for (int c = 0; c < 3; c++)
        ck_assert_double_eq_tol(rw.forces[j][c], rc.forces[j][c], 1e-9);
  }
  ck_assert_int_gt(feasible, 1500);
  ck_assert_int_gt(warm_used, 1000);
  FD_Destroy(cold);
}
END_TEST

static void paper_stance(fd_problem *pb, double reach)
{
  memset(pb, 0, sizeof *pb);
  for (int j = 0; j < HF_LEGS; j++) {
    const hf_leg_model *m = &robot.leg[j];
    pb->feet[j][0] = m->hip[0] + reach * cos(m->yaw);
    pb->feet[j][1] = m->hip[1] + reach * sin(m->yaw);
    pb->feet[j][2] = -0.35;
    pb->mode[j] = j < 3 ? HF_MODE_STANCE : HF_MODE_SWING;
  }
  const double load[6] = {-5, 10, -250, 3, 1, 2};
  memcpy(pb->load, load, sizeof load);
}

/* The reduced method's lateral friction, both sides: a sideways load in
 * either direction until |f_y| = mu* f_z binds on some leg; every solution
 * keeps |f_y| <= mu* f_z (mu* = sqrt(mu^2 - k^2)), and each side is seen
 * binding while the tripod can still carry the load. */
START_TEST(reduced_lateral_friction_binds_both_ways)
{
  every_tau_max(80.0);   /* strong motors: friction binds before a torque does */
  for (int side = -1; side <= 1; side += 2) {
    int bound = 0;
    for (double fy = 0.0; fy <= 200.0 && !bound; fy += 2.0) {
      fd_problem pb;
      paper_stance(&pb, 0.1);
      pb.load[0] = 0.0;
      pb.load[1] = side * fy;
      pb.load[3] = pb.load[4] = pb.load[5] = 0.0;
      fd_result r;
      if (FD_Solve(solver, &robot, &pb, HF_METHOD_REDUCED, &r) != FD_OK)
        break;
      for (int j = 0; j < 3; j++) {
        const double fz = r.forces[j][2], lim = r.mu_star * fz;
        ck_assert_double_le(fabs(r.forces[j][1]), lim + 1e-9);
        bound |= fabs(fabs(r.forces[j][1]) - lim) < 1e-6 * (1 + fz) && fz > 1.0 &&
                 (r.forces[j][1] > 0) == (side < 0);   /* the feet push against the load */
      }
    }
    ck_assert_msg(bound, "the %s side of the lateral friction never bound", side < 0 ? "-y" : "+y");
  }
}
END_TEST

/* A normal-force limit below a tripod's share: infeasible, naming it */
START_TEST(fz_max_named_when_it_binds)
{
  fd_problem pb;
  paper_stance(&pb, 0.1);
  robot.fz_max = 50.0;   /* a tripod carries about 83 N a foot */
  fd_result r;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_QP, &r), FD_INFEASIBLE);
  ck_assert(r.bind[0].cls == FD_C_FZ_MAX || r.bind[1].cls == FD_C_FZ_MAX);
  ck_assert(confirm_infeasible(&pb, HF_METHOD_QP, &r));
  robot.fz_max = 120.0;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_QP, &r), FD_OK);
  for (int j = 0; j < 3; j++)
    ck_assert_double_le(r.forces[j][2], 120.0 + 1e-9);
}
END_TEST

/* The normal-force limit is along each foot's contact normal: on ground
 * tilted 20 degrees about y, six feet down, the bound holds for n . f (not
 * f_z), and binds at the feet that carried most. */
START_TEST(fz_max_along_a_tilted_normal)
{
  fd_problem pb;
  paper_stance(&pb, 0.1);
  const double tilt = 20.0 * HF_PI / 180.0, n[3] = {sin(tilt), 0.0, cos(tilt)};
  for (int j = 0; j < HF_LEGS; j++) {
    memcpy(pb.normals[j], n, sizeof n);
    pb.mode[j] = HF_MODE_STANCE;   /* six feet: room to move load off the ones that carry most */
  }
  const double load[6] = {0, 0, -250, 15, 0, 0};   /* a roll moment: one side carries more */
  memcpy(pb.load, load, sizeof load);
  fd_result r;
  robot.fz_max = 0.0;
  robot.mu = 1.0;   /* friction out of the way: the normal-force row is what is judged */
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_QP, &r), FD_OK);
  double most = 0.0, sum = 0.0;
  for (int j = 0; j < HF_LEGS; j++) {
    const double fn = n[0] * r.forces[j][0] + n[1] * r.forces[j][1] + n[2] * r.forces[j][2];
    most = fmax(most, fn);
    sum += fn;
  }
  robot.fz_max = 0.5 * (most + sum / HF_LEGS);   /* between the mean and the most */
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_QP, &r), FD_OK);
  int binds = 0;
  for (int j = 0; j < HF_LEGS; j++) {
    const double fn = n[0] * r.forces[j][0] + n[1] * r.forces[j][1] + n[2] * r.forces[j][2];
    ck_assert_double_le(fn, robot.fz_max + 1e-9);
    binds |= fabs(fn - robot.fz_max) < 1e-6 * robot.fz_max;
  }
  ck_assert_msg(binds, "the normal-force limit %.3f N never binds", robot.fz_max);
}
END_TEST

START_TEST(literal_paper_parameters_are_infeasible)
{
  /* tau_max = 10 N m: the femur cannot hold the tripod's share, at any
   * reach from 0.02 to 0.2 m (docs/design.md section 2) */
  ROB_SetPaperDefaults(&robot);
  for (double reach = 0.02; reach <= 0.2001; reach += 0.02) {
    fd_problem pb;
    paper_stance(&pb, reach);
    fd_result r;
    ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_INFEASIBLE);
    ck_assert_int_eq(r.reason, FD_R_CONSTRAINTS);
    ck_assert(r.bind[0].cls == FD_C_TORQUE || r.bind[1].cls == FD_C_TORQUE);
    ck_assert(TU_ResultFinite(&r));
    char why[256];
    FD_DescribeResult(&r, why, sizeof why);
    ck_assert_ptr_nonnull(strstr(why, "torque limit"));
  }
  /* mu = 0.05 (the other reading of the table), even with ample torque:
   * the tripod cannot make the yaw moment */
  TU_Ak80Robot(&robot);
  every_tau_max(100.0);
  robot.mu = 0.05;
  fd_problem pb;
  paper_stance(&pb, 0.1);
  fd_result r;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_INFEASIBLE);
  ck_assert(r.bind[0].cls == FD_C_FRICTION || r.bind[1].cls == FD_C_FRICTION);
}
END_TEST

typedef struct {
  double prev[HF_LEGS][3];
  int prev_phase, have;
  double within, at_switch;
  long not_ok;
} continuity;

static void on_tick(const pc_tick *tk, void *vctx)
{
  continuity *c = vctx;
  c->not_ok += tk->result->status != FD_OK;
  if (c->have) {
    double step = 0.0;
    for (int j = 0; j < HF_LEGS; j++)
      for (int k = 0; k < 3; k++)
        step = fmax(step, fabs(tk->result->forces[j][k] - c->prev[j][k]));
    if ((int)tk->state->phase == c->prev_phase)
      c->within = fmax(c->within, step);
    else
      c->at_switch = fmax(c->at_switch, step);
  }
  memcpy(c->prev, tk->result->forces, sizeof c->prev);
  c->prev_phase = (int)tk->state->phase;
  c->have = 1;
}

START_TEST(gait_forces_continuous)
{
  pc_scenario sc;
  PC_SetPaperDefaults(&sc);
  const hf_method methods[2] = {HF_METHOD_AUTO, HF_METHOD_QP};
  for (int m = 0; m < 2; m++) {
    continuity c;
    memset(&c, 0, sizeof c);
    const long failed = PC_Run(&sc, &robot, solver, 500.0, 2 * PC_Period(&sc), methods[m], NULL,
                               on_tick, &c);
    ck_assert_int_eq(failed, 0);
    ck_assert_double_gt(c.within, 0.0);
    /* tripod -> double support -> tripod: no jump at a switch larger than
     * the largest change within a phase */
    ck_assert_double_le(c.at_switch, c.within);
  }
}
END_TEST

static void expect(const fd_problem *pb, hf_method m, fd_status st, fd_reason reason, int leg)
{
  fd_result r;
  ck_assert_int_eq(FD_Solve(solver, &robot, pb, m, &r), st);
  ck_assert_int_eq(r.reason, reason);
  if (leg) {
    ck_assert_int_eq(r.reason_leg, leg);
  } else {   /* a reason of the whole problem names no leg and no joint */
    ck_assert_int_eq(r.reason_leg, 0);
    ck_assert_int_eq(r.reason_joint, -1);
  }
  ck_assert(TU_ResultFinite(&r));
  if (st != FD_OK) {   /* a failed solve reports nothing it did not find */
    ck_assert_double_eq(r.objective, 0.0);
    ck_assert_double_eq(r.residual, 0.0);
    for (int j = 0; j < HF_LEGS; j++)
      for (int c = 0; c < 3; c++)
        ck_assert_double_eq(r.forces[j][c], 0.0);
  }
  char why[256];
  ck_assert_int_gt(FD_DescribeResult(&r, why, sizeof why), 0);
}

/* Fewer than 3 stance legs carry nothing, and may when nothing is asked of
 * them: every leg in swing with no load (a robot on its belly, or on a
 * stand), two stance legs with none, the unloading legs carrying it all;
 * with a load to carry they are refused, named. */
START_TEST(fewer_than_three_stance_legs)
{
  fd_problem base, pb;
  paper_stance(&base, 0.1);
  fd_result r;
  pb = base;
  for (int j = 0; j < HF_LEGS; j++)
    pb.mode[j] = HF_MODE_SWING;
  memset(pb.load, 0, sizeof pb.load);
  for (int m = 0; m < 3; m++) {
    const hf_method methods[3] = {HF_METHOD_AUTO, HF_METHOD_QP, HF_METHOD_REDUCED};
    ck_assert_int_eq(FD_Solve(solver, &robot, &pb, methods[m], &r), FD_OK);
    ck_assert(TU_ResultFinite(&r));
    for (int j = 0; j < HF_LEGS; j++)
      for (int c = 0; c < 3; c++)
        ck_assert(r.forces[j][c] == 0.0 && r.torques[j][c] == 0.0);
  }
  pb.mode[0] = pb.mode[1] = HF_MODE_STANCE;   /* two feet down, nothing asked */
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_OK);
  ck_assert(r.forces[0][2] == 0.0 && r.forces[1][2] == 0.0);
  pb.load[2] = -1e-3;   /* a milligram's weight is a load to carry */
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_INVALID);
  ck_assert_int_eq(r.reason, FD_R_TOO_FEW_STANCE);
  char why[256];
  FD_DescribeResult(&r, why, sizeof why);
  ck_assert_msg(strstr(why, "2 stance legs with a load to carry") != NULL, "%s", why);
  /* the unloading tripod carrying the whole load at delta = 1, the other
   * in swing: nothing is asked of stance legs, and none is needed */
  pb = base;
  fd_result tripod;
  ck_assert_int_eq(FD_Solve(solver, &robot, &base, HF_METHOD_AUTO, &tripod), FD_OK);
  for (int j = 0; j < HF_LEGS; j++) {
    pb.mode[j] = base.mode[j] == HF_MODE_STANCE ? HF_MODE_UNLOADING : HF_MODE_SWING;
    memcpy(pb.latched[j], tripod.forces[j], sizeof pb.latched[j]);
  }
  pb.delta = 1.0;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_OK);
  ck_assert_double_le(r.residual, 1e-9);
  /* loading legs with nothing to carry: beside fewer than 3 stance legs
   * too (a foot put down from the belly on a ramp) */
  fd_problem lo = base;
  for (int j = 0; j < HF_LEGS; j++)
    lo.mode[j] = j < 2 ? HF_MODE_STANCE : j == 2 ? HF_MODE_LOADING : HF_MODE_SWING;
  memset(lo.load, 0, sizeof lo.load);
  lo.lambda = 0.5;
  ck_assert_int_eq(FD_Solve(solver, &robot, &lo, HF_METHOD_AUTO, &r), FD_OK);
  lo.load[2] = -250.0;   /* with the weight: refused, named */
  ck_assert_int_eq(FD_Solve(solver, &robot, &lo, HF_METHOD_AUTO, &r), FD_INVALID);
  ck_assert_int_eq(r.reason, FD_R_LOADING_ALONE);
  pb.delta = 0.9;   /* then they no longer carry it all: refused */
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_INVALID);
  ck_assert_int_eq(r.reason, FD_R_TOO_FEW_STANCE);
}
END_TEST

START_TEST(bad_input_classes)
{
  fd_problem pb, base;
  paper_stance(&base, 0.1);
  pb = base; pb.feet[2][1] = NAN;
  expect(&pb, HF_METHOD_AUTO, FD_INVALID, FD_R_FOOT_NOT_FINITE, 3);
  pb = base; pb.load[4] = INFINITY;
  expect(&pb, HF_METHOD_AUTO, FD_INVALID, FD_R_LOAD_NOT_FINITE, 0);
  pb = base; pb.mode[5] = (hf_leg_mode)7;
  expect(&pb, HF_METHOD_AUTO, FD_INVALID, FD_R_BAD_MODE, 6);
  pb = base; pb.mode[0] = HF_MODE_SWING;
  expect(&pb, HF_METHOD_AUTO, FD_INVALID, FD_R_TOO_FEW_STANCE, 0);
  pb = base; for (int j = 0; j < 6; j++) pb.mode[j] = HF_MODE_STANCE;
  expect(&pb, HF_METHOD_REDUCED, FD_INVALID, FD_R_REDUCED_NOT_TRIPOD, 0);
  pb = base; pb.mode[4] = HF_MODE_UNLOADING; pb.delta = 1.5;
  expect(&pb, HF_METHOD_AUTO, FD_INVALID, FD_R_BAD_DELTA, 0);
  pb = base; pb.mode[4] = HF_MODE_UNLOADING; pb.delta = 0.5; pb.latched[4][0] = NAN;
  expect(&pb, HF_METHOD_AUTO, FD_INVALID, FD_R_LATCHED_NOT_FINITE, 5);
  pb = base; pb.load[0] = -200;   /* |k| = 0.8 >= mu */
  expect(&pb, HF_METHOD_REDUCED, FD_INVALID, FD_R_RATIO_EXCEEDS_MU, 0);
  pb = base; pb.feet[1][0] += 1.0;
  expect(&pb, HF_METHOD_AUTO, FD_UNREACHABLE, FD_R_OUT_OF_REACH, 2);
  pb = base;   /* stance leg 1 with its foot behind the hip: past the yaw limit */
  pb.feet[0][0] = -0.2;
  pb.feet[0][1] = 0.20;
  expect(&pb, HF_METHOD_AUTO, FD_UNREACHABLE, FD_R_JOINT_LIMIT, 1);
  /* an unloading leg whose latched force, scaled by delta, is past a
   * motor's limit: named by its leg and joint, with the torque it needs */
  for (int j = 3; j < 6; j++) {
    pb = base; pb.mode[j] = HF_MODE_UNLOADING; pb.delta = 0.5;
    pb.latched[j][2] = -4000.0;
    expect(&pb, HF_METHOD_AUTO, FD_INFEASIBLE, FD_R_UNLOADING_TORQUE, j + 1);
    fd_result ru;
    FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &ru);
    ck_assert(ru.reason_joint >= 0 && ru.reason_joint < 3);
    ck_assert_double_gt(fabs(ru.reason_value), robot.leg[j].tau_max[ru.reason_joint]);
    char why[256], want[64];
    FD_DescribeResult(&ru, why, sizeof why);
    snprintf(want, sizeof want, "leg %d %s: latched force x delta needs", j + 1, ROB_JointName(ru.reason_joint));
    ck_assert_msg(strstr(why, want) != NULL, "%s", why);
  }
  pb = base; pb.load[2] = 250;   /* the feet would have to pull */
  expect(&pb, HF_METHOD_REDUCED, FD_INFEASIBLE, FD_R_MUST_PULL, 0);
  /* collinear stance feet cannot resist a moment about their line */
  pb = base;
  const double line[3][3] = {{0.05, 0.3, -0.35}, {0.0, 0.3, -0.35}, {-0.05, 0.3, -0.35}};
  robot.leg[1].hip[1] = robot.leg[2].hip[1] = 0.25;   /* legs 2, 3 moved to the left side */
  robot.leg[1].yaw = robot.leg[2].yaw = HF_PI / 2;
  memcpy(pb.feet[0], line[0], sizeof line[0]);
  pb.feet[1][0] = 0.305; pb.feet[1][1] = 0.3; pb.feet[1][2] = -0.35;
  pb.feet[2][0] = -0.305; pb.feet[2][1] = 0.3; pb.feet[2][2] = -0.35;
  expect(&pb, HF_METHOD_QP, FD_DEGENERATE, FD_R_RANK, 0);
  expect(&pb, HF_METHOD_REDUCED, FD_DEGENERATE, FD_R_RANK, 0);
  /* three collinear feet: rank 5 of 6 (no moment about their line), both methods */
  fd_result r;
  FD_Solve(solver, &robot, &pb, HF_METHOD_QP, &r);
  ck_assert_double_eq(r.reason_value, 5.0);
  FD_Solve(solver, &robot, &pb, HF_METHOD_REDUCED, &r);
  ck_assert_double_eq(r.reason_value, 5.0);
}
END_TEST

START_TEST(swing_legs_do_not_block_the_stance)
{
  /* a swing target out of reach or on the yaw axis leaves the stance
   * forces exactly as they are: a warning, not a failure */
  fd_problem pb;
  paper_stance(&pb, 0.1);
  fd_result ref, r;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &ref), FD_OK);
  ck_assert_int_eq(ref.reason, FD_R_NONE);
  pb.feet[4][0] += 2.0;   /* leg 5 swings to a target 2 m away */
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_OK);
  ck_assert_int_eq(r.reason, FD_R_OUT_OF_REACH);
  ck_assert_int_eq(r.reason_leg, 5);
  ck_assert_int_eq(r.kin[4], KIN_OUT_OF_REACH);
  char why[256];
  FD_DescribeResult(&r, why, sizeof why);
  ck_assert_ptr_nonnull(strstr(why, "warning: leg 5 (swing)"));
  for (int j = 0; j < HF_LEGS; j++)
    for (int c = 0; c < 3; c++)
      ck_assert_double_eq(r.forces[j][c], ref.forces[j][c]);
  ck_assert(TU_ResultFinite(&r));
  /* leg 4 swinging right below its hip yaw axis: q1 undefined, 0 chosen */
  paper_stance(&pb, 0.1);
  pb.feet[3][0] = robot.leg[3].hip[0];
  pb.feet[3][1] = robot.leg[3].hip[1];
  pb.feet[3][2] = -0.3;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_OK);
  ck_assert_int_eq(r.reason, FD_R_NONE);
  ck_assert_int_eq(r.kin[3], KIN_SINGULAR);
  ck_assert_double_eq(r.joints[3][0], 0.0);
}
END_TEST

START_TEST(double_support_at_delta_one)
{
  /* delta = 1 with the latched forces of the same geometry: the incoming
   * tripod carries nothing, the outgoing one everything (W~ = 0) */
  fd_problem pb;
  paper_stance(&pb, 0.1);
  fd_result tri;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &tri), FD_OK);
  for (int j = 0; j < HF_LEGS; j++) {
    pb.mode[j] = j < 3 ? HF_MODE_UNLOADING : HF_MODE_STANCE;
    memcpy(pb.latched[j], tri.forces[j], sizeof pb.latched[j]);
  }
  pb.delta = 1.0;
  fd_result r;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_REDUCED, &r), FD_OK);
  for (int j = 0; j < HF_LEGS; j++)
    for (int c = 0; c < 3; c++)
      ck_assert_double_eq_tol(r.forces[j][c], j < 3 ? tri.forces[j][c] : 0.0, 1e-9);
  ck_assert_double_le(r.residual, 1e-9);
}
END_TEST

/* Loading legs (docs/design.md section 3.2): the blend (1 - lambda) x the
 * distribution without them + lambda x the one with them in stance; at 0
 * and 1 the two themselves; in equilibrium and within every limit
 * between; lambda outside [0, 1] refused, named. */
START_TEST(loading_blends_two_distributions)
{
  fd_problem pb;
  paper_stance(&pb, 0.1);
  fd_result off, on, r;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &off), FD_OK);   /* legs 4-6 in the air */
  for (int j = 3; j < HF_LEGS; j++)
    pb.mode[j] = HF_MODE_STANCE;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &on), FD_OK);    /* all six */
  double moved = 0.0;
  for (int j = 0; j < HF_LEGS; j++)
    moved = fmax(moved, fabs(on.forces[j][2] - off.forces[j][2]));
  ck_assert_msg(moved > 20.0, "the landing moves %g N: the test is not vacuous", moved);
  for (int j = 3; j < HF_LEGS; j++)
    pb.mode[j] = HF_MODE_LOADING;
  const double lambdas[] = {0.0, 0.25, 0.5, 0.9, 1.0};
  for (size_t k = 0; k < sizeof lambdas / sizeof lambdas[0]; k++) {
    const double l = lambdas[k];
    pb.lambda = l;
    ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_OK);
    for (int j = 0; j < HF_LEGS; j++)
      for (int c = 0; c < 3; c++) {
        ck_assert_double_eq_tol(r.forces[j][c], (1 - l) * off.forces[j][c] + l * on.forces[j][c], 1e-9);
        ck_assert_double_eq_tol(r.torques[j][c], (1 - l) * off.torques[j][c] + l * on.torques[j][c], 1e-9);
        ck_assert(fabs(r.torques[j][c]) <= robot.leg[j].tau_max[c] + 1e-9);
      }
    double w[6];
    FD_FeetWrench(&pb, r.forces, w);   /* the loading legs count: what the feet supply */
    for (int i = 0; i < 6; i++)
      ck_assert_double_eq_tol(w[i], -pb.load[i], 1e-7);
    for (int j = 0; j < HF_LEGS; j++)   /* inside the cone about the normal (z here) */
      ck_assert(hypot(r.forces[j][0], r.forces[j][1]) <= robot.mu * r.forces[j][2] + 1e-9);
  }
  /* loading legs need stance legs beside them below lambda = 1 */
  for (int j = 0; j < HF_LEGS; j++)
    pb.mode[j] = j < 4 ? HF_MODE_LOADING : HF_MODE_STANCE;
  pb.lambda = 0.5;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_INVALID);
  ck_assert_int_eq(r.reason, FD_R_LOADING_ALONE);
  pb.lambda = 1.0;   /* at 1 the distribution with them alone: all six in stance */
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_OK);
  for (int j = 0; j < HF_LEGS; j++)
    pb.mode[j] = j < 3 ? HF_MODE_STANCE : HF_MODE_LOADING;
  const double bad[] = {-0.1, 1.5, NAN};
  for (size_t k = 0; k < 3; k++) {
    pb.lambda = bad[k];
    ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r), FD_INVALID);
    ck_assert_int_eq(r.reason, FD_R_BAD_LAMBDA);
    char why[256];
    FD_DescribeResult(&r, why, sizeof why);
    ck_assert_msg(strstr(why, "lambda") != NULL, "%s", why);
    ck_assert(TU_ResultFinite(&r));
  }
}
END_TEST

/* The QP accepts an equality row it finds dependent when its slack is
 * small relative to the forces times the lever arms; on collinear feet
 * with a moment about their line that is off by a little, the forces it
 * returns miss equilibrium by 2.8e-7 N m. FD_Solve must not call that ok
 * (issue 11: the residual was computed and never used). */
START_TEST(residual_above_tolerance_is_not_ok)
{
  robot.mu = 2.0;
  every_tau_max(1000.0);
  fd_problem pb;
  memset(&pb, 0, sizeof pb);
  const double feet[HF_LEGS][3] = {
      {0.07550487553736437, 0.5022077439237767, -0.34625138305363473},
      {0.3825, -0.3137, -0.35}, {-0.3825, -0.3137, -0.35}, {0, -0.35, -0.35},
      {0.42126466322902745, 0.4886878123493086, -0.34625138305363473},
      {-0.22892091043532162, 0.5141114294949997, -0.34625138305363473}};
  const double load[6] = {0, 0, -235.4437887257799, -116.24611703766489, 68.81219392230577, 0};
  memcpy(pb.feet, feet, sizeof feet);
  memcpy(pb.load, load, sizeof load);
  pb.mode[0] = pb.mode[4] = pb.mode[5] = HF_MODE_STANCE;
  fd_result r;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_QP, &r), FD_DEGENERATE);
  ck_assert_int_eq(r.reason, FD_R_RESIDUAL);
  const double tol = FD_RESIDUAL_TOL * (1.0 + 235.4437887257799);
  ck_assert_double_gt(r.residual, tol);
  ck_assert_double_eq(r.reason_value, r.residual);
  ck_assert(TU_ResultFinite(&r));
  for (int j = 0; j < HF_LEGS; j++)
    ck_assert(r.forces[j][0] == 0.0 && r.forces[j][1] == 0.0 && r.forces[j][2] == 0.0);
  char why[256];
  FD_DescribeResult(&r, why, sizeof why);
  ck_assert_msg(strstr(why, "equilibrium residual") != NULL, "%s", why);
  /* the same stance with the moment exactly consistent is ok */
  double w[6] = {0, 0, 0, 0, 0, 0};
  const double fz[3] = {80.0, 70.0, 85.4437887257799};
  const int legs[3] = {0, 4, 5};
  for (int a = 0; a < 3; a++) {
    const double *p = feet[legs[a]];
    w[2] += fz[a];
    w[3] += p[1] * fz[a];
    w[4] -= p[0] * fz[a];
  }
  for (int i = 0; i < 6; i++)
    pb.load[i] = -w[i];
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_QP, &r), FD_OK);
  ck_assert_double_le(r.residual, FD_RESIDUAL_TOL * (1.0 + w[2]));
}
END_TEST

/* tau_margin: what the drive adds on top of the feed-forward (Kd |qd|) is
 * taken off the torque bounds, so |tau| + margin stays within tau_max
 * (issue 11); a margin past the limit leaves no feasible distribution. */
/* The baseline (HF_METHOD_PINV): equilibrium exactly, the least norm of
 * every force that balances the load (no more than the exact QP's with the
 * same identity objective, which also balances it), and its torques
 * clamped, even where that breaks the balance. */
START_TEST(pinv_baseline_least_norm_and_clamped)
{
  for (int six = 0; six <= 1; six++) {
    fd_problem pb;
    paper_stance(&pb, 0.10);
    for (int j = 0; j < HF_LEGS; j++)
      pb.mode[j] = six || j < 3 ? HF_MODE_STANCE : HF_MODE_SWING;
    fd_result pinv, qp;
    ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_PINV, &pinv), FD_OK);
    ck_assert_int_eq(pinv.method, HF_METHOD_PINV);
    ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_QP, &qp), FD_OK);
    double w[6], norm_pinv = 0, norm_qp = 0;
    FD_FeetWrench(&pb, pinv.forces, w);
    for (int i = 0; i < 6; i++)
      ck_assert_double_eq_tol(w[i], -pb.load[i], 1e-9);
    for (int j = 0; j < HF_LEGS; j++)
      for (int k = 0; k < 3; k++) {
        norm_pinv += pinv.forces[j][k] * pinv.forces[j][k];
        norm_qp += qp.forces[j][k] * qp.forces[j][k];
      }
    ck_assert_double_le(norm_pinv, norm_qp * (1 + 1e-9));
    /* least norm: no null-space direction of the rows lowers it (a pair of
     * opposite forces along the line between two feet balances itself) */
    const int a = 0, b = 1;
    double d[3];
    for (int k = 0; k < 3; k++)
      d[k] = pb.feet[b][k] - pb.feet[a][k];
    double grad = 0;
    for (int k = 0; k < 3; k++)
      grad += d[k] * (pinv.forces[a][k] - pinv.forces[b][k]);
    ck_assert_double_eq_tol(grad, 0.0, 1e-6);
  }
  /* low limits: the torques clamped to them */
  fd_problem pb;
  paper_stance(&pb, 0.10);
  every_tau_max(5.0);
  fd_result r;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_PINV, &r), FD_OK);
  int clamped = 0;
  for (int j = 0; j < 3; j++)
    for (int i = 0; i < 3; i++) {
      ck_assert_double_le(fabs(r.torques[j][i]), 5.0);
      clamped += fabs(r.torques[j][i]) == 5.0;
    }
  ck_assert_int_gt(clamped, 0);   /* 83 N a foot needs more than 5 N m at a femur */
  /* the three right legs (2, 3, 4) stand on one line: A A^T has rank 5 */
  TU_Ak80Robot(&robot);
  paper_stance(&pb, 0.10);
  for (int j = 0; j < HF_LEGS; j++) {
    pb.mode[j] = j >= 1 && j <= 3 ? HF_MODE_STANCE : HF_MODE_SWING;
    if (pb.mode[j] == HF_MODE_STANCE) {   /* 0.1 m to the right of each hip */
      pb.feet[j][0] = robot.leg[j].hip[0];
      pb.feet[j][1] = robot.leg[j].hip[1] - 0.1;
    }
  }
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_PINV, &r), FD_DEGENERATE);
  ck_assert_int_eq(r.reason, FD_R_RANK);
}
END_TEST

START_TEST(tau_margin_reduces_the_bounds)
{
  fd_problem pb;
  paper_stance(&pb, 0.1);
  fd_result r0, r;
  ck_assert_int_eq(FD_Solve(solver, &robot, &pb, HF_METHOD_AUTO, &r0), FD_OK);
  double worst = 0.0;
  for (int j = 0; j < HF_LEGS; j++)
    for (int i = 0; i < 3; i++)
      worst = fmax(worst, fabs(r0.torques[j][i]));
  ck_assert(worst > 5.0 && worst < 18.0);
  /* a margin that leaves just less than today's largest torque: the
   * distribution changes to respect it, or none exists; never over it */
  const hf_method methods[2] = {HF_METHOD_QP, HF_METHOD_REDUCED};
  for (int k = 0; k < 2; k++) {
    fd_problem p = pb;
    const double margin = 18.0 - worst + 0.2;
    for (int j = 0; j < HF_LEGS; j++)
      for (int i = 0; i < 3; i++)
        p.tau_margin[j][i] = margin;
    const fd_status st = FD_Solve(solver, &robot, &p, methods[k], &r);
    if (st == FD_OK) {
      for (int j = 0; j < HF_LEGS; j++)
        for (int i = 0; i < 3; i++)
          ck_assert_double_le(fabs(r.torques[j][i]) + margin, 18.0 + 1e-9);
    } else {
      ck_assert_int_eq(st, FD_INFEASIBLE);
      ck_assert_int_eq(r.bind[0].cls, FD_C_TORQUE);
    }
  }
  /* a margin on one joint only moves that joint's bound */
  fd_problem one = pb;
  int jw = 0, iw = 0;
  for (int j = 0; j < HF_LEGS; j++)
    for (int i = 0; i < 3; i++)
      if (fabs(r0.torques[j][i]) > fabs(r0.torques[jw][iw])) {
        jw = j;
        iw = i;
      }
  one.tau_margin[jw][iw] = 18.0 - fabs(r0.torques[jw][iw]) + 0.5;
  if (FD_Solve(solver, &robot, &one, HF_METHOD_QP, &r) == FD_OK)
    ck_assert_double_le(fabs(r.torques[jw][iw]), 18.0 - one.tau_margin[jw][iw] + 1e-9);
  /* past the limit: infeasible, naming a torque limit */
  fd_problem big = pb;
  for (int i = 0; i < 3; i++)
    big.tau_margin[1][i] = 30.0;
  ck_assert_int_eq(FD_Solve(solver, &robot, &big, HF_METHOD_AUTO, &r), FD_INFEASIBLE);
  ck_assert_int_eq(r.bind[0].cls, FD_C_TORQUE);
  /* a margin that is not a torque is invalid input */
  fd_problem bad = pb;
  bad.tau_margin[2][1] = -1.0;
  ck_assert_int_eq(FD_Solve(solver, &robot, &bad, HF_METHOD_AUTO, &r), FD_INVALID);
  ck_assert_int_eq(r.reason, FD_R_BAD_MARGIN);
  ck_assert_int_eq(r.reason_leg, 3);
  bad.tau_margin[2][1] = NAN;
  ck_assert_int_eq(FD_Solve(solver, &robot, &bad, HF_METHOD_AUTO, &r), FD_INVALID);
  ck_assert(TU_ResultFinite(&r));
  /* every joint's margin is checked, and the one named is the bad one */
  for (int i = 0; i < HF_JOINTS; i++) {
    fd_problem one_bad = pb;
    one_bad.tau_margin[4][i] = -0.5;
    ck_assert_int_eq(FD_Solve(solver, &robot, &one_bad, HF_METHOD_AUTO, &r), FD_INVALID);
    ck_assert_int_eq(r.reason, FD_R_BAD_MARGIN);
    ck_assert_int_eq(r.reason_leg, 5);
    ck_assert_int_eq(r.reason_joint, i);
  }
}
END_TEST

/* Two conflicting rows are both named, one row (or the same one twice)
 * once: two torque limits of one leg differ only in their joint. */
START_TEST(conflicting_rows_described)
{
  fd_verdict v;
  memset(&v, 0, sizeof v);
  v.status = FD_INFEASIBLE;
  v.reason = FD_R_CONSTRAINTS;
  v.bind[0] = (fd_constraint_ref){FD_C_TORQUE, 2, 1};
  v.bind[1] = (fd_constraint_ref){FD_C_TORQUE, 2, 2};
  char why[256];
  FD_DescribeVerdict(&v, why, sizeof why);
  ck_assert_str_eq(why, "torque limit on leg 2 femur and torque limit on leg 2 knee cannot both be met");
  v.bind[1] = v.bind[0];
  FD_DescribeVerdict(&v, why, sizeof why);
  ck_assert_str_eq(why, "torque limit on leg 2 femur cannot be met");
  v.bind[1] = (fd_constraint_ref){FD_C_NONE, 0, -1};
  FD_DescribeVerdict(&v, why, sizeof why);
  ck_assert_str_eq(why, "torque limit on leg 2 femur cannot be met");
  v.bind[1] = (fd_constraint_ref){FD_C_TORQUE, 3, 1};
  FD_DescribeVerdict(&v, why, sizeof why);
  ck_assert_str_eq(why, "torque limit on leg 2 femur and torque limit on leg 3 femur cannot both be met");
}
END_TEST

/* A refinement pass of the cone that fails (numerically: a relaxation of a
 * feasible QP is feasible, so only a stand-in for QP_Solve makes it fail)
 * leaves the pass before's answer and the rows it was optimal on: the
 * answer is the first pyramid's optimum, certified on those rows. */
static int solve_calls, first_ok;
static double first_x[QP_MAX_N];
static qp_status second_solve_fails(qp_solver *qp, const qp_problem *p, double *x, qp_active_set *warm,
                                    qp_info *info)
{
  if (++solve_calls == 1 || !first_ok) {   /* the first pyramid's solve, or the fine one's after it */
    const qp_status st = QP_Solve(qp, p, x, warm, info);
    if (solve_calls == 1)
      first_ok = st == QP_OK;
    memcpy(first_x, x, sizeof(double) * (size_t)p->n);
    return st;
  }
  for (int i = 0; i < p->n; i++)
    x[i] = 1e3;   /* a failed solve's last iterate: none of it may be kept */
  info->iterations = 1;
  info->status = QP_DEGENERATE;
  info->binding_row = -1;
  return QP_DEGENERATE;
}

START_TEST(failed_refinement_pass_keeps_the_coarser_optimum)
{
  robot.friction = HF_FRICTION_CONE;
  FD_SetQPSolve(solver, second_solve_fails);
  pg_rng rng;
  PG_Seed(&rng, 77);
  int refined = 0;
  for (int n = 0; n < 200; n++) {
    fd_problem pb;
    if (PG_Random(&rng, &robot, solver, n % 2 ? PG_SIX : PG_TRIPOD, &pb) != 0)
      continue;
    const double dir = PG_Uniform(&rng, -HF_PI, HF_PI), ratio = PG_Uniform(&rng, 0.2, 0.6);
    pb.load[0] = ratio * robot.mu * fabs(pb.load[2]) * cos(dir);
    pb.load[1] = ratio * robot.mu * fabs(pb.load[2]) * sin(dir);
    solve_calls = first_ok = 0;
    fd_result r;
    const fd_status st = FD_Solve(solver, &robot, &pb, HF_METHOD_QP, &r);
    if (solve_calls < 2 || !first_ok)
      continue;   /* nothing refined (the first pyramid's optimum was fine enough), or a fine
                   * pyramid solved after the first was infeasible: refined by the real solve */
    refined++;
    char why[256];
    FD_DescribeResult(&r, why, sizeof why);
    ck_assert_msg(st == FD_OK && r.cert.checked && r.cert.ok, "problem %d: %s: %s", n, FD_StatusName(st), why);
    for (int j = 0, a = 0; j < HF_LEGS; j++) {
      if (pb.mode[j] != HF_MODE_STANCE)
        continue;
      for (int i = 0; i < 3; i++)
        ck_assert_double_eq(r.forces[j][i], first_x[3 * a + i]);
      a++;
    }
  }
  ck_assert_int_gt(refined, 20);
  FD_SetQPSolve(solver, NULL);
}
END_TEST

/* The cone's refinement stops once its passes have spent
 * CONE_MAX_ITERATIONS (150) solver iterations: with every solve after the
 * first one said to have taken 200, a problem is solved at most three times
 * (the pyramid, warm then cold where the warm start fails, and one pass),
 * where the real iteration counts let many go on to 10; the last pass's
 * answer stands, certified. */
static int counted_calls, inflate;
static qp_status counting_solve(qp_solver *qp, const qp_problem *p, double *x, qp_active_set *warm, qp_info *info)
{
  const qp_status st = QP_Solve(qp, p, x, warm, info);
  if (counted_calls++ > 0 && inflate)
    info->iterations += 200;
  return st;
}

START_TEST(refinement_stops_at_its_iteration_budget)
{
  robot.friction = HF_FRICTION_CONE;
  FD_SetQPSolve(solver, counting_solve);
  pg_rng rng;
  PG_Seed(&rng, 91);
  int needed_more = 0;
  for (int n = 0; n < 200; n++) {
    fd_problem pb;
    if (PG_Random(&rng, &robot, solver, n % 2 ? PG_SIX : PG_TRIPOD, &pb) != 0)
      continue;
    const double dir = PG_Uniform(&rng, -HF_PI, HF_PI), ratio = PG_Uniform(&rng, 0.3, 0.9);
    pb.load[0] = ratio * robot.mu * fabs(pb.load[2]) * cos(dir);
    pb.load[1] = ratio * robot.mu * fabs(pb.load[2]) * sin(dir);
    fd_result r;
    counted_calls = inflate = 0;
    if (FD_Solve(solver, &robot, &pb, HF_METHOD_QP, &r) != FD_OK)
      continue;
    const int real_calls = counted_calls;
    counted_calls = 0;
    inflate = 1;
    const fd_status st = FD_Solve(solver, &robot, &pb, HF_METHOD_QP, &r);
    needed_more += real_calls > 3;
    ck_assert_msg(counted_calls <= 3, "problem %d: %d solves after a pass of 200 iterations", n, counted_calls);
    ck_assert_msg(st == FD_OK && r.cert.checked && r.cert.ok, "problem %d: %s", n, FD_StatusName(st));
  }
  ck_assert_int_gt(needed_more, 20);   /* the budget cut those short (up to 10 solves each) */
  FD_SetQPSolve(solver, NULL);
  inflate = 0;
}
END_TEST

int main(void)
{
  Suite *s = suite_create("fdist");
  TCase *tc = tcase_create("core");
  tcase_add_checked_fixture(tc, setup, teardown);
  tcase_set_timeout(tc, 240);
  tcase_add_test(tc, random_reduced_tripod);
  tcase_add_test(tc, random_reduced_double);
  tcase_add_test(tc, random_qp_tripod);
  tcase_add_test(tc, random_qp_double);
  tcase_add_test(tc, random_qp_six_8_facets);
  tcase_add_test(tc, cone_never_worse_than_pyramid);
  tcase_add_test(tc, fewer_than_three_stance_legs);
  tcase_add_test(tc, random_auto_torque_weights);
  tcase_add_test(tc, warm_equals_cold);
  tcase_add_test(tc, literal_paper_parameters_are_infeasible);
  tcase_add_test(tc, random_qp_tight_limits);
  tcase_add_test(tc, qp_objective_and_optimality);
  tcase_add_test(tc, reduced_lateral_friction_binds_both_ways);
  tcase_add_test(tc, fz_max_named_when_it_binds);
  tcase_add_test(tc, fz_max_along_a_tilted_normal);
  tcase_add_test(tc, gait_forces_continuous);
  tcase_add_test(tc, bad_input_classes);
  tcase_add_test(tc, swing_legs_do_not_block_the_stance);
  tcase_add_test(tc, double_support_at_delta_one);
  tcase_add_test(tc, loading_blends_two_distributions);
  tcase_add_test(tc, residual_above_tolerance_is_not_ok);
  tcase_add_test(tc, tau_margin_reduces_the_bounds);
  tcase_add_test(tc, pinv_baseline_least_norm_and_clamped);
  tcase_add_test(tc, conflicting_rows_described);
  tcase_add_test(tc, failed_refinement_pass_keeps_the_coarser_optimum);
  tcase_add_test(tc, refinement_stops_at_its_iteration_budget);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
