/* bus_keeper.c: reopening CAN interfaces off the loop thread (see
 * bus_keeper.h). */
#include "daemon/io/bus_keeper.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <semaphore.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli/clock.h"
#include "daemon/io/helper_thread.h"
#include "daemon/io/system.h"

#define BKP_STACK (128 * 1024)
#define BKP_JOIN_S 2

struct bkp {
  mio *io;
  double period_ms;
  sem_t wake;                  /* posted by HTH_Stop: a stop never waits out a period */
  hth_thread helper;
};

static void *run(void *arg)
{
  bkp *k = arg;
  while (!HTH_Stopping(&k->helper)) {
    MIO_Prepare(k->io);
    const struct timespec until = CLK_RealDeadline(k->period_ms);
    while (sem_timedwait(&k->wake, &until) != 0 && errno == EINTR)
      ;
  }
  return NULL;
}

bkp *BKP_Start(mio *io, double period_s, char *err, size_t err_len)
{
  if (!io || !(period_s > 0 && period_s < 3600)) {
    snprintf(err, err_len, "bus keeper: bad period %g s", period_s);
    return NULL;
  }
  bkp *k = calloc(1, sizeof *k);
  if (!k) {
    snprintf(err, err_len, "bus keeper: out of memory");
    return NULL;
  }
  k->io = io;
  k->period_ms = period_s * 1e3;
  if (sem_init(&k->wake, 0, 0) != 0) {
    snprintf(err, err_len, "bus keeper: %s", strerror(errno));
    free(k);
    return NULL;
  }
  if (MIO_IsDryRun(io))
    return k;   /* no buses to keep: never started */
  const int rc = HTH_Launch(&k->helper, "hexforced-bus", BKP_STACK, run, k, &k->wake);
  if (rc != 0) {
    snprintf(err, err_len, "bus keeper thread: %s", strerror(rc));
    sem_destroy(&k->wake);
    free(k);
    return NULL;
  }
  return k;
}

int BKP_Stop(bkp *k)
{
  if (!k)
    return 0;
  const int rc = HTH_Stop(&k->helper, BKP_JOIN_S);
  if (rc != 0) {
    SYS_Log(SYS_ERR, "bus keeper did not stop within %d s (%s): stuck in a system call? "
            "exiting without it", BKP_JOIN_S, strerror(rc));
    return -1;   /* k stays: the thread may still use it */
  }
  sem_destroy(&k->wake);
  free(k);
  return 0;
}
