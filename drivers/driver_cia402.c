/*
 * driver_cia402.c: CANopen CiA 402 drives in cyclic synchronous torque mode
 * (mode 10), docs/design.md section 5.
 *
 *   NMT        0x000      [command, node]   0x01 start, 0x80 pre-op, 0x81 reset
 *   SYNC       0x080      []                one per bus per cycle
 *   SDO rx     0x600 + n  the bring-up's writes (SDO_LIST: 0x6060 = 10, the PDO
 *                         mapping and transmission types below, heartbeat 100 ms)
 *   RPDO1      0x200 + n  0x6040 controlword (u16) + 0x6071 target torque (s16, per-mille
 *                         of the rated torque 0x6076)
 *   TPDO1      0x180 + n  0x6041 statusword (u16) + 0x6064 position (s32)
 *   TPDO2      0x280 + n  0x606C velocity (s32) + 0x6077 torque (s16, per-mille)
 *   heartbeat  0x700 + n  [state]           0x05 operational
 *
 * All CANopen data is little-endian. The bring-up (enable, then poll every
 * cycle): NMT pre-operational; the SDO writes one at a time, each confirmed
 * (answer 0x60) within step_timeout or sent again, step_tries in all, an
 * abort (0x80, its code kept in motor_state.sdo_abort) failing at once; NMT
 * start until the first TPDO1; then the enable sequence, driven by the
 * statusword, one step per cycle: switch on disabled -> 0x06 (shutdown) ->
 * ready to switch on -> 0x07 (switch on) -> switched on -> 0x0F (enable
 * operation) -> operation enabled, within step_timeout x step_tries. A step
 * that fails leaves the drive in MOT_BU_FAILED (poll returns MOT_E_BRINGUP,
 * describe_bringup names the step and the abort code) until enable again.
 * A fault (statusword & 0x4F == 0x08) latches: the
 * drive gets disable voltage (bit 7 low) until fault_reset (an operator's
 * signed CLEAR_FAULT) asks for one rising edge on controlword bit 7, which
 * the next encode sends; quick stop is left by disable voltage. Torque is
 * commanded only in operation enabled; otherwise the target torque is 0.
 * Liveness is the TPDOs alone (motor_state.last_rx); heartbeats and SDO
 * answers are recorded, never counted as feedback.
 * Positions and velocities are in counts (counts_per_rad from config).
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "drivers/bus_budget.h"
#include "drivers/cia402_frame.h"
#include "drivers/motor.h"

#define COB_NMT CIA_COB_NMT
#define COB_TPDO1 CIA_COB_TPDO1
#define COB_TPDO2 CIA_COB_TPDO2
#define COB_SDO_RX CIA_COB_SDO_RX
#define COB_SDO_TX CIA_COB_SDO_TX
#define COB_HEARTBEAT CIA_COB_HEARTBEAT

#define CW_SHUTDOWN CIA_CW_SHUTDOWN
#define CW_SWITCH_ON CIA_CW_SWITCH_ON
#define CW_ENABLE_OPERATION CIA_CW_ENABLE_OPERATION
#define CW_DISABLE_VOLTAGE CIA_CW_DISABLE_VOLTAGE
#define CW_FAULT_RESET CIA_CW_FAULT_RESET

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

static int node_ok(const motor_config *cfg)
{
  return cfg->node_id >= 1 && cfg->node_id <= 127;
}

static void rpdo1(const motor_config *cfg, uint16_t cw, int16_t torque, hf_can_frame *out)
{
  CIA_PackRpdo1(cfg->node_id, cw, torque, out);
}

/* The bring-up's SDO writes, in order, all expedited downloads in
 * pre-operational (CiA 301): the mode, then each PDO switched off, mapped
 * as this driver reads and writes it, made synchronous and switched on, then
 * the heartbeat the bus budget assumes. Written rather than read back: a
 * drive's defaults are not relied on. */
typedef struct {
  uint16_t index;
  uint8_t sub, size;        /* size: 1, 2 or 4 bytes */
  uint32_t value;
  int plus_node;            /* value + node id (a COB-ID) */
  const char *what;
} cia_sdo;

static const cia_sdo SDO_LIST[] = {
  {0x6060, 0, 1, 10, 0, "modes of operation: cyclic synchronous torque"},
  {0x1400, 1, 4, 0x80000200u, 1, "RPDO1 off"},
  {0x1600, 0, 1, 0, 0, "RPDO1 mapping cleared"},
  {0x1600, 1, 4, 0x60400010u, 0, "RPDO1 mapping: controlword"},
  {0x1600, 2, 4, 0x60710010u, 0, "RPDO1 mapping: target torque"},
  {0x1600, 0, 1, 2, 0, "RPDO1 mapping: 2 entries"},
  {0x1400, 2, 1, 1, 0, "RPDO1 transmission type: synchronous"},
  {0x1400, 1, 4, 0x00000200u, 1, "RPDO1 on"},
  {0x1800, 1, 4, 0x80000180u, 1, "TPDO1 off"},
  {0x1A00, 0, 1, 0, 0, "TPDO1 mapping cleared"},
  {0x1A00, 1, 4, 0x60410010u, 0, "TPDO1 mapping: statusword"},
  {0x1A00, 2, 4, 0x60640020u, 0, "TPDO1 mapping: position"},
  {0x1A00, 0, 1, 2, 0, "TPDO1 mapping: 2 entries"},
  {0x1800, 2, 1, 1, 0, "TPDO1 transmission type: every SYNC"},
  {0x1800, 1, 4, 0x00000180u, 1, "TPDO1 on"},
  {0x1801, 1, 4, 0x80000280u, 1, "TPDO2 off"},
  {0x1A01, 0, 1, 0, 0, "TPDO2 mapping cleared"},
  {0x1A01, 1, 4, 0x606C0020u, 0, "TPDO2 mapping: velocity"},
  {0x1A01, 2, 4, 0x60770010u, 0, "TPDO2 mapping: torque"},
  {0x1A01, 0, 1, 2, 0, "TPDO2 mapping: 2 entries"},
  {0x1801, 2, 1, 1, 0, "TPDO2 transmission type: every SYNC"},
  {0x1801, 1, 4, 0x00000280u, 1, "TPDO2 on"},
  {0x1017, 0, 2, 100, 0, "heartbeat producer: 100 ms"},
};
#define SDO_COUNT ((int)(sizeof SDO_LIST / sizeof SDO_LIST[0]))

static void sdo_request(const motor_config *cfg, int k, hf_can_frame *out)
{
  const cia_sdo *w = &SDO_LIST[k];
  const uint32_t v = w->value + (w->plus_node ? cfg->node_id : 0u);
  memset(out, 0, sizeof *out);
  out->id = COB_SDO_RX + cfg->node_id;
  out->len = 8;
  out->data[0] = w->size == 1 ? CIA_SDO_DOWNLOAD_1 : w->size == 2 ? CIA_SDO_DOWNLOAD_2
                                                                : CIA_SDO_DOWNLOAD_4;
  out->data[1] = (uint8_t)(w->index & 0xFF);
  out->data[2] = (uint8_t)(w->index >> 8);
  out->data[3] = w->sub;
  for (int b = 0; b < 4; b++)
    out->data[4 + b] = (uint8_t)(v >> (8 * b));
}

static void nmt(uint8_t command, const motor_config *cfg, hf_can_frame *out)
{
  CIA_PackNmt(command, cfg->node_id, out);
}

/* Starts the bring-up: NMT pre-operational (where the PDO mapping may be
 * written), and the state machine held at shutdown; poll sends the SDO
 * writes, the NMT start and follows the enable sequence. */
static int cia_enable(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max)
{
  if (max < 2)
    return MOT_E_SPACE;
  if (!node_ok(cfg))
    return MOT_E_CONFIG;
  nmt(CIA_NMT_PRE_OPERATIONAL, cfg, &out[0]);
  rpdo1(cfg, CW_SHUTDOWN, 0, &out[1]);
  st->controlword = CW_SHUTDOWN;
  st->enable_requested = 1;
  st->mode_confirmed = 0;   /* until the SDO answer says so */
  st->sdo_abort = 0;
  st->bringup = MOT_BU_SDO;
  st->bringup_sdo = 0;
  st->bringup_tries = 0;
  st->bringup_sent = -1.0;
  st->bringup_started = -1.0;
  st->sdo_answer = 0;
  st->bringup_failed = MOT_BU_NONE;
  return 2;
}

/* One cycle of the bring-up at `now` (see motor.h). Each step is a request
 * and its answer: sent again after step_timeout, failed after step_tries;
 * an SDO abort fails at once (the drive said no: retrying will not help). */
static int cia_poll(const motor_config *cfg, motor_state *st, double now, hf_can_frame *out,
                    int max)
{
  if (!node_ok(cfg))
    return MOT_E_CONFIG;
  const double timeout = MOT_StepTimeout(cfg);
  for (int guard = 0; guard < 3; guard++) {
    switch ((mot_bringup)st->bringup) {
    case MOT_BU_NONE:
    case MOT_BU_READY:
      return 0;
    case MOT_BU_FAILED:
      return MOT_E_BRINGUP;
    case MOT_BU_SDO:
      switch (MOT_AdvanceRequestList(st, SDO_COUNT, MOT_BU_START)) {
      case MOT_E_BRINGUP:
        return MOT_E_BRINGUP;   /* refused */
      case 1:
        continue;   /* confirmed: the next one */
      default:
        break;
      }
      if (st->bringup_sent >= 0.0 && now - st->bringup_sent < timeout)
        return 0;   /* waiting for the answer */
      if (st->bringup_tries >= MOT_StepTries(cfg))
        return MOT_FailBringup(st);
      if (max < 1)
        return MOT_E_SPACE;
      sdo_request(cfg, st->bringup_sdo, out);
      st->sdo_answer = 0;
      st->bringup_sent = now;
      st->bringup_tries++;
      return 1;
    case MOT_BU_START:
      /* the first TPDO1 after NMT start says the drive is operational */
      if (st->bringup_sent >= 0.0 && st->have_statusword && st->last_rx >= st->bringup_sent) {
        st->bringup = MOT_BU_ENABLING;
        st->bringup_started = now;
        st->bringup_tries = 0;
        continue;
      }
      if (st->bringup_sent >= 0.0 && now - st->bringup_sent < timeout)
        return 0;
      if (st->bringup_tries >= MOT_StepTries(cfg))
        return MOT_FailBringup(st);
      if (max < 1)
        return MOT_E_SPACE;
      nmt(CIA_NMT_START, cfg, out);
      st->bringup_sent = now;
      st->bringup_tries++;
      return 1;
    case MOT_BU_ENABLING:
      /* encode drives the controlword from the statusword, cycle by cycle */
      if (st->have_statusword && MOT_Cia402State(st->statusword) == CIA_OPERATION_ENABLED) {
        st->bringup = MOT_BU_READY;
        return 0;
      }
      if (now - st->bringup_started > timeout * MOT_StepTries(cfg))
        return MOT_FailBringup(st);
      return 0;
    }
  }
  return 0;
}

static int cia_describe_bringup(const motor_config *cfg, const motor_state *st, char *buf,
                                size_t len)
{
  const double ms = MOT_StepTimeout(cfg) * 1e3;
  const int tries = MOT_StepTries(cfg);
  switch ((mot_bringup)st->bringup_failed) {
  case MOT_BU_SDO: {
    const int k = st->bringup_sdo < SDO_COUNT ? st->bringup_sdo : SDO_COUNT - 1;
    const cia_sdo *w = &SDO_LIST[k];
    if (st->sdo_answer < 0)
      return snprintf(buf, len, "bring-up: SDO write 0x%04X:%02X (%s) refused, abort code "
                      "0x%08X", w->index, w->sub, w->what, (unsigned)st->sdo_abort);
    return snprintf(buf, len, "bring-up: SDO write 0x%04X:%02X (%s) not answered in %.0f ms, "
                    "%d tries", w->index, w->sub, w->what, ms, tries);
  }
  case MOT_BU_START:
    return snprintf(buf, len, "bring-up: NMT start: no TPDO1 in %.0f ms, %d tries", ms, tries);
  case MOT_BU_ENABLING:
    return snprintf(buf, len, "bring-up: enabling: statusword 0x%04X (%s), not operation "
                    "enabled after %.0f ms", st->statusword,
                    st->have_statusword ? MOT_Cia402StateName(MOT_Cia402State(st->statusword))
                                        : "none received", ms * tries);
  default:
    return snprintf(buf, len, "bring-up: %s", MOT_BringupStepName(st->bringup));
  }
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
  st->bringup = MOT_BU_NONE;
  st->fault_reset_request = 0;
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
  /* a latched fault: disable voltage, even once the drive's own fault bit
   * has cleared by itself (it was re-armed to operation enabled before a
   * signed CLEAR_FAULT: issue 28); the reset edge comes after the clear */
  if (st->held_off)
    return CW_DISABLE_VOLTAGE;
  /* not a step of the enable sequence before the drive is configured and
   * operational (a fault is still held, and reset only when asked) */
  const int operational = st->bringup == MOT_BU_ENABLING || st->bringup == MOT_BU_READY;
  const cia402_state state = MOT_Cia402State(st->statusword);
  if (!operational && state != CIA_FAULT)
    return CW_SHUTDOWN;
  /* a reset asked for a fault that is gone is forgotten: it must never
   * fire on a later fault by itself */
  if (operational && state != CIA_FAULT)
    st->fault_reset_request = 0;
  switch (state) {
  case CIA_FAULT:
    /* latched: one rising edge on bit 7 when an operator asked for it (0
     * first if the last controlword had it set), else bit 7 low; only once
     * operational (a pre-operational drive ignores PDOs: the request waits) */
    if (st->fault_reset_request && operational && !(st->controlword & CW_FAULT_RESET)) {
      st->fault_reset_request = 0;
      st->fault_resets_sent++;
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
  const int enabled = st->have_statusword && st->bringup == MOT_BU_READY && !st->held_off &&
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
    if (CIA_UnpackTpdo1(f, &st->statusword, &st->position) != 0)
      return MOT_E_MALFORMED;
    st->have_statusword = 1;
  } else if (id == COB_TPDO2 + n) {
    if (CIA_UnpackTpdo2(f, &st->velocity, &st->torque) != 0)
      return MOT_E_MALFORMED;
    if (!st->have_statusword)
      return 0;   /* no TPDO1 yet: no position, so no feedback (nor liveness) */
  } else if (id == COB_SDO_TX + n) {
    /* the answer to the bring-up's pending write: 0x60 confirms, 0x80
     * aborts (code in d4..d7); not process data: it says nothing of the
     * drive's liveness */
    if (f->len != 8)
      return MOT_E_MALFORMED;
    const uint16_t index = CIA_GetU16(&f->data[1]);
    const uint8_t sub = f->data[3];
    const int k = st->bringup_sdo;
    if (st->bringup == MOT_BU_SDO && k < SDO_COUNT && index == SDO_LIST[k].index &&
        sub == SDO_LIST[k].sub &&
        (f->data[0] == CIA_SDO_DOWNLOAD_OK || f->data[0] == CIA_SDO_ABORT)) {
      const int ok = f->data[0] == CIA_SDO_DOWNLOAD_OK;
      st->sdo_answer = ok ? 1 : -1;
      st->sdo_abort = ok ? 0u : (uint32_t)CIA_GetS32(&f->data[4]);
      if (index == CIA_OBJ_MODES_OF_OPERATION)
        st->mode_confirmed = ok;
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

static const char *cia_check_config(const motor_config *cfg, char *why, size_t len)
{
  if (!node_ok(cfg)) {
    snprintf(why, len, "a CANopen node id is 1..127");
    return "id";
  }
  if (!(cfg->rated_torque > 0.0) || !(cfg->counts_per_rad > 0.0) || !isfinite(cfg->rated_torque) ||
      !isfinite(cfg->counts_per_rad)) {
    snprintf(why, len, "cia402 motors need rated_torque and counts_per_rad > 0");
    return "";
  }
  return NULL;
}

/* One count of position; one per mille of the rated torque. */
static void cia_resolution(const motor_config *cfg, double *position_step, double *torque_step)
{
  *position_step = 1.0 / (cfg->counts_per_rad > 0 ? cfg->counts_per_rad : 1.0);
  *torque_step = cfg->rated_torque / 1000.0;
}

/* One SYNC a bus a cycle: RPDO1 (transmission type 1) is applied at it,
 * and it asks for the TPDOs. */
static int cia_sync(hf_can_frame *out, int max)
{
  if (max < 1)
    return MOT_E_SPACE;
  CIA_PackSync(out);
  return 1;
}

static int cia_fault(const motor_state *st, const motor_feedback *fb, uint32_t *code)
{
  (void)fb;
  if (st->have_statusword && MOT_Cia402State(st->statusword) == CIA_FAULT) {
    *code = st->statusword;
    return MOT_FAULT_STATE;
  }
  return MOT_FAULT_NONE;
}

static int cia_operating(const motor_state *st)
{
  return st->have_statusword && MOT_Cia402State(st->statusword) == CIA_OPERATION_ENABLED;
}

static int cia_restarted(const motor_state *st)
{
  return st->have_nmt && (st->nmt_state == CIA_STATE_BOOT_UP || st->nmt_state == CIA_STATE_PRE_OPERATIONAL);
}

static int cia_reply_ids(const motor_config *cfg, uint32_t *ids, int max)
{
  const uint32_t n = cfg->node_id;
  const uint32_t cob[4] = {COB_TPDO1 + n, COB_TPDO2 + n, COB_SDO_TX + n, COB_HEARTBEAT + n};
  if (max < 4)
    return MOT_E_SPACE;
  memcpy(ids, cob, sizeof cob);
  return 4;
}

static int cia_listen_ids(const motor_config *cfg, uint32_t *ids, int max)
{
  const uint32_t n = cfg->node_id;
  const uint32_t cob[4] = {CIA_COB_RPDO1 + n, COB_SDO_RX + n, COB_NMT, CIA_COB_SYNC};
  if (max < 4)
    return MOT_E_SPACE;
  memcpy(ids, cob, sizeof cob);
  return 4;
}

/* RPDO1: the controlword and the target torque, no gains. */
static int cia_decode_command(const motor_config *cfg, const hf_can_frame *f, motor_setpoint *sp,
                              unsigned *flags)
{
  if ((f->id & (CANF_EFF | CANF_RTR | CANF_ERR)) || (f->id & CANF_SFF_MASK) != CIA_COB_RPDO1 + cfg->node_id ||
      f->len != 4)
    return MOT_E_NOT_MINE;
  uint16_t cw;
  int16_t permille;
  CIA_UnpackRpdo1(f, &cw, &permille);
  *sp = (motor_setpoint){0.0, 0.0, 0.0, 0.0, permille / 1000.0 * cfg->rated_torque};
  *flags = MOT_CMD_TORQUE_ONLY | ((cw & 0x8F) == CW_ENABLE_OPERATION ? MOT_CMD_OPERATE : 0u);
  return 1;
}

const motor_driver MOT_DRIVER_CIA402 = {
    .name = "cia402",
    .heartbeats = 1,                  /* 0x700 + n, state byte */
    .torque_only = 1,                 /* cyclic synchronous torque: no gains in RPDO1 */
    .enable_sends_process_data = 1,   /* enable's RPDO1 (shutdown) is the cycle's */
    .shared_reply_id = 0,             /* each node answers on its own COB-IDs */
    .budget_protocol = BB_CIA402,     /* RPDO1 4 B, TPDO1 and TPDO2 6 B, SYNC, heartbeat */
    .check_config = cia_check_config, /* node 1..127, rated torque and counts per rad */
    .max_torque = cia_max_torque,     /* int16 per-mille of 0x6076 */
    .resolution = cia_resolution,     /* a count; a per mille of the rated torque */
    .enable = cia_enable,             /* NMT pre-op, shutdown; poll does the rest */
    .disable = cia_disable,           /* shutdown, torque 0 */
    .set_zero = cia_set_zero,         /* nothing: homing is drive-specific */
    .fault_reset = cia_fault_reset,   /* one rising edge on bit 7, next encode */
    .poll = cia_poll,                 /* pre-op, 23 SDO writes, NMT start, enable sequence */
    .describe_bringup = cia_describe_bringup, /* the step, the object, the abort code */
    .encode = cia_encode,             /* RPDO1: controlword + target torque */
    .sync = cia_sync,                 /* SYNC after the bus's RPDOs */
    .decode = cia_decode,             /* TPDO1/2, heartbeat, SDO answers */
    .reply_ids = cia_reply_ids,       /* TPDO1, TPDO2, SDO answers, heartbeat */
    .listen_ids = cia_listen_ids,     /* RPDO1, SDO requests, NMT, SYNC */
    .fault = cia_fault,               /* statusword in fault */
    .operating = cia_operating,       /* statusword operation enabled */
    .restarted = cia_restarted,       /* a boot-up or pre-operational heartbeat */
    .decode_command = cia_decode_command, /* RPDO1 */
};
