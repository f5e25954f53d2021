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
  tcase_add_test(tc, jolt_metric_at_switch_and_in_phase);
  tcase_add_test(tc, targets_judged);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
