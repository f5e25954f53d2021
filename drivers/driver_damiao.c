/*
 * driver_damiao.c: Damiao DM-J drives (DM-J4310-2EC, DM-J4340-2EC,
 * DM-J8009-2EC, ...) in MIT mode, docs/design.md section 5.
 *
 * The frame layout is drivers/damiao_frame.h's (with its sources); this
 * file is the protocol's behaviour. The bring-up (enable, then poll every
 * cycle) writes the drive's CAN timeout (register 9) and MIT control mode
 * (10), reads its MIT ranges (PMAX, VMAX, TMAX: 21..23, which the drive
 * keeps and an owner may have changed) and fails unless they are the
 * configured model's: a torque quantised over another range would be off
 * by their ratio. Then it enables the drive (FC) and is ready once a
 * feedback says enabled. Each step is a request and its answer, sent again
 * after step_timeout and failed after step_tries.
 *
 * Every command is answered by a feedback frame on the drive's own master
 * id: the drive's process data. A fault is the feedback's state (over- and
 * under-voltage, over-current, temperatures, communication lost, overload)
 * or a drive that was enabled and says disabled; it latches in the daemon
 * until an operator's CLEAR_FAULT, which clears the drive's error (FB) and
 * brings it up again (a drive that restarted has lost its CAN timeout).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "drivers/bus_budget.h"
#include "drivers/damiao_frame.h"
#include "drivers/mit_frame.h"

/* The models' MIT ranges as the vendor's newest host library sets them
 * (dmBots u2canfd damiao.h; docs/drives/damiao.md section 5): p +-PMAX,
 * v +-VMAX, Kp 0..500, Kd 0..5, t +-TMAX. The drive's registers are what
 * counts: the bring-up reads them and refuses a drive whose differ. */
const mit_ranges MOT_DAMIAO_MODELS[MOT_DAMIAO_NMODELS] = {
    {"DM-J4310", -12.5, 12.5, -30.0, 30.0, 0.0, 500.0, 0.0, 5.0, -10.0, 10.0},
    {"DM-J4340", -12.5, 12.5, -10.0, 10.0, 0.0, 500.0, 0.0, 5.0, -28.0, 28.0},
    {"DM-J6006", -12.5, 12.5, -45.0, 45.0, 0.0, 500.0, 0.0, 5.0, -12.0, 12.0},
    {"DM-J8006", -12.5, 12.5, -45.0, 45.0, 0.0, 500.0, 0.0, 5.0, -20.0, 20.0},
    {"DM-J8009", -12.5, 12.5, -45.0, 45.0, 0.0, 500.0, 0.0, 5.0, -54.0, 54.0},
    {"DM-J10010L", -12.5, 12.5, -25.0, 25.0, 0.0, 500.0, 0.0, 5.0, -200.0, 200.0},
};

/* The bring-up's register steps, in order. */
typedef struct {
  unsigned op, rid;
  const char *what;
} dm_step;

static const dm_step STEPS[] = {
    {DMF_OP_WRITE, DMF_RID_TIMEOUT, "CAN timeout"},
    {DMF_OP_WRITE, DMF_RID_CTRL_MODE, "control mode (MIT)"},
    {DMF_OP_READ, DMF_RID_PMAX, "PMAX"},
    {DMF_OP_READ, DMF_RID_VMAX, "VMAX"},
    {DMF_OP_READ, DMF_RID_TMAX, "TMAX"},
};
#define NSTEPS ((int)(sizeof STEPS / sizeof STEPS[0]))

static int ids_ok(const motor_config *cfg)
{
  return cfg->node_id >= 1 && cfg->node_id < DMF_REGISTER_ID && cfg->master_id >= 1 &&
         cfg->master_id < DMF_REGISTER_ID && cfg->master_id != cfg->node_id;
}

/* The CAN timeout's counts (50 us each), 0 off. */
static uint32_t timeout_counts(double seconds)
{
  const double c = seconds * DMF_TIMEOUT_COUNTS_PER_S;
  return c < 1.0 ? 0u : c > 4294967295.0 ? 0xFFFFFFFFu : (uint32_t)lround(c);
}

static const char *dm_check_config(const motor_config *cfg, char *why, size_t len)
{
  if (cfg->node_id < 1 || cfg->node_id >= DMF_REGISTER_ID) {
    snprintf(why, len, "a Damiao CAN id is 1..2046 (0x7FF is the register id)");
    return "id";
  }
  if (cfg->master_id < 1 || cfg->master_id >= DMF_REGISTER_ID || cfg->master_id == cfg->node_id) {
    snprintf(why, len, "a Damiao drive answers on a master id of its own, 1..2046 and not its CAN "
             "id (set in the drive; the vendor's advice: CAN id + 0x10)");
    return "master_id";
  }
  if (cfg->reply_bytes != 0 && cfg->reply_bytes != 8) {
    snprintf(why, len, "Damiao feedback has 8 bytes");
    return "reply_bytes";
  }
  if (!(cfg->drive_timeout >= 0.0) || cfg->drive_timeout > 60.0 ||
      (cfg->drive_timeout > 0.0 && timeout_counts(cfg->drive_timeout) == 0)) {
    snprintf(why, len, "the drive's CAN timeout is 0 (off) or 50 us to 60 s");
    return "drive_timeout";
  }
  float p, v, t;
  if (!MOT_RangesOk(&cfg->mit) || !DMF_RangeRegisters(&cfg->mit, &p, &v, &t) ||
      cfg->mit.kp_min != 0.0 || cfg->mit.kp_max != 500.0 || cfg->mit.kd_min != 0.0 ||
      cfg->mit.kd_max != 5.0) {
    snprintf(why, len, "motor model '%s': a Damiao drive maps p, v and t over -X..X (its PMAX, "
             "VMAX, TMAX), Kp over 0..500 and Kd over 0..5", cfg->mit.name);
    return "model";
  }
  return NULL;
}

/* The rates its register 35 (can_br) sets for classic CAN. */
static const char *dm_check_bitrate(double bitrate, char *why, size_t len)
{
  if (bitrate == 1e6 || bitrate == 5e5 || bitrate == 2.5e5 || bitrate == 2e5 || bitrate == 1.25e5)
    return NULL;
  snprintf(why, len, "Damiao drives run at 1000000, 500000, 250000, 200000 or 125000 bit/s, not %g",
           bitrate);
  return "bitrate";
}

static double dm_max_torque(const motor_config *cfg)
{
  const double lo = -cfg->mit.t_min, hi = cfg->mit.t_max;
  return lo < hi ? lo : hi;
}

static void dm_resolution(const motor_config *cfg, double *position_step, double *torque_step)
{
  *position_step = (cfg->mit.p_max - cfg->mit.p_min) / 65535.0;
  *torque_step = (cfg->mit.t_max - cfg->mit.t_min) / 4095.0;
}

static int special(const motor_config *cfg, unsigned code, hf_can_frame *out, int max)
{
  if (max < 1)
    return MOT_E_SPACE;
  if (!ids_ok(cfg))
    return MOT_E_CONFIG;
  DMF_PackSpecial(cfg->node_id, code, out);
  return 1;
}

static void start_bringup(motor_state *st)
{
  st->bringup = MOT_BU_SDO;
  st->bringup_sdo = 0;
  st->bringup_tries = 0;
  st->bringup_sent = -1.0;
  st->bringup_started = -1.0;
  st->sdo_answer = 0;
  st->sdo_abort = 0;
  st->bringup_failed = MOT_BU_NONE;
  st->running_seen = 0;
}

/* Starts the bring-up (poll sends its frames, from this cycle on). */
static int dm_enable(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max)
{
  (void)out;
  (void)max;
  if (!ids_ok(cfg))
    return MOT_E_CONFIG;
  st->enable_requested = 1;
  start_bringup(st);
  return 0;
}

static int dm_disable(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max)
{
  st->enable_requested = 0;
  st->bringup = MOT_BU_NONE;
  return special(cfg, DMF_DISABLE, out, max);
}

/* Disabled first (the new zero must not meet a position loop's target). */
static int dm_set_zero(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max)
{
  if (max < 2)
    return MOT_E_SPACE;
  if (dm_disable(cfg, st, &out[0], 1) < 0)
    return MOT_E_CONFIG;
  special(cfg, DMF_SET_ZERO, &out[1], 1);
  return 2;
}

/* Clears the drive's error (FB) and, if it was enabled, brings it up again:
 * an operator's CLEAR_FAULT, never on its own. */
static int dm_fault_reset(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max)
{
  const int n = special(cfg, DMF_CLEAR_ERROR, out, max);
  if (n < 0)
    return n;
  st->fault_resets_sent++;
  st->drive_mode = DMF_STATE_DISABLED;
  if (st->enable_requested)
    start_bringup(st);
  return n;
}

/* Step k's request. */
static void step_request(const motor_config *cfg, int k, hf_can_frame *out)
{
  dmf_register r = {cfg->node_id, STEPS[k].op, STEPS[k].rid, 0};
  if (STEPS[k].rid == DMF_RID_TIMEOUT)
    r.value = timeout_counts(cfg->drive_timeout);
  else if (STEPS[k].rid == DMF_RID_CTRL_MODE)
    r.value = DMF_CTRL_MODE_MIT;
  DMF_PackRegister(DMF_REGISTER_ID, &r, out);
}

/* Sends the pending request again if its answer is late: 1 frame, 0
 * while waiting, or the failure once step_tries are used up. */
static int retry(const motor_config *cfg, motor_state *st, double now, hf_can_frame *out, int max)
{
  if (st->bringup_sent >= 0.0 && now - st->bringup_sent < MOT_StepTimeout(cfg))
    return 0;
  if (st->bringup_tries >= MOT_StepTries(cfg))
    return MOT_FailBringup(st);
  if (max < 1)
    return MOT_E_SPACE;
  if (st->bringup == MOT_BU_SDO)
    step_request(cfg, st->bringup_sdo, out);
  else
    DMF_PackSpecial(cfg->node_id, DMF_ENABLE, out);
  st->sdo_answer = 0;
  st->bringup_sent = now;
  st->bringup_tries++;
  return 1;
}

static int dm_poll(const motor_config *cfg, motor_state *st, double now, hf_can_frame *out, int max)
{
  if (!ids_ok(cfg))
    return MOT_E_CONFIG;
  switch ((mot_bringup)st->bringup) {
  case MOT_BU_SDO: {
    const int answered = MOT_AdvanceRequestList(st, NSTEPS, MOT_BU_START);
    return answered < 0 ? answered : retry(cfg, st, now, out, max);
  }
  case MOT_BU_START:   /* FC sent: ready at the first feedback since that says enabled */
    if (st->bringup_sent >= 0.0 && st->last_rx >= st->bringup_sent &&
        st->drive_mode == (int)DMF_STATE_ENABLED) {
      st->bringup = MOT_BU_READY;
      st->running_seen = 1;
      return 0;
    }
    return retry(cfg, st, now, out, max);
  case MOT_BU_FAILED:
    return MOT_E_BRINGUP;
  default:
    return 0;
  }
}

/* A range register's answer against the model: within a float's rounding. */
static int range_matches(const motor_config *cfg, unsigned rid, uint32_t bits)
{
  float p, v, t;
  DMF_RangeRegisters(&cfg->mit, &p, &v, &t);
  const float want = rid == DMF_RID_PMAX ? p : rid == DMF_RID_VMAX ? v : t;
  const float got = DMF_BitsFloat(bits);
  return isfinite(got) && fabsf(got - want) <= 1e-5f * fabsf(want);
}

/* The pending step's answer, if `f` is one: 1, else 0. A write's answer
 * must echo the value written; a range read's must be the model's (else
 * the step is refused, the drive's value kept in sdo_abort). */
static int take_answer(const motor_config *cfg, motor_state *st, const hf_can_frame *f)
{
  dmf_register r;
  if (st->bringup != MOT_BU_SDO || st->bringup_sent < 0.0 || st->sdo_answer != 0 ||
      DMF_UnpackRegister(f, &r) != 0)
    return 0;
  const dm_step *s = &STEPS[st->bringup_sdo];
  if (r.can_id != cfg->node_id || r.op != s->op || r.rid != s->rid)
    return 0;
  hf_can_frame asked;
  step_request(cfg, st->bringup_sdo, &asked);
  const int ok = s->op == DMF_OP_WRITE ? memcmp(&asked.data[4], &f->data[4], 4) == 0
                                       : range_matches(cfg, r.rid, r.value);
  st->sdo_answer = ok ? 1 : -1;
  st->sdo_abort = r.value;
  return 1;
}

static int dm_encode(const motor_config *cfg, motor_state *st, const motor_setpoint *sp,
                     hf_can_frame *out, int max, unsigned *clamped)
{
  const mit_ranges *r = &cfg->mit;
  if (max < 1)
    return MOT_E_SPACE;
  if (!(isfinite(sp->q) && isfinite(sp->qd) && isfinite(sp->kp) && isfinite(sp->kd) &&
        isfinite(sp->tau)))
    return MOT_E_NOT_FINITE;
  if (!MOT_RangesOk(r) || !ids_ok(cfg))
    return MOT_E_CONFIG;
  motor_setpoint sent = *sp;
  unsigned c;
  if (!st->enable_requested || st->held_off || st->bringup != MOT_BU_READY) {
    /* not enabled, not brought up, or its fault latched: no gains and no
     * torque, whatever was asked (the feedback still tells its state) */
    sent = (motor_setpoint){0.0, 0.0, r->kp_min, r->kd_min, 0.0};
    c = MOT_NOT_ENABLED;
  } else {
    c = MOT_RangeClamps(r, sp);
  }
  mitf_command raw;
  MITF_CommandFromSetpoint(r, &sent, &raw);
  if (raw.p == 0xFFFFu && raw.v == 0xFFFu && raw.kp == 0xFFFu && raw.kd == 0xFFFu && raw.t >= 0xFFBu &&
      raw.t <= 0xFFEu) {
    /* the bytes of a special frame (FB clear, FC enable, FD disable, FE
     * zero), which the drive would obey: the torque a few counts lower is
     * a command again, named as the torque clamped */
    raw.t = 0xFFAu;
    c |= MOT_CLAMP_TAU;
  }
  if (clamped)
    *clamped = c;
  MITF_PackCommand(cfg->node_id, &raw, out);
  return 1;
}

/* A register answer's shape: this drive's CAN id in d[0..1], a read's or
 * a write's op. */
static int answer_shaped(const motor_config *cfg, const hf_can_frame *f)
{
  dmf_register r;
  return DMF_UnpackRegister(f, &r) == 0 && r.can_id == cfg->node_id;
}

/* Frames from this drive's master id: a register answer while one is due
 * (0: no process data), or a late one (a retried request's second answer)
 * while the bring-up lasts: read as a feedback its d[0] would be a state
 * (for a CAN id from 0x80 on, a fault's); else its feedback, which must
 * name it (the low nibble of its CAN id in d[0]: another drive's feedback
 * on this id is malformed, not this drive's process data). */
static int dm_decode(const motor_config *cfg, motor_state *st, const hf_can_frame *f, double now,
                     motor_feedback *fb)
{
  if ((f->id & (CANF_EFF | CANF_RTR | CANF_ERR)) || (f->id & CANF_SFF_MASK) != cfg->master_id)
    return MOT_E_NOT_MINE;
  if (take_answer(cfg, st, f) ||
      ((st->bringup == MOT_BU_SDO || st->bringup == MOT_BU_START) && answer_shaped(cfg, f)))
    return 0;
  dmf_feedback raw;
  if (DMF_UnpackFeedback(f, &raw) != 0 || raw.motor != (cfg->node_id & 0xFu))
    return MOT_E_MALFORMED;
  st->last_rx = now;
  st->drive_mode = (int)raw.state;
  DMF_FeedbackToSi(&cfg->mit, &raw, fb);
  return 1;
}

/* The feedback's fault state; then a drive brought up and enabled that
 * says disabled (it left enabled mode by itself), as a state fault. */
static int dm_fault(const motor_state *st, const motor_feedback *fb, uint32_t *code)
{
  if (fb && fb->has_error && fb->error != 0) {
    *code = fb->error;
    return MOT_FAULT_ERROR_CODE;
  }
  if (st->enable_requested && st->bringup == MOT_BU_READY && st->running_seen &&
      st->drive_mode != (int)DMF_STATE_ENABLED && !DMF_STATE_IS_FAULT((unsigned)st->drive_mode)) {
    *code = (uint32_t)st->drive_mode;
    return MOT_FAULT_STATE;
  }
  return MOT_FAULT_NONE;
}

static int dm_describe_bringup(const motor_config *cfg, const motor_state *st, char *buf, size_t len)
{
  const double ms = MOT_StepTimeout(cfg) * 1e3;
  const int tries = MOT_StepTries(cfg);
  if (st->bringup_failed == MOT_BU_SDO) {
    const dm_step *s = &STEPS[st->bringup_sdo < NSTEPS ? st->bringup_sdo : NSTEPS - 1];
    if (st->sdo_answer < 0 && s->op == DMF_OP_READ) {
      float p, v, t;
      DMF_RangeRegisters(&cfg->mit, &p, &v, &t);
      return snprintf(buf, len, "bring-up: register %u (%s) is %g on the drive, %g in model '%s': "
                      "its frames would be scaled wrongly", s->rid, s->what,
                      (double)DMF_BitsFloat(st->sdo_abort),
                      (double)(s->rid == DMF_RID_PMAX ? p : s->rid == DMF_RID_VMAX ? v : t), cfg->mit.name);
    }
    if (st->sdo_answer < 0)
      return snprintf(buf, len, "bring-up: register %u (%s) write answered with 0x%08X, not the "
                      "value written", s->rid, s->what, (unsigned)st->sdo_abort);
    return snprintf(buf, len, "bring-up: register %u (%s) %s not answered in %.0f ms, %d tries", s->rid,
                    s->what, s->op == DMF_OP_READ ? "read" : "write", ms, tries);
  }
  if (st->bringup_failed == MOT_BU_START)
    return snprintf(buf, len, "bring-up: enable (FC): no feedback saying enabled in %.0f ms, %d tries "
                    "(last state 0x%X)", ms, tries, (unsigned)st->drive_mode);
  return snprintf(buf, len, "bring-up: %s", MOT_BringupStepName(st->bringup));
}

/* Its own master id. */
static int dm_reply_ids(const motor_config *cfg, uint32_t *ids, int max)
{
  if (max < 1)
    return MOT_E_SPACE;
  ids[0] = cfg->master_id;
  return 1;
}

/* Its CAN id, and the register id every Damiao drive listens to. */
static int dm_listen_ids(const motor_config *cfg, uint32_t *ids, int max)
{
  if (max < 2)
    return MOT_E_SPACE;
  ids[0] = cfg->node_id;
  ids[1] = DMF_REGISTER_ID;
  return 2;
}

static int dm_decode_command(const motor_config *cfg, const hf_can_frame *f, motor_setpoint *sp,
                             unsigned *flags)
{
  if (f->id & (CANF_EFF | CANF_RTR | CANF_ERR) || f->len != 8)
    return MOT_E_NOT_MINE;
  const uint32_t id = f->id & CANF_SFF_MASK;
  if (id == DMF_REGISTER_ID) {
    const uint32_t to = (uint32_t)f->data[0] | (uint32_t)f->data[1] << 8;
    return to == cfg->node_id ? 0 : MOT_E_NOT_MINE;
  }
  if (id != cfg->node_id)
    return MOT_E_NOT_MINE;
  mitf_command raw;
  unsigned code = 0;
  if (DMF_Special(f))
    return 0;   /* a special: FB..FE */
  MITF_UnpackCommand(f, &raw, &code);
  MITF_CommandToSetpoint(&cfg->mit, &raw, sp);
  /* no gains and the torque's middle count: the command of a drive not
   * (yet) brought up, which applies nothing (within a torque step) */
  *flags = raw.kp == 0 && raw.kd == 0 && raw.t == 0x7FFu ? 0u : MOT_CMD_OPERATE;
  return 1;
}

const motor_driver MOT_DRIVER_DAMIAO = {
    .name = "damiao",
    .heartbeats = 0,                  /* none: liveness is the feedback alone */
    .torque_only = 0,                 /* the drive closes Kp, Kd itself */
    .enable_sends_process_data = 0,   /* FC carries no setpoint */
    .shared_reply_id = 0,             /* each drive answers on a master id of its own */
    .budget_protocol = BB_DAMIAO,     /* command and feedback, 8 B each */
    .extended_ids = 0,                /* 11-bit */
    .reply_mask = 0,                  /* whole ids */
    .listen_mask = 0,
    .check_config = dm_check_config,  /* ids, master id, CAN timeout, the model's ranges */
    .check_bitrate = dm_check_bitrate,/* 1M, 500k, 250k, 200k or 125k */
    .max_torque = dm_max_torque,      /* TMAX */
    .resolution = dm_resolution,      /* 16-bit position, 12-bit torque */
    .enable = dm_enable,              /* starts the bring-up */
    .disable = dm_disable,            /* FD */
    .set_zero = dm_set_zero,          /* FD, then FE */
    .fault_reset = dm_fault_reset,    /* FB, then the bring-up again */
    .poll = dm_poll,                  /* CAN timeout, MIT mode, ranges checked, FC */
    .describe_bringup = dm_describe_bringup,
    .encode = dm_encode,              /* the MIT command */
    .sync = NULL,                     /* a command acts on arrival */
    .decode = dm_decode,              /* feedback and register answers from its master id */
    .reply_ids = dm_reply_ids,        /* its master id */
    .listen_ids = dm_listen_ids,      /* its CAN id and 0x7FF */
    .fault = dm_fault,                /* the feedback's fault state, disabled by itself */
    .operating = NULL,                /* ready (poll) is its report: commands act on arrival */
    .restarted = NULL,                /* no heartbeat to say so */
    .decode_command = dm_decode_command, /* the MIT command; specials and registers carry none */
};
