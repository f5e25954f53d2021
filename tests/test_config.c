/* test_config.c: the YAML robot model: the shipped files load, errors name
 * file, line, key and reason. */
#include "config/robot_config.h"

#include <string.h>

#include "test_util.h"

static hf_robot robot;
static char err[512];

static int load(const char *text)
{
  return RCFG_LoadString(text, strlen(text), "t.yaml", &robot, err, sizeof err);
}

START_TEST(shipped_models_load)
{
  ck_assert_msg(RCFG_Load(HEXFORCE_SOURCE_DIR "/config/paper-hexapod.yaml", &robot, err,
                          sizeof err) == 0, "%s", err);
  hf_robot def;
  ROB_SetPaperDefaults(&def);
  ck_assert_double_eq(robot.l2, 0.20);
  ck_assert_double_eq(robot.leg[4].tau_max[1], 10.0);
  ck_assert_double_eq_tol(robot.leg[1].hip[0], def.leg[1].hip[0], 1e-15);
  ck_assert_int_eq(robot.pyramid_facets, 4);
  ck_assert_double_eq(robot.fz_max, 0.0);
  ck_assert_msg(RCFG_Load(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml", &robot, err,
                          sizeof err) == 0, "%s", err);
  ck_assert_double_eq(robot.leg[2].tau_max[2], 18.0);
}
END_TEST

START_TEST(values_and_overrides)
{
  const char *text =
      "body: {a: 0.3, b: 0.8}\n"
      "leg:\n"
      "  l2: 0.25\n"
      "  tau_max: [5, 6, 7]\n"
      "  knee: down\n"
      "legs:\n"
      "  - leg: 2\n"
      "    hip: [0.5, -0.3, 0.01]\n"
      "    tau_max: [1, 2, 3]\n"
      "contact: {mu: 0.7, pyramid_facets: 8, fz_max: 300}\n"
      "objective: {weights: torque, q: [1, 2, 3]}\n"
      "solver: {method: qp}\n";
  ck_assert_msg(load(text) == 0, "%s", err);
  ck_assert_double_eq(robot.leg[0].hip[1], 0.3);
  ck_assert_double_eq(robot.leg[4].hip[0], 0.4);
  ck_assert_double_eq(robot.leg[1].hip[2], 0.01);
  ck_assert_double_eq_tol(robot.leg[1].yaw, atan2(-0.3, 0.5), 1e-15);
  ck_assert_double_eq(robot.leg[1].tau_max[2], 3.0);
  ck_assert_double_eq(robot.leg[3].tau_max[2], 7.0);
  ck_assert_int_eq(robot.knee_up, 0);
  ck_assert_int_eq(robot.pyramid_facets, 8);
  ck_assert_double_eq(robot.fz_max, 300.0);
  ck_assert_int_eq(robot.weights, HF_WEIGHTS_TORQUE);
  ck_assert_int_eq(robot.method, HF_METHOD_QP);
  ck_assert_msg(load("contact: {fz_max: NULL}\n") == 0, "%s", err);
  ck_assert_double_eq(robot.fz_max, 0.0);
}
END_TEST

static void expect_error(const char *text, const char *message)
{
  hf_robot before = robot;
  ck_assert_int_eq(load(text), -1);
  ck_assert_msg(strstr(err, message) != NULL, "error '%s' lacks '%s'", err, message);
  ck_assert(memcmp(&before, &robot, sizeof robot) == 0);   /* untouched on error */
}

START_TEST(errors_name_file_line_key)
{
  ROB_SetPaperDefaults(&robot);
  expect_error("leg:\n  l2: 0.2\n  l9: 1\n", "t.yaml:3: leg.l9: unknown key");
  expect_error("leg:\n  l2: fast\n", "t.yaml:2: leg.l2: 'fast' is not a finite number");
  expect_error("leg:\n  l3: -0.3\n", "t.yaml:2: leg.l3: must be > 0");
  expect_error("leg:\n  tau_max: [1, 2]\n", "t.yaml:2: leg.tau_max: expected 3 numbers, got 2");
  expect_error("contact:\n  mu: 0.5\n  mu: 0.6\n", "t.yaml:3: mu: duplicate key in contact");
  expect_error("contact:\n  pyramid_facets: 2\n", "contact.pyramid_facets: must be 3..16");
  expect_error("objective: {weights: fancy}\n", "objective.weights: expected 'identity' or 'torque'");
  expect_error("legs:\n  - leg: 9\n", "legs[].leg: leg numbers are 1..6");
  expect_error("legs:\n  - hip: [0, 0, 0]\n", "t.yaml:2: legs: each entry needs 'leg: N'");
  expect_error("leg: [1, 2\n", "t.yaml:2: YAML syntax");
  expect_error("", "the file is empty");
  expect_error("body: {\"x.a\": 0.3}\n", "t.yaml:1: body: keys must be plain names");
  expect_error("legs:\n  - leg: 1\n    yaw: 1.0e20\n", "t.yaml:3: legs[1].yaw: must be in [-pi, pi] rad");
  expect_error("leg:\n  joint_min: [0, 0, 0]\n  joint_max: [0, 1, 1]\n", "joint limits must be finite with min < max");
  ck_assert_int_eq(RCFG_Load("/nonexistent/robot.yaml", &robot, err, sizeof err), -1);
  ck_assert_ptr_nonnull(strstr(err, "/nonexistent/robot.yaml: cannot open"));
}
END_TEST

int main(void)
{
  Suite *s = suite_create("config");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, shipped_models_load);
  tcase_add_test(tc, values_and_overrides);
  tcase_add_test(tc, errors_name_file_line_key);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
