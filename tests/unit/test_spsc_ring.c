/* test_spsc_ring.c: the single-producer single-consumer ring (order, full,
 * wrap-around, two threads) and the LCM thread that feeds the loop through
 * it (memq: published on the thread's own LCM, handled by it, taken by
 * the "loop" here). */
#include <check.h>
#include <math.h>
#include <pthread.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdint.h>
#include <string.h>
#include <time.h>

#include "config/robot_config.h"
#include "daemon/core/command_gate.h"
#include "daemon/core/controller.h"
#include "daemon/core/spsc_ring.h"
#include "daemon/io/input_threads.h"
#include "hexforce_body_state_t.h"
#include "hexforce_command_t.h"

#define CONFIG HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml"

START_TEST(ring_order_full_and_wrap)
{
  spsc_ring r;
  _Alignas(16) unsigned char storage[SPR_STORAGE(sizeof(int), 4)];
  ck_assert_int_eq(SPR_Init(&r, storage, sizeof(int), 3), -1);   /* not a power of two */
  ck_assert_int_eq(SPR_Init(&r, storage, sizeof(int), 4), 0);
  size_t len;
  ck_assert_ptr_null(SPR_Peek(&r, &len));
  int next_in = 0, next_out = 0;
  for (int round = 0; round < 10; round++) {   /* past the unsigned indices' first wrap of the mask */
    int *slot;
    while ((slot = SPR_Claim(&r)) != NULL) {
      *slot = next_in++;
      SPR_Publish(&r, sizeof *slot);
    }
    ck_assert_uint_eq(SPR_Pending(&r), 4);   /* full: the fifth claim refused */
    for (int k = 0; k < 3; k++) {
      const int *v = SPR_Peek(&r, &len);
      ck_assert_ptr_nonnull(v);
      ck_assert_uint_eq(len, sizeof(int));
      ck_assert_int_eq(*v, next_out++);
      SPR_Release(&r);
    }
  }
  ck_assert_uint_eq(SPR_Pending(&r), 1);
}
END_TEST

/* Two threads, 200,000 items through 8 slots: every one arrives, in
 * order, with its payload intact. A side that waits yields: on a loaded
 * machine (a mutation run at nice 19 beside a CI run) pure spinning took
 * over the test's 60 s, each thread burning its slice while the other
 * was off the CPU. */
#define ITEMS 200000
static spsc_ring shared;
static _Alignas(16) unsigned char shared_storage[SPR_STORAGE(2 * sizeof(uint64_t), 8)];

static void *produce(void *arg)
{
  (void)arg;
  for (uint64_t k = 0; k < ITEMS; k++) {
    uint64_t *slot;
    while ((slot = SPR_Claim(&shared)) == NULL)
      sched_yield();   /* the consumer may not be running: a loaded machine */
    slot[0] = k;
    slot[1] = ~k;
    SPR_Publish(&shared, 2 * sizeof(uint64_t));
  }
  return NULL;
}

START_TEST(ring_between_two_threads)
{
  ck_assert_int_eq(SPR_Init(&shared, shared_storage, 2 * sizeof(uint64_t), 8), 0);
  pthread_t th;
  ck_assert_int_eq(pthread_create(&th, NULL, produce, NULL), 0);
  uint64_t expect = 0, torn = 0;
  while (expect < ITEMS) {
    size_t len;
    const uint64_t *v = SPR_Peek(&shared, &len);
    if (!v) {
      sched_yield();
      continue;
    }
    ck_assert_uint_eq(v[0], expect);
    torn += v[1] != ~expect;
    expect++;
    SPR_Release(&shared);
  }
  pthread_join(th, NULL);
  ck_assert_uint_eq(torn, 0);
  ck_assert_uint_eq(SPR_Pending(&shared), 0);
}
END_TEST

/* --- the LCM thread ----------------------------------------------------- */

static hf_robot robot;
static jm_map map;
static hf_daemon_settings set;

static double now_s(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Takes from t into c until `want` items arrived or 5 s passed. */
static int take_until(ith *t, controller *c, int want)
{
  int got = 0;
  const double end = now_s() + 5.0;
  while (got < want && now_s() < end) {
    got += ITH_Take(t, c);
    const struct timespec pause = {0, 1000000L};
    nanosleep(&pause, NULL);
  }
  return got;
}

static void publish_body(ith *t, int64_t seq)
{
  /* standing on six feet, as tests/unit/test_controller.c's */
  hexforce_body_state_t m;
  memset(&m, 0, sizeof m);
  m.seq = seq;
  m.position[2] = 0.35;
  m.orientation[0] = 1.0;
  for (int j = 0; j < HF_LEGS; j++) {
    const double *h = robot.leg[j].hip;
    const double a = atan2(h[1], h[0]);
    m.feet[j][0] = h[0] + 0.2 * cos(a);
    m.feet[j][1] = h[1] + 0.2 * sin(a);
    m.mode[j] = HEXFORCE_BODY_STATE_T_STANCE;
  }
  m.delta = 1.0;
  m.load[2] = -250.0;
  uint8_t buf[2048];
  const int n = hexforce_body_state_t_encode(buf, 0, sizeof buf, &m);
  ck_assert_int_gt(n, 0);
  ck_assert_int_eq(LIO_PublishRaw(ITH_Lio(t), LIO_CH_BODY_STATE, buf, n), 0);
}

START_TEST(lcm_thread_feeds_the_loop)
{
  char err[256];
  ck_assert_msg(RCFG_Load(CONFIG, &robot, err, sizeof err) == 0, "%s", err);
  ck_assert_msg(RCFG_LoadJointMap(CONFIG, &map, err, sizeof err) == 0, "%s", err);
  DSET_SetDefaults(&set);
  controller *c = CTL_Initialise(&robot, &map, &set, 1, err, sizeof err);
  ck_assert_msg(c != NULL, "%s", err);
  cgt_gate *g = CGT_Initialise(0);
  ck_assert_ptr_nonnull(g);
  ith *t = ITH_Start("memq://", g, err, sizeof err);
  ck_assert_msg(t != NULL, "%s", err);
  /* body states and an ESTOP, published on the thread's LCM: taken by the
   * loop with their arrival time, the ESTOP pending for the next tick */
  for (int k = 1; k <= 3; k++)
    publish_body(t, k);
  hexforce_command_t cmd = {.command = HEXFORCE_COMMAND_T_ESTOP, .reason = (char *)"handoff"};
  uint8_t buf[256];
  const int n = hexforce_command_t_encode(buf, 0, sizeof buf, &cmd);
  ck_assert_int_eq(LIO_PublishRaw(ITH_Lio(t), LIO_CH_COMMAND, buf, n), 0);
  ck_assert_int_eq(take_until(t, c, 4), 4);
  ck_assert_int_eq(CTL_Counters(c)->inputs_received, 3);
  ck_assert_int_eq(CTL_Counters(c)->rejects[BODY_R_MALFORMED], 0);
  ck_assert_int_eq(CTL_Body(c)->seq, 3);
  ck_assert_int_eq(CTL_PendingCommand(c), SAF_CMD_ESTOP);
  ck_assert_int_eq(atomic_load(&CGT_Counters(g)->received), 1);
  /* an unsigned ENABLE: refused by the gate on its thread, never taken */
  cmd.command = HEXFORCE_COMMAND_T_ENABLE;
  const int n2 = hexforce_command_t_encode(buf, 0, sizeof buf, &cmd);
  ck_assert_int_eq(LIO_PublishRaw(ITH_Lio(t), LIO_CH_COMMAND, buf, n2), 0);
  const double end = now_s() + 5.0;
  while (atomic_load(&CGT_Counters(g)->unsigned_) < 1 && now_s() < end) {
  }
  ck_assert_int_eq(atomic_load(&CGT_Counters(g)->unsigned_), 1);
  ck_assert_int_eq(ITH_Take(t, c), 0);
  /* a loop that does not take: 16 body states kept, the rest dropped and
   * counted, and once taken, the newest of the kept is the one used */
  for (int k = 4; k < 4 + 20; k++)
    publish_body(t, k);
  const double end2 = now_s() + 5.0;
  while (ITH_Dropped(t) < 4 && now_s() < end2) {
  }
  ck_assert_uint_eq(ITH_Dropped(t), 4);
  ck_assert_int_eq(ITH_Take(t, c), 16);
  ck_assert_int_eq(CTL_Body(c)->seq, 19);
  ck_assert_int_eq(ITH_Failed(t), 0);
  ITH_Stop(t);
  CGT_Finalise(g);
  CTL_Finalise(c);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("handoff");
  TCase *tc = tcase_create("core");
  tcase_set_timeout(tc, 120);   /* on a loaded machine at nice 19: 30 s seen */
  tcase_add_test(tc, ring_order_full_and_wrap);
  tcase_add_test(tc, ring_between_two_threads);
  tcase_add_test(tc, lcm_thread_feeds_the_loop);
  suite_add_tcase(s, tc);
  SRunner *sr = srunner_create(s);
  srunner_run_all(sr, CK_NORMAL);
  const int failed = srunner_ntests_failed(sr);
  srunner_free(sr);
  return failed ? 1 : 0;
}
