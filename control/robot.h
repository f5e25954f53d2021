/*
 * robot.h: the hexapod's model (geometry, limits, contact and objective
 * parameters) as plain data, with the paper robot's values as defaults.
 *
 * Conventions (docs/design.md section 2): body frame at the centre of
 * gravity, x forward, y left, z up; SI units. Legs are numbered 1..6 in text
 * and 0..5 in arrays: 1 left-middle, 2 right-front, 3 right-rear,
 * 4 right-middle, 5 left-front, 6 left-rear. Joints per leg: 0 hip yaw,
 * 1 hip pitch (femur), 2 knee (tibia).
 *
 * Pure data and arithmetic: no I/O. config/robot_config.h fills it from YAML.
 */
#ifndef HEXFORCE_CONTROL_ROBOT_H
#define HEXFORCE_CONTROL_ROBOT_H

#define HF_LEGS 6
#define HF_JOINTS 3
#define HF_MIN_FACETS 3
#define HF_MAX_FACETS 16
#define HF_PI 3.14159265358979323846

typedef enum {
  HF_MODE_SWING = 0,     /* in the air: position target, no force */
  HF_MODE_STANCE = 1,    /* on the ground, force decided by the solver */
  HF_MODE_UNLOADING = 2, /* on the ground, force = latched x delta */
  HF_MODE_LOADING = 3    /* on the ground, taking its share: the blend (1 - lambda) x the
                          * distribution without it + lambda x the one with it in stance */
} hf_leg_mode;

typedef enum {
  HF_METHOD_AUTO = 0,    /* reduced where it applies and is feasible, else QP */
  HF_METHOD_REDUCED = 1, /* the paper's one-variable reduction (3 stance legs) */
  HF_METHOD_QP = 2,      /* exact QP over any 3..6 stance legs */
  HF_METHOD_PINV = 3     /* a baseline for comparisons, not for a robot: the least-norm
                          * forces of the equilibrium rows (their pseudo-inverse), no
                          * friction, each joint torque then clamped to its limit */
} hf_method;

typedef enum {
  HF_FRICTION_CONE = 0,    /* the QP's pyramid refined to the cone where the optimum touches
                            * it, infeasible only when the cone with mu cos(pi/32) is
                            * (docs/design.md section 3.3) */
  HF_FRICTION_PYRAMID = 1  /* the fixed inscribed pyramid of pyramid_facets facets (the
                            * paper's eq. 9 for 4): a baseline, it gives friction away */
} hf_friction;

typedef enum {
  HF_WEIGHTS_IDENTITY = 0, /* Q = I (the paper's simulation) */
  HF_WEIGHTS_TORQUE = 1    /* Q = blockdiag(J_j q_j J_j^T): weighted torque */
} hf_weights;

typedef struct {
  double hip[3];               /* yaw joint position in the body frame, m */
  double yaw;                  /* mount angle phi_j: q1 = 0 points along it, rad */
  double q_min[HF_JOINTS];     /* joint limits, rad */
  double q_max[HF_JOINTS];
  double tau_max[HF_JOINTS];   /* |tau| limit per joint, N m */
} hf_leg_model;

typedef struct {
  hf_leg_model leg[HF_LEGS];
  double l1, l2, l3;           /* femur offset below the hip, femur, tibia, m */
  int knee_up;                 /* 1: the q3 > 0 branch (default), 0: q3 < 0 */
  double mu;                   /* Coulomb friction coefficient */
  int pyramid_facets;          /* facets of the inscribed friction pyramid (QP): the
                                * fixed pyramid's, or the cone's first before refining */
  hf_friction friction;        /* how the QP meets the friction cone */
  double fz_max;               /* normal force limit per foot, N; 0 = none */
  hf_weights weights;
  double q_weight[HF_JOINTS];  /* diagonal of q_j for the torque objective */
  double femur_mass, tibia_mass; /* kg, for p (leg weight torque); 0 = p = 0 */
  double joint_friction;       /* N m, each joint's Coulomb friction: the daemon feeds it
                                * forward along the joint's velocity target; 0 = none */
  double gravity;              /* m/s^2 along -z of the body frame */
  hf_method method;
} hf_robot;

/* Fills *robot (every byte: models are compared with memcmp) with the
 * paper robot: a = 0.25, b = 0.61, l1..l3 =
 * 0.05/0.20/0.30 m, tau_max = 10 N m, mu = 0.5, the cone from 4 facets, Q = I,
 * p = 0. */
void ROB_SetPaperDefaults(hf_robot *robot);

/* Places the six hips from the body half-width a and length b (hips of the
 * front and rear legs at x = +-b/2, middle legs at x = 0, left at y = +a,
 * right at y = -a) and sets each mount angle to the hip's bearing. */
void ROB_PlaceHips(hf_robot *robot, double a, double b);

/* Checks every field for finiteness and range. Returns 0 when the model is
 * usable, else -1 with a message naming the field in err (if err_len > 0). */
int ROB_Validate(const hf_robot *robot, char *err, int err_len);

/* Human names, for messages: "hip yaw", "femur", "knee"; "swing", ... */
const char *ROB_JointName(int joint);
const char *ROB_ModeName(hf_leg_mode mode);
const char *ROB_MethodName(hf_method method);
const char *ROB_WeightsName(hf_weights weights);
const char *ROB_FrictionName(hf_friction friction);

#endif
