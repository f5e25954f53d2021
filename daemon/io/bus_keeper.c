/* bus_keeper.c: reopening CAN interfaces off the loop thread (see
 * bus_keeper.h). */
#include "daemon/io/bus_keeper.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "daemon/io/helper_thread.h"
#include "daemon/io/system.h"

#define BKP_STACK (128 * 1024)
#define BKP_JOIN_S 2

struct bkp {
  mio *io;
  struct timespec period;
  hth_thread helper;
};

static void *run(void *arg)
{
  bkp *k = arg;
  while (!HTH_Stopping(&k->helper)) {
    MIO_Prepare(k->io);
    nanosleep(&k->period, NULL);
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
  k->period.tv_sec = (time_t)floor(period_s);
  k->period.tv_nsec = (long)((period_s - floor(period_s)) * 1e9);
  if (MIO_IsDryRun(io))
    return k;   /* no buses to keep: never started */
  const int rc = HTH_Launch(&k->helper, "hexforced-bus", BKP_STACK, run, k, NULL);
  if (rc != 0) {
    snprintf(err, err_len, "bus keeper thread: %s", strerror(rc));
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
  free(k);
  return 0;
}
