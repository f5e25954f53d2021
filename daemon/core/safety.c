/* safety.c: the IDLE / RUNNING / SAFE / ESTOP state machine. */
#include "daemon/core/safety.h"

static void go(saf_machine *m, saf_state to, saf_cause cause, saf_command cmd, saf_fault fault,
               int64_t tick)
{
  m->last.from = m->state;
  m->last.to = to;
  m->last.cause = cause;
  m->last.command = cmd;
  m->last.fault = fault;
  m->last.tick = tick;
  m->state = to;
  m->transitions++;
  if (m->nstep < 2)
    m->step[m->nstep++] = m->last;
}

void SAF_Init(saf_machine *m, int auto_recover)
{
  m->state = SAF_IDLE;
  m->faults = 0;
  m->auto_recover = auto_recover;
  m->transitions = 0;
  m->nstep = 0;
  go(m, SAF_IDLE, SAF_CAUSE_START, SAF_CMD_NONE, SAF_F_COUNT, 0);
  m->transitions = 0;
  m->nstep = 0;
}

static saf_fault SAF_FirstFault(uint32_t faults)
{
  for (int f = 0; f < SAF_F_COUNT; f++)
    if (faults & (1u << f))
      return (saf_fault)f;
  return SAF_F_COUNT;
}

int SAF_Step(saf_machine *m, saf_command command, uint32_t faults, int64_t tick)
{
  const saf_state before = m->state;
  int refused = 0;
  m->nstep = 0;
  switch (command) {
  case SAF_CMD_ESTOP:
    if (m->state != SAF_ESTOP)
      go(m, SAF_ESTOP, SAF_CAUSE_COMMAND, command, SAF_F_COUNT, tick);
    break;
  case SAF_CMD_CLEAR_FAULT:
    /* outside ESTOP it changes no state: the controller resets the drive
     * faults it has latched (a fault active after that still holds SAFE) */
    if (m->state == SAF_ESTOP)
      go(m, SAF_IDLE, SAF_CAUSE_COMMAND, command, SAF_F_COUNT, tick);
    break;
  case SAF_CMD_ENABLE:
    if (m->state == SAF_IDLE || m->state == SAF_SAFE)
      go(m, SAF_RUNNING, SAF_CAUSE_COMMAND, command, SAF_F_COUNT, tick);
    else if (m->state == SAF_ESTOP)
      refused = 1;
    break;
  case SAF_CMD_DISABLE:
    if (m->state == SAF_RUNNING || m->state == SAF_SAFE)
      go(m, SAF_IDLE, SAF_CAUSE_COMMAND, command, SAF_F_COUNT, tick);
    else if (m->state == SAF_ESTOP)
      refused = 1;
    break;
  case SAF_CMD_NONE:
  default:
    break;
  }
  const uint32_t newly = faults & ~m->faults;
  m->faults = faults;
  if (m->state == SAF_RUNNING && faults) {
    /* the fault that just appeared names the transition; else the first */
    go(m, SAF_SAFE, SAF_CAUSE_FAULT, SAF_CMD_NONE, SAF_FirstFault(newly ? newly : faults), tick);
  } else if (m->state == SAF_SAFE && !faults && m->auto_recover && before == SAF_SAFE) {
    go(m, SAF_RUNNING, SAF_CAUSE_RECOVERED, SAF_CMD_NONE, SAF_F_COUNT, tick);
  }
  if (refused && m->nstep == 0)
    return -1;
  return m->nstep > 0;
}

int SAF_Force(saf_machine *m, saf_state to, saf_cause cause, int64_t tick)
{
  m->nstep = 0;
  if (m->state == to)
    return 0;
  go(m, to, cause, SAF_CMD_NONE, SAF_F_COUNT, tick);
  return 1;
}

const char *SAF_StateName(saf_state s)
{
  switch (s) {
  case SAF_IDLE: return "IDLE";
  case SAF_RUNNING: return "RUNNING";
  case SAF_SAFE: return "SAFE";
  case SAF_ESTOP: return "ESTOP";
  }
  return "?";
}

const char *SAF_FaultName(saf_fault f)
{
  static const char *const names[SAF_F_COUNT] = {"stale", "invalid", "unreachable",
                                                 "infeasible", "motor", "bus"};
  return f >= 0 && f < SAF_F_COUNT ? names[f] : "none";
}

const char *SAF_CommandName(saf_command c)
{
  switch (c) {
  case SAF_CMD_NONE: return "none";
  case SAF_CMD_ENABLE: return "enable";
  case SAF_CMD_DISABLE: return "disable";
  case SAF_CMD_ESTOP: return "estop";
  case SAF_CMD_CLEAR_FAULT: return "clear_fault";
  case SAF_CMD_SET_TORQUE_SCALE: return "set_torque_scale";
  }
  return "unknown";
}
