/* test_controller.c: the daemon's tick without any bus, on simulated time:
 * body-state checks, the safety machine, setpoints per leg mode, latching,
 * stale input, silent motors, bus faults; and LCM in-process (memq). */
#include <check.h>
#include <lcm/lcm.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "config/robot_config.h"
#include "control/kinematics.h"
#include "daemon/core/body_input.h"
#include "daemon/io/command_auth.h"
#include "daemon/core/command_gate.h"
#include "daemon/core/controller.h"
#include "daemon/io/lcm_io.h"
#include "daemon/io/lcm_marshal.h"
#include "daemon/core/loop_stats.h"
#include "daemon/core/safety.h"
#include "drivers/cia402_frame.h"
#include "drivers/mit_frame.h"
#include "hexforce_body_state_t.h"
#include "hexforce_command_t.h"
#include "gait_switches.h"
#include "test_util.h"

#define CONFIG HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml"
#define RATE 500.0

static hf_robot robot;
static jm_map map;
static hf_daemon_settings set;
static controller *ctl;
static cgt_gate *gate;       /* start()'s, for the commands (as hexforced's LCM thread has it) */
static ctl_output out;
static int gate_bad_mac_lines;   /* gate log lines "command enable refused: bad_mac" */

#define GATE_COUNT(field) atomic_load(&CGT_Counters(gate)->field)

static void setup(void)
{
  char err[256];
  ck_assert_msg(RCFG_Load(CONFIG, &robot, err, sizeof err) == 0, "%s", err);
  ck_assert_msg(RCFG_LoadJointMap(CONFIG, &map, err, sizeof err) == 0, "%s", err);
  DSET_SetDefaults(&set);
  set.damping_kd = 1.5;
  set.allow_unauthenticated = 1;   /* the command tests below sign their own */
}

static void start(int dry_run)
{
  char err[256];
  ck_assert_msg((ctl = CTL_Initialise(&robot, &map, &set, dry_run, err, sizeof err)) != NULL, "%s", err);
  CGT_Finalise(gate);   /* a test that starts twice */
  ck_assert_ptr_nonnull(gate = CGT_Initialise(set.allow_unauthenticated));
}

static void teardown(void)
{
  CGT_Finalise(gate);
  gate = NULL;
}

/* A command packet through the gate and, if it lets it through, into the
 * controller, as the loop takes it. Returns 0, or -1 if the gate refused. */
static int through_gate(const uint8_t *buf, int n, double now)
{
  cgt_command cmd;
  const int passed = LMS_Command(gate, buf, n, now, &cmd);
  char line[512];
  while (CGT_NextLog(gate, line, sizeof line) >= 0)
    gate_bad_mac_lines += strstr(line, "command enable refused: bad_mac") != NULL;
  if (!passed)
    return -1;
  CTL_Accept(ctl, &cmd);
  CGT_Taken(gate, cmd.seq);
  if (cmd.command == SAF_CMD_ESTOP)   /* recorded once handed over, as the LCM thread does */
    CGT_RecordEstop(gate, now);
  return 0;
}

static void standing(body_msg *m, int64_t seq)
{
  memset(m, 0, sizeof *m);
  m->seq = seq;
  m->position[2] = 0.35;
  m->orientation[0] = 1.0;
  for (int j = 0; j < HF_LEGS; j++) {
    const double *h = robot.leg[j].hip;
    const double a = atan2(h[1], h[0]);
    m->feet[j][0] = h[0] + 0.2 * cos(a);
    m->feet[j][1] = h[1] + 0.2 * sin(a);
    m->feet[j][2] = 0.0;
    m->mode[j] = BODY_STANCE;
  }
  m->delta = 1.0;
  m->load[2] = -250.0;
}

/* m through the wire: marshalled, encoded, decoded (daemon/io/lcm_marshal)
 * into the controller. */
static void feed(const body_msg *m, double now)
{
  uint8_t buf[1024];
  hexforce_body_state_t wire;
  LMS_BodyMessage(m, &wire);
  const int n = hexforce_body_state_t_encode(buf, 0, sizeof buf, &wire);
  ck_assert_int_gt(n, 0);
  LMS_BodyState(ctl, buf, n, now);
}

static void send_command(int cmd, const char *reason, double now)
{
  hexforce_command_t c = {.command = (int8_t)cmd, .reason = (char *)reason};
  uint8_t buf[256];
  const int n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
  ck_assert_int_eq(through_gate(buf, n, now), 0);
}

/* Motor m's last MIT command in this tick's output, decoded (motor side):
 * 1, the special frame's code, or 0 if it sent none. */
static int mit_command_of(int m, motor_setpoint *motor)
{
  const jm_motor *jm = &map.motors[m];
  for (int k = out.nframes[jm->bus] - 1; k >= 0; k--) {
    const hf_can_frame *f = &out.frames[jm->bus][k];
    if (f->id != jm->motor.node_id || f->len != 8)
      continue;
    mitf_command raw;
    unsigned special = 0;
    if (MITF_UnpackCommand(f, &raw, &special) == 0)
      return (int)special;   /* special frame */
    MITF_CommandToSetpoint(&jm->motor.mit, &raw, motor);
    return 1;
  }
  return 0;
}

/* The same, joint side (through the joint map). */
static int mit_setpoint_of(int m, motor_setpoint *sp)
{
  motor_setpoint motor;
  const int r = mit_command_of(m, &motor);
  if (r == 1)
    JM_SetpointToJoint(&map.motors[m], &motor, sp);
  return r;
}

/* Its gains and feed-forward torque (motor side). */
static int mit_of(int m, double *kp, double *kd, double *tau)
{
  motor_setpoint sp;
  const int r = mit_command_of(m, &sp);
  if (r == 1) {
    *kp = sp.kp;
    *kd = sp.kd;
    *tau = sp.tau;
  }
  return r;
}

static int all_damping(void)
{
  for (int m = 0; m < JM_MOTORS; m++) {
    double kp, kd, tau;
    if (mit_of(m, &kp, &kd, &tau) != 1 || kp != 0.0 || fabs(tau) > 0.01 || fabs(kd - 1.5) > 0.002)
      return 0;
  }
  return 1;
}

/* The controller refuses a configuration hexforced's loaders would have
 * refused too (a caller that builds one itself), naming which part. */
START_TEST(initialise_refuses_a_bad_configuration)
{
  char err[256];
  hf_robot bad = robot;
  bad.leg[0].tau_max[1] = 0.0;
  ck_assert_ptr_null(CTL_Initialise(&bad, &map, &set, 1, err, sizeof err));
  ck_assert_msg(strstr(err, "robot model: leg 1") != NULL, "%s", err);
  jm_map bad_map = map;
  bad_map.motors[4].direction = 2;
  ck_assert_ptr_null(CTL_Initialise(&robot, &bad_map, &set, 1, err, sizeof err));
  ck_assert_msg(strstr(err, "joint map: leg 2 femur (joint 2.2): direction must be 1 or -1") != NULL, "%s", err);
  bad = robot;
  bad.leg[5].tau_max[2] = 1000.0;   /* beyond any AK80-9 */
  ck_assert_ptr_null(CTL_Initialise(&bad, &map, &set, 1, err, sizeof err));
  ck_assert_msg(strstr(err, "torque limits: leg 6 knee (joint 6.3): tau_max 1000 N m") != NULL, "%s", err);
}
END_TEST

START_TEST(body_input_checks)
{
  body_msg m;
  standing(&m, 1);
  fd_problem p;
  body_verdict v;
  ck_assert_int_eq(BODY_Convert(&m, 0, 0, 1e-3, &p, &v), BODY_OK);
  ck_assert(fabs(p.feet[0][2] + 0.35) < 1e-12);
  /* a yawed body: feet rotate into the body frame */
  const double yaw = 0.3;
  m.orientation[0] = cos(yaw / 2);
  m.orientation[3] = sin(yaw / 2);
  const double wx = 1.0, wy = 0.0;
  m.feet[0][0] = wx;
  m.feet[0][1] = wy;
  ck_assert_int_eq(BODY_Convert(&m, 0, 0, 1e-3, &p, &v), BODY_OK);
  ck_assert(fabs(p.feet[0][0] - cos(yaw)) < 1e-12 && fabs(p.feet[0][1] + sin(yaw)) < 1e-12);
  body_msg bad = m;
  bad.feet[3][1] = NAN;
  ck_assert_int_eq(BODY_Convert(&bad, 0, 0, 1e-3, &p, &v), BODY_R_NOT_FINITE);
  ck_assert_int_eq(v.leg, 4);
  /* each field that is not finite is named as such (a NaN orientation is
   * not a quaternion of the wrong norm: that is another reason) */
  static const struct {
    size_t offset;
    int leg;
    const char *field;
  } nonfinite[] = {
    {offsetof(body_msg, position[1]), 0, "position"},
    {offsetof(body_msg, orientation[2]), 0, "orientation"},
    {offsetof(body_msg, load[4]), 0, "load"},
    {offsetof(body_msg, delta), 0, "delta"},
    {offsetof(body_msg, normals[2][0]), 3, "normals"},
  };
  for (size_t k = 0; k < sizeof nonfinite / sizeof nonfinite[0]; k++) {
    bad = m;
    const double x = k % 2 ? INFINITY : NAN;
    memcpy((char *)&bad + nonfinite[k].offset, &x, sizeof x);
    ck_assert_int_eq(BODY_Convert(&bad, 0, 0, 1e-3, &p, &v), BODY_R_NOT_FINITE);
    ck_assert_int_eq(v.leg, nonfinite[k].leg);
    ck_assert_str_eq(v.field, nonfinite[k].field);
  }
  bad = m;
  bad.orientation[0] *= 1.01;
  ck_assert_int_eq(BODY_Convert(&bad, 0, 0, 1e-3, &p, &v), BODY_R_QUATERNION);
  bad = m;
  bad.mode[5] = 9;
  ck_assert_int_eq(BODY_Convert(&bad, 0, 0, 1e-3, &p, &v), BODY_R_MODE);
  ck_assert_int_eq(v.leg, 6);
  bad = m;
  bad.mode[0] = BODY_UNLOADING;
  bad.delta = 1.5;
  ck_assert_int_eq(BODY_Convert(&bad, 0, 0, 1e-3, &p, &v), BODY_R_DELTA);
  /* a loading leg: its factor into the problem, checked like delta */
  bad = m;
  bad.mode[3] = BODY_LOADING;
  bad.loading = 0.25;
  ck_assert_int_eq(BODY_Convert(&bad, 0, 0, 1e-3, &p, &v), BODY_OK);
  ck_assert_int_eq(p.mode[3], HF_MODE_LOADING);
  ck_assert_double_eq(p.lambda, 0.25);
  bad.loading = 1.5;
  ck_assert_int_eq(BODY_Convert(&bad, 0, 0, 1e-3, &p, &v), BODY_R_DELTA);
  ck_assert_str_eq(v.field, "loading");
  char why[128];
  BODY_Describe(&v, why, sizeof why);
  ck_assert_msg(strstr(why, "loading 1.5 outside [0, 1]") != NULL, "%s", why);
  bad.loading = NAN;
  ck_assert_int_eq(BODY_Convert(&bad, 0, 0, 1e-3, &p, &v), BODY_R_NOT_FINITE);
  ck_assert_str_eq(v.field, "loading");
  bad = m;
  bad.loading = 7.0;   /* no leg loading: the factor is not used, and p.lambda is 0 */
  ck_assert_int_eq(BODY_Convert(&bad, 0, 0, 1e-3, &p, &v), BODY_OK);
  ck_assert_double_eq(p.lambda, 0.0);
  ck_assert_int_eq(BODY_Convert(&m, 5, 1, 1e-3, &p, &v), BODY_R_SEQ);
  char text[128];
  BODY_Describe(&v, text, sizeof text);
  ck_assert_ptr_nonnull(strstr(text, "seq"));
}
END_TEST

/* Friction about the ground, not the body (issue 11): a body pitched 10
 * degrees on flat ground under a load whose ground force leans 0.3 of its
 * normal part sideways (inside the pyramid about world up, 0.35; about the
 * pitched body's z it would be 0.50) gets a distribution, the world up axis
 * moved into the body frame as each foot's normal; and an explicit normal
 * in the world frame is moved in the same way. */
/* Every field of a body state, drawn at random (the seed printed:
 * HEXFORCE_TEST_SEED): each of its 69 numbers made NaN, +Inf or -Inf in
 * turn is refused as not finite, naming its field and (for a leg's) its
 * leg, and nothing of it reaches the problem; each of the 4^6 combinations
 * of the valid modes is taken with its factors in range, and refused with
 * one out of range; a mode that is none of them is refused, naming the
 * first such leg; a value past its range (a foot 1 km away, a load of 1e6
 * N, a swing foot at 100 m/s, a normal too long or too short) is refused,
 * named. */
typedef struct {
  size_t offset;   /* of its first double */
  int count, per_leg;
  const char *name;
} body_field;

static const body_field BODY_FIELDS[] = {
    {offsetof(body_msg, position), 3, 0, "position"},
    {offsetof(body_msg, orientation), 4, 0, "orientation"},
    {offsetof(body_msg, feet), 18, 3, "feet"},
    {offsetof(body_msg, delta), 1, 0, "delta"},
    {offsetof(body_msg, loading), 1, 0, "loading"},
    {offsetof(body_msg, foot_velocity), 18, 3, "foot_velocity"},
    {offsetof(body_msg, load), 6, 0, "load"},
    {offsetof(body_msg, normals), 18, 3, "normals"},
};

START_TEST(body_input_every_field)
{
  tu_rng rng = TU_Seed("body_input_every_field");
  body_msg m;
  standing(&m, 1);
  fd_problem p;
  body_verdict v;
  int fields = 0;
  const double bad_values[3] = {NAN, INFINITY, -INFINITY};
  for (size_t f = 0; f < sizeof BODY_FIELDS / sizeof BODY_FIELDS[0]; f++)
    for (int i = 0; i < BODY_FIELDS[f].count; i++, fields++) {
      body_msg bad = m;
      const double x = bad_values[tu_next(&rng) % 3];
      memcpy((char *)&bad + BODY_FIELDS[f].offset + sizeof(double) * (size_t)i, &x, sizeof x);
      memset(&p, 0x5a, sizeof p);
      const fd_problem untouched = p;
      ck_assert_int_eq(BODY_Convert(&bad, 0, 0, 1e-3, &p, &v), BODY_R_NOT_FINITE);
      ck_assert_str_eq(v.field, BODY_FIELDS[f].name);
      ck_assert_int_eq(v.leg, BODY_FIELDS[f].per_leg ? i / BODY_FIELDS[f].per_leg + 1 : 0);
      ck_assert(memcmp(&p, &untouched, sizeof p) == 0);
    }
  ck_assert_int_eq(fields, 69);
  const int8_t modes[4] = {BODY_SWING, BODY_STANCE, BODY_UNLOADING, BODY_LOADING};
  for (int combo = 0; combo < 4096; combo++) {
    body_msg b = m;
    int unloading = 0, loading = 0;
    for (int j = 0, c = combo; j < HF_LEGS; j++, c /= 4) {
      b.mode[j] = modes[c % 4];
      unloading |= c % 4 == 2;
      loading |= c % 4 == 3;
    }
    b.delta = (double)(tu_next(&rng) % 1001) / 1000.0;
    b.loading = (double)(tu_next(&rng) % 1001) / 1000.0;
    ck_assert_int_eq(BODY_Convert(&b, 0, 0, 1e-3, &p, &v), BODY_OK);
    for (int j = 0; j < HF_LEGS; j++)
      ck_assert_int_eq(p.mode[j], (hf_leg_mode)b.mode[j]);
    ck_assert(TU_AllFinite(&p.feet[0][0], 18) && TU_AllFinite(&p.normals[0][0], 18));
    if (unloading) {
      b.delta = tu_next(&rng) % 2 ? -0.01 : 1.01;
      ck_assert_int_eq(BODY_Convert(&b, 0, 0, 1e-3, &p, &v), BODY_R_DELTA);
      ck_assert_str_eq(v.field, "delta");
      b.delta = 0.5;
    }
    if (loading) {
      b.loading = tu_next(&rng) % 2 ? -0.01 : 1.01;
      ck_assert_int_eq(BODY_Convert(&b, 0, 0, 1e-3, &p, &v), BODY_R_DELTA);
      ck_assert_str_eq(v.field, "loading");
    }
    const int leg = (int)(tu_next(&rng) % HF_LEGS);
    b = m;
    b.mode[leg] = (int8_t)(4 + tu_next(&rng) % 120);
    ck_assert_int_eq(BODY_Convert(&b, 0, 0, 1e-3, &p, &v), BODY_R_MODE);
    ck_assert_int_eq(v.leg, leg + 1);
  }
  for (int k = 0; k < 200; k++) {
    body_msg b = m;
    const int leg = (int)(tu_next(&rng) % HF_LEGS), axis = (int)(tu_next(&rng) % 3), which = k % 4;
    const double sign = tu_next(&rng) % 2 ? 1.0 : -1.0;
    static const char *const names[4] = {"feet", "load", "foot_velocity", "normals"};
    if (which == 0)
      b.feet[leg][axis] = b.position[axis] + sign * 1000.5;
    else if (which == 1)
      b.load[leg] = sign * 1.0001e6;
    else if (which == 2)
      b.foot_velocity[leg][axis] = sign * 100.5;
    else {   /* a direction is 1e-6 to 1e6 long (or 0: world up): just inside is taken */
      const int big = tu_next(&rng) % 2;
      for (int r = 0; r < 3; r++)
        b.normals[leg][r] = r == axis ? sign * (big ? 0.99e6 : 1.01e-6) : 0.0;
      ck_assert_int_eq(BODY_Convert(&b, 0, 0, 1e-3, &p, &v), BODY_OK);
      b.normals[leg][axis] = sign * (big ? 1.01e6 : 0.99e-6);
    }
    ck_assert_int_eq(BODY_Convert(&b, 0, 0, 1e-3, &p, &v), BODY_R_RANGE);
    ck_assert_str_eq(v.field, names[which]);
    if (which != 1)
      ck_assert_int_eq(v.leg, leg + 1);
  }
}
END_TEST

/* R = Rz(yaw) Ry(pitch) Rx(roll), composed from the three axis rotations:
 * an independent check of the quaternion's matrix in body_input.c. */
static void euler_matrix(double roll, double pitch, double yaw, double R[3][3])
{
  const double X[3][3] = {{1, 0, 0}, {0, cos(roll), -sin(roll)}, {0, sin(roll), cos(roll)}};
  const double Y[3][3] = {{cos(pitch), 0, sin(pitch)}, {0, 1, 0}, {-sin(pitch), 0, cos(pitch)}};
  const double Z[3][3] = {{cos(yaw), -sin(yaw), 0}, {sin(yaw), cos(yaw), 0}, {0, 0, 1}};
  double YX[3][3];
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++) {
      YX[r][c] = 0;
      for (int k = 0; k < 3; k++)
        YX[r][c] += Y[r][k] * X[k][c];
    }
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++) {
      R[r][c] = 0;
      for (int k = 0; k < 3; k++)
        R[r][c] += Z[r][k] * YX[k][c];
    }
}

START_TEST(body_input_any_orientation)
{
  /* roll, pitch and yaw all at once, and a quaternion not of unit length
   * (within the tolerance): every element of the rotation is exercised */
  const double roll = 0.21, pitch = -0.17, yaw = 0.9;
  const double cr = cos(roll / 2), sr = sin(roll / 2), cp = cos(pitch / 2), sp = sin(pitch / 2),
               cy = cos(yaw / 2), sy = sin(yaw / 2);
  const double qw = cr * cp * cy + sr * sp * sy, qx = sr * cp * cy - cr * sp * sy,
               qy = cr * sp * cy + sr * cp * sy, qz = cr * cp * sy - sr * sp * cy;
  double R[3][3];
  euler_matrix(roll, pitch, yaw, R);
  body_msg m;
  standing(&m, 1);
  const double scale = 1.0 + 4e-4;
  m.orientation[0] = qw * scale;
  m.orientation[1] = qx * scale;
  m.orientation[2] = qy * scale;
  m.orientation[3] = qz * scale;
  m.position[0] = 0.3;
  m.position[1] = -0.2;
  m.position[2] = 0.35;
  for (int j = 0; j < HF_LEGS; j++) {   /* feet off the plane too: every column counts */
    m.feet[j][0] = 0.1 * j - 0.2;
    m.feet[j][1] = 0.05 * j * j - 0.3;
    m.feet[j][2] = 0.02 * j - 0.05;
  }
  m.normals[4][0] = 0.2;   /* one ground normal of its own */
  m.normals[4][1] = -0.1;
  m.normals[4][2] = 1.0;
  m.normals[5][1] = 0.6;   /* and one along y alone (a wall): given, not "none" */
  fd_problem pb;
  body_verdict v;
  ck_assert_int_eq(BODY_Convert(&m, 0, 0, 1e-3, &pb, &v), BODY_OK);
  for (int j = 0; j < HF_LEGS; j++) {
    const double d[3] = {m.feet[j][0] - m.position[0], m.feet[j][1] - m.position[1], m.feet[j][2] - m.position[2]};
    const double up[3] = {0, 0, 1};
    const double *n = j >= 4 ? m.normals[j] : up;
    for (int r = 0; r < 3; r++) {   /* R^T d and R^T n */
      const double want = R[0][r] * d[0] + R[1][r] * d[1] + R[2][r] * d[2];
      const double want_n = R[0][r] * n[0] + R[1][r] * n[1] + R[2][r] * n[2];
      ck_assert_double_eq_tol(pb.feet[j][r], want, 1e-12);
      ck_assert_double_eq_tol(pb.normals[j][r], want_n, 1e-12);
    }
  }
}
END_TEST

START_TEST(body_input_normals_and_pitched_body)
{
  body_msg m;
  standing(&m, 1);
  const double p = 10.0 * HF_PI / 180.0;
  m.orientation[0] = cos(p / 2);
  m.orientation[2] = sin(p / 2);   /* about y: nose down */
  fd_problem pb;
  body_verdict v;
  ck_assert_int_eq(BODY_Convert(&m, 0, 0, 1e-3, &pb, &v), BODY_OK);
  for (int j = 0; j < HF_LEGS; j++) {   /* R^T (0,0,1) = (-sin p, 0, cos p) */
    ck_assert_double_eq_tol(pb.normals[j][0], -sin(p), 1e-12);
    ck_assert_double_eq_tol(pb.normals[j][1], 0.0, 1e-12);
    ck_assert_double_eq_tol(pb.normals[j][2], cos(p), 1e-12);
  }
  m.normals[2][0] = 0.0;   /* leg 3 on a ramp: world (0, 0.5, 1), any length */
  m.normals[2][1] = 0.5;
  m.normals[2][2] = 1.0;
  ck_assert_int_eq(BODY_Convert(&m, 0, 0, 1e-3, &pb, &v), BODY_OK);
  ck_assert_double_eq_tol(pb.normals[2][1], 0.5, 1e-12);
  ck_assert_double_eq_tol(pb.normals[2][2], cos(p), 1e-12);
  m.normals[2][1] = NAN;
  ck_assert_int_eq(BODY_Convert(&m, 0, 0, 1e-3, &pb, &v), BODY_R_NOT_FINITE);
  ck_assert_int_eq(v.leg, 3);
  ck_assert_str_eq(v.field, "normals");
  m.normals[2][0] = 1e-9;
  m.normals[2][1] = m.normals[2][2] = 0.0;
  ck_assert_int_eq(BODY_Convert(&m, 0, 0, 1e-3, &pb, &v), BODY_R_RANGE);
  memset(m.normals, 0, sizeof m.normals);

  /* through the tick: feet on flat ground, a tripod, the load in the body frame */
  start(1);
  double now = 1.0;
  send_command(SAF_CMD_ENABLE, "test", now);
  const double fw[3] = {0.3 * 250.0, 0.0, -250.0};   /* world: gravity and a push */
  const double R[3][3] = {{cos(p), 0, sin(p)}, {0, 1, 0}, {-sin(p), 0, cos(p)}};
  for (int k = 0; k < 5; k++, now += 1 / RATE) {
    m.seq = k + 2;
    for (int j = 3; j < 6; j++)
      m.mode[j] = BODY_SWING;
    for (int i = 0; i < 3; i++)
      m.load[i] = R[0][i] * fw[0] + R[1][i] * fw[1] + R[2][i] * fw[2];
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
  }
  char why[200];
  FD_DescribeResult(CTL_Result(ctl), why, sizeof why);
  ck_assert_msg(CTL_Result(ctl)->status == FD_OK, "pitched body: %s", why);
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  CTL_Finalise(ctl);
}
END_TEST

/* The names the log gives states and faults ("fault cleared: stale"). */
START_TEST(state_and_fault_names)
{
  static const char *const faults[SAF_F_COUNT] = {"stale", "invalid", "unreachable", "infeasible", "motor", "bus"};
  for (int f = 0; f < SAF_F_COUNT; f++)
    ck_assert_str_eq(SAF_FaultName((saf_fault)f), faults[f]);
  ck_assert_str_eq(SAF_FaultName(SAF_F_COUNT), "none");
  ck_assert_str_eq(SAF_FaultName((saf_fault)-1), "none");
  ck_assert_str_eq(SAF_StateName(SAF_IDLE), "IDLE");
  ck_assert_str_eq(SAF_StateName(SAF_ESTOP), "ESTOP");
}
END_TEST

START_TEST(safety_machine)
{
  saf_machine s;
  SAF_Init(&s, 0);
  ck_assert_int_eq(s.state, SAF_IDLE);
  ck_assert_int_eq(SAF_Step(&s, SAF_CMD_NONE, 1u << SAF_F_STALE, 1), 0);   /* faults don't act in IDLE */
  ck_assert_int_eq(SAF_Step(&s, SAF_CMD_ENABLE, 1u << SAF_F_STALE, 2), 1);
  ck_assert_int_eq(s.nstep, 2);                                            /* IDLE -> RUNNING -> SAFE */
  ck_assert_int_eq(s.state, SAF_SAFE);
  ck_assert_int_eq(s.step[1].fault, SAF_F_STALE);
  ck_assert_int_eq(SAF_Step(&s, SAF_CMD_NONE, 0, 3), 0);                   /* no auto_recover */
  ck_assert_int_eq(s.state, SAF_SAFE);
  ck_assert_int_eq(SAF_Step(&s, SAF_CMD_ENABLE, 0, 4), 1);
  ck_assert_int_eq(s.state, SAF_RUNNING);
  ck_assert_int_eq(SAF_Step(&s, SAF_CMD_ESTOP, 0, 5), 1);
  ck_assert_int_eq(s.state, SAF_ESTOP);
  ck_assert_int_eq(SAF_Step(&s, SAF_CMD_ENABLE, 0, 6), -1);                /* latched */
  ck_assert_int_eq(SAF_Step(&s, SAF_CMD_DISABLE, 0, 7), -1);
  ck_assert_int_eq(s.state, SAF_ESTOP);
  ck_assert_int_eq(SAF_Step(&s, SAF_CMD_CLEAR_FAULT, 0, 8), 1);
  ck_assert_int_eq(s.state, SAF_IDLE);
  SAF_Init(&s, 1);
  SAF_Step(&s, SAF_CMD_ENABLE, 1u << SAF_F_MOTOR, 1);
  ck_assert_int_eq(s.state, SAF_SAFE);
  ck_assert_int_eq(SAF_Step(&s, SAF_CMD_NONE, 0, 2), 1);                   /* auto_recover */
  ck_assert_int_eq(s.state, SAF_RUNNING);
  ck_assert_int_eq(s.last.cause, SAF_CAUSE_RECOVERED);
}
END_TEST

/* Stale input: damping on all 18 motors within timeout + 2 periods, in 100
 * of 100 trials with the last state arriving at a random phase. */
START_TEST(stale_input_damps_within_bound)
{
  const double period = 1.0 / RATE;
  srand(7);
  for (int trial = 0; trial < 100; trial++) {
    start(1);
    double now = 1.0;
    body_msg m;
    int64_t seq = 1;
    send_command(SAF_CMD_ENABLE, "test", now);
    for (int k = 0; k < 100; k++) {
      standing(&m, seq++);
      feed(&m, now);
      CTL_Tick(ctl, now, NULL, &out);
      now += period;
    }
    ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
    /* the last state arrives somewhere inside the next period */
    const double t_last = now + period * (double)rand() / RAND_MAX;
    standing(&m, seq++);
    feed(&m, t_last);
    double damped_at = -1;
    for (int k = 0; k < 100 && damped_at < 0; k++) {
      now += period;
      CTL_Tick(ctl, now, NULL, &out);
      if (CTL_State(ctl) == SAF_SAFE && all_damping())
        damped_at = now;
    }
    ck_assert_msg(damped_at > 0, "trial %d: never damped", trial);
    ck_assert_msg(damped_at - t_last <= set.input_timeout_s + 2 * period + 1e-9,
                  "trial %d: damping %.3f ms after the last state", trial, (damped_at - t_last) * 1e3);
    /* the reason names the state's age and the timeout, both in ms */
    char text[256];
    CTL_DescribeFault(ctl, SAF_F_STALE, CTL_FaultDetail(ctl, SAF_F_STALE), text, sizeof text);
    double age_ms = -1, timeout_ms = -1;
    ck_assert_msg(sscanf(text, "stale input: last body state %lf ms ago (timeout %lf ms)", &age_ms,
                         &timeout_ms) == 2, "%s", text);
    ck_assert_double_eq_tol(timeout_ms, set.input_timeout_s * 1e3, 0.5);
    ck_assert_msg(age_ms > set.input_timeout_s * 1e3 - 0.5 && age_ms <= (damped_at - t_last) * 1e3 + 0.5,
                  "%s (damped %.3f ms after the last state)", text, (damped_at - t_last) * 1e3);
    CTL_Finalise(ctl);
  }
}
END_TEST

START_TEST(setpoints_per_leg_mode_and_latch)
{
  start(1);
  double now = 1.0;
  body_msg m;
  send_command(SAF_CMD_ENABLE, "test", now);
  standing(&m, 1);
  feed(&m, now);
  CTL_Tick(ctl, now, NULL, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  ck_assert_int_eq(CTL_Result(ctl)->status, FD_OK);
  ck_assert_int_eq(CTL_JointCommandMessage(ctl)->utime, (int64_t)(now * 1e6));   /* the tick's own time */
  double six_legs[HF_LEGS][3];   /* the stance's forces, all six legs loaded */
  memcpy(six_legs, CTL_Result(ctl)->forces, sizeof six_legs);
  /* the joint command published is what was sent, every motor of it */
  const ctl_joint_command_msg *jcm = CTL_JointCommandMessage(ctl);
  for (int k = 0; k < JM_MOTORS; k++)
    ck_assert_msg(jcm->q[k] == CTL_Sent(ctl, k).q && jcm->qd[k] == CTL_Sent(ctl, k).qd &&
                  jcm->kp[k] == CTL_Sent(ctl, k).kp && jcm->kd[k] == CTL_Sent(ctl, k).kd &&
                  jcm->tau[k] == CTL_Sent(ctl, k).tau,
                  "joint command of motor %d: not what was sent", k);
  /* six legs standing: stance torques, Kp 0, stance Kd */
  for (int k = 0; k < JM_MOTORS; k++) {
    ck_assert(CTL_Sent(ctl, k).kp == 0.0 && CTL_Sent(ctl, k).kd == set.stance_kd);
    ck_assert(fabs(CTL_Sent(ctl, k).tau - CTL_Result(ctl)->torques[k / 3][k % 3]) < 1e-12);
  }
  /* legs 1, 2, 3 turn unloading at delta 1: they keep the forces they had,
   * latched at this tick (solved with them still in stance) */
  now += 1 / RATE;
  standing(&m, 2);
  for (int j = 0; j < 3; j++)
    m.mode[j] = BODY_UNLOADING;
  m.delta = 1.0;
  feed(&m, now);
  CTL_Tick(ctl, now, NULL, &out);
  ck_assert_int_eq(CTL_Result(ctl)->status, FD_OK);
  double latched[3][3];
  memcpy(latched, CTL_Latch(ctl)->latched, sizeof latched);
  /* exactly the six-leg forces of this stance (the geometry and load have
   * not changed since tick 1), and at delta 1 the legs carry all of it */
  for (int j = 0; j < 3; j++)
    for (int r = 0; r < 3; r++) {
      ck_assert_double_eq_tol(latched[j][r], six_legs[j][r], 1e-9);
      ck_assert_double_eq_tol(CTL_Result(ctl)->forces[j][r], latched[j][r], 1e-9);
    }
  ck_assert(latched[0][2] > 10.0 && latched[1][2] > 10.0 && latched[2][2] > 10.0);
  /* halfway: the unloading legs carry half the latched force */
  now += 1 / RATE;
  m.seq = 3;
  m.delta = 0.5;
  feed(&m, now);
  CTL_Tick(ctl, now, NULL, &out);
  ck_assert_int_eq(CTL_Result(ctl)->status, FD_OK);
  for (int j = 0; j < 3; j++)
    for (int r = 0; r < 3; r++)
      ck_assert(fabs(CTL_Result(ctl)->forces[j][r] - 0.5 * latched[j][r]) < 1e-9);
  /* swing: position targets with the swing gains, no torque */
  now += 1 / RATE;
  m.seq = 4;
  for (int j = 0; j < 3; j++)
    m.mode[j] = BODY_SWING;
  m.feet[0][2] = 0.05;
  feed(&m, now);
  CTL_Tick(ctl, now, NULL, &out);
  ck_assert_int_eq(CTL_Result(ctl)->status, FD_OK);
  for (int k = 0; k < 3; k++) {
    ck_assert(CTL_Sent(ctl, k).kp == set.swing_kp && CTL_Sent(ctl, k).kd == set.swing_kd);
    ck_assert(CTL_Sent(ctl, k).tau == 0.0);
    ck_assert(fabs(CTL_Sent(ctl, k).q - CTL_Result(ctl)->joints[0][k]) < 1e-12);
  }
  CTL_Finalise(ctl);
}
END_TEST

/* f = -J^-T tau for leg `leg` at the joints of foot `foot` (body frame):
 * the force a leg's three decoded torques stand for. */
static void force_from_torques(int leg, const double foot[3], const double tau[3], double f[3])
{
  double q[3], jac[3][3];
  KIN_Inverse(&robot, leg, foot, q, NULL);
  KIN_Jacobian(&robot, leg, q, jac);
  /* J^T f = -tau: solve by Cramer's rule on A = J^T */
  double a[3][3];
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++)
      a[r][c] = jac[c][r];
  const double det = a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) -
                     a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
                     a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
  for (int k = 0; k < 3; k++) {
    double m[3][3];
    memcpy(m, a, sizeof m);
    for (int r = 0; r < 3; r++)
      m[r][k] = -tau[r];
    f[k] = (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
            m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
            m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])) / det;
  }
}

/* Every gait switch of gait_switches.h through the daemon's tick: the
 * forces decoded from the frames on the bus step no more across the switch
 * than they change inside a phase, plus 1 N (issue 11; the old latch made
 * 76 N six legs to three). */
START_TEST(gait_switches_through_the_tick)
{
  static double forces[GS_TICKS][HF_LEGS][3];
  const gs_switch *sw = &GS_SWITCHES[_i];
  start(1);
  double fw[HF_LEGS][3];
  gs_footholds(&robot, fw);
  double now = 1.0;
  send_command(SAF_CMD_ENABLE, "test", now);
  for (int i = 0; i < GS_TICKS; i++, now += 1.0 / GS_RATE) {
    body_msg m;
    memset(&m, 0, sizeof m);
    m.seq = i + 1;
    m.orientation[0] = 1.0;
    gs_body(i, m.position, m.load);
    hf_leg_mode mode[HF_LEGS];
    m.delta = gs_modes(sw, i, mode);
    m.loading = gs_lambda(sw, i);
    for (int j = 0; j < HF_LEGS; j++) {
      memcpy(m.feet[j], fw[j], sizeof fw[j]);
      m.mode[j] = (int8_t)mode[j];
    }
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
    ck_assert_msg(CTL_Result(ctl)->status == FD_OK, "%s: tick %d not ok", sw->name, i);
    for (int j = 0; j < HF_LEGS; j++) {
      double tau[3], foot[3];
      for (int k = 0; k < 3; k++) {
        double kp, kd;
        ck_assert_int_eq(mit_of(3 * j + k, &kp, &kd, &tau[k]), 1);
        foot[k] = fw[j][k] - m.position[k];
      }
      if (mode[j] == HF_MODE_SWING)
        memset(forces[i][j], 0, sizeof forces[i][j]);
      else
        force_from_torques(j, foot, tau, forces[i][j]);
    }
  }
  double inside, across;
  gs_changes((const double (*)[HF_LEGS][3])forces, &inside, &across);
  printf("%-36s on the bus: largest change inside a phase %6.3f N, across the switch %6.3f N\n",
         sw->name, inside, across);
  ck_assert(inside > 0.0);
  ck_assert_msg(across <= inside + 1.0, "%s: %.3f N across the switch, %.3f N inside", sw->name,
                across, inside);
  CTL_Finalise(ctl);
}
END_TEST

START_TEST(infeasible_held_then_safe)
{
  set.infeasible_cycles = 5;
  start(1);
  double now = 1.0;
  body_msg m;
  send_command(SAF_CMD_ENABLE, "test", now);
  standing(&m, 1);
  feed(&m, now);
  CTL_Tick(ctl, now, NULL, &out);
  const double held = CTL_Sent(ctl, 1).tau;
  int safe_at = -1;
  for (int k = 0; k < 20 && safe_at < 0; k++) {
    now += 1 / RATE;
    standing(&m, 2 + k);
    m.load[2] = -5000.0;   /* beyond what 18 N m joints can carry */
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    ck_assert(CTL_Result(ctl)->status != FD_OK);
    if (CTL_State(ctl) == SAF_SAFE)
      safe_at = k + 1;
    else
      ck_assert(CTL_Sent(ctl, 1).tau == held);   /* the last good setpoint, held */
  }
  ck_assert_int_eq(safe_at, 6);
  ck_assert_int_eq(CTL_Safety(ctl)->last.fault, SAF_F_INFEASIBLE);
  ck_assert(all_damping());
  char line[512];
  int found = 0;
  while (CTL_PopEvent(ctl, line, sizeof line) >= 0)
    found |= strstr(line, "RUNNING -> SAFE: infeasible for 6 ticks") != NULL;
  ck_assert_msg(found, "transition event with the reason");
  CTL_Finalise(ctl);
}
END_TEST

/* A robot resting on its belly (or hanging on a stand) moves its legs with
 * every leg in swing and nothing to carry: the daemon stays RUNNING and
 * sends the swing legs' position setpoints; asked to carry a load with no
 * foot down, it refuses it (invalid) and goes SAFE. */
START_TEST(all_swing_resting_stays_running)
{
  start(1);
  double now = 1.0;
  body_msg m;
  send_command(SAF_CMD_ENABLE, "test", now);
  for (int k = 0; k < 20; k++) {
    standing(&m, 1 + k);
    for (int j = 0; j < HF_LEGS; j++) {
      m.mode[j] = BODY_SWING;
      m.feet[j][2] = 0.30;   /* folded above the ground: the body on its belly */
    }
    m.position[2] = 0.03;
    memset(m.load, 0, sizeof m.load);
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    ck_assert_int_eq(CTL_Result(ctl)->status, FD_OK);
    ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
    now += 1 / RATE;
  }
  for (int mo = 0; mo < JM_MOTORS; mo++) {
    double kp, kd, tau;
    ck_assert_int_eq(mit_of(mo, &kp, &kd, &tau), 1);
    ck_assert_msg(kp > 0.0, "motor %d: a swing leg's position loop (kp %g)", mo, kp);
  }
  m.load[2] = -250.0;   /* the weight with no foot down */
  m.seq++;
  feed(&m, now);
  CTL_Tick(ctl, now, NULL, &out);
  ck_assert_int_eq(CTL_Result(ctl)->reason, FD_R_TOO_FEW_STANCE);
  ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
  ck_assert_int_eq(CTL_Safety(ctl)->last.fault, SAF_F_INVALID);
  CTL_Finalise(ctl);
}
END_TEST

/* Held setpoints belong to the RUNNING period they were computed in: after
 * SAFE (a bus down for a while), the first RUNNING tick whose input has no
 * distribution gets damping, never the setpoint held from before SAFE. */
START_TEST(no_held_setpoint_after_safe)
{
  set.auto_recover = 1;
  set.infeasible_cycles = 5;
  start(1);
  double now = 1.0;
  int64_t seq = 1;
  body_msg m;
  ctl_bus_health health[JM_MAX_BUSES];
  memset(health, 0, sizeof health);
  send_command(SAF_CMD_ENABLE, "test", now);
  standing(&m, seq++);
  m.load[2] = -200.0;   /* held torques differ from damping's zero */
  feed(&m, now);
  CTL_Tick(ctl, now, health, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  ck_assert(fabs(CTL_Sent(ctl, 1).tau) > 1.0);
  health[2].down = 1;   /* SAFE for 10 ticks, input fine */
  for (int k = 0; k < 10; k++) {
    now += 1 / RATE;
    standing(&m, seq++);
    feed(&m, now);
    CTL_Tick(ctl, now, health, &out);
    ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
  }
  health[2].down = 0;   /* back, and the new input has no distribution */
  now += 1 / RATE;
  standing(&m, seq++);
  m.load[2] = -5000.0;
  feed(&m, now);
  CTL_Tick(ctl, now, health, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  ck_assert(CTL_Result(ctl)->status != FD_OK);
  ck_assert_msg(all_damping(), "a setpoint held from before SAFE was replayed");
  /* a feasible input: its own setpoints, then held while briefly infeasible */
  now += 1 / RATE;
  standing(&m, seq++);
  feed(&m, now);
  CTL_Tick(ctl, now, health, &out);
  const double good = CTL_Sent(ctl, 1).tau;
  ck_assert(fabs(good) > 1.0);
  now += 1 / RATE;
  standing(&m, seq++);
  m.load[2] = -5000.0;
  feed(&m, now);
  CTL_Tick(ctl, now, health, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  ck_assert(CTL_Sent(ctl, 1).tau == good);
  CTL_Finalise(ctl);
}
END_TEST

/* Every MIT motor replies (8-byte firmware: error code `error` from motor
 * `faulty`, 0 from the others; none from `mute`). */
static void mit_replies(double now, int faulty, int error, int mute)
{
  for (int mm = 0; mm < JM_MOTORS; mm++) {
    if (mm == mute)
      continue;
    hf_can_frame r = {map.motors[mm].motor.master_id, 8, {0}};
    r.data[0] = (uint8_t)map.motors[mm].motor.node_id;
    r.data[1] = 0x90;   /* p = +0.78 rad: not the zero a blind damping would hold */
    r.data[3] = 0x80;
    r.data[4] = 0x08;
    r.data[6] = 30;
    r.data[7] = (uint8_t)(mm == faulty ? error : 0);
    ck_assert_int_eq(CTL_Feedback(ctl, map.motors[mm].bus, &r, now), mm);
  }
}

/* Frames with id `id` (and, for 8-byte MIT specials, last byte `last`) to
 * motor m in this tick's output. */
static int frames_to(int m, uint32_t id, int last)
{
  const int bus = map.motors[m].bus;
  int n = 0;
  for (int k = 0; k < out.nframes[bus]; k++)
    n += out.frames[bus][k].id == id && (last < 0 || out.frames[bus][k].data[7] == last);
  return n;
}

/* A drive fault (an MIT error code) latches: SAFE, and that motor gets no
 * torque, even once the drive reports 0 and with auto_recover, until a
 * signed CLEAR_FAULT, which sends one fault reset (enter motor mode). */
START_TEST(drive_fault_latches_until_clear_fault)
{
  set.auto_recover = 1;
  start(0);
  double now = 1.0;
  int64_t seq = 1;
  body_msg m;
  send_command(SAF_CMD_ENABLE, "test", now);
  const int faulty = 4;
  for (int k = 0; k < 200; k++, now += 1 / RATE) {
    standing(&m, seq++);
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    if (k == 20)
      ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
    if (k > 30) {
      ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
      double kp, kd, tau;
      ck_assert_int_eq(mit_of(faulty, &kp, &kd, &tau), 1);
      ck_assert_msg(kp == 0.0 && kd == 0.0 && fabs(tau) < 0.01, "latched motor gets kd %g", kd);
      ck_assert_int_eq(frames_to(faulty, map.motors[faulty].motor.node_id, 0xFC), 0);
    }
    mit_replies(now, faulty, k >= 25 && k < 30 ? 5 : 0, -1);   /* error 5 for 5 replies */
  }
  ck_assert((*CTL_FaultDetail(ctl, SAF_F_MOTOR)).latched);
  char text[200];
  CTL_DescribeFault(ctl, SAF_F_MOTOR, &(*CTL_FaultDetail(ctl, SAF_F_MOTOR)), text, sizeof text);
  ck_assert_msg(strstr(text, "joint 2.2 (leg 2 femur, can1) reports error 5, latched") != NULL,
                "%s", text);
  /* the operator's CLEAR_FAULT: one enter-motor-mode frame, then RUNNING */
  char line[256];
  while (CTL_PopEvent(ctl, line, sizeof line) >= 0) {}
  send_command(SAF_CMD_CLEAR_FAULT, "drive checked", now);
  standing(&m, seq++);
  feed(&m, now);
  CTL_Tick(ctl, now, NULL, &out);
  ck_assert_int_eq(frames_to(faulty, map.motors[faulty].motor.node_id, 0xFC), 1);
  /* the tick's faults are judged again after the reset: the latch gone,
   * and with it (the drive reports no error) the motor fault */
  ck_assert(!(CTL_DriveLatched(ctl) & 1u << faulty));
  ck_assert(!(CTL_Safety(ctl)->faults & 1u << SAF_F_MOTOR));
  int logged = 0;   /* and the log says who reset how many drives */
  while (CTL_PopEvent(ctl, line, sizeof line) >= 0)
    logged |= strstr(line, "clear_fault (drive checked): 1 latched drive fault(s) cleared, a fault reset "
                           "sent to 1 (joint 2.2)") != NULL;
  ck_assert_msg(logged, "no log line of the drive reset");
  int resets = 1, running_at = -1;
  for (int k = 0; k < 50 && running_at < 0; k++) {
    mit_replies(now, faulty, 0, -1);
    now += 1 / RATE;
    standing(&m, seq++);
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    resets += frames_to(faulty, map.motors[faulty].motor.node_id, 0xFC);
    if (CTL_State(ctl) == SAF_RUNNING)
      running_at = k;
  }
  ck_assert_int_ge(running_at, 0);
  ck_assert_int_eq(resets, 1);
  /* a drive in error again later latches again (a report within 1.5
   * periods of the reset may predate it, and is held, not latched) */
  for (int k = 0; k < 10; k++) {
    now += 1 / RATE;
    standing(&m, seq++);
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    mit_replies(now, faulty, 0, -1);
  }
  mit_replies(now, faulty, 7, -1);
  for (int k = 0; k < 40; k++) {
    now += 1 / RATE;
    standing(&m, seq++);
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    mit_replies(now, faulty, 0, -1);
  }
  ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
  ck_assert((*CTL_FaultDetail(ctl, SAF_F_MOTOR)).latched);
  ck_assert_double_eq((*CTL_FaultDetail(ctl, SAF_F_MOTOR)).value, 7);
  CTL_Finalise(ctl);
}
END_TEST

/* A reset that does not take: the drive keeps reporting its error. Until
 * the bring-up budget (0.3 s by default) has passed the fault is held but
 * not latched (its reports may predate the reset); after it, latched again,
 * and no second reset is sent without a second CLEAR_FAULT. */
START_TEST(reset_that_does_not_take_latches_again)
{
  start(0);
  double now = 1.0;
  int64_t seq = 1;
  body_msg m;
  send_command(SAF_CMD_ENABLE, "test", now);
  int resets = 0;
  for (int k = 0; k < 400; k++, now += 1 / RATE) {
    standing(&m, seq++);
    feed(&m, now);
    if (k == 100)
      send_command(SAF_CMD_CLEAR_FAULT, "try", now);
    CTL_Tick(ctl, now, NULL, &out);
    resets += frames_to(4, map.motors[4].motor.node_id, 0xFC);
    if (k > 40)
      ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
    if (k == 120)   /* 40 ms after the reset: held, not latched */
      ck_assert(!(CTL_DriveLatched(ctl) & 1u << 4));
    mit_replies(now, 4, k >= 20 ? 5 : 0, -1);
  }
  ck_assert(CTL_DriveLatched(ctl) & 1u << 4);
  ck_assert((*CTL_FaultDetail(ctl, SAF_F_MOTOR)).latched);
  ck_assert_int_eq(resets, 2);   /* the enable's FC, and the one reset */
  CTL_Finalise(ctl);
}
END_TEST

/* Feedback older than motor_timeout_ms is never used: the damping of a
 * motor that went silent holds q = 0, not its last reported angle. */
START_TEST(stale_feedback_is_not_used)
{
  start(0);
  double now = 1.0;
  body_msg m;
  send_command(SAF_CMD_ENABLE, "test", now);
  for (int k = 0; k < 40; k++, now += 1 / RATE) {
    standing(&m, k + 1);
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    mit_replies(now, -1, 0, k >= 20 ? 7 : -1);
  }
  ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
  ck_assert_int_eq((*CTL_FaultDetail(ctl, SAF_F_MOTOR)).code, FLT_MF_SILENT);
  ck_assert_double_eq(CTL_Sent(ctl, 7).q, 0.0);          /* silent since tick 20 */
  ck_assert(fabs(CTL_Sent(ctl, 6).q) > 0.1);             /* a live one: its measured angle */
  CTL_Finalise(ctl);
}
END_TEST

/* A drive whose fault reset goes out some ticks after the CLEAR_FAULT
 * (as a CiA 402 drive's waits until it is operational, or for bit 7 low
 * first): the log line waits for it, within the bring-up budget, and then
 * says it went out; it says "still waiting" only once that budget has
 * passed without it. A driver of MIT's frames whose reset is due
 * `slow_reset_ticks` encodes after it was asked. */
static motor_driver slow_reset_driver;
static int slow_reset_ticks, slow_reset_left = -1;
static int slow_fault_reset(const motor_config *cfg, motor_state *st, hf_can_frame *frames, int max)
{
  (void)cfg; (void)frames; (void)max;
  st->fault_reset_request = 1;
  slow_reset_left = slow_reset_ticks;
  return 0;
}
static int slow_encode(const motor_config *cfg, motor_state *st, const motor_setpoint *sp, hf_can_frame *frames,
                       int max, unsigned *clamped)
{
  if (st->fault_reset_request && slow_reset_left >= 0 && slow_reset_left-- == 0) {
    st->fault_reset_request = 0;
    st->fault_resets_sent++;
  }
  return MOT_DRIVER_MIT.encode(cfg, st, sp, frames, max, clamped);
}

static void reset_log_after(int ticks, const char *want)
{
  const int faulty = 4;
  slow_reset_driver = MOT_DRIVER_MIT;
  slow_reset_driver.fault_reset = slow_fault_reset;
  slow_reset_driver.encode = slow_encode;
  for (int mm = 0; mm < JM_MOTORS; mm++)   /* the bus's drives (one protocol a bus) */
    if (map.motors[mm].bus == map.motors[faulty].bus)
      map.motors[mm].driver = &slow_reset_driver;
  slow_reset_ticks = ticks;
  start(0);
  double now = 1.0;
  int64_t seq = 1;
  body_msg m;
  send_command(SAF_CMD_ENABLE, "test", now);
  for (int k = 0; k < 40; k++, now += 1 / RATE) {
    standing(&m, seq++);
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    mit_replies(now, faulty, k >= 25 && k < 30 ? 5 : 0, -1);
  }
  ck_assert(CTL_DriveLatched(ctl) & 1u << faulty);
  char line[512];
  while (CTL_PopEvent(ctl, line, sizeof line) >= 0) {}
  send_command(SAF_CMD_CLEAR_FAULT, "slow", now);
  int logged = 0, at = -1;
  for (int k = 0; k < 300; k++, now += 1 / RATE) {   /* 0.6 s: past the 0.3 s budget */
    standing(&m, seq++);
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    mit_replies(now, faulty, 0, -1);
    while (CTL_PopEvent(ctl, line, sizeof line) >= 0)
      if (strstr(line, "clear_fault (slow)")) {
        logged++;
        at = k;
        ck_assert_msg(strstr(line, want) != NULL, "tick %d: %s", k, line);
      }
  }
  ck_assert_int_eq(logged, 1);
  ck_assert_msg(ticks < 0 ? at >= (int)(0.3 * RATE) - 1 : at == ticks, "logged at tick %d", at);
  CTL_Finalise(ctl);
  for (int mm = 0; mm < JM_MOTORS; mm++)
    if (map.motors[mm].driver == &slow_reset_driver)
      map.motors[mm].driver = &MOT_DRIVER_MIT;
}

START_TEST(drive_reset_logged_once_it_went_out)
{
  reset_log_after(5, "a fault reset sent to 1 (joint 2.2)");
}
END_TEST

START_TEST(drive_reset_still_waiting_after_the_budget)
{
  reset_log_after(-1, "still waiting for 1 (joint 2.2");
}
END_TEST

/* A reply no joint of its bus uses is counted per bus and logged once per
 * burst: an unknown motor id, and a motor on the wrong bus. */
START_TEST(unknown_frames_counted_and_logged)
{
  start(0);
  body_msg m;
  standing(&m, 1);
  feed(&m, 1.0);
  CTL_Tick(ctl, 1.0, NULL, &out);
  char line[512];
  while (CTL_PopEvent(ctl, line, sizeof line) >= 0) {
  }
  hf_can_frame r = {0, 6, {99, 0x80, 0, 0x80, 0x08, 0}};
  ck_assert_int_eq(CTL_Feedback(ctl, 0, &r, 1.001), -1);
  r.data[0] = (uint8_t)map.motors[4].motor.node_id;   /* leg 2 femur's id, on can0 */
  ck_assert(map.motors[4].bus != 0);
  int claimed_on_bus0 = 0;
  for (int mm = 0; mm < JM_MOTORS; mm++)
    claimed_on_bus0 |= map.motors[mm].bus == 0 && map.motors[mm].motor.node_id == r.data[0];
  if (!claimed_on_bus0)
    ck_assert_int_eq(CTL_Feedback(ctl, 0, &r, 1.001), -1);
  ck_assert_int_eq(CTL_Counters(ctl)->unknown_frames[0], claimed_on_bus0 ? 1 : 2);
  ck_assert_int_eq(CTL_Counters(ctl)->unknown_frames[1], 0);
  int logged = 0;
  for (int k = 0; k < 300; k++) {   /* 0.6 s: one line for the burst */
    CTL_Feedback(ctl, 0, &r, 1.002 + k / RATE);
    CTL_Tick(ctl, 1.002 + k / RATE, NULL, &out);
    while (CTL_PopEvent(ctl, line, sizeof line) >= 0)
      if (strstr(line, "can0:") && strstr(line, "no joint on this bus uses")) {
        logged++;
        ck_assert_msg(strstr(line, "first id 0x000, first data byte 99") != NULL, "%s", line);
      }
  }
  ck_assert_int_eq(logged, 1);
  /* on another bus: that bus named (every bus's counter and line its own) */
  r.data[0] = 99;
  ck_assert_int_eq(CTL_Feedback(ctl, 1, &r, 1.7), -1);
  CTL_Tick(ctl, 1.7, NULL, &out);
  char want[64];
  snprintf(want, sizeof want, "%s: 1 frame(s) that no joint on this bus uses", map.buses[1].name);
  int named = 0;
  while (CTL_PopEvent(ctl, line, sizeof line) >= 0)
    named += strstr(line, want) != NULL;
  ck_assert_msg(named == 1, "no line '%s'", want);
  ctl_status_msg st;
  char text[4096];
  CTL_FillStatus(ctl, 2.0, &st, text, sizeof text);
  CTL_Finalise(ctl);
}
END_TEST

/* A joint's frame its driver cannot decode (an MIT reply of 7 bytes) is
 * that joint's (CTL_Feedback says which), not its process data (the
 * drive stays unheard), counted per bus and logged once per burst naming
 * the joint, its id and its length. */
START_TEST(malformed_frames_counted_and_named)
{
  start(0);
  body_msg m;
  standing(&m, 1);
  feed(&m, 1.0);
  CTL_Tick(ctl, 1.0, NULL, &out);
  char line[512];
  while (CTL_PopEvent(ctl, line, sizeof line) >= 0) {
  }
  const int mm = 4, bus = map.motors[mm].bus;
  hf_can_frame r = {map.motors[mm].motor.master_id, 7, {(uint8_t)map.motors[mm].motor.node_id, 0x80, 0, 0x80, 8, 0, 0}};
  ck_assert_int_eq(CTL_Feedback(ctl, bus, &r, 1.001), mm);
  ck_assert_int_eq(CTL_Counters(ctl)->malformed_frames[bus], 1);
  ck_assert_int_eq(CTL_Counters(ctl)->unknown_frames[bus], 0);
  int logged = 0;
  for (int k = 0; k < 300; k++) {   /* 0.6 s: one line for the burst */
    CTL_Feedback(ctl, bus, &r, 1.002 + k / RATE);
    CTL_Tick(ctl, 1.002 + k / RATE, NULL, &out);
    while (CTL_PopEvent(ctl, line, sizeof line) >= 0)
      if (strstr(line, "do not decode")) {
        logged++;
        char want[160];
        snprintf(want, sizeof want, "%s: 2 frame(s) from joint 2.2's drive (mit) that do not decode (first id 0x%03X, 7 byte(s)",
                 map.buses[bus].name, map.motors[mm].motor.master_id);
        ck_assert_msg(strstr(line, want) != NULL, "%s", line);
      }
  }
  ck_assert_int_eq(logged, 1);
  ck_assert_int_eq(CTL_Counters(ctl)->malformed_frames[bus], 301);
  CTL_Finalise(ctl);
}
END_TEST

/* CiA 402 drives, through the tick (config paper-hexapod-cia402.yaml). */
static void cia_tpdo(int mm, uint16_t sw, double now)
{
  hf_can_frame t = {0x180 + map.motors[mm].motor.node_id, 6, {0}};
  t.data[0] = (uint8_t)(sw & 0xFF);
  t.data[1] = (uint8_t)(sw >> 8);
  ck_assert_int_eq(CTL_Feedback(ctl, map.motors[mm].bus, &t, now), mm);
}

static void cia_heartbeat(int mm, uint8_t state, double now)
{
  hf_can_frame h = {0x700 + map.motors[mm].motor.node_id, 1, {state}};
  ck_assert_int_eq(CTL_Feedback(ctl, map.motors[mm].bus, &h, now), mm);
}

/* The last controlword sent to CiA 402 motor mm this tick, or -1. */
static int cia_controlword(int mm)
{
  const int bus = map.motors[mm].bus;
  int cw = -1;
  for (int k = 0; k < out.nframes[bus]; k++)
    if (out.frames[bus][k].id == 0x200 + map.motors[mm].motor.node_id)
      cw = out.frames[bus][k].data[0] | out.frames[bus][k].data[1] << 8;
  return cw;
}

/* Frames with id `id` whose first byte is `d0` and second is motor m's
 * node id (NMT commands) in this tick's output. */
static int frames_to_data(int m, uint32_t id, int d0)
{
  const int bus = map.motors[m].bus;
  int n = 0;
  for (int k = 0; k < out.nframes[bus]; k++)
    n += out.frames[bus][k].id == id && out.frames[bus][k].data[0] == d0 &&
         out.frames[bus][k].data[1] == map.motors[m].motor.node_id;
  return n;
}

/* A tick with CiA 402 drives that confirm every SDO write of this tick
 * (motor `refuse` gets abort code 0x06040041 instead; -1: none). */
static int cia_refuse = -1;
static void cia_tick(double now)
{
  CTL_Tick(ctl, now, NULL, &out);
  for (int mm = 0; mm < JM_MOTORS; mm++) {
    const int bus = map.motors[mm].bus;
    const uint32_t node = map.motors[mm].motor.node_id;
    for (int k = 0; k < out.nframes[bus]; k++) {
      const hf_can_frame *f = &out.frames[bus][k];
      if (f->id != 0x600 + node)
        continue;
      hf_can_frame a = {0x580 + node, 8, {0x60, f->data[1], f->data[2], f->data[3], 0, 0, 0, 0}};
      if (mm == cia_refuse) {
        a.data[0] = 0x80;
        a.data[4] = 0x41;
        a.data[5] = 0x00;
        a.data[6] = 0x04;
        a.data[7] = 0x06;
      }
      ck_assert_int_eq(CTL_Feedback(ctl, bus, &a, now), mm);
    }
  }
}

/* The CiA 402 joint map, auto_recover, and ENABLE at `now`. */
static void cia_start(double now)
{
  char err[256];
  ck_assert_msg(RCFG_LoadJointMap(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-cia402.yaml", &map,
                                  err, sizeof err) == 0, "%s", err);
  set.auto_recover = 1;
  start(0);
  send_command(SAF_CMD_ENABLE, "test", now);
}

/* A standing body state, then a tick whose SDO writes are confirmed. */
static void cia_stand(body_msg *m, int64_t *seq, double now)
{
  standing(m, (*seq)++);
  feed(m, now);
  cia_tick(now);
}

/* A CiA 402 bring-up step that fails is a motor fault naming the step and
 * the abort code; it holds SAFE (auto_recover does not cover it) until a
 * signed CLEAR_FAULT, which brings the drive up again. */
START_TEST(cia402_bringup_failure_is_a_fault)
{
  double now = 1.0;
  int64_t seq = 1;
  body_msg m;
  cia_start(now);
  cia_refuse = 3;
  for (int k = 0; k < 80; k++, now += 1 / RATE) {
    cia_stand(&m, &seq, now);
    for (int mm = 0; mm < JM_MOTORS; mm++) {
      if (k % 25 == 0)
        cia_heartbeat(mm, 0x05, now);
      cia_tpdo(mm, 0x0027, now);
    }
  }
  ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
  ck_assert_int_eq((*CTL_FaultDetail(ctl, SAF_F_MOTOR)).code, FLT_MF_BRINGUP);
  char text[300];
  CTL_DescribeFault(ctl, SAF_F_MOTOR, &(*CTL_FaultDetail(ctl, SAF_F_MOTOR)), text, sizeof text);
  ck_assert_msg(strstr(text, "joint 2.1 (leg 2 hip yaw, can1) bring-up: SDO write 0x6060:00 (modes "
                             "of operation: cyclic synchronous torque) refused, abort code "
                             "0x06040041") != NULL, "%s", text);
  /* the drive is fixed; CLEAR_FAULT brings it up again */
  cia_refuse = -1;
  send_command(SAF_CMD_CLEAR_FAULT, "drive reconfigured", now);
  int preop = 0;
  for (int k = 0; k < 60; k++, now += 1 / RATE) {
    cia_stand(&m, &seq, now);
    preop += frames_to_data(3, 0x000, 0x80);
    for (int mm = 0; mm < JM_MOTORS; mm++) {
      if (k % 25 == 0)
        cia_heartbeat(mm, 0x05, now);
      cia_tpdo(mm, 0x0027, now);
    }
  }
  ck_assert_int_eq(preop, 1);
  ck_assert_int_eq(CTL_MotorState(ctl, 3)->bringup, MOT_BU_READY);
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  CTL_Finalise(ctl);
}
END_TEST

/* A CiA 402 drive in fault when it is brought up: the enabling step fails
 * (the fault latched too); one CLEAR_FAULT brings it up again and sends
 * exactly one reset edge once it is operational. And every disable on a
 * CiA 402 bus is followed by a SYNC (its RPDOs act at SYNC). */
START_TEST(cia402_fault_at_bringup_and_disable_sync)
{
  double now = 1.0;
  int64_t seq = 1;
  body_msg m;
  cia_start(now);
  int faulted = 1, edges = 0;
  for (int k = 0; k < 400; k++, now += 1 / RATE) {
    cia_stand(&m, &seq, now);
    const int cw = cia_controlword(4);
    if (cw >= 0 && (cw & 0x80)) {
      edges++;
      faulted = 0;   /* the drive takes the reset */
    }
    if (k == 250) {
      ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
      ck_assert_int_eq(edges, 0);   /* no reset without an operator */
      send_command(SAF_CMD_CLEAR_FAULT, "checked", now);
    }
    for (int mm = 0; mm < JM_MOTORS; mm++) {
      if (k % 25 == 0)
        cia_heartbeat(mm, 0x05, now);
      cia_tpdo(mm, mm == 4 && faulted ? 0x0008 : 0x0027, now);
    }
  }
  char text[300];
  CTL_DescribeFault(ctl, SAF_F_MOTOR, &(*CTL_FaultDetail(ctl, SAF_F_MOTOR)), text, sizeof text);
  ck_assert_msg(edges == 1, "%d edges; %s", edges, text);
  ck_assert_msg(CTL_MotorState(ctl, 4)->bringup == MOT_BU_READY, "bring-up %d; %s", CTL_MotorState(ctl, 4)->bringup, text);
  ck_assert_msg(CTL_State(ctl) == SAF_RUNNING, "state %d; %s; latched %x", CTL_State(ctl), text,
                CTL_DriveLatched(ctl));
  /* DISABLE: shutdown RPDOs, then a SYNC, on every bus */
  send_command(SAF_CMD_DISABLE, "test", now);
  standing(&m, seq++);
  feed(&m, now);
  cia_tick(now);
  ck_assert_int_eq(CTL_State(ctl), SAF_IDLE);
  for (int b = 0; b < map.nbus; b++) {
    ck_assert_int_gt(out.nframes[b], 1);
    ck_assert_uint_eq(out.frames[b][out.nframes[b] - 1].id, 0x080);
    ck_assert_uint_eq(out.frames[b][out.nframes[b] - 2].id & 0x780, 0x200);
  }
  CTL_Finalise(ctl);
}
END_TEST

/* A torque-only drive's swing torque (the position loop closed here) is
 * clamped to tau_max with the sign of what it asked for: lifted swing feet,
 * the drives reporting position 0, far from the targets. */
START_TEST(cia402_swing_torque_clamped_with_its_sign)
{
  double now = 1.0;
  int64_t seq = 1;
  body_msg m;
  cia_start(now);
  int judged = 0, positive = 0;
  for (int k = 0; k < 60; k++, now += 1 / RATE) {
    standing(&m, seq++);
    for (int j = 3; j < 6; j++) {
      m.mode[j] = BODY_SWING;
      m.feet[j][2] = 0.15;
    }
    feed(&m, now);
    cia_tick(now);
    for (int mm = 0; mm < JM_MOTORS; mm++) {
      if (k % 50 == 0)
        cia_heartbeat(mm, 0x05, now);
      cia_tpdo(mm, 0x0027, now);
    }
    if (k < 20 || CTL_State(ctl) != SAF_RUNNING)
      continue;
    for (int mm = 9; mm < JM_MOTORS; mm++) {
      if (!(CTL_Clamped(ctl, mm) & MOT_CLAMP_TAU))
        continue;
      const jm_motor *jm = &map.motors[mm];
      const motor_setpoint sp = CTL_Sent(ctl, mm);
      const double reported = (0.0 - jm->zero_offset) / (jm->direction * jm->gear_ratio);
      ck_assert_double_eq_tol(fabs(sp.tau), robot.leg[mm / 3].tau_max[mm % 3], 1e-9);
      ck_assert_msg((sp.tau > 0) == (sp.q > reported), "motor %d: target %.3f rad, reported %.3f rad, "
                    "torque %.2f N m", mm, sp.q, reported, sp.tau);
      positive += sp.tau > 0;
      judged++;
    }
  }
  ck_assert_msg(judged > 10, "%d clamped swing torques judged", judged);
  ck_assert_msg(positive > 0 && positive < judged, "both signs clamped: %d of %d positive", positive, judged);
  CTL_Finalise(ctl);
}
END_TEST

/* A torque-only drive's swing loop is closed here, on its reports: tau =
 * Kp (q - q_fb) + Kd (qd - qd_fb) + feed-forward. Reported at its target
 * with a velocity of +v, then -v (the same state): the torques differ by
 * -2 Kd v, the Kd term opposing the reported motion. */
START_TEST(cia402_swing_loop_damps_the_reported_velocity)
{
  double now = 1.0;
  int64_t seq = 1;
  body_msg m;
  cia_start(now);
  const double v = 0.2;   /* rad/s, joint side */
  double tau_plus[JM_MOTORS];
  int judged = 0;
  for (int k = 0; k < 80; k++, now += 1 / RATE) {
    standing(&m, seq++);
    for (int j = 3; j < 6; j++) {
      m.mode[j] = BODY_SWING;
      m.feet[j][2] += 0.01;   /* lifted a little: a small position error */
    }
    feed(&m, now);
    cia_tick(now);
    const int phase = k < 40 ? 0 : (k % 2 ? 1 : 2);   /* bring-up, then +v, -v in turn */
    for (int mm = 0; mm < JM_MOTORS; mm++) {
      if (k % 50 == 0)
        cia_heartbeat(mm, 0x05, now);
      const jm_motor *jm = &map.motors[mm];
      const motor_setpoint sp = CTL_Sent(ctl, mm);
      const double dg = jm->direction * jm->gear_ratio, cpr = jm->motor.counts_per_rad;
      const double vel = mm < 9 || phase == 0 ? 0.0 : phase == 1 ? v : -v;
      hf_can_frame t1, t2;
      CIA_PackTpdo1(jm->motor.node_id, 0x0027, (int32_t)lround((sp.q * dg + jm->zero_offset) * cpr), &t1);
      CIA_PackTpdo2(jm->motor.node_id, (int32_t)lround(vel * dg * cpr), 0, &t2);
      ck_assert_int_eq(CTL_Feedback(ctl, jm->bus, &t1, now), mm);
      ck_assert_int_eq(CTL_Feedback(ctl, jm->bus, &t2, now), mm);
    }
    if (k < 39 || CTL_State(ctl) != SAF_RUNNING)
      continue;
    /* this tick's torques answer the reports of the tick before */
    for (int mm = 9; mm < JM_MOTORS; mm++) {
      const motor_setpoint sp = CTL_Sent(ctl, mm);
      ck_assert_msg(!(CTL_Clamped(ctl, mm) & MOT_CLAMP_TAU), "motor %d clamped (%.2f N m)", mm, sp.tau);
      ck_assert_double_gt(sp.kd, 0.0);
      if (k % 2 == 0) {        /* answering +v */
        tau_plus[mm] = sp.tau;
      } else if (k > 42) {     /* answering -v, after a +v (k = 40 answered the bring-up) */
        const double qd_q = 1.0 / (fabs(map.motors[mm].gear_ratio) * map.motors[mm].motor.counts_per_rad);
        ck_assert_msg(fabs((tau_plus[mm] - sp.tau) - (-2.0 * sp.kd * v)) <= 2 * sp.kd * qd_q + 1e-9,
                      "motor %d: %.4f N m at +v, %.4f N m at -v, Kd %.2f", mm, tau_plus[mm], sp.tau, sp.kd);
        judged++;
      }
    }
  }
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  ck_assert_int_ge(judged, 9 * 15);
  CTL_Finalise(ctl);
}
END_TEST

START_TEST(cia402_liveness_and_fault_latch)
{
  double now = 1.0;
  int64_t seq = 1;
  body_msg m;
  cia_start(now);
  /* 1. TPDOs stop on motor 5 while its heartbeat goes on: silent, SAFE */
  for (int k = 0; k < 60; k++, now += 1 / RATE) {
    cia_stand(&m, &seq, now);
    for (int mm = 0; mm < JM_MOTORS; mm++) {
      if (k % 50 == 0)
        cia_heartbeat(mm, 0x05, now);
      if (!(mm == 5 && k >= 30))
        cia_tpdo(mm, 0x0027, now);
    }
    if (k == 25)
      ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  }
  ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
  ck_assert_int_eq((*CTL_FaultDetail(ctl, SAF_F_MOTOR)).motor, 6);
  ck_assert_int_eq((*CTL_FaultDetail(ctl, SAF_F_MOTOR)).code, FLT_MF_SILENT);
  /* 2. it answers again; then motor 2 drops to fault: latched, no reset */
  for (int k = 0; k < 100; k++, now += 1 / RATE) {
    cia_stand(&m, &seq, now);
    if (k > 40)
      ck_assert_int_eq(cia_controlword(2) & 0x80, 0);
    for (int mm = 0; mm < JM_MOTORS; mm++) {
      if (k % 50 == 0)
        cia_heartbeat(mm, 0x05, now);
      cia_tpdo(mm, mm == 2 && k >= 40 ? 0x0008 : 0x0027, now);
    }
    if (k == 30)
      ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);   /* silence is not latched */
  }
  ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
  ck_assert_int_eq((*CTL_FaultDetail(ctl, SAF_F_MOTOR)).code, FLT_MF_STATE_FAULT);
  ck_assert((*CTL_FaultDetail(ctl, SAF_F_MOTOR)).latched);
  /* 3. CLEAR_FAULT: exactly one controlword with bit 7 */
  send_command(SAF_CMD_CLEAR_FAULT, "checked", now);
  int resets = 0;
  for (int k = 0; k < 40; k++, now += 1 / RATE) {
    cia_stand(&m, &seq, now);
    const int cw = cia_controlword(2);
    resets += cw >= 0 && (cw & 0x80);
    for (int mm = 0; mm < JM_MOTORS; mm++)
      cia_tpdo(mm, mm == 2 && resets == 0 ? 0x0008 : 0x0027, now);
    if (k % 25 == 0)
      for (int mm = 0; mm < JM_MOTORS; mm++)
        cia_heartbeat(mm, 0x05, now);
  }
  ck_assert_int_eq(resets, 1);
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  /* 4. heartbeats stop while the TPDOs go on: heartbeat fault */
  for (int k = 0; k < 250; k++, now += 1 / RATE) {
    cia_stand(&m, &seq, now);
    for (int mm = 0; mm < JM_MOTORS; mm++) {
      cia_tpdo(mm, 0x0027, now);
      if (k % 25 == 0 && mm != 9)
        cia_heartbeat(mm, 0x05, now);
    }
  }
  ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
  ck_assert_int_eq((*CTL_FaultDetail(ctl, SAF_F_MOTOR)).motor, 10);
  ck_assert_int_eq((*CTL_FaultDetail(ctl, SAF_F_MOTOR)).code, FLT_MF_HEARTBEAT);
  /* 5. motor 11 reboots (a pre-operational heartbeat once ready): a fault,
   * and it is brought up again (NMT pre-operational, the SDO writes), once */
  int preop = 0, sdo = 0, rebooted = 0;
  for (int k = 0; k < 80; k++, now += 1 / RATE) {
    cia_stand(&m, &seq, now);
    preop += frames_to_data(11, 0x000, 0x80);
    sdo += frames_to(11, 0x600 + map.motors[11].motor.node_id, -1);
    rebooted |= (*CTL_FaultDetail(ctl, SAF_F_MOTOR)).code == FLT_MF_REBOOTED &&
                (CTL_Safety(ctl)->faults & 1u << SAF_F_MOTOR);
    if (rebooted && CTL_MotorState(ctl, 11)->bringup != MOT_BU_READY)   /* held all the bring-up */
      ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
    for (int mm = 0; mm < JM_MOTORS; mm++) {
      cia_tpdo(mm, 0x0027, now);
      if (k % 10 == 0)
        cia_heartbeat(mm, mm == 11 && k == 10 ? 0x7F : 0x05, now);
    }
  }
  ck_assert(rebooted);
  ck_assert_int_eq(preop, 1);
  ck_assert_int_eq(sdo, 23);
  ck_assert_int_eq(CTL_MotorState(ctl, 11)->bringup, MOT_BU_READY);
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);   /* auto_recover, once brought up */
  CTL_Finalise(ctl);
}
END_TEST

/* A latched drive stays off (issue 28): two CiA 402 drives fault at once
 * (joints 4.2 and 5.3); 4.2's fault bit then clears by itself (switch on
 * disabled). Until the signed CLEAR_FAULT both get disable voltage, never
 * a step of the enable sequence (the daemon once re-armed 4.2 to operation
 * enabled seconds before any clear); both are named in the status and the
 * log, each latched; the CLEAR_FAULT's log line counts the one reset edge
 * that went out (5.3's) and the one not needed (4.2's). */
START_TEST(cia402_latched_drives_held_off_and_named)
{
  double now = 1.0;
  int64_t seq = 1;
  body_msg m;
  cia_start(now);
  const int a = 10, b = 14;   /* joints 4.2 and 5.3 */
  for (int k = 0; k < 60; k++, now += 1 / RATE) {
    cia_stand(&m, &seq, now);
    for (int mm = 0; mm < JM_MOTORS; mm++) {
      if (k % 50 == 0)
        cia_heartbeat(mm, 0x05, now);
      cia_tpdo(mm, 0x0027, now);
    }
  }
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  char line[512];
  while (CTL_PopEvent(ctl, line, sizeof line) >= 0) {}
  int named_a = 0, named_b = 0, rearmed = 0;
  for (int k = 0; k < 400; k++, now += 1 / RATE) {
    cia_stand(&m, &seq, now);
    if (k > 2) {
      const int cwa = cia_controlword(a), cwb = cia_controlword(b);
      rearmed += cwa != 0x0000 || cwb != 0x0000;
    }
    for (int mm = 0; mm < JM_MOTORS; mm++) {
      if (k % 50 == 0)
        cia_heartbeat(mm, 0x05, now);
      const uint16_t sw = mm == b ? 0x0218 : mm == a ? (k < 20 ? 0x0218 : 0x0250) : 0x0027;
      cia_tpdo(mm, sw, now);
    }
    while (CTL_PopEvent(ctl, line, sizeof line) >= 0) {
      named_a += strstr(line, "drive fault latched: joint 4.2 (leg 4 femur, can3) in CiA 402 fault "
                              "(statusword 0x0218), latched until a signed clear_fault") != NULL;
      named_b += strstr(line, "drive fault latched: joint 5.3 (leg 5 knee, can4) in CiA 402 fault") != NULL;
    }
  }
  ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
  ck_assert_msg(rearmed == 0, "a latched drive got %d controlword(s) other than disable voltage", rearmed);
  ck_assert_int_eq(named_a, 1);
  ck_assert_int_eq(named_b, 1);
  ctl_status_msg st;
  char text[4096];
  memset(&st, 0, sizeof st);
  CTL_FillStatus(ctl, now, &st, text, sizeof text);
  int status_a = 0, status_b = 0;
  for (int i = 0; i < st.nfaults; i++) {
    status_a += strstr(st.faults[i], "joint 4.2") && strstr(st.faults[i], "latched until a signed clear_fault");
    status_b += strstr(st.faults[i], "joint 5.3") && strstr(st.faults[i], "latched until a signed clear_fault");
  }
  ck_assert_msg(status_a == 1 && status_b == 1, "faults[] names 4.2 %d and 5.3 %d time(s)", status_a, status_b);
  /* the signed CLEAR_FAULT: 5.3 gets its edge, 4.2 needs none and goes
   * through the enable sequence only now */
  send_command(SAF_CMD_CLEAR_FAULT, "checked", now);
  int edges_b = 0, edges_a = 0, logged = 0, a_enabling = 0;
  for (int k = 0; k < 60; k++, now += 1 / RATE) {
    cia_stand(&m, &seq, now);
    const int cwa = cia_controlword(a), cwb = cia_controlword(b);
    edges_a += cwa >= 0 && (cwa & 0x80);
    edges_b += cwb >= 0 && (cwb & 0x80);
    a_enabling |= cwa == 0x0006;
    for (int mm = 0; mm < JM_MOTORS; mm++)
      cia_tpdo(mm, mm == b && edges_b == 0 ? 0x0218 : mm == a ? 0x0250 : 0x0027, now);
    while (CTL_PopEvent(ctl, line, sizeof line) >= 0)
      logged += strstr(line, "clear_fault (checked): 2 latched drive fault(s) cleared, a fault reset sent "
                             "to 1 (joint 5.3), not needed by 1 (joint 4.2") != NULL;
  }
  ck_assert_int_eq(edges_b, 1);
  ck_assert_int_eq(edges_a, 0);
  ck_assert(a_enabling);
  ck_assert_int_eq(logged, 1);
  CTL_Finalise(ctl);
}
END_TEST

/* What an MIT drive applies to a stance leg is tau + Kd (0 - qd): the
 * solve keeps it within tau_max from the measured velocity (issue 11),
 * with no clamp after the solve. Motors report velocity `qd` (joint side,
 * gear 1 here). */
static void mit_replies_velocities(double now, const double qd[JM_MOTORS])
{
  for (int mm = 0; mm < JM_MOTORS; mm++) {
    const jm_motor *jm = &map.motors[mm];
    const motor_feedback fb = {.q = 0.0, .qd = qd[mm] * jm->direction, .tau = 0.0};
    mitf_reply raw;
    MITF_ReplyFromFeedback(&jm->motor.mit, (uint8_t)jm->motor.node_id, &fb, &raw);
    hf_can_frame r;
    MITF_PackReply(jm->motor.master_id, &raw, &r);
    ck_assert_int_eq(CTL_Feedback(ctl, map.motors[mm].bus, &r, now), mm);
  }
}

static void mit_replies_velocity(double now, double qd)
{
  double all[JM_MOTORS];
  for (int mm = 0; mm < JM_MOTORS; mm++)
    all[mm] = qd;
  mit_replies_velocities(now, all);
}

START_TEST(applied_torque_within_limits)
{
  set.stance_kd = 0.5;
  /* and the feedforward: the links' weight, the joints' friction */
  robot.femur_mass = robot.tibia_mass = 0.5;
  robot.joint_friction = 0.4;
  start(0);
  double now = 1.0;
  body_msg m;
  send_command(SAF_CMD_ENABLE, "test", now);
  /* rad/s: Kd |qd| = 7 N m on every joint, reported against the sign of
   * each joint's last torque, where the drive's Kd term adds to it */
  double qd[JM_MOTORS];
  for (int mm = 0; mm < JM_MOTORS; mm++)
    qd[mm] = 14.0;
  int judged = 0;
  for (int k = 0; k < 30; k++, now += 1 / RATE) {
    standing(&m, k + 1);
    for (int j = 3; j < 6; j++)
      m.mode[j] = BODY_SWING;   /* a tripod: femurs near 17 N m */
    for (int j = 0; j < 3; j++) {   /* the body moves over the stance feet: targets, friction */
      m.foot_velocity[j][0] = -0.3;
      m.foot_velocity[j][2] = 0.2;
    }
    m.load[2] = -150.0;
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    for (int mm = 0; mm < 9; mm++)
      qd[mm] = CTL_Sent(ctl, mm).tau > 0 ? -14.0 : 14.0;
    mit_replies_velocities(now, qd);
    if (k < 2 || CTL_State(ctl) != SAF_RUNNING || CTL_Result(ctl)->status != FD_OK)
      continue;
    for (int mm = 0; mm < 9; mm++) {   /* the stance legs */
      motor_setpoint sp;
      ck_assert_int_eq(mit_setpoint_of(mm, &sp), 1);
      /* what the drive applies: the feed-forward and its Kd against the
       * velocity the motor reports (joint side: qd), one step of the
       * 12-bit velocity and torque fields allowed */
      const double applied = fabs(sp.tau + sp.kd * (sp.qd - qd[mm]));
      ck_assert_msg(applied <= robot.leg[mm / 3].tau_max[mm % 3] + 36.0 / 4095 + sp.kd * 100.0 / 4095,
                    "motor %d: the drive applies %.2f N m, over tau_max", mm, applied);
      ck_assert_int_eq(CTL_Clamped(ctl, mm) & MOT_CLAMP_TAU, 0);
    }
    judged++;
  }
  /* either every tick was judged, or the load is infeasible under the
   * reduced bounds (then SAFE, never an over-limit torque) */
  ck_assert(judged > 20 || CTL_State(ctl) == SAF_SAFE);
  printf("applied torque: %d ticks judged, state %s\n", judged, SAF_StateName(CTL_State(ctl)));
  CTL_Finalise(ctl);
}
END_TEST

/* Motor m's velocity qd (joint side) as the daemon decodes it from an MIT
 * reply's 12 bits. */
static double heard_velocity(int m, double qd)
{
  const jm_motor *jm = &map.motors[m];
  const mit_ranges *rg = &jm->motor.mit;
  return jm->direction *
         MITF_UintToFloat(MITF_FloatToUint(qd * jm->direction, rg->v_min, rg->v_max, 12), rg->v_min, rg->v_max, 12);
}

/* A stance foot's velocity target stays within the margin the solve kept
 * for the drive's Kd term: stance_kd |qd - q'| <= stance_kd |q'|, q' the
 * joint's reported velocity: a target asked beyond it is cut to its edge,
 * one inside it is sent as asked; before a drive has answered, 0 (nothing
 * bounds its Kd term); held over an infeasible tick, cut again against
 * that tick's q'. */
START_TEST(stance_velocity_target_within_margin)
{
  set.stance_kd = 0.5;
  set.infeasible_cycles = 50;
  start(0);
  double now = 1.0;
  body_msg m;
  send_command(SAF_CMD_ENABLE, "test", now);
  const double qd = 0.5;   /* rad/s, every joint */
  const double fast[3] = {-20.0, 0.0, 10.0}, slow[3] = {0.05, 0.02, -0.03};
  int judged = 0, cut = 0, kept = 0, unheard = 0;
  for (int k = 0; k < 12; k++, now += 1 / RATE) {
    standing(&m, k + 1);
    for (int j = 0; j < HF_LEGS; j++)   /* the body asked to race over some feet, to creep over others */
      memcpy(m.foot_velocity[j], j % 2 ? slow : fast, sizeof fast);
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    if (k == 0 && CTL_State(ctl) == SAF_RUNNING && CTL_Result(ctl)->status == FD_OK)
      for (int mm = 0; mm < JM_MOTORS; mm++, unheard++)
        ck_assert_msg(CTL_Sent(ctl, mm).qd == 0.0, "motor %d: %.3f rad/s before its drive answered", mm,
                      CTL_Sent(ctl, mm).qd);
    mit_replies_velocity(now, qd);
    if (k < 2 || CTL_State(ctl) != SAF_RUNNING || CTL_Result(ctl)->status != FD_OK)
      continue;
    for (int leg = 0; leg < HF_LEGS; leg++) {
      double asked[3];
      KIN_JointVelocity(&robot, leg, CTL_Result(ctl)->joints[leg], m.foot_velocity[leg], asked);
      for (int i = 0; i < 3; i++) {
        const int mm = 3 * leg + i;
        const double heard = heard_velocity(mm, qd);
        const double target = CTL_Sent(ctl, mm).qd;
        const double want = fmax(heard - fabs(heard), fmin(heard + fabs(heard), asked[i]));
        ck_assert_msg(fabs(target - want) < 1e-12, "motor %d: target %.4f rad/s, the band about q' %.4f says "
                      "%.4f (asked %.4f)", mm, target, heard, want, asked[i]);
        cut += target != asked[i];
        kept += target == asked[i] && asked[i] != 0.0;
      }
    }
    judged++;
  }
  ck_assert_int_gt(judged, 5);
  ck_assert_int_eq(unheard, JM_MOTORS);
  ck_assert_int_gt(cut, 0);
  ck_assert_int_gt(kept, 0);
  /* an infeasible tick holds the last setpoints: their targets cut again
   * against this tick's q', by the room their solve kept (|q'| then, 0.5):
   * q' risen to 2 rad/s, the drive's Kd term stays within that margin */
  standing(&m, 100);
  for (int j = 0; j < HF_LEGS; j++)
    memcpy(m.foot_velocity[j], slow, sizeof slow);
  m.load[2] = -1e5;   /* no distribution carries it */
  feed(&m, now);
  CTL_Tick(ctl, now, NULL, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  ck_assert_int_ne(CTL_Result(ctl)->status, FD_OK);
  mit_replies_velocity(now, 2.0);
  now += 1 / RATE;
  feed(&m, now);
  CTL_Tick(ctl, now, NULL, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  int moved = 0;
  for (int mm = 0; mm < JM_MOTORS; mm++) {
    const double target = CTL_Sent(ctl, mm).qd, now_qd = heard_velocity(mm, 2.0), room = heard_velocity(mm, qd);
    ck_assert_msg(fabs(target - now_qd) <= fabs(room) + 1e-12, "motor %d: held target %.4f against q' %.4f, "
                  "beyond the room %.4f its solve kept", mm, target, now_qd, fabs(room));
    moved += target > 1.0;   /* toward q' 2: none of the targets before was above 1 */
  }
  ck_assert_int_eq(moved, JM_MOTORS);
  CTL_Finalise(ctl);
}
END_TEST

/* Every joint's feed-forward (KIN_JointFeedforward, scaled by the torque
 * scale): a swing leg's torque is it, a loaded leg's the distribution's
 * plus it; a configuration whose feed-forward can reach tau_max is
 * refused. */
START_TEST(joint_feedforward_on_every_leg)
{
  robot.femur_mass = 0.3;
  robot.tibia_mass = 0.4;
  robot.joint_friction = 0.25;
  start(1);
  body_msg m;
  const double v[3] = {0.1, -0.05, 0.2};
  for (int pass = 0; pass < 2; pass++) {
    const double scale = pass ? 0.5 : 1.0, now = 1.0 + pass;
    ck_assert_int_eq(CTL_SetTorqueScale(ctl, scale), 0);
    send_command(SAF_CMD_ENABLE, "test", now);
    standing(&m, 1 + pass);
    m.load[2] = -60.0 * scale;
    for (int j = 3; j < HF_LEGS; j++) {
      m.mode[j] = BODY_SWING;
      m.feet[j][2] = 0.05;
    }
    for (int j = 0; j < HF_LEGS; j++)
      memcpy(m.foot_velocity[j], v, sizeof v);
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
    ck_assert_int_eq(CTL_Result(ctl)->status, FD_OK);
    for (int leg = 0; leg < HF_LEGS; leg++) {
      double qd[3], ff[3];
      for (int i = 0; i < 3; i++)
        qd[i] = CTL_Sent(ctl, 3 * leg + i).qd;
      KIN_JointFeedforward(&robot, CTL_Result(ctl)->joints[leg], qd, ff);
      for (int i = 0; i < 3; i++) {
        const double base = leg < 3 ? CTL_Result(ctl)->torques[leg][i] : 0.0;
        ck_assert_msg(fabs(CTL_Sent(ctl, 3 * leg + i).tau - (base + scale * ff[i])) < 1e-12,
                      "leg %d joint %d: %.5f N m, want %.5f + %.5f", leg + 1, i + 1,
                      CTL_Sent(ctl, 3 * leg + i).tau, base, scale * ff[i]);
        if (i > 0)
          ck_assert_double_gt(fabs(ff[i]), 0.2);   /* there is something to feed */
      }
    }
  }
  /* a load the distribution carries only at its bound: the feed-forward
   * on top stays within tau_max, never clamped (the solve kept room for it) */
  int bound = 0;
  ck_assert_int_eq(CTL_SetTorqueScale(ctl, 1.0), 0);
  for (double load = 150.0; load <= 400.0; load += 10.0) {
    const double now = 10.0 + load / 1000.0;
    standing(&m, 10 + (int64_t)load);
    for (int j = 3; j < HF_LEGS; j++) {
      m.mode[j] = BODY_SWING;
      m.feet[j][2] = 0.05;
    }
    for (int j = 0; j < HF_LEGS; j++)
      memcpy(m.foot_velocity[j], v, sizeof v);
    m.load[2] = -load;
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    if (CTL_State(ctl) != SAF_RUNNING || CTL_Result(ctl)->status != FD_OK)
      break;
    for (int mm = 0; mm < 9; mm++) {
      const double lim = robot.leg[mm / 3].tau_max[mm % 3];
      ck_assert_double_le(fabs(CTL_Sent(ctl, mm).tau), lim);
      ck_assert_int_eq(CTL_Clamped(ctl, mm) & MOT_CLAMP_TAU, 0);
      /* the distribution within what the feed-forward leaves (a dry run: no Kd part) */
      const double room = lim - KIN_FeedforwardBound(&robot, mm % 3), t = fabs(CTL_Result(ctl)->torques[mm / 3][mm % 3]);
      ck_assert_msg(t <= room + 1e-6, "motor %d: the distribution asks %.3f N m of %.3f left", mm, t, room);
      bound |= t > room - 0.5;
    }
  }
  ck_assert_msg(bound, "no load came near the distribution's bound: the checks above prove nothing");
  CTL_Finalise(ctl);
  ctl = NULL;
  robot.joint_friction = 17.9;   /* with the weight, at or above the AK80's 18 N m */
  char err[256];
  ck_assert_ptr_null(CTL_Initialise(&robot, &map, &set, 1, err, sizeof err));
  ck_assert_msg(strstr(err, "leg 1 joint 2: the feed-forward") != NULL, "%s", err);
}
END_TEST

/* A motor that stops answering, and a bus that goes down: SAFE, damping. */
START_TEST(silent_motor_and_bus_fault)
{
  start(0);
  double now = 1.0;
  body_msg m;
  int64_t seq = 1;
  send_command(SAF_CMD_ENABLE, "test", now);
  for (int k = 0; k < 50; k++) {
    standing(&m, seq++);
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    /* every motor answers, except motor 7 after tick 30 */
    for (int mm = 0; mm < JM_MOTORS; mm++) {
      if (mm == 7 && k >= 30)
        continue;
      hf_can_frame r = {map.motors[mm].motor.master_id, 6, {0}};
      r.data[0] = (uint8_t)map.motors[mm].motor.node_id;
      r.data[1] = 0x80;
      r.data[3] = 0x80;
      r.data[4] = 0x08;
      ck_assert_int_eq(CTL_Feedback(ctl, map.motors[mm].bus, &r, now), mm);
    }
    now += 1 / RATE;
  }
  ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
  ck_assert_int_eq(CTL_Safety(ctl)->last.fault, SAF_F_MOTOR);
  ck_assert_int_eq((*CTL_FaultDetail(ctl, SAF_F_MOTOR)).motor, 8);
  char text[200];
  CTL_DescribeFault(ctl, SAF_F_MOTOR, &(*CTL_FaultDetail(ctl, SAF_F_MOTOR)), text, sizeof text);
  ck_assert_msg(strstr(text, "joint 3.2 (leg 3 femur, can2) silent") != NULL, "%s", text);
  ck_assert(all_damping());
  CTL_Finalise(ctl);

  start(1);
  now = 1.0;
  send_command(SAF_CMD_ENABLE, "test", now);
  ctl_bus_health h[JM_MAX_BUSES];
  memset(h, 0, sizeof h);
  standing(&m, 1);
  feed(&m, now);
  CTL_Tick(ctl, now, h, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  h[4].bus_off = 1;
  now += 1 / RATE;
  standing(&m, 2);
  feed(&m, now);
  CTL_Tick(ctl, now, h, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
  CTL_DescribeFault(ctl, SAF_F_BUS, &(*CTL_FaultDetail(ctl, SAF_F_BUS)), text, sizeof text);
  ck_assert_str_eq(text, "bus can4 bus-off");
  /* the fault behind the transition is told once, by the transition */
  char line[512];
  int transition = 0, raised = 0;
  while (CTL_PopEvent(ctl, line, sizeof line) >= 0) {
    transition += strstr(line, "RUNNING -> SAFE: bus can4 bus-off") != NULL;
    raised += strstr(line, "fault raised") != NULL;
  }
  ck_assert_int_eq(transition, 1);
  ck_assert_int_eq(raised, 0);
  /* a second fault while SAFE changes no state, and is still told */
  now += 1 / RATE;
  standing(&m, 3);
  m.feet[1][0] = NAN;
  feed(&m, now);
  CTL_Tick(ctl, now, h, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
  raised = 0;
  while (CTL_PopEvent(ctl, line, sizeof line) >= 0)
    if (strstr(line, "fault raised in state SAFE: invalid input") != NULL)
      raised++;
  ck_assert_int_eq(raised, 1);
  CTL_Finalise(ctl);
}
END_TEST

START_TEST(estop_wins_and_disables)
{
  start(1);
  double now = 1.0;
  body_msg m;
  standing(&m, 1);
  feed(&m, now);
  send_command(SAF_CMD_ENABLE, "test", now);
  CTL_Tick(ctl, now, NULL, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  send_command(SAF_CMD_ESTOP, "button", now);
  send_command(SAF_CMD_ENABLE, "late enable", now);   /* same gap: the e-stop wins */
  now += 1 / RATE;
  CTL_Tick(ctl, now, NULL, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_ESTOP);
  double kp, kd, tau;
  for (int k = 0; k < JM_MOTORS; k++)
    ck_assert_int_eq(mit_of(k, &kp, &kd, &tau), 0xFD);
  /* what the joint command message reports for an e-stopped robot: nothing
   * commanded, not the last RUNNING setpoints */
  const ctl_joint_command_msg *jc = CTL_JointCommandMessage(ctl);
  for (int k = 0; k < JM_MOTORS; k++) {
    const motor_setpoint sp = CTL_Sent(ctl, k);
    ck_assert(sp.kp == 0.0 && sp.kd == 0.0 && sp.tau == 0.0 && sp.q == 0.0);
    ck_assert(jc->tau[k] == 0.0 && jc->kp[k] == 0.0);
  }
  CTL_Finalise(ctl);
}
END_TEST

START_TEST(garbage_packets_counted)
{
  start(1);
  const uint8_t junk[5] = {1, 2, 3, 4, 5};
  LMS_BodyState(ctl, junk, sizeof junk, 1.0);
  ck_assert_int_eq(through_gate(junk, sizeof junk, 1.0), -1);
  /* a command_t on the body-state channel: the fingerprint differs */
  hexforce_command_t c = {.command = 1, .reason = (char *)"x"};
  uint8_t buf[64];
  const int n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
  LMS_BodyState(ctl, buf, n, 1.0);
  ck_assert_int_eq(CTL_Counters(ctl)->rejects[BODY_R_MALFORMED], 2);
  ck_assert_int_eq(GATE_COUNT(rejected), 1);
  ck_assert_int_eq(CTL_Counters(ctl)->inputs_received, 2);
  CTL_Finalise(ctl);
}
END_TEST

static void memq_body_state(void *user, const void *data, int len)
{
  (void)user;
  LMS_BodyState(ctl, data, len, 1.0);
}

static void memq_command(void *user, const void *data, int len)
{
  (void)user;
  through_gate(data, len, 1.0);
}

/* LCM in-process (memq delivers to the handle that published): a body
 * state and a command through lcm_io into the controller. */
START_TEST(lcm_memq_into_controller)
{
  start(1);
  char err[256];
  const lio_handlers h = {memq_body_state, memq_command};
  lio *l = LIO_Open("memq://", &h, NULL, err, sizeof err);
  ck_assert_msg(l != NULL, "%s", err);
  body_msg m;
  uint8_t buf[1024];
  for (int k = 1; k <= 3; k++) {
    standing(&m, k);
    hexforce_body_state_t wire;
    LMS_BodyMessage(&m, &wire);
    const int n = hexforce_body_state_t_encode(buf, 0, sizeof buf, &wire);
    ck_assert_int_eq(LIO_PublishRaw(l, LIO_CH_BODY_STATE, buf, n), 0);
  }
  hexforce_command_t c = {.command = HEXFORCE_COMMAND_T_ENABLE, .reason = (char *)"memq"};
  const int n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
  ck_assert_int_eq(LIO_PublishRaw(l, LIO_CH_COMMAND, buf, n), 0);
  ck_assert_int_eq(LIO_Drain(l, 100), 4);
  ck_assert_int_eq(LIO_Drain(l, 100), 0);   /* nothing pending: returns at once */
  ck_assert_int_eq(CTL_Counters(ctl)->inputs_received, 3);
  ck_assert_int_eq(CTL_Counters(ctl)->inputs_superseded, 2);    /* the newest is kept */
  ck_assert_int_eq(CTL_Body(ctl)->seq, 3);
  CTL_Tick(ctl, 1.0, NULL, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  ck_assert_int_eq(CTL_Counters(ctl)->inputs_used, 1);
  hexforce_force_distribution_t forces;
  hexforce_joint_command_t joints;
  LMS_Forces(CTL_ForcesMessage(ctl), &forces);
  LMS_JointCommand(CTL_JointCommandMessage(ctl), &joints);
  ck_assert_int_eq(LIO_PublishForces(l, &forces), 0);
  ck_assert_int_eq(LIO_PublishJointCommand(l, &joints), 0);
  LIO_Close(l);
  CTL_Finalise(ctl);
}
END_TEST

/* The test's command key (bytes 0..31), loaded as the daemon loads one:
 * from a private file. */
static void test_key(cau_key *key)
{
  char path[] = "/tmp/hexforce-key-XXXXXX";
  const int fd = mkstemp(path);
  const char *hex = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f\n";
  ck_assert_int_eq(write(fd, hex, strlen(hex)), (int)strlen(hex));
  close(fd);
  chmod(path, 0600);
  char err[256];
  ck_assert_msg(CAU_LoadKey(path, key, err, sizeof err) == 0, "%s", err);
  unlink(path);
}

/* ENABLE and CLEAR_FAULT need a MAC and a fresh counter; ESTOP and
 * DISABLE are obeyed unsigned; the key file must be private. */
static int send_signed_at(const cau_key *key, int cmd, int64_t counter, int tamper, double now)
{
  hexforce_command_t c = {.command = (int8_t)cmd, .reason = (char *)"signed", .counter = counter};
  if (key)
    ck_assert_int_eq(CAU_Sign(key, &c), 0);
  if (tamper)
    c.reason = (char *)"signed, then changed";
  uint8_t buf[256];
  const int n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
  return through_gate(buf, n, now);
}

static int send_signed(const cau_key *key, int cmd, int64_t counter, int tamper)
{
  return send_signed_at(key, cmd, counter, tamper, 1.0);
}

static int fail_persist(void *ctx, int estop, int64_t counter, double torque_scale)
{
  (void)ctx; (void)estop; (void)counter; (void)torque_scale;
  return -1;
}

/* The persist hook's calls (what a restart would find). */
static int persist_calls, persist_estop;
static int64_t persist_counter;
static double persist_scale;
static int record_persist(void *ctx, int estop, int64_t counter, double torque_scale)
{
  (void)ctx;
  persist_calls++;
  persist_estop = estop;
  persist_counter = counter;
  persist_scale = torque_scale;
  return 0;
}

/* The state file is written before a command acts, and only when a restart
 * needs it: every ESTOP; a signed command that clears the latch or whose
 * counter is ahead of the wall clock. CLEAR_FAULT then ENABLE in one gap in
 * ESTOP: the CLEAR_FAULT acts (the file must agree with the state). */
START_TEST(state_file_writes)
{
  cau_key key;
  test_key(&key);
  set.allow_unauthenticated = 0;
  start(1);
  /* wall clock = monotonic + 1000 s: counters are us of it */
  CGT_SetWallClock(gate, 1000.0);
  CGT_SetVerifier(gate, CAU_VerifyPacket, &key, 1000);
  persist_calls = 0;
  CGT_SetPersist(gate, record_persist, NULL, 0, 1.0);
  ck_assert_int_eq(send_signed(&key, SAF_CMD_ENABLE, 1000000000, 0), 0);   /* behind the clock */
  ck_assert_int_eq(persist_calls, 0);
  ck_assert_int_eq(send_signed(&key, SAF_CMD_ENABLE, 1005000000, 0), 0);   /* 4 s ahead */
  ck_assert_int_eq(persist_calls, 1);
  ck_assert_int_eq(persist_counter, 1005000000);
  ck_assert_int_eq(send_signed(&key, SAF_CMD_ENABLE, 1012000000, 0), -1);  /* 11 s ahead: refused */
  ck_assert_int_eq(GATE_COUNT(ahead), 1);
  body_msg m;
  standing(&m, 1);
  feed(&m, 1.0);
  CTL_Tick(ctl, 1.0, NULL, &out);
  ck_assert_int_eq(send_signed(NULL, SAF_CMD_ESTOP, 0, 0), 0);
  ck_assert_int_eq(persist_calls, 2);
  ck_assert_int_eq(persist_estop, 1);   /* before the tick acts (the loop here takes it at once) */
  CTL_Tick(ctl, 1.002, NULL, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_ESTOP);
  ck_assert_int_eq(send_signed(&key, SAF_CMD_CLEAR_FAULT, 1005000001, 0), 0);
  ck_assert_int_eq(persist_estop, 0);
  ck_assert_int_eq(send_signed(&key, SAF_CMD_ENABLE, 1005000002, 0), 0);   /* same gap */
  CTL_Tick(ctl, 1.004, NULL, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_IDLE);   /* the clear acted, the enable did not */
  ck_assert_int_eq(persist_estop, 0);
  /* a hook that fails: the ESTOP still acts; a signed command is refused */
  CGT_SetPersist(gate, fail_persist, NULL, 0, 1.0);
  ck_assert_int_eq(send_signed(NULL, SAF_CMD_ESTOP, 0, 0), 0);
  CTL_Tick(ctl, 1.006, NULL, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_ESTOP);
  ck_assert_int_eq(send_signed(&key, SAF_CMD_CLEAR_FAULT, 1005000003, 0), -1);
  CTL_Tick(ctl, 1.008, NULL, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_ESTOP);
  ck_assert_int_eq(GATE_COUNT(persist_failures), 2);
  CTL_Finalise(ctl);
}
END_TEST

/* The outcome the status carries for `counter` (the oldest entry), or
 * NULL; *estop_recorded the latch it says is on disk. */
static const char *outcome_of(int64_t counter, int *estop_recorded)
{
  static cgt_status st;
  CGT_FillStatus(gate, &st);
  *estop_recorded = st.estop_recorded;
  for (int i = 0; i < st.outcomes.n; i++)
    if (st.outcomes.counter[i] == counter)
      return st.outcomes.name[i];
  return NULL;
}

/* Every command is answered by its counter: accepted or refused and why;
 * an ESTOP's answer is "recorded" only once the persist hook returned (the
 * latch then on disk), "not_recorded" when it failed or there is no state
 * file; the latch field follows the disk, not the state; each answer
 * changes the generation (a status to publish at once); the last 16 are
 * kept, oldest first. */
START_TEST(command_outcomes_by_counter)
{
  cau_key key, wrong;
  test_key(&key);
  wrong = key;
  wrong.key[3] ^= 0x40;
  set.allow_unauthenticated = 0;
  start(1);
  CGT_SetWallClock(gate, 1000.0);
  CGT_SetVerifier(gate, CAU_VerifyPacket, &key, 1000);
  int latch;
  /* no persist hook: no state file */
  uint64_t gen = CGT_OutcomeGeneration(gate);
  ck_assert_int_eq(send_signed(NULL, SAF_CMD_ESTOP, 111, 0), 0);
  ck_assert_str_eq(outcome_of(111, &latch), "not_recorded");
  ck_assert_int_eq(latch, -1);
  ck_assert_uint_gt(CGT_OutcomeGeneration(gate), gen);
  /* a state file that takes the write */
  persist_calls = 0;
  CGT_SetPersist(gate, record_persist, NULL, 0, 1.0);
  ck_assert_int_eq(outcome_of(0, &latch) == NULL && latch == 0, 1);
  ck_assert_int_eq(send_signed(NULL, SAF_CMD_ESTOP, 222, 0), 0);
  ck_assert_str_eq(outcome_of(222, &latch), "recorded");
  ck_assert_int_eq(latch, 1);
  ck_assert_int_eq(persist_calls, 1);
  /* refusals, each by its own counter and named */
  ck_assert_int_eq(send_signed(NULL, SAF_CMD_CLEAR_FAULT, 1000000001, 0), -1);
  ck_assert_int_eq(send_signed(&wrong, SAF_CMD_CLEAR_FAULT, 1000000002, 0), -1);
  ck_assert_int_eq(send_signed(&key, SAF_CMD_CLEAR_FAULT, 999, 0), -1);
  ck_assert_int_eq(send_signed(&key, SAF_CMD_CLEAR_FAULT, 1012000000, 0), -1);
  ck_assert_str_eq(outcome_of(1000000001, &latch), "unsigned");
  ck_assert_str_eq(outcome_of(1000000002, &latch), "bad_mac");
  ck_assert_str_eq(outcome_of(999, &latch), "replayed");
  ck_assert_str_eq(outcome_of(1012000000, &latch), "ahead");
  ck_assert_int_eq(latch, 1);   /* still latched on disk */
  /* accepted: the clear recorded before it acts */
  ck_assert_int_eq(send_signed(&key, SAF_CMD_CLEAR_FAULT, 1000000003, 0), 0);
  ck_assert_str_eq(outcome_of(1000000003, &latch), "accepted");
  ck_assert_int_eq(latch, 0);
  /* the same packet again: its own answer is the first one the status carries */
  ck_assert_int_eq(send_signed(&key, SAF_CMD_CLEAR_FAULT, 1000000003, 0), -1);
  ck_assert_str_eq(outcome_of(1000000003, &latch), "accepted");
  /* an ESTOP whose latch cannot be written acts, and says so */
  CGT_SetPersist(gate, fail_persist, NULL, 0, 1.0);
  gen = CGT_OutcomeGeneration(gate);
  ck_assert_int_eq(send_signed(NULL, SAF_CMD_ESTOP, 333, 0), 0);
  ck_assert_str_eq(outcome_of(333, &latch), "not_recorded");
  ck_assert_int_eq(latch, 0);   /* the disk still says clear */
  ck_assert_uint_eq(CGT_OutcomeGeneration(gate), gen + 2);   /* accepted, then not recorded */
  /* the last 16, oldest first */
  for (int i = 0; i < 20; i++)
    ck_assert_int_eq(send_signed(NULL, SAF_CMD_DISABLE, 5000 + i, 0), 0);
  static cgt_status st;
  CGT_FillStatus(gate, &st);
  ck_assert_int_eq(st.outcomes.n, CGT_OUTCOMES);
  ck_assert_int_eq(st.outcomes.counter[0], 5004);
  ck_assert_int_eq(st.outcomes.counter[CGT_OUTCOMES - 1], 5019);
  ck_assert_int_eq(st.outcomes.command[0], SAF_CMD_DISABLE);
  ck_assert_str_eq(st.outcomes.name[0], "accepted");
  ck_assert_ptr_null(outcome_of(333, &latch));   /* gone from the ring */
  CTL_Finalise(ctl);
}
END_TEST

/* The torque scale for bring-up (issue 28): a signed SET_TORQUE_SCALE
 * through the gate acts at the next tick, before it solves; every stance
 * torque decoded from the frames stays within s x tau_max (plus the
 * quantisation), nothing is clamped out of balance; a stand the scaled
 * limits cannot carry goes infeasible, then SAFE; a scale above the
 * configuration's, or no scale, is refused "invalid"; the status says it. */
START_TEST(torque_scale_through_the_tick)
{
  cau_key key;
  test_key(&key);
  set.stance_kd = 0.0;   /* the torque alone: what the frames carry is what is judged */
  set.torque_scale = 0.5;   /* the configuration's ceiling */
  start(1);
  CGT_SetWallClock(gate, 1000.0);
  CGT_SetVerifier(gate, CAU_VerifyPacket, &key, 1000);
  CGT_SetScaleCeiling(gate, set.torque_scale);
  persist_calls = 0;
  CGT_SetPersist(gate, record_persist, NULL, 0, set.torque_scale);
  ck_assert(fabs(CTL_TorqueScale(ctl) - 0.5) < 1e-12);
  double now = 1.0;
  body_msg m;
  int64_t seq = 1;
  int64_t counter = 1000000001;
  ck_assert_int_eq(send_signed(&key, SAF_CMD_ENABLE, counter++, 0), 0);
  const double scales[] = {0.5, 0.3};
  for (int phase = 0; phase < 2; phase++) {
    const double s = scales[phase];
    if (phase > 0) {
      hexforce_command_t c = {.command = SAF_CMD_SET_TORQUE_SCALE, .reason = (char *)"bring-up, 30 %",
                              .counter = counter++, .value = s};
      ck_assert_int_eq(CAU_Sign(&key, &c), 0);
      uint8_t buf[256];
      const int n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
      ck_assert_int_eq(through_gate(buf, n, now), 0);
      ck_assert(persist_calls == 1 && fabs(persist_scale - 0.3) < 1e-12);   /* recorded before it acts */
    }
    int judged = 0;
    for (int k = 0; k < 30; k++, now += 1 / RATE) {
      standing(&m, seq++);
      feed(&m, now);
      CTL_Tick(ctl, now, NULL, &out);
      ck_assert(fabs(CTL_TorqueScale(ctl) - s) < 1e-12);
      if (CTL_State(ctl) != SAF_RUNNING || CTL_Result(ctl)->status != FD_OK)
        continue;
      for (int mm = 0; mm < JM_MOTORS; mm++) {
        double kp, kd, tau;
        ck_assert_int_eq(mit_of(mm, &kp, &kd, &tau), 1);
        const double lim = s * robot.leg[mm / 3].tau_max[mm % 3];
        ck_assert_msg(fabs(tau) <= lim + 0.01, "motor %d at scale %g: %.3f N m over %.3f", mm, s, tau, lim);
        /* a torque at its bound may be clamped by the solver's tolerance:
         * never by more (what the solve balanced is what is sent) */
        const double solved = CTL_Result(ctl)->torques[mm / 3][mm % 3];
        ck_assert_msg(fabs(CTL_Sent(ctl, mm).tau - solved) <= 1e-6 && fabs(solved) <= lim + 1e-6,
                      "motor %d at scale %g, tick %d: sent %.6f, solved %.6f, limit %.4f", mm, s, k,
                      CTL_Sent(ctl, mm).tau, solved, lim);
      }
      judged++;
    }
    ck_assert_msg(judged >= 28, "scale %g: %d ticks judged RUNNING, state %s", s, judged,
                  SAF_StateName(CTL_State(ctl)));
  }
  ctl_status_msg st;
  char text[4096];
  memset(&st, 0, sizeof st);
  CTL_FillStatus(ctl, now, &st, text, sizeof text);
  ck_assert(fabs(st.torque_scale - 0.3) < 1e-12);
  /* above the ceiling, and no scale at all: refused, nothing changes */
  const double bad[] = {0.8, 0.0, -1.0, NAN};
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
    hexforce_command_t c = {.command = SAF_CMD_SET_TORQUE_SCALE, .reason = (char *)"bad", .counter = counter++,
                            .value = bad[i]};
    ck_assert_int_eq(CAU_Sign(&key, &c), 0);
    uint8_t buf[256];
    const int n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
    ck_assert_int_eq(through_gate(buf, n, now), -1);
    int latch;
    ck_assert_str_eq(outcome_of(c.counter, &latch), "invalid");
  }
  /* a load the scaled limits cannot carry: infeasible, then SAFE (never
   * clamped out of balance) */
  hexforce_command_t c = {.command = SAF_CMD_SET_TORQUE_SCALE, .reason = (char *)"too low", .counter = counter++,
                          .value = 0.05};
  ck_assert_int_eq(CAU_Sign(&key, &c), 0);
  uint8_t buf[256];
  ck_assert_int_eq(through_gate(buf, hexforce_command_t_encode(buf, 0, sizeof buf, &c), now), 0);
  int infeasible = 0;
  for (int k = 0; k < 40; k++, now += 1 / RATE) {
    standing(&m, seq++);
    feed(&m, now);
    CTL_Tick(ctl, now, NULL, &out);
    infeasible += CTL_Result(ctl)->status == FD_INFEASIBLE;
    for (int mm = 0; mm < JM_MOTORS; mm++) {
      double kp, kd, tau;
      if (mit_of(mm, &kp, &kd, &tau) == 1)
        ck_assert_msg(fabs(tau) <= 0.05 * robot.leg[mm / 3].tau_max[mm % 3] + 0.01, "motor %d: %.3f N m", mm, tau);
    }
  }
  ck_assert_int_gt(infeasible, 0);
  ck_assert_int_eq(CTL_State(ctl), SAF_SAFE);
  CTL_Finalise(ctl);
}
END_TEST

/* A foot's velocity (body_state_t foot_velocity, body frame, relative to
 * the body) becomes its joints' velocity targets through the leg's
 * Jacobian (issue 30, item 4): a swing foot's target's, and a stance
 * foot's (the body's motion over it: the stance Kd then damps the foot's
 * slip, not the body's motion); a zero velocity keeps qd = 0. */
START_TEST(swing_foot_velocity_to_joint_velocities)
{
  start(1);
  send_command(SAF_CMD_ENABLE, "test", 1.0);
  body_msg m;
  standing(&m, 1);
  for (int j = 3; j < HF_LEGS; j++) {
    m.mode[j] = BODY_SWING;
    m.feet[j][2] = 0.05;   /* 5 cm up */
  }
  const double v[3] = {0.2, -0.1, 0.3};
  memcpy(m.foot_velocity[4], v, sizeof v);   /* leg 5 moves; leg 4 holds still */
  const double w[3] = {-0.05, 0.01, 0.0};    /* leg 1 is in stance: the body moves over it */
  memcpy(m.foot_velocity[0], w, sizeof w);
  feed(&m, 1.0);
  CTL_Tick(ctl, 1.0, NULL, &out);
  ck_assert_int_eq(CTL_State(ctl), SAF_RUNNING);
  double q[3], qd[3], q1[3], qd1[3], jac[3][3];
  for (int i = 0; i < 3; i++) {
    q[i] = CTL_Result(ctl)->joints[4][i];
    qd[i] = CTL_Sent(ctl, 12 + i).qd;
    q1[i] = CTL_Result(ctl)->joints[0][i];
    qd1[i] = CTL_Sent(ctl, i).qd;   /* a dry run: no feedback, the target unbounded */
    ck_assert_double_eq(CTL_Sent(ctl, 9 + i).qd, 0.0);   /* leg 4: no velocity asked */
    ck_assert_double_eq(CTL_Sent(ctl, 6 + i).qd, 0.0);   /* leg 3, stance: none asked */
  }
  KIN_Jacobian(&robot, 4, q, jac);
  for (int r = 0; r < 3; r++)
    ck_assert_double_eq_tol(jac[r][0] * qd[0] + jac[r][1] * qd[1] + jac[r][2] * qd[2], v[r], 1e-2 * 0.4);
  KIN_Jacobian(&robot, 0, q1, jac);
  for (int r = 0; r < 3; r++)
    ck_assert_double_eq_tol(jac[r][0] * qd1[0] + jac[r][1] * qd1[1] + jac[r][2] * qd1[2], w[r], 1e-2 * 0.06);
  ck_assert_double_eq(CTL_Sent(ctl, 0).kp, 0.0);   /* still a stance leg: no position loop */
  /* the joint message says it too */
  ck_assert_double_eq(CTL_JointCommandMessage(ctl)->qd[12], qd[0]);
  /* a foot velocity that is not finite is a rejected state, never a setpoint */
  standing(&m, 2);
  m.foot_velocity[5][1] = NAN;
  feed(&m, 1.002);
  ck_assert_int_eq(CTL_Counters(ctl)->rejects[BODY_R_NOT_FINITE], 1);
  standing(&m, 3);
  m.foot_velocity[5][2] = 1e300;   /* finite, absurd */
  feed(&m, 1.004);
  ck_assert_int_eq(CTL_Counters(ctl)->rejects[BODY_R_RANGE], 1);
  CTL_Finalise(ctl);
}
END_TEST

/* The event ring: CTL_EVENTS kept while nobody reads, the rest counted
 * lost; once read, room for as many again (malformed body states, one
 * event each a second apart). */
START_TEST(event_ring_keeps_and_counts)
{
  start(1);
  const uint8_t junk[5] = {1, 2, 3, 4, 5};
  double now = 1.0;
  char line[512];
  while (CTL_PopEvent(ctl, line, sizeof line) >= 0) {
  }
  for (int k = 0; k < CTL_EVENTS + 6; k++, now += 1.1)
    CTL_BodyMalformed(ctl, sizeof junk, now);
  ck_assert_uint_eq(CTL_Counters(ctl)->events_lost, 6);
  int kept = 0;
  while (CTL_PopEvent(ctl, line, sizeof line) >= 0)
    kept += strstr(line, "body state rejected (malformed)") != NULL;
  ck_assert_int_eq(kept, CTL_EVENTS);
  for (int round = 0; round < 3; round++) {
    for (int k = 0; k < CTL_EVENTS - 1; k++, now += 1.1)
      CTL_BodyMalformed(ctl, sizeof junk, now);
    kept = 0;
    while (CTL_PopEvent(ctl, line, sizeof line) >= 0)
      kept += strstr(line, "malformed") != NULL;
    ck_assert_int_eq(kept, CTL_EVENTS - 1);
  }
  ck_assert_uint_eq(CTL_Counters(ctl)->events_lost, 6);
  CTL_Finalise(ctl);
}
END_TEST

/* An ESTOP let through but not yet taken by the loop, then a signed
 * CLEAR_FAULT: the gate does not record the latch cleared (the loop acts on
 * the ESTOP last, or refuses the clear), so disk and state agree however
 * the two land in the loop's ticks. Once the ESTOP is taken, a clear
 * clears it on disk and in the state. */
static int gate_only(const cau_key *key, int cmd, int64_t counter, cgt_command *out_cmd)
{
  hexforce_command_t c = {.command = (int8_t)cmd, .reason = (char *)"in flight", .counter = counter};
  if (key)
    ck_assert_int_eq(CAU_Sign(key, &c), 0);
  uint8_t buf[256];
  const int n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
  return LMS_Command(gate, buf, n, 1.0, out_cmd);
}

START_TEST(clear_fault_behind_an_estop_in_flight)
{
  cau_key key;
  for (int k = 0; k < CAU_KEY_BYTES; k++)
    key.key[k] = (uint8_t)(3 * k + 1);
  set.allow_unauthenticated = 0;
  body_msg m;
  for (int same_tick = 0; same_tick < 2; same_tick++) {
    start(1);
    CGT_SetWallClock(gate, 1000.0);
    CGT_SetVerifier(gate, CAU_VerifyPacket, &key, 1000);
    persist_calls = 0;
    CGT_SetPersist(gate, record_persist, NULL, 0, 1.0);
    standing(&m, 1);
    feed(&m, 1.0);
    CTL_Tick(ctl, 1.0, NULL, &out);
    cgt_command estop, clear;
    ck_assert_int_eq(gate_only(NULL, SAF_CMD_ESTOP, 0, &estop), 1);
    ck_assert_int_eq(persist_calls, 0);   /* handed over first, then recorded */
    ck_assert_int_eq(CGT_RecordEstop(gate, 1.0), 0);
    ck_assert_int_eq(persist_estop, 1);
    ck_assert_int_eq(gate_only(&key, SAF_CMD_CLEAR_FAULT, 2000, &clear), 1);
    ck_assert_int_eq(persist_estop, 1);   /* the ESTOP is still in flight: the latch stays */
    ck_assert_int_eq(clear.latched, 1);
    CTL_Accept(ctl, &estop);
    if (same_tick) {
      CTL_Accept(ctl, &clear);   /* both in one gap: the ESTOP wins */
      CGT_Taken(gate, clear.seq);
      CTL_Tick(ctl, 1.002, NULL, &out);
    } else {
      CGT_Taken(gate, estop.seq);
      CTL_Tick(ctl, 1.002, NULL, &out);
      CTL_Accept(ctl, &clear);   /* a tick later: refused, still ESTOP */
      CGT_Taken(gate, clear.seq);
      CTL_Tick(ctl, 1.004, NULL, &out);
      char line[512];
      int refused = 0;
      while (CTL_PopEvent(ctl, line, sizeof line) >= 0)
        refused += strstr(line, "command clear_fault refused (in flight)") != NULL;
      ck_assert_int_eq(refused, 1);
    }
    ck_assert_int_eq(CTL_State(ctl), SAF_ESTOP);
    ck_assert_int_eq(persist_estop, 1);
    /* the ESTOP taken: a clear now clears disk and state */
    ck_assert_int_eq(gate_only(&key, SAF_CMD_CLEAR_FAULT, 3000, &clear), 1);
    ck_assert_int_eq(clear.latched, 0);
    ck_assert_int_eq(persist_estop, 0);
    CTL_Accept(ctl, &clear);
    CGT_Taken(gate, clear.seq);
    CTL_Tick(ctl, 1.006, NULL, &out);
    ck_assert_int_eq(CTL_State(ctl), SAF_IDLE);
    CTL_Finalise(ctl);
  }
}
END_TEST

START_TEST(command_authentication)
{
  char path[] = "/tmp/hexforce-key-XXXXXX";
  const int fd = mkstemp(path);
  ck_assert_int_ge(fd, 0);
  const char *hex = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f\n";
  ck_assert_int_eq(write(fd, hex, strlen(hex)), (int)strlen(hex));
  close(fd);
  cau_key key, wrong;
  char err[256];
  ck_assert_int_eq(chmod(path, 0644), 0);
  ck_assert_int_eq(CAU_LoadKey(path, &key, err, sizeof err), -1);
  ck_assert_msg(strstr(err, "mode 0644") != NULL, "%s", err);
  ck_assert_int_eq(chmod(path, 0600), 0);
  ck_assert_msg(CAU_LoadKey(path, &key, err, sizeof err) == 0, "%s", err);
  ck_assert_int_eq(key.key[31], 0x1f);
  /* a private regular file whose read fails (a disk error): /proc/self/mem
   * is one (mode 0600, ours), whose offset 0 is unmapped: EIO */
  ck_assert_int_eq(CAU_LoadKey("/proc/self/mem", &wrong, err, sizeof err), -1);
  ck_assert_msg(strstr(err, "read:") != NULL, "%s", err);
  ck_assert_int_eq(key.key[10], 0x0a);
  /* one digit that is not hex, in either half of a byte: refused, named */
  const struct { const char *text; const char *named; } bad[] = {
    {"0g0102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f\n", "character 2 "},
    {"000102030405060708090a0b0c0d0e0f10111213141516171819za1b1c1d1e1f\n", "character 53 "},
  };
  for (size_t b = 0; b < sizeof bad / sizeof bad[0]; b++) {
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fputs(bad[b].text, f);
    fclose(f);
    ck_assert_int_eq(CAU_LoadKey(path, &key, err, sizeof err), -1);
    ck_assert_msg(strstr(err, bad[b].named) != NULL, "%s", err);
  }
  /* an empty key file (a read of 0 bytes is no error): its length named */
  {
    FILE *f = fopen(path, "w");
    ck_assert_ptr_nonnull(f);
    fclose(f);
    ck_assert_int_eq(CAU_LoadKey(path, &key, err, sizeof err), -1);
    ck_assert_msg(strstr(err, "expected 64 hex digits") && strstr(err, "found 0 characters"), "%s", err);
  }
  {
    FILE *f = fopen(path, "w");
    fputs(hex, f);
    fclose(f);
    ck_assert_int_eq(CAU_LoadKey(path, &key, err, sizeof err), 0);
  }
  unlink(path);
  memcpy(&wrong, &key, sizeof wrong);
  wrong.key[0] ^= 1;

  set.allow_unauthenticated = 0;
  start(1);
  CGT_SetVerifier(gate, CAU_VerifyPacket, &key, 1000);
  gate_bad_mac_lines = 0;
  ck_assert_int_eq(send_signed(NULL, SAF_CMD_ENABLE, 2000, 0), -1);        /* unsigned */
  ck_assert_int_eq(send_signed(&wrong, SAF_CMD_ENABLE, 2000, 0), -1);      /* another key */
  ck_assert_int_eq(send_signed(&key, SAF_CMD_ENABLE, 2000, 1), -1);        /* changed after signing */
  ck_assert_int_eq(send_signed(&key, SAF_CMD_ENABLE, 999, 0), -1);         /* older than the start */
  ck_assert_int_eq(CTL_PendingCommand(ctl), SAF_CMD_NONE);
  ck_assert_int_eq(send_signed(&key, SAF_CMD_ENABLE, 2000, 0), 0);         /* good */
  ck_assert_int_eq(CTL_PendingCommand(ctl), SAF_CMD_ENABLE);
  ck_assert_int_eq(send_signed(&key, SAF_CMD_ENABLE, 2000, 0), -1);        /* the same again */
  ck_assert_int_eq(send_signed(NULL, SAF_CMD_ESTOP, 0, 0), 0);             /* always obeyed */
  ck_assert_int_eq(send_signed(NULL, SAF_CMD_DISABLE, 0, 0), 0);
  ck_assert_int_eq(GATE_COUNT(unsigned_), 1);
  ck_assert_int_eq(GATE_COUNT(bad_mac), 2);
  ck_assert_int_eq(GATE_COUNT(replayed), 2);
  ck_assert_int_eq(GATE_COUNT(rejected), 5);
  ck_assert_int_eq(gate_bad_mac_lines, 2);
  cgt_status st = {0};
  CGT_FillStatus(gate, &st);
  ck_assert(st.commands_received == 8 && st.commands_rejected == 5 && st.commands_unsigned == 1 &&
            st.commands_bad_mac == 2 && st.commands_replayed == 2);
  CTL_Finalise(ctl);

  /* no key and unsigned commands not allowed: ENABLE refused */
  start(1);
  ck_assert_int_eq(send_signed(NULL, SAF_CMD_ENABLE, 1, 0), -1);
  ck_assert_int_eq(send_signed(NULL, SAF_CMD_ESTOP, 1, 0), 0);
  CTL_Finalise(ctl);
}
END_TEST

/* --- the safety state machine and the command gate against a model ------
 * (issue 31 item 3). A reference model written here, from safety.h's and
 * command_gate.h's rules alone, runs beside the controller and the gate
 * over long random sequences of operator commands (signed, tampered,
 * replayed, unsigned), faults arriving (the body state withheld past its
 * timeout, a drive reporting an error) and restarts (the state file's
 * latch and counter carried over); after every event the state, the e-stop
 * latch on disk and the gate's refusals must be the model's, and on every
 * tick the frames must be those of the state: nothing but the disabled
 * command in IDLE and ESTOP, damping (a latched drive nothing) in SAFE, a
 * command to every motor carrying the weight in RUNNING. The seed is drawn
 * at run time and printed (HEXFORCE_MODEL_SEED=N runs one again). */

typedef enum {
  EV_ENABLE, EV_ENABLE_TAMPERED, EV_ENABLE_REPLAYED, EV_ENABLE_UNSIGNED, EV_DISABLE, EV_ESTOP,
  EV_CLEAR, EV_CLEAR_UNSIGNED, EV_STALE, EV_DRIVE_ERROR, EV_RESTART, EV_KINDS
} model_event;

static const char *const EVENT_NAMES[EV_KINDS] = {
    "signed enable", "tampered enable", "replayed enable", "unsigned enable", "disable", "estop",
    "signed clear_fault", "unsigned clear_fault", "body state withheld", "drive error", "restart"};

typedef struct {
  saf_state state;
  int estop_on_disk;      /* the state file's latch */
  int drive_latched;      /* a drive's error latched (cleared by a signed CLEAR_FAULT) */
  int64_t last_counter;   /* the last accepted signed counter, or the start's floor */
  long refused;           /* the gate's refusals since the start */
} safety_model;

static uint64_t model_rng;
static uint32_t model_next(void)
{
  model_rng ^= model_rng << 13;
  model_rng ^= model_rng >> 7;
  model_rng ^= model_rng << 17;
  return (uint32_t)(model_rng >> 11);
}

/* Counters are wall-clock microseconds (wall = monotonic + 1000 s), as
 * hexforced signs them. */
static int64_t wall_us(double now) { return (int64_t)((1000.0 + now) * 1e6); }

/* A start: the gate and the controller as hexforced sets them up, from the
 * state file's latch and the counter floor (the wall clock now). */
static void model_start(const cau_key *key, safety_model *md, double now)
{
  if (ctl)
    CTL_Finalise(ctl);
  start(0);
  CGT_SetWallClock(gate, 1000.0);
  CGT_SetVerifier(gate, CAU_VerifyPacket, key, wall_us(now));
  CGT_SetPersist(gate, record_persist, NULL, md->estop_on_disk, 1.0);
  if (md->estop_on_disk)
    CTL_RestoreEstop(ctl);
  md->state = md->estop_on_disk ? SAF_ESTOP : SAF_IDLE;
  md->drive_latched = 0;   /* a restart forgets a drive's latch; a drive still in error latches again */
  md->last_counter = wall_us(now);   /* the floor: at or below it is stale */
  md->refused = 0;
}

/* The frames of one tick against the controller's state. 0, or -1 with
 * the motor and what was wrong in why. */
static int frames_of_state(char *why, size_t len)
{
  const saf_state st = CTL_State(ctl);
  double carried = 0.0;
  for (int m = 0; m < JM_MOTORS; m++) {
    double kp = 0, kd = 0, tau = 0;
    const int r = mit_of(m, &kp, &kd, &tau);
    const int latched = (CTL_DriveLatched(ctl) >> m) & 1u;
    if (st == SAF_IDLE || st == SAF_ESTOP) {
      if (r == 1)
        return snprintf(why, len, "motor %d: a command (kp %g, kd %g, tau %g) in %s", m, kp, kd, tau,
                        SAF_StateName(st)), -1;
    } else if (st == SAF_SAFE) {
      const int damping = r == 1 && kp == 0.0 && fabs(tau) < 0.01 && fabs(kd - (latched ? 0.0 : 1.5)) < 0.002;
      if (!damping && !(latched && r == 0xFD))
        return snprintf(why, len, "motor %d: not %s in SAFE (frame %d, kp %g, kd %g, tau %g)", m,
                        latched ? "held off" : "damped", r, kp, kd, tau), -1;
    } else {
      if (r != 1 || fabs(tau) > robot.leg[m / 3].tau_max[m % 3] + 0.01)
        return snprintf(why, len, "motor %d: no command within its limit in RUNNING (frame %d, tau %g)", m, r, tau),
               -1;
      carried += fabs(tau);
    }
  }
  if (st == SAF_RUNNING && !(carried > 1.0))
    return snprintf(why, len, "RUNNING, yet the motors carry no weight (sum |tau| %g)", carried), -1;
  return 0;
}

/* The event to the daemon's side; 1 if the gate refused a command. */
static int model_act(const cau_key *key, model_event ev, safety_model *md, double now)
{
  int64_t counter = wall_us(now);
  if (counter <= md->last_counter)
    counter = md->last_counter + 1;
  switch (ev) {
  case EV_ENABLE:
  case EV_CLEAR: {
    const int rc = send_signed_at(key, ev == EV_ENABLE ? SAF_CMD_ENABLE : SAF_CMD_CLEAR_FAULT, counter, 0, now);
    ck_assert_int_eq(rc, 0);
    md->last_counter = counter;
    return 0;
  }
  case EV_ENABLE_TAMPERED:
    return send_signed_at(key, SAF_CMD_ENABLE, counter, 1, now) != 0;
  case EV_ENABLE_REPLAYED:
    return send_signed_at(key, SAF_CMD_ENABLE, md->last_counter, 0, now) != 0;
  case EV_ENABLE_UNSIGNED:
    return send_signed_at(NULL, SAF_CMD_ENABLE, counter, 0, now) != 0;
  case EV_CLEAR_UNSIGNED:
    return send_signed_at(NULL, SAF_CMD_CLEAR_FAULT, counter, 0, now) != 0;
  case EV_DISABLE:
  case EV_ESTOP:
    ck_assert_int_eq(send_signed_at(NULL, ev == EV_DISABLE ? SAF_CMD_DISABLE : SAF_CMD_ESTOP, 0, 0, now), 0);
    return 0;
  default:
    return 0;
  }
}

/* The event to the model (safety.h, command_gate.h): what must follow. */
static void model_expect(model_event ev, safety_model *md, int refused)
{
  md->refused += refused;
  const int running = md->state == SAF_RUNNING || md->state == SAF_SAFE;
  switch (ev) {
  case EV_ENABLE:
    if (md->state == SAF_IDLE || md->state == SAF_SAFE)
      md->state = md->drive_latched ? SAF_SAFE : SAF_RUNNING;
    break;
  case EV_DISABLE:
    if (running)
      md->state = SAF_IDLE;
    break;
  case EV_ESTOP:
    md->state = SAF_ESTOP;
    md->estop_on_disk = 1;
    break;
  case EV_CLEAR:
    md->drive_latched = 0;   /* the fault it raised goes with it; SAFE stays SAFE (no auto_recover) */
    if (md->state == SAF_ESTOP) {
      md->state = SAF_IDLE;
      md->estop_on_disk = 0;
    }
    break;
  case EV_STALE:
    if (md->state == SAF_RUNNING)
      md->state = SAF_SAFE;
    break;
  case EV_DRIVE_ERROR:   /* latched in any state (the drive's report is heard while disabled too) */
    md->drive_latched = 1;
    if (running)
      md->state = SAF_SAFE;
    break;
  default:   /* refused commands change nothing; a restart is model_start's */
    break;
  }
}

START_TEST(safety_model_random_sequences)
{
  cau_key key;
  test_key(&key);
  set.allow_unauthenticated = 0;
  const char *given = getenv("HEXFORCE_MODEL_SEED");
  uint64_t seed = given ? strtoull(given, NULL, 10) : (uint64_t)time(NULL) ^ ((uint64_t)getpid() << 20);
  if (seed == 0)
    seed = 1;
  printf("safety model: seed %llu (again: HEXFORCE_MODEL_SEED=%llu)\n", (unsigned long long)seed,
         (unsigned long long)seed);
  fflush(stdout);
  model_rng = seed;
  safety_model md = {0};
  double now = 1.0;
  int64_t seq = 1;
  body_msg m;
  ctl = NULL;
  model_start(&key, &md, now);
  const int stale_ticks = (int)(set.input_timeout_s * RATE) + 10;
  int seen[EV_KINDS] = {0};
  char why[200];
  for (int step = 0; step < 300; step++) {
    const model_event ev = (model_event)(model_next() % EV_KINDS);
    seen[ev]++;
    if (ev == EV_RESTART) {
      model_start(&key, &md, now);
    } else {
      const int refused = model_act(&key, ev, &md, now);
      model_expect(ev, &md, refused);
    }
    const int ticks = ev == EV_STALE ? stale_ticks + 10 : 12;
    for (int t = 0; t < ticks; t++, now += 1 / RATE) {
      if (!(ev == EV_STALE && t < stale_ticks)) {
        standing(&m, seq++);
        feed(&m, now);
      }
      CTL_Tick(ctl, now, NULL, &out);
      ck_assert_msg(frames_of_state(why, sizeof why) == 0, "seed %llu step %d (%s) tick %d: %s",
                    (unsigned long long)seed, step, EVENT_NAMES[ev], t, why);
      mit_replies(now, ev == EV_DRIVE_ERROR && t < 5 ? 4 : -1, 5, -1);
    }
    char line[256];
    while (CTL_PopEvent(ctl, line, sizeof line) >= 0) {}
    ck_assert_msg(CTL_State(ctl) == md.state, "seed %llu step %d (%s): %s, the model says %s",
                  (unsigned long long)seed, step, EVENT_NAMES[ev], SAF_StateName(CTL_State(ctl)),
                  SAF_StateName(md.state));
    ck_assert_msg(GATE_COUNT(rejected) == md.refused, "seed %llu step %d (%s): %lld refused, the model says %ld",
                  (unsigned long long)seed, step, EVENT_NAMES[ev], (long long)GATE_COUNT(rejected), md.refused);
    ck_assert_msg(persist_estop == md.estop_on_disk || persist_calls == 0,
                  "seed %llu step %d (%s): latch on disk %d, the model says %d", (unsigned long long)seed, step,
                  EVENT_NAMES[ev], persist_estop, md.estop_on_disk);
    ck_assert_msg(!!CTL_DriveLatched(ctl) == md.drive_latched, "seed %llu step %d (%s): drive latch %d, the model says %d",
                  (unsigned long long)seed, step, EVENT_NAMES[ev], !!CTL_DriveLatched(ctl), md.drive_latched);
  }
  for (int k = 0; k < EV_KINDS; k++)
    ck_assert_msg(seen[k] > 5, "event %s drawn only %d times", EVENT_NAMES[k], seen[k]);
  CTL_Finalise(ctl);
}
END_TEST

START_TEST(quantiles)
{
  lst_stats s;
  LST_Init(&s);
  for (int i = 1000; i >= 1; i--)
    LST_Wake(&s, i * 1e-6);
  LST_Close(&s);
  ck_assert(fabs(s.p50 - 500e-6) < 1e-12);
  ck_assert(fabs(s.p99 - 990e-6) < 1e-12);
  ck_assert(fabs(s.max - 1000e-6) < 1e-12);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("controller");
  TCase *tc = tcase_create("core");
  tcase_add_checked_fixture(tc, setup, teardown);
  tcase_set_timeout(tc, 120);
  tcase_add_test(tc, initialise_refuses_a_bad_configuration);
  tcase_add_test(tc, body_input_checks);
  tcase_add_test(tc, body_input_every_field);
  tcase_add_test(tc, body_input_normals_and_pitched_body);
  tcase_add_test(tc, body_input_any_orientation);
  tcase_add_test(tc, state_and_fault_names);
  tcase_add_test(tc, safety_machine);
  tcase_add_test(tc, stale_input_damps_within_bound);
  tcase_add_test(tc, setpoints_per_leg_mode_and_latch);
  tcase_add_loop_test(tc, gait_switches_through_the_tick, 0, GS_COUNT);
  tcase_add_test(tc, infeasible_held_then_safe);
  tcase_add_test(tc, all_swing_resting_stays_running);
  tcase_add_test(tc, no_held_setpoint_after_safe);
  tcase_add_test(tc, silent_motor_and_bus_fault);
  tcase_add_test(tc, drive_fault_latches_until_clear_fault);
  tcase_add_test(tc, drive_reset_logged_once_it_went_out);
  tcase_add_test(tc, drive_reset_still_waiting_after_the_budget);
  tcase_add_test(tc, stale_feedback_is_not_used);
  tcase_add_test(tc, reset_that_does_not_take_latches_again);
  tcase_add_test(tc, applied_torque_within_limits);
  tcase_add_test(tc, stance_velocity_target_within_margin);
  tcase_add_test(tc, joint_feedforward_on_every_leg);
  tcase_add_test(tc, unknown_frames_counted_and_logged);
  tcase_add_test(tc, malformed_frames_counted_and_named);
  tcase_add_test(tc, cia402_liveness_and_fault_latch);
  tcase_add_test(tc, cia402_latched_drives_held_off_and_named);
  tcase_add_test(tc, cia402_swing_torque_clamped_with_its_sign);
  tcase_add_test(tc, cia402_swing_loop_damps_the_reported_velocity);
  tcase_add_test(tc, cia402_bringup_failure_is_a_fault);
  tcase_add_test(tc, cia402_fault_at_bringup_and_disable_sync);
  tcase_add_test(tc, estop_wins_and_disables);
  tcase_add_test(tc, garbage_packets_counted);
  tcase_add_test(tc, swing_foot_velocity_to_joint_velocities);
  tcase_add_test(tc, lcm_memq_into_controller);
  tcase_add_test(tc, command_authentication);
  tcase_add_test(tc, event_ring_keeps_and_counts);
  tcase_add_test(tc, clear_fault_behind_an_estop_in_flight);
  tcase_add_test(tc, state_file_writes);
  tcase_add_test(tc, command_outcomes_by_counter);
  tcase_add_test(tc, torque_scale_through_the_tick);
  tcase_add_test(tc, safety_model_random_sequences);
  tcase_add_test(tc, quantiles);
  suite_add_tcase(s, tc);
  SRunner *sr = srunner_create(s);
  srunner_run_all(sr, CK_NORMAL);
  const int failed = srunner_ntests_failed(sr);
  srunner_free(sr);
  return failed ? 1 : 0;
}
