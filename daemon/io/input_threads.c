/* input_threads.c: LCM and the command gate off the loop thread
 * (daemon/io/input_threads.h). */
#include "daemon/io/input_threads.h"

#include <errno.h>
#include <poll.h>
#include <pthread.h>
#include <semaphore.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli/clock.h"
#include "daemon/core/spsc_ring.h"
#include "daemon/io/helper_thread.h"
#include "daemon/io/lcm_marshal.h"
#include "daemon/io/system.h"

#define ITH_BODY_SLOT 2048        /* body_state_t encodes to 1.1 kB */
#define ITH_BODY_SLOTS 16
#define ITH_COMMAND_SLOTS 16
#define ITH_PACKET_SLOT 1024      /* a command_t packet: 100-odd bytes */
#define ITH_PACKET_SLOTS 16
#define ITH_POLL_MS 50            /* how soon ITH_Stop is heard */
#define ITH_STACK (256 * 1024)    /* locked with the rest under mlockall: kept small */
#define ITH_JOIN_S 2              /* how long ITH_Stop waits for the thread */

typedef struct {
  double received;              /* CLK_MonoS() on arrival */
  int len;                      /* -1: larger than a slot (the controller counts it malformed) */
  unsigned char data[ITH_BODY_SLOT];
} lth_body;

typedef struct {
  int len;                      /* -1: larger than a slot (the gate counts it malformed) */
  unsigned char data[ITH_PACKET_SLOT];
} lth_packet;

/* Two threads: the LCM thread receives (body states into `bodies` for the
 * loop, command packets into `packets` for the gate thread), and the gate
 * thread passes each packet through the command gate, whose state file
 * write may wait on the disk, and hands what it lets through to the loop
 * (`commands`). So a slow disk holds back commands, never body states. */
struct ith {
  lio *lcm;
  cgt_gate *gate;
  hth_thread lcm_helper, gate_helper;
  sem_t wake;                   /* a packet for the gate thread */
  _Atomic int failed;
  _Atomic uint64_t dropped, commands_dropped;
  uint64_t dropped_logged, commands_dropped_logged;
  double dropped_log_time;
  spsc_ring bodies, packets, commands;
  _Alignas(16) unsigned char body_storage[SPR_STORAGE(sizeof(lth_body), ITH_BODY_SLOTS)];
  _Alignas(16) unsigned char packet_storage[SPR_STORAGE(sizeof(lth_packet), ITH_PACKET_SLOTS)];
  _Alignas(16) unsigned char command_storage[SPR_STORAGE(sizeof(cgt_command), ITH_COMMAND_SLOTS)];
};

static void on_body_state(void *user, const void *data, int len)
{
  ith *t = user;
  lth_body *b = SPR_Claim(&t->bodies);
  if (!b) {
    atomic_fetch_add_explicit(&t->dropped, 1, memory_order_relaxed);
    return;
  }
  b->received = CLK_MonoS();
  b->len = len >= 0 && len <= ITH_BODY_SLOT ? len : -1;
  if (b->len > 0)
    memcpy(b->data, data, (size_t)b->len);
  SPR_Publish(&t->bodies, sizeof *b);
}

static void pause_ms(long ms)
{
  const struct timespec ts = {0, ms * 1000000L};
  nanosleep(&ts, NULL);
}

static void log_gate(ith *t)
{
  char line[256];
  int level;
  while ((level = CGT_NextLog(t->gate, line, sizeof line)) >= 0)
    SYS_Log((sys_level)level, "%s", line);
}

/* The LCM thread: the packet to the gate thread, never waiting (16
 * commands not yet through the gate: a disk that hangs; counted, logged). */
static void on_command(void *user, const void *data, int len)
{
  ith *t = user;
  lth_packet *p = SPR_Claim(&t->packets);
  if (!p) {
    atomic_fetch_add_explicit(&t->commands_dropped, 1, memory_order_relaxed);
    return;
  }
  p->len = len >= 0 && len <= ITH_PACKET_SLOT ? len : -1;
  if (p->len > 0)
    memcpy(p->data, data, (size_t)p->len);
  SPR_Publish(&t->packets, sizeof *p);
  sem_post(&t->wake);
}

/* The gate thread: one packet through the gate, and to the loop. */
static void pass_command(ith *t, const lth_packet *p)
{
  cgt_command cmd;
  const int through = LMS_Command(t->gate, p->data, p->len, CLK_MonoS(), &cmd);
  log_gate(t);
  if (!through)
    return;
  /* a command is never dropped: wait for the loop to take the ones ahead */
  cgt_command *slot;
  while (!(slot = SPR_Claim(&t->commands)) && !HTH_Stopping(&t->gate_helper))
    pause_ms(1);
  if (slot) {
    *slot = cmd;
    SPR_Publish(&t->commands, sizeof cmd);
  }
  /* the e-stop acts at the loop's next wake, whatever the disk does now */
  if (cmd.command == SAF_CMD_ESTOP) {
    CGT_RecordEstop(t->gate, CLK_MonoS());
    log_gate(t);
  }
}

static void *run_gate(void *arg)
{
  ith *t = arg;
  while (!HTH_Stopping(&t->gate_helper)) {
    const struct timespec until = CLK_RealDeadline(ITH_POLL_MS);
    sem_timedwait(&t->wake, &until);
    size_t len;
    const lth_packet *p;
    while ((p = SPR_Peek(&t->packets, &len)) != NULL && !HTH_Stopping(&t->gate_helper)) {
      pass_command(t, p);
      SPR_Release(&t->packets);
    }
  }
  return NULL;
}

/* Body states and commands dropped since the last report, once a second
 * at most. */
static void report_drops(ith *t)
{
  const uint64_t n = atomic_load_explicit(&t->dropped, memory_order_relaxed);
  const uint64_t c = atomic_load_explicit(&t->commands_dropped, memory_order_relaxed);
  const double now = CLK_MonoS();
  if ((n == t->dropped_logged && c == t->commands_dropped_logged) || now - t->dropped_log_time < 1.0)
    return;
  if (n != t->dropped_logged)
    SYS_Log(SYS_WARNING, "%llu body state(s) dropped (%llu in all): the loop had not taken the "
            "%d before them", (unsigned long long)(n - t->dropped_logged), (unsigned long long)n,
            ITH_BODY_SLOTS);
  if (c != t->commands_dropped_logged)
    SYS_Log(SYS_ERR, "%llu command(s) dropped (%llu in all): %d were still waiting for the command "
            "gate (its state file write waiting on the disk?); an operator's tool says it was not "
            "confirmed", (unsigned long long)(c - t->commands_dropped_logged), (unsigned long long)c,
            ITH_PACKET_SLOTS);
  t->dropped_logged = n;
  t->commands_dropped_logged = c;
  t->dropped_log_time = now;
}

static void *run(void *arg)
{
  ith *t = arg;
  const int fd = LIO_Fd(t->lcm);
  while (!HTH_Stopping(&t->lcm_helper)) {
    struct pollfd p = {fd, POLLIN, 0};
    const int r = poll(&p, 1, ITH_POLL_MS);
    if (r < 0 && errno != EINTR) {
      SYS_Log(SYS_ERR, "LCM: poll: %s", strerror(errno));
      atomic_store(&t->failed, 1);
      pause_ms(ITH_POLL_MS);
    } else if (r > 0 && LIO_Drain(t->lcm, 64) < 0) {
      if (!atomic_exchange(&t->failed, 1))
        SYS_Log(SYS_ERR, "LCM: lcm_handle failed: no more input; the watchdog goes unpetted");
      pause_ms(ITH_POLL_MS);
    }
    report_drops(t);
  }
  return NULL;
}

ith *ITH_Start(const char *url, cgt_gate *gate, char *err, size_t err_len)
{
  ith *t = calloc(1, sizeof *t);
  if (!t) {
    snprintf(err, err_len, "out of memory");
    return NULL;
  }
  t->gate = gate;
  SPR_Init(&t->bodies, t->body_storage, sizeof(lth_body), ITH_BODY_SLOTS);
  SPR_Init(&t->packets, t->packet_storage, sizeof(lth_packet), ITH_PACKET_SLOTS);
  SPR_Init(&t->commands, t->command_storage, sizeof(cgt_command), ITH_COMMAND_SLOTS);
  if (sem_init(&t->wake, 0, 0) != 0) {
    snprintf(err, err_len, "LCM thread: sem_init: %s", strerror(errno));
    free(t);
    return NULL;
  }
  const lio_handlers h = {on_body_state, on_command};
  t->lcm = LIO_Open(url, &h, t, err, err_len);
  if (!t->lcm) {
    sem_destroy(&t->wake);
    free(t);
    return NULL;
  }
  int rc = HTH_Launch(&t->gate_helper, "hexforced-gate", ITH_STACK, run_gate, t, &t->wake);
  if (rc == 0)
    rc = HTH_Launch(&t->lcm_helper, "hexforced-lcm", ITH_STACK, run, t, NULL);
  if (rc != 0) {
    snprintf(err, err_len, "LCM thread: %s", strerror(rc));
    HTH_Stop(&t->gate_helper, ITH_JOIN_S);
    LIO_Close(t->lcm);
    sem_destroy(&t->wake);
    free(t);
    return NULL;
  }
  return t;
}

int ITH_Stop(ith *t)
{
  if (!t)
    return 0;
  /* the LCM thread first: no packet comes for the gate after it */
  int rc = HTH_Stop(&t->lcm_helper, ITH_JOIN_S);
  if (rc != 0) {
    SYS_Log(SYS_ERR, "LCM thread did not stop within %d s (%s): exiting without it", ITH_JOIN_S,
            strerror(rc));
    return -1;   /* t and LCM stay: the threads may still use them */
  }
  /* a gate thread stuck in the state file's write (a hung disk) must not
   * hang the shutdown: the process exits without it */
  rc = HTH_Stop(&t->gate_helper, ITH_JOIN_S);
  if (rc != 0) {
    SYS_Log(SYS_ERR, "command gate thread did not stop within %d s (%s): a state file write still "
            "waiting on its disk? exiting without it", ITH_JOIN_S, strerror(rc));
    return -1;
  }
  LIO_Close(t->lcm);
  sem_destroy(&t->wake);
  free(t);
  return 0;
}

int ITH_Take(ith *t, controller *c)
{
  int n = 0;
  size_t len;
  const lth_body *b;
  while ((b = SPR_Peek(&t->bodies, &len)) != NULL) {
    LMS_BodyState(c, b->data, b->len, b->received);
    SPR_Release(&t->bodies);
    n++;
  }
  const cgt_command *cmd;
  while ((cmd = SPR_Peek(&t->commands, &len)) != NULL) {
    CTL_Accept(c, cmd);
    CGT_Taken(t->gate, cmd->seq);
    SPR_Release(&t->commands);
    n++;
  }
  return n;
}

lio *ITH_Lio(ith *t)
{
  return t->lcm;
}

int ITH_Failed(ith *t)
{
  return atomic_load_explicit(&t->failed, memory_order_relaxed);
}

uint64_t ITH_Dropped(ith *t)
{
  return atomic_load_explicit(&t->dropped, memory_order_relaxed);
}

