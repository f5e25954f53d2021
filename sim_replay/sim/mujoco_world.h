/*
 * mujoco_world.h: the robot in MuJoCo (libmujoco from the mujoco-core wheel,
 * scripts/deps): the model of sim_model.h loaded, stepped with joint
 * torques, and read back as the sensors a robot has (joints) and the ones
 * only a simulation has (the true body pose, the feet, contact forces).
 * World frame: z up, the ground plane through the origin.
 */
#ifndef HEXFORCE_SIM_REPLAY_SIM_WORLD_H
#define HEXFORCE_SIM_REPLAY_SIM_WORLD_H

#include <stddef.h>

#include "control/robot.h"
#include "sim_replay/sim/sim_model.h"
#include "sim_replay/sim/physics_link.h"

typedef struct mujoco_world mujoco_world;

/* Builds the model of `robot` under `p`. Returns it, or NULL with the
 * reason (MuJoCo's) in err. */
mujoco_world *SW_Create(const hf_robot *robot, const smd_params *p, char *err, size_t err_len);
/* The same from the model's MJCF text (hexforce-sim --serve-world). */
mujoco_world *SW_CreateFromXML(const char *xml, char *err, size_t err_len);

/* The same world, run at the other end of the world link `path` (a Unix
 * socket or a virtio-serial port: physics_link.h) by hexforce-sim
 * --serve-world; everything below then behaves as it does here. Returns
 * it, or NULL with the reason in err (the link's, or the far end's). */
mujoco_world *SW_Connect(const char *path, const hf_robot *robot, const smd_params *p, char *err,
                      size_t err_len);

/* Why a remote world's link failed ("" while it works, and always here). */
const char *SW_Error(const mujoco_world *w);

void SW_Destroy(mujoco_world *w);

/* Places the body at `pos` (world, m) with yaw `heading`, at rest, and the
 * joints at q (rad, [leg][joint]). Returns 0, or -1 when a remote world's
 * link failed (SW_Error). */
int SW_Place(mujoco_world *w, const double pos[3], double heading, const double q[HF_LEGS][HF_JOINTS]);

/* One MuJoCo step with joint torques tau ([leg][joint], N m) held.
 * Returns 0, or -1 when a remote world's link failed (SW_Error). */
int SW_Step(mujoco_world *w, const double tau[HF_LEGS][HF_JOINTS]);

double SW_Time(const mujoco_world *w);
double SW_Timestep(const mujoco_world *w);

/* The joints: angle (rad) and velocity (rad/s). */
void SW_Joints(const mujoco_world *w, double q[HF_LEGS][HF_JOINTS], double qd[HF_LEGS][HF_JOINTS]);

/* The body: position (world, m), orientation (w, x, y, z; body to world),
 * linear velocity (world, m/s) and angular velocity (world, rad/s). */
void SW_Body(const mujoco_world *w, double pos[3], double quat[4], double vel[3], double omega[3]);

/* Each foot's centre (world, m) and the force the ground exerts on it
 * (world, N; 0 when it does not touch). */
void SW_Feet(const mujoco_world *w, double feet[HF_LEGS][3], double force[HF_LEGS][3]);

/* Each foot's velocity at its lowest point (world, m/s): the centre's
 * velocity plus the foot's rotation about it. A sphere that rolls without
 * sliding has 0 there; its centre moves r dtheta all the same. */
void SW_FootSlip(const mujoco_world *w, double slip[HF_LEGS][3]);

/* 1 if any geom but a foot touches the ground (the body or a limb: a
 * fall), naming the part and where in `what`. */
int SW_BodyTouches(const mujoco_world *w, char *what, size_t len);

/* A force (world, N) on the body at its centre of mass for the next steps (a push);
 * zero to end it. */
void SW_Push(mujoco_world *w, const double force[3]);

/* Everything the functions above report, in one (what a remote world
 * answers with). */
void SW_Snapshot(const mujoco_world *w, wl_snapshot *s);

#endif
