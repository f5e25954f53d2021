/*
 * hexforce-motor: bring-up tool for one motor or all of them, through the
 * joint map of a robot configuration.
 *
 *   hexforce-motor [--config FILE] [--dry-run] (--joint LEG.JOINT | --all) COMMAND
 *     enable | disable | zero
 *     set Q QD KP KD TAU     one setpoint, joint side (rad, rad/s, N m/rad, N m s/rad, N m)
 *     stream [SECONDS]       decoded feedback of the selected motors (default 5 s),
 *                            drives that answer only commands (MIT, RobStride)
 *                            asked with a no-torque command each 2 ms
 *   hexforce-motor [--config FILE] budget [RATE_HZ]   the bus-budget table
 *
 * --dry-run prints the frames in candump format instead of sending them
 * (nothing is opened). Exit status: 0 done, 1 a bus or send failed, 2 a
 * usage or configuration error (and a bus budget over 100 %).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli/cli.h"
#include "cli/clock.h"
#include "config/budget_json.h"
#include "config/robot_config.h"
#include "drivers/can_transport.h"
#include "drivers/candump.h"
#include "drivers/joint_map.h"

static void usage(FILE *f)
{
  fprintf(f,
          "usage: hexforce-motor [--config FILE] [--dry-run] (--joint LEG.JOINT | --all) COMMAND\n"
          "  COMMAND: enable | disable | zero | set Q QD KP KD TAU | stream [SECONDS]\n"
          "    stream: the selected motors' feedback, joint side and motor side; MIT and\n"
          "    RobStride drives are asked with a no-torque command (gains 0, torque 0): not\n"
          "    while hexforced runs\n"
          "       hexforce-motor [--config FILE] [--json] budget [RATE_HZ]\n"
          "  --config FILE  robot configuration with the joint map (a path, or an installed\n"
          "                 model's name); default: the daemon's, %s,\n"
          "                 where this command is installed and it exists; else\n"
          "                 %s\n"
          "  --dry-run      print the frames (candump format) instead of sending them\n"
          "  --json         budget: the table as one JSON object on stdout\n"
          "  --version, --help\n",
          RCFG_DaemonConfigPath(), RCFG_DefaultPath());
}

static int parse_number(const char *s, double *out)
{
  char *end;
  errno = 0;
  *out = strtod(s, &end);
  return end != s && *end == '\0' && errno != ERANGE && isfinite(*out) ? 0 : -1;
}

/* Frames of one command for motor i, written or sent. */
typedef struct {
  const jm_map *map;
  int dry_run;
  cant_bus *bus[JM_MAX_BUSES];
  motor_state state[JM_MOTORS];
  int failures;
  int reported[JM_MAX_BUSES];   /* the send error said last, per bus (said once, not every 2 ms) */
} session;

static int emit(session *s, int bus, const hf_can_frame *frames, int n)
{
  if (n <= 0)
    return n;
  if (s->dry_run) {
    const int64_t now = CLK_RealNs();
    for (int i = 0; i < n; i++) {
      cdl_record r;
      memset(&r, 0, sizeof r);
      r.sec = now / 1000000000;
      r.nsec = (int32_t)(now % 1000000000);
      snprintf(r.ifname, sizeof r.ifname, "%s", s->map->buses[bus].name);
      r.frame = frames[i];
      char line[96];
      if (CDL_Format(&r, 6, line, sizeof line) < 0)
        return -1;
      puts(line);
    }
    return n;
  }
  const int r = CANT_Send(s->bus[bus], frames, n);
  if (r < 0) {
    if (s->reported[bus] != -r)   /* (a drive unpowered: the queue stays full; said once) */
      fprintf(stderr, "hexforce-motor: %s: send: %s%s\n", s->map->buses[bus].name, strerror(-r),
              -r == ENOBUFS ? " (the transmit queue is full: nothing on the bus acknowledges the "
                              "frames; is the drive powered, the bus terminated?)" : "");
    s->reported[bus] = -r;
    s->failures++;
  } else {
    s->reported[bus] = 0;
  }
  return r;
}

/* The motors must have one master: frames to the selected buses' drives
 * from another sender (hexforced, another tool, a PLC) within
 * MOTOR_QUIET_MS refuse the command, naming the first. Returns 0, or -1
 * (said). */
#define MOTOR_QUIET_MS 60
static int refuse_if_commanded(const session *s, const int *selected)
{
  cant_bus *probe[JM_MAX_BUSES] = {0};
  int rc = 0;
  for (int b = 0; b < s->map->nbus && rc == 0; b++) {
    int used = 0;
    for (int i = 0; i < JM_MOTORS; i++)
      used |= selected[i] && s->map->motors[i].bus == b;
    uint32_t ids[CANT_MAX_FILTERS], masks[CANT_MAX_FILTERS];
    const int nids = used ? JM_ListenIds(s->map, b, ids, masks, CANT_MAX_FILTERS) : 0;
    char err[256];
    if (nids > 0 && !(probe[b] = CANT_OpenMasked(s->map->buses[b].name, ids, masks, nids, err, sizeof err))) {
      fprintf(stderr, "hexforce-motor: %s\n", err);
      rc = -1;
    }
  }
  const double end = CLK_MonoS() + MOTOR_QUIET_MS * 1e-3;
  while (rc == 0 && CLK_MonoS() < end) {
    for (int b = 0; b < s->map->nbus && rc == 0; b++) {
      hf_can_frame in[CANT_MAX_BATCH];
      cant_rx_meta meta[CANT_MAX_BATCH];
      const int n = probe[b] ? CANT_Receive(probe[b], in, meta, CANT_MAX_BATCH) : 0;
      if (n > 0) {
        fprintf(stderr, "hexforce-motor: %s: another sender commands its drives (id 0x%03X): is "
                        "hexforced running? Stop it first (systemctl stop hexforced): the motors take "
                        "one master\n", s->map->buses[b].name, (unsigned)(in[0].id & CANF_EFF_MASK));
        rc = -1;
      }
    }
    const struct timespec pause = {0, 2000000};
    nanosleep(&pause, NULL);
  }
  for (int b = 0; b < s->map->nbus; b++)
    CANT_Close(probe[b]);
  return rc;
}

static int open_buses(session *s, const int *selected)
{
  for (int b = 0; b < s->map->nbus; b++) {
    uint32_t ids[CANT_MAX_FILTERS], masks[CANT_MAX_FILTERS];
    int used = 0;
    for (int i = 0; i < JM_MOTORS; i++)
      used |= selected[i] && s->map->motors[i].bus == b;
    const int nids = JM_ReplyIds(s->map, b, selected, ids, masks, CANT_MAX_FILTERS);
    if (nids < 0) {
      fprintf(stderr, "hexforce-motor: %s: more than %d reply ids to listen to at once; "
                      "select fewer (--joint)\n", s->map->buses[b].name, CANT_MAX_FILTERS);
      return -1;
    }
    if (!used)
      continue;
    char err[256];
    s->bus[b] = CANT_OpenMasked(s->map->buses[b].name, ids, masks, nids, err, sizeof err);
    if (!s->bus[b]) {
      fprintf(stderr, "hexforce-motor: %s\n", err);
      return -1;
    }
  }
  return 0;
}

/* A drive that answers only commands (MIT, RobStride) is asked for its state with the
 * command its driver sends a motor that is not enabled: no gains, no torque,
 * whatever the setpoint says (the state is never enable_requested here), so
 * the joint moves freely under the operator's hand. */
static void ask_without_torque(session *s, const int *selected, int bus)
{
  for (int i = 0; i < JM_MOTORS; i++) {
    const jm_motor *m = &s->map->motors[i];
    if (!selected[i] || m->bus != bus || m->driver->sync)
      continue;
    motor_state *st = &s->state[i];
    st->enable_requested = 0;
    const motor_setpoint none = {0.0, 0.0, 0.0, 0.0, 0.0};
    hf_can_frame out[4];
    unsigned clamped = 0;
    const int n = m->driver->encode(&m->motor, st, &none, out, 4, &clamped);
    if (n > 0)
      emit(s, bus, out, n);
  }
}

static void print_feedback(const jm_motor *m, int i, const motor_feedback *fb, int64_t rx_ns)
{
  motor_feedback jfb;
  JM_ToJoint(m, fb, &jfb);
  printf("%.6f leg %d joint %d  q %+.4f rad  qd %+.3f rad/s  tau %+.3f N m  motor %+.4f rad",
         1e-9 * (double)rx_ns, i / 3 + 1, i % 3 + 1, jfb.q, jfb.qd, jfb.tau, fb->q);
  if (jfb.has_temperature)
    printf("  %.0f C", jfb.temperature);
  if (jfb.has_error)
    printf("  error 0x%X", (unsigned)jfb.error);
  putchar('\n');
}

static void stream(session *s, const int *selected, double seconds)
{
  const double end = CLK_RealS() + seconds;
  const motor_driver *sync_bus[JM_MAX_BUSES] = {0};   /* a driver whose drives report on sync */
  for (int i = 0; i < JM_MOTORS; i++)
    if (selected[i] && s->map->motors[i].driver->sync)
      sync_bus[s->map->motors[i].bus] = s->map->motors[i].driver;
  while (CLK_RealS() < end) {
    for (int b = 0; b < s->map->nbus; b++) {
      if (!s->bus[b])
        continue;
      if (sync_bus[b]) {   /* cyclic synchronous drives report on SYNC */
        hf_can_frame sync[2];
        const int n = sync_bus[b]->sync(sync, 2);
        if (n > 0)
          emit(s, b, sync, n);
      }
      ask_without_torque(s, selected, b);
      hf_can_frame in[CANT_MAX_BATCH];
      cant_rx_meta meta[CANT_MAX_BATCH];
      const int n = CANT_Receive(s->bus[b], in, meta, CANT_MAX_BATCH);
      if (n < 0) {
        fprintf(stderr, "hexforce-motor: %s: receive: %s\n", s->map->buses[b].name, strerror(-n));
        s->failures++;
        return;
      }
      for (int k = 0; k < n; k++)
        for (int i = 0; i < JM_MOTORS; i++) {
          const jm_motor *m = &s->map->motors[i];
          motor_feedback fb;
          if (selected[i] && m->bus == b &&
              m->driver->decode(&m->motor, &s->state[i], &in[k], CLK_RealS(), &fb) == 1)
            print_feedback(m, i, &fb, meta[k].rx_realtime_ns);
        }
    }
    const struct timespec pause = {0, 2000000};
    nanosleep(&pause, NULL);
  }
}

/* The bring-up of the selected drives that have one (their driver's poll
 * slot: CiA 402's SDO writes and enable sequence, Damiao's registers and
 * enable), cycle by cycle at 2 ms with a no-torque command, as hexforced
 * does it, until each is ready or failed (named) or BRINGUP_S passed.
 * Returns 0 if every one is ready, else 1. */
#define BRINGUP_S 5.0
static int bring_up(session *s, const int *selected)
{
  const double end = CLK_RealS() + BRINGUP_S;
  int pending = 1;
  while (pending && CLK_RealS() < end) {
    pending = 0;
    for (int i = 0; i < JM_MOTORS; i++) {
      const jm_motor *m = &s->map->motors[i];
      motor_state *st = &s->state[i];
      if (!selected[i] || !m->driver->poll || st->bringup == MOT_BU_READY || st->bringup == MOT_BU_FAILED)
        continue;
      pending = 1;
      hf_can_frame out[4];
      emit(s, m->bus, out, m->driver->poll(&m->motor, st, CLK_RealS(), out, 4));
      const motor_setpoint none = {0, 0, 0, 0, 0};
      emit(s, m->bus, out, m->driver->encode(&m->motor, st, &none, out, 4, NULL));
    }
    for (int b = 0; b < s->map->nbus; b++) {
      if (!s->bus[b])
        continue;
      for (int i = 0; i < JM_MOTORS; i++)
        if (selected[i] && s->map->motors[i].bus == b && s->map->motors[i].driver->sync) {
          hf_can_frame sync[2];
          emit(s, b, sync, s->map->motors[i].driver->sync(sync, 2));
          break;
        }
      hf_can_frame in[CANT_MAX_BATCH];
      cant_rx_meta meta[CANT_MAX_BATCH];
      const int n = CANT_Receive(s->bus[b], in, meta, CANT_MAX_BATCH);
      for (int k = 0; k < n; k++)
        for (int i = 0; i < JM_MOTORS; i++) {
          const jm_motor *m = &s->map->motors[i];
          motor_feedback fb;
          if (selected[i] && m->bus == b)
            m->driver->decode(&m->motor, &s->state[i], &in[k], CLK_RealS(), &fb);
        }
    }
    const struct timespec pause = {0, 2000000};
    nanosleep(&pause, NULL);
  }
  int failed = 0;
  for (int i = 0; i < JM_MOTORS; i++) {
    const jm_motor *m = &s->map->motors[i];
    if (!selected[i] || !m->driver->poll)
      continue;
    char why[200] = "";
    if (s->state[i].bringup == MOT_BU_READY) {
      fprintf(stderr, "hexforce-motor: leg %d joint %d: %s: brought up, enabled\n", i / 3 + 1, i % 3 + 1,
              m->driver->name);
      continue;
    }
    m->driver->describe_bringup(&m->motor, &s->state[i], why, sizeof why);
    fprintf(stderr, "hexforce-motor: leg %d joint %d: %s: %s%s\n", i / 3 + 1, i % 3 + 1, m->driver->name,
            s->state[i].bringup == MOT_BU_FAILED ? "" : "not done in 5 s: ", why);
    failed = 1;
  }
  return failed;
}

/* The command line's options, then the command and its arguments. */
typedef struct {
  const char *config;
  int dry_run, all, leg, joint, json;
  const char *cmd;
  int nargs;
  char **args;
} options;

/* Parses argv into *o. Returns -1 to go on, else the exit status (0 after
 * --help or --version, 2 on a usage error, said). */
static int parse_joint(void *opts, const char *v)
{
  options *o = opts;
  char extra;
  return sscanf(v, "%d.%d%c", &o->leg, &o->joint, &extra) == 2 && o->leg >= 1 && o->leg <= 6 &&
                 o->joint >= 1 && o->joint <= 3
             ? 0 : -1;
}

static const cli_option OPTIONS[] = {
    {.name = "config", .kind = CLI_STRING, .offset = offsetof(options, config)},
    {.name = "dry-run", .kind = CLI_FLAG, .offset = offsetof(options, dry_run)},
    {.name = "json", .kind = CLI_FLAG, .offset = offsetof(options, json)},
    {.name = "all", .kind = CLI_FLAG, .offset = offsetof(options, all)},
    {.name = "joint", .kind = CLI_CUSTOM, .parse = parse_joint,
     .expect = "LEG.JOINT with leg 1..6 and joint 1..3"},
};
static const cli_spec SPEC = {
    .program = "hexforce-motor",
    .version = HEXFORCE_VERSION,
    .usage = usage,
    .options = OPTIONS,
    .noptions = sizeof OPTIONS / sizeof OPTIONS[0],
    .operands_end_options = 1,   /* set's arguments may be negative: "set -0.5 0 30 1 0" */
};

static int parse_options(int argc, char **argv, options *o)
{
  *o = (options){.config = RCFG_ToolDefault()};
  int i = CLI_Parse(&SPEC, argc, argv, o);
  if (i <= 0) return i == 0 ? 0 : 2;
  if (i >= argc) {
    usage(stderr);
    return 2;
  }
  o->cmd = argv[i++];
  o->nargs = argc - i;
  o->args = argv + i;
  return -1;
}

/* budget [RATE]: the bus table; exit 2 if a bus is over 100 %. */
static int run_budget(const jm_map *map, const options *o)
{
  double rate = 500.0;
  if (o->nargs > 0 && (parse_number(o->args[0], &rate) != 0 || !(rate > 0.0))) {
    fprintf(stderr, "hexforce-motor: budget: rate '%s' is not a positive number\n", o->args[0]);
    return 2;
  }
  bb_bus buses[JM_MAX_BUSES];
  const int over = JM_Budget(map, rate, 10.0, buses);
  char table[4096];
  if (o->json) {
    json_t *budget = BJ_Budget(buses, map->nbus, rate);
    if (budget)
      json_object_set_new(budget, "ok", json_boolean(over == 0));
    if (BJ_Print(budget) != 0)
      return 1;
  } else {
    BB_FormatTable(buses, map->nbus, rate, table, sizeof table);
    fputs(table, stdout);
  }
  if (over != 0) {
    fprintf(stderr, "hexforce-motor: %d bus(es) over 100 %% at %g Hz: this configuration is refused\n",
            over, rate);
    return 2;
  }
  return 0;
}

/* The command's own arguments: set's setpoint, stream's seconds. Returns
 * 0, or 2 (said). */
static int parse_command(const options *o, motor_setpoint *sp, double *seconds)
{
  *sp = (motor_setpoint){0, 0, 0, 0, 0};
  *seconds = 5.0;
  if (strcmp(o->cmd, "set") == 0) {
    double v[5];
    if (o->nargs != 5) {
      fprintf(stderr, "hexforce-motor: set: expected Q QD KP KD TAU\n");
      return 2;
    }
    static const char *const names[5] = {"Q", "QD", "KP", "KD", "TAU"};
    for (int k = 0; k < 5; k++)
      if (parse_number(o->args[k], &v[k]) != 0) {
        fprintf(stderr, "hexforce-motor: set: %s = '%s' is not a finite number\n", names[k], o->args[k]);
        return 2;
      }
    *sp = (motor_setpoint){v[0], v[1], v[2], v[3], v[4]};
  } else if (strcmp(o->cmd, "stream") == 0) {
    if (o->nargs > 0 && (parse_number(o->args[0], seconds) != 0 || *seconds <= 0.0)) {
      fprintf(stderr, "hexforce-motor: stream: '%s' is not a positive number of seconds\n", o->args[0]);
      return 2;
    }
    if (o->dry_run) {
      fprintf(stderr, "hexforce-motor: stream reads the bus: not with --dry-run\n");
      return 2;
    }
  } else if (strcmp(o->cmd, "enable") != 0 && strcmp(o->cmd, "disable") != 0 && strcmp(o->cmd, "zero") != 0) {
    fprintf(stderr, "hexforce-motor: unknown command '%s'\n", o->cmd);
    usage(stderr);
    return 2;
  }
  return 0;
}

/* Motor k's frames for cmd (enable, disable, zero, set sp) into out (room
 * for 4). Returns their count, or the driver's negative code. */
static int motor_frames(const char *cmd, jm_motor *m, motor_state *st, int k, const motor_setpoint *sp,
                        int dry_run, hf_can_frame out[4])
{
  if (strcmp(cmd, "enable") == 0) {
    int n = m->driver->enable(&m->motor, st, out, 4);
    if (n >= 0 && m->driver->poll && dry_run) {
      const int first = m->driver->poll(&m->motor, st, CLK_RealS(), &out[n], 4 - n);
      n += first > 0 ? first : 0;   /* the bring-up's first request */
      fprintf(stderr, "hexforce-motor: leg %d joint %d: %s: only the bring-up's first step "
                      "(the rest needs the drive's answers, cycle by cycle)\n", k / 3 + 1, k % 3 + 1,
              m->driver->name);
    }
    return n;
  }
  if (strcmp(cmd, "disable") == 0)
    return m->driver->disable(&m->motor, st, out, 4);
  if (strcmp(cmd, "zero") == 0) {
    const int n = m->driver->set_zero(&m->motor, st, out, 4);
    if (n == 0)
      fprintf(stderr, "hexforce-motor: leg %d joint %d: %s drives are zeroed with the joint map's "
                      "zero_offset, not a frame\n", k / 3 + 1, k % 3 + 1, m->driver->name);
    return n;
  }
  /* set: the operator says the motor is enabled and brought up (this
   * process did not see it happen); the driver would otherwise send a zero
   * command */
  st->enable_requested = 1;
  if (m->driver->poll)
    st->bringup = MOT_BU_READY;
  motor_setpoint msp;
  unsigned clamped = 0;
  JM_ToMotor(m, sp, &msp);
  const int n = m->driver->encode(&m->motor, st, &msp, out, 4, &clamped);
  if (clamped)
    fprintf(stderr, "hexforce-motor: leg %d joint %d: setpoint clamped to the drive's range (mask 0x%X)\n",
            k / 3 + 1, k % 3 + 1, clamped);
  return n;
}

/* The command to every selected motor. Returns the exit status. */
static int run_motors(session *s, jm_map *map, const options *o, const int selected[JM_MOTORS],
                      const motor_setpoint *sp, double seconds)
{
  if (strcmp(o->cmd, "stream") == 0) {
    stream(s, selected, seconds);
    return 0;
  }
  for (int k = 0; k < JM_MOTORS; k++) {
    if (!selected[k])
      continue;
    jm_motor *m = &map->motors[k];
    hf_can_frame out[4];
    const int n = motor_frames(o->cmd, m, &s->state[k], k, sp, o->dry_run, out);
    if (n < 0) {
      fprintf(stderr, "hexforce-motor: leg %d joint %d: cannot encode (%d)\n", k / 3 + 1, k % 3 + 1, n);
      return 2;
    }
    if (emit(s, m->bus, out, n) < 0 && o->dry_run)
      return 1;
  }
  if (strcmp(o->cmd, "enable") == 0 && !o->dry_run)
    return bring_up(s, selected);
  return 0;
}

int main(int argc, char **argv)
{
  options o;
  const int parsed = parse_options(argc, argv, &o);
  if (parsed >= 0)
    return parsed;
  jm_map map;
  char err[512];
  if (RCFG_LoadJointMap(o.config, &map, err, sizeof err) != 0)
    return CLI_Fail(&SPEC, "%s", err);
  if (strcmp(o.cmd, "budget") == 0)
    return run_budget(&map, &o);
  if (!o.all && o.leg == 0) {
    fprintf(stderr, "hexforce-motor: %s: say which motor (--joint LEG.JOINT) or --all\n", o.cmd);
    return 2;
  }
  int selected[JM_MOTORS];
  for (int k = 0; k < JM_MOTORS; k++)
    selected[k] = o.all || k == 3 * (o.leg - 1) + (o.joint - 1);
  motor_setpoint sp;
  double seconds;
  if (parse_command(&o, &sp, &seconds) != 0)
    return 2;
  session s;
  memset(&s, 0, sizeof s);
  s.map = &map;
  s.dry_run = o.dry_run;
  for (int k = 0; k < JM_MOTORS; k++)
    MOT_InitState(&s.state[k]);
  if (!o.dry_run && (refuse_if_commanded(&s, selected) != 0 || open_buses(&s, selected) != 0))
    return 1;
  const int rc = run_motors(&s, &map, &o, selected, &sp, seconds);
  if (fflush(stdout) != 0)
    s.failures++;
  for (int b = 0; b < map.nbus; b++)
    CANT_Close(s.bus[b]);
  return rc ? rc : s.failures ? 1 : 0;
}
