/*
 * sim_scenario.h: a closed-loop scenario for hexforce-sim, from YAML
 * (sim_replay/scenarios/sim-*.yaml; docs/physics.md lists the keys): the
 * gait (stand, the paper's crawl, or walks between six-leg stands), how
 * long, the ground, the pushes, and the targets the run is judged by. A
 * target bounds one of sim_metrics' metrics by name: "NAME: <= X" or
 * "NAME: >= X", in the metric's printed unit.
 *
 * Errors read "FILE:LINE: KEY: reason".
 */
#ifndef HEXFORCE_SIM_REPLAY_SIM_SCENARIO_H
#define HEXFORCE_SIM_REPLAY_SIM_SCENARIO_H

#include <stddef.h>
#include <stdio.h>

#include "sim_replay/sim/sim_metrics.h"

#define SSC_MAX_PUSHES 4
#define SSC_MAX_TARGETS 24

typedef enum {
  SSC_STAND,         /* six legs, the start pose */
  SSC_CRAWL,         /* `warmup` s standing, then the paper's crawl at its speed */
  SSC_TRANSITIONS,   /* `warmup` s standing, then `walks` walks eased in and out,
                      * `pause` s standing after each (sim_planner.h SPL_SetWalks) */
} ssc_gait;

typedef struct {
  double at;         /* s */
  double force;      /* N */
  double direction;  /* rad from the body's heading (pi/2: to its left) */
  double length;     /* s */
} ssc_push;

typedef struct {
  char metric[40];
  int at_least;      /* 0: metric <= limit; 1: metric >= limit */
  double limit;
} ssc_target;

typedef struct {
  char name[64];
  ssc_gait gait;
  double duration;           /* s simulated (0: the plan's length, transitions; else 10 s) */
  double settle;             /* s: metrics judged from then on */
  double warmup;             /* s standing before a gait */
  int walks;                 /* transitions */
  double walk_cycles, ease, pause;
  double load_ramp;  /* s the landed tripod takes its share over after a walk (loading) */
  double reach;      /* m: the gait's nominal foot distance from the hip (0: the paper's) */
  double stand_up;   /* s: the robot starts on its belly, legs out flat, and stands up (0: none) */
  double sit_down;   /* s: it sits down at the end, then rests (0: none) */
  double mu;         /* the ground's friction, which the daemon's contact.mu must be told
                      * (0: the configuration's) */
  double slope, slope_heading;   /* rad */
  int pushes;
  ssc_push push[SSC_MAX_PUSHES];
  int targets;
  ssc_target target[SSC_MAX_TARGETS];
} ssc_scenario;

/* The defaults: a stand (10 s), settled after 1 s, level ground, no push,
 * no target. */
void SSC_Defaults(ssc_scenario *sc);

/* Loads path over the defaults. Returns 0, or -1 with the reason in err
 * (*sc then partly loaded). */
int SSC_Load(const char *path, ssc_scenario *sc, char *err, size_t err_len);

const char *SSC_GaitName(ssc_gait gait);

/* The scenario's targets against a run's metrics: one line each,
 * "target NAME VALUE UNIT <= LIMIT: ok" or ": FAIL (leg L at t = T s)".
 * Returns the number missed (a metric the run does not have is missed). */
int SSC_Judge(const ssc_scenario *sc, const smt_value *v, int n, FILE *out);

#endif
