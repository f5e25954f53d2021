/* answer_listener.c: the daemon's answers off a socket of their own (see
 * answer_listener.h). */
#include "sim_replay/replay/answer_listener.h"

#include <lcm/lcm.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "hexforce_force_distribution_t.h"
#include "hexforce_joint_command_t.h"

struct answer_listener {
  lcm_t *lcm;
  char url[512];
  pthread_t thread;
  int running;
  atomic_int stop;
  atomic_int ready;          /* 1: listening; -1: LCM would not open */
  /* the thread's own until it is joined */
  ra_answer *heard;          /* .state holds the body state's seq until written */
  long n, cap, dropped;
  ra_answer pending;         /* the joint command waiting for its forces message */
  int have_pending;
};

static void on_joint_command(const lcm_recv_buf_t *rb, const char *channel,
                             const hexforce_joint_command_t *jc, void *user)
{
  (void)rb;
  (void)channel;
  answer_listener *al = user;
  if (al->have_pending)
    al->dropped++;   /* its forces message never came */
  al->pending.utime = jc->utime;
  memcpy(al->pending.tau, jc->tau, sizeof al->pending.tau);
  memcpy(al->pending.kp, jc->kp, sizeof al->pending.kp);
  al->have_pending = 1;
}

static void on_forces(const lcm_recv_buf_t *rb, const char *channel,
                      const hexforce_force_distribution_t *fm, void *user)
{
  (void)rb;
  (void)channel;
  answer_listener *al = user;
  if (!al->have_pending || fm->utime != al->pending.utime)
    return;   /* its joint command was lost: no answer for that tick */
  al->have_pending = 0;
  if (al->n == al->cap) {
    al->dropped++;
    return;
  }
  al->pending.state = (long)fm->body_seq;
  al->heard[al->n++] = al->pending;
}

/* The thread opens its own LCM instance and handles it alone. */
static void *listen_loop(void *arg)
{
  answer_listener *al = arg;
  al->lcm = lcm_create(al->url);
  if (!al->lcm) {
    atomic_store(&al->ready, -1);
    return NULL;
  }
  hexforce_joint_command_t_subscribe(al->lcm, "HEXFORCE_JOINT_COMMAND", on_joint_command, al);
  hexforce_force_distribution_t_subscribe(al->lcm, "HEXFORCE_FORCES", on_forces, al);
  atomic_store(&al->ready, 1);
  while (!atomic_load(&al->stop))
    lcm_handle_timeout(al->lcm, 50);
  return NULL;
}

answer_listener *AL_Start(const char *url, long capacity, char *err, size_t err_len)
{
  answer_listener *al = calloc(1, sizeof *al);
  if (!al || capacity < 1 || !(al->heard = malloc(sizeof *al->heard * (size_t)capacity))) {
    snprintf(err, err_len, "the daemon's answers: out of memory");
    AL_Free(al);
    return NULL;
  }
  al->cap = capacity;
  snprintf(al->url, sizeof al->url, "%s", url);
  atomic_init(&al->stop, 0);
  atomic_init(&al->ready, 0);
  /* the play loop's scheduling, inherited: under SCHED_OTHER, beside two
   * real-time processes in a slow guest, its socket dropped 12 to 45 % of
   * the answers (two VM runs); at the same priority, none to 1 % */
  const int rc = pthread_create(&al->thread, NULL, listen_loop, al);
  if (rc != 0) {
    snprintf(err, err_len, "the daemon's answers: pthread_create: %s", strerror(rc));
    AL_Free(al);
    return NULL;
  }
  al->running = 1;
  /* set-up, before the play: wait (at most 10 s) until it listens */
  const struct timespec step = {0, 1000000};
  for (int k = 0; k < 10000 && atomic_load(&al->ready) == 0; k++)
    nanosleep(&step, NULL);
  if (atomic_load(&al->ready) != 1) {
    snprintf(err, err_len, "the daemon's answers: LCM: cannot open '%s'", url);
    AL_Free(al);
    return NULL;
  }
  return al;
}

static void stop(answer_listener *al)
{
  if (!al->running)
    return;
  atomic_store(&al->stop, 1);
  pthread_join(al->thread, NULL);
  al->running = 0;
}

long AL_StopAndWrite(answer_listener *al, const ra_seq_map *seqs, FILE *out, long *dropped)
{
  stop(al);
  *dropped = al->dropped + al->have_pending;
  for (long i = 0; i < al->n; i++) {
    ra_answer a = al->heard[i];
    a.state = RA_StateOfSeq(seqs, a.state);
    if (RA_Write(out, &a) != 0)
      return -1;
  }
  return fflush(out) == 0 ? al->n : -1;
}

void AL_Free(answer_listener *al)
{
  if (!al)
    return;
  stop(al);
  if (al->lcm)
    lcm_destroy(al->lcm);
  free(al->heard);
  free(al);
}
