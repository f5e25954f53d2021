/* controller.c: one control tick, from the newest body state to frames. */
#include "daemon/controller.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "hexforce_body_state_t.h"
#include "hexforce_command_t.h"

/* A bus that reported bus-off this recently (s) is faulted. */
#define BUS_OFF_HOLD 0.1

/* --- events ---------------------------------------------------------------- */

static ctl_event *push_event(controller *c, ctl_event_kind kind)
{
  if (c->ev_head - c->ev_tail >= CTL_EVENTS) {
    c->events_lost++;
    return NULL;
  }
  ctl_event *e = &c->events[c->ev_head % CTL_EVENTS];
  c->ev_head++;
  e->kind = kind;
  e->tick = c->tick;
  e->reason[0] = '\0';
  e->command = SAF_CMD_NONE;
  e->fault = SAF_F_COUNT;
  return e;
}

static void copy_reason(char *dst, const char *src)
{
  size_t i = 0;
  if (src)
    for (; src[i] && i + 1 < CTL_REASON_MAX; i++)
      dst[i] = (src[i] >= 0x20 && src[i] < 0x7F) ? src[i] : '?';   /* keep logs one line */
  dst[i] = '\0';
}

/* --- set-up ---------------------------------------------------------------- */

int CTL_Initialise(controller *c, const hf_robot *robot, const jm_map *map,
                   const hf_daemon_settings *set, int dry_run, char *err, size_t err_len)
{
  memset(c, 0, sizeof *c);
  char why[256];
  if (ROB_Validate(robot, why, sizeof why) != 0) {
    snprintf(err, err_len, "robot model: %s", why);
    return -1;
  }
  if (JM_Check(map, why, sizeof why) != 0) {
    snprintf(err, err_len, "joint map: %s", why);
    return -1;
  }
  double tau_max[JM_MOTORS];
  for (int m = 0; m < JM_MOTORS; m++)
    tau_max[m] = robot->leg[m / 3].tau_max[m % 3];
  if (JM_CheckTorqueLimits(map, tau_max, why, sizeof why) != 0) {
    snprintf(err, err_len, "torque limits: %s", why);
    return -1;
  }
  c->robot = *robot;
  c->map = *map;
  c->set = *set;
  for (int m = 0; m < JM_MOTORS; m++) {   /* the bring-up's budget, per step */
    c->map.motors[m].motor.step_timeout = set->bringup_timeout_s;
    c->map.motors[m].motor.step_tries = set->bringup_tries;
  }
  c->dry_run = dry_run;
  c->solver = FD_Create();
  if (!c->solver) {
    snprintf(err, err_len, "out of memory");
    return -1;
  }
  GL_Init(&c->latch);
  SAF_Init(&c->safety, set->auto_recover);
  for (int m = 0; m < JM_MOTORS; m++)
    MOT_InitState(&c->motors[m]);
  c->body_rx_time = -1.0;
  c->last_disable_time = -1e9;
  for (int m = 0; m < JM_MOTORS; m++)
    c->reset_time[m] = -1.0;
  for (int b = 0; b < JM_MAX_BUSES; b++)
    c->unknown_log_time[b] = -1e9;
  for (int r = 0; r < BIN_R_COUNT; r++)
    c->last_reject_log[r] = -1e9;
  c->forces.reason = c->forces_reason;
  return 0;
}

void CTL_Finalise(controller *c)
{
  FD_Destroy(c->solver);
  c->solver = NULL;
}

/* --- input between ticks ------------------------------------------------------ */

static void count_reject(controller *c, const bin_verdict *v, double now)
{
  c->rejects[v->reason]++;
  if (now - c->last_reject_log[v->reason] >= 1.0) {
    c->last_reject_log[v->reason] = now;
    ctl_event *e = push_event(c, CTL_EV_REJECT);
    if (e)
      e->verdict = *v;
  }
}

void CTL_BodyState(controller *c, const void *data, int len, double now)
{
  c->inputs_received++;
  hexforce_body_state_t msg;
  bin_verdict v;
  /* body_state_t has no strings or variable arrays: decoding allocates
   * nothing. A packet of another type fails on the fingerprint. */
  if (len < 0 || hexforce_body_state_t_decode(data, 0, len, &msg) < 0) {
    v.reason = BIN_R_MALFORMED;
    v.leg = 0;
    v.field = NULL;
    v.value = len;
    c->body_verdict = v;
    count_reject(c, &v, now);
    return;
  }
  /* a stale input (upstream restarted) resets the seq check */
  const int have_seq = c->have_seq && c->body_rx_time >= 0.0 &&
                       now - c->body_rx_time <= c->set.input_timeout_s;
  fd_problem p;
  if (BIN_Convert(&msg, c->last_seq, have_seq, c->set.quaternion_tolerance, &p, &v) != BIN_OK) {
    /* a duplicate or an older state (multicast may repeat or reorder) is
     * dropped and counted, but it says nothing against the newest one */
    if (v.reason != BIN_R_SEQ)
      c->body_verdict = v;
    count_reject(c, &v, now);
    return;
  }
  if (c->body_pending)
    c->inputs_superseded++;   /* the previous one was never used by a tick */
  c->body = msg;
  c->body_verdict = v;
  c->problem = p;
  c->body_rx_time = now;
  c->have_body = 1;
  c->body_pending = 1;
  c->last_seq = msg.seq;
  c->have_seq = 1;
}

static void record_transitions(controller *c, const char *command_reason);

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
  record_transitions(c, "restored");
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
    c->persist_failures++;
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

void CTL_SetCommandKey(controller *c, const cau_key *key, int64_t min_counter)
{
  c->key = *key;
  c->have_key = 1;
  c->last_counter = min_counter;
}

int CTL_Command(controller *c, const void *data, int len, double now)
{
  c->commands_received++;
  /* lcm-gen's decoder (LCM 1.3.1) mallocs a string's length as the packet
   * states it before checking it against the packet (found by fuzzing): a
   * forged length would allocate up to 2 GiB, locked by mlockall. So the
   * reason's length is checked first: fingerprint 8, utime 8, command 1,
   * then the string's int32 length (with its NUL), then counter 8, mac 32. */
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
  hexforce_command_t msg;
  memset(&msg, 0, sizeof msg);
  if (len < 0 || hexforce_command_t_decode(data, 0, len, &msg) < 0) {
    /* lcm-gen's decoder returns early on a truncated packet without freeing
     * the reason it has already allocated (found by fuzzing): free it here,
     * or every malformed command would leak */
    hexforce_command_t_decode_cleanup(&msg);
    c->commands_rejected++;
    push_event(c, CTL_EV_COMMAND_MALFORMED);
    return -1;
  }
  msg.reason[slen - 1] = '\0';   /* the decoder copies the bytes, NUL or not (fuzzing) */
  const int cmd = msg.command;
  ctl_event *e;
  if (cmd < SAF_CMD_ENABLE || cmd > SAF_CMD_CLEAR_FAULT) {
    c->commands_rejected++;
    e = push_event(c, CTL_EV_COMMAND_MALFORMED);
    if (e)
      snprintf(e->reason, sizeof e->reason, "unknown command %d", cmd);
    hexforce_command_t_decode_cleanup(&msg);
    return -1;
  }
  /* the commands that could start motors must be signed; the ones that
   * stop them never wait for a signature */
  if (cmd == SAF_CMD_ENABLE || cmd == SAF_CMD_CLEAR_FAULT) {
    cau_verdict verdict = CAU_OK;
    const int64_t prior_counter = c->last_counter;
    if (c->have_key) {
      /* the MAC first (a forged packet is a bad MAC, whatever its counter),
       * then the counter: above the last accepted, not ahead of our clock */
      int64_t counter = c->last_counter;
      verdict = CAU_Verify(&c->key, &msg, &counter);
      if (verdict == CAU_OK && c->have_wall &&
          (double)msg.counter > ((now + c->wall_minus_mono) + CTL_COUNTER_AHEAD_S) * 1e6)
        verdict = CAU_AHEAD;
      if (verdict == CAU_OK)
        c->last_counter = counter;
    } else if (!c->set.allow_unauthenticated) {
      verdict = CAU_UNSIGNED;
    }
    if (verdict == CAU_OK && persist_command(c, (saf_command)cmd, now) != 0) {
      verdict = CAU_NOT_PERSISTED;
      c->last_counter = prior_counter;
    }
    if (verdict != CAU_OK) {
      c->commands_rejected++;
      c->commands_unsigned += verdict == CAU_UNSIGNED;
      c->commands_bad_mac += verdict == CAU_BAD_MAC || verdict == CAU_ERROR;
      c->commands_replayed += verdict == CAU_REPLAYED;
      c->commands_ahead += verdict == CAU_AHEAD;
      e = push_event(c, CTL_EV_COMMAND_UNAUTHENTICATED);
      if (e) {
        e->command = (saf_command)cmd;
        snprintf(e->reason, sizeof e->reason, "%s%s", CAU_VerdictName(verdict),
                 c->have_key ? "" : " (no command key configured)");
      }
      hexforce_command_t_decode_cleanup(&msg);
      return -1;
    }
  }
  /* an e-stop is recorded before it acts; it acts whatever the disk says */
  if (cmd == SAF_CMD_ESTOP && persist_command(c, SAF_CMD_ESTOP, now) != 0) {
    e = push_event(c, CTL_EV_PERSIST_FAILED);
    if (e)
      e->command = SAF_CMD_ESTOP;
  }
  e = push_event(c, CTL_EV_COMMAND);
  if (e) {
    e->command = (saf_command)cmd;
    copy_reason(e->reason, msg.reason);
  }
  /* an e-stop is never displaced by a later command in the same gap */
  if (command_rank((saf_command)cmd) >= command_rank(c->pending_command)) {
    c->pending_command = (saf_command)cmd;
    copy_reason(c->pending_reason, msg.reason);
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
    if (c->unknown_frames[bus] == c->unknown_logged[bus]) {   /* the first of a burst */
      c->unknown_first_id[bus] = frame->id;
      c->unknown_first_byte[bus] = frame->len > 0 ? frame->data[0] : -1;
    }
    c->unknown_frames[bus]++;
  }
  return -1;
}

/* --- the tick ---------------------------------------------------------------- */

static void add_frames(const controller *c, ctl_output *out, int bus, int n)
{
  (void)c;
  if (n > 0)
    out->nframes[bus] += n;
}

static int room(const ctl_output *out, int bus)
{
  return CTL_MAX_FRAMES - out->nframes[bus];
}

static hf_can_frame *slot(ctl_output *out, int bus)
{
  return &out->frames[bus][out->nframes[bus]];
}

/* A drive fault motor m reports now (CTL_MF_DRIVE_ERROR or
 * CTL_MF_CIA_FAULT, with its value), or 0. */
static int drive_fault(const controller *c, int m, double *value)
{
  const jm_motor *jm = &c->map.motors[m];
  uint32_t code = 0;
  const int kind = jm->driver->fault(&c->motors[m], c->heard[m] ? &c->feedback[m] : NULL, &code);
  *value = code;
  return kind == MOT_FAULT_STATE ? CTL_MF_CIA_FAULT : kind == MOT_FAULT_ERROR_CODE ? CTL_MF_DRIVE_ERROR : 0;
}

static void enable_all(controller *c, double now, ctl_output *out)
{
  for (int m = 0; m < JM_MOTORS; m++) {
    const jm_motor *jm = &c->map.motors[m];
    add_frames(c, out, jm->bus,
               jm->driver->enable(&jm->motor, &c->motors[m], slot(out, jm->bus), room(out, jm->bus)));
  }
  c->motors_enabled = 1;
  c->enable_time = now;
  for (int m = 0; m < JM_MOTORS; m++) {
    c->nmt_operational[m] = c->rebooted[m] = c->reinit_pending[m] = 0;
    c->reinit_heartbeat[m] = now;
  }
}

/* A rebooted CiA 402 drive gets its enable frames again (mode SDO, NMT
 * start, shutdown): the enable sequence then follows its statusword. */
static void reinitialise_rebooted(controller *c, ctl_output *out)
{
  for (int m = 0; m < JM_MOTORS; m++) {
    if (!c->reinit_pending[m])
      continue;
    c->reinit_pending[m] = 0;
    c->nmt_operational[m] = 0;
    const jm_motor *jm = &c->map.motors[m];
    add_frames(c, out, jm->bus,
               jm->driver->enable(&jm->motor, &c->motors[m], slot(out, jm->bus), room(out, jm->bus)));
  }
}

/* One cycle of every drive's bring-up (the drivers that have one): its
 * requests and retries go out before this tick's setpoints; a failure
 * shows as a motor fault from the next tick on. */
static void poll_bringups(controller *c, double now, ctl_output *out)
{
  for (int m = 0; m < JM_MOTORS; m++) {
    const jm_motor *jm = &c->map.motors[m];
    if (!jm->driver->poll)
      continue;
    const int n = jm->driver->poll(&jm->motor, &c->motors[m], now, slot(out, jm->bus),
                                   room(out, jm->bus));
    add_frames(c, out, jm->bus, n);
  }
}

/* Motor m is still being brought up (its driver has a bring-up that has
 * not reached ready): no process data or heartbeat is expected yet. */
static int bringing_up(const controller *c, int m)
{
  return c->map.motors[m].driver->poll && c->motors[m].bringup != MOT_BU_READY &&
         c->motors[m].bringup != MOT_BU_FAILED;
}

/* A signed CLEAR_FAULT: every latched drive fault gets one fault reset (the
 * driver's slot) and is forgotten; a fault the drive still reports in
 * process data received after the reset latches again. Returns the number
 * of motors reset. */
static int reset_drive_faults(controller *c, double now, ctl_output *out)
{
  int n = 0;
  for (int m = 0; m < JM_MOTORS; m++) {
    const jm_motor *jm = &c->map.motors[m];
    int reset = 0;
    /* latched only: a drive whose reset is on its way (its last report
     * predates it) is not reset twice by a repeated command */
    if (c->drive_latched & 1u << m) {
      add_frames(c, out, jm->bus, jm->driver->fault_reset(&jm->motor, &c->motors[m],
                                                          slot(out, jm->bus), room(out, jm->bus)));
      c->feedback[m].has_error = 0;   /* the next reply says whether it is gone */
      c->feedback[m].error = 0;
      c->reset_time[m] = now;
      c->cleared_since_reset[m] = 0;
      reset = 1;
    }
    /* a failed bring-up starts again (a drive in fault keeps the reset
     * asked above: it goes out once the drive is operational) */
    if (c->motors_enabled && c->motors[m].bringup == MOT_BU_FAILED) {
      add_frames(c, out, jm->bus, jm->driver->enable(&jm->motor, &c->motors[m],
                                                     slot(out, jm->bus), room(out, jm->bus)));
      if (c->reset_time[m] < now && reset)
        c->reset_time[m] = now;
      reset = 1;
    }
    n += reset;
  }
  c->drive_latched = 0;
  return n;
}

/* The frames that close the cycle on every bus whose drives need them
 * (CiA 402: SYNC, which applies the synchronous RPDOs), after the cycle's
 * frames: without them a drive never applies its process data, a
 * disable's included. A bus has one protocol (JM_Check). */
static void sync_buses(const controller *c, ctl_output *out)
{
  for (int b = 0; b < c->map.nbus; b++) {
    for (int m = 0; m < JM_MOTORS; m++) {
      const motor_driver *d = c->map.motors[m].driver;
      if (c->map.motors[m].bus != b || !d->sync)
        continue;
      add_frames(c, out, b, d->sync(slot(out, b), room(out, b)));
      break;
    }
  }
}

static void disable_all(controller *c, double now, ctl_output *out)
{
  for (int m = 0; m < JM_MOTORS; m++) {
    const jm_motor *jm = &c->map.motors[m];
    add_frames(c, out, jm->bus,
               jm->driver->disable(&jm->motor, &c->motors[m], slot(out, jm->bus), room(out, jm->bus)));
  }
  sync_buses(c, out);   /* the disable RPDOs take effect at the SYNC */
  c->motors_enabled = 0;
  c->last_disable_time = now;
}

/* Damping for motor m, joint side: no stiffness, no torque, Kd only; q at
 * the measured position so that a drive that applies Kp anyway holds still.
 * (A CiA 402 drive takes no gains: encode_all turns the Kd into the torque
 * -Kd qd from its last reported velocity.) */
/* Motor m's feedback is usable at `now`: heard, and its process data no
 * older than motor_timeout_ms (docs/design.md section 5: no computation uses
 * older feedback). Without a timeout (0) any feedback heard counts. */
static int fresh(const controller *c, int m, double now)
{
  if (!c->heard[m])
    return 0;
  return !(c->set.motor_timeout_s > 0.0) || MOT_Age(&c->motors[m], now) <= c->set.motor_timeout_s;
}

static motor_setpoint damping(const controller *c, int m, double now)
{
  motor_setpoint sp = {0.0, 0.0, 0.0, c->set.damping_kd, 0.0};
  if (fresh(c, m, now)) {
    motor_feedback joint;
    JM_ToJoint(&c->map.motors[m], &c->feedback[m], &joint);
    if (isfinite(joint.q))
      sp.q = joint.q;

  }
  return sp;
}

/* The setpoint of every joint from this tick's forces, per leg mode. */
static void mode_setpoints(controller *c, motor_setpoint sp[JM_MOTORS])
{
  const fd_result *r = &c->result;
  for (int leg = 0; leg < HF_LEGS; leg++)
    for (int j = 0; j < HF_JOINTS; j++) {
      motor_setpoint *s = &sp[3 * leg + j];
      s->q = r->joints[leg][j];
      s->qd = 0.0;
      if (c->problem.mode[leg] == HF_MODE_SWING) {
        s->kp = c->set.swing_kp;
        s->kd = c->set.swing_kd;
        s->tau = 0.0;
      } else {   /* stance: the solver's torque; unloading: latched force x delta */
        s->kp = 0.0;
        s->kd = c->set.stance_kd;
        s->tau = r->torques[leg][j];
      }
    }
}

/* Encodes sp (joint side) for every motor: joint torque limits first, a
 * non-finite setpoint replaced by damping, then the drive's own ranges. */
static void encode_all(controller *c, double now, const motor_setpoint sp[JM_MOTORS],
                       ctl_output *out)
{
  for (int m = 0; m < JM_MOTORS; m++) {
    const jm_motor *jm = &c->map.motors[m];
    /* a drive enabled on this tick already got its process data (CiA 402:
     * RPDO1 shutdown) with the enable frames: a second one would say nothing new */
    if (jm->driver->enable_sends_process_data && c->motors_enabled && c->enable_time == now) {
      c->sent[m] = (motor_setpoint){0.0, 0.0, 0.0, 0.0, 0.0};
      c->clamped[m] = MOT_NOT_ENABLED;
      continue;
    }
    motor_setpoint js = sp[m];
    unsigned clamp = 0;
    if (!(isfinite(js.q) && isfinite(js.qd) && isfinite(js.kp) && isfinite(js.kd) &&
          isfinite(js.tau))) {
      js = damping(c, m, now);
      c->setpoints_replaced++;
    }
    /* a drive that takes a torque alone (CiA 402 cyclic synchronous
     * torque) gets no gains: the position loop of a swing leg (and any Kd)
     * is closed here, on its last reported position and velocity */
    if (jm->driver->torque_only && fresh(c, m, now) && (js.kp != 0.0 || js.kd != 0.0)) {
      motor_feedback joint;
      JM_ToJoint(jm, &c->feedback[m], &joint);
      if (isfinite(joint.q) && isfinite(joint.qd))
        js.tau += js.kp * (js.q - joint.q) + js.kd * (js.qd - joint.qd);
    }
    const double lim = c->robot.leg[m / 3].tau_max[m % 3];
    if (js.tau > lim || js.tau < -lim) {
      js.tau = js.tau > 0 ? lim : -lim;
      clamp |= MOT_CLAMP_TAU;
    }
    motor_setpoint ms;
    JM_ToMotor(jm, &js, &ms);
    unsigned drive_clamp = 0;
    int n = jm->driver->encode(&jm->motor, &c->motors[m], &ms, slot(out, jm->bus),
                               room(out, jm->bus), &drive_clamp);
    if (n == MOT_E_NOT_FINITE) {   /* the mapping made it non-finite (cannot with a checked map) */
      js = damping(c, m, now);
      JM_ToMotor(jm, &js, &ms);
      c->setpoints_replaced++;
      n = jm->driver->encode(&jm->motor, &c->motors[m], &ms, slot(out, jm->bus),
                             room(out, jm->bus), &drive_clamp);
    }
    add_frames(c, out, jm->bus, n);
    clamp |= drive_clamp;
    if (clamp & (MOT_CLAMP_Q | MOT_CLAMP_QD | MOT_CLAMP_KP | MOT_CLAMP_KD | MOT_CLAMP_TAU))
      c->setpoints_clamped++;
    c->sent[m] = js;
    c->clamped[m] = clamp;
  }
  sync_buses(c, out);
}

/* The torque each drive adds to a loaded leg's feed-forward: the stance
 * Kd against the joint's measured velocity (fresh feedback only; without
 * it, none is known: 0). The solve keeps |tau| + this within tau_max. */
static void drive_margins(controller *c, double now)
{
  for (int m = 0; m < JM_MOTORS; m++) {
    double margin = 0.0;
    if (fresh(c, m, now)) {
      motor_feedback joint;
      JM_ToJoint(&c->map.motors[m], &c->feedback[m], &joint);
      if (isfinite(joint.qd))
        margin = c->set.stance_kd * fabs(joint.qd);
    }
    c->problem.tau_margin[m / 3][m % 3] = margin;
  }
}

static void solve(controller *c, double now)
{
  drive_margins(c, now);
  GL_Prepare(&c->latch, c->solver, &c->robot, &c->problem, HF_METHOD_AUTO, &c->latch_scratch);
  FD_Solve(c->solver, &c->robot, &c->problem, HF_METHOD_AUTO, &c->result);
  GL_Record(&c->latch, &c->problem, &c->result);
  c->result_valid = 1;
}

static void solver_detail(ctl_fault_detail *d, const fd_result *r)
{
  d->from_solver = 1;
  d->status = r->status;
  d->reason = r->reason;
  d->reason_leg = r->reason_leg;
  d->reason_joint = r->reason_joint;
  d->reason_value = r->reason_value;
  d->bind[0] = r->bind[0];
  d->bind[1] = r->bind[1];
}

/* Follows motor m's NMT heartbeats once its bring-up is done: a boot-up
 * (0x00) or pre-operational (0x7F) heartbeat after that means the drive
 * rebooted (and lost its configuration): it is brought up again, once per
 * such heartbeat, and stays "rebooted" until that bring-up is done.
 * Heartbeats from before the bring-up finished (pre-operational, as it
 * asked) do not count. */
static void track_nmt(controller *c, int m, double now)
{
  const motor_state *ms = &c->motors[m];
  if (ms->bringup == MOT_BU_READY && !c->nmt_operational[m]) {
    c->nmt_operational[m] = 1;
    c->ready_time[m] = now;
    c->rebooted[m] = 0;
    c->reinit_heartbeat[m] = ms->last_heartbeat;
  }
  if (!c->nmt_operational[m] || !ms->have_nmt || !(ms->last_heartbeat > c->reinit_heartbeat[m]))
    return;
  if (ms->nmt_state == 0x00 || ms->nmt_state == 0x7F) {
    c->rebooted[m] = 1;
    c->reinit_pending[m] = 1;
    c->nmt_operational[m] = 0;
    c->reinit_heartbeat[m] = ms->last_heartbeat;
  }
}

/* The motor faults of this tick into *d: the first found, most severe
 * class first (latched drive faults, silence, heartbeats, a reboot, a drive
 * fault last reported before its reset went out). Latches new drive faults.
 * Returns 1 if any. */
static int motor_faults(controller *c, double now, ctl_fault_detail *d)
{
  int code = 0, motor = -1, latched = 0;
  double value = 0.0;
  int after_reset = -1;
  double after_reset_value = 0.0;
  for (int m = 0; m < JM_MOTORS; m++) {
    double v;
    const int df = drive_fault(c, m, &v);
    /* after a reset (from when it is sent: one waiting for the drive to be
     * operational is not sent yet), the drive's reports may still predate it
     * (a report sampled before its next cycle, or a backlog of them): the
     * fault is active but not latched again until the drive has reported no
     * fault once (a fault after that is a new one), or the reset has had its
     * bring-up step's budget (bringup_timeout_ms x bringup_tries) to act */
    if (c->motors[m].fault_reset_request)
      c->reset_time[m] = now;
    if (!df && c->reset_time[m] >= 0.0 && c->motors[m].last_rx > c->reset_time[m])
      c->cleared_since_reset[m] = 1;   /* a report received since says no fault */
    if (df && c->reset_time[m] >= 0.0 && !c->cleared_since_reset[m] &&
        now - c->reset_time[m] <= c->set.bringup_timeout_s * c->set.bringup_tries) {
      if (after_reset < 0) {
        after_reset = m;
        after_reset_value = v;
      }
    } else if (df && !(c->drive_latched & 1u << m)) {
      c->drive_latched |= 1u << m;
      c->latch_code[m] = df;
      c->latch_value[m] = v;
    }
    if (c->motors_enabled && c->map.motors[m].driver->heartbeats)
      track_nmt(c, m, now);
  }
  for (int m = 0; m < JM_MOTORS && !code; m++)
    if (c->drive_latched & 1u << m) {
      code = c->latch_code[m]; motor = m; value = c->latch_value[m]; latched = 1;
    }
  /* liveness: only once enabled, after one timeout of grace for the replies */
  const int live_check = c->motors_enabled && !c->dry_run;
  const double since_enable = now - c->enable_time;
  for (int m = 0; m < JM_MOTORS && !code && live_check; m++) {
    const motor_state *ms = &c->motors[m];
    if (ms->bringup == MOT_BU_FAILED && c->map.motors[m].driver->poll) {
      code = CTL_MF_BRINGUP; motor = m; value = ms->sdo_abort; latched = 1;
    }
  }
  for (int m = 0; m < JM_MOTORS && !code && live_check; m++) {
    if (bringing_up(c, m))   /* its own timeouts judge it until then */
      continue;
    const double a = MOT_Age(&c->motors[m], now);
    if (c->set.motor_timeout_s > 0.0 && since_enable > c->set.motor_timeout_s &&
        a > c->set.motor_timeout_s) {
      code = CTL_MF_SILENT; motor = m; value = isfinite(a) ? a : -1.0;
    }
  }
  for (int m = 0; m < JM_MOTORS && !code && live_check; m++) {
    if (!c->map.motors[m].driver->heartbeats)
      continue;
    if (c->rebooted[m]) {   /* until its new bring-up is done */
      code = CTL_MF_REBOOTED; motor = m; value = c->motors[m].nmt_state;
      break;
    }
    if (bringing_up(c, m))
      continue;
    const double a = MOT_HeartbeatAge(&c->motors[m], now);
    /* one timeout of grace from the end of its bring-up, which sets the
     * heartbeat producer (0x1017) */
    if (c->set.heartbeat_timeout_s > 0.0 && c->nmt_operational[m] &&
        now - c->ready_time[m] > c->set.heartbeat_timeout_s && a > c->set.heartbeat_timeout_s) {
      code = CTL_MF_HEARTBEAT; motor = m; value = isfinite(a) ? a : -1.0;
    }
  }
  if (!code && after_reset >= 0) {
    double v;
    code = drive_fault(c, after_reset, &v); motor = after_reset; value = after_reset_value;
  }
  if (!code)
    return 0;
  d->motor = motor + 1;
  d->code = code;
  d->value = value;
  d->latched = latched;
  return 1;
}

/* The faults of this tick, with their details. */
static uint32_t evaluate_faults(controller *c, double now, const ctl_bus_health *health)
{
  uint32_t f = 0;
  ctl_fault_detail *d = c->fault_detail;
  const double age = c->have_body ? now - c->body_rx_time : -1.0;
  if (!c->have_body || age > c->set.input_timeout_s) {
    f |= 1u << SAF_F_STALE;
    d[SAF_F_STALE].value = age;
  }
  if (c->body_verdict.reason != BIN_OK) {
    f |= 1u << SAF_F_INVALID;
    d[SAF_F_INVALID].from_solver = 0;
    d[SAF_F_INVALID].input = c->body_verdict;
  } else if (c->result_valid && c->result.status == FD_INVALID) {
    f |= 1u << SAF_F_INVALID;
    solver_detail(&d[SAF_F_INVALID], &c->result);
  }
  if (c->result_valid && !(f & (1u << SAF_F_STALE))) {
    if (c->result.status == FD_UNREACHABLE) {
      f |= 1u << SAF_F_UNREACHABLE;
      solver_detail(&d[SAF_F_UNREACHABLE], &c->result);
    }
    if (c->result.status == FD_INFEASIBLE || c->result.status == FD_DEGENERATE) {
      if (c->infeasible_run > c->set.infeasible_cycles) {
        f |= 1u << SAF_F_INFEASIBLE;
        solver_detail(&d[SAF_F_INFEASIBLE], &c->result);
        d[SAF_F_INFEASIBLE].cycles = c->infeasible_run;
      }
    }
  }
  if (motor_faults(c, now, &d[SAF_F_MOTOR]))
    f |= 1u << SAF_F_MOTOR;
  if (health) {
    for (int b = 0; b < c->map.nbus; b++) {
      if (health[b].bus_off != c->bus_off_seen[b]) {
        c->bus_off_seen[b] = health[b].bus_off;
        c->bus_off_time[b] = now;
      }
      const int off = c->bus_off_time[b] > 0.0 && now - c->bus_off_time[b] < BUS_OFF_HOLD;
      if (health[b].down || off) {
        f |= 1u << SAF_F_BUS;
        d[SAF_F_BUS].bus = b + 1;
        d[SAF_F_BUS].code = health[b].down ? CTL_BF_DOWN : CTL_BF_BUS_OFF;
        break;
      }
    }
  }
  return f;
}

static void record_transitions(controller *c, const char *command_reason)
{
  for (int i = 0; i < c->safety.nstep; i++) {
    ctl_event *e = push_event(c, CTL_EV_TRANSITION);
    if (!e)
      continue;
    e->transition = c->safety.step[i];
    e->command = e->transition.command;
    e->fault = e->transition.fault;
    if (e->transition.cause == SAF_CAUSE_COMMAND)
      copy_reason(e->reason, command_reason);
    if (e->fault < SAF_F_COUNT)
      e->detail = c->fault_detail[e->fault];
  }
}

static void fill_forces_message(controller *c, double now)
{
  hexforce_force_distribution_t *m = &c->forces;
  m->utime = (int64_t)(now * 1e6);
  m->body_seq = c->have_body ? c->body.seq : -1;
  memcpy(m->forces, c->result.forces, sizeof m->forces);
  m->method = c->result.method == HF_METHOD_QP ? HEXFORCE_FORCE_DISTRIBUTION_T_QP
                                               : HEXFORCE_FORCE_DISTRIBUTION_T_REDUCED;
  m->status = (int8_t)c->result.status;
  /* the reason text is written outside the tick (CTL_FillStatus) */
  m->objective = c->result.objective;
  m->residual = c->result.residual;
}

void CTL_Tick(controller *c, double now, const ctl_bus_health *health, ctl_output *out)
{
  c->tick++;
  for (int b = 0; b < JM_MAX_BUSES; b++)
    out->nframes[b] = 0;

  /* 1. the newest valid body state, if a new one came: IK and forces */
  const int64_t t0 = c->clock_ns ? c->clock_ns() : 0;
  if (c->body_pending) {
    c->body_pending = 0;
    c->inputs_used++;
    solve(c, now);
  }
  const int64_t t1 = c->clock_ns ? c->clock_ns() : 0;
  c->stage_ns[CTL_STAGE_SOLVE] = t1 - t0;
  c->forces.solve_ns = t1 - t0;
  if (c->result_valid && c->result.status != FD_OK) {
    c->infeasible_run++;
    c->infeasible_ticks++;
  } else {
    c->infeasible_run = 0;
  }

  /* 2. faults and commands -> state */
  const uint32_t before = c->safety.faults;
  const uint32_t faults_now = evaluate_faults(c, now, health);
  const saf_command cmd = c->pending_command;
  char reason[CTL_REASON_MAX];
  memcpy(reason, c->pending_reason, sizeof reason);
  c->pending_command = SAF_CMD_NONE;
  uint32_t faults = faults_now;
  if (cmd == SAF_CMD_CLEAR_FAULT) {
    const int n = reset_drive_faults(c, now, out);
    if (n > 0) {
      ctl_event *e = push_event(c, CTL_EV_DRIVE_RESET);
      if (e) {
        e->count = n;
        memcpy(e->reason, reason, sizeof e->reason);
      }
      faults = evaluate_faults(c, now, health);   /* what is left after the reset */
    }
  }
  /* auto_enable: once, on the first tick with fresh valid input and no
   * fault (starting RUNNING before any input would only fall into SAFE) */
  if (c->set.auto_enable && !c->auto_enabled && c->safety.state == SAF_IDLE && faults == 0 &&
      cmd == SAF_CMD_NONE) {
    c->auto_enabled = 1;
    SAF_Force(&c->safety, SAF_RUNNING, SAF_CAUSE_AUTO_ENABLE, c->tick);
    record_transitions(c, "auto_enable");
  }
  const int r = SAF_Step(&c->safety, cmd, faults, c->tick);
  if (r < 0) {
    ctl_event *e = push_event(c, CTL_EV_COMMAND_REFUSED);
    if (e) {
      e->command = cmd;
      memcpy(e->reason, reason, sizeof e->reason);
    }
  }
  record_transitions(c, reason);
  /* a fault that arrives while another holds the state changes nothing,
   * but the operator must still hear of it */
  uint32_t announced = 0;
  for (int i = 0; i < c->safety.nstep; i++)
    if (c->safety.step[i].cause == SAF_CAUSE_FAULT && c->safety.step[i].fault < SAF_F_COUNT)
      announced |= 1u << c->safety.step[i].fault;
  for (int f = 0; f < SAF_F_COUNT; f++)
    if ((faults & ~before & ~announced) & (1u << f)) {
      ctl_event *e = push_event(c, CTL_EV_FAULT_RAISED);
      if (e) {
        e->fault = (saf_fault)f;
        e->state = c->safety.state;
        e->detail = c->fault_detail[f];
      }
    }
  for (int f = 0; f < SAF_F_COUNT; f++)
    if ((before & ~faults) & (1u << f)) {
      ctl_event *e = push_event(c, CTL_EV_FAULT_CLEARED);
      if (e)
        e->fault = (saf_fault)f;
    }

  /* 3. frames for the state */
  const saf_state st = c->safety.state;
  motor_setpoint sp[JM_MOTORS];
  if (st == SAF_RUNNING || st == SAF_SAFE) {
    if (!c->motors_enabled)
      enable_all(c, now, out);
    reinitialise_rebooted(c, out);
    poll_bringups(c, now, out);
    /* held setpoints answer the input they came from, within one RUNNING
     * period: SAFE forgets them, so a return to RUNNING never replays a
     * setpoint from before the SAFE period */
    if (st != SAF_RUNNING)
      c->have_held = 0;
    if (st == SAF_RUNNING && c->result_valid && c->result.status == FD_OK) {
      mode_setpoints(c, sp);
      memcpy(c->held, sp, sizeof c->held);
      c->have_held = 1;
    } else if (st == SAF_RUNNING && c->have_held) {
      memcpy(sp, c->held, sizeof sp);   /* infeasible for a few ticks: hold the last good */
    } else {
      for (int m = 0; m < JM_MOTORS; m++)
        sp[m] = damping(c, m, now);
    }
    /* a latched drive fault: that motor gets nothing, not even damping */
    for (int m = 0; m < JM_MOTORS; m++)
      if (c->drive_latched & 1u << m)
        sp[m] = (motor_setpoint){sp[m].q, 0.0, 0.0, 0.0, 0.0};
    encode_all(c, now, sp, out);
  } else {
    if (c->motors_enabled || now - c->last_disable_time >= 1.0 / c->set.status_hz)
      disable_all(c, now, out);   /* on entry, then at the status rate: a rebooted drive stays off */
    c->have_held = 0;
    for (int m = 0; m < JM_MOTORS; m++) {
      c->sent[m] = (motor_setpoint){0.0, 0.0, 0.0, 0.0, 0.0};
      c->clamped[m] = MOT_NOT_ENABLED;
    }
  }

  const int64_t t2 = c->clock_ns ? c->clock_ns() : 0;
  c->stage_ns[CTL_STAGE_ENCODE] = t2 - t1;

  /* frames no joint claims: one event per bus per burst (at most 1/s) */
  for (int b = 0; b < c->map.nbus; b++)
    if (c->unknown_frames[b] != c->unknown_logged[b] && now - c->unknown_log_time[b] >= 1.0) {
      ctl_event *e = push_event(c, CTL_EV_UNKNOWN_FRAMES);
      if (!e)
        break;
      e->bus = b;
      e->count = c->unknown_frames[b] - c->unknown_logged[b];
      e->frame_id = c->unknown_first_id[b];
      e->frame_motor = c->unknown_first_byte[b];
      c->unknown_logged[b] = c->unknown_frames[b];
      c->unknown_log_time[b] = now;
    }

  /* 4. the messages of this tick */
  hexforce_joint_command_t *jc = &c->joint_command;
  jc->utime = (int64_t)(now * 1e6);
  hexforce_joint_state_t *js = &c->joint_state;
  js->utime = jc->utime;
  for (int m = 0; m < JM_MOTORS; m++) {
    jc->q[m] = c->sent[m].q;
    jc->qd[m] = c->sent[m].qd;
    jc->kp[m] = c->sent[m].kp;
    jc->kd[m] = c->sent[m].kd;
    jc->tau[m] = c->sent[m].tau;
    jc->clamped[m] = (int8_t)c->clamped[m];
    motor_feedback joint;
    JM_ToJoint(&c->map.motors[m], &c->feedback[m], &joint);
    const double a = MOT_Age(&c->motors[m], now);
    js->q[m] = c->heard[m] ? joint.q : NAN;
    js->qd[m] = c->heard[m] ? joint.qd : NAN;
    js->tau[m] = c->heard[m] ? joint.tau : NAN;
    js->temperature[m] = c->feedback[m].has_temperature ? c->feedback[m].temperature : NAN;
    js->error[m] = c->feedback[m].has_error ? (int32_t)c->feedback[m].error : 0;
    js->age_us[m] = isfinite(a) ? (int64_t)(a * 1e6) : -1;
  }
  fill_forces_message(c, now);
}

void CTL_Shutdown(controller *c, double now, int phase, ctl_output *out)
{
  for (int b = 0; b < JM_MAX_BUSES; b++)
    out->nframes[b] = 0;
  SAF_Force(&c->safety, SAF_IDLE, SAF_CAUSE_SHUTDOWN, c->tick);
  record_transitions(c, "shutdown");
  if (phase == 0) {
    /* damping first: a leg in the air sinks slowly instead of dropping */
    if (c->motors_enabled) {
      motor_setpoint sp[JM_MOTORS];
      for (int m = 0; m < JM_MOTORS; m++)
        sp[m] = damping(c, m, now);
      encode_all(c, now, sp, out);
    }
  } else {
    disable_all(c, now, out);
  }
}

/* --- outside the tick: events and status ----------------------------------------- */

int CTL_DescribeFault(const controller *c, saf_fault f, const ctl_fault_detail *d, char *buf,
                      size_t len)
{
  char why[200];
  switch (f) {
  case SAF_F_STALE:
    if (d->value < 0)
      return snprintf(buf, len, "stale input: no body state received yet");
    return snprintf(buf, len, "stale input: last body state %.0f ms ago (timeout %.0f ms)",
                    d->value * 1e3, c->set.input_timeout_s * 1e3);
  case SAF_F_INVALID:
  case SAF_F_UNREACHABLE:
  case SAF_F_INFEASIBLE:
    if (!d->from_solver) {
      BIN_Describe(&d->input, why, sizeof why);
      return snprintf(buf, len, "invalid input: %s", why);
    }
    {
      fd_result r;
      memset(&r, 0, sizeof r);
      r.status = d->status;
      r.reason = d->reason;
      r.reason_leg = d->reason_leg;
      r.reason_joint = d->reason_joint;
      r.reason_value = d->reason_value;
      r.bind[0] = d->bind[0];
      r.bind[1] = d->bind[1];
      FD_DescribeResult(&r, why, sizeof why);
    }
    if (f == SAF_F_INFEASIBLE)
      return snprintf(buf, len, "%s for %d ticks: %s", FD_StatusName(d->status), d->cycles, why);
    return snprintf(buf, len, "%s: %s", FD_StatusName(d->status), why);
  case SAF_F_MOTOR: {
    const int m = d->motor - 1;
    const int leg = m / 3 + 1;
    const char *joint = ROB_JointName(m % 3);
    const char *bus = m >= 0 && m < JM_MOTORS ? c->map.buses[c->map.motors[m].bus].name : "?";
    const char *held = d->latched ? ", latched until a signed clear_fault" : "";
    switch ((ctl_motor_fault)d->code) {
    case CTL_MF_SILENT:
      if (d->value < 0)
        return snprintf(buf, len, "motor %d (leg %d %s, %s) never answered", m, leg, joint, bus);
      return snprintf(buf, len, "motor %d (leg %d %s, %s) silent for %.0f ms", m, leg, joint, bus,
                      d->value * 1e3);
    case CTL_MF_DRIVE_ERROR:
      return snprintf(buf, len, "motor %d (leg %d %s, %s) reports error %.0f%s", m, leg, joint,
                      bus, d->value, held);
    case CTL_MF_CIA_FAULT:
      return snprintf(buf, len, "motor %d (leg %d %s, %s) in CiA 402 fault (statusword 0x%04X)%s",
                      m, leg, joint, bus, (unsigned)d->value, held);
    case CTL_MF_HEARTBEAT:
      if (d->value < 0)
        return snprintf(buf, len, "motor %d (leg %d %s, %s) never sent a heartbeat", m, leg,
                        joint, bus);
      return snprintf(buf, len, "motor %d (leg %d %s, %s) heartbeat missing for %.0f ms", m, leg,
                      joint, bus, d->value * 1e3);
    case CTL_MF_BRINGUP: {
      const jm_motor *jm = &c->map.motors[m];
      char step[160] = "bring-up failed";
      if (jm->driver->describe_bringup)
        jm->driver->describe_bringup(&jm->motor, &c->motors[m], step, sizeof step);
      return snprintf(buf, len, "motor %d (leg %d %s, %s) %s%s", m, leg, joint, bus, step,
                      ": a signed clear_fault brings it up again");
    }
    case CTL_MF_REBOOTED:
      return snprintf(buf, len, "motor %d (leg %d %s, %s) rebooted (NMT state 0x%02X): "
                      "initialised again", m, leg, joint, bus, (unsigned)d->value);
    }
    return snprintf(buf, len, "motor %d (leg %d %s, %s) fault %d", m, leg, joint, bus, d->code);
  }
  case SAF_F_BUS: {
    const char *bus = d->bus >= 1 && d->bus <= c->map.nbus ? c->map.buses[d->bus - 1].name : "?";
    return snprintf(buf, len, "bus %s %s", bus, d->code == CTL_BF_DOWN ? "down" : "bus-off");
  }
  default: return snprintf(buf, len, "no fault");
  }
}

int CTL_PopEvent(controller *c, char *buf, size_t len)
{
  if (c->ev_tail == c->ev_head)
    return -1;
  const ctl_event *e = &c->events[c->ev_tail % CTL_EVENTS];
  c->ev_tail++;
  char why[240];
  switch (e->kind) {
  case CTL_EV_TRANSITION: {
    const saf_transition *t = &e->transition;
    switch (t->cause) {
    case SAF_CAUSE_COMMAND:
      snprintf(why, sizeof why, "%s command (%s)", SAF_CommandName(t->command),
               e->reason[0] ? e->reason : "no reason given");
      break;
    case SAF_CAUSE_FAULT: CTL_DescribeFault(c, t->fault, &e->detail, why, sizeof why); break;
    case SAF_CAUSE_AUTO_ENABLE: snprintf(why, sizeof why, "auto_enable"); break;
    case SAF_CAUSE_RECOVERED: snprintf(why, sizeof why, "auto_recover: no fault left"); break;
    case SAF_CAUSE_SHUTDOWN: snprintf(why, sizeof why, "shutdown"); break;
    case SAF_CAUSE_RESTORED:
      snprintf(why, sizeof why, "e-stop latched before the restart (state file): a signed "
               "clear_fault leaves it");
      break;
    default: snprintf(why, sizeof why, "start"); break;
    }
    snprintf(buf, len, "state %s -> %s: %s (tick %lld)", SAF_StateName(t->from),
             SAF_StateName(t->to), why, (long long)e->tick);
    return t->to == SAF_RUNNING || t->to == SAF_IDLE ? 5 : t->to == SAF_ESTOP ? 3 : 4;
  }
  case CTL_EV_REJECT:
    BIN_Describe(&e->verdict, why, sizeof why);
    snprintf(buf, len, "body state rejected (%s): %s (%lld so far; logged at most once a second)",
             BIN_ReasonName(e->verdict.reason), why, (long long)c->rejects[e->verdict.reason]);
    return 4;
  case CTL_EV_COMMAND:
    snprintf(buf, len, "command %s received (%s)", SAF_CommandName(e->command),
             e->reason[0] ? e->reason : "no reason given");
    return 6;
  case CTL_EV_COMMAND_REFUSED:
    snprintf(buf, len, "command %s refused in state %s (%s)%s", SAF_CommandName(e->command),
             SAF_StateName(c->safety.state), e->reason[0] ? e->reason : "no reason given",
             c->safety.state == SAF_ESTOP ? ": an e-stop needs clear_fault first" : "");
    return 4;
  case CTL_EV_COMMAND_MALFORMED:
    snprintf(buf, len, "command rejected: %s",
             e->reason[0] ? e->reason : "packet does not decode as command_t");
    return 4;
  case CTL_EV_COMMAND_UNAUTHENTICATED:
    snprintf(buf, len, "command %s refused: %s (only ESTOP and DISABLE are obeyed unsigned)",
             SAF_CommandName(e->command), e->reason);
    return 4;
  case CTL_EV_PERSIST_FAILED:
    snprintf(buf, len, "state file not written (%lld time(s)): the %s acts, but would not "
             "survive a restart", (long long)c->persist_failures, SAF_CommandName(e->command));
    return 3;
  case CTL_EV_FAULT_RAISED:
    CTL_DescribeFault(c, e->fault, &e->detail, why, sizeof why);
    snprintf(buf, len, "fault raised in state %s: %s (tick %lld)", SAF_StateName(e->state),
             why, (long long)e->tick);
    return e->state == SAF_IDLE ? 5 : 4;   /* in IDLE (at start, say) no motor is enabled */
  case CTL_EV_FAULT_CLEARED:
    snprintf(buf, len, "fault cleared: %s", SAF_FaultName(e->fault));
    return 6;
  case CTL_EV_DRIVE_RESET:
    snprintf(buf, len, "clear_fault (%s): one fault reset sent to %d drive(s) (tick %lld)",
             e->reason[0] ? e->reason : "no reason given", (int)e->count, (long long)e->tick);
    return 5;
  case CTL_EV_UNKNOWN_FRAMES: {
    char first[48] = "";
    if (e->frame_motor >= 0)
      snprintf(first, sizeof first, ", first data byte %d", e->frame_motor);
    snprintf(buf, len, "%s: %lld frame(s) that no joint on this bus uses (first id 0x%03X%s; "
             "%lld in all): a motor on the wrong bus or with the wrong id?",
             e->bus >= 0 && e->bus < c->map.nbus ? c->map.buses[e->bus].name : "?",
             (long long)e->count, (unsigned)(e->frame_id & CANF_EFF_MASK), first,
             (long long)c->unknown_frames[e->bus]);
    return 4;
  }
  }
  snprintf(buf, len, "event %d", (int)e->kind);
  return 6;
}

/* Appends a NUL-terminated string to text; returns it, or "" if full. */
static char *put(char **text, size_t *left, const char *s)
{
  const size_t n = strlen(s) + 1;
  if (n > *left)
    return (char *)"";
  char *p = *text;
  memcpy(p, s, n);
  *text += n;
  *left -= n;
  return p;
}

static char *status_reason_ptrs[SAF_F_COUNT];
static char *reject_name_ptrs[BIN_R_COUNT];

void CTL_FillStatus(controller *c, double now, hexforce_status_t *st, char *text, size_t text_len)
{
  char buf[256];
  st->utime = (int64_t)(now * 1e6);
  st->state = (int8_t)c->safety.state;
  /* the reason of the last transition */
  const saf_transition *t = &c->safety.last;
  if (c->safety.transitions == 0)
    snprintf(buf, sizeof buf, "start");
  else if (t->cause == SAF_CAUSE_FAULT)
    CTL_DescribeFault(c, t->fault, &c->fault_detail[t->fault], buf, sizeof buf);
  else if (t->cause == SAF_CAUSE_COMMAND)
    snprintf(buf, sizeof buf, "%s command", SAF_CommandName(t->command));
  else
    snprintf(buf, sizeof buf, "%s", t->cause == SAF_CAUSE_AUTO_ENABLE ? "auto_enable"
                                    : t->cause == SAF_CAUSE_RECOVERED ? "auto_recover"
                                    : t->cause == SAF_CAUSE_SHUTDOWN  ? "shutdown"
                                    : t->cause == SAF_CAUSE_RESTORED  ? "e-stop latched before the restart"
                                    : "start");
  st->reason = put(&text, &text_len, buf);
  st->nfaults = 0;
  for (int f = 0; f < SAF_F_COUNT; f++)
    if (c->safety.faults & (1u << f)) {
      CTL_DescribeFault(c, (saf_fault)f, &c->fault_detail[f], buf, sizeof buf);
      status_reason_ptrs[st->nfaults++] = put(&text, &text_len, buf);
    }
  st->faults = status_reason_ptrs;
  st->input_age_us = c->have_body ? (int64_t)((now - c->body_rx_time) * 1e6) : -1;
  st->ticks = c->tick;
  st->dry_run = (int8_t)c->dry_run;
  st->inputs_received = c->inputs_received;
  st->inputs_used = c->inputs_used;
  st->inputs_superseded = c->inputs_superseded;
  st->nrejects = BIN_R_COUNT - 1;
  for (int r = 1; r < BIN_R_COUNT; r++)
    reject_name_ptrs[r - 1] = (char *)BIN_ReasonName((bin_reason)r);
  st->reject_reason = reject_name_ptrs;
  st->reject_count = &c->rejects[1];
  st->commands_received = c->commands_received;
  st->commands_rejected = c->commands_rejected;
  st->commands_unsigned = c->commands_unsigned;
  st->commands_bad_mac = c->commands_bad_mac;
  st->commands_replayed = c->commands_replayed;
  st->infeasible_ticks = c->infeasible_ticks;
  st->setpoints_clamped = c->setpoints_clamped;
  st->setpoints_replaced = c->setpoints_replaced;
}

void CTL_DescribeForces(controller *c)
{
  if (c->result_valid && (c->result.status != FD_OK || c->result.reason != FD_R_NONE))
    FD_DescribeResult(&c->result, c->forces_reason, sizeof c->forces_reason);
  else
    c->forces_reason[0] = '\0';
}
