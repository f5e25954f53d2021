/*
 * cli.c: options from a key table, the stop signals, usage errors (see
 * cli.h).
 */
#include "cli/cli.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#define MAX_OPTIONS 64
enum { OPT_HELP = 256, OPT_VERSION, OPT_ROW };   /* getopt_long's val: a row is OPT_ROW + its index */

volatile sig_atomic_t CLI_stop;

int CLI_Fail(const cli_spec *spec, const char *fmt, ...)
{
  va_list ap;
  va_start(ap, fmt);
  fprintf(stderr, "%s: ", spec->program);
  vfprintf(stderr, fmt, ap);
  fputc('\n', stderr);
  va_end(ap);
  return 2;
}

static int in_range(const cli_option *o, double v)
{
  if (!isfinite(v)) return 0;
  if ((o->flags & CLI_MIN_OPEN) ? !(v > o->min) : !(v >= o->min)) return 0;
  if ((o->flags & CLI_MAX_OPEN) ? !(v < o->max) : !(v <= o->max)) return 0;
  return 1;
}

/* Stores one option's value. Returns 0, or -1 (said). */
static int store(const cli_spec *spec, const cli_option *o, const char *value, void *opts)
{
  char *field = (char *)opts + o->offset;
  char *end = NULL;
  switch (o->kind) {
  case CLI_FLAG: *(int *)field = 1; return 0;
  case CLI_STRING: *(const char **)field = value; return 0;
  case CLI_DOUBLE: {
    errno = 0;
    const double v = strtod(value, &end);
    if (end == value || *end || errno == ERANGE || !in_range(o, v)) break;
    *(double *)field = v * (o->scale != 0.0 ? o->scale : 1.0);
    return 0;
  }
  case CLI_INT:
  case CLI_LONG: {
    errno = 0;
    const long v = strtol(value, &end, 10);
    if (end == value || *end || errno == ERANGE || !in_range(o, (double)v)) break;
    if (o->kind == CLI_INT)
      *(int *)field = (int)v;   /* in range: min and max are ints' */
    else
      *(long *)field = v;
    return 0;
  }
  case CLI_CUSTOM:
    if (o->parse(opts, value) == 0) return 0;
    break;
  }
  if (value)
    CLI_Fail(spec, "--%s %s: expected %s", o->name, value, o->expect ? o->expect : "a valid value");
  else
    CLI_Fail(spec, "--%s: expected %s", o->name, o->expect ? o->expect : "a valid value");
  return -1;
}

/* getopt_long's tables from spec's rows, with --help, -h and --version. */
static int build_tables(const cli_spec *spec, struct option *longopts, char *shortopts, size_t nshort)
{
  if (spec->noptions > MAX_OPTIONS - 3) return -1;
  size_t s = 0;
  if (spec->operands_end_options) shortopts[s++] = '+';   /* else GNU order: operands to the end */
  shortopts[s++] = ':';                   /* a missing value reported as ':', not '?' */
  shortopts[s++] = 'h';
  int n = 0;
  for (int i = 0; i < spec->noptions; i++) {
    const cli_option *o = &spec->options[i];
    const int has_arg = o->kind == CLI_FLAG ? no_argument
                        : (o->flags & CLI_OPTIONAL) ? optional_argument : required_argument;
    longopts[n++] = (struct option){o->name, has_arg, NULL, OPT_ROW + i};
    if (o->short_name && s + 4 < nshort) {
      shortopts[s++] = o->short_name;
      if (has_arg != no_argument) shortopts[s++] = ':';
      if (has_arg == optional_argument) shortopts[s++] = ':';   /* "o::": -oVALUE */
    }
  }
  longopts[n++] = (struct option){"help", no_argument, NULL, OPT_HELP};
  longopts[n++] = (struct option){"version", no_argument, NULL, OPT_VERSION};
  longopts[n] = (struct option){NULL, 0, NULL, 0};
  shortopts[s] = '\0';
  return 0;
}

static const cli_option *by_short(const cli_spec *spec, int c)
{
  for (int i = 0; i < spec->noptions; i++)
    if (spec->options[i].short_name == c) return &spec->options[i];
  return NULL;
}

int CLI_Parse(const cli_spec *spec, int argc, char **argv, void *opts)
{
  struct option longopts[MAX_OPTIONS];
  char shortopts[2 * MAX_OPTIONS + 4];
  if (build_tables(spec, longopts, shortopts, sizeof shortopts) != 0) {
    CLI_Fail(spec, "too many options for the command-line table");
    return -1;
  }
  opterr = 0;   /* our messages, naming the program and the option */
  optind = 0;   /* a fresh scan (glibc: 0 re-initialises) */
  int c;
  while ((c = getopt_long(argc, argv, shortopts, longopts, NULL)) != -1) {
    const cli_option *o = c >= OPT_ROW ? &spec->options[c - OPT_ROW] : by_short(spec, c);
    if (c == OPT_HELP || c == 'h') {
      spec->usage(stdout);
      return 0;
    }
    if (c == OPT_VERSION) {
      printf("%s %s\n", spec->program, spec->version);
      return 0;
    }
    if (c == ':' || c == '?') {
      /* optopt: a short option's letter, a long one's val (its row, or
       * --help / --version), or 0 for a long option that is no row at all */
      char named[64] = {'-', (char)(unsigned char)optopt, '\0'};
      if (optopt >= OPT_ROW)   /* a long option: its whole name, however abbreviated */
        snprintf(named, sizeof named, "--%s", spec->options[optopt - OPT_ROW].name);
      else if (optopt == OPT_HELP || optopt == OPT_VERSION)
        snprintf(named, sizeof named, "--%s", optopt == OPT_HELP ? "help" : "version");
      const char *arg = optopt != 0 ? named : argv[optind - 1];
      if (c == ':')
        CLI_Fail(spec, "%s needs a value", arg);
      else if (optopt >= OPT_HELP)   /* a known long option given a value it does not take */
        CLI_Fail(spec, "%s takes no value", arg);
      else if (optopt == 0)   /* a long option no row is, or an abbreviation of two */
        CLI_Fail(spec, "unknown or ambiguous option '%s'", arg);
      else
        CLI_Fail(spec, "unknown option '%s'", arg);
      spec->usage(stderr);
      return -1;
    }
    if (!o || store(spec, o, optarg, opts) != 0) return -1;
  }
  return optind;
}

static void on_stop_signal(int sig) { CLI_stop = sig; }

int CLI_CatchStopSignals(int ignore_sigpipe)
{
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  if (sigaction(SIGINT, &sa, NULL) != 0 || sigaction(SIGTERM, &sa, NULL) != 0) return -1;
  if (ignore_sigpipe) {
    sa.sa_handler = SIG_IGN;
    if (sigaction(SIGPIPE, &sa, NULL) != 0) return -1;
  }
  return 0;
}
