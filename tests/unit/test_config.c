/* test_config.c: the YAML robot model: the shipped files load, errors name
 * file, line, key and reason. */
#include "config/daemon_settings.h"
#include "config/data_path.h"
#include "config/robot_config.h"
#include "control/robot.h"

#include <stdio.h>
#include <stdlib.h>
#include <math.h>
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
  ck_assert_int_eq(robot.friction, HF_FRICTION_CONE);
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
      "contact: {mu: 0.7, pyramid_facets: 8, friction: pyramid, fz_max: 300}\n"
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
  ck_assert_int_eq(robot.friction, HF_FRICTION_PYRAMID);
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
  expect_error("contact:\n  friction: exact\n", "t.yaml:2: contact.friction: must be cone or pyramid (got 'exact')");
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

/* The model's own validation at its edges: each limit's boundary on the
 * right side, and one step past it refused with the key named. */
START_TEST(robot_validation_edges)
{
  hf_robot r;
  char e[256];
  ROB_SetPaperDefaults(&r);
  ck_assert_msg(ROB_Validate(&r, e, sizeof e) == 0, "%s", e);
  r.leg[2].yaw = HF_PI;   /* pointing straight back: the range's closed end */
  ck_assert_msg(ROB_Validate(&r, e, sizeof e) == 0, "%s", e);
  r.leg[2].yaw = -HF_PI;
  ck_assert_msg(ROB_Validate(&r, e, sizeof e) == 0, "%s", e);
  r.leg[2].yaw = 3.2;
  ck_assert_int_ne(ROB_Validate(&r, e, sizeof e), 0);
  ck_assert_ptr_nonnull(strstr(e, "yaw must be in [-pi, pi]"));
  ROB_SetPaperDefaults(&r);
  r.leg[4].tau_max[1] = 0.0;   /* no torque at all is no motor */
  ck_assert_int_ne(ROB_Validate(&r, e, sizeof e), 0);
  ck_assert_ptr_nonnull(strstr(e, "tau_max must be finite and > 0"));
  ROB_SetPaperDefaults(&r);
  r.pyramid_facets = HF_MAX_FACETS + 1;
  ck_assert_int_ne(ROB_Validate(&r, e, sizeof e), 0);
  ck_assert_ptr_nonnull(strstr(e, "contact.pyramid_facets must be in"));
  r.pyramid_facets = HF_MIN_FACETS - 1;
  ck_assert_int_ne(ROB_Validate(&r, e, sizeof e), 0);
  r.pyramid_facets = HF_MIN_FACETS;
  ck_assert_msg(ROB_Validate(&r, e, sizeof e) == 0, "%s", e);
  /* every leg is checked, the first and the last too */
  for (int j = 0; j < HF_LEGS; j += HF_LEGS - 1) {
    ROB_SetPaperDefaults(&r);
    r.leg[j].hip[1] = NAN;
    ck_assert_int_ne(ROB_Validate(&r, e, sizeof e), 0);
    char want[64];
    snprintf(want, sizeof want, "leg %d: hip[1] must be finite", j + 1);
    ck_assert_msg(strstr(e, want) != NULL, "%s", e);
  }
}
END_TEST

START_TEST(lcm_url_ttl)
{
  ck_assert_int_eq(DSET_LcmTtl(HF_DEFAULT_LCM_URL), 0);
  ck_assert_int_eq(DSET_LcmTtl("udpm://239.255.76.67:7667"), 0);   /* LCM's default */
  ck_assert_int_eq(DSET_LcmTtl("udpm://239.255.76.67:7667?ttl=1"), 1);
  ck_assert_int_eq(DSET_LcmTtl("udpm://239.255.76.67:7667?recv_buf_size=4096&ttl=2"), 2);
  ck_assert_int_eq(DSET_LcmTtl("udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4096"), 0);
  ck_assert_int_eq(DSET_LcmTtl("udpm://239.255.76.67:7667?ttl=01"), 1);   /* not "ttl=0..." */
  ck_assert_int_eq(DSET_LcmTtl("udpm://239.255.76.67:7667?ttl=0&ttl=3"), 3);   /* the last */
  ck_assert_int_eq(DSET_LcmTtl("udpm://239.255.76.67:7667?ttl="), -2);
  ck_assert_int_eq(DSET_LcmTtl("udpm://239.255.76.67:7667?ttl=x"), -2);
  ck_assert_int_eq(DSET_LcmTtl("udpm://239.255.76.67:7667?ttl=256"), -2);
  ck_assert_int_eq(DSET_LcmTtl("udpm://239.255.76.67:7667?ttl=-1"), -2);
  ck_assert_int_eq(DSET_LcmTtl("memq://"), -1);
  ck_assert_int_eq(DSET_LcmTtl("file:///tmp/log?mode=r"), -1);
}
END_TEST

/* A joint map text: all 18 MIT motors, one bus per leg, with `extra`
 * appended to the joints list (and `prefix` before it). */
static void map_text(char *buf, size_t len, const char *prefix, const char *extra, int skip)
{
  size_t n = (size_t)snprintf(buf, len, "%sjoints:\n", prefix);
  for (int i = 0; i < 18; i++) {
    if (i == skip)
      continue;
    n += (size_t)snprintf(buf + n, len - n,
                          "  - {leg: %d, joint: %d, interface: can%d, id: %d}\n", i / 3 + 1,
                          i % 3 + 1, i / 3, i % 3 + 1);
  }
  snprintf(buf + n, len - n, "%s", extra);
}

static int load_map(const char *text, jm_map *map)
{
  return RCFG_LoadJointMapString(text, strlen(text), "m.yaml", map, err, sizeof err);
}

START_TEST(joint_maps)
{
  jm_map map;
  ck_assert_msg(RCFG_Load(HEXFORCE_SOURCE_DIR "/config/paper-hexapod.yaml", &robot, err, sizeof err) == 0,
                "%s", err);   /* the robot loader ignores the motor keys */
  ck_assert_msg(RCFG_LoadJointMap(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml", &map, err,
                                  sizeof err) == 0, "%s", err);
  ck_assert_int_eq(map.nbus, 6);
  ck_assert_str_eq(map.buses[map.motors[4].bus].name, "can1");   /* leg 2 femur */
  ck_assert_uint_eq(map.motors[4].motor.node_id, 2);
  ck_assert_ptr_eq(map.motors[4].driver, &MOT_DRIVER_MIT);
  ck_assert_double_eq(map.motors[4].motor.mit.t_max, 18.0);
  bb_bus buses[JM_MAX_BUSES];
  ck_assert_int_eq(JM_Budget(&map, 1000.0, 0.0, buses), 0);
  ck_assert_double_eq_tol(buses[0].load, 0.75, 1e-12);
  ck_assert_int_eq(JM_Budget(&map, 1500.0, 0.0, buses), 6);   /* over 100 % on all six */
  /* the ids a bus hears: MIT replies all come from id 0, once; the motors' own */
  uint32_t ids[8];
  ck_assert_int_eq(JM_ReplyIds(&map, 1, NULL, ids, NULL, 8), 1);
  ck_assert_uint_eq(ids[0], 0);
  const int n_listen = JM_ListenIds(&map, 1, ids, NULL, 8);
  ck_assert_int_ge(n_listen, 1);
  for (int a = 0; a < n_listen; a++)
    for (int b = a + 1; b < n_listen; b++)
      ck_assert_uint_ne(ids[a], ids[b]);
  ck_assert_int_eq(JM_ReplyIds(&map, 1, NULL, ids, NULL, 0), -1);   /* no room: an error, not a cut list */

  char text[4096];
  map_text(text, sizeof text, "", "", -1);
  ck_assert_msg(load_map(text, &map) == 0, "%s", err);
  map_text(text, sizeof text, "can:\n  interfaces: [can0, can1, can2, can3, can4]\n  bitrate: 500000\n", "", -1);
  ck_assert_int_eq(load_map(text, &map), -1);
  ck_assert_msg(strstr(err, "joints[].interface: 'can5' is not in can.interfaces") != NULL, "%s", err);
  map_text(text, sizeof text, "can:\n  interfaces: [can0, can1, can2, can3, can4, can5]\n  bitrate: 500000\n", "", -1);
  ck_assert_msg(load_map(text, &map) == 0, "%s", err);
  ck_assert_double_eq(map.buses[0].bitrate, 500000.0);
  map_text(text, sizeof text, "can:\n  master_id: 2\n", "", -1);
  ck_assert_int_eq(load_map(text, &map), -1);
  ck_assert_msg(strstr(err, "the replies' id 2 on can0 is also a motor's id") != NULL, "%s", err);
  map_text(text, sizeof text, "", "  - {leg: 6, joint: 3, interface: can5, id: 257}\n", 17);
  ck_assert_int_eq(load_map(text, &map), -1);
  ck_assert_msg(strstr(err, "leg 6 hip yaw (joint 6.1) and leg 6 knee (joint 6.3): ids 1 and 257 on can5 share the low byte") != NULL, "%s", err);
  map_text(text, sizeof text, "",
           "  - {leg: 6, joint: 3, interface: can5, id: 9, protocol: cia402, rated_torque: 2, counts_per_rad: 100}\n", 17);
  ck_assert_int_eq(load_map(text, &map), -1);
  ck_assert_msg(strstr(err, "leg 6 hip yaw (joint 6.1) and leg 6 knee (joint 6.3): mit and cia402 on one bus (can5)") != NULL, "%s", err);
  map_text(text, sizeof text, "", "", -1);
  strcat(text, "joints: []\n");
  ck_assert_int_eq(load_map(text, &map), -1);
  ck_assert_msg(strstr(err, "joints: duplicate key") != NULL, "%s", err);
  map_text(text, sizeof text, "", "", 7);
  ck_assert_int_eq(load_map(text, &map), -1);
  ck_assert_msg(strstr(err, "leg 3 femur (joint 3.2): missing") != NULL, "%s", err);
  map_text(text, sizeof text, "", "  - {leg: 1, joint: 1, interface: can5, id: 9}\n", -1);
  ck_assert_int_eq(load_map(text, &map), -1);
  ck_assert_msg(strstr(err, "m.yaml:20: joints[]: leg 1 joint 1 listed twice (first at line 2)") != NULL, "%s", err);
  map_text(text, sizeof text, "", "  - {leg: 6, joint: 3, interface: can0, id: 2}\n", 17);
  ck_assert_int_eq(load_map(text, &map), -1);
  ck_assert_msg(strstr(err, "leg 1 femur (joint 1.2) and leg 6 knee (joint 6.3): both id 2 on can0") != NULL,
                "%s", err);
  /* the first motor of the map is compared too */
  map_text(text, sizeof text, "", "  - {leg: 6, joint: 3, interface: can0, id: 1}\n", 17);
  ck_assert_int_eq(load_map(text, &map), -1);
  ck_assert_msg(strstr(err, "leg 1 hip yaw (joint 1.1) and leg 6 knee (joint 6.3): both id 1 on can0") != NULL,
                "%s", err);
  map_text(text, sizeof text, "", "  - {leg: 6, joint: 3, interface: can5, id: 3, protocol: ethercat}\n", 17);
  ck_assert_int_eq(load_map(text, &map), -1);
  ck_assert_msg(strstr(err, "joints[].protocol: 'ethercat' is not mit, cia402, robstride or damiao") != NULL, "%s", err);
  map_text(text, sizeof text, "", "  - {leg: 6, joint: 3, interface: can5, id: 3, model: AK10-9}\n", 17);
  ck_assert_int_eq(load_map(text, &map), -1);
  ck_assert_msg(strstr(err, "unknown motor model 'AK10-9'") != NULL, "%s", err);
  map_text(text, sizeof text, "", "  - {leg: 6, joint: 3, interface: can5, id: 3, protocol: cia402}\n", 17);
  ck_assert_int_eq(load_map(text, &map), -1);
  ck_assert_msg(strstr(err, "need rated_torque and counts_per_rad") != NULL, "%s", err);
  /* a coarse encoder (fewer counts than radians) is still an encoder; none is not */
  map_text(text, sizeof text, "",
           "  - {leg: 6, joint: 3, interface: can6, id: 3, protocol: cia402, rated_torque: 2, counts_per_rad: 0.5}\n",
           17);
  strcat(text, "can:\n  interfaces: [can0, can1, can2, can3, can4, can5, can6]\n  bitrate: 1000000\n");
  ck_assert_msg(load_map(text, &map) == 0, "%s", err);
  ck_assert_double_eq(map.motors[17].motor.counts_per_rad, 0.5);
  map_text(text, sizeof text, "",
           "  - {leg: 6, joint: 3, interface: can6, id: 3, protocol: cia402, rated_torque: 2, counts_per_rad: 0}\n",
           17);
  strcat(text, "can:\n  interfaces: [can0, can1, can2, can3, can4, can5, can6]\n  bitrate: 1000000\n");
  ck_assert_int_eq(load_map(text, &map), -1);
  ck_assert_msg(strstr(err, "need rated_torque and counts_per_rad > 0") != NULL, "%s", err);
  /* a custom model and a CiA 402 drive */
  map_text(text, sizeof text,
           "motor_models:\n  - {name: AK70-10, p: [-12.5, 12.5], v: [-50, 50], kp: [0, 500], kd: [0, 5], t: [-25, 25]}\n",
           "  - {leg: 6, joint: 3, interface: can5, id: 3, model: AK70-10}\n"
           "  - {leg: 6, joint: 2, interface: can6, id: 4, protocol: cia402, rated_torque: 2.5, counts_per_rad: 651.9, direction: -1}\n",
           17);
  /* drop the generated leg 6 joint 2 line to replace it */
  char *line = strstr(text, "  - {leg: 6, joint: 2, interface: can5, id: 2}\n");
  ck_assert_ptr_nonnull(line);
  memmove(line, line + strlen("  - {leg: 6, joint: 2, interface: can5, id: 2}\n"),
          strlen(line) - strlen("  - {leg: 6, joint: 2, interface: can5, id: 2}\n") + 1);
  ck_assert_msg(load_map(text, &map) == 0, "%s", err);
  ck_assert_double_eq(map.motors[17].motor.mit.t_max, 25.0);
  ck_assert_ptr_eq(map.motors[16].driver, &MOT_DRIVER_CIA402);
  ck_assert_int_eq(map.nbus, 7);
  /* joint <-> motor conversions are inverse */
  const motor_setpoint jsp = {0.3, -1.0, 40.0, 0.5, 2.0};
  motor_setpoint msp;
  jm_motor geared = map.motors[0];
  geared.gear_ratio = 9.0;
  geared.direction = -1;
  geared.zero_offset = 0.25;
  JM_ToMotor(&geared, &jsp, &msp);
  ck_assert_double_eq_tol(msp.q, -9.0 * 0.3 + 0.25, 1e-12);
  ck_assert_double_eq_tol(msp.tau, -2.0 / 9.0, 1e-12);
  const motor_feedback mfb = {msp.q, msp.qd, msp.tau, 0, 0, 0, 0};
  motor_feedback jfb;
  JM_ToJoint(&geared, &mfb, &jfb);
  ck_assert_double_eq_tol(jfb.q, jsp.q, 1e-12);
  ck_assert_double_eq_tol(jfb.qd, jsp.qd, 1e-12);
  ck_assert_double_eq_tol(jfb.tau, jsp.tau, 1e-12);
}
END_TEST


/* Load, print, load again: the second load equals the first and prints
 * the same text. Returns the printed text (free it). */
static char *round_trip(const char *name, const char *text)
{
  static hf_config a, b;
  ck_assert_msg(RCFG_LoadConfigString(text, strlen(text), name, &a, err, sizeof err) == 0, "%s", err);
  char *out1 = NULL, *out2 = NULL;
  size_t n1 = 0, n2 = 0;
  FILE *f = open_memstream(&out1, &n1);
  RCFG_PrintConfig(&a, f);
  fclose(f);
  ck_assert_msg(RCFG_LoadConfigString(out1, n1, "printed", &b, err, sizeof err) == 0, "%s\n%s", err,
                out1);
  f = open_memstream(&out2, &n2);
  RCFG_PrintConfig(&b, f);
  fclose(f);
  ck_assert_str_eq(out1, out2);
  ck_assert_str_eq(a.name, b.name);
  ck_assert(memcmp(&a.robot, &b.robot, sizeof a.robot) == 0);
  ck_assert(memcmp(&a.daemon, &b.daemon, sizeof a.daemon) == 0);
  ck_assert_int_eq(a.have_joint_map, b.have_joint_map);
  ck_assert_int_eq(a.map.nbus, b.map.nbus);
  for (int i = 0; i < a.map.nbus; i++) {
    ck_assert_str_eq(a.map.buses[i].name, b.map.buses[i].name);
    ck_assert_double_eq(a.map.buses[i].bitrate, b.map.buses[i].bitrate);
  }
  ck_assert_int_eq(a.map.nmodels, b.map.nmodels);
  ck_assert(memcmp(a.map.models, b.map.models, sizeof a.map.models[0] * (size_t)a.map.nmodels) == 0);
  for (int m = 0; a.have_joint_map && m < JM_MOTORS; m++) {
    const jm_motor *x = &a.map.motors[m], *y = &b.map.motors[m];
    ck_assert(x->bus == y->bus && x->driver == y->driver && x->direction == y->direction);
    ck_assert(x->zero_offset == y->zero_offset && x->gear_ratio == y->gear_ratio);
    ck_assert(memcmp(&x->motor, &y->motor, sizeof x->motor) == 0);
  }
  free(out2);
  return out1;
}

static char *read_file(const char *path)
{
  FILE *f = fopen(path, "rb");
  ck_assert_ptr_nonnull(f);
  static char buf[1 << 16];
  const size_t n = fread(buf, 1, sizeof buf - 1, f);
  fclose(f);
  buf[n] = '\0';
  return buf;
}

/* --print-config round-trips every key (issue 12: can:, motor_models: and
 * a joint's model: were dropped, so a 500 kbit/s bus printed back as 1
 * Mbit/s), on every shipped configuration and one with every optional key. */
START_TEST(print_config_round_trips)
{
  static const char *const shipped[] = {"paper-hexapod.yaml", "paper-hexapod-ak80.yaml",
                                        "paper-hexapod-cia402.yaml"};
  for (int i = 0; i < 3; i++) {
    char path[512];
    snprintf(path, sizeof path, "%s/config/%s", HEXFORCE_SOURCE_DIR, shipped[i]);
    free(round_trip(path, read_file(path)));
  }
  char text[8192];
  map_text(text, sizeof text,
           "name: every-key\n"
           "gravity: 9.5\n"
           "body: {a: 0.3, b: 0.7}\n"
           "leg: {l1: 0.01, l2: 0.21, l3: 0.29, femur_mass: 0.4, tibia_mass: 0.3, knee: down,\n"
           "      joint_friction: 0.15,\n"
           "      joint_min: [-1, -1.2, -2.5], joint_max: [1, 1.2, 2.5], tau_max: [9, 9, 9]}\n"
           "legs:\n  - {leg: 3, hip: [0.1, 0.4, 0.02], yaw: 1.2, tau_max: [8, 8, 8]}\n"
           "contact: {mu: 0.55, pyramid_facets: 8, fz_max: 400}\n"
           "objective: {weights: torque, q: [1, 2, 3]}\n"
           "solver: {method: qp}\n"
           "can: {bitrate: 500000, master_id: 100, interfaces: [can0, can1, can2, can3, can4, can5]}\n"
           "motor_models:\n"
           "  - {name: AK10-9, p: [-12.5, 12.5], v: [-50, 50], kp: [0, 500], kd: [0, 5], t: [-65, 65]}\n"
           "daemon: {rate_hz: 400, publish_divisor: 2, status_hz: 5, input_timeout_ms: 40,\n"
           "         infeasible_cycles: 4, motor_timeout_ms: 25, heartbeat_timeout_ms: 500,\n"
           "         bringup_timeout_ms: 150, bringup_tries: 4, auto_enable: true,\n"
           "         auto_recover: true, damping_kd: 1.5, stance_kd: 0.25, swing_kp: 40,\n"
           "         swing_kd: 0.8, quaternion_tolerance: 0.002, sched_priority: 60, cpu: 1,\n"
           "         lock_memory: false, lcm_url: \"udpm://239.255.76.67:7668?ttl=0\",\n"
           "         command_key: /etc/hexforce/command.key, state_file: /var/lib/hexforce/s,\n"
           "         allow_unauthenticated_commands: true}\n",
           "  - {leg: 6, joint: 3, interface: can5, id: 3, model: AK10-9, reply_bytes: 8,\n"
           "     direction: -1, zero_offset: 0.125, gear_ratio: 1.5}\n", 17);
  char *printed = round_trip("every-key.yaml", text);
  ck_assert_ptr_nonnull(strstr(printed, "bitrate: 500000"));
  ck_assert_ptr_nonnull(strstr(printed, "name: \"AK10-9\""));
  ck_assert_ptr_nonnull(strstr(printed, "gear_ratio: 1.5, reply_bytes: 8"));
  ck_assert_ptr_nonnull(strstr(printed, "femur_mass: 0.4"));
  ck_assert_ptr_nonnull(strstr(printed, "joint_friction: 0.15"));
  ck_assert_ptr_nonnull(strstr(printed, "state_file: \"/var/lib/hexforce/s\""));
  free(printed);
}
END_TEST

/* Every loader reads the whole file: one that wants the joint map alone
 * (hexforce-motor) refuses a misspelt section, a negative link length and a
 * malformed number elsewhere in it, as hexforced does. */
START_TEST(every_loader_refuses_what_hexforced_refuses)
{
  static const char *const bad[][2] = {
      {"daemonn: {rate_hz: 500}\n", "daemonn: unknown section"},
      {"leg: {l2: -0.2}\n", "leg.l2: must be > 0"},
      {"leg: {joint_friction: -0.1}\n", "leg.joint_friction: must be >= 0"},
      {"contact: {mu: 0.5x}\n", "contact.mu: '0.5x' is not a finite number"},
      {"daemon: {rate_hz: 5}\n", "daemon.rate_hz: 5 is outside [10, 2000]"},
  };
  for (int i = 0; i < (int)(sizeof bad / sizeof bad[0]); i++) {
    char text[4096];
    map_text(text, sizeof text, bad[i][0], "", -1);
    jm_map map;
    hf_daemon_settings set;
    ck_assert_int_eq(load_map(text, &map), -1);
    ck_assert_msg(strstr(err, bad[i][1]) != NULL, "%s", err);
    ck_assert_int_eq(load(text), -1);
    ck_assert_msg(strstr(err, bad[i][1]) != NULL, "%s", err);
    ck_assert_int_eq(RCFG_LoadDaemonString(text, strlen(text), "d.yaml", &set, err, sizeof err), -1);
    ck_assert_msg(strstr(err, bad[i][1]) != NULL, "%s", err);
  }
  /* the whole file is fine: every part loads */
  char good[4096];
  map_text(good, sizeof good, "contact: {mu: 0.5}\n", "", -1);
  jm_map map;
  ck_assert_msg(load_map(good, &map) == 0, "%s", err);
  ck_assert_msg(load(good) == 0, "%s", err);
}
END_TEST

/* A staging folder under the build tree, NAME-XXXXXX, with each of the
 * space-separated folders in dirs made inside it, into stage. */
static void make_stage(char *stage, size_t len, const char *name, const char *dirs)
{
  snprintf(stage, len, "%s/%s-XXXXXX", HEXFORCE_TEST_BUILD_DIR, name);
  ck_assert_ptr_nonnull(mkdtemp(stage));
  char cmd[1024];
  const int n = snprintf(cmd, sizeof cmd, "cd '%s' && mkdir -p %s", stage, dirs);
  ck_assert(n > 0 && (size_t)n < sizeof cmd);
  ck_assert_int_eq(system(cmd), 0);
}

static void remove_stage(const char *stage)
{
  char cmd[512];
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", stage);
  ck_assert_int_eq(system(cmd), 0);
}

START_TEST(data_found_beside_the_binary)
{
  char dir[512];
  /* a binary of this build tree: the source tree's config/ */
  ck_assert_int_eq(DP_ConfigDirFor(HEXFORCE_TEST_BUILD_DIR "/hexforce-solve", dir, sizeof dir), 0);
  ck_assert_str_eq(dir, HEXFORCE_SOURCE_DIR "/config");
  /* installed (a .deb, a --prefix, a DESTDIR staging): beside its bin/ */
  ck_assert_int_eq(DP_ConfigDirFor("/opt/hf/bin/hexforce-solve", dir, sizeof dir), 0);
  ck_assert_str_eq(dir, "/opt/hf/share/hexforce/config");
  ck_assert_int_eq(DP_ConfigDirFor("/stage/usr/sbin/hexforced", dir, sizeof dir), 0);
  ck_assert_str_eq(dir, "/stage/usr/share/hexforce/config");
  /* a sibling tree whose name begins as the build tree's is not it */
  ck_assert_int_eq(DP_ConfigDirFor(HEXFORCE_TEST_BUILD_DIR "-san/bin/x", dir, sizeof dir), 0);
  ck_assert_ptr_null(strstr(dir, HEXFORCE_SOURCE_DIR "/config"));
  ck_assert_int_eq(DP_ConfigDirFor("/hexforce-solve", dir, sizeof dir), 0);   /* at the root: no folder to leave */
  ck_assert_str_eq(dir, "/share/hexforce/config");
  char small[8];
  ck_assert_int_eq(DP_ConfigDirFor("/opt/hf/bin/hexforce-solve", small, sizeof small), -1);
  /* a staging inside the build tree (DESTDIR, CPack's) is an install: its own data */
  char stage[256], data[640], exe[320];
  make_stage(stage, sizeof stage, "data-path-test", "usr/bin usr/share/hexforce/config");
  snprintf(exe, sizeof exe, "%s/usr/bin/hexforce-solve", stage);
  ck_assert_int_eq(DP_ConfigDirFor(exe, dir, sizeof dir), 0);
  snprintf(data, sizeof data, "%s/usr/share/hexforce/config", stage);
  ck_assert_str_eq(dir, data);
  remove_stage(stage);
  /* and this test binary itself is in the build tree: the default model is the source tree's */
  ck_assert_str_eq(RCFG_DefaultPath(), HEXFORCE_SOURCE_DIR "/config/paper-hexapod.yaml");
}
END_TEST

/* Every tool's default is the daemon's configuration where the command is
 * installed: ROOT/usr/bin's in ROOT/etc/hexforce, P/bin's in P/etc/hexforce,
 * as the install puts it; a command of the build tree has none (its tests
 * mean the source tree's models), and a model named on the command line
 * is found in the installed folder by its name. */
START_TEST(tools_default_to_the_daemons_configuration)
{
  char stage[256], cmd[640], exe[320], out[512];
  make_stage(stage, sizeof stage, "daemon-config-test",
             "usr/bin usr/sbin usr/share/hexforce/config opt/hf/bin opt/hf/share/hexforce/config");
  snprintf(exe, sizeof exe, "%s/usr/bin/hexforce-solve", stage);
  ck_assert_int_eq(DP_DaemonConfigFor(exe, out, sizeof out), 0);
  snprintf(cmd, sizeof cmd, "%s/etc/hexforce/hexforced.yaml", stage);
  ck_assert_str_eq(out, cmd);
  snprintf(exe, sizeof exe, "%s/usr/sbin/hexforce-setup", stage);
  ck_assert_int_eq(DP_DaemonConfigFor(exe, out, sizeof out), 0);
  ck_assert_str_eq(out, cmd);
  snprintf(exe, sizeof exe, "%s/opt/hf/bin/hexforce-motor", stage);
  ck_assert_int_eq(DP_DaemonConfigFor(exe, out, sizeof out), 0);
  snprintf(cmd, sizeof cmd, "%s/opt/hf/etc/hexforce/hexforced.yaml", stage);
  ck_assert_str_eq(out, cmd);
  /* not an install (no share/hexforce/config beside it): none */
  snprintf(exe, sizeof exe, "%s/nowhere/bin/hexforce-solve", stage);
  ck_assert_int_eq(DP_DaemonConfigFor(exe, out, sizeof out), -1);
  remove_stage(stage);
  /* this test binary is the build tree's: the default is the model */
  ck_assert_ptr_null(DP_DaemonConfig());
  ck_assert_str_eq(RCFG_ToolDefault(), RCFG_DefaultPath());
  /* a model by name, in the robot configurations' folder */
  char found[512];
  ck_assert_str_eq(RCFG_FindConfig("paper-hexapod-ak80", found, sizeof found),
                   HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml");
  ck_assert_str_eq(RCFG_FindConfig("paper-hexapod-ak80.yaml", found, sizeof found),
                   HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml");
  ck_assert_str_eq(RCFG_FindConfig("no-such-robot", found, sizeof found), "no-such-robot");
  ck_assert_str_eq(RCFG_FindConfig("x/paper-hexapod-ak80", found, sizeof found), "x/paper-hexapod-ak80");
}
END_TEST

START_TEST(config_dir_from_the_environment)
{
  /* (each check test runs in a child of its own: DP_ConfigDir's cache is fresh) */
  ck_assert_int_eq(setenv("HEXFORCE_CONFIG_DIR", "/srv/robots", 1), 0);
  ck_assert_str_eq(DP_ConfigDir(), "/srv/robots");
  ck_assert_str_eq(RCFG_DefaultPath(), "/srv/robots/paper-hexapod.yaml");
}
END_TEST

int main(void)
{
  Suite *s = suite_create("config");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, shipped_models_load);
  tcase_add_test(tc, robot_validation_edges);
  tcase_add_test(tc, values_and_overrides);
  tcase_add_test(tc, errors_name_file_line_key);
  tcase_add_test(tc, joint_maps);
  tcase_add_test(tc, lcm_url_ttl);
  tcase_add_test(tc, print_config_round_trips);
  tcase_add_test(tc, every_loader_refuses_what_hexforced_refuses);
  tcase_add_test(tc, data_found_beside_the_binary);
  tcase_add_test(tc, config_dir_from_the_environment);
  tcase_add_test(tc, tools_default_to_the_daemons_configuration);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
