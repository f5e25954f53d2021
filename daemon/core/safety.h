/*
 * safety.h: the daemon's state machine (IDLE, RUNNING, SAFE, ESTOP) and its
 * faults.
 *
 *   IDLE    motors disabled. ENABLE (or auto_enable at start) -> RUNNING.
 *   RUNNING forces and setpoints from the body state. Any active fault
 *           -> SAFE; DISABLE -> IDLE.
 *   SAFE    damping on every motor (Kp 0, Kd damping_kd, tau 0). With no
 *           fault left: -> RUNNING on ENABLE, or on its own if auto_recover.
 *           DISABLE -> IDLE.
 *   ESTOP   every motor disabled, from any state on ESTOP; latched: only
 *           CLEAR_FAULT leaves it, to IDLE. In the other states CLEAR_FAULT
 *           changes no state (the controller resets latched drive faults).
 *
 * Faults are re-evaluated every tick by the caller and passed in as a bit
 * set with details; a fault only counts in RUNNING and SAFE. Pure: no I/O,
 * no allocation; every transition is kept (from, to, cause) for the caller
 * to publish and log outside the tick.
 */
#ifndef HEXFORCE_DAEMON_SAFETY_H
#define HEXFORCE_DAEMON_SAFETY_H

#include <stdint.h>

typedef enum { SAF_IDLE = 0, SAF_RUNNING = 1, SAF_SAFE = 2, SAF_ESTOP = 3 } saf_state;

typedef enum {
  SAF_F_STALE = 0,     /* no body state for longer than the input timeout */
  SAF_F_INVALID,       /* the newest body state was rejected */
  SAF_F_UNREACHABLE,   /* a stance or unloading foot cannot be reached */
  SAF_F_INFEASIBLE,    /* no force distribution for longer than infeasible_cycles */
  SAF_F_MOTOR,         /* a motor stopped answering, or reports a fault */
  SAF_F_BUS,           /* a CAN interface is down or bus-off */
  SAF_F_COUNT
} saf_fault;

typedef enum {
  SAF_CMD_NONE = 0, SAF_CMD_ENABLE = 1, SAF_CMD_DISABLE = 2, SAF_CMD_ESTOP = 3,
  SAF_CMD_CLEAR_FAULT = 4,
  SAF_CMD_SET_TORQUE_SCALE = 5   /* not a state change: the controller applies it */
} saf_command;   /* values as command_t */

typedef enum {
  SAF_CAUSE_START,        /* the daemon started */
  SAF_CAUSE_COMMAND,      /* an operator command */
  SAF_CAUSE_AUTO_ENABLE,  /* auto_enable */
  SAF_CAUSE_FAULT,        /* fault `fault` became active */
  SAF_CAUSE_RECOVERED,    /* auto_recover: no fault left */
  SAF_CAUSE_SHUTDOWN,     /* SIGTERM / SIGINT */
  SAF_CAUSE_RESTORED      /* an e-stop latched before a restart (the state file) */
} saf_cause;

typedef struct {
  saf_state from, to;
  saf_cause cause;
  saf_command command;    /* SAF_CAUSE_COMMAND */
  saf_fault fault;        /* SAF_CAUSE_FAULT */
  int64_t tick;
} saf_transition;

typedef struct {
  saf_state state;
  uint32_t faults;        /* active now (bit per saf_fault) */
  int auto_recover;
  saf_transition last;    /* the latest transition */
  saf_transition step[2]; /* the transitions of the last SAF_Step / SAF_Force call */
  int nstep;
  uint64_t transitions;   /* how many so far */
} saf_machine;

/* Starts in IDLE (cause SAF_CAUSE_START). */
void SAF_Init(saf_machine *m, int auto_recover);

/* One tick: applies `command` (SAF_CMD_NONE if none), then `faults`.
 * Returns 1 if there were transitions (m->step[0 .. nstep-1] describe them:
 * a command and a fault can both act in one tick, SAFE -> RUNNING -> SAFE
 * ending where it began), else 0. A
 * command that does not apply in the present state (ENABLE or DISABLE in
 * ESTOP) returns -1 and changes nothing. */
int SAF_Step(saf_machine *m, saf_command command, uint32_t faults, int64_t tick);

/* Moves to `to` for a reason other than a command or fault (auto enable,
 * shutdown). Returns 1 if the state changed. */
int SAF_Force(saf_machine *m, saf_state to, saf_cause cause, int64_t tick);


const char *SAF_StateName(saf_state state);
const char *SAF_FaultName(saf_fault fault);
const char *SAF_CommandName(saf_command command);

#endif
