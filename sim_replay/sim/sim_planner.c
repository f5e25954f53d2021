/*
 * sim_planner.c: the gait and the body controller (see sim_planner.h).
 */
#include "sim_replay/sim/sim_planner.h"

#include <math.h>
#include <string.h>

#include "control/kinematics.h"

void SPL_Defaults(spl_plan *p, double mass, double gravity, double lift, double mu)
{
  p->mu = mu;
  p->friction_use = 0.35;
  p->slope = 0.0;
  p->slope_heading = 0.0;
  PC_SetPaperDefaults(&p->gait);
  p->warmup = 1.0;
  p->pause = 0.0;
  p->load_ramp = 0.0;
  p->stand_up = p->sit_down = p->sit_down_at = 0.0;
  p->rest_height = 0.0;
  p->load_share = SPL_SHARE;
  p->mass = mass;
  p->gravity = gravity;
  p->lift = lift;
  const double w = 2.0 * HF_PI * 2.0;     /* 2 Hz */
  p->kp = mass * w * w;
  p->kd = 2.0 * mass * w;
  const double inertia = 2.0;            /* kg m^2: a stiffer attitude loop than the body's inertia (~0.5) alone */
  p->kr = inertia * w * w;
  p->kw = 2.0 * inertia * w;
}

double SPL_Ground(const spl_plan *p, double x, double y)
{
  return tan(p->slope) * (x * cos(p->slope_heading) + y * sin(p->slope_heading));
}

static void SPL_Normal(const spl_plan *p, double n[3])
{
  n[0] = -sin(p->slope) * cos(p->slope_heading);
  n[1] = -sin(p->slope) * sin(p->slope_heading);
  n[2] = cos(p->slope);
}

int SPL_SetWalks(spl_plan *p, int walks, double cycles, double ease, double pause)
{
  pc_scenario *g = &p->gait;
  const double length = cycles * PC_Period(g);
  const double half = 0.5 * PC_Period(g);
  if (walks < 1 || walks > PC_MAX_WALKS || !(cycles >= 0.5) ||
      fabs(cycles * 2.0 - round(cycles * 2.0)) > 1e-9 || !(ease >= 0 && 2.0 * ease <= length) ||
      !(pause >= 0))
    return -1;
  /* the first walk starts where legs 4, 5, 6 begin to unload (legs 1, 2,
   * 3 landed): the double support before the paper's first tripod */
  double from = PC_LandTime(g, 0, 0.0);
  for (int w = 0; w < walks; w++) {
    g->walk[w].from = from;
    g->walk[w].to = from + round(length / half) * half;
    from = g->walk[w].to;
  }
  g->walks = walks;
  g->ease = ease;
  g->stand = 0;
  p->pause = pause;
  return 0;
}

double SPL_Length(const spl_plan *p)
{
  const pc_scenario *g = &p->gait;
  double t = p->warmup + p->stand_up;
  for (int w = 0; w < g->walks; w++)
    t += g->walk[w].to - g->walk[w].from + p->pause;
  if (p->sit_down > 0.0)
    return p->sit_down_at + p->sit_down + SPL_REST_AFTER;
  return g->walks ? t : 0.0;
}

/* The gait time at wall time t (from the start), whether the robot stands
 * then (before the gait; between walks), and for how long it has stood
 * since a walk ended (-1 before the first). */
static double gait_time(const spl_plan *p, double t, int *standing, double *stood)
{
  const pc_scenario *g = &p->gait;
  double u = t - p->warmup;
  *stood = -1.0;
  if (g->walks == 0) {
    *standing = u < 0 || g->stand;
    return u;
  }
  for (int w = 0; w < g->walks; w++) {
    const double length = g->walk[w].to - g->walk[w].from;
    if (u < 0) {
      *standing = 1;
      return g->walk[w].from;
    }
    if (u < length) {
      *standing = 0;
      return g->walk[w].from + u;
    }
    u -= length;
    *stood = u;
    u -= p->pause;
  }
  *standing = 1;
  return g->walk[g->walks - 1].to;
}

/* A walk ends as a tripod lands. The tripod that carried the body stays
 * in stance, and the one that landed takes its share over load_ramp s
 * (by default this many tp)
 * (loading, lambda 0 -> 1: the blend of the distribution without it and
 * the one with all six, docs/design.md section 3.2), and then all six
 * stand. Straight to six legs, the legs that just landed would take their
 * share in one tick (74.5 N at the bus, 14.5 N measured here in physics);
 * the earlier stop (half the load handed over by unloading to delta 1/2,
 * then six) still stepped 45 N. */
#define SETTLE_TP 2.0

/* The gait's state at wall time t: standing (the start pose) before it
 * starts; between walks, on six legs where the last walk left them. */
static void gait_at(const spl_plan *p, const hf_robot *robot, double t, pc_state *st, int *standing)
{
  pc_scenario sc = p->gait;
  double stood;
  const double u = gait_time(p, t, standing, &stood);
  if (sc.walks == 0) {
    if (*standing)
      sc.stand = 1;
    PC_State(&sc, robot, u < 0 ? 0 : u, st);
    return;
  }
  /* just after the walk's end (or before its start): a tripod has just
   * landed and the other has not begun to unload */
  PC_State(&sc, robot, *standing ? u + 1e-9 : u, st);
  if (!*standing)
    return;
  const double settle = p->load_ramp > 0 ? p->load_ramp : SETTLE_TP * sc.tp;
  const int loading = stood >= 0 && stood < settle;
  for (int j = 0; j < HF_LEGS; j++)   /* the carrying tripod (unloading at delta 1) stays; the landed one loads */
    st->problem.mode[j] = loading && st->problem.mode[j] == HF_MODE_STANCE ? HF_MODE_LOADING : HF_MODE_STANCE;
  st->problem.lambda = loading ? stood / settle : 0.0;
  st->problem.delta = st->delta = 1.0;
}

/* 0 -> 1 with zero velocity and acceleration at both ends */
static double smooth5(double x)
{
  x = x < 0.0 ? 0.0 : x > 1.0 ? 1.0 : x;
  return x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
}

/* A foot folded against the body resting at `body` (gait world): over
 * its hip, SPL_FOLD_REACH out along the leg's mount, SPL_FOLD_HEIGHT up. */
static void folded_foot(const hf_robot *robot, int j, const double body[3], double heading, double out[3])
{
  const hf_leg_model *l = &robot->leg[j];
  const double bx = l->hip[0] + SPL_FOLD_REACH * cos(l->yaw), by = l->hip[1] + SPL_FOLD_REACH * sin(l->yaw);
  out[0] = body[0] + cos(heading) * bx - sin(heading) * by;
  out[1] = body[1] + sin(heading) * bx + cos(heading) * by;
  out[2] = SPL_FOLD_HEIGHT;
}

/* How far each foot's centre rolls (world, horizontal) as the body goes
 * from the stand `ref`'s height down to its rest: the foot is a sphere
 * fixed to the tibia, and the tibia's pitch (q2 + q3, about the leg's
 * horizontal axis) changes by d phi: its centre moves r d phi along the
 * leg, without slipping. Standing up, the feet are put down this far out
 * of the stand's footholds, so that the lift rolls them onto them;
 * sitting down they arrive there, and lift off from there. */
static void rolling(const spl_plan *p, const hf_robot *robot, const pc_state *ref, double out[HF_LEGS][2])
{
  const double c = cos(ref->heading), sn = sin(ref->heading);
  double high[HF_LEGS][3], low[HF_LEGS][3];
  for (int j = 0; j < HF_LEGS; j++) {
    const double dx = ref->feet_world[j][0] - ref->body[0], dy = ref->feet_world[j][1] - ref->body[1];
    high[j][0] = low[j][0] = c * dx + sn * dy;
    high[j][1] = low[j][1] = -sn * dx + c * dy;
    high[j][2] = -ref->body[2];                    /* foot centres: both `lift` above the ground */
    low[j][2] = -(p->rest_height - p->lift);
  }
  double qh[HF_LEGS][HF_JOINTS], ql[HF_LEGS][HF_JOINTS], jac[HF_LEGS][3][HF_JOINTS];
  kin_status ks[HF_LEGS];
  int bad[HF_LEGS];
  KIN_InverseAll(robot, (const double(*)[3])high, qh, jac, ks, bad);
  KIN_InverseAll(robot, (const double(*)[3])low, ql, jac, ks, bad);
  for (int j = 0; j < HF_LEGS; j++) {
    const double roll = p->lift * ((ql[j][1] + ql[j][2]) - (qh[j][1] + qh[j][2]));
    const double *h = robot->leg[j].hip;
    const double ax = high[j][0] - h[0], ay = high[j][1] - h[1], n = hypot(ax, ay);
    const double ux = n > 0 ? ax / n : 1.0, uy = n > 0 ? ay / n : 0.0;   /* along the leg, body frame */
    out[j][0] = roll * (c * ux - sn * uy);
    out[j][1] = roll * (sn * ux + c * uy);
  }
}

/* Standing up (rise 0 -> 1) or, played backwards, sitting down, at `rise`,
 * about the stand `ref` (its body and feet): into *st; the share of the
 * load the feet carry into *scale. */
static void resting_phase(const spl_plan *p, const hf_robot *robot, const pc_state *ref, double rise,
                          pc_state *st, double *scale)
{
  *st = *ref;
  const double rest = p->rest_height - p->lift;   /* the body's height in the gait's world */
  const double reach = rise / SPL_REACH, load = (rise - SPL_REACH) / SPL_LOAD,
               lift = (rise - SPL_REACH - SPL_LOAD) / (1.0 - SPL_REACH - SPL_LOAD);
  /* resting, loading at the rest's height, then up to the stand's:
   * sitting down, the body comes to rest on its belly as the lowering
   * ends (the plan squared: slow near the ground, and no lower than the
   * rest, so that the belly is met at next to no speed, the feet still
   * carrying the body, and takes the weight as they give it up) */
  const double up = smooth5(lift);
  st->body[2] = rest + (ref->body[2] - rest) * up * up;
  /* sitting down, once at the rest's height the body is first asked
   * SPL_SETTLE into its belly with the feet still carrying it all (the
   * body controller leaves it a little high: the last of its way down
   * planned and slow, not a drop as its support goes), and only then do
   * the feet give up the load; standing up, the reverse */
  if (lift <= 0.0)
    st->body[2] = rest - SPL_SETTLE * (1.0 - smooth5((load - p->load_share) / (1.0 - p->load_share)));
  *scale = rise < SPL_REACH ? 0.0 : smooth5(load / p->load_share);
  double roll[HF_LEGS][2];
  for (int j = 0; j < HF_LEGS; j++) {
    if (rise >= SPL_REACH) {
      st->problem.mode[j] = HF_MODE_STANCE;
      continue;
    }
    /* in swing from folded to the stand's foothold (or back): along a
     * smooth path, an arc above the straight line */
    double fold[3];
    folded_foot(robot, j, st->body, ref->heading, fold);
    if (j == 0)
      rolling(p, robot, ref, roll);
    const double ground[3] = {ref->feet_world[j][0] + roll[j][0], ref->feet_world[j][1] + roll[j][1],
                              ref->feet_world[j][2] - SPL_TOUCH_DEPTH};
    /* the ground end SPL_TOUCH_DEPTH into the ground: where a foot
     * carrying next to nothing is, so that neither its touchdown nor its
     * lift-off moves its position loop's target from under it */
    const double a = smooth5(reach), arc = 0.03 * sin(HF_PI * reach);   /* off the ground briskly */
    for (int k = 0; k < 3; k++)
      st->feet_world[j][k] = fold[k] + (ground[k] - fold[k]) * a + (k == 2 ? arc : 0.0);
    st->problem.mode[j] = HF_MODE_SWING;
  }
  st->problem.delta = st->delta = 1.0;
  st->problem.lambda = 0.0;
}

/* The plan's state at wall time t: standing up, the gait (from the end
 * of the stand-up), sitting down, resting. */
static void plan_at(const spl_plan *p, const hf_robot *robot, double t, pc_state *st, int *standing,
                    double *scale)
{
  *scale = 1.0;
  if (p->stand_up > 0.0 && t < p->stand_up) {
    pc_state ref;
    gait_at(p, robot, 0.0, &ref, standing);
    resting_phase(p, robot, &ref, t / p->stand_up, st, scale);
    *standing = 1;
    return;
  }
  if (p->sit_down > 0.0 && t >= p->sit_down_at) {
    pc_state ref;
    gait_at(p, robot, p->sit_down_at - p->stand_up, &ref, standing);
    const double rise = 1.0 - (t - p->sit_down_at) / p->sit_down;
    resting_phase(p, robot, &ref, rise > 0.0 ? rise : 0.0, st, scale);   /* then resting, still */
    *standing = 1;
    return;
  }
  gait_at(p, robot, t - p->stand_up, st, standing);
}

void SPL_Desired(const spl_plan *p, const hf_robot *robot, double t, spl_desired *d)
{
  const double h = 1e-3, u = t - p->warmup - p->stand_up;
  pc_state a, b;
  int sa, sb;
  double scale_a, scale_b;
  plan_at(p, robot, t, &d->gait, &d->standing, &d->load_scale);
  plan_at(p, robot, t - h, &a, &sa, &scale_a);
  plan_at(p, robot, t + h, &b, &sb, &scale_b);
  /* the paper's crawl starts at its speed (a step); walks ease in */
  const int step_start = p->gait.walks == 0 && !p->gait.stand;
  /* the gait's world has its feet at z = 0: the simulator's foot centres
   * are `lift` above the ground */
  const double ground = SPL_Ground(p, d->gait.body[0], d->gait.body[1]);
  for (int k = 0; k < 3; k++) {
    const double lift = k == 2 ? p->lift : 0.0;
    d->pos[k] = d->gait.body[k] + lift + (k == 2 ? ground : 0.0);
    d->vel[k] = step_start && u - h < 0 && u >= 0 ? (b.body[k] - d->gait.body[k]) / h
                                                  : (b.body[k] - a.body[k]) / (2 * h);
    d->acc[k] = step_start && u - h < 0 ? 0.0 : (b.body[k] - 2 * d->gait.body[k] + a.body[k]) / (h * h);
    for (int j = 0; j < HF_LEGS; j++) {
      d->foot_vel[j][k] = (b.feet_world[j][k] - a.feet_world[j][k]) / (2 * h);
      if (k == 2)   /* over the ground's slope, as the targets are */
        d->foot_vel[j][k] += (SPL_Ground(p, b.feet_world[j][0], b.feet_world[j][1]) -
                              SPL_Ground(p, a.feet_world[j][0], a.feet_world[j][1])) / (2 * h);
      d->gait.feet_world[j][k] +=
          lift + (k == 2 ? SPL_Ground(p, d->gait.feet_world[j][0], d->gait.feet_world[j][1]) : 0.0);
    }
  }
  d->heading = d->gait.heading;
  d->yaw_rate = (b.heading - a.heading) / (2 * h);
}

void SPL_QuatToMatrix(const double q[4], double R[3][3])
{
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  R[0][0] = 1 - 2 * (y * y + z * z); R[0][1] = 2 * (x * y - w * z);     R[0][2] = 2 * (x * z + w * y);
  R[1][0] = 2 * (x * y + w * z);     R[1][1] = 1 - 2 * (x * x + z * z); R[1][2] = 2 * (y * z - w * x);
  R[2][0] = 2 * (x * z - w * y);     R[2][1] = 2 * (y * z + w * x);     R[2][2] = 1 - 2 * (x * x + y * y);
}

/* e_R: the rotation vector from R to Rz(heading), small-angle form
 * vee(Rd R^T - R Rd^T) / 2, world frame. */
static void attitude_error(const double R[3][3], double heading, double e[3])
{
  const double c = cos(heading), s = sin(heading);
  const double Rd[3][3] = {{c, -s, 0}, {s, c, 0}, {0, 0, 1}};
  double E[3][3];   /* Rd R^T */
  for (int i = 0; i < 3; i++)
    for (int k = 0; k < 3; k++)
      E[i][k] = Rd[i][0] * R[k][0] + Rd[i][1] * R[k][1] + Rd[i][2] * R[k][2];
  e[0] = 0.5 * (E[2][1] - E[1][2]);
  e[1] = 0.5 * (E[0][2] - E[2][0]);
  e[2] = 0.5 * (E[1][0] - E[0][1]);
}

/* Each foot's planned velocity relative to the body, body frame (what
 * body_state_t's foot_velocity is): d/dt R^T (f - x) = R^T (v_f - v_x) -
 * w_b x p_b, with the plan's body velocity and yaw rate (smoother than the
 * measured ones; the body follows the plan) and the measured pose; still
 * in the world once the target is at or below the ground (the foot set
 * down: driven on into the ground, it would press with the velocity loop's
 * force and step the forces when its stance begins). */
static void swing_velocities(const spl_plan *plan, const double R[3][3], const spl_measured *s,
                             const spl_desired *d, hexforce_body_state_t *msg)
{
  const double w_world[3] = {0.0, 0.0, d->yaw_rate};
  double w[3];
  for (int i = 0; i < 3; i++)
    w[i] = R[0][i] * w_world[0] + R[1][i] * w_world[1] + R[2][i] * w_world[2];
  for (int j = 0; j < HF_LEGS; j++) {
    /* a foot on the ground stands still in the world, and so does a target
     * pressed into it (still relative to the body, it would trail the
     * body's motion by Kd / Kp of its speed: 1.3 mm at a walk's 0.04 m/s,
     * and the stance Kd would drag the feet with the body) */
    const int swing = d->gait.problem.mode[j] == HF_MODE_SWING;
    const double *f = swing ? d->gait.feet_world[j] : s->feet[j];
    const int still = !swing || f[2] <= SPL_Ground(plan, f[0], f[1]) + plan->lift;
    double rel[3], p[3];
    for (int k = 0; k < 3; k++) {
      rel[k] = (still ? 0.0 : d->foot_vel[j][k]) - d->vel[k];
      p[k] = f[k] - s->pos[k];
    }
    double pb[3], vb[3];
    for (int i = 0; i < 3; i++) {
      pb[i] = R[0][i] * p[0] + R[1][i] * p[1] + R[2][i] * p[2];
      vb[i] = R[0][i] * rel[0] + R[1][i] * rel[1] + R[2][i] * rel[2];
    }
    msg->foot_velocity[j][0] = vb[0] - (w[1] * pb[2] - w[2] * pb[1]);
    msg->foot_velocity[j][1] = vb[1] - (w[2] * pb[0] - w[0] * pb[2]);
    msg->foot_velocity[j][2] = vb[2] - (w[0] * pb[1] - w[1] * pb[0]);
  }
}

void SPL_InitLiftoffs(spl_liftoffs *l)
{
  memset(l, 0, sizeof *l);
}

/* Each swing's target from its lift-off (spl_liftoffs). */
static void follow_liftoffs(spl_liftoffs *l, const spl_measured *s, spl_desired *d)
{
  for (int j = 0; j < HF_LEGS; j++) {
    if (d->gait.problem.mode[j] != HF_MODE_SWING) {
      l->swinging[j] = 0;
      continue;
    }
    if (!l->swinging[j]) {
      l->swinging[j] = 1;
      l->since[j] = s->t;
      for (int k = 0; k < 3; k++)
        l->offset[j][k] = s->feet[j][k] - d->gait.feet_world[j][k];
    }
    const double u = (s->t - l->since[j]) / SPL_LIFT_BLEND;
    if (!(u < 1.0))
      continue;
    const double w = 1.0 - u * u * (3.0 - 2.0 * u), dw = -6.0 * u * (1.0 - u) / SPL_LIFT_BLEND;
    for (int k = 0; k < 3; k++) {
      d->gait.feet_world[j][k] += w * l->offset[j][k];
      d->foot_vel[j][k] += dw * l->offset[j][k];
    }
  }
}

void SPL_BodyState(const spl_plan *p, const hf_robot *robot, const spl_measured *s, int64_t seq,
                   spl_liftoffs *lift, hexforce_body_state_t *msg, spl_desired *d)
{
  SPL_Desired(p, robot, s->t, d);
  if (lift)
    follow_liftoffs(lift, s, d);
  double R[3][3];
  SPL_QuatToMatrix(s->quat, R);
  double F[3], M[3], e[3];
  attitude_error(R, d->heading, e);
  const double w_des[3] = {0, 0, d->yaw_rate};
  for (int k = 0; k < 3; k++) {
    const double g = k == 2 ? -p->gravity : 0.0;
    /* the feet's share of it, while the belly carries the rest */
    F[k] = d->load_scale *
           (p->mass * (d->acc[k] - g) + p->kp * (d->pos[k] - s->pos[k]) + p->kd * (d->vel[k] - s->vel[k]));
    M[k] = d->load_scale * (p->kr * e[k] + p->kw * (w_des[k] - s->omega[k]));
  }
  /* a push can ask more than friction gives: the feet would slide, and the
   * daemon rightly finds no distribution; ask for what the ground can take */
  const double h = hypot(F[0], F[1]), limit = p->friction_use * p->mu * fmax(F[2], 0.0);
  if (h > limit && h > 0) {
    F[0] *= limit / h;
    F[1] *= limit / h;
  }
  memset(msg, 0, sizeof *msg);
  msg->utime = (int64_t)llround(s->t * 1e6);
  msg->seq = seq;
  memcpy(msg->position, s->pos, sizeof msg->position);
  memcpy(msg->orientation, s->quat, sizeof msg->orientation);
  for (int j = 0; j < HF_LEGS; j++) {
    const hf_leg_mode mode = d->gait.problem.mode[j];
    msg->mode[j] = (int8_t)mode;
    /* a foot on the ground is where it is; a swing foot where the gait wants it */
    for (int k = 0; k < 3; k++)
      msg->feet[j][k] = mode == HF_MODE_SWING ? d->gait.feet_world[j][k] : s->feet[j][k];
  }
  msg->delta = d->gait.problem.delta;
  msg->loading = d->gait.problem.lambda;
  swing_velocities(p, R, s, d, msg);
  double n[3];
  SPL_Normal(p, n);
  for (int j = 0; j < HF_LEGS; j++)
    memcpy(msg->normals[j], n, sizeof n);   /* friction about the ground's normal */
  /* the load on the body, in the body frame: -R^T [F; M] */
  for (int i = 0; i < 3; i++) {
    msg->load[i] = -(R[0][i] * F[0] + R[1][i] * F[1] + R[2][i] * F[2]);
    msg->load[3 + i] = -(R[0][i] * M[0] + R[1][i] * M[1] + R[2][i] * M[2]);
  }
}
