/*
 * hexforce-monitor: a terminal view of a running hexforced, in the manner
 * of gpsd's gpsmon: its state and reason, faults, loop timing, input age
 * and accounting, commands, per-bus counters, and each leg's forces and
 * joint torques against their limits, redrawn at every HEXFORCE_STATUS.
 *
 *   hexforce-monitor [--lcm-url URL] [--config FILE] [--once [--json]] [--timeout S]
 *
 * --once prints one status (and the forces and torques that came with it)
 * as text, or as JSON with --json, for scripts. Exit status: 0; 1 if no
 * status came within --timeout (3 s) or LCM failed; 2 on a usage error.
 */
#include <errno.h>
#include <jansson.h>
#include <lcm/lcm.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <time.h>
#include <unistd.h>

#include "cli/cli.h"
#include "cli/clock.h"
#include "config/daemon_settings.h"
#include "config/data_path.h"
#include "config/robot_config.h"
#include "daemon/io/lcm_io.h"
#include "hexforce_force_distribution_t.h"
#include "hexforce_joint_command_t.h"
#include "hexforce_status_t.h"
#include "tools/operator_lcm.h"

/* after a status, how long --once waits for the forces and torques of the
 * same moment (published every tick, or every publish_divisor ticks) */
#define MON_COMPANION_S 0.3

/* The newest of each message, deep copies (NULL until one came). */
typedef struct {
  hexforce_status_t *status;
  hexforce_force_distribution_t *forces;
  hexforce_joint_command_t *joints;
  long statuses;
  double tau_max[HF_LEGS][HF_JOINTS];   /* from --config; 0: unknown */
} view;

static void on_status(const lcm_recv_buf_t *rb, const char *ch, const hexforce_status_t *m, void *user)
{
  (void)rb; (void)ch;
  view *v = user;
  if (v->status)
    hexforce_status_t_destroy(v->status);
  v->status = hexforce_status_t_copy(m);
  v->statuses++;
}

static void on_forces(const lcm_recv_buf_t *rb, const char *ch, const hexforce_force_distribution_t *m,
                      void *user)
{
  (void)rb; (void)ch;
  view *v = user;
  if (v->forces)
    hexforce_force_distribution_t_destroy(v->forces);
  v->forces = hexforce_force_distribution_t_copy(m);
}

static void on_joints(const lcm_recv_buf_t *rb, const char *ch, const hexforce_joint_command_t *m, void *user)
{
  (void)rb; (void)ch;
  view *v = user;
  if (v->joints)
    hexforce_joint_command_t_destroy(v->joints);
  v->joints = hexforce_joint_command_t_copy(m);
}

static const char *status_name(int s)
{
  static const char *names[] = {"ok", "infeasible", "unreachable", "degenerate", "invalid"};
  return s >= 0 && s < 5 ? names[s] : "unknown";
}

static int64_t rejected_total(const hexforce_status_t *s)
{
  int64_t n = 0;
  for (int i = 0; i < s->nrejects; i++)
    n += s->reject_count[i];
  return n;
}

/* The text view fits an 80 x 24 terminal: 22 lines of at most 80 columns
 * for six buses. A line that would be longer (a long reason, many faults)
 * is cut at the terminal's width when stdout is one (the whole of it is
 * in --once piped, and in --json). */
#define MON_COLUMNS 80
static int line_width;   /* 0: no cut (not a terminal) */

/* The terminal's width (80 if it says none), or 0 when stdout is not one. */
static int terminal_width(void)
{
  if (!isatty(STDOUT_FILENO))
    return 0;
  struct winsize ws;
  return ioctl(STDOUT_FILENO, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0 ? ws.ws_col : MON_COLUMNS;
}

static void out_line(FILE *f, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void out_line(FILE *f, const char *fmt, ...)
{
  char buf[1024];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  if (line_width > 3 && strlen(buf) > (size_t)line_width)
    snprintf(buf + line_width - 3, 4, "...");
  fprintf(f, "%s\n", buf);
}

/* A counter in at most 5 columns: 12345, 1234k, 1234M, 1234G (a long run's
 * counters must not widen the view). */
typedef struct {
  char s[16];
} count_text;

static count_text count(long long v)
{
  count_text t;
  const double a = (double)(v < 0 ? -v : v);
  if (a < 1e5)
    snprintf(t.s, sizeof t.s, "%lld", v);
  else if (a < 1e7)
    snprintf(t.s, sizeof t.s, "%.0fk", (double)v / 1e3);
  else if (a < 1e10)
    snprintf(t.s, sizeof t.s, "%.0fM", (double)v / 1e6);
  else
    snprintf(t.s, sizeof t.s, "%.0fG", (double)v / 1e9);
  return t;
}

static void print_input_and_commands(FILE *f, const hexforce_status_t *s)
{
  char age[32] = "none yet";
  if (s->input_age_us >= 0)
    snprintf(age, sizeof age, "age %.1f ms", (double)s->input_age_us * 1e-3);
  out_line(f, "input:    %s; %s received: %s used, %s superseded", age, count(s->inputs_received).s,
           count(s->inputs_used).s, count(s->inputs_superseded).s);
  char rejects[256] = "";
  size_t used = 0;
  for (int i = 0; i < s->nrejects && used < sizeof rejects; i++)
    if (s->reject_count[i])
      used += (size_t)snprintf(rejects + used, sizeof rejects - used, " (%s %s)", s->reject_reason[i],
                               count(s->reject_count[i]).s);
  out_line(f, "          %s rejected, %s dropped before the loop%s", count(rejected_total(s)).s,
           count(s->inputs_dropped).s, rejects);
  /* the kinds of refusal that happened, and the last command's outcome */
  char kinds[96] = "";
  used = 0;
  const struct { const char *name; int64_t n; } kind[3] = {
      {"unsigned", s->commands_unsigned}, {"bad MAC", s->commands_bad_mac}, {"replayed", s->commands_replayed}};
  for (int k = 0; k < 3 && used < sizeof kinds; k++)
    if (kind[k].n)
      used += (size_t)snprintf(kinds + used, sizeof kinds - used, "%s%s %s", used ? ", " : " (", kind[k].name,
                               count(kind[k].n).s);
  if (used && used < sizeof kinds)
    snprintf(kinds + used, sizeof kinds - used, ")");
  char last[160] = "";
  if (s->noutcomes > 0)
    snprintf(last, sizeof last, "; last: %s %s", OL_CommandName(s->outcome_command[s->noutcomes - 1]),
             s->outcome[s->noutcomes - 1]);
  /* all of it where it fits in 80 columns; else the last outcome before the
   * kinds' counts (which --json has, and the outcome names the latest's) */
  char base[64];
  snprintf(base, sizeof base, "commands: %s in, %s refused", count(s->commands_received).s,
           count(s->commands_rejected).s);
  if (strlen(base) + strlen(kinds) + strlen(last) <= MON_COLUMNS || !last[0])
    out_line(f, "%s%s%s", base, kinds, last);
  else
    out_line(f, "%s%s", base, last);
}

static void print_status_text(FILE *f, const hexforce_status_t *s)
{
  out_line(f, "hexforced: %s (%s)%s", OL_StateName(s->state), s->reason, s->dry_run ? " [dry run]" : "");
  char faults[768] = " none";
  size_t used = 0;
  for (int i = 0; i < s->nfaults && used < sizeof faults; i++)
    used += (size_t)snprintf(faults + used, sizeof faults - used, " %s%s", s->faults[i],
                             i + 1 < s->nfaults ? ";" : "");
  out_line(f, "faults:  %s", faults);
  out_line(f, "loop:     %.0f Hz; wake p50/p99/max %.0f/%.0f/%.0f us; sent %.0f/%.0f/%.0f us; %s over",
           s->period_us > 0 ? 1e6 / s->period_us : 0.0, s->wake_p50_us, s->wake_p99_us, s->wake_max_us,
           s->send_p50_us, s->send_p99_us, s->send_max_us, count(s->overruns).s);
  print_input_and_commands(f, s);
  out_line(f, "torque:   scale %.3g%s; e-stop: %s", s->torque_scale,
           s->torque_scale < 1.0 ? " (bring-up)" : "",
           s->estop_recorded > 0    ? "latched in the state file (survives a restart)"
           : s->estop_recorded == 0 ? "clear in the state file"
                                    : "NO STATE FILE: not kept across a restart");
  out_line(f, "setpoints: %s clamped, %s non-finite replaced; %s ticks infeasible", count(s->setpoints_clamped).s,
           count(s->setpoints_replaced).s, count(s->infeasible_ticks).s);
  out_line(f, "%-8s %9s %6s %9s %6s %5s %5s %6s %6s", "bus", "tx", "drop", "rx", "errors", "off", "pass",
           "unknwn", "load");
  for (int i = 0; i < s->ninterfaces; i++)
    out_line(f, "%-8s %9s %6s %9s %6s %5s %5s %6s %5.1f%%", s->ifname[i], count(s->tx_frames[i]).s,
             count(s->tx_dropped[i]).s, count(s->rx_frames[i]).s, count(s->error_frames[i]).s,
             count(s->bus_off[i]).s, count(s->error_passive[i]).s, count(s->unknown_frames[i]).s,
             100.0 * s->bus_load[i]);
}

/* One joint's torque against its limit in force (the configured one x the
 * daemon's torque scale): " -4.21/18   23%", 16 columns for any limit
 * below 10000 N m. */
#define TORQUE_CELL 16
static void torque_cell(const view *v, int j, int i, char *cell, size_t len)
{
  const double scale = v->status && v->status->torque_scale > 0 ? v->status->torque_scale : 1.0;
  const double lim = v->tau_max[j][i] * scale, tau = v->joints ? v->joints->tau[3 * j + i] : 0.0;
  if (!v->joints)
    snprintf(cell, len, "%*s", TORQUE_CELL, "-");
  else if (lim > 0)
    snprintf(cell, len, "%6.2f/%-4.3g %3.0f%%", tau, lim, fmin(999.0, 100.0 * fabs(tau) / lim));
  else
    snprintf(cell, len, "%*.2f", TORQUE_CELL, tau);
}

static void print_legs_text(FILE *f, const view *v)
{
  if (v->forces)
    out_line(f, "forces:   %s, %s%s%s (residual %.2g, %s, %.1f us)",
             v->forces->method == HEXFORCE_FORCE_DISTRIBUTION_T_REDUCED ? "reduced"
             : v->forces->method == HEXFORCE_FORCE_DISTRIBUTION_T_QP  ? "exact QP" : "pinv",
             status_name(v->forces->status), v->forces->reason[0] ? ": " : "", v->forces->reason,
             v->forces->residual, v->forces->certified ? "certified" : "not certified",
             (double)v->forces->solve_ns * 1e-3);
  else
    out_line(f, "forces:   none published yet");
  out_line(f, "%-3s %7s %7s %7s %*s %*s %*s", "leg", "fx N", "fy N", "fz N", TORQUE_CELL, "hip yaw N m",
           TORQUE_CELL, "femur N m", TORQUE_CELL, "knee N m");
  for (int j = 0; j < HF_LEGS; j++) {
    char fx[3][16], cell[3][24];
    for (int k = 0; k < 3; k++) {
      if (v->forces)
        snprintf(fx[k], sizeof fx[k], "%7.1f", v->forces->forces[j][k]);
      else
        snprintf(fx[k], sizeof fx[k], "%7s", "-");
      torque_cell(v, j, k, cell[k], sizeof cell[k]);
    }
    out_line(f, "%-3d %s %s %s %*s %*s %*s", j + 1, fx[0], fx[1], fx[2], TORQUE_CELL, cell[0], TORQUE_CELL,
             cell[1], TORQUE_CELL, cell[2]);
  }
}

/* One status (and the forces and torques with it) as a JSON object. */
static json_t *view_json(const view *v)
{
  const hexforce_status_t *s = v->status;
  json_t *faults = json_array(), *rejects = json_object(), *buses = json_array();
  for (int i = 0; i < s->nfaults; i++)
    json_array_append_new(faults, json_string(s->faults[i]));
  for (int i = 0; i < s->nrejects; i++)
    json_object_set_new(rejects, s->reject_reason[i], json_integer(s->reject_count[i]));
  for (int i = 0; i < s->ninterfaces; i++)
    json_array_append_new(buses, json_pack("{s:s, s:I, s:I, s:I, s:I, s:I, s:I, s:I, s:f}", "name",
                                           s->ifname[i], "tx_frames", (json_int_t)s->tx_frames[i],
                                           "tx_dropped", (json_int_t)s->tx_dropped[i], "rx_frames",
                                           (json_int_t)s->rx_frames[i], "error_frames",
                                           (json_int_t)s->error_frames[i], "bus_off", (json_int_t)s->bus_off[i],
                                           "error_passive", (json_int_t)s->error_passive[i], "unknown_frames",
                                           (json_int_t)s->unknown_frames[i], "bus_load", s->bus_load[i]));
  json_t *o = json_pack("{s:I, s:s, s:s, s:o, s:b, s:{s:f, s:f, s:f, s:f, s:f, s:f, s:f, s:I, s:I}, s:I, "
                        "s:{s:I, s:I, s:I, s:o, s:I}, s:{s:I, s:I, s:I, s:I, s:I}, s:I, s:I, s:I, s:o}",
                        "utime", (json_int_t)s->utime, "state", OL_StateName(s->state), "reason", s->reason,
                        "faults", faults, "dry_run", s->dry_run != 0, "loop", "period_us", s->period_us,
                        "wake_p50_us", s->wake_p50_us, "wake_p99_us", s->wake_p99_us, "wake_max_us",
                        s->wake_max_us, "send_p50_us", s->send_p50_us, "send_p99_us", s->send_p99_us,
                        "send_max_us", s->send_max_us, "overruns", (json_int_t)s->overruns, "ticks", (json_int_t)s->ticks,
                        "input_age_us", (json_int_t)s->input_age_us, "inputs", "received",
                        (json_int_t)s->inputs_received, "used", (json_int_t)s->inputs_used, "superseded",
                        (json_int_t)s->inputs_superseded, "rejected", rejects, "dropped",
                        (json_int_t)s->inputs_dropped, "commands", "received",
                        (json_int_t)s->commands_received, "rejected", (json_int_t)s->commands_rejected,
                        "unsigned", (json_int_t)s->commands_unsigned, "bad_mac", (json_int_t)s->commands_bad_mac,
                        "replayed", (json_int_t)s->commands_replayed, "infeasible_ticks",
                        (json_int_t)s->infeasible_ticks, "setpoints_clamped", (json_int_t)s->setpoints_clamped,
                        "setpoints_replaced", (json_int_t)s->setpoints_replaced, "buses", buses);
  json_t *outcomes = json_array();
  for (int i = 0; i < s->noutcomes; i++)
    json_array_append_new(outcomes, json_pack("{s:I, s:s, s:s}", "counter", (json_int_t)s->outcome_counter[i],
                                              "command", OL_CommandName(s->outcome_command[i]), "outcome",
                                              s->outcome[i]));
  if (!o) {
    json_decref(outcomes);
  } else if (json_object_set_new(o, "torque_scale", json_real(s->torque_scale)) != 0 ||
             json_object_set_new(o, "estop_recorded", s->estop_recorded < 0 ? json_null()
                                                      : json_boolean(s->estop_recorded > 0)) != 0 ||
             json_object_set_new(json_object_get(o, "commands"), "outcomes", outcomes) != 0) {
    json_decref(o);   /* packed whole or not at all: the caller says so */
    o = NULL;
  }
  if (v->forces) {
    json_t *f = json_array();
    for (int j = 0; j < HF_LEGS; j++)
      json_array_append_new(f, json_pack("[f, f, f]", v->forces->forces[j][0], v->forces->forces[j][1],
                                         v->forces->forces[j][2]));
    json_object_set_new(o, "forces", json_pack("{s:o, s:s, s:s, s:I}", "legs", f, "status",
                                               status_name(v->forces->status), "reason", v->forces->reason,
                                               "body_seq", (json_int_t)v->forces->body_seq));
  } else {
    json_object_set_new(o, "forces", json_null());
  }
  if (v->joints) {
    json_t *t = json_array(), *lim = json_array();
    for (int m = 0; m < 18; m++) {
      json_array_append_new(t, json_real(v->joints->tau[m]));
      json_array_append_new(lim, v->tau_max[m / 3][m % 3] > 0
                                     ? json_real(v->tau_max[m / 3][m % 3] * (s->torque_scale > 0 ? s->torque_scale : 1.0))
                                     : json_null());
    }
    json_object_set_new(o, "torques", json_pack("{s:o, s:o}", "tau", t, "tau_max", lim));
  } else {
    json_object_set_new(o, "torques", json_null());
  }
  return o;
}

static void usage(FILE *f)
{
  fprintf(f, "usage: hexforce-monitor [--lcm-url URL] [--config FILE] [--once [--json]] [--timeout S]\n"
             "  A live view of a running hexforced: state, faults, loop timing, input, commands,\n"
             "  buses, and each leg's forces and torques; redrawn at each HEXFORCE_STATUS.\n"
             "  --once         print one status (and the forces and torques with it) and exit\n"
             "  --json         with --once: as one JSON object, for scripts\n"
             "  --config FILE  the robot's configuration: torques shown against its tau_max\n"
             "                 (default: the daemon's, where this command is installed and\n"
             "                 it exists; else none: torques without limits)\n"
             "  --timeout S    how long to wait for a status (3): exit 1 if none came\n"
             "  --lcm-url URL  the daemon's LCM (default " HF_DEFAULT_LCM_URL ")\n"
             "  --version, --help\n");
}

typedef struct {
  const char *url, *config;
  int once, json;
  double timeout;
} options;

static const cli_option OPTIONS[] = {
    {.name = "lcm-url", .kind = CLI_STRING, .offset = offsetof(options, url)},
    {.name = "config", .kind = CLI_STRING, .offset = offsetof(options, config)},
    {.name = "once", .kind = CLI_FLAG, .offset = offsetof(options, once)},
    {.name = "json", .kind = CLI_FLAG, .offset = offsetof(options, json)},
    {.name = "timeout", .kind = CLI_DOUBLE, .offset = offsetof(options, timeout), .min = 0, .max = 3600,
     .flags = CLI_MIN_OPEN, .expect = "seconds, above 0, to 3600"},
};
static const cli_spec SPEC = CLI_SPEC("hexforce-monitor", usage, OPTIONS);

/* Parses argv into *o. Returns -1 to go on, else the exit status (0 after
 * --help or --version, 2 on a usage error, said). */
static int parse(int argc, char **argv, options *o)
{
  *o = (options){.url = HF_DEFAULT_LCM_URL, .timeout = 3.0};
  const int first = CLI_Parse(&SPEC, argc, argv, o);
  if (first <= 0) return first == 0 ? 0 : 2;
  if (first < argc) return CLI_Fail(&SPEC, "unexpected argument '%s'", argv[first]);
  if (o->json && !o->once) return CLI_Fail(&SPEC, "--json goes with --once");
  return -1;
}

/* Returns 0, or -1 if the JSON could not be made (said on stderr: never
 * an empty object a script would take for a status). */
static int print_view(const view *v, int json)
{
  if (json) {
    json_t *o = view_json(v);
    char *text = o ? json_dumps(o, JSON_COMPACT) : NULL;
    json_decref(o);
    if (!text) {
      fprintf(stderr, "hexforce-monitor: the status could not be written as JSON (out of memory, or a "
              "field this monitor does not know how to pack)\n");
      return -1;
    }
    printf("%s\n", text);
    free(text);
    return 0;
  }
  print_status_text(stdout, v->status);
  print_legs_text(stdout, v);
  return 0;
}

static int run(lcm_t *lcm, const options *o, view *v)
{
  double until = CLK_MonoS() + o->timeout;
  long drawn = 0;
  while (!CLI_stop) {
    if (OL_HandleUntil(lcm, until) != 0) {
      fprintf(stderr, "hexforce-monitor: LCM: receive failed\n");
      return 1;
    }
    if (v->statuses == drawn) {
      if (CLK_MonoS() >= until) {
        fprintf(stderr, "hexforce-monitor: no status from hexforced on %s within %g s (is it running, on "
                "this LCM URL?)\n", o->url, o->timeout);
        return 1;
      }
      continue;
    }
    drawn = v->statuses;
    until = CLK_MonoS() + o->timeout;
    if (o->once) {
      const double companion = CLK_MonoS() + MON_COMPANION_S;
      while ((!v->forces || !v->joints) && CLK_MonoS() < companion && !CLI_stop)
        if (OL_HandleUntil(lcm, companion) != 0)
          break;
      line_width = terminal_width();
      return print_view(v, o->json) == 0 ? 0 : 1;
    }
    line_width = terminal_width();   /* again at every redraw: the window may have changed */
    if (line_width)
      printf("\033[H\033[2J");   /* home, clear: one screen a status */
    print_view(v, 0);
    fflush(stdout);
  }
  return 0;
}

int main(int argc, char **argv)
{
  options o;
  const int prc = parse(argc, argv, &o);
  if (prc >= 0)
    return prc;
  static view v;
  if (!o.config) {   /* the daemon's own, as every tool's default (config/robot_config.h) */
    const char *daemon = DP_DaemonConfig();
    if (daemon && access(daemon, R_OK) == 0)
      o.config = daemon;
  }
  if (o.config) {
    hf_robot robot;
    char err[512];
    if (RCFG_Load(o.config, &robot, err, sizeof err) != 0)
      return CLI_Fail(&SPEC, "%s", err);
    for (int j = 0; j < HF_LEGS; j++)
      for (int i = 0; i < HF_JOINTS; i++)
        v.tau_max[j][i] = robot.leg[j].tau_max[i];
  }
  lcm_t *lcm = lcm_create(o.url);
  if (!lcm) {
    fprintf(stderr, "hexforce-monitor: LCM: cannot open '%s'\n", o.url);
    return 1;
  }
  hexforce_status_t_subscription_t *s1 = hexforce_status_t_subscribe(lcm, LIO_CH_STATUS, on_status, &v);
  hexforce_force_distribution_t_subscription_t *s2 =
    hexforce_force_distribution_t_subscribe(lcm, LIO_CH_FORCES, on_forces, &v);
  hexforce_joint_command_t_subscription_t *s3 =
    hexforce_joint_command_t_subscribe(lcm, LIO_CH_JOINT_COMMAND, on_joints, &v);
  CLI_CatchStopSignals(0);
  const int rc = run(lcm, &o, &v);
  hexforce_status_t_unsubscribe(lcm, s1);
  hexforce_force_distribution_t_unsubscribe(lcm, s2);
  hexforce_joint_command_t_unsubscribe(lcm, s3);
  lcm_destroy(lcm);
  if (v.status)
    hexforce_status_t_destroy(v.status);
  if (v.forces)
    hexforce_force_distribution_t_destroy(v.forces);
  if (v.joints)
    hexforce_joint_command_t_destroy(v.joints);
  return rc;
}
