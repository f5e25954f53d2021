/* test_cli.c: the command-line key table (cli/cli.h) and the clocks
 * (cli/clock.h). */
#include <check.h>
#include <math.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "cli/cli.h"
#include "cli/clock.h"
#include "test_util.h"

typedef struct {
  const char *name;
  int flag, count, custom_calls;
  long big;
  double rate, gap, open;
  const char *custom;
} opts;

static int parse_custom(void *o, const char *v)
{
  opts *p = o;
  p->custom_calls++;
  p->custom = v;
  return v && strcmp(v, "bad") == 0 ? -1 : 0;
}

static void usage(FILE *f) { fputs("usage: test-cli [options] [OPERAND...]\n", f); }

static const cli_option OPTIONS[] = {
    {.name = "name", .short_name = 'n', .kind = CLI_STRING, .offset = offsetof(opts, name)},
    {.name = "flag", .kind = CLI_FLAG, .offset = offsetof(opts, flag)},
    {.name = "count", .kind = CLI_INT, .offset = offsetof(opts, count), .min = 1, .max = 10, .expect = "1..10"},
    {.name = "big", .kind = CLI_LONG, .offset = offsetof(opts, big), .min = 0, .max = 1e10, .expect = "0..1e10"},
    {.name = "rate", .kind = CLI_DOUBLE, .offset = offsetof(opts, rate), .min = 10, .max = 2000,
     .expect = "10..2000 Hz"},
    {.name = "gap-ms", .kind = CLI_DOUBLE, .offset = offsetof(opts, gap), .min = 0, .max = 100, .scale = 1e-3,
     .expect = "ms"},
    {.name = "open", .kind = CLI_DOUBLE, .offset = offsetof(opts, open), .min = 0, .max = 1,
     .flags = CLI_MIN_OPEN | CLI_MAX_OPEN, .expect = "(0, 1)"},
    {.name = "custom", .kind = CLI_CUSTOM, .flags = CLI_OPTIONAL, .parse = parse_custom, .expect = "not bad"},
};

static const cli_spec SPEC = {
    .program = "test-cli",
    .version = "9.9",
    .usage = usage,
    .options = OPTIONS,
    .noptions = sizeof OPTIONS / sizeof OPTIONS[0],
};

/* CLI_Parse over a NULL-terminated argument list, stderr kept in `err`. */
static int parse(const cli_spec *spec, opts *o, char *err, size_t len, char **argv)
{
  int argc = 0;
  while (argv[argc])
    argc++;
  memset(o, 0, sizeof *o);
  fflush(stderr);
  FILE *cap = tmpfile();
  ck_assert_ptr_nonnull(cap);
  const int saved = dup(STDERR_FILENO);
  dup2(fileno(cap), STDERR_FILENO);
  const int rc = CLI_Parse(spec, argc, argv, o);
  fflush(stderr);
  dup2(saved, STDERR_FILENO);
  close(saved);
  rewind(cap);
  const size_t n = fread(err, 1, len - 1, cap);
  err[n] = '\0';
  fclose(cap);
  return rc;
}

#define ARGS(...) ((char *[]){"test-cli", __VA_ARGS__, NULL})

START_TEST(every_kind_stored)
{
  opts o;
  char err[1024];
  const int first = parse(&SPEC, &o, err, sizeof err,
                          ARGS("--name", "x", "--flag", "--count=3", "--big", "9000000000", "--rate", "500",
                               "--gap-ms", "50", "--open", "0.5", "--custom=yes", "A", "B"));
  ck_assert_int_eq(first, 14);   /* the operands, after the options */
  ck_assert_str_eq(o.name, "x");
  ck_assert_int_eq(o.flag, 1);
  ck_assert_int_eq(o.count, 3);
  ck_assert(o.big == 9000000000L);
  ck_assert(o.rate == 500.0);
  ck_assert(fabs(o.gap - 0.050) < 1e-15);   /* scaled: ms in, s stored */
  ck_assert(o.open == 0.5);
  ck_assert_str_eq(o.custom, "yes");
  ck_assert_str_eq(err, "");
}
END_TEST

START_TEST(operands_anywhere_or_ending_the_options)
{
  opts o;
  char err[1024];
  char **argv = ARGS("A", "-n", "y", "B");
  ck_assert_int_eq(parse(&SPEC, &o, err, sizeof err, argv), 3);   /* A and B moved to the end */
  ck_assert_str_eq(o.name, "y");
  ck_assert_str_eq(argv[3], "A");
  ck_assert_str_eq(argv[4], "B");
  cli_spec stop = SPEC;
  stop.operands_end_options = 1;
  /* a negative number after the first operand is the operand's, not an option */
  char **neg = ARGS("--flag", "set", "-0.5", "--rate", "7");
  ck_assert_int_eq(parse(&stop, &o, err, sizeof err, neg), 2);
  ck_assert_int_eq(o.flag, 1);
  ck_assert(o.rate == 0.0);
  ck_assert_str_eq(neg[2], "set");
  ck_assert_str_eq(neg[3], "-0.5");
}
END_TEST

START_TEST(out_of_range_named)
{
  opts o;
  char err[1024];
  static const struct { const char *opt, *value, *said; } BAD[] = {
      {"--rate", "5", "test-cli: --rate 5: expected 10..2000 Hz"},
      {"--rate", "2000.5", "test-cli: --rate 2000.5: expected 10..2000 Hz"},
      {"--rate", "500x", "test-cli: --rate 500x: expected 10..2000 Hz"},
      {"--rate", "nan", "test-cli: --rate nan: expected 10..2000 Hz"},
      {"--rate", "inf", "test-cli: --rate inf: expected 10..2000 Hz"},
      {"--rate", "", "test-cli: --rate : expected 10..2000 Hz"},
      {"--count", "11", "test-cli: --count 11: expected 1..10"},
      {"--count", "2.5", "test-cli: --count 2.5: expected 1..10"},
      {"--count", "99999999999999999999", "test-cli: --count 99999999999999999999: expected 1..10"},
      {"--open", "0", "test-cli: --open 0: expected (0, 1)"},
      {"--open", "1", "test-cli: --open 1: expected (0, 1)"},
      {"--custom=bad", NULL, "test-cli: --custom bad: expected not bad"},
  };
  for (size_t k = 0; k < sizeof BAD / sizeof BAD[0]; k++) {
    char **argv = BAD[k].value ? ARGS((char *)BAD[k].opt, (char *)BAD[k].value) : ARGS((char *)BAD[k].opt);
    ck_assert_int_eq(parse(&SPEC, &o, err, sizeof err, argv), -1);
    ck_assert_msg(strncmp(err, BAD[k].said, strlen(BAD[k].said)) == 0, "%s %s: said '%s'", BAD[k].opt,
                  BAD[k].value ? BAD[k].value : "", err);
  }
  /* the edges themselves are in range where the range is closed */
  ck_assert_int_eq(parse(&SPEC, &o, err, sizeof err, ARGS("--rate", "10", "--count", "10")), 5);
  ck_assert(o.rate == 10.0 && o.count == 10);
}
END_TEST

START_TEST(usage_errors_said_with_the_usage)
{
  opts o;
  char err[1024];
  ck_assert_int_eq(parse(&SPEC, &o, err, sizeof err, ARGS("--bogus")), -1);
  ck_assert_msg(strstr(err, "test-cli: unknown or ambiguous option '--bogus'") && strstr(err, "usage: test-cli"), "%s", err);
  ck_assert_int_eq(parse(&SPEC, &o, err, sizeof err, ARGS("--flag=1")), -1);
  ck_assert_msg(strstr(err, "test-cli: --flag takes no value"), "%s", err);
  ck_assert_int_eq(parse(&SPEC, &o, err, sizeof err, ARGS("--help=x")), -1);
  ck_assert_msg(strstr(err, "test-cli: --help takes no value"), "%s", err);
  ck_assert_int_eq(parse(&SPEC, &o, err, sizeof err, ARGS("-z")), -1);
  ck_assert_msg(strstr(err, "unknown option '-z'"), "%s", err);
  ck_assert_int_eq(parse(&SPEC, &o, err, sizeof err, ARGS("--rat")), -1);   /* abbreviated, no value */
  ck_assert_msg(strstr(err, "test-cli: --rate needs a value"), "%s", err);
  ck_assert_int_eq(parse(&SPEC, &o, err, sizeof err, ARGS("-n")), -1);
  ck_assert_msg(strstr(err, "-n needs a value"), "%s", err);
  /* an optional value not given: the parser is called with NULL */
  ck_assert_int_eq(parse(&SPEC, &o, err, sizeof err, ARGS("--custom")), 2);
  ck_assert(o.custom_calls == 1 && o.custom == NULL);
}
END_TEST

START_TEST(help_and_version_stop)
{
  opts o;
  char err[1024];
  ck_assert_int_eq(parse(&SPEC, &o, err, sizeof err, ARGS("--rate", "500", "--help")), 0);
  ck_assert_int_eq(parse(&SPEC, &o, err, sizeof err, ARGS("-h")), 0);
  ck_assert_int_eq(parse(&SPEC, &o, err, sizeof err, ARGS("--version")), 0);
  ck_assert_str_eq(err, "");
  /* a table with no rows: only --help and --version */
  const cli_spec bare = {.program = "bare", .version = "1", .usage = usage};
  ck_assert_int_eq(parse(&bare, &o, err, sizeof err, ARGS("--version")), 0);
  ck_assert_int_eq(parse(&bare, &o, err, sizeof err, ARGS("--rate", "5")), -1);
}
END_TEST

START_TEST(fail_says_and_returns_2)
{
  char err[256];
  fflush(stderr);
  FILE *cap = tmpfile();
  const int saved = dup(STDERR_FILENO);
  dup2(fileno(cap), STDERR_FILENO);
  const int rc = CLI_Fail(&SPEC, "%s: cannot open", "robot.yaml");
  fflush(stderr);
  dup2(saved, STDERR_FILENO);
  close(saved);
  rewind(cap);
  err[fread(err, 1, sizeof err - 1, cap)] = '\0';
  fclose(cap);
  ck_assert_int_eq(rc, 2);
  ck_assert_str_eq(err, "test-cli: robot.yaml: cannot open\n");
}
END_TEST

START_TEST(stop_signals_set_the_flag)
{
  CLI_stop = 0;
  ck_assert_int_eq(CLI_CatchStopSignals(1), 0);
  raise(SIGPIPE);   /* ignored: still here */
  ck_assert_int_eq(CLI_stop, 0);
  raise(SIGTERM);
  ck_assert_int_eq(CLI_stop, SIGTERM);
  raise(SIGINT);
  ck_assert_int_eq(CLI_stop, SIGINT);
}
END_TEST

START_TEST(clocks_agree)
{
  const int64_t a = CLK_MonoNs();
  const double s = CLK_MonoS();
  const int64_t b = CLK_MonoNs();
  ck_assert(b >= a);
  ck_assert(s * 1e9 >= (double)a - 1e3 && s * 1e9 <= (double)b + 1e3);
  const int64_t us = CLK_RealUs(), ns = CLK_RealNs();
  ck_assert(us > 1600000000LL * 1000000);   /* after 2020: a wall clock, in µs */
  ck_assert(ns / 1000 >= us && ns / 1000 - us < 1000000);
  const struct timespec d = CLK_RealDeadline(250);
  const double ahead = ((double)d.tv_sec + 1e-9 * (double)d.tv_nsec) - CLK_RealS();
  ck_assert_msg(ahead > 0.2 && ahead <= 0.25 + 1e-6, "%g", ahead);
  ck_assert(d.tv_nsec >= 0 && d.tv_nsec < 1000000000);
}
END_TEST

int main(void)
{
  Suite *s = suite_create("cli");
  TCase *tc = tcase_create("core");
  tcase_add_test(tc, every_kind_stored);
  tcase_add_test(tc, operands_anywhere_or_ending_the_options);
  tcase_add_test(tc, out_of_range_named);
  tcase_add_test(tc, usage_errors_said_with_the_usage);
  tcase_add_test(tc, help_and_version_stop);
  tcase_add_test(tc, fail_says_and_returns_2);
  tcase_add_test(tc, stop_signals_set_the_flag);
  tcase_add_test(tc, clocks_agree);
  suite_add_tcase(s, tc);
  return TU_Run(s);
}
