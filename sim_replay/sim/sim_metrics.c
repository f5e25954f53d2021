/*
 * sim_metrics.c: the closed-loop metrics (see sim_metrics.h).
 */
#include "sim_replay/sim/sim_metrics.h"

#include <math.h>
#include <string.h>

static int push_window(const smt_metrics *m, double t);

void SMT_Init(smt_metrics *m, double from)
{
  memset(m, 0, sizeof *m);
  m->from = from;
  m->slip_leg = m->force_leg = -1;
  m->margin_min = INFINITY;
  m->last_switch = -INFINITY;
}

/* The body's acceleration over the last SMT_ACCEL_PERIODS less the plan's,
 * at a switch of the gait or within a phase. */
static void track_accel(smt_metrics *m, const spl_measured *s, const spl_desired *d, double dt, int judged)
{
  int switched = 0;
  for (int j = 0; j < HF_LEGS; j++)
    switched |= m->have_mode && m->last_mode[j] != (int)d->gait.problem.mode[j];
  switched |= m->have_mode && m->last_standing != d->standing;
  for (int j = 0; j < HF_LEGS; j++)
    m->last_mode[j] = (int)d->gait.problem.mode[j];
  m->last_standing = d->standing;
  m->have_mode = 1;
  if (switched) {
    m->last_switch = s->t;
    m->last_switch_standing = d->standing;
    m->switches += judged;
    if (judged && m->nswitch < SMT_MAX_SWITCHES) {
      m->switch_at[m->nswitch] = s->t;
      m->switch_step[m->nswitch] = 0.0;
      m->switch_leg[m->nswitch++] = 0;
    }
  }
  double *slot = m->vel_ring[m->vel_count % SMT_ACCEL_PERIODS];
  double *plan = m->plan_ring[m->vel_count % SMT_ACCEL_PERIODS];
  const int full = m->vel_count >= SMT_ACCEL_PERIODS;
  double a = 0.0;
  for (int k = 0; k < 3; k++) {
    const double jolt = (s->vel[k] - slot[k]) - (d->vel[k] - plan[k]);
    if (full)
      a += jolt * jolt;
    slot[k] = s->vel[k];
    plan[k] = d->vel[k];
  }
  m->vel_count++;
  if (!full || !judged)
    return;
  a = sqrt(a) / (SMT_ACCEL_PERIODS * dt);
  if (s->t - m->last_switch < SMT_SWITCH_WINDOW) {
    if (a > m->accel_switch_max) {
      m->accel_switch_max = a;
      m->accel_switch_t = s->t;
    }
  } else if (a > m->accel_phase_max) {
    m->accel_phase_max = a;
    m->accel_phase_t = s->t;
  }
}

/* The largest one-period change of a foot's contact force, at a switch
 * (within SMT_SWITCH_WINDOW after it: the switch of record's own; and
 * apart, at the switches made standing: a walk's stop, its landing and
 * the end of the loading ramp) or within a phase. */
static void track_steps(smt_metrics *m, double t, const double contact[HF_LEGS][3], int judged)
{
  const int have = m->have_contact;
  for (int j = 0; j < HF_LEGS; j++) {
    const double d = sqrt(pow(contact[j][0] - m->last_contact[j][0], 2) +
                          pow(contact[j][1] - m->last_contact[j][1], 2) +
                          pow(contact[j][2] - m->last_contact[j][2], 2));
    memcpy(m->last_contact[j], contact[j], sizeof m->last_contact[j]);
    if (!have || !judged)
      continue;
    if (t - m->last_switch < SMT_SWITCH_WINDOW) {
      if (d > m->step_switch_max) {
        m->step_switch_max = d;
        m->step_switch_t = t;
        m->step_switch_leg = j + 1;
      }
      if (m->last_switch_standing && d > m->step_stop_max) {
        m->step_stop_max = d;
        m->step_stop_t = t;
        m->step_stop_leg = j + 1;
      }
      const int k = m->nswitch - 1;
      if (k >= 0 && m->switch_at[k] == m->last_switch && d > m->switch_step[k]) {
        m->switch_step[k] = d;
        m->switch_leg[k] = j + 1;
      }
    } else if (d > m->step_phase_max) {
      m->step_phase_max = d;
      m->step_phase_t = t;
      m->step_phase_leg = j + 1;
    }
  }
  m->have_contact = 1;
}

void SMT_Landing(smt_metrics *m, int j, double t, double error)
{
  if (t < m->from || push_window(m, t))
    return;
  if (error > m->landing_max) {
    m->landing_max = error;
    m->landing_t = t;
    m->landing_leg = j + 1;
  }
  if (m->nlanding < SMT_MAX_SWITCHES) {
    m->landing_at[m->nlanding] = t;
    m->landing_error[m->nlanding] = error;
    m->landing_of[m->nlanding++] = j + 1;
  }
}

void SMT_PrintSwitches(const smt_metrics *m, FILE *out)
{
  for (int k = 0; k < m->nlanding; k++)
    fprintf(out, "landing of leg %d at t = %.3f s: the foot %.2f mm from its target\n", m->landing_of[k],
            m->landing_at[k], m->landing_error[k] * 1e3);
  for (int k = 0; k < m->nswitch; k++)
    fprintf(out, "switch at t = %.3f s: largest one-period change of a foot's contact force %.2f N (leg %d)\n",
            m->switch_at[k], m->switch_step[k], m->switch_leg[k]);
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
    if (d->gait.problem.mode[j] != HF_MODE_STANCE && d->gait.problem.mode[j] != HF_MODE_LOADING)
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

int SMT_AddPush(smt_metrics *m, double at, double length)
{
  if (m->pushes == SMT_MAX_PUSHES)
    return -1;
  m->push_from[m->pushes] = at;
  m->push_to[m->pushes] = at + length;
  m->pushes++;
  return 0;
}

/* Which push's window t is in: pushed or recovering (1), holding after
 * its recovery (2), or neither (0). */
static int push_window(const smt_metrics *m, double t)
{
  for (int i = 0; i < m->pushes; i++) {
    if (t >= m->push_from[i] && t < m->push_to[i] + SMT_RECOVERY)
      return 1;
    if (t >= m->push_to[i] + SMT_RECOVERY && t < m->push_to[i] + SMT_RECOVERY + SMT_RECOVERY_HOLD)
      return 2;
  }
  return 0;
}

static void track_push(smt_metrics *m, const spl_measured *s, const spl_desired *d, int window,
                       double tilt)
{
  double e = 0;
  for (int k = 0; k < 3; k++)
    e += (s->pos[k] - d->pos[k]) * (s->pos[k] - d->pos[k]);
  e = sqrt(e);
  m->push_displaced = fmax(m->push_displaced, e);
  if (window != 2)
    return;
  if (e > m->push_error) {
    m->push_error = e;
    m->push_error_t = s->t;
  }
  if (tilt > m->push_tilt) {
    m->push_tilt = tilt;
    m->push_tilt_t = s->t;
  }
}

void SMT_Sample(smt_metrics *m, const hf_robot *robot, const spl_measured *s, const spl_desired *d,
                const double contact[HF_LEGS][3], const double slip[HF_LEGS][3], double dt,
                const double (*commanded)[3], const double tau[HF_LEGS][HF_JOINTS])
{
  if (m->have_last) {
    m->distance += hypot(s->pos[0] - m->last_xy[0], s->pos[1] - m->last_xy[1]);
    m->planned += hypot(d->pos[0] - m->last_plan_xy[0], d->pos[1] - m->last_plan_xy[1]);
  }
  m->last_xy[0] = s->pos[0];
  m->last_xy[1] = s->pos[1];
  m->last_plan_xy[0] = d->pos[0];
  m->last_plan_xy[1] = d->pos[1];
  m->have_last = 1;
  if (!m->fallen && s->pos[2] < 0.5 * d->pos[2]) {
    m->fallen = 1;
    m->fall_t = s->t;
  }
  const int window = push_window(m, s->t);
  const int judged = s->t >= m->from && window == 0;
  m->displaced_max = fmax(m->displaced_max, sqrt((s->pos[0] - d->pos[0]) * (s->pos[0] - d->pos[0]) +
                                                 (s->pos[1] - d->pos[1]) * (s->pos[1] - d->pos[1]) +
                                                 (s->pos[2] - d->pos[2]) * (s->pos[2] - d->pos[2])));
  track_slip(m, s, d, contact, slip, dt, s->t >= m->from);
  track_accel(m, s, d, dt, judged);
  track_steps(m, s->t, contact, judged);
  double roll, pitch, yaw;
  attitude(s->quat, d->heading, &roll, &pitch, &yaw);
  if (window)
    track_push(m, s, d, window, fmax(fabs(roll), fabs(pitch)));
  if (!judged)
    return;
  m->samples++;
  const double dh = fabs(s->pos[2] - d->pos[2]);
  m->height_max = fmax(m->height_max, dh);
  m->height_sq += dh * dh;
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
    if (commanded && (d->gait.problem.mode[j] == HF_MODE_STANCE || d->gait.problem.mode[j] == HF_MODE_LOADING) &&
        commanded[j][2] > SMT_LOADED) {
      const double *c = commanded[j];
      m->margin_min = fmin(m->margin_min, robot->mu * c[2] - hypot(c[0], c[1]));
    }
  }
  m->tau_time += dt;
}

#define RAD_DEG (180.0 / HF_PI)

int SMT_Values(const smt_metrics *m, smt_value *v)
{
  const double n = m->samples > 0 ? (double)m->samples : 1.0;
  const double fn = m->force_samples > 0 ? (double)m->force_samples : 1.0;
  const smt_value all[] = {
      {"samples", (double)m->samples, "periods", 0, -1},
      {"judged_from", m->from, "s", 0, -1},
      {"height_error_max", m->height_max * 1e3, "mm", 0, -1},
      {"height_error_rms", sqrt(m->height_sq / n) * 1e3, "mm", 0, -1},
      {"tilt_max", m->tilt_max * RAD_DEG, "deg", 0, -1},
      {"yaw_error_max", m->yaw_max * RAD_DEG, "deg", 0, -1},
      {"path_error_max", m->path_max * 1e3, "mm", 0, -1},
      {"distance", m->distance, "m", 0, -1},
      {"distance_planned", m->planned, "m", 0, -1},
      {"distance_ratio", m->planned > 0 ? m->distance / m->planned : 1.0, "", 0, -1},
      {"fallen", (double)m->fallen, "", 0, m->fallen ? m->fall_t : -1},
      {"slip_max", m->slip_max * 1e3, "mm", m->slip_leg + 1, m->slip_t},
      {"force_error_rms", sqrt(m->force_sq / fn), "N", 0, -1},
      {"force_error_max", m->force_max, "N", m->force_leg + 1, m->force_t},
      {"force_samples", (double)m->force_samples, "stance-foot-periods", 0, -1},
      {"force_feet_per_period", (double)m->force_samples / n, "", 0, -1},
      {"tau_ratio_max", m->tau_ratio_max, "", 0, -1},
      {"tau_peak", m->tau_peak, "N_m", 0, -1},
      {"tau_integral", m->tau_sq, "N^2_m^2_s", 0, -1},
      {"tau_rms", m->tau_time > 0 ? sqrt(m->tau_sq / (m->tau_time * 18.0)) : 0.0, "N_m", 0, -1},
      {"friction_margin_min", isfinite(m->margin_min) ? m->margin_min : 0.0, "N", 0, -1},
      {"switches", (double)m->switches, "", 0, -1},
      {"accel_switch_max", m->accel_switch_max, "m/s^2", 0, m->accel_switch_t},
      {"accel_phase_max", m->accel_phase_max, "m/s^2", 0, m->accel_phase_t},
      {"accel_switch_ratio", m->accel_phase_max > 0 ? m->accel_switch_max / m->accel_phase_max : 0.0,
       "", 0, m->accel_switch_t},
      {"contact_step_switch_max", m->step_switch_max, "N", m->step_switch_leg, m->step_switch_t},
      {"contact_step_phase_max", m->step_phase_max, "N", m->step_phase_leg, m->step_phase_t},
      {"contact_step_stop_max", m->step_stop_max, "N", m->step_stop_leg, m->step_stop_t},
      {"landing_error_max", m->landing_max * 1e3, "mm", m->landing_leg, m->landing_t},
      {"displaced_max", m->displaced_max * 1e3, "mm", 0, -1},
      {"push_displaced_max", m->push_displaced * 1e3, "mm", 0, -1},
      {"push_recovered_error_max", m->push_error * 1e3, "mm", 0, m->pushes ? m->push_error_t : -1},
      {"push_recovered_tilt_max", m->push_tilt * RAD_DEG, "deg", 0, m->pushes ? m->push_tilt_t : -1},
  };
  const int count = (int)(sizeof all / sizeof all[0]);
  _Static_assert(sizeof all / sizeof all[0] <= SMT_MAX_VALUES, "SMT_MAX_VALUES");
  memcpy(v, all, sizeof all);
  return count;
}

const smt_value *SMT_Find(const smt_value *values, int n, const char *name)
{
  for (int i = 0; i < n; i++)
    if (!strcmp(values[i].name, name))
      return &values[i];
  return NULL;
}

void SMT_PrintValues(const smt_value *v, int n, FILE *out)
{
  for (int i = 0; i < n; i++) {
    fprintf(out, "metric %s %.3f%s%s", v[i].name, v[i].value, *v[i].unit ? " " : "", v[i].unit);
    if (v[i].leg > 0)
      fprintf(out, " (leg %d at t = %.3f s)", v[i].leg, v[i].t);
    else if (v[i].t >= 0)
      fprintf(out, " (at t = %.3f s)", v[i].t);
    fputc('\n', out);
  }
}
