/* publisher.c: LCM publishing and sd_notify off the loop thread
 * (daemon/publisher.h). */
#define _GNU_SOURCE   /* pthread_setname_np */
#include "daemon/publisher.h"

#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "daemon/handoff.h"
#include "daemon/system.h"

#define PUB_SLOT (16 * 1024)   /* the status with every fault and reject named fits in 4 kB */
#define PUB_SLOTS 64           /* 0.1 s of every message at 500 Hz, publish_divisor 1, plus status */
#define PUB_STACK (256 * 1024)

typedef enum { PUB_K_JOINT_COMMAND, PUB_K_FORCES, PUB_K_JOINT_STATE, PUB_K_STATUS, PUB_K_NOTIFY } pub_kind;

static const char *const CHANNEL[] = {LIO_CH_JOINT_COMMAND, LIO_CH_FORCES, LIO_CH_JOINT_STATE,
                                      LIO_CH_STATUS, NULL};

typedef struct {
  pub_kind kind;
  int len;
  unsigned char data[PUB_SLOT];
} pub_message;

struct pub {
  lio *lcm;
  long period_ns;
  pthread_t thread;
  _Atomic int stop;
  _Atomic uint64_t dropped, sent;
  hof_ring ring;
  _Alignas(16) unsigned char storage[HOF_STORAGE(sizeof(pub_message), PUB_SLOTS)];
};

static void send_one(pub *p, const pub_message *m)
{
  if (m->kind == PUB_K_NOTIFY)
    SYS_Notify((const char *)m->data);
  else
    LIO_PublishRaw(p->lcm, CHANNEL[m->kind], m->data, m->len);
  atomic_fetch_add_explicit(&p->sent, 1, memory_order_relaxed);
}

static void send_queued(pub *p)
{
  size_t len;
  const pub_message *m;
  while ((m = HOF_Peek(&p->ring, &len)) != NULL) {
    send_one(p, m);
    HOF_Release(&p->ring);
  }
}

static void *run(void *arg)
{
  pub *p = arg;
  const struct timespec idle = {0, p->period_ns};
  while (!atomic_load(&p->stop)) {
    send_queued(p);
    nanosleep(&idle, NULL);
  }
  send_queued(p);
  return NULL;
}

pub *PUB_Start(lio *lcm, double period_s, char *err, size_t err_len)
{
  pub *p = calloc(1, sizeof *p);
  if (!p) {
    snprintf(err, err_len, "out of memory");
    return NULL;
  }
  p->lcm = lcm;
  const double s = period_s < 1e-3 ? 1e-3 : period_s > 20e-3 ? 20e-3 : period_s;
  p->period_ns = (long)(s * 1e9);
  HOF_Init(&p->ring, p->storage, sizeof(pub_message), PUB_SLOTS);
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, PUB_STACK);
  /* signals are the loop thread's: the helper threads block them */
  sigset_t all, old;
  sigfillset(&all);
  pthread_sigmask(SIG_BLOCK, &all, &old);
  const int rc = pthread_create(&p->thread, &attr, run, p);
  pthread_sigmask(SIG_SETMASK, &old, NULL);
  pthread_attr_destroy(&attr);
  if (rc != 0) {
    snprintf(err, err_len, "publisher thread: %s", strerror(rc));
    free(p);
    return NULL;
  }
  pthread_setname_np(p->thread, "hexforced-pub");
  return p;
}

void PUB_Stop(pub *p)
{
  if (!p)
    return;
  atomic_store(&p->stop, 1);
  pthread_join(p->thread, NULL);
  free(p);
}

/* A slot for `kind`, or NULL (counted as dropped). */
static pub_message *claim(pub *p, pub_kind kind)
{
  pub_message *m = HOF_Claim(&p->ring);
  if (!m) {
    atomic_fetch_add_explicit(&p->dropped, 1, memory_order_relaxed);
    return NULL;
  }
  m->kind = kind;
  return m;
}

static int commit(pub *p, pub_message *m, int len)
{
  if (len < 0) {   /* larger than a slot: not queued */
    atomic_fetch_add_explicit(&p->dropped, 1, memory_order_relaxed);
    return -1;
  }
  m->len = len;
  HOF_Publish(&p->ring, sizeof *m);
  return 0;
}

#define QUEUE(fn, type, kind)                                                 \
  int fn(pub *p, const type *msg)                                             \
  {                                                                           \
    pub_message *m = claim(p, kind);                                          \
    if (!m)                                                                   \
      return -1;                                                              \
    return commit(p, m, type##_encode(m->data, 0, PUB_SLOT, msg));            \
  }

QUEUE(PUB_JointCommand, hexforce_joint_command_t, PUB_K_JOINT_COMMAND)
QUEUE(PUB_Forces, hexforce_force_distribution_t, PUB_K_FORCES)
QUEUE(PUB_JointState, hexforce_joint_state_t, PUB_K_JOINT_STATE)
QUEUE(PUB_Status, hexforce_status_t, PUB_K_STATUS)

int PUB_Notify(pub *p, const char *state)
{
  pub_message *m = claim(p, PUB_K_NOTIFY);
  if (!m)
    return -1;
  const size_t n = strlen(state);
  if (n >= PUB_SLOT)
    return commit(p, m, -1);
  memcpy(m->data, state, n + 1);
  return commit(p, m, (int)n + 1);
}

uint64_t PUB_Dropped(const pub *p)
{
  return atomic_load_explicit(&p->dropped, memory_order_relaxed);
}

uint64_t PUB_Sent(const pub *p)
{
  return atomic_load_explicit(&p->sent, memory_order_relaxed);
}
