/* robot.c: defaults, hip placement and validation of the robot model. */
#include "control/robot.h"

#include <string.h>

#include <math.h>
#include <stdio.h>

/* Paper leg order: 1 left-middle, 2 right-front, 3 right-rear,
 * 4 right-middle, 5 left-front, 6 left-rear: x in units of b/2, y of a. */
static const double hip_x_sign[HF_LEGS] = {0, 1, -1, 0, 1, -1};
static const double hip_y_sign[HF_LEGS] = {1, -1, -1, -1, 1, 1};

void ROB_PlaceHips(hf_robot *robot, double a, double b)
{
  for (int j = 0; j < HF_LEGS; j++) {
    hf_leg_model *leg = &robot->leg[j];
    leg->hip[0] = hip_x_sign[j] * b / 2.0;
    leg->hip[1] = hip_y_sign[j] * a;
    leg->hip[2] = 0.0;
    leg->yaw = atan2(leg->hip[1], leg->hip[0]);
  }
}

void ROB_SetPaperDefaults(hf_robot *robot)
{
  /* every byte, padding included: FD_Solve compares models with memcmp */
  memset(robot, 0, sizeof *robot);
  ROB_PlaceHips(robot, 0.25, 0.61);
  for (int j = 0; j < HF_LEGS; j++) {
    hf_leg_model *leg = &robot->leg[j];
    leg->q_min[0] = -HF_PI / 2; leg->q_max[0] = HF_PI / 2;
    leg->q_min[1] = -HF_PI / 2; leg->q_max[1] = HF_PI / 2;
    leg->q_min[2] = 0.0;       leg->q_max[2] = HF_PI;
    for (int i = 0; i < HF_JOINTS; i++)
      leg->tau_max[i] = 10.0;
  }
  robot->l1 = 0.05;
  robot->l2 = 0.20;
  robot->l3 = 0.30;
  robot->knee_up = 1;
  robot->mu = 0.5;
  robot->pyramid_facets = 4;
  robot->friction = HF_FRICTION_CONE;
  robot->fz_max = 0.0;
  robot->weights = HF_WEIGHTS_IDENTITY;
  for (int i = 0; i < HF_JOINTS; i++)
    robot->q_weight[i] = 1.0;
  robot->femur_mass = 0.0;
  robot->tibia_mass = 0.0;
  robot->joint_friction = 0.0;
  robot->gravity = 9.81;
  robot->method = HF_METHOD_AUTO;
}

#define FAIL(...) do { if (err_len > 0) snprintf(err, (size_t)err_len, __VA_ARGS__); return -1; } while (0)

int ROB_Validate(const hf_robot *r, char *err, int err_len)
{
  if (!(isfinite(r->l1) && r->l1 >= 0.0 && r->l1 <= 100.0))
    FAIL("leg.l1 must be in [0, 100] m (got %g)", r->l1);
  if (!(isfinite(r->l2) && r->l2 > 0.0 && r->l2 <= 100.0))
    FAIL("leg.l2 must be in (0, 100] m (got %g)", r->l2);
  if (!(isfinite(r->l3) && r->l3 > 0.0 && r->l3 <= 100.0))
    FAIL("leg.l3 must be in (0, 100] m (got %g)", r->l3);
  if (!(isfinite(r->mu) && r->mu > 0.0 && r->mu <= 10.0))
    FAIL("contact.mu must be in (0, 10] (got %g)", r->mu);
  if (r->pyramid_facets < HF_MIN_FACETS || r->pyramid_facets > HF_MAX_FACETS)
    FAIL("contact.pyramid_facets must be in [%d, %d] (got %d)", HF_MIN_FACETS, HF_MAX_FACETS,
         r->pyramid_facets);
  if (r->friction != HF_FRICTION_CONE && r->friction != HF_FRICTION_PYRAMID)
    FAIL("contact.friction: unknown value %d", (int)r->friction);
  if (!(isfinite(r->fz_max) && r->fz_max >= 0.0))
    FAIL("contact.fz_max must be finite and >= 0, 0 meaning none (got %g)", r->fz_max);
  for (int i = 0; i < HF_JOINTS; i++)
    if (!(isfinite(r->q_weight[i]) && r->q_weight[i] > 0.0))
      FAIL("objective.q[%d] must be finite and > 0 (got %g)", i, r->q_weight[i]);
  if (!(isfinite(r->femur_mass) && r->femur_mass >= 0.0 && isfinite(r->tibia_mass) &&
        r->tibia_mass >= 0.0))
    FAIL("objective leg masses must be finite and >= 0");
  if (!(isfinite(r->joint_friction) && r->joint_friction >= 0.0 && r->joint_friction <= 100.0))
    FAIL("leg.joint_friction must be in [0, 100] N m (got %g)", r->joint_friction);
  if (!(isfinite(r->gravity) && r->gravity >= 0.0))
    FAIL("gravity must be finite and >= 0 (got %g)", r->gravity);
  if (r->weights != HF_WEIGHTS_IDENTITY && r->weights != HF_WEIGHTS_TORQUE)
    FAIL("objective.weights: unknown value %d", (int)r->weights);
  if (r->method != HF_METHOD_AUTO && r->method != HF_METHOD_REDUCED && r->method != HF_METHOD_QP &&
      r->method != HF_METHOD_PINV)
    FAIL("solver.method: unknown value %d", (int)r->method);
  for (int j = 0; j < HF_LEGS; j++) {
    const hf_leg_model *leg = &r->leg[j];
    for (int k = 0; k < 3; k++)
      if (!(isfinite(leg->hip[k]) && fabs(leg->hip[k]) <= 100.0))
        FAIL("leg %d: hip[%d] must be finite and within 100 m of the centre (got %g)", j + 1, k,
             leg->hip[k]);
    if (!(isfinite(leg->yaw) && fabs(leg->yaw) <= HF_PI))
      FAIL("leg %d: yaw must be in [-pi, pi] rad (got %g)", j + 1, leg->yaw);
    for (int i = 0; i < HF_JOINTS; i++) {
      if (!(isfinite(leg->q_min[i]) && isfinite(leg->q_max[i]) && leg->q_min[i] < leg->q_max[i]))
        FAIL("leg %d %s: joint limits must be finite with min < max (got [%g, %g])", j + 1,
             ROB_JointName(i), leg->q_min[i], leg->q_max[i]);
      if (!(isfinite(leg->tau_max[i]) && leg->tau_max[i] > 0.0))
        FAIL("leg %d %s: tau_max must be finite and > 0 (got %g)", j + 1, ROB_JointName(i),
             leg->tau_max[i]);
    }
  }
  return 0;
}

const char *ROB_JointName(int joint)
{
  static const char *names[HF_JOINTS] = {"hip yaw", "femur", "knee"};
  return joint >= 0 && joint < HF_JOINTS ? names[joint] : "?";
}

const char *ROB_ModeName(hf_leg_mode mode)
{
  switch (mode) {
  case HF_MODE_SWING: return "swing";
  case HF_MODE_STANCE: return "stance";
  case HF_MODE_UNLOADING: return "unloading";
  case HF_MODE_LOADING: return "loading";
  }
  return "?";
}

const char *ROB_MethodName(hf_method method)
{
  switch (method) {
  case HF_METHOD_AUTO: return "auto";
  case HF_METHOD_REDUCED: return "reduced";
  case HF_METHOD_QP: return "qp";
  case HF_METHOD_PINV: return "pinv";
  }
  return "?";
}

const char *ROB_WeightsName(hf_weights weights)
{
  return weights == HF_WEIGHTS_TORQUE ? "torque" : "identity";
}

const char *ROB_FrictionName(hf_friction friction)
{
  return friction == HF_FRICTION_PYRAMID ? "pyramid" : "cone";
}
