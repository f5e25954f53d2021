/*
 * hexforce-solve: the offline force-distribution solver. One JSON problem
 * per input line, one JSON result per output line, in order. A bad line
 * gets a result with status "invalid" naming the problem; the stream goes
 * on. Exit status: 0 when every line was read (whatever the statuses),
 * 2 on a usage or robot-model error, 1 on an output error.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli/cli.h"
#include "cli/clock.h"
#include "config/robot_config.h"
#include "control/fdist.h"
#include "tools/problem_json.h"

#define MAX_LINE (1 << 20)
#define OUT_MAX (1 << 20)   /* a result with its QP (--qp): 320 rows of 18 */

static void usage(FILE *f)
{
  fprintf(f,
          "usage: hexforce-solve [--config FILE] [--warm] [--compare-qp] [--qp] [INPUT]\n"
          "  Reads JSON Lines problems from INPUT (default stdin), writes one\n"
          "  JSON result per line to stdout.\n"
          "  --config FILE robot model (YAML; a path, or an installed model's name);\n"
          "                default: the daemon's, %s,\n"
          "                where this command is installed and it exists; else\n"
          "                %s (--robot FILE: the same)\n"
          "  --warm        warm-start each QP from the previous line's active set\n"
          "                (off by default: every line is solved cold)\n"
          "  --compare-qp  solve the exact QP beside every reduced-method answer and\n"
          "                report the distance (certificate.qp_distance, N) and the\n"
          "                objective gap (certificate.qp_objective_gap); its time is\n"
          "                in stage_ns.certificate\n"
          "  --qp          with every answer of the exact QP, the QP it was given\n"
          "                (\"qp\": H, f, A_eq, b_eq, the rows other than friction\n"
          "                A_in, b_in, the friction rows A_fr, b_fr, normals, mu,\n"
          "                x), for an independent solver\n"
          "                (not for a problem with loading legs: a blend of two)\n"
          "  Every result carries its optimality certificate: the KKT residuals of\n"
          "  its answer (certificate.primal, dual, complementarity, stationarity)\n"
          "  and the tolerance each was held to; an answer that fails it is\n"
          "  \"degenerate\", never \"ok\".\n"
          "  --version, --help\n",
          RCFG_DaemonConfigPath(), RCFG_DefaultPath());
}

typedef struct {
  const char *robot;
  int warm;
  int compare_qp;
  int qp;
} options;

static const cli_option OPTIONS[] = {
    {.name = "config", .kind = CLI_STRING, .offset = offsetof(options, robot)},
    {.name = "robot", .kind = CLI_STRING, .offset = offsetof(options, robot)},   /* the old name */
    {.name = "warm", .kind = CLI_FLAG, .offset = offsetof(options, warm)},
    {.name = "compare-qp", .kind = CLI_FLAG, .offset = offsetof(options, compare_qp)},
    {.name = "qp", .kind = CLI_FLAG, .offset = offsetof(options, qp)},
};
static const cli_spec SPEC = CLI_SPEC("hexforce-solve", usage, OPTIONS);

int main(int argc, char **argv)
{
  options o = {.robot = RCFG_ToolDefault()};
  const int first = CLI_Parse(&SPEC, argc, argv, &o);
  if (first <= 0) return first == 0 ? 0 : 2;
  if (argc - first > 1) return CLI_Fail(&SPEC, "more than one input file");
  const char *input = first < argc ? argv[first] : NULL;
  const char *robot_path = o.robot;
  const int warm = o.warm;

  hf_robot robot;
  char err[512];
  if (RCFG_Load(robot_path, &robot, err, sizeof err) != 0) {
    fprintf(stderr, "hexforce-solve: %s\n", err);
    return 2;
  }
  FILE *in = stdin;
  if (input && strcmp(input, "-") != 0 && !(in = fopen(input, "r"))) {
    fprintf(stderr, "hexforce-solve: %s: %s\n", input, strerror(errno));
    return 2;
  }
  fd_solver *solver = FD_Create();
  char *out = malloc(OUT_MAX);
  if (!solver || !out) {
    fprintf(stderr, "hexforce-solve: out of memory\n");
    return 2;
  }
  FD_SetWarmStart(solver, warm);
  FD_SetCompareQP(solver, o.compare_qp);
  FD_SetClock(solver, CLK_MonoNs);   /* stage_ns: like compared with like (docs/benchmark.md) */

  char *line = NULL;
  size_t cap = 0;
  ssize_t got;
  long lineno = 0;
  int rc = 0;
  while ((got = getline(&line, &cap, in)) >= 0) {
    lineno++;
    while (got > 0 && (line[got - 1] == '\n' || line[got - 1] == '\r'))
      line[--got] = '\0';
    if (got == 0)
      continue;   /* blank lines carry no problem */
    pj_request req;
    int n;
    if (got > MAX_LINE) {
      snprintf(err, sizeof err, "line %ld: longer than %d bytes", lineno, MAX_LINE);
      n = PJ_FormatInvalid(err, out, OUT_MAX);
    } else if (PJ_Parse(line, (size_t)got, &robot, &req, err, sizeof err) != 0) {
      char msg[600];
      snprintf(msg, sizeof msg, "line %ld: %s", lineno, err);
      n = PJ_FormatInvalid(msg, out, OUT_MAX);
    } else {
      fd_result res;
      const long long t0 = CLK_MonoNs();
      FD_Solve(solver, &req.robot, &req.problem, req.method, &res);
      const long long t1 = CLK_MonoNs();
      fd_qp_view view;
      int loading = 0;   /* a blend's forces are not the last QP's answer: no "qp" for it */
      for (int j = 0; j < HF_LEGS; j++)
        loading |= req.problem.mode[j] == HF_MODE_LOADING;
      const int with_qp = o.qp && !loading && res.method == HF_METHOD_QP && FD_LastQP(solver, &view) == 0;
      n = PJ_FormatResultQP(&res, NULL, t1 - t0, with_qp ? &view : NULL, &req.problem, req.robot.mu, out, OUT_MAX);
      if (n < 0) {   /* never expected: the solver writes no NaN */
        snprintf(err, sizeof err, "line %ld: internal error: the result could not be written "
                                  "as JSON (non-finite value)", lineno);
        n = PJ_FormatInvalid(err, out, OUT_MAX);
      }
    }
    if (n < 0 || puts(out) == EOF) {
      fprintf(stderr, "hexforce-solve: cannot write the result of line %ld\n", lineno);
      rc = 1;
      break;
    }
  }
  if (ferror(in)) {
    fprintf(stderr, "hexforce-solve: read error after line %ld\n", lineno);
    rc = 1;
  }
  if (fflush(stdout) != 0)
    rc = 1;
  free(line);
  free(out);
  FD_Destroy(solver);
  if (in != stdin)
    fclose(in);
  return rc;
}
