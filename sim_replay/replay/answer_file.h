/*
 * answer_file.h: the daemon's own account of each tick, beside the bus
 * recording.
 *
 * A CiA 402 setpoint (RPDO1) carries a torque and nothing else: neither the
 * body state the daemon answered nor which legs it swung is on the bus.
 * The daemon says both on LCM every tick it publishes: HEXFORCE_FORCES names
 * the body state's seq, HEXFORCE_JOINT_COMMAND holds the torques and gains
 * it sent (the same utime). The replay, which published the states, knows
 * the crawl state of every seq, and writes one line per daemon tick:
 *
 *   utime state tau[18] kp[18]
 *
 * utime the daemon's tick (µs, its clock), state the index of the crawl
 * state the tick answered (crawl time x rate; -1: no body state yet), tau
 * and kp joint side (N m, N m/rad; motor index 3 (leg - 1) + (joint - 1)).
 *
 * The verifier pairs each torque-only tick on the bus with the answer whose
 * torques it carries, each within one quantisation step of the drive, and
 * judges it at the geometry of the state the daemon names: the torques
 * still come from the bus, the state from the daemon (docs/replay.md).
 */
#ifndef HEXFORCE_SIM_REPLAY_REPLAY_ANSWERS_H
#define HEXFORCE_SIM_REPLAY_REPLAY_ANSWERS_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "drivers/joint_map.h"

typedef struct {
  int64_t utime;
  long state;                /* -1: none */
  double tau[JM_MOTORS];
  double kp[JM_MOTORS];
} ra_answer;

/* Writes one answer as a line. Returns 0, or -1 if the write failed. */
int RA_Write(FILE *out, const ra_answer *a);

/* The answers file beside the recording `record`: "record.answers" in out.
 * Returns 0, or -1 if it does not fit in len (out then empty). */
int RA_PathBeside(const char *record, char *out, size_t len);

/* Reads every answer of the file at `path` into *out (free it), in the
 * file's order. Returns the count (0 for an empty file), or -1 with the
 * reason, "path:line: what", in err. */
long RA_Load(const char *path, ra_answer **out, char *err, size_t err_len);

/* The crawl states of the body states a player published, by seq (1, 2,
 * ...): what turns the daemon's body_seq into a state. */
typedef struct {
  long *state;   /* state[seq - 1] */
  long n, cap;
} ra_seq_map;

/* Notes that body state `seq` was crawl state `state`. Returns 0, or -1 out
 * of memory (or a seq that is not the next one). */
int RA_NoteSeq(ra_seq_map *m, int64_t seq, long state);

/* The crawl state of body state seq, or -1 if it was never noted. */
long RA_StateOfSeq(const ra_seq_map *m, int64_t seq);

void RA_FreeSeqMap(ra_seq_map *m);

#endif
