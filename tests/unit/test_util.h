/* test_util.h: shared helpers of the check suites. */
#ifndef HEXFORCE_TESTS_TEST_UTIL_H
#define HEXFORCE_TESTS_TEST_UTIL_H

#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

#include "control/fdist.h"

/* The paper robot with the AK80-9 limits of config/paper-hexapod-ak80.yaml. */
static inline void TU_Ak80Robot(hf_robot *rb)
{
  ROB_SetPaperDefaults(rb);
  for (int j = 0; j < HF_LEGS; j++)
    for (int i = 0; i < HF_JOINTS; i++)
      rb->leg[j].tau_max[i] = 18.0;
}

/* A property test's seed: HEXFORCE_TEST_SEED if set, else drawn now (the
 * time and the process), printed with the test's name so that a failure can
 * be run again; never 0 (xorshift's fixed point). */
static inline unsigned long long TU_Seed(const char *test)
{
  const char *given = getenv("HEXFORCE_TEST_SEED");
  unsigned long long seed = given ? strtoull(given, NULL, 10)
                                  : (unsigned long long)time(NULL) * 2654435761ull ^ (unsigned long long)getpid() << 32;
  if (seed == 0)
    seed = 1;
  printf("%s: seed %llu (again: HEXFORCE_TEST_SEED=%llu)\n", test, seed, seed);
  fflush(stdout);
  return seed;
}

/* A small generator for the tests that need no problem_gen (xorshift64). */
typedef unsigned long long tu_rng;
static inline unsigned long long tu_next(tu_rng *s)
{
  *s ^= *s << 13;
  *s ^= *s >> 7;
  *s ^= *s << 17;
  return *s >> 11;
}

static inline int TU_AllFinite(const double *v, int n)
{
  for (int i = 0; i < n; i++)
    if (!isfinite(v[i]))
      return 0;
  return 1;
}

static inline int TU_ResultFinite(const fd_result *r)
{
  return TU_AllFinite(&r->forces[0][0], 18) && TU_AllFinite(&r->joints[0][0], 18) &&
         TU_AllFinite(&r->torques[0][0], 18) && isfinite(r->objective) && isfinite(r->residual);
}

/* Runs a suite and returns a process exit status. */
static inline int TU_Run(Suite *s)
{
  SRunner *sr = srunner_create(s);
  srunner_run_all(sr, CK_NORMAL);
  const int failed = srunner_ntests_failed(sr);
  srunner_free(sr);
  return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}

#endif
