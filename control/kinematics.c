/* kinematics.c: the leg model's FK, closed-form IK and Jacobian. */
#include "control/kinematics.h"

#include <math.h>

/* Relative slack on the reach test, so that a foot placed exactly at full
 * extension by FK (rounding included) is still reachable. */
#define REACH_EPS 1e-12
/* Horizontal distance below which the yaw angle is undefined. */
#define YAW_SINGULAR_EPS 1e-9
/* Joint limits are checked with this slack (rad) for rounding. */
#define LIMIT_EPS 1e-12

void KIN_Forward(const hf_robot *robot, int leg, const double q[HF_JOINTS], double foot[3])
{
  const hf_leg_model *m = &robot->leg[leg];
  const double psi = m->yaw + q[0];
  const double r = robot->l2 * cos(q[1]) + robot->l3 * cos(q[1] + q[2]);
  foot[0] = m->hip[0] + r * cos(psi);
  foot[1] = m->hip[1] + r * sin(psi);
  foot[2] = m->hip[2] - robot->l1 - robot->l2 * sin(q[1]) - robot->l3 * sin(q[1] + q[2]);
}

/* The Jacobian from sines and cosines already at hand (shared by
 * KIN_Jacobian and the IK path, which gets them without extra trig calls). */
static void jacobian_from_trig(const hf_robot *robot, double cpsi, double spsi, double c2,
                               double s2, double c23, double s23, double jac[3][HF_JOINTS])
{
  const double l2 = robot->l2, l3 = robot->l3;
  const double r = l2 * c2 + l3 * c23;
  const double dr2 = -l2 * s2 - l3 * s23, dz2 = -l2 * c2 - l3 * c23;
  const double dr3 = -l3 * s23, dz3 = -l3 * c23;
  jac[0][0] = -r * spsi; jac[0][1] = dr2 * cpsi; jac[0][2] = dr3 * cpsi;
  jac[1][0] = r * cpsi;  jac[1][1] = dr2 * spsi; jac[1][2] = dr3 * spsi;
  jac[2][0] = 0.0;       jac[2][1] = dz2;        jac[2][2] = dz3;
}

void KIN_Jacobian(const hf_robot *robot, int leg, const double q[HF_JOINTS],
                  double jac[3][HF_JOINTS])
{
  const double psi = robot->leg[leg].yaw + q[0];
  jacobian_from_trig(robot, cos(psi), sin(psi), cos(q[1]), sin(q[1]), cos(q[1] + q[2]),
                     sin(q[1] + q[2]), jac);
}

/* Into (-pi, pi]. Callers pass a difference of two angles in [-pi, pi]
 * and a mount angle, so one or two corrections suffice (no fmod: this runs
 * six times a cycle). */
static double wrap_angle(double a)
{
  while (a > HF_PI)
    a -= 2.0 * HF_PI;
  while (a <= -HF_PI)
    a += 2.0 * HF_PI;
  return a;
}

/* The IK with its intermediate trig values, so InverseAll can build the
 * Jacobian without calling sin/cos again. */
static kin_status inverse(const hf_robot *robot, int leg, const double foot[3],
                          double q[HF_JOINTS], int *bad_joint, double jac[3][HF_JOINTS])
{
  const hf_leg_model *m = &robot->leg[leg];
  const double l2 = robot->l2, l3 = robot->l3;
  if (bad_joint)
    *bad_joint = -1;
  q[0] = 0.0; q[1] = 0.0; q[2] = HF_PI / 2;   /* neutral, if we fail early */
  if (!(isfinite(foot[0]) && isfinite(foot[1]) && isfinite(foot[2]))) {
    if (jac)
      KIN_Jacobian(robot, leg, q, jac);
    return KIN_NOT_FINITE;
  }
  const double dx = foot[0] - m->hip[0], dy = foot[1] - m->hip[1];
  /* depth of the foot below the femur joint, positive downwards */
  const double h = m->hip[2] - robot->l1 - foot[2];
  const double rho = sqrt(dx * dx + dy * dy);
  kin_status status = KIN_OK;

  double cpsi, spsi;
  if (rho < YAW_SINGULAR_EPS) {
    cpsi = cos(m->yaw); spsi = sin(m->yaw);   /* keep q1 = 0 */
    status = KIN_SINGULAR;
  } else {
    cpsi = dx / rho; spsi = dy / rho;
    q[0] = wrap_angle(atan2(dy, dx) - m->yaw);
  }

  /* Planar two-link problem: l2 c2 + l3 c23 = rho, l2 s2 + l3 s23 = h. */
  const double d2 = rho * rho + h * h;
  double c3 = (d2 - l2 * l2 - l3 * l3) / (2.0 * l2 * l3);
  if (c3 > 1.0 + REACH_EPS || c3 < -1.0 - REACH_EPS) {
    if (status == KIN_OK)
      status = KIN_OUT_OF_REACH;
    c3 = c3 > 1.0 ? 1.0 : -1.0;   /* nearest pose: stretched or folded */
  } else if (c3 > 1.0) {
    c3 = 1.0;
  } else if (c3 < -1.0) {
    c3 = -1.0;
  }
  double s3 = sqrt(1.0 - c3 * c3);
  if (!robot->knee_up)
    s3 = -s3;
  q[2] = atan2(s3, c3);
  /* q2 = atan2(h, rho) - atan2(l3 s3, l2 + l3 c3), done as one rotation */
  const double ka = l2 + l3 * c3, kb = l3 * s3;
  const double c2n = rho * ka + h * kb, s2n = h * ka - rho * kb;
  q[1] = atan2(s2n, c2n);

  if (jac) {
    /* |(c2n, s2n)| = |(rho, h)| |(ka, kb)| = D * D, with D^2 = d2 when the
     * foot is in reach (ka^2 + kb^2 = l2^2 + l3^2 + 2 l2 l3 c3): no sqrt */
    const double n2 = status == KIN_OK ? d2 : sqrt(c2n * c2n + s2n * s2n);
    const double c2 = n2 > 0.0 ? c2n / n2 : 1.0, s2 = n2 > 0.0 ? s2n / n2 : 0.0;
    jacobian_from_trig(robot, cpsi, spsi, c2, s2, c2 * c3 - s2 * s3, s2 * c3 + c2 * s3, jac);
  }
  if (status != KIN_OK)
    return status;

  for (int i = 0; i < HF_JOINTS; i++) {
    if (q[i] < m->q_min[i] - LIMIT_EPS || q[i] > m->q_max[i] + LIMIT_EPS) {
      if (bad_joint)
        *bad_joint = i;
      return KIN_JOINT_LIMIT;
    }
  }
  return KIN_OK;
}

kin_status KIN_Inverse(const hf_robot *robot, int leg, const double foot[3], double q[HF_JOINTS],
                       int *bad_joint)
{
  return inverse(robot, leg, foot, q, bad_joint, 0);
}

int KIN_InverseAll(const hf_robot *robot, const double feet[HF_LEGS][3],
                   double q[HF_LEGS][HF_JOINTS], double jac[HF_LEGS][3][HF_JOINTS],
                   kin_status status[HF_LEGS], int bad_joint[HF_LEGS])
{
  int failed = 0;
  for (int j = 0; j < HF_LEGS; j++) {
    status[j] = inverse(robot, j, feet[j], q[j], &bad_joint[j], jac[j]);
    failed += status[j] != KIN_OK;
  }
  return failed;
}

const char *KIN_StatusName(kin_status status)
{
  switch (status) {
  case KIN_OK: return "ok";
  case KIN_OUT_OF_REACH: return "out of reach";
  case KIN_JOINT_LIMIT: return "joint limit";
  case KIN_SINGULAR: return "foot on the yaw axis";
  case KIN_NOT_FINITE: return "not finite";
  }
  return "?";
}
