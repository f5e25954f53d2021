/*
 * physics_link.c: hexforce-sim's physics over a byte stream (see
 * physics_link.h).
 */
#define _GNU_SOURCE
#include "sim_replay/sim/physics_link.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

typedef struct {
  uint32_t magic, type, len;
} wl_header;

int WL_UnixSocket(const char *path, struct sockaddr_un *a, char *err, size_t err_len)
{
  memset(a, 0, sizeof *a);
  a->sun_family = AF_UNIX;
  if (strlen(path) >= sizeof a->sun_path) {
    snprintf(err, err_len, "%s: a socket path longer than %zu bytes", path, sizeof a->sun_path - 1);
    return -ENAMETOOLONG;
  }
  memcpy(a->sun_path, path, strlen(path) + 1);
  const int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    const int e = errno;
    snprintf(err, err_len, "%s: socket: %s", path, strerror(e));
    return -e;
  }
  return fd;
}

int WL_Open(const char *path, char *err, size_t err_len)
{
  struct stat st;
  if (stat(path, &st) != 0) {
    const int e = errno;
    snprintf(err, err_len, "%s: %s", path, strerror(e));
    return -e;
  }
  if (!S_ISSOCK(st.st_mode)) {
    const int fd = open(path, O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (fd < 0) {
      const int e = errno;
      snprintf(err, err_len, "%s: %s", path, strerror(e));
      return -e;
    }
    return fd;
  }
  struct sockaddr_un a;
  const int fd = WL_UnixSocket(path, &a, err, err_len);
  if (fd < 0)
    return fd;
  if (connect(fd, (const struct sockaddr *)&a, sizeof a) != 0) {
    const int e = errno;
    close(fd);
    snprintf(err, err_len, "%s: connect: %s", path, strerror(e));
    return -e;
  }
  return fd;
}

static int write_all(int fd, const void *p, size_t n)
{
  const char *c = p;
  while (n > 0) {
    const ssize_t w = write(fd, c, n);
    if (w < 0 && errno == EINTR)
      continue;
    if (w < 0)
      return -errno;
    c += w;
    n -= (size_t)w;
  }
  return 0;
}

int WL_Send(int fd, uint32_t type, const void *payload, size_t len)
{
  if (len > WL_MAX_PAYLOAD)
    return -EMSGSIZE;
  const wl_header h = {WL_MAGIC, type, (uint32_t)len};
  int r = write_all(fd, &h, sizeof h);
  if (r == 0 && len)
    r = write_all(fd, payload, len);
  return r;
}

/* Reads n bytes (NULL: discards them). Returns 0, -EPIPE, -ETIMEDOUT or -errno. */
static int read_all(int fd, void *p, size_t n, int timeout_ms)
{
  char *c = p, sink[4096];
  while (n > 0) {
    struct pollfd pf = {.fd = fd, .events = POLLIN};
    const int ready = poll(&pf, 1, timeout_ms);
    if (ready < 0 && errno == EINTR)
      continue;
    if (ready < 0)
      return -errno;
    if (ready == 0)
      return -ETIMEDOUT;
    const size_t want = c ? n : (n < sizeof sink ? n : sizeof sink);
    const ssize_t r = read(fd, c ? c : sink, want);
    if (r < 0 && (errno == EINTR || errno == EAGAIN))
      continue;
    if (r < 0)
      return -errno;
    if (r == 0)
      return -EPIPE;
    if (c)
      c += r;
    n -= (size_t)r;
  }
  return 0;
}

int WL_Receive(int fd, uint32_t *type, void *buf, size_t cap, size_t *len, int timeout_ms)
{
  /* a whole header at once; if it is not one, slide a byte at a time to
   * the next magic: a torn message is skipped */
  wl_header h;
  int r = read_all(fd, &h, sizeof h, timeout_ms);
  while (r == 0 && h.magic != WL_MAGIC) {
    unsigned char b[sizeof h];
    memcpy(b, &h, sizeof h);
    memmove(b, b + 1, sizeof h - 1);
    r = read_all(fd, b + sizeof h - 1, 1, timeout_ms);
    memcpy(&h, b, sizeof h);
  }
  if (r != 0)
    return r;
  *type = h.type;
  *len = h.len;
  if (h.len > cap || h.len > WL_MAX_PAYLOAD) {
    /* skipped, unless it is too long to be a message at all: then the
     * next magic is looked for from here */
    r = h.len > WL_MAX_PAYLOAD ? 0 : read_all(fd, NULL, h.len, timeout_ms);
    return r != 0 ? r : -EMSGSIZE;
  }
  return read_all(fd, buf, h.len, timeout_ms);
}
