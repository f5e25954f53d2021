/*
 * faults.c: the fault evaluation of one tick (see faults.h).
 */
#include "daemon/core/faults.h"

#include <math.h>
#include <string.h>


void FLT_Init(flt_state *s)
{
  memset(s, 0, sizeof *s);
  for (int m = 0; m < JM_MOTORS; m++)
    s->reset_time[m] = -1.0;
}

void FLT_Enabled(flt_state *s, double now)
{
  for (int m = 0; m < JM_MOTORS; m++) {
    s->nmt_operational[m] = s->rebooted[m] = s->reinit_pending[m] = 0;
    s->reinit_heartbeat[m] = now;
  }
}

void FLT_ResetSent(flt_state *s, int m, double now)
{
  s->reset_time[m] = now;
  s->cleared_since_reset[m] = 0;
}

void FLT_ForgetLatches(flt_state *s)
{
  s->drive_latched = 0;
}

void FLT_Reinitialised(flt_state *s, int m)
{
  s->reinit_pending[m] = 0;
  s->nmt_operational[m] = 0;
}

static int FLT_DriveFault(const flt_inputs *in, int m, double *value)
{
  const jm_motor *jm = &in->map->motors[m];
  uint32_t code = 0;
  const int kind = jm->driver->fault(&in->motors[m], in->heard[m] ? &in->feedback[m] : NULL, &code);
  *value = code;
  return kind == MOT_FAULT_STATE ? FLT_MF_STATE_FAULT
         : kind == MOT_FAULT_ERROR_CODE ? FLT_MF_DRIVE_ERROR : 0;
}

/* A drive whose bring-up is under way: its own timeouts judge it. */
static int bringing_up(const flt_inputs *in, int m)
{
  return in->map->motors[m].driver->poll && in->motors[m].bringup != MOT_BU_READY &&
         in->motors[m].bringup != MOT_BU_FAILED;
}

/* Follows motor m's NMT heartbeats once its bring-up is done: a boot-up or
 * pre-operational heartbeat after that means the drive rebooted (and lost
 * its configuration): it is brought up again, once per such heartbeat, and
 * stays "rebooted" until that bring-up is done. Heartbeats from before the
 * bring-up finished (pre-operational, as it asked) do not count. */
static void track_nmt(flt_state *s, const flt_inputs *in, int m, double now)
{
  const motor_state *ms = &in->motors[m];
  if (ms->bringup == MOT_BU_READY && !s->nmt_operational[m]) {
    s->nmt_operational[m] = 1;
    s->ready_time[m] = now;
    s->rebooted[m] = 0;
    s->reinit_heartbeat[m] = ms->last_heartbeat;
  }
  if (!s->nmt_operational[m] || !ms->have_nmt || !(ms->last_heartbeat > s->reinit_heartbeat[m]))
    return;
  const motor_driver *drv = in->map->motors[m].driver;
  if (drv->restarted && drv->restarted(ms)) {
    s->rebooted[m] = 1;
    s->reinit_pending[m] = 1;
    s->nmt_operational[m] = 0;
    s->reinit_heartbeat[m] = ms->last_heartbeat;
  }
}

/* Latches the drive faults reported now. After a reset (from when it is
 * sent: one waiting for the drive to be operational is not sent yet), the
 * drive's reports may still predate it (a report sampled before its next
 * cycle, or a backlog of them): the fault is active but not latched again
 * until the drive has reported no fault once (a fault after that is a new
 * one), or the reset has had its bring-up step's budget
 * (bringup_timeout_ms x bringup_tries) to act. Returns the first motor whose
 * fault waits on its reset (its value in *value), or -1. */
static int latch_drive_faults(flt_state *s, const flt_inputs *in, double now, double *value)
{
  int after_reset = -1;
  s->newly_latched = 0;
  for (int m = 0; m < JM_MOTORS; m++) {
    double v;
    const int df = FLT_DriveFault(in, m, &v);
    if (in->motors[m].fault_reset_request)
      s->reset_time[m] = now;
    if (!df && s->reset_time[m] >= 0.0 && in->motors[m].last_rx > s->reset_time[m])
      s->cleared_since_reset[m] = 1;   /* a report received since says no fault */
    if (df && s->reset_time[m] >= 0.0 && !s->cleared_since_reset[m] &&
        now - s->reset_time[m] <= in->set->bringup_timeout_s * in->set->bringup_tries) {
      if (after_reset < 0) {
        after_reset = m;
        *value = v;
      }
    } else if (df && !(s->drive_latched & 1u << m)) {
      s->drive_latched |= 1u << m;
      s->newly_latched |= 1u << m;
      s->latch_code[m] = df;
      s->latch_value[m] = v;
    }
    if (in->motors_enabled && in->map->motors[m].driver->heartbeats)
      track_nmt(s, in, m, now);
  }
  return after_reset;
}

/* The liveness faults (only once enabled, after one timeout of grace for
 * the replies): a failed bring-up, silence, a reboot, a missing heartbeat,
 * in that order. Returns the code, with *motor and *value. */
static int liveness_fault(const flt_state *s, const flt_inputs *in, double now, int *motor,
                          double *value)
{
  if (!in->motors_enabled || in->dry_run)
    return 0;
  const hf_daemon_settings *set = in->set;
  for (int m = 0; m < JM_MOTORS; m++)
    if (in->motors[m].bringup == MOT_BU_FAILED && in->map->motors[m].driver->poll) {
      *motor = m;
      *value = in->motors[m].sdo_abort;
      return FLT_MF_BRINGUP;
    }
  const double since_enable = now - in->enable_time;
  for (int m = 0; m < JM_MOTORS; m++) {
    if (bringing_up(in, m))
      continue;
    const double a = MOT_Age(&in->motors[m], now);
    if (set->motor_timeout_s > 0.0 && since_enable > set->motor_timeout_s && a > set->motor_timeout_s) {
      *motor = m;
      *value = isfinite(a) ? a : -1.0;
      return FLT_MF_SILENT;
    }
  }
  for (int m = 0; m < JM_MOTORS; m++) {
    if (!in->map->motors[m].driver->heartbeats)
      continue;
    if (s->rebooted[m]) {   /* until its new bring-up is done */
      *motor = m;
      *value = in->motors[m].nmt_state;
      return FLT_MF_REBOOTED;
    }
    if (bringing_up(in, m))
      continue;
    const double a = MOT_HeartbeatAge(&in->motors[m], now);
    /* one timeout of grace from the end of its bring-up, which sets the
     * heartbeat producer (0x1017) */
    if (set->heartbeat_timeout_s > 0.0 && s->nmt_operational[m] &&
        now - s->ready_time[m] > set->heartbeat_timeout_s && a > set->heartbeat_timeout_s) {
      *motor = m;
      *value = isfinite(a) ? a : -1.0;
      return FLT_MF_HEARTBEAT;
    }
  }
  return 0;
}

/* The motor fault of this tick into *d: the first found, most severe class
 * first (latched drive faults, liveness, a drive fault last reported before
 * its reset went out). Returns 1 if any. */
static int motor_fault(flt_state *s, const flt_inputs *in, double now, flt_detail *d)
{
  double after_reset_value = 0.0;
  const int after_reset = latch_drive_faults(s, in, now, &after_reset_value);
  int code = 0, motor = -1, latched = 0;
  double value = 0.0;
  for (int m = 0; m < JM_MOTORS && !code; m++)
    if (s->drive_latched & 1u << m) {
      code = s->latch_code[m];
      motor = m;
      value = s->latch_value[m];
      latched = 1;
    }
  if (!code) {
    code = liveness_fault(s, in, now, &motor, &value);
    latched = code == FLT_MF_BRINGUP;
  }
  if (!code && after_reset >= 0) {
    double v;
    code = FLT_DriveFault(in, after_reset, &v);
    motor = after_reset;
    value = after_reset_value;
  }
  if (!code)
    return 0;
  d->motor = motor + 1;
  d->code = code;
  d->value = value;
  d->latched = latched;
  return 1;
}

static void solver_detail(flt_detail *d, const fd_result *r)
{
  d->from_solver = 1;
  FD_Verdict(r, &d->solver);
}

/* The input and solver faults: stale, invalid, unreachable, infeasible. */
static uint32_t input_faults(const flt_inputs *in, double now, flt_detail *d)
{
  uint32_t f = 0;
  const double age = in->have_body ? now - in->body_rx_time : -1.0;
  if (!in->have_body || age > in->set->input_timeout_s) {
    f |= 1u << SAF_F_STALE;
    d[SAF_F_STALE].value = age;
  }
  const fd_result *r = in->result;
  if (in->input.reason != BODY_OK) {
    f |= 1u << SAF_F_INVALID;
    d[SAF_F_INVALID].from_solver = 0;
    d[SAF_F_INVALID].input = in->input;
  } else if (r && r->status == FD_INVALID) {
    f |= 1u << SAF_F_INVALID;
    solver_detail(&d[SAF_F_INVALID], r);
  }
  if (r && !(f & (1u << SAF_F_STALE))) {
    if (r->status == FD_UNREACHABLE) {
      f |= 1u << SAF_F_UNREACHABLE;
      solver_detail(&d[SAF_F_UNREACHABLE], r);
    }
    if ((r->status == FD_INFEASIBLE || r->status == FD_DEGENERATE) &&
        in->infeasible_run > in->set->infeasible_cycles) {
      f |= 1u << SAF_F_INFEASIBLE;
      solver_detail(&d[SAF_F_INFEASIBLE], r);
      d[SAF_F_INFEASIBLE].cycles = in->infeasible_run;
    }
  }
  return f;
}

/* A bus down, or bus-off within FLT_BUS_OFF_HOLD: the first such bus. */
static int bus_fault(flt_state *s, const flt_inputs *in, double now, flt_detail *d)
{
  if (!in->health)
    return 0;
  for (int b = 0; b < in->map->nbus; b++) {
    if (in->health[b].bus_off != s->bus_off_seen[b]) {
      s->bus_off_seen[b] = in->health[b].bus_off;
      s->bus_off_time[b] = now;
    }
    const int off = s->bus_off_time[b] > 0.0 && now - s->bus_off_time[b] < FLT_BUS_OFF_HOLD;
    if (in->health[b].down || off) {
      d->bus = b + 1;
      d->code = in->health[b].down ? FLT_BF_DOWN : FLT_BF_BUS_OFF;
      return 1;
    }
  }
  return 0;
}

uint32_t FLT_Evaluate(flt_state *s, const flt_inputs *in, double now, flt_detail d[SAF_F_COUNT])
{
  uint32_t f = input_faults(in, now, d);
  if (motor_fault(s, in, now, &d[SAF_F_MOTOR]))
    f |= 1u << SAF_F_MOTOR;
  if (bus_fault(s, in, now, &d[SAF_F_BUS]))
    f |= 1u << SAF_F_BUS;
  return f;
}
