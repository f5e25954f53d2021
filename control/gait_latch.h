/*
 * gait_latch.h: the forces an unloading leg keeps (the paper's eq. 14).
 *
 * On the tick a leg turns unloading, its force f_j(t2) is latched; while it
 * unloads it carries latched_j x delta, delta going 1 -> 0. f_j(t2) comes
 * from one more solve at that tick's geometry with the outgoing legs still
 * in stance (and the legs that just landed still carrying nothing), so that
 * at delta = 1 the outgoing legs carry exactly the load and W~ = 0
 * (design.md section 3). Latching the previous tick's forces instead leaves
 * a small residual wrench of arbitrary direction that the incoming legs
 * cannot make; it is the fallback when that extra solve fails.
 *
 * Pure: no I/O, no allocation.
 */
#ifndef HEXFORCE_CONTROL_GAIT_LATCH_H
#define HEXFORCE_CONTROL_GAIT_LATCH_H

#include "control/fdist.h"

typedef struct {
  hf_leg_mode last_mode[HF_LEGS];
  double last_forces[HF_LEGS][3];   /* of the last tick whose solve was FD_OK */
  double latched[HF_LEGS][3];
} gl_latch;

/* Starts with every leg swinging and nothing latched. */
void GL_Init(gl_latch *gl);

/* Before this tick's solve: fills problem->latched. For a leg that turns
 * unloading now, solves `problem` once more with `solver` as described
 * above (using *scratch for the result). Returns a bit mask of the legs
 * (bit j for leg j + 1) that turned unloading on this tick. */
int GL_Prepare(gl_latch *gl, fd_solver *solver, const hf_robot *robot, fd_problem *problem,
               hf_method method, fd_result *scratch);

/* After this tick's solve: remembers the modes, and the forces if the
 * solve succeeded. */
void GL_Record(gl_latch *gl, const fd_problem *problem, const fd_result *result);

#endif
