/*
 * sim_metrics.h: what a closed-loop run is judged by (docs/physics.md):
 * body height and attitude against the plan, path tracking, distance,
 * falls, foot slip per stance, force fidelity (the contact force the
 * physics measures against the force the daemon commanded, per stance
 * foot), torques against their limits. Pure: numbers in, numbers out.
 */
#ifndef HEXFORCE_SIM_REPLAY_SIM_METRICS_H
#define HEXFORCE_SIM_REPLAY_SIM_METRICS_H

#include <stdio.h>

#include "control/robot.h"
#include "sim_replay/sim_planner.h"

/* A foot carries load from this normal force on (N). */
#define SMT_LOADED 5.0

typedef struct {
  double from;                     /* s: judged from this time on (settling before) */
  long samples;
  double height_max, height_sq;    /* m */
  double tilt_max;                 /* rad: roll or pitch, the larger */
  double path_max;                 /* m: horizontal distance from the planned body */
  double yaw_max;                  /* rad */
  double distance;                 /* m travelled (horizontal) */
  int fallen;                      /* 1 once the body fell (low, or a limb touched) */
  double fall_t;
  double slip_max;                 /* m: the most a stance foot slid (its contact, not its
                                    * centre: a sphere rolls) in one stance */
  int slip_leg;
  double slip_t;
  double force_sq, force_max;      /* N: |measured - commanded| per stance foot */
  long force_samples;
  int force_leg;
  double force_t;
  double tau_ratio_max;            /* max |tau| / tau_max */
  double tau_peak, tau_sq;         /* N m: the largest |tau|; sum of tau^2 dt over the joints */
  double tau_time;                 /* s judged */
  double margin_min;               /* N: the smallest mu f_z - |f_xy| of a commanded stance force */
  double displaced_max;            /* m: the body's largest distance from the plan over the
                                    * whole run, settling included (a push must show here) */
  /* per leg: on the ground this stance, and how far its lowest point slid */
  int in_stance[HF_LEGS];
  double slid[HF_LEGS][2];
  double last_xy[2];
  int have_last;
} smt_metrics;

void SMT_Init(smt_metrics *m, double from);

/* One period (dt s) of state: the measured body and feet, the plan, the
 * contact forces (world), each foot's slip velocity at its lowest point
 * (world; a rolling sphere's is 0), the forces the daemon commanded (body
 * frame; NULL if none yet), the joint torques applied. */
void SMT_Sample(smt_metrics *m, const hf_robot *robot, const spl_measured *s, const spl_desired *d,
                const double contact[HF_LEGS][3], const double slip[HF_LEGS][3], double dt,
                const double (*commanded)[3], const double tau[HF_LEGS][HF_JOINTS]);

/* Prints every metric, one "metric NAME VALUE UNIT" line each. */
void SMT_Print(const smt_metrics *m, FILE *out);

#endif
