/*
 * hexforce-command: operator commands to hexforced, signed.
 *
 *   hexforce-command [--lcm-url URL] [--key FILE] [--reason TEXT] enable|disable|estop|clear-fault
 *   hexforce-command --new-key FILE
 *
 * ENABLE and CLEAR_FAULT carry an HMAC-SHA256 under the key (the daemon's
 * daemon.command_key) and a counter, the wall clock in microseconds (see
 * lcmtypes/command_t.lcm); ESTOP and DISABLE are signed too when a key is
 * given, though the daemon obeys them either way. --new-key writes a fresh
 * random key, mode 0600, and never overwrites a file.
 * Exit status: 0 sent (or key written), 1 on an I/O or LCM error, 2 on a
 * usage error.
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

static void usage(FILE *f)
{
  fprintf(f, "usage: hexforce-command [--lcm-url URL] [--key FILE] [--reason TEXT] "
             "enable|disable|estop|clear-fault\n"
             "       hexforce-command --new-key FILE\n");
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

int main(int argc, char **argv)
{
  const char *url = HF_DEFAULT_LCM_URL, *key_path = NULL, *reason = "hexforce-command";
  const char *verb = NULL;
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--lcm-url") && i + 1 < argc) url = argv[++i];
    else if (!strcmp(argv[i], "--key") && i + 1 < argc) key_path = argv[++i];
    else if (!strcmp(argv[i], "--reason") && i + 1 < argc) reason = argv[++i];
    else if (!strcmp(argv[i], "--new-key") && i + 1 < argc) return new_key(argv[++i]);
    else if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
      usage(stdout);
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
  struct timespec wall;
  clock_gettime(CLOCK_REALTIME, &wall);
  hexforce_command_t c = {.command = (int8_t)cmd, .reason = (char *)reason};
  c.utime = (int64_t)wall.tv_sec * 1000000 + wall.tv_nsec / 1000;
  c.counter = c.utime;
  if (key_path) {
    cau_key key;
    char err[256];
    if (CAU_LoadKey(key_path, &key, err, sizeof err) != 0) {
      fprintf(stderr, "hexforce-command: %s\n", err);
      return 1;
    }
    if (CAU_Sign(&key, &c) != 0) {
      fprintf(stderr, "hexforce-command: cannot sign\n");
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
  uint8_t buf[1024];
  const int n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
  const int rc = n > 0 ? lcm_publish(lcm, LIO_CH_COMMAND, buf, (unsigned)n) : -1;
  lcm_destroy(lcm);
  if (rc != 0) {
    fprintf(stderr, "hexforce-command: publish failed\n");
    return 1;
  }
  printf("hexforce-command: %s sent%s (counter %lld)\n", verb, key_path ? ", signed" : "",
         (long long)c.counter);
  return 0;
}
