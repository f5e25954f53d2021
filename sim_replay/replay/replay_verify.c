/* replay_verify.c: the bus, decoded back into forces and checked. */
#include "sim_replay/replay/replay_verify.h"

#include <errno.h>
#include <stdarg.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "control/kinematics.h"
#include "drivers/candump.h"
#include "sim_replay/replay/answer_file.h"

void RV_SetDefaults(rv_options *o)
{
  o->rate = 500.0;
  o->max_gap = 0.050;
  o->max_incomplete = 0.0;
  o->damping_kd = 1.0;
  o->max_force_rate = 0.0;   /* the scenario's (PC_MaxForceRate) */
  o->crawl_seconds = 0.0;
  o->crawl_start = NAN;
  o->nwindows = 0;
  o->forces_csv = NULL;
  o->answers = NULL;
}

int RV_AddWindow(rv_options *o, double from, double to, int must_leave, const char *what)
{
  if (o->nwindows >= RV_MAX_WINDOWS)
    return -1;
  rv_window *w = &o->window[o->nwindows++];
  w->from = from;
  w->to = to;
  w->must_leave = must_leave;
  snprintf(w->what, sizeof w->what, "%s", what);
  return 0;
}

enum { RV_NOT_TOLD = 1, RV_NOT_REPORTING = 2 };

typedef struct {
  int have;
  int torque_only;         /* no angle or gains in the frame (CiA 402): q is the drive's
                            * last reported position until the tick is paired with the
                            * daemon's answer */
  int enabling;            /* the drive is not yet told (RV_NOT_TOLD), or does not yet
                            * report (RV_NOT_REPORTING), that it applies the torque
                            * (CiA 402 before operation enabled); 0 once it does */
  double report_t;         /* the time of the drive's last report, or -1 */
  double t;
  double q, kp, kd, tau;   /* joint side */
} rv_cmd;

/* One quantisation step of the commanded position (joint side). */
static double position_step(const jm_motor *m)
{
  double q_step, tau_step;
  m->driver->resolution(&m->motor, &q_step, &tau_step);
  return q_step / m->gear_ratio;
}

/* One quantisation step of the torque (joint side). */
static double torque_step(const jm_motor *m)
{
  double q_step, tau_step;
  m->driver->resolution(&m->motor, &q_step, &tau_step);
  return tau_step * m->gear_ratio;
}

static void fail(rv_report *r, double t, int leg, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static void fail(rv_report *r, double t, int leg, const char *fmt, ...)
{
  r->failed_checks++;
  if (r->nfailures < RV_MAX_FAILURES) {
    char what[224];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    snprintf(r->failures[r->nfailures++], sizeof r->failures[0], "t = %.3f s, leg %d: %s", t, leg,
             what);
  }
}

/* f = -J^-T tau (3x3, by the adjugate). Returns 0, or -1 if J is singular. */
static int force_from_torque(const double J[3][3], const double tau[3], double f[3], double *inv_norm)
{
  /* J^T x = -tau  ->  x = -(J^T)^-1 tau */
  double A[3][3];
  for (int r = 0; r < 3; r++)
    for (int c = 0; c < 3; c++)
      A[r][c] = J[c][r];
  const double det = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) -
                     A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
                     A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
  if (!(fabs(det) > 1e-9))
    return -1;
  double inv[3][3];
  inv[0][0] = (A[1][1] * A[2][2] - A[1][2] * A[2][1]) / det;
  inv[0][1] = (A[0][2] * A[2][1] - A[0][1] * A[2][2]) / det;
  inv[0][2] = (A[0][1] * A[1][2] - A[0][2] * A[1][1]) / det;
  inv[1][0] = (A[1][2] * A[2][0] - A[1][0] * A[2][2]) / det;
  inv[1][1] = (A[0][0] * A[2][2] - A[0][2] * A[2][0]) / det;
  inv[1][2] = (A[0][2] * A[1][0] - A[0][0] * A[1][2]) / det;
  inv[2][0] = (A[1][0] * A[2][1] - A[1][1] * A[2][0]) / det;
  inv[2][1] = (A[0][1] * A[2][0] - A[0][0] * A[2][1]) / det;
  inv[2][2] = (A[0][0] * A[1][1] - A[0][1] * A[1][0]) / det;
  double fro = 0;
  for (int r = 0; r < 3; r++) {
    f[r] = -(inv[r][0] * tau[0] + inv[r][1] * tau[1] + inv[r][2] * tau[2]);
    for (int c = 0; c < 3; c++)
      fro += inv[r][c] * inv[r][c];
  }
  if (inv_norm)
    *inv_norm = sqrt(fro);
  return 0;
}

static double norm3(const double v[3])
{
  return sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
}

static void cross(const double a[3], const double b[3], double c[3])
{
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}

/* Force, position and their quantisation bounds of one loaded leg. */
static int leg_force(const hf_robot *rb, const jm_map *map, int leg, const rv_cmd *cmd,
                     double f[3], double p[3], double *bound_f, double *bound_m)
{
  double q[3], tau[3], J[3][3], dq[3], dtau[3];
  for (int i = 0; i < 3; i++) {
    const jm_motor *m = &map->motors[3 * leg + i];
    q[i] = cmd[3 * leg + i].q;
    tau[i] = cmd[3 * leg + i].tau;
    dq[i] = position_step(m);
    dtau[i] = torque_step(m);
  }
  KIN_Jacobian(rb, leg, q, J);
  KIN_Forward(rb, leg, q, p);
  double inv_norm;
  if (force_from_torque(J, tau, f, &inv_norm) != 0)
    return -1;
  /* torque quantisation: |delta f| <= ||J^-1||_F |delta tau| */
  const double dt = sqrt(dtau[0] * dtau[0] + dtau[1] * dtau[1] + dtau[2] * dtau[2]);
  double bf = inv_norm * dt;
  double bm = norm3(p) * inv_norm * dt;
  /* position quantisation: the force and the foot at q +- one step */
  for (int i = 0; i < 3; i++)
    for (int s = -1; s <= 1; s += 2) {
      double q2[3] = {q[0], q[1], q[2]}, J2[3][3], f2[3], p2[3], m1[3], m2[3], d[3];
      q2[i] += s * dq[i];
      KIN_Jacobian(rb, leg, q2, J2);
      KIN_Forward(rb, leg, q2, p2);
      if (force_from_torque(J2, tau, f2, NULL) != 0)
        return -1;
      for (int r = 0; r < 3; r++)
        d[r] = f2[r] - f[r];
      bf += norm3(d) / 2;   /* both signs counted: each is one side */
      cross(p, f, m1);
      cross(p2, f2, m2);
      for (int r = 0; r < 3; r++)
        d[r] = m2[r] - m1[r];
      bm += norm3(d) / 2;
    }
  *bound_f = bf;
  *bound_m = bm;
  return 0;
}

static int cmp_double(const void *a, const void *b)
{
  const double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

/* Time order. Among equal times order does not matter: the frames of one
 * tick share a stamp only in a dry run, and ticks never share one. */
static int cmp_record(const void *a, const void *b)
{
  const cdl_record *x = a, *y = b;
  if (x->sec != y->sec)
    return x->sec < y->sec ? -1 : 1;
  return x->nsec < y->nsec ? -1 : x->nsec > y->nsec;
}

typedef struct {
  const hf_robot *rb;
  const jm_map *map;
  const pc_scenario *sc;
  const rv_options *o;
  rv_report *r;
  FILE *csv;
  int have_prev;
  int prev_role[HF_LEGS];
  double prev_f[HF_LEGS][3];
  double prev_bf[HF_LEGS];
  double *gaps;
  long ngaps, cap_gaps;
  /* which state of the scenario each tick answers (matched by its angles) */
  double (*scn_q)[JM_MOTORS];   /* joint angles of state c, computed on demand */
  long scn_n, scn_cap;
  long c_prev;
  int have_c;
  /* crawl time from the bus's clock between loaded ticks: the last loaded
   * tick's bus time and the crawl time of the state it answered */
  int have_anchor;
  double anchor_bus, anchor_crawl;
  double force_step;   /* N per state: the continuity bound */
  /* the daemon's answers, paired in order with the torque-only ticks */
  ra_answer *ans;
  long nans, ans_next;
  int ans_paired;      /* one paired already: search on from there */
  int away_failing;    /* in a stretch of failed ticks out of RUNNING (named once) */
  double away_from;    /* its first tick's time */
  long away_ticks;     /* its ticks so far */
  /* the last tick's first drive still enabling: why, and its last report */
  int enabling_motor, enabling_why;
  double enabling_report_t;
} verifier;

/* The joint angles of the scenario's state c (t = c / rate). */
static const double *scenario_q(verifier *v, long c)
{
  while (v->scn_n <= c) {
    if (v->scn_n == v->scn_cap) {
      const long cap = v->scn_cap ? 2 * v->scn_cap : 4096;
      void *nq = realloc(v->scn_q, sizeof *v->scn_q * (size_t)cap);
      if (!nq)
        return NULL;
      v->scn_q = nq;
      v->scn_cap = cap;
    }
    pc_state st;
    PC_State(v->sc, v->rb, (double)v->scn_n / v->o->rate, &st);
    double q[HF_LEGS][HF_JOINTS], jac[HF_LEGS][3][HF_JOINTS];
    kin_status ks[HF_LEGS];
    int bad[HF_LEGS];
    KIN_InverseAll(v->rb, (const double(*)[3])st.problem.feet, q, jac, ks, bad);
    memcpy(v->scn_q[v->scn_n], q, sizeof v->scn_q[0]);
    v->scn_n++;
  }
  return v->scn_q[c];
}

/* The state (index) in [lo, hi] whose angles are nearest the tick's; its
 * largest angle difference in *dist. */
static long match_state(verifier *v, const rv_cmd *cmd, long lo, long hi, double *dist)
{
  long best = -1;
  *dist = INFINITY;
  for (long c = lo < 0 ? 0 : lo; c <= hi; c++) {
    const double *q = scenario_q(v, c);
    if (!q)
      break;
    double d = 0;
    for (int m = 0; m < JM_MOTORS; m++)
      d = fmax(d, fabs(cmd[m].q - q[m]));
    if (d < *dist) {
      *dist = d;
      best = c;
    } else if (*dist <= 1e-2 && d > *dist + 2e-2) {
      break;   /* past the match: the angles only move away from here */
    }
  }
  return best;
}

/* The first motor without a setpoint in the tick, or -1 if it is whole. */
static int first_missing(const rv_cmd *cmd)
{
  for (int m = 0; m < JM_MOTORS; m++)
    if (!cmd[m].have)
      return m;
  return -1;
}

/* Whether a tick carries forces to judge: counts and reports the ones that
 * do not (incomplete, damping, drives still enabling, a setpoint
 * before any position) and returns 0 for them; 1 otherwise, with *any_torque_only. */
static int tick_has_forces(verifier *v, const rv_cmd *cmd, double t, int *any_torque_only)
{
  rv_report *r = v->r;
  r->checks++;
  const int missing = first_missing(cmd);
  if (missing >= 0) {
    r->incomplete_ticks++;
    fail(r, t, missing / 3 + 1, "a tick without joint %d.%d's setpoint", missing / 3 + 1, missing % 3 + 1);
    return 0;
  }
  int damping = 1, enabling = 0;
  *any_torque_only = 0;
  for (int m = 0; m < JM_MOTORS; m++) {
    *any_torque_only |= cmd[m].torque_only;
    /* a drive not yet told to operate (CiA 402's enable sequence, a
     * Damiao bring-up's no-torque commands), or a torque-only one told but
     * not yet reporting that it does */
    const int not_yet = cmd[m].enabling == RV_NOT_TOLD || (cmd[m].torque_only && cmd[m].enabling);
    if (not_yet && !enabling) {
      v->enabling_motor = m;   /* named if the tick is judged out of RUNNING */
      v->enabling_why = cmd[m].enabling;
      v->enabling_report_t = cmd[m].report_t;
    }
    enabling |= not_yet;
    if (cmd[m].torque_only)   /* torque only: damping is (nearly) no torque */
      damping &= fabs(cmd[m].tau) < 0.05;
    else
      damping &= cmd[m].kp == 0.0 && fabs(cmd[m].kd - v->o->damping_kd) < 0.01 && fabs(cmd[m].tau) < 0.05;
  }
  if (damping || enabling) {
    /* SAFE, or drives still walking through their bring-up (each starts
     * to apply torque at its own tick): nothing to balance */
    if (damping)
      r->damping_ticks++;
    else
      r->enabling_ticks++;
    return 0;
  }
  for (int m = 0; m < JM_MOTORS; m++)
    if (!isfinite(cmd[m].q)) {   /* CiA 402: no position reported yet */
      r->checks++;
      fail(r, t, m / 3 + 1, "joint %d.%d: a setpoint before the drive reported any position",
           m / 3 + 1, m % 3 + 1);
      return 0;
    }
  return 1;
}

/* The tick answers state c: the run's state bookkeeping, and in *dc the
 * states since the last tick's. */
static void note_state(verifier *v, long c, long *dc)
{
  rv_report *r = v->r;
  if (r->first_state < 0)
    r->first_state = c;
  r->last_state = c;
  *dc = v->have_c ? c - v->c_prev : 1;
  v->c_prev = c;
  v->have_c = 1;
  r->max_state_skip = *dc > r->max_state_skip ? *dc : r->max_state_skip;
}

/* Which state of the scenario this tick answers, by its angles: continuity
 * is judged per state of input, so that input the daemon never saw (a
 * stalled sender, a superseded state) is not taken for a jump. Returns the
 * state, with *dc the states since the last tick's; -1 (reported) if none
 * matches nearby. */
static long match_tick_state(verifier *v, const rv_cmd *cmd, double t, long *dc)
{
  rv_report *r = v->r;
  double dist;
  /* forwards first (ties go to the earliest: a still scenario stays put) */
  long c = match_state(v, cmd, v->have_c ? v->c_prev : 0,
                       v->have_c ? v->c_prev + (long)(v->o->rate * 5) : (long)(v->o->rate * 2), &dist);
  /* the angles are the daemon's own commands: 2e-3 rad, a few position
   * quantisation steps */
  const double match_tol = 2e-3;
  if (v->have_c && dist > match_tol) {
    double back;
    const long cb = match_state(v, cmd, v->c_prev - 50, v->c_prev - 1, &back);
    if (back < dist) {
      c = cb;
      dist = back;
    }
  }
  if (c < 0 || dist > match_tol) {
    r->checks++;
    fail(r, t, 0, "the angles match no state of the scenario nearby (nearest %.4f rad off)", dist);
    v->have_c = 0;
    return -1;
  }
  note_state(v, c, dc);
  return c;
}

/* The answer whose torques this torque-only tick carries, each within one
 * quantisation step (and the rounding of the answers file): the first from
 * where the last pairing left off, and within the next few thousand (the
 * daemon's ticks out of RUNNING have answers too). NULL if none. */
#define PAIR_SEARCH 4000
static const ra_answer *pair_answer(verifier *v, const rv_cmd *cmd)
{
  const long end = v->ans_paired && v->ans_next + PAIR_SEARCH < v->nans ? v->ans_next + PAIR_SEARCH
                                                                         : v->nans;
  for (long i = v->ans_next; i < end; i++) {
    const ra_answer *a = &v->ans[i];
    int same = 1;
    for (int m = 0; m < JM_MOTORS && same; m++)
      same = fabs(cmd[m].tau - a->tau[m]) <= torque_step(&v->map->motors[m]) + 1e-6 * (1 + fabs(a->tau[m]));
    if (same) {
      v->ans_next = i + 1;
      v->ans_paired = 1;
      return a;
    }
  }
  return NULL;
}

/* A torque-only tick: the state its answer names, with *dc as
 * match_tick_state gives it, and in *at the tick with the angles of that
 * state (the geometry the daemon's torques are for) and the gains the
 * daemon says it used. -1 when it cannot be judged (no answer pairs: not
 * judged, counted; no answers at all: failed). */
static long answered_state(verifier *v, const rv_cmd *cmd, double t, long *dc, rv_cmd *at)
{
  rv_report *r = v->r;
  if (!v->o->answers) {
    r->checks++;
    fail(r, t, 0, "a torque-only (CiA 402) tick, and no answers file of the daemon to judge it by");
    return -1;
  }
  const ra_answer *a = pair_answer(v, cmd);
  const double *q = a && a->state >= 0 ? scenario_q(v, a->state) : NULL;
  if (!q) {
    r->unpaired_ticks++;
    v->have_c = 0;
    return -1;
  }
  r->paired_ticks++;
  for (int m = 0; m < JM_MOTORS; m++) {
    at[m] = cmd[m];
    if (!cmd[m].torque_only)
      continue;
    if (isfinite(cmd[m].q))
      r->max_report_offset = fmax(r->max_report_offset, fabs(cmd[m].q - q[m]));
    at[m].q = q[m];
    at[m].kp = a->kp[m];
  }
  note_state(v, a->state, dc);
  return a->state;
}

/* What one loaded tick's torques say, leg by leg. */
typedef struct {
  int role[HF_LEGS];            /* 1: carries load (torque setpoints) */
  double f[HF_LEGS][3];         /* foot force from the torques, N */
  double F[3], M[3];            /* their sum and moment about the body origin */
  double bf, bm;                /* the quantisation bound on F and M */
  double bf_leg[HF_LEGS];       /* and on each leg's force */
} tick_forces;

/* Per leg: role (from the gains) against the scenario's mode, |tau|
 * against tau_max, the force from the torques, the friction cone and
 * contact; sums into tf. */
static void check_legs(verifier *v, const rv_cmd *cmd, const pc_state *scn, double t, tick_forces *tf)
{
  rv_report *r = v->r;
  const hf_robot *rb = v->rb;
  memset(tf, 0, sizeof *tf);
  for (int leg = 0; leg < HF_LEGS; leg++) {
    int *role = &tf->role[leg];
    double *f = tf->f[leg];
    *role = cmd[3 * leg].kp > 0 || cmd[3 * leg + 1].kp > 0 || cmd[3 * leg + 2].kp > 0 ? 0 : 1;
    r->checks++;
    if (*role != (scn->problem.mode[leg] != HF_MODE_SWING))
      fail(r, t, leg + 1, "%s setpoints while the scenario has the leg %s", *role ? "torque" : "swing",
           ROB_ModeName(scn->problem.mode[leg]));
    for (int i = 0; i < 3; i++) {
      const double tau = fabs(cmd[3 * leg + i].tau), tau_max = rb->leg[leg].tau_max[i];
      r->max_tau_ratio = fmax(r->max_tau_ratio, tau / tau_max);
      r->checks++;
      if (tau > tau_max + torque_step(&v->map->motors[3 * leg + i]))
        fail(r, t, leg + 1, "%s |tau| %.3f N m above tau_max %.1f", ROB_JointName(i), tau, tau_max);
    }
    if (!*role)
      continue;
    double p[3], lbf, lbm;
    r->checks++;
    if (leg_force(rb, v->map, leg, cmd, f, p, &lbf, &lbm) != 0 ||
        !(isfinite(f[0]) && isfinite(f[1]) && isfinite(f[2]))) {
      fail(r, t, leg + 1, "Jacobian singular at the commanded angles");
      memset(f, 0, 3 * sizeof *f);
      continue;
    }
    double mom[3];
    cross(p, f, mom);
    for (int k = 0; k < 3; k++) {
      tf->F[k] += f[k];
      tf->M[k] += mom[k];
    }
    tf->bf += lbf;
    tf->bm += lbm;
    tf->bf_leg[leg] = lbf;
    /* friction cone and contact */
    const double ft = hypot(f[0], f[1]);
    const double margin = rb->mu * f[2] - ft;
    const double tol = lbf * (1.0 + rb->mu);
    if (f[2] >= 1.0) {   /* a leg just landing carries only quantisation noise */
      r->min_friction_margin = fmin(r->min_friction_margin, margin);
      r->max_friction_use = fmax(r->max_friction_use, ft / (rb->mu * f[2]));
    }
    r->checks += 2;
    if (margin < -tol)
      fail(r, t, leg + 1, "outside the friction cone: |f_t| - mu f_z = %.3f N (bound %.3f)", -margin, tol);
    if (f[2] < -lbf)
      fail(r, t, leg + 1, "pulls: f_z = %.3f N (bound %.3f)", f[2], lbf);
  }
}

/* Equilibrium of the tick's forces against the scenario's load, within the
 * quantisation bound; loaded-leg counts. */
static void check_equilibrium(verifier *v, const tick_forces *tf, const pc_state *scn, double t)
{
  rv_report *r = v->r;
  int nloaded = 0;
  for (int leg = 0; leg < HF_LEGS; leg++)
    nloaded += tf->role[leg];
  if (r->loaded_ticks == 1 || nloaded < r->min_loaded_legs)
    r->min_loaded_legs = nloaded;
  if (nloaded > r->max_loaded_legs)
    r->max_loaded_legs = nloaded;
  double ef = 0, em = 0;
  for (int k = 0; k < 3; k++) {
    ef = fmax(ef, fabs(tf->F[k] + scn->problem.load[k]));
    em = fmax(em, fabs(tf->M[k] + scn->problem.load[3 + k]));
  }
  if (ef > r->max_force_err) {
    r->max_force_err = ef;
    r->bound_at_max_force = tf->bf;
  }
  if (em > r->max_moment_err) {
    r->max_moment_err = em;
    r->bound_at_max_moment = tf->bm;
  }
  r->max_err_over_bound = fmax(r->max_err_over_bound, fmax(ef / tf->bf, em / tf->bm));
  r->checks += 2;
  if (ef > tf->bf)
    fail(r, t, 0, "equilibrium: force error %.4f N above the quantisation bound %.4f N", ef, tf->bf);
  if (em > tf->bm)
    fail(r, t, 0, "equilibrium: moment error %.4f N m above the quantisation bound %.4f N m", em,
         tf->bm);
}

/* Force change from the previous tick, per state of input (dc states on),
 * split into leg switches and changes within a phase; the CSV row. */
static void track_continuity(verifier *v, const tick_forces *tf, long dc, double t)
{
  rv_report *r = v->r;
  if (v->have_prev && dc == 0)
    return;   /* the same state as the tick before: nothing new to judge */
  const long states = v->have_prev ? dc : 1;   /* for the CSV: the first row has no tick before */
  if (v->have_prev) {
    /* per leg: the change beyond what the gait allows over dc states and
     * what the quantisation of both ticks can make of it */
    int sw = 0, worst = 0;
    double change = 0, excess = -INFINITY, worst_change = 0;
    const long n = dc;
    const double steps = (double)(n > 0 ? n : 1);
    for (int leg = 0; leg < HF_LEGS; leg++) {
      sw |= tf->role[leg] != v->prev_role[leg];
      double d[3] = {tf->f[leg][0] - v->prev_f[leg][0], tf->f[leg][1] - v->prev_f[leg][1],
                     tf->f[leg][2] - v->prev_f[leg][2]};
      const double dn = norm3(d);
      change = fmax(change, dn);
      const double over = dn - (v->force_step * steps + v->prev_bf[leg] + tf->bf_leg[leg]);
      if (over > excess) {
        excess = over;
        worst = leg;
        worst_change = dn;
      }
    }
    change /= steps;
    if (sw) {
      r->switches++;
      r->max_jump_switch = fmax(r->max_jump_switch, change);
    } else {
      r->max_change_within = fmax(r->max_change_within, change);
    }
    r->checks++;
    if (excess > 0)
      fail(r, t, worst + 1, "a force change of %.3f N over %ld state(s)%s, above the scenario's %.3f N a state "
           "(%.0f N/s) and the quantisation's %.3f N", worst_change, n > 0 ? n : 1,
           sw ? " at a phase switch" : "", v->force_step, v->force_step * v->o->rate,
           v->prev_bf[worst] + tf->bf_leg[worst]);
  }
  v->have_prev = 1;
  memcpy(v->prev_bf, tf->bf_leg, sizeof tf->bf_leg);
  memcpy(v->prev_role, tf->role, sizeof tf->role);
  memcpy(v->prev_f, tf->f, sizeof tf->f);
  if (v->csv) {   /* states: of input since the tick before (1; more: states skipped) */
    fprintf(v->csv, "%.6f,%ld", t, states);
    for (int leg = 0; leg < HF_LEGS; leg++)
      fprintf(v->csv, ",%d,%.5f,%.5f,%.5f", tf->role[leg], tf->f[leg][0], tf->f[leg][1],
              tf->f[leg][2]);
    fprintf(v->csv, "\n");
  }
}

/* The window of crawl time `tc` lies in, or -1. */
static int window_at(const rv_options *o, double tc)
{
  for (int w = 0; w < o->nwindows; w++)
    if (tc >= o->window[w].from && tc < o->window[w].to)
      return w;
  return -1;
}

/* A loaded tick answering state c (dc states after the previous one): its
 * legs, equilibrium and continuity. */
static void judge_loaded(verifier *v, const rv_cmd *cmd, double t, long c, long dc)
{
  /* the state's own load (constant, or m (g - a) from the trajectory) and
   * leg modes */
  pc_state scn;
  PC_State(v->sc, v->rb, (double)c / v->o->rate, &scn);
  tick_forces tf;
  check_legs(v, cmd, &scn, t, &tf);
  check_equilibrium(v, &tf, &scn, t);
  track_continuity(v, &tf, dc, t);
}

/* The crawl time of recording time t: from the player's own clock where it
 * said when the crawl began, else on from the last loaded tick's state by
 * the recording's clock (the player publishes in real time). */
static double crawl_time(const verifier *v, double t)
{
  if (isfinite(v->o->crawl_start))
    return t - v->o->crawl_start;
  return v->anchor_crawl + (t - v->anchor_bus);
}

/* What a tick out of RUNNING is, for its failure: damping, or the first
 * drive enabling with why (the joint, and its command or its report). */
static void describe_away(const verifier *v, int damping, char *buf, size_t len)
{
  if (damping) {
    snprintf(buf, len, "damping (SAFE)");
    return;
  }
  const int m = v->enabling_motor;
  if (v->enabling_why == RV_NOT_TOLD)
    snprintf(buf, len, "a drive enabling (joint %d.%d not told to operate)", m / 3 + 1, m % 3 + 1);
  else if (v->enabling_report_t >= 0)
    snprintf(buf, len, "a drive enabling (joint %d.%d: its report at t = %.6f s not operating)", m / 3 + 1,
             m % 3 + 1, v->enabling_report_t);
  else
    snprintf(buf, len, "a drive enabling (joint %d.%d: no report yet)", m / 3 + 1, m % 3 + 1);
}

/* A tick out of RUNNING (damping: SAFE; CiA 402 drives enabling) after the
 * enable: failed unless the run declared a window for it, or the crawl is
 * over. */
static void judge_away(verifier *v, double t, int damping)
{
  rv_report *r = v->r;
  const rv_options *o = v->o;
  if (!v->have_anchor || o->crawl_seconds <= 0)
    return;   /* before the enable, or RUNNING not judged */
  const double tc = crawl_time(v, t);
  if (tc >= o->crawl_seconds)
    return;   /* the crawl is over: the input stops, SAFE is expected */
  const int w = window_at(o, tc);
  r->checks++;
  if (w >= 0) {
    r->away_ticks++;
    r->away_in_window[w]++;
    return;
  }
  v->away_ticks++;
  if (v->away_failing) {
    r->failed_checks++;   /* named at the stretch's first tick */
    return;
  }
  v->away_failing = 1;
  v->away_from = t;
  v->away_ticks = 1;
  char what[96];
  describe_away(v, damping, what, sizeof what);
  fail(r, t, 0, "%s from crawl time %.3f s, where the run expects RUNNING (its ticks until RUNNING "
       "again all fail)", what, tc);
}

/* The end of a failed stretch out of RUNNING (a tick with forces again):
 * how long it was, on stderr beside its failure. */
static void end_away(verifier *v, double t)
{
  if (!v->away_failing)
    return;
  v->away_failing = 0;
  fprintf(stderr, "hexforce-replay: verify: out of RUNNING from t = %.6f s for %ld tick(s), RUNNING again at "
          "t = %.6f s\n", v->away_from, v->away_ticks, t);
}

/* A tick missing a motor's setpoint where the run allows a share of them
 * (rv_options.max_incomplete): counted, noted on stderr (the first three)
 * and not judged; judge_run fails the run past the share. Returns 1 for
 * such a tick, 0 for a whole one. */
static int allowed_incomplete(verifier *v, const rv_cmd *cmd, double t)
{
  const int m = first_missing(cmd);
  if (m < 0)
    return 0;
  v->have_prev = 0;   /* the next tick's continuity is not judged across the hole */
  if (++v->r->incomplete_ticks <= 3)
    fprintf(stderr, "hexforce-replay: verify: t = %.3f s: a tick without joint %d.%d's setpoint (not judged: "
            "up to %.1f %% of the ticks allowed)\n", t, m / 3 + 1, m % 3 + 1, 100 * v->o->max_incomplete);
  return 1;
}

static void check_tick(verifier *v, const rv_cmd *cmd, double t)
{
  rv_report *r = v->r;
  r->ticks++;
  /* from the enable (the first loaded tick) to the crawl's end */
  const int in_crawl = v->o->crawl_seconds > 0 && crawl_time(v, t) < v->o->crawl_seconds;
  const long loaded_before = r->loaded_ticks;
  const long damping_before = r->damping_ticks, failed_before = r->failed_checks;
  int any_torque_only;
  long dc;
  if (v->have_anchor && in_crawl)
    r->crawl_ticks++;   /* every tick after the enable's (which has no anchor yet: below) */
  if (v->o->max_incomplete > 0 && allowed_incomplete(v, cmd, t))
    return;
  if (!tick_has_forces(v, cmd, t, &any_torque_only)) {
    v->have_prev = 0;
    if (r->failed_checks == failed_before)
      judge_away(v, t, r->damping_ticks > damping_before);
    return;
  }
  rv_cmd at[JM_MOTORS];
  const long c = any_torque_only ? answered_state(v, cmd, t, &dc, at) : match_tick_state(v, cmd, t, &dc);
  if (c < 0) {
    v->have_prev = 0;
    return;
  }
  r->loaded_ticks++;
  end_away(v, t);
  v->have_anchor = 1;
  v->anchor_bus = t;
  v->anchor_crawl = (double)c / v->o->rate;
  if (r->loaded_ticks == 1)
    r->first_loaded_t = t;
  r->last_loaded_t = t;
  judge_loaded(v, any_torque_only ? at : cmd, t, c, dc);
  if (loaded_before == 0)   /* the enable's tick: the crawl's count starts here */
    r->crawl_ticks++;
  if (in_crawl || loaded_before == 0)
    r->crawl_judged++;
  if (r->failed_checks == failed_before) {
    r->passed_ticks++;
    r->states_verified += dc;
  }
}

/* What the recording covers of the daemon's frames, bus by bus (the
 * recorder reads one socket per bus, so at its start and end one bus's
 * frames may begin later or stop sooner than another's, by a read's
 * worth), and the first and last command. The drives' answers do not
 * count: a late recorder answers a backlog, stamped when it does, after
 * the daemon's last frame it heard. */
typedef struct {
  double first, last;                        /* the daemon's first and last frame */
  double bus_first[JM_MAX_BUSES], bus_last[JM_MAX_BUSES];   /* each bus's (NAN: none) */
} coverage;

/* A partial tick (its frames from t to t_end) the recording's edges
 * explain, within 50 ms of its first or last frame (so that a daemon that
 * stops sending to a bus mid-run is still caught): every missing motor's
 * bus was not yet recorded when the tick began, or no longer when it
 * ended (the recorder reads its sockets in turn, so one can stop in the
 * middle of a tick: can0 after its first motor's frame, seen). */
static int cut_by_recording(const jm_map *map, const rv_cmd *cmd, double t, double t_end,
                            const coverage *cv)
{
  if (first_missing(cmd) < 0)
    return 0;
  const int at_start = t - cv->first < 0.05, at_end = cv->last - t < 0.05;
  for (int m = 0; m < JM_MOTORS; m++) {
    if (cmd[m].have)
      continue;
    const int b = map->motors[m].bus;
    const int not_yet = at_start && !(cv->bus_first[b] < t);   /* NAN: never recorded */
    const int no_longer = at_end && !(cv->bus_last[b] > t_end);
    if (!not_yet && !no_longer)
      return 0;
  }
  return 1;
}

/* Reads every record of a candump log, in time order: a recorder with one
 * socket per interface writes each bus's frames in order, but not the
 * buses' frames among each other. Returns 0 with *out (free it), or -1. */
static int read_records(const char *path, cdl_record **out, size_t *count, char *err, size_t err_len)
{
  *out = NULL;
  *count = 0;
  FILE *in = fopen(path, "r");
  if (!in) {
    snprintf(err, err_len, "%s: %s", path, strerror(errno));
    return -1;
  }
  size_t nrec = 0, cap = 0;
  cdl_record *recs = NULL;
  char line[512];
  long lineno = 0;
  int rc = 0;
  while (fgets(line, sizeof line, in)) {
    lineno++;
    if (line[0] == '\n' || line[0] == '#')
      continue;
    if (nrec == cap) {
      cap = cap ? 2 * cap : 1 << 15;
      cdl_record *nr = realloc(recs, cap * sizeof *recs);
      if (!nr) {
        snprintf(err, err_len, "%s: out of memory at line %ld", path, lineno);
        rc = -1;
        break;
      }
      recs = nr;
    }
    char why[128];
    if (CDL_Parse(line, &recs[nrec], why, sizeof why) != 0) {
      snprintf(err, err_len, "%s:%ld: %s", path, lineno, why);
      rc = -1;
      break;
    }
    nrec++;
  }
  fclose(in);
  if (rc != 0) {
    free(recs);
    return -1;
  }
  if (nrec)
    qsort(recs, nrec, sizeof *recs, cmp_record);
  *out = recs;
  *count = nrec;
  return 0;
}

static double record_time(const cdl_record *r)
{
  return (double)r->sec + 1e-9 * r->nsec;
}


/* Whether a record is one of the daemon's frames to a motor (a setpoint or
 * a special), not a drive's answer. */
static int is_command(const jm_map *map, const cdl_record *rec)
{
  const int bus = JM_FindBus(map, rec->ifname);
  if (bus < 0)
    return 0;
  for (int m = 0; m < JM_MOTORS; m++) {
    const jm_motor *jm = &map->motors[m];
    motor_setpoint sp;
    unsigned flags;
    if (jm->bus == bus && jm->driver->decode_command(&jm->motor, &rec->frame, &sp, &flags) >= 0)
      return 1;
  }
  return 0;
}

static void find_coverage(const jm_map *map, const cdl_record *recs, size_t nrec, coverage *cv)
{
  double *bus_first = cv->bus_first, *bus_last = cv->bus_last;
  for (int b = 0; b < JM_MAX_BUSES; b++)
    bus_first[b] = bus_last[b] = NAN;
  cv->first = cv->last = 0;
  int any = 0;
  for (size_t ri = 0; ri < nrec; ri++) {
    const int b = JM_FindBus(map, recs[ri].ifname);
    if (b < 0 || !is_command(map, &recs[ri]))
      continue;
    const double t = record_time(&recs[ri]);
    if (isnan(bus_first[b]))
      bus_first[b] = t;
    bus_last[b] = t;
    if (!any)
      cv->first = t;
    cv->last = t;
    any = 1;
  }
}

/* The drives' side as the recording tells it: each motor's protocol state
 * (from its reports, through its driver) and its last reported angle. */
typedef struct {
  motor_state st[JM_MOTORS];
  motor_feedback fb[JM_MOTORS];
  double reported_q[JM_MOTORS];   /* joint side; NAN until a report */
  double report_t[JM_MOTORS];     /* the last report's time; -1 until one */
} drive_reports;

/* Decodes one record: a command's motor (its setpoint, joint side, into
 * *cmd), or -1 for a frame that is no command (a report, kept in *dr; a
 * special, counted). */
static int decode_record(const jm_map *map, const cdl_record *rec, drive_reports *dr, rv_cmd *cmd,
                         rv_report *rep)
{
  const int bus = JM_FindBus(map, rec->ifname);
  if (bus < 0 || (rec->frame.id & (CANF_RTR | CANF_ERR)))
    return -1;
  for (int m = 0; m < JM_MOTORS; m++) {
    const jm_motor *jm = &map->motors[m];
    if (jm->bus != bus)
      continue;
    motor_setpoint ms;
    unsigned flags = 0;
    const int kind = jm->driver->decode_command(&jm->motor, &rec->frame, &ms, &flags);
    if (kind == 0) {
      rep->specials++;
      return -1;
    }
    if (kind == 1) {
      motor_setpoint js;
      JM_SetpointToJoint(jm, &ms, &js);
      memset(cmd, 0, sizeof *cmd);
      cmd->have = 1;
      cmd->t = record_time(rec);
      cmd->torque_only = (flags & MOT_CMD_TORQUE_ONLY) != 0;
      cmd->q = cmd->torque_only ? dr->reported_q[m] : js.q;
      cmd->kp = js.kp;
      cmd->kd = js.kd;
      cmd->tau = js.tau;
      /* enabling: not yet told to apply it, or told but not yet reporting
       * that it does (the daemon sends no torque until the drive says so) */
      cmd->enabling = !(flags & MOT_CMD_OPERATE) ? RV_NOT_TOLD
                      : jm->driver->operating && !jm->driver->operating(&dr->st[m]) ? RV_NOT_REPORTING
                                                                                  : 0;
      cmd->report_t = dr->report_t[m];
      return m;
    }
    motor_feedback fb;
    if (jm->driver->decode(&jm->motor, &dr->st[m], &rec->frame, record_time(rec), &fb) == 1) {
      /* a report: the next setpoints' angle for a drive that takes torque alone */
      motor_feedback joint;
      JM_ToJoint(jm, &fb, &joint);
      dr->reported_q[m] = joint.q;
      dr->report_t[m] = record_time(rec);
    }
  }
  return -1;
}

/* One setpoint interval of a motor, for the gap statistics. Returns 0, or
 * -1 out of memory. */
static int add_gap(verifier *v, int motor, double gap)
{
  rv_report *rep = v->r;
  if (v->ngaps == v->cap_gaps) {
    const long cap = v->cap_gaps ? 2 * v->cap_gaps : 1 << 16;
    double *ng = realloc(v->gaps, sizeof(double) * (size_t)cap);
    if (!ng)
      return -1;
    v->gaps = ng;
    v->cap_gaps = cap;
  }
  v->gaps[v->ngaps++] = gap;
  if (gap > rep->gap_max) {
    rep->gap_max = gap;
    rep->gap_worst_motor = motor;
  }
  return 0;
}

/* Every record: commands grouped into ticks (a motor that repeats ends
 * one), each whole tick judged. Returns 0, or -1 out of memory. */
static int judge_records(verifier *v, const cdl_record *recs, size_t nrec, const coverage *cv)
{
  rv_report *rep = v->r;
  rv_cmd cmd[JM_MOTORS];
  memset(cmd, 0, sizeof cmd);
  drive_reports dr;
  memset(&dr, 0, sizeof dr);
  double last_t[JM_MOTORS];
  for (int m = 0; m < JM_MOTORS; m++) {
    MOT_InitState(&dr.st[m]);
    dr.reported_q[m] = NAN;
    dr.report_t[m] = -1;
    last_t[m] = -1;
  }
  double tick_t = -1, tick_end = -1;
  int prev_motor = -1;
  for (size_t ri = 0; ri < nrec; ri++) {
    rep->frames++;
    rv_cmd c;
    const int motor = decode_record(v->map, &recs[ri], &dr, &c, rep);
    if (motor < 0)
      continue;
    rep->commands++;
    if (rep->first_t < 0)
      rep->first_t = c.t;
    rep->last_t = c.t;
    /* a motor repeats, or the motors' order starts again (the daemon sends
     * each tick's frames bus by bus, motor by motor): the tick is over. The
     * order keeps a tick that misses a frame from taking the next tick's
     * frame in its place, which would shift one motor by a tick from there
     * to the end of the recording. */
    if (cmd[motor].have || motor < prev_motor) {
      if (cut_by_recording(v->map, cmd, tick_t, tick_end, cv))
        rep->cut_ticks++;
      else
        check_tick(v, cmd, tick_t);
      memset(cmd, 0, sizeof cmd);
      tick_t = -1;
    }
    if (tick_t < 0)
      tick_t = c.t;
    tick_end = c.t;
    cmd[motor] = c;
    prev_motor = motor;
    if (last_t[motor] >= 0 && add_gap(v, motor, c.t - last_t[motor]) != 0)
      return -1;
    last_t[motor] = c.t;
  }
  /* the last tick is checked only if whole: a recording that ends in the
   * middle of a tick says nothing about the daemon */
  if (first_missing(cmd) < 0)
    check_tick(v, cmd, tick_t);
  if (v->away_failing)
    fprintf(stderr, "hexforce-replay: verify: out of RUNNING from t = %.6f s for %ld tick(s) in the crawl, not RUNNING again "
            "before the recording ends\n", v->away_from, v->away_ticks);
  return 0;
}

/* RUNNING over the whole crawl: the enable before the crawl's start, the
 * crawl's end reached (unless a window that lasts to the end began
 * before), and every window that must see the daemon leave RUNNING did. */
static void judge_coverage(verifier *v)
{
  rv_report *rep = v->r;
  const rv_options *o = v->o;
  if (o->crawl_seconds <= 0 || rep->first_state < 0)
    return;   /* not judged, or nothing loaded at all (failed by judge_run) */
  const double slack = o->max_gap;   /* states a late tick may skip, s */
  double end = o->crawl_seconds;
  for (int w = 0; w < o->nwindows; w++)
    if (isinf(o->window[w].to) && o->window[w].from < end)
      end = o->window[w].from;
  rep->checks += 2;
  double first = (double)rep->first_state / o->rate, last = (double)rep->last_state / o->rate;
  if (isfinite(o->crawl_start)) {
    first = rep->first_loaded_t - o->crawl_start;
    last = rep->last_loaded_t - o->crawl_start;
  }
  if (first > slack)
    fail(rep, rep->first_t, 0, "RUNNING only from crawl time %.3f s: the crawl started without it", first);
  if (last < end - slack)
    fail(rep, rep->last_t, 0, "RUNNING only to crawl time %.3f s of %.3f s", last, end);
  for (int w = 0; w < o->nwindows; w++) {
    if (!o->window[w].must_leave)
      continue;
    rep->checks++;
    if (rep->away_in_window[w] == 0)
      fail(rep, rep->last_t, 0, "%s (crawl time %.2f to %.2f s): the daemon never left RUNNING",
           o->window[w].what, o->window[w].from, o->window[w].to);
  }
}

/* The checks over the whole run: setpoint gaps, RUNNING throughout,
 * something judged at all. */
static void judge_run(verifier *v)
{
  rv_report *rep = v->r;
  const rv_options *o = v->o;
  if (v->ngaps > 0) {
    qsort(v->gaps, (size_t)v->ngaps, sizeof(double), cmp_double);
    rep->gap_median = v->gaps[v->ngaps / 2];
  }
  if (o->max_incomplete > 0) {
    rep->checks++;
    if (rep->incomplete_ticks > o->max_incomplete * (double)rep->ticks)
      fail(rep, rep->last_t, 0, "%ld of %ld ticks without every setpoint (at most %.1f %% allowed)",
           rep->incomplete_ticks, rep->ticks, 100 * o->max_incomplete);
  }
  rep->checks++;
  if (rep->gap_max > o->max_gap)
    fail(rep, rep->last_t, rep->gap_worst_motor / 3 + 1,
         "a gap of %.1f ms between two setpoints of joint %d.%d (limit %.1f ms)", rep->gap_max * 1e3,
         rep->gap_worst_motor / 3 + 1, rep->gap_worst_motor % 3 + 1, o->max_gap * 1e3);
  judge_coverage(v);
  rep->checks++;
  if (rep->loaded_ticks == 0)
    fail(rep, rep->last_t, 0, "no tick with forces to check");
  if (!isfinite(rep->min_friction_margin))
    rep->min_friction_margin = 0;
}

static int open_forces_csv(verifier *v, const char *path, char *err, size_t err_len)
{
  if (!path)
    return 0;
  v->csv = fopen(path, "w");
  if (!v->csv) {
    snprintf(err, err_len, "%s: %s", path, strerror(errno));
    return -1;
  }
  fprintf(v->csv, "t,states");
  for (int leg = 1; leg <= HF_LEGS; leg++)
    fprintf(v->csv, ",loaded%d,fx%d,fy%d,fz%d", leg, leg, leg, leg);
  fprintf(v->csv, "\n");
  return 0;
}

int RV_VerifyFile(const char *path, const hf_robot *robot, const jm_map *map,
                  const pc_scenario *sc, const rv_options *o, rv_report *rep, char *err,
                  size_t err_len)
{
  memset(rep, 0, sizeof *rep);
  rep->min_friction_margin = INFINITY;
  rep->first_t = -1;
  rep->first_state = -1;
  rep->states_per_cycle = PC_Period(sc) * o->rate;
  verifier v;
  memset(&v, 0, sizeof v);
  v.rb = robot;
  v.map = map;
  v.sc = sc;
  v.o = o;
  v.r = rep;
  v.force_step = (o->max_force_rate > 0 ? o->max_force_rate : PC_MaxForceRate(sc)) / o->rate;
  cdl_record *recs = NULL;
  size_t nrec = 0;
  int rc = -1;
  if (read_records(path, &recs, &nrec, err, err_len) != 0 ||
      open_forces_csv(&v, o->forces_csv, err, err_len) != 0)
    goto done;
  if (o->answers && (v.nans = RA_Load(o->answers, &v.ans, err, err_len)) < 0)
    goto done;
  rep->answers = v.nans;
  coverage cv;
  find_coverage(map, recs, nrec, &cv);
  if (judge_records(&v, recs, nrec, &cv) != 0) {
    snprintf(err, err_len, "%s: out of memory", path);
    goto done;
  }
  judge_run(&v);
  rc = 0;
done:
  if (v.csv)
    fclose(v.csv);
  free(recs);
  free(v.gaps);
  free(v.scn_q);
  free(v.ans);
  return rc;
}

void RV_Print(const rv_report *r, const hf_robot *robot, FILE *out)
{
  (void)robot;
  const double span = r->last_t > r->first_t ? r->last_t - r->first_t : 0;
  fprintf(out, "verify: what reached the bus\n");
  fprintf(out, "  %-34s %ld (%ld setpoints, %ld enable/disable)\n", "frames of the motors", r->frames,
          r->commands, r->specials);
  fprintf(out, "  %-34s %ld: %ld with forces, %ld damping, %ld enabling, %ld incomplete, over %.2f s\n",
          "ticks", r->ticks, r->loaded_ticks, r->damping_ticks, r->enabling_ticks, r->incomplete_ticks, span);
  if (r->cut_ticks)
    fprintf(out, "  %-34s %ld (partial, at the recording's start or end: not judged)\n",
            "ticks cut by the recording", r->cut_ticks);
  fprintf(out, "  %-34s %.4f N (bound there %.4f N)\n", "max equilibrium error, force", r->max_force_err,
          r->bound_at_max_force);
  fprintf(out, "  %-34s %.4f N m (bound there %.4f N m)\n", "max equilibrium error, moment",
          r->max_moment_err, r->bound_at_max_moment);
  fprintf(out, "  %-34s %.3f\n", "largest error / its bound", r->max_err_over_bound);
  fprintf(out, "  %-34s %.3f N (|f_t| / mu f_z at most %.3f; legs with f_z >= 1 N)\n", "min friction margin",
          r->min_friction_margin, r->max_friction_use);
  fprintf(out, "  %-34s %.3f\n", "max |tau| / tau_max", r->max_tau_ratio);
  fprintf(out, "  %-34s %.3f N at %d switches; within a phase %.3f N (ratio %.2f)\n",
          "max force change per state", r->max_jump_switch, r->switches, r->max_change_within,
          r->max_change_within > 0 ? r->max_jump_switch / r->max_change_within : 0);
  fprintf(out, "  %-34s %.2f (%ld loaded ticks passed, answering %ld states; states %ld to %ld "
          "of the scenario)\n", "gait cycles verified", (double)r->states_verified / r->states_per_cycle,
          r->passed_ticks, r->states_verified, r->first_state, r->last_state);
  if (r->away_ticks)
    fprintf(out, "  %-34s %ld (in the windows the run declared)\n", "ticks out of RUNNING", r->away_ticks);
  if (r->paired_ticks || r->unpaired_ticks)
    fprintf(out, "  %-34s %ld paired with the daemon's answers (of %ld read), %ld unpaired (not "
            "judged); drives' reports at most %.4f rad from the answered state\n",
            "torque-only ticks", r->paired_ticks, r->answers, r->unpaired_ticks, r->max_report_offset);
  if (r->crawl_ticks)
    fprintf(out, "  %-34s %ld of %ld from the enable to the crawl's end (%.1f %%)\n", "ticks judged",
            r->crawl_judged, r->crawl_ticks, 100.0 * (double)r->crawl_judged / (double)r->crawl_ticks);
  fprintf(out, "  %-34s %d to %d\n", "loaded legs per tick", r->min_loaded_legs, r->max_loaded_legs);
  fprintf(out, "  %-34s %ld (1: the daemon answered every state)\n",
          "most input states one tick moved on", r->max_state_skip);
  fprintf(out, "  %-34s median %.2f ms, max %.2f ms (joint %d.%d)\n", "setpoint interval per motor",
          r->gap_median * 1e3, r->gap_max * 1e3, r->gap_worst_motor / 3 + 1, r->gap_worst_motor % 3 + 1);
  fprintf(out, "  %-34s %ld of %ld passed\n", "checks", r->checks - r->failed_checks, r->checks);
  for (int i = 0; i < r->nfailures; i++)
    fprintf(out, "  FAIL %s\n", r->failures[i]);
  if (r->failed_checks > r->nfailures)
    fprintf(out, "  ... and %ld more failures\n", r->failed_checks - r->nfailures);
  fprintf(out, "golden: loaded_ticks %ld\n", r->loaded_ticks);
  fprintf(out, "golden: damping_ticks %ld\n", r->damping_ticks);
  fprintf(out, "golden: incomplete_ticks %ld\n", r->incomplete_ticks);
  fprintf(out, "golden: switches %d\n", r->switches);
  fprintf(out, "golden: max_force_err %.6f\n", r->max_force_err);
  fprintf(out, "golden: max_moment_err %.6f\n", r->max_moment_err);
  fprintf(out, "golden: min_friction_margin %.6f\n", r->min_friction_margin);
  fprintf(out, "golden: max_tau_ratio %.6f\n", r->max_tau_ratio);
  fprintf(out, "golden: max_jump_switch %.6f\n", r->max_jump_switch);
  fprintf(out, "golden: max_change_within %.6f\n", r->max_change_within);
  fprintf(out, "golden: min_loaded_legs %d\n", r->min_loaded_legs);
  fprintf(out, "golden: max_loaded_legs %d\n", r->max_loaded_legs);
  fprintf(out, "golden: states_verified %ld\n", r->states_verified);
  fprintf(out, "golden: away_ticks %ld\n", r->away_ticks);
  fprintf(out, "golden: crawl_ticks %ld\n", r->crawl_ticks);
  fprintf(out, "golden: crawl_judged %ld\n", r->crawl_judged);
  fprintf(out, "golden: failed_checks %ld\n", r->failed_checks);
  fprintf(out, "verify: %s\n", r->failed_checks ? "FAILED" : "all checks passed");
}
