/*
 * cone_problems: random force-distribution problems at the edges of
 * friction, solved by FD_Solve's exact QP, as JSON Lines for an
 * independent conic solver (tests/reference/check_cone.py, Clarabel).
 *
 * Each problem: 3..6 stance legs of the paper robot's random stances
 * (bench/problem_gen.h), a common slope normal or one normal per foot (up
 * to 20 deg), mu 0.2..0.8, a lateral push of 0..1.1 mu of the vertical load
 * in any direction (many near the friction limit), torque limits 6..18 N m
 * on half of them. Each line: the QP our solver was given (objective,
 * equilibrium, and its rows other than friction), each stance foot's unit
 * normal and mu, our verdict, forces and objective.
 *
 * usage: cone_problems [--robot FILE] [--count N] [--seed S]
 *                      [--friction cone|pyramid] [--out FILE]
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/clock.h"
#include "cli/cli.h"
#include "config/robot_config.h"
#include "control/fdist.h"
#include "control/qp.h"
#include "problem_gen.h"

typedef struct {
  const char *robot_path, *friction, *out_path;
  long count;
  long seed;
} run_opts;

static void print_usage(FILE *f)
{
  fputs("usage: cone_problems [--robot FILE] [--count N] [--seed S] [--friction cone|pyramid]"
        " [--out FILE]\n", f);
}

static const cli_option OPTIONS[] = {
    {.name = "robot", .kind = CLI_STRING, .offset = offsetof(run_opts, robot_path)},
    {.name = "friction", .kind = CLI_STRING, .offset = offsetof(run_opts, friction)},
    {.name = "out", .kind = CLI_STRING, .offset = offsetof(run_opts, out_path)},
    {.name = "count", .kind = CLI_LONG, .offset = offsetof(run_opts, count), .min = 1, .max = 10000000,
     .expect = "1..10000000 problems"},
    {.name = "seed", .kind = CLI_LONG, .offset = offsetof(run_opts, seed), .min = 0, .max = 1L << 40,
     .expect = "a seed >= 0"},
};
static const cli_spec SPEC = CLI_SPEC("cone_problems", print_usage, OPTIONS);

/* A unit vector within `tilt` rad of +z, at a random heading. */
static void random_normal(pg_rng *rng, double tilt, double n[3])
{
  const double t = PG_Uniform(rng, 0.0, tilt), h = PG_Uniform(rng, -HF_PI, HF_PI);
  n[0] = sin(t) * cos(h);
  n[1] = sin(t) * sin(h);
  n[2] = cos(t);
}

/* Problem `pb` and robot `rb` made one of the set's (see the header). */
static void edge_of_friction(pg_rng *rng, hf_robot *rb, fd_problem *pb)
{
  const int stance = (int)PG_Uniform(rng, 3.0, 7.0 - 1e-9);
  int order[HF_LEGS] = {0, 1, 2, 3, 4, 5};
  for (int i = HF_LEGS - 1; i > 0; i--) {
    const int k = (int)PG_Uniform(rng, 0.0, i + 1 - 1e-9);
    const int t = order[i]; order[i] = order[k]; order[k] = t;
  }
  for (int i = 0; i < HF_LEGS; i++)
    pb->mode[order[i]] = i < stance ? HF_MODE_STANCE : HF_MODE_SWING;
  double slope[3];
  random_normal(rng, 20.0 * HF_PI / 180.0, slope);
  const int per_foot = PG_Uniform(rng, 0.0, 1.0) < 0.5;
  for (int j = 0; j < HF_LEGS; j++) {
    if (per_foot)
      random_normal(rng, 20.0 * HF_PI / 180.0, pb->normals[j]);
    else
      memcpy(pb->normals[j], slope, sizeof slope);
  }
  rb->mu = PG_Uniform(rng, 0.2, 0.8);
  const double ratio = PG_Uniform(rng, 0.0, 1.1 * rb->mu), dir = PG_Uniform(rng, -HF_PI, HF_PI);
  pb->load[0] = ratio * fabs(pb->load[2]) * cos(dir);
  pb->load[1] = ratio * fabs(pb->load[2]) * sin(dir);
  if (PG_Uniform(rng, 0.0, 1.0) < 0.5) {
    const double tau = PG_Uniform(rng, 6.0, 18.0);
    for (int j = 0; j < HF_LEGS; j++)
      for (int i = 0; i < HF_JOINTS; i++)
        rb->leg[j].tau_max[i] = tau;
  }
}

static int cmp_ll(const void *a, const void *b)
{
  const long long x = *(const long long *)a, y = *(const long long *)b;
  return (x > y) - (x < y);
}

static void print_array(FILE *f, const char *key, const double *v, int n)
{
  fprintf(f, ",\"%s\":[", key);
  for (int i = 0; i < n; i++)
    fprintf(f, "%s%.17g", i ? "," : "", v[i]);
  fputc(']', f);
}

/* The QP's rows of friction (friction != 0: the pyramid's facets, or the
 * cone's as refined) or the others, as dense rows over n: "A", "b". */
static void print_rows(FILE *f, const fd_qp_view *v, int friction, const char *a_key, const char *b_key)
{
  const qp_row *rows = v->rows;
  fprintf(f, ",\"%s\":[", a_key);
  int first = 1;
  for (int r = 0; r < v->nineq; r++) {
    if ((v->refs[r].cls == FD_C_FRICTION) != (friction != 0))
      continue;
    fprintf(f, "%s[", first ? "" : ",");
    first = 0;
    for (int i = 0; i < v->n; i++) {
      const int c = i - 3 * rows[r].block;
      fprintf(f, "%s%.17g", i ? "," : "", c >= 0 && c < 3 ? rows[r].a[c] : 0.0);
    }
    fputc(']', f);
  }
  fprintf(f, "],\"%s\":[", b_key);
  first = 1;
  for (int r = 0; r < v->nineq; r++)
    if ((v->refs[r].cls == FD_C_FRICTION) == (friction != 0)) {
      fprintf(f, "%s%.17g", first ? "" : ",", rows[r].ub);
      first = 0;
    }
  fputc(']', f);
}

/* One problem's line: the QP, the cones, our answer. */
static void print_problem(FILE *f, const hf_robot *rb, const fd_problem *pb, const fd_result *res,
                          const fd_qp_view *v)
{
  const int n = v->n;
  fprintf(f, "{\"n\":%d,\"mu\":%.17g,\"H\":[", n, rb->mu);
  for (int i = 0; i < n; i++) {
    fprintf(f, "%s[", i ? "," : "");
    for (int k = 0; k < n; k++)
      fprintf(f, "%s%.17g", k ? "," : "", v->H[k * n + i]);
    fputc(']', f);
  }
  fputc(']', f);
  print_array(f, "f", v->g, n);
  fputs(",\"A_eq\":[", f);
  for (int e = 0; e < v->meq; e++) {
    fprintf(f, "%s[", e ? "," : "");
    for (int i = 0; i < n; i++)
      fprintf(f, "%s%.17g", i ? "," : "", v->aeq[e * n + i]);
    fputc(']', f);
  }
  fputc(']', f);
  print_array(f, "b_eq", v->beq, v->meq);
  print_rows(f, v, 0, "A_in", "b_in");
  print_rows(f, v, 1, "A_fr", "b_fr");
  fputs(",\"normals\":[", f);
  double x[QP_MAX_N];
  int a = 0;
  for (int j = 0; j < HF_LEGS; j++) {
    if (pb->mode[j] != HF_MODE_STANCE)
      continue;
    const double *nv = pb->normals[j];
    fprintf(f, "%s[%.17g,%.17g,%.17g]", a ? "," : "", nv[0], nv[1], nv[2]);
    memcpy(&x[3 * a], res->forces[j], sizeof(double) * 3);
    a++;
  }
  fprintf(f, "],\"status\":\"%s\"", FD_StatusName(res->status));
  print_array(f, "x", x, n);
  fprintf(f, ",\"objective\":%.17g}\n", res->objective);
}

int main(int argc, char **argv)
{
  run_opts o = {.robot_path = NULL, .friction = "cone", .count = 10000, .seed = 1};
  const int first = CLI_Parse(&SPEC, argc, argv, &o);
  if (first <= 0)
    return first == 0 ? 0 : 2;
  if (first < argc)
    return CLI_Fail(&SPEC, "unexpected argument '%s'", argv[first]);
  hf_robot base;
  char err[512];
  if (RCFG_Load(o.robot_path ? o.robot_path : RCFG_DefaultPath(), &base, err, sizeof err) != 0) {
    fprintf(stderr, "cone_problems: %s\n", err);
    return 2;
  }
  if (strcmp(o.friction, "cone") == 0)
    base.friction = HF_FRICTION_CONE;
  else if (strcmp(o.friction, "pyramid") == 0)
    base.friction = HF_FRICTION_PYRAMID;
  else
    return CLI_Fail(&SPEC, "--friction: expected cone or pyramid (got '%s')", o.friction);
  FILE *out = o.out_path ? fopen(o.out_path, "w") : stdout;
  if (!out) {
    fprintf(stderr, "cone_problems: %s: %s\n", o.out_path, strerror(errno));
    return 2;
  }
  fd_solver *solver = FD_Create(), *gen = FD_Create();
  if (!solver || !gen) {
    fprintf(stderr, "cone_problems: out of memory\n");
    return 2;
  }
  pg_rng rng;
  PG_Seed(&rng, (uint64_t)o.seed);
  long written = 0, counts[5] = {0};
  long long *ns = malloc(sizeof *ns * (size_t)o.count), *ns_ok = malloc(sizeof *ns * (size_t)o.count);
  long n_ok = 0;
  if (!ns || !ns_ok) {
    fprintf(stderr, "cone_problems: out of memory\n");
    return 2;
  }
  while (written < o.count) {
    fd_problem pb;
    hf_robot rb = base;
    if (PG_Random(&rng, &rb, gen, PG_SIX, &pb) != 0)
      continue;
    edge_of_friction(&rng, &rb, &pb);
    fd_result res;
    FD_ResetWarmStart(solver);   /* each problem on its own */
    const long long t0 = (long long)CLK_MonoNs();
    const fd_status st = FD_Solve(solver, &rb, &pb, HF_METHOD_QP, &res);
    const long long t1 = (long long)CLK_MonoNs();
    counts[st]++;
    fd_qp_view v;
    if ((st != FD_OK && st != FD_INFEASIBLE) || FD_LastQP(solver, &v) != 0)
      continue;   /* degenerate stances, feet out of reach: not about friction */
    print_problem(out, &rb, &pb, &res, &v);
    ns[written++] = t1 - t0;
    if (st == FD_OK)
      ns_ok[n_ok++] = t1 - t0;
  }
  qsort(ns, (size_t)written, sizeof *ns, cmp_ll);
  fprintf(stderr, "cone_problems: FD_Solve (QP, cold) on them: median %lld ns, p99 %lld ns, max %lld ns\n",
          ns[written / 2], ns[(long)(0.99 * (double)(written - 1))], ns[written - 1]);
  if (n_ok > 0) {
    qsort(ns_ok, (size_t)n_ok, sizeof *ns_ok, cmp_ll);
    fprintf(stderr, "cone_problems: ... on the %ld ok: median %lld ns, p99 %lld ns, max %lld ns\n", n_ok,
            ns_ok[n_ok / 2], ns_ok[(long)(0.99 * (double)(n_ok - 1))], ns_ok[n_ok - 1]);
  }
  free(ns);
  free(ns_ok);
  fprintf(stderr, "cone_problems: %ld problems (%s): %ld ok, %ld infeasible; skipped %ld unreachable, "
                  "%ld degenerate, %ld invalid\n",
          written, o.friction, counts[FD_OK], counts[FD_INFEASIBLE], counts[FD_UNREACHABLE],
          counts[FD_DEGENERATE], counts[FD_INVALID]);
  FD_Destroy(solver);
  FD_Destroy(gen);
  if (out != stdout && fclose(out) != 0) {
    fprintf(stderr, "cone_problems: %s: %s\n", o.out_path, strerror(errno));
    return 2;
  }
  return 0;
}
