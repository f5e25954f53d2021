/*
 * ctl_messages.h: what the core reports, in its own structs (the fields
 * and units of the LCM messages the daemon publishes: lcmtypes/ *.lcm).
 * The core fills them and never sees the wire; daemon/io/lcm_marshal
 * turns them into HEXFORCE_FORCES, HEXFORCE_JOINT_COMMAND,
 * HEXFORCE_JOINT_STATE and HEXFORCE_STATUS.
 */
#ifndef HEXFORCE_DAEMON_CORE_CTL_MESSAGES_H
#define HEXFORCE_DAEMON_CORE_CTL_MESSAGES_H

#include <stdint.h>

#include "control/fdist_types.h"
#include "daemon/core/body_input.h"
#include "daemon/core/safety.h"
#include "drivers/joint_map.h"

/* The force distribution of a tick (force_distribution_t). */
typedef struct {
  int64_t utime;
  int64_t body_seq;                 /* seq of the body state it answers, -1 none */
  double forces[HF_LEGS][3];        /* ground force on each foot, body frame, N */
  hf_method method;                 /* as solved: reduced, qp or pinv */
  fd_status status;
  const char *reason;               /* why not ok, or a warning ("" none): CTL_DescribeForces */
  double objective;
  double residual;
  int64_t solve_ns;                 /* IK, assembly and solve */
  int certified;                    /* the answer's certificate was checked and holds */
  double kkt[FD_KKT_CONDITIONS];    /* its residuals (fd_certificate) */
} ctl_forces_msg;

/* The setpoints a tick sent, joint side (joint_command_t). */
typedef struct {
  int64_t utime;
  double q[JM_MOTORS], qd[JM_MOTORS], kp[JM_MOTORS], kd[JM_MOTORS], tau[JM_MOTORS];
  uint8_t clamped[JM_MOTORS];       /* which fields the drive's range clamped (bits) */
} ctl_joint_command_msg;

/* The drives' feedback, joint side (joint_state_t). */
typedef struct {
  int64_t utime;
  double q[JM_MOTORS], qd[JM_MOTORS], tau[JM_MOTORS];   /* NaN: never heard */
  double temperature[JM_MOTORS];    /* deg C, NaN where not reported */
  int32_t error[JM_MOTORS];         /* drive error code, 0 none */
  int64_t age_us[JM_MOTORS];        /* since last heard, -1 never */
} ctl_joint_state_msg;

#define CTL_MAX_FAULTS (SAF_F_COUNT + JM_MOTORS)   /* the faults, and every latched drive */

/* The controller's part of the status (status_t); the strings point into
 * the text CTL_FillStatus was given, or are constants. */
typedef struct {
  int64_t utime;
  saf_state state;
  const char *reason;               /* of the last transition */
  int nfaults;
  const char *faults[CTL_MAX_FAULTS];
  int64_t input_age_us;             /* of the newest body state, -1 never */
  double torque_scale;
  int64_t ticks;
  int dry_run;
  int64_t inputs_received, inputs_used, inputs_superseded;
  int nrejects;                     /* every reason but ok */
  const char *reject_reason[BODY_R_COUNT];
  int64_t reject_count[BODY_R_COUNT];
  int64_t infeasible_ticks, setpoints_clamped, setpoints_replaced;
} ctl_status_msg;

#endif
