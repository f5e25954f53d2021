/* command_gate.c: operator commands decoded, authenticated and recorded
 * before the loop acts on them (daemon/core/command_gate.h). */
#include "daemon/core/command_gate.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config/daemon_settings.h"
#include "daemon/core/log_level.h"

#define CGT_LOG_LINES 3   /* a packet's lines: received, persist failure, refusal */

struct cgt_gate {
  int allow_unauthenticated;
  cgt_verify_fn verify;
  const void *verify_key;
  int64_t last_counter;
  double wall_minus_mono;
  int have_wall;
  cgt_persist_fn persist;
  void *persist_ctx;
  int persisted_estop;
  double persisted_scale;       /* the torque scale the state file holds (1 without one) */
  double scale_ceiling;         /* no SET_TORQUE_SCALE above it (daemon.torque_scale) */
  uint64_t seq;                 /* commands let through */
  uint64_t estop_seq;           /* the last ESTOP let through */
  _Atomic uint64_t taken;       /* the loop has taken up to this one */
  cgt_counters count;
  _Atomic int latch_on_disk;    /* what the state file holds: 1, 0, -1 no state file */
  /* the last commands' outcomes, a seqlock: the gate's thread writes, the
   * loop's reads (CGT_FillStatus) and never waits */
  _Atomic uint64_t ring_seq;    /* odd while an entry is written */
  _Atomic uint64_t ring_n;      /* entries pushed */
  _Atomic uint64_t ring_written;/* outcomes written, pushed or updated */
  struct {
    _Atomic int64_t counter;
    _Atomic int8_t command, outcome;
  } ring[CGT_OUTCOMES];
  uint64_t estop_slot;          /* the last ESTOP let through: its entry, its counter */
  int64_t estop_counter;
  struct {
    int level;
    char text[256];
  } log[CGT_LOG_LINES];
  int nlog, next_log;
};

cgt_gate *CGT_Initialise(int allow_unauthenticated)
{
  cgt_gate *g = calloc(1, sizeof *g);
  if (!g)
    return NULL;
  g->allow_unauthenticated = allow_unauthenticated;
  atomic_init(&g->taken, 0);
  atomic_init(&g->latch_on_disk, -1);
  g->persisted_scale = 1.0;
  g->scale_ceiling = 1.0;
  atomic_init(&g->ring_seq, 0);
  atomic_init(&g->ring_n, 0);
  atomic_init(&g->ring_written, 0);
  return g;
}

void CGT_Finalise(cgt_gate *g)
{
  free(g);
}

void CGT_SetVerifier(cgt_gate *g, cgt_verify_fn verify, const void *key, int64_t min_counter)
{
  g->verify = verify;
  g->verify_key = key;
  g->last_counter = min_counter;
}

void CGT_SetWallClock(cgt_gate *g, double wall_minus_mono)
{
  g->wall_minus_mono = wall_minus_mono;
  g->have_wall = 1;
}

void CGT_SetScaleCeiling(cgt_gate *g, double ceiling)
{
  g->scale_ceiling = ceiling;
}

void CGT_SetPersist(cgt_gate *g, cgt_persist_fn persist, void *ctx, int estop, double torque_scale)
{
  g->persist = persist;
  g->persist_ctx = ctx;
  g->persisted_estop = estop;
  g->persisted_scale = torque_scale;
  atomic_store_explicit(&g->latch_on_disk, persist ? (estop ? 1 : 0) : -1, memory_order_release);
}

/* "accepted", "recorded", ... (status_t's outcome). */
static const char *CGT_OutcomeName(cgt_outcome o)
{
  static const char *const names[CGT_OUTCOME_KINDS] = {
      [CGT_ACCEPTED] = "accepted",
      [CGT_RECORDED] = "recorded",
      [CGT_NOT_RECORDED] = "not_recorded",
      [CGT_REFUSED_UNSIGNED] = "unsigned",
      [CGT_REFUSED_BAD_MAC] = "bad_mac",
      [CGT_REFUSED_REPLAYED] = "replayed",
      [CGT_REFUSED_AHEAD] = "ahead",
      [CGT_REFUSED_NOT_PERSISTED] = "not_persisted",
      [CGT_REFUSED_ERROR] = "error",
      [CGT_REFUSED_INVALID] = "invalid",
  };
  return (unsigned)o < CGT_OUTCOME_KINDS ? names[o] : "unknown";
}

/* A refusal's outcome. */
static cgt_outcome refusal(cau_verdict v)
{
  switch (v) {
  case CAU_UNSIGNED: return CGT_REFUSED_UNSIGNED;
  case CAU_BAD_MAC: return CGT_REFUSED_BAD_MAC;
  case CAU_REPLAYED: return CGT_REFUSED_REPLAYED;
  case CAU_AHEAD: return CGT_REFUSED_AHEAD;
  case CAU_NOT_PERSISTED: return CGT_REFUSED_NOT_PERSISTED;
  default: return CGT_REFUSED_ERROR;
  }
}

/* The outcome into entry `slot` of the ring (a new one when slot is
 * ring_n), as a seqlock's writer: the sequence odd around the entry. */
static void ring_write(cgt_gate *g, uint64_t slot, int64_t counter, int command, cgt_outcome o)
{
  const uint64_t seq = atomic_load_explicit(&g->ring_seq, memory_order_relaxed);
  atomic_store_explicit(&g->ring_seq, seq + 1, memory_order_relaxed);
  atomic_thread_fence(memory_order_release);
  const uint64_t n = atomic_load_explicit(&g->ring_n, memory_order_relaxed);
  atomic_store_explicit(&g->ring[slot % CGT_OUTCOMES].counter, counter, memory_order_relaxed);
  atomic_store_explicit(&g->ring[slot % CGT_OUTCOMES].command, (int8_t)command, memory_order_relaxed);
  atomic_store_explicit(&g->ring[slot % CGT_OUTCOMES].outcome, (int8_t)o, memory_order_relaxed);
  if (slot == n)
    atomic_store_explicit(&g->ring_n, n + 1, memory_order_relaxed);
  atomic_store_explicit(&g->ring_seq, seq + 2, memory_order_release);
  atomic_fetch_add_explicit(&g->ring_written, 1, memory_order_release);
}

/* A new outcome; returns its slot. */
static uint64_t push_outcome(cgt_gate *g, int64_t counter, int command, cgt_outcome o)
{
  const uint64_t slot = atomic_load_explicit(&g->ring_n, memory_order_relaxed);
  ring_write(g, slot, counter, command, o);
  return slot;
}

void CGT_CopyReason(char *dst, const char *src)
{
  size_t i = 0;
  if (src)
    for (; src[i] && i + 1 < CGT_REASON_MAX; i++)
      dst[i] = (src[i] >= 0x20 && src[i] < 0x7F) ? src[i] : '?';   /* keep logs one line */
  dst[i] = '\0';
}

static void add(_Atomic int64_t *n)
{
  atomic_fetch_add_explicit(n, 1, memory_order_relaxed);
}

static void log_line(cgt_gate *g, int level, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static void log_line(cgt_gate *g, int level, const char *fmt, ...)
{
  if (g->nlog >= CGT_LOG_LINES)
    return;
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(g->log[g->nlog].text, sizeof g->log[g->nlog].text, fmt, ap);
  va_end(ap);
  g->log[g->nlog++].level = level;
}

int CGT_NextLog(cgt_gate *g, char *buf, size_t len)
{
  if (g->next_log >= g->nlog)
    return -1;
  snprintf(buf, len, "%s", g->log[g->next_log].text);
  return g->log[g->next_log++].level;
}

/* An ESTOP let through is not yet taken by the loop. */
static int estop_in_flight(const cgt_gate *g)
{
  return g->estop_seq > atomic_load_explicit(&g->taken, memory_order_acquire);
}

/* The latch the command leaves on disk: an ESTOP sets it; a CLEAR_FAULT
 * clears it, unless an ESTOP ahead of it is still in flight (the loop
 * would act on that one last). */
static int latch_after(const cgt_gate *g, saf_command cmd)
{
  if (cmd == SAF_CMD_ESTOP)
    return 1;
  if (cmd == SAF_CMD_CLEAR_FAULT && !estop_in_flight(g))
    return 0;
  return g->persisted_estop;
}

/* Records the latch the command leaves, the counter and the torque scale,
 * before it acts. Returns 0, or -1 if it could not (counted). */
static int persist_command(cgt_gate *g, saf_command cmd, int estop, double scale, double now)
{
  if (!g->persist)
    return 0;
  /* the write is an fsync: made only when it says something a restart
   * needs. An ESTOP, always; a signed command, when it changes the latch or
   * its counter is ahead of our wall clock (any later start's floor, its
   * wall clock then, already covers a counter behind it) */
  const double wall_us = (now + g->wall_minus_mono) * 1e6;
  if (cmd != SAF_CMD_ESTOP && estop == g->persisted_estop && scale == g->persisted_scale &&
      g->have_wall && (double)g->last_counter <= wall_us)
    return 0;
  if (g->persist(g->persist_ctx, estop, g->last_counter, scale) != 0) {
    add(&g->count.persist_failures);
    return -1;
  }
  g->persisted_estop = estop;
  g->persisted_scale = scale;
  atomic_store_explicit(&g->latch_on_disk, estop ? 1 : 0, memory_order_release);
  return 0;
}

void CGT_Malformed(cgt_gate *g)
{
  g->nlog = 0;
  g->next_log = 0;
  add(&g->count.received);
  add(&g->count.rejected);
  log_line(g, SYS_WARNING, "command rejected: packet does not decode as command_t");
}

/* The counter's verdict: the MAC first (a forged packet is a bad MAC,
 * whatever its counter), then above the last accepted, then not ahead of
 * our clock. On CAU_OK the floor is raised. */
static cau_verdict check_signature(cgt_gate *g, const cgt_packet *msg, double now)
{
  if (!g->verify)
    return g->allow_unauthenticated ? CAU_OK : CAU_UNSIGNED;
  int64_t counter = g->last_counter;
  cau_verdict verdict = g->verify(g->verify_key, msg, &counter);
  if (verdict == CAU_OK && g->have_wall &&
      (double)msg->counter > ((now + g->wall_minus_mono) + CGT_COUNTER_AHEAD_S) * 1e6)
    verdict = CAU_AHEAD;
  if (verdict == CAU_OK)
    g->last_counter = counter;
  return verdict;
}

/* ENABLE, CLEAR_FAULT and SET_TORQUE_SCALE, the commands that could start
 * motors or raise their torque: signed, then recorded (persist_command).
 * Returns CAU_OK, or the verdict (counted, logged). */
static cau_verdict authenticate(cgt_gate *g, const cgt_packet *msg, int estop, double now)
{
  const saf_command cmd = (saf_command)msg->command;
  const int64_t prior_counter = g->last_counter;
  const double scale = cmd == SAF_CMD_SET_TORQUE_SCALE ? msg->value : g->persisted_scale;
  cau_verdict verdict = check_signature(g, msg, now);
  if (verdict == CAU_OK && persist_command(g, cmd, estop, scale, now) != 0) {
    verdict = CAU_NOT_PERSISTED;
    g->last_counter = prior_counter;
  }
  if (verdict == CAU_OK)
    return CAU_OK;
  push_outcome(g, msg->counter, msg->command, refusal(verdict));
  add(&g->count.rejected);
  if (verdict == CAU_UNSIGNED)
    add(&g->count.unsigned_);
  if (verdict == CAU_BAD_MAC || verdict == CAU_ERROR)
    add(&g->count.bad_mac);
  if (verdict == CAU_REPLAYED)
    add(&g->count.replayed);
  if (verdict == CAU_AHEAD)
    add(&g->count.ahead);
  log_line(g, SYS_WARNING, "command %s refused: %s%s (only ESTOP and DISABLE are obeyed unsigned)",
           SAF_CommandName(cmd), CAU_VerdictName(verdict),
           g->verify ? "" : " (no command key configured)");
  return verdict;
}

int CGT_Command(cgt_gate *g, const cgt_packet *p, double now, cgt_command *out)
{
  g->nlog = 0;
  g->next_log = 0;
  add(&g->count.received);
  if (p->command < SAF_CMD_ENABLE || p->command > SAF_CMD_SET_TORQUE_SCALE) {
    add(&g->count.rejected);
    log_line(g, SYS_WARNING, "command rejected: unknown command %d", p->command);
    return 0;
  }
  const cgt_packet msg = *p;
  const saf_command cmd = (saf_command)msg.command;
  const int estop = latch_after(g, cmd);
  char reason[CGT_REASON_MAX];
  CGT_CopyReason(reason, msg.reason ? msg.reason : "");
  /* a scale that is no scale is refused before its signature is judged
   * (its counter does not raise the floor) */
  if (cmd == SAF_CMD_SET_TORQUE_SCALE &&
      !(isfinite(msg.value) && msg.value >= DSET_TORQUE_SCALE_MIN && msg.value <= g->scale_ceiling)) {
    push_outcome(g, msg.counter, cmd, CGT_REFUSED_INVALID);
    add(&g->count.rejected);
    log_line(g, SYS_WARNING, "command set_torque_scale refused: %g is not a scale from %g to %g (the "
             "configuration's daemon.torque_scale)", msg.value, DSET_TORQUE_SCALE_MIN, g->scale_ceiling);
    return 0;
  }
  /* the ones that stop motors never wait for a signature */
  if ((cmd == SAF_CMD_ENABLE || cmd == SAF_CMD_CLEAR_FAULT || cmd == SAF_CMD_SET_TORQUE_SCALE) &&
      authenticate(g, &msg, estop, now) != CAU_OK)
    return 0;
  const double value = msg.value;
  const int64_t counter = msg.counter;
  log_line(g, SYS_INFO, "command %s received (%s)", SAF_CommandName(cmd),
           reason[0] ? reason : "no reason given");
  out->command = cmd;
  out->latched = estop;
  out->value = cmd == SAF_CMD_SET_TORQUE_SCALE ? value : 0.0;
  out->seq = ++g->seq;
  memcpy(out->reason, reason, sizeof out->reason);
  const uint64_t slot = push_outcome(g, counter, cmd, CGT_ACCEPTED);
  if (cmd == SAF_CMD_ESTOP) {
    g->estop_seq = out->seq;
    g->estop_slot = slot;
    g->estop_counter = counter;
  }
  return 1;
}

/* The last ESTOP's outcome, now that its latch is recorded or not (its
 * entry, unless 16 newer outcomes have taken its place). */
static void estop_outcome(cgt_gate *g, cgt_outcome o)
{
  const uint64_t n = atomic_load_explicit(&g->ring_n, memory_order_relaxed);
  if (n > g->estop_slot && n - g->estop_slot <= CGT_OUTCOMES)
    ring_write(g, g->estop_slot, g->estop_counter, SAF_CMD_ESTOP, o);
}

int CGT_RecordEstop(cgt_gate *g, double now)
{
  if (!g->persist) {
    estop_outcome(g, CGT_NOT_RECORDED);   /* no state file: said at every start */
    return 0;
  }
  if (persist_command(g, SAF_CMD_ESTOP, 1, g->persisted_scale, now) == 0) {
    estop_outcome(g, CGT_RECORDED);
    return 0;
  }
  estop_outcome(g, CGT_NOT_RECORDED);
  log_line(g, SYS_ERR, "state file not written (%lld time(s)): the estop acted, but would not "
           "survive a restart",
           (long long)atomic_load_explicit(&g->count.persist_failures, memory_order_relaxed));
  return -1;
}

void CGT_Taken(cgt_gate *g, uint64_t seq)
{
  atomic_store_explicit(&g->taken, seq, memory_order_release);
}

const cgt_counters *CGT_Counters(const cgt_gate *g)
{
  return &g->count;
}

static int64_t get(const _Atomic int64_t *n)
{
  return atomic_load_explicit(n, memory_order_relaxed);
}

/* The ring as it is, as a seqlock's reader: 0, or -1 if the writer was at
 * it (o is then partly written: not to be used). */
static int read_outcomes(const cgt_gate *g, cgt_outcomes *o)
{
  const uint64_t seq = atomic_load_explicit(&g->ring_seq, memory_order_acquire);
  if (seq & 1)
    return -1;
  const uint64_t n = atomic_load_explicit(&g->ring_n, memory_order_relaxed);
  const uint64_t k = n < CGT_OUTCOMES ? n : CGT_OUTCOMES;
  for (uint64_t i = 0; i < k; i++) {
    const uint64_t slot = (n - k + i) % CGT_OUTCOMES;
    o->counter[i] = atomic_load_explicit(&g->ring[slot].counter, memory_order_relaxed);
    o->command[i] = atomic_load_explicit(&g->ring[slot].command, memory_order_relaxed);
    o->name[i] = CGT_OutcomeName(
        (cgt_outcome)atomic_load_explicit(&g->ring[slot].outcome, memory_order_relaxed));
  }
  o->n = (int)k;
  atomic_thread_fence(memory_order_acquire);
  return atomic_load_explicit(&g->ring_seq, memory_order_relaxed) == seq ? 0 : -1;
}

uint64_t CGT_OutcomeGeneration(const cgt_gate *g)
{
  return atomic_load_explicit(&g->ring_written, memory_order_acquire);
}

/* The latch the state file holds: 1, 0, or -1 when there is no state
 * file (no persist hook). Any thread. */
static int latched_on_disk(const cgt_gate *g)
{
  return atomic_load_explicit(&g->latch_on_disk, memory_order_acquire);
}

void CGT_FillStatus(const cgt_gate *g, cgt_status *st)
{
  cgt_outcomes now;
  for (int attempt = 0; attempt < 3; attempt++)   /* a writer is one entry: never long */
    if (read_outcomes(g, &now) == 0) {
      st->outcomes = now;
      break;
    }
  st->estop_recorded = latched_on_disk(g);
  st->commands_received = get(&g->count.received);
  st->commands_rejected = get(&g->count.rejected);
  st->commands_unsigned = get(&g->count.unsigned_);
  st->commands_bad_mac = get(&g->count.bad_mac);
  st->commands_replayed = get(&g->count.replayed);
}

