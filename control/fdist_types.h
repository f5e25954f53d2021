/*
 * fdist_types.h: what a force-distribution problem is, and what comes back.
 * Shared by control/fdist.h (the solver) and control/reduced.h.
 */
#ifndef HEXFORCE_CONTROL_FDIST_TYPES_H
#define HEXFORCE_CONTROL_FDIST_TYPES_H

#include <stdint.h>

#include "control/kinematics.h"
#include "control/robot.h"

/* The stages of a solve FD_SetClock times (fd_result.stage_ns). */
typedef enum { FD_STAGE_KINEMATICS = 0, FD_STAGE_ASSEMBLY, FD_STAGE_SOLVE, FD_STAGE_CERTIFICATE, FD_STAGES } fd_stage;

typedef enum {
  FD_OK = 0,
  FD_INFEASIBLE = 1,   /* no forces meet equilibrium and every limit */
  FD_UNREACHABLE = 2,  /* a foot is out of reach or past a joint limit */
  FD_DEGENERATE = 3,   /* the stance cannot resist the load at all (rank) */
  FD_INVALID = 4       /* the input itself is wrong: NaN/Inf, modes, |k| >= mu */
} fd_status;

/* Which family of constraints a binding or violated row belongs to. */
typedef enum {
  FD_C_NONE = 0,
  FD_C_TORQUE,         /* |tau_i| <= tau_max_i */
  FD_C_FRICTION,       /* friction cone / pyramid facet / |f_y| <= mu* f_z, about the
                        * contact normal */
  /* f_n >= 0 needs no class: the pyramid and the cone imply it */
  FD_C_FZ_MAX          /* f_n <= fz_max (along the contact normal) */
} fd_constraint_class;

typedef struct {
  fd_constraint_class cls;
  int leg;     /* 1..6, 0 if none */
  int joint;   /* 0..2 for torque rows, else -1 */
} fd_constraint_ref;

/* Why a status is not FD_OK (FD_R_NONE when it is). */
typedef enum {
  FD_R_NONE = 0,
  FD_R_BAD_ROBOT,          /* the robot model failed ROB_Validate */
  FD_R_BAD_MODE,           /* leg: mode not swing / stance / unloading */
  FD_R_FOOT_NOT_FINITE,    /* leg */
  FD_R_LOAD_NOT_FINITE,
  FD_R_LATCHED_NOT_FINITE, /* leg */
  FD_R_BAD_MARGIN,         /* leg, joint: tau_margin negative or not finite */
  FD_R_BAD_NORMAL,         /* leg: a contact normal not finite, or too short to give a direction */
  FD_R_REDUCED_NORMALS,    /* the stance feet's normals differ: the reduction does not apply */
  FD_R_BAD_DELTA,          /* value: delta outside [0, 1] or not finite */
  FD_R_BAD_LAMBDA,         /* value: lambda outside [0, 1] or not finite, with loading legs */
  FD_R_LOADING_ALONE,      /* value: the stance legs beside the loading ones (< 3): below
                            * lambda = 1 the distribution without them stands on nothing */
  FD_R_TOO_FEW_STANCE,     /* value: stance legs (need 3..6 unless nothing is asked of them) */
  FD_R_REDUCED_NOT_TRIPOD, /* value: stance legs (the reduction needs 3) */
  FD_R_RATIO_EXCEEDS_MU,   /* value: k = W_x / W_z with |k| >= mu */
  FD_R_OUT_OF_REACH,       /* leg (with status FD_OK: a swing leg's target, a warning) */
  FD_R_JOINT_LIMIT,        /* leg, joint (likewise) */
  FD_R_CONSTRAINTS,        /* bind[0] (and bind[1]) cannot all hold */
  FD_R_MUST_PULL,          /* value: W_z <= 0: stance feet would have to pull */
  FD_R_NO_NORMAL_LOAD,     /* W_z ~ 0 but a lateral force or moment is asked */
  FD_R_UNLOADING_TORQUE,   /* leg, joint: latched x delta exceeds tau_max */
  FD_R_RANK,               /* value: rank of the stance legs' equilibrium rows (< 6) */
  FD_R_OBJECTIVE,          /* Q not positive definite (singular leg) */
  FD_R_SOLVER,             /* iteration limit (degenerate) or bad QP data (invalid) */
  FD_R_RESIDUAL,           /* value: |A G - W|inf above FD_RESIDUAL_TOL (1 + |W|max):
                            * the method returned forces that miss equilibrium */
  FD_R_CERTIFICATE         /* value: the residual out of tolerance (joint: which one, an
                            * fd_kkt_condition): the answer is not shown optimal */
} fd_reason;

/* The conditions of an optimality certificate (control/certificate.h). */
typedef enum { FD_KKT_PRIMAL = 0, FD_KKT_DUAL, FD_KKT_COMPLEMENTARITY, FD_KKT_STATIONARITY, FD_KKT_CONDITIONS } fd_kkt_condition;

/* The optimality certificate of an answer: its KKT residuals on the problem
 * its method solved (relative, dimensionless; control/certificate.h),
 * found from the problem and the forces alone. */
typedef struct {
  int checked;        /* 1: the residuals below are of this answer; 0: nothing to certify
                       * (a failed solve, the pinv baseline, fewer than 3 stance legs) */
  int ok;             /* every residual within its tolerance */
  double kkt[FD_KKT_CONDITIONS];   /* primal, dual, complementarity, stationarity */
  double tol[FD_KKT_CONDITIONS];   /* the tolerance each was held to */
  int active;         /* constraints found active (rows and friction) */
  /* the reduced method: its distance from the exact QP's optimum on the
   * same problem (FD_SetCompareQP; qp_compared 0 when not computed) */
  int qp_compared;
  double qp_distance;        /* |G_reduced - G_qp|inf, N */
  double qp_objective_gap;   /* objective(G_reduced) - objective(G_qp) */
} fd_certificate;

/* A result is ok only if its equilibrium residual |A G - W|inf is at most
 * FD_RESIDUAL_TOL x (1 + |W|max) (N, N m; W the wrench all loaded feet
 * supply): 2.5e-7 N for the paper's 250 N, five orders above the rounding
 * of a sound solve (1e-14 relative), far below any force that matters. */
#define FD_RESIDUAL_TOL 1e-9

/* A wrench the stance legs must supply is nothing when its largest
 * component is within this of max(|W|max, 1) (N, N m): fewer than 3 stance
 * legs are then allowed (their forces zero), as the reduced method's own
 * zero wrench is. */
#define FD_ZERO_WRENCH_REL 1e-9

typedef struct {
  double feet[HF_LEGS][3];       /* body frame, m: contact points / swing targets */
  hf_leg_mode mode[HF_LEGS];
  double load[6];                /* the paper's [Fx Fy Fz Mx My Mz] on the body */
  double latched[HF_LEGS][3];    /* unloading legs: force at lift-start, N */
  double delta;                  /* unloading factor, 1 at lift-start, 0 at lift-off */
  double lambda;                 /* loading factor, 0 at touchdown, 1 fully loaded (the
                                  * planner's ramp; docs/design.md section 3.2) */
  double normals[HF_LEGS][3];    /* body frame: the ground's normal at each foot (0,0,0: the
                                  * body's z axis). Friction, f_n >= 0 and fz_max are about it */
  double tau_margin[HF_LEGS][HF_JOINTS]; /* N m >= 0 (0: none): torque the drive adds to the
                                  * feed-forward on a loaded leg (Kd |qd|); the solver bounds
                                  * |tau| by tau_max - margin, so that what the drive applies
                                  * stays within tau_max with no clamp after the solve */
} fd_problem;

typedef struct {
  fd_status status;
  hf_method method;              /* the one used (reduced or qp; the one asked for
                                  * if the input failed before any solve) */
  fd_reason reason;              /* why status is not FD_OK; with FD_OK, a warning
                                  * about a swing leg, or FD_R_NONE */
  int reason_leg;                /* 1..6 or 0 */
  int reason_joint;              /* an index 0..2 (ROB_JointName: hip yaw, femur, knee) or
                                  * -1; every text names the joint, never the index */
  double reason_value;
  fd_constraint_ref bind[2];     /* FD_R_CONSTRAINTS: the conflicting rows */
  double forces[HF_LEGS][3];     /* on each foot, body frame, N (0 for swing legs) */
  double joints[HF_LEGS][HF_JOINTS];   /* IK angles, rad */
  double torques[HF_LEGS][HF_JOINTS];  /* -J^T f, N m (0 for swing legs) */
  kin_status kin[HF_LEGS];       /* IK status per leg (KIN_SINGULAR: q1 = 0 chosen) */
  double objective;              /* p^T G + 1/2 G^T Q G over the stance legs */
  double residual;               /* || A G - W ||_inf over all loaded legs */
  fd_certificate cert;           /* the answer's optimality certificate: an answer whose
                                  * certificate fails is FD_DEGENERATE, FD_R_CERTIFICATE */
  /* diagnostics of the reduced method */
  double k, mu_star, x, b1, b2;
  int qp_iterations;
  int warm_started;
  /* with FD_SetClock, ns in each stage of this solve (else 0):
   * FD_STAGE_KINEMATICS: IK and Jacobians of the six legs (KIN_InverseAll);
   * FD_STAGE_SOLVE: the solver proper on the problem assembled for it
   *   (RED_Solve, QP_Solve; both when the reduction fell back to the QP);
   * FD_STAGE_ASSEMBLY: all the rest (checks, wrench, objective blocks, the
   *   reduced or QP problem's assembly, residual, torques) */
  int64_t stage_ns[FD_STAGES];
} fd_result;

/* A result's verdict alone (what a fault keeps to describe it later). */
typedef struct {
  fd_status status;
  fd_reason reason;
  int reason_leg;
  int reason_joint;
  double reason_value;
  fd_constraint_ref bind[2];
} fd_verdict;

#endif
