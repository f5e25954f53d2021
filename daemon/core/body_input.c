/* body_input.c: checking a body state and moving its feet into the body frame. */
#include "daemon/core/body_input.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static const char *const reason_names[BODY_R_COUNT] = {
  "ok", "malformed", "not_finite", "quaternion", "mode", "delta", "seq", "range",
};

const char *BODY_ReasonName(body_reason reason)
{
  return reason >= 0 && reason < BODY_R_COUNT ? reason_names[reason] : "unknown";
}

static body_reason reject(body_verdict *v, body_reason r, int leg, const char *field, double value)
{
  v->reason = r;
  v->leg = leg;
  v->field = field;
  v->value = value;
  return r;
}

static int all_finite(const double *x, int n)
{
  int ok = 1;
  for (int i = 0; i < n; i++)
    ok &= isfinite(x[i]);
  return ok;
}

body_reason BODY_Convert(const body_msg *msg, int64_t last_seq, int have_last,
                       double quaternion_tolerance, fd_problem *problem, body_verdict *verdict)
{
  if (!all_finite(msg->position, 3))
    return reject(verdict, BODY_R_NOT_FINITE, 0, "position", 0.0);
  if (!all_finite(msg->orientation, 4))
    return reject(verdict, BODY_R_NOT_FINITE, 0, "orientation", 0.0);
  for (int j = 0; j < HF_LEGS; j++)
    if (!all_finite(msg->feet[j], 3))
      return reject(verdict, BODY_R_NOT_FINITE, j + 1, "feet", 0.0);
  if (!all_finite(msg->load, 6))
    return reject(verdict, BODY_R_NOT_FINITE, 0, "load", 0.0);
  if (!isfinite(msg->delta))
    return reject(verdict, BODY_R_NOT_FINITE, 0, "delta", 0.0);
  if (!isfinite(msg->loading))
    return reject(verdict, BODY_R_NOT_FINITE, 0, "loading", 0.0);
  for (int j = 0; j < HF_LEGS; j++)
    if (!all_finite(msg->foot_velocity[j], 3))
      return reject(verdict, BODY_R_NOT_FINITE, j + 1, "foot_velocity", 0.0);
  for (int j = 0; j < HF_LEGS; j++)
    if (!all_finite(msg->normals[j], 3))
      return reject(verdict, BODY_R_NOT_FINITE, j + 1, "normals", 0.0);
  /* finite is not enough: 1e300 overflows the solver's arithmetic */
  for (int j = 0; j < HF_LEGS; j++)
    for (int r = 0; r < 3; r++)
      if (fabs(msg->feet[j][r] - msg->position[r]) > 1e3)
        return reject(verdict, BODY_R_RANGE, j + 1, "feet", msg->feet[j][r]);
  for (int j = 0; j < HF_LEGS; j++)
    for (int r = 0; r < 3; r++)
      if (fabs(msg->foot_velocity[j][r]) > 100.0)   /* m/s: no leg swings at that */
        return reject(verdict, BODY_R_RANGE, j + 1, "foot_velocity", msg->foot_velocity[j][r]);
  for (int r = 0; r < 3; r++)
    if (fabs(msg->position[r]) > 1e7)
      return reject(verdict, BODY_R_RANGE, 0, "position", msg->position[r]);
  for (int r = 0; r < 6; r++)
    if (fabs(msg->load[r]) > 1e6)
      return reject(verdict, BODY_R_RANGE, 0, "load", msg->load[r]);
  for (int j = 0; j < HF_LEGS; j++) {   /* a zero row is world up; else a direction */
    const double *n = msg->normals[j];
    const double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (len != 0.0 && !(len > 1e-6 && len < 1e6))
      return reject(verdict, BODY_R_RANGE, j + 1, "normals", len);
  }
  const double *qv = msg->orientation;
  const double norm = sqrt(qv[0] * qv[0] + qv[1] * qv[1] + qv[2] * qv[2] + qv[3] * qv[3]);
  if (!(fabs(norm - 1.0) <= quaternion_tolerance))
    return reject(verdict, BODY_R_QUATERNION, 0, "orientation", norm);
  int unloading = 0, loading = 0;
  for (int j = 0; j < HF_LEGS; j++) {
    const int m = msg->mode[j];
    if (m != BODY_SWING && m != BODY_STANCE && m != BODY_UNLOADING && m != BODY_LOADING)
      return reject(verdict, BODY_R_MODE, j + 1, "mode", m);
    unloading |= m == BODY_UNLOADING;
    loading |= m == BODY_LOADING;
  }
  if (unloading && !(msg->delta >= 0.0 && msg->delta <= 1.0))
    return reject(verdict, BODY_R_DELTA, 0, "delta", msg->delta);
  if (loading && !(msg->loading >= 0.0 && msg->loading <= 1.0))
    return reject(verdict, BODY_R_DELTA, 0, "loading", msg->loading);
  if (have_last && msg->seq <= last_seq)
    return reject(verdict, BODY_R_SEQ, 0, "seq", (double)msg->seq);

  /* R (body to world) from the normalised quaternion; feet into the body
   * frame with R^T. */
  const double w = qv[0] / norm, x = qv[1] / norm, y = qv[2] / norm, z = qv[3] / norm;
  const double R[3][3] = {
    {1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
    {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
    {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)},
  };
  memset(problem, 0, sizeof *problem);   /* latched, margins: the controller's */
  for (int j = 0; j < HF_LEGS; j++) {
    const double d[3] = {msg->feet[j][0] - msg->position[0], msg->feet[j][1] - msg->position[1],
                         msg->feet[j][2] - msg->position[2]};
    for (int r = 0; r < 3; r++)
      problem->feet[j][r] = R[0][r] * d[0] + R[1][r] * d[1] + R[2][r] * d[2];
    problem->mode[j] = (hf_leg_mode)msg->mode[j];
    /* the ground's normal into the body frame: the world's up axis unless
     * upstream gives one (a slope, a step's edge) */
    const double up[3] = {0.0, 0.0, 1.0};
    const double *nw = msg->normals[j];
    const double *n = (nw[0] == 0.0 && nw[1] == 0.0 && nw[2] == 0.0) ? up : nw;
    for (int r = 0; r < 3; r++)
      problem->normals[j][r] = R[0][r] * n[0] + R[1][r] * n[1] + R[2][r] * n[2];
  }
  memcpy(problem->load, msg->load, sizeof problem->load);
  problem->delta = unloading ? msg->delta : 1.0;
  problem->lambda = loading ? msg->loading : 0.0;
  return reject(verdict, BODY_OK, 0, NULL, 0.0);
}

int BODY_Describe(const body_verdict *v, char *buf, unsigned long len)
{
  switch (v->reason) {
  case BODY_OK: return snprintf(buf, len, "ok");
  case BODY_R_MALFORMED: return snprintf(buf, len, "malformed body_state_t (does not decode)");
  case BODY_R_NOT_FINITE:
    if (v->leg)
      return snprintf(buf, len, "%s of leg %d not finite", v->field, v->leg);
    return snprintf(buf, len, "%s not finite", v->field);
  case BODY_R_QUATERNION:
    return snprintf(buf, len, "orientation is not a unit quaternion (|q| = %.6g)", v->value);
  case BODY_R_MODE:
    return snprintf(buf, len, "leg %d mode %.0f is not swing (0), stance (1), unloading (2) or loading (3)",
                    v->leg, v->value);
  case BODY_R_DELTA: return snprintf(buf, len, "%s %.6g outside [0, 1]", v->field ? v->field : "delta", v->value);
  case BODY_R_SEQ: return snprintf(buf, len, "seq %.0f not above the last accepted", v->value);
  case BODY_R_RANGE:
    if (v->leg)
      return snprintf(buf, len, "%s of leg %d out of range (%.6g: over 1 km from the body)", v->field,
                      v->leg, v->value);
    return snprintf(buf, len, "%s out of range (%.6g)", v->field, v->value);
  default: return snprintf(buf, len, "unknown reason %d", (int)v->reason);
  }
}
