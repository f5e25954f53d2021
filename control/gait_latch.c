/* gait_latch.c: latching the forces of unloading legs (eq. 14, any gait). */
#include "control/gait_latch.h"

#include <string.h>

void GL_Init(gl_latch *gl)
{
  memset(gl, 0, sizeof *gl);
  for (int j = 0; j < HF_LEGS; j++)
    gl->last_mode[j] = HF_MODE_SWING;
}

/* The mode leg j had in the distribution that was applied on the last tick,
 * as seen from this tick's problem. A leg that was loading carried its
 * blend of the last tick's lambda (GL_Prepare solves with it), whatever it
 * does now. */
static hf_leg_mode previous_mode(const gl_latch *gl, const fd_problem *problem, int j,
                                 int turning)
{
  const hf_leg_mode now = problem->mode[j];
  const hf_leg_mode last = gl->have_history ? gl->last_mode[j] : now;
  if (gl->have_history && last == HF_MODE_LOADING)
    return HF_MODE_LOADING;
  if (turning & 1 << j)   /* it carried load until now, unless it was in the air */
    return last == HF_MODE_SWING && gl->have_history ? HF_MODE_SWING : HF_MODE_STANCE;
  if ((now == HF_MODE_STANCE || now == HF_MODE_LOADING) && last == HF_MODE_SWING)
    return HF_MODE_SWING;           /* it has just landed: it carried nothing yet */
  if (now == HF_MODE_STANCE && last == HF_MODE_UNLOADING)
    return HF_MODE_SWING;           /* back from unloading: as before, it carried its latch only */
  return now;                       /* stance stays stance, unloading keeps its latch */
}

int GL_Prepare(gl_latch *gl, fd_solver *solver, const hf_robot *robot, fd_problem *problem,
               hf_method method, fd_result *scratch)
{
  int turning = 0;
  for (int j = 0; j < HF_LEGS; j++)
    if (problem->mode[j] == HF_MODE_UNLOADING &&
        (!gl->have_history || gl->last_mode[j] != HF_MODE_UNLOADING))
      turning |= 1 << j;
  if (turning) {
    fd_problem before = *problem;
    for (int j = 0; j < HF_LEGS; j++)
      before.mode[j] = previous_mode(gl, problem, j, turning);
    memcpy(before.latched, gl->latched, sizeof before.latched);
    if (gl->have_history)
      before.lambda = gl->last_lambda;
    const int ok = FD_Solve(solver, robot, &before, method, scratch) == FD_OK;
    for (int j = 0; j < HF_LEGS; j++)
      if (turning & 1 << j)
        memcpy(gl->latched[j], ok ? scratch->forces[j] : gl->last_forces[j],
               sizeof gl->latched[j]);
  }
  for (int j = 0; j < HF_LEGS; j++)
    if (problem->mode[j] != HF_MODE_UNLOADING)
      memset(gl->latched[j], 0, sizeof gl->latched[j]);
  memcpy(problem->latched, gl->latched, sizeof problem->latched);
  return turning;
}

void GL_Record(gl_latch *gl, const fd_problem *problem, const fd_result *result)
{
  for (int j = 0; j < HF_LEGS; j++)
    gl->last_mode[j] = problem->mode[j];
  gl->have_history = 1;
  gl->last_lambda = problem->lambda;
  gl->last_ok = result->status == FD_OK;
  if (gl->last_ok)
    memcpy(gl->last_forces, result->forces, sizeof gl->last_forces);
  else
    memset(gl->last_forces, 0, sizeof gl->last_forces);
}
