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
  int warm;          /* 1: a drifting sequence solved warm */
  double tau_max;    /* > 0: overrides the model's torque limits */
  double mu;         /* > 0: overrides the model's friction */
  int pair;          /* >= 0: the reduced set whose very problems this QP set solves, -1: none */
} bench_set;

/* The "tight" sets use limits at which torque and friction rows bind on the
 * six-leg stance (with 18 N m none do, and the QP is equality-only). */
static const bench_set sets[] = {
  {"reduced-tripod", PG_TRIPOD, HF_METHOD_REDUCED, 4, 0, 0, 0, -1},
  {"reduced-double", PG_DOUBLE, HF_METHOD_REDUCED, 4, 0, 0, 0, -1},
  {"qp-on-reduced-tripods", PG_TRIPOD, HF_METHOD_QP, 4, 0, 0, 0, 0},   /* baselines for the two */
  {"qp-on-reduced-double", PG_DOUBLE, HF_METHOD_QP, 4, 0, 0, 0, 1},
  {"exact-tripod", PG_TRIPOD, HF_METHOD_QP, 4, 0, 0, 0, -1},
  {"exact-six-8facet-cold", PG_SIX, HF_METHOD_QP, 8, 0, 0, 0, -1},
  {"exact-six-8facet-warm", PG_SIX, HF_METHOD_QP, 8, 1, 0, 0, -1},
  {"exact-six-tight-cold", PG_SIX, HF_METHOD_QP, 8, 0, 6.0, 0.3, -1},
  {"exact-six-tight-warm", PG_SIX, HF_METHOD_QP, 8, 1, 6.0, 0.3, -1},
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
  return (int64_t)now_ns();
}

int main(int argc, char **argv)
{
  const char *robot_path = RCFG_DefaultPath(), *json_path = NULL, *dump_dir = NULL;
  const char *only = NULL;
  long count = 10000;
  int dump_count = 2000;
  int repeat = 1;   /* a single solve, as the daemon makes it */
  static const char usage[] = "usage: hexforce-bench [--robot FILE] [--count N] [--json OUT] [--dump DIR]"
                              " [--dump-count N] [--set NAME] [--repeat N]\n";
  for (int i = 1; i < argc; i++) {
    if (strcmp(argv[i], "--robot") == 0 && i + 1 < argc) robot_path = argv[++i];
    else if (strcmp(argv[i], "--json") == 0 && i + 1 < argc) json_path = argv[++i];
    else if (strcmp(argv[i], "--dump") == 0 && i + 1 < argc) dump_dir = argv[++i];
    else if (strcmp(argv[i], "--count") == 0 && i + 1 < argc) count = atol(argv[++i]);
    else if (strcmp(argv[i], "--dump-count") == 0 && i + 1 < argc) dump_count = atoi(argv[++i]);
    else if (strcmp(argv[i], "--set") == 0 && i + 1 < argc) only = argv[++i];
    else if (strcmp(argv[i], "--repeat") == 0 && i + 1 < argc) repeat = atoi(argv[++i]);
    else if (bench_info_option("hexforce-bench", argv[i], usage)) return 0;
    else {
      fprintf(stderr, "hexforce-bench: unknown or incomplete argument '%s'\n%s", argv[i], usage);
      return 2;
    }
  }
  if (count < 100 || count > 10000000 || repeat < 1 || repeat > 100) {
    fprintf(stderr, "hexforce-bench: --count must be 100..10000000, --repeat 1..100\n");
    return 2;
  }
  hf_robot base;
  char err[512];
  if (RCFG_Load(robot_path, &base, err, sizeof err) != 0) {
    fprintf(stderr, "hexforce-bench: %s\n", err);
    return 2;
  }
  fd_solver *solver = FD_Create(), *gen_solver = FD_Create();
  fd_problem *problems = malloc(sizeof *problems * (size_t)count);
  long long *ns = malloc(sizeof *ns * (size_t)count), *stage = malloc(sizeof *stage * (size_t)count);
  times *t = malloc(sizeof *t * (size_t)count);
  reduced_times[0] = malloc(sizeof(times) * (size_t)count);
  reduced_times[1] = malloc(sizeof(times) * (size_t)count);
  if (!solver || !gen_solver || !problems || !ns || !stage || !t || !reduced_times[0] || !reduced_times[1]) {
    fprintf(stderr, "hexforce-bench: out of memory\n");
    return 2;
  }
  FILE *json = json_path ? fopen(json_path, "w") : NULL;
  if (json_path && !json) {
    fprintf(stderr, "hexforce-bench: %s: %s\n", json_path, strerror(errno));
    return 2;
  }
  if (json)
    fprintf(json, "{\"robot\":\"%s\",\"count\":%ld,\"sets\":[", robot_path, count);
  FD_SetClock(solver, clock_ns);
  printf("hexforce-bench: %s, %ld feasible problems per set, FD_Solve wall time "
         "(IK + Jacobians + assembly + solve), %s; solve: its solve stage alone (stage_ns)\n\n",
         robot_path, count, repeat == 1 ? "one solve per problem" : "the fastest of --repeat per problem");
  printf("%-24s %8s %10s %10s %10s %10s %8s\n", "set", "problems", "median ns", "p99 ns", "max ns", "solve ns",
         "iters");

  for (int si = 0; si < NSETS; si++) {
    const bench_set *bs = &sets[si];
    if (only && strcmp(only, bs->name) != 0)
      continue;
    hf_robot robot = base;
    robot.pyramid_facets = bs->facets;
    for (int j = 0; j < HF_LEGS && bs->tau_max > 0.0; j++)
      for (int i = 0; i < HF_JOINTS; i++)
        robot.leg[j].tau_max[i] = bs->tau_max;
    if (bs->mu > 0.0)
      robot.mu = bs->mu;
    pg_rng rng;
    /* the baseline set solves the very problems of the reduced set */
    PG_Seed(&rng, 1000 + (uint64_t)(bs->pair >= 0 ? bs->pair : si));
    fd_result res;
    long have = 0, attempts = 0;
    while (have < count && attempts < 20 * count) {
      attempts++;
      fd_problem pb;
      if (bs->warm && have % 100 != 0) {
        /* a drifting sequence: the previous problem, moved by one cycle */
        pb = problems[have - 1];
        for (int j = 0; j < HF_LEGS; j++)
          pb.feet[j][0] -= 0.04 / 500.0;   /* 0.04 m/s at 500 Hz */
        for (int i = 0; i < 6; i++)
          pb.load[i] += PG_Uniform(&rng, -0.2, 0.2);
      } else if (PG_Random(&rng, &robot, gen_solver, bs->kind, &pb) != 0) {
        continue;
      }
      /* keep the problems the measured method solves (and, for the
       * baseline, those the reduced method solves) */
      /* the reduced set and its QP baseline keep the same problems: those
       * both methods solve (the pyramid is inside the cone, so a few
       * reduced-feasible tripods are QP-infeasible) */
      const int paired = bs->method == HF_METHOD_REDUCED || bs->pair >= 0;
      const int keep = FD_Solve(gen_solver, &robot, &pb, paired ? HF_METHOD_REDUCED : bs->method,
                                &res) == FD_OK &&
                       (!paired || FD_Solve(gen_solver, &robot, &pb, HF_METHOD_QP, &res) == FD_OK);
      if (!keep) {
        if (bs->warm && have % 100 != 0)
          have -= have % 100;   /* restart the sequence */
        continue;
      }
      problems[have++] = pb;
    }
    if (have < count) {
      fprintf(stderr, "hexforce-bench: %s: only %ld feasible problems\n", bs->name, have);
      return 1;
    }
    FD_SetWarmStart(solver, bs->warm);
    FILE *dump = NULL;
    if (dump_dir && bs->method == HF_METHOD_QP) {
      char path[1024];
      snprintf(path, sizeof path, "%s/%s.jsonl", dump_dir, bs->name);
      if (!(dump = fopen(path, "w"))) {
        fprintf(stderr, "hexforce-bench: %s: %s\n", path, strerror(errno));
        return 2;
      }
    }
    long iters = 0;
    /* one untimed pass warms caches and branch predictors */
    for (long i = 0; i < count && i < 1000; i++)
      FD_Solve(solver, &robot, &problems[i], bs->method, &res);
    FD_ResetWarmStart(solver);
    for (long i = 0; i < count; i++) {
      /* the daemon solves a state it has just written: time it from cache,
       * not from a 4 MB array of problems. Each problem is timed `repeat`
       * times and the fastest kept, as the DAQP comparison does for DAQP;
       * a warm solve is always warm from the previous problem of its
       * sequence (re-solved untimed first), never from itself. */
      const fd_problem pb = problems[i];
      const int first_of_sequence = bs->warm && i % 100 == 0;
      fd_status st = FD_OK;
      long long best = -1, best_stage = 0;
      for (int rep = 0; rep < repeat; rep++) {
        if (bs->warm) {
          FD_ResetWarmStart(solver);
          if (!first_of_sequence)
            FD_Solve(solver, &robot, &problems[i - 1], bs->method, &res);
        }
        const long long t0 = now_ns();
        st = FD_Solve(solver, &robot, &pb, bs->method, &res);
        const long long t1 = now_ns();
        if (best < 0 || t1 - t0 < best) {
          best = t1 - t0;
          best_stage = res.stage_ns[FD_STAGE_SOLVE];
        }
      }
      ns[i] = best;
      stage[i] = best_stage;
      t[i] = (times){best, best_stage};
      if (bs->method == HF_METHOD_REDUCED && si < 2)
        reduced_times[si][i] = t[i];
      iters += res.qp_iterations;
      if (st != FD_OK) {
        fprintf(stderr, "hexforce-bench: %s: problem %ld became infeasible\n", bs->name, i);
        return 1;
      }
      if (dump && i < dump_count && !(bs->warm && i % 100 == 0)) {
        fd_qp_view v;
        double x[QP_MAX_N];
        int a = 0;
        for (int j = 0; j < HF_LEGS; j++)
          if (problems[i].mode[j] == HF_MODE_STANCE)
            for (int c = 0; c < 3; c++)
              x[a++] = res.forces[j][c];
        if (FD_LastQP(solver, &v) == 0)
          dump_qp(dump, bs->name, &v, x, t[i], bs->pair >= 0 ? &reduced_times[bs->pair][i] : NULL);
      }
    }
    if (dump)
      fclose(dump);
    qsort(ns, (size_t)count, sizeof *ns, cmp_ll);
    qsort(stage, (size_t)count, sizeof *stage, cmp_ll);
    const long long med = ns[count / 2], p99 = ns[(long)(0.99 * (double)(count - 1))],
                    mx = ns[count - 1], solve_med = stage[count / 2];
    printf("%-24s %8ld %10lld %10lld %10lld %10lld %8.1f\n", bs->name, count, med, p99, mx, solve_med,
           (double)iters / (double)count);
    if (json)
      fprintf(json, "%s{\"set\":\"%s\",\"repeat\":%d,\"problems\":%ld,\"median_ns\":%lld,\"p99_ns\":%lld,"
                    "\"max_ns\":%lld,\"solve_median_ns\":%lld,\"mean_iterations\":%.2f}",
              si ? "," : "", bs->name, repeat, count, med, p99, mx, solve_med, (double)iters / (double)count);
  }
  /* Baseline in the same run: the cost of reading the clock twice, which
   * every figure above includes. */
  if (!only || strcmp(only, "clock") == 0) {
    for (long i = 0; i < count; i++) {
      long long best = -1;
      for (int rep = 0; rep < repeat; rep++) {
        const long long t0 = now_ns();
        const long long t1 = now_ns();
        if (best < 0 || t1 - t0 < best)
          best = t1 - t0;
      }
      ns[i] = best;
    }
    qsort(ns, (size_t)count, sizeof *ns, cmp_ll);
    printf("%-24s %8ld %10lld %10lld %10lld %10s %8s   (baseline: timer overhead)\n", "clock", count,
           ns[count / 2], ns[(long)(0.99 * (double)(count - 1))], ns[count - 1], "-", "-");
  }
  /* Baseline in the same run: what six-leg IK and Jacobians alone cost
   * (part of every FD_Solve above). */
  if (!only || strcmp(only, "ik-six-legs") == 0) {
    pg_rng rng;
    PG_Seed(&rng, 77);
    for (long i = 0; i < count; i++)
      PG_Random(&rng, &base, NULL, PG_TRIPOD, &problems[i]);
    double q[HF_LEGS][HF_JOINTS], jac[HF_LEGS][3][HF_JOINTS];
    kin_status kst[HF_LEGS];
    int bad[HF_LEGS];
    volatile double sink = 0.0;
    for (long i = 0; i < count; i++) {
      const fd_problem pb = problems[i];
      long long best = -1;
      for (int rep = 0; rep < repeat; rep++) {
        const long long t0 = now_ns();
        KIN_InverseAll(&base, pb.feet, q, jac, kst, bad);
        const long long t1 = now_ns();
        if (best < 0 || t1 - t0 < best)
          best = t1 - t0;
      }
      ns[i] = best;
      sink += q[0][0];
    }
    (void)sink;
    qsort(ns, (size_t)count, sizeof *ns, cmp_ll);
    const long long med = ns[count / 2], p99 = ns[(long)(0.99 * (double)(count - 1))];
    printf("%-24s %8ld %10lld %10lld %10lld %10s %8s   (baseline: part of each solve)\n",
           "ik-six-legs", count, med, p99, ns[count - 1], "-", "-");
    if (json)
      fprintf(json, ",{\"set\":\"ik-six-legs\",\"problems\":%ld,\"median_ns\":%lld,"
                    "\"p99_ns\":%lld}", count, med, p99);
  }
  if (json) {
    fprintf(json, "]}\n");
    fclose(json);
  }
  free(problems);
  free(ns);
  FD_Destroy(solver);
  FD_Destroy(gen_solver);
  return 0;
}
