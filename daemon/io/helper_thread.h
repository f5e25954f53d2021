/*
 * helper_thread.h: the daemon's threads other than the loop (LCM, command
 * gate, logger, bus keeper), started alike: every signal blocked (signals
 * are the loop thread's), on the normal scheduler whatever the starting thread's policy
 * (SCHED_OTHER, explicitly, never an inherited SCHED_FIFO), pinned to the
 * CPUs HTH_SetCpus named, and named for top and ps ("hexforced-lcm").
 * Joined with a time limit, so a helper stuck in a system call (a hung
 * disk, a full pipe) cannot hang the shutdown.
 */
#ifndef HEXFORCE_DAEMON_HELPER_THREAD_H
#define HEXFORCE_DAEMON_HELPER_THREAD_H

#include <pthread.h>
#include <semaphore.h>
#include <stdatomic.h>
#include <stddef.h>

/* Pins the helpers started from now on to CPU `cpu` (-1: no affinity, the
 * default). Returns 0, or -1 if cpu is out of range (nothing changed). */
int HTH_SetCpu(int cpu);



/* A helper with its stop flag: what every helper of the daemon is (the
 * bus keeper, the publisher, the LCM and command gate threads), started
 * and stopped alike. Its function polls HTH_Stopping; one that waits on a
 * semaphore names it, and HTH_Stop posts it. */
typedef struct {
  pthread_t thread;
  atomic_int stop;
  sem_t *wake;     /* posted by HTH_Stop (NULL: the helper polls) */
  int started;
} hth_thread;

/* HTH_Start into *t, its stop flag cleared. Returns 0, or the pthread
 * error number (*t not started: HTH_Stop on it does nothing), or EBUSY if
 * t's thread still runs (an HTH_Stop that timed out). t must be zeroed
 * before its first launch. */
int HTH_Launch(hth_thread *t, const char *name, size_t stack, void *(*fn)(void *), void *arg, sem_t *wake);

/* 1 once HTH_Stop was called on t: for the helper's own loop. */
static inline int HTH_Stopping(hth_thread *t)
{
  return atomic_load_explicit(&t->stop, memory_order_relaxed);
}

/* Asks t to stop (its flag, then its semaphore) and joins it, waiting at
 * most `seconds`. Returns 0 when joined (or never started), else the
 * error number (ETIMEDOUT: still running; what it uses must stay). */
int HTH_Stop(hth_thread *t, int seconds);

#endif
