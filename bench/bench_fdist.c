/*
 * hexforce-bench: timing of FD_Solve (IK, Jacobians, assembly and solve)
 * on >= 10,000 random feasible problems per set, one solve per problem as
 * the daemon makes it (--repeat N: the fastest of N), with its solve stage
 * alone beside it (fd_result.stage_ns: the reduced method's or the QP's
 * solver proper); median and p99 printed and written as JSON. Baselines in
 * the same run: the exact QP on the reduced method's problems (whose
 * dumps carry the reduced method's times on the same problem), and cold on
 * the warm set's problems; the script bench/compare_solvers.py adds DAQP
 * and OSQP on the dumped QPs.
 *
 * usage: hexforce-bench [--robot FILE] [--count N] [--json OUT] [--dump DIR] [--set NAME]
 *                       [--repeat N]
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli/cli.h"
#include "config/robot_config.h"
#include "control/kinematics.h"
#include "control/qp.h"
#include "bench_util.h"
#include "problem_gen.h"

typedef struct {
  const char *name;
  pg_kind kind;
  hf_method method;
  int facets;
  hf_friction friction;
  int warm;          /* 1: a drifting sequence solved warm */
  double tau_max;    /* > 0: overrides the model's torque limits */
  double mu;         /* > 0: overrides the model's friction */
  int pair;          /* >= 0: the reduced set whose very problems this QP set solves, -1: none */
  int seed_of;       /* >= 0: the set whose problems this one solves too (like with like), -1: its own */
} bench_set;

#define PYR HF_FRICTION_PYRAMID
#define CONE HF_FRICTION_CONE
/* The "tight" sets use limits at which torque and friction rows bind on the
 * six-leg stance (with 18 N m none do, and the QP is equality-only). The
 * cone sets solve the very problems of the 8-facet pyramid's sets (the
 * cone holds every problem the pyramid does): the cost of friction to the
 * true cone, like with like. */
static const bench_set sets[] = {
  {"reduced-tripod", PG_TRIPOD, HF_METHOD_REDUCED, 4, PYR, 0, 0, 0, -1, -1},
  {"reduced-double", PG_DOUBLE, HF_METHOD_REDUCED, 4, PYR, 0, 0, 0, -1, -1},
  {"qp-on-reduced-tripods", PG_TRIPOD, HF_METHOD_QP, 4, PYR, 0, 0, 0, 0, -1},   /* baselines for the two */
  {"qp-on-reduced-double", PG_DOUBLE, HF_METHOD_QP, 4, PYR, 0, 0, 0, 1, -1},
  {"exact-tripod", PG_TRIPOD, HF_METHOD_QP, 4, PYR, 0, 0, 0, -1, -1},
  {"exact-six-8facet-cold", PG_SIX, HF_METHOD_QP, 8, PYR, 0, 0, 0, -1, -1},
  {"exact-six-8facet-warm", PG_SIX, HF_METHOD_QP, 8, PYR, 1, 0, 0, -1, -1},
  {"exact-six-tight-cold", PG_SIX, HF_METHOD_QP, 8, PYR, 0, 6.0, 0.3, -1, -1},
  {"exact-six-tight-warm", PG_SIX, HF_METHOD_QP, 8, PYR, 1, 6.0, 0.3, -1, -1},
  {"exact-six-cone-cold", PG_SIX, HF_METHOD_QP, 4, CONE, 0, 0, 0, -1, 5},
  {"exact-six-cone-warm", PG_SIX, HF_METHOD_QP, 4, CONE, 1, 0, 0, -1, 6},
  {"exact-six-tight-cone-cold", PG_SIX, HF_METHOD_QP, 4, CONE, 0, 6.0, 0.3, -1, 7},
  {"exact-six-tight-cone-warm", PG_SIX, HF_METHOD_QP, 4, CONE, 1, 6.0, 0.3, -1, 8},
};
#define NSETS (int)(sizeof sets / sizeof sets[0])

/* One QP as a JSON line for compare_solvers.py: minimise 1/2 x'Hx + f'x,
 * A_eq x = b_eq, A_in x <= b_in. */
/* One problem's times, ns: the whole FD_Solve, and its solve stage. */
typedef struct {
  long long whole, solve;
} times;

/* The reduced sets' times per problem, for the QP sets that re-solve their
 * problems (the dump carries both, so that DAQP's time on a tripod's QP
 * meets the reduced method's on the same tripod). */
static times *reduced_times[2];

static void dump_qp(FILE *f, const char *set, const fd_qp_view *v, const double *x, times t,
                    const times *reduced)
{
  const int n = v->n;
  const qp_row *rows = v->rows;
  fprintf(f, "{\"set\":\"%s\",\"n\":%d,\"H\":[", set, n);
  for (int i = 0; i < n; i++) {
    fprintf(f, "%s[", i ? "," : "");
    for (int k = 0; k < n; k++)
      fprintf(f, "%s%.17g", k ? "," : "", v->H[k * n + i]);
    fputc(']', f);
  }
  fprintf(f, "],\"f\":[");
  for (int i = 0; i < n; i++)
    fprintf(f, "%s%.17g", i ? "," : "", v->g[i]);
  fprintf(f, "],\"A_eq\":[");
  for (int e = 0; e < v->meq; e++) {
    fprintf(f, "%s[", e ? "," : "");
    for (int i = 0; i < n; i++)
      fprintf(f, "%s%.17g", i ? "," : "", v->aeq[e * n + i]);
    fputc(']', f);
  }
  fprintf(f, "],\"b_eq\":[");
  for (int e = 0; e < v->meq; e++)
    fprintf(f, "%s%.17g", e ? "," : "", v->beq[e]);
  fprintf(f, "],\"A_in\":[");
  for (int r = 0; r < v->nineq; r++) {
    fprintf(f, "%s[", r ? "," : "");
    for (int i = 0; i < n; i++) {
      const int c = i - 3 * rows[r].block;
      fprintf(f, "%s%.17g", i ? "," : "", c >= 0 && c < 3 ? rows[r].a[c] : 0.0);
    }
    fputc(']', f);
  }
  fprintf(f, "],\"b_in\":[");
  for (int r = 0; r < v->nineq; r++)
    fprintf(f, "%s%.17g", r ? "," : "", rows[r].ub);
  fprintf(f, "],\"x\":[");
  for (int i = 0; i < n; i++)
    fprintf(f, "%s%.17g", i ? "," : "", x[i]);
  fprintf(f, "],\"ns\":%lld,\"solve_ns\":%lld", t.whole, t.solve);
  if (reduced)
    fprintf(f, ",\"reduced_ns\":%lld,\"reduced_solve_ns\":%lld", reduced->whole, reduced->solve);
  fputs("}\n", f);
}

static int64_t clock_ns(void)
{
  return (int64_t)CLK_MonoNs();
}

/* The run: its options, its buffers (count entries each), its output. */
typedef struct {
  const char *robot_path, *json_path, *dump_dir, *only;
  long count;
  int dump_count, repeat;
  hf_robot base;
  fd_solver *solver, *gen_solver;
  fd_problem *problems;
  long long *ns, *stage, *cert;
  times *t;
  FILE *json;
} bench_run;

static const char usage[] = "usage: hexforce-bench [--robot FILE] [--count N] [--json OUT] [--dump DIR]"
                            " [--dump-count N] [--set NAME] [--repeat N]\n";

static void print_usage(FILE *f) { fputs(usage, f); }

static const cli_option OPTIONS[] = {
    {.name = "robot", .kind = CLI_STRING, .offset = offsetof(bench_run, robot_path)},
    {.name = "json", .kind = CLI_STRING, .offset = offsetof(bench_run, json_path)},
    {.name = "dump", .kind = CLI_STRING, .offset = offsetof(bench_run, dump_dir)},
    {.name = "set", .kind = CLI_STRING, .offset = offsetof(bench_run, only)},
    {.name = "count", .kind = CLI_LONG, .offset = offsetof(bench_run, count), .min = 100, .max = 10000000,
     .expect = "100..10000000 problems"},
    {.name = "dump-count", .kind = CLI_INT, .offset = offsetof(bench_run, dump_count), .min = 0,
     .max = 10000000, .expect = "0..10000000 problems"},
    {.name = "repeat", .kind = CLI_INT, .offset = offsetof(bench_run, repeat), .min = 1, .max = 100,
     .expect = "1..100 solves a problem"},
};
static const cli_spec SPEC = CLI_SPEC("hexforce-bench", print_usage, OPTIONS);

/* Returns -1 to go on, else the exit status (said). */
static int parse_args(int argc, char **argv, bench_run *r)
{
  r->robot_path = RCFG_DefaultPath();
  r->count = 10000;
  r->dump_count = 2000;
  r->repeat = 1;   /* a single solve, as the daemon makes it */
  const int first = CLI_Parse(&SPEC, argc, argv, r);
  if (first <= 0) return first == 0 ? 0 : 2;
  if (first < argc) return CLI_Fail(&SPEC, "unexpected argument '%s'", argv[first]);
  return -1;
}

/* The robot, the solvers, the buffers, the JSON file. 0, or 2 (said). */
static int set_up(bench_run *r)
{
  char err[512];
  if (RCFG_Load(r->robot_path, &r->base, err, sizeof err) != 0) {
    fprintf(stderr, "hexforce-bench: %s\n", err);
    return 2;
  }
  const size_t n = (size_t)r->count;
  r->solver = FD_Create();
  r->gen_solver = FD_Create();
  r->problems = malloc(sizeof *r->problems * n);
  r->ns = malloc(sizeof *r->ns * n);
  r->stage = malloc(sizeof *r->stage * n);
  r->cert = malloc(sizeof *r->cert * n);
  r->t = malloc(sizeof *r->t * n);
  reduced_times[0] = malloc(sizeof(times) * n);
  reduced_times[1] = malloc(sizeof(times) * n);
  if (!r->solver || !r->gen_solver || !r->problems || !r->ns || !r->stage || !r->cert || !r->t || !reduced_times[0] ||
      !reduced_times[1]) {
    fprintf(stderr, "hexforce-bench: out of memory\n");
    return 2;
  }
  r->json = r->json_path ? fopen(r->json_path, "w") : NULL;
  if (r->json_path && !r->json) {
    fprintf(stderr, "hexforce-bench: %s: %s\n", r->json_path, strerror(errno));
    return 2;
  }
  if (r->json)
    fprintf(r->json, "{\"robot\":\"%s\",\"count\":%ld,\"sets\":[", r->robot_path, r->count);
  FD_SetClock(r->solver, clock_ns);
  return 0;
}

/* The set's robot: the base with its facets, tau_max and mu. */
static hf_robot set_robot(const bench_run *r, const bench_set *bs)
{
  hf_robot robot = r->base;
  robot.pyramid_facets = bs->facets;
  robot.friction = bs->friction;
  for (int j = 0; j < HF_LEGS && bs->tau_max > 0.0; j++)
    for (int i = 0; i < HF_JOINTS; i++)
      robot.leg[j].tau_max[i] = bs->tau_max;
  if (bs->mu > 0.0)
    robot.mu = bs->mu;
  return robot;
}

/* count problems the set's method solves (a warm set: sequences of 100,
 * each drifting one cycle a problem; the reduced set and its QP baseline
 * the same problems, those both methods solve: the pyramid is inside the
 * cone, so a few reduced-feasible tripods are QP-infeasible). Returns 0, or
 * 1 (said) if too few were found. */
static int generate_problems(bench_run *r, int si, const hf_robot *robot)
{
  const bench_set *bs = &sets[si];
  pg_rng rng;
  /* the baseline set solves the very problems of the reduced set */
  PG_Seed(&rng, 1000 + (uint64_t)(bs->pair >= 0 ? bs->pair : bs->seed_of >= 0 ? bs->seed_of : si));
  fd_result res;
  long have = 0, attempts = 0;
  while (have < r->count && attempts < 20 * r->count) {
    attempts++;
    fd_problem pb;
    if (bs->warm && have % 100 != 0) {
      pb = r->problems[have - 1];
      for (int j = 0; j < HF_LEGS; j++)
        pb.feet[j][0] -= 0.04 / 500.0;   /* 0.04 m/s at 500 Hz */
      for (int i = 0; i < 6; i++)
        pb.load[i] += PG_Uniform(&rng, -0.2, 0.2);
    } else if (PG_Random(&rng, robot, r->gen_solver, bs->kind, &pb) != 0) {
      continue;
    }
    const int paired = bs->method == HF_METHOD_REDUCED || bs->pair >= 0;
    int keep = FD_Solve(r->gen_solver, robot, &pb, paired ? HF_METHOD_REDUCED : bs->method, &res) == FD_OK &&
               (!paired || FD_Solve(r->gen_solver, robot, &pb, HF_METHOD_QP, &res) == FD_OK);
    if (keep && bs->seed_of >= 0) {   /* only what the other set solves: its very problems */
      const hf_robot other = set_robot(r, &sets[bs->seed_of]);
      keep = FD_Solve(r->gen_solver, &other, &pb, sets[bs->seed_of].method, &res) == FD_OK;
    }
    if (!keep) {
      if (bs->warm && have % 100 != 0)
        have -= have % 100;   /* restart the sequence */
      continue;
    }
    r->problems[have++] = pb;
  }
  if (have < r->count) {
    fprintf(stderr, "hexforce-bench: %s: only %ld feasible problems\n", bs->name, have);
    return 1;
  }
  return 0;
}

/* Problem i timed: the fastest of --repeat solves (a warm solve always warm
 * from the previous problem of its sequence, re-solved untimed first, never
 * from itself), into the run's buffers. Returns its status. */
static fd_status time_problem(bench_run *r, int si, const hf_robot *robot, long i, fd_result *res)
{
  const bench_set *bs = &sets[si];
  /* the daemon solves a state it has just written: time it from cache,
   * not from a 4 MB array of problems */
  const fd_problem pb = r->problems[i];
  const int first_of_sequence = bs->warm && i % 100 == 0;
  fd_status st = FD_OK;
  long long best = -1, best_stage = 0, best_cert = 0;
  for (int rep = 0; rep < r->repeat; rep++) {
    if (bs->warm) {
      FD_ResetWarmStart(r->solver);
      if (!first_of_sequence)
        FD_Solve(r->solver, robot, &r->problems[i - 1], bs->method, res);
    }
    const long long t0 = CLK_MonoNs();
    st = FD_Solve(r->solver, robot, &pb, bs->method, res);
    const long long t1 = CLK_MonoNs();
    if (best < 0 || t1 - t0 < best) {
      best = t1 - t0;
      best_stage = res->stage_ns[FD_STAGE_SOLVE];
      best_cert = res->stage_ns[FD_STAGE_CERTIFICATE];
    }
  }
  r->ns[i] = best;
  r->stage[i] = best_stage;
  r->cert[i] = best_cert;
  r->t[i] = (times){best, best_stage};
  if (bs->method == HF_METHOD_REDUCED && si < 2)
    reduced_times[si][i] = r->t[i];
  return st;
}

/* Problem i's QP into the dump (the DAQP comparison's input). */
static void dump_problem(bench_run *r, int si, long i, const fd_result *res, FILE *dump)
{
  const bench_set *bs = &sets[si];
  fd_qp_view v;
  double x[QP_MAX_N];
  int a = 0;
  for (int j = 0; j < HF_LEGS; j++)
    if (r->problems[i].mode[j] == HF_MODE_STANCE)
      for (int c = 0; c < 3; c++)
        x[a++] = res->forces[j][c];
  if (FD_LastQP(r->solver, &v) == 0)
    dump_qp(dump, bs->name, &v, x, r->t[i], bs->pair >= 0 ? &reduced_times[bs->pair][i] : NULL);
}

/* Each set's median whole path, ns (0: not run), for the like-with-like
 * lines after the table. */
static long long set_median[NSETS];

/* The cost of the cone: each cone set's median against the pyramid set
 * whose problems it solved, in this run (issue 30's bound: 1.5 x the
 * 8-facet cold solve). */
static void report_cone_cost(void)
{
  int header = 0;
  for (int si = 0; si < NSETS; si++) {
    const int b = sets[si].seed_of;
    if (b < 0 || !set_median[si] || !set_median[b])
      continue;
    if (!header++)
      printf("\nfriction to the true cone, like with like (the same problems, this run):\n");
    const double ratio = (double)set_median[si] / (double)set_median[b];
    printf("  %-26s median %6lld ns = %.2f x %s's %lld ns%s\n", sets[si].name, set_median[si], ratio,
           sets[b].name, set_median[b], sets[b].warm ? "" : ratio <= 1.5 ? "  (bound 1.5: met)" : "  (bound 1.5: MISSED)");
  }
}

/* The set's line (and JSON object) from its sorted times. */
static void report_set(bench_run *r, int si, long iters)
{
  const bench_set *bs = &sets[si];
  const long count = r->count;
  qsort(r->ns, (size_t)count, sizeof *r->ns, cmp_ll);
  qsort(r->stage, (size_t)count, sizeof *r->stage, cmp_ll);
  qsort(r->cert, (size_t)count, sizeof *r->cert, cmp_ll);
  const long long med = r->ns[count / 2], p99 = r->ns[(long)(0.99 * (double)(count - 1))],
                  mx = r->ns[count - 1], solve_med = r->stage[count / 2], cert_med = r->cert[count / 2],
                  cert_p99 = r->cert[(long)(0.99 * (double)(count - 1))];
  set_median[si] = med;
  printf("%-24s %8ld %10lld %10lld %10lld %10lld %8.1f %10lld %10lld\n", bs->name, count, med, p99, mx, solve_med,
         (double)iters / (double)count, cert_med, cert_p99);
  if (r->json)
    fprintf(r->json, "%s{\"set\":\"%s\",\"repeat\":%d,\"problems\":%ld,\"median_ns\":%lld,\"p99_ns\":%lld,"
                     "\"max_ns\":%lld,\"solve_median_ns\":%lld,\"mean_iterations\":%.2f,"
                     "\"certificate_median_ns\":%lld,\"certificate_p99_ns\":%lld}",
            si ? "," : "", bs->name, r->repeat, count, med, p99, mx, solve_med, (double)iters / (double)count,
            cert_med, cert_p99);
}

/* One set: its problems, an untimed pass (caches, branch predictors),
 * every problem timed, its figures. Returns 0, or the exit status. */
static int run_set(bench_run *r, int si)
{
  const bench_set *bs = &sets[si];
  const hf_robot robot = set_robot(r, bs);
  if (generate_problems(r, si, &robot) != 0)
    return 1;
  FD_SetWarmStart(r->solver, bs->warm);
  FILE *dump = NULL;
  if (r->dump_dir && bs->method == HF_METHOD_QP) {
    char path[1024];
    snprintf(path, sizeof path, "%s/%s.jsonl", r->dump_dir, bs->name);
    if (!(dump = fopen(path, "w"))) {
      fprintf(stderr, "hexforce-bench: %s: %s\n", path, strerror(errno));
      return 2;
    }
  }
  fd_result res;
  long iters = 0;
  for (long i = 0; i < r->count && i < 1000; i++)
    FD_Solve(r->solver, &robot, &r->problems[i], bs->method, &res);
  FD_ResetWarmStart(r->solver);
  for (long i = 0; i < r->count; i++) {
    const fd_status st = time_problem(r, si, &robot, i, &res);
    iters += res.qp_iterations;
    if (st != FD_OK) {
      fprintf(stderr, "hexforce-bench: %s: problem %ld became infeasible\n", bs->name, i);
      return 1;
    }
    if (dump && i < r->dump_count && !(bs->warm && i % 100 == 0))
      dump_problem(r, si, i, &res, dump);
  }
  if (dump)
    fclose(dump);
  report_set(r, si, iters);
  return 0;
}

/* Baseline in the same run: the cost of reading the clock twice, which
 * every figure above includes. */
static void clock_baseline(bench_run *r)
{
  for (long i = 0; i < r->count; i++) {
    long long best = -1;
    for (int rep = 0; rep < r->repeat; rep++) {
      const long long t0 = CLK_MonoNs();
      const long long t1 = CLK_MonoNs();
      if (best < 0 || t1 - t0 < best)
        best = t1 - t0;
    }
    r->ns[i] = best;
  }
  qsort(r->ns, (size_t)r->count, sizeof *r->ns, cmp_ll);
  printf("%-24s %8ld %10lld %10lld %10lld %10s %8s   (baseline: timer overhead)\n", "clock", r->count,
         r->ns[r->count / 2], r->ns[(long)(0.99 * (double)(r->count - 1))], r->ns[r->count - 1], "-", "-");
}

/* Baseline in the same run: what six-leg IK and Jacobians alone cost
 * (part of every FD_Solve above). */
static void ik_baseline(bench_run *r)
{
  pg_rng rng;
  PG_Seed(&rng, 77);
  for (long i = 0; i < r->count; i++)
    PG_Random(&rng, &r->base, NULL, PG_TRIPOD, &r->problems[i]);
  double q[HF_LEGS][HF_JOINTS], jac[HF_LEGS][3][HF_JOINTS];
  kin_status kst[HF_LEGS];
  int bad[HF_LEGS];
  volatile double sink = 0.0;
  for (long i = 0; i < r->count; i++) {
    const fd_problem pb = r->problems[i];
    long long best = -1;
    for (int rep = 0; rep < r->repeat; rep++) {
      const long long t0 = CLK_MonoNs();
      KIN_InverseAll(&r->base, pb.feet, q, jac, kst, bad);
      const long long t1 = CLK_MonoNs();
      if (best < 0 || t1 - t0 < best)
        best = t1 - t0;
    }
    r->ns[i] = best;
    sink += q[0][0];
  }
  (void)sink;
  qsort(r->ns, (size_t)r->count, sizeof *r->ns, cmp_ll);
  const long long med = r->ns[r->count / 2], p99 = r->ns[(long)(0.99 * (double)(r->count - 1))];
  printf("%-24s %8ld %10lld %10lld %10lld %10s %8s   (baseline: part of each solve)\n",
         "ik-six-legs", r->count, med, p99, r->ns[r->count - 1], "-", "-");
  if (r->json)
    fprintf(r->json, ",{\"set\":\"ik-six-legs\",\"problems\":%ld,\"median_ns\":%lld,"
                     "\"p99_ns\":%lld}", r->count, med, p99);
}

int main(int argc, char **argv)
{
  bench_run r = {0};
  const int parsed = parse_args(argc, argv, &r);
  if (parsed >= 0)
    return parsed;
  if (set_up(&r) != 0)
    return 2;
  printf("hexforce-bench: %s, %ld feasible problems per set, FD_Solve wall time "
         "(IK + Jacobians + assembly + solve + certificate), %s; solve, cert: its solve stage and its\n"
         "optimality certificate alone (stage_ns)\n\n",
         r.robot_path, r.count, r.repeat == 1 ? "one solve per problem" : "the fastest of --repeat per problem");
  printf("%-24s %8s %10s %10s %10s %10s %8s %10s %10s\n", "set", "problems", "median ns", "p99 ns", "max ns",
         "solve ns", "iters", "cert ns", "cert p99");
  for (int si = 0; si < NSETS; si++) {
    if (r.only && strcmp(r.only, sets[si].name) != 0)
      continue;
    const int rc = run_set(&r, si);
    if (rc != 0)
      return rc;
  }
  report_cone_cost();
  if (!r.only || strcmp(r.only, "clock") == 0)
    clock_baseline(&r);
  if (!r.only || strcmp(r.only, "ik-six-legs") == 0)
    ik_baseline(&r);
  if (r.json) {
    fprintf(r.json, "]}\n");
    fclose(r.json);
  }
  free(r.problems);
  free(r.ns);
  FD_Destroy(r.solver);
  FD_Destroy(r.gen_solver);
  return 0;
}
