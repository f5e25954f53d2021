/*
 * command_gate.h: an operator's command packet, from its bytes to a
 * command the loop may act on: decoded, authenticated (ENABLE and
 * CLEAR_FAULT: the MAC through the caller's verifier, then the counter:
 * above the last accepted, not ahead of the wall clock) and recorded in
 * the state file: an ENABLE or CLEAR_FAULT before it acts (one whose
 * counter cannot be recorded is refused); an ESTOP right after it is
 * handed over (CGT_RecordEstop), since an e-stop must never wait on a disk
 * (a crash between the two restarts IDLE, motors disabled, which a signed
 * ENABLE alone leaves).
 *
 * It runs on hexforced's command gate thread (daemon/io/input_threads.h), never
 * the loop's, nor the LCM thread's, which goes on receiving body states:
 * decoding allocates (lcm-gen's string), the MAC is OpenSSL's and the
 * state file is an fsync, which on a busy disk took seconds (loaded CI
 * runs: the loop froze in it for over 3 s, no frames sent; on the LCM
 * thread, a CLEAR_FAULT's took over 5 s and starved the loop of input). The loop takes what the gate
 * lets through from a handoff ring (daemon/core/spsc_ring.h) and tells the gate
 * how far it has taken them (CGT_Taken), the one field both threads touch
 * besides the counters, all atomic.
 *
 * The e-stop latch on disk and the state are kept in step: the gate never
 * records a cleared latch while an ESTOP it let through is not yet taken
 * by the loop (a CLEAR_FAULT then goes through marked latched, and the
 * controller does not leave ESTOP on it), so a restart never finds the
 * latch cleared while the robot was e-stopped.
 *
 * Pure: no I/O here (the state file and the MAC are the caller's hooks),
 * so that every path is tested without a daemon (tests/unit/test_controller.c).
 */
#ifndef HEXFORCE_DAEMON_COMMAND_GATE_H
#define HEXFORCE_DAEMON_COMMAND_GATE_H

#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#include "daemon/core/auth_verdict.h"
#include "daemon/core/safety.h"

#define CGT_REASON_MAX 96   /* operator reason kept from a command */

/* What the gate lets through, for the loop. */
typedef struct {
  saf_command command;
  int latched;                  /* the e-stop latch on disk once it acts (1: latched) */
  double value;                 /* SET_TORQUE_SCALE: the scale (checked: 0 < s <= 1), recorded */
  uint64_t seq;                 /* the gate's count of commands let through, from 1 */
  char reason[CGT_REASON_MAX];  /* the operator's, printable ASCII only */
} cgt_command;

/* What HEXFORCE_STATUS counts of commands (the gate's thread writes them,
 * the status reads them). */
typedef struct {
  _Atomic int64_t received, rejected;
  _Atomic int64_t unsigned_, bad_mac, replayed, ahead;
  _Atomic int64_t persist_failures;   /* the state file could not be written */
} cgt_counters;

/* What became of a command, by the counter it carried (HEXFORCE_STATUS's
 * outcome[]: lcmtypes/status_t.lcm). An operator's tool confirms its own
 * command from it, never from a count that moved (a refusal's counters
 * rose a status after the one that counted the command received). */
typedef enum {
  CGT_ACCEPTED = 0,     /* let through to the loop; a signed one's counter recorded first */
  CGT_RECORDED,         /* an ESTOP let through, then its latch in the state file */
  CGT_NOT_RECORDED,     /* an ESTOP let through whose latch is in no state file */
  CGT_REFUSED_UNSIGNED, /* refused: the CAU_ verdicts, in their order */
  CGT_REFUSED_BAD_MAC,
  CGT_REFUSED_REPLAYED,
  CGT_REFUSED_AHEAD,
  CGT_REFUSED_NOT_PERSISTED,
  CGT_REFUSED_ERROR,
  CGT_REFUSED_INVALID,  /* a SET_TORQUE_SCALE whose value is no scale (DSET_TORQUE_SCALE_MIN to 1) */
  CGT_OUTCOME_KINDS
} cgt_outcome;

#define CGT_OUTCOMES 16   /* the last commands' outcomes a status carries */


/* The outcomes as a status carries them, oldest first. */
typedef struct {
  int n;
  int64_t counter[CGT_OUTCOMES];
  int32_t command[CGT_OUTCOMES];
  const char *name[CGT_OUTCOMES];
} cgt_outcomes;

/* The gate's part of the status (status_t's commands, outcomes, and the
 * latch on disk). */
typedef struct {
  cgt_outcomes outcomes;       /* the last whole copy CGT_FillStatus read */
  int estop_recorded;          /* 1, 0, or -1 no state file */
  int64_t commands_received, commands_rejected, commands_unsigned, commands_bad_mac, commands_replayed;
} cgt_status;

/* A command as it came: command_t's fields (decoded by
 * daemon/io/lcm_marshal, which also refuses what does not decode). */
typedef struct {
  int64_t utime;
  int command;              /* command_t's ENABLE .. SET_TORQUE_SCALE, unchecked */
  const char *reason;       /* as sent (the MAC covers it): the caller's, during the call */
  int64_t counter;
  double value;
  uint8_t mac[32];
} cgt_packet;

/* Checks a signed command: its MAC under `key` and its counter above
 * *last_counter, which it raises on CAU_OK (daemon/io/command_auth.h's
 * CAU_VerifyPacket). */
typedef cau_verdict (*cgt_verify_fn)(const void *key, const cgt_packet *p, int64_t *last_counter);

/* Records the e-stop latch, the last accepted counter and the torque scale
 * (daemon/io/state_file.h); returns 0, or -1. */
typedef int (*cgt_persist_fn)(void *ctx, int estop, int64_t counter, double torque_scale);

/* Signed counters are wall-clock microseconds: one more than
 * CGT_COUNTER_AHEAD_S ahead of the daemon's wall clock is refused (it
 * would raise the replay floor past every honest command). */
#define CGT_COUNTER_AHEAD_S 10.0

typedef struct cgt_gate cgt_gate;

/* A gate; unsigned ENABLE and CLEAR_FAULT pass only if
 * allow_unauthenticated and no verifier is set. Returns NULL if out of
 * memory. */
cgt_gate *CGT_Initialise(int allow_unauthenticated);
/* Frees it (NULL: nothing). */
void CGT_Finalise(cgt_gate *g);

/* From now on ENABLE and CLEAR_FAULT must pass verify(key, ...): a valid
 * MAC and a counter above min_counter (then above the last accepted). */
void CGT_SetVerifier(cgt_gate *g, cgt_verify_fn verify, const void *key, int64_t min_counter);
/* wall = monotonic + wall_minus_mono (s), for the counter's ahead check. */
void CGT_SetWallClock(cgt_gate *g, double wall_minus_mono);
/* A SET_TORQUE_SCALE above `ceiling` (the configuration's daemon.torque_scale)
 * is refused ("invalid"): the configuration bounds what a command may set.
 * 1 unless set. */
void CGT_SetScaleCeiling(cgt_gate *g, double ceiling);

/* Commands are recorded through persist before they act; `estop` and
 * `torque_scale` are what the state file holds now. */
void CGT_SetPersist(cgt_gate *g, cgt_persist_fn persist, void *ctx, int estop, double torque_scale);

/* A command from HEXFORCE_COMMAND at `now` (monotonic s). Returns 1 with
 * the command in *out for the loop, or 0 if it names no known command,
 * carries no valid scale, or fails authentication (counted; a log line). */
int CGT_Command(cgt_gate *g, const cgt_packet *p, double now, cgt_command *out);
/* A packet on HEXFORCE_COMMAND that did not decode as command_t: counted
 * received and rejected, and a log line. */
void CGT_Malformed(cgt_gate *g);

/* After an ESTOP that CGT_Command let through is handed to the loop: the
 * latch into the state file. Returns 0, or -1 if it could not be written
 * (counted; a log line). */
int CGT_RecordEstop(cgt_gate *g, double now);

/* The next log line of the last packet (or CGT_RecordEstop) into buf; returns its severity (a
 * sys_level), or -1 when there is none left. */
int CGT_NextLog(cgt_gate *g, char *buf, size_t len);

/* The loop thread: it has taken every command up to seq. */
void CGT_Taken(cgt_gate *g, uint64_t seq);

/* The counters (any thread), and the status message's command fields. */
const cgt_counters *CGT_Counters(const cgt_gate *g);
/* Fills *st: the counters and the latch, and the outcomes unless the
 * gate's thread is mid-write on one (then st->outcomes stays the last
 * whole copy: pass the same st each time). Any thread; never waits. */
void CGT_FillStatus(const cgt_gate *g, cgt_status *st);
/* Counts every outcome written (a new one, or an ESTOP's recorded or
 * not): a change is a status to publish (any thread). */
uint64_t CGT_OutcomeGeneration(const cgt_gate *g);

/* src into dst (CGT_REASON_MAX bytes), printable ASCII only. */
void CGT_CopyReason(char *dst, const char *src);

#endif
