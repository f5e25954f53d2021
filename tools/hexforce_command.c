/*
 * hexforce-command: operator commands to hexforced, signed.
 *
 *   hexforce-command [--lcm-url URL] [--key FILE] [--reason TEXT] [--wait S]
 *                    enable|disable|estop|clear-fault
 *   hexforce-command --new-key FILE
 *
 * ENABLE and CLEAR_FAULT carry an HMAC-SHA256 under the key (the daemon's
 * daemon.command_key) and a counter, the wall clock in microseconds (see
 * lcmtypes/command_t.lcm); ESTOP and DISABLE are signed too when a key is
 * given, though the daemon obeys them either way. --new-key writes a fresh
 * random key, mode 0600, and never overwrites a file.
 *
 * Then it waits, up to --wait S (3; 0: not at all), for the daemon's
 * HEXFORCE_STATUS to confirm the command: ENABLE is RUNNING, DISABLE IDLE,
 * ESTOP ESTOP, CLEAR_FAULT counted and out of ESTOP. A command the daemon
 * refuses (unsigned, a bad MAC, a replayed counter: its counters say so)
 * is reported as refused. ESTOP and DISABLE, which need no key, are sent
 * again every 0.2 s until confirmed: a datagram can be lost.
 * Exit status: 0 confirmed (or sent, with --wait 0; or key written), 1
 * refused, not confirmed in time, or an I/O or LCM error, 2 on a usage
 * error.
 */
#include <errno.h>
#include <fcntl.h>
#include <lcm/lcm.h>
#include <sys/random.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "config/daemon_settings.h"
#include "daemon/command_auth.h"
#include "daemon/lcm_io.h"
#include "hexforce_command_t.h"
#include "hexforce_status_t.h"
#include "tools/operator_lcm.h"

static void usage(FILE *f)
{
  fprintf(f, "usage: hexforce-command [--lcm-url URL] [--key FILE] [--reason TEXT] [--wait S]\n"
             "                        enable|disable|estop|clear-fault\n"
             "  --key FILE     sign with this key (the daemon's daemon.command_key): ENABLE and\n"
             "                 CLEAR_FAULT need it\n"
             "  --reason TEXT  who and why, for the daemon's log\n"
             "  --wait S       wait up to S s for the daemon's status to confirm it (3; 0: send\n"
             "                 and exit); ESTOP and DISABLE are resent every 0.2 s until then\n"
             "  --lcm-url URL  the daemon's LCM (default " HF_DEFAULT_LCM_URL ")\n"
             "       hexforce-command --new-key FILE\n"
             "       hexforce-command --version | --help\n");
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

/* What the daemon's last status said, of what confirms a command. */
typedef struct {
  int have;
  int state;
  char reason[160];
  int64_t received, rejected, unsigned_, bad_mac, replayed;
} status_seen;

static void on_status(const lcm_recv_buf_t *rb, const char *ch, const hexforce_status_t *m, void *user)
{
  (void)rb; (void)ch;
  status_seen *s = user;
  s->have = 1;
  s->state = m->state;
  snprintf(s->reason, sizeof s->reason, "%s", m->reason ? m->reason : "");
  s->received = m->commands_received;
  s->rejected = m->commands_rejected;
  s->unsigned_ = m->commands_unsigned;
  s->bad_mac = m->commands_bad_mac;
  s->replayed = m->commands_replayed;
}

/* The command, stamped and signed (with key) now, published. 0 or -1. */
static int send_command(lcm_t *lcm, int cmd, const char *reason, const cau_key *key)
{
  struct timespec wall;
  clock_gettime(CLOCK_REALTIME, &wall);
  hexforce_command_t c = {.command = (int8_t)cmd, .reason = (char *)reason};
  c.utime = (int64_t)wall.tv_sec * 1000000 + wall.tv_nsec / 1000;
  c.counter = c.utime;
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

/* Is the command done, by the daemon's status? (Called only once no
 * refusal was counted since base.) ENABLE and CLEAR_FAULT must have been
 * counted, too: the daemon may already be in the state they ask for. */
static int confirmed(int cmd, const status_seen *s, const status_seen *base)
{
  if (!s->have)
    return 0;
  const int counted = s->received > base->received;
  switch (cmd) {
  case HEXFORCE_COMMAND_T_ENABLE: return counted && s->state == HEXFORCE_STATUS_T_RUNNING;
  case HEXFORCE_COMMAND_T_DISABLE: return s->state == HEXFORCE_STATUS_T_IDLE;
  case HEXFORCE_COMMAND_T_ESTOP: return s->state == HEXFORCE_STATUS_T_ESTOP;
  default: return counted && s->state != HEXFORCE_STATUS_T_ESTOP;
  }
}

/* Sends the command and waits up to wait_s for the daemon to confirm it,
 * by *seen (what on_status keeps of the daemon's status, as LCM is handled
 * here). Returns the exit status. */
static int send_and_confirm(lcm_t *lcm, const status_seen *seen, const char *url, int cmd,
                            const char *verb, const char *reason, const cau_key *key, double wait_s)
{
  status_seen base = {0};
  const double t0 = OL_Now(), until = t0 + wait_s;
  const int repeat = cmd == HEXFORCE_COMMAND_T_ESTOP || cmd == HEXFORCE_COMMAND_T_DISABLE;
  /* the counters before it (a refusal shows as a count going up), except
   * for an ESTOP, which goes out first and at once */
  while (wait_s > 0 && !repeat && !seen->have && OL_Now() < until)
    if (OL_HandleUntil(lcm, until) != 0)
      break;
  if (wait_s > 0 && !repeat && !seen->have) {
    fprintf(stderr, "hexforce-command: %s not sent: no status from hexforced on %s within %g s (is it "
            "running, on this LCM URL?)\n", verb, url, wait_s);
    return 1;
  }
  base = *seen;
  if (send_command(lcm, cmd, reason, key) != 0)
    return 1;
  if (wait_s <= 0) {
    printf("hexforce-command: %s sent%s (not waiting for the daemon)\n", verb, key ? ", signed" : "");
    return 0;
  }
  double next_send = OL_Now() + 0.2;
  while (OL_Now() < until) {
    /* to the next repeat, if any, else to the end: a command sent once
     * must go on hearing statuses after 0.2 s (the daemon may confirm it
     * only at its next status period, or after a slow state-file write) */
    if (OL_HandleUntil(lcm, repeat && next_send < until ? next_send : until) != 0) {
      fprintf(stderr, "hexforce-command: LCM: receive failed\n");
      return 1;
    }
    if (base.have && seen->rejected > base.rejected) {
      fprintf(stderr, "hexforce-command: %s refused by hexforced: %s\n", verb,
              seen->unsigned_ > base.unsigned_ ? "unsigned (it needs --key with its daemon.command_key)"
              : seen->bad_mac > base.bad_mac   ? "a bad MAC (not its daemon.command_key)"
              : seen->replayed > base.replayed ? "a replayed counter (a clock behind the last command's)"
                                              : "malformed, ahead of its clock or not persisted (its log "
                                                "says which)");
      return 1;
    }
    if (confirmed(cmd, seen, &base)) {
      printf("hexforce-command: %s confirmed: hexforced is %s (after %.2f s)\n", verb, OL_StateName(seen->state),
             OL_Now() - t0);
      return 0;
    }
    if (repeat && OL_Now() >= next_send) {
      if (send_command(lcm, cmd, reason, key) != 0)
        return 1;
      next_send = OL_Now() + 0.2;
    }
  }
  if (!seen->have)
    fprintf(stderr, "hexforce-command: %s sent, not confirmed: no status from hexforced on %s within %g s\n",
            verb, url, wait_s);
  else
    fprintf(stderr, "hexforce-command: %s sent, not confirmed within %g s: hexforced is %s (%s)\n", verb,
            wait_s, OL_StateName(seen->state), seen->reason);
  return 1;
}

int main(int argc, char **argv)
{
  const char *url = HF_DEFAULT_LCM_URL, *key_path = NULL, *reason = "hexforce-command";
  const char *verb = NULL;
  double wait_s = 3.0;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--lcm-url") && i + 1 < argc) url = argv[++i];
    else if (!strcmp(argv[i], "--key") && i + 1 < argc) key_path = argv[++i];
    else if (!strcmp(argv[i], "--reason") && i + 1 < argc) reason = argv[++i];
    else if (!strcmp(argv[i], "--new-key") && i + 1 < argc) return new_key(argv[++i]);
    else if (!strcmp(argv[i], "--wait") && i + 1 < argc) {
      char *end;
      wait_s = strtod(argv[++i], &end);
      if (end == argv[i] || *end || !(wait_s >= 0 && wait_s <= 3600)) {
        fprintf(stderr, "hexforce-command: --wait %s: expected seconds, 0 to 3600\n", argv[i]);
        return 2;
      }
    } else if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
      usage(stdout);
      return 0;
    } else if (!strcmp(argv[i], "--version")) {
      printf("hexforce-command %s\n", HEXFORCE_VERSION);
      return 0;
    } else if (argv[i][0] != '-' && !verb) verb = argv[i];
    else {
      fprintf(stderr, "hexforce-command: unexpected argument '%s'\n", argv[i]);
      usage(stderr);
      return 2;
    }
  }
  int cmd = 0;
  if (verb && !strcmp(verb, "enable")) cmd = HEXFORCE_COMMAND_T_ENABLE;
  else if (verb && !strcmp(verb, "disable")) cmd = HEXFORCE_COMMAND_T_DISABLE;
  else if (verb && !strcmp(verb, "estop")) cmd = HEXFORCE_COMMAND_T_ESTOP;
  else if (verb && !strcmp(verb, "clear-fault")) cmd = HEXFORCE_COMMAND_T_CLEAR_FAULT;
  else {
    fprintf(stderr, "hexforce-command: expected enable, disable, estop or clear-fault\n");
    usage(stderr);
    return 2;
  }
  cau_key key;
  if (key_path) {
    char err[256];
    if (CAU_LoadKey(key_path, &key, err, sizeof err) != 0) {
      fprintf(stderr, "hexforce-command: %s\n", err);
      return 1;
    }
  } else if (cmd == HEXFORCE_COMMAND_T_ENABLE || cmd == HEXFORCE_COMMAND_T_CLEAR_FAULT) {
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
  const int rc = send_and_confirm(lcm, &seen, url, cmd, verb, reason, key_path ? &key : NULL, wait_s);
  hexforce_status_t_unsubscribe(lcm, sub);
  lcm_destroy(lcm);
  return rc;
}
