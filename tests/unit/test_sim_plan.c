/* test_sim_plan.c: the closed loop's pure parts: scenario files
 * (sim_replay/sim/sim_scenario.c) load and name their errors; the eased walks
 * of the crawl (PC_Pace) start and stop without a step in velocity; the
 * planner's transitions (SPL_SetWalks) stand, hand over and walk when they
 * should; the jolt metric sees a velocity step at a switch and not within
 * a phase; targets are judged and a missing metric is a miss. */
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "sim_replay/sim/sim_metrics.h"
#include "sim_replay/sim/sim_planner.h"
#include "sim_replay/sim/sim_scenario.h"
#include "test_util.h"

static const char *const SHIPPED[] = {"stand", "crawl", "transitions", "walk", "push", "slope-along",
                                      "slope-across", "slope-low-mu", "slope-push", "stand-up",
                                      "sit-down", "session"};

START_TEST(shipped_scenarios_load)
{
  for (size_t i = 0; i < sizeof SHIPPED / sizeof SHIPPED[0]; i++) {
    char path[512], err[512];
    snprintf(path, sizeof path, "%s/sim_replay/scenarios/sim-%s.yaml", HEXFORCE_SOURCE_DIR, SHIPPED[i]);
    ssc_scenario sc;
    SSC_Defaults(&sc);
    ck_assert_msg(SSC_Load(path, &sc, err, sizeof err) == 0, "%s", err);
    ck_assert_str_eq(sc.name, SHIPPED[i]);
    ck_assert_int_ge(sc.targets, 4);
  }
}
END_TEST

/* Loads text as a scenario file; returns SSC_Load's answer, err filled. */
static int load_text(const char *text, ssc_scenario *sc, char *err, size_t len)
{
  char path[] = "/tmp/test_sim_plan.XXXXXX";
  const int fd = mkstemp(path);
  ck_assert_int_ge(fd, 0);
  ck_assert_int_eq(write(fd, text, strlen(text)), (ssize_t)strlen(text));
  close(fd);
  SSC_Defaults(sc);
  const int rc = SSC_Load(path, sc, err, len);
  unlink(path);
  return rc;
}

START_TEST(scenario_errors_are_named)
{
  static const struct { const char *text, *want; } cases[] = {
      {"name: x\nfrobnicate: 1\n", ":2: frobnicate: unknown key"},
      {"gait: gallop\n", ":1: gait: expected stand, crawl or transitions"},
      {"targets:\n  slip_max: < 2\n", ":2: targets.slip_max: expected \"<= NUMBER\""},
      {"targets:\n  slip_max: <= two\n", "targets.slip_max"},
      {"pushes:\n  - {force: 60}\n", "pushes: a push needs `at`"},
      {"slope: 60\n", ":1: slope:"},
      {"gait: transitions\nwalk_cycles: 1.2\n", "walk_cycles: 1.2 is not a multiple of 0.5"},
  };
  for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    ssc_scenario sc;
    char err[512] = "";
    ck_assert_int_eq(load_text(cases[i].text, &sc, err, sizeof err), -1);
    ck_assert_msg(strstr(err, cases[i].want) != NULL, "'%s': got '%s'", cases[i].want, err);
  }
  ssc_scenario sc;
  char err[512];
  ck_assert_int_eq(load_text("targets:\n  slip_max: <= 2\n  distance_ratio: \">= 0.95\"\n"
                             "pushes:\n  - {at: 2, force: 60, direction: -90, for: 0.3}\n",
                             &sc, err, sizeof err), 0);
  ck_assert_int_eq(sc.targets, 2);
  ck_assert_int_eq(sc.target[0].at_least, 0);
  ck_assert_int_eq(sc.target[1].at_least, 1);
  ck_assert_double_eq_tol(sc.target[1].limit, 0.95, 1e-12);
  ck_assert_int_eq(sc.pushes, 1);
  ck_assert_double_eq_tol(sc.push[0].direction, -HF_PI / 2, 1e-12);
  ck_assert_double_eq_tol(sc.push[0].length, 0.3, 1e-12);
}
END_TEST

static void walks_plan(spl_plan *p, hf_robot *rb)
{
  TU_Ak80Robot(rb);
  SPL_Defaults(p, 25.48, 9.81, 0.02, 0.5);
  ck_assert_int_eq(SPL_SetWalks(p, 2, 1.5, 1.5, 2.0), 0);
}

START_TEST(walks_ease_in_and_out)
{
  hf_robot rb;
  spl_plan p;
  walks_plan(&p, &rb);
  ck_assert_double_eq_tol(SPL_Length(&p), 1.0 + 2 * (1.5 * 4.4 + 2.0), 1e-9);
  /* the speed: 0 standing, eased to the crawl's, no step anywhere */
  double last_v = 0.0, max_dv = 0.0, max_v = 0.0;
  for (double t = 0.0; t < SPL_Length(&p); t += 0.002) {
    spl_desired d;
    SPL_Desired(&p, &rb, t, &d);
    const double v = hypot(d.vel[0], d.vel[1]);
    max_dv = fmax(max_dv, fabs(v - last_v));
    max_v = fmax(max_v, v);
    last_v = v;
    if (d.standing)
      ck_assert_msg(v < 1e-6, "standing at %g s moves at %g m/s", t, v);
  }
  ck_assert_double_eq_tol(max_v, p.gait.speed, 1e-3);
  /* smoothstep over 1.5 s: at most 1.5 x 0.04 / 1.5 m/s^2, 2 ms apart */
  ck_assert_msg(max_dv <= 0.04 * 1.5 / 1.5 * 0.002 * 1.01, "velocity step %g m/s", max_dv);
  ck_assert_int_eq(SPL_SetWalks(&p, 2, 1.2, 1.5, 2.0), -1);
  ck_assert_int_eq(SPL_SetWalks(&p, 5, 1.5, 1.5, 2.0), -1);
  ck_assert_int_eq(SPL_SetWalks(&p, 1, 0.5, 1.2, 2.0), -1);   /* ease > half of 2.2 s */
}
END_TEST

START_TEST(walks_stand_hand_over_and_step)
{
  hf_robot rb;
  spl_plan p;
  walks_plan(&p, &rb);
  spl_desired d;
  SPL_Desired(&p, &rb, 0.5, &d);   /* before the first walk: six legs */
  ck_assert(d.standing);
  for (int j = 0; j < HF_LEGS; j++)
    ck_assert_int_eq(d.gait.problem.mode[j], HF_MODE_STANCE);
  SPL_Desired(&p, &rb, 1.2, &d);   /* the walk begins unloading legs 4, 5, 6 */
  ck_assert(!d.standing);
  for (int j = 0; j < HF_LEGS; j++)
    ck_assert_int_eq(d.gait.problem.mode[j], j < 3 ? HF_MODE_STANCE : HF_MODE_UNLOADING);
  const double end = 1.0 + 6.6;
  SPL_Desired(&p, &rb, end + 1e-4, &d);   /* just stopped: 4, 5, 6 landed and load from 0 */
  ck_assert(d.standing);
  for (int j = 0; j < HF_LEGS; j++)
    ck_assert_int_eq(d.gait.problem.mode[j], j < 3 ? HF_MODE_STANCE : HF_MODE_LOADING);
  ck_assert(d.gait.problem.lambda >= 0.0 && d.gait.problem.lambda < 0.01);
  SPL_Desired(&p, &rb, end + 0.2, &d);   /* 1, 2, 3 carry on; 4, 5, 6 take their share */
  for (int j = 0; j < HF_LEGS; j++)
    ck_assert_int_eq(d.gait.problem.mode[j], j < 3 ? HF_MODE_STANCE : HF_MODE_LOADING);
  ck_assert(d.gait.problem.lambda > 0.0 && d.gait.problem.lambda < 1.0);
  ck_assert_double_eq_tol(d.gait.problem.delta, 1.0, 1e-12);
  SPL_Desired(&p, &rb, end + 1.0, &d);   /* then six legs */
  for (int j = 0; j < HF_LEGS; j++)
    ck_assert_int_eq(d.gait.problem.mode[j], HF_MODE_STANCE);
  ck_assert_double_eq_tol(d.gait.problem.delta, 1.0, 1e-12);
  SPL_Desired(&p, &rb, end + 2.1, &d);   /* the second walk unloads 1, 2, 3 first */
  ck_assert(!d.standing);
  for (int j = 0; j < HF_LEGS; j++)
    ck_assert_int_eq(d.gait.problem.mode[j], j < 3 ? HF_MODE_UNLOADING : HF_MODE_STANCE);
}
END_TEST

/* A body at rest, then a velocity step of 0.01 m/s at t0 (a switch at
 * `switch_t`): where the jolt metric puts it. */
static void jolt_run(smt_metrics *m, double step_t, double switch_t)
{
  hf_robot rb;
  TU_Ak80Robot(&rb);
  SMT_Init(m, 0.0);
  const double dt = 0.002;
  for (int i = 0; i < 1000; i++) {
    spl_measured s = {.t = i * dt, .pos = {0, 0, 0.37}, .quat = {1, 0, 0, 0}};
    spl_desired d = {.pos = {0, 0, 0.37}};
    s.vel[0] = s.t >= step_t ? 0.01 : 0.0;
    d.standing = s.t < switch_t;
    const double zero[HF_LEGS][3] = {{0}};
    const double tau[HF_LEGS][HF_JOINTS] = {{0}};
    SMT_Sample(m, &rb, &s, &d, zero, zero, dt, NULL, tau);
  }
}

/* A swing starts where its foot is (spl_liftoffs): its first target is
 * the measured foot, it joins the gait's swing over SPL_LIFT_BLEND with
 * the velocity to match (no step in either), and a foot put down where the
 * gait wants it changes nothing. */
START_TEST(swing_starts_where_the_foot_is)
{
  hf_robot rb;
  spl_plan p;
  walks_plan(&p, &rb);
  /* the first lift-off: legs 4, 5, 6 after the first walk's double support */
  double t0 = 0.0;
  spl_desired d;
  for (double t = 0.0; t < SPL_Length(&p); t += 0.002) {
    SPL_Desired(&p, &rb, t, &d);
    if (d.gait.problem.mode[4] == HF_MODE_SWING) {
      t0 = t;
      break;
    }
  }
  ck_assert_double_gt(t0, 1.0);
  spl_measured s;
  memset(&s, 0, sizeof s);
  s.quat[0] = 1.0;
  SPL_Desired(&p, &rb, t0 - 0.002, &d);
  memcpy(s.feet, d.gait.feet_world, sizeof s.feet);
  const double rolled[3] = {0.004, -0.003, -0.0003};   /* the ball foot rolled on in its stance */
  for (int k = 0; k < 3; k++)
    s.feet[4][k] += rolled[k];
  spl_liftoffs lift;
  SPL_InitLiftoffs(&lift);
  hexforce_body_state_t msg;
  double last[3] = {0.0, 0.0, 0.0}, last_off[3] = {0.0, 0.0, 0.0}, last_dv[3] = {0.0, 0.0, 0.0};
  double max_step = 0.0;
  for (int n = 0; n * 0.002 < 2 * SPL_LIFT_BLEND; n++) {
    s.t = t0 + n * 0.002;
    spl_desired plain, followed;
    SPL_Desired(&p, &rb, s.t, &plain);
    SPL_BodyState(&p, &rb, &s, n + 1, &lift, &msg, &followed);
    ck_assert_int_eq(followed.gait.problem.mode[4], HF_MODE_SWING);
    const double u = n * 0.002 / SPL_LIFT_BLEND;
    for (int k = 0; k < 3; k++) {
      const double off = followed.gait.feet_world[4][k] - plain.gait.feet_world[4][k];
      if (n == 0)
        ck_assert_double_eq_tol(followed.gait.feet_world[4][k], s.feet[4][k], 1e-12);   /* from the foot */
      if (u >= 1.0)
        ck_assert_double_eq(off, 0.0);   /* then the gait's own */
      ck_assert_double_eq(msg.feet[4][k], followed.gait.feet_world[4][k]);   /* and sent so */
      const double dv = followed.foot_vel[4][k] - plain.foot_vel[4][k];
      if (n > 0) {
        max_step = fmax(max_step, fabs(followed.gait.feet_world[4][k] - last[k]));
        /* the offset's velocity is its own (the mean over the period against its change) */
        const double fd = (off - last_off[k]) / 0.002;
        ck_assert_msg(fabs(fd - 0.5 * (dv + last_dv[k])) < 1e-4, "t %.3f axis %d: the offset moves %.5f m/s, "
                      "its velocity says %.5f", s.t, k, fd, 0.5 * (dv + last_dv[k]));
      }
      last[k] = followed.gait.feet_world[4][k];
      last_off[k] = off;
      last_dv[k] = dv;
    }
  }
  /* smoothstep over 0.2 s: at most 1.5 x 5 mm / 0.2 s a period, 2 ms apart */
  ck_assert_double_le(max_step, 1.5 * 0.005 / SPL_LIFT_BLEND * 0.002 + 2e-4);
  /* an unrolled foot: nothing to follow */
  SPL_InitLiftoffs(&lift);
  SPL_Desired(&p, &rb, t0 - 0.002, &d);
  memcpy(s.feet, d.gait.feet_world, sizeof s.feet);
  s.t = t0;
  spl_desired plain, followed;
  SPL_Desired(&p, &rb, t0 + 0.002, &plain);
  SPL_BodyState(&p, &rb, &s, 1, &lift, &msg, &followed);
  s.t = t0 + 0.002;
  SPL_BodyState(&p, &rb, &s, 2, &lift, &msg, &followed);
  for (int k = 0; k < 3; k++)
    ck_assert_double_eq_tol(followed.gait.feet_world[4][k], plain.gait.feet_world[4][k], 1e-6);
}
END_TEST

/* A smooth swing is set down: its target dips touchdown_depth below the
 * ground (the stretch after the arc, halfway) and is touchdown_rest below
 * it when the stance begins, never lower, never back above the ground. */
START_TEST(swing_set_down_dips_and_rests)
{
  hf_robot rb;
  spl_plan p;
  walks_plan(&p, &rb);
  p.gait.smooth_swing = 1;
  p.gait.touchdown_depth = 0.002;
  p.gait.touchdown_rest = 0.0003;
  double deepest = 0.0, at_landing = NAN, below_before = 0.0;
  int was_swing = 0;
  for (double t = 1.0; t < SPL_Length(&p) && isnan(at_landing); t += 0.001) {
    spl_desired d;
    SPL_Desired(&p, &rb, t, &d);
    const double *f = d.gait.feet_world[4];
    const double below = SPL_Ground(&p, f[0], f[1]) + p.lift - f[2];
    const int swing = d.gait.problem.mode[4] == HF_MODE_SWING;
    if (swing) {
      ck_assert_double_le(below, 0.002 + 1e-12);
      /* once down to its depth, never back above its rest before the stance */
      ck_assert_msg(!(deepest > 0.0019 && below < 0.0003 - 2e-5), "t %.3f: back up to %.5f m below", t, below);
      deepest = fmax(deepest, below);
    } else if (was_swing) {
      at_landing = below_before;   /* the swing's last target */
    }
    was_swing = swing;
    below_before = below;
  }
  ck_assert_double_eq_tol(deepest, 0.002, 1e-6);
  ck_assert_double_eq_tol(at_landing, 0.0003, 2e-5);
}
END_TEST

START_TEST(jolt_metric_at_switch_and_in_phase)
{
  smt_metrics m;
  jolt_run(&m, 1.0, 1.0);   /* the step at the switch */
  ck_assert_int_eq(m.switches, 1);
  ck_assert_double_eq_tol(m.accel_switch_max, 0.01 / (SMT_ACCEL_PERIODS * 0.002), 1e-9);
  ck_assert_double_eq_tol(m.accel_phase_max, 0.0, 1e-12);
  jolt_run(&m, 1.5, 1.0);   /* the same step 0.5 s into a phase */
  ck_assert_double_eq_tol(m.accel_switch_max, 0.0, 1e-12);
  ck_assert_double_eq_tol(m.accel_phase_max, 0.01 / (SMT_ACCEL_PERIODS * 0.002), 1e-9);
}
END_TEST

START_TEST(targets_judged)
{
  ssc_scenario sc;
  SSC_Defaults(&sc);
  sc.targets = 3;
  sc.target[0] = (ssc_target){"slip_max", 0, 2.0};
  sc.target[1] = (ssc_target){"distance_ratio", 1, 0.95};
  sc.target[2] = (ssc_target){"no_such_metric", 0, 1.0};
  const smt_value v[] = {{"slip_max", 2.5, "mm", 3, 4.2}, {"distance_ratio", 0.97, "", 0, -1}};
  char buf[1024] = "";
  FILE *f = fmemopen(buf, sizeof buf, "w");
  ck_assert_int_eq(SSC_Judge(&sc, v, 2, f), 2);
  fclose(f);
  ck_assert_msg(strstr(buf, "target slip_max 2.500 mm <= 2: FAIL (leg 3 at t = 4.200 s)"), "%s", buf);
  ck_assert_msg(strstr(buf, "target distance_ratio 0.970 >= 0.95: ok"), "%s", buf);
  ck_assert_msg(strstr(buf, "target no_such_metric: FAIL: no such metric"), "%s", buf);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("sim_plan");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, shipped_scenarios_load);
  tcase_add_test(tc, scenario_errors_are_named);
  tcase_add_test(tc, walks_ease_in_and_out);
  tcase_add_test(tc, walks_stand_hand_over_and_step);
  tcase_add_test(tc, swing_starts_where_the_foot_is);
  tcase_add_test(tc, swing_set_down_dips_and_rests);
  tcase_add_test(tc, jolt_metric_at_switch_and_in_phase);
  tcase_add_test(tc, targets_judged);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
