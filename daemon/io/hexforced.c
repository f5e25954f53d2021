/*
 * hexforced: the fixed-rate force-distribution daemon.
 *
 * Modules in dependency order (each X_Initialise'd or opened in this order
 * and closed in reverse): configuration (config/), the controller
 * (daemon/core/controller: robot, joint map, solver, safety), the buses
 * (daemon/io/motor_io), the command gate (daemon/core/command_gate), the logger
 * thread and the LCM thread (daemon/io/input_threads), then real-time set-up
 * of the loop thread and READY=1. The loop wakes at absolute times on
 * CLOCK_MONOTONIC; at each wake it takes the body states and commands the
 * LCM thread handed over (no lock, no system call) and reads the buses
 * without blocking; an overrun skips the missed ticks and counts them, it
 * never runs catch-up ticks. LCM's input, the MAC, the state file's fsync
 * and the log's writes are the other threads' (a state file written on the
 * loop thread once froze it for over 3 s on a busy disk); publishing (a
 * sendto per message) and sd_notify are still the loop's, after the frames.
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include <lcm/eventlog.h>

#include "cli/cli.h"
#include "cli/clock.h"
#include "config/budget_json.h"
#include "config/robot_config.h"
#include "daemon/io/bus_keeper.h"
#include "daemon/io/command_auth.h"
#include "daemon/core/command_gate.h"
#include "daemon/core/controller.h"
#include "daemon/io/helper_thread.h"
#include "daemon/io/lcm_io.h"
#include "daemon/io/lcm_marshal.h"
#include "daemon/io/input_threads.h"
#include "daemon/core/loop_stats.h"
#include "daemon/io/motor_io.h"
#include "daemon/io/publisher.h"
#include "daemon/io/state_file.h"
#include "daemon/io/system.h"
#include "drivers/bus_budget.h"

#ifndef HEXFORCED_DEFAULT_CONFIG
#define HEXFORCED_DEFAULT_CONFIG "/etc/hexforce/hexforced.yaml"
#endif

#define EXIT_CONFIG 2

static controller *ctl;
static cgt_gate *gate;      /* the command gate thread's, but for the status counters */
static pub *publisher;      /* the loop's LCM messages go out on its thread */

typedef struct {
  const char *config;
  int check_config, print_config, dry_run, json;
  const char *dry_run_path;
  const char *lcm_url;
  double rate;               /* 0: from the configuration */
  double duration;           /* 0: until a signal */
  const char *input_log;     /* offline: ticks driven by a recorded LCM log */
  long stall_tick;           /* test: tick that takes stall_ms longer */
  double stall_ms;
  double state_delay_ms;     /* test: every state file write that much slower */
} options;

static void usage(FILE *f)
{
  fprintf(f,
          "usage: hexforced [--config FILE] [--dry-run[=FILE]] [--lcm-url URL] [--rate HZ]\n"
          "                 [--duration S] [--input-log FILE] [--check-config [--json]]\n"
          "                 [--print-config] [--version]\n"
          "  --config FILE     robot, joint map and daemon settings (default %s)\n"
          "  --check-config    validate the configuration, print the bus budget, check the\n"
          "                    state file's directory with a write (as a start does); exit 0\n"
          "                    if it is usable, 2 if not\n"
          "  --json            with --check-config: the verdict as one JSON object on stdout\n"
          "                    (the bus budget, commands, state file); errors stay on stderr\n"
          "  --print-config    print the effective configuration (defaults filled in)\n"
          "  --dry-run[=FILE]  no CAN: write the frames as a candump log to FILE (default\n"
          "                    stdout); motor replies are not expected\n"
          "  --lcm-url URL     LCM provider (default from the configuration, else %s)\n"
          "  --rate HZ         loop rate instead of the configuration's daemon.rate_hz\n"
          "  --duration S      run S seconds, then shut down as on SIGTERM\n"
          "  --inject-stall TICK:MS   testing: make tick TICK take MS ms longer\n"
          "  --inject-state-delay MS  testing: every state file write waits MS ms first\n"
          "                    (a slow disk: what a confirmation must wait for)\n"
          "  --input-log FILE  offline, with --dry-run: one tick per body state of an LCM log\n"
          "                    (lcm-logger's format), at the log's times, as fast as it goes;\n"
          "                    the frames are stamped with those times (regression tests)\n"
          "  --version         print the version\n",
          HEXFORCED_DEFAULT_CONFIG, HF_DEFAULT_LCM_URL);
}

static int parse_dry_run(void *opts, const char *path)
{
  options *o = opts;
  o->dry_run = 1;
  o->dry_run_path = path;   /* NULL: stdout */
  return 0;
}

static int parse_stall(void *opts, const char *v)
{
  options *o = opts;
  char end;
  return sscanf(v, "%ld:%lf%c", &o->stall_tick, &o->stall_ms, &end) == 2 && o->stall_tick >= 1 &&
                 o->stall_ms > 0 && o->stall_ms < 60000
             ? 0 : -1;
}

static const cli_option OPTIONS[] = {
    {.name = "config", .short_name = 'c', .kind = CLI_STRING, .offset = offsetof(options, config)},
    {.name = "check-config", .kind = CLI_FLAG, .offset = offsetof(options, check_config)},
    {.name = "json", .kind = CLI_FLAG, .offset = offsetof(options, json)},
    {.name = "print-config", .kind = CLI_FLAG, .offset = offsetof(options, print_config)},
    {.name = "dry-run", .kind = CLI_CUSTOM, .flags = CLI_OPTIONAL, .parse = parse_dry_run},
    {.name = "lcm-url", .kind = CLI_STRING, .offset = offsetof(options, lcm_url)},
    {.name = "rate", .kind = CLI_DOUBLE, .offset = offsetof(options, rate), .min = 10, .max = 2000,
     .expect = "10..2000 Hz"},
    {.name = "duration", .kind = CLI_DOUBLE, .offset = offsetof(options, duration), .min = 0, .max = 1e9,
     .flags = CLI_MIN_OPEN, .expect = "seconds > 0"},
    {.name = "inject-stall", .kind = CLI_CUSTOM, .parse = parse_stall, .expect = "TICK:MS"},
    {.name = "input-log", .kind = CLI_STRING, .offset = offsetof(options, input_log)},
    {.name = "inject-state-delay", .kind = CLI_DOUBLE, .offset = offsetof(options, state_delay_ms), .min = 0,
     .max = 60000, .flags = CLI_MIN_OPEN | CLI_MAX_OPEN, .expect = "MS, 0 to 60000"},
};
static const cli_spec SPEC = CLI_SPEC("hexforced", usage, OPTIONS);

/* Parses argv into *o. Returns 1 to go on, 0 after --help or --version
 * (printed), -1 on a usage error (said). */
static int parse_options(int argc, char **argv, options *o)
{
  memset(o, 0, sizeof *o);
  o->config = HEXFORCED_DEFAULT_CONFIG;
  o->stall_tick = -1;
  const int first = CLI_Parse(&SPEC, argc, argv, o);
  if (first <= 0)
    return first;
  if (o->input_log && !o->dry_run) {
    fprintf(stderr, "hexforced: --input-log needs --dry-run (it never drives real motors)\n");
    return -1;
  }
  if (first < argc) {
    fprintf(stderr, "hexforced: unexpected argument '%s'\n", argv[first]);
    return -1;
  }
  return 1;
}

typedef struct {
  hf_config file;            /* as loaded (print_config shows it with the overrides) */
  hf_robot robot;
  jm_map map;
  hf_daemon_settings set;
  bb_bus budget[JM_MAX_BUSES];
  cau_key key;
  int have_key;
} configuration;

/* Loads and checks everything; messages on stderr. Returns 0 or -1. */
static int load_configuration(const options *o, configuration *cf, int quiet)
{
  char err[512];
  if (RCFG_LoadConfig(o->config, &cf->file, err, sizeof err) != 0) {
    fprintf(stderr, "hexforced: %s\n", err);
    return -1;
  }
  if (!cf->file.have_joint_map) {
    fprintf(stderr, "hexforced: %s: joints: missing: the joint map lists the 18 motors\n",
            o->config);
    return -1;
  }
  cf->robot = cf->file.robot;
  cf->map = cf->file.map;
  cf->set = cf->file.daemon;
  if (o->rate > 0)
    cf->set.rate_hz = o->rate;
  if (o->lcm_url) {
    if (strlen(o->lcm_url) >= sizeof cf->set.lcm_url || DSET_LcmTtl(o->lcm_url) == -2) {
      fprintf(stderr, "hexforced: --lcm-url %s: %s\n", o->lcm_url,
              DSET_LcmTtl(o->lcm_url) == -2 ? "ttl must be a whole number in 0..255" : "too long");
      return -1;
    }
    snprintf(cf->set.lcm_url, sizeof cf->set.lcm_url, "%s", o->lcm_url);
  }
  if (JM_Check(&cf->map, err, sizeof err) != 0) {
    fprintf(stderr, "hexforced: %s: %s\n", o->config, err);
    return -1;
  }
  double tau_max[JM_MOTORS];
  for (int m = 0; m < JM_MOTORS; m++)
    tau_max[m] = cf->robot.leg[m / 3].tau_max[m % 3];
  const int over_limit = JM_CheckTorqueLimits(&cf->map, tau_max, err, sizeof err);
  if (over_limit != 0) {   /* named at the joint's entry: its drive, or leg.tau_max, must change */
    fprintf(stderr, "hexforced: %s:%d: joints[]: %s (leg.tau_max, or its legs[] override)\n", o->config,
            cf->map.motors[over_limit - 1].line, err);
    return -1;
  }
  if (CTL_CheckFeedforward(&cf->robot, err, sizeof err) != 0) {
    fprintf(stderr, "hexforced: %s: %s\n", o->config, err);
    return -1;
  }
  const int over = JM_Budget(&cf->map, cf->set.rate_hz, 10.0 /* CiA 402 heartbeats, Hz */,
                             cf->budget);
  if (over != 0) {
    char table[4096];
    BB_FormatTable(cf->budget, cf->map.nbus, cf->set.rate_hz, table, sizeof table);
    fprintf(stderr, "%s", table);
    fprintf(stderr, "hexforced: %s: %s at %g Hz\n", o->config,
            over < 0 ? "bus budget cannot be computed" : "a CAN bus is over 100 % of its capacity",
            cf->set.rate_hz);
    return -1;
  }
  if (cf->set.command_key[0]) {
    if (CAU_LoadKey(cf->set.command_key, &cf->key, err, sizeof err) != 0) {
      fprintf(stderr, "hexforced: %s: daemon.command_key: %s\n", o->config, err);
      return -1;
    }
    cf->have_key = 1;
  } else if (!quiet && !cf->set.allow_unauthenticated) {
    SYS_Log(SYS_NOTICE, "no daemon.command_key: ENABLE and CLEAR_FAULT commands will be "
                        "refused (auto_enable, ESTOP and DISABLE still work)");
  }
  return 0;
}

/* The effective configuration (the file, the command line's overrides, the
 * defaults), as YAML that loads back to the same (config/robot_config.h). */
static void print_config(const options *o, configuration *cf)
{
  printf("# hexforced %s: effective configuration of %s\n", HEXFORCE_VERSION, o->config);
  cf->file.daemon = cf->set;
  RCFG_PrintConfig(&cf->file, stdout);
}

static void sleep_until(const struct timespec *t)
{
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, t, NULL) == EINTR && !CLI_stop) {
  }
}

static struct timespec to_timespec(double t)
{
  struct timespec ts;
  ts.tv_sec = (time_t)floor(t);
  ts.tv_nsec = (long)((t - floor(t)) * 1e9);
  if (ts.tv_nsec >= 1000000000L) {
    ts.tv_sec++;
    ts.tv_nsec -= 1000000000L;
  }
  return ts;
}

static void log_events(controller *c)
{
  char line[512];
  int prio;
  while ((prio = CTL_PopEvent(c, line, sizeof line)) >= 0)
    SYS_Log(prio, "%s", line);
}

/* Controller error frames and transmit drops, logged at the status rate
 * (after the tick) by kind, once per burst: bus-off is also a fault (the
 * controller acts on it); error-passive, a restart, an overflow or a full
 * transmit queue are warnings, since frames still go out, but they say a
 * bus is degrading before it fails. */
static void log_bus_errors(const configuration *cf, const mio *io)
{
  static cant_stats seen[JM_MAX_BUSES];
  for (int b = 0; b < cf->map.nbus; b++) {
    const cant_stats *s = MIO_Stats(io, b);
    const char *name = cf->map.buses[b].name;
    if (s->err_bus_off != seen[b].err_bus_off)
      SYS_Log(SYS_ERR, "%s: bus-off (%llu time(s) so far): the bus is a fault until "
                 "100 ms after the last", name, (unsigned long long)s->err_bus_off);
    if (s->err_passive != seen[b].err_passive)
      SYS_Log(SYS_WARNING, "%s: controller error-passive (%llu error frame(s) so far): its error "
                 "counters passed 127; frames still go out, check the wiring and termination",
              name, (unsigned long long)s->err_passive);
    if (s->err_restarted != seen[b].err_restarted)
      SYS_Log(SYS_NOTICE, "%s: controller restarted after bus-off (%llu time(s) so far)", name,
              (unsigned long long)s->err_restarted);
    if (s->tx_dropped_nobufs != seen[b].tx_dropped_nobufs)
      SYS_Log(SYS_WARNING, "%s: transmit queue full (ENOBUFS): %llu frame(s) dropped since the last report, "
                 "%llu in all; the rest of each cycle is dropped, never queued late", name,
              (unsigned long long)(s->tx_dropped_nobufs - seen[b].tx_dropped_nobufs),
              (unsigned long long)s->tx_dropped_nobufs);
    if (s->rx_late != seen[b].rx_late)
      SYS_Log(SYS_NOTICE, "%s: %llu reply frame(s) heard after a newer one dropped since the last report, "
                 "%llu in all: stale reports are never decoded over newer ones (the host's receive path "
                 "delivered them late)", name, (unsigned long long)(s->rx_late - seen[b].rx_late),
              (unsigned long long)s->rx_late);
    if (s->err_ctrl_overflow != seen[b].err_ctrl_overflow)
      SYS_Log(SYS_WARNING, "%s: controller buffer overflow (%llu report(s) so far): frames were lost",
              name, (unsigned long long)s->err_ctrl_overflow);
    seen[b] = *s;
  }
}

/* The status message's loop and bus part; strings in `text`. */
static char *ifname_ptrs[JM_MAX_BUSES];
static int64_t if_tx[JM_MAX_BUSES], if_drop[JM_MAX_BUSES], if_rx[JM_MAX_BUSES], if_err[JM_MAX_BUSES];
static int64_t if_busoff[JM_MAX_BUSES], if_passive[JM_MAX_BUSES], if_unknown[JM_MAX_BUSES];
static double if_load[JM_MAX_BUSES];

static void fill_status(controller *c, const configuration *cf, const mio *io, ith *lcm,
                        const lst_stats *ls, double now, hexforce_status_t *st, char *text,
                        size_t len)
{
  static ctl_status_msg core;   /* what the status points into, until the next */
  static cgt_status commands;
  CTL_FillStatus(c, now, &core, text, len);
  CGT_FillStatus(gate, &commands);
  LMS_Status(&core, &commands, st);
  st->inputs_dropped = (int64_t)ITH_Dropped(lcm);
  st->period_us = 1e6 / cf->set.rate_hz;
  st->wake_p50_us = ls->p50 * 1e6;
  st->wake_p99_us = ls->p99 * 1e6;
  st->wake_max_us = ls->max * 1e6;
  st->send_p50_us = ls->send_p50 * 1e6;
  st->send_p99_us = ls->send_p99 * 1e6;
  st->send_max_us = ls->send_max * 1e6;
  st->overruns = (int64_t)ls->overruns;
  st->ninterfaces = cf->map.nbus;
  for (int b = 0; b < cf->map.nbus; b++) {
    const cant_stats *s = MIO_Stats(io, b);
    ifname_ptrs[b] = (char *)cf->map.buses[b].name;
    if_tx[b] = (int64_t)s->tx_frames;
    if_drop[b] = (int64_t)(s->tx_dropped_nobufs + s->tx_dropped_netdown + s->tx_errors);
    if_rx[b] = (int64_t)s->rx_frames;
    if_err[b] = (int64_t)s->err_frames;
    if_busoff[b] = (int64_t)s->err_bus_off;
    if_passive[b] = (int64_t)s->err_passive;
    if_load[b] = cf->budget[b].load;
    if_unknown[b] = CTL_Counters(c)->unknown_frames[b];
  }
  st->unknown_frames = if_unknown;
  st->ifname = ifname_ptrs;
  st->tx_frames = if_tx;
  st->tx_dropped = if_drop;
  st->rx_frames = if_rx;
  st->error_frames = if_err;
  st->bus_off = if_busoff;
  st->error_passive = if_passive;
  st->bus_load = if_load;
}

static char state_path[4096];
static double state_delay_s;   /* --inject-state-delay */

/* The controller's persist hook: the state file, atomically, before the
 * command acts (daemon/io/state_file.h). On the command gate's thread. */
static int persist_state(void *ctx, int estop, int64_t counter, double torque_scale)
{
  (void)ctx;
  if (state_delay_s > 0) {
    const struct timespec slow = to_timespec(CLK_MonoS() + state_delay_s);
    sleep_until(&slow);   /* testing: a slow disk */
  }
  const stf_state st = {estop, counter, torque_scale};
  char err[512];
  if (STF_Save(state_path, &st, err, sizeof err) != 0) {
    SYS_Log(SYS_ERR, "state file: %s", err);
    return -1;
  }
  return 0;
}

/* daemon.state_file: none: e-stops need not survive a restart, said so. */
static int state_file_none(const hf_daemon_settings *s)
{
  return !strcmp(s->state_file, "none");
}

/* Where the state lives: daemon.state_file, else the unit's StateDirectory.
 * Returns 1 if there is one. */
static int find_state_path(const hf_daemon_settings *s)
{
  const char *dir = getenv("STATE_DIRECTORY");
  if (state_file_none(s))
    return 0;
  if (s->state_file[0])
    snprintf(state_path, sizeof state_path, "%s", s->state_file);
  else if (dir && dir[0] && !strchr(dir, ':'))
    snprintf(state_path, sizeof state_path, "%s/state", dir);
  else
    return 0;
  return 1;
}

/* Where e-stops are recorded, checked as a save would write (STF_Check):
 * 0, or -1 with the reason in err. With no state file, 0, and *none set. */
static int check_state_path(const hf_daemon_settings *set, int *none, char *err, size_t err_len)
{
  *none = !find_state_path(set);
  if (*none)
    return 0;
  char why[512];
  if (STF_Check(state_path, why, sizeof why) == 0)
    return 0;
  snprintf(err, err_len, "state file %s: e-stops could not be recorded (fix it, or say "
           "daemon.state_file: none to run with e-stops that do not survive a restart)", why);
  return -1;
}

/* Restores the e-stop latch and the counter floor; sets the persist hook.
 * A state file that cannot be read starts latched: nothing is assumed. A
 * state file that could not be written refuses the start (returns -1,
 * logged): its first e-stop would not survive a restart. */
static int restore_state(const hf_daemon_settings *set, int64_t *counter_floor)
{
  int none;
  char err[1024];
  if (check_state_path(set, &none, err, sizeof err) != 0) {
    SYS_Log(SYS_ERR, "%s", err);
    return -1;
  }
  if (none) {
    SYS_Log(state_file_none(set) ? SYS_NOTICE : SYS_WARNING,
            "%s: an e-stop does not survive a restart (HEXFORCE_STATUS's estop_recorded is -1)",
            state_file_none(set) ? "daemon.state_file: none"
                                 : "no state file (daemon.state_file, or StateDirectory under systemd; "
                                   "'none' to say so)");
    return 0;
  }
  stf_state st;
  int estop;
  double scale = set->torque_scale;   /* the configuration's: the ceiling */
  double on_disk = scale;             /* what the gate's next write compares with */
  const char *whose = "daemon.torque_scale";
  if (STF_Load(state_path, &st, err, sizeof err) != 0) {
    /* nothing is assumed: not the latch, nor the scale an operator may
     * have lowered (the smallest, until an operator's torque-scale) */
    SYS_Log(SYS_ERR, "state file: %s: starting latched in ESTOP, torque scale %g", err, DSET_TORQUE_SCALE_MIN);
    estop = 1;
    scale = on_disk = DSET_TORQUE_SCALE_MIN;
    whose = "the state file could not be read";
  } else {
    estop = st.estop;
    if (st.counter > *counter_floor)
      *counter_floor = st.counter;
    on_disk = st.torque_scale;
    if (st.torque_scale < scale) {
      scale = st.torque_scale;   /* an operator's SET_TORQUE_SCALE outlives a restart */
      whose = "set by an operator's command before this start";
    }
  }
  if (CTL_SetTorqueScale(ctl, scale) != 0) {   /* STF_Load and the configuration check the range */
    SYS_Log(SYS_ERR, "torque scale %g: not a scale", scale);
    return -1;
  }
  if (scale < 1.0)
    SYS_Log(SYS_NOTICE, "torque scale %.3g (%s): every joint's limit is %.3g %% of its configured limit",
            scale, whose, scale * 100.0);
  CGT_SetPersist(gate, persist_state, NULL, estop, on_disk);
  if (estop) {
    CTL_RestoreEstop(ctl);
    SYS_Log(SYS_ERR, "state file %s: an e-stop was latched before this start: ESTOP until a signed "
               "clear_fault", state_path);
  }
  return 0;
}
static ctl_output out;

/* Offline: every HEXFORCE_BODY_STATE (and HEXFORCE_COMMAND) event of the
 * log is handed over at its own time; a tick follows each body state. The
 * output depends on the log alone. Returns the exit status. */
/* 0 if `path` begins as an LCM log (lcm-logger's format: each event opens
 * with the magic 0xEDA1DA01, big-endian), else -1 with the reason. */
static int lcm_log_check(const char *path, char *why, size_t len)
{
  FILE *f = fopen(path, "rb");
  if (!f) {
    snprintf(why, len, "cannot open: %s", strerror(errno));
    return -1;
  }
  unsigned char m[4];
  const size_t n = fread(m, 1, sizeof m, f);
  fclose(f);
  if (n == 0) {
    snprintf(why, len, "empty: not an LCM log");
    return -1;
  }
  if (n < sizeof m || m[0] != 0xED || m[1] != 0xA1 || m[2] != 0xDA || m[3] != 0x01) {
    snprintf(why, len, "not an LCM log (lcm-logger's format begins with the bytes ED A1 DA 01)");
    return -1;
  }
  return 0;
}

static int run_input_log(const char *path, mio *io)
{
  char why[160];
  if (lcm_log_check(path, why, sizeof why) != 0) {
    SYS_Log(SYS_ERR, "--input-log %s: %s", path, why);
    return 2;
  }
  lcm_eventlog_t *log = lcm_eventlog_create(path, "r");
  if (!log) {
    SYS_Log(SYS_ERR, "--input-log %s: cannot open", path);
    return 2;
  }
  long events = 0;
  lcm_eventlog_event_t *ev;
  ctl_bus_health health[JM_MAX_BUSES];
  while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
    const double t = (double)ev->timestamp * 1e-6;
    cgt_command cmd;
    if (!strcmp(ev->channel, LIO_CH_COMMAND) && LMS_Command(gate, ev->data, (int)ev->datalen, t, &cmd)) {
      CTL_Accept(ctl, &cmd);
      CGT_Taken(gate, cmd.seq);
      if (cmd.command == SAF_CMD_ESTOP)
        CGT_RecordEstop(gate, t);
    }
    if (!strcmp(ev->channel, LIO_CH_BODY_STATE)) {
      LMS_BodyState(ctl, ev->data, (int)ev->datalen, t);
      MIO_Health(io, health);
      CTL_Tick(ctl, t, health, &out);
      MIO_SetDryRunTime(io, t);
      MIO_Send(io, &out);
      events++;
    }
    lcm_eventlog_free_event(ev);
    char line[512];
    int prio;
    while ((prio = CGT_NextLog(gate, line, sizeof line)) >= 0)
      SYS_Log(prio, "%s", line);
    while ((prio = CTL_PopEvent(ctl, line, sizeof line)) >= 0)
      SYS_Log(prio, "%s", line);
  }
  lcm_eventlog_destroy(log);
  if (events == 0) {
    SYS_Log(SYS_ERR, "--input-log %s: no %s event in it: nothing to tick on", path, LIO_CH_BODY_STATE);
    return 1;
  }
  SYS_Log(SYS_INFO, "--input-log %s: %ld ticks, state %s at the end", path, events,
          SAF_StateName(CTL_State(ctl)));
  return 0;
}
static configuration cf;
static lst_stats loop_stats;
static hexforce_status_t status_msg;
static char status_text[4096];

/* --check-config: what was checked, the bus budget, how commands are
 * authenticated. */
static void report_check(const options *o)
{
  char table[4096];
  BB_FormatTable(cf.budget, cf.map.nbus, cf.set.rate_hz, table, sizeof table);
  printf("%s: ok: 18 motors on %d interface(s) at %g Hz, LCM %s\n%s", o->config, cf.map.nbus,
         cf.set.rate_hz, cf.set.lcm_url, table);
  printf("commands: %s\n", cf.have_key ? "ENABLE and CLEAR_FAULT must be signed (key loaded)"
                            : cf.set.allow_unauthenticated ? "unsigned accepted (allow_unauthenticated_commands)"
                            : "no key: ENABLE and CLEAR_FAULT refused (auto_enable, ESTOP, DISABLE work)");
  if (DSET_LcmTtl(cf.set.lcm_url) > 0)
    printf("warning: LCM URL %s: ttl=%d, traffic may leave this host (and commands come from "
           "others)\n", cf.set.lcm_url, DSET_LcmTtl(cf.set.lcm_url));
}

/* --check-config --json: the same verdict as one object. Returns the exit
 * status. */
static int report_check_json(const options *o)
{
  int none;
  char err[1024];
  const int state_ok = check_state_path(&cf.set, &none, err, sizeof err) == 0;
  if (!state_ok)
    fprintf(stderr, "hexforced: %s\n", err);
  const char *commands = cf.have_key ? "signed" : cf.set.allow_unauthenticated ? "unsigned" : "refused";
  json_t *state = !state_ok ? json_pack("{s:b, s:s}", "ok", 0, "error", err)
                  : none    ? json_pack("{s:b, s:n, s:b}", "ok", 1, "path", "survives_restart", 0)
                            : json_pack("{s:b, s:s, s:b}", "ok", 1, "path", state_path, "survives_restart", 1);
  json_t *verdict = json_pack("{s:s, s:b, s:i, s:i, s:s, s:i, s:o, s:s, s:o}", "config", o->config, "ok",
                          state_ok, "motors", JM_MOTORS, "interfaces", cf.map.nbus, "lcm_url",
                          cf.set.lcm_url, "lcm_ttl", DSET_LcmTtl(cf.set.lcm_url), "budget",
                          BJ_Budget(cf.budget, cf.map.nbus, cf.set.rate_hz), "commands", commands,
                          "state_file", state);
  if (BJ_Print(verdict) != 0)
    return 1;
  return state_ok ? 0 : EXIT_CONFIG;
}

/* --check-config's state file line; returns 0, or -1 (the error said). */
static int report_state_check(void)
{
  int none;
  char err[1024];
  if (check_state_path(&cf.set, &none, err, sizeof err) != 0) {
    fprintf(stderr, "hexforced: %s\n", err);
    return -1;
  }
  if (none)
    printf("state file: %s: an e-stop does not survive a restart\n",
           state_file_none(&cf.set) ? "none (daemon.state_file: none)"
                                    : "none configured (daemon.state_file, or StateDirectory under systemd)");
  else
    printf("state file: %s: ok (a file written beside it, fsync'd and removed)\n", state_path);
  return 0;
}

/* The controller, its wall clock, what survived the last run (the state
 * file) and the command verifier. Returns 0, or -1 (logged). */
static int start_controller(const options *o)
{
  char err[512];
  ctl = CTL_Initialise(&cf.robot, &cf.map, &cf.set, o->dry_run, err, sizeof err);
  if (!ctl) {
    SYS_Log(SYS_ERR, "%s: %s", o->config, err);
    return -1;
  }
  gate = CGT_Initialise(cf.set.allow_unauthenticated);
  if (!gate) {
    SYS_Log(SYS_ERR, "out of memory");
    return -1;
  }
  CGT_SetScaleCeiling(gate, cf.set.torque_scale);
  /* counters are wall-clock microseconds: a command signed before this
   * start (recorded and replayed) is stale too, and so is one at or below
   * the last accepted before a restart (the state file) */
  const int64_t wall_ns = CLK_RealNs();
  int64_t counter_floor = wall_ns / 1000;
  CGT_SetWallClock(gate, (double)wall_ns * 1e-9 - CLK_MonoS());
  state_delay_s = o->state_delay_ms * 1e-3;
  if (!o->input_log && restore_state(&cf.set, &counter_floor) != 0)
    return -1;
  if (cf.have_key) {
    CGT_SetVerifier(gate, CAU_VerifyPacket, &cf.key, counter_floor);
    SYS_Log(SYS_INFO, "commands: ENABLE and CLEAR_FAULT need a MAC under %s", cf.set.command_key);
  }
  return 0;
}

/* The buses, or with --dry-run the candump output (*dry_fd, closed by the
 * caller). Returns the motor I/O, or NULL (logged). */
static mio *open_motor_io(const options *o, int *dry_fd)
{
  char err[512];
  *dry_fd = -1;
  if (!o->dry_run) {
    mio *io = MIO_OpenCan(CTL_Map(ctl), cf.set.one_sendmmsg, err, sizeof err);
    if (!io)
      SYS_Log(SYS_ERR, "CAN: %s", err);
    return io;
  }
  if (o->dry_run_path && strcmp(o->dry_run_path, "-") != 0) {
    FILE *f = fopen(o->dry_run_path, "w");
    if (!f) {
      SYS_Log(SYS_ERR, "--dry-run=%s: %s", o->dry_run_path, strerror(errno));
      return NULL;
    }
    *dry_fd = dup(fileno(f));
    fclose(f);
  } else {
    *dry_fd = dup(STDOUT_FILENO);
  }
  if (*dry_fd < 0) {
    SYS_Log(SYS_ERR, "dry run output: %s", strerror(errno));
    return NULL;
  }
  mio *io = MIO_OpenDryRun(CTL_Map(ctl), *dry_fd, err, sizeof err);
  if (!io)
    SYS_Log(SYS_ERR, "CAN: %s", err);
  else
    SYS_Log(SYS_NOTICE, "dry run: no CAN; frames as candump lines to %s; motor replies not expected",
            o->dry_run_path ? o->dry_run_path : "stdout");
  return io;
}

/* Signals, memory, CPU and scheduler, as the configuration asks. */
static void set_up_process(void)
{
  if (CLI_CatchStopSignals(1) != 0)
    SYS_Log(SYS_WARNING, "sigaction: %s (SIGTERM may not stop the loop cleanly)", strerror(errno));
  if (cf.set.lock_memory)
    SYS_LockMemory();
  SYS_SetAffinity(cf.set.cpu);
  SYS_SetFifo(cf.set.sched_priority);
}

/* At the wake: what the LCM thread handed over (returns -1 if LCM has
 * failed), then the buses' replies and health, without blocking. */
static int read_inputs(ith *lcm, mio *io, double now, ctl_bus_health *health)
{
  ITH_Take(lcm, ctl);
  const int reopened = MIO_Adopt(io);   /* sockets the bus keeper opened */
  if (reopened > 0)
    SYS_Log(SYS_NOTICE, "%d CAN interface(s) back and reopened", reopened);
  MIO_Receive(io, ctl, now);
  MIO_Health(io, health);
  return ITH_Failed(lcm) ? -1 : 0;
}

/* The publisher thread's SCHED_FIFO priority: daemon.publisher_priority,
 * or (-1) one below the loop's; 0: the normal scheduler. */
static int publisher_priority(const hf_daemon_settings *s)
{
  if (s->publisher_priority >= 0)
    return s->publisher_priority;
  return s->sched_priority > 1 ? s->sched_priority - 1 : 0;
}

/* LCM messages the publisher thread could not keep up with, when more
 * were dropped than last said. */
static void log_publisher_drops(void)
{
  static unsigned long said_dropped, said_errors;
  const unsigned long dropped = PUB_Dropped(publisher), errors = PUB_SendErrors(publisher);
  if (dropped != said_dropped || errors != said_errors)
    SYS_Log(SYS_WARNING, "LCM: %lu message(s) dropped before the publisher thread took them, %lu it "
            "failed to send (%lu and %lu in all)", dropped - said_dropped, errors - said_errors,
            dropped, errors);
  said_dropped = dropped;
  said_errors = errors;
}

/* After the tick: the messages every publish_divisor ticks, the log, and
 * at the status rate (or at once on a transition, with its reason, or on a
 * command's outcome, which its operator waits for) the status, the bus
 * errors and systemd's STATUS. */
static void after_tick(ith *lcm, mio *io, double now, long status_every,
                       uint64_t *published_transitions, uint64_t *published_outcomes)
{
  if (CTL_Ticks(ctl) % cf.set.publish_divisor == 0) {
    static hexforce_joint_command_t joint_command;   /* the wire's, marshalled */
    static hexforce_force_distribution_t forces;
    static hexforce_joint_state_t joint_state;
    CTL_DescribeForces(ctl);
    LMS_JointCommand(CTL_JointCommandMessage(ctl), &joint_command);
    LMS_Forces(CTL_ForcesMessage(ctl), &forces);
    LMS_JointState(CTL_JointStateMessage(ctl), &joint_state);
    PUB_JointCommand(publisher, &joint_command);
    PUB_Forces(publisher, &forces);
    PUB_JointState(publisher, &joint_state);
  }
  log_events(ctl);
  const int transitioned = CTL_Safety(ctl)->transitions != *published_transitions;
  *published_transitions = CTL_Safety(ctl)->transitions;
  const uint64_t outcomes = CGT_OutcomeGeneration(gate);
  const int answered = outcomes != *published_outcomes;
  *published_outcomes = outcomes;
  if (CTL_Ticks(ctl) % status_every != 0 && !transitioned && !answered)
    return;
  LST_Close(&loop_stats);
  fill_status(ctl, &cf, io, lcm, &loop_stats, now, &status_msg, status_text, sizeof status_text);
  PUB_Status(publisher, &status_msg);
  log_bus_errors(&cf, io);
  log_publisher_drops();
  char state[64];
  snprintf(state, sizeof state, "STATUS=%s", SAF_StateName(CTL_State(ctl)));
  SYS_Notify(state);
}

/* The fixed-rate loop, until a signal or --duration. */
static void run_loop(const options *o, ith *lcm, mio *io)
{
  const double period = 1.0 / cf.set.rate_hz;
  const long status_every = lround(cf.set.rate_hz / cf.set.status_hz) > 0
                                ? lround(cf.set.rate_hz / cf.set.status_hz) : 1;
  const double watchdog = SYS_WatchdogInterval();
  const double start = CLK_MonoS();
  double next = start + period;
  double last_pet = start;
  int lcm_failed = 0;
  uint64_t published_transitions = 0, published_outcomes = 0;
  ctl_bus_health health[JM_MAX_BUSES];
  while (!CLI_stop) {
    const struct timespec ts = to_timespec(next);
    sleep_until(&ts);
    if (CLI_stop)
      break;
    double now = CLK_MonoS();
    LST_Wake(&loop_stats, now - next > 0 ? now - next : 0.0);
    if (read_inputs(lcm, io, now, health) != 0)
      lcm_failed = 1;
    if (CTL_Ticks(ctl) + 1 == o->stall_tick) {
      const struct timespec st = to_timespec(CLK_MonoS() + o->stall_ms * 1e-3);
      sleep_until(&st);   /* testing: a slow tick */
    }
    CTL_Tick(ctl, now, health, &out);
    MIO_Send(io, &out);
    LST_Sent(&loop_stats, CLK_MonoS() - now);   /* frames first: everything else comes after */
    after_tick(lcm, io, now, status_every, &published_transitions, &published_outcomes);
    PUB_Wake(publisher);
    /* the watchdog only hears from a loop that ticks and reads its input */
    if (watchdog > 0 && now - last_pet >= watchdog / 4 && !lcm_failed) {
      SYS_Notify("WATCHDOG=1");
      last_pet = now;
    }
    if (o->duration > 0 && now - start >= o->duration)
      break;
    next += period;
    now = CLK_MonoS();
    if (now > next) {   /* overrun: skip the missed ticks, never catch up */
      const double missed = floor((now - next) / period) + 1.0;
      loop_stats.overruns += (uint64_t)missed;
      next += missed * period;
    }
  }
}

/* Shutdown: damping, a period, then disable frames to every motor; the
 * last status. */
static void shut_down(ith *lcm, mio *io)
{
  SYS_Notify("STOPPING=1");
  SYS_Log(SYS_NOTICE, "%s: damping, then disabling every motor",
          CLI_stop == SIGTERM ? "SIGTERM" : CLI_stop == SIGINT ? "SIGINT" : "end of run");
  const double now = CLK_MonoS();
  CTL_Shutdown(ctl, now, 0, &out);
  MIO_Send(io, &out);
  const struct timespec pause = to_timespec(now + 1.0 / cf.set.rate_hz);
  sleep_until(&pause);
  CTL_Shutdown(ctl, CLK_MonoS(), 1, &out);
  MIO_Send(io, &out);
  log_events(ctl);
  LST_Close(&loop_stats);
  fill_status(ctl, &cf, io, lcm, &loop_stats, CLK_MonoS(), &status_msg, status_text, sizeof status_text);
  PUB_Status(publisher, &status_msg);
  PUB_Wake(publisher);
  log_publisher_drops();
  const ctl_counters *n = CTL_Counters(ctl);
  SYS_Log(SYS_INFO, "stopped after %lld ticks: %llu overruns, max wake-up latency %.0f us, "
             "max wake to frames sent %.0f us, %lld body states (%lld used, %lld superseded, "
             "%lld rejected; %llu more dropped before the loop took them)",
          (long long)CTL_Ticks(ctl), (unsigned long long)loop_stats.overruns,
          loop_stats.window_max_all * 1e6, loop_stats.send_max_all * 1e6, (long long)n->inputs_received,
          (long long)n->inputs_used, (long long)n->inputs_superseded,
          (long long)(n->inputs_received - n->inputs_used - n->inputs_superseded),
          (unsigned long long)ITH_Dropped(lcm));
}

/* The daemon proper: its helper threads, then the loop on this thread
 * until a signal or --duration, then the shutdown. Returns the exit
 * status. A helper that does not stop keeps what it uses: *io (the bus
 * keeper's) and the gate (the gate thread's) are then set NULL, not to be
 * freed under it. */
static int run_daemon(const options *o, mio **io)
{
  char err[512];
  HTH_SetCpu(cf.set.helper_cpu);
  SYS_StartLogger();
  ith *lcm = ITH_Start(cf.set.lcm_url, gate, err, sizeof err);
  bkp *keeper = lcm ? BKP_Start(*io, 1.0 / cf.set.status_hz, err, sizeof err) : NULL;
  publisher = keeper ? PUB_Start(ITH_Lio(lcm), err, sizeof err) : NULL;
  if (publisher) {
    const int prio = publisher_priority(&cf.set);
    const int rc = PUB_SetPriority(publisher, prio);
    if (rc != 0)
      SYS_Log(SYS_WARNING, "LCM publisher thread: SCHED_FIFO priority %d not applied (%s): on the "
              "normal scheduler", prio, strerror(rc));
  }
  if (!publisher) {
    SYS_Log(SYS_ERR, "%s", err);
    if (BKP_Stop(keeper) != 0)
      *io = NULL;
    if (ITH_Stop(lcm) != 0)
      gate = NULL;
    SYS_StopLogger();
    return 1;
  }
  if (DSET_LcmTtl(cf.set.lcm_url) > 0)
    SYS_Log(SYS_WARNING, "LCM URL %s: ttl=%d: body states and commands may come from, and "
            "status go to, other hosts", cf.set.lcm_url, DSET_LcmTtl(cf.set.lcm_url));
  set_up_process();   /* the loop thread's: the others were started before it */
  SYS_DeferLogs();
  LST_Init(&loop_stats);
  CTL_SetClock(ctl, CLK_MonoNs);
  SYS_Log(SYS_NOTICE, "hexforced %s: %d bus(es), %g Hz, LCM %s, state %s%s", HEXFORCE_VERSION,
          cf.map.nbus, cf.set.rate_hz, cf.set.lcm_url, SAF_StateName(CTL_State(ctl)),
          CTL_State(ctl) == SAF_ESTOP ? ": latched before the restart, waiting for clear_fault"
          : cf.set.auto_enable ? " (auto_enable)" : ": waiting for an enable command");
  SYS_Notify(CTL_State(ctl) == SAF_ESTOP ? "READY=1\nSTATUS=ESTOP" : "READY=1\nSTATUS=IDLE");
  run_loop(o, lcm, *io);
  shut_down(lcm, *io);
  /* the publisher first: it publishes on the LCM thread's instance */
  if (PUB_Stop(publisher) != 0) {
    /* a send stuck: it keeps the LCM instance, so the LCM thread stays too */
    SYS_Log(SYS_WARNING, "the LCM publisher thread did not stop: left running");
    gate = NULL;
  } else if (ITH_Stop(lcm) != 0) {
    gate = NULL;
  }
  publisher = NULL;
  if (BKP_Stop(keeper) != 0)
    *io = NULL;
  SYS_StopLogger();
  return 0;
}

int main(int argc, char **argv)
{
  options o;
  const int parsed = parse_options(argc, argv, &o);
  if (parsed <= 0)
    return parsed == 0 ? 0 : EXIT_CONFIG;
  if (o.json && !o.check_config) {
    fprintf(stderr, "hexforced: --json goes with --check-config\n");
    return EXIT_CONFIG;
  }
  if (load_configuration(&o, &cf, o.check_config || o.print_config) != 0) {
    if (o.json)
      BJ_Print(json_pack("{s:s, s:b}", "config", o.config, "ok", 0));   /* the reason on stderr */
    return EXIT_CONFIG;
  }
  if (o.print_config) {
    print_config(&o, &cf);
    return 0;
  }
  if (o.check_config && o.json)
    return report_check_json(&o);
  if (o.check_config) {
    report_check(&o);
    return report_state_check() == 0 ? 0 : EXIT_CONFIG;
  }
  if (start_controller(&o) != 0)
    return EXIT_CONFIG;
  int dry_fd;
  mio *io = open_motor_io(&o, &dry_fd);
  if (!io) {
    if (dry_fd >= 0)
      close(dry_fd);
    CGT_Finalise(gate);
    CTL_Finalise(ctl);
    return 1;
  }
  int rc = 0;
  if (o.input_log) {
    rc = run_input_log(o.input_log, io);
  } else {
    rc = run_daemon(&o, &io);
  }
  MIO_Close(io);
  if (dry_fd >= 0)
    close(dry_fd);
  if (gate)
    CGT_Finalise(gate);
  CTL_Finalise(ctl);
  return rc;
}
