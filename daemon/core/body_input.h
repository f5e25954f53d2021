/*
 * body_input.h: a body state (as the core takes it: body_msg, the fields
 * of LCM's body_state_t, decoded by daemon/io/lcm_marshal) checked and turned into a force
 * distribution problem: feet from the world frame into the body frame
 * (p_body = R^T (p_world - position), R from the unit quaternion), the
 * ground's contact normals likewise (n_body = R^T n_world; a zero normal is
 * the world's up axis), modes, delta and the load (already in the body
 * frame).
 *
 * Pure: no I/O, no allocation. A state that fails is rejected with a reason
 * the status message counts.
 */
#ifndef HEXFORCE_DAEMON_BODY_INPUT_H
#define HEXFORCE_DAEMON_BODY_INPUT_H

#include <stdint.h>

#include "control/fdist_types.h"

/* A leg's mode as the body state says it (body_state_t's SWING, STANCE,
 * UNLOADING, LOADING: the same numbers, which lcm_marshal.c asserts). */
enum { BODY_SWING = 0, BODY_STANCE = 1, BODY_UNLOADING = 2, BODY_LOADING = 3 };

/* A body state, world frame (body_state_t's fields and units). */
typedef struct {
  int64_t utime;
  int64_t seq;
  double position[3];      /* body (CoG) in the world, m */
  double orientation[4];   /* body to world, unit quaternion (w, x, y, z) */
  double feet[6][3];       /* foot points in the world, m */
  int8_t mode[6];          /* BODY_SWING, BODY_STANCE, BODY_UNLOADING or BODY_LOADING */
  double delta;            /* unloading factor */
  double loading;          /* loading factor lambda, 0 at touchdown to 1 */
  double foot_velocity[6][3];   /* swing targets' velocities, body frame, relative to the body */
  double load[6];          /* the paper's F, M on the body, body frame */
  double normals[6][3];    /* the ground's normal at each foot, world frame (0: up) */
} body_msg;

typedef enum {
  BODY_OK = 0,
  BODY_R_MALFORMED,       /* the packet did not decode as body_state_t */
  BODY_R_NOT_FINITE,      /* NaN or Inf in a field */
  BODY_R_QUATERNION,      /* | |q| - 1 | above the tolerance */
  BODY_R_MODE,            /* a mode that is not swing / stance / unloading */
  BODY_R_DELTA,           /* delta outside [0, 1] with a leg unloading, or the loading
                           * factor with a leg loading */
  BODY_R_SEQ,             /* seq not above the last accepted one */
  BODY_R_RANGE,           /* finite but absurd: a foot over 1 km from the body, a load over 1e6 */
  BODY_R_COUNT
} body_reason;

typedef struct {
  body_reason reason;
  int leg;               /* 1..6 where a leg is at fault, else 0 */
  const char *field;     /* "feet", "orientation", ... or NULL */
  double value;
} body_verdict;

/* Checks *msg (last_seq: seq of the last accepted state, have_last: 0 for
 * the first). On BODY_OK fills *problem (latched forces zero: the caller's
 * gait latch sets them). Returns verdict->reason. */
body_reason BODY_Convert(const body_msg *msg, int64_t last_seq, int have_last,
                       double quaternion_tolerance, fd_problem *problem, body_verdict *verdict);

/* "not_finite", ... for counters; the reason as a phrase for logs. */
const char *BODY_ReasonName(body_reason reason);
/* One line ("leg 3 mode 7 is not swing, stance or unloading"); returns as
 * snprintf. Not for the hot path. */
int BODY_Describe(const body_verdict *verdict, char *buf, unsigned long len);

#endif
