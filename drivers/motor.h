/*
 * motor.h: the motor-protocol method table (one per protocol, as gpsd's
 * drivers), the setpoint and feedback every protocol speaks in SI units,
 * and the per-motor configuration. Pure encoding and decoding: frames in,
 * frames out; sending them is drivers/can_transport's job.
 *
 * Every function returns the number of frames written (>= 0), or a negative
 * MOT_E* code. No function allocates or does I/O.
 */
#ifndef HEXFORCE_DRIVERS_MOTOR_H
#define HEXFORCE_DRIVERS_MOTOR_H

#include <stddef.h>
#include <stdint.h>

#include "drivers/can_frame.h"

#define MOT_E_NOT_FINITE -1   /* a NaN or Inf in the setpoint: nothing encoded */
#define MOT_E_SPACE -2        /* the output array is too small */
#define MOT_E_NOT_MINE -3     /* the frame is not this motor's reply */
#define MOT_E_MALFORMED -4    /* the frame is this motor's but cannot be decoded */
#define MOT_E_CONFIG -5       /* the motor configuration is unusable */
#define MOT_E_BRINGUP -6      /* the drive's bring-up failed (motor_state.bringup_failed says
                               * which step; sdo_abort the drive's abort code, if any) */

/* Ranges of the MIT-mode (mini-cheetah) fields; drives differ, so they come
 * from the configuration (AK80-9 is built in). */
typedef struct {
  char name[16];
  double p_min, p_max;     /* rad */
  double v_min, v_max;     /* rad/s */
  double kp_min, kp_max;   /* N m / rad */
  double kd_min, kd_max;   /* N m s / rad */
  double t_min, t_max;     /* N m (commands and replies) */
} mit_ranges;

/* The built-in AK80-9 ranges (p +-12.5, v +-50, Kp 0-500, Kd 0-5, t +-18). */
extern const mit_ranges MOT_AK80_9;

/* The built-in RobStride models' motion-frame ranges, RS00 to RS06. */
#define MOT_ROBSTRIDE_NMODELS 7
extern const mit_ranges MOT_ROBSTRIDE_MODELS[MOT_ROBSTRIDE_NMODELS];

/* The built-in Damiao DM-J models' MIT ranges (their drives' defaults). */
#define MOT_DAMIAO_NMODELS 6
extern const mit_ranges MOT_DAMIAO_MODELS[MOT_DAMIAO_NMODELS];

typedef struct {
  uint32_t node_id;        /* CAN id of the motor (MIT) or CANopen node (1..127) */
  uint32_t master_id;      /* MIT: id the replies come from (default 0); Damiao: the
                            * drive's own MST_ID */
  mit_ranges mit;          /* MIT: field ranges */
  double rated_torque;     /* CiA 402: 0x6076, N m (target torque is per-mille of it) */
  double counts_per_rad;   /* CiA 402: position counts per radian at the motor */
  double step_timeout;     /* CiA 402 bring-up: s to wait for each step's answer (0: 0.1) */
  int step_tries;          /* ... and tries per step before it fails (0: 3) */
  int reply_bytes;         /* MIT: the reply's length, 6 or 8 (0: 6) */
  uint32_t host_id;        /* RobStride: the host's id in the frames, 0..255 */
  double drive_timeout;    /* s: the drive's own command watchdog, where it has one
                            * (RobStride's CAN timeout), set at enable; 0 off */
} motor_config;

typedef struct {
  double q;       /* position target, rad */
  double qd;      /* velocity target, rad/s */
  double kp;      /* position gain */
  double kd;      /* velocity gain */
  double tau;     /* feed-forward torque, N m */
} motor_setpoint;

/* Which fields of a setpoint were clamped to the drive's range (bits). */
#define MOT_CLAMP_Q 1u
#define MOT_CLAMP_QD 2u
#define MOT_CLAMP_KP 4u
#define MOT_CLAMP_KD 8u
#define MOT_CLAMP_TAU 16u
#define MOT_NOT_ENABLED 32u  /* the motor is not enabled: a zero command was sent instead */

typedef struct {
  double q, qd, tau;       /* decoded, SI */
  int has_temperature;
  double temperature;      /* deg C, when the reply carries it */
  int has_error;
  uint32_t error;          /* drive error code, when the reply carries it */
} motor_feedback;

/* What a driver remembers about its motor between cycles (the CiA 402
 * state machine, liveness). Zero-initialise with MOT_InitState. */
typedef struct {
  double last_rx;            /* s (caller's clock), last process data from the motor (MIT
                              * reply, CiA 402 TPDO); < 0 never. Liveness is this alone */
  double last_heartbeat;     /* s, last CANopen heartbeat; < 0 never (a separate check) */
  int fault_reset_request;   /* CiA 402: one rising edge on controlword bit 7 is due */
  unsigned fault_resets_sent;/* fault resets this driver put on the bus (a frame, or
                              * CiA 402's edge), counted so that a CLEAR_FAULT's log
                              * says how many went out, not how many were asked */
  int held_off;              /* set by the caller before each encode: the drive's fault
                              * is latched, so it gets the protocol's disabled command
                              * (CiA 402: disable voltage) whatever it reports, until
                              * the caller clears it (a signed CLEAR_FAULT) */
  int enable_requested;      /* set by enable(), cleared by disable() */
  int have_statusword;
  uint16_t statusword;       /* CiA 402 0x6041, last received */
  uint16_t controlword;      /* CiA 402 0x6040, last sent */
  int have_nmt;
  uint8_t nmt_state;         /* last heartbeat: 0x05 operational, 0x7F pre-op, 0x04 stopped */
  int mode_confirmed;        /* CiA 402: the drive acknowledged 0x6060 = 10 (SDO) */
  uint32_t sdo_abort;        /* CiA 402: abort code of a refused SDO, 0 if none */
  /* CiA 402 bring-up (poll): the step, the SDO write it is at, its tries */
  int bringup;               /* mot_bringup */
  int bringup_sdo;           /* index into the driver's SDO list */
  int bringup_tries;
  double bringup_sent;       /* when the step's last request went out; < 0 none */
  double bringup_started;    /* when the step began */
  int sdo_answer;            /* for the pending SDO: 0 none yet, 1 confirmed, -1 aborted */
  int bringup_failed;        /* mot_bringup step that failed (MOT_BU_FAILED) */
  int32_t position;          /* CiA 402 raw 0x6064 / 0x606C / 0x6077, last received */
  int32_t velocity;
  int16_t torque;
  /* RobStride, Damiao: the mode (state) of the last feedback, whether it
   * said "running" (enabled) since the last enable or fault reset;
   * RobStride: a fault the drive reported in a frame of its own (type
   * 0x15), kept until a fault reset */
  int drive_mode;
  int running_seen;
  uint32_t reported_fault;
} motor_state;

/* The bring-up steps of a drive that has one (CiA 402). */
typedef enum {
  MOT_BU_NONE = 0,     /* not enabled */
  MOT_BU_SDO,          /* pre-operational; SDO writes one by one (mode, PDO mapping,
                        * transmission types, heartbeat), each confirmed */
  MOT_BU_START,        /* NMT start sent; waiting for the first TPDO1 */
  MOT_BU_ENABLING,     /* the controlword sequence; waiting for operation enabled */
  MOT_BU_READY,        /* operation enabled: torque follows the setpoints */
  MOT_BU_FAILED        /* a step ran out of time or tries, or an SDO was refused */
} mot_bringup;

const char *MOT_BringupStepName(int step);

/* A bring-up step's answer timeout (s) and tries: the configuration's
 * (step_timeout, step_tries), else 0.1 s and 3. */
double MOT_StepTimeout(const motor_config *cfg);
int MOT_StepTries(const motor_config *cfg);

/* Marks the bring-up failed at its present step (bringup_failed says
 * which). Returns MOT_E_BRINGUP. */
int MOT_FailBringup(motor_state *st);

/* The pending request of a bring-up step that is a list of requests (an
 * SDO list, a register list; bringup_sdo the index, sdo_answer its answer):
 * refused, the bring-up failed (MOT_E_BRINGUP); confirmed, the next one
 * (after the last, the bring-up goes on to `next`): 1; else 0. */
int MOT_AdvanceRequestList(motor_state *st, int count, int next);

void MOT_InitState(motor_state *st);

/* Seconds since the motor's last process data (MIT reply, CiA 402 TPDO)
 * at `now`; INFINITY if never. A heartbeat or an SDO answer does not count:
 * a drive whose PDOs stopped is not live, whatever else it says. */
double MOT_Age(const motor_state *st, double now);

/* Seconds since the last CANopen heartbeat at `now`; INFINITY if never. */
double MOT_HeartbeatAge(const motor_state *st, double now);

/* Flags of a decoded command (decode_command). */
#define MOT_CMD_TORQUE_ONLY 1u   /* the frame carries a torque alone: q, qd and the gains are 0 */
#define MOT_CMD_OPERATE 2u       /* the frame tells the drive to apply it (CiA 402: enable
                                  * operation); without it the drive applies nothing */

/* What kind of fault a drive reports (the fault slot). */
#define MOT_FAULT_NONE 0
#define MOT_FAULT_STATE 1        /* its state machine is in fault (code: the statusword) */
#define MOT_FAULT_ERROR_CODE 2   /* its reply carries a non-zero error code (code: that) */

/* One protocol. Callers test a slot or a flag, never which driver it is. */
typedef struct motor_driver {
  const char *name;        /* "mit", "cia402", "robstride", "damiao" */
  int heartbeats;          /* its drives send CANopen heartbeats (checked separately) */
  int torque_only;         /* its drives take a torque and no gains: the host closes any
                            * Kp/Kd loop on the drive's feedback */
  int enable_sends_process_data; /* enable's frames already carry the cycle's process data:
                            * a setpoint on the enabling cycle would repeat it */
  int shared_reply_id;     /* replies come from one master id per bus and name their motor
                            * by the low byte of its id (MIT) */
  int budget_protocol;     /* how drivers/bus_budget counts its frames (BB_MIT, ...) */
  int extended_ids;        /* every frame it sends or answers has a 29-bit id: it shares a
                            * bus with an 11-bit protocol without an overlap */
  uint32_t reply_mask;     /* the bits of reply_ids' ids that identify a reply (the
                            * receive filters' mask); 0: all of them */
  uint32_t listen_mask;    /* the same for listen_ids' ids (an emulated drive's filters) */
  /* a motor's configuration by the protocol's rules (id range, reply
   * length, scaling): NULL if usable, else the configuration key at fault
   * ("id", "reply_bytes", ...) with the reason in why */
  const char *(*check_config)(const motor_config *cfg, char *why, size_t len);
  /* whether its drives run at `bitrate` (bit/s): NULL if so, else the
   * reason in why; the slot NULL: any classic CAN rate */
  const char *(*check_bitrate)(double bitrate, char *why, size_t len);
  /* the largest torque (motor side, N m) the drive can apply or be told */
  double (*max_torque)(const motor_config *cfg);
  /* one quantisation step (motor side) of a commanded position (rad) and
   * torque (N m): what a decoded command can differ from the intended one */
  void (*resolution)(const motor_config *cfg, double *position_step, double *torque_step);
  /* frames that start the drive's operating mode (CiA 402: the rest of the
   * enable sequence follows the statusword, cycle by cycle, in encode) */
  int (*enable)(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max);
  /* frames that leave it (motor free, no torque) */
  int (*disable)(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max);
  /* frames that make the present position the zero */
  int (*set_zero)(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max);
  /* one fault reset, asked for by an operator's CLEAR_FAULT (a drive fault
   * latches: no driver ever resets one by itself). CiA 402: the next encode
   * carries one rising edge on controlword bit 7 (0 frames now); MIT: enter
   * motor mode again (1 frame) */
  int (*fault_reset)(const motor_config *cfg, motor_state *st, hf_can_frame *out, int max);
  /* the bring-up, once per cycle after enable (NULL: the protocol has none,
   * the drive is ready once enabled): frames to send now (requests, retries),
   * MOT_E_BRINGUP once a step failed (it stays failed until enable again) */
  int (*poll)(const motor_config *cfg, motor_state *st, double now, hf_can_frame *out, int max);
  /* what the failed bring-up step was, as a phrase ("SDO write 0x1A00:01
   * (TPDO1 mapping) refused, abort code 0x06020000"); NULL with poll NULL */
  int (*describe_bringup)(const motor_config *cfg, const motor_state *st, char *buf, size_t len);
  /* one cycle's setpoint; *clamped (may be NULL) gets MOT_CLAMP_* bits */
  int (*encode)(const motor_config *cfg, motor_state *st, const motor_setpoint *sp,
                hf_can_frame *out, int max, unsigned *clamped);
  /* the frames that close a cycle on a bus with this protocol's drives,
   * after every other frame of the cycle (CiA 402: SYNC); NULL: none */
  int (*sync)(hf_can_frame *out, int max);
  /* 1 if frame is this motor's feedback (decoded into *fb, which holds the
   * latest of everything heard), 0 if it is this motor's but carries no
   * feedback (a heartbeat), MOT_E_NOT_MINE if it is someone else's,
   * MOT_E_MALFORMED if it is ours but broken. `now` stamps liveness. */
  int (*decode)(const motor_config *cfg, motor_state *st, const hf_can_frame *frame, double now,
                motor_feedback *fb);
  /* the CAN ids this motor's drive answers from (for receive filters):
   * the count written, MOT_E_SPACE if more than max */
  int (*reply_ids)(const motor_config *cfg, uint32_t *ids, int max);
  /* the CAN ids this motor's drive listens to (an emulated drive's
   * filters), shared ones (NMT, SYNC) included: the count, or MOT_E_SPACE */
  int (*listen_ids)(const motor_config *cfg, uint32_t *ids, int max);
  /* the fault the drive reports (MOT_FAULT_*, its code in *code) from what
   * decode kept; fb NULL when no feedback was heard since enable */
  int (*fault)(const motor_state *st, const motor_feedback *fb, uint32_t *code);
  /* 1 if the drive reports that it applies what it is told (CiA 402:
   * operation enabled); NULL: no such report, a command acts on arrival */
  int (*operating)(const motor_state *st);
  /* 1 if the drive's last heartbeat says it restarted and lost its
   * configuration (CiA 402: NMT boot-up or pre-operational): it must be
   * brought up again; NULL with heartbeats 0 */
  int (*restarted)(const motor_state *st);
  /* a command frame the host sent (a recorded bus): 1 with the setpoint
   * (motor side) in *sp and MOT_CMD_* in *flags, 0 if it is this motor's but
   * carries no setpoint (MIT enter, exit, zero), MOT_E_NOT_MINE otherwise */
  int (*decode_command)(const motor_config *cfg, const hf_can_frame *frame, motor_setpoint *sp,
                        unsigned *flags);
} motor_driver;

extern const motor_driver MOT_DRIVER_MIT;
extern const motor_driver MOT_DRIVER_CIA402;
extern const motor_driver MOT_DRIVER_ROBSTRIDE;
extern const motor_driver MOT_DRIVER_DAMIAO;

/* CiA 402 state from a statusword (0x6041), as docs/design.md section 5. */
typedef enum {
  CIA_NOT_READY, CIA_SWITCH_ON_DISABLED, CIA_READY_TO_SWITCH_ON, CIA_SWITCHED_ON,
  CIA_OPERATION_ENABLED, CIA_QUICK_STOP_ACTIVE, CIA_FAULT_REACTION, CIA_FAULT
} cia402_state;
cia402_state MOT_Cia402State(uint16_t statusword);
const char *MOT_Cia402StateName(cia402_state state);

/* The field ranges usable (every min < max, finite): 1, else 0. */
int MOT_RangesOk(const mit_ranges *r);

/* The MOT_CLAMP_* bits of the fields of sp outside the ranges. */
unsigned MOT_RangeClamps(const mit_ranges *r, const motor_setpoint *sp);

/* The driver named `name` ("mit", ...), or NULL. */
const motor_driver *MOT_FindDriver(const char *name);

/* The protocols' names, for a message ("mit, cia402, robstride or damiao"). */
const char *MOT_DriverNames(void);

#endif
