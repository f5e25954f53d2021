/*
 * gait_latch.h: the forces an unloading leg keeps (the paper's eq. 14,
 * generalised to any gait: docs/design.md section 3).
 *
 * On the tick a leg turns unloading it latches f_j(t2), the force it was
 * carrying: the distribution that was applied on the tick before, over the
 * stance set of that tick. While it unloads it carries latched_j x delta,
 * delta going 1 -> 0. So at delta = 1 no leg's force changes across the
 * switch: tripod to tripod (the incoming legs were in the air and carry
 * nothing yet), six legs to three (the staying legs keep their share),
 * ripple (4 to 3), five to four, stand to walk.
 *
 * f_j(t2) is that applied distribution carried to this tick's geometry and
 * load: one more solve at this tick with the previous tick's stance set
 * (the legs turning unloading and the legs that stay in stance; a leg that
 * has just landed carries nothing yet). With a separable objective and
 * per-leg constraints, restricting that optimum to this tick's stance legs
 * is again optimal, so this tick's solve at delta = 1 hands every leg what
 * it carried, up to one tick's change of load and geometry, and
 * equilibrium holds exactly. Solving the latch with only the unloading legs
 * in stance (this module's earlier rule) is right for tripod to tripod
 * alone: six legs to three it stepped 76 N in one tick.
 *
 * When that extra solve fails, the last applied forces themselves are
 * latched (or zero where no tick was applied yet).
 *
 * Pure: no I/O, no allocation.
 */
#ifndef HEXFORCE_CONTROL_GAIT_LATCH_H
#define HEXFORCE_CONTROL_GAIT_LATCH_H

#include "control/fdist.h"

typedef struct {
  int have_history;                 /* a tick has been recorded since GL_Init */
  hf_leg_mode last_mode[HF_LEGS];   /* of the last recorded tick */
  int last_ok;                      /* the last recorded tick's solve was FD_OK */
  double last_forces[HF_LEGS][3];   /* of that tick, when last_ok (else zero) */
  double last_lambda;               /* its loading factor (the loading legs' share) */
  double latched[HF_LEGS][3];
} gl_latch;

/* Starts with no history and nothing latched. */
void GL_Init(gl_latch *gl);

/* Before this tick's solve: fills problem->latched. For a leg that turns
 * unloading now, solves `problem` once more with `solver` over the previous
 * tick's stance set as described above (using *scratch for the result).
 * Without a recorded tick (the first one) the previous stance set is taken
 * as this tick's stance legs plus the turning ones. Returns a bit mask of
 * the legs (bit j for leg j + 1) that turned unloading on this tick. */
int GL_Prepare(gl_latch *gl, fd_solver *solver, const hf_robot *robot, fd_problem *problem,
               hf_method method, fd_result *scratch);

/* After this tick's solve: remembers the modes, and the forces (zero if the
 * solve failed: nothing of it was applied). */
void GL_Record(gl_latch *gl, const fd_problem *problem, const fd_result *result);

#endif
