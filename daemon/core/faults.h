/*
 * faults.h: which faults are active on a tick, and why. A pure evaluation:
 * it reads what the controller holds (the input's age and verdict, the
 * solver's result, the motors' states and feedback, the buses' health) and
 * keeps only the fault module's own memory (flt_state: the drive-fault
 * latches, their resets, the CANopen NMT tracking, bus-off times), so that
 * every rule is tested on its own (tests/unit/test_fault_eval.c).
 *
 * Rules (docs/design.md section 5): a motor is live only while its process
 * data is younger than motor_timeout_ms, with one timeout of grace after the
 * enable and none judged during a bring-up; a drive fault latches until an
 * operator's signed CLEAR_FAULT (FLT_ResetDrives), and a fault still
 * reported after the reset latches again only once the drive has reported
 * no fault since or the reset has had the bring-up step's budget.
 */
#ifndef HEXFORCE_DAEMON_FAULTS_H
#define HEXFORCE_DAEMON_FAULTS_H

#include <stdint.h>

#include "config/daemon_settings.h"
#include "control/fdist.h"
#include "daemon/core/body_input.h"
#include "daemon/core/safety.h"
#include "drivers/joint_map.h"

/* A bus that reported bus-off this recently (s) is faulted. */
#define FLT_BUS_OFF_HOLD 0.1

/* Why a motor fault is active (flt_detail.code of SAF_F_MOTOR). */
typedef enum {
  FLT_MF_SILENT = 1,           /* no process data for motor_timeout_ms (value: age, -1 never) */
  FLT_MF_DRIVE_ERROR = 2,      /* a reply's error code (value); latched */
  FLT_MF_STATE_FAULT = 3,      /* the drive's state machine in fault (value: statusword);
                                * latched */
  FLT_MF_HEARTBEAT = 4,        /* heartbeat missing (value: age, -1 never) */
  FLT_MF_REBOOTED = 5,         /* a boot-up or pre-operational heartbeat once ready (value:
                                * NMT state): the drive is brought up again */
  FLT_MF_BRINGUP = 6           /* a bring-up step failed (value: SDO abort code, 0 for a
                                * timeout); held until a signed CLEAR_FAULT or a new enable */
} flt_motor_fault;

/* Why a bus fault is active (flt_detail.code of SAF_F_BUS). */
typedef enum { FLT_BF_DOWN = 1, FLT_BF_BUS_OFF = 2 } flt_bus_fault;

/* What the transport says about a bus before the tick. */
typedef struct {
  int down;                    /* the interface is down (sends fail with ENETDOWN) */
  uint64_t bus_off;            /* bus-off error frames seen so far */
} flt_bus_health;

/* Why a fault is active: enough to name it in a message. */
typedef struct {
  int motor, bus;              /* 1-based where set, 0 if not (motor: index + 1) */
  int code;                    /* MOTOR: flt_motor_fault; BUS: flt_bus_fault */
  int latched;                 /* MOTOR: a drive fault, held until a signed CLEAR_FAULT */
  double value;                /* STALE: age (s, -1 never); MOTOR: age or error code */
  body_verdict input;          /* INVALID from the body state */
  int from_solver;             /* INVALID / UNREACHABLE / INFEASIBLE: the solver's verdict */
  fd_verdict solver;
  int cycles;                  /* INFEASIBLE: consecutive ticks */
} flt_detail;

/* The fault module's memory, per motor and per bus. */
typedef struct {
  uint32_t drive_latched;                /* bit m: motor m's drive fault is latched */
  uint32_t newly_latched;                /* ... by the last FLT_Evaluate (each named in the log) */
  int latch_code[JM_MOTORS];             /* FLT_MF_DRIVE_ERROR / FLT_MF_STATE_FAULT */
  double latch_value[JM_MOTORS];
  double reset_time[JM_MOTORS];          /* last CLEAR_FAULT reset; < 0 never */
  int cleared_since_reset[JM_MOTORS];    /* ... and the drive has reported no fault since */
  int nmt_operational[JM_MOTORS];        /* its bring-up finished (heartbeats count from then) */
  double ready_time[JM_MOTORS];          /* ... at this time */
  int rebooted[JM_MOTORS];               /* boot-up / pre-op since: a motor fault */
  int reinit_pending[JM_MOTORS];         /* bring it up again on this tick */
  double reinit_heartbeat[JM_MOTORS];    /* the heartbeat that last triggered it */
  uint64_t bus_off_seen[JM_MAX_BUSES];
  double bus_off_time[JM_MAX_BUSES];
} flt_state;

/* What one evaluation reads. */
typedef struct {
  const jm_map *map;
  const hf_daemon_settings *set;
  int dry_run;                           /* no replies expected: liveness not judged */
  const motor_state *motors;             /* [JM_MOTORS] */
  const motor_feedback *feedback;        /* [JM_MOTORS], motor side */
  const int *heard;                      /* [JM_MOTORS] */
  int motors_enabled;
  double enable_time;
  int have_body;
  double body_rx_time;
  body_verdict input;                    /* of the newest body state */
  const fd_result *result;               /* NULL: no solve yet */
  int infeasible_run;                    /* consecutive ticks without an ok distribution */
  const flt_bus_health *health;          /* [map->nbus]; NULL: all healthy */
} flt_inputs;

void FLT_Init(flt_state *s);

/* The motors were enabled at `now`: the NMT tracking starts afresh. */
void FLT_Enabled(flt_state *s, double now);

/* The faults of this tick (bits 1 << saf_fault), each with its detail in
 * d[fault]. Latches new drive faults and follows the NMT heartbeats. */
uint32_t FLT_Evaluate(flt_state *s, const flt_inputs *in, double now, flt_detail d[SAF_F_COUNT]);


/* A signed CLEAR_FAULT reset motor m's drive at `now` (its latch is
 * forgotten by FLT_ForgetLatches). */
void FLT_ResetSent(flt_state *s, int m, double now);

/* Forgets every drive-fault latch (after the resets went out). */
void FLT_ForgetLatches(flt_state *s);

/* Motor m is brought up again because it rebooted (FLT_Evaluate asked,
 * reinit_pending). */
void FLT_Reinitialised(flt_state *s, int m);

#endif
