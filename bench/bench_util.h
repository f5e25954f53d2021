/* bench_util.h: the clock and the sort of the benchmarks. */
#ifndef HEXFORCE_BENCH_BENCH_UTIL_H
#define HEXFORCE_BENCH_BENCH_UTIL_H

#include <time.h>

static inline long long now_ns(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

/* qsort comparator for long long */
static inline int cmp_ll(const void *a, const void *b)
{
  const long long x = *(const long long *)a, y = *(const long long *)b;
  return (x > y) - (x < y);
}

#endif
