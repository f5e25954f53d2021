/* paper_crawl.c: the paper's crawl scenario (see paper_crawl.h). */
#include "sim_replay/world/paper_crawl.h"

#include "control/gait_latch.h"

#include <math.h>
#include <string.h>

/* Phase lengths in units of tp, in cycle order. */
#define TRIPOD_TP 9.0
#define DOUBLE_TP 2.0
#define CYCLE_TP (2.0 * (TRIPOD_TP + DOUBLE_TP))
/* smooth_swing: the arc takes this part of the swing, the foot then sets down */
#define SMOOTH_SWING_ARC 0.9

void PC_SetPaperDefaults(pc_scenario *sc)
{
  sc->radius = 3.5;
  sc->speed = 0.04;
  sc->amplitude = 0.02;
  sc->tp = 0.2;
  sc->reach = 0.10;
  sc->step_height = 0.04;
  const double load[6] = {-5.0, 10.0, -250.0, 3.0, 1.0, 2.0};
  memcpy(sc->load, load, sizeof load);
  sc->smooth_delta = 0;
  sc->smooth_swing = 0;
  sc->touchdown_depth = 0.0;
  sc->touchdown_rest = 0.0;
  sc->stand = 0;
  sc->dynamic_load = 0;
  sc->walks = 0;
  sc->ease = 0.0;
  sc->mass = 250.0 / 9.81;   /* the paper's 250 N of weight */
  sc->max_force_rate = 0.0;
}

double PC_Period(const pc_scenario *sc)
{
  return CYCLE_TP * sc->tp;
}

double PC_MaxForceRate(const pc_scenario *sc)
{
  if (sc->max_force_rate > 0)
    return sc->max_force_rate;
  const double weight = sc->dynamic_load ? sc->mass * 9.81
                                         : sqrt(sc->load[0] * sc->load[0] + sc->load[1] * sc->load[1] +
                                                sc->load[2] * sc->load[2]);
  return 2.0 * (weight / 3.0) / (DOUBLE_TP * sc->tp);
}

const char *PC_PhaseName(pc_phase phase)
{
  switch (phase) {
  case PC_TRIPOD_A: return "tripod 1-2-3";
  case PC_DOUBLE_AB: return "double (1-2-3 out)";
  case PC_TRIPOD_B: return "tripod 4-5-6";
  case PC_DOUBLE_BA: return "double (4-5-6 out)";
  }
  return "?";
}

/* Smoothstep, and its integral from 0 (x in [0, 1]). */
static double ease_in(double x) { return x * x * (3.0 - 2.0 * x); }
static double ease_in_area(double x) { return x * x * x - 0.5 * x * x * x * x; }

double PC_Pace(const pc_scenario *sc, double t)
{
  if (sc->walks == 0)
    return 1.0;
  double r = 0.0;
  for (int w = 0; w < sc->walks; w++) {
    const double a = sc->walk[w].from, b = sc->walk[w].to, e = sc->ease;
    if (t <= a || t >= b)
      continue;
    r += t < a + e ? ease_in((t - a) / e) : t > b - e ? ease_in((b - t) / e) : 1.0;
  }
  return r;
}

/* The time the body has moved at full speed by gait time t: the integral
 * of PC_Pace (t itself without walks). */
static double paced_time(const pc_scenario *sc, double t)
{
  if (sc->walks == 0)
    return t;
  double s = 0.0;
  for (int w = 0; w < sc->walks; w++) {
    const double a = sc->walk[w].from, b = sc->walk[w].to, e = sc->ease;
    if (t <= a)
      continue;
    if (t < a + e)
      s += e * ease_in_area((t - a) / e);
    else if (t < b - e)
      s += 0.5 * e + (t - a - e);
    else if (t < b)
      s += 0.5 * e + (b - a - 2.0 * e) + e * (0.5 - ease_in_area((b - t) / e));
    else
      s += (b - a) - e;
  }
  return s;
}

static void body_pose(const pc_scenario *sc, double t, double pos[3], double *heading)
{
  const double th = sc->speed * paced_time(sc, t) / sc->radius;
  pos[0] = sc->radius * sin(th);
  pos[1] = sc->radius * (1.0 - cos(th));
  *heading = th;
  pos[2] = 0.0;   /* height is applied to the feet (flat ground at z = 0) */
}

/* World position of the nominal foot of leg j if the body were at time t. */
static void nominal_foot_world(const pc_scenario *sc, const hf_robot *rb, int j, double t,
                               double w[2])
{
  double pos[3], hd;
  body_pose(sc, t, pos, &hd);
  const hf_leg_model *m = &rb->leg[j];
  const double bx = m->hip[0] + sc->reach * cos(m->yaw);
  const double by = m->hip[1] + sc->reach * sin(m->yaw);
  w[0] = pos[0] + cos(hd) * bx - sin(hd) * by;
  w[1] = pos[1] + sin(hd) * bx + cos(hd) * by;
}

/* Leg group 0 = {1,2,3}, 1 = {4,5,6}. Group 0 lands at cycle start - 2 tp
 * (beginning of DOUBLE_BA of the previous cycle) and lifts at 11 tp; group
 * 1 lands at 9 tp and lifts at 22 tp. Stance lasts 13 tp, swing 9 tp. */
double PC_LandTime(const pc_scenario *sc, int group, double cycle_start)
{
  return cycle_start + (group == 0 ? -DOUBLE_TP : TRIPOD_TP) * sc->tp;
}

/* How far below the ground a smooth swing's target is at s (paper_crawl.h:
 * smooth_swing): down to touchdown_depth and back to touchdown_rest over
 * the stretch after the arc, smoothstep both ways. */
static double touchdown(const pc_scenario *sc, double s)
{
  if (!(s > SMOOTH_SWING_ARC))
    return 0.0;
  const double x = (s - SMOOTH_SWING_ARC) / (1.0 - SMOOTH_SWING_ARC);
  return x < 0.5 ? sc->touchdown_depth * ease_in(2.0 * x)
                 : sc->touchdown_rest + (sc->touchdown_depth - sc->touchdown_rest) * (1.0 - ease_in(2.0 * x - 1.0));
}

static void foothold(const pc_scenario *sc, const hf_robot *rb, int j, double t_land,
                     double w[2])
{
  const double stance = (TRIPOD_TP + 2.0 * DOUBLE_TP) * sc->tp;
  nominal_foot_world(sc, rb, j, t_land + 0.5 * stance, w);
}

static void stand_state(const pc_scenario *sc, const hf_robot *rb, pc_state *st)
{
  double pos[3], hd;
  body_pose(sc, 0.0, pos, &hd);
  const double h = rb->l1 + rb->l3;
  st->phase = PC_TRIPOD_A;
  st->delta = 1.0;
  memcpy(st->body, pos, sizeof pos);
  st->body[2] = h;
  st->heading = hd;
  fd_problem *pb = &st->problem;
  memset(pb, 0, sizeof *pb);
  memcpy(pb->load, sc->load, sizeof pb->load);
  pb->delta = 1.0;
  for (int j = 0; j < HF_LEGS; j++) {
    double w[2];
    nominal_foot_world(sc, rb, j, 0.0, w);
    const double dx = w[0] - pos[0], dy = w[1] - pos[1];
    pb->feet[j][0] = cos(hd) * dx + sin(hd) * dy;
    pb->feet[j][1] = -sin(hd) * dx + cos(hd) * dy;
    pb->feet[j][2] = -h;
    pb->mode[j] = HF_MODE_STANCE;
    st->feet_world[j][0] = w[0];
    st->feet_world[j][1] = w[1];
    st->feet_world[j][2] = 0.0;
  }
}

void PC_State(const pc_scenario *sc, const hf_robot *rb, double t, pc_state *st)
{
  if (sc->stand) {
    stand_state(sc, rb, st);
    return;
  }
  const double period = PC_Period(sc);
  double cycle_start = floor(t / period) * period;
  double u = (t - cycle_start) / sc->tp;   /* 0 .. 22 */
  if (u < 0.0 || u >= CYCLE_TP) {   /* t / period rounded across a cycle's end */
    cycle_start += u < 0.0 ? -period : period;
    u = fmin(fmax((t - cycle_start) / sc->tp, 0.0), nextafter(CYCLE_TP, 0.0));
  }
  double delta = 1.0;
  pc_phase ph;
  if (u < TRIPOD_TP) {
    ph = PC_TRIPOD_A;
  } else if (u < TRIPOD_TP + DOUBLE_TP) {
    ph = PC_DOUBLE_AB;
    delta = 1.0 - (u - TRIPOD_TP) / DOUBLE_TP;
  } else if (u < 2.0 * TRIPOD_TP + DOUBLE_TP) {
    ph = PC_TRIPOD_B;
  } else {
    ph = PC_DOUBLE_BA;
    delta = 1.0 - (u - 2.0 * TRIPOD_TP - DOUBLE_TP) / DOUBLE_TP;
  }
  if (sc->smooth_delta)
    delta = delta * delta * (3.0 - 2.0 * delta);

  double pos[3], hd;
  body_pose(sc, t, pos, &hd);
  const double h = rb->l1 + rb->l3 + sc->amplitude * PC_Pace(sc, t) * sin(HF_PI * t);
  st->phase = ph;
  st->delta = delta;
  memcpy(st->body, pos, sizeof pos);
  st->body[2] = h;
  st->heading = hd;
  fd_problem *pb = &st->problem;
  memset(pb, 0, sizeof *pb);
  memcpy(pb->load, sc->load, sizeof pb->load);
  if (sc->dynamic_load) {
    /* F = m (g - a) in the body frame (x along the path, y to the circle's
     * centre): centripetal v^2 / R to the left, z'' = -A pi^2 sin(pi t) */
    const double g = 9.81;
    const double ay = sc->speed * sc->speed / sc->radius;
    const double az = -sc->amplitude * HF_PI * HF_PI * sin(HF_PI * t);
    pb->load[0] = 0.0;
    pb->load[1] = -sc->mass * ay;
    pb->load[2] = -sc->mass * (g + az);
    pb->load[3] = pb->load[4] = pb->load[5] = 0.0;
  }
  pb->delta = delta;

  for (int j = 0; j < HF_LEGS; j++) {
    const int group = j < 3 ? 0 : 1;
    /* the current (or latest) stance of this leg */
    const int landed_again = group == 0 && u >= 2.0 * TRIPOD_TP + DOUBLE_TP;   /* group 0, at 20 tp */
    const double t_land = PC_LandTime(sc, group, cycle_start) + (landed_again ? period : 0.0);
    /* In stance or not by u, the number the phase came from: t against
     * t_land and t_lift disagrees with it in the last bit at a boundary (a
     * 10-cycle replay at 30.4 s: both tripods in the air, modes 000222). */
    const int in_stance = group == 0 ? u < TRIPOD_TP + DOUBLE_TP || landed_again : u >= TRIPOD_TP;
    hf_leg_mode mode;
    double w[3] = {0.0, 0.0, 0.0};
    if (in_stance) {
      const int unloading = (group == 0 && ph == PC_DOUBLE_AB) || (group == 1 && ph == PC_DOUBLE_BA);
      mode = unloading ? HF_MODE_UNLOADING : HF_MODE_STANCE;
      foothold(sc, rb, j, t_land, w);
    } else {
      /* swing from the foothold of the stance before to the next one:
       * group 1's is yet to come this cycle (at 9 tp), group 0's was at its start */
      const double t_prev_land = group == 1 ? t_land - period : t_land;
      const double t_next_land = group == 1 ? t_land : t_land + period;
      const double t_prev_lift = t_prev_land + (TRIPOD_TP + 2.0 * DOUBLE_TP) * sc->tp;
      double a[2], b[2];
      foothold(sc, rb, j, t_prev_land, a);
      foothold(sc, rb, j, t_next_land, b);
      double s = (t - t_prev_lift) / (t_next_land - t_prev_lift);
      s = s < 0.0 ? 0.0 : s > 1.0 ? 1.0 : s;
      double along = s, up = sin(HF_PI * s);
      if (sc->smooth_swing) {
        const double arc = fmin(1.0, s / SMOOTH_SWING_ARC);
        along = ease_in(arc);
        up = sin(HF_PI * arc);
        up = up * up - touchdown(sc, s) / fmax(sc->step_height, 1e-9);
      }
      w[0] = a[0] + (b[0] - a[0]) * along;
      w[1] = a[1] + (b[1] - a[1]) * along;
      w[2] = sc->step_height * up;
      mode = HF_MODE_SWING;
    }
    /* world -> body frame (level body, yaw only) */
    const double dx = w[0] - pos[0], dy = w[1] - pos[1];
    pb->feet[j][0] = cos(hd) * dx + sin(hd) * dy;
    pb->feet[j][1] = -sin(hd) * dx + cos(hd) * dy;
    pb->feet[j][2] = w[2] - h;
    pb->mode[j] = mode;
    st->feet_world[j][0] = w[0];
    st->feet_world[j][1] = w[1];
    st->feet_world[j][2] = w[2];
  }
}

long PC_Run(const pc_scenario *sc, const hf_robot *rb, fd_solver *solver, double rate,
            double duration, hf_method method, int64_t (*clock_ns)(void), pc_tick_fn fn,
            void *ctx)
{
  const long ticks = (long)floor(duration * rate + 0.5);
  gl_latch latch;
  GL_Init(&latch);
  long failed = 0;
  pc_state st;
  fd_result res;
  for (long i = 0; i < ticks; i++) {
    const double t = (double)i / rate;
    PC_State(sc, rb, t, &st);
    GL_Prepare(&latch, solver, rb, &st.problem, method, &res);
    const long long t0 = clock_ns ? clock_ns() : 0;
    FD_Solve(solver, rb, &st.problem, method, &res);
    const long long t1 = clock_ns ? clock_ns() : 0;
    if (res.status != FD_OK)
      failed++;
    GL_Record(&latch, &st.problem, &res);
    if (fn) {
      const pc_tick tick = {i, t, &st, &res, t1 - t0};
      fn(&tick, ctx);
    }
  }
  return failed;
}
