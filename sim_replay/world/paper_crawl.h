/*
 * paper_crawl.h: the paper's crawl (section V) as a sequence of body
 * states: the body on a circle of radius R in the X-Y plane, heading along
 * the tangent, height h(t) = l1 + l3 + A sin(pi t); tripod {1,2,3} support
 * 9 tp, double support 2 tp (delta 1 -> 0, legs {1,2,3} unloading), tripod
 * {4,5,6} support 9 tp, double support 2 tp, and again. Footholds are placed
 * where the nominal foot will be at mid-stance; swing feet follow a raised
 * arc to the next foothold.
 *
 * Pure: no I/O. The latching of unloading forces is the caller's (as in the
 * daemon): PC_State says when a leg turns unloading.
 */
#ifndef HEXFORCE_SIM_REPLAY_PAPER_CRAWL_H
#define HEXFORCE_SIM_REPLAY_PAPER_CRAWL_H

#include "control/fdist_types.h"

#define PC_MAX_WALKS 4

typedef struct {
  double radius;       /* circle, m (3.5) */
  double speed;        /* body speed along it, m/s */
  double amplitude;    /* A of h(t), m (the paper prints 2; read as 0.02) */
  double tp;           /* the paper's time unit, s (0.2) */
  double reach;        /* nominal horizontal foot distance from the hip, m */
  double step_height;  /* swing arc height, m */
  double load[6];      /* F, M on the body (the paper's -5, 10, -250, 3, 1, 2) */
  int smooth_delta;    /* 0: delta linear (the paper); 1: smoothstep */
  int smooth_swing;    /* 0: a swing foot moves at a constant speed along its
                        * stride and lands at the arc's (the paper's plain
                        * arc); 1: it lifts off and lands at rest (smoothstep
                        * along the stride, sin^2 up, in the first 90 % of the
                        * swing), as a robot's planner does, and then dips
                        * `touchdown_depth` below the ground (halfway through
                        * the last 10 %: the foot is pressed down whatever its
                        * lag) and comes back to `touchdown_rest` below it
                        * when its stance begins (the press the stance's
                        * switch lets go) */
  double touchdown_depth, touchdown_rest;  /* m (smooth_swing only) */
  int dynamic_load;    /* 1: the load is m (g - a) of the trajectory, no moment;
                        * 0: the constant F, M of `load` */
  double mass;         /* kg, for the dynamic load */
  int stand;           /* 1: no gait: all six legs in stance at their nominal
                        * footholds, the body still at its t = 0 pose */
  /* Walks (0: the paper's constant speed at every t). Otherwise the body
   * moves only within these windows of gait time, its speed and the
   * height's amplitude eased in and out (smoothstep) over `ease` s at each
   * end, so that it starts and stops without a step in velocity; the gait's
   * phases run on regardless (its caller stands the robot between walks). */
  int walks;
  struct { double from, to; } walk[PC_MAX_WALKS];
  double ease;
  double max_force_rate;  /* N/s: how fast a foot's force may change (the
                           * verifier's continuity bound); 0: PC_MaxForceRate's
                           * figure from the gait's own dynamics */
} pc_scenario;

typedef enum {
  PC_TRIPOD_A = 0,     /* legs 1,2,3 stance, 4,5,6 swing */
  PC_DOUBLE_AB = 1,    /* 4,5,6 stance, 1,2,3 unloading */
  PC_TRIPOD_B = 2,     /* 4,5,6 stance, 1,2,3 swing */
  PC_DOUBLE_BA = 3     /* 1,2,3 stance, 4,5,6 unloading */
} pc_phase;

typedef struct {
  pc_phase phase;
  double delta;
  double body[3];      /* world position of the body (CoG) */
  double heading;      /* yaw, rad */
  fd_problem problem;  /* feet in the body frame, modes, load, delta; latched untouched */
  double feet_world[HF_LEGS][3];   /* the same feet in the world (ground at z = 0) */
} pc_state;

/* The paper's scenario with the stated deviations: speed 0.04 m/s,
 * A = 0.02 m, reach 0.10 m, step height 0.04 m. */
void PC_SetPaperDefaults(pc_scenario *sc);

/* Gait period: 22 tp. */
/* The gait time at which leg group 0 ({1,2,3}) or 1 ({4,5,6}) lands in
 * the cycle that starts at gait time `cycle` (a multiple of the period);
 * a walk that starts or ends there changes no leg's force (the latch). */
double PC_LandTime(const pc_scenario *sc, int group, double cycle);

/* How much of its speed the body has at gait time t, 0..1 (1 without walks). */
double PC_Pace(const pc_scenario *sc, double t);

double PC_Period(const pc_scenario *sc);

/* How fast a foot's force may change, N/s: `max_force_rate` if given, else
 * twice the rate of a linear hand-over, in which a tripod's foot gives up
 * its third of the load over the double support (2 tp). */
double PC_MaxForceRate(const pc_scenario *sc);

/* The state at time t >= 0 for `robot`. */
void PC_State(const pc_scenario *sc, const hf_robot *robot, double t, pc_state *st);

const char *PC_PhaseName(pc_phase phase);



#include "control/fdist.h"

typedef struct {
  long index;          /* tick number from 0 */
  double t;            /* s */
  const pc_state *state;
  const fd_result *result;
  long long solve_ns;  /* FD_Solve wall time, if the runner measured it */
} pc_tick;

typedef void (*pc_tick_fn)(const pc_tick *tick, void *ctx);

/* Plays the crawl for `duration` s at `rate` Hz through FD_Solve, latching
 * each leg's force on the tick it turns from stance to unloading (the
 * solution of that tick with the leg still in stance: the paper's f_j(t2)),
 * and calls `fn` per tick.
 * `clock_ns` (may be NULL) times each solve. Returns the number of ticks
 * whose status was not FD_OK. */
long PC_Run(const pc_scenario *sc, const hf_robot *robot, fd_solver *solver, double rate,
            double duration, hf_method method, int64_t (*clock_ns)(void), pc_tick_fn fn,
            void *ctx);
#endif
