/* helper_thread.c: starting and joining the daemon's helper threads (see
 * helper_thread.h). */
#define _GNU_SOURCE   /* pthread_setname_np, pthread_timedjoin_np, CPU_SET */
#include "daemon/io/helper_thread.h"

#include <errno.h>
#include <sched.h>
#include <signal.h>
#include <string.h>
#include <time.h>

#include "cli/clock.h"

static int helper_cpu = -1;

int HTH_SetCpu(int cpu)
{
  if (cpu < -1 || cpu >= CPU_SETSIZE)
    return -1;
  helper_cpu = cpu;
  return 0;
}

/* Starts fn(arg) on a helper named `name` (at most 15 characters) with
 * `stack` bytes of stack. Returns 0, or the pthread error number. */
static int HTH_Start(pthread_t *thread, const char *name, size_t stack, void *(*fn)(void *), void *arg)
{
  pthread_attr_t attr;
  int rc = pthread_attr_init(&attr);
  if (rc != 0)
    return rc;
  struct sched_param normal;
  memset(&normal, 0, sizeof normal);
  rc = pthread_attr_setstacksize(&attr, stack);
  /* from a real-time thread, not inherited; else inherited, which is the
   * normal scheduler already, without a sched_setscheduler a sandbox might
   * refuse */
  if (rc == 0 && sched_getscheduler(0) != SCHED_OTHER) {
    rc = pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
    if (rc == 0)
      rc = pthread_attr_setschedpolicy(&attr, SCHED_OTHER);
    if (rc == 0)
      rc = pthread_attr_setschedparam(&attr, &normal);
  }
  if (rc == 0 && helper_cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(helper_cpu, &set);
    rc = pthread_attr_setaffinity_np(&attr, sizeof set, &set);
  }
  if (rc == 0) {
    sigset_t all, old;
    sigfillset(&all);
    pthread_sigmask(SIG_BLOCK, &all, &old);
    rc = pthread_create(thread, &attr, fn, arg);
    pthread_sigmask(SIG_SETMASK, &old, NULL);
  }
  pthread_attr_destroy(&attr);
  if (rc == 0)
    pthread_setname_np(*thread, name);   /* only a name too long fails: cosmetic */
  return rc;
}

/* Joins the helper, waiting at most `seconds`. Returns 0 when joined, or
 * the error number (ETIMEDOUT: it is still running, and stays so). */
static int HTH_Join(pthread_t thread, int seconds)
{
  const struct timespec until = CLK_RealDeadline(1e3 * seconds);
  return pthread_timedjoin_np(thread, NULL, &until);
}

int HTH_Launch(hth_thread *t, const char *name, size_t stack, void *(*fn)(void *), void *arg, sem_t *wake)
{
  if (t->started)
    return EBUSY;   /* its last stop timed out: the thread still runs, and still owns t */
  atomic_init(&t->stop, 0);
  t->wake = wake;
  t->started = 0;
  const int rc = HTH_Start(&t->thread, name, stack, fn, arg);
  t->started = rc == 0;
  return rc;
}

int HTH_Stop(hth_thread *t, int seconds)
{
  atomic_store(&t->stop, 1);
  if (!t->started)
    return 0;
  if (t->wake)
    sem_post(t->wake);
  const int rc = HTH_Join(t->thread, seconds);
  if (rc == 0)
    t->started = 0;
  return rc;
}
