/*
 * sim_planner.h: what a robot runs above hexforced, played by the
 * simulator: the gait (the paper's crawl, sim_replay/world/paper_crawl.h, or a
 * six-leg stand) gives the leg modes, delta, the swing feet and the
 * desired body pose; a body controller turns the simulated state into the
 * load the feet must carry,
 *
 *   F_feet = m (a_des - g) + Kp (p_des - p) + Kd (v_des - v)     (world)
 *   M_feet = Kr e_R + Kw (w_des - w)                             (world)
 *
 * (e_R the rotation from the body's attitude to the desired one, as a
 * vector), published as the load on the body, -[F_feet; M_feet] in the body
 * frame; the simulated pose is the state estimate, the stance feet where
 * they are. Pure: no I/O.
 */
#ifndef HEXFORCE_SIM_REPLAY_SIM_PLANNER_H
#define HEXFORCE_SIM_REPLAY_SIM_PLANNER_H

#include "hexforce_body_state_t.h"
#include "sim_replay/world/paper_crawl.h"

typedef struct {
  pc_scenario gait;        /* the crawl (gait.stand: a six-leg stand; gait.walks: walks
                            * with six-leg stands between, SPL_SetWalks) */
  double warmup;           /* s standing at the gait's start pose before it starts */
  double pause;            /* s standing after each walk */
  double load_ramp;        /* s: after a walk, the landed tripod takes its share over this
                            * (loading, lambda 0 -> 1; 0: 2 tp), then six legs stand */
  double mass;             /* kg, the whole robot */
  double gravity;          /* m/s^2 */
  double lift;             /* m: the feet's centres above the ground (the foot radius) */
  double kp, kd;           /* N/m, N s/m: body position */
  double kr, kw;           /* N m/rad, N m s/rad: body attitude */
  double mu;               /* the ground's friction: the horizontal force asked of the
                            * feet stays within friction_use x mu x the vertical one */
  double slope;            /* rad: the ground's tilt (0 level) ... */
  double slope_heading;    /* ... rising along this world direction (rad) */
  double stand_up;         /* s: the session begins resting on the belly, legs out flat, and
                            * stands up over this before the gait (0: standing at t = 0) */
  double sit_down;         /* s: ... and sits down over this at sit_down_at (0: never), then
                            * rests on its belly, legs out flat, every leg in swing, no load */
  double sit_down_at;      /* s from the start */
  double rest_height;      /* m: the body's centre above the ground resting on its belly */
  double load_share;       /* the share of the loading phase the load moves over (SPL_SHARE;
                            * the rest: settling onto or off the belly) */
  double friction_use;     /* (0.35: a tripod's feet share the load unevenly, and the value
                            * dates from the QP's 4-facet pyramid, mu / sqrt 2 wide; the
                            * cone's QP would allow more, the figures are recorded with it) */
} spl_plan;

/* What the simulator measures of the robot. */
typedef struct {
  double t;                /* s since the start */
  double pos[3], quat[4];  /* body: world position, orientation (w, x, y, z) */
  double vel[3], omega[3]; /* world */
  double feet[HF_LEGS][3]; /* foot centres, world */
} spl_measured;

/* What the plan wants at t. */
typedef struct {
  double pos[3], vel[3], acc[3];   /* body, world */
  double heading, yaw_rate;
  pc_state gait;                   /* the gait's state (modes, delta, feet) */
  double foot_vel[HF_LEGS][3];     /* the feet's planned velocities, world */
  int standing;                    /* 1: a six-leg stand (before the gait, or between walks),
                                    * or standing up or sitting down */
  double load_scale;               /* the share of the body controller's load the feet carry
                                    * (below 1: the belly carries the rest) */
} spl_desired;

/* Gains for a body of `mass` kg with a 2 Hz, critically damped response;
 * friction `mu`. */
void SPL_Defaults(spl_plan *p, double mass, double gravity, double lift, double mu);

/* Transitions: after the warmup, `walks` walks of `cycles` gait cycles
 * each (a multiple of 0.5: every walk starts and ends as a tripod lands),
 * the first from the six-leg stand into the double support that unloads
 * legs 4, 5, 6, each eased in and out over `ease` s, `pause` s standing
 * after each. Returns 0, or -1 if the walks do not fit (too many, an ease
 * longer than half a walk). */
int SPL_SetWalks(spl_plan *p, int walks, double cycles, double ease, double pause);

/* The ground's height at world (x, y). */
double SPL_Ground(const spl_plan *p, double x, double y);

/* The plan's length: warmup, walks and pauses (0 for an endless gait);
 * with stand_up, from the start of the stand-up. */
double SPL_Length(const spl_plan *p);

/* Standing up and sitting down (docs/physics.md): the fractions of each
 * (reaching: the feet from folded to the ground in swing, the body resting;
 * loading: all six in stance while the load they carry rises from what the
 * belly left them, none, to the body controller's; lifting: the body from
 * its rest to the stand's height). Sitting down plays them backwards. */
#define SPL_REACH 0.3
#define SPL_LOAD 0.3

#define SPL_FOLD_REACH 0.35   /* m: a resting leg's foot from its hip, horizontally (the paper
                               * robot's legs, l2 0.2 < l3 0.3, fold out flat, not under it) */
#define SPL_FOLD_HEIGHT 0.0   /* m: ... and above the ground (its centre, less the foot's radius):
                               * on it, so that nothing drops at power-up or power-down */
#define SPL_SETTLE 0.002      /* m, and the share of the loading over which the load moves
                               * (the rest: settling onto the belly): resting_phase, sim_planner.c */
#define SPL_SHARE 0.5
#define SPL_TOUCH_DEPTH 0.001 /* m: see resting_phase (sim_planner.c) */
#define SPL_REST_AFTER 1.0    /* s resting on the belly after sitting down, in the plan's length */

/* The rotation matrix (body to world) of a unit quaternion (w, x, y, z). */
void SPL_QuatToMatrix(const double q[4], double R[3][3]);


/* The desired state at t (the gait in its own time: t - warmup), the feet
 * on the ground and the body level at its height above the ground under it. */
void SPL_Desired(const spl_plan *p, const hf_robot *robot, double t, spl_desired *d);

/* Where each swing began. A foot lifts off from where it is, not from
 * where the gait put it down: a ball foot rolls as its tibia turns (its
 * centre 4 mm on in a crawl's stance, the contact still), and a swing
 * from the gait's foothold would start with the position loop's pull
 * (2 N on a foot still on the ground, stepping its force at lift-off).
 * The target starts at the measured foot and joins the gait's swing over
 * SPL_LIFT_BLEND s (smoothstep; its velocity too): well inside the
 * planner's swings (1.8 s at the crawl's tp), which a faster gait's would
 * have to keep. */
#define SPL_LIFT_BLEND 0.2
typedef struct {
  int swinging[HF_LEGS];
  double since[HF_LEGS];       /* s: the lift-off */
  double offset[HF_LEGS][3];   /* m, world: the measured foot less the gait's, at lift-off */
} spl_liftoffs;

/* No leg in swing yet. */
void SPL_InitLiftoffs(spl_liftoffs *l);

/* The body state to publish from the measured state (seq, utime set);
 * with lift (may be NULL: the gait's swings as they are) each swing from
 * where its foot lifted off, and *d the same. */
void SPL_BodyState(const spl_plan *p, const hf_robot *robot, const spl_measured *s, int64_t seq,
                   spl_liftoffs *lift, hexforce_body_state_t *msg, spl_desired *d);

#endif
