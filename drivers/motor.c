/* motor.c: what every protocol shares: the driver registry, motor state
 * and liveness. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "drivers/motor.h"

/* Every protocol, in the order messages list them. */
static const motor_driver *const DRIVERS[] = {&MOT_DRIVER_MIT, &MOT_DRIVER_CIA402, &MOT_DRIVER_ROBSTRIDE,
                                              &MOT_DRIVER_DAMIAO};
#define NDRIVERS (int)(sizeof DRIVERS / sizeof DRIVERS[0])

const motor_driver *MOT_FindDriver(const char *name)
{
  for (int i = 0; name && i < NDRIVERS; i++)
    if (strcmp(name, DRIVERS[i]->name) == 0)
      return DRIVERS[i];
  return NULL;
}

const char *MOT_DriverNames(void)
{
  /* built from the registry (the same every time: a second caller's
   * build writes the same bytes) */
  static char names[96];
  if (!names[0]) {
    char buf[sizeof names] = "";
    size_t used = 0;
    for (int i = 0; i < NDRIVERS && used < sizeof buf; i++) {
      const char *sep = i == 0 ? "" : i == NDRIVERS - 1 ? " or " : ", ";
      const int n = snprintf(buf + used, sizeof buf - used, "%s%s", sep, DRIVERS[i]->name);
      used += n > 0 ? (size_t)n : 0;
    }
    memcpy(names, buf, sizeof names);
  }
  return names;
}

int MOT_RangesOk(const mit_ranges *r)
{
  return r->p_min < r->p_max && r->v_min < r->v_max && r->kp_min < r->kp_max &&
         r->kd_min < r->kd_max && r->t_min < r->t_max && isfinite(r->p_max - r->p_min) &&
         isfinite(r->v_max - r->v_min) && isfinite(r->kp_max - r->kp_min) &&
         isfinite(r->kd_max - r->kd_min) && isfinite(r->t_max - r->t_min);
}

unsigned MOT_RangeClamps(const mit_ranges *r, const motor_setpoint *sp)
{
  unsigned c = 0;
  c |= (sp->q < r->p_min || sp->q > r->p_max) ? MOT_CLAMP_Q : 0u;
  c |= (sp->qd < r->v_min || sp->qd > r->v_max) ? MOT_CLAMP_QD : 0u;
  c |= (sp->kp < r->kp_min || sp->kp > r->kp_max) ? MOT_CLAMP_KP : 0u;
  c |= (sp->kd < r->kd_min || sp->kd > r->kd_max) ? MOT_CLAMP_KD : 0u;
  c |= (sp->tau < r->t_min || sp->tau > r->t_max) ? MOT_CLAMP_TAU : 0u;
  return c;
}

double MOT_StepTimeout(const motor_config *cfg)
{
  return cfg->step_timeout > 0.0 ? cfg->step_timeout : 0.1;
}

int MOT_StepTries(const motor_config *cfg)
{
  return cfg->step_tries > 0 ? cfg->step_tries : 3;
}

int MOT_FailBringup(motor_state *st)
{
  st->bringup_failed = st->bringup;
  st->bringup = MOT_BU_FAILED;
  return MOT_E_BRINGUP;
}

int MOT_AdvanceRequestList(motor_state *st, int count, int next)
{
  if (st->bringup_sent < 0.0 || st->sdo_answer == 0)
    return 0;
  if (st->sdo_answer < 0)
    return MOT_FailBringup(st);
  st->bringup_sdo++;
  st->bringup_tries = 0;
  st->bringup_sent = -1.0;
  if (st->bringup_sdo == count)
    st->bringup = next;
  return 1;
}

void MOT_InitState(motor_state *st)
{
  memset(st, 0, sizeof *st);
  st->last_rx = -1.0;
  st->last_heartbeat = -1.0;
  st->bringup_sent = -1.0;
}

const char *MOT_BringupStepName(int step)
{
  switch ((mot_bringup)step) {
  case MOT_BU_NONE: return "not enabled";
  case MOT_BU_SDO: return "configuration (SDO)";
  case MOT_BU_START: return "NMT start";
  case MOT_BU_ENABLING: return "enabling";
  case MOT_BU_READY: return "ready";
  case MOT_BU_FAILED: return "failed";
  }
  return "?";
}

double MOT_Age(const motor_state *st, double now)
{
  return st->last_rx < 0.0 ? INFINITY : now - st->last_rx;
}

double MOT_HeartbeatAge(const motor_state *st, double now)
{
  return st->last_heartbeat < 0.0 ? INFINITY : now - st->last_heartbeat;
}
