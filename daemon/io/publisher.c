/*
 * publisher.c: the loop's LCM messages from a thread of their own (see
 * publisher.h).
 */
#include "daemon/io/publisher.h"

#include <errno.h>
#include <sched.h>
#include <semaphore.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "daemon/core/spsc_ring.h"
#include "daemon/io/helper_thread.h"

/* A slot: the channel's index in its first byte, the encoded message from
 * PAYLOAD on. */
#define PAYLOAD 8
/* How long PUB_Stop waits for the thread (a sendto stuck on a full buffer). */
#define JOIN_S 5

static const char *const channels[] = {LIO_CH_JOINT_COMMAND, LIO_CH_FORCES, LIO_CH_JOINT_STATE,
                                       LIO_CH_STATUS};
enum { CH_JOINT_COMMAND, CH_FORCES, CH_JOINT_STATE, CH_STATUS };

struct pub {
  lio *lcm;
  sem_t wake;                  /* posted once per tick that queued anything, and to stop */
  spsc_ring ticks;              /* joint command, forces, joint state */
  spsc_ring statuses;
  _Alignas(16) unsigned char tick_storage[SPR_STORAGE(PUB_TICK_BYTES, PUB_TICK_SLOTS)];
  _Alignas(16) unsigned char status_storage[SPR_STORAGE(PUB_STATUS_BYTES, PUB_STATUS_SLOTS)];
  hth_thread helper;
  int unwoken;                 /* the loop's: messages queued since its last PUB_Wake */
  atomic_ulong dropped;
  atomic_ulong send_errors;
};

/* Publishes every message queued in r, oldest first. */
static void drain_ring(pub *p, spsc_ring *r)
{
  size_t len;
  const unsigned char *slot;
  while ((slot = SPR_Peek(r, &len)) != NULL) {
    if (LIO_PublishRaw(p->lcm, channels[slot[0]], slot + PAYLOAD, (int)(len - PAYLOAD)) != 0)
      atomic_fetch_add(&p->send_errors, 1);
    SPR_Release(r);
  }
}

/* The tick's messages, then the status the loop queued after them. */
static void drain(pub *p)
{
  drain_ring(p, &p->ticks);
  drain_ring(p, &p->statuses);
}

static void *run_publisher(void *arg)
{
  pub *p = arg;
  while (!HTH_Stopping(&p->helper)) {
    drain(p);
    while (sem_wait(&p->wake) != 0 && errno == EINTR)
      ;
  }
  drain(p);   /* what the loop queued last: the final status */
  return NULL;
}

pub *PUB_Start(lio *l, char *err, size_t err_len)
{
  if (!l) {
    snprintf(err, err_len, "publisher: no LCM to publish on");
    return NULL;
  }
  pub *p = calloc(1, sizeof *p);
  if (!p || sem_init(&p->wake, 0, 0) != 0) {
    snprintf(err, err_len, "publisher: %s", p ? strerror(errno) : "out of memory");
    free(p);
    return NULL;
  }
  p->lcm = l;
  SPR_Init(&p->ticks, p->tick_storage, PUB_TICK_BYTES, PUB_TICK_SLOTS);
  SPR_Init(&p->statuses, p->status_storage, PUB_STATUS_BYTES, PUB_STATUS_SLOTS);
  const int rc = HTH_Launch(&p->helper, "hexforced-pub", 256 * 1024, run_publisher, p, &p->wake);
  if (rc != 0) {
    snprintf(err, err_len, "publisher thread: %s", strerror(rc));
    sem_destroy(&p->wake);
    free(p);
    return NULL;
  }
  return p;
}

int PUB_Stop(pub *p)
{
  if (!p)
    return 0;
  if (HTH_Stop(&p->helper, JOIN_S) != 0)
    return -1;   /* p stays: the thread may still use it */
  sem_destroy(&p->wake);
  free(p);
  return 0;
}

/* The slot for a message on channel ch, or NULL (counted) if the ring is full. */
static unsigned char *claim(pub *p, spsc_ring *r, int ch)
{
  unsigned char *slot = SPR_Claim(r);
  if (!slot) {
    atomic_fetch_add(&p->dropped, 1);
    return NULL;
  }
  slot[0] = (unsigned char)ch;
  return slot;
}

/* The claimed slot handed to the publisher with its n encoded bytes, or
 * (n < 0: too large for a slot) dropped and counted. */
static int commit(pub *p, spsc_ring *r, int n)
{
  if (n < 0) {
    atomic_fetch_add(&p->dropped, 1);
    return -1;   /* the slot stays claimed and unpublished: the next claim reuses it */
  }
  SPR_Publish(r, (size_t)n + PAYLOAD);
  p->unwoken++;
  return 0;
}

#define QUEUE(fn, type, ring, bytes, ch)                                            \
  int fn(pub *p, const type *msg)                                                   \
  {                                                                                 \
    unsigned char *slot = claim(p, &p->ring, ch);                                   \
    if (!slot)                                                                      \
      return -1;                                                                    \
    return commit(p, &p->ring, type##_encode(slot + PAYLOAD, 0, (bytes) - PAYLOAD, msg)); \
  }

QUEUE(PUB_JointCommand, hexforce_joint_command_t, ticks, PUB_TICK_BYTES, CH_JOINT_COMMAND)
QUEUE(PUB_Forces, hexforce_force_distribution_t, ticks, PUB_TICK_BYTES, CH_FORCES)
QUEUE(PUB_JointState, hexforce_joint_state_t, ticks, PUB_TICK_BYTES, CH_JOINT_STATE)
QUEUE(PUB_Status, hexforce_status_t, statuses, PUB_STATUS_BYTES, CH_STATUS)

unsigned long PUB_Dropped(const pub *p)
{
  return atomic_load(&((pub *)p)->dropped);
}

void PUB_Wake(pub *p)
{
  if (p->unwoken == 0)
    return;
  p->unwoken = 0;
  /* a system call only when the publisher waits (glibc counts waiters),
   * and a futex wake never blocks */
  sem_post(&p->wake);
}

int PUB_SetPriority(pub *p, int priority)
{
  if (priority <= 0)
    return 0;
  struct sched_param sp;
  memset(&sp, 0, sizeof sp);
  sp.sched_priority = priority;
  return pthread_setschedparam(p->helper.thread, SCHED_FIFO, &sp);
}

unsigned PUB_Queued(const pub *p)
{
  pub *q = (pub *)p;
  return SPR_Pending(&q->ticks) + SPR_Pending(&q->statuses);
}

unsigned long PUB_SendErrors(const pub *p)
{
  return atomic_load(&((pub *)p)->send_errors);
}
