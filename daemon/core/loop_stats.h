/*
 * loop_stats.h: wake-up latency of the periodic loop over a window (p50,
 * p99, max), the time from the wake to the last frame handed to the
 * kernel (the same), overruns. Fixed buffers; percentiles by
 * quickselect on a copy (no allocation, no qsort, which may allocate).
 */
#ifndef HEXFORCE_DAEMON_LOOP_STATS_H
#define HEXFORCE_DAEMON_LOOP_STATS_H

#include <stdint.h>

#define LST_WINDOW 4096

typedef struct {
  double wake[LST_WINDOW];      /* latency samples of the present window, s */
  double scratch[LST_WINDOW];
  int n;
  uint64_t overruns;            /* ticks skipped since start */
  uint64_t ticks;
  double p50, p99, max;         /* of the last closed window, s */
  double send[LST_WINDOW];      /* wake to last frame sent, this window, s */
  int nsend;
  double send_p50, send_p99, send_max;   /* of the last closed window, s */
  double send_max_all;          /* largest wake to last frame since start, s */
  double window_max_all;        /* largest latency since start, s */
} lst_stats;

void LST_Init(lst_stats *s);
/* One wake-up `latency` s late (>= 0). */
void LST_Wake(lst_stats *s, double latency);
/* This tick's last frame went to the kernel `seconds` after its wake. */
void LST_Sent(lst_stats *s, double seconds);
/* Closes the window: computes p50 / p99 / max and starts a new one. */
void LST_Close(lst_stats *s);
/* The q-quantile (0..1) of x[0..n-1], reordering x. n > 0. */
double LST_Quantile(double *x, int n, double q);

#endif
