/*
 * driver_cia402.c: CANopen CiA 402 drives in cyclic synchronous torque mode
 * (mode 10), design.md section 5.
 *
 *   NMT        0x000      [command, node]   0x01 start, 0x80 pre-op, 0x81 reset
 *   SYNC       0x080      []                one per bus per cycle
 *   SDO rx     0x600 + n  0x6060 = 10       modes of operation (expedited, 1 byte)
 *   RPDO1      0x200 + n  0x6040 controlword (u16) + 0x6071 target torque (s16, per-mille
 *                         of the rated torque 0x6076)
 *   TPDO1      0x180 + n  0x6041 statusword (u16) + 0x6064 position (s32)
 *   TPDO2      0x280 + n  0x606C velocity (s32) + 0x6077 torque (s16, per-mille)
 *   heartbeat  0x700 + n  [state]           0x05 operational
 *
 * All CANopen data is little-endian. The enable sequence is driven by the
 * statusword, one step per cycle: switch on disabled -> 0x06 (shutdown) ->
 * ready to switch on -> 0x07 (switch on) -> switched on -> 0x0F (enable
 * operation) -> operation enabled, the switch on only after the drive has
 * confirmed the mode write (SDO answer 0x60; an abort 0x80 is kept in
 * motor_state.sdo_abort). A fault (statusword & 0x4F == 0x08) latches: the
 * drive gets disable voltage (bit 7 low) until fault_reset (an operator's
 * signed CLEAR_FAULT) asks for one rising edge on controlword bit 7, which
 * the next encode sends; quick stop is left by disable voltage. Torque is
 * commanded only in operation enabled; otherwise the target torque is 0.
 * Liveness is the TPDOs alone (motor_state.last_rx); heartbeats and SDO
 * answers are recorded, never counted as feedback.
 * Positions and velocities are in counts (counts_per_rad from config).
 */
#include <math.h>
#include <string.h>

#include "drivers/motor.h"

#define COB_NMT 0x000u
#define COB_SYNC 0x080u
#define COB_TPDO1 0x180u
#define COB_RPDO1 0x200u
#define COB_TPDO2 0x280u
#define COB_SDO_RX 0x600u
#define COB_SDO_TX 0x580u
#define COB_HEARTBEAT 0x700u

#define CW_SHUTDOWN 0x0006u
#define CW_SWITCH_ON 0x0007u
#define CW_ENABLE_OPERATION 0x000Fu
#define CW_DISABLE_VOLTAGE 0x0000u
#define CW_FAULT_RESET 0x0080u

cia402_state MOT_Cia402State(uint16_t sw)
{
  if ((sw & 0x4F) == 0x08) return CIA_FAULT;
  if ((sw & 0x4F) == 0x0F) return CIA_FAULT_REACTION;
  if ((sw & 0x4F) == 0x40) return CIA_SWITCH_ON_DISABLED;
  if ((sw & 0x6F) == 0x21) return CIA_READY_TO_SWITCH_ON;
  if ((sw & 0x6F) == 0x23) return CIA_SWITCHED_ON;
  if ((sw & 0x6F) == 0x27) return CIA_OPERATION_ENABLED;
  if ((sw & 0x6F) == 0x07) return CIA_QUICK_STOP_ACTIVE;
  return CIA_NOT_READY;
}

const char *MOT_Cia402StateName(cia402_state s)
{
  switch (s) {
  case CIA_NOT_READY: return "not ready to switch on";
  case CIA_SWITCH_ON_DISABLED: return "switch on disabled";
  case CIA_READY_TO_SWITCH_ON: return "ready to switch on";
  case CIA_SWITCHED_ON: return "switched on";
  case CIA_OPERATION_ENABLED: return "operation enabled";
  case CIA_QUICK_STOP_ACTIVE: return "quick stop active";
  case CIA_FAULT_REACTION: return "fault reaction active";
  case CIA_FAULT: return "fault";
  }
  return "?";
}

void MOT_Cia402Sync(hf_can_frame *out)
{
  memset(out, 0, sizeof *out);
  out->id = COB_SYNC;
}

static int node_ok(const motor_config *cfg)
{
  return cfg->node_id >= 1 && cfg->node_id <= 127;
}

static void put_u16(uint8_t *p, uint16_t v) { p[0] = (uint8_t)(v & 0xFF); p[1] = (uint8_t)(v >> 8); }
static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | p[1] << 8); }
static int32_t get_s32(const uint8_t *p)
{
  return (int32_t)((uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24);
}

static void rpdo1(const motor_config *cfg, uint16_t cw, int16_t torque, hf_can_frame *out)
{
  memset(out, 0, sizeof *out);
  out->id = COB_RPDO1 + cfg->node_id;
  out->len = 4;
  put_u16(&out->data[0], cw);
  put_u16(&out->data[2], (uint16_t)torque);
}

static int cia_enable(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max)
{
  if (max < 3)
    return MOT_E_SPACE;
  if (!node_ok(cfg))
    return MOT_E_CONFIG;
  /* SDO expedited download, 1 byte: 0x6060 sub 0 = 10 (cyclic sync torque) */
  memset(out, 0, 3 * sizeof *out);
  out[0].id = COB_SDO_RX + cfg->node_id;
  out[0].len = 8;
  const uint8_t sdo[8] = {0x2F, 0x60, 0x60, 0x00, 10, 0, 0, 0};
  memcpy(out[0].data, sdo, 8);
  /* NMT start */
  out[1].id = COB_NMT;
  out[1].len = 2;
  out[1].data[0] = 0x01;
  out[1].data[1] = (uint8_t)cfg->node_id;
  /* first step of the state machine: shutdown (-> ready to switch on) */
  rpdo1(cfg, CW_SHUTDOWN, 0, &out[2]);
  st->controlword = CW_SHUTDOWN;
  st->enable_requested = 1;
  st->mode_confirmed = 0;   /* until the SDO answer says so */
  st->sdo_abort = 0;
  return 3;
}

static int cia_disable(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max)
{
  if (max < 1)
    return MOT_E_SPACE;
  if (!node_ok(cfg))
    return MOT_E_CONFIG;
  rpdo1(cfg, CW_SHUTDOWN, 0, out);   /* power stage off, drive stays ready */
  st->controlword = CW_SHUTDOWN;
  st->enable_requested = 0;
  return 1;
}

static int cia_fault_reset(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max)
{
  (void)out; (void)max;
  if (!node_ok(cfg))
    return MOT_E_CONFIG;
  st->fault_reset_request = 1;   /* one edge, carried by the next encode's RPDO1 */
  return 0;
}

/* Target torque is int16 per-mille of the rated torque. */
static double cia_max_torque(const motor_config *cfg)
{
  return cfg->rated_torque * 32.767;
}

static int cia_set_zero(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max)
{
  /* Homing is drive-specific (0x6098 methods, 0x607C offset); not sent
   * blindly: the offset belongs in the joint map's zero_offset. */
  (void)cfg; (void)st; (void)out; (void)max;
  return 0;
}

/* The controlword for this cycle from the last statusword. */
static uint16_t next_controlword(motor_state *st)
{
  if (!st->enable_requested)
    return CW_SHUTDOWN;
  if (!st->have_statusword)
    return CW_SHUTDOWN;
  switch (MOT_Cia402State(st->statusword)) {
  case CIA_FAULT:
    /* latched: one rising edge on bit 7 when an operator asked for it (0
     * first if the last controlword had it set), else bit 7 low */
    if (st->fault_reset_request && !(st->controlword & CW_FAULT_RESET)) {
      st->fault_reset_request = 0;
      return CW_FAULT_RESET;
    }
    return CW_DISABLE_VOLTAGE;
  case CIA_FAULT_REACTION:
    return CW_DISABLE_VOLTAGE;
  case CIA_QUICK_STOP_ACTIVE:
    /* the only ways out are disable voltage (12) or enable operation (16,
     * not every drive): take the one that always works */
    return CW_DISABLE_VOLTAGE;
  case CIA_SWITCH_ON_DISABLED:
  case CIA_NOT_READY:
    return CW_SHUTDOWN;
  case CIA_READY_TO_SWITCH_ON:
    /* not a step further until the drive has confirmed the torque mode:
     * switched on in another mode could act on stale position targets */
    return st->mode_confirmed ? CW_SWITCH_ON : CW_SHUTDOWN;
  case CIA_SWITCHED_ON:
  case CIA_OPERATION_ENABLED:
    return CW_ENABLE_OPERATION;
  }
  return CW_SHUTDOWN;
}

static int cia_encode(const motor_config *cfg, motor_state *st, const motor_setpoint *sp,
                      hf_can_frame *out, int max, unsigned *clamped)
{
  if (max < 1)
    return MOT_E_SPACE;
  if (!(isfinite(sp->q) && isfinite(sp->qd) && isfinite(sp->kp) && isfinite(sp->kd) &&
        isfinite(sp->tau)))
    return MOT_E_NOT_FINITE;
  if (!node_ok(cfg) || !(cfg->rated_torque > 0.0) || !isfinite(cfg->rated_torque))
    return MOT_E_CONFIG;
  const uint16_t cw = next_controlword(st);
  /* cyclic synchronous torque: only the feed-forward torque is sent; the
   * drive's own loops are not driven from here (kp, kd ignored) */
  double permille = sp->tau / cfg->rated_torque * 1000.0;
  unsigned c = 0;
  if (permille > 32767.0) { permille = 32767.0; c |= MOT_CLAMP_TAU; }
  if (permille < -32767.0) { permille = -32767.0; c |= MOT_CLAMP_TAU; }
  const int enabled = st->have_statusword &&
                      MOT_Cia402State(st->statusword) == CIA_OPERATION_ENABLED && st->enable_requested;
  const int16_t torque = enabled ? (int16_t)lrint(permille) : 0;
  rpdo1(cfg, cw, torque, out);
  st->controlword = cw;
  if (clamped)
    *clamped = c;
  return 1;
}

static int cia_decode(const motor_config *cfg, motor_state *st, const hf_can_frame *f, double now,
                      motor_feedback *fb)
{
  if (f->id & (CANF_EFF | CANF_RTR | CANF_ERR))
    return MOT_E_NOT_MINE;
  const uint32_t id = f->id & CANF_SFF_MASK, n = cfg->node_id;
  if (id == COB_HEARTBEAT + n) {
    if (f->len != 1)
      return MOT_E_MALFORMED;
    st->nmt_state = f->data[0];
    st->have_nmt = 1;
    st->last_heartbeat = now;
    return 0;
  }
  if (id == COB_TPDO1 + n) {
    if (f->len < 6)
      return MOT_E_MALFORMED;
    st->statusword = get_u16(&f->data[0]);
    st->have_statusword = 1;
    st->position = get_s32(&f->data[2]);
  } else if (id == COB_TPDO2 + n) {
    if (f->len < 6)
      return MOT_E_MALFORMED;
    st->velocity = get_s32(&f->data[0]);
    st->torque = (int16_t)get_u16(&f->data[4]);
  } else if (id == COB_SDO_TX + n) {
    /* the answer to the 0x6060 write: 0x60 confirms, 0x80 aborts (code in
     * d4..d7); not process data: it says nothing of the drive's liveness */
    (void)now;
    if (f->len == 8 && f->data[1] == 0x60 && f->data[2] == 0x60 && f->data[3] == 0x00) {
      if (f->data[0] == 0x60) {
        st->mode_confirmed = 1;
        st->sdo_abort = 0;
      } else if (f->data[0] == 0x80) {
        st->mode_confirmed = 0;
        st->sdo_abort = (uint32_t)get_s32(&f->data[4]);
      }
    }
    return 0;
  } else {
    return MOT_E_NOT_MINE;
  }
  st->last_rx = now;
  memset(fb, 0, sizeof *fb);
  const double cpr = cfg->counts_per_rad > 0.0 ? cfg->counts_per_rad : 1.0;
  fb->q = (double)st->position / cpr;
  fb->qd = (double)st->velocity / cpr;
  fb->tau = (double)st->torque / 1000.0 * cfg->rated_torque;
  if (MOT_Cia402State(st->statusword) == CIA_FAULT) {
    fb->has_error = 1;
    fb->error = st->statusword;
  }
  return 1;
}

const motor_driver MOT_DRIVER_CIA402 = {
    .name = "cia402",
    .heartbeats = 1,                /* 0x700 + n, state byte */
    .enable = cia_enable,           /* SDO 0x6060 = 10, NMT start, shutdown */
    .disable = cia_disable,         /* shutdown, torque 0 */
    .set_zero = cia_set_zero,       /* nothing: homing is drive-specific */
    .fault_reset = cia_fault_reset, /* one rising edge on bit 7, next encode */
    .max_torque = cia_max_torque,   /* int16 per-mille of 0x6076 */
    .encode = cia_encode,           /* RPDO1: controlword + target torque */
    .decode = cia_decode,           /* TPDO1/2, heartbeat, SDO answers */
};
