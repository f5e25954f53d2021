/*
 * hexforce-sim: the robot's world for hexforced, in physics (MuJoCo).
 *
 *   drives    it answers on the bus as the joint map's 18 drives
 *             (sim_replay/world/drive_emu.c in its physical mode): each applies
 *             its last command to the simulated joint, as the drive would
 *             (MIT: clamp(Kp (p - q) + Kd (v - qd) + tau_ff); CiA 402: the
 *             target torque), and reports the measured angle, velocity and
 *             torque;
 *   upstream  the gait and the body controller (sim_planner.h) publish the
 *             body state, with the simulated pose as the estimate;
 *   clock     the bus: physics advances one daemon period (in steps of
 *             <= 1 ms) for each complete set of setpoints, then the next
 *             body state goes out; runs do not depend on the machine's speed.
 *             --realtime: the wall clock instead, a period each period.
 *             Until every drive applies torque (bring-up) the robot is held
 *             where it was placed, and its state is published at the rate.
 *
 * The bus: the joint map's interfaces (vcan), or --dry-run-input: the
 * candump lines of `hexforced --dry-run` on stdin (no replies; a native
 * loop without SocketCAN; MIT drives only: a CiA 402 bring-up needs them).
 * CiA 402 drives send their heartbeats at 10 Hz of wall time.
 *
 * Prints the metrics (sim_replay/sim/sim_metrics.h), one "metric" line each.
 * Exit status: 0 run done, 1 the robot fell, 2 usage or set-up error.
 */
#include <errno.h>
#include <lcm/lcm.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cli/cli.h"
#include "cli/clock.h"
#include "config/robot_config.h"
#include "control/kinematics.h"
#include "drivers/candump.h"
#include "hexforce_body_state_t.h"
#include "hexforce_command_t.h"
#include "hexforce_force_distribution_t.h"
#include "hexforce_status_t.h"
#include "sim_replay/world/drive_buses.h"
#include "sim_replay/world/drive_side.h"
#include "sim_replay/world/drive_emu.h"
#include "sim_replay/sim/sim_metrics.h"
#include "sim_replay/sim/sim_planner.h"
#include "sim_replay/sim/sim_scenario.h"
#include "sim_replay/sim/mujoco_world.h"
#include "sim_replay/sim/physics_server.h"


typedef struct {
  const char *config, *lcm_url, *scenario_file, *trace_csv, *model_xml;
  const char *world;           /* the physics at the far end of this world link (NULL: here) */
  const char *serve_world;     /* serve the physics on this socket instead of simulating */
  ssc_scenario scenario;       /* the file's, with the options over it */
  double rate;
  double drive_scale;          /* a defect to inject: every drive applies this x its torque */
  double ground_mu;            /* a defect to inject: the ground's friction (< 0: the config's) */
  int dry_run_input;
  int realtime;                /* physics against the wall clock, not the bus */
  int position_targets;        /* a defect to inject: no foot velocities in the body states */
  /* over the scenario file's, where given (NaN: not given) */
  double duration, settle, slope_deg, slope_heading_deg, load_ramp, ease;
  double disable_at;           /* a defect to inject: the power-down's DISABLE at this time (NAN:
                                * once the body rests after its sit-down) */
  double load_share;           /* a defect to inject: the share of standing up's loading the
                                * load moves over (NAN: the planner's, SPL_SHARE) */
  ssc_push push;               /* --push-at (at < 0: none) */
} options;

static void usage(FILE *f)
{
  fprintf(f,
    "usage: hexforce-sim --config ROBOT.yaml --scenario SCENARIO.yaml [--duration S]\n"
    "         [--settle S] [--push-at T:N] [--slope DEG] [--slope-heading DEG]\n"
    "         [--lcm-url URL] [--rate HZ] [--drive-scale K] [--ground-mu MU] [--load-ramp S]\n"
    "         [--load-share F] [--disable-at S] [--position-targets] [--ease S]\n"
    "         [--trace-csv FILE] [--model-xml FILE]\n"
    "         [--dry-run-input] [--realtime] [--world LINK]\n"
    "       hexforce-sim --serve-world SOCKET\n"
    "  --scenario FILE   the gait, the ground, the pushes and the targets\n"
    "                    (sim_replay/scenarios/sim-*.yaml; docs/physics.md)\n"
    "  --duration S      simulated seconds (the scenario's)\n"
    "  --settle S        metrics judged from this simulated time on (the scenario's)\n"
    "  --push-at T:N     one more push: N newtons to the body's left for 0.2 s at T\n"
    "  --slope DEG       the ground tilted DEG degrees, rising along x ...\n"
    "  --slope-heading DEG  ... or along this world direction (90: along y)\n"
    "  --rate HZ         the daemon's loop rate (its daemon.rate_hz)\n"
    "  --dry-run-input   read hexforced --dry-run's frames on stdin instead of vcan\n"
    "  --realtime        physics against the wall clock, one period each daemon period,\n"
    "                    under the drives' last commands (not clocked by the bus)\n"
    "  --drive-scale K   a defect for negative controls: every drive applies K x the torque\n"
    "                    it was told (a wrong torque constant) (1)\n"
    "  --ground-mu MU    a defect for negative controls: the ground's friction is MU, not\n"
    "                    the configuration's mu\n"
    "  --disable-at S    a defect for negative controls: the power-down's DISABLE at S s, not\n"
    "                    once the body rests after its sit-down\n"
    "  --load-share F    a defect for negative controls: standing up (and sitting down), the\n"
    "                    feet take (give up) the load over this share of the loading phase\n"
    "                    (0.5), e.g. 0.001: in one period\n"
    "  --position-targets  a defect for negative controls: the body states carry no foot\n"
    "                    velocities (position targets only: the swing feet trail theirs)\n"
    "  --ease S          over the scenario's ease: its walks' speed eased in and out over S s\n"
    "                    (0: a step, the paper's crawl's start at full speed, a jolt)\n"
    "  --load-ramp S     over the scenario's load_ramp: after a walk, the landed tripod takes\n"
    "                    its share over S s (0.002: one period, a straight landing)\n"
    "  --world LINK      the physics (MuJoCo) run by hexforce-sim --serve-world at the\n"
    "                    far end of LINK, a Unix socket or a virtio-serial port (the\n"
    "                    guest of tests/vm: its host steps MuJoCo); the rest is here\n"
    "  --serve-world SOCKET  listen on the Unix socket SOCKET and run the physics of\n"
    "                    each hexforce-sim --world that connects, until SIGTERM\n"
    "  --trace-csv FILE  per period: t, body and plan, attitude, each foot's force and mode,\n"
    "                    the body's orientation and the joints (sim_render.py draws them)\n"
    "  --model-xml FILE  write the MuJoCo model (MJCF) built from the configuration\n"
    "  --version, --help\n"
    "Exit status: 0 every target of the scenario met; 1 the robot fell or a target was\n"
    "missed (named on a \"target ... FAIL\" line); 2 usage or set-up error.\n");
}

/* The options over the scenario file's values. Returns 0, or -1 (said). */
static int apply_overrides(const options *o, ssc_scenario *sc)
{
  if (!isnan(o->duration)) sc->duration = o->duration;
  if (!isnan(o->settle)) sc->settle = o->settle;
  if (!isnan(o->slope_deg)) sc->slope = o->slope_deg * HF_PI / 180.0;
  if (!isnan(o->slope_heading_deg)) sc->slope_heading = o->slope_heading_deg * HF_PI / 180.0;
  if (!isnan(o->load_ramp)) sc->load_ramp = o->load_ramp;
  if (!isnan(o->ease)) sc->ease = o->ease;
  if (o->push.at >= 0) {
    if (sc->pushes == SSC_MAX_PUSHES) {
      fprintf(stderr, "hexforce-sim: --push-at: the scenario has %d pushes already, the most there may be\n",
              SSC_MAX_PUSHES);
      return -1;
    }
    sc->push[sc->pushes++] = o->push;
  }
  return 0;
}

static int parse_push(void *opts, const char *v)
{
  options *o = opts;
  ssc_push p = {.direction = HF_PI / 2, .length = 0.2};
  char end;
  if (sscanf(v, "%lf:%lf%c", &p.at, &p.force, &end) != 2 || !(p.at >= 0) || !isfinite(p.force))
    return -1;
  o->push = p;
  return 0;
}

#define STR(n, f) {.name = n, .kind = CLI_STRING, .offset = offsetof(options, f)}
#define NUMBER(n, f, lo, hi, what) {.name = n, .kind = CLI_DOUBLE, .offset = offsetof(options, f), \
                                    .min = lo, .max = hi, .expect = what}
static const cli_option OPTIONS[] = {
    STR("config", config), STR("lcm-url", lcm_url), STR("scenario", scenario_file),
    STR("trace-csv", trace_csv), STR("model-xml", model_xml), STR("world", world),
    STR("serve-world", serve_world),
    NUMBER("duration", duration, 0.01, 3600, "seconds, 0.01 to 3600"),
    NUMBER("rate", rate, 10, 2000, "10..2000 Hz"),
    NUMBER("settle", settle, 0, 3600, "seconds, 0 to 3600"),
    NUMBER("slope", slope_deg, 0, 45, "degrees, 0 to 45"),
    NUMBER("slope-heading", slope_heading_deg, -360, 360, "degrees, -360 to 360"),
    NUMBER("drive-scale", drive_scale, 0, 10, "a factor, 0 to 10"),
    NUMBER("load-ramp", load_ramp, 0.002, 60, "seconds, 0.002 to 60"),
    NUMBER("ease", ease, 0, 60, "seconds, 0 to 60"),
    NUMBER("load-share", load_share, 0.0001, 0.99, "a share, 0.0001 to 0.99"),
    NUMBER("disable-at", disable_at, 0.001, 3600, "seconds, 0.001 to 3600"),
    NUMBER("ground-mu", ground_mu, 0, 10, "a friction coefficient, 0 to 10"),
    {.name = "push-at", .kind = CLI_CUSTOM, .parse = parse_push, .expect = "T:NEWTONS"},
    {.name = "dry-run-input", .kind = CLI_FLAG, .offset = offsetof(options, dry_run_input)},
    {.name = "realtime", .kind = CLI_FLAG, .offset = offsetof(options, realtime)},
    {.name = "position-targets", .kind = CLI_FLAG, .offset = offsetof(options, position_targets)},
};
#undef STR
#undef NUMBER
static const cli_spec SPEC = CLI_SPEC("hexforce-sim", usage, OPTIONS);

/* Parses argv into *o and loads the scenario. Returns -1 to go on, else
 * the exit status (0 after --help or --version, 2 on a usage error, said). */
static int parse(int argc, char **argv, options *o)
{
  memset(o, 0, sizeof *o);
  o->lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  o->drive_scale = 1.0;
  o->ground_mu = -1;
  o->duration = o->settle = o->slope_deg = o->slope_heading_deg = o->load_ramp = o->ease = o->load_share =
      o->disable_at = NAN;
  o->push.at = -1;
  const int first = CLI_Parse(&SPEC, argc, argv, o);
  if (first <= 0) return first == 0 ? 0 : 2;
  if (first < argc) return CLI_Fail(&SPEC, "unexpected argument '%s'", argv[first]);
  if (o->serve_world) {
    const int alone = argc == 2 || (argc == 3 && strcmp(argv[1], "--serve-world") == 0);
    if (!alone) return CLI_Fail(&SPEC, "--serve-world SOCKET takes no other option");
    return -1;
  }
  if (!o->config || !o->scenario_file)
    return CLI_Fail(&SPEC, "--config ROBOT.yaml and --scenario SCENARIO.yaml are needed");
  char err[512];
  SSC_Defaults(&o->scenario);
  if (SSC_Load(o->scenario_file, &o->scenario, err, sizeof err) != 0) {
    fprintf(stderr, "hexforce-sim: %s\n", err);
    if (!strchr(o->scenario_file, '/') && !strstr(o->scenario_file, ".yaml"))
      fprintf(stderr, "hexforce-sim: --scenario takes a file: sim_replay/scenarios/sim-%s.yaml?\n",
              o->scenario_file);
    return 2;
  }
  return apply_overrides(o, &o->scenario) == 0 ? -1 : 2;
}

/* What the daemon says on LCM. */
typedef struct {
  double forces[HF_LEGS][3];   /* the last HEXFORCE_FORCES, body frame */
  int have_forces;
  int64_t forces_seq;          /* ... and the body state it answered (-1 none) */
  int state, have_status, running_seen;
  long not_running_after;      /* status messages not RUNNING once it was (before a planned DISABLE) */
  int disable_sent;            /* the power-down's DISABLE published (status after it: expected) */
  int idle_after_disable;      /* ... and the daemon said IDLE after it */
  int64_t overruns;
  char reason[256];
} daemon_view;

static void on_forces(const lcm_recv_buf_t *rb, const char *ch, const hexforce_force_distribution_t *m,
                      void *user)
{
  (void)rb; (void)ch;
  daemon_view *v = user;
  memcpy(v->forces, m->forces, sizeof v->forces);
  v->have_forces = m->status == 0;
  v->forces_seq = m->body_seq;
}

static void on_status(const lcm_recv_buf_t *rb, const char *ch, const hexforce_status_t *m, void *user)
{
  (void)rb; (void)ch;
  daemon_view *v = user;
  v->state = m->state;
  v->have_status = 1;
  v->overruns = m->overruns;
  if (m->state == HEXFORCE_STATUS_T_RUNNING)
    v->running_seen = 1;
  else if (v->disable_sent && v->running_seen && m->state == HEXFORCE_STATUS_T_IDLE)
    v->idle_after_disable = 1;   /* the power-down obeyed */
  else if (v->running_seen)
    v->not_running_after++;      /* SAFE or ESTOP, even after the DISABLE */
  snprintf(v->reason, sizeof v->reason, "%s", m->reason);
}

/* Everything one run keeps. */
typedef struct {
  const options *o;
  hf_config cfg;
  mujoco_world *world;
  demu drives;
  drive_buses buses;
  int have_buses;
  lcm_t *lcm;
  double disable_at;           /* s: the power-down's DISABLE (0: none) */
  hexforce_force_distribution_t_subscription_t *forces_sub;
  hexforce_status_t_subscription_t *status_sub;
  daemon_view daemon;
  spl_plan plan;
  spl_liftoffs lift;   /* where each swing began */
  smt_metrics metrics;
  double period;
  int substeps;
  int64_t seq;
  long steps;
  double next_hold;            /* wall time of the next held-state publication */
  long unanswered;             /* sets of setpoints discarded waiting for the daemon's
                                * answer to the last state (in a row) */
  long stepped_unanswered;     /* periods stepped without it (the daemon stopped answering) */
  int pending;                 /* a complete set waits for the daemon's answer to the last state */
  double next_step;            /* --realtime: the wall time of the next period */
  drive_side drive_side;       /* the drives served on the buses (sim_replay/world/drive_side.h) */
  long late;                   /* --realtime: periods stepped more than one period late */
  int world_failed;            /* --world: the link failed (SW_Error says why) */
  double swing_error[HF_LEGS]; /* m: each swing foot's distance from its target, last period */
  int was_swing[HF_LEGS], touched[HF_LEGS], airborne[HF_LEGS];
  FILE *trace;
} sim;

/* A remote world's link failed: said once, and the run ends (exit 2). */
static void world_failed(sim *s)
{
  if (!s->world_failed)
    fprintf(stderr, "hexforce-sim: --world %s: %s\n", s->o->world, SW_Error(s->world));
  s->world_failed = 1;
  CLI_stop = 1;
}

/* The start pose: the gait's at its start, joints from the IK. */
static void place(sim *s)
{
  spl_desired d;
  SPL_Desired(&s->plan, &s->cfg.robot, 0.0, &d);
  /* the feet where the plan puts them on the ground, in the body frame */
  double feet[HF_LEGS][3];
  const double c = cos(d.heading), sn = sin(d.heading);
  for (int j = 0; j < HF_LEGS; j++) {
    const double dx = d.gait.feet_world[j][0] - d.pos[0], dy = d.gait.feet_world[j][1] - d.pos[1];
    feet[j][0] = c * dx + sn * dy;
    feet[j][1] = -sn * dx + c * dy;
    feet[j][2] = d.gait.feet_world[j][2] - d.pos[2];
  }
  double q[HF_LEGS][HF_JOINTS], jac[HF_LEGS][3][HF_JOINTS];
  kin_status ks[HF_LEGS];
  int bad[HF_LEGS];
  KIN_InverseAll(&s->cfg.robot, (const double(*)[3])feet, q, jac, ks, bad);
  if (SW_Place(s->world, d.pos, d.heading, (const double(*)[HF_JOINTS])q) != 0)
    world_failed(s);
  double qd[HF_LEGS][HF_JOINTS] = {{0}};
  for (int m = 0; m < JM_MOTORS; m++)
    DEMU_SetMeasured(&s->drives, m, q[m / 3][m % 3], qd[m / 3][m % 3], 0.0);
}

static void measure(const sim *s, spl_measured *me)
{
  double force[HF_LEGS][3];
  me->t = SW_Time(s->world);
  SW_Body(s->world, me->pos, me->quat, me->vel, me->omega);
  SW_Feet(s->world, me->feet, force);
}

/* The power-down: once the body rests after its sit-down (or at
 * --disable-at, a defect), one DISABLE (obeyed unsigned: lcmtypes/
 * command_t.lcm), as an operator's tool would send it. */
static void power_down(sim *s, double t)
{
  /* again every period until the daemon says IDLE (it is idempotent; LCM
   * is UDP) */
  if (s->daemon.idle_after_disable || !(s->disable_at > 0.0) || t < s->disable_at)
    return;
  hexforce_command_t c = {.utime = (int64_t)llround(t * 1e6), .command = HEXFORCE_COMMAND_T_DISABLE,
                          .reason = (char *)"hexforce-sim: power-down, the body resting", .counter = 0,
                          .value = 0.0};
  uint8_t buf[256];
  const int n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
  if (n > 0 && lcm_publish(s->lcm, "HEXFORCE_COMMAND", buf, (unsigned)n) == 0 && !s->daemon.disable_sent) {
    s->daemon.disable_sent = 1;
    printf("hexforce-sim: t = %.3f s: DISABLE sent (power-down)\n", t);
  }
}

static void publish_state(sim *s)
{
  spl_measured me;
  measure(s, &me);
  power_down(s, me.t);
  hexforce_body_state_t msg;
  spl_desired d;
  SPL_BodyState(&s->plan, &s->cfg.robot, &me, ++s->seq, &s->lift, &msg, &d);
  if (s->o->position_targets)
    memset(msg.foot_velocity, 0, sizeof msg.foot_velocity);
  uint8_t buf[2048];
  const int n = hexforce_body_state_t_encode(buf, 0, sizeof buf, &msg);
  if (n > 0)
    lcm_publish(s->lcm, "HEXFORCE_BODY_STATE", buf, (unsigned)n);
}

/* Every drive applies torque: the robot leaves its stand. */
static int drives_active(const sim *s)
{
  for (int m = 0; m < JM_MOTORS; m++)
    if (!DEMU_Applying(&s->drives, m))
      return 0;
  return 1;
}

/* One row of --trace-csv: commanded forces (body frame, the daemon's
 * last HEXFORCE_FORCES) turned into the world beside the measured ones. */
static void trace_row(FILE *f, const spl_measured *me, const spl_desired *d, const double feet[HF_LEGS][3],
                      const double contact[HF_LEGS][3], const daemon_view *dv,
                      const double joints[HF_LEGS][HF_JOINTS])
{
  const double *q = me->quat;
  const double roll = atan2(2 * (q[0] * q[1] + q[2] * q[3]), 1 - 2 * (q[1] * q[1] + q[2] * q[2]));
  const double pitch = asin(fmax(-1.0, fmin(1.0, 2 * (q[0] * q[2] - q[3] * q[1]))));
  fprintf(f, "%.4f,%.7f,%.7f,%.7f,%.7f,%.7f,%.7f,%.4f,%.4f", me->t, me->pos[0], me->pos[1], me->pos[2],
          d->pos[0], d->pos[1], d->pos[2], roll * 180 / HF_PI, pitch * 180 / HF_PI);
  double R[3][3];
  SPL_QuatToMatrix(q, R);
  for (int j = 0; j < HF_LEGS; j++) {
    fprintf(f, ",%d,%.5f,%.5f,%.5f,%.2f,%.2f,%.2f", (int)d->gait.problem.mode[j], feet[j][0], feet[j][1],
            feet[j][2], contact[j][0], contact[j][1], contact[j][2]);
    for (int k = 0; k < 3; k++) {
      const double *c = dv->forces[j];
      fprintf(f, ",%.2f", dv->have_forces ? R[k][0] * c[0] + R[k][1] * c[1] + R[k][2] * c[2] : NAN);
    }
  }
  fprintf(f, ",%.6f,%.6f,%.6f,%.6f", q[0], q[1], q[2], q[3]);
  for (int m = 0; m < JM_MOTORS; m++)
    fprintf(f, ",%.5f", joints[m / 3][m % 3]);
  fputc('\n', f);
}

/* The scenario's pushes at t: world frame, their direction from the body's heading. */
static void push_force(const sim *s, double t, double f[3])
{
  f[0] = f[1] = f[2] = 0.0;
  const ssc_scenario *sc = &s->o->scenario;
  for (int i = 0; i < sc->pushes; i++) {
    const ssc_push *p = &sc->push[i];
    if (t < p->at || t >= p->at + p->length)
      continue;
    double pos[3], quat[4], vel[3], omega[3], R[3][3];
    SW_Body(s->world, pos, quat, vel, omega);
    SPL_QuatToMatrix(quat, R);
    const double heading = atan2(R[1][0], R[0][0]) + p->direction;
    f[0] += p->force * cos(heading);
    f[1] += p->force * sin(heading);
  }
}

/* Each swing foot against its target at the scheduled touchdown: the
 * first period its target reaches the ground (the plan then sets it down
 * into the ground, and the ground stops it there), or its last swing
 * period if the target never does. On the period a leg lands, that error
 * to the metrics (issue 30 asks it within 0.5 mm). */
static void track_landings(sim *s, const spl_measured *me, const spl_desired *d)
{
  for (int j = 0; j < HF_LEGS; j++) {
    if (d->gait.problem.mode[j] == HF_MODE_SWING) {
      double t[3];
      memcpy(t, d->gait.feet_world[j], sizeof t);
      const double floor = SPL_Ground(&s->plan, t[0], t[1]) + s->plan.lift;
      const int down = t[2] <= floor;
      t[2] = fmax(t[2], floor);
      if (!s->touched[j])
        s->swing_error[j] = sqrt(pow(me->feet[j][0] - t[0], 2) + pow(me->feet[j][1] - t[1], 2) +
                                 pow(me->feet[j][2] - t[2], 2));
      s->touched[j] |= down && s->airborne[j];   /* down again after it was up: not its lift-off */
      s->airborne[j] |= !down;
      s->was_swing[j] = 1;
    } else if (s->was_swing[j]) {
      SMT_Landing(&s->metrics, j, me->t, s->swing_error[j]);
      s->was_swing[j] = s->touched[j] = s->airborne[j] = 0;
    }
  }
}

/* One daemon period of physics under the drives' torques. */
static void step_period(sim *s)
{
  double tau[HF_LEGS][HF_JOINTS];
  for (int k = 0; k < s->substeps; k++) {
    double q[HF_LEGS][HF_JOINTS], qd[HF_LEGS][HF_JOINTS];
    SW_Joints(s->world, q, qd);
    for (int m = 0; m < JM_MOTORS; m++)
      tau[m / 3][m % 3] = s->o->drive_scale *
                          DEMU_JointTorque(&s->drives, m, q[m / 3][m % 3], qd[m / 3][m % 3]);
    double push[3];
    push_force(s, SW_Time(s->world), push);
    SW_Push(s->world, push);
    if (SW_Step(s->world, (const double(*)[HF_JOINTS])tau) != 0) {
      world_failed(s);
      return;
    }
  }
  double q[HF_LEGS][HF_JOINTS], qd[HF_LEGS][HF_JOINTS];
  SW_Joints(s->world, q, qd);
  for (int m = 0; m < JM_MOTORS; m++)
    DEMU_SetMeasured(&s->drives, m, q[m / 3][m % 3], qd[m / 3][m % 3], tau[m / 3][m % 3]);
  spl_measured me;
  measure(s, &me);
  spl_desired d;
  SPL_Desired(&s->plan, &s->cfg.robot, me.t, &d);
  double feet[HF_LEGS][3], contact[HF_LEGS][3], slip[HF_LEGS][3];
  SW_Feet(s->world, feet, contact);
  SW_FootSlip(s->world, slip);
  SMT_Sample(&s->metrics, &s->cfg.robot, &me, &d, (const double(*)[3])contact,
             (const double(*)[3])slip, s->period,
             s->daemon.have_forces ? (const double(*)[3])s->daemon.forces : NULL,
             (const double(*)[HF_JOINTS])tau);
  track_landings(s, &me, &d);
  if (s->trace)
    trace_row(s->trace, &me, &d, (const double(*)[3])feet, (const double(*)[3])contact, &s->daemon,
              (const double(*)[HF_JOINTS])q);
  char what[128];
  if (!s->metrics.fallen && SW_BodyTouches(s->world, what, sizeof what)) {
    s->metrics.fallen = 1;
    s->metrics.fall_t = me.t;
    printf("hexforce-sim: fell at t = %.3f s: the %s touches the ground\n", me.t, what);
  }
  s->steps++;
}

/* Sets of setpoints discarded while waiting for the daemon to answer the
 * last state, before the period is stepped anyway (a daemon in SAFE answers
 * nothing new). */
#define MAX_UNANSWERED 50

/* The period under the last set of setpoints, then the next state. */
static void advance(sim *s)
{
  s->unanswered = 0;
  s->pending = 0;
  step_period(s);
  publish_state(s);
}

/* The drives have taken a frame of the daemon's: a period, once every
 * drive has its command of it. */
static void drives_heard(sim *s)
{
  if (!DEMU_AllCommanded(&s->drives))
    return;
  DEMU_ClearCommanded(&s->drives);
  if (!drives_active(s) || s->o->realtime)
    return;   /* still on its stand: the held state goes out at the rate; or the wall is the clock */
  /* lockstep on the daemon's answer: a set is this period's once its
   * HEXFORCE_FORCES says it answered the last state; that message follows
   * its tick's frames, so the set waits for it (wait_and_serve), and a
   * later set of the same state replaces it */
  if (s->steps > 0 && s->daemon.forces_seq < s->seq && s->unanswered < MAX_UNANSWERED) {
    s->unanswered++;
    s->pending = 1;
    return;
  }
  if (s->unanswered >= MAX_UNANSWERED)
    s->stepped_unanswered++;
  advance(s);
}

/* On the bus: drive_side has handed the frame to the drives and sends
 * their answers. */
static void answered(void *ctx, int b)
{
  (void)b;
  drives_heard(ctx);
}

/* One candump line of hexforced --dry-run. */
static void dry_run_line(sim *s, const char *line)
{
  cdl_record r;
  char why[128];
  if (line[0] == '(' && CDL_Parse(line, &r, why, sizeof why) == 0) {
    const int bus = JM_FindBus(&s->cfg.map, r.ifname);
    hf_can_frame out[CANT_MAX_BATCH];   /* on a pipe the answers go nowhere */
    if (bus >= 0) {
      DEMU_Receive(&s->drives, bus, &r.frame, out, CANT_MAX_BATCH);
      drives_heard(s);
    }
  }
}

/* What stdin has, every whole line of it: a tick's 18 lines come at once,
 * and stdio's buffer would hide the rest of them from poll. */
static void read_stdin(sim *s)
{
  static char buf[1 << 16];
  static size_t len;
  const ssize_t got = read(STDIN_FILENO, buf + len, sizeof buf - 1 - len);
  if (got <= 0) {
    if (got == 0 || (errno != EINTR && errno != EAGAIN))
      CLI_stop = 1;   /* the daemon ended */
    return;
  }
  len += (size_t)got;
  buf[len] = '\0';
  char *line = buf, *nl;
  while ((nl = strchr(line, '\n')) != NULL) {
    *nl = '\0';
    dry_run_line(s, line);
    line = nl + 1;
  }
  len -= (size_t)(line - buf);
  memmove(buf, line, len);
  if (len == sizeof buf - 1)
    len = 0;   /* a line longer than the buffer is not a candump line */
}

/* --model-xml: the MJCF the world is built from. Returns 0 or -1 (said). */
static int write_model(const char *path, const hf_robot *robot, const smd_params *mp)
{
  static char xml[1 << 16];
  const int n = SMD_Write(robot, mp, xml, sizeof xml);
  FILE *f = n > 0 && n < (int)sizeof xml ? fopen(path, "w") : NULL;
  if (!f) {
    fprintf(stderr, "hexforce-sim: --model-xml %s: %s\n", path, n > 0 ? strerror(errno) : "no model");
    return -1;
  }
  const int short_write = fwrite(xml, 1, (size_t)n, f) != (size_t)n;
  if (fclose(f) != 0 || short_write) {
    fprintf(stderr, "hexforce-sim: --model-xml %s: %s\n", path, strerror(errno));
    return -1;
  }
  return 0;
}

/* The planner above the daemon, for the scenario. */
static int plan(sim *s, const smd_params *mp)
{
  const ssc_scenario *sc = &s->o->scenario;
  SPL_Defaults(&s->plan, mp->total_mass, s->cfg.robot.gravity, mp->foot_radius, s->cfg.robot.mu);
  SPL_InitLiftoffs(&s->lift);
  s->plan.warmup = sc->warmup;
  s->plan.slope = sc->slope;
  s->plan.slope_heading = sc->slope_heading;
  /* a robot's planner: the feet lift off and land at rest, and are set
   * down: the target dips 2 mm into the ground, so that the foot is on it
   * whatever its lag, and comes back to 0.3 mm when the stance begins, a
   * press of about 0.7 N a foot the switch lets go (held at 3 mm: 3.4 N a
   * foot let go at every landing, a jolt of 0.34 m/s^2 on the body; to the
   * ground's level only, a foot sometimes met the ground a period late:
   * docs/physics.md) */
  s->plan.gait.smooth_swing = 1;
  s->plan.gait.touchdown_depth = 0.002;
  s->plan.gait.touchdown_rest = 0.0003;
  s->plan.gait.stand = sc->gait == SSC_STAND;
  if (sc->reach > 0)
    s->plan.gait.reach = sc->reach;
  if (sc->gait == SSC_TRANSITIONS &&
      SPL_SetWalks(&s->plan, sc->walks, sc->walk_cycles, sc->ease, sc->pause) != 0) {
    fprintf(stderr, "hexforce-sim: %s: %d walks of %g cycles eased over %g s do not fit (at most %d "
            "walks; ease at most half a walk)\n", s->o->scenario_file, sc->walks, sc->walk_cycles, sc->ease,
            PC_MAX_WALKS);
    return -1;
  }
  if (sc->gait == SSC_TRANSITIONS && !(sc->load_ramp < sc->pause)) {
    fprintf(stderr, "hexforce-sim: %s: load_ramp %g s must end within the pause of %g s\n",
            s->o->scenario_file, sc->load_ramp, sc->pause);
    return -1;
  }
  s->plan.load_ramp = sc->load_ramp;
  /* a session: on the belly to standing, the plan, and down again (on
   * level ground: the belly is a level box; not before the paper's crawl,
   * which starts at its speed) */
  if ((sc->stand_up > 0 || sc->sit_down > 0) && (sc->slope > 0 || sc->gait == SSC_CRAWL)) {
    fprintf(stderr, "hexforce-sim: %s: standing up and sitting down need level ground and gait stand or "
            "transitions\n", s->o->scenario_file);
    return -1;
  }
  s->plan.stand_up = sc->stand_up;
  if (!isnan(s->o->load_share))
    s->plan.load_share = s->o->load_share;
  s->plan.rest_height = mp->belly_depth;
  if (sc->sit_down > 0) {
    const double inner = SPL_Length(&s->plan);   /* 0: an endless stand, ended by the duration */
    const double end = sc->duration > 0 ? sc->duration : inner + sc->sit_down + SPL_REST_AFTER;
    const double at = sc->gait == SSC_STAND ? end - sc->sit_down - SPL_REST_AFTER : inner;
    if (!(at >= sc->stand_up + sc->warmup) || at + sc->sit_down + SPL_REST_AFTER > end + 1e-9) {
      fprintf(stderr, "hexforce-sim: %s: a sit-down of %g s does not fit after the plan (it needs gait stand "
              "or transitions, and the duration for the stand-up, the warmup, the plan, the sit-down and "
              "%g s resting)\n", s->o->scenario_file, sc->sit_down, SPL_REST_AFTER);
      return -1;
    }
    s->plan.sit_down = sc->sit_down;
    s->plan.sit_down_at = at;
    s->disable_at = at + sc->sit_down + 0.5 * SPL_REST_AFTER;   /* resting, legs out */
  }
  if (!isnan(s->o->disable_at))
    s->disable_at = s->o->disable_at;
  return 0;
}

static int open_sim(sim *s, const options *o)
{
  char err[512];
  memset(s, 0, sizeof *s);
  s->o = o;
  s->daemon.forces_seq = -1;
  if (RCFG_LoadConfig(o->config, &s->cfg, err, sizeof err) != 0) {
    fprintf(stderr, "hexforce-sim: %s\n", err);
    return 2;
  }
  if (!s->cfg.have_joint_map) {
    fprintf(stderr, "hexforce-sim: %s: joints: missing: the drives are the joint map's\n", o->config);
    return 2;
  }
  for (int m = 0; o->dry_run_input && m < JM_MOTORS; m++)
    if (s->cfg.map.motors[m].driver->torque_only) {
      /* hexforced --dry-run expects no replies: a bring-up over SDO cannot run */
      fprintf(stderr, "hexforce-sim: %s: joint %d.%d is a %s drive: its bring-up needs the drives' "
              "replies, which --dry-run-input has not: run it on vcan\n", o->config, m / 3 + 1, m % 3 + 1,
              s->cfg.map.motors[m].driver->name);
      return 2;
    }
  const ssc_scenario *sc = &o->scenario;
  if (sc->mu > 0.0 && fabs(sc->mu - s->cfg.robot.mu) > 1e-9) {
    /* a ground the daemon misjudges is a defect to inject (--ground-mu),
     * never a scenario's silent premise */
    fprintf(stderr, "hexforce-sim: the scenario's ground has mu %g, but %s says contact.mu %g: give the "
            "daemon the ground's friction (sim-on-pipe, sim-on-vcan and test_physics set it from the "
            "scenario)\n", sc->mu, o->config, s->cfg.robot.mu);
    return 2;
  }
  smd_params mp;
  SMD_Defaults(&s->cfg.robot, &mp);
  mp.slope = sc->slope;
  mp.slope_heading = sc->slope_heading;
  if (o->ground_mu >= 0)
    mp.ground_mu = o->ground_mu;
  if (o->model_xml && write_model(o->model_xml, &s->cfg.robot, &mp) != 0)
    return 2;
  s->world = o->world ? SW_Connect(o->world, &s->cfg.robot, &mp, err, sizeof err)
                      : SW_Create(&s->cfg.robot, &mp, err, sizeof err);
  if (!s->world) {
    fprintf(stderr, "hexforce-sim: %s\n", err);
    return 2;
  }
  if (DEMU_Init(&s->drives, &s->cfg.map) != 0) {
    fprintf(stderr, "hexforce-sim: a joint's protocol has no drive emulation\n");
    return 2;
  }
  if (plan(s, &mp) != 0)
    return 2;
  s->period = 1.0 / (o->rate > 0 ? o->rate : s->cfg.daemon.rate_hz);
  s->substeps = (int)ceil(s->period / SW_Timestep(s->world) - 1e-9);
  SMT_Init(&s->metrics, sc->settle);
  for (int i = 0; i < sc->pushes; i++)
    SMT_AddPush(&s->metrics, sc->push[i].at, sc->push[i].length);
  place(s);
  if (o->trace_csv) {
    s->trace = fopen(o->trace_csv, "w");
    if (!s->trace) {
      fprintf(stderr, "hexforce-sim: %s: %s\n", o->trace_csv, strerror(errno));
      return 2;
    }
    fprintf(s->trace, "t,x,y,z,x_des,y_des,z_des,roll_deg,pitch_deg");
    for (int j = 1; j <= HF_LEGS; j++)
      fprintf(s->trace, ",mode%d,foot%d_x,foot%d_y,foot%d_z,f%d_x,f%d_y,f%d_z,cmd%d_x,cmd%d_y,cmd%d_z",
              j, j, j, j, j, j, j, j, j, j);
    fprintf(s->trace, ",qw,qx,qy,qz");   /* the pose, for sim_render.py: orientation and joints */
    for (int m = 0; m < JM_MOTORS; m++)
      fprintf(s->trace, ",q%d%d", m / 3 + 1, m % 3 + 1);
    fputc('\n', s->trace);
  }
  s->lcm = lcm_create(o->lcm_url);
  if (!s->lcm) {
    fprintf(stderr, "hexforce-sim: LCM: cannot open '%s'\n", o->lcm_url);
    return 2;
  }
  s->forces_sub = hexforce_force_distribution_t_subscribe(s->lcm, "HEXFORCE_FORCES", on_forces, &s->daemon);
  s->status_sub = hexforce_status_t_subscribe(s->lcm, "HEXFORCE_STATUS", on_status, &s->daemon);
  if (!o->dry_run_input) {
    if (BUS_Open(&s->buses, &s->cfg.map, err, sizeof err) != 0) {
      fprintf(stderr, "hexforce-sim: %s\n", err);
      return 2;
    }
    s->have_buses = 1;
    const dsd_hooks hooks = {.ctx = s, .on_heard = NULL, .on_answered = answered, .on_sent = NULL};
    DSD_Init(&s->drive_side, &s->buses, &s->drives, 1, &hooks);
  }
  return 0;
}

/* Waits for the bus, stdin or LCM; publishes the held state while the
 * robot is on its stand. */
static void wait_and_serve(sim *s)
{
  int fds[2], nfd = 0;
  fds[nfd++] = lcm_get_fileno(s->lcm);
  if (s->o->dry_run_input)
    fds[nfd++] = STDIN_FILENO;
  double wait = s->period + 0.001;
  if (s->o->realtime && s->steps > 0) {
    const double left = s->next_step - CLK_MonoS();
    wait = left > 0 ? left : 0;
  }
  drive_side none = {0};   /* the dry-run pipe: no buses */
  const long steps_before = s->steps;
  const unsigned ready = DSD_Wait(s->have_buses ? &s->drive_side : &none, fds, nfd, wait);
  if (ready & 1u)
    lcm_handle(s->lcm);
  if (ready & 2u)
    read_stdin(s);
  if (s->pending && s->daemon.forces_seq >= s->seq)
    advance(s);
  /* powered down (IDLE after the DISABLE): the drives are off and the
   * daemon sends no periods to step by; the world goes on at the rate,
   * the robot resting */
  if (s->daemon.idle_after_disable && s->steps == steps_before && !s->o->realtime)
    advance(s);
  const double now = CLK_MonoS();
  /* the buses kept (a bus that went down reopened) and the drives'
   * heartbeats, by the wall clock as a drive's: the daemon's heartbeat
   * timeout is wall time */
  if (s->have_buses)
    DSD_Maintain(&s->drive_side, now);
  if (s->o->realtime && (drives_active(s) || s->daemon.idle_after_disable) && now >= s->next_step) {
    /* the wall is the clock: a period now, under whatever the drives were
     * last told; a period more than one late is counted, not caught up */
    if (s->steps > 0 && now - s->next_step > s->period)
      s->late++;
    s->next_step = (s->steps > 0 && now - s->next_step <= s->period ? s->next_step : now) + s->period;
    advance(s);
  }
  if (s->steps == 0 && now >= s->next_hold) {
    s->next_hold = now + s->period;
    publish_state(s);
  }
}

/* The run's end: what the daemon said, every metric, the targets.
 * Returns the exit status. */
static int report(const sim *s)
{
  if (s->world_failed)
    return 2;
  const options *o = s->o;
  printf("hexforce-sim: %s (%s): %.3f s simulated in %ld periods (%ld without the daemon's answer to "
         "the last state); daemon %s (%s), %ld status messages not RUNNING after RUNNING, %lld "
         "overruns\n", o->scenario.name, SSC_GaitName(o->scenario.gait), SW_Time(s->world), s->steps,
         s->stepped_unanswered,
         !s->daemon.have_status ? "silent" : s->daemon.state == 1 ? "RUNNING" : "not RUNNING",
         s->daemon.reason, s->daemon.not_running_after, (long long)s->daemon.overruns);
  smt_value v[SMT_MAX_VALUES + 4];
  int n = SMT_Values(&s->metrics, v);
  v[n++] = (smt_value){"simulated", SW_Time(s->world), "s", 0, -1};
  /* RUNNING to the end, or to the power-down's DISABLE (then IDLE: daemon_disabled) */
  v[n++] = (smt_value){"daemon_running",
                       s->daemon.have_status && (s->daemon.state == 1 || s->daemon.idle_after_disable), "", 0, -1};
  v[n++] = (smt_value){"daemon_not_running", (double)s->daemon.not_running_after, "status-messages", 0, -1};
  v[n++] = (smt_value){"daemon_disabled", (double)s->daemon.idle_after_disable, "", 0, -1};
  v[n++] = (smt_value){"realtime_late", (double)s->late, "periods", 0, -1};
  SMT_PrintValues(v, n, stdout);
  SMT_PrintSwitches(&s->metrics, stdout);
  const int missed = SSC_Judge(&o->scenario, v, n, stdout);
  printf("hexforce-sim: %s: %d of %d targets met%s\n", o->scenario.name, o->scenario.targets - missed,
         o->scenario.targets, s->metrics.fallen ? "; the robot fell" : "");
  return s->metrics.fallen || missed ? 1 : 0;
}

/* hexforce-sim --serve-world: the physics for the far ends of world links. */
static int serve_world(const char *path)
{
  CLI_CatchStopSignals(1);
  char err[256];
  const int fd = WS_Listen(path, err, sizeof err);
  if (fd < 0) {
    fprintf(stderr, "hexforce-sim: --serve-world %s\n", err);
    return 2;
  }
  fprintf(stderr, "hexforce-sim: serving the physics on %s\n", path);
  const int r = WS_ServeListener(fd, &CLI_stop);
  close(fd);
  unlink(path);
  return r == 0 ? 0 : 2;
}

int main(int argc, char **argv)
{
  options o;
  /* a world link closed by its far end is an error to report, not a death */
  signal(SIGPIPE, SIG_IGN);
  const int prc = parse(argc, argv, &o);
  if (prc >= 0)
    return prc;
  if (o.serve_world)
    return serve_world(o.serve_world);
  static sim s;
  int rc = open_sim(&s, &o);
  if (rc == 0) {
    CLI_CatchStopSignals(1);
    /* a scenario without a duration: its plan's length (transitions), else 10 s */
    const double duration = o.scenario.duration > 0 ? o.scenario.duration
                            : SPL_Length(&s.plan) > 0 ? SPL_Length(&s.plan) : 10.0;
    while (!CLI_stop && SW_Time(s.world) < duration - 1e-9 && !s.metrics.fallen)
      wait_and_serve(&s);
    rc = report(&s);
  }
  if (s.trace)
    fclose(s.trace);
  if (s.have_buses)
    BUS_Close(&s.buses, stdout);
  if (s.forces_sub)
    hexforce_force_distribution_t_unsubscribe(s.lcm, s.forces_sub);
  if (s.status_sub)
    hexforce_status_t_unsubscribe(s.lcm, s.status_sub);
  if (s.lcm)
    lcm_destroy(s.lcm);
  SW_Destroy(s.world);
  return rc;
}
