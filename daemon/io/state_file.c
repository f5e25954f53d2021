/* state_file.c: the e-stop latch and command counter on disk (see
 * state_file.h). */
#include "daemon/io/state_file.h"

#include "config/daemon_settings.h"

#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int STF_Load(const char *path, stf_state *st, char *err, size_t err_len)
{
  st->estop = 0;
  st->counter = 0;
  st->torque_scale = 1.0;
  FILE *f = fopen(path, "r");
  if (!f) {
    if (errno == ENOENT)
      return 0;
    snprintf(err, err_len, "%s: %s", path, strerror(errno));
    return -1;
  }
  char line[128];
  int lineno = 0, have_estop = 0, have_counter = 0, rc = 0;
  while (rc == 0 && fgets(line, sizeof line, f)) {
    lineno++;
    char key[16];
    long long value;
    double scale;
    char extra;
    if (sscanf(line, "torque_scale %lf %c", &scale, &extra) == 1) {
      if (!(isfinite(scale) && scale >= DSET_TORQUE_SCALE_MIN && scale <= 1.0)) {
        snprintf(err, err_len, "%s:%d: torque_scale %g: expected %g to 1", path, lineno, scale,
                 DSET_TORQUE_SCALE_MIN);
        rc = -1;
      }
      st->torque_scale = scale;
    } else if (sscanf(line, "%15s %lld %c", key, &value, &extra) != 2) {
      snprintf(err, err_len, "%s:%d: expected 'estop 0|1', 'counter N' or 'torque_scale S'", path,
               lineno);
      rc = -1;
    } else if (!strcmp(key, "estop") && (value == 0 || value == 1)) {
      st->estop = (int)value;
      have_estop = 1;
    } else if (!strcmp(key, "counter") && value >= 0) {
      st->counter = (int64_t)value;
      have_counter = 1;
    } else {
      snprintf(err, err_len, "%s:%d: %s %lld: unknown key or value out of range", path, lineno,
               key, value);
      rc = -1;
    }
  }
  if (rc == 0 && ferror(f)) {
    snprintf(err, err_len, "%s: %s", path, strerror(errno));
    rc = -1;
  }
  fclose(f);
  if (rc == 0 && !(have_estop && have_counter)) {
    snprintf(err, err_len, "%s: incomplete (needs both 'estop' and 'counter')", path);
    rc = -1;
  }
  return rc;
}

/* The directory of path (".", if none) into dir. */
static void dirname_of(const char *path, char *dir, size_t len)
{
  const char *slash = strrchr(path, '/');
  if (!slash)
    snprintf(dir, len, ".");
  else if (slash == path)
    snprintf(dir, len, "/");
  else
    snprintf(dir, len, "%.*s", (int)(slash - path), path);
}

int STF_Save(const char *path, const stf_state *st, char *err, size_t err_len)
{
  char tmp[4096 + 8], dir[4096];
  if (snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp) {
    snprintf(err, err_len, "%s: path too long", path);
    return -1;
  }
  const int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) {
    snprintf(err, err_len, "%s: %s", tmp, strerror(errno));
    return -1;
  }
  /* the scale as it reads back exactly: the shorter of %.15g and %.17g */
  char scale[32];
  snprintf(scale, sizeof scale, "%.15g", st->torque_scale);
  if (strtod(scale, NULL) != st->torque_scale)
    snprintf(scale, sizeof scale, "%.17g", st->torque_scale);
  char text[128];
  const int n = snprintf(text, sizeof text, "estop %d\ncounter %" PRId64 "\ntorque_scale %s\n",
                         st->estop ? 1 : 0, st->counter, scale);
  ssize_t done = 0;
  while (done < n) {
    const ssize_t w = write(fd, text + done, (size_t)(n - done));
    if (w < 0 && errno == EINTR)
      continue;
    if (w <= 0) {
      snprintf(err, err_len, "%s: write: %s", tmp, w < 0 ? strerror(errno) : "nothing written");
      close(fd);
      unlink(tmp);
      return -1;
    }
    done += w;
  }
  if (fsync(fd) != 0) {
    snprintf(err, err_len, "%s: fsync: %s", tmp, strerror(errno));
    close(fd);
    unlink(tmp);
    return -1;
  }
  if (close(fd) != 0) {
    snprintf(err, err_len, "%s: close: %s", tmp, strerror(errno));
    unlink(tmp);
    return -1;
  }
  if (rename(tmp, path) != 0) {
    snprintf(err, err_len, "%s: rename from %s: %s", path, tmp, strerror(errno));
    unlink(tmp);
    return -1;
  }
  dirname_of(path, dir, sizeof dir);
  const int dfd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) {
    snprintf(err, err_len, "%s: %s", dir, strerror(errno));
    return -1;
  }
  const int synced = fsync(dfd);
  const int saved = errno;
  close(dfd);
  if (synced != 0) {
    snprintf(err, err_len, "%s: fsync: %s", dir, strerror(saved));
    return -1;
  }
  return 0;
}

/* A file written, fsync'd and closed at `probe`; it is removed either way.
 * 0, or -1 with the reason. */
static int write_probe(const char *path, const char *probe, char *err, size_t err_len)
{
  unlink(probe);   /* one a killed check left behind */
  const int fd = open(probe, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
  if (fd < 0) {
    snprintf(err, err_len, "%s: cannot write a file beside it (%s): %s", path, probe, strerror(errno));
    return -1;
  }
  static const char text[] = "hexforced: state directory check\n";
  const ssize_t w = write(fd, text, sizeof text - 1);
  const int saved = errno;
  const int synced = w == (ssize_t)(sizeof text - 1) ? fsync(fd) : -1;
  const int saved_sync = errno;
  const int closed = close(fd);
  unlink(probe);
  if (w != (ssize_t)(sizeof text - 1)) {
    snprintf(err, err_len, "%s: writing %s: %s", path, probe, w < 0 ? strerror(saved) : "short write");
    return -1;
  }
  if (synced != 0 || closed != 0) {
    snprintf(err, err_len, "%s: %s %s: %s", path, synced != 0 ? "fsync" : "close", probe,
             strerror(synced != 0 ? saved_sync : errno));
    return -1;
  }
  /* and the directory's fsync, as every save makes it */
  char dir[4096];
  dirname_of(path, dir, sizeof dir);
  const int dfd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0 || fsync(dfd) != 0) {
    snprintf(err, err_len, "%s: fsync of %s: %s", path, dir, strerror(errno));
    if (dfd >= 0)
      close(dfd);
    return -1;
  }
  close(dfd);
  return 0;
}

int STF_Check(const char *path, char *err, size_t err_len)
{
  char dir[4096], probe[4096 + 8];
  if (!path[0]) {
    snprintf(err, err_len, "empty state file path");
    return -1;
  }
  dirname_of(path, dir, sizeof dir);
  struct stat st;
  if (stat(dir, &st) != 0) {
    snprintf(err, err_len, "%s: directory %s %s", path, dir,
             errno == ENOENT ? "does not exist" : strerror(errno));
    return -1;
  }
  if (!S_ISDIR(st.st_mode)) {
    snprintf(err, err_len, "%s: %s is not a directory", path, dir);
    return -1;
  }
  if (stat(path, &st) == 0 && S_ISDIR(st.st_mode)) {
    snprintf(err, err_len, "%s: is a directory, not a file", path);
    return -1;
  }
  if (snprintf(probe, sizeof probe, "%s.check", path) >= (int)sizeof probe) {
    snprintf(err, err_len, "%s: path too long", path);
    return -1;
  }
  return write_probe(path, probe, err, err_len);
}
