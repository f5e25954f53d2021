/*
 * sim_model.h: the physics model of a robot configuration, as MuJoCo MJCF
 * text (docs/physics.md). Built from hf_robot, so every configuration
 * gets its model: the body (box of the hips' span), the six legs as the
 * leg model of docs/design.md section 2.2 (hip yaw about the body's z at
 * `hip`, femur pitch l1 below it, knee at l2, a spherical foot at l3),
 * joint ranges, an actuator class's damping, friction and armature, the
 * contact friction mu of the configuration, a ground plane (tilted for a
 * slope). Pure: text out, no I/O.
 */
#ifndef HEXFORCE_SIM_REPLAY_SIM_MODEL_H
#define HEXFORCE_SIM_REPLAY_SIM_MODEL_H

#include <stddef.h>

#include "control/robot.h"

typedef struct {
  double total_mass;        /* kg: the robot's weight / g (250 N: the paper's load) */
  double femur_mass, tibia_mass;   /* kg per link (the configuration's when set) */
  double foot_radius;       /* m */
  double belly_depth;       /* m: the belly's bottom below the body's centre (the body's
                             * height resting on it on level ground; below the femurs' joints) */
  double armature;          /* kg m^2, each joint (an AK80-9 class drive, output side) */
  double damping;           /* N m s / rad, each joint */
  double frictionloss;      /* N m, each joint (the configuration's joint_friction when set) */
  double slope;             /* rad: the ground tilted about the axis at `slope_heading` */
  double slope_heading;     /* rad: 0: the slope rises along world x (across: pi/2) */
  double timestep;          /* s, MuJoCo's step (<= 1 ms) */
  double ground_mu;         /* the feet's friction on the ground (the configuration's mu;
                             * another value is a defect, for negative controls) */
} smd_params;

/* The stated defaults: 250 N in all; links 0.05 kg unless the
 * configuration gives femur_mass and tibia_mass (then those); foot 20 mm;
 * belly 40 mm below the femurs' joints (0.09 m for the paper robot);
 * armature 0.005, damping 0.05, friction 0.1 N m unless the
 * configuration gives joint_friction (then that); level ground; 1 ms; the
 * configuration's mu. */
void SMD_Defaults(const hf_robot *robot, smd_params *p);

/* Writes the MJCF of `robot` under `p` into buf. Returns the length (as
 * snprintf: >= len means it did not fit). Names: body "torso", joints
 * "q<leg><joint>" (q11 .. q63), foot geoms "foot<leg>", ground "ground". */
int SMD_Write(const hf_robot *robot, const smd_params *p, char *buf, size_t len);

#endif
