/* motor.c: what every protocol shares: the driver registry, motor state
 * and liveness. */
#include <math.h>
#include <string.h>

#include "drivers/motor.h"

const motor_driver *MOT_FindDriver(const char *name)
{
  if (name && strcmp(name, "mit") == 0)
    return &MOT_DRIVER_MIT;
  if (name && strcmp(name, "cia402") == 0)
    return &MOT_DRIVER_CIA402;
  return NULL;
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
