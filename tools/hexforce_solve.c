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

#include "config/robot_config.h"
#include "control/fdist.h"
#include "tools/problem_json.h"

#define MAX_LINE (1 << 20)

static void usage(FILE *f)
{
  fprintf(f,
          "usage: hexforce-solve [--robot FILE] [--warm] [INPUT]\n"
          "  Reads JSON Lines problems from INPUT (default stdin), writes one\n"
          "  JSON result per line to stdout.\n"
          "  --robot FILE  robot model (YAML); default %s\n"
          "  --warm        warm-start each QP from the previous line's active set\n"
          "                (off by default: every line is solved cold)\n"
          "  --version     print the version\n",
          RCFG_DefaultPath());
}

static int64_t clock_ns(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static long long now_ns(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

int main(int argc, char **argv)
{
  const char *robot_path = RCFG_DefaultPath();
  const char *input = NULL;
  int warm = 0;
  for (int i = 1; i < argc; i++) {
    if (strcmp(argv[i], "--robot") == 0 && i + 1 < argc) {
      robot_path = argv[++i];
    } else if (strcmp(argv[i], "--warm") == 0) {
      warm = 1;
    } else if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
      usage(stdout);
      return 0;
    } else if (strcmp(argv[i], "--version") == 0) {
      printf("hexforce-solve %s\n", HEXFORCE_VERSION);
      return 0;
    } else if (argv[i][0] == '-' && argv[i][1] != '\0') {
      fprintf(stderr, "hexforce-solve: unknown option '%s'\n", argv[i]);
      usage(stderr);
      return 2;
    } else if (!input) {
      input = argv[i];
    } else {
      fprintf(stderr, "hexforce-solve: more than one input file\n");
      return 2;
    }
  }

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
  char *out = malloc(65536);
  if (!solver || !out) {
    fprintf(stderr, "hexforce-solve: out of memory\n");
    return 2;
  }
  FD_SetWarmStart(solver, warm);
  FD_SetClock(solver, clock_ns);   /* stage_ns: like compared with like (docs/benchmark.md) */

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
      n = PJ_FormatInvalid(err, out, 65536);
    } else if (PJ_Parse(line, (size_t)got, &robot, &req, err, sizeof err) != 0) {
      char msg[600];
      snprintf(msg, sizeof msg, "line %ld: %s", lineno, err);
      n = PJ_FormatInvalid(msg, out, 65536);
    } else {
      fd_result res;
      const long long t0 = now_ns();
      FD_Solve(solver, &req.robot, &req.problem, req.method, &res);
      const long long t1 = now_ns();
      n = PJ_FormatResult(&res, NULL, t1 - t0, out, 65536);
      if (n < 0) {   /* never expected: the solver writes no NaN */
        snprintf(err, sizeof err, "line %ld: internal error: the result could not be written "
                                  "as JSON (non-finite value)", lineno);
        n = PJ_FormatInvalid(err, out, 65536);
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
