/* bench_util.h: the sort of the benchmarks (their clock is cli/clock.h,
 * their options cli/cli.h). */
#ifndef HEXFORCE_BENCH_BENCH_UTIL_H
#define HEXFORCE_BENCH_BENCH_UTIL_H

#include <stdio.h>
#include <string.h>
#include <time.h>

#include "cli/clock.h"

/* qsort comparator for long long */
static inline int cmp_ll(const void *a, const void *b)
{
  const long long x = *(const long long *)a, y = *(const long long *)b;
  return (x > y) - (x < y);
}

#endif
