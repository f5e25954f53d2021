/*
 * cli.h: what every hexforce program does with its command line, once
 * (CLI_ prefix): options from a key table (gpsd's json_attr_t style: one
 * row per option says its name, its kind, where its value goes and what
 * it accepts), parsed with getopt_long; --help and --version; the range
 * checks with an error naming the option and what it expected; the stop
 * flag that SIGINT and SIGTERM set; and the exit status of a usage or
 * configuration error (2, said on stderr as "PROGRAM: reason").
 *
 * A table's values go into the caller's options struct at each row's
 * offset (offsetof), so a program declares its options once and the
 * parser checks them all alike: numbers are read whole (strtod/strtol to
 * the end, finite), in range, before the program sees them.
 */
#ifndef HEXFORCE_CLI_CLI_H
#define HEXFORCE_CLI_CLI_H

#include <signal.h>
#include <stddef.h>
#include <stdio.h>

typedef enum {
  CLI_FLAG,     /* no value: the int at offset set to 1 */
  CLI_STRING,   /* the const char * at offset set to the value */
  CLI_DOUBLE,   /* the double at offset: a finite number in [min, max], times scale */
  CLI_INT,      /* the int at offset: a whole decimal number in [min, max] */
  CLI_LONG,     /* the long at offset: the same */
  CLI_CUSTOM,   /* parse(opts, value) decides (value NULL: an optional value not given) */
} cli_kind;

#define CLI_MIN_OPEN 1   /* flags: min itself refused (> min) */
#define CLI_MAX_OPEN 2   /* max itself refused (< max) */
#define CLI_OPTIONAL 4   /* CLI_CUSTOM: the value is optional (--name or --name=VALUE) */

typedef struct {
  const char *name;    /* the long option, without "--" */
  char short_name;     /* a one-letter alias, or 0 */
  cli_kind kind;
  size_t offset;       /* offsetof(the caller's options struct, the field) */
  double min, max;     /* CLI_DOUBLE, CLI_INT, CLI_LONG: the accepted range */
  int flags;           /* CLI_MIN_OPEN | CLI_MAX_OPEN | CLI_OPTIONAL */
  const char *expect;  /* what the value must be, for the error ("10..2000 Hz") */
  double scale;        /* CLI_DOUBLE: stored = given x scale (0: 1; 1e-3 for a value in ms) */
  int (*parse)(void *opts, const char *value);   /* CLI_CUSTOM: 0, or -1 to refuse */
} cli_option;

typedef struct {
  const char *program;            /* "hexforced": the prefix of every error */
  const char *version;            /* printed by --version after the program's name */
  void (*usage)(FILE *out);       /* printed by --help (stdout) and after a usage error (stderr) */
  const cli_option *options;      /* --help, -h and --version are added */
  int noptions;
  int operands_end_options;       /* 1: options stop at the first operand (its own arguments may
                                     start with '-': "set -0.5 ..."); 0: operands anywhere */
} cli_spec;

/* The spec of a program whose table is the array `options_` (version
 * HEXFORCE_VERSION): `static const cli_spec SPEC = CLI_SPEC("hexforced",
 * usage, OPTIONS);`. */
#define CLI_SPEC(program_, usage_, options_)                                                  \
  {.program = (program_), .version = HEXFORCE_VERSION, .usage = (usage_), .options = (options_), \
   .noptions = (int)(sizeof(options_) / sizeof((options_)[0]))}

/* Parses argv into *opts by spec's table. Returns the index in argv of
 * the first operand (argc if none; operands moved to the end when
 * operands_end_options is 0) to go on; 0 after --help or --version
 * (printed: exit 0); -1 after a usage error (said on stderr, with the
 * usage: exit 2). */
int CLI_Parse(const cli_spec *spec, int argc, char **argv, void *opts);

/* Says "PROGRAM: message" on stderr and returns 2, the exit status of a
 * usage or configuration error: `return CLI_Fail(&spec, "%s", err);`. */
int CLI_Fail(const cli_spec *spec, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* SIGINT and SIGTERM set the stop flag (to the signal's number), and
 * SIGPIPE is ignored when ignore_sigpipe is 1 (a reader that went away is
 * an error of the write, not the end of the program). Returns 0, or -1
 * if sigaction failed (errno set). */
int CLI_CatchStopSignals(int ignore_sigpipe);

/* The stop flag: 0 until SIGINT or SIGTERM, then the signal's number. For
 * the loops that poll it (and WS_ServeStream's *stop). */
extern volatile sig_atomic_t CLI_stop;

#endif
