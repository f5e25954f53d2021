/* kinematics.c: the leg model's FK, closed-form IK and Jacobian. */
#include "control/kinematics.h"

#include <math.h>
#include <stddef.h>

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

void KIN_LegWeightTorque(const hf_robot *robot, const double q[HF_JOINTS], double tau[HF_JOINTS])
{
  tau[0] = tau[1] = tau[2] = 0.0;   /* the yaw axis is vertical: the weight has no moment about it */
  if (!(robot->femur_mass > 0.0 || robot->tibia_mass > 0.0))
    return;
  const double c2 = cos(q[1]), c23 = cos(q[1] + q[2]), g = robot->gravity;
  /* z of the femur's centre: -l1 - l2/2 sin q2; of the tibia's: -l1 - l2 sin q2 - l3/2 sin(q2 + q3) */
  tau[2] = -g * robot->tibia_mass * 0.5 * robot->l3 * c23;
  tau[1] = -g * (robot->femur_mass * 0.5 * robot->l2 + robot->tibia_mass * robot->l2) * c2 + tau[2];
}

void KIN_JointFeedforward(const hf_robot *robot, const double q[HF_JOINTS],
                          const double qd[HF_JOINTS], double tau[HF_JOINTS])
{
  KIN_LegWeightTorque(robot, q, tau);
  if (!(robot->joint_friction > 0.0))
    return;
  for (int j = 0; j < HF_JOINTS; j++) {
    const double ramp = qd[j] / KIN_FRICTION_BAND;
    tau[j] += robot->joint_friction * (ramp > 1.0 ? 1.0 : ramp < -1.0 ? -1.0 : ramp);
  }
}

double KIN_FeedforwardBound(const hf_robot *robot, int joint)
{
  const double g = robot->gravity;
  const double tibia = g * robot->tibia_mass * 0.5 * robot->l3;   /* |cos| <= 1 */
  const double femur = g * (robot->femur_mass * 0.5 * robot->l2 + robot->tibia_mass * robot->l2) + tibia;
  const double weight = joint == 0 ? 0.0 : joint == 1 ? femur : tibia;
  return weight + robot->joint_friction;
}

int KIN_JointVelocity(const hf_robot *robot, int leg, const double q[HF_JOINTS], const double v[3],
                      double qd[HF_JOINTS])
{
  qd[0] = qd[1] = qd[2] = 0.0;
  for (int i = 0; i < 3; i++)
    if (!isfinite(q[i]) || !isfinite(v[i]))
      return -1;
  double jac[3][HF_JOINTS];
  KIN_Jacobian(robot, leg, q, jac);
  /* A = J J^T + l^2 I (symmetric positive definite), y = A^-1 v by its adjugate */
  double a[3][3];
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++) {
      a[r][c] = jac[r][0] * jac[c][0] + jac[r][1] * jac[c][1] + jac[r][2] * jac[c][2];
      if (r == c)
        a[r][c] += KIN_DAMPING * KIN_DAMPING;
    }
  const double c00 = a[1][1] * a[2][2] - a[1][2] * a[2][1], c01 = a[1][2] * a[2][0] - a[1][0] * a[2][2],
               c02 = a[1][0] * a[2][1] - a[1][1] * a[2][0];
  const double det = a[0][0] * c00 + a[0][1] * c01 + a[0][2] * c02;   /* >= l^6 > 0 */
  const double inv[3][3] = {
      {c00, a[0][2] * a[2][1] - a[0][1] * a[2][2], a[0][1] * a[1][2] - a[0][2] * a[1][1]},
      {c01, a[0][0] * a[2][2] - a[0][2] * a[2][0], a[0][2] * a[1][0] - a[0][0] * a[1][2]},
      {c02, a[0][1] * a[2][0] - a[0][0] * a[2][1], a[0][0] * a[1][1] - a[0][1] * a[1][0]},
  };
  double y[3];
  for (int r = 0; r < 3; r++)
    y[r] = (inv[r][0] * v[0] + inv[r][1] * v[1] + inv[r][2] * v[2]) / det;
  for (int i = 0; i < HF_JOINTS; i++)
    qd[i] = jac[0][i] * y[0] + jac[1][i] * y[1] + jac[2][i] * y[2];
  return 0;
}

/* Into (-pi, pi]. Callers pass a difference of two angles in [-pi, pi]
 * and a mount angle, so one or two corrections suffice (no fmod: this runs
 * six times a cycle). */
static double wrap_angle(double a)
{
  /* a is in [-2 pi, 2 pi] here (atan2 minus a validated mount angle);
   * remainder() keeps it bounded whatever a caller passes */
  if (!(fabs(a) <= 4.0 * HF_PI))
    a = remainder(a, 2.0 * HF_PI);
  if (a > HF_PI)
    a -= 2.0 * HF_PI;
  else if (a <= -HF_PI)
    a += 2.0 * HF_PI;
  return a;
}

/* atan2 of n (y, x) pairs, to within a few ulp of libm (|error| < 1e-15
 * rad, checked against libm in test_kinematics). glibc's atan2 was half the
 * time of the six-leg IK; this one is branch-free, so the pairs of all legs
 * overlap in the pipeline. Octant reduction to t = min/max in [0, 1]; then
 * atan(t) = atan(c) + atan((t - c)/(1 + t c)) with c = 0, tan(pi/8) or 1 so
 * that |u| <= tan(pi/16); there atan(u)/u is a degree-7 polynomial in
 * z = u^2 <= 0.0396 (interpolated at Chebyshev nodes in 40-digit arithmetic:
 * |error| < 3e-17 rad), evaluated by Estrin's scheme for a short chain. */
#define ATAN_C1 -0.333333333333303
#define ATAN_C2 0.19999999998387274
#define ATAN_C3 -0.14285713958739707
#define ATAN_C4 0.11111078496327897
#define ATAN_C5 -0.09089137172696543
#define ATAN_C6 0.07638668630871698
#define ATAN_C7 -0.0580909140881854
#define TAN_PI_16 0.19891236737965800691
#define TAN_3PI_16 0.66817863791929891999
#define TAN_PI_8 0.41421356237309504880
static void atan2_batch(const double *y, const double *x, double *out, int n)
{
  for (int i = 0; i < n; i++) {
    const double ax = fabs(x[i]), ay = fabs(y[i]);
    const int swap = ay > ax;
    double mx = swap ? ay : ax, mn = swap ? ax : ay;
    /* exact power-of-two scaling keeps mx + c mn finite and normal */
    const double scale = mx > 0x1p960 ? 0x1p-600 : mx < 0x1p-960 ? 0x1p600 : 1.0;
    mx *= scale;
    mn *= scale;
    /* t = mn / mx is never formed: u = (t - c)/(1 + t c) = (mn - c mx)/(mx + c mn),
     * one division, and the region test compares mn with t_k mx */
    const int r1 = mn > TAN_PI_16 * mx, r2 = mn > TAN_3PI_16 * mx;
    const double c = r2 ? 1.0 : r1 ? TAN_PI_8 : 0.0;
    const double off = r2 ? HF_PI / 4 : r1 ? HF_PI / 8 : 0.0;
    const double den = mx + c * mn;
    const double u = den > 0.0 ? (mn - c * mx) / den : 0.0;
    const double z = u * u, z2 = z * z, z4 = z2 * z2;
    const double a0 = 1.0 + ATAN_C1 * z, a1 = ATAN_C2 + ATAN_C3 * z, a2 = ATAN_C4 + ATAN_C5 * z,
                 a3 = ATAN_C6 + ATAN_C7 * z;
    const double poly = (a0 + a1 * z2) + (a2 + a3 * z2) * z4;
    double a = off + u * poly;
    a = swap ? HF_PI / 2 - a : a;
    a = signbit(x[i]) ? HF_PI - a : a;
    out[i] = signbit(y[i]) ? -a : a;
  }
}

/* The IK in two halves around the angles: `prepare` does the geometry, the
 * sines and cosines and the Jacobian; the three atan2 pairs of every leg
 * then go through atan2_batch at once; `finish` checks reach and limits. */
typedef struct {
  kin_status status;
  int yaw_defined;
} ik_leg;

static void inverse_prepare(const hf_robot *robot, int leg, const double foot[3],
                            double inv_2l2l3, ik_leg *st, double y[3], double x[3],
                            double jac[3][HF_JOINTS])
{
  const hf_leg_model *m = &robot->leg[leg];
  const double l2 = robot->l2, l3 = robot->l3;
  st->status = KIN_OK;
  st->yaw_defined = 0;
  /* neutral angles (0, 0, pi/2) if we fail early */
  y[0] = 0.0; x[0] = 1.0;
  y[1] = 0.0; x[1] = 1.0;
  y[2] = 1.0; x[2] = 0.0;
  if (!(isfinite(foot[0]) && isfinite(foot[1]) && isfinite(foot[2]))) {
    const double q[3] = {0.0, 0.0, HF_PI / 2};
    if (jac)
      KIN_Jacobian(robot, leg, q, jac);
    st->status = KIN_NOT_FINITE;
    return;
  }
  const double dx = foot[0] - m->hip[0], dy = foot[1] - m->hip[1];
  /* depth of the foot below the femur joint, positive downwards */
  const double h = m->hip[2] - robot->l1 - foot[2];
  /* far beyond reach: say so before squaring huge numbers */
  const double reach = l2 + l3;
  if (fabs(dx) > 2.0 * reach || fabs(dy) > 2.0 * reach || fabs(h) > 2.0 * reach) {
    const double q[3] = {0.0, 0.0, HF_PI / 2};
    if (jac)
      KIN_Jacobian(robot, leg, q, jac);
    st->status = KIN_OUT_OF_REACH;
    return;
  }
  const double rho = sqrt(dx * dx + dy * dy);

  double cpsi, spsi;
  if (rho < YAW_SINGULAR_EPS) {
    cpsi = cos(m->yaw); spsi = sin(m->yaw);   /* keep q1 = 0 */
    st->status = KIN_SINGULAR;
  } else {
    const double inv_rho = 1.0 / rho;
    cpsi = dx * inv_rho; spsi = dy * inv_rho;
    y[0] = dy; x[0] = dx;
    st->yaw_defined = 1;
  }

  /* Planar two-link problem: l2 c2 + l3 c23 = rho, l2 s2 + l3 s23 = h. */
  const double d2 = rho * rho + h * h;
  double c3 = (d2 - l2 * l2 - l3 * l3) * inv_2l2l3;
  if (c3 > 1.0 + REACH_EPS || c3 < -1.0 - REACH_EPS) {
    if (st->status == KIN_OK || st->status == KIN_SINGULAR)   /* on the yaw axis too: out of reach wins */
      st->status = KIN_OUT_OF_REACH;
    c3 = c3 > 1.0 ? 1.0 : -1.0;   /* nearest pose: stretched or folded */
  } else if (c3 > 1.0) {
    c3 = 1.0;
  } else if (c3 < -1.0) {
    c3 = -1.0;
  }
  double s3 = sqrt(1.0 - c3 * c3);
  if (!robot->knee_up)
    s3 = -s3;
  y[2] = s3; x[2] = c3;
  /* q2 = atan2(h, rho) - atan2(l3 s3, l2 + l3 c3), done as one rotation */
  const double ka = l2 + l3 * c3, kb = l3 * s3;
  const double c2n = rho * ka + h * kb, s2n = h * ka - rho * kb;
  y[1] = s2n; x[1] = c2n;

  if (jac) {
    /* |(c2n, s2n)| = |(rho, h)| |(ka, kb)| = D * D, with D^2 = d2 when the
     * foot is in reach (ka^2 + kb^2 = l2^2 + l3^2 + 2 l2 l3 c3): no sqrt */
    const double n2 = st->status == KIN_OK ? d2 : sqrt(c2n * c2n + s2n * s2n);
    const double inv_n2 = n2 > 0.0 ? 1.0 / n2 : 0.0;
    const double c2 = n2 > 0.0 ? c2n * inv_n2 : 1.0, s2 = s2n * inv_n2;
    jacobian_from_trig(robot, cpsi, spsi, c2, s2, c2 * c3 - s2 * s3, s2 * c3 + c2 * s3, jac);
  }
}

static kin_status inverse_finish(const hf_robot *robot, int leg, const ik_leg *st,
                                 const double ang[3], double q[HF_JOINTS], int *bad_joint)
{
  const hf_leg_model *m = &robot->leg[leg];
  if (bad_joint)
    *bad_joint = -1;
  if (st->status == KIN_NOT_FINITE) {
    q[0] = 0.0; q[1] = 0.0; q[2] = HF_PI / 2;
    return st->status;
  }
  q[0] = st->yaw_defined ? wrap_angle(ang[0] - m->yaw) : 0.0;
  q[1] = ang[1];
  q[2] = ang[2];
  if (st->status != KIN_OK && st->status != KIN_SINGULAR)
    return st->status;
  for (int i = 0; i < HF_JOINTS; i++) {
    if (q[i] < m->q_min[i] - LIMIT_EPS || q[i] > m->q_max[i] + LIMIT_EPS) {
      if (bad_joint)
        *bad_joint = i;
      return KIN_JOINT_LIMIT;
    }
  }
  return st->status;
}

kin_status KIN_Inverse(const hf_robot *robot, int leg, const double foot[3], double q[HF_JOINTS],
                       int *bad_joint)
{
  ik_leg st;
  double y[3], x[3], ang[3];
  inverse_prepare(robot, leg, foot, 1.0 / (2.0 * robot->l2 * robot->l3), &st, y, x, NULL);
  atan2_batch(y, x, ang, 3);
  return inverse_finish(robot, leg, &st, ang, q, bad_joint);
}

int KIN_InverseAll(const hf_robot *robot, const double feet[HF_LEGS][3],
                   double q[HF_LEGS][HF_JOINTS], double jac[HF_LEGS][3][HF_JOINTS],
                   kin_status status[HF_LEGS], int bad_joint[HF_LEGS])
{
  ik_leg st[HF_LEGS];
  double y[3 * HF_LEGS], x[3 * HF_LEGS], ang[3 * HF_LEGS];
  const double inv_2l2l3 = 1.0 / (2.0 * robot->l2 * robot->l3);   /* one division, not six */
  for (int j = 0; j < HF_LEGS; j++)
    inverse_prepare(robot, j, feet[j], inv_2l2l3, &st[j], &y[3 * j], &x[3 * j], jac[j]);
  atan2_batch(y, x, ang, 3 * HF_LEGS);
  int failed = 0;
  for (int j = 0; j < HF_LEGS; j++) {
    status[j] = inverse_finish(robot, j, &st[j], &ang[3 * j], q[j], &bad_joint[j]);
    failed += status[j] != KIN_OK;
  }
  return failed;
}

/* For tests: the batch atan2 on one pair. */
double KIN_Atan2(double y, double x)
{
  double out;
  atan2_batch(&y, &x, &out, 1);
  return out;
}

const char *KIN_StatusName(kin_status status)
{
  switch (status) {
  case KIN_OK: return "ok";
  case KIN_OUT_OF_REACH: return "out of reach";
  case KIN_JOINT_LIMIT: return "joint limit";
  case KIN_SINGULAR: return "foot on the yaw axis";
  case KIN_NOT_FINITE: return "not finite";
  case KIN_NOT_RUN: return "not computed";
  }
  return "?";
}
