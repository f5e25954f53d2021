/*
 * data_path.c: where a command finds the project's data (see data_path.h).
 */
#define _GNU_SOURCE
#include "config/data_path.h"

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* compiled in by CMake: the build tree and the source tree's config/, and
 * the path from the install's bin/ (and sbin/: the same depth) to its
 * configurations */
#ifndef HEXFORCE_BUILD_DIR
#error "HEXFORCE_BUILD_DIR: the build tree (CMake defines it)"
#endif
#ifndef HEXFORCE_DAEMON_CONFIG
#error "HEXFORCE_DAEMON_CONFIG: where the install puts the daemon's configuration (CMake defines it)"
#endif

/* The install's layout relative to exe, into out. Returns 0, or -1 if it
 * does not fit. */
static int beside(const char *exe, char *out, size_t len);

int DP_ConfigDirFor(const char *exe, char *out, size_t len)
{
  /* an installed layout beside the binary wins, even inside the build tree
   * (a DESTDIR staging, CPack's); else a binary of the build tree takes
   * the source tree's */
  struct stat st;
  if (beside(exe, out, len) == 0 && stat(out, &st) == 0 && S_ISDIR(st.st_mode))
    return 0;
  const size_t nb = strlen(HEXFORCE_BUILD_DIR);
  if (!strncmp(exe, HEXFORCE_BUILD_DIR, nb) && exe[nb] == '/') {
    const int n = snprintf(out, len, "%s", HEXFORCE_SOURCE_CONFIG_DIR);
    return n < 0 || (size_t)n >= len ? -1 : 0;
  }
  return beside(exe, out, len);
}

static int beside(const char *exe, char *out, size_t len)
{
  /* the binary's folder, each leading "../" of the relative path taken off
   * it (bin/../share: share), so the path printed is a plain one */
  const char *rel = HEXFORCE_BIN_TO_CONFIG;
  const char *slash = strrchr(exe, '/');
  int dir = slash ? (int)(slash - exe) : 0;
  while (!strncmp(rel, "../", 3)) {   /* (the parent of / is /) */
    while (dir > 0 && exe[dir - 1] != '/')
      dir--;
    if (dir > 0)
      dir--;   /* the slash before it */
    rel += 3;
  }
  const int n = snprintf(out, len, "%.*s/%s", dir, exe, rel);
  return n < 0 || (size_t)n >= len ? -1 : 0;
}

const char *DP_ConfigDir(void)
{
  static char dir[PATH_MAX + 64];
  if (dir[0])
    return dir;
  const char *env = getenv("HEXFORCE_CONFIG_DIR");
  if (env && env[0] && snprintf(dir, sizeof dir, "%s", env) < (int)sizeof dir)
    return dir;
  char exe[PATH_MAX];
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n > 0) {
    exe[n] = '\0';
    if (DP_ConfigDirFor(exe, dir, sizeof dir) == 0)
      return dir;
  }
  snprintf(dir, sizeof dir, "%s", HEXFORCE_INSTALLED_CONFIG_DIR);
  return dir;
}

int DP_DaemonConfigFor(const char *exe, char *out, size_t len)
{
  char dir[PATH_MAX + 64];
  struct stat st;
  if (beside(exe, dir, sizeof dir) != 0 || stat(dir, &st) != 0 || !S_ISDIR(st.st_mode))
    return -1;   /* not an install: a command of the build tree */
  /* the install's prefix, the parent of the command's folder (bin/, sbin/) */
  const char *slash = strrchr(exe, '/');
  int end = slash ? (int)(slash - exe) : 0;
  while (end > 0 && exe[end - 1] != '/')
    end--;
  if (end > 0)
    end--;
  /* as the install puts it (CMakeLists.txt): /usr's in /etc, any other
   * prefix's in PREFIX/etc; a DESTDIR staging's /usr in its own etc/ */
  if (end >= 4 && !strncmp(exe + end - 4, "/usr", 4))
    end -= 4;
  const int n = snprintf(out, len, "%.*s/etc/hexforce/hexforced.yaml", end, exe);
  return n < 0 || (size_t)n >= len ? -1 : 0;
}

const char *DP_DaemonConfig(void)
{
  static char path[PATH_MAX + 64];
  static int done, found;
  if (!done) {
    char exe[PATH_MAX];
    const ssize_t n = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (n > 0) {
      exe[n] = '\0';
      found = DP_DaemonConfigFor(exe, path, sizeof path) == 0;
    } else {   /* no /proc (a chroot): where the install puts it, as DP_ConfigDir does */
      found = snprintf(path, sizeof path, "%s", HEXFORCE_DAEMON_CONFIG) < (int)sizeof path;
    }
    done = 1;
  }
  return found ? path : NULL;
}
