/*
 * sim_metrics.c: the closed-loop metrics (see sim_metrics.h).
 */
#include "sim_replay/sim_metrics.h"

#include <math.h>
#include <string.h>

void SMT_Init(smt_metrics *m, double from)
{
  memset(m, 0, sizeof *m);
  m->from = from;
  m->slip_leg = m->force_leg = -1;
  m->margin_min = INFINITY;
}


static double wrap(double a)
{
  while (a > HF_PI) a -= 2 * HF_PI;
  while (a < -HF_PI) a += 2 * HF_PI;
  return a;
}

/* Roll, pitch and yaw error against the planned heading (ZYX angles of
 * Rz(-heading) R). */
static void attitude(const double q[4], double heading, double *roll, double *pitch, double *yaw)
{
  double R[3][3];
  SPL_QuatToMatrix(q, R);
  *pitch = asin(fmax(-1.0, fmin(1.0, -R[2][0])));
  *roll = atan2(R[2][1], R[2][2]);
  *yaw = wrap(atan2(R[1][0], R[0][0]) - heading);
}

/* Slip: a stance foot on the ground should not slide; the slip velocity
 * at its lowest point integrated over the stance, from when it first
 * carried load (SMT_LOADED: a foot still arriving from its swing is not
 * slipping). */
static void track_slip(smt_metrics *m, const spl_measured *s, const spl_desired *d,
                       const double contact[HF_LEGS][3], const double slip[HF_LEGS][3], double dt,
                       int judged)
{
  for (int j = 0; j < HF_LEGS; j++) {
    const int stance = d->gait.problem.mode[j] != HF_MODE_SWING && contact[j][2] > SMT_LOADED;
    if (!stance) {
      m->in_stance[j] = 0;
      continue;
    }
    if (!m->in_stance[j]) {
      m->in_stance[j] = 1;
      m->slid[j][0] = m->slid[j][1] = 0.0;
      continue;
    }
    m->slid[j][0] += slip[j][0] * dt;
    m->slid[j][1] += slip[j][1] * dt;
    const double d_slid = hypot(m->slid[j][0], m->slid[j][1]);
    if (judged && d_slid > m->slip_max) {
      m->slip_max = d_slid;
      m->slip_leg = j;
      m->slip_t = s->t;
    }
  }
}

static void track_forces(smt_metrics *m, const spl_measured *s, const spl_desired *d,
                         const double contact[HF_LEGS][3], const double (*commanded)[3])
{
  if (!commanded)
    return;
  double R[3][3];
  SPL_QuatToMatrix(s->quat, R);
  for (int j = 0; j < HF_LEGS; j++) {
    if (d->gait.problem.mode[j] != HF_MODE_STANCE)
      continue;
    double err = 0;
    for (int k = 0; k < 3; k++) {
      const double cw = R[k][0] * commanded[j][0] + R[k][1] * commanded[j][1] + R[k][2] * commanded[j][2];
      err += (contact[j][k] - cw) * (contact[j][k] - cw);
    }
    err = sqrt(err);
    m->force_sq += err * err;
    m->force_samples++;
    if (err > m->force_max) {
      m->force_max = err;
      m->force_leg = j;
      m->force_t = s->t;
    }
  }
}

void SMT_Sample(smt_metrics *m, const hf_robot *robot, const spl_measured *s, const spl_desired *d,
                const double contact[HF_LEGS][3], const double slip[HF_LEGS][3], double dt,
                const double (*commanded)[3], const double tau[HF_LEGS][HF_JOINTS])
{
  if (m->have_last)
    m->distance += hypot(s->pos[0] - m->last_xy[0], s->pos[1] - m->last_xy[1]);
  m->last_xy[0] = s->pos[0];
  m->last_xy[1] = s->pos[1];
  m->have_last = 1;
  if (!m->fallen && s->pos[2] < 0.5 * d->pos[2]) {
    m->fallen = 1;
    m->fall_t = s->t;
  }
  const int judged = s->t >= m->from;
  m->displaced_max = fmax(m->displaced_max, sqrt((s->pos[0] - d->pos[0]) * (s->pos[0] - d->pos[0]) +
                                                 (s->pos[1] - d->pos[1]) * (s->pos[1] - d->pos[1]) +
                                                 (s->pos[2] - d->pos[2]) * (s->pos[2] - d->pos[2])));
  track_slip(m, s, d, contact, slip, dt, judged);
  if (!judged)
    return;
  m->samples++;
  const double dh = fabs(s->pos[2] - d->pos[2]);
  m->height_max = fmax(m->height_max, dh);
  m->height_sq += dh * dh;
  double roll, pitch, yaw;
  attitude(s->quat, d->heading, &roll, &pitch, &yaw);
  m->tilt_max = fmax(m->tilt_max, fmax(fabs(roll), fabs(pitch)));
  m->yaw_max = fmax(m->yaw_max, fabs(yaw));
  m->path_max = fmax(m->path_max, hypot(s->pos[0] - d->pos[0], s->pos[1] - d->pos[1]));
  track_forces(m, s, d, contact, commanded);
  for (int j = 0; j < HF_LEGS; j++) {
    for (int i = 0; i < HF_JOINTS; i++) {
      m->tau_ratio_max = fmax(m->tau_ratio_max, fabs(tau[j][i]) / robot->leg[j].tau_max[i]);
      m->tau_peak = fmax(m->tau_peak, fabs(tau[j][i]));
      m->tau_sq += tau[j][i] * tau[j][i] * dt;
    }
    /* the friction margin of the distribution the daemon chose (its
     * commanded forces, body frame, about the body's z: level ground) */
    if (commanded && d->gait.problem.mode[j] == HF_MODE_STANCE && commanded[j][2] > SMT_LOADED) {
      const double *c = commanded[j];
      m->margin_min = fmin(m->margin_min, robot->mu * c[2] - hypot(c[0], c[1]));
    }
  }
  m->tau_time += dt;
}

void SMT_Print(const smt_metrics *m, FILE *out)
{
  const double n = m->samples > 0 ? (double)m->samples : 1.0;
  const double fn = m->force_samples > 0 ? (double)m->force_samples : 1.0;
  fprintf(out, "metric samples %ld periods (judged from t = %.2f s)\n", m->samples, m->from);
  fprintf(out, "metric height_error_max %.3f mm\n", m->height_max * 1e3);
  fprintf(out, "metric height_error_rms %.3f mm\n", sqrt(m->height_sq / n) * 1e3);
  fprintf(out, "metric tilt_max %.3f deg\n", m->tilt_max * 180.0 / HF_PI);
  fprintf(out, "metric yaw_error_max %.3f deg\n", m->yaw_max * 180.0 / HF_PI);
  fprintf(out, "metric path_error_max %.3f mm\n", m->path_max * 1e3);
  fprintf(out, "metric distance %.3f m\n", m->distance);
  fprintf(out, "metric fallen %d (at t = %.3f s)\n", m->fallen, m->fall_t);
  fprintf(out, "metric slip_max %.3f mm (leg %d at t = %.3f s)\n", m->slip_max * 1e3, m->slip_leg + 1,
          m->slip_t);
  fprintf(out, "metric force_error_rms %.3f N\n", sqrt(m->force_sq / fn));
  fprintf(out, "metric force_error_max %.3f N (leg %d at t = %.3f s)\n", m->force_max,
          m->force_leg + 1, m->force_t);
  fprintf(out, "metric tau_ratio_max %.3f\n", m->tau_ratio_max);
  fprintf(out, "metric force_samples %ld stance foot periods\n", m->force_samples);
  fprintf(out, "metric tau_peak %.3f N m\n", m->tau_peak);
  fprintf(out, "metric tau_integral %.3f N^2 m^2 s (sum of tau^2 dt, 18 joints)\n", m->tau_sq);
  fprintf(out, "metric tau_rms %.3f N m (over the 18 joints)\n",
          m->tau_time > 0 ? sqrt(m->tau_sq / (m->tau_time * 18.0)) : 0.0);
  fprintf(out, "metric friction_margin_min %.3f N\n", isfinite(m->margin_min) ? m->margin_min : 0.0);
  fprintf(out, "metric displaced_max %.3f mm (the whole run)\n", m->displaced_max * 1e3);
}
