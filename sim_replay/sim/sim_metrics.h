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
#include "sim_replay/sim/sim_planner.h"

/* A foot carries load from this normal force on (N). */
#define SMT_LOADED 5.0

/* The body's unplanned acceleration (a jolt) is its velocity's change over
 * this many periods less the plan's (20 ms at 500 Hz: an IMU's 50 Hz
 * bandwidth, above the gait's and the body loop's frequencies and below
 * the contacts' chatter). */
#define SMT_ACCEL_PERIODS 10
/* A switch (a leg's mode changes, the robot starts or stops walking) owns
 * the body's acceleration for this long after it (s). */
#define SMT_SWITCH_WINDOW 0.1

/* A pushed body must be back on the plan this long after the push (s),
 * and stay there for the next SMT_RECOVERY_HOLD s. */
#define SMT_RECOVERY 1.0
#define SMT_RECOVERY_HOLD 0.5
#define SMT_MAX_PUSHES 4
#define SMT_MAX_SWITCHES 64   /* switches whose force step is kept one by one */

typedef struct {
  double from;                     /* s: judged from this time on (settling before) */
  long samples;
  double height_max, height_sq;    /* m */
  double tilt_max;                 /* rad: roll or pitch, the larger */
  double path_max;                 /* m: horizontal distance from the planned body */
  double yaw_max;                  /* rad */
  double distance;                 /* m travelled (horizontal) */
  double planned;                  /* m the plan travelled (horizontal) */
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
  double accel_switch_max;         /* m/s^2: the largest unplanned acceleration within
                                    * SMT_SWITCH_WINDOW of a switch */
  double accel_switch_t;
  double accel_phase_max;          /* m/s^2: the largest elsewhere (within a phase) */
  double accel_phase_t;
  long switches;
  double last_switch;
  /* the largest one-period change of a foot's contact force (N, the
   * 3-vector's), within SMT_SWITCH_WINDOW of a switch and elsewhere, and
   * per switch (the first SMT_MAX_SWITCHES judged) */
  double step_switch_max, step_switch_t, step_phase_max, step_phase_t;
  int step_switch_leg, step_phase_leg;
  double step_stop_max, step_stop_t;   /* ... at a switch while standing: a walk's stop */
  int step_stop_leg, last_switch_standing;
  double last_contact[HF_LEGS][3];
  int have_contact;
  /* each landing: its swing foot's distance from its target on the last
   * swing period (the target's height no lower than the ground's) */
  double landing_max, landing_t;
  int landing_leg, nlanding;
  double landing_at[SMT_MAX_SWITCHES], landing_error[SMT_MAX_SWITCHES];
  int landing_of[SMT_MAX_SWITCHES];
  int nswitch;
  double switch_at[SMT_MAX_SWITCHES], switch_step[SMT_MAX_SWITCHES];
  int switch_leg[SMT_MAX_SWITCHES];
  int last_mode[HF_LEGS], last_standing, have_mode;
  double vel_ring[SMT_ACCEL_PERIODS][3], plan_ring[SMT_ACCEL_PERIODS][3];
  long vel_count;
  int pushes;                      /* SMT_AddPush: their windows are not judged as the rest */
  double push_from[SMT_MAX_PUSHES], push_to[SMT_MAX_PUSHES];
  double push_displaced;           /* m: the most the body left the plan while pushed and
                                    * recovering (the push must show) */
  double push_error, push_tilt;    /* m, rad: the most it was off the plan (position, and
                                    * roll or pitch) from SMT_RECOVERY s after a push's end
                                    * for SMT_RECOVERY_HOLD s */
  double push_error_t, push_tilt_t;
  /* per leg: on the ground this stance, and how far its lowest point slid */
  int in_stance[HF_LEGS];
  double slid[HF_LEGS][2];
  double last_xy[2], last_plan_xy[2];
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

/* A push from `at` for `length` s: until SMT_RECOVERY s after it, the
 * body's height, path and attitude are judged as the push's recovery
 * (push_*), not as the rest of the run. Returns 0, or -1 if full. */
int SMT_AddPush(smt_metrics *m, double at, double length);

/* One metric, as printed and judged. */
typedef struct {
  const char *name;
  double value;
  const char *unit;
  int leg;        /* 1..6 where it happened, or 0 */
  double t;       /* s when it happened, or < 0 */
} smt_value;

#define SMT_MAX_VALUES 40

/* A landing of leg j (0..5) at t, its foot `error` m from its target on
 * the last swing period: kept when judged (t >= from). */
void SMT_Landing(smt_metrics *m, int j, double t, double error);

/* One line per judged switch: its time and the largest one-period change
 * of a foot's contact force within SMT_SWITCH_WINDOW of it. */
void SMT_PrintSwitches(const smt_metrics *m, FILE *out);

/* Every metric (at most SMT_MAX_VALUES). Returns how many. */
int SMT_Values(const smt_metrics *m, smt_value *out);

/* The metric called name, or NULL. */
const smt_value *SMT_Find(const smt_value *values, int n, const char *name);

/* Prints metrics, one "metric NAME VALUE UNIT [(leg L at t = T s)]" line
 * each. */
void SMT_PrintValues(const smt_value *v, int n, FILE *out);

#endif
