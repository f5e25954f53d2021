/*
 * play_record.h: what the player actually played of its scenario, as against
 * what it was asked to play (PLY_ prefix).
 *
 * The player publishes body states in real time and, when it wakes late,
 * skips the states that fell due meanwhile rather than bursting them. In
 * the TCG guest of tests/vm a whole guest stalls now and then for a second
 * or more, daemon and player alike; a stall can then swallow a whole phase
 * of the gait (a double support lasts 0.4 s), or an input pause: the
 * daemon, stalled too, never sees the input stop. What the daemon is
 * judged on must be what the world did, so this module keeps, per state,
 * whether it was handed out, and plays the pause in the player's waking
 * time: a pause of DUR s lasts until the player has been awake for DUR s
 * in it (a stall counts for at most PLY_AWAKE_GAP_S), and the verifier's
 * window is the pause as played.
 *
 * No I/O but the report to a caller's FILE; nothing here reads a clock
 * (the caller passes its times).
 */
#ifndef HEXFORCE_PLAYED_H
#define HEXFORCE_PLAYED_H

#include <stdio.h>

#include "control/robot.h"
#include "sim_replay/world/paper_crawl.h"

/* The longest gap between two due states that counts as awake, s: well
 * above a period (2 ms at 500 Hz) and the guest's usual jitter, well below
 * any input timeout. */
#define PLY_AWAKE_GAP_S 0.05

typedef enum { PLY_BEFORE = 0, PLY_DURING, PLY_AFTER } ply_stage;

typedef struct {
  long n, warm;                 /* states in all; of them standing first */
  double period;                /* s per state */
  unsigned char *handled;       /* per state: 1 published or withheld by the pause, 0 skipped */
  /* the pause: asked (pause_at < 0: none), and as played */
  double pause_at, pause_for;
  ply_stage stage;
  double pause_from, pause_to;  /* crawl time it began and ended (to: INFINITY until it ends) */
  double awake, last_wake;      /* waking time spent in it so far; the last due state's time */
  /* the player's late wake-ups */
  long late_wakes, skipped;
  double longest_late, longest_late_at;   /* s, and the crawl time it ended at */
} ply_record;

/* Ready for a play of n states, the first warm standing, one every period
 * s, with a pause at crawl time pause_at (< 0: none) for pause_for s.
 * Returns 0, or -1 if out of memory. */
int PLY_Init(ply_record *r, long n, long warm, double period, double pause_at, double pause_for);

void PLY_Free(ply_record *r);

/* State k (crawl time tk, due now, the player's clock in s) is handed out:
 * returns 1 if the pause withholds it, 0 if it is to be published. */
int PLY_Handle(ply_record *r, long k, double tk, double now);

/* The player woke late_s s after a state fell due and skips `skipped`
 * states to catch up, at crawl time tk. */
void PLY_Late(ply_record *r, long skipped, double late_s, double tk);

/* The pause's window as played, crawl time [*from, *to); 0, or -1 when
 * no pause was asked. A pause that never began has from = to = INFINITY;
 * one that never ended, to = INFINITY. */
int PLY_Pause(const ply_record *r, double *from, double *to);

/* Each way the play departed from its scenario, one line each on out
 * beginning "hexforce-replay: not played as declared: ": a phase of the
 * gait whose every state was skipped; a pause that never ended, or ended
 * later than recover_s before the crawl's end (crawl_seconds), where the
 * daemon's return to RUNNING cannot be seen. Also, as a note, the late
 * wake-ups. Returns the number of departures. */
int PLY_Report(const ply_record *r, const pc_scenario *sc, const hf_robot *rb, double crawl_seconds,
               double recover_s, FILE *out);

#endif
