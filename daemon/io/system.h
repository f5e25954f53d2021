/*
 * system.h: what hexforced asks of the operating system outside the tick:
 * logging on stderr with sd-daemon priority prefixes ("<4>..."), which
 * journald turns into priorities (from the loop thread through a lock-free
 * ring that a logger thread writes out, since a write to a full journald
 * pipe blocks); sd_notify (READY, WATCHDOG, STOPPING,
 * STATUS); real-time set-up (SCHED_FIFO, CPU affinity, mlockall), each
 * with a clear warning when not permitted, and the daemon runs on.
 */
#ifndef HEXFORCE_DAEMON_SYSTEM_H
#define HEXFORCE_DAEMON_SYSTEM_H

#include <stdint.h>

#include "daemon/core/log_level.h"

/* One line on stderr at `level` (with the "<N>" prefix journald reads,
 * unless stderr is a terminal: a person reads it there), one write(2) per
 * line. On a thread that called SYS_DeferLogs, the line goes
 * into the log ring instead (no system call, no lock); a full ring drops
 * it, and the logger reports how many. */
void SYS_Log(sys_level level, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* Starts the logger thread, which writes out the ring every 20 ms.
 * Returns 0, or -1 (lines from deferring threads are then written at
 * once). */
int SYS_StartLogger(void);
/* From now on this thread's lines go through the ring (when the logger
 * runs). */
void SYS_DeferLogs(void);
/* Writes out what is left and stops the logger. */
void SYS_StopLogger(void);

/* sd_notify(0, state) when NOTIFY_SOCKET is set. Returns > 0 if sent, 0 if
 * there is no notify socket, < 0 on error. On a thread that called
 * SYS_DeferLogs (the loop), the line is queued for the logger thread
 * instead, which sends it within 20 ms (returns 1; -1 if the queue of 16
 * was full: dropped, as a missed watchdog pet would be). */
int SYS_Notify(const char *state);
/* The watchdog interval systemd asks for (WATCHDOG_USEC for this pid), in
 * seconds, or 0 if none. */
double SYS_WatchdogInterval(void);

/* Real-time set-up; each logs what it did or why it could not. Returns 0 if
 * applied, -1 if not (the daemon carries on). */
int SYS_SetFifo(int priority);
int SYS_SetAffinity(int cpu);
int SYS_LockMemory(void);


#endif
