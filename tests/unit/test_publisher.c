/* test_publisher.c: the loop's LCM messages from the publisher thread
 * (daemon/io/publisher.h), published through LCM's log provider
 * (file://...?mode=w) and read back as an LCM log: every message, in the
 * order queued, on its channel, as encoded; a message too large for a
 * slot dropped and counted; and, with the publisher stuck in a write (the
 * log is a FIFO nobody reads, as a sendto on a full socket buffer would
 * be), the loop's side never waits: the ring fills, the rest are dropped
 * and counted, and once the FIFO is read every message queued is either
 * published or counted. */
#include <check.h>
#include <errno.h>
#include <fcntl.h>
#include <lcm/lcm.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "daemon/io/lcm_io.h"
#include "daemon/io/publisher.h"

static char dir[] = "/tmp/hexforce-pub-XXXXXX";

static void make_dir(void)
{
  ck_assert_ptr_nonnull(mkdtemp(dir));
}

static void remove_dir(void)
{
  char cmd[128];
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
  ck_assert_int_eq(system(cmd), 0);
  strcpy(dir, "/tmp/hexforce-pub-XXXXXX");
}

static lio *open_log(const char *path)
{
  char url[512], err[256];
  snprintf(url, sizeof url, "file://%s?mode=w", path);
  lio *l = LIO_Open(url, NULL, NULL, err, sizeof err);
  ck_assert_msg(l != NULL, "%s: %s", url, err);
  return l;
}

static hexforce_status_t status(int64_t utime, char *reason)
{
  hexforce_status_t st;
  memset(&st, 0, sizeof st);
  st.utime = utime;
  st.reason = reason;
  return st;
}

/* The events of the LCM log at path, their channels in ch[], their status
 * utimes (-1 for other channels) in utime[]; returns how many. */
static int read_log(const char *path, char ch[][32], int64_t *utime, int max)
{
  lcm_eventlog_t *log = lcm_eventlog_create(path, "r");
  ck_assert_ptr_nonnull(log);
  int n = 0;
  lcm_eventlog_event_t *ev;
  while ((ev = lcm_eventlog_read_next_event(log)) != NULL && n < max) {
    snprintf(ch[n], sizeof ch[n], "%s", ev->channel);
    utime[n] = -1;
    if (!strcmp(ev->channel, LIO_CH_STATUS)) {
      hexforce_status_t st;
      ck_assert_int_ge(hexforce_status_t_decode(ev->data, 0, (int)ev->datalen, &st), 0);
      utime[n] = st.utime;
      hexforce_status_t_decode_cleanup(&st);
    }
    lcm_eventlog_free_event(ev);
    n++;
  }
  lcm_eventlog_destroy(log);
  return n;
}

static double now_s(void)
{
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + t.tv_nsec * 1e-9;
}

/* Waits (10 s at most) for the publisher to have published all it has. */
static void wait_drained(pub *p)
{
  PUB_Wake(p);
  const double end = now_s() + 10;
  while (PUB_Queued(p) > 0 && now_s() < end) {
    const struct timespec pause = {0, 1000000};
    nanosleep(&pause, NULL);
  }
  ck_assert_uint_eq(PUB_Queued(p), 0);
}

START_TEST(every_message_in_order_on_its_channel)
{
  make_dir();
  char path[512], err[256];
  snprintf(path, sizeof path, "%s/out.lcmlog", dir);
  lio *l = open_log(path);
  pub *p = PUB_Start(l, err, sizeof err);
  ck_assert_msg(p != NULL, "%s", err);
  hexforce_joint_command_t jc;
  hexforce_force_distribution_t fd;
  hexforce_joint_state_t js;
  memset(&jc, 0, sizeof jc);
  memset(&fd, 0, sizeof fd);
  memset(&js, 0, sizeof js);
  fd.reason = (char *)"";
  char reason[] = "a reason";
  for (int k = 0; k < 50; k++) {
    hexforce_status_t st = status(1000 + k, reason);
    ck_assert_int_eq(PUB_JointCommand(p, &jc), 0);
    ck_assert_int_eq(PUB_Forces(p, &fd), 0);
    ck_assert_int_eq(PUB_JointState(p, &js), 0);
    ck_assert_int_eq(PUB_Status(p, &st), 0);
    if (k % 10 == 9)
      wait_drained(p);   /* 40 at a time: a ring's worth never queued at once */
  }
  /* too large for a slot: dropped and counted, nothing published */
  char *huge = malloc(PUB_STATUS_BYTES + 1);
  memset(huge, 'x', PUB_STATUS_BYTES);
  huge[PUB_STATUS_BYTES] = '\0';
  hexforce_status_t big = status(99, huge);
  ck_assert_int_eq(PUB_Status(p, &big), -1);
  ck_assert_uint_eq(PUB_Dropped(p), 1);
  free(huge);
  /* the last status, queued just before the stop, still goes out */
  hexforce_status_t last = status(2000, reason);
  ck_assert_int_eq(PUB_Status(p, &last), 0);
  ck_assert_int_eq(PUB_Stop(p), 0);
  LIO_Close(l);

  static char ch[256][32];
  int64_t utime[256];
  const int n = read_log(path, ch, utime, 256);
  ck_assert_int_eq(n, 201);
  /* the tick's messages in the order queued, and the statuses in theirs
   * (two rings: a status may go out before the last tick messages queued
   * ahead of it, never before the tick that made it) */
  const char *order[] = {LIO_CH_JOINT_COMMAND, LIO_CH_FORCES, LIO_CH_JOINT_STATE};
  int ticks = 0, statuses = 0;
  for (int i = 0; i < n; i++) {
    if (!strcmp(ch[i], LIO_CH_STATUS)) {
      ck_assert_int_eq(utime[i], statuses < 50 ? 1000 + statuses : 2000);
      statuses++;
    } else {
      ck_assert_str_eq(ch[i], order[ticks % 3]);
      ticks++;
    }
  }
  ck_assert_int_eq(ticks, 150);
  ck_assert_int_eq(statuses, 51);
  remove_dir();
}
END_TEST

START_TEST(a_stuck_publisher_never_holds_the_loop)
{
  make_dir();
  char fifo[512], err[256];
  snprintf(fifo, sizeof fifo, "%s/stuck.fifo", dir);
  ck_assert_int_eq(mkfifo(fifo, 0600), 0);
  /* the reader's end open (so that the writer's open does not wait), and
   * not read: the publisher's writes block once the pipe is full */
  const int rd = open(fifo, O_RDONLY | O_NONBLOCK);
  ck_assert_int_ge(rd, 0);
  lio *l = open_log(fifo);
  pub *p = PUB_Start(l, err, sizeof err);
  ck_assert_msg(p != NULL, "%s", err);

  char reason[] = "stuck";
  int queued = 0, refused = 0;
  double slowest = 0;
  /* a pipe holds 64 KiB, a status takes a few hundred bytes: within some
   * thousand statuses the publisher is stuck and the ring full */
  for (int k = 0; k < 20000 && refused < 10 * PUB_STATUS_SLOTS; k++) {
    hexforce_status_t st = status(k, reason);
    const double t = now_s();
    const int rc = PUB_Status(p, &st);
    const double took = now_s() - t;
    slowest = took > slowest ? took : slowest;
    PUB_Wake(p);
    if (rc == 0)
      queued++;
    else
      refused++;
    if (k % 64 == 0) {
      const struct timespec pause = {0, 200000};   /* the publisher gets the CPU to fill the pipe */
      nanosleep(&pause, NULL);
    }
  }
  ck_assert_msg(refused >= 10 * PUB_STATUS_SLOTS, "the ring never filled: %d refused", refused);
  ck_assert_uint_eq(PUB_Dropped(p), (unsigned long)refused);
  /* a refusal is a check of two indices: never a wait on the stuck write
   * (a bound far above any claim, far below the period it would block) */
  ck_assert_msg(slowest < 0.5, "a queue call took %.3f s", slowest);

  /* the FIFO read to the end: the publisher goes on, and at its stop every
   * message queued has gone out */
  char copy[512];
  snprintf(copy, sizeof copy, "%s/copy.lcmlog", dir);
  FILE *out = fopen(copy, "wb");
  ck_assert_ptr_nonnull(out);
  /* read until the publisher has drained (the pipe quiet), then stop it:
   * what it still has (at most a ring, under the pipe's 64 KiB) fits */
  char buf[65536];
  ssize_t got;
  const int flags = fcntl(rd, F_GETFL);
  ck_assert_int_eq(fcntl(rd, F_SETFL, flags | O_NONBLOCK), 0);
  double quiet_since = now_s();
  const double give_up = now_s() + 60;
  while (now_s() < give_up) {
    got = read(rd, buf, sizeof buf);
    if (got > 0) {
      ck_assert_uint_eq(fwrite(buf, 1, (size_t)got, out), (size_t)got);
      quiet_since = now_s();
    } else if (now_s() - quiet_since > 0.5) {
      break;
    } else {
      const struct timespec pause = {0, 1000000};
      nanosleep(&pause, NULL);
    }
  }
  ck_assert_int_eq(PUB_Stop(p), 0);
  LIO_Close(l);   /* flushes and closes the writer's end */
  ck_assert_int_eq(fcntl(rd, F_SETFL, flags), 0);
  while ((got = read(rd, buf, sizeof buf)) > 0)
    ck_assert_uint_eq(fwrite(buf, 1, (size_t)got, out), (size_t)got);
  fclose(out);
  close(rd);

  static char ch[25000][32];
  static int64_t utime[25000];
  const int n = read_log(copy, ch, utime, 25000);
  ck_assert_int_eq(n, queued);
  for (int i = 1; i < n; i++)
    ck_assert_int_gt(utime[i], utime[i - 1]);   /* in the order queued */
  remove_dir();
}
END_TEST

/* The largest messages the daemon makes fit their rings' slots: 18 joints,
 * the forces' longest reason (controller's forces_reason, 160), a status
 * whose strings fill the daemon's 4 KiB text and with 8 buses. */
START_TEST(the_largest_messages_fit_a_slot)
{
  hexforce_joint_command_t jc;
  hexforce_force_distribution_t fd;
  hexforce_joint_state_t js;
  memset(&jc, 0, sizeof jc);
  memset(&fd, 0, sizeof fd);
  memset(&js, 0, sizeof js);
  char reason[160], text[4096];
  memset(reason, 'r', sizeof reason - 1);
  reason[sizeof reason - 1] = '\0';
  fd.reason = reason;
  ck_assert_int_le(hexforce_joint_command_t_encoded_size(&jc), PUB_TICK_BYTES - 8);
  ck_assert_int_le(hexforce_force_distribution_t_encoded_size(&fd), PUB_TICK_BYTES - 8);
  ck_assert_int_le(hexforce_joint_state_t_encoded_size(&js), PUB_TICK_BYTES - 8);
  memset(text, 't', sizeof text - 1);
  text[sizeof text - 1] = '\0';
  hexforce_status_t st = status(1, text);
  char *names[8] = {"can0", "can1", "can2", "can3", "can4", "can5", "can6", "can7"};
  int64_t zeros[16] = {0};
  double dzeros[8] = {0};
  st.ninterfaces = 8;
  st.ifname = names;
  st.tx_frames = st.tx_dropped = st.rx_frames = st.error_frames = zeros;
  st.bus_off = st.error_passive = st.unknown_frames = zeros;
  st.bus_load = dzeros;
  char reject[] = "a body-state reject reason";   /* longer than any (body_input.h) */
  char *rejects[16];
  for (int i = 0; i < 16; i++)
    rejects[i] = reject;
  st.nrejects = 16;
  st.reject_reason = rejects;
  st.reject_count = zeros;
  ck_assert_int_le(hexforce_status_t_encoded_size(&st), PUB_STATUS_BYTES - 8);
}
END_TEST

START_TEST(start_refuses_bad_arguments)
{
  char err[256];
  ck_assert_ptr_null(PUB_Start(NULL, err, sizeof err));
  ck_assert_ptr_nonnull(strstr(err, "publisher"));
  ck_assert_int_eq(PUB_Stop(NULL), 0);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("publisher");
  TCase *tc = tcase_create("publisher");
  tcase_set_timeout(tc, 120);
  tcase_add_test(tc, every_message_in_order_on_its_channel);
  tcase_add_test(tc, a_stuck_publisher_never_holds_the_loop);
  tcase_add_test(tc, the_largest_messages_fit_a_slot);
  tcase_add_test(tc, start_refuses_bad_arguments);
  suite_add_tcase(s, tc);
  SRunner *sr = srunner_create(s);
  srunner_run_all(sr, CK_NORMAL);
  const int failed = srunner_ntests_failed(sr);
  srunner_free(sr);
  return failed ? 1 : 0;
}
