/*
 * replay_verify.h: what reached the bus, checked against the scenario.
 *
 * Reads a candump log, keeps the setpoint frames of the joint map's motors
 * (replies and other ids are skipped), groups them into ticks (a run of
 * frames in which no motor repeats), and per tick with all 18 motors:
 * decodes q and tau (joint side), infers each leg's role (Kp > 0: swing;
 * else loaded), recovers each loaded foot's force f = -J(q)^-T tau at the
 * commanded angles and its position p = FK(q), and checks
 *
 *   equilibrium   sum f = -F, sum p x f = -M, within the bound that the
 *                 12-bit torque and 16-bit position quantisation imply for
 *                 that tick (computed per leg, not a fixed tolerance);
 *   friction      |f_t| <= mu f_z, and contact f_z >= 0 (same bound);
 *   torque        |tau| <= tau_max (plus one quantisation step);
 *   continuity    no loaded foot's force changes by more than max_force_rate
 *                 (N/s, from the scenario: PC_MaxForceRate) per state of
 *                 input: each tick is matched (by its angles) to the scenario
 *                 state it answers, so that states the daemon never saw (a
 *                 stalled sender) do not count as a jump; a tick that
 *                 matches no state fails;
 *   completeness  every motor in every tick, no gap between two setpoints
 *                 of a motor longer than max_gap, nothing non-finite;
 *   RUNNING       from the first tick with forces (the enable), which must
 *                 answer the crawl's start, to the crawl's end
 *                 (crawl_seconds), every tick carries forces, except in the
 *                 windows the run declares (a fault it injects: the daemon
 *                 may leave RUNNING there, and must where it says so).
 *
 * A torque-only tick (CiA 402: no angle, no gains in the frame) is paired
 * with the daemon's own account of it (the answers file, answer_file.h:
 * the tick whose torques the frames carry, each within one quantisation
 * step) and judged as an MIT tick is, at the angles of the state the daemon
 * names, with the roles of the gains it says it used; a torque-only tick
 * that matches no answer is not judged (counted: unpaired), and one without
 * an answers file at all fails.
 *
 * Ticks of pure damping (Kp 0, Kd = damping_kd, tau 0 everywhere) are SAFE:
 * counted, and failed outside a declared window. "Cycles verified" counts
 * the states answered by ticks that passed every check.
 */
#ifndef HEXFORCE_SIM_REPLAY_REPLAY_VERIFY_H
#define HEXFORCE_SIM_REPLAY_REPLAY_VERIFY_H

#include <stddef.h>
#include <stdio.h>

#include "drivers/joint_map.h"
#include "sim_replay/world/paper_crawl.h"

#define RV_MAX_FAILURES 20
#define RV_MAX_WINDOWS 4

/* A stretch of crawl time in which the run lets the daemon leave RUNNING
 * (SAFE: damping; CiA 402 drives enabling again). */
typedef struct {
  double from, to;        /* crawl time, s (to may be INFINITY: to the end) */
  int must_leave;         /* 1: at least one tick here must be out of RUNNING */
  char what[48];          /* the injected fault, for the report */
} rv_window;

typedef struct {
  double rate;            /* the daemon's loop rate, Hz (for the gap check) */
  double max_gap;         /* s */
  double max_incomplete;  /* the share of ticks (0..1) that may miss a setpoint, each
                           * noted and not judged (0: any is a failure); for a
                           * recording a saturated test VM made (tests/lib/hftest/timing.py) */
  double damping_kd;      /* to tell damping ticks */
  double max_force_rate;  /* N/s, a foot's force change per state of input at most */
  double crawl_seconds;   /* > 0: RUNNING is judged from the crawl's start to here */
  double crawl_start;     /* the recording's time (s) at crawl time 0, if the player
                           * knows it; NAN: crawl time from the states the ticks
                           * answer (which a still scenario cannot tell apart) */
  int nwindows;
  rv_window window[RV_MAX_WINDOWS];
  const char *forces_csv; /* optional: per tick t, role and force of every leg */
  const char *answers;    /* optional: the daemon's answers (answer_file.h); CiA 402
                           * ticks are judged only with them */
} rv_options;

typedef struct {
  long frames, commands, specials, ticks, loaded_ticks, damping_ticks, incomplete_ticks;
  long enabling_ticks;                      /* CiA 402: a drive not yet in "operation enabled" */
  long cut_ticks;                           /* partial, within 50 ms of the recording's start or
                                             * end, where one bus's socket began later or
                                             * stopped sooner than another's: not judged */
  double first_t, last_t;
  double first_loaded_t, last_loaded_t;     /* recording time of the first and last loaded tick */
  double max_force_err, max_moment_err;     /* N, N m */
  double bound_at_max_force, bound_at_max_moment;
  double max_err_over_bound;                /* largest error / its bound, any tick */
  double min_friction_margin;               /* mu f_z - |f_t|, N (loaded legs with f_z >= 1 N) */
  double max_friction_use;                  /* |f_t| / (mu f_z) */
  double max_tau_ratio;                     /* |tau| / tau_max */
  double max_jump_switch, max_change_within;
  int switches;
  long max_state_skip;
  int min_loaded_legs, max_loaded_legs;     /* over the ticks with forces */
  long first_state, last_state;             /* scenario states the ticks answered */
  double states_per_cycle;                      /* states of input between two ticks, at most */
  double gap_median, gap_max;               /* between setpoints of one motor, s */
  int gap_worst_motor;
  long passed_ticks;                        /* loaded ticks that passed every check */
  long crawl_ticks, crawl_judged;           /* ticks from the enable to the crawl's end; of
                                             * them, loaded and judged */
  long states_verified;                     /* states of input those ticks answered */
  long away_ticks;                          /* out of RUNNING inside a declared window */
  long away_in_window[RV_MAX_WINDOWS];
  long answers;                             /* the daemon's answers read */
  long paired_ticks, unpaired_ticks;        /* torque-only ticks with forces: paired with an
                                             * answer (judged), or not (not judged) */
  double max_report_offset;                 /* paired: the drives' reported angles against the
                                             * answered state's, largest difference, rad */
  long checks, failed_checks;
  int nfailures;
  char failures[RV_MAX_FAILURES][256];
} rv_report;

void RV_SetDefaults(rv_options *o);

/* Adds a window in which the daemon may (must_leave: must) leave RUNNING.
 * Returns 0, or -1 when there is no room. */
int RV_AddWindow(rv_options *o, double from, double to, int must_leave, const char *what);

/* Verifies the candump log at `path`. Returns 0 (the verdict is in *rep),
 * or -1 if the file cannot be read (reason in err). */
int RV_VerifyFile(const char *path, const hf_robot *robot, const jm_map *map,
                  const pc_scenario *sc, const rv_options *o, rv_report *rep, char *err,
                  size_t err_len);

/* The summary table, the failures, and a "golden" block of key value lines
 * that tests/daemon/test_replay_golden.py compares. */
void RV_Print(const rv_report *rep, const hf_robot *robot, FILE *out);

#endif
