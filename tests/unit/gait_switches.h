/*
 * gait_switches.h: the gait switches whose forces must stay continuous
 * (issue 11, docs/design.md section 3), as sequences of ticks at 500 Hz: a phase
 * with the modes `before`, then the switch tick (delta = 1) into `after`,
 * whose unloading legs go from delta 1 to 0 over the paper's double support
 * (2 tp = 0.4 s), or whose loading legs go from lambda 0 to 1 over as
 * long, and then stance (the loading side: a landing, the stop of a walk,
 * three to four to five to six). The body drifts forward and bobs, and the load turns
 * slowly, so forces change a little on every tick inside a phase too.
 * Shared by test_gait_latch (through FD_Solve) and test_controller
 * (through the daemon's tick, decoded from the frames).
 */
#ifndef HEXFORCE_TESTS_GAIT_SWITCHES_H
#define HEXFORCE_TESTS_GAIT_SWITCHES_H

#include <math.h>
#include <string.h>

#include "control/fdist.h"

#define GS_RATE 500.0
#define GS_BEFORE_TICKS 50     /* ticks in the phase before the switch */
#define GS_UNLOAD_TICKS 200    /* 0.4 s of double support */
#define GS_TICKS (GS_BEFORE_TICKS + GS_UNLOAD_TICKS + 1)
#define GS_REACH 0.15          /* foot radially out from the hip, m */
#define GS_HEIGHT 0.35         /* hip plane above the ground, m */

#define S HF_MODE_STANCE
#define W HF_MODE_SWING
#define U HF_MODE_UNLOADING
#define L HF_MODE_LOADING
typedef struct {
  const char *name;
  hf_leg_mode before[HF_LEGS], after[HF_LEGS];
} gs_switch;

static const gs_switch GS_SWITCHES[] = {
    {"tripod {1,2,3} to tripod {4,5,6}", {S, S, S, W, W, W}, {U, U, U, S, S, S}},
    {"tripod {4,5,6} to tripod {1,2,3}", {W, W, W, S, S, S}, {S, S, S, U, U, U}},
    {"six legs to three (stand to walk)", {S, S, S, S, S, S}, {S, S, S, U, U, U}},
    {"six legs to the other three", {S, S, S, S, S, S}, {U, U, U, S, S, S}},
    {"ripple: four legs to three", {S, S, S, S, W, W}, {S, S, S, U, W, W}},
    {"five legs to four", {S, S, S, S, S, W}, {S, S, S, S, U, W}},
    {"landing: three legs to six (a stop)", {S, S, S, W, W, W}, {S, S, S, L, L, L}},
    {"landing: the other three to six", {W, W, W, S, S, S}, {L, L, L, S, S, S}},
    {"three legs to four", {S, S, S, W, W, W}, {S, S, S, L, W, W}},
    {"four legs to five", {S, S, S, S, W, W}, {S, S, S, S, L, W}},
    {"five legs to six", {S, S, S, S, S, W}, {S, S, S, S, S, L}},
};
#undef S
#undef W
#undef U
#undef L
#define GS_COUNT ((int)(sizeof GS_SWITCHES / sizeof GS_SWITCHES[0]))

/* 1 if the switch's legs take load (loading), 0 if they give it up. */
static inline int gs_loading(const gs_switch *sw)
{
  for (int j = 0; j < HF_LEGS; j++)
    if (sw->after[j] == HF_MODE_LOADING)
      return 1;
  return 0;
}

/* Tick i's modes; returns delta (1 where no leg unloads). A loading
 * switch's last tick has its loading legs in stance: the ramp's end is a
 * switch too. */
static inline double gs_modes(const gs_switch *sw, int i, hf_leg_mode mode[HF_LEGS])
{
  const int after = i >= GS_BEFORE_TICKS;
  memcpy(mode, after ? sw->after : sw->before, sizeof sw->after);
  if (gs_loading(sw)) {
    if (i == GS_TICKS - 1)
      for (int j = 0; j < HF_LEGS; j++)
        if (mode[j] == HF_MODE_LOADING)
          mode[j] = HF_MODE_STANCE;
    return 1.0;
  }
  return after ? 1.0 - (double)(i - GS_BEFORE_TICKS) / GS_UNLOAD_TICKS : 1.0;
}

/* Tick i's lambda: 0 at the landing to 1 on the ramp's last tick (0
 * outside a loading switch's ramp). */
static inline double gs_lambda(const gs_switch *sw, int i)
{
  if (!gs_loading(sw) || i < GS_BEFORE_TICKS || i >= GS_TICKS - 1)
    return 0.0;
  return (double)(i - GS_BEFORE_TICKS) / (GS_UNLOAD_TICKS - 1);
}

/* The body's position (world, level body) and the load at tick i. */
static inline void gs_body(int i, double pos[3], double load[6])
{
  const double t = i / GS_RATE;
  pos[0] = 0.05 * t;                               /* 5 cm/s forward */
  pos[1] = 0.0;
  pos[2] = GS_HEIGHT + 0.01 * sin(2.0 * HF_PI * t); /* 1 cm bob at 1 Hz */
  const double a = 0.5 * t;                        /* the lateral load turns */
  load[0] = -5.0 * cos(a) - 10.0 * sin(a);
  load[1] = 10.0 * cos(a) - 5.0 * sin(a);
  load[2] = -250.0;
  load[3] = 3.0;
  load[4] = 1.0;
  load[5] = 2.0;
}

/* Feet in the world: fixed footholds radially out from the hips at t = 0. */
static inline void gs_footholds(const hf_robot *rb, double feet_world[HF_LEGS][3])
{
  for (int j = 0; j < HF_LEGS; j++) {
    const double *h = rb->leg[j].hip;
    const double a = atan2(h[1], h[0]);
    const double r = hypot(h[0], h[1]) + GS_REACH;
    feet_world[j][0] = r * cos(a);
    feet_world[j][1] = r * sin(a);
    feet_world[j][2] = 0.0;
  }
}

/* The FD problem of tick i (body frame; latched left to the gait latch). */
static inline void gs_problem(const hf_robot *rb, const gs_switch *sw, int i, fd_problem *pb)
{
  memset(pb, 0, sizeof *pb);
  double fw[HF_LEGS][3], pos[3];
  gs_footholds(rb, fw);
  gs_body(i, pos, pb->load);
  pb->delta = gs_modes(sw, i, pb->mode);
  pb->lambda = gs_lambda(sw, i);
  for (int j = 0; j < HF_LEGS; j++)
    for (int r = 0; r < 3; r++)
      pb->feet[j][r] = fw[j][r] - pos[r];
}

/* Largest per-leg force change (Euclidean, N) between consecutive ticks:
 * *inside over every pair inside a phase, *across over the pairs that
 * straddle a switch (the switch tick, and the last tick: a loading ramp's
 * end). */
static inline void gs_changes(const double forces[GS_TICKS][HF_LEGS][3], double *inside,
                              double *across)
{
  *inside = *across = 0.0;
  for (int i = 1; i < GS_TICKS; i++)
    for (int j = 0; j < HF_LEGS; j++) {
      const double d = sqrt(pow(forces[i][j][0] - forces[i - 1][j][0], 2) +
                            pow(forces[i][j][1] - forces[i - 1][j][1], 2) +
                            pow(forces[i][j][2] - forces[i - 1][j][2], 2));
      double *into = i == GS_BEFORE_TICKS || i == GS_TICKS - 1 ? across : inside;
      if (d > *into)
        *into = d;
    }
}

#endif
