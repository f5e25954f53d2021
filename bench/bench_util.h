/* bench_util.h: the clock, the sort and the common options of the
 * benchmarks. */
#ifndef HEXFORCE_BENCH_BENCH_UTIL_H
#define HEXFORCE_BENCH_BENCH_UTIL_H

#include <stdio.h>
#include <string.h>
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

/* --help / -h (the usage on stdout) and --version: 1 if arg was one of
 * them (printed: the caller exits 0), else 0. */
static inline int bench_info_option(const char *prog, const char *arg, const char *usage)
{
  if (!strcmp(arg, "--help") || !strcmp(arg, "-h")) {
    fputs(usage, stdout);
    return 1;
  }
  if (!strcmp(arg, "--version")) {
    printf("%s %s\n", prog, HEXFORCE_VERSION);
    return 1;
  }
  return 0;
}

#endif
