/*
 * clock.h: the clocks every program here reads, in one place (CLK_ prefix).
 * Monotonic for intervals and deadlines; realtime only for LCM utimes
 * (µs since the epoch, what lcm-logger and the other end expect). Header
 * only: each is one clock_gettime, inlined where it is read (the loop
 * thread reads them, and a vDSO call takes no lock and blocks nothing).
 */
#ifndef HEXFORCE_CLI_CLOCK_H
#define HEXFORCE_CLI_CLOCK_H

#include <stdint.h>
#include <time.h>

/* CLOCK_MONOTONIC in ns. */
static inline int64_t CLK_MonoNs(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* CLOCK_MONOTONIC in s. */
static inline double CLK_MonoS(void) { return (double)CLK_MonoNs() * 1e-9; }

/* CLOCK_REALTIME in ns since the epoch. */
static inline int64_t CLK_RealNs(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* CLOCK_REALTIME in s since the epoch (a drive's feedback time, as the
 * drivers take it). */
static inline double CLK_RealS(void) { return (double)CLK_RealNs() * 1e-9; }

/* CLOCK_REALTIME in µs since the epoch: an LCM utime. */
static inline int64_t CLK_RealUs(void) { return CLK_RealNs() / 1000; }

/* The CLOCK_REALTIME instant `ms` from now, for the *timedwait calls
 * (which take realtime deadlines). */
static inline struct timespec CLK_RealDeadline(double ms)
{
  const int64_t at = CLK_RealNs() + (int64_t)(ms * 1e6);
  return (struct timespec){.tv_sec = at / 1000000000, .tv_nsec = at % 1000000000};
}

#endif
