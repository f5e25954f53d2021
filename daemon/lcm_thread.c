/* lcm_thread.c: LCM and the command gate off the loop thread
 * (daemon/lcm_thread.h). */
#define _GNU_SOURCE   /* pthread_setname_np */
#include "daemon/lcm_thread.h"

#include <errno.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "daemon/handoff.h"
#include "daemon/system.h"

#define LTH_BODY_SLOT 2048        /* body_state_t encodes to 1.1 kB */
#define LTH_BODY_SLOTS 16
#define LTH_COMMAND_SLOTS 16
#define LTH_POLL_MS 50            /* how soon LTH_Stop is heard */
#define LTH_STACK (256 * 1024)    /* locked with the rest under mlockall: kept small */
#define LTH_JOIN_S 2              /* how long LTH_Stop waits for the thread */

typedef struct {
  double received;              /* SYS_Now() on arrival */
  int len;                      /* -1: larger than a slot (the controller counts it malformed) */
  unsigned char data[LTH_BODY_SLOT];
} lth_body;

struct lth {
  lio *lcm;
  cgt_gate *gate;
  pthread_t thread;
  int started;
  _Atomic int stop;
  _Atomic int failed;
  _Atomic uint64_t dropped;
  uint64_t dropped_logged;
  double dropped_log_time;
  hof_ring bodies, commands;
  _Alignas(16) unsigned char body_storage[HOF_STORAGE(sizeof(lth_body), LTH_BODY_SLOTS)];
  _Alignas(16) unsigned char command_storage[HOF_STORAGE(sizeof(cgt_command), LTH_COMMAND_SLOTS)];
};

static void on_body_state(void *user, const void *data, int len)
{
  lth *t = user;
  lth_body *b = HOF_Claim(&t->bodies);
  if (!b) {
    atomic_fetch_add_explicit(&t->dropped, 1, memory_order_relaxed);
    return;
  }
  b->received = SYS_Now();
  b->len = len >= 0 && len <= LTH_BODY_SLOT ? len : -1;
  if (b->len > 0)
    memcpy(b->data, data, (size_t)b->len);
  HOF_Publish(&t->bodies, sizeof *b);
}

static void pause_ms(long ms)
{
  const struct timespec ts = {0, ms * 1000000L};
  nanosleep(&ts, NULL);
}

static void log_gate(lth *t)
{
  char line[256];
  int level;
  while ((level = CGT_NextLog(t->gate, line, sizeof line)) >= 0)
    SYS_Log((sys_level)level, "%s", line);
}

static void on_command(void *user, const void *data, int len)
{
  lth *t = user;
  cgt_command cmd;
  const int through = CGT_Packet(t->gate, data, len, SYS_Now(), &cmd);
  log_gate(t);
  if (!through)
    return;
  /* a command is never dropped: wait for the loop to take the ones ahead */
  cgt_command *slot;
  while (!(slot = HOF_Claim(&t->commands)) && !atomic_load(&t->stop))
    pause_ms(1);
  if (slot) {
    *slot = cmd;
    HOF_Publish(&t->commands, sizeof cmd);
  }
  /* the e-stop acts at the loop's next wake, whatever the disk does now */
  if (cmd.command == SAF_CMD_ESTOP) {
    CGT_RecordEstop(t->gate, SYS_Now());
    log_gate(t);
  }
}

/* Body states dropped since the last report, once a second at most. */
static void report_drops(lth *t)
{
  const uint64_t n = atomic_load_explicit(&t->dropped, memory_order_relaxed);
  const double now = SYS_Now();
  if (n == t->dropped_logged || now - t->dropped_log_time < 1.0)
    return;
  SYS_Log(SYS_WARNING, "%llu body state(s) dropped (%llu in all): the loop had not taken the "
          "%d before them", (unsigned long long)(n - t->dropped_logged), (unsigned long long)n,
          LTH_BODY_SLOTS);
  t->dropped_logged = n;
  t->dropped_log_time = now;
}

static void *run(void *arg)
{
  lth *t = arg;
  const int fd = LIO_Fd(t->lcm);
  while (!atomic_load(&t->stop)) {
    struct pollfd p = {fd, POLLIN, 0};
    const int r = poll(&p, 1, LTH_POLL_MS);
    if (r < 0 && errno != EINTR) {
      SYS_Log(SYS_ERR, "LCM: poll: %s", strerror(errno));
      atomic_store(&t->failed, 1);
      pause_ms(LTH_POLL_MS);
    } else if (r > 0 && LIO_Drain(t->lcm, 64) < 0) {
      if (!atomic_exchange(&t->failed, 1))
        SYS_Log(SYS_ERR, "LCM: lcm_handle failed: no more input; the watchdog goes unpetted");
      pause_ms(LTH_POLL_MS);
    }
    report_drops(t);
  }
  return NULL;
}

lth *LTH_Start(const char *url, cgt_gate *gate, char *err, size_t err_len)
{
  lth *t = calloc(1, sizeof *t);
  if (!t) {
    snprintf(err, err_len, "out of memory");
    return NULL;
  }
  t->gate = gate;
  HOF_Init(&t->bodies, t->body_storage, sizeof(lth_body), LTH_BODY_SLOTS);
  HOF_Init(&t->commands, t->command_storage, sizeof(cgt_command), LTH_COMMAND_SLOTS);
  const lio_handlers h = {on_body_state, on_command};
  t->lcm = LIO_Open(url, &h, t, err, err_len);
  if (!t->lcm) {
    free(t);
    return NULL;
  }
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, LTH_STACK);
  /* signals are the loop thread's: the helper threads block them */
  sigset_t all, old;
  sigfillset(&all);
  pthread_sigmask(SIG_BLOCK, &all, &old);
  const int rc = pthread_create(&t->thread, &attr, run, t);
  pthread_sigmask(SIG_SETMASK, &old, NULL);
  pthread_attr_destroy(&attr);
  if (rc != 0) {
    snprintf(err, err_len, "LCM thread: %s", strerror(rc));
    LIO_Close(t->lcm);
    free(t);
    return NULL;
  }
  pthread_setname_np(t->thread, "hexforced-lcm");
  t->started = 1;
  return t;
}

void LTH_Stop(lth *t)
{
  if (!t)
    return;
  atomic_store(&t->stop, 1);
  if (t->started) {
    /* a thread stuck in the state file's write (a hung disk) must not hang
     * the shutdown: the process exits without it */
    struct timespec until;
    clock_gettime(CLOCK_REALTIME, &until);
    until.tv_sec += LTH_JOIN_S;
    const int rc = pthread_timedjoin_np(t->thread, NULL, &until);
    if (rc != 0) {
      SYS_Log(SYS_ERR, "LCM thread did not stop within %d s (%s): a state file write still "
              "waiting on its disk? exiting without it", LTH_JOIN_S, strerror(rc));
      return;   /* t and LCM stay: the thread may still use them */
    }
  }
  LIO_Close(t->lcm);
  free(t);
}

int LTH_Take(lth *t, controller *c)
{
  int n = 0;
  size_t len;
  const lth_body *b;
  while ((b = HOF_Peek(&t->bodies, &len)) != NULL) {
    CTL_BodyState(c, b->data, b->len, b->received);
    HOF_Release(&t->bodies);
    n++;
  }
  const cgt_command *cmd;
  while ((cmd = HOF_Peek(&t->commands, &len)) != NULL) {
    CTL_Accept(c, cmd);
    CGT_Taken(t->gate, cmd->seq);
    HOF_Release(&t->commands);
    n++;
  }
  return n;
}

lio *LTH_Lio(lth *t)
{
  return t->lcm;
}

int LTH_Failed(lth *t)
{
  return atomic_load_explicit(&t->failed, memory_order_relaxed);
}

uint64_t LTH_Dropped(lth *t)
{
  return atomic_load_explicit(&t->dropped, memory_order_relaxed);
}
