/* test_noalloc.c: FD_Solve allocates nothing, on every path (reduced, QP
 * cold and warm, failures). malloc and friends are wrapped by a counter. */
#define _GNU_SOURCE
#include "control/fdist.h"

#include <sys/socket.h>
#include <unistd.h>

#include "drivers/can_transport.h"
#include "drivers/motor.h"

#include <stddef.h>
#include <string.h>

#include <math.h>

#include "config/robot_config.h"
#include "daemon/core/controller.h"
#include "daemon/io/lcm_marshal.h"
#include "daemon/io/motor_io.h"
#include "hexforce_body_state_t.h"
#include "problem_gen.h"
#include "test_util.h"

extern void *__libc_malloc(size_t);
extern void *__libc_calloc(size_t, size_t);
extern void *__libc_realloc(void *, size_t);
extern void *__libc_memalign(size_t, size_t);

static volatile int counting;
static volatile long allocations;

void *malloc(size_t n) { if (counting) allocations++; return __libc_malloc(n); }
void *calloc(size_t a, size_t b) { if (counting) allocations++; return __libc_calloc(a, b); }
void *realloc(void *p, size_t n) { if (counting) allocations++; return __libc_realloc(p, n); }
int posix_memalign(void **p, size_t al, size_t n)
{
  if (counting) allocations++;
  *p = __libc_memalign(al, n);
  return *p ? 0 : 12;
}

START_TEST(solve_allocates_nothing)
{
  hf_robot robot;
  TU_Ak80Robot(&robot);
  robot.pyramid_facets = 8;
  fd_solver *solver = FD_Create();
  pg_rng rng;
  PG_Seed(&rng, 5);
  fd_problem problems[300];
  for (int i = 0; i < 300; i++)
    while (PG_Random(&rng, &robot, solver, (pg_kind)(i % 3), &problems[i]) != 0) {}
  problems[299].feet[0][0] = NAN;                 /* invalid */
  problems[298].feet[1][0] += 2.0;                /* unreachable */
  problems[297].load[2] = 400.0;                  /* infeasible */
  const hf_method methods[3] = {HF_METHOD_REDUCED, HF_METHOD_QP, HF_METHOD_AUTO};
  hf_robot torque = robot;   /* the torque-weighted objective with p from leg weight */
  torque.weights = HF_WEIGHTS_TORQUE;
  torque.femur_mass = 0.3;
  torque.tibia_mass = 0.2;
  long solved = 0;
  counting = 1;
  allocations = 0;
  for (int w = 0; w < 2; w++)
    for (int m = 0; m < 3; m++)
      for (int i = 0; i < 300; i++) {
        fd_result r;
        FD_Solve(solver, w ? &torque : &robot, &problems[i], methods[m], &r);
        solved += r.status == FD_OK;
      }
  counting = 0;
  ck_assert_int_eq(allocations, 0);
  ck_assert_int_gt(solved, 800);
  /* the counter does count: */
  counting = 1;
  void *p = malloc(16);
  counting = 0;
  free(p);
  ck_assert_int_eq(allocations, 1);
  FD_Destroy(solver);
}
END_TEST

START_TEST(can_cycle_allocates_nothing)
{
  /* 18 MIT motors on 6 socketpair buses: encode, send, the peer echoes
   * replies, receive, decode; allocations counted around the cycles only */
  int pairs[6][2];
  cant_bus *bus[6];
  motor_config cfg[18];
  motor_state st[18];
  char err[128];
  for (int b = 0; b < 6; b++) {
    ck_assert_int_eq(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, pairs[b]), 0);
    bus[b] = CANT_OpenFd(pairs[b][0], "pair", NULL, err, sizeof err);
    ck_assert_ptr_nonnull(bus[b]);
  }
  for (int i = 0; i < 18; i++) {
    cfg[i] = (motor_config){.node_id = (uint32_t)(i % 3 + 1), .mit = MOT_AK80_9};
    MOT_InitState(&st[i]);
  }
  long decoded = 0, bad = 0;
  /* no ck_assert inside the counted region: check's own bookkeeping allocates */
  counting = 1;
  allocations = 0;
  for (int cycle = 0; cycle < 200; cycle++) {
    for (int b = 0; b < 6; b++) {
      hf_can_frame out[3];
      for (int k = 0; k < 3; k++) {
        const motor_setpoint sp = {0.01 * cycle, 0, 10, 0.5, 1.0};
        MOT_DRIVER_MIT.encode(&cfg[3 * b + k], &st[3 * b + k], &sp, &out[k], 1, NULL);
      }
      bad += CANT_Send(bus[b], out, 3) != 3;
      /* the drive side: one 6-byte reply per command */
      char rec[16];
      while (read(pairs[b][1], rec, sizeof rec) == (int)sizeof rec) {
        rec[8 + 0] = (char)rec[0];        /* d0 = motor id (the command's id byte) */
        rec[0] = 0; rec[1] = 0; rec[2] = 0; rec[3] = 0;   /* reply id 0 */
        rec[4] = 6;
        bad += write(pairs[b][1], rec, sizeof rec) != (int)sizeof rec;
      }
      hf_can_frame in[8];
      const int n = CANT_Receive(bus[b], in, NULL, 8);
      for (int r = 0; r < n; r++)
        for (int k = 0; k < 3; k++) {
          motor_feedback fb;
          decoded += MOT_DRIVER_MIT.decode(&cfg[3 * b + k], &st[3 * b + k], &in[r], cycle, &fb) == 1;
        }
    }
  }
  counting = 0;
  ck_assert_int_eq(allocations, 0);
  ck_assert_int_eq(bad, 0);
  ck_assert_int_eq(decoded, 200 * 18);
  for (int b = 0; b < 6; b++) {
    CANT_Close(bus[b]);
    close(pairs[b][1]);
  }
}
END_TEST

/* The daemon's tick: a body state decoded and checked, replies read, the
 * tick (IK, forces, setpoints, encode), frames sent, messages and status
 * filled; over 6 socketpair buses, 300 ticks through RUNNING, a phase with
 * unloading legs, infeasible input and SAFE. */
static controller *tick_ctl;
static ctl_output tick_out;
static ctl_status_msg tick_status;
static hexforce_force_distribution_t tick_forces;   /* marshalled every tick, as hexforced does */
static hexforce_joint_command_t tick_joints;
static char tick_text[4096];

START_TEST(daemon_tick_allocates_nothing)
{
  const char *cfgpath = HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml";
  hf_robot robot;
  jm_map map;
  hf_daemon_settings set;
  char err[256];
  ck_assert(RCFG_Load(cfgpath, &robot, err, sizeof err) == 0);
  ck_assert(RCFG_LoadJointMap(cfgpath, &map, err, sizeof err) == 0);
  DSET_SetDefaults(&set);
  set.auto_enable = 1;
  set.auto_recover = 1;
  tick_ctl = CTL_Initialise(&robot, &map, &set, 0, err, sizeof err);
  ck_assert(tick_ctl != NULL);
  int fds[6], peer[6];
  for (int b = 0; b < 6; b++) {
    int sv[2];
    ck_assert_int_eq(socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, sv), 0);
    fds[b] = sv[0];
    peer[b] = sv[1];
  }
  mio *io = MIO_OpenFds(&map, fds, NULL, err, sizeof err);
  ck_assert_ptr_nonnull(io);
  hexforce_body_state_t m;
  memset(&m, 0, sizeof m);
  m.position[2] = 0.35;
  m.orientation[0] = 1.0;
  for (int j = 0; j < 6; j++) {
    const double a = atan2(robot.leg[j].hip[1], robot.leg[j].hip[0]);
    m.feet[j][0] = robot.leg[j].hip[0] + 0.2 * cos(a);
    m.feet[j][1] = robot.leg[j].hip[1] + 0.2 * sin(a);
    m.mode[j] = 1;
  }
  m.delta = 1.0;
  m.load[2] = -250.0;
  uint8_t buf[1024];
  ctl_bus_health health[JM_MAX_BUSES];
  long bad = 0;
  counting = 1;
  allocations = 0;
  for (int k = 0; k < 300; k++) {
    const double now = 1.0 + k * 0.002;
    m.seq = k + 1;
    m.load[2] = (k >= 200 && k < 230) ? -5000.0 : -250.0;       /* infeasible, then SAFE */
    for (int j = 0; j < 3; j++)
      m.mode[j] = (k >= 100 && k < 150) ? 2 : 1;                  /* unloading legs */
    m.delta = k >= 100 && k < 150 ? 1.0 - (k - 100) / 50.0 : 1.0;
    const int n = hexforce_body_state_t_encode(buf, 0, sizeof buf, &m);
    LMS_BodyState(tick_ctl, buf, n, now);
    MIO_Receive(io, tick_ctl, now);
    MIO_Health(io, health);
    CTL_Tick(tick_ctl, now, health, &tick_out);
    bad += MIO_Send(io, &tick_out) <= 0;
    CTL_DescribeForces(tick_ctl);
    LMS_Forces(CTL_ForcesMessage(tick_ctl), &tick_forces);
    LMS_JointCommand(CTL_JointCommandMessage(tick_ctl), &tick_joints);
    if (k % 50 == 0)
      CTL_FillStatus(tick_ctl, now, &tick_status, tick_text, sizeof tick_text);
    char line[512];
    while (CTL_PopEvent(tick_ctl, line, sizeof line) >= 0) {
    }
    /* the drive side: answer nothing, drop what came */
    for (int b = 0; b < 6; b++) {
      char rec[16];
      while (read(peer[b], rec, sizeof rec) > 0) {
      }
    }
  }
  counting = 0;
  ck_assert_int_eq(allocations, 0);
  ck_assert_int_eq(bad, 0);
  ck_assert_int_gt(CTL_Counters(tick_ctl)->infeasible_ticks, 20);
  MIO_Close(io);
  for (int b = 0; b < 6; b++)
    close(peer[b]);
  CTL_Finalise(tick_ctl);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("noalloc");
  TCase *tc = tcase_create("core");
  tcase_set_timeout(tc, 120);
  tcase_add_test(tc, solve_allocates_nothing);
  tcase_add_test(tc, can_cycle_allocates_nothing);
  tcase_add_test(tc, daemon_tick_allocates_nothing);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
