/* system.c: logging, sd_notify, real-time set-up. */
#define _GNU_SOURCE   /* sched_setaffinity, CPU_SET */
#include "daemon/io/system.h"

#include <errno.h>
#include <pthread.h>
#include <signal.h>
#include <sched.h>
#include <stdatomic.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <systemd/sd-daemon.h>
#include <time.h>
#include <unistd.h>

#include "daemon/core/spsc_ring.h"
#include "daemon/io/helper_thread.h"

#define SYS_LINE 1024
#define SYS_LOG_SLOTS 256
#define SYS_LOG_DRAIN_MS 20

static spsc_ring log_ring;
/* sd_notify lines of the loop thread: a notify socket whose reader falls
 * behind (its queue holds 10 datagrams) blocks the sender, and a test that
 * stopped reading held the loop in sendmsg */
#define SYS_NOTIFY_LINE 64
#define SYS_NOTIFY_SLOTS 16
static spsc_ring notify_ring;
static _Alignas(16) unsigned char notify_storage[SPR_STORAGE(SYS_NOTIFY_LINE, SYS_NOTIFY_SLOTS)];
static _Atomic unsigned long long notify_dropped;
static _Alignas(16) unsigned char log_storage[SPR_STORAGE(SYS_LINE, SYS_LOG_SLOTS)];
static _Atomic int logger_running;
static _Atomic unsigned long long logs_dropped;
static hth_thread logger;
static _Thread_local int defer_logs;

static void drain_notify(void);

static void write_line(const char *line, size_t n)
{
  /* one write per line, so that lines from two threads never interleave */
  while (n > 0) {
    const ssize_t w = write(STDERR_FILENO, line, n);
    if (w < 0 && errno == EINTR)
      continue;
    if (w <= 0)
      return;
    line += w;
    n -= (size_t)w;
  }
}

/* The syslog level prefix (<4>) is for the journal, which reads it off a
 * service's stderr; a person at a terminal gets the lines without it. Set
 * once, before the loop thread logs (SYS_StartLogger), so that no log line
 * of it costs a system call: 1 prefix, 0 none, -1 not decided yet. */
static _Atomic int level_prefix = -1;

static int use_level_prefix(void)
{
  int p = atomic_load_explicit(&level_prefix, memory_order_relaxed);
  if (p < 0) {
    p = !isatty(STDERR_FILENO);
    atomic_store_explicit(&level_prefix, p, memory_order_relaxed);
  }
  return p;
}

static int format_line(char *out, size_t len, sys_level level, const char *message)
{
  if (use_level_prefix())
    return snprintf(out, len, "<%d>hexforced: %s\n", (int)level, message);
  return snprintf(out, len, "hexforced: %s\n", message);
}

void SYS_Log(sys_level level, const char *fmt, ...)
{
  char message[SYS_LINE - 32];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(message, sizeof message, fmt, ap);
  va_end(ap);
  if (defer_logs && atomic_load_explicit(&logger_running, memory_order_acquire)) {
    char *slot = SPR_Claim(&log_ring);
    if (!slot) {
      atomic_fetch_add_explicit(&logs_dropped, 1, memory_order_relaxed);
      return;
    }
    const int n = format_line(slot, SYS_LINE, level, message);
    SPR_Publish(&log_ring, n < SYS_LINE ? (size_t)n : SYS_LINE - 1);
    return;
  }
  char line[SYS_LINE];
  const int n = format_line(line, sizeof line, level, message);
  write_line(line, n < (int)sizeof line ? (size_t)n : sizeof line - 1);
}

/* Writes out every line in the ring, then reports lines dropped since the
 * last report. */
static void drain_logs(unsigned long long *reported)
{
  drain_notify();
  size_t len;
  const char *line;
  while ((line = SPR_Peek(&log_ring, &len)) != NULL) {
    write_line(line, len);
    SPR_Release(&log_ring);
  }
  const unsigned long long dropped = atomic_load_explicit(&logs_dropped, memory_order_relaxed);
  if (dropped != *reported) {
    SYS_Log(SYS_WARNING, "%llu log line(s) of the loop thread dropped (%llu in all): the log ring "
            "(%d lines) was full", dropped - *reported, dropped, SYS_LOG_SLOTS);
    *reported = dropped;
  }
}

static void *run_logger(void *arg)
{
  (void)arg;
  unsigned long long reported = 0;
  const struct timespec pause = {0, SYS_LOG_DRAIN_MS * 1000000L};
  while (!HTH_Stopping(&logger)) {
    drain_logs(&reported);
    nanosleep(&pause, NULL);
  }
  drain_logs(&reported);
  return NULL;
}

int SYS_StartLogger(void)
{
  if (atomic_load(&logger_running))
    return 0;
  use_level_prefix();   /* decided here, off the loop thread */
  SPR_Init(&log_ring, log_storage, SYS_LINE, SYS_LOG_SLOTS);
  SPR_Init(&notify_ring, notify_storage, SYS_NOTIFY_LINE, SYS_NOTIFY_SLOTS);
  const int rc = HTH_Launch(&logger, "hexforced-log", 256 * 1024, run_logger, NULL, NULL);
  if (rc != 0) {
    SYS_Log(SYS_WARNING, "logger thread not started: %s; the loop thread writes its own lines",
            strerror(rc));
    return -1;
  }
  atomic_store_explicit(&logger_running, 1, memory_order_release);
  return 0;
}

void SYS_DeferLogs(void)
{
  defer_logs = 1;
}

void SYS_StopLogger(void)
{
  if (!atomic_load(&logger_running))
    return;
  /* a logger stuck on a full journald pipe or notify socket must not hang
   * the shutdown: the process exits without it */
  const int rc = HTH_Stop(&logger, 2);
  /* lines a deferring thread logs from now on are written at once */
  atomic_store_explicit(&logger_running, 0, memory_order_release);
  if (rc != 0) {
    SYS_Log(SYS_ERR, "logger thread did not stop within 2 s (%s): its output blocked? "
            "exiting without it", strerror(rc));
    return;
  }
  unsigned long long reported = atomic_load(&logs_dropped);
  drain_logs(&reported);
}

int SYS_Notify(const char *state)
{
  if (defer_logs && atomic_load_explicit(&logger_running, memory_order_acquire)) {
    char *slot = SPR_Claim(&notify_ring);
    const size_t n = strlen(state);
    if (!slot || n >= SYS_NOTIFY_LINE) {
      atomic_fetch_add_explicit(&notify_dropped, 1, memory_order_relaxed);
      return -1;
    }
    memcpy(slot, state, n + 1);
    SPR_Publish(&notify_ring, n + 1);
    return 1;
  }
  return sd_notify(0, state);
}

/* The loop thread's sd_notify lines, in order. */
static void drain_notify(void)
{
  size_t len;
  const char *state;
  while ((state = SPR_Peek(&notify_ring, &len)) != NULL) {
    sd_notify(0, state);
    SPR_Release(&notify_ring);
  }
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

/* The loop's stack, touched once here so that its pages are mapped (and,
 * under mlockall, locked) before the first tick: the solve's deepest path
 * (the certificate's non-negative solve) uses about 300 KB of it. */
#define SYS_STACK_PREFAULT (512 * 1024)

static void __attribute__((noinline)) prefault_stack(void)
{
  volatile unsigned char page[SYS_STACK_PREFAULT];
  for (size_t i = 0; i < sizeof page; i += 4096)
    page[i] = 0;
}

int SYS_LockMemory(void)
{
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    SYS_Log(SYS_WARNING, "mlockall not applied: %s (needs CAP_IPC_LOCK or a larger RLIMIT_MEMLOCK); "
               "a page fault may delay a tick",
            strerror(errno));
    return -1;
  }
  prefault_stack();
  SYS_Log(SYS_INFO, "memory locked (mlockall), the loop's first %d KiB of stack mapped", SYS_STACK_PREFAULT / 1024);
  return 0;
}


