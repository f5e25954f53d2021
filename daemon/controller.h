/*
 * controller.h: one control tick of hexforced, without any I/O.
 *
 *   CTL_BodyState / CTL_Command / CTL_Feedback   (between ticks: LCM and CAN
 *                                                 input handed in as bytes)
 *   CTL_Tick                                      (the tick: validate, IK,
 *                                                 forces, setpoints, frames)
 *   CTL_PopEvent, CTL_FillStatus                  (after the tick: logging and
 *                                                 the 10 Hz status)
 *
 * The caller (daemon/hexforced.c) owns the sockets and the clock; this
 * module owns the robot, the joint map, the solver, the gait latch, the
 * motor states and the safety machine, so that every path through a tick is
 * tested without a bus (tests/test_controller.c). After CTL_Initialise
 * nothing here allocates, blocks or logs: events go into a fixed ring that
 * the caller drains and formats outside the tick.
 *
 * Times are seconds of the caller's monotonic clock.
 */
#ifndef HEXFORCE_DAEMON_CONTROLLER_H
#define HEXFORCE_DAEMON_CONTROLLER_H

#include <stddef.h>
#include <stdint.h>

#include "config/daemon_settings.h"
#include "control/fdist.h"
#include "control/gait_latch.h"
#include "daemon/body_input.h"
#include "daemon/command_auth.h"
#include "daemon/safety.h"
#include "drivers/joint_map.h"
#include "hexforce_force_distribution_t.h"
#include "hexforce_joint_command_t.h"
#include "hexforce_joint_state_t.h"
#include "hexforce_status_t.h"

#define CTL_MAX_FRAMES 32       /* per bus per tick (CANT_MAX_BATCH) */
#define CTL_EVENTS 64           /* ring of events awaiting the logger */
#define CTL_REASON_MAX 96       /* operator reason kept from a command */

/* What one tick hands to the transport: frames per bus, in order. */
typedef struct {
  hf_can_frame frames[JM_MAX_BUSES][CTL_MAX_FRAMES];
  int nframes[JM_MAX_BUSES];
} ctl_output;

/* What the transport says about a bus before the tick. */
typedef struct {
  int down;                    /* the interface is down (sends fail with ENETDOWN) */
  uint64_t bus_off;            /* bus-off error frames seen so far */
} ctl_bus_health;

/* Why a motor fault is active (ctl_fault_detail.code of SAF_F_MOTOR). */
typedef enum {
  CTL_MF_SILENT = 1,           /* no process data for motor_timeout_ms (value: age, -1 never) */
  CTL_MF_DRIVE_ERROR = 2,      /* an MIT reply's error code (value); latched */
  CTL_MF_CIA_FAULT = 3,        /* CiA 402 fault state (value: statusword); latched */
  CTL_MF_HEARTBEAT = 4,        /* CiA 402 heartbeat missing (value: age, -1 never) */
  CTL_MF_REBOOTED = 5,         /* CiA 402 boot-up or pre-operational heartbeat once ready
                                * (value: NMT state): the drive is brought up again */
  CTL_MF_BRINGUP = 6           /* CiA 402 bring-up step failed (value: SDO abort code, 0 for
                                * a timeout); held until a signed CLEAR_FAULT or a new enable */
} ctl_motor_fault;

/* Why a bus fault is active (ctl_fault_detail.code of SAF_F_BUS). */
typedef enum { CTL_BF_DOWN = 1, CTL_BF_BUS_OFF = 2 } ctl_bus_fault;

/* Why a fault is active: enough to name it in a message. */
typedef struct {
  int motor, bus;              /* 1-based where set, 0 if not */
  int code;                    /* MOTOR: ctl_motor_fault; BUS: ctl_bus_fault */
  int latched;                 /* MOTOR: a drive fault, held until a signed CLEAR_FAULT */
  double value;                /* STALE: age (s, -1 never); MOTOR: age or error code */
  bin_verdict input;           /* INVALID from the body state */
  int from_solver;             /* INVALID / UNREACHABLE / INFEASIBLE: solver's verdict */
  fd_status status;
  fd_reason reason;
  int reason_leg, reason_joint;
  double reason_value;
  fd_constraint_ref bind[2];
  int cycles;                  /* INFEASIBLE: consecutive ticks */
} ctl_fault_detail;

typedef enum {
  CTL_EV_TRANSITION,           /* a state change (transition, reason) */
  CTL_EV_REJECT,               /* a body state rejected (verdict), rate-limited to 1/s per reason */
  CTL_EV_COMMAND,              /* a command received (command, reason) */
  CTL_EV_COMMAND_REFUSED,      /* a command that does not apply in this state */
  CTL_EV_COMMAND_MALFORMED,    /* a packet on the command channel that did not decode */
  CTL_EV_COMMAND_UNAUTHENTICATED, /* ENABLE / CLEAR_FAULT unsigned, with a bad MAC, or replayed */
  CTL_EV_FAULT_RAISED,         /* a fault newly active that changed no state (already SAFE) */
  CTL_EV_FAULT_CLEARED,        /* a fault no longer active */
  CTL_EV_DRIVE_RESET,          /* CLEAR_FAULT reset the latched drive faults (count in tick) */
  CTL_EV_UNKNOWN_FRAMES,       /* frames no joint of their bus claims: bus, count */
  CTL_EV_PERSIST_FAILED        /* the state file could not record an ESTOP (it acted) */
} ctl_event_kind;

typedef struct {
  ctl_event_kind kind;
  int64_t tick;
  saf_transition transition;
  bin_verdict verdict;
  saf_command command;
  saf_fault fault;
  saf_state state;              /* FAULT_RAISED: the state it found */
  int bus;                      /* UNKNOWN_FRAMES: bus index */
  uint32_t frame_id;            /* UNKNOWN_FRAMES: the first unknown frame's id ... */
  int frame_motor;              /* ... and its first data byte (MIT: the motor id), -1 none */
  int64_t count;                /* UNKNOWN_FRAMES: in this burst; DRIVE_RESET: drives reset */
  char reason[CTL_REASON_MAX];  /* the command's */
  ctl_fault_detail detail;      /* of `fault`, when it happened */
} ctl_event;


/* Where a tick's time goes (with controller.clock_ns set). */
typedef enum { CTL_STAGE_SOLVE = 0, CTL_STAGE_ENCODE, CTL_STAGES } ctl_stage;

typedef struct {
  /* configuration (copied at initialisation) */
  hf_robot robot;
  jm_map map;
  hf_daemon_settings set;
  int dry_run;                 /* no replies expected: motor liveness not checked */
  int64_t (*clock_ns)(void);   /* optional: times the stages of each tick */
  int64_t stage_ns[CTL_STAGES];

  fd_solver *solver;
  gl_latch latch;
  saf_machine safety;
  motor_state motors[JM_MOTORS];
  motor_feedback feedback[JM_MOTORS];   /* motor side, latest (fresh only while
                                         * MOT_Age <= motor_timeout_s) */
  int heard[JM_MOTORS];
  /* drive faults latch until a signed CLEAR_FAULT (docs/design.md section 5) */
  uint32_t drive_latched;                /* bit m: motor m's drive fault */
  int latch_code[JM_MOTORS];             /* CTL_MF_DRIVE_ERROR / CTL_MF_CIA_FAULT */
  double latch_value[JM_MOTORS];
  double reset_time[JM_MOTORS];          /* last CLEAR_FAULT reset; < 0 never */
  int cleared_since_reset[JM_MOTORS];    /* ... and the drive has reported no fault since */
  /* CiA 402 NMT since the enable (track_nmt) */
  int nmt_operational[JM_MOTORS];        /* its bring-up finished (heartbeats count from then) */
  double ready_time[JM_MOTORS];          /* ... at this time */
  int rebooted[JM_MOTORS];               /* boot-up / pre-op since: a motor fault */
  int reinit_pending[JM_MOTORS];         /* initialise it again on this tick */
  double reinit_heartbeat[JM_MOTORS];    /* the heartbeat that last triggered it */
  /* frames on a bus that no joint of that bus claims (per bus) */
  int64_t unknown_frames[JM_MAX_BUSES];
  int64_t unknown_logged[JM_MAX_BUSES];  /* counted in events so far */
  double unknown_log_time[JM_MAX_BUSES];
  uint32_t unknown_first_id[JM_MAX_BUSES];
  int unknown_first_byte[JM_MAX_BUSES];
  int motors_enabled;
  double enable_time;
  int auto_enabled;            /* auto_enable has acted (it acts once) */
  int64_t tick;

  /* input: the newest body state, and whether a tick has used it */
  hexforce_body_state_t body;
  bin_verdict body_verdict;    /* of the newest state received */
  fd_problem problem;          /* of the newest valid state */
  double body_rx_time;         /* when the newest valid state arrived; < 0 never */
  int have_body, body_pending;
  int64_t last_seq;
  int have_seq;
  double last_reject_log[BIN_R_COUNT];

  /* command authentication (CTL_SetCommandKey) */
  cau_key key;
  int have_key;
  int64_t last_counter;
  double wall_minus_mono;      /* CTL_SetWallClock: wall = monotonic + this (s) */
  int have_wall;
  int64_t commands_ahead;
  /* what must outlive a restart (CTL_SetPersist): written before acting */
  int (*persist)(void *ctx, int estop, int64_t counter);
  void *persist_ctx;
  int persisted_estop;
  int64_t persist_failures;
  int64_t commands_unsigned, commands_bad_mac, commands_replayed;

  /* pending command (ESTOP wins over anything else in the same gap) */
  saf_command pending_command;
  char pending_reason[CTL_REASON_MAX];

  /* the tick's results */
  fd_result result;
  fd_result latch_scratch;
  int result_valid;            /* result answers the current problem */
  int infeasible_run;          /* consecutive ticks without an ok distribution */
  motor_setpoint held[JM_MOTORS];   /* joint side, of the last good RUNNING tick */
  int have_held;
  motor_setpoint sent[JM_MOTORS];   /* joint side, this tick */
  unsigned clamped[JM_MOTORS];
  ctl_fault_detail fault_detail[SAF_F_COUNT];
  uint64_t bus_off_seen[JM_MAX_BUSES];
  double bus_off_time[JM_MAX_BUSES];
  double last_disable_time;

  /* counters (status_t) */
  int64_t inputs_received, inputs_used, inputs_superseded;
  int64_t rejects[BIN_R_COUNT];
  int64_t commands_received, commands_rejected;
  int64_t infeasible_ticks, setpoints_clamped, setpoints_replaced;

  /* events for the logger */
  ctl_event events[CTL_EVENTS];
  unsigned ev_head, ev_tail;
  uint64_t events_lost;

  /* outgoing LCM messages, filled by the tick (and CTL_FillStatus) */
  hexforce_joint_command_t joint_command;
  hexforce_force_distribution_t forces;
  hexforce_joint_state_t joint_state;
  char forces_reason[160];
} controller;

/* Sets up *c for `robot` and `map` (checked with JM_Check) under `set`.
 * Returns 0, or -1 with the reason in err. */
int CTL_Initialise(controller *c, const hf_robot *robot, const jm_map *map,
                   const hf_daemon_settings *set, int dry_run, char *err, size_t err_len);
void CTL_Finalise(controller *c);

/* A packet from HEXFORCE_BODY_STATE received at `now`: decoded, checked,
 * kept if it is the newest. Counted in every case. */
void CTL_BodyState(controller *c, const void *data, int len, double now);
/* From now on ENABLE and CLEAR_FAULT must carry a valid MAC under `key`
 * and a counter above min_counter (then above the last accepted). Without
 * a key they are accepted unsigned only if the settings allow it. */
void CTL_SetCommandKey(controller *c, const cau_key *key, int64_t min_counter);

/* Signed counters are wall-clock microseconds: one more than
 * CTL_COUNTER_AHEAD_S ahead of the daemon's wall clock is refused (it
 * would raise the replay floor past every honest command). */
#define CTL_COUNTER_AHEAD_S 10.0
void CTL_SetWallClock(controller *c, double wall_minus_mono);

/* persist(ctx, estop, counter) records the e-stop latch and the last
 * accepted counter (daemon/state_file.h) and returns 0, or -1. It is
 * called before a command acts: an ESTOP acts even if it fails (counted);
 * an ENABLE or CLEAR_FAULT whose counter cannot be recorded is refused. */
void CTL_SetPersist(controller *c, int (*persist)(void *ctx, int estop, int64_t counter),
                    void *ctx, int estop);

/* Starts latched in ESTOP (an e-stop from before a restart): only a signed
 * CLEAR_FAULT leaves it. */
void CTL_RestoreEstop(controller *c);

/* A packet from HEXFORCE_COMMAND. Returns 0, or -1 if it did not decode,
 * names no known command or fails authentication (counted, and an event).
 * ESTOP and DISABLE are always obeyed. */
int CTL_Command(controller *c, const void *data, int len, double now);
/* A frame received on bus `bus` (index into map.buses). Returns the motor
 * index it belonged to, or -1 if none: then it is counted per bus
 * (unknown_frames, in HEXFORCE_STATUS) and logged once per burst. */
int CTL_Feedback(controller *c, int bus, const hf_can_frame *frame, double now);

/* One tick at `now`: decides the state and fills *out with every frame to
 * send. health[] has map.nbus entries (NULL: all healthy). */
void CTL_Tick(controller *c, double now, const ctl_bus_health *health, ctl_output *out);

/* On SIGTERM: phase 0 damping to every motor (motors enabled), phase 1
 * disable frames to every motor. Fills *out. */
void CTL_Shutdown(controller *c, double now, int phase, ctl_output *out);

/* The next event for the logger: formats it as one line into buf and
 * returns its sd-daemon priority (3 error, 4 warning, 5 notice, 6 info),
 * or -1 when the ring is empty. Outside the tick. */
int CTL_PopEvent(controller *c, char *buf, size_t len);

/* Fills the controller's part of *st (state, reason, faults, input age,
 * counters); strings point into `text` (text_len bytes, kept until the
 * next call). Outside the tick. */
void CTL_FillStatus(controller *c, double now, hexforce_status_t *st, char *text, size_t text_len);

/* Writes the forces message's reason (the solver's verdict as a phrase,
 * empty when ok). Between the tick and publishing the forces. */
void CTL_DescribeForces(controller *c);

/* One phrase for fault f with detail d ("motor 4 (leg 2 femur) silent for
 * 31 ms"). Returns as snprintf. */
int CTL_DescribeFault(const controller *c, saf_fault f, const ctl_fault_detail *d, char *buf,
                      size_t len);

#endif
