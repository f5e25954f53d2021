/*
 * hexforce-command: operator commands to hexforced, signed.
 *
 *   hexforce-command [--lcm-url URL] [--key FILE] [--reason TEXT] [--wait S]
 *                    enable|disable|estop|clear-fault|torque-scale S
 *   hexforce-command --new-key FILE
 *
 * torque-scale S (SET_TORQUE_SCALE) makes every joint's torque limit S x
 * its configured limit, for bring-up; it is signed like ENABLE, recorded
 * in the daemon's state file, and confirmed when the status shows S.
 * ENABLE, CLEAR_FAULT and SET_TORQUE_SCALE carry an HMAC-SHA256 under the key (the daemon's
 * daemon.command_key) and a counter, the wall clock in microseconds (see
 * lcmtypes/command_t.lcm); ESTOP and DISABLE are signed too when a key is
 * given, though the daemon obeys them either way. --new-key writes a fresh
 * random key, mode 0600, and never overwrites a file.
 *
 * Then it waits, up to --wait S (3; 0: not at all), for the daemon's
 * HEXFORCE_STATUS to answer the command by the counter it carried (the
 * status's outcome[]): accepted, and ENABLE is RUNNING, DISABLE IDLE,
 * CLEAR_FAULT out of ESTOP; an ESTOP is confirmed only once its latch is
 * recorded in the daemon's state file ("recorded") and the daemon is
 * ESTOP. A command the daemon refuses (unsigned, a bad MAC, a replayed
 * counter, ...) is reported refused, with the daemon's reason. ESTOP and
 * DISABLE, which need no key, are sent again every 0.2 s until confirmed:
 * a datagram can be lost.
 * Exit status: 0 confirmed (or sent, with --wait 0; or key written), 1
 * refused, not confirmed in time, or an I/O or LCM error, 2 on a usage
 * error, 3 an ESTOP that acted but is not recorded (it would not survive
 * a restart of the daemon).
 */
#include <errno.h>
#include <fcntl.h>
#include <lcm/lcm.h>
#include <math.h>
#include <sys/random.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "cli/cli.h"
#include "cli/clock.h"
#include "config/daemon_settings.h"
#include "daemon/io/command_auth.h"
#include "daemon/io/lcm_io.h"
#include "hexforce_command_t.h"
#include "hexforce_status_t.h"
#include "tools/operator_lcm.h"

static void usage(FILE *f)
{
  fprintf(f, "usage: hexforce-command [--lcm-url URL] [--key FILE] [--reason TEXT] [--wait S]\n"
             "                        enable|disable|estop|clear-fault|torque-scale S\n"
             "  torque-scale S every joint's torque limit becomes S x its configured limit\n"
             "                 (0.001 <= S <= 1, and at most the daemon's daemon.torque_scale), in\n"
             "                 the force distribution and at the drives: bring-up at low torque\n"
             "  --key FILE     sign with this key (the daemon's daemon.command_key): ENABLE,\n"
             "                 CLEAR_FAULT and torque-scale need it\n"
             "  --reason TEXT  who and why, for the daemon's log\n"
             "  --wait S       wait up to S s for the daemon's status to confirm it (3; 0: send\n"
             "                 and exit); ESTOP and DISABLE are resent every 0.2 s until then\n"
             "  --lcm-url URL  the daemon's LCM (default " HF_DEFAULT_LCM_URL ")\n"
             "       hexforce-command --new-key FILE\n"
             "       hexforce-command --version | --help\n"
             "The daemon's status answers each command by the counter it carried: accepted, or\n"
             "refused and why. ESTOP is confirmed only once its latch is recorded in the daemon's\n"
             "state file (\"estop confirmed and recorded\").\n"
             "Exit status: 0 confirmed (or sent, with --wait 0; or a key written); 1 refused (the\n"
             "daemon's reason named), not confirmed in time, or an I/O or LCM error; 2 a usage\n"
             "error; 3 the ESTOP acted but is not recorded: it would not survive a restart.\n");
}

static int new_key(const char *path)
{
  /* the kernel's CSPRNG (getrandom blocks only until it is seeded, once
   * after boot) */
  uint8_t k[CAU_KEY_BYTES];
  size_t got = 0;
  while (got < sizeof k) {
    const ssize_t r = getrandom(k + got, sizeof k - got, 0);
    if (r < 0 && errno == EINTR)
      continue;
    if (r <= 0) {
      fprintf(stderr, "hexforce-command: getrandom: %s\n", strerror(errno));
      return 1;
    }
    got += (size_t)r;
  }
  const int fd = open(path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd < 0) {
    fprintf(stderr, "hexforce-command: %s: %s%s\n", path, strerror(errno),
            errno == EEXIST ? " (a key is never overwritten)" : "");
    return 1;
  }
  char hex[2 * CAU_KEY_BYTES + 2];
  for (size_t i = 0; i < sizeof k; i++)
    snprintf(&hex[2 * i], 3, "%02x", k[i]);
  hex[2 * CAU_KEY_BYTES] = '\n';
  const ssize_t w = write(fd, hex, 2 * CAU_KEY_BYTES + 1);
  const int rc = close(fd);
  if (w != 2 * CAU_KEY_BYTES + 1 || rc != 0) {
    fprintf(stderr, "hexforce-command: %s: write failed\n", path);
    return 1;
  }
  printf("hexforce-command: a new key in %s (mode 0600); give it to the service user "
         "(chown hexforce) and name it in daemon.command_key\n", path);
  return 0;
}

#define OUTCOMES_SEEN 16   /* a status's outcomes (the daemon's CGT_OUTCOMES) */
#define SENT_MAX 64        /* the counters of the copies sent, the newest kept */

/* What the daemon's last status said, of what answers a command. */
typedef struct {
  int have;
  int state;
  char reason[160];
  int estop_recorded;
  double torque_scale;
  int noutcomes;
  int64_t outcome_counter[OUTCOMES_SEEN];
  int outcome_command[OUTCOMES_SEEN];
  char outcome[OUTCOMES_SEEN][24];
} status_seen;

static void on_status(const lcm_recv_buf_t *rb, const char *ch, const hexforce_status_t *m, void *user)
{
  (void)rb; (void)ch;
  status_seen *s = user;
  s->have = 1;
  s->state = m->state;
  snprintf(s->reason, sizeof s->reason, "%s", m->reason ? m->reason : "");
  s->estop_recorded = m->estop_recorded;
  s->torque_scale = m->torque_scale;
  s->noutcomes = m->noutcomes < OUTCOMES_SEEN ? m->noutcomes : OUTCOMES_SEEN;
  for (int i = 0; i < s->noutcomes; i++) {
    s->outcome_counter[i] = m->outcome_counter[i];
    s->outcome_command[i] = m->outcome_command[i];
    snprintf(s->outcome[i], sizeof s->outcome[i], "%s", m->outcome[i] ? m->outcome[i] : "");
  }
}

/* The counters this run sent its command with. */
typedef struct {
  int n;
  int64_t counter[SENT_MAX];
} sent_set;

static void remember(sent_set *sent, int64_t counter)
{
  if (sent->n == SENT_MAX) {
    memmove(sent->counter, sent->counter + 1, sizeof sent->counter[0] * (SENT_MAX - 1));
    sent->n--;
  }
  sent->counter[sent->n++] = counter;
}

/* The daemon's answer to one of our copies of cmd, by its counter: the
 * oldest the status carries (a later copy of the same packet, replayed by
 * someone, is refused as replayed: not our answer). NULL: none yet. */
static const char *answer(const status_seen *s, const sent_set *sent, int cmd)
{
  for (int i = 0; i < s->noutcomes; i++) {
    if (s->outcome_command[i] != cmd)
      continue;
    for (int k = 0; k < sent->n; k++)
      if (s->outcome_counter[i] == sent->counter[k])
        return s->outcome[i];
  }
  return NULL;
}

/* The refusal, as an operator reads it; NULL if `outcome` is no refusal. */
static const char *refusal(const char *outcome)
{
  static const struct {
    const char *outcome, *text;
  } why[] = {
      {"unsigned", "unsigned (it needs --key with its daemon.command_key)"},
      {"bad_mac", "a bad MAC (not its daemon.command_key)"},
      {"replayed", "a replayed counter (this clock is behind the last accepted command's)"},
      {"ahead", "a counter ahead of its clock (this clock is over 10 s ahead of the daemon's)"},
      {"not_persisted", "its counter could not be recorded in the state file (its log says why)"},
      {"error", "the MAC could not be checked (its log says why)"},
      {"invalid", "not a scale from 0.001 to its daemon.torque_scale"},
  };
  for (size_t i = 0; i < sizeof why / sizeof why[0]; i++)
    if (!strcmp(outcome, why[i].outcome))
      return why[i].text;
  return NULL;
}

/* The command, stamped and signed (with key) now, published; its counter
 * into *sent. 0 or -1. */
static int send_command(lcm_t *lcm, int cmd, double value, const char *reason, const cau_key *key,
                        sent_set *sent)
{
  hexforce_command_t c = {.command = (int8_t)cmd, .reason = (char *)reason};
  c.utime = CLK_RealUs();
  c.counter = c.utime;
  c.value = value;
  remember(sent, c.counter);
  if (key && CAU_Sign(key, &c) != 0) {
    fprintf(stderr, "hexforce-command: cannot sign\n");
    return -1;
  }
  uint8_t buf[1024];
  const int n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
  if (n <= 0 || lcm_publish(lcm, LIO_CH_COMMAND, buf, (unsigned)n) != 0) {
    fprintf(stderr, "hexforce-command: publish failed\n");
    return -1;
  }
  return 0;
}

/* Is the command done, by the daemon's status, given its answer (not a
 * refusal)? The loop acts on an accepted command at its next tick: the
 * state must show it, too. */
static int confirmed(int cmd, double value, const status_seen *s, const char *outcome)
{
  switch (cmd) {
  case HEXFORCE_COMMAND_T_SET_TORQUE_SCALE: return fabs(s->torque_scale - value) <= 1e-9;
  case HEXFORCE_COMMAND_T_ENABLE: return s->state == HEXFORCE_STATUS_T_RUNNING;
  case HEXFORCE_COMMAND_T_DISABLE: return s->state == HEXFORCE_STATUS_T_IDLE;
  case HEXFORCE_COMMAND_T_ESTOP:
    return s->state == HEXFORCE_STATUS_T_ESTOP && strcmp(outcome, "accepted") != 0;
  default: return s->state != HEXFORCE_STATUS_T_ESTOP;
  }
}

/* A confirmed command said; returns the exit status (3: an ESTOP that
 * acted, not recorded). */
static int say_confirmed(int cmd, const char *verb, const status_seen *s, const char *outcome, double took)
{
  if (cmd == HEXFORCE_COMMAND_T_SET_TORQUE_SCALE) {
    printf("hexforce-command: torque-scale confirmed: every joint's limit is %.3g %% of its configured "
           "limit, %s; hexforced is %s (after %.2f s)\n", s->torque_scale * 100.0,
           s->estop_recorded < 0 ? "NOT recorded (no state file: a restart goes back to daemon.torque_scale)"
                                 : "recorded",
           OL_StateName(s->state), took);
    return 0;
  }
  if (cmd != HEXFORCE_COMMAND_T_ESTOP) {
    printf("hexforce-command: %s confirmed: hexforced is %s (after %.2f s)\n", verb, OL_StateName(s->state),
           took);
    return 0;
  }
  if (!strcmp(outcome, "recorded")) {
    printf("hexforce-command: estop confirmed and recorded: hexforced is ESTOP, the latch in its state "
           "file (after %.2f s)\n", took);
    return 0;
  }
  if (s->estop_recorded > 0)
    fprintf(stderr, "hexforce-command: ESTOP ACTED, THIS ONE NOT RECORDED: hexforced is ESTOP and its state "
            "file still holds an earlier e-stop's latch, but this write failed (its log says why): the "
            "next may not survive (after %.2f s)\n", took);
  else
    fprintf(stderr, "hexforce-command: ESTOP ACTED BUT NOT RECORDED: hexforced is ESTOP, but %s: the e-stop "
            "would not survive a restart of the daemon (after %.2f s)\n",
            s->estop_recorded < 0 ? "it has no state file (daemon.state_file)"
                                  : "its state file could not be written (its log says why)",
            took);
  return 3;
}

/* Sends the command and waits up to wait_s for the daemon to answer it,
 * by *seen (what on_status keeps of the daemon's status, as LCM is handled
 * here). Returns the exit status. */
static int send_and_confirm(lcm_t *lcm, const status_seen *seen, const char *url, int cmd, double value,
                            const char *verb, const char *reason, const cau_key *key, double wait_s)
{
  sent_set sent = {0};
  const double t0 = CLK_MonoS(), until = t0 + wait_s;
  const int repeat = cmd == HEXFORCE_COMMAND_T_ESTOP || cmd == HEXFORCE_COMMAND_T_DISABLE;
  /* a daemon to hear it first, except for an ESTOP or a DISABLE, which go
   * out at once (and again until answered) */
  while (wait_s > 0 && !repeat && !seen->have && CLK_MonoS() < until)
    if (OL_HandleUntil(lcm, until) != 0)
      break;
  if (wait_s > 0 && !repeat && !seen->have) {
    fprintf(stderr, "hexforce-command: %s not sent: no status from hexforced on %s within %g s (is it "
            "running, on this LCM URL?)\n", verb, url, wait_s);
    return 1;
  }
  if (send_command(lcm, cmd, value, reason, key, &sent) != 0)
    return 1;
  if (wait_s <= 0) {
    printf("hexforce-command: %s sent%s (not waiting for the daemon)\n", verb, key ? ", signed" : "");
    return 0;
  }
  double next_send = CLK_MonoS() + 0.2;
  const char *outcome = NULL;
  while (CLK_MonoS() < until) {
    /* to the next repeat, if any, else to the end: a command sent once
     * must go on hearing statuses after 0.2 s (the daemon may answer it
     * only at its next status period, or after a slow state-file write) */
    if (OL_HandleUntil(lcm, repeat && next_send < until ? next_send : until) != 0) {
      fprintf(stderr, "hexforce-command: LCM: receive failed\n");
      return 1;
    }
    outcome = seen->have ? answer(seen, &sent, cmd) : NULL;
    const char *why = outcome ? refusal(outcome) : NULL;
    if (why) {
      fprintf(stderr, "hexforce-command: %s refused by hexforced: %s\n", verb, why);
      return 1;
    }
    if (outcome && confirmed(cmd, value, seen, outcome))
      return say_confirmed(cmd, verb, seen, outcome, CLK_MonoS() - t0);
    if (repeat && !outcome && CLK_MonoS() >= next_send) {
      if (send_command(lcm, cmd, value, reason, key, &sent) != 0)
        return 1;
      next_send = CLK_MonoS() + 0.2;
    }
  }
  if (!seen->have)
    fprintf(stderr, "hexforce-command: %s sent, not confirmed: no status from hexforced on %s within %g s\n",
            verb, url, wait_s);
  else
    fprintf(stderr, "hexforce-command: %s sent, not confirmed within %g s: hexforced is %s (%s)%s%s\n", verb,
            wait_s, OL_StateName(seen->state), seen->reason, outcome ? "; its answer: " : "; no answer to it",
            outcome ? outcome : "");
  return 1;
}

typedef struct {
  const char *url, *key_path, *reason, *new_key;
  double wait_s;
} options;

static const cli_option OPTIONS[] = {
    {.name = "lcm-url", .kind = CLI_STRING, .offset = offsetof(options, url)},
    {.name = "key", .kind = CLI_STRING, .offset = offsetof(options, key_path)},
    {.name = "reason", .kind = CLI_STRING, .offset = offsetof(options, reason)},
    {.name = "new-key", .kind = CLI_STRING, .offset = offsetof(options, new_key)},
    {.name = "wait", .kind = CLI_DOUBLE, .offset = offsetof(options, wait_s), .min = 0, .max = 3600,
     .expect = "seconds, 0 to 3600"},
};
static const cli_spec SPEC = CLI_SPEC("hexforce-command", usage, OPTIONS);

int main(int argc, char **argv)
{
  options o = {.url = HF_DEFAULT_LCM_URL, .reason = "hexforce-command", .wait_s = 3.0};
  const int first = CLI_Parse(&SPEC, argc, argv, &o);
  if (first <= 0) return first == 0 ? 0 : 2;
  if (o.new_key) return new_key(o.new_key);
  const char *url = o.url, *key_path = o.key_path, *reason = o.reason;
  const double wait_s = o.wait_s;
  const char *verb = first < argc ? argv[first] : NULL;
  const char *scale_arg = NULL;
  int nextra = argc - first - 1;
  if (verb && !strcmp(verb, "torque-scale") && nextra > 0) {
    scale_arg = argv[first + 1];
    nextra--;
  }
  if (nextra > 0) {
    fprintf(stderr, "hexforce-command: unexpected argument '%s'\n", argv[argc - nextra]);
    usage(stderr);
    return 2;
  }
  int cmd = 0;
  if (verb && !strcmp(verb, "enable")) cmd = HEXFORCE_COMMAND_T_ENABLE;
  else if (verb && !strcmp(verb, "disable")) cmd = HEXFORCE_COMMAND_T_DISABLE;
  else if (verb && !strcmp(verb, "estop")) cmd = HEXFORCE_COMMAND_T_ESTOP;
  else if (verb && !strcmp(verb, "clear-fault")) cmd = HEXFORCE_COMMAND_T_CLEAR_FAULT;
  else if (verb && !strcmp(verb, "torque-scale")) cmd = HEXFORCE_COMMAND_T_SET_TORQUE_SCALE;
  else {
    fprintf(stderr, "hexforce-command: expected enable, disable, estop, clear-fault or torque-scale S\n");
    usage(stderr);
    return 2;
  }
  double value = 0.0;
  if (cmd == HEXFORCE_COMMAND_T_SET_TORQUE_SCALE) {
    char *end = NULL;
    value = scale_arg ? strtod(scale_arg, &end) : NAN;
    if (!scale_arg || end == scale_arg || *end || !(value >= 0.001 && value <= 1.0)) {
      fprintf(stderr, "hexforce-command: torque-scale %s: expected a scale from 0.001 to 1 (0.3: 30 %% of "
              "every joint's limit)\n", scale_arg ? scale_arg : "(none)");
      return 2;
    }
  }
  cau_key key;
  if (key_path) {
    char err[256];
    if (CAU_LoadKey(key_path, &key, err, sizeof err) != 0) {
      fprintf(stderr, "hexforce-command: %s\n", err);
      return 1;
    }
  } else if (cmd == HEXFORCE_COMMAND_T_ENABLE || cmd == HEXFORCE_COMMAND_T_CLEAR_FAULT ||
             cmd == HEXFORCE_COMMAND_T_SET_TORQUE_SCALE) {
    fprintf(stderr, "hexforce-command: %s unsigned (no --key): a daemon with a command key "
                    "will refuse it\n", verb);
  }
  lcm_t *lcm = lcm_create(url);
  if (!lcm) {
    fprintf(stderr, "hexforce-command: LCM: cannot open '%s'\n", url);
    return 1;
  }
  status_seen seen = {0};
  hexforce_status_t_subscription_t *sub = hexforce_status_t_subscribe(lcm, LIO_CH_STATUS, on_status, &seen);
  const int rc = send_and_confirm(lcm, &seen, url, cmd, value, verb, reason, key_path ? &key : NULL, wait_s);
  hexforce_status_t_unsubscribe(lcm, sub);
  lcm_destroy(lcm);
  return rc;
}
