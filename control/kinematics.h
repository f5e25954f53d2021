/*
 * kinematics.h: forward and inverse kinematics and the Jacobian of the
 * legs (the leg model of docs/design.md section 2).
 *
 * With psi = yaw_j + q1 and r = l2 cos q2 + l3 cos(q2 + q3):
 *   foot = hip_j + (r cos psi, r sin psi, -l1 - l2 sin q2 - l3 sin(q2 + q3)).
 * q = (0, 0, pi/2) is the neutral pose. Jacobians are d foot / d q in the
 * body frame, stored row-major: jac[row][joint].
 * Nothing here allocates or does I/O.
 */
#ifndef HEXFORCE_CONTROL_KINEMATICS_H
#define HEXFORCE_CONTROL_KINEMATICS_H

#include "control/robot.h"

typedef enum {
  KIN_OK = 0,
  KIN_OUT_OF_REACH = 1,   /* farther than l2 + l3 or nearer than |l2 - l3| */
  KIN_JOINT_LIMIT = 2,    /* reachable, but a joint is outside its limits */
  KIN_SINGULAR = 3,       /* foot on the yaw axis: any q1 reaches it; q1 = 0 is
                           * returned. A pose, not a failure (limits still checked) */
  KIN_NOT_FINITE = 4,     /* NaN or Inf in the target */
  KIN_NOT_RUN = 5         /* (in results) no IK was run: the input failed before it */
} kin_status;

/* Foot position (body frame) of leg `leg` (0..5) at joint angles q. */
void KIN_Forward(const hf_robot *robot, int leg, const double q[HF_JOINTS], double foot[3]);

/* Jacobian d foot / d q of leg `leg` at q (row-major 3x3). */
void KIN_Jacobian(const hf_robot *robot, int leg, const double q[HF_JOINTS],
                  double jac[3][HF_JOINTS]);

/* Joint velocities that move leg `leg`'s foot at velocity v (body frame,
 * relative to the body) at q: the damped least squares J^T (J J^T + l^2 I)^-1 v
 * with l = KIN_DAMPING m: J's own inverse to a relative (l / sigma_min)^2
 * (under 1e-2 with the foot 0.1 m or more out from its yaw axis), bounded
 * by |v| / 2 l where J is singular (the foot on the yaw axis, the
 * leg stretched): never NaN for finite input (zeros otherwise). Returns 0,
 * or -1 if q or v is not finite (qd zero). */
#define KIN_DAMPING 5e-3
int KIN_JointVelocity(const hf_robot *robot, int leg, const double q[HF_JOINTS], const double v[3],
                      double qd[HF_JOINTS]);

/* The joint torques that hold a leg's links still against their weight
 * at q (robot's femur_mass and tibia_mass, link centres at mid-length,
 * gravity along the body's -z): dV/dq of the links' potential. Zeros when
 * both masses are 0 (whatever q). A swing leg's feedforward: without it, a leg on a
 * position loop sags by tau / Kp (0.05 kg links at Kp 30: 4.5 mrad at the
 * femur, the foot half a millimetre low, docs/physics.md). */
void KIN_LegWeightTorque(const hf_robot *robot, const double q[HF_JOINTS], double tau[HF_JOINTS]);

/* The torque each joint of a leg adds to what the force distribution asks
 * of it, at q with joint velocity targets qd: the links' weight
 * (KIN_LegWeightTorque) plus the robot's joint_friction along each
 * target, ramped in over |qd| < KIN_FRICTION_BAND (a sign would switch the
 * whole friction on and off at every reversal, and at every lift-off).
 * A non-finite q gives a non-finite torque where a link has mass, a
 * non-finite qd where the joint has friction (the caller's setpoint check
 * catches both); where neither is, the torque is 0. */
#define KIN_FRICTION_BAND 0.02   /* rad/s */
void KIN_JointFeedforward(const hf_robot *robot, const double q[HF_JOINTS],
                          const double qd[HF_JOINTS], double tau[HF_JOINTS]);

/* The largest |KIN_JointFeedforward| of joint `joint` over every pose and
 * velocity: what the force distribution leaves of tau_max for it. */
double KIN_FeedforwardBound(const hf_robot *robot, int joint);

/* Joint angles that put leg `leg`'s foot at `foot` (body frame), on the
 * robot's knee branch. Returns KIN_OK, or the reason it cannot; q is filled
 * with the nearest sensible angles in every case (never NaN), and
 * *bad_joint (if not NULL) names the joint outside its limits. */
kin_status KIN_Inverse(const hf_robot *robot, int leg, const double foot[3], double q[HF_JOINTS],
                       int *bad_joint);

/* IK and Jacobians of all six legs in one call. status[j] per leg; returns
 * the number of legs whose status is not KIN_OK. */
int KIN_InverseAll(const hf_robot *robot, const double feet[HF_LEGS][3],
                   double q[HF_LEGS][HF_JOINTS], double jac[HF_LEGS][3][HF_JOINTS],
                   kin_status status[HF_LEGS], int bad_joint[HF_LEGS]);

const char *KIN_StatusName(kin_status status);

/* The atan2 the IK uses (branch-free, batched over all legs; within 1e-15
 * rad of libm's for all finite inputs). Exposed for its test. */
double KIN_Atan2(double y, double x);

#endif
