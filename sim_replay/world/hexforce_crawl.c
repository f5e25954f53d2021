/*
 * hexforce-crawl: the paper's crawl solved offline, tick by tick, through
 * the same FD_Solve the daemon will call; prints a table of the gait and a
 * summary (statuses, equilibrium residual, torque use, force continuity at
 * the phase switches, solve time). Exit status 0 when every tick is
 * feasible, 1 when some are not, 2 on a usage or model error.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli/cli.h"
#include "cli/clock.h"
#include "config/robot_config.h"
#include "sim_replay/world/paper_crawl.h"

typedef struct {
  const hf_robot *robot;
  double every;          /* table row interval, s */
  double next_row;
  long rows, failures_shown;
  long ok, ticks;
  long status_count[5];
  double max_residual, max_tau_ratio;
  double prev_forces[HF_LEGS][3];
  int prev_phase, have_prev;
  double max_step_within, max_step_switch;
  long long *ns;
  char first_reason[256];
  double first_fail_t;
} crawl_stats;

static void on_tick(const pc_tick *tk, void *vctx)
{
  crawl_stats *cs = vctx;
  const fd_result *r = tk->result;
  const pc_state *st = tk->state;
  cs->ns[tk->index] = tk->solve_ns;
  cs->ticks++;
  cs->status_count[r->status]++;
  if (r->status == FD_OK) {
    cs->ok++;
    cs->max_residual = fmax(cs->max_residual, r->residual);
    for (int j = 0; j < HF_LEGS; j++)
      for (int i = 0; i < HF_JOINTS; i++)
        cs->max_tau_ratio = fmax(cs->max_tau_ratio,
                                 fabs(r->torques[j][i]) / cs->robot->leg[j].tau_max[i]);
  } else if (cs->first_reason[0] == '\0') {
    FD_DescribeResult(r, cs->first_reason, sizeof cs->first_reason);
    cs->first_fail_t = tk->t;
  }
  /* per-tick force change: within a phase vs across a switch */
  if (cs->have_prev) {
    double step = 0.0;
    for (int j = 0; j < HF_LEGS; j++)
      for (int c = 0; c < 3; c++)
        step = fmax(step, fabs(r->forces[j][c] - cs->prev_forces[j][c]));
    if ((int)st->phase == cs->prev_phase)
      cs->max_step_within = fmax(cs->max_step_within, step);
    else
      cs->max_step_switch = fmax(cs->max_step_switch, step);
  }
  memcpy(cs->prev_forces, r->forces, sizeof cs->prev_forces);
  cs->prev_phase = (int)st->phase;
  cs->have_prev = 1;

  const int show_failure = r->status != FD_OK && cs->failures_shown < 3;
  if (tk->t + 1e-9 >= cs->next_row || show_failure) {
    if (tk->t + 1e-9 >= cs->next_row)
      cs->next_row += cs->every;
    if (show_failure)
      cs->failures_shown++;
    if (cs->rows++ % 20 == 0)
      printf("%6s  %-19s %5s  %-7s %-11s %7s %7s %7s %7s %7s %7s %8s %9s\n", "t [s]", "phase",
             "delta", "method", "status", "fz1", "fz2", "fz3", "fz4", "fz5", "fz6", "max|tau|",
             "residual");
    double tmax = 0.0;
    for (int j = 0; j < HF_LEGS; j++)
      for (int i = 0; i < HF_JOINTS; i++)
        tmax = fmax(tmax, fabs(r->torques[j][i]));
    printf("%6.3f  %-19s %5.3f  %-7s %-11s", tk->t, PC_PhaseName(st->phase), st->delta,
           ROB_MethodName(r->method), FD_StatusName(r->status));
    for (int j = 0; j < HF_LEGS; j++)
      printf(" %7.2f", r->forces[j][2]);
    printf(" %8.3f %9.2e\n", tmax, r->residual);
    if (r->status != FD_OK) {
      char why[256];
      FD_DescribeResult(r, why, sizeof why);
      printf("        reason: %s\n", why);
    }
  }
}

static int cmp_ll(const void *a, const void *b)
{
  const long long x = *(const long long *)a, y = *(const long long *)b;
  return (x > y) - (x < y);
}

static void usage(FILE *f)
{
  fprintf(f, "usage: hexforce-crawl [--config FILE] [--rate HZ] [--cycles N] [--every S]\n"
             "                      [--method auto|reduced|qp|pinv] [--smooth-delta]\n"
             "  Solves the paper's crawl offline and prints the gait table.\n"
             "  --config FILE  robot model (YAML; a path, or an installed model's name);\n"
             "                 default: the daemon's, %s,\n"
             "                 where this command is installed and it exists; else\n"
             "                 %s (--robot FILE: the same)\n"
             "  --version, --help\n", RCFG_DaemonConfigPath(), RCFG_DefaultPath());
}

typedef struct {
  const char *robot;
  double rate, cycles, every;
  hf_method method;
  int smooth_delta;
} options;

static int parse_method(void *opts, const char *v)
{
  static const struct { const char *name; hf_method method; } METHODS[] = {
      {"auto", HF_METHOD_AUTO}, {"reduced", HF_METHOD_REDUCED}, {"qp", HF_METHOD_QP}, {"pinv", HF_METHOD_PINV}};
  for (size_t k = 0; k < sizeof METHODS / sizeof METHODS[0]; k++)
    if (strcmp(v, METHODS[k].name) == 0) {
      ((options *)opts)->method = METHODS[k].method;
      return 0;
    }
  return -1;
}

static const cli_option OPTIONS[] = {
    {.name = "config", .kind = CLI_STRING, .offset = offsetof(options, robot)},
    {.name = "robot", .kind = CLI_STRING, .offset = offsetof(options, robot)},   /* the old name */
    {.name = "rate", .kind = CLI_DOUBLE, .offset = offsetof(options, rate), .min = 1, .max = 100000,
     .expect = "1..100000 Hz"},
    {.name = "cycles", .kind = CLI_DOUBLE, .offset = offsetof(options, cycles), .min = 0, .max = 1000,
     .flags = CLI_MIN_OPEN, .expect = "gait cycles, over 0 to 1000"},
    {.name = "every", .kind = CLI_DOUBLE, .offset = offsetof(options, every), .min = 0, .max = 1e6,
     .flags = CLI_MIN_OPEN, .expect = "seconds > 0"},
    {.name = "method", .kind = CLI_CUSTOM, .parse = parse_method, .expect = "auto, reduced, qp or pinv"},
    {.name = "smooth-delta", .kind = CLI_FLAG, .offset = offsetof(options, smooth_delta)},
};
static const cli_spec SPEC = CLI_SPEC("hexforce-crawl", usage, OPTIONS);

int main(int argc, char **argv)
{
  options o = {.robot = RCFG_ToolDefault(), .rate = 500.0, .cycles = 1.0, .every = 0.2,
               .method = HF_METHOD_AUTO};
  const int first = CLI_Parse(&SPEC, argc, argv, &o);
  if (first <= 0) return first == 0 ? 0 : 2;
  if (first < argc) return CLI_Fail(&SPEC, "unexpected argument '%s'", argv[first]);
  char found[4096];
  const char *robot_path = RCFG_FindConfig(o.robot, found, sizeof found);   /* printed as the file read */
  const double rate = o.rate, cycles = o.cycles, every = o.every;
  const hf_method method = o.method;
  pc_scenario sc;
  PC_SetPaperDefaults(&sc);
  sc.smooth_delta = o.smooth_delta;
  hf_robot robot;
  char err[512];
  if (RCFG_Load(robot_path, &robot, err, sizeof err) != 0) return CLI_Fail(&SPEC, "%s", err);
  const double duration = cycles * PC_Period(&sc);
  const long ticks = (long)floor(duration * rate + 0.5);
  crawl_stats cs;
  memset(&cs, 0, sizeof cs);
  cs.robot = &robot;
  cs.every = every;
  cs.ns = calloc((size_t)ticks + 1, sizeof *cs.ns);
  fd_solver *solver = FD_Create();
  if (!cs.ns || !solver) {
    fprintf(stderr, "hexforce-crawl: out of memory\n");
    return 2;
  }
  printf("hexforce-crawl: %s, mu = %g, tau_max = %g/%g/%g N m, %g Hz, %.1f s (%g gait cycles)\n",
         robot_path, robot.mu, robot.leg[0].tau_max[0], robot.leg[0].tau_max[1],
         robot.leg[0].tau_max[2], rate, duration, cycles);
  printf("scenario: circle R = %g m at %g m/s, h(t) = l1 + l3 + %g sin(pi t), tp = %g s, "
         "reach %g m, load F = (%g, %g, %g) N, M = (%g, %g, %g) N m\n\n",
         sc.radius, sc.speed, sc.amplitude, sc.tp, sc.reach, sc.load[0], sc.load[1], sc.load[2],
         sc.load[3], sc.load[4], sc.load[5]);
  const long failed = PC_Run(&sc, &robot, solver, rate, duration, method, CLK_MonoNs, on_tick, &cs);

  qsort(cs.ns, (size_t)cs.ticks, sizeof *cs.ns, cmp_ll);
  const long long med = cs.ns[cs.ticks / 2], p99 = cs.ns[(long)(0.99 * (double)(cs.ticks - 1))];
  printf("\nsummary: %ld ticks, %ld ok, %ld infeasible, %ld unreachable, %ld degenerate, "
         "%ld invalid\n", cs.ticks, cs.ok, cs.status_count[FD_INFEASIBLE],
         cs.status_count[FD_UNREACHABLE], cs.status_count[FD_DEGENERATE],
         cs.status_count[FD_INVALID]);
  if (cs.ok > 0)
    printf("  max equilibrium residual %.2e N, max |tau|/tau_max %.3f\n", cs.max_residual,
           cs.max_tau_ratio);
  printf("  largest per-tick force change: within a phase %.3f N, at a phase switch %.3f N\n",
         cs.max_step_within, cs.max_step_switch);
  printf("  solve time (IK + assembly + solve): median %lld ns, p99 %lld ns\n", med, p99);
  if (failed)
    printf("  first failure at t = %.3f s: %s\n", cs.first_fail_t, cs.first_reason);
  free(cs.ns);
  FD_Destroy(solver);
  return failed ? 1 : 0;
}
