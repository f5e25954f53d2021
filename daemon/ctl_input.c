/*
 * ctl_input.c: the controller between ticks: a body state decoded and
 * checked, an operator command decoded, authenticated (through the
 * caller's verifier) and queued, a CAN frame handed to its motor's driver.
 */
#include <stdio.h>
#include <string.h>

#include "daemon/ctl_internal.h"
#include "hexforce_body_state_t.h"
#include "hexforce_command_t.h"

static void count_reject(controller *c, const body_verdict *v, double now)
{
  c->count.rejects[v->reason]++;
  if (now - c->last_reject_log[v->reason] >= 1.0) {
    c->last_reject_log[v->reason] = now;
    ctl_event *e = CTL_PushEvent(c, CTL_EV_REJECT);
    if (e)
      e->verdict = *v;
  }
}

void CTL_BodyState(controller *c, const void *data, int len, double now)
{
  c->count.inputs_received++;
  hexforce_body_state_t msg;
  body_verdict v;
  /* body_state_t has no strings or variable arrays: decoding allocates
   * nothing. A packet of another type fails on the fingerprint. */
  if (len < 0 || hexforce_body_state_t_decode(data, 0, len, &msg) < 0) {
    v.reason = BODY_R_MALFORMED;
    v.leg = 0;
    v.field = NULL;
    v.value = len;
    c->input_verdict = v;
    count_reject(c, &v, now);
    return;
  }
  /* a stale input (upstream restarted) resets the seq check */
  const int have_seq = c->have_seq && c->body_rx_time >= 0.0 &&
                       now - c->body_rx_time <= c->set.input_timeout_s;
  fd_problem p;
  if (BODY_Convert(&msg, c->last_seq, have_seq, c->set.quaternion_tolerance, &p, &v) != BODY_OK) {
    /* a duplicate or an older state (multicast may repeat or reorder) is
     * dropped and counted, but it says nothing against the newest one */
    if (v.reason != BODY_R_SEQ)
      c->input_verdict = v;
    count_reject(c, &v, now);
    return;
  }
  if (c->body_pending)
    c->count.inputs_superseded++;   /* the previous one was never used by a tick */
  c->body = msg;
  c->input_verdict = v;
  c->problem = p;
  c->body_rx_time = now;
  c->have_body = 1;
  c->body_pending = 1;
  c->last_seq = msg.seq;
  c->have_seq = 1;
}

void CTL_SetWallClock(controller *c, double wall_minus_mono)
{
  c->wall_minus_mono = wall_minus_mono;
  c->have_wall = 1;
}

void CTL_SetPersist(controller *c, int (*persist)(void *ctx, int estop, int64_t counter),
                    void *ctx, int estop)
{
  c->persist = persist;
  c->persist_ctx = ctx;
  c->persisted_estop = estop;
}

void CTL_RestoreEstop(controller *c)
{
  SAF_Force(&c->safety, SAF_ESTOP, SAF_CAUSE_RESTORED, c->tick);
  CTL_RecordTransitions(c, "restored");
}

/* Records the latch the command leaves and the counter, before it acts.
 * Returns 0, or -1 if it could not (counted). */
static int persist_command(controller *c, saf_command cmd, double now)
{
  if (!c->persist)
    return 0;
  int estop = c->persisted_estop;
  if (cmd == SAF_CMD_ESTOP)
    estop = 1;
  else if (cmd == SAF_CMD_CLEAR_FAULT && c->safety.state == SAF_ESTOP &&
           c->pending_command != SAF_CMD_ESTOP)
    estop = 0;
  /* the write (an fsync) costs the loop a few ms: made only when it says
   * something a restart needs. An ESTOP, always; a signed command, when it
   * changes the latch or its counter is ahead of our wall clock (any later
   * start's floor, its wall clock then, already covers a counter behind it) */
  const double wall_us = (now + c->wall_minus_mono) * 1e6;
  if (cmd != SAF_CMD_ESTOP && estop == c->persisted_estop && c->have_wall &&
      (double)c->last_counter <= wall_us)
    return 0;
  if (c->persist(c->persist_ctx, estop, c->last_counter) != 0) {
    c->count.persist_failures++;
    return -1;
  }
  c->persisted_estop = estop;
  return 0;
}

/* Which of two commands in one gap between ticks acts: ESTOP over all;
 * CLEAR_FAULT over ENABLE and DISABLE (an ENABLE right behind it would be
 * refused in ESTOP anyway, and must not leave the state file saying the
 * latch is cleared while it is not). */
static int command_rank(saf_command cmd)
{
  return cmd == SAF_CMD_ESTOP ? 3 : cmd == SAF_CMD_CLEAR_FAULT ? 2 : cmd == SAF_CMD_NONE ? 0 : 1;
}

void CTL_SetVerifier(controller *c, ctl_verify_fn verify, const void *key, int64_t min_counter)
{
  c->verify = verify;
  c->verify_key = key;
  c->last_counter = min_counter;
}

/* Decodes a command packet into *msg (free it with decode_cleanup).
 * Returns 0, or -1 (counted, an event) if it is malformed or names no
 * command. lcm-gen's decoder (LCM 1.3.1) mallocs a string's length as the
 * packet states it before checking it against the packet (found by
 * fuzzing): a forged length would allocate up to 2 GiB, locked by mlockall.
 * So the reason's length is checked first: fingerprint 8, utime 8, command
 * 1, then the string's int32 length (with its NUL), then counter 8, mac 32. */
static int decode_command(controller *c, const void *data, int len, hexforce_command_t *msg)
{
  const uint8_t *b = data;
  const long need_after = 8 + 32;
  long slen = 0;
  if (len >= 21) {
    slen = (long)((uint32_t)b[17] << 24 | (uint32_t)b[18] << 16 | (uint32_t)b[19] << 8 | b[20]);
    if (slen < 1 || slen > (long)len - 21 - need_after)
      len = -1;
  } else {
    len = -1;
  }
  memset(msg, 0, sizeof *msg);
  if (len < 0 || hexforce_command_t_decode(data, 0, len, msg) < 0) {
    /* lcm-gen's decoder returns early on a truncated packet without freeing
     * the reason it has already allocated (found by fuzzing): free it here,
     * or every malformed command would leak */
    hexforce_command_t_decode_cleanup(msg);
    c->count.commands_rejected++;
    CTL_PushEvent(c, CTL_EV_COMMAND_MALFORMED);
    return -1;
  }
  msg->reason[slen - 1] = '\0';   /* the decoder copies the bytes, NUL or not (fuzzing) */
  if (msg->command < SAF_CMD_ENABLE || msg->command > SAF_CMD_CLEAR_FAULT) {
    c->count.commands_rejected++;
    ctl_event *e = CTL_PushEvent(c, CTL_EV_COMMAND_MALFORMED);
    if (e)
      snprintf(e->reason, sizeof e->reason, "unknown command %d", msg->command);
    hexforce_command_t_decode_cleanup(msg);
    return -1;
  }
  return 0;
}

/* The commands that could start motors (ENABLE, CLEAR_FAULT) must be
 * signed: the MAC first (a forged packet is a bad MAC, whatever its
 * counter), then the counter (above the last accepted, not ahead of our
 * clock), then it is recorded (persist_command). Returns CAU_OK, or the
 * verdict (counted, an event). */
static cau_verdict authenticate(controller *c, const hexforce_command_t *msg, double now)
{
  const saf_command cmd = (saf_command)msg->command;
  cau_verdict verdict = CAU_OK;
  const int64_t prior_counter = c->last_counter;
  if (c->verify) {
    int64_t counter = c->last_counter;
    verdict = c->verify(c->verify_key, msg, &counter);
    if (verdict == CAU_OK && c->have_wall &&
        (double)msg->counter > ((now + c->wall_minus_mono) + CTL_COUNTER_AHEAD_S) * 1e6)
      verdict = CAU_AHEAD;
    if (verdict == CAU_OK)
      c->last_counter = counter;
  } else if (!c->set.allow_unauthenticated) {
    verdict = CAU_UNSIGNED;
  }
  if (verdict == CAU_OK && persist_command(c, cmd, now) != 0) {
    verdict = CAU_NOT_PERSISTED;
    c->last_counter = prior_counter;
  }
  if (verdict == CAU_OK)
    return CAU_OK;
  c->count.commands_rejected++;
  c->count.commands_unsigned += verdict == CAU_UNSIGNED;
  c->count.commands_bad_mac += verdict == CAU_BAD_MAC || verdict == CAU_ERROR;
  c->count.commands_replayed += verdict == CAU_REPLAYED;
  c->count.commands_ahead += verdict == CAU_AHEAD;
  ctl_event *e = CTL_PushEvent(c, CTL_EV_COMMAND_UNAUTHENTICATED);
  if (e) {
    e->command = cmd;
    snprintf(e->reason, sizeof e->reason, "%s%s", CAU_VerdictName(verdict),
             c->verify ? "" : " (no command key configured)");
  }
  return verdict;
}

int CTL_Command(controller *c, const void *data, int len, double now)
{
  c->count.commands_received++;
  hexforce_command_t msg;
  if (decode_command(c, data, len, &msg) != 0)
    return -1;
  const saf_command cmd = (saf_command)msg.command;
  /* the ones that stop motors never wait for a signature */
  if ((cmd == SAF_CMD_ENABLE || cmd == SAF_CMD_CLEAR_FAULT) && authenticate(c, &msg, now) != CAU_OK) {
    hexforce_command_t_decode_cleanup(&msg);
    return -1;
  }
  ctl_event *e;
  /* an e-stop is recorded before it acts; it acts whatever the disk says */
  if (cmd == SAF_CMD_ESTOP && persist_command(c, SAF_CMD_ESTOP, now) != 0) {
    e = CTL_PushEvent(c, CTL_EV_PERSIST_FAILED);
    if (e)
      e->command = SAF_CMD_ESTOP;
  }
  e = CTL_PushEvent(c, CTL_EV_COMMAND);
  if (e) {
    e->command = cmd;
    CTL_CopyReason(e->reason, msg.reason);
  }
  /* an e-stop is never displaced by a later command in the same gap */
  if (command_rank(cmd) >= command_rank(c->pending_command)) {
    c->pending_command = cmd;
    CTL_CopyReason(c->pending_reason, msg.reason);
  }
  hexforce_command_t_decode_cleanup(&msg);
  return 0;
}

int CTL_Feedback(controller *c, int bus, const hf_can_frame *frame, double now)
{
  for (int m = 0; m < JM_MOTORS; m++) {
    const jm_motor *jm = &c->map.motors[m];
    if (jm->bus != bus)
      continue;
    motor_feedback fb = c->feedback[m];
    const int r = jm->driver->decode(&jm->motor, &c->motors[m], frame, now, &fb);
    if (r == MOT_E_NOT_MINE)
      continue;
    if (r == 1) {
      c->feedback[m] = fb;
      c->heard[m] = 1;
    }
    return m;
  }
  if (bus >= 0 && bus < JM_MAX_BUSES) {
    if (c->count.unknown_frames[bus] == c->unknown_logged[bus]) {   /* the first of a burst */
      c->unknown_first_id[bus] = frame->id;
      c->unknown_first_byte[bus] = frame->len > 0 ? frame->data[0] : -1;
    }
    c->count.unknown_frames[bus]++;
  }
  return -1;
}

