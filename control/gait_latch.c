/* gait_latch.c: latching the forces of unloading legs (eq. 14). */
#include "control/gait_latch.h"

#include <string.h>

void GL_Init(gl_latch *gl)
{
  memset(gl, 0, sizeof *gl);
  for (int j = 0; j < HF_LEGS; j++)
    gl->last_mode[j] = HF_MODE_SWING;
}

int GL_Prepare(gl_latch *gl, fd_solver *solver, const hf_robot *robot, fd_problem *problem,
               hf_method method, fd_result *scratch)
{
  int turning = 0;
  for (int j = 0; j < HF_LEGS; j++)
    if (problem->mode[j] == HF_MODE_UNLOADING && gl->last_mode[j] != HF_MODE_UNLOADING)
      turning |= 1 << j;
  if (turning) {
    fd_problem before = *problem;
    for (int j = 0; j < HF_LEGS; j++) {
      if (turning & 1 << j)
        before.mode[j] = HF_MODE_STANCE;
      else if (before.mode[j] == HF_MODE_STANCE)
        before.mode[j] = HF_MODE_SWING;   /* the legs that just landed carry nothing yet */
    }
    memcpy(before.latched, gl->latched, sizeof before.latched);
    const int ok = FD_Solve(solver, robot, &before, method, scratch) == FD_OK;
    for (int j = 0; j < HF_LEGS; j++)
      if (turning & 1 << j)
        memcpy(gl->latched[j], ok ? scratch->forces[j] : gl->last_forces[j], sizeof gl->latched[j]);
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
  if (result->status == FD_OK)
    memcpy(gl->last_forces, result->forces, sizeof gl->last_forces);
}
