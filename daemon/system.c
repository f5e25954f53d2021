/* system.c: logging, sd_notify, real-time set-up. */
#define _GNU_SOURCE   /* sched_setaffinity, CPU_SET */
#include "daemon/system.h"

#include <errno.h>
#include <sched.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <systemd/sd-daemon.h>
#include <time.h>

void SYS_Log(sys_level level, const char *fmt, ...)
{
  char line[1024];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(line, sizeof line, fmt, ap);
  va_end(ap);
  /* one write per line, so that lines from a restart never interleave */
  fprintf(stderr, "<%d>hexforced: %s\n", (int)level, line);
  fflush(stderr);
}

int SYS_Notify(const char *state)
{
  return sd_notify(0, state);
}

double SYS_WatchdogInterval(void)
{
  uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0)
    return (double)usec * 1e-6;
  return 0.0;
}

int SYS_SetFifo(int priority)
{
  if (priority <= 0)
    return 0;
  struct sched_param sp;
  memset(&sp, 0, sizeof sp);
  sp.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
    SYS_Log(SYS_WARNING, "SCHED_FIFO priority %d not applied: %s (needs CAP_SYS_NICE or an RLIMIT_RTPRIO); "
               "running on the normal scheduler, expect more wake-up jitter",
            priority, strerror(errno));
    return -1;
  }
  SYS_Log(SYS_INFO, "loop on SCHED_FIFO priority %d", priority);
  return 0;
}

int SYS_SetAffinity(int cpu)
{
  if (cpu < 0)
    return 0;
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  if (sched_setaffinity(0, sizeof set, &set) != 0) {
    SYS_Log(SYS_WARNING, "CPU affinity %d not applied: %s; the loop may migrate", cpu, strerror(errno));
    return -1;
  }
  SYS_Log(SYS_INFO, "loop pinned to CPU %d", cpu);
  return 0;
}

int SYS_LockMemory(void)
{
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    SYS_Log(SYS_WARNING, "mlockall not applied: %s (needs CAP_IPC_LOCK or a larger RLIMIT_MEMLOCK); "
               "a page fault may delay a tick",
            strerror(errno));
    return -1;
  }
  SYS_Log(SYS_INFO, "memory locked (mlockall)");
  return 0;
}

double SYS_Now(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int64_t SYS_NowNs(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}
