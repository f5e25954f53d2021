/*
 * problem_gen.h: random force-distribution problems around the paper
 * robot's stance, for the benchmark and the randomized tests. Deterministic
 * for a given seed (xorshift64*), no I/O.
 */
#ifndef HEXFORCE_BENCH_PROBLEM_GEN_H
#define HEXFORCE_BENCH_PROBLEM_GEN_H

#include <stdint.h>

#include "control/fdist.h"

typedef enum {
  PG_TRIPOD = 0,    /* one tripod in stance, the other swinging */
  PG_DOUBLE = 1,    /* one tripod in stance, the other unloading (latched x delta) */
  PG_SIX = 2        /* all six legs in stance */
} pg_kind;

typedef struct {
  uint64_t state;
} pg_rng;

void PG_Seed(pg_rng *rng, uint64_t seed);
double PG_Uniform(pg_rng *rng, double lo, double hi);

/* A random problem of `kind`: body height 0.31-0.39 m, feet 0.06-0.16 m
 * from the hips within +-0.35 rad of the mount direction, the paper's load
 * with disturbances (+-25 N lateral, +-40 N vertical, +-6 N m). For
 * PG_DOUBLE the unloading tripod's latched forces come from solving its own
 * tripod problem with `solver` (returns -1 if that was infeasible). */
int PG_Random(pg_rng *rng, const hf_robot *robot, fd_solver *solver, pg_kind kind,
              fd_problem *out);


#endif
